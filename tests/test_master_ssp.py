"""simulate_ssp and `neurocosim run` on an SSP: bindings and linear transformations honoured,
the same numbers as the system built by hand, results and figure written."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from neurocosim.master import ComponentSpec, ConnectionSpec, SystemSpec, simulate_ssp, simulate_system
from test_ssp_support import column_system, hp_fmu_path, lab_fmu_path, save  # noqa: F401 (fixtures)


@pytest.fixture
def two_columns_ssp(lab_fmu_path, hp_fmu_path, tmp_path):
    return save(column_system(), tmp_path / "two.ssp",
                {"resources/LabColumn.fmu": lab_fmu_path, "resources/HighPurityColumn.fmu": hp_fmu_path})


def test_simulate_ssp_equals_the_system_built_by_hand(two_columns_ssp, lab_fmu_path, hp_fmu_path):
    out = ["lab.xD", "lab.D", "hp.z", "hp.F", "hp.xB"]
    ours = simulate_ssp(two_columns_ssp, step_size=60.0, output=out)          # stop 600 s from the SSP
    by_hand = simulate_system(SystemSpec("columns", [
        ComponentSpec("lab", lab_fmu_path, {"V": 0.25}), ComponentSpec("hp", hp_fmu_path)], [
        ConnectionSpec("lab", "xD", "hp", "z", 0.5, 0.3), ConnectionSpec("lab", "D", "hp", "F")]),
        stop_time=600.0, step_size=60.0, output=out)
    assert ours["time"][-1] == 600.0
    np.testing.assert_array_equal(ours, by_hand)
    np.testing.assert_allclose(ours["hp.z"], 0.5 * ours["lab.xD"] + 0.3, rtol=1e-15)   # the transformation
    assert ours["lab.D"][0] != pytest.approx(0.10681, abs=1e-4)                       # the binding V = 0.25 acted


def test_parameters_override_the_ssp(two_columns_ssp):
    r = simulate_ssp(two_columns_ssp, step_size=60.0, parameters={"lab.V": 0.243}, output=["lab.D"])
    assert r["lab.D"][0] == pytest.approx(0.10681, abs=1e-4)


def test_run_command(two_columns_ssp, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "neurocosim", "run", str(two_columns_ssp), "--stop", "0.5h",
                           "--out", str(out), "--plot", "--output", "lab.xD", "--output", "hp.xB"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "finished" in proc.stdout and "31 points recorded" in proc.stdout
    for name in ("results.csv", "results.npz", "report.json", "signals.png"):
        assert (out / name).stat().st_size > 0, name
