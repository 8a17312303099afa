"""The design model (`neurocosim.steady`, NRTL, Murphree 75 %) beside S1 Table 3.1's nominal L, V.

S1 Table 3.1 lists, for each column, the CAD (HYSIM/NRTL, 75 % Murphree) reflux and boilup at the
nominal specification. The high-purity column's are reproduced by our design model; the lab
column's are not. This module measures why: the lab specification (F 0.35, z 0.30, x_D 0.92,
x_B 0.025) solved with each reading of the CAD column the source leaves open — the efficiency
definition (vapour or liquid Murphree), what the "7 stages" count (reboiler, condenser), the
thermal condition of reflux and feed, the pressure — and the efficiency or stage count at which
the table's flows would come out. The dynamic plant's own L, V for the specification and the
Table 6.1 start point are printed beside them.
"""
from __future__ import annotations

import dataclasses
from typing import List, Optional, Tuple

from scipy.optimize import brentq

from ...plants.column import LAB as PLANT_LAB
from ...plants.steady import reflux_and_boilup_for, solve_steady_state
from ...steady.column import HIGH_PURITY, LAB, SteadyColumn, solve_design

TOLERANCE = 0.15          # the issue's acceptance band on Table 3.1's L and V


def design_lv(col: SteadyColumn, eta: Optional[float] = None) -> Tuple[float, float]:
    p = solve_design(col, col.nominal, eta=eta)
    if not p.converged:
        raise RuntimeError(f"{col.name} design point did not converge: {p.message}")
    return p.L, p.V


def _within(lv: Tuple[float, float], ref: Tuple[float, float]) -> bool:
    return all(abs(a - b) <= TOLERANCE * b for a, b in zip(lv, ref))


def _row(label: str, lv: Tuple[float, float], ref: Tuple[float, float]) -> str:
    dL, dV = (lv[0] - ref[0]) / ref[0], (lv[1] - ref[1]) / ref[1]
    return (f"| {label} | {lv[0]:.4g} | {lv[1]:.4g} | {100 * dL:+.0f} % | {100 * dV:+.0f} % | "
            f"{'yes' if _within(lv, ref) else 'no'} |")


def efficiency_for_table(col: SteadyColumn) -> float:
    """The vapour Murphree efficiency at which the design model's L equals Table 3.1's."""
    target = col.nominal_LV[0]
    return brentq(lambda e: design_lv(col, eta=e)[0] - target, col.eta, 1.0, xtol=1e-4)


def lab_variants(nf: int) -> List[Tuple[str, SteadyColumn, Optional[float]]]:
    """(label, column, efficiency or None for 0.75); the first six keep a 7-stage count."""
    base = dataclasses.replace(LAB, NF=nf)
    return [
        (f"as built: 7 stages incl. reboiler, feed stage {nf}, vapour Murphree 0.75, feed and reflux at 120 °F, 1 atm",
         base, None),
        ("liquid Murphree 0.75 (E_ML on x) instead of vapour", dataclasses.replace(base, murphree="liquid"), None),
        ("reflux at its bubble point (not subcooled)", dataclasses.replace(base, reflux_subcooled=False), None),
        ("feed and reflux at their bubble points", dataclasses.replace(base, reflux_subcooled=False,
                                                                      feed_subcooled=False), None),
        ("0.9 atm (1 atm less 0.1 pressure drop)", dataclasses.replace(base, pressure_atm=0.9), None),
        ("the 7 stages count the condenser: 5 trays + reboiler", dataclasses.replace(base, N=6, NF=min(nf, 5)), None),
        ("the 7 stages are trays: 7 trays + reboiler, feed stage 4", dataclasses.replace(base, N=8, NF=4), None),
        ("8 trays + reboiler, feed stage 4", dataclasses.replace(base, N=9, NF=4), None),
        ("ideal trays (Murphree 1.0)", base, 1.0),
    ]


SEVEN_STAGE_VARIANTS = 6      # the first rows of lab_variants that read "7 stages" as the source does


HEAD = ["| design model | L (lbmol/h) | V (lbmol/h) | ΔL vs Table 3.1 | ΔV | within ±15 % |",
        "|---|---|---|---|---|---|"]


def table_3_1_comparison(nf: int = LAB.NF) -> str:
    """Both columns' design-model L, V at the nominal specification beside S1 Table 3.1."""
    lab = dataclasses.replace(LAB, NF=nf)
    return "\n".join([
        "`neurocosim.steady` in design mode (NRTL, Murphree 0.75 on the trays, ideal reboiler, total condenser) "
        "at each column's nominal specification:", "", *HEAD,
        _row(f"LabColumn (F 0.35, z 0.30, x_D 0.92, x_B 0.025; feed stage {nf}) vs 0.132 / 0.243", design_lv(lab),
             LAB.nominal_LV),
        _row("HighPurityColumn (F 800, z 0.12, x_D 0.999, x_B 0.001) vs 180 / 258", design_lv(HIGH_PURITY),
             HIGH_PURITY.nominal_LV)])


def corner_range(col: SteadyColumn) -> Tuple[Tuple[float, float], Tuple[float, float]]:
    """(L min, max), (V min, max) of the design model over the training design (S1 §3.3 factorial
    levels): what S1 Table 3.1's "normal operating range" of L and V reports for the CAD column."""
    from ...steady.data import generate
    from ...steady.designs import training_design

    rows = generate(col, training_design(col), workers=1)
    if not all(r["converged"] for r in rows):
        raise RuntimeError(f"{col.name}: a training-design point did not converge")
    L = [r["L"] for r in rows]
    V = [r["V"] for r in rows]
    return (min(L), max(L)), (min(V), max(V))


def range_rows(nf: int) -> List[str]:
    (tl, tv) = LAB.ranges["L"], LAB.ranges["V"]
    rows = ["| design model over the training design | L range (lbmol/h) | V range (lbmol/h) |", "|---|---|---|",
            f"| S1 Table 3.1 normal operating range (the CAD column's) | {tl[0]:g} – {tl[1]:g} | {tv[0]:g} – {tv[1]:g} |"]
    for k in sorted({nf, 4}):
        (l0, l1), (v0, v1) = corner_range(dataclasses.replace(LAB, NF=k))
        rows.append(f"| feed stage {k}{' (chosen)' if k == nf else ''} | {l0:.4g} – {l1:.4g} ({100 * (l1 / tl[1] - 1):+.0f} % "
                    f"at the top) | {v0:.4g} – {v1:.4g} ({100 * (v1 / tv[1] - 1):+.0f} %) |")
    return rows


def reconciliation_section(nf: int) -> str:
    """Markdown: both columns against Table 3.1, then the lab's variants and what they show."""
    lab = dataclasses.replace(LAB, NF=nf)
    head = HEAD
    lines = ["## The design model beside S1 Table 3.1", "", table_3_1_comparison(nf), ""]
    measured = [(label, design_lv(col, eta)) for label, col, eta in lab_variants(nf)]
    eta_table = efficiency_for_table(lab)
    plant = dataclasses.replace(PLANT_LAB, NF=nf)
    plant_lv = reflux_and_boilup_for(plant, *LAB.nominal[2:])
    plant_xD = float(solve_steady_state(plant)[plant.N])          # at Table 3.1's L, V (the §4.4 base)
    seven_ok = [label for label, lv in measured[:SEVEN_STAGE_VARIANTS] if _within(lv, LAB.nominal_LV)]
    other_ok = [label for label, lv in measured[SEVEN_STAGE_VARIANTS:] if _within(lv, LAB.nominal_LV)]
    if seven_ok:
        reading = ("A 7-stage reading reproduces Table 3.1 within ±15 %: " + "; ".join(seven_ok) + ".")
    else:
        reading = ("No 7-stage column at 75 % (the first six rows: vapour or liquid Murphree, subcooled or saturated "
                   "reflux and feed, lower pressure, the condenser counted or not) needs as little as Table 3.1's "
                   "0.132 / 0.243 lbmol/h for x_D 0.92, x_B 0.025. Within ±15 % come only: "
                   + ("; ".join(other_ok) if other_ok else "none of the variants")
                   + f"; and vapour Murphree {eta_table:.2f} on the 7 stages. So the Table 3.1 lab L, V cannot "
                   "come from a 7-stage 75 % Murphree NRTL column; the same source's dynamic simulator, 7 stages "
                   "at 80 %, reaches only x_D 0.876 at these flows (S1 §4.4), and our plant "
                   f"{plant_xD:.3f}: the source's CAD and dynamic lab columns cannot have been the same "
                   "column at the stated efficiencies. The design model keeps the source's stated CAD "
                   "structure (7 stages, 75 %, the plant's feed stage), so the designed mismatch of 75 % "
                   "(model) against 80 % (plant) stays what S1 intends.")
    lines += ["### Why the lab column's Table 3.1 flows do (not) come out (measured)", "",
              "The lab specification solved with every reading of the CAD column the source leaves open "
              "(S1 Table 3.1 lost the lab column's stage cells; the efficiency definition is not stated):", "",
              *head, *[_row(label, lv, LAB.nominal_LV) for label, lv in measured],
              _row(f"vapour Murphree {eta_table:.3f} (the efficiency that gives Table 3.1's L)",
                   design_lv(lab, eta_table), LAB.nominal_LV), "",
              f"The dynamic plant (7 stages, feed stage {nf}, η 0.80, the S1 Appendix C correlations) needs "
              f"L {plant_lv['L']:.4g}, V {plant_lv['V']:.4g} lbmol/h for x_D 0.92 / x_B 0.025; S1 Table 6.1 starts "
              "the lab column's closed-loop tests at L 0.26, V 0.37 lbmol/h.", "", reading, "",
              "Table 3.1 also lists the lab column's *range* of L and V over the normal operating range (the CAD "
              "column's answers at the corners of the training design); the design model over the same design:", "",
              *range_rows(nf), "",
              "The previous feed stage 4 came closer to that range, the chosen one is what the plant's open-loop "
              "data ask for (the calibration above); neither reproduces the table's nominal point."]
    return "\n".join(lines) + "\n"
