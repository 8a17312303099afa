"""Training and test data sets from the steady-state design model: generated in parallel on the
available cores (each worker walks a contiguous run of points, continuing from its predecessor),
saved as CSV with units in the header; failed points are kept as rows with converged = 0."""
from __future__ import annotations

import csv
import hashlib
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .column import DesignPoint, SteadyColumn, solve_design

COLUMNS_UNITS: List[Tuple[str, str]] = [
    ("F", "lbmol/h"), ("z", "mol/mol"), ("xD", "mol/mol"), ("xB", "mol/mol"),
    ("L", "lbmol/h"), ("V", "lbmol/h"), ("D", "lbmol/h"), ("B", "lbmol/h"),
    ("QR", "BTU/h"), ("QC", "BTU/h"), ("TB", "degF"), ("TD", "degF"),
    ("converged", "1"), ("newton_iterations", "1"), ("continuation_steps", "1"), ("message", "")]
HEADER = [f"{n} [{u}]" if u else n for n, u in COLUMNS_UNITS]
# Points per continuation run. Fixed (not derived from the core count), so that the path, and with
# it every last digit of the data, is the same on every machine.
RUN_LENGTH = 25


def _solve_run(col: SteadyColumn, points: Sequence[Sequence[float]]) -> List[dict]:
    """One worker: the points in order, each from its predecessor's solution; a failure is
    retried from the nominal point before it is reported. The column travels whole (a frozen
    dataclass), so variants of the committed columns run too."""
    out: List[dict] = []
    previous: Optional[DesignPoint] = None
    for spec in points:
        sol = solve_design(col, spec, start=previous)
        if not sol.converged and previous is not None:
            sol = solve_design(col, spec)
        if sol.converged:
            previous = sol
        row = asdict(sol)
        row.pop("unknowns")
        row.pop("residual")
        out.append(row)
    return out


def generate(col: SteadyColumn, design: np.ndarray, workers: Optional[int] = None,
             progress: Callable[[int], None] = lambda n: None) -> List[dict]:
    """Solve every design point (rows F, z, xD, xB); rows in the design's order. The design is
    cut into runs of RUN_LENGTH consecutive points, each starting afresh (initial guess, else
    continuation from the nominal point), and
    the runs are spread over `workers` processes (default: all cores)."""
    runs = [design[k:k + RUN_LENGTH].tolist() for k in range(0, len(design), RUN_LENGTH)]
    workers = max(1, min(workers or os.cpu_count() or 1, len(runs)))
    if workers == 1:
        results = []
        for run in runs:
            results.append(_solve_run(col, run))
            progress(len(run))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(_solve_run, col, run) for run in runs]
            results = []
            for fut in futures:
                results.append(fut.result())
                progress(len(results[-1]))
    return [row for run in results for row in run]


def write_csv(rows: Sequence[dict], path: Path, columns: Sequence[Tuple[str, str]] = COLUMNS_UNITS) -> Path:
    """rows as CSV with (name, unit) `columns` (default the design data's; the efficiency-adaptive
    nets' data add the efficiency, experiments/columns/eta_nets.py)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([f"{n} [{u}]" if u else n for n, u in columns])
        for r in rows:
            w.writerow([repr(float(r[n])) if isinstance(r[n], float) else int(r[n]) if isinstance(r[n], bool)
                        else r[n] for n, _ in columns])
    return path


def read_csv(path: Path, columns: Sequence[Tuple[str, str]] = COLUMNS_UNITS) -> Dict[str, np.ndarray]:
    """Columns by bare name (units stripped from the header); 'message' as strings."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        names = [h.split(" [")[0] for h in header]
        if names != [n for n, _ in columns]:
            raise ValueError(f"{path}: unexpected header {header}")
        rows = list(reader)
    data: Dict[str, np.ndarray] = {}
    for k, name in enumerate(names):
        col = [r[k] for r in rows]
        data[name] = np.array(col, dtype=object if name == "message" else float)
    return data


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def converged_xy(data: Dict[str, np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
    """Inputs (F, z, xD, xB) and targets (L, V) of the converged rows."""
    ok = data["converged"] == 1
    X = np.column_stack([data[n][ok] for n in ("F", "z", "xD", "xB")])
    Y = np.column_stack([data[n][ok] for n in ("L", "V")])
    return X, Y
