"""Closed-loop performance metrics of S1 §6.1 (docs/sources.md D10), per accumulation window:

    ISE = Σ e_k²,  IAE = Σ |e_k|,  VT = Σ |u_k − u_{k−1}|      over the controller samples k in (t0, t1]

with e = operator setpoint in effect − measured (filtered) composition and u = L, V — the
un-normalised per-sample sums the published magnitudes imply — and the same divided by the window
length in hours (the form the source's text states). Compositions in mf, flows in lbmol/h."""
from __future__ import annotations

from typing import Dict, List, Sequence, Tuple

import numpy as np

HOUR = 3600.0
METRICS = ("ISE_xB", "ISE_xD", "IAE_xB", "IAE_xD", "VT_V", "VT_L")   # the published column order


def window_metrics(time_s: np.ndarray, xD: np.ndarray, xB: np.ndarray, xD_sp: np.ndarray, xB_sp: np.ndarray,
                   L: np.ndarray, V: np.ndarray, window_h: Tuple[float, float]) -> Dict[str, float]:
    """The six metrics of one window (t0, t1] in hours, as per-sample sums."""
    t0, t1 = window_h[0] * HOUR, window_h[1] * HOUR
    eps = 1e-9 * max(1.0, t1)
    k = np.nonzero((time_s > t0 + eps) & (time_s <= t1 + eps))[0]
    if len(k) == 0:
        raise ValueError(f"no samples in the window {window_h} h")
    eD, eB = xD_sp[k] - xD[k], xB_sp[k] - xB[k]
    prev = np.r_[k[0] - 1, k[:-1]]                  # u_{k-1}: the sample before each one in the window
    if prev[0] < 0:
        prev[0] = 0
    return {"ISE_xB": float(np.sum(eB ** 2)), "ISE_xD": float(np.sum(eD ** 2)),
            "IAE_xB": float(np.sum(np.abs(eB))), "IAE_xD": float(np.sum(np.abs(eD))),
            "VT_V": float(np.sum(np.abs(V[k] - V[prev]))), "VT_L": float(np.sum(np.abs(L[k] - L[prev])))}


def run_metrics(result: np.ndarray, windows: Sequence[Tuple[float, float]],
                control_limit: float) -> List[Dict[str, float]]:
    """Metrics per window of a closed-loop run recorded with instruments.y[1], y[2] (measured xD,
    xB), controller.xD_op, xB_op (setpoints in effect), controller.L, V. Each row also has t_end,
    the normalised ('_per_h') values and `in_control`: the mean absolute error of both compositions
    in the window below control_limit (mf) — a run that lost control is not scored as a result."""
    rows = []
    for w in windows:
        m = window_metrics(result["time"], result["instruments.y[1]"], result["instruments.y[2]"],
                           result["controller.xD_op"], result["controller.xB_op"],
                           result["controller.L"], result["controller.V"], w)
        length = w[1] - w[0]
        n = np.count_nonzero((result["time"] > w[0] * HOUR + 1e-6) & (result["time"] <= w[1] * HOUR + 1e-6))
        in_control = m["IAE_xD"] / n < control_limit and m["IAE_xB"] / n < control_limit
        rows.append({"t_end": w[1], **m, **{f"{key}_per_h": v / length for key, v in m.items()},
                     "in_control": bool(in_control)})
    return rows


def window_offsets(result: np.ndarray, windows: Sequence[Tuple[float, float]], last_h: float = 1.0) -> List[Dict[str, float]]:
    """Mean |setpoint − measured| over the last `last_h` hours of each window (the remaining offset
    before the next event), for xD and xB."""
    t = result["time"]
    rows = []
    for t0, t1 in windows:
        k = (t > (t1 - last_h) * HOUR + 1e-6) & (t <= t1 * HOUR + 1e-6)
        rows.append({"t_end": t1,
                     "offset_xD": float(np.mean(np.abs(result["controller.xD_op"][k] - result["instruments.y[1]"][k]))),
                     "offset_xB": float(np.mean(np.abs(result["controller.xB_op"][k] - result["instruments.y[2]"][k])))})
    return rows
