"""`neurocosim tune`: the controller tunings of S1 §5.2.1 and §6.1 as code.

PI_FF (S1 §6.1; docs/sources.md D8): Ziegler–Nichols open-loop PI rules on
the diagonal FOPDT models (Kc = 0.9 τ/(K θ), τ_I = 3.33 θ; the D8 table, from Tables 4.3/4.4),
then one common factor f on both Kc and one multiplier m on both τ_I, searched on a grid
f ∈ F_GRID, m ∈ M_GRID to minimise Σ over the column's Chapter VI tests of
(ISE/ISE_ref + IAE/IAE_ref + VT/VT_ref) — the source's "subjective balance" made explicit; the
references are the metrics of the D8 starting point f = 0.5, m = 1. Tunings are ranked by the
number of windows in which a test leaves control first, then by that score. Every run is a dask job (closed-loop SSPs with the tuning as
parameter overrides). The result is written with the date, the grid and every score.

GMC_NN (S1 §5.2.1, the source's procedure automated; NN_MBC's GMC reference law by the same): with K2 = 0, raise the common K1 along
K1_GRID. Below some K1 the loops do not work at all — the law x_SS = b + (1 − K1)·x + K1·x_SP
feeds (1 − K1)·x back positively, which a plant with more gain than the net (M) turns into a
drift to the limits unless K1 > 1 − 1/M — so the search starts at the first *working* K1 (no MV
pinned, run complete) and raises it until the loops oscillate — an MV pinned for half a window
(saturated net or limit), or more than OSCILLATION_VT times the valve travel of that first
working K1 — and backs off to the last K1 before that; then raise the common
K2·T along K2T_GRID (T: the average open-loop time constants of S1 §5.1) until the offset is
removed in reasonable time — mean |error| over the last hour of every window below OFFSET_TOL —
without oscillation or a window out of control; the smallest such K2 is kept. Where none does,
the record says so (found = false) and keeps the best of them."""
from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np


from .closed_loop_ssp import TABLE_COLUMN, closed_loop_system, fmus_of, switch_on_measurements, system_name
from .metrics import run_metrics, window_offsets
from .published import WINDOWS

# docs/sources.md D8: ZN on the paired FOPDT models (lab θ = 0.05 h DEFAULT)
ZN = {"LabColumn": {"KcD": 1.0, "tauID": 0.167, "KcB": -1.65, "tauIB": 0.167},
      "HighPurityColumn": {"KcD": 1217.0, "tauID": 0.63, "KcB": -4104.0, "tauIB": 0.26}}
F_GRID = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
M_GRID = (1.0, 1.5, 2.0, 3.0)
START = (0.5, 1.0)


def pi_tuning(column: str, f: float, m: float) -> Dict[str, float]:
    z = ZN[column]
    return {"KcD": f * z["KcD"], "tauID": m * z["tauID"], "KcB": f * z["KcB"], "tauIB": m * z["tauIB"]}


def _run(ssp_path: str, overrides: Dict[str, float], control_limit: float, column: str, table: str) -> dict:
    """One closed-loop run; `overrides` as {"component.variable": value} (bare names: the controller's).
    The setpoints held from the switch-on are the measurements of this run's own start-up (its seeds)."""
    from ...master import SimulationError, simulate_ssp
    from .reproduce import RECORD, completed_windows

    params = {k if "." in k else f"controller.{k}": v for k, v in overrides.items()}
    params.update(switch_on_measurements(Path(ssp_path), params, table))
    try:
        r = simulate_ssp(ssp_path, step_size=60.0, output=RECORD, parameters=params)
    except SimulationError as exc:
        r = exc.result
    windows = completed_windows(column, r)
    return {"metrics": run_metrics(r, windows, control_limit), "offsets": window_offsets(r, windows),
            "pinned": _pinned(r, windows), "complete": len(windows) == len(WINDOWS[column])}


def _pinned(r: np.ndarray, windows: Sequence[Tuple[float, float]]) -> bool:
    """An MV held still (saturated net, MV limit) for more than half of some window: with noisy
    measurements a working loop moves its MVs at every sample."""
    for t0, t1 in windows:
        k = (r["time"] > t0 * 3600.0 + 1e-6) & (r["time"] <= t1 * 3600.0 + 1e-6)
        for name in ("controller.L", "controller.V"):
            u = r[name][k]
            if len(u) > 2 and np.mean(np.abs(np.diff(u)) <= 1e-9 * np.abs(u[1:])) > 0.5:
                return True
    return False


def _totals(rows: List[dict]) -> Dict[str, float]:
    return {"ISE": sum(r["ISE_xD"] + r["ISE_xB"] for r in rows), "IAE": sum(r["IAE_xD"] + r["IAE_xB"] for r in rows),
            "VT": sum(r["VT_L"] + r["VT_V"] for r in rows)}


def _run_candidates(column: str, controller: str, candidates: Dict[tuple, Dict[str, float]], out_dir: Path,
                    scheduler: Optional[str], workers: Optional[int], desc: str,
                    tables: Optional[Sequence[str]] = None) -> Tuple[List[str], Dict[tuple, dict]]:
    """Every candidate (parameter overrides) on every Chapter VI test of the column (or `tables`),
    as dask jobs: {(candidate key, table): run summary}."""
    from ...ssp import save_ssp
    from .reproduce import CONTROL_LIMIT, run_jobs

    tables = list(tables or [t for t, c in TABLE_COLUMN.items() if c == column])
    paths = {t: str(save_ssp(closed_loop_system(t, controller), out_dir / "ssp" / f"{system_name(t, controller)}.ssp",
                             resources=fmus_of(t, controller))) for t in tables}
    jobs = {(key, t): (paths[t], params, CONTROL_LIMIT[column], column, t)
            for key, params in candidates.items() for t in tables}
    return tables, run_jobs(_run, jobs, desc, scheduler, workers)


def _record(record: dict, record_dir: Path, name: str) -> Path:
    record_dir.mkdir(parents=True, exist_ok=True)
    path = record_dir / name
    path.write_text(json.dumps(record, indent=1) + "\n")
    return path


def tune_pi(column: str, out_dir: Path, scheduler: Optional[str] = None, workers: Optional[int] = None,
            f_grid: Sequence[float] = F_GRID, m_grid: Sequence[float] = M_GRID,
            record_dir: Optional[Path] = None, echo: Callable[[str], None] = print) -> dict:
    grid = sorted({START, *[(f, m) for f in f_grid for m in m_grid]})
    tables, results = _run_candidates(column, "PI_FF", {fm: pi_tuning(column, *fm) for fm in grid}, out_dir,
                                      scheduler, workers, f"PI_FF tuning, {column}")
    results = {(f, m, t): v for ((f, m), t), v in results.items()}
    ref = {t: _totals(results[(*START, t)]["metrics"]) for t in tables}
    scores = []
    for f, m in grid:
        total, lost = 0.0, 0
        for t in tables:
            res = results[(f, m, t)]
            lost += sum(not r["in_control"] for r in res["metrics"]) + (0 if res["complete"] else len(WINDOWS[column]))
            tot = _totals(res["metrics"])
            total += sum(tot[k] / ref[t][k] for k in ("ISE", "IAE", "VT"))
        scores.append({"f": f, "m": m, "windows_out_of_control": lost, "score": total})
    # fewest windows out of control first, then the balance of the metrics
    best = min(scores, key=lambda s: (s["windows_out_of_control"], s["score"]))
    record = {"column": column, "controller": "PI_FF", "date": dt.date.today().isoformat(),
              "method": "ZN open-loop PI on the docs/sources.md D8 FOPDT table, common factor f on Kc and multiplier m "
                        "on tau_I, grid search on sum over tests of ISE/ISE_ref + IAE/IAE_ref + VT/VT_ref "
                        "(refs: f = 0.5, m = 1); ranked by windows out of control first",
              "tests": [f"Table {t}" for t in tables], "zn": ZN[column], "start": list(START),
              "best": {"f": best["f"], "m": best["m"], "score": best["score"],
                       "windows_out_of_control": best["windows_out_of_control"], **pi_tuning(column, best["f"], best["m"])},
              "scores": scores}
    path = _record(record, record_dir or out_dir, f"{column}_PI_FF.json")
    start = next(s for s in scores if (s["f"], s["m"]) == START)
    echo(f"{column} PI_FF: best f = {best['f']:g}, m = {best['m']:g} (score {best['score']:.3g}, "
         f"{best['windows_out_of_control']} windows out of control; start f = 0.5, m = 1: score "
         f"{start['score']:.3g}, {start['windows_out_of_control']} out of control) -> {path}")
    return record


# --------------------------------------------------------------------------- GMC_NN (S1 §5.2.1)
K1_GRID = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)
K2T_GRID = (0.1, 0.25, 0.5, 1.0, 2.0)          # K2 = K2T / T (1/h)
OSCILLATION_VT = 3.0
OFFSET_TOL = {"LabColumn": 2e-3, "HighPurityColumn": 2e-4}       # mf, mean |e| over a window's last hour
T_AVERAGE = {"LabColumn": (0.218, 0.290), "HighPurityColumn": (1.20, 0.369)}   # S1 §5.1 T_D, T_B (h), from Tables 4.3/4.4


def gmc_tuning(column: str, K1: float, K2T: float) -> Dict[str, float]:
    TD, TB = T_AVERAGE[column]
    return {"K1D": K1, "K1B": K1, "K2D": K2T / TD, "K2B": K2T / TB}


def _summary(tables: Sequence[str], results: Dict[tuple, dict], key: tuple) -> Dict[str, float]:
    rows = [r for t in tables for r in results[(key, t)]["metrics"]]
    offsets = [o for t in tables for o in results[(key, t)]["offsets"]]
    complete = all(results[(key, t)]["complete"] for t in tables)
    return {"windows_out_of_control": sum(not r["in_control"] for r in rows) + (0 if complete else 1000),
            "pinned": any(results[(key, t)]["pinned"] for t in tables), "complete": complete,
            "VT": sum(r["VT_L"] + r["VT_V"] for r in rows),
            "max_offset_xD": max(o["offset_xD"] for o in offsets) if offsets else float("inf"),
            "max_offset_xB": max(o["offset_xB"] for o in offsets) if offsets else float("inf")}


def tune_gmc(column: str, out_dir: Path, scheduler: Optional[str] = None, workers: Optional[int] = None,
             k1_grid: Sequence[float] = K1_GRID, k2t_grid: Sequence[float] = K2T_GRID,
             record_dir: Optional[Path] = None, echo: Callable[[str], None] = print,
             controller: str = "GMC_NN") -> dict:
    """controller: GMC_NN, or NN_MBC / GMC_ETA — their targets come from the same GMC reference law
    (S1 Eqs. 5.14/5.15; NN_MBC's on log-odds by default), so the same procedure tunes their K1, K2."""
    # 1. K2 = 0: raise K1 to oscillation, back off
    tables, res1 = _run_candidates(column, controller, {(k1, 0.0): gmc_tuning(column, k1, 0.0) for k1 in k1_grid},
                                   out_dir, scheduler, workers, f"GMC K1 ({column})")
    phase1 = [{"K1": k1, **_summary(tables, res1, (k1, 0.0))} for k1 in k1_grid]
    for row in phase1:               # without K2 an offset is expected: judge the moves, not the errors
        row["works"] = bool(row["complete"] and not row["pinned"])
    first_working = next((k for k, row in enumerate(phase1) if row["works"]), None)
    gentle_vt = phase1[first_working]["VT"] if first_working is not None else float("nan")
    for k, row in enumerate(phase1):
        row["oscillates"] = bool(first_working is not None and k > first_working
                                 and (not row["works"] or row["VT"] > OSCILLATION_VT * gentle_vt))
    if first_working is None:
        first_osc = len(phase1)
        K1 = phase1[-1]["K1"]
    else:
        first_osc = next((k for k, row in enumerate(phase1) if row["oscillates"]), len(phase1))
        K1 = phase1[first_osc - 1]["K1"]
    # 2. raise K2 until the offset is removed without oscillation
    tables, res2 = _run_candidates(column, controller, {(K1, k2t): gmc_tuning(column, K1, k2t) for k2t in k2t_grid},
                                   out_dir, scheduler, workers, f"GMC K2 ({column}, K1 = {K1:g})")
    phase2 = [{"K2T": k2t, **_summary(tables, res2, (K1, k2t))} for k2t in k2t_grid]
    tol = OFFSET_TOL[column]
    for row in phase2:
        row["oscillates"] = bool(not row["complete"] or row["pinned"] or row["windows_out_of_control"] > 0
                                 or row["VT"] > OSCILLATION_VT * gentle_vt)
        row["offset_removed"] = bool(row["max_offset_xD"] < tol and row["max_offset_xB"] < tol)
    good = [row for row in phase2 if row["offset_removed"] and not row["oscillates"]]
    found = bool(good) and first_working is not None
    chosen = good[0] if good else min(phase2, key=lambda r: (r["windows_out_of_control"], r["max_offset_xD"] + r["max_offset_xB"]))
    record = {"column": column, "controller": controller, "date": dt.date.today().isoformat(),
              "method": "S1 §5.2.1: K2 = 0, raise K1 from the first working K1 (run complete, no MV pinned) to "
                        f"oscillation (MV pinned or valve travel > {OSCILLATION_VT:g}x that of the first "
                        "working K1), back off one step; raise K2*T until the offset "
                        f"(mean |e| over each window's last hour) < {tol:g} mf without oscillation",
              "tests": [f"Table {t}" for t in tables], "T_h": list(T_AVERAGE[column]),
              "found": found, "K1_phase": phase1, "K2_phase": phase2,
              "best": {"K1": K1, "K2T": chosen["K2T"], **gmc_tuning(column, K1, chosen["K2T"])}}
    path = _record(record, record_dir or out_dir, f"{column}_{controller}.json")
    echo(f"{column} {controller}: K1 = {K1:g}, K2 = {chosen['K2T']:g}/T "
         f"({'offset removed without oscillation' if found else 'NO tuning removed the offset without oscillation'}"
         f"; first oscillating K1: {phase1[first_osc]['K1'] if first_osc < len(phase1) else 'none'}) -> {path}")
    return record
