"""Where the GMC has to put its steady-state targets (S1 §5.2 with the S1 §7.2 mismatch built in).

At each operating point of the high-purity regulatory tests (F 700 / 800 / 900 lbmol/h at
z = 0.12; z = 0.10 / 0.14 at F = 800; Tables 6.3/6.4) the GMC holds x_D = 0.999, x_B = 0.001 only
when NN⁻¹(F, z, x_D,SS, x_B,SS) equals the L, V the plant needs there. This study finds

* the plant's L, V for the setpoints (the column FMU's own steady state at the tests' η = 0.80,
  least squares over L, V — `mismatch.SteadyPlant.design`),
* the steady-state design model's L, V for the same compositions (what the net was trained on),
* the targets (x_D,SS, x_B,SS) with NN(F, z, targets) = the plant's L, V (least squares on the
  ONNX net; x_B,SS may go below zero, as the GMC's targets may), and the design model's
  (physical) targets for the same L, V — the offsets the GMC's bias and integral must build up,

and says whether those targets lie inside the net's training ranges. Units: lbmol/h, mf.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np
from scipy.optimize import least_squares

from .steady_plant import SteadyPlant

SETPOINT = (0.999, 0.001)
TEST_ETA = 0.80                               # Tables 6.2–6.4 start-up efficiency
OPERATING_POINTS: Tuple[Tuple[str, float, float], ...] = (
    ("nominal", 800.0, 0.12), ("F +12.5 % (6.3)", 900.0, 0.12), ("F −12.5 % (6.3)", 700.0, 0.12),
    ("z 0.14 (6.4)", 800.0, 0.14), ("z 0.10 (6.4)", 800.0, 0.10))
Predict = Callable[[np.ndarray], np.ndarray]


@dataclass
class TargetPoint:
    name: str
    F: float
    z: float
    L_plant: float
    V_plant: float
    L_model: float
    V_model: float
    L_net: float
    V_net: float
    xD_net: float                # targets with NN(F, z, target) = plant L, V
    xB_net: float
    net_residual: float          # max relative |NN(target) − plant L, V|
    xD_model: float              # targets with design model(F, z, target) = plant L, V
    xB_model: float
    model_residual: float


def _targets(LV: Callable[[float, float], Tuple[float, float]], L: float, V: float,
             start: Tuple[float, float], signed_xB: bool) -> Tuple[float, float, float]:
    """(x_D, x_B, residual) with LV(x_D, x_B) = (L, V); unknowns ln(1 − x_D) and ln x_B, or x_B
    itself (in ‰) where a target below zero means something (the net: the GMC does not clip)."""
    def xb_of(u: float) -> float:
        return 1e-3 * u if signed_xB else float(np.exp(u))

    def residual(u: np.ndarray) -> np.ndarray:
        l, v = LV(1.0 - float(np.exp(u[0])), xb_of(float(u[1])))
        r = np.array([l / L - 1.0, v / V - 1.0])
        return r if np.all(np.isfinite(r)) else np.array([10.0, 10.0])     # unsolvable there: far off

    u0 = np.array([np.log(1.0 - start[0]), 1e3 * start[1] if signed_xB else np.log(start[1])])
    lo = [np.log(1e-7), -50.0 if signed_xB else np.log(1e-7)]
    hi = [np.log(0.5), 500.0 if signed_xB else np.log(0.5)]
    sol = least_squares(residual, u0, diff_step=1e-6, xtol=1e-14, ftol=1e-14, bounds=(lo, hi))
    return 1.0 - float(np.exp(sol.x[0])), xb_of(float(sol.x[1])), float(np.max(np.abs(sol.fun)))


def _net_start(predict: Predict, F: float, z: float, L: float, V: float) -> Tuple[float, float]:
    """The best point of a grid over x_D,SS 0.98–0.99999 (log impurity) and x_B,SS ±0.01: near
    the top the net's (L, V) surface is nearly flat along one direction (the column's
    ill-conditioning), and a local search from the setpoint stops in a false minimum."""
    xd, xb = np.meshgrid(1.0 - np.geomspace(1e-5, 2e-2, 200), np.linspace(-0.01, 0.01, 201))
    X = np.column_stack([np.full(xd.size, F), np.full(xd.size, z), xd.ravel(), xb.ravel()])
    r = np.max(np.abs(predict(X) / np.array([L, V]) - 1.0), axis=1)
    k = int(np.argmin(r))
    return float(X[k, 2]), float(X[k, 3])


def target_study(predict: Predict, fmu: Path, column: str = "HighPurityColumn",
                 points: Sequence[Tuple[str, float, float]] = OPERATING_POINTS,
                 setpoint: Tuple[float, float] = SETPOINT, eta: float = TEST_ETA) -> List[TargetPoint]:
    from ...steady.column import STEADY_COLUMNS, solve_design

    col = STEADY_COLUMNS[column]
    nominal = solve_design(col, col.nominal)
    plant = SteadyPlant(fmu)
    out: List[TargetPoint] = []
    try:
        for name, F, z in points:
            spec = np.array([[F, z, *setpoint]])
            L_net, V_net = predict(spec)[0]
            model = solve_design(col, (F, z, *setpoint), start=nominal)
            Lp, Vp = plant.design(F, z, *setpoint, guess=(float(L_net), float(V_net)), eta=eta)

            def net_LV(xd: float, xb: float) -> Tuple[float, float]:
                y = predict(np.array([[F, z, xd, xb]]))[0]
                return float(y[0]), float(y[1])

            def model_LV(xd: float, xb: float) -> Tuple[float, float]:
                p = solve_design(col, (F, z, xd, xb), start=model)
                return (p.L, p.V) if p.converged else (float("nan"), float("nan"))

            xdn, xbn, rn = _targets(net_LV, Lp, Vp, _net_start(predict, F, z, Lp, Vp), signed_xB=True)
            xdm, xbm, rm = _targets(model_LV, Lp, Vp, setpoint, signed_xB=False)
            out.append(TargetPoint(name, F, z, Lp, Vp, model.L, model.V, float(L_net), float(V_net),
                                   xdn, xbn, rn, xdm, xbm, rm))
    finally:
        plant.close()
    return out


def _inside(v: float, r: Tuple[float, float]) -> str:
    return "inside" if r[0] <= v <= r[1] else ("below" if v < r[0] else "above")


def target_markdown(points: Sequence[TargetPoint], ranges: dict, eta: float = TEST_ETA) -> List[str]:
    rd, rb = ranges["xD"], ranges["xB"]
    lines = ["## Where the GMC has to put its targets (high purity, x_D = 0.999, x_B = 0.001)", "",
             f"The plant's L, V for the setpoints (column FMU at η = {eta:g}, the tests' start-up efficiency), "
             "the design model's (η = 0.75, what the net learnt) and the net's; then the targets with "
             "NN(F, z, targets) = the plant's L, V, which the GMC's bias and integral must reach "
             "(`neurocosim.experiments.target_offsets`). D = V − L (lbmol/h), the distillate of a total "
             "condenser on level control.", "",
             "| point | F | z | L, V plant | L, V model | L, V net | D plant / model / net | x_D,SS net needs | x_B,SS net needs | x_D,SS, x_B,SS model needs |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for p in points:
        fit = "" if p.net_residual < 1e-6 else f" (no exact solution: {100 * p.net_residual:.2g} % left)"
        fitm = "" if p.model_residual < 1e-6 else f" ({100 * p.model_residual:.2g} % left)"
        lines.append(f"| {p.name} | {p.F:g} | {p.z:g} | {p.L_plant:.2f}, {p.V_plant:.2f} | {p.L_model:.2f}, {p.V_model:.2f} | "
                     f"{p.L_net:.2f}, {p.V_net:.2f} | {p.V_plant - p.L_plant:.2f} / {p.V_model - p.L_model:.2f} / "
                     f"{p.V_net - p.L_net:.2f} | {p.xD_net:.5f} ({_inside(p.xD_net, rd)}){fit} | "
                     f"{p.xB_net:.5f} ({_inside(p.xB_net, rb)}) | {p.xD_model:.5f}, {p.xB_model:.5f}{fitm} |")
    lines += ["", f"Training ranges of the net: x_D {rd[0]:g}–{rd[1]:g}, x_B {rb[0]:g}–{rb[1]:g}.", ""]
    return lines


def run_target_study(models_dir: Path, fmu: Path, echo: Callable[[str], None] = print,
                     column: str = "HighPurityColumn") -> Tuple[List[TargetPoint], List[str]]:
    from ...nn import OnnxPredictor
    from ...steady.column import STEADY_COLUMNS

    echo(f"{column}: the targets the GMC needs at the tests' operating points …")
    pts = target_study(OnnxPredictor(models_dir / column / "inverse.onnx").predict, fmu, column)
    for p in pts:
        echo(f"  {p.name}: plant L, V {p.L_plant:.2f}, {p.V_plant:.2f}; net needs x_D,SS {p.xD_net:.5f}, "
             f"x_B,SS {p.xB_net:.5f} (residual {p.net_residual:.1e}); model needs {p.xD_model:.5f}, {p.xB_model:.5f}")
    return pts, target_markdown(pts, STEADY_COLUMNS[column].ranges)
