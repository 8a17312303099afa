"""The NARX_Inverse controller FMU against hand-computed samples of its law (SPEC §11.6, §12.1
structure 2), its resource check, and the R1–R5 motor tests as SSPs (experiments.motor_control)."""
from __future__ import annotations

import shutil
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import DIST, assert_tuning_reproduced, fmu_path
from neurocosim.experiments import motor_control as mc
from neurocosim.experiments.motor_identification import MODEL_DIR
from neurocosim.fmu_session import FmuSession
from neurocosim.nn import load_onnx

H = 0.025


@pytest.fixture(scope="module")
def paths(built_fmus):
    assert not built_fmus, built_fmus
    return {v: fmu_path("NARX_Inverse", v, DIST) for v in (2, 3)}


def inverse_net():
    return load_onnx(MODEL_DIR / "inverse.onnx")[0]


@pytest.mark.parametrize("version", [2, 3])
def test_direct_inverse_samples(paths, version):
    """u_k = clamp(NN(r, y_k, y_k-1, u_k-1)), starting from speedStart and uStart."""
    net = inverse_net()
    with FmuSession(paths[version]) as s:
        s.initialize({"speedStart": 10.0, "uStart": 1.0})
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
        s.initialize({"withPID": True, "Kp": Kp, "Ti": Ti, "Td": Td, "uStart": 5.0, "speedStart": 700.0})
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


def test_bad_settings_refused(paths):
    s = FmuSession(paths[2])
    try:
        with pytest.raises(Exception):
            s.initialize({"uMin": 5.0, "uMax": 2.0})
    finally:
        s.fmu.freeInstance()
        s._closed = True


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
    """The step test with both variants and the load test run through the SSPs to the end; the
    direct inverse holds 1390 rpm within 0.29 % (the paper's figure, measured 0.04 %) with less
    than 13 % overshoot, the load pulls the speed down and the PID brings it back within 1 %."""
    assert not built_fmus, built_fmus
    from neurocosim.ssp import save_ssp

    fmus = {f"resources/{n}.fmu": str(DIST / "fmi2" / f"{n}.fmu") for n in mc.FMU_NAMES}
    m = {}
    for test, variant in (("R1", "NARX"), ("R1", "NARX_PID"), ("R5", "NARX_PID")):
        ssp = save_ssp(mc.motor_system(test, variant), tmp_path / f"{test}_{variant}.ssp", resources=fmus)
        r = mc.run_motor_test(ssp)
        m[(test, variant)] = mc.metrics(test, r)
        assert m[(test, variant)]["complete"] == 1.0
        assert np.all(np.isfinite(r["motor.speed"]))
    assert m[("R1", "NARX")]["steady_state_error"] < 0.29 and m[("R1", "NARX")]["overshoot"] < 13.0
    assert m[("R1", "NARX_PID")]["steady_state_error"] < 1.0
    assert m[("R5", "NARX_PID")]["load_dip"] < -1.0            # the load pulls the speed down
    assert m[("R5", "NARX_PID")]["recovery_s"] < 2.0           # and the speed comes back inside ±1 %
