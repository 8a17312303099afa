"""experiments.motor.offtest's scenarios and scoring (the closed-loop runs are experiments.motor.control's,
tested there)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from neurocosim.experiments.motor import control, offtest


def record(t: np.ndarray, speed: np.ndarray) -> np.ndarray:
    r = np.zeros(len(t), dtype=[("time", float), ("motor.speed", float)])
    r["time"], r["motor.speed"] = t, speed
    return r


def test_load_scenario_is_scored_like_r5():
    """A dip of 3 % at the load step that comes back linearly in 0.5 s, a 2 % rise at the removal gone in 0.3 s,
    a 0.2 % offset under the load: the recoveries inside ±1 % and the mean error under the load."""
    t = np.arange(0.0, offtest.LOAD_STOP + 1e-9, control.SAMPLE)
    e = np.zeros(len(t))
    on = (t >= offtest.LOAD_ON) & (t < offtest.LOAD_OFF)
    e[on] = -0.2 - 2.8 * np.clip(1.0 - (t[on] - offtest.LOAD_ON) / 0.5, 0.0, 1.0)
    off = t >= offtest.LOAD_OFF
    e[off] = 2.0 * np.clip(1.0 - (t[off] - offtest.LOAD_OFF) / 0.3, 0.0, 1.0)
    s = offtest.score_load(record(t, 1000.0 * (1.0 + e / 100.0)), 1000.0)
    # |e| <= 1 % once 2.8 (1 - x / 0.5) <= 0.8, i.e. from 0.357 s on: the next sample, 0.375 s
    assert s["recovery_s"] == pytest.approx(0.375, abs=1e-9)
    assert s["recovery_off_s"] == pytest.approx(0.15, abs=1e-9)       # 2 (1 - x / 0.3) <= 1 from 0.15 s on
    assert s["error_under_load"] == pytest.approx(0.2, rel=1e-9)
    never = offtest.score_load(record(t, np.where(on, 950.0, 1000.0)), 1000.0)
    assert math.isnan(never["recovery_s"]) and never["recovery_off_s"] == 0.0


def test_loaded_start_scored_by_roll_back_overshoot_and_settling():
    """From rest against the load: the speed first turns backwards to -40 rpm, then rises linearly to 1.05 x the
    reference at 1 s and comes back linearly to it at 2 s: lowest speed, overshoot 5 %, inside ±1 % once the
    overshoot has fallen to 1 % (1.8 s)."""
    t = np.arange(0.0, offtest.START_STOP + 1e-9, control.SAMPLE)
    y = np.interp(t, [0.0, 0.2, 1.0, 2.0, offtest.START_STOP], [0.0, -40.0, 630.0, 600.0, 600.0])
    s = offtest.score_start(record(t, y), 600.0)
    assert s["lowest_rpm"] == -40.0 and s["overshoot"] == pytest.approx(5.0, rel=1e-9)
    assert s["settle_s"] == pytest.approx(1.8, abs=1e-9)
    test = offtest.start_test(600.0, 0.5)
    assert test.load == ((0.0, 0.5),) and test.values == (600.0,)


def test_staircase_error_counts_from_settle_after_each_step():
    test = offtest.staircase_test()
    t = np.arange(0.0, test.stop + 1e-9, control.SAMPLE)
    ref = control.reference_at(test, t)
    y = ref.copy()
    third = (t >= test.times[2]) & (t < test.times[3])
    y[third & (t < test.times[2] + offtest.SETTLE)] *= 1.10        # a transient before SETTLE: not counted
    y[third & (t >= test.times[2] + offtest.SETTLE)] *= 1.004       # 0.4 % after it: counted
    lead = 6 * control.SAMPLE
    early = (t >= test.times[4] - lead) & (t < test.times[4])
    y[early] = ref[early] * 1.03                                      # moving toward the next step early: not counted
    y[(t >= test.times[4] - lead - control.SAMPLE) & (t < test.times[4] - lead)] *= 1.002   # the sample before: counted
    errors = offtest.score_staircase(record(t, y), test, lead)
    assert len(errors) == len(test.times) - 1
    assert errors[1] == pytest.approx(0.4, rel=1e-6) and errors[2] == pytest.approx(0.2, rel=1e-6)
    assert max(errors[:1] + errors[3:]) == pytest.approx(0.0, abs=1e-12)


def test_scenarios_lie_off_the_tests_and_seed_their_own_noise():
    """The load cases are not R5's point, the staircase holds speeds none of R1–R4 holds, and the noise seeds are
    none of the tests' (control.SEED + 0 ... 5); motor_system passes a noise seed to the tachometer."""
    assert all((s, q) != (control.HIGH, control.RATED_TORQUE) for s, q in offtest.LOAD_CASES)
    held = {control.HIGH, control.LOW}
    assert not held & {v for _, v in offtest.STAIRCASE}
    assert not set(offtest.NOISE_SEEDS) & {control.SEED + k for k in range(6)}
    sd = control.motor_system("L1000", "NARX_MPC", 6, None, definition=offtest.load_test(1000.0, 0.5), noise_seed=7)
    tacho = next(c for c in sd.system.elements if c.name == "tacho")
    seeds = [p.value for b in tacho.parameter_bindings for p in b.parameter_set.parameters if p.name == "seed"]
    assert seeds == [7]


def test_report_counts_a_never_recovered_run_as_the_worst():
    def runs(last):
        one = {"recovery_s": 0.5, "recovery_off_s": 0.4, "error_under_load": 0.2}
        return [[one]] * (len(offtest.LOAD_CASES) - 1) + [[last]]
    starts = [[{"lowest_rpm": -20.0, "overshoot": 3.0, "settle_s": 2.0}]] * len(offtest.START_CASES)
    never = [[{"lowest_rpm": -130.0, "overshoot": 20.0, "settle_s": float("nan")}]] * len(offtest.START_CASES)
    fine = {"NARX_MPC": {"loads": runs({"recovery_s": 0.9, "recovery_off_s": 0.3, "error_under_load": 0.3}),
                         "starts": starts, "staircase": [0.5, 0.7]}}
    stuck = {"NARX_MPC": {"loads": runs({"recovery_s": float("nan"), "recovery_off_s": 0.3, "error_under_load": 4.0}),
                          "starts": never, "staircase": [0.5, 0.6]}}
    text = offtest.report({1: fine, 2: stuck}, "t", noise_seeds=[5])
    speed, torque = offtest.LOAD_CASES[-1]
    assert f"| {speed:g} rpm, {torque:g} N·m | inf s / inf s | 0.30 s / 0.30 s | 2.15 % / 4.00 % |" in text
    assert "median 0.55 %, worst 0.70 %" in text
    speed, torque = offtest.START_CASES[0]
    assert f"| {speed:g} rpm, {torque:g} N·m | -75 / -130 rpm | 11.5 / 20.0 % | inf / inf s |" in text
    assert "within 1 s of the step and of the removal: 1/2 (1)." in text
