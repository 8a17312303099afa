"""The motor studies behind the CLI's per-system verbs (registered as System "motor")."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, List, Optional, Sequence, Tuple

from ...fmubuild.fmu_builder import DIST_DIR
from ...resources import shown
from .control import TUNING_FILE, Results, inverse_horizon, load_tuning, run_tests, tune_motor
from .identification import MODEL_DIR


def reproduce(out: Optional[Path] = None, *, reuse_nets: bool = False, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              echo: Callable[[str], None] = print, update_repo: bool = False,
              multistep_forward: bool = False, first_seed: Optional[int] = None) -> None:
    """Identification, NARX_Inverse rebuilt around the new net, Ziegler-Nichols, then R1-R5 (with
    seeds: the whole pipeline per identification seed), all under out (the new nets, build and
    tuning in out/pipeline); update_repo: the committed nets, build, tuning, SSDs and
    docs/motor instead. multistep_forward: the forward nets refined for multi-step prediction
    (identification.FORWARD_REFINEMENT); with reuse_nets (not update_repo) the inverse nets, data and
    tuning kept and the forward nets fitted again from the recorded data (the committed ones into
    out/pipeline/nets, NARX_Inverse rebuilt there; the seeds' in place). first_seed: the seeds are
    first_seed, first_seed + 1, ... (default identification.SEED, the study's; another range checks its
    choices on seeds they were not made on). scheduler, workers: unused."""
    from ...fmubuild import build_all
    from ...resources import repo_path
    from .control import write_motor_ssps
    from .identification import REPORT_DIR, SEED, identify, seed_list

    if seeds is not None and seeds < 1:
        raise ValueError("--seeds must be >= 1")
    if first_seed is not None and seeds is None:
        raise ValueError("--first-seed is the first of the --seeds N identification seeds: give --seeds with it")
    if first_seed is not None and update_repo:
        raise ValueError("--first-seed with --update-repo: the committed report is the study's seeds (give --out)")
    if multistep_forward and reuse_nets and update_repo:
        raise ValueError("--multistep-forward with --update-repo identifies the committed nets again: give it "
                         "without --reuse-nets (so that their report is rewritten too)")
    out = out or Path("results/motor")
    docs = repo_path(str(REPORT_DIR)) if update_repo else None
    pipeline = None
    if not reuse_nets and update_repo:
        identify(MODEL_DIR, docs, echo=echo, multistep=multistep_forward)
        build_all(["NARX_Inverse"], progress=echo)
        tune_motor(TUNING_FILE, echo=echo)
        write_motor_ssps(repo_path("ssp"))
    elif not reuse_nets:
        pipeline = rerun_pipeline(out / "pipeline", echo, multistep_forward)
    elif multistep_forward:
        pipeline = refit_pipeline(out / "pipeline", echo)
    reproduce_motor(out, echo=echo, docs_dir=docs, seeds=seed_list(first_seed or SEED, seeds) if seeds else None,
                    reuse_nets=reuse_nets, pipeline=pipeline, multistep_forward=multistep_forward)


def tune(columns: Optional[Sequence[str]], out: Path, *, scheduler: Optional[str] = None,
         workers: Optional[int] = None, echo: Callable[[str], None] = print,
         record_dir: Optional[Path] = None) -> None:
    """Ziegler-Nichols of NARX_Inverse's parallel PID, recorded in record_dir (default: out; the
    committed one: ssp/tuning). columns, scheduler, workers: unused."""
    tune_motor((record_dir or out) / TUNING_FILE.name, echo=echo)


def reproduce_motor(out_dir: Path = Path("results/motor"), echo: Callable[[str], None] = print,
                    docs_dir: Optional[Path] = None, seeds: Optional[List[int]] = None,
                    reuse_nets: bool = False, pipeline: Optional[Tuple[Path, Path, Path]] = None,
                    multistep_forward: bool = False) -> Results:
    """Run the R1–R5 tests of the committed nets (packed into out_dir/ssp), print the metrics
    beside the paper's; with `seeds`, the whole pipeline again for every identification seed
    (experiments.motor.seeds, into out_dir/seeds; `reuse_nets`: keep nets found there). The
    report and figure go to out_dir and docs_dir/control.md (None: not). `pipeline`: (inverse net,
    NARX_Inverse FMU, tuning file) of `rerun_pipeline` to test instead of the committed ones;
    `multistep_forward`: the seeds' forward nets refined for multi-step prediction (`seeds.seed_run`)."""
    from .control_report import write_control_report
    from .limits import drive_limits

    out_dir.mkdir(parents=True, exist_ok=True)
    limits = drive_limits(DIST_DIR / "fmi2" / "InductionMotorDrive.fmu")
    nets, controller, tuning_file = pipeline or (MODEL_DIR / "inverse.onnx", None, TUNING_FILE)
    d, tuning = inverse_horizon(nets), load_tuning(tuning_file)
    runs, results = run_tests(out_dir / "ssp", d, controller, tuning)
    # the same bands with the tachometer noise off: what part of them the fed-back noise is
    _, clean = run_tests(out_dir / "ssp_noise_free", d, controller, tuning, noise=False, tests=["R1", "R2", "R3", "R4"])
    per_seed = None
    if seeds:
        from .seeds import run_seeds

        per_seed = run_seeds(seeds, out_dir / "seeds", reuse_nets, echo, multistep_forward)
        if docs_dir is not None:
            from .report import write_seed_report

            echo(f"report: {write_seed_report({run.seed: run.summary for run in per_seed}, docs_dir)}")
    label = (f"The committed nets, the forward net refined again ({shown(nets.parent)})" if reuse_nets and pipeline
             else f"The nets identified again ({shown(nets.parent)})" if pipeline
             else f"The committed nets ({shown(nets.parent)})")
    write_control_report(results, runs, d, tuning, limits, per_seed, out_dir, docs_dir, echo, tuning_file, label,
                         clean, nets.parent / "forward.onnx")
    return results


def rerun_pipeline(out_dir: Path, echo: Callable[[str], None] = print,
                   multistep_forward: bool = False) -> Tuple[Path, Path, Path]:
    """The identification (LM and back-propagation, report) into out_dir/nets, NARX_Inverse built
    around the new inverse net into out_dir/dist, the Ziegler–Nichols tuning of its PID into
    out_dir/NARX_Inverse.json: (inverse net, FMU, tuning file) for `reproduce_motor(pipeline=...)`.
    Nothing committed is touched (`reproduce motor --update-repo` rewrites those instead)."""
    from .identification import identify
    from .seeds import build_controller

    nets = out_dir / "nets"
    identify(nets, nets, echo=echo, multistep=multistep_forward)
    onnx = nets / "inverse.onnx"
    controller = build_controller(onnx, out_dir)
    tuning_file = tune_motor(out_dir / TUNING_FILE.name, echo, controller, inverse_horizon(onnx), nets=shown(onnx))
    return onnx, controller, tuning_file


def refit_pipeline(out_dir: Path, echo: Callable[[str], None] = print) -> Tuple[Path, Path, Path]:
    """The committed nets and data copied to out_dir/nets, the forward net fitted again from the data
    and refined for multi-step prediction (`identification.refit_forward`), NARX_Inverse built
    around them into out_dir/dist: (inverse net, FMU, the committed tuning file) for
    `reproduce_motor(pipeline=...)` — the tuning of the PID does not use the forward net. Nothing
    committed is touched."""
    import shutil

    from .identification import DYNAMIC_FILE, refit_forward
    from .seeds import build_controller

    nets = out_dir / "nets"
    nets.mkdir(parents=True, exist_ok=True)
    for name in ("inverse.onnx", "forward.onnx", "identification.csv", DYNAMIC_FILE, "training.json"):
        shutil.copy(MODEL_DIR / name, nets / name)
    echo(f"the committed forward net fitted again from {shown(MODEL_DIR / 'identification.csv')} into {shown(nets)}")
    refit_forward(nets, echo, multistep=True)
    onnx = nets / "inverse.onnx"
    return onnx, build_controller(onnx, out_dir), TUNING_FILE
