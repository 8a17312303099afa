"""The forward net's multi-step refinement (nn.rollout): exact rollout sensitivities, and on a small
seeded record of a noisy second-order plant, that refitting the one-step LM net to its rollout errors
lowers its multi-step error on held-out data (the parallel model's, and the predictive controller's
predictor's with its filtered bias), and that the selection keeps the best on validation."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.nn.narx import (FORWARD_INPUTS, check_lags, forward_inputs, forward_lags, forward_regressors, narx_net,
                                simulate_forward, train_marquardt)
from neurocosim.nn.rollout import (filtered_bias, multistep_errors, refine_multistep, rollout, rollout_starts,
                                   select_refined)

GAIN = float(-np.expm1(-0.025 / 0.2))        # the predictive mode's bias filter at 25 ms (MPC_FILTER 0.2 s)


def plant_record(n: int = 1200, seed: int = 5, noise: float = 4.5):
    """A speed-like plant (rpm, V): double pole 0.9, static map 150 u − 4 u² rpm, random held levels
    (20–60 samples) in 1–9 V, white measurement noise; (u, measured y)."""
    rng = np.random.default_rng(seed)
    u = np.empty(n)
    k = 0
    while k < n:
        hold = int(rng.integers(20, 61))
        u[k:k + hold] = rng.uniform(1.0, 9.0)
        k += hold
    y = np.zeros(n)
    y[:2] = 150 * u[0] - 4 * u[0] ** 2
    for t in range(2, n):
        y[t] = 1.8 * y[t - 1] - 0.81 * y[t - 2] + 0.01 * (150 * u[t - 1] - 4 * u[t - 1] ** 2)
    return u, y + noise * rng.standard_normal(n)


def one_step_net(u: np.ndarray, y: np.ndarray, n_train: int, lags=(2, 2), iterations: int = 60):
    ny, nu = lags
    template = narx_net(forward_inputs(lags), ("rpm",) * ny + ("V",) * nu, [(0.0, 1500.0)] * ny + [(0.0, 10.0)] * nu,
                        "speed", "rpm", (0.0, 1500.0), 5)
    X, T = forward_regressors(y[:n_train], u[:n_train], lags)
    return train_marquardt(template, X, T, restarts=2, seed=3, max_iterations=iterations)[0]


@pytest.fixture(scope="module")
def record():
    u, y = plant_record()
    return u, y, one_step_net(u, y, 600)


@pytest.fixture(scope="module")
def record_lags():
    """The same record with a forward net of more lags than S3 Eq. 28's: 4 of the speed, 3 of the command."""
    u, y = plant_record()
    return u, y, one_step_net(u, y, 600, (4, 3), 20)


def test_regressors_with_more_lags():
    y, u = np.arange(10.0), 10.0 * np.arange(10.0)
    X, T = forward_regressors(y, u, (3, 2))
    np.testing.assert_array_equal(X[0], [2.0, 1.0, 0.0, 20.0, 10.0])        # y(t-1..t-3), u(t-1..t-2) at t = 3
    np.testing.assert_array_equal(T, y[3:])
    X2, T2 = forward_regressors(y, u)
    np.testing.assert_array_equal(X2, forward_regressors(y, u, (2, 2))[0])
    np.testing.assert_array_equal(X2[0], [1.0, 0.0, 10.0, 0.0])             # S3 Eq. 28's
    assert forward_inputs((3, 2)) == ("y_1", "y_2", "y_3", "u_1", "u_2") and forward_inputs() == FORWARD_INPUTS
    for bad in ((1, 2), (2, 1), (2.5, 2)):
        with pytest.raises(ValueError, match="lags"):
            check_lags(bad)


def test_forward_lags_read_from_the_input_names(record, record_lags):
    assert forward_lags(record[2]) == (2, 2) and forward_lags(record_lags[2]) == (4, 3)
    inverse_like = narx_net(("r_next", "y", "y_1", "u_1"), ("rpm",) * 3 + ("V",), [(0.0, 1500.0)] * 3 + [(0.0, 10.0)],
                            "u", "V", (0.0, 10.0), 3)
    with pytest.raises(ValueError, match="forward NARX"):
        forward_lags(inverse_like)


@pytest.mark.parametrize("fixture", ["record", "record_lags"])
@pytest.mark.parametrize("gain", [None, GAIN])
def test_rollout_sensitivities_are_exact(request, fixture, gain):
    u, y, net = request.getfixturevalue(fixture)
    m = max(forward_lags(net))
    starts = np.array([60, 200, 555])
    Y, G = rollout(net, y, u, starts, 12, sensitivities=True, bias_gain=gain)
    w, h = net.weights.copy(), 1e-6
    fd = np.empty_like(G)
    for i in range(w.size):
        up, dn = w.copy(), w.copy()
        up[i] += h
        dn[i] -= h
        fd[:, :, i] = (rollout(net, y, u, starts, 12, up, bias_gain=gain)[0]
                       - rollout(net, y, u, starts, 12, dn, bias_gain=gain)[0]) / (2 * h)
    assert np.abs(fd - G).max() <= 1e-5 * np.abs(G).max()
    # the first step of the parallel model is the net's one-step prediction from the measured speeds
    if gain is None:
        X, _ = forward_regressors(y, u, forward_lags(net))
        np.testing.assert_allclose(Y[:, 0], net.forward(X[starts - m])[:, 0], rtol=1e-12)
        # and the whole parallel model is simulate_forward's free run from the measured start
        free = simulate_forward(net, y[starts[0] - m:starts[0]], u[starts[0] - m:starts[0] + 12])
        np.testing.assert_allclose(Y[0], free[m:], rtol=1e-12)


@pytest.mark.parametrize("fixture", ["record", "record_lags"])
def test_filtered_bias_is_the_controllers_filter(request, fixture):
    u, y, net = request.getfixturevalue(fixture)
    lags = forward_lags(net)
    m = max(lags)
    d, _ = filtered_bias(net, y, u, GAIN)
    X, T = forward_regressors(y, u, lags)
    e = T - net.forward(X)[:, 0]
    ref, acc = np.zeros(len(y)), 0.0
    for t in range(m, len(y)):
        acc += GAIN * (e[t - m] - acc)              # d_hat += (1 - exp(-h / tau)) (innovation), narx_inverse.c
        ref[t] = acc
    np.testing.assert_allclose(d, ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("objective, gain, key", [("simulation", None, None), ("both", GAIN, GAIN)])
def test_refinement_lowers_the_multistep_error_on_held_out_data(record, objective, gain, key):
    u, y, net = record
    before = multistep_errors(net, y, u, 20, bias_gain=key, first=600)
    res = refine_multistep(net, y[:600], u[:600], 10, stride=2, max_iterations=30, objective=objective,
                           bias_gain=gain)
    after = multistep_errors(res.net, y, u, 20, bias_gain=key, first=600)
    assert res.iterations > 0 and res.phi_history[-1] < res.phi_history[0]
    # the one-step fit on noisy regressors is biased: refitted on rollouts, its 20-step error drops
    assert after["rms"] < 0.8 * before["rms"], (before, after)
    assert not np.array_equal(res.net.weights, net.weights)
    assert res.net.info["rollout_objective"] == objective
    again = refine_multistep(net, y[:600], u[:600], 10, stride=2, max_iterations=30, objective=objective,
                             bias_gain=gain)
    np.testing.assert_array_equal(again.net.weights, res.net.weights)        # deterministic


def test_selection_keeps_the_best_on_validation(record):
    u, y, net = record
    best, nets, scores, fits = select_refined(net, y, u, 600, [("simulation", 10), ("both", 10)], 20, GAIN,
                                              stride=2, max_iterations=20, echo=lambda s: None)
    assert set(nets) == {"one-step", "simulation 10", "both 10"} and set(fits) == {"simulation 10", "both 10"}
    assert best == min(scores, key=lambda k: scores[k]["predictor"]["rms"])
    assert best != "one-step"
    assert nets["one-step"] is net


def test_bad_input_is_refused(record):
    u, y, net = record
    with pytest.raises(ValueError, match="too few"):
        rollout_starts(10, 20)
    with pytest.raises(ValueError, match="objective"):
        refine_multistep(net, y, u, 10, objective="one-step")
    with pytest.raises(ValueError, match="bias filter"):
        refine_multistep(net, y, u, 10, objective="both")
    with pytest.raises(ValueError, match="one length"):
        refine_multistep(net, y, u[:-1], 10)
