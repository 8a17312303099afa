"""Benchmark of the data/training side (S1 Ch. II–III): data generation, LM training, inference.

Run from the repository root:   python bench/train.py        (options: --help; ~1 min)

Prints, measured side by side in this run (nothing asserted):
1. seconds to generate each data set with the steady-state design model (lab 81 + 100 points,
   high purity 375 + 250), on one process and on all cores, and the speed-up;
2. seconds to train each column's 4-5-2 net on its committed training set with the production
   settings (neurocosim.experiments.columns.inverse_nets.TRAINING: 30 restarts × ≤ 100 LM iterations), by
   our Marquardt and by scipy's MINPACK LM, best of --repeats; the goal ≤ 2 s per 375-point net;
3. µs per inference of the committed ONNX nets: onnxruntime against the numpy forward pass, one
   point per call and the whole test set per call.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Callable, List

REPO = Path(__file__).resolve().parents[1]
GOAL_S = 2.0          # per 375-point net (issue goal)


def best_of(fn: Callable[[], object], repeats: int) -> List[float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def per_call_us(fn: Callable[[], object], target_s: float = 0.2) -> float:
    n, elapsed = 1, 0.0
    while elapsed < target_s:
        n *= 2
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        elapsed = time.perf_counter() - t0
    return elapsed / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-data", action="store_true", help="skip the data-generation timing")
    args = ap.parse_args()

    import numpy as np

    from neurocosim.experiments.columns.inverse_nets import MODELS_DIR, TRAINING, training_kwargs
    from neurocosim.nn import OnnxPredictor, load_onnx, train_inverse_net
    from neurocosim.steady.column import STEADY_COLUMNS
    from neurocosim.steady.data import converged_xy, generate, read_csv
    from neurocosim.steady.designs import data_designs

    cores = os.cpu_count() or 1
    print(f"Training-side benchmark; {cores} CPUs, Python {sys.version.split()[0]}, best / median of {args.repeats}")

    if not args.skip_data:
        print("\n1. Data generation (steady-state design model, Newton + continuation), seconds")
        print(f"{'column':18} {'set':9} {'points':>6} {'1 process':>12} {f'{cores} processes':>14} {'speed-up':>9} {'ms/point':>9}")
        for name, col in STEADY_COLUMNS.items():
            for label, design in data_designs(col).items():
                generate(col, design[:2], workers=1)               # warm-up: CasADi functions built
                one = best_of(lambda: generate(col, design, workers=1), 1)[0]
                par = best_of(lambda: generate(col, design, workers=cores), 1)[0]
                print(f"{name:18} {label:9} {len(design):6d} {one:12.2f} {par:14.2f} {one / par:9.2f} "
                      f"{1e3 * par / len(design):9.2f}")

    print(f"\n2. Training one 4-5-2 net ({TRAINING['restarts']} restarts, <= {TRAINING['max_iterations']} "
          "LM iterations each), seconds")
    print(f"{'column':18} {'points':>6} {'method':10} {'best':>7} {'median':>7} {'goal':>6} {'verdict':>8} "
          f"{'train NRMSE':>12}")
    for name, col in STEADY_COLUMNS.items():
        X, Y = converged_xy(read_csv(MODELS_DIR / name / "train.csv"))
        kw = training_kwargs(col, MODELS_DIR / name)
        for method in ("marquardt", "scipy-lm"):
            opts = dict(kw, method=method)
            if method != "marquardt":
                opts.pop("weight_bound")                      # MINPACK has no bounds
            result = {}
            times = best_of(lambda: result.setdefault("r", train_inverse_net(X, Y, n_hidden=5, **opts)), args.repeats)
            goal = f"{GOAL_S:.1f}" if len(X) == 375 else "-"
            ok = ("met" if min(times) <= GOAL_S else "NOT met") if len(X) == 375 else "-"
            print(f"{name:18} {len(X):6d} {method:10} {min(times):7.2f} {statistics.median(times):7.2f} {goal:>6} "
                  f"{ok:>8} {result['r'].nrmse_train:12.4f}")

    print("\n3. Inference of the committed nets, µs per call")
    print(f"{'column':18} {'batch':>6} {'onnxruntime':>12} {'numpy':>8} {'ort/numpy':>10} {'max rel diff':>13}")
    for name in STEADY_COLUMNS:
        path = MODELS_DIR / name / "inverse.onnx"
        ort = OnnxPredictor(path)
        net, _ = load_onnx(path)
        Xt, _ = converged_xy(read_csv(MODELS_DIR / name / "test.csv"))
        for batch in (Xt[:1], Xt):
            a = per_call_us(lambda: ort.predict(batch))
            b = per_call_us(lambda: net.forward(batch))
            diff = float(np.max(np.abs(ort.predict(batch) - net.forward(batch)) / np.abs(net.forward(batch))))
            print(f"{name:18} {len(batch):6d} {a:12.1f} {b:8.1f} {a / b:10.2f} {diff:13.1e}")


if __name__ == "__main__":
    main()
