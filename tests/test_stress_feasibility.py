"""experiments/columns/stress_feasibility.py: whether the plant can hold a stress run's setpoints
inside the MV limits at all, from the plant FMU's own steady states."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import DIST, fmu_path
from neurocosim.experiments.columns.stress_feasibility import Box, Reachability, describe, mv_box, run_feasibility
from neurocosim.fmu_session import FmuSession

LAB_NOMINAL = (0.35, 0.3, 0.80, 0.92, 0.025)          # F lbmol/h, z, η, x_D, x_B
LAB_MOVES = (0.26, 0.37)                             # S1 Table 6.1's open-loop moves, lbmol/h


@pytest.fixture
def lab(built_fmus):
    assert not built_fmus, built_fmus
    reach = Reachability(fmu_path("LabColumn", 2, DIST), mv_box("LabColumn"), 0.01)
    yield reach
    reach.close()


def test_the_nominal_setpoint_is_held_inside_the_limits(lab):
    lv = lab._solve(LAB_NOMINAL, LAB_MOVES)
    p = lab.at(LAB_NOMINAL, LAB_NOMINAL, lv)
    assert p["solved"] and p["inside"] and p["eD"] == p["eB"] == 0.0
    assert lab.box.inside(p["L"], p["V"])
    d, b = lab.plant.steady(F=0.35, z=0.3, L=p["L"], V=p["V"], eta=0.80)
    assert d == pytest.approx(0.92, abs=1e-6) and b == pytest.approx(0.025, abs=1e-6)


def test_input_multiplicity_does_not_make_a_reachable_setpoint_infeasible(lab):
    """Stress run 12 (lab, seed 1), 50-55 h: x_D 0.8966, x_B 0.0690 at z 0.20 holds both at
    L, V ≈ 9.3, 8.3 lbmol/h (outside the box; where a solve from Table 6.1's moves lands) and at
    ≈ 0.056, 0.110 (where every controller ran it): the box's starts find the second."""
    q = (0.2698, 0.1962, 0.8503, 0.89661, 0.069041)
    far = lab._solve(q, LAB_MOVES)
    assert far is not None and not lab.box.inside(*far)
    p = lab.at(q, q, far)
    assert p["inside"] and p["L"] < 0.2 and p["V"] < 0.3


def test_a_box_too_small_for_the_setpoint_gives_the_smallest_error_and_an_infeasible_run(lab):
    """With V capped below what the nominal setpoint needs, the sample lies outside, its smallest
    reachable error is positive and no better than the best of a grid over the box, and a run whose
    scored window sits there is infeasible, with the reason named."""
    lv = lab._solve(LAB_NOMINAL, LAB_MOVES)
    lab.box = Box(0.0321, 2.243, 0.0832, 0.6 * lv[1])
    p = lab.at(LAB_NOMINAL, LAB_NOMINAL, lv)
    assert p["solved"] and not p["inside"] and max(p["eD"], p["eB"]) > 0.01
    grid = [max(lab._errors(0.35, 0.3, 0.80, L, V, 0.92, 0.025))
            for L in np.linspace(lab.box.Lmin, lab.box.Lmax, 9) for V in np.linspace(lab.box.Vmin, lab.box.Vmax, 9)]
    assert max(p["eD"], p["eB"]) <= min(grid) + 1e-9
    traces = {"time": np.array([0.0, 20.0 * 3600]), "disturbances.y[1]": np.full(2, 0.35),
              "disturbances.y[2]": np.full(2, 0.3), "disturbances.y[3]": np.full(2, 0.80)}
    f = run_feasibility([(5.0, 10.0, False), (10.0, 15.0, True)], [], (0.92, 0.025), traces, lab,
                        (LAB_NOMINAL, lv))
    assert not f["feasible"] and len(f["windows"]) == 1 and f["windows"][0]["outside_h"] == 5.0
    assert describe(f, lab.box).startswith("no: 10–15 h, V up to")


@pytest.mark.parametrize("column, inputs, products", [
    # the steady-state iteration stops improving at |f| ≈ 3e-10 per h, above the 1e-11 it aims for:
    # accepted at the rounding level (column.c STEADY_ROUNDING_TOL)
    ("HighPurityColumn", {"F": 592.069, "z": 0.0800643, "L": 129.222, "V": 166.396, "eta": 0.847937}, (0.99816, 0.00027)),
    # the pseudo-transient's step collapsed at |f| 4.5e-5 per h (η 0.731756 and 0.73176 converged):
    # the continuation restarts from the kept state (STEADY_RESTARTS)
    ("LabColumn", {"F": 0.313725, "z": 0.342666, "L": 0.251977, "V": 0.355743, "eta": 0.73175}, (0.89987, 0.019997)),
])
def test_the_plant_initializes_where_the_steady_state_iteration_used_to_fail(built_fmus, column, inputs, products):
    """Ordinary moves on which fmi2ExitInitializationMode used to fail; the steady state lies
    between its neighbours'."""
    assert not built_fmus, built_fmus
    s = FmuSession(fmu_path(column, 2, DIST))
    try:
        s.initialize(inputs)
        xD, xB = s.get("xD", "xB")
        assert xD == pytest.approx(products[0], abs=2e-5) and xB == pytest.approx(products[1], rel=2e-2)
    finally:
        s.close()


def test_the_command_refuses_a_run_not_drawn_no_runs_and_a_missing_results_file(tmp_path, capsys):
    from neurocosim.experiments.columns.stress_feasibility import main

    for argv, message in ((["--column", "LabColumn", "--runs", "5", "--only", "7"], "not among the 5 drawn"),
                          (["--column", "LabColumn", "--runs", "0"], "at least 1"),
                          (["--column", "LabColumn", "--results", str(tmp_path / "none.json")], "no such file")):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out", str(tmp_path / "out")])
        assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out" / "feasibility.md").exists()


def test_the_report_is_written_again_from_stored_verdicts(tmp_path, capsys):
    """--verdicts: the verdicts depend on the scenarios alone, so a new results.json gets its report from
    an earlier feasibility.json without solving again; verdicts of another draw are refused."""
    import json

    from neurocosim.experiments.columns.stress import draw_scenarios
    from neurocosim.experiments.columns.stress_feasibility import main

    verdict = {"feasible": True, "windows": [], "unsolved": 0}
    (tmp_path / "v.json").write_text(json.dumps({"LabColumn": {str(k): verdict for k in range(3)}}))
    results = {"LabColumn": {"PI_FF": [{"run": k, "in_control": k != 1} for k in range(3)]}}
    (tmp_path / "r.json").write_text(json.dumps(results))
    main(["--column", "LabColumn", "--runs", "3", "--verdicts", str(tmp_path / "v.json"),
          "--results", str(tmp_path / "r.json"), "--out", str(tmp_path / "out")])
    text = (tmp_path / "out" / "feasibility.md").read_text()
    assert "Feasible runs: **3/3**" in text and "| PI_FF | 2/3 | 2/3 | 2/3 |" in text
    seeds = [s.seed for s in draw_scenarios("LabColumn", 3, 1)]
    assert json.loads((tmp_path / "out" / "feasibility.json").read_text()) == \
        {"LabColumn": {str(k): {**verdict, "scenario_seed": seeds[k]} for k in range(3)}}      # the draw recorded
    stamped = tmp_path / "out" / "feasibility.json"
    with pytest.raises(SystemExit) as exc:                     # stamped verdicts against another draw
        main(["--column", "LabColumn", "--runs", "3", "--seed", "2", "--verdicts", str(stamped), "--out", str(tmp_path / "o3")])
    assert exc.value.code == 2 and "of another draw" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--column", "LabColumn", "--runs", "4", "--verdicts", str(tmp_path / "v.json"), "--out", str(tmp_path / "o2")])
    assert exc.value.code == 2 and "no verdicts for LabColumn run(s) 3" in capsys.readouterr().err
    for bad in ('{"LabColumn": [1, 2]}', '{"LabColumn": {"0": {"feasible": true}}}', "not json"):
        (tmp_path / "bad.json").write_text(bad)
        with pytest.raises(SystemExit) as exc:
            main(["--column", "LabColumn", "--runs", "1", "--verdicts", str(tmp_path / "bad.json"), "--out", str(tmp_path / "o4")])
        assert exc.value.code == 2 and "bad.json" in capsys.readouterr().err
