"""Chemostat of the bioprocess chapter (S2 Eqs. 37–39 are images: docs/sources.md D13) in CasADi: Monod growth with a
growth-associated product, the equations the FMU's C is generated from.

    μ(s)  = μ_M s / (K_s + s)
    dx/dt = (μ(s) − D) x
    ds/dt = D (s_F − s) − μ(s) x / Y_xs
    dp/dt = Y_px μ(s) x − D p

[S2] names μ_M, K_s, Y (yield), D and V but gives the equations only as images; these are the
standard chemostat balances with the parameters of docs/sources.md D13 (μ_M 0.5 min⁻¹, K_s 1 g/L, Y_xs 0.5,
Y_px 0.3, s_F 10 g/L, nominal D 0.25 min⁻¹: s 1.0, x 4.5, p 1.35 g/L; washout at D ≥ μ_M s_F /
(K_s + s_F) = 0.4545 min⁻¹). Time in minutes inside, concentrations g/L.

States x = [x (biomass), s (substrate), p (product)]; inputs u = [D (1/min), s_F (g/L)].
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

import casadi as ca

from .rk4 import rk4_step

STATE_NAMES = ("X", "S", "P")
INPUT_NAMES = ("D", "S_feed")
PARAMETER_NAMES = ("mu_max", "K_s", "Y_xs", "Y_px")


@dataclass(frozen=True)
class ChemostatData:
    name: str = "Chemostat"
    mu_max: float = 0.5          # 1/min
    K_s: float = 1.0             # g/L
    Y_xs: float = 0.5            # g biomass / g substrate
    Y_px: float = 0.3            # g product / g biomass
    S_feed: float = 10.0         # g/L
    D: float = 0.25              # 1/min, nominal dilution rate
    dt_internal: float = 0.01    # min, internal RK4 step (fastest time scale ≈ 1/(μ_M + D) ≈ 1.3 min)

    def parameters(self) -> Dict[str, float]:
        return {"mu_max": self.mu_max, "K_s": self.K_s, "Y_xs": self.Y_xs, "Y_px": self.Y_px}

    @property
    def washout_D(self) -> float:
        """Dilution rate at and above which the biomass washes out, for the nominal feed (1/min)."""
        return self.mu_max * self.S_feed / (self.K_s + self.S_feed)


def steady_state(data: ChemostatData, D: float, S_feed: float) -> Tuple[float, float, float]:
    """(x, s, p) at steady state: the growing one if it exists, else washout (x = p = 0, s = s_F)."""
    if D > 0 and D < data.mu_max:
        s = data.K_s * D / (data.mu_max - D)
        if s < S_feed:
            x = data.Y_xs * (S_feed - s)
            return x, s, data.Y_px * x
    return 0.0, S_feed, 0.0


def _model(x, u, p):
    P = dict(zip(PARAMETER_NAMES, [p[k] for k in range(len(PARAMETER_NAMES))]))
    X, S, Pr = (ca.fmax(x[k], 0.0) for k in range(3))       # concentrations cannot go negative
    D, SF = ca.fmax(u[0], 0.0), ca.fmax(u[1], 0.0)
    mu = P["mu_max"] * S / (P["K_s"] + S)
    dx = ca.vertcat((mu - D) * X, D * (SF - S) - mu * X / P["Y_xs"], P["Y_px"] * mu * X - D * Pr)
    return dx, ca.vertcat(X, S, Pr, mu)


def casadi_functions() -> Dict[str, ca.Function]:
    """ode(x, u, p), outputs(x, u, p) = [X, S, P, μ] and a classical RK4 step with the states
    clipped at 0 (a concentration below zero is round-off, not chemistry)."""
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    h = ca.SX.sym("h")
    dx, y = _model(x, u, p)
    ode = ca.Function("ode", [x, u, p], [dx])
    step = ca.fmax(rk4_step(ode, x, u, p, h), 0.0)
    return {"ode": ode, "outputs": ca.Function("outputs", [x, u, p], [y]),
            "step_rk4": ca.Function("step_rk4", [x, u, p, h], [step])}


def fmu_functions() -> Dict[str, ca.Function]:
    """What the FMU's C is generated from: ode(x, u, p), fjac(x, u, p) -> (dx, Jacobian of -dx)
    and outputs(x, u, p); the integrators are C over them (fmus/common/ode_solvers.c), the
    clipping at 0 after each step in chemostat.c."""
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    dx, y = _model(x, u, p)
    return {"ode": ca.Function("ode", [x, u, p], [dx]),
            "fjac": ca.Function("fjac", [x, u, p], [dx, ca.jacobian(-dx, x)]),
            "outputs": ca.Function("outputs", [x, u, p], [y])}
