"""Plain C99 from an ONNX network, generated at build time.

The controller FMUs evaluate the inverse net without any runtime library: this module reads the
ONNX graph with the `onnx` package, interprets it node by node over a whitelist of operators and
turns it into a straight sequence of small loops on one sample.

Interpretation. Every tensor of the graph is, while interpreting, either

* a constant (numpy array: initializers, Constant nodes and everything computed from constants
  only, which is folded here with numpy), or
* a `Dyn`: the per-sample part of a batch tensor [N, *shape] that lives in a contiguous window of
  a C array (`in`, or a local buffer `t<k>`). The batch axis is implicit; every operator is
  checked to act on the feature axes only.

Arithmetic on a `Dyn` emits an IR op (`MapOp`: element-wise unary/binary/copy, `LinearOp`: Gemm /
MatMul with constant weights) writing a fresh local buffer; data movement (Concat, Split, Slice,
Reshape, Squeeze, …) is computed on index arrays and becomes an alias of an existing window when
the result is contiguous, a copy otherwise. Unused ops are pruned before the C is written.

Public API: `load_network(path) -> OnnxNet`, `generate_c(net, prefix) -> (header, source)`,
`write_c(onnx_path, out_dir, prefix) -> [header path, source path]`, `UnsupportedOnnx`.
"""
from __future__ import annotations

import argparse
import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

SUPPORTED_OPS: Tuple[str, ...] = (
    "Concat", "Mul", "Add", "Sub", "Div", "Gemm", "MatMul", "Tanh", "Sigmoid", "Relu", "Exp", "Identity",
    "Split", "Slice", "Reshape", "Flatten", "Squeeze", "Unsqueeze", "Constant",
)
DEFAULT_INPUTS: Tuple[str, ...] = ("F", "z", "xD", "xB")
DEFAULT_OUTPUTS: Tuple[str, ...] = ("L", "V")
_FLOAT_TYPES = (TensorProto.FLOAT, TensorProto.DOUBLE)
_BIG_END = 2 ** 31 - 1            # Slice ends at or above this mean "to the end" (INT_MAX, INT64_MAX)


class UnsupportedOnnx(ValueError):
    """The ONNX model cannot be turned into C by this generator (the message says why)."""


# --------------------------------------------------------------------------------------- values
@dataclass(frozen=True)
class Dyn:
    """Per-sample part of a batch tensor: `shape` (batch axis excluded), stored contiguously
    (row-major) in C array `buf` from element `off` on."""
    buf: str
    off: int
    shape: Tuple[int, ...]

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))


@dataclass(frozen=True)
class Foreign:
    """A graph input that is not one of the network inputs (e.g. a weight fed at run time)."""
    name: str


Value = Union[np.ndarray, Dyn, Foreign]


# ------------------------------------------------------------------------------------------ IR
@dataclass
class Operand:
    """One argument of a MapOp, per output element: either C array elements (bufs[i][idx[i]])
    or constants values[i]."""
    bufs: Optional[Tuple[str, ...]] = None
    idx: Optional[np.ndarray] = None
    values: Optional[np.ndarray] = None

    @property
    def is_const(self) -> bool:
        return self.values is not None


@dataclass
class MapOp:
    """out[i] = fn(args[0][i], args[1][i]) for i < size (fn: copy, add, sub, mul, div, tanh,
    sigmoid, relu, exp)."""
    out: str
    size: int
    fn: str
    args: List[Operand]
    node: str

    def reads(self) -> set:
        return {b for a in self.args if not a.is_const for b in a.bufs}


@dataclass
class LinearOp:
    """For r < rows, j < M: out[r*M + j] = alpha * sum_k a_buf[a_off + r*K + k] * weight[j, k]
    + bias[j] (bias optional; weight stored transposed as (M, K) so the inner loop is contiguous)."""
    out: str
    rows: int
    a_buf: str
    a_off: int
    weight: np.ndarray
    alpha: float
    bias: Optional[np.ndarray]
    node: str

    @property
    def size(self) -> int:
        return self.rows * self.weight.shape[0]

    def reads(self) -> set:
        return {self.a_buf}


Op = Union[MapOp, LinearOp]

_BINARY = {"Add": "add", "Sub": "sub", "Mul": "mul", "Div": "div"}
_UNARY = {"Tanh": "tanh", "Sigmoid": "sigmoid", "Relu": "relu", "Exp": "exp"}


def _sigmoid(x: np.ndarray) -> np.ndarray:
    """Logistic function in the overflow-free, accurate form the C code uses."""
    x = np.asarray(x, dtype=float)
    e = np.exp(-np.abs(x))
    return np.where(x >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


_NUMPY_FN: Dict[str, Callable[..., np.ndarray]] = {
    "copy": lambda a: a, "add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide,
    "tanh": np.tanh, "sigmoid": _sigmoid, "relu": lambda a: np.where(a > 0.0, a, 0.0), "exp": np.exp,
}


# ---------------------------------------------------------------------------------- the network
@dataclass
class OnnxNet:
    """An ONNX network interpreted as a sequence of single-sample vector operations."""
    path: Path
    sha256: str
    input_names: Tuple[str, ...]
    output_names: Tuple[str, ...]
    ops: List[Op]
    buffers: Dict[str, int]                    # local C buffer -> length
    outputs: List[Tuple[str, int]]             # (buffer, element) of every output, in order
    opset: int
    graph_ops: List[str] = field(default_factory=list)   # op_type of every graph node, in order

    @property
    def n_in(self) -> int:
        return len(self.input_names)

    @property
    def n_out(self) -> int:
        return len(self.output_names)

    def evaluate(self, x: Sequence[float]) -> np.ndarray:
        """Run the IR in numpy on one sample (a check of the interpretation, independent of C)."""
        mem: Dict[str, np.ndarray] = {"in": np.asarray(x, dtype=float).reshape(-1)}
        if mem["in"].size != self.n_in:
            raise ValueError(f"expected {self.n_in} inputs, got {mem['in'].size}")
        for op in self.ops:
            if isinstance(op, LinearOp):
                M, K = op.weight.shape
                a = mem[op.a_buf][op.a_off:op.a_off + op.rows * K].reshape(op.rows, K)
                y = op.alpha * (a @ op.weight.T) if op.alpha != 1.0 else a @ op.weight.T
                mem[op.out] = (y + op.bias if op.bias is not None else y).reshape(-1)
            else:
                args = [a.values if a.is_const else np.array([mem[b][i] for b, i in zip(a.bufs, a.idx)])
                        for a in op.args]
                mem[op.out] = _NUMPY_FN[op.fn](*args)
        return np.array([mem[b][i] for b, i in self.outputs])


# ------------------------------------------------------------------------------- interpretation
def _describe(node: onnx.NodeProto, index: int) -> str:
    name = node.name or f"#{index}"
    return f"{node.op_type} node '{name}'"


def _unsupported_op_message(node: onnx.NodeProto, index: int, why: str) -> str:
    return f"{_describe(node, index)}: {why}; supported operators: {', '.join(SUPPORTED_OPS)}"


class _Interpreter:
    """Walks the graph once, keeping the Value of every tensor and appending IR ops."""

    def __init__(self, opset: int) -> None:
        self.opset = opset
        self.ops: List[Op] = []
        self.buffers: Dict[str, int] = {}
        self.node = ""                            # description of the node being interpreted

    # -- helpers --------------------------------------------------------------------------
    def fail(self, why: str) -> UnsupportedOnnx:
        return UnsupportedOnnx(f"{self.node}: {why}")

    def new_buf(self, size: int) -> str:
        name = f"t{len(self.buffers)}"
        self.buffers[name] = size
        return name

    def const(self, v: Optional[Value], what: str) -> np.ndarray:
        """A parameter (weight, shape, axes, sizes) that must be known at generation time."""
        if isinstance(v, Foreign):
            raise self.fail(f"{what} '{v.name}' is a graph input, not a constant "
                            f"(weights and parameters must be initializers or Constant nodes)")
        if isinstance(v, Dyn):
            raise self.fail(f"{what} depends on the network inputs; only constant {what}s are supported")
        if v is None:
            raise self.fail(f"{what} is missing")
        return v

    def check_no_foreign(self, args: Sequence[Optional[Value]], names: Sequence[str]) -> None:
        for v, n in zip(args, names):
            if isinstance(v, Foreign):
                raise self.fail(f"input '{n}' is a graph input, not a constant "
                                f"(weights must be initializers or Constant nodes)")

    def ints(self, v: Optional[Value], what: str) -> List[int]:
        return [int(i) for i in np.asarray(self.const(v, what)).reshape(-1)]

    def norm_axis(self, axis: int, rank: int) -> int:
        a = axis + rank if axis < 0 else axis
        if not 0 <= a < rank:
            raise self.fail(f"axis {axis} out of range for a rank-{rank} tensor")
        return a

    # -- data movement on index arrays ----------------------------------------------------
    def move(self, inputs: Sequence[Dyn], fn: Callable[[List[np.ndarray]], List[np.ndarray]]) -> List[Dyn]:
        """Apply a numpy data-movement `fn` (which sees full-rank arrays with a batch axis of 1)
        to the element positions of `inputs`; results are aliases when contiguous, else copies."""
        codes = [(q << 32) + np.arange(d.size, dtype=np.int64).reshape((1,) + d.shape)
                 for q, d in enumerate(inputs)]
        results = []
        for res in fn(codes):
            if res.ndim == 0 or res.shape[0] != 1:
                raise self.fail("the operation would mix the batch axis with the feature axes")
            flat = res.reshape(-1)
            srcs = [inputs[int(c) >> 32] for c in flat]
            bufs = tuple(s.buf for s in srcs)
            idx = np.array([s.off + (int(c) & 0xFFFFFFFF) for s, c in zip(srcs, flat)], dtype=np.int64)
            shape = tuple(int(d) for d in res.shape[1:])
            if idx.size and len(set(bufs)) == 1 and np.array_equal(idx, idx[0] + np.arange(idx.size)):
                results.append(Dyn(bufs[0], int(idx[0]), shape))
            else:
                out = self.new_buf(max(flat.size, 1))
                self.ops.append(MapOp(out, flat.size, "copy", [Operand(bufs=bufs, idx=idx)], self.node))
                results.append(Dyn(out, 0, shape))
        return results

    def alias(self, d: Dyn, shape: Tuple[int, ...]) -> Dyn:
        """Same elements, new per-sample shape (Reshape & co. that keep the batch axis)."""
        if int(np.prod(shape, dtype=np.int64)) != d.size:
            raise self.fail(f"cannot reshape {d.size} features per sample into {list(shape)}")
        return Dyn(d.buf, d.off, tuple(shape))

    # -- arithmetic -----------------------------------------------------------------------
    def elementwise(self, fn: str, args: Sequence[Value]) -> Dyn:
        """Broadcasting element-wise op with at least one Dyn argument."""
        dyn_ranks = {len(a.shape) for a in args if isinstance(a, Dyn)}
        if len(dyn_ranks) != 1:
            raise self.fail("element-wise operands with batch axes of different ranks (the batch "
                            "axis would be broadcast against a feature axis)")
        rank = 1 + dyn_ranks.pop()
        shapes = []
        for a in args:
            if isinstance(a, Dyn):
                shapes.append((1,) + a.shape)
            else:
                if a.ndim > rank:
                    raise self.fail(f"constant of shape {list(a.shape)} would broadcast the batch "
                                    f"axis into a feature axis")
                shapes.append(a.shape)
        try:
            full = np.broadcast_shapes(*shapes)
        except ValueError:
            raise self.fail(f"shapes {[list(s) for s in shapes]} do not broadcast") from None
        if full[0] != 1:
            raise self.fail(f"constant with {full[0]} rows along the batch axis")
        operands = []
        for a, s in zip(args, shapes):
            if isinstance(a, Dyn):
                pos = np.broadcast_to(np.arange(a.size).reshape(s), full).reshape(-1)
                operands.append(Operand(bufs=(a.buf,) * pos.size, idx=a.off + pos))
            else:
                operands.append(Operand(values=np.broadcast_to(np.asarray(a, float), full).reshape(-1).copy()))
        size = int(np.prod(full, dtype=np.int64))
        out = self.new_buf(max(size, 1))
        self.ops.append(MapOp(out, size, fn, operands, self.node))
        return Dyn(out, 0, tuple(int(d) for d in full[1:]))

    def linear(self, a: Dyn, w_km: np.ndarray, alpha: float, bias: Optional[np.ndarray],
               out_shape: Tuple[int, ...]) -> Dyn:
        """a (rows, K) @ w_km (K, M) * alpha + bias (M,) into a new buffer."""
        K, M = w_km.shape
        rows = a.size // K if K else 0
        out = self.new_buf(max(rows * M, 1))
        self.ops.append(LinearOp(out, rows, a.buf, a.off, np.ascontiguousarray(w_km.T, dtype=float),
                                 float(alpha), bias, self.node))
        return Dyn(out, 0, out_shape)

    # -- operators ------------------------------------------------------------------------
    def run(self, node: onnx.NodeProto, args: List[Optional[Value]]) -> List[Value]:
        """Values of the node's outputs."""
        attrs = {a.name: helper.get_attribute_value(a) for a in node.attribute}
        op = node.op_type
        if op == "Constant":
            return [self.constant(attrs)]
        self.check_no_foreign(args, node.input)
        if op == "Identity":
            return [args[0]]
        if op in _BINARY or op in _UNARY:
            return [self.arith(op, args)]
        handler = getattr(self, f"op_{op.lower()}")
        return handler(node, args, attrs)

    def constant(self, attrs: dict) -> np.ndarray:
        if "value" in attrs:
            return numpy_helper.to_array(attrs["value"])
        for key, dtype in (("value_float", np.float32), ("value_floats", np.float32),
                           ("value_int", np.int64), ("value_ints", np.int64)):
            if key in attrs:
                return np.array(attrs[key], dtype=dtype)
        raise self.fail(f"only numeric tensor constants are supported (got {sorted(attrs)})")

    def arith(self, op: str, args: List[Optional[Value]]) -> Value:
        fn = _BINARY.get(op) or _UNARY[op]
        vals = [a for a in args if a is not None]
        if all(isinstance(a, np.ndarray) for a in vals):          # constant folding
            return np.asarray(_NUMPY_FN[fn](*[np.asarray(a) for a in vals]))
        return self.elementwise(fn, vals)

    def op_gemm(self, node, args, attrs) -> List[Value]:
        alpha, beta = float(attrs.get("alpha", 1.0)), float(attrs.get("beta", 1.0))
        trans_a, trans_b = int(attrs.get("transA", 0)), int(attrs.get("transB", 0))
        a, b = args[0], args[1]
        c = args[2] if len(args) > 2 else None
        if all(isinstance(v, np.ndarray) for v in (a, b) + ((c,) if c is not None else ())):
            A = a.T if trans_a else a
            B = b.T if trans_b else b
            y = alpha * (A @ B)
            return [y + beta * c if c is not None else y]
        if not isinstance(a, Dyn):
            raise self.fail("only the first input (A) may depend on the network inputs; "
                            "B is not a constant weight")
        if trans_a:
            raise self.fail("transA=1 would transpose the batch axis")
        B = np.asarray(self.const(b, "weight B"), dtype=float)
        if c is not None and not isinstance(c, np.ndarray):
            self.const(c, "bias C")
        if len(a.shape) != 1 or B.ndim != 2:
            raise self.fail(f"Gemm needs 2-D A and B (A per sample {list(a.shape)}, B {list(B.shape)})")
        B = B.T if trans_b else B
        K, M = B.shape
        if a.shape[0] != K:
            raise self.fail(f"A has {a.shape[0]} features but B has {K} rows")
        bias = None
        if c is not None:
            C = np.asarray(c, dtype=float)
            try:
                full = np.broadcast_shapes((1, M), C.shape)
            except ValueError:
                full = None
            if full != (1, M):
                raise self.fail(f"bias C of shape {list(C.shape)} does not broadcast to [1, {M}]")
            bias = (beta * np.broadcast_to(C, (1, M))).reshape(-1)   # ORT scales C by beta first
        return [self.linear(a, B, alpha, bias, (M,))]

    def op_matmul(self, node, args, attrs) -> List[Value]:
        a, b = args[0], args[1]
        if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
            return [np.matmul(a, b)]
        if not isinstance(a, Dyn):
            raise self.fail("only the first input (A) may depend on the network inputs; "
                            "B is not a constant weight")
        B = np.asarray(self.const(b, "weight B"), dtype=float)
        if len(a.shape) < 1:
            raise self.fail("A is 1-D along the batch axis (MatMul would contract the batch)")
        if B.ndim not in (1, 2):
            raise self.fail(f"weight B must be 1-D or 2-D, got shape {list(B.shape)}")
        K = a.shape[-1]
        if B.shape[0] != K:
            raise self.fail(f"A has {K} features but B has {B.shape[0]} rows")
        if B.ndim == 1:
            return [self.linear(a, B.reshape(K, 1), 1.0, None, a.shape[:-1])]
        return [self.linear(a, B, 1.0, None, a.shape[:-1] + (B.shape[1],))]

    def op_concat(self, node, args, attrs) -> List[Value]:
        axis = int(attrs.get("axis", 0))
        vals = [a for a in args if a is not None]
        if all(isinstance(a, np.ndarray) for a in vals):
            return [np.concatenate(vals, axis=axis)]
        if not all(isinstance(a, Dyn) for a in vals):
            raise self.fail("constants concatenated with batch tensors are not supported")
        rank = 1 + len(vals[0].shape)
        if any(1 + len(v.shape) != rank for v in vals):
            raise self.fail("Concat inputs of different ranks")
        if self.norm_axis(axis, rank) == 0:
            raise self.fail("Concat along the batch axis")
        return self.move(vals, lambda cs: [np.concatenate(cs, axis=axis)])

    def op_split(self, node, args, attrs) -> List[Value]:
        x = args[0]
        n = len(node.output)
        sizes = None
        if len(args) > 1 and args[1] is not None:
            sizes = self.ints(args[1], "split sizes")
        elif "split" in attrs:
            sizes = [int(s) for s in attrs["split"]]
        full = x.shape if isinstance(x, np.ndarray) else (1,) + x.shape
        axis = self.norm_axis(int(attrs.get("axis", 0)), len(full))
        if isinstance(x, Dyn) and axis == 0:
            raise self.fail("Split along the batch axis")
        dim = full[axis]
        if sizes is None:
            n_parts = int(attrs.get("num_outputs", n))
            chunk = -(-dim // n_parts)
            sizes = [chunk] * (n_parts - 1) + [dim - chunk * (n_parts - 1)]
        if sum(sizes) != dim or len(sizes) != n or min(sizes) < 0:
            raise self.fail(f"split sizes {sizes} do not fit dimension {dim} into {n} outputs")
        cuts = list(np.cumsum(sizes)[:-1])
        if isinstance(x, np.ndarray):
            return list(np.split(x, cuts, axis=axis))
        return self.move([x], lambda cs: np.split(cs[0], cuts, axis=axis))

    def op_slice(self, node, args, attrs) -> List[Value]:
        x = args[0]
        if self.opset < 10:
            starts, ends = list(attrs["starts"]), list(attrs["ends"])
            axes = list(attrs.get("axes", range(len(starts))))
            steps = [1] * len(starts)
        else:
            starts = self.ints(args[1], "starts")
            ends = self.ints(args[2], "ends")
            axes = self.ints(args[3], "axes") if len(args) > 3 and args[3] is not None else list(range(len(starts)))
            steps = self.ints(args[4], "steps") if len(args) > 4 and args[4] is not None else [1] * len(starts)
        rank = x.ndim if isinstance(x, np.ndarray) else 1 + len(x.shape)
        index = [slice(None)] * rank
        for s, e, a, st in zip(starts, ends, axes, steps):
            a = self.norm_axis(a, rank)
            if st == 0:
                raise self.fail("Slice step 0")
            if a == 0 and isinstance(x, Dyn):
                if not (s == 0 and e >= _BIG_END and st == 1):
                    raise self.fail("Slice on the batch axis (only a full [0:end] slice is allowed)")
                continue
            index[a] = slice(s, e, st)
        if isinstance(x, np.ndarray):
            return [x[tuple(index)]]
        return self.move([x], lambda cs: [cs[0][tuple(index)]])

    def op_reshape(self, node, args, attrs) -> List[Value]:
        x = args[0]
        target = self.ints(args[1] if self.opset >= 5 else np.array(attrs["shape"]), "shape")
        if isinstance(x, np.ndarray):
            return [np.reshape(x, [x.shape[i] if t == 0 and not attrs.get("allowzero", 0) else t
                                   for i, t in enumerate(target)])]
        if attrs.get("allowzero", 0) and 0 in target:
            raise self.fail("allowzero=1 with a 0 in the shape")
        full_in = (None,) + x.shape                         # None = the batch size
        dims = [full_in[i] if t == 0 else t for i, t in enumerate(target)]
        if not dims or (dims[0] is not None and dims[0] != -1):
            raise self.fail(f"shape {target} does not keep the batch as the first axis")
        rest = dims[1:]
        if None in rest:
            raise self.fail(f"shape {target} moves the batch axis")
        if rest.count(-1) + (dims[0] == -1) > 1:
            raise self.fail(f"shape {target} has more than one -1")
        if -1 in rest:
            known = int(np.prod([d for d in rest if d != -1], dtype=np.int64))
            if known == 0 or x.size % known:
                raise self.fail(f"cannot infer the -1 in shape {target} from {x.size} features")
            rest = [x.size // known if d == -1 else d for d in rest]
        return [self.alias(x, tuple(rest))]                  # alias() checks the sizes agree

    def op_flatten(self, node, args, attrs) -> List[Value]:
        x = args[0]
        rank = x.ndim if isinstance(x, np.ndarray) else 1 + len(x.shape)
        axis = int(attrs.get("axis", 1))
        axis = axis + rank if axis < 0 else axis
        if isinstance(x, np.ndarray):
            lead = int(np.prod(x.shape[:axis], dtype=np.int64))
            return [x.reshape(lead, -1)]
        if axis == 0 or int(np.prod(x.shape[:axis - 1], dtype=np.int64)) != 1:
            raise self.fail(f"Flatten axis={attrs.get('axis', 1)} merges the batch axis with feature axes")
        return [self.alias(x, (int(np.prod(x.shape[axis - 1:], dtype=np.int64)),))]

    def _axes(self, node, args, attrs) -> Optional[List[int]]:
        if len(args) > 1 and args[1] is not None:
            return self.ints(args[1], "axes")
        return [int(a) for a in attrs["axes"]] if "axes" in attrs else None

    def op_squeeze(self, node, args, attrs) -> List[Value]:
        x, axes = args[0], self._axes(node, args, attrs)
        if isinstance(x, np.ndarray):
            return [np.squeeze(x, axis=tuple(axes)) if axes is not None else np.squeeze(x)]
        if axes is None:
            raise self.fail("Squeeze without axes (would also squeeze a batch of 1)")
        full = (None,) + x.shape
        norm = {self.norm_axis(a, len(full)) for a in axes}
        if 0 in norm:
            raise self.fail("Squeeze of the batch axis")
        if any(full[a] != 1 for a in norm):
            raise self.fail(f"Squeeze of axes {sorted(norm)} that are not of size 1 in {list(full)}")
        return [self.alias(x, tuple(d for i, d in enumerate(full) if i > 0 and i not in norm))]

    def op_unsqueeze(self, node, args, attrs) -> List[Value]:
        x, axes = args[0], self._axes(node, args, attrs)
        if axes is None:
            raise self.fail("Unsqueeze without axes")
        if isinstance(x, np.ndarray):
            return [np.expand_dims(x, axis=tuple(axes))]
        out_rank = 1 + len(x.shape) + len(axes)
        norm = sorted({self.norm_axis(a, out_rank) for a in axes})
        if 0 in norm:
            raise self.fail("Unsqueeze in front of the batch axis")
        dims = iter(x.shape)
        shape = tuple(1 if i in norm else next(dims) for i in range(1, out_rank))
        return [self.alias(x, shape)]


def _input_shape(vi: onnx.ValueInfoProto) -> Tuple[int, ...]:
    """Per-sample shape of a network input: () for [N], (1,) for [N, 1]."""
    t = vi.type.tensor_type
    if not vi.type.HasField("tensor_type") or t.elem_type not in _FLOAT_TYPES:
        raise UnsupportedOnnx(f"graph input '{vi.name}' must be a float or double tensor")
    if not t.HasField("shape") or len(t.shape.dim) not in (1, 2):
        raise UnsupportedOnnx(f"graph input '{vi.name}' must have shape [N] or [N, 1]")
    if len(t.shape.dim) == 2:
        d = t.shape.dim[1]
        if not d.HasField("dim_value") or d.dim_value != 1:
            raise UnsupportedOnnx(f"graph input '{vi.name}' must be [N, 1]; its feature axis is "
                                  f"{d.dim_param or d.dim_value or '?'} (dynamic or wider shapes are not supported)")
        return (1,)
    return ()


def _check_names(kind: str, got: Sequence[str], want: Sequence[str]) -> None:
    if sorted(got) != sorted(want) or len(set(got)) != len(got):
        raise UnsupportedOnnx(f"graph {kind}s must be exactly {tuple(want)}; the model has {tuple(got)}")


def load_network(path: Union[str, Path], input_names: Sequence[str] = DEFAULT_INPUTS,
                 output_names: Sequence[str] = DEFAULT_OUTPUTS) -> OnnxNet:
    """Read and check an ONNX model and interpret it as single-sample vector operations.
    `in[i]` / `out[i]` of the C code follow the order of `input_names` / `output_names`."""
    path = Path(path)
    data = path.read_bytes()
    try:
        model = onnx.load_model_from_string(data)
        onnx.checker.check_model(model)
    except Exception as exc:                  # DecodeError, ValidationError: not a usable model
        raise UnsupportedOnnx(f"{path.name} is not a valid ONNX model: {exc}") from exc
    g = model.graph
    opset = next((o.version for o in model.opset_import if o.domain in ("", "ai.onnx")), None)
    if opset is None:
        raise UnsupportedOnnx("the model imports no default-domain (ai.onnx) opset")

    values: Dict[str, Value] = {t.name: numpy_helper.to_array(t) for t in g.initializer}
    graph_inputs = [vi for vi in g.input if vi.name not in values]    # initializers may be listed as inputs
    got = [vi.name for vi in graph_inputs]
    missing = [n for n in input_names if n not in got]
    if missing or len(set(got)) != len(got):
        _check_names("input", got, input_names)
    _check_names("output", [vi.name for vi in g.output], output_names)
    position = {n: i for i, n in enumerate(input_names)}
    for vi in graph_inputs:
        if vi.name in position:
            values[vi.name] = Dyn("in", position[vi.name], _input_shape(vi))
        else:
            values[vi.name] = Foreign(vi.name)    # refused when used (or at the end, if unused)

    interp = _Interpreter(opset)
    for k, node in enumerate(g.node):
        interp.node = _describe(node, k)
        if node.domain not in ("", "ai.onnx"):
            raise UnsupportedOnnx(_unsupported_op_message(node, k, f"operator domain '{node.domain}' is not supported"))
        if node.op_type not in SUPPORTED_OPS:
            raise UnsupportedOnnx(_unsupported_op_message(node, k, f"operator {node.op_type} is not supported"))
        args = [values[n] if n else None for n in node.input]
        try:
            results = interp.run(node, args)
        except UnsupportedOnnx:
            raise
        except (ValueError, IndexError, KeyError, TypeError) as exc:    # malformed parameters
            raise interp.fail(f"cannot interpret ({type(exc).__name__}: {exc})") from exc
        for name, val in zip(node.output, results):
            if name:
                values[name] = val

    extra = [vi.name for vi in graph_inputs if vi.name not in position]
    if extra:
        _check_names("input", got, input_names)
    outputs = []
    for name in output_names:
        v = values[name]
        if not isinstance(v, Dyn):
            raise UnsupportedOnnx(f"graph output '{name}' does not depend on the network inputs")
        if v.size != 1:
            raise UnsupportedOnnx(f"graph output '{name}' has {v.size} features per sample; each output "
                                  f"must be [N, 1] or [N]")
        outputs.append((v.buf, v.off))
    ops, buffers = _prune(interp.ops, interp.buffers, outputs)
    return OnnxNet(path=path, sha256=hashlib.sha256(data).hexdigest(), input_names=tuple(input_names),
                   output_names=tuple(output_names), ops=ops, buffers=buffers, outputs=outputs,
                   opset=opset, graph_ops=[n.op_type for n in g.node])


def _prune(ops: List[Op], buffers: Dict[str, int], outputs: List[Tuple[str, int]]) -> Tuple[List[Op], Dict[str, int]]:
    """Drop ops whose buffer no output depends on (every buffer is written by one op)."""
    needed = {b for b, _ in outputs}
    kept: List[Op] = []
    for op in reversed(ops):
        if op.out in needed:
            kept.append(op)
            needed |= op.reads()
    kept.reverse()
    return kept, {b: n for b, n in buffers.items() if b in needed}


# ---------------------------------------------------------------------------------- C emission
def c_double(v: float, paren: bool = False) -> str:
    """A C double literal that round-trips exactly (%.17g); negatives in parentheses if `paren`
    (for use inside expressions)."""
    v = float(v)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        s = "INFINITY" if v > 0 else "-INFINITY"
        return f"({s})" if paren and v < 0 else s
    s = "%.17g" % v
    if not any(ch in s for ch in ".eE"):
        s += ".0"
    return f"({s})" if paren and s.startswith("-") else s


def _c_ident(name: str) -> str:
    return re.sub(r"\W", "_", name)


def _c_comment(text: str) -> str:
    """Text that cannot end or nest a C comment."""
    return " ".join(text.replace("*/", "* /").replace("/*", "/ *").split())


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _uniform(values: np.ndarray) -> bool:
    """All elements bitwise equal (so -0.0 and 0.0, or different NaNs, are told apart)."""
    bits = np.ascontiguousarray(values, dtype=np.float64).view(np.int64)
    return bool(np.all(bits == bits[0]))


_C_EXPR = {
    "copy": "{0}", "add": "{0} + {1}", "sub": "{0} - {1}", "mul": "{0} * {1}", "div": "{0} / {1}",
    "tanh": "tanh({0})", "relu": "({0} > 0.0 ? {0} : 0.0)", "exp": "exp({0})",
    # accurate on both sides and free of overflow in exp()
    "sigmoid": "({0} >= 0.0 ? 1.0 / (1.0 + exp(-{0})) : exp({0}) / (1.0 + exp({0})))",
}


class _Emitter:
    """C text of the IR: weight arrays (file scope, static const) and the function body."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.arrays: List[str] = []
        self.names: set = set()

    def array_name(self, node: str, what: str) -> str:
        m = re.search(r"'(.*)'", node)
        base = f"{self.prefix}_{_c_ident(m.group(1) if m else node)}_{what}"
        name, k = base, 1
        while name in self.names:
            k += 1
            name = f"{base}{k}"
        self.names.add(name)
        return name

    def add_array(self, name: str, values: np.ndarray, comment: str) -> None:
        if values.ndim == 1:
            body = self._rows([values], "    ")
            decl = f"static const double {name}[{values.size}] = {{\n{body}\n}};"
        else:
            rows = ",\n".join("    {" + ", ".join(c_double(v) for v in r) + "}" for r in values)
            decl = f"static const double {name}[{values.shape[0]}][{values.shape[1]}] = {{\n{rows}\n}};"
        self.arrays.append(f"/* {_c_comment(comment)} */\n{decl}")

    @staticmethod
    def _rows(rows: Sequence[np.ndarray], indent: str) -> str:
        text = []
        for r in rows:
            vals = [c_double(v) for v in r]
            for i in range(0, len(vals), 4):
                text.append(indent + ", ".join(vals[i:i + 4]) + ",")
        return "\n".join(text)

    def emit_map(self, op: MapOp) -> List[str]:
        lines = [f"    /* {_c_comment(op.node)}: {op.fn} -> {op.out}[{op.size}] */"]
        consts: Dict[int, str] = {}
        for k, a in enumerate(op.args):
            if a.is_const and not _uniform(a.values):
                name = self.array_name(op.node, f"c{k}")
                self.add_array(name, a.values, f"{op.node}: operand {k} of {op.fn}")
                consts[k] = name
        for start, n in self._segments(op):
            def ref(k: int, a: Operand) -> str:
                if a.is_const:
                    if k not in consts:
                        return c_double(a.values[0], paren=True)
                    return f"{consts[k]}[{_index(start, n)}]"
                return f"{a.bufs[start]}[{_index(int(a.idx[start]), n)}]"
            expr = _C_EXPR[op.fn].format(*[ref(k, a) for k, a in enumerate(op.args)])
            stmt = f"{op.out}[{_index(start, n)}] = {expr};"
            if n == 1:
                lines.append(f"    {stmt}")
            else:
                lines.append(f"    for (int i = 0; i < {n}; ++i)")
                lines.append(f"        {stmt}")
        return lines

    @staticmethod
    def _segments(op: MapOp) -> List[Tuple[int, int]]:
        """Maximal runs [start, start+n) where every array operand reads consecutive elements
        of one buffer, so each run is one loop."""
        segs: List[Tuple[int, int]] = []
        start = 0
        for i in range(1, op.size + 1):
            if i < op.size and all(a.is_const or (a.bufs[i] == a.bufs[start]
                                                  and a.idx[i] == a.idx[start] + (i - start))
                                   for a in op.args):
                continue
            segs.append((start, i - start))
            start = i
        return segs

    def emit_linear(self, op: LinearOp) -> List[str]:
        M, K = op.weight.shape
        w = self.array_name(op.node, "w")
        self.add_array(w, op.weight, f"{op.node}: weights [{M} outputs][{K} inputs]")
        b = None
        if op.bias is not None:
            b = self.array_name(op.node, "b")
            self.add_array(b, op.bias, f"{op.node}: bias [{M}]")
        lines = [f"    /* {_c_comment(op.node)}: {op.out}[{op.size}] = {op.a_buf}[{op.rows}x{K}] * W^T"
                 + (f" * {c_double(op.alpha, paren=True)}" if op.alpha != 1.0 else "") + (" + b */" if b else " */")]
        ind = "    "
        if op.rows > 1:
            lines.append(f"    for (int r = 0; r < {op.rows}; ++r) {{")
            ind = "        "
        a_idx = _offset_expr(op.a_off, f"r * {K} + k" if op.rows > 1 else "k")
        o_idx = f"r * {M} + j" if op.rows > 1 else "j"
        acc = f"{c_double(op.alpha, paren=True)} * acc" if op.alpha != 1.0 else "acc"
        lines += [
            f"{ind}for (int j = 0; j < {M}; ++j) {{",
            f"{ind}    double acc = 0.0;",
            f"{ind}    for (int k = 0; k < {K}; ++k)",
            f"{ind}        acc += {op.a_buf}[{a_idx}] * {w}[j][k];",
            f"{ind}    {op.out}[{o_idx}] = {acc}" + (f" + {b}[j];" if b else ";"),
            f"{ind}}}",
        ]
        if op.rows > 1:
            lines.append("    }")
        return lines


def _offset_expr(off: int, var: str) -> str:
    return f"{off} + {var}" if off else var


def _index(base: int, n: int) -> str:
    """Index of element base (n == 1) or base + i inside a loop (n > 1)."""
    return str(base) if n == 1 else _offset_expr(base, "i")


def _header_comment(net: OnnxNet, file_name: str) -> str:
    io = _c_comment(f"({', '.join(net.input_names)}) -> ({', '.join(net.output_names)})")
    return (f"/* {file_name}: GENERATED by neurocosim.fmubuild.onnx_to_c from {_c_comment(net.path.name)}\n"
            f" * (SHA-256 {net.sha256}).\n * DO NOT EDIT: regenerate from the ONNX file instead.\n"
            f" * Network {io}; graph operators: {', '.join(net.graph_ops)}.\n */\n")


def generate_c(net: OnnxNet, prefix: str = "nn", resource_name: Optional[str] = None) -> Tuple[str, str]:
    """(header text, source text) of `<prefix>_forward` for the network (C99, no globals but
    static const weight arrays, needs only libm)."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix):
        raise ValueError(f"prefix {prefix!r} is not a C identifier")
    P = prefix.upper()
    hname = f"{prefix}_net.h"
    quoted = lambda names: "{ " + ", ".join(_c_string(n) for n in names) + " }"
    h = [_header_comment(net, hname),
         f"#ifndef {P}_NET_H", f"#define {P}_NET_H", "",
         f"#define {P}_N_IN {net.n_in}", f"#define {P}_N_OUT {net.n_out}",
         "/* SHA-256 (hex) of the bytes of the .onnx file this code was generated from */",
         f'#define {P}_ONNX_SHA256 "{net.sha256}"', f"#define {P}_ONNX_FILE {_c_string(resource_name or net.path.name)}", "",
         "/* variable names in the order of in[] and out[] (initializers for const char *const arrays) */",
         f"#define {P}_INPUT_NAMES {quoted(net.input_names)}",
         f"#define {P}_OUTPUT_NAMES {quoted(net.output_names)}"]
    h += [f"#define {P}_IN_{_c_ident(n)} {i}" for i, n in enumerate(net.input_names)]
    h += [f"#define {P}_OUT_{_c_ident(n)} {i}" for i, n in enumerate(net.output_names)]
    h += ["",
          "/* One evaluation of the network: in[] -> out[] in the orders above, in the units of the",
          " * ONNX graph (the scaling is part of it). Returns 0. */",
          f"int {prefix}_forward(const double in[{P}_N_IN], double out[{P}_N_OUT]);", "",
          f"#endif /* {P}_NET_H */", ""]

    em = _Emitter(prefix)
    body: List[str] = []
    for op in net.ops:
        body.append(f"    double {op.out}[{net.buffers[op.out]}];")
        body += em.emit_map(op) if isinstance(op, MapOp) else em.emit_linear(op)
    if not any("in" in op.reads() for op in net.ops):
        body.insert(0, "    (void)in;")
    body += [f"    out[{k}] = {b}[{i}];" for k, (b, i) in enumerate(net.outputs)]
    src = [_header_comment(net, f"{prefix}_net.c"), "#include <math.h>", "",
           f'#include "{hname}"', ""]
    src += [a + "\n" for a in em.arrays]
    src += [f"int {prefix}_forward(const double in[{P}_N_IN], double out[{P}_N_OUT])", "{",
            *body, "    return 0;", "}", ""]
    return "\n".join(h), "\n".join(src)


def write_c(onnx_path: Union[str, Path], out_dir: Union[str, Path], prefix: str = "nn",
            input_names: Sequence[str] = DEFAULT_INPUTS, output_names: Sequence[str] = DEFAULT_OUTPUTS,
            resource_name: Optional[str] = None) -> List[Path]:
    """Generate `<prefix>_net.h` and `<prefix>_net.c` in out_dir from an ONNX file with the given
    graph inputs and outputs (default: the column nets'); return both paths. `resource_name` is the
    file name the FMU keeps the net under in resources/ (default: the file's own name)."""
    header, source = generate_c(load_network(onnx_path, input_names, output_names), prefix, resource_name)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{prefix}_net.h", out_dir / f"{prefix}_net.c"]
    for p, text in zip(paths, (header, source)):
        p.write_text(text)
    return paths


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Manual use: python -m neurocosim.fmubuild.onnx_to_c NET.onnx OUT_DIR [--prefix nn]."""
    ap = argparse.ArgumentParser(description="Generate plain C99 from an ONNX network.")
    ap.add_argument("onnx", type=Path, help="the .onnx file")
    ap.add_argument("out_dir", type=Path, help="directory for <prefix>_net.h / <prefix>_net.c")
    ap.add_argument("--prefix", default="nn", help="C name prefix (default: nn)")
    args = ap.parse_args(argv)
    for p in write_c(args.onnx, args.out_dir, args.prefix):
        print(p)


if __name__ == "__main__":
    main()
