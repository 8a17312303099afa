"""NARX nets (nn.narx) and the validation statistics (nn.validation) of S3 §3.1–3.3: regressor
alignment, the back-propagation-with-momentum update by hand, both trainers on a known system,
the linear-output net's derivatives and ONNX export, and the statistics on known residuals."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.nn import OnnxPredictor, load_onnx, save_onnx
from neurocosim.nn.narx import (forward_regressors, inverse_regressors, narx_net, simulate_forward, train_backprop,
                                train_marquardt)
from neurocosim.nn.validation import (autocorrelation, confidence_limit, correlation_tests, cross_correlation,
                                      residual_statistics)


def toy_system(n=1200, seed=3):
    """y(t) = 0.5 y(t-1) + 0.2 y(t-2) + 0.6 tanh(u(t-1)) + 0.1 u(t-2): mildly nonlinear, stable."""
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.uniform(-1, 1, n // 10), 10)
    y = np.zeros(n)
    for t in range(2, n):
        y[t] = 0.5 * y[t - 1] + 0.2 * y[t - 2] + 0.6 * np.tanh(u[t - 1]) + 0.1 * u[t - 2]
    return y, u


def toy_net(n_hidden=5):
    return narx_net(("y_1", "y_2", "u_1", "u_2"), ("1",) * 4, [(-3, 3), (-3, 3), (-1, 1), (-1, 1)], "y", "1",
                    (-3, 3), n_hidden)


def test_regressors_are_aligned():
    y, u = np.arange(10.0), 100 + np.arange(10.0)
    X, T = forward_regressors(y, u)
    assert X.shape == (8, 4) and list(X[0]) == [1, 0, 101, 100] and T[0] == 2      # t = 2
    Xi, Ti = inverse_regressors(y, u)
    assert Xi.shape == (8, 4) and list(Xi[0]) == [2, 1, 0, 100] and Ti[0] == 101   # t = 1: u(1) from y(2), y(1), y(0), u(0)
    Xd, Td = inverse_regressors(y, u, horizon=3)                                    # u(t) from y(t+3), y(t), y(t-1), u(t-1)
    assert Xd.shape == (6, 4) and list(Xd[0]) == [4, 1, 0, 100] and Td[0] == 101
    assert list(Xd[-1]) == [9, 6, 5, 105] and Td[-1] == 106                         # the last t with y(t+3) = y(9)
    for bad in (0, 8):
        with pytest.raises(ValueError, match="horizon"):
            inverse_regressors(y, u, horizon=bad)


def test_backprop_update_by_hand():
    """One epoch of one sample: Eqs. 11–14 with momentum, computed by hand."""
    net = toy_net(2)
    X, T = np.array([[0.3, -0.6, 0.2, 0.5]]), np.array([0.9])
    r = train_backprop(net, X, T, alpha=0.1, beta=0.5, max_epochs=1, seed=7, init_range=0.5)
    rng = np.random.default_rng(7)
    W1, b1, W2, b2 = net.copy(rng.uniform(-0.5, 0.5, net.n_weights)).unpack()
    x = net.scale_inputs(X)[0]
    yt = net.scale_outputs(T.reshape(1, 1))[0]
    h = np.tanh(W1 @ x + b1)
    d_out = yt - (W2 @ h + b2)
    d_hid = (1 - h * h) * (W2.T @ d_out)
    expected = net.pack(W1 + 0.1 * np.outer(d_hid, x), b1 + 0.1 * d_hid, W2 + 0.1 * np.outer(d_out, h), b2 + 0.1 * d_out)
    np.testing.assert_allclose(r.net.weights, expected, rtol=0, atol=1e-15)


def test_both_trainers_identify_a_known_system():
    y, u = toy_system()
    X, T = forward_regressors(y[:800], u[:800])
    Xv, Tv = forward_regressors(y[800:], u[800:])
    lm_net, _ = train_marquardt(toy_net(), X, T, restarts=3, seed=1)
    assert np.sqrt(np.mean((lm_net.forward(Xv)[:, 0] - Tv) ** 2)) < 5e-3
    bp = train_backprop(toy_net(), X, T, alpha=0.01, beta=0.9, max_epochs=150, seed=1, validation=(Xv, Tv))
    assert bp.sse_history[-1] < 0.05 * bp.sse_history[0]                        # it learns
    assert np.sqrt(np.mean((bp.net.forward(Xv)[:, 0] - Tv) ** 2)) < 0.05
    # free-run simulation of the LM model follows the system
    sim = simulate_forward(lm_net, y[800:802], u[800:])
    assert np.max(np.abs(sim - y[800:])) < 0.05


def test_linear_output_net_derivatives_and_onnx(tmp_path):
    y, u = toy_system(400)
    X, T = forward_regressors(y, u)
    net, _ = train_marquardt(toy_net(), X, T, restarts=1, seed=2, max_iterations=20)
    J = net.input_jacobian(X[:5])
    h = 1e-6
    for i in range(4):
        Xp, Xm = X[:5].copy(), X[:5].copy()
        Xp[:, i] += h
        Xm[:, i] -= h
        np.testing.assert_allclose(J[:, 0, i], (net.forward(Xp) - net.forward(Xm))[:, 0] / (2 * h), rtol=1e-6, atol=1e-9)
    path = save_onnx(net, tmp_path / "narx.onnx", {"what": "toy"})
    back, meta = load_onnx(path)
    assert back.output_activation == "linear" and meta == {"what": "toy"}
    np.testing.assert_array_equal(back.weights, net.weights)
    np.testing.assert_allclose(OnnxPredictor(path).predict(X), net.forward(X), rtol=1e-12, atol=1e-12)
    lo, hi = net.output_bounds()[0]
    assert lo <= net.forward(X).min() and net.forward(X).max() <= hi


def test_statistics_of_white_residuals():
    rng = np.random.default_rng(0)
    N, sigma = 5000, 0.01
    eps = sigma * rng.standard_normal(N)
    u = rng.uniform(0, 1, N)
    st = residual_statistics(eps, u, lags=10)
    assert st.S == pytest.approx(st.m ** 2 + st.V, rel=1e-12)
    assert st.S == pytest.approx(sigma ** 2, rel=0.05) and abs(st.m) < 4 * sigma / np.sqrt(N)
    assert st.M == pytest.approx(np.max(np.abs(eps)))
    # ξ of residuals independent of u is S·χ²(M): about M·S, far below a correlated residual's
    assert st.xi < 3 * 10 * st.S
    assert st.accepted(mu=5 * sigma, gamma=30 / 1.0) == {"max_residual": True, "xi": True}
    tests = correlation_tests(eps, u, 20)
    assert tests["limit"] == pytest.approx(2.576 / np.sqrt(N))
    assert tests["auto_inside"] >= 0.9 and tests["cross_inside"] >= 0.9
    assert autocorrelation(eps, 5)[0] == pytest.approx(1.0)


def test_statistics_see_structure():
    """A residual that contains the past input, and one that is AR(1), are caught."""
    rng = np.random.default_rng(1)
    N = 4000
    u = rng.uniform(-1, 1, N)
    eps = 0.01 * rng.standard_normal(N)
    eps[1:] += 0.05 * u[:-1]                                    # ε(t) ∋ u(t−1)
    st = residual_statistics(eps, u, lags=10)
    assert st.xi > 100 * st.S                                   # white: ≈ 10·S; here the input part dominates
    cc = cross_correlation(eps, u, 20)
    assert abs(cc[20 + 1]) > 10 * confidence_limit(N)           # lag +1: ε(t) with u(t−1)
    ar = np.zeros(N)
    e = rng.standard_normal(N)
    for t in range(1, N):
        ar[t] = 0.8 * ar[t - 1] + e[t]
    assert autocorrelation(ar, 3)[1] == pytest.approx(0.8, abs=0.05)
    assert correlation_tests(ar, u, 20)["auto_inside"] <= 0.5     # 0.8^k stays outside for k ≤ 10
    with pytest.raises(ValueError):
        residual_statistics(eps[:5], u[:5], lags=10)


def test_weight_decay_shrinks_the_weights_and_the_score_picks_the_restart():
    """weight_decay δ minimises mean square + δ |w|² (smaller weights than the plain fit from the
    same starts); `score` keeps the restart it ranks lowest and records every score."""
    y, u = toy_system()
    X, T = forward_regressors(y, u)
    plain, _ = train_marquardt(toy_net(), X, T, seed=4, restarts=2, max_iterations=40)
    decayed, res = train_marquardt(toy_net(), X, T, seed=4, restarts=2, max_iterations=40, weight_decay=1e-3)
    assert float(np.sum(decayed.weights ** 2)) < 0.8 * float(np.sum(plain.weights ** 2))
    assert res.net.info["weight_decay"] == 1e-3
    # score: the largest weight norm wins when the score is its negative
    picked, res = train_marquardt(toy_net(), X, T, seed=4, restarts=3, max_iterations=10,
                                  score=lambda net: -float(np.sum(net.weights ** 2)))
    scores = res.extra["restart_scores"]
    assert len(scores) == 3 and res.best_restart == int(np.argmin(scores))
    assert -float(np.sum(picked.weights ** 2)) == min(scores)
    with pytest.raises(ValueError):
        train_marquardt(toy_net(), X, T, weight_decay=-1.0)
