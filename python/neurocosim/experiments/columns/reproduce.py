"""`neurocosim reproduce`: the Chapter VI tests (Tables 6.1–6.4 × GMC_NN, PI_FF) as independent
jobs on dask.distributed (a local cluster by default, or an existing scheduler), the S1 §6.1
metrics per window beside Tables 6.5–6.7, figures in the layout of Figs. 6.1–6.10 and a verdict
per finding of docs/sources.md D10 (holds / does not hold, with the numbers). A run that fails keeps what it
recorded up to the failure; the report says which component failed where."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .closed_loop_ssp import (CONTROLLERS, TABLE_COLUMN, VARIANT_TESTS, all_tests, base_controller, closed_loop_system,
                              controller_text, fmus_of, system_name)
from .metrics import METRICS, run_metrics
from .published import WINDOWS, published_for

RECORD = ["instruments.y[1]", "instruments.y[2]", "controller.xD_op", "controller.xB_op", "controller.L",
          "controller.V", "column.xD", "column.xB"]
# mean |error| per window beyond which a run counts as out of control (not a result): a tenth of the
# setpoint range of the test
CONTROL_LIMIT = {"LabColumn": 0.01, "HighPurityColumn": 0.001}
TEST_NAMES = {"6.1": "lab, servo + regulatory (Table 6.1)", "6.2": "high purity, servo (Table 6.2)",
              "6.3": "high purity, feed-rate upsets (Table 6.3)", "6.4": "high purity, feed-composition upsets (Table 6.4)"}


def run_test(ssp_path: str, controller: str, out_dir: str) -> dict:
    """One closed-loop run (in a dask worker): results streamed to out_dir, metrics per window."""
    from ...master import SimulationError, simulate_ssp

    record = RECORD + (["controller.xD_ss", "controller.xB_ss"] if base_controller(controller) == "GMC_NN" else [])
    report: dict = {}
    started = time.perf_counter()
    try:
        result = simulate_ssp(ssp_path, step_size=60.0, output=record, out_dir=Path(out_dir), report=report)
    except SimulationError as exc:                   # keep what was recorded, say why it stopped
        result = exc.result
    return {"result": {n: np.asarray(result[n]) for n in result.dtype.names}, "report": report,
            "seconds": time.perf_counter() - started}


def _client(scheduler: Optional[str], workers: Optional[int]):
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def run_jobs(fn: Callable, jobs: Dict[object, tuple], desc: str, scheduler: Optional[str] = None,
             workers: Optional[int] = None) -> Dict[object, object]:
    """fn(*args) for every {key: args} as independent dask jobs (a local cluster unless a scheduler
    address is given), with a progress bar; {key: result}. Used by reproduce, tune and sweep."""
    from distributed import as_completed
    from tqdm import tqdm

    client, cluster = _client(scheduler, workers)
    try:
        futures = {client.submit(fn, *args, pure=False): key for key, args in jobs.items()}
        return {futures[fut]: fut.result()
                for fut in tqdm(as_completed(futures), total=len(futures), desc=desc, unit="run")}
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_all(out_dir: Path, tests: Sequence[Tuple[str, str]], scheduler: Optional[str] = None,
            workers: Optional[int] = None, echo: Callable[[str], None] = print) -> Dict[Tuple[str, str], dict]:
    """Pack each test's SSP with the built FMUs into out_dir/ssp and run them all on dask."""
    from ...ssp import save_ssp

    jobs = {}
    for table, controller in tests:
        name = system_name(table, controller)
        path = save_ssp(closed_loop_system(table, controller), out_dir / "ssp" / f"{name}.ssp",
                        resources=fmus_of(table, controller))
        jobs[(table, controller)] = (str(path), controller, str(out_dir / "runs" / name))
    return run_jobs(run_test, jobs, "closed-loop tests", scheduler, workers)


def completed_windows(column: str, result: np.ndarray) -> List[Tuple[float, float]]:
    """The column's accumulation windows that a (possibly stopped) run covers entirely."""
    return [w for w in WINDOWS[column] if len(result["time"]) and w[1] * 3600.0 <= result["time"][-1] + 1e-6]


def metrics_of(runs: Dict[Tuple[str, str], dict]) -> Dict[Tuple[str, str], List[dict]]:
    out = {}
    for (table, controller), run in runs.items():
        r = run["result"]
        out[(table, controller)] = run_metrics(r, completed_windows(TABLE_COLUMN[table], r),
                                               CONTROL_LIMIT[TABLE_COLUMN[table]])
    return out


def _table(table: str, controller: str, ours: List[dict]) -> List[str]:
    base, published = published_for(table, base_controller(controller))
    against = "" if base == controller else f" (published: {base}, no table for this controller)"
    lines = [f"#### Table {table} — {controller_text(controller)} ({TEST_NAMES[table]}): ours / published{against} "
             f"(per-sample sums, 1-min samples)", "", "| t_end (h) | " + " | ".join(METRICS) + " |",
             "|---" * (len(METRICS) + 1) + "|"]
    for row in ours:
        pub = published.get(int(row["t_end"]), {})
        cells = [f"{row[m]:.3g} / {pub[m]:.3g}" if m in pub else f"{row[m]:.3g} / –" for m in METRICS]
        flag = "" if row["in_control"] else " (out of control)"
        lines.append(f"| {row['t_end']:g}{flag} | " + " | ".join(cells) + " |")
    lines += ["", "Normalised (÷ window length in h, the source's stated form): " + "; ".join(
        f"{row['t_end']:g} h: ISE(xD) {row['ISE_xD_per_h']:.3g}, ISE(xB) {row['ISE_xB_per_h']:.3g}" for row in ours), ""]
    return lines


def _value(metrics: Dict[Tuple[str, str], List[dict]], table: str, controller: str, t_end: float, key: str) -> float:
    for row in metrics.get((table, controller), []):
        if abs(row["t_end"] - t_end) < 1e-9:
            return row[key]
    return float("nan")


def _out_of_control(metrics, cases: Sequence[Tuple[str, float]], controllers: Sequence[str]) -> str:
    """'' when the controllers are in control in every (table, t_end) window, else which not."""
    bad = [f"{c} in Table {t} window ending {te:g} h" for t, te in cases for c in controllers
           if not _value(metrics, t, c, te, "in_control")]
    return "; out of control: " + ", ".join(bad) if bad else ""


def verdicts(metrics: Dict[Tuple[str, str], List[dict]], nn: str = "GMC_NN") -> List[Tuple[str, bool, str]]:
    """Findings 1–6 (docs/sources.md D10) evaluated on our runs: (finding, holds, numbers), with `nn` (GMC_NN or
    a variant of it) as the NN controller. A finding holds only where both controllers kept
    control in the windows it compares."""
    raw = _raw_verdicts(metrics, nn)
    cases = {1: [("6.1", t) for t in (15, 20, 25, 30)], 2: [("6.1", 40)],
             3: [("6.1", t) for t in (35, 40, 45, 50, 55, 60)],
             4: [("6.2", t) for t in (15, 25, 35, 45, 55)],
             5: [("6.3", 35), ("6.4", 35)], 6: [(t, te) for t in ("6.2", "6.3", "6.4") for te in (25, 35, 45, 55)]}
    out = []
    for k, (text, holds, numbers) in enumerate(raw, start=1):
        bad = _out_of_control(metrics, cases[k], (nn, "PI_FF"))
        out.append((text, holds and not bad, numbers + bad))
    return out


def _raw_verdicts(metrics: Dict[Tuple[str, str], List[dict]], nn_controller: str) -> List[Tuple[str, bool, str]]:
    v = lambda t, c, te, k: _value(metrics, t, nn_controller if c == "GMC_NN" else c, te, k)          # noqa: E731
    out = []
    nn = [v("6.1", "GMC_NN", t, "ISE_xD") for t in (15, 20, 25, 30)]
    pi = [v("6.1", "PI_FF", t, "ISE_xD") for t in (15, 20, 25, 30)]
    out.append(("1. lab servo (windows 15–30 h): NN lower ISE(xD) in every window",
                all(a < b for a, b in zip(nn, pi)),
                ", ".join(f"{t} h NN {a:.3g} vs PI {b:.3g}" for t, a, b in zip((15, 20, 25, 30), nn, pi))))
    a, b = v("6.1", "GMC_NN", 40, "ISE_xB"), v("6.1", "PI_FF", 40, "ISE_xB")
    c, d = v("6.1", "GMC_NN", 40, "ISE_xD"), v("6.1", "PI_FF", 40, "ISE_xD")
    out.append(("2. lab regulatory, F upsets (40-h window): NN better in ISE(xB) and ISE(xD)", a < b and c < d,
                f"ISE(xB) NN {a:.3g} vs PI {b:.3g}; ISE(xD) NN {c:.3g} vs PI {d:.3g}"))
    vt_nn = sum(v("6.1", "GMC_NN", t, "VT_L") + v("6.1", "GMC_NN", t, "VT_V") for t in (35, 40, 45, 50, 55, 60))
    vt_pi = sum(v("6.1", "PI_FF", t, "VT_L") + v("6.1", "PI_FF", t, "VT_V") for t in (35, 40, 45, 50, 55, 60))
    out.append(("3. lab MV effort: NN larger valve travel in the upset windows (30–60 h)", vt_nn > vt_pi,
                f"VT(L)+VT(V) NN {vt_nn:.3g} vs PI {vt_pi:.3g} lbmol/h"))
    servo = [(t, v("6.2", "PI_FF", t, "ISE_xD"), v("6.2", "GMC_NN", t, "ISE_xD")) for t in (15, 25, 35, 45, 55)]
    out.append(("4. high-purity servo: PI comparable, in places better (ISE(xD) PI ≤ NN in some window)",
                any(p <= n for _, p, n in servo), ", ".join(f"{t} h PI {p:.3g} vs NN {n:.3g}" for t, p, n in servo)))
    reg = []
    for table in ("6.3", "6.4"):
        for key in ("ISE_xB", "ISE_xD"):
            reg.append((table, key, v(table, "PI_FF", 35, key) / v(table, "GMC_NN", 35, key)))
    out.append(("5. high-purity regulatory (25–35 h): NN much better, PI/NN ISE ≥ 10 (published 10–40×)",
                all(r >= 10 for _, _, r in reg), ", ".join(f"Table {t} {k} PI/NN {r:.3g}" for t, k, r in reg)))
    ratios = []
    for table in ("6.2", "6.3", "6.4"):
        for key, floor in (("VT_V", 5.0), ("VT_L", 3.0)):
            pis = [v(table, "PI_FF", t, key) for t in (25, 35, 45, 55)]
            nns = [v(table, "GMC_NN", t, key) for t in (25, 35, 45, 55)]
            ratios.append((table, key, floor, float(np.nanmean(pis) / max(np.nanmean(nns), 1e-300))))
    out.append(("6. high-purity valve travel: PI VT(V) ≈ 5–10× and VT(L) ≈ 3× the NN's",
                all(r >= f for _, _, f, r in ratios), ", ".join(f"Table {t} {k} PI/NN {r:.3g}" for t, k, _, r in ratios)))
    return out


def series_verdicts(runs: Dict[Tuple[str, str], dict], metrics: Dict[Tuple[str, str], List[dict]]
                    ) -> List[Tuple[str, bool, str]]:
    """Findings 7 and 8 (docs/sources.md D10) from the lab runs' time series (those that were run)."""
    from ...nn import load_onnx
    from .inverse_nets import MODELS_DIR
    from .series_findings import finding_7, finding_8

    out = []
    plain, comp = ("6.1", "GMC_NN"), ("6.1", "GMC_NN_compensated")
    if plain in runs and comp in runs:
        out.append(finding_7(runs[plain]["result"], runs[comp]["result"], metrics[plain], metrics[comp]))
    if plain in runs:
        r = runs[plain]["result"]
        ranges = load_onnx(MODELS_DIR / "LabColumn" / "inverse.onnx")[0].output_ranges
        others = {f"Table {t}": runs[(t, "GMC_NN")]["result"] for t in ("6.2", "6.3", "6.4") if (t, "GMC_NN") in runs}
        out.append(finding_8(r, metrics[plain], ranges, completed_windows("LabColumn", r), others))
    return out


PANELS = (("instruments.y[1]", "xD measured (mf)"), ("instruments.y[2]", "xB measured (mf)"),
          ("controller.L", "L (lbmol/h)"), ("controller.V", "V (lbmol/h)"))
PLOTTED = (*CONTROLLERS, "GMC_NN_ratio", "NN_MBC")   # the controllers in the Figs. 6.1-6.10 layout
# the controllers beyond the source that findings 1-6 are judged again with, and what they are
BEYOND = {"GMC_NN_ratio": "the net at the nominal feed, its moves scaled by F_f/F_ref — ratio feedforward, "
                          "exact for the plant (docs/training/mismatch.md, last section).",
          "NN_MBC": "S1 §8.4.2's constrained model-based control (proposed there, not tested): a forward net "
                    "(F, z, L/F, V/F) → (x_D, x_B), bias feedback, the GMC reference law and a bounded solve of "
                    "Eq. 8.1 over L, V each interval (docs/nn-mbc.md).",
          "GMC_ETA": "S1 §8.4.8's efficiency-adaptive GMC (proposed there, not tested): one net estimates the tray "
                     "efficiency on line, an efficiency-aware inverse net gives L, V at the GMC targets and that "
                     "estimate (docs/gmc-eta.md)."}


def _data_limits(ax, after: float) -> None:
    """y range of the plotted lines from `after` h on: the analyzer's output is 0 until its dead
    time has passed, which would squeeze a 0.999-mf trace into a flat line at the top."""
    ys = np.concatenate([np.empty(0)] + [line.get_ydata()[line.get_xdata() >= after] for line in ax.get_lines()])
    if ys.size:
        lo, hi = float(np.min(ys)), float(np.max(ys))
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1e-12) * 1e-3
        ax.set_ylim(lo - pad, hi + pad)


def _panels(series: Sequence[Tuple[str, np.ndarray]], title: str, path: Path, setpoints: bool = True,
            limits_after: Optional[float] = None, xlim: Optional[Tuple[float, float]] = None) -> Path:
    """xD, xB (measured), L, V over time (h) of each (label, result), in the Figs. 6.1-6.10 layout;
    the first run's setpoints dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(PANELS), 1, figsize=(10, 11), sharex=True)
    for label, r in series:
        for ax, (key, _) in zip(axes, PANELS):
            ax.plot(r["time"] / 3600.0, r[key], lw=0.7, label=label)
    if setpoints:
        r = series[0][1]
        for ax, key in zip(axes, ("controller.xD_op", "controller.xB_op")):
            ax.plot(r["time"] / 3600.0, r[key], "k--", lw=0.8, label="setpoint")
    for ax, (_, ylabel) in zip(axes, PANELS):
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7, loc="best")
        if limits_after is not None:
            _data_limits(ax, limits_after)
    if xlim is not None:
        axes[-1].set_xlim(*xlim)
    axes[-1].set_xlabel("time (h)")
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def compensation_figure(runs: Dict[Tuple[str, str], dict], out_dir: Path) -> List[Path]:
    """Fig. 6.3 layout: the lab GMC with and without dynamic compensation over the upsets."""
    pair = [(controller_text(c), runs[("6.1", c)]["result"]) for c in ("GMC_NN", "GMC_NN_compensated")
            if ("6.1", c) in runs]
    if len(pair) < 2:
        return []
    return [_panels(pair, "Table 6.1 upsets: GMC without and with dynamic compensation of F, z (Fig. 6.3)",
                    out_dir / "fig_6_3_compensation.png", setpoints=False, xlim=(28.0, 60.0))]


def figures(runs: Dict[Tuple[str, str], dict], out_dir: Path) -> List[Path]:
    """One figure per table with every controller in PLOTTED that ran it."""
    paths = []
    for table in sorted({t for t, _ in runs}):
        series = [(c, runs[(table, c)]["result"]) for c in PLOTTED if (table, c) in runs]
        if series:
            paths.append(_panels(series, f"Table {table}: {TEST_NAMES[table]}",
                                 out_dir / f"table_{table.replace('.', '_')}.png", limits_after=1.0))
    return paths


def reproduce(out_dir: Path, scheduler: Optional[str] = None, workers: Optional[int] = None,
              tests: Optional[Sequence[Tuple[str, str]]] = None, echo: Callable[[str], None] = print) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    tests = list(tests or all_tests() + list(VARIANT_TESTS))
    started = time.perf_counter()
    runs = run_all(out_dir, tests, scheduler, workers, echo)
    metrics = metrics_of(runs)
    lines = ["# Chapter VI tests reproduced (generated by `neurocosim reproduce`)", "",
             "Metrics (S1 §6.1; docs/sources.md D10): sums over the 1-min controller samples of each window; e = setpoint in "
             "effect − measured composition. Each cell: ours / published.", ""]
    for table, controller in tests:
        status = runs[(table, controller)]["report"].get("status")
        if status != "ok":
            rep = runs[(table, controller)]["report"]
            lines.append(f"**{system_name(table, controller)} stopped early**: {rep.get('failed_component')} "
                         f"{rep.get('function')} at t = {rep.get('time')} s")
        lines += _table(table, controller, metrics[(table, controller)])
    lines += ["## Findings (S1 Ch. VI; docs/sources.md D10)", ""]
    found = (verdicts(metrics) if set(all_tests()) <= set(runs) else []) + series_verdicts(runs, metrics)
    # findings 1-6 again with a controller beyond the source's in place of GMC_NN, where all its tables ran
    beyond = {c: verdicts(metrics, c) for c in BEYOND
              if {(t, c) for t in TABLE_COLUMN} | {(t, "PI_FF") for t in TABLE_COLUMN} <= set(runs)}
    bullet = lambda v: f"* **{v[0]}: {'holds' if v[1] else 'does not hold'}** — {v[2]}"     # noqa: E731
    lines += [bullet(v) for v in found]
    for controller, group in beyond.items():
        lines += ["", f"### Beyond the source: findings 1–6 with {controller} in place of GMC_NN", "",
                  f"{controller_text(controller)}: {BEYOND[controller]}", ""]
        lines += [bullet(v) for v in group]
    lines += ["", *[f"![{p.stem}]({p.name})" for p in figures(runs, out_dir) + compensation_figure(runs, out_dir)], ""]
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    (out_dir / "metrics.json").write_text(json.dumps(          # in the order of the tests, not of completion
        {system_name(*k): metrics[k] for k in tests}, indent=1) + "\n")
    for prefix, group in (("", found), *((f"with {c}, ", g) for c, g in beyond.items())):
        for text, holds, numbers in group:
            echo(f"{prefix}{'HOLDS' if holds else 'does not hold'}: {text} — {numbers}")
    echo(f"report: {out_dir / 'report.md'} ({time.perf_counter() - started:.1f} s)")
    return {"runs": runs, "metrics": metrics, "verdicts": found, "ratio_verdicts": beyond.get("GMC_NN_ratio", []),
            "mbc_verdicts": beyond.get("NN_MBC", [])}
