"""Tests of the steady-state model's own methanol–water thermodynamics (`neurocosim.steady.thermo`).

Run with `python -m pytest -q tests/test_steady_thermo.py -s` to see the side-by-side tables
against the dynamic plant's Appendix C polynomials (`plants/media.py`).

Reference data and tolerances (all fixed, the tests are deterministic):
* 1-atm VLE: Henley & Seader (1981) as tabulated in S1 Table C.1 — |dy| <= 0.02,
  |dT| <= 1 °C. The four points quoted in the task brief (attributed there to Perry's Handbook /
  Gmehling data, not re-checked against the handbook here) — same tolerances.
* Pure boiling points: CRC Handbook (methanol 64.7 °C, water 100 °C at 1 atm); water at
  2 atm = 202.65 kPa: 120.6 °C (IAPWS-IF97 steam tables give 120.21 °C at 0.2000 MPa, +0.43 K
  for the extra 2.65 kPa); methanol at 2 atm ≈ 84 °C (the NIST WebBook's two Antoine sets for
  methanol straddle 83.3–85.2 °C there) — ±2 °F on methanol, ±1 °F on water.
* 2-atm cross-check against the HYSIM-NRTL polynomials C.9–C.17 (x = 0.05 … 0.95):
  y* within ±0.03 at the nominal 2 atm. Bubble temperatures: within ±3 °F at the pressure at
  which HYSIM's own pure-component end points are reproduced (≈1.77 atm, see
  `test_hysim_2atm_data_sit_at_1p77_atm`), and within ±9 °F at the nominal 2 atm. The
  loosening is because Table C.4's end points (water 242.26 °F, methanol 175.49 °F) are
  7 °F / 6.4 °F below the true saturation temperatures at 2 atm — an offset no activity model
  can remove, since it sits in the pure-component limits.
* Latent heats HV(y*(x)) − hL(x) within ±10 % of the polynomials' at 1 and 2 atm.
"""
from __future__ import annotations

import math
from typing import List, Tuple

import casadi as ca
import pytest
from scipy.optimize import brentq

from neurocosim.plants.media import MethanolWater1atm, MethanolWater2atm, Medium
from neurocosim.steady import thermo

GRID = [round(0.05 * i, 2) for i in range(1, 20)]          # x = 0.05 … 0.95


def c_to_f(t_c: float) -> float:
    return 1.8 * t_c + 32.0


# ------------------------------------------------------------------ pure-component limits
def test_pure_boiling_points() -> None:
    assert thermo.bubble_point(1.0, 1.0) == pytest.approx(c_to_f(64.7), abs=1.0)
    assert thermo.bubble_point(0.0, 1.0) == pytest.approx(212.0, abs=0.5)
    assert thermo.bubble_point(1.0, 2.0) == pytest.approx(c_to_f(84.0), abs=2.0)
    assert thermo.bubble_point(0.0, 2.0) == pytest.approx(c_to_f(120.6), abs=1.0)
    for P in (1.0, 2.0):
        # bubble_point of a pure liquid is exactly where its own psat equals P
        assert thermo.psat(thermo.bubble_point(1.0, P))[0] == pytest.approx(P, rel=1e-9)
        assert thermo.psat(thermo.bubble_point(0.0, P))[1] == pytest.approx(P, rel=1e-9)
        assert thermo.dew_point(1.0, P) == thermo.bubble_point(1.0, P)
        assert thermo.dew_point(0.0, P) == thermo.bubble_point(0.0, P)


def test_y_star_end_points() -> None:
    for P in (1.0, 2.0):
        assert thermo.y_star(0.0, thermo.bubble_point(0.0, P), P) == 0.0
        assert thermo.y_star(1.0, thermo.bubble_point(1.0, P), P) == pytest.approx(1.0, abs=1e-12)


def test_gamma_pure_limits() -> None:
    for T in (150.0, 200.0, 250.0):
        g1, _ = thermo.gamma(1.0, T)
        _, g2 = thermo.gamma(0.0, T)
        assert g1 == pytest.approx(1.0, abs=1e-14)
        assert g2 == pytest.approx(1.0, abs=1e-14)
        g1_inf, _ = thermo.gamma(0.0, T)
        _, g2_inf = thermo.gamma(1.0, T)
        assert 1.0 < g1_inf < 3.0 and 1.0 < g2_inf < 3.0     # positive deviation, no LLE


def test_gibbs_duhem() -> None:
    """x1·d ln g1/dx1 + x2·d ln g2/dx1 = 0 at constant T (central differences)."""
    h = 1e-6
    for T in (150.0, 200.0, 250.0):
        for x in (0.05, 0.2, 0.5, 0.8, 0.95):
            lp = [math.log(g) for g in thermo.gamma(x + h, T)]
            lm = [math.log(g) for g in thermo.gamma(x - h, T)]
            d1, d2 = (lp[0] - lm[0]) / (2 * h), (lp[1] - lm[1]) / (2 * h)
            assert abs(x * d1 + (1 - x) * d2) < 1e-7, (T, x, d1, d2)


def test_bubble_point_rejects_out_of_range() -> None:
    for bad in (-0.01, 1.01, float("nan")):
        with pytest.raises(ValueError):
            thermo.bubble_point(bad, 1.0)
        with pytest.raises(ValueError):
            thermo.dew_point(bad, 1.0)
    with pytest.raises(ValueError):
        thermo.bubble_point(0.5, 0.0)


def test_dew_point_is_inverse_of_bubble_point() -> None:
    for P in (1.0, 2.0):
        for x in (0.01, 0.1, 0.5, 0.9, 0.999):
            T = thermo.bubble_point(x, P)
            assert thermo.dew_point(thermo.y_star(x, T, P), P) == pytest.approx(T, abs=1e-6)


def test_float_in_float_out() -> None:
    T = thermo.bubble_point(0.3, 1.0)
    for v in (thermo.bubble_residual(0.3, T, 1.0), thermo.y_star(0.3, T, 1.0),
              thermo.h_liquid(0.3, T), thermo.h_vapour(0.7, T), *thermo.psat(T),
              *thermo.gamma(0.3, T), *thermo.k_values(0.3, T, 1.0)):
        assert isinstance(v, float)


# ------------------------------------------------------------------------- CasADi symbols
def test_casadi_symbolic() -> None:
    x, T, P = ca.SX.sym("x"), ca.SX.sym("T"), ca.SX.sym("P")
    r, ys = thermo.bubble_residual(x, T, P), thermo.y_star(x, T, P)
    f = ca.Function("f", [x, T, P], [r, ys])
    J = ca.Function("J", [x, T, P], [ca.jacobian(ca.vertcat(r, ys), ca.vertcat(x, T, P))])
    H = ca.Function("H", [x, T], [thermo.h_liquid(x, T), thermo.h_vapour(x, T)])
    for P0 in (1.0, 2.0):
        for x0 in (0.0, 0.001, 0.3, 0.999, 1.0):
            T0 = thermo.bubble_point(x0, P0)
            rv, yv = (float(v) for v in f(x0, T0, P0))
            assert rv == pytest.approx(0.0, abs=1e-9)
            assert yv == pytest.approx(thermo.y_star(x0, T0, P0), rel=1e-12, abs=1e-15)
            jac = J(x0, T0, P0).full()
            assert all(math.isfinite(v) for v in jac.ravel())
            assert jac[0, 1] > 0                      # residual rises with T: a well-posed root
            hl, hv = (float(v) for v in H(x0, T0))
            assert hl == pytest.approx(thermo.h_liquid(x0, T0), rel=1e-12)
            assert hv == pytest.approx(thermo.h_vapour(x0, T0), rel=1e-12)
    # MX graphs work too (the column model may use either)
    xm, Tm = ca.MX.sym("x"), ca.MX.sym("T")
    g = ca.Function("g", [xm, Tm], [thermo.bubble_residual(xm, Tm, 1.0)])
    assert float(g(0.5, thermo.bubble_point(0.5, 1.0))) == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------------- experimental VLE, 1 atm
# Henley & Seader (1981) via S1 Table C.1: (x, y, T °C); 67.60 °C at x = 0.8 is the docs/sources.md D4
# reconstruction of an OCR error.
HS81_TABLE_C1: List[Tuple[float, float, float]] = [
    (0.02, 0.13, 96.40), (0.04, 0.23, 93.50), (0.06, 0.30, 91.20), (0.08, 0.37, 89.30),
    (0.10, 0.42, 87.70), (0.15, 0.52, 84.40), (0.20, 0.58, 81.70), (0.30, 0.67, 78.00),
    (0.40, 0.73, 75.30), (0.50, 0.78, 73.10), (0.60, 0.83, 71.20), (0.70, 0.87, 69.30),
    (0.80, 0.92, 67.60), (0.90, 0.96, 66.00), (0.95, 0.98, 65.00), (1.00, 1.00, 64.50),
]
# Points quoted in the task brief (attributed there to Perry's Handbook / Gmehling data).
BRIEF_POINTS = [(0.10, 0.418, 87.7), (0.30, 0.665, 78.0), (0.50, 0.779, 73.8), (0.80, 0.915, 68.0)]


@pytest.mark.parametrize("table", [HS81_TABLE_C1, BRIEF_POINTS], ids=["HS81", "brief"])
def test_vle_1atm_against_data(table: List[Tuple[float, float, float]]) -> None:
    worst_dy = worst_dT = 0.0
    for x, y_exp, T_exp_c in table:
        T = thermo.bubble_point(x, 1.0)
        y = thermo.y_star(x, T, 1.0)
        dT_c = (T - 32.0) / 1.8 - T_exp_c
        worst_dy, worst_dT = max(worst_dy, abs(y - y_exp)), max(worst_dT, abs(dT_c))
        assert abs(y - y_exp) <= 0.02, (x, y, y_exp)
        assert abs(dT_c) <= 1.0, (x, T, T_exp_c)
    print(f"\n1-atm VLE vs data: max |dy| = {worst_dy:.4f}, max |dT| = {worst_dT:.2f} °C")


# ------------------------------------------------------- cross-check with the plant's polynomials
def _ours(x: float, P: float) -> dict:
    T = thermo.bubble_point(x, P)
    y = thermo.y_star(x, T, P)
    return {"T": T, "y": y, "hL": thermo.h_liquid(x, T),
            "HV": thermo.h_vapour(x, thermo.dew_point(x, P)),      # saturated vapour of y = x
            "lat": thermo.h_vapour(y, T) - thermo.h_liquid(x, T)}


def _theirs(m: Medium, x: float) -> dict:
    y = float(m.y_star(x))
    return {"T": float(m.T(x)), "y": y, "hL": float(m.hL(x)), "HV": float(m.HV(x)),
            "lat": float(m.HV(y) - m.hL(x))}


def _table(m: Medium, P: float, xs: List[float]) -> List[Tuple[float, dict, dict]]:
    rows = [(x, _ours(x, P), _theirs(m, x)) for x in xs]
    print(f"\n{m.name} vs thermo at P = {P:.4f} atm ({P * thermo.P_ATM_PSIA:.2f} psia); "
          "hL, HV, latent in BTU/lbmol; HV at y = the row's value (saturated vapour); "
          "latent = HV(y*(x)) - hL(x)")
    print(f"{'x':>5} | {'T ours':>7} {'T poly':>7} {'dT':>6} | {'y* ours':>7} {'y* poly':>7} {'dy':>7}"
          f" | {'hL ours':>7} {'hL poly':>7} | {'HV ours':>7} {'HV poly':>7} | {'lat ours':>8} {'lat poly':>8} {'d%':>5}")
    for x, o, t in rows:
        print(f"{x:5.3f} | {o['T']:7.2f} {t['T']:7.2f} {o['T'] - t['T']:+6.2f} | {o['y']:7.4f} {t['y']:7.4f}"
              f" {o['y'] - t['y']:+7.4f} | {o['hL']:7.0f} {t['hL']:7.0f} | {o['HV']:7.0f} {t['HV']:7.0f}"
              f" | {o['lat']:8.0f} {t['lat']:8.0f} {100 * (o['lat'] / t['lat'] - 1):+5.1f}")
    return rows


def _p_equivalent(T_pure_F: float, x_pure: float) -> float:
    """Pressure at which our pure component boils at T_pure_F."""
    return brentq(lambda P: thermo.bubble_point(x_pure, P) - T_pure_F, 0.5, 3.0, xtol=1e-10)


def test_cross_check_1atm() -> None:
    rows = _table(MethanolWater1atm(), 1.0, [0.0, 0.02] + GRID + [1.0])
    for x, o, t in rows:
        if 0.05 <= x <= 0.95:
            assert abs(o["T"] - t["T"]) <= 3.0, x
            assert abs(o["y"] - t["y"]) <= 0.03, x
        assert abs(o["lat"] / t["lat"] - 1) <= 0.10, x
    # Pure-liquid and saturated-vapour enthalpies against Henley & Seader's Table C.2 end points
    # (same 32 °F liquid reference): within 3 %.
    for x, hL_tab, HV_tab in ((0.0, 3240.0, 20720.0), (1.0, 2250.0, 17390.0)):
        o = _ours(x, 1.0)
        assert o["hL"] == pytest.approx(hL_tab, rel=0.03)
        assert o["HV"] == pytest.approx(HV_tab, rel=0.03)


def test_hysim_2atm_data_sit_at_1p77_atm() -> None:
    """Table C.4's pure end points (HYSIM, "2 atma") both correspond to ≈1.77 atm in this model."""
    p_water = _p_equivalent(242.26, 0.0)
    p_methanol = _p_equivalent(175.49, 1.0)
    print(f"\nHYSIM Table C.4 end points are saturation at {p_water:.4f} atm (water) and "
          f"{p_methanol:.4f} atm (methanol), not 2 atm")
    assert abs(p_water - p_methanol) < 0.01           # one consistent pressure for both ends
    assert 1.70 < p_water < 1.85


def test_cross_check_2atm() -> None:
    m = MethanolWater2atm()
    rows = _table(m, 2.0, [0.0, 0.001, 0.01] + GRID + [0.99, 0.999, 1.0])
    for x, o, t in rows:
        if 0.05 <= x <= 0.95:
            assert abs(o["y"] - t["y"]) <= 0.03, x
            assert abs(o["T"] - t["T"]) <= 9.0, x      # see module docstring: HYSIM's offset
        assert abs(o["lat"] / t["lat"] - 1) <= 0.10, x
    # At the pressure where HYSIM's own end points are reproduced, the NRTL shape agrees to ±3 °F.
    p_eq = _p_equivalent(242.26, 0.0)
    for x, o, t in _table(m, p_eq, GRID):
        assert abs(o["T"] - t["T"]) <= 3.0, x
        assert abs(o["y"] - t["y"]) <= 0.03, x


# ------------------------------------------------------------------------------- enthalpy basis
def test_enthalpy_reference_and_latent_heats() -> None:
    for x in (0.0, 0.5, 1.0):
        assert thermo.h_liquid(x, 32.0) == pytest.approx(0.0, abs=1e-9)
    # Latent heats at the normal boiling points are the CRC anchors.
    assert thermo.h_vapour(0.0, 212.0) - thermo.h_liquid(0.0, 212.0) == pytest.approx(
        thermo.DHVAP_NBP_WATER * thermo.BTU_PER_LBMOL_PER_J_PER_MOL, rel=1e-3)
    T_b_meoh = thermo.k_to_f(thermo.TB_METHANOL_K)
    assert thermo.h_vapour(1.0, T_b_meoh) - thermo.h_liquid(1.0, T_b_meoh) == pytest.approx(
        35.21e3 * 0.429923, rel=1e-9)
    # Liquid heat capacities near 1 atm boiling (BTU/lbmol/°F): water ≈ 18.0, methanol ≈ 19–21.
    cp_w = (thermo.h_liquid(0.0, 213.0) - thermo.h_liquid(0.0, 211.0)) / 2
    cp_m = (thermo.h_liquid(1.0, 149.0) - thermo.h_liquid(1.0, 147.0)) / 2
    assert 17.8 < cp_w < 18.4 and 19.0 < cp_m < 22.5
