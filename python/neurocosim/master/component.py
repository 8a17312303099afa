"""One FMU instance under the master: fmpy's low-level FMI 2/3 slave with the importer's
callbacks, per-instance log capture, preallocated value arrays for the connections, and every
call's status turned into a `ComponentError` that names component, function, status and time."""
from __future__ import annotations

import ctypes
import shutil
from time import perf_counter
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from fmpy import extract, fmi2, fmi3, read_model_description
from fmpy.fmi1 import FMICallException

# the importer's callbacks live in a light module (the checker's child processes import them too)
from ..fmi_callbacks import STATUS, LogRecord, _calloc, _free, fmi2_callbacks, fmi3_logger  # noqa: F401

REAL_TYPES = ("Real", "Float64")
INT_TYPES = ("Integer", "Int32")


class ComponentError(RuntimeError):
    """An FMI call of a component returned Error/Fatal (or Discard where that ends the run)."""

    def __init__(self, component: str, function: str, status: int, time: float, log: Sequence[LogRecord]):
        self.component, self.function, self.status, self.time = component, function, status, time
        self.log = list(log)
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        tail = "\n".join(f"    {r}" for r in self.log[-5:])
        super().__init__(f"component {component!r}: {function} returned {label} at t = {time:g} s"
                         + (f"\n  last messages:\n{tail}" if tail else ""))


@dataclass
class Port:
    """A group of variables of one type read or written together with one FMI call."""

    names: List[str]
    kind: str                       # 'real', 'int' or 'bool'
    vrs: object                     # ctypes array of value references
    values: object                  # ctypes array of values
    get: object = None              # the library's get and set functions for this type
    set: object = None
    args: tuple = ()                # (instance, vrs, n, values[, n]) for both


class Component:
    def __init__(self, name: str, fmu_path: Path | str, unzip_root: Optional[Path] = None) -> None:
        self.name = name
        self.path = Path(fmu_path)
        if not self.path.exists():
            raise FileNotFoundError(f"component {name!r}: FMU {self.path} not found")
        self.md = read_model_description(str(self.path))
        if self.md.coSimulation is None:
            raise ValueError(f"component {name!r}: {self.path.name} has no co-simulation interface")
        self.version = int(self.md.fmiVersion[0])
        self.variables = {v.name: v for v in self.md.modelVariables}
        self._own_dir = unzip_root is None
        self.unzip_dir = extract(str(self.path), tempfile.mkdtemp(prefix=f"ncs_{name}_", dir=unzip_root))
        kwargs = dict(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                      modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.slave = fmi2.FMU2Slave(**kwargs) if self.version == 2 else fmi3.FMU3Slave(**kwargs)
        self.log: List[LogRecord] = []
        self.time = 0.0
        self._keep: list = []
        self._instantiated = False
        self._terminated = False
        self.step_seconds = 0.0        # wall time spent inside doStep (the master's overhead is the rest)
        self._unbound: List[Port] = []   # ports made before instantiation, bound to the instance then
        # doStep arguments after the step size: noSetFMUStatePriorToCurrentPoint (+ FMI 3 out-flags)
        self._step_tail = (fmi2.fmi2True,) if self.version == 2 else (fmi3.fmi3True,) + tuple(
            ctypes.byref(x) for x in (fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Float64()))

    def _call(self, function: str, fn, *args) -> int:
        try:
            status = fn(*args)
        except FMICallException as exc:
            status = int(exc.status)
        status = 0 if status is None else int(status)
        if status > 1:
            raise ComponentError(self.name, function, status, self.time, self.log)
        return status

    # ---- life cycle
    def instantiate(self, logging_on: bool = False) -> None:
        if self.version == 2:
            cb = fmi2_callbacks(self.log)
            self._keep.append(cb)
            self._guard("fmi2Instantiate", lambda: self.slave.instantiate(callbacks=cb, loggingOn=logging_on))
        else:
            logger = fmi3_logger(self.log)
            self._keep.append(logger)
            self._guard("fmi3InstantiateCoSimulation",
                        lambda: self.slave.instantiate(loggingOn=logging_on, logMessage=logger))
        self._instantiated = True
        self._raw_step = getattr(self.slave.dll, f"fmi{self.version}DoStep")
        for port in self._unbound:
            self._bind(port)
        self._unbound.clear()

    def _guard(self, function: str, action) -> None:
        try:
            action()
        except Exception as exc:  # fmpy raises plain Exception when instantiate returns NULL
            raise ComponentError(self.name, function, 3, self.time, self.log) from exc

    def enter_initialization(self, start_time: float, stop_time: Optional[float]) -> None:
        self.time = start_time
        s = self.slave
        if self.version == 2:
            self._call("fmi2SetupExperiment", s.fmi2SetupExperiment, s.component, fmi2.fmi2False, 0.0,
                       start_time, fmi2.fmi2True if stop_time is not None else fmi2.fmi2False,
                       stop_time or 0.0)
            self._call("fmi2EnterInitializationMode", s.fmi2EnterInitializationMode, s.component)
        else:
            self._call("fmi3EnterInitializationMode", s.fmi3EnterInitializationMode, s.component,
                       fmi3.fmi3False, 0.0, start_time,
                       fmi3.fmi3True if stop_time is not None else fmi3.fmi3False, stop_time or 0.0)

    def exit_initialization(self) -> None:
        s = self.slave
        f = s.fmi2ExitInitializationMode if self.version == 2 else s.fmi3ExitInitializationMode
        self._call(f"fmi{self.version}ExitInitializationMode", f, self.slave.component)

    def do_step(self, h: float) -> None:
        started = perf_counter()
        status = self._raw_step(self.slave.component, self.time, h, *self._step_tail)
        self.step_seconds += perf_counter() - started
        if status > 1:
            raise ComponentError(self.name, f"fmi{self.version}DoStep", status, self.time, self.log)
        self.time += h

    def close(self) -> None:
        """Terminate (if it got that far) and free; never raises."""
        try:
            if self._instantiated and not self._terminated:
                self._terminated = True
                f = self.slave.fmi2Terminate if self.version == 2 else self.slave.fmi3Terminate
                try:
                    f(self.slave.component)
                except FMICallException:
                    pass
            if self._instantiated:
                self.slave.freeInstance()
                self._instantiated = False
        finally:
            if self._own_dir:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)

    # ---- values
    def variable(self, name: str):
        var = self.variables.get(name)
        if var is None:
            raise KeyError(f"component {self.name!r} ({self.path.name}) has no variable {name!r}")
        return var

    def port(self, names: Sequence[str], kind: str) -> Port:
        """A preallocated group of variables of one kind: 'real', 'int' or 'bool'."""
        vrs = [self.variable(n).valueReference for n in names]
        vr_t = fmi2.fmi2ValueReference if self.version == 2 else fmi3.fmi3ValueReference
        value_t = {"real": ctypes.c_double, "int": ctypes.c_int32,
                   "bool": ctypes.c_int if self.version == 2 else ctypes.c_bool}[kind]
        port = Port(list(names), kind, (vr_t * len(vrs))(*vrs), (value_t * len(vrs))())
        if self._instantiated:
            self._bind(port)
        else:
            self._unbound.append(port)
        return port

    def _bind(self, port: Port) -> None:
        n = len(port.names)
        port.get = getattr(self.slave.dll, self.accessor(port.kind, True))
        port.set = getattr(self.slave.dll, self.accessor(port.kind, False))
        port.args = (self.slave.component, port.vrs, n, port.values) + ((n,) if self.version == 3 else ())

    def accessor(self, kind: str, get: bool) -> str:
        names = ({"real": "Real", "int": "Integer", "bool": "Boolean"} if self.version == 2
                 else {"real": "Float64", "int": "Int32", "bool": "Boolean"})
        return f"fmi{self.version}{'Get' if get else 'Set'}{names[kind]}"

    # get/set call the library functions themselves (fmpy's Python wrapper costs more than the
    # FMU call); the status is checked here
    def read(self, port: Port) -> None:
        status = port.get(*port.args)
        if status > 1:
            raise ComponentError(self.name, self.accessor(port.kind, True), status, self.time, self.log)

    def write(self, port: Port) -> None:
        status = port.set(*port.args)
        if status > 1:
            raise ComponentError(self.name, self.accessor(port.kind, False), status, self.time, self.log)

    def kind_of(self, name: str) -> str:
        t = self.variable(name).type
        if t in REAL_TYPES:
            return "real"
        if t in INT_TYPES:
            return "int"
        if t == "Boolean":
            return "bool"
        raise TypeError(f"component {self.name!r}: variable {name!r} has type {t}, not supported by the master")

    def set_values(self, values: Mapping[str, object]) -> None:
        groups: Dict[str, List[Tuple[str, object]]] = {}
        for name, value in values.items():
            groups.setdefault(self.kind_of(name), []).append((name, value))
        for kind, items in groups.items():
            port = self.port([n for n, _ in items], kind)
            for k, (_, v) in enumerate(items):
                port.values[k] = float(v) if kind == "real" else int(v) if kind == "int" else bool(v)
            self.write(port)
