"""A NARX_Inverse parameter swept over the identification seeds (beyond the sources; docs/motor/forward-refinement.md):
tests R1–R5 with one variant (NARX_MPC by default) for values of one of the FMU's parameters, the others at the
variant's start values or set with `--set NAME=VALUE`, with every seed's own nets and NARX_Inverse build — the runs of
`reproduce motor --seeds N --reuse-nets` (experiments.motor.seeds) for this one variant. Per value: every seed's
R1, bands and R5, the counts and the median seed by the repo's rule (the worst band excursion beyond Table 2).

    python3 -m neurocosim.experiments.motor.sweep --seeds-dir results/motor/seeds --param tauBiasRecursion \\
        --values 0 0.1 0.3 --out /tmp/split

A choice made on such a sweep is checked on seeds it was not made on (`--first-seed 1110` of `reproduce motor`
writes them) and off the tests (experiments.motor.offtest, which takes the same `--set`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

from .control import PUBLISHED, VARIANTS, inverse_horizon, load_tuning, run_tests
from .seeds import build_copied_controller, metrics_excess

SeedResults = Dict[int, Dict[str, Dict[str, float]]]      # seed -> test -> metrics


def parse_settings(texts: Sequence[str]) -> Dict[str, float]:
    """{NAME: value} of "NAME=VALUE" texts (a Boolean as 0/1 or true/false)."""
    out: Dict[str, float] = {}
    for text in texts:
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"a setting is NAME=VALUE, got {text!r}")
        v = value.strip().lower()
        try:
            out[name.strip()] = {"true": 1.0, "false": 0.0}[v] if v in ("true", "false") else float(v)
        except ValueError:
            raise ValueError(f"{name.strip()}: {value!r} is not a number") from None
    return out


def add_seed_arguments(p, set_help: str) -> None:
    """The arguments the seed studies share: --seeds-dir, --seeds, --set NAME=VALUE (repeatable), --out."""
    p.add_argument("--seeds-dir", type=Path, required=True, help="folder of <seed>/{inverse,forward}.onnx, tuning.json")
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(1100, 1110)))
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="NAME=VALUE", help=set_help)
    p.add_argument("--out", type=Path, required=True, help="folder for the builds, SSPs and report.md")


def seed_settings(p, a) -> Dict[str, float]:
    """The parsed --set of `add_seed_arguments`, once every seed's nets and tuning are found (else p.error)."""
    try:
        settings = parse_settings(a.settings)
    except ValueError as exc:
        p.error(str(exc))
    missing = [s for s in a.seeds if not (a.seeds_dir / str(s) / "tuning.json").exists()]
    if missing:
        p.error(f"no nets and tuning for seeds {missing} in {a.seeds_dir} (neurocosim reproduce motor --seeds N writes them)")
    return settings


def check_settings(fmu: Path, settings: Mapping[str, float]) -> None:
    """Every name a parameter of the FMU, every value a finite number inside its declared min/max: a misspelt name
    would otherwise be a start value the master refuses only after the build, a value out of range an FMU error."""
    from fmpy import read_model_description

    declared = {v.name: v for v in read_model_description(str(fmu)).modelVariables if v.causality == "parameter"}
    for name, value in settings.items():
        if name not in declared:
            raise ValueError(f"{name} is not a parameter of {fmu.name} (parameters: {', '.join(sorted(declared))})")
        var = declared[name]
        lo = float(var.min) if var.min is not None else -np.inf
        hi = float(var.max) if var.max is not None else np.inf
        if not (np.isfinite(value) and lo <= value <= hi):
            raise ValueError(f"{name} = {value:g} is outside its declared range [{lo:g}, {hi:g}]")


def build_seeds(seeds_dir: Path, seeds: Sequence[int], out: Path) -> Dict[int, Path]:
    """{seed: NARX_Inverse (FMI 2)} around each seed's nets in seeds_dir/<seed>, built once under out/<seed> for every
    value swept (`seeds.build_copied_controller`)."""
    return {seed: build_copied_controller(seeds_dir / str(seed), out / str(seed)) for seed in seeds}


def run_sweep(seeds_dir: Path, builds: Mapping[int, Path], settings: Mapping[str, float], out: Path,
              variant: str = "NARX_MPC", noise: bool = True) -> SeedResults:
    """`variant` with `settings` over its start values on every seed's build (`build_seeds` under out; the seed's
    tuning from seeds_dir/<seed>/tuning.json), the SSPs under out/<seed>."""
    values = {**VARIANTS[variant], **settings}
    tag = "_".join(f"{k}{v:g}" for k, v in settings.items()) or "defaults"
    results: SeedResults = {}
    for seed, fmu in builds.items():
        folder = out / str(seed)
        _, res = run_tests(folder / f"ssp_{tag}", inverse_horizon(folder / "inverse.onnx"), fmu,
                           load_tuning(seeds_dir / str(seed) / "tuning.json"), noise=noise, variants={variant: values})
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

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_seed_arguments(p, "another parameter of NARX_Inverse, for every value (repeatable)")
    p.add_argument("--variant", default="NARX_MPC", choices=sorted(VARIANTS))
    p.add_argument("--param", help="the NARX_Inverse parameter swept (without it: one run of the variant with --set)")
    p.add_argument("--values", type=float, nargs="+", default=[], help="its values")
    p.add_argument("--noise-free", action="store_true", help="the tachometer noise off")
    a = p.parse_args(argv)
    if bool(a.param) != bool(a.values):
        p.error("--param and --values go together")
    fixed = seed_settings(p, a)
    runs = [{**fixed, a.param: v} for v in a.values] if a.param else [fixed]
    builds = build_seeds(a.seeds_dir, a.seeds, a.out)
    try:                                              # every value checked before the first run
        for settings in runs:
            check_settings(next(iter(builds.values())), settings)
    except ValueError as exc:
        p.error(str(exc))
    text = [f"# {a.variant} over the seeds, nets of {a.seeds_dir}" + (" (tachometer noise off)" if a.noise_free else ""), ""]
    for settings in runs:
        results = run_sweep(a.seeds_dir, builds, settings, a.out, a.variant, noise=not a.noise_free)
        title = ", ".join(f"{k} {v:g}" for k, v in settings.items()) or "the variant's start values"
        text.append(report(results, title))
        print(text[-1], flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "report.md").write_text("\n".join(text))


if __name__ == "__main__":
    main()
