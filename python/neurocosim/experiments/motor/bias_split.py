"""NARX_MPC's bias split over the identification seeds (beyond the sources; docs/motor/forward-refinement.md):
tests R1–R5 with NARX_MPC alone for values of NARX_Inverse's `tauBiasRecursion` (0: the whole filtered
one-step error inside the prediction's recursion, the default; > 0: that part filtered further inside it,
the rest an output offset), with every seed's own nets and NARX_Inverse build — the runs of
`reproduce motor --seeds N --reuse-nets` (experiments.motor.seeds) for this one variant.

    python3 -m neurocosim.experiments.motor.bias_split --seeds-dir results/motor/seeds --tau 0 0.1 0.3 --out /tmp/split
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from .control import PUBLISHED, VARIANTS, inverse_horizon, load_tuning, run_tests
from .seeds import build_copied_controller, metrics_excess

SeedResults = Dict[int, Dict[str, Dict[str, float]]]      # seed -> test -> metrics


def run_split(seeds_dir: Path, seeds: Sequence[int], tau: float, out: Path) -> SeedResults:
    """NARX_MPC with tauBiasRecursion = tau (s) on every seed's nets in seeds_dir/<seed> (inverse.onnx,
    forward.onnx, tuning.json), built and run under out/<seed>."""
    if not tau >= 0.0:
        raise ValueError(f"tauBiasRecursion is a time constant >= 0 s, got {tau}")
    variant = {**VARIANTS["NARX_MPC"], "tauBiasRecursion": tau}
    results: SeedResults = {}
    for seed in seeds:
        src, folder = seeds_dir / str(seed), out / str(seed)
        fmu = build_copied_controller(src, folder)
        _, res = run_tests(folder / f"ssp_tau{tau:g}", inverse_horizon(folder / "inverse.onnx"), fmu,
                           load_tuning(src / "tuning.json"), variants={"NARX_MPC": variant})
        results[seed] = {test: m for (test, _), m in res.items()}
    return results


def excess(r: Dict[str, Dict[str, float]]) -> float:
    """The worst excursion of R2–R4 beyond Table 2 (points; seeds.band_excess for one seed's metrics)."""
    return metrics_excess({t: r[t] for t in ("R2", "R3", "R4")})


def r1_met(r: Dict[str, Dict[str, float]]) -> bool:
    pub = PUBLISHED["R1"]
    return abs(r["R1"]["steady_state_error"]) <= pub["steady_state_error"] and r["R1"]["overshoot"] < pub["overshoot_below"]


def r5_met(r: Dict[str, Dict[str, float]]) -> bool:
    return r["R5"]["recovery_s"] <= 1.0 and r["R5"]["recovery_off_s"] <= 1.0


def report(results: SeedResults, title: str) -> str:
    """Markdown: per seed R1, the bands, the excursion, R5; then the counts and the median seed."""
    lines = [f"### {title}", "", "| seed | R1 error | R2 | R3 | R4 | worst excursion | R5 after step / removal |",
             "|---|---|---|---|---|---|---|"]
    inside = {t: 0 for t in ("R2", "R3", "R4")}
    for seed, r in sorted(results.items()):
        for t in inside:
            lo, hi = PUBLISHED[t]
            inside[t] += int(lo <= r[t]["band_min"] and r[t]["band_max"] <= hi)
        bands = " | ".join(f"{r[t]['band_min']:+.2f} … {r[t]['band_max']:+.2f}" for t in inside)
        lines.append(f"| {seed} | {r['R1']['steady_state_error']:.3f} %{'' if r1_met(r) else ' (not met)'} | {bands} | "
                     f"{excess(r):.2f} | {r['R5']['recovery_s']:.2f} s / {r['R5']['recovery_off_s']:.2f} s"
                     f"{'' if r5_met(r) else ' (not within 1 s)'} |")
    ranked = sorted(results, key=lambda s: excess(results[s]))
    med = ranked[len(ranked) // 2]
    n = len(results)
    lines += ["", f"R1 met {sum(r1_met(r) for r in results.values())}/{n}, R5 within 1 s "
              f"{sum(r5_met(r) for r in results.values())}/{n}; inside Table 2: "
              + ", ".join(f"{t} {k}/{n}" for t, k in inside.items())
              + f"; median seed {med}, {excess(results[med]):.2f} points beyond Table 2; median band width "
              + ", ".join(f"{t} {np.median([r[t]['band_max'] - r[t]['band_min'] for r in results.values()]):.2f}"
                          for t in inside) + " points.", ""]
    return "\n".join(lines)


def main(argv: Optional[List[str]] = None) -> None:
    import argparse

    p = argparse.ArgumentParser(description=run_split.__doc__)
    p.add_argument("--seeds-dir", type=Path, required=True, help="folder of <seed>/{inverse,forward}.onnx, tuning.json")
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(1100, 1110)))
    p.add_argument("--tau", type=float, nargs="+", default=[0.0], help="tauBiasRecursion values (s)")
    p.add_argument("--out", type=Path, required=True, help="folder for the builds, SSPs and report.md")
    a = p.parse_args(argv)
    text = [f"# NARX_MPC's bias split, nets of {a.seeds_dir}", ""]
    for tau in a.tau:
        text.append(report(run_split(a.seeds_dir, a.seeds, tau, a.out), f"tauBiasRecursion {tau:g} s"))
        print(text[-1], flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "report.md").write_text("\n".join(text))


if __name__ == "__main__":
    main()
