"""Methanol–water property correlations of the dynamic column simulators (S1 App. C).

Each medium is a set of polynomial fits in the phase composition at one fixed pressure. The
functions accept floats or CasADi symbols, so the same code feeds the FMU code generator and
numeric checks. Units: mole fraction in, °F, lb/ft³, BTU/lbmol, lb/lbmol out.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence, Union

import casadi as ca

Num = Union[float, ca.SX, ca.MX]


def polyval(coefficients: Sequence[float], c: Num) -> Num:
    """a0 + a1·c + a2·c² + … in Horner form (coefficients in ascending order, as printed)."""
    result: Num = coefficients[-1]
    for a in reversed(coefficients[:-1]):
        result = result * c + a
    return result


def at_least(v: Num, lo: float) -> Num:
    """max(v, lo) that lets NaN through (C's fmax would turn NaN into lo and hide a failure)."""
    return ca.if_else(v < lo, lo, v)


def clip(v: Num, lo: float, hi: float) -> Num:
    """min(max(v, lo), hi), NaN passing through."""
    return ca.if_else(v < lo, lo, ca.if_else(v > hi, hi, v))


def clip01(v: Num) -> Num:
    return clip(v, 0.0, 1.0)


# --- 1 atm, lab column: VLE/enthalpy after Henley & Seader (1981), densities/AMW from HYSIM/NRTL
C1_YSTAR = (0.0207, 5.6509, -20.2753, 37.8756, -33.4747, 11.2092)
C1_PATCH_SLOPE = 6.2955        # y* = 6.2955·x below x = 0.02 (docs/sources.md D4: through the origin, meets C.1)
C1_PATCH_END = 0.02
C2_T = (210.76, -243.45, 515.74, -547.70, 213.33)
C3_RHOL = (59.215, -23.01, 13.298, -3.104)
C6_HL = (3218.5, -2918.9, 3631.7, -1692.5)
C7_HV = (20669.1, -3338.3)
C8_AMW = (18.015, 14.027)
LAB_HL120 = (1584.0, 123.0)    # docs/sources.md D4: 88 °F × cp above a 32 °F liquid reference

# --- 2 atm, high-purity column: all from HYSIM/NRTL at 2 atma
C9_YSTAR = (0.000142, 6.596215, -36.315685, 103.809028)                       # 0 ≤ x < 0.1
C10_YSTAR = (0.118525, 3.658772, -9.584915, 14.42337, -10.870606, 3.256565)   # 0.1 ≤ x < 0.98 (+ sign, S1 Fig. C.9 / D14)
C11_YSTAR = (0.758018, 0.006244, 0.23573)                                     # 0.98 ≤ x ≤ 1
C12_T = (240.96, -249.05, 518.71, -545.46, 210.95)
C13_RHOL = (58.322, -23.133, 13.125, -3.017)
C16_HL = (3793.26, -3025.26, 12111.98, -19761.89, 15960.15, -5058.99)
C17_HV = (21296.22, -2059.04, -786.02, 252.15)
C18_HL120 = (1588.99, 839.7)
# C.9 has y*(0) = 1.42e-4: a reboiler of pure water would boil off methanol and x_B = 0 would be
# a sink with no steady state. Below 1e-4 (a fifth of the lowest x_B of Table 3.1) the line
# through the origin that meets C.9 at 1e-4 replaces it, as the D4 patch does for C.1.
C9_PATCH_END = 1e-4
C9_PATCH_SLOPE = polyval(C9_YSTAR, C9_PATCH_END) / C9_PATCH_END
C9_C10_BREAK, C10_C11_BREAK = 0.1, 0.98
# The published pieces jump at the breaks (0.40042 → 0.40192, 0.99091 → 0.99053); a tray sitting on
# a jump has no steady state for the Newton solve, so they are blended linearly over ±0.002
# (the option for implicit solvers of docs/sources.md D4).
BLEND_HALF_WIDTH = 0.002


def blend(x: Num, break_point: float, left: Num, right: Num) -> Num:
    """`left` below break − 0.002, `right` above break + 0.002, linear in between."""
    w = clip01((x - (break_point - BLEND_HALF_WIDTH)) / (2 * BLEND_HALF_WIDTH))
    return (1 - w) * left + w * right


@dataclass(frozen=True)
class Medium:
    """One correlation set. `subcooled_feed` selects the feed enthalpy (Table 3.1)."""

    name: str
    pressure_atm: float
    subcooled_feed: bool

    def y_star(self, x: Num, faithful_vle: Num = 0.0) -> Num:
        raise NotImplementedError

    def T(self, x: Num) -> Num:
        raise NotImplementedError

    def rhoL(self, x: Num) -> Num:
        raise NotImplementedError

    def hL(self, x: Num) -> Num:
        raise NotImplementedError

    def HV(self, y: Num) -> Num:
        raise NotImplementedError

    def hL120(self, x: Num) -> Num:
        raise NotImplementedError

    def AMW(self, x: Num) -> Num:
        return polyval(C8_AMW, x)

    def hF(self, z: Num) -> Num:
        """Enthalpy of the all-liquid feed: subcooled to 120 °F (lab) or saturated (high purity)."""
        return self.hL120(z) if self.subcooled_feed else self.hL(z)


class MethanolWater1atm(Medium):
    """Lab column correlations C.1–C.8 at 1 atma."""

    def __init__(self) -> None:
        super().__init__("MethanolWater1atm", 1.0, True)

    def y_star(self, x: Num, faithful_vle: Num = 0.0) -> Num:
        patched = ca.if_else(ca.logic_and(x < C1_PATCH_END, faithful_vle < 0.5),
                             C1_PATCH_SLOPE * x, polyval(C1_YSTAR, x))
        return clip01(patched)

    def T(self, x: Num) -> Num:
        return polyval(C2_T, x)

    def rhoL(self, x: Num) -> Num:
        return polyval(C3_RHOL, x)

    def hL(self, x: Num) -> Num:
        return polyval(C6_HL, x)

    def HV(self, y: Num) -> Num:
        return polyval(C7_HV, y)

    def hL120(self, x: Num) -> Num:
        return polyval(LAB_HL120, x)


class MethanolWater2atm(Medium):
    """High-purity column correlations C.9–C.18 at 2 atma (AMW from C.8)."""

    def __init__(self) -> None:
        super().__init__("MethanolWater2atm", 2.0, False)

    def y_star(self, x: Num, faithful_vle: Num = 0.0) -> Num:
        c9 = ca.if_else(ca.logic_and(x < C9_PATCH_END, faithful_vle < 0.5),
                        C9_PATCH_SLOPE * x, polyval(C9_YSTAR, x))
        c10, c11 = polyval(C10_YSTAR, x), polyval(C11_YSTAR, x)
        low = blend(x, C9_C10_BREAK, c9, c10)
        return clip01(ca.if_else(x < 0.5 * (C9_C10_BREAK + C10_C11_BREAK), low,
                                 blend(x, C10_C11_BREAK, c10, c11)))

    def T(self, x: Num) -> Num:
        return polyval(C12_T, x)

    def rhoL(self, x: Num) -> Num:
        return polyval(C13_RHOL, x)

    def hL(self, x: Num) -> Num:
        return polyval(C16_HL, x)

    def HV(self, y: Num) -> Num:
        return polyval(C17_HV, y)

    def hL120(self, x: Num) -> Num:
        return polyval(C18_HL120, x)
