"""The typed data model of an SSP 1.0 experiment (what `read_ssd` returns and `write_ssd` writes).

Names follow the SSP elements and attributes in snake_case (``startElement`` -> `start_element`).
Only what an experiment needs is modelled; geometry, annotations, signal dictionaries and
graphical elements are not (see `neurocosim.ssp` for the full list). Every object has an
optional `line` (source line when read from a file; not compared, not written).

Values: `Parameter.value` is a Python value of the parameter's type: float (Real), int
(Integer), bool (Boolean), str (String, and Enumeration item names), bytes (Binary).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

# ---- constants

SSP_VERSION = "1.0"
FMU_MIME = "application/x-fmu-sharedlibrary"
SSV_MIME = "application/x-ssp-parameter-set"
SSM_MIME = "application/x-ssp-parameter-mapping"

CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter", "inout")
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
BASE_UNIT_EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

#: TopLevelMetaData attributes, in the order they are written
META_ATTRIBUTES = ("author", "fileversion", "copyright", "license", "generationTool",
                   "generationDateAndTime")


def _line():
    return field(default=None, compare=False, repr=False)


# ---- units and enumerations (ssc)

@dataclass
class BaseUnit:
    """SI exponents plus factor/offset: value_SI = factor * value + offset (ssc:BaseUnit)."""
    kg: int = 0
    m: int = 0
    s: int = 0
    A: int = 0
    K: int = 0
    mol: int = 0
    cd: int = 0
    rad: int = 0
    factor: float = 1.0
    offset: float = 0.0

    @property
    def exponents(self) -> Tuple[int, ...]:
        return tuple(getattr(self, k) for k in BASE_UNIT_EXPONENTS)


@dataclass
class Unit:
    """ssc:Unit."""
    name: str
    base_unit: BaseUnit = field(default_factory=BaseUnit)
    description: Optional[str] = None
    line: Optional[int] = _line()


@dataclass
class EnumerationItem:
    name: str
    value: int


@dataclass
class Enumeration:
    """ssc:Enumeration."""
    name: str
    items: List[EnumerationItem] = field(default_factory=list)
    description: Optional[str] = None
    line: Optional[int] = _line()


# ---- transformations (ssc:GTransformationChoice)

@dataclass
class LinearTransformation:
    """target = factor * source + offset (after any unit conversion)."""
    factor: float = 1.0
    offset: float = 0.0


@dataclass
class MappingTransformation:
    """ssc:BooleanMappingTransformation / IntegerMappingTransformation /
    EnumerationMappingTransformation: `type` is "Boolean", "Integer" or "Enumeration", `entries`
    the (source, target) MapEntry pairs in file order."""
    type: str
    entries: List[Tuple[Any, Any]] = field(default_factory=list)

    def as_dict(self) -> Dict[Any, Any]:
        return dict(self.entries)


Transformation = Union[LinearTransformation, MappingTransformation]


# ---- parameter values (ssv) and mappings (ssm)

@dataclass
class Parameter:
    """ssv:Parameter with its typed value."""
    name: str
    type: str
    value: Any
    unit: Optional[str] = None            # Real only
    enumeration: Optional[str] = None     # Enumeration only: the ssv:Enumeration 'name' attribute
    mime_type: Optional[str] = None       # Binary only
    description: Optional[str] = None
    line: Optional[int] = _line()


@dataclass
class ParameterSet:
    """ssv:ParameterSet (a .ssv file or inline in a ParameterBinding)."""
    name: str
    parameters: List[Parameter] = field(default_factory=list)
    enumerations: List[Enumeration] = field(default_factory=list)
    units: List[Unit] = field(default_factory=list)
    version: str = SSP_VERSION
    description: Optional[str] = None
    meta: Dict[str, str] = field(default_factory=dict)
    line: Optional[int] = _line()


@dataclass
class MappingEntry:
    """ssm:MappingEntry: parameter `source` (name in the parameter set, after the binding's prefix)
    is applied to `target` with an optional transformation."""
    source: str
    target: str
    transformation: Optional[Transformation] = None
    suppress_unit_conversion: bool = False
    description: Optional[str] = None
    line: Optional[int] = _line()


@dataclass
class ParameterMapping:
    """ssm:ParameterMapping (a .ssm file or inline)."""
    entries: List[MappingEntry] = field(default_factory=list)
    version: str = SSP_VERSION
    description: Optional[str] = None
    meta: Dict[str, str] = field(default_factory=dict)
    line: Optional[int] = _line()


@dataclass
class ParameterBinding:
    """ssd:ParameterBinding.

    Either `source` (URI of a .ssv file relative to the SSD) or an inline `parameter_set`. When
    read from a file, a referenced .ssv is loaded into `parameter_set` too (the writer then
    writes only the reference). Likewise `mapping_source` / `mapping` for the ssd:ParameterMapping.
    """
    parameter_set: Optional[ParameterSet] = None
    source: Optional[str] = None
    prefix: str = ""
    type: str = SSV_MIME
    source_base: str = "SSD"
    mapping: Optional[ParameterMapping] = None
    mapping_source: Optional[str] = None
    mapping_type: str = SSM_MIME
    mapping_source_base: str = "SSD"
    description: Optional[str] = None
    line: Optional[int] = _line()

    @property
    def has_mapping(self) -> bool:
        return self.mapping is not None or self.mapping_source is not None


# ---- system structure (ssd)

@dataclass
class Connector:
    """ssd:Connector with its optional type (ssc:Real/Integer/...)."""
    name: str
    kind: str
    type: Optional[str] = None
    unit: Optional[str] = None            # Real only
    enumeration: Optional[str] = None     # Enumeration only (required there)
    mime_type: Optional[str] = None       # Binary only
    description: Optional[str] = None
    line: Optional[int] = _line()


@dataclass
class Connection:
    """ssd:Connection; `start_element` / `end_element` None = a connector of the enclosing system."""
    start_element: Optional[str]
    start_connector: str
    end_element: Optional[str]
    end_connector: str
    transformation: Optional[Transformation] = None
    suppress_unit_conversion: bool = False
    description: Optional[str] = None
    line: Optional[int] = _line()

    @property
    def label(self) -> str:
        a = f"{self.start_element}.{self.start_connector}" if self.start_element else self.start_connector
        b = f"{self.end_element}.{self.end_connector}" if self.end_element else self.end_connector
        return f"Connection {a} -> {b}"


@dataclass
class Component:
    """ssd:Component: an FMU (`source` = its URI relative to the SSD, e.g. resources/Lab.fmu)."""
    name: str
    source: str
    type: str = FMU_MIME
    implementation: str = "any"
    connectors: List[Connector] = field(default_factory=list)
    parameter_bindings: List[ParameterBinding] = field(default_factory=list)
    description: Optional[str] = None
    line: Optional[int] = _line()

    def connector(self, name: str) -> Optional[Connector]:
        return next((c for c in self.connectors if c.name == name), None)


@dataclass
class System:
    """ssd:System: elements (components and sub-systems), its own connectors, connections, bindings."""
    name: str
    elements: List[Union[Component, "System"]] = field(default_factory=list)
    connectors: List[Connector] = field(default_factory=list)
    connections: List[Connection] = field(default_factory=list)
    parameter_bindings: List[ParameterBinding] = field(default_factory=list)
    description: Optional[str] = None
    line: Optional[int] = _line()

    def element(self, name: str) -> Optional[Union[Component, "System"]]:
        return next((e for e in self.elements if e.name == name), None)

    def connector(self, name: str) -> Optional[Connector]:
        return next((c for c in self.connectors if c.name == name), None)

    @property
    def components(self) -> List[Component]:
        return [e for e in self.elements if isinstance(e, Component)]


@dataclass
class DefaultExperiment:
    start_time: Optional[float] = None
    stop_time: Optional[float] = None


@dataclass
class SystemDescription:
    """ssd:SystemStructureDescription, plus where it was read from.

    `base_dir` is the directory the SSD's relative URIs resolve against; `contained` says that
    resources must stay inside it (an .ssp archive or an unpacked SSP directory); `file` is the
    .ssd file name used in messages. These three are not part of the XML.
    """
    name: str
    system: System
    units: List[Unit] = field(default_factory=list)
    enumerations: List[Enumeration] = field(default_factory=list)
    default_experiment: Optional[DefaultExperiment] = None
    version: str = SSP_VERSION
    description: Optional[str] = None
    meta: Dict[str, str] = field(default_factory=dict)
    base_dir: Optional[Path] = field(default=None, compare=False, repr=False)
    contained: bool = field(default=False, compare=False, repr=False)
    file: Optional[str] = field(default=None, compare=False, repr=False)
    line: Optional[int] = _line()

    def unit(self, name: str) -> Optional[Unit]:
        return next((u for u in self.units if u.name == name), None)
