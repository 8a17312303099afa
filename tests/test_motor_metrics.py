"""The scores of the motor tests (experiments.motor.metrics) on made-up traces, and the drive's
fastest settling (experiments.motor.limits) on the plant FMU."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.motor.metrics import SETTLED_BAND, first_entry, jumps, score, settling_after

TS = 0.025


def square_case(response):
    """A 700/1390 square reference (2-s halves, 8 s) and a response built per half by `response`
    (time since the jump, level, previous level) -> speed."""
    t = np.arange(0.0, 8.0 + TS / 2, TS)
    times, values = (0.0, 2.0, 4.0, 6.0), (1390.0, 700.0, 1390.0, 700.0)
    ref = np.array([values[min(3, int(a // 2.0))] for a in t])
    y = np.array([response(a - 2.0 * (a // 2.0), ref[k], values[int(a // 2.0) - 1] if a >= 2.0 else 0.0)
                  for k, a in enumerate(t)])
    return t, y, ref, jumps(times, values, False, TS)


def test_jumps_of_held_and_ramped_references():
    assert jumps((0.0, 2.0, 4.0), (1390.0, 700.0, 1390.0), False, TS) == [(2.0, False), (4.0, True)]
    # a ramp is no jump, the drop of a saw-tooth is
    assert jumps((0.0, 5.975, 6.0, 11.975), (700.0, 1390.0, 700.0, 1390.0), True, TS) == [(6.0, False)]


def test_band_counts_every_sample_after_entering_the_settled_band():
    """An exponential approach: the band starts at the first sample inside ±0.2878 %, so it holds
    values only inside that band; an overshoot that follows the entry is counted."""
    def approach(s, level, prev):
        return level + (prev - level) * math.exp(-s / 0.1) if prev else level

    t, y, ref, jl = square_case(approach)
    m = score("R2", t, y, ref, 8.0, 4.0, jl, 0.0)
    assert -SETTLED_BAND <= m["band_min"] and m["band_max"] <= SETTLED_BAND
    # the largest over the jumps: the downward one, 690 rpm off a 700-rpm reference
    assert m["settled_s"] == pytest.approx(0.1 * math.log(100 * 690 / 700 / SETTLED_BAND), abs=2 * TS)
    assert m["settling_s"] < m["settled_s"]

    def overshoot(s, level, prev):
        base = approach(s, level, prev)
        return base + 0.02 * level * math.exp(-((s - 0.6) / 0.1) ** 2) if prev else level

    t, y, ref, jl = square_case(overshoot)
    m = score("R2", t, y, ref, 8.0, 4.0, jl, 0.0)
    assert 1.5 < m["band_max"] < 2.1            # the 2-% overshoot after the entry is in the band


def test_band_of_a_response_that_never_settles():
    t, y, ref, jl = square_case(lambda s, level, prev: 0.97 * level)
    m = score("R2", t, y, ref, 8.0, 4.0, jl, 0.0)
    assert math.isnan(m["band_min"]) and math.isnan(m["settled_s"]) and math.isnan(m["settling_s"])


def test_a_jump_that_never_settles_stays_in_the_band():
    """One jump's response never comes inside ±0.2878 % (it stays 0.5 % low): its errors still
    count, after the longest transient of the jumps that settle."""
    def one_low(s, level, prev):
        if level < 1000.0:                  # straight to 0.5 % below 700 rpm: never inside the band
            return 0.995 * level
        return level + (prev - level) * math.exp(-s / 0.1) if prev else level

    t, y, ref, jl = square_case(one_low)
    m = score("R2", t, y, ref, 8.0, 4.0, jl, 0.0)
    assert math.isnan(m["settled_s"])                       # reported as never settled
    assert m["band_min"] == pytest.approx(-0.5, abs=0.01)   # and its offset is in the band


def test_settling_and_entry_times():
    t = np.arange(0.0, 2.0, TS)
    e = np.where(t < 0.5, 5.0, np.where(t < 1.0, 0.5, 0.1))
    assert first_entry(t, e, 0.0, 2.0, 1.0) == pytest.approx(0.5)
    assert settling_after(t, e, 0.0, 2.0, 0.2) == pytest.approx(1.0)
    assert math.isnan(settling_after(t, np.full_like(t, 5.0), 0.0, 2.0, 1.0))


def test_load_recovery_times():
    """R5: inside ±1 % after the step and after the removal, measured from each edge."""
    t = np.arange(0.0, 12.0 + TS / 2, TS)
    y = np.full_like(t, 1390.0)
    y[(t >= 4.0) & (t < 4.5)] = 1300.0
    y[(t >= 8.0) & (t < 8.3)] = 1450.0
    m = score("R5", t, y, np.full_like(t, 1390.0), 12.0, 0.0, [], 0.0)
    assert m["recovery_s"] == pytest.approx(0.5) and m["recovery_off_s"] == pytest.approx(0.3)
    assert m["load_dip"] == pytest.approx(100 * (1300 - 1390) / 1390)


def test_fastest_settling_of_the_drive(built_fmus):
    """The command at its limit, then at the new level's steady value: a 700 -> 1390 rpm step
    settles inside ±2 % no sooner than J Δω / T_breakdown allows, and inside ±0.3 % within 1 s."""
    from neurocosim.experiments.motor.limits import fastest_settling

    assert not built_fmus, built_fmus
    up = fastest_settling(fmu_path("InductionMotorDrive", 2, DIST), 700.0, 1390.0)
    assert 0.48 < up["2 %"] < up["0.3 %"] < 1.0
    assert up["u_from"] == pytest.approx(4.67, abs=0.02) and up["u_to"] == pytest.approx(9.28, abs=0.02)


def test_median_seed_and_band_excess():
    """The median seed ranks by the worst excursion beyond Table 2 (a band that never settled is
    the worst); of an even count the worse middle one."""
    from neurocosim.experiments.motor.seeds import SeedRun, band_excess, median_seed

    def run(seed, r2):
        results = {(t, "NARX_I"): {"band_min": -0.1, "band_max": 0.1} for t in ("R2", "R3", "R4")}
        results[("R2", "NARX_I")] = {"band_min": r2[0], "band_max": r2[1]}
        return SeedRun(seed, 6, {}, {}, results)

    runs = [run(1, (-0.2, 0.2)), run(2, (-1.31, 0.2)), run(3, (-0.2, 0.86)), run(4, (float("nan"), float("nan")))]
    assert band_excess(runs[0], "NARX_I") < 0 and band_excess(runs[1], "NARX_I") == pytest.approx(1.0)
    assert band_excess(runs[2], "NARX_I") == pytest.approx(0.3) and band_excess(runs[3], "NARX_I") == float("inf")
    assert median_seed(runs, "NARX_I").seed == 2
    assert median_seed(runs[:3], "NARX_I").seed == 3


def test_band_verdict_names_the_noise():
    """A band outside Table 2 whose noise-free run is inside is reported as the noise's."""
    from neurocosim.experiments.motor.control_report import _band_verdict

    noisy = {"band_min": -0.60, "band_max": 0.50}
    assert _band_verdict("R3", {"band_min": -0.40, "band_max": 0.90}, None, "NARX_G") == "met"
    assert _band_verdict("R3", noisy, None, "NARX_G") == "not met"
    inside = {("R3", "NARX_G"): {"band_min": -0.30, "band_max": 0.40}}
    outside = {("R3", "NARX_G"): {"band_min": -0.50, "band_max": 0.40}}
    assert _band_verdict("R3", noisy, inside, "NARX_G") == "not met; noise-free -0.30 … +0.40 % (met: the noise)"
    assert _band_verdict("R3", noisy, outside, "NARX_G").endswith("(not met)")


def test_governed_duration_of_a_ramp():
    """From the last sample at the old value to the first at the target; a reference that never
    moves has none, one that never arrives takes forever."""
    import numpy as np

    from neurocosim.experiments.motor.control_report import governed_duration

    t = np.arange(0.0, 2.0, 0.025)
    rg = np.where(t < 1.0, 700.0, np.minimum(700.0 + (t - 0.975) * 800.0, 1390.0))
    assert governed_duration({"time": t, "controller.refGoverned": rg}, 0.5, 1390.0) == pytest.approx(0.875)
    assert np.isnan(governed_duration({"time": t, "controller.refGoverned": 0 * t + 700.0}, 0.5, 1390.0))
    assert governed_duration({"time": t, "controller.refGoverned": np.minimum(rg, 1000.0)}, 0.5, 1390.0) == float("inf")
