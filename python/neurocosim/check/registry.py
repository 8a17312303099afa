"""The cases of `neurocosim check`, in the order they run and report."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict

ORDER = ["xsd", "fmpy-validate", "binary", "model-description",                 # static (parent)
         "lifecycle", "declared-values", "calls-instantiated", "calls-initialization",
         "calls-step", "calls-terminated", "instances", "bad-inputs", "bad-parameters",
         "step-sizes", "stop-time", "reset", "two-instances", "fmu-state", "state-nan-time",
         "memory",                                                               # child processes
         "valgrind"]                                                             # --valgrind only
OPTIONAL = {"valgrind"}


@dataclass(frozen=True)
class Case:
    name: str
    doc: str
    kind: str                  # "static": in the checker's process; "child": in a child process
    run: Callable


CASES: Dict[str, Case] = {}


def case(name: str, doc: str, kind: str = "child"):
    """Register a case function under its name (a name in ORDER)."""
    def register(fn: Callable) -> Callable:
        assert name in ORDER, name
        CASES[name] = Case(name, doc, kind, fn)
        return fn
    return register
