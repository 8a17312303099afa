"""ONNX → C generator (neurocosim.fmubuild.onnx_to_c) and the FMU-side SHA-256 (fmus/common/sha256.c).

The generated C is compiled with the FMU flags and compared with onnxruntime on every converged row
of each committed net's test set, and with the numpy InverseNet the net was exported from.
"""
from __future__ import annotations

import ctypes
import hashlib
import re
import subprocess
from pathlib import Path
from typing import Dict, List, Sequence

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import TensorProto, helper, numpy_helper

from neurocosim.fmubuild.onnx_to_c import UnsupportedOnnx, generate_c, load_network, write_c
from neurocosim.nn import load_onnx
from neurocosim.steady.data import converged_xy, read_csv

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "fmus" / "models"
COLUMNS = ("LabColumn", "HighPurityColumn")
COMMON = REPO / "fmus" / "common"
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden"]
INPUTS = ("F", "z", "xD", "xB")
D = TensorProto.DOUBLE

# default-visibility wrappers: the code under test is compiled with -fvisibility=hidden
NN_HARNESS = r"""
#include "nn_net.h"
#define API __attribute__((visibility("default")))
static const char *const input_names[NN_N_IN] = NN_INPUT_NAMES;
static const char *const output_names[NN_N_OUT] = NN_OUTPUT_NAMES;
API int run_batch(int n, const double *x, double *y)
{
    int rc = 0;
    for (int i = 0; i < n; ++i)
        rc |= nn_forward(x + (long)i * NN_N_IN, y + (long)i * NN_N_OUT);
    return rc;
}
API const char *net_sha256(void) { return NN_ONNX_SHA256; }
API const char *input_name(int i) { return input_names[i]; }
API const char *output_name(int i) { return output_names[i]; }
API int n_in(void) { return NN_N_IN; }
API int n_out(void) { return NN_N_OUT; }
"""

SHA_HARNESS = r"""
#include "sha256.h"
#define API __attribute__((visibility("default")))
API void t_hex(const void *d, size_t n, char out[65]) { sha256_hex(d, n, out); }
API int t_file_hex(const char *path, char out[65]) { return sha256_file_hex(path, out); }
/* incremental: feed the data in chunks of 1, 2, ..., step bytes, cycling */
API void t_chunked_hex(const unsigned char *d, size_t n, size_t step, char out[65])
{
    static const char hex[] = "0123456789abcdef";
    sha256_ctx ctx;
    uint8_t dig[32];
    size_t pos = 0, k = 1;
    sha256_init(&ctx);
    while (pos < n) {
        size_t take = k < n - pos ? k : n - pos;
        sha256_update(&ctx, d + pos, take);
        pos += take;
        k = k % step + 1;
    }
    sha256_final(&ctx, dig);
    for (int i = 0; i < 32; ++i) {
        out[2 * i] = hex[dig[i] >> 4];
        out[2 * i + 1] = hex[dig[i] & 15];
    }
    out[64] = '\0';
}
"""


# ----------------------------------------------------------------------------------- helpers
def compile_shared(sources: Sequence[Path], out: Path, include: Sequence[Path]) -> ctypes.CDLL:
    """gcc with the FMU flags (+ -shared -fPIC); any warning fails (-Werror)."""
    cmd = ["gcc", *CFLAGS, "-shared", "-fPIC", *[f"-I{d}" for d in include],
           *map(str, sources), "-o", str(out), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0 and not res.stderr.strip(), f"{' '.join(cmd)}\n{res.stderr}"
    return ctypes.CDLL(str(out))


def build_net_lib(onnx_path: Path, tmp: Path) -> ctypes.CDLL:
    h, c = write_c(onnx_path, tmp, prefix="nn")
    assert (h.name, c.name) == ("nn_net.h", "nn_net.c")
    harness = tmp / "harness.c"
    harness.write_text(NN_HARNESS)
    lib = compile_shared([c, harness], tmp / "libnet.so", [tmp])
    lib.run_batch.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    for f in ("net_sha256", "input_name", "output_name"):
        getattr(lib, f).restype = ctypes.c_char_p
    return lib


def c_forward(lib: ctypes.CDLL, X: np.ndarray) -> np.ndarray:
    X = np.ascontiguousarray(X, dtype=np.float64)
    Y = np.empty((X.shape[0], lib.n_out()), dtype=np.float64)
    assert lib.run_batch(X.shape[0], X.ctypes.data, Y.ctypes.data) == 0
    return Y


def ort_forward(model: onnx.ModelProto | Path, X: np.ndarray, ranks: Dict[str, int] | None = None) -> np.ndarray:
    """onnxruntime on the columns of X as inputs F, z, xD, xB ([N,1] unless ranks says 1)."""
    data = model.read_bytes() if isinstance(model, Path) else model.SerializeToString()
    opts = ort.SessionOptions()
    opts.log_severity_level = 3
    sess = ort.InferenceSession(data, sess_options=opts, providers=["CPUExecutionProvider"])
    ranks = ranks or {}
    feeds = {n: np.ascontiguousarray(X[:, i] if ranks.get(n) == 1 else X[:, [i]]) for i, n in enumerate(INPUTS)}
    outs = sess.run(["L", "V"], feeds)
    return np.column_stack([o.reshape(-1) for o in outs])


def max_rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def make_model(nodes, inputs, inits, outputs=None, opset: int = 17) -> onnx.ModelProto:
    outputs = outputs or [helper.make_tensor_value_info(n, D, ["batch", 1]) for n in ("L", "V")]
    g = helper.make_graph(nodes, "test_net", inputs, outputs, inits)
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", opset)])
    m.ir_version = 8
    onnx.checker.check_model(m)
    return m


def column_inputs(names: Sequence[str] = INPUTS, shape=("batch", 1)) -> List[onnx.ValueInfoProto]:
    return [helper.make_tensor_value_info(n, D, list(shape)) for n in names]


def save(model: onnx.ModelProto, path: Path) -> Path:
    onnx.save_model(model, str(path))
    return path


# ------------------------------------------------------------------- (a), (b): committed nets
@pytest.fixture(scope="module", params=COLUMNS)
def column_net(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(request.param)
    path = MODELS / request.param / "inverse.onnx"
    X, _ = converged_xy(read_csv(MODELS / request.param / "test.csv"))
    return request.param, path, build_net_lib(path, tmp), X, tmp


def test_committed_net_matches_onnxruntime(column_net):
    name, path, lib, X, _ = column_net
    assert X.shape[0] > 10
    y_c = c_forward(lib, X)
    y_ort = ort_forward(path, X)
    rel = max_rel(y_c, y_ort)
    print(f"{name}: {X.shape[0]} rows, max rel |C - onnxruntime| = {rel:.3g}")
    assert rel <= 1e-12, rel
    # the IR the C was written from agrees too (checks the interpretation on its own)
    net = load_network(path)
    assert max_rel(np.array([net.evaluate(x) for x in X]), y_ort) <= 1e-12


def test_committed_net_matches_inverse_net(column_net):
    name, path, lib, X, _ = column_net
    y_np = load_onnx(path)[0].forward(X)
    rel = max_rel(c_forward(lib, X), y_np)
    print(f"{name}: max rel |C - InverseNet.forward| = {rel:.3g}")
    assert rel <= 1e-12, rel


def test_sha256_and_names_in_generated_code(column_net):
    _, path, lib, _, tmp = column_net
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    header = (tmp / "nn_net.h").read_text()
    assert re.search(r'#define NN_ONNX_SHA256 "([0-9a-f]{64})"', header).group(1) == digest
    assert lib.net_sha256().decode() == digest
    assert (lib.n_in(), lib.n_out()) == (4, 2)
    assert [lib.input_name(i).decode() for i in range(4)] == list(INPUTS)
    assert [lib.output_name(i).decode() for i in range(2)] == ["L", "V"]
    source = (tmp / "nn_net.c").read_text()
    for text in (header, source):
        assert "generated by neurocosim.fmubuild.onnx_to_c from inverse.onnx" in text.lower()
        assert "DO NOT EDIT" in text
    assert "int nn_forward(const double in[NN_N_IN], double out[NN_N_OUT])" in source
    # file-scope objects: only static const double arrays
    for line in source.splitlines():
        if re.match(r"^(static|const|double|int|float|char)\b", line) and "(" not in line:
            assert line.startswith("static const double "), line


def test_weights_round_trip_exactly(column_net):
    _, path, _, _, tmp = column_net
    source = (tmp / "nn_net.c").read_text()
    model = onnx.load(str(path))
    W1 = numpy_helper.to_array(next(t for t in model.graph.initializer if t.name == "W1"))
    block = re.search(r"nn_hidden_gemm_w\[\d+\]\[\d+\] = \{(.*?)\};", source, re.S).group(1)
    vals = np.array([float(v) for v in re.findall(r"[-+0-9.eE]+", block.replace("(", " ").replace(")", " "))])
    assert np.array_equal(vals, W1.reshape(-1))              # bit for bit, via %.17g


# --------------------------------------------------------------------- (c) refused graphs
def _basic_nodes(concat_out: str = "x") -> list:
    return [helper.make_node("Concat", list(INPUTS), [concat_out], axis=1, name="concat_inputs")]


def _split_nodes(src: str) -> list:
    return [helper.make_node("Split", [src, "sizes"], ["L", "V"], axis=1, name="split_outputs")]


def _sizes():
    return numpy_helper.from_array(np.array([1, 1], dtype=np.int64), "sizes")


def test_refuses_unsupported_operator(tmp_path):
    rng = np.random.default_rng(1)
    nodes = (_basic_nodes() + [helper.make_node("Gemm", ["x", "W", "b"], ["h"], transB=1, name="gemm1"),
                               helper.make_node("Cos", ["h"], ["c"], name="weird_cos")] + _split_nodes("c"))
    inits = [numpy_helper.from_array(rng.normal(size=(2, 4)), "W"), numpy_helper.from_array(rng.normal(size=2), "b"), _sizes()]
    p = save(make_model(nodes, column_inputs(), inits), tmp_path / "cos.onnx")
    with pytest.raises(UnsupportedOnnx) as exc:
        load_network(p)
    msg = str(exc.value)
    assert "weird_cos" in msg and "Cos" in msg and "not supported" in msg
    assert "Gemm" in msg and "MatMul" in msg and "Sigmoid" in msg         # the supported list
    assert isinstance(exc.value, ValueError)


def test_refuses_wrong_input_name(tmp_path):
    nodes = [helper.make_node("Concat", ["F", "z", "xD", "x_B"], ["x"], axis=1, name="concat_inputs"),
             helper.make_node("Slice", ["x", "s0", "e0", "ax"], ["L"], name="sl0"),
             helper.make_node("Slice", ["x", "s1", "e1", "ax"], ["V"], name="sl1")]
    i64 = lambda v, n: numpy_helper.from_array(np.array(v, dtype=np.int64), n)
    inits = [i64([0], "s0"), i64([1], "e0"), i64([1], "s1"), i64([2], "e1"), i64([1], "ax")]
    p = save(make_model(nodes, column_inputs(["F", "z", "xD", "x_B"]), inits), tmp_path / "names.onnx")
    with pytest.raises(UnsupportedOnnx, match=r"inputs must be exactly \('F', 'z', 'xD', 'xB'\).*x_B"):
        load_network(p)
    # the same graph is fine when the caller names its inputs so
    net = load_network(p, input_names=("F", "z", "xD", "x_B"))
    assert net.n_in == 4


def test_refuses_wrong_output_name(tmp_path):
    nodes = _basic_nodes() + [helper.make_node("Split", ["x", "sizes"], ["L", "Q"], axis=1, name="split")]
    outs = [helper.make_tensor_value_info(n, D, ["batch", None]) for n in ("L", "Q")]
    inits = [numpy_helper.from_array(np.array([2, 2], dtype=np.int64), "sizes")]
    p = save(make_model(nodes, column_inputs(), inits, outputs=outs), tmp_path / "outs.onnx")
    with pytest.raises(UnsupportedOnnx, match=r"outputs must be exactly \('L', 'V'\)"):
        load_network(p)


def test_refuses_weight_fed_as_graph_input(tmp_path):
    nodes = (_basic_nodes() + [helper.make_node("Gemm", ["x", "W1", "b1"], ["h"], transB=1, name="hidden_gemm")]
             + _split_nodes("h"))
    inputs = column_inputs() + [helper.make_tensor_value_info("W1", D, [2, 4])]
    inits = [numpy_helper.from_array(np.zeros(2), "b1"), _sizes()]
    p = save(make_model(nodes, inputs, inits), tmp_path / "w_input.onnx")
    with pytest.raises(UnsupportedOnnx) as exc:
        load_network(p)
    msg = str(exc.value)
    assert "hidden_gemm" in msg and "Gemm" in msg and "'W1'" in msg and "not a constant" in msg


def test_refuses_weight_computed_from_inputs(tmp_path):
    nodes = (_basic_nodes() + [helper.make_node("MatMul", ["W", "x"], ["h"], name="backwards_matmul")]
             + _split_nodes("h"))
    inits = [numpy_helper.from_array(np.ones((1, 1)), "W"), _sizes()]
    m = helper.make_model(helper.make_graph(nodes, "g", column_inputs(), [
        helper.make_tensor_value_info(n, D, ["batch", None]) for n in ("L", "V")], inits),
        opset_imports=[helper.make_opsetid("", 17)])
    m.ir_version = 8
    p = save(m, tmp_path / "dyn_w.onnx")
    with pytest.raises(UnsupportedOnnx, match=r"MatMul node 'backwards_matmul'.*constant weight"):
        load_network(p)


@pytest.mark.parametrize("case", ["batch_concat", "squeeze_no_axes", "dynamic_feature", "transA"])
def test_refuses_batch_mixing_and_dynamic_shapes(tmp_path, case):
    inits = [_sizes()]
    inputs = column_inputs()
    if case == "batch_concat":
        nodes = [helper.make_node("Concat", list(INPUTS), ["x"], axis=0, name="cat0")] + _split_nodes("x")
        match = r"Concat node 'cat0'.*batch axis"
    elif case == "squeeze_no_axes":
        nodes = _basic_nodes("x0") + [helper.make_node("Squeeze", ["x0"], ["x"], name="sq")] + _split_nodes("x")
        match = r"Squeeze node 'sq'.*without axes"
    elif case == "dynamic_feature":
        inputs = column_inputs(shape=("batch", "width"))
        nodes = _basic_nodes() + _split_nodes("x")
        match = r"graph input 'F'.*dynamic"
    else:
        nodes = (_basic_nodes() + [helper.make_node("Gemm", ["x", "W"], ["h"], transA=1, name="gemm_ta")]
                 + _split_nodes("h"))
        inits.append(numpy_helper.from_array(np.ones((1, 2)), "W"))
        match = r"Gemm node 'gemm_ta'.*transA"
    outs = [helper.make_tensor_value_info(n, D, ["batch", None]) for n in ("L", "V")]
    m = helper.make_model(helper.make_graph(nodes, "g", inputs, outs, inits), opset_imports=[helper.make_opsetid("", 17)])
    m.ir_version = 8
    with pytest.raises(UnsupportedOnnx, match=match):
        load_network(save(m, tmp_path / f"{case}.onnx"))


# ---------------------------------------------------------- (d) other structures vs onnxruntime
def _random_inputs(n: int = 200, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.2, 0.6, n), rng.uniform(0.2, 0.8, n),
                            rng.uniform(0.8, 0.99, n), rng.uniform(0.005, 0.1, n)])


def _check_against_ort(model: onnx.ModelProto, tmp: Path, ranks: Dict[str, int] | None = None) -> float:
    path = save(model, tmp / "net.onnx")
    lib = build_net_lib(path, tmp)
    X = _random_inputs()
    y_ort = ort_forward(model, X, ranks)
    y_c = c_forward(lib, X)
    scale = np.max(np.abs(y_ort), axis=0)
    err = float(np.max(np.abs(y_c - y_ort) / scale))
    assert err <= 1e-12, err
    net = load_network(path)
    assert float(np.max(np.abs(np.array([net.evaluate(x) for x in X]) - y_ort) / scale)) <= 1e-12
    return err


def test_matmul_add_sigmoid_slice_net(tmp_path):
    """Concat → MatMul → Add → Sigmoid → MatMul → Add → two Slices (0:1 and 1:2 of a 2-wide tensor)."""
    rng = np.random.default_rng(7)
    i64 = lambda v, n: numpy_helper.from_array(np.array(v, dtype=np.int64), n)
    inits = [numpy_helper.from_array(rng.normal(size=(4, 6)) * 3, "W1"), numpy_helper.from_array(rng.normal(size=6), "b1"),
             numpy_helper.from_array(rng.normal(size=(6, 2)), "W2"), numpy_helper.from_array(rng.normal(size=(1, 2)), "b2"),
             i64([0], "s0"), i64([1], "e0"), i64([1], "s1"), i64([2**63 - 1], "e1"), i64([-1], "ax")]
    nodes = _basic_nodes() + [
        helper.make_node("MatMul", ["x", "W1"], ["a1"], name="mm1"),
        helper.make_node("Add", ["a1", "b1"], ["z1"], name="add1"),
        helper.make_node("Sigmoid", ["z1"], ["h"], name="sig"),
        helper.make_node("MatMul", ["h", "W2"], ["a2"], name="mm2"),
        helper.make_node("Add", ["b2", "a2"], ["y"], name="add2"),        # constant first on purpose
        helper.make_node("Slice", ["y", "s0", "e0", "ax"], ["L"], name="slice_L"),
        helper.make_node("Slice", ["y", "s1", "e1", "ax"], ["V"], name="slice_V"),
    ]
    model = make_model(nodes, column_inputs(), inits)
    err = _check_against_ort(model, tmp_path)
    print(f"MatMul/Sigmoid/Slice net: max |C - onnxruntime| / max|y| = {err:.3g}")
    source = (tmp_path / "nn_net.c").read_text()
    assert "exp(" in source and "tanh(" not in source


def test_log_scaled_net_exports_an_exp_the_c_evaluates(tmp_path):
    """A net with log-scaled outputs (GMC_ETA's lab net B: nn.network output_scaling "log") ends in an
    Exp node; the generated C gives onnxruntime's and InverseNet's outputs inside and far outside the
    training box, where exp of the saturated tanh stays at the range's ends."""
    from neurocosim.nn import InverseNet, save_onnx

    rng = np.random.default_rng(5)
    lo, hi = np.array([0.164, 0.2, 0.85, 0.02]), np.array([0.588, 0.4, 0.95, 0.07])
    net = InverseNet.create(4, 5, 2, np.column_stack([lo, hi]), [[0.03, 2.1], [0.08, 2.0]],
                            weights=rng.normal(0, 1.5, 37), output_scaling="log")
    path = save_onnx(net, tmp_path / "log.onnx")
    lib = build_net_lib(path, tmp_path)
    X = lo + (hi - lo) * rng.uniform(-20.0, 20.0, size=(200, 4))
    y_c = c_forward(lib, X)
    assert max_rel(y_c, ort_forward(path, X)) <= 1e-12
    assert max_rel(y_c, net.forward(X)) <= 1e-12
    assert np.all(y_c >= [0.03 * (1 - 1e-12), 0.08 * (1 - 1e-12)]) and np.all(y_c <= [2.1 * (1 + 1e-12), 2.0 * (1 + 1e-12)])
    assert "exp(" in (tmp_path / "nn_net.c").read_text()


def test_reshape_family_and_gemm_options_net(tmp_path):
    """[N] inputs → Unsqueeze → Concat → Sub/Div (folded Constant) → Gemm(alpha, beta, transB=0) →
    Relu → Reshape → Flatten → Identity → Gemm(transB=1) → Tanh → Split (equal) → Squeeze → [N]."""
    rng = np.random.default_rng(11)
    i64 = lambda v, n: numpy_helper.from_array(np.array(v, dtype=np.int64), n)
    f64 = lambda v, n: numpy_helper.from_array(np.asarray(v, dtype=np.float64), n)
    inits = [i64([1], "ax1"), f64([[0.4, 0.5, 0.9, 0.05]], "center"), f64([2.0], "two"),
             f64(rng.normal(size=(4, 5)), "Wa"), f64(rng.normal(size=5), "ba"), i64([0, -1], "shape"),
             f64(rng.normal(size=(2, 5)), "Wb"), f64([[0.1, -0.2]], "bb")]
    nodes = [helper.make_node("Unsqueeze", [n, "ax1"], [f"{n}_2d"], name=f"unsq_{n}") for n in INPUTS] + [
        helper.make_node("Concat", [f"{n}_2d" for n in INPUTS], ["x"], axis=-1, name="cat"),
        helper.make_node("Constant", [], ["half_range"], name="const_hr",
                         value=numpy_helper.from_array(np.array([[0.2, 0.3, 0.1, 0.05]]), "hr")),
        helper.make_node("Mul", ["half_range", "two"], ["range"], name="fold_mul"),       # folded
        helper.make_node("Sub", ["x", "center"], ["xc"], name="sub"),
        helper.make_node("Div", ["xc", "range"], ["xs"], name="div"),
        helper.make_node("Gemm", ["xs", "Wa", "ba"], ["za"], alpha=0.75, beta=1.5, name="gemm_a"),
        helper.make_node("Relu", ["za"], ["ha"], name="relu"),
        helper.make_node("Reshape", ["ha", "shape"], ["ha2"], name="reshape"),
        helper.make_node("Flatten", ["ha2"], ["ha3"], axis=1, name="flatten"),
        helper.make_node("Identity", ["ha3"], ["ha4"], name="ident"),
        helper.make_node("Gemm", ["ha4", "Wb", "bb"], ["zb"], transB=1, name="gemm_b"),
        helper.make_node("Tanh", ["zb"], ["yb"], name="tanh"),
        helper.make_node("Split", ["yb"], ["L2", "V2"], axis=1, name="split_equal"),
        helper.make_node("Squeeze", ["L2", "ax1"], ["L"], name="sq_L"),
        helper.make_node("Squeeze", ["V2", "ax1"], ["V"], name="sq_V"),
        helper.make_node("Tanh", ["x"], ["dead"], name="dead_code"),                    # pruned
    ]
    outs = [helper.make_tensor_value_info(n, D, ["batch"]) for n in ("L", "V")]
    model = make_model(nodes, column_inputs(shape=("batch",)), inits, outputs=outs)
    err = _check_against_ort(model, tmp_path, ranks={n: 1 for n in INPUTS})
    print(f"Reshape/Gemm-options net: max |C - onnxruntime| / max|y| = {err:.3g}")
    source = (tmp_path / "nn_net.c").read_text()
    assert "dead_code" not in source and "fold_mul" not in source


def test_generate_c_rejects_bad_prefix():
    net = load_network(MODELS / "LabColumn" / "inverse.onnx")
    with pytest.raises(ValueError):
        generate_c(net, prefix="1nn")
    h, c = generate_c(net, prefix="lab")
    assert "int lab_forward(const double in[LAB_N_IN], double out[LAB_N_OUT]);" in h
    assert '#include "lab_net.h"' in c


# --------------------------------------------------------------------------------- (e) SHA-256
@pytest.fixture(scope="module")
def sha_lib(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sha256")
    (tmp / "harness.c").write_text(SHA_HARNESS)
    lib = compile_shared([COMMON / "sha256.c", tmp / "harness.c"], tmp / "libsha.so", [COMMON])
    lib.t_hex.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p]
    lib.t_file_hex.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
    lib.t_chunked_hex.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_char_p]
    return lib


def _hex(lib, data: bytes) -> str:
    out = ctypes.create_string_buffer(65)
    lib.t_hex(data, len(data), out)
    return out.value.decode()


def test_sha256_known_vectors(sha_lib):
    assert _hex(sha_lib, b"") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    assert _hex(sha_lib, b"abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


@pytest.mark.parametrize("n", [1, 55, 56, 57, 63, 64, 65, 119, 120, 127, 128, 129])
def test_sha256_padding_edges(sha_lib, n):
    data = bytes((i * 37 + 11) % 256 for i in range(n))
    assert _hex(sha_lib, data) == hashlib.sha256(data).hexdigest()


def test_sha256_one_megabyte_one_shot_and_chunked(sha_lib):
    data = np.random.default_rng(5).integers(0, 256, 1 << 20, dtype=np.uint8).tobytes()
    want = hashlib.sha256(data).hexdigest()
    assert _hex(sha_lib, data) == want
    for step in (1, 63, 64, 97, 5000):
        out = ctypes.create_string_buffer(65)
        sha_lib.t_chunked_hex(data if step > 1 else data[:70000], len(data) if step > 1 else 70000, step, out)
        assert out.value.decode() == (want if step > 1 else hashlib.sha256(data[:70000]).hexdigest()), step


def test_sha256_file(sha_lib, tmp_path):
    data = np.random.default_rng(6).integers(0, 256, 100_003, dtype=np.uint8).tobytes()
    f = tmp_path / "blob.bin"
    f.write_bytes(data)
    out = ctypes.create_string_buffer(65)
    assert sha_lib.t_file_hex(str(f).encode(), out) == 0
    assert out.value.decode() == hashlib.sha256(data).hexdigest()
    onnx_path = MODELS / "LabColumn" / "inverse.onnx"
    assert sha_lib.t_file_hex(str(onnx_path).encode(), out) == 0
    assert out.value.decode() == hashlib.sha256(onnx_path.read_bytes()).hexdigest()
    (tmp_path / "empty").write_bytes(b"")
    assert sha_lib.t_file_hex(str(tmp_path / "empty").encode(), out) == 0
    assert out.value.decode() == hashlib.sha256(b"").hexdigest()
    assert sha_lib.t_file_hex(str(tmp_path / "missing.onnx").encode(), out) == -1
    assert out.value == b""
    assert sha_lib.t_file_hex(str(tmp_path).encode(), out) == -1          # a directory cannot be read
