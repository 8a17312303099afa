"""NN_MBC (constrained NN model-based control, S1 §8.4.2, Eq. 8.1) against onnxruntime and
hand-computed steps of its law: the embedded forward net, the bumpless switch-on, the bounded solve
meeting reachable targets, conditional integration at a bound, bad input, the resource check.
(The constant-setpoint wiring of both columns is in test_controllers.py.)"""
from __future__ import annotations


import numpy as np
import onnxruntime
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.columns.forward_nets import forward_xy
from neurocosim.experiments.columns.inverse_nets import MODELS_DIR
from neurocosim.fmu_session import FmuSession
from neurocosim.fmubuild.controller_fmus import CONTROLLER_DEFAULTS, nn_mbc_defaults
from neurocosim.steady.data import read_csv
from test_controllers import assert_refuses_foreign_and_missing_net

H = 60.0
DT = H / 3600.0
WIDE = {"Lmin": 1e-6, "Lmax": 1e30, "Vmin": 1e-6, "Vmax": 1e30, "dLmax": 1e30, "dVmax": 1e30}


@pytest.fixture(scope="module")
def fmus(built_fmus):
    assert not built_fmus, built_fmus
    return {c: fmu_path(f"NN_MBC_{c}", 2, DIST) for c in ("LabColumn", "HighPurityColumn")}


def session(path, **values):
    s = FmuSession(path)
    s.initialize(values)
    return s


def forward(column):
    sess = onnxruntime.InferenceSession(str(MODELS_DIR / column / "forward.onnx"), providers=["CPUExecutionProvider"])

    def f(F, z, L, V):
        X = np.atleast_2d(np.column_stack([F, z, np.divide(L, F), np.divide(V, F)]))
        return np.hstack(sess.run(["lxD", "lxB"], {n: X[:, [k]] for k, n in enumerate(("F", "z", "LF", "VF"))}))
    return f


def logit(x):
    return np.log(x / (1 - x))


@pytest.mark.parametrize("column", ["LabColumn", "HighPurityColumn"])
def test_embedded_forward_net_equals_onnxruntime(fmus, column):
    """With no model lag the prediction output is the net at the moves of the last interval: in
    manual at each test point's (F, z, L, V) it equals onnxruntime's to 1e-9 (log-odds)."""
    X, _ = forward_xy(read_csv(MODELS_DIR / column / "test.csv"))
    ref = forward(column)(X[:, 0], X[:, 1], X[:, 2] * X[:, 0], X[:, 3] * X[:, 0])
    got = []
    with session(fmus[column], tauModelD=0.0, tauModelB=0.0, **WIDE) as s:
        for F, z, LF, VF in X:
            s.set(F=F, z=z, L_manual=LF * F, V_manual=VF * F)
            s.step(H)                          # applies the moves
            s.step(H)                          # predicts from them
            got.append(logit(np.array(s.get("xD_pred", "xB_pred"))))
    np.testing.assert_allclose(np.array(got), ref, atol=1e-9 * max(1.0, np.abs(ref).max()), rtol=0)


@pytest.mark.parametrize("law", [0, 1])
def test_switch_on_is_bumpless_and_the_solve_meets_reachable_targets(fmus, law):
    """Lab, wide limits, model lag off: switching on with the setpoints at the measurements keeps
    the manual moves; after a setpoint step the moves make the net (with the bias) hit the targets
    of the GMC reference law (law 0: on the mole fractions, 1: on their log-odds) computed here by
    hand, and the residual is ~0."""
    col = "LabColumn"
    d = CONTROLLER_DEFAULTS[col]
    f = forward(col)
    F, z, L0, V0, xD, xB = 0.35, 0.3, 0.3, 0.42, 0.905, 0.03
    with session(fmus[col], F=F, z=z, xD=xD, xB=xB, xD_sp=xD, xB_sp=xB, L_manual=L0, V_manual=V0,
                 tauModelD=0.0, tauModelB=0.0, moveWeight=0.0, lawSpace=law, **WIDE) as s:
        s.step(H)
        s.step(H)
        s.set(auto=True)
        s.step(H)
        np.testing.assert_allclose(s.get("L", "V"), [L0, V0], rtol=1e-7)
        assert s.get("L_atBound", "V_atBound") == [False, False]
        spD, spB = 0.92, 0.025
        s.set(xD_sp=spD, xB_sp=spB)
        s.step(H)
        p = f(F, z, L0, V0)[0]                      # the prediction: the net at the moves applied
        x = np.array([xD, xB])
        ref = x + DT / (np.array([d["tauRD"], d["tauRB"]]) + DT) * (np.array([spD, spB]) - x)
        g = logit if law else (lambda v: v)
        e = g(ref) - g(x)
        lss = g(x) + np.array([d["K1D"], d["K1B"]]) * e + np.array([d["K2D"], d["K2B"]]) * e * DT
        yss = 1 / (1 + np.exp(-lss)) if law else lss
        np.testing.assert_allclose(s.get("xD_ss", "xB_ss"), yss, rtol=1e-12)
        target = logit(yss) - (logit(x) - p)
        L, V = s.get("L", "V")
        np.testing.assert_allclose(f(F, z, L, V)[0], target, atol=1e-6)
        assert s.get("solveResidual")[0] < 1e-6
        assert L > L0 and s.get("solveIterations")[0] <= 30
        assert s.get("inputMultiplicity") == [False]


def test_integral_is_held_while_the_solve_sits_at_a_bound(fmus):
    """Targets no move within L <= Lmax reaches: L sits at Lmax (L_atBound), the residual is the
    unmet part, the xD integral does not wind; with the setpoint back below, it integrates again."""
    col = "LabColumn"
    with session(fmus[col], F=0.35, z=0.3, xD=0.90, xB=0.03, xD_sp=0.90, xB_sp=0.03, L_manual=0.3, V_manual=0.42,
                 Lmax=0.3, tauModelD=0.0, tauModelB=0.0) as s:
        s.step(H)
        s.set(auto=True)
        s.step(H)
        s.set(xD_sp=0.95)
        for _ in range(20):
            s.step(H)
        assert s.get("L")[0] == pytest.approx(0.3)
        assert s.get("L_atBound") == [True]
        assert s.get("solveResidual")[0] > 0.01
        assert s.get("intD")[0] == 0.0                  # held in the direction into the bound
        s.set(xD_sp=0.85)
        for _ in range(40):                             # until the reference is below the measurement
            s.step(H)
        assert s.get("xD_ref")[0] < 0.90
        assert s.get("intD")[0] < 0.0                   # back toward the inside: integrates at once
        assert s.get("L")[0] < 0.3


def test_bad_input_is_logged_and_never_crashes(fmus):
    d = CONTROLLER_DEFAULTS["LabColumn"]
    with session(fmus["LabColumn"], F=0.35, z=0.3, xD=0.90, xB=0.03, auto=True) as s:
        s.step(H)
        for values in ({"xD_sp": 1.5, "xB_sp": -0.2}, {"xD": 1.2, "xB": -0.05}, {"F": 0.0}, {"F": -1.0, "z": 2.0}):
            s.set(**values)
            s.step(H)
            L, V = s.get("L", "V")
            assert np.isfinite(L) and np.isfinite(V)
            assert d["Lmin"] <= L <= d["Lmax"] and d["Vmin"] <= V <= d["Vmax"]
        with pytest.raises(Exception):
            s.set(xD=float("nan"))                      # refused by the glue, not passed on
        s.set(F=0.35, z=0.3, xD=0.9, xB=0.03, xD_sp=0.9, xB_sp=0.03)
        s.step(H)
        assert np.all(np.isfinite(s.get("L", "V")))


def test_refuses_a_foreign_or_missing_network(fmus, tmp_path):
    assert_refuses_foreign_and_missing_net(fmus["LabColumn"], "forward.onnx", tmp_path)


def test_stress_and_the_loop_ssps_take_nn_mbc():
    """`neurocosim stress --controllers NN_MBC[...]` runs the column's NN_MBC FMU in the loop."""
    from neurocosim.experiments.columns.closed_loop_ssp import controller_fmu
    from neurocosim.experiments.columns.stress import parse_controller

    assert parse_controller("NN_MBC[moveWeight=1,eta=0.7]") == ("NN_MBC", {"moveWeight": 1.0, "eta": 0.7})
    assert [controller_fmu("NN_MBC", c) for c in ("LabColumn", "HighPurityColumn")] == \
        ["NN_MBC_LabColumn", "NN_MBC_HighPurityColumn"]
    assert controller_fmu("GMC_NN_ratio", "LabColumn") == "GMC_NN_LabColumn"
    assert controller_fmu("PI_FF", "HighPurityColumn") == "PI_FF"


@pytest.mark.parametrize("column", ["LabColumn", "HighPurityColumn"])
def test_committed_forward_nets_fit_their_data_with_the_right_gain_directions(column):
    """The committed forward.onnx was trained on the committed CSVs (SHA-256 in its metadata: the lab's
    the inverse nets' design data, the high-purity column's the forward solves over the stress range),
    has the design model's gain directions and det < 0 at every training point, and predicts the
    specification range (the inverse nets' test set) within 0.02 mf (lab) / 2e-3 mf (high purity) and
    the high-purity forward test set (x_D down to 0.95, x_B up to 0.01) within 0.05 mf — what the bias
    feedback has to absorb."""
    from neurocosim.experiments.columns.forward_nets import data_files, wrong_directions
    from neurocosim.nn import load_onnx
    from neurocosim.steady.data import file_sha256

    files = data_files(column)
    net, meta = load_onnx(MODELS_DIR / column / "forward.onnx")
    for k in ("train", "selection", "test"):
        assert meta[f"{k}_data"] == files[k]
        assert meta[f"{k}_data_sha256"] == file_sha256(MODELS_DIR / column / files[k])
    X, _ = forward_xy(read_csv(MODELS_DIR / column / files["train"]))
    assert wrong_directions(net, X) == 0.0
    inv = lambda l: 1 / (1 + np.exp(-l))
    Xt, Yt = forward_xy(read_csv(MODELS_DIR / column / "test.csv"))
    err = np.abs(inv(net.forward(Xt)) - inv(Yt)).max()
    assert err < (0.02 if column == "LabColumn" else 2e-3), err
    if column == "HighPurityColumn":
        Xt, Yt = forward_xy(read_csv(MODELS_DIR / column / files["test"]))
        err = np.abs(inv(net.forward(Xt)) - inv(Yt)).max()
        assert err < 0.05, err


def test_stress_only_runs_the_same_scenarios():
    """--only picks runs of the full draw unchanged (each run's draws depend on (seed, run) alone) and
    refuses a run number that was not drawn."""
    from dataclasses import asdict

    from neurocosim.experiments.columns.stress import draw_scenarios, select_runs

    full = draw_scenarios("HighPurityColumn", 10, 1)
    picked = select_runs(full, [7, 3])
    assert [s.run for s in picked] == [3, 7]
    assert [asdict(s) for s in picked] == [asdict(full[3]), asdict(full[7])]
    assert [asdict(s) for s in draw_scenarios("HighPurityColumn", 4, 1)] == [asdict(s) for s in full[:4]]
    assert select_runs(full, None) is full
    with pytest.raises(ValueError, match="not among"):
        select_runs(full, [10])


@pytest.mark.parametrize("floor", [0.1, 0.0])
def test_a_measured_impurity_of_zero_counts_as_the_floor(fmus, floor):
    """High purity: a noisy x_B sample of 0 (the analyser's 1e-4 mf noise is the size of the impurity)
    enters the log-odds law as impurityFloor × the reference's impurity: the x_B target is the hand-
    computed law at logit(0.1 × 0.001), near the setpoint's decade; with the floor off, at the 1e-7 clip,
    one sample asks for x_B ≈ 0.9."""
    col = "HighPurityColumn"
    d = {**nn_mbc_defaults(col), "K1B": 2.0}           # K1B = 1 would put the target at the reference
    with session(fmus[col], F=800.0, z=0.12, xD=0.999, xB=0.001, xD_sp=0.999, xB_sp=0.001, L_manual=180.0,
                 V_manual=258.0, tauModelD=0.0, tauModelB=0.0, impurityFloor=floor, K1B=d["K1B"]) as s:
        s.step(H)
        s.set(auto=True)
        s.step(H)
        s.set(xB=0.0)
        s.step(H)
        lm = logit(max(floor * 0.001, 1e-7))
        e = logit(0.001) - lm
        lss = lm + d["K1B"] * e + d["K2B"] * e * DT
        np.testing.assert_allclose(logit(s.get("xB_ss")[0]), lss, rtol=1e-9)
        assert (s.get("xB_ss")[0] < 0.02) == (floor > 0)


def _after_feed_step(path, ff: int, z1: float):
    """High purity, auto at the measurements, then the measured z steps to z1 (no feed filter): the
    moves of the first interval after it and the net's log-odds at the previous moves and feed."""
    with session(path, F=800.0, z=0.12, xD=0.999, xB=0.001, xD_sp=0.999, xB_sp=0.001, L_manual=180.0,
                 V_manual=258.0, feedforwardMoves=ff) as s:
        s.step(H)
        s.set(auto=True)
        for _ in range(3):
            s.step(H)
        L0, V0 = s.get("L", "V")
        s.set(z=z1)
        s.step(H)
        return np.array([L0, V0]), np.array(s.get("L", "V"))


def test_feedforward_moves_are_not_damped_by_the_move_weight(fmus):
    """feedforwardMoves: the move weight (1000 here) counts the moves from the previous ones shifted by
    the feed change's own: a z step 0.12 → 0.15 moves the net's x_B log-odds at the old moves by ~13;
    the first interval's moves bring the net at the new feed back to within 2 % of that of its outputs
    before the step (the steady-state feedforward; the model lag keeps the prediction, so the law's
    targets, near the old values), where without it the weight leaves more than 20 %; without a feed
    change both give the same moves."""
    col = "HighPurityColumn"
    f = forward(col)
    u0, u_ff = _after_feed_step(fmus[col], 1, 0.15)
    _, u_plain = _after_feed_step(fmus[col], 0, 0.15)
    before = f(800.0, 0.12, *u0)[0]
    step = np.abs(f(800.0, 0.15, *u0)[0] - before).max()
    miss_ff = np.abs(f(800.0, 0.15, *u_ff)[0] - before).max()
    miss_plain = np.abs(f(800.0, 0.15, *u_plain)[0] - before).max()
    assert step > 5.0
    assert miss_ff < 0.02 * step and miss_plain > 0.2 * step
    assert np.all(np.abs(u_ff - u0) > 2 * np.abs(u_plain - u0))
    np.testing.assert_array_equal(_after_feed_step(fmus[col], 1, 0.12)[1], _after_feed_step(fmus[col], 0, 0.12)[1])


def _switch_on_after_a_manual_move(path, ff: int):
    """High purity at a constant feed: manual, then V_manual moved by +10 lbmol/h one interval before
    the switch-on; the moves of the first automatic interval."""
    with session(path, F=800.0, z=0.12, xD=0.999, xB=0.001, xD_sp=0.999, xB_sp=0.001, L_manual=180.0,
                 V_manual=258.0, feedforwardMoves=ff) as s:
        s.step(H)
        s.set(V_manual=268.0)
        s.step(H)
        s.set(auto=True)
        s.step(H)
        return s.get("L", "V")


def test_a_manual_move_before_the_switch_on_is_not_a_feed_change(fmus):
    """feedforwardMoves shifts the move reference by the feed change alone: a manual move just before
    the switch-on, at a constant feed, gives the same first automatic moves as without it."""
    path = fmus["HighPurityColumn"]
    np.testing.assert_array_equal(_switch_on_after_a_manual_move(path, 1), _switch_on_after_a_manual_move(path, 0))


def test_stress_replaces_an_earlier_reports_figures(built_fmus, tmp_path):
    """A second report into the same folder leaves no figure of the first (report.md is replaced too)."""
    from neurocosim.experiments.columns.stress import stress

    stale = tmp_path / "worst_LabColumn_NN_MBC_7.png"
    stale.write_bytes(b"an earlier run's figure")
    scores = stress(["LabColumn"], ["NN_MBC"], runs=2, seed=1, out=tmp_path, workers=1, echo=lambda _: None,
                    only=[0])
    assert [r["run"] for r in scores["LabColumn"]["NN_MBC"]] == [0]
    assert sorted(p.name for p in tmp_path.glob("worst_*.png")) == ["worst_LabColumn_NN_MBC_0.png"]
    assert "worst_LabColumn_NN_MBC_0.png" in (tmp_path / "report.md").read_text()
