"""Methanol–water thermodynamics of the steady-state "CAD" column model (S1 §3.3; docs/sources.md D5).

Stand-in for HYSIM with NRTL, which produced the source's NN training data. This is NOT the
dynamic plant's property set (S1 App. C, `plants/media.py`): those are polynomial fits in
composition at one pressure; this module is a rigorous gamma–phi (here gamma–ideal-gas) model
valid at any pressure near 1–2 atm.

Model
* VLE: modified Raoult's law, y_i·P = x_i·gamma_i(x, T)·psat_i(T); ideal-gas vapour, no Poynting
  correction (at ≤ 2 atm both are well below 1 % for this system).
* gamma: NRTL (Renon & Prausnitz 1968), tau_ij = A_ij/(R·T), G_ij = exp(-alpha·tau_ij).
* psat: DIPPR equation 101.
* Enthalpy: reference state pure liquids at 32 °F (273.15 K) = 0, the basis of the source's
  1-atm enthalpy table (Henley & Seader 1981, S1 Table C.2). Liquid: ideal mixing (no excess
  enthalpy) of the pure liquids, cp from DIPPR equation 100 integrated analytically. Vapour:
  ideal gas, h_V,i(T) = h_L,i(T) + dHvap_i(T), i.e. the pure liquid vaporised at T, with
  dHvap from the Watson correlation anchored at the normal boiling point.

Sources (each constant below cites the one it comes from)
[P97]  Perry, R.H., Green, D.W., Maloney, J.O. (eds.), Perry's Chemical Engineers' Handbook,
       7th ed., McGraw-Hill 1997: Table 2-6 (vapour pressure of inorganic and organic liquids,
       DIPPR eq. 101, pp. 2-48 to 2-54) and Table 2-196 (heat capacities of inorganic and organic
       liquids, DIPPR eq. 100, pp. 2-165 ff.). Both tables are from the DIPPR 801 compilation.
[DEC]  Gmehling, J., Onken, U., Arlt, W., Vapor-Liquid Equilibrium Data Collection, DECHEMA
       Chemistry Data Series Vol. I, Part 1a (Aqueous-Organic Systems, Supplement 1),
       Frankfurt 1981, methanol(1)–water(2), p. 61: NRTL A12, A21 in cal/mol, alpha12.
       Read from the ChemSep interaction-parameter database (file nrtl.ipd, which tags the row
       "Methanol/Water p61 1/1a"), as redistributed in the open-source simulator sim21
       (github.com/kpatvt/sim21, sim21/data/nrtl.py).
[CRC]  Haynes, W.M. (ed.), CRC Handbook of Chemistry and Physics, 97th ed., 2016, Sect. 6,
       "Enthalpy of Vaporization": dHvap at the normal boiling point (methanol 35.21 kJ/mol at
       64.6–64.7 °C, water 40.65 kJ/mol at 100 °C).
[PPO]  Poling, B.E., Prausnitz, J.M., O'Connell, J.P., The Properties of Gases and Liquids,
       5th ed., McGraw-Hill 2001: Appendix A (critical temperatures); §7-12, Eq. (7-12.1) (Watson
       correlation, exponent 0.375–0.38).
[HS81] Henley, E.J., Seader, J.D., Equilibrium-Stage Separation Operations in Chemical
       Engineering, Wiley 1981 — the 1-atm VLE/enthalpy data of S1 Tables C.1/C.2 the tests
       compare against.

Conventions: component 1 = methanol, 2 = water; x = methanol liquid mole fraction, y = methanol
vapour mole fraction; T in °F and P in atm at the interface (the source's US customary units),
K and Pa inside. Every function except `bubble_point`/`dew_point` accepts Python floats and
CasADi SX/MX symbols alike (casadi math only), and returns floats for float input.
"""
from __future__ import annotations

from typing import Callable, Tuple, Union

import casadi as ca
from scipy.optimize import brentq

Num = Union[float, ca.SX, ca.MX]

# ------------------------------------------------------------------------------------ units
P_ATM_PSIA = 14.696          # psia per standard atmosphere (101.325 kPa)
P_ATM_PA = 101325.0          # Pa per standard atmosphere
BTU_PER_LBMOL_PER_J_PER_MOL = 0.429923   # 1 J/mol = 1 kJ/kmol = 0.429923 BTU/lbmol
R_CAL = 1.98721              # gas constant, cal/(mol·K) — the unit of the DECHEMA A_ij [DEC]

# ------------------------------------------------------------------------ vapour pressures
# DIPPR eq. 101: ln(P/Pa) = C1 + C2/T + C3·ln T + C4·T^C5, T in K.  [P97] Table 2-6.
# Methanol: valid 175.47–512.5 K (Tmin, Tc of the table). Reproduces the normal boiling point
# to 0.2 K (337.68 K vs 337.85 K) and gives 2.04 atm at 357 K.
PSAT_METHANOL = (82.718, -6904.5, -8.8622, 7.4664e-6, 2.0)
# Water: valid 273.16–647.1 K. 0.9994 atm at 373.15 K.
PSAT_WATER = (73.649, -7258.2, -7.3037, 4.1653e-6, 2.0)

# ---------------------------------------------------------------------------------- NRTL
# tau_12 = A12/(R T), tau_21 = A21/(R T), alpha12 = alpha21, A in cal/mol.  [DEC] p. 61,
# methanol(1)–water(2), DECHEMA's NRTL fit of the VLE data set on that page. The temperature
# dependence enters only through 1/T; at 2 atm (80–121 °C) the model is used somewhat above
# 1-atm conditions. Checked here against the 1-atm data of [HS81] (tests: |dy| <= 0.012,
# |dT| <= 0.9 °C).
NRTL_A12_CAL = -189.0469     # cal/mol  (g12 - g22)
NRTL_A21_CAL = 792.8020      # cal/mol  (g21 - g11)
NRTL_ALPHA = 0.2999          # non-randomness, dimensionless

# --------------------------------------------------------------------- liquid heat capacity
# DIPPR eq. 100: cp = C1 + C2·T + C3·T² + C4·T³ + C5·T⁴ in J/(kmol·K), T in K.  [P97] Table 2-196.
CPL_METHANOL = (1.0580e5, -362.23, 0.9379, 0.0, 0.0)                   # valid 175.47–400 K
CPL_WATER = (2.7637e5, -2.0901e3, 8.125, -1.4116e-2, 9.3701e-6)        # valid 273.16–533.15 K

# ------------------------------------------------------------------------ heat of vaporisation
DHVAP_NBP_METHANOL = 35.21e3   # J/mol at TB_METHANOL  [CRC] Sect. 6
DHVAP_NBP_WATER = 40.65e3      # J/mol at TB_WATER     [CRC] Sect. 6
TB_METHANOL_K = 337.85         # K, normal boiling point 64.7 °C  [CRC] (Sect. 3 / 6)
TB_WATER_K = 373.15            # K, normal boiling point 100 °C (ITS-90: 99.97 °C)  [CRC]
TC_METHANOL_K = 512.64         # K  [PPO] Appendix A
TC_WATER_K = 647.14            # K  [PPO] Appendix A
WATSON_EXPONENT = 0.38         # [PPO] Eq. (7-12.1); Watson, Ind. Eng. Chem. 35 (1943) 398
TR_MAX = 0.999                 # guard: Watson's base (1 - Tr) must stay positive

# ----------------------------------------------------------------------------- reference state
T_REF_K = 273.15               # pure liquids at 32 °F have h = 0 (basis of [HS81] Table C.2)


# ============================================================================ helpers
def f_to_k(T_F: Num) -> Num:
    """°F → K."""
    return (T_F - 32.0) / 1.8 + 273.15


def k_to_f(T_K: Num) -> Num:
    """K → °F."""
    return (T_K - 273.15) * 1.8 + 32.0


def _dippr101(c: Tuple[float, ...], T_K: Num) -> Num:
    """DIPPR eq. 101 vapour pressure in Pa."""
    return ca.exp(c[0] + c[1] / T_K + c[2] * ca.log(T_K) + c[3] * T_K ** c[4])


def _cp_integral(c: Tuple[float, ...], T_K: Num) -> Num:
    """∫_{T_REF}^{T} cp dT of DIPPR eq. 100, in J/mol (the table gives J/(kmol·K))."""
    def antiderivative(t: Num) -> Num:
        return c[0] * t + c[1] * t**2 / 2 + c[2] * t**3 / 3 + c[3] * t**4 / 4 + c[4] * t**5 / 5
    return (antiderivative(T_K) - antiderivative(T_REF_K)) / 1000.0


def _watson(dh_nbp: float, tb: float, tc: float, T_K: Num) -> Num:
    """Heat of vaporisation at T (J/mol), Watson scaling from the normal boiling point."""
    tr = ca.fmin(T_K / tc, TR_MAX)      # keeps the power real if a solver strays above Tc
    return dh_nbp * ((1.0 - tr) / (1.0 - tb / tc)) ** WATSON_EXPONENT


# ============================================================================ interface
def psat(T_F: Num) -> Tuple[Num, Num]:
    """Pure-component vapour pressures (methanol, water) in atm at T (°F)."""
    T_K = f_to_k(T_F)
    return _dippr101(PSAT_METHANOL, T_K) / P_ATM_PA, _dippr101(PSAT_WATER, T_K) / P_ATM_PA


def gamma(x: Num, T_F: Num) -> Tuple[Num, Num]:
    """NRTL activity coefficients (methanol, water) of a liquid with methanol fraction x at T (°F)."""
    T_K = f_to_k(T_F)
    x1, x2 = x, 1.0 - x
    tau12 = NRTL_A12_CAL / (R_CAL * T_K)
    tau21 = NRTL_A21_CAL / (R_CAL * T_K)
    G12 = ca.exp(-NRTL_ALPHA * tau12)
    G21 = ca.exp(-NRTL_ALPHA * tau21)
    d1 = x1 + x2 * G21          # denominators of the binary NRTL form
    d2 = x2 + x1 * G12
    ln_g1 = x2**2 * (tau21 * (G21 / d1) ** 2 + tau12 * G12 / d2**2)
    ln_g2 = x1**2 * (tau12 * (G12 / d2) ** 2 + tau21 * G21 / d1**2)
    return ca.exp(ln_g1), ca.exp(ln_g2)


def k_values(x: Num, T_F: Num, P_atm: Num) -> Tuple[Num, Num]:
    """K_i = gamma_i·psat_i/P (ideal-gas vapour)."""
    g1, g2 = gamma(x, T_F)
    p1, p2 = psat(T_F)
    return g1 * p1 / P_atm, g2 * p2 / P_atm


def bubble_residual(x: Num, T_F: Num, P_atm: Num) -> Num:
    """ln(Σ x_i·gamma_i·psat_i / P): zero at the bubble point, > 0 above it; O(1) scaled."""
    K1, K2 = k_values(x, T_F, P_atm)
    return ca.log(x * K1 + (1.0 - x) * K2)


def y_star(x: Num, T_F: Num, P_atm: Num) -> Num:
    """Methanol vapour fraction in equilibrium with x (meaningful at the bubble temperature)."""
    K1, _ = k_values(x, T_F, P_atm)
    return x * K1


def h_liquid_pure(T_F: Num) -> Tuple[Num, Num]:
    """Pure-liquid enthalpies (methanol, water) in BTU/lbmol, liquids at 32 °F = 0."""
    T_K = f_to_k(T_F)
    return (_cp_integral(CPL_METHANOL, T_K) * BTU_PER_LBMOL_PER_J_PER_MOL,
            _cp_integral(CPL_WATER, T_K) * BTU_PER_LBMOL_PER_J_PER_MOL)


def dh_vap(T_F: Num) -> Tuple[Num, Num]:
    """Heats of vaporisation (methanol, water) at T in BTU/lbmol (Watson)."""
    T_K = f_to_k(T_F)
    return (_watson(DHVAP_NBP_METHANOL, TB_METHANOL_K, TC_METHANOL_K, T_K) * BTU_PER_LBMOL_PER_J_PER_MOL,
            _watson(DHVAP_NBP_WATER, TB_WATER_K, TC_WATER_K, T_K) * BTU_PER_LBMOL_PER_J_PER_MOL)


def h_liquid(x: Num, T_F: Num) -> Num:
    """Liquid mixture enthalpy (BTU/lbmol) at T (°F); ideal mixing, no excess enthalpy."""
    h1, h2 = h_liquid_pure(T_F)
    return x * h1 + (1.0 - x) * h2


def h_vapour(y: Num, T_F: Num) -> Num:
    """Ideal-gas vapour mixture enthalpy (BTU/lbmol) at T (°F): Σ y_i·(h_L,i(T) + dHvap_i(T))."""
    h1, h2 = h_liquid_pure(T_F)
    l1, l2 = dh_vap(T_F)
    return y * (h1 + l1) + (1.0 - y) * (h2 + l2)


# ==================================================================== numeric flash helpers
_T_BRACKET_F = (-40.0, 600.0)    # wide enough for 0.05–20 atm; residual is monotone in T


def _check_fraction(v: float, name: str) -> float:
    v = float(v)
    if not 0.0 <= v <= 1.0:
        raise ValueError(f"{name} = {v} is outside 0 <= {name} <= 1")
    return v


def _solve(f: Callable[[float], float], lo: float, hi: float, what: str) -> float:
    flo, fhi = f(lo), f(hi)
    if flo * fhi > 0:
        raise ValueError(f"{what}: no root between {lo} and {hi}")
    return brentq(f, lo, hi, xtol=1e-10, rtol=1e-13, maxiter=200)


def bubble_point(x: float, P_atm: float) -> float:
    """Bubble temperature (°F) of a liquid with methanol fraction x at P (atm)."""
    x = _check_fraction(x, "x")
    if not P_atm > 0:
        raise ValueError(f"P_atm = {P_atm} must be positive")
    return _solve(lambda T: float(bubble_residual(x, T, P_atm)), *_T_BRACKET_F,
                  what=f"bubble point x={x}, P={P_atm} atm")


def dew_point(y: float, P_atm: float) -> float:
    """Dew temperature (°F) of a vapour with methanol fraction y at P (atm).

    Found as the bubble point of the liquid x whose equilibrium vapour is y (y*(x) rises
    monotonically from 0 to 1 for this zeotropic system).
    """
    y = _check_fraction(y, "y")
    if y in (0.0, 1.0):
        return bubble_point(y, P_atm)
    x = _solve(lambda xx: float(y_star(xx, bubble_point(xx, P_atm), P_atm)) - y, 0.0, 1.0,
               what=f"dew point y={y}, P={P_atm} atm")
    return bubble_point(x, P_atm)
