"""How well the forward net predicts the drive inside a closed-loop run: the error of its m-step
prediction from the recorded speeds and commands, the one-step error removed as the predictive mode's
bias does (NARX_Inverse's predictive mode, fmus/controller/narx_inverse.c). It measures what the
predictive controller cannot know: docs/motor/control.md."""
from __future__ import annotations

from pathlib import Path
from typing import Dict

import numpy as np

from .identification import MODEL_DIR


def prediction_errors(run: np.ndarray, steps: int, start: float = 0.0,
                      forward: Path = MODEL_DIR / "forward.onnx") -> Dict[str, float]:
    """rpm: the rms one-step error of the forward net along the run (motor.speed, controller.u; the
    command aligned with the speeds as the one-step error is least, `shift` samples), and the largest
    and rms error of its `steps`-step prediction from every sample after `start` (s), the one-step
    error at that sample added at every step of the recursion."""
    from ...nn import load_onnx

    net = load_onnx(forward)[0]
    t, y, u = (np.asarray(run[k], float) for k in ("time", "motor.speed", "controller.u"))
    k = np.arange(3, len(y) - steps - 2)

    def one_step(a: int) -> np.ndarray:
        return y[k] - net.forward(np.column_stack([y[k - 1], y[k - 2], u[k - 1 + a], u[k - 2 + a]]))[:, 0]

    shift = min((0, 1), key=lambda a: float(np.mean(one_step(a) ** 2)))
    bias = one_step(shift)
    ya, yb = y[k], y[k - 1]
    for j in range(steps):
        yn = net.forward(np.column_stack([ya, yb, u[k + j + shift], u[k + j - 1 + shift]]))[:, 0] + bias
        ya, yb = yn, ya
    err = (ya - y[k + steps])[t[k] >= start]
    return {"shift": float(shift), "one_step_rms": float(np.sqrt(np.mean(bias ** 2))),
            "max": float(np.abs(err).max()), "rms": float(np.sqrt(np.mean(err ** 2)))}
