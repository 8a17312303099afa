"""experiments.motor.sweep's settings and scoring (the closed-loop runs are experiments.motor.control's, tested there)."""
from __future__ import annotations

import math

import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.motor import control, sweep


@pytest.fixture(scope="module")
def path(built_fmus):
    assert not built_fmus, built_fmus
    return fmu_path("NARX_Inverse", 2, DIST)


def seed_metrics(r2=(-0.2, 0.5), r3=(-0.4, 0.9), r4=(-0.6, 0.2), r1=0.1, r5=(0.8, 0.4)):
    band = lambda b: {"band_min": b[0], "band_max": b[1]}
    return {"R1": {"steady_state_error": r1, "overshoot": 1.0}, "R2": band(r2), "R3": band(r3), "R4": band(r4),
            "R5": {"recovery_s": r5[0], "recovery_off_s": r5[1]}}


def test_excess_is_the_worst_band_excursion_beyond_table_2():
    lo, hi = control.PUBLISHED["R4"]
    inside = seed_metrics()
    assert sweep.excess(inside) < 0.0
    assert sweep.excess(seed_metrics(r4=(lo - 0.3, hi))) == pytest.approx(0.3)
    assert sweep.excess(seed_metrics(r2=(float("nan"), 0.0))) == math.inf


def test_report_counts_and_median_seed():
    results = {1: seed_metrics(r2=(-0.1, 0.3), r3=(-0.3, 0.5), r4=(-0.3, 0.1)),   # -0.13 points: inside
               2: seed_metrics(r1=0.5, r5=(1.2, 0.4)),                          # -0.03

               3: seed_metrics(r2=(-0.8, 0.5))}                     # R2 0.49 points below Table 2's
    text = sweep.report(results, "probe")
    assert "R1 met 2/3, R5 within 1 s 2/3" in text
    assert "inside Table 2: R2 2/3, R3 3/3, R4 3/3" in text
    assert "median seed 2, 0.03 points" not in text and "median seed 2, -0.03 points" in text   # ranked 1, 2, 3
    assert "(not within 1 s)" in text and "(not met)" in text


def test_settings_parsed_and_malformed_ones_refused():
    assert sweep.parse_settings(["tauBiasSlow=1", " biasJump = 2.5", "predictive=true"]) == \
        {"tauBiasSlow": 1.0, "biasJump": 2.5, "predictive": 1.0}
    for bad in ("tauBiasSlow", "=1", "tauBiasSlow=fast"):
        with pytest.raises(ValueError):
            sweep.parse_settings([bad])


def test_settings_checked_against_the_fmu(path):
    fmu = path
    sweep.check_settings(fmu, {"tauBiasSlow": 1.0, "mpcObserverGain": 1.0, "predictive": 1.0})
    with pytest.raises(ValueError, match="not a parameter"):
        sweep.check_settings(fmu, {"tauBiasSlo": 1.0})
    with pytest.raises(ValueError, match="outside its declared range"):
        sweep.check_settings(fmu, {"tauBiasRecursion": -0.1})
    with pytest.raises(ValueError, match="outside its declared range"):
        sweep.check_settings(fmu, {"mpcObserverGain": 1.5})
    with pytest.raises(ValueError, match="outside"):
        sweep.check_settings(fmu, {"biasJump": float("nan")})
