"""NARX_Inverse's predictive mode (beyond the sources; fmus/controller/narx_inverse.c): the cost it
minimises against one computed here from the forward net, bounded commands, refused settings and
inputs, the forward net's resource check, and the static error on the motor FMU."""
from __future__ import annotations

import shutil
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import DIST, assert_initialization_refused, fmu_path
from neurocosim.experiments.motor.identification import MODEL_DIR
from neurocosim.fmu_session import FmuSession
from neurocosim.nn import load_onnx
from neurocosim.nn.narx import forward_lags

H = 0.025
MPC = {"predictive": True, "withIntegral": False}


@pytest.fixture(scope="module")
def path(built_fmus):
    assert not built_fmus, built_fmus
    return fmu_path("NARX_Inverse", 2, DIST)


def start(path, name):
    return float(next(v.start for v in read_model_description(str(path)).modelVariables if v.name == name))


def one_step(fwd, yh, uh) -> float:
    """The forward net's prediction from the past speeds yh and commands uh, newest first (as many as its lags)."""
    ny, nu = forward_lags(fwd)
    return float(fwd.forward([list(yh[:ny]) + list(uh[:nu])])[0, 0])


def predicted(fwd, yh, uh, u, n, inside=0.0, offset=0.0) -> np.ndarray:
    """The predictive mode's recursion for the command u held n samples, from the predictor's speeds yh (y_k,
    y_k-1, ...) and the commands uh (u_k-1, ...): `inside` added in the recursion, `offset` to every output."""
    ny, nu = forward_lags(fwd)
    ya, ua, out = list(yh[:ny]), list(uh[:nu]), []
    for _ in range(n):
        ua = [u] + ua[:-1]
        ya = [one_step(fwd, ya, ua) + inside] + ya[:-1]
        out.append(ya[0] + offset)
    return np.array(out)


def test_off_by_default(path):
    """The FMU's defaults stay NARX_G: the predictive mode is a setting."""
    md = read_model_description(str(path))
    assert next(v.start for v in md.modelVariables if v.name == "predictive") == "false"


def test_first_sample_minimises_the_stated_cost(path):
    """One held command (mpcBlocks = 1), no governor, at the first sample: the predictor's state is the
    measurement (mpcObserverGain 1), d_hat = (1 - exp(-h / tauFilter)) (y - f(yS, yS, uS, uS)), the
    reference over the horizon speedStart for the d - 1 samples before r; mpcCost is the cost
    sum (f-recursion + d_hat - ref)^2 + (u - uStart)^2 / mpcMoveScale^2 of the command given, and no
    command nearby costs less."""
    fwd = load_onnx(MODEL_DIR / "forward.onnx")[0]
    d = int(load_onnx(MODEL_DIR / "inverse.onnx")[1]["horizon_samples"])
    n, scale, tau = int(start(path, "mpcHorizon")), start(path, "mpcMoveScale"), start(path, "tauFilter")
    y_start, u_start, y, r = 1000.0, 6.6, 1003.0, 1100.0
    ny, nu = forward_lags(fwd)
    d_hat = -np.expm1(-H / tau) * (y - one_step(fwd, [y_start] * ny, [u_start] * nu))
    ref = [y_start] * (d - 1) + [r] * (n - d + 1)

    def cost(u):
        ys = predicted(fwd, [y] + [y_start] * (ny - 1), [u_start] * nu, u, n, d_hat)
        return float(np.sum((ys - ref) ** 2)) + ((u - u_start) / scale) ** 2

    with FmuSession(path) as s:
        s.initialize({**MPC, "withGovernor": False, "mpcBlocks": 1, "speedStart": y_start, "uStart": u_start})
        s.set(speed_ref=r, speed=y)
        s.step(H)
        u = s.get("u")[0]
        assert s.get("d_hat")[0] == pytest.approx(d_hat, rel=1e-9)
        assert s.get("mpcCost")[0] == pytest.approx(cost(u), rel=1e-9)
    assert u_start < u < 10.0                                   # the speed is to rise
    for du in (-1e-2, -1e-3, 1e-3, 1e-2):
        assert cost(u + du) >= cost(u) * (1.0 - 1e-6)


@pytest.mark.parametrize("limits", [{}, {"uMin": 2.0, "uMax": 6.0}])
def test_command_stays_inside_its_limits(path, limits):
    lo, hi = limits.get("uMin", 0.0), limits.get("uMax", 10.0)
    with FmuSession(path) as s:
        # the speed is held whatever the command: the governed reference must not wait for it
        s.initialize({**MPC, "speedStart": 700.0, "uStart": 4.7, "refLeadHorizons": 0.0, **limits})
        seen = []
        for r, y in [(3000.0, 700.0)] * 20 + [(-500.0, 1400.0)] * 20 + [(700.0, 700.0)] * 10:
            s.set(speed_ref=r, speed=y)
            s.step(H)
            seen.append(s.get("u")[0])
    assert min(seen) >= lo and max(seen) <= hi
    assert max(seen) == hi and min(seen) == lo                  # both limits reached, neither passed


@pytest.mark.parametrize("settings", [{"withPID": True}, {"withIMC": True}, {"mpcBlocks": 7},
                                      {"mpcHorizon": 81}, {"mpcObserverGain": 1.5}, {"mpcIterations": 0},
                                      {"tauBiasRecursion": -1.0}, {"mpcGainFloor": 0.1, "mpcFallbackTau": 0.0},
                                      {"tauBiasSlow": -1.0}, {"tauBiasSlow": 1.0, "biasJump": -1.0}])
def test_bad_settings_refused(path, settings):
    assert_initialization_refused(path, {**MPC, **settings})


def test_non_finite_reference_refused_with_a_message(path):
    from neurocosim.master.component import fmi2_callbacks

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    records = []
    with FmuSession(path) as s:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=s.unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier)
        slave.instantiate(callbacks=fmi2_callbacks(records))
        slave.setupExperiment(startTime=0.0)
        slave.setBoolean([vr["predictive"], vr["withIntegral"]], [True, False])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for bad in (float("nan"), float("inf")):
            with pytest.raises(Exception):
                slave.setReal([vr["speed_ref"]], [bad])
        assert sum("speed_ref" in r.message for r in records) >= 2
        slave.setReal([vr["speed_ref"], vr["speed"]], [1000.0, 990.0])
        slave.doStep(0.0, H)                                    # still usable, the command finite
        assert 0.0 <= slave.getReal([vr["u"]])[0] <= 10.0
        slave.terminate()
        slave.freeInstance()


@pytest.mark.parametrize("defect, message", [("missing", "forward.onnx"), ("foreign", "SHA-256")])
def test_forward_net_resource_checked(path, tmp_path, defect, message):
    """The forward net travels as resources/forward.onnx, checked like the inverse net: missing, or
    another net under its name, the instance is refused with a message."""
    from neurocosim.master.component import fmi2_callbacks

    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzipped)
    if defect == "missing":
        (unzipped / "resources" / "forward.onnx").unlink()
    else:
        shutil.copy(MODEL_DIR / "inverse.onnx", unzipped / "resources" / "forward.onnx")
    md = read_model_description(str(path))
    records = []
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception):
        slave.instantiate(callbacks=fmi2_callbacks(records))
    assert any(message in r.message for r in records)


@pytest.mark.parametrize("speed, load", [(1000.0, 0.0), (800.0, 0.3)])
def test_no_static_error_on_the_motor(path, speed, load):
    """On the motor FMU (noise-free) at a constant reference, with and without a load the nets were not
    identified with, the speed ends within 0.05 rpm (0.005 %) of the reference after 20 s (the bias's last
    part decays with tauBiasSlow, 2 s); the direct inverse under the load does not (the model offset the
    bias d_hat removes)."""
    motor = fmu_path("InductionMotorDrive", 2, DIST)

    def last_speed(settings):
        with FmuSession(path) as c, FmuSession(motor) as m:
            c.initialize(settings)
            m.initialize({})
            y = m.get("speed")[0]
            for _ in range(int(round(20.0 / H))):
                c.set(speed_ref=speed, speed=y)
                c.step(H)
                m.set(u=c.get("u")[0], tau_load=load)
                m.step(H)
                y = m.get("speed")[0]
            return y

    assert abs(last_speed(MPC) - speed) < 0.05
    if load > 0.0:
        assert abs(last_speed({"withIntegral": False, "withGovernor": False}) - speed) > 5.0


def test_prediction_errors_of_the_forward_net():
    """experiments.motor.prediction: on speeds the forward net itself generated every error is 0 (to
    rounding) and the alignment found is the identification's; a disturbance on the speeds shows up."""
    from neurocosim.experiments.motor.prediction import prediction_errors

    fwd = load_onnx(MODEL_DIR / "forward.onnx")[0]
    m = max(forward_lags(fwd))
    rng = np.random.default_rng(5)
    u = np.repeat(rng.uniform(3.0, 9.0, 20), 15)
    y = np.zeros(u.size)
    y[:m] = 600.0
    for k in range(m, u.size):
        y[k] = one_step(fwd, y[k - 1::-1], u[k - 1::-1])
    t = H * np.arange(u.size)
    exact = prediction_errors({"time": t, "motor.speed": y, "controller.u": u}, 10)
    assert exact["shift"] == 0.0 and exact["one_step_rms"] < 1e-9 and exact["max"] < 1e-9
    disturbed = y + 5.0 * np.sin(2 * np.pi * t / 0.7)
    off = prediction_errors({"time": t, "motor.speed": disturbed, "controller.u": u}, 10)
    assert off["one_step_rms"] > 0.5 and off["max"] > 1.0 and off["rms"] <= off["max"]


def test_correction_not_integrated_into_a_saturated_command(path):
    """withIntegral in the predictive mode: at the upper limit with the speed below the reference the
    correction holds; the same error with the command inside its limits integrates (the ageing bias filter off:
    it holds the correction for its first tauBiasSlow - tauFilter, test_correction_holds_while_the_bias_filter_is_young)."""
    d = int(load_onnx(MODEL_DIR / "inverse.onnx")[1]["horizon_samples"])

    def corrections(u_max):
        with FmuSession(path) as s:
            s.initialize({**MPC, "withIntegral": True, "withGovernor": False, "scheduledCorrection": False,
                          "uMax": u_max, "speedStart": 1000.0, "uStart": min(u_max, 6.7), "tauBiasSlow": 0.0})
            out = []
            for _ in range(d + 5):
                s.set(speed_ref=1010.0, speed=1000.0)
                s.step(H)
                out.append((s.get("u")[0], s.get("correction")[0]))
            return out

    held = corrections(2.0)
    assert all(u == 2.0 and z == 0.0 for u, z in held)
    free = corrections(10.0)
    assert all(u < 10.0 for u, _ in free) and free[-1][1] > 0.0


@pytest.mark.parametrize("hold", [0.0, 4.5])
def test_limit_hold(path, hold):
    """mpcLimitHold (default 4.5 rpm): a last command at its limit stays there while r(t_k) - y_k (the
    reference of d samples ago) still exceeds the hold, however low the reference ahead. The command reaches
    uMax against a reference 100 rpm above the speed; then the reference input drops to 500 rpm, the
    prediction asks for less command at once, and only the hold keeps it for the d samples the old reference
    is still r(t_k)."""
    d = int(load_onnx(MODEL_DIR / "inverse.onnx")[1]["horizon_samples"])
    assert start(path, "mpcLimitHold") == 4.5
    with FmuSession(path) as s:
        s.initialize({**MPC, "withGovernor": False, "uMax": 7.0, "uStart": 7.0, "speedStart": 1000.0,
                      "mpcLimitHold": hold})
        for _ in range(d + 2):
            s.set(speed_ref=1100.0, speed=1000.0)
            s.step(H)
        assert s.get("u") == [7.0]
        dropped = []
        for _ in range(d + 2):
            s.set(speed_ref=500.0, speed=1000.0)
            s.step(H)
            dropped.append(s.get("u")[0])
    if hold > 0.0:
        assert dropped[:d] == [7.0] * d and dropped[d] < 7.0     # held while r(t_k) = 1100 rpm, then free
    else:
        assert dropped[0] < 7.0


def test_bias_split_output_offset_is_not_amplified(path):
    """tauBiasRecursion > 0 (the bias split), at the first sample: d_s = (1 - exp(-h / tauBiasRecursion)) d_hat
    is inside the recursion, d_o = d_hat - d_s added to every predicted output and not fed back. mpcCost is
    that cost by hand; the same d_hat all in the recursion (the default form) costs measurably otherwise:
    there a bias moves the prediction's end by about d / (1 - a1 - a2), the net's persistence, here by d_o."""
    fwd = load_onnx(MODEL_DIR / "forward.onnx")[0]
    d = int(load_onnx(MODEL_DIR / "inverse.onnx")[1]["horizon_samples"])
    n, scale, tau, tau_s = int(start(path, "mpcHorizon")), start(path, "mpcMoveScale"), start(path, "tauFilter"), 2.0
    assert start(path, "tauBiasRecursion") == 0.0                # the default: all of d_hat in the recursion
    y_start, u_start, y, r = 1000.0, 6.6, 1020.0, 1000.0
    ny, nu = forward_lags(fwd)
    d_hat = -np.expm1(-H / tau) * (y - one_step(fwd, [y_start] * ny, [u_start] * nu))
    d_s = -np.expm1(-H / tau_s) * d_hat
    ref = [y_start] * (d - 1) + [r] * (n - d + 1)
    yh, uh = [y] + [y_start] * (ny - 1), [u_start] * nu

    def prediction(u, inside, offset):
        return predicted(fwd, yh, uh, u, n, inside, offset)

    def cost(u, inside, offset):
        return float(np.sum((prediction(u, inside, offset) - ref) ** 2) + ((u - u_start) / scale) ** 2)

    with FmuSession(path) as s:
        s.initialize({**MPC, "withGovernor": False, "mpcBlocks": 1, "speedStart": y_start, "uStart": u_start,
                      "tauBiasRecursion": tau_s})
        s.set(speed_ref=r, speed=y)
        s.step(H)
        u = s.get("u")[0]
        assert s.get("d_hat")[0] == pytest.approx(d_hat, rel=1e-9)
        assert s.get("mpcCost")[0] == pytest.approx(cost(u, d_s, d_hat - d_s), rel=1e-9)
    # the output offset shifts every prediction by exactly d_o; the same bias in the recursion by more at the end
    shift_out = prediction(u, d_s, d_hat - d_s) - prediction(u, d_s, 0.0)
    shift_in = prediction(u, d_hat, 0.0) - prediction(u, d_s, 0.0)
    assert np.allclose(shift_out, d_hat - d_s, rtol=1e-12)
    assert shift_in[0] == pytest.approx(d_hat - d_s, rel=1e-9)   # the one-step prediction is the same either way
    assert shift_in[-1] > 2.0 * shift_out[-1] > 0.0              # the net's persistence
    assert abs(cost(u, d_hat, 0.0) - cost(u, d_s, d_hat - d_s)) > 1e-3 * cost(u, d_s, d_hat - d_s)


def test_ageing_bias_filter_follows_its_rule(path):
    """tauBiasSlow > tauFilter (the ageing bias filter): d_hat is the net's one-step error y_k - p_k filtered with a
    time constant that grows by h per sample from tauFilter up to tauBiasSlow; a filter of the same error with
    tauFilter, d_fast, runs beside it, and when the two part by more than biasJump d_hat is set to d_fast and the
    time constant to tauFilter again. Replayed here sample by sample from the applied commands (the predictor's
    state is the measurement, mpcObserverGain 1): noise about 1000 rpm, then a 30-rpm jump of the speed."""
    fwd = load_onnx(MODEL_DIR / "forward.onnx")[0]
    ny, nu = forward_lags(fwd)
    tau, slow, jump, y_start, u_start = start(path, "tauFilter"), 1.0, 2.0, 1000.0, 6.6
    assert tau < slow
    gain = lambda t: -np.expm1(-H / t)
    rng = np.random.default_rng(7)
    speeds = np.concatenate([1000.0 + 4.5 * rng.standard_normal(40), 1030.0 + 4.5 * rng.standard_normal(10)])
    yh, uh, d_hat, d_fast, tau_k, taus, restarts = [y_start] * ny, [u_start] * nu, 0.0, 0.0, tau, [], []
    with FmuSession(path) as s:
        s.initialize({**MPC, "withGovernor": False, "speedStart": y_start, "uStart": u_start,
                      "tauBiasSlow": slow, "biasJump": jump})
        for k, y in enumerate(speeds):
            s.set(speed_ref=1000.0, speed=float(y))
            s.step(H)
            e1 = y - one_step(fwd, yh, uh)
            d_fast += gain(tau) * (e1 - d_fast)
            d_hat += gain(tau_k) * (e1 - d_hat)                   # tau_k = tauFilter + the time since the restart
            taus.append(tau_k)
            if abs(d_fast - d_hat) > jump:
                d_hat, tau_k = d_fast, tau
                restarts.append(k)
            else:
                tau_k = min(tau_k + H, slow)
            assert s.get("d_hat")[0] == pytest.approx(d_hat, rel=1e-9, abs=1e-9), k
            yh, uh = [float(y)] + yh[:-1], [s.get("u")[0]] + uh[:-1]
    assert max(taus) == slow                                        # it aged to tauBiasSlow ...
    assert any(k >= 40 for k in restarts)                           # ... and the jump made it young again
    assert 40 <= min(k for k in restarts if k >= 40) <= 42


def test_correction_holds_while_the_bias_filter_is_young(path):
    """The integral correction (withIntegral) does not integrate while the ageing bias filter is young (tau_k <
    tauBiasSlow: the first (tauBiasSlow - tauFilter) / h samples, and as long after a restart): with the filter off
    it moves at the first sample, with the defaults it stays 0 that long, then takes up the static error."""
    slow, tau = start(path, "tauBiasSlow"), start(path, "tauFilter")
    assert slow > tau                                               # the predictive mode's default: on
    young = int(round((slow - tau) / H))

    def corrections(settings):
        with FmuSession(path) as s:
            s.initialize({"predictive": True, "withIntegral": True, "withGovernor": False, "speedStart": 1000.0,
                          "uStart": 6.6, **settings})
            out = []
            for _ in range(200):
                s.set(speed_ref=1000.0, speed=997.0)
                s.step(H)
                out.append(s.get("correction")[0])
            return np.array(out)

    assert corrections({"tauBiasSlow": 0.0})[0] != 0.0
    z = corrections({})
    assert np.all(z[:young] == 0.0) and z[-1] > 0.0


def test_sensitivity_check_falls_back_to_an_integral_step(path):
    """The sensitivity check (beyond the sources): where the forward net's mean answer over the horizon
    to a raised command (at the chosen commands or at the last one held) is below mpcGainFloor x the
    full-scale gain (1500 rpm / 10 V), the command is u(t-1) + h / mpcFallbackTau (r_g(t+1) - y) /
    (150 rpm/V) and mpcFallback is set. A floor no net reaches forces it at the first sample (r_g(t+1)
    = speedStart: the reference history before r); the default floor leaves the committed net's optimum
    there (test_first_sample_minimises_the_stated_cost)."""
    y_start, u_start, y = 1000.0, 6.6, 990.0
    tau = start(path, "mpcFallbackTau")
    d = int(load_onnx(MODEL_DIR / "inverse.onnx")[1]["horizon_samples"])
    assert d > 1 and tau == pytest.approx(d * H) and start(path, "mpcGainFloor") == 0.1

    def first(settings):
        with FmuSession(path) as s:
            s.initialize({**MPC, "withGovernor": False, "speedStart": y_start, "uStart": u_start, **settings})
            s.set(speed_ref=1100.0, speed=y)
            s.step(H)
            return s.get("u")[0], s.get("mpcFallback")[0]

    u, fell_back = first({"mpcGainFloor": 100.0})
    assert fell_back and u == pytest.approx(u_start + H / tau * (y_start - y) / 150.0, rel=1e-12)
    u, fell_back = first({"mpcGainFloor": 100.0, "mpcFallbackTau": 0.1, "uMax": 6.61})
    assert fell_back and u == 6.61                                # the step is clamped to the limits
    u, fell_back = first({})
    assert not fell_back and u > u_start + 0.05                  # the optimum: the speed is to rise to 1100 rpm


@pytest.fixture(scope="module")
def lagged_path(tmp_path_factory):
    """NARX_Inverse around the committed inverse net and a forward net of 4 speed and 3 command lags (more than
    S3 Eq. 28's 2 + 2), fitted briefly on the committed identification data: the FMU takes the regressor's
    lags from the net's input names."""
    from neurocosim.experiments.motor.seeds import build_controller
    from neurocosim.nn.narx import forward_inputs, forward_regressors, narx_net, train_marquardt
    from neurocosim.nn.onnx_export import save_onnx

    folder = tmp_path_factory.mktemp("lagged")
    rows = np.loadtxt(MODEL_DIR / "identification.csv", delimiter=",", skiprows=1)[:2000]
    lags = (4, 3)
    template = narx_net(forward_inputs(lags), ("rpm",) * 4 + ("V",) * 3, [(0.0, 1500.0)] * 4 + [(0.0, 10.0)] * 3,
                        "speed", "rpm", (0.0, 1500.0), 5)
    net = train_marquardt(template, *forward_regressors(rows[:, 2], rows[:, 1], lags), restarts=1, seed=1,
                          max_iterations=30)[0]
    save_onnx(net, folder / "forward.onnx", {"model": "test forward net, lags (4, 3)"})
    shutil.copy(MODEL_DIR / "inverse.onnx", folder / "inverse.onnx")
    return build_controller(folder / "inverse.onnx", folder), net


def test_forward_net_with_more_lags(lagged_path):
    """With a (4, 3)-lag forward net the predictor's state holds 4 past outputs and 3 past commands: over 10
    samples of a constant reference (no governor, one held command) d_hat and mpcCost are the ones computed
    here from the net — the observer with gain 1, its bias filter (tauFilter alone), the cost of the given command
    over the horizon from the shifted histories — and the predictive mode's state survives a get/set round trip."""
    path, fwd = lagged_path
    d = int(load_onnx(MODEL_DIR / "inverse.onnx")[1]["horizon_samples"])
    n, scale, tau = int(start(path, "mpcHorizon")), start(path, "mpcMoveScale"), start(path, "tauFilter")
    g = -np.expm1(-H / tau)
    y_start, u_start, r = 900.0, 6.0, 1000.0
    ys = 900.0 + 12.0 * np.arange(10) + 3.0 * np.sin(np.arange(10))
    yh, uh, d_hat, refs = [y_start] * 4, [u_start] * 3, 0.0, [y_start] * d

    def cost(u, yh, uh, ref):
        return float(np.sum((predicted(fwd, yh, uh, u, n, d_hat) - ref) ** 2)) + ((u - uh[0]) / scale) ** 2

    with FmuSession(path) as s:
        s.initialize({**MPC, "withGovernor": False, "mpcBlocks": 1, "speedStart": y_start, "uStart": u_start,
                      "tauBiasSlow": 0.0})
        for k, y in enumerate(ys):
            if k == 5:
                state, t_state = s.fmu.getFMUstate(), s.time
            s.set(speed_ref=r, speed=y)
            s.step(H)
            innovation = y - (one_step(fwd, yh, uh) + d_hat)
            d_hat += g * innovation
            yh = [y] + yh[:-1]                                     # observer gain 1: ym_k = y_k
            ref = [refs[j - d] for j in range(1, d)] + [r] * (n - d + 1)     # r given d - j samples ago
            u = s.get("u")[0]
            assert s.get("d_hat")[0] == pytest.approx(d_hat, rel=1e-9, abs=1e-9)
            assert s.get("mpcCost")[0] == pytest.approx(cost(u, yh, uh, ref), rel=1e-9)
            uh = [u] + uh[:-1]
            refs = refs[1:] + [r]
        last = s.get("u")[0]
        s.fmu.setFMUstate(state)
        s.fmu.freeFMUstate(state)
        s.time = t_state
        for y in ys[5:]:
            s.set(speed_ref=r, speed=y)
            s.step(H)
        assert s.get("u")[0] == last                                    # the histories are in the FMU state
