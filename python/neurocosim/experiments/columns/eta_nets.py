"""The two nets of the efficiency-adaptive GMC (S1 §8.4.8), per column:

* net A, the efficiency estimator: (F, z, x_D, x_B, L, V) → η (Murphree vapour efficiency of the
  trays), "predictions for stage efficiency under the current operating conditions";
* net B, the efficiency-aware inverse: (F, z, x_D, x_B, η) → (L, V), the process-inverse model
  "which now takes F, z, x_D, x_B, and η as inputs".

Data: the design model (neurocosim.steady) at the inverse nets' design points (S1 §3.3:
factorial training grid, Latin-hypercube selection and test sets) × several efficiencies over a
range that covers the plant's drift (the stress suite's AR(1) efficiency drift stays within about
0.55–1.0; environment.py DRIFTS): training at ETA_TRAIN, the restart-selection and test sets
between those levels. Specifications the column cannot meet at a low efficiency do not converge
and are left out (kept in the CSV with converged = 0).

    neurocosim train --eta [--column C] [--out DIR | --update-repo]   # -> DIR/<C>/eta_*.csv, *.onnx

Artefacts (committed): fmus/models/<Column>/{eta_train, eta_selection, eta_test}.csv,
eta_estimator.onnx (net A), inverse_eta.onnx (net B), eta_training.json.
"""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence, Tuple

import numpy as np

from ...fmubuild.controller_fmus import CONTROLLER_DEFAULTS
from ...nn import nrmse, save_onnx, train_inverse_net
from ...nn.train import wrong_sign_fraction
from ...resources import MODELS_DIR
from ...steady.column import SPEC_NAMES, STEADY_COLUMNS, SteadyColumn
from ...steady.data import COLUMNS_UNITS, file_sha256, generate, read_csv, write_csv
from ...steady.designs import intermediate_design, selection_design, training_design

ETA_RANGE = (0.5, 1.0)                                 # the nets' efficiency range (clip of the estimate)
ETA_TRAIN = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
ETA_SELECTION = (0.55, 0.75, 0.95)
ETA_TEST = (0.65, 0.85)
ETA_COLUMNS = list(COLUMNS_UNITS) + [("eta", "1")]     # the design data's columns and the efficiency
DATA_SETS = ("eta_train", "eta_selection", "eta_test")
A_INPUTS, A_OUTPUTS = ("F", "z", "xD", "xB", "L", "V"), ("eta",)
A_UNITS = ("lbmol/h", "1", "1", "1", "lbmol/h", "lbmol/h")
B_INPUTS, B_UNITS, B_OUTPUTS = ("F", "z", "xD", "xB", "eta"), ("lbmol/h", "1", "1", "1", "1"), ("L", "V")
# hidden sizes studied (the high-purity data are 5 times the lab's: fewer sizes)
A_HIDDEN = {"LabColumn": (4, 6, 8), "HighPurityColumn": (4, 6)}
B_HIDDEN = {"LabColumn": (5, 7, 9), "HighPurityColumn": (5, 7)}
# the project's LM (nn.train), weights boxed as for the inverse nets (docs/training/report.md)
TRAINING = dict(restarts=8, seed=0, max_iterations=200, validation_fraction=0.0, init_range=0.3,
                weight_bound=10.0)
# net B's gain directions (output, input, sign) in (F, z, xD, xB, eta) -> (L, V): a purer distillate
# needs more reflux, a purer bottoms more boilup (as the inverse nets), and better trays need less of both
B_GAIN_SIGNS = ((0, 2, +1), (1, 3, -1), (0, 4, -1), (1, 4, -1))
# and of V - L, where the design data show it (input, sign): a purer distillate needs a smaller V - L
# on both columns, a purer bottoms a larger one on the high-purity column only. V - L is the
# distillate rate only without the energy balance's subcooling and latent-heat effects: on the lab's
# training grid d(V - L)/dxB has the opposite sign in 110 of 242 steps (high purity 25 of 1489;
# d(V - L)/dxD and the four B_GAIN_SIGNS in none), and a criterion the data contradict chooses the
# restart that fits them worst (tests/test_gmc_eta.py checks these tables against the data)
D_GAIN_SIGNS = {"LabColumn": ((2, -1),), "HighPurityColumn": ((2, -1), (3, -1))}
RESTART_SELECTION = ("net A: lowest NRMSE on eta_selection.csv; net B: fewest wrong gain directions (B_GAIN_SIGNS, "
                     "D_GAIN_SIGNS of the column) on train + selection, then lowest NRMSE on eta_selection.csv "
                     "in the net's output scaling (of ln L, ln V for log-scaled outputs); sizes by the same")
# net B's outputs are scaled in ln L, ln V (network.py output_scaling): near minimum reflux at a low
# efficiency the design model's L, V rise steeply (lab: L 0.02-1.9 lbmol/h, median 0.15), and a net
# scaled linearly on that range fits the tail and gets the gains of the bulk wrong (lab: det
# d(L, V)/d(xD, xB) of the wrong sign in 9-15 % of the box at eta 0.6-0.8, where the GMC's integral
# action diverges, docs/gmc-eta.md; with log scaling 0 %). The high-purity L, V span a factor of 2
# (132-264 lbmol/h), where the logarithm changes little: measured, the wrong gain directions of the
# restart chosen are about the same (9.5 against 11 % of the training and selection points)
B_OUTPUT_SCALING = {"LabColumn": "log", "HighPurityColumn": "linear"}
A_OUT_WIDEN = 0.1          # net A's output scaling range: ETA_RANGE widened by this fraction of its width
                           # on each side, so that its ends are not the tanh's asymptotes


def eta_design(col: SteadyColumn) -> Dict[str, Tuple[np.ndarray, Sequence[float]]]:
    """Every data set: (design points F, z, xD, xB; efficiencies), one pass per efficiency."""
    return {"eta_train": (training_design(col), ETA_TRAIN),
            "eta_selection": (selection_design(col), ETA_SELECTION),
            "eta_test": (intermediate_design(col), ETA_TEST)}


def generate_eta_data(col: SteadyColumn, out_dir: Path, workers: Optional[int] = None,
                      echo: Callable[[str], None] = print) -> Dict[str, dict]:
    """The three CSVs of one column; returns {set: {"points", "converged", "seconds"}}."""
    stats = {}
    for name, (design, etas) in eta_design(col).items():
        started = time.perf_counter()
        rows = []
        for eta in etas:
            for r in generate(dataclasses.replace(col, eta=eta), design, workers):
                rows.append({**r, "eta": float(eta)})
        seconds = time.perf_counter() - started
        ok = sum(bool(r["converged"]) for r in rows)
        path = write_csv(rows, out_dir / f"{name}.csv", ETA_COLUMNS)
        stats[name] = {"points": len(rows), "converged": ok}        # no wall times: the json is committed
        echo(f"  {col.name} {name}: {ok}/{len(rows)} points converged in {seconds:.1f} s -> {path}")
    return stats


def eta_xy(path: Path, column: str) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(X_A, Y_A, X_B, Y_B) of the converged rows of an eta_*.csv whose L, V lie in the column's MV
    ranges (S1 Table 3.1): near minimum reflux at a low efficiency the design model asks for up to
    4 times Lmax, moves the plant cannot get; in the data they would stretch the nets' L, V scaling
    over a tail the controller never sees (lab net A: mean |eta error| on the test set 0.034 with
    them, 0.019 without)."""
    lim = CONTROLLER_DEFAULTS[column]
    d = read_csv(path, ETA_COLUMNS)
    ok = ((d["converged"] == 1) & (d["L"] >= lim["Lmin"]) & (d["L"] <= lim["Lmax"])
          & (d["V"] >= lim["Vmin"]) & (d["V"] <= lim["Vmax"]))
    col = lambda names: np.column_stack([d[n][ok] for n in names])      # noqa: E731
    return col(A_INPUTS), col(A_OUTPUTS), col(B_INPUTS), col(B_OUTPUTS)


def wrong_directions(net, X: np.ndarray, column: str) -> float:
    """Fraction of (point, gain) pairs of net B with the other sign than B_GAIN_SIGNS and the column's
    D_GAIN_SIGNS."""
    J = net.input_jacobian(X)
    wrong = [np.sign(J[:, o, i]) != sign for o, i, sign in B_GAIN_SIGNS]
    wrong += [np.sign(J[:, 1, i] - J[:, 0, i]) != sign for i, sign in D_GAIN_SIGNS[column]]
    return float(np.mean(wrong))


def grid_step_signs(X: np.ndarray, Y: np.ndarray) -> Dict[str, Tuple[int, int]]:
    """On a factorial design (net B's training rows X: F, z, xD, xB, eta; Y: L, V): per gain of
    B_GAIN_SIGNS and of V - L along xD and xB, (steps with the other sign, steps) over every pair of
    rows one level apart in that input — what the design model itself says about the directions."""
    X = np.round(np.asarray(X, float), 12)
    rows = {tuple(x): y for x, y in zip(X, np.asarray(Y, float))}
    levels = [np.unique(X[:, i]) for i in range(X.shape[1])]
    gains = {f"d{'LV'[o]}/d{B_INPUTS[i]}": (i, lambda d, o=o: d[o], sign) for o, i, sign in B_GAIN_SIGNS}
    gains.update({f"d(V-L)/d{B_INPUTS[i]}": (i, lambda d: d[1] - d[0], sign) for i, sign in ((2, -1), (3, -1))})
    out = {}
    for name, (i, of, sign) in gains.items():
        against = total = 0
        for x, y in rows.items():
            k = int(np.searchsorted(levels[i], x[i]))
            if k + 1 < len(levels[i]):
                up = rows.get(x[:i] + (float(levels[i][k + 1]),) + x[i + 1:])
                if up is not None:
                    total += 1
                    against += bool(np.sign(of(up - y)) != sign)
        out[name] = (against, total)
    return out


def _selection_nrmse(net, X: np.ndarray, Y: np.ndarray) -> float:
    """Mean NRMSE on a selection set in the quantity the net's outputs are scaled on (ln L, ln V for
    log-scaled outputs: in L, V the few points near minimum reflux would decide)."""
    P = net.forward(X)
    return nrmse(np.log(P), np.log(Y))[1] if net.output_scaling == "log" else nrmse(P, Y)[1]


def _ranges(A: np.ndarray) -> np.ndarray:
    return np.column_stack([A.min(axis=0), A.max(axis=0)])


def _study(X: np.ndarray, Y: np.ndarray, Xs: np.ndarray, Ys: np.ndarray, sizes: Sequence[int], kwargs: dict,
           score: Callable, label: str, echo: Callable[[str], None]) -> Tuple[object, int, list]:
    """Train every size; keep the one with the lowest score (restarts are chosen by the same)."""
    best, study = None, []
    for h in sizes:
        started = time.perf_counter()
        res = train_inverse_net(X, Y, n_hidden=h, score=score, **kwargs)
        s = score(res.net)
        study.append({"n_hidden": h, "nrmse_train": float(res.nrmse_train), "nrmse_selection": float(s[-1]),
                      "score": [float(v) for v in s], "iterations": int(res.iterations)})
        echo(f"  {label} {X.shape[1]}-{h}-{Y.shape[1]}: NRMSE train {res.nrmse_train:.4f}, selection {s[-1]:.4f} "
             f"({time.perf_counter() - started:.1f} s)")
        if best is None or s < best[1]:
            best = (res, s, h)
    return best[0], best[2], study


def data_stats(data_dir: Path) -> Dict[str, dict]:
    """Points and converged points of each eta_*.csv, and how many of those lie in the MV ranges."""
    out = {}
    for k in DATA_SETS:
        d = read_csv(data_dir / f"{k}.csv", ETA_COLUMNS)
        out[k] = {"points": int(len(d["F"])), "converged": int((d["converged"] == 1).sum())}
    return out


def train_eta(column: str, data_dir: Path, out_dir: Path, echo: Callable[[str], None] = print) -> dict:
    """Nets A and B of one column from data_dir's eta_*.csv; writes out_dir/eta_estimator.onnx,
    inverse_eta.onnx and eta_training.json; returns the summary."""
    col = STEADY_COLUMNS[column]
    XA, YA, XB, YB = eta_xy(data_dir / "eta_train.csv", column)
    XAs, YAs, XBs, YBs = eta_xy(data_dir / "eta_selection.csv", column)
    XAt, YAt, XBt, YBt = eta_xy(data_dir / "eta_test.csv", column)
    spec_ranges = [col.ranges[n] for n in SPEC_NAMES]
    width = ETA_RANGE[1] - ETA_RANGE[0]
    a_kwargs = dict(TRAINING, input_ranges=spec_ranges + _ranges(XA[:, 4:]).tolist(),
                    output_ranges=[[ETA_RANGE[0] - A_OUT_WIDEN * width, ETA_RANGE[1] + A_OUT_WIDEN * width]],
                    input_names=A_INPUTS, input_units=A_UNITS, output_names=A_OUTPUTS, output_units=("1",))
    b_kwargs = dict(TRAINING, input_ranges=spec_ranges + [list(ETA_RANGE)], output_ranges=_ranges(YB),
                    input_names=B_INPUTS, input_units=B_UNITS, output_names=B_OUTPUTS,
                    output_units=("lbmol/h", "lbmol/h"), output_scaling=B_OUTPUT_SCALING[column])
    a_score = lambda net: (nrmse(net.forward(XAs), YAs)[1],)                                   # noqa: E731
    b_all = np.vstack([XB, XBs])
    b_score = lambda net: (round(wrong_directions(net, b_all, column), 6), _selection_nrmse(net, XBs, YBs))  # noqa: E731
    net_a, ha, study_a = _study(XA, YA, XAs, YAs, A_HIDDEN[column], a_kwargs, a_score, f"{column} net A", echo)
    net_b, hb, study_b = _study(XB, YB, XBs, YBs, B_HIDDEN[column], b_kwargs, b_score, f"{column} net B", echo)
    eta_err = np.abs(np.clip(net_a.net.forward(XAt), *ETA_RANGE) - YAt)[:, 0]
    per_b, mean_b = nrmse(net_b.net.forward(XBt), YBt)
    rel_b = np.abs(net_b.net.forward(XBt) / YBt - 1).max(axis=0)
    shas = {f"{k}_sha256": file_sha256(data_dir / f"{k}.csv") for k in DATA_SETS}
    common = {"column": column, "model": f"steady-state design model (neurocosim.steady), Murphree efficiency "
                                         f"varied: train {list(ETA_TRAIN)}, selection {list(ETA_SELECTION)}, "
                                         f"test {list(ETA_TEST)} (the design model's own: {col.eta:.2f})",
              **shas, "eta_range": list(ETA_RANGE),
              "training": {**TRAINING, "method": "marquardt", "restart_selection": RESTART_SELECTION}}
    meta_a = {**common, "kind": "eta_estimator", "source": "S1 §8.4.8, network A: (F, z, xD, xB, L, V) -> eta",
              "n_hidden_study": study_a, "max_abs_error_test": float(eta_err.max()),
              "mean_abs_error_test": float(eta_err.mean()), "best_restart": int(net_a.best_restart)}
    meta_b = {**common, "kind": "inverse_eta", "source": "S1 §8.4.8, network B: (F, z, xD, xB, eta) -> (L, V)",
              "n_hidden_study": study_b,
              "nrmse_test": {"L": float(per_b[0]), "V": float(per_b[1]), "mean": float(mean_b)},
              "max_rel_error_test": {"L": float(rel_b[0]), "V": float(rel_b[1])},
              "wrong_sign_gains_test": wrong_sign_fraction(net_b.net, XBt, B_GAIN_SIGNS),
              "wrong_directions_test": wrong_directions(net_b.net, XBt, column),
              "best_restart": int(net_b.best_restart)}
    out_dir.mkdir(parents=True, exist_ok=True)
    pa = save_onnx(net_a.net, out_dir / "eta_estimator.onnx", meta_a)
    pb = save_onnx(net_b.net, out_dir / "inverse_eta.onnx", meta_b)
    stats = data_stats(data_dir)
    for k, n in (("eta_train", len(XA)), ("eta_selection", len(XAs)), ("eta_test", len(XAt))):
        stats[k]["in_mv_ranges"] = int(n)
    summary = {"column": column, "data": stats, "net_A": {"onnx": pa.name, "hidden": ha, **meta_a},
               "net_B": {"onnx": pb.name, "hidden": hb, "output_scaling": net_b.net.output_scaling, **meta_b}}
    (out_dir / "eta_training.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    echo(f"  {column}: net A 6-{ha}-1, |eta error| on test max {eta_err.max():.3f}, mean {eta_err.mean():.4f}; "
         f"net B 5-{hb}-2, NRMSE test {mean_b:.4f}, max rel. error L {rel_b[0]:.3f}, V {rel_b[1]:.3f} -> {out_dir}")
    return summary


def train_eta_all(columns: Optional[Sequence[str]] = None, out_dir: Path = Path("results/train"),
                  workers: Optional[int] = None, regenerate: bool = True,
                  echo: Callable[[str], None] = print) -> Dict[str, dict]:
    """Data (unless regenerate is False and out_dir/<C> has it) and both nets of each column."""
    out = {}
    for c in columns or STEADY_COLUMNS:
        d = out_dir / c
        if regenerate or not all((d / f"{k}.csv").exists() for k in DATA_SETS):
            echo(f"generating the {c} efficiency data ...")
            generate_eta_data(STEADY_COLUMNS[c], d, workers, echo)
        echo(f"training the {c} efficiency nets on {d} ...")
        out[c] = train_eta(c, d, d, echo)
    return out


__all__ = ["ETA_RANGE", "ETA_COLUMNS", "eta_xy", "generate_eta_data", "train_eta", "train_eta_all", "MODELS_DIR"]
