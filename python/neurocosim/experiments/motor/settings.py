"""Settings of the motor identification shared by the experiment (identification.py) and its
report (report.py), so that the report does not import the experiment."""
from __future__ import annotations

# S3 §5.1 identifies on 3000 + 3000 samples; we take 5000 + 5000 (beyond the source). The nets' error is partly
# variance: on the study's identification seeds 1100-1109 NARX_MPC's median seed went 0.21 -> 0.17 points beyond
# Table 2 by the repo's rule (`neurocosim reproduce motor --seeds 10`; held out 1110-1119: 0.29 -> 0.27), the
# direct inverse's R1 7/10 -> 9/10, NARX_PID's 8/10 -> 10/10
# (docs/motor/forward-refinement.md, sixth session). 10000 samples need at most 243 PRBS levels over seeds
# 1100-1399, inside the identification's Schedule1x256.
N_TRAIN = N_VALIDATION = 5000
# The dynamic record (beyond the source): NARX_MPC's forward ensemble (identification.FORWARD_ENSEMBLE) is fitted on a
# second experiment of the same seed whose excitation makes RAMP_SHARE of its level changes ramps at about the rates
# of the governed closed loop (excitation.py), N_DYNAMIC samples per half; the step record above keeps S3's steps for
# Table 1's nets and the inverse net, which assumes the command held over its horizon. With the ramps in the one
# record the predictive controller gained and the inverse variants lost (direct inverse R1 9/10 -> 7/10 seeds);
# with the dynamic record apart each net gets its experiment (docs/motor/forward-refinement.md, eighth session).
N_DYNAMIC = 6500
RAMP_SHARE = 0.5
HIDDEN = {"forward": 5, "inverse": 6}        # S3 §5.1–5.2
VALIDATION = dict(mu=0.05, gamma=0.1, lags=10, max_lag=20)   # docs/sources.md D12 (μ: 5 % of full scale)
PUBLISHED = {"S": (2.869e-4, 2.936e-4), "M_percent": (2.9692, 3.0286)}   # [S3] Table 1: training, validation

# a residual correlation test passes when at most 5 % of its lags fall outside the 99 % limits
CORRELATION_PASS = 0.95


def failed_tests(st: dict) -> int:
    """How many of the validation tests a fit fails: Eq. 21, Eq. 22, the autocorrelation and the
    input cross-correlation of the residuals (each passed with at most 5 % of the lags outside)."""
    return (int(not st["accepted"]["max_residual"]) + int(not st["accepted"]["xi"])
            + int(st["auto_inside"] < CORRELATION_PASS) + int(st["cross_inside"] < CORRELATION_PASS))


def net_label(kind: str, net) -> str:
    """"NARX forward 4-5-1", or for a mean of nets (identification.FORWARD_ENSEMBLE) "NARX forward 12-25-1
    (the mean of 5 12-5-1 nets)"."""
    base = HIDDEN[kind]
    return (f"NARX {kind} {net.n_in}-{net.n_hidden}-1" +
            (f" (the mean of {net.n_hidden // base} {net.n_in}-{base}-1 nets)" if net.n_hidden != base else ""))


def regressor_text(lags) -> str:
    """How the reports name a forward net's regressor of (n_y, n_u) lags."""
    ny, nu = lags
    if (ny, nu) == (2, 2):
        return "[S3] Eq. 28's regressor"
    return f"{ny} past speeds and {nu} past commands, beyond [S3] Eq. 28's 2 + 2: docs/motor/forward-refinement.md"
