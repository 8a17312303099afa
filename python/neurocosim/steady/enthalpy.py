"""Enthalpy bases of the steady-state design model (BTU/lbmol; work for floats and CasADi SX).

The design model's energy balances need three enthalpies: the liquid on a tray (saturated, at the
tray's bubble temperature), the liquid subcooled to 120 °F (reflux; lab feed) and the vapour leaving
a tray. Two bases:

* `OWN` — the thermodynamics of `thermo.py` (DIPPR-100 liquid Cp, Watson latent heats, ideal gas;
  liquids at 32 °F = 0), temperature-dependent;
* `HYSIM_2ATM` — the source's CAD package's own enthalpies for methanol–water at 2 atma
  ([S1] Appendix C, Table C.5, "HYSIM/NRTL"), as functions of composition: saturated liquid h_L(x),
  liquid at 120 °F h_L,SC(x), saturated vapour H_V(y). Fitted here to the tabulated points (least
  squares, degrees 5 / 1 / 3: the table's own smoothness), not taken from the plant's C.16–C.18.

Why the high-purity column uses HYSIM_2ATM: the design model stands in for the source's CAD runs,
and at high purity the column's high-gain direction (the distillate rate D = V_top − L) is set by
the energy balance. Our own latent heats differ from HYSIM's by 1–3 % (water 16 963 vs 17 502,
methanol 14 505 vs 14 688 BTU/lbmol) and the reflux subcooling by 16 % (1 344 vs 1 594): at the
Table 3.1 point V − L comes out 4.7 lbmol/h higher than with HYSIM's enthalpies, a 5 % error in D
that takes the plant to x_D ≈ 0.96–0.98 with the net's L, V (rms x_D mismatch 0.027 at the 25
S1 §7.2 points; with HYSIM's enthalpies 0.0022, the size of the source's Fig. 7.1 scatter) — a
process–model mismatch in the worst direction, and the source's model *was* HYSIM. VLE stays NRTL
of our own on both columns and the efficiency 75 %, so the source's mismatch (S1 §7.2) is kept. The lab column uses OWN: the source
gives no CAD enthalpies at 1 atm (its Table C.2 data are Henley–Seader's experimental ones).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np

from . import thermo

SUBCOOLED_T_F = 120.0    # Table 3.1: reflux (both columns) and lab feed temperature


def _horner(coefficients: Sequence[float], x):
    """Σ a_k x^k, for floats, numpy arrays and CasADi expressions alike."""
    r = 0.0
    for a in reversed(coefficients):
        r = r * x + a
    return r


class OwnEnthalpies:
    """`thermo.py`'s temperature-dependent enthalpies."""

    name = "own"
    description = "own (DIPPR-100 liquid Cp, Watson latent heat, ideal gas; thermo.py)"

    def liquid(self, x, T_F):
        return thermo.h_liquid(x, T_F)

    def subcooled(self, x):
        return thermo.h_liquid(x, SUBCOOLED_T_F)

    def vapour(self, y, T_F):
        return thermo.h_vapour(y, T_F)


# [S1] Table C.5: methanol mole fraction; H_V, h_L, h_L,SC in BTU/lbmol (h_L at x = 0.975 read as
# 4006.53, the OCR reading of docs/sources.md D4)
TABLE_C5 = np.array([
    (0.000, 21301.89, 3799.75, 1588.99), (0.025, 21246.98, 3723.40, 1609.98),
    (0.050, 21191.66, 3664.80, 1630.98), (0.075, 21135.91, 3622.16, 1651.97),
    (0.100, 21079.71, 3591.20, 1672.96), (0.150, 20965.94, 3555.07, 1714.95),
    (0.200, 20850.24, 3542.90, 1756.93), (0.250, 20732.43, 3546.72, 1798.92),
    (0.300, 20612.40, 3561.36, 1840.90), (0.350, 20490.01, 3583.56, 1882.89),
    (0.400, 20365.11, 3610.82, 1924.87), (0.450, 20237.52, 3641.58, 1966.86),
    (0.500, 20107.09, 3674.63, 2008.84), (0.550, 19973.70, 3709.23, 2050.83),
    (0.600, 19836.14, 3745.47, 2092.81), (0.650, 19698.13, 3780.43, 2134.80),
    (0.700, 19556.36, 3816.28, 2176.78), (0.750, 19412.15, 3851.94, 2218.77),
    (0.800, 19269.19, 3889.61, 2260.75), (0.850, 19126.26, 3922.06, 2302.74),
    (0.900, 18985.26, 3956.29, 2344.72), (0.925, 18915.70, 3973.18, 2365.71),
    (0.950, 18846.84, 3989.92, 2386.71), (0.975, 18778.67, 4006.53, 2407.70),
    (1.000, 18711.21, 4022.88, 2428.69)])


@dataclass(frozen=True)
class TabulatedEnthalpies:
    """Composition-only enthalpies fitted to a CAD package's table (saturated liquid and vapour,
    liquid at 120 °F); the temperature arguments are accepted and ignored (the liquid on a tray is
    saturated, the vapour leaving it is taken as saturated, as the dynamic plant does)."""

    name: str
    description: str
    hL: Tuple[float, ...]          # coefficients, ascending powers
    hSC: Tuple[float, ...]
    HV: Tuple[float, ...]

    def liquid(self, x, T_F=None):
        return _horner(self.hL, x)

    def subcooled(self, x):
        return _horner(self.hSC, x)

    def vapour(self, y, T_F=None):
        return _horner(self.HV, y)


def _fit(x: np.ndarray, v: np.ndarray, degree: int) -> Tuple[float, ...]:
    return tuple(float(c) for c in np.polynomial.polynomial.polyfit(x, v, degree))


def fit_table(name: str, description: str, table: np.ndarray, degrees: Tuple[int, int, int] = (5, 1, 3)
              ) -> TabulatedEnthalpies:
    x = table[:, 0]
    return TabulatedEnthalpies(name, description, hL=_fit(x, table[:, 2], degrees[0]),
                               hSC=_fit(x, table[:, 3], degrees[1]), HV=_fit(x, table[:, 1], degrees[2]))


OWN = OwnEnthalpies()
HYSIM_2ATM = fit_table("hysim_2atm", "HYSIM/NRTL at 2 atma ([S1] Table C.5), fitted in composition", TABLE_C5)
BASES: Dict[str, object] = {OWN.name: OWN, HYSIM_2ATM.name: HYSIM_2ATM}
