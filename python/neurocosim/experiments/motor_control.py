"""Tests R1–R5 of the motor paper (SPEC.md §11.6) as SSP systems, and `neurocosim reproduce motor`.

    reference (Schedule1x256: steps or ramps) ──▶ controller.speed_ref       (r(t+1))
    load (Schedule, channel 1) ─────────────────▶ motor.tau_load
    controller.u ──▶ motor ──▶ tacho (Instruments: σ 4.5 rpm) ──▶ controller.speed   (y(t))

The controller is `NARX_Inverse` (direct inverse) or the same FMU with its parallel PID
(`withPID`, SPEC §12.1 structure 2). Its inverse net has the horizon d the identification chose
(u(t) = NN(r(t+d), y(t), y(t−1), u(t−1))), so the reference schedule runs d − 1 samples ahead:
read at t_k as the value of t_k+1, it gives r(t_k + d·T_s). Every test starts the drive at rest. Timelines (SPEC §11.6
DEFAULTs): R1 a step to 1390 rpm (10 s); R2 a square wave 1390/700 rpm, period 4 s (16 s); R3 a
sine between 700 and 1390 rpm, period 8 s (16 s); R4 a saw-tooth 700 → 1390 rpm, period 6 s (18 s);
R5 the step to 1390 rpm with the rated load 0.687 N·m from 4 to 8 s (12 s) — the paper's 2 N·m
stalls this machine (SPEC §13, item 30; plants/motor.py).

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

from ..build.fmu_builder import REPO_ROOT
from ..build.narx_fmu import MOTOR
from ..environment import Channel
from ..plants.motor import RATED_TORQUE
from ..ssp.model import DefaultExperiment, System, SystemDescription
from .motor_identification import MODEL_DIR, NOISE_RPM, SCHEDULE_VARIANT
from .narx_loop import narx_loop
from .open_loop_ssp import SSP_DIR, dist_fmus, write_systems

SAMPLE = 0.025                  # s, the controller's sampling time (the identification's)
SETTLE = 1.0                    # s, the drive's settling time (experiments.motor_identification)
SEED = 1200
VARIANTS = {"NARX": {"withPID": False}, "NARX_PID": {"withPID": True}}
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
                    (HIGH,), False, 0.0, ((0.0, 0.0), (4.0, RATED_TORQUE), (8.0, 0.0))),
}

# [S3] (SPEC §11.6): R1 steady-state error and overshoot; Table 2 error bands (min, max) in %
PUBLISHED = {"R1": {"steady_state_error": 0.2878, "overshoot_below": 13.0},
             "R2": (-0.31, 0.56), "R3": (-0.43, 1.00), "R4": (-0.65, 0.29)}


def system_name(test: str, variant: str) -> str:
    return f"Motor_{test}_{variant}"


def inverse_horizon(path: Path = MODEL_DIR / "inverse.onnx") -> int:
    """The horizon d (samples) of the inverse net NARX_Inverse is built around (1 if not stated)."""
    from ..nn import load_onnx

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
    from .ziegler_nichols import load

    return load(path, "neurocosim tune --controller NARX_Inverse")


def controller_values(variant: str, tuning: Optional[Dict[str, float]] = None) -> Dict[str, float]:
    if variant == "NARX_PID":
        return {**VARIANTS[variant], **(tuning if tuning is not None else load_tuning())}
    return dict(VARIANTS[variant])


def motor_system(test: str, variant: str, horizon: Optional[int] = None, tuning: Optional[Dict[str, float]] = None,
                 definition: Optional[MotorTest] = None, noise: bool = True) -> SystemDescription:
    """The SSP of test `test` (of TESTS, or `definition` under that name) with one variant."""
    tt = definition or TESTS[test]
    d = inverse_horizon() if horizon is None else horizon
    times, values = advanced_reference(tt, (d - 1) * SAMPLE)
    ref = Channel(list(times), list(values), 1 if tt.ramp else 0).schedule_values()
    load = Channel([t for t, _ in tt.load], [v for _, v in tt.load]).schedule_values()
    tacho = {"seed": SEED + (int(test[1:]) if test in TESTS else 0), "sigma[1]": NOISE_RPM if noise else 0.0,
             "alpha[1]": 1.0, "interval[1]": SAMPLE, "deadTime[1]": 0.0}
    ctrl = controller_values(variant, tuning)
    components, connections = narx_loop(MOTOR, ("motor", "InductionMotorDrive", {}), ("load", "tau_load", load),
                                        ("tacho", tacho), ref, ctrl)
    name = system_name(test, variant)
    system = System(name, elements=components, connections=connections,
                    description=f"SPEC 11.6 test {test} ({tt.description}) with {variant}; drive from rest, "
                                f"tachometer noise {NOISE_RPM:g} rpm (seed {tacho['seed']}), sampling {SAMPLE * 1e3:g} ms; "
                                f"the reference schedule runs {d - 1} samples ahead (inverse horizon d = {d})")
    return SystemDescription(name, system, default_experiment=DefaultExperiment(0.0, tt.stop),
                             meta={"generationTool": "neurocosim make-ssps"})


def all_motor_tests() -> List[Tuple[str, str]]:
    return [(t, v) for t in TESTS for v in VARIANTS]


FMU_NAMES = (SCHEDULE_VARIANT, "Schedule", "NARX_Inverse", "InductionMotorDrive", "Instruments")


def write_motor_ssps(out_dir: Path = SSP_DIR, pack: bool = True) -> List[Path]:
    fmus = dist_fmus(FMU_NAMES)
    d, tuning = inverse_horizon(), load_tuning()
    return write_systems([(motor_system(t, v, d, tuning), fmus) for t, v in all_motor_tests()], out_dir, pack)


# Ziegler–Nichols of the parallel PID (experiments.ziegler_nichols), at 1000 -> 1010 rpm, no load
ZN_SPEED, ZN_STEP_AT, ZN_STOP = 1000.0, 5.0, 15.0


def _p_only_run(work_dir: Path, kp: float) -> np.ndarray:
    """Speed (rpm) after the 1 % reference step of the inverse + P loop (Ti → ∞), tachometer noise off."""
    from ..master import simulate_ssp
    from ..ssp import save_ssp

    tt = MotorTest("ZN", "working point", ZN_STOP, (0.0, ZN_STEP_AT), (ZN_SPEED, 1.01 * ZN_SPEED), False, 0.0)
    sd = motor_system("ZN", "NARX_PID", tuning={"Kp": kp, "Ti": 1e12, "Td": 0.0}, definition=tt, noise=False)
    fmus = dist_fmus(FMU_NAMES)
    r = simulate_ssp(str(save_ssp(sd, work_dir / f"zn_{kp:.6g}.ssp", resources=fmus)), step_size=SAMPLE,
                     output=["motor.speed"])
    return np.asarray(r["motor.speed"])[np.asarray(r["time"]) > ZN_STEP_AT]


def ziegler_nichols(work_dir: Path, echo: Callable[[str], None] = print) -> Dict[str, object]:
    from . import ziegler_nichols as zn

    work_dir.mkdir(parents=True, exist_ok=True)
    return zn.tune(lambda kp: _p_only_run(work_dir, kp), SAMPLE, 1e-4, "V/rpm", echo)


def tune_motor(out: Path = TUNING_FILE, echo: Callable[[str], None] = print) -> Path:
    import tempfile

    from . import ziegler_nichols as zn

    with tempfile.TemporaryDirectory() as tmp:
        result = ziegler_nichols(Path(tmp), echo)
    return zn.record(out, "NARX_Inverse", "Ziegler-Nichols ultimate gain of the inverse + P loop (Ti infinite) at "
                     f"the working point {ZN_SPEED:g} -> {1.01 * ZN_SPEED:g} rpm, no load, tachometer noise off, "
                     "Kp raised by 1.25x until the oscillation no longer decays, then bisection; classic PID rule Kp = 0.6 Ku, "
                     "Ti = Pu/2, Td = Pu/8 (experiments/ziegler_nichols.py)",
                     "fmus/models/InductionMotorDrive/inverse.onnx", result, echo)


RECORD = ["reference.y[1]", "motor.speed", "tacho.y[1]", "controller.u", "controller.u_nn", "load.y[1]"]


def run_motor_test(ssp: Path) -> np.ndarray:
    from ..master import SimulationError, simulate_ssp

    try:
        return simulate_ssp(str(ssp), step_size=SAMPLE, output=RECORD)
    except SimulationError as exc:                  # keep what was recorded
        return exc.result


def metrics(test: str, r: np.ndarray, horizon: Optional[int] = None) -> Dict[str, float]:
    tt = TESTS[test]
    # with the horizon-d preview the controller starts on a jump d samples early: leave that out too
    lead = (inverse_horizon() if horizon is None else horizon) * SAMPLE
    t = np.asarray(r["time"])
    y = np.asarray(r["motor.speed"])
    # the controller asked at t_k-1 for the speed at t_k (horizon 1) or later: y(t_k) against r(t_k)
    ref = reference_at(tt, t)
    e = 100.0 * (y[1:] - ref[1:]) / ref[1:]
    te = t[1:]
    out: Dict[str, float] = {}
    if test in ("R1", "R5"):
        last = te >= tt.stop - 2.0
        out["steady_state_error"] = float(np.mean(np.abs(e[last]))) if test == "R1" else float(np.mean(e[last]))
        out["overshoot"] = float(max(0.0, 100.0 * (y.max() - HIGH) / HIGH))
    if test == "R5":
        on = (te >= 4.0) & (te < 8.0)
        out["load_dip"] = float(e[on].min())
        back = np.nonzero(on & (np.abs(e) <= 1.0))[0]
        inside_after = [k for k in back if np.all(np.abs(e[k:np.searchsorted(te, 8.0)]) <= 1.0)]
        out["recovery_s"] = float(te[inside_after[0]] - 4.0) if inside_after else float("nan")
    if test in ("R2", "R3", "R4"):
        jumps = [tt.times[k] for k in range(1, len(tt.times)) if abs(tt.values[k] - tt.values[k - 1]) > 50 and
                 (not tt.ramp or tt.times[k] - tt.times[k - 1] < 2 * SAMPLE)]
        keep = te >= tt.period
        for j in jumps:
            keep &= ~((te >= j - lead) & (te < j + SETTLE))
        out["band_min"], out["band_max"] = float(e[keep].min()), float(e[keep].max())
    out["complete"] = float(t[-1] >= tt.stop - 1e-9)
    return out


def reproduce_motor(out_dir: Path = REPO_ROOT / "results" / "motor", ssp_dir: Path = SSP_DIR,
                    echo: Callable[[str], None] = print,
                    docs_dir: Optional[Path] = REPO_ROOT / "docs" / "motor") -> Dict[Tuple[str, str], Dict[str, float]]:
    """Pack the R1–R5 SSPs into out_dir, run them, print the metrics beside the paper's; the report
    and figure also go to docs_dir/control.md (None: not)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_motor_ssps(out_dir / "ssp", pack=True)
    results: Dict[Tuple[str, str], Dict[str, float]] = {}
    runs: Dict[Tuple[str, str], np.ndarray] = {}
    d = inverse_horizon()
    for test, variant in all_motor_tests():
        r = run_motor_test(out_dir / "ssp" / f"{system_name(test, variant)}.ssp")
        runs[(test, variant)] = r
        results[(test, variant)] = metrics(test, r, d)
    lines = report_lines(results, d)
    for line in lines:
        echo(line)
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    fig = figure(runs, out_dir / "motor_tests.png")
    if docs_dir is not None:
        import shutil

        docs_dir.mkdir(parents=True, exist_ok=True)
        shutil.copy(fig, docs_dir / fig.name)
        (docs_dir / "control.md").write_text("\n".join(lines + ["", f"![motor tests]({fig.name})"]) + "\n")
        echo(f"report: {docs_dir / 'control.md'}")
    return results


def report_lines(results: Dict[Tuple[str, str], Dict[str, float]], horizon: int) -> List[str]:
    tuning = load_tuning()
    lines = ["# Motor tests R1–R5 (generated by `neurocosim reproduce motor`)", "",
             "Errors in % of the reference, on the true speed; bands after the first period without one "
             "settling time after each jump (see experiments/motor_control.py). Inverse net horizon "
             f"d = {horizon} samples; NARX_PID: Ziegler–Nichols Kp {tuning['Kp']:.3g} V/rpm, Ti "
             f"{tuning['Ti']:.3g} s, Td {tuning['Td']:.3g} s ({TUNING_FILE.relative_to(REPO_ROOT)}).", "",
             "| test | variant | ours | published | verdict |", "|---|---|---|---|---|"]
    for (test, variant), m in results.items():
        if test == "R1":
            ok = m["steady_state_error"] <= 0.29 and m["overshoot"] < 13.0
            lines.append(f"| R1 step 1390 rpm | {variant} | steady-state error {m['steady_state_error']:.3f} %, "
                         f"overshoot {m['overshoot']:.2f} % | 0.2878 %, < 13 % | {'met' if ok else 'not met'} |")
        elif test in PUBLISHED:
            lo, hi = PUBLISHED[test]
            ok = m["band_min"] >= lo and m["band_max"] <= hi
            lines.append(f"| {test} {TESTS[test].description} | {variant} | {m['band_min']:+.2f} % … "
                         f"{m['band_max']:+.2f} % | {lo:+.2f} % … {hi:+.2f} % | {'met' if ok else 'not met'} |")
        else:
            lines.append(f"| R5 {TESTS[test].description} | {variant} | dip {m['load_dip']:+.2f} %, back in ±1 % "
                         f"after {m['recovery_s']:.2f} s, final error {m['steady_state_error']:+.3f} % | "
                         "\"recovered in a short time\" | - |")
    return lines


def figure(runs: Dict[Tuple[str, str], np.ndarray], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(TESTS), 1, figsize=(10, 2.6 * len(TESTS)))
    for ax, test in zip(axes, TESTS):
        for variant in VARIANTS:
            r = runs[(test, variant)]
            ax.plot(r["time"], r["motor.speed"], lw=0.9, label=variant)
        r = runs[(test, "NARX")]
        ax.plot(r["time"], reference_at(TESTS[test], r["time"]), "k--", lw=0.8, label="reference")
        ax.set_title(f"{test}: {TESTS[test].description}")
        ax.set_ylabel("speed (rpm)")
        ax.legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
