"""The InductionMotorDrive FMU (FMI 2 and 3) against the Python reference of
neurocosim.plants.motor, and its handling of bad values (the generic FMI checks are in
test_compliance.py)."""
from __future__ import annotations

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from conftest import DIST, fmu_path
from neurocosim.fmu_session import FmuSession
from neurocosim.plants.motor import RATED_TORQUE, MotorData, Nameplate, simulate

NAME = "InductionMotorDrive"


@pytest.fixture(scope="module")
def paths(built_fmus):
    assert not built_fmus, built_fmus
    return {v: fmu_path(NAME, v, DIST) for v in (2, 3)}


def _load_step(t_on: float, torque: float, t_end: float) -> np.ndarray:
    """u = 10 V from 0; a load step at t_on (duplicate time stamps: fmpy holds, not ramps)."""
    return np.array([(0.0, 10.0, 0.0), (t_on, 10.0, 0.0), (t_on, 10.0, torque), (t_end, 10.0, torque)],
                    dtype=[("time", float), ("u", float), ("tau_load", float)])


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_equals_the_python_reference(paths, version):
    """Start from rest at 10 V, rated load from 2.5 s: the FMU's speed, torque and current equal
    the reference RK4 simulation (same equations, same step) to 1e-9 relative, and end at the nameplate
    point (1390 rpm, rated current)."""
    r = fmpy.simulate_fmu(str(paths[version]), stop_time=4.0, output_interval=0.01,
                          input=_load_step(2.5, RATED_TORQUE, 4.0), output=["speed", "torque", "current", "frequency"])
    ref = simulate(MotorData(), 4.0, 10.0, lambda t: RATED_TORQUE if t >= 2.5 else 0.0, record_every=0.01)
    for name in ("speed", "torque", "current"):
        np.testing.assert_allclose(r[name], ref[name], rtol=0, atol=1e-9 * max(1.0, np.abs(ref[name]).max()))
    assert r["speed"][-1] == pytest.approx(1390.0, abs=0.5)
    assert r["current"][-1] == pytest.approx(Nameplate().I_n, rel=5e-3)
    assert r["frequency"][-1] == pytest.approx(50.0, abs=1e-6)


@pytest.mark.parametrize("method", [3, 4], ids=["rodas3", "ros34pw2"])
@pytest.mark.parametrize("version", [2, 3])
def test_stiff_method_follows_rk4(paths, version, method):
    """RODAS3 / ROS34PW2 (integrator = 3 / 4) at the default tolerance on the start-up and load
    step: within 1e-3 of the speed range of the RK4 run, ending at the same operating point."""
    kw = dict(stop_time=4.0, output_interval=0.025, input=_load_step(2.5, RATED_TORQUE, 4.0),
              output=["speed", "current"])
    rk4 = fmpy.simulate_fmu(str(paths[version]), **kw)
    stiff = fmpy.simulate_fmu(str(paths[version]), start_values={"integrator": method}, **kw)
    span = np.ptp(rk4["speed"])
    assert np.max(np.abs(stiff["speed"] - rk4["speed"])) < 1e-3 * span
    assert stiff["speed"][-1] == pytest.approx(rk4["speed"][-1], abs=1e-3)
    assert stiff["current"][-1] == pytest.approx(rk4["current"][-1], rel=1e-4)


def test_communication_step_does_not_change_the_result(paths):
    """Substepping: 1 ms and 25 ms communication steps (dtInternal fixed) give the same speed."""
    fine = fmpy.simulate_fmu(str(paths[2]), stop_time=1.0, output_interval=0.001, start_values={"u": 10.0},
                             output=["speed"])
    coarse = fmpy.simulate_fmu(str(paths[2]), stop_time=1.0, output_interval=0.025, start_values={"u": 10.0},
                               output=["speed"])
    np.testing.assert_allclose(coarse["speed"], fine["speed"][::25], rtol=0, atol=1e-9)


def test_bad_values(paths):
    with FmuSession(paths[2]) as s:
        s.initialize({"u": 10.0})
        s.set(u=12.0)                                   # beyond 0-10 V: clamped with a warning
        assert s.get("u") == [10.0]
        with pytest.raises(FMICallException):
            s.set(u=float("nan"))                      # refused
        assert s.get("u") == [10.0]
        s.step(0.5)
        speed = s.get("speed")[0]
        with pytest.raises(FMICallException):          # 1e5 s of 100-µs steps: too many, refused
            s.fmu.doStep(currentCommunicationPoint=s.time, communicationStepSize=1e5)
        assert s.get("speed")[0] == speed               # nothing lost: the state is the last good one


def test_inconsistent_inductances_are_refused(paths):
    s = FmuSession(paths[3])
    try:
        with pytest.raises(Exception):
            s.initialize({"Lm": 3.0})                  # Lm > Ls = Lr: negative leakage
    finally:
        s.fmu.freeInstance()
        s._closed = True
