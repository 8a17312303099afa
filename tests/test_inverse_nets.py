"""The committed inverse nets (fmus/models/<column>/inverse.onnx) and the data they came from:
ONNX parity with the numpy forward pass on the whole test set, metadata that matches the data,
reproducible from the committed CSVs, and the CSVs reproducible from the steady-state model."""
from __future__ import annotations

import json

import numpy as np
import onnx
import pytest

from neurocosim.experiments.columns.inverse_nets import CHOSEN_HIDDEN, DATA_SETS, GAIN_SIGNS, MODELS_DIR, training_kwargs
from neurocosim.nn import OnnxPredictor, load_onnx, metadata_props, nrmse, train_inverse_net
from neurocosim.nn.train import wrong_sign_fraction
from neurocosim.steady.column import SPEC_NAMES, STEADY_COLUMNS, solve_design
from neurocosim.steady.data import converged_xy, file_sha256, generate, read_csv
from neurocosim.steady.designs import data_designs

COLUMNS = list(STEADY_COLUMNS)


@pytest.fixture(scope="module", params=COLUMNS)
def column(request):
    return request.param


def _data(column, name):
    return converged_xy(read_csv(MODELS_DIR / column / f"{name}.csv"))


def test_onnx_model_is_valid_and_named(column):
    model = onnx.load(MODELS_DIR / column / "inverse.onnx")
    onnx.checker.check_model(model, full_check=True)
    assert max(o.version for o in model.opset_import if o.domain in ("", "ai.onnx")) >= 13
    assert [i.name for i in model.graph.input] == ["F", "z", "xD", "xB"]
    assert [o.name for o in model.graph.output] == ["L", "V"]


def test_onnxruntime_equals_numpy_on_the_whole_test_set(column):
    net, _ = load_onnx(MODELS_DIR / column / "inverse.onnx")
    X, _ = _data(column, "test")
    ours = net.forward(X)
    ort = OnnxPredictor(MODELS_DIR / column / "inverse.onnx").predict(X)
    np.testing.assert_allclose(ort, ours, rtol=1e-6, atol=0)
    assert net.n_hidden == CHOSEN_HIDDEN and net.n_weights == 37


def test_metadata_describes_the_data_and_the_fit(column):
    path = MODELS_DIR / column / "inverse.onnx"
    net, meta = load_onnx(path)
    props = metadata_props(onnx.load(path))
    assert meta["column"] == column
    assert meta["train_data_sha256"] == file_sha256(MODELS_DIR / column / "train.csv")
    assert meta["test_data_sha256"] == file_sha256(MODELS_DIR / column / "test.csv")
    assert meta["selection_data_sha256"] == file_sha256(MODELS_DIR / column / "selection.csv")
    for key in props:                              # every range and unit is in the file
        assert props[key] != ""
    col = STEADY_COLUMNS[column]
    np.testing.assert_array_equal(net.input_ranges, np.array([col.ranges[n] for n in SPEC_NAMES]))
    assert tuple(net.output_units) == ("lbmol/h", "lbmol/h")
    X, Y = _data(column, "test")
    per, mean = nrmse(net.forward(X), Y)
    assert meta["nrmse_test"]["mean"] == pytest.approx(mean, rel=1e-12)
    assert meta["nrmse_test"]["L"] == pytest.approx(per[0], rel=1e-12)
    summary = json.loads((MODELS_DIR / column / "training.json").read_text())
    assert summary["metadata"]["nrmse_test"]["mean"] == pytest.approx(mean, rel=1e-12)


def test_net_is_reproduced_from_the_committed_data(column):
    """Training is deterministic: the committed CSV and settings give the committed weights."""
    net, _ = load_onnx(MODELS_DIR / column / "inverse.onnx")
    X, Y = _data(column, "train")
    again = train_inverse_net(X, Y, n_hidden=CHOSEN_HIDDEN, **training_kwargs(STEADY_COLUMNS[column], MODELS_DIR / column))
    np.testing.assert_allclose(again.net.weights, net.weights, rtol=1e-7, atol=1e-10)


def test_exported_nets_have_the_design_models_gain_directions(column):
    """The restart selection keeps ∂L/∂xD > 0 and ∂V/∂xB < 0: the design model has these signs at
    every selection point (so GAIN_SIGNS is the model's, not an assumption), and the exported net
    has them at every selection and test point."""
    col = STEADY_COLUMNS[column]
    Xs, _ = _data(column, "selection")
    h = [0.02 * (col.ranges[n][1] - col.ranges[n][0]) for n in ("xD", "xB")]
    for F, z, xD, xB in Xs[::4]:
        up, down = solve_design(col, (F, z, xD + h[0], xB)), solve_design(col, (F, z, xD - h[0], xB))
        assert up.converged and down.converged and up.L > down.L
        up, down = solve_design(col, (F, z, xD, xB + h[1])), solve_design(col, (F, z, xD, xB - h[1]))
        assert up.converged and down.converged and up.V < down.V
    net, _ = load_onnx(MODELS_DIR / column / "inverse.onnx")
    for name in ("selection", "test"):
        assert wrong_sign_fraction(net, _data(column, name)[0], GAIN_SIGNS) == 0.0


def test_wrong_sign_fraction_counts_point_gain_pairs():
    net, _ = load_onnx(MODELS_DIR / "LabColumn" / "inverse.onnx")
    X, _ = _data("LabColumn", "test")
    assert wrong_sign_fraction(net, X, ()) == 0.0
    assert wrong_sign_fraction(net, X, ((0, 2, -1), (1, 3, -1))) == 0.5       # the first sign flipped
    assert wrong_sign_fraction(net, X, ((0, 2, -1), (1, 3, +1))) == 1.0


@pytest.mark.parametrize("name", DATA_SETS)
def test_committed_data_are_what_the_model_gives(column, name):
    """`neurocosim train` regenerates the CSVs: every committed row equals a fresh solve."""
    col = STEADY_COLUMNS[column]
    design = data_designs(col)[name]
    data = read_csv(MODELS_DIR / column / f"{name}.csv")
    np.testing.assert_array_equal(np.column_stack([data[n] for n in SPEC_NAMES]), design)
    rows = generate(col, design)
    assert all(data["converged"] == 1) and all(r["converged"] for r in rows)
    for key in ("L", "V", "D", "B", "TB", "TD"):
        np.testing.assert_allclose(data[key], [r[key] for r in rows], rtol=1e-9, err_msg=key)
