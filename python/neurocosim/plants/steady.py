"""Steady state of the CasADi column model in Python, for analyses that change the column's
structure (feed stage, efficiency) without rebuilding FMUs. Same method as the FMU's C
(fmus/column/column.c): pseudo-transient continuation with the exact Jacobian."""
from __future__ import annotations

from functools import lru_cache
from typing import Dict, Mapping, Optional

import casadi as ca
import numpy as np

from .column import INPUT_NAMES, M_MIN, ColumnData, casadi_functions


@lru_cache(maxsize=32)
def _functions(col: ColumnData) -> Dict[str, ca.Function]:
    return casadi_functions(col)


def solve_steady_state(col: ColumnData, inputs: Optional[Mapping[str, float]] = None,
                       guess: Optional[np.ndarray] = None, tol: float = 1e-11,
                       max_iter: int = 400) -> np.ndarray:
    """State vector [x[1..N+1], M[2..N]] with f = 0 for the inputs (defaults: nominal)."""
    u = [float({**col.inputs, **(inputs or {})}[n]) for n in INPUT_NAMES]
    p = list(col.parameters.values())
    fs = _functions(col)
    xs = (col.start_profile() if guess is None else np.array(guess, dtype=float)).copy()
    r = np.array(fs["ode"](xs, u, p)).ravel()
    dt = 0.01
    n1 = col.N + 1
    for _ in range(max_iter):
        if np.abs(r).max() < tol:
            return xs
        A = np.eye(col.nx) / dt - np.array(fs["jacobian"](xs, u, p))
        trial = xs + np.linalg.solve(A, r)
        trial[:n1] = np.clip(trial[:n1], 0.0, 1.0)
        trial[n1:] = np.maximum(trial[n1:], M_MIN)
        rt = np.array(fs["ode"](trial, u, p)).ravel()
        if np.all(np.isfinite(rt)) and np.abs(rt).max() < 1.5 * np.abs(r).max():
            xs, r = trial, rt
            dt = min(dt * 2.0, 1e8)
        else:
            dt *= 0.25
    raise RuntimeError(f"{col.name}: no steady state for {dict(zip(INPUT_NAMES, u))} "
                       f"(residual {np.abs(r).max():.3g} per h)")


def products(col: ColumnData, xs: np.ndarray) -> Dict[str, float]:
    return {"xD": float(xs[col.N]), "xB": float(xs[0])}


def reflux_and_boilup_for(col: ColumnData, xD: float, xB: float,
                          inputs: Optional[Mapping[str, float]] = None) -> Dict[str, float]:
    """Design mode of the dynamic model: the L, V (lbmol/h) whose steady state has the product
    compositions xD, xB at the other inputs (default nominal). Solved in log-impurity form."""
    from scipy.optimize import least_squares

    other = {**col.inputs, **(inputs or {})}
    state = {"guess": solve_steady_state(col, other)}

    def residual(lv: np.ndarray) -> np.ndarray:
        xs = solve_steady_state(col, {**other, "L": lv[0], "V": lv[1]}, guess=state["guess"])
        state["guess"] = xs
        return np.array([np.log((1 - xs[col.N]) / (1 - xD)), np.log(xs[0] / xB)])

    sol = least_squares(residual, x0=[other["L"], other["V"]], x_scale=[other["L"], other["V"]],
                        diff_step=1e-7, xtol=1e-14, ftol=1e-14)
    if np.abs(sol.fun).max() > 1e-6:
        raise RuntimeError(f"{col.name}: no L, V gives xD = {xD}, xB = {xB} (residual {sol.fun})")
    return {"L": float(sol.x[0]), "V": float(sol.x[1])}
