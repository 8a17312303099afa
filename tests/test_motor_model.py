"""The induction-motor drive of S3 §5 (neurocosim.plants.motor): the equivalent circuit derived
from the nameplate meets it, the dq model reproduces the nameplate operating point dynamically,
the V/f inverter, and the paper's 2 N·m "full load" stalls this machine (S3 §5.2; docs/sources.md D12)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from neurocosim.plants.motor import (PAPER_LOAD_TORQUE, RATED_TORQUE, MotorData, Nameplate, breakdown,
                                     derive_circuit, simulate, steady_state)

PLATE = Nameplate()


@pytest.fixture(scope="module")
def circuit():
    return derive_circuit(PLATE)


def test_nameplate_quantities():
    assert PLATE.n_sync == 1500.0 and PLATE.slip_n == pytest.approx(110 / 1500)
    assert PLATE.T_n == pytest.approx(100 / (1390 * 2 * math.pi / 60))          # 0.687 N·m
    assert PLATE.I_n == pytest.approx(100 / (math.sqrt(3) * 380 * 0.58 * 0.68))   # 0.385 A


def test_circuit_meets_the_nameplate(circuit):
    ss = steady_state(circuit, PLATE, PLATE.slip_n)
    T_air = PLATE.T_n + PLATE.friction * PLATE.omega_n
    assert float(ss["speed"]) == pytest.approx(1390.0)
    assert float(ss["torque"]) == pytest.approx(T_air, rel=1e-8)
    assert float(ss["current"]) == pytest.approx(PLATE.I_n, rel=1e-8)
    assert float(ss["power_factor"]) == pytest.approx(PLATE.power_factor, rel=1e-8)
    P_in = 3 * PLATE.V_phase * float(ss["current"]) * float(ss["power_factor"])
    assert PLATE.P_n / P_in == pytest.approx(PLATE.efficiency, rel=1e-8)      # losses all accounted
    s_b, T_b = breakdown(circuit, PLATE)
    assert T_b / PLATE.T_n == pytest.approx(PLATE.breakdown_ratio, rel=1e-6)
    start = steady_state(circuit, PLATE, 1.0)
    # what a small motor shows at standstill: 1.5–2.5 x rated torque, 2.5–4 x rated current
    assert 1.5 < float(start["torque"]) / PLATE.T_n < 2.5
    assert 2.5 < float(start["current"]) / PLATE.I_n < 4.0
    assert all(v > 0 for v in (circuit.R1, circuit.R2, circuit.Xl, circuit.Xm)) and circuit.Xm > 10 * circuit.Xl


def test_dynamic_model_reaches_the_nameplate_point():
    """Start from rest at 10 V (50 Hz), rated load from 2.5 s: the dq model settles at the
    circuit's operating point — 1390 rpm, rated current — and near synchronous speed unloaded."""
    r = simulate(MotorData(), 4.0, 10.0, lambda t: RATED_TORQUE if t >= 2.5 else 0.0, record_every=0.01)
    unloaded = r["speed"][int(round(2.4 / 0.01))]
    assert 1490 < unloaded < 1500
    assert r["speed"][-1] == pytest.approx(1390.0, abs=0.5)
    assert r["current"][-1] == pytest.approx(PLATE.I_n, rel=5e-3)
    assert r["torque"][-1] == pytest.approx(RATED_TORQUE + PLATE.friction * 1390 * math.pi / 30, rel=5e-3)
    assert np.all(np.isfinite(r["speed"]))


def test_vf_inverter_sets_frequency_and_speed():
    """5 V → 25 Hz through the first-order inverter (τ = 0.2 s); the unloaded machine follows
    to ≈ 750 rpm; commands beyond 0–10 V are clamped."""
    r = simulate(MotorData(), 3.0, 5.0, 0.0, record_every=0.01)
    assert r["f"][int(round(0.2 / 0.01))] == pytest.approx(25 * (1 - math.exp(-1)), rel=1e-3)
    assert 740 < r["speed"][-1] < 750
    high = simulate(MotorData(), 0.5, 15.0, 0.0, record_every=0.01)
    ten = simulate(MotorData(), 0.5, 10.0, 0.0, record_every=0.01)
    np.testing.assert_allclose(high["speed"], ten["speed"], rtol=0, atol=1e-9)


def test_the_papers_full_load_stalls_this_machine(circuit):
    """S3 §5.2: 2 N·m exceeds the breakdown torque (≈ 1.5 N·m), so the load test uses the
    rated torque 0.687 N·m; applied at rated speed, 2 N·m pulls the machine out of its stable
    branch and the speed collapses."""
    assert PAPER_LOAD_TORQUE > breakdown(circuit, PLATE)[1] > RATED_TORQUE
    r = simulate(MotorData(), 5.5, 10.0,
                 lambda t: PAPER_LOAD_TORQUE if t >= 3.5 else RATED_TORQUE if t >= 2.0 else 0.0, record_every=0.01)
    assert r["speed"][int(round(3.4 / 0.01))] == pytest.approx(1390.0, abs=2.0)
    assert r["speed"][-1] < 0.2 * 1390


def test_internal_step_is_converged():
    """RK4 at the default 100 µs: a 10× smaller step moves the start-up speed trace by < 1e-6 rpm
    (the tachometer noise of docs/sources.md D12 is 4.5 rpm)."""
    a = simulate(MotorData(), 1.0, 10.0, 0.0, record_every=0.01)
    b = simulate(MotorData(), 1.0, 10.0, 0.0, record_every=0.01, dt=1e-5)
    assert np.max(np.abs(a["speed"] - b["speed"])) < 1e-6
