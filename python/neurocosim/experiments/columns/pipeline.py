"""The column studies behind the CLI's per-system verbs (registered as System "columns")."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional, Sequence

COLUMNS = ("LabColumn", "HighPurityColumn")


def reproduce(out: Optional[Path] = None, *, reuse_nets: bool = False, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              echo: Callable[[str], None] = print, update_repo: bool = False) -> None:
    """Chapter VI: Tables 6.1-6.4 with GMC_NN and PI_FF on dask (the nets are the committed ones);
    update_repo: into the checkout's docs/reproduce."""
    if seeds is not None:
        raise ValueError("--seeds is for `reproduce motor`")
    from ...resources import repo_path
    from .reproduce import reproduce as run

    run(out or (repo_path("docs", "reproduce") if update_repo else Path("results/reproduce")), scheduler=scheduler,
        workers=workers, echo=echo)


def _tune(tuner: Callable[..., object], columns: Optional[Sequence[str]], out: Path, scheduler: Optional[str],
          workers: Optional[int], echo: Callable[[str], None], record_dir: Optional[Path]) -> None:
    for name in columns or COLUMNS:
        tuner(name, out, scheduler=scheduler, workers=workers, record_dir=record_dir, echo=echo)


def tune_pi(columns: Optional[Sequence[str]], out: Path, *, scheduler: Optional[str] = None,
            workers: Optional[int] = None, echo: Callable[[str], None] = print,
            record_dir: Optional[Path] = None) -> None:
    """record_dir: where the tuning record goes (default: out; the committed one: ssp/tuning)."""
    from .tuning import tune_pi as tuner

    _tune(tuner, columns, out, scheduler, workers, echo, record_dir)


def tune_gmc(columns: Optional[Sequence[str]], out: Path, *, scheduler: Optional[str] = None,
             workers: Optional[int] = None, echo: Callable[[str], None] = print,
             record_dir: Optional[Path] = None) -> None:
    from .tuning import tune_gmc as tuner

    _tune(tuner, columns, out, scheduler, workers, echo, record_dir)


def _gmc_law_tuner(controller: str) -> Callable[..., None]:
    """The tuner of a controller whose targets come from the GMC reference law (S1 Eqs. 5.14/5.15):
    GMC_NN's procedure (S1 §5.2.1) on its K1, K2, recorded as <Column>_<controller>.json."""
    def tune(columns: Optional[Sequence[str]], out: Path, *, scheduler: Optional[str] = None,
             workers: Optional[int] = None, echo: Callable[[str], None] = print,
             record_dir: Optional[Path] = None) -> None:
        from functools import partial

        from .tuning import tune_gmc as tuner

        _tune(partial(tuner, controller=controller), columns, out, scheduler, workers, echo, record_dir)
    tune.__doc__ = f"{controller}'s K1, K2 (its GMC reference law) by GMC_NN's procedure (S1 §5.2.1)."
    return tune


tune_nn_mbc = _gmc_law_tuner("NN_MBC")
tune_gmc_eta = _gmc_law_tuner("GMC_ETA")
