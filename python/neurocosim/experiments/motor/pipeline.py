"""The motor studies behind the CLI's per-system verbs (registered as System "motor")."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional, Sequence


def reproduce(out: Optional[Path] = None, *, reuse_nets: bool = False, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              echo: Callable[[str], None] = print) -> None:
    """Identification, NARX_Inverse rebuilt around the new net, Ziegler-Nichols, SSPs, then R1-R5
    (with seeds: the whole pipeline per identification seed). scheduler, workers: unused."""
    from ...fmubuild import build_all
    from .control import reproduce_motor, tune_motor, write_motor_ssps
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
