"""The identification input of the motor drive: a multilevel random-step signal, random in
amplitude and in hold time ([S3] §6: "a PRBS signal chosen randomly, both in amplitude and
frequency, to fully excite the whole speed range"), designed so that every seed covers the
range the same way, and the statistics that check it on the data.

Design (the source gives neither the levels nor the holds):

* Amplitude: balanced on the speed each level gives, not drawn independently. The speed range
  is cut into equal bins (one per volt: the inverter's 0–10 V ↔ 0–50 Hz ↔ 0–1500 rpm synchronous
  speed), and each next level is drawn uniformly inside the bin where the speed has spent the
  least time so far (ties at random), the time being booked on a first-order surrogate of the
  drive (that gain, time constant t_settle/4). The speed also passes through the bins between
  two levels, so independent draws leave the ends of the range short (the 1350–1500 rpm bin of
  the tests' 1390 rpm got 2–4 % of the samples instead of 10 %); the balance gives every bin its
  share whatever the seed, standstill (0 V: the tests start the drive from rest) and top speed
  included. Each half of the record (training, validation) is balanced on its own.
* Hold times: a mixture. Half of the holds are long (1–3 settling times: the speed settles, the
  static map is in the data); half are short (one to two longest inverse horizons: the command
  changes while the speed is still moving, as it does in closed loop). Every hold is at least the
  longest horizon tried (`motor_identification.INVERSE_HORIZONS`), so the command is held over
  every horizon the inverse net looks across.
* Ramps (beyond the source; `ramp_share`, 0 by default; the identification's dynamic record uses
  settings.RAMP_SHARE): that share of the level changes are ramps
  instead of steps, at a rate drawn uniformly in RAMP_RATE — around the rate at which the command
  moves when the speed follows NARX_Inverse's reference governor (720 rpm/s at 150 rpm per volt of
  synchronous speed: 4.8 V/s). The steps alone show the nets the drive's answer to a jump of the
  command, never its answer to the governed ramps of the closed loop, and the predictive controller's
  forward net errs most at the ends of those ramps (docs/motor/forward-refinement.md). The command
  is still held on every level for at least the longest inverse horizon.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np

from ...environment import Channel
from ...fmubuild.narx_fmu import GOVERNOR_RATE

U_RANGE = (0.0, 10.0)              # V, the inverter's command range
SHORT_SHARE = 0.5                  # share of short holds
LONG_HOLD = (1.0, 3.0)             # settling times
SPEED_BINS = 10                    # dwell statistics: bins over the speed full scale
VOLT_RPM = 150.0                   # rpm of synchronous speed per volt of command (10 V ↔ 50 Hz ↔ 1500 rpm)
RAMP_RATE = (0.5 * GOVERNOR_RATE / VOLT_RPM, 2.0 * GOVERNOR_RATE / VOLT_RPM)   # V/s, 2.4-9.6


@dataclass(frozen=True)
class Excitation:
    times: np.ndarray              # s, the instants each level is reached (multiples of the sampling time), first 0
    levels: np.ndarray             # V, the command held from each instant on
    short: np.ndarray              # bool, the hold that starts there is a short one
    ramp_samples: np.ndarray       # int, samples over which the command moves to the level before it (0: a step)

    def schedule(self, Ts: float) -> Channel:
        """The Schedule channel that gives this command: step mode with one breakpoint per level when
        there are no ramps; else ramp mode, a level reached at its time and left at the next ramp's (or
        step's) start, so two breakpoints per level (a step is a one-sample ramp, the same samples)."""
        if not self.ramp_samples.any():
            return Channel(list(self.times), list(self.levels))
        times, values = [float(self.times[0])], [float(self.levels[0])]
        for t, level, n_ramp in zip(self.times[1:], self.levels[1:], self.ramp_samples[1:]):
            k = int(round(t / Ts))                     # on the sample grid, as the master's steps reach it
            times += [(k - max(1, int(n_ramp))) * Ts, float(t)]
            values += [values[-1], float(level)]
        return Channel(times, values, mode=1)


def excitation(n_samples: int, Ts: float, t_settle: float, longest_horizon: int, seed: int,
               u_range: Tuple[float, float] = U_RANGE, bins: int = SPEED_BINS,
               ramp_share: float = 0.0) -> Excitation:
    """Levels, the times they are reached and their ramps for n_samples samples of Ts (each half
    balanced on its own); `ramp_share` of the level changes are ramps (RAMP_RATE)."""
    rng = np.random.default_rng(seed)
    lo, hi = u_range
    width = (hi - lo) / bins
    short_hold = (longest_horizon * Ts, 2 * longest_horizon * Ts)
    pole = float(np.exp(-Ts / (t_settle / 4.0)))      # surrogate: first order, 2 % in t_settle
    times, levels, short, ramps = [], [], [], []
    k, x, u = 0, 0.0, 0.0                              # sample, surrogate output and command in volts
    for first, end in ((0, n_samples // 2), (n_samples // 2, n_samples + 2)):
        dwell = np.zeros(bins)
        while k < end:
            least = np.flatnonzero(dwell == dwell.min())
            b = int(rng.choice(least))
            level = lo + width * (b + rng.random())
            is_short = bool(rng.random() < SHORT_SHARE)
            hold = rng.uniform(*short_hold) if is_short else rng.uniform(*LONG_HOLD) * t_settle
            n_ramp = 0
            if ramp_share > 0.0 and k > 0 and rng.random() < ramp_share:
                n_ramp = int(round(abs(level - u) / rng.uniform(*RAMP_RATE) / Ts))
                n_ramp = n_ramp if n_ramp >= 2 else 0  # shorter than two samples: a step
            command = [u + (level - u) * i / n_ramp for i in range(n_ramp)]   # the samples before the level
            k += n_ramp
            n = min(max(longest_horizon, int(round(hold / Ts))), max(end - k, longest_horizon))
            times.append(k * Ts)
            levels.append(level)
            short.append(is_short)
            ramps.append(n_ramp)
            for c in command + [level] * n:          # book the surrogate's time in its bins
                x = c + pole * (x - c)
                dwell[min(bins - 1, max(0, int((x - lo) / width)))] += 1
            k += n
            u = level
    return Excitation(np.array(times), np.array(levels), np.array(short), np.array(ramps, dtype=int))


def dwell_statistics(y: np.ndarray, u: np.ndarray, full_scale: float, Ts: float, t_settle: float,
                     u_range: Tuple[float, float] = U_RANGE, bins: int = SPEED_BINS) -> Dict[str, object]:
    """What a record covers: the share of its samples in each of `bins` equal speed bins over
    [0, full_scale] and in each command bin over u_range (1/bins each for an even cover), and the
    hold times of the command (s; the first and last hold may be cut by the record's ends)."""
    y, u = np.asarray(y, float), np.asarray(u, float)
    speed_share = np.histogram(np.clip(y, 0.0, full_scale), bins=bins, range=(0.0, full_scale))[0] / len(y)
    u_share = np.histogram(u, bins=bins, range=u_range)[0] / len(u)
    switches = np.flatnonzero(np.diff(u) != 0.0) + 1
    runs = np.diff(np.concatenate([[0], switches, [len(u)]]))
    holds = runs[runs >= 2] * Ts                       # a run of one sample is a sample of a ramp
    return {"speed_share": speed_share.tolist(), "u_share": u_share.tolist(),
            "speed_share_min": float(speed_share.min()), "speed_share_max": float(speed_share.max()),
            "u_share_min": float(u_share.min()), "u_share_max": float(u_share.max()),
            "holds": int(len(holds)), "hold_min_s": float(holds.min()), "hold_median_s": float(np.median(holds)),
            "hold_max_s": float(holds.max()),
            "time_in_holds_below_settling": float(np.sum(holds[holds < t_settle]) / np.sum(holds)),
            "ramp_share": float(np.sum(runs[runs < 2]) / len(u))}
