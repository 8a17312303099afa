"""SSP → the master's SystemSpec, and `simulate_ssp` in FMPy's style.

Values that cannot act are refused (`ParameterError`), or with `lenient` reported as an
`IneffectiveParameterWarning` and dropped: a name that matches no variable, a variable that may
not be set, a *connected* input (the connection overwrites the value at initialization and
at every step), and a number outside the [min, max] the FMU declares for the variable (the FMU
would refuse it at initialization, and the run would fail with nothing recorded). This holds for
the ParameterBindings inside the SSP and for `parameters=`."""
from __future__ import annotations

import difflib
import warnings
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..errors import InputError
from .algorithm import simulate_system
from .system import ComponentSpec, ConnectionSpec, SystemSpec


class ParameterError(InputError):
    """A parameter value or binding that cannot act (unknown name, not settable, connected input)."""


class IneffectiveParameterWarning(UserWarning):
    """With `lenient=True`: a parameter value or binding that cannot act, dropped."""


LENIENT_FIX = "correct or remove it (lenient=True / --lenient: warn and go on)"


def _report(problems: List[str], lenient: bool) -> None:
    if not problems:
        return
    if lenient:
        for p in problems:
            warnings.warn(f"{p}; ignored", IneffectiveParameterWarning, stacklevel=3)
        return
    more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
    raise ParameterError(problems[0] + more, LENIENT_FIX)


def _feeders(flat) -> Dict[Tuple[str, str], str]:
    return {(c.end_instance, c.end_variable): f"{c.start_instance}.{c.start_variable}" for c in flat.connections}


def _load(path: Path | str, lenient: bool):
    from ..ssp import UnmatchedParameterWarning, read_flat

    sd, flat = read_flat(path)
    problems = [f"{p.element + ': ' if p.element else ''}{p.message}"
                for p in flat.problems if isinstance(p, UnmatchedParameterWarning)]
    feeders = _feeders(flat)
    components = []
    for inst in flat.instances:
        if inst.fmu_path is None:
            raise FileNotFoundError(f"component {inst.name!r}: FMU not found")
        values = dict(flat.parameters.get(inst.name, {}))
        declared = inst.fmu.variables if inst.fmu is not None else {}
        for var in list(values):
            origin = flat.bound[inst.name][var].origin
            why = declared[var].out_of_range(values[var]) if var in declared else None
            if why is not None:
                problems.append(f"{origin} sets {inst.name}.{var} {why}")
                del values[var]
            elif (inst.name, var) in feeders:
                problems.append(f"{origin} sets {inst.name}.{var}, an input that the connection from "
                                f"{feeders[inst.name, var]} overwrites")
                del values[var]
        components.append(ComponentSpec(inst.name, Path(inst.fmu_path), values))
    _report(problems, lenient)
    connections = []
    for c in flat.connections:
        if c.mapping is not None:
            raise ValueError(f"connection {c.start_instance}.{c.start_variable} -> {c.end_instance}."
                             f"{c.end_variable}: mapping transformations are not supported by the master")
        connections.append(ConnectionSpec(c.start_instance, c.start_variable, c.end_instance, c.end_variable,
                                          c.factor, c.offset))
    system = SystemSpec(flat.name, components, connections, flat.start_time or 0.0, flat.stop_time)
    return system, sd, flat


def system_from_ssp(path: Path | str, lenient: bool = False) -> Tuple[SystemSpec, object]:
    """Read, validate and flatten an SSP; returns the system and the SystemDescription (which
    keeps a temporary unpacked archive alive as long as it lives). ParameterBindings that cannot
    act raise `ParameterError` (with `lenient`: a warning, and they are dropped)."""
    system, sd, _ = _load(path, lenient)
    return system, sd


def _variable(system: SystemSpec, flat, full: str, what: str):
    """(component, variable, FmuVariable) of "component.variable", or a problem text."""
    try:
        comp, var = system.split(full)
    except ValueError:
        names = [c.name for c in system.components]
        return f"{what} {full!r}: no component of that name (components: {', '.join(names)})"
    info = flat.instance(comp).fmu
    fv = info.variables.get(var) if info is not None else None
    if fv is None:
        close = difflib.get_close_matches(var, list(info.variables) if info else [], n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        return f"{what} {full!r}: {comp} has no variable {var!r}{hint}"
    return comp, var, fv


def check_parameters(system: SystemSpec, flat, parameters: Mapping[str, object],
                     lenient: bool = False) -> Dict[str, Dict[str, object]]:
    """{"component.variable": value} → {component: {variable: value}} with every value that can
    act; the others raise `ParameterError` (lenient: warned about and dropped)."""
    feeders = _feeders(flat)
    out: Dict[str, Dict[str, object]] = {}
    problems = []
    for key, value in parameters.items():
        found = _variable(system, flat, key, "parameter")
        if isinstance(found, str):
            problems.append(found)
            continue
        comp, var, fv = found
        why = fv.out_of_range(value)
        if why is not None:
            problems.append(f"parameter {key!r} {why}")
        elif not fv.settable:
            problems.append(f"parameter {key!r} cannot be set: causality {fv.causality}, "
                            f"variability {fv.variability}")
        elif (comp, var) in feeders:
            problems.append(f"parameter {key!r} has no effect: it is an input that the connection "
                            f"from {feeders[comp, var]} overwrites (set what feeds {feeders[comp, var]} instead)")
        else:
            out.setdefault(comp, {})[var] = value
    _report(problems, lenient)
    return out


def check_outputs(system: SystemSpec, flat, output: Sequence[str]) -> None:
    """Every name to record must be a variable of the system."""
    for full in output:
        found = _variable(system, flat, full, "output")
        if isinstance(found, str):
            raise InputError(found, "give component.variable of a variable the FMU declares")


def simulate_ssp(path: Path | str, stop_time: Optional[float] = None, step_size: Optional[float] = None,
                 parameters: Optional[Mapping[str, object]] = None, output: Optional[Sequence[str]] = None,
                 algorithm: str = "gauss-seidel", out_dir: Optional[Path] = None,
                 step_sizes: Optional[Mapping[str, float]] = None,
                 progress: Optional[Callable[[float], None]] = None, report: Optional[dict] = None,
                 loop: str = "native", lenient: bool = False) -> np.ndarray:
    """Simulate an SSP. `parameters` override start values as {"component.variable": value};
    `step_sizes` gives components their own step ({"controller": 60.0}); `stop_time` defaults
    to the SSP's DefaultExperiment, `step_size` (s) to the smallest DefaultExperiment stepSize
    of its FMUs; `loop` "native" (compiled) or "python". Returns a numpy
    structured array (see `simulate_system`).

    A parameter (or a ParameterBinding of the SSP) that cannot act - unknown name, not settable,
    a connected input - raises `ParameterError`; `lenient=True` warns and drops it instead."""
    system, sd, flat = _load(path, lenient)
    overrides = check_parameters(system, flat, parameters or {}, lenient)
    if output:
        check_outputs(system, flat, output)
    for comp, h in (step_sizes or {}).items():
        system.component(comp).step_size = h
    if step_size is None:
        step_size = system.default_step_size()
    try:
        return simulate_system(system, stop_time, step_size, output, overrides, algorithm, out_dir, progress,
                               report, loop)
    finally:
        del sd
