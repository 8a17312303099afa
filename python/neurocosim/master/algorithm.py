"""The co-simulation master: instantiate, initialise with the connections resolved along the
signal graph, step (Gauss–Seidel by default, Jacobi as an option; multi-rate), record."""
from __future__ import annotations

import signal
import threading
import time as wallclock
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..errors import InputError
from .component import Component, ComponentError, Port
from .native import NativeLoop, NativeLoopUnavailable, failed_function
from .graph import Ordering, gauss_seidel_order
from .recorder import Recorder
from .system import ConnectionSpec, SystemSpec


class SimulationError(RuntimeError):
    """The run stopped early; `result` holds everything recorded until then, `report` the why."""

    def __init__(self, message: str, result: np.ndarray, report: dict) -> None:
        super().__init__(message)
        self.result, self.report = result, report


class SimulationInterrupted(SimulationError):
    """SIGINT or SIGTERM during the run: the recorder finished the CSV, npz and report (status
    "interrupted", `time` the last communication point reached); `signal` is the signal's number."""

    def __init__(self, message: str, result: np.ndarray, report: dict, signum: int) -> None:
        super().__init__(message, result, report)
        self.signal = signum


@contextmanager
def _stop_requests():
    """While the run goes, SIGINT and SIGTERM only set a flag (a dict, "signal": number) that the
    step loops check between steps (Python) or blocks (compiled), so the files are finished
    cleanly. A second signal interrupts at once. Signals the process ignores stay ignored; off
    the main thread (dask workers) nothing is installed."""
    flag: Dict[str, int] = {}
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def request(signum, frame) -> None:
        if "signal" in flag:
            raise KeyboardInterrupt
        flag["signal"] = signum

    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            previous[sig] = signal.signal(sig, request)
    try:
        yield flag
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@dataclass
class Link:
    """Inputs of one destination fed by one source component, copied from the source's output
    buffer: dst.values[k] = factor·src.values[i] + offset."""

    src_values: object             # the source's buffered values (ctypes array of its watch port)
    src_index: List[int]
    dst_index: List[int]
    factor: List[float]
    offset: List[float]
    real: bool


@dataclass
class Inbox:
    dst_port: Port
    links: List[Link] = field(default_factory=list)


class Watch:
    """What the master reads of one component after each of its steps: every variable that feeds
    a connection or is recorded, one get call per type. Consumers copy from these buffers, so a
    component's outputs are read once per step however many inputs they feed."""

    def __init__(self, comp: Component) -> None:
        self.comp = comp
        self.names: Dict[str, List[str]] = {}
        self.ports: List[Port] = []
        self.index: Dict[str, Tuple[Port, int]] = {}

    def add(self, var: str) -> None:
        kind = self.comp.kind_of(var)
        names = self.names.setdefault(kind, [])
        if var not in names:
            names.append(var)

    def build(self) -> None:
        for kind, names in self.names.items():
            port = self.comp.port(names, kind)
            self.ports.append(port)
            for k, var in enumerate(names):
                self.index[var] = (port, k)

    def refresh(self) -> None:
        for port in self.ports:
            self.comp.read(port)


def _signal_info(comp: Component, var: str) -> dict:
    """Unit (the variable's, else its declared type's), type and FMU of a recorded variable, for
    reports and figures."""
    v = comp.variable(var)
    unit = getattr(v, "unit", None) or getattr(getattr(v, "declaredType", None), "unit", None)
    return {"unit": unit, "type": v.type, "fmu": comp.md.coSimulation.modelIdentifier,
            "description": v.description}


def _check_connection(comps: Mapping[str, Component], con: ConnectionSpec) -> str:
    for comp_name in (con.src_component, con.dst_component):
        if comp_name not in comps:
            raise ValueError(f"connection {con.label}: no component {comp_name!r}")
    src, dst = comps[con.src_component], comps[con.dst_component]
    sv, dv = src.variable(con.src_variable), dst.variable(con.dst_variable)
    if sv.causality not in ("output", "calculatedParameter", "local"):
        raise ValueError(f"connection {con.label}: {con.src_variable!r} is a {sv.causality}, not an output")
    if dv.causality != "input":
        raise ValueError(f"connection {con.label}: {con.dst_variable!r} is a {dv.causality}, not an input")
    kind = src.kind_of(con.src_variable)
    if dst.kind_of(con.dst_variable) != kind:
        raise ValueError(f"connection {con.label}: type {sv.type} -> {dv.type}")
    if kind != "real" and (con.factor != 1.0 or con.offset != 0.0):
        raise ValueError(f"connection {con.label}: a linear transformation needs Real variables")
    return kind


def _inboxes(comps: Mapping[str, Component], watches: Mapping[str, Watch],
             connections: Sequence[ConnectionSpec]) -> Dict[str, List[Inbox]]:
    """Per destination component and type: the input port and where its values come from.
    The sources' watches must be built."""
    grouped: Dict[Tuple[str, str], List[ConnectionSpec]] = {}
    for con in connections:
        grouped.setdefault((con.dst_component, comps[con.dst_component].kind_of(con.dst_variable)), []).append(con)
    boxes: Dict[str, List[Inbox]] = {}
    for (dst_name, kind), cons in grouped.items():
        box = Inbox(comps[dst_name].port([c.dst_variable for c in cons], kind))
        by_src: Dict[str, List[Tuple[int, ConnectionSpec]]] = {}
        for k, c in enumerate(cons):
            by_src.setdefault(c.src_component, []).append((k, c))
        for src_name, items in by_src.items():
            index = [watches[src_name].index[c.src_variable] for _, c in items]
            box.links.append(Link(index[0][0].values, [i for _, i in index], [k for k, _ in items],
                                  [c.factor for _, c in items], [c.offset for _, c in items], kind == "real"))
        boxes.setdefault(dst_name, []).append(box)
    return boxes


class StepPlan:
    """Everything one component does at one of its communication points, flattened for the hot
    loop: copy its inputs out of the sources' buffers (Real: factor·value + offset; Integer and
    Boolean: as they are), write them, step, read its watched variables back into its buffer."""

    def __init__(self, comp: Component, boxes: Sequence[Inbox], watch: Watch, every: int, h: float) -> None:
        self.comp, self.every, self.h = comp, every, h
        self.copies, self.plain_copies, self.plain_kind = [], [], []
        for box in boxes:
            for link in box.links:
                for i, k, f, o in zip(link.src_index, link.dst_index, link.factor, link.offset):
                    if link.real:
                        self.copies.append((box.dst_port.values, k, link.src_values, i, f, o))
                    else:
                        self.plain_copies.append((box.dst_port.values, k, link.src_values, i))
                        self.plain_kind.append(box.dst_port.kind)
        self.writes = [box.dst_port for box in boxes]
        self.reads = list(watch.ports)
        self.step_fn, self.handle, self.step_tail = comp._raw_step, comp.slave.component, comp._step_tail

    def feed(self) -> None:
        for dst, k, src, i, f, o in self.copies:
            dst[k] = src[i] * f + o
        for dst, k, src, i in self.plain_copies:
            dst[k] = src[i]
        for port in self.writes:
            self.comp.write(port)

    def refresh(self) -> None:
        for port in self.reads:
            self.comp.read(port)


def _python_loop(plans: Sequence[StepPlan], n_steps: int, algorithm: str, start: float, step_size: float,
                 sample: Callable[[float], None], progress: Optional[Callable[[float], None]],
                 stop: Mapping[str, int]) -> None:
    """The communication steps in Python: the reference for stepper.c, used where no C compiler is."""
    for k in range(n_steps):
        if stop:
            return
        if algorithm == "jacobi":
            due = [p for p in plans if k % p.every == 0]
            for p in due:             # every input from the buffers of time t, then the steps
                p.feed()
            for p in due:
                p.comp.do_step(p.h)
            for p in due:
                p.refresh()
        else:
            for p in plans:           # upstream first, each right after its step
                if k % p.every == 0:
                    p.feed()
                    p.comp.do_step(p.h)
                    p.refresh()
        t = start + (k + 1) * step_size
        sample(t)
        if progress:
            progress(t)


def simulate_system(system: SystemSpec, stop_time: Optional[float] = None, step_size: float = 60.0,
                    output: Optional[Sequence[str]] = None,
                    start_values: Optional[Mapping[str, Mapping[str, object]]] = None,
                    algorithm: str = "gauss-seidel", out_dir: Optional[Path] = None,
                    progress: Optional[Callable[[float], None]] = None,
                    report: Optional[dict] = None, loop: str = "native",
                    block_steps: int = 1000) -> np.ndarray:
    """Run `system` from its start time to `stop_time` (s) with communication step `step_size`
    (s; the run must be a whole number of steps, else `InputError` before anything is loaded); record `output` ("component.variable"; default: every output of every component; a name given
    twice is recorded once) at every communication point. Returns a numpy structured array (field "time" and one per
    output). A failing component raises SimulationError carrying the partial result.

    Gauss–Seidel (default): components step in signal order, each with the inputs its upstream
    components produced at the *end* of the same step (a schedule's change at t acts on the step
    that ends at t). Jacobi: every component steps with the values of the step's start, as
    libcosim and Ecos do (identical trajectories). Components whose `step_size` is m master steps
    step every m-th point and hold their outputs in between.

    `loop`: "native" (default) runs the communication steps in the compiled loop of stepper.c,
    at most `block_steps` points per call, fewer when a block would take longer than about
    0.2 s (progress is reported, and SIGINT/SIGTERM are looked at, after each block); "python" runs the
    same plans in Python (the reference; also the fallback, with a warning, where no C compiler
    is). Both make the same FMI calls in the same order and give identical results.

    `report`, if given, is filled with the run report (order, loops, status, wall time, and the
    seconds each component spent inside doStep).

    SIGINT or SIGTERM during the run ends it at the next communication point (compiled loop: the
    next block) with the CSV, npz and report finished (status "interrupted", `time` the last
    point reached) and raises `SimulationInterrupted` with the partial result."""
    if algorithm not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"algorithm must be 'gauss-seidel' or 'jacobi', not {algorithm!r}")
    stop = stop_time if stop_time is not None else system.stop_time
    if stop is None or not stop > system.start_time:
        raise ValueError("stop_time must be given and later than the start time")
    if loop not in ("native", "python"):
        raise ValueError(f"loop must be 'native' or 'python', not {loop!r}")
    if not step_size > 0:
        raise ValueError("step_size must be positive")
    n_steps = int(round((stop - system.start_time) / step_size))
    if abs(system.start_time + n_steps * step_size - stop) > 1e-9 * max(1.0, abs(stop)):
        # every step has the same length; one past the stop time is refused by FMUs that were told it
        lo = system.start_time + int((stop - system.start_time) // step_size) * step_size
        raise InputError(f"the stop time {stop:g} s is not a whole number of {step_size:g}-s communication steps "
                         f"from {system.start_time:g} s (they reach {lo:g} s and {lo + step_size:g} s)",
                         "give a stop time that is a multiple of the step, or a step that divides it")
    if output is not None:
        output = list(dict.fromkeys(output))        # one field per name (numpy refuses a repeated field)
    report = {} if report is None else report
    report.update({"system": system.name, "algorithm": algorithm, "step_size": step_size,
                   "start_time": system.start_time, "stop_time": stop, "status": "running"})
    with _stop_requests() as stop_request:
        return _simulate(system, stop, step_size, output, start_values, algorithm, out_dir, progress, report,
                         loop, block_steps, n_steps, stop_request)


def _simulate(system, stop, step_size, output, start_values, algorithm, out_dir, progress, report, loop,
              block_steps, n_steps, stop_request) -> np.ndarray:
    comps: Dict[str, Component] = {}
    recorder: Optional[Recorder] = None
    t = system.start_time
    try:
        for spec in system.components:
            if spec.name in comps:
                raise ValueError(f"duplicate component name {spec.name!r}")
            comps[spec.name] = Component(spec.name, spec.fmu)
        ordering: Ordering = gauss_seidel_order([c.name for c in system.components], system.connections)
        report["order"] = ordering.order
        report["loops"] = ordering.loops
        report["delayed_connections"] = [c.label for c in ordering.delayed]
        every = {}
        for spec in system.components:
            h = spec.step_size or step_size
            m = int(round(h / step_size))
            if m < 1 or abs(m * step_size - h) > 1e-9 * h:
                raise ValueError(f"component {spec.name!r}: step {h} s is not a multiple of the master step {step_size} s")
            every[spec.name] = m
        targets = set()
        for con in system.connections:
            _check_connection(comps, con)
            key = (con.dst_component, con.dst_variable)
            if key in targets:
                raise ValueError(f"input {con.dst_component}.{con.dst_variable} is connected twice")
            targets.add(key)
        names = list(output) if output else [f"{c.name}.{v.name}" for c in comps.values()
                                             for v in c.md.modelVariables if v.causality == "output"]
        watches = {name: Watch(comp) for name, comp in comps.items()}
        for con in system.connections:
            watches[con.src_component].add(con.src_variable)
        recorded = [system.split(full) for full in names]
        report["signals"] = {full: _signal_info(comps[c], v) for full, (c, v) in zip(names, recorded)}
        report["connections"] = [[f"{c.src_component}.{c.src_variable}", f"{c.dst_component}.{c.dst_variable}"]
                                 for c in system.connections]
        report["units"] = {f"{c}.{v}": _signal_info(comps[c], v)["unit"] for con in system.connections
                           for c, v in ((con.src_component, con.src_variable), (con.dst_component, con.dst_variable))}
        for comp_name, var in recorded:
            watches[comp_name].add(var)
        for w in watches.values():
            w.build()
        boxes = _inboxes(comps, watches, system.connections)
        probes = [watches[c].index[v] for c, v in recorded]
        recorder = Recorder(names, out_dir)

        probe_values = [(port.values, k) for port, k in probes]

        def sample(now: float) -> None:
            recorder.record(now, [values[k] for values, k in probe_values])

        # -- instantiate, start values, initialization with connections resolved upstream first
        for comp in comps.values():
            comp.instantiate()
        for spec in system.components:
            values = {**spec.start_values, **((start_values or {}).get(spec.name, {}))}
            if values:
                comps[spec.name].set_values(values)
        plans = {name: StepPlan(comps[name], boxes.get(name, []), watches[name], every[name],
                                every[name] * step_size) for name in ordering.order}
        for name in ordering.order:
            comps[name].enter_initialization(system.start_time, stop)
        for w in watches.values():              # start values, for connections that point backwards
            w.refresh()
        for name in ordering.order:             # upstream first: each sees its inputs' initial values
            plans[name].feed()
            watches[name].refresh()
        for name in ordering.order:
            comps[name].exit_initialization()
        for w in watches.values():
            w.refresh()
        sample(t)

        # -- communication steps
        start = system.start_time
        plans = [plans[name] for name in ordering.order]
        report["loop"] = loop
        native = None
        if loop == "native":
            try:
                native = NativeLoop(plans, [(port.values, k, port.kind, comps[c].version)
                                            for (port, k), (c, _) in zip(probes, recorded)],
                                    algorithm == "jacobi")
            except NativeLoopUnavailable as exc:
                warnings.warn(f"{exc}; stepping with the Python loop")
                report["loop"] = "python"
        started = wallclock.perf_counter()
        if native is not None:
            block, k0 = max(1, min(n_steps, block_steps, 50)), 0
            while k0 < n_steps and not stop_request:
                tic = wallclock.perf_counter()
                rows, failure = native.run(k0, min(block, n_steps - k0), start, step_size)
                recorder.record_rows(rows)
                k0 += len(rows)
                if failure is not None:
                    plan = plans[failure.plan]
                    raise ComponentError(plan.comp.name, failed_function(plan, failure), failure.status,
                                         plan.comp.time, plan.comp.log)
                if progress:
                    progress(start + k0 * step_size)
                per_step = (wallclock.perf_counter() - tic) / max(len(rows), 1)
                block = max(1, min(block_steps, int(0.2 / per_step) if per_step > 0 else block_steps))
        else:
            _python_loop(plans, n_steps, algorithm, start, step_size, sample, progress, stop_request)
        if stop_request:
            last = float(recorder.rows[-1][0]) if recorder.rows else system.start_time
            name = signal.Signals(stop_request["signal"]).name
            report.update(status="interrupted", signal=name, time=last,
                          wall_time_s=wallclock.perf_counter() - started,
                          do_step_s={name: comp.step_seconds for name, comp in comps.items()})
            partial = recorder.close(report)
            raise SimulationInterrupted(f"interrupted by {name} at t = {last:g} s", partial, report,
                                        stop_request["signal"])
        report["status"] = "ok"
        report["time"] = float(recorder.rows[-1][0]) if recorder.rows else system.start_time
        report["wall_time_s"] = wallclock.perf_counter() - started
        report["do_step_s"] = {name: comp.step_seconds for name, comp in comps.items()}
        return recorder.close(report)
    except ComponentError as exc:
        report.update(status="failed", failed_component=exc.component, function=exc.function,
                      fmi_status=exc.status, time=exc.time, messages=[str(r) for r in exc.log[-20:]])
        partial = recorder.close(report) if recorder else np.zeros(0)
        raise SimulationError(str(exc), partial, report) from exc
    except KeyboardInterrupt:                   # a second signal, or one outside the step loop
        if recorder:
            report.update(status="interrupted", time=float(recorder.rows[-1][0]) if recorder.rows else t)
            recorder.close(report)
        raise
    finally:
        if recorder and recorder._csv_file:
            recorder.close(report)
        for comp in comps.values():
            comp.close()
