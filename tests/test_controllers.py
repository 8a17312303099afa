"""The controller FMUs GMC_NN and PI_FF against hand-computed steps of their laws (S1 §5.2, §6.1),
the embedded net against onnxruntime, the resource check, and closed-loop smoke tests."""
from __future__ import annotations

import shutil
import zipfile

import numpy as np
import onnx
import onnxruntime
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import DIST, fmu_path
from neurocosim.fmubuild.controller_fmus import CONTROLLER_DEFAULTS, pi_ff_parameters
from neurocosim.experiments.columns.inverse_nets import MODELS_DIR
from neurocosim.fmu_session import FmuSession
from neurocosim.master import ComponentSpec, ConnectionSpec, SystemSpec, simulate_system
from neurocosim.nn import load_onnx
from neurocosim.steady.data import converged_xy, read_csv

H = 60.0                 # controller interval, s
DT = H / 3600.0          # h
WIDE = {"Lmin": -1e30, "Lmax": 1e30, "Vmin": -1e30, "Vmax": 1e30, "dLmax": 1e30, "dVmax": 1e30}


@pytest.fixture(scope="module")
def fmus(built_fmus):
    assert not built_fmus, built_fmus
    return {v: {n: fmu_path(n, v, DIST) for n in ("GMC_NN_LabColumn", "GMC_NN_HighPurityColumn", "PI_FF",
                                                  "GMC_ETA_HighPurityColumn", "NN_MBC_LabColumn", "NN_MBC_HighPurityColumn",
                                                  "LabColumn", "HighPurityColumn", "Schedule")} for v in (2, 3)}


def lab_net():
    return load_onnx(MODELS_DIR / "LabColumn" / "inverse.onnx")[0]


def gmc_session(path, **values):
    s = FmuSession(path)
    s.initialize(values)
    return s


@pytest.mark.parametrize("version", [2, 3])
def test_gmc_manual_switch_on_and_first_moves(fmus, version):
    d = CONTROLLER_DEFAULTS["LabColumn"]
    net = lab_net()
    m = {"xD": 0.90, "xB": 0.04, "F": 0.35, "z": 0.3}
    # in mole fractions, the source's law (the lab default runs the x_D loop in the log ratio, logOffsetD)
    with gmc_session(fmus[version]["GMC_NN_LabColumn"], **m, xD_sp=0.90, xB_sp=0.04, logOffsetD=0.0) as s:
        # manual: the manual moves, and targets the net maps onto them
        assert s.get("L", "V") == [d["L_manual"], d["V_manual"]]
        s.step(H)
        xss = s.get("xD_ss", "xB_ss")
        np.testing.assert_allclose(net.forward([[0.35, 0.3, *xss]])[0], [d["L_manual"], d["V_manual"]], rtol=1e-9)
        # switch-on: bumpless, bias = targets - measured (Eqs. 5.12/5.13)
        s.set(auto=True)
        s.step(H)
        np.testing.assert_allclose(s.get("L", "V"), [d["L_manual"], d["V_manual"]], rtol=1e-9)
        bD, bB = s.get("biasD", "biasB")
        assert bD == pytest.approx(xss[0] - 0.90, abs=1e-12) and bB == pytest.approx(xss[1] - 0.04, abs=1e-12)
        # a setpoint step and new measurements: Eqs. 5.14/5.15 by hand
        s.set(xD_sp=0.93, xB_sp=0.03, xD=0.905, xB=0.041)
        s.step(H)
        refD = 0.90 + DT / (d["tauRD"] + DT) * (0.93 - 0.90)
        refB = 0.04 + DT / (d["tauRB"] + DT) * (0.03 - 0.04)
        eD, eB = refD - 0.905, refB - 0.041
        ssD = bD + 0.905 + d["K1D"] * eD + d["K2D"] * eD * DT
        ssB = bB + 0.041 + d["K1B"] * eB + d["K2B"] * eB * DT
        assert s.get("xD_ref", "xB_ref") == pytest.approx([refD, refB], abs=1e-14)
        assert s.get("xD_ss", "xB_ss") == pytest.approx([ssD, ssB], abs=1e-12)
        # the moves: each takes the other loop's target by the share crossCoupling = w (1: Eq. 5.11's
        # NN(F, z, xD_ss, xB_ss)), around the anchors a = bias + reference
        w, aD, aB = d["crossCoupling"], bD + refD, bB + refB
        L = net.forward([[0.35, 0.3, ssD, aB + w * (ssB - aB)]])[0][0]
        V = net.forward([[0.35, 0.3, aD + w * (ssD - aD), ssB]])[0][1]
        np.testing.assert_allclose(s.get("L", "V"), [L, V], rtol=1e-12)


def test_gmc_dynamic_compensation_lags_the_feed_by_hand(fmus):
    """Fig. 6.3 variant: with tauFFlag the net sees F through a backward-Euler first-order lag,
    F_f(k) = (T F_f(k-1) + dt F) / (T + dt); K1 = K2 = 0 keeps the targets at bias + x."""
    net = lab_net()
    T = 0.283
    L0, V0 = net.forward([[0.35, 0.3, 0.90, 0.04]])[0]
    with gmc_session(fmus[2]["GMC_NN_LabColumn"], xD=0.90, xB=0.04, F=0.35, z=0.3, xD_sp=0.90, xB_sp=0.04,
                     auto=True, L_manual=L0, V_manual=V0, tauFFlag=T, K1D=0.0, K2D=0.0, K1B=0.0, K2B=0.0,
                     **WIDE) as s:
        s.step(H)
        targets = s.get("xD_ss", "xB_ss")
        s.set(F=0.42)
        Ff = 0.35
        for _ in range(5):
            s.step(H)
            Ff = (T * Ff + DT * 0.42) / (T + DT)
            np.testing.assert_allclose(s.get("L", "V"), net.forward([[Ff, 0.3, *targets]])[0], rtol=1e-12)
        assert 0.2 < (Ff - 0.35) / 0.07 < 0.3      # five minutes into a 17-minute lag: a quarter of the step


def test_gmc_ratio_feedforward_around_the_net_by_hand(fmus):
    """F_ref > 0: the net is taken at F_ref and its moves scaled by F / F_ref, at switch-on (the
    start-up targets reproduce the manual moves that way) and after a feed step."""
    net = lab_net()
    Fref = 0.35
    L0, V0 = net.forward([[Fref, 0.3, 0.90, 0.04]])[0] * 0.30 / Fref
    with gmc_session(fmus[2]["GMC_NN_LabColumn"], xD=0.90, xB=0.04, F=0.30, z=0.3, xD_sp=0.90, xB_sp=0.04,
                     auto=True, L_manual=L0, V_manual=V0, F_ref=Fref, K1D=0.0, K2D=0.0, K1B=0.0, K2B=0.0,
                     **WIDE) as s:
        s.step(H)
        np.testing.assert_allclose(s.get("L", "V"), [L0, V0], rtol=1e-9)            # bumpless
        targets = s.get("xD_ss", "xB_ss")
        np.testing.assert_allclose(targets, [0.90, 0.04], atol=1e-7)               # the targets of those moves
        s.set(F=0.42)
        s.step(H)
        np.testing.assert_allclose(s.get("L", "V"), net.forward([[Fref, 0.3, *targets]])[0] * 0.42 / Fref,
                                   rtol=1e-12)


def test_gmc_limits_and_anti_windup(fmus):
    with gmc_session(fmus[2]["GMC_NN_LabColumn"], xD=0.90, xB=0.04, xD_sp=0.90, xB_sp=0.04,
                     auto=True, Lmax=0.27, dVmax=0.001) as s:
        s.step(H)                                  # switch-on
        s.set(xD_sp=0.95, xB_sp=0.02)              # purer: wants more L and V
        for _ in range(5):
            s.step(H)
        L, V = s.get("L", "V")
        assert L == 0.27                           # range limit
        assert V == pytest.approx(CONTROLLER_DEFAULTS["LabColumn"]["V_manual"] + 5 * 0.001, abs=1e-12)   # rate limit
        assert s.get("intD", "intB") == [0.0, 0.0]     # neither integral wound up behind its limit


def test_gmc_integral_holds_where_the_net_has_lost_its_gain(fmus):
    """Conditional integration on the net's gain: a persistent error drives xB_ss down (K1 = 0, so
    xB_ss = b + xB + K2·I); the integral stops at the first target where dV/dxB_ss has fallen below
    gainFloor of its value at the centre of the training range, and runs again when the error
    turns back toward the centre."""
    net = load_onnx(MODELS_DIR / "HighPurityColumn" / "inverse.onnx")[0]
    F, z = 800.0, 0.12
    L0, V0 = net.forward([[F, z, 0.999, 0.001]])[0]
    floor, K2B = 0.25, 50.0
    centre = (0.9990, 0.0010)                                   # of the Table 3.1 training ranges

    def ratio(xB_ss):                                           # dV/dxB_ss at the target / at the centre
        g = net.input_jacobian([[F, z, xD_ss, xB_ss], [F, z, *centre]])[:, 1, 3]
        return g[0] / g[1]

    with gmc_session(fmus[2]["GMC_NN_HighPurityColumn"], F=F, z=z, xD=0.999, xB=0.001, xD_sp=0.999, xB_sp=0.001,
                     auto=True, L_manual=L0, V_manual=V0, K1D=0.0, K2D=0.0, K1B=0.0, K2B=K2B, gainFloor=floor,
                     tauRB=0.0, **WIDE) as s:
        s.step(H)                                              # switch-on at the nominal point
        s.set(xB=0.003)                                        # error -0.002 for as long as it takes
        history = []
        for _ in range(200):
            s.step(H)
            history.append(s.get("intB", "xB_ss"))
            if len(history) > 2 and history[-1][0] == history[-2][0]:
                break
        (I_held, xB_ss), xD_ss = history[-1], s.get("xD_ss")[0]
        assert len(history) < 200 and history[0][0] < 0          # it integrated, then held
        step = K2B * -0.002 * DT                                # the increment refused
        assert ratio(xB_ss) < floor <= ratio(xB_ss - step)      # the first target below the floor
        assert xB_ss < 0.0005 - 0.001                           # beyond the old box: the net still answered there
        s.set(xB=0.0)                                           # error +0.001: back toward the centre
        s.step(H)
        assert s.get("intB")[0] == pytest.approx(I_held + 0.001 * DT, abs=1e-15)


def test_gmc_tolerates_meaningless_measurements(fmus):
    with gmc_session(fmus[2]["GMC_NN_LabColumn"], xD=0.90, xB=0.04, auto=True) as s:
        s.step(H)
        s.set(xB=-0.05, xD=1.2)                    # garbage, as in Fig. 6.1d: outputs stay bounded
        s.step(H)
        L, V = s.get("L", "V")
        assert np.isfinite(L) and np.isfinite(V)
        d = CONTROLLER_DEFAULTS["LabColumn"]
        assert d["Lmin"] <= L <= d["Lmax"] and d["Vmin"] <= V <= d["Vmax"]


@pytest.mark.parametrize("column", ["LabColumn", "HighPurityColumn"])
def test_embedded_net_equals_onnxruntime_on_the_test_set(fmus, column):
    """K1 = K2 = 0 and no limits: xD_ss = bias + xD, so each step evaluates the net at a point of
    the test set; the FMU's L, V equal onnxruntime's to 1e-6 (relative)."""
    assert_fmu_evaluates(fmus[2][f"GMC_NN_{column}"], MODELS_DIR / column / "inverse.onnx", column)


def foreign_copy(net, path):
    """The lab net as another tool would export it: MatMul/Add/Tanh, scaling as plain Mul/Add
    constants, no neurocosim metadata."""
    W1, b1, W2, b2 = net.unpack()
    lo, hi = net.input_ranges[:, 0], net.input_ranges[:, 1]
    olo, ohi = net.output_ranges[:, 0], net.output_ranges[:, 1]
    c = lambda v, n: onnx.numpy_helper.from_array(np.asarray(v, dtype=np.float64), n)
    inits = [c([2.0 / (hi - lo)], "a"), c([-2.0 * lo / (hi - lo) - 1.0], "b"), c(W1.T, "W1t"), c(b1, "b1"),
             c(W2.T, "W2t"), c(b2, "b2"), c([0.5 * (ohi - olo)], "oc"), c([olo + 0.5 * (ohi - olo)], "od"),
             onnx.numpy_helper.from_array(np.array([1, 1], dtype=np.int64), "parts")]
    ops = [("Concat", ["F", "z", "xD", "xB"], ["x"], {"axis": 1}), ("Mul", ["x", "a"], ["xa"], {}),
           ("Add", ["xa", "b"], ["xs"], {}), ("MatMul", ["xs", "W1t"], ["h0"], {}), ("Add", ["h0", "b1"], ["h1"], {}),
           ("Tanh", ["h1"], ["h"], {}), ("MatMul", ["h", "W2t"], ["o0"], {}), ("Add", ["o0", "b2"], ["o1"], {}),
           ("Tanh", ["o1"], ["o"], {}), ("Mul", ["o", "oc"], ["y0"], {}), ("Add", ["y0", "od"], ["y"], {}),
           ("Split", ["y", "parts"], ["L", "V"], {"axis": 1})]
    io = lambda n: onnx.helper.make_tensor_value_info(n, onnx.TensorProto.DOUBLE, ["batch", 1])
    graph = onnx.helper.make_graph([onnx.helper.make_node(o, i, out, **a) for o, i, out, a in ops], "user_net",
                                   [io(n) for n in ("F", "z", "xD", "xB")], [io("L"), io("V")], inits)
    model = onnx.helper.make_model(graph, opset_imports=[onnx.helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save_model(model, str(path))
    return path


def test_determinant_check_finds_where_the_full_inverse_has_the_wrong_sign(tmp_path):
    """The lab net's det d(L, V)/d(xD_ss, xB_ss) is >= 0 (a column's is < 0) in about 14 % of its training box
    (docs/results.md); at the w it reports the partial inverse keeps det < 0 on the grid, just above it not."""
    import itertools

    from neurocosim.fmubuild.controller_fmus import DET_GRID, determinant_check

    onnx_path = MODELS_DIR / "LabColumn" / "inverse.onnx"
    wrong, w_max = determinant_check(onnx_path)
    assert 0.10 < wrong < 0.20 and 0.9 < w_max < 1.0
    net = lab_net()
    grid = np.array(list(itertools.product(*(np.linspace(lo, hi, DET_GRID) for lo, hi in net.input_ranges))))
    J = net.input_jacobian(grid)
    det = lambda w: J[:, 0, 2] * J[:, 1, 3] - w * w * J[:, 0, 3] * J[:, 1, 2]      # noqa: E731
    assert np.all(det(0.999 * w_max) < 0) and np.any(det(1.001 * w_max) >= 0)
    assert np.mean(det(1.0) >= 0) > 0.05                              # the full inverse's sign is wrong in places
    assert determinant_check(foreign_copy(net, tmp_path / "user.onnx")) is None     # no training box known


def test_build_gmc_around_a_users_net(tmp_path):
    """`neurocosim build-gmc` takes an ONNX file from another tool (only the names F, z, xD, xB ->
    L, V in common with ours): the FMU it builds evaluates that graph as onnxruntime does."""
    from typer.testing import CliRunner
    from neurocosim.cli import app

    user = foreign_copy(lab_net(), tmp_path / "user.onnx")
    run = CliRunner().invoke(app, ["build-gmc", "--onnx", str(user), "--column", "LabColumn", "--name", "UserGMC",
                                   "--fmi", "2", "--dist", str(tmp_path / "dist")])
    assert run.exit_code == 0, run.output
    assert_fmu_evaluates(tmp_path / "dist" / "fmi2" / "UserGMC.fmu", user, "LabColumn")


def assert_fmu_evaluates(fmu, onnx_file, column):
    """The GMC FMU's L, V equal onnxruntime's for the test set of `column` (K1 = K2 = 0, no limits:
    xD_ss = bias + xD, and crossCoupling 1, so each step evaluates the net at a test point)."""
    X, _ = converged_xy(read_csv(MODELS_DIR / column / "test.csv"))
    sess = onnxruntime.InferenceSession(str(onnx_file), providers=["CPUExecutionProvider"])
    ref = np.hstack(sess.run(["L", "V"], {n: X[:, [k]] for k, n in enumerate(("F", "z", "xD", "xB"))}))
    d = CONTROLLER_DEFAULTS[column]
    # manual moves the net reproduces exactly, so that no MV offset is taken at switch-on
    L0, V0 = np.hstack(sess.run(["L", "V"], {n: np.array([[d[n]]]) for n in ("F", "z", "xD", "xB")}))[0]
    with gmc_session(fmu, xD=d["xD"], xB=d["xB"], auto=True, L_manual=L0, V_manual=V0,
                     K1D=0.0, K2D=0.0, K1B=0.0, K2B=0.0, crossCoupling=1.0, **WIDE) as s:
        s.step(H)
        bD, bB = s.get("biasD", "biasB")
        got = []
        for F, z, xD, xB in X:
            s.set(F=F, z=z, xD=xD - bD, xB=xB - bB, xD_sp=xD - bD, xB_sp=xB - bB)
            s.step(H)
            got.append(s.get("L", "V"))
    np.testing.assert_allclose(np.array(got), ref, rtol=1e-6)
    print(f"\n{column}: max relative difference FMU vs onnxruntime {np.max(np.abs(np.array(got) / ref - 1)):.2e}")


def test_gmc_refuses_a_foreign_network(fmus, tmp_path):
    """The FMU checks resources/inverse.onnx against the net it was built for."""
    assert_refuses_foreign_and_missing_net(fmus[2]["GMC_NN_LabColumn"], "inverse.onnx", tmp_path)


def assert_refuses_foreign_and_missing_net(path, resource, tmp_path):
    """Instantiating the FMU with resources/<resource> swapped for the high-purity column's net
    fails with a log naming the SHA-256 and the rebuild; with the file gone, naming the read."""
    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzipped)
    shutil.copy(MODELS_DIR / "HighPurityColumn" / resource, unzipped / "resources" / resource)
    md = read_model_description(str(path))
    for expected in (("SHA-256", "rebuild"), ("cannot read",)):
        if expected == ("cannot read",):
            (unzipped / "resources" / resource).unlink()
        messages = []
        slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier=md.coSimulation.modelIdentifier)
        with pytest.raises(Exception):
            _instantiate_logged(slave, messages)
        assert any(all(w in m for w in expected) for m in messages), messages


def _instantiate_logged(slave, messages):
    from neurocosim.master.component import fmi2_callbacks

    records = []
    cb = fmi2_callbacks(records)
    try:
        slave.instantiate(callbacks=cb)
    finally:
        messages.extend(r.message for r in records)


@pytest.mark.parametrize("version", [2, 3])
def test_pi_ff_feedforward_switch_on_and_velocity_form(fmus, version):
    d = CONTROLLER_DEFAULTS["LabColumn"]
    with gmc_session(fmus[version]["PI_FF"], xD=0.90, xB=0.04, F=0.40, z=0.32, xD_sp=0.90, xB_sp=0.04) as s:
        s.step(H)
        Lff = 0.40 / d["F0"] * (d["L0"] + d["kLz"] * (0.32 - d["z0"]))
        Vff = 0.40 / d["F0"] * (d["V0"] + d["kVz"] * (0.32 - d["z0"]))
        assert s.get("L_ff", "V_ff") == pytest.approx([Lff, Vff], rel=1e-14)
        assert s.get("L", "V") == [d["L_manual"], d["V_manual"]]
        s.set(auto=True)
        s.step(H)                                              # bumpless switch-on
        assert s.get("L", "V") == pytest.approx([d["L_manual"], d["V_manual"]], rel=1e-14)
        s.set(xD_sp=0.93, xB_sp=0.03, xD=0.905, xB=0.041)
        s.step(H)
        refD = 0.90 + DT / (d["tauRD"] + DT) * 0.03
        refB = 0.04 + DT / (d["tauRB"] + DT) * -0.01
        eD, eB = refD - 0.905, refB - 0.041
        L = d["L_manual"] + d["KcD"] * (eD + DT / d["tauID"] * eD)
        V = d["V_manual"] + d["KcB"] * (eB + DT / d["tauIB"] * eB)
        assert s.get("L", "V") == pytest.approx([L, V], rel=1e-12)
        s.step(H)                                              # velocity form: only the integral moves
        refD2 = refD + DT / (d["tauRD"] + DT) * (0.93 - refD)
        eD2 = refD2 - 0.905
        L2 = L + d["KcD"] * ((eD2 - eD) + DT / d["tauID"] * eD2)
        assert s.get("L")[0] == pytest.approx(L2, rel=1e-12)


def test_pi_ff_anti_windup(fmus):
    with gmc_session(fmus[2]["PI_FF"], xD=0.90, xB=0.04, auto=True, Lmax=0.27) as s:
        s.step(H)
        s.set(xD_sp=0.99)
        for _ in range(30):
            s.step(H)
        assert s.get("L")[0] == 0.27
        s.set(xD_sp=0.90, xD=0.95)                  # now far above: L must leave the limit at once
        s.step(H)
        assert s.get("L")[0] < 0.27


def _closed_loop(fmus, controller, column, params, hours, sp):
    d = CONTROLLER_DEFAULTS[column]
    system = SystemSpec("loop", [
        ComponentSpec("ctrl", fmus[2][controller], {**params, "auto": True, "xD_sp": sp[0], "xB_sp": sp[1]}),
        ComponentSpec("column", fmus[2][column], {"L": d["L_manual"], "V": d["V_manual"]}),
    ], [ConnectionSpec("ctrl", "L", "column", "L"), ConnectionSpec("ctrl", "V", "column", "V"),
        ConnectionSpec("column", "xD", "ctrl", "xD"), ConnectionSpec("column", "xB", "ctrl", "xB")])
    return simulate_system(system, stop_time=hours * 3600.0, step_size=H,
                           output=["column.xD", "column.xB", "ctrl.L", "ctrl.V"])


@pytest.mark.parametrize("controller", ["GMC_NN_LabColumn", "PI_FF"])
def test_closed_loop_lab_settles_at_the_setpoints(fmus, controller):
    """15 h of the lab column under each controller from the Table 6.1 open-loop start (L 0.26,
    V 0.37), switched on at once with the Table 3.1 compositions as setpoints (no PV tracking)."""
    r = _closed_loop(fmus, controller, "LabColumn", {} if controller != "PI_FF" else pi_ff_parameters("LabColumn"),
                     15.0, (0.92, 0.025))
    assert abs(r["column.xD"][0] - 0.92) > 0.01                      # starts away from the setpoint
    last = r["time"] > 12 * 3600.0
    assert np.max(np.abs(r["column.xD"][last] - 0.92)) < 2e-3
    assert np.max(np.abs(r["column.xB"][last] - 0.025)) < 2e-3


@pytest.mark.parametrize("controller", ["GMC_NN_LabColumn", "PI_FF"])
def test_setpoint_inputs_rule_in_automatic(fmus, controller):
    """In automatic the setpoints in effect are the inputs from the switch-on (no hidden PV hold);
    the reference trajectory starts at the measurement and moves toward them; in manual the
    setpoints in effect follow the measurements."""
    with gmc_session(fmus[2][controller], xD=0.88, xB=0.02, xD_sp=0.92, xB_sp=0.025) as s:
        s.step(H)
        assert s.get("xD_op", "xB_op") == [0.88, 0.02]          # manual: tracking the measurements
        s.set(auto=True)
        s.step(H)
        assert s.get("xD_op", "xB_op") == [0.92, 0.025]
        assert s.get("xD_ref", "xB_ref") == [0.88, 0.02]        # bumpless: the reference starts at the PV
        s.step(H)
        ref = s.get("xD_ref")[0]
        assert 0.88 < ref < 0.92                               # and moves toward the input
        s.set(xD_sp=0.91)
        s.step(H)
        assert s.get("xD_op")[0] == 0.91


def _constant_setpoint_wiring(fmus, controller, column, params, sp, t_on_h, hours, plant=None):
    """The wiring a user starts with: plant and controller, constant setpoint inputs from t = 0,
    the controller switched to automatic at t_on_h by a Schedule (Boolean channel); plant: more start
    values of the column."""
    d = CONTROLLER_DEFAULTS[column]
    switch = {"n[1]": 2, "mode[1]": 0, "t[1,1]": 0.0, "v[1,1]": 0.0, "t[1,2]": t_on_h * 3600.0, "v[1,2]": 1.0}
    system = SystemSpec("wired", [
        ComponentSpec("switch", fmus[2]["Schedule"], switch),
        ComponentSpec("ctrl", fmus[2][controller], {**params, "xD_sp": sp[0], "xB_sp": sp[1]}),
        ComponentSpec("column", fmus[2][column], {"L": d["L_manual"], "V": d["V_manual"], **(plant or {})}),
    ], [ConnectionSpec("switch", "b[1]", "ctrl", "auto"),
        ConnectionSpec("ctrl", "L", "column", "L"), ConnectionSpec("ctrl", "V", "column", "V"),
        ConnectionSpec("column", "xD", "ctrl", "xD"), ConnectionSpec("column", "xB", "ctrl", "xB")])
    return simulate_system(system, stop_time=hours * 3600.0, step_size=H,
                           output=["column.xD", "column.xB", "ctrl.L", "ctrl.V"])


@pytest.mark.parametrize("controller, column, sp, tol", [
    ("GMC_NN_LabColumn", "LabColumn", (0.92, 0.025), 2e-3), ("PI_FF", "LabColumn", (0.92, 0.025), 2e-3),
    ("GMC_NN_HighPurityColumn", "HighPurityColumn", (0.999, 0.001), 2e-4),
    ("PI_FF", "HighPurityColumn", (0.999, 0.001), 2e-4),
    ("NN_MBC_LabColumn", "LabColumn", (0.92, 0.025), 2e-3),
    ("NN_MBC_HighPurityColumn", "HighPurityColumn", (0.999, 0.001), 2e-4)])
def test_a_constant_setpoint_is_reached_with_default_parameters(fmus, controller, column, sp, tol):
    """Issue 15: wired as a user wires them (constant setpoints from t = 0, automatic at 10 h), every
    controller FMU reaches its setpoints with its default parameters (PI_FF: the column's values)."""
    params = pi_ff_parameters(column) if controller == "PI_FF" and column != "LabColumn" else {}
    hours = 30.0 if column == "LabColumn" else 60.0
    r = _constant_setpoint_wiring(fmus, controller, column, params, sp, 10.0, hours)
    before = r["time"] <= 10 * 3600.0
    assert max(abs(r["column.xD"][before][-1] - sp[0]), abs(r["column.xB"][before][-1] - sp[1])) > 2 * tol  # away
    last = r["time"] > (hours - 3) * 3600.0
    assert np.max(np.abs(r["column.xD"][last] - sp[0])) < tol, controller
    assert np.max(np.abs(r["column.xB"][last] - sp[1])) < tol, controller


@pytest.mark.parametrize("controller", ["GMC_NN_HighPurityColumn", "GMC_ETA_HighPurityColumn"])
def test_high_purity_gmc_recovers_a_switch_on_far_below_the_setpoint(fmus, controller):
    """High purity, feed composition 0.11 (inside the nets' 0.10-0.14, below the nominal 0.12) under the
    open-loop moves: x_D is at 0.954 when the GMC is switched on toward 0.999 / 0.001. With the defaults
    (the x_D law in the shifted log ratio, logOffsetD 0.002, and crossCoupling 0.75 / 0.25) the setpoints
    are reached. In the source's form (mole fractions, the full inverse) the x_D target passes 1.0, the
    net answers with L, V at its corner and x_D stays near 0.72 (docs/results.md, high-purity GMC defaults)."""
    sp, plant = (0.999, 0.001), {"z": 0.11}
    r = _constant_setpoint_wiring(fmus, controller, "HighPurityColumn", {}, sp, 10.0, 30.0, plant)
    at_on = r["column.xD"][r["time"] <= 10 * 3600.0][-1]
    assert at_on < 0.96
    last = r["time"] > 27 * 3600.0
    assert np.max(np.abs(r["column.xD"][last] - sp[0])) < 2e-4
    assert np.max(np.abs(r["column.xB"][last] - sp[1])) < 2e-4
    source = _constant_setpoint_wiring(fmus, controller, "HighPurityColumn", {"logOffsetD": 0.0, "crossCoupling": 1.0},
                                       sp, 10.0, 30.0, plant)
    assert np.mean(source["column.xD"][last]) < 0.8


def test_gmc_switch_on_is_bumpless_even_outside_the_nets_range(fmus):
    """High purity: no targets make the net give the open-loop L = 180, V = 258 (the design model
    needs more boilup); the rest is kept as a constant MV offset, so the first move is still the
    current one, and a warning says so."""
    from neurocosim.master.component import Component

    comp = Component("gmc", fmus[2]["GMC_NN_HighPurityColumn"])
    try:
        comp.instantiate(logging_on=True)
        comp.set_values({"xD": 0.9995, "xB": 0.0011, "auto": True})
        comp.enter_initialization(0.0, None)
        comp.exit_initialization()
        comp.do_step(H)
        port = comp.port(["L", "V"], "real")
        comp.read(port)
        assert list(port.values) == pytest.approx([180.0, 258.0], rel=1e-12)
        assert any("kept as MV offsets" in r.message for r in comp.log), [str(r) for r in comp.log]
    finally:
        comp.close()


@pytest.mark.parametrize("name", ["PI_FF", "GMC_NN_LabColumn", "NN_MBC_LabColumn"])
def test_a_move_held_at_a_bound_for_an_hour_is_logged_once_per_stretch(fmus, name):
    """L pinned (Lmin = Lmax) under an x_D error the loop cannot remove: one warning after 1 h at the
    bound, none more while it stays at a bound, and a new one in the next stretch (after manual)."""
    from neurocosim.master.component import Component

    comp = Component("c", fmus[2][name])
    try:
        comp.instantiate(logging_on=True)
        comp.set_values({"F": 0.35, "z": 0.3, "xD": 0.90, "xB": 0.04, "xD_sp": 0.90, "xB_sp": 0.04,
                         "Lmin": 0.26, "Lmax": 0.26, "auto": True})
        comp.enter_initialization(0.0, None)
        comp.exit_initialization()

        def bound_warnings():
            return sum("sat at a bound" in r.message for r in comp.log)

        comp.do_step(H)                                 # switch-on at the measurements: no error yet
        comp.set_values({"xD_sp": 0.93})                # asks for more reflux than L = 0.26
        for k in range(50):
            comp.do_step(H)
        assert bound_warnings() == 0                    # < 1 h at the bound (GMC: from the switch-on on)
        for k in range(120):
            comp.do_step(H)
        assert bound_warnings() == 1                    # logged once in the next 2 h
        comp.set_values({"xD_sp": 0.90, "xD": 0.93})    # now it wants less: still at the (same) bound
        for k in range(30):
            comp.do_step(H)
        assert bound_warnings() == 1                    # the other bound, the same stretch
        comp.set_values({"auto": False})                # manual: the stretch ends
        for k in range(5):
            comp.do_step(H)
        comp.set_values({"auto": True, "xD_sp": 0.95})
        for k in range(70):
            comp.do_step(H)
        assert bound_warnings() == 2
    finally:
        comp.close()
