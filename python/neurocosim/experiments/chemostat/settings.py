"""Settings of the chemostat identification shared by the experiment (identification.py), its
report (report.py) and the control tests, so that the report does not import the experiment."""
from __future__ import annotations

SAMPLE_MIN = 0.1                     # min, SPEC §12.2
SAMPLE_S = 60.0 * SAMPLE_MIN         # the FMUs' communication step (s)
N_TRAIN = N_VALIDATION = 500         # SPEC §12.2
NOISE_REL = 0.075                    # relative σ of the noisy channel (SPEC §12.2 control test)
HIDDEN = 6                           # SPEC §12.2 DEFAULT, both nets
# SPEC §11.5 DEFAULTs; residuals in units of the nominal s̄ = 1 g/L, μ at 5 % of it — the noisy
# data's own noise (σ 7.5 %) exceeds that, so Eq. 21 is expected to fail there
VALIDATION = dict(mu=0.05, gamma=0.1, lags=10, max_lag=20)
