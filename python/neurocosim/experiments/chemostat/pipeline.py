"""The chemostat studies behind the CLI's per-system verbs (registered as System "chemostat")."""
from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence, Tuple

import numpy as np

from ...fmubuild.fmu_builder import REPO_ROOT
from .control import (all_chemostat_tests, load_tuning, metrics, report_lines, run_chemostat_test, system_name,
                      write_chemostat_ssps)
from .identification import REPORT_DIR


def reproduce(out: Optional[Path] = None, *, reuse_nets: bool = False, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              echo: Callable[[str], None] = print) -> None:
    """Identification, NARX_Chemostat rebuilt around the new nets, Ziegler-Nichols, then the tests
    with direct inverse, inverse + PID and IMC. scheduler, workers: unused."""
    if seeds is not None:
        raise ValueError("--seeds is for `reproduce motor`")
    from ...fmubuild import build_all
    from .control import tune_chemostat
    from .identification import identify

    if not reuse_nets:
        identify(echo=echo)
        build_all(["NARX_Chemostat"], progress=echo)
        tune_chemostat(echo=echo)
    reproduce_chemostat(out or Path("results/chemostat"), echo=echo)


def tune(columns: Optional[Sequence[str]], out: Path, *, scheduler: Optional[str] = None,
         workers: Optional[int] = None, echo: Callable[[str], None] = print) -> None:
    """Ziegler-Nichols of NARX_Chemostat's parallel PID (columns, out, scheduler, workers: unused)."""
    from .control import tune_chemostat

    tune_chemostat(echo=echo)


def reproduce_chemostat(out_dir: Path = REPO_ROOT / "results" / "chemostat", docs_dir: Optional[Path] = REPORT_DIR,
                        echo: Callable[[str], None] = print) -> Dict[Tuple[str, str], Dict[str, float]]:
    """Pack the SSPs into out_dir, run them, print the ISE table and ratios, draw Figs 18–20 there;
    the report and figures also go to docs_dir/control.md (None: not)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_chemostat_ssps(out_dir / "ssp", pack=True)
    runs: Dict[Tuple[str, str], np.ndarray] = {}
    results: Dict[Tuple[str, str], Dict[str, float]] = {}
    started = time.perf_counter()
    for test, structure in all_chemostat_tests():
        r = run_chemostat_test(out_dir / "ssp" / f"{system_name(test, structure)}.ssp")
        runs[(test, structure)] = r
        results[(test, structure)] = metrics(r)
    lines = report_lines(results, load_tuning())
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
