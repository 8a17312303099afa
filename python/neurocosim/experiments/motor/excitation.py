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
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np

U_RANGE = (0.0, 10.0)              # V, the inverter's command range
SHORT_SHARE = 0.5                  # share of short holds
LONG_HOLD = (1.0, 3.0)             # settling times
SPEED_BINS = 10                    # dwell statistics: bins over the speed full scale


@dataclass(frozen=True)
class Excitation:
    times: np.ndarray              # s, switching instants (multiples of the sampling time), first 0
    levels: np.ndarray             # V, the command from each instant on
    short: np.ndarray              # bool, the hold that starts there is a short one


def excitation(n_samples: int, Ts: float, t_settle: float, longest_horizon: int, seed: int,
               u_range: Tuple[float, float] = U_RANGE, bins: int = SPEED_BINS) -> Excitation:
    """Switching times and levels for n_samples samples of Ts (each half balanced on its own)."""
    rng = np.random.default_rng(seed)
    lo, hi = u_range
    width = (hi - lo) / bins
    short_hold = (longest_horizon * Ts, 2 * longest_horizon * Ts)
    pole = float(np.exp(-Ts / (t_settle / 4.0)))      # surrogate: first order, 2 % in t_settle
    times, levels, short = [], [], []
    k, x = 0, 0.0                                      # sample, surrogate output in volts of command
    for first, end in ((0, n_samples // 2), (n_samples // 2, n_samples + 2)):
        dwell = np.zeros(bins)
        while k < end:
            least = np.flatnonzero(dwell == dwell.min())
            b = int(rng.choice(least))
            level = lo + width * (b + rng.random())
            is_short = bool(rng.random() < SHORT_SHARE)
            hold = rng.uniform(*short_hold) if is_short else rng.uniform(*LONG_HOLD) * t_settle
            n = min(max(longest_horizon, int(round(hold / Ts))), max(end - k, longest_horizon))
            times.append(k * Ts)
            levels.append(level)
            short.append(is_short)
            for _ in range(n):                         # book the surrogate's time in its bins
                x = level + pole * (x - level)
                dwell[min(bins - 1, max(0, int((x - lo) / width)))] += 1
            k += n
    return Excitation(np.array(times), np.array(levels), np.array(short))


def dwell_statistics(y: np.ndarray, u: np.ndarray, full_scale: float, Ts: float, t_settle: float,
                     u_range: Tuple[float, float] = U_RANGE, bins: int = SPEED_BINS) -> Dict[str, object]:
    """What a record covers: the share of its samples in each of `bins` equal speed bins over
    [0, full_scale] and in each command bin over u_range (1/bins each for an even cover), and the
    hold times of the command (s; the first and last hold may be cut by the record's ends)."""
    y, u = np.asarray(y, float), np.asarray(u, float)
    speed_share = np.histogram(np.clip(y, 0.0, full_scale), bins=bins, range=(0.0, full_scale))[0] / len(y)
    u_share = np.histogram(u, bins=bins, range=u_range)[0] / len(u)
    switches = np.flatnonzero(np.diff(u) != 0.0) + 1
    holds = np.diff(np.concatenate([[0], switches, [len(u)]])) * Ts
    return {"speed_share": speed_share.tolist(), "u_share": u_share.tolist(),
            "speed_share_min": float(speed_share.min()), "speed_share_max": float(speed_share.max()),
            "u_share_min": float(u_share.min()), "u_share_max": float(u_share.max()),
            "holds": int(len(holds)), "hold_min_s": float(holds.min()), "hold_median_s": float(np.median(holds)),
            "hold_max_s": float(holds.max()),
            "time_in_holds_below_settling": float(np.sum(holds[holds < t_settle]) / np.sum(holds))}
