"""Interfaces of the column controller FMUs: GMC_NN (Generic Model Control with the steady-state
inverse net, S1 Ch. V), PI_FF (two PI loops with static feedforward, S1 §6.1), NN_MBC (S1 §8.4.2)
and GMC_ETA (the efficiency-adaptive GMC, S1 §8.4.8: nets eta_estimator.onnx, inverse_eta.onnx). Model files in
fmus/controller; the net's C is generated from the ONNX file, which also travels in
resources/inverse.onnx (checked by SHA-256 at instantiation).

    neurocosim build --only GMC_NN_LabColumn          # around fmus/models/LabColumn/inverse.onnx
    neurocosim build-gmc --onnx my.onnx --column LabColumn --name MyGMC   # around a user's net

Shared interface (exact names): inputs xD, xB, F, z (measured), xD_sp, xB_sp, auto (Boolean);
outputs L, V (lbmol/h); GMC_NN also xD_ss, xB_ss (the steady-state targets it gives the net).
"""
from __future__ import annotations

import hashlib
import math
import uuid
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

import onnx

from ..nn.onnx_export import FORMAT, from_onnx, metadata_props
from .fmu_builder import BUILD_DIR, FMUS_DIR, FmuSources, generated_dir
from .onnx_to_c import write_c
from .variables import FmuModel, Variable

CTRL_DIR = FMUS_DIR / "controller"
MODELS_DIR = FMUS_DIR / "models"
CTRL_NXS = 16                  # ctrl_common.h (gmc_nn.c and pi_ff.c _Static_assert the totals)
GMC_NXS = CTRL_NXS + 10        # gmc_law.h (gmc_nn.c)
PI_NXS = CTRL_NXS + 4          # pi_ff.c
CONTROL_INTERVAL = 60.0        # s, docs/sources.md D7 (the controllers' communication step)

# docs/sources.md D7 (GMC starting tuning, reference filters = the average open-loop time constants T,
# start-up target guesses = Table 3.1 compositions), D8 (Ziegler-Nichols PI detuned by the
# starting factor f = 0.5, static feedforward constants), Table 3.1 MV ranges, Tables 6.1/6.2
# open-loop start (manual) moves.
# crossCoupling (gmc_law.h moves()): lab 0.75, high purity 0.75, on both together with logOffsetD 0.002 (below).
# logOffsetD 0.002 (the x_D loop's GMC law in the shifted log ratio, gmc_law.h to_law; the source's mole
# fractions at 0) on the lab column too: with w 0.75, lab stress runs in control of 50 on seeds 1/2/3 48/47/48 ->
# 49/49/48 (0.01: 49/48/49), GMC_NN_ratio 47/47/49 -> 49/48/49; on seeds 4/5, drawn after the choice, 48/47 -> 49/50
# and 47/47 -> 50/50. In mole fractions a fallen x_D asked for targets beyond 1 (1.25 in seed 1's run 29), which
# held the moves at the net's corner for hours; in the log ratio the target stays below 1 + c (docs/results.md).
# Before crossCoupling (w = 1) the log ratio did not help the lab (c 0.05 / 0.02: 34/50 against 35).
# The column's steady-state gain is ill-conditioned (lab RGA lambda11 = 78 at F 0.31 lbmol/h, x_D 0.94, x_B
# 0.04), so the determinant of the net's inverse J = d(L, V)/d(xD_ss, xB_ss) is a small difference of two large
# products; the lab net has it of the wrong sign in 14 % of its training box, and there the plant gain times the
# full inverse has a negative eigenvalue (-1.3 at that point): the targets run off along it (docs/results.md).
# With w, det = J11 J22 - w^2 J12 J21 keeps the design model's sign over the whole lab box for w <= 0.97. Lab
# stress suite, seeds 1-4: GMC_NN 35/39/37/37 of 50 runs in control at 1, 48/47/48/48 at 0.75 (0.7-0.95 alike).
# High purity: w <= 0.57 would be needed. w alone (0.75: 11/12/15 of 50 stress runs on seeds 1-3 against
# 9/7/12 at 1) or logOffsetD 0.002 alone (the x_D loop's law in the shifted log ratio, gmc_law.h to_law: 16/9/11)
# gain little; together, w 0.75 and logOffsetD 0.002 hold 16/13/17 and, on seed 4 drawn after the choice,
# 21 against 9. The single seeded S1 Table 6.4 run then loses its 35-h and 45-h windows, but over 20 seeds
# (`neurocosim sweep --test 6.4`) the feed-composition window is held in 13/20 against 11/20 at w 1 in mole
# fractions, and all Table 6.4 windows in 88 against 86 of 100 (docs/results.md).
CONTROLLER_DEFAULTS: Dict[str, Dict[str, float]] = {
    "LabColumn": dict(K1D=2.0, K2D=4.6, K1B=2.0, K2B=3.4, tauRD=0.218, tauRB=0.290,
                      Lmin=0.0321, Lmax=2.243, Vmin=0.0832, Vmax=2.166, L_manual=0.26, V_manual=0.37,
                      xD_ss_guess=0.92, xB_ss_guess=0.025, targetMargin=1.0, gainFloor=0.25, targetBox=-1.0, clampFeed=0.0, splitCorridor=-1.0, logOffsetD=0.002, logOffsetB=0.0,
                      crossCoupling=0.75,
                      KcD=0.5 * 1.0, tauID=0.167, KcB=0.5 * -1.65, tauIB=0.167,
                      F0=0.35, z0=0.3, L0=0.132, V0=0.243, kLz=0.394, kVz=0.784,
                      xD=0.92, xB=0.025, F=0.35, z=0.3),
    "HighPurityColumn": dict(K1D=2.0, K2D=0.83, K1B=2.0, K2B=2.7, tauRD=1.20, tauRB=0.369,
                             Lmin=132.82, Lmax=263.64, Vmin=180.06, Vmax=375.09, L_manual=180.0, V_manual=258.0,
                             xD_ss_guess=0.999, xB_ss_guess=0.001, targetMargin=1.0, gainFloor=0.25, targetBox=-1.0, clampFeed=0.0, splitCorridor=-1.0, logOffsetD=0.002, logOffsetB=0.0,
                             crossCoupling=0.75,
                             KcD=0.5 * 1217.0, tauID=0.63, KcB=0.5 * -4104.0, tauIB=0.26,
                             F0=800.0, z0=0.12, L0=180.0, V0=258.0, kLz=695.0, kVz=1213.0,
                             xD=0.999, xB=0.001, F=800.0, z=0.12),
}


def controller_guid(identifier: str, variables: List[Variable], blobs: List[bytes]) -> str:
    digest = hashlib.sha256(identifier.encode())
    digest.update(repr([(v.name, v.causality, v.variability, v.type, v.start, v.min, v.max)
                        for v in variables]).encode())
    for blob in blobs:
        digest.update(blob)
    return "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"


def common_variables(d: Dict[str, float]) -> List[Variable]:
    """The interface both controllers share, with the column's defaults."""
    V = Variable
    span_L, span_V = d["Lmax"] - d["Lmin"], d["Vmax"] - d["Vmin"]
    return [
        V("time", "independent", "continuous", unit="s", description="Simulation time"),
        V("xD", "input", "continuous", start=d["xD"], unit="mol/mol",
          description="Measured distillate composition (after filter/analyzer); not clipped"),
        V("xB", "input", "continuous", start=d["xB"], unit="mol/mol",
          description="Measured bottoms composition (after filter/analyzer); not clipped"),
        V("F", "input", "continuous", start=d["F"], unit="lbmol/h", description="Measured feed rate"),
        V("z", "input", "continuous", start=d["z"], unit="mol/mol", description="Measured feed composition"),
        V("xD_sp", "input", "continuous", start=d["xD"], unit="mol/mol", description="Operator setpoint of xD"),
        V("xB_sp", "input", "continuous", start=d["xB"], unit="mol/mol", description="Operator setpoint of xB"),
        V("auto", "input", "discrete", type="Boolean", start=0.0,
          description="Automatic (true) or manual (false); false -> true is the bumpless switch-on"),
        V("L", "output", "discrete", unit="lbmol/h",
          description="Reflux move, held over the controller interval (computed from the inputs at its start)"),
        V("V", "output", "discrete", unit="lbmol/h", description="Boilup move, held over the controller interval"),
        V("xD_ref", "local", "discrete", unit="mol/mol", description="Reference trajectory of the xD setpoint"),
        V("xB_ref", "local", "discrete", unit="mol/mol", description="Reference trajectory of the xB setpoint"),
        V("L_atBound", "output", "discrete", type="Boolean",
          description="True while L sat at a bound over the last interval: its range or rate limit (GMC: or "
                      "the net's output bound); its integral action is then held in that direction"),
        V("V_atBound", "output", "discrete", type="Boolean", description="True while V sat at a bound"),
        V("xD_op", "local", "discrete", unit="mol/mol",
          description="Operator setpoint of xD in effect: xD_sp in automatic, the measurement in manual; the "
                      "performance metrics score against it"),
        V("xB_op", "local", "discrete", unit="mol/mol", description="Operator setpoint of xB in effect"),
        V("tauRD", "parameter", "fixed", start=d["tauRD"], unit="h", min=0.0,
          description="Time constant of the xD reference trajectory, which starts at the measurement at "
                      "switch-on and moves toward xD_sp (S1 Ch. V: the average open-loop time constant)"),
        V("tauRB", "parameter", "fixed", start=d["tauRB"], unit="h", min=0.0,
          description="Time constant of the xB setpoint reference filter"),
        V("Lmin", "parameter", "fixed", start=d["Lmin"], unit="lbmol/h", description="Lower limit of L"),
        V("Lmax", "parameter", "fixed", start=d["Lmax"], unit="lbmol/h", description="Upper limit of L"),
        V("Vmin", "parameter", "fixed", start=d["Vmin"], unit="lbmol/h", description="Lower limit of V"),
        V("Vmax", "parameter", "fixed", start=d["Vmax"], unit="lbmol/h", description="Upper limit of V"),
        V("dLmax", "parameter", "fixed", start=span_L, unit="lbmol/h", min=0.0,
          description="Largest change of L per controller interval (default: the whole range, no rate limit)"),
        V("dVmax", "parameter", "fixed", start=span_V, unit="lbmol/h", min=0.0,
          description="Largest change of V per controller interval (default: no rate limit)"),
        V("L_manual", "parameter", "tunable", start=d["L_manual"], unit="lbmol/h",
          description="Reflux while auto is false (Tables 6.1-6.4 open-loop start)"),
        V("V_manual", "parameter", "tunable", start=d["V_manual"], unit="lbmol/h",
          description="Boilup while auto is false"),
        V("tauFFlead", "parameter", "fixed", start=0.0, unit="h", min=0.0,
          description="Lead of the optional dynamic compensation of F and z (Fig. 6.3; 0: off)"),
        V("tauFFlag", "parameter", "fixed", start=0.0, unit="h", min=0.0,
          description="Lag of the optional dynamic compensation of F and z (0: off; S1 Fig. 6.3, lab: 0.283 h)"),
    ]


def gmc_variables(d: Dict[str, float]) -> List[Variable]:
    V = Variable
    return common_variables(d) + [
        V("xD_ss", "output", "discrete", unit="mol/mol",
          description="Steady-state target given to the net for xD (Eq. 5.14; not clipped)"),
        V("xB_ss", "output", "discrete", unit="mol/mol", description="Steady-state target for xB (Eq. 5.15)"),
        V("intD", "local", "discrete", unit="h", description="Integral of (xD_ref - xD) dt since switch-on (mf h; with "
                                                              "logOffsetD > 0 of the log ratios' difference, h)"),
        V("intB", "local", "discrete", unit="h", description="Integral of (xB_ref - xB) dt since switch-on (mf h; with "
                                                              "logOffsetB > 0 of the log ratios' difference, h)"),
        V("biasD", "local", "discrete", unit="mol/mol", description="Bias b_xD of Eq. 5.12, taken at switch-on (with "
                                                                    "logOffsetD > 0 a difference of log ratios)"),
        V("biasB", "local", "discrete", unit="mol/mol", description="Bias b_xB of Eq. 5.13, taken at switch-on (with "
                                                                    "logOffsetB > 0 a difference of log ratios)"),
        V("K1D", "parameter", "fixed", start=d["K1D"], unit="1", description="GMC proportional constant, xD loop"),
        V("K2D", "parameter", "fixed", start=d["K2D"], unit="1/h", description="GMC integral constant, xD loop"),
        V("K1B", "parameter", "fixed", start=d["K1B"], unit="1", description="GMC proportional constant, xB loop"),
        V("K2B", "parameter", "fixed", start=d["K2B"], unit="1/h", description="GMC integral constant, xB loop"),
        V("xD_ss_guess", "parameter", "fixed", start=d["xD_ss_guess"], unit="mol/mol",
          description="First guess of the start-up target xD_ss0 (solved so that the net gives the manual L, V)"),
        V("xB_ss_guess", "parameter", "fixed", start=d["xB_ss_guess"], unit="mol/mol",
          description="First guess of the start-up target xB_ss0"),
        V("targetMargin", "parameter", "fixed", start=d["targetMargin"], unit="1", min=0.0,
          description="How far (in widths of the net's training range) the start-up targets may lie outside "
                      "that range (beyond, the saturated net gives spurious inverse solutions)"),
        V("gainFloor", "parameter", "fixed", start=d["gainFloor"], unit="1", min=0.0,
          description="Conditional integration: an integral is held while it pushes its target away from the "
                      "centre of the net's training range where the net's diagonal gain (dL/dxD_ss, dV/dxB_ss) "
                      "is below this fraction of its gain at the centre (the saturated net no longer answers)"),
        V("targetBox", "parameter", "fixed", start=d["targetBox"], unit="1",
          description="The targets xD_ss, xB_ss are kept in the net's training range widened by this many range "
                      "widths (stretched to hold the switch-on targets); at its edge, at an MV range limit or the "
                      "net's output bound the whole target is held and the integral back-calculated; < 0: not "
                      "limited (the source's form, S1 §5.2.1)"),
        V("splitCorridor", "parameter", "fixed", start=d["splitCorridor"], unit="1",
          description="The moves' distillate V - L is kept within (1 +- this) times the material balance's at the "
                      "references and the measured feed, F (z - xB_ref) / (xD_ref - xB_ref), by moving L and V "
                      "apart or together (the difference between the net's move and the applied counts as a bound "
                      "for the integrals); < 0: not limited (the source's form)"),
        V("clampFeed", "parameter", "fixed", start=d["clampFeed"], unit="1", min=0.0, max=1.0,
          description="1: the net is evaluated at F, z clamped to its training ranges (with F_ref > 0 the F / F_ref "
                      "scaling outside stays), not at its extrapolation; 0: at the measured F, z (the source)"),
        V("logOffsetD", "parameter", "fixed", start=d["logOffsetD"], unit="mol/mol", min=0.0,
          description="> 0: the xD loop's GMC law (error, integral, bias, target) runs in the shifted log ratio "
                      "ln((x + c) / (1 - x + c)) of xD with c this offset; 0: in mole fractions (the source, "
                      "S1 Eqs. 5.12-5.15)"),
        V("logOffsetB", "parameter", "fixed", start=d["logOffsetB"], unit="mol/mol", min=0.0,
          description="The same for the xB loop"),
        V("crossCoupling", "parameter", "fixed", start=d["crossCoupling"], unit="1", min=0.0, max=1.0,
          description="1: both targets enter the net together, (L, V) = NN(F, z, xD_ss, xB_ss) (the source, "
                      "S1 Eq. 5.11); 0: each loop's target moves only its own MV, L = NN_L(F, z, xD_ss, xB_a), "
                      "V = NN_V(F, z, xD_a, xB_ss), with the other input at its anchor x_a (the target "
                      "without feedback, bias + reference); between: that share of the other target's "
                      "feedback"),
        V("F_ref", "parameter", "fixed", start=0.0, unit="lbmol/h", min=0.0,
          description="Ratio feedforward around the net: > 0 evaluates the net at F = F_ref and scales its L, V "
                      "by F_f/F_ref (exact at constant tray efficiency, S1 §8.4.7); 0: the net takes F (the source)"),
    ]


def pi_ff_variables(d: Dict[str, float]) -> List[Variable]:
    V = Variable
    return common_variables(d) + [
        V("L_ff", "local", "discrete", unit="lbmol/h", description="Static feedforward part of L"),
        V("V_ff", "local", "discrete", unit="lbmol/h", description="Static feedforward part of V"),
        V("KcD", "parameter", "fixed", start=d["KcD"], unit="lbmol/h",
          description="Proportional gain of the xD-L loop, (lbmol/h) per mf (ZN x 0.5, docs/sources.md D8)"),
        V("tauID", "parameter", "fixed", start=d["tauID"], unit="h", min=1e-9, description="Integral time, xD-L loop"),
        V("KcB", "parameter", "fixed", start=d["KcB"], unit="lbmol/h",
          description="Proportional gain of the xB-V loop, (lbmol/h) per mf (negative: reverse acting)"),
        V("tauIB", "parameter", "fixed", start=d["tauIB"], unit="h", min=1e-9, description="Integral time, xB-V loop"),
        V("F0", "parameter", "fixed", start=d["F0"], unit="lbmol/h", min=1e-12, description="Feedforward base feed rate"),
        V("z0", "parameter", "fixed", start=d["z0"], unit="mol/mol", description="Feedforward base feed composition"),
        V("L0", "parameter", "fixed", start=d["L0"], unit="lbmol/h", description="Feedforward base reflux"),
        V("V0", "parameter", "fixed", start=d["V0"], unit="lbmol/h", description="Feedforward base boilup"),
        V("kLz", "parameter", "fixed", start=d["kLz"], unit="lbmol/h",
          description="Reflux feedforward gain on z, (lbmol/h) per mf (docs/sources.md D8)"),
        V("kVz", "parameter", "fixed", start=d["kVz"], unit="lbmol/h",
          description="Boilup feedforward gain on z, (lbmol/h) per mf"),
    ]


def _own_net(onnx_path: Path):
    """(net, metadata) of a net our exporter wrote (its format, ranges and metadata known); None for a
    net from elsewhere."""
    model = onnx.load_model(str(onnx_path), load_external_data=False)
    return from_onnx(model) if metadata_props(model).get("format") == FORMAT else None


def target_ranges(onnx_path: Path, column: str) -> Tuple[Tuple[float, float], Tuple[float, float], str]:
    """The (xD, xB) ranges the GMC's target search and gain checks are scaled by: the training
    ranges written by our exporter, or, for a net from elsewhere (any ONNX with inputs F, z, xD,
    xB), the column's Table 3.1 operating ranges; and the column the net says it models."""
    from ..steady.column import STEADY_COLUMNS

    own = _own_net(onnx_path)
    if own is not None:
        net, meta = own
        ranges = dict(zip(net.input_names, net.input_ranges))
        xd, xb = ranges["xD"], ranges["xB"]
        named = str(meta.get("column", column))
    else:
        xd, xb = STEADY_COLUMNS[column].ranges["xD"], STEADY_COLUMNS[column].ranges["xB"]
        named = column
    return (float(xd[0]), float(xd[1])), (float(xb[0]), float(xb[1])), named


def _trained_ranges(onnx_path: Path, side: str, names: Tuple[str, str]) -> Tuple[Tuple[float, float], ...]:
    """The ranges our exporter records for two of the net's inputs or outputs (side "input" /
    "output"); unbounded for a net from elsewhere."""
    own = _own_net(onnx_path)
    if own is None:
        return (-math.inf, math.inf), (-math.inf, math.inf)
    net = own[0]
    ranges = dict(zip(getattr(net, f"{side}_names"), getattr(net, f"{side}_ranges")))
    return tuple(tuple(map(float, ranges[n])) for n in names)


def output_bounds(onnx_path: Path) -> Tuple[Tuple[float, float], Tuple[float, float]]:
    """The (L, V) bounds of the net's outputs: the training outputs' ranges our exporter writes (a
    tanh output layer scaled on them cannot leave them); unbounded for a net from elsewhere."""
    return _trained_ranges(onnx_path, "output", ("L", "V"))


def feed_ranges(onnx_path: Path) -> Tuple[Tuple[float, float], Tuple[float, float]]:
    """The (F, z) training ranges of the net; unbounded for a net from elsewhere (the GMC's
    clampFeed then changes nothing)."""
    return _trained_ranges(onnx_path, "input", ("F", "z"))


DET_GRID = 9                   # points per input of the grid determinant_check evaluates (9^4)


def determinant_check(onnx_path: Path) -> Optional[Tuple[float, float]]:
    """The GMC's integral-stability hazard of an inverse net (docs/results.md, "The GMC's cross-coupling"):
    the share of a grid over its training box where det d(L, V)/d(xD_ss, xB_ss) >= 0 (a column's is < 0:
    there plant gain x inverse gets a negative eigenvalue), and the largest crossCoupling w <= 1 at which
    the partial inverse's det = J11 J22 - w^2 J12 J21 stays < 0 wherever the diagonal gains have their
    signs. None for a net without our training ranges."""
    import itertools

    import numpy as np

    own = _own_net(onnx_path)
    if own is None:
        return None
    net = own[0]
    o, i = net.output_names.index, net.input_names.index

    def products(points_per_input: Callable[[float, float], np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
        grid = np.array(list(itertools.product(*(points_per_input(lo, hi) for lo, hi in net.input_ranges))))
        J = net.input_jacobian(grid)
        return J[:, o("L"), i("xD")] * J[:, o("V"), i("xB")], J[:, o("L"), i("xB")] * J[:, o("V"), i("xD")]

    # the share over the cells' centres (a volume share of the box), w over the grid with its edges
    diag, cross = products(lambda lo, hi: lo + (np.arange(DET_GRID) + 0.5) / DET_GRID * (hi - lo))
    wrong = float(np.mean(diag - cross >= 0))
    diag, cross = products(lambda lo, hi: np.linspace(lo, hi, DET_GRID))
    fixable = (diag < 0) & (cross < 0)           # only there does det = diag - w^2 cross turn positive with w
    w_max = min(1.0, float(np.sqrt(np.min(diag[fixable] / cross[fixable])))) if fixable.any() else 1.0
    return wrong, w_max


def _c_double(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else ("(-INFINITY)" if v < 0 else "INFINITY")


GMC_FILES = (CTRL_DIR / "gmc_nn.c", CTRL_DIR / "gmc_law.h", CTRL_DIR / "ctrl_common.h", CTRL_DIR / "nn_resource.h")


def gmc_law_defines(inverse: Path, column: str) -> Dict[str, str]:
    """The C constants gmc_law.h needs from an inverse net (F, z, xD, xB) -> (L, V): its target box,
    output bounds (and whether its outputs are log-scaled) and feed ranges (GMC_NN, GMC_ETA)."""
    own = _own_net(inverse)
    log_out = own is not None and own[0].output_scaling == "log"
    (xd_lo, xd_hi), (xb_lo, xb_hi), _ = target_ranges(inverse, column)
    (l_lo, l_hi), (v_lo, v_hi) = output_bounds(inverse)
    (f_lo, f_hi), (z_lo, z_hi) = feed_ranges(inverse)
    return {"GMC_XD_LO": repr(float(xd_lo)), "GMC_XD_HI": repr(float(xd_hi)),
            "GMC_XB_LO": repr(float(xb_lo)), "GMC_XB_HI": repr(float(xb_hi)),
            "GMC_L_LO": _c_double(l_lo), "GMC_L_HI": _c_double(l_hi),
            "GMC_V_LO": _c_double(v_lo), "GMC_V_HI": _c_double(v_hi),
            "GMC_F_LO": _c_double(f_lo), "GMC_F_HI": _c_double(f_hi),
            "GMC_Z_LO": _c_double(z_lo), "GMC_Z_HI": _c_double(z_hi), "GMC_OUT_LOG": "1" if log_out else "0"}


def gmc_model(column: str, onnx_path: Path, identifier: Optional[str] = None) -> FmuModel:
    d = CONTROLLER_DEFAULTS[column]
    ident = identifier or f"GMC_NN_{column}"
    named = target_ranges(onnx_path, column)[2]
    variables = gmc_variables(d)
    blobs = [Path(onnx_path).read_bytes()] + [p.read_bytes() for p in GMC_FILES]
    return FmuModel(identifier=ident,
                    description=f"Generic Model Control with the steady-state inverse net {Path(onnx_path).name} "
                                f"({named}), xD-L / xB-V (S1 §5.2)",
                    guid=controller_guid(ident, variables, blobs), variables=variables, stop_time=216000.0,
                    step_size=CONTROL_INTERVAL, n_states=GMC_NXS, n_work=0,
                    c_defines=gmc_law_defines(onnx_path, column), sources=["gmc_nn.c"])


def gmc_sources(work_dir: Path = BUILD_DIR, column: str = "LabColumn", onnx: Optional[Path] = None,
                identifier: Optional[str] = None) -> FmuSources:
    """GMC_NN around `onnx` (default: the committed net of the column)."""
    onnx_path = Path(onnx) if onnx else MODELS_DIR / column / "inverse.onnx"
    gen_dir = generated_dir(work_dir, identifier or f"GMC_NN_{column}")
    write_c(onnx_path, gen_dir, prefix="nn", resource_name="inverse.onnx")    # refuses a net it cannot run
    model = gmc_model(column, onnx_path, identifier)
    return FmuSources(model=model, model_files=list(GMC_FILES),
                      generated_dir=gen_dir, resources={"inverse.onnx": onnx_path.read_bytes()})


def pi_ff_model(identifier: str = "PI_FF") -> FmuModel:
    variables = pi_ff_variables(CONTROLLER_DEFAULTS["LabColumn"])
    blobs = [p.read_bytes() for p in (CTRL_DIR / "pi_ff.c", CTRL_DIR / "ctrl_common.h")]
    return FmuModel(identifier=identifier,
                    description="Two PI loops (xD-L, xB-V, velocity form, anti-windup, bumpless) with static "
                                "feedforward from F and z, no decouplers (S1 §6.1); lab-column defaults",
                    guid=controller_guid(identifier, variables, blobs), variables=variables, stop_time=216000.0,
                    step_size=CONTROL_INTERVAL, n_states=PI_NXS, n_work=0, sources=["pi_ff.c"])


def pi_ff_sources(work_dir: Path = BUILD_DIR) -> FmuSources:
    model = pi_ff_model()
    gen_dir = generated_dir(work_dir, model.identifier)
    return FmuSources(model=model, model_files=[CTRL_DIR / "pi_ff.c", CTRL_DIR / "ctrl_common.h"],
                      generated_dir=gen_dir)


def pi_ff_parameters(column: str) -> Dict[str, float]:
    """Start values that turn the PI_FF FMU (lab defaults) into the column's controller."""
    d = CONTROLLER_DEFAULTS[column]
    out = {v.name: d[v.name] for v in pi_ff_variables(d)          # in interface order: stable files
           if v.causality in ("parameter", "input") and v.name != "auto" and v.name in d}
    out.update(xD_sp=d["xD"], xB_sp=d["xB"], dLmax=d["Lmax"] - d["Lmin"], dVmax=d["Vmax"] - d["Vmin"])
    return out


# ---- NN_MBC: constrained NN model-based control (S1 §8.4.2, Fig. 8.1, Eq. 8.1)
MBC_NXS = CTRL_NXS + 13        # nn_mbc.c
MBC_INPUTS = ("F", "z", "LF", "VF")       # experiments/columns/forward_nets.py
MBC_OUTPUTS = ("lxD", "lxB")
# eta: equal weight of the two CVs' log-odds; the model lags: the average open-loop time constants
# (the reference filters' defaults, docs/sources.md D7); moveWeight 10: where the lab net is near singular
# (high x_D with high x_B) a lighter weight turns measurement noise into L + V swings of the whole range
# (`neurocosim stress --column LabColumn --runs 20 --seed 1`: 17/20 runs in control at 1e-3 and 1, 20/20 at 10,
# 30 and 100, the median ISE rising with it); netMargin 0.3: chosen when the high-purity net still had the
# inverse nets' data, whose V/F the plant's moves exceeded (HP stress, 20 runs: 3/20 in control and 75/100
# windows at 0.1, 5/20 and 82 at 0.2, 4/20 and 86 at 0.3; the lab the same at all three); the high-purity
# column has 0 now (MBC_COLUMN); docs/nn-mbc.md. The high-purity column's moveWeight is 1000
# (CONTROLLER_DEFAULTS): its net's wider range widens the span the moves are scaled by, and its log-odds
# targets are noisier (HP stress, 50 runs: 9/50 in control at 10, 32/50 at 1000, 34/50 at 3000; docs/nn-mbc.md).
# impurityFloor 0.1: a measured impurity below a tenth of the reference's counts as a tenth (nn_mbc.c meas_logit)
MBC_DEFAULTS = dict(eta=0.5, moveWeight=10.0, maxIterations=30, netMargin=0.3, residualTol=0.05, impurityFloor=0.1,
                    feedforwardMoves=0.0)
# NN_MBC's own defaults where they differ from the column's GMC law (CONTROLLER_DEFAULTS) and MBC_DEFAULTS.
# High purity, chosen on the stress suite (`neurocosim stress --column HighPurityColumn --seed 1`, 50 runs) and
# checked on --seed 2 (docs/nn-mbc.md): feedforwardMoves on — the weight had held V back for an hour after a
# feed step (32 → 34/50 in control alone); K1B 1 — the forward net's x_B gains are 1/3 to 1/6 of the plant's
# at the nominal point, so the x_B loop acts several times harder than K1B says; moveWeight 500 with it
# (39/50; K1B 1.5: 37/50, moveWeight 300: 38/50, 1000: 38/50); netMargin 0 — the forward data cover the stress
# range now (steady/forward_data.py), and 30 % of the L/F width beyond it the net's x_D log-odds run to 18-32
# (x_D = 1 - 1e-8 ... 1e-14), a spurious optimum the solve settled on with L pinned at the widened edge for
# hours (runs 0 and 42: 39 -> 40/50, every run that needs no bound riding held; --seed 2: 40 -> 41/50;
# netMargin 0.1: 40 and 40, 0.2: 39). The lab keeps MBC_DEFAULTS: its weight of 10 hardly damps the
# feedforward (feedforwardMoves on: 49/50 against 50/50, the median ISEs the same), and its net comes from
# the inverse nets' design data, narrower than its stress range (netMargin 0: 46/50 against 50/50).
MBC_COLUMN: Dict[str, Dict[str, float]] = {
    "LabColumn": {},
    "HighPurityColumn": dict(K1B=1.0, moveWeight=500.0, feedforwardMoves=1.0, netMargin=0.0),
}


def nn_mbc_defaults(column: str) -> Dict[str, float]:
    """The start values NN_MBC_<column> is built with: the column's GMC law, MBC_DEFAULTS, MBC_COLUMN."""
    return {**CONTROLLER_DEFAULTS[column], **MBC_DEFAULTS, **MBC_COLUMN[column]}


def nn_mbc_variables(d: Dict[str, float]) -> List[Variable]:
    V = Variable
    return common_variables(d) + [
        V("xD_ss", "output", "discrete", unit="mol/mol",
          description="Steady-state target of xD from the GMC reference law (S1 Eq. 5.14), before the bias"),
        V("xB_ss", "output", "discrete", unit="mol/mol", description="Steady-state target of xB (S1 Eq. 5.15)"),
        V("xD_pred", "output", "discrete", unit="mol/mol",
          description="The forward net's xD at the moves applied, through the model lag (bias = measured - this)"),
        V("xB_pred", "output", "discrete", unit="mol/mol", description="The forward net's xB prediction"),
        V("solveResidual", "output", "discrete", unit="1",
          description="Norm of the log-odds residual of Eq. 8.1 at the solution (0: targets met; > 0: unreachable "
                      "within the limits, the constrained least-squares optimum is applied)"),
        V("inputMultiplicity", "output", "discrete", type="Boolean",
          description="True while det d(xD, xB)/d(L, V) of the net at the solution has the other sign than at the "
                      "centre of its training range (input multiplicity, S1 §8.4.2; logged on the first occurrence)"),
        V("solveIterations", "local", "discrete", unit="1", description="LM iterations used in the last interval"),
        V("detJ", "local", "discrete", unit="1",
          description="det of the net's Jacobian (log-odds per lbmol/h)^2 at the solution"),
        V("intD", "local", "discrete", unit="h",
          description="Integral of (xD_ref - xD) dt since switch-on (mf h; log-odds h with lawSpace = 1)"),
        V("intB", "local", "discrete", unit="h", description="Integral of (xB_ref - xB) dt since switch-on"),
        V("lawSpace", "parameter", "fixed", type="Integer", start=1.0, min=0, max=1,
          description="Where the GMC reference law acts: 0 on the mole fractions (S1 Eqs. 5.14/5.15), 1 on their "
                      "log-odds ln(x/(1-x)) (targets stay inside (0, 1) at high purity)"),
        V("K1D", "parameter", "fixed", start=d["K1D"], unit="1", description="GMC proportional constant, xD loop"),
        V("K2D", "parameter", "fixed", start=d["K2D"], unit="1/h", description="GMC integral constant, xD loop"),
        V("K1B", "parameter", "fixed", start=d["K1B"], unit="1", description="GMC proportional constant, xB loop"),
        V("K2B", "parameter", "fixed", start=d["K2B"], unit="1/h", description="GMC integral constant, xB loop"),
        V("tauModelD", "parameter", "fixed", start=d["tauRD"], unit="h", min=0.0,
          description="Lag of the net's xD prediction (first-order dynamic model; the bias is measured minus it)"),
        V("tauModelB", "parameter", "fixed", start=d["tauRB"], unit="h", min=0.0,
          description="Lag of the net's xB prediction"),
        V("eta", "parameter", "fixed", start=d["eta"], unit="1", min=0.0, max=1.0,
          description="Weight of xD against xB in Eq. 8.1 (S1: 0 < eta < 1), on the log-odds residuals"),
        V("moveWeight", "parameter", "fixed", start=d["moveWeight"], unit="1", min=0.0,
          description="Weight of |(L, V) - previous|^2 against the log-odds residuals, the moves in units of the "
                      "MV range or, where narrower, the net's range of L, V at the measured feed"),
        V("maxIterations", "parameter", "fixed", type="Integer", start=float(d["maxIterations"]),
          min=1, max=1000, description="LM iterations per solve at most (bounds the step time; two solves per "
                                           "interval with feedforwardMoves)"),
        V("netMargin", "parameter", "fixed", start=d["netMargin"], unit="1", min=0.0,
          description="How far (in widths of the training range of L/F, V/F) the solve may take the net outside it"),
        V("impurityFloor", "parameter", "fixed", start=d["impurityFloor"], unit="1", min=0.0, max=1.0,
          description="The measured impurity (xB, 1 - xD) enters the log-odds of the law and the bias no lower than "
                      "this fraction of the reference's (0: only the 1e-7 clip; high-purity analyser noise reaches 0)"),
        V("feedforwardMoves", "parameter", "fixed", type="Boolean", start=d["feedforwardMoves"],
          description="The move weight counts the moves from the previous ones shifted by the feed change's own "
                      "(one Newton step of the net toward its previous outputs at the new F, z): the weight "
                      "damps the feedback, not the feedforward"),
        V("residualTol", "parameter", "fixed", start=d["residualTol"], unit="1", min=0.0,
          description="Conditional integration: an integral is held while the unmet log-odds residual of its CV "
                      "exceeds this and its step would grow it"),
    ]


def forward_ranges(onnx_path: Path) -> Dict[str, Tuple[float, float]]:
    """The training ranges of the forward net's inputs (F, z, LF, VF); refuses a net from elsewhere."""
    own = _own_net(onnx_path)
    if own is None:
        raise ValueError(f"{onnx_path}: NN_MBC needs a forward net written by neurocosim train --forward "
                         f"(its input ranges bound the solve)")
    net = own[0]
    return {n: (float(a), float(b)) for n, (a, b) in zip(net.input_names, net.input_ranges)}


def nn_mbc_model(column: str, onnx_path: Path, identifier: Optional[str] = None) -> FmuModel:
    d = nn_mbc_defaults(column)
    ident = identifier or f"NN_MBC_{column}"
    r = forward_ranges(onnx_path)
    variables = nn_mbc_variables(d)
    files = (CTRL_DIR / "nn_mbc.c", CTRL_DIR / "ctrl_common.h", CTRL_DIR / "nn_resource.h")
    blobs = [Path(onnx_path).read_bytes()] + [p.read_bytes() for p in files]
    defines = {f"MBC_{k}_{e}": repr(r[n][i]) for n, k in (("F", "F"), ("z", "Z"), ("LF", "LF"), ("VF", "VF"))
               for i, e in ((0, "LO"), (1, "HI"))}
    return FmuModel(identifier=ident,
                    description=f"Constrained NN model-based control with the forward steady-state net "
                                f"{Path(onnx_path).name} ({column}): GMC reference law, bias feedback, bounded "
                                f"solve of S1 Eq. 8.1 over (L, V) (S1 §8.4.2)",
                    guid=controller_guid(ident, variables, blobs), variables=variables, stop_time=216000.0,
                    step_size=CONTROL_INTERVAL, n_states=MBC_NXS, n_work=0, c_defines=defines, sources=["nn_mbc.c"])


def nn_mbc_sources(work_dir: Path = BUILD_DIR, column: str = "LabColumn", onnx: Optional[Path] = None,
                   identifier: Optional[str] = None) -> FmuSources:
    """NN_MBC around `onnx` (default: the committed forward net of the column)."""
    onnx_path = Path(onnx) if onnx else MODELS_DIR / column / "forward.onnx"
    gen_dir = generated_dir(work_dir, identifier or f"NN_MBC_{column}")
    write_c(onnx_path, gen_dir, prefix="nn", input_names=MBC_INPUTS, output_names=MBC_OUTPUTS,
            resource_name="forward.onnx")
    model = nn_mbc_model(column, onnx_path, identifier)
    return FmuSources(model=model, model_files=[CTRL_DIR / "nn_mbc.c", CTRL_DIR / "ctrl_common.h",
                                                CTRL_DIR / "nn_resource.h"],
                      generated_dir=gen_dir, resources={"forward.onnx": onnx_path.read_bytes()})


# ---- GMC_ETA: the efficiency-adaptive GMC (S1 §8.4.8): GMC_NN's law (gmc_law.h) around net B
# (F, z, xD, xB, eta) -> (L, V), the efficiency estimated on line by net A (F, z, xD, xB, L, V) -> eta
ETA_NXS = GMC_NXS + 4          # gmc_eta.c
ETA_A_INPUTS, ETA_A_OUTPUTS = ("F", "z", "xD", "xB", "L", "V"), ("eta",)     # experiments/columns/eta_nets.py
ETA_B_INPUTS, ETA_B_OUTPUTS = ("F", "z", "xD", "xB", "eta"), ("L", "V")
ETA_FILES = (CTRL_DIR / "gmc_eta.c", CTRL_DIR / "gmc_law.h", CTRL_DIR / "ctrl_common.h", CTRL_DIR / "nn_resource.h")
# tauEta: a few times the columns' slowest open-loop time constant (the reference filters' defaults,
# docs/sources.md D7), so that the estimate follows the drift (AR(1), 2 h) but not the transients, in
# which net A sees moves and compositions that are not a steady state; eta0: the design model's 0.75;
# etaGate: half the stress suite's in-control limit (lab 0.01, high purity 0.001 mf); gainFloor 0.1 (GMC_NN:
# 0.25): net B's diagonal gain over its 5-D range is less even than the 4-input net's — with 0.25 the lab's
# constant-setpoint wiring stalls the xB integral 0.013 mf short of the setpoint (tests/test_gmc_eta.py)
# crossCoupling: lab 0.9. Net B's determinant d(L, V)/d(xD_ss, xB_ss) has the wrong sign in 6-13 % of its
# box at eta 0.6-0.9 (build-gmc's determinant_check), where the full inverse's integral action diverges (as
# GMC_NN's, docs/results.md): on the lab stress suite, seeds 1/2/3, w = 1 / 0.9 / 0.75 / 0.6 hold 11/13/16,
# 41/44/46, 42/42/44 and 34/36/39 of 50 runs (held-out seeds 4/5 at 0.9: 46/45). High purity 0.25, with the
# log-ratio x_D law (below). The lab's net B before its log-scaled outputs
# stalled the constant-setpoint wiring at every w < 1 (docs/gmc-eta.md).
# logOffsetD: lab 0 (0.002 held 45/46/44 of 50 on seeds 1-3 against 46/46/46), high purity 0.002 (below).
# etaStartFromInverse: lab true. At the lab's open-loop states before switch-on (stress seed 1, 50 runs) net A
# says 0.69-0.83, while the efficiency at which net B gives the moves applied is 0.70-1.0, median 0.99 (the
# plant is purer at its moves than the design model at 0.75): 0.24 apart at the median, more than 0.1 in 46
# runs. The switch-on bias (S1 Eqs. 5.12/5.13) carries the disagreement as a composition offset, |b_xD|
# median 0.063 mf from net A's estimate, 0.040 from net B's (run 42: A's 0.81 left b_xD at +0.055, the
# targets went to 1.05 and L, V to the net's bound within the hour). Lab stress, seeds 1-5: 46/46/46/46/47
# of 50 runs in control with it, 41/44/46/46/45 without (seeds 6/7, drawn after the choice: 43/43, 42/42);
# a search within 0.1 of net A's value instead of the whole range: 40/43/47 (seeds 1/2/4); with it,
# crossCoupling 1 / 0.75: 30/35/35 and 45/43/45 (seeds 1-3).
# High purity false: 2/2 with it against 3/5 without (seeds 1/2), fewer windows in control too.
# crossCoupling: high purity 0.25, with GMC_NN's logOffsetD 0.002 there: stress runs in control, seeds 1/2/3 and
# the held-out 4, 10/14/14/16 of 50 against 3/5/3/7 with the full inverse in mole fractions (0.5: 8/12/12/12;
# 0: 9/10 on seeds 1/2); chosen on seeds 1-3 by runs in control, nothing else (docs/gmc-eta.md). The price on
# the lab: S1 Table 6.1 over 20 seeds keeps 200/200 windows, with mean ISE(x_B), ISE(x_D) in the 30-60 h
# windows 3-8 times those with net A in manual (net B's gains at its targets differ, docs/gmc-eta.md).
ETA_DEFAULTS = {"LabColumn": dict(tauEta=1.0, eta0=0.75, etaGate=0.005, gainFloor=0.1, crossCoupling=0.9,
                                  etaStartFromInverse=1.0, logOffsetD=0.0),
                "HighPurityColumn": dict(tauEta=2.0, eta0=0.75, etaGate=5e-4, gainFloor=0.1, crossCoupling=0.25,
                                         etaStartFromInverse=0.0, logOffsetD=0.002)}


def gmc_eta_variables(d: Dict[str, float], column: str = "LabColumn") -> List[Variable]:
    V = Variable
    e = ETA_DEFAULTS[column]
    return gmc_variables({**d, "gainFloor": e["gainFloor"], "crossCoupling": e["crossCoupling"],
                          "logOffsetD": e["logOffsetD"]}) + [
        V("etaHat", "output", "discrete", unit="1",
          description="Estimated Murphree tray efficiency given to the inverse net (net A through the tauEta filter)"),
        V("etaRaw", "local", "discrete", unit="1",
          description="Net A's efficiency at the measurements and the moves of the last interval, clipped to the "
                      "nets' range (before the filter)"),
        V("tauEta", "parameter", "fixed", start=e["tauEta"], unit="h", min=0.0,
          description="Time constant of the first-order filter of the efficiency estimate (0: net A's value as is)"),
        V("eta0", "parameter", "fixed", start=e["eta0"], unit="1", min=0.0, max=1.0,
          description="Start of the efficiency estimate (default: the design model's 0.75)"),
        V("etaGate", "parameter", "fixed", start=e["etaGate"], unit="mol/mol", min=0.0,
          description="In automatic the estimate is updated only while both compositions are within this of "
                      "their setpoints in effect and no MV sat at a bound (near steady state, S1 §8.4.8)"),
        V("etaStartFromInverse", "parameter", "fixed", type="Boolean", start=e["etaStartFromInverse"],
          description="In manual the raw estimate is the efficiency at which net B gives the moves being applied "
                      "at the measurements (least squares in L, V over the nets' range), so that the switch-on "
                      "bias (S1 Eqs. 5.12/5.13) holds only what the efficiency does not explain; false: net A in "
                      "manual too. In automatic net A always (S1 §8.4.8)"),
        V("etaHeld", "output", "discrete", type="Boolean",
          description="True while the efficiency estimate is held (away from the setpoints, at a bound, or "
                      "meaningless measurements)"),
    ]


def eta_nets(column: str, estimator: Optional[Path] = None, inverse: Optional[Path] = None) -> Tuple[Path, Path]:
    """The nets A and B of GMC_ETA (default: the committed ones of the column)."""
    return (Path(estimator) if estimator else MODELS_DIR / column / "eta_estimator.onnx",
            Path(inverse) if inverse else MODELS_DIR / column / "inverse_eta.onnx")


def eta_range(estimator: Path) -> Tuple[float, float]:
    """The efficiency range the nets were trained on (net A's metadata); refuses a net from elsewhere."""
    own = _own_net(estimator)
    if own is None:
        raise ValueError(f"{estimator}: GMC_ETA needs the efficiency estimator written by neurocosim train --eta "
                         f"(its efficiency range bounds the estimate)")
    lo, hi = own[1]["eta_range"]
    return float(lo), float(hi)


def gmc_eta_model(column: str, estimator: Path, inverse: Path, identifier: Optional[str] = None) -> FmuModel:
    d = CONTROLLER_DEFAULTS[column]
    ident = identifier or f"GMC_ETA_{column}"
    e_lo, e_hi = eta_range(estimator)
    variables = gmc_eta_variables(d, column)
    blobs = [Path(estimator).read_bytes(), Path(inverse).read_bytes()] + [p.read_bytes() for p in ETA_FILES]
    return FmuModel(identifier=ident,
                    description=f"Efficiency-adaptive GMC ({column}): the efficiency estimated on line by "
                                f"{Path(estimator).name}, the moves from {Path(inverse).name} at the GMC targets and "
                                f"that efficiency, xD-L / xB-V (S1 §8.4.8, §5.2)",
                    guid=controller_guid(ident, variables, blobs), variables=variables, stop_time=216000.0,
                    step_size=CONTROL_INTERVAL, n_states=ETA_NXS, n_work=0,
                    c_defines={**gmc_law_defines(inverse, column), "ETA_LO": repr(e_lo), "ETA_HI": repr(e_hi)},
                    sources=["gmc_eta.c"])


def gmc_eta_sources(work_dir: Path = BUILD_DIR, column: str = "LabColumn", estimator: Optional[Path] = None,
                    inverse: Optional[Path] = None, identifier: Optional[str] = None) -> FmuSources:
    """GMC_ETA around the nets A (estimator) and B (inverse; default: the committed ones of the column)."""
    a, b = eta_nets(column, estimator, inverse)
    gen_dir = generated_dir(work_dir, identifier or f"GMC_ETA_{column}")
    write_c(b, gen_dir, prefix="nn", input_names=ETA_B_INPUTS, output_names=ETA_B_OUTPUTS,
            resource_name="inverse_eta.onnx")
    write_c(a, gen_dir, prefix="eta", input_names=ETA_A_INPUTS, output_names=ETA_A_OUTPUTS,
            resource_name="eta_estimator.onnx")
    model = gmc_eta_model(column, a, b, identifier)
    return FmuSources(model=model, model_files=list(ETA_FILES), generated_dir=gen_dir,
                      resources={"inverse_eta.onnx": b.read_bytes(), "eta_estimator.onnx": a.read_bytes()})
