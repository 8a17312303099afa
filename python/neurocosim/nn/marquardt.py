"""The bounded Levenberg–Marquardt routine MARQUARDT of S1 App. B (§2.6.4–2.7).

Minimises φ(x) = Σ_i (f_i(x) − y_i)² subject to x_min ≤ x ≤ x_max:

    β_k  = Σ_i (y_i − f_i) ∂f_i/∂x_k                 (gradient, Eq. 2.15)
    α_kl = Σ_i (∂f_i/∂x_k)(∂f_i/∂x_l)                (curvature, Eq. 2.19)
    α'_jj = α_jj (1 + λ),  α'_jk = α_jk              (Eq. 2.21)
    Σ_l α'_kl δx_l = β_k                             (Marquardt step, Eq. 2.22)

Damping (docs/sources.md D6, after Marquardt 1963; S1 §2.7's limits read as in D14): try λ/ν; if φ does not increase accept
it and set λ ← λ/ν; else try λ and keep it if φ decreases; else λ ← λ·ν until φ decreases. The
accepted point becomes the new base point. Convergence (Table B.3): no varied parameter with
|δx_j|/(τ + |x_j|) ≥ ε. Status codes follow Table B.4 where they apply to a native (not
reverse-communication) implementation; positive codes are this implementation's own.

The step equation is solved in Marquardt's correlation scaling (α*_kl = α_kl/√(α_kk α_ll), λ added
to the unit diagonal), which is algebraically Eq. 2.22 but better conditioned; the angle γ is
measured in the same scaled space, as Marquardt (1963) does. No gradient descent is used: every
step is a solve of Eq. 2.22 with numpy.linalg.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

# Table B.4 (negative) and this implementation's own (non-negative) status codes.
STATUS_CONVERGED = 0
STATUS_MAX_ITERATIONS = 1
STATUS_CALLBACK_STOP = 2
STATUS_NUMERICAL_DIFFICULTY = -1      # new base point, λ > 1, γ > 90°, not converged (warning)
STATUS_TOO_FEW_EQUATIONS = -2         # N < K
STATUS_NOTHING_TO_VARY = -3           # BV all 0
STATUS_RIDGE = -4                     # converged, but λ > 1 and γ > 45°
STATUS_OUT_OF_BOUNDS = -6             # a variable outside [BMIN, BMAX] on entry
STATUS_NO_PROGRESS = -7               # λ > 10 and not converged: a convergence constant may be too small
STATUS_NOT_EXACT = -8                 # equation-solving mode converged with φ above the error limit

STATUS_MESSAGES: Dict[int, str] = {
    STATUS_CONVERGED: "converged: every |dx_j|/(tau+|x_j|) < eps",
    STATUS_MAX_ITERATIONS: "iteration cap reached",
    STATUS_CALLBACK_STOP: "stopped by the callback",
    STATUS_NUMERICAL_DIFFICULTY: "new base point found but lambda > 1 and gamma > 90 deg: numerical difficulties",
    STATUS_TOO_FEW_EQUATIONS: "more unknowns than equations (N < K)",
    STATUS_NOTHING_TO_VARY: "no variables marked to vary",
    STATUS_RIDGE: "converged, but lambda > 1 and gamma > 45 deg: very slow progress, probably a ridge",
    STATUS_OUT_OF_BOUNDS: "a variable was outside [x_min, x_max] on entry",
    STATUS_NO_PROGRESS: "lambda grew beyond lambda_max without decreasing phi and not converged: "
                        "a convergence constant (eps) may be too small for the round-off level",
    STATUS_NOT_EXACT: "converged in equation-solving mode, but phi is above the error limit: "
                      "a relative minimum, not an exact solution",
}

Callback = Callable[[int, np.ndarray, float], Optional[bool]]


@dataclass
class MarquardtResult:
    """Outcome of `marquardt` (S1 App. B iteration counters, Table B.4 status)."""

    x: np.ndarray
    phi: float
    residuals: np.ndarray
    status: int
    message: str
    converged: bool
    iterations: int
    nfev: int                     # every call of `fun`, finite-difference calls included
    njev: int                     # Jacobian evaluations (analytic or finite-difference)
    lam: float
    gamma_deg: float              # angle of the last accepted step to steepest descent
    warnings: List[int] = field(default_factory=list)     # Table B.4 codes raised on the way
    phi_history: List[float] = field(default_factory=list)  # φ at every base point, start first


def _bounds(bounds, n: int):
    if bounds is None:
        return np.full(n, -np.inf), np.full(n, np.inf)
    lo, hi = bounds
    lo = np.broadcast_to(np.asarray(lo, float), (n,)).copy()
    hi = np.broadcast_to(np.asarray(hi, float), (n,)).copy()
    if np.any(lo > hi):
        raise ValueError("bounds need x_min <= x_max")
    return lo, hi


def forward_difference_jacobian(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, f0: np.ndarray,
                                lo: np.ndarray, hi: np.ndarray, vary: np.ndarray,
                                rel_step: float, tau: float) -> np.ndarray:
    """∂f_i/∂x_k by forward differences (S1 App. B, numerical derivatives); the step goes backwards when a
    forward step would leave the box, so f is only ever evaluated inside the bounds."""
    J = np.zeros((f0.size, x.size))
    for k in np.flatnonzero(vary):
        h = rel_step * max(abs(x[k]), tau)       # relative step, floored at τ's scale near 0
        if x[k] + h > hi[k]:
            h = -h
        xp = x.copy()
        xp[k] += h
        h = xp[k] - x[k]                          # the step actually representable
        J[:, k] = (np.asarray(fun(xp), float).reshape(-1) - f0) / h
    return J


def _solve_step(A: np.ndarray, g: np.ndarray, lam: float) -> np.ndarray:
    """δ from (α* + λ I) δ = β* (the scaled Eq. 2.22); least squares if singular."""
    M = A + lam * np.eye(A.shape[0])
    try:
        d = np.linalg.solve(M, g)
        if np.all(np.isfinite(d)):
            return d
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(M, g, rcond=None)[0]


def marquardt(fun: Callable[[np.ndarray], np.ndarray], x0: Sequence[float], y: Sequence[float] | None = None,
              jac: Callable[[np.ndarray], np.ndarray] | None = None,
              bounds: tuple | None = None, vary: Sequence[bool] | None = None, *,
              lam: float = 0.01, nu: float = 10.0, tau: float = 0.001, eps: float = 0.00002,
              phi_min: float = 0.0, error_limit: float = 1.0e-10, max_iterations: int = 100,
              lambda_max: float = 1.0e20, equation_solving: bool = False,
              fd_rel_step: float = 1.4901161193847656e-08, bound_rule: str = "halfway",
              callback: Callback | None = None) -> MarquardtResult:
    """Bounded Levenberg–Marquardt, the routine MARQUARDT of S1 App. B (§2.6.4–2.7).

    fun(x) → f (n,) model values; y (n,) targets (default 0, i.e. f are residuals);
    jac(x) → ∂f/∂x (n, k) or None for forward differences. bounds = (x_min, x_max) arrays or
    scalars; vary = BV mask (False: parameter held fixed). CC(1..6) = nu, lam, tau, eps, phi_min,
    error_limit with the source defaults. `equation_solving` marks a system of equations (φ should
    reach 0): converging with φ > error_limit then returns status −8. callback(iteration, x, φ) is
    called at every new base point; returning True stops (status 2), e.g. for early stopping.
    bound_rule: "halfway" (default; a component that would cross a bound moves halfway to it,
    reconstructed from the source's remark that solutions on a bound may not be found) or
    "clip" (projection onto the box).
    """
    if bound_rule not in ("halfway", "clip"):
        raise ValueError("bound_rule must be 'halfway' or 'clip'")
    x = np.array(x0, dtype=float).reshape(-1)
    k = x.size
    lo, hi = _bounds(bounds, k)
    vary_mask = np.ones(k, bool) if vary is None else np.asarray(vary, bool).reshape(-1)
    counters = {"nfev": 0, "njev": 0}

    def f_eval(v: np.ndarray) -> np.ndarray:
        counters["nfev"] += 1
        return np.asarray(fun(v), dtype=float).reshape(-1)

    def finish(status: int, f: np.ndarray, phi: float, it: int, lam_: float, gam: float,
               warnings: List[int], hist: List[float]) -> MarquardtResult:
        conv = status in (STATUS_CONVERGED, STATUS_RIDGE, STATUS_NOT_EXACT)
        return MarquardtResult(x=x.copy(), phi=float(phi), residuals=f - yv, status=status,
                               message=STATUS_MESSAGES[status], converged=conv, iterations=it,
                               nfev=counters["nfev"], njev=counters["njev"], lam=lam_,
                               gamma_deg=gam, warnings=warnings, phi_history=hist)

    # ---- entry checks (Table B.4: −6, −3, −2)
    if np.any(x < lo) or np.any(x > hi):
        yv = np.zeros(0) if y is None else np.asarray(y, float).reshape(-1)
        return MarquardtResult(x, np.nan, np.full(yv.size, np.nan), STATUS_OUT_OF_BOUNDS,
                               STATUS_MESSAGES[STATUS_OUT_OF_BOUNDS], False, 0, 0, 0, lam, np.nan)
    f = f_eval(x)
    yv = np.zeros_like(f) if y is None else np.asarray(y, float).reshape(-1)
    if yv.shape != f.shape:
        raise ValueError(f"fun returned {f.size} values but y has {yv.size}")
    r = yv - f
    phi = float(r @ r)
    hist = [phi]
    if not np.any(vary_mask):
        return finish(STATUS_NOTHING_TO_VARY, f, phi, 0, lam, np.nan, [], hist)
    if f.size < int(vary_mask.sum()):
        return finish(STATUS_TOO_FEW_EQUATIONS, f, phi, 0, lam, np.nan, [], hist)

    free = np.flatnonzero(vary_mask)
    warnings: List[int] = []
    gamma = np.nan
    J: np.ndarray | None = None
    it = 0
    while True:
        # ---- step 2: derivatives at the base point (reused while φ < φ_min, CC(5))
        if J is None or not phi < phi_min:
            if jac is None:
                J = forward_difference_jacobian(f_eval, x, f, lo, hi, vary_mask, fd_rel_step, tau)
            else:
                J = np.asarray(jac(x), dtype=float).reshape(f.size, k)
            counters["njev"] += 1
        Jf = J[:, free]
        alpha = Jf.T @ Jf                                   # Eq. 2.19
        beta = Jf.T @ r                                     # Eq. 2.15
        d = np.sqrt(np.diag(alpha))
        d[d == 0.0] = 1.0                                   # a dead parameter: leave it unscaled
        A = alpha / np.outer(d, d)
        g = beta / d

        # ---- steps 3–4: bounded Marquardt step with the λ/ν, λ, λ·ν damping rule
        def trial(lam_try: float):
            """Solve Eq. 2.22 and keep x + δx inside [x_min, x_max] by the bound rule."""
            dx = np.zeros(k)
            dx[free] = _solve_step(A, g, lam_try) / d
            xt = x + dx
            out_lo, out_hi = xt < lo, xt > hi
            if bound_rule == "halfway":
                # a variable that would leave the box moves halfway to the bound it would cross:
                # iterates stay strictly feasible (so a solution ON a bound is only approached,
                # the known limitation of [S1 B.2])
                dx = np.where(out_lo, 0.5 * (lo - x), np.where(out_hi, 0.5 * (hi - x), dx))
            else:                                            # "clip": project onto the box
                dx = np.where(out_lo, lo - x, np.where(out_hi, hi - x, dx))
            xt = np.clip(x + dx, lo, hi)                     # guard against round-off past a bound
            ft = f_eval(xt)
            rt = yv - ft
            phit = float(rt @ rt) if np.all(np.isfinite(rt)) else np.inf
            return xt, ft, rt, phit

        def small(xt: np.ndarray) -> bool:
            dx = (xt - x)[free]
            return int(np.count_nonzero(np.abs(dx) / (tau + np.abs(xt[free])) >= eps)) == 0

        accepted = None
        xt, ft, rt, phit = trial(lam / nu)
        if phit <= phi:
            lam = lam / nu
            accepted = (xt, ft, rt, phit)
        else:
            xt, ft, rt, phit = trial(lam)
            if phit < phi:
                accepted = (xt, ft, rt, phit)
            else:
                while True:
                    if small(xt):
                        break                                # step below ε: φ cannot drop further
                    lam *= nu
                    if lam > lambda_max:
                        break
                    xt, ft, rt, phit = trial(lam)
                    if phit < phi:
                        accepted = (xt, ft, rt, phit)
                        break
        if accepted is None:
            # no decrease possible: converged if the last trial step was already below ε
            status = STATUS_CONVERGED if small(xt) else STATUS_NO_PROGRESS
            if status == STATUS_CONVERGED and equation_solving and phi > error_limit:
                status = STATUS_NOT_EXACT
            return finish(status, f, phi, it, lam, gamma, warnings, hist)

        xt, ft, rt, phit = accepted
        step = (xt - x)[free] * d                            # the step in the scaled space
        ns, ng = np.linalg.norm(step), np.linalg.norm(g)
        gamma = float(np.degrees(np.arccos(np.clip(step @ g / (ns * ng), -1.0, 1.0)))) if ns > 0 and ng > 0 else 0.0
        converged = small(xt)
        x, f, r, phi = xt, ft, rt, phit
        it += 1
        hist.append(phi)

        # ---- step 6: convergence; Table B.4 diagnostics
        if converged:
            status = STATUS_RIDGE if (lam > 1.0 and gamma > 45.0) else STATUS_CONVERGED
            if equation_solving and phi > error_limit:
                status = STATUS_NOT_EXACT
            if callback is not None:
                callback(it, x.copy(), phi)
            return finish(status, f, phi, it, lam, gamma, warnings, hist)
        if lam > 1.0 and gamma > 90.0:
            warnings.append(STATUS_NUMERICAL_DIFFICULTY)
        if lam > 10.0 and (not warnings or warnings[-1] != STATUS_NO_PROGRESS):
            warnings.append(STATUS_NO_PROGRESS)
        if callback is not None and callback(it, x.copy(), phi):
            return finish(STATUS_CALLBACK_STOP, f, phi, it, lam, gamma, warnings, hist)
        if it >= max_iterations:                              # step 7: the drivers' cap
            return finish(STATUS_MAX_ITERATIONS, f, phi, it, lam, gamma, warnings, hist)
