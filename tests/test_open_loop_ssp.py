"""The S1 §4.3 open-loop SSPs in ssp/: up to date with their generator, runnable by our master,
and the same trajectories in libcosim and Ecos (noise and drifts included, same seeds)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from neurocosim.experiments.columns.open_loop_ssp import SSP_DIR, STEPPED, open_loop_system, system_name, write_open_loop_ssps
from neurocosim.master import simulate_ssp
from neurocosim.plants.column import COLUMNS
from neurocosim.ssp import save_ssp, ssd_bytes

ENGINE_SCRIPT = Path(__file__).parent / "engines" / "run_in_engine.py"
# outputs only: when an engine copies values into inputs (end of a step or start of the next) differs
SIGNALS = ["column.xD", "column.xB", "instruments.y[1]", "instruments.y[2]", "disturbances.y[1]", "disturbances.y[3]"]
NAMES = [system_name(c, u) for c in COLUMNS for u in STEPPED]


@pytest.fixture(scope="module")
def packed(built_fmus, tmp_path_factory):
    """The SSPs packed with the FMUs of this build (fmus/dist/fmi2) into a temporary folder."""
    assert not built_fmus, built_fmus
    out = tmp_path_factory.mktemp("ssp")
    write_open_loop_ssps(out, pack=True)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_committed_ssd_is_what_the_generator_writes(name, built_fmus):
    assert not built_fmus, built_fmus
    column, _, stepped = name.partition("_openloop_")
    committed = (SSP_DIR / name / "SystemStructure.ssd").read_bytes()
    assert committed == ssd_bytes(open_loop_system(column, stepped)), \
        "ssp/ is stale: run `neurocosim make-ssps` and commit ssp/*/SystemStructure.ssd"


def _engine(engine: str, path: Path, steps: int, h: float) -> np.ndarray:
    pytest.importorskip("libcosimpy" if engine == "libcosim" else "ecospy")
    proc = subprocess.run([sys.executable, str(ENGINE_SCRIPT), engine, str(path), str(steps), repr(h), *SIGNALS],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{engine} failed\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return np.array(json.loads(proc.stdout.strip().splitlines()[-1]))


CROSS = [("LabColumn_openloop_V", 660), ("HighPurityColumn_openloop_z", 660)]   # 11 h: the + step at 10 h


@pytest.mark.parametrize("name,steps", CROSS)
@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_same_trajectories_in_libcosim_and_ecos(packed, name, steps, engine):
    """libcosim and Ecos step all components from the values of the last communication point
    (Jacobi), so our master runs with algorithm='jacobi'; with the same seeds the noisy, drifting
    trajectories are identical."""
    path = packed / f"{name}.ssp"
    ours = simulate_ssp(path, stop_time=steps * 60.0, step_size=60.0, algorithm="jacobi", output=SIGNALS)
    theirs = _engine(engine, path, steps, 60.0)
    mine = np.array(ours.tolist())[1:, 1:]                # the engines report after each step
    assert theirs.shape == mine.shape
    assert np.ptp(mine[:, 2]) > 0 and np.ptp(mine[:, 4]) > 0    # noise and drift are really on
    np.testing.assert_array_equal(theirs, mine)


def _deterministic(name: str, out: Path, fmus: dict) -> Path:
    """The same system with every noise and drift sigma set to 0."""
    column, _, stepped = name.partition("_openloop_")
    sd = open_loop_system(column, stepped)
    for comp in sd.system.elements:
        for p in comp.parameter_bindings[0].parameter_set.parameters:
            if p.name.startswith(("sigma[", "sigmaRel[")):
                p.value = 0.0
    return save_ssp(sd, out / f"{name}_deterministic.ssp", resources=fmus)


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_deterministic_case_agrees(packed, engine, tmp_path):
    from neurocosim.fmubuild.fmu_builder import DIST_DIR

    fmus = {f"resources/{f}.fmu": str(DIST_DIR / "fmi2" / f"{f}.fmu")
            for f in ("Schedule", "Disturbances", "LabColumn", "Instruments")}
    path = _deterministic("LabColumn_openloop_V", tmp_path, fmus)
    ours = np.array(simulate_ssp(path, stop_time=720 * 60.0, step_size=60.0, algorithm="jacobi",
                                 output=SIGNALS).tolist())[1:, 1:]
    theirs = _engine(engine, path, 720, 60.0)
    np.testing.assert_allclose(theirs, ours, rtol=1e-9, atol=0)


def test_open_loop_ssp_reproduces_the_step_response(packed, tmp_path):
    """Deterministic lab V test through the whole SSP (schedule → column → instruments): after
    10 h at +10 % V the column sits at the steady state the fidelity study found (xD 0.77981),
    and the instrument reads it through its filter."""
    from neurocosim.fmubuild.fmu_builder import DIST_DIR

    fmus = {f"resources/{f}.fmu": str(DIST_DIR / "fmi2" / f"{f}.fmu")
            for f in ("Schedule", "Disturbances", "LabColumn", "Instruments")}
    path = _deterministic("LabColumn_openloop_V", tmp_path, fmus)
    r = simulate_ssp(path, step_size=60.0, output=["column.xD", "instruments.y[1]", "column.V"])
    # rows 1 min before the schedule's changes (Gauss–Seidel: the column's step ending at a change
    # already sees the schedule's new value, which belongs to the end of that step)
    before = {h: int(h * 60) - 1 for h in (10, 20, 40, 50)}
    assert r["time"][-1] == 50 * 3600.0
    assert r["column.V"][before[20]] == pytest.approx(0.2673)
    assert r["column.xD"][before[10]] == pytest.approx(0.889550, abs=1e-6)
    assert r["column.xD"][before[20]] == pytest.approx(0.77981, abs=2e-5)
    assert r["column.xD"][before[40]] == pytest.approx(0.93495, abs=2e-5)
    assert r["column.xD"][-1] == pytest.approx(0.889550, abs=2e-5)
    assert r["instruments.y[1]"][before[20]] == pytest.approx(r["column.xD"][before[20]], abs=1e-6)
