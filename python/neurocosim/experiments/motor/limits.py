"""How fast the drive can follow at best, measured on the InductionMotorDrive FMU: the physical
limit behind the motor tests' settling times and error bands (S3 §5.2, Table 2).

Every controller ends at the inverter's command: 0–10 V (0–50 Hz) through its 0.2-s frequency
response, a rotor of J = 0.01 kg·m² driven by the torque the V/f supply gives at the slip the
frequency leaves. The fastest response to a reference step is the command at its limit and then
at the new level's steady command, switched at the best instant: `fastest_settling` searches the
switching instant on the controller's sampling grid and returns the shortest time after which the
speed stays within a band. That is an upper bound of the time-optimal settling (a finer command
sequence might be a little faster) and a lower bound of what a sampled controller at its
command limits achieves. Noise-free, no load.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np

from ...plants.motor import RATED_TORQUE, MotorData, breakdown

U_MIN, U_MAX = 0.0, 10.0
T_STEP = 4.0            # s, the step after the drive has settled at the first level
T_AFTER = 3.0           # s, simulated after the step
DT = 0.005              # s, output interval of the searches


def _run(fmu: Path, u_of_t, t_end: float, load=0.0, dt: float = DT) -> Tuple[np.ndarray, np.ndarray]:
    """Speed (rpm) under the command u_of_t(t) (V) and the load (N·m, constant or of t)."""
    import fmpy

    t = np.arange(0.0, t_end + dt / 2, dt)
    load_of_t = load if callable(load) else (lambda a: load)
    sig = np.array([(a, u_of_t(a), load_of_t(a)) for a in t], dtype=[("time", float), ("u", float), ("tau_load", float)])
    r = fmpy.simulate_fmu(str(fmu), stop_time=t_end, output_interval=dt, input=sig, output=["speed"])
    return np.asarray(r["time"]), np.asarray(r["speed"])


def steady_command(fmu: Path, speed: float, load: float = 0.0, iterations: int = 30) -> float:
    """The held command (V) at which the drive settles at `speed` (rpm), by bisection; the upper
    limit when even that does not reach it."""
    def settled(u: float) -> float:
        return float(_run(fmu, lambda t: u, 6.0, load, dt=0.05)[1][-1])

    lo, hi = U_MIN, U_MAX
    if settled(hi) <= speed:
        return hi
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if settled(mid) < speed else (lo, mid)
    return 0.5 * (lo + hi)


def settling_time(t: np.ndarray, y: np.ndarray, target: float, t0: float, band: float) -> float:
    """Time after t0 from which |y − target| ≤ band·target stays true to the end (s)."""
    outside = np.flatnonzero((t >= t0) & (np.abs(y - target) > band * target))
    return float(t[outside[-1] + 1] - t0) if outside.size else 0.0


def fastest_settling(fmu: Path, speed_from: float, speed_to: float, bands=(0.02, 0.003), sample: float = 0.025,
                     longest: float = 1.5, load_from: float = 0.0, load_to: float = 0.0) -> Dict[str, float]:
    """{band: shortest settling time (s)} after a speed_from → speed_to step (and a load_from →
    load_to step, N·m) over the commands 'limit for k samples, then the steady command of
    speed_to', k = 0 … longest/sample."""
    u0, u1 = steady_command(fmu, speed_from, load_from), steady_command(fmu, speed_to, load_to)
    limit = U_MAX if u1 > u0 else U_MIN
    best = {b: np.inf for b in bands}
    for k in range(int(round(longest / sample)) + 1):
        switch = T_STEP + k * sample
        t, y = _run(fmu, lambda a, s=switch: u0 if a < T_STEP else (limit if a < s else u1), T_STEP + T_AFTER,
                    lambda a: load_from if a < T_STEP else load_to)
        for b in bands:
            best[b] = min(best[b], settling_time(t, y, speed_to, T_STEP, b))
    return {f"{100 * b:g} %": float(v) for b, v in best.items()} | {"u_from": u0, "u_to": u1}


@dataclass(frozen=True)
class DriveLimits:
    """The numbers behind the tests' speed of response."""
    inertia: float                  # kg·m²
    tau_inverter: float             # s
    u_steady_high: float            # V held for 1390 rpm, no load
    u_steady_high_loaded: float     # V held for 1390 rpm at the rated load (10 V: the limit itself)
    speed_at_limit_loaded: float    # rpm at 10 V and the rated load
    u_steady_low: float             # V for 700 rpm
    breakdown_torque: float         # N·m at 50 Hz
    up: Dict[str, float]            # fastest settling 700 → 1390 rpm
    down: Dict[str, float]          # fastest settling 1390 → 700 rpm
    acceleration_bound_s: float     # J Δω / T_breakdown: no torque can do 700 → 1390 rpm faster
    load_on: Dict[str, float]       # fastest return into the bands at 1390 rpm after the rated load step
    load_off: Dict[str, float]      # and after its removal


def drive_limits(fmu: Path, low: float = 700.0, high: float = 1390.0, data: Optional[MotorData] = None) -> DriveLimits:
    data = data or MotorData()
    _, T_b = breakdown(data.circuit, data.plate)
    return DriveLimits(inertia=data.J, tau_inverter=data.tau_inv, u_steady_high=steady_command(fmu, high),
                       u_steady_high_loaded=steady_command(fmu, high, RATED_TORQUE),
                       speed_at_limit_loaded=float(_run(fmu, lambda t: U_MAX, 6.0, RATED_TORQUE, dt=0.05)[1][-1]),
                       u_steady_low=steady_command(fmu, low),
                       breakdown_torque=float(T_b), up=fastest_settling(fmu, low, high),
                       down=fastest_settling(fmu, high, low),
                       acceleration_bound_s=float(data.J * (high - low) * 2 * np.pi / 60 / T_b),
                       load_on=fastest_settling(fmu, high, high, (0.01,), load_to=RATED_TORQUE),
                       load_off=fastest_settling(fmu, high, high, (0.01,), load_from=RATED_TORQUE))
