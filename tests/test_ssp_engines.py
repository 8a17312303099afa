"""The flat variant of a structured SSP runs in libcosim and Ecos with the values our flattened
view predicts (bindings through prefix + mapping + transformation, connections through a
sub-system connector with two linear transformations). Each engine runs in a subprocess, as in
test_compliance.py."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from neurocosim.ssp import (Component, Connection, Connector, DefaultExperiment,
                            LinearTransformation, MappingEntry, Parameter, ParameterBinding,
                            ParameterMapping, ParameterSet, System, SystemDescription, flat_variant,
                            flatten, read_ssp)

from test_ssp_support import lab_fmu_path, real, save  # noqa: F401

LAB = "resources/LabColumn.fmu"
STEPS, H = 3, 60.0


def nested_labs() -> SystemDescription:
    """lab1.xD -> sub.zin -> sub.lab2.z; lab1.V bound at the top level through an .ssv with a
    prefix, a mapping and a linear transformation; lab2.V bound in the sub-system."""
    lab2 = Component("lab2", LAB, connectors=[real("z", "input", "mol/mol")])
    sub = System("sub", elements=[lab2], connectors=[Connector("zin", "input", "Real", "mol/mol")],
                 connections=[Connection(None, "zin", "lab2", "z", LinearTransformation(0.8, 0.05))],
                 parameter_bindings=[ParameterBinding(parameter_set=ParameterSet("sub", [
                     Parameter("lab2.V", "Real", 0.26)]))])
    lab1 = Component("lab1", LAB, connectors=[real("xD", "output", "mol/mol")])
    top = System("top", elements=[lab1, sub],
                 connections=[Connection("lab1", "xD", "sub", "zin", LinearTransformation(0.5, 0.1))],
                 parameter_bindings=[ParameterBinding(
                     source="resources/top.ssv", prefix="lab1.",
                     parameter_set=ParameterSet("top", [Parameter("boilup", "Real", 0.2)]),
                     mapping=ParameterMapping([MappingEntry("lab1.boilup", "lab1.V",
                                                            LinearTransformation(1.25))]))])
    return SystemDescription("NestedLabs", top, default_experiment=DefaultExperiment(0.0, 180.0))


LIBCOSIM = r"""
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.FATAL)
ex = CosimExecution.from_ssp_file(sys.argv[1], step_size=int(float(sys.argv[3]) * 1e9))
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
out = {}
infos = {i.name.decode(): i.index for i in ex.slave_infos()}
vrs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in infos.items()}
assert ex.step(int(sys.argv[2]))
for n, i in infos.items():
    names = ["V", "xD", "z"]
    out[n] = dict(zip(names, obs.last_real_values(i, [vrs[n][k] for k in names])))
print(json.dumps(out))
"""

ECOS = r"""
import json, sys
from ecospy.EcosSimulation import EcosSimulation
from ecospy.lib import EcosLib
EcosLib.set_log_level("err")
sim = EcosSimulation(ssp_path=sys.argv[1], step_size=float(sys.argv[3]))
assert sim.init(parameter_set="initialValues"), EcosLib.get_last_error()
for _ in range(int(sys.argv[2])):
    sim.step()
out = {n: {k: sim.get_real(f"{n}::{k}") for k in ("V", "xD", "z")} for n in ("lab1", "sub_lab2")}
sim.terminate()
sim.free()
print(json.dumps(out))
"""


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
@pytest.mark.parametrize("bindings", ["inline", "ssv"])
def test_flat_variant_runs_in_engine(tmp_path, lab_fmu_path, engine, bindings):
    pytest.importorskip("libcosimpy" if engine == "libcosim" else "ecospy")
    structured = save(nested_labs(), tmp_path / "nested.ssp", {LAB: lab_fmu_path})
    sd = read_ssp(structured)
    flat = flatten(sd)
    assert flat.parameters == {"lab1": {"V": 0.25}, "sub.lab2": {"V": 0.26}}
    (conn,) = flat.connections
    assert (conn.factor, conn.offset) == (pytest.approx(0.4), pytest.approx(0.13))
    variant, files = flat_variant(sd, bindings=bindings)
    path = save(variant, tmp_path / "flat.ssp", {LAB: lab_fmu_path}, files=files)
    proc = subprocess.run([sys.executable, "-c", LIBCOSIM if engine == "libcosim" else ECOS,
                           str(path), str(STEPS), repr(H)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, f"{engine} failed\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    lab1, lab2 = got["lab1"], got["sub_lab2"]
    assert lab1["V"] == 0.25 and lab2["V"] == 0.26              # the bindings arrived
    assert lab2["z"] == pytest.approx(conn.apply(lab1["xD"]), abs=1e-12)   # 0.4 xD + 0.13
    assert lab1["z"] == 0.3                                     # unconnected: the FMU's start
