"""Settings of the chemostat identification shared by the experiment (identification.py), its
report (report.py) and the control tests, so that the report does not import the experiment."""
from __future__ import annotations

SAMPLE_MIN = 0.1                     # min, S2 chemostat example
SAMPLE_S = 60.0 * SAMPLE_MIN         # the FMUs' communication step (s)
N_TRAIN = N_VALIDATION = 500         # S2 chemostat example
NOISE_REL = 0.075                    # relative σ of the noisy channel (S2 Fig. 20 control test)
HIDDEN = 6                           # docs/sources.md D13, both nets
# docs/sources.md D12 defaults; residuals in units of the nominal s̄ = 1 g/L, μ at 5 % of it — the noisy
# data's own noise (σ 7.5 %) exceeds that, so Eq. 21 is expected to fail there
VALIDATION = dict(mu=0.05, gamma=0.1, lags=10, max_lag=20)
