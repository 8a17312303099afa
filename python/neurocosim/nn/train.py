"""Training of the inverse network by batch Levenberg–Marquardt (S1 §2.6.4–2.7, §3.3).

The unknowns are the k weights; the equations are one per (pattern, output) in scaled units,
φ = Σ (f_i − y_i)² [S1 Eq. 2.14], all weights updated together once per epoch (batch learning).
Initial weights are uniform in ±0.1 (docs/sources.md D6) from `numpy.random.default_rng(seed)`;
the validation split and every restart come from that one generator, so a run is deterministic.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .marquardt import marquardt
from .network import InverseNet, ranges_from_data, weight_count

METHODS = ("marquardt", "scipy-lm")


def nrmse(Y_hat: Any, Y: Any) -> Tuple[np.ndarray, float]:
    """docs/sources.md D6: per output √(Σ(ŷ−y)² / Σ(y−ȳ)²), and the mean over the outputs.

    Returns (per-output array, mean). A constant target column gives inf (0 if fit exactly)."""
    Y_hat = np.asarray(Y_hat, float)
    Y = np.asarray(Y, float)
    if Y.ndim == 1:
        Y, Y_hat = Y.reshape(-1, 1), Y_hat.reshape(-1, 1)
    if Y_hat.shape != Y.shape:
        raise ValueError(f"shape mismatch {Y_hat.shape} vs {Y.shape}")
    num = np.sum((Y_hat - Y) ** 2, axis=0)
    den = np.sum((Y - Y.mean(axis=0)) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        per = np.where(den > 0, np.sqrt(num / np.where(den > 0, den, 1.0)), np.where(num > 0, np.inf, 0.0))
    return per, float(np.mean(per))


@dataclass
class RestartSummary:
    restart: int
    sse: float                    # training SSE in scaled units (the φ minimised)
    nrmse_train: float
    nrmse_validation: Optional[float]
    iterations: int
    nfev: int
    status: int
    message: str


@dataclass
class TrainResult:
    """Best network and the training diagnostics (S1 §3.4 "reported training effort")."""

    net: InverseNet
    sse: float
    nrmse_train: float
    nrmse_train_per_output: np.ndarray
    nrmse_validation: Optional[float]
    nrmse_validation_per_output: Optional[np.ndarray]
    iterations: int
    nfev: int
    njev: int
    seconds: float
    best_restart: int
    restarts: List[RestartSummary]
    validation_history: List[float]        # validation NRMSE per iteration of the best restart (0 = start)
    method: str
    status: int
    message: str
    train_index: np.ndarray
    validation_index: np.ndarray
    early_stopping: bool = False
    best_iteration: Optional[int] = None   # iteration whose weights were kept (early stopping)
    extra: Dict[str, Any] = field(default_factory=dict)


def wrong_sign_fraction(net: InverseNet, X: Any, gain_signs: Sequence[Tuple[int, int, int]]) -> float:
    """Fraction of (point, gain) pairs where ∂output/∂input has not the given sign (0 if none given)."""
    if not gain_signs:
        return 0.0
    J = net.input_jacobian(X)
    wrong = [np.sign(J[:, o, i]) != sign for o, i, sign in gain_signs]
    return float(np.mean(wrong))


def _split(n: int, fraction: float, rng: np.random.Generator) -> Tuple[np.ndarray, np.ndarray]:
    """Held-out validation indices (S1 §3.4, e.g. 10 %); at least 1 point if fraction > 0."""
    if not 0.0 <= fraction < 1.0:
        raise ValueError("validation_fraction must lie in [0, 1)")
    n_val = int(round(fraction * n))
    if fraction > 0 and n_val == 0:
        n_val = 1
    perm = rng.permutation(n)
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def _fit_one(template: InverseNet, w0: np.ndarray, Xs: np.ndarray, Ys: np.ndarray,
             Xv_s: Optional[np.ndarray], Yv: Optional[np.ndarray], method: str, max_iterations: int,
             early_stopping: bool, patience: int, weight_bound: Optional[float],
             weight_decay: float = 0.0) -> Dict[str, Any]:
    """One training run from w0; returns the final (or best-validation) weights and counters.
    weight_decay δ > 0 minimises (1/N) Σ e² + δ |w|² (N equations, scaled units): the weights
    enter as δN-weighted extra residuals, so LM is unchanged."""
    decay = np.sqrt(weight_decay * Ys.size)
    target = np.concatenate([Ys.reshape(-1), np.zeros(w0.size if decay > 0 else 0)])

    def fun(w: np.ndarray) -> np.ndarray:
        f = template.forward_scaled(Xs, w).reshape(-1)
        return np.concatenate([f, decay * w]) if decay > 0 else f

    def jac(w: np.ndarray) -> np.ndarray:
        J = template.weight_jacobian(Xs, w)
        return np.vstack([J, decay * np.eye(w.size)]) if decay > 0 else J

    def val_nrmse(w: np.ndarray) -> float:
        return nrmse(template.unscale_outputs(template.forward_scaled(Xv_s, w)), Yv)[1]

    history: List[float] = []
    best = {"nrmse": np.inf, "w": w0.copy(), "it": 0, "since": 0}
    if Xv_s is not None:
        history.append(val_nrmse(w0))
        best.update(nrmse=history[0])

    def callback(it: int, w: np.ndarray, phi: float) -> bool:
        if Xv_s is None:
            return False
        v = val_nrmse(w)
        history.append(v)
        if v < best["nrmse"]:
            best.update(nrmse=v, w=w.copy(), it=it, since=0)
        else:
            best["since"] += 1
        # early stopping: the validation NRMSE has not improved for `patience` iterations
        return bool(early_stopping and best["since"] >= patience)

    if method == "marquardt":
        bounds = None if weight_bound is None else (-weight_bound, weight_bound)
        res = marquardt(fun, w0, y=target, jac=jac, bounds=bounds, max_iterations=max_iterations,
                        callback=callback)
        w, it, nfev, njev, status, msg = res.x, res.iterations, res.nfev, res.njev, res.status, res.message
    elif method == "scipy-lm":
        from scipy.optimize import least_squares

        # cross-check only: MINPACK LM with the analytic Jacobian; no per-iteration callback,
        # so the validation NRMSE is logged at the end and early stopping is not available
        r = least_squares(lambda w: fun(w) - target, w0, jac=jac, method="lm",
                          max_nfev=max(2 * max_iterations, 10), xtol=1e-10, ftol=1e-12, gtol=1e-12)
        w, it, nfev, njev, status, msg = r.x, int(r.njev or 0), int(r.nfev), int(r.njev or 0), int(r.status), r.message
        if Xv_s is not None:
            callback(it, w, 0.0)
    else:
        raise ValueError(f"unknown method {method!r}; use one of {METHODS}")

    best_it = None
    if early_stopping and Xv_s is not None:
        w, best_it = best["w"], best["it"]          # keep the best-validation weights
    return {"w": np.asarray(w, float), "iterations": it, "nfev": nfev, "njev": njev,
            "status": status, "message": msg, "history": history, "best_iteration": best_it}


def train_inverse_net(X: Any, Y: Any, n_hidden: int = 5, input_ranges: Any = None, output_ranges: Any = None,
                      restarts: int = 5, seed: int = 0, method: str = "marquardt", max_iterations: int = 100,
                      validation_fraction: float = 0.1, early_stopping: bool = False, patience: int = 5,
                      init_range: float = 0.1, output_scale: float = 1.0, weight_bound: float | None = None,
                      output_activation: str = "tanh", output_scaling: str = "linear",
                      input_names: Sequence[str] | None = None, input_units: Sequence[str] | None = None,
                      output_names: Sequence[str] | None = None, output_units: Sequence[str] | None = None,
                      selection: Tuple[Any, Any] | None = None,
                      gain_signs: Sequence[Tuple[int, int, int]] = (), weight_decay: float = 0.0,
                      score: Callable[[InverseNet], Any] | None = None) -> TrainResult:
    """Train an n_in-n_hidden-n_out inverse net on (X, Y) in engineering units (S1 §2.6.4–2.7, §3.3).

    Default ranges: the column min/max of the full data set (the factorial design spans the
    Table 3.1 operating ranges). `validation_fraction` of the points is held out and not trained
    on; its NRMSE is logged every iteration. Without early stopping the best restart is the one
    with the lowest NRMSE on `selection` = (X, Y), points not trained on (e.g. between the
    training levels), or without it the lowest training SSE; with early stopping, the one with
    the lowest validation NRMSE, and its best-validation weights are returned. `gain_signs`
    (output, input, ±1), e.g. ((0, 2, +1), (1, 3, -1)) for ∂L/∂x_D > 0 and ∂V/∂x_B < 0, makes
    the selection first prefer the restart whose gains have those signs at the most selection
    points (a controller that inverts the net needs the gain's direction right, S1 §7.3).
    `score` (net → comparable, lower is better) overrides all of these: the restart with the
    lowest score is kept (the scores are in extra["restart_scores"]). `restarts` independent ±`init_range` starts.
    `weight_decay` δ (marquardt only) adds δ |w|² to the mean-square criterion in scaled units
    (regularisation by weight decay, Nørgaard et al. 2000, §2.4: W_N = 1/(2N) Σ ε² + 1/(2N) θᵀDθ
    with D = 2Nδ I); 0 is the plain least-squares fit.
    `weight_bound` (marquardt only) optionally boxes every weight in ±weight_bound (not in the
    source; the faithful default is unbounded). `output_scale` 0.9 is a variant of the S1 §2.2 ±1 scaling.
    `output_scaling` "log" scales ln Y instead of Y (positive outputs over orders of magnitude; InverseNet).
    """
    t0 = time.perf_counter()
    X = np.asarray(X, float)
    Y = np.asarray(Y, float)
    if Y.ndim == 1:
        Y = Y.reshape(-1, 1)
    if X.ndim != 2 or X.shape[0] != Y.shape[0]:
        raise ValueError(f"X {X.shape} and Y {Y.shape} need the same number of rows")
    if restarts < 1:
        raise ValueError("restarts must be >= 1")
    if weight_bound is not None and method != "marquardt":
        raise ValueError("weight_bound needs method='marquardt' (MINPACK LM has no bounds)")
    if weight_decay < 0 or (weight_decay > 0 and method != "marquardt"):
        raise ValueError("weight_decay must be >= 0 and needs method='marquardt'")
    if early_stopping and validation_fraction <= 0:
        raise ValueError("early stopping needs validation_fraction > 0")
    if output_scaling == "log" and not np.all(Y > 0.0):
        raise ValueError(f"output_scaling 'log' needs positive training outputs: {int(np.sum(~(Y > 0.0)))} of "
                         f"{Y.size} values are not (their logarithm is undefined)")
    n_in, n_out = X.shape[1], Y.shape[1]
    kwargs: Dict[str, Any] = {"output_scale": output_scale, "output_activation": output_activation,
                              "output_scaling": output_scaling}
    for key, val in (("input_names", input_names), ("input_units", input_units),
                     ("output_names", output_names), ("output_units", output_units)):
        if val is not None:
            kwargs[key] = tuple(val)
    template = InverseNet.create(n_in, n_hidden, n_out,
                                 ranges_from_data(X) if input_ranges is None else input_ranges,
                                 ranges_from_data(Y) if output_ranges is None else output_ranges, **kwargs)

    rng = np.random.default_rng(seed)
    tr, va = _split(X.shape[0], validation_fraction, rng)
    Xs, Ys = template.scale_inputs(X[tr]), template.scale_outputs(Y[tr])
    Xv_s = template.scale_inputs(X[va]) if va.size else None
    Yv = Y[va] if va.size else None
    if Ys.size < template.n_weights:
        raise ValueError(f"{Ys.size} equations for {template.n_weights} weights: too few training points")

    runs, summaries = [], []
    for r in range(restarts):
        w0 = rng.uniform(-init_range, init_range, template.n_weights)
        run = _fit_one(template, w0, Xs, Ys, Xv_s, Yv, method, max_iterations, early_stopping, patience,
                       weight_bound, weight_decay)
        net = template.copy(run["w"])
        e = net.forward_scaled(Xs) - Ys
        run["sse"] = float(np.sum(e * e))
        run["nrmse_train"] = nrmse(net.forward(X[tr]), Y[tr])
        run["nrmse_val"] = nrmse(net.forward(X[va]), Yv) if va.size else None
        run["net"] = net
        runs.append(run)
        summaries.append(RestartSummary(r, run["sse"], run["nrmse_train"][1],
                                        None if run["nrmse_val"] is None else run["nrmse_val"][1],
                                        run["iterations"], run["nfev"], run["status"], run["message"]))

    extra: Dict[str, Any] = {}
    if score is not None:
        extra["restart_scores"] = [score(run["net"]) for run in runs]
        best_r = min(range(len(runs)), key=lambda k: extra["restart_scores"][k])
    elif early_stopping:
        best_r = int(np.argmin([s.nrmse_validation for s in summaries]))
    elif selection is not None:
        Xsel, Ysel = (np.asarray(a, float) for a in selection)
        scores = [(wrong_sign_fraction(run["net"], Xsel, gain_signs),
                   nrmse(run["net"].forward(Xsel), Ysel.reshape(len(Xsel), -1))[1]) for run in runs]
        best_r = min(range(len(runs)), key=lambda k: scores[k])
    else:
        best_r = int(np.argmin([s.sse for s in summaries]))
    b = runs[best_r]
    net = b["net"]
    net.info.update({"method": method, "seed": seed, "restarts": restarts, "best_restart": best_r,
                     "n_train": int(tr.size), "n_validation": int(va.size),
                     "weights_init": f"uniform +-{init_range}", "early_stopping": early_stopping,
                     **({"weight_decay": weight_decay} if weight_decay > 0 else {})})
    return TrainResult(
        net=net, sse=b["sse"], nrmse_train=b["nrmse_train"][1], nrmse_train_per_output=b["nrmse_train"][0],
        nrmse_validation=None if b["nrmse_val"] is None else b["nrmse_val"][1],
        nrmse_validation_per_output=None if b["nrmse_val"] is None else b["nrmse_val"][0],
        iterations=b["iterations"], nfev=b["nfev"], njev=b["njev"], seconds=time.perf_counter() - t0,
        best_restart=best_r, restarts=summaries, validation_history=b["history"], method=method,
        status=b["status"], message=b["message"], train_index=tr, validation_index=va,
        early_stopping=early_stopping, best_iteration=b["best_iteration"], extra=extra,
    )


def hidden_size_study(X: Any, Y: Any, X_test: Any, Y_test: Any, sizes: Sequence[int] = (3, 4, 5, 6, 7),
                      **train_kwargs: Any) -> List[Dict[str, Any]]:
    """S1 §3.4 hidden-layer size study: one row per size with the weight count, training and
    test NRMSE (per output and mean), iterations and wall time. The source found 5 best on test."""
    X_test = np.asarray(X_test, float)
    Y_test = np.asarray(Y_test, float)
    if Y_test.ndim == 1:
        Y_test = Y_test.reshape(-1, 1)
    rows: List[Dict[str, Any]] = []
    for h in sizes:
        res = train_inverse_net(X, Y, n_hidden=int(h), **train_kwargs)
        per, mean = nrmse(res.net.forward(X_test), Y_test)
        names = res.net.output_names
        row: Dict[str, Any] = {"n_hidden": int(h),
                               "weights": weight_count(res.net.n_in, int(h), res.net.n_out),
                               "nrmse_train": res.nrmse_train}
        row.update({f"nrmse_train_{n}": float(v) for n, v in zip(names, res.nrmse_train_per_output)})
        row["nrmse_test"] = mean
        row.update({f"nrmse_test_{n}": float(v) for n, v in zip(names, per)})
        row.update({"iterations": res.iterations, "seconds": res.seconds, "result": res})
        rows.append(row)
    return rows
