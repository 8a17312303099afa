"""Published open-loop results of the source ([S1] Ramchandran 1994, Tables 4.1–4.6, §4.4),
as reconstructed in SPEC.md §7. Gains in mf per (lbmol/h) for L, V, F and mf/mf for z;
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
