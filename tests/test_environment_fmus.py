"""The environment FMUs (Disturbances, Instruments, Schedule; FMI 2.0 and 3.0 CS): behaviour.

The generic FMI checks (fmpy validate, XSDs, simulate_fmu, state machine, FMU-state refusals,
terminate/free orders, instantiation refusals) run on these FMUs in tests/test_compliance.py.
Here, per block:
 * Disturbances: bit-identical to the Python reference of the documented generator and AR(1)
   recursion; sigma and the lag-1 autocorrelation phi of long runs within sampling tolerance;
   clipping; seeds; FMU-state round trip; reset; one long doStep = many short ones; nominal
   feedthrough; refused parameters.
 * Instruments: bit-identical to the Python reference; dead time exact at sample resolution;
   filter step response; filtered noise std sigma*sqrt(alpha/(2 - alpha)); relative noise;
   long step = short steps; FMU-state round trip; no start-up transient; refused dead times.
 * Schedule: the S1 §4.3 open-loop timeline (docs/sources.md D9) and Tables 6.1-6.4 exactly; step vs ramp;
   malformed tables refused with a message.
 * libcosim and Ecos (FMI 2.0) give the same outputs as fmpy for the same seed.
All runs use fixed seeds: the tests are deterministic.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import (BIO_FMU_NAMES, CTRL_FMU_NAMES, DIST, ENV_FMU_NAMES, ERROR, MEMCHECK_FMU_NAMES, MOTOR_FMU_NAMES, OK, WARNING,
                      build_fmus, fmu_path, get_fmu, load_fmu)
from neurocosim import environment as env

H = 60.0
WIDE = {f"{b}[{i}]": (-1e30 if b == "lower" else 1e30) for b in ("lower", "upper") for i in (1, 2, 3)}


def _fixture(name):
    @pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
    def f(request, built_fmus, fmu_cache, tmp_path_factory):
        return get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, name, request.param)
    return f


dist_fmu = _fixture("Disturbances")
instr_fmu = _fixture("Instruments")
sched_fmu = _fixture("Schedule")

Y3 = ["y[1]", "y[2]", "y[3]"]
Y4 = ["y[1]", "y[2]", "y[3]", "y[4]"]


def series(p, n, h=H, names=Y3):
    """Outputs at the current time, then after each of n steps: array (n + 1) x len(names)."""
    rows = [p.get_real(names)]
    rows += p.run(n, h, names, allow_warning=False)
    return np.array(rows)


def step_to(p, t_end, h):
    """Steps of h up to t_end, the last one shorter if h does not divide the span."""
    while p.time < t_end - 1e-9:
        assert p.do_step(min(h, t_end - p.time)) == OK, p.log_text()
    assert p.time == pytest.approx(t_end, rel=1e-12)


# =============================================================================================
# the generator


def test_generator_reference_vectors():
    """The Python transcription (which the FMUs match bit for bit, below) reproduces the published
    splitmix64 and xoshiro256** outputs."""
    assert env._splitmix64(0)[1] == 0xE220A8397B1DCDAF
    r = env.Rng(0, 0, 0)
    r.s = [1, 2, 3, 4]
    assert [r.next() for _ in range(4)] == [11520, 0, 1509978240, 1215971899390074240]
    g = env.Rng(1, 1, 1)
    x = np.array([g.gauss() for _ in range(100000)])
    assert abs(x.mean()) < 4 / math.sqrt(len(x)) and abs(x.std() - 1) < 4 / math.sqrt(2 * len(x))


# =============================================================================================
# all three


def test_outputs_in_initialization_mode(env_fmu, make_plant):
    """Outputs read in initialization mode are those of the initial state (before and after a
    set), and equal the outputs after exitInitializationMode."""
    names = env_fmu.output_names
    p = make_plant(env_fmu)
    p.instantiate()
    p.set({"seed": 3} if "seed" in env_fmu.vr else {"n[1]": 1})
    p.enter_initialization()
    first = p.get_real(names)
    settable = (env_fmu.names("input") or [None])[0]
    if settable:
        assert p.set_real({settable: 0.5}) == OK
        changed = p.get_real(names)
        assert changed != first, "an input set in initialization mode is not seen by the outputs"
        first = changed
    assert p.exit_initialization() == OK
    assert p.get_real(names) == first


# =============================================================================================
# Disturbances


def test_drift_is_the_documented_generator(dist_fmu, make_plant):
    """y = nominal + d with d bit-identical to the Python reference (env_common.h algorithm)."""
    for stationary in (False, True):
        p = make_plant(dist_fmu, f"ref{stationary}").setup({"seed": 7, "stationaryStart": stationary, **WIDE})
        got = series(p, 500)
        last_d = p.get_real(["d[1]", "d[2]", "d[3]"])
        for i, (nominal, sigma) in enumerate([(0.35, 0.007), (0.3, 0.007), (0.8, 0.03)]):
            ref = env.drift_reference(7, i + 1, 500, sigma, 7200.0, 60.0, stationary)
            assert got[:, i].tolist() == [nominal + x for x in ref], f"channel {i + 1}"
            assert last_d[i] == ref[-1]
        if not stationary:
            assert got[0].tolist() == [0.35, 0.3, 0.8], "d_0 = 0: the run starts at the nominal values"
        p.free()


@pytest.mark.parametrize("phi", [0.5, 0.9, math.exp(-60.0 / 7200.0)], ids=["phi0.5", "phi0.9", "spec"])
def test_drift_statistics(dist_fmu, make_plant, phi):
    """2e4 updates: mean 0, std sigma, lag-1 autocorrelation phi within 4 standard errors."""
    n, sigma = 20000, 2.5
    tau = -H / math.log(phi)
    p = make_plant(dist_fmu).setup({"seed": 12345, "stationaryStart": True, "nominal[1]": 0.0,
                                    "sigma[1]": sigma, "tau[1]": tau, **WIDE})
    x = series(p, n, names=["y[1]"])[:, 0]
    se_rel_std = math.sqrt((1 + phi ** 2) / (2 * n * (1 - phi ** 2)))
    se_mean = sigma * math.sqrt((1 + phi) / (n * (1 - phi)))
    se_r1 = math.sqrt((1 - phi ** 2) / n)
    r1 = float(np.corrcoef(x[:-1], x[1:])[0, 1])
    assert abs(x.mean()) <= 4 * se_mean, (x.mean(), se_mean)
    assert abs(x.std() / sigma - 1) <= 4 * se_rel_std, (x.std(), sigma, se_rel_std)
    assert abs(r1 - phi) <= 4 * se_r1 + 2.0 / n, (r1, phi, se_r1)


def test_drift_clipping(dist_fmu, make_plant):
    p = make_plant(dist_fmu).setup({"seed": 3, "nominal[3]": 0.9, "sigma[3]": 0.2, "tau[3]": 600.0,
                                    "lower[3]": 0.7, "upper[3]": 1.0})
    y, d = [], []
    for _ in range(3000):
        assert p.do_step(H) == OK
        y.append(p.get_real(["y[3]"])[0])
        d.append(p.get_real(["d[3]"])[0])
    y, d = np.array(y), np.array(d)
    assert y.min() == 0.7 and y.max() == 1.0, "both limits are hit"
    assert np.array_equal(y, np.minimum(np.maximum(0.9 + d, 0.7), 1.0))
    assert (0.9 + d > 1.0).sum() > 100 and (0.9 + d < 0.7).sum() > 100


def test_drift_seeds(dist_fmu, make_plant):
    runs = {}
    for name, seed in (("a", 42), ("b", 42), ("c", 43)):
        runs[name] = series(make_plant(dist_fmu, name).setup({"seed": seed}), 200)
    assert np.array_equal(runs["a"], runs["b"]), "same seed, different sequence"
    assert not np.array_equal(runs["a"][1:, 0], runs["c"][1:, 0]), "different seeds, same sequence"
    d = runs["a"][1:] - runs["a"][0]
    assert np.corrcoef(d[:, 0], d[:, 1])[0, 1] < 0.5, "channels share a stream"
    neg = series(make_plant(dist_fmu, "neg").setup({"seed": -1}), 50)
    assert not np.array_equal(neg[1:, 0], runs["a"][1:51, 0])


def test_drift_two_instances_interleaved(dist_fmu, make_plant):
    single = series(make_plant(dist_fmu, "single").setup({"seed": 5}), 100)
    a = make_plant(dist_fmu, "A").setup({"seed": 5})
    b = make_plant(dist_fmu, "B").setup({"seed": 6})
    rows = [a.get_real(Y3)]
    for _ in range(100):
        assert a.do_step(H) == OK and b.do_step(H) == OK
        rows.append(a.get_real(Y3))
    assert np.array_equal(np.array(rows), single)


def test_drift_state_round_trip(dist_fmu, make_plant):
    p = make_plant(dist_fmu).setup({"seed": 9, "stationaryStart": True})
    p.run(100, H, Y3)
    t1 = p.time
    state = p.get_state()
    first = series(p, 50)
    assert p.set_state(state) == OK
    p.time = t1
    assert np.array_equal(series(p, 50), first), "setFMUstate did not replay the sequence"
    data = p.serialize(state)
    q = make_plant(dist_fmu, "fresh").setup({"seed": 1})
    s2 = q.deserialize(data)
    assert q.set_state(s2) == OK
    q.time = t1
    assert np.array_equal(series(q, 50), first), "deserialized state in a fresh instance differs"
    assert p.free_state(state) == OK and q.free_state(s2) == OK


def test_drift_reset_replays(dist_fmu, make_plant):
    values = {"seed": 77, "sigma[1]": 0.05, "stationaryStart": True}
    p = make_plant(dist_fmu).setup(values)
    first = series(p, 120)
    for _ in range(2):
        assert p.reset() == OK
        p.initialize(values)
        assert np.array_equal(series(p, 120), first)


@pytest.mark.parametrize("small", [1.0, 7.0, 0.1], ids=["h1", "h7", "h0.1"])
def test_drift_long_step_equals_short_steps(dist_fmu, make_plant, small):
    values = {"seed": 21, "interval[2]": 90.0, "interval[3]": 45.0}
    big = make_plant(dist_fmu, "big").setup(values)
    little = make_plant(dist_fmu, "little").setup(values)
    span = 3600.0
    assert big.do_step(span) == OK
    step_to(little, span, small)
    assert big.get_real(Y3) == little.get_real(Y3)
    assert big.get_real(["d[1]", "d[2]", "d[3]"]) == little.get_real(["d[1]", "d[2]", "d[3]"])
    assert big.get_real(Y3) != [0.35, 0.3, 0.8]


def test_drift_updates_at_multiples_of_the_interval(dist_fmu, make_plant):
    """d changes only at t = k * interval (here 120 s), held in between."""
    p = make_plant(dist_fmu).setup({"seed": 4, "interval[1]": 120.0})
    last, changes = p.get_real(["d[1]"])[0], []
    for k in range(1, 61):
        p.do_step(10.0)
        d = p.get_real(["d[1]"])[0]
        if d != last:
            changes.append(p.time)
        last = d
    assert changes == pytest.approx([120.0 * k for k in range(1, 6)])


def test_nominal_upset_is_instantaneous(dist_fmu, make_plant):
    """S1 Ch. VI: an upset replaces the nominal value, the drift continues on top."""
    p = make_plant(dist_fmu).setup({"seed": 8})
    p.run(30, H, Y3)
    d = p.get_real(["d[1]"])[0]
    assert p.set_real({"nominal[1]": 0.42}) == OK
    assert p.get_real(["y[1]"]) == [0.42 + d], "the new nominal value reaches y before the next step"
    ref = make_plant(dist_fmu, "ref").setup({"seed": 8})
    ref.run(30, H, Y3)
    p.run(20, H, Y3)
    ref.run(20, H, Y3)
    assert p.get_real(["d[1]"]) == ref.get_real(["d[1]"]), "the drift does not depend on the nominal"


@pytest.mark.parametrize("name,value", [("sigma[1]", -0.1), ("tau[2]", -1.0), ("interval[3]", 0.0),
                                        ("interval[1]", math.nan), ("nominal[2]", math.inf)])
def test_drift_bad_values_refused(dist_fmu, make_plant, name, value):
    p = make_plant(dist_fmu)
    p.instantiate()
    assert p.set({name: value}) == ERROR
    assert any(name in m for m in p.messages(ERROR)), p.logs


def test_drift_empty_clip_interval_refused(dist_fmu, make_plant):
    p = make_plant(dist_fmu)
    p.instantiate()
    assert p.set({"lower[2]": 0.6, "upper[2]": 0.5}) == OK
    p.enter_initialization()
    assert p.exit_initialization() == ERROR
    assert any("lower[2]" in m and "upper[2]" in m for m in p.messages(ERROR)), p.logs


def test_drift_nonzero_start_time(dist_fmu, make_plant):
    """Start at t0 = 30 s: d_0 belongs to t0, updates at 60, 120, ... with the same numbers."""
    p = make_plant(dist_fmu).setup({"seed": 7, **WIDE}, start_time=30.0)
    p.time = 30.0
    ys = [p.get_real(["y[1]"])[0]]
    p.do_step(30.0)
    ys.append(p.get_real(["y[1]"])[0])
    p.do_step(60.0)
    ys.append(p.get_real(["y[1]"])[0])
    ref = env.drift_reference(7, 1, 2, 0.007, 7200.0, 60.0)
    assert ys == [0.35 + x for x in ref]


# =============================================================================================
# Instruments


def drive(p, u_at, n, names=Y4, h=H):
    """Set the inputs u_at(t) at every communication point, step; outputs after each step."""
    rows = []
    for _ in range(n):
        p.set_real(u_at(p.time))
        assert p.do_step(h) <= WARNING, p.log_text()
        rows.append(p.get_real(names))
    return np.array(rows)


def test_instruments_are_the_documented_chain(instr_fmu, make_plant):
    """y bit-identical to the Python reference (dead time, noise, relative noise, filter)."""
    cfg = {"seed": 31, "u[1]": 1.0, "u[2]": 100.0, "u[3]": 0.1, "u[4]": -2.0,
           "sigma[1]": 0.05, "deadTime[2]": 300.0, "sigmaRel[2]": 0.005, "sigma[3]": 1e-3,
           "sigmaRel[3]": 0.01, "alpha[3]": 1.0, "deadTime[4]": 60.0, "alpha[4]": 0.2, "sigma[4]": 0.3}
    p = make_plant(instr_fmu).setup(cfg)
    start = p.get_real(Y4)

    def u_at(t):
        k = round(t / H)
        return {"u[1]": 1.0 + 0.01 * k, "u[2]": 100.0 + (5.0 if k >= 10 else 0.0),
                "u[3]": 0.1 * math.cos(k), "u[4]": -2.0}
    got = drive(p, u_at, 40)
    # the sample at t = k*H (k >= 1) sees the input set at the step start (k - 1)*H
    for i, (dead, sigma, rel, alpha) in enumerate([(0, 0.05, 0, 0.5), (5, 0, 0.005, 0.5),
                                                    (0, 1e-3, 0.01, 1.0), (1, 0.3, 0, 0.2)]):
        name = f"u[{i + 1}]"
        u = [cfg[name]] + [u_at(k * H)[name] for k in range(40)]
        ref = env.instrument_reference(31, i + 1, u, dead, sigma, rel, alpha)
        assert start[i] == ref[0], f"channel {i + 1} at t = 0"
        assert got[:, i].tolist() == ref[1:], f"channel {i + 1}"


def test_dead_time_delays_a_step_exactly(instr_fmu, make_plant):
    """No noise, no filter: the step arrives exactly deadTime later than without dead time."""
    dead = {1: 0.0, 2: 300.0, 3: 180.0, 4: 7620.0}     # 4: 127 samples, inside the buffer
    cfg = {"seed": 1, **{f"deadTime[{i}]": d for i, d in dead.items()},
           **{f"alpha[{i}]": 1.0 for i in dead}}
    p = make_plant(instr_fmu).setup(cfg)
    t_step = 600.0
    rows = drive(p, lambda t: {f"u[{i}]": (1.0 if t >= t_step else 0.0) for i in dead}, 150)
    times = H * np.arange(1, 151)
    first = {i: times[np.argmax(rows[:, i - 1] == 1.0)] for i in dead}
    assert first[1] == t_step + H, "the input set at 600 s is sampled at the next instant, 660 s"
    for i, d in dead.items():
        assert first[i] - first[1] == d, f"channel {i}"
        assert set(rows[:, i - 1]) <= {0.0, 1.0}


def test_filter_step_response(instr_fmu, make_plant):
    alphas = [0.5, 0.2, 1.0, 0.05]
    p = make_plant(instr_fmu).setup({f"alpha[{i}]": a for i, a in enumerate(alphas, 1)})
    rows = drive(p, lambda t: {f"u[{i}]": 1.0 for i in range(1, 5)}, 30)
    for i, a in enumerate(alphas):
        yf, ref = 0.0, []
        for _ in range(30):
            yf += a * (1.0 - yf)
            ref.append(yf)
        assert rows[:, i].tolist() == ref
        closed = [1 - (1 - a) ** (k + 1) for k in range(30)]
        assert rows[:, i] == pytest.approx(closed, abs=1e-14)


def test_noise_std_after_filter(instr_fmu, make_plant):
    """2e4 samples of white noise sigma: filtered std sigma*sqrt(alpha/(2 - alpha)) (docs/sources.md D3)."""
    n, sigma = 20000, 0.01
    alphas = [0.5, 1.0, 0.2, 0.5]
    cfg = {"seed": 2024, **{f"alpha[{i}]": a for i, a in enumerate(alphas, 1)},
           **{f"sigma[{i}]": sigma for i in range(1, 5)}, "u[4]": 0.5, "deadTime[4]": 300.0}
    p = make_plant(instr_fmu).setup(cfg)
    rows = np.array(p.run(n, H, Y4 + ["noisy[1]"], allow_warning=False))
    for i, a in enumerate(alphas):
        x = rows[:, i] - (0.5 if i == 3 else 0.0)
        phi = 1 - a
        se = math.sqrt((1 + phi ** 2) / (2 * n * (1 - phi ** 2)))
        expected = env.filtered_noise_std(sigma, a)
        assert abs(x.std() / expected - 1) <= 4 * se, (i + 1, x.std(), expected)
        if a < 1:
            r1 = float(np.corrcoef(x[:-1], x[1:])[0, 1])
            assert abs(r1 - phi) <= 4 * math.sqrt((1 - phi ** 2) / n) + 2.0 / n
    assert abs(rows[:, 4].std() / sigma - 1) <= 4 / math.sqrt(2 * n), "noise before the filter"


def test_relative_noise(instr_fmu, make_plant):
    """sigmaRel is a fraction of the current value; combined with sigma as sqrt(a^2 + b^2)."""
    n = 20000
    cfg = {"seed": 5, "u[1]": 100.0, "sigmaRel[1]": 0.005, "u[2]": 200.0, "sigmaRel[2]": 0.005,
           "u[3]": 100.0, "sigmaRel[3]": 0.003, "sigma[3]": 0.4, "u[4]": 0.0, "sigmaRel[4]": 0.5,
           **{f"alpha[{i}]": 1.0 for i in range(1, 5)}}
    p = make_plant(instr_fmu).setup(cfg)
    rows = np.array(p.run(n, H, Y4, allow_warning=False))
    for i, (u, expected) in enumerate([(100.0, 0.5), (200.0, 1.0), (100.0, 0.5)]):
        assert abs(rows[:, i].std() / expected - 1) <= 4 / math.sqrt(2 * n), (i + 1, rows[:, i].std())
        assert abs(rows[:, i].mean() - u) <= 4 * expected / math.sqrt(n)
    assert (rows[:, 3] == 0.0).all(), "relative noise on a zero value is zero"


@pytest.mark.parametrize("small", [1.0, 7.0, 0.1], ids=["h1", "h7", "h0.1"])
def test_instruments_long_step_equals_short_steps(instr_fmu, make_plant, small):
    cfg = {"seed": 6, "u[1]": 2.0, "sigma[1]": 0.1, "deadTime[2]": 300.0, "u[2]": 1.0,
           "sigma[2]": 0.01, "interval[3]": 45.0, "sigma[3]": 1.0, "interval[4]": 600.0,
           "sigmaRel[4]": 0.1, "u[4]": 3.0}
    big = make_plant(instr_fmu, "big").setup(cfg)
    little = make_plant(instr_fmu, "little").setup(cfg)
    span = 3600.0
    for p in (big, little):
        p.set_real({"u[2]": 1.5})           # held over the whole span
    assert big.do_step(span) == OK
    step_to(little, span, small)
    assert big.get_real(Y4) == little.get_real(Y4)
    assert big.get_real(["noisy[2]"]) == little.get_real(["noisy[2]"])


def test_instruments_state_round_trip(instr_fmu, make_plant):
    cfg = {"seed": 13, "deadTime[1]": 600.0, "sigma[1]": 0.1, "sigma[2]": 0.2, "deadTime[3]": 60.0}
    p = make_plant(instr_fmu).setup(cfg)
    drive(p, lambda t: {"u[1]": t / 3600.0, "u[3]": math.sin(t / 600.0)}, 20)
    t1 = p.time
    state = p.get_state()
    u_at = (lambda t: {"u[1]": 5.0 - t / 3600.0, "u[3]": math.cos(t / 300.0)})
    first = drive(p, u_at, 30)
    assert p.set_state(state) == OK
    p.time = t1
    assert np.array_equal(drive(p, u_at, 30), first), "setFMUstate did not replay (delay line, noise)"
    data = p.serialize(state)
    q = make_plant(instr_fmu, "fresh").setup()
    s2 = q.deserialize(data)
    assert q.set_state(s2) == OK
    q.time = t1
    assert np.array_equal(drive(q, u_at, 30), first)
    assert p.free_state(state) == OK and q.free_state(s2) == OK


def test_instruments_reset_replays(instr_fmu, make_plant):
    cfg = {"seed": 99, "sigma[1]": 0.1, "deadTime[1]": 120.0, "u[1]": 1.0}
    p = make_plant(instr_fmu).setup(cfg)
    u_at = lambda t: {"u[1]": 1.0 + (t >= 600.0)}
    first = drive(p, u_at, 40)
    assert p.reset() == OK
    p.initialize(cfg)
    assert np.array_equal(drive(p, u_at, 40), first)


def test_instruments_start_without_transient(instr_fmu, make_plant):
    """Delay line and filter start at the initial input: a constant input gives a constant y."""
    cfg = {"u[1]": 0.98, "deadTime[1]": 300.0, "u[2]": 12.5, "alpha[2]": 0.1, "deadTime[2]": 7200.0,
           "u[3]": -1.0, "u[4]": 0.0}
    p = make_plant(instr_fmu)
    p.instantiate()
    p.set(cfg)
    p.enter_initialization()
    assert p.get_real(Y4) == [0.98, 12.5, -1.0, 0.0], "outputs in initialization mode"
    assert p.exit_initialization() == OK
    rows = drive(p, lambda t: {f"u[{i}]": cfg[f"u[{i}]"] for i in range(1, 5)}, 200)
    assert (rows == np.array([0.98, 12.5, -1.0, 0.0])).all()


def test_dead_time_too_long_refused(instr_fmu, make_plant):
    cap = int(instr_fmu.start["maxDelaySamples"])
    p = make_plant(instr_fmu)
    p.instantiate()
    p.set({"deadTime[2]": (cap + 1) * 60.0})
    p.enter_initialization()
    assert p.exit_initialization() == ERROR
    msgs = p.messages(ERROR)
    assert any("deadTime[2]" in m and str(cap) in m for m in msgs), msgs
    q = make_plant(instr_fmu, "fits")
    q.instantiate()
    q.set({"deadTime[2]": cap * 60.0})      # exactly the capacity: fine
    q.enter_initialization()
    assert q.exit_initialization() == OK
    r = make_plant(instr_fmu, "longer interval")
    r.instantiate()
    r.set({"deadTime[2]": (cap + 2) * 60.0, "interval[2]": 120.0})
    r.enter_initialization()
    assert r.exit_initialization() == OK


def test_dead_time_rounded_to_samples(instr_fmu, make_plant):
    p = make_plant(instr_fmu)
    p.instantiate()
    p.set({"deadTime[1]": 100.0, "alpha[1]": 1.0})
    p.enter_initialization()
    assert p.exit_initialization() == WARNING
    assert any("deadTime[1]" in m and "rounded to 2 samples" in m for m in p.messages(WARNING)), p.logs
    rows = drive(p, lambda t: {"u[1]": 1.0 if t >= 600 else 0.0}, 20, ["y[1]"])
    assert H * (1 + int(np.argmax(rows[:, 0] == 1.0))) == 660.0 + 120.0


@pytest.mark.parametrize("name,value", [("alpha[1]", 1.5), ("alpha[2]", -0.1), ("sigma[3]", -1.0),
                                        ("sigmaRel[4]", -0.01), ("deadTime[1]", -60.0),
                                        ("interval[2]", 0.0), ("u[1]", math.nan)])
def test_instruments_bad_values_refused(instr_fmu, make_plant, name, value):
    p = make_plant(instr_fmu)
    p.instantiate()
    assert p.set({name: value}) == ERROR
    assert any(name in m for m in p.messages(ERROR)), p.logs


def test_input_inside_a_long_step_is_the_step_start_value(instr_fmu, make_plant):
    """A doStep over 10 samples uses the input at its start for all of them (ZOH)."""
    p = make_plant(instr_fmu).setup({"alpha[1]": 1.0})
    p.set_real({"u[1]": 2.0})
    assert p.do_step(600.0) == OK
    assert p.get_real(["y[1]", "delayed[1]"]) == [2.0, 2.0]


# =============================================================================================
# Schedule


def sched_series(p, stop, h=H, names=Y4):
    return series(p, int(round(stop / h)), h, names)


def test_open_loop_step_timeline(sched_fmu, make_plant):
    """docs/sources.md D9: base 0-10 h, +step 10-20 h, base 20-30 h, -step 30-40 h, base 40-50 h (lab V +-10 %)."""
    tl = env.open_loop_step_test(0.243, 0.0243, "V")
    p = make_plant(sched_fmu).setup(tl.start_values())
    got = sched_series(p, tl.stop_time, names=["y[1]"])[:, 0]
    t = H * np.arange(len(got))
    expected = np.select([t < 36000, t < 72000, t < 108000, t < 144000],
                         [0.243, 0.243 + 0.0243, 0.243, 0.243 - 0.0243], 0.243)
    assert got.tolist() == expected.tolist()
    assert got.tolist() == [tl("V", x) for x in t]


@pytest.mark.parametrize("table", ["6.1", "6.2", "6.3", "6.4"])
def test_table_timelines(sched_fmu, make_plant, table):
    tl = env.TIMELINES[table]()
    p = make_plant(sched_fmu).setup(tl.start_values())
    got = sched_series(p, tl.stop_time)
    t = H * np.arange(len(got))
    for i, name in enumerate(tl.channels):
        assert got[:, i].tolist() == [tl(name, x) for x in t], f"{table} {name}"
    if table == "6.1":       # the printed events, read off at the printed times
        at = lambda h_, i: got[int(round(h_ * 60)), i]
        assert [at(h_, 0) for h_ in (10, 14.99, 15, 20, 25, 59)] == [0.90, 0.90, 0.91, 0.92, 0.93, 0.93]
        assert [at(h_, 1) for h_ in (10, 15, 20, 25)] == [0.014, 0.025, 0.035, 0.025]
        assert [at(h_, 2) for h_ in (29.99, 30, 35, 40, 60)] == [0.35, 0.42, 0.28, 0.35, 0.35]
        assert [at(h_, 3) for h_ in (44.99, 45, 50, 55)] == [0.3, 0.4, 0.2, 0.3]
    if table == "6.3":
        assert [got[int(h_ * 60), 2] for h_ in (0, 25, 35, 45, 55)] == [800.0, 900.0, 800.0, 700.0, 700.0]
    if table == "6.4":
        assert [got[int(h_ * 60), 3] for h_ in (0, 25, 35, 45, 55)] == [0.12, 0.14, 0.12, 0.10, 0.10]


def test_step_versus_ramp(sched_fmu, make_plant):
    pts = {"t": [600.0, 1200.0, 2400.0], "v": [1.0, 3.0, -1.0]}
    values = {}
    for i, mode in ((1, 0), (2, 1)):
        values.update({f"n[{i}]": 3, f"mode[{i}]": mode})
        for j in range(3):
            values[f"t[{i},{j + 1}]"] = pts["t"][j]
            values[f"v[{i},{j + 1}]"] = pts["v"][j]
    p = make_plant(sched_fmu).setup(values)
    got = sched_series(p, 3000.0, h=100.0, names=["y[1]", "y[2]"])
    t = 100.0 * np.arange(len(got))
    step = np.select([t < 600, t < 1200, t < 2400], [1.0, 1.0, 3.0], -1.0)
    ramp = np.interp(t, pts["t"], pts["v"])
    assert got[:, 0].tolist() == step.tolist()
    assert got[:, 1] == pytest.approx(ramp, abs=1e-15)
    assert got[t.tolist().index(900.0), 1] == 2.0 and got[t.tolist().index(1800.0), 1] == 1.0
    ref = env.Channel(pts["t"], pts["v"], mode=1)
    assert got[:, 1].tolist() == [ref(x) for x in t]


def test_schedule_breakpoint_reached_within_rounding(sched_fmu, make_plant):
    """1000 steps of 0.1 s sum to 100 s with rounding: the breakpoint at 100 s is taken there."""
    p = make_plant(sched_fmu).setup({"n[1]": 2, "t[1,2]": 100.0, "v[1,2]": 5.0})
    for k in range(999):
        p.do_step(0.1)
    assert p.get_real(["y[1]"]) == [0.0]
    p.do_step(0.1)
    assert p.get_real(["y[1]"]) == [5.0]


def test_schedule_unaligned_steps(sched_fmu, make_plant):
    """The value at each communication point, whatever the step: 7-s steps see the 100-s step at 105 s."""
    p = make_plant(sched_fmu).setup({"n[1]": 2, "t[1,1]": 50.0, "v[1,1]": -2.0, "t[1,2]": 100.0, "v[1,2]": 5.0})
    got = series(p, 20, 7.0, ["y[1]"])[:, 0]
    t = 7.0 * np.arange(21)
    assert got.tolist() == np.where(t >= 100.0, 5.0, -2.0).tolist()


def test_schedule_non_increasing_times_refused(sched_fmu, make_plant):
    p = make_plant(sched_fmu)
    p.instantiate()
    assert p.set({"n[3]": 3, "t[3,1]": 0.0, "t[3,2]": 3600.0, "t[3,3]": 3600.0}) == OK
    p.enter_initialization()
    assert p.exit_initialization() == ERROR
    assert any("t[3,3]" in m and "t[3,2]" in m and "increase" in m for m in p.messages(ERROR)), p.logs
    q = make_plant(sched_fmu, "decreasing")
    q.instantiate()
    q.set({"n[1]": 2, "t[1,1]": 100.0, "t[1,2]": 50.0})
    q.enter_initialization()
    assert q.exit_initialization() == ERROR and q.messages(ERROR)
    r = make_plant(sched_fmu, "unused")      # breakpoints beyond n[i] are not checked
    r.instantiate()
    r.set({"n[1]": 2, "t[1,2]": 100.0, "t[1,3]": 0.0})
    r.enter_initialization()
    assert r.exit_initialization() == OK


def test_schedule_bad_counts_refused(sched_fmu, make_plant):
    m = int(sched_fmu.start["maxBreakpoints"])
    p = make_plant(sched_fmu)
    p.instantiate()
    for name, value in (("n[2]", m + 1), ("n[1]", 0), ("mode[1]", 2), ("t[1,1]", math.nan)):
        p.clear_logs()
        assert p.set({name: value}) == ERROR, name
        assert any(name in m_ for m_ in p.messages(ERROR)), (name, p.logs)
    p.clear_logs()
    p.set({"n[2]": m + 1})
    assert any(str(m) in m_ and "breakpoints" in m_ for m_ in p.messages(ERROR)), p.logs
    assert p.set({"n[2]": m}) == OK


def test_schedule_too_long_for_the_build():
    tl = env.Timeline("long", {"a": env.Channel([float(k) for k in range(17)], [0.0] * 17)}, 100.0)
    with pytest.raises(ValueError, match="16"):
        tl.start_values()
    with pytest.raises(ValueError, match="increase"):
        env.Channel([0.0, 1.0, 1.0], [0.0, 1.0, 2.0])


# =============================================================================================
# variants with other channel counts


def test_variants_build_and_run(tmp_path, make_plant):
    """disturbances_model(n) etc. make FMUs of other sizes under their own names."""
    from neurocosim.fmubuild.environment_fmus import (disturbances_sources, instruments_sources,
                                                   schedule_sources)
    from neurocosim.fmubuild.fmu_builder import build_fmu
    dist, work = tmp_path / "dist", tmp_path / "work"
    made = {}
    for src, n in ((disturbances_sources(work, n_channels=5), 5),
                   (instruments_sources(work, n_channels=8, max_delay_samples=10), 8),
                   (schedule_sources(work, n_channels=2, max_breakpoints=4), 2)):
        path = build_fmu(src, 2, dist, work)
        fmu = load_fmu(path, tmp_path / src.model.identifier, src.model.identifier, 2)
        assert len(fmu.output_names) == n
        made[src.model.identifier] = fmu
    assert sorted(made) == ["Disturbances5", "Instruments8", "Schedule2x4"]
    p = make_plant(made["Disturbances5"]).setup({"seed": 7, "sigma[5]": 1.0})
    rows = series(p, 10, names=[f"y[{i}]" for i in range(1, 6)])
    assert rows[-1, 4] == env.drift_reference(7, 5, 10, 1.0, 7200.0)[-1]
    q = make_plant(made["Instruments8"])
    q.instantiate()
    q.set({"deadTime[8]": 660.0})
    q.enter_initialization()
    assert q.exit_initialization() == ERROR and any("10" in m for m in q.messages(ERROR))
    r = make_plant(made["Schedule2x4"])
    r.instantiate()
    assert r.set({"n[2]": 5}) == ERROR


# =============================================================================================
# libcosim and Ecos (FMI 2.0) against fmpy

ENGINE_SCRIPT = r"""
import json, sys
path, engine, values, names, n, h = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), json.loads(sys.argv[4]), int(sys.argv[5]), float(sys.argv[6])
rows = []
if engine == "libcosim":
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
    log_output_level(CosimLogLevel.FATAL)
    ex = CosimExecution.from_step_size(int(round(h * 1e9)))
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="block"))
    assert idx >= 0
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    for name, (kind, value) in values.items():
        setter = {"real": ex.real_initial_value, "int": ex.integer_initial_value,
                  "bool": ex.boolean_initial_value}[kind]
        assert setter(idx, vr[name], value), name
    for k in range(n):
        assert ex.step(1), f"step {k}: {ex.status()}"
        rows.append(obs.last_real_values(idx, [vr[x] for x in names]))
else:
    from ecospy.EcosSimulationStructure import EcosSimulationStructure
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.lib import EcosLib
    EcosLib.set_log_level("err")
    ss = EcosSimulationStructure()
    ss.add_model("block", path)
    cast = {"real": float, "int": int, "bool": bool}
    ss.add_parameter_set("init", {f"block::{k}": cast[kind](v) for k, (kind, v) in values.items()})
    sim = EcosSimulation(structure=ss, step_size=h)
    assert sim.init(parameter_set="init"), EcosLib.get_last_error()
    for k in range(n):
        sim.step()
        rows.append([sim.get_real(f"block::{x}") for x in names])
    sim.terminate()
    sim.free()
print(json.dumps(rows))
"""

ENGINE_CASES = {
    "Disturbances": ({"seed": ("int", 11), "stationaryStart": ("bool", True), "sigma[2]": ("real", 0.05),
                      "interval[3]": ("real", 120.0)}, Y3),
    "Instruments": ({"seed": ("int", 17), "u[1]": ("real", 0.9), "sigma[1]": ("real", 0.01),
                     "deadTime[2]": ("real", 300.0), "u[2]": ("real", 3.0), "sigmaRel[2]": ("real", 0.01),
                     "sigma[3]": ("real", 1.0), "alpha[3]": ("real", 1.0)}, Y4),
    "Schedule": ({"n[1]": ("int", 3), "t[1,2]": ("real", 1800.0), "t[1,3]": ("real", 3600.0),
                  "v[1,1]": ("real", 1.0), "v[1,2]": ("real", 2.0), "v[1,3]": ("real", -1.0),
                  "mode[2]": ("int", 1), "n[2]": ("int", 2), "t[2,2]": ("real", 7200.0),
                  "v[2,2]": ("real", 10.0)}, Y4),
}


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
@pytest.mark.parametrize("name", list(ENGINE_CASES))
def test_engines_match_fmpy(name, engine, request, built_fmus, fmu_cache, tmp_path_factory, make_plant):
    pytest.importorskip("libcosimpy" if engine == "libcosim" else "ecospy")
    fmu = get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, name, 2)
    values, names = ENGINE_CASES[name]
    n = 150
    p = make_plant(fmu).setup({k: v for k, (_, v) in values.items()})
    ref = p.run(n, H, names, allow_warning=False)
    proc = subprocess.run([sys.executable, "-c", ENGINE_SCRIPT, str(fmu.path), engine, json.dumps(values),
                           json.dumps(names), str(n), repr(H)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{engine} exited {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    rows = json.loads(proc.stdout.strip().splitlines()[-1])
    assert rows == ref, f"{engine} differs from fmpy"
    assert len({tuple(r) for r in ref}) > 2, "the comparison is trivial"


# =============================================================================================
# memory checking: ASan/UBSan build and valgrind, driven by tests/c_host/host_env.c, for the
# environment blocks, the controller FMUs (those in automatic, with limits and a setpoint step)
# and the motor drive

HOST_SRC = Path(__file__).parent / "c_host" / "host_env.c"
SANITIZE = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer"]
PLATFORM = {2: "linux64", 3: "x86_64-linux"}


def env_host(version: int, out: Path, flags) -> Path:
    import fmpy
    cmd = ["gcc", "-std=c99", "-D_GNU_SOURCE", f"-DFMI_VERSION={version}", "-g", "-O1", "-Wall",
           "-Wextra", "-Werror", *flags, "-I", str(Path(fmpy.__file__).parent / "c-code"),
           str(HOST_SRC), "-o", str(out), "-ldl", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return out


def env_host_args(fmu) -> list:
    binary = fmu.unzipdir / "binaries" / PLATFORM[fmu.version] / f"{fmu.name}.so"
    resources = (fmu.unzipdir / "resources").as_uri() if fmu.version == 2 \
        else str(fmu.unzipdir / "resources") + os.sep
    reals = [fmu.vr[n] for n in fmu.output_names + fmu.names("local", variability=("continuous",))]
    settable = [fmu.vr[n] for n in fmu.names("input") + fmu.names("parameter")]
    start = ",".join(f"{fmu.vr[n]}={v!r}" for n, v in HOST_START[fmu.name].items())
    booleans = ",".join(f"{fmu.vr[n]}={int(v)}" for n, v in HOST_BOOLEANS.get(fmu.name, {}).items())
    return [str(binary), fmu.md.guid, resources, ",".join(map(str, reals)), ",".join(map(str, settable)), start,
            booleans, repr(HOST_TIME_SCALE.get(fmu.name, 1.0))]


# Real start values of the host runs: noise, dead time and ramps active
HOST_START = {
    "Disturbances": {"sigma[1]": 0.1, "tau[2]": 120.0, "interval[3]": 45.0, "upper[1]": 0.4},
    "Instruments": {"sigma[1]": 0.1, "deadTime[1]": 300.0, "u[2]": 5.0, "sigmaRel[2]": 0.01,
                    "deadTime[3]": 7680.0, "sigma[3]": 1.0, "interval[4]": 30.0, "sigma[4]": 0.5},
    "Schedule": {"t[1,1]": 600.0, "v[1,1]": 1.0, "v[2,2]": 3.0, "v[3,1]": -1.0},
    # the controllers in automatic from the first step, with a setpoint step and limits that act
    "GMC_NN_LabColumn": {"xD": 0.90, "xB": 0.04, "xD_sp": 0.93, "xB_sp": 0.03, "dLmax": 0.01, "tauFFlag": 0.2},
    "GMC_NN_HighPurityColumn": {"xD": 0.9992, "xB": 0.0012, "xD_sp": 0.999, "xB_sp": 0.001},
    # NN_MBC: a setpoint step into a rate limit (the solve at a bound, the integral held)
    "NN_MBC_LabColumn": {"xD": 0.90, "xB": 0.04, "xD_sp": 0.93, "xB_sp": 0.03, "dLmax": 0.01, "tauFFlag": 0.2},
    "NN_MBC_HighPurityColumn": {"xD": 0.9992, "xB": 0.0012, "xD_sp": 0.999, "xB_sp": 0.001},
    # GMC_ETA: the same setpoint step into a rate limit, the estimate filtered (then held off its setpoints)
    "GMC_ETA_LabColumn": {"xD": 0.90, "xB": 0.04, "xD_sp": 0.93, "xB_sp": 0.03, "dLmax": 0.01, "tauEta": 0.5},
    "GMC_ETA_HighPurityColumn": {"xD": 0.9992, "xB": 0.0012, "xD_sp": 0.999, "xB_sp": 0.001},
    "PI_FF": {"xD": 0.90, "xB": 0.04, "xD_sp": 0.93, "xB_sp": 0.03, "Lmax": 0.3, "tauFFlead": 0.1,
              "tauFFlag": 0.2},
    # the motor drive accelerating under load (its scenario at 1/2400 of the time: steps of 25 ms)
    "InductionMotorDrive": {"u": 7.5, "tau_load": 0.3},
    # the inverse controller with its integral correction 10 rpm below the reference: the
    # correction integrates to its bound, the command saturates, the integration stops
    "NARX_Inverse": {"speed_ref": 1000.0, "speed": 990.0, "uStart": 2.0},
    # the chemostat moved off its steady state, toward washout
    "Chemostat": {"D": 0.42},
    # the chemostat's IMC controller far from its reference (the inverse saturates, the model runs)
    "NARX_Chemostat": {"S_ref": 1.3, "S": 0.6},
}
HOST_TIME_SCALE = {"InductionMotorDrive": 1 / 2400, "NARX_Inverse": 1 / 2400, "Chemostat": 1 / 10,
                   "NARX_Chemostat": 1 / 10}
HOST_BOOLEANS = {**{name: {"auto": True} for name in CTRL_FMU_NAMES},
                 "NARX_Inverse": {"withIntegral": True}, "NARX_Chemostat": {"withIMC": True}}
MEMCHECKED = MEMCHECK_FMU_NAMES          # from the registry (TestHints.suites)


@pytest.fixture(scope="session")
def env_sanitized(built_fmus, tmp_path_factory):
    root = tmp_path_factory.mktemp("env-asan")
    pairs = [(n, v) for n in MEMCHECKED for v in (2, 3)]
    errors = build_fmus(pairs, root / "dist", root / "work", extra_flags=SANITIZE + ["-g"])
    fmus = {p: load_fmu(root / "dist" / f"fmi{p[1]}" / f"{p[0]}.fmu", root / f"{p[0]}{p[1]}", *p)
            for p in pairs if p not in errors}
    hosts = {v: env_host(v, root / f"host_env{v}_asan", SANITIZE) for v in (2, 3)}
    return {"fmus": fmus, "hosts": hosts, "errors": errors}


@pytest.fixture(scope="session")
def env_plain_hosts(tmp_path_factory):
    root = tmp_path_factory.mktemp("env-hosts")
    return {v: env_host(v, root / f"host_env{v}", []) for v in (2, 3)}


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("name", MEMCHECKED)
def test_env_sanitizers_c_host(env_sanitized, name, version):
    err = env_sanitized["errors"].get((name, version))
    assert err is None, f"sanitizer build failed:\n{err}"
    fmu = env_sanitized["fmus"][(name, version)]
    env_vars = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=97",
                    UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=98")
    env_vars.pop("LD_PRELOAD", None)
    proc = subprocess.run([str(env_sanitized["hosts"][version]), *env_host_args(fmu)],
                          capture_output=True, text=True, env=env_vars, timeout=600)
    report = f"exit {proc.returncode}\n--- stdout (tail)\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-6000:]}"
    assert "ERROR: AddressSanitizer" not in proc.stderr, report
    assert "ERROR: LeakSanitizer" not in proc.stderr, report
    assert "runtime error" not in proc.stderr, report
    assert proc.returncode == 0 and " 0 failed" in proc.stdout, report


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("name", MEMCHECKED)
def test_env_valgrind_c_host(env_plain_hosts, name, version, request, built_fmus, fmu_cache, tmp_path_factory):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    fmu = get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, name, version)
    cmd = ["valgrind", "-q", "--error-exitcode=99", "--leak-check=full",
           "--errors-for-leak-kinds=definite,indirect", "--show-leak-kinds=definite,indirect",
           "--track-origins=yes", str(env_plain_hosts[version]), *env_host_args(fmu)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    report = f"exit {proc.returncode}\n--- stdout (tail)\n{proc.stdout[-3000:]}\n--- valgrind\n{proc.stderr[-8000:]}"
    assert proc.returncode == 0 and " 0 failed" in proc.stdout, report


# =============================================================================================
# rebuild from the shipped sources (fmpy's CMake build): same numbers as the shipped binary


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("name", ENV_FMU_NAMES)
def test_env_rebuild_from_sources(name, version, built_fmus, tmp_path):
    """sources/ (model file + env_common.h + glue) rebuilds with fmpy's CMake; the rebuilt binary
    gives bit-identical outputs for the same seed (a different compiler invocation, same numbers)."""
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.build import build_platform_binary
    assert (name, version) not in built_fmus, built_fmus.get((name, version))
    path = fmu_path(name, version, DIST)
    with zipfile.ZipFile(path) as zf:
        shipped_files = {n[len("sources/"):] for n in zf.namelist() if n.startswith("sources/")}
    assert "env_common.h" in shipped_files and f"{name.lower()}.c" in shipped_files
    config, = read_model_description(str(path)).buildConfigurations
    listed = {f for fileset in config.sourceFileSets for f in fileset.sourceFiles}
    assert listed == {f for f in shipped_files if f.endswith(".c")}
    unzipdir = tmp_path / "fmu"
    extract(str(path), str(unzipdir))
    shutil.rmtree(unzipdir / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipdir, build_dir=tmp_path / "cmake")
    start = {k: v for k, (_, v) in ENGINE_CASES[name][0].items()}
    kwargs = dict(stop_time=4 * 3600.0, output_interval=60.0, output=ENGINE_CASES[name][1], start_values=start)
    shipped, rebuilt = simulate_fmu(str(path), **kwargs), simulate_fmu(str(unzipdir), **kwargs)
    for out in ENGINE_CASES[name][1]:
        assert rebuilt[out].tolist() == shipped[out].tolist(), out


# =============================================================================================
# the three blocks around the lab column (fmpy loop): the docs/sources.md D3 presets and the wiring


def test_open_loop_chain_around_the_lab_column(request, built_fmus, fmu_cache, tmp_path_factory, make_plant):
    """Schedule (S1 §4.3 V steps) -> column; Schedule-free drifts F, z, eta -> column;
    column xD, xB, F, z -> Instruments. 20 h in 60-s Jacobi steps."""
    fmus = {n: get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, n, 2)
            for n in ("Schedule", "Disturbances", "Instruments", "LabColumn")}
    tl = env.open_loop_step_test(0.243, 0.0243, "V")
    sched = make_plant(fmus["Schedule"], "schedule").setup(tl.start_values())
    drift = make_plant(fmus["Disturbances"], "drift").setup(env.disturbance_start_values("LabColumn", seed=4))
    instr = make_plant(fmus["Instruments"], "instr")
    instr.instantiate()
    instr.set(env.instrument_start_values("LabColumn", seed=4))
    col = make_plant(fmus["LabColumn"], "column").setup({"V": 0.243})
    true0 = col.get_real(["xD", "xB"]) + drift.get_real(["y[1]", "y[2]"])
    instr.initialize({f"u[{i}]": v for i, v in enumerate(true0, 1)})
    rows = []
    for _ in range(20 * 60):
        V, = sched.get_real(["y[1]"])
        F, z, eta = drift.get_real(Y3)
        xD, xB = col.get_real(["xD", "xB"])
        assert col.set_real({"V": V, "F": F, "z": z, "eta": eta}) <= WARNING
        assert instr.set_real({"u[1]": xD, "u[2]": xB, "u[3]": F, "u[4]": z}) == OK
        for p in (sched, drift, instr, col):
            assert p.do_step(H) <= WARNING, p.log_text()
        rows.append([xD, xB, F, z] + instr.get_real(Y4))
    rows = np.array(rows)
    assert np.isfinite(rows).all()
    err = rows[1:, 4] - rows[:-1, 0]                 # measured xD minus the true xD it sampled
    assert abs(err.std() / env.filtered_noise_std(1e-3, 0.5) - 1) < 0.3
    assert rows[:, 2].std() > 0.002, "the feed-rate drift is active"
    assert rows[599, 0] < rows[-1, 0] - 0.01 or rows[-1, 0] < rows[599, 0] - 0.01, "the V step moves xD"
