"""SSP 1.0 (Modelica Association "System Structure and Parameterization") for neurocosim.

Read, validate and write ``.ssd`` / ``.ssv`` / ``.ssm``, pack and unpack ``.ssp`` archives
safely, and resolve a system into the flat view the master runs::

    from neurocosim.ssp import read_ssp, flatten
    sd = read_ssp("ssp/lab_open_loop.ssp")         # archive, unpacked directory or .ssd
    flat = flatten(sd)
    flat.instances        # [ComponentInstance(name, fmu_path, fmu, ...)]
    flat.connections      # [ResolvedConnection(start_instance, start_variable, end_..., factor, offset)]
    flat.parameters       # {"column": {"V": 0.25, ...}}

Modules (one job each): `model` (dataclasses), `errors`, `xml_safe` (hardened parser),
`schema` (SSP 1.0 XSDs from fmpy), `reader`, `writer`, `archive`, `paths` (URI resolution),
`units`, `fmu_info` (modelDescription via fmpy), `checks` (structure and FMU checks),
`flatten` (connections, bindings, inputs), `flat_variant` (single-level systems for other
engines), `api` (the functions below).

Supported
    * ssd: System with Components (FMUs, ``application/x-fmu-sharedlibrary``) and nested
      Systems, Connectors (kinds input/output/parameter/calculatedParameter; types Real with
      unit, Integer, Boolean, String, Enumeration, Binary), Connections (also to system
      connectors) with LinearTransformation, Boolean/Integer/EnumerationMappingTransformation
      and suppressUnitConversion, ParameterBindings (inline ssv:ParameterSet or a referenced
      .ssv; prefix; ParameterMapping inline or a referenced .ssm), Units, Enumerations,
      DefaultExperiment start/stop, description and TopLevelMetaData attributes.
    * ssv: Parameters of every type, with units; Units, Enumerations. ssm: MappingEntries
      with transformation and suppressUnitConversion.
    * semantics as documented in `flatten`: orientation of connections by kind, unit
      conversion via the units' BaseUnit, composition along sub-system connectors, binding
      precedence (higher level wins; later binding wins at the same element).
Not supported (refused with `UnsupportedFeatureError`, or skipped where noted)
    * signal dictionaries (SignalDictionaries, SignalDictionaryReference, kind inout);
    * components that are not FMUs (e.g. nested .ssd/.ssp components);
    * ``sourceBase="component"`` (parameter files inside an FMU), parameter-source MIME types
      other than SSV/SSM, network URIs (http/https: never fetched);
    * skipped on reading and not written: Annotations, ElementGeometry, ConnectorGeometry,
      ConnectionGeometry, SystemGeometry, GraphicalElements, the ``id`` attribute;
    * SSP 1.1/2.0 additions (SystemStructureDescription11.xsd is not used);
    * Enumeration parameter values stay item names (no conversion to the FMI integer);
    * values not in a mapping transformation's table pass unchanged (the standard is silent).
"""
from .api import read_flat, read_ssp, save_ssp, validate_ssp
from .archive import check_archive, pack_ssp, unpack_ssp
from .errors import (ArchiveTooLargeError, BindingError, CausalityMismatchError,
                     ConnectionKindError, DuplicateNameError, InvalidFMUError,
                     MissingResourceError, MultipleSourcesError, SchemaValidationError,
                     SemanticError, SSPError, SSPValidationError, TypeMismatchError,
                     UnconnectedInputError, UnitMismatchError, UnknownConnectorError,
                     UnknownElementError, UnmatchedParameterWarning, UnsafeArchiveError,
                     UnsafeXMLError, UnsupportedFeatureError, XMLSyntaxError)
from .flat_variant import flat_variant
from .flatten import BoundValue, FlatSystem, OutputAlias, ResolvedConnection, check, flatten
from .checks import ComponentInstance
from .model import (BaseUnit, Component, Connection, Connector, DefaultExperiment, Enumeration,
                    EnumerationItem, LinearTransformation, MappingEntry, MappingTransformation,
                    Parameter, ParameterBinding, ParameterMapping, ParameterSet, System,
                    SystemDescription, Unit)
from .reader import read_ssd, read_ssm, read_ssv
from .writer import ssd_bytes, ssm_bytes, ssv_bytes, write_ssd, write_ssm, write_ssv

__all__ = [
    # functions
    "read_ssp", "validate_ssp", "save_ssp", "read_flat", "read_ssd", "read_ssv", "read_ssm",
    "write_ssd", "write_ssv", "write_ssm", "ssd_bytes", "ssv_bytes", "ssm_bytes",
    "pack_ssp", "unpack_ssp", "check_archive", "check", "flatten", "flat_variant",
    # model
    "SystemDescription", "System", "Component", "Connector", "Connection", "ParameterBinding",
    "ParameterSet", "Parameter", "ParameterMapping", "MappingEntry", "LinearTransformation",
    "MappingTransformation", "Unit", "BaseUnit", "Enumeration", "EnumerationItem",
    "DefaultExperiment",
    # flat view
    "FlatSystem", "ComponentInstance", "ResolvedConnection", "OutputAlias", "BoundValue",
    # errors
    "SSPError", "SSPValidationError", "SemanticError", "UnsafeXMLError", "XMLSyntaxError",
    "SchemaValidationError", "UnsafeArchiveError", "ArchiveTooLargeError",
    "UnsupportedFeatureError", "DuplicateNameError", "UnknownElementError",
    "UnknownConnectorError", "ConnectionKindError", "MultipleSourcesError",
    "CausalityMismatchError", "TypeMismatchError", "UnitMismatchError", "UnconnectedInputError",
    "BindingError", "MissingResourceError", "InvalidFMUError", "UnmatchedParameterWarning",
]
