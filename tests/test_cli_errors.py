"""First contact without tracebacks: every user error of `neurocosim` is one or two lines on
stderr (the problem and the fix) with exit status 2 (usage/input) or 1 (run failed); --debug shows
the traceback. Parameters and SSP bindings that cannot act (unknown name, connected input) are
refused, or warned about with --lenient / lenient=True. SIGINT and SIGTERM finish the run's files
with status "interrupted". The run figure groups a quantity's value, measurement and setpoint."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from typing import List

import numpy as np
import pytest

from neurocosim.master import IneffectiveParameterWarning, ParameterError, simulate_ssp
from neurocosim.ssp import Parameter, ParameterBinding, ParameterSet, read_ssp, save_ssp

from test_ssp_support import column_system, hp_fmu_path, lab_fmu_path, save  # noqa: F401 - fixtures

REPO = Path(__file__).resolve().parents[1]
DIST2 = REPO / "fmus" / "dist" / "fmi2"
ENV = {**os.environ, "PYTHONPATH": str(REPO / "python") + os.pathsep + os.environ.get("PYTHONPATH", "")}


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "neurocosim", *map(str, args)], capture_output=True, text=True,
                          env=ENV, timeout=timeout)


def error_lines(proc: subprocess.CompletedProcess) -> List[str]:
    return [ln for ln in proc.stderr.splitlines() if ln.strip()]


def assert_short_error(proc: subprocess.CompletedProcess, status: int, *words: str) -> str:
    lines = error_lines(proc)
    assert proc.returncode == status, (proc.returncode, proc.stderr[-3000:])
    assert 1 <= len(lines) <= 3, proc.stderr
    assert "Traceback" not in proc.stderr
    text = proc.stderr.lower()
    for w in words:
        assert w.lower() in text, (w, proc.stderr)
    return proc.stderr


def pack_committed(name: str, out: Path) -> Path:
    """A committed SSP of ssp/ packed with the FMI 2 FMUs of this build."""
    sd = read_ssp(REPO / "ssp" / name, check=False)
    resources = {c.source: str(DIST2 / Path(c.source).name) for c in sd.system.elements}
    missing = [p for p in resources.values() if not Path(p).exists()]
    if missing:
        pytest.fail(f"FMUs not built: {missing} (neurocosim build)", pytrace=False)
    return save_ssp(sd, out / f"{name}.ssp", resources=resources)


@pytest.fixture(scope="module")
def lab_v(built_fmus, tmp_path_factory) -> Path:
    assert not built_fmus, built_fmus
    return pack_committed("LabColumn_openloop_V", tmp_path_factory.mktemp("committed"))


# ---- neurocosim run: the first-contact cases

def test_missing_file(tmp_path):
    assert_short_error(cli("run", tmp_path / "nope.ssp"), 2, "nope.ssp", "does not exist")


def test_empty_file(tmp_path):
    (tmp_path / "empty.ssp").write_bytes(b"")
    assert_short_error(cli("run", tmp_path / "empty.ssp"), 2, "empty.ssp", "not an .ssp", "fix:")


def test_zip_that_is_not_an_ssp(tmp_path):
    with zipfile.ZipFile(tmp_path / "other.ssp", "w") as z:
        z.writestr("readme.txt", "not an SSP")
    assert_short_error(cli("run", tmp_path / "other.ssp"), 2, "SystemStructure.ssd", "not in the archive")


def test_truncated_xml(tmp_path, lab_v):
    with zipfile.ZipFile(lab_v) as src, zipfile.ZipFile(tmp_path / "cut.ssp", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, data[:len(data) // 2] if item.filename == "SystemStructure.ssd" else data)
    assert_short_error(cli("run", tmp_path / "cut.ssp"), 2, "not well-formed", "line", "fix:")


def test_bad_stop(lab_v):
    assert_short_error(cli("run", lab_v, "--stop", "abc"), 2, "--stop", "not a duration", "60h")


def test_bad_set_value(lab_v):
    assert_short_error(cli("run", lab_v, "--set", "column.L=abc"), 2, "--set", "column.L=abc", "number")


def test_set_unknown_variable(lab_v, tmp_path):
    err = assert_short_error(cli("run", lab_v, "--set", "column.nope=1", "--out", tmp_path), 2,
                             "column.nope", "no variable", "--lenient")
    assert not (tmp_path / "results.csv").exists()          # refused before anything ran
    assert "%" not in err                                   # and before the progress bar


def test_set_unknown_component(lab_v):
    assert_short_error(cli("run", lab_v, "--set", "colum.L=1"), 2, "no component", "column")


def test_stop_time_between_communication_points(lab_v, tmp_path):
    assert_short_error(cli("run", lab_v, "--step", "7s", "--stop", "10min", "--out", tmp_path), 2,
                       "600 s", "7-s", "multiple")
    assert not (tmp_path / "results.csv").exists()


def test_unknown_output(lab_v):
    assert_short_error(cli("run", lab_v, "--output", "column.nope"), 2, "column.nope")


def test_unknown_option_and_verb():
    assert_short_error(cli("run", "x.ssp", "--stpo", "1h"), 2, "--stpo", "--help")
    assert_short_error(cli("rnu"), 2, "rnu", "run")


def test_debug_shows_the_traceback(tmp_path):
    proc = cli("--debug", "run", tmp_path / "nope.ssp")
    assert proc.returncode == 2 and "Traceback" in proc.stderr and len(error_lines(proc)) > 3


# ---- connected inputs and unknown names: CLI and API, strict and lenient

def test_set_connected_input_is_refused(lab_v, tmp_path):
    assert_short_error(cli("run", lab_v, "--set", "column.eta=0.5", "--out", tmp_path), 2,
                       "column.eta", "disturbances.y[3]", "overwrites", "--lenient")
    assert not (tmp_path / "results.csv").exists()


def test_set_connected_input_lenient_warns_and_runs(lab_v, tmp_path):
    proc = cli("run", lab_v, "--set", "column.eta=0.5", "--lenient", "--stop", "10min", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "warning:" in proc.stderr and "column.eta" in proc.stderr and "Traceback" not in proc.stderr
    assert "finished" in proc.stdout
    assert json.loads((tmp_path / "report.json").read_text())["status"] == "ok"


def test_api_connected_input(lab_v):
    out = ["column.xD", "disturbances.y[3]"]
    with pytest.raises(ParameterError, match=r"column\.eta.*disturbances\.y\[3\]"):
        simulate_ssp(lab_v, stop_time=600.0, parameters={"column.eta": 0.5}, output=out)
    with pytest.warns(IneffectiveParameterWarning, match=r"column\.eta"):
        lenient = simulate_ssp(lab_v, stop_time=600.0, parameters={"column.eta": 0.5}, output=out, lenient=True)
    plain = simulate_ssp(lab_v, stop_time=600.0, output=out)
    np.testing.assert_array_equal(lenient, plain)          # it could not act: the run is the plain one
    moved = simulate_ssp(lab_v, stop_time=600.0, parameters={"disturbances.nominal[3]": 0.5}, output=out)
    assert moved["disturbances.y[3]"][0] == pytest.approx(0.5)   # the fix the message points to acts


def test_api_unknown_names(lab_v):
    for key in ("column.nope", "nope.L"):
        with pytest.raises(ParameterError):
            simulate_ssp(lab_v, stop_time=600.0, parameters={key: 1.0}, output=["column.xD"])
        with pytest.warns(IneffectiveParameterWarning, match="ignored"):
            r = simulate_ssp(lab_v, stop_time=600.0, parameters={key: 1.0}, output=["column.xD"], lenient=True)
        assert r["time"][-1] == 600.0


# ---- numbers outside the range the FMU declares: refused before the run (the FMU would fail at
# its initialization with nothing recorded), or with --lenient warned about and dropped

def test_set_outside_the_declared_range(lab_v, tmp_path):
    assert_short_error(cli("run", lab_v, "--set", "column.integrator=9", "--out", tmp_path), 2,
                       "column.integrator", "outside [1, 4]", "--lenient")
    assert not (tmp_path / "results.csv").exists()


def test_api_outside_the_declared_range(lab_v):
    out = ["column.xD"]
    with pytest.raises(ParameterError, match=r"column\.dtInternal.*outside \[1e-06, 3600\]"):
        simulate_ssp(lab_v, stop_time=600.0, parameters={"column.dtInternal": -1.0}, output=out)
    with pytest.warns(IneffectiveParameterWarning, match="outside"):
        lenient = simulate_ssp(lab_v, stop_time=600.0, parameters={"column.dtInternal": -1.0}, output=out, lenient=True)
    np.testing.assert_array_equal(lenient, simulate_ssp(lab_v, stop_time=600.0, output=out))
    inside = simulate_ssp(lab_v, stop_time=600.0, parameters={"column.integrator": 4}, output=out)
    assert inside["time"][-1] == 600.0                     # the edges of the range are inside


def _with_bindings(sd, lab: list = (), hp: list = ()):
    lab_c, hp_c = sd.system.elements
    lab_c.parameter_bindings[0].parameter_set.parameters.extend(lab)
    if hp:
        hp_c.parameter_bindings.append(ParameterBinding(parameter_set=ParameterSet("hp-start", list(hp))))
    return sd


@pytest.mark.parametrize("case", ["unknown", "connected", "range"])
def test_ssp_bindings_that_cannot_act(case, lab_fmu_path, hp_fmu_path, tmp_path):   # noqa: F811
    if case == "unknown":
        sd, words = _with_bindings(column_system(), lab=[Parameter("nope", "Real", 1.0)]), ("nope",)
    elif case == "range":
        sd, words = (_with_bindings(column_system(), lab=[Parameter("dtInternal", "Real", 1e5, unit="s")]),
                     ("lab.dtInternal", "outside"))
    else:
        sd, words = (_with_bindings(column_system(), hp=[Parameter("z", "Real", 0.4, unit="mol/mol")]),
                     ("hp.z", "lab.xD", "overwrites"))
    path = save(sd, tmp_path / f"{case}.ssp", {"resources/LabColumn.fmu": lab_fmu_path,
                                               "resources/HighPurityColumn.fmu": hp_fmu_path})
    with pytest.raises(ParameterError):
        simulate_ssp(path, step_size=60.0, output=["lab.D"])
    with pytest.warns(IneffectiveParameterWarning):
        r = simulate_ssp(path, step_size=60.0, output=["lab.D"], lenient=True)
    assert r["time"][-1] == 600.0
    assert_short_error(cli("run", path, "--out", tmp_path / "strict"), 2, *words)
    proc = cli("run", path, "--lenient", "--out", tmp_path / "lenient")
    assert proc.returncode == 0 and "warning:" in proc.stderr and words[0] in proc.stderr, proc.stderr


# ---- the other verbs go through the same wrapper

@pytest.mark.parametrize("args,words", [
    (["identify", "pump"], ["motor", "chemostat"]),
    (["identify", "--seeds", "0"], ["--seeds", ">= 1", "got 0"]),
    (["identify", "chemostat", "--seeds", "3"], ["--seeds", "motor", "--seed"]),
    (["tune", "--controller", "XYZ"], ["PI_FF"]),
    (["calibrate", "hp"], ["lab"]),
    (["sweep", "--test", "9.9"], ["test"]),
    (["sweep", "--all", "--controller", "PI_FF"], ["--all", "--controller"]),
    (["build-gmc", "--onnx", "/nonexistent/net.onnx"], ["net.onnx"]),
    (["build-gmc", "--onnx", "fmus/models/LabColumn/inverse.onnx", "--column", "NoSuchColumn"], ["unknown column", "LabColumn"]),
    (["mismatch", "--column", "NoSuchColumn"], ["NoSuchColumn"]),
    (["fidelity", "--column", "NoSuchColumn"], ["unknown column", "LabColumn"]),
    (["tune", "--column", "NoSuchColumn"], ["unknown column", "LabColumn"]),
    (["stress", "--column", "NoSuchColumn"], ["unknown column", "LabColumn"]),
    (["stress", "--only", "60"], ["--only", "0..49"]),
    (["stress", "--only", "1,x"], ["--only", "run numbers"]),
    (["stress", "--runs", "5", "--only", "2,7"], ["--only", "0..4"]),
    (["stress", "--only", "x"], ["--only", "run numbers"]),
    (["build", "--only", "NoSuchFMU"], ["NoSuchFMU", "LabColumn"]),
])
def test_other_verbs(args, words):
    assert_short_error(cli(*args), 2, *words)


# ---- interruption

def _start_run(ssp: Path, out: Path) -> subprocess.Popen:
    # a background shell may have set SIGINT to "ignore" for its children: restore the default
    return subprocess.Popen([sys.executable, "-m", "neurocosim", "run", str(ssp), "--stop", "5000h",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=ENV, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _csv_rows(path: Path) -> int:
    try:
        with open(path) as f:
            return sum(1 for _ in f) - 1
    except FileNotFoundError:
        return -1


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_run_finishes_its_files(sig, lab_v, tmp_path):
    out = tmp_path / "run"
    proc = _start_run(lab_v, out)
    try:
        deadline = time.monotonic() + 120
        while _csv_rows(out / "results.csv") < 500 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + sig, (proc.returncode, stderr[-2000:])
    assert "interrupted" in stdout and signal.Signals(sig).name in stdout and "Traceback" not in stderr
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "interrupted" and report["signal"] == signal.Signals(sig).name
    npz = np.load(out / "results.npz")
    result = npz["result"]
    assert json.loads(str(npz["report"]))["status"] == "interrupted"
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    assert len(rows) - 1 == len(result) > 500
    assert float(rows[-1][0]) == result["time"][-1] == report["time"]
    assert 0 < report["time"] < 5000 * 3600.0                      # stopped early, at a recorded point
    np.testing.assert_array_equal(np.diff(result["time"]), 60.0)    # no gap, no lost block


@pytest.fixture
def sigint_default():
    """Python's own SIGINT handler for the test: a shell that starts the test run in the background has
    SIGINT ignored, and the master rightly leaves an ignored signal ignored (master/algorithm.py)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("loop", ["native", "python"])
def test_api_interruption_stops_at_the_next_point(loop, lab_v, tmp_path, sigint_default):
    """A SIGINT that arrives while the run goes (sent here from the progress callback) ends it after
    the current step (Python loop) or block (compiled loop), with the files finished."""
    from neurocosim.master import SimulationInterrupted

    sent = []

    def progress(t: float) -> None:
        if not sent and t >= 2 * 3600.0:
            sent.append(t)
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(SimulationInterrupted) as info:
        simulate_ssp(lab_v, stop_time=50 * 3600.0, output=["column.xD"], out_dir=tmp_path, progress=progress,
                     loop=loop)
    exc = info.value
    assert exc.signal == signal.SIGINT and exc.report["status"] == "interrupted"
    assert exc.report["time"] == exc.result["time"][-1] == sent[0]       # nothing stepped after the signal
    assert json.loads((tmp_path / "report.json").read_text())["time"] == sent[0]
    assert len(np.load(tmp_path / "results.npz")["result"]) == len(exc.result)


def test_api_interruption_only_in_the_main_thread_and_handlers_restored(lab_v):
    import threading

    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    simulate_ssp(lab_v, stop_time=600.0, output=["column.xD"])
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    results = []                  # off the main thread (dask workers) no handler can be installed
    worker = threading.Thread(target=lambda: results.append(simulate_ssp(lab_v, stop_time=600.0,
                                                                          output=["column.xD"])))
    worker.start()
    worker.join(120)
    assert len(results) == 1 and results[0]["time"][-1] == 600.0


# ---- the figure

def test_figure_groups_quantities_with_units(lab_v):
    from neurocosim.plotting import figure, quantity_groups

    report: dict = {}
    r = simulate_ssp(lab_v, stop_time=12 * 3600.0, report=report)
    fig = figure(r, title="LabColumn_openloop_V", report=report)
    try:
        axes = fig.axes
        labels = [ax.get_ylabel() for ax in axes]
        legends = {ax.get_ylabel(): [t.get_text() for t in ax.get_legend().get_texts()]
                   for ax in axes if ax.get_legend() is not None}
        assert "xD (mol/mol)" in labels and "xB (mol/mol)" in labels and "V (lbmol/h)" in labels
        assert legends["xD (mol/mol)"] == ["column.xD", "instruments.y[1] (measured)"]
        assert "F (lbmol/h)" in legends and any("disturbances.y[1]" in t for t in legends["F (lbmol/h)"])
        assert not any("hydraulicLimit" in ax.get_title(loc="left") for ax in axes)      # a constant Boolean
        assert fig._suptitle is not None and fig._suptitle.get_text() == "LabColumn_openloop_V"
        # the V step of the schedule (S1 §4.4 open-loop test) is marked in every panel
        steps = sorted({round(line.get_xdata()[0], 6) for line in axes[0].lines if len(line.get_xdata()) == 2
                        and line.get_xdata()[0] == line.get_xdata()[1]})
        changes = {round(float(t) / 3600.0, 6) for n in r.dtype.names if n.startswith("schedule.")
                   for t in r["time"][1:][np.diff(r[n]) != 0]}
        assert changes and steps == sorted(changes)
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)
    full = figure(r, report=report, all_channels=True)
    try:
        assert any("hydraulicLimit" in ax.get_title(loc="left") for ax in full.axes)
    finally:
        plt.close(full)
    # the grouping rule on its own: a connection, a block channel, a setpoint input
    groups = quantity_groups(["p.x", "m.y[1]", "s.y[1]", "p.q"],
                             [("p.x", "m.u[1]"), ("m.y[1]", "c.x"), ("s.y[1]", "c.x_sp")])
    assert groups == [["p.x", "m.y[1]", "s.y[1]"], ["p.q"]]


# ---- the default communication step comes from the FMUs
@pytest.mark.parametrize("name,step", [("Motor_R1_NARX", 0.025), ("LabColumn_openloop_V", 60.0)])
def test_default_step_is_the_smallest_one_the_fmus_declare(name, step, built_fmus, tmp_path):
    """A motor SSP run without --step steps at the drive's 25 ms (not the columns' 60 s)."""
    assert not built_fmus, built_fmus
    path = pack_committed(name, tmp_path)
    result = simulate_ssp(path, stop_time=40 * step)
    assert np.allclose(np.diff(result["time"]), step)
    proc = cli("run", path, "--stop", f"{20 * step}s", "--out", tmp_path / "run")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert len(json.loads((tmp_path / "run" / "report.json").read_text())) > 0
    with open(tmp_path / "run" / "results.csv") as f:
        rows = list(csv.reader(f))
    assert len(rows) == 1 + 21
