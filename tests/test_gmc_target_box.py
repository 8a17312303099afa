"""GMC_NN's targetBox (the targets kept in the net's training box, the whole target held there and
at the net's output bound) and clampFeed (the net's F, z inputs clamped to its training ranges):
issue 15, docs/results.md "No windup into infeasible targets"."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.columns.inverse_nets import MODELS_DIR
from neurocosim.fmu_session import FmuSession
from neurocosim.nn import load_onnx

H = 60.0                 # controller interval, s
WIDE = {"Lmin": -1e30, "Lmax": 1e30, "Vmin": -1e30, "Vmax": 1e30, "dLmax": 1e30, "dVmax": 1e30}
MOLE_FRACTIONS = {"logOffsetD": 0.0}    # the source's law (S1 Eqs. 5.12-5.15); the lab default is the log ratio


@pytest.fixture(scope="module")
def gmc(built_fmus):
    assert not built_fmus, built_fmus
    return fmu_path("GMC_NN_LabColumn", 2, DIST)


@pytest.fixture(scope="module")
def net():
    return load_onnx(MODELS_DIR / "LabColumn" / "inverse.onnx")[0]


def ranges(net):
    return dict(zip(net.input_names, map(tuple, net.input_ranges)))


def session(path, **values):
    s = FmuSession(path)
    s.initialize(values)
    return s


def upset_and_back(path, box, manual, hours=2.0):
    """Switch on at (0.90, 0.04) = setpoint with the moves `manual`, hold xD at 0.70 (L, V cannot
    give it: the targets are driven up) for `hours`, then give xD back: the xD_ss history (nominal,
    during: xD_ss and intD, after one step)."""
    with session(path, xD=0.90, xB=0.04, F=0.35, z=0.3, xD_sp=0.90, xB_sp=0.04, auto=True, targetBox=box,
                 L_manual=manual[0], V_manual=manual[1], **WIDE, **MOLE_FRACTIONS) as s:
        s.step(H)                                              # switch-on
        nominal = s.get("xD_ss")[0]
        s.set(xD=0.70)
        during = []
        for _ in range(int(hours * 60)):
            s.step(H)
            during.append(s.get("xD_ss", "intD"))
        s.set(xD=0.90)
        s.step(H)
        return nominal, np.array(during), s.get("xD_ss")[0]


def test_targets_stay_in_the_box_and_come_back_when_the_upset_goes(gmc, net):
    lo, hi = ranges(net)["xD"]
    top = hi + 0.1 * (hi - lo)
    nominal, during, after = upset_and_back(gmc, 0.1, net.forward([[0.35, 0.3, 0.90, 0.04]])[0])
    assert nominal == pytest.approx(0.90, abs=1e-6)
    assert during[:, 0].max() == pytest.approx(top, abs=1e-12)        # held at the box's edge ...
    assert np.all(during[:, 0] <= top + 1e-12)
    assert np.all(during[:, 1] == during[0, 1])                       # ... without integrating behind it
    assert after == pytest.approx(nominal, abs=1e-9)                  # back at once


def test_the_sources_unclipped_targets_wind_out(gmc, net):
    """The same upset with targetBox < 0 (the source's form): K1 e alone carries the target far out
    of the training box (the net's conditional integration holds the integral there, so it is back
    once the error is gone: the stress runs' lasting windup is the P term on an error that stays)."""
    lo, hi = ranges(net)["xD"]
    nominal, during, after = upset_and_back(gmc, -1.0, net.forward([[0.35, 0.3, 0.90, 0.04]])[0])
    assert during[:, 0].max() > hi + 0.5 * (hi - lo)
    assert np.all(during[:, 1] == during[0, 1])


def test_the_whole_target_holds_where_the_net_reaches_its_output_bound(gmc, net):
    """Switch-on from S1 Table 6.1's moves (x_B,SS below the net's range, where dL/dx_D,SS is
    steep): raising x_D,SS to the box's edge would put L at the net's output bound (the corner
    of issue 15), so the target is held, K1 e included, and the integral does not wind."""
    top = ranges(net)["xD"][1] + 0.1 * np.diff(ranges(net)["xD"])[0]
    with session(gmc, xD=0.90, xB=0.04, F=0.35, z=0.3, xD_sp=0.90, xB_sp=0.04, auto=True, targetBox=0.1,
                 L_manual=0.26, V_manual=0.37, **WIDE) as s:
        s.step(H)
        nominal = s.get("xD_ss", "xB_ss")
        assert net.forward([[0.35, 0.3, top, nominal[1]]])[0][0] >= 0.99 * net.output_ranges[0][1]
        s.set(xD=0.70)
        for _ in range(30):
            s.step(H)
            assert s.get("xD_ss", "intD") == [nominal[0], 0.0]
        s.set(xD=0.90)
        s.step(H)
        assert s.get("xD_ss")[0] == pytest.approx(nominal[0], abs=1e-12)


def test_switch_on_outside_the_box_stays_bumpless(gmc, net):
    """The open-loop moves of S1 Table 6.1 give x_B below the net's range: the box stretches to the
    switch-on targets, the first automatic move is the manual one."""
    with session(gmc, xD=0.889, xB=0.009, F=0.35, z=0.3, xD_sp=0.889, xB_sp=0.009, auto=True, targetBox=0.0,
                 L_manual=0.26, V_manual=0.37, **WIDE) as s:
        s.step(H)
        assert s.get("xB_ss")[0] < ranges(net)["xB"][0]
        np.testing.assert_allclose(s.get("L", "V"), [0.26, 0.37], rtol=1e-9)


@pytest.mark.parametrize("F_ref", [0.0, 0.35])
def test_clamp_feed_takes_the_net_at_its_training_edge(gmc, net, F_ref):
    r = ranges(net)
    F, z = 0.70, 0.45                                           # both above the training ranges
    for clamp in (0.0, 1.0):
        with session(gmc, xD=0.90, xB=0.04, F=0.35, z=0.3, xD_sp=0.90, xB_sp=0.04, auto=True, K1D=0.0, K2D=0.0,
                     K1B=0.0, K2B=0.0, F_ref=F_ref, clampFeed=clamp, **WIDE) as s:
            s.step(H)
            targets = s.get("xD_ss", "xB_ss")
            s.set(F=F, z=z)
            s.step(H)
            Fn = F_ref if F_ref > 0 else F
            if clamp:
                Fn, zn = min(Fn, r["F"][1]), min(z, r["z"][1])
            else:
                zn = z
            expect = net.forward([[Fn, zn, *targets]])[0] * (F / F_ref if F_ref > 0 else 1.0)
            np.testing.assert_allclose(s.get("L", "V"), expect, rtol=1e-9)


@pytest.mark.parametrize("corridor", [-1.0, 0.5])
def test_split_corridor_keeps_the_distillate_near_the_material_balance(gmc, corridor):
    """Switched on at moves with almost no distillate (V − L = 0.018 lbmol/h; the net's own answer to
    an x_D target above its range), the targets reproduce them; off (< 0) the moves stay (bumpless);
    splitCorridor 0.5 moves L down and V up by half the excess each, from the switch-on, until V − L
    is half the material balance's F (z − xB_ref)/(xD_ref − xB_ref), reported as bounds."""
    F, z, xD, xB, L0, V0 = 0.35, 0.27, 0.935, 0.026, 0.948, 0.966
    with session(gmc, xD=xD, xB=xB, F=F, z=z, xD_sp=xD, xB_sp=xB, auto=True, L_manual=L0, V_manual=V0,
                 splitCorridor=corridor, **WIDE) as s:
        for _ in range(2):
            s.step(H)
            L, V = s.get("L", "V")
            if corridor < 0:
                np.testing.assert_allclose([L, V], [L0, V0], rtol=1e-6)
                assert s.get("L_atBound", "V_atBound") == [False, False]
            else:
                d_mb = F * (z - xB) / (xD - xB)
                assert V - L == pytest.approx((1 - corridor) * d_mb, rel=1e-6)
                assert L + V == pytest.approx(L0 + V0, rel=1e-6)
                assert s.get("L_atBound", "V_atBound") == [True, True]


def test_ratio_feedforward_reports_the_scaled_net_bound(gmc, net):
    """With F_ref > 0 the net's moves are scaled by F / F_ref, so its output bound is too: at half the
    reference feed, an x_D target far above the net's range puts L at half the net's largest L, and
    that is reported as a bound (L_atBound; compared with the unscaled bound it was not) and the
    integral is held there."""
    F_ref, F = 0.35, 0.175
    moves = net.forward([[F_ref, 0.3, 0.90, 0.04]])[0] * F / F_ref
    with session(gmc, xD=0.90, xB=0.04, F=F, z=0.3, xD_sp=0.90, xB_sp=0.04, auto=True, F_ref=F_ref,
                 L_manual=moves[0], V_manual=moves[1], **WIDE, **MOLE_FRACTIONS) as s:
        s.step(H)
        assert not s.get("L_atBound")[0]
        s.set(xD=0.40)                                   # K1 e alone: x_D,SS ~ 1.9, the net at its top
        for _ in range(5):
            s.step(H)
        L, at_bound, intD = s.get("L", "L_atBound", "intD")
        assert L == pytest.approx(F / F_ref * net.output_ranges[0][1], rel=0.01)
        assert at_bound
        s.step(H)
        assert s.get("intD")[0] == intD                  # held: it would push L further into the bound


def law(x, c):
    """the shifted log ratio of gmc_law.h (logOffsetD / logOffsetB = c)"""
    return np.log((x + c) / (1.0 - x + c))


def law_inverse(y, c):
    return ((1.0 + c) * np.exp(y) - c) / (1.0 + np.exp(y))


def test_log_ratio_law_runs_the_gmc_in_the_transformed_composition(gmc, net):
    """logOffsetD = c: the xD loop's error, integral, bias and target are taken in ln((x + c)/(1 - x + c))
    (Eqs. 5.12-5.15 there), the target handed back to the net as a mole fraction; the switch-on stays
    bumpless, and however far x_D falls the target stays below 1 + c (in mole fractions K1 e alone takes
    it past 1.4 here)."""
    c, K1, K2, dt = 0.05, 2.0, 4.6, H / 3600.0
    moves = net.forward([[0.35, 0.3, 0.90, 0.04]])[0]
    with session(gmc, xD=0.90, xB=0.04, F=0.35, z=0.3, xD_sp=0.90, xB_sp=0.04, auto=True, logOffsetD=c,
                 K1D=K1, K2D=K2, L_manual=moves[0], V_manual=moves[1], **WIDE) as s:
        s.step(H)                                                      # switch-on
        ss0 = s.get("xD_ss")[0]
        np.testing.assert_allclose(s.get("L", "V"), moves, rtol=1e-9)   # bumpless
        s.set(xD=0.85)
        s.step(H)
        e = law(0.90, c) - law(0.85, c)
        assert s.get("intD")[0] == pytest.approx(e * dt, rel=1e-12)
        expect = law_inverse(law(ss0, c) - law(0.90, c) + law(0.85, c) + K1 * e + K2 * e * dt, c)
        assert s.get("xD_ss")[0] == pytest.approx(expect, rel=1e-12)
        s.set(xD=0.40)
        for _ in range(10):
            s.step(H)
            assert s.get("xD_ss")[0] < 1.0 + c


@pytest.mark.parametrize("w", [1.0, 0.5, 0.0])
def test_cross_coupling_scales_the_other_loops_feedback_into_each_move(gmc, net, w):
    """crossCoupling = w: L = NN_L(F, z, xD_ss, a_B + w (xB_ss - a_B)), V = NN_V(F, z, a_D + w (xD_ss - a_D),
    xB_ss), the anchors a the targets without feedback (here the switch-on targets: the references stay
    at the setpoints). w = 1 is the source's NN(F, z, xD_ss, xB_ss); w = 0 a loop's error moves only its MV."""
    F, z = 0.35, 0.3
    moves = net.forward([[F, z, 0.90, 0.04]])[0]
    with session(gmc, xD=0.90, xB=0.04, F=F, z=z, xD_sp=0.90, xB_sp=0.04, auto=True, crossCoupling=w,
                 L_manual=moves[0], V_manual=moves[1], **WIDE) as s:
        s.step(H)                                                      # switch-on: targets (0.90, 0.04)
        np.testing.assert_allclose(s.get("L", "V"), moves, rtol=1e-9)
        np.testing.assert_allclose(s.get("xD_ss", "xB_ss"), [0.90, 0.04], atol=1e-9)
        a = np.array(s.get("xD_ss", "xB_ss"))
        s.set(xD=0.89)                                                 # an xD error alone
        s.step(H)
        ssD, ssB = s.get("xD_ss", "xB_ss")
        assert ssB == pytest.approx(a[1], abs=1e-12) and ssD > a[0]
        L, V = s.get("L", "V")
        assert L == pytest.approx(net.forward([[F, z, ssD, a[1]]])[0][0], rel=1e-9)
        assert V == pytest.approx(net.forward([[F, z, a[0] + w * (ssD - a[0]), ssB]])[0][1], rel=1e-9)
        if w == 0.0:
            assert V == pytest.approx(moves[1], rel=1e-9)               # the xD loop left V alone
        else:
            assert abs(V - moves[1]) > 1e-4 * moves[1]
        s.set(xB=0.045)                                                # and an xB error
        s.step(H)
        ssD, ssB = s.get("xD_ss", "xB_ss")
        L, V = s.get("L", "V")
        assert L == pytest.approx(net.forward([[F, z, ssD, a[1] + w * (ssB - a[1])]])[0][0], rel=1e-9)
        assert V == pytest.approx(net.forward([[F, z, a[0] + w * (ssD - a[0]), ssB]])[0][1], rel=1e-9)
