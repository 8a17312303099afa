"""Scores of the motor tests R1–R5 (S3 §5.2, Table 2), on the true speed against the
test's reference r(t) at the same instant, in % of the reference.

* R1: steady-state error (mean |e| over the last 2 s), maximum overshoot, settling time.
* R2–R4, the "steady-state error band" of Table 2 taken as the paper's name says: min and max of
  the error once the transient of each reference change is over. The transient runs from the
  instant the controller starts on a jump (d samples before it: the inverse's preview) to the
  first instant after the jump at which the error is inside ±0.2878 % — [S3]'s own steady-state
  accuracy (R1). From then on every sample counts, an overshoot the response is still heading
  into included. A jump whose response never gets there is given the longest transient of the
  run's jumps that do (its later samples count: a jump that does not settle must not drop out of
  the band); a run none of whose jumps settles has no settled sample (band "never"). A
  wider entry band would put its own edge into the band: the first sample inside ±2 % lies
  between −2 % and the reference on a rising response, so a band measured from there could never
  be inside Table 2's. The first period is left out too (the drive starts from rest). The
  settling times are reported apart: per jump, the first entry into ±2 % and into ±0.2878 % (the
  largest over the jumps), beside the drive's own fastest settling (experiments.motor.limits).
* R5: the largest dip after the load step, the mean error over the last second under the load,
  the time after which the speed stays inside ±1 % of 1390 rpm until the load is removed, the
  same after the removal, and the final error.
"""
from __future__ import annotations

from typing import Dict, List, Sequence, Tuple

import numpy as np

SETTLING_BAND = 2.0         # %, the settling time's band
SETTLED_BAND = 0.2878       # %, [S3]'s R1 steady-state error: the transient of a jump is over once inside it
LOAD_BAND = 1.0             # %, R5's band
JUMP = 50.0                 # rpm: a reference change larger than this within two samples is a jump


def jumps(times: Sequence[float], values: Sequence[float], ramp: bool, sample: float) -> List[Tuple[float, bool]]:
    """(time, upward) of every jump of a reference given by breakpoints (held, or ramps between)."""
    out = []
    for k in range(1, len(times)):
        if abs(values[k] - values[k - 1]) > JUMP and (not ramp or times[k] - times[k - 1] < 2 * sample):
            out.append((float(times[k]), values[k] > values[k - 1]))
    return out


def settling_after(t: np.ndarray, e: np.ndarray, start: float, end: float, band: float) -> float:
    """Time from `start` after which |e| ≤ band holds until `end` (s; nan if never)."""
    idx = np.flatnonzero((t >= start) & (t < end))
    if not idx.size:
        return float("nan")
    outside = idx[np.abs(e[idx]) > band]
    if not outside.size:
        return 0.0
    if outside[-1] == idx[-1]:
        return float("nan")
    return float(t[outside[-1] + 1] - start)


def first_entry(t: np.ndarray, e: np.ndarray, start: float, end: float, band: float) -> float:
    """Time from `start` to the first sample before `end` with |e| ≤ band (s; nan if none)."""
    idx = np.flatnonzero((t >= start) & (t < end) & (np.abs(e) <= band))
    return float(t[idx[0]] - start) if idx.size else float("nan")


def score(test: str, t: np.ndarray, y: np.ndarray, ref: np.ndarray, stop: float, period: float,
          jump_list: Sequence[Tuple[float, bool]], lead: float, load: Tuple[float, float] = (4.0, 8.0),
          high: float = 1390.0) -> Dict[str, float]:
    """The metrics of one run: t (s), true speed y and reference ref (rpm) at the same instants."""
    e = 100.0 * (y[1:] - ref[1:]) / ref[1:]        # the controller acts from the first sample on
    te = t[1:]
    out: Dict[str, float] = {}
    if test in ("R1", "R5"):
        last = te >= stop - 2.0
        out["steady_state_error"] = float(np.mean(np.abs(e[last]))) if test == "R1" else float(np.mean(e[last]))
        out["overshoot"] = float(max(0.0, 100.0 * (y.max() - high) / high))
        out["settling_s"] = settling_after(te, e, 0.0, load[0] if test == "R5" else stop + 1.0, SETTLING_BAND)
    if test == "R5":
        on = (te >= load[0]) & (te < load[1])
        out["load_dip"] = float(e[on].min())
        out["load_offset"] = float(np.mean(e[(te >= load[1] - 1.0) & (te < load[1])]))   # its last second
        out["recovery_s"] = settling_after(te, e, load[0], load[1], LOAD_BAND)
        out["recovery_off_s"] = settling_after(te, e, load[1], stop + 1.0, LOAD_BAND)
    if test in ("R2", "R3", "R4"):
        keep = te >= period
        ends = [j for j, _ in jump_list[1:]] + [stop + 1.0]
        entry2 = [first_entry(te, e, j, end - lead, SETTLING_BAND) for (j, _), end in zip(jump_list, ends)]
        entry = [first_entry(te, e, j, end - lead, SETTLED_BAND) for (j, _), end in zip(jump_list, ends)]
        # a jump that never comes inside the settled band: its transient is taken as long as the longest
        # of the jumps that do (its later errors count); none does: no settled sample at all
        finite = [x for x in entry if np.isfinite(x)]
        for (j, _), end, x in zip(jump_list, ends, entry):
            settled = j + x if np.isfinite(x) else (j + max(finite) if finite else end - lead)
            keep &= ~((te >= j - lead) & (te < settled))
        out["band_min"], out["band_max"] = ((float(e[keep].min()), float(e[keep].max())) if keep.any()
                                            else (float("nan"), float("nan")))
        # where the extremes lie: time since the last jump before them (nan: no jump before)
        for key, k in (("band_min_after_s", np.argmin(np.where(keep, e, np.inf))),
                       ("band_max_after_s", np.argmax(np.where(keep, e, -np.inf)))):
            before = [j for j, _ in jump_list if j <= te[k]]
            out[key] = float(te[k] - before[-1]) if keep.any() and before else float("nan")
        for key, values in (("settling_s", entry2), ("settled_s", entry)):
            if values:
                v = np.asarray(values)
                out[key] = float(np.max(v)) if np.all(np.isfinite(v)) else float("nan")
    out["complete"] = float(t[-1] >= stop - 1e-9)
    return out
