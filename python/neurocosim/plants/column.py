"""Tray-to-tray methanol–water column in CasADi: the equations of docs/column-model.md.

This is the implementation the FMU's C is generated from; `modelica_src/NeuroCoSim` holds the
same equations in Modelica, and tests/test_single_source.py proves the two agree.
Internal time unit: hours (flows lbmol/h). The FMU converts from seconds.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List

import casadi as ca
import numpy as np

from .media import Medium, MethanolWater1atm, MethanolWater2atm, at_least, clip
from .rk4 import rk4_step

WEIR_CONSTANT = 3.33      # Francis formula, Q in ft³/s with lengths in ft
M_MIN = 1e-9              # lbmol, floor of tray holdups (guards the division in dx/dt)
SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True)
class ColumnData:
    """Design data of one column (S1 Table 3.1, geometry of docs/sources.md D1)."""

    name: str
    description: str
    medium: Medium
    N: int                     # stages including the reboiler
    NF: int                    # feed stage, counted from the reboiler
    F: float                   # nominal feed, lbmol/h
    z: float                   # nominal feed composition, mf
    L: float                   # nominal reflux, lbmol/h
    V: float                   # nominal boilup, lbmol/h
    eta: float                 # Murphree vapour efficiency of the open-loop tests
    AT: float                  # tray liquid area, ft²
    hw: float                  # weir height, ft
    lw: float                  # weir length, ft
    MB: float                  # reboiler holdup, lbmol
    MD: float                  # condenser/drum holdup, lbmol
    dt_internal: float         # default internal integration step, s (docs/sources.md D2)
    step_fraction: float       # open-loop step size (±10 % lab, ±1 % high purity, S1 §4.3)
    x_guess: tuple = field(default=(0.04, 0.9))   # xB, xD of the default start profile

    @property
    def nx(self) -> int:
        return 2 * self.N

    @property
    def inputs(self) -> Dict[str, float]:
        return {"F": self.F, "z": self.z, "L": self.L, "V": self.V, "eta": self.eta}

    @property
    def parameters(self) -> Dict[str, float]:
        return {"AT": self.AT, "hw": self.hw, "lw": self.lw, "MB": self.MB, "MD": self.MD,
                "faithfulVLE": 0.0}

    def start_profile(self) -> np.ndarray:
        """A start profile for the state vector [x[1..N+1], M[2..N]]: linear compositions between
        x_guess and tray holdups with a crest that carries the nominal reflux."""
        x = np.linspace(self.x_guess[0], self.x_guess[1], self.N + 1)
        M = np.array([tray_holdup_for_flow(self, self.L * (1.5 if i < self.NF else 1.0), x[i - 1])
                      for i in range(2, self.N + 1)])
        return np.concatenate([x, M])


LAB = ColumnData(
    name="LabColumn",
    description="7-stage lab methanol-water column at 1 atma (Ramchandran 1994, Ch. IV)",
    # Feed stage, weir height and holdups are NOT GIVEN in S1 (Table 3.1 lost the cells): calibrated
    # on the published open-loop data, S1 Tables 4.1, 4.3, 4.5 and §4.4, by `neurocosim calibrate lab`
    # (experiments/columns/calibration.py, docs/fidelity/calibration.md). The drum holds M_B/30 (S1 §3.2).
    medium=MethanolWater1atm(), N=7, NF=3, F=0.35, z=0.3, L=0.132, V=0.243, eta=0.80,
    AT=0.03, hw=0.0417, lw=0.2, MB=0.08, MD=0.08 / 30, dt_internal=0.5, step_fraction=0.10,
    x_guess=(0.04, 0.89))

HIGH_PURITY = ColumnData(
    name="HighPurityColumn",
    description="45-stage high-purity methanol-water column at 2 atma (Ramchandran 1994, Ch. IV)",
    medium=MethanolWater2atm(), N=45, NF=19, F=800.0, z=0.12, L=180.0, V=258.0, eta=0.85,
    # Holdups recalibrated from docs/sources.md D1 (AT 3.0 ft², MB 10, MD 4 lbmol) by one common factor 0.6,
    # so that the FOPDT time constants at the xD = 0.999 / xB = 0.001 base match Table 4.4 in the
    # geometric mean (docs/fidelity/report.md); weir height and length as in D1.
    AT=1.8, hw=0.167, lw=1.0, MB=6.0, MD=2.4, dt_internal=1.0, step_fraction=0.01,
    x_guess=(0.0015, 0.9997))

COLUMNS: Dict[str, ColumnData] = {c.name: c for c in (LAB, HIGH_PURITY)}

INPUT_NAMES: List[str] = ["F", "z", "L", "V", "eta"]
PARAMETER_NAMES: List[str] = ["AT", "hw", "lw", "MB", "MD", "faithfulVLE"]


def tray_holdup_for_flow(col: ColumnData, L_flow: float, x: float) -> float:
    """Inverse Francis weir: holdup (lbmol) whose crest carries L_flow (lbmol/h) at composition x."""
    m = col.medium
    rho, amw = float(m.rhoL(x)), float(m.AMW(x))
    q = L_flow * amw / (rho * SECONDS_PER_HOUR)          # ft³/s
    how = (q / (WEIR_CONSTANT * col.lw)) ** (2.0 / 3.0)
    return (how + col.hw) * rho * col.AT / amw


def stage_properties(medium: Medium, x, faithful) -> List:
    """The properties of one stage's liquid that the balances use: y*(x), rhoL(x), AMW(x), hL(x)."""
    return [medium.y_star(x, faithful), medium.rhoL(x), medium.AMW(x), medium.hL(x)]


def column_equations(col: ColumnData, xs, u, p, chain=None, props=None, temps=None) -> Dict[str, ca.SX]:
    """Algebraic part and derivatives (per hour) for states xs, inputs u, parameters p.

    xs = [x[1..N+1], M[2..N]], u = [F, z, L, V, eta], p = [AT, hw, lw, MB, MD, faithfulVLE].
    Lists are 0-based here: x[0] is stage 1 (reboiler), x[N] the drum.

    props[i] = stage_properties of x[i] (i = 0..N) and temps[i] = T(x[i]) (i < N), when given,
    replace their evaluation here (the FMU's C evaluates them in a loop over the stages).
    chain = (ya, Va): symbols for the vapour compositions y[1..N] and rates Vt[2..N]. Then every
    y and Vt on a right-hand side is the symbol, so each expression involves its own and the
    neighbouring stages only, and "phi" holds the recursions of steps 1 and 3 (y = phi solves
    them). The Jacobian of [dxs; a - phi] in (xs, a) is block-tridiagonal; the ODE Jacobian is
    its Schur complement (the bottom-up recursions make that one dense below the diagonal).
    """
    N, NF, m = col.N, col.NF, col.medium
    F, z, L, V, eta = (u[k] for k in range(5))
    AT, hw, lw, MB, MD, faithful = (p[k] for k in range(6))
    x = [xs[k] for k in range(N + 1)]
    M = [MB] + [xs[N + 1 + k] for k in range(N - 1)] + [MD]     # M[0] reboiler … M[N] drum
    ya = None if chain is None else [chain[0][k] for k in range(N)]
    Va = None if chain is None else [V] + [chain[1][k] for k in range(N - 1)]
    P = props if props is not None else [stage_properties(m, x[i], faithful) for i in range(N + 1)]
    y_star, rhoL, amw, hL = ([P[i][k] for i in range(N + 1)] for k in range(4))

    # 1. vapour compositions: ideal reboiler, Murphree trays
    y = [y_star[0]]
    for i in range(1, N):
        below = y[i - 1] if chain is None else ya[i - 1]
        y.append(below + eta * (y_star[i] - below))
    Y = y if chain is None else ya

    # 2. Francis-weir tray liquid rates; reflux enters the top tray
    Lt = [None] * (N + 1)
    for i in range(1, N):
        how = at_least(M[i] * amw[i] / (rhoL[i] * AT) - hw, 0.0)
        Lt[i] = SECONDS_PER_HOUR * WEIR_CONSTANT * lw * how ** 1.5 * rhoL[i] / amw[i]
    Lt[N] = L

    # 3. vapour rates from the algebraic energy balance (Eq. 4.9), bottom up
    hin = hL[:N] + [m.hL120(x[N])]
    Ff = [F if i == NF - 1 else 0.0 for i in range(N + 1)]
    Vt = [V]
    for i in range(1, N):
        below = Vt[i - 1] if chain is None else Va[i - 1]
        num = Lt[i + 1] * hin[i + 1] + Ff[i] * m.hF(z) + below * m.HV(Y[i - 1]) - Lt[i] * hL[i]
        Vt.append(at_least(num / m.HV(Y[i]), 0.0))
    VT = Vt if chain is None else Va

    # 4. products by perfect level control, clipped at zero (hydraulic-limit guard)
    B = at_least(Lt[1] - V, 0.0)
    D = at_least(VT[N - 1] - L, 0.0)
    limit = ca.if_else(ca.logic_or(Lt[1] - V < 0, VT[N - 1] - L < 0), 1.0, 0.0)

    # 5. derivatives
    dx = [None] * (N + 1)
    dM = []
    dx[0] = (Lt[1] * x[1] - V * Y[0] - B * x[0]) / MB
    for i in range(1, N):
        dMi = Lt[i + 1] + Ff[i] + VT[i - 1] - Lt[i] - VT[i]
        dMx = Lt[i + 1] * x[i + 1] + Ff[i] * z + VT[i - 1] * Y[i - 1] - Lt[i] * x[i] - VT[i] * Y[i]
        dx[i] = (dMx - x[i] * dMi) / at_least(M[i], M_MIN)
        dM.append(dMi)
    dx[N] = (VT[N - 1] * Y[N - 1] - (L + D) * x[N]) / MD

    return {
        "dxs": ca.vertcat(*dx, *dM),
        "xD": x[N], "xB": x[0], "D": D, "B": B, "hydraulicLimit": limit,
        "T": ca.vertcat(*(temps if temps is not None else [m.T(x[i]) for i in range(N)])),
        "y": ca.vertcat(*Y),
        "Lt": ca.vertcat(*Lt[1:]),          # stages 2..N+1 (N+1 = reflux)
        "Vt": ca.vertcat(*VT),              # stages 1..N
        "phi": ca.vertcat(*y, *Vt[1:]),     # the recursions (chain given: of the symbols)
    }


OUTPUT_BLOCKS = ("xD", "xB", "D", "B", "hydraulicLimit", "T", "y", "Lt", "Vt")


def output_layout(col: ColumnData) -> List[tuple]:
    """(name, length) of the blocks of the output vector of the `outputs` function, in order."""
    n = col.N
    return [("xD", 1), ("xB", 1), ("D", 1), ("B", 1), ("hydraulicLimit", 1),
            ("T", n), ("y", n), ("Lt", n), ("Vt", n)]


def _clip_states(col: ColumnData, xs):
    n1 = col.N + 1
    return ca.vertcat(clip(xs[:n1], 0.0, 1.0), at_least(xs[n1:], M_MIN))


def casadi_functions(col: ColumnData) -> Dict[str, ca.Function]:
    """The CasADi functions the FMU is generated from (time in hours inside, step h in hours)."""
    xs = ca.SX.sym("xs", col.nx)
    u = ca.SX.sym("u", len(INPUT_NAMES))
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    h = ca.SX.sym("h")
    eq = column_equations(col, xs, u, p)
    f = ca.Function("ode", [xs, u, p], [eq["dxs"]])
    outs = ca.vertcat(*[eq[name] for name, _ in output_layout(col)])

    euler = xs + h * eq["dxs"]
    rk4 = rk4_step(f, xs, u, p, h)
    return {
        "ode": f,
        "jacobian": ca.Function("jacobian", [xs, u, p], [ca.densify(ca.jacobian(eq["dxs"], xs))]),
        "outputs": ca.Function("outputs", [xs, u, p], [outs]),
        "step_euler": ca.Function("step_euler", [xs, u, p, h], [_clip_states(col, euler)]),
        "step_rk4": ca.Function("step_rk4", [xs, u, p, h], [_clip_states(col, rk4)]),
    }


def chain_size(col: ColumnData) -> int:
    """Algebraic unknowns of the FMU's linear systems: y[1..N] and Vt[2..N]."""
    return 2 * col.N - 1


def fmu_functions(col: ColumnData) -> Dict[str, ca.Function]:
    """The CasADi functions the FMU's C is generated from (time in hours):

    * ode(xs, u, p) -> (dxs, a): the right-hand side and the recursions' values a = [y, Vt[2..N]];
    * fjac(xs, u, p) -> (dxs, a, K): the same and K, the Jacobian of [-dxs; a - phi] in (xs, a)
      at those a (block-tridiagonal; ode_solvers.h turns it into solves with the ODE Jacobian);
    * outputs(xs, a, u, p): the `output_layout` blocks from the states and a, without recursion.

    Each is a loop over the stages for the media properties (one small function mapped over the
    stages) around the balances in flat form, so the C grows with the number of stages only in
    the balances. The integrators (Euler, RK4, RODAS3) are C over ode (fmus/common/ode_solvers.c).
    """
    N, nx, m = col.N, col.nx, col.medium
    na = chain_size(col)
    # one stage: its properties, their derivatives in x, its temperature
    xi, fv = ca.SX.sym("x"), ca.SX.sym("faithful")
    props = ca.vertcat(*stage_properties(m, xi, fv))
    f_props = ca.Function("props", [xi, fv], [props])
    f_dprops = ca.Function("dprops", [xi, fv], [props, ca.jacobian(props, xi)])
    f_temp = ca.Function("temp", [xi], [m.T(xi)])
    # the balances with the stage properties as inputs (flat SX)
    xs, u, p = ca.SX.sym("xs", nx), ca.SX.sym("u", len(INPUT_NAMES)), ca.SX.sym("p", len(PARAMETER_NAMES))
    ya, Va, Ts = ca.SX.sym("ya", N), ca.SX.sym("Va", N - 1), ca.SX.sym("T", N)
    a = ca.vertcat(ya, Va)
    Pm = ca.SX.sym("P", 4, N + 1)
    plist = [[Pm[k, i] for k in range(4)] for i in range(N + 1)]
    eq = column_equations(col, xs, u, p, props=plist)
    local = column_equations(col, xs, u, p, chain=(ya, Va), props=plist, temps=[Ts[i] for i in range(N)])
    f_bal = ca.Function("balances", [xs, Pm, u, p], [eq["dxs"], eq["phi"]])
    # K = R_x + R_P dP/dx + [0, R_a]: property k of stage i depends on x[i] only
    dPm = ca.SX.sym("dP", 4, N + 1)
    R = ca.vertcat(-local["dxs"], a - local["phi"])
    RP = ca.jacobian(R, ca.vec(Pm))
    dP = ca.SX(ca.Sparsity.triplet(4 * (N + 1), nx, [k + 4 * i for i in range(N + 1) for k in range(4)],
                                   [i for i in range(N + 1) for _ in range(4)]), ca.vec(dPm))
    K = ca.Function("K", [xs, a, Pm, dPm, u, p], [ca.horzcat(ca.jacobian(R, xs) + ca.mtimes(RP, dP), ca.jacobian(R, a))])
    # with the balances in one function: the Jacobian shares their intermediate values
    f_jac = ca.Function("balances_jacobian", [xs, Pm, dPm, u, p],
                        [eq["dxs"], eq["phi"], K(xs, eq["phi"], Pm, dPm, u, p)], {"cse": True})
    f_out = ca.Function("local_outputs", [xs, a, Pm, Ts, u, p],
                        [ca.vertcat(*[local[name] for name, _ in output_layout(col)])])
    # the FMU's functions
    X, U, Pp, A = ca.MX.sym("xs", nx), ca.MX.sym("u", len(INPUT_NAMES)), ca.MX.sym("p", len(PARAMETER_NAMES)), \
        ca.MX.sym("a", na)
    comp = X[:N + 1].T
    Pv = f_props.map(N + 1)(comp, Pp[5])
    dx, phi = f_bal(X, Pv, U, Pp)
    dxj, phij, Kj = f_jac(X, *f_dprops.map(N + 1)(comp, Pp[5]), U, Pp)
    return {
        "ode": ca.Function("ode", [X, U, Pp], [dx, phi]),
        "fjac": ca.Function("fjac", [X, U, Pp], [dxj, phij, Kj]),
        "outputs": ca.Function("outputs", [X, A, U, Pp], [f_out(X, A, Pv, f_temp.map(N)(X[:N].T), U, Pp)]),
    }
