"""Forward-solve data for the forward nets of NN_MBC (S1 §8.4.2): the steady state of the design
model under given moves (`column.solve_forward`) on a grid that covers every steady state the
stress scenarios need (docs/nn-mbc.md), not only the specification ranges of the inverse nets.

Why a grid in (z, V/F, split) and not a rectangle in (L/F, V/F): at high purity the products hang
on the distillate split D/F ≈ V/F − L/F against z (a 1 % change of it moves x_B by decades), so a
rectangle is mostly products far off any setpoint. The grid walks, per feed composition z, the
boilup V/F around the design point's (x_D, x_B = the nominal specification) and the split around
the design point's; the steady state depends on F only through L/F, V/F (the balances are per unit
feed, S1 §8.4.7), so every solution is one row per feed level.

Columns as data.py's CSVs (F, z, xD, xB, L, V, ...), so forward_nets.forward_xy reads them.
"""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
from scipy.stats import qmc

from .column import DesignPoint, SteadyColumn, solve_design, solve_forward
from .data import write_csv

# the stress range (experiments/columns/stress.py: F ±30 %, z ±40 % of nominal) and the grid levels
F_REL, Z_REL = 0.30, 0.40
Z_LEVELS = 5
F_LEVELS = 3
VF_REL = (-0.08, -0.04, 0.0, 0.04, 0.08)             # V/F relative to the design point's at that z
SPLIT_REL = (-0.05, -0.025, -0.01, 0.0, 0.01, 0.025, 0.05)   # (V/F − L/F) relative to the design point's
SELECTION_SIZE, TEST_SIZE = 60, 120
SELECTION_SEED, TEST_SEED = 20261223, 20261224
# the columns with a forward design; the lab's forward net keeps the inverse nets' data (its stress
# runs stay in control on it, docs/nn-mbc.md)
FORWARD_COLUMNS = ("HighPurityColumn",)
FILES = {"train": "forward_train.csv", "selection": "forward_selection.csv", "test": "forward_test.csv"}


def _anchor(col: SteadyColumn, z: float) -> DesignPoint:
    """The design point at the nominal feed, feed composition z and the nominal products."""
    F0, _, xD, xB = col.nominal
    p = solve_design(col, (F0, z, xD, xB))
    if not p.converged:
        raise RuntimeError(f"{col.name}: design point at z = {z} did not converge: {p.message}")
    return p


def _moves(anchor: DesignPoint, vf_rel: float, split_rel: float) -> Tuple[float, float]:
    """(L/F, V/F) of a grid point relative to the anchor's."""
    LF0, VF0 = anchor.L / anchor.F, anchor.V / anchor.F
    VF = VF0 * (1.0 + vf_rel)
    return VF - (VF0 - LF0) * (1.0 + split_rel), VF


def z_range(col: SteadyColumn) -> Tuple[float, float]:
    z0 = col.nominal[1]
    return z0 * (1.0 - Z_REL), z0 * (1.0 + Z_REL)


def f_range(col: SteadyColumn) -> Tuple[float, float]:
    F0 = col.nominal[0]
    return F0 * (1.0 - F_REL), F0 * (1.0 + F_REL)


def _row(p: DesignPoint, F: float) -> dict:
    """p as a CSV row at feed F (flows scaled with it; compositions, temperatures unchanged)."""
    row = asdict(p)
    row.pop("unknowns")
    row.pop("residual")
    k = F / p.F
    for n in ("L", "V", "D", "B", "QR", "QC"):
        row[n] = row[n] * k
    row["F"] = F
    return row


def _solve_chain(col: SteadyColumn, start: DesignPoint, z: float, moves: Sequence[Tuple[float, float]]
                 ) -> List[DesignPoint]:
    """Each (L/F, V/F) from its predecessor's solution (from `start` for the first), at F = start.F."""
    out, previous = [], start
    for LF, VF in moves:
        p = solve_forward(col, start.F, z, LF * start.F, VF * start.F, start=previous)
        if not p.converged:
            p = solve_forward(col, start.F, z, LF * start.F, VF * start.F, start=start)
        if p.converged:
            previous = p
        out.append(p)
    return out


def training_rows(col: SteadyColumn, echo: Callable[[str], None] = print) -> Tuple[List[dict], Dict[float, DesignPoint]]:
    """The grid: Z_LEVELS z × VF_REL × SPLIT_REL (snake order, each from its neighbour), each solution
    at F_LEVELS feed rates. Also the anchors by z (the starts of the intermediate points)."""
    rows: List[dict] = []
    anchors: Dict[float, DesignPoint] = {}
    for z in np.linspace(*z_range(col), Z_LEVELS):
        a = _anchor(col, float(z))
        anchors[float(z)] = a
        moves = []
        for i, vr in enumerate(VF_REL):
            splits = SPLIT_REL if i % 2 == 0 else SPLIT_REL[::-1]
            moves += [_moves(a, vr, sr) for sr in splits]
        sols = _solve_chain(col, a, float(z), moves)
        bad = sum(not p.converged for p in sols)
        echo(f"  {col.name} forward grid z = {z:.4g}: {len(sols) - bad}/{len(sols)} converged")
        for p in sols:
            for F in np.linspace(*f_range(col), F_LEVELS):
                rows.append(_row(p, float(F)))
    return rows, anchors


def intermediate_rows(col: SteadyColumn, n: int, seed: int, anchors: Dict[float, DesignPoint]) -> List[dict]:
    """n Latin-hypercube points in (F, z, V/F rel., split rel.) over the grid's ranges, each solved
    from the anchor of the nearest z level (then along from it in V/F and the split)."""
    lo = np.array([f_range(col)[0], z_range(col)[0], min(VF_REL), min(SPLIT_REL)])
    hi = np.array([f_range(col)[1], z_range(col)[1], max(VF_REL), max(SPLIT_REL)])
    pts = qmc.scale(qmc.LatinHypercube(d=4, seed=seed).random(n), lo, hi)
    levels = np.array(sorted(anchors))
    rows = []
    for F, z, vr, sr in pts:
        za = float(levels[np.argmin(np.abs(levels - z))])
        a = anchors[za]
        # the moves at this point's z: relative to the design point there (the anchor's at its own z
        # would put a far-off z far off the band)
        here = solve_design(col, (a.F, float(z), a.xD, a.xB), start=a)
        base = here if here.converged else a
        LF, VF = _moves(base, float(vr), float(sr))
        p = _solve_chain(col, base, float(z), [(LF * 0.5 + base.L / base.F * 0.5, VF * 0.5 + base.V / base.F * 0.5),
                                                (LF, VF)])[-1]
        rows.append(_row(p, float(F)))
    return rows


def generate_forward(col: SteadyColumn, out_dir: Path, echo: Callable[[str], None] = print) -> Dict[str, Path]:
    """Write out_dir/forward_{train,selection,test}.csv for col; the paths by data set."""
    rows, anchors = training_rows(col, echo)
    sets = {"train": rows,
            "selection": intermediate_rows(col, SELECTION_SIZE, SELECTION_SEED, anchors),
            "test": intermediate_rows(col, TEST_SIZE, TEST_SEED, anchors)}
    out = {}
    for k, r in sets.items():
        ok = sum(bool(x["converged"]) for x in r)
        out[k] = write_csv(r, Path(out_dir) / FILES[k])
        echo(f"  {col.name} forward {k}: {ok}/{len(r)} converged -> {out[k]}")
    return out
