"""NNARX identification of the chemostat (S2 chemostat example, experiments.chemostat.identification): the
excitation, the data through the FMUs, and that the committed nets and data are what `neurocosim
identify chemostat` produces."""
from __future__ import annotations

import json

import numpy as np
import pytest

from neurocosim.experiments.chemostat import identification as ci
from neurocosim.nn import load_onnx
from neurocosim.nn.onnx_export import OnnxPredictor


def test_prbs_levels_and_holds():
    times, levels = ci.prbs(1000)
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    holds = np.diff(times) / 60.0                                   # min
    assert holds.min() >= ci.HOLD_MIN[0] - 1e-9 and holds.max() <= ci.HOLD_MIN[1] + 1e-9
    np.testing.assert_allclose(np.round(times / ci.SAMPLE_S), times / ci.SAMPLE_S, atol=1e-9)   # on samples
    assert levels.min() >= ci.D_RANGE[0] and levels.max() <= ci.D_RANGE[1]
    assert len(np.unique(levels)) == len(levels)                    # amplitude-modulated, not binary
    t2, l2 = ci.prbs(1000)
    np.testing.assert_array_equal(levels, l2)                       # seeded


@pytest.fixture(scope="module")
def committed():
    data = np.loadtxt(ci.MODEL_DIR / "identification.csv", delimiter=",", skiprows=1)
    return {"time": data[:, 0], "D": data[:, 1], "S": data[:, 2], "S_noisy": data[:, 3], "X": data[:, 4]}


def test_data_through_the_fmus_is_the_committed_data(built_fmus, committed):
    """The first 200 samples again through Schedule -> Chemostat -> Instruments: the committed
    data set, noisy channel included (same seeds)."""
    assert not built_fmus, built_fmus
    fresh = ci.acquire(n_samples=200)
    for key in ("time", "S", "S_noisy", "X"):
        np.testing.assert_allclose(fresh[key], committed[key][:200], rtol=1e-12, atol=1e-14, err_msg=key)
    # the DAQ convention: D[k] is held over (t_k, t_k+1] — the last sample's D differs only where
    # the PRBS switches right after it
    np.testing.assert_array_equal(fresh["D"][:199], committed["D"][:199])
    noise = (committed["S_noisy"] - committed["S"]) / committed["S"]
    assert np.std(noise) == pytest.approx(ci.NOISE_REL, rel=0.1)


def test_committed_nets_are_what_identify_trains(committed, tmp_path):
    """LM is deterministic for a seed; across machines the BLAS kernels' last bits differ and LM
    carries them along. The committed nets are what retraining gives as functions: validation
    predictions within 1e-4 of the target's range for every net (measured across two machines:
    ≤ 7e-5, the noisy forward net — ill-conditioned, weights up to ~600 — and ≤ 3e-13 for the
    others), and the well-conditioned noise-free nets' weights to 1e-6 (measured 4e-9)."""
    for ds in ci.DATA_SETS:
        y = committed["S" if ds == "noise_free" else "S_noisy"]
        fits = ci.fit_nets(y, committed["D"], echo=lambda _: None)
        for kind, m in fits.items():
            net, _ = load_onnx(ci.MODEL_DIR / ci.net_file(kind, ds))
            X, target = m["sets"]["validation"]
            gap = np.max(np.abs(m["net"].forward(X)[:, 0] - net.forward(X)[:, 0]))
            assert gap <= 1e-4 * np.ptp(target), f"{kind} {ds}: predictions differ by {gap:.3g}"
            if ds == "noise_free":
                np.testing.assert_allclose(m["net"].weights, net.weights, rtol=1e-6, atol=1e-9, err_msg=f"{kind} {ds}")


def test_validation_statistics(committed):
    """Noise-free nets are 'almost ideal' (S2); the noisy forward net's residual is the
    measurement noise; the ONNX files give what the numpy nets give; training.json is current."""
    summary = json.loads((ci.MODEL_DIR / "training.json").read_text())
    n = len(committed["S"]) // 2
    for ds in ci.DATA_SETS:
        y = committed["S" if ds == "noise_free" else "S_noisy"]
        for kind in ("forward", "inverse"):
            net, _ = load_onnx(ci.MODEL_DIR / ci.net_file(kind, ds))
            regress = ci.forward_regressors if kind == "forward" else ci.inverse_regressors
            X, T = regress(y[n:], committed["D"][n:])
            eps = T - net.forward(X)[:, 0]
            np.testing.assert_allclose(OnnxPredictor(ci.MODEL_DIR / ci.net_file(kind, ds)).predict(X)[:, 0],
                                       net.forward(X)[:, 0], rtol=1e-6, atol=1e-9)
            e_unit = ci._scales(kind)[0]
            S_N = float(np.mean((eps / e_unit) ** 2))
            assert S_N == pytest.approx(summary[f"{kind}_{ds}"]["stats"]["validation"]["S"], rel=1e-9)
            if ds == "noise_free":
                assert S_N < (1e-8 if kind == "forward" else 1e-4)
    S_noise = summary["forward_noisy"]["stats"]["validation"]["S"]
    sigma = ci.NOISE_REL * float(np.mean(committed["S"][n:]))
    assert sigma ** 2 < S_noise * ci.S_NOMINAL ** 2 < 4 * sigma ** 2
