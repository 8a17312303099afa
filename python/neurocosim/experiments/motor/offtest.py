"""Scenarios off the motor tests: NARX_Inverse's variants on every identification seed's nets at operating
points none of R1–R5 visits (beyond the sources; docs/motor/forward-refinement.md, "Off the tests").

* Load steps (`LOAD_CASES`): the speed held, a load torque from LOAD_ON to LOAD_OFF, at other speeds and torques
  than R5's 1390 rpm and rated load. Scored like R5: the time after the step and after the removal from which the
  true speed stays inside ±LOAD_BAND % (experiments.motor.metrics.settling_after), and the mean |error| over the
  last second under the load.
* Starts against a load (`START_CASES`): from rest with the load torque on from t = 0 and the speed reference held.
  Scored by the lowest speed (a load turns the rotor backwards until the command has torque), the overshoot and the
  time from which the speed stays inside ±LOAD_BAND %. None of R1–R5 starts loaded, and the identification never
  runs the drive backwards.
* A setpoint staircase (`STAIRCASE`) between speeds the tests do not hold, 500 rpm among them (below R2–R4's
  700 rpm). Scored by the largest |error| from SETTLE s after each step to the next one, less the inverse's
  preview of d samples before it (the controller already moves toward the next step there).

Every scenario runs with several tachometer noise seeds (`NOISE_SEEDS`; a single draw moves a recovery time by
up to half a second) and the worst of them is reported.

    python3 -m neurocosim.experiments.motor.offtest --seeds-dir results/motor/seeds --out /tmp/offtest
    python3 -m neurocosim.experiments.motor.offtest --seeds-dir results/motor/seeds --variants NARX_MPC \
        --set tauBiasSlow=1 --out /tmp/offtest_slow          # a parameter over the variants' start values
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Optional, Sequence

import numpy as np

from ...plants.motor import RATED_TORQUE
from .control import SAMPLE, VARIANTS, MotorTest, inverse_horizon, load_tuning, motor_system, reference_at, run_motor_test
from .metrics import LOAD_BAND, settling_after
from .sweep import add_seed_arguments, check_settings, seed_settings

LOAD_CASES = ((1000.0, RATED_TORQUE), (800.0, RATED_TORQUE), (1200.0, 0.4), (600.0, 0.5), (1390.0, 0.5))  # rpm, N·m
LOAD_ON, LOAD_OFF, LOAD_STOP = 4.0, 8.0, 12.0                                      # s
START_CASES = ((600.0, 0.5), (1000.0, RATED_TORQUE))                               # rpm, N·m from t = 0
START_STOP = 8.0                                                                    # s
STAIRCASE = ((0.0, 900.0), (3.0, 1200.0), (6.0, 500.0), (9.0, 1100.0), (12.0, 800.0), (15.0, 1350.0))  # (s, rpm)
STAIR_STOP = 18.0                                                                   # s
SETTLE = 1.5                         # s after a staircase step from which its error counts
NOISE_SEEDS = (2101, 2102, 2103)     # the tachometer's; the tests' are control.SEED + 0 ... 5

Scores = Dict[str, float]


def load_test(speed: float, torque: float) -> MotorTest:
    """The speed held from t = 0, `torque` (N·m) from LOAD_ON to LOAD_OFF."""
    return MotorTest(f"L{speed:.0f}", f"{speed:g} rpm, load {torque:g} N·m from {LOAD_ON:g} to {LOAD_OFF:g} s",
                     LOAD_STOP, (0.0,), (speed,), False, 0.0, ((0.0, 0.0), (LOAD_ON, torque), (LOAD_OFF, 0.0)))


def start_test(speed: float, torque: float) -> MotorTest:
    """From rest to `speed` held, `torque` (N·m) on from t = 0."""
    return MotorTest(f"T{speed:.0f}", f"{speed:g} rpm from rest against {torque:g} N·m", START_STOP, (0.0,), (speed,),
                     False, 0.0, ((0.0, torque),))


def staircase_test() -> MotorTest:
    return MotorTest("S", "setpoint staircase " + " / ".join(f"{v:g}" for _, v in STAIRCASE) + " rpm", STAIR_STOP,
                     tuple(t for t, _ in STAIRCASE), tuple(v for _, v in STAIRCASE), False, 0.0)


def score_load(r: np.ndarray, speed: float) -> Scores:
    """Recovery inside ±LOAD_BAND % after the step and after the removal (s; nan: never), and the mean |error|
    (%) over the last second under the load, on the true speed."""
    t, e = np.asarray(r["time"]), 100.0 * (np.asarray(r["motor.speed"]) - speed) / speed
    under = (t >= LOAD_OFF - 1.0) & (t < LOAD_OFF)
    return {"recovery_s": settling_after(t, e, LOAD_ON, LOAD_OFF, LOAD_BAND),
            "recovery_off_s": settling_after(t, e, LOAD_OFF, LOAD_STOP + 1.0, LOAD_BAND),
            "error_under_load": float(np.mean(np.abs(e[under])))}


def score_start(r: np.ndarray, speed: float) -> Scores:
    """The lowest true speed (rpm; below 0: turned backwards), the overshoot (%, 0 if none) and the time from which
    the speed stays inside ±LOAD_BAND % (s; nan: never)."""
    t, y = np.asarray(r["time"]), np.asarray(r["motor.speed"])
    e = 100.0 * (y - speed) / speed
    return {"lowest_rpm": float(np.min(y)), "overshoot": float(max(0.0, np.max(e))),
            "settle_s": settling_after(t, e, 0.0, START_STOP + 1.0, LOAD_BAND)}


def score_staircase(r: np.ndarray, test: MotorTest, lead: float) -> List[float]:
    """Per step after the first: the largest |error| (%) from SETTLE s after it to `lead` s before the next step.
    lead = d T_s, the inverse's preview: the controller starts on a step d samples before it, and R2–R4's bands
    leave that out too (control.score, metrics.band)."""
    t, y = np.asarray(r["time"]), np.asarray(r["motor.speed"])
    ref = reference_at(test, t)
    ends = [v - lead for v in test.times[2:]] + [test.stop]
    out = []
    for start, end in zip(test.times[1:], ends):
        k = (t >= start + SETTLE) & (t < end)
        out.append(float(np.max(np.abs(100.0 * (y[k] - ref[k]) / ref[k]))) if k.any() else float("nan"))
    return out


def run_seed(src: Path, out: Path, variants: Sequence[str] = ("NARX_MPC", "NARX_G"),
             noise_seeds: Sequence[int] = NOISE_SEEDS, settings: Optional[Mapping[str, float]] = None) -> Dict[str, dict]:
    """Every scenario with every variant (its start values, `settings` over them) and tachometer noise seed on the
    nets in src (inverse.onnx, forward.onnx, tuning.json), NARX_Inverse built under out: {variant: {"loads":
    [[Scores per noise seed] per LOAD_CASES], "starts": [[Scores per noise seed] per START_CASES], "staircase":
    [errors of every noise seed's run]}}."""
    from ...ssp import save_ssp
    from .control import motor_fmus
    from .seeds import build_copied_controller

    fmu = build_copied_controller(src, out)
    settings = dict(settings or {})
    check_settings(fmu, settings)
    d, tuning, fmus = inverse_horizon(out / "inverse.onnx"), load_tuning(src / "tuning.json"), motor_fmus(fmu)

    def run(test: MotorTest, variant: str, noise_seed: int) -> np.ndarray:
        sd = motor_system(test.name, variant, d, tuning, definition=test, start_values={**VARIANTS[variant], **settings},
                          noise_seed=noise_seed)
        return run_motor_test(save_ssp(sd, out / f"{test.name}_{variant}_{noise_seed}.ssp", resources=fmus))

    stairs = staircase_test()
    return {v: {"loads": [[score_load(run(load_test(s, q), v, n), s) for n in noise_seeds] for s, q in LOAD_CASES],
                "starts": [[score_start(run(start_test(s, q), v, n), s) for n in noise_seeds] for s, q in START_CASES],
                "staircase": [e for n in noise_seeds for e in score_staircase(run(stairs, v, n), stairs, d * SAMPLE)]}
            for v in variants}


def _nan_as_inf(values: Iterable[float]) -> List[float]:
    """A nan (never recovered) counted as infinite."""
    return [np.inf if np.isnan(v) else v for v in values]


def report(results: Dict[int, Dict[str, dict]], title: str, noise_seeds: Sequence[int] = NOISE_SEEDS) -> str:
    """Markdown: per variant and load case the recoveries and the mean error under the load over every seed and
    noise seed (median and worst; a never-recovered run counts as infinite), the staircase's largest error; then
    per seed whether every run recovered within 1 s."""
    variants = list(next(iter(results.values())))
    lines = [f"# {title}", "", f"Load steps from {LOAD_ON:g} to {LOAD_OFF:g} s; the staircase "
             + ", ".join(f"{v:g} rpm at {t:g} s" for t, v in STAIRCASE) + f", its error from {SETTLE:g} s after each "
             f"step. Every run with the tachometer noise seeds {', '.join(map(str, noise_seeds))}; median and worst "
             f"over {len(results)} identification seeds × {len(noise_seeds)} noise seeds (experiments/motor/offtest.py).", ""]
    for v in variants:
        lines += [f"## {v}", "", "| scenario | recovery after the step, median / worst | after the removal, median / worst "
                  "| mean error under the load, median / worst |", "|---|---|---|---|"]
        for c, (speed, torque) in enumerate(LOAD_CASES):
            runs = [x for res in results.values() for x in res[v]["loads"][c]]
            cols = []
            for key in ("recovery_s", "recovery_off_s", "error_under_load"):
                vals = _nan_as_inf(x[key] for x in runs)
                unit = " %" if key == "error_under_load" else " s"
                cols.append(f"{np.median(vals):.2f}{unit} / {max(vals):.2f}{unit}")
            lines.append(f"| {speed:g} rpm, {torque:g} N·m | " + " | ".join(cols) + " |")
        lines += ["", "| start from rest against the load | lowest speed, median / worst | overshoot, median / worst "
                  f"| inside ±{LOAD_BAND:g} % after, median / worst |", "|---|---|---|---|"]
        for c, (speed, torque) in enumerate(START_CASES):
            runs = [x for res in results.values() for x in res[v]["starts"][c]]
            low = [x["lowest_rpm"] for x in runs]
            over = [x["overshoot"] for x in runs]
            settle = _nan_as_inf(x["settle_s"] for x in runs)
            lines.append(f"| {speed:g} rpm, {torque:g} N·m | {np.median(low):.0f} / {min(low):.0f} rpm | "
                         f"{np.median(over):.1f} / {max(over):.1f} % | {np.median(settle):.2f} / {max(settle):.2f} s |")
        stair = _nan_as_inf(x for res in results.values() for x in res[v]["staircase"])
        ok = [seed for seed, res in sorted(results.items())
              if max(_nan_as_inf(x[key] for case in res[v]["loads"] for x in case for key in ("recovery_s", "recovery_off_s"))) <= 1.0]
        lines += ["", f"Staircase, the largest error after each step: median {np.median(stair):.2f} %, worst "
                  f"{max(stair):.2f} %. Seeds whose every load run is back inside ±{LOAD_BAND:g} % within 1 s of the "
                  f"step and of the removal: {len(ok)}/{len(results)}" + (f" ({', '.join(map(str, ok))})." if ok else "."),
                  ""]
    return "\n".join(lines)


def main(argv: Optional[List[str]] = None) -> None:
    import argparse

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_seed_arguments(p, "a parameter of NARX_Inverse over every variant's start values (repeatable)")
    p.add_argument("--variants", nargs="+", default=["NARX_MPC", "NARX_G"], choices=sorted(VARIANTS))
    p.add_argument("--noise-seeds", type=int, nargs="+", default=list(NOISE_SEEDS))
    a = p.parse_args(argv)
    settings = seed_settings(p, a)
    try:
        results = {s: run_seed(a.seeds_dir / str(s), a.out / str(s), a.variants, a.noise_seeds, settings) for s in a.seeds}
    except ValueError as exc:
        p.error(str(exc))
    title = f"Off the motor tests, nets of {a.seeds_dir}" + "".join(f", {k} {v:g}" for k, v in settings.items())
    text = report(results, title, a.noise_seeds)
    print(text)
    (a.out / "report.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
