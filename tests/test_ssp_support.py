"""Fixtures and builders shared by the tests/test_ssp_*.py files (no tests of its own).

* `lab_fmu_path`, `hp_fmu_path`: the built FMI 2.0 LabColumn / HighPurityColumn (via the session
  fixture `built_fmus`, which rebuilds stale FMUs).
* `nostart_fmu`: a modelDescription-only FMU (never run) whose input ``u`` has no start value.
* `lab_si_fmu`: LabColumn.fmu with its modelDescription edited so that ``D`` and ``B`` are in
  ``mol/s`` (a tiny extra FMU made from an existing one, for unit conversion between FMUs).
* `column_system()`: a two-column system description used by many tests.
"""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path
from typing import Dict, Optional

import pytest

from neurocosim.ssp import (BaseUnit, Component, Connection, Connector, DefaultExperiment,
                            LinearTransformation, Parameter, ParameterBinding, ParameterSet,
                            System, SystemDescription, Unit, save_ssp)

REPO = Path(__file__).resolve().parents[1]
DIST2 = REPO / "fmus" / "dist" / "fmi2"
LBMOL_H = 0.12599788055555555          # mol/s per lbmol/h (the FMUs' UnitDefinitions)

NOSTART_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="NoStart" guid="{6d9a0c57-0000-4000-8000-000000000001}"
  generationTool="neurocosim tests" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="NoStart"/>
  <UnitDefinitions>
    <Unit name="lbmol/h"><BaseUnit mol="1" s="-1" factor="0.12599788055555555"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous">
      <Real unit="lbmol/h"/>
    </ScalarVariable>
    <ScalarVariable name="w" valueReference="2" causality="input" variability="continuous">
      <Real unit="lbmol/h" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output" variability="continuous" initial="calculated">
      <Real unit="lbmol/h"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3"/></Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def _need(built_fmus, name: str) -> Path:
    if (name, 2) in built_fmus:
        pytest.fail(f"building {name} (FMI 2) failed:\n{built_fmus[(name, 2)]}", pytrace=False)
    path = DIST2 / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} does not exist after the build", pytrace=False)
    return path


@pytest.fixture(scope="session")
def lab_fmu_path(built_fmus) -> Path:
    return _need(built_fmus, "LabColumn")


@pytest.fixture(scope="session")
def hp_fmu_path(built_fmus) -> Path:
    return _need(built_fmus, "HighPurityColumn")


@pytest.fixture(scope="session")
def nostart_fmu(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("nostart") / "NoStart.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", NOSTART_MD)
    return path


@pytest.fixture(scope="session")
def lab_si_fmu(lab_fmu_path, tmp_path_factory) -> Path:
    """LabColumn with D and B declared in mol/s (only the modelDescription differs)."""
    path = tmp_path_factory.mktemp("labsi") / "LabColumnSI.fmu"
    with zipfile.ZipFile(lab_fmu_path) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                md = data.decode()
                md = md.replace("<UnitDefinitions>", '<UnitDefinitions>\n    <Unit name="mol/s">\n'
                                '      <BaseUnit mol="1" s="-1"/>\n    </Unit>', 1)
                for var in ("D", "B"):
                    head = f'<ScalarVariable name="{var}" '
                    i = md.index(head)
                    j = md.index('unit="lbmol/h"', i)
                    md = md[:j] + 'unit="mol/s"' + md[j + len('unit="lbmol/h"'):]
                data = md.encode()
            dst.writestr(info, data)
    return path


def real(name: str, kind: str, unit: Optional[str] = None) -> Connector:
    return Connector(name, kind, "Real", unit)


def column_system(lab: str = "resources/LabColumn.fmu", hp: str = "resources/HighPurityColumn.fmu",
                  factor: float = 0.5, offset: float = 0.3) -> SystemDescription:
    """lab.xD -> hp.z (factor/offset), lab.D -> hp.F; a binding on lab; start/stop 0..600 s."""
    lab_c = Component("lab", lab, connectors=[real("xD", "output", "mol/mol"),
                                              real("D", "output", "lbmol/h"),
                                              real("V", "input", "lbmol/h")],
                      parameter_bindings=[ParameterBinding(parameter_set=ParameterSet(
                          "lab-start", [Parameter("V", "Real", 0.25, unit="lbmol/h")]))])
    hp_c = Component("hp", hp, connectors=[real("z", "input", "mol/mol"),
                                           real("F", "input", "lbmol/h"),
                                           real("xB", "output", "mol/mol")])
    system = System("columns", elements=[lab_c, hp_c], connections=[
        Connection("lab", "xD", "hp", "z", LinearTransformation(factor, offset)),
        Connection("lab", "D", "hp", "F")])
    return SystemDescription("TwoColumns", system, units=[
        Unit("mol/mol"), Unit("lbmol/h", BaseUnit(mol=1, s=-1, factor=LBMOL_H))],
        default_experiment=DefaultExperiment(0.0, 600.0), meta={"generationTool": "neurocosim tests"})


def save(sd: SystemDescription, path: Path, fmus: Dict[str, Path], **kw) -> Path:
    """save_ssp with {archive name: FMU file}."""
    return save_ssp(sd, path, resources={k: str(v) for k, v in fmus.items()}, **kw)


def copy_fmu(src: Path, directory: Path, name: Optional[str] = None) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    dst = directory / (name or src.name)
    shutil.copyfile(src, dst)
    return dst
