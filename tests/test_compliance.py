"""FMI compliance tests of the FMUs (FMI 2.0 and 3.0 CS).

Tests taking `any_fmu` run on every FMU the project builds (the column plants LabColumn and
HighPurityColumn, the environment blocks Disturbances, Instruments, Schedule, the controllers
GMC_NN_LabColumn, GMC_NN_HighPurityColumn, PI_FF, NARX_Inverse, the motor drive
InductionMotorDrive, the Chemostat and its controller NARX_Chemostat); tests taking
`fmu` (or `fmu2`, `lab_fmu`) use the column plants' interface (F, z, L, V, eta -> xD, xB, D, B).
The environment blocks' own behaviour is tested in tests/test_environment_fmus.py.

What is checked, per FMU x FMI version where it applies:
 1. fmpy.validate_fmu finds no problems; the binary exports the FMI functions (and only those).
 2. modelDescription.xml (and FMI 3 sources/buildDescription.xml) validate against fmpy's XSDs.
 3. fmpy.simulate_fmu runs it, outputs are finite, the default start is stationary.
 4. libcosimpy and ecospy (FMI 2.0) give the same xD, xB as fmpy for the same inputs and steps.
 5. Two instances in one process are independent.
 6. Reset + re-initialization reproduces the first run.
 7. FMU state get/set and serialize/deserialize round trips are exact.
 8. terminate/free in every legal order.
 9. Bad values (NaN/Inf refused, out-of-range inputs clamped, out-of-range parameters refused,
    L >= V drives the column into its hydraulic limit without NaN, huge values and steps).
10. Illegal call sequences are refused with a log message.
11. Memory checking: ASan+UBSan build of the lab FMU driven by a C host, and valgrind on the
    plain FMUs (tests/c_host/), each with every internal method.

The dynamic tests (fixture `fmu_m`) run with every internal method: integrator 1 Euler, 2 RK4,
3 RODAS3, 4 ROS34PW2 (fmus/common/ode_solvers.h).

Helpers and fixtures: tests/conftest.py. Engines run in subprocesses so that a crash in an
importer (or in the FMU inside it) fails one test instead of killing the session.
"""
from __future__ import annotations

import json
import math
import re
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from lxml import etree

import fmpy
from fmpy import fmi2, fmi3
from fmpy.validation import validate_fmu

from neurocosim.check.static import FMI_FUNCTIONS, exported_symbols  # fmpy's function table, nm -D
from neurocosim.master.component import _calloc, _free  # the importer memory callbacks
from conftest import (ALL_FMU_NAMES, DISCARD, ERROR, FAILING_STEP, INPUTS, METHODS,
                      NOMINAL_STEADY, OK, OUTPUTS, WARNING, BuiltFmu, Plant,
                      all_finite, build_fmus, load_fmu)

FMPY_DIR = Path(fmpy.__file__).parent
SCHEMA_DIR = FMPY_DIR / "schema"
HEADER_DIR = FMPY_DIR / "c-code"
C_HOST_DIR = Path(__file__).parent / "c_host"
PLATFORM_DIR = {2: "linux64", 3: "x86_64-linux"}
ENGINE_STEPS, ENGINE_H = 120, 60.0          # 2 h in 60 s steps
ENGINE_TOL = 1e-12


def binary_path(fmu: BuiltFmu) -> Path:
    return fmu.unzipdir / "binaries" / PLATFORM_DIR[fmu.version] / f"{fmu.md.coSimulation.modelIdentifier}.so"


# ==============================================================================================
# 1.-2. static checks


def test_validate_fmu(any_fmu):
    fmu = any_fmu
    problems = validate_fmu(str(fmu.path))
    assert problems == [], "fmpy.validate_fmu:\n" + "\n".join(problems)


def test_model_description_generic(any_fmu):
    fmu = any_fmu
    md = fmu.md
    assert md.fmiVersion.startswith(str(fmu.version))
    assert md.coSimulation is not None and md.modelExchange is None
    assert md.coSimulation.modelIdentifier == fmu.name
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    first = md.modelVariables[0]
    assert first.name == "time" and first.causality == "independent" and first.valueReference == 0
    for v in md.modelVariables:
        if v.causality == "input":
            assert v.start is not None, f"input {v.name} has no start value"
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs, "an FMU without outputs"
    assert sorted(o.variable.name for o in md.outputs) == sorted(outputs)
    vrs = [v.valueReference for v in md.modelVariables]
    assert len(set(vrs)) == len(vrs), "duplicate value references"
    assert vrs == list(range(len(vrs))), "value references are not the variable indices"


def test_model_description_matches_fmu(fmu):
    md = fmu.md
    assert md.fmiVersion.startswith(str(fmu.version))
    assert md.coSimulation is not None and md.modelExchange is None
    assert md.coSimulation.modelIdentifier == fmu.name
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    for name in INPUTS:
        assert fmu.variables[name].causality == "input", name
        assert fmu.start[name] is not None, f"input {name} has no start value"
    for name in OUTPUTS + ("hydraulicLimit",):
        assert fmu.variables[name].causality == "output", name
    assert sorted(o.variable.name for o in md.outputs) == sorted(OUTPUTS + ("hydraulicLimit",))
    vrs = [v.valueReference for v in md.modelVariables]
    assert len(set(vrs)) == len(vrs), "duplicate value references"


def test_binary_exports_fmi_functions_only(any_fmu):
    fmu = any_fmu
    if shutil.which("nm") is None:
        pytest.skip("nm (binutils) not installed")
    symbols = exported_symbols(binary_path(fmu))
    required = {f"fmi{fmu.version}{n}" for n in FMI_FUNCTIONS[fmu.version]}
    missing = sorted(required - symbols)
    assert not missing, f"FMI functions not exported: {missing}"
    others = sorted(s for s in symbols if not s.startswith(f"fmi{fmu.version}") and not s.startswith("_"))
    assert not others, f"non-FMI symbols exported (name clashes with other FMUs): {others}"


def _xsd(path: Path) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(path)))


def test_model_description_validates_against_xsd(any_fmu):
    fmu = any_fmu
    schema = _xsd(SCHEMA_DIR / f"fmi{fmu.version}" / f"fmi{fmu.version}ModelDescription.xsd")
    doc = etree.parse(str(fmu.unzipdir / "modelDescription.xml"))
    assert schema.validate(doc), "\n".join(str(e) for e in schema.error_log)


@pytest.mark.parametrize("name", ALL_FMU_NAMES)
def test_fmi3_build_description_validates_against_xsd(name, request, built_fmus, fmu_cache, tmp_path_factory):
    from conftest import get_fmu
    xsd = SCHEMA_DIR / "fmi3" / "fmi3BuildDescription.xsd"
    if not xsd.exists():
        pytest.skip("fmpy ships no fmi3BuildDescription.xsd")
    fmu = get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, name, 3)
    bd = fmu.unzipdir / "sources" / "buildDescription.xml"
    assert bd.exists(), "FMI 3 source FMU without sources/buildDescription.xml"
    schema = _xsd(xsd)
    doc = etree.parse(str(bd))
    assert schema.validate(doc), "\n".join(str(e) for e in schema.error_log)
    listed = {el.get("name") for el in doc.iter("SourceFile")}
    present = {p.name for p in (fmu.unzipdir / "sources").glob("*.c")}
    assert listed == present, f"buildDescription lists {sorted(listed)}, sources/ has {sorted(present)}"


# ==============================================================================================
# 3. fmpy.simulate_fmu


def test_simulate_fmu_default_experiment(any_fmu):
    """fmpy.simulate_fmu with the default start values over 1 h, or the FMU's default experiment
    if shorter (the motor drive: 10 s of 100-µs steps): runs, finite outputs."""
    fmu = any_fmu
    default = fmu.md.defaultExperiment
    stop = min(3600.0, float(default.stopTime)) if default is not None and default.stopTime else 3600.0
    res = fmpy.simulate_fmu(str(fmu.unzipdir), stop_time=stop, output_interval=stop / 60,
                            output=fmu.output_names)
    assert len(res) >= 61
    for name in fmu.output_names:
        assert all_finite(res[name]), f"{name} not finite"


def test_simulate_fmu_steady_start(fmu):
    res = fmpy.simulate_fmu(str(fmu.unzipdir), stop_time=3600.0, output_interval=60.0,
                            output=list(OUTPUTS) + ["hydraulicLimit"])
    assert len(res) >= 61
    for name in OUTPUTS:
        assert all_finite(res[name]), f"{name} not finite"
    for name in ("xD", "xB"):
        spread = float(res[name].max() - res[name].min())
        assert spread <= 1e-9, f"{name} drifts by {spread:g} over 1 h from the steady start"
    xD, xB = NOMINAL_STEADY[fmu.name]
    assert res["xD"][0] == pytest.approx(xD, abs=1e-6)
    assert res["xB"][0] == pytest.approx(xB, abs=1e-6)
    assert not res["hydraulicLimit"].any()


def test_steady_start_in_fmpy_loop(fmu_m, make_plant):
    """Same in a hand-written loop, with every internal method."""
    p = make_plant(fmu_m, "steady").setup()
    first = p.get_real(["xD", "xB"])
    rows = p.run(60, 60.0, allow_warning=False)
    for k, name in enumerate(("xD", "xB")):
        drift = max(abs(r[k] - first[k]) for r in rows)
        assert drift <= 1e-9, f"integrator {fmu_m.method}: {name} drifts {drift:g}"


def test_cold_start_from_x_start(fmu_m, make_plant):
    """initSteady = false starts from x_start/M_start."""
    fmu = fmu_m
    p = make_plant(fmu).setup({"initSteady": False})
    n = int(fmu.start["N"])
    xD, xB = p.get_real(["xD", "xB"])
    assert xB == pytest.approx(float(fmu.start["x_start[1]"]), abs=0)
    assert xD == pytest.approx(float(fmu.start[f"x_start[{n + 1}]"]), abs=0)
    rows = p.run(30, 60.0, OUTPUTS)
    assert all(all_finite(r) for r in rows)
    assert rows[-1][:2] != [xD, xB], "the cold start does not move"


def test_substeps_never_exceed_dt_internal(fmu, make_plant):
    """A 60 s step = n equal substeps <= dtInternal: bitwise the same as 60 steps of 1 s."""
    dt = float(fmu.start["dtInternal"])
    assert 60.0 % dt == 0.0 and 1.0 % dt == 0.0
    V = fmu.nominal_inputs["V"] * 1.01
    a = make_plant(fmu, "big").setup()
    b = make_plant(fmu, "small").setup()
    a.set_real({"V": V})
    b.set_real({"V": V})
    for _ in range(5):
        assert a.do_step(60.0) <= WARNING
        for _ in range(60):
            assert b.do_step(1.0) <= WARNING
        assert a.outputs() == b.outputs()


# ==============================================================================================
# 4. libcosimpy and ecospy against fmpy (FMI 2.0)


def fmpy_reference(fmu: BuiltFmu, V: float, when: str, make_plant):
    """xD, xB after every step: V set before initialization ('initial') or at t = 0 after it."""
    p = make_plant(fmu, "ref")
    if when == "initial":
        p.setup({"V": V})
    else:
        p.setup()
        assert p.set_real({"V": V}) == OK
    return p.run(ENGINE_STEPS, ENGINE_H)


LIBCOSIM_SCRIPT = r"""
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
path, V, when, n, h = sys.argv[1], float(sys.argv[2]), sys.argv[3], int(sys.argv[4]), float(sys.argv[5])
log_output_level(CosimLogLevel.FATAL)
ex = CosimExecution.from_step_size(int(round(h * 1e9)))          # step size in ns
slave = CosimLocalSlave(fmu_path=path, instance_name="column")
idx = ex.add_local_slave(slave)
assert idx >= 0, "add_local_slave failed"
vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
if when == "initial":                       # applied before/at initialization
    assert ex.real_initial_value(idx, vr["V"], V)
else:                                       # override: applied to every step from t = 0 on
    ovr = CosimManipulator.create_override()
    ex.add_manipulator(ovr)
    assert ovr.slave_real_values(idx, [vr["V"]], [V])
rows = []
for k in range(n):
    assert ex.step(1), f"step {k} failed: {ex.status()}"
    rows.append(obs.last_real_values(idx, [vr["xD"], vr["xB"]]))
st = ex.status()
print(json.dumps({"rows": rows, "time_ns": st.current_time,
                  "V": obs.last_real_values(idx, [vr["V"]])[0]}))
"""

ECOS_SCRIPT = r"""
import json, sys
from ecospy.EcosSimulationStructure import EcosSimulationStructure
from ecospy.EcosSimulation import EcosSimulation
from ecospy.lib import EcosLib
path, V, when, n, h = sys.argv[1], float(sys.argv[2]), sys.argv[3], int(sys.argv[4]), float(sys.argv[5])
EcosLib.set_log_level("err")
ss = EcosSimulationStructure()
ss.add_model("column", path)
if when == "initial":
    ss.add_parameter_set("init", {"column::V": V})
sim = EcosSimulation(structure=ss, step_size=h)
assert sim.init(parameter_set="init" if when == "initial" else None), EcosLib.get_last_error()
if when != "initial":
    sim.set_real("column::V", V)
rows = []
for k in range(n):
    sim.step()
    rows.append([sim.get_real("column::xD"), sim.get_real("column::xB")])
out = {"rows": rows, "time_ns": int(round(sim.get_time() * 1e9)), "V": sim.get_real("column::V")}
sim.terminate()
sim.free()
print(json.dumps(out))
"""


def run_engine(script: str, fmu: BuiltFmu, V: float, when: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", script, str(fmu.path), repr(V), when,
                           str(ENGINE_STEPS), repr(ENGINE_H)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"engine exited with {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("when", ["initial", "after_init"])
@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_engine_matches_fmpy(fmu2, engine, when, make_plant):
    pytest.importorskip("libcosimpy" if engine == "libcosim" else "ecospy")
    V = fmu2.nominal_inputs["V"] * 1.1
    if when == "initial" and fmu2.name == "HighPurityColumn":
        V = fmu2.nominal_inputs["V"] * 1.01     # a steady state the initialization can find
    ref = fmpy_reference(fmu2, V, when, make_plant)
    got = run_engine(LIBCOSIM_SCRIPT if engine == "libcosim" else ECOS_SCRIPT, fmu2, V, when)
    assert got["time_ns"] == round(ENGINE_STEPS * ENGINE_H * 1e9)
    assert got["V"] == pytest.approx(V, rel=1e-15)
    rows = got["rows"]
    assert len(rows) == len(ref)
    worst = max(abs(a - b) for r, g in zip(ref, rows) for a, b in zip(r, g))
    assert worst <= ENGINE_TOL, f"{engine} differs from fmpy by up to {worst:g}"
    if when == "after_init":   # the step is visible, so the comparison is not trivial
        assert abs(ref[-1][0] - ref[0][0]) > 1e-4


# ==============================================================================================
# 5. two instances


def test_two_instances_are_independent(fmu_m, make_plant):
    fmu = fmu_m
    nominal = fmu.nominal_inputs
    cases = {"A": {"V": nominal["V"] * 1.05}, "B": {"L": nominal["L"] * 0.95}}
    single = {}
    for name, inputs in cases.items():
        p = make_plant(fmu, f"single{name}").setup()
        p.set_real(inputs)
        single[name] = p.run(30, 60.0, OUTPUTS)
        p.free()
    a = make_plant(fmu, "A").setup()
    b = make_plant(fmu, "B").setup()
    a.set_real(cases["A"])
    b.set_real(cases["B"])
    both = {"A": [], "B": []}
    for _ in range(30):            # interleaved
        for name, p in (("A", a), ("B", b)):
            assert p.do_step(60.0) <= WARNING
            both[name].append(p.outputs())
    assert both["A"] == single["A"], "instance A differs from its single-instance run"
    assert both["B"] == single["B"], "instance B differs from its single-instance run"
    assert both["A"][-1] != both["B"][-1]
    # log messages reach the right instance's logger
    a.clear_logs()
    b.clear_logs()
    assert b.set_real({"F": math.nan}) == ERROR
    assert b.messages(ERROR) and not a.logs, (a.logs, b.logs)


# ==============================================================================================
# 6. reset


def test_reset_and_reinitialize(fmu_m, make_plant):
    fmu, method = fmu_m, fmu_m.method
    p = make_plant(fmu)
    p.instantiate()

    def one_run():
        p.initialize({"integrator": method})
        assert p.get_integer(["integrator"]) == [method]
        assert p.set_real({"V": fmu.nominal_inputs["V"] * 1.02}) == OK
        return p.run(20, 60.0, OUTPUTS)

    first = one_run()
    assert p.reset() == OK
    # after reset: the start values again (read in initialization mode, legal in FMI 2 and 3)
    assert p.enter_initialization() == OK
    assert p.get_integer(["integrator"]) == [int(fmu.start["integrator"])]
    assert p.get_real(["V"]) == [fmu.nominal_inputs["V"]]
    assert p.reset() == OK                  # reset from initialization mode
    assert one_run() == first, "reset + re-initialization differs from the first run"
    assert p.terminate() == OK
    assert p.reset() == OK                  # reset from Terminated
    assert one_run() == first
    assert p.reset() == OK                  # reset from step mode, mid-run
    assert one_run() == first


# ==============================================================================================
# 7. FMU state


def test_fmu_state_round_trip(fmu_m, make_plant):
    """Also for the stiff method, whose step-size proposal is part of the FMU state."""
    fmu = fmu_m
    nominal = fmu.nominal_inputs
    p = make_plant(fmu).setup()
    p.set_real({"V": nominal["V"] * 1.05})
    p.run(10, 60.0)
    t1 = p.time
    state = p.get_state()

    def continue_run():
        p.set_real({"L": nominal["L"] * 1.03})
        rows = p.run(15, 60.0, OUTPUTS)
        return rows, p.get_boolean(["hydraulicLimit"]), p.get_real(["time"])

    first = continue_run()
    assert p.set_state(state) == OK
    p.time = t1
    assert p.get_real(["time"]) == [t1]
    assert p.get_real(["L"]) == [nominal["L"]], "the input value is part of the FMU state"
    second = continue_run()
    assert second == first, "setFMUstate did not restore the instance exactly"

    # get into an existing state object, and serialize / deserialize
    state = p.get_state(state)          # re-use: now the state at t2
    t2 = p.time
    data = p.serialize(state)
    assert isinstance(data, bytes) and len(data) > 0
    state2 = p.deserialize(data)
    assert p.serialize(state2) == data
    ref = p.run(10, 60.0, OUTPUTS)
    assert p.set_state(state2) == OK
    p.time = t2
    assert p.run(10, 60.0, OUTPUTS) == ref
    assert p.free_state(state) == OK
    assert p.free_state(state2) == OK

    # a deserialized state moves a fresh instance (same FMU) to the same point
    q = make_plant(fmu, "other").setup()
    s3 = q.deserialize(data)
    assert q.set_state(s3) == OK
    q.time = t2
    assert q.run(10, 60.0, OUTPUTS) == ref
    assert q.free_state(s3) == OK


STIFF_TOLERANCES = (1e-4, 3e-6, 1e-6)


@pytest.mark.parametrize("tol", STIFF_TOLERANCES, ids=[f"tol{t:g}" for t in STIFF_TOLERANCES])
@pytest.mark.parametrize("method", (3, 4), ids=("rodas3", "ros34pw2"))
def test_stiff_methods_follow_inputs_that_change_every_step(fmu, method, tol, make_plant):
    """Inputs that change at every communication point (all five: a seeded random walk plus 1 %
    noise around the Chapter VI operating point, S1 Tables 6.1/6.2, like a closed loop's moves and
    disturbances): every stiff method at every tolerance steps through it, stays within 1e-3 of
    Euler, and a roll-back in the middle reproduces the rest bit for bit. (ROS34PW2's renewal of
    its kept Jacobian at the end of a doStep once crashed here: lab column, tolStiff 3e-6, 1e-6.)"""
    import numpy as np
    from neurocosim.experiments.columns.stress import OPEN_LOOP

    nominal = {**fmu.nominal_inputs, **OPEN_LOOP[fmu.name]}
    rng = np.random.default_rng(16)
    moves = 1.0 + 0.004 * np.cumsum(rng.standard_normal((60, 5)), axis=0) + 0.01 * rng.standard_normal((60, 5))

    def drive(p: Plant, rows) -> list:
        out = []
        for row in rows:
            p.set_real({name: nominal[name] * float(f) for name, f in zip(INPUTS, row)})
            out += p.run(1, 60.0, OUTPUTS)
        return out

    ref = drive(make_plant(fmu, "euler").setup({"integrator": 1, **nominal}), moves)
    p = make_plant(fmu).setup({"integrator": method, "tolStiff": tol, **nominal})
    first = drive(p, moves[:30])
    state, t = p.get_state(), p.time
    rest = drive(p, moves[30:])
    assert p.set_state(state) == OK
    p.time = t
    assert drive(p, moves[30:]) == rest, "roll-back did not reproduce the run"
    got = np.array(first + rest)
    assert np.all(np.isfinite(got))
    dev = np.max(np.abs(got[:, :2] - np.array(ref)[:, :2]))
    assert 0.0 < dev < 1e-3, f"integrator {method}, tolStiff {tol}: max |x - x_Euler| = {dev:g}"


@pytest.mark.parametrize("method", (3, 4), ids=("rodas3", "ros34pw2"))
def test_stiff_step_past_the_communication_point(fmu, method, make_plant):
    """While the inputs stay what they were at the previous communication point, a stiff method's
    step may end past the next one, which then interpolates in it (fmus/common/ode_solvers.h).
    A V step held for 3 h, then an L step held for 2 h, 60-s communication steps, default
    tolerance: against RK4 at dtInternal/4 the run is within twice Euler's error (the L step is
    obeyed at once: a pending step that outlived it would be off by the L step's response), and a
    roll-back into the held stretch reproduces the rest bit for bit."""
    import numpy as np

    nominal = fmu.nominal_inputs
    v_step = {"LabColumn": 0.10, "HighPurityColumn": 0.01}[fmu.name]

    def drive(p: Plant, rows: int, start: int = 0) -> list:
        out = []
        for k in range(start, rows):
            if k == 0:
                p.set_real({"V": nominal["V"] * (1 + v_step)})
            if k == 180:
                p.set_real({"L": nominal["L"] * (1 + v_step / 2)})
            out += p.run(1, 60.0, OUTPUTS)
        return out

    dt = make_plant(fmu, "defaults").setup().get_real(["dtInternal"])[0]
    ref = np.array(drive(make_plant(fmu, "rk4").setup({"integrator": 2, "dtInternal": dt / 4}), 300))[:, :2]
    euler = np.array(drive(make_plant(fmu, "euler").setup({"integrator": 1}), 300))[:, :2]
    p = make_plant(fmu).setup({"integrator": method})
    first = drive(p, 120)
    state, t = p.get_state(), p.time
    rest = drive(p, 300, start=120)
    assert p.set_state(state) == OK
    p.time = t
    assert drive(p, 300, start=120) == rest, "roll-back into a held stretch did not reproduce the run"
    stiff = np.array(first + rest)[:, :2]
    e_euler, e_stiff = np.abs(euler - ref).max(axis=0), np.abs(stiff - ref).max(axis=0)
    after = np.abs(stiff[180:190] - ref[180:190]).max(axis=0)      # the first 10 min of the L step
    response = np.abs(ref[189] - ref[179])
    print(f"\n{fmu.id} integrator {method}: max |x - x_RK4/4| xD, xB: Euler {e_euler}, stiff {e_stiff}; "
          f"10 min after the L step {after} (its response then {response})")
    assert np.all(e_stiff <= 2.0 * e_euler)
    assert np.all(after < 1e-2 * response)


def test_fmu_state_refusals(any_fmu, make_plant):
    fmu = any_fmu
    p = make_plant(fmu).setup()
    state = p.get_state()
    data = p.serialize(state)
    for bad, what in ((data[:-1], "truncated"), (data + b"\0", "too long"),
                      (b"\x55" + data[1:], "corrupt header"), (bytes(len(data)), "zeros")):
        p.clear_logs()
        try:
            p.deserialize(bad)
            status = OK
        except fmpy.fmi1.FMICallException as exc:
            status = exc.status
        assert status == ERROR, f"deserialize of a {what} state: status {status}"
        assert p.messages(ERROR), f"deserialize of a {what} state: no message"
    p.clear_logs()
    null_state = fmi2.fmi2FMUstate() if fmu.version == 2 else fmi3.fmi3FMUState()
    assert p.set_state(null_state) == ERROR
    assert p.messages(ERROR)
    assert p.free_state(state) == OK
    assert p.free_state(null_state) == OK      # freeing NULL is a no-op


def test_stop_time_is_honoured(any_fmu, make_plant):
    """FMI 2.0 §4.2.2 / FMI 3.0 §4.2.1: a doStep that ends past the stopTime given at setup is an
    error (message logged, the instance unharmed); steps that reach stopTime with accumulated
    rounding (15 steps of 20 s to 300 s, or 0.1-s steps) are accepted."""
    p = make_plant(any_fmu).instantiate()
    assert p.initialize_with({}, 0.0, 300.0) <= WARNING, p.log_text()
    for _ in range(15):
        assert p.do_step(20.0) <= WARNING, p.log_text()
    p.clear_logs()
    assert p.do_step(20.0) == ERROR
    assert any("stopTime" in m for m in p.messages(ERROR)), p.log_text()
    assert p.reset() == OK                                   # reset forgets the experiment
    assert p.initialize_with({}, 0.0, 1.0) <= WARNING
    for _ in range(10):
        assert p.do_step(0.1) <= WARNING, p.log_text()
    assert p.do_step(0.1) == ERROR


def test_deserialized_state_must_be_finite(any_fmu, make_plant):
    """A serialized state whose time (bytes 32-39 of the project's format) is NaN or infinite is
    refused at deserialization with a message."""
    import struct

    p = make_plant(any_fmu).setup()
    data = bytearray(p.serialize(p.get_state()))
    for bad in (float("nan"), float("inf")):
        data[32:40] = struct.pack("<d", bad)
        p.clear_logs()
        try:
            p.deserialize(bytes(data))
            status = OK
        except fmpy.fmi1.FMICallException as exc:
            status = exc.status
        assert status == ERROR and any("corrupt" in m for m in p.messages(ERROR)), p.log_text()


# ==============================================================================================
# 8. terminate / free orders


FREE_ORDERS = ["terminate_free", "free_after_init", "free_after_instantiate",
               "free_after_refused_step", "free_after_failed_step", "terminate_after_failed_step",
               "free_in_initialization_mode", "reset_after_terminate_free", "free_after_step"]


@pytest.mark.parametrize("order", FREE_ORDERS)
def test_terminate_free_orders(any_fmu, order, make_plant):
    fmu = any_fmu
    p = make_plant(fmu)
    p.instantiate()
    if order == "free_after_instantiate":
        p.free()
        return
    if order in ("free_after_failed_step", "terminate_after_failed_step"):
        h = FAILING_STEP[fmu.name]
        if h is None:
            pytest.skip(f"{fmu.name} has no step that fails")
        assert p.enter_initialization() == OK
        assert p.exit_initialization() == OK
        assert p.do_step(h) == ERROR              # too many internal steps: the step fails
        assert p.messages(ERROR)
        s, out = p.get_real_status(fmu.output_names)
        assert s <= WARNING and all_finite(out)
        if order == "terminate_after_failed_step":
            assert p.terminate() == OK
        p.free()
        return
    assert p.enter_initialization() == OK
    if order == "free_in_initialization_mode":
        p.free()
        return
    assert p.exit_initialization() == OK
    if order == "free_after_init":
        p.free()
        return
    if order == "free_after_refused_step":
        assert p.do_step(-1.0) == ERROR
        p.free()
        return
    assert p.do_step(60.0) == OK
    if order == "free_after_step":
        p.free()
        return
    assert p.terminate() == OK
    if order == "reset_after_terminate_free":
        assert p.reset() == OK
    p.free()


# ==============================================================================================
# 9. bad values


@pytest.mark.parametrize("name", INPUTS)
def test_non_finite_input_refused(fmu_m, name, make_plant):
    p = make_plant(fmu_m)
    p.instantiate()
    p.enter_initialization()
    for bad in (math.nan, math.inf, -math.inf):             # in initialization mode
        p.clear_logs()
        assert p.set_real({name: bad}) == ERROR
        assert any(name in m for m in p.messages(ERROR)), p.logs
    assert p.exit_initialization() == OK
    nominal = p.get_real([name])
    for bad in (math.nan, math.inf, -math.inf):             # in step mode
        p.clear_logs()
        assert p.set_real({name: bad}) == ERROR, f"{name} = {bad} not refused"
        assert any(name in m for m in p.messages(ERROR)), f"{name} = {bad}: no error message"
        assert p.get_real([name]) == nominal, "the refused value was stored"
        s, out = p.get_real_status(list(OUTPUTS))
        assert s == OK and all_finite(out), out
        assert p.do_step(60.0) == OK
        assert all_finite(p.outputs())
    rows = p.run(10, 60.0, OUTPUTS, allow_warning=False)
    assert all(all_finite(r) for r in rows)


OUT_OF_RANGE_INPUTS = [("F", -1.0, 0.0), ("L", -1.0, 0.0), ("V", -1.0, 0.0), ("z", -0.1, 0.0),
                       ("z", 1.2, 1.0), ("eta", 0.0, 0.01), ("eta", 1.5, 1.0), ("eta", -0.2, 0.01)]


@pytest.mark.parametrize("name,value,clamped", OUT_OF_RANGE_INPUTS,
                         ids=[f"{n}={v}" for n, v, _ in OUT_OF_RANGE_INPUTS])
def test_out_of_range_input_clamped(fmu_m, name, value, clamped, make_plant):
    p = make_plant(fmu_m).setup()
    p.clear_logs()
    assert p.set_real({name: value}) == WARNING
    assert any(name in m and "clamp" in m for m in p.messages(WARNING)), p.logs
    assert p.get_real([name]) == [clamped]
    rows = p.run(30, 60.0, OUTPUTS)
    assert all(all_finite(r) for r in rows), rows[-1]
    for k, r in enumerate(rows):
        assert r[2] >= 0.0 and r[3] >= 0.0, f"negative product rate at step {k}: {r}"
        assert 0.0 <= r[0] <= 1.0 and 0.0 <= r[1] <= 1.0


def test_out_of_range_input_clamped_in_initialization(fmu, make_plant):
    p = make_plant(fmu)
    p.instantiate()
    assert p.set_real({"eta": 1.5}) == WARNING
    assert p.enter_initialization() == OK
    assert p.get_real(["eta"]) == [1.0]
    assert p.exit_initialization() <= WARNING
    assert all_finite(p.outputs())


def test_reflux_above_boilup_reaches_hydraulic_limit(fmu_m, make_plant):
    """L = 2 V: no distillate possible; the limit flag turns on, nothing becomes NaN."""
    fmu = fmu_m
    p = make_plant(fmu).setup()
    assert p.get_boolean(["hydraulicLimit"]) == [False]
    p.clear_logs()
    assert p.set_real({"L": 2.0 * fmu.nominal_inputs["V"]}) == OK
    flags = []
    rows = []
    for k in range(4 * 60):                        # 4 h
        assert p.do_step(60.0) <= WARNING, p.log_text()
        r = p.outputs()
        assert all_finite(r), f"non-finite output at step {k}: {r}"
        assert r[2] >= 0.0 and r[3] >= 0.0
        rows.append(r)
        flags.append(p.get_boolean(["hydraulicLimit"])[0])
    assert all(flags), "hydraulicLimit did not stay on while D is clipped"
    assert rows[-1][2] == 0.0, "D should be clipped at 0"
    warnings = [m for m in p.messages(WARNING) if "hydraulic limit" in m]
    assert len(warnings) == 1, f"expected one hydraulic-limit warning, got {warnings}"
    # back to nominal: the flag clears again
    p.set_real({"L": fmu.nominal_inputs["L"]})
    p.run(4 * 60, 60.0)
    assert p.get_boolean(["hydraulicLimit"]) == [False]


PARAMETER_CASES = [("AT", 0.0), ("dtInternal", -1.0), ("integrator", 5), ("integrator", 0), ("tolStiff", 0.0),
                   ("tolStiff", 2.0), ("dtMaxStiff", -1.0), ("dtMaxStiff", math.nan),
                   ("MB", 0.0), ("MD", -1.0), ("hw", -0.1), ("lw", 0.0), ("dtInternal", 1e9),
                   ("x_start[1]", 1.5), ("M_start[2]", 0.0), ("AT", math.nan), ("dtInternal", math.inf)]


@pytest.mark.parametrize("name,value", PARAMETER_CASES, ids=[f"{n}={v}" for n, v in PARAMETER_CASES])
def test_parameter_out_of_range_refused(fmu, name, value, make_plant):
    p = make_plant(fmu)
    p.instantiate()
    p.clear_logs()
    assert p.set({name: value}) == ERROR, f"{name} = {value} accepted"
    assert any(name in m for m in p.messages(ERROR)), p.logs
    p.enter_initialization()
    s = p.set({name: value})
    assert s == ERROR, f"{name} = {value} accepted in initialization mode"
    start = fmu.start[name]
    if fmu.type[name] in ("Integer", "Int32"):
        assert p.get_integer([name]) == [int(start)]
    else:
        assert p.get_real([name]) == [float(start)]
    assert p.exit_initialization() == OK, "initialization with the start values failed"
    assert all_finite(p.run(5, 60.0, OUTPUTS)[-1])


HUGE_INPUTS = [("F", 1e300), ("F", 1.7e308), ("L", 1.7e308), ("V", 1.7e308)]


@pytest.mark.parametrize("name,value", HUGE_INPUTS, ids=[f"{n}={v:g}" for n, v in HUGE_INPUTS])
def test_huge_finite_input_never_gives_non_finite_outputs(fmu_m, name, value, make_plant):
    """Inputs without a declared maximum: a huge value must be refused/clamped, or the FMU must
    report the failed step; an OK/Warning status with non-finite outputs is a bug."""
    p = make_plant(fmu_m).setup()
    s = p.set_real({name: value})
    if s <= WARNING:
        st, out = p.get_real_status(list(OUTPUTS))
        assert st > WARNING or all_finite(out), f"after {name} = {value:g}: outputs {out} with status {st}"
        s = p.do_step(60.0)
        st, out = p.get_real_status(list(OUTPUTS))
        if s <= WARNING:
            assert all_finite(out), f"doStep status {s} with outputs {out} after {name} = {value:g}"
    # whatever happened: the instance still answers and frees cleanly
    p.get_real_status(list(OUTPUTS))


HUGE_STEPS = [1e20, 1e300]


@pytest.mark.parametrize("h", HUGE_STEPS, ids=[f"h={h:g}" for h in HUGE_STEPS])
def test_huge_step_is_refused_not_done_in_one_substep(fmu_m, h):
    """The FMU promises substeps <= dtInternal (RODAS3: <= dtMaxStiff) for any h. A step with more
    substeps than it can count/afford must be refused (Error/Discard + message), not integrated in
    one giant substep. Runs in a subprocess with a time limit, so a hang fails the test instead of
    the CI job."""
    fmu = fmu_m
    script = textwrap.dedent(f"""
        import sys, json, math
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from conftest import load_fmu, Plant, OUTPUTS
        from pathlib import Path
        fmu = load_fmu(Path({str(fmu.path)!r}), Path(sys.argv[1]), {fmu.name!r}, {fmu.version})
        p = Plant(fmu).setup({{"integrator": {fmu.method}}})
        s = p.do_step({h!r})
        st, out = p.get_real_status(list(OUTPUTS))
        print(json.dumps({{"status": s, "outputs": [repr(v) for v in out],
                          "errors": p.messages(3)}}))
        p.free()
    """)
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        try:
            proc = subprocess.run([sys.executable, "-c", script, str(Path(tmp) / "fmu")],
                                  capture_output=True, text=True, timeout=120)
        except subprocess.TimeoutExpired:
            pytest.fail(f"doStep(h = {h:g}) did not return within 120 s (unbounded substep count)")
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    outputs = [float(v) for v in res["outputs"]]
    assert res["status"] >= DISCARD, (
        f"doStep(h = {h:g}) returned status {res['status']} with outputs {outputs}: "
        f"the step was not split into substeps <= dtInternal")
    assert res["errors"], "refused without a message"
    assert all_finite(outputs)


# Steady-state initialization near the nominal point, at the open-loop step sizes of the
# fidelity study (S1 §4.3: +-10 % lab, +-1 % high purity) and half of them: must succeed and
# start stationary.
STEADY_FACTORS = {"LabColumn": (0.9, 0.95, 1.05, 1.1), "HighPurityColumn": (0.99, 0.995, 1.005, 1.01)}


def test_steady_initialization_near_nominal(fmu, make_plant):
    failures = []
    factors = STEADY_FACTORS[fmu.name]
    for name in INPUTS:
        for factor in factors:
            value = fmu.nominal_inputs[name] * factor
            if name in ("z", "eta"):
                value = min(value, 1.0)
            p = make_plant(fmu, f"{name}{factor}")
            p.instantiate()
            p.set_real({name: value})
            p.enter_initialization()
            s = p.exit_initialization()
            if s > WARNING:
                failures.append(f"{name} = {value:.6g} ({factor - 1:+.1%}): status {s}: "
                                f"{(p.messages(ERROR) or [''])[0][:160]}")
            else:
                start = p.get_real(["xD", "xB"])
                rows = p.run(30, 120.0)
                drift = max(abs(r[k] - start[k]) for r in rows for k in range(2))
                if drift > 1e-9:
                    failures.append(f"{name} = {value:.6g}: drifts {drift:g} in 1 h")
            p.free()
    assert not failures, f"{len(failures)} of {len(INPUTS) * len(factors)} cases:\n" + "\n".join(failures)


# ==============================================================================================
# 10. illegal call sequences


class Checklist:
    """Collects failed expectations so one test reports all refusals that are missing."""

    def __init__(self, plant: Plant):
        self.p = plant
        self.failures = []

    def refused(self, what: str, call, *args, must_mention: str = ""):
        self.p.clear_logs()
        try:
            s = call(*args)
        except fmpy.fmi1.FMICallException as exc:
            s = exc.status
        if s != ERROR:
            self.failures.append(f"{what}: status {s}, expected Error")
        errors = self.p.messages(ERROR)
        if not errors:
            self.failures.append(f"{what}: no error message logged")
        elif must_mention and not any(must_mention in m for m in errors):
            self.failures.append(f"{what}: message {errors} does not mention {must_mention!r}")

    def ok(self, what: str, status):
        if status > WARNING:
            self.failures.append(f"{what}: status {status}, expected OK")

    def check(self):
        assert not self.failures, "\n".join(self.failures)


def _raw_step(p: Plant, t: float, h: float) -> int:
    return p.do_step(h, t=t)


def _first(names):
    return names[0] if names else None


def test_illegal_call_sequences_generic(any_fmu, make_plant):
    """The state machine with variables picked from the modelDescription (every FMU)."""
    fmu = any_fmu
    p = make_plant(fmu)
    p.instantiate()
    c = Checklist(p)
    v = fmu.version
    outputs = fmu.output_names
    local = _first(fmu.names("local", variability=("continuous", "discrete")))
    constant = _first([x.name for x in fmu.md.modelVariables if x.variability == "constant"])
    int_param = _first(fmu.names("parameter", ("Integer", "Int32")))
    bool_param = _first(fmu.names("parameter", ("Boolean",)))
    real_param = _first(fmu.names("parameter"))
    real_input = _first(fmu.names("input"))
    real_settable = real_input or real_param
    # -- Instantiated
    c.refused("doStep before initialization", p.do_step, 60.0, must_mention="DoStep")
    c.refused("exitInitializationMode before enter", p.exit_initialization)
    c.refused("terminate before initialization", p.terminate)
    c.refused("set an output", p.set_real, {outputs[0]: 0.5}, must_mention=outputs[0])
    if local:
        c.refused("set a local", p.set_real, {local: 0.5}, must_mention=local)
    if constant:
        c.refused("set a constant", p.set, {constant: 3}, must_mention=constant)
    c.refused("set the independent variable", p.set_real, {"time": 5.0})
    if int_param:
        c.refused("Real setter on an Integer variable",
                  lambda: _set_wrong_type(p, int_param, 2.0, "Real"))
    c.refused("Boolean setter on a Real variable",
              lambda: _set_wrong_type(p, real_settable, True, "Boolean"))
    c.refused("Real getter with an unknown value reference", lambda: _get_unknown_vr(p))
    c.refused("get an output in Instantiated", lambda: p.get_real_status([outputs[0]])[0])
    if v == 3:
        c.refused("enterStepMode (no event mode)", p.slave.fmi3EnterStepMode, p.component)
    # -- Initialization Mode
    c.ok("enterInitializationMode", p.enter_initialization())
    c.refused("enterInitializationMode twice", p.enter_initialization_mode)
    c.refused("doStep in initialization mode", p.do_step, 60.0)
    s, init_out = p.get_real_status(outputs)
    if s > WARNING or not all_finite(init_out):
        c.failures.append(f"outputs in initialization mode: status {s}, {init_out}")
    c.ok("exitInitializationMode", p.exit_initialization())
    # -- Step Mode
    c.refused("exitInitializationMode twice", p.exit_initialization)
    c.refused("enterInitializationMode after initialization", p.enter_initialization_mode)
    if v == 2:
        c.refused("setupExperiment after initialization", p.slave.fmi2SetupExperiment, p.component,
                  fmi2.fmi2False, 0.0, 0.0, fmi2.fmi2False, 0.0)
    if real_param:
        c.refused("fixed parameter after initialization", p.set_real, {real_param: 0.05},
                  must_mention=real_param)
    if int_param:
        c.refused("fixed Integer parameter after initialization", p.set_integer, {int_param: 2},
                  must_mention=int_param)
    if bool_param:
        c.refused("fixed Boolean parameter after initialization", p.set_boolean, {bool_param: True},
                  must_mention=bool_param)
    c.refused("set an output after initialization", p.set_real, {outputs[-1]: 0.0})
    if v == 3:
        c.refused("enterEventMode", p.slave.fmi3EnterEventMode, p.component)
    for h in (-60.0, 0.0, math.nan, math.inf, -math.inf):
        c.refused(f"doStep h = {h}", p.do_step, h, must_mention="communicationStepSize")
    c.refused("doStep from a wrong time", _raw_step, p, 1000.0, 60.0,
              must_mention="currentCommunicationPoint")
    c.refused("doStep from t = NaN", _raw_step, p, math.nan, 60.0)
    c.ok("doStep", p.do_step(60.0))
    c.refused("doStep from the previous time again", _raw_step, p, 0.0, 60.0)
    out = p.get_real(outputs)
    if not all_finite(out):
        c.failures.append(f"outputs after the refusals not finite: {out}")
    if real_input:
        c.refused("NaN input", p.set_real, {real_input: math.nan}, must_mention=real_input)
    # -- Terminated
    c.ok("terminate", p.terminate())
    s, vals = p.get_real_status(outputs)
    if s > WARNING or vals != out:
        c.failures.append(f"get after terminate (legal): status {s}, {vals} != {out}")
    c.refused("doStep after terminate", p.do_step, 60.0)
    c.refused("terminate twice", p.terminate)
    c.refused("set a value after terminate", p.set_real, {real_settable: 0.3})
    c.refused("enterInitializationMode after terminate", p.enter_initialization_mode)
    c.check()


def test_logging_off_keeps_errors_generic(any_fmu, make_plant):
    """loggingOn = false: no OK/Warning messages from a default run, Error messages still arrive."""
    fmu = any_fmu
    p = make_plant(fmu, logging_on=False).setup()
    p.run(5, 60.0, fmu.output_names)
    assert not p.logs, p.logs
    name = (fmu.names("input") or fmu.names("parameter"))[0]
    assert p.set_real({name: math.nan}) == ERROR
    assert p.messages(ERROR)


def test_illegal_call_sequences(fmu, make_plant):
    p = make_plant(fmu)
    p.instantiate()
    c = Checklist(p)
    v = fmu.version
    # -- Instantiated
    c.refused("doStep before initialization", p.do_step, 60.0, must_mention="DoStep")
    c.refused("exitInitializationMode before enter", p.exit_initialization)
    c.refused("terminate before initialization", p.terminate)
    c.refused("set an output", p.set_real, {"xD": 0.5}, must_mention="xD")
    c.refused("set a local", p.set_real, {"x[1]": 0.5}, must_mention="x[1]")
    c.refused("set a constant", p.set_integer, {"N": 3}, must_mention="N")
    c.refused("set the independent variable", p.set_real, {"time": 5.0})
    c.refused("Real setter on an Integer variable",
              lambda: _set_wrong_type(p, "integrator", 2.0, "Real"))
    c.refused("Boolean setter on a Real variable",
              lambda: _set_wrong_type(p, "F", True, "Boolean"))
    c.refused("Real getter with an unknown value reference", lambda: _get_unknown_vr(p))
    if v == 3:
        c.refused("enterStepMode (no event mode)", p.slave.fmi3EnterStepMode, p.component)
    # -- Initialization Mode
    c.ok("enterInitializationMode", p.enter_initialization())
    c.refused("enterInitializationMode twice", p.enter_initialization_mode)
    c.refused("doStep in initialization mode", p.do_step, 60.0)
    c.ok("exitInitializationMode", p.exit_initialization())
    # -- Step Mode
    c.refused("exitInitializationMode twice", p.exit_initialization)
    c.refused("enterInitializationMode after initialization", p.enter_initialization_mode)
    if v == 2:
        c.refused("setupExperiment after initialization", p.slave.fmi2SetupExperiment, p.component,
                  fmi2.fmi2False, 0.0, 0.0, fmi2.fmi2False, 0.0)
    c.refused("fixed parameter after initialization", p.set_real, {"AT": 0.05}, must_mention="AT")
    c.refused("fixed Integer parameter after initialization", p.set_integer, {"integrator": 2},
              must_mention="integrator")
    c.refused("fixed Boolean parameter after initialization", p.set_boolean, {"initSteady": False},
              must_mention="initSteady")
    c.refused("set an output after initialization", p.set_real, {"B": 0.0})
    if v == 3:
        c.refused("enterEventMode", p.slave.fmi3EnterEventMode, p.component)
    c.refused("doStep h < 0", p.do_step, -60.0, must_mention="communicationStepSize")
    c.refused("doStep h = 0", p.do_step, 0.0, must_mention="communicationStepSize")
    c.refused("doStep h = NaN", p.do_step, math.nan, must_mention="communicationStepSize")
    c.refused("doStep h = Inf", p.do_step, math.inf, must_mention="communicationStepSize")
    c.refused("doStep h = -Inf", p.do_step, -math.inf, must_mention="communicationStepSize")
    c.refused("doStep from a wrong time", _raw_step, p, 1000.0, 60.0,
              must_mention="currentCommunicationPoint")
    c.refused("doStep from t = NaN", _raw_step, p, math.nan, 60.0)
    c.ok("doStep", p.do_step(60.0))
    c.refused("doStep from the previous time again", _raw_step, p, 0.0, 60.0)
    out = p.outputs()
    if not all_finite(out):
        c.failures.append(f"outputs after the refusals not finite: {out}")
    # -- Terminated
    c.ok("terminate", p.terminate())
    s, vals = p.get_real_status(list(OUTPUTS))
    if s > WARNING or vals != out:
        c.failures.append(f"get after terminate (legal): status {s}, {vals} != {out}")
    c.refused("doStep after terminate", p.do_step, 60.0)
    c.refused("terminate twice", p.terminate)
    c.refused("set an input after terminate", p.set_real, {"F": 0.3})
    c.refused("enterInitializationMode after terminate", p.enter_initialization_mode)
    c.check()


def _set_wrong_type(p: Plant, name: str, value, as_type: str) -> int:
    vr = p.fmu.vr[name]
    if p.version == 2:
        if as_type == "Real":
            return p.slave.fmi2SetReal(p.component, (fmi2.fmi2ValueReference * 1)(vr), 1, (fmi2.fmi2Real * 1)(value))
        return p.slave.fmi2SetBoolean(p.component, (fmi2.fmi2ValueReference * 1)(vr), 1, (fmi2.fmi2Boolean * 1)(1))
    if as_type == "Real":
        return p.slave.fmi3SetFloat64(p.component, (fmi3.fmi3ValueReference * 1)(vr), 1, (fmi3.fmi3Float64 * 1)(value), 1)
    return p.slave.fmi3SetBoolean(p.component, (fmi3.fmi3ValueReference * 1)(vr), 1, (fmi3.fmi3Boolean * 1)(True), 1)


def _get_unknown_vr(p: Plant) -> int:
    vr = 10 ** 6
    if p.version == 2:
        return p.slave.fmi2GetReal(p.component, (fmi2.fmi2ValueReference * 1)(vr), 1, (fmi2.fmi2Real * 1)())
    return p.slave.fmi3GetFloat64(p.component, (fmi3.fmi3ValueReference * 1)(vr), 1, (fmi3.fmi3Float64 * 1)(), 1)


def test_get_before_initialization_refused(fmu, make_plant):
    """FMI 2.0 (state table of section 4.2.4) and FMI 3.0 (Instantiated state) do not allow
    getting values before fmi2EnterInitializationMode/fmi3EnterInitializationMode; the outputs
    are not computed then (xD has no start value)."""
    p = make_plant(fmu)
    p.instantiate()
    c = Checklist(p)
    c.refused("get outputs in Instantiated", lambda: p.get_real_status(["xD"])[0])
    c.refused("get a Boolean output in Instantiated", lambda: p.get_boolean_status(["hydraulicLimit"])[0])
    c.check()


def test_instantiation_refusals(any_fmu, tmp_path):
    """Wrong GUID/token (with printf directives in it), wrong interface type: NULL + message."""
    fmu = any_fmu
    records = []
    kwargs = dict(unzipDirectory=str(fmu.unzipdir), modelIdentifier=fmu.md.coSimulation.modelIdentifier,
                  instanceName="bad")
    if fmu.version == 2:
        def logger(env, name, status, category, message):
            records.append((status, message.decode()))
        cb = fmi2.fmi2CallbackFunctions()
        cb.logger = fmi2.fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(_calloc)
        cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(_free)
        slave = fmi2.FMU2Slave(guid="{%s%n%s-not-the-guid}", **kwargs)
        with pytest.raises(Exception, match="instantiate"):
            slave.instantiate(callbacks=cb, loggingOn=True)
        assert records and records[-1][0] == ERROR
        # the FMI 2 message is a printf format: the '%' of the GUID must arrive escaped
        message = records[-1][1]
        assert re.search(r"(?<!%)%(?!%)", message.replace("%%", "")) is None, message
        assert "{%s%n%s-not-the-guid}" in message.replace("%%", "%"), message
        records.clear()
        me = fmi2.FMU2Model(guid=fmu.md.guid, **kwargs)
        with pytest.raises(Exception, match="instantiate"):
            me.instantiate(callbacks=cb, loggingOn=True)
        assert records and records[-1][0] == ERROR
        me.freeLibrary()
        slave.freeLibrary()
    else:
        def logger(env, status, category, message):
            records.append((status, message.decode()))
        slave = fmi3.FMU3Slave(guid="{%s%n%s-not-the-token}", **kwargs)
        with pytest.raises(Exception, match="instantiate"):
            slave.instantiate(loggingOn=True, logMessage=logger)
        assert records and records[-1][0] == ERROR and "{%s%n%s-not-the-token}" in records[-1][1]
        records.clear()
        ok = fmi3.FMU3Slave(guid=fmu.md.guid, **kwargs)
        with pytest.raises(Exception, match="instantiate"):
            ok.instantiate(loggingOn=True, eventModeUsed=True, logMessage=logger)
        assert records and records[-1][0] == ERROR and "eventModeUsed" in records[-1][1]
        records.clear()
        me = fmi3.FMU3Model(guid=fmu.md.guid, **kwargs)
        with pytest.raises(Exception, match="nstantiate"):
            me.instantiate(loggingOn=True, logMessage=logger)
        assert records and records[-1][0] == ERROR
        for s in (slave, ok, me):
            s.freeLibrary()


def test_logging_off_keeps_errors(fmu, make_plant):
    """loggingOn = false suppresses OK/Warning messages, never Error messages."""
    p = make_plant(fmu, logging_on=False).setup()
    assert p.set_real({"eta": 1.5}) == WARNING
    assert not p.logs
    assert p.set_real({"F": math.nan}) == ERROR
    assert p.messages(ERROR)


# ==============================================================================================
# 11. memory checking (tests/c_host)

HOST_VRS = ["F", "z", "L", "V", "eta", "xD", "xB", "D", "B", "hydraulicLimit", "AT", "integrator", "initSteady"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer"]


def compile_host(version: int, out: Path, flags) -> Path:
    src = C_HOST_DIR / f"host_fmi{version}.c"
    cmd = ["gcc", "-std=c99", "-D_GNU_SOURCE", "-g", "-O1", "-Wall", "-Wextra", "-Werror", *flags,
           "-I", str(HEADER_DIR), "-I", str(C_HOST_DIR), str(src), "-o", str(out), "-ldl", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return out


def host_args(fmu: BuiltFmu):
    resources = (fmu.unzipdir / "resources").as_uri() if fmu.version == 2 \
        else str(fmu.unzipdir / "resources") + os.sep
    return [str(binary_path(fmu)), fmu.md.guid, resources] + [f"{n}={fmu.vr[n]}" for n in HOST_VRS]


@pytest.fixture(scope="session")
def sanitizer_build(built_fmus, tmp_path_factory):
    """The lab FMU (FMI 2 and 3) built with ASan + UBSan into a temporary dist, and the hosts."""
    root = tmp_path_factory.mktemp("asan")
    pairs = [("LabColumn", 2), ("LabColumn", 3)]
    flags = SANITIZE + ["-g"]
    errors = build_fmus(pairs, root / "dist", root / "work", extra_flags=flags)
    fmus, hosts = {}, {}
    for name, version in pairs:
        if (name, version) in errors:
            continue
        fmus[version] = load_fmu(root / "dist" / f"fmi{version}" / f"{name}.fmu",
                                 root / f"unzip{version}", name, version)
        hosts[version] = compile_host(version, root / f"host_fmi{version}_asan", SANITIZE)
    return {"fmus": fmus, "hosts": hosts, "errors": errors}


@pytest.mark.parametrize("method", list(METHODS), ids=list(METHODS.values()))
@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_sanitizers_c_host(sanitizer_build, version, method):
    err = sanitizer_build["errors"].get(("LabColumn", version))
    assert err is None, f"sanitizer build failed:\n{err}"
    fmu = sanitizer_build["fmus"][version]
    so = binary_path(fmu).read_bytes()
    assert b"__asan_" in so and b"__ubsan_" in so, "the FMU binary is not instrumented"
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=97",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=98")
    env.pop("LD_PRELOAD", None)
    proc = subprocess.run([str(sanitizer_build["hosts"][version]), *host_args(fmu), f"method={method}"],
                          capture_output=True, text=True, env=env, timeout=600)
    report = f"exit {proc.returncode}\n--- stdout (tail)\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-6000:]}"
    assert "ERROR: AddressSanitizer" not in proc.stderr, report
    assert "ERROR: LeakSanitizer" not in proc.stderr, report
    assert "runtime error" not in proc.stderr, report
    assert proc.returncode == 0, report
    assert " 0 failed" in proc.stdout, report


@pytest.fixture(scope="session")
def plain_hosts(tmp_path_factory):
    root = tmp_path_factory.mktemp("hosts")
    return {v: compile_host(v, root / f"host_fmi{v}", []) for v in (2, 3)}


def test_valgrind_c_host(fmu_m, plain_hosts):
    fmu = fmu_m
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    cmd = ["valgrind", "-q", "--error-exitcode=99", "--leak-check=full",
           "--errors-for-leak-kinds=definite,indirect", "--show-leak-kinds=definite,indirect",
           "--track-origins=yes", str(plain_hosts[fmu.version]), *host_args(fmu), f"method={fmu.method}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    report = f"exit {proc.returncode}\n--- stdout (tail)\n{proc.stdout[-3000:]}\n--- valgrind\n{proc.stderr[-8000:]}"
    assert proc.returncode == 0, report
    assert " 0 failed" in proc.stdout, report
    assert "ERROR SUMMARY" not in proc.stderr or "ERROR SUMMARY: 0 errors" in proc.stderr, report
