"""The NARX_Chemostat controller FMU against hand-computed samples of its three structures (S2
Figs. 14-16: direct inverse, inverse + PID, IMC), its resource checks and rebuild around other nets, the
Ziegler–Nichols procedure, and the chemostat tests as SSPs in our master and in libcosim / Ecos
(experiments.chemostat.control)."""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import DIST, assert_initialization_refused, assert_tuning_reproduced, fmu_path
from neurocosim.experiments.chemostat import control as cc
from neurocosim.experiments.chemostat.identification import D_RANGE, MODEL_DIR
from neurocosim.experiments.common.ziegler_nichols import sustained
from neurocosim.fmu_session import FmuSession
from neurocosim.master import simulate_ssp
from neurocosim.nn import load_onnx
from neurocosim.ssp import ssd_bytes

H = 6.0                                  # s, one 0.1-min sample
ENGINE_SCRIPT = Path(__file__).parent / "engines" / "run_in_engine.py"


@pytest.fixture(scope="module")
def paths(built_fmus):
    assert not built_fmus, built_fmus
    return {v: fmu_path("NARX_Chemostat", v, DIST) for v in (2, 3)}


def nets():
    return load_onnx(MODEL_DIR / "inverse.onnx")[0], load_onnx(MODEL_DIR / "forward.onnx")[0]


def clip(u: float) -> float:
    return float(np.clip(u, *D_RANGE))


INPUTS = ((1.2, 1.0), (1.2, 1.05), (1.2, 1.12), (0.7, 1.15), (0.7, 0.9))   # (S_ref, S measured), g/L


@pytest.mark.parametrize("version", [2, 3])
def test_direct_inverse_samples(paths, version):
    """D_k = clamp(NN_inv(r, S_k, S_k-1, D_k-1)) from S_start, D_start."""
    inv, _ = nets()
    with FmuSession(paths[version]) as s:
        s.initialize({"S_start": 1.0, "D_start": 0.25})
        assert s.get("D") == [0.25]
        u, y_prev = 0.25, 1.0
        for r, y in INPUTS:
            s.set(S_ref=r, S=y)
            s.step(H)
            raw = float(inv.forward([[r, y, y_prev, u]])[0, 0])
            assert s.get("D_nn")[0] == pytest.approx(raw, rel=1e-12)
            assert s.get("D")[0] == pytest.approx(clip(raw), rel=1e-12, abs=1e-15)
            u, y_prev = clip(raw), y


@pytest.mark.parametrize("version", [2, 3])
def test_imc_samples(paths, version):
    """withIMC: ym_k = NN_fwd(ym_k-1, ym_k-2, D_k-1, D_k-2); d_k = d_k-1 + (1 - e^(-h/τ))(S_k - ym_k - d_k-1);
    D_k = clamp(NN_inv(r - d_k, ym_k, ym_k-1, D_k-1))."""
    inv, fwd = nets()
    tau = 30.0
    a = 1.0 - math.exp(-H / tau)
    with FmuSession(paths[version]) as s:
        s.initialize({"withIMC": True, "tauFilter": tau, "S_start": 1.0, "D_start": 0.25})
        ym1 = ym2 = 1.0
        u1 = u2 = 0.25
        d = 0.0
        for r, y in INPUTS:
            s.set(S_ref=r, S=y)
            s.step(H)
            ym = float(fwd.forward([[ym1, ym2, u1, u2]])[0, 0])
            d += a * ((y - ym) - d)
            raw = float(inv.forward([[r - d, ym, ym1, u1]])[0, 0])
            assert s.get("S_model")[0] == pytest.approx(ym, rel=1e-12)
            assert s.get("d_hat")[0] == pytest.approx(d, rel=1e-10, abs=1e-14)
            assert s.get("D")[0] == pytest.approx(clip(raw), rel=1e-12, abs=1e-15)
            ym2, ym1, u2, u1 = ym1, ym, u1, clip(raw)


def test_imc_without_mismatch_is_the_model_loop(paths):
    """A plant that is exactly the forward net: d_hat stays 0 and IMC = the inverse on the model."""
    _, fwd = nets()
    with FmuSession(paths[2]) as s:
        s.initialize({"withIMC": True, "S_start": 1.0, "D_start": 0.25})
        y1 = y2 = 1.0
        u1 = u2 = 0.25
        for _ in range(40):
            y = float(fwd.forward([[y1, y2, u1, u2]])[0, 0])
            s.set(S_ref=1.2, S=y)
            s.step(H)
            assert abs(s.get("d_hat")[0]) < 1e-12
            y2, y1, u2, u1 = y1, y, u1, s.get("D")[0]
        assert y1 == pytest.approx(1.2, abs=2e-3)            # the model world reaches the reference


def test_pid_samples_and_conditional_integration(paths):
    inv, _ = nets()
    Kp, Ti, Td = 0.05, 60.0, 3.0
    with FmuSession(paths[2]) as s:
        s.initialize({"withPID": True, "Kp": Kp, "Ti": Ti, "Td": Td})
        u, y_prev, integral, e_prev = 0.25, 1.0, 0.0, 0.0
        for r, y in ((1.02, 1.0), (1.03, 1.01), (1.03, 1.025)):      # small moves: D off its limits
            s.set(S_ref=r, S=y)
            s.step(H)
            e = r - y
            integral += e * H
            upid = Kp * (e + integral / Ti + Td * (e - e_prev) / H)
            expected = clip(float(inv.forward([[r, y, y_prev, u]])[0, 0]) + upid)
            assert s.get("D_pid")[0] == pytest.approx(upid, rel=1e-12)
            assert s.get("D")[0] == pytest.approx(expected, rel=1e-12)
            assert D_RANGE[0] < expected < D_RANGE[1]
            u, y_prev, e_prev = expected, y, e
        s.set(S_ref=2.5, S=0.2)                 # far below: D at its upper limit, the integral held
        s.step(H)
        assert s.get("D") == [D_RANGE[1]]
        held = s.get("integral")[0]
        s.step(H)
        assert s.get("integral")[0] == held


@pytest.mark.parametrize("settings", [{"D_min": 0.3, "D_max": 0.2}, {"withPID": True, "withIMC": True},
                                      {"withPID": True, "Ti": 0.0}])
def test_bad_settings_refused(paths, settings):
    assert_initialization_refused(paths[2], settings)


@pytest.mark.parametrize("resource", ["forward.onnx", "inverse.onnx"])
def test_foreign_or_missing_network_refused(paths, tmp_path, resource):
    from neurocosim.master.component import fmi2_callbacks

    md = read_model_description(str(paths[2]))
    for case in ("swapped", "missing"):
        unzipped = tmp_path / case
        with zipfile.ZipFile(paths[2]) as zf:
            zf.extractall(unzipped)
        target = unzipped / "resources" / resource
        if case == "swapped":
            shutil.copy(MODEL_DIR / ("inverse.onnx" if resource == "forward.onnx" else "forward.onnx"), target)
        else:
            target.unlink()
        records = []
        slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier=md.coSimulation.modelIdentifier)
        with pytest.raises(Exception):
            slave.instantiate(callbacks=fmi2_callbacks(records))
        assert any(resource in r.message and "SHA-256" in r.message for r in records), records


def test_rebuild_around_other_nets(tmp_path):
    """The noisy-data nets (under other file names) compiled in: the FMU carries them as
    resources/inverse.onnx and forward.onnx and evaluates exactly them."""
    from neurocosim.fmubuild.fmu_builder import build_fmu
    from neurocosim.fmubuild.narx_fmu import chemostat_narx_sources

    inverse = tmp_path / "my_inverse.onnx"
    forward = tmp_path / "my_forward.onnx"
    shutil.copy(MODEL_DIR / "inverse_noisy.onnx", inverse)
    shutil.copy(MODEL_DIR / "forward_noisy.onnx", forward)
    path = build_fmu(chemostat_narx_sources(tmp_path / "work", onnx=inverse, forward=forward), 2, tmp_path / "dist",
                     tmp_path / "work")
    with zipfile.ZipFile(path) as zf:
        assert zf.read("resources/inverse.onnx") == inverse.read_bytes()
        assert zf.read("resources/forward.onnx") == forward.read_bytes()
    inv = load_onnx(inverse)[0]
    fwd = load_onnx(forward)[0]
    with FmuSession(path) as s:
        s.initialize({"withIMC": True, "tauFilter": 0.0})
        s.set(S_ref=1.1, S=1.0)
        s.step(H)
        ym = float(fwd.forward([[1.0, 1.0, 0.25, 0.25]])[0, 0])
        assert s.get("S_model")[0] == pytest.approx(ym, rel=1e-12)
        raw = float(inv.forward([[1.1 - (1.0 - ym), ym, 1.0, 0.25]])[0, 0])
        assert s.get("D_nn")[0] == pytest.approx(raw, rel=1e-12)


def test_nets_with_the_wrong_graph_refused(tmp_path):
    """The builder names what it expects: an inverse net as the forward model (or the reverse) is
    refused before any C is generated."""
    from neurocosim.fmubuild.narx_fmu import chemostat_narx_sources

    with pytest.raises(ValueError, match="forward NARX net has inputs"):
        chemostat_narx_sources(tmp_path, forward=MODEL_DIR / "inverse.onnx")
    with pytest.raises(ValueError, match="inverse NARX net has inputs"):
        chemostat_narx_sources(tmp_path, onnx=MODEL_DIR / "forward.onnx")


# ---------------------------------------------------------------------------------------------
# Ziegler–Nichols

def test_sustained_oscillation_criterion():
    k = np.arange(300)
    assert sustained(1.0 + 0.01 * (-1.0) ** k, H)[0]                       # a limit cycle
    assert sustained(1.0 + 0.01 * 1.001 ** k * (-1.0) ** k, H)[0]           # growing
    assert not sustained(1.0 + 0.01 * 0.98 ** k * (-1.0) ** k, H)[0]        # decaying
    assert not sustained(np.full(300, 1.1), H)[0]                           # settled
    assert sustained(1.0 + 0.01 * (-1.0) ** k, H)[1] == pytest.approx(2 * H)
    slow = 1.0 + 0.01 * np.sin(2 * np.pi * k / 25.0)
    assert sustained(slow, H)[1] == pytest.approx(25 * H, rel=0.05)


def test_recorded_tuning_is_what_the_procedure_gives(built_fmus, tmp_path):
    """ssp/tuning/NARX_Chemostat.json = ziegler_nichols() on the committed nets and FMUs."""
    assert not built_fmus, built_fmus
    fresh = cc.ziegler_nichols(tmp_path, echo=lambda _: None)
    assert_tuning_reproduced(cc.TUNING_FILE, fresh)
    assert fresh["pid"]["Kp"] == pytest.approx(0.6 * fresh["ultimate_gain"])
    assert fresh["pid"]["Ti"] == pytest.approx(fresh["ultimate_period_s"] / 2)
    # just below Ku the inverse + P loop settles, at Ku it keeps oscillating
    below = cc._p_only_run(tmp_path, 0.95 * fresh["ultimate_gain"])
    at = cc._p_only_run(tmp_path, fresh["ultimate_gain"])
    assert not sustained(np.asarray(below["chemostat.S"]), H)[0]
    assert sustained(np.asarray(at["chemostat.S"]), H)[0]


# ---------------------------------------------------------------------------------------------
# the tests as SSPs

@pytest.fixture(scope="module")
def packed(built_fmus, tmp_path_factory):
    assert not built_fmus, built_fmus
    out = tmp_path_factory.mktemp("chemostat-ssp")
    cc.write_chemostat_ssps(out, pack=True)
    return out


def test_committed_ssps_are_current(built_fmus):
    assert not built_fmus, built_fmus
    tuning = cc.load_tuning()
    for test, structure in cc.all_chemostat_tests():
        name = cc.system_name(test, structure)
        committed = (cc.SSP_DIR / name / "SystemStructure.ssd").read_bytes()
        assert committed == ssd_bytes(cc.chemostat_system(test, structure, tuning)), \
            f"ssp/{name} is stale: run `neurocosim make-ssps` and commit it"


def _final_offset(r) -> float:
    t = np.asarray(r["time"]) / 60.0
    last = t >= t[-1] - 5.0
    return float(np.mean(np.abs(np.asarray(r["chemostat.S"])[last] - np.asarray(r["reference.y[1]"])[last])))


def test_structures_in_our_master(packed):
    """Every run completes with finite signals and D inside the nets' range; direct inverse tracks
    the slow sine; on the mismatched plant direct inverse keeps an offset that IMC removes; with
    measurement noise IMC moves D less."""
    runs = {}
    for test, structure in cc.all_chemostat_tests():
        r = cc.run_chemostat_test(packed / f"{cc.system_name(test, structure)}.ssp")
        assert r["time"][-1] == pytest.approx(60.0 * cc.TESTS[test].stop_min), (test, structure)
        D = np.asarray(r["controller.D"])
        assert np.all(np.isfinite(r["chemostat.S"])) and np.all((D >= D_RANGE[0]) & (D <= D_RANGE[1]))
        runs[(test, structure)] = r
    assert cc.tracking_ise(runs[("SineA", "direct")]) < 1e-5
    assert _final_offset(runs[("Mismatch", "direct")]) > 0.02
    assert _final_offset(runs[("Mismatch", "IMC")]) < 0.002
    travel = {s: cc.metrics(runs[("Noise", s)])["travel"] for s in ("direct", "IMC")}
    assert travel["IMC"] < 0.5 * travel["direct"]


def _engine(engine: str, path: Path, steps: int, signals) -> np.ndarray:
    pytest.importorskip("libcosimpy" if engine == "libcosim" else "ecospy")
    proc = subprocess.run([sys.executable, str(ENGINE_SCRIPT), engine, str(path), str(steps), repr(H), *signals],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{engine} failed\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return np.array(json.loads(proc.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("structure", cc.STRUCTURES)
@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_structures_in_independent_engines(packed, engine, structure):
    """The noisy test of each structure in libcosim and Ecos (Jacobi stepping): the same numbers as
    our master with algorithm='jacobi', noise really on, the loop in control."""
    signals = ["chemostat.S", "analyzer.y[1]", "controller.D", "reference.y[1]"]
    path = packed / f"{cc.system_name('Noise', structure)}.ssp"
    steps = 300
    ours = simulate_ssp(path, stop_time=steps * H, step_size=H, algorithm="jacobi", output=signals)
    mine = np.array(ours.tolist())[1:, 1:]
    theirs = _engine(engine, path, steps, signals)
    assert theirs.shape == mine.shape
    np.testing.assert_array_equal(theirs, mine)
    assert np.std(theirs[:, 1] - theirs[:, 0]) > 0.03                       # 7.5 % noise on the measurement
    assert np.sqrt(np.mean((theirs[50:, 0] - theirs[50:, 3]) ** 2)) < 0.2   # S follows the pulses
