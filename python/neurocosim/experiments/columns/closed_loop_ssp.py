"""The Chapter VI closed-loop tests (S1 Tables 6.1–6.4) as SSP systems, one per table and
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
from functools import lru_cache
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Tuple

import numpy as np

from ...fmubuild.controller_fmus import CONTROLLER_DEFAULTS, pi_ff_parameters
from ...environment import TIMELINES, disturbance_start_values, instrument_start_values
from ...ssp.model import Connection, DefaultExperiment, System, SystemDescription
from ..common.ssp_files import SSP_DIR, _component, dist_fmus, write_systems

HOUR = 3600.0
T_ON_H = 10.0                                 # controller switch-on (S1 Tables 6.1–6.4)
TABLE_COLUMN = {"6.1": "LabColumn", "6.2": "HighPurityColumn", "6.3": "HighPurityColumn", "6.4": "HighPurityColumn"}
CONTROLLERS = ("GMC_NN", "PI_FF")
# Variants of the GMC, run beside the two controllers: name -> (controller, start values over its
# own per column, what it is).
# * compensated — Fig. 6.3 (S1 §6.1; docs/sources.md D7): the lab GMC with its F and z feedforward through a
#   first-order lag of the outputs' average open-loop time constant for F and z steps,
#   (0.286 + 0.272 + 0.329 + 0.243)/4 h, on the Table 6.1 timeline;
# * ratio — beyond the source: the net evaluated at the nominal feed and its moves scaled with the
#   measured one (F_ref; S1 §8.4.7's reduced-model idea with the same net), because out of its
#   training range, where the mismatch puts the targets, the net does not scale with F
#   (docs/training/mismatch.md, last section).
RATIO_LOG_OFFSET_D = 0.002
VARIANTS: Dict[str, Tuple[str, Dict[str, Dict[str, float]], str]] = {
    "GMC_NN_compensated": ("GMC_NN", {"LabColumn": {"tauFFlag": 0.283}},
                           "GMC_NN with F and z through a 0.283-h first-order lag (Fig. 6.3)"),
    "GMC_NN_ratio": ("GMC_NN", {"LabColumn": {"F_ref": CONTROLLER_DEFAULTS["LabColumn"]["F0"]},
                                "HighPurityColumn": {"F_ref": CONTROLLER_DEFAULTS["HighPurityColumn"]["F0"],
                                                     "logOffsetD": RATIO_LOG_OFFSET_D, "crossCoupling": 1.0}},
                     "GMC_NN with ratio feedforward around the net (F_ref = nominal F; high purity: the x_D loop's "
                     "law in the log ratio, logOffsetD, with the full inverse, crossCoupling 1)"),
}
# the tests beside the two controllers: the GMC variants, and NN_MBC (S1 §8.4.2's constrained
# model-based control, proposed there, not tested: beyond the source's tables) on every table
VARIANT_TESTS: Tuple[Tuple[str, str], ...] = (("6.1", "GMC_NN_compensated"), ("6.1", "GMC_NN_ratio"),
                                              ("6.2", "GMC_NN_ratio"), ("6.3", "GMC_NN_ratio"), ("6.4", "GMC_NN_ratio"),
                                              ("6.1", "NN_MBC"), ("6.2", "NN_MBC"), ("6.3", "NN_MBC"), ("6.4", "NN_MBC"),
                                              # GMC_ETA: S1 §8.4.8's efficiency-adaptive scheme (proposed, not tested)
                                              ("6.1", "GMC_ETA"), ("6.2", "GMC_ETA"), ("6.3", "GMC_ETA"), ("6.4", "GMC_ETA"))
# one seed pair per table, the same for both controllers (S1 §6.1: identical sequences)
SEEDS = {"6.1": 6100, "6.2": 6200, "6.3": 6300, "6.4": 6400}
TUNING_DIR = SSP_DIR / "tuning"               # recorded tunings (neurocosim tune), committed


def system_name(table: str, controller: str) -> str:
    return f"Table{table.replace('.', '_')}_{controller}"


def base_controller(controller: str) -> str:
    """The controller a variant runs (GMC_NN_compensated -> GMC_NN); a controller itself."""
    return VARIANTS[controller][0] if controller in VARIANTS else controller


def controller_text(controller: str) -> str:
    return VARIANTS[controller][2] if controller in VARIANTS else controller


PER_COLUMN_FMUS = ("GMC_NN", "NN_MBC", "GMC_ETA")       # built once per column: <controller>_<Column>


def controller_fmu(controller: str, column: str) -> str:
    base = base_controller(controller)
    return f"{base}_{column}" if base in PER_COLUMN_FMUS else "PI_FF"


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


LOOP_INPUTS = ("xD", "xB", "F", "z", "xD_sp", "xB_sp", "auto")   # the controller's inputs, all connected


def controller_values(controller: str, column: str, L: float, V: float) -> Dict[str, float]:
    """Start values of the controller: the column's defaults (PI_FF is built with the lab's), the
    recorded tuning if there is one, and the table's open-loop moves."""
    base = base_controller(controller)
    values = pi_ff_parameters(column) if base == "PI_FF" and column != "LabColumn" else {}
    for name in LOOP_INPUTS:             # connected in the loop: a start value would be overwritten
        values.pop(name, None)
    values.update(recorded_tuning(column, base))
    values.update(VARIANTS[controller][1][column] if controller in VARIANTS else {})
    values.update(L_manual=L, V_manual=V)
    return values


def closed_loop_system(table: str, controller: str, hold_measurements: bool = True) -> SystemDescription:
    """The test as an SSP system. The setpoint schedule holds, from the switch-on, the compositions
    measured there (S1 Ch. VI: "the setpoints at switch-on equal the measured compositions"): the
    values of an open-loop pre-run of the same system with the same seeds (switch_on_measurements).
    hold_measurements False: the table's printed setpoints instead (what the pre-run itself uses)."""
    if table not in TIMELINES or (table, controller) not in set(all_tests()) | set(VARIANT_TESTS):
        raise ValueError(f"unknown test {table!r} / controller {controller!r}")
    tl = TIMELINES[table]()
    column = TABLE_COLUMN[table]
    seed = SEEDS[table]
    schedule_values = tl.start_values()
    if hold_measurements:
        schedule_values.update(held_setpoints(table))
    name = system_name(table, controller)
    description = (f"S1 Table {table}: {column} under {controller_text(controller)}, open loop from L = "
                   f"{tl.initial['L']:g}, V = {tl.initial['V']:g} lbmol/h, controller on at {T_ON_H:g} h; drifts "
                   f"and noise with seeds {seed}/{seed + 1} (same for both controllers)")
    return loop_system(name, description, column, controller, tl, schedule_values, T_ON_H,
                       disturbance_start_values(column, seed, eta=tl.initial["eta"]),
                       instrument_start_values(column, seed + 1))


def loop_system(name: str, description: str, column: str, controller: str, tl, schedule_values: Dict[str, float],
                t_on_h: float, dist_values: Dict[str, float], instrument_values: Dict[str, float]) -> SystemDescription:
    """The closed loop of the diagram above for one timeline (setpoints, F, z nominal), switch-on
    time and disturbance/instrument settings: the Chapter VI tests and the stress scenarios."""
    switch_values = {"n[1]": 2, "mode[1]": 0, "t[1,1]": 0.0, "v[1,1]": 0.0,
                     "t[1,2]": t_on_h * HOUR, "v[1,2]": 1.0}
    dist_values = dict(dist_values)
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
                   {**{u: "input" for u in LOOP_INPUTS},
                    "L": "output", "V": "output"}),
        _component("column", column, {}, {**{u: "input" for u in ("F", "z", "L", "V", "eta")},
                                          **{o: "output" for o in ("xD", "xB")}}),
        _component("instruments", "Instruments", instrument_values,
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
    system = System(name, elements=components, connections=connections, description=description)
    return SystemDescription(name, system, default_experiment=DefaultExperiment(0.0, tl.stop_time),
                             meta={"generationTool": "neurocosim make-ssps"})


def setpoint_breakpoints(table: str) -> Dict[str, str]:
    """The Schedule start values that hold the setpoints in effect at the switch-on: measured
    channel (instruments output) -> "v[i,k]" of the setpoint channel's breakpoint covering T_ON."""
    tl = TIMELINES[table]()
    out = {}
    for name, measured in (("xD_SP", "instruments.y[1]"), ("xB_SP", "instruments.y[2]")):
        index = list(tl.channels).index(name) + 1
        times = tl.channels[name].times
        k = max(j for j, t in enumerate(times) if t <= T_ON_H * HOUR) + 1
        out[measured] = f"v[{index},{k}]"
    return out


def switch_on_measurements(ssp_path: Path, overrides: Optional[Mapping[str, float]] = None,
                           table: str = "6.1") -> Dict[str, float]:
    """Run the closed-loop SSP open loop (the switch held off) to the switch-on and return the schedule
    overrides {"schedule.v[i,k]": measured value} that hold the compositions the controller reads
    there as its setpoints. The controller is in manual up to T_ON, so the run is the test's own
    start-up for these seeds; `overrides` are the run's other parameter overrides (seeds)."""
    from ...master import simulate_ssp

    points = setpoint_breakpoints(table)
    params = {**(overrides or {}), "switch.v[1,2]": 0.0}
    r = simulate_ssp(ssp_path, stop_time=T_ON_H * HOUR, step_size=60.0, parameters=params, output=list(points))
    at = int(np.argmin(np.abs(r["time"] - T_ON_H * HOUR)))
    # 10 significant digits: far below the measurement noise, and the committed SSDs do not depend
    # on the last bits of a simulation
    return {f"schedule.{v}": float(f"{float(r[measured][at]):.10g}") for measured, v in points.items()}


@lru_cache(maxsize=None)
def _held(table: str) -> Tuple[Tuple[str, float], ...]:
    import tempfile

    from ...ssp import save_ssp

    with tempfile.TemporaryDirectory() as tmp:
        path = save_ssp(closed_loop_system(table, "PI_FF", hold_measurements=False), Path(tmp) / "pre.ssp",
                        resources=fmus_of(table, "PI_FF"))
        return tuple(switch_on_measurements(path, table=table).items())


def held_setpoints(table: str) -> Dict[str, float]:
    """Schedule start values {"v[i,k]": value} for the test's committed seeds (the start-up is the same
    for every controller: identical seeds, manual moves from the table)."""
    return {k.split(".", 1)[1]: v for k, v in _held(table)}


def fmus_of(table: str, controller: str) -> Dict[str, str]:
    column = TABLE_COLUMN[table]
    names = ("Schedule", "Disturbances", controller_fmu(controller, column), column, "Instruments")
    return dist_fmus(names)


def all_tests() -> List[Tuple[str, str]]:
    """The Chapter VI tables x both controllers (the variants are VARIANT_TESTS)."""
    return [(t, c) for t in TIMELINES for c in CONTROLLERS]


def write_closed_loop_ssps(out_dir: Path, pack: bool = True) -> List[Path]:
    tests = all_tests() + list(VARIANT_TESTS)
    return write_systems([(closed_loop_system(t, c), fmus_of(t, c)) for t, c in tests], out_dir, pack)
