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
    """Design data of one column (SPEC.md Table 3.1, geometry of §1.8)."""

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
    dt_internal: float         # default internal integration step, s (SPEC §1.6)
    step_fraction: float       # open-loop step size (±10 % lab, ±1 % high purity, SPEC §7.1)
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
    # (experiments/calibration.py, docs/fidelity/calibration.md). The drum holds M_B/30 (S1 §3.2).
    medium=MethanolWater1atm(), N=7, NF=3, F=0.35, z=0.3, L=0.132, V=0.243, eta=0.80,
    AT=0.03, hw=0.0417, lw=0.2, MB=0.08, MD=0.08 / 30, dt_internal=0.5, step_fraction=0.10,
    x_guess=(0.04, 0.89))

HIGH_PURITY = ColumnData(
    name="HighPurityColumn",
    description="45-stage high-purity methanol-water column at 2 atma (Ramchandran 1994, Ch. IV)",
    medium=MethanolWater2atm(), N=45, NF=19, F=800.0, z=0.12, L=180.0, V=258.0, eta=0.85,
    # Holdups recalibrated from SPEC §1.8 (AT 3.0 ft², MB 10, MD 4 lbmol) by one common factor 0.6,
    # so that the FOPDT time constants at the xD = 0.999 / xB = 0.001 base match Table 4.4 in the
    # geometric mean (docs/fidelity/report.md); weir height and length as in §1.8.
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


def column_equations(col: ColumnData, xs, u, p) -> Dict[str, ca.SX]:
    """Algebraic part and derivatives (per hour) for states xs, inputs u, parameters p.

    xs = [x[1..N+1], M[2..N]], u = [F, z, L, V, eta], p = [AT, hw, lw, MB, MD, faithfulVLE].
    Lists are 0-based here: x[0] is stage 1 (reboiler), x[N] the drum.
    """
    N, NF, m = col.N, col.NF, col.medium
    F, z, L, V, eta = (u[k] for k in range(5))
    AT, hw, lw, MB, MD, faithful = (p[k] for k in range(6))
    x = [xs[k] for k in range(N + 1)]
    M = [MB] + [xs[N + 1 + k] for k in range(N - 1)] + [MD]     # M[0] reboiler … M[N] drum

    # 1. vapour compositions: ideal reboiler, Murphree trays
    y = [m.y_star(x[0], faithful)]
    for i in range(1, N):
        y.append(y[i - 1] + eta * (m.y_star(x[i], faithful) - y[i - 1]))

    # 2. Francis-weir tray liquid rates; reflux enters the top tray
    Lt = [None] * (N + 1)
    for i in range(1, N):
        rho, amw = m.rhoL(x[i]), m.AMW(x[i])
        how = at_least(M[i] * amw / (rho * AT) - hw, 0.0)
        Lt[i] = SECONDS_PER_HOUR * WEIR_CONSTANT * lw * how ** 1.5 * rho / amw
    Lt[N] = L

    # 3. vapour rates from the algebraic energy balance (Eq. 4.9), bottom up
    hin = [m.hL(x[i]) for i in range(N)] + [m.hL120(x[N])]
    Ff = [F if i == NF - 1 else 0.0 for i in range(N + 1)]
    Vt = [V]
    for i in range(1, N):
        num = Lt[i + 1] * hin[i + 1] + Ff[i] * m.hF(z) + Vt[i - 1] * m.HV(y[i - 1]) - Lt[i] * m.hL(x[i])
        Vt.append(at_least(num / m.HV(y[i]), 0.0))

    # 4. products by perfect level control, clipped at zero (hydraulic-limit guard)
    B = at_least(Lt[1] - V, 0.0)
    D = at_least(Vt[N - 1] - L, 0.0)
    limit = ca.if_else(ca.logic_or(Lt[1] - V < 0, Vt[N - 1] - L < 0), 1.0, 0.0)

    # 5. derivatives
    dx = [None] * (N + 1)
    dM = []
    dx[0] = (Lt[1] * x[1] - V * y[0] - B * x[0]) / MB
    for i in range(1, N):
        dMi = Lt[i + 1] + Ff[i] + Vt[i - 1] - Lt[i] - Vt[i]
        dMx = Lt[i + 1] * x[i + 1] + Ff[i] * z + Vt[i - 1] * y[i - 1] - Lt[i] * x[i] - Vt[i] * y[i]
        dx[i] = (dMx - x[i] * dMi) / at_least(M[i], M_MIN)
        dM.append(dMi)
    dx[N] = (Vt[N - 1] * y[N - 1] - (L + D) * x[N]) / MD

    return {
        "dxs": ca.vertcat(*dx, *dM),
        "xD": x[N], "xB": x[0], "D": D, "B": B, "hydraulicLimit": limit,
        "T": ca.vertcat(*[m.T(x[i]) for i in range(N)]),
        "y": ca.vertcat(*y),
        "Lt": ca.vertcat(*Lt[1:]),          # stages 2..N+1 (N+1 = reflux)
        "Vt": ca.vertcat(*Vt),              # stages 1..N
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
