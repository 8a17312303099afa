"""Interfaces of the environment FMUs: Disturbances (AR(1) drifts), Instruments (dead time, noise,
filter, sampling) and Schedule (time tables). Each is one C model file in fmus/environment over
the shared glue; the channel counts (and buffer sizes) are build-time constants, so variants are
made by calling the *_model functions with other sizes and an identifier of their own:

    from neurocosim.fmubuild.environment_fmus import disturbances_sources
    from neurocosim.fmubuild.fmu_builder import build_fmu
    build_fmu(disturbances_sources(work_dir, n_channels=5), 2, dist_dir, work_dir)  # Disturbances5.fmu

Semantics: docs/environment-fmus.md and the head comments of the C files.
"""
from __future__ import annotations

import hashlib
import uuid
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from .fmu_builder import BUILD_DIR, FMUS_DIR, FmuSources, generated_dir
from .variables import FmuModel, Variable

ENV_DIR = FMUS_DIR / "environment"
COMMON_HEADER = ENV_DIR / "env_common.h"
RNG_NDOUBLES = 10                 # env_common.h (disturbances.c, instruments.c _Static_assert n_states, n_work)
NO_CLIP = 1e30                    # default clip limits of a channel without physical bounds

DEFAULT_DISTURBANCE_CHANNELS = 3
DEFAULT_INSTRUMENT_CHANNELS = 4
DEFAULT_SCHEDULE_CHANNELS = 4
DEFAULT_MAX_DELAY_SAMPLES = 128   # 2 h of dead time at 1-min samples
DEFAULT_MAX_BREAKPOINTS = 16

# Default drift channels of the default build (n = 3): docs/sources.md D3, lab column
# (nominal, sigma, lower, upper, label)
LAB_DRIFT_DEFAULTS = [
    (0.35, 0.007, 0.0, NO_CLIP, "feed rate F (lbmol/h)"),
    (0.3, 0.007, 0.0, 1.0, "feed composition z (mol/mol)"),
    (0.8, 0.03, 0.3, 1.0, "Murphree efficiency eta"),
]
DRIFT_TAU = 7200.0                # docs/sources.md D3: tau_d = 2 h
SAMPLE_INTERVAL = 60.0            # docs/sources.md D3: 1-min drift updates and measurement samples
FILTER_ALPHA = 0.5                # docs/sources.md D3: alpha = 0.5 at the 1-min sample


def _channel(name: str, i: int) -> str:
    return f"{name}[{i}]"


def _guid(identifier: str, variables: List[Variable], defines: Dict[str, str],
          files: Sequence[Path]) -> str:
    digest = hashlib.sha256(identifier.encode())
    digest.update(repr([(v.name, v.causality, v.variability, v.type, v.start, v.min, v.max)
                        for v in variables]).encode())
    digest.update(repr(sorted(defines.items())).encode())
    for path in files:
        digest.update(path.read_bytes())
    return "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"


def _check_count(what: str, n: int, limit: int = 1000) -> None:
    if not isinstance(n, int) or not 1 <= n <= limit:
        raise ValueError(f"{what} must be an integer in [1, {limit}], got {n!r}")


# ---------------------------------------------------------------------------------------------
# Disturbances


def disturbances_variables(n: int) -> List[Variable]:
    V = Variable
    defaults = LAB_DRIFT_DEFAULTS if n == DEFAULT_DISTURBANCE_CHANNELS else \
        [(0.0, 0.0, -NO_CLIP, NO_CLIP, f"channel {i}") for i in range(1, n + 1)]
    vs = [V("time", "independent", "continuous", unit="s", description="Simulation time")]
    vs += [V(_channel("y", i), "output", "continuous",
             description=f"Drifting value min(max(nominal + d, lower), upper) of channel {i} "
                         f"(default build: {defaults[i - 1][4]})")
           for i in range(1, n + 1)]
    vs += [V(_channel("nominal", i), "input", "continuous", start=defaults[i - 1][0],
             description=f"Nominal value of channel {i}; reaches y at once (upsets replace it, "
                         f"the drift continues on top)")
           for i in range(1, n + 1)]
    vs += [V(_channel("d", i), "local", "continuous",
             description=f"AR(1) drift of channel {i} (held between updates, before clipping)")
           for i in range(1, n + 1)]
    vs += [V(_channel("sigma", i), "parameter", "fixed", start=defaults[i - 1][1], min=0.0,
             description=f"Stationary standard deviation of the drift of channel {i}")
           for i in range(1, n + 1)]
    vs += [V(_channel("tau", i), "parameter", "fixed", start=DRIFT_TAU, unit="s", min=0.0,
             description=f"Correlation time of channel {i}: phi = exp(-interval/tau) (0: white)")
           for i in range(1, n + 1)]
    vs += [V(_channel("interval", i), "parameter", "fixed", start=SAMPLE_INTERVAL, unit="s",
             min=1e-3, max=1e9, description=f"Update interval of channel {i}: updates at t = k*interval")
           for i in range(1, n + 1)]
    vs += [V(_channel("lower", i), "parameter", "fixed", start=defaults[i - 1][2],
             description=f"Lower clip limit of y[{i}]")
           for i in range(1, n + 1)]
    vs += [V(_channel("upper", i), "parameter", "fixed", start=defaults[i - 1][3],
             description=f"Upper clip limit of y[{i}] (>= lower)")
           for i in range(1, n + 1)]
    vs += [
        V("seed", "parameter", "fixed", type="Integer", start=1,
          description="Seed of the pseudo-random streams (xoshiro256** via splitmix64, one stream per channel)"),
        V("stationaryStart", "parameter", "fixed", type="Boolean", start=0.0,
          description="Draw d_0 from the stationary distribution N(0, sigma^2) (default: d_0 = 0, start at the nominal value)"),
        V("nChannels", "local", "constant", type="Integer", start=n, description="Number of drift channels"),
    ]
    return vs


def disturbances_model(n_channels: int = DEFAULT_DISTURBANCE_CHANNELS,
                       identifier: Optional[str] = None) -> FmuModel:
    _check_count("n_channels", n_channels)
    ident = identifier or ("Disturbances" if n_channels == DEFAULT_DISTURBANCE_CHANNELS
                           else f"Disturbances{n_channels}")
    variables = disturbances_variables(n_channels)
    defines = {"DIST_NCH": str(n_channels)}
    n_states = n_channels * (RNG_NDOUBLES + 2)
    c_file = ENV_DIR / "disturbances.c"
    return FmuModel(identifier=ident,
                    description=f"Seeded AR(1) drifts around nominal values, {n_channels} channels "
                                f"(S1 §4.2 process-input and efficiency drifts)",
                    guid=_guid(ident, variables, defines, [c_file, COMMON_HEADER]),
                    variables=variables, stop_time=36000.0, step_size=SAMPLE_INTERVAL,
                    c_defines=defines, n_states=n_states, n_work=n_states,
                    sources=["disturbances.c"])


# ---------------------------------------------------------------------------------------------
# Instruments


def instruments_variables(n: int, max_delay: int) -> List[Variable]:
    V = Variable
    ch = range(1, n + 1)
    vs = [V("time", "independent", "continuous", unit="s", description="Simulation time")]
    vs += [V(_channel("y", i), "output", "continuous",
             description=f"Measured (delayed, noisy, filtered, sampled) value of channel {i}") for i in ch]
    vs += [V(_channel("u", i), "input", "continuous", start=0.0,
             description=f"True value of channel {i} (read at the sample instants)") for i in ch]
    vs += [V(_channel("delayed", i), "local", "continuous",
             description=f"Channel {i} after the dead time, at the last sample") for i in ch]
    vs += [V(_channel("noisy", i), "local", "continuous",
             description=f"Channel {i} after dead time and noise (filter input), at the last sample") for i in ch]
    vs += [V(_channel("deadTime", i), "parameter", "fixed", start=0.0, unit="s", min=0.0, max=1e12,
             description=f"Dead time of channel {i}, rounded to whole samples (at most {max_delay} samples; "
                         f"300 s = the 5-min analyzer delay)") for i in ch]
    vs += [V(_channel("sigma", i), "parameter", "fixed", start=0.0, min=0.0,
             description=f"Absolute noise standard deviation of channel {i}") for i in ch]
    vs += [V(_channel("sigmaRel", i), "parameter", "fixed", start=0.0, unit="1", min=0.0,
             description=f"Relative noise standard deviation of channel {i}, a fraction of the current "
                         f"(delayed) value; combined: sqrt(sigma^2 + (sigmaRel*value)^2)") for i in ch]
    vs += [V(_channel("alpha", i), "parameter", "fixed", start=FILTER_ALPHA, unit="1", min=0.0, max=1.0,
             description=f"First-order filter factor per sample of channel {i}: yf += alpha*(ym - yf) "
                         f"(1: no filter; tau_f = -interval/ln(1 - alpha))") for i in ch]
    vs += [V(_channel("interval", i), "parameter", "fixed", start=SAMPLE_INTERVAL, unit="s",
             min=1e-3, max=1e9, description=f"Sample interval of channel {i}: samples at t = k*interval")
           for i in ch]
    vs += [
        V("seed", "parameter", "fixed", type="Integer", start=1,
          description="Seed of the noise streams (xoshiro256** via splitmix64, one stream per channel)"),
        V("nChannels", "local", "constant", type="Integer", start=n, description="Number of channels"),
        V("maxDelaySamples", "local", "constant", type="Integer", start=max_delay,
          description="Capacity of each dead-time buffer in samples (build-time)"),
    ]
    return vs


def instruments_model(n_channels: int = DEFAULT_INSTRUMENT_CHANNELS,
                      max_delay_samples: int = DEFAULT_MAX_DELAY_SAMPLES,
                      identifier: Optional[str] = None) -> FmuModel:
    _check_count("n_channels", n_channels)
    _check_count("max_delay_samples", max_delay_samples, 100000)
    default = n_channels == DEFAULT_INSTRUMENT_CHANNELS and max_delay_samples == DEFAULT_MAX_DELAY_SAMPLES
    ident = identifier or ("Instruments" if default else f"Instruments{n_channels}")
    variables = instruments_variables(n_channels, max_delay_samples)
    defines = {"INSTR_NCH": str(n_channels), "INSTR_MAX_DELAY": str(max_delay_samples)}
    n_states = n_channels * (RNG_NDOUBLES + 4 + max_delay_samples)
    c_file = ENV_DIR / "instruments.c"
    return FmuModel(identifier=ident,
                    description=f"Measurement chain (dead time, Gaussian noise, first-order filter, "
                                f"sampling), {n_channels} channels (S1 §4.2)",
                    guid=_guid(ident, variables, defines, [c_file, COMMON_HEADER]),
                    variables=variables, stop_time=36000.0, step_size=SAMPLE_INTERVAL,
                    c_defines=defines, n_states=n_states, n_work=n_states + len(variables),
                    sources=["instruments.c"])


# ---------------------------------------------------------------------------------------------
# Schedule


def schedule_variables(n: int, max_breakpoints: int) -> List[Variable]:
    V = Variable
    ch = range(1, n + 1)
    M = max_breakpoints
    vs = [V("time", "independent", "continuous", unit="s", description="Simulation time")]
    vs += [V(_channel("y", i), "output", "continuous", description=f"Scheduled signal of channel {i}")
           for i in ch]
    vs += [V(_channel("b", i), "output", "discrete", type="Boolean",
             description=f"y[{i}] >= 0.5 as a Boolean (switches such as a controller's auto input)")
           for i in ch]
    vs += [V(_channel("n", i), "parameter", "fixed", type="Integer", start=1, min=1, max=M,
             description=f"Number of breakpoints of channel {i} used (at most {M})") for i in ch]
    vs += [V(_channel("mode", i), "parameter", "fixed", type="Integer", start=0, min=0, max=1,
             description=f"Channel {i}: 0 step (hold v[i,j] from t[i,j] on), 1 ramp (linear between breakpoints)")
           for i in ch]
    vs += [V(f"t[{i},{j}]", "parameter", "fixed", start=0.0 if j == 1 else 3600.0 * (j - 1), unit="s",
             description=f"Time of breakpoint {j} of channel {i} (strictly increasing over the first n[{i}])")
           for i in ch for j in range(1, M + 1)]
    vs += [V(f"v[{i},{j}]", "parameter", "fixed", start=0.0,
             description=f"Value of breakpoint {j} of channel {i}")
           for i in ch for j in range(1, M + 1)]
    vs += [V("nChannels", "local", "constant", type="Integer", start=n, description="Number of channels"),
           V("maxBreakpoints", "local", "constant", type="Integer", start=M,
             description="Breakpoints per channel this build holds")]
    return vs


def schedule_model(n_channels: int = DEFAULT_SCHEDULE_CHANNELS,
                   max_breakpoints: int = DEFAULT_MAX_BREAKPOINTS,
                   identifier: Optional[str] = None) -> FmuModel:
    _check_count("n_channels", n_channels)
    _check_count("max_breakpoints", max_breakpoints, 10000)
    default = n_channels == DEFAULT_SCHEDULE_CHANNELS and max_breakpoints == DEFAULT_MAX_BREAKPOINTS
    ident = identifier or ("Schedule" if default else f"Schedule{n_channels}x{max_breakpoints}")
    variables = schedule_variables(n_channels, max_breakpoints)
    defines = {"SCHED_NCH": str(n_channels), "SCHED_MAX_BREAKPOINTS": str(max_breakpoints)}
    c_file = ENV_DIR / "schedule.c"
    return FmuModel(identifier=ident,
                    description=f"Piecewise-constant or ramp signals from time tables, {n_channels} "
                                f"channels of at most {max_breakpoints} breakpoints (S1 §4.3, Tables 6.1-6.4)",
                    guid=_guid(ident, variables, defines, [c_file, COMMON_HEADER]),
                    variables=variables, stop_time=36000.0, step_size=SAMPLE_INTERVAL,
                    c_defines=defines, n_states=0, n_work=0, sources=["schedule.c"])


# ---------------------------------------------------------------------------------------------
# sources for the builder


def _sources(model: FmuModel, c_name: str, work_dir: Path) -> FmuSources:
    gen_dir = generated_dir(work_dir, model.identifier)
    return FmuSources(model=model, model_files=[ENV_DIR / c_name, COMMON_HEADER], generated_dir=gen_dir)


def disturbances_sources(work_dir: Path = BUILD_DIR, **kwargs) -> FmuSources:
    return _sources(disturbances_model(**kwargs), "disturbances.c", work_dir)


def instruments_sources(work_dir: Path = BUILD_DIR, **kwargs) -> FmuSources:
    return _sources(instruments_model(**kwargs), "instruments.c", work_dir)


def schedule_sources(work_dir: Path = BUILD_DIR, **kwargs) -> FmuSources:
    return _sources(schedule_model(**kwargs), "schedule.c", work_dir)
