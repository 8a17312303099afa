"""neurocosim.ssp reading and writing: byte-stable round trips, schema validation, determinism,
and compatibility with fmpy.ssp's reader."""
from __future__ import annotations

import math
import zipfile

import pytest

from neurocosim.ssp import (BaseUnit, Component, Connection, Connector, DefaultExperiment,
                            Enumeration, EnumerationItem, LinearTransformation, MappingEntry,
                            MappingTransformation, Parameter, ParameterBinding, ParameterMapping,
                            ParameterSet, SchemaValidationError, System, SystemDescription, Unit,
                            pack_ssp, read_ssd, read_ssm, read_ssp, read_ssv, save_ssp, ssd_bytes,
                            ssm_bytes, ssv_bytes, validate_ssp, write_ssd, flat_variant)

from test_ssp_support import column_system, hp_fmu_path, lab_fmu_path, save  # noqa: F401


def rich_system() -> SystemDescription:
    """Every construct the model holds (schema-valid; not meant to be semantically sensible)."""
    all_types = ParameterSet("all-types", [
        Parameter("r", "Real", 0.1, unit="lbmol/h", description="a real"),
        Parameter("tiny", "Real", 1e-300), Parameter("big", "Real", -math.inf),
        Parameter("i", "Integer", -7), Parameter("b", "Boolean", False),
        Parameter("s", "String", "x < y & \"z\""),
        Parameter("e", "Enumeration", "fast", enumeration="Speed"),
        Parameter("bin", "Binary", b"\x00\xffSSP", mime_type="application/octet-stream")],
        enumerations=[Enumeration("Speed", [EnumerationItem("slow", 1), EnumerationItem("fast", 2)])],
        units=[Unit("degF", BaseUnit(K=1, factor=5 / 9, offset=255.3722222222222))],
        meta={"author": "tests", "generationTool": "neurocosim tests"}, description="all types")
    mapping = ParameterMapping([
        MappingEntry("r", "V", LinearTransformation(2.0, -0.5)),
        MappingEntry("b", "initSteady", MappingTransformation("Boolean", [(False, True), (True, False)])),
        MappingEntry("i", "integrator", MappingTransformation("Integer", [(-7, 2)]),
                     suppress_unit_conversion=True),
        MappingEntry("e", "mode", MappingTransformation("Enumeration", [("fast", "slow")]))],
        meta={"generationTool": "neurocosim tests"})
    inner = System("plant", elements=[
        Component("column", "resources/LabColumn.fmu", implementation="CoSimulation",
                  connectors=[Connector("F", "input", "Real", "lbmol/h"),
                              Connector("xD", "output", "Real", "mol/mol"),
                              Connector("N", "parameter", "Integer"),
                              Connector("initSteady", "parameter", "Boolean"),
                              Connector("tag", "input", "String"),
                              Connector("mode", "parameter", "Enumeration", enumeration="Speed"),
                              Connector("blob", "input", "Binary", mime_type="application/x-y"),
                              Connector("untyped", "output")],
                  parameter_bindings=[ParameterBinding(source="resources/all.ssv",
                                                       parameter_set=all_types,
                                                       mapping_source="resources/map.ssm",
                                                       mapping=mapping)],
                  description="the lab column")],
        connectors=[Connector("Fin", "input", "Real", "kmol/h"), Connector("xDout", "output")],
        connections=[Connection(None, "Fin", "column", "F", LinearTransformation(offset=0.01)),
                     Connection("column", "xD", None, "xDout", suppress_unit_conversion=True)])
    top = System("top", elements=[
        inner, Component("hp", "resources/HighPurityColumn.fmu",
                         connectors=[Connector("D", "output", "Real", "lbmol/h"),
                                     Connector("hydraulicLimit", "output", "Boolean"),
                                     Connector("flag", "input", "Boolean")])],
        connectors=[Connector("x", "output", "Real", "mol/mol")],
        connections=[Connection("hp", "D", "plant", "Fin", LinearTransformation(1.5, 0.25),
                                description="feed"),
                     Connection("plant", "xDout", None, "x"),
                     Connection("hp", "hydraulicLimit", "hp", "flag",
                                MappingTransformation("Boolean", [(True, False)]))],
        parameter_bindings=[
            ParameterBinding(parameter_set=ParameterSet("top", [Parameter("V", "Real", 0.3)]),
                             prefix="plant.column.",
                             mapping=ParameterMapping([MappingEntry("plant.column.V", "plant.column.L")])),
            ParameterBinding(source="resources/all.ssv", parameter_set=all_types, prefix="hp.")],
        description="top level")
    return SystemDescription(
        "Rich", top,
        units=[Unit("mol/mol"), Unit("lbmol/h", BaseUnit(mol=1, s=-1, factor=0.12599788055555555)),
               Unit("kmol/h", BaseUnit(mol=1, s=-1, factor=1 / 3.6), description="kilomole per hour"),
               Unit("degC", BaseUnit(K=1, offset=273.15))],
        enumerations=[Enumeration("Speed", [EnumerationItem("slow", 1), EnumerationItem("fast", 2)])],
        default_experiment=DefaultExperiment(0.0, 3.6e3), description="every construct",
        meta={"author": "tests", "fileversion": "3", "copyright": "none", "license": "MIT",
              "generationTool": "neurocosim tests", "generationDateAndTime": "2026-01-01T00:00:00Z"})


def test_round_trip_is_byte_stable(tmp_path):
    sd = rich_system()
    d = save_ssp(sd, tmp_path / "rich")
    ssd1 = (d / "SystemStructure.ssd").read_bytes()
    ssv1 = (d / "resources" / "all.ssv").read_bytes()
    ssm1 = (d / "resources" / "map.ssm").read_bytes()
    back = read_ssp(d, check=False)
    assert back == sd                                   # nothing lost on the way
    assert ssd_bytes(back) == ssd1                      # write -> read -> write: same bytes
    # the referenced files on their own
    assert ssv_bytes(read_ssv(d / "resources" / "all.ssv")) == ssv1
    assert ssm_bytes(read_ssm(d / "resources" / "map.ssm")) == ssm1
    # and once more through a second directory
    d2 = save_ssp(back, tmp_path / "rich2")
    for rel in ("SystemStructure.ssd", "resources/all.ssv", "resources/map.ssm"):
        assert (d2 / rel).read_bytes() == (d / rel).read_bytes(), rel
    # values survive exactly
    ps = back.system.parameter_bindings[1].parameter_set
    vals = {p.name: p.value for p in ps.parameters}
    assert vals["tiny"] == 1e-300 and vals["big"] == -math.inf and vals["bin"] == b"\x00\xffSSP"
    assert vals["s"] == "x < y & \"z\""


def test_ssp_archive_is_deterministic(tmp_path, lab_fmu_path, hp_fmu_path):
    fmus = {"resources/LabColumn.fmu": lab_fmu_path, "resources/HighPurityColumn.fmu": hp_fmu_path}
    a = save(column_system(), tmp_path / "a.ssp", fmus)
    b = save(column_system(), tmp_path / "b.ssp", fmus)
    assert a.read_bytes() == b.read_bytes()
    with zipfile.ZipFile(a) as zf:
        names = zf.namelist()
        assert names == sorted(names)
        assert names[0] == "SystemStructure.ssd"
        assert {i.date_time for i in zf.infolist()} == {(2026, 1, 1, 0, 0, 0)}
    # re-packing the unpacked directory gives the same archive
    sd = read_ssp(a, unpack_dir=tmp_path / "unpacked")
    assert pack_ssp(tmp_path / "unpacked", tmp_path / "c.ssp").read_bytes() == a.read_bytes()
    assert sd.name == "TwoColumns"


def test_archive_directory_and_ssd_read_the_same(tmp_path, lab_fmu_path, hp_fmu_path):
    fmus = {"resources/LabColumn.fmu": lab_fmu_path, "resources/HighPurityColumn.fmu": hp_fmu_path}
    ssp = save(column_system(), tmp_path / "x.ssp", fmus)
    d = save(column_system(), tmp_path / "x", fmus)
    a = read_ssp(ssp)
    b = read_ssp(d)
    c = read_ssp(d / "SystemStructure.ssd")
    assert a == b == c == column_system()
    assert validate_ssp(ssp) == [] and validate_ssp(d) == []


BAD_SCHEMA_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="bad">
  <ssd:System name="s">
    <ssd:Elements>
      <ssd:Component name="c" source="resources/LabColumn.fmu">
        <ssd:Connectors>
          <ssd:Connector name="F" kind="sideways"/>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="c" endElement="c" endConnector="F"/>
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>
"""


def test_schema_errors_are_reported_with_file_and_line(tmp_path):
    d = tmp_path / "bad"
    d.mkdir()
    (d / "SystemStructure.ssd").write_text(BAD_SCHEMA_SSD)
    with pytest.raises(SchemaValidationError) as exc:
        read_ssp(d)
    text = str(exc.value)
    assert text.startswith("SystemStructure.ssd, line 8: ")
    assert "SSP 1.0 schema SystemStructureDescription.xsd" in text
    assert "sideways" in text and "line 13" in text and "startConnector" in text
    assert len(exc.value.errors) == 2
    problems = validate_ssp(d)
    assert len(problems) == 1 and isinstance(problems[0], SchemaValidationError)


def test_invalid_ssv_and_inline_parameter_set_are_reported(tmp_path, lab_fmu_path):
    sd = column_system()
    d = save(sd, tmp_path / "p", {"resources/LabColumn.fmu": lab_fmu_path})
    # a referenced .ssv with a Real value that is not a double
    sd.system.elements[0].parameter_bindings = [ParameterBinding(source="resources/lab.ssv")]
    write_ssd(sd, d / "SystemStructure.ssd")
    (d / "resources" / "lab.ssv").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
        'version="1.0" name="p">\n  <ssv:Parameters>\n    <ssv:Parameter name="V">\n'
        '      <ssv:Real value="fast"/>\n    </ssv:Parameter>\n  </ssv:Parameters>\n'
        '</ssv:ParameterSet>\n')
    with pytest.raises(SchemaValidationError) as exc:
        read_ssp(d)
    assert str(exc.value).startswith("resources/lab.ssv, line 5: ")
    assert "'fast' is not a valid value of the atomic type 'xs:double'" in str(exc.value)
    # the same mistake inline (the SSD schema only checks it 'lax'; we check it strictly)
    text = (d / "SystemStructure.ssd").read_text()
    inline = ('<ssd:ParameterBinding>\n<ssd:ParameterValues>\n<ssv:ParameterSet xmlns:ssv='
              '"http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" '
              'name="p"><ssv:Parameters><ssv:Parameter name="V"><ssv:Real value="fast"/>'
              '</ssv:Parameter></ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>\n'
              '</ssd:ParameterBinding>')
    text = text.replace('<ssd:ParameterBinding source="resources/lab.ssv"/>', inline)
    (d / "SystemStructure.ssd").write_text(text)
    with pytest.raises(SchemaValidationError, match="(?s)inline ssv:ParameterSet.*xs:double"):
        read_ssp(d)


def test_writer_refuses_what_the_schema_refuses(tmp_path):
    sd = column_system()
    sd.system.elements[0].connectors[0].kind = "sideways"
    with pytest.raises(SchemaValidationError, match="sideways"):
        write_ssd(sd, tmp_path / "x.ssd")
    assert not (tmp_path / "x.ssd").exists()


def test_fmpy_reads_our_ssp(tmp_path, lab_fmu_path, hp_fmu_path):
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd

    sd = column_system()
    sd.system.elements[1].parameter_bindings = [ParameterBinding(
        source="resources/hp.ssv", parameter_set=ParameterSet("hp", [Parameter("eta", "Real", 0.8)]),
        mapping_source="resources/hp.ssm",
        mapping=ParameterMapping([MappingEntry("eta", "eta", LinearTransformation(1.0, 0.05))]))]
    ssp = save(sd, tmp_path / "x.ssp", {"resources/LabColumn.fmu": lab_fmu_path,
                                        "resources/HighPurityColumn.fmu": hp_fmu_path})
    got = fmpy_read_ssd(str(ssp))                      # validates against the same XSDs
    assert got.name == "TwoColumns" and got.version == "1.0"
    comps = {c.name: c for c in got.system.elements}
    assert {n: c.source for n, c in comps.items()} == {"lab": "resources/LabColumn.fmu",
                                                        "hp": "resources/HighPurityColumn.fmu"}
    assert [(c.name, c.kind) for c in comps["lab"].connectors] == \
        [("xD", "output"), ("D", "output"), ("V", "input")]
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in got.system.connections] == [("lab", "xD", "hp", "z"), ("lab", "D", "hp", "F")]
    lab_set = comps["lab"].parameterBindings[0].parameterValues[0]
    assert [(p.name, p.type, float(p.value), p.unit) for p in lab_set.parameters] == \
        [("V", "Real", 0.25, "lbmol/h")]
    hp_binding = comps["hp"].parameterBindings[0]
    assert hp_binding.source == "resources/hp.ssv"
    assert [(p.name, float(p.value)) for p in hp_binding.parameterValues[0].parameters] == [("eta", 0.8)]
    entry = hp_binding.parameterMapping[0].mappingEntries[0]
    assert (entry.source, entry.target, float(entry.transformation.offset)) == ("eta", "eta", 0.05)
    assert {u.name: u.factor for u in got.units} == {"mol/mol": 1.0, "lbmol/h": 0.12599788055555555}
    # the nested system with every construct parses too (fmpy lists components before systems)
    rich = fmpy_read_ssd(str(save_ssp(rich_system(), tmp_path / "rich.ssp")))
    plant = next(e for e in rich.system.elements if e.name == "plant")
    assert [c.name for c in plant.elements] == ["column"]
    assert [b.prefix for b in rich.system.parameterBindings] == ["plant.column.", "hp."]
    assert [m.target for m in plant.elements[0].parameterBindings[0].parameterMapping[0].mappingEntries] \
        == ["V", "initSteady", "integrator", "mode"]
    # fmpy's own wiring pass needs every input connector connected (else it fails or reuses the
    # previous signal): the flat variant declares only connected inputs, and fmpy wires it right
    from fmpy.ssp.ssd import get_connections
    flat, files = flat_variant(read_ssp(ssp))
    flat_ssp = save(flat, tmp_path / "flat.ssp", {"resources/LabColumn.fmu": lab_fmu_path,
                                                  "resources/HighPurityColumn.fmu": hp_fmu_path},
                    files=files)
    pairs = [(a.parent.name + "." + a.name, b.parent.name + "." + b.name)
             for a, b in get_connections(fmpy_read_ssd(str(flat_ssp)).system)]
    assert sorted(pairs) == [("lab.D", "hp.F"), ("lab.xD", "hp.z")]


def test_read_ssd_of_plain_file_resolves_relative_to_it(tmp_path, lab_fmu_path, hp_fmu_path):
    """A .ssd outside an SSP may reference FMUs anywhere on disk (here: the build output)."""
    sd = column_system(lab=str(lab_fmu_path), hp=f"file://{hp_fmu_path}")
    write_ssd(sd, tmp_path / "cols.ssd")
    back = read_ssp(tmp_path / "cols.ssd")
    assert back == sd
    assert read_ssd(tmp_path / "cols.ssd").system.elements[1].source.startswith("file://")


def test_read_change_save_keeps_the_fmus(tmp_path, lab_fmu_path, hp_fmu_path):
    ssp = save(column_system(), tmp_path / "a.ssp", {"resources/LabColumn.fmu": lab_fmu_path,
                                                     "resources/HighPurityColumn.fmu": hp_fmu_path})
    sd = read_ssp(ssp)
    sd.system.elements[0].parameter_bindings[0].parameter_set.parameters[0].value = 0.26
    out = save_ssp(sd, tmp_path / "b.ssp")               # FMUs copied from the unpacked a.ssp
    with zipfile.ZipFile(out) as zf:
        assert zf.read("resources/LabColumn.fmu") == lab_fmu_path.read_bytes()
    assert validate_ssp(out) == []
    assert read_ssp(out).system.elements[0].parameter_bindings[0].parameter_set.parameters[0].value == 0.26
