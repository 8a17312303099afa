"""The motor identification experiment (experiments.motor.identification, S3 §3, §5.1): the
sampling rule, the PRBS, the co-simulated acquisition and its DAQ timing convention, the fits on a
short record, and the committed nets and data of `neurocosim identify`."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.motor import identification as mi
from neurocosim.experiments.motor.excitation import dwell_statistics, excitation
from neurocosim.nn import OnnxPredictor, load_onnx
from neurocosim.nn.narx import forward_lags, forward_regressors, inverse_regressors


@pytest.fixture(scope="module")
def built(built_fmus):
    assert not built_fmus, built_fmus
    return DIST


def test_settling_time_gives_the_sampling_time(built):
    t = mi.settling_time(fmu_path("InductionMotorDrive", 2, built))
    assert 0.8 < t < 1.3                                  # inverter 0.2 s + mechanics ~0.17 s
    assert round(t / 40, 3) == 0.025                      # S3 §5.1: settling time / 40 = 25 ms


def test_excitation_is_random_in_amplitude_and_hold_time():
    """Seeded; switches on samples; every hold at least the longest inverse horizon (the command is
    held over any horizon the inverse looks across), short and long holds both present; levels
    inside 0–10 V; each half has levels across the whole range; fits the 256-level schedule."""
    Ts, settle = 0.025, 1.0
    longest = max(mi.INVERSE_HORIZONS)
    for seed in range(1100, 1110):
        ex = excitation(6000, Ts, settle, longest, seed)
        again = excitation(6000, Ts, settle, longest, seed)
        np.testing.assert_array_equal(ex.levels, again.levels)
        t = ex.times
        assert t[0] == 0.0 and len(t) <= 256
        np.testing.assert_allclose(t / Ts, np.round(t / Ts), atol=1e-9)
        holds = np.round(np.diff(t) / Ts).astype(int)
        assert holds.min() >= longest and holds.max() <= 3 * settle / Ts + 1
        assert 0.3 < ex.short.mean() < 0.7
        assert ex.levels.min() >= 0.0 and ex.levels.max() <= 10.0
        for half in (t < 75.0, t >= 75.0):
            # one level in each volt of the range per half (the balance fills every bin)
            assert set(np.floor(ex.levels[half]).astype(int)) >= set(range(10))


def test_excitation_ramps_reach_each_level_at_its_time():
    """With ramps: seeded; about ramp_share of the level changes are ramps at a rate inside RAMP_RATE
    (to the rounding to whole samples); the Schedule channel (ramp mode, two breakpoints a level),
    sampled as the FMU samples it, moves linearly over each ramp, reaches the level at its time and
    holds it for at least the longest horizon; steps stay one-sample moves. Without ramps the channel
    is the step-mode table of the levels. Seeds 1100-1109 fit the identification's Schedule builds."""
    from neurocosim.experiments.motor.excitation import RAMP_RATE

    Ts, settle, longest = 0.025, 1.0, max(mi.INVERSE_HORIZONS)
    for seed in range(1100, 1110):
        ex = excitation(4000, Ts, settle, longest, seed, ramp_share=0.5)
        np.testing.assert_array_equal(ex.ramp_samples, excitation(4000, Ts, settle, longest, seed,
                                                                  ramp_share=0.5).ramp_samples)
        assert 0.3 < (ex.ramp_samples > 0).mean() < 0.6
        channel = ex.schedule(Ts)
        assert channel.mode == 1 and len(channel.times) == 2 * len(ex.times) - 1
        k = np.round(ex.times / Ts).astype(int)
        u = np.array([channel(i * Ts) for i in range(k[-1] + 1)])
        for j in range(1, len(k)):
            n = ex.ramp_samples[j]
            assert u[k[j]] == pytest.approx(ex.levels[j])
            held = u[k[j]:k[j + 1] - max(1, ex.ramp_samples[j + 1]) + 1] if j + 1 < len(k) else u[k[j]:]
            assert np.all(held == u[k[j]]) and (len(held) >= longest or j + 1 == len(k))
            if n:
                move = u[k[j] - n:k[j] + 1]
                assert move[0] == pytest.approx(ex.levels[j - 1])
                np.testing.assert_allclose(np.diff(move), (ex.levels[j] - ex.levels[j - 1]) / n, atol=1e-9)
                rate = abs(ex.levels[j] - ex.levels[j - 1]) / (n * Ts)
                assert RAMP_RATE[0] * n / (n + 0.5) <= rate <= RAMP_RATE[1] * n / (n - 0.5)
            else:
                assert u[k[j] - 1] == pytest.approx(ex.levels[j - 1])
        full = mi.command_schedule(2 * mi.N_DYNAMIC, Ts, settle, seed, ramp_share=mi.RAMP_SHARE)
        assert mi.schedule_variant(full)[1] >= len(full.times)
    steps = excitation(4000, Ts, settle, longest, 1100).schedule(Ts)
    assert steps.mode == 0 and steps.times == list(excitation(4000, Ts, settle, longest, 1100).times)


def test_committed_data_cover_the_speed_range():
    """The dwell statistics of the committed record: every 150-rpm speed bin holds at least 3 %
    of each half's samples (an even cover: 10 %), no bin more than 20 %."""
    data = np.loadtxt(mi.MODEL_DIR / "identification.csv", delimiter=",", skiprows=1)
    for half in (slice(0, mi.N_TRAIN), slice(mi.N_TRAIN, None)):
        st = dwell_statistics(data[half, 3], data[half, 1], mi.SPEED_FULL_SCALE, 0.025, 1.0)
        assert 0.03 <= st["speed_share_min"] and st["speed_share_max"] <= 0.2, st["speed_share"]
        assert sum(st["speed_share"]) == pytest.approx(1.0)
        assert st["hold_min_s"] > 0 and st["holds"] > 40
    dynamic = np.loadtxt(mi.MODEL_DIR / mi.DYNAMIC_FILE, delimiter=",", skiprows=1)
    for half in (slice(0, mi.N_DYNAMIC), slice(mi.N_DYNAMIC, None)):
        st = dwell_statistics(dynamic[half, 3], dynamic[half, 1], mi.SPEED_FULL_SCALE, 0.025, 1.0)
        assert 0.03 <= st["speed_share_min"] and st["speed_share_max"] <= 0.2, st["speed_share"]
        assert 0.15 < st["ramp_share"] < 0.5 and st["holds"] > 40
    summary = json.loads((mi.MODEL_DIR / "training.json").read_text())
    assert summary["dynamic_record"]["dwell"]["validation"]["ramp_share"] == pytest.approx(st["ramp_share"])
    assert summary["dwell"]["training"]["speed_share_min"] == pytest.approx(
        dwell_statistics(data[:mi.N_TRAIN, 3], data[:mi.N_TRAIN, 1], mi.SPEED_FULL_SCALE, 0.025,
                         summary["settling_time_s"])["speed_share_min"])


def test_reused_seeds_must_come_from_todays_experiments():
    """`reproduce motor --seeds --reuse-nets` keeps a seed's nets only when its training.json records the
    experiments the settings ask for: a record from before the dynamic record, or of another length, is not."""
    from neurocosim.experiments.motor.seeds import same_experiment

    summary = json.loads((mi.MODEL_DIR / "training.json").read_text())
    assert same_experiment(summary)
    assert not same_experiment({k: v for k, v in summary.items() if k != "dynamic_record"})
    assert not same_experiment(dict(summary, n_train=3000, n_validation=3000))
    assert not same_experiment(dict(summary, dynamic_record=dict(summary["dynamic_record"], ramp_share=0.25)))


def test_validation_score_counts_failed_tests():
    st = {"accepted": {"max_residual": True, "xi": False}, "auto_inside": 0.95, "cross_inside": 0.5}
    assert mi.failed_tests(st) == 2
    st = {"accepted": {"max_residual": False, "xi": False}, "auto_inside": 0.9, "cross_inside": 1.0}
    assert mi.failed_tests(st) == 3


class _Arx:
    """A made-up forward model y(t) = 0.5 y(t-1) + 0.3 y(t-2) + 0.2 k(u): steady state k(u) (rpm)."""

    input_names = ("y_1", "y_2", "u_1", "u_2")          # S3 Eq. 28's regressor (nn.narx.forward_lags reads it)

    def __init__(self, k):
        self.k = k

    def forward(self, X):
        return (0.5 * X[:, 0] + 0.3 * X[:, 1] + 0.2 * self.k(X[:, 2]))[:, None]


def test_static_map_finds_a_fold_of_the_forward_net():
    """The drive's speed rises with its command: a forward net whose steady state folds back (seed
    1118's first choice: -310 rpm/V at 6.25 V) or flattens is refused by the restart choice."""
    rng = np.random.default_rng(0)
    u = rng.uniform(0.0, 10.0, 3000)
    y = 150.0 * u + rng.normal(0.0, 4.5, 3000)
    straight = mi.static_map(_Arx(lambda v: 150.0 * v), y, u)
    assert straight["violations"] == 0
    np.testing.assert_allclose(straight["speed"], 150.0 * straight["u"], rtol=1e-9)
    assert straight["u"][0] == pytest.approx(mi.STATIC_SPEED_MIN / 150.0, rel=0.02)   # from 350 rpm up
    folded = mi.static_map(_Arx(lambda v: 150.0 * v - 400.0 * np.exp(-(v - 6.0) ** 2 / 0.1)), y, u)
    assert folded["violations"] >= 2 and folded["gain"].min() < 0
    flat = mi.static_map(_Arx(lambda v: 150.0 * np.minimum(v, 7.0)), y, u)     # no gain above 7 V
    assert flat["violations"] >= 8
    X = np.column_stack([y[2:], y[1:-1], u[1:-1], u[:-2]])
    score = mi.forward_score(X, y[2:], u[1:-1], y, u)
    assert score(_Arx(lambda v: 150.0 * v))[0] == 0 and score(folded_net := _Arx(
        lambda v: 150.0 * v - 400.0 * np.exp(-(v - 6.0) ** 2 / 0.1)))[0] == folded["violations"]
    assert score(_Arx(lambda v: 150.0 * v)) < score(folded_net)      # a fold loses whatever the fit


def test_the_committed_forward_net_has_a_rising_static_map():
    """fmus/models/InductionMotorDrive/forward.onnx: no fold, as training.json records."""
    for d in [mi.MODEL_DIR]:
        summary = json.loads((d / "training.json").read_text())
        data = np.loadtxt(d / mi.DYNAMIC_FILE, delimiter=",", skiprows=1)   # the ensemble's record
        net, _ = load_onnx(d / "forward.onnx")
        m = mi.static_map(net, data[:mi.N_DYNAMIC, 2], data[:mi.N_DYNAMIC, 1])
        assert m["violations"] == 0 and summary["forward"]["static_map"]["violations"] == 0, d
        assert summary["forward"]["static_map"]["gain_min_rpm_per_V"] == pytest.approx(float(m["gain"].min()), rel=1e-9)


def test_seed_report_shows_every_seed_and_the_spread(tmp_path):
    """identification_seeds.md: one row per seed with its horizon and validation statistics, and
    the median (min … max) of them."""
    from neurocosim.experiments.motor.report import write_seed_report

    base = json.loads((mi.MODEL_DIR / "training.json").read_text())
    summaries = {}
    for k, seed in enumerate((7, 8, 9)):
        sm = json.loads(json.dumps(base))
        sm["seed"] = seed
        sm["inverse"]["horizon_samples"] = 4 + k
        sm["inverse"]["stats"]["marquardt"]["validation"]["S"] = 0.001 * (k + 1)
        summaries[seed] = sm
    text = write_seed_report(summaries, tmp_path).read_text()
    statistics, ensembles = (text.split("## The forward net for NARX_MPC (the mean")[i] for i in (0, 1))
    rows = [line for line in statistics.splitlines() if line.startswith(("| 7 |", "| 8 |", "| 9 |"))]
    assert len(rows) == 3 and rows[1].split("|")[2].strip() == "5"
    assert "horizon d 5 (4 … 6)" in text and "inverse S_N 0.002 (0.001 … 0.003)" in text
    # the forward ensemble per seed: its members and the predictor rms of the single net, the best restart, the mean
    ens = base["forward"]["ensemble"]
    row = next(line for line in ensembles.splitlines() if line.startswith("| 8 |")).split("|")
    assert row[2].strip() == ", ".join(map(str, ens["members"]))
    assert float(row[3]) == pytest.approx(ens["single_predictor_rms_rpm"], abs=0.005)
    assert float(row[4]) == pytest.approx(min(r["predictor_rms_rpm"] for r in ens["restarts"]), abs=0.005)
    assert float(row[5]) == pytest.approx(ens["predictor_rms_rpm"], abs=0.005)


def test_identify_seeds_option_is_checked():
    from typer.testing import CliRunner

    from neurocosim.cli import app

    r = CliRunner().invoke(app, ["identify", "chemostat", "--seeds", "3"])
    assert r.exit_code != 0 and "--seeds" in r.output
    r = CliRunner().invoke(app, ["identify", "--seeds", "0"])
    assert r.exit_code != 0
    for args in (["reproduce", "chemostat", "--seeds", "2"], ["reproduce", "motor", "--seeds", "0"]):
        r = CliRunner().invoke(app, args)
        assert r.exit_code != 0 and "--seeds" in r.output
    assert mi.seed_list(1100, 3) == [1100, 1101, 1102]
    with pytest.raises(ValueError):
        mi.seed_list(1100, 0)


def test_first_seed_option_runs_another_range_of_seeds(monkeypatch, tmp_path):
    """`reproduce motor --seeds N --first-seed S` runs seeds S … S+N-1 (a check on seeds the study's
    choices were not made on); without --seeds, for another system or into the committed report it is
    refused before anything runs."""
    from typer.testing import CliRunner

    from neurocosim.cli import app
    from neurocosim.experiments.motor import pipeline

    for args in (["reproduce", "motor", "--first-seed", "1110"], ["reproduce", "columns", "--first-seed", "1110"],
                 ["reproduce", "motor", "--seeds", "2", "--first-seed", "1110", "--update-repo"]):
        r = CliRunner().invoke(app, args)
        assert r.exit_code != 0 and "--first-seed" in r.output, (args, r.output)
    seen = {}
    monkeypatch.setattr(pipeline, "reproduce_motor", lambda out, **kw: seen.update(kw))
    pipeline.reproduce(tmp_path, reuse_nets=True, seeds=3, first_seed=1110, echo=lambda _: None)
    assert seen["seeds"] == [1110, 1111, 1112]
    pipeline.reproduce(tmp_path, reuse_nets=True, seeds=2, echo=lambda _: None)
    assert seen["seeds"] == [mi.SEED, mi.SEED + 1]


def test_multistep_forward_option_is_checked():
    """--multistep-forward is the motor's, and with --reuse-nets it cannot rewrite the committed nets
    (their report would not follow): refused before anything runs."""
    from typer.testing import CliRunner

    from neurocosim.cli import app

    for args in (["identify", "chemostat", "--multistep-forward"],
                 ["reproduce", "chemostat", "--multistep-forward"],
                 ["reproduce", "motor", "--reuse-nets", "--multistep-forward", "--update-repo"]):
        r = CliRunner().invoke(app, args)
        assert r.exit_code != 0 and "--multistep-forward" in r.output, (args, r.output)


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
    """Short step and dynamic records: the inverse and Table 1's nets on the step record, the forward ensemble
    and its refinement fitted, chosen and scored on the dynamic record (its own halves)."""
    d = mi.acquire(0.025, 1.0, n_samples=1200, seed=11, dist=built)
    dyn = mi.acquire(0.025, 1.0, n_samples=1400, seed=11, dist=built, ramp_share=0.5)
    assert np.count_nonzero(np.diff(dyn["u"])) > 2 * np.count_nonzero(np.diff(d["u"]))     # the ramps' samples
    models = mi.fit_models(d, seed=11, backprop_epochs=5, echo=lambda s: None, horizons=(1, 3), multistep=True,
                           dynamic=dyn)
    scan = models["inverse"]["horizon_scan"]
    assert set(scan) == {1, 3} and models["inverse"]["horizon"] == min(scan, key=scan.get)
    # the kept inverse is the LM net of that horizon, on that horizon's regressors
    X, T = models["inverse"]["sets"]["validation"]
    lm = models["inverse"]["fits"]["marquardt"].net
    assert float(np.mean(((T - lm.forward(X)[:, 0]) / mi.U_FULL_SCALE) ** 2)) == pytest.approx(
        scan[models["inverse"]["horizon"]], rel=1e-12)
    assert set(models["inverse"]["fits"]) == {"backprop", "marquardt"}
    # the forward net: the one-step fits, and its multi-step refinement kept when it predicts the
    # validation half better (NARX_MPC's predictor over the MPC horizon) than the one-step LM net
    ms = models["forward"]["multistep"]
    scores = {k: v["predictor"]["rms"] for k, v in ms["validation"].items()}
    assert ms["label"] == min(scores, key=scores.get) and set(scores) == {
        "one-step", *(f"{o} {n}" for o, n in mi.FORWARD_REFINEMENT["candidates"])}
    assert set(models["forward"]["fits"]) == {"backprop", "marquardt", "ensemble"} | (
        {"multistep"} if ms["label"] != "one-step" else set())
    assert models["forward"]["chosen"] == ("multistep" if ms["label"] != "one-step" else "ensemble")
    # the ensemble: the mean of the restarts ranked first by (static-map violations, predictor rms), one net
    ens, size = models["forward"]["ensemble"], mi.FORWARD_ENSEMBLE
    ranks = sorted(range(size["restarts"]), key=lambda k: (ens["restarts"][k]["violations"],
                                                          ens["restarts"][k]["predictor_rms_rpm"]))
    assert ens["members"] == ranks[:size["members"]] and len(ens["restarts"]) == size["restarts"]
    mean = models["forward"]["fits"]["ensemble"].net
    assert mean.n_hidden == size["members"] * mi.HIDDEN["forward"]
    assert ens["predictor_rms_rpm"] == pytest.approx(mi.predictor_rms(mean, dyn["y"], dyn["u"], 700, 0.025), rel=1e-12)
    assert models["forward"]["record"] is dyn
    lag = max(mi.FORWARD_ENSEMBLE["lags"])
    stats = models["forward"]["stats"]
    assert stats["ensemble"]["validation"]["N"] == 700 - lag and stats["marquardt"]["validation"]["N"] == 600 - 2
    assert len(models["forward"]["sets"]["validation"][1]) == 700 - lag     # the chosen net's: the dynamic record's
    for kind in ("forward", "inverse"):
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
    record = summary["dynamic_record"]
    dynamic = np.loadtxt(d / record["file"], delimiter=",", skiprows=1)
    assert dynamic.shape == (2 * mi.N_DYNAMIC, 4) and record["n_train"] == mi.N_DYNAMIC
    assert {k: v for k, v in record.items() if k != "dwell"} == mi.dynamic_settings()
    members = summary["forward_ensemble"]["members"]
    for kind, regress, hidden in (("forward", forward_regressors, 5 * members), ("inverse", inverse_regressors, 6)):
        rows, n = (dynamic, mi.N_DYNAMIC) if kind == "forward" else (data, mi.N_TRAIN)   # the ensemble's record
        y, u = rows[:, 2], rows[:, 1]
        net, meta = load_onnx(d / f"{kind}.onnx")
        assert net.n_hidden == hidden and net.output_activation == "linear" and meta["sampling_time_s"] == 0.025
        extra = {"lags": forward_lags(net)} if kind == "forward" else {}
        assert kind == "inverse" or list(extra["lags"]) == summary["forward_ensemble"]["lags"]
        if kind == "inverse":
            extra["horizon"] = meta["horizon_samples"]
            assert extra["horizon"] == summary["inverse"]["horizon_samples"]
            scan = {int(k): v for k, v in summary["inverse"]["horizon_scan"].items()}
            assert set(scan) == set(mi.INVERSE_HORIZONS) and extra["horizon"] == min(scan, key=scan.get)
        X, T = regress(y[n:], u[n:], **extra)
        np.testing.assert_allclose(OnnxPredictor(d / f"{kind}.onnx").predict(X), net.forward(X), rtol=1e-12, atol=1e-9)
        st = summary[kind]["stats"][summary[kind]["chosen"]]["validation"]
        eps = (T - net.forward(X)[:, 0]) / (mi.SPEED_FULL_SCALE if kind == "forward" else mi.U_FULL_SCALE)
        assert st["S"] == pytest.approx(float(np.mean(eps ** 2)), rel=1e-9)


def test_refit_forward_keeps_the_inverse_and_repeats_the_pipeline(tmp_path):
    """`reproduce motor --reuse-nets`'s refit of the forward net: from a copy of the committed record,
    the one-step forward fit (no refinement) is the committed forward net again (the same data, seed
    and LM as `identify`; the committed weights are from an earlier build, which retraining moves by
    6e-11 here, nn/relabel.py); the inverse net and data are left as they were."""
    import shutil

    for name in ("inverse.onnx", "forward.onnx", "identification.csv", mi.DYNAMIC_FILE, "training.json"):
        shutil.copy(mi.MODEL_DIR / name, tmp_path / name)
    inverse = (tmp_path / "inverse.onnx").read_bytes()
    summary = mi.refit_forward(tmp_path, echo=lambda s: None, multistep=False)
    np.testing.assert_allclose(load_onnx(tmp_path / "forward.onnx")[0].weights,
                               load_onnx(mi.MODEL_DIR / "forward.onnx")[0].weights, rtol=0, atol=1e-8)
    assert (tmp_path / "inverse.onnx").read_bytes() == inverse
    assert summary["forward"]["chosen"] == "ensemble" and summary["forward_refinement"] is None
    assert summary["forward_ensemble"] == mi.FORWARD_ENSEMBLE
    assert json.loads((tmp_path / "training.json").read_text())["inverse"] == summary["inverse"]
