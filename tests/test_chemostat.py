"""The Chemostat plant (docs/sources.md D13; issue 7, part 1): steady states in closed form, the FMU ≡ its
Modelica source (rumoca), washout detected and logged, bad values handled (the generic FMI
checks are in test_compliance.py)."""
from __future__ import annotations

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from conftest import DIST, fmu_path
from neurocosim.fmu_session import FmuSession
from neurocosim.master.component import fmi2_callbacks
from neurocosim.modelica_sim import modelica_parameter_defaults, simulate_modelica
from neurocosim.plants.chemostat import PARAMETER_NAMES, ChemostatData, steady_state

DATA = ChemostatData()


@pytest.fixture(scope="module")
def paths(built_fmus):
    assert not built_fmus, built_fmus
    return {v: fmu_path("Chemostat", v, DIST) for v in (2, 3)}


def test_steady_states():
    assert steady_state(DATA, 0.25, 10.0) == pytest.approx((4.5, 1.0, 1.35))        # docs/sources.md D13
    assert DATA.washout_D == pytest.approx(0.4545, abs=1e-4)
    assert steady_state(DATA, 0.46, 10.0) == (0.0, 10.0, 0.0)                          # washout
    assert steady_state(DATA, 0.0, 10.0) == (0.0, 10.0, 0.0)


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_starts_and_settles_at_the_steady_state(paths, version):
    r = fmpy.simulate_fmu(str(paths[version]), stop_time=600.0, output_interval=6.0, output=["S", "X", "P"])
    for name, value in zip(("X", "S", "P"), steady_state(DATA, 0.25, 10.0)):
        assert np.max(np.abs(r[name] - value)) < 1e-9, name
    sig = np.array([(0.0, 0.25, 10.0), (60.0, 0.25, 10.0), (60.0, 0.35, 10.0), (9000.0, 0.35, 10.0)],
                   dtype=[("time", float), ("D", float), ("S_feed", float)])
    r = fmpy.simulate_fmu(str(paths[version]), stop_time=9000.0, output_interval=6.0, input=sig, output=["S", "X", "P"])
    for name, value in zip(("X", "S", "P"), steady_state(DATA, 0.35, 10.0)):
        assert r[name][-1] == pytest.approx(value, rel=1e-6), name


@pytest.mark.parametrize("integrator,tol", [(1, 1e-2), (3, 1e-5), (4, 1e-5)])
def test_other_methods_follow_rk4(paths, integrator, tol):
    """Euler (at the default step, first order: 2.5e-3 g/L), RODAS3 (at its default tolerance:
    6e-7 g/L) and ROS34PW2 (the same tolerance) after a dilution step, against the RK4 run (the
    default)."""
    sig = np.array([(0.0, 0.25, 10.0), (60.0, 0.25, 10.0), (60.0, 0.4, 10.0), (3600.0, 0.4, 10.0)],
                   dtype=[("time", float), ("D", float), ("S_feed", float)])
    kw = dict(stop_time=3600.0, output_interval=6.0, input=sig, output=["S", "X", "P"])
    rk4 = fmpy.simulate_fmu(str(paths[2]), **kw)
    other = fmpy.simulate_fmu(str(paths[2]), start_values={"integrator": integrator}, **kw)
    for name in ("S", "X", "P"):
        assert np.max(np.abs(other[name] - rk4[name])) < tol, name
        assert np.max(np.abs(other[name] - rk4[name])) > 0.0, f"{name}: integrator {integrator} had no effect"


def test_modelica_defaults_equal_fmu_start_values(paths):
    starts = {v.name: float(v.start) for v in read_model_description(str(paths[2])).modelVariables
              if v.start is not None and v.type == "Real"}
    mo = modelica_parameter_defaults("Chemostat")
    for name in PARAMETER_NAMES:
        assert mo[name] == pytest.approx(starts[name], rel=1e-12), name
    assert (mo["D_set"], mo["S_feed_set"]) == (starts["D"], starts["S_feed"])
    for name in ("X_start", "S_start", "P_start"):
        assert mo[name] == pytest.approx(starts[name], rel=1e-12), name


@pytest.mark.parametrize("inputs", [{"D": 0.35, "X_start": 1.0, "S_start": 5.0, "P_start": 0.2},
                                    {"D": 0.15, "S_feed": 12.0},
                                    {"D": 0.5, "X_start": 2.0}])       # the last one washes out
def test_fmu_equals_modelica(paths, inputs):
    t = np.linspace(0.0, 3600.0, 601)
    mo = simulate_modelica("Chemostat", t, inputs)
    r = fmpy.simulate_fmu(str(paths[2]), stop_time=3600.0, output_interval=6.0,
                          start_values={**inputs, "initSteady": False}, output=["S", "X", "P"])
    for name in ("S", "X", "P"):
        assert np.max(np.abs(r[name] - mo[name])) < 1e-6, name


def test_washout_is_flagged_and_logged(paths):
    md = read_model_description(str(paths[2]))
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    unz = extract(str(paths[2]))
    records = []
    s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="Chemostat")
    s.instantiate(callbacks=fmi2_callbacks(records), loggingOn=True)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.setReal([vr["D"]], [0.8])                           # far above washout
    t = 0.0
    for _ in range(300):
        s.doStep(t, 60.0)
        t += 60.0
    assert s.getBoolean([vr["washedOut"]]) == [True]
    assert s.getReal([vr["S"]])[0] == pytest.approx(10.0, abs=1e-3)
    assert sum("washed out" in r.message for r in records) == 1     # logged once
    s.terminate()
    s.freeInstance()


def test_bad_values(paths):
    with FmuSession(paths[2]) as s:
        s.initialize()
        s.set(D=-0.1)                                     # clamped to 0 with a warning
        assert s.get("D") == [0.0]
        with pytest.raises(Exception):
            s.set(S_feed=float("inf"))
        s.step(60.0)
        x = s.get("X")[0]
        with pytest.raises(Exception):                    # 1e9 s of 0.6-s steps: refused, nothing lost
            s.fmu.doStep(currentCommunicationPoint=s.time, communicationStepSize=1e9)
        assert s.get("X")[0] == x
