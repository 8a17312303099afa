"""One source of physics truth for the motor drive: the Modelica source (NeuroCoSim.Machines.
InductionMotorDrive, simulated by rumoca with BDF) and the FMU (C generated from the CasADi model
of neurocosim.plants.motor) have the same defaults and the same trajectories."""
from __future__ import annotations

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from conftest import DIST, fmu_path
from neurocosim.modelica_sim import modelica_parameter_defaults, simulate_modelica
from neurocosim.plants.motor import PARAMETER_NAMES, RATED_TORQUE, MotorData

NAME = "InductionMotorDrive"


@pytest.fixture(scope="module")
def fmu(built_fmus):
    assert not built_fmus, built_fmus
    return fmu_path(NAME, 2, DIST)


def test_modelica_defaults_equal_fmu_start_values(fmu):
    starts = {v.name: float(v.start) for v in read_model_description(str(fmu)).modelVariables if v.start is not None}
    mo = modelica_parameter_defaults(NAME)
    derived = MotorData().parameters()
    for name in PARAMETER_NAMES:
        assert mo[name] == pytest.approx(derived[name], rel=1e-12), name
        assert starts[name] == pytest.approx(derived[name], rel=1e-12), name


@pytest.mark.parametrize("u, load", [(10.0, RATED_TORQUE), (5.0, 0.0), (7.5, 0.3)])
def test_trajectories_agree(fmu, u, load):
    """From rest with constant inputs for 3 s: speed within 1e-3 rpm and current within 1e-6 A
    (the FMU's fixed-step RK4 at 20 µs against rumoca's BDF at rtol 1e-8)."""
    t = np.linspace(0.0, 3.0, 301)
    mo = simulate_modelica(NAME, t, {"u": u, "tau_load": load})
    r = fmpy.simulate_fmu(str(fmu), stop_time=3.0, output_interval=0.01, start_values={"u": u, "tau_load": load},
                          output=["speed", "current", "torque"])
    assert np.max(np.abs(r["speed"] - mo["speed"])) < 1e-3
    assert np.max(np.abs(r["current"] - mo["current"])) < 1e-6
    assert np.max(np.abs(r["torque"] - mo["torque"])) < 1e-5
