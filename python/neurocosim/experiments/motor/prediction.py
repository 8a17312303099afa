"""How well the forward net predicts the drive inside a closed-loop run: the error of its m-step
prediction from the recorded speeds and commands, the one-step error removed as the predictive mode's
bias does (NARX_Inverse's predictive mode, fmus/controller/narx_inverse.c). It measures what the
predictive controller cannot know: docs/motor/control.md."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from .identification import MODEL_DIR


def prediction_errors(run: np.ndarray, steps: int, start: float = 0.0,
                      forward: Path = MODEL_DIR / "forward.onnx") -> Dict[str, float]:
    """rpm: the rms one-step error of the forward net along the run (motor.speed, controller.u; the
    command aligned with the speeds as the one-step error is least, `shift` samples), and the largest
    and rms error of its `steps`-step prediction from every sample after `start` (s), the one-step
    error at that sample added at every step of the recursion."""
    from ...nn import load_onnx
    from ...nn.narx import forward_lags

    net = load_onnx(forward)[0]
    ny, nu = forward_lags(net)
    t, y, u = (np.asarray(run[k], float) for k in ("time", "motor.speed", "controller.u"))
    k = np.arange(max(ny, nu) + 1, len(y) - steps - 2)

    def one_step(a: int) -> np.ndarray:
        return y[k] - net.forward(np.column_stack([y[k - i] for i in range(1, ny + 1)] +
                                                  [u[k - i + a] for i in range(1, nu + 1)]))[:, 0]

    shift = min((0, 1), key=lambda a: float(np.mean(one_step(a) ** 2)))
    bias = one_step(shift)
    past = [y[k - i] for i in range(ny)]                  # y(k), y(k-1), ...: the prediction starts at k
    for j in range(steps):
        yn = net.forward(np.column_stack(past + [u[k + j - i + shift] for i in range(nu)]))[:, 0] + bias
        past = [yn] + past[:-1]
    err = (past[0] - y[k + steps])[t[k] >= start]
    return {"shift": float(shift), "one_step_rms": float(np.sqrt(np.mean(bias ** 2))),
            "max": float(np.abs(err).max()), "rms": float(np.sqrt(np.mean(err ** 2)))}


def compare_forward_nets(forwards: List[Path], out: Path, steps: int = 10) -> Dict[str, Dict[str, float]]:
    """`prediction_errors` of several forward nets along one run: R2 with NARX_MPC on the committed
    build (NARX_Inverse around fmus/models/InductionMotorDrive), its SSP written into out; from the
    end of the first period on, as docs/motor/control.md reports it. {net path: errors}."""
    from ...ssp import save_ssp
    from .control import TESTS, inverse_horizon, load_tuning, motor_fmus, motor_system, run_motor_test

    sd = motor_system("R2", "NARX_MPC", inverse_horizon(), load_tuning())
    out.mkdir(parents=True, exist_ok=True)
    run = run_motor_test(save_ssp(sd, out / f"{sd.name}.ssp", resources=motor_fmus()))
    return {str(f): prediction_errors(run, steps, TESTS["R2"].period, f) for f in forwards}


def main(argv: Optional[List[str]] = None) -> None:
    """python3 -m neurocosim.experiments.motor.prediction --forward A.onnx [--forward B.onnx] --out DIR"""
    import argparse

    p = argparse.ArgumentParser(description=compare_forward_nets.__doc__)
    p.add_argument("--forward", type=Path, action="append", help="forward net (default: the committed one)")
    p.add_argument("--steps", type=int, default=10, help="prediction steps (default 10: the first move block)")
    p.add_argument("--out", type=Path, required=True, help="folder for the run's SSP")
    a = p.parse_args(argv)
    for f, e in compare_forward_nets(a.forward or [MODEL_DIR / "forward.onnx"], a.out, a.steps).items():
        print(f"{f}: one-step rms {e['one_step_rms']:.2f} rpm, {a.steps}-step max {e['max']:.1f} rpm, "
              f"rms {e['rms']:.1f} rpm")


if __name__ == "__main__":
    main()
