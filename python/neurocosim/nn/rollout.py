"""Multi-step (output-error) refinement of a forward NARX net (S3 Eq. 28's regressor, or more lags).

The series-parallel fit (`narx.train_marquardt` on `narx.forward_regressors`) minimises the
one-step error: every regressor holds measured speeds. A predictive controller feeds the net its own
predictions instead (the parallel model), and a net with a small one-step error can drift far in a
few steps. This module fits the same net's weights to the errors of N-step rollouts started at many
samples of the data, predictions fed back into the regressor:

    ŷ(t0−1) = y(t0−1), ŷ(t0−2) = y(t0−2)                                 (measured start)
    ŷ(t)    = f(ŷ(t−1), ŷ(t−2), u(t−1), u(t−2); w),   t = t0 … t0+N−1
    min_w   Σ_t0 Σ_t (ŷ(t) − y(t))²                                         (scaled output units)

by the project's Levenberg–Marquardt (`nn.marquardt`), the Jacobian exact by forward sensitivity:

    ∂ŷ(t)/∂w = ∂f/∂w + ∂f/∂ŷ(t−1) · ∂ŷ(t−1)/∂w + ∂f/∂ŷ(t−2) · ∂ŷ(t−2)/∂w.

All rollouts run side by side (one batch per step), so a step costs one net evaluation on all starts.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .marquardt import marquardt
from .narx import forward_lags, forward_regressors
from .network import InverseNet


def _out_gain(net: InverseNet) -> float:
    """d(output)/d(scaled output) of a NARX net's one output: constant for the linear output scaling the
    rollout's derivatives assume (a log-scaled output's slope depends on the output)."""
    if net.output_scaling != "linear":
        raise ValueError(f"the NARX rollout needs a linearly scaled output, got output_scaling {net.output_scaling!r}")
    return 0.5 * (net.output_ranges[0, 1] - net.output_ranges[0, 0]) / net.output_scale


def warm_up(bias_gain: Optional[float], lags: Tuple[int, int] = (2, 2)) -> int:
    """The first start sample: m = max(n_y, n_u) (the regressor's longest lag), or with the bias filter 5 of
    its time constants later (its start at 0 forgotten)."""
    m = max(lags)
    return m if bias_gain is None else m + int(np.ceil(5.0 / bias_gain))


def rollout_starts(n: int, steps: int, stride: int = 1, first: int = 2) -> np.ndarray:
    """The start samples t0 = first, first + stride, … whose `steps`-step rollout lies inside n
    samples."""
    if steps < 1:
        raise ValueError(f"the rollout needs >= 1 step, got {steps}")
    if stride < 1:
        raise ValueError(f"the stride must be >= 1, got {stride}")
    last = n - steps
    if first < 2 or last < first:
        raise ValueError(f"{n} samples are too few for a {steps}-step rollout from sample {first}")
    return np.arange(first, last + 1, stride)


def filtered_bias(net: InverseNet, y: np.ndarray, u: np.ndarray, gain: float,
                  weights: Optional[np.ndarray] = None, sensitivities: bool = False
                  ) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """The predictive controller's bias along the data (NARX_Inverse's predictive mode with observer
    gain 1, fmus/controller/narx_inverse.c): d(t) = d(t−1) + gain (e(t) − d(t−1)), e(t) = y(t) −
    f(y(t−1), …, u(t−1), …) the one-step error, d = 0 before t = m (the regressor's longest lag); (d (len(y),)
    rpm, with `sensitivities` ∂d/∂w (len(y), n_weights))."""
    from scipy.signal import lfilter

    y, u = np.asarray(y, float), np.asarray(u, float)
    if not 0.0 < gain <= 1.0:
        raise ValueError(f"the bias filter's gain must lie in (0, 1], got {gain}")
    w = net.weights if weights is None else np.asarray(weights, float)
    lags = forward_lags(net)
    m = max(lags)
    Xs = net.scale_inputs(forward_regressors(y, u, lags)[0])
    e = np.zeros(len(y))
    e[m:] = y[m:] - net.unscale_outputs(net.forward_scaled(Xs, w))[:, 0]
    d = lfilter([gain], [1.0, gain - 1.0], e)
    if not sensitivities:
        return d, None
    out_gain = _out_gain(net)
    de = np.zeros((len(y), net.n_weights))
    de[m:] = -net.weight_jacobian(Xs, w) * out_gain
    return d, lfilter([gain], [1.0, gain - 1.0], de, axis=0)


def rollout(net: InverseNet, y: np.ndarray, u: np.ndarray, starts: np.ndarray, steps: int,
            weights: Optional[np.ndarray] = None, sensitivities: bool = False,
            bias_gain: Optional[float] = None) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """Parallel-model predictions (len(starts), steps) of y(t0) … y(t0+steps−1) (engineering units)
    from the measured y(t0−1) … y(t0−n_y) and the recorded u; with `sensitivities`, also
    ∂ŷ/∂w (len(starts), steps, n_weights) in the same units. `bias_gain`: the predictive
    controller's predictor instead, the filtered one-step error d(t0−1) (`filtered_bias`) added
    inside the recursion, ŷ(t) = f(…) + d(t0−1)."""
    y, u = np.asarray(y, float), np.asarray(u, float)
    w = net.weights if weights is None else np.asarray(weights, float)
    t0 = np.asarray(starts, int)
    S, k = t0.size, net.n_weights
    ny, nu = forward_lags(net)
    if S and t0.min() < max(ny, nu):
        raise ValueError(f"a rollout starts at sample >= {max(ny, nu)} (the regressor's longest lag), got {t0.min()}")
    bias, bias_sens = np.zeros(S), np.zeros((S, k)) if sensitivities else None
    if bias_gain is not None:
        d, dd = filtered_bias(net, y, u, bias_gain, w, sensitivities)
        bias = d[t0 - 1]
        bias_sens = dd[t0 - 1] if sensitivities else None
    lo, hi = net.input_ranges[:, 0], net.input_ranges[:, 1]
    in_gain = 2.0 / (hi - lo)                                             # ds_in / dv_in
    out_gain = _out_gain(net)
    W1, _, W2, _ = net.unpack(w)
    past = [y[t0 - i].copy() for i in range(1, ny + 1)]                  # ŷ(t−1) … ŷ(t−n_y)
    dpast = [np.zeros((S, k)) for _ in range(ny)] if sensitivities else None   # their ∂/∂w
    Y = np.empty((S, steps))
    G = np.empty((S, steps, k)) if sensitivities else None
    for j in range(steps):
        t = t0 + j
        Xs = net.scale_inputs(np.column_stack(past + [u[t - i] for i in range(1, nu + 1)]))
        H, out = net._layers(Xs, w)
        yn = net.unscale_outputs(out)[:, 0] + bias
        if sensitivities:
            direct = net.weight_jacobian(Xs, w) * out_gain                # (S, k)
            slope = net._output_slope(out)[:, 0]
            # ∂f/∂(ŷ(t−1) … ŷ(t−n_y)) in engineering units, the tanh layer's chain rule
            dx = ((1.0 - H * H) * W2[0]) @ W1[:, :ny] * (slope * out_gain)[:, None] * in_gain[:ny]
            gn = direct + bias_sens + sum(dx[:, i:i + 1] * dpast[i] for i in range(ny))
            dpast = [gn] + dpast[:-1]
            G[:, j] = gn
        Y[:, j] = yn
        past = [yn] + past[:-1]
    return Y, G


def multistep_errors(net: InverseNet, y: np.ndarray, u: np.ndarray, steps: int, stride: int = 1,
                     bias_gain: Optional[float] = None, first: Optional[int] = None) -> Dict[str, float]:
    """rpm: the rms error over all `steps` steps of the rollouts from every start (`rms`), the rms
    and the largest error of the last step (`last_rms`, `last_max`), and the rms error of the first
    step (`bias_gain`: of the predictive controller's predictor, `rollout`), from the sample `first` on
    (default: `warm_up`; e.g. the validation part of a series whose training part warms the bias up)."""
    starts = rollout_starts(len(y), steps, stride, warm_up(bias_gain, forward_lags(net)) if first is None else first)
    Y, _ = rollout(net, y, u, starts, steps, bias_gain=bias_gain)
    e = Y - np.asarray(y, float)[starts[:, None] + np.arange(steps)]
    return {"steps": int(steps), "rms": float(np.sqrt(np.mean(e ** 2))),
            "last_rms": float(np.sqrt(np.mean(e[:, -1] ** 2))), "last_max": float(np.abs(e[:, -1]).max()),
            "one_step_rms": float(np.sqrt(np.mean(e[:, 0] ** 2)))}


@dataclass
class RefineResult:
    net: InverseNet
    steps: int
    objective: str
    iterations: int
    status: int
    message: str
    seconds: float
    phi_history: List[float] = field(default_factory=list)     # Σ scaled squared rollout errors per base point


# The objectives of the refinement: which predictors' rollout errors are summed. "simulation": the
# parallel model alone (output error); "predictor": the predictive controller's predictor (the
# filtered one-step error as a bias inside the recursion); "both": the sum of the two. The
# predictor's bias takes out any static error of the net, so on its own it leaves the net's static
# gain free (a net that only its bias keeps on the data); the simulation errors anchor it.
OBJECTIVES = ("simulation", "predictor", "both")


def _predictors(objective: str, bias_gain: Optional[float]) -> Tuple[Optional[float], ...]:
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if objective != "simulation" and bias_gain is None:
        raise ValueError(f"the objective {objective!r} needs the bias filter's gain")
    return {"simulation": (None,), "predictor": (bias_gain,), "both": (None, bias_gain)}[objective]


def refine_multistep(net: InverseNet, y: np.ndarray, u: np.ndarray, steps: int, stride: int = 1,
                     max_iterations: int = 50, objective: str = "simulation", bias_gain: Optional[float] = None,
                     callback: Optional[Callable[[int, np.ndarray, float], Optional[bool]]] = None
                     ) -> RefineResult:
    """The net's weights refitted (from its own, e.g. the one-step LM fit's) to the squared errors of
    `steps`-step rollouts from every `stride`-th sample of (y, u) (`objective`, of `OBJECTIVES`; the
    predictor's with the bias filter of `bias_gain`), by `nn.marquardt` with the exact
    forward-sensitivity Jacobian (the bias's dependence on the weights included); a new net (the
    input one is left as it is). Every objective uses the same starts (after the bias's warm-up)."""
    started = time.perf_counter()
    y, u = np.asarray(y, float), np.asarray(u, float)
    if y.shape != u.shape or y.ndim != 1:
        raise ValueError(f"y and u must be 1-D of one length, got {y.shape} and {u.shape}")
    if net.n_out != 1:
        raise ValueError(f"a NARX forward net (1 output) is needed, got {net.n_in}-{net.n_hidden}-{net.n_out}")
    lags = forward_lags(net)
    predictors = _predictors(objective, bias_gain)
    starts = rollout_starts(len(y), steps, stride, max(warm_up(g, lags) for g in predictors))
    target = net.scale_outputs(y[starts[:, None] + np.arange(steps)].reshape(-1, 1)).reshape(-1)
    target = np.tile(target, len(predictors))
    out_gain = _out_gain(net)

    def fun(w: np.ndarray) -> np.ndarray:
        Y = np.concatenate([rollout(net, y, u, starts, steps, w, bias_gain=g)[0].reshape(-1) for g in predictors])
        return net.scale_outputs(Y.reshape(-1, 1)).reshape(-1)

    def jac(w: np.ndarray) -> np.ndarray:
        return np.vstack([rollout(net, y, u, starts, steps, w, sensitivities=True, bias_gain=g)[1]
                          .reshape(-1, net.n_weights) for g in predictors]) / out_gain

    res = marquardt(fun, net.weights.copy(), y=target, jac=jac, max_iterations=max_iterations,
                    callback=callback)
    out = net.copy(res.x)
    out.info.update({"refinement": f"{steps}-step rollout errors ({objective}), LM", "rollout_steps": int(steps),
                     "rollout_objective": objective, "rollout_stride": int(stride),
                     "refine_iterations": int(res.iterations),
                     **({} if bias_gain is None or objective == "simulation" else {"bias_gain": float(bias_gain)})})
    return RefineResult(out, int(steps), objective, int(res.iterations), int(res.status), str(res.message),
                        time.perf_counter() - started, list(res.phi_history))


def select_refined(net: InverseNet, y: np.ndarray, u: np.ndarray, n_train: int,
                   candidates: Sequence[Tuple[str, int]], horizon: int, bias_gain: Optional[float] = None,
                   stride: int = 1, max_iterations: int = 50, echo: Callable[[str], None] = print,
                   validation_stride: int = 1
                   ) -> Tuple[str, Dict[str, InverseNet], Dict[str, dict], Dict[str, RefineResult]]:
    """The one-step net and its refinements for every (objective, rollout length) of `candidates`,
    refined on the first n_train samples of (y, u) and scored on the rest by the rms error of
    `horizon`-step rollouts of the predictor the net is for (with `bias_gain`: the predictive
    controller's, its bias warmed up on the training part; else the parallel model); rollouts start at
    every `stride`-th training and every `validation_stride`-th validation sample. (the label of
    the best, {label: net}, {label: {"predictor": errors, "simulation": errors}}, {label: RefineResult});
    labels "one-step" and "<objective> <N>"."""
    y, u = np.asarray(y, float), np.asarray(u, float)
    if not 0 < n_train < len(y) - horizon:
        raise ValueError(f"n_train {n_train} leaves no validation rollout of {horizon} steps in {len(y)} samples")

    def score(candidate: InverseNet) -> Dict[str, dict]:
        out = {"simulation": multistep_errors(candidate, y, u, horizon, validation_stride, None, n_train)}
        if bias_gain is not None:
            out["predictor"] = multistep_errors(candidate, y, u, horizon, validation_stride, bias_gain, n_train)
        return out

    key = "simulation" if bias_gain is None else "predictor"
    nets: Dict[str, InverseNet] = {"one-step": net}
    scores: Dict[str, Dict[str, dict]] = {"one-step": score(net)}
    fits: Dict[str, RefineResult] = {}
    for objective, n in candidates:
        label = f"{objective} {n}"
        fits[label] = refine_multistep(net, y[:n_train], u[:n_train], n, stride, max_iterations, objective, bias_gain)
        nets[label], scores[label] = fits[label].net, score(fits[label].net)
        echo(f"  forward refinement, {label}-step rollouts: {fits[label].iterations} iterations, "
             f"{fits[label].seconds:.1f} s, validation {horizon}-step rms {scores[label][key]['rms']:.2f} rpm "
             f"(one-step net {scores['one-step'][key]['rms']:.2f} rpm)")
    best = min(nets, key=lambda label: scores[label][key]["rms"])
    return best, nets, scores, fits
