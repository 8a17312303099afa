"""The motor identification experiment (experiments.motor_identification, SPEC §11.2–11.5): the
sampling rule, the PRBS, the co-simulated acquisition and its DAQ timing convention, the fits on a
short record, and the committed nets and data of `neurocosim identify`."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments import motor_identification as mi
from neurocosim.nn import OnnxPredictor, load_onnx
from neurocosim.nn.narx import forward_regressors, inverse_regressors


@pytest.fixture(scope="module")
def built(built_fmus):
    assert not built_fmus, built_fmus
    return DIST


def test_settling_time_gives_the_sampling_time(built):
    t = mi.settling_time(fmu_path("InductionMotorDrive", 2, built))
    assert 0.8 < t < 1.3                                  # inverter 0.2 s + mechanics ~0.17 s
    assert round(t / 40, 3) == 0.025                      # SPEC §11.2: 25 ms


def test_prbs_is_random_in_amplitude_and_hold_time():
    Ts, settle = 0.025, 1.0
    t, v = mi.prbs(6000, Ts, settle, seed=5)
    again = mi.prbs(6000, Ts, settle, seed=5)
    np.testing.assert_array_equal(t, again[0])
    assert t[0] == 0.0 and t[-1] < 6002 * Ts
    holds = np.diff(t)
    assert holds.min() >= 1.0 * settle - Ts / 2 and holds.max() <= 4.0 * settle + Ts / 2
    np.testing.assert_allclose(t / Ts, np.round(t / Ts), atol=1e-9)      # switches on samples
    assert v.min() >= 0.5 and v.max() <= 10.0 and v.std() > 2.0
    assert len(t) <= 256


def test_acquisition_follows_the_daq_convention(built):
    """u[k] is the command held over (t_k, t_k+1]: the motor FMU alone, given u[k] at t_k by
    fmpy, reproduces the co-simulated true speed; the tachometer adds seeded white noise of
    σ = 4.5 rpm."""
    import fmpy

    Ts = 0.025
    d = mi.acquire(Ts, 1.0, n_samples=800, seed=9, dist=built)
    sig = np.array(list(zip(d["time"], d["u"], np.zeros(len(d["u"])))),
                   dtype=[("time", float), ("u", float), ("tau_load", float)])
    alone = fmpy.simulate_fmu(str(fmu_path("InductionMotorDrive", 2, built)), stop_time=d["time"][-1],
                              output_interval=Ts, input=sig, output=["speed"])
    np.testing.assert_allclose(alone["speed"][:len(d["y_true"])], d["y_true"], rtol=0, atol=1e-6)
    noise = d["y"] - d["y_true"]
    assert noise.std() == pytest.approx(4.5, rel=0.15) and abs(noise.mean()) < 1.0
    again = mi.acquire(Ts, 1.0, n_samples=800, seed=9, dist=built)
    np.testing.assert_array_equal(d["y"], again["y"])


def test_fits_on_a_short_record(built):
    d = mi.acquire(0.025, 1.0, n_samples=1200, seed=11, dist=built)
    models = mi.fit_models(d, seed=11, backprop_epochs=5, echo=lambda s: None, horizons=(1, 3))
    scan = models["inverse"]["horizon_scan"]
    assert set(scan) == {1, 3} and models["inverse"]["horizon"] == min(scan, key=scan.get)
    # the kept inverse is the LM net of that horizon, on that horizon's regressors
    X, T = models["inverse"]["sets"]["validation"]
    lm = models["inverse"]["fits"]["marquardt"].net
    assert float(np.mean(((T - lm.forward(X)[:, 0]) / mi.U_FULL_SCALE) ** 2)) == pytest.approx(
        scan[models["inverse"]["horizon"]], rel=1e-12)
    for kind in ("forward", "inverse"):
        assert set(models[kind]["fits"]) == {"backprop", "marquardt"}
        for meth, st in models[kind]["stats"].items():
            for half in ("training", "validation"):
                v = st[half]
                assert v["S"] == pytest.approx(v["m"] ** 2 + v["V"], rel=1e-9)
                assert 0 <= v["auto_inside"] <= 1 and v["N"] > 500
    fwd = models["forward"]["stats"]["marquardt"]["validation"]
    assert fwd["S"] < 1e-3                                 # the forward model predicts the speed


def test_committed_nets_and_data():
    """fmus/models/InductionMotorDrive: the data, the ONNX nets (parity with onnxruntime on the
    validation regressors) and training.json agree."""
    d = mi.MODEL_DIR
    summary = json.loads((d / "training.json").read_text())
    data = np.loadtxt(d / "identification.csv", delimiter=",", skiprows=1)
    assert data.shape == (mi.N_TRAIN + mi.N_VALIDATION, 4)
    y, u = data[:, 2], data[:, 1]
    for kind, regress, hidden in (("forward", forward_regressors, 5), ("inverse", inverse_regressors, 6)):
        net, meta = load_onnx(d / f"{kind}.onnx")
        assert net.n_hidden == hidden and net.output_activation == "linear" and meta["sampling_time_s"] == 0.025
        extra = {}
        if kind == "inverse":
            extra["horizon"] = meta["horizon_samples"]
            assert extra["horizon"] == summary["inverse"]["horizon_samples"]
            scan = {int(k): v for k, v in summary["inverse"]["horizon_scan"].items()}
            assert set(scan) == set(mi.INVERSE_HORIZONS) and extra["horizon"] == min(scan, key=scan.get)
        X, T = regress(y[mi.N_TRAIN:], u[mi.N_TRAIN:], **extra)
        np.testing.assert_allclose(OnnxPredictor(d / f"{kind}.onnx").predict(X), net.forward(X), rtol=1e-12, atol=1e-9)
        st = summary[kind]["stats"][summary[kind]["chosen"]]["validation"]
        eps = (T - net.forward(X)[:, 0]) / (mi.SPEED_FULL_SCALE if kind == "forward" else mi.U_FULL_SCALE)
        assert st["S"] == pytest.approx(float(np.mean(eps ** 2)), rel=1e-9)
