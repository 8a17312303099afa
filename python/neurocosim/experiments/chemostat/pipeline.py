"""The chemostat studies behind the CLI's per-system verbs (registered as System "chemostat")."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional, Sequence


def reproduce(out: Optional[Path] = None, *, reuse_nets: bool = False, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              echo: Callable[[str], None] = print) -> None:
    """Identification, NARX_Chemostat rebuilt around the new nets, Ziegler-Nichols, then the tests
    with direct inverse, inverse + PID and IMC. scheduler, workers: unused."""
    if seeds is not None:
        raise ValueError("--seeds is for `reproduce motor`")
    from ...fmubuild import build_all
    from .control import reproduce_chemostat, tune_chemostat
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
