"""Can the plant hold a stress run's setpoints at all, inside the MV limits?

The stress suite (stress.py) draws feed steps up to ±30 % and ±40 % together with setpoints 10 %
beyond the nets' range and efficiency drifts; some combinations need more boilup or less reflux
than S1 Table 3.1's MV range gives (e.g. high purity at F = 1040 lbmol/h, z = 0.168, η = 0.80 and
the nominal products needs V ≈ 406 lbmol/h against V_max = 375). This measures it per run, from
the plant FMU itself and nothing the controllers know:

* along each scored window, every 0.5 h (SAMPLE_H), the disturbances the plant actually saw (F, z,
  η as recorded in the run under PI_FF, RECORDER: the drifts are open loop, the same for every
  controller) and the setpoint in effect;
* there, the plant FMU's own steady state (its initialization, steady_plant.SteadyPlant) gives the
  L, V that hold the setpoint exactly: by continuation from the previous sample, then from starts
  spread over the MV box (the columns have input multiplicity: the lab's x_D 0.897, x_B 0.069 at
  z 0.20 holds at L, V = 0.056, 0.110 and at 9.3, 8.3 lbmol/h);
* when no such L, V lie inside the box, the smallest reachable error is the minimum of
  max(|x_D − x_D,sp|, |x_B − x_B,sp|) over the box: its four edges and bounded least squares from
  the spread starts (an interior optimum exists where the map folds);
* a window is *infeasible* when that smallest error, averaged over the window, exceeds the control
  limit for either composition — every controller's window mean is then above it, up to what a
  transient can borrow from the holdups. A run is infeasible when any scored window is. Separately,
  a window whose exact L, V lie outside the box for more than 1 h (AT_BOUND_MAX_H) at a stretch can
  be held only by riding a bound longer than the in-control rule allows.

Where the plant's initialization fails on the way (near the high-purity column's knife edge, where
x_D goes 0.98 → 0.99997 within 3 lbmol/h of V) a sample has no verdict and counts as reachable: a
run is never called infeasible on a failed solve. Steady states against a drifting plant are an
approximation (the high-purity column's slowest time constants are hours).

    python -m neurocosim.experiments.columns.stress_feasibility [--column C] [--runs 50] [--seed 1]
        [--results docs/stress/results.json] --out DIR      # -> DIR/feasibility.md, feasibility.json
        [--verdicts DIR/feasibility.json]     # the report again from those verdicts, beside new --results
"""
from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from .steady_plant import SteadyPlant, log_impurity_residual
from .stress import AT_BOUND_MAX_H, held_without_riding   # the in-control rule: no MV at a bound longer than this

HOUR = 3600.0
SAMPLE_H = 0.5           # h between the steady-state checks along a window
EDGE_GRID = 17           # points per box edge before the bounded refinement
FAILED = 30.0            # log-odds residual standing in for a failed plant initialization
BOX_STARTS = 2          # per MV: the starts spread over the box against input multiplicity
HOMOTOPY_STEPS = 4       # most steps of the continuation from a solved neighbour
Point = Tuple[float, float, float, float, float]     # F (lbmol/h), z, η, x_D, x_B (mf)


@dataclass(frozen=True)
class Box:
    """The MV limits (lbmol/h)."""
    Lmin: float
    Lmax: float
    Vmin: float
    Vmax: float

    def inside(self, L: float, V: float) -> bool:
        return self.Lmin <= L <= self.Lmax and self.Vmin <= V <= self.Vmax


class Reachability:
    """The smallest steady-state error the plant can reach inside `box` (lbmol/h) at given
    disturbances and setpoint, with the moves that hold the setpoint exactly (or None)."""

    def __init__(self, fmu: Path, box: Box, limit: float) -> None:
        self.plant = SteadyPlant(fmu)
        self.box = box
        self.limit = limit

    def close(self) -> None:
        self.plant.close()

    def _steady(self, F: float, z: float, eta: float, L: float, V: float) -> Optional[Tuple[float, float]]:
        """The plant's steady (x_D, x_B), or None where its initialization does not converge."""
        try:
            return self.plant.steady(F=F, z=z, L=L, V=V, eta=eta)
        except Exception:
            return None

    def _signed_errors(self, F: float, z: float, eta: float, L: float, V: float, xD: float, xB: float
                       ) -> Optional[np.ndarray]:
        x = self._steady(F, z, eta, L, V)
        return None if x is None else np.array([x[0] - xD, x[1] - xB])

    def _errors(self, F: float, z: float, eta: float, L: float, V: float, xD: float, xB: float) -> Tuple[float, float]:
        e = self._signed_errors(F, z, eta, L, V, xD, xB)
        return (np.inf, np.inf) if e is None else (float(abs(e[0])), float(abs(e[1])))

    def _solve(self, q: Point, guess: Sequence[float]) -> Optional[Tuple[float, float]]:
        """The L, V whose steady state is q's (x_D, x_B) exactly, from guess (log-impurity
        residuals, as SteadyPlant.design), or None."""
        F, z, eta, xD, xB = q

        def residual(lv: np.ndarray) -> np.ndarray:
            x = self._steady(F, z, eta, float(lv[0]), float(lv[1]))
            return np.array([FAILED, FAILED]) if x is None else log_impurity_residual(x, xD, xB)

        x0 = np.asarray(guess, float)
        sol = least_squares(residual, x0=x0, x_scale=np.abs(x0), diff_step=1e-7, xtol=1e-13, ftol=1e-13,
                            bounds=(1e-9, np.inf))
        return (float(sol.x[0]), float(sol.x[1])) if np.abs(sol.fun).max() <= 1e-6 else None

    def exact(self, q: Point, known: Point, known_lv: Tuple[float, float]) -> Optional[Tuple[float, float]]:
        """The moves of q from those of a solved neighbour (known, known_lv): directly, else along
        the straight path from known to q in 2, 4, ... HOMOTOPY_STEPS steps (each from the last), so
        the solve never starts far from its answer. None when there is none on the way (e.g. x_D
        above the column's reach)."""
        lv = self._solve(q, known_lv)
        n = 2
        while lv is None and n <= HOMOTOPY_STEPS:
            lv = known_lv
            for k in range(1, n + 1):
                lv = self._solve(tuple(a + (b - a) * k / n for a, b in zip(known, q)), lv)
                if lv is None:
                    break
            n *= 2
        return lv

    def _edge_best(self, F: float, z: float, eta: float, xD: float, xB: float) -> Tuple[float, float]:
        """(eD, eB) minimising max(eD, eB) over the box's four edges."""
        bx = self.box
        edges = [("L", bx.Lmin, (bx.Vmin, bx.Vmax)), ("L", bx.Lmax, (bx.Vmin, bx.Vmax)),
                 ("V", bx.Vmin, (bx.Lmin, bx.Lmax)), ("V", bx.Vmax, (bx.Lmin, bx.Lmax))]
        best = (np.inf, np.inf)
        for fixed, value, (lo, hi) in edges:
            moves = (lambda u: (value, u)) if fixed == "L" else (lambda u: (u, value))
            errors = lambda u: self._errors(F, z, eta, *moves(u), xD, xB)
            grid = np.linspace(lo, hi, EDGE_GRID)
            on_grid = [errors(u) for u in grid]          # each is a plant initialization: computed once
            k = int(np.argmin([max(e) for e in on_grid]))
            a, b = grid[max(k - 1, 0)], grid[min(k + 1, EDGE_GRID - 1)]
            u = float(minimize_scalar(lambda v: max(errors(v)), bounds=(a, b), method="bounded",
                                      options={"xatol": 1e-6 * (hi - lo)}).x)
            refined = errors(u)
            e = refined if max(refined) <= max(on_grid[k]) else on_grid[k]
            if max(e) < max(best):
                best = e
        return best

    def at(self, q: Point, known: Point, known_lv: Tuple[float, float]) -> dict:
        """At q = (F, z, η, x_D, x_B): {"L", "V": the exact moves (nan unsolved), "inside": bool,
        "eD", "eB": the smallest reachable errors (mf), "solved": bool}; known, known_lv: a solved
        neighbour."""
        lv = self.exact(q, known, known_lv)
        if lv is None or not self.box.inside(*lv):
            # the columns have input multiplicity (the lab's x_D 0.897, x_B 0.069 at z 0.20 holds at
            # L, V = 0.056, 0.110 and at 9.3, 8.3 lbmol/h): look for an exact solution inside the box
            # from starts spread over it before calling the setpoint out of reach
            for x0 in self._box_starts():
                other = self._solve(q, x0)
                if other is not None and self.box.inside(*other):
                    lv = other
                    break
        if lv is None:
            # no verdict: near the high-purity column's knife edge (x_D 0.98 → 0.99997 within 3 lbmol/h
            # of V) the plant's own initialization fails on some moves, so a failed solve is no proof
            # that the setpoint is out of reach; counted as reachable (error 0), and reported
            return {"L": float("nan"), "V": float("nan"), "inside": True, "eD": 0.0, "eB": 0.0, "solved": False}
        L, V = lv
        if self.box.inside(L, V):
            return {"L": L, "V": V, "inside": True, "eD": 0.0, "eB": 0.0, "solved": True}
        eD, eB = self._smallest_error(q)
        return {"L": L, "V": V, "inside": False, "eD": float(eD), "eB": float(eB), "solved": True}

    def _box_starts(self) -> List[Tuple[float, float]]:
        """BOX_STARTS × BOX_STARTS moves spread over the box (geometrically: the flows span decades)."""
        b = self.box
        fr = np.linspace(0.1, 0.9, BOX_STARTS)
        Ls = b.Lmin * (b.Lmax / b.Lmin) ** fr
        Vs = b.Vmin * (b.Vmax / b.Vmin) ** fr
        return [(float(L), float(V)) for L in Ls for V in Vs]

    def _smallest_error(self, q: Point) -> Tuple[float, float]:
        """(eD, eB) minimising max(eD, eB) inside the box: the best of the edges and of bounded
        least-squares solves from the box's starts (an interior optimum exists where the map folds)."""
        F, z, eta, xD, xB = q
        eD, eB = self._edge_best(*q)
        b = self.box
        lo, hi = np.array([b.Lmin, b.Vmin]), np.array([b.Lmax, b.Vmax])

        def residual(lv: np.ndarray) -> np.ndarray:
            e = self._signed_errors(F, z, eta, float(lv[0]), float(lv[1]), xD, xB)
            return np.array([FAILED, FAILED]) if e is None else e / self.limit

        for x0 in self._box_starts():
            sol = least_squares(residual, x0=np.array(x0), x_scale=hi - lo, diff_step=1e-6, bounds=(lo, hi))
            e = self._signed_errors(F, z, eta, float(sol.x[0]), float(sol.x[1]), xD, xB)
            if e is not None and np.abs(e).max() < max(eD, eB):
                eD, eB = float(abs(e[0])), float(abs(e[1]))
        return eD, eB


def _setpoint_at(events: Sequence[Mapping], setpoint: Tuple[float, float], t_h: float) -> Tuple[float, float]:
    sp = tuple(setpoint)
    for e in events:
        if e["t_h"] <= t_h + 1e-9:
            sp = (e["xD_sp"], e["xB_sp"])
    return sp[0], sp[1]


def run_feasibility(windows: Sequence[Tuple[float, float, bool]], events: Sequence[Mapping],
                    setpoint: Tuple[float, float], traces: Mapping[str, np.ndarray], reach: Reachability,
                    anchor: Tuple[Point, Tuple[float, float]]) -> dict:
    """The scored windows' reachability along the recorded disturbances of one run.

    traces: "time" (s) and "disturbances.y[1..3]" (F lbmol/h, z, η) as the plant saw them; anchor:
    a solved point (F, z, η, x_D, x_B) and its moves L, V to start the continuation from."""
    t = np.asarray(traces["time"]) / HOUR
    F, z, eta = (np.asarray(traces[f"disturbances.y[{i}]"]) for i in (1, 2, 3))
    rows: List[dict] = []
    known, known_lv = anchor
    for t0, t1, scored in windows:
        if not scored:
            continue
        samples = np.arange(t0 + SAMPLE_H / 2, t1, SAMPLE_H)
        pts = []
        for ts in samples:
            F_s, z_s, eta_s = (float(np.interp(ts, t, a)) for a in (F, z, eta))
            q = (F_s, z_s, eta_s, *_setpoint_at(events, setpoint, ts))
            p = reach.at(q, known, known_lv)
            if p["solved"]:
                known, known_lv = q, (p["L"], p["V"])
            pts.append({**p, "t_h": float(ts), "F": F_s, "z": z_s, "eta": eta_s})
        eD = float(np.mean([p["eD"] for p in pts]))
        eB = float(np.mean([p["eB"] for p in pts]))
        exact = [p for p in pts if p["solved"]]
        rows.append({"t0": t0, "t1": t1, "eD_min": eD, "eB_min": eB,
                     "feasible": bool(eD < reach.limit and eB < reach.limit),
                     "outside_h": SAMPLE_H * sum(not p["inside"] for p in pts),
                     "longest_outside_h": SAMPLE_H * _longest_run([not p["inside"] for p in pts]),
                     "L_needed": [min((p["L"] for p in exact), default=np.nan), max((p["L"] for p in exact), default=np.nan)],
                     "V_needed": [min((p["V"] for p in exact), default=np.nan), max((p["V"] for p in exact), default=np.nan)],
                     "unsolved_samples": sum(not p["solved"] for p in pts),
                     "eta": [min(p["eta"] for p in pts), max(p["eta"] for p in pts)]})
    return {"feasible": all(r["feasible"] for r in rows), "windows": rows}


def _longest_run(flags: Sequence[bool]) -> int:
    longest = current = 0
    for f in flags:
        current = current + 1 if f else 0
        longest = max(longest, current)
    return longest


def describe(f: dict, box: Box) -> str:
    """Why a run is infeasible (its worst window), or 'yes'."""
    if f["feasible"]:
        return "yes"
    w = max((r for r in f["windows"] if not r["feasible"]), key=lambda r: max(r["eD_min"], r["eB_min"]))
    return (f"no: {w['t0']:g}–{w['t1']:g} h, {_needs(w, box) or 'at the box edge'}; smallest mean error "
            f"x_D {w['eD_min']:.2g}, x_B {w['eB_min']:.2g} mf")


def _needs(w: dict, box: Box) -> str:
    (lo_L, hi_L), (lo_V, hi_V) = w["L_needed"], w["V_needed"]
    why = []
    if np.isfinite(hi_V) and hi_V > box.Vmax:
        why.append(f"V up to {hi_V:.4g} > {box.Vmax:.4g}")
    if np.isfinite(lo_V) and lo_V < box.Vmin:
        why.append(f"V down to {lo_V:.4g} < {box.Vmin:.4g}")
    if np.isfinite(hi_L) and hi_L > box.Lmax:
        why.append(f"L up to {hi_L:.4g} > {box.Lmax:.4g}")
    if np.isfinite(lo_L) and lo_L < box.Lmin:
        why.append(f"L down to {lo_L:.4g} < {box.Lmin:.4g}")
    return ", ".join(why)


# ------------------------------------------------------------------------------------ driver
def feasibility_job(ssp_path: str, scenario: dict, overrides: Dict[str, float]) -> dict:
    """One run (a dask job): the scenario under the template's controller for its disturbance
    record, then run_feasibility on the plant FMU's FMI 2 build in fmus/dist."""
    from . import stress

    s = stress.Scenario(**{k: v for k, v in scenario.items() if k != "stop_h"})
    traces = stress.run_scenario(ssp_path, scenario, overrides)["result"]
    F0, z0, xD0, xB0 = stress.STEADY_COLUMNS[s.column].nominal
    ol = stress.OPEN_LOOP[s.column]
    reach = Reachability(dist_fmu(s.column), mv_box(s.column), stress.CONTROL_LIMIT[s.column])
    try:
        nominal = (F0, z0, ol["eta"], xD0, xB0)
        lv = reach._solve(nominal, (ol["L"], ol["V"]))
        if lv is None:
            raise RuntimeError(f"no steady state of {s.column} holds the nominal point {nominal}")
        verdict = run_feasibility(stress.windows(s), s.events, tuple(s.setpoint), traces, reach, (nominal, lv))
        verdict["scenario_seed"] = s.seed          # which draw it is of (stress.holdable_runs checks it)
        return verdict
    finally:
        reach.close()


def dist_fmu(name: str) -> Path:
    """The FMI 2 build of an FMU in fmus/dist (the plant, or the recorder's controller)."""
    from ..common.ssp_files import dist_fmus
    return Path(dist_fmus([name])[f"resources/{name}.fmu"])


def mv_box(column: str) -> Box:
    """The MV limits every controller of the suite obeys (S1 Table 3.1's ranges, the FMUs' defaults)."""
    from ...fmubuild.controller_fmus import CONTROLLER_DEFAULTS
    d = CONTROLLER_DEFAULTS[column]
    return Box(d["Lmin"], d["Lmax"], d["Vmin"], d["Vmax"])


def feasibility(columns: Sequence[str], runs: int, seed: int, out: Path, results: Optional[Path] = None,
                only: Optional[Sequence[int]] = None, scheduler: Optional[str] = None,
                workers: Optional[int] = None, echo: Callable[[str], None] = print) -> Dict[str, Dict[int, dict]]:
    """Every drawn run's feasibility (the scenarios of `neurocosim stress --runs runs --seed seed`);
    writes out/feasibility.md and out/feasibility.json. results: a stress results.json of the same
    draw, to set each run's verdict beside the controllers'."""
    from dataclasses import asdict

    from ...ssp import save_ssp
    from . import stress
    from .reproduce import run_jobs

    out.mkdir(parents=True, exist_ok=True)
    verdicts: Dict[str, Dict[int, dict]] = {}
    for column in columns:
        scenarios = stress.select_runs(stress.draw_scenarios(column, runs, seed), only)
        with tempfile.TemporaryDirectory(prefix="ncs_feasibility_") as tmp:    # the recorder's SSP is scratch
            template = save_ssp(stress.scenario_system(scenarios[0], RECORDER), Path(tmp) / f"Feasibility_{column}.ssp",
                                resources=stress.fmus_of_controller(column, RECORDER))
            jobs = {s.run: (str(template), asdict(s), stress.scenario_overrides(s)) for s in scenarios}
            done = run_jobs(feasibility_job, jobs, f"feasibility {column} ({len(jobs)} runs)", scheduler, workers)
        verdicts[column] = {k: done[k] for k in sorted(done)}
    echo(write_report(verdicts, runs, seed, out, results))
    echo(f"wrote {out / 'feasibility.md'}")
    return verdicts


def write_report(verdicts: Dict[str, Dict[int, dict]], runs: int, seed: int, out: Path,
                 results: Optional[Path]) -> str:
    """out/feasibility.json and out/feasibility.md (returned) from the verdicts, beside the controllers' in
    the stress results.json `results` (None: none)"""
    scores = json.loads(results.read_text()) if results else {}
    out.mkdir(parents=True, exist_ok=True)
    (out / "feasibility.json").write_text(json.dumps({c: {str(k): v for k, v in d.items()} for c, d in verdicts.items()},
                                                     indent=1, default=float) + "\n")
    text = report(verdicts, scores, runs, seed, results)
    (out / "feasibility.md").write_text(text)
    return text


def rewrite_report(verdicts_json: Path, columns: Sequence[str], runs: int, seed: int, out: Path,
                   results: Optional[Path] = None, only: Optional[Sequence[int]] = None,
                   echo: Callable[[str], None] = print) -> Dict[str, Dict[int, dict]]:
    """out/feasibility.md (and .json) from the verdicts of an earlier `feasibility` run on the same
    draw, beside a new stress results.json: the verdicts depend on the scenarios alone."""
    from . import stress

    not_ours = f"{verdicts_json}: not the verdicts of stress_feasibility (feasibility.json)"
    try:
        stored = json.loads(verdicts_json.read_text())
    except ValueError:
        raise ValueError(not_ours) from None
    verdicts: Dict[str, Dict[int, dict]] = {}
    for column in columns:
        wanted = stress.select_runs(stress.draw_scenarios(column, runs, seed), only)
        try:
            have = {int(k): v for k, v in stored.get(column, {}).items()
                    if isinstance(v["windows"], list) and "feasible" in v}
        except (AttributeError, KeyError, TypeError, ValueError):
            raise ValueError(not_ours) from None
        missing = [s.run for s in wanted if s.run not in have]
        if missing:
            raise ValueError(f"{verdicts_json}: no verdicts for {column} run(s) {', '.join(map(str, missing))} "
                             f"of --runs {runs} --seed {seed}")
        other = [s.run for s in wanted if have[s.run].get("scenario_seed", s.seed) != s.seed]
        if other:
            raise ValueError(f"{verdicts_json}: the verdicts of {column} run(s) {', '.join(map(str, other))} are of "
                             f"another draw than --runs {runs} --seed {seed}")
        # verdicts written before they recorded their draw are taken as of the draw given
        verdicts[column] = {s.run: {**have[s.run], "scenario_seed": s.seed} for s in wanted}
    write_report(verdicts, runs, seed, out, results)
    echo(f"wrote {out / 'feasibility.md'}")
    return verdicts


# the disturbances are open loop: any controller's run records what the plant saw
RECORDER = "PI_FF"


def report(verdicts: Dict[str, Dict[int, dict]], scores: Mapping[str, Mapping[str, List[dict]]], runs: int, seed: int,
           results: Optional[Path]) -> str:
    lines = ["# Stress suite: can the plant hold the setpoints at all?", "",
             f"Generated by `python -m neurocosim.experiments.columns.stress_feasibility --runs {runs} --seed {seed}` "
             "(the scenarios of `neurocosim stress` with the same runs and seed).", "",
             *"\n\n".join(__doc__.split("\n\n")[1:3]).split("\n"),
             "", f"Along every scored window, every {SAMPLE_H:g} h. *Outside*: hours of the scored windows where the "
             "moves that hold the setpoint exactly lie outside the MV limits (a controller that holds the "
             "setpoint there rides a bound, or stays inside it with the error the smallest-error column gives). "
             "*Unsolved*: samples where the plant's initialization failed on the way to the exact moves (no "
             "verdict; counted as reachable, so a run is never called infeasible on a failed solve)."]
    for column, runs_ in verdicts.items():
        box = mv_box(column)
        sc = scores.get(column, {})
        ctrls = list(sc)
        n_ok = sum(f["feasible"] for f in runs_.values())
        lines += ["", f"## {column}", "",
                  f"MV limits L {box.Lmin:g}–{box.Lmax:g}, V {box.Vmin:g}–{box.Vmax:g} lbmol/h. Feasible runs: "
                  f"**{n_ok}/{len(runs_)}**. Runs whose setpoints need the moves outside the limits for more than "
                  f"{AT_BOUND_MAX_H:g} h at a stretch in a scored window (holding them means riding a bound longer "
                  f"than the in-control rule allows): {sum(_longest_outside_h(f) > AT_BOUND_MAX_H for f in runs_.values())}.", ""]
        head = "| run | feasible | outside (h), longest stretch | L, V needed (lbmol/h) | smallest mean error x_D / x_B (mf), worst window | unsolved |"
        rule = "|---|---|---|---|---|---|"
        if ctrls:
            head += " lost by |"
            rule += "---|"
        lines += [head, rule]
        for run, f in runs_.items():
            ws = f["windows"]
            L = [v for w in ws for v in w["L_needed"] if np.isfinite(v)]
            V = [v for w in ws for v in w["V_needed"] if np.isfinite(v)]
            worst = max(ws, key=lambda w: max(w["eD_min"], w["eB_min"])) if ws else None
            row = (f"| {run} | {describe(f, box)} | {_outside_h(f):g}, {_longest_outside_h(f):g} | "
                   f"{_span(L)}, {_span(V)} | "
                   + (f"{worst['eD_min']:.2g} / {worst['eB_min']:.2g} ({worst['t0']:g}–{worst['t1']:g} h) | "
                      if worst and max(worst["eD_min"], worst["eB_min"]) > 0 else "0 / 0 | ")
                   + f"{sum(w['unsolved_samples'] for w in ws)} |")
            if ctrls:
                lost = [c for c in ctrls if run < len(sc[c]) and not sc[c][run]["in_control"]]
                row += f" {', '.join(lost) or '–'} |"
            lines.append(row)
        if ctrls:
            lines += ["", f"| controller | runs in control | of the feasible runs | of the feasible runs needing ≤ {AT_BOUND_MAX_H:g} h "
                      "at a stretch outside |",
                      "|---|---|---|---|"]
            for c in ctrls:
                got = {r["run"]: r["in_control"] for r in sc[c] if r["run"] in runs_}
                feas = [r for r, f in runs_.items() if f["feasible"] and r in got]
                inner = [r for r in feas if held_without_riding(runs_[r])]
                lines.append(f"| {c} | {sum(got.values())}/{len(got)} | {sum(got[r] for r in feas)}/{len(feas)} | "
                             f"{sum(got[r] for r in inner)}/{len(inner)} |")
            lines += ["", f"The controllers' verdicts: {results.name if results else '–'} (`neurocosim stress --runs {runs} "
                          f"--seed {seed}`)."]
    return "\n".join(lines) + "\n"


def _outside_h(f: dict) -> float:
    return float(sum(w["outside_h"] for w in f["windows"]))


def _longest_outside_h(f: dict) -> float:
    return float(max((w["longest_outside_h"] for w in f["windows"]), default=0.0))


def _span(v: Sequence[float]) -> str:
    return f"{min(v):.4g}–{max(v):.4g}" if v else "–"


def main(argv: Optional[Sequence[str]] = None) -> None:
    import argparse

    from . import stress

    ap = argparse.ArgumentParser(prog="python -m neurocosim.experiments.columns.stress_feasibility",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--column", action="append", choices=sorted(stress.PERIOD_H),
                    help="a column (repeatable; default both)")
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", default=None, help="comma-separated run numbers of the draw")
    ap.add_argument("--results", type=Path, default=None,
                    help="a stress results.json of the same draw (e.g. docs/stress/results.json)")
    ap.add_argument("--verdicts", type=Path, default=None,
                    help="a feasibility.json of the same draw: write the report from its verdicts instead of "
                         "solving again (they depend on the scenarios, not on the controllers: for new --results)")
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    if a.runs < 1:
        ap.error(f"--runs {a.runs}: at least 1")
    if a.results is not None and not a.results.is_file():
        ap.error(f"--results {a.results}: no such file")
    only = [int(x) for x in a.only.split(",")] if a.only else None
    columns = a.column or ["LabColumn", "HighPurityColumn"]
    if a.verdicts is not None:
        if not a.verdicts.is_file():
            ap.error(f"--verdicts {a.verdicts}: no such file")
        try:
            rewrite_report(a.verdicts, columns, a.runs, a.seed, a.out, a.results, only)
        except ValueError as exc:      # verdicts of another draw
            ap.error(str(exc))
        return
    for column in columns:
        missing = [n for n in (column, RECORDER) if not dist_fmu(n).is_file()]
        if missing:
            ap.error(f"{', '.join(str(dist_fmu(n)) for n in missing)} not built: run `neurocosim build` first")
    try:
        feasibility(columns, a.runs, a.seed, a.out, a.results, only, a.scheduler, a.workers)
    except ValueError as exc:          # e.g. --only naming a run that was not drawn
        ap.error(str(exc))


if __name__ == "__main__":
    main()
