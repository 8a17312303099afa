"""The chemostat studies behind the CLI's per-system verbs (registered as System "chemostat")."""
from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence, Tuple

import numpy as np

from ...resources import shown
from .control import (CONTROLLER, TUNING_FILE, all_chemostat_tests, load_tuning, metrics, report_lines,
                      run_chemostat_test, system_name, tune_chemostat, write_chemostat_ssps)
from .identification import MODEL_DIR, REPORT_DIR


def reproduce(out: Optional[Path] = None, *, reuse_nets: bool = False, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              echo: Callable[[str], None] = print, update_repo: bool = False) -> None:
    """Identification, NARX_Chemostat rebuilt around the new nets, Ziegler-Nichols, then the tests
    with direct inverse, inverse + PID and IMC, all under out (the new nets, build and tuning in
    out/pipeline); update_repo: the committed nets, build, tuning, SSDs and docs/chemostat
    instead. scheduler, workers: unused."""
    if seeds is not None:
        raise ValueError("--seeds is for `reproduce motor`")
    from ...fmubuild import build_all
    from ...resources import repo_path
    from .identification import identify

    out = out or Path("results/chemostat")
    docs = repo_path(str(REPORT_DIR)) if update_repo else None
    pipeline = None
    if not reuse_nets and update_repo:
        identify(MODEL_DIR, docs, echo=echo)
        build_all(["NARX_Chemostat"], progress=echo)
        tune_chemostat(TUNING_FILE, echo=echo)
        write_chemostat_ssps(repo_path("ssp"), pack=True)
    elif not reuse_nets:
        pipeline = rerun_pipeline(out / "pipeline", echo)
    reproduce_chemostat(out, docs, echo=echo, pipeline=pipeline)


def tune(columns: Optional[Sequence[str]], out: Path, *, scheduler: Optional[str] = None,
         workers: Optional[int] = None, echo: Callable[[str], None] = print,
         record_dir: Optional[Path] = None) -> None:
    """Ziegler-Nichols of NARX_Chemostat's parallel PID, recorded in record_dir (default: out; the
    committed one: ssp/tuning). columns, scheduler, workers: unused."""
    tune_chemostat((record_dir or out) / TUNING_FILE.name, echo=echo)


def reproduce_chemostat(out_dir: Path = Path("results/chemostat"), docs_dir: Optional[Path] = None,
                        echo: Callable[[str], None] = print,
                        pipeline: Optional[Tuple[Path, Path]] = None) -> Dict[Tuple[str, str], Dict[str, float]]:
    """Pack the SSPs into out_dir, run them, print the ISE table and ratios, draw Figs 18–20 there;
    the report and figures also go to docs_dir/control.md (None: not). `pipeline`: (NARX_Chemostat
    FMU, tuning file) of `rerun_pipeline` to test instead of the committed build and tuning."""
    controller, tuning_file = pipeline or (None, TUNING_FILE)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_chemostat_ssps(out_dir / "ssp", pack=True, controller=controller, tuning_file=tuning_file)
    runs: Dict[Tuple[str, str], np.ndarray] = {}
    results: Dict[Tuple[str, str], Dict[str, float]] = {}
    started = time.perf_counter()
    for test, structure in all_chemostat_tests():
        r = run_chemostat_test(out_dir / "ssp" / f"{system_name(test, structure)}.ssp")
        runs[(test, structure)] = r
        results[(test, structure)] = metrics(r)
    lines = report_lines(results, load_tuning(tuning_file), tuning_file)
    lines.append(f"\n{len(runs)} runs in {time.perf_counter() - started:.1f} s.")
    for line in lines:
        echo(line)
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    from .figures import draw_figures
    figures = draw_figures(runs, out_dir)
    for path in figures:
        echo(f"figure: {path}")
    if docs_dir is not None:
        docs_dir.mkdir(parents=True, exist_ok=True)
        for path in figures:
            shutil.copy(path, docs_dir / path.name)
        (docs_dir / "control.md").write_text("\n".join(lines + [""] + [f"![{p.stem}]({p.name})" for p in figures]) + "\n")
        echo(f"report: {docs_dir / 'control.md'}")
    return results


def rerun_pipeline(out_dir: Path, echo: Callable[[str], None] = print) -> Tuple[Path, Path]:
    """The identification (report included) into out_dir/nets, NARX_Chemostat built around the new
    nets into out_dir/dist, the Ziegler–Nichols tuning of its PID into out_dir/NARX_Chemostat.json:
    (FMU, tuning file) for `reproduce_chemostat(pipeline=...)`. Nothing committed is touched
    (`reproduce chemostat --update-repo` rewrites those instead)."""
    from ...fmubuild.fmu_builder import build_fmu
    from ...fmubuild.narx_fmu import chemostat_narx_sources
    from .identification import identify

    nets = out_dir / "nets"
    identify(nets, nets, echo=echo)
    work = out_dir / "build"
    controller = build_fmu(chemostat_narx_sources(work, onnx=nets / "inverse.onnx", forward=nets / "forward.onnx"),
                           2, out_dir / "dist", work)
    tuning_file = tune_chemostat(out_dir / f"{CONTROLLER}.json", echo, controller,
                                 nets=f"{shown(nets)}/{{inverse,forward}}.onnx")
    return controller, tuning_file
