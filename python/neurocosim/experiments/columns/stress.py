"""`neurocosim stress`: the column controllers on scenarios drawn across the operating range, far
from the four Chapter VI tables — the held-out test every controller that ships must pass.

A scenario (one run) starts open loop from S1 Table 6.1's / 6.2's moves, switches the controller on
with a drawn setpoint, then applies EVENTS events one PERIOD apart, each drawn from: a feed-rate
step (to F0·(1 + U(−0.3, 0.3))), a feed-composition step (z0·(1 + U(−0.4, 0.4))), both at once, or
a dual setpoint step (anywhere in the inverse nets' training range widened by 10 % of its width on
each side); the AR(1) drifts of F, z and the efficiency run with their S1-default σ scaled by
U(1, 2), the measurement noise by U(1, 2). Every draw comes from numpy's PCG64 seeded with
(seed, run) and is recorded in scenarios.json and the report.

In control (the same rule for every controller): the run kept control when every window (the
column's accumulation window: lab 5 h, high purity 10 h, on a grid from the switch-on) that starts
at least one window length after the latest event has a mean |setpoint − measured| below the limit
of both compositions (lab 0.01, high purity 0.001 mf) — and no MV sat at a bound (its limits or,
for the NN controllers, the net's output bound: the controllers' L_atBound / V_atBound) for more
than an hour at a stretch after the switch-on. ISE, IAE over the whole automatic period against
the setpoint in effect (per-sample sums of the measured compositions, as S1 Table 6.5–6.7), valve
travel Σ|ΔL| + Σ|ΔV|.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ...environment import DRIFTS, NOISE, Channel, Timeline, disturbance_start_values, instrument_start_values
from ...steady.column import STEADY_COLUMNS
from .closed_loop_ssp import fmus_of, loop_system
from .reproduce import CONTROL_LIMIT, run_jobs

HOUR = 3600.0
EVENTS = 4
PERIOD_H = {"LabColumn": 10.0, "HighPurityColumn": 20.0}
WINDOW_H = {"LabColumn": 5.0, "HighPurityColumn": 10.0}
T_ON_H = {"LabColumn": 5.0, "HighPurityColumn": 10.0}
AT_BOUND_MAX_H = 1.0
OPEN_LOOP = {"LabColumn": {"L": 0.26, "V": 0.37, "eta": 0.80},           # S1 Table 6.1
             "HighPurityColumn": {"L": 180.0, "V": 258.0, "eta": 0.80}}   # S1 Table 6.2
F_REL, Z_REL, SP_WIDEN = 0.30, 0.40, 0.10
SCALE = (1.0, 2.0)                                   # drift and noise scale factors drawn from
KINDS = ("F", "z", "Fz", "sp")
CONTROLLERS = ("GMC_NN", "GMC_NN_ratio", "NN_MBC", "GMC_ETA", "PI_FF")   # NN_MBC: S1 §8.4.2, GMC_ETA: §8.4.8
RECORD = ["instruments.y[1]", "instruments.y[2]", "controller.xD_op", "controller.xB_op", "controller.L",
          "controller.V", "controller.L_atBound", "controller.V_atBound", "column.xD", "column.xB",
          "disturbances.y[1]", "disturbances.y[2]", "disturbances.y[3]"]


@dataclass
class Scenario:
    column: str
    run: int
    seed: int                                        # of the disturbance and noise generators
    setpoint: Tuple[float, float]                    # at switch-on
    events: List[dict]                               # {"t_h", "kind", "F", "z", "xD_sp", "xB_sp"}
    drift_scale: float
    noise_scale: float
    stop_h: float = field(init=False)

    def __post_init__(self) -> None:
        self.stop_h = T_ON_H[self.column] + (len(self.events) + 1) * PERIOD_H[self.column]

    def label(self) -> str:
        ev = ", ".join(f"{e['t_h']:g} h {e['kind']}" for e in self.events)
        return (f"run {self.run}: sp ({self.setpoint[0]:.5g}, {self.setpoint[1]:.4g}); {ev}; drifts ×{self.drift_scale:.2f}, "
                f"noise ×{self.noise_scale:.2f}")


def _setpoint(rng: np.random.Generator, column: str) -> Tuple[float, float]:
    r = STEADY_COLUMNS[column].ranges
    out = []
    for name in ("xD", "xB"):
        lo, hi = r[name]
        w = SP_WIDEN * (hi - lo)
        out.append(float(rng.uniform(lo - w, min(hi + w, 1.0))))
    return out[0], out[1]


def draw_scenarios(column: str, runs: int, seed: int) -> List[Scenario]:
    col = STEADY_COLUMNS[column]
    F0, z0 = col.nominal[0], col.nominal[1]
    scenarios = []
    for k in range(runs):
        rng = np.random.default_rng([seed, k])
        sp = _setpoint(rng, column)
        events, F, z = [], F0, z0
        for j in range(EVENTS):
            kind = str(rng.choice(KINDS))
            t = T_ON_H[column] + (j + 1) * PERIOD_H[column]
            if kind in ("F", "Fz"):
                F = float(F0 * (1 + rng.uniform(-F_REL, F_REL)))
            if kind in ("z", "Fz"):
                z = float(z0 * (1 + rng.uniform(-Z_REL, Z_REL)))
            if kind == "sp":
                sp_new = _setpoint(rng, column)
            else:
                sp_new = (events[-1]["xD_sp"], events[-1]["xB_sp"]) if events else sp
            events.append({"t_h": t, "kind": kind, "F": F, "z": z, "xD_sp": sp_new[0], "xB_sp": sp_new[1]})
        scenarios.append(Scenario(column, k, int(rng.integers(1, 2 ** 31 - 1)), sp, events,
                                  float(rng.uniform(*SCALE)), float(rng.uniform(*SCALE))))
    return scenarios


def timeline(s: Scenario) -> Timeline:
    col = STEADY_COLUMNS[s.column]
    F0, z0 = col.nominal[0], col.nominal[1]
    times = [0.0] + [e["t_h"] * HOUR for e in s.events]

    def channel(first: float, key: str) -> Channel:
        return Channel(times, [first] + [e[key] for e in s.events])

    return Timeline(f"stress {s.column} run {s.run}", {
        "xD_SP": channel(s.setpoint[0], "xD_sp"), "xB_SP": channel(s.setpoint[1], "xB_sp"),
        "F": channel(F0, "F"), "z": channel(z0, "z")}, s.stop_h * HOUR, initial=dict(OPEN_LOOP[s.column]))


def scenario_values(s: Scenario) -> Tuple[Timeline, Dict[str, float], Dict[str, float], Dict[str, float]]:
    """The timeline and the start values of the schedule, disturbances and instruments of s."""
    tl = timeline(s)
    dist = disturbance_start_values(s.column, s.seed, eta=tl.initial["eta"])
    for i, name in enumerate(("F", "z", "eta"), start=1):
        dist[f"sigma[{i}]"] = DRIFTS[s.column][name].sigma * s.drift_scale
    inst = instrument_start_values(s.column, s.seed + 1)
    for i, name in enumerate(("xD", "xB", "F", "z"), start=1):
        inst[f"sigma[{i}]"] = NOISE[s.column][name].sigma * s.noise_scale
    return tl, tl.start_values(), dist, inst


def scenario_system(s: Scenario, controller: str):
    tl, schedule, dist, inst = scenario_values(s)
    name = f"Stress_{s.column}_{controller}"
    return loop_system(name, f"neurocosim stress: {s.column} under {controller}, {s.label()}", s.column, controller,
                       tl, schedule, T_ON_H[s.column], dist, inst)


def scenario_overrides(s: Scenario) -> Dict[str, float]:
    """The start values that turn a column's template SSP (run 0) into scenario s."""
    _, schedule, dist, inst = scenario_values(s)
    out = {f"schedule.{k}": v for k, v in schedule.items()}
    out.update({f"disturbances.{k}": v for k, v in dist.items() if k not in ("nominal[1]", "nominal[2]")})
    out.update({f"instruments.{k}": v for k, v in inst.items()})
    return out


# ---------------------------------------------------------------------------------- scoring
def windows(s: Scenario) -> List[Tuple[float, float, bool]]:
    """(t0, t1, scored) on the window grid from the switch-on; scored: starts ≥ one window after
    the latest event before it."""
    w, t_on = WINDOW_H[s.column], T_ON_H[s.column]
    events = [e["t_h"] for e in s.events]
    out = []
    t0 = t_on
    while t0 + w <= s.stop_h + 1e-9:
        latest = max([t_on] + [t for t in events if t <= t0 + 1e-9])
        out.append((t0, t0 + w, t0 - latest >= w - 1e-9))
        t0 += w
    return out


def longest_at_bound_h(result: np.ndarray, t_on_h: float) -> float:
    t = result["time"] / HOUR
    auto = t > t_on_h + 1e-9
    longest = 0.0
    for name in ("controller.L_atBound", "controller.V_atBound"):
        flag = (result[name] > 0.5) & auto
        start = None
        for k in range(len(t)):
            if flag[k] and start is None:
                start = t[k - 1] if k else t[k]
            if (not flag[k] or k == len(t) - 1) and start is not None:
                longest = max(longest, (t[k] if flag[k] else t[k - 1]) - start)
                start = None
    return longest


def score(s: Scenario, result: np.ndarray) -> dict:
    limit = CONTROL_LIMIT[s.column]
    t = result["time"] / HOUR
    complete = len(t) > 0 and t[-1] >= s.stop_h - 1e-6
    rows = []
    for t0, t1, scored in windows(s):
        k = (t > t0 + 1e-9) & (t <= t1 + 1e-9)
        if not np.any(k):
            rows.append({"t0": t0, "t1": t1, "scored": scored, "in_control": False, "eD": np.nan, "eB": np.nan})
            continue
        eD = float(np.mean(np.abs(result["controller.xD_op"][k] - result["instruments.y[1]"][k])))
        eB = float(np.mean(np.abs(result["controller.xB_op"][k] - result["instruments.y[2]"][k])))
        rows.append({"t0": t0, "t1": t1, "scored": scored, "eD": eD, "eB": eB,
                     "in_control": bool(eD < limit and eB < limit)})
    auto = t > T_ON_H[s.column] + 1e-9
    eD = result["controller.xD_op"][auto] - result["instruments.y[1]"][auto]
    eB = result["controller.xB_op"][auto] - result["instruments.y[2]"][auto]
    vt = float(np.sum(np.abs(np.diff(result["controller.L"][auto]))) + np.sum(np.abs(np.diff(result["controller.V"][auto]))))
    at_bound = longest_at_bound_h(result, T_ON_H[s.column])
    scored = [r for r in rows if r["scored"]]
    in_control = complete and all(r["in_control"] for r in scored) and at_bound <= AT_BOUND_MAX_H
    return {"run": s.run, "complete": bool(complete), "in_control": bool(in_control),
            "windows_scored": len(scored), "windows_in_control": sum(r["in_control"] for r in scored),
            "at_bound_h": at_bound, "ISE_xD": float(np.sum(eD ** 2)), "ISE_xB": float(np.sum(eB ** 2)),
            "IAE_xD": float(np.sum(np.abs(eD))), "IAE_xB": float(np.sum(np.abs(eB))), "VT": vt, "windows": rows}


# ------------------------------------------------------------------------------------ driver
def stress(columns: Sequence[str], controllers: Sequence[str], runs: int, seed: int, out: Path,
           scheduler: Optional[str] = None, workers: Optional[int] = None,
           echo: Callable[[str], None] = print, only: Optional[Sequence[int]] = None) -> Dict[str, Dict[str, List[dict]]]:
    """Draw, run, score, and write out/report.md, out/scenarios.json, out/results.json and figures.
    only: run just these run numbers of the `runs` drawn (the same scenarios as in the full suite:
    each run's draws depend on (seed, run) alone)."""
    from ...ssp import save_ssp

    out.mkdir(parents=True, exist_ok=True)
    all_scores: Dict[str, Dict[str, List[dict]]] = {}
    all_scenarios: Dict[str, List[Scenario]] = {}
    worst: Dict[Tuple[str, str], List[Tuple[Scenario, dict]]] = {}
    for column in columns:
        for controller in controllers:
            check_overrides(column, controller)
    for column in columns:
        scenarios = select_runs(draw_scenarios(column, runs, seed), only)
        all_scenarios[column] = scenarios
        jobs = {}
        for controller in controllers:
            base, params = parse_controller(controller)
            template = save_ssp(scenario_system(scenarios[0], base), out / "ssp" / f"Stress_{column}_{base}.ssp",
                                resources=fmus_of_controller(column, base))
            for s in scenarios:
                jobs[(controller, s.run)] = (str(template), asdict(s),
                                             {**scenario_overrides(s), **{f"controller.{k}": v for k, v in params.items()}})
        results = run_jobs(run_scenario, jobs, f"stress {column} ({len(controllers)} controllers x {runs} runs)",
                           scheduler, workers)
        all_scores[column] = {c: [results[(c, s.run)]["score"] for s in scenarios] for c in controllers}
        for c in controllers:
            ranked = sorted(scenarios, key=lambda s: _badness(results[(c, s.run)]["score"]), reverse=True)
            worst[(column, c)] = [(s, results[(c, s.run)]["result"]) for s in ranked[:WORST]]
    (out / "scenarios.json").write_text(json.dumps({c: [asdict(s) for s in v] for c, v in all_scenarios.items()},
                                                   indent=1) + "\n")
    (out / "results.json").write_text(json.dumps(all_scores, indent=1) + "\n")
    for stale in out.glob("worst_*.png"):              # an earlier report's figures: report.md is replaced too
        stale.unlink()
    figures = {key: [f for f in (plot_run(s, r, key[1], out / f"worst_{key[0]}_{key[1]}_{s.run}.png") for s, r in runs_)
                     if f is not None]
               for key, runs_ in worst.items() if key[1] != "PI_FF"}
    text = report(all_scores, all_scenarios, controllers, runs, seed, figures, out)
    if only is not None:
        text = text.replace(f"--seed {seed}`", f"--seed {seed} --only {','.join(map(str, sorted(only)))}`", 1)
    (out / "report.md").write_text(text)
    echo(text.split("## Scenarios")[0])
    echo(f"wrote {out / 'report.md'}")
    return all_scores


WORST = 2


def select_runs(scenarios: List[Scenario], only: Optional[Sequence[int]]) -> List[Scenario]:
    """The scenarios of the given run numbers (all for None); a number not drawn is an error."""
    if only is None:
        return scenarios
    drawn = {s.run: s for s in scenarios}
    missing = sorted(set(only) - set(drawn))
    if missing:
        raise ValueError(f"runs {missing} not among the {len(scenarios)} drawn (0..{len(scenarios) - 1})")
    return [drawn[k] for k in sorted(set(only))]


def parse_controller(spec: str) -> Tuple[str, Dict[str, float]]:
    """"GMC_NN" or "GMC_NN[targetBox=0.5,K1D=1]": the controller and parameter overrides."""
    name, _, rest = spec.partition("[")
    params: Dict[str, float] = {}
    if rest:
        if not rest.endswith("]"):
            raise ValueError(f"{spec!r}: use NAME[parameter=value,...]")
        for item in rest[:-1].split(","):
            key, sep, value = item.partition("=")
            if not sep:
                raise ValueError(f"{spec!r}: {item!r} is not parameter=value")
            try:
                params[key.strip()] = float(value)
            except ValueError:
                raise ValueError(f"{spec!r}: {item!r}: the value of {key.strip()!r} is not a number") from None
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r} (one of {', '.join(CONTROLLERS)})")
    return name, params


def check_overrides(column: str, spec: str) -> None:
    """The overrides of a controller spec ("NN_MBC[eta=0.4]") against the FMU the column's runs load:
    each must name a settable parameter inside the range the FMU declares — found before any run
    starts, instead of every run failing at its initialization."""
    import difflib

    from ...errors import InputError
    from ...ssp.fmu_info import read_fmu_info
    from .closed_loop_ssp import controller_fmu

    base, params = parse_controller(spec)
    name = controller_fmu(base, column)
    path = fmus_of_controller(column, base)[f"resources/{name}.fmu"]
    info = read_fmu_info(path)
    for key, value in params.items():
        fv = info.variables.get(key)
        if fv is None or not fv.settable or fv.causality == "input":
            close = difflib.get_close_matches(key, [v.name for v in info.variables.values()
                                                    if v.settable and v.causality != "input"], n=3)
            raise InputError(f"{spec!r}: {name} has no settable parameter {key!r}"
                             + (f" (did you mean {', '.join(close)}?)" if close else ""),
                             f"`fmpy info {path}` lists its variables")
        why = fv.out_of_range(value)
        if why is not None:
            raise InputError(f"{spec!r}: {key} {why} ({name})", "give a value inside the declared range")


def fmus_of_controller(column: str, controller: str) -> Dict[str, str]:
    table = "6.1" if column == "LabColumn" else "6.2"
    return fmus_of(table, controller)


def run_scenario(ssp_path: str, scenario: dict, overrides: Dict[str, float]) -> dict:
    from ...master import SimulationError, simulate_ssp

    s = Scenario(**{k: v for k, v in scenario.items() if k != "stop_h"})
    error = None
    try:
        r = simulate_ssp(ssp_path, stop_time=s.stop_h * HOUR, step_size=60.0, output=RECORD, parameters=overrides)
    except SimulationError as exc:               # scored on what was recorded up to the failure
        r = exc.result
        error = failure_text(exc)
    sc = score(s, r)
    if error is not None:
        sc["error"] = error
    return {"score": sc, "result": {n: np.asarray(r[n]) for n in r.dtype.names}}


def failure_text(exc: Exception) -> str:
    """One line for the report: the master's message and the FMU's first error message (its cause)."""
    head = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    messages = list(getattr(exc, "report", {}).get("messages") or [])
    cause = next((m for m in messages if m.startswith("[Error") or m.startswith("[Fatal")), messages[-1] if messages else "")
    return f"{head}: {cause}" if cause else head


def _badness(sc: dict) -> Tuple[int, float]:
    """Runs out of control first, then by ISE of both compositions."""
    return (0 if sc["in_control"] else 1, sc["ISE_xD"] + sc["ISE_xB"])


# ----------------------------------------------------------------------------------- report
def _q(values: Sequence[float], q: float) -> float:
    return float(np.quantile(values, q)) if len(values) else float("nan")


def held_without_riding(verdict: dict) -> bool:
    """A feasibility verdict (stress_feasibility) whose setpoints are held inside the MV limits with no bound
    ridden for more than AT_BOUND_MAX_H at a stretch in any scored window: what the in-control rule allows."""
    return bool(verdict["feasible"]) and max((w["longest_outside_h"] for w in verdict["windows"]),
                                             default=0.0) <= AT_BOUND_MAX_H


def holdable_runs(verdicts_json: Path, column: str, scenarios: Sequence[Scenario]) -> Optional[set]:
    """The runs whose setpoints the plant holds inside the MV limits without riding a bound for more than
    AT_BOUND_MAX_H at a stretch in any scored window, from the verdicts of `stress_feasibility`
    (feasibility.json); None when the file is missing or not of these scenarios (a run without a verdict,
    or one of another draw)."""
    try:
        stored = json.loads(verdicts_json.read_text())
    except (OSError, ValueError):
        return None
    out = set()
    try:
        stored = stored.get(column, {})
        for s in scenarios:
            v = stored.get(str(s.run))
            if (v is None or v.get("scenario_seed") != s.seed
                    or [w["t0"] for w in v["windows"]] != [t0 for t0, _, scored in windows(s) if scored]):
                return None
            if held_without_riding(v):
                out.add(s.run)
    except (AttributeError, KeyError, TypeError):      # not verdicts of ours: the report goes without them
        return None
    return out


def controller_table(scores: Dict[str, List[dict]], controllers: Sequence[str],
                     holdable: Optional[set] = None) -> List[str]:
    """holdable: the runs the plant holds without riding a bound (holdable_runs), counted in a column of their own"""
    extra = ("| of the runs held without riding a bound ([feasibility](feasibility.md)) ", "|---") if holdable is not None else ("", "")
    rows = ["| controller | runs in control " + extra[0] + "| scored windows in control | ISE(x_D) median / p90 | "
            "ISE(x_B) median / p90 | valve travel median / p90 (lbmol/h) | longest at a bound, median / max (h) |",
            "|---|---" + extra[1] + "|---|---|---|---|---|"]
    for c in controllers:
        sc = scores[c]
        ok = sum(r["in_control"] for r in sc)
        wk = sum(r["windows_in_control"] for r in sc)
        wn = sum(r["windows_scored"] for r in sc)
        ise_d, ise_b, vt = ([r[k] for r in sc] for k in ("ISE_xD", "ISE_xB", "VT"))
        ab = [r["at_bound_h"] for r in sc]
        held = (f"| {sum(r['in_control'] for r in sc if r['run'] in holdable)}/{sum(r['run'] in holdable for r in sc)} "
                if holdable is not None else "")
        rows.append(f"| {c} | {ok}/{len(sc)} ({100 * ok / len(sc):.0f} %) {held}| {wk}/{wn} | "
                    f"{_q(ise_d, .5):.3g} / {_q(ise_d, .9):.3g} | "
                    f"{_q(ise_b, .5):.3g} / {_q(ise_b, .9):.3g} | {_q(vt, .5):.3g} / {_q(vt, .9):.3g} | "
                    f"{_q(ab, .5):.2g} / {max(ab):.2g} |")
    return rows


def head_to_head(scores: Dict[str, List[dict]], controllers: Sequence[str], reference: str = "PI_FF") -> List[str]:
    if reference not in scores:
        return []
    ref = scores[reference]
    rows = [f"| controller vs {reference} | in control where {reference} is not | lost where {reference} keeps control "
            f"| runs both in control | ISE(x_D) lower | ISE(x_B) lower | median ISE(x_D) ratio | median ISE(x_B) ratio |",
            "|---|---|---|---|---|---|---|---|"]
    for c in controllers:
        if c == reference:
            continue
        sc = scores[c]
        better = sum(a["in_control"] and not b["in_control"] for a, b in zip(sc, ref))
        worse = sum(b["in_control"] and not a["in_control"] for a, b in zip(sc, ref))
        both = [(a, b) for a, b in zip(sc, ref) if a["in_control"] and b["in_control"]]
        lower_d = sum(a["ISE_xD"] < b["ISE_xD"] for a, b in both)
        lower_b = sum(a["ISE_xB"] < b["ISE_xB"] for a, b in both)
        rd = _q([a["ISE_xD"] / b["ISE_xD"] for a, b in both], .5)
        rb = _q([a["ISE_xB"] / b["ISE_xB"] for a, b in both], .5)
        rows.append(f"| {c} | {better} | {worse} | {len(both)} | {lower_d}/{len(both)} | {lower_b}/{len(both)} | "
                    f"{rd:.3g} | {rb:.3g} |")
    return rows


def _cell(text: str) -> str:
    """Text for a markdown table cell: its pipes escaped."""
    return text.replace("|", "\\|")


def failed_runs(scores: Dict[str, List[dict]], controllers: Sequence[str]) -> List[str]:
    """The runs whose simulation stopped with an error, with it (scored above on what they recorded)."""
    rows = [f"| {c} | {r['run']} | {_cell(r['error'])} |" for c in controllers for r in scores[c] if r.get("error")]
    if not rows:
        return []
    return ["", "Runs stopped by an error (scored on what they recorded up to it; not in control):", "",
            "| controller | run | error |", "|---|---|---|", *rows]


def report(scores: Dict[str, Dict[str, List[dict]]], scenarios: Dict[str, List[Scenario]], controllers: Sequence[str],
           runs: int, seed: int, figures: Dict[Tuple[str, str], List[Path]], out: Path) -> str:
    lines = ["# Stress suite: the column controllers across the operating range", "",
             f"Generated by `neurocosim stress --runs {runs} --seed {seed}` (controllers: {', '.join(controllers)}). "
             "Each run: open loop from the S1 Table 6.1 / 6.2 moves, switch-on with a drawn setpoint, "
             f"{EVENTS} drawn events (feed-rate steps up to ±{100 * F_REL:.0f} %, feed-composition steps up to "
             f"±{100 * Z_REL:.0f} % relative, both, or dual setpoint steps anywhere in the nets' training range "
             f"widened by {100 * SP_WIDEN:.0f} % of its width), drifts and noise ×U(1, 2). The same scenarios "
             "and seeds for every controller.", "",
             "**In control**: every window (lab 5 h, high purity 10 h, on a grid from the switch-on) that starts at "
             "least one window after the latest event has mean |setpoint − measured| below the limit for both "
             "compositions (lab 0.01, high purity 0.001 mf), and no MV sat at a bound (its limits or, for the NN "
             f"controllers, the net's output bound) for more than {AT_BOUND_MAX_H:g} h at a stretch; the run "
             "completed. ISE/IAE: per-sample sums over the automatic period (1-min samples, measured compositions "
             "against the setpoint in effect); valve travel Σ|ΔL| + Σ|ΔV|."]
    holdable = {column: holdable_runs(out / "feasibility.json", column, ss) for column, ss in scenarios.items()}
    if any(h is not None for h in holdable.values()):
        lines += ["", "**Held without riding a bound**: the runs whose setpoints the plant's own steady state holds "
                  f"inside the MV limits without a bound for more than {AT_BOUND_MAX_H:g} h at a stretch in any scored "
                  "window, at the feed and efficiency the run saw (nothing the controllers know; "
                  "[feasibility.md](feasibility.md), from feasibility.json beside this report, "
                  "`python -m neurocosim.experiments.columns.stress_feasibility`)."]
    for column, sc in scores.items():
        lines += ["", f"## {column}", "", *controller_table(sc, controllers, holdable.get(column)), "",
                  *head_to_head(sc, controllers), *failed_runs(sc, controllers)]
        for c in controllers:
            for f in figures.get((column, c), []):
                lines += ["", f"![{c} {f.stem}]({f.name})"]
    lines += ["", "## Scenarios", ""]
    for column, ss in scenarios.items():
        lines += [f"### {column}", "", "| run | seed | drifts × | noise × | setpoint at switch-on | events (t h: kind → F, z, setpoints) |",
                  "|---|---|---|---|---|---|"]
        for s in ss:
            ev = "; ".join(f"{e['t_h']:g}: {e['kind']} → {e['F']:.4g}, {e['z']:.4g}, ({e['xD_sp']:.5g}, {e['xB_sp']:.4g})"
                           for e in s.events)
            lines.append(f"| {s.run} | {s.seed} | {s.drift_scale:.2f} | {s.noise_scale:.2f} | "
                         f"({s.setpoint[0]:.5g}, {s.setpoint[1]:.4g}) | {ev} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def plot_run(s: Scenario, r: Dict[str, np.ndarray], controller: str, path: Path) -> Optional[Path]:
    """The run's compositions, moves and disturbances (None: fewer than two samples recorded, a run
    that failed at its start; the report lists it with its error)."""
    if len(r["time"]) < 2:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = r["time"] / HOUR
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for a, (meas, sp, label) in zip(ax[:2], (("instruments.y[1]", "controller.xD_op", "x_D (mf)"),
                                            ("instruments.y[2]", "controller.xB_op", "x_B (mf)"))):
        a.plot(t, r[meas], lw=0.8, label="measured")
        a.plot(t, r[sp], "k--", lw=0.8, label="setpoint")
        a.set_ylabel(label)
        a.legend(fontsize=7)
    ax[2].plot(t, r["controller.L"], lw=0.8, label="L")
    ax[2].plot(t, r["controller.V"], lw=0.8, label="V")
    ax[2].set_ylabel("lbmol/h")
    ax[2].legend(fontsize=7)
    ax[3].plot(t, r["disturbances.y[1]"] / r["disturbances.y[1]"][0], lw=0.8, label="F / F(0)")
    ax[3].plot(t, r["disturbances.y[2]"] / r["disturbances.y[2]"][0], lw=0.8, label="z / z(0)")
    ax[3].plot(t, r["disturbances.y[3]"] / r["disturbances.y[3]"][0], lw=0.8, label="η / η(0)")
    ax[3].set_ylabel("relative")
    ax[3].legend(fontsize=7)
    ax[3].set_xlabel("time (h)")
    for a in ax:
        for e in s.events:
            a.axvline(e["t_h"], color="0.7", lw=0.6)
        a.grid(alpha=0.3)
    fig.suptitle(f"{s.column}, {controller}: {s.label()}", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
