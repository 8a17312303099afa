"""Simulate the Modelica source of the plants (``modelica_src/NeuroCoSim``: the columns, the
motor drive and the chemostat) with rumoca.

This is the independent half of the single-source check: the FMUs are generated from the CasADi
equations in :mod:`neurocosim.plants.column`, the Modelica package states the same equations
(docs/column-model.md), and the tests compare the two.

rumoca 0.10.2 facts this module relies on (found by introspection of the installed wheel):

* ``rumoca.Session(roots=[MODELICA_SRC])`` loads the package directory (``package.mo`` /
  ``package.order``); ``Session.loads(source, model=name)`` compiles a model, here a one-line
  wrapper ``model _Run extends NeuroCoSim.Examples.LabColumnConstantInputs(...); end _Run;``.
* ``Model.simulate(t_end | (t0, t_end), dt=..., config=SimConfig(...), params={...})`` returns a
  result on the uniform grid t0, t0+dt, ... (t_end appended when not a multiple of dt).
* ``params`` takes **scalar tunable** parameters only (floats; Booleans as 0/1). Arrays such as
  ``x_start`` cannot be passed there, and ``simulate(inputs=...)`` is "not yet available", so
  top-level inputs must have a binding: the ``Examples.*ConstantInputs`` models bind the inputs
  F, z, L, V, eta to parameters ``F_set`` ... ``eta_set``. Array parameters are applied as
  modifiers of the wrapper, which costs one compilation (~0.05 s lab, ~0.1 s high purity; cached).
* ``Model.parameters[name].value`` is the evaluated value of a literal scalar binding only
  (``None`` for bindings that are expressions and for arrays).

Times are in seconds (as the FMUs); flows lbmol/h, holdups lbmol.
"""
from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

#: ``modelica_src``: the checkout's, or the package data's when installed (neurocosim.resources).
from .resources import MODELICA_SRC  # noqa: E402

PACKAGE = "NeuroCoSim"

def _registered() -> list:
    from .components import with_modelica

    return with_modelica()


#: Short names accepted by :func:`simulate_modelica` -> Modelica class simulated (from the
#: component registry: each plant declares its ``ModelicaExample``).
MODELS: Dict[str, str] = {c.name: c.modelica.cls for c in _registered()}

#: Inputs of the plants and the parameters the ``*ConstantInputs`` examples bind them to.
INPUT_PARAMETERS: Dict[str, str] = {k: v for c in _registered() for k, v in c.modelica.inputs.items()}

#: Default solver settings (solver, rtol, atol) per short model name: rumoca's BDF, as each
#: component registers it. (With the published, jumping 2-atm VLE pieces BDF needed minutes at
#: these tolerances and "rk-like" was the fast choice; with the blended pieces of the contract BDF
#: takes < 1 s for 100 h.)
SOLVER_DEFAULTS: Dict[str, Tuple[str, float, float]] = {c.name: tuple(c.modelica.solver) for c in _registered()}
_FALLBACK_SOLVER: Tuple[str, float, float] = ("bdf", 1e-6, 1e-10)

ParamValue = Union[float, int, bool, Sequence[float], npt.NDArray[np.float64]]

_INDEXED = re.compile(r"^(?P<base>[A-Za-z_][A-Za-z_0-9.]*)\[(?P<idx>\d+)\]$")


def model_class(model: str) -> str:
    """The Modelica class for a short name (``LabColumn``, ``HighPurityColumn``) or a full name."""
    return MODELS.get(model, model)


@lru_cache(maxsize=None)
def _session(root: str):
    import rumoca

    return rumoca.Session(roots=[root])


def _format_real(v: float) -> str:
    v = float(v)
    if not np.isfinite(v):
        raise ValueError(f"non-finite value {v!r} in a Modelica modifier")
    return repr(v)


def _modifier_value(v: ParamValue) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    arr = np.asarray(v, dtype=float)
    if arr.ndim == 0:
        return _format_real(arr.item())
    if arr.ndim != 1:
        raise ValueError("only scalar and 1-D array parameters are supported")
    return "{" + ", ".join(_format_real(a) for a in arr) + "}"


@lru_cache(maxsize=64)
def _compile(cls: str, modifiers: Tuple[Tuple[str, str], ...], root: str):
    """Compile a wrapper extending `cls` with the given (name, Modelica value) modifiers."""
    mods = ", ".join(f"{k} = {v}" for k, v in modifiers)
    src = f"model _NeuroCoSimRun\n  extends {cls}{'(' + mods + ')' if mods else ''};\nend _NeuroCoSimRun;\n"
    return _session(root).loads(src, model="_NeuroCoSimRun", filename="_NeuroCoSimRun.mo")


def compile_model(model: str, array_params: Optional[Mapping[str, ParamValue]] = None,
                  root: Union[str, Path, None] = None):
    """The compiled ``rumoca.Model`` of `model`, with array parameters applied as modifiers."""
    mods = tuple(sorted((k, _modifier_value(v)) for k, v in (array_params or {}).items()))
    return _compile(model_class(model), mods, str(root or MODELICA_SRC))


def _split_params(rm_model_params: Sequence[str], params: Mapping[str, ParamValue]
                  ) -> Tuple[Dict[str, float], Dict[str, ParamValue]]:
    """Scalars -> rumoca `params` (tunable), arrays -> modifiers. Input names map to *_set."""
    scalars: Dict[str, float] = {}
    arrays: Dict[str, ParamValue] = {}
    for name, value in params.items():
        if name in INPUT_PARAMETERS and INPUT_PARAMETERS[name] in rm_model_params:
            name = INPUT_PARAMETERS[name]
        if name not in rm_model_params:
            raise KeyError(f"unknown parameter {name!r}; the model has {sorted(rm_model_params)}")
        if np.ndim(value) == 0:
            scalars[name] = float(value)  # Booleans as 0/1
        else:
            arrays[name] = value
    return scalars, arrays


def _collect(result, names: Sequence[str]) -> Dict[str, npt.NDArray[np.float64]]:
    """Result columns by name, plus each array stacked as shape (len(time), n) under its base name."""
    out: Dict[str, npt.NDArray[np.float64]] = {"time": np.asarray(result.time, dtype=float)}
    groups: Dict[str, Dict[int, npt.NDArray[np.float64]]] = {}
    for name in names:
        if name.startswith("$"):        # rumoca's internal derivative aliases
            continue
        col = np.asarray(result[name], dtype=float)
        out[name] = col
        m = _INDEXED.match(name)
        if m:
            groups.setdefault(m["base"], {})[int(m["idx"])] = col
    for base, cols in groups.items():
        if base in out:
            continue
        n = max(cols)
        if sorted(cols) == list(range(1, n + 1)):
            out[base] = np.column_stack([cols[i] for i in range(1, n + 1)])
    return out


def simulate_modelica(model: str, t: npt.ArrayLike,
                      params: Optional[Mapping[str, ParamValue]] = None, *,
                      solver: Optional[str] = None, rtol: Optional[float] = None,
                      atol: Optional[float] = None, max_wall_seconds: Optional[float] = 600.0,
                      root: Union[str, Path, None] = None) -> Dict[str, npt.NDArray[np.float64]]:
    """Simulate a column's Modelica source with rumoca at constant inputs.

    model: ``"LabColumn"``, ``"HighPurityColumn"`` (their ``Examples.*ConstantInputs`` models)
        or a full Modelica class name whose inputs all have bindings.
    t: output times in s, increasing; the state starts from ``x_start``/``M_start`` at ``t[0]``.
        A uniform grid is simulated directly; otherwise on a grid of the smallest spacing and
        linearly interpolated onto `t`.
    params: values by name. Inputs ``F, z, L, V, eta`` (constant over the run; ``F_set`` ...
        also accepted), scalar parameters (``AT, hw, lw, MB, MD, faithfulVLE`` ...; Booleans as
        bool or 0/1) and the arrays ``x_start`` (N+1) and ``M_start`` (N-1, trays 2..N).
    solver, rtol, atol: rumoca SimConfig; defaults per model in :data:`SOLVER_DEFAULTS`.

    Returns a dict of numpy arrays: ``time``; every result variable under its Modelica name
    (``xD``, ``xB``, ``D``, ``B``, ``hydraulicLimit``, ``x[3]``, ``M[2]``, ``Lt[2]``, ...); and each
    array variable stacked with shape ``(len(time), n)`` under its base name (``x``, ``M``, ``y``,
    ``T``, ``Lt``, ``Vt``, ...), indexed like the Modelica arrays minus one (``out["x"][:, 0]`` is
    ``x[1]``, the reboiler; ``M[1] = MB`` and ``M[N+1] = MD`` are included as constants).
    """
    import rumoca

    times = np.asarray(t, dtype=float).ravel()
    if times.size < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("t must hold at least two strictly increasing times")
    base = compile_model(model, None, root)
    scalars, arrays = _split_params(base.parameters.names, params or {})
    m = compile_model(model, arrays, root) if arrays else base

    default = SOLVER_DEFAULTS.get(model, _FALLBACK_SOLVER)
    config = rumoca.SimConfig(solver=solver or default[0], rtol=rtol or default[1],
                              atol=atol or default[2], max_wall_seconds=max_wall_seconds)
    steps = np.diff(times)
    dt = float(steps.min())
    uniform = bool(np.allclose(steps, dt, rtol=1e-9, atol=1e-12 * max(1.0, abs(times[-1]))))
    span = (float(times[0]), float(times[-1]))
    res = m.simulate(span if times[0] != 0.0 else span[1], dt=dt, config=config, params=scalars)
    out = _collect(res, res.names)
    tr = out["time"]
    if uniform and tr.size == times.size and np.allclose(tr, times, rtol=1e-12, atol=1e-9):
        out["time"] = times
        return out
    # non-uniform request: interpolate every column onto the requested times
    interp: Dict[str, npt.NDArray[np.float64]] = {"time": times}
    for k, v in out.items():
        if k == "time":
            continue
        if v.ndim == 1:
            interp[k] = np.interp(times, tr, v)
        else:
            interp[k] = np.column_stack([np.interp(times, tr, v[:, j]) for j in range(v.shape[1])])
    return interp


def modelica_parameter_defaults(model: str, root: Union[str, Path, None] = None
                                ) -> Dict[str, Union[float, int, List[float], None]]:
    """The default parameter values declared in the Modelica source of `model`.

    Scalars with literal bindings come from rumoca's ``Model.parameters[...].value`` (``N`` and
    ``NF`` as int, ``faithfulVLE`` as 0.0/1.0). Bindings that are expressions are not evaluated
    by that API; they are read from the model's initial point, which rumoca computes from them:
    ``x_start`` = x(t0), ``M_start`` = M[2..N](t0) (both states are fixed to them), and
    ``F_set`` ... ``eta_set`` = the inputs F ... eta (bound to them). Any other parameter rumoca
    leaves unevaluated is returned as None.
    """
    m = compile_model(model, None, root)
    values: Dict[str, Union[float, int, List[float], None]] = {}
    for p in m.parameters:
        v = p.value
        if v is not None and p.kind == "structural" and float(v).is_integer():
            v = int(v)
        values[p.name] = v
    if any(v is None for v in values.values()):
        res = m.simulate(1e-6, dt=1e-6, config=_config_for(model))
        cols = _collect(res, res.names)
        N = values.get("N")
        if values.get("x_start", 0) is None and "x" in cols:
            values["x_start"] = [float(a) for a in cols["x"][0]]
        if values.get("M_start", 0) is None and "M" in cols and isinstance(N, int):
            values["M_start"] = [float(a) for a in cols["M"][0, 1:N]]
        for inp, par in INPUT_PARAMETERS.items():
            if values.get(par, 0) is None and inp in cols:
                values[par] = float(cols[inp][0])
    return values


def _config_for(model: str):
    import rumoca

    s, r, a = SOLVER_DEFAULTS.get(model, _FALLBACK_SOLVER)
    return rumoca.SimConfig(solver=s, rtol=r, atol=a)


__all__ = ["MODELICA_SRC", "MODELS", "INPUT_PARAMETERS", "SOLVER_DEFAULTS", "model_class",
           "compile_model", "simulate_modelica", "modelica_parameter_defaults"]
