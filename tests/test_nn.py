"""Tests of the inverse network, its training and its ONNX export (S1 §2.2, §2.6.4–2.7, §3.3)."""
from __future__ import annotations

import itertools
import json

import numpy as np
import onnx
import pytest

from neurocosim.nn import (InverseNet, OnnxPredictor, hidden_size_study, load_onnx, nrmse, save_onnx,
                           to_onnx, train_inverse_net, weight_count, weight_labels)

# Lab-column levels of S1 §3.3 (3^4 = 81 training points)
LEVELS = [[0.164, 0.376, 0.588], [0.2, 0.3, 0.4], [0.85, 0.90, 0.95], [0.02, 0.045, 0.07]]
LO = np.array([lv[0] for lv in LEVELS])
HI = np.array([lv[-1] for lv in LEVELS])


def synthetic_inverse(X: np.ndarray) -> np.ndarray:
    """A smooth nonlinear stand-in for the steady-state inverse map (L, V roughly ∝ F)."""
    F = X[:, 0]
    s = 2 * (X - LO) / (HI - LO) - 1
    L = F * (2.0 + 0.6 * s[:, 1] + 0.8 * np.tanh(0.9 * s[:, 2]) - 0.3 * s[:, 3] + 0.15 * s[:, 2] * s[:, 3])
    V = L + F * (1.0 + 0.5 * s[:, 1] + 0.2 * np.exp(-0.5 * s[:, 3]))
    return np.column_stack([L, V])


@pytest.fixture(scope="module")
def design():
    X = np.array(list(itertools.product(*LEVELS)))
    Xt = LO + (HI - LO) * np.random.default_rng(1).uniform(size=(100, 4))
    return X, synthetic_inverse(X), Xt, synthetic_inverse(Xt)


@pytest.fixture(scope="module")
def trained(design):
    X, Y, _, _ = design
    return train_inverse_net(X, Y, validation_fraction=0.0, seed=0)


def random_net(seed: int = 3, n_in: int = 4, n_hidden: int = 5, n_out: int = 2, scale: float = 1.0) -> InverseNet:
    rng = np.random.default_rng(seed)
    return InverseNet.create(n_in, n_hidden, n_out,
                             input_ranges=np.column_stack([LO, HI]) if n_in == 4 else [[0, 1]] * n_in,
                             output_ranges=[[0.05, 2.0], [0.15, 3.0]] if n_out == 2 else [[0, 1]] * n_out,
                             weights=rng.normal(0, scale, weight_count(n_in, n_hidden, n_out)))


# ---------------------------------------------------------------- architecture, numbering
def test_weight_count():
    assert weight_count(4, 5, 2) == 37
    assert weight_count(2, 3, 1) == 13
    assert random_net().n_weights == 37


def test_weight_numbering_2_3_1():
    labels = weight_labels(2, 3, 1)
    assert labels[0] == "bias->h1" and labels[1] == "x1->h1" and labels[2] == "x2->h1"   # w1, w2, w3
    assert labels[9] == "bias->o1"                                                      # w10
    assert labels[10:13] == ["h1->o1", "h2->o1", "h3->o1"]                              # w11–w13
    # the numbering is what forward() uses: set one weight at a time and check its effect
    net = InverseNet.create(2, 3, 1, [[-1, 1], [-1, 1]], [[-1, 1]])
    w = np.zeros(13)
    w[9] = 0.3                                          # w10: bias -> o1 only
    assert net.forward_scaled([[0.7, -0.2]], w)[0, 0] == pytest.approx(np.tanh(0.3))
    w = np.zeros(13)
    w[1], w[10] = 0.5, 1.0                              # w2 = x1->h1, w11 = h1->o1
    assert net.forward_scaled([[0.7, -0.2]], w)[0, 0] == pytest.approx(np.tanh(np.tanh(0.35)))
    W1, b1, W2, b2 = net.unpack(np.arange(1, 14, dtype=float))
    assert b1.tolist() == [1, 4, 7] and W1[0].tolist() == [2, 3] and b2.tolist() == [10]
    assert W2.tolist() == [[11, 12, 13]]
    assert InverseNet.pack(W1, b1, W2, b2).tolist() == list(range(1, 14))


def test_forward_matches_explicit_formula():
    net = random_net()
    X = LO + (HI - LO) * np.random.default_rng(0).uniform(size=(7, 4))
    W1, b1, W2, b2 = net.unpack()
    s = 2 * (X - LO) / (HI - LO) - 1
    ys = np.tanh(np.tanh(s @ W1.T + b1) @ W2.T + b2)
    lo, hi = net.output_ranges.T
    assert net.forward(X) == pytest.approx(lo + (ys + 1) / 2 * (hi - lo), rel=1e-14)
    assert net.scale_outputs(net.forward(X)) == pytest.approx(ys, abs=1e-13)


def test_weight_jacobian_matches_finite_differences():
    net = random_net(scale=0.7)
    Xs = np.random.default_rng(5).uniform(-1.3, 1.3, size=(9, 4))
    J = net.weight_jacobian(Xs)
    assert J.shape == (18, 37)
    h = 1e-6
    Jfd = np.empty_like(J)
    for k in range(37):
        wp, wm = net.weights.copy(), net.weights.copy()
        wp[k] += h
        wm[k] -= h
        Jfd[:, k] = (net.forward_scaled(Xs, wp) - net.forward_scaled(Xs, wm)).reshape(-1) / (2 * h)
    assert np.max(np.abs(J - Jfd)) < 1e-8


def test_input_jacobian_matches_finite_differences():
    net = random_net(scale=0.7)
    X = LO + (HI - LO) * np.random.default_rng(6).uniform(-0.2, 1.2, size=(6, 4))
    G = net.input_jacobian(X)
    assert G.shape == (6, 2, 4)
    for i in range(4):
        h = 1e-6 * (HI[i] - LO[i])
        Xp, Xm = X.copy(), X.copy()
        Xp[:, i] += h
        Xm[:, i] -= h
        fd = (net.forward(Xp) - net.forward(Xm)) / (2 * h)
        assert G[:, :, i] == pytest.approx(fd, rel=1e-6, abs=1e-9)


def test_bounded_output_for_wild_inputs_no_clipping():
    net = random_net(scale=3.0)
    rng = np.random.default_rng(7)
    wild = LO + (HI - LO) * rng.uniform(-50, 50, size=(500, 4))
    wild[:10, 3] = -0.5                                # a negative x_B,SS as in [S1 Fig. 6.1d]
    Y = net.forward(wild)
    lo, hi = net.output_ranges.T
    assert np.all(Y >= lo) and np.all(Y <= hi)
    # no clipping of inputs: moving an input beyond its range still changes the output
    x = np.array([[0.376, 0.3, 0.90, 0.07]])
    beyond = x.copy()
    beyond[0, 3] = 0.2
    assert not np.allclose(net.forward(x), net.forward(beyond))
    assert net.scale_inputs(beyond)[0, 3] > 1.0


def test_output_scale_variant():
    net = random_net()
    net09 = InverseNet.from_dict({**net.to_dict(), "output_scale": 0.9})
    Y = np.array([[0.05, 0.15], [2.0, 3.0]])
    assert net09.scale_outputs(Y) == pytest.approx(np.array([[-0.9, -0.9], [0.9, 0.9]]))
    assert net09.unscale_outputs(net09.scale_outputs(Y)) == pytest.approx(Y)


def log_net(seed: int = 3, scale: float = 1.0) -> InverseNet:
    return InverseNet.from_dict({**random_net(seed, scale=scale).to_dict(), "output_scaling": "log"})


def test_log_output_scaling_scales_the_logarithm():
    """output_scaling "log" (GMC_ETA's lab net B): s = 2 (ln v - ln min) / (ln max - ln min) - 1, the
    output exp of the unscaled value, inside the range for any input; the geometric mean maps to 0."""
    net = log_net()
    Y = np.array([[0.05, 0.15], [2.0, 3.0], [np.sqrt(0.05 * 2.0), np.sqrt(0.15 * 3.0)]])
    assert net.scale_outputs(Y) == pytest.approx(np.array([[-1, -1], [1, 1], [0, 0]]), abs=1e-14)
    assert net.unscale_outputs(net.scale_outputs(Y)) == pytest.approx(Y, rel=1e-14)
    wild = LO + (HI - LO) * np.random.default_rng(7).uniform(-50, 50, size=(300, 4))
    out = net.forward(wild)
    assert np.all(out >= 0.05) and np.all(out <= 3.0)
    np.testing.assert_allclose(net.output_bounds(), net.output_ranges, rtol=1e-14)
    # the same weights scaled linearly give another output: the scaling is not a label
    assert not np.allclose(random_net().forward(wild[:5]), out[:5])
    with pytest.raises(ValueError, match="positive output ranges"):
        InverseNet.from_dict({**net.to_dict(), "output_ranges": [[0.0, 2.0], [0.15, 3.0]]})
    with pytest.raises(ValueError, match="output_scaling"):
        InverseNet.from_dict({**net.to_dict(), "output_scaling": "sqrt"})


def test_log_output_input_jacobian_matches_finite_differences():
    net = log_net(scale=0.7)
    X = LO + (HI - LO) * np.random.default_rng(6).uniform(-0.2, 1.2, size=(6, 4))
    G = net.input_jacobian(X)
    for i in range(4):
        h = 1e-6 * (HI[i] - LO[i])
        Xp, Xm = X.copy(), X.copy()
        Xp[:, i] += h
        Xm[:, i] -= h
        assert G[:, :, i] == pytest.approx((net.forward(Xp) - net.forward(Xm)) / (2 * h), rel=1e-6, abs=1e-9)


def test_log_output_net_trains_and_round_trips_through_onnx(tmp_path, design):
    """Trained in the logarithm (train_inverse_net output_scaling), exported with an Exp node; onnxruntime
    and load_onnx give the net back; a log-scaled net is no member of a mean_net."""
    from neurocosim.nn.network import mean_net

    X, Y, Xt, Yt = design
    res = train_inverse_net(X, Y, validation_fraction=0.0, seed=0, output_scaling="log")
    assert res.net.output_scaling == "log"
    assert nrmse(res.net.forward(Xt), Yt)[1] < 0.2      # measured 0.146 (linear 0.072: this map is near-linear in F)
    path = save_onnx(res.net, tmp_path / "log.onnx", {"column": "test"})
    model = onnx.load_model(str(path))
    assert "Exp" in [n.op_type for n in model.graph.node]
    outside = LO + (HI - LO) * np.random.default_rng(11).uniform(-3.0, 4.0, size=(50, 4))
    for pts in (Xt, outside):
        np.testing.assert_allclose(OnnxPredictor(path).predict(pts), res.net.forward(pts), rtol=1e-12)
    back, meta = load_onnx(path)
    assert back.output_scaling == "log" and meta == {"column": "test"}
    np.testing.assert_array_equal(back.forward(outside), res.net.forward(outside))
    with pytest.raises(ValueError, match="reserved"):
        to_onnx(res.net, {"output_scaling": "linear"})
    linear = InverseNet.from_dict({**res.net.to_dict(), "output_activation": "linear"})
    with pytest.raises(ValueError, match="log-scaled"):
        mean_net([linear, linear])


def test_log_output_scaling_refuses_outputs_that_are_not_positive(design):
    """A log-scaled net trained on an output <= 0 (inside positive explicit ranges) is a clear error,
    not a fit to NaN targets."""
    X, Y, _, _ = design
    Y = Y.copy()
    Y[3, 1] = 0.0
    ranges = [[0.01, 10.0], [0.01, 10.0]]
    with pytest.raises(ValueError, match="positive training outputs: 1 of"):
        train_inverse_net(X, Y, output_ranges=ranges, validation_fraction=0.0, output_scaling="log", restarts=1)
    train_inverse_net(X, Y, output_ranges=ranges, validation_fraction=0.0, restarts=1, max_iterations=2)


def test_dict_round_trip_json():
    net = random_net()
    back = InverseNet.from_dict(json.loads(json.dumps(net.to_dict())))
    assert np.array_equal(back.weights, net.weights)
    assert np.array_equal(back.input_ranges, net.input_ranges)
    assert back.input_names == ("F", "z", "xD", "xB") and back.output_units == ("lbmol/h", "lbmol/h")
    assert net.input_units == ("lbmol/h", "1", "1", "1")


def test_mean_net_is_the_members_mean_as_one_net(tmp_path):
    """nn.network.mean_net (the motor's forward ensemble): the hidden layers side by side give exactly the
    mean of the members' outputs, and so do the ONNX export and onnxruntime; members of another form are refused."""
    from neurocosim.nn.network import mean_net

    members = [InverseNet.from_dict({**random_net(seed, n_hidden=h).to_dict(), "output_activation": "linear"})
               for seed, h in ((3, 5), (4, 5), (5, 3))]
    mean = mean_net(members)
    assert mean.n_hidden == 13 and mean.input_names == members[0].input_names
    X = LO + (HI - LO) * np.random.default_rng(2).uniform(-0.5, 1.5, size=(50, 4))     # inside and outside
    expected = np.mean([m.forward(X) for m in members], axis=0)
    np.testing.assert_allclose(mean.forward(X), expected, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(mean.input_jacobian(X), np.mean([m.input_jacobian(X) for m in members], axis=0),
                               rtol=1e-12, atol=1e-12)
    path = save_onnx(mean, tmp_path / "mean.onnx")
    np.testing.assert_allclose(OnnxPredictor(path).predict(X), expected, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="tanh output"):
        mean_net([random_net(3), random_net(4)])
    shifted = InverseNet.from_dict({**members[1].to_dict(), "input_ranges": (np.column_stack([LO, HI]) * 2).tolist()})
    with pytest.raises(ValueError, match="ranges"):
        mean_net([members[0], shifted])
    with pytest.raises(ValueError, match="at least one"):
        mean_net([])


# ---------------------------------------------------------------- training
def test_nrmse_definition():
    Y = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0]])
    Yh = Y + np.array([[0.1, 0.0], [-0.1, 0.0], [0.0, 2.0]])
    per, mean = nrmse(Yh, Y)
    assert per == pytest.approx([np.sqrt(0.02 / 2.0), np.sqrt(4.0 / 200.0)])
    assert mean == pytest.approx(per.mean())


def test_training_reaches_test_accuracy(design, trained):
    X, Y, Xt, Yt = design
    r = trained
    assert r.net.n_weights == 37 and r.train_index.size == 81 and r.validation_index.size == 0
    assert len(r.restarts) == 5 and r.sse == min(s.sse for s in r.restarts)
    assert r.nrmse_train < 0.06
    per, mean = nrmse(r.net.forward(Xt), Yt)
    assert mean < 0.12 and np.all(per < 0.15)
    assert r.iterations <= 100 and r.nfev > r.iterations
    # default ranges = the column min/max of the factorial design (Table 3.1 ranges)
    assert np.array_equal(r.net.input_ranges, np.column_stack([LO, HI]))
    assert np.array_equal(r.net.output_ranges, np.column_stack([Y.min(0), Y.max(0)]))


def test_training_is_deterministic(design, trained):
    X, Y, _, _ = design
    again = train_inverse_net(X, Y, validation_fraction=0.0, seed=0)
    assert np.array_equal(again.net.weights, trained.net.weights)
    assert again.sse == trained.sse
    other = train_inverse_net(X, Y, validation_fraction=0.0, seed=1, restarts=1)
    assert not np.array_equal(other.net.weights, trained.net.weights)


def test_marquardt_and_scipy_lm_comparable(design, trained):
    X, Y, _, _ = design
    sp = train_inverse_net(X, Y, validation_fraction=0.0, seed=0, method="scipy-lm")
    assert sp.method == "scipy-lm"
    # same starts, different LM variants: local minima of similar quality
    assert 0.33 < trained.sse / sp.sse < 3.0


def test_validation_logged_without_early_stopping(design):
    X, Y, _, _ = design
    r = train_inverse_net(X, Y, restarts=2, validation_fraction=0.1, max_iterations=20)
    assert r.validation_index.size == 8 and r.train_index.size == 73
    assert not set(r.validation_index) & set(r.train_index)
    assert len(r.validation_history) == r.iterations + 1            # start + every iteration
    assert r.nrmse_validation == pytest.approx(r.validation_history[-1], rel=1e-12)


def test_early_stopping_returns_best_validation_weights(design):
    X, Y, _, _ = design
    r = train_inverse_net(X, Y, validation_fraction=0.1, early_stopping=True, patience=5)
    assert r.early_stopping and r.best_iteration is not None
    h = r.validation_history
    assert r.nrmse_validation == pytest.approx(min(h), rel=1e-12)
    assert h[r.best_iteration] == min(h)
    if r.iterations < 100:                                          # stopped early: patience spent
        assert r.iterations == r.best_iteration + 5
    # the kept weights are the best-validation ones, recomputed independently
    va = r.validation_index
    assert nrmse(r.net.forward(X[va]), Y[va])[1] == pytest.approx(min(h), rel=1e-12)
    assert r.nrmse_validation == min(s.nrmse_validation for s in r.restarts)


def test_hidden_size_study_rows(design):
    X, Y, Xt, Yt = design
    rows = hidden_size_study(X, Y, Xt, Yt, sizes=(3, 5), restarts=1, max_iterations=15, validation_fraction=0.0)
    assert [r["n_hidden"] for r in rows] == [3, 5]
    assert [r["weights"] for r in rows] == [23, 37]
    for r in rows:
        assert {"nrmse_train", "nrmse_test", "nrmse_test_L", "nrmse_test_V", "iterations", "seconds"} <= set(r)
        assert r["nrmse_test"] == pytest.approx((r["nrmse_test_L"] + r["nrmse_test_V"]) / 2)


# ---------------------------------------------------------------- ONNX
META = {"data_sha256": "0123abcd" * 8, "nrmse_test": 0.0421, "column": "lab",
        "levels": {"F": [0.164, 0.376, 0.588]}}


@pytest.fixture(scope="module")
def onnx_file(tmp_path_factory, trained):
    path = tmp_path_factory.mktemp("onnx") / "inverse_lab.onnx"
    save_onnx(trained.net, path, META)
    return path


def test_onnx_model_structure(trained):
    model = to_onnx(trained.net, META)
    onnx.checker.check_model(model, full_check=True)
    assert max(o.version for o in model.opset_import if o.domain in ("", "ai.onnx")) >= 13
    g = model.graph
    assert [i.name for i in g.input] == ["F", "z", "xD", "xB"]
    assert [o.name for o in g.output] == ["L", "V"]
    for vi in list(g.input) + list(g.output):
        tt = vi.type.tensor_type
        assert tt.elem_type == onnx.TensorProto.DOUBLE
        dims = tt.shape.dim
        assert len(dims) == 2 and dims[0].dim_param == "batch" and dims[1].dim_value == 1
    assert all(t.data_type == onnx.TensorProto.DOUBLE for t in g.initializer if t.name != "split_sizes")
    ops = [n.op_type for n in g.node]
    assert ops == ["Concat", "Mul", "Add", "Gemm", "Tanh", "Gemm", "Tanh", "Mul", "Add", "Split"]
    props = {p.key: p.value for p in model.metadata_props}
    assert json.loads(props["input_ranges"])["F"] == [0.164, 0.588]
    assert json.loads(props["input_units"])["F"] == "lbmol/h"
    assert props["n_hidden"] == "5" and "bias" in props["weight_layout"]
    assert props["data_sha256"] == META["data_sha256"] and props["nrmse_test"] == "0.0421"
    assert json.loads(props["levels"]) == META["levels"]
    assert model.doc_string


def test_onnx_reserved_metadata_key_rejected(trained):
    with pytest.raises(ValueError):
        to_onnx(trained.net, {"input_ranges": "x"})


def test_onnxruntime_matches_forward_inside_and_outside(onnx_file, trained):
    rng = np.random.default_rng(11)
    inside = LO + (HI - LO) * rng.uniform(size=(125, 4))
    outside = LO + (HI - LO) * rng.uniform(-3.0, 4.0, size=(125, 4))
    X = np.vstack([inside, outside])
    pred = OnnxPredictor(onnx_file)
    Y_onnx = pred.predict(X)
    Y_np = trained.net.forward(X)
    assert Y_onnx.shape == (250, 2)
    assert np.max(np.abs(Y_onnx - Y_np) / np.abs(Y_np)) < 1e-6
    lo, hi = trained.net.output_ranges.T
    assert np.all(Y_onnx >= lo) and np.all(Y_onnx <= hi)


def test_load_onnx_round_trip(onnx_file, trained):
    net, meta = load_onnx(onnx_file)
    assert meta == META
    assert np.array_equal(net.weights, trained.net.weights)
    assert np.array_equal(net.input_ranges, trained.net.input_ranges)
    assert np.array_equal(net.output_ranges, trained.net.output_ranges)
    assert net.input_names == trained.net.input_names and net.output_units == trained.net.output_units
    assert (net.n_in, net.n_hidden, net.n_out) == (4, 5, 2)
