"""How sensitive the RGA of the L–V columns is: λ11 = 1/(1 − K12·K21/(K11·K22)) of the average
±-step gains, for other feed stages and efficiencies (CasADi model, no FMU rebuild needed),
and with one of our gains replaced by the published one."""
from __future__ import annotations

import dataclasses
from typing import Dict, List, Sequence, Tuple

from ...plants.column import COLUMNS, ColumnData
from ...plants.steady import products, solve_steady_state
from . import published


VARIANTS = {"LabColumn": [(nf, eta) for nf in (3, 4, 5) for eta in (0.75, 0.80, 0.85)],
            "HighPurityColumn": [(19, eta) for eta in (0.70, 0.75, 0.80, 0.85)]}


def average_lv_gains(col: ColumnData) -> Tuple[Dict[str, float], Dict[str, float]]:
    """Base products and the average ± gains K_xD,L, K_xD,V, K_xB,L, K_xB,V."""
    x0 = solve_steady_state(col)
    base = products(col, x0)
    gains: Dict[str, float] = {}
    for u in ("L", "V"):
        ks = {"xD": [], "xB": []}
        for sign in (1, -1):
            u1 = col.inputs[u] * (1 + sign * col.step_fraction)
            after = products(col, solve_steady_state(col, {u: u1}, guess=x0))
            for out in ks:
                ks[out].append((after[out] - base[out]) / (u1 - col.inputs[u]))
        for out, values in ks.items():
            gains[f"{out},{u}"] = 0.5 * sum(values)
    return base, gains


def rga_lambda11(K_xD_L: float, K_xD_V: float, K_xB_L: float, K_xB_V: float) -> float:
    """λ(xD, L) of the 2×2 L–V system: 1 / (1 − K12·K21 / (K11·K22))."""
    return 1.0 / (1.0 - (K_xD_V * K_xB_L) / (K_xD_L * K_xB_V))


def _lam(g: Dict[str, float]) -> float:
    return rga_lambda11(g["xD,L"], g["xD,V"], g["xB,L"], g["xB,V"])


def sensitivity_table(name: str, variants: Sequence[Tuple[int, float]] | None = None) -> str:
    col0 = COLUMNS[name]
    rows: List[str] = ["| NF | η | xD | xB | K_xD,L | K_xD,V | K_xB,L | K_xB,V | λ11 |",
                       "|---|---|---|---|---|---|---|---|---|"]
    ours = None
    for nf, eta in variants or VARIANTS[name]:
        col = dataclasses.replace(col0, NF=nf, eta=eta)
        base, g = average_lv_gains(col)
        if nf == col0.NF and eta == col0.eta:
            ours = g
        mark = " (default)" if ours is g else ""
        rows.append(f"| {nf} | {eta:.2f}{mark} | {base['xD']:.5f} | {base['xB']:.5f} | {g['xD,L']:.4g} | "
                    f"{g['xD,V']:.4g} | {g['xB,L']:.4g} | {g['xB,V']:.4g} | {_lam(g):.3g} |")
    pub = published.STEADY_STATE_GAINS[name]
    pg = {"xD,L": pub["L"][5], "xD,V": pub["V"][5], "xB,L": pub["L"][2], "xB,V": pub["V"][2]}
    lines = rows + ["", f"λ11 from the published average gains: {_lam(pg):.3g} "
                    f"(published RGA: {published.RGA_LAMBDA11[name]:g})."]
    if ours is not None:
        swaps = []
        for key in pg:
            g = dict(ours)
            g[key] = pg[key]
            swaps.append(f"{key} → {_lam(g):.3g}")
        lines.append("λ11 of the default model with one gain replaced by the published one: "
                     + "; ".join(swaps) + ".")
    return "\n".join(lines) + "\n"
