"""NN_MBC's forward net against the plant: steady-state gains side by side (docs/nn-mbc.md).

At an operating point (F, z, x_D, x_B) the plant FMU's own steady state gives the L, V that hold it
(steady_plant.SteadyPlant.design); there, both the committed forward net (F, z, L/F, V/F) → (lx_D,
lx_B), lx = ln(x/(1−x)), and the plant are differenced in L and V (central, ±0.25 % of the moves):
the 2×2 gains in log-odds per lbmol/h, their relative gain array's λ11 (S1 §4.3's RGA, here in
log-odds) and the plant/net ratio of each gain. The bias feedback of NN_MBC removes the net's
offset, not these ratios: the GMC law's K1, K2 act on the plant through them.

    python -m neurocosim.experiments.columns.forward_gains [--column HighPurityColumn]
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable, Dict, List, Sequence, Tuple

import numpy as np
import onnx

from ...nn.onnx_export import from_onnx
from .inverse_nets import MODELS_DIR
from .steady_plant import SteadyPlant

Point = Tuple[float, float, float, float]          # F (lbmol/h), z, x_D, x_B (mf)
POINTS: Dict[str, Sequence[Point]] = {             # nominal, then the feed at the stress suite's ±20 %, ±25 %
    "HighPurityColumn": ((800.0, 0.12, 0.999, 0.001), (960.0, 0.12, 0.999, 0.001), (640.0, 0.12, 0.999, 0.001),
                         (800.0, 0.15, 0.999, 0.001), (800.0, 0.09, 0.999, 0.001)),
    "LabColumn": ((0.35, 0.3, 0.92, 0.025), (0.42, 0.3, 0.92, 0.025), (0.28, 0.3, 0.92, 0.025),
                  (0.35, 0.375, 0.92, 0.025), (0.35, 0.225, 0.92, 0.025)),
}
GUESS = {"HighPurityColumn": (180.0, 258.0), "LabColumn": (0.26, 0.37)}     # lbmol/h, the nominal moves
Model = Callable[[float, float, float, float], np.ndarray]


def gains(model: Model, F: float, z: float, L: float, V: float, rel: float = 2.5e-3) -> np.ndarray:
    """d(lx_D, lx_B)/d(L, V) of `model` at (F, z, L, V) by central differences (log-odds per lbmol/h)."""
    J = np.empty((2, 2))
    for j, u in enumerate((L, V)):
        h = rel * u
        up = (L + h, V) if j == 0 else (L, V + h)
        dn = (L - h, V) if j == 0 else (L, V - h)
        J[:, j] = (model(F, z, *up) - model(F, z, *dn)) / (2.0 * h)
    return J


def rga11(J: np.ndarray) -> float:
    return float(J[0, 0] * J[1, 1] / (J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]))


def net_model(onnx_path: Path) -> Model:
    net, _ = from_onnx(onnx.load_model(str(onnx_path)))
    return lambda F, z, L, V: net.forward(np.array([[F, z, L / F, V / F]]))[0]


def plant_model(plant: SteadyPlant) -> Model:
    def f(F: float, z: float, L: float, V: float) -> np.ndarray:
        xD, xB = plant.steady(F=F, z=z, L=L, V=V)
        return np.log(np.array([xD, xB]) / (1.0 - np.array([xD, xB])))
    return f


def gain_rows(column: str, fmu: Path, points: Sequence[Point] | None = None,
              onnx_path: Path | None = None) -> List[dict]:
    """Per point: the plant's moves for it, the net's and the plant's gains, λ11 of each."""
    net = net_model(onnx_path or MODELS_DIR / column / "forward.onnx")
    plant = SteadyPlant(fmu)
    try:
        pm = plant_model(plant)
        rows = []
        for F, z, xD, xB in points or POINTS[column]:
            L, V = plant.design(F, z, xD, xB, GUESS[column])
            Jn, Jp = gains(net, F, z, L, V), gains(pm, F, z, L, V)
            rows.append(dict(F=F, z=z, xD=xD, xB=xB, L=L, V=V, net=Jn, plant=Jp,
                             rga_net=rga11(Jn), rga_plant=rga11(Jp)))
        return rows
    finally:
        plant.close()


def table(rows: List[dict]) -> str:
    head = ("| F (lbmol/h) | z | plant's L, V (lbmol/h) | ∂lx_D/∂L net / plant | ∂lx_D/∂V | ∂lx_B/∂L | ∂lx_B/∂V "
            "| λ11 net / plant |\n|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        cells = [f"{r['net'][i, j]:.3g} / {r['plant'][i, j]:.3g}" for i in range(2) for j in range(2)]
        lines.append(f"| {r['F']:g} | {r['z']:g} | {r['L']:.4g}, {r['V']:.4g} | " + " | ".join(cells)
                     + f" | {r['rga_net']:.2f} / {r['rga_plant']:.2f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    from ...fmubuild.fmu_builder import DIST_DIR

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--column", default="HighPurityColumn", choices=sorted(POINTS))
    ap.add_argument("--fmu", type=Path, help="the plant FMU (default: fmus/dist/fmi2/<column>.fmu)")
    a = ap.parse_args(argv)
    fmu = a.fmu or DIST_DIR / "fmi2" / f"{a.column}.fmu"
    if not Path(fmu).is_file():
        ap.error(f"{fmu}: no plant FMU there (neurocosim build --only {a.column}, or give --fmu)")
    rows = gain_rows(a.column, fmu)
    print(f"{a.column}: steady-state gains in log-odds per lbmol/h, at the plant's moves for x_D, x_B = "
          f"{rows[0]['xD']:g}, {rows[0]['xB']:g}")
    print(table(rows))


if __name__ == "__main__":
    main()
