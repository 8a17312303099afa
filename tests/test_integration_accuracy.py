"""Integration accuracy of the column FMUs (docs/sources.md D2 acceptance; docs/column-model.md).

"Repeat the Euler run with RK4 at Δt/4. Over a 5-h step test, the difference in x_D and x_B must
stay below 1 % of the step-response magnitude."

Step test, for both columns (FMI 2.0 FMU, fmpy.simulate_fmu): start at the steady state of the
nominal inputs (initSteady, the default), step the boilup V by +10 % (lab) / +1 % (high purity)
at t = 0+, simulate 5 h with a 60 s communication (= output) step,
  * once with the defaults: explicit Euler (integrator = 1) at the default dtInternal,
  * once with RK4 (integrator = 2) at dtInternal = default / 4,
  * once with RODAS3 (integrator = 3) at its default tolerance, which must be at least as
    accurate as Euler against the RK4 run.
Also checks that the result does not depend on the communication step.
Deterministic (fixed-step integration inside the FMU), no timing. Run with -s to see the numbers.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

REPO = Path(__file__).resolve().parents[1]
DIST = REPO / "fmus" / "dist"
T_END = 5 * 3600.0                       # s
OUTPUT_STEP = 60.0                       # s
V_STEP = {"LabColumn": 0.10, "HighPurityColumn": 0.01}   # relative step in V
INPUTS = ("F", "z", "L", "V", "eta")
TOL_SPEC = 0.01                          # 1 % of the step-response magnitude
TOL_COMM = 1e-12                         # mole fraction, see test_communication_step_independence


@pytest.fixture(scope="module")
def fmu_files(request, tmp_path_factory):
    """fmus/dist/fmi2/<Name>.fmu. With the session fixture `built_fmus` of tests/conftest.py
    (rebuilds stale FMUs into fmus/dist) when there is one; otherwise an FMU that is not built
    yet is built into a temporary folder."""
    try:
        build_errors = request.getfixturevalue("built_fmus")
    except pytest.FixtureLookupError:
        build_errors = {}
    for name in V_STEP:
        if (name, 2) in build_errors:
            pytest.fail(f"building {name} (FMI 2) failed: {build_errors[(name, 2)]}")
    paths = {name: DIST / "fmi2" / f"{name}.fmu" for name in V_STEP}
    missing = [name for name, p in paths.items() if not p.is_file()]
    if missing:
        from neurocosim.fmubuild import build_all

        tmp = tmp_path_factory.mktemp("fmus")
        print(f"\n{missing} not in {DIST / 'fmi2'}: building into {tmp}")
        for p in build_all(missing, [2], tmp / "dist", tmp / "work"):
            paths[p.stem] = p
    return paths


def step_input(path: Path, rel_step: float) -> np.ndarray:
    """Input table for simulate_fmu: all inputs at their start values, V stepped at t = 0+.

    fmpy 0.3.32 applies the inputs (a) before exitInitializationMode at t = 0 with the value
    *before* an event, and (b) before every doStep with the value *after* an event at that time.
    A table starting with two rows at t = 0 does not work: fmpy's Input.interpolate returns the
    first row for every time <= t[0] before it looks for events, so the old V would be held during
    the whole first communication step (the step would happen at t = h, a different delay for
    every h). The extra first row at t = -1 s puts t = 0 inside the table: initialization sees the
    nominal V (steady state at nominal), the first doStep already the stepped V."""
    md = read_model_description(str(path))
    start = {v.name: float(v.start) for v in md.modelVariables if v.name in INPUTS}
    names = ["time", *INPUTS]
    before = [start[n] for n in INPUTS]
    after = [start[n] * (1 + rel_step) if n == "V" else start[n] for n in INPUTS]
    rows = [(-1.0, *before), (0.0, *before), (0.0, *after), (T_END, *after)]
    return np.array(rows, dtype=[(n, np.float64) for n in names])


def run(path: Path, rel_step: float, comm_step: float, **start_values) -> np.ndarray:
    # in co-simulation fmpy makes one doStep per output interval: output_interval = comm. step
    return simulate_fmu(str(path), stop_time=T_END, output_interval=comm_step,
                        input=step_input(path, rel_step), start_values=start_values,
                        output=["xD", "xB", "V"])


@pytest.fixture(scope="module", params=list(V_STEP))
def column(request, fmu_files):
    name = request.param
    path = fmu_files[name]
    md = read_model_description(str(path))
    dt = float(next(v.start for v in md.modelVariables if v.name == "dtInternal"))
    step = V_STEP[name]
    runs = {
        "euler": run(path, step, OUTPUT_STEP),
        "rk4": run(path, step, OUTPUT_STEP, integrator=2, dtInternal=dt / 4),
        "rodas3": run(path, step, OUTPUT_STEP, integrator=3),
    }
    for h in (600.0, 7.0, 7.2):
        runs[f"euler_h{h:g}"] = run(path, step, h)
    return name, dt, runs


def at_common_times(a: np.ndarray, b: np.ndarray, var: str):
    ta, tb = np.round(a["time"], 6), np.round(b["time"], 6)
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    return common, a[var][ia], b[var][ib]


def test_step_is_applied_at_t0(column):
    name, _, runs = column
    r = runs["euler"]
    v0, v1 = r["V"][0], r["V"][1]   # recorded after initialization / after the first doStep
    assert r["time"][0] == 0.0 and r["time"][1] == OUTPUT_STEP
    assert v1 == pytest.approx(v0 * (1 + V_STEP[name]), rel=1e-12)
    # the first communication step already moves the compositions
    assert abs(r["xB"][1] - r["xB"][0]) > 1e-3 * abs(r["xB"][-1] - r["xB"][0])


def test_rk4_quarter_step_matches_euler(column):
    """docs/sources.md D2: max |Euler − RK4(Δt/4)| < 1 % of |x(5 h) − x(0)| for xD and xB."""
    name, dt, runs = column
    euler, rk4 = runs["euler"], runs["rk4"]
    assert np.array_equal(euler["time"], rk4["time"])
    print(f"\n{name}: V step {100 * V_STEP[name]:+g} %, 5 h, output every {OUTPUT_STEP:g} s; "
          f"Euler dt = {dt:g} s vs RK4 dt = {dt / 4:g} s")
    for var in ("xD", "xB"):
        magnitude = abs(rk4[var][-1] - rk4[var][0])
        diff = np.abs(euler[var] - rk4[var])
        i = int(np.argmax(diff))
        print(f"  {var}: x(0) = {rk4[var][0]:.8f}, x(5 h) = {rk4[var][-1]:.8f}, "
              f"|step response| = {magnitude:.4e}; max |Euler - RK4| = {diff[i]:.3e} "
              f"at t = {euler['time'][i]:g} s = {100 * diff[i] / magnitude:.4f} % "
              f"(limit {100 * TOL_SPEC:g} %)")
        assert magnitude > 1e-4, f"{var}: no step response"
        assert diff[i] > 0.0, "integrator/dtInternal had no effect"
        assert diff[i] < TOL_SPEC * magnitude


def test_stiff_method_is_as_accurate_as_euler(column):
    """RODAS3 at its default tolerance: max |RODAS3 - RK4(dt/4)| <= max |Euler - RK4(dt/4)| for
    xD and xB over the 5-h step test (bench/plants.py measures more tests and the cost)."""
    name, dt, runs = column
    for var in ("xD", "xB"):
        euler = float(np.max(np.abs(runs["euler"][var] - runs["rk4"][var])))
        stiff = float(np.max(np.abs(runs["rodas3"][var] - runs["rk4"][var])))
        print(f"\n{name} {var}: max |Euler - RK4| = {euler:.3e}, max |RODAS3 - RK4| = {stiff:.3e}", end="")
        assert 0.0 < stiff <= euler
    print()


def test_communication_step_independence(column):
    """60 s vs 600 s vs 7 s communication steps, same internal step: equal at common times.

    Why equality is (nearly) exact here, and when it is not: the FMU splits a communication step
    h into n = ceil(h/dtInternal) equal substeps of h/n <= dtInternal. For h = 7, 60, 600 s and
    dtInternal = 0.5 s (lab) / 1 s (high purity), h/dtInternal is an integer, so every run makes
    exactly the same substeps of exactly dtInternal from the same state, and the model is
    autonomous (time does not enter the equations); the runs agree to the last bits. What is left
    (~1e-15) comes from fmpy, which re-interpolates the input table before every doStep:
    w0·V + (1 − w0)·V can round to a neighbouring double of V, so V differs by an ulp between
    runs at some steps. When h is not a multiple of dtInternal (see the 7.2 s case below), the
    substeps are shorter than dtInternal: a different discretisation, so the results differ by
    the difference of the integration errors (first order in the substep for Euler), which is no
    longer round-off — only "the same within the integration error", and the two trajectories
    meet again only at the new steady state (a fixed point of every step method)."""
    name, dt, runs = column
    ref = runs["euler"]
    print(f"\n{name}: Euler dt = {dt:g} s, communication step 60 s vs")
    for h in (600.0, 7.0):
        n = math.ceil(h / dt - 1e-9)
        assert h / n == dt   # the premise of the tight tolerance
        other = runs[f"euler_h{h:g}"]
        for var in ("xD", "xB"):
            common, a, b = at_common_times(ref, other, var)
            d = float(np.max(np.abs(a - b)))
            print(f"  h = {h:g} s ({n} substeps of {h / n:g} s), {var}: max |diff| = {d:.2e} "
                  f"at {len(common)} common times (tolerance {TOL_COMM:g})")
            assert len(common) >= 3
            assert d <= TOL_COMM


def test_uneven_substeps_differ_by_integration_error(column):
    """h = 7.2 s is not a multiple of dtInternal: substeps 7.2/ceil(7.2/dt) < dt. The difference
    to the 60 s run is then of the order of the Euler error times (1 − substep/dt), not round-off."""
    name, dt, runs = column
    h = 7.2
    n = math.ceil(h / dt - 1e-9)
    sub = h / n
    ref, other, rk4 = runs["euler"], runs[f"euler_h{h:g}"], runs["rk4"]
    for var in ("xD", "xB"):
        common, a, b = at_common_times(ref, other, var)
        d = float(np.max(np.abs(a - b)))
        euler_error = float(np.max(np.abs(ref[var] - rk4[var])))
        expected = (1 - sub / dt) * euler_error
        print(f"\n{name} {var}: h = {h:g} s ({n} substeps of {sub:.4g} s vs {dt:g} s): "
              f"max |diff| = {d:.3e} at {len(common)} common times; "
              f"(1 - {sub:.4g}/{dt:g}) * max|Euler - RK4| = {expected:.3e}", end="")
        assert len(common) >= 10
        assert d > 1e3 * TOL_COMM            # a real difference, not round-off
        assert d < 3 * expected              # consistent with first-order convergence of Euler
    print()
