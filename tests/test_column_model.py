"""The CasADi column model itself: the Appendix C correlations against check values of S1 App. C,
the generated FMU against its Python source, and guards that must not hide a failure."""
from __future__ import annotations

import dataclasses

import math

import casadi as ca
import numpy as np
import pytest

from neurocosim.fmu_session import FmuSession
from neurocosim.plants.column import COLUMNS, HIGH_PURITY, LAB, casadi_functions, fmu_functions
from neurocosim.plants.media import MethanolWater1atm, MethanolWater2atm
from neurocosim.plants.steady import solve_steady_state

LAB_MEDIUM, HP_MEDIUM = MethanolWater1atm(), MethanolWater2atm()


def f(v) -> float:
    return float(v)


# The S1 App. C polynomials at check points and their fit to S1 Tables C.1–C.4 (±0.5 % of the tabulated value unless stated)
@pytest.mark.parametrize("x,expected", [(0.02, 0.1259), (0.10, 0.4177), (0.30, 0.6699), (0.50, 0.7699),
                                        (0.70, 0.8794), (0.90, 0.9510)])
def test_c1_vle_lab(x, expected):
    assert f(LAB_MEDIUM.y_star(x)) == pytest.approx(expected, rel=5e-3)


def test_c1_within_table_c1():
    table = {0.02: 0.13, 0.10: 0.42, 0.30: 0.67, 0.50: 0.78, 0.70: 0.87, 0.90: 0.96}
    for x, y in table.items():
        assert abs(f(LAB_MEDIUM.y_star(x)) - y) <= 0.012


def test_c1_patch_and_clipping():
    assert f(LAB_MEDIUM.y_star(0.0)) == 0.0                       # patched: no methanol from water
    assert f(LAB_MEDIUM.y_star(0.0, faithful_vle=1.0)) == pytest.approx(0.0207)
    assert f(LAB_MEDIUM.y_star(0.01)) == pytest.approx(0.062955)
    assert f(LAB_MEDIUM.y_star(1.0)) == 1.0                       # C.1 gives 1.0064: clipped


def test_c2_temperature_within_table_c3():
    table_c3 = {0.0: 212.00, 0.1: 190.01, 0.3: 171.75, 0.5: 162.63, 0.7: 156.12, 0.9: 150.62, 1.0: 148.07}
    for x, T in table_c3.items():
        assert abs(f(LAB_MEDIUM.T(x)) - T) <= 1.5


def test_c7_vapour_enthalpy_end_points():
    assert f(LAB_MEDIUM.HV(0.0)) == pytest.approx(20669.1)
    assert f(LAB_MEDIUM.HV(1.0)) == pytest.approx(17330.8)


@pytest.mark.parametrize("x,expected", [(0.025, 0.1440), (0.05, 0.2521), (0.2, 0.5659), (0.5, 0.7770),
                                        (0.9, 0.9530), (1.0, 0.99999)])
def test_c9_c10_c11_vle_high_purity(x, expected):
    assert f(HP_MEDIUM.y_star(x)) == pytest.approx(expected, rel=5e-3)


def test_c9_c10_c11_blends_are_continuous():
    for b in (0.1, 0.98):
        for x in np.linspace(b - 0.003, b + 0.003, 61):
            step = abs(f(HP_MEDIUM.y_star(x + 1e-7)) - f(HP_MEDIUM.y_star(x)))
            assert step < 1e-5, f"jump at x = {x}"
    # outside the ±0.002 bands the published pieces are used unchanged
    assert f(HP_MEDIUM.y_star(0.097)) == pytest.approx(0.000142 + 0.097 * (6.596215 + 0.097 * (-36.315685 + 0.097 * 103.809028)))


def test_c9_origin_patch():
    assert f(HP_MEDIUM.y_star(0.0)) == 0.0
    assert f(HP_MEDIUM.y_star(0.0, faithful_vle=1.0)) == pytest.approx(0.000142)
    assert f(HP_MEDIUM.y_star(1e-4)) == pytest.approx(f(HP_MEDIUM.y_star(1e-4 + 1e-12)), rel=1e-6)


@pytest.mark.parametrize("x,expected", [(0.2, 3538.5), (0.5, 3677.8), (0.975, 4006.6)])
def test_c16_liquid_enthalpy(x, expected):
    assert f(HP_MEDIUM.hL(x)) == pytest.approx(expected, rel=5e-3)


def test_c17_c12():
    assert f(HP_MEDIUM.HV(0.5)) == pytest.approx(20101.7, rel=5e-3)
    table_c4 = {0.0: 242.26, 0.1: 219.94, 0.3: 200.55, 0.5: 190.91, 0.7: 184.04, 0.9: 178.20, 1.0: 175.49}
    for x, T in table_c4.items():
        assert abs(f(HP_MEDIUM.T(x)) - T) <= 1.5


def test_feed_and_reflux_thermal_conditions():
    """Table 3.1: lab feed subcooled to 120 °F, high-purity feed saturated; refluxes subcooled."""
    assert f(LAB_MEDIUM.hF(0.3)) == pytest.approx(1584 + 123 * 0.3)
    assert f(HP_MEDIUM.hF(0.12)) == pytest.approx(f(HP_MEDIUM.hL(0.12)))
    assert f(LAB_MEDIUM.hL120(0.9)) < f(LAB_MEDIUM.hL(0.9))
    assert f(HP_MEDIUM.hL120(0.999)) < f(HP_MEDIUM.hL(0.999))


# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(COLUMNS))
def test_spec_reference_steady_states(name):
    """An independent implementation's reference steady states (lab with
    feed stage 4: xD 0.888, xB 0.042; high purity: 0.999699 / 0.001510, D 94.96), and the calibrated
    lab column's (feed stage 3; docs/fidelity/calibration.md)."""
    col = COLUMNS[name]
    xs = solve_steady_state(col)
    if name == "LabColumn":
        xs4 = solve_steady_state(dataclasses.replace(col, NF=4))
        assert xs4[col.N] == pytest.approx(0.888, abs=5e-4) and xs4[0] == pytest.approx(0.042, abs=5e-4)
        assert xs[col.N] == pytest.approx(0.88955, abs=1e-5) and xs[0] == pytest.approx(0.041079, abs=1e-5)
    else:
        assert xs[col.N] == pytest.approx(0.999699, abs=2e-6) and xs[0] == pytest.approx(0.001510, abs=2e-6)
        D = float(casadi_functions(col)["outputs"](xs, list(col.inputs.values()), list(col.parameters.values()))[2])
        assert D == pytest.approx(94.96, abs=0.01)


@pytest.mark.parametrize("name", list(COLUMNS))
def test_fmu_steady_state_equals_its_python_source(name, built_fmus):
    """The generated C solves the same steady state as the CasADi model in Python (1e-10)."""
    from conftest import DIST, fmu_path

    assert not built_fmus, built_fmus
    col = COLUMNS[name]
    for inputs in ({}, {"V": col.V * 1.05}, {"F": col.F * 0.97, "eta": 0.75}):
        xs = solve_steady_state(col, inputs)
        for version in (2, 3):
            with FmuSession(fmu_path(name, version, DIST)) as s:
                s.initialize(inputs)
                got = s.get(*[f"x[{i}]" for i in range(1, col.N + 2)])
            np.testing.assert_allclose(got, xs[: col.N + 1], rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", list(COLUMNS))
def test_outputs_in_initialization_mode_are_the_initial_steady_state(name, built_fmus):
    """A master resolving connections in initialization mode reads the state the run starts from."""
    from conftest import DIST, fmu_path

    assert not built_fmus, built_fmus
    col = COLUMNS[name]
    xs = solve_steady_state(col, {"L": col.L * 1.02})
    with FmuSession(fmu_path(name, 2, DIST)) as s:
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.set(L=col.L * 1.02)
        during = s.get("xD", "xB")
        s.fmu.exitInitializationMode()
        after = s.get("xD", "xB")
    assert during == pytest.approx([xs[col.N], xs[0]], abs=1e-10)
    assert after == pytest.approx(during, abs=1e-12)


@pytest.mark.parametrize("version", [2, 3])
def test_outputs_in_initialization_mode_without_any_set(version, built_fmus):
    """Nothing set before or in initialization mode: the outputs read there are still computed
    (the steady state at the start values), not the variables' initial zeros."""
    from conftest import DIST, fmu_path

    assert not built_fmus, built_fmus
    with FmuSession(fmu_path("LabColumn", version, DIST)) as s:
        if version == 2:
            s.fmu.setupExperiment(startTime=0.0)
            s.fmu.enterInitializationMode()
        else:
            s.fmu.enterInitializationMode(startTime=0.0)
        during = s.get("xD", "xB", "D", "B")
    assert during == pytest.approx([0.889550, 0.041079, 0.10681, 0.24319], abs=1e-5)


def test_clipping_does_not_hide_nan():
    """A NaN state must come out of a step as NaN (the FMU refuses such a step); fmin/fmax-style
    clipping would turn it into 0 and report a valid-looking state."""
    for col in (LAB, HIGH_PURITY):
        fs = casadi_functions(col)
        xs = col.start_profile()
        xs[3] = math.nan
        for step in ("step_euler", "step_rk4"):
            out = np.array(fs[step](xs, list(col.inputs.values()), list(col.parameters.values()), 1e-4)).ravel()
            assert np.isnan(out).any()


# Table 3.1 normal operating ranges (the NN training ranges): the FMU must start anywhere in them
OPERATING_RANGE = {
    "LabColumn": {"F": (0.164, 0.588), "z": (0.2, 0.4), "L": (0.0321, 2.243), "V": (0.0832, 2.166)},
    "HighPurityColumn": {"F": (600.0, 1000.0), "z": (0.1, 0.14), "L": (132.82, 263.64), "V": (180.06, 375.09)},
}


@pytest.mark.parametrize("name", list(COLUMNS))
def test_steady_initialization_over_the_operating_range(name, built_fmus):
    """Every corner of the Table 3.1 operating box, at two efficiencies, initializes at a steady
    state with finite outputs."""
    import itertools

    from conftest import DIST, fmu_path

    assert not built_fmus, built_fmus
    box = OPERATING_RANGE[name]
    for values in itertools.product(*box.values(), (0.6, 1.0)):
        inputs = dict(zip(list(box) + ["eta"], values))
        with FmuSession(fmu_path(name, 2, DIST)) as s:
            s.initialize(inputs)
            out = s.get("xD", "xB", "D", "B")
        assert all(math.isfinite(v) for v in out), inputs


@pytest.mark.parametrize("col", [LAB, HIGH_PURITY], ids=lambda c: c.name)
def test_fmu_functions_equal_the_equations(col):
    """What the FMU's C is generated from (properties mapped over the stages, flat balances) computes
    the right-hand side and the outputs of column_equations bit for bit (so the explicit methods
    integrate exactly what they did when the steps were generated whole), and its sparse Jacobian
    of the extended system has the dense ODE Jacobian as Schur complement."""
    ref, fmu = casadi_functions(col), fmu_functions(col)
    u, p = list(col.inputs.values()), list(col.parameters.values())
    rng = np.random.default_rng(16)
    start = col.start_profile()
    for _ in range(5):
        xs = start * (1 + 0.2 * rng.uniform(-1, 1, col.nx))
        xs[:col.N + 1] = np.clip(xs[:col.N + 1], 0.0, 1.0)
        dx, a = (np.array(v).ravel() for v in fmu["ode"](xs, u, p))
        assert np.array_equal(dx, np.array(ref["ode"](xs, u, p)).ravel())
        assert np.array_equal(np.array(fmu["outputs"](xs, a, u, p)).ravel(), np.array(ref["outputs"](xs, u, p)).ravel())
        K = np.array(ca.densify(fmu["fjac"](xs, u, p)[2]))
        n = col.nx
        J = -(K[:n, :n] - K[:n, n:] @ np.linalg.solve(K[n:, n:], K[n:, :n]))
        J_ref = np.array(ref["jacobian"](xs, u, p))
        assert np.max(np.abs(J - J_ref)) <= 1e-11 * np.max(np.abs(J_ref))
