"""Second-order NARX models of the motor drive (S3 §3.1–3.2, Eqs. 28, 30): regressors, and the two
trainers the issue compares — the paper's pattern-by-pattern back-propagation with momentum
(Eqs. 11–14) and batch Levenberg–Marquardt (the column nets' routine, `nn.marquardt`).

Nets are `InverseNet`s with a tanh hidden layer and a *linear* output neuron, a bias in every
neuron, weights initialised uniformly in ±0.5, inputs and output scaled to ±1 on given ranges.

    forward:  φ(t) = [y(t−1), y(t−2), u(t−1), u(t−2)]  →  ŷ(t)            (Eq. 28; more lags: `forward_inputs`)
    inverse:  φ_inv(t) = [y(t+1), y(t), y(t−1), u(t−1)]  →  û(t)            (docs/sources.md D12)

In control the inverse net gets the reference r(t+1) in place of y(t+1).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .network import InverseNet
from .train import train_inverse_net

INVERSE_INPUTS = ("r_next", "y", "y_1", "u_1")         # y(t+1) (the reference in control), y(t), y(t-1), u(t-1)


def forward_inputs(lags: Tuple[int, int] = (2, 2)) -> Tuple[str, ...]:
    """The forward net's input names for (n_y, n_u) lags: y_1 … y_ny, u_1 … u_nu (y(t−1) …, u(t−1) …)."""
    ny, nu = check_lags(lags)
    return tuple(f"y_{k}" for k in range(1, ny + 1)) + tuple(f"u_{k}" for k in range(1, nu + 1))


def check_lags(lags: Sequence[int]) -> Tuple[int, int]:
    """(n_y, n_u), each at least 2 (every forward net has S3 Eq. 28's two lags of each signal)."""
    ny, nu = (int(v) for v in lags)
    if ny < 2 or nu < 2 or (ny, nu) != tuple(lags):
        raise ValueError(f"a forward NARX regressor has >= 2 whole lags of y and of u, got {tuple(lags)}")
    return ny, nu


def forward_lags(net: InverseNet) -> Tuple[int, int]:
    """(n_y, n_u) of a forward net, from its input names (`forward_inputs`); ValueError for another net."""
    names = tuple(net.input_names)
    ny = sum(1 for n in names if n.startswith("y_"))
    if ny < 2 or len(names) - ny < 2 or names != forward_inputs((ny, len(names) - ny)):
        raise ValueError(f"a forward NARX net has inputs y_1 … y_ny, u_1 … u_nu (at least 2 of each), got {names}")
    return ny, len(names) - ny


FORWARD_INPUTS = forward_inputs()                      # S3 Eq. 28: y(t-1), y(t-2), u(t-1), u(t-2)


def forward_regressors(y: np.ndarray, u: np.ndarray, lags: Tuple[int, int] = (2, 2)) -> Tuple[np.ndarray, np.ndarray]:
    """(Φ, target) for t = m … N−1, m = max(n_y, n_u): rows [y(t−1) … y(t−n_y), u(t−1) … u(t−n_u)], target
    y(t) (S3 Eq. 28 with the default (2, 2))."""
    ny, nu = check_lags(lags)
    y, u = np.asarray(y, float), np.asarray(u, float)
    m, N = max(ny, nu), len(y)
    X = np.column_stack([y[m - k: N - k] for k in range(1, ny + 1)] + [u[m - k: N - k] for k in range(1, nu + 1)])
    return X, y[m:]


def inverse_regressors(y: np.ndarray, u: np.ndarray, horizon: int = 1) -> Tuple[np.ndarray, np.ndarray]:
    """(Φ_inv, target) for t = 1 … N−1−d: rows [y(t+d), y(t), y(t−1), u(t−1)], target u(t); d =
    `horizon` samples (1: the one-step inverse of docs/sources.md D12; d > 1: the command that, held, brings the
    output to y(t+d) — in control r(t+d))."""
    y, u = np.asarray(y, float), np.asarray(u, float)
    d = int(horizon)
    if d < 1 or len(y) < d + 3:
        raise ValueError(f"horizon must be >= 1 and below len(y) - 2, got {horizon} for {len(y)} samples")
    n = len(y) - d - 1                      # t = 1 … N−1−d
    X = np.column_stack([y[1 + d: 1 + d + n], y[1: 1 + n], y[: n], u[: n]])
    return X, u[1: 1 + n]


def narx_net(input_names: Sequence[str], input_units: Sequence[str], input_ranges, output_name: str,
             output_unit: str, output_range, n_hidden: int, weights: Any = None) -> InverseNet:
    return InverseNet.create(len(input_names), n_hidden, 1, input_ranges, [output_range], weights=weights,
                             input_names=tuple(input_names), input_units=tuple(input_units),
                             output_names=(output_name,), output_units=(output_unit,),
                             output_activation="linear")


@dataclass
class BackpropResult:
    net: InverseNet
    epochs: int
    sse_history: List[float]                 # training SSE (scaled output units) after every epoch
    validation_history: List[float]          # validation mean-square residual (scaled) after every epoch
    stopped: str
    seconds: float
    info: Dict[str, Any] = field(default_factory=dict)


def train_backprop(template: InverseNet, X: np.ndarray, Y: np.ndarray, alpha: float = 0.01, beta: float = 0.9,
                   max_epochs: int = 400, sse_goal: Optional[float] = None, init_range: float = 0.5,
                   seed: int = 0, validation: Optional[Tuple[np.ndarray, np.ndarray]] = None,
                   patience: int = 20) -> BackpropResult:
    """Pattern-by-pattern back-propagation with momentum (S3 §3.2, Eqs. 11–14) on the scaled
    data: for every sample, δ_k = y_k − ŷ_k (linear output), δ_j = (1 − h_j²) Σ_k δ_k w_kj,
    Δw(s) = α δ x + β Δw(s−1). Stops when the epoch's SSE falls below `sse_goal` (Eq. 29, scaled
    output units), or — without a goal — when the validation mean-square residual has not
    improved for `patience` epochs (the weights of its best epoch are returned; docs/sources.md D12),
    or after `max_epochs`."""
    started = time.perf_counter()
    rng = np.random.default_rng(seed)
    net = template.copy(rng.uniform(-init_range, init_range, template.n_weights))
    Xs = net.scale_inputs(X)
    Ys = net.scale_outputs(np.asarray(Y, float).reshape(-1, net.n_out))
    W1, b1, W2, b2 = (a.copy() for a in net.unpack())
    dW1, db1, dW2, db2 = (np.zeros_like(a) for a in (W1, b1, W2, b2))
    Xv_s = Yv_s = None
    if validation is not None:
        Xv_s = net.scale_inputs(validation[0])
        Yv_s = net.scale_outputs(np.asarray(validation[1], float).reshape(-1, net.n_out))
    sse_hist: List[float] = []
    val_hist: List[float] = []
    best = (np.inf, None, 0)
    stopped = f"{max_epochs} epochs"
    for epoch in range(1, max_epochs + 1):
        for x, yt in zip(Xs, Ys):
            h = np.tanh(W1 @ x + b1)
            d_out = yt - (W2 @ h + b2)                      # Eq. 11, linear output
            d_hid = (1.0 - h * h) * (W2.T @ d_out)          # Eq. 12
            dW2 = alpha * np.outer(d_out, h) + beta * dW2   # Eq. 13
            db2 = alpha * d_out + beta * db2
            dW1 = alpha * np.outer(d_hid, x) + beta * dW1   # Eq. 14
            db1 = alpha * d_hid + beta * db1
            W2 += dW2
            b2 += db2
            W1 += dW1
            b1 += db1
        w = InverseNet.pack(W1, b1, W2, b2)
        e = net.forward_scaled(Xs, w) - Ys
        sse = float(np.sum(e * e))
        sse_hist.append(sse)
        if not np.isfinite(sse):
            stopped = f"diverged at epoch {epoch}"
            break
        if Xv_s is not None:
            ev = net.forward_scaled(Xv_s, w) - Yv_s
            val = float(np.mean(ev * ev))
            val_hist.append(val)
            if val < best[0]:
                best = (val, w.copy(), epoch)
        if sse_goal is not None and sse < sse_goal:
            stopped = f"SSE {sse:.4g} < {sse_goal:g} at epoch {epoch}"
            best = (np.nan, w.copy(), epoch)
            break
        if sse_goal is None and Xv_s is not None and epoch - best[2] >= patience:
            stopped = f"validation residual not improved for {patience} epochs (best epoch {best[2]})"
            break
    final = best[1] if best[1] is not None else InverseNet.pack(W1, b1, W2, b2)
    out = net.copy(final)
    out.info.update({"method": "backprop-momentum", "alpha": alpha, "beta": beta, "seed": seed,
                     "init_range": init_range, "epochs": len(sse_hist), "best_epoch": best[2], "stopped": stopped})
    return BackpropResult(out, len(sse_hist), sse_hist, val_hist, stopped, time.perf_counter() - started)


def train_marquardt(template: InverseNet, X: np.ndarray, Y: np.ndarray, restarts: int = 5, seed: int = 0,
                    max_iterations: int = 100, init_range: float = 0.5, weight_decay: float = 0.0,
                    score: Optional[Callable[[InverseNet], Any]] = None) -> Tuple[InverseNet, Any]:
    """Batch Levenberg–Marquardt on the same net (the column nets' routine): `restarts` starts,
    the one with the lowest `score` kept (default: the lowest training SSE), optionally with
    weight decay (`nn.train.train_inverse_net`)."""
    res = train_inverse_net(np.asarray(X, float), np.asarray(Y, float).reshape(-1, 1), n_hidden=template.n_hidden,
                            input_ranges=template.input_ranges, output_ranges=template.output_ranges,
                            restarts=restarts, seed=seed, max_iterations=max_iterations, validation_fraction=0.0,
                            init_range=init_range, input_names=template.input_names,
                            input_units=template.input_units, output_names=template.output_names,
                            output_units=template.output_units, output_activation="linear",
                            weight_decay=weight_decay, score=score)
    return res.net, res


def simulate_forward(net: InverseNet, y0: Sequence[float], u: np.ndarray) -> np.ndarray:
    """Free-run (simulation) prediction of the forward model: ŷ(t) from ŷ(t−1) … ŷ(t−n_y), u(t−1) …
    u(t−n_u), started from the measured y(0) … y(m−1), m = max(n_y, n_u)."""
    ny, nu = forward_lags(net)
    m = max(ny, nu)
    u = np.asarray(u, float)
    y = np.empty(len(u))
    y[:m] = y0[:m]
    for t in range(m, len(u)):
        y[t] = net.forward([[y[t - k] for k in range(1, ny + 1)] + [u[t - k] for k in range(1, nu + 1)]])[0, 0]
    return y
