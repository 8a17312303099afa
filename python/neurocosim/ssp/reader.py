"""XML -> data model: reading .ssd, .ssv and .ssm files.

Every file goes through the hardened parser (`xml_safe`) and, unless ``validate=False``, the
SSP 1.0 schema (`schema`). The reader then maps elements to `model` objects; what the model does
not hold (geometry, annotations, graphical elements) is skipped. ParameterBindings that
reference a .ssv (and ParameterMappings that reference a .ssm) are loaded too when the file is
there; a missing one is left as None for the semantic checks to report.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional, Union

from .schema import NS, validate as _xsd_validate
from .errors import SSPError, UnsupportedFeatureError, XMLSyntaxError
from .model import (META_ATTRIBUTES, SSM_MIME, SSV_MIME, TYPES, BaseUnit, Component, Connection,
                    Connector, DefaultExperiment, Enumeration, EnumerationItem,
                    LinearTransformation, MappingEntry, MappingTransformation, Parameter,
                    ParameterBinding, ParameterMapping, ParameterSet, System, SystemDescription,
                    Transformation, Unit)
from .paths import resolve_uri
from .xml_safe import parse_xml_file

SSC, SSD, SSV, SSM = (f"{{{NS[k]}}}" for k in ("ssc", "ssd", "ssv", "ssm"))


# ---- small typed attribute readers

def parse_bool(text: str) -> bool:
    t = text.strip()
    if t in ("true", "1"):
        return True
    if t in ("false", "0"):
        return False
    raise ValueError(f"not an xs:boolean: {text!r}")


def _opt_float(el, name) -> Optional[float]:
    v = el.get(name)
    return None if v is None else float(v)


def _meta(el) -> Dict[str, str]:
    return {k: el.get(k) for k in META_ATTRIBUTES if el.get(k) is not None}


class _Ctx:
    """Where we are: the file name for messages."""

    def __init__(self, file: str):
        self.file = file

    def error(self, cls, msg, el=None, element=None):
        return cls(msg, file=self.file, element=element,
                   line=None if el is None else el.sourceline)


def _typed_value(type_: str, text: str) -> Any:
    if type_ == "Real":
        return float(text)
    if type_ == "Integer":
        return int(text)
    if type_ == "Boolean":
        return parse_bool(text)
    if type_ == "Binary":
        return bytes.fromhex(text)
    return text                                   # String, Enumeration


# ---- common (ssc)

def _read_units(parent, container_tag: str) -> List[Unit]:
    units = []
    box = parent.find(container_tag)
    if box is None:
        return units
    for u in box.findall(f"{SSC}Unit"):
        bu = u.find(f"{SSC}BaseUnit")
        kw = {}
        if bu is not None:
            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                if bu.get(k) is not None:
                    kw[k] = int(bu.get(k))
            for k in ("factor", "offset"):
                if bu.get(k) is not None:
                    kw[k] = float(bu.get(k))
        units.append(Unit(u.get("name"), BaseUnit(**kw), u.get("description"), line=u.sourceline))
    return units


def _read_enumerations(parent, container_tag: str) -> List[Enumeration]:
    out = []
    box = parent.find(container_tag)
    if box is None:
        return out
    for e in box.findall(f"{SSC}Enumeration"):
        items = [EnumerationItem(i.get("name"), int(i.get("value"))) for i in e.findall(f"{SSC}Item")]
        out.append(Enumeration(e.get("name"), items, e.get("description"), line=e.sourceline))
    return out


def _read_transformation(parent) -> Optional[Transformation]:
    lt = parent.find(f"{SSC}LinearTransformation")
    if lt is not None:
        return LinearTransformation(float(lt.get("factor", "1.0")), float(lt.get("offset", "0.0")))
    for type_, conv in (("Boolean", parse_bool), ("Integer", int), ("Enumeration", str)):
        mt = parent.find(f"{SSC}{type_}MappingTransformation")
        if mt is not None:
            return MappingTransformation(type_, [(conv(m.get("source")), conv(m.get("target")))
                                                 for m in mt.findall(f"{SSC}MapEntry")])
    return None


# ---- ssv

def parameter_set_from_element(el, ctx: _Ctx) -> ParameterSet:
    ps = ParameterSet(el.get("name"), version=el.get("version"), description=el.get("description"),
                      meta=_meta(el), line=el.sourceline)
    params = el.find(f"{SSV}Parameters")
    for p in ([] if params is None else params.findall(f"{SSV}Parameter")):
        value_el = next((c for c in p if isinstance(c.tag, str) and c.tag.startswith(SSV)
                         and c.tag[len(SSV):] in TYPES), None)
        if value_el is None:               # the schema forbids this; guard when validate=False
            raise ctx.error(SSPError, "ssv:Parameter without a value element", p,
                            f"Parameter {p.get('name')!r}")
        type_ = value_el.tag[len(SSV):]
        try:
            value = _typed_value(type_, value_el.get("value"))
        except (TypeError, ValueError) as exc:
            raise ctx.error(SSPError, f"bad {type_} value {value_el.get('value')!r}: {exc}", value_el,
                            f"Parameter {p.get('name')!r}") from None
        ps.parameters.append(Parameter(
            p.get("name"), type_, value,
            unit=value_el.get("unit") if type_ == "Real" else None,
            enumeration=value_el.get("name") if type_ == "Enumeration" else None,
            mime_type=value_el.get("mime-type") if type_ == "Binary" else None,
            description=p.get("description"), line=p.sourceline))
    ps.enumerations = _read_enumerations(el, f"{SSV}Enumerations")
    ps.units = _read_units(el, f"{SSV}Units")
    return ps


def _read_root(path: Path, display_name: Optional[str], validate: bool, expected: str):
    name = display_name or str(path)
    tree = parse_xml_file(path, name)
    if validate:
        _xsd_validate(tree, name)
    root = tree.getroot()
    if root.tag != expected:
        raise XMLSyntaxError(f"root element is {root.tag!r}, expected {expected!r}", file=name,
                             line=root.sourceline)
    return root, _Ctx(name)


def read_ssv(path: Union[str, Path], validate: bool = True,
             display_name: Optional[str] = None) -> ParameterSet:
    """Read a .ssv file (ssv:ParameterSet)."""
    root, ctx = _read_root(Path(path), display_name, validate, f"{SSV}ParameterSet")
    return parameter_set_from_element(root, ctx)


# ---- ssm

def parameter_mapping_from_element(el, ctx: _Ctx) -> ParameterMapping:
    pm = ParameterMapping(version=el.get("version"), description=el.get("description"),
                          meta=_meta(el), line=el.sourceline)
    for m in el.findall(f"{SSM}MappingEntry"):
        sup = m.get("suppressUnitConversion")
        pm.entries.append(MappingEntry(m.get("source"), m.get("target"), _read_transformation(m),
                                       parse_bool(sup) if sup is not None else False,
                                       m.get("description"), line=m.sourceline))
    return pm


def read_ssm(path: Union[str, Path], validate: bool = True,
             display_name: Optional[str] = None) -> ParameterMapping:
    """Read a .ssm file (ssm:ParameterMapping)."""
    root, ctx = _read_root(Path(path), display_name, validate, f"{SSM}ParameterMapping")
    return parameter_mapping_from_element(root, ctx)


# ---- ssd

class _SsdReader:
    def __init__(self, ctx: _Ctx, base_dir: Path, contained: bool, validate: bool,
                 load_referenced: bool):
        self.ctx = ctx
        self.base_dir = base_dir
        self.contained = contained
        self.validate = validate
        self.load_referenced = load_referenced

    def _display(self, path: Path) -> str:
        try:
            return path.relative_to(self.base_dir).as_posix()
        except ValueError:
            return str(path)

    def connectors(self, el) -> List[Connector]:
        out = []
        box = el.find(f"{SSD}Connectors")
        for c in ([] if box is None else box.findall(f"{SSD}Connector")):
            type_el = next((t for t in c if isinstance(t.tag, str) and t.tag.startswith(SSC)
                            and t.tag[len(SSC):] in TYPES), None)
            type_ = None if type_el is None else type_el.tag[len(SSC):]
            out.append(Connector(
                c.get("name"), c.get("kind"), type_,
                unit=type_el.get("unit") if type_ == "Real" else None,
                enumeration=type_el.get("name") if type_ == "Enumeration" else None,
                mime_type=type_el.get("mime-type") if type_ == "Binary" else None,
                description=c.get("description"), line=c.sourceline))
        return out

    def bindings(self, el, owner: str) -> List[ParameterBinding]:
        out = []
        box = el.find(f"{SSD}ParameterBindings")
        for b in ([] if box is None else box.findall(f"{SSD}ParameterBinding")):
            where = f"{owner}/ParameterBinding"
            pb = ParameterBinding(source=b.get("source"), prefix=b.get("prefix", ""),
                                  type=b.get("type", SSV_MIME), source_base=b.get("sourceBase", "SSD"),
                                  description=b.get("description"), line=b.sourceline)
            if pb.type != SSV_MIME:
                raise self.ctx.error(UnsupportedFeatureError,
                                     f"parameter source type {pb.type!r} is not supported (only "
                                     f"{SSV_MIME})", b, where)
            values = b.find(f"{SSD}ParameterValues")
            if values is not None:
                if pb.source is not None:
                    raise self.ctx.error(SSPError, "a ParameterBinding with a source attribute must "
                                         "not have inline ParameterValues", b, where)
                sets = [c for c in values if isinstance(c.tag, str)]
                if len(sets) != 1 or sets[0].tag != f"{SSV}ParameterSet":
                    raise self.ctx.error(SSPError, "ssd:ParameterValues must hold exactly one "
                                         "ssv:ParameterSet", values, where)
                pb.parameter_set = parameter_set_from_element(sets[0], self.ctx)
            elif pb.source is not None and pb.source_base != "SSD":
                raise self.ctx.error(UnsupportedFeatureError, "sourceBase=\"component\" (parameter "
                                     "files inside the FMU) is not supported", b, where)
            elif pb.source is not None and self.load_referenced:
                path = resolve_uri(pb.source, self.base_dir, self.contained, self.ctx.file, where,
                                   b.sourceline)
                if path.is_file():
                    pb.parameter_set = read_ssv(path, self.validate, self._display(path))
            m = b.find(f"{SSD}ParameterMapping")
            if m is not None:
                pb.mapping_source = m.get("source")
                pb.mapping_type = m.get("type", SSM_MIME)
                pb.mapping_source_base = m.get("sourceBase", "SSD")
                if pb.mapping_type != SSM_MIME:
                    raise self.ctx.error(UnsupportedFeatureError,
                                         f"parameter mapping type {pb.mapping_type!r} is not "
                                         f"supported (only {SSM_MIME})", m, where)
                inline = [c for c in m if isinstance(c.tag, str)]
                if inline:
                    if pb.mapping_source is not None:
                        raise self.ctx.error(SSPError, "a ParameterMapping with a source attribute "
                                             "must be empty", m, where)
                    if len(inline) != 1 or inline[0].tag != f"{SSM}ParameterMapping":
                        raise self.ctx.error(SSPError, "ssd:ParameterMapping must hold exactly one "
                                             "ssm:ParameterMapping", m, where)
                    pb.mapping = parameter_mapping_from_element(inline[0], self.ctx)
                elif pb.mapping_source is None:
                    raise self.ctx.error(SSPError, "ssd:ParameterMapping has neither a source nor "
                                         "inline content", m, where)
                elif pb.mapping_source_base != "SSD":
                    raise self.ctx.error(UnsupportedFeatureError, "sourceBase=\"component\" "
                                         "(mapping files inside the FMU) is not supported", m, where)
                elif self.load_referenced:
                    path = resolve_uri(pb.mapping_source, self.base_dir, self.contained,
                                       self.ctx.file, where, m.sourceline)
                    if path.is_file():
                        pb.mapping = read_ssm(path, self.validate, self._display(path))
            out.append(pb)
        return out

    def connections(self, el) -> List[Connection]:
        out = []
        box = el.find(f"{SSD}Connections")
        for c in ([] if box is None else box.findall(f"{SSD}Connection")):
            sup = c.get("suppressUnitConversion")
            out.append(Connection(c.get("startElement"), c.get("startConnector"),
                                  c.get("endElement"), c.get("endConnector"),
                                  _read_transformation(c),
                                  parse_bool(sup) if sup is not None else False,
                                  c.get("description"), line=c.sourceline))
        return out

    def system(self, el, owner: str = "") -> System:
        name = el.get("name")
        here = f"{owner}System {name!r}"
        sys_ = System(name, connectors=self.connectors(el), description=el.get("description"),
                      line=el.sourceline)
        sys_.parameter_bindings = self.bindings(el, here)
        box = el.find(f"{SSD}Elements")
        for child in ([] if box is None else box):
            if not isinstance(child.tag, str):
                continue
            tag = child.tag[len(SSD):] if child.tag.startswith(SSD) else child.tag
            if tag == "Component":
                cname = child.get("name")
                comp = Component(cname, child.get("source"),
                                 type=child.get("type", "application/x-fmu-sharedlibrary"),
                                 implementation=child.get("implementation", "any"),
                                 connectors=self.connectors(child),
                                 description=child.get("description"), line=child.sourceline)
                comp.parameter_bindings = self.bindings(child, f"{here}/Component {cname!r}")
                sys_.elements.append(comp)
            elif tag == "System":
                sys_.elements.append(self.system(child, f"{here}/"))
            elif tag == "SignalDictionaryReference":
                raise self.ctx.error(UnsupportedFeatureError, "signal dictionaries "
                                     "(SignalDictionaryReference) are not supported", child, here)
        if el.find(f"{SSD}SignalDictionaries") is not None:
            raise self.ctx.error(UnsupportedFeatureError, "signal dictionaries are not supported",
                                 el.find(f"{SSD}SignalDictionaries"), here)
        sys_.connections = self.connections(el)
        return sys_


def read_ssd(path: Union[str, Path], contained: bool = False, validate: bool = True,
             display_name: Optional[str] = None, load_referenced: bool = True) -> SystemDescription:
    """Read a .ssd file into a `SystemDescription`.

    contained: the SSD belongs to an SSP (archive or unpacked directory); references must stay
    inside its directory. validate: check the SSP 1.0 XSDs. load_referenced: also read the
    .ssv/.ssm files the bindings reference.
    """
    path = Path(path)
    root, ctx = _read_root(path, display_name or path.name, validate,
                           f"{SSD}SystemStructureDescription")
    r = _SsdReader(ctx, path.parent, contained, validate, load_referenced)
    system_el = root.find(f"{SSD}System")
    sd = SystemDescription(root.get("name"), r.system(system_el), version=root.get("version"),
                           description=root.get("description"), meta=_meta(root),
                           line=root.sourceline)
    sd.enumerations = _read_enumerations(root, f"{SSD}Enumerations")
    sd.units = _read_units(root, f"{SSD}Units")
    de = root.find(f"{SSD}DefaultExperiment")
    if de is not None:
        sd.default_experiment = DefaultExperiment(_opt_float(de, "startTime"),
                                                  _opt_float(de, "stopTime"))
    sd.base_dir = path.parent
    sd.contained = contained
    sd.file = ctx.file
    return sd
