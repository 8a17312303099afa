"""The motor pipeline over identification seeds (`neurocosim reproduce motor --seeds N`): for every
seed its own identification (experiments.motor.identification, LM), NARX_Inverse built around that
inverse net (FMI 2), the Ziegler–Nichols tuning of its PID, and tests R1–R5 with every variant —
so the report shows what a user who reruns the pipeline with another seed gets.

Layout under the root folder: <seed>/{inverse,forward}.onnx, identification.csv, training.json
(as fmus/models/InductionMotorDrive), tuning.json, dist/fmi2/NARX_Inverse.fmu, ssp/*.ssp."""
from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Sequence

import numpy as np

from .control import Results, inverse_horizon, load_tuning, run_tests, tune_motor


@dataclass
class SeedRun:
    seed: int
    horizon: int
    summary: Dict[str, object]            # training.json of the seed's identification
    tuning: Dict[str, float]              # the seed's Ziegler–Nichols PID
    results: Results                      # (test, variant) -> metrics


def build_controller(onnx: Path, folder: Path) -> Path:
    """NARX_Inverse (FMI 2) around `onnx`, built in folder/build into folder/dist."""
    from ...fmubuild.fmu_builder import build_fmu
    from ...fmubuild.narx_fmu import narx_sources

    return build_fmu(narx_sources(folder / "build", onnx=onnx, forward=Path(onnx).parent / "forward.onnx"), 2,
                     folder / "dist", folder / "build")


def build_copied_controller(src: Path, folder: Path) -> Path:
    """NARX_Inverse (FMI 2) around the nets of src (inverse.onnx, forward.onnx) copied into folder and built
    there (`build_controller`): the studies that rerun a seed's nets without touching them."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("inverse.onnx", "forward.onnx"):
        shutil.copy(src / name, folder / name)
    return build_controller(folder / "inverse.onnx", folder)


def same_experiment(summary: Dict[str, object]) -> bool:
    """Whether an exported identification (its training.json) ran the experiments today's settings ask for: the
    step record's length (settings.N_TRAIN) and the dynamic record's settings (`identification.dynamic_settings`;
    a record from before the dynamic record had none)."""
    from .identification import dynamic_settings
    from .settings import N_TRAIN, N_VALIDATION

    record = {k: v for k, v in (summary.get("dynamic_record") or {}).items() if k != "dwell"} or None
    return (summary.get("n_train"), summary.get("n_validation")) == (N_TRAIN, N_VALIDATION) and record == dynamic_settings()


def seed_run(seed: int, root: Path, reuse_nets: bool = False,
             echo: Callable[[str], None] = print, multistep_forward: bool = False) -> SeedRun:
    """The seed's pipeline in root/<seed>; `multistep_forward`: the forward net refined for multi-step
    prediction (identification.FORWARD_REFINEMENT). `reuse_nets`: the nets (and tuning) found there
    kept, if they come from the identification experiment of today's settings (`same_experiment`) — but a forward
    net fitted otherwise than `multistep_forward` and FORWARD_ENSEMBLE ask is fitted again from the recorded
    identification data (`identification.refit_forward`; the inverse net, the data and the
    Ziegler–Nichols tuning of the PID, which does not use it, stay)."""
    from .identification import FORWARD_ENSEMBLE, forward_settings, identify_seeds, refit_forward

    folder = root / str(seed)
    onnx = folder / "inverse.onnx"
    found = reuse_nets and onnx.exists() and (folder / "training.json").exists()
    summary = json.loads((folder / "training.json").read_text()) if found else {}
    if found and same_experiment(summary):
        if (summary.get("forward_refinement") != forward_settings(multistep_forward)
                or summary.get("forward_ensemble") != json.loads(json.dumps(FORWARD_ENSEMBLE))):   # as recorded
            echo(f"seed {seed}: the forward net fitted again from {folder / 'identification.csv'}")
            summary = refit_forward(folder, echo, multistep_forward)
    else:
        summary = identify_seeds([seed], root, report_dir=None, echo=echo, multistep=multistep_forward)[seed]
    controller = build_controller(onnx, folder)
    d = inverse_horizon(onnx)
    tuning_file = folder / "tuning.json"
    if not (reuse_nets and tuning_file.exists()):
        tune_motor(tuning_file, echo, controller, d, nets=str(onnx))
    tuning = load_tuning(tuning_file)
    _, results = run_tests(folder / "ssp", d, controller, tuning)
    echo(f"seed {seed}: d = {d}, " + ", ".join(
        f"{test}/{variant} " + " ".join(f"{k} {v:.3g}" for k, v in m.items() if k != "complete")
        for (test, variant), m in results.items() if variant == "NARX_G"))
    return SeedRun(seed, d, summary, tuning, results)


def run_seeds(seeds: Sequence[int], root: Path, reuse_nets: bool = False,
              echo: Callable[[str], None] = print, multistep_forward: bool = False) -> List[SeedRun]:
    return [seed_run(seed, root, reuse_nets, echo, multistep_forward) for seed in seeds]


def band_excess(run: SeedRun, variant: str, tests: Sequence[str] = ("R2", "R3", "R4")) -> float:
    """The worst excursion of the run's error bands beyond Table 2's (percentage points; inf for a
    band that never settled, 0 or less when all are inside)."""
    return metrics_excess({t: run.results[(t, variant)] for t in tests})


def metrics_excess(by_test: Dict[str, Dict[str, float]]) -> float:
    """band_excess of one variant's metrics by test (R2-R4 or any of them)."""
    from .control import PUBLISHED

    worst = -np.inf
    for t, m in by_test.items():
        lo, hi = PUBLISHED[t]
        if not np.isfinite(m["band_min"]):
            return float("inf")
        worst = max(worst, lo - m["band_min"], m["band_max"] - hi)
    return float(worst)


def median_seed(runs: Sequence[SeedRun], variant: str) -> SeedRun:
    """The seed in the middle of the ranking by `band_excess` (of an even count the worse of the
    two middle ones)."""
    ranked = sorted(runs, key=lambda run: band_excess(run, variant))
    return ranked[len(ranked) // 2]
