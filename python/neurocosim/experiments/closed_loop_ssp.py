"""The Chapter VI closed-loop tests (SPEC §8, Tables 6.1–6.4) as SSP systems, one per table and
controller (GMC_NN, PI_FF) and the GMC variants (VARIANTS: the Fig. 6.3 dynamic compensation,
ratio feedforward around the net), with identical disturbance, noise and drift seeds for both
controllers, open-loop start-up from the listed L, V and switch-on at 10 h:

    schedule (xD_SP, xB_SP, F, z nominal) ─┬─────────────▶ controller.xD_sp, xB_sp
    switch (0 → 1 at 10 h, Boolean b[1]) ──┼─────────────▶ controller.auto
                                           └▶ disturbances (AR(1) F, z, η) ─▶ column.F, z, eta
    controller.L, V ─▶ column ─▶ instruments (xD, xB, F, z: noise, filter, analyzer) ─▶ controller

Component order puts the controller before the column, so a Gauss–Seidel master applies its moves
over the step they were computed for (the instruments → controller connection is the one read
from the previous point inside the loop). Written by `neurocosim make-ssps` into ssp/<name>/
(committed) and packed with the FMI 2 FMUs."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Dict, List, Tuple

from ..build.controller_fmus import CONTROLLER_DEFAULTS, pi_ff_parameters
from ..environment import TIMELINES, disturbance_start_values, instrument_start_values
from ..ssp.model import Connection, DefaultExperiment, System, SystemDescription
from .open_loop_ssp import SSP_DIR, _component, dist_fmus, write_systems

HOUR = 3600.0
T_ON_H = 10.0                                 # controller switch-on (SPEC §8)
TABLE_COLUMN = {"6.1": "LabColumn", "6.2": "HighPurityColumn", "6.3": "HighPurityColumn", "6.4": "HighPurityColumn"}
CONTROLLERS = ("GMC_NN", "PI_FF")
# Variants of the GMC, run beside the two controllers: name -> (controller, start values over its
# own per column, what it is).
# * compensated — Fig. 6.3 (SPEC §5.2, §8 end): the lab GMC with its F and z feedforward through a
#   first-order lag of the outputs' average open-loop time constant for F and z steps,
#   (0.286 + 0.272 + 0.329 + 0.243)/4 h, on the Table 6.1 timeline;
# * ratio — beyond the source: the net evaluated at the nominal feed and its moves scaled with the
#   measured one (F_ref; SPEC §10.5's reduced-model idea with the same net), because out of its
#   training range, where the mismatch puts the targets, the net does not scale with F
#   (docs/training/mismatch.md, last section).
VARIANTS: Dict[str, Tuple[str, Dict[str, Dict[str, float]], str]] = {
    "GMC_NN_compensated": ("GMC_NN", {"LabColumn": {"tauFFlag": 0.283}},
                           "GMC_NN with F and z through a 0.283-h first-order lag (Fig. 6.3)"),
    "GMC_NN_ratio": ("GMC_NN", {c: {"F_ref": CONTROLLER_DEFAULTS[c]["F0"]} for c in ("LabColumn", "HighPurityColumn")},
                     "GMC_NN with ratio feedforward around the net (F_ref = nominal F)"),
}
VARIANT_TESTS: Tuple[Tuple[str, str], ...] = (("6.1", "GMC_NN_compensated"), ("6.1", "GMC_NN_ratio"),
                                              ("6.2", "GMC_NN_ratio"), ("6.3", "GMC_NN_ratio"), ("6.4", "GMC_NN_ratio"))
# one seed pair per table, the same for both controllers (SPEC §8: identical sequences)
SEEDS = {"6.1": 6100, "6.2": 6200, "6.3": 6300, "6.4": 6400}
TUNING_DIR = SSP_DIR / "tuning"               # recorded tunings (neurocosim tune), committed


def system_name(table: str, controller: str) -> str:
    return f"Table{table.replace('.', '_')}_{controller}"


def base_controller(controller: str) -> str:
    """The controller a variant runs (GMC_NN_compensated -> GMC_NN); a controller itself."""
    return VARIANTS[controller][0] if controller in VARIANTS else controller


def controller_text(controller: str) -> str:
    return VARIANTS[controller][2] if controller in VARIANTS else controller


def controller_fmu(controller: str, column: str) -> str:
    return f"GMC_NN_{column}" if base_controller(controller) == "GMC_NN" else "PI_FF"


def recorded_tuning(column: str, controller: str) -> Dict[str, float]:
    """The gains of the tuning `neurocosim tune` recorded in ssp/tuning/<column>_<controller>.json
    (with its date, method and scores), or {} (none recorded). Where the procedure met not all
    its criteria (found = false) its best candidate is still the tuning: the record says which
    criterion failed."""
    path = TUNING_DIR / f"{column}_{controller}.json"
    if not path.exists():
        return {}
    best = json.loads(path.read_text())["best"]
    return {k: float(best[k]) for k in ("KcD", "tauID", "KcB", "tauIB", "K1D", "K2D", "K1B", "K2B") if k in best}


def controller_values(controller: str, column: str, L: float, V: float) -> Dict[str, float]:
    """Start values of the controller: the column's defaults (PI_FF is built with the lab's), the
    recorded tuning if there is one, and the table's open-loop moves."""
    base = base_controller(controller)
    values = pi_ff_parameters(column) if base == "PI_FF" and column != "LabColumn" else {}
    values.update(recorded_tuning(column, base))
    values.update(VARIANTS[controller][1][column] if controller in VARIANTS else {})
    values.update(L_manual=L, V_manual=V)
    return values


def closed_loop_system(table: str, controller: str) -> SystemDescription:
    if table not in TIMELINES or (table, controller) not in set(all_tests()) | set(VARIANT_TESTS):
        raise ValueError(f"unknown test {table!r} / controller {controller!r}")
    tl = TIMELINES[table]()
    column = TABLE_COLUMN[table]
    seed = SEEDS[table]
    schedule_values = tl.start_values()
    switch_values = {"n[1]": 2, "mode[1]": 0, "t[1,1]": 0.0, "v[1,1]": 0.0,
                     "t[1,2]": T_ON_H * HOUR, "v[1,2]": 1.0}
    dist_values = disturbance_start_values(column, seed, eta=tl.initial["eta"])
    for i in (1, 2):                              # F and z nominal come from the schedule
        del dist_values[f"nominal[{i}]"]
    out = tl.outputs()                            # channel -> y[i]
    ctrl = controller_fmu(controller, column)
    components = [
        _component("schedule", "Schedule", schedule_values, {y: "output" for y in out.values()}),
        _component("switch", "Schedule", switch_values, {"b[1]": "output"}),
        _component("disturbances", "Disturbances", dist_values,
                   {"nominal[1]": "input", "nominal[2]": "input", **{f"y[{i}]": "output" for i in (1, 2, 3)}}),
        _component("controller", ctrl, controller_values(controller, column, tl.initial["L"], tl.initial["V"]),
                   {**{u: "input" for u in ("xD", "xB", "F", "z", "xD_sp", "xB_sp", "auto")},
                    "L": "output", "V": "output"}),
        _component("column", column, {}, {**{u: "input" for u in ("F", "z", "L", "V", "eta")},
                                          **{o: "output" for o in ("xD", "xB")}}),
        _component("instruments", "Instruments", instrument_start_values(column, seed + 1),
                   {**{f"u[{i}]": "input" for i in range(1, 5)}, **{f"y[{i}]": "output" for i in range(1, 5)}}),
    ]
    connections: List[Connection] = [
        Connection("schedule", out["xD_SP"], "controller", "xD_sp"),
        Connection("schedule", out["xB_SP"], "controller", "xB_sp"),
        Connection("schedule", out["F"], "disturbances", "nominal[1]"),
        Connection("schedule", out["z"], "disturbances", "nominal[2]"),
        Connection("switch", "b[1]", "controller", "auto"),
        Connection("disturbances", "y[1]", "column", "F"), Connection("disturbances", "y[2]", "column", "z"),
        Connection("disturbances", "y[3]", "column", "eta"),
        Connection("controller", "L", "column", "L"), Connection("controller", "V", "column", "V"),
        Connection("column", "xD", "instruments", "u[1]"), Connection("column", "xB", "instruments", "u[2]"),
        Connection("disturbances", "y[1]", "instruments", "u[3]"),
        Connection("disturbances", "y[2]", "instruments", "u[4]"),
        Connection("instruments", "y[1]", "controller", "xD"), Connection("instruments", "y[2]", "controller", "xB"),
        Connection("instruments", "y[3]", "controller", "F"), Connection("instruments", "y[4]", "controller", "z"),
    ]
    name = system_name(table, controller)
    system = System(name, elements=components, connections=connections,
                    description=f"SPEC 8 / Table {table}: {column} under {controller_text(controller)}, open loop from L = "
                                f"{tl.initial['L']:g}, V = {tl.initial['V']:g} lbmol/h, controller on at "
                                f"{T_ON_H:g} h; drifts and noise with seeds {seed}/{seed + 1} (same for both "
                                f"controllers)")
    return SystemDescription(name, system, default_experiment=DefaultExperiment(0.0, tl.stop_time),
                             meta={"generationTool": "neurocosim make-ssps"})


def fmus_of(table: str, controller: str) -> Dict[str, str]:
    column = TABLE_COLUMN[table]
    names = ("Schedule", "Disturbances", controller_fmu(controller, column), column, "Instruments")
    return dist_fmus(names)


def all_tests() -> List[Tuple[str, str]]:
    """The Chapter VI tables x both controllers (the variants are VARIANT_TESTS)."""
    return [(t, c) for t in TIMELINES for c in CONTROLLERS]


def write_closed_loop_ssps(out_dir: Path = SSP_DIR, pack: bool = True) -> List[Path]:
    tests = all_tests() + list(VARIANT_TESTS)
    return write_systems([(closed_loop_system(t, c), fmus_of(t, c)) for t, c in tests], out_dir, pack)
