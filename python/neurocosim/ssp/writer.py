"""Data model -> XML: writing .ssd, .ssv and .ssm with stable formatting.

Stable means: fixed namespace prefixes (ssd, ssc, ssv, ssm - libcosim matches these literally),
namespaces declared on the root, attributes in a fixed order, attributes equal to the schema
default left out, floats as Python's shortest round-trip repr (INF/-INF/NaN as in xs:double),
two-space indentation, a double-quoted XML declaration and a final newline. Hence
write -> read -> write gives the same bytes. Everything written is checked against the SSP 1.0
XSDs first (``validate=True``), so a model that the schema would refuse is never written.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Iterable, List, Optional, Sequence, Tuple, Union

from lxml import etree

from .schema import NS, validate as _xsd_validate
from .model import (BASE_UNIT_EXPONENTS, FMU_MIME, META_ATTRIBUTES, SSM_MIME, SSV_MIME, Component,
                    Connection, Connector, Enumeration, LinearTransformation, MappingTransformation,
                    ParameterBinding, ParameterMapping, ParameterSet, System,
                    SystemDescription, Transformation, Unit)

XML_DECLARATION = b'<?xml version="1.0" encoding="UTF-8"?>\n'


def fmt_float(x: float) -> str:
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(x)


def fmt_bool(b: bool) -> str:
    return "true" if b else "false"


def fmt_value(type_: str, value: Any) -> str:
    if type_ == "Real":
        return fmt_float(value)
    if type_ == "Integer":
        if isinstance(value, bool) or int(value) != value:
            raise ValueError(f"Integer value expected, got {value!r}")
        return str(int(value))
    if type_ == "Boolean":
        if not isinstance(value, bool):
            raise ValueError(f"Boolean value expected, got {value!r}")
        return fmt_bool(value)
    if type_ == "Binary":
        return bytes(value).hex().upper()
    return str(value)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _el(parent, prefix: str, tag: str, attrs: Sequence[Tuple[str, Optional[str]]] = ()):
    """A (sub)element with the attributes whose value is not None, in the given order."""
    e = etree.SubElement(parent, _q(prefix, tag))
    for k, v in attrs:
        if v is not None:
            e.set(k, v)
    return e


def _meta_attrs(meta) -> List[Tuple[str, Optional[str]]]:
    return [(k, meta.get(k)) for k in META_ATTRIBUTES]


def _serialize(root) -> bytes:
    etree.indent(root, space="  ")
    return XML_DECLARATION + etree.tostring(root, encoding="UTF-8", xml_declaration=False) + b"\n"


def _root(prefix: str, tag: str, used: Iterable[str], attrs) -> etree._Element:
    nsmap = {p: NS[p] for p in ("ssc", "ssd", "ssv", "ssm") if p in set(used) | {prefix, "ssc"}}
    root = etree.Element(_q(prefix, tag), nsmap=nsmap)
    for k, v in attrs:
        if v is not None:
            root.set(k, v)
    return root


# ---- common

def _units(parent, prefix: str, units: Sequence[Unit]) -> None:
    if not units:
        return
    box = _el(parent, prefix, "Units")
    for u in units:
        ue = _el(box, "ssc", "Unit", [("name", u.name), ("description", u.description)])
        bu = u.base_unit
        attrs = [(k, str(getattr(bu, k)) if getattr(bu, k) else None) for k in BASE_UNIT_EXPONENTS]
        attrs += [("factor", fmt_float(bu.factor) if bu.factor != 1.0 else None),
                  ("offset", fmt_float(bu.offset) if bu.offset != 0.0 else None)]
        _el(ue, "ssc", "BaseUnit", attrs)


def _enumerations(parent, prefix: str, enums: Sequence[Enumeration]) -> None:
    if not enums:
        return
    box = _el(parent, prefix, "Enumerations")
    for en in enums:
        ee = _el(box, "ssc", "Enumeration", [("name", en.name), ("description", en.description)])
        for item in en.items:
            _el(ee, "ssc", "Item", [("name", item.name), ("value", str(int(item.value)))])


def _transformation(parent, t: Optional[Transformation]) -> None:
    if t is None:
        return
    if isinstance(t, LinearTransformation):
        _el(parent, "ssc", "LinearTransformation",
            [("factor", fmt_float(t.factor) if t.factor != 1.0 else None),
             ("offset", fmt_float(t.offset) if t.offset != 0.0 else None)])
        return
    if not isinstance(t, MappingTransformation) or t.type not in ("Boolean", "Integer", "Enumeration"):
        raise ValueError(f"unknown transformation {t!r}")
    me = _el(parent, "ssc", f"{t.type}MappingTransformation")
    conv = {"Boolean": fmt_bool, "Integer": lambda v: str(int(v)), "Enumeration": str}[t.type]
    for s, g in t.entries:
        _el(me, "ssc", "MapEntry", [("source", conv(s)), ("target", conv(g))])


# ---- ssv

def _parameter_set(parent, ps: ParameterSet, as_root: bool = False):
    attrs = [("version", ps.version), ("name", ps.name), ("description", ps.description)] + \
        _meta_attrs(ps.meta)
    if as_root:
        el = _root("ssv", "ParameterSet", ("ssv",), attrs)
    else:
        el = _el(parent, "ssv", "ParameterSet", attrs)
    params = _el(el, "ssv", "Parameters")
    for p in ps.parameters:
        pe = _el(params, "ssv", "Parameter", [("name", p.name), ("description", p.description)])
        attrs = [("value", fmt_value(p.type, p.value))]
        if p.type == "Real":
            attrs.append(("unit", p.unit))
        elif p.type == "Enumeration":
            attrs.append(("name", p.enumeration))
        elif p.type == "Binary":
            attrs.insert(0, ("mime-type", p.mime_type))
        elif p.type not in ("Integer", "Boolean", "String"):
            raise ValueError(f"parameter {p.name!r}: unknown type {p.type!r}")
        _el(pe, "ssv", p.type, attrs)
    _enumerations(el, "ssv", ps.enumerations)
    _units(el, "ssv", ps.units)
    return el


def ssv_bytes(ps: ParameterSet, validate: bool = True) -> bytes:
    """The .ssv file of `ps`."""
    root = _parameter_set(None, ps, as_root=True)
    return _finish(root, validate, f"ParameterSet {ps.name!r}")


# ---- ssm

def _parameter_mapping(parent, pm: ParameterMapping, as_root: bool = False):
    attrs = [("version", pm.version), ("description", pm.description)] + _meta_attrs(pm.meta)
    if as_root:
        el = _root("ssm", "ParameterMapping", ("ssm",), attrs)
    else:
        el = _el(parent, "ssm", "ParameterMapping", attrs)
    for m in pm.entries:
        me = _el(el, "ssm", "MappingEntry",
                 [("source", m.source), ("target", m.target), ("description", m.description),
                  ("suppressUnitConversion", "true" if m.suppress_unit_conversion else None)])
        _transformation(me, m.transformation)
    return el


def ssm_bytes(pm: ParameterMapping, validate: bool = True) -> bytes:
    """The .ssm file of `pm`."""
    return _finish(_parameter_mapping(None, pm, as_root=True), validate, "ParameterMapping")


# ---- ssd

def _connectors(parent, connectors: Sequence[Connector]) -> None:
    if not connectors:
        return
    box = _el(parent, "ssd", "Connectors")
    for c in connectors:
        ce = _el(box, "ssd", "Connector", [("name", c.name), ("kind", c.kind),
                                           ("description", c.description)])
        if c.type is None:
            continue
        if c.type == "Real":
            _el(ce, "ssc", "Real", [("unit", c.unit)])
        elif c.type == "Enumeration":
            _el(ce, "ssc", "Enumeration", [("name", c.enumeration)])
        elif c.type == "Binary":
            _el(ce, "ssc", "Binary", [("mime-type", c.mime_type)])
        else:
            _el(ce, "ssc", c.type)


def _bindings(parent, bindings: Sequence[ParameterBinding]) -> None:
    if not bindings:
        return
    box = _el(parent, "ssd", "ParameterBindings")
    for b in bindings:
        be = _el(box, "ssd", "ParameterBinding",
                 [("type", b.type if b.type != SSV_MIME else None), ("source", b.source),
                  ("sourceBase", b.source_base if b.source_base != "SSD" else None),
                  ("prefix", b.prefix or None), ("description", b.description)])
        if b.source is None:
            if b.parameter_set is None:
                raise ValueError("a ParameterBinding needs a source or an inline parameter_set")
            values = _el(be, "ssd", "ParameterValues")
            _parameter_set(values, b.parameter_set)
        if b.mapping_source is not None or b.mapping is not None:
            me = _el(be, "ssd", "ParameterMapping",
                     [("type", b.mapping_type if b.mapping_type != SSM_MIME else None),
                      ("source", b.mapping_source),
                      ("sourceBase", b.mapping_source_base if b.mapping_source_base != "SSD" else None)])
            if b.mapping_source is None:
                _parameter_mapping(me, b.mapping)


def _connections(parent, connections: Sequence[Connection]) -> None:
    if not connections:
        return
    box = _el(parent, "ssd", "Connections")
    for c in connections:
        ce = _el(box, "ssd", "Connection",
                 [("startElement", c.start_element), ("startConnector", c.start_connector),
                  ("endElement", c.end_element), ("endConnector", c.end_connector),
                  ("suppressUnitConversion", "true" if c.suppress_unit_conversion else None),
                  ("description", c.description)])
        _transformation(ce, c.transformation)


def _component(parent, c: Component) -> None:
    ce = _el(parent, "ssd", "Component",
             [("name", c.name), ("type", c.type or FMU_MIME), ("source", c.source),
              ("implementation", c.implementation if c.implementation != "any" else None),
              ("description", c.description)])
    _connectors(ce, c.connectors)
    _bindings(ce, c.parameter_bindings)


def _system(parent, s: System) -> None:
    se = _el(parent, "ssd", "System", [("name", s.name), ("description", s.description)])
    _connectors(se, s.connectors)
    _bindings(se, s.parameter_bindings)
    if s.elements:
        box = _el(se, "ssd", "Elements")
        for e in s.elements:
            if isinstance(e, Component):
                _component(box, e)
            elif isinstance(e, System):
                _system(box, e)
            else:
                raise ValueError(f"unknown element {e!r}")
    _connections(se, s.connections)


def _uses(sd: SystemDescription) -> set:
    used = {"ssd", "ssc"}

    def walk(el):
        for b in el.parameter_bindings:
            if b.source is None and b.parameter_set is not None:
                used.add("ssv")
            if b.mapping_source is None and b.mapping is not None:
                used.add("ssm")
        if isinstance(el, System):
            for e in el.elements:
                walk(e)
    walk(sd.system)
    return used


def ssd_bytes(sd: SystemDescription, validate: bool = True) -> bytes:
    """The SystemStructure.ssd of `sd`."""
    root = _root("ssd", "SystemStructureDescription", _uses(sd),
                 [("version", sd.version), ("name", sd.name), ("description", sd.description)]
                 + _meta_attrs(sd.meta))
    _system(root, sd.system)
    _enumerations(root, "ssd", sd.enumerations)
    _units(root, "ssd", sd.units)
    de = sd.default_experiment
    if de is not None:
        _el(root, "ssd", "DefaultExperiment",
            [("startTime", None if de.start_time is None else fmt_float(de.start_time)),
             ("stopTime", None if de.stop_time is None else fmt_float(de.stop_time))])
    return _finish(root, validate, f"SystemStructureDescription {sd.name!r}")


# ---- output

def _finish(root, validate: bool, what: str) -> bytes:
    data = _serialize(root)
    if validate:
        from .xml_safe import parse_xml

        _xsd_validate(parse_xml(data, f"<{what} being written>"), f"<{what} being written>")
    return data


def _write(data: bytes, path: Union[str, Path]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


def write_ssd(sd: SystemDescription, path: Union[str, Path], validate: bool = True) -> Path:
    """Write `sd` as an .ssd file (only the SSD: see `save_ssp` for the referenced files)."""
    return _write(ssd_bytes(sd, validate), path)


def write_ssv(ps: ParameterSet, path: Union[str, Path], validate: bool = True) -> Path:
    """Write a parameter set as an .ssv file."""
    return _write(ssv_bytes(ps, validate), path)


def write_ssm(pm: ParameterMapping, path: Union[str, Path], validate: bool = True) -> Path:
    """Write a parameter mapping as an .ssm file."""
    return _write(ssm_bytes(pm, validate), path)
