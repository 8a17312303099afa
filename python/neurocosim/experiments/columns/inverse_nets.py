"""The inverse nets of both columns from scratch (S1 Ch. II–III): steady-state design data → hidden
size study → the 4-5-2 net exported to ONNX → report (parity plots like Figs. 3.1–3.4, NRMSE
table, training effort).

Artefacts (committed): fmus/models/<Column>/{train.csv, selection.csv, test.csv, inverse.onnx,
training.json}: the net is trained on train.csv, the best of its restarts chosen on selection.csv
(between the levels) and judged on test.csv.
Report: docs/training/report.md and its figures.
"""
from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from ...nn import OnnxPredictor, hidden_size_study, nrmse, save_onnx, train_inverse_net
from ...nn.train import wrong_sign_fraction
from ...resources import MODELS_DIR, shown
from ...steady.column import SPEC_NAMES, STEADY_COLUMNS, SteadyColumn, solve_design
from ...steady.data import converged_xy, file_sha256, generate, read_csv, write_csv
from ...steady.designs import data_designs
from ...steady.enthalpy import BASES

REPORT_DIR = Path("docs") / "training"              # the committed report, in the checkout (--update-repo)
HIDDEN_SIZES = (3, 4, 5, 6, 7)
CHOSEN_HIDDEN = 5                  # the source's choice (S1 §3.4), exported whatever the study says
# Training settings (docs/sources.md D6 where they exist)
TRAINING = dict(restarts=30, seed=0, max_iterations=100, validation_fraction=0.1, init_range=0.1,
                output_scale=1.0,
                # Marquardt's simple bounds (BMIN/BMAX of the source's routine) on every weight:
                # unbounded, LM drives weights to ~1e14 chasing the ±1 corner targets with saturated
                # tanh units, and the test error explodes
                weight_bound=10.0)


@dataclass
class DataSet:
    name: str                       # "train" or "test"
    path: Path
    points: int
    converged: int
    seconds: float
    failures: List[dict] = field(default_factory=list)


def generate_data(col: SteadyColumn, out_dir: Path, workers: Optional[int] = None,
                  echo: Callable[[str], None] = print) -> Dict[str, DataSet]:
    """train.csv (factorial), selection.csv and test.csv (intermediate points) for one column."""
    sets = {}
    for name, design in data_designs(col).items():
        started = time.perf_counter()
        rows = generate(col, design, workers)
        seconds = time.perf_counter() - started
        path = write_csv(rows, out_dir / f"{name}.csv")
        failures = [r for r in rows if not r["converged"]]
        sets[name] = DataSet(name, path, len(rows), len(rows) - len(failures), seconds, failures)
        echo(f"  {col.name} {name}: {len(rows) - len(failures)}/{len(rows)} points converged in {seconds:.1f} s -> {path}")
        for r in failures:
            echo(f"    NOT CONVERGED: F={r['F']:g} z={r['z']:g} xD={r['xD']:g} xB={r['xB']:g}: {r['message']}")
    return sets


def existing_data_set(path: Path) -> DataSet:
    """A data set read back from its CSV (generation time unknown: NaN)."""
    d = read_csv(path)
    ok = d["converged"] == 1
    failures = [{n: d[n][k] for n in ("F", "z", "xD", "xB", "message")} for k in np.nonzero(~ok)[0]]
    return DataSet(path.stem, path, len(ok), int(ok.sum()), float("nan"), failures)


def _shown(path: Path) -> str:
    """The path relative to the repository when inside it (committed records), else absolute."""
    return shown(path)


DATA_SETS = ("train", "selection", "test")
# the design model's gain directions over the whole operating range (tests/test_inverse_nets.py
# checks them on the selection points): more reflux for a purer distillate, more boilup for a purer
# bottoms product. (output index, input index, sign) in the net's [F, z, xD, xB] -> [L, V].
GAIN_SIGNS = ((0, 2, +1), (1, 3, -1))


def training_kwargs(col: SteadyColumn, data_dir: Path) -> dict:
    """Everything train_inverse_net gets for a column's nets besides (X, Y) and the size: the
    settings, the scaling ranges and the restart-selection set."""
    Y = converged_xy(read_csv(data_dir / "train.csv"))[1]
    return dict(TRAINING, input_ranges=[col.ranges[n] for n in SPEC_NAMES],
                output_ranges=np.column_stack([Y.min(axis=0), Y.max(axis=0)]),
                selection=converged_xy(read_csv(data_dir / "selection.csv")), gain_signs=GAIN_SIGNS)


def train_column(col: SteadyColumn, data_dir: Path, echo: Callable[[str], None] = print) -> dict:
    """Hidden-size study, the chosen net, its ONNX export and the parity check; returns the summary."""
    X, Y = converged_xy(read_csv(data_dir / "train.csv"))
    Xt, Yt = converged_xy(read_csv(data_dir / "test.csv"))
    kwargs = training_kwargs(col, data_dir)
    study = []
    for early in (False, True):
        for row in hidden_size_study(X, Y, Xt, Yt, sizes=HIDDEN_SIZES, early_stopping=early, **kwargs):
            res = row.pop("result")
            study.append({**row, "early_stopping": early, "nfev": res.nfev, "status": res.message})
    started = time.perf_counter()
    final = train_inverse_net(X, Y, n_hidden=CHOSEN_HIDDEN, **kwargs)
    seconds = time.perf_counter() - started
    per_test, mean_test = nrmse(final.net.forward(Xt), Yt)
    metadata = {
        "column": col.name,
        "model": f"steady-state design model, NRTL, Murphree {col.eta:.2f}, {col.pressure_atm:g} atm, enthalpies "
                 f"{BASES[col.enthalpy].description} (neurocosim.steady)",
        "train_data": "train.csv", "train_data_sha256": file_sha256(data_dir / "train.csv"),
        "selection_data": "selection.csv", "selection_data_sha256": file_sha256(data_dir / "selection.csv"),
        "test_data": "test.csv", "test_data_sha256": file_sha256(data_dir / "test.csv"),
        "n_train": int(len(X)), "n_selection": int(len(kwargs["selection"][0])), "n_test": int(len(Xt)),
        "nrmse_train": {"L": float(final.nrmse_train_per_output[0]), "V": float(final.nrmse_train_per_output[1]),
                        "mean": float(final.nrmse_train)},
        "nrmse_test": {"L": float(per_test[0]), "V": float(per_test[1]), "mean": mean_test},
        "wrong_sign_gains": {"selection": wrong_sign_fraction(final.net, kwargs["selection"][0], GAIN_SIGNS),
                             "test": wrong_sign_fraction(final.net, Xt, GAIN_SIGNS)},
        "training": {**{k: v for k, v in TRAINING.items()}, "method": final.method,
                     "restart_selection": "fewest wrong-signed dL/dxD, dV/dxB, then lowest NRMSE, on selection.csv",
                     "early_stopping": False, "iterations": int(final.iterations),
                     "best_restart": int(final.best_restart)},
    }
    onnx_path = save_onnx(final.net, data_dir / "inverse.onnx", metadata)
    onnx_out = OnnxPredictor(onnx_path).predict(Xt)
    parity = float(np.max(np.abs(onnx_out - final.net.forward(Xt)) / np.abs(final.net.forward(Xt))))
    summary = {"column": col.name, "study": study, "chosen_hidden": CHOSEN_HIDDEN,
               "best_hidden_by_test": min((r for r in study if not r["early_stopping"]),
                                          key=lambda r: r["nrmse_test"])["n_hidden"],
               "metadata": metadata, "onnx": _shown(onnx_path),
               "onnx_vs_numpy_max_rel": parity, "train_seconds": seconds,
               "iterations": int(final.iterations), "nfev": int(final.nfev)}
    # training.json is committed: no wall times in it, so that a rerun reproduces it byte for byte
    stable = {**summary, "study": [{k: v for k, v in r.items() if k != "seconds"} for r in study]}
    stable.pop("train_seconds")
    (data_dir / "training.json").write_text(json.dumps(stable, indent=1, default=float) + "\n")
    echo(f"  {col.name}: 4-{CHOSEN_HIDDEN}-2 net, NRMSE train {final.nrmse_train:.4f}, test {mean_test:.4f}, "
         f"{final.iterations} LM iterations, {seconds:.2f} s -> {onnx_path}")
    summary["_arrays"] = (X, Y, Xt, Yt, final.net.forward(X), final.net.forward(Xt))
    return summary


ETA_SENSITIVITY = (0.75, 0.85, 1.0)


def nominal_comparison(col: SteadyColumn, eta: Optional[float] = None) -> dict:
    """The design model at the Table 3.1 nominal specification beside the table's L, V."""
    p = solve_design(col, col.nominal, eta=eta)
    return {"spec": dict(zip(SPEC_NAMES, col.nominal)), "L": p.L, "V": p.V, "D": p.D, "B": p.B,
            "TB_F": p.TB, "TD_F": p.TD, "QR_BTU_h": p.QR,
            "L_table": col.nominal_LV[0], "V_table": col.nominal_LV[1],
            "L_diff_pct": 100 * (p.L / col.nominal_LV[0] - 1), "V_diff_pct": 100 * (p.V / col.nominal_LV[1] - 1),
            "eta": col.eta if eta is None else eta}


def parity_figure(summary: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    X, Y, Xt, Yt, P, Pt = summary["_arrays"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for k, (ax, name) in enumerate(zip(axes, ("L", "V"))):
        ax.plot(Y[:, k], P[:, k], "o", mfc="none", label=f"training ({len(Y)})")
        ax.plot(Yt[:, k], Pt[:, k], "^", ms=4, label=f"test ({len(Yt)})")
        lo, hi = min(Y[:, k].min(), Yt[:, k].min()), max(Y[:, k].max(), Yt[:, k].max())
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel(f"{name} from the steady-state model (lbmol/h)")
        ax.set_ylabel(f"{name} predicted by the net (lbmol/h)")
        ax.set_title(f"{summary['column']}: {name}")
        ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report_markdown(data: Dict[str, Dict[str, DataSet]], summaries: Dict[str, dict],
                    nominal: Dict[str, dict]) -> str:
    lines = ["# Inverse neural nets of the columns (generated by `neurocosim train --report`)", "",
             "Steady-state design model: `neurocosim.steady` (NRTL, Murphree 0.75 on the trays, ideal reboiler, "
             "total condenser, reflux at 120 °F; lab feed at 120 °F, high-purity feed saturated; 1 / 2 atm; "
             "enthalpies: lab our own, high purity the source's CAD package's (HYSIM, Table C.5) — "
             "`steady/enthalpy.py` says why). "
             "Nets: 4-H-2 tanh/tanh with bias, inputs and outputs scaled to ±1 (inputs on the Table 3.1 ranges, "
             "outputs on the training data's range), batch Levenberg–Marquardt (the source's MARQUARDT), "
             f"settings {json.dumps(TRAINING)}.", "",
             "## Table 3.1 nominal point in the design model", "",
             "| column | F, z, xD, xB | L ours / Table 3.1 (lbmol/h) | V ours / Table 3.1 (lbmol/h) | ΔL | ΔV |",
             "|---|---|---|---|---|---|"]
    for name, n in nominal.items():
        s = n["spec"]
        lines.append(f"| {name} | {s['F']:g}, {s['z']:g}, {s['xD']:g}, {s['xB']:g} | {n['L']:.4g} / {n['L_table']:g} | "
                     f"{n['V']:.4g} / {n['V_table']:g} | {n['L_diff_pct']:+.1f} % | {n['V_diff_pct']:+.1f} % |")
    lines += ["", "Sensitivity of the nominal L, V to the tray efficiency (same thermodynamics; the data sets use 0.75):", "",
              "| column | η | L (lbmol/h) | V (lbmol/h) | ΔL vs Table 3.1 | ΔV |", "|---|---|---|---|---|---|"]
    for name in nominal:
        for eta in ETA_SENSITIVITY:
            n = nominal_comparison(STEADY_COLUMNS[name], eta)
            lines.append(f"| {name} | {eta:.2f} | {n['L']:.4g} | {n['V']:.4g} | {n['L_diff_pct']:+.1f} % | {n['V_diff_pct']:+.1f} % |")
    lines += ["", "The high-purity nominal point is reproduced within the difference of the thermodynamics; the lab "
              "column's is not. `neurocosim calibrate lab` (docs/fidelity/calibration.md, last section) solves the lab "
              "specification with every reading of the CAD column the source leaves open — liquid instead of vapour "
              "Murphree, saturated reflux and feed, lower pressure, the condenser counted as a stage, more trays — "
              "and finds Table 3.1's lab L, V only with ideal trays or a taller column, not with 7 stages at 75 %. "
              "The data sets keep the source's stated CAD structure (7 stages, 75 %, the plant's feed stage)."]
    lines += ["", "## Data sets", "", "| column | set | points | converged | seconds | L range (lbmol/h) | V range (lbmol/h) |",
              "|---|---|---|---|---|---|---|"]
    for name, sets in data.items():
        for ds in sets.values():
            d = read_csv(ds.path)
            ok = d["converged"] == 1
            lines.append(f"| {name} | {ds.name} | {ds.points} | {ds.converged} | {ds.seconds:.1f} | "
                         f"{d['L'][ok].min():.4g} – {d['L'][ok].max():.4g} | {d['V'][ok].min():.4g} – {d['V'][ok].max():.4g} |")
    lines += ["", "Table 3.1 operating ranges: lab L 0.0321 – 2.243, V 0.0832 – 2.166; high purity L 132.82 – 263.64, "
              "V 180.06 – 375.09 lbmol/h.", ""]
    for name, s in summaries.items():
        lines += [f"## {name}: hidden-layer size study (NRMSE as defined in docs/sources.md D6)", "",
                  "| hidden | weights | early stopping | train NRMSE (L, V) | test NRMSE (L, V) | test mean | LM iterations | s |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in s["study"]:
            lines.append(f"| {r['n_hidden']} | {r['weights']} | {'yes' if r['early_stopping'] else 'no'} | "
                         f"{r['nrmse_train_L']:.4f}, {r['nrmse_train_V']:.4f} | {r['nrmse_test_L']:.4f}, {r['nrmse_test_V']:.4f} | "
                         f"**{r['nrmse_test']:.4f}** | {r['iterations']} | {r['seconds']:.2f} |")
        m = s["metadata"]
        lines += ["", f"Best size by test NRMSE (no early stopping): {s['best_hidden_by_test']} (the source: 5). "
                  f"Exported: 4-{s['chosen_hidden']}-2 → `{s['onnx']}`; NRMSE train {m['nrmse_train']['mean']:.4f}, "
                  f"test {m['nrmse_test']['mean']:.4f} (L {m['nrmse_test']['L']:.4f}, V {m['nrmse_test']['V']:.4f}); "
                  f"{s['iterations']} LM iterations, {s['nfev']} function evaluations, {s['train_seconds']:.2f} s "
                  f"for {TRAINING['restarts']} restarts; onnxruntime vs numpy max relative difference on the test set "
                  f"{s['onnx_vs_numpy_max_rel']:.1e}.", "", f"![parity]({name}_parity.png)", ""]
    return "\n".join(lines) + "\n"


def train_all(columns: Optional[Sequence[str]] = None, models_dir: Path = Path("results/train"),
              report_dir: Optional[Path] = None, regenerate: bool = True,
              workers: Optional[int] = None, echo: Callable[[str], None] = print) -> Dict[str, dict]:
    """Data (unless regenerate is False and the CSVs exist), nets, ONNX and (optionally) the report."""
    names = list(columns or STEADY_COLUMNS)
    data, summaries, nominal = {}, {}, {}
    for name in names:
        col = STEADY_COLUMNS[name]
        out = models_dir / name
        if not regenerate and out != MODELS_DIR / name and not any((out / f"{k}.csv").exists() for k in DATA_SETS):
            out.mkdir(parents=True, exist_ok=True)      # --reuse-data into a new folder: the committed data
            for k in DATA_SETS:
                if (MODELS_DIR / name / f"{k}.csv").exists():
                    shutil.copy(MODELS_DIR / name / f"{k}.csv", out / f"{k}.csv")
        if regenerate or not all((out / f"{k}.csv").exists() for k in DATA_SETS):
            echo(f"generating the {name} data sets …")
            data[name] = generate_data(col, out, workers, echo)
        else:
            data[name] = {k: existing_data_set(out / f"{k}.csv") for k in DATA_SETS}
        echo(f"training the {name} nets …")
        summaries[name] = train_column(col, out, echo)
        nominal[name] = nominal_comparison(col)
        n = nominal[name]
        echo(f"  Table 3.1 nominal point: L {n['L']:.4g} (table {n['L_table']:g}, {n['L_diff_pct']:+.1f} %), "
             f"V {n['V']:.4g} (table {n['V_table']:g}, {n['V_diff_pct']:+.1f} %)")
    if report_dir is not None:
        for name, s in summaries.items():
            parity_figure(s, report_dir / f"{name}_parity.png")
        (report_dir / "report.md").write_text(report_markdown(data, summaries, nominal))
        echo(f"report: {report_dir / 'report.md'}")
    return summaries
