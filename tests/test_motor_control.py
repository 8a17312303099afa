"""The NARX_Inverse controller FMU against hand-computed samples of its law (S3 §4, S2 Fig. 15,
the parallel PID), its resource check, and the R1–R5 motor tests as SSPs (experiments.motor.control)."""
from __future__ import annotations

import shutil
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import DIST, assert_initialization_refused, assert_tuning_reproduced, fmu_path
from neurocosim.experiments.motor import control as mc
from neurocosim.experiments.motor.identification import MODEL_DIR
from neurocosim.fmu_session import FmuSession
from neurocosim.nn import load_onnx

H = 0.025


@pytest.fixture(scope="module")
def paths(built_fmus):
    assert not built_fmus, built_fmus
    return {v: fmu_path("NARX_Inverse", v, DIST) for v in (2, 3)}


def inverse_net():
    return load_onnx(MODEL_DIR / "inverse.onnx")[0]


def horizon():
    return int(load_onnx(MODEL_DIR / "inverse.onnx")[1]["horizon_samples"])


def start_value(path, name):
    return float(next(v.start for v in read_model_description(str(path)).modelVariables if v.name == name))


@pytest.mark.parametrize("version", [2, 3])
def test_direct_inverse_samples(paths, version):
    """u_k = clamp(NN(r, y_k, y_k-1, u_k-1)), starting from speedStart and uStart."""
    net = inverse_net()
    with FmuSession(paths[version]) as s:
        s.initialize({"speedStart": 10.0, "uStart": 1.0, "withIntegral": False, "withGovernor": False})
        assert s.get("u") == [1.0]
        u = 1.0
        y_prev = 10.0
        for r, y in ((1390.0, 20.0), (1390.0, 60.0), (700.0, 650.0)):
            s.set(speed_ref=r, speed=y)
            s.step(H)
            expected = float(np.clip(net.forward([[r, y, y_prev, u]])[0, 0], 0.0, 10.0))
            assert s.get("u_nn")[0] == pytest.approx(float(net.forward([[r, y, y_prev, u]])[0, 0]), rel=1e-12)
            assert s.get("u")[0] == pytest.approx(expected, rel=1e-12, abs=1e-12)
            u, y_prev = expected, y


def test_parallel_pid_samples(paths):
    """withPID: u = clamp(NN + Kp (e + I/Ti + Td (e - e_prev)/h)), I += e h; at a limit the
    integral keeps only changes back into range."""
    net = inverse_net()
    Kp, Ti, Td = 0.003, 0.4, 0.01
    with FmuSession(paths[2]) as s:
        s.initialize({"withPID": True, "withIntegral": False, "Kp": Kp, "Ti": Ti, "Td": Td, "uStart": 5.0,
                      "speedStart": 700.0, "withGovernor": False})
        u, y_prev, integral, e_prev = 5.0, 700.0, 0.0, 0.0
        for r, y in ((760.0, 700.0), (760.0, 720.0)):
            s.set(speed_ref=r, speed=y)
            s.step(H)
            e = r - y
            integral += e * H
            upid = Kp * (e + integral / Ti + Td * (e - e_prev) / H)
            expected = float(np.clip(net.forward([[r, y, y_prev, u]])[0, 0] + upid, 0.0, 10.0))
            assert s.get("u_pid")[0] == pytest.approx(upid, rel=1e-12)
            assert s.get("integral")[0] == pytest.approx(integral, rel=1e-12)
            assert s.get("u")[0] == pytest.approx(expected, rel=1e-12)
            u, y_prev, e_prev = expected, y, e
        # far below the reference with uMax = u: saturated, the integral stops growing
        s.set(speed_ref=1390.0, speed=0.0)
        s.step(H)
        assert s.get("u") == [10.0]
        held = s.get("integral")[0]
        s.step(H)
        assert s.get("integral")[0] == held


def test_integral_correction_samples(paths):
    """withIntegral (the default), one value (scheduledCorrection off), no governor: z += h/tauCorrection
    (r(t_k) - y_k), r(t_k) the reference input of d samples earlier (speedStart before the first
    sample), and u = clamp(NN(r + z, y, y_1, u_1))."""
    net, d = inverse_net(), horizon()
    tau = start_value(paths[2], "tauCorrection")
    assert tau == pytest.approx(2 * d * H)
    assert next(v.start for v in read_model_description(str(paths[2])).modelVariables if v.name == "withIntegral") == "true"
    refs = [1000.0 + 3.0 * k for k in range(d + 6)]
    with FmuSession(paths[2]) as s:
        s.initialize({"speedStart": 990.0, "uStart": 6.6, "withGovernor": False, "scheduledCorrection": False})
        z, u, y_prev, history = 0.0, 6.6, 990.0, [990.0] * d
        for k, r in enumerate(refs):
            y = 990.0 + 0.5 * k
            s.set(speed_ref=r, speed=y)
            s.step(H)
            z += H / tau * (history[-1] - y)
            expected = float(np.clip(net.forward([[r + z, y, y_prev, u]])[0, 0], 0.0, 10.0))
            assert s.get("correction")[0] == pytest.approx(z, rel=1e-12, abs=1e-12)
            assert s.get("u")[0] == pytest.approx(expected, rel=1e-12)
            history = [r] + history[:-1]
            u, y_prev = expected, y
        assert z > 0.0                        # the delayed reference is above the speed


@pytest.mark.parametrize("window", [0.0, 5.0, 20.0])
def test_correction_window(paths, window):
    """correctionWindow: the correction integrates only while |r(t_k) - y_k| is within it (0: within
    correctionMax), and stays bounded by correctionMax. An error of 10 rpm: held at a 5-rpm window,
    integrated at 20 rpm and at the default (correctionMax 75 rpm)."""
    d = horizon()
    assert start_value(paths[2], "correctionWindow") == 0.0 and start_value(paths[2], "correctionMax") == 75.0
    with FmuSession(paths[2]) as s:
        s.initialize({"speedStart": 1000.0, "uStart": 6.6, "withGovernor": False, "scheduledCorrection": False,
                      "correctionWindow": window})
        for _ in range(d + 5):
            s.set(speed_ref=1010.0, speed=1000.0)
            s.step(H)
        z = s.get("correction")[0]
    tau = start_value(paths[2], "tauCorrection")
    assert z == (0.0 if window == 5.0 else pytest.approx(5 * H / tau * 10.0, rel=1e-12))


@pytest.mark.parametrize("scheduled", [False, True])
@pytest.mark.parametrize("limit", ["upper", "lower"])
def test_correction_does_not_integrate_into_a_saturated_command(paths, limit, scheduled):
    """At a command limit the correction is held when the error pushes further into it, and
    moves as soon as the error turns back; inside the limits the same error integrates (one value
    or scheduled: at a constant reference both move by h/tauCorrection (r - y) a sample)."""
    d = horizon()
    up = limit == "upper"
    mode = {"withGovernor": False, "scheduledCorrection": scheduled}
    limits = {"uMax": 2.0} if up else {"uMin": 9.0}
    r, y = (1010.0, 1000.0) if up else (990.0, 1000.0)       # |e| = 10 rpm, inside correctionMax
    with FmuSession(paths[2]) as s:
        s.initialize({"speedStart": 1000.0, "uStart": 2.0 if up else 9.0, **limits, **mode})
        for _ in range(d + 5):
            s.set(speed_ref=r, speed=y)
            s.step(H)
            assert (s.get("u_nn")[0] > 2.0) if up else (s.get("u_nn")[0] < 9.0)    # the net asks beyond
            assert s.get("u") == [2.0 if up else 9.0]
            assert s.get("correction") == [0.0]
        # the error turns back into range: the correction moves at once
        s.set(speed_ref=y - 10.0 if up else y + 10.0, speed=y)
        for _ in range(d + 1):
            s.step(H)
        assert (s.get("correction")[0] < 0.0) if up else (s.get("correction")[0] > 0.0)
    with FmuSession(paths[2]) as s:
        s.initialize({"speedStart": 1000.0, "uStart": 6.7, **mode})
        for _ in range(d + 5):
            s.set(speed_ref=r, speed=y)
            s.step(H)
        assert 0.0 < s.get("u")[0] < 10.0
        # the first d samples compare speedStart with the speed (0); then 5 samples of r - y
        assert s.get("correction")[0] == pytest.approx(5 * H / start_value(paths[2], "tauCorrection") * (r - y),
                                                       rel=1e-12)


def _closed_loop(path, with_integral, load, stop=8.0, speed=1000.0):
    """The controller FMU on the motor FMU (noise-free), constant reference; the last speed."""
    d = horizon()
    motor = fmu_path("InductionMotorDrive", 2, DIST)
    with FmuSession(path) as c, FmuSession(motor) as m:
        c.initialize({"withIntegral": with_integral})
        m.initialize({})
        y = m.get("speed")[0]
        for _ in range(int(round(stop / H))):
            c.set(speed_ref=speed, speed=y)
            c.step(H)
            m.set(u=c.get("u")[0], tau_load=load)
            m.step(H)
            y = m.get("speed")[0]
        assert d >= 1
        return y, c.get("correction")[0]


def test_correction_removes_a_constant_model_offset(paths):
    """A constant load the net was not identified with shifts the plant off the net's static
    inverse: the direct inverse keeps an offset of several rpm, the correction removes it."""
    load = 0.3                                                   # N·m, 44 % of the rated torque
    y_direct, _ = _closed_loop(paths[2], False, load)
    y_corrected, z = _closed_loop(paths[2], True, load)
    assert abs(y_direct - 1000.0) > 5.0
    assert abs(y_corrected - 1000.0) < 0.05 and z > 5.0


@pytest.mark.parametrize("settings", [{"uMin": 5.0, "uMax": 2.0}, {"withIntegral": True, "tauCorrection": 0.0},
                                      {"withGovernor": True, "refRateMax": 0.0}])
def test_bad_settings_refused(paths, settings):
    assert_initialization_refused(paths[2], settings)


def test_pid_switches_the_default_correction_off(paths):
    """withPID with the correction left at its default: a warning at initialization, and the
    controller is exactly the inverse + PID (the correction stays 0)."""
    from neurocosim.master.component import fmi2_callbacks

    md = read_model_description(str(paths[2]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    records = []
    with FmuSession(paths[2]) as s:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=s.unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier)
        slave.instantiate(callbacks=fmi2_callbacks(records), loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.setBoolean([vr["withPID"]], [True])
        slave.enterInitializationMode()
        assert slave.exitInitializationMode() == 1                    # fmi2Warning
        assert any("correction is off" in r.message for r in records)
        s.initialize({"withPID": True, "withIntegral": False})
        for k in range(horizon() + 3):
            s.set(speed_ref=1010.0, speed=1000.0)
            s.step(H)
            slave.setReal([vr["speed_ref"], vr["speed"]], [1010.0, 1000.0])
            slave.doStep(k * H, H)
            assert slave.getReal([vr["u"], vr["correction"]]) == [s.get("u")[0], 0.0]
        slave.terminate()
        slave.freeInstance()


def test_non_finite_measurement_refused_with_a_message(paths):
    from neurocosim.master.component import fmi2_callbacks

    md = read_model_description(str(paths[2]))
    records = []
    with FmuSession(paths[2]) as s:
        s.initialize({})
        slave = FMU2Slave(guid=md.guid, unzipDirectory=s.unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier)
        slave.instantiate(callbacks=fmi2_callbacks(records))
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        vr = next(v.valueReference for v in md.modelVariables if v.name == "speed")
        for bad in (float("nan"), float("inf")):
            with pytest.raises(Exception):
                slave.setReal([vr], [bad])
        assert sum("speed" in r.message for r in records) >= 2
        slave.doStep(0.0, H)                                    # still usable
        slave.terminate()
        slave.freeInstance()


@pytest.mark.parametrize("governed", [False, True])
def test_state_round_trip_covers_the_correction(paths, governed):
    """FMU state get/set restores the (scheduled) correction, the governor and the reference
    history: after the restore the same inputs give the same commands, corrections and governed
    references."""
    d = horizon()
    with FmuSession(paths[2]) as s:
        s.initialize({"speedStart": 1000.0, "uStart": 6.7, "withGovernor": governed})
        for k in range(d // 2 + 1):
            s.set(speed_ref=1020.0 + k, speed=1000.0 + k)
            s.step(H)
        state = s.fmu.getFMUstate()

        def continue_run():
            out = []
            for k in range(d + 3):
                s.set(speed_ref=1040.0, speed=1002.0 + k)
                s.step(H)
                out.append((s.get("u")[0], s.get("correction")[0], s.get("refGoverned")[0]))
            return out

        first = continue_run()
        s.fmu.setFMUstate(state)
        s.time -= (d + 3) * H
        again = continue_run()
        s.fmu.freeFMUstate(state)
    assert again == first
    # governed: the reference still on its way (the correction held); else the correction moved
    assert (first[-1][1] == 0.0 and first[0][2] < first[-1][2]) if governed else first[-1][1] != 0.0


def _governed(path, refs, speed=700.0, settings=None):
    """refGoverned and correction after each sample for the references refs, speed held."""
    out = []
    with FmuSession(path) as s:
        s.initialize({"speedStart": speed, "uStart": 4.7, **(settings or {})})
        for r in refs:
            s.set(speed_ref=r, speed=speed)
            s.step(H)
            out.append((s.get("refGoverned")[0], s.get("correction")[0]))
    return np.array(out)


def test_governor_keeps_the_rate_and_acceleration_limits(paths):
    """withGovernor (the default): a 700 -> 1390 rpm jump reaches the net no faster than refRateMax
    and, but for the samples it arrives, no more accelerated than refAccelMax; it gets there and
    stays; a reference slower than the limits (R3's sine) passes unchanged."""
    rate, acc = start_value(paths[2], "refRateMax"), start_value(paths[2], "refAccelMax")
    assert rate > 0.0 and acc > 0.0
    rg = _governed(paths[2], [1390.0] * 120, settings={"refLeadHorizons": 0.0})[:, 0]   # the speed held at 700
    steps = np.diff(np.concatenate([[700.0], rg]))
    assert np.all(np.abs(steps) <= rate * H * (1 + 1e-12))
    assert np.max(steps) == pytest.approx(rate * H, rel=1e-9)              # the rate limit is reached
    jerk = np.abs(np.diff(steps))
    arrived = int(np.flatnonzero(rg == 1390.0)[0])
    # the last step lands on r (shorter than planned) and the next is none: two changes of rate
    assert np.all(np.delete(jerk, [arrived - 1, arrived]) <= acc * H * H * (1 + 1e-9))
    assert 0.9 < arrived * H < 1.6 and np.all(rg[arrived:] == 1390.0)
    sine = [1045.0 - 345.0 * np.cos(2 * np.pi * k * H / 8.0) for k in range(200)]
    followed = _governed(paths[2], sine, speed=sine[0], settings={"refLeadHorizons": 0.0})[:, 0]
    np.testing.assert_allclose(followed, sine, rtol=0, atol=1e-9)
    raw = _governed(paths[2], [1390.0] * 5, settings={"withGovernor": False})[:, 0]
    assert np.all(raw == 1390.0)


def test_governor_waits_for_a_drive_held_back(paths):
    """refLeadHorizons (default 1.25): with the speed held at 700 rpm while the reference jumps to 1390 rpm - a
    drive that a load holds back - the governed reference stops refLeadHorizons refRateMax d T_s ahead of the
    speed instead of running on to 1390 rpm; with a speed that follows it 60 rpm behind it arrives as without the
    rule; 0 switches the rule off."""
    rate, factor = start_value(paths[2], "refRateMax"), start_value(paths[2], "refLeadHorizons")
    lead = factor * rate * horizon() * H
    assert factor > 0.0 and lead > 60.0
    held = _governed(paths[2], [1390.0] * 120)[:, 0]
    assert held.max() <= 700.0 + lead + rate * H and held[-1] > 700.0 + lead - rate * H
    assert np.all(held[-40:] == held[-1])                       # it stands still
    free = _governed(paths[2], [1390.0] * 120, settings={"refLeadHorizons": 0.0})[:, 0]
    assert free[-1] == 1390.0

    def followed(settings):
        out, y = [], 700.0
        with FmuSession(paths[2]) as s:
            s.initialize({"speedStart": 700.0, "uStart": 4.7, **settings})
            for _ in range(120):
                s.set(speed_ref=1390.0, speed=y)
                s.step(H)
                out.append(s.get("refGoverned")[0])
                y = max(700.0, out[-1] - 60.0)
        return out
    assert followed({}) == followed({"refLeadHorizons": 0.0})
    assert followed({})[-1] == 1390.0


@pytest.mark.parametrize("scheduled", [False, True])
def test_no_integration_while_governed(paths, scheduled):
    """The correction holds while the governor limits and for 2 d samples after; then the same
    error integrates."""
    d = horizon()
    out = _governed(paths[2], [740.0] * 60, speed=700.0, settings={"scheduledCorrection": scheduled})
    rg, z = out[:, 0], out[:, 1]
    last_limited = int(np.flatnonzero(rg != 740.0)[-1])
    assert last_limited > 2
    assert np.all(z[: last_limited + 2 * d + 1] == 0.0)
    assert z[last_limited + 2 * d + 1] > 0.0               # then at once: r = 740 above the speed 700


def test_scheduled_correction_keeps_each_speed(paths):
    """scheduledCorrection (the default): the correction learnt at 700 rpm stays with 700 rpm — it
    is not carried to 1390 rpm and is there again on the way back; one value carries it."""
    def run(scheduled):
        with FmuSession(paths[2]) as s:
            s.initialize({"speedStart": 700.0, "uStart": 4.7, "withGovernor": False, "scheduledCorrection": scheduled})
            z = []
            for r, y, n in ((700.0, 695.0, 40), (1390.0, 1390.0, 20), (700.0, 700.0, 1)):
                for _ in range(n):
                    s.set(speed_ref=r, speed=y)
                    s.step(H)
                z.append(s.get("correction")[0])
            return z
    at_low, at_high, back = run(True)
    assert at_low > 1.0 and abs(at_high) < 1e-12 and back == pytest.approx(at_low, rel=1e-12)
    at_low, at_high, _ = run(False)
    assert at_high == pytest.approx(at_low, rel=1e-12)


def test_foreign_network_refused(paths, tmp_path):
    from neurocosim.master.component import fmi2_callbacks

    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(paths[2]) as zf:
        zf.extractall(unzipped)
    shutil.copy(MODEL_DIR / "forward.onnx", unzipped / "resources" / "inverse.onnx")
    md = read_model_description(str(paths[2]))
    records = []
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception):
        slave.instantiate(callbacks=fmi2_callbacks(records))
    assert any("SHA-256" in r.message and "rebuild" in r.message for r in records)


def test_committed_motor_ssps_are_current(built_fmus, tmp_path):
    """ssp/Motor_<test>_<variant>/SystemStructure.ssd is what make-ssps writes now."""
    from neurocosim.ssp import write_ssd

    assert not built_fmus, built_fmus
    for test, variant in mc.all_motor_tests():
        committed = (mc.SSP_DIR / mc.system_name(test, variant) / "SystemStructure.ssd").read_bytes()
        fresh = write_ssd(mc.motor_system(test, variant), tmp_path / f"{test}_{variant}.ssd")
        assert fresh.read_bytes() == committed, f"{test}/{variant}: run neurocosim make-ssps"


def test_reference_runs_ahead_by_the_horizon():
    """The schedule gives r(t + (d−1)·T_s): held steps move earlier (the one at 0 stays), ramps are
    resampled; reference_at is the test's own r(t)."""
    r2 = mc.TESTS["R2"]
    times, values = mc.advanced_reference(r2, 5 * mc.SAMPLE)
    assert times[0] == 0.0 and times[1] == pytest.approx(2.0 - 5 * mc.SAMPLE) and values[:2] == (1390.0, 700.0)
    r3 = mc.TESTS["R3"]
    times, values = mc.advanced_reference(r3, 0.1)
    np.testing.assert_allclose(values, mc.reference_at(r3, np.asarray(times) + 0.1), rtol=1e-12)
    assert mc.advanced_reference(r2, 0.0) == (r2.times, r2.values)
    np.testing.assert_array_equal(mc.reference_at(r2, [0.0, 1.99, 2.0, 3.0]), [1390.0, 1390.0, 700.0, 700.0])


def test_recorded_tuning_is_what_the_procedure_gives(built_fmus, tmp_path):
    """ssp/tuning/NARX_Inverse.json = Ziegler–Nichols on the committed net and FMUs."""
    assert not built_fmus, built_fmus
    assert_tuning_reproduced(mc.TUNING_FILE, mc.ziegler_nichols(tmp_path, echo=lambda _: None))


def test_r1_and_r5_run_and_are_scored(built_fmus, tmp_path):
    """The step test and the load test run through the SSPs to the end; the direct inverse holds
    1390 rpm within 1 % with less than 13 % overshoot (its static accuracy is the fit's: 9 of the 10
    identification seeds of docs/motor/control.md meet the paper's 0.29 %, the committed seed 1100 gives
    0.46 %), but keeps an offset under the load; the integral correction meets the paper's 0.29 % by
    construction, brings the speed back inside ±1 % within 1 s of the load step and of its removal,
    and ends offset-free."""
    assert not built_fmus, built_fmus
    from neurocosim.ssp import save_ssp

    fmus = mc.motor_fmus()
    m = {}
    for test, variant in (("R1", "NARX"), ("R1", "NARX_I"), ("R1", "NARX_G"), ("R5", "NARX"), ("R5", "NARX_I"),
                          ("R5", "NARX_PID"), ("R5", "NARX_G")):
        ssp = save_ssp(mc.motor_system(test, variant), tmp_path / f"{test}_{variant}.ssp", resources=fmus)
        r = mc.run_motor_test(ssp)
        m[(test, variant)] = mc.metrics(test, r)
        assert m[(test, variant)]["complete"] == 1.0
        assert np.all(np.isfinite(r["motor.speed"]))
    assert m[("R1", "NARX")]["steady_state_error"] < 1.0 and m[("R1", "NARX")]["overshoot"] < 13.0
    for variant in ("NARX_I", "NARX_G"):
        assert m[("R1", variant)]["steady_state_error"] < 0.29 and m[("R1", variant)]["overshoot"] < 13.0
    assert m[("R5", "NARX")]["load_dip"] < -1.0 and not m[("R5", "NARX")]["recovery_s"] < 1.0
    for variant in ("NARX_I", "NARX_G"):
        assert m[("R5", variant)]["recovery_s"] < 1.0 and m[("R5", variant)]["recovery_off_s"] < 1.0
    assert abs(m[("R5", "NARX_I")]["steady_state_error"]) < 0.29
    assert m[("R5", "NARX_PID")]["load_dip"] < -1.0
