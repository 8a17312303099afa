"""Adding a plant is one folder plus one registration: a first-order lag (tests/toy_lag/: lag.c over
the shared glue fmus/common, component.py registering it) copied into a temporary folder outside
the package, registered with `load_components`, built for FMI 2 and 3 by the project's builder,
validated (fmpy, and `neurocosim check`), and run with fmpy against the analytic step response."""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import neurocosim.components as registry
from neurocosim.fmubuild import build_all

TEMPLATE = Path(__file__).resolve().parent / "toy_lag"


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """The toy folder copied out of the repository, registered; unregistered afterwards."""
    folder = tmp_path_factory.mktemp("components") / "ToyLag"
    shutil.copytree(TEMPLATE, folder)
    added = registry.load_components(folder)
    try:
        yield folder, added
    finally:
        for comp in added:
            registry.unregister(comp.name)


@pytest.fixture(scope="module")
def toy_fmus(toy, tmp_path_factory):
    out = tmp_path_factory.mktemp("toy-build")
    paths = build_all(["ToyLag"], (2, 3), dist_dir=out / "dist", work_dir=out / "work")
    return {int(p.parent.name[-1]): p for p in paths}


def test_one_registration_makes_a_component(toy):
    folder, added = toy
    assert [c.name for c in added] == ["ToyLag"]
    comp = registry.get("ToyLag")
    assert comp.kind == "plant" and comp.c_dirs == (folder.resolve(),)
    assert "ToyLag" in registry.names(kind="plant")
    # the project's own components are untouched by it
    assert "LabColumn" in registry.names(kind="plant") and registry.get("LabColumn").system == "columns"


def test_registration_errors_are_clear(toy):
    comp = registry.get("ToyLag")
    with pytest.raises(ValueError, match="already registered"):
        registry.register(registry.Component(**{**comp.__dict__, "description": "another"}))
    with pytest.raises(ValueError, match="kind"):
        registry.Component(name="X", kind="gizmo", system="toy", builder=comp.builder)
    with pytest.raises(ValueError, match="form 'package.module:attribute'"):
        registry.resolve("no_colon_here")
    with pytest.raises(FileNotFoundError, match="component.py"):
        registry.load_components(TEMPLATE.parent / "no-such-folder")


@pytest.mark.parametrize("version", [2, 3])
def test_toy_fmu_validates(toy_fmus, version):
    path = toy_fmus[version]
    assert path.name == "ToyLag.fmu" and path.parent.name == f"fmi{version}"
    assert validate_fmu(str(path)) == []


def test_toy_fmus_pass_the_project_checker(toy_fmus, tmp_path):
    """`neurocosim check` (XSD, call sequences, NaN/Inf on every input and parameter, stop time,
    states, a long run) on both FMUs: exit status 0 = no case failed."""
    proc = subprocess.run([sys.executable, "-m", "neurocosim", "check", str(toy_fmus[2]), str(toy_fmus[3]),
                           "--steps", "200", "--timeout", "60", "--junit", str(tmp_path / "junit.xml")],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert (tmp_path / "junit.xml").read_text().count("<testcase") > 10


@pytest.mark.parametrize("version", [2, 3])
def test_toy_step_response_is_the_analytic_lag(toy_fmus, version):
    hints = registry.get("ToyLag").tests
    step, n = hints.short_run
    res = simulate_fmu(str(toy_fmus[version]), stop_time=step * n, output_interval=step,
                       start_values={**hints.start_values, "tau": 4.0, "K": 3.0}, output=["y"])
    t, y = res["time"], res["y"]
    assert len(t) == n + 1 and t[-1] == pytest.approx(step * n)
    expected = 3.0 * hints.start_values["u"] * (1.0 - np.exp(-t / 4.0))
    np.testing.assert_allclose(y, expected, rtol=hints.rtol, atol=1e-12)
    assert y[-1] > 0.99 * 3.0 * (1.0 - math.exp(-step * n / 4.0))     # it moved (not a constant)
