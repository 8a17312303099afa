"""The steady-state design model (neurocosim.steady.column): Table 3.1 nominal points, balance
closure, profile sanity, continuation, failure reporting, reproducible parallel data."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.steady import thermo
from neurocosim.steady.column import HIGH_PURITY, LAB, T_SCALE, _functions, solve_design
from neurocosim.steady.data import generate
from neurocosim.steady.designs import training_design
from neurocosim.steady.enthalpy import BASES, HYSIM_2ATM, OWN, SUBCOOLED_T_F, TABLE_C5


def test_nominal_points_beside_table_3_1():
    """High purity: Table 3.1's L, V within 3 %. Lab: the table's nominal L, V are not those of
    75 % trays at xD 0.92 / xB 0.025 (they need ideal trays, reproduced to 3 %); the 75 % model
    reproduces instead the table's operating range of L and V at the design corners (next test)."""
    print()
    for col in (LAB, HIGH_PURITY):
        for eta in (col.eta, 1.0):
            p = solve_design(col, col.nominal, eta=eta)
            assert p.converged, p.message
            dL, dV = p.L / col.nominal_LV[0] - 1, p.V / col.nominal_LV[1] - 1
            print(f"{col.name:17} eta {eta:.2f}: L {p.L:9.4f} (Table 3.1 {col.nominal_LV[0]:g}, {100 * dL:+6.1f} %)  "
                  f"V {p.V:9.4f} (Table 3.1 {col.nominal_LV[1]:g}, {100 * dV:+6.1f} %)  D {p.D:.4g} B {p.B:.4g} "
                  f"TB {p.TB:.1f} °F TD {p.TD:.1f} °F")
            if col is HIGH_PURITY or eta == 1.0:
                assert abs(dL) < 0.03 and abs(dV) < 0.03


# lab: ±30 %, the project's fidelity band — with the calibrated feed stage 3 the upper corner is
# L 1.62 / V 1.72 against 2.243 / 2.166 (−28 / −21 %; feed stage 4 gave 2.04 / 2.04): Table 3.1's
# range is the CAD column's, whose nominal L, V no 7-stage 75 % column reproduces either
# (docs/fidelity/calibration.md)
@pytest.mark.parametrize("col, table_L, table_V, tol", [(LAB, (0.0321, 2.243), (0.0832, 2.166), 0.30),
                                                        (HIGH_PURITY, (132.82, 263.64), (180.06, 375.09), 0.07)])
def test_design_corners_span_the_table_3_1_operating_range(col, table_L, table_V, tol):
    rows = generate(col, training_design(col))
    assert all(r["converged"] for r in rows)
    L = np.array([r["L"] for r in rows])
    V = np.array([r["V"] for r in rows])
    print(f"\n{col.name}: L {L.min():.4g} – {L.max():.4g} (Table 3.1 {table_L}), V {V.min():.4g} – {V.max():.4g} "
          f"(Table 3.1 {table_V})")
    for ours, table in ((L.min(), table_L[0]), (L.max(), table_L[1]), (V.min(), table_V[0]), (V.max(), table_V[1])):
        assert abs(ours / table - 1) < tol


@pytest.mark.parametrize("col", [LAB, HIGH_PURITY], ids=lambda c: c.name)
def test_balances_close_and_profile_is_physical(col):
    F, z, xD, xB = col.nominal
    p = solve_design(col, col.nominal)
    w = p.unknowns
    N = col.N
    r = np.array(_functions(col)["residual"](w, [F, z, xD, xB, col.eta])).ravel()
    assert np.abs(r).max() < 1e-10
    # overall material balances
    assert p.D + p.B == pytest.approx(F, rel=1e-10)
    assert p.D * xD + p.B * xB == pytest.approx(F * z, rel=1e-10)
    # overall energy balance: feed + reboiler duty = distillate (at 120 °F) + bottoms + condenser duty
    T_feed = w[5 * N + 1] * T_SCALE
    E = BASES[col.enthalpy]
    h_feed = E.subcooled(z) if col.feed_subcooled else E.liquid(z, T_feed)
    lhs = F * h_feed + p.QR
    rhs = p.D * E.subcooled(xD) + p.B * E.liquid(xB, p.TB) + p.QC
    assert lhs == pytest.approx(rhs, rel=1e-9)
    x = w[0:5 * N:5]
    T = w[1:5 * N:5] * T_SCALE
    assert np.all(np.diff(x) > 0)                        # methanol richer up the column
    assert np.all(np.diff(T) < 0)                        # cooler up the column
    P = col.pressure_atm
    assert thermo.bubble_point(1.0, P) < T.min() and T.max() < thermo.bubble_point(0.0, P) + 1e-9
    assert p.QR > 0 and p.QC > 0


def test_continuation_reaches_the_same_solution():
    """A corner of the high-purity design from the nominal point by continuation equals the
    solution Newton finds from the corner's own initial guess."""
    spec = (1000.0, 0.10, 0.9995, 0.0005)
    direct = solve_design(HIGH_PURITY, spec)
    nominal = solve_design(HIGH_PURITY, HIGH_PURITY.nominal)
    continued = solve_design(HIGH_PURITY, spec, start=nominal)
    assert direct.converged and continued.converged
    assert continued.L == pytest.approx(direct.L, rel=1e-9) and continued.V == pytest.approx(direct.V, rel=1e-9)


def test_infeasible_specification_is_reported_not_raised():
    """A 7-stage column cannot make 99.9 % / 0.1 % products: the point comes back not converged
    with the reason."""
    p = solve_design(LAB, (0.35, 0.3, 0.999, 0.001))
    assert not p.converged
    assert p.message and np.isnan(p.L) and np.isnan(p.V)


def test_data_do_not_depend_on_the_number_of_processes():
    X = training_design(LAB)
    one = generate(LAB, X, workers=1)
    two = generate(LAB, X, workers=2)
    assert [r["L"] for r in one] == [r["L"] for r in two] and [r["V"] for r in one] == [r["V"] for r in two]


def test_enthalpy_bases():
    """OWN is thermo.py's; HYSIM_2ATM reproduces Table C.5 (the source's CAD enthalpies at 2 atma)
    to 10 BTU/lbmol (0.05 % of the vapour's, 0.3 % of the liquid's); the high-purity model uses
    it, the lab its own."""
    for x, T in ((0.0, 200.0), (0.4, 180.0), (1.0, 150.0)):
        assert OWN.liquid(x, T) == thermo.h_liquid(x, T) and OWN.vapour(x, T) == thermo.h_vapour(x, T)
        assert OWN.subcooled(x) == thermo.h_liquid(x, SUBCOOLED_T_F)
    for x, HV, hL, hSC in TABLE_C5:
        assert abs(HYSIM_2ATM.vapour(x) - HV) < 10 and abs(HYSIM_2ATM.liquid(x) - hL) < 10
        assert abs(HYSIM_2ATM.subcooled(x) - hSC) < 10
    assert (LAB.enthalpy, HIGH_PURITY.enthalpy) == ("own", "hysim_2atm")


def test_high_purity_energy_basis_sets_the_distillate_direction():
    """Why the high-purity model takes the CAD enthalpies: with our own the Table 3.1 point needs
    V − L ≈ 83 lbmol/h, with HYSIM's ≈ 78, which is what the dynamic plant (whose Appendix C
    enthalpies are fits of the same HYSIM table) needs at its calibrated 180 / 258 lbmol/h."""
    from dataclasses import replace
    own = solve_design(replace(HIGH_PURITY, enthalpy="own"), HIGH_PURITY.nominal)
    cad = solve_design(HIGH_PURITY, HIGH_PURITY.nominal)
    print(f"\nV - L at the Table 3.1 point: own enthalpies {own.V - own.L:.2f}, HYSIM's {cad.V - cad.L:.2f}, "
          f"Table 3.1 / plant {258 - 180:.2f} lbmol/h")
    assert abs((cad.V - cad.L) - 78.0) < 1.0 < abs((own.V - own.L) - 78.0)
