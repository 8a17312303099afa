"""The component registry (neurocosim.components) is complete and consistent: every reference
resolves, every declared folder and Modelica class exists, the readers (builder, Modelica check,
compliance suite, docs) see the same list."""
from __future__ import annotations

import importlib
from pathlib import Path

import pytest

import neurocosim.components as registry
from neurocosim.components.__main__ import BEGIN, END, with_table

REPO = Path(__file__).resolve().parents[1]
COMPONENTS = registry.components()


def test_the_project_registers_all_its_fmus():
    names = [c.name for c in COMPONENTS]
    assert len(names) == len(set(names)) == 18
    assert {c.kind for c in COMPONENTS} == set(registry.KINDS)
    assert {s.name for s in registry.systems()} == {"columns", "motor", "chemostat"}
    assert {c.system for c in COMPONENTS} <= {"columns", "motor", "chemostat", "shared"}


@pytest.mark.parametrize("comp", COMPONENTS, ids=lambda c: c.name)
def test_component_references_resolve(comp):
    assert comp.c_dirs and all(d.is_dir() and any(d.glob("*.c")) for d in comp.c_dirs)
    assert all(p.exists() for p in comp.python_sources + comp.inputs)
    assert callable(registry.resolve(comp.builder))
    assert callable(registry.resolve(comp.variables))
    if comp.steady is not None:
        assert callable(registry.resolve(comp.steady))
    if comp.modelica is not None:
        package, _, cls = comp.modelica.cls.rpartition(".")
        mo = REPO / "modelica_src" / Path(*package.split(".")) / f"{cls}.mo"
        assert mo.is_file(), mo
        assert comp.modelica.inputs and comp.modelica.solver[1] > 0


@pytest.mark.parametrize("system", registry.systems(), ids=lambda s: s.name)
def test_system_references_resolve(system):
    refs = [system.reproduce, *system.tuners.values(), *system.ssp_writers]
    assert all(callable(registry.resolve(r)) for r in refs if r is not None)
    assert system.ssp_writers and system.tuners
    if system.identify:
        ident = importlib.import_module(system.identify)
        for attr in ("SEED", "MODEL_DIR", "REPORT_DIR", "identify"):
            assert hasattr(ident, attr), f"{system.identify}.{attr}"


def test_readers_see_the_registry():
    from conftest import ALL_FMU_NAMES, FAILING_STEP, FMU_NAMES

    from neurocosim import modelica_sim
    from neurocosim.fmubuild import FMU_SOURCES

    assert list(FMU_SOURCES) == [c.name for c in COMPONENTS]
    assert set(ALL_FMU_NAMES) == {c.name for c in COMPONENTS} - {"Schedule1x256", "Schedule1x512"}   # build variants
    assert FMU_NAMES == ("LabColumn", "HighPurityColumn")
    assert FAILING_STEP["Chemostat"] == registry.get("Chemostat").tests.failing_step
    assert set(modelica_sim.MODELS) == {c.name for c in registry.with_modelica()} == {
        "LabColumn", "HighPurityColumn", "InductionMotorDrive", "Chemostat"}


def test_architecture_doc_lists_the_registry():
    text = (REPO / "docs" / "architecture.md").read_text()
    assert BEGIN in text and END in text
    assert with_table(text, registry.markdown_table()) == text, \
        "docs/architecture.md is stale: run `python -m neurocosim.components --doc docs/architecture.md`"


def test_unknown_names_are_clear_errors():
    with pytest.raises(KeyError, match="unknown component 'Nope'"):
        registry.get("Nope")
    with pytest.raises(KeyError, match="unknown system"):
        registry.system("nope")
    with pytest.raises(ValueError, match="unknown FMU"):
        from neurocosim.fmubuild import build_all
        build_all(["Nope"])


def test_entry_point_components_are_loaded(tmp_path, monkeypatch):
    """A package names its registration module under the entry-point group neurocosim.components."""
    import importlib.metadata
    import sys

    (tmp_path / "ep_toy_registration.py").write_text(
        "from neurocosim.components import Component, register\n"
        "register(Component(name='EpToy', kind='plant', system='toy', builder='ep_toy_registration:sources'))\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    ep = importlib.metadata.EntryPoint(name="ep-toy", value="ep_toy_registration", group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(importlib.metadata, "entry_points",
                        lambda group=None: [ep] if group == registry.ENTRY_POINT_GROUP else [])
    try:
        registry._load_entry_points()
        assert registry.get("EpToy").system == "toy"
    finally:
        registry.unregister("EpToy")
        sys.modules.pop("ep_toy_registration", None)
    assert "EpToy" not in registry.names()


def test_cli_per_system_verbs_name_the_registered_choices():
    from typer.testing import CliRunner

    from neurocosim.cli import app

    runner = CliRunner()
    cases = [(["identify", "nope"], "'motor', 'chemostat'"),
             (["reproduce", "nope"], "'columns', 'motor', 'chemostat'"),
             (["tune", "--controller", "nope"], "NARX_Chemostat"),
             (["reproduce", "columns", "--seeds", "2"], "--seeds is for")]
    for args, expected in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2, (args, res.output)
        assert expected in " ".join(res.output.split()), (args, res.output)
