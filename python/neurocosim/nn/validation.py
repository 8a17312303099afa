"""Model-validation statistics of the NARX paper (S3 §3.3, Eqs. 15–22): residual
statistics, the residual–past-input correlation measure ξ, and the residual autocorrelation and
input–residual cross-correlation with their 99 % confidence limits."""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Dict

import numpy as np

Z99 = 2.576            # two-sided 99 % point of the standard normal (docs/sources.md D12: ±2.58/√N)


@dataclass(frozen=True)
class ResidualStatistics:
    N: int
    M: float           # max |ε|                          (15)
    m: float           # mean ε                           (16)
    V: float           # variance                         (17)
    S: float           # mean square = m² + V             (18)
    xi: float          # r_εuᵀ R_N⁻¹ r_εu, M_lags lags    (20)
    lags: int

    def accepted(self, mu: float, gamma: float) -> Dict[str, bool]:
        """Eq. 21 (M_N ≤ μ) and Eq. 22 (ξ ≤ γ·S_N): True = the model is not falsified."""
        return {"max_residual": self.M <= mu, "xi": self.xi <= gamma * self.S}

    def as_dict(self) -> Dict[str, float]:
        return asdict(self)


def residual_statistics(eps: np.ndarray, u: np.ndarray, lags: int = 10) -> ResidualStatistics:
    """Eqs. 15–20 for residuals ε(t) and the input u(t) aligned with them (same t)."""
    eps, u = np.asarray(eps, float).ravel(), np.asarray(u, float).ravel()
    if eps.shape != u.shape:
        raise ValueError(f"residuals {eps.shape} and inputs {u.shape} must be aligned")
    N = eps.size
    if N <= lags:
        raise ValueError(f"need more than {lags} samples, got {N}")
    m = float(eps.mean())
    V = float(np.mean((eps - m) ** 2))
    # φ(t) = [u(t), u(t−1), …, u(t−M+1)] for t = M−1 … N−1
    Phi = np.column_stack([u[lags - 1 - k: N - k] for k in range(lags)])
    e = eps[lags - 1:]
    R = Phi.T @ Phi / N
    r = Phi.T @ e / np.sqrt(N)
    xi = float(r @ np.linalg.solve(R, r))
    return ResidualStatistics(N=N, M=float(np.max(np.abs(eps))), m=m, V=V, S=m * m + V, xi=xi, lags=lags)


def autocorrelation(eps: np.ndarray, max_lag: int = 20) -> np.ndarray:
    """Normalised residual autocorrelation r_εε(τ)/r_εε(0) for τ = 0 … max_lag."""
    e = np.asarray(eps, float).ravel()
    e = e - e.mean()
    n = e.size
    c0 = float(e @ e) / n
    return np.array([float(e[: n - k] @ e[k:]) / n / c0 for k in range(max_lag + 1)])


def cross_correlation(eps: np.ndarray, u: np.ndarray, max_lag: int = 20) -> np.ndarray:
    """Normalised correlation between ε(t) and u(t−τ) for τ = −max_lag … max_lag."""
    e = np.asarray(eps, float).ravel()
    x = np.asarray(u, float).ravel()
    e, x = e - e.mean(), x - x.mean()
    n = e.size
    scale = np.sqrt(float(e @ e) * float(x @ x)) / n
    out = []
    for k in range(-max_lag, max_lag + 1):
        c = float(e[k:] @ x[: n - k]) / n if k >= 0 else float(e[: n + k] @ x[-k:]) / n
        out.append(c / scale)
    return np.array(out)


def confidence_limit(N: int) -> float:
    """The 99 % band ±2.58/√N of a white residual's sample correlations."""
    return Z99 / np.sqrt(N)


def correlation_tests(eps: np.ndarray, u: np.ndarray, max_lag: int = 20) -> Dict[str, object]:
    """Fraction of lags 1…max_lag (auto) and −max_lag…max_lag (cross) inside the 99 % limits."""
    lim = confidence_limit(len(eps))
    ac = autocorrelation(eps, max_lag)
    cc = cross_correlation(eps, u, max_lag)
    return {"limit": lim, "auto": ac, "cross": cc,
            "auto_inside": float(np.mean(np.abs(ac[1:]) <= lim)),
            "cross_inside": float(np.mean(np.abs(cc) <= lim))}


def validation_summary(eps: np.ndarray, u: np.ndarray, mu: float, gamma: float, lags: int = 10,
                       max_lag: int = 20) -> Dict[str, object]:
    """Eqs. 15–22 and the correlation tests for normalised residuals ε and the aligned input u, as
    one dict (M also in %; the correlation sequences under keys starting with "_")."""
    st = residual_statistics(eps, u, lags)
    corr = correlation_tests(eps, u, max_lag)
    return {**st.as_dict(), "M_percent": 100 * st.M, "accepted": st.accepted(mu, gamma),
            "auto_inside": corr["auto_inside"], "cross_inside": corr["cross_inside"], "limit": corr["limit"],
            "_auto": corr["auto"].tolist(), "_cross": corr["cross"].tolist()}
