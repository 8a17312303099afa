"""The S1 §3.3 data designs and the data-set CSV format."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.steady.column import HIGH_PURITY, LAB, SPEC_NAMES
from neurocosim.steady.data import HEADER, read_csv, write_csv
from neurocosim.steady.designs import EXCLUSION, intermediate_design, levels, training_design


@pytest.mark.parametrize("col, n, counts", [(LAB, 81, (3, 3, 3, 3)), (HIGH_PURITY, 375, (5, 3, 5, 5))])
def test_training_design_is_the_full_factorial(col, n, counts):
    X = training_design(col)
    assert X.shape == (n, 4)
    assert len({tuple(r) for r in X}) == n
    for k, name in enumerate(SPEC_NAMES):
        values = np.unique(X[:, k])
        assert len(values) == counts[k]
        assert values[0] == col.ranges[name][0] and values[-1] == col.ranges[name][1]
    # snake order: each point differs from its predecessor in one variable by one level
    lv = levels(col)
    index = np.column_stack([np.searchsorted(lv[name], X[:, k]) for k, name in enumerate(SPEC_NAMES)])
    assert np.all(np.abs(np.diff(index, axis=0)).sum(axis=1) == 1)


def test_spec_levels():
    assert levels(LAB)["F"].tolist() == pytest.approx([0.164, 0.376, 0.588])
    assert levels(HIGH_PURITY)["xD"].tolist() == pytest.approx([0.9985, 0.99875, 0.999, 0.99925, 0.9995])
    assert levels(HIGH_PURITY)["z"].tolist() == pytest.approx([0.10, 0.12, 0.14])


@pytest.mark.parametrize("col, n", [(LAB, 100), (HIGH_PURITY, 250)])
def test_intermediate_design(col, n):
    X = intermediate_design(col)
    assert X.shape == (n, 4)
    np.testing.assert_array_equal(X, intermediate_design(col))           # seeded
    lv = levels(col)
    for k, name in enumerate(SPEC_NAMES):
        lo, hi = col.ranges[name]
        assert np.all((X[:, k] >= lo) & (X[:, k] <= hi))
    # no point sits on a training level in every coordinate
    near = np.ones(n, dtype=bool)
    for k, name in enumerate(SPEC_NAMES):
        lo, hi = col.ranges[name]
        near &= np.min(np.abs(X[:, k][:, None] - lv[name][None, :]), axis=1) <= EXCLUSION * (hi - lo)
    assert not near.any()


def test_csv_has_units_and_round_trips(tmp_path):
    rows = [dict(F=0.35, z=0.3, xD=0.92, xB=0.025, converged=True, L=0.14, V=0.25, D=0.1, B=0.25, QR=1e3,
                 QC=9e2, TB=200.0, TD=150.0, newton_iterations=5, continuation_steps=0, message=""),
            dict(F=0.5, z=0.3, xD=0.95, xB=0.02, converged=False, L=float("nan"), V=float("nan"),
                 D=float("nan"), B=float("nan"), QR=float("nan"), QC=float("nan"), TB=float("nan"),
                 TD=float("nan"), newton_iterations=60, continuation_steps=3, message="stalled")]
    path = write_csv(rows, tmp_path / "d.csv")
    assert path.read_text().splitlines()[0] == ",".join(HEADER)
    assert HEADER[0] == "F [lbmol/h]" and "QR [BTU/h]" in HEADER and "TB [degF]" in HEADER
    data = read_csv(path)
    assert data["L"][0] == 0.14 and np.isnan(data["L"][1])
    assert data["converged"].tolist() == [1.0, 0.0] and data["message"][1] == "stalled"
