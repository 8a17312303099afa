"""Ziegler–Nichols tuning of the parallel PID of the inverse NARX controllers (S2 Fig. 15: "PID
parameters are fixed and determined by the Ziegler–Nichols method around a working point").

The ultimate-gain experiment is run on the loop the PID actually closes — the plant with the
inverse net in place and the PID as a pure P (Ti → ∞, Td = 0) — after a small reference step at the
working point: Kp is raised until the oscillation no longer decays, and the smallest such gain
(Ku) is found by bisection; its period is Pu, and the classic rule gives Kp = 0.6 Ku, Ti = Pu/2, Td = Pu/8. Each plant supplies the
run (a function Kp → the controlled output after the step, noise off); the result is recorded
with the date in ssp/tuning/<controller>.json, from which the SSPs take it."""
from __future__ import annotations

import json
from datetime import date
from pathlib import Path
from typing import Callable, Dict, Tuple

import numpy as np

SUSTAINED = 0.9        # late / early peak-to-peak from which an oscillation counts as sustained


def sustained(y: np.ndarray, sample: float, ratio: float = SUSTAINED) -> Tuple[bool, float]:
    """(the oscillation in y has not decayed, its period in s): peak-to-peak over the last fifth of
    the record against the second fifth. A linear oscillation just below the ultimate gain passes
    when it decays by less than 1 − ratio over three fifths of the record; at the actuator limits
    the loop settles into a limit cycle of constant amplitude, which passes too."""
    y = np.asarray(y, float)
    n = len(y)
    early, late = y[n // 5: 2 * n // 5], y[4 * n // 5:]
    if np.ptp(late) < 1e-9 or np.ptp(late) < ratio * np.ptp(early):
        return False, float("nan")
    s = late - np.mean(late)
    zero = np.nonzero(np.diff(np.signbit(s)))[0]
    period = 2.0 * float(np.mean(np.diff(zero))) * sample if len(zero) > 2 else float("nan")
    return True, period


def ultimate_gain(run: Callable[[float], np.ndarray], sample: float, kp_start: float, factor: float = 1.25,
                  kp_max: float = 1e6, iterations: int = 12) -> Tuple[float, float]:
    """(Ku, Pu in s), as the procedure says: raise Kp from kp_start by `factor` until the oscillation
    no longer decays, then bisect between the last decaying and the first sustained gain (far
    above Ku a saturated loop can turn irregular, so the search never starts from above).
    `run(kp)` returns the output after the step."""
    lo, kp = 0.0, kp_start
    while True:
        ok, period = sustained(run(kp), sample)
        if ok:
            break
        lo, kp = kp, kp * factor
        if kp > kp_max:
            raise RuntimeError(f"no sustained oscillation up to Kp = {kp_max:g}: no ultimate gain")
    if lo == 0.0:
        raise RuntimeError(f"the loop already oscillates at Kp = {kp_start:g}: start lower")
    hi, period_hi = kp, period
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        ok, period = sustained(run(mid), sample)
        if ok:
            hi, period_hi = mid, period
        else:
            lo = mid
    return hi, period_hi


def classic_pid(ku: float, pu: float) -> Dict[str, float]:
    """Ziegler–Nichols' PID rule (Kp in the units of Ku; Ti, Td in the units of Pu)."""
    return {"Kp": 0.6 * ku, "Ti": 0.5 * pu, "Td": 0.125 * pu}


def tune(run: Callable[[float], np.ndarray], sample: float, kp_start: float, kp_unit: str,
         echo: Callable[[str], None] = print) -> Dict[str, object]:
    ku, pu = ultimate_gain(run, sample, kp_start)
    pid = classic_pid(ku, pu)
    echo(f"ultimate gain Ku = {ku:.4g} {kp_unit}, period Pu = {pu:.4g} s -> Kp {pid['Kp']:.4g}, "
         f"Ti {pid['Ti']:.4g} s, Td {pid['Td']:.4g} s")
    return {"ultimate_gain": ku, "ultimate_period_s": pu, "pid": pid}


def record(out: Path, controller: str, procedure: str, nets: str, result: Dict[str, object],
           echo: Callable[[str], None] = print) -> Path:
    rec = {"controller": controller, "date": date.today().isoformat(), "procedure": procedure, "nets": nets, **result}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rec, indent=1) + "\n")
    echo(f"recorded: {out}")
    return out


def load(path: Path, command: str) -> Dict[str, float]:
    """Kp, Ti, Td of a recorded tuning."""
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `{command}`")
    return {k: float(v) for k, v in json.loads(path.read_text())["pid"].items()}
