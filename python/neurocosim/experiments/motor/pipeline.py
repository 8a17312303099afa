"""The motor studies behind the CLI's per-system verbs (registered as System "motor")."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, List, Optional, Sequence

from ...fmubuild.fmu_builder import DIST_DIR, REPO_ROOT
from .control import Results, inverse_horizon, load_tuning, run_tests


def reproduce(out: Optional[Path] = None, *, reuse_nets: bool = False, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              echo: Callable[[str], None] = print) -> None:
    """Identification, NARX_Inverse rebuilt around the new net, Ziegler-Nichols, SSPs, then R1-R5
    (with seeds: the whole pipeline per identification seed). scheduler, workers: unused."""
    from ...fmubuild import build_all
    from .control import tune_motor, write_motor_ssps
    from .identification import SEED, identify, seed_list

    if seeds is not None and seeds < 1:
        raise ValueError("--seeds must be >= 1")
    if not reuse_nets:
        identify(echo=echo)
        build_all(["NARX_Inverse"], progress=echo)
        tune_motor(echo=echo)
        write_motor_ssps()
    reproduce_motor(out or Path("results/motor"), echo=echo, seeds=seed_list(SEED, seeds) if seeds else None,
                    reuse_nets=reuse_nets)


def tune(columns: Optional[Sequence[str]], out: Path, *, scheduler: Optional[str] = None,
         workers: Optional[int] = None, echo: Callable[[str], None] = print) -> None:
    """Ziegler-Nichols of NARX_Inverse's parallel PID (columns, out, scheduler, workers: unused)."""
    from .control import tune_motor

    tune_motor(echo=echo)


def reproduce_motor(out_dir: Path = REPO_ROOT / "results" / "motor", echo: Callable[[str], None] = print,
                    docs_dir: Optional[Path] = REPO_ROOT / "docs" / "motor", seeds: Optional[List[int]] = None,
                    reuse_nets: bool = False) -> Results:
    """Run the R1–R5 tests of the committed nets (packed into out_dir/ssp), print the metrics
    beside the paper's; with `seeds`, the whole pipeline again for every identification seed
    (experiments.motor.seeds, into out_dir/seeds; `reuse_nets`: keep nets found there). The
    report and figure go to out_dir and docs_dir/control.md (None: not)."""
    from .control_report import write_control_report
    from .limits import drive_limits

    out_dir.mkdir(parents=True, exist_ok=True)
    limits = drive_limits(DIST_DIR / "fmi2" / "InductionMotorDrive.fmu")
    d = inverse_horizon()
    runs, results = run_tests(out_dir / "ssp", d)
    per_seed = None
    if seeds:
        from .seeds import run_seeds

        per_seed = run_seeds(seeds, out_dir / "seeds", reuse_nets, echo)
        if docs_dir is not None:
            from .report import write_seed_report

            echo(f"report: {write_seed_report({run.seed: run.summary for run in per_seed}, docs_dir)}")
    write_control_report(results, runs, d, load_tuning(), limits, per_seed, out_dir, docs_dir, echo)
    return results
