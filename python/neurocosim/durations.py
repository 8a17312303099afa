"""Durations on the command line: "60h", "90min", "30s", "25ms", "2d" or plain seconds."""
from __future__ import annotations

import re
from typing import Tuple

UNITS_S = {"ms": 1e-3, "s": 1.0, "min": 60.0, "m": 60.0, "h": 3600.0, "d": 86400.0}
PATTERN = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([a-z]*)\s*$")


def parse_duration(text: str) -> float:
    m = PATTERN.match(text)
    if not m or m.group(2) not in ("", *UNITS_S):
        raise ValueError(f"not a duration: {text!r} (use e.g. 60h, 90min, 30s)")
    return float(m.group(1)) * UNITS_S.get(m.group(2) or "s", 1.0)


def time_unit(seconds: float) -> Tuple[str, float]:
    """(unit, seconds per unit) that suits a duration: s up to 2 min, min up to 2 h, then h."""
    span = abs(seconds)
    return ("s", 1.0) if span <= 120.0 else ("min", 60.0) if span <= 7200.0 else ("h", 3600.0)


def human_duration(seconds: float) -> str:
    """A duration in the unit that suits it: 36 h, 12 min, 12.5 s."""
    unit, size = time_unit(seconds)
    return f"{seconds / size:g} {unit}"
