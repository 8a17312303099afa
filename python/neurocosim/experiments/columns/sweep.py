"""`neurocosim sweep`: one Chapter VI test with many disturbance/noise seeds on the same dask path
as `reproduce` and `tune` — every S1 §6.1 metric per window as mean ± standard deviation over the
seeds whose run kept control in that window (as in `reproduce`, a window out of control is no
result; the count says how many kept it), beside the published value."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Dict, List, Optional

import numpy as np

from .closed_loop_ssp import SEEDS, TABLE_COLUMN, base_controller
from .metrics import METRICS
from .published import PERFORMANCE
from .tuning import _run_candidates


def seed_overrides(table: str, k: int) -> Dict[str, float]:
    """Seeds of run k (k = 0: the SSP's own); disturbances and instruments as in the SSPs."""
    seed = SEEDS[table] + 17 * k
    return {"disturbances.seed": seed, "instruments.seed": seed + 1}


def sweep(table: str, controller: str, n_seeds: int, out_dir: Path, scheduler: Optional[str] = None,
          workers: Optional[int] = None, echo: Callable[[str], None] = print) -> Dict[str, list]:
    column = TABLE_COLUMN[table]
    _, results = _run_candidates(column, controller, {(k,): seed_overrides(table, k) for k in range(n_seeds)},
                                 out_dir, scheduler, workers, f"Table {table} x {n_seeds} seeds ({controller})",
                                 tables=[table])
    runs = [results[((k,), table)] for k in range(n_seeds)]
    published = {row[0]: dict(zip(METRICS, row[1:])) for row in PERFORMANCE[(table, base_controller(controller))]}
    rows: List[dict] = []
    for w, first in enumerate(runs[0]["metrics"]):
        reached = [r["metrics"][w] for r in runs if len(r["metrics"]) > w]
        kept = [m for m in reached if m["in_control"]]
        values = {m: np.array([k[m] for k in kept]) for m in METRICS}
        rows.append({"t_end": first["t_end"], "in_control": len(kept), "runs": len(reached),
                     **{m: {"mean": float(v.mean()) if len(v) else float("nan"),
                            "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                            "published": published.get(int(first["t_end"]), {}).get(m)} for m, v in values.items()}})
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"sweep_{table.replace('.', '_')}_{controller}.json"
    path.write_text(json.dumps({"test": f"Table {table}", "controller": controller, "seeds": n_seeds,
                                "windows": rows}, indent=1) + "\n")
    echo(f"Table {table}, {controller}, {n_seeds} seeds: mean ± std (published)")
    echo("t_end  in control  " + "  ".join(f"{m:>26}" for m in METRICS))
    for row in rows:
        cells = [f"{row[m]['mean']:.3g} ± {row[m]['std']:.2g} ({row[m]['published']:.3g})"
                 if row[m]["published"] is not None else f"{row[m]['mean']:.3g} ± {row[m]['std']:.2g}" for m in METRICS]
        echo(f"{row['t_end']:5g}  {row['in_control']:>4}/{row['runs']:<5}  " + "  ".join(f"{c:>26}" for c in cells))
    echo(f"-> {path}")
    return {"windows": rows}
