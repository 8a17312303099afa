"""The co-simulation master on systems of column FMUs (SSP-free: the system is built in Python)."""
from __future__ import annotations

import csv

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import DIST, fmu_path
from neurocosim.errors import InputError
from neurocosim.fmu_session import FmuSession
from neurocosim.master import (ComponentSpec, ConnectionSpec, SimulationError, SystemSpec,
                               simulate_system)
from neurocosim.master.graph import gauss_seidel_order


@pytest.fixture(scope="module")
def lab(built_fmus):
    assert not built_fmus, built_fmus
    return {v: fmu_path("LabColumn", v, DIST) for v in (2, 3)}


@pytest.mark.parametrize("version", [2, 3])
def test_single_component_equals_simulate_fmu(lab, version):
    system = SystemSpec("one", [ComponentSpec("col", lab[version], {"V": 0.2673, "L": 0.14})])
    ours = simulate_system(system, stop_time=4 * 3600.0, step_size=60.0, output=["col.xD", "col.xB", "col.D"])
    ref = simulate_fmu(str(lab[version]), stop_time=4 * 3600.0, output_interval=60.0,
                       start_values={"V": 0.2673, "L": 0.14}, output=["xD", "xB", "D"])
    assert len(ours) == len(ref) == 241
    for a, b in (("col.xD", "xD"), ("col.xB", "xB"), ("col.D", "D")):
        np.testing.assert_array_equal(ours[a], ref[b])


def chain(lab, factor=1.2):
    return SystemSpec("chain", [ComponentSpec("a", lab[2], {"V": 0.26}), ComponentSpec("b", lab[3])],
                      [ConnectionSpec("a", "B", "b", "F", factor=factor),
                       ConnectionSpec("a", "xB", "b", "z", factor=5.0, offset=0.05)])


def test_connections_with_linear_transformation(lab):
    r = simulate_system(chain(lab), stop_time=2 * 3600.0, step_size=60.0,
                        output=["a.B", "a.xB", "b.F", "b.z", "b.xD"])
    # Gauss–Seidel: b reads a's outputs after a has stepped, i.e. the values at the same time
    np.testing.assert_allclose(r["b.F"][1:], 1.2 * r["a.B"][1:], rtol=1e-15)
    np.testing.assert_allclose(r["b.z"][1:], 5.0 * r["a.xB"][1:] + 0.05, rtol=1e-15)


def test_a_name_given_twice_is_recorded_once(lab):
    # numpy refuses a structured array with a repeated field: this was a ValueError from the recorder
    r = simulate_system(chain(lab), stop_time=600.0, step_size=60.0, output=["b.xD", "a.xB", "b.xD"])
    assert r.dtype.names == ("time", "b.xD", "a.xB")
    ref = simulate_system(chain(lab), stop_time=600.0, step_size=60.0, output=["b.xD", "a.xB"])
    np.testing.assert_array_equal(r["b.xD"], ref["b.xD"])


def test_a_stop_time_between_communication_points_is_refused(lab, tmp_path):
    # every step has the same length: 86 steps of 7 s end at 602 s, past the stop time the FMUs were
    # given, and the run used to fail there; now it is refused before any FMU is loaded
    with pytest.raises(InputError, match=r"600 s is not a whole number of 7-s .*595 s and 602 s") as exc:
        simulate_system(chain(lab), stop_time=600.0, step_size=7.0, out_dir=tmp_path)
    assert exc.value.fix and not list(tmp_path.iterdir())
    r = simulate_system(chain(lab), stop_time=600.0, step_size=7.5, output=["b.xD"])   # 80 steps: fine
    assert r["time"][-1] == 600.0 and len(r) == 81


def test_initialization_resolves_connections_first(lab):
    """At t = 0 b already sits at the steady state of the inputs it gets from a's steady state."""
    r = simulate_system(chain(lab), stop_time=600.0, step_size=60.0, output=["a.B", "a.xB", "b.F", "b.xD", "b.xB"])
    assert r["b.F"][0] == pytest.approx(1.2 * r["a.B"][0], rel=1e-15)
    with FmuSession(lab[2]) as s:
        s.initialize({"F": 1.2 * r["a.B"][0], "z": 5.0 * r["a.xB"][0] + 0.05})
        xD, xB = s.get("xD", "xB")
    assert r["b.xD"][0] == pytest.approx(xD, abs=1e-12) and r["b.xB"][0] == pytest.approx(xB, abs=1e-12)
    # a and hence b are at steady state: nothing moves
    assert np.ptp(r["b.xD"]) < 1e-12


def test_jacobi_reads_the_values_of_the_previous_point(lab):
    # a starts from its start profile (initSteady false), so its xD moves from the first step on
    system = SystemSpec("chain", [ComponentSpec("a", lab[2], {"initSteady": False}), ComponentSpec("b", lab[2])],
                        [ConnectionSpec("a", "xD", "b", "z")])
    gs = simulate_system(system, stop_time=1200.0, step_size=60.0, output=["a.xD", "b.z"])
    jac = simulate_system(system, stop_time=1200.0, step_size=60.0, output=["a.xD", "b.z"], algorithm="jacobi")
    assert np.ptp(gs["a.xD"]) > 1e-3                              # the source really moves
    np.testing.assert_array_equal(gs["b.z"][1:], gs["a.xD"][1:])   # same point
    np.testing.assert_array_equal(jac["b.z"][2:], jac["a.xD"][1:-1])   # one step behind


def test_loops_are_detected_and_reported():
    cons = [ConnectionSpec("plant", "xD", "inst", "u"), ConnectionSpec("inst", "y", "ctrl", "xD"),
            ConnectionSpec("ctrl", "L", "plant", "L"), ConnectionSpec("sched", "y", "ctrl", "sp")]
    o = gauss_seidel_order(["plant", "inst", "ctrl", "sched"], cons)
    assert o.order.index("sched") < o.order.index("ctrl")
    assert o.order.index("plant") < o.order.index("inst") < o.order.index("ctrl")
    assert o.loops == [["plant", "inst", "ctrl"]]
    assert [c.label for c in o.delayed] == ["ctrl.L -> plant.L"]


def test_multi_rate(lab):
    """b steps every 5 master steps: between its steps its outputs hold."""
    system = SystemSpec("mr", [ComponentSpec("a", lab[2], {"initSteady": False}),
                               ComponentSpec("b", lab[2], {"initSteady": False}, step_size=300.0)])
    r = simulate_system(system, stop_time=1800.0, step_size=60.0, output=["a.xD", "b.xD"])
    assert np.all(np.diff(r["a.xD"]) != 0)
    changes = np.nonzero(np.diff(r["b.xD"]))[0]
    assert list(changes) == [0, 5, 10, 15, 20, 25]      # b jumped ahead at t = 0, 300, 600, ...
    with pytest.raises(ValueError, match="not a multiple"):
        simulate_system(SystemSpec("bad", [ComponentSpec("a", lab[2], step_size=90.0)]),
                        stop_time=600.0, step_size=60.0)


def test_results_are_streamed(lab, tmp_path):
    r = simulate_system(chain(lab), stop_time=1800.0, step_size=60.0, output=["a.xD", "b.xD"], out_dir=tmp_path)
    rows = list(csv.reader(open(tmp_path / "results.csv")))
    assert rows[0] == ["time", "a.xD", "b.xD"] and len(rows) == len(r) + 1 == 32
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float), np.array(r.tolist()))
    np.testing.assert_array_equal(np.load(tmp_path / "results.npz")["result"], r)


@pytest.mark.parametrize("loop", ["native", "python"])
def test_failure_keeps_what_was_recorded(lab, tmp_path, loop):
    """b's step is far too long (it would end past the experiment's stopTime): the run stops at its
    first step, the report names component, function, status and time, and the rows recorded
    until then are in the exception, in results.csv and in results.npz."""
    system = SystemSpec("fail", [ComponentSpec("a", lab[2]),
                                 ComponentSpec("b", lab[2], step_size=60.0 * 2_000_000)])
    with pytest.raises(SimulationError) as info:
        simulate_system(system, stop_time=3600.0, step_size=60.0, output=["a.xD", "b.xD"], out_dir=tmp_path,
                        loop=loop)
    err = info.value
    assert err.report["failed_component"] == "b" and err.report["function"] == "fmi2DoStep"
    assert err.report["fmi_status"] == 3 and err.report["time"] == 0.0
    assert any("stopTime" in m for m in err.report["messages"])      # refused before any internal step
    assert len(err.result) == 1 and err.result["time"][0] == 0.0
    rows = list(csv.reader(open(tmp_path / "results.csv")))
    assert rows[0] == ["time", "a.xD", "b.xD"] and len(rows) == 2
    saved = np.load(tmp_path / "results.npz")["result"]
    np.testing.assert_array_equal(saved, err.result)


def test_bad_systems_are_refused(lab):
    with pytest.raises(KeyError, match="no variable 'Q'"):
        simulate_system(SystemSpec("x", [ComponentSpec("a", lab[2]), ComponentSpec("b", lab[2])],
                                   [ConnectionSpec("a", "Q", "b", "F")]), stop_time=60.0)
    with pytest.raises(ValueError, match="not an input"):
        simulate_system(SystemSpec("x", [ComponentSpec("a", lab[2]), ComponentSpec("b", lab[2])],
                                   [ConnectionSpec("a", "xD", "b", "xB")]), stop_time=60.0)
    with pytest.raises(ValueError, match="connected twice"):
        simulate_system(SystemSpec("x", [ComponentSpec("a", lab[2]), ComponentSpec("b", lab[2])],
                                   [ConnectionSpec("a", "xD", "b", "z"), ConnectionSpec("a", "xB", "b", "z")]),
                        stop_time=60.0)
    with pytest.raises(FileNotFoundError):
        simulate_system(SystemSpec("x", [ComponentSpec("a", lab[2].with_name("missing.fmu"))]), stop_time=60.0)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_native_loop_equals_the_python_loop(lab, algorithm):
    """The compiled step loop makes the same calls as the Python reference loop: FMI 2 and FMI 3
    components, linear transformations, a multi-rate component, a Boolean output recorded."""
    system = SystemSpec("mixed", [ComponentSpec("a", lab[2], {"initSteady": False, "V": 0.26}),
                                  ComponentSpec("b", lab[3], {"initSteady": False}, step_size=180.0),
                                  ComponentSpec("c", lab[3], {"L": 0.5, "V": 0.25})],
                        [ConnectionSpec("a", "B", "b", "F", factor=1.2),
                         ConnectionSpec("a", "xB", "b", "z", factor=5.0, offset=0.05),
                         ConnectionSpec("b", "xD", "c", "z")])
    output = ["a.xD", "b.F", "b.z", "b.xD", "c.z", "c.xB", "c.hydraulicLimit"]
    reports = {"native": {}, "python": {}}
    runs = {loop: simulate_system(system, stop_time=3 * 3600.0, step_size=60.0, output=output,
                                  algorithm=algorithm, loop=loop, block_steps=7, report=reports[loop])
            for loop in ("native", "python")}
    assert reports["native"]["loop"] == "native" and reports["python"]["loop"] == "python"
    assert len(runs["native"]) == 181 and np.ptp(runs["native"]["b.xD"]) > 1e-4
    assert np.all(runs["native"]["c.hydraulicLimit"] == 1.0)       # L = 2V: at the flow limit
    np.testing.assert_array_equal(runs["native"], runs["python"])
    for name in ("a", "b", "c"):
        assert reports["native"]["do_step_s"][name] > 0


def test_without_a_compiler_the_python_loop_runs(lab, monkeypatch, tmp_path):
    from neurocosim.master import native

    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.setenv("NEUROCOSIM_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    report: dict = {}
    with pytest.warns(UserWarning, match="Python loop"):
        r = simulate_system(chain(lab), stop_time=600.0, step_size=60.0, output=["b.xD"], report=report)
    assert report["loop"] == "python" and len(r) == 11
