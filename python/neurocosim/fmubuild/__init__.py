"""`neurocosim build`: every FMU of the project, FMI 2.0 and 3.0 co-simulation."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional

from ..plants.chemostat import ChemostatData
from ..plants.column import COLUMNS
from ..plants.motor import MotorData
from .chemostat_fmu import chemostat_fmu_model
from .column_fmu import column_fmu_model
from .controller_fmus import CONTROLLER_SOURCES
from .environment_fmus import ENVIRONMENT_SOURCES
from .fmu_builder import BUILD_DIR, DIST_DIR, FMUS_DIR, FmuSources, build_fmu
from .motor_fmu import motor_fmu_model
from .narx_fmu import chemostat_narx_sources, narx_sources

FMI_VERSIONS = (2, 3)


def column_sources(name: str, work_dir: Path = BUILD_DIR) -> FmuSources:
    col = COLUMNS[name]
    gen_dir = work_dir / name / "generated"
    model = column_fmu_model(col, gen_dir)
    return FmuSources(model=model, model_files=[FMUS_DIR / "column" / "column.c"], generated_dir=gen_dir)


def motor_sources(work_dir: Path = BUILD_DIR) -> FmuSources:
    data = MotorData()
    gen_dir = work_dir / data.name / "generated"
    return FmuSources(model=motor_fmu_model(data, gen_dir), model_files=[FMUS_DIR / "motor" / "motor.c"],
                      generated_dir=gen_dir)


def chemostat_sources(work_dir: Path = BUILD_DIR) -> FmuSources:
    data = ChemostatData()
    gen_dir = work_dir / data.name / "generated"
    return FmuSources(model=chemostat_fmu_model(data, gen_dir),
                      model_files=[FMUS_DIR / "chemostat" / "chemostat.c"], generated_dir=gen_dir)


# FMU name -> function that prepares its sources
FMU_SOURCES: Dict[str, Callable[[Path], FmuSources]] = {
    name: (lambda work_dir, _n=name: column_sources(_n, work_dir)) for name in COLUMNS
}
FMU_SOURCES[MotorData().name] = motor_sources
FMU_SOURCES[ChemostatData().name] = chemostat_sources
# the environment blocks in their default builds (variants: environment_fmus.*_sources(n_channels=...))
FMU_SOURCES.update(ENVIRONMENT_SOURCES)
# the controllers (GMC_NN around the committed nets; other nets: controller_fmus.gmc_sources(onnx=...))
FMU_SOURCES.update(CONTROLLER_SOURCES)
# the motor drive's direct inverse controller, around the committed inverse NARX net
FMU_SOURCES["NARX_Inverse"] = narx_sources
# the chemostat's inverse / inverse + PID / IMC controller, around the committed NNARX nets
FMU_SOURCES["NARX_Chemostat"] = chemostat_narx_sources


def build_all(names: Optional[Iterable[str]] = None, versions: Iterable[int] = FMI_VERSIONS,
              dist_dir: Path = DIST_DIR, work_dir: Path = BUILD_DIR,
              extra_flags: Optional[List[str]] = None,
              progress: Callable[[str], None] = lambda msg: None) -> List[Path]:
    """Build the named FMUs (all by default) for the given FMI versions; return the FMU paths."""
    selected = list(names) if names else list(FMU_SOURCES)
    unknown = [n for n in selected if n not in FMU_SOURCES]
    if unknown:
        raise ValueError(f"unknown FMU(s) {unknown}; known: {sorted(FMU_SOURCES)}")
    built = []
    for name in selected:
        src = FMU_SOURCES[name](work_dir)
        for version in versions:
            progress(f"building {name} (FMI {version}.0 co-simulation)")
            built.append(build_fmu(src, version, dist_dir, work_dir, extra_flags))
    return built
