"""S1 §7.2–7.3 machinery on the committed nets and the plant FMUs (a few points; the full
25-point study is `neurocosim mismatch`, docs/training/mismatch.md)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.columns.inverse_nets import MODELS_DIR
from neurocosim.experiments.columns.mismatch import (SteadyPlant, gain_agreement, gain_study, mismatch_study,
                                             settle_open_loop)
from neurocosim.fmu_session import FmuSession
from neurocosim.nn import OnnxPredictor
from neurocosim.steady.column import LAB
from neurocosim.steady.data import converged_xy, read_csv


@pytest.fixture(scope="module")
def fmus(built_fmus):
    assert not built_fmus, built_fmus
    return {n: fmu_path(n, 2, DIST) for n in ("LabColumn", "HighPurityColumn", "Disturbances", "Instruments")}


@pytest.fixture(scope="module")
def lab_net():
    X, _ = converged_xy(read_csv(MODELS_DIR / "LabColumn" / "test.csv"))
    return OnnxPredictor(MODELS_DIR / "LabColumn" / "inverse.onnx").predict, X


def test_settled_open_loop_state_is_the_fmu_steady_state(fmus):
    """Running open loop until the near-steady (docs/sources.md D11) criterion lands on the steady state the FMU
    computes at initialization for the same inputs."""
    xD, xB, hours = settle_open_loop(fmus["LabColumn"], 0.30, 0.32, 0.15, 0.26, "LabColumn")
    assert np.isfinite(hours) and hours < 20
    with FmuSession(fmus["LabColumn"]) as s:
        s.initialize({"F": 0.30, "z": 0.32, "L": 0.15, "V": 0.26})
        ref = s.get("xD", "xB")
    assert xD == pytest.approx(ref[0], abs=2e-4) and xB == pytest.approx(ref[1], abs=2e-4)


def test_mismatch_study_ideal_and_full(fmus, lab_net):
    predict, X = lab_net
    pts = mismatch_study(predict, X, fmus, "LabColumn", n_points=3, seed=7, full=True)
    assert len(pts) == 3
    LV = predict(np.array([[p.F, p.z, p.xD_target, p.xB_target] for p in pts]))
    for p, (L, V) in zip(pts, LV):
        assert (p.L, p.V) == (L, V)
        assert 0 < p.xB_ideal < p.xD_ideal < 1 and np.isfinite(p.settle_h)
        assert 0 < p.xB_full < p.xD_full < 1
        assert p.xD_full != p.xD_ideal                    # drifts and noise really act
    again = mismatch_study(predict, X, fmus, "LabColumn", n_points=3, seed=7, full=True)
    assert [(p.xD_full, p.xB_full) for p in again] == [(p.xD_full, p.xB_full) for p in pts]   # seeded


def test_plant_design_mode_hits_the_targets(fmus):
    plant = SteadyPlant(fmus["LabColumn"])
    try:
        L, V = plant.design(0.35, 0.3, 0.90, 0.04, guess=(0.2, 0.3))
        xD, xB = plant.steady(F=0.35, z=0.3, L=L, V=V)
    finally:
        plant.close()
    assert xD == pytest.approx(0.90, abs=1e-8) and xB == pytest.approx(0.04, abs=1e-8)


def test_gain_prediction_signs_on_the_lab_column(fmus, lab_net):
    predict, X = lab_net
    gains = gain_study(predict, X[:3], fmus["LabColumn"], LAB.ranges, column="LabColumn")
    for g in gains:
        assert g.dLdxD_plant > 0 and g.dVdxB_plant < 0                  # physics: purer needs more
        assert g.dLdxD_model > 0 and g.dVdxB_model < 0
    agree = gain_agreement(gains)
    assert agree["dLdxD_model_sign_agreement"] == 1.0 and agree["dVdxB_model_sign_agreement"] == 1.0
    print("\n", agree)


def test_targets_the_gmc_needs_reproduce_the_plants_flows(fmus):
    """At the 6.3 feed-rate step (F 900): the plant's L, V hold x = (0.999, 0.001) at η 0.80, and
    the targets found for the net give those L, V back to the reported residual. Both are found
    by searches, checked here by forward evaluation."""
    from neurocosim.experiments.columns.target_offsets import target_study

    predict = OnnxPredictor(MODELS_DIR / "HighPurityColumn" / "inverse.onnx").predict
    (p,) = target_study(predict, fmus["HighPurityColumn"], points=(("F +12.5 %", 900.0, 0.12),))
    with FmuSession(fmus["HighPurityColumn"]) as s:
        s.initialize({"F": 900.0, "z": 0.12, "L": p.L_plant, "V": p.V_plant, "eta": 0.80})
        xD, xB = s.get("xD", "xB")
    assert xD == pytest.approx(0.999, abs=1e-8) and xB == pytest.approx(0.001, abs=1e-9)
    L, V = predict(np.array([[900.0, 0.12, p.xD_net, p.xB_net]]))[0]
    assert max(abs(L / p.L_plant - 1), abs(V / p.V_plant - 1)) == pytest.approx(p.net_residual, rel=1e-6, abs=1e-12)
    # the net reaches them exactly, but only beyond its training range (x_B,SS below zero here:
    # the value the GMC's integral winds to in Table 6.3)
    assert p.net_residual < 1e-6 and 0.99 < p.xD_net < 0.9985 and -0.01 < p.xB_net < 0.0
    assert p.model_residual < 1e-2 and 0.99 < p.xD_model < 1
