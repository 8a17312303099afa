"""Published open-loop results of the source ([S1] Ramchandran 1994, Tables 4.1–4.6, §4.4),
as read from the OCR of S1 §4.3–4.4 (docs/sources.md D14). Gains in mf per (lbmol/h) for L, V, F and mf/mf for z;
time constants and dead times in hours."""
from __future__ import annotations

from typing import Dict, Optional, Tuple

INPUTS = ("L", "V", "F", "z")

# (K_xB+, K_xB-, K_xB ave, K_xD+, K_xD-, K_xD ave) per input — Tables 4.1 and 4.2
STEADY_STATE_GAINS: Dict[str, Dict[str, Tuple[float, ...]]] = {
    "LabColumn": {
        "L": (3.03, 1.88, 2.46, 2.21, 3.93, 3.07),
        "V": (-1.50, -3.59, -2.55, -4.20, -1.36, -2.78),
        "F": (0.15, 0.79, 0.47, 0.40, 1.37, 0.89),
        "z": (1.29, 0.76, 1.03, 0.71, 1.24, 0.97),
    },
    "HighPurityColumn": {
        "L": (9.1e-4, 3.5e-4, 6.3e-4, 2.7e-4, 5.2e-3, 2.7e-3),
        "V": (-3.9e-4, -1.4e-3, -8.8e-4, -5.2e-3, -2.0e-4, -2.7e-3),
        "F": (1.7e-4, 9.3e-5, 1.3e-4, 2.7e-5, 5.0e-5, 3.9e-5),
        "z": (9.6e-1, 3.1e-1, 6.3e-1, 2.6e-1, 2.6e0, 1.4e0),
    },
}

# FOPDT models per input: (K, tau, theta) for xB and for xD — Tables 4.3 and 4.4.
# Lab dead times are not legible in the source (None).
FOPDT: Dict[str, Dict[str, Dict[str, Tuple[float, float, Optional[float]]]]] = {
    "LabColumn": {
        "L": {"xB": (2.5, 0.315, None), "xD": (3.1, 0.172, None)},
        "V": {"xB": (-2.5, 0.229, None), "xD": (-2.7, 0.186, None)},
        "F": {"xB": (1.0, 0.286, None), "xD": (0.9, 0.272, None)},
        "z": {"xB": (1.0, 0.329, None), "xD": (0.9, 0.243, None)},
    },
    "HighPurityColumn": {
        "L": {"xB": (0.00063, 0.568, 0.149), "xD": (0.00275, 0.703, 0.189)},
        "V": {"xB": (-0.00088, 0.313, 0.078), "xD": (-0.0027, 1.493, 0.282)},
        "F": {"xB": (0.00013, 0.297, 0.054), "xD": (0.000039, 0.799, 0.157)},
        "z": {"xB": (0.63, 0.297, None), "xD": (1.45, 1.811, 0.189)},
    },
}

# RGA element lambda(xD, L) — Tables 4.5 and 4.6
RGA_LAMBDA11 = {"LabColumn": 7.86, "HighPurityColumn": 3.3658}

# Worked example, lab column boilup steps (§4.4): base xD and xD, K after +10 % / -10 % V
WORKED_EXAMPLE = {"V_base": 0.243, "xD_base": 0.87615,
                  "plus": {"V": 0.2673, "xD": 0.77424, "K": -4.1938},
                  "minus": {"V": 0.2187, "xD": 0.90910, "K": -1.3560}}


# Closed-loop performance (S1 Tables 6.5–6.7): per window ending at t_end (h), the columns
# ISE(xB), ISE(xD), IAE(xB), IAE(xD), VT(V), VT(L) — un-normalised sums over 1-min samples
# (docs/sources.md D10: the form the published magnitudes imply). Keys: (test, controller) with test
# "6.1" (lab, Table 6.5), "6.2" servo, "6.3" feed rate, "6.4" feed composition (Tables 6.6/6.7).
METRIC_COLUMNS = ("ISE_xB", "ISE_xD", "IAE_xB", "IAE_xD", "VT_V", "VT_L")
_HP_COMMON = {
    "GMC_NN": [(15, 1.117e-6, 2.019e-6, 1.489e-2, 2.154e-2, 113.84, 89.80),
               (25, 2.286e-6, 1.269e-5, 3.084e-2, 6.451e-2, 214.88, 183.64)],
    "PI_FF": [(15, 2.331e-6, 9.110e-7, 2.245e-2, 1.389e-2, 1119.72, 283.77),
              (25, 3.594e-6, 5.047e-6, 3.917e-2, 4.572e-2, 1660.48, 539.19)],
}
PERFORMANCE: Dict[Tuple[str, str], list] = {
    ("6.1", "GMC_NN"): [
        (15, 1.161e-4, 1.371e-4, 1.559e-1, 1.730e-1, 0.5193, 0.5300),
        (20, 1.235e-4, 1.993e-4, 1.602e-1, 1.973e-1, 0.5869, 0.5670),
        (25, 1.291e-4, 1.227e-4, 1.672e-1, 1.647e-1, 0.5730, 0.5944),
        (30, 1.196e-4, 1.059e-4, 1.639e-1, 1.478e-1, 0.9302, 0.9596),
        (35, 6.606e-4, 4.023e-4, 2.869e-1, 2.368e-1, 1.7687, 1.8918),
        (40, 2.804e-3, 1.000e-3, 5.575e-1, 3.412e-1, 1.1883, 1.1816),
        (45, 1.107e-3, 4.440e-4, 3.727e-1, 2.629e-1, 1.3471, 1.4232),
        (50, 4.553e-4, 2.379e-4, 2.482e-1, 2.071e-1, 1.4846, 1.6371),
        (55, 4.594e-3, 4.452e-3, 6.239e-1, 6.650e-1, 1.3548, 2.6353),
        (60, 1.031e-3, 8.217e-4, 3.532e-1, 2.999e-1, 1.3746, 1.5011)],
    ("6.1", "PI_FF"): [
        (15, 1.251e-4, 5.205e-4, 1.639e-1, 3.732e-1, 0.9024, 1.3690),
        (20, 1.248e-4, 3.967e-4, 1.651e-1, 2.917e-1, 0.8914, 1.1833),
        (25, 1.640e-4, 2.704e-4, 1.852e-1, 2.395e-1, 0.9379, 1.0184),
        (30, 9.432e-4, 1.427e-3, 5.062e-1, 6.190e-1, 0.9086, 0.8570),
        (35, 1.624e-3, 1.193e-3, 5.323e-1, 5.148e-1, 1.0229, 0.9237),
        (40, 4.364e-3, 3.258e-3, 8.787e-1, 8.534e-1, 1.1243, 1.0084),
        (45, 1.746e-3, 1.520e-3, 6.250e-1, 6.410e-1, 1.0591, 0.9731),
        (50, 8.942e-4, 2.693e-4, 3.413e-1, 2.382e-1, 1.0836, 0.9931),
        (55, 1.433e-3, 8.646e-4, 4.283e-1, 3.605e-1, 1.0843, 1.1811),
        (60, 4.716e-4, 2.637e-4, 2.506e-1, 2.203e-1, 0.9883, 1.0459)],
    ("6.2", "GMC_NN"): _HP_COMMON["GMC_NN"] + [
        (35, 1.844e-6, 2.602e-6, 2.775e-2, 3.383e-2, 210.13, 189.79),
        (45, 1.846e-6, 3.639e-6, 2.811e-2, 3.936e-2, 220.69, 182.55),
        (55, 2.019e-6, 3.060e-6, 2.885e-2, 3.629e-2, 223.67, 191.86)],
    ("6.4", "GMC_NN"): _HP_COMMON["GMC_NN"] + [
        (35, 3.905e-6, 7.072e-6, 3.462e-2, 4.956e-2, 279.15, 200.41),
        (45, 4.541e-6, 1.100e-5, 3.638e-2, 5.868e-2, 241.10, 191.84),
        (55, 3.234e-6, 1.100e-5, 3.372e-2, 5.659e-2, 224.74, 200.43)],
    ("6.3", "GMC_NN"): _HP_COMMON["GMC_NN"] + [
        (35, 2.809e-6, 1.541e-5, 3.260e-2, 6.660e-2, 274.67, 228.63),
        (45, 2.952e-6, 1.796e-5, 3.305e-2, 6.753e-2, 254.35, 208.34),
        (55, 3.745e-6, 1.510e-5, 3.336e-2, 7.766e-2, 254.41, 211.18)],
    ("6.2", "PI_FF"): _HP_COMMON["PI_FF"] + [
        (35, 3.103e-6, 3.370e-6, 3.635e-2, 3.849e-2, 1453.63, 548.58),
        (45, 3.107e-6, 2.250e-6, 3.625e-2, 3.120e-2, 1549.52, 548.19),
        (55, 3.797e-6, 2.394e-6, 3.933e-2, 3.184e-2, 1861.75, 588.38)],
    ("6.4", "PI_FF"): _HP_COMMON["PI_FF"] + [
        (35, 5.637e-5, 2.445e-5, 1.601e-1, 9.775e-2, 1830.71, 573.08),
        (45, 3.570e-5, 1.411e-5, 1.220e-1, 7.104e-2, 1539.18, 571.32),   # ISE(xB) as docs/sources.md D14 reads it
        (55, 5.075e-5, 1.264e-5, 1.501e-1, 7.359e-2, 1590.38, 605.50)],
    ("6.3", "PI_FF"): _HP_COMMON["PI_FF"] + [
        (35, 1.199e-4, 2.119e-4, 2.378e-1, 2.882e-1, 1805.43, 568.95),
        (45, 6.884e-5, 1.341e-4, 1.819e-1, 2.416e-1, 1487.70, 552.94),
        (55, 1.327e-4, 1.936e-4, 2.591e-1, 3.046e-1, 1550.51, 587.50)],
}
# accumulation windows (h): they start at switch-on (10 h) and end at the listed times (docs/sources.md D10)
WINDOWS = {"LabColumn": [(t - 5, t) for t in range(15, 65, 5)],
           "HighPurityColumn": [(10, 15), (15, 25), (25, 35), (35, 45), (45, 55)]}


def published_for(table: str, controller: str) -> Tuple[str, Dict[int, Dict[str, float]]]:
    """The published rows a controller is compared with: its own table, or — for a controller the
    source did not test (NN_MBC: S1 §8.4.2 proposes it, Ch. VI has no table for it) — the GMC_NN's.
    (controller the rows are of, {t_end: {metric: value}})."""
    base = controller if (table, controller) in PERFORMANCE else "GMC_NN"
    return base, {row[0]: dict(zip(METRIC_COLUMNS, row[1:])) for row in PERFORMANCE[(table, base)]}
