"""experiments/columns/forward_gains.py: the forward net's steady-state gains beside the plant's."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.columns.forward_gains import POINTS, gain_rows, gains, rga11, table


def test_gains_of_a_linear_model_are_its_matrix():
    A = np.array([[0.5, -0.25], [0.125, -1.0]])
    J = gains(lambda F, z, L, V: A @ np.array([L, V]), 1.0, 0.3, 2.0, 3.0)
    np.testing.assert_allclose(J, A, rtol=1e-10)
    assert rga11(A) == pytest.approx(0.5 * -1.0 / (0.5 * -1.0 + 0.25 * 0.125))


@pytest.mark.parametrize("column", ["LabColumn", "HighPurityColumn"])
def test_net_and_plant_gains_agree_in_direction_at_the_nominal_point(built_fmus, column):
    """At the plant's own moves for the nominal products both the committed forward net and the plant
    FMU raise lx_D and lx_B with L and lower them with V (the directions NN_MBC's solve relies on),
    and the table prints one row per point."""
    assert not built_fmus, built_fmus
    rows = gain_rows(column, fmu_path(column, 2, DIST), points=POINTS[column][:1])
    r = rows[0]
    signs = np.array([[1, -1], [1, -1]])
    assert np.all(np.sign(r["net"]) == signs) and np.all(np.sign(r["plant"]) == signs)
    assert r["L"] > 0 and r["V"] > r["L"]
    assert table(rows).count("\n") == 2
