"""The column FMU's own steady state, and the L, V that give a wanted xD, xB there: shared by the
mismatch study (mismatch.py) and the GMC target study (target_offsets.py)."""
from __future__ import annotations

from pathlib import Path
from typing import Tuple

import numpy as np
from scipy.optimize import least_squares

from ...fmu_session import FmuSession


def log_impurity_residual(x: Tuple[float, float], xD: float, xB: float) -> np.ndarray:
    """The steady products x = (x_D, x_B) against the wanted xD, xB as log ratios of the impurities
    (1 - x_D, x_B): the same relative error at both ends, high purity included."""
    return np.array([np.log(max(1 - x[0], 1e-15) / (1 - xD)), np.log(max(x[1], 1e-15) / xB)])


class SteadyPlant:
    """The FMU's own steady state for given inputs (its initialization solves it), one instance
    reset between evaluations."""

    def __init__(self, fmu: Path) -> None:
        self.session = FmuSession(fmu)
        self.fresh = True

    def steady(self, **inputs: float) -> Tuple[float, float]:
        if not self.fresh:
            self.session.fmu.reset()
        self.fresh = False
        self.session.initialize(inputs)
        xD, xB = self.session.get("xD", "xB")
        return xD, xB

    def design(self, F: float, z: float, xD: float, xB: float, guess: Tuple[float, float],
               **inputs: float) -> Tuple[float, float]:
        """L, V whose steady state has xD, xB (log-impurity residuals; least squares); `inputs`
        sets other inputs (e.g. eta) for every evaluation."""
        def residual(lv: np.ndarray) -> np.ndarray:
            return log_impurity_residual(self.steady(F=F, z=z, L=float(lv[0]), V=float(lv[1]), **inputs), xD, xB)

        sol = least_squares(residual, x0=np.array(guess), x_scale=np.abs(guess), diff_step=1e-7,
                            xtol=1e-13, ftol=1e-13, bounds=(1e-9, np.inf))
        if np.abs(sol.fun).max() > 1e-6:
            raise RuntimeError(f"no L, V gives xD = {xD}, xB = {xB} at F = {F}, z = {z}")
        return float(sol.x[0]), float(sol.x[1])

    def close(self) -> None:
        self.session.close()
