"""Steady-state tray-to-tray column in *design* mode — the stand-in for the source's commercial
flowsheeting runs (S1 §3.3; docs/sources.md D5): given F, z, x_D, x_B, find the reflux L and boilup V (and D, B,
temperatures, duties) with NRTL thermodynamics of its own (`thermo.py`), not the dynamic plant's
Appendix C polynomials.

Structure (Table 3.1, same as the dynamic plants): stage 1 = ideal (equilibrium) reboiler, stages
2…N trays with Murphree vapour efficiency η = 0.75, total condenser (not a stage) returning the
reflux subcooled to 120 °F; all-liquid feed on stage NF, subcooled to 120 °F (lab) or saturated
(high purity); constant pressure (1 atm lab, 2 atm high purity, no pressure drop). Every stage has
its own bubble temperature, component, total and energy balance (the reboiler's energy balance
gives the duty instead: V is a design unknown). The vapour leaving a tray is at the tray's
temperature.

Units: flows lbmol/h, compositions mole fraction methanol, temperatures °F, enthalpies BTU/lbmol,
duties BTU/h.

Unknowns (scaled for Newton: flows / F, temperatures / 100 °F), stage by stage i = 1…N:
x_i, T_i, y_i, L_i (liquid leaving stage i downwards; L_1 = B), V_i (vapour leaving upwards;
V_1 = V), then the reflux L and the feed temperature T_F (bubble point for a saturated feed,
else 120 °F fixed by an equation). Specifications: x_1 = x_B and y_N = x_D (total condenser).

Forward mode (`solve_forward`): the same unknowns and balances with the moves specified instead,
L_reflux/F = L/F and V_1/F = V/F, and x_D = y_N, x_B = x_1 free: the steady state the column
reaches under given (F, z, L, V) — data for the forward nets of NN_MBC (S1 §8.4.2).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Dict, List, Optional, Sequence, Tuple

import casadi as ca
import numpy as np

from . import thermo
from .enthalpy import BASES, SUBCOOLED_T_F

T_SCALE = 100.0          # °F per unknown unit
H_SCALE = 1e4            # BTU/lbmol per energy-residual unit
FORWARD_MAX_ITER = 400    # Newton iterations per forward continuation step (solve_forward)


@dataclass(frozen=True)
class SteadyColumn:
    """Design data of one column for the steady-state model (S1 Table 3.1)."""

    name: str
    N: int                                   # stages including the reboiler
    NF: int                                  # feed stage, counted from the reboiler
    pressure_atm: float
    feed_subcooled: bool                     # True: feed at 120 °F; False: saturated liquid
    eta: float                               # Murphree vapour efficiency on the trays (CAD: 75 %)
    nominal: Tuple[float, float, float, float]             # F lbmol/h, z, xD, xB
    nominal_LV: Tuple[float, float]                        # Table 3.1 L, V (lbmol/h) at nominal
    ranges: Dict[str, Tuple[float, float]] = field(default_factory=dict)   # normal operating range
    enthalpy: str = "own"                    # enthalpy basis of the energy balances (enthalpy.py)
    # Variants for the reconciliation with Table 3.1 (experiments/columns/design_reconciliation.py); the CAD
    # columns of the source use the defaults (vapour Murphree, reflux at 120 °F, Table 3.1 row 4).
    murphree: str = "vapour"                 # "vapour": E_MV on y; "liquid": E_ML on x
    reflux_subcooled: bool = True            # False: reflux returned at its bubble point

    @property
    def n_unknowns(self) -> int:
        return 5 * self.N + 2 + self.n_extra

    @property
    def n_extra(self) -> int:
        """Unknowns of the variants after the 5N + 2 base ones: the reflux's bubble temperature
        (saturated reflux) and, per tray, the liquid x*, T* in equilibrium with the leaving vapour
        (liquid Murphree efficiency)."""
        return (0 if self.reflux_subcooled else 1) + (2 * (self.N - 1) if self.murphree == "liquid" else 0)

    def _extra_index(self) -> Tuple[int, int]:
        """(index of T_reflux or -1, index of the first tray's x* or -1)."""
        k = 5 * self.N + 2
        t_reflux = -1 if self.reflux_subcooled else k
        first = -1 if self.murphree != "liquid" else k + (0 if self.reflux_subcooled else 1)
        return t_reflux, first


LAB = SteadyColumn(
    name="LabColumn", N=7, NF=3, pressure_atm=1.0, feed_subcooled=True, eta=0.75,
    nominal=(0.35, 0.3, 0.92, 0.025), nominal_LV=(0.132, 0.243),
    ranges={"F": (0.164, 0.588), "z": (0.2, 0.4), "xD": (0.85, 0.95), "xB": (0.02, 0.07),
            "L": (0.0321, 2.243), "V": (0.0832, 2.166)})

HIGH_PURITY = SteadyColumn(
    name="HighPurityColumn", N=45, NF=19, pressure_atm=2.0, feed_subcooled=False, eta=0.75,
    nominal=(800.0, 0.12, 0.999, 0.001), nominal_LV=(180.0, 258.0),
    ranges={"F": (600.0, 1000.0), "z": (0.1, 0.14), "xD": (0.9985, 0.9995), "xB": (0.0005, 0.0015),
            "L": (132.82, 263.64), "V": (180.06, 375.09)},
    enthalpy="hysim_2atm")                   # the CAD package's enthalpies (enthalpy.py: why)

STEADY_COLUMNS: Dict[str, SteadyColumn] = {c.name: c for c in (LAB, HIGH_PURITY)}
SPEC_NAMES = ("F", "z", "xD", "xB")


def _residuals(col: SteadyColumn, w: ca.SX, p: ca.SX, forward: bool = False) -> ca.SX:
    """All balance, equilibrium and specification residuals (scaled) for unknowns w, p = [F, z,
    xD, xB, eta] (design) or [F, z, L/F, V/F, eta] (forward: x_D = y_N, x_B = x_1 are unknowns)."""
    N, NF, P = col.N, col.NF, col.pressure_atm
    F, z, xD, xB, eta = (p[k] for k in range(5))
    if forward:
        LF, VF = xD, xB
        xD, xB = w[5 * (N - 1) + 2], w[0]
    x = [w[5 * i] for i in range(N)]
    T = [T_SCALE * w[5 * i + 1] for i in range(N)]
    y = [w[5 * i + 2] for i in range(N)]
    Lq = [w[5 * i + 3] for i in range(N)]          # / F
    Vp = [w[5 * i + 4] for i in range(N)]          # / F
    L_reflux = w[5 * N]
    T_feed = T_SCALE * w[5 * N + 1]

    H = BASES[col.enthalpy]
    k_reflux, k_liquid = col._extra_index()
    T_reflux = T_SCALE * w[k_reflux] if k_reflux >= 0 else None
    h_reflux = H.subcooled(xD) if T_reflux is None else H.liquid(xD, T_reflux)
    h_feed = H.subcooled(z) if col.feed_subcooled else H.liquid(z, T_feed)
    res: List[ca.SX] = []
    for i in range(N):
        f_i = 1.0 if i == NF - 1 else 0.0            # feed / F
        L_in, x_in = (L_reflux, xD) if i == N - 1 else (Lq[i + 1], x[i + 1])
        h_in = h_reflux if i == N - 1 else H.liquid(x[i + 1], T[i + 1])
        V_in, y_in = (0.0, 0.0) if i == 0 else (Vp[i - 1], y[i - 1])
        H_in = 0.0 if i == 0 else H.vapour(y[i - 1], T[i - 1])
        res.append(L_in + V_in + f_i - Lq[i] - Vp[i])                                   # total
        res.append(L_in * x_in + V_in * y_in + f_i * z - Lq[i] * x[i] - Vp[i] * y[i])  # methanol
        res.append(thermo.bubble_residual(x[i], T[i], P))                              # bubble T
        ystar = thermo.y_star(x[i], T[i], P)
        if i == 0 or col.murphree == "vapour":
            res.append(y[i] - (ystar if i == 0 else y_in + eta * (ystar - y_in)))     # Murphree (vapour)
        else:                                                                          # Murphree (liquid)
            xs_i, Ts_i = w[k_liquid + 2 * (i - 1)], T_SCALE * w[k_liquid + 2 * (i - 1) + 1]
            res.append(x[i] - (x_in + eta * (xs_i - x_in)))
            res.append(thermo.bubble_residual(xs_i, Ts_i, P))
            res.append(y[i] - thermo.y_star(xs_i, Ts_i, P))
        if i > 0:                                                                      # energy
            res.append((L_in * h_in + V_in * H_in + f_i * h_feed - Lq[i] * H.liquid(x[i], T[i])
                        - Vp[i] * H.vapour(y[i], T[i])) / H_SCALE)
    if forward:                              # specifications: the moves
        res.append(L_reflux - LF)
        res.append(Vp[0] - VF)
    else:                                    # specifications: the products
        res.append(x[0] - xB)
        res.append(y[N - 1] - xD)
    if col.feed_subcooled:
        res.append(T_feed - SUBCOOLED_T_F)
    else:
        res.append(thermo.bubble_residual(z, T_feed, P))
    if T_reflux is not None:
        res.append(thermo.bubble_residual(xD, T_reflux, P))
    return ca.vertcat(*res)


def _functions(col: SteadyColumn, forward: bool = False) -> Dict[str, ca.Function]:
    return _structure_functions(_structure(col), forward)


Structure = Tuple[int, int, float, bool, str, str, bool]


def _structure(col: SteadyColumn) -> Structure:
    """What the equations depend on (η is a parameter, not part of it): the cache key."""
    return (col.N, col.NF, col.pressure_atm, col.feed_subcooled, col.enthalpy, col.murphree,
            col.reflux_subcooled)


def _bare(structure: Structure) -> SteadyColumn:
    N, NF, pressure_atm, feed_subcooled, enthalpy, murphree, reflux_subcooled = structure
    return SteadyColumn("", N, NF, pressure_atm, feed_subcooled, 0.0, (0, 0, 0, 0), (0, 0), enthalpy=enthalpy,
                        murphree=murphree, reflux_subcooled=reflux_subcooled)


@lru_cache(maxsize=8)
def _structure_functions(structure: Structure, forward: bool = False) -> Dict[str, ca.Function]:
    """Residual and Jacobian for one column structure (design or forward specifications)."""
    col = _bare(structure)
    w = ca.SX.sym("w", col.n_unknowns)
    p = ca.SX.sym("p", 5)
    r = _residuals(col, w, p, forward)
    return {"residual": ca.Function("residual", [w, p], [r]),
            "jacobian": ca.Function("jacobian", [w, p], [ca.jacobian(r, w)])}


@dataclass
class DesignPoint:
    """One design-mode solution (or failure). Flows lbmol/h, temperatures °F, duties BTU/h."""

    F: float
    z: float
    xD: float
    xB: float
    converged: bool
    L: float = float("nan")
    V: float = float("nan")
    D: float = float("nan")
    B: float = float("nan")
    QR: float = float("nan")               # reboiler duty
    QC: float = float("nan")               # condenser duty (heat removed)
    TB: float = float("nan")               # reboiler temperature
    TD: float = float("nan")               # top-tray temperature
    newton_iterations: int = 0
    continuation_steps: int = 0
    residual: float = float("nan")
    message: str = ""
    unknowns: Optional[np.ndarray] = field(default=None, repr=False)


def initial_guess(col: SteadyColumn, spec: Sequence[float], LV: Optional[Tuple[float, float]] = None) -> np.ndarray:
    """A start for Newton: compositions geometric in the impurity between x_B and x_D, bubble
    temperatures, constant molal flows from L, V (default: Table 3.1 nominal scaled with F)."""
    F, z, xD, xB = spec
    L, V = LV or (col.nominal_LV[0] * F / col.nominal[0], col.nominal_LV[1] * F / col.nominal[0])
    N, NF = col.N, col.NF
    s = np.linspace(0.0, 1.0, N + 1)
    # log-odds linear between bottom and top: spreads stages over both pinched ends
    lo, hi = np.log(xB / (1 - xB)), np.log(xD / (1 - xD))
    xs = 1.0 / (1.0 + np.exp(-(lo + s * (hi - lo))))
    w = np.zeros(col.n_unknowns)
    y_below = 0.0
    for i in range(N):
        T = thermo.bubble_point(float(xs[i]), col.pressure_atm)
        y_eq = float(thermo.y_star(float(xs[i]), T, col.pressure_atm))
        y = y_eq if i == 0 else y_below + col.eta * (y_eq - y_below)      # Murphree, as the model
        liquid = (L + (F if i < NF else 0.0)) if i > 0 else F * (xD - z) / (xD - xB)   # stage 1: B
        w[5 * i:5 * i + 5] = [xs[i], T / T_SCALE, y, liquid / F, V / F]
        y_below = y
    w[5 * N] = L / F
    w[5 * N + 1] = (SUBCOOLED_T_F if col.feed_subcooled else thermo.bubble_point(z, col.pressure_atm)) / T_SCALE
    k_reflux, k_liquid = col._extra_index()
    if k_reflux >= 0:
        w[k_reflux] = thermo.bubble_point(xD, col.pressure_atm) / T_SCALE
    if k_liquid >= 0:                        # x*, T* start at the tray's own x, T
        for i in range(1, N):
            w[k_liquid + 2 * (i - 1)] = w[5 * i]
            w[k_liquid + 2 * (i - 1) + 1] = w[5 * i + 1]
    return w


def _newton(col: SteadyColumn, w0: np.ndarray, p: np.ndarray, tol: float = 1e-10,
            max_iter: int = 25, forward: bool = False) -> Tuple[Optional[np.ndarray], int, float]:
    """CasADi's Newton rootfinder (line search, exact sparse Jacobian; flows and compositions
    constrained ≥ 0) from w0. Returns (w or None, iterations, |r|∞); None if it did not reach
    the tolerance (the continuation then shortens its step)."""
    solver = _rootfinder(_structure(col), tol, max_iter, forward)
    w = np.array(solver(w0, p)).ravel()
    r = _functions(col, forward)["residual"](w, p).full().ravel()
    norm = float(np.abs(r).max()) if np.all(np.isfinite(r)) else np.inf
    iterations = int(solver.stats().get("iter_count", 0) or 0)
    ok = norm < 10 * tol and solver.stats().get("success", False) is not False and _physical(col, w)
    return (w if ok else None), iterations, norm


def _physical(col: SteadyColumn, w: np.ndarray) -> bool:
    """Compositions in [0, 1] and flows ≥ 0: the rootfinder's constraints cover only the lower
    bounds, and a column equation set also has unphysical roots (x > 1 on the top trays)."""
    comps = w[np.r_[0:5 * col.N:5, 2:5 * col.N:5]]
    flows = w[np.r_[3:5 * col.N:5, 4:5 * col.N:5, 5 * col.N]]
    return bool(np.all((comps >= 0) & (comps <= 1)) and np.all(flows >= 0))


@lru_cache(maxsize=8)
def _rootfinder(structure: Structure, tol: float, max_iter: int, forward: bool = False) -> ca.Function:
    col = _bare(structure)
    N = col.N
    w = ca.SX.sym("w", col.n_unknowns)
    p = ca.SX.sym("p", 5)
    g = ca.Function("g", [w, p], [_residuals(col, w, p, forward)])
    nonnegative = [0] * col.n_unknowns                 # constraint code 1: >= 0
    for i in range(N):
        for k in (0, 2, 3, 4):                          # x, y, L, V of every stage
            nonnegative[5 * i + k] = 1
    nonnegative[5 * N] = 1                              # reflux
    _, k_liquid = col._extra_index()
    if k_liquid >= 0:
        for i in range(N - 1):
            nonnegative[k_liquid + 2 * i] = 1           # x* of every tray
    return ca.rootfinder("design", "newton", g, {
        "abstol": tol, "max_iter": max_iter, "constraints": nonnegative, "line_search": True,
        "error_on_fail": False, "show_eval_warnings": False})


def _point(col: SteadyColumn, spec: Sequence[float], w: np.ndarray, iterations: int, steps: int,
           residual: float) -> DesignPoint:
    F, z, xD, xB = spec
    N = col.N
    L = w[5 * N] * F
    V = w[4] * F
    T = [w[5 * i + 1] * T_SCALE for i in range(N)]
    D = F * (w[5 * (N - 1) + 4]) - L
    B = w[3] * F
    # duties from the reboiler and condenser energy balances
    E = BASES[col.enthalpy]
    h = lambda x, t: float(E.liquid(x, t))           # noqa: E731
    H = lambda y, t: float(E.vapour(y, t))           # noqa: E731
    QR = V * H(w[2], T[0]) + B * h(xB, T[0]) - w[5 + 3] * F * h(w[5], T[1])
    V_top = w[5 * (N - 1) + 4] * F
    QC = V_top * (H(xD, T[N - 1]) - float(E.subcooled(xD)))
    return DesignPoint(F, z, xD, xB, True, L=L, V=V, D=D, B=B, QR=QR, QC=QC, TB=T[0], TD=T[N - 1],
                       newton_iterations=iterations, continuation_steps=steps, residual=residual,
                       unknowns=w)


def solve_design(col: SteadyColumn, spec: Sequence[float], start: Optional[DesignPoint] = None,
                 eta: Optional[float] = None, max_halvings: int = 8) -> DesignPoint:
    """L, V, D, B, temperatures and duties for spec = (F, z, xD, xB).

    Newton from `start` (a converged neighbour, e.g. the previous grid point) or from the
    initial guess; if that fails, continuation along the straight line from the start's
    specification to the target, halving the step on failure (at most `max_halvings` times).
    A point that does not converge comes back with converged=False and the reason."""
    e = col.eta if eta is None else eta
    target = np.array([*spec, e], dtype=float)
    if start is None:
        w, its, res = _newton(col, initial_guess(col, spec), target)
        if w is not None:
            return _point(col, spec, w, its, 0, res)
        if tuple(spec) == tuple(col.nominal):
            return DesignPoint(*spec, False, newton_iterations=its, residual=res,
                               message=f"Newton from the initial guess failed (|r| = {res:.3g})")
        start = solve_design(col, col.nominal, eta=e)      # then continue from the nominal point
        if not start.converged:
            return DesignPoint(*spec, False, message="the nominal point did not converge: " + start.message)
    origin = np.array([start.F, start.z, start.xD, start.xB, e])
    w = start.unknowns.copy()
    done, step, steps, total_its = 0.0, 1.0, 0, 0
    halvings = 0
    res = np.nan
    while done < 1.0:
        s = min(1.0, done + step)
        trial, its, res = _newton(col, w, origin + s * (target - origin))
        total_its += its
        if trial is None:
            halvings += 1
            if halvings > max_halvings:
                return DesignPoint(*spec, False, newton_iterations=total_its, continuation_steps=steps,
                                   residual=res, message=f"continuation stalled at {done:.3f} of the way "
                                   f"from ({origin[0]:g}, {origin[1]:g}, {origin[2]:g}, {origin[3]:g})")
            step *= 0.5
            continue
        w, done, steps = trial, s, steps + 1
        step = min(1.0 - done, 2.0 * step) if done < 1.0 else step
    return _point(col, spec, w, total_its, steps, res)


def solve_forward(col: SteadyColumn, F: float, z: float, L: float, V: float, start: Optional[DesignPoint] = None,
                  eta: Optional[float] = None, max_halvings: int = 10) -> DesignPoint:
    """The steady state under given moves: x_D, x_B (and D, B, temperatures, duties) for feed F
    (lbmol/h), z and reflux L, boilup V (lbmol/h), at tray efficiency eta (default the column's).

    Continuation in (z, L/F, V/F) from `start` (a converged design or forward point at the same
    efficiency, e.g. the previous grid point; default: the nominal design point), halving the step
    on failure. The balances are per unit feed: the solution depends on F only through L/F, V/F."""
    if not (F > 0.0 and L >= 0.0 and V > 0.0 and 0.0 < z < 1.0):
        raise ValueError(f"forward specification F = {F}, z = {z}, L = {L}, V = {V}: need F, V > 0, L >= 0, 0 < z < 1")
    e = col.eta if eta is None else eta
    if start is None:
        start = solve_design(col, col.nominal, eta=e)
        if not start.converged:
            return DesignPoint(F, z, float("nan"), float("nan"), False, L=L, V=V,
                               message="the nominal design point did not converge: " + start.message)
    N = col.N
    w = start.unknowns.copy()
    target = np.array([F, z, L / F, V / F, e])
    origin = np.array([F, start.z, w[5 * N], w[4], e])
    done, step, steps, total_its, halvings, res = 0.0, 1.0, 0, 0, 0, np.nan
    while done < 1.0:
        s = min(1.0, done + step)
        # forward: near singular at high purity (the compositions hang on L/F - V/F), Newton with line
        # search needs hundreds of iterations there, each cheap
        trial, its, res = _newton(col, w, origin + s * (target - origin), max_iter=FORWARD_MAX_ITER, forward=True)
        total_its += its
        if trial is None:
            halvings += 1
            if halvings > max_halvings:
                return DesignPoint(F, z, float("nan"), float("nan"), False, L=L, V=V, newton_iterations=total_its,
                                   continuation_steps=steps, residual=res,
                                   message=f"forward continuation stalled at {done:.3f} of the way from "
                                           f"(z {origin[1]:g}, L/F {origin[2]:g}, V/F {origin[3]:g})")
            step *= 0.5
            continue
        w, done, steps = trial, s, steps + 1
        step = min(1.0 - done, 2.0 * step) if done < 1.0 else step
    return _point(col, (F, z, float(w[5 * (N - 1) + 2]), float(w[0])), w, total_its, steps, res)
