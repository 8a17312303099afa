"""Acceptance tests LM-1, LM-2, LM-3 of the bounded Levenberg–Marquardt routine (S1 App. B)."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.nn.marquardt import (STATUS_CALLBACK_STOP, STATUS_CONVERGED, STATUS_MAX_ITERATIONS,
                                     STATUS_NOTHING_TO_VARY, STATUS_OUT_OF_BOUNDS, STATUS_TOO_FEW_EQUATIONS,
                                     marquardt)

# ---------------------------------------------------------------- LM-1: chemical equilibrium
# CH4 + H2O = CO + 3 H2 (I); CO + H2O = CO2 + H2 (II); order (CH4, H2O, CO, H2, CO2)
STOICH = np.array([[-1, -1, 1, 3, 0], [0, -1, -1, 1, 1]], dtype=float)
K_EQ = np.array([0.54, 2.49])          # K_I = 0.54 as coded in the source (S1 App. B, example 1; the text says 0.59)


def lm1_moles(e: np.ndarray) -> np.ndarray:
    e1, e2 = e
    return np.array([6.0 - e1, 5.0 - e1 - e2, e1 - e2, 3.0 * e1 + e2, e2])


def lm1_residuals(e: np.ndarray) -> np.ndarray:
    n = lm1_moles(e)
    y = np.maximum(n / n.sum(), 1e-10)                 # mole fractions floored at 1e-10, P = 1 atm
    return -np.log(K_EQ) + STOICH @ np.log(y)


def test_lm1_chemical_equilibrium():
    r = marquardt(lm1_residuals, [0.0, 0.0], bounds=(-100.0, 100.0), equation_solving=True)
    assert r.status == STATUS_CONVERGED and r.converged
    assert r.x == pytest.approx([2.4219, 0.84218], abs=1e-4)
    assert lm1_moles(r.x) == pytest.approx([3.5781, 1.7359, 1.5797, 8.1079, 0.84218], abs=1e-4)
    assert r.phi < 1e-10                               # the source's error sequence ends at 7.43e-11
    assert r.nfev > 0 and r.njev > 0 and r.iterations > 0


# ---------------------------------------------------------------- LM-2: 3 nonlinear equations
def lm2_f(x: np.ndarray) -> np.ndarray:
    x1, x2, x3 = x
    # each equation divided by its right-hand side so that every target is 1
    return np.array([(3 * x1 + x2 + 2 * x3 ** 2) / 3.0,
                     (-3 * x1 + 5 * x2 ** 2 + 2 * x1 * x3) / 1.0,
                     (25 * x1 * x2 + 20 * x3) / -12.0])


def test_lm2_nonlinear_equations():
    r = marquardt(lm2_f, [1.0, 1.0, 1.0], y=[1.0, 1.0, 1.0], bounds=(-20.0, 20.0), equation_solving=True)
    assert r.status == STATUS_CONVERGED
    assert r.x == pytest.approx([-2.41352, 0.91465, 2.15939], abs=1e-5)
    assert r.phi < 1e-12


# ---------------------------------------------------------------- LM-3: bi-exponential fit
T3 = np.array([540, 900, 1260, 1800, 2340, 2880, 3600, 4500, 5400], dtype=float)
Y3 = np.array([0.173, 0.292, 0.369, 0.429, 0.465, 0.486, 0.504, 0.521, 0.535])
X0_3 = [0.11400253, 6.856597e-4, -1.7036566, -5.3485967e-4]
BOUNDS_3 = ([0.0, 0.0, -1.8, -0.1], [0.5, 0.005, 0.0, 0.0])


def lm3_f(a: np.ndarray) -> np.ndarray:
    return a[0] * np.exp(a[1] * T3) + a[2] * np.exp(a[3] * T3)


def test_lm3_biexponential_fit():
    r = marquardt(lm3_f, X0_3, y=Y3, bounds=BOUNDS_3)
    assert r.status == STATUS_CONVERGED
    assert r.x == pytest.approx([0.45541, 3.0139e-5, -0.61616, -1.3966e-3], rel=1e-3)
    assert r.phi == pytest.approx(9.0933e-6, rel=0.01)


def test_lm3_analytic_jacobian_agrees():
    def jac(a):
        e2, e4 = np.exp(a[1] * T3), np.exp(a[3] * T3)
        return np.column_stack([e2, a[0] * T3 * e2, e4, a[2] * T3 * e4])

    r = marquardt(lm3_f, X0_3, y=Y3, jac=jac, bounds=BOUNDS_3)
    assert r.converged
    assert r.phi == pytest.approx(9.0933e-6, rel=0.01)
    fd = marquardt(lm3_f, X0_3, y=Y3, bounds=BOUNDS_3)
    assert r.x == pytest.approx(fd.x, rel=1e-3)
    assert r.nfev < fd.nfev                            # no finite-difference calls
    assert r.njev >= r.iterations


# ---------------------------------------------------------------- bounds, callback, status codes
def test_bounds_respected_at_every_evaluation():
    seen = []

    def f(x):
        seen.append(np.array(x))
        return lm3_f(x)

    r = marquardt(f, X0_3, y=Y3, bounds=BOUNDS_3)
    lo, hi = map(np.asarray, BOUNDS_3)
    allx = np.array(seen)
    assert np.all(allx >= lo) and np.all(allx <= hi)
    assert np.all(r.x >= lo) and np.all(r.x <= hi)
    assert len(seen) == r.nfev


def test_active_bound_unconstrained_minimum_outside():
    # minimum of (x-3)^2 + (y+1)^2 lies outside the box [0, 2] x [0, 2]: approach the corner (2, 0)
    r = marquardt(lambda v: np.array([v[0] - 3.0, v[1] + 1.0]), [1.0, 1.0], bounds=([0, 0], [2, 2]),
                  max_iterations=200)
    assert np.all(r.x >= 0) and np.all(r.x <= 2)
    assert r.x == pytest.approx([2.0, 0.0], abs=1e-3)


def test_callback_true_stops():
    calls = []

    def cb(it, x, phi):
        calls.append((it, phi))
        return it >= 2

    r = marquardt(lm3_f, X0_3, y=Y3, bounds=BOUNDS_3, callback=cb)
    assert r.status == STATUS_CALLBACK_STOP and not r.converged
    assert r.iterations == 2 and [c[0] for c in calls] == [1, 2]
    assert calls[-1][1] == r.phi
    assert calls[1][1] <= calls[0][1]                  # every accepted base point lowers phi


def test_iteration_cap_and_entry_checks():
    r = marquardt(lm3_f, X0_3, y=Y3, bounds=BOUNDS_3, max_iterations=3)
    assert r.status == STATUS_MAX_ITERATIONS and r.iterations == 3
    assert marquardt(lm3_f, [1.0, 0, 0, 0], y=Y3, bounds=BOUNDS_3).status == STATUS_OUT_OF_BOUNDS
    assert marquardt(lm3_f, X0_3, y=Y3, vary=[False] * 4).status == STATUS_NOTHING_TO_VARY
    assert marquardt(lambda x: x[:1], [1.0, 2.0]).status == STATUS_TOO_FEW_EQUATIONS


def test_vary_mask_holds_parameters_fixed():
    r = marquardt(lm2_f, [1.0, 1.0, 1.0], y=[1.0, 1.0, 1.0], vary=[True, False, True], bounds=(-20, 20))
    assert r.x[1] == 1.0
    assert r.phi_history == sorted(r.phi_history, reverse=True)
