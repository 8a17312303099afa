"""Structural checks of a `SystemDescription` and the table of its connectors ("ports").

`analyse_structure` walks the system tree and reports (appends to `problems`, never raises):

* duplicate names: elements of a system, connectors of an element, units, enumerations,
  parameters of a parameter set;
* components that are not FMUs (only ``application/x-fmu-sharedlibrary`` is supported);
* a component's FMU that is missing (`MissingResourceError`), outside the SSP
  (`UnsafeArchiveError`) or unreadable (`InvalidFMUError`);
* every component connector against its FMU variable: no such variable
  (`UnknownConnectorError`), kind vs causality (`CausalityMismatchError`), type
  (`TypeMismatchError`), unit (`UnitMismatchError`: a connector unit must mean the same as the
  FMU's unit);
* connector kind ``inout`` (only meant for signal dictionaries).

It returns a `Structure`: the component instances (hierarchical names, FMU files, FMU info) and
a `Port` for every declared connector, which `flatten` uses to resolve connections and bindings.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple, Union

from .errors import (CausalityMismatchError, DuplicateNameError, InvalidFMUError,
                     MissingResourceError, SSPError, TypeMismatchError, UnitMismatchError,
                     UnknownConnectorError, UnsupportedFeatureError)
from .fmu_info import FmuInfo, FmuVariable, read_fmu_info
from .model import FMU_MIME, Component, Connector, System, SystemDescription, Unit
from .paths import resolve_uri
from .units import unit_conversion

PortKey = Tuple[Tuple[str, ...], str]        # (path of the owning component or system, connector)


@dataclass
class ComponentInstance:
    """One FMU instance of the (flattened) system."""
    name: str                        # hierarchical: "column" or "plant.column"
    path: Tuple[str, ...]
    component: Component
    fmu_path: Optional[Path]         # absolute path of the FMU file (None when it is missing)
    fmu: Optional[FmuInfo] = None    # its variables and units (None when unreadable)


@dataclass
class Port:
    """A declared connector of a component or system."""
    key: PortKey
    connector: Connector
    owner: Union[Component, System]
    label: str                       # "Component 'plant.column' connector 'F'"
    instance: Optional[ComponentInstance] = None      # set for component connectors
    variable: Optional[FmuVariable] = None            # the FMU variable, when known
    type: Optional[str] = None       # effective: connector type, else the FMU variable's
    unit: Optional[str] = None       # effective: connector unit, else the FMU variable's
    unit_tables: Tuple[Sequence[Unit], ...] = ()

    @property
    def is_component(self) -> bool:
        return self.instance is not None


@dataclass
class Structure:
    instances: Dict[Tuple[str, ...], ComponentInstance] = field(default_factory=dict)
    ports: Dict[PortKey, Port] = field(default_factory=dict)
    systems: Dict[Tuple[str, ...], System] = field(default_factory=dict)


def path_name(path: Sequence[str]) -> str:
    return ".".join(path)


def element_label(el, path: Sequence[str]) -> str:
    kind = "Component" if isinstance(el, Component) else "System"
    return f"{kind} {path_name(path) or el.name!r}" if path else f"{kind} {el.name!r}"


class _Reporter:
    def __init__(self, sd: SystemDescription, problems: List[SSPError]):
        self.sd = sd
        self.problems = problems

    def __call__(self, cls, message: str, element: Optional[str] = None, line=None,
                 file: Optional[str] = None):
        self.problems.append(cls(message, file=file or self.sd.file, element=element, line=line))


def _duplicates(names: Iterable[str]) -> List[str]:
    return sorted(n for n, k in Counter(names).items() if k > 1)


def check_parameter_set_names(ps, file: Optional[str], report: _Reporter, where: str) -> None:
    for n in _duplicates(p.name for p in ps.parameters):
        report(DuplicateNameError, f"parameter {n!r} appears more than once in ParameterSet "
               f"{ps.name!r}", where, file=file)
    for n in _duplicates(u.name for u in ps.units):
        report(DuplicateNameError, f"unit {n!r} is defined more than once", where, file=file)


def _check_component_connector(c: Connector, var: Optional[FmuVariable], fmu: FmuInfo,
                               comp_label: str, fmu_name: str, sd: SystemDescription,
                               report: _Reporter) -> None:
    where = f"{comp_label} connector {c.name!r}"
    if var is None:
        report(UnknownConnectorError, f"connector {c.name!r} is not a variable of the FMU "
               f"{fmu_name} (model {fmu.model_name!r})", where, c.line)
        return
    if var.kind != c.kind:
        report(CausalityMismatchError,
               f"connector kind {c.kind!r} does not match the FMU variable's causality "
               f"{var.causality!r} (variability {var.variability!r}) in {fmu_name}"
               + (f"; expected kind {var.kind!r}" if var.kind else "; the variable cannot be a connector"),
               where, c.line)
    if c.type is not None and c.type != var.type:
        report(TypeMismatchError, f"connector type {c.type} does not match the FMU variable's type "
               f"{var.fmi_type} in {fmu_name}", where, c.line)
    if c.type in (None, "Real") and var.type == "Real" and c.unit and var.unit and c.unit != var.unit:
        conv, reason = unit_conversion(c.unit, var.unit, (sd.units, fmu.units), (fmu.units, sd.units))
        if conv is None or not conv.is_identity:
            report(UnitMismatchError,
                   f"connector unit {c.unit!r} differs from the FMU variable's unit {var.unit!r} in "
                   f"{fmu_name}" + (f": {reason}" if reason else
                                    " (a connector must use its variable's unit; convert in the "
                                    "connection instead)"), where, c.line)


def analyse_structure(sd: SystemDescription, problems: List[SSPError],
                      read_fmus: bool = True) -> Structure:
    """Check the tree and build the `Structure`; problems are appended to `problems`."""
    report = _Reporter(sd, problems)
    st = Structure()
    base = sd.base_dir or Path(".")
    for n in _duplicates(u.name for u in sd.units):
        report(DuplicateNameError, f"unit {n!r} is defined more than once", "Units")
    for n in _duplicates(e.name for e in sd.enumerations):
        report(DuplicateNameError, f"enumeration {n!r} is defined more than once", "Enumerations")

    def connectors_of(owner, label: str):
        for n in _duplicates(c.name for c in owner.connectors):
            report(DuplicateNameError, f"connector {n!r} is declared more than once", label,
                   owner.line)
        for c in owner.connectors:
            if c.kind == "inout":
                report(UnsupportedFeatureError, "connector kind 'inout' is only meant for signal "
                       "dictionaries, which are not supported", f"{label} connector {c.name!r}",
                       c.line)

    def walk_bindings(owner, label: str):
        for i, b in enumerate(owner.parameter_bindings, 1):
            if b.parameter_set is not None:
                check_parameter_set_names(b.parameter_set, b.source or sd.file, report,
                                          f"{label} ParameterBinding {i}")

    def walk(system: System, path: Tuple[str, ...]):
        st.systems[path] = system
        slabel = element_label(system, path) if path else f"System {system.name!r}"
        connectors_of(system, slabel)
        walk_bindings(system, slabel)
        for c in system.connectors:
            st.ports[(path, c.name)] = Port((path, c.name), c, system, f"{slabel} connector {c.name!r}",
                                            type=c.type, unit=c.unit, unit_tables=(sd.units,))
        for n in _duplicates(e.name for e in system.elements):
            report(DuplicateNameError, f"element name {n!r} is used more than once", slabel,
                   system.line)
        for el in system.elements:
            epath = path + (el.name,)
            if isinstance(el, System):
                walk(el, epath)
                continue
            clabel = element_label(el, epath)
            connectors_of(el, clabel)
            walk_bindings(el, clabel)
            inst = ComponentInstance(path_name(epath), epath, el, None)
            st.instances[epath] = inst
            fmu = None
            if (el.type or FMU_MIME) != FMU_MIME:
                report(UnsupportedFeatureError, f"component type {el.type!r} is not supported (only "
                       f"{FMU_MIME})", clabel, el.line)
            else:
                try:
                    fmu_path = resolve_uri(el.source, base, sd.contained, sd.file, clabel, el.line)
                except SSPError as exc:
                    problems.append(exc)
                    fmu_path = None
                if fmu_path is not None and not fmu_path.is_file():
                    report(MissingResourceError, f"FMU {el.source!r} not found"
                           + (" in the SSP" if sd.contained else f" ({fmu_path})"), clabel, el.line)
                elif fmu_path is not None:
                    inst.fmu_path = fmu_path.resolve()
                    if read_fmus:
                        try:
                            fmu = read_fmu_info(inst.fmu_path)
                        except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds
                            report(InvalidFMUError, f"cannot read the modelDescription of FMU "
                                   f"{el.source!r}: {exc}", clabel, el.line)
                inst.fmu = fmu
            fmu_name = repr(el.source)
            for c in el.connectors:
                var = fmu.variables.get(c.name) if fmu is not None else None
                if fmu is not None:
                    _check_component_connector(c, var, fmu, clabel, fmu_name, sd, report)
                type_ = c.type or (var.type if var is not None else None)
                unit = c.unit or (var.unit if var is not None else None)
                tables = (sd.units, fmu.units) if fmu is not None else (sd.units,)
                st.ports[(epath, c.name)] = Port((epath, c.name), c, el,
                                                 f"{clabel} connector {c.name!r}", inst, var,
                                                 type_, unit, tables)

    walk(sd.system, ())
    return st

