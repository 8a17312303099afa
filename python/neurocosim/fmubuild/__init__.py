"""`neurocosim build`: every FMU of the project, FMI 2.0 and 3.0 co-simulation.

Which FMUs there are, and how each lays out its sources, is declared once in the component
registry (neurocosim.components); this module builds what the registry lists.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Dict, Iterable, List, Mapping, Optional

from ..errors import InputError
from .fmu_builder import BUILD_DIR, DIST_DIR, FMUS_DIR, FmuSources, build_fmu

FMI_VERSIONS = (2, 3)


def column_sources(name: str, work_dir: Path = BUILD_DIR) -> FmuSources:
    from .column_fmu import column_sources as sources

    return sources(name, work_dir)


def motor_sources(work_dir: Path = BUILD_DIR) -> FmuSources:
    from .motor_fmu import motor_sources as sources

    return sources(work_dir)


def chemostat_sources(work_dir: Path = BUILD_DIR) -> FmuSources:
    from .chemostat_fmu import chemostat_sources as sources

    return sources(work_dir)


class _RegistrySources(Mapping[str, Callable[[Path], FmuSources]]):
    """FMU name -> function that prepares its sources, read from the registry on each use."""

    def _table(self) -> Dict[str, Callable[[Path], FmuSources]]:
        from ..components import components

        return {c.name: c.sources for c in components()}

    def __getitem__(self, name: str) -> Callable[[Path], FmuSources]:
        return self._table()[name]

    def __iter__(self):
        return iter(self._table())

    def __len__(self) -> int:
        return len(self._table())


FMU_SOURCES: Mapping[str, Callable[[Path], FmuSources]] = _RegistrySources()


def build_all(names: Optional[Iterable[str]] = None, versions: Iterable[int] = FMI_VERSIONS,
              dist_dir: Path = DIST_DIR, work_dir: Path = BUILD_DIR,
              extra_flags: Optional[List[str]] = None,
              progress: Callable[[str], None] = lambda msg: None) -> List[Path]:
    """Build the named FMUs (all registered ones by default) for the given FMI versions; return
    the FMU paths."""
    from ..components import components

    registered = {c.name: c for c in components()}
    selected = list(names) if names else list(registered)
    unknown = [n for n in selected if n not in registered]
    if unknown:
        raise InputError(f"unknown FMU(s) {unknown}", f"--only one of {sorted(registered)}")
    versions = list(versions)
    built = []
    for name in selected:
        src = registered[name].sources(work_dir)
        for version in versions:
            progress(f"building {name} (FMI {version}.0 co-simulation)")
            built.append(build_fmu(src, version, dist_dir, work_dir, extra_flags))
    return built


__all__ = ["BUILD_DIR", "DIST_DIR", "FMUS_DIR", "FMI_VERSIONS", "FMU_SOURCES", "FmuSources", "build_all",
           "build_fmu", "column_sources", "motor_sources", "chemostat_sources"]
