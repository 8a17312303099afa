"""The design model's forward mode (steady.column.solve_forward): given (F, z, L, V) it finds the
steady state whose design solve asked for them, independent of F at fixed L/F, V/F, and moves the
products the way the column does (more reflux: both richer, more boilup: both leaner)."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.steady.column import HIGH_PURITY, LAB, solve_design, solve_forward


@pytest.mark.parametrize("col", [LAB, HIGH_PURITY], ids=lambda c: c.name)
def test_forward_inverts_the_design_solve(col):
    F0, z0, xD, xB = col.nominal
    spec = (F0 * 1.1, z0 * 0.9, xD, xB)
    d = solve_design(col, spec)
    assert d.converged
    f = solve_forward(col, d.F, d.z, d.L, d.V)            # from the nominal design point
    assert f.converged, f.message
    np.testing.assert_allclose([f.xD, f.xB], [xD, xB], rtol=1e-7)
    np.testing.assert_allclose([f.D, f.B], [d.D, d.B], rtol=1e-7)
    g = solve_forward(col, 2 * d.F, d.z, 2 * d.L, 2 * d.V, start=f)   # per unit feed
    np.testing.assert_allclose([g.xD, g.xB], [xD, xB], rtol=1e-7)


def test_forward_gain_directions_at_high_purity():
    col = HIGH_PURITY
    d = solve_design(col, col.nominal)
    more_l = solve_forward(col, d.F, d.z, d.L * 1.01, d.V, start=d)
    more_v = solve_forward(col, d.F, d.z, d.L, d.V * 1.01, start=d)
    assert more_l.converged and more_v.converged
    assert more_l.xD > d.xD and more_l.xB > d.xB
    assert more_v.xD < d.xD and more_v.xB < d.xB


def test_forward_refuses_a_bad_specification():
    with pytest.raises(ValueError, match="F = 0"):
        solve_forward(LAB, 0.0, 0.3, 0.1, 0.2)
