"""The data designs of S1 §3.3 (docs/sources.md D6): full factorial training grids on the Table 3.1 operating
ranges and Latin-hypercube sets between the training levels — the test sets, and smaller
selection sets (another seed) on which the best of the training restarts is chosen: held-out grid
points cannot show what a net does between the levels, where the controller inverts it."""
from __future__ import annotations

from typing import Dict, List, Sequence

import numpy as np
from scipy.stats import qmc

from .column import SPEC_NAMES, SteadyColumn

# levels per design variable (S1 §3.3): lab 3 x 3 x 3 x 3 = 81, high purity 5 (F) x 3 (z) x 5 x 5 = 375
LEVEL_COUNTS: Dict[str, Dict[str, int]] = {
    "LabColumn": {"F": 3, "z": 3, "xD": 3, "xB": 3},
    "HighPurityColumn": {"F": 5, "z": 3, "xD": 5, "xB": 5},
}
TEST_SIZES: Dict[str, int] = {"LabColumn": 100, "HighPurityColumn": 250}
TEST_SEED = 20261214
SELECTION_SIZES: Dict[str, int] = {"LabColumn": 50, "HighPurityColumn": 100}
SELECTION_SEED = 20261215
EXCLUSION = 0.02          # test points within 2 % of range of a training level in every coordinate are rejected


def levels(col: SteadyColumn) -> Dict[str, np.ndarray]:
    """Equally spaced levels from minimum to maximum (the midpoint is the 'one in between')."""
    return {n: np.linspace(*col.ranges[n], LEVEL_COUNTS[col.name][n]) for n in SPEC_NAMES}


def training_design(col: SteadyColumn) -> np.ndarray:
    """The factorial grid, (n, 4) columns F, z, xD, xB, in 'snake' order: consecutive points
    differ in one variable by one level, so each point continues from its predecessor."""
    lv = levels(col)
    rows: List[List[float]] = [[]]
    for name in SPEC_NAMES:
        grown = []
        for k, row in enumerate(rows):
            values = lv[name] if k % 2 == 0 else lv[name][::-1]
            grown.extend(row + [float(v)] for v in values)
        rows = grown
    return np.array(rows)


def _near_a_level(point: np.ndarray, lv: Dict[str, np.ndarray], col: SteadyColumn) -> bool:
    for k, name in enumerate(SPEC_NAMES):
        lo, hi = col.ranges[name]
        if np.min(np.abs(lv[name] - point[k])) > EXCLUSION * (hi - lo):
            return False
    return True


def intermediate_design(col: SteadyColumn, n: int | None = None, seed: int = TEST_SEED) -> np.ndarray:
    """n points (S1 §3.3: 100 lab, 250 high purity) of a seeded Latin hypercube in the operating
    ranges, without those that sit on a training level in every coordinate; ordered by a
    nearest-neighbour walk from the nominal point (for continuation)."""
    n = n or TEST_SIZES[col.name]
    lv = levels(col)
    lo = np.array([col.ranges[k][0] for k in SPEC_NAMES])
    hi = np.array([col.ranges[k][1] for k in SPEC_NAMES])
    sampler = qmc.LatinHypercube(d=4, seed=seed)
    kept: List[np.ndarray] = []
    while len(kept) < n:
        for p in qmc.scale(sampler.random(2 * n), lo, hi):
            if not _near_a_level(p, lv, col) and len(kept) < n:
                kept.append(p)
    return nearest_neighbour_order(np.array(kept), np.array(col.nominal), hi - lo)


def selection_design(col: SteadyColumn) -> np.ndarray:
    """The restart-selection set: like the test set, fewer points, another seed."""
    return intermediate_design(col, SELECTION_SIZES[col.name], seed=SELECTION_SEED)


def data_designs(col: SteadyColumn) -> Dict[str, np.ndarray]:
    """Every data set of a column by file stem: train, selection, test."""
    return {"train": training_design(col), "selection": selection_design(col), "test": intermediate_design(col)}


def nearest_neighbour_order(points: np.ndarray, origin: Sequence[float], scale: np.ndarray) -> np.ndarray:
    """Greedy walk: each next point is the closest (in range-scaled distance) not yet visited."""
    left = list(range(len(points)))
    order: List[int] = []
    here = np.asarray(origin, dtype=float)
    while left:
        d = [np.linalg.norm((points[i] - here) / scale) for i in left]
        j = left.pop(int(np.argmin(d)))
        order.append(j)
        here = points[j]
    return points[order]
