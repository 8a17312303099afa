"""`neurocosim stress` with bad controller overrides and failing runs: an override that names no
settable parameter, or lies outside the range the controller FMU declares, is refused before any run
starts (one line, the FMU's own name for the fix); a run that stops with an FMU error keeps its score
on what it recorded, the report lists it with the FMU's message, and no figure is attempted for a run
that recorded nothing."""
from __future__ import annotations

from dataclasses import asdict

import pytest

from neurocosim.errors import InputError
from neurocosim.experiments.columns import stress as S


@pytest.fixture(scope="module")
def fmus(built_fmus):
    assert not built_fmus, built_fmus


def test_a_value_that_is_not_a_number_names_the_parameter():
    with pytest.raises(ValueError, match=r"'eta=abc'.*'eta' is not a number"):
        S.parse_controller("NN_MBC[eta=abc]")


@pytest.mark.parametrize("spec,words", [
    ("NN_MBC[eta=5]", ("eta = 5.0 is outside [0, 1]", "NN_MBC_LabColumn")),
    ("NN_MBC[etaa=0.3]", ("no settable parameter 'etaa'", "did you mean eta")),
    ("NN_MBC[xD=0.3]", ("no settable parameter 'xD'",)),           # a connected input, not a parameter
    ("PI_FF[tauID=-1]", ("tauID = -1.0 is outside",)),
])
def test_overrides_are_checked_against_the_controller_fmu(fmus, spec, words):
    with pytest.raises(InputError) as exc:
        S.check_overrides("LabColumn", spec)
    for w in words:
        assert w in str(exc.value), str(exc.value)
    assert exc.value.fix


def test_valid_overrides_pass(fmus):
    S.check_overrides("LabColumn", "NN_MBC[eta=0.4,moveWeight=20]")
    S.check_overrides("HighPurityColumn", "PI_FF")


def test_a_run_stopped_by_an_fmu_error_is_scored_listed_and_not_plotted(fmus, tmp_path):
    from neurocosim.ssp import save_ssp

    sc = S.draw_scenarios("LabColumn", 1, 1)[0]
    path = save_ssp(S.scenario_system(sc, "NN_MBC"), tmp_path / "s.ssp", resources=S.fmus_of_controller("LabColumn", "NN_MBC"))
    # in its declared range, but an empty MV range: the FMU refuses it at initialization
    out = S.run_scenario(str(path), asdict(sc), {**S.scenario_overrides(sc), "controller.Lmin": 3.0})
    score = out["score"]
    assert not score["complete"] and not score["in_control"]
    assert "ExitInitializationMode" in score["error"] and "empty MV range" in score["error"]
    assert S.plot_run(sc, out["result"], "NN_MBC", tmp_path / "f.png") is None
    assert not (tmp_path / "f.png").exists()
    rows = S.failed_runs({"NN_MBC[Lmin=3]": [score]}, ["NN_MBC[Lmin=3]"])
    assert any(r.startswith("| NN_MBC[Lmin=3] | 0 | ") and "empty MV range" in r for r in rows), rows
    assert S.failed_runs({"NN_MBC": [{**score, "error": None}]}, ["NN_MBC"]) == []


def test_the_report_escapes_pipes_of_an_fmu_message():
    rows = S.failed_runs({"X": [{"run": 3, "error": "[Error|logStatusError] bad"}]}, ["X"])
    assert rows[-1] == "| X | 3 | [Error\\|logStatusError] bad |"


def test_the_report_counts_the_runs_held_without_riding_a_bound_from_verdicts_of_the_same_draw(tmp_path):
    """feasibility.json beside the report: a column of the runs in control among those the plant holds
    without riding a bound; verdicts of another draw (their scenario seeds, their windows) are not used."""
    import json

    scenarios = S.draw_scenarios("LabColumn", 3, 1)

    def verdict(s, feasible=True, longest=0.0):
        return {"feasible": feasible, "scenario_seed": s.seed,
                "windows": [{"t0": t0, "longest_outside_h": longest} for t0, _, scored in S.windows(s) if scored]}
    stored = {"LabColumn": {"0": verdict(scenarios[0]), "1": verdict(scenarios[1], longest=2.0),
                            "2": verdict(scenarios[2], feasible=False)}}
    (tmp_path / "feasibility.json").write_text(json.dumps(stored))
    assert S.holdable_runs(tmp_path / "feasibility.json", "LabColumn", scenarios) == {0}
    scores = {"A": [{"run": k, "in_control": k != 0, "windows_in_control": 1, "windows_scored": 1, "ISE_xD": 1.0,
                     "ISE_xB": 1.0, "VT": 1.0, "at_bound_h": 0.0} for k in range(3)]}
    rows = S.controller_table(scores, ["A"], {0})
    assert "of the runs held without riding a bound" in rows[0] and rows[2].startswith("| A | 2/3 (67 %) | 0/1 | 3/3 |")
    assert "held without" not in S.controller_table(scores, ["A"])[0]
    other = S.draw_scenarios("LabColumn", 3, 2)                 # another draw: the same windows, other seeds
    assert S.holdable_runs(tmp_path / "feasibility.json", "LabColumn", other) is None
    stored["LabColumn"]["1"]["windows"] = stored["LabColumn"]["1"]["windows"][1:]
    (tmp_path / "feasibility.json").write_text(json.dumps(stored))
    assert S.holdable_runs(tmp_path / "feasibility.json", "LabColumn", scenarios) is None
    assert S.holdable_runs(tmp_path / "none.json", "LabColumn", scenarios) is None
    for bad in ('{"LabColumn": [1]}', '{"LabColumn": {"0": {"scenario_seed": %d}}}' % scenarios[0].seed, "[]"):
        (tmp_path / "bad.json").write_text(bad)
        assert S.holdable_runs(tmp_path / "bad.json", "LabColumn", scenarios) is None
