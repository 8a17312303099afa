"""Every case of `neurocosim check`, in the order of the report: importing the case modules
registers them (`registry.case`); kept apart from the registry so that the registry imports none of
the modules that import it."""
from __future__ import annotations

from typing import List

from . import cases_calls, cases_runs, cases_state, cases_values, static, valgrind  # noqa: F401 - they register
from .registry import CASES, ORDER, Case


def all_cases() -> List[Case]:
    missing = [n for n in ORDER if n not in CASES]
    assert not missing, f"cases without an implementation: {missing}"
    return [CASES[n] for n in ORDER]
