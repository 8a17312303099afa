"""One source of physics truth: the Modelica source (simulated by rumoca) and the FMU (C generated
from the CasADi model) are the same model — same defaults, same steady states to 1e-6, same
trajectories after input changes."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from neurocosim.fmu_session import FmuSession, run_schedule
from neurocosim.modelica_sim import modelica_parameter_defaults, simulate_modelica
from neurocosim.plants.column import COLUMNS

HOUR = 3600.0
# constant-input cases: nominal and one input changed (lab ±10 %-sized, high purity ±1 %-sized)
CASES = {
    "LabColumn": [{}, {"L": 0.145}, {"V": 0.22}, {"F": 0.385}, {"z": 0.27}, {"eta": 0.7}],
    "HighPurityColumn": [{}, {"L": 178.2}, {"V": 260.6}, {"F": 792.0}, {"z": 0.1212}],
}
TRAJECTORY_HOURS = {"LabColumn": 2.0, "HighPurityColumn": 6.0}
# Along the trajectory the FMU integrates with fixed-step RK4 and rumoca with adaptive BDF at
# rtol 1e-6: both are within ~1e-6 of the exact solution (tests/test_integration_accuracy.py).
TRAJECTORY_TOL = {"LabColumn": 2e-6, "HighPurityColumn": 5e-6}


@pytest.fixture(scope="module")
def fmus(built_fmus):
    """{FMI version: {name: path}} of the built FMUs (conftest builds stale ones)."""
    from conftest import DIST, FMU_NAMES, FMI_VERSIONS, fmu_path

    if built_fmus:
        pytest.fail(f"FMU build failed: {built_fmus}")
    return {v: {n: fmu_path(n, v, DIST) for n in FMU_NAMES} for v in FMI_VERSIONS}


def fmu_state(fmu: str, inputs: dict) -> dict:
    col = COLUMNS[fmu_name(fmu)]
    with FmuSession(fmu) as s:
        s.initialize(inputs)
        x = s.get(*[f"x[{i}]" for i in range(1, col.N + 2)])
        M = s.get(*[f"M[{i}]" for i in range(2, col.N + 1)])
        xD, xB = s.get("xD", "xB")
    return {"x": np.array(x), "M": np.array(M), "xD": xD, "xB": xB}


def fmu_name(path) -> str:
    return read_model_description(str(path)).coSimulation.modelIdentifier


@pytest.mark.parametrize("name", list(COLUMNS))
def test_modelica_defaults_equal_fmu_start_values(name, fmus):
    """Every parameter and input start value of the FMU equals the Modelica default."""
    md = read_model_description(str(fmus[2][name]))
    starts = {v.name: v.start for v in md.modelVariables if v.start is not None}
    mo = modelica_parameter_defaults(name)
    checked = 0
    for key in ("AT", "hw", "lw", "MB", "MD"):
        assert float(starts[key]) == pytest.approx(mo[key], rel=1e-12), key
        checked += 1
    for inp in ("F", "z", "L", "V", "eta"):
        assert float(starts[inp]) == pytest.approx(mo[f"{inp}_set"], rel=1e-12), inp
        checked += 1
    col = COLUMNS[name]
    assert int(starts["N"]) == mo["N"] == col.N and int(starts["NF"]) == mo["NF"] == col.NF
    x0 = [float(starts[f"x_start[{i}]"]) for i in range(1, col.N + 2)]
    M0 = [float(starts[f"M_start[{i}]"]) for i in range(2, col.N + 1)]
    np.testing.assert_allclose(x0, mo["x_start"], rtol=1e-12)
    np.testing.assert_allclose(M0, mo["M_start"], rtol=1e-12)
    assert checked == 10


@pytest.mark.parametrize("name,case", [(n, c) for n, cs in CASES.items() for c in cs],
                         ids=lambda v: v if isinstance(v, str) else (",".join(f"{k}={x}" for k, x in v.items()) or "nominal"))
def test_steady_state_agrees(name, case, fmus):
    """The FMU's steady state (solved at initialization) equals where the Modelica source
    settles when simulated for a long time from its default start profile (to 1e-6 mf)."""
    fmu = fmus[2][name]
    ss = fmu_state(fmu, case)
    horizon = 30 * HOUR if name == "LabColumn" else 150 * HOUR
    mo = simulate_modelica(name, np.linspace(0.0, horizon, 11), dict(case))
    print(f"{name} {case}: |ΔxD| = {abs(mo['xD'][-1] - ss['xD']):.2g}, |ΔxB| = {abs(mo['xB'][-1] - ss['xB']):.2g}")
    assert abs(mo["xD"][-1] - ss["xD"]) < 1e-6
    assert abs(mo["xB"][-1] - ss["xB"]) < 1e-6
    # and the Modelica run has really settled there
    assert abs(mo["xD"][-1] - mo["xD"][-2]) < 1e-7 and abs(mo["xB"][-1] - mo["xB"][-2]) < 1e-7
    # conversely, started at the FMU's steady state the Modelica model stays there
    still = simulate_modelica(name, np.linspace(0.0, 5 * HOUR, 6),
                              {**case, "x_start": ss["x"], "M_start": ss["M"]})
    assert np.max(np.abs(still["xD"] - ss["xD"])) < 1e-8
    assert np.max(np.abs(still["xB"] - ss["xB"])) < 1e-8


@pytest.mark.parametrize("name,case", [(n, c) for n, cs in CASES.items() for c in cs[1:]],
                         ids=lambda v: v if isinstance(v, str) else ",".join(f"{k}={x}" for k, x in v.items()))
def test_trajectory_agrees(name, case, fmus):
    """From the nominal steady state, one input changes at t = 0: FMU and Modelica source follow
    the same xD, xB trajectory."""
    fmu = fmus[2][name]
    col = COLUMNS[name]
    nominal = fmu_state(fmu, {})
    hours = TRAJECTORY_HOURS[name]
    t = np.arange(0.0, hours * HOUR + 1.0, 120.0)
    rec = run_schedule(fmu, t[-1], 120.0, [(0.0, case)],
                       start_values={"integrator": 2, "dtInternal": col.dt_internal / 2})
    mo = simulate_modelica(name, t, {**case, "x_start": nominal["x"], "M_start": nominal["M"]})
    moved = {out: abs(rec[out][-1] - rec[out][0]) for out in ("xD", "xB")}
    assert max(moved.values()) > 10 * TRAJECTORY_TOL[name], "nothing moves: the case tests nothing"
    for out in ("xD", "xB"):
        err = np.max(np.abs(rec[out] - mo[out]))
        print(f"{name} {case} {out}: moved {moved[out]:.3g}, max |FMU - Modelica| = {err:.3g}")
        assert err < TRAJECTORY_TOL[name]
