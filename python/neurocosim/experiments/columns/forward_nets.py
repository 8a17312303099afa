"""The forward steady-state nets of the columns for the constrained NN model-based controller
(S1 §8.4.2, Fig. 8.1): (F, z, L/F, V/F) → (ln(x_D/(1−x_D)), ln(x_B/(1−x_B))).

Data: the high-purity column's own forward solves of the design model over the stress range
(steady/forward_data.py: fmus/models/HighPurityColumn/forward_{train, selection, test}.csv, z ±40 %,
F ±30 %, the moves around every design point there); the lab's the inverse nets' design data
(fmus/models/LabColumn/{train, selection, test}.csv, S1 §3.3), inputs and outputs swapped. Two transforms make one net fit both columns:
* flow ratios L/F, V/F as inputs: at constant tray efficiency the steady state depends on the feed
  rate only through them (S1 §8.4.7), so the net scales with F and extrapolates in F;
* log-odds outputs: the high-purity x_B ~ 1e-3, x_D ~ 0.999 span decades; in log-odds the map is
  near linear and a residual means the same relative error at both ends.
Linear output neurons (no output bound: the controller limits the moves, not the net).

    neurocosim train --forward [--column C] [--reuse-data] [--out DIR | --update-repo]   # -> DIR/<C>/forward.onnx

Artefacts (committed): fmus/models/<Column>/forward.onnx, forward_training.json (and the high-purity
forward_*.csv).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence

import numpy as np

from ...nn import nrmse, save_onnx, train_inverse_net
from ...steady.column import STEADY_COLUMNS
from ...steady.data import file_sha256, read_csv
from ...steady.forward_data import FILES as FORWARD_FILES, FORWARD_COLUMNS, generate_forward
from ...resources import MODELS_DIR

INPUT_NAMES = ("F", "z", "LF", "VF")
INPUT_UNITS = ("lbmol/h", "1", "1", "1")
OUTPUT_NAMES = ("lxD", "lxB")
OUTPUT_UNITS = ("1", "1")
HIDDEN_SIZES = (5, 6, 8)
# settings of the project's LM (nn.train); linear outputs, weights boxed as for the inverse nets
TRAINING = dict(restarts=12, seed=0, max_iterations=300, validation_fraction=0.0, init_range=0.3,
                weight_bound=10.0, output_activation="linear")


def logit(x: np.ndarray) -> np.ndarray:
    return np.log(x / (1.0 - x))


def forward_xy(data: Dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(F, z, L/F, V/F) and (logit xD, logit xB) of the converged rows."""
    ok = data["converged"] == 1
    F = data["F"][ok]
    X = np.column_stack([F, data["z"][ok], data["L"][ok] / F, data["V"][ok] / F])
    Y = np.column_stack([logit(data["xD"][ok]), logit(data["xB"][ok])])
    return X, Y


# the design model's gain directions (log-odds per L/F, V/F): more reflux at the same boilup makes both
# products richer in methanol, more boilup both leaner; and det < 0 (the L-V RGA exceeds 1): the controller
# solves the net for (L, V), so a restart whose gains or determinant have the other sign somewhere in the
# range gives wrong-way moves there (input multiplicity, S1 §8.4.2). (output, input, sign) in
# (F, z, LF, VF) -> (lxD, lxB).
GAIN_SIGNS = ((0, 2, +1), (0, 3, -1), (1, 2, +1), (1, 3, -1))


def wrong_directions(net, X: np.ndarray) -> float:
    """Fraction of (point, gain or determinant) pairs with the other sign than GAIN_SIGNS / det < 0."""
    J = net.input_jacobian(X)
    wrong = [np.sign(J[:, o, i]) != sign for o, i, sign in GAIN_SIGNS]
    det = J[:, 0, 2] * J[:, 1, 3] - J[:, 0, 3] * J[:, 1, 2]
    wrong.append(det >= 0)
    return float(np.mean(wrong))


def _ranges(A: np.ndarray) -> np.ndarray:
    return np.column_stack([A.min(axis=0), A.max(axis=0)])


def data_files(column: str) -> Dict[str, str]:
    """The CSV file names of a column's forward-net data by set (train, selection, test)."""
    return dict(FORWARD_FILES) if column in FORWARD_COLUMNS else {k: f"{k}.csv" for k in DATA_SETS}


def train_forward(column: str, data_dir: Path, out_dir: Path, echo: Callable[[str], None] = print) -> dict:
    """Train the forward net of one column from data_dir's CSVs; write out_dir/forward.onnx and
    forward_training.json; return the summary."""
    col = STEADY_COLUMNS[column]
    files = data_files(column)
    X, Y = forward_xy(read_csv(data_dir / files["train"]))
    Xs, Ys = forward_xy(read_csv(data_dir / files["selection"]))
    Xt, Yt = forward_xy(read_csv(data_dir / files["test"]))
    kwargs = dict(TRAINING, input_ranges=_ranges(X), output_ranges=_ranges(Y), input_names=INPUT_NAMES,
                  input_units=INPUT_UNITS, output_names=OUTPUT_NAMES, output_units=OUTPUT_UNITS)
    # restarts and sizes: fewest wrong gain directions on the training and selection points, then the
    # lowest selection NRMSE
    Xall = np.vstack([X, Xs])
    score = lambda net: (round(wrong_directions(net, Xall), 6), nrmse(net.forward(Xs), Ys)[1])
    study = []
    best = None
    for h in HIDDEN_SIZES:
        res = train_inverse_net(X, Y, n_hidden=h, score=score, **kwargs)
        wrong, sel = score(res.net)
        study.append({"n_hidden": h, "nrmse_train": float(res.nrmse_train), "nrmse_selection": float(sel),
                      "wrong_directions": wrong, "iterations": int(res.iterations)})
        echo(f"  {column} forward 4-{h}-2: NRMSE train {res.nrmse_train:.4f}, selection {sel:.4f}, "
             f"wrong gain directions {wrong:.3f}")
        if best is None or (wrong, sel) < best[1]:
            best = (res, (wrong, sel), h)
    res, (wrong, sel), h = best
    P, Pt = res.net.forward(X), res.net.forward(Xt)
    per_test, mean_test = nrmse(Pt, Yt)
    # the error in mole fractions, what the controller's bias feedback has to absorb
    inv = lambda l: 1.0 / (1.0 + np.exp(-l))
    err_mf = np.abs(inv(Pt) - inv(Yt)).max(axis=0)
    metadata = {
        "column": column, "kind": "forward",
        "transform": "inputs F, z, L/F, V/F (L, V in lbmol/h); outputs ln(x/(1-x)) of xD, xB",
        "model": f"steady-state design model, Murphree {col.eta:.2f} (neurocosim.steady), "
                 + ("forward solves over the stress range (steady/forward_data.py)" if column in FORWARD_COLUMNS
                    else "data of the inverse nets"),
        **{k2: v for k in DATA_SETS for k2, v in ((f"{k}_data", files[k]),
                                                  (f"{k}_data_sha256", file_sha256(data_dir / files[k])))},
        "n_hidden_study": study, "nrmse_selection": float(sel), "wrong_directions": wrong,
        "nrmse_test": {"lxD": float(per_test[0]), "lxB": float(per_test[1]), "mean": float(mean_test)},
        "max_abs_error_test_mf": {"xD": float(err_mf[0]), "xB": float(err_mf[1])},
        "training": {**TRAINING, "method": res.method, "iterations": int(res.iterations),
                     "best_restart": int(res.best_restart),
                     "restart_selection": "fewest wrong gain directions (GAIN_SIGNS, det < 0) on train + selection, "
                                          "then lowest NRMSE on selection.csv; size by the same"},
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    path = save_onnx(res.net, out_dir / "forward.onnx", metadata)
    summary = {"column": column, "chosen_hidden": h, "onnx": path.name, "metadata": metadata,
               "nrmse_train": float(nrmse(P, Y)[1])}
    (out_dir / "forward_training.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    echo(f"  {column}: forward 4-{h}-2, NRMSE test {mean_test:.4f}, max |error| on test xD {err_mf[0]:.2g}, "
         f"xB {err_mf[1]:.2g} mf -> {path}")
    return summary


DATA_SETS = ("train", "selection", "test")


def train_forward_all(columns: Optional[Sequence[str]] = None, out_dir: Path = Path("results/train"),
                      echo: Callable[[str], None] = print, regenerate: bool = True) -> Dict[str, dict]:
    """Forward nets of the columns into out_dir/<C>/, from the CSVs there if it has them (e.g. after
    `neurocosim train --out DIR`), else from the committed ones (fmus/models/<C>/). The columns with
    forward-solve data (FORWARD_COLUMNS) generate it into out_dir/<C>/ first unless regenerate is
    False (about 10 min for the high-purity column on one core)."""
    out = {}
    for c in columns or STEADY_COLUMNS:
        files = data_files(c).values()
        if c in FORWARD_COLUMNS and regenerate:
            echo(f"generating the {c} forward-solve data into {out_dir / c} ...")
            generate_forward(STEADY_COLUMNS[c], out_dir / c, echo)
        data = out_dir / c if all((out_dir / c / f).exists() for f in files) else MODELS_DIR / c
        echo(f"training the {c} forward net on {data} ...")
        out[c] = train_forward(c, data, out_dir / c, echo)
    return out
