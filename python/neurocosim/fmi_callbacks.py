"""The importer's side of the FMI C callbacks, shared by the master (master/component.py) and the
checker (check/instance.py): libc memory functions, log records, the FMI 2 callback struct and
the FMI 3 logMessage callback. Kept free of heavy imports: every `neurocosim check` case imports
it in a fresh child process."""
from __future__ import annotations

import ctypes
import itertools
import weakref
from dataclasses import dataclass
from typing import List

from fmpy import fmi2

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal"]

_libc = ctypes.CDLL(None)
_calloc = _libc.calloc
_calloc.restype = ctypes.c_void_p
_calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_free = _libc.free
_free.argtypes = [ctypes.c_void_p]


@dataclass
class LogRecord:
    status: int
    category: str
    message: str

    def __str__(self) -> str:
        label = STATUS[self.status] if 0 <= self.status < len(STATUS) else str(self.status)
        return f"[{label}|{self.category}] {self.message}"


def _record(records, status, category, message, printf_escaped: bool) -> None:
    # FMI 2 messages are printf formats: the FMU escapes '%' as '%%' and passes no arguments
    text = message.decode("utf-8", "replace") if message else ""
    if printf_escaped:
        text = text.replace("%%", "%")
    records.append(LogRecord(int(status), category.decode("utf-8", "replace") if category else "", text))


# Formatted FMI 2 messages: fmpy's native logger proxy formats the printf arguments, but it keeps
# one Python logger for the whole process, so the instance is found from componentEnvironment.
_SINKS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()     # key -> records (a deque)
_KEYS = itertools.count(1)


def _dispatch(env, name, status, category, message) -> None:
    records = _SINKS.get(env or 0)
    if records is not None:
        _record(records, status, category, message, False)


_DISPATCH = fmi2.fmi2CallbackLoggerTYPE(_dispatch)


def fmi2_callbacks(records: List[LogRecord], formatted: bool = False) -> "fmi2.fmi2CallbackFunctions":
    """The importer's FMI 2 callbacks: messages appended to `records`, libc memory functions.
    `formatted`: printf arguments of the messages are formatted (any FMU; `records` must then be a
    collections.deque). Keep the returned object alive as long as the instance."""
    cb = fmi2.fmi2CallbackFunctions()
    cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(_calloc)
    cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(_free)
    cb.stepFinished = fmi2.fmi2StepFinishedTYPE()
    if formatted:
        from fmpy.logging import addLoggerProxy

        key = next(_KEYS)
        _SINKS[key] = records
        cb.logger = _DISPATCH
        cb.componentEnvironment = key
        addLoggerProxy(ctypes.byref(cb))
    else:
        cb.logger = fmi2.fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: _record(records, status, category, message, True))
        cb.componentEnvironment = None
    return cb


def fmi3_logger(records: List[LogRecord]):
    """fmpy's FMI 3 logMessage callback, appending to `records`."""
    return lambda env, status, category, message: _record(records, status, category, message, False)
