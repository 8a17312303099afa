"""The flattened view a master needs: FMU instances, resolved connections, parameter values.

`flatten(sd)` resolves a (possibly hierarchical) `SystemDescription`:

**Connections.** Each ssd:Connection is oriented by the kinds of its connectors (SSP 1.0):
between elements an output/calculatedParameter feeds an input/parameter; between a system's
own connector and an element connector the kinds must be equal (a system input feeds inside, an
inside output feeds the system output). Chains through sub-system connectors are followed from
every component output to every component input, composing on each hop first the unit
conversion (unless ``suppressUnitConversion``) and then the LinearTransformation:
``target = factor * convert(source) + offset``. A system connector without a unit passes the
unit through. The result is one `ResolvedConnection` per (FMU output -> FMU input) pair with
the total factor/offset; Boolean/Integer/Enumeration mapping transformations are composed into
`mapping` (values not in the table pass unchanged). Outputs of the top-level system become
`outputs`; its inputs that feed components become `external_inputs`.

**Parameter values** (SSP 1.0 5.3.4, the ParameterBinding documentation):

1. a binding's names are prefixed with its `prefix`, then mapped by its ParameterMapping
   (an entry's `source` is matched against the prefixed name; unmapped names are used as they
   are), then resolved in the element that holds the binding: in a component they are FMU
   variable names; in a system hierarchical names (``connector``, ``element.variable``,
   ``sub.element.variable``);
2. the value is converted from the parameter's unit to the target's unit (unless the mapping
   entry suppresses unit conversion) and then transformed by the mapping entry's transformation;
3. a value bound to a system connector flows along that connector's connections (with their
   conversions and transformations) to the FMU variables it reaches;
4. precedence: a binding at a higher level of the hierarchy wins over one at a lower level (the
   system over its sub-systems and components); at the same element a later binding wins over
   an earlier one, and a later parameter over an earlier one in the same set;
5. names that match no variable are ignored (reported as `UnmatchedParameterWarning`); a value
   for a variable that may not be set (constant, calculated output, ...) is a `BindingError`.

**Inputs.** An FMU input that is not the target of a connection (or of an external input), has
no bound value and no start value in the modelDescription is an `UnconnectedInputError`.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

from .checks import (ComponentInstance, Port, PortKey, Structure, _Reporter, analyse_structure,
                     element_label)
from .errors import (BindingError, ConnectionKindError, MissingResourceError, MultipleSourcesError,
                     SSPError, SSPValidationError, TypeMismatchError, UnconnectedInputError,
                     UnitMismatchError, UnknownConnectorError, UnknownElementError,
                     UnmatchedParameterWarning, errors_only)
from .model import (Component, Connection, LinearTransformation, MappingTransformation,
                    ParameterSet, System, SystemDescription, Unit)
from .paths import resolve_uri
from .units import IDENTITY, Affine, unit_conversion

_SOURCE_KINDS_OUTSIDE = ("output", "calculatedParameter")   # element connector seen from outside
_SOURCE_KINDS_INSIDE = ("input", "parameter")               # a system's own connector, inside
_SIGNAL = {"input": "signal", "output": "signal", "parameter": "parameter",
           "calculatedParameter": "parameter"}


# ---- the flattened view

@dataclass
class ResolvedConnection:
    """FMU output (start) -> FMU input (end): end = factor * start + offset (or `mapping`)."""
    start_instance: str
    start_variable: str
    end_instance: str
    end_variable: str
    type: Optional[str]
    factor: float = 1.0
    offset: float = 0.0
    start_unit: Optional[str] = None
    end_unit: Optional[str] = None
    mapping: Optional[Dict[Any, Any]] = None
    via: List[str] = field(default_factory=list)     # the ssd:Connections followed

    def apply(self, value):
        if self.mapping is not None:
            return self.mapping.get(value, value)
        if self.type in (None, "Real"):
            return self.factor * value + self.offset
        return value


@dataclass
class OutputAlias:
    """A top-level system connector fed by an FMU variable (or feeding FMU variables)."""
    connector: str
    instance: str
    variable: str
    factor: float = 1.0
    offset: float = 0.0
    mapping: Optional[Dict[Any, Any]] = None


@dataclass
class BoundValue:
    value: Any
    type: str
    origin: str                      # where it came from, for messages and reports
    level: int                       # depth of the binding's element (0 = top-level system)
    seq: int                         # order of application


@dataclass
class FlatSystem:
    name: str
    instances: List[ComponentInstance]
    connections: List[ResolvedConnection]
    parameters: Dict[str, Dict[str, Any]]            # instance -> variable -> value
    bound: Dict[str, Dict[str, BoundValue]]          # the same with origins
    outputs: Dict[str, OutputAlias]
    external_inputs: Dict[str, List[OutputAlias]]
    start_time: Optional[float]
    stop_time: Optional[float]
    problems: List[SSPError]

    def instance(self, name: str) -> ComponentInstance:
        return next(i for i in self.instances if i.name == name)

    def connections_to(self, instance: str) -> List[ResolvedConnection]:
        return [c for c in self.connections if c.end_instance == instance]


# ---- resolution

def compose_mappings(first: Optional[Dict[Any, Any]], then: Dict[Any, Any]) -> Dict[Any, Any]:
    """The value table of applying `first`, then `then` (values not in a table pass unchanged)."""
    if first is None:
        return dict(then)
    out = {k: then.get(v, v) for k, v in first.items()}
    for k, v in then.items():
        out.setdefault(k, v)
    return out


@dataclass
class _Edge:
    src: PortKey
    dst: PortKey
    connection: Connection
    system_label: str


@dataclass
class _Carry:
    """A value travelling along connections: value_here = affine(value_at_start)."""
    type: Optional[str]
    unit: Optional[str]
    tables: Tuple[Sequence[Unit], ...]
    affine: Affine = IDENTITY
    mapping: Optional[Dict[Any, Any]] = None
    via: Tuple[str, ...] = ()


class _Resolver:
    def __init__(self, sd: SystemDescription, st: Structure, problems: List[SSPError]):
        self.sd = sd
        self.st = st
        self.problems = problems
        self.report = _Reporter(sd, problems)
        self.edges_from: Dict[PortKey, List[_Edge]] = defaultdict(list)
        self.edges_to: Dict[PortKey, List[_Edge]] = defaultdict(list)
        self.reported = set()
        self.connections: List[ResolvedConnection] = []
        self.outputs: Dict[str, OutputAlias] = {}
        self.external_inputs: Dict[str, List[OutputAlias]] = {}
        self.connected: set = set()                # (instance, variable) fed by a connection
        self.candidates: Dict[Tuple[str, str], List[BoundValue]] = defaultdict(list)
        self.seq = 0

    # -- edges
    def build_edges(self) -> None:
        for path, system in self.st.systems.items():
            slabel = element_label(system, path) if path else f"System {system.name!r}"
            for c in system.connections:
                where = f"{c.label} in {slabel}"
                ends = []
                for elem, conn in ((c.start_element, c.start_connector),
                                   (c.end_element, c.end_connector)):
                    if elem is None:
                        port = self.st.ports.get((path, conn))
                        if port is None:
                            self.report(UnknownConnectorError, f"{slabel} has no connector {conn!r}",
                                        where, c.line)
                    else:
                        el = system.element(elem)
                        if el is None:
                            self.report(UnknownElementError, f"{slabel} has no element {elem!r}",
                                        where, c.line)
                            port = None
                        else:
                            port = self.st.ports.get((path + (elem,), conn))
                            if port is None:
                                kind = "Component" if isinstance(el, Component) else "System"
                                self.report(UnknownConnectorError, f"{kind} {elem!r} has no "
                                            f"connector {conn!r}", where, c.line)
                    ends.append((elem, port))
                if any(p is None for _, p in ends):
                    continue
                roles = []
                for elem, port in ends:
                    kind = port.connector.kind
                    src = kind in (_SOURCE_KINDS_INSIDE if elem is None else _SOURCE_KINDS_OUTSIDE)
                    roles.append(src)
                (e1, p1), (e2, p2) = ends
                k1, k2 = p1.connector.kind, p2.connector.kind
                if "inout" in (k1, k2):
                    continue                      # reported by the structure checks
                ok = roles[0] != roles[1] and _SIGNAL[k1] == _SIGNAL[k2]
                if ok and (e1 is None) != (e2 is None):
                    ok = k1 == k2                 # system <-> element: kinds must match
                if not ok:
                    self.report(ConnectionKindError,
                                f"connector kinds {k1!r} -> {k2!r} do not connect: between elements "
                                f"an output feeds an input (calculatedParameter -> parameter); "
                                f"between a system connector and an element connector the kinds "
                                f"must be equal", where, c.line)
                    continue
                src, dst = (p1, p2) if roles[0] else (p2, p1)
                edge = _Edge(src.key, dst.key, c, slabel)
                self.edges_from[src.key].append(edge)
                self.edges_to[dst.key].append(edge)
                self.check_edge(edge, src, dst, where)
        for key, edges in self.edges_to.items():
            if len(edges) > 1:
                port = self.st.ports[key]
                self.report(MultipleSourcesError,
                            f"target of {len(edges)} connections ("
                            + "; ".join(e.connection.label for e in edges)
                            + "): an input or parameter takes exactly one source",
                            port.label, edges[1].connection.line)

    def check_edge(self, edge: _Edge, src: Port, dst: Port, where: str) -> None:
        c = edge.connection
        if src.type and dst.type and src.type != dst.type:
            self.reported.add((id(c), "type"))
            self.report(TypeMismatchError, f"type {src.type} of {src.label} does not match type "
                        f"{dst.type} of {dst.label}", where, c.line)
        t = c.transformation
        ty = src.type or dst.type
        if isinstance(t, LinearTransformation) and ty not in (None, "Real"):
            self.reported.add((id(c), "transformation"))
            self.report(TypeMismatchError, f"a LinearTransformation needs Real connectors, not {ty}",
                        where, c.line)
        if isinstance(t, MappingTransformation) and ty is not None and t.type != ty:
            self.reported.add((id(c), "transformation"))
            self.report(TypeMismatchError, f"a {t.type}MappingTransformation on a {ty} connection",
                        where, c.line)
        if not c.suppress_unit_conversion and src.unit and dst.unit and ty in (None, "Real"):
            conv, reason = unit_conversion(src.unit, dst.unit, src.unit_tables, dst.unit_tables)
            if conv is None:
                self.reported.add((id(c), "unit"))
                self.report(UnitMismatchError, f"{src.label} -> {dst.label}: {reason}", where, c.line)

    # -- travelling along edges
    def hop(self, carry: _Carry, edge: _Edge, dst: Port) -> Optional[_Carry]:
        c = edge.connection
        where = f"{c.label} in {edge.system_label}"
        if carry.type and dst.type and carry.type != dst.type:
            if (id(c), "type") not in self.reported:
                self.reported.add((id(c), "type"))
                self.report(TypeMismatchError, f"a {carry.type} value reaches {dst.label} of type "
                            f"{dst.type}", where, c.line)
            return None
        affine = carry.affine
        if not c.suppress_unit_conversion and (carry.type or dst.type) in (None, "Real"):
            conv, reason = unit_conversion(carry.unit, dst.unit, carry.tables, dst.unit_tables)
            if conv is None:
                if (id(c), "unit") not in self.reported:
                    self.reported.add((id(c), "unit"))
                    self.report(UnitMismatchError, f"a value in {carry.unit!r} reaches {dst.label}: "
                                f"{reason}", where, c.line)
                return None
            affine = affine.then(conv)
        mapping = carry.mapping
        t = c.transformation
        if isinstance(t, LinearTransformation):
            if (id(c), "transformation") in self.reported:
                return None
            affine = affine.then(Affine(t.factor, t.offset))
        elif isinstance(t, MappingTransformation):
            if (id(c), "transformation") in self.reported:
                return None
            mapping = compose_mappings(mapping, t.as_dict())
        unit = dst.unit or carry.unit
        tables = dst.unit_tables if dst.unit else carry.tables
        return _Carry(carry.type or dst.type, unit, tables, affine, mapping,
                      carry.via + (f"{c.label} in {edge.system_label}",))

    def travel(self, key: PortKey, carry: _Carry, seen: frozenset):
        """Yield (component port, carry) for every FMU variable reached downstream of `key`."""
        for edge in self.edges_from.get(key, ()):
            if edge.dst in seen:
                continue
            dst = self.st.ports[edge.dst]
            nxt = self.hop(carry, edge, dst)
            if nxt is None:
                continue
            if dst.is_component:
                yield dst, nxt
            else:
                if edge.dst[0] == () and dst.connector.kind in ("output", "calculatedParameter"):
                    yield dst, nxt                # a top-level output: an alias
                yield from self.travel(edge.dst, nxt, seen | {edge.dst})

    def resolve_connections(self) -> None:
        for key, port in self.st.ports.items():
            if port.is_component and port.connector.kind in _SOURCE_KINDS_OUTSIDE:
                start = _Carry(port.type, port.unit, port.unit_tables)
                for dst, carry in self.travel(key, start, frozenset({key})):
                    if dst.is_component:
                        self.connected.add((dst.instance.name, dst.connector.name))
                        self.connections.append(ResolvedConnection(
                            port.instance.name, port.connector.name, dst.instance.name,
                            dst.connector.name, carry.type, carry.affine.factor,
                            carry.affine.offset, port.unit, dst.unit, carry.mapping,
                            list(carry.via)))
                    else:
                        self.outputs[dst.connector.name] = OutputAlias(
                            dst.connector.name, port.instance.name, port.connector.name,
                            carry.affine.factor, carry.affine.offset, carry.mapping)
            elif not port.is_component and key[0] == () and \
                    port.connector.kind in _SOURCE_KINDS_INSIDE:
                start = _Carry(port.type, port.unit, port.unit_tables)
                targets = []
                for dst, carry in self.travel(key, start, frozenset({key})):
                    if dst.is_component:
                        self.connected.add((dst.instance.name, dst.connector.name))
                        targets.append(OutputAlias(key[1], dst.instance.name, dst.connector.name,
                                                   carry.affine.factor, carry.affine.offset,
                                                   carry.mapping))
                self.external_inputs[key[1]] = targets

    # -- parameter bindings
    def _load(self, b, where: str, line) -> Tuple[Optional[ParameterSet], Optional[Any]]:
        ps, pm = b.parameter_set, b.mapping
        if ps is None and b.source is not None:
            ps = self._reload(b.source, where, line, "parameter values (.ssv)", ssv=True)
        if b.mapping_source is not None and pm is None:
            pm = self._reload(b.mapping_source, where, line, "parameter mapping (.ssm)", ssv=False)
        return ps, pm

    def _reload(self, uri: str, where: str, line, what: str, ssv: bool):
        try:
            path = resolve_uri(uri, self.sd.base_dir, self.sd.contained, self.sd.file, where, line)
        except SSPError as exc:
            self.problems.append(exc)
            return None
        if not path.is_file():
            self.report(MissingResourceError, f"{what} {uri!r} not found"
                        + (" in the SSP" if self.sd.contained else f" ({path})"), where, line)
            return None
        from .reader import read_ssm, read_ssv          # a file that appeared after reading
        try:
            return read_ssv(path, display_name=uri) if ssv else read_ssm(path, display_name=uri)
        except SSPError as exc:
            self.problems.append(exc)
            return None

    def _lookup(self, element, path: Tuple[str, ...], name: str):
        """(port, fmu-instance, variable) for `name` in `element`, or None."""
        if isinstance(element, Component):
            inst = self.st.instances.get(path)
            if inst is None:
                return None
            if inst.fmu is not None:
                var = inst.fmu.variables.get(name)
                return None if var is None else ("var", inst, var)
            port = self.st.ports.get((path, name))
            return None if port is None else ("unknown", inst, None)
        port = self.st.ports.get((path, name))
        if port is not None:
            return ("port", port, None)
        best = None
        for el in element.elements:
            if name.startswith(el.name + ".") and (best is None or len(el.name) > len(best.name)):
                best = el
        if best is None:
            return None
        return self._lookup(best, path + (best.name,), name[len(best.name) + 1:])

    def resolve_bindings(self) -> None:
        def walk(element, path: Tuple[str, ...]):
            label = element_label(element, path) if path else f"System {element.name!r}"
            level = len(path)
            for i, b in enumerate(element.parameter_bindings, 1):
                where = f"{label} ParameterBinding {i}"
                ps, pm = self._load(b, where, b.line)
                if ps is None:
                    continue
                file = b.source or self.sd.file
                entries = defaultdict(list)
                if pm is not None:
                    for e in pm.entries:
                        entries[e.source].append(e)
                for p in ps.parameters:
                    name = (b.prefix or "") + p.name
                    targets = [(e.target, e.transformation, e.suppress_unit_conversion)
                               for e in entries.get(name, [])] or [(name, None, False)]
                    for target, transformation, suppress in targets:
                        self.seq += 1
                        self.apply(element, path, label, level, target, p, ps, transformation,
                                   suppress, f"{file}: Parameter {p.name!r} ({where})", where,
                                   file)
            if isinstance(element, System):
                for el in element.elements:
                    walk(el, path + (el.name,))
        walk(self.sd.system, ())

    def apply(self, element, path, label, level, target, p, ps, transformation, suppress,
              origin, where, file) -> None:
        found = self._lookup(element, path, target)
        if found is None:
            self.report(UnmatchedParameterWarning, f"parameter {target!r} (from {p.name!r}) matches "
                        f"no variable or connector of {label}; ignored", where, p.line, file=file)
            return
        kind, obj, var = found
        if kind == "unknown":
            return                                  # FMU unreadable: already reported
        if kind == "var":
            inst = obj
            tables = (ps.units, self.sd.units, inst.fmu.units)
            carry = self.convert(p, var.type, var.unit, tables, (inst.fmu.units, self.sd.units),
                                 transformation, suppress, where, file, f"variable {var.name!r}")
            if carry is None:
                return
            self.bind(inst, var, carry, p, origin, level, where, file)
            return
        port: Port = obj
        if port.connector.kind not in _SOURCE_KINDS_INSIDE and not port.is_component:
            self.report(BindingError, f"parameter {p.name!r} is bound to {port.label} of kind "
                        f"{port.connector.kind!r}: only system input and parameter connectors pass "
                        f"a value on", where, p.line, file=file)
            return
        carry = self.convert(p, port.type, port.unit, (ps.units, self.sd.units), port.unit_tables,
                             transformation, suppress, where, file, port.label)
        if carry is None:
            return
        start = _Carry(port.type or p.type, port.unit or p.unit,
                       port.unit_tables if port.unit else (ps.units, self.sd.units))
        reached = False
        for dst, c in self.travel(port.key, start, frozenset({port.key})):
            if not dst.is_component or dst.connector.kind not in ("input", "parameter"):
                continue
            reached = True
            value = carry[0]
            if c.mapping is not None:
                value = c.mapping.get(value, value)
            elif (c.type or p.type) == "Real":
                value = c.affine(value)
            if dst.variable is None:
                continue
            self.bind(dst.instance, dst.variable, (value, carry[1]), p,
                      f"{origin} via {port.label}", level, where, file)
        if not reached:
            self.report(UnmatchedParameterWarning, f"parameter {p.name!r} is bound to {port.label}, "
                        f"which feeds no FMU variable; ignored", where, p.line, file=file)

    def convert(self, p, target_type, target_unit, from_tables, to_tables, transformation,
                suppress, where, file, what):
        """The value of parameter `p` for a target of type/unit; None after reporting a problem."""
        if target_type is not None and p.type != target_type:
            self.report(TypeMismatchError, f"parameter {p.name!r} of type {p.type} cannot set "
                        f"{what} of type {target_type}", where, p.line, file=file)
            return None
        value = p.value
        if p.type == "Real" and not suppress and p.unit and target_unit and p.unit != target_unit:
            conv, reason = unit_conversion(p.unit, target_unit, from_tables, to_tables)
            if conv is None:
                self.report(UnitMismatchError, f"parameter {p.name!r}: {reason}", where, p.line,
                            file=file)
                return None
            value = conv(value)
        if isinstance(transformation, LinearTransformation):
            if p.type != "Real":
                self.report(TypeMismatchError, f"parameter {p.name!r}: a LinearTransformation needs "
                            f"a Real parameter, not {p.type}", where, p.line, file=file)
                return None
            value = transformation.factor * value + transformation.offset
        elif isinstance(transformation, MappingTransformation):
            if transformation.type != p.type:
                self.report(TypeMismatchError, f"parameter {p.name!r}: a {transformation.type}"
                            f"MappingTransformation on a {p.type} parameter", where, p.line,
                            file=file)
                return None
            value = transformation.as_dict().get(value, value)
        return value, p.type

    def bind(self, inst: ComponentInstance, var, carry, p, origin, level, where, file) -> None:
        value, type_ = carry
        if not var.settable:
            self.report(BindingError, f"parameter {p.name!r} cannot set {var.name!r} of "
                        f"{inst.name!r}: causality {var.causality!r}, variability "
                        f"{var.variability!r}, initial {var.initial!r} (only variables with "
                        f"initial exact/approx that are not constant can be set)", where, p.line,
                        file=file)
            return
        self.candidates[(inst.name, var.name)].append(BoundValue(value, type_, origin, level,
                                                                 self.seq))

    def parameters(self):
        values: Dict[str, Dict[str, Any]] = {i.name: {} for i in self.st.instances.values()}
        bound: Dict[str, Dict[str, BoundValue]] = {i.name: {} for i in self.st.instances.values()}
        for (inst, var), cands in self.candidates.items():
            best = min(cands, key=lambda b: (b.level, -b.seq))
            values[inst][var] = best.value
            bound[inst][var] = best
        return values, bound

    # -- inputs
    def check_inputs(self, values) -> None:
        for inst in self.st.instances.values():
            if inst.fmu is None:
                continue
            for var in inst.fmu.inputs:
                if (inst.name, var.name) in self.connected or var.name in values[inst.name]:
                    continue
                if var.start is None:
                    declared = inst.component.connector(var.name)
                    self.report(UnconnectedInputError,
                                f"input {var.name!r} of FMU {inst.component.source!r} is neither "
                                f"connected nor set by a parameter binding, and the FMU gives it no "
                                f"start value", f"Component {inst.name!r} "
                                + (f"connector {var.name!r}" if declared else
                                   f"(input {var.name!r} has no connector)"),
                                declared.line if declared else inst.component.line)


def resolve(sd: SystemDescription, read_fmus: bool = True) -> FlatSystem:
    """Run all checks and resolutions; never raises for semantic problems (see `problems`)."""
    problems: List[SSPError] = []
    st = analyse_structure(sd, problems, read_fmus=read_fmus)
    r = _Resolver(sd, st, problems)
    r.build_edges()
    r.resolve_connections()
    r.resolve_bindings()
    values, bound = r.parameters()
    r.check_inputs(values)
    de = sd.default_experiment
    return FlatSystem(sd.name, list(st.instances.values()), r.connections, values, bound,
                      r.outputs, r.external_inputs,
                      None if de is None else de.start_time, None if de is None else de.stop_time,
                      problems)


def check(sd: SystemDescription) -> List[SSPError]:
    """All semantic problems of `sd` (errors and warnings), in the order found."""
    return resolve(sd).problems


def flatten(sd: SystemDescription, check: bool = True) -> FlatSystem:
    """The flattened view of `sd`; with `check`, raise `SSPValidationError` on any error."""
    flat = resolve(sd)
    if check and errors_only(flat.problems):
        raise SSPValidationError(flat.problems, file=sd.file)
    return flat
