"""modelDescription.xml (FMI 2.0 and 3.0 co-simulation) and FMI 3 buildDescription.xml writers."""
from __future__ import annotations

from typing import Optional

from lxml import etree

from .variables import UNITS, FmuModel, Variable

GENERATION_TOOL = "neurocosim build"
LOG_CATEGORIES = {
    "logEvents": "Initialization, steady-state solve and guard activity",
    "logStatusWarning": "Warnings: clamped inputs, hydraulic limits",
    "logStatusDiscard": "Discarded steps",
    "logStatusError": "Errors: refused values, failed steps, illegal calls",
    "logStatusFatal": "Fatal errors",
    "logAll": "Everything else",
}


def _fmt(value: float) -> str:
    return repr(float(value))


def _unit_definitions(root: etree._Element, model: FmuModel) -> None:
    units = etree.SubElement(root, "UnitDefinitions")
    for name in model.units_used:
        exponents, factor, offset = UNITS[name]
        unit = etree.SubElement(units, "Unit", name=name)
        base = {k: str(e) for k, e in exponents.items()}
        if factor != 1.0:
            base["factor"] = _fmt(factor)
        if offset != 0.0:
            base["offset"] = _fmt(offset)
        etree.SubElement(unit, "BaseUnit", **base)


def _common_header(root: etree._Element, model: FmuModel) -> None:
    _unit_definitions(root, model)
    cats = etree.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        etree.SubElement(cats, "Category", name=name, description=text)
    etree.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=_fmt(model.stop_time),
                     stepSize=_fmt(model.step_size))


def _start_text(v: Variable, fmi3: bool) -> Optional[str]:
    if v.start is None:
        return None
    if v.type == "Boolean":
        return "true" if v.start else "false"
    if v.type == "Integer":
        return str(int(v.start))
    return _fmt(v.start)


def _attributes(v: Variable, vr: int) -> dict:
    attrs = {"name": v.name, "valueReference": str(vr)}
    if v.description:
        attrs["description"] = v.description
    attrs["causality"] = v.causality
    attrs["variability"] = v.variability
    if v.initial is not None:
        attrs["initial"] = v.initial
    return attrs


def _type_attributes(v: Variable, fmi3: bool) -> dict:
    attrs = {}
    if v.type == "Real" and v.unit:
        attrs["unit"] = v.unit
    if v.type in ("Real", "Integer"):
        if v.min is not None:
            attrs["min"] = _start_text(Variable("m", "local", "fixed", v.type, v.min), fmi3)
        if v.max is not None:
            attrs["max"] = _start_text(Variable("m", "local", "fixed", v.type, v.max), fmi3)
    start = _start_text(v, fmi3)
    if start is not None and (v.initial in ("exact", "approx") or v.causality == "input"
                              or v.variability == "constant"):
        attrs["start"] = start
    return attrs


def _needs_initial_unknown(v: Variable) -> bool:
    return (v.causality == "output" and v.initial in ("calculated", "approx")) or \
        v.causality == "calculatedParameter"


def fmi2_model_description(model: FmuModel, source_files: list[str]) -> bytes:
    root = etree.Element("fmiModelDescription", fmiVersion="2.0", modelName=model.identifier,
                         guid=model.guid, description=model.description,
                         generationTool=GENERATION_TOOL, variableNamingConvention="structured",
                         numberOfEventIndicators="0")
    cs = etree.SubElement(root, "CoSimulation", modelIdentifier=model.identifier,
                          canHandleVariableCommunicationStepSize="true",
                          canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                          canNotUseMemoryManagementFunctions="true")
    files = etree.SubElement(cs, "SourceFiles")
    for name in source_files:
        etree.SubElement(files, "File", name=name)
    _common_header(root, model)
    mv = etree.SubElement(root, "ModelVariables")
    for vr, v in enumerate(model.variables):
        sv = etree.SubElement(mv, "ScalarVariable", **_attributes(v, vr))
        etree.SubElement(sv, v.type, **_type_attributes(v, False))
    ms = etree.SubElement(root, "ModelStructure")
    outputs = [k + 1 for k, v in enumerate(model.variables) if v.causality == "output"]
    unknowns = [k + 1 for k, v in enumerate(model.variables) if _needs_initial_unknown(v)]
    if outputs:
        el = etree.SubElement(ms, "Outputs")
        for index in outputs:
            etree.SubElement(el, "Unknown", index=str(index))
    if unknowns:
        el = etree.SubElement(ms, "InitialUnknowns")
        for index in unknowns:
            etree.SubElement(el, "Unknown", index=str(index))
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def fmi3_model_description(model: FmuModel) -> bytes:
    root = etree.Element("fmiModelDescription", fmiVersion="3.0", modelName=model.identifier,
                         instantiationToken=model.guid, description=model.description,
                         generationTool=GENERATION_TOOL, variableNamingConvention="structured")
    etree.SubElement(root, "CoSimulation", modelIdentifier=model.identifier,
                     canHandleVariableCommunicationStepSize="true",
                     canGetAndSetFMUState="true", canSerializeFMUState="true",
                     providesIntermediateUpdate="false", hasEventMode="false")
    _common_header(root, model)
    mv = etree.SubElement(root, "ModelVariables")
    for vr, v in enumerate(model.variables):
        attrs = _attributes(v, vr)
        attrs.update(_type_attributes(v, True))
        etree.SubElement(mv, FMI3_TYPES[v.type], **attrs)
    ms = etree.SubElement(root, "ModelStructure")
    for vr, v in enumerate(model.variables):
        if v.causality == "output":
            etree.SubElement(ms, "Output", valueReference=str(vr))
    for vr, v in enumerate(model.variables):
        if _needs_initial_unknown(v):
            etree.SubElement(ms, "InitialUnknown", valueReference=str(vr))
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def fmi3_build_description(model: FmuModel, source_files: list[str]) -> bytes:
    root = etree.Element("fmiBuildDescription", fmiVersion="3.0")
    cfg = etree.SubElement(root, "BuildConfiguration", modelIdentifier=model.identifier)
    fs = etree.SubElement(cfg, "SourceFileSet", language="C99")
    for name in source_files:
        etree.SubElement(fs, "SourceFile", name=name)
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
