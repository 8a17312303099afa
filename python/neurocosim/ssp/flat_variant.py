"""A "flat" variant of a system for engines with partial SSP support (libcosim, Ecos, fmpy).

Measured with libcosimpy 0.0.6 and ecospy 0.7.2: libcosim rejects connections to system-level connectors, reads only the first
ParameterBinding of a component and ignores mappings and prefixes; Ecos fails on system-level
connectors; fmpy.ssp ignores bindings and transformations altogether. `flat_variant` turns any
system we can resolve into one these engines read the same way as our master:

* one level: every FMU instance becomes a component of the top-level system, named by its
  hierarchical name with "." replaced by `separator` ("plant.column" -> "plant_column");
* component-to-component connections only, each with the total factor/offset of the resolved
  path as one ssc:LinearTransformation; where the end units differ the unit conversion is
  folded into it and ``suppressUnitConversion="true"`` is set, so an engine that converts units
  and one that does not both get the same value (mapping transformations are kept);
* every connector typed (ssc:Real with the FMU's unit, ...; libcosim requires a type); input
  connectors only where connected (fmpy.ssp fails on, or mis-wires, an unconnected input);
* parameter values: one ParameterBinding per component holding the final values (after
  prefixes, mappings, unit conversions, transformations and precedence), inline or as one .ssv
  per component (`bindings="ssv"`), without prefix or mapping; every set has the same name
  (`parameter_set_name`), so Ecos applies them all with one ``init(parameter_set=...)``;
* no system-level connectors: top-level outputs are dropped (read the FMU variables instead),
  top-level inputs only survive through their bound values.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

from .flatten import FlatSystem, flatten
from .model import (Component, Connection, Connector, DefaultExperiment, LinearTransformation,
                    MappingTransformation, Parameter, ParameterBinding, ParameterSet, System,
                    SystemDescription, Unit)
from .units import find_unit


def flat_variant(sd: SystemDescription, bindings: str = "inline", separator: str = "_",
                 ssv_dir: str = "resources", parameter_set_name: str = "initialValues",
                 flat: Optional[FlatSystem] = None) -> Tuple[SystemDescription, Dict[str, ParameterSet]]:
    """The flat variant of `sd` and the .ssv files it references ({uri: ParameterSet}).

    bindings: "inline" (ssv:ParameterSet inside the SSD) or "ssv" (``<ssv_dir>/<component>.ssv``).
    parameter_set_name: the name of every component's parameter set - Ecos applies bindings
    only as named parameter sets, ``EcosSimulation.init(parameter_set=parameter_set_name)``.
    Raises `SSPValidationError` if `sd` has errors.
    """
    if bindings not in ("inline", "ssv"):
        raise ValueError(f"bindings must be 'inline' or 'ssv', not {bindings!r}")
    flat = flat or flatten(sd)
    names = {i.name: i.name.replace(".", separator) for i in flat.instances}
    if len(set(names.values())) != len(names):
        raise ValueError(f"instance names collide after replacing '.' by {separator!r}: "
                         f"{sorted(names.values())}")
    files: Dict[str, ParameterSet] = {}
    used_units: Dict[str, Unit] = {}
    components: List[Component] = []
    # which variables need connectors
    needed: Dict[str, List[str]] = {i.name: [] for i in flat.instances}
    for c in flat.connections:
        for inst, var in ((c.start_instance, c.start_variable), (c.end_instance, c.end_variable)):
            if var not in needed[inst]:
                needed[inst].append(var)
    for inst in flat.instances:
        comp = inst.component
        connectors: List[Connector] = []
        # inputs only where connected: fmpy.ssp fails on (or mis-wires) an unconnected input
        declared = [c.name for c in comp.connectors
                    if c.kind != "input" or c.name in needed[inst.name]]
        for var_name in declared + [v for v in needed[inst.name] if v not in declared]:
            original = comp.connector(var_name)
            var = inst.fmu.variables.get(var_name) if inst.fmu else None
            type_ = (original.type if original else None) or (var.type if var else None)
            unit = (original.unit if original else None) or (var.unit if var else None)
            kind = original.kind if original else var.kind
            if unit:
                u = find_unit(unit, sd.units, inst.fmu.units if inst.fmu else None)
                if u is not None:
                    used_units.setdefault(unit, u)
                else:
                    unit = None               # no definition to ship: leave the unit out
            connectors.append(Connector(var_name, kind, type_, unit if type_ == "Real" else None,
                                        original.enumeration if original else None,
                                        original.mime_type if original else None,
                                        original.description if original else None))
        pbs: List[ParameterBinding] = []
        values = flat.bound.get(inst.name, {})
        if values:
            ps = ParameterSet(parameter_set_name,
                              [Parameter(var, bv.type, bv.value) for var, bv in values.items()])
            if bindings == "inline":
                pbs.append(ParameterBinding(parameter_set=ps))
            else:
                uri = f"{ssv_dir.rstrip('/')}/{names[inst.name]}.ssv"
                files[uri] = ps
                pbs.append(ParameterBinding(parameter_set=ps, source=uri))
        components.append(Component(names[inst.name], comp.source, comp.type, comp.implementation,
                                    connectors, pbs, comp.description))
    connections: List[Connection] = []
    for c in flat.connections:
        transformation = None
        if c.mapping is not None:
            transformation = MappingTransformation(c.type, list(c.mapping.items()))
        elif c.factor != 1.0 or c.offset != 0.0:
            transformation = LinearTransformation(c.factor, c.offset)
        suppress = bool(c.start_unit and c.end_unit and c.start_unit != c.end_unit)
        connections.append(Connection(names[c.start_instance], c.start_variable,
                                      names[c.end_instance], c.end_variable, transformation,
                                      suppress))
    de = sd.default_experiment
    out = SystemDescription(
        sd.name, System(sd.system.name, components, [], connections, [], sd.system.description),
        units=[used_units[k] for k in used_units], enumerations=list(sd.enumerations),
        default_experiment=None if de is None else DefaultExperiment(de.start_time, de.stop_time),
        version=sd.version, description=sd.description, meta=dict(sd.meta))
    out.base_dir, out.contained, out.file = sd.base_dir, sd.contained, sd.file
    return out, files
