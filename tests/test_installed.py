"""The package installed (non-editable) works outside the checkout and writes nothing into the
checkout or into itself (issue 17, part 2).

The module fixture copies the files under version control into a temporary folder, `pip install`s
that copy (no deps, no build isolation: the dependencies come from this Python's site-packages)
into a fresh venv, and runs the `neurocosim` console script of that venv from a temporary working
directory: build --out D, make-ssps, run of a committed system, reproduce (the columns' Chapter VI
tables, as committed in docs/reproduce) and reproduce chemostat on the committed nets. After every command `git status --porcelain` of
the checkout is what it was before, and the installed package's files are unchanged.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SYSTEM = "LabColumn_openloop_V"                 # the committed SSP the test runs


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=REPO, check=True, capture_output=True, text=True).stdout


def _tracked_files() -> List[str]:
    """Files under version control plus new ones not ignored (this working tree, not HEAD)."""
    return [f for f in _git("ls-files", "--cached", "--others", "--exclude-standard", "-z").split("\0")
            if f and (REPO / f).is_file()]


def _tree_state(root: Path) -> Dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


def _clean_env() -> Dict[str, str]:
    """The environment without what would put the checkout's package first (PYTHONPATH=python) or
    redirect the FMU and build folders."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NEUROCOSIM_FMUS", "NEUROCOSIM_WORK")}


class Installed:
    def __init__(self, venv: Path, cwd: Path, package: Path) -> None:
        self.venv, self.cwd, self.package = venv, cwd, package
        self.env = _clean_env()
        self.env["NEUROCOSIM_WORK"] = str(cwd.parent / "build-work")    # not the shared ~/.cache build folder
        self.env["COLUMNS"] = "250"                                      # error messages on one line
        self.git_status = _git("status", "--porcelain")
        self.package_state = _tree_state(package)

    def run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        proc = subprocess.run([str(self.venv / "bin" / "neurocosim"), *args], cwd=self.cwd, env=self.env,
                              capture_output=True, text=True, timeout=600)
        if check:
            assert proc.returncode == 0, f"neurocosim {' '.join(args)}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
        assert _git("status", "--porcelain") == self.git_status, f"neurocosim {' '.join(args)} changed the checkout"
        assert _tree_state(self.package) == self.package_state, f"neurocosim {' '.join(args)} wrote into the package"
        return proc

    def python(self, code: str) -> str:
        return subprocess.run([str(self.venv / "bin" / "python"), "-c", code], cwd=self.cwd, env=self.env,
                              check=True, capture_output=True, text=True).stdout.strip()


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Installed:
    root = tmp_path_factory.mktemp("installed")
    src = root / "src"
    for f in _tracked_files():
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / f, src / f)
    venv = root / "venv"
    env = _clean_env()
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True, env=env)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(root / "wheel"), str(src)],
                   check=True, capture_output=True, env=env)
    wheel = next((root / "wheel").glob("neurocosim-*.whl"))
    # --ignore-installed: the editable install of a checkout in the system site-packages stays there
    subprocess.run([*pip, "install", "--no-deps", "--ignore-installed", str(wheel)], check=True, capture_output=True,
                   env=env)
    cwd = root / "work"
    cwd.mkdir()
    package = Path(subprocess.run([str(venv / "bin" / "python"), "-c", "import neurocosim; print(neurocosim.__file__)"],
                                  cwd=cwd, check=True, capture_output=True, text=True, env=env).stdout.strip()).parent
    inst = Installed(venv, cwd, package)
    inst.wheel = wheel
    return inst


def test_the_wheel_ships_every_committed_data_file(installed):
    """fmus/ (without the built FMUs), modelica_src/ and ssp/ under version control are all in the
    wheel under neurocosim/data/, and nothing else is."""
    names = zipfile.ZipFile(installed.wheel).namelist()
    shipped = {n[len("neurocosim/data/"):] for n in names if n.startswith("neurocosim/data/")}
    tracked = {f for f in _tracked_files() if f.split("/")[0] in ("fmus", "modelica_src", "ssp")
               and not f.startswith("fmus/dist/")}
    assert shipped == tracked
    assert any(f.startswith("fmus/models/LabColumn/inverse.onnx") for f in shipped)


def test_installed_package_is_not_the_checkout(installed):
    assert installed.package.is_relative_to(installed.venv)
    info = json.loads(installed.python("import json, neurocosim.resources as r; print(json.dumps("
                                       "[str(r.CHECKOUT), str(r.DATA_ROOT), str(r.DIST_DIR)]))"))
    assert info[0] == "None"
    assert Path(info[1]) == installed.package / "data"
    assert Path(info[2]) == installed.cwd / "fmus" / "dist"           # outside a checkout: under the CWD
    assert installed.run("--version").stdout.strip() == f"neurocosim {installed.python('import neurocosim; print(neurocosim.__version__)')}"
    assert "make-ssps" in installed.run("-h").stdout


def test_build_make_ssps_run_reproduce_outside_the_checkout(installed):
    installed.run("build", "--out", "D")
    fmus = {p.name for p in (installed.cwd / "D" / "fmi2").glob("*.fmu")}
    assert {"LabColumn", "Disturbances", "Instruments", "Chemostat", "NARX_Chemostat"} <= {f[:-4] for f in fmus}
    assert len(list((installed.cwd / "D" / "fmi3").glob("*.fmu"))) == len(fmus)

    installed.run("--fmus", "D", "make-ssps", "--out", "S")
    shipped = installed.package / "data" / "ssp" / SYSTEM / "SystemStructure.ssd"
    assert (installed.cwd / "S" / SYSTEM / "SystemStructure.ssd").read_bytes() == shipped.read_bytes()
    assert (installed.cwd / "S" / f"{SYSTEM}.ssp").is_file()

    installed.run("run", f"S/{SYSTEM}.ssp")                       # default --out: results/run under the CWD
    report = json.loads((installed.cwd / "results" / "run" / "report.json").read_text())
    assert report["status"] == "ok"
    xD = np.load(installed.cwd / "results" / "run" / "results.npz")["result"]["column.xD"]
    assert len(xD) > 100 and np.all(np.isfinite(xD)) and np.ptp(xD) > 0          # the V step moves xD

    # the Chapter VI reproduction (13 runs of 50-60 h on dask, ~1 min): the committed metrics
    installed.run("--fmus", "D", "reproduce", "--out", "R/columns")
    committed = json.loads((REPO / "docs" / "reproduce" / "metrics.json").read_text())
    assert json.loads((installed.cwd / "R" / "columns" / "metrics.json").read_text()) == committed

    installed.run("--fmus", "D", "reproduce", "chemostat", "--reuse-nets", "--out", "R/chemostat")
    ours = (installed.cwd / "R" / "chemostat" / "report.md").read_text()
    table = lambda text: [line for line in text.splitlines() if line.startswith("|")]
    # the committed nets and tuning give the committed report's table (docs/chemostat/control.md)
    assert table(ours) and table(ours) == table((REPO / "docs" / "chemostat" / "control.md").read_text())


def test_update_repo_is_refused_when_installed(installed):
    proc = installed.run("make-ssps", "--update-repo", "--no-pack", check=False)
    assert proc.returncode == 2
    assert re.search(r"source\s+checkout", proc.stderr), proc.stderr
    assert not (installed.cwd / "results" / "ssp").exists()


# ------------------------------------------------------------------ in the checkout (fast)

def test_resources_in_the_checkout_point_at_it():
    from neurocosim import resources

    assert resources.CHECKOUT == REPO and resources.DATA_ROOT == REPO
    assert resources.MODELS_DIR == REPO / "fmus" / "models" and resources.SSP_DIR == REPO / "ssp"
    assert resources.shown(REPO / "ssp" / "tuning" / "PI_FF.json") == "ssp/tuning/PI_FF.json"
    assert resources.repo_path("docs", "motor") == REPO / "docs" / "motor"


def test_update_repo_needs_a_checkout(monkeypatch):
    from neurocosim import resources

    monkeypatch.setattr(resources, "CHECKOUT", None)
    with pytest.raises(resources.NotACheckout, match="source checkout"):
        resources.repo_path("ssp")


def test_out_and_update_repo_together_are_refused(tmp_path):
    from typer.testing import CliRunner

    from neurocosim.cli import app

    before = _git("status", "--porcelain")
    r = CliRunner().invoke(app, ["make-ssps", "--no-pack", "--update-repo", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "not both" in r.output
    assert not (tmp_path / "x").exists() and _git("status", "--porcelain") == before
