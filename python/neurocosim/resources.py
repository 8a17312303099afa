"""Where neurocosim reads its data and where it writes by default.

Read-only data (C sources fmus/common and fmus/<component>/, the committed nets fmus/models/,
modelica_src/, and ssp/ with the committed SSDs and tunings) comes from the source checkout when
the package runs from one (editable install, or PYTHONPATH=python), and otherwise from the copy
that setup.py puts into the wheel under neurocosim/data/ (same layout).

Writes: every command writes under --out (default a folder under the current directory). Only
`--update-repo` writes the committed artefacts, and only into a checkout (`repo_path`). FMUs are
built into and read from `DIST_DIR`: $NEUROCOSIM_FMUS (set by `neurocosim --fmus DIR`), else the
checkout's fmus/dist (git-ignored), else ./fmus/dist under the current directory. The build's
generated sources and objects go to $NEUROCOSIM_WORK, else the checkout's build/ (git-ignored),
else ~/.cache/neurocosim/build. Both are read when this module is first imported: the CLI sets the
variables before it imports anything that builds or packs.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

PACKAGE_DIR = Path(__file__).resolve().parent
DATA_DIRS = ("fmus", "modelica_src", "ssp")      # the top-level folders shipped as package data


def _checkout() -> Optional[Path]:
    """The source checkout this package is imported from (python/neurocosim inside it), or None."""
    root = PACKAGE_DIR.parents[1]
    if PACKAGE_DIR.parent.name == "python" and (root / "pyproject.toml").is_file() \
            and all((root / d).is_dir() for d in DATA_DIRS):
        return root
    return None


CHECKOUT: Optional[Path] = _checkout()
DATA_ROOT: Path = CHECKOUT or PACKAGE_DIR / "data"

FMUS_DIR = DATA_ROOT / "fmus"                    # C sources: common/, column/, controller/, ...
COMMON_DIR = FMUS_DIR / "common"
MODELS_DIR = FMUS_DIR / "models"                 # committed nets and their data
MODELICA_SRC = DATA_ROOT / "modelica_src"
SSP_DIR = DATA_ROOT / "ssp"                      # committed SSDs
TUNING_DIR = SSP_DIR / "tuning"                  # committed tunings


def _cache_root() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "neurocosim"


def _env_dir(name: str) -> Optional[Path]:
    value = os.environ.get(name)
    return Path(value).expanduser().resolve() if value else None


DIST_DIR: Path = _env_dir("NEUROCOSIM_FMUS") or (CHECKOUT / "fmus" / "dist" if CHECKOUT
                                                 else Path.cwd() / "fmus" / "dist")
BUILD_DIR: Path = _env_dir("NEUROCOSIM_WORK") or (CHECKOUT / "build" if CHECKOUT else _cache_root() / "build")


class NotACheckout(RuntimeError):
    """--update-repo asked for, but this neurocosim does not run from a source checkout."""


def repo_path(*parts: str) -> Path:
    """A committed location in the checkout (for --update-repo); NotACheckout when installed."""
    if CHECKOUT is None:
        raise NotACheckout(f"--update-repo writes the committed files of a source checkout, but this neurocosim "
                           f"is installed in {PACKAGE_DIR.parent}: run it from a clone (pip install -e .) "
                           f"or give --out")
    return CHECKOUT.joinpath(*parts)


def shown(path: Path) -> str:
    """`path` as reports name it: relative to the data root (fmus/models/..., ssp/tuning/...) when
    inside it, so a report reads the same from a checkout and from an installed package."""
    path = Path(path).resolve()
    for root in (DATA_ROOT, CHECKOUT):
        if root is not None and path.is_relative_to(root):
            return str(path.relative_to(root))
    return str(path)


__all__ = ["PACKAGE_DIR", "DATA_DIRS", "CHECKOUT", "DATA_ROOT", "FMUS_DIR", "COMMON_DIR", "MODELS_DIR",
           "MODELICA_SRC", "SSP_DIR", "TUNING_DIR", "DIST_DIR", "BUILD_DIR", "NotACheckout", "repo_path", "shown"]
