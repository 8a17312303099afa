"""What the SSP checks need to know about a component's FMU, read with fmpy.

`read_fmu_info(path)` reads the modelDescription (FMI 1/2/3) with
``fmpy.read_model_description(path, validate=False)`` - the FMU's own validity is
`fmpy validate`'s job; here we only need its variables - and maps it to SSP terms: the
connector kind each variable allows, its SSP type (FMI 3 Float64/Int32/... -> Real/Integer),
unit, start value and whether a parameter binding may set it. Results are cached by path,
size and modification time.
"""
from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from .model import Unit
from .units import from_fmpy

_SSP_TYPE = {
    "Real": "Real", "Float64": "Real", "Float32": "Real",
    "Integer": "Integer", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
    "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer",
    "UInt64": "Integer",
    "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration", "Binary": "Binary",
}

#: FMI causality -> the SSP connector kind (FMI 2.0: "the causality must match the kind")
_KIND = {"input": "input", "output": "output", "parameter": "parameter",
         "calculatedParameter": "calculatedParameter", "structuralParameter": "parameter"}


@dataclass(frozen=True)
class FmuVariable:
    name: str
    type: str                       # SSP type: Real, Integer, Boolean, String, Enumeration, Binary
    fmi_type: str
    causality: str
    variability: Optional[str]
    initial: Optional[str]
    start: Optional[str]
    unit: Optional[str]
    enumeration: Optional[str]      # declared type name of an enumeration
    min: Optional[float] = None     # the declared range (the variable's own, else its declared type's)
    max: Optional[float] = None

    def out_of_range(self, value: object) -> Optional[str]:
        """Why a numeric `value` lies outside the declared [min, max] (None: inside, or no range;
        non-numeric values are left to the type checks)."""
        try:
            x = float(value)                     # type: ignore[arg-type]
        except (TypeError, ValueError):
            return None
        if self.min is None and self.max is None:
            return None
        lo = -float("inf") if self.min is None else self.min
        hi = float("inf") if self.max is None else self.max
        if x != x:
            return f"= {value!r} is not a number; the FMU declares [{lo:g}, {hi:g}]"
        if lo <= x <= hi:
            return None
        return f"= {value!r} is outside [{lo:g}, {hi:g}], the range the FMU declares"

    @property
    def kind(self) -> Optional[str]:
        """The SSP connector kind of this variable, or None (local, independent)."""
        return _KIND.get(self.causality)

    @property
    def settable(self) -> bool:
        """May a parameter binding set it before initialization (SSP 1.0 5.3.4)?

        FMI 2/3: variability != constant and initial exact or approx (inputs are exact).
        """
        if self.causality == "independent" or self.variability == "constant":
            return False
        if self.causality == "input":
            return True
        initial = self.initial
        if initial is None:
            initial = "exact" if self.causality in ("parameter", "structuralParameter") else \
                "calculated" if self.causality in ("output", "calculatedParameter") else None
        return initial in ("exact", "approx")


@dataclass
class FmuInfo:
    path: Path
    fmi_version: str
    model_name: str
    variables: Dict[str, FmuVariable] = field(default_factory=dict)
    units: List[Unit] = field(default_factory=list)
    default_step: Optional[float] = None   # s, the DefaultExperiment's stepSize if it declares one

    @property
    def inputs(self) -> List[FmuVariable]:
        return [v for v in self.variables.values() if v.causality == "input"]


def _bound(v, name: str) -> Optional[float]:
    """The variable's min or max, else its declared type's, as a float (None when neither declares it)."""
    raw = getattr(v, name, None)
    if raw is None and getattr(v, "declaredType", None) is not None:
        raw = getattr(v.declaredType, name, None)
    try:
        return None if raw is None else float(raw)
    except (TypeError, ValueError):
        return None


def _unit_of(v) -> Optional[str]:
    unit = getattr(v, "unit", None)
    if unit is None and getattr(v, "declaredType", None) is not None:
        unit = getattr(v.declaredType, "unit", None)
    if unit is not None and not isinstance(unit, str):
        unit = getattr(unit, "name", str(unit))
    return unit


@functools.lru_cache(maxsize=64)
def _read(path: str, size: int, mtime: float) -> FmuInfo:
    from fmpy import read_model_description

    md = read_model_description(path, validate=False)
    de = md.defaultExperiment
    step = float(de.stepSize) if de is not None and de.stepSize is not None else None
    info = FmuInfo(Path(path), md.fmiVersion, md.modelName, default_step=step if step and step > 0 else None)
    for u in md.unitDefinitions or []:
        info.units.append(from_fmpy(u))
    for v in md.modelVariables:
        dt = getattr(v, "declaredType", None)
        start = v.start
        info.variables[v.name] = FmuVariable(
            name=v.name, type=_SSP_TYPE.get(v.type, v.type), fmi_type=v.type,
            causality=v.causality or "local", variability=v.variability, initial=v.initial,
            start=None if start is None else str(start), unit=_unit_of(v),
            enumeration=getattr(dt, "name", None) if v.type == "Enumeration" else None,
            min=_bound(v, "min"), max=_bound(v, "max"))
    return info


def read_fmu_info(path: os.PathLike) -> FmuInfo:
    """The variables and units of the FMU at `path` (raises what fmpy raises on a broken FMU)."""
    p = Path(path)
    st = p.stat()
    return _read(str(p.resolve()), st.st_size, st.st_mtime)
