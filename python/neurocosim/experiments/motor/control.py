"""Tests R1–R5 of the motor paper (S3 §5.2) as SSP systems, and `neurocosim reproduce motor`.

    reference (Schedule1x256: steps or ramps) ──▶ controller.speed_ref       (r(t+1))
    load (Schedule, channel 1) ─────────────────▶ motor.tau_load
    controller.u ──▶ motor ──▶ tacho (Instruments: σ 4.5 rpm) ──▶ controller.speed   (y(t))

The controller is `NARX_Inverse` (direct inverse) or the same FMU with its parallel PID
(`withPID`, S2 Fig. 15), with the integral correction alone (NARX_I) or with its defaults
(NARX_G: the reference governor and the scheduled correction; both beyond the sources) or in its
predictive mode behind the same governor (NARX_MPC: the forward net predicts, beyond the sources). Its inverse net has the horizon d the identification chose
(u(t) = NN(r(t+d), y(t), y(t−1), u(t−1))), so the reference schedule runs d − 1 samples ahead:
read at t_k as the value of t_k+1, it gives r(t_k + d·T_s). Every test starts the drive at rest. Timelines (docs/sources.md D12
DEFAULTs): R1 a step to 1390 rpm (10 s); R2 a square wave 1390/700 rpm, period 4 s (16 s); R3 a
sine between 700 and 1390 rpm, period 8 s (16 s); R4 a saw-tooth 700 → 1390 rpm, period 6 s (18 s);
R5 the step to 1390 rpm with the rated load 0.687 N·m from 4 to 8 s (12 s) — the paper's 2 N·m
stalls this machine (S3 §5.2; docs/sources.md D12; plants/motor.py).

Metrics, on the true speed (the tachometer noise is the paper's measurement, not the
controller's error) against the test's reference r(t) at the same instant, in % of it: R1 steady-state error (mean over the last 2 s) and
maximum overshoot; R2–R4 the steady-state error band (min and max after the first period,
leaving out one settling time after every jump of the reference, and the d samples before it in
which the preview already acts); R5 the largest dip after the
load step and the time back inside ±1 %.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from ...fmubuild.narx_fmu import MOTOR, MPC_GOVERNOR_RATE, MPC_TAU_CORRECTION
from ...environment import Channel
from ...plants.motor import RATED_TORQUE
from ...ssp.model import DefaultExperiment, System, SystemDescription
from .identification import MODEL_DIR, NOISE_RPM, SCHEDULE_VARIANT
from ..common.narx_loop import narx_loop
from ..common.ssp_files import SSP_DIR, dist_fmus, write_systems

SAMPLE = 0.025                  # s, the controller's sampling time (the identification's)
LOAD_WINDOW = (4.0, 8.0)        # s, R5's load
SEED = 1200
# NARX: [S3]'s direct inverse; NARX_PID: with the parallel PID ([S2]'s structure 2); NARX_I: with the
# integral correction of the net's reference, one value (beyond the sources, narx_inverse.c); NARX_G: the
# FMU's defaults (beyond the sources): the reference governor and the correction scheduled over the speed;
# NARX_MPC: the predictive mode with the forward net behind the same governor (its rate MPC_GOVERNOR_RATE), its
# scheduled correction slow
_SOURCE = {"withGovernor": False, "scheduledCorrection": False}
VARIANTS: Dict[str, Dict[str, float]] = {
    "NARX": {"withPID": False, "withIntegral": False, **_SOURCE},
    "NARX_PID": {"withPID": True, "withIntegral": False, **_SOURCE},
    "NARX_I": {"withPID": False, "withIntegral": True, **_SOURCE},
    "NARX_G": {"withPID": False, "withIntegral": True, "withGovernor": True, "scheduledCorrection": True},
    "NARX_MPC": {"withPID": False, "withIntegral": True, "withGovernor": True, "scheduledCorrection": True,
                 "predictive": True, "tauCorrection": MPC_TAU_CORRECTION, "refRateMax": MPC_GOVERNOR_RATE}}
LOW, HIGH = 700.0, 1390.0


@dataclass(frozen=True)
class MotorTest:
    name: str
    description: str
    stop: float
    times: Tuple[float, ...]        # reference breakpoints (s)
    values: Tuple[float, ...]       # rpm
    ramp: bool                      # linear between breakpoints (else held)
    period: float                   # s (0: a single step)
    load: Tuple[Tuple[float, float], ...] = ((0.0, 0.0),)   # (time s, N·m) held


def _sampled(f: Callable[[float], float], stop: float, n: int) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
    t = np.linspace(0.0, stop, n)
    return tuple(float(a) for a in t), tuple(float(f(a)) for a in t)


def _square() -> MotorTest:
    times = tuple(2.0 * k for k in range(8))
    return MotorTest("R2", "square wave 1390 / 700 rpm, period 4 s", 16.0, times,
                     tuple(HIGH if k % 2 == 0 else LOW for k in range(8)), False, 4.0)


def _saw() -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
    times, values = [], []
    for k in range(3):                                   # 700 → 1390 over each 6-s period, then the drop
        times += [6.0 * k, 6.0 * (k + 1) - SAMPLE]
        values += [LOW, HIGH]
    return tuple(times), tuple(values)


TESTS: Dict[str, MotorTest] = {
    "R1": MotorTest("R1", "step to 1390 rpm", 10.0, (0.0,), (HIGH,), False, 0.0),
    "R2": _square(),
    "R3": MotorTest("R3", "sine 700-1390 rpm, period 8 s", 16.0,
                    *_sampled(lambda t: 0.5 * (LOW + HIGH) - 0.5 * (HIGH - LOW) * math.cos(2 * math.pi * t / 8.0),
                              16.0, 161), True, 8.0),
    "R4": MotorTest("R4", "saw-tooth 700 -> 1390 rpm, period 6 s", 18.0, *_saw(), True, 6.0),
    "R5": MotorTest("R5", f"step to 1390 rpm, rated load {RATED_TORQUE:.3f} N.m from 4 to 8 s", 12.0, (0.0,),
                    (HIGH,), False, 0.0, ((0.0, 0.0), (LOAD_WINDOW[0], RATED_TORQUE), (LOAD_WINDOW[1], 0.0))),
}

# S3 §5.2: R1 steady-state error and overshoot; Table 2 error bands (min, max) in %
PUBLISHED = {"R1": {"steady_state_error": 0.2878, "overshoot_below": 13.0},
             "R2": (-0.31, 0.56), "R3": (-0.43, 1.00), "R4": (-0.65, 0.29)}


def system_name(test: str, variant: str) -> str:
    return f"Motor_{test}_{variant}"


def inverse_horizon(path: Path = MODEL_DIR / "inverse.onnx") -> int:
    """The horizon d (samples) of the inverse net NARX_Inverse is built around (1 if not stated)."""
    from ...nn import load_onnx

    return int(load_onnx(path)[1].get("horizon_samples", 1))


def reference_at(tt: MotorTest, t) -> np.ndarray:
    """The test's reference r(t) (rpm) as the Schedule FMU gives it: held breakpoints, or linear
    between them for ramps."""
    channel = Channel(list(tt.times), list(tt.values), 1 if tt.ramp else 0)
    return np.array([channel(float(a)) for a in np.atleast_1d(t)])


def advanced_reference(tt: MotorTest, shift: float) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
    """Breakpoints of r(t + shift): what the schedule gives so that the controller, which reads it
    at t_k as the value of t_k+1 (Gauss–Seidel), gets r(t_k + d·T_s) for shift = (d − 1)·T_s."""
    times = np.asarray(tt.times)
    if shift <= 0.0:
        return tt.times, tt.values
    grid = np.union1d(times - shift, [0.0])
    grid = grid[grid >= 0.0]
    return tuple(float(a) for a in grid), tuple(float(v) for v in reference_at(tt, grid + shift))


TUNING_FILE = SSP_DIR / "tuning" / "NARX_Inverse.json"


def load_tuning(path: Path = TUNING_FILE) -> Dict[str, float]:
    """Kp (V/rpm), Ti, Td (s) of the recorded Ziegler–Nichols tuning of the parallel PID."""
    from ..common.ziegler_nichols import load

    return load(path, "neurocosim tune --controller NARX_Inverse")


def controller_values(variant: str, tuning: Optional[Dict[str, float]] = None,
                      values: Optional[Dict[str, float]] = None) -> Dict[str, float]:
    """The controller's start values of `variant` (or `values` under its name), NARX_PID's with the tuning."""
    base = VARIANTS[variant] if values is None else values
    if variant == "NARX_PID":
        return {**base, **(tuning if tuning is not None else load_tuning())}
    return dict(base)


def motor_system(test: str, variant: str, horizon: Optional[int] = None, tuning: Optional[Dict[str, float]] = None,
                 definition: Optional[MotorTest] = None, noise: bool = True,
                 start_values: Optional[Dict[str, float]] = None, noise_seed: Optional[int] = None) -> SystemDescription:
    """The SSP of test `test` (of TESTS, or `definition` under that name) with one variant (its start
    values: VARIANTS[variant], or `start_values`); the tachometer noise seeded by `noise_seed` (default:
    SEED + the test's number)."""
    tt = definition or TESTS[test]
    d = inverse_horizon() if horizon is None else horizon
    times, values = advanced_reference(tt, (d - 1) * SAMPLE)
    ref = Channel(list(times), list(values), 1 if tt.ramp else 0).schedule_values()
    load = Channel([t for t, _ in tt.load], [v for _, v in tt.load]).schedule_values()
    seed = SEED + (int(test[1:]) if test in TESTS else 0) if noise_seed is None else noise_seed
    tacho = {"seed": seed, "sigma[1]": NOISE_RPM if noise else 0.0,
             "alpha[1]": 1.0, "interval[1]": SAMPLE, "deadTime[1]": 0.0}
    ctrl = controller_values(variant, tuning, start_values)
    components, connections = narx_loop(MOTOR, ("motor", "InductionMotorDrive", {}), ("load", "tau_load", load),
                                        ("tacho", tacho), ref, ctrl)
    name = system_name(test, variant)
    system = System(name, elements=components, connections=connections,
                    description=f"S3 test {test} ({tt.description}) with {variant}; drive from rest, "
                                f"tachometer noise {NOISE_RPM:g} rpm (seed {tacho['seed']}), sampling {SAMPLE * 1e3:g} ms; "
                                f"the reference schedule runs {d - 1} samples ahead (inverse horizon d = {d})")
    return SystemDescription(name, system, default_experiment=DefaultExperiment(0.0, tt.stop),
                             meta={"generationTool": "neurocosim make-ssps"})


def all_motor_tests() -> List[Tuple[str, str]]:
    return [(t, v) for t in TESTS for v in VARIANTS]


FMU_NAMES = (SCHEDULE_VARIANT, "Schedule", "NARX_Inverse", "InductionMotorDrive", "Instruments")


def motor_fmus(controller: Optional[Path] = None) -> Dict[str, str]:
    """{archive path: FMU file} of the tests' FMUs (fmus/dist), optionally another NARX_Inverse build."""
    fmus = dist_fmus(FMU_NAMES)
    if controller is not None:
        fmus["resources/NARX_Inverse.fmu"] = str(controller)
    return fmus


def write_motor_ssps(out_dir: Path, pack: bool = True) -> List[Path]:
    fmus = motor_fmus()
    d, tuning = inverse_horizon(), load_tuning()
    return write_systems([(motor_system(t, v, d, tuning), fmus) for t, v in all_motor_tests()], out_dir, pack)


# Ziegler–Nichols of the parallel PID (experiments.common.ziegler_nichols), at 1000 -> 1010 rpm, no load
ZN_SPEED, ZN_STEP_AT, ZN_STOP = 1000.0, 5.0, 15.0


def _p_only_run(work_dir: Path, kp: float, fmus: Dict[str, str], horizon: int) -> np.ndarray:
    """Speed (rpm) after the 1 % reference step of the inverse + P loop (Ti → ∞), tachometer noise off."""
    from ...master import simulate_ssp
    from ...ssp import save_ssp

    tt = MotorTest("ZN", "working point", ZN_STOP, (0.0, ZN_STEP_AT), (ZN_SPEED, 1.01 * ZN_SPEED), False, 0.0)
    sd = motor_system("ZN", "NARX_PID", horizon, tuning={"Kp": kp, "Ti": 1e12, "Td": 0.0}, definition=tt, noise=False)
    r = simulate_ssp(str(save_ssp(sd, work_dir / f"zn_{kp:.6g}.ssp", resources=fmus)), step_size=SAMPLE,
                     output=["motor.speed"])
    return np.asarray(r["motor.speed"])[np.asarray(r["time"]) > ZN_STEP_AT]


def ziegler_nichols(work_dir: Path, echo: Callable[[str], None] = print, controller: Optional[Path] = None,
                    horizon: Optional[int] = None) -> Dict[str, object]:
    """The PID's tuning on the committed build, or on `controller` (a NARX_Inverse FMU of horizon d)."""
    from ..common import ziegler_nichols as zn

    work_dir.mkdir(parents=True, exist_ok=True)
    fmus, d = motor_fmus(controller), inverse_horizon() if horizon is None else horizon
    return zn.tune(lambda kp: _p_only_run(work_dir, kp, fmus, d), SAMPLE, 1e-4, "V/rpm", echo)


ZN_PROCEDURE = ("Ziegler-Nichols ultimate gain of the inverse + P loop (Ti infinite) at the working point "
                f"{ZN_SPEED:g} -> {1.01 * ZN_SPEED:g} rpm, no load, tachometer noise off, Kp raised by 1.25x until "
                "the oscillation no longer decays, then bisection; classic PID rule Kp = 0.6 Ku, Ti = Pu/2, "
                "Td = Pu/8 (experiments/common/ziegler_nichols.py)")


def tune_motor(out: Path, echo: Callable[[str], None] = print, controller: Optional[Path] = None,
               horizon: Optional[int] = None, nets: str = "fmus/models/InductionMotorDrive/inverse.onnx") -> Path:
    import tempfile

    from ..common import ziegler_nichols as zn

    with tempfile.TemporaryDirectory() as tmp:
        result = ziegler_nichols(Path(tmp), echo, controller, horizon)
    return zn.record(out, "NARX_Inverse", ZN_PROCEDURE, nets, result, echo)


RECORD = ["reference.y[1]", "motor.speed", "tacho.y[1]", "controller.u", "controller.u_nn", "controller.correction",
          "controller.refGoverned", "controller.mpcFallback", "load.y[1]"]


def run_motor_test(ssp: Path) -> np.ndarray:
    from ...master import SimulationError, simulate_ssp

    try:
        return simulate_ssp(str(ssp), step_size=SAMPLE, output=RECORD)
    except SimulationError as exc:                  # keep what was recorded
        return exc.result


def metrics(test: str, r: np.ndarray, horizon: Optional[int] = None) -> Dict[str, float]:
    """experiments.motor.metrics.score of one run."""
    from .metrics import jumps, score

    tt = TESTS[test]
    # with the horizon-d preview the controller starts on a jump d samples early: leave that out too
    lead = (inverse_horizon() if horizon is None else horizon) * SAMPLE
    t = np.asarray(r["time"])
    m = score(test, t, np.asarray(r["motor.speed"]), reference_at(tt, t), tt.stop, tt.period,
              jumps(tt.times, tt.values, tt.ramp, SAMPLE), lead, load=LOAD_WINDOW, high=HIGH)
    # samples whose command came from the predictive mode's sensitivity check (narx_inverse.c), not the prediction
    m["fallback_samples"] = float(np.sum(np.asarray(r["controller.mpcFallback"]) > 0.5))
    return m


Results = Dict[Tuple[str, str], Dict[str, float]]
Runs = Dict[Tuple[str, str], np.ndarray]


def run_tests(ssp_dir: Path, horizon: int, controller: Optional[Path] = None,
              tuning: Optional[Dict[str, float]] = None, noise: bool = True,
              tests: Optional[List[str]] = None,
              variants: Optional[Dict[str, Dict[str, float]]] = None) -> Tuple[Runs, Results]:
    """Pack every test (or `tests`) × variant (of VARIANTS, or `variants`: name -> start values) into
    ssp_dir (the committed NARX_Inverse build and tuning, or `controller` and `tuning`; `noise` False:
    the tachometer noise off), run them; (runs, metrics)."""
    from ...ssp import save_ssp

    fmus = motor_fmus(controller)
    tuning = load_tuning() if tuning is None else tuning
    ssp_dir.mkdir(parents=True, exist_ok=True)
    runs: Runs = {}
    results: Results = {}
    chosen = VARIANTS if variants is None else variants
    for test, variant in [(t, v) for t in TESTS for v in chosen]:
        if tests is not None and test not in tests:
            continue
        sd = motor_system(test, variant, horizon, tuning, noise=noise, start_values=chosen[variant])
        r = run_motor_test(save_ssp(sd, ssp_dir / f"{sd.name}.ssp", resources=fmus))
        runs[(test, variant)] = r
        results[(test, variant)] = metrics(test, r, horizon)
    return runs, results
