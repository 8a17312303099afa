"""The classical fourth-order Runge–Kutta step that the plants' generated C integrates with."""
from __future__ import annotations

import casadi as ca


def rk4_step(ode: ca.Function, x: ca.SX, u: ca.SX, p: ca.SX, h: ca.SX) -> ca.SX:
    """x(t + h) of dx/dt = ode(x, u, p) by one RK4 step, inputs held over the step."""
    k1 = ode(x, u, p)
    k2 = ode(x + h / 2 * k1, u, p)
    k3 = ode(x + h / 2 * k2, u, p)
    k4 = ode(x + h * k3, u, p)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
