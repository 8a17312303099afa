"""Could an exponential integrator make the closed loop cheap? One step per communication step,
measured against the reference of bench/plants.py.

Issue 16's goal for the closed loop (a stiff method at Euler's accuracy >= 10x cheaper than Euler
on the high-purity column) leaves about 6 right-hand sides per 60-s communication step (Euler
spends 61). The Rosenbrock methods need ~6-s steps there (bench/README.md). An exponential
integrator is exact for the linear response to a piecewise-constant input, so the 20-60 s modes
that every input change excites would cost nothing - if the response over one communication step
is linear enough. This measures that, with the φ-functions evaluated exactly (scipy's expm of the
augmented matrix, Al-Mohy & Higham 2011), so what is printed is the best any implementation of
these methods could do at one step per communication step:

* exponential Rosenbrock-Euler, x+ = x + h φ1(hJ) f(x) (order 2, J the Jacobian at x);
* the same plus the φ2 correction of the nonlinear remainder g(y) = f(y) - J y between the step's
  ends, x+ = U + h φ2(hJ) (g(U) - g(x)) with U the Euler-type step (order 2, a second right-hand side);
* both with the Jacobian kept for K communication steps (what would make them cheap enough).

    python bench/exponential.py                       # high-purity closed loop (Table 6.3), ~1 min
    python bench/exponential.py --column LabColumn --keep 1 5 20 --steps

The trajectories are the ones of bench/plants.py part 2: the closed-loop inputs (PI_FF in the
Chapter VI test) and, with --steps, the eight step tests, replayed into the FMU for the reference
(RK4 at dtInternal/4) and Euler; the exponential steps run in Python on the CasADi model the FMU
is generated from (neurocosim.plants.column), from the same steady state. Prints the max |x - x_ref|
of xD and xB over the communication points, Euler's beside it, and their 50/90/99 % quantiles
(where the errors sit: a few large input changes, or every step). Nothing is asserted.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np
from scipy.linalg import expm

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plants as bench_plants  # noqa: E402  (bench/plants.py: FMU loading, replay, trajectories)

SECONDS_PER_HOUR = 3600.0


def phi_combination(A: np.ndarray, ws: List[np.ndarray]) -> np.ndarray:
    """Σ_k φ_k(A) ws[k-1] from the exponential of the augmented matrix [[A, W], [0, S]] (S the
    shift), whose last column holds φ_1(A) w_1 + φ_2(A) w_2 + ... (Al-Mohy & Higham 2011, Thm 2.1)."""
    n, q = A.shape[0], len(ws)
    M = np.zeros((n + q, n + q))
    M[:n, :n] = A
    for k, w in enumerate(ws):
        M[:n, n + q - 1 - k] = w
    for j in range(q - 1):
        M[n + j, n + j + 1] = 1.0
    return expm(M)[:n, -1]


class ColumnModel:
    """The column's right-hand side and Jacobian (per hour) at the FMU's default parameters."""

    def __init__(self, name: str):
        from neurocosim.plants.column import COLUMNS, INPUT_NAMES, casadi_functions

        self.col = COLUMNS[name]
        self.inputs = INPUT_NAMES
        self.fs = casadi_functions(self.col)
        self.p = list(self.col.parameters.values())

    def f(self, x: np.ndarray, u: List[float]) -> np.ndarray:
        return np.array(self.fs["ode"](x, u, self.p)).ravel()

    def jac(self, x: np.ndarray, u: List[float]) -> np.ndarray:
        return np.array(self.fs["jacobian"](x, u, self.p))

    def steady(self, u: np.ndarray) -> np.ndarray:
        from neurocosim.plants.steady import solve_steady_state

        return solve_steady_state(self.col, dict(zip(self.inputs, (float(v) for v in u))))

    def products(self, x: np.ndarray) -> Tuple[float, float]:
        return float(x[self.col.N]), float(x[0])


def exponential_run(model: ColumnModel, U: np.ndarray, corrected: bool, keep: int, comm: float) -> np.ndarray:
    """xD, xB at every communication point (row k: before the step with U[k], as bench/replay.c
    records them), one exponential step per communication step, the Jacobian renewed every `keep`."""
    h = comm / SECONDS_PER_HOUR
    x = model.steady(U[0])
    out = np.zeros((len(U), 2))
    J: Optional[np.ndarray] = None
    for k, row in enumerate(U):
        u = [float(v) for v in row]
        out[k] = model.products(x)
        if J is None or k % keep == 0:
            J = model.jac(x, u)
        f0 = model.f(x, u)
        step = x + h * phi_combination(h * J, [f0])
        if corrected:
            remainder = model.f(step, u) - f0 - J @ (step - x)
            step = step + h * phi_combination(h * J, [np.zeros_like(x), remainder])
        x = step
    return out


def fmu_runs(column: str, dist: Path, tmp: Path, with_steps: bool) -> Dict[str, Dict[str, np.ndarray]]:
    """Per trajectory: its inputs, the reference and Euler, from the FMU (bench/plants.py replay)."""
    fmu = bench_plants.load_fmu(dist / "fmi2" / f"{column}.fmu", 2, tmp)
    exe = bench_plants.compile_replay(tmp)
    dt = fmu.dt_default
    trajectories = {"closed loop": bench_plants.closed_loop_inputs(column, dist, tmp)}
    if with_steps:
        trajectories.update({f"step {k}": u for k, u in bench_plants.step_test_inputs(fmu).items()})
    runs = {}
    for name, U in trajectories.items():
        ref = bench_plants.replay(exe, fmu, bench_plants.Method("ref", {"integrator": 2, "dtInternal": dt / 4}),
                                  U, tmp)[0]
        euler = bench_plants.replay(exe, fmu, bench_plants.Method("Euler", {"integrator": 1}), U, tmp)[0]
        runs[name] = {"U": U, "ref": ref, "euler": euler}
    return runs


def quantiles(err: np.ndarray) -> str:
    q = np.quantile(err, [0.5, 0.9, 0.99])
    return "/".join(f"{v:.1e}" for v in q)


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--column", default="HighPurityColumn", choices=bench_plants.COLUMNS)
    ap.add_argument("--keep", type=int, nargs="+", default=[1, 10],
                    help="communication steps a Jacobian is kept for (1: a new one every step)")
    ap.add_argument("--steps", action="store_true", help="the eight open-loop step tests too")
    ap.add_argument("--dist", type=Path, default=bench_plants.REPO / "fmus" / "dist")
    opt = ap.parse_args(argv)
    model = ColumnModel(opt.column)
    with tempfile.TemporaryDirectory() as tmp:
        runs = fmu_runs(opt.column, opt.dist, Path(tmp), opt.steps)
    methods: List[Tuple[str, Callable[[np.ndarray], np.ndarray]]] = []
    for keep in opt.keep:
        for corrected in (False, True):
            label = f"{'exp. Euler + phi2' if corrected else 'exp. Rosenbrock-Euler'}, J kept {keep}"
            methods.append((label, lambda U, c=corrected, k=keep: exponential_run(model, U, c, k, bench_plants.COMM)))
    print(f"{opt.column}: one exponential step per {bench_plants.COMM:g}-s communication step against RK4 at "
          f"dtInternal/4 (max |dx| over the communication points; quantiles 50/90/99 % of |dxB|)")
    print(f"{'trajectory':14s} {'method':36s} {'max|dxD|':>9s} {'max|dxB|':>9s}  {'|dxB| quantiles':24s} "
          f"{'Euler max|dxD|':>14s} {'max|dxB|':>9s}  {'Euler |dxB| quantiles':24s} within Euler")
    for name, run in runs.items():
        e_euler = np.abs(run["euler"] - run["ref"])
        for label, method in methods:
            e = np.abs(method(run["U"]) - run["ref"])
            within = bool(np.all(e.max(axis=0) <= e_euler.max(axis=0)))
            print(f"{name:14s} {label:36s} {e[:, 0].max():9.2e} {e[:, 1].max():9.2e}  {quantiles(e[:, 1]):24s} "
                  f"{e_euler[:, 0].max():14.2e} {e_euler[:, 1].max():9.2e}  {quantiles(e_euler[:, 1]):24s} "
                  f"{'yes' if within else 'no'}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
