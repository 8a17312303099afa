"""Do two builds of the plant FMUs compute the same trajectories? (issue 16: the new build chain
must change code size, not results.)

Run from the repository root:   python bench/compare.py --ref DIR     (options: --help)

For every plant FMU (LabColumn, HighPurityColumn, InductionMotorDrive, Chemostat) found in both
--dist and --ref (their fmi2/ and fmi3/), fmpy.simulate_fmu runs the same input table in both:
all inputs at their start values, the first input x 1.05 from t = 0, the last one x 0.97 from
a third of the run, the first x 0.98 from two thirds, with output (= communication) step --step
over --hours; once with the defaults and, where the --ref FMU has the parameter, with
integrator = 1 and 2 and (columns) from x_start (initSteady = false) with Euler and RK4. Compared: every Real
output and continuous local; printed: whether the two agree bit for bit and the largest
difference, absolute and relative to the largest |value| of the variable in --ref.
Nothing is asserted: this only prints.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
from fmpy import read_model_description, simulate_fmu

from plants import fmt_table          # bench/plants.py, the same folder

REPO = Path(__file__).resolve().parents[1]
# plant -> (stop time s, communication step s)
PLANTS = {"LabColumn": (5 * 3600.0, 60.0), "HighPurityColumn": (5 * 3600.0, 60.0),
          "InductionMotorDrive": (2.0, 0.025), "Chemostat": (3000.0, 6.0)}


def input_table(md, stop: float) -> np.ndarray:
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    names = ["time"] + [v.name for v in inputs]
    nominal = [float(v.start) for v in inputs]
    factors = [(0.0, {0: 1.05}), (stop / 3, {0: 1.05, len(inputs) - 1: 0.97}), (2 * stop / 3, {0: 0.98})]
    rows = [(-1.0, *nominal), (0.0, *nominal)]     # the row before t = 0 keeps t = 0 inside the table
    for t, f in factors:
        rows.append((t, *[u * f.get(k, 1.0) for k, u in enumerate(nominal)]))
    rows.append((stop, *rows[-1][1:]))
    return np.array(rows, dtype=[(n, np.float64) for n in names])


def compare(new: Path, ref: Path, stop: float, step: float) -> List[List[str]]:
    md, md_ref = read_model_description(str(new)), read_model_description(str(ref))
    ref_names = {v.name for v in md_ref.modelVariables}
    names = [v.name for v in md.modelVariables if v.name in ref_names and v.type in ("Real", "Float64")
             and (v.causality == "output" or (v.causality == "local" and v.variability == "continuous"))]
    cases: List[Dict[str, object]] = [{}]
    if "integrator" in ref_names:
        cases += [{"integrator": 1}, {"integrator": 2}]
    if "initSteady" in ref_names:
        cases.append({"initSteady": False})
        if "integrator" in ref_names:
            cases.append({"initSteady": False, "integrator": 2})
    rows = []
    table = input_table(md, stop)
    for values in cases:
        a, b = (simulate_fmu(str(p), stop_time=stop, output_interval=step, input=table, start_values=values,
                             output=names) for p in (new, ref))
        worst_rel, worst_abs, which = 0.0, 0.0, "-"
        for n in names:
            d = float(np.max(np.abs(a[n] - b[n])))
            rel = d / (float(np.max(np.abs(b[n]))) or 1.0)
            if rel > worst_rel:
                worst_rel, which = rel, n
            worst_abs = max(worst_abs, d)
        same = all(np.array_equal(a[n], b[n]) for n in names)
        label = ", ".join(f"{k} = {v}" for k, v in values.items()) or "defaults"
        rows.append([new.stem, md.fmiVersion[0], label, str(len(names)), str(len(a)), "yes" if same else "no",
                     f"{worst_rel:.1e}", which, f"{worst_abs:.1e}"])
    return rows


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", type=Path, required=True, help="folder with fmi2/ and fmi3/ of the other build")
    ap.add_argument("--dist", type=Path, default=REPO / "fmus" / "dist", help="this build (default: fmus/dist)")
    ap.add_argument("--only", action="append", choices=list(PLANTS), help="plant(s) to compare")
    opt = ap.parse_args(argv)
    rows = []
    for name in opt.only or list(PLANTS):
        stop, step = PLANTS[name]
        for v in (2, 3):
            new, ref = opt.dist / f"fmi{v}" / f"{name}.fmu", opt.ref / f"fmi{v}" / f"{name}.fmu"
            if new.is_file() and ref.is_file():
                rows += compare(new, ref, stop, step)
            else:
                print(f"skipped (not in both): {name} FMI {v}")
    print(f"{opt.dist} against {opt.ref}: the same input table in both (fmpy.simulate_fmu)")
    print(fmt_table(["FMU", "FMI", "case", "variables", "points", "bitwise", "max |d|/max|ref|", "where",
                     "max |d|"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
