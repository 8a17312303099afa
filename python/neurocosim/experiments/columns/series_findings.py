"""Findings 7 and 8 (docs/sources.md D10), judged on the recorded time series of the lab runs (findings 1–6
are window metrics, `reproduce.verdicts`).

7. Feedforward without dynamic compensation: the static net takes F and z at once, so after an
   upset the NN "first heads the wrong way before turning around"; the Fig. 6.3 compensation
   removes that, without a significant overall gain. Measured per upset of Table 6.1 (F at 30,
   35, 40 h; z at 45, 50, 55 h) and per MV: the move over the first `EARLY_H` after the step and
   the move over the hour after that; a *turn-around* is a later move against the early one of at
   least `TURN_FRACTION` of it. Holds when the uncompensated GMC turns around in at least half of
   the (upset, MV) pairs, the compensated one in fewer, and the compensated run keeps control in
   every window with its ISE summed over the upset windows within a factor `NOT_SIGNIFICANT` of
   the uncompensated one (no significant gain or loss).
8. Steady-state targets outside the training range: in the lab test x_B,SS goes briefly below
   zero (Fig. 6.1d) without adverse effects (the tanh outputs stay bounded). Holds when x_B,SS < 0
   at some sample after switch-on, for less than `BRIEF_FRACTION` of the closed-loop time, with
   L, V inside the net's output range and every window that contains such a sample in control.
   The mean target − setpoint, the mismatch indicator of the source, is reported beside it.
Units: mf, lbmol/h, h."""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ...environment import TIMELINES
from .closed_loop_ssp import HOUR, T_ON_H
from .published import WINDOWS


def _upsets() -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
    """The Table 6.1 F and z step times (h) after switch-on, from the test's timeline, and the ends
    of the accumulation windows that follow the first of them."""
    tl = TIMELINES["6.1"]()
    steps = sorted(t / HOUR for name in ("F", "z") for t in tl.channels[name].times if t / HOUR > T_ON_H)
    return tuple(steps), tuple(w[1] for w in WINDOWS["LabColumn"] if w[0] >= steps[0])


UPSETS_H, UPSET_WINDOWS_END_H = _upsets()            # (30, 35, …, 55), (35, 40, …, 60)
EARLY_H = 0.1               # the feedforward's move: the first 6 min after a step
LATER_H = 1.0               # then the feedback's, over an hour
TURN_FRACTION = 0.25
NOT_SIGNIFICANT = 2.0
BRIEF_FRACTION = 0.05
MVS = ("L", "V")


def _at(t_h: np.ndarray, u: np.ndarray, when: float) -> float:
    """u at the last sample at or before `when` (h)."""
    return float(u[max(int(np.searchsorted(t_h, when + 1e-9)) - 1, 0)])


def turn_arounds(result: np.ndarray, upsets: Sequence[float] = UPSETS_H) -> List[dict]:
    """Per upset and MV: the early and the later move, and whether the later one turns back."""
    t = result["time"] / HOUR
    rows = []
    for ts in upsets:
        for mv in MVS:
            u = result[f"controller.{mv}"]
            before, early, later = (_at(t, u, ts - 1e-6), _at(t, u, ts + EARLY_H), _at(t, u, ts + EARLY_H + LATER_H))
            d_early, d_later = early - before, later - early
            rows.append({"t_h": ts, "mv": mv, "early": d_early, "later": d_later,
                         "turns": bool(d_early * d_later < 0 and abs(d_later) >= TURN_FRACTION * abs(d_early))})
    return rows


def _ise_sum(metrics: List[dict], ends: Sequence[float]) -> Tuple[float, bool]:
    rows = [m for m in metrics if m["t_end"] in ends]
    return float(sum(m["ISE_xD"] + m["ISE_xB"] for m in rows)), len(rows) == len(ends)


def finding_7(plain: np.ndarray, compensated: np.ndarray, plain_metrics: List[dict],
              comp_metrics: List[dict]) -> Tuple[str, bool, str]:
    a, b = turn_arounds(plain), turn_arounds(compensated)
    na, nb = sum(r["turns"] for r in a), sum(r["turns"] for r in b)
    ise_a, _ = _ise_sum(plain_metrics, UPSET_WINDOWS_END_H)
    ise_b, complete = _ise_sum(comp_metrics, UPSET_WINDOWS_END_H)
    lost = [f"{m['t_end']:g} h" for m in comp_metrics if not m["in_control"]] + ([] if complete else ["run incomplete"])
    ratio = ise_b / ise_a if ise_a > 0 else float("nan")
    holds = 2 * na >= len(a) and nb < na and not lost and 1.0 / NOT_SIGNIFICANT <= ratio <= NOT_SIGNIFICANT
    numbers = (f"MV turn-arounds after the six F/z upsets (early move over {EARLY_H * 60:g} min against the next "
               f"{LATER_H:g} h): without compensation {na}/{len(a)}, with it {nb}/{len(b)}; ISE(xD)+ISE(xB) over the "
               f"upset windows 30–60 h: compensated/uncompensated {ratio:.3g}"
               + (f"; the compensated GMC out of control in the windows ending {', '.join(lost)}" if lost else ""))
    return ("7. feedforward without dynamic compensation (lab): the NN first moves the wrong way after an upset, "
            "compensation (Fig. 6.3) removes it without a significant overall gain", holds, numbers)


def finding_8(result: np.ndarray, metrics: List[dict], output_ranges: np.ndarray,
              windows: Sequence[Tuple[float, float]], other: Optional[Dict[str, np.ndarray]] = None) -> Tuple[str, bool, str]:
    """`other`: further GMC runs by name (e.g. the high-purity tests) whose x_B,SS is reported too."""
    t = result["time"] / HOUR
    on = t > T_ON_H
    xb_ss, xd_ss = result["controller.xB_ss"][on], result["controller.xD_ss"][on]
    below = xb_ss < 0
    frac = float(np.mean(below)) if below.size else 0.0
    L, V = result["controller.L"][on], result["controller.V"][on]
    bounded = bool(np.all((L >= output_ranges[0, 0]) & (L <= output_ranges[0, 1]) &
                          (V >= output_ranges[1, 0]) & (V <= output_ranges[1, 1])))
    t_below = t[on][below]
    affected = [m for m, (t0, t1) in zip(metrics, windows) if np.any((t_below > t0) & (t_below <= t1))]
    calm = all(m["in_control"] for m in affected)
    holds = bool(below.any()) and frac < BRIEF_FRACTION and bounded and calm
    mis_d = float(np.mean(xd_ss - result["controller.xD_op"][on]))
    mis_b = float(np.mean(xb_ss - result["controller.xB_op"][on]))
    numbers = (f"lab: min x_B,SS {xb_ss.min():.4g} (below zero {100 * frac:.3g} % of the closed-loop time), L, V "
               f"{'inside' if bounded else 'outside'} the net's output range, mean x_SS − setpoint "
               f"x_D {mis_d:+.3g}, x_B {mis_b:+.3g}")
    for name, r in (other or {}).items():
        tt = r["time"] / HOUR
        xb = r["controller.xB_ss"][tt > T_ON_H]
        numbers += f"; {name}: min x_B,SS {xb.min():.3g}, below zero {100 * float(np.mean(xb < 0)):.3g} % of the time"
    return ("8. steady-state targets outside the training range: x_B,SS briefly below zero in the lab test "
            "without adverse effects", holds, numbers)
