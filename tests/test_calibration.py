"""The lab column's calibrated geometry (experiments/columns/calibration.py) is what the plant uses, it meets
the issue's acceptance test, and the design model's reconciliation with S1 Table 3.1 is measured."""
from __future__ import annotations

import dataclasses

import pytest

from neurocosim.experiments.columns import calibration as cal
from neurocosim.plants.column import LAB
from neurocosim.steady.column import LAB as DESIGN_LAB


def lab_geometry() -> cal.Geometry:
    return cal.Geometry(LAB.NF, LAB.AT, LAB.hw, LAB.MB)


def test_plant_and_design_model_use_the_calibrated_feed_stage():
    assert LAB.MD == pytest.approx(LAB.MB / cal.REBOILER_TO_DRUM)
    assert DESIGN_LAB.NF == LAB.NF
    assert LAB.lw == 0.2 and LAB.N == 7


def test_feed_stage_is_the_best_of_every_tray():
    """At the plant's geometry the committed feed stage has the lowest J of all feed stages, and it
    alone passes the acceptance test (the four L/V gains and λ11 within ±30 %, signs, asymmetry)."""
    g = lab_geometry()
    cands = cal.evaluate([dataclasses.replace(g, NF=nf) for nf in cal.FEED_STAGES])
    best = min(cands, key=lambda c: c.total)
    assert best.geometry.NF == LAB.NF
    passing = [c.geometry.NF for c in cands if all(cal.acceptance(c.steady).values())]
    assert passing == [LAB.NF]
    assert 0.7 * 7.86 <= best.steady.lambda11 <= 1.3 * 7.86


def test_committed_geometry_is_the_choice_of_its_neighbourhood():
    """The choice rule (lowest J; ties → nearest the previous default) picks the committed geometry
    from the grid values around it; the closest finer tray holdups are not admissible for Euler."""
    around = cal.grid(feed_stages=[LAB.NF], areas=(0.02, 0.025, 0.03), weirs=(0.0417, 0.0625),
                      reboilers=(0.06, 0.08, 0.1))
    cands = cal.evaluate(around)
    chosen = cal.choose(cands)
    assert chosen.geometry == lab_geometry()
    assert chosen.euler_limit_s > cal.EULER_STEP_S
    assert chosen.scores["J_4.3"] < 0.02            # τ within ≈ 14 % rms of S1 Table 4.3
    unstable = [c for c in cands if c.geometry.AT == 0.02 and c.geometry.hw == 0.0625]
    assert unstable and not any(c.admissible for c in unstable)


def test_log_error_penalises_a_wrong_sign():
    assert cal.log_error(2.0, 1.0) == pytest.approx(0.6931, abs=1e-4)
    assert cal.log_error(-1.0, 1.0) == pytest.approx(cal.SIGN_PENALTY)
    assert cal.log_error(-2.0, 1.0) > cal.log_error(2.0, 1.0)


def test_design_model_variants_are_solved():
    """The reconciliation's variants converge and move L in the physical direction: liquid Murphree
    and lower pressure need less reflux here, a saturated reflux more, more trays much less; with
    ideal trays Table 3.1's lab flows come out within 3 %."""
    from neurocosim.experiments.columns.design_reconciliation import design_lv, lab_variants

    rows = {label.split(":")[0].split(" (")[0]: design_lv(col, eta) for label, col, eta in lab_variants(LAB.NF)}
    base = rows["as built"]
    assert rows["liquid Murphree 0.75"][0] < base[0]
    assert rows["reflux at its bubble point"][0] > base[0]
    assert rows["8 trays + reboiler, feed stage 4"][0] < 0.6 * base[0]
    ideal = rows["ideal trays"]
    assert ideal[0] == pytest.approx(0.132, rel=0.03) and ideal[1] == pytest.approx(0.243, rel=0.03)
