"""Process–model mismatch and gain prediction (S1 §7.2–7.3, Figs. 7.1–7.4).

* Steady-state mismatch: at random test-set points, the inverse net's L, V are applied to the
  dynamic plant FMU, which starts at its nominal steady state and runs open loop until near
  steady state (docs/sources.md D11: |Δx| over the last hour < 1e-4 mf (lab) / 1e-6 mf (high purity));
  the reached x_D, x_B are compared with the net's targets. Twice: the ideal plant (no drift,
  no noise) and the full one (Disturbances → column → Instruments in the master, the measured
  values averaged over the last 2 h).
* Gain prediction: ∂L/∂x_D and ∂V/∂x_B of the net (central differences, ±2 % of the training
  range) against the plant's, from the L, V that reach x ± Δx at steady state — each found by
  least squares over (L, V) on the FMU's own steady state (its initialization solves it).
Units: flows lbmol/h, compositions mf, gains (lbmol/h)/mf.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ...environment import disturbance_start_values, instrument_start_values
from ...fmu_session import FmuSession
from ...master import ComponentSpec, ConnectionSpec, SystemSpec, simulate_system
from ...plants.column import COLUMNS
from .steady_plant import SteadyPlant  # noqa: F401 - used here and re-exported

HOUR = 3600.0
SETTLE_TOL = {"LabColumn": 1e-4, "HighPurityColumn": 1e-6}      # mf per hour (docs/sources.md D11)
MAX_HOURS = {"LabColumn": 60.0, "HighPurityColumn": 300.0}
STEP_S = 60.0
Predict = Callable[[np.ndarray], np.ndarray]        # (n, 4) F, z, xD, xB -> (n, 2) L, V


@dataclass
class MismatchPoint:
    F: float
    z: float
    xD_target: float
    xB_target: float
    L: float
    V: float
    xD_ideal: float
    xB_ideal: float
    settle_h: float
    xD_full: float = float("nan")
    xB_full: float = float("nan")


def settle_open_loop(fmu: Path, F: float, z: float, L: float, V: float, column: str) -> Tuple[float, float, float]:
    """Start at the nominal steady state, apply F, z, L, V, run until the near-steady
    criterion holds over the last hour; returns (xD, xB, hours)."""
    tol = SETTLE_TOL[column]
    with FmuSession(fmu) as s:
        s.initialize()
        s.set(F=F, z=z, L=L, V=V)
        last = np.array(s.get("xD", "xB"))
        for hour in range(1, int(MAX_HOURS[column]) + 1):
            s.step(HOUR)
            now = np.array(s.get("xD", "xB"))
            if np.all(np.abs(now - last) < tol):
                return float(now[0]), float(now[1]), float(hour)
            last = now
    return float(now[0]), float(now[1]), float("nan")           # not settled: reported as NaN hours


def full_plant_run(fmus: Dict[str, Path], column: str, F: float, z: float, L: float, V: float,
                   hours: float, seed: int) -> Tuple[float, float]:
    """Disturbances (drifts of F, z, efficiency) → column → Instruments (noise, filter, analyzer
    delay) in the master, nominal start; the measured xD, xB averaged over the last 2 h."""
    dist = disturbance_start_values(column, seed, eta=COLUMNS[column].eta)
    dist.update({"nominal[1]": F, "nominal[2]": z})
    system = SystemSpec(f"{column}_mismatch", [
        ComponentSpec("disturbances", fmus["Disturbances"], dist),
        ComponentSpec("column", fmus[column], {"L": L, "V": V}),
        ComponentSpec("instruments", fmus["Instruments"], instrument_start_values(column, seed + 1)),
    ], [ConnectionSpec("disturbances", "y[1]", "column", "F"), ConnectionSpec("disturbances", "y[2]", "column", "z"),
        ConnectionSpec("disturbances", "y[3]", "column", "eta"),
        ConnectionSpec("column", "xD", "instruments", "u[1]"), ConnectionSpec("column", "xB", "instruments", "u[2]"),
        ConnectionSpec("disturbances", "y[1]", "instruments", "u[3]"),
        ConnectionSpec("disturbances", "y[2]", "instruments", "u[4]")])
    r = simulate_system(system, stop_time=hours * HOUR, step_size=STEP_S,
                        output=["instruments.y[1]", "instruments.y[2]"])
    last = r["time"] > r["time"][-1] - 2 * HOUR
    return float(np.mean(r["instruments.y[1]"][last])), float(np.mean(r["instruments.y[2]"][last]))


def mismatch_study(predict: Predict, X_test: np.ndarray, fmus: Dict[str, Path], column: str,
                   n_points: int = 25, seed: int = 7, full: bool = True) -> List[MismatchPoint]:
    """S1 §7.2 at `n_points` test points drawn at random (seeded)."""
    rng = np.random.default_rng(seed)
    pick = X_test[rng.choice(len(X_test), size=min(n_points, len(X_test)), replace=False)]
    LV = predict(pick)
    out = []
    for k, ((F, z, xD, xB), (L, V)) in enumerate(zip(pick, LV)):
        xd, xb, settle = settle_open_loop(fmus[column], F, z, L, V, column)
        p = MismatchPoint(F, z, xD, xB, L, V, xd, xb, settle)
        if full:
            hours = (settle if np.isfinite(settle) else MAX_HOURS[column]) + 4.0
            p.xD_full, p.xB_full = full_plant_run(fmus, column, F, z, L, V, hours, seed=1000 + k)
        out.append(p)
    return out


# --------------------------------------------------------------------------- gain prediction
@dataclass
class GainPoint:
    F: float
    z: float
    xD: float
    xB: float
    dLdxD_net: float
    dVdxB_net: float
    dLdxD_plant: float
    dVdxB_plant: float
    dLdxD_model: float = float("nan")        # the steady-state design model the net was trained on
    dVdxB_model: float = float("nan")


def model_LV(column: str, probes: np.ndarray) -> np.ndarray:
    """L, V of the steady-state design model at the probe specifications (rows F, z, xD, xB)."""
    from ...steady.column import STEADY_COLUMNS, solve_design

    col = STEADY_COLUMNS[column]
    out = []
    for spec in probes:
        sol = solve_design(col, spec)
        out.append((sol.L, sol.V))
    return np.array(out)


def gain_study(predict: Predict, points: np.ndarray, fmu: Path, ranges: Dict[str, Tuple[float, float]],
               fraction: float = 0.02, column: Optional[str] = None) -> List[GainPoint]:
    """∂L/∂xD and ∂V/∂xB by central differences (±fraction of the training range) on the net and
    on the plant (docs/sources.md D11), and on the steady-state design model if `column` is given
    (separates the net's fitting error from the model–plant mismatch)."""
    dxd = fraction * (ranges["xD"][1] - ranges["xD"][0])
    dxb = fraction * (ranges["xB"][1] - ranges["xB"][0])
    plant = SteadyPlant(fmu)
    out = []
    try:
        for F, z, xD, xB in points:
            probes = np.array([[F, z, xD + dxd, xB], [F, z, xD - dxd, xB], [F, z, xD, xB + dxb], [F, z, xD, xB - dxb]])
            y = predict(probes)
            guess = tuple(predict(np.array([[F, z, xD, xB]]))[0])
            lv = [plant.design(*p, guess=guess) for p in probes]
            g = GainPoint(F, z, xD, xB, (y[0, 0] - y[1, 0]) / (2 * dxd), (y[2, 1] - y[3, 1]) / (2 * dxb),
                          (lv[0][0] - lv[1][0]) / (2 * dxd), (lv[2][1] - lv[3][1]) / (2 * dxb))
            if column is not None:
                m = model_LV(column, probes)
                g.dLdxD_model, g.dVdxB_model = (m[0, 0] - m[1, 0]) / (2 * dxd), (m[2, 1] - m[3, 1]) / (2 * dxb)
            out.append(g)
    finally:
        plant.close()
    return out


def gain_agreement(gains: Sequence[GainPoint]) -> Dict[str, float]:
    """Signs agreeing (fraction of points) and the correlation of log magnitudes, per gain."""
    out: Dict[str, float] = {}
    for key in ("dLdxD", "dVdxB"):
        plant = np.array([getattr(g, f"{key}_plant") for g in gains])
        for source in ("net", "model"):
            other = np.array([getattr(g, f"{key}_{source}") for g in gains])
            tag = "" if source == "net" else "_model"
            out[f"{key}{tag}_sign_agreement"] = float(np.mean(np.sign(other) == np.sign(plant)))
            ok = (other != 0) & (plant != 0) & np.isfinite(other)
            out[f"{key}{tag}_log_r"] = float(np.corrcoef(np.log(np.abs(other[ok])), np.log(np.abs(plant[ok])))[0, 1]) \
                if ok.sum() > 2 else float("nan")
    return out


# --------------------------------------------------------------------------- the study, printed and plotted
def _figures(column: str, mm: Sequence[MismatchPoint], gains: Sequence[GainPoint], out_dir: Path) -> List[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, key in zip(axes, ("xD", "xB")):
        target = np.array([getattr(p, f"{key}_target") for p in mm])
        ax.plot(target, [getattr(p, f"{key}_ideal") for p in mm], "^", label="ideal plant")
        if any(np.isfinite(getattr(p, f"{key}_full")) for p in mm):
            ax.plot(target, [getattr(p, f"{key}_full") for p in mm], "o", mfc="none", label="plant with drifts and noise")
        lo, hi = target.min(), target.max()
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel(f"{key} given to the net (mf)")
        ax.set_ylabel(f"{key} reached by the plant (mf)")
        ax.set_title(f"{column}: steady-state mismatch ({key})")
        ax.legend()
    fig.tight_layout()
    paths.append(out_dir / f"{column}_mismatch.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, key, label in zip(axes, ("dLdxD", "dVdxB"), ("∂L/∂xD", "∂V/∂xB")):
        plant = np.array([getattr(g, f"{key}_plant") for g in gains])
        net = np.array([getattr(g, f"{key}_net") for g in gains])
        ax.plot(plant, net, "o")
        lo, hi = min(plant.min(), net.min()), max(plant.max(), net.max())
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.axvline(0, color="0.6", lw=0.5)
        ax.set_xlabel(f"{label} of the plant ((lbmol/h)/mf)")
        ax.set_ylabel(f"{label} of the net ((lbmol/h)/mf)")
        ax.set_title(f"{column}: gain prediction {label}")
    fig.tight_layout()
    paths.append(out_dir / f"{column}_gains.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def run_mismatch(columns: Sequence[str], models_dir: Path, fmus: Dict[str, Path], out_dir: Path,
                 n_points: int = 25, full: bool = True, echo: Callable[[str], None] = print) -> Dict[str, dict]:
    """S1 §7.2 and §7.3 for each column with its committed net; prints, plots, writes mismatch.md."""
    from ...nn import OnnxPredictor
    from ...steady.column import STEADY_COLUMNS
    from ...steady.data import converged_xy, read_csv

    out_dir.mkdir(parents=True, exist_ok=True)
    lines = ["# Process–model mismatch and gain prediction (generated by `neurocosim mismatch`)", "",
             f"Nets: `fmus/models/<column>/inverse.onnx`; plants: the FMI 2 column FMUs at their nominal "
             f"efficiency; {n_points} test points drawn with a fixed seed (docs/sources.md D11).", ""]
    results: Dict[str, dict] = {}
    for column in columns:
        predict = OnnxPredictor(models_dir / column / "inverse.onnx").predict
        X_test, _ = converged_xy(read_csv(models_dir / column / "test.csv"))
        echo(f"{column}: steady-state mismatch at {n_points} test points …")
        mm = mismatch_study(predict, X_test, fmus, column, n_points=n_points, full=full)
        echo(f"{column}: gain prediction …")
        rng = np.random.default_rng(11)
        pts = X_test[rng.choice(len(X_test), size=min(n_points, len(X_test)), replace=False)]
        gains = gain_study(predict, pts, fmus[column], STEADY_COLUMNS[column].ranges, column=column)
        agree = gain_agreement(gains)
        err = {k: np.array([getattr(p, f"{k}_ideal") - getattr(p, f"{k}_target") for p in mm]) for k in ("xD", "xB")}
        err_full = {k: np.array([getattr(p, f"{k}_full") - getattr(p, f"{k}_target") for p in mm]) for k in ("xD", "xB")}
        summary = {"mismatch_ideal_mean": {k: float(np.mean(v)) for k, v in err.items()},
                   "mismatch_ideal_rms": {k: float(np.sqrt(np.mean(v ** 2))) for k, v in err.items()},
                   "mismatch_full_rms": {k: float(np.sqrt(np.nanmean(v ** 2))) for k, v in err_full.items()},
                   "not_settled": int(sum(not np.isfinite(p.settle_h) for p in mm)), **agree}
        results[column] = {"mismatch": mm, "gains": gains, "summary": summary}
        _figures(column, mm, gains, out_dir)
        lines += [f"## {column}", "", "Steady-state mismatch (plant x reached with the net's L, V minus the x given to the net):", "",
                  "| F | z | xD target | xB target | L | V | xD ideal | xB ideal | settled (h) | xD full | xB full |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for p in mm:
            lines.append(f"| {p.F:.4g} | {p.z:.4g} | {p.xD_target:.5f} | {p.xB_target:.5f} | {p.L:.4g} | {p.V:.4g} | "
                         f"{p.xD_ideal:.5f} | {p.xB_ideal:.5f} | {p.settle_h:g} | {p.xD_full:.5f} | {p.xB_full:.5f} |")
        s = summary
        lines += ["", f"Ideal plant: mean (rms) xD − target {s['mismatch_ideal_mean']['xD']:+.4g} ({s['mismatch_ideal_rms']['xD']:.4g}), "
                  f"xB − target {s['mismatch_ideal_mean']['xB']:+.4g} ({s['mismatch_ideal_rms']['xB']:.4g}); with drifts and noise "
                  f"rms {s['mismatch_full_rms']['xD']:.4g} / {s['mismatch_full_rms']['xB']:.4g}; points not settled: {s['not_settled']}.", "",
                  f"![mismatch]({column}_mismatch.png)", "",
                  "Gain prediction ((lbmol/h)/mf; central differences ±2 % of the training range):", "",
                  "| F | z | xD | xB | ∂L/∂xD net | model | plant | ∂V/∂xB net | model | plant |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for g in gains:
            lines.append(f"| {g.F:.4g} | {g.z:.4g} | {g.xD:.5f} | {g.xB:.5f} | {g.dLdxD_net:.4g} | {g.dLdxD_model:.4g} | "
                         f"{g.dLdxD_plant:.4g} | {g.dVdxB_net:.4g} | {g.dVdxB_model:.4g} | {g.dVdxB_plant:.4g} |")
        lines += ["", f"Signs agreeing: ∂L/∂xD {100 * s['dLdxD_sign_agreement']:.0f} %, ∂V/∂xB {100 * s['dVdxB_sign_agreement']:.0f} % "
                  f"(pass: 100 %); correlation of log magnitudes r = {s['dLdxD_log_r']:.3f} / {s['dVdxB_log_r']:.3f} "
                  "(default pass, docs/sources.md D11: r > 0.8). The steady-state design model itself against the plant: signs "
                  f"{100 * s['dLdxD_model_sign_agreement']:.0f} % / {100 * s['dVdxB_model_sign_agreement']:.0f} %, "
                  f"r = {s['dLdxD_model_log_r']:.3f} / {s['dVdxB_model_log_r']:.3f}.", "", f"![gains]({column}_gains.png)", ""]
        echo(f"  ideal plant rms xD {s['mismatch_ideal_rms']['xD']:.4g}, xB {s['mismatch_ideal_rms']['xB']:.4g}; "
             f"full rms {s['mismatch_full_rms']['xD']:.4g} / {s['mismatch_full_rms']['xB']:.4g}; "
             f"gain signs {100 * s['dLdxD_sign_agreement']:.0f} % / {100 * s['dVdxB_sign_agreement']:.0f} %, "
             f"log r {s['dLdxD_log_r']:.3f} / {s['dVdxB_log_r']:.3f}")
    if "HighPurityColumn" in columns:
        from .target_offsets import run_target_study

        results["HighPurityColumn"]["targets"], section = run_target_study(models_dir, fmus["HighPurityColumn"], echo)
        lines += section
    (out_dir / "mismatch.md").write_text("\n".join(lines) + "\n")
    echo(f"report: {out_dir / 'mismatch.md'}")
    return results
