"""ONNX export / import of the inverse network (S1 §2.2 network, carried into the FMUs/tools).

Graph (opset 17, tensor(double) throughout, batch dimension "batch"):

    F, z, xD, xB [N,1] → Concat → Mul/Add (±1 input scaling) → Gemm → Tanh → Gemm → Tanh
      → Mul/Add (output unscaling) [→ Exp, for log-scaled outputs] → Split → L, V [N,1]

The weights are initializers W1 (n_hid, n_in), b1, W2 (n_out, n_hid), b2, so `load_onnx` rebuilds
the flat S1 Fig. 2.3 weight vector bit for bit; the scaling ranges are read back from the JSON
metadata (exact float repr), not from the derived scale/offset initializers.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, Tuple

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from .network import WEIGHT_LAYOUT, InverseNet

OPSET = 17
IR_VERSION = 8                        # the IR version that goes with opset 17 (widely loadable)
FORMAT = "neurocosim.InverseNet.onnx/1"
RESERVED_KEYS = frozenset({
    "format", "n_in", "n_hidden", "n_out", "activation", "weight_layout", "output_scale",
    "input_names", "input_units", "output_names", "output_units", "input_ranges", "output_ranges",
    "scaling", "user_metadata_keys", "output_activation", "output_scaling",
})


def _meta_value(v: Any) -> Tuple[str, str]:
    """(string, kind): strings as they are, anything else as JSON."""
    if isinstance(v, str):
        return v, "str"
    if isinstance(v, np.ndarray):
        v = v.tolist()
    elif isinstance(v, np.generic):
        v = v.item()
    return json.dumps(v), "json"


def to_onnx(net: InverseNet, metadata: Dict[str, Any] | None = None) -> onnx.ModelProto:
    """The network as a checked ONNX model with its scaling, ranges, units and the caller's
    metadata (data SHA-256, NRMSE, column, …) in `metadata_props`."""
    metadata = dict(metadata or {})
    clash = RESERVED_KEYS.intersection(metadata)
    if clash:
        raise ValueError(f"metadata keys reserved for the network description: {sorted(clash)}")
    W1, b1, W2, b2 = net.unpack()
    lo_in, hi_in = net.input_ranges[:, 0], net.input_ranges[:, 1]
    lo_out, hi_out = net.scaled_output_ranges()          # of v, or of ln v for log-scaled outputs
    log_out = net.output_scaling == "log"
    # s = 2(v−min)/(max−min) − 1 = v·a + b ;  v = s·c + d  (the inverse, with the output scale)
    in_a = 2.0 / (hi_in - lo_in)
    in_b = -2.0 * lo_in / (hi_in - lo_in) - 1.0
    out_c = 0.5 * (hi_out - lo_out) / net.output_scale
    out_d = lo_out + 0.5 * (hi_out - lo_out)

    D = TensorProto.DOUBLE
    tanh_out = net.output_activation == "tanh"
    out_text = "tanh" if tanh_out else "linear"
    init = [
        numpy_helper.from_array(in_a.reshape(1, -1).astype(np.float64), "in_scale"),
        numpy_helper.from_array(in_b.reshape(1, -1).astype(np.float64), "in_offset"),
        numpy_helper.from_array(W1.astype(np.float64), "W1"),
        numpy_helper.from_array(b1.astype(np.float64), "b1"),
        numpy_helper.from_array(W2.astype(np.float64), "W2"),
        numpy_helper.from_array(b2.astype(np.float64), "b2"),
        numpy_helper.from_array(out_c.reshape(1, -1).astype(np.float64), "out_scale"),
        numpy_helper.from_array(out_d.reshape(1, -1).astype(np.float64), "out_offset"),
        numpy_helper.from_array(np.ones(net.n_out, dtype=np.int64), "split_sizes"),
    ]
    reserved = set(net.input_names) | set(net.output_names)

    def t(name: str) -> str:
        """An internal tensor's name, moved aside if the net's inputs or outputs use it (SSA)."""
        while name in reserved:
            name = "_" + name
        return name

    nodes = [
        helper.make_node("Concat", list(net.input_names), [t("x")], axis=1, name="concat_inputs"),
        helper.make_node("Mul", [t("x"), "in_scale"], [t("x_mul")], name="scale_inputs_mul"),
        helper.make_node("Add", [t("x_mul"), "in_offset"], [t("x_s")], name="scale_inputs_add"),
        helper.make_node("Gemm", [t("x_s"), "W1", "b1"], [t("z_h")], transB=1, name="hidden_gemm"),
        helper.make_node("Tanh", [t("z_h")], [t("h")], name="hidden_tanh"),
        helper.make_node("Gemm", [t("h"), "W2", "b2"], [t("z_o") if tanh_out else t("y_s")], transB=1,
                         name="output_gemm"),
        *([helper.make_node("Tanh", [t("z_o")], [t("y_s")], name="output_tanh")] if tanh_out else []),
        helper.make_node("Mul", [t("y_s"), "out_scale"], [t("y_mul")], name="unscale_outputs_mul"),
        helper.make_node("Add", [t("y_mul"), "out_offset"], [t("y_log") if log_out else t("y")],
                         name="unscale_outputs_add"),
        *([helper.make_node("Exp", [t("y_log")], [t("y")], name="output_exp")] if log_out else []),
        helper.make_node("Split", [t("y"), "split_sizes"], list(net.output_names), axis=1, name="split_outputs"),
    ]
    inputs = [helper.make_tensor_value_info(n, D, ["batch", 1]) for n in net.input_names]
    outputs = [helper.make_tensor_value_info(n, D, ["batch", 1]) for n in net.output_names]
    arch = f"{net.n_in}-{net.n_hidden}-{net.n_out}"
    graph = helper.make_graph(nodes, "inverse_net", inputs, outputs, init,
                              doc_string=f"network {arch}, tanh hidden layer, {out_text} output layer")
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="neurocosim", producer_version=_version(),
                              doc_string=(f"neurocosim network (S1 §2.2 / S3 §3.1): "
                                          f"({', '.join(net.input_names)}) -> ({', '.join(net.output_names)}), "
                                          f"{arch} feedforward, tanh hidden neurons, {out_text} output neurons, "
                                          f"linear +-1 min-max scaling on the training ranges included in the "
                                          f"graph{' (of ln L, ln V: the outputs are exp of it)' if log_out else ''}; "
                                          f"inputs are not clipped."))
    model.ir_version = IR_VERSION

    ranges = lambda names, r: {n: [float(a), float(b)] for n, (a, b) in zip(names, r)}
    props: Dict[str, str] = {
        "format": FORMAT,
        "n_in": str(net.n_in), "n_hidden": str(net.n_hidden), "n_out": str(net.n_out),
        "activation": f"tanh (hidden neurons), {out_text} (output neurons)",
        "output_activation": net.output_activation,
        "output_scaling": net.output_scaling,
        "weight_layout": WEIGHT_LAYOUT + "; stored as initializers W1[n_hidden,n_in], b1[n_hidden], "
                                         "W2[n_out,n_hidden], b2[n_out]",
        "output_scale": repr(float(net.output_scale)),
        "scaling": ("s = output_scale_or_1 * (2*(v-min)/(max-min) - 1); inputs scaled with 1, outputs with output_scale"
                    + ("; outputs with output_scaling 'log' scale ln v on ln min .. ln max" if log_out else "")),
        "input_names": json.dumps(list(net.input_names)), "input_units": json.dumps(dict(zip(net.input_names, net.input_units))),
        "output_names": json.dumps(list(net.output_names)), "output_units": json.dumps(dict(zip(net.output_names, net.output_units))),
        "input_ranges": json.dumps(ranges(net.input_names, net.input_ranges)),
        "output_ranges": json.dumps(ranges(net.output_names, net.output_ranges)),
    }
    kinds: Dict[str, str] = {}
    for key, val in metadata.items():
        props[str(key)], kinds[str(key)] = _meta_value(val)
    props["user_metadata_keys"] = json.dumps(kinds)
    helper.set_model_props(model, props)
    onnx.checker.check_model(model, full_check=True)
    return model


def _version() -> str:
    try:
        from neurocosim import __version__
        return __version__
    except Exception:  # pragma: no cover - only when imported outside the package
        return "0"


def save_onnx(net: InverseNet, path: str | Path, metadata: Dict[str, Any] | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    onnx.save_model(to_onnx(net, metadata), str(path))
    return path


def metadata_props(model: onnx.ModelProto) -> Dict[str, str]:
    """All metadata_props of a model as a str → str dict."""
    return {p.key: p.value for p in model.metadata_props}


def from_onnx(model: onnx.ModelProto) -> Tuple[InverseNet, Dict[str, Any]]:
    """(net, caller metadata) from a model written by `to_onnx`; the metadata comes back with the
    values the caller passed (strings as strings, the rest JSON-decoded)."""
    props = metadata_props(model)
    if props.get("format") != FORMAT:
        raise ValueError(f"not a neurocosim inverse-net ONNX model (format={props.get('format')!r})")
    inits = {t.name: numpy_helper.to_array(t) for t in model.graph.initializer}
    in_names = json.loads(props["input_names"])
    out_names = json.loads(props["output_names"])
    in_units, out_units = json.loads(props["input_units"]), json.loads(props["output_units"])
    in_r, out_r = json.loads(props["input_ranges"]), json.loads(props["output_ranges"])
    net = InverseNet(
        n_in=int(props["n_in"]), n_hidden=int(props["n_hidden"]), n_out=int(props["n_out"]),
        weights=InverseNet.pack(inits["W1"], inits["b1"], inits["W2"], inits["b2"]),
        input_ranges=[in_r[n] for n in in_names], output_ranges=[out_r[n] for n in out_names],
        input_names=tuple(in_names), input_units=tuple(in_units[n] for n in in_names),
        output_names=tuple(out_names), output_units=tuple(out_units[n] for n in out_names),
        output_scale=float(props["output_scale"]),
        output_activation=props.get("output_activation", "tanh"),
        output_scaling=props.get("output_scaling", "linear"),
    )
    kinds = json.loads(props.get("user_metadata_keys", "{}"))
    user = {k: (props[k] if kind == "str" else json.loads(props[k])) for k, kind in kinds.items()}
    return net, user


def load_onnx(path: str | Path) -> Tuple[InverseNet, Dict[str, Any]]:
    """Rebuild the InverseNet (weights exact) and the caller's metadata from an exported file."""
    model = onnx.load_model(str(path))
    onnx.checker.check_model(model, full_check=True)
    return from_onnx(model)


class OnnxPredictor:
    """onnxruntime inference of an exported inverse net: predict(X (n, n_in)) → (n, n_out)."""

    def __init__(self, path: str | Path) -> None:
        import onnxruntime as ort

        opts = ort.SessionOptions()
        opts.log_severity_level = 3
        self.path = Path(path)
        self.session = ort.InferenceSession(str(self.path), sess_options=opts, providers=["CPUExecutionProvider"])
        self.input_names = [i.name for i in self.session.get_inputs()]
        self.output_names = [o.name for o in self.session.get_outputs()]

    def predict(self, X: Any) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X.reshape(1, -1)
        if X.shape[1] != len(self.input_names):
            raise ValueError(f"expected (n, {len(self.input_names)}) inputs, got {X.shape}")
        feeds = {n: np.ascontiguousarray(X[:, [i]]) for i, n in enumerate(self.input_names)}
        outs = self.session.run(self.output_names, feeds)
        return np.hstack(outs)
