"""SSP helpers every system's studies share: components with connectors read from the built FMUs,
the FMI 2 FMUs to pack, writing SystemStructure.ssd (+ .ssp) per system."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Tuple

from fmpy import read_model_description

from ...fmubuild.fmu_builder import DIST_DIR
from ...resources import SSP_DIR  # noqa: F401 - re-exported: the committed SSDs
from ...ssp.model import Component, Connector, Parameter, ParameterBinding, ParameterSet

PARAMETER_SET = "initialValues"
FMI_TYPES = {"Real": "Real", "Float64": "Real", "Integer": "Integer", "Int32": "Integer", "Boolean": "Boolean"}
SCHEDULE_VARIANT = "Schedule1x256"          # one channel, up to 256 levels (the NARX identifications' PRBS)


def _types(fmu: str) -> Dict[str, Tuple[str, str]]:
    """variable -> (SSP type, causality) from the built FMU's modelDescription."""
    md = read_model_description(str(DIST_DIR / "fmi2" / f"{fmu}.fmu"))
    return {v.name: (FMI_TYPES[v.type], v.causality) for v in md.modelVariables}


def _component(name: str, fmu: str, values: Dict[str, float], wired: Dict[str, str]) -> Component:
    """An FMU component with connectors for its wired variables (name -> kind) and one inline
    parameter set for `values` (start values of parameters and unconnected inputs)."""
    types = _types(fmu)
    kinds = dict(wired)
    for var in values:
        kinds.setdefault(var, "parameter" if types[var][1] == "parameter" else "input")
    connectors = [Connector(var, kind, types[var][0]) for var, kind in kinds.items()]
    cast = {"Integer": int, "Boolean": bool}
    parameters = [Parameter(var, types[var][0], cast.get(types[var][0], float)(v)) for var, v in values.items()]
    return Component(name, f"resources/{fmu}.fmu", connectors=connectors,
                     # one inline set per component, named as Ecos expects ("initialValues");
                     # libcosim reads the first binding of a component, fmpy-style readers all of them
                     parameter_bindings=[ParameterBinding(parameter_set=ParameterSet(PARAMETER_SET, parameters))])


def dist_fmus(names) -> Dict[str, str]:
    """{archive path: FMU file} of the named FMI 2 builds in fmus/dist, for packing an SSP."""
    return {f"resources/{n}.fmu": str(DIST_DIR / "fmi2" / f"{n}.fmu") for n in names}


def write_systems(systems, out_dir: Path, pack: bool) -> List[Path]:
    """For each (SystemDescription, {archive path: FMU file}): ssp/<name>/SystemStructure.ssd and,
    with `pack`, ssp/<name>.ssp with those FMUs in resources/. Returns what was written."""
    from ...ssp import save_ssp, write_ssd

    written = []
    for sd, fmus in systems:
        folder = out_dir / sd.name
        folder.mkdir(parents=True, exist_ok=True)
        write_ssd(sd, folder / "SystemStructure.ssd")
        written.append(folder / "SystemStructure.ssd")
        if pack:
            written.append(save_ssp(sd, out_dir / f"{sd.name}.ssp", resources=fmus))
    return written
