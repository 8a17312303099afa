"""The steady-state inverse network NN⁻¹: (F, z, x_D, x_B) → (L, V) (S1 §2.1–2.2, §3.3).

A fully connected n_in-n_hid-n_out feedforward net with tanh on the hidden AND the output
neurons and one bias neuron (+1) feeding every hidden and output node ([S1 Eqs.
2.2–2.5]). The weights live in one flat vector in the source's numbering (S1 §2.2, Fig. 2.3):

    for each hidden node j:  bias→h_j, x_1→h_j, …, x_n_in→h_j
    for each output node k:  bias→o_k, h_1→o_k, …, h_n_hid→o_k

so k = (n_in+1)·n_hid + (n_hid+1)·n_out (37 for 4-5-2). Inputs and outputs are scaled linearly
to ±1 on their training ranges, s = 2(v−min)/(max−min) − 1 (S1 §2.2; docs/sources.md D6); the outputs
may optionally be scaled to ±`output_scale` (the ±0.9 variant). Inputs are never clipped, so
the tanh output layer bounds L and V for any input (tanh on both layers, S1 §2.2). Not in the
source: `output_scaling = "log"` scales ln(v) on ln(min)..ln(max) instead of v, for positive
outputs whose training values span orders of magnitude (GMC_ETA's net B: L, V near minimum reflux
at a low efficiency); the output is then exp of the linearly unscaled value, still inside the range.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

DEFAULT_INPUT_NAMES: Tuple[str, ...] = ("F", "z", "xD", "xB")
DEFAULT_INPUT_UNITS: Tuple[str, ...] = ("lbmol/h", "1", "1", "1")
DEFAULT_OUTPUT_NAMES: Tuple[str, ...] = ("L", "V")
DEFAULT_OUTPUT_UNITS: Tuple[str, ...] = ("lbmol/h", "lbmol/h")

WEIGHT_LAYOUT = (
    "flat vector, S1 Fig. 2.3 numbering: for each hidden node j=1..n_hidden: [bias->h_j, x_1->h_j, "
    "..., x_n_in->h_j]; then for each output node k=1..n_out: [bias->o_k, h_1->o_k, ..., "
    "h_n_hidden->o_k]; tanh on hidden and output neurons; bias neuron output +1"
)


def weight_count(n_in: int, n_hidden: int, n_out: int) -> int:
    """k = (n_in + 1)·n_hid + (n_hid + 1)·n_out  [S1 Eq. 2.1]."""
    return (n_in + 1) * n_hidden + (n_hidden + 1) * n_out


def _as_ranges(ranges: Any, n: int, what: str) -> np.ndarray:
    arr = np.asarray(ranges, dtype=float)
    if arr.shape != (n, 2):
        raise ValueError(f"{what} ranges must have shape ({n}, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr[:, 1] <= arr[:, 0]):
        raise ValueError(f"{what} ranges need finite min < max for every variable: {arr.tolist()}")
    return arr


@dataclass
class InverseNet:
    """A tanh–tanh feedforward network with ±1 min–max scaling (S1 §2.2).

    `weights` is the flat vector in the S1 Fig. 2.3 numbering; `input_ranges` / `output_ranges`
    are (n, 2) arrays of (min, max) in engineering units used for the scaling.
    `output_scale` = 1 is the faithful ±1 output scaling, 0.9 the optional variant.
    """

    n_in: int
    n_hidden: int
    n_out: int
    weights: np.ndarray
    input_ranges: np.ndarray
    output_ranges: np.ndarray
    input_names: Tuple[str, ...] = DEFAULT_INPUT_NAMES
    input_units: Tuple[str, ...] = DEFAULT_INPUT_UNITS
    output_names: Tuple[str, ...] = DEFAULT_OUTPUT_NAMES
    output_units: Tuple[str, ...] = DEFAULT_OUTPUT_UNITS
    output_scale: float = 1.0
    output_activation: str = "tanh"      # "tanh" (the column nets, S1 §2.2) or "linear" (NARX, S3 §3.1)
    output_scaling: str = "linear"       # "linear" (S1 §2.2) or "log" (ln v scaled on ln min..ln max)
    info: Dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.weights = np.array(self.weights, dtype=float).reshape(-1)
        if self.weights.size != self.n_weights:
            raise ValueError(f"{self.n_in}-{self.n_hidden}-{self.n_out} net needs "
                             f"{self.n_weights} weights, got {self.weights.size}")
        self.input_ranges = _as_ranges(self.input_ranges, self.n_in, "input")
        self.output_ranges = _as_ranges(self.output_ranges, self.n_out, "output")
        self.input_names = tuple(self.input_names)
        self.input_units = tuple(self.input_units)
        self.output_names = tuple(self.output_names)
        self.output_units = tuple(self.output_units)
        for names, n, what in ((self.input_names, self.n_in, "input names"),
                               (self.input_units, self.n_in, "input units"),
                               (self.output_names, self.n_out, "output names"),
                               (self.output_units, self.n_out, "output units")):
            if len(names) != n:
                raise ValueError(f"{what}: expected {n}, got {len(names)}")
        if not 0.0 < self.output_scale <= 1.0:
            raise ValueError("output_scale must lie in (0, 1]")
        if self.output_activation not in ("tanh", "linear"):
            raise ValueError(f"output_activation must be 'tanh' or 'linear', got {self.output_activation!r}")
        if self.output_scaling not in ("linear", "log"):
            raise ValueError(f"output_scaling must be 'linear' or 'log', got {self.output_scaling!r}")
        if self.output_scaling == "log" and not np.all(self.output_ranges > 0.0):
            raise ValueError(f"output_scaling 'log' needs positive output ranges, got {self.output_ranges.tolist()}")

    # ----------------------------------------------------------------- construction
    @classmethod
    def create(cls, n_in: int, n_hidden: int, n_out: int, input_ranges: Any, output_ranges: Any,
               weights: Any = None, **kwargs: Any) -> "InverseNet":
        """A net with zero weights unless `weights` is given; names/units default to F,z,xD,xB → L,V
        only for the 4-?-2 shape (generic x1…, y1… otherwise)."""
        if n_in != 4 or n_out != 2:
            kwargs.setdefault("input_names", tuple(f"x{i + 1}" for i in range(n_in)))
            kwargs.setdefault("input_units", ("1",) * n_in)
            kwargs.setdefault("output_names", tuple(f"y{i + 1}" for i in range(n_out)))
            kwargs.setdefault("output_units", ("1",) * n_out)
        k = weight_count(n_in, n_hidden, n_out)
        w = np.zeros(k) if weights is None else weights
        return cls(n_in, n_hidden, n_out, w, input_ranges, output_ranges, **kwargs)

    @property
    def n_weights(self) -> int:
        return weight_count(self.n_in, self.n_hidden, self.n_out)

    # ----------------------------------------------------------------- weight views
    def unpack(self, weights: np.ndarray | None = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(W1 (n_hid, n_in), b1 (n_hid,), W2 (n_out, n_hid), b2 (n_out,)) from the flat vector."""
        w = self.weights if weights is None else np.asarray(weights, dtype=float)
        nh1 = (self.n_in + 1) * self.n_hidden
        hid = w[:nh1].reshape(self.n_hidden, self.n_in + 1)
        out = w[nh1:].reshape(self.n_out, self.n_hidden + 1)
        return hid[:, 1:], hid[:, 0], out[:, 1:], out[:, 0]

    @staticmethod
    def pack(W1: np.ndarray, b1: np.ndarray, W2: np.ndarray, b2: np.ndarray) -> np.ndarray:
        """Inverse of `unpack`: the flat vector in the S1 Fig. 2.3 numbering."""
        hid = np.column_stack([np.asarray(b1, float), np.asarray(W1, float)])
        out = np.column_stack([np.asarray(b2, float), np.asarray(W2, float)])
        return np.concatenate([hid.reshape(-1), out.reshape(-1)])

    # ----------------------------------------------------------------- scaling
    def scale_inputs(self, X: Any) -> np.ndarray:
        """s = 2(v − min)/(max − min) − 1 per column; deliberately NOT clipped (S1 §5.2.1: targets may leave the range)."""
        X = self._as_matrix(X, self.n_in)
        lo, hi = self.input_ranges[:, 0], self.input_ranges[:, 1]
        return 2.0 * (X - lo) / (hi - lo) - 1.0

    def scaled_output_ranges(self) -> Tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of the quantity the outputs are linearly scaled on: v, or ln v for log scaling."""
        r = np.log(self.output_ranges) if self.output_scaling == "log" else self.output_ranges
        return r[:, 0], r[:, 1]

    def scale_outputs(self, Y: Any) -> np.ndarray:
        Y = self._as_matrix(Y, self.n_out)
        lo, hi = self.scaled_output_ranges()
        if self.output_scaling == "log":
            with np.errstate(divide="ignore", invalid="ignore"):
                Y = np.log(Y)
        return self.output_scale * (2.0 * (Y - lo) / (hi - lo) - 1.0)

    def unscale_outputs(self, S: np.ndarray) -> np.ndarray:
        lo, hi = self.scaled_output_ranges()
        u = lo + (np.asarray(S, float) / self.output_scale + 1.0) * 0.5 * (hi - lo)
        return np.exp(u) if self.output_scaling == "log" else u

    @staticmethod
    def _as_matrix(X: Any, n_cols: int) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X.reshape(1, -1) if X.size == n_cols else X.reshape(-1, 1)
        if X.ndim != 2 or X.shape[1] != n_cols:
            raise ValueError(f"expected an (n, {n_cols}) array, got shape {X.shape}")
        return X

    # ----------------------------------------------------------------- forward pass
    def _layers(self, Xs: np.ndarray, weights: np.ndarray | None) -> Tuple[np.ndarray, np.ndarray]:
        W1, b1, W2, b2 = self.unpack(weights)
        H = np.tanh(Xs @ W1.T + b1)          # z_j = w_j0 + Σ w_ji x_i, h_j = tanh(z_j)  [Eqs. 2.2–2.3]
        O = H @ W2.T + b2                    # o_k = w_k0 + Σ w_kj h_j, y_k = tanh(o_k)  [Eqs. 2.4–2.5]
        return H, (np.tanh(O) if self.output_activation == "tanh" else O)

    def forward_scaled(self, Xs: Any, weights: np.ndarray | None = None) -> np.ndarray:
        """Scaled inputs (n, n_in) → scaled outputs (n, n_out), each in (−1, 1)."""
        return self._layers(self._as_matrix(Xs, self.n_in), weights)[1]

    def forward(self, X: Any, weights: np.ndarray | None = None) -> np.ndarray:
        """Unscaled inputs (n, n_in) in engineering units → unscaled outputs (n, n_out)."""
        return self.unscale_outputs(self.forward_scaled(self.scale_inputs(X), weights))

    __call__ = forward

    # ----------------------------------------------------------------- derivatives
    def weight_jacobian(self, Xs: Any, weights: np.ndarray | None = None) -> np.ndarray:
        """∂(scaled outputs)/∂weights, shape (n·n_out, k), rows ordered pattern-major
        (row p·n_out + j is output j of pattern p), columns in the S1 Fig. 2.3 numbering.

        Back-propagated analytic derivatives, the allowed modification of [S1 B.3]."""
        Xs = self._as_matrix(Xs, self.n_in)
        W1, _, W2, _ = self.unpack(weights)
        H, Y = self._layers(Xs, weights)
        n, ni, nh, no = Xs.shape[0], self.n_in, self.n_hidden, self.n_out
        dY = self._output_slope(Y)                              # tanh' at the output  [Eq. A.2]
        dH = 1.0 - H * H                                        # tanh' at the hidden layer
        J = np.zeros((n, no, self.n_weights))
        # Hidden block: ∂y_k/∂w_{j,i} = dY_k · W2_kj · dH_j · [1, x_i]
        g = dY[:, :, None] * W2[None, :, :] * dH[:, None, :]    # (n, no, nh)
        Xb = np.column_stack([np.ones(n), Xs])                  # (n, ni+1), bias first
        J[:, :, : nh * (ni + 1)] = (g[:, :, :, None] * Xb[:, None, None, :]).reshape(n, no, -1)
        # Output block: only output k's own weights, ∂y_k/∂w_{k,j} = dY_k · [1, h_j]
        Hb = np.column_stack([np.ones(n), H])                   # (n, nh+1)
        base = nh * (ni + 1)
        for k in range(no):
            J[:, k, base + k * (nh + 1): base + (k + 1) * (nh + 1)] = dY[:, k, None] * Hb
        return J.reshape(n * no, self.n_weights)

    def _output_slope(self, Y: np.ndarray) -> np.ndarray:
        """d(output)/d(output activation's argument): tanh' = 1 − y², or 1 for a linear output."""
        return 1.0 - Y * Y if self.output_activation == "tanh" else np.ones_like(Y)

    def input_jacobian(self, X: Any) -> np.ndarray:
        """∂outputs/∂inputs in engineering units, shape (n, n_out, n_in); e.g. [:, 0, 2] = ∂L/∂x_D
        and [:, 1, 3] = ∂V/∂x_B (the gains of S1 §7.3)."""
        X = self._as_matrix(X, self.n_in)
        W1, _, W2, _ = self.unpack()
        H, Y = self._layers(self.scale_inputs(X), None)
        # chain rule: scaled-output sensitivity, times the two linear scalings
        ds = (self._output_slope(Y)[:, :, None] * W2[None]) @ ((1.0 - H * H)[:, :, None] * W1[None])
        in_gain = 2.0 / (self.input_ranges[:, 1] - self.input_ranges[:, 0])            # ds_in/dv_in
        lo, hi = self.scaled_output_ranges()
        out_gain = 0.5 * (hi - lo) / self.output_scale                                   # du/ds_out
        if self.output_scaling == "log":                                                  # v = exp(u)
            out_gain = out_gain[None, :] * self.unscale_outputs(Y)
        return ds * np.broadcast_to(out_gain, (X.shape[0], self.n_out))[:, :, None] * in_gain[None, None, :]

    # ----------------------------------------------------------------- serialisation
    def to_dict(self) -> Dict[str, Any]:
        """JSON-able description; floats survive a JSON round trip exactly (repr)."""
        return {
            "format": "neurocosim.InverseNet/1",
            "n_in": self.n_in, "n_hidden": self.n_hidden, "n_out": self.n_out,
            "activation": f"tanh (hidden), {self.output_activation} (output)",
            "output_activation": self.output_activation,
            "output_scaling": self.output_scaling,
            "weight_layout": WEIGHT_LAYOUT,
            "weights": [float(v) for v in self.weights],
            "input_names": list(self.input_names), "input_units": list(self.input_units),
            "output_names": list(self.output_names), "output_units": list(self.output_units),
            "input_ranges": self.input_ranges.tolist(), "output_ranges": self.output_ranges.tolist(),
            "output_scale": float(self.output_scale),
            "info": dict(self.info),
        }

    @classmethod
    def from_dict(cls, d: Dict[str, Any]) -> "InverseNet":
        return cls(
            n_in=int(d["n_in"]), n_hidden=int(d["n_hidden"]), n_out=int(d["n_out"]),
            weights=np.asarray(d["weights"], dtype=float),
            input_ranges=np.asarray(d["input_ranges"], dtype=float),
            output_ranges=np.asarray(d["output_ranges"], dtype=float),
            input_names=tuple(d.get("input_names", DEFAULT_INPUT_NAMES)),
            input_units=tuple(d.get("input_units", DEFAULT_INPUT_UNITS)),
            output_names=tuple(d.get("output_names", DEFAULT_OUTPUT_NAMES)),
            output_units=tuple(d.get("output_units", DEFAULT_OUTPUT_UNITS)),
            output_scale=float(d.get("output_scale", 1.0)),
            output_activation=str(d.get("output_activation", "tanh")),
            output_scaling=str(d.get("output_scaling", "linear")),
            info=dict(d.get("info", {})),
        )

    def copy(self, weights: np.ndarray | None = None) -> "InverseNet":
        d = self.to_dict()
        if weights is not None:
            d["weights"] = np.asarray(weights, dtype=float)
        return InverseNet.from_dict(d)

    def output_bounds(self) -> np.ndarray:
        """(n_out, 2): the range every output stays inside for ANY input (tanh is bounded);
        equals `output_ranges` for the faithful ±1 scaling (S1 §2.2). A linear output layer is
        bounded too, by Σ|w| of its hidden layer's tanh outputs."""
        if self.output_activation == "linear":
            _, _, W2, b2 = self.unpack()
            reach = np.abs(W2).sum(axis=1)
            return np.column_stack([self.unscale_outputs(b2 - reach), self.unscale_outputs(b2 + reach)])
        return np.column_stack([self.unscale_outputs(-np.ones(self.n_out)),
                                self.unscale_outputs(np.ones(self.n_out))])


def mean_net(nets: Sequence["InverseNet"]) -> "InverseNet":
    """The mean of nets with a linear output layer as one net: their hidden layers side by side, the output
    weights divided by their number — exactly the members' mean output (the output scaling is affine). The
    members must share inputs, outputs, ranges and scaling; the mean keeps the first member's names and info."""
    nets = list(nets)
    if not nets:
        raise ValueError("mean_net needs at least one net")
    first = nets[0]
    for n in nets:
        if n.output_activation != "linear" or n.output_scaling != "linear":
            raise ValueError("mean_net: the mean of a tanh output layer or of log-scaled outputs is not a net of "
                             f"the same form; got output_activation {n.output_activation!r}, output_scaling "
                             f"{n.output_scaling!r}")
        if (n.n_in, n.n_out, n.output_scale) != (first.n_in, first.n_out, first.output_scale) or not (
                np.array_equal(n.input_ranges, first.input_ranges) and np.array_equal(n.output_ranges, first.output_ranges)):
            raise ValueError("mean_net: the members differ in inputs, outputs, ranges or output scaling")
    parts = [n.unpack() for n in nets]
    W1 = np.vstack([p[0] for p in parts])
    b1 = np.concatenate([p[1] for p in parts])
    W2 = np.hstack([p[2] for p in parts]) / len(nets)
    b2 = np.mean([p[3] for p in parts], axis=0)
    d = first.to_dict()
    d.update(n_hidden=W1.shape[0], weights=InverseNet.pack(W1, b1, W2, b2))
    return InverseNet.from_dict(d)


def weight_labels(n_in: int, n_hidden: int, n_out: int) -> List[str]:
    """Human-readable names of the flat weights, w1 first: e.g. 'bias->h1', 'x1->h1', …"""
    labels: List[str] = []
    for j in range(1, n_hidden + 1):
        labels += [f"bias->h{j}"] + [f"x{i}->h{j}" for i in range(1, n_in + 1)]
    for k in range(1, n_out + 1):
        labels += [f"bias->o{k}"] + [f"h{j}->o{k}" for j in range(1, n_hidden + 1)]
    return labels


def ranges_from_data(A: Sequence[Sequence[float]]) -> np.ndarray:
    """(n_cols, 2) min/max of each column (the default ranges of docs/sources.md D6: the factorial design spans
    the Table 3.1 operating ranges)."""
    A = np.asarray(A, dtype=float)
    if A.ndim == 1:
        A = A.reshape(-1, 1)
    return np.column_stack([A.min(axis=0), A.max(axis=0)])
