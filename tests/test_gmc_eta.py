"""GMC_ETA (the efficiency-adaptive GMC, S1 §8.4.8) against onnxruntime and hand-computed steps: the
embedded nets A (efficiency estimator) and B (efficiency-aware inverse), the declared filter of the
estimate, the manual estimate from net B and the switch-on it gives, the constant-setpoint wiring of both columns, the estimate following a plant efficiency
step, bad input, the resource check of both nets, the committed nets and their data."""
from __future__ import annotations

import numpy as np
import onnxruntime
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.columns.eta_nets import ETA_RANGE, eta_xy
from neurocosim.experiments.columns.inverse_nets import MODELS_DIR
from neurocosim.fmu_session import FmuSession
from neurocosim.fmubuild.controller_fmus import CONTROLLER_DEFAULTS, ETA_DEFAULTS
from neurocosim.master import ComponentSpec, ConnectionSpec, SystemSpec, simulate_system
from test_controllers import _constant_setpoint_wiring, assert_refuses_foreign_and_missing_net

H = 60.0
DT = H / 3600.0
COLUMNS = ("LabColumn", "HighPurityColumn")
WIDE = {"Lmin": 1e-6, "Lmax": 1e30, "Vmin": 1e-6, "Vmax": 1e30, "dLmax": 1e30, "dVmax": 1e30}


@pytest.fixture(scope="module")
def fmus(built_fmus):
    assert not built_fmus, built_fmus
    return {n: fmu_path(n, 2, DIST) for n in ("GMC_ETA_LabColumn", "GMC_ETA_HighPurityColumn", "LabColumn",
                                               "HighPurityColumn", "Schedule")}


def session(path, **values):
    s = FmuSession(path)
    s.initialize(values)
    return s


def onnx_net(column, name, inputs, outputs):
    sess = onnxruntime.InferenceSession(str(MODELS_DIR / column / name), providers=["CPUExecutionProvider"])

    def f(*cols):
        X = np.atleast_2d(np.column_stack(cols))
        return np.hstack(sess.run(list(outputs), {n: X[:, [k]] for k, n in enumerate(inputs)}))
    return f


def net_a(column):
    return onnx_net(column, "eta_estimator.onnx", ("F", "z", "xD", "xB", "L", "V"), ("eta",))


def net_b(column):
    return onnx_net(column, "inverse_eta.onnx", ("F", "z", "xD", "xB", "eta"), ("L", "V"))


@pytest.mark.parametrize("column", COLUMNS)
def test_embedded_nets_equal_onnxruntime(fmus, column):
    """Manual, filter off (tauEta 0), net A in manual (etaStartFromInverse false): at each test point
    (F, z, xD, xB, L, V) the raw estimate is net A's, clipped to the trained range, to 1e-9. Net B: with the estimate frozen at eta0 = 0.8
    (tauEta 1e12 h) and the manual moves B(F, z, xD, xB, 0.8) of onnxruntime, the start-up targets
    the FMU solves on its embedded B make onnxruntime's B give those moves to 1e-6 (at 90 % of the
    points at least: a few lie where the solve stops at its margin)."""
    XA, _, _, _ = eta_xy(MODELS_DIR / column / "eta_test.csv", column)
    XA = XA[:: max(1, len(XA) // 40)]
    a, b = net_a(column), net_b(column)
    ref = np.clip(a(*XA.T)[:, 0], *ETA_RANGE)
    got = []
    with session(fmus[f"GMC_ETA_{column}"], tauEta=0.0, etaStartFromInverse=False, **WIDE) as s:
        for F, z, xD, xB, L, V in XA:
            s.set(F=F, z=z, xD=xD, xB=xB, L_manual=L, V_manual=V)
            s.step(H)                          # applies the moves
            s.step(H)                          # estimates from them
            raw, hat = s.get("etaRaw", "etaHat")
            got.append(raw)
            assert hat == raw
    np.testing.assert_allclose(got, ref, atol=1e-9, rtol=0)
    solved = 0
    with session(fmus[f"GMC_ETA_{column}"], tauEta=1e12, eta0=0.8, **WIDE) as s:
        for F, z, xD, xB, _, _ in XA:
            L, V = b(F, z, xD, xB, 0.8)[0]
            s.set(F=F, z=z, xD=xD, xB=xB, L_manual=L, V_manual=V)
            s.step(H)
            hat, sD, sB = s.get("etaHat", "xD_ss", "xB_ss")
            assert hat == pytest.approx(0.8, abs=1e-9)
            solved += bool(np.all(np.abs(b(F, z, sD, sB, hat)[0] / [L, V] - 1) < 1e-6))
    assert solved >= 0.9 * len(XA), (solved, len(XA))


def test_estimate_filter_is_the_declared_first_order_lag(fmus):
    """Constant measurements and moves: etaHat_k = raw + (eta0 - raw) (tau / (tau + dt))^k."""
    col = "LabColumn"
    tau, eta0 = 0.5, 0.95
    with session(fmus[f"GMC_ETA_{col}"], tauEta=tau, eta0=eta0, F=0.35, z=0.3, xD=0.9, xB=0.03,
                 L_manual=0.3, V_manual=0.42, etaStartFromInverse=False) as s:
        s.step(H)                               # the first step estimates from the moves at initialization
        raw = s.get("etaRaw")[0]
        assert raw == pytest.approx(np.clip(net_a(col)(0.35, 0.3, 0.9, 0.03, 0.3, 0.42)[0, 0], *ETA_RANGE), abs=1e-12)
        for k in range(2, 30):
            s.step(H)
            expected = raw + (eta0 - raw) * (tau / (tau + DT)) ** k
            assert s.get("etaHat")[0] == pytest.approx(expected, abs=1e-12)


def _moves_misfit(column, point, L, V, eta):
    eta = np.asarray(eta, dtype=float)
    out = net_b(column)(*(np.full(eta.shape, v) for v in point), eta)
    return (out[:, 0] / L - 1) ** 2 + (out[:, 1] / V - 1) ** 2


@pytest.mark.parametrize("column", COLUMNS)
def test_manual_estimate_from_the_inverse_is_the_efficiency_net_b_gives_the_moves_at(fmus, column):
    """etaStartFromInverse, manual, filter off: with moves B(x, eta*) of onnxruntime the raw estimate
    is eta* (where B reproduces them exactly; 90 % of the points at least, a few have a second exact
    efficiency); with moves off net B by 30 % in L the estimate's misfit is the least of a 2001-point
    grid over the nets' range, to 1e-9."""
    XA, _, _, _ = eta_xy(MODELS_DIR / column / "eta_test.csv", column)
    XA = XA[:: max(1, len(XA) // 25)]
    b = net_b(column)
    grid = np.linspace(*ETA_RANGE, 2001)
    exact = 0
    with session(fmus[f"GMC_ETA_{column}"], tauEta=0.0, etaStartFromInverse=True, **WIDE) as s:
        for k, (F, z, xD, xB, _, _) in enumerate(XA):
            eta_star = 0.55 + 0.4 * (k % 5) / 4
            L, V = b(F, z, xD, xB, eta_star)[0]
            s.set(F=F, z=z, xD=xD, xB=xB, L_manual=L, V_manual=V)
            s.step(H)
            s.step(H)
            exact += abs(s.get("etaRaw")[0] - eta_star) < 1e-5
            s.set(L_manual=1.3 * L)
            s.step(H)
            s.step(H)
            raw = s.get("etaRaw")[0]
            point = (F, z, xD, xB)
            assert _moves_misfit(column, point, 1.3 * L, V, [raw])[0] <= np.min(
                _moves_misfit(column, point, 1.3 * L, V, grid)) + 1e-9
    assert exact >= 0.9 * len(XA), (exact, len(XA))


def test_switch_on_bias_holds_only_what_the_efficiency_does_not_explain(fmus):
    """Lab, a test point where net A's efficiency is more than 0.05 from the one net B gives the moves
    at: with etaStartFromInverse (the lab's default) the switch-on targets are the measurements, bias
    below 1e-5; with net A in manual the same switch-on carries a bias (docs/gmc-eta.md)."""
    column = "LabColumn"
    assert ETA_DEFAULTS[column]["etaStartFromInverse"] == 1.0
    XA, _, _, _ = eta_xy(MODELS_DIR / column / "eta_test.csv", column)
    a, b = net_a(column), net_b(column)
    eta_star = 0.7
    LV = b(*XA[:, :4].T, np.full(len(XA), eta_star))
    gap = np.abs(np.clip(a(*XA[:, :4].T, LV[:, 0], LV[:, 1])[:, 0], *ETA_RANGE) - eta_star)
    k = int(np.argmax(gap))
    assert gap[k] > 0.05, gap[k]
    F, z, xD, xB = XA[k, :4]
    L, V = LV[k]
    biases = {}
    for from_inverse in (True, False):
        with session(fmus[f"GMC_ETA_{column}"], tauEta=0.0, etaStartFromInverse=from_inverse, F=F, z=z, xD=xD,
                     xB=xB, xD_sp=xD, xB_sp=xB, L_manual=L, V_manual=V, **WIDE) as s:
            for _ in range(3):
                s.step(H)
            s.set(auto=True)
            s.step(H)
            biases[from_inverse] = np.abs(s.get("biasD", "biasB"))
            assert s.get("L", "V") == pytest.approx([L, V], rel=1e-6)      # bumpless either way
    assert np.all(biases[True] < 1e-5), biases
    assert np.max(biases[False]) > 1e-3, biases


@pytest.mark.parametrize("column, sp, tol", [("LabColumn", (0.92, 0.025), 2e-3),
                                             ("HighPurityColumn", (0.999, 0.001), 2e-4)])
def test_a_constant_setpoint_is_reached_with_default_parameters(fmus, column, sp, tol):
    """Issue 15: constant setpoints from t = 0, automatic at 10 h, default parameters."""
    controller = f"GMC_ETA_{column}"
    hours = 30.0 if column == "LabColumn" else 60.0
    r = _constant_setpoint_wiring({2: fmus}, controller, column, {}, sp, 10.0, hours)
    before = r["time"] <= 10 * 3600.0
    assert max(abs(r["column.xD"][before][-1] - sp[0]), abs(r["column.xB"][before][-1] - sp[1])) > 2 * tol
    last = r["time"] > (hours - 3) * 3600.0
    assert np.max(np.abs(r["column.xD"][last] - sp[0])) < tol
    assert np.max(np.abs(r["column.xB"][last] - sp[1])) < tol


def _efficiency_step(fmus, column, sp, eta_before, eta_after, t_step_h, hours):
    d = CONTROLLER_DEFAULTS[column]
    sched = {"n[1]": 2, "mode[1]": 0, "t[1,1]": 0.0, "v[1,1]": 0.0, "t[1,2]": 5 * 3600.0, "v[1,2]": 1.0,
             "n[2]": 2, "mode[2]": 0, "t[2,1]": 0.0, "v[2,1]": eta_before, "t[2,2]": t_step_h * 3600.0,
             "v[2,2]": eta_after}
    system = SystemSpec("eta_step", [
        ComponentSpec("sched", fmus["Schedule"], sched),
        ComponentSpec("ctrl", fmus[f"GMC_ETA_{column}"], {"xD_sp": sp[0], "xB_sp": sp[1]}),
        ComponentSpec("column", fmus[column], {"L": d["L_manual"], "V": d["V_manual"]}),
    ], [ConnectionSpec("sched", "b[1]", "ctrl", "auto"), ConnectionSpec("sched", "y[2]", "column", "eta"),
        ConnectionSpec("ctrl", "L", "column", "L"), ConnectionSpec("ctrl", "V", "column", "V"),
        ConnectionSpec("column", "xD", "ctrl", "xD"), ConnectionSpec("column", "xB", "ctrl", "xB")])
    return simulate_system(system, stop_time=hours * 3600.0, step_size=H,
                           output=["column.xD", "column.xB", "ctrl.etaHat", "ctrl.L", "ctrl.V"])


ETA_STEP_TOL = 0.06         # |change of the estimate - change of the plant's efficiency| after settling


def test_estimate_follows_a_plant_efficiency_step(fmus):
    """Lab column in automatic at its setpoints; the plant's tray efficiency steps from 0.80 to 0.65
    at 15 h. 15 h later the estimate has moved by the step within ETA_STEP_TOL (the design model is
    not the plant: the estimate's level carries their mismatch, its change tracks the plant's), and
    the setpoints are held."""
    sp = (0.92, 0.025)
    r = _efficiency_step(fmus, "LabColumn", sp, 0.80, 0.65, 15.0, 30.0)
    t = r["time"] / 3600.0
    before = r["ctrl.etaHat"][np.argmin(np.abs(t - 15.0))]
    after = r["ctrl.etaHat"][-1]
    assert abs((after - before) - (0.65 - 0.80)) < ETA_STEP_TOL, (before, after)
    last = t > 27.0
    assert np.max(np.abs(r["column.xD"][last] - sp[0])) < 2e-3
    assert np.max(np.abs(r["column.xB"][last] - sp[1])) < 2e-3


def test_bad_input_is_logged_and_never_crashes(fmus):
    from neurocosim.master.component import Component

    d = CONTROLLER_DEFAULTS["LabColumn"]
    comp = Component("eta", fmus["GMC_ETA_LabColumn"])
    try:
        comp.instantiate(logging_on=True)
        comp.set_values({"F": 0.35, "z": 0.3, "xD": 0.9, "xB": 0.03, "auto": True})
        comp.enter_initialization(0.0, None)
        comp.exit_initialization()
        for values in ({"xD_sp": 1.5, "xB_sp": -0.2}, {"xD": 1.2, "xB": -0.05}, {"F": 0.0}, {"F": -1.0, "z": 2.0}):
            comp.set_values(values)
            comp.do_step(H)
            port = comp.port(["L", "V", "etaHat"], "real")
            comp.read(port)
            L, V, eta = port.values
            assert np.isfinite(L) and np.isfinite(V)
            assert d["Lmin"] <= L <= d["Lmax"] and d["Vmin"] <= V <= d["Vmax"]
            assert ETA_RANGE[0] <= eta <= ETA_RANGE[1]
        messages = [r.message for r in comp.log]
        assert any("setpoints" in m and "outside [0, 1]" in m for m in messages), messages
        assert any("physically meaningless" in m for m in messages), messages
    finally:
        comp.close()
    with session(fmus["GMC_ETA_LabColumn"]) as s:
        with pytest.raises(Exception):
            s.set(xD=float("nan"))                      # refused by the glue, not passed on
        with pytest.raises(Exception):
            s.set(F=float("inf"))


@pytest.mark.parametrize("resource", ["eta_estimator.onnx", "inverse_eta.onnx"])
def test_refuses_a_foreign_or_missing_network(fmus, tmp_path, resource):
    assert_refuses_foreign_and_missing_net(fmus["GMC_ETA_LabColumn"], resource, tmp_path)


def test_stress_and_the_loop_ssps_take_gmc_eta():
    from neurocosim.experiments.columns.closed_loop_ssp import VARIANT_TESTS, controller_fmu
    from neurocosim.experiments.columns.stress import parse_controller

    assert parse_controller("GMC_ETA[tauEta=2]") == ("GMC_ETA", {"tauEta": 2.0})
    assert [controller_fmu("GMC_ETA", c) for c in COLUMNS] == ["GMC_ETA_LabColumn", "GMC_ETA_HighPurityColumn"]
    assert {t for t, c in VARIANT_TESTS if c == "GMC_ETA"} == {"6.1", "6.2", "6.3", "6.4"}
    assert set(ETA_DEFAULTS) == set(COLUMNS)


@pytest.mark.parametrize("column", COLUMNS)
def test_committed_nets_come_from_the_committed_data(column):
    """Both nets were trained on the committed CSVs (SHA-256 in their metadata); net A estimates the
    test set's efficiencies (between the training levels) to a mean |error| below 0.03, and net B has
    the design model's diagonal gain directions (dL/dxD > 0, dV/dxB < 0) at 90 % of the test points
    (committed: lab 100 %, high purity 91 %)."""
    from neurocosim.nn import load_onnx
    from neurocosim.steady.data import file_sha256

    for name in ("eta_estimator.onnx", "inverse_eta.onnx"):
        _, meta = load_onnx(MODELS_DIR / column / name)
        for k in ("eta_train", "eta_selection", "eta_test"):
            assert meta[f"{k}_sha256"] == file_sha256(MODELS_DIR / column / f"{k}.csv")
    XA, YA, XB, _ = eta_xy(MODELS_DIR / column / "eta_test.csv", column)
    err = np.abs(np.clip(net_a(column)(*XA.T), *ETA_RANGE) - YA)
    assert err.mean() < 0.03, err.mean()
    _, meta = load_onnx(MODELS_DIR / column / "inverse_eta.onnx")
    assert meta["wrong_sign_gains_test"] <= 0.10


@pytest.mark.parametrize("column", COLUMNS)
def test_net_b_gain_directions_are_the_design_datas(column):
    """The directions net B's restart is chosen by (eta_nets.B_GAIN_SIGNS, D_GAIN_SIGNS) are the design
    model's own: on the factorial training grid each holds at >= 98 % of the steps one level apart; the
    one left out, d(V - L)/dxB < 0 on the lab column, is contradicted at 40 % and more (measured 110 of 242)."""
    from neurocosim.experiments.columns.eta_nets import B_GAIN_SIGNS, B_INPUTS, D_GAIN_SIGNS, grid_step_signs

    _, _, XB, YB = eta_xy(MODELS_DIR / column / "eta_train.csv", column)
    steps = grid_step_signs(XB, YB)
    chosen = [f"d{'LV'[o]}/d{B_INPUTS[i]}" for o, i, _ in B_GAIN_SIGNS]
    chosen += [f"d(V-L)/d{B_INPUTS[i]}" for i, _ in D_GAIN_SIGNS[column]]
    for name in chosen:
        against, total = steps[name]
        assert total >= 100 and against <= 0.02 * total, (name, against, total)
    for name in set(steps) - set(chosen):
        against, total = steps[name]
        assert against >= 0.4 * total, (name, against, total)
    assert set(steps) - set(chosen) == ({"d(V-L)/dxB"} if column == "LabColumn" else set())


def test_log_scaled_net_b_is_at_its_bound_only_near_it(fmus):
    """The lab's net B has log-scaled outputs (eta_nets.B_OUTPUT_SCALING): its tanh reaches the lower
    bound L 0.034, V 0.084 lbmol/h only far below the linear range's bottom 1 % (0.055, 0.104), so the
    bound check is made in ln L, ln V (gmc_law.h GMC_OUT_LOG). At F 0.164, z 0.2, x_D 0.875, x_B 0.07 the
    net asks for L 0.042, V 0.094: free, not at the bound (the linear margin said both were)."""
    from neurocosim.fmubuild.controller_fmus import gmc_law_defines, output_bounds

    b = MODELS_DIR / "LabColumn" / "inverse_eta.onnx"
    assert gmc_law_defines(b, "LabColumn")["GMC_OUT_LOG"] == "1"
    assert gmc_law_defines(MODELS_DIR / "LabColumn" / "inverse.onnx", "LabColumn")["GMC_OUT_LOG"] == "0"
    (l_lo, l_hi), (v_lo, v_hi) = output_bounds(b)
    point = dict(F=0.164, z=0.2, xD=0.875, xB=0.07)
    L, V = net_b("LabColumn")(*point.values(), 0.75)[0]
    assert l_lo + 0.01 * (l_hi - l_lo) > L > np.exp(np.log(l_lo) + 0.01 * np.log(l_hi / l_lo))
    assert v_lo + 0.01 * (v_hi - v_lo) > V > np.exp(np.log(v_lo) + 0.01 * np.log(v_hi / v_lo))
    with session(fmus["GMC_ETA_LabColumn"], **point, xD_sp=0.875, xB_sp=0.07, auto=True, L_manual=L,
                 V_manual=V, tauEta=1e6, **WIDE) as s:
        for _ in range(5):
            s.step(H)
            assert s.get("L", "V") == pytest.approx([L, V], rel=1e-6)
            assert s.get("L_atBound", "V_atBound") == [False, False]
        s.set(xD=0.80, xB=0.004)                   # far too pure asked for: the targets run, the net tops out
        for _ in range(120):
            s.step(H)
        assert s.get("L_atBound", "V_atBound") == [True, True]
