"""S1 §6.1 metrics (docs/sources.md D10) by hand, and `neurocosim reproduce` end to end on one test (dask local cluster)."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.experiments.columns.metrics import run_metrics, window_metrics
from neurocosim.experiments.columns.published import PERFORMANCE, WINDOWS


def test_window_metrics_by_hand():
    t = np.arange(0, 7) * 60.0                      # samples at 0..6 min
    xD = np.array([0.90, 0.91, 0.89, 0.90, 0.92, 0.90, 0.90])
    xB = np.full(7, 0.02)
    sp = np.full(7, 0.90)
    L = np.array([1.0, 1.0, 1.2, 1.1, 1.1, 1.0, 1.0])
    V = np.array([2.0, 2.1, 2.1, 2.1, 2.0, 2.0, 2.2])
    m = window_metrics(t, xD, xB, sp, np.full(7, 0.02), L, V, (60 / 3600, 5 * 60 / 3600))   # samples 2..5
    assert m["ISE_xD"] == pytest.approx(0.01 ** 2 + 0 + 0.02 ** 2 + 0)
    assert m["IAE_xD"] == pytest.approx(0.01 + 0 + 0.02 + 0)
    assert m["ISE_xB"] == 0.0
    assert m["VT_L"] == pytest.approx(0.2 + 0.1 + 0.0 + 0.1)       # |u_k - u_{k-1}| for k = 2..5
    assert m["VT_V"] == pytest.approx(0.0 + 0.0 + 0.1 + 0.0)


def test_published_tables_have_every_window():
    for (table, controller), rows in PERFORMANCE.items():
        column = "LabColumn" if table == "6.1" else "HighPurityColumn"
        assert [r[0] for r in rows] == [w[1] for w in WINDOWS[column]]
        assert all(len(r) == 7 for r in rows)


def test_reproduce_one_test(built_fmus, tmp_path):
    assert not built_fmus, built_fmus
    from neurocosim.experiments.columns.reproduce import reproduce

    out = reproduce(tmp_path, workers=1, tests=[("6.1", "PI_FF")], echo=lambda s: None)
    report = (tmp_path / "report.md").read_text()
    assert "Table 6.1 — PI_FF" in report
    assert f"/ {PERFORMANCE[('6.1', 'PI_FF')][0][1]:.3g}" in report          # published value beside ours
    rows = out["metrics"][("6.1", "PI_FF")]
    assert [r["t_end"] for r in rows] == [w[1] for w in WINDOWS["LabColumn"]]
    r = out["runs"][("6.1", "PI_FF")]["result"]
    again = run_metrics(r, WINDOWS["LabColumn"], 0.01)
    assert again == rows
    assert (tmp_path / "table_6_1.png").stat().st_size > 10_000
    assert (tmp_path / "runs" / "Table6_1_PI_FF" / "results.csv").exists()


def test_pi_tuning_search_records_the_best(built_fmus, tmp_path):
    assert not built_fmus, built_fmus
    import json

    from neurocosim.experiments.columns.closed_loop_ssp import closed_loop_system, recorded_tuning
    from neurocosim.experiments.columns.tuning import ZN, tune_pi

    rec = tune_pi("LabColumn", tmp_path, workers=1, f_grid=(0.5, 1.0), m_grid=(1.0,), record_dir=tmp_path / "rec",
                  echo=lambda s: None)
    saved = json.loads((tmp_path / "rec" / "LabColumn_PI_FF.json").read_text())
    assert saved == rec and saved["date"] and len(saved["scores"]) == 2
    best = min(saved["scores"], key=lambda s: (s["windows_out_of_control"], s["score"]))
    assert (saved["best"]["f"], saved["best"]["m"]) == (best["f"], best["m"])
    assert saved["best"]["KcD"] == best["f"] * ZN["LabColumn"]["KcD"]
    # the committed tuning is what the closed-loop SSPs carry
    committed = recorded_tuning("LabColumn", "PI_FF")
    controller = next(c for c in closed_loop_system("6.1", "PI_FF").system.elements if c.name == "controller")
    params = {p.name: p.value for p in controller.parameter_bindings[0].parameter_set.parameters}
    assert committed and all(params[k] == v for k, v in committed.items())


def test_gmc_tuning_procedure(built_fmus, tmp_path):
    """K2 = 0: K1 raised until the moves oscillate, then backed off one step; K2 raised after."""
    assert not built_fmus, built_fmus
    import json

    from neurocosim.experiments.columns.tuning import OSCILLATION_VT, tune_gmc

    rec = tune_gmc("LabColumn", tmp_path, workers=1, k1_grid=(1.0, 2.0), k2t_grid=(0.5, 1.0),
                   record_dir=tmp_path / "rec", echo=lambda s: None)
    assert json.loads((tmp_path / "rec" / "LabColumn_GMC_NN.json").read_text()) == rec
    gentle, strong = rec["K1_phase"]
    assert not gentle["oscillates"]
    assert strong["oscillates"] == (strong["pinned"] or strong["VT"] > OSCILLATION_VT * gentle["VT"])
    assert rec["best"]["K1"] == (1.0 if strong["oscillates"] else 2.0)
    assert [r["K2T"] for r in rec["K2_phase"]] == [0.5, 1.0] and isinstance(rec["found"], bool)


def test_sweep_over_seeds(built_fmus, tmp_path):
    assert not built_fmus, built_fmus
    import json

    from neurocosim.experiments.columns.sweep import seed_overrides, sweep
    from neurocosim.experiments.columns.closed_loop_ssp import SEEDS

    assert seed_overrides("6.1", 0) == {"disturbances.seed": SEEDS["6.1"], "instruments.seed": SEEDS["6.1"] + 1}
    out = sweep("6.1", "PI_FF", 3, tmp_path, workers=1, echo=lambda s: None)
    rows = out["windows"]
    assert [r["t_end"] for r in rows] == [w[1] for w in WINDOWS["LabColumn"]]
    assert all(r["runs"] == 3 for r in rows)
    kept = [r for r in rows if r["in_control"] > 1]                   # statistics of the runs in control
    assert kept and all(r["ISE_xD"]["std"] > 0 for r in kept)         # the seeds really differ
    assert rows[0]["ISE_xB"]["published"] == PERFORMANCE[("6.1", "PI_FF")][0][1]
    assert json.loads((tmp_path / "sweep_6_1_PI_FF.json").read_text())["windows"] == rows


def test_nn_mbc_in_tune_and_sweep(built_fmus, tmp_path):
    """NN_MBC is tuned by GMC_NN's procedure (its own record) and swept against the GMC_NN's
    published rows (Ch. VI has none for it); sweep --all's report carries every sweep it ran."""
    assert not built_fmus, built_fmus
    import json

    from neurocosim.experiments.columns.sweep import all_sweeps, sweep_all
    from neurocosim.experiments.columns.tuning import tune_gmc

    rec = tune_gmc("LabColumn", tmp_path, workers=1, k1_grid=(1.0,), k2t_grid=(1.0,), record_dir=tmp_path / "rec",
                   echo=lambda s: None, controller="NN_MBC")
    assert rec["controller"] == "NN_MBC" and rec["best"]["K1D"] == 1.0
    assert json.loads((tmp_path / "rec" / "LabColumn_NN_MBC.json").read_text()) == rec
    assert ("6.4", "NN_MBC") in all_sweeps() and ("6.1", "PI_FF") in all_sweeps()
    md = sweep_all(2, tmp_path / "sweep", workers=1, tests=[("6.1", "NN_MBC")], echo=lambda s: None).read_text()
    assert "## Table 6.1, NN_MBC" in md and "(published: GMC_NN)" in md
    data = json.loads((tmp_path / "sweep" / "sweep_6_1_NN_MBC.json").read_text())
    assert data["published_of"] == "GMC_NN"
    assert data["windows"][0]["ISE_xB"]["published"] == PERFORMANCE[("6.1", "GMC_NN")][0][1]
    assert f"{data['windows'][0]['ISE_xB']['published']:.3g}" in md


def _series(hours: float = 60.0, **columns) -> np.ndarray:
    t = np.arange(0.0, hours * 3600.0 + 1.0, 60.0)
    names = ["time", *columns]
    out = np.zeros(len(t), dtype=[(n, float) for n in names])
    out["time"] = t
    for n, f in columns.items():
        out[n] = f(t / 3600.0)
    return out


def test_turn_arounds_by_hand():
    """After the 30-h step L jumps by 1 and then falls back by 0.5 within the hour (a turn-around);
    V jumps and keeps rising (none); at the other upsets nothing moves (none)."""
    from neurocosim.experiments.columns.series_findings import turn_arounds

    step = lambda h: (h >= 30.0).astype(float)
    r = _series(**{"controller.L": lambda h: step(h) * (1.0 - 0.5 * np.clip(h - 30.1, 0.0, 1.0)),
                   "controller.V": lambda h: step(h) * (1.0 + 0.5 * np.clip(h - 30.1, 0.0, 1.0))})
    rows = {(x["t_h"], x["mv"]): x for x in turn_arounds(r)}
    assert rows[(30.0, "L")]["early"] == pytest.approx(1.0) and rows[(30.0, "L")]["later"] == pytest.approx(-0.5)
    assert rows[(30.0, "L")]["turns"] and not rows[(30.0, "V")]["turns"]
    assert sum(x["turns"] for x in rows.values()) == 1 and len(rows) == 12


def test_finding_8_by_hand():
    """x_B,SS below zero for 1 % of the closed-loop time with bounded MVs and the window in control:
    holds; for 10 % of the time: not 'brief'."""
    from neurocosim.experiments.columns.published import WINDOWS
    from neurocosim.experiments.columns.series_findings import finding_8

    ranges = np.array([[0.0, 2.0], [0.0, 2.0]])
    metrics = [{"t_end": w[1], "in_control": True} for w in WINDOWS["LabColumn"]]
    for width, holds in ((0.5, True), (5.0, False)):
        r = _series(**{"controller.xB_ss": lambda h, w=width: np.where((h > 30.0) & (h <= 30.0 + w), -0.001, 0.02),
                       "controller.xD_ss": lambda h: np.full_like(h, 0.9), "controller.xD_op": lambda h: np.full_like(h, 0.92),
                       "controller.xB_op": lambda h: np.full_like(h, 0.025), "controller.L": lambda h: np.full_like(h, 0.3),
                       "controller.V": lambda h: np.full_like(h, 0.4)})
        text, ok, numbers = finding_8(r, metrics, ranges, WINDOWS["LabColumn"])
        assert ok is holds, numbers
        assert "min x_B,SS -0.001" in numbers and "mean x_SS − setpoint x_D -0.02" in numbers
