"""One FMI 2.0 / 3.0 co-simulation instance that returns the status of every call instead of
raising, and captures the FMU's log messages per instance.

Used by the checker's case children (many short-lived instances over one loaded library) and by
the project's compliance tests (tests/conftest.py `Plant`). Values are set and read by variable
name; FMI 2 / FMI 3 naming differences are hidden. The calls go to fmpy's low-level functions
with this instance's pointer, so several instances can share one loaded library (`library=`).
"""
from __future__ import annotations

import ctypes
import math
import pathlib
from collections import deque
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from fmpy import fmi2, fmi3
from fmpy.fmi1 import FMICallException

from ..fmi_callbacks import STATUS, LogRecord, fmi2_callbacks, fmi3_logger

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
REAL_TYPES = ("Real", "Float64", "Float32")
INT_TYPES = ("Integer", "Int32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64", "UInt64",
             "Enumeration")

# type -> (ctype, function suffix) of the get/set functions
FMI2_TYPES = {"Real": (fmi2.fmi2Real, "Real"), "Integer": (fmi2.fmi2Integer, "Integer"),
              "Enumeration": (fmi2.fmi2Integer, "Integer"), "Boolean": (fmi2.fmi2Boolean, "Boolean")}
FMI3_TYPES = {"Float64": (fmi3.fmi3Float64, "Float64"), "Float32": (fmi3.fmi3Float32, "Float32"),
              "Int8": (fmi3.fmi3Int8, "Int8"), "UInt8": (fmi3.fmi3UInt8, "UInt8"),
              "Int16": (fmi3.fmi3Int16, "Int16"), "UInt16": (fmi3.fmi3UInt16, "UInt16"),
              "Int32": (fmi3.fmi3Int32, "Int32"), "UInt32": (fmi3.fmi3UInt32, "UInt32"),
              "Int64": (fmi3.fmi3Int64, "Int64"), "UInt64": (fmi3.fmi3UInt64, "UInt64"),
              "Enumeration": (fmi3.fmi3Int64, "Int64"), "Boolean": (fmi3.fmi3Boolean, "Boolean")}


def status_label(status: int) -> str:
    return STATUS[status] if 0 <= status < len(STATUS) else f"illegal status {status}"


def status_of(fn, *args) -> int:
    """The FMI status of a call through fmpy (which raises FMICallException above Warning)."""
    try:
        res = fn(*args)
    except FMICallException as exc:
        return int(exc.status)
    return int(res) if res is not None else OK


class MissingFunction(RuntimeError):
    """The FMU's binary does not export an FMI function a case calls."""


class _Missing:
    """Stands for a function the binary does not export (fmpy's loader wants every one)."""

    def __init__(self, name: str):
        self.name = name

    def __call__(self, *args):
        raise MissingFunction(f"{self.name} is not exported by the binary")


class _TolerantLibrary:
    def __init__(self, dll):
        self._dll = dll

    def __getattr__(self, name: str):
        try:
            return getattr(self._dll, name)
        except AttributeError:
            return _Missing(name)


def _tolerant(cls):
    class Tolerant(cls):
        """fmpy's slave that loads a binary lacking some functions (model exchange ones, say)."""

        def _loadFunctions(self) -> None:
            dll, self.dll = self.dll, _TolerantLibrary(self.dll)
            try:
                super()._loadFunctions()
            finally:
                self.dll = dll
    Tolerant.__name__ = cls.__name__          # fmpy picks the function prefix from the class name
    return Tolerant


_SLAVES = {2: _tolerant(fmi2.FMU2Slave), 3: _tolerant(fmi3.FMU3Slave)}


def load_library(md, unzipdir) -> "fmi2.FMU2Slave | fmi3.FMU3Slave":
    """The FMU's shared library with fmpy's function table (raises when it cannot be loaded);
    functions the binary lacks raise MissingFunction when called."""
    kwargs = dict(guid=md.guid, unzipDirectory=str(unzipdir),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="library")
    return _SLAVES[int(md.fmiVersion[0])](**kwargs)


class InstantiationError(RuntimeError):
    """fmi2Instantiate / fmi3InstantiateCoSimulation returned NULL."""


class Instance:
    """One instance; every method returns the FMI status (0 OK ... 4 Fatal) unless it returns values."""

    def __init__(self, md, unzipdir, instance_name: str = "instance", logging_on: bool = True,
                 library=None, max_logs: Optional[int] = None, formatted_logs: bool = True):
        self.md = md
        self.version = int(md.fmiVersion[0])
        self.unzipdir = pathlib.Path(unzipdir)
        self.instance_name = instance_name
        self.logging_on = logging_on
        self.variables = {v.name: v for v in md.modelVariables}
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.logs: deque = deque(maxlen=max_logs)       # bounded in long runs of chatty FMUs
        self._formatted = formatted_logs
        self._own_library = library is None
        self.slave = load_library(md, unzipdir) if library is None else library
        self.component = None
        self.freed = False
        self.time = 0.0
        self._keep: list = []                           # ctypes objects that must outlive the instance

    # ---- logging
    def messages(self, min_status: int = OK) -> List[str]:
        return [r.message for r in self.logs if r.status >= min_status]

    def clear_logs(self) -> None:
        self.logs.clear()

    def log_text(self, last: int = 20) -> str:
        return "\n".join(str(r) for r in list(self.logs)[-last:])

    # ---- life cycle
    def instantiate(self, guid: Optional[str] = None, model_exchange: bool = False,
                    event_mode_used: bool = False) -> "Instance":
        """Raises InstantiationError when the FMU returns NULL (wrong GUID, interface type...)."""
        guid = (self.md.guid if guid is None else guid).encode("utf-8")
        name = self.instance_name.encode("utf-8")
        if self.version == 2:
            cb = fmi2_callbacks(self.logs, formatted=self._formatted)
            self._keep.append(cb)
            uri = (self.unzipdir / "resources").as_uri().encode("utf-8")
            kind = fmi2.fmi2ModelExchange if model_exchange else fmi2.fmi2CoSimulation
            c = self.slave.fmi2Instantiate(name, kind, guid, uri, ctypes.byref(cb), fmi2.fmi2False,
                                           fmi2.fmi2True if self.logging_on else fmi2.fmi2False)
        else:
            logger = fmi3.fmi3LogMessageCallback(fmi3_logger(self.logs))
            update = fmi3.fmi3IntermediateUpdateCallback()
            required = (fmi3.fmi3ValueReference * 0)()
            self._keep += [logger, update, required]
            path = (str(self.unzipdir / "resources") + "/").encode("utf-8")
            c = self.slave.fmi3InstantiateCoSimulation(
                name, guid, path, fmi3.fmi3False, fmi3.fmi3Boolean(self.logging_on),
                fmi3.fmi3Boolean(event_mode_used), fmi3.fmi3False, required, 0,
                fmi3.fmi3InstanceEnvironment(), logger, update)
        if not c:
            raise InstantiationError(f"fmi{self.version}Instantiate returned NULL")
        self.component = c
        self.freed = False
        self.time = 0.0
        return self

    def setup_experiment(self, start_time: float = 0.0, stop_time: Optional[float] = None) -> int:
        """FMI 2 only."""
        return status_of(self.slave.fmi2SetupExperiment, self.component, fmi2.fmi2False, 0.0, start_time,
                         fmi2.fmi2True if stop_time is not None else fmi2.fmi2False,
                         0.0 if stop_time is None else stop_time)

    def enter_initialization(self, start_time: float = 0.0, stop_time: Optional[float] = None) -> int:
        """FMI 2: fmi2SetupExperiment + fmi2EnterInitializationMode; FMI 3: fmi3EnterInitializationMode."""
        self.time = start_time
        if self.version == 2:
            s = self.setup_experiment(start_time, stop_time)
            if s > WARNING:
                return s
        return self.enter_initialization_mode(start_time, stop_time)

    def enter_initialization_mode(self, start_time: float = 0.0, stop_time: Optional[float] = None) -> int:
        """Only fmi2EnterInitializationMode / fmi3EnterInitializationMode."""
        if self.version == 2:
            return status_of(self.slave.fmi2EnterInitializationMode, self.component)
        return status_of(self.slave.fmi3EnterInitializationMode, self.component, fmi3.fmi3False, 0.0,
                         start_time, fmi3.fmi3Boolean(stop_time is not None),
                         0.0 if stop_time is None else stop_time)

    def exit_initialization(self) -> int:
        return status_of(getattr(self.slave, f"fmi{self.version}ExitInitializationMode"), self.component)

    def initialize_with(self, values: Optional[Mapping[str, object]] = None, start_time: float = 0.0,
                   stop_time: Optional[float] = None) -> int:
        """(after instantiate or reset) set values, enter and exit initialization; the worst status,
        stopping at the first call above Warning."""
        worst = OK
        for step in (lambda: self.set(values or {}),
                     lambda: self.enter_initialization(start_time, stop_time), self.exit_initialization):
            worst = max(worst, step())
            if worst > WARNING:
                break
        return worst

    def terminate(self) -> int:
        return status_of(getattr(self.slave, f"fmi{self.version}Terminate"), self.component)

    def reset(self) -> int:
        self.time = 0.0
        return status_of(getattr(self.slave, f"fmi{self.version}Reset"), self.component)

    def free(self) -> None:
        """fmi?FreeInstance (once) and, for an instance with its own library, unload it."""
        if not self.freed and self.component:
            getattr(self.slave, f"fmi{self.version}FreeInstance")(self.component)
        self.freed = True
        if self._own_library and self.slave is not None:
            self.slave.freeLibrary()
            self.slave = None

    # ---- values
    def _table(self, t: str) -> Tuple[object, str]:
        table = FMI2_TYPES if self.version == 2 else FMI3_TYPES
        if t not in table:
            raise TypeError(f"type {t} not supported")
        return table[t]

    def _fn(self, kind: str, suffix: str):
        return getattr(self.slave, f"fmi{self.version}{kind}{suffix}")

    def set(self, values: Mapping[str, object]) -> int:
        """Set values of any numeric or Boolean type by name; the worst status."""
        worst = OK
        for name, value in values.items():
            ctype, suffix = self._table(self.variables[name].type)
            vr = (ctypes.c_uint32 * 1)(self.vr[name])
            if suffix == "Boolean":
                value = bool(value) if self.version == 3 else (fmi2.fmi2True if value else fmi2.fmi2False)
            elif ctype in (fmi2.fmi2Real, fmi3.fmi3Float64, fmi3.fmi3Float32):
                value = float(value)
            else:
                value = int(value)
            val = (ctype * 1)(value)
            args = (self.component, vr, 1, val) + ((1,) if self.version == 3 else ())
            worst = max(worst, status_of(self._fn("Set", suffix), *args))
        return worst

    set_real = set_integer = set_boolean = set

    def get_by_vr(self, type_name: str, vrs: Sequence[int]) -> Tuple[int, List[object]]:
        """One getter call of a type (Real, Float64, Int32, Boolean, ...) for value references."""
        ctype, suffix = self._table(type_name)
        n = len(vrs)
        vr = (ctypes.c_uint32 * n)(*vrs)
        real = ctype in (fmi2.fmi2Real, fmi3.fmi3Float64, fmi3.fmi3Float32)
        val = (ctype * n)(*([math.nan] * n if real else [0] * n))
        args = (self.component, vr, n, val) + ((n,) if self.version == 3 else ())
        s = status_of(self._fn("Get", suffix), *args)
        return s, [bool(x) for x in val] if suffix == "Boolean" else list(val)

    def get_status(self, names: Sequence[str]) -> Tuple[int, List[object]]:
        """Values of any numeric or Boolean type by name, one call per type; (worst status, values)."""
        groups: Dict[str, List[int]] = {}
        for i, name in enumerate(names):
            groups.setdefault(self.variables[name].type, []).append(i)
        values: List[object] = [None] * len(names)
        worst = OK
        for t, idx in groups.items():
            s, got = self.get_by_vr(t, [self.vr[names[i]] for i in idx])
            worst = max(worst, s)
            for k, i in enumerate(idx):
                values[i] = got[k]
        return worst, values

    get_real_status = get_integer_status = get_boolean_status = get_status

    # ---- stepping
    def do_step(self, h: float, t: Optional[float] = None) -> int:
        """doStep from t (default: the instance's time); advances the time on <= Warning."""
        t0 = self.time if t is None else t
        if self.version == 2:
            s = status_of(self.slave.fmi2DoStep, self.component, t0, h, fmi2.fmi2True)
        else:
            flags = [fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Float64()]
            s = status_of(self.slave.fmi3DoStep, self.component, t0, h, fmi3.fmi3True,
                          *[ctypes.byref(f) for f in flags])
        if s <= WARNING:
            self.time = t0 + h
        return s

    # ---- FMU state
    def new_state(self):
        return fmi2.fmi2FMUstate() if self.version == 2 else fmi3.fmi3FMUState()

    def get_fmu_state(self, state=None) -> Tuple[int, object]:
        state = self.new_state() if state is None else state
        f = self.slave.fmi2GetFMUstate if self.version == 2 else self.slave.fmi3GetFMUState
        return status_of(f, self.component, ctypes.byref(state)), state

    def set_fmu_state(self, state) -> int:
        f = self.slave.fmi2SetFMUstate if self.version == 2 else self.slave.fmi3SetFMUState
        return status_of(f, self.component, state)

    def free_fmu_state(self, state) -> int:
        f = self.slave.fmi2FreeFMUstate if self.version == 2 else self.slave.fmi3FreeFMUState
        return status_of(f, self.component, ctypes.byref(state))

    def serialize_state(self, state) -> Tuple[int, bytes]:
        size = ctypes.c_size_t()
        v = self.version
        name = "fmi2SerializedFMUstateSize" if v == 2 else "fmi3SerializedFMUStateSize"
        s = status_of(getattr(self.slave, name), self.component, state, ctypes.byref(size))
        if s > WARNING:
            return s, b""
        buf = ctypes.create_string_buffer(size.value)
        ptr = buf if v == 2 else ctypes.cast(buf, ctypes.POINTER(fmi3.fmi3Byte))
        name = "fmi2SerializeFMUstate" if v == 2 else "fmi3SerializeFMUState"
        s = max(s, status_of(getattr(self.slave, name), self.component, state, ptr, size))
        return s, buf.raw

    def deserialize_state(self, data: bytes, state=None) -> Tuple[int, object]:
        state = self.new_state() if state is None else state
        buf = ctypes.create_string_buffer(data, size=len(data))
        v = self.version
        ptr = buf if v == 2 else ctypes.cast(buf, ctypes.POINTER(fmi3.fmi3Byte))
        name = "fmi2DeSerializeFMUstate" if v == 2 else "fmi3DeserializeFMUState"
        return status_of(getattr(self.slave, name), self.component, ptr, len(data), ctypes.byref(state)), state


__all__ = ["Instance", "InstantiationError", "MissingFunction", "LogRecord", "load_library", "status_of",
           "status_label",
           "OK", "WARNING", "DISCARD", "ERROR", "FATAL", "REAL_TYPES", "INT_TYPES"]
