"""neurocosim.ssp semantic checks and the flattened view: connections, units, parameter bindings.

Components are the built LabColumn/HighPurityColumn FMUs, plus two tiny FMUs made from them in
test_ssp_support (one with an input without start value, one with D/B in mol/s)."""
from __future__ import annotations

import pytest

from neurocosim.ssp import (BaseUnit, BindingError, CausalityMismatchError, Component, Connection,
                            ConnectionKindError, Connector, DuplicateNameError, InvalidFMUError,
                            LinearTransformation, MappingEntry, MappingTransformation,
                            MissingResourceError, MultipleSourcesError, Parameter,
                            ParameterBinding, ParameterMapping, ParameterSet, SSPValidationError,
                            System, SystemDescription, TypeMismatchError, UnconnectedInputError,
                            Unit, UnitMismatchError, UnknownConnectorError, UnknownElementError,
                            UnmatchedParameterWarning, check, flat_variant, flatten, read_ssp,
                            validate_ssp)

from test_ssp_support import (LBMOL_H, column_system, hp_fmu_path, lab_fmu_path,  # noqa: F401
                              lab_si_fmu, nostart_fmu, real, save)

LAB, HP = "resources/LabColumn.fmu", "resources/HighPurityColumn.fmu"


@pytest.fixture
def fmus(lab_fmu_path, hp_fmu_path, nostart_fmu, lab_si_fmu):
    return {LAB: lab_fmu_path, HP: hp_fmu_path, "resources/NoStart.fmu": nostart_fmu,
            "resources/LabColumnSI.fmu": lab_si_fmu}


def problems_of(sd, tmp_path, fmus, **kw):
    d = save(sd, tmp_path / "ssp", fmus, **kw)
    return validate_ssp(d)


def only(problems, cls):
    """The single problem; it must be of `cls`."""
    errors = [p for p in problems if p.severity == "error"]
    assert len(errors) == 1, "\n".join(map(str, problems))
    assert isinstance(errors[0], cls), str(errors[0])
    return str(errors[0])


# ---- a valid system ---------------------------------------------------------------------------

def test_valid_system_flattens(tmp_path, fmus):
    d = save(column_system(), tmp_path / "ok.ssp", fmus)
    sd = read_ssp(d)                                     # check=True: raises on any error
    flat = flatten(sd)
    assert flat.problems == []
    assert [(i.name, i.fmu_path.name, i.fmu.model_name) for i in flat.instances] == \
        [("lab", "LabColumn.fmu", "LabColumn"), ("hp", "HighPurityColumn.fmu", "HighPurityColumn")]
    assert all(i.fmu_path.is_file() for i in flat.instances)
    c = {(x.start_instance, x.start_variable, x.end_instance, x.end_variable): x
         for x in flat.connections}
    assert set(c) == {("lab", "xD", "hp", "z"), ("lab", "D", "hp", "F")}
    assert (c[("lab", "xD", "hp", "z")].factor, c[("lab", "xD", "hp", "z")].offset) == (0.5, 0.3)
    assert (c[("lab", "D", "hp", "F")].factor, c[("lab", "D", "hp", "F")].offset) == (1.0, 0.0)
    assert c[("lab", "xD", "hp", "z")].apply(0.8) == pytest.approx(0.7)
    assert flat.parameters == {"lab": {"V": 0.25}, "hp": {}}
    assert (flat.start_time, flat.stop_time) == (0.0, 600.0)


# ---- refusals: one problem each, with a clear message -----------------------------------------

def test_missing_fmu(tmp_path, fmus):
    sd = column_system(hp="resources/Missing.fmu")
    msg = only(problems_of(sd, tmp_path, {LAB: fmus[LAB]}), MissingResourceError)
    assert msg == ("SystemStructure.ssd, line 31: Component 'hp': FMU 'resources/Missing.fmu' not "
                   "found in the SSP")


def test_broken_fmu(tmp_path, fmus):
    (tmp_path / "broken.fmu").write_bytes(b"this is not a zip")
    msg = only(problems_of(column_system(), tmp_path, {LAB: fmus[LAB], HP: tmp_path / "broken.fmu"}),
               InvalidFMUError)
    assert "Component 'hp': cannot read the modelDescription of FMU 'resources/HighPurityColumn.fmu'" in msg


def test_missing_ssv_and_ssm(tmp_path, fmus):
    sd = column_system()
    sd.system.elements[1].parameter_bindings = [
        ParameterBinding(source="resources/hp.ssv", mapping_source="resources/hp.ssm")]
    probs = problems_of(sd, tmp_path, fmus)
    assert [str(p) for p in probs] == [
        "SystemStructure.ssd, line 44: Component 'hp' ParameterBinding 1: parameter values (.ssv) "
        "'resources/hp.ssv' not found in the SSP",
        "SystemStructure.ssd, line 44: Component 'hp' ParameterBinding 1: parameter mapping (.ssm) "
        "'resources/hp.ssm' not found in the SSP"]
    assert all(isinstance(p, MissingResourceError) for p in probs)
    with pytest.raises(SSPValidationError, match="2 problem"):
        read_ssp(tmp_path / "ssp")


def test_unconnected_input_without_start(tmp_path, fmus):
    ns = Component("ns", "resources/NoStart.fmu", connectors=[real("u", "input", "lbmol/h")])
    sd = column_system()
    sd.system.elements.append(ns)
    msg = only(problems_of(sd, tmp_path, fmus), UnconnectedInputError)
    assert msg == ("SystemStructure.ssd, line 46: Component 'ns' connector 'u': input 'u' of FMU "
                   "'resources/NoStart.fmu' is neither connected nor set by a parameter binding, "
                   "and the FMU gives it no start value")
    # also without a connector for it
    ns.connectors = []
    msg = only(problems_of(sd, tmp_path / "b", fmus), UnconnectedInputError)
    assert "Component 'ns' (input 'u' has no connector)" in msg
    # connected: fine ('w' has a start value, so it may stay open)
    ns.connectors = [real("u", "input", "lbmol/h")]
    sd.system.connections.append(Connection("lab", "D", "ns", "u"))
    assert problems_of(sd, tmp_path / "c", fmus) == []
    # bound: fine too
    sd.system.connections.pop()
    ns.parameter_bindings = [ParameterBinding(parameter_set=ParameterSet("ns", [
        Parameter("u", "Real", 1.5)]))]
    assert problems_of(sd, tmp_path / "d", fmus) == []


def test_type_mismatch(tmp_path, fmus):
    sd = column_system()
    sd.system.elements[0].connectors.append(Connector("hydraulicLimit", "output", "Boolean"))
    sd.system.connections[0] = Connection("lab", "hydraulicLimit", "hp", "z")
    msg = only(problems_of(sd, tmp_path, fmus), TypeMismatchError)
    assert msg == ("SystemStructure.ssd, line 49: Connection lab.hydraulicLimit -> hp.z in System "
                   "'columns': type Boolean of Component 'lab' connector 'hydraulicLimit' does not "
                   "match type Real of Component 'hp' connector 'z'")
    # a connector typed differently from its FMU variable
    sd = column_system()
    sd.system.elements[0].connectors[2] = Connector("V", "input", "Integer")
    msg = only(problems_of(sd, tmp_path / "b", fmus), TypeMismatchError)
    assert msg.endswith("Component 'lab' connector 'V': connector type Integer does not match the "
                        "FMU variable's type Real in 'resources/LabColumn.fmu'")


def test_unit_mismatch(tmp_path, fmus):
    sd = column_system()
    sd.system.connections[0] = Connection("lab", "D", "hp", "z")       # lbmol/h -> mol/mol
    sd.system.connections[1] = Connection("lab", "xD", "hp", "F")      # mol/mol -> lbmol/h
    probs = problems_of(sd, tmp_path, fmus)
    assert [type(p) for p in probs] == [UnitMismatchError, UnitMismatchError]
    assert str(probs[0]) == (
        "SystemStructure.ssd, line 46: Connection lab.D -> hp.z in System 'columns': Component 'lab' "
        "connector 'D' -> Component 'hp' connector 'z': unit 'lbmol/h' [s^-1 mol, factor 0.125998] "
        "cannot be converted to 'mol/mol' [1]: different dimensions")
    # a connector unit that differs from the FMU's
    sd = column_system()
    sd.units.append(Unit("mol/s", BaseUnit(mol=1, s=-1)))
    sd.system.elements[0].connectors[1] = real("D", "output", "mol/s")
    msg = only(problems_of(sd, tmp_path / "b", fmus), UnitMismatchError)
    assert msg.endswith("Component 'lab' connector 'D': connector unit 'mol/s' differs from the FMU "
                        "variable's unit 'lbmol/h' in 'resources/LabColumn.fmu' (a connector must use "
                        "its variable's unit; convert in the connection instead)")
    # an undefined unit
    sd = column_system()
    sd.system.elements[0].connectors[1] = real("D", "output", "furlong/fortnight")
    probs = problems_of(sd, tmp_path / "c", fmus)       # on the connector and its connection
    assert [type(p) for p in probs] == [UnitMismatchError, UnitMismatchError]
    assert all("unit 'furlong/fortnight' has no definition (neither in the SSD/SSV Units nor in "
               "the FMU's UnitDefinitions)" in str(p) for p in probs)


def test_unknown_connector_element_and_fmu_variable(tmp_path, fmus):
    sd = column_system()
    sd.system.connections.append(Connection("lab", "Q", "hp", "F"))
    sd.system.connections.append(Connection("pump", "y", "hp", "z"))
    probs = problems_of(sd, tmp_path, fmus)
    assert [type(p) for p in probs] == [UnknownConnectorError, UnknownElementError]
    assert str(probs[0]) == ("SystemStructure.ssd, line 50: Connection lab.Q -> hp.F in System "
                             "'columns': Component 'lab' has no connector 'Q'")
    assert str(probs[1]) == ("SystemStructure.ssd, line 51: Connection pump.y -> hp.z in System "
                             "'columns': System 'columns' has no element 'pump'")
    sd = column_system()
    sd.system.elements[0].connectors.append(real("Q", "output"))
    msg = only(problems_of(sd, tmp_path / "b", fmus), UnknownConnectorError)
    assert msg.endswith("Component 'lab' connector 'Q': connector 'Q' is not a variable of the FMU "
                        "'resources/LabColumn.fmu' (model 'LabColumn')")


def test_causality_mismatch(tmp_path, fmus):
    sd = column_system()
    sd.system.elements[0].connectors[0] = real("xD", "input", "mol/mol")
    probs = problems_of(sd, tmp_path, fmus)
    assert isinstance(probs[0], CausalityMismatchError)
    assert str(probs[0]).endswith("Component 'lab' connector 'xD': connector kind 'input' does not "
                                  "match the FMU variable's causality 'output' (variability "
                                  "'continuous') in 'resources/LabColumn.fmu'; expected kind 'output'")
    # the connection lab.xD -> hp.z is then input -> input
    assert isinstance(probs[1], ConnectionKindError)


def test_connection_kinds_and_multiple_sources(tmp_path, fmus):
    sd = column_system()
    sd.system.connections.append(Connection("lab", "xD", "hp", "xB"))   # output -> output
    assert "connector kinds 'output' -> 'output' do not connect" in \
        only(problems_of(sd, tmp_path, fmus), ConnectionKindError)
    sd = column_system()
    sd.system.elements[0].connectors.append(real("xB", "output", "mol/mol"))
    sd.system.connections.append(Connection("lab", "xB", "hp", "z"))
    msg = only(problems_of(sd, tmp_path / "b", fmus), MultipleSourcesError)
    assert msg.endswith("Component 'hp' connector 'z': target of 2 connections (Connection "
                        "lab.xD -> hp.z; Connection lab.xB -> hp.z): an input or parameter takes "
                        "exactly one source")


def test_duplicate_names(tmp_path, fmus):
    sd = column_system()
    sd.system.elements.append(Component("lab", LAB))
    assert "element name 'lab' is used more than once" in \
        only(problems_of(sd, tmp_path, fmus), DuplicateNameError)
    sd = column_system()
    sd.system.elements[0].connectors.append(real("V", "input", "lbmol/h"))
    assert "Component 'lab': connector 'V' is declared more than once" in \
        only(problems_of(sd, tmp_path / "b", fmus), DuplicateNameError)
    sd = column_system()
    sd.system.elements[0].parameter_bindings[0].parameter_set.parameters.append(
        Parameter("V", "Real", 0.3))
    assert "parameter 'V' appears more than once in ParameterSet 'lab-start'" in \
        only(problems_of(sd, tmp_path / "c", fmus), DuplicateNameError)


# ---- units along connections ------------------------------------------------------------------

def si_system(suppress: bool = False) -> SystemDescription:
    """labsi.D [mol/s] -> hp.F [lbmol/h] with factor 2, offset 1."""
    labsi = Component("labsi", "resources/LabColumnSI.fmu", connectors=[real("D", "output", "mol/s")])
    hp = Component("hp", HP, connectors=[real("F", "input", "lbmol/h")])
    return SystemDescription("si", System("s", elements=[labsi, hp], connections=[
        Connection("labsi", "D", "hp", "F", LinearTransformation(2.0, 1.0),
                   suppress_unit_conversion=suppress)]))


def test_unit_conversion_between_fmus(tmp_path, fmus):
    flat = flatten(read_ssp(save(si_system(), tmp_path / "a", fmus)))
    (c,) = flat.connections
    assert (c.start_unit, c.end_unit) == ("mol/s", "lbmol/h")        # units from the FMUs
    assert c.factor == pytest.approx(2.0 / LBMOL_H, rel=1e-15) and c.offset == 1.0
    assert c.apply(LBMOL_H) == pytest.approx(3.0)                    # 1 lbmol/h -> 2 * 1 + 1
    flat = flatten(read_ssp(save(si_system(True), tmp_path / "b", fmus)))
    assert (flat.connections[0].factor, flat.connections[0].offset) == (2.0, 1.0)


def hierarchical_system() -> SystemDescription:
    """labsi.D [mol/s] -> sub.Fin [kmol/h] -> sub.hp.F [lbmol/h]; sub.hp.xB -> sub.xBout -> xB;
    top-level input feed [mol/mol] -> labsi.z; bindings on every level."""
    hp = Component("hp", HP, connectors=[real("F", "input", "lbmol/h"), real("xB", "output", "mol/mol"),
                                         real("z", "input", "mol/mol")],
                   parameter_bindings=[ParameterBinding(parameter_set=ParameterSet("hp", [
                       Parameter("eta", "Real", 0.7), Parameter("L", "Real", 170.0)]))])
    sub = System("sub", elements=[hp],
                 connectors=[Connector("Fin", "input", "Real", "kmol/h"),
                             Connector("xBout", "output", "Real"),
                             Connector("zin", "input")],
                 connections=[Connection(None, "Fin", "hp", "F", LinearTransformation(1.1)),
                              Connection("hp", "xB", None, "xBout"),
                              Connection(None, "zin", "hp", "z")],
                 parameter_bindings=[ParameterBinding(parameter_set=ParameterSet("sub", [
                     Parameter("hp.eta", "Real", 0.75), Parameter("zin", "Real", 0.4)]))])
    labsi = Component("labsi", "resources/LabColumnSI.fmu",
                      connectors=[real("D", "output", "mol/s"), real("z", "input", "mol/mol")])
    top = System("top", elements=[labsi, sub],
                 connectors=[Connector("feed", "input", "Real", "mol/mol"),
                             Connector("xB", "output", "Real", "mol/mol")],
                 connections=[Connection("labsi", "D", "sub", "Fin", LinearTransformation(1.0, 0.36)),
                              Connection("sub", "xBout", None, "xB"),
                              Connection(None, "feed", "labsi", "z", LinearTransformation(0.5, 0.1))],
                 parameter_bindings=[ParameterBinding(parameter_set=ParameterSet("top", [
                     Parameter("feed", "Real", 0.6), Parameter("sub.hp.L", "Real", 180.0)]))])
    return SystemDescription("nested", top, units=[
        Unit("mol/mol"), Unit("kmol/h", BaseUnit(mol=1, s=-1, factor=1 / 3.6))])


def test_hierarchical_system_resolves_through_sub_system_connectors(tmp_path, fmus):
    sd = read_ssp(save(hierarchical_system(), tmp_path / "h", fmus))
    flat = flatten(sd)
    assert [i.name for i in flat.instances] == ["labsi", "sub.hp"]
    (c,) = flat.connections
    assert (c.start_instance, c.start_variable, c.end_instance, c.end_variable) == \
        ("labsi", "D", "sub.hp", "F")
    # mol/s -> kmol/h (x3.6), +0.36 kmol/h, -> lbmol/h, x1.1
    to_lb = (1 / 3.6) / LBMOL_H
    assert c.factor == pytest.approx(3.6 * to_lb * 1.1, rel=1e-14)
    assert c.offset == pytest.approx(0.36 * to_lb * 1.1, rel=1e-14)
    assert len(c.via) == 2
    assert flat.outputs["xB"].instance == "sub.hp" and flat.outputs["xB"].variable == "xB"
    assert [(t.instance, t.variable, t.factor, t.offset) for t in flat.external_inputs["feed"]] == \
        [("labsi", "z", 0.5, 0.1)]
    p = flat.parameters
    assert p["labsi"] == {"z": pytest.approx(0.4)}         # feed 0.6 through 0.5 x + 0.1
    # sub.hp: eta from sub (level 1) beats hp's own (level 2); L from top (level 0) beats both;
    # z from sub's connector zin
    assert p["sub.hp"] == {"eta": 0.75, "L": 180.0, "z": 0.4}
    assert "via System 'sub' connector 'zin'" in flat.bound["sub.hp"]["z"].origin


def test_flat_variant_keeps_the_resolved_system(tmp_path, fmus):
    sd = read_ssp(save(hierarchical_system(), tmp_path / "h", fmus))
    flat = flatten(sd)
    variant, files = flat_variant(sd, bindings="ssv")
    assert set(files) == {"resources/labsi.ssv", "resources/sub_hp.ssv"}
    assert variant.system.connectors == [] and all(isinstance(e, Component)
                                                   for e in variant.system.elements)
    (conn,) = variant.system.connections
    assert conn.start_element == "labsi" and conn.end_element == "sub_hp"
    assert conn.suppress_unit_conversion        # units differ: conversion folded into the factor
    d = save(variant, tmp_path / "flat", fmus, files=files)
    again = flatten(read_ssp(d))
    assert again.problems == []
    (c2,) = again.connections
    (c1,) = flat.connections
    assert (c2.factor, c2.offset) == (c1.factor, c1.offset)
    assert again.parameters == {"labsi": flat.parameters["labsi"],
                                "sub_hp": flat.parameters["sub.hp"]}


# ---- parameter bindings -----------------------------------------------------------------------

def bound_system() -> SystemDescription:
    sd = column_system()
    hp = sd.system.elements[1]
    hp_values = ParameterSet("hp-design", [
        Parameter("efficiency", "Real", 80.0, unit="%"),      # -> eta, converted to 1, + 0.05
        Parameter("reflux", "Real", 22.5, unit="mol/s"),      # -> L in lbmol/h
        Parameter("steady", "Boolean", True),                 # -> initSteady, mapped to False
        Parameter("method", "Integer", 1)],                   # -> integrator, mapped to 2
        units=[Unit("%", BaseUnit(factor=0.01)), Unit("mol/s", BaseUnit(mol=1, s=-1))])
    hp_map = ParameterMapping([
        MappingEntry("efficiency", "eta", LinearTransformation(1.0, 0.05)),
        MappingEntry("reflux", "L"),
        MappingEntry("steady", "initSteady", MappingTransformation("Boolean", [(True, False)])),
        MappingEntry("method", "integrator", MappingTransformation("Integer", [(1, 2), (2, 1)]))])
    hp.parameter_bindings = [
        ParameterBinding(source="resources/hp.ssv", parameter_set=hp_values,
                         mapping_source="resources/hp.ssm", mapping=hp_map),
        ParameterBinding(parameter_set=ParameterSet("hp-run", [
            Parameter("dtInternal", "Real", 2.0), Parameter("MB", "Real", 5.0)]))]
    sd.system.parameter_bindings = [
        ParameterBinding(source="resources/system.ssv", prefix="hp.", parameter_set=ParameterSet(
            "system", [Parameter("dtInternal", "Real", 0.5), Parameter("Fnominal", "Real", 1.0)]),
            mapping=ParameterMapping([MappingEntry("hp.Fnominal", "lab.F",
                                                   LinearTransformation(0.3, 0.05))])),
        ParameterBinding(parameter_set=ParameterSet("later", [Parameter("hp.MD", "Real", 2.0)]))]
    return sd


def test_bindings_inline_and_ssv_with_mapping_and_transformation(tmp_path, fmus):
    sd = read_ssp(save(bound_system(), tmp_path / "b.ssp", fmus))
    assert (tmp_path / "b.ssp").exists()
    flat = flatten(sd)
    assert flat.problems == []
    assert flat.parameters["lab"] == {"V": 0.25, "F": pytest.approx(0.35)}
    hp = flat.parameters["hp"]
    assert hp["eta"] == pytest.approx(0.85, rel=1e-15)          # 80 % -> 0.8, + 0.05
    assert hp["L"] == pytest.approx(22.5 / LBMOL_H, rel=1e-15)  # mol/s -> lbmol/h
    assert hp["initSteady"] is False and hp["integrator"] == 2
    assert hp["dtInternal"] == 0.5          # the system's binding beats the component's 2.0
    assert hp["MB"] == 5.0 and hp["MD"] == 2.0
    assert flat.bound["hp"]["L"].origin == "resources/hp.ssv: Parameter 'reflux' (Component 'hp' " \
                                           "ParameterBinding 1)"
    assert flat.bound["hp"]["dtInternal"].level == 0


def test_later_binding_wins_at_the_same_element(tmp_path, fmus):
    sd = column_system()
    sd.system.elements[0].parameter_bindings.append(ParameterBinding(parameter_set=ParameterSet(
        "override", [Parameter("V", "Real", 0.26)])))
    assert flatten(read_ssp(save(sd, tmp_path / "x", fmus))).parameters["lab"] == {"V": 0.26}


def test_binding_problems(tmp_path, fmus):
    sd = column_system()
    sd.system.elements[0].parameter_bindings[0].parameter_set.parameters += [
        Parameter("xD", "Real", 0.5),                    # output, initial calculated
        Parameter("initSteady", "Real", 1.0),            # Boolean variable
        Parameter("F", "Real", 0.3, unit="mol/mol"),     # lbmol/h variable
        Parameter("nothing", "Real", 1.0)]               # no such variable: warning only
    probs = problems_of(sd, tmp_path, fmus)
    kinds = [type(p) for p in probs]
    assert kinds == [BindingError, TypeMismatchError, UnitMismatchError, UnmatchedParameterWarning]
    assert str(probs[0]).endswith("parameter 'xD' cannot set 'xD' of 'lab': causality 'output', "
                                  "variability 'continuous', initial 'calculated' (only variables "
                                  "with initial exact/approx that are not constant can be set)")
    assert "parameter 'initSteady' of type Real cannot set variable 'initSteady' of type Boolean" \
        in str(probs[1])
    assert "'mol/mol' [1] cannot be converted to 'lbmol/h'" in str(probs[2])
    assert probs[3].severity == "warning"
    assert "parameter 'nothing' (from 'nothing') matches no variable or connector of Component " \
           "'lab'; ignored" in str(probs[3])
    # a warning alone does not stop reading
    sd.system.elements[0].parameter_bindings[0].parameter_set.parameters = [
        Parameter("nothing", "Real", 1.0)]
    assert [type(p) for p in check(read_ssp(save(sd, tmp_path / "w", fmus)))] == \
        [UnmatchedParameterWarning]


# ---- units and unsupported features -----------------------------------------------------------

def test_unit_algebra():
    from neurocosim.ssp.units import conversion, unit_conversion

    degF = Unit("degF", BaseUnit(K=1, factor=5 / 9, offset=255.3722222222222))
    degC = Unit("degC", BaseUnit(K=1, offset=273.15))
    K = Unit("K", BaseUnit(K=1))
    assert conversion(degF, K)(212.0) == pytest.approx(373.15, abs=1e-12)
    assert conversion(degF, degC)(32.0) == pytest.approx(0.0, abs=1e-12)
    assert conversion(degC, degF)(100.0) == pytest.approx(212.0, abs=1e-12)
    assert conversion(K, Unit("m", BaseUnit(m=1))) is None
    lb = Unit("lbmol/h", BaseUnit(mol=1, s=-1, factor=LBMOL_H))
    conv, reason = unit_conversion("lbmol/h", "mol/mol", [[lb, Unit("mol/mol")]], [[Unit("mol/mol")]])
    assert conv is None and "different dimensions" in reason
    conv, reason = unit_conversion("lbmol/h", "kmol/h", [[lb]],
                                   [[Unit("kmol/h", BaseUnit(mol=1, s=-1, factor=1 / 3.6))]])
    assert reason is None and conv.factor == pytest.approx(0.45359237, rel=1e-14)


def test_unsupported_features_are_named(tmp_path, fmus):
    from neurocosim.ssp import UnsupportedFeatureError

    sd = column_system()
    sd.system.elements[1].type = "application/x-ssp-package"
    msg = only(problems_of(sd, tmp_path, fmus), UnsupportedFeatureError)
    assert msg.endswith("Component 'hp': component type 'application/x-ssp-package' is not "
                        "supported (only application/x-fmu-sharedlibrary)")
    sd = column_system()
    sd.system.elements[1].parameter_bindings = [ParameterBinding(source="resources/p.ssv",
                                                                 source_base="component")]
    d = save(sd, tmp_path / "b", fmus)
    with pytest.raises(UnsupportedFeatureError, match="sourceBase=\"component\""):
        read_ssp(d)
