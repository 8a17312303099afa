"""What the master runs: components (one FMU instance each), connections between their variables,
start values. Built from an SSP by `neurocosim.ssp`, or directly in Python."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Union

Value = Union[float, int, bool]


@dataclass
class ComponentSpec:
    name: str
    fmu: Path
    start_values: Dict[str, Value] = field(default_factory=dict)
    step_size: Optional[float] = None     # s; None: the master's step. Must be a multiple of it.


@dataclass(frozen=True)
class ConnectionSpec:
    """dst = factor·src + offset, applied before each set (unit conversion and/or SSP linear
    transformation already folded into factor and offset)."""

    src_component: str
    src_variable: str
    dst_component: str
    dst_variable: str
    factor: float = 1.0
    offset: float = 0.0

    @property
    def label(self) -> str:
        return f"{self.src_component}.{self.src_variable} -> {self.dst_component}.{self.dst_variable}"


@dataclass
class SystemSpec:
    name: str
    components: List[ComponentSpec]
    connections: List[ConnectionSpec] = field(default_factory=list)
    start_time: float = 0.0
    stop_time: Optional[float] = None

    def split(self, full: str) -> tuple:
        """'component.variable' -> (component, variable); component names may contain dots
        (instances of nested SSP systems), so the longest matching component name wins."""
        names = sorted((c.name for c in self.components), key=len, reverse=True)
        for name in names:
            if full.startswith(name + ".") and len(full) > len(name) + 1:
                return name, full[len(name) + 1:]
        raise ValueError(f"{full!r} does not start with a component name of system {self.name!r} "
                         f"followed by '.': components are {[c.name for c in self.components]}")

    def default_step_size(self, fallback: float = 60.0) -> float:
        """The smallest DefaultExperiment stepSize the system's FMUs declare (s): the step every
        component was made for (a column 60 s, the motor drive 0.025 s); `fallback` if none does."""
        from ..ssp.fmu_info import read_fmu_info      # cached: the SSP checks have read them already

        steps = [read_fmu_info(c.fmu).default_step for c in self.components]
        return min((h for h in steps if h is not None), default=fallback)

    def component(self, name: str) -> ComponentSpec:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"system {self.name!r} has no component {name!r}")
