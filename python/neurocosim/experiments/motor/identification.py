"""`neurocosim identify`: NARX identification of the motor drive (S3 §3, §5.1).

1. The settling time of the drive FMU (2 % band of a 5 → 7.5 V step, no load) fixes the sampling
   time T_s = t_settle / 40 (the paper's rule; 25 ms here).
2. A multilevel random-step signal, random in amplitude and in hold time (`motor_excitation`:
   levels balanced over the speed range, long and short holds), seeded, drives
   InductionMotorDrive in co-simulation (our master, Gauss–Seidel): a `Schedule` variant carries
   the levels, an `Instruments` block adds the tachometer noise (σ = 0.3 % of 1500 rpm, white,
   sampled at T_s). 10000 samples (settings.N_TRAIN; S3 §5.1 has 6000): the first half trains, the
   second validates; the dwell statistics of both halves (`motor_excitation.dwell_statistics`) are
   recorded. This is the step record. A second experiment of the same seed, the dynamic record (beyond the
   sources; settings.N_DYNAMIC, RAMP_SHARE), makes half of the level changes ramps at about the rates of the
   governed closed loop (`Schedule1x512` in ramp mode); only the forward ensemble of 3. is fitted on it.
3. Forward (4-5-1) and inverse (4-6-1) NARX nets (`nn.narx`), each trained by the paper's
   back-propagation with momentum and by Levenberg–Marquardt; validation statistics Eqs. 15–22,
   residual auto- and input cross-correlations with 99 % limits, for both sets. LM runs several
   restarts and keeps the one the validation half prefers (`validation_score`: fewest failed
   tests, then the lowest S_N; for the forward net first the fewest folds of its static map,
   `static_map`, beyond the sources); the inverse net is fitted for every horizon d and the horizon
   with the lowest validation S_N is kept. The inverse fit carries weight decay (`INVERSE_DECAY`).
   The forward net NARX_MPC predicts with is the mean of the best of 20 single-start LM fits
   (`FORWARD_ENSEMBLE`, `forward_ensemble`; beyond the sources): ranked by static-map folds, then by the
   validation error of NARX_MPC's predictor over its horizon, the first 5 averaged into one net; its members have
   6 lags of the speed and 6 of the command (a 12-5-1 regressor, beyond S3 Eq. 28's 4-5-1; `FORWARD_ENSEMBLE`).
   The forward LM net can then be refined for multi-step prediction (`FORWARD_REFINEMENT`, nn.rollout;
   beyond the sources): the same weights refitted to the errors of N-step rollouts, its predictions
   fed back; the net kept is the one (the one-step fit included) whose predictor — NARX_MPC's, the
   filtered one-step error as a bias — predicts the validation half best over the MPC horizon.
   Opt-in (`multistep=True`, `neurocosim identify --multistep-forward`): it narrows NARX_MPC's
   R2–R4 bands but costs R5 (docs/motor/forward-refinement.md); the default is the one-step fit.
4. The chosen nets (inverse: LM, the better validation mean square; forward: the ensemble of 3., or
   without it the fewest static-map folds first, then S_N) go to fmus/models/InductionMotorDrive/
   {forward,inverse}.onnx with the data (identification.csv, identification_dynamic.csv) and training.json; the report to
   docs/motor/identification.md with figures. `identify_seeds` repeats 1–3 for several seeds
   and reports the spread (`neurocosim identify --seeds N`).

Sampling convention (a DAQ card's): u[k] is the command written at t_k and held over
(t_k, t_k+1], y[k] the speed read at t_k. In the Gauss–Seidel master a schedule's value at the end
of a step acts on that step, so the command applied over (t_k, t_k+1] is the one recorded at
t_k+1: u[k] = recorded[k+1].
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ...fmubuild.fmu_builder import DIST_DIR
from ...environment import Channel
from ...nn.narx import (INVERSE_INPUTS, forward_inputs, forward_lags, forward_regressors, inverse_regressors,
                       narx_net, train_backprop, train_marquardt)
from ...nn.onnx_export import OnnxPredictor, save_onnx
from ...nn.validation import validation_summary
from ...resources import MODELS_DIR, shown
from ..common.ssp_files import SCHEDULE_VARIANT
from .excitation import RAMP_RATE, dwell_statistics, excitation
from .settings import CORRELATION_PASS, HIDDEN, N_DYNAMIC, N_TRAIN, N_VALIDATION, PUBLISHED, RAMP_SHARE, VALIDATION, failed_tests, net_label  # noqa: F401

MODEL_DIR = MODELS_DIR / "InductionMotorDrive"      # the committed nets (read)
DYNAMIC_FILE = "identification_dynamic.csv"          # the dynamic record's data beside identification.csv
REPORT_DIR = Path("docs") / "motor"                 # the committed report, in the checkout (--update-repo)
SEED = 1100
SPEED_FULL_SCALE = 1500.0                   # rpm: the normalisation of docs/sources.md D12 (n / 1500 rpm)
U_FULL_SCALE = 10.0                         # V
NOISE_RPM = 0.003 * SPEED_FULL_SCALE        # tachometer noise σ, docs/sources.md D12
Y_RANGE = (0.0, SPEED_FULL_SCALE)
# the one-channel Schedule builds that carry the identification input, smallest first: steps only need one
# breakpoint per level (at most 247 for 10000 samples over seeds 1100-1399), ramps two (the dynamic record, 13000
# samples with RAMP_SHARE 0.5: at most 497)
SCHEDULE_VARIANTS = ((SCHEDULE_VARIANT, 256), ("Schedule1x512", 512))
U_RANGE = (0.0, U_FULL_SCALE)
BACKPROP = dict(alpha=0.01, beta=0.9, max_epochs=400, init_range=0.5, patience=20)
# S3 §5.2: the inverse net stops at SSE < 1 in [0, 1]-normalised units; the nets scale to ±1,
# where the same residuals have 4× the SSE
INVERSE_SSE_GOAL = 4.0 * 1.0
LM = dict(restarts=5, max_iterations=100, init_range=0.5)
# Weight decay of the inverse fit (δ |w|² added to the mean square in scaled units, nn.train). The
# regressors y(t+d), y(t), y(t−1) carry the tachometer noise: least squares then leans on the one
# noise-free regressor, u(t−1) (u(t) = u(t−1) between switches), and the unregularised fits of
# different seeds put very different weight on it (∂u/∂u(t−1) from 0.5 to 1.8 at the same data
# size): the direct inverse's closed loop, which runs on exactly that balance, differed from seed
# to seed (R1 errors 0.04–24 %). In a development sweep over δ = 1e-5 … 1e-3 on seeds 1100–1107
# (closed loop with the drive FMU), δ = 1e-4 gave nets of one shape on every seed (∂u/∂u(t−1)
# 0.24–0.45 at d = 5, 6); 1e-5 did not (0.48–0.93, R1 errors up to 39 %), 1e-3 over-smoothed
# (sluggish nets around which the integral correction oscillated). Seeds 1108, 1109 were not in
# that sweep.
# Validation S_N does not choose δ: it prefers the least decay.
INVERSE_DECAY = 1e-4
# Horizons d (samples) of the inverse model u(t) = NN(y(t+d), y(t), y(t-1), u(t-1)) that are tried;
# the one with the lowest validation mean square of u is kept. The one-step inverse of docs/sources.md D12 (d = 1)
# is in the set, but at 25 ms one sample moves the speed by 0.67 rpm per volt under 4.5 rpm of
# noise: u(t) is hardly identifiable from y(t+1) and the net learns persistence, u(t) ≈ u(t-1).
INVERSE_HORIZONS = tuple(range(1, 11))
# The forward net's multi-step refinement (nn.rollout; beyond the sources): from the one-step LM fit, the same
# net's weights refitted to the errors of N-step rollouts, its own predictions fed back, for these (objective,
# N samples): "simulation" the parallel model alone, "both" that and the predictive controller's predictor (the
# filtered one-step error as a bias inside the recursion, NARX_Inverse's predictive mode). The net kept — the
# one-step fit included — is the one whose predictor, the one NARX_MPC runs, has the lowest rms error over
# its horizon (MPC_HORIZON samples) on the validation half. 50 LM iterations: the validation error hardly
# moves after them (development runs on seeds 1100, 1102: 200 iterations, ≤ 0.4 rpm). Rollouts start at every
# 2nd training sample (neighbouring rollouts share all but one sample). 40-sample rollouts, tried in
# development (seed 1102: simulation 40 → 34.1 rpm, both 40 → 29.0 rpm against both 20 → 28.3 rpm on the
# validation predictor), cost twice the 20-sample ones and are left out.
FORWARD_REFINEMENT = dict(candidates=(("simulation", 10), ("both", 10), ("both", 20)), max_iterations=50, stride=2)
# The forward net as the mean of several LM fits (beyond the sources; NARX_MPC's predictor): `restarts` single-start
# fits of S3's 4-5-1 net, those with a sound static map ranked by the validation rms of NARX_MPC's predictor over
# its horizon, the best `members` averaged — one 4-(5·members)-1 net (nn.network.mean_net). The fits differ where
# the data do not pin the net down; their mean errs less over the horizon than any rule that picks one of them.
# Chosen with NARX_MPC alone on the study's identification seeds 1100–1109 and on 1110–1119 (docs/motor/
# forward-refinement.md, "The forward net as an ensemble"; numpy medians): the worst excursion beyond Table 2
# 0.26 -> 0.19 and 0.32 -> 0.19 points, R1 and R5 on every seed; the best single restart by the same rank 0.23 /
# 0.29 (R5 9/10 held out), the mean of all restarts unranked 0.22, of the best 3 or 10 0.21–0.24. By the repo's
# rule (`neurocosim reproduce motor --seeds 10 [--first-seed 1110]`): median seed 0.27 -> 0.18 and 0.35 -> 0.27.
# `lags` (beyond the sources): the members' regressor, (speed lags, command lags); S3 Eq. 28 has (2, 2). The drive
# has six states (four fluxes, the speed, the inverter's frequency), and two lags of each signal leave its
# multi-step prediction short: the validation predictor rms of the ensemble over the study's seeds 1100-1109,
# median 28.8 rpm with (2, 2), 18.3 with (4, 4), 15.8 with (6, 6) (seed 1100: 25.2, 16.3, 11.7). Closed loop (NARX_MPC, its move scale
# 0.03 V/rpm, narx_fmu.MPC_MOVE_SCALE; the repo's rule, study / held-out seeds): (2, 2) 0.17 / 0.27 points beyond
# Table 2, (4, 4) 0.16 / 0.16, (6, 6) 0.15 / 0.08, R1 and R5 on every seed (docs/motor/forward-refinement.md, "More
# lags in the forward net"). Table 1's nets (the single LM and back-propagation fits) keep S3's (2, 2).
# The ensemble is fitted, ranked and scored on the dynamic record (settings.N_DYNAMIC, RAMP_SHARE: ramps at the governed
# loop's rates), the other nets on the step record: 0.15 / 0.08 -> 0.08 / 0.08 points (docs/motor/forward-refinement.md,
# "A dynamic record with ramps").
FORWARD_ENSEMBLE = dict(restarts=20, members=5, lags=(6, 6))
# The forward net's static map (beyond the sources): the drive's speed rises with its command everywhere, so a
# forward net whose steady state at a held command folds back or flattens somewhere in the data's command range
# is wrong there, however well it fits one step ahead — a predictive controller finds no command that moves the
# speed and stalls (held-out identification seed 1118: −310 rpm/V at 6.25 V, NARX_MPC's R4 band −5.7 … +2.7 %).
# The LM restart is chosen on (static-map violations, failed validation tests, S_N): a violation is a grid
# interval whose steady-state gain is below STATIC_GAIN_FLOOR times the grid's median gain.
STATIC_GRID = 33                      # commands over the training half's (see static_map)
STATIC_SPEED_MIN = 350.0              # rpm: half the lowest speed of S3's tests (700 rpm); below, the drive only passes
STATIC_SAMPLES = 400                  # samples of the held command (10 s at 25 ms; the drive settles in ~1 s)
STATIC_GAIN_FLOOR = 0.25
STATIC_MEAN = 40                      # samples (1 s) averaged for the steady state


def settling_time(fmu: Path, u0: float = 5.0, u1: float = 7.5, band: float = 0.02) -> float:
    """2 % settling time (s) of the speed after a u0 → u1 step from the steady state at u0."""
    import fmpy

    t_step, t_end, dt = 4.0, 9.0, 0.001
    sig = np.array([(0.0, u0, 0.0), (t_step, u0, 0.0), (t_step, u1, 0.0), (t_end, u1, 0.0)],
                   dtype=[("time", float), ("u", float), ("tau_load", float)])
    r = fmpy.simulate_fmu(str(fmu), stop_time=t_end, output_interval=dt, input=sig, output=["speed"])
    t, y = r["time"], r["speed"]
    k0 = int(np.searchsorted(t, t_step))
    y0, y1 = y[k0 - 1], y[-1]
    outside = np.nonzero(np.abs(y[k0:] - y1) > band * abs(y1 - y0))[0]
    return float(t[k0 + outside[-1] + 1] - t_step) if outside.size else 0.0


def command_schedule(n_samples: int, Ts: float, t_settle: float, seed: int = SEED,
                     ramp_share: float = 0.0) -> Channel:
    """The identification input as a Schedule channel (`motor_excitation.excitation`: levels balanced
    over the speed range, long and short holds, `ramp_share` of the level changes as ramps)."""
    return excitation(n_samples, Ts, t_settle, max(INVERSE_HORIZONS), seed, ramp_share=ramp_share).schedule(Ts)


def schedule_variant(channel: Channel) -> Tuple[str, int]:
    """The one-channel Schedule build (name, breakpoints it holds) that carries `channel`."""
    for name, size in SCHEDULE_VARIANTS:
        if len(channel.times) <= size:
            return name, size
    raise ValueError(f"{len(channel.times)} breakpoints of the identification input do not fit the largest "
                     f"Schedule build, {SCHEDULE_VARIANTS[-1][0]}")


def identification_system(channel: Channel, Ts: float, seed: int, dist: Path = DIST_DIR):
    from ...master import ComponentSpec, ConnectionSpec, SystemSpec

    fmi2 = dist / "fmi2"
    variant, size = schedule_variant(channel)
    schedule = channel.schedule_values(max_breakpoints=size)
    instruments = {"seed": seed, "sigma[1]": NOISE_RPM, "alpha[1]": 1.0, "interval[1]": Ts, "deadTime[1]": 0.0}
    return SystemSpec("motor_identification", [
        ComponentSpec("prbs", str(fmi2 / f"{variant}.fmu"), schedule),
        ComponentSpec("motor", str(fmi2 / "InductionMotorDrive.fmu"), {}),
        ComponentSpec("tacho", str(fmi2 / "Instruments.fmu"), instruments),
    ], [ConnectionSpec("prbs", "y[1]", "motor", "u"), ConnectionSpec("motor", "speed", "tacho", "u[1]")])


def acquire(Ts: float, t_settle: float, n_samples: int = N_TRAIN + N_VALIDATION, seed: int = SEED,
            dist: Path = DIST_DIR, ramp_share: float = 0.0) -> Dict[str, np.ndarray]:
    """Run the experiment (the step record; with `ramp_share` the dynamic record's excitation); returns time,
    u (V, DAQ convention), y (measured rpm), y_true (rpm)."""
    from ...master import simulate_system

    system = identification_system(command_schedule(n_samples, Ts, t_settle, seed, ramp_share), Ts, seed + 1, dist)
    r = simulate_system(system, stop_time=(n_samples + 1) * Ts, step_size=Ts,
                        output=["prbs.y[1]", "tacho.y[1]", "motor.speed"])
    u_rec = np.asarray(r["prbs.y[1]"])
    return {"time": np.asarray(r["time"])[:n_samples], "u": u_rec[1:n_samples + 1],
            "y": np.asarray(r["tacho.y[1]"])[:n_samples], "y_true": np.asarray(r["motor.speed"])[:n_samples]}


@dataclass
class FittedNet:
    name: str
    method: str
    net: object
    seconds: float
    epochs_or_iterations: int
    stopped: str
    history: list


def _statistics(net, X: np.ndarray, target: np.ndarray, u_aligned: np.ndarray, full_scale: float) -> dict:
    """Eqs. 15–22 and the correlation tests on residuals in normalised units (÷ full scale)."""
    eps = (target - net.forward(X)[:, 0]) / full_scale
    return validation_summary(eps, u_aligned / U_FULL_SCALE, **VALIDATION)


def validation_score(X: np.ndarray, target: np.ndarray, u_aligned: np.ndarray, full_scale: float):
    """The restart choice on the validation half: (failed tests, S_N), lower is better."""
    def score(net) -> Tuple[int, float]:
        st = _statistics(net, X, target, u_aligned, full_scale)
        return failed_tests(st), float(st["S"])
    return score


def static_map(net, y: np.ndarray, u: np.ndarray) -> Dict[str, object]:
    """The forward net's steady state at held commands from the one the data's linear fit of y on u puts at
    STATIC_SPEED_MIN (or the 2nd percentile of u, if higher) to the 98th percentile of u: its parallel model
    y(t) = NN(y(t-1), y(t-2), u, u) run STATIC_SAMPLES samples from that fit's speed, the
    mean of the last STATIC_MEAN samples (a net whose free run keeps a small oscillation still has a
    level). {"u" (V), "speed" (rpm), "gain" (rpm/V per grid interval), "violations"}: grid intervals
    whose gain is below STATIC_GAIN_FLOOR times the median gain (or not a number)."""
    slope, offset = np.polyfit(u, y, 1)
    lo = max(float(np.percentile(u, 2.0)), (STATIC_SPEED_MIN - offset) / slope)
    grid = np.linspace(lo, float(np.percentile(u, 98.0)), STATIC_GRID)
    ny, nu = forward_lags(net)
    past = [slope * grid + offset] * ny
    tail = []
    for k in range(STATIC_SAMPLES):
        past = [net.forward(np.column_stack(past + [grid] * nu))[:, 0]] + past[:-1]
        if k >= STATIC_SAMPLES - STATIC_MEAN:
            tail.append(past[0])
    speed = np.mean(tail, axis=0)
    gain = np.diff(speed) / np.diff(grid)
    floor = STATIC_GAIN_FLOOR * float(np.median(gain))
    weak = ~(gain >= floor) if floor > 0 else np.ones(len(gain), bool)     # NaN counts as weak
    return {"u": grid, "speed": speed, "gain": gain, "violations": int(np.sum(weak))}


def static_summary(m: Dict[str, object]) -> Dict[str, float]:
    """training.json's record of a static map (`static_map`)."""
    return {"u_range_V": [float(m["u"][0]), float(m["u"][-1])], "gain_min_rpm_per_V": float(np.min(m["gain"])),
            "gain_median_rpm_per_V": float(np.median(m["gain"])), "violations": m["violations"]}


def forward_score(X: np.ndarray, target: np.ndarray, u_aligned: np.ndarray, y_train: np.ndarray,
                  u_train: np.ndarray):
    """The forward restart choice: (static-map violations on the training half's commands, failed
    validation tests, S_N), lower is better."""
    on_validation = validation_score(X, target, u_aligned, SPEED_FULL_SCALE)

    def score(net) -> Tuple[int, int, float]:
        return (static_map(net, y_train, u_train)["violations"], *on_validation(net))
    return score


def _lm(template, sets: Dict[str, Tuple[np.ndarray, np.ndarray]], aligned: Dict[str, np.ndarray],
        full: float, seed: int, decay: float, score=None):
    """LM restarts on the training half, the one the validation half scores best kept (or `score`)."""
    started = time.perf_counter()
    net, res = train_marquardt(template, *sets["training"], seed=seed, weight_decay=decay,
                               score=score or validation_score(*sets["validation"], aligned["validation"], full), **LM)
    return net, res, time.perf_counter() - started


def _inverse_sets(y: np.ndarray, u: np.ndarray, halves: Dict[str, slice], d: int):
    sets = {k: inverse_regressors(y[s], u[s], d) for k, s in halves.items()}
    aligned = {k: u[s][:len(sets[k][1])] for k, s in halves.items()}     # u(t-1) beside the target u(t)
    return sets, aligned


def select_horizon(y: np.ndarray, u: np.ndarray, n: int, horizons=INVERSE_HORIZONS, seed: int = SEED,
                   echo: Callable[[str], None] = print) -> Tuple[int, Dict[int, float], Dict[int, Tuple[object, object, float]]]:
    """LM inverse nets for every horizon on the first n samples (restarts chosen on the rest);
    (the horizon with the lowest validation S_N of u (÷ 10 V), {d: validation S_N}, {d: (net, LM
    result, training seconds)})."""
    template = _inverse_template()
    halves = {"training": slice(0, n), "validation": slice(n, len(y))}
    scan: Dict[int, float] = {}
    fits: Dict[int, Tuple[object, object, float]] = {}
    for d in horizons:
        sets, aligned = _inverse_sets(y, u, halves, d)
        fits[d] = _lm(template, sets, aligned, U_FULL_SCALE, seed, INVERSE_DECAY)
        Xv, Tv = sets["validation"]
        scan[d] = float(np.mean(((Tv - fits[d][0].forward(Xv)[:, 0]) / U_FULL_SCALE) ** 2))
    best = min(scan, key=scan.get)
    echo("  inverse horizon d (samples): validation S_N " + ", ".join(f"{d}: {v:.3g}" for d, v in scan.items())
         + f" -> d = {best}")
    return best, scan, fits


def _inverse_template():
    return narx_net(INVERSE_INPUTS, ("rpm", "rpm", "rpm", "V"), [Y_RANGE, Y_RANGE, Y_RANGE, U_RANGE],
                    "u", "V", U_RANGE, HIDDEN["inverse"])


def _forward_template(lags: Tuple[int, int] = (2, 2)):
    """S3 Eq. 28's forward net (lags (2, 2): 4-5-1), or one with more lags of the speed and the command."""
    ny, nu = lags
    return narx_net(forward_inputs(lags), ("rpm",) * ny + ("V",) * nu, [Y_RANGE] * ny + [U_RANGE] * nu,
                    "speed", "rpm", Y_RANGE, HIDDEN["forward"])


def _forward_sets(y: np.ndarray, u: np.ndarray, halves: Dict[str, slice], lags: Tuple[int, int]):
    """({half: (Φ, target)}, {half: u(t−1)}) of the forward regressor with `lags`: the fit's data and the input
    of its residual correlations (the model's most recent input)."""
    m = max(lags)
    return ({k: forward_regressors(y[s], u[s], lags) for k, s in halves.items()},
            {k: u[s][m - 1:-1] for k, s in halves.items()})


def predictor_bias_gain(Ts: float) -> float:
    """The per-sample gain of the predictive mode's bias filter (MPC_FILTER, narx_inverse.c's exact
    first-order form) at the sampling time Ts (s)."""
    from ...fmubuild.narx_fmu import MPC_FILTER, MPC_OBSERVER_GAIN

    if MPC_OBSERVER_GAIN != 1.0:                 # nn.rollout's predictor starts from the measured speeds
        raise ValueError(f"the refinement models the observer gain 1, not {MPC_OBSERVER_GAIN}")
    return float(-np.expm1(-Ts / MPC_FILTER))


def predictor_rms(net, y: np.ndarray, u: np.ndarray, n: int, Ts: float) -> float:
    """rpm: the rms error of NARX_MPC's predictor (the filtered one-step error as its bias, nn.rollout) over its
    horizon (MPC_HORIZON samples), rollouts from every sample of (y, u) after the first n."""
    from ...fmubuild.narx_fmu import MPC_HORIZON
    from ...nn.rollout import multistep_errors

    return multistep_errors(net, y, u, MPC_HORIZON, 1, predictor_bias_gain(Ts), n)["rms"]


def forward_ensemble(sets: Dict[str, Tuple[np.ndarray, np.ndarray]], data: Dict[str, np.ndarray], n: int,
                     seed: int, restarts: int, members: int, echo: Callable[[str], None] = print,
                     lags: Tuple[int, int] = (2, 2)) -> dict:
    """FORWARD_ENSEMBLE: `restarts` single-start LM fits of the forward net on the training half (start seeds
    seed·1000 + k), ranked by (static-map violations, `predictor_rms` on the validation half), the mean of the
    first `members` (nn.network.mean_net). {"net", "members" (restart indices, best first), "restarts" (per
    restart: violations, predictor rms in rpm, iterations), "predictor_rms_rpm" (the mean's), "seconds",
    "iterations"}."""
    from ...nn.network import mean_net

    if restarts < 1 or not 1 <= members <= restarts:
        raise ValueError(f"the forward ensemble needs 1 <= members <= restarts, got {members} of {restarts}")
    y, u = data["y"], data["u"]
    Ts = float(data["time"][1] - data["time"][0])
    started = time.perf_counter()
    fits, record = [], []
    for k in range(restarts):
        net, res = train_marquardt(_forward_template(lags), *sets["training"], restarts=1, seed=seed * 1000 + k,
                                   max_iterations=LM["max_iterations"], init_range=LM["init_range"])
        violations = static_map(net, y[:n], u[:n])["violations"]
        rms = predictor_rms(net, y, u, n, Ts)
        fits.append(net)
        record.append({"violations": violations, "predictor_rms_rpm": rms, "iterations": int(res.iterations)})
    order = sorted(range(restarts), key=lambda k: (record[k]["violations"], record[k]["predictor_rms_rpm"]))[:members]
    net = mean_net([fits[k] for k in order])
    rms = predictor_rms(net, y, u, n, Ts)
    member_rms = ", ".join(f"{record[k]['predictor_rms_rpm']:.1f}" for k in order)
    echo(f"  forward ensemble: the mean of restarts {', '.join(map(str, order))} of {restarts} (validation predictor "
         f"rms {member_rms} rpm -> {rms:.1f} rpm)")
    return {"net": net, "members": order, "restarts": record, "predictor_rms_rpm": rms,
            "seconds": time.perf_counter() - started, "iterations": sum(r["iterations"] for r in record)}


def refine_forward(net, data: Dict[str, np.ndarray], n: int, echo: Callable[[str], None] = print) -> dict:
    """FORWARD_REFINEMENT of the one-step net on the first n samples, chosen on the rest: {"net", "label"
    (of the kept net, "one-step" if no refinement beat it), "horizon", "bias_gain", "validation" (per
    candidate: the predictor's and the parallel model's errors, rpm), "fits" (nn.rollout.RefineResult)}."""
    from ...fmubuild.narx_fmu import MPC_HORIZON
    from ...nn.rollout import select_refined

    Ts = float(data["time"][1] - data["time"][0])
    gain = predictor_bias_gain(Ts)
    best, nets, scores, fits = select_refined(net, data["y"], data["u"], n, FORWARD_REFINEMENT["candidates"],
                                              MPC_HORIZON, gain, FORWARD_REFINEMENT["stride"],
                                              FORWARD_REFINEMENT["max_iterations"], echo)
    echo(f"  forward net kept: {best} (validation {MPC_HORIZON}-step predictor rms "
         f"{scores[best]['predictor']['rms']:.2f} rpm, one-step net {scores['one-step']['predictor']['rms']:.2f} rpm)")
    return {"net": nets[best], "label": best, "horizon": MPC_HORIZON, "bias_gain": gain, "validation": scores,
            "fits": fits}


def fit_forward(data: Dict[str, np.ndarray], n: int, seed: int = SEED, backprop_epochs: Optional[int] = None,
                echo: Callable[[str], None] = print, backprop: bool = True, multistep: bool = False,
                ensemble: Optional[Dict[str, int]] = FORWARD_ENSEMBLE,
                dynamic: Optional[Dict[str, np.ndarray]] = None) -> dict:
    """The forward net by LM (restarts chosen on the validation half) and, with `backprop`, by
    back-propagation; with `ensemble` ({"restarts", "members"}, `forward_ensemble`) the mean of the best
    LM fits as "ensemble", the chosen net (None: S3's single net, the better of the methods); with `multistep`,
    the chosen one-step net refined for multi-step prediction (`refine_forward`), kept as "multistep" when a
    refinement beats it; statistics (one-step, Eqs. 15–22) on both halves. `dynamic`: the record the ensemble (and
    its refinement) is fitted, chosen and scored on, its halves equal (settings.N_DYNAMIC; None: `data`)."""
    y, u = data["y"], data["u"]
    halves = {"training": slice(0, n), "validation": slice(n, len(y))}
    ens_data = data if dynamic is None else dynamic
    ens_n = n if dynamic is None else len(dynamic["y"]) // 2
    ens_y, ens_u = ens_data["y"], ens_data["u"]
    ens_halves = {"training": slice(0, ens_n), "validation": slice(ens_n, len(ens_y))}
    step_sets = _forward_sets(y, u, halves, (2, 2))        # S3 Eq. 28's regressor: Table 1's single nets
    sets, aligned = step_sets
    template = _forward_template()
    train = halves["training"]
    lm_net, lm, lm_seconds = _lm(template, sets, aligned, SPEED_FULL_SCALE, seed, 0.0,
                                 score=forward_score(*sets["validation"], aligned["validation"], y[train], u[train]))
    fits = {"marquardt": FittedNet("forward", "levenberg-marquardt", lm_net, lm_seconds, int(lm.iterations),
                                   str(lm.message), [])}
    if backprop:
        fits = {"backprop": _backprop("forward", template, sets, None, seed, backprop_epochs), **fits}
    lags = tuple(ensemble.get("lags", (2, 2))) if ensemble else (2, 2)
    ens_sets = _forward_sets(ens_y, ens_u, ens_halves, lags)      # the ensemble's record, its lags
    mean = forward_ensemble(ens_sets[0], ens_data, ens_n, seed, ensemble["restarts"], ensemble["members"], echo,
                            lags) if ensemble else None
    if mean is not None:
        fits["ensemble"] = FittedNet("forward", f"levenberg-marquardt, the mean of {len(mean['members'])} of "
                                     f"{ensemble['restarts']} restarts", mean["net"], mean["seconds"],
                                     mean["iterations"], "restarts ranked by the validation predictor rms", [])
    refined = refine_forward(mean["net"] if mean else lm_net, ens_data, ens_n, echo) if multistep else None
    if refined is not None and refined["label"] != "one-step":
        f = refined["fits"][refined["label"]]
        fits["multistep"] = FittedNet("forward", f"levenberg-marquardt, {refined['label']}-step rollouts",
                                      refined["net"], lm_seconds + f.seconds, f.iterations, f.message, f.phi_history)

    def own(m: str):                         # a fit's regressor sets and training half: the ensemble's record, or S3's
        if m in ("ensemble", "multistep"):
            return ens_sets, ens_y[:ens_n], ens_u[:ens_n]
        return step_sets, y[train], u[train]

    stats, maps = {}, {}
    for m, f in fits.items():
        (fit_sets, fit_aligned), y_train, u_train = own(m)
        stats[m] = {k: _statistics(f.net, *fit_sets[k], fit_aligned[k], SPEED_FULL_SCALE) for k in halves}
        maps[m] = static_map(f.net, y_train, u_train)
    # between the methods as between the LM restarts: a fold of the static map first, then S_N
    chosen = "multistep" if "multistep" in fits else "ensemble" if mean else min(
        fits, key=lambda m: (maps[m]["violations"], stats[m]["validation"]["S"]))
    out = {"fits": fits, "stats": stats, "chosen": chosen, "sets": own(chosen)[0][0],
           "restart_scores": lm.extra.get("restart_scores", []), "best_restart": int(lm.best_restart),
           "static_map": static_summary(maps[chosen]), "record": dynamic}
    if mean is not None:
        out["ensemble"] = {k: mean[k] for k in ("members", "restarts", "predictor_rms_rpm")}
        out["ensemble"]["lags"] = list(lags)
        # S3's single net on the ensemble's validation half: the two rms side by side
        out["ensemble"]["single_predictor_rms_rpm"] = predictor_rms(lm_net, ens_y, ens_u, ens_n,
                                                                    float(data["time"][1] - data["time"][0]))
    if refined is not None:
        out["multistep"] = {k: refined[k] for k in ("label", "horizon", "bias_gain", "validation")}
        out["multistep"]["iterations"] = {lab: f.iterations for lab, f in refined["fits"].items()}
    _echo_fits("forward", fits, stats, echo)
    return out


def _backprop(kind: str, template, sets, goal: Optional[float], seed: int, epochs: Optional[int]) -> FittedNet:
    X, T = sets["training"]
    bp_opts = dict(BACKPROP, **({"max_epochs": epochs} if epochs else {}))
    bp = train_backprop(template, X, T, seed=seed, sse_goal=goal, validation=sets["validation"], **bp_opts)
    return FittedNet(kind, "backprop-momentum", bp.net, bp.seconds, bp.epochs, bp.stopped, bp.sse_history)


def _echo_fits(kind: str, fits: Dict[str, FittedNet], stats: dict, echo: Callable[[str], None]) -> None:
    for m, f in fits.items():
        echo(f"  {net_label(kind, f.net).removeprefix('NARX ')}, {f.method}: {f.epochs_or_iterations} "
             f"{'epochs' if m == 'backprop' else 'iterations'}, {f.seconds:.1f} s, S_N train "
             f"{stats[m]['training']['S']:.3g} / validation {stats[m]['validation']['S']:.3g}, M_N "
             f"{stats[m]['validation']['M_percent']:.2f} % ({f.stopped})")


def training_half(data: Dict[str, np.ndarray]) -> int:
    """Samples of the training half: N_TRAIN of a full record, else half of it."""
    return N_TRAIN if len(data["y"]) >= N_TRAIN + N_VALIDATION else len(data["y"]) // 2


def fit_models(data: Dict[str, np.ndarray], seed: int = SEED, backprop_epochs: Optional[int] = None,
               echo: Callable[[str], None] = print, horizons=INVERSE_HORIZONS,
               backprop: bool = True, multistep: bool = False,
               dynamic: Optional[Dict[str, np.ndarray]] = None) -> Dict[str, dict]:
    """Forward and inverse nets by LM (the inverse at the horizon the validation picks) and, with
    `backprop`, by back-propagation; with `multistep`, the forward net refined for multi-step
    prediction (`fit_forward`); `dynamic`: the dynamic record the forward ensemble is fitted on; statistics
    on both halves."""
    n = training_half(data)
    y, u = data["y"], data["u"]
    halves = {"training": slice(0, n), "validation": slice(n, len(y))}
    horizon, scan, lm_fits = select_horizon(y, u, n, horizons, seed, echo)
    out: Dict[str, dict] = {"forward": fit_forward(data, n, seed, backprop_epochs, echo, backprop, multistep,
                                                   dynamic=dynamic)}
    sets, aligned = _inverse_sets(y, u, halves, horizon)
    template = _inverse_template()
    lm_net, lm, lm_seconds = lm_fits[horizon]
    fits = {"marquardt": FittedNet("inverse", "levenberg-marquardt", lm_net, lm_seconds, int(lm.iterations),
                                   str(lm.message), [])}
    if backprop:
        fits = {"backprop": _backprop("inverse", template, sets, INVERSE_SSE_GOAL, seed, backprop_epochs), **fits}
    stats = {m: {k: _statistics(f.net, *sets[k], aligned[k], U_FULL_SCALE) for k in halves} for m, f in fits.items()}
    chosen = min(fits, key=lambda m: stats[m]["validation"]["S"])
    out["inverse"] = {"fits": fits, "stats": stats, "chosen": chosen, "sets": sets,
                      "restart_scores": lm.extra.get("restart_scores", []), "best_restart": int(lm.best_restart),
                      "horizon": horizon, "horizon_scan": scan}
    _echo_fits("inverse", fits, stats, echo)
    return out


def run_identification(seed: int = SEED, dist: Path = DIST_DIR, backprop: bool = True,
                       backprop_epochs: Optional[int] = None, echo: Callable[[str], None] = print,
                       multistep: bool = False) -> Tuple[Dict[str, np.ndarray], Dict[str, dict], Dict[str, object]]:
    """Steps 1–3 for one seed: (data, fitted models, summary without file names); `multistep`: the
    forward net's refinement (FORWARD_REFINEMENT)."""
    fmu = dist / "fmi2" / "InductionMotorDrive.fmu"
    t_settle = settling_time(fmu)
    Ts = round(t_settle / 40, 3)
    echo(f"settling time {t_settle:.3f} s (2 % band, 5 -> 7.5 V) -> sampling time {Ts * 1e3:.0f} ms")
    data = acquire(Ts, t_settle, seed=seed, dist=dist)
    dwell = _record_dwell(data, Ts, t_settle, "step record", echo)
    dynamic, record = None, dynamic_settings()
    if record is not None:
        dynamic = acquire(Ts, t_settle, 2 * N_DYNAMIC, seed, dist, RAMP_SHARE)
        record["dwell"] = _record_dwell(dynamic, Ts, t_settle, "dynamic record (NARX_MPC's forward ensemble)", echo)
    models = fit_models(data, seed, backprop_epochs, echo, backprop=backprop, multistep=multistep, dynamic=dynamic)
    summary: Dict[str, object] = {"sampling_time_s": Ts, "settling_time_s": t_settle, "seed": seed,
                                  "noise_rpm": NOISE_RPM, "n_train": N_TRAIN, "n_validation": N_VALIDATION,
                                  "backprop": BACKPROP if backprop else None, "lm": LM, "inverse_decay": INVERSE_DECAY,
                                  "validation_defaults": VALIDATION, "dwell": dwell,
                                  "dynamic_record": record,
                                  "forward_refinement": forward_settings(multistep), "forward_ensemble": FORWARD_ENSEMBLE}
    return data, models, summary


def dynamic_settings() -> Optional[Dict[str, object]]:
    """training.json's record of the dynamic record's experiment (settings.N_DYNAMIC, RAMP_SHARE, excitation.RAMP_RATE
    in V/s), or None when the forward ensemble is fitted on the step record (no ensemble, or no ramps)."""
    if not (FORWARD_ENSEMBLE and RAMP_SHARE):
        return None
    return {"file": DYNAMIC_FILE, "n_train": N_DYNAMIC, "n_validation": N_DYNAMIC, "ramp_share": RAMP_SHARE,
            "ramp_rate_V_per_s": list(RAMP_RATE)}


def _record_dwell(data: Dict[str, np.ndarray], Ts: float, t_settle: float, name: str,
                  echo: Callable[[str], None]) -> Dict[str, dict]:
    """The dwell statistics of both halves of a record (`motor_excitation.dwell_statistics`), echoed."""
    n = len(data["y"]) // 2
    echo(f"{name}: {len(data['y'])} samples, u {data['u'].min():.2f}-{data['u'].max():.2f} V, speed "
         f"{data['y'].min():.0f}-{data['y'].max():.0f} rpm, noise sigma {NOISE_RPM:g} rpm")
    dwell = {k: dwell_statistics(data["y_true"][s], data["u"][s], SPEED_FULL_SCALE, Ts, t_settle)
             for k, s in (("training", slice(0, n)), ("validation", slice(n, None)))}
    echo("  dwell: share of samples per 150-rpm speed bin " + "; ".join(
        f"{k} {v['speed_share_min']:.3f}-{v['speed_share_max']:.3f}" for k, v in dwell.items()))
    return dwell


def _refinement_settings() -> Dict[str, object]:
    return {"candidates": [list(c) for c in FORWARD_REFINEMENT["candidates"]],
            "max_iterations": FORWARD_REFINEMENT["max_iterations"], "stride": FORWARD_REFINEMENT["stride"]}


def export(data: Dict[str, np.ndarray], models: Dict[str, dict], summary: Dict[str, object], out_dir: Path) -> Dict[str, object]:
    """Step 4: the data, the chosen nets as ONNX and training.json into out_dir; the summary."""
    Ts = summary["sampling_time_s"]
    out_dir.mkdir(parents=True, exist_ok=True)
    save_record(data, out_dir / "identification.csv")
    if models["forward"].get("record") is not None:
        save_record(models["forward"]["record"], out_dir / DYNAMIC_FILE)
    summary = dict(summary)
    for kind, m in models.items():
        summary[kind] = _export_net(kind, m, summary, out_dir)
    (out_dir / "training.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    return summary


def save_record(data: Dict[str, np.ndarray], path: Path) -> None:
    np.savetxt(path, np.column_stack([data["time"], data["u"], data["y"], data["y_true"]]), delimiter=",",
               header="time [s],u [V],speed_measured [rpm],speed_true [rpm]", comments="", fmt="%.17g")


def load_record(path: Path) -> Dict[str, np.ndarray]:
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    return {"time": rows[:, 0], "u": rows[:, 1], "y": rows[:, 2], "y_true": rows[:, 3]}


def _export_net(kind: str, m: dict, summary: Dict[str, object], out_dir: Path) -> Dict[str, object]:
    """out_dir/<kind>.onnx of the chosen fit; its training.json entry."""
    Ts = summary["sampling_time_s"]
    f = m["fits"][m["chosen"]]
    meta = {"model": net_label(kind, f.net) + " (S3 Eqs. 28, 30)", "method": f.method, "sampling_time_s": Ts,
            "data": "identification.csv", "seed": summary["seed"]}
    if kind == "inverse":
        meta["horizon_samples"] = m["horizon"]
    path = save_onnx(f.net, out_dir / f"{kind}.onnx", meta)
    X = m["sets"]["validation"][0]
    parity = float(np.max(np.abs(OnnxPredictor(path).predict(X) - f.net.forward(X))))
    entry = {"chosen": m["chosen"], "onnx": shown(path), "onnx_vs_numpy_max_abs": parity,
             "stats": {meth: {k: {a: b for a, b in v.items() if not a.startswith("_")}
                              for k, v in st.items()} for meth, st in m["stats"].items()},
             "training": {meth: {"epochs_or_iterations": ff.epochs_or_iterations, "stopped": ff.stopped}
                          for meth, ff in m["fits"].items()},
             "lm_best_restart": m["best_restart"], "lm_restart_scores": m["restart_scores"]}
    if kind == "inverse":
        entry.update({"horizon_samples": m["horizon"], "horizon_scan": m["horizon_scan"]})
    if "static_map" in m:
        entry["static_map"] = m["static_map"]
    if "ensemble" in m:
        entry["ensemble"] = m["ensemble"]
    if "multistep" in m:
        entry["multistep"] = m["multistep"]
    return entry


def forward_settings(multistep: bool) -> Optional[Dict[str, object]]:
    """training.json's record of how the forward net was fitted: the refinement's settings, or None
    (the one-step fit)."""
    return _refinement_settings() if multistep else None


def refit_forward(folder: Path, echo: Callable[[str], None] = print, multistep: bool = False) -> Dict[str, object]:
    """The forward net of an exported identification (folder: identification.csv, training.json, the
    nets) fitted again from its recorded data and seed, as `identify_seeds` fits it (LM, then with
    `multistep` the refinement): folder/forward.onnx and training.json's forward entry rewritten, the
    inverse net and everything else kept; the new summary."""
    summary = json.loads((folder / "training.json").read_text())
    data = load_record(folder / "identification.csv")
    record = summary.get("dynamic_record")
    dynamic = load_record(folder / record["file"]) if record else None
    m = fit_forward(data, training_half(data), int(summary["seed"]), None, echo, backprop=False, multistep=multistep,
                    dynamic=dynamic)
    summary["forward"] = _export_net("forward", m, summary, folder)
    summary["forward_refinement"] = forward_settings(multistep)
    summary["forward_ensemble"] = FORWARD_ENSEMBLE
    (folder / "training.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    return summary


def identify(out_dir: Path, report_dir: Optional[Path] = None, dist: Path = DIST_DIR,
             seed: int = SEED, backprop_epochs: Optional[int] = None,
             echo: Callable[[str], None] = print, multistep: bool = False) -> Dict[str, object]:
    data, models, summary = run_identification(seed, dist, True, backprop_epochs, echo, multistep)
    summary = export(data, models, summary, out_dir)
    if report_dir is not None:
        from .report import write_report
        write_report(data, models, summary, report_dir)
        echo(f"report: {report_dir / 'identification.md'}")
    return {"data": data, "models": models, "summary": summary}


def seed_list(first: int, count: int) -> List[int]:
    """The identification seeds of a spread: first, first + 1, …"""
    if count < 1:
        raise ValueError(f"the number of seeds must be >= 1, got {count}")
    return [first + k for k in range(count)]


def identify_seeds(seeds: Sequence[int], out_root: Path, report_dir: Optional[Path] = None,
                   dist: Path = DIST_DIR, echo: Callable[[str], None] = print,
                   multistep: bool = False) -> Dict[int, Dict[str, object]]:
    """Steps 1–4 for every seed (LM only: back-propagation is never the chosen fit) into
    out_root/<seed>/; the spread of the statistics to report_dir/identification_seeds.md."""
    summaries: Dict[int, Dict[str, object]] = {}
    for seed in seeds:
        echo(f"identification seed {seed}")
        data, models, summary = run_identification(seed, dist, False, None, echo, multistep)
        summaries[seed] = export(data, models, summary, out_root / str(seed))
    if report_dir is not None:
        from .report import write_seed_report
        path = write_seed_report(summaries, report_dir)
        echo(f"report: {path}")
    return summaries
