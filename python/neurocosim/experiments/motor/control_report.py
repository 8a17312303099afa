"""docs/motor/control.md, written by `neurocosim reproduce motor [--seeds N]`: tests R1–R5 of the
committed nets beside [S3]'s results, the drive's physical limits behind them, and — with seeds —
the same for every identification seed, with the counts the pipeline is judged by."""
from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from ...fmubuild.narx_fmu import (CORRECTION_NODES, CORRECTION_SHARE, GOVERNOR_ACCEL, GOVERNOR_RATE, MPC_BLOCK,
                                  MPC_GOVERNOR_RATE,
                                  MPC_BLOCKS, MPC_FILTER, MPC_HORIZON, MPC_ITERATIONS, MPC_MOVE_SCALE,
                                  MPC_BIAS_JUMP, MPC_FALLBACK_HORIZONS, MPC_GAIN_FLOOR, MPC_OBSERVER_GAIN,
                                  MPC_TAU_BIAS_SLOW, MPC_TAU_CORRECTION, TAU_CORRECTION_HORIZONS, full_scale_gain)
from ...plants.motor import PAPER_LOAD_TORQUE, RATED_TORQUE
from ...resources import shown
from .control import (HIGH, LOW, PUBLISHED, SAMPLE, TESTS, TUNING_FILE, VARIANTS, Results, Runs,
                            reference_at)
from .identification import FORWARD_ENSEMBLE, NOISE_RPM, U_RANGE, Y_RANGE
from .settings import regressor_text
from .limits import U_MAX, U_MIN, DriveLimits
from .metrics import LOAD_BAND, SETTLED_BAND, SETTLING_BAND

R1_ERROR, R1_OVERSHOOT = 0.29, 13.0          # [S3]: 0.2878 %, < 13 %
R5_WITHIN = 1.0                              # s: the "back within ±1 % within 1 s"
LABEL = {"NARX": "[S3] direct inverse", "NARX_PID": "+ PID ([S2] structure 2, Ziegler–Nichols)",
         "NARX_I": "+ integral correction (ours, beyond the sources)",
         "NARX_G": "+ reference governor and scheduled integral correction (ours, beyond the sources; the FMU's defaults)",
         "NARX_MPC": "predictive control with the forward net behind the reference governor (ours, beyond the "
                     "sources; the study's first: the narrowest bands over the seeds)"}
# the variants' order in the per-seed sections: ours first
SEED_ORDER = ("NARX_MPC", "NARX_G", "NARX_I", "NARX", "NARX_PID")


def r1_met(m: Dict[str, float]) -> bool:
    return m["steady_state_error"] <= R1_ERROR and m["overshoot"] < R1_OVERSHOOT


def band_met(test: str, m: Dict[str, float]) -> bool:
    lo, hi = PUBLISHED[test]
    return bool(m["band_min"] >= lo and m["band_max"] <= hi)       # False for a band that never settled


def r5_met(m: Dict[str, float]) -> bool:
    return all(math.isfinite(m[k]) and m[k] <= R5_WITHIN for k in ("recovery_s", "recovery_off_s"))


def _s(v: float) -> str:
    return "never" if not math.isfinite(v) else f"{v:.2f} s"


def _band(m: Dict[str, float]) -> str:
    if not math.isfinite(m["band_min"]):
        return "never settled"
    return f"{m['band_min']:+.2f} … {m['band_max']:+.2f} %"


def _after(v: float) -> str:
    return "away from jumps" if not math.isfinite(v) else f"{v:.2f} s after a jump"


def governed_duration(run: np.ndarray, t_after: float, target: float) -> float:
    """How long (s) the governed reference of a run (controller.refGoverned) takes from leaving its
    value at t_after to reaching target."""
    t, rg = np.asarray(run["time"]), np.asarray(run["controller.refGoverned"])
    k0 = int(np.flatnonzero(t >= t_after)[0])
    moving = np.flatnonzero(rg[k0:] != rg[k0])
    if not moving.size:
        return float("nan")
    start = k0 + int(moving[0]) - 1
    there = np.flatnonzero(rg[start:] == target)
    return float(t[start + int(there[0])] - t[start]) if there.size else float("inf")


def _at_limits(runs: Optional[Runs], variant: str) -> str:
    """Samples of R2 after its first period with the command at 0 or 10 V."""
    if not runs:
        return "?"
    r = runs[("R2", variant)]
    t, u = np.asarray(r["time"]), np.asarray(r["controller.u"])
    late = t >= TESTS["R2"].period
    return str(int(np.sum(late & ((u >= U_MAX) | (u <= U_MIN)))))


def findings(results: Results, limits: DriveLimits, clean: Optional[Results] = None,
             runs: Optional[Runs] = None, forward: Optional[Path] = None) -> List[str]:
    """What sets the bands, in the measured numbers of the committed nets."""
    d2, i2, g2 = results[("R2", "NARX")], results[("R2", "NARX_I")], results[("R2", "NARX_G")]
    r5d, r5i = results[("R5", "NARX")], results[("R5", "NARX_I")]
    lines = [
        "## What sets the numbers", "",
        f"* The Table 2 bands are set by the second after each jump, not by the steady state. After a "
        f"{LOW:g} → {HIGH:g} rpm jump the direct inverse holds the command at 10 V and lets go too late: the speed "
        f"passes the reference and the band's maximum, {d2['band_max']:+.2f} %, lies "
        f"{_after(d2['band_max_after_s'])}; the downward jump leaves {d2['band_min']:+.2f} % "
        f"{_after(d2['band_min_after_s'])}. The net answers 'which held command reaches r(t+d) in d samples' and "
        "does not know the limit it has been held at (its past-command input is the applied, clamped command "
        "already: narx_inverse.c); the drive itself could be inside ±0.3 % "
        f"{limits.up['0.3 %']:.2f} s after the jump without passing the reference (above). This is the "
        "controller's, not a physical limit.",
        f"* The integral correction alone does not shorten that transient: it integrates the transient's errors "
        f"that lie inside its ±{100 * CORRECTION_SHARE:g} % range and returns them later with the other sign, and "
        f"carries the correction of one speed to the other, so its bands are wider — R2 {_band(i2)} (min "
        f"{_after(i2['band_min_after_s'])}, max {_after(i2['band_max_after_s'])}). What it buys is the static "
        f"accuracy whatever the fit — R1 {results[('R1', 'NARX_I')]['steady_state_error']:.3f} % — and the load: "
        f"under the rated load the direct inverse dips {r5d['load_dip']:+.2f} % and stays "
        f"{r5d['load_offset']:+.2f} % off (inside ±1 %: {_s(r5d['recovery_s'])}), the correction brings it back "
        f"inside {_s(r5i['recovery_s'])} after the step ({limits.load_on['1 %']:.2f} s at best, the command at "
        f"its limit) and {_s(r5i['recovery_off_s'])} after the removal.",
        f"* NARX_G gives the net a trajectory instead of the jump: rate ≤ {GOVERNOR_RATE:g} rpm/s (half the "
        f"breakdown acceleration T_b / J), acceleration ≤ {GOVERNOR_ACCEL:g} rpm/s², so a {HIGH - LOW:g}-rpm jump "
        f"takes {governed_duration(runs[('R2', 'NARX_G')], 3.5, HIGH) if runs else float('nan'):.2f} s (R2's "
        f"governed reference) and the command stays off its limits (samples of R2 after the first period at "
        f"0 or 10 V: NARX {_at_limits(runs, 'NARX')}, NARX_G {_at_limits(runs, 'NARX_G')}); the correction holds "
        f"while the governor limits (and 2 d samples after) and is scheduled over the speed ({CORRECTION_NODES} "
        f"nodes), so a jump does not carry one speed's correction to the other. R2 {_band(g2)} (min "
        f"{_after(g2['band_min_after_s'])}, max {_after(g2['band_max_after_s'])}), inside ±{SETTLED_BAND:g} % "
        f"after {_s(g2['settled_s'])} — narrower than the direct inverse's {_band(d2)}, but later inside: the "
        "trade of a slower trajectory. What is left after the trajectory ends is the net's own dynamic error: "
        "the command stays off its limits throughout, and the drive's speed allows more (above).",
    ]
    if ("R2", "NARX_MPC") in results:
        lines.append(mpc_finding(results, clean, runs, forward))
    if clean is not None:
        lines.append(
            "* The tachometer noise (above) is not what sets R2 and R4: with it off the bands stay outside Table 2 "
            f"(NARX_G R2 {_band(clean[('R2', 'NARX_G')])}, R4 {_band(clean[('R4', 'NARX_G')])}). R3's is: noise-free, "
            f"NARX_I's R3 band is {_band(clean[('R3', 'NARX_I')])} and NARX_G's {_band(clean[('R3', 'NARX_G')])} "
            f"(Table 2: {PUBLISHED['R3'][0]:+.2f} … {PUBLISHED['R3'][1]:+.2f} %).")
    return lines + [""]


def mpc_finding(results: Results, clean: Optional[Results], runs: Optional[Runs],
                forward: Optional[Path] = None) -> str:
    """NARX_MPC's bands, and the forward net's own prediction error along its R2 run (`forward`: the
    net the runs used, default the committed one)."""
    from .prediction import prediction_errors

    m = {t: results[(t, "NARX_MPC")] for t in ("R2", "R3", "R4")}
    g = {t: results[(t, "NARX_G")] for t in ("R2", "R3", "R4")}
    met = [t for t in m if band_met(t, m[t])]
    text = (f"* NARX_MPC: R2 {_band(m['R2'])} (min {_after(m['R2']['band_min_after_s'])}, max "
            f"{_after(m['R2']['band_max_after_s'])}), R3 {_band(m['R3'])}, R4 {_band(m['R4'])} (NARX_G: "
            f"{_band(g['R2'])}, {_band(g['R3'])}, {_band(g['R4'])})")
    if clean is not None:
        c = {t: clean[(t, "NARX_MPC")] for t in m}
        text += f"; noise-free {_band(c['R2'])}, {_band(c['R3'])}, {_band(c['R4'])}"
    if forward is not None:
        from ...nn import load_onnx

        method = load_onnx(forward)[1].get("method", "levenberg-marquardt")
        text += "; the forward net: " + (method if "rollouts" in method else f"the one-step fit ({method})")
    text += (f"; inside Table 2: {', '.join(met) if met else 'none'}. Samples of R2 after the first period with "
             f"the command at 0 or 10 V: {_at_limits(runs, 'NARX_MPC')}.")
    if not math.isfinite(m["R2"]["settled_s"]):
        text += (f" At least one of R2's jumps never came inside ±{SETTLED_BAND:g} %: by the band's rule its "
                 "samples count after the longest transient of the jumps that do")
        c2 = clean[("R2", "NARX_MPC")] if clean is not None else None
        text += (f" (noise-free every jump does, after {_s(c2['settled_s'])} at the latest: the tachometer noise "
                 "fed back moves the true speed)." if c2 is not None and math.isfinite(c2["settled_s"]) else ".")
    if runs:
        late = TESTS["R2"].period
        pe = prediction_errors(runs[("R2", "NARX_MPC")], MPC_BLOCK, late, **({"forward": forward} if forward else {}))
        width = (PUBLISHED["R2"][1] - PUBLISHED["R2"][0]) / 100.0 * HIGH
        text += (f" What is left is the forward net's own error, which the controller cannot know: along this R2 "
                 f"run its one-step error is {pe['one_step_rms']:.1f} rpm rms ({100 * pe['one_step_rms'] / HIGH:.2f} % "
                 f"of {HIGH:g} rpm), and its {MPC_BLOCK}-sample prediction (the first move block), the one-step error "
                 f"as the bias, is off by up to {pe['max']:.1f} rpm ({100 * pe['max'] / HIGH:.2f} %; rms "
                 f"{pe['rms']:.1f} rpm) after the first period (experiments/motor/prediction.py) — against Table 2's "
                 f"whole R2 band of {width:.1f} rpm at {HIGH:g} rpm. The feedback through the measured speed removes "
                 "the static part, not the dynamic one. The forward net refitted for multi-step prediction "
                 "(`--multistep-forward`, docs/motor/forward-refinement.md) narrows R2 and R4 over the seeds but "
                 "costs R5: NARX_MPC's bias, inside the recursion, carries the tachometer noise amplified by the "
                 "refined net's slower dynamics.")
    return text


def noise_lines(results: Results, clean: Results) -> List[str]:
    """The bands with and without the tachometer noise, every variant."""
    rows = ["## What the tachometer noise costs (the committed nets, the same runs with the noise off)", "",
            f"σ = {NOISE_RPM:g} rpm = 0.3 % of 1500 rpm is this project's default for the tachometer ([S3] gives "
            "no noise level; its tachometer is the real one on the rig's shaft): "
            f"{100 * NOISE_RPM / HIGH:.2f} % of {HIGH:g} rpm, {100 * NOISE_RPM / LOW:.2f} % of {LOW:g} rpm. Every "
            "variant feeds the measured speed back; the errors are on the true speed.", "",
            "| test | variant | with noise | noise-free | noise-free verdict |", "|---|---|---|---|---|"]
    for test in ("R2", "R3", "R4"):
        for variant in VARIANTS:
            m, c = results[(test, variant)], clean[(test, variant)]
            rows.append(f"| {test} | {variant} | {_band(m)} | {_band(c)} | {'met' if band_met(test, c) else 'not met'} |")
    r1 = ", ".join(f"{v} {clean[('R1', v)]['steady_state_error']:.3f} %" for v in VARIANTS)
    return rows + ["", f"R1 noise-free (mean |error| over the last 2 s): {r1}.", ""]


def _band_verdict(test: str, m: Dict[str, float], clean: Optional[Results], variant: str) -> str:
    if band_met(test, m):
        return "met"
    if clean is None:
        return "not met"
    c = clean[(test, variant)]
    return f"not met; noise-free {_band(c)} ({'met: the noise' if band_met(test, c) else 'not met'})"


def main_table(results: Results, clean: Optional[Results] = None) -> List[str]:
    lines = ["| test | variant | ours | published | verdict |", "|---|---|---|---|---|"]
    for (test, variant), m in results.items():
        name = f"{test} {TESTS[test].description}"
        if test == "R1":
            lines.append(f"| {name} | {variant} | steady-state error {m['steady_state_error']:.3f} %, overshoot "
                         f"{m['overshoot']:.2f} %, settling (±2 %) {_s(m['settling_s'])} | 0.2878 %, < 13 % | "
                         f"{'met' if r1_met(m) else 'not met'} |")
        elif test in PUBLISHED:
            lo, hi = PUBLISHED[test]
            settle = (f", inside ±2 % after {_s(m['settling_s'])}, inside ±{SETTLED_BAND:g} % after "
                      f"{_s(m['settled_s'])}" if "settling_s" in m else "")
            where = (f" (min {_after(m['band_min_after_s'])}, max {_after(m['band_max_after_s'])})"
                     if math.isfinite(m["band_min"]) and "settling_s" in m else "")
            lines.append(f"| {name} | {variant} | {_band(m)}{where}{settle} | {lo:+.2f} … {hi:+.2f} % | "
                         f"{_band_verdict(test, m, clean, variant)} |")
        else:
            lines.append(f"| {name} | {variant} | dip {m['load_dip']:+.2f} %, {m['load_offset']:+.2f} % in the last second "
                         f"under load, inside ±1 % {_s(m['recovery_s'])} after "
                         f"the step and {_s(m['recovery_off_s'])} after the removal, final error "
                         f"{m['steady_state_error']:+.3f} % | \"recovered in a short time\" | "
                         f"{'within 1 s' if r5_met(m) else 'not within 1 s'} |")
    return lines


def limits_lines(limits: DriveLimits, results: Results) -> List[str]:
    """The drive's own speed of response, measured on the plant FMU (experiments.motor.limits)."""
    headroom = 100 * (10.0 - limits.u_steady_high) / limits.u_steady_high
    floor = {v: results[("R1", v)] for v in VARIANTS}
    return [
        "## What the drive allows (measured on InductionMotorDrive, experiments/motor/limits.py)", "",
        f"* Nameplate and model: rotor + coupling J = {limits.inertia:g} kg·m², inverter frequency response "
        f"τ = {limits.tau_inverter:g} s, command limit 10 V = 50 Hz, breakdown torque {limits.breakdown_torque:.2f} N·m "
        f"at 50 Hz. {HIGH:g} rpm needs {limits.u_steady_high:.2f} V held without load: {headroom:.1f} % of "
        f"headroom to the limit; {LOW:g} rpm needs {limits.u_steady_low:.2f} V.",
        f"* No torque the machine has can take the rotor from {LOW:g} to {HIGH:g} rpm in less than J Δω / T_b = "
        f"{limits.acceleration_bound_s:.2f} s. The fastest command (limit, then the new steady value, switched at "
        f"the best sample) settles a {LOW:g} → {HIGH:g} rpm step inside ±2 % after {limits.up['2 %']:.2f} s and "
        f"inside ±0.3 % after {limits.up['0.3 %']:.2f} s; {HIGH:g} → {LOW:g} rpm: {limits.down['2 %']:.2f} s and "
        f"{limits.down['0.3 %']:.2f} s. A 2-s half period of R2 leaves at least "
        f"{2.0 - max(limits.up['0.3 %'], limits.down['0.3 %']):.2f} s of settled operation: the drive's speed does "
        "not rule the Table 2 bands out; the settling times above and below are the controllers' (they start "
        "on a jump d samples early, so theirs can be shorter by up to d T_s).",
        f"* Rated load at {HIGH:g} rpm needs {limits.u_steady_high_loaded:.2f} V — the command limit itself (at "
        f"10 V and {RATED_TORQUE:.3f} N·m the drive runs at {limits.speed_at_limit_loaded:.1f} rpm: the nameplate's "
        "rated point). R5 therefore recovers at the limit: even the command stepping to 10 V at the instant of the "
        f"load step returns inside ±1 % only after {limits.load_on['1 %']:.2f} s (removal: "
        f"{limits.load_off['1 %']:.2f} s). [S3]'s {PAPER_LOAD_TORQUE:g} N·m is beyond the breakdown torque "
        "and would stall this 0.1-kW machine (plants/motor.py).",
        f"* Noise floor: the tachometer's σ = {NOISE_RPM:g} rpm (0.3 % of 1500 rpm, our default: [S3] gives none) is "
        f"{100 * NOISE_RPM / HIGH:.2f} % of {HIGH:g} rpm and "
        f"{100 * NOISE_RPM / LOW:.2f} % of {LOW:g} rpm; every variant feeds it back. R1's mean |error| over its last "
        "2 s, the floor it leaves on the true speed: "
        + ", ".join(f"{v} {m['steady_state_error']:.3f} %" for v, m in floor.items()) + ".",
    ]


def _excess(run, variant: str) -> float:
    from .seeds import band_excess

    return band_excess(run, variant)


def seed_lines(per_seed: Sequence, variant: str) -> List[str]:
    """The per-seed table of one variant and its counts."""
    from .seeds import median_seed

    rows = ["| seed | d | R1 error | R1 overshoot | R2 band | R3 band | R4 band | R2 inside ±2 % / "
            f"±{SETTLED_BAND:g} % after | R5 dip | R5 inside ±1 % after step / removal |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for run in per_seed:
        m = {t: run.results[(t, variant)] for t in TESTS}
        rows.append(f"| {run.seed} | {run.horizon} | {m['R1']['steady_state_error']:.3f} % | "
                    f"{m['R1']['overshoot']:.2f} % | {_band(m['R2'])} | {_band(m['R3'])} | {_band(m['R4'])} | "
                    f"{_s(m['R2']['settling_s'])} / {_s(m['R2']['settled_s'])} | {m['R5']['load_dip']:+.2f} % | "
                    f"{_s(m['R5']['recovery_s'])} / "
                    f"{_s(m['R5']['recovery_off_s'])} |")
    r1 = [run.results[("R1", variant)] for run in per_seed]
    n_r1 = sum(r1_met(m) for m in r1)
    n_r5 = sum(r5_met(run.results[("R5", variant)]) for run in per_seed)
    med = median_seed(per_seed, variant)
    bands = ", ".join(f"{t} {_band(med.results[(t, variant)])} ({'met' if band_met(t, med.results[(t, variant)]) else 'not met'})"
                      for t in ("R2", "R3", "R4"))
    errors = np.array([m["steady_state_error"] for m in r1])
    return [f"### {variant}: {LABEL[variant]}", "", *rows, "",
            f"* R1 met (error ≤ {R1_ERROR} %, overshoot < {R1_OVERSHOOT:g} %) by {n_r1} of {len(per_seed)} seeds; "
            f"R1 error median {np.median(errors):.3f} % (range {errors.min():.3f} … {errors.max():.3f} %).",
            f"* R5 back inside ±{LOAD_BAND:g} % within {R5_WITHIN:g} s of the load step and of its removal: "
            f"{n_r5} of {len(per_seed)} seeds.",
            f"* Median seed by the worst band excursion beyond Table 2 ({med.seed}, excursion "
            f"{_excess(med, variant):.2f} points): {bands}.", *_fallback_line(per_seed, variant), ""]


def _fallback_line(per_seed: Sequence, variant: str) -> List[str]:
    """Per seed, the samples of R1–R5 whose command came from the sensitivity check (predictive variants)."""
    counts = {run.seed: [run.results[(t, variant)]["fallback_samples"] for t in TESTS] for run in per_seed}
    if not any(sum(c) for c in counts.values()):
        return []
    return ["* Samples whose command came from the sensitivity check, R1 / R2 / R3 / R4 / R5: " + "; ".join(
        f"{seed} {' / '.join(f'{v:.0f}' for v in c)}" for seed, c in counts.items()) + "."]


def figure(runs: Runs, path: Path) -> Path:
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


def write_control_report(results: Results, runs: Runs, horizon: int, tuning: Dict[str, float], limits: DriveLimits,
                         per_seed: Optional[Sequence], out_dir: Path, docs_dir: Optional[Path],
                         echo: Callable[[str], None] = print, tuning_file: Path = TUNING_FILE,
                         nets: str = "The committed nets (fmus/models/InductionMotorDrive)",
                         clean: Optional[Results] = None, forward: Optional[Path] = None) -> Path:
    """report.md (and the figure) into out_dir, and docs_dir/control.md (None: not); `nets` heads the main table."""
    command = "neurocosim reproduce motor" + (f" --seeds {len(per_seed)}" if per_seed else "")
    lines = [f"# Motor tests R1–R5 (generated by `{command}`)", "",
             "Errors in % of the reference, on the true speed (the tachometer noise is the measurement, not the "
             "error). R1: mean |error| over the last 2 s and the overshoot. R2–R4, Table 2's steady-state error "
             "band: min and max of the error after the first period and after the transient of every jump of the "
             "reference, which runs from the instant the controller starts on the jump (d samples early: the net's "
             f"preview) to the first sample inside ±{SETTLED_BAND:g} % ([S3]'s own steady-state accuracy, R1); every "
             "sample after it counts, an overshoot still to come included. Entering ±2 % would not do: on a rising "
             "response the first sample inside lies between −2 % and 0, so the band would hold that edge. The "
             f"settling times are given apart: the first entries into ±{SETTLING_BAND:g} % and into "
             f"±{SETTLED_BAND:g} % after the jump (the largest over the jumps). R5: the largest dip, and the times "
             f"after which the speed stays inside ±{LOAD_BAND:g} % after the load step and after its removal "
             "(experiments/motor/metrics.py).", "",
             f"Variants of NARX_Inverse, all around the same net (horizon d = {horizon} samples of {SAMPLE * 1e3:g} ms): "
             "NARX — [S3]'s direct inverse; NARX_PID — with the parallel PID of [S2] (structure 2), Ziegler–Nichols "
             f"Kp {tuning['Kp']:.3g} V/rpm, Ti {tuning['Ti']:.3g} s, Td {tuning['Td']:.3g} s "
             f"({shown(tuning_file)}); NARX_I — beyond the sources: the integral of the error "
             f"r(t) − y(t) added to the net's reference input, time constant {TAU_CORRECTION_HORIZONS:g} d T_s = "
             f"{TAU_CORRECTION_HORIZONS * horizon * SAMPLE:.2f} s, bounded and integrated only inside "
             f"±{100 * CORRECTION_SHARE:g} % of the net's reference range, no integration into a saturated command "
             "(fmus/controller/narx_inverse.c); NARX_G — beyond the sources, NARX_Inverse's defaults: NARX_I with "
             f"a reference governor (the reference input rate limited to {GOVERNOR_RATE:g} rpm/s and acceleration "
             f"limited to {GOVERNOR_ACCEL:g} rpm/s², the integrators held while it limits and 2 d samples after) and "
             f"the correction scheduled over the speed ({CORRECTION_NODES} nodes over the net's reference range); "
             "NARX_MPC — beyond the sources, NARX_Inverse's `predictive` mode behind the same governor (its rate "
             f"{MPC_GOVERNOR_RATE:g} rpm/s): the forward "
             f"net ({regressor_text(FORWARD_ENSEMBLE['lags'])}; the mean of the {FORWARD_ENSEMBLE['members']} best of "
             f"{FORWARD_ENSEMBLE['restarts']} LM fits, identification.md) predicts the speed over {MPC_HORIZON} samples "
             f"({MPC_HORIZON * SAMPLE:.2f} s) for {MPC_BLOCKS} held commands (move blocks of {MPC_BLOCK} samples, the "
             "last to the horizon's end), and the commands that minimise the squared error to the governed "
             f"reference plus the moves weighted by 1 / ({MPC_MOVE_SCALE:g} V/rpm)² are found by projected "
             f"Gauss–Newton ({MPC_ITERATIONS} iterations, inside 0 … 10 V), the first applied; the prediction starts "
             f"from the measured speeds (observer gain {MPC_OBSERVER_GAIN:g}) with the one-step error of the "
             f"forward net, filtered, as its bias — so the forward net's static error does not remain; the filter "
             f"ages (its time constant grows from {MPC_FILTER:g} s by one sampling time per sample up to "
             f"{MPC_TAU_BIAS_SLOW:g} s, averaging the tachometer noise of a steady state) and starts again from a "
             f"{MPC_FILTER:g}-s filter of the same error when the two part by more than {MPC_BIAS_JUMP:g} rpm (a "
             "load step, taken up as fast as before; the correction below holds while the filter is young) — "
             "and NARX_G's scheduled integral correction, slowed to "
             f"{MPC_TAU_CORRECTION:g} s, added to the whole trajectory: it takes out what the command limit leaves "
             "(under the rated load the command sits at 10 V, and the tachometer noise clipped there has a biased "
             "mean); the inverse net gives a starting guess only. Its sensitivity check: where the forward net's mean "
             "answer over the horizon to a raised command, at the chosen commands or at the last one held, is below "
             f"{MPC_GAIN_FLOOR:g} × {full_scale_gain(Y_RANGE, U_RANGE):g} rpm/V (the full-scale gain, {Y_RANGE[1]:g} rpm / "
             f"{U_RANGE[1]:g} V), the net is off its data (a loaded "
             "state the no-load identification never saw) and the command moves by an integral step on the full-scale "
             f"gain instead (time constant {MPC_FALLBACK_HORIZONS:g} d T_s); samples where it did, in the runs below: "
             + ", ".join(f"{t} {results[(t, 'NARX_MPC')]['fallback_samples']:.0f}" for t in TESTS
                         if (t, "NARX_MPC") in results)
             + ". The verdicts of the bands give the same run without the tachometer noise beside them.", "",
             f"## {nets}", "", *main_table(results, clean), "",
             *limits_lines(limits, results), "", *(noise_lines(results, clean) if clean is not None else []),
             *findings(results, limits, clean, runs, forward)]
    if per_seed:
        lines += ["## Over identification seeds", "",
                  f"{len(per_seed)} seeds ({', '.join(str(r.seed) for r in per_seed)}), each with its own excitation, "
                  "noise and LM starts (identification_seeds.md), its own NARX_Inverse build and Ziegler–Nichols "
                  "tuning (experiments/motor/seeds.py; results/motor/seeds/<seed>/).", ""]
        for variant in SEED_ORDER:
            lines += seed_lines(per_seed, variant)
    for line in lines:
        echo(line)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    fig = figure(runs, out_dir / "motor_tests.png")
    if docs_dir is None:
        return out_dir / "report.md"
    docs_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy(fig, docs_dir / fig.name)
    path = docs_dir / "control.md"
    path.write_text("\n".join(lines + ["", f"![motor tests]({fig.name})"]) + "\n")
    echo(f"report: {path}")
    return path
