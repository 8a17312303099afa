"""The environment of the column experiments: S1 §4.2 drift and measurement defaults (docs/sources.md D3) as start
values of the Disturbances / Instruments FMUs, the S1 §4.3 and Tables 6.1-6.4 timelines as start
values of the Schedule FMU, and pure-Python references of all three blocks.

The references repeat the C arithmetic operation by operation (xoshiro256** seeded by
splitmix64, Marsaglia's polar method, the AR(1) recursion, the measurement chain, the table
lookup), so the FMUs can be checked against them bit for bit (tests/test_environment_fmus.py).
Times are seconds unless a name says hours (`_h`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

HOUR = 3600.0
MASK64 = (1 << 64) - 1
STREAM_DISTURBANCES = 1
STREAM_INSTRUMENTS = 2
NO_CLIP = 1e30


# =============================================================================================
# pseudo-random numbers (fmus/environment/env_common.h)


def _splitmix64(x: int) -> Tuple[int, int]:
    x = (x + 0x9E3779B97F4A7C15) & MASK64
    z = x
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return x, z ^ (z >> 31)


def _rotl(x: int, k: int) -> int:
    return ((x << k) | (x >> (64 - k))) & MASK64


class Rng:
    """xoshiro256** 1.0 seeded through splitmix64 from (seed, stream, channel); N(0, 1) variates
    by Marsaglia's polar method with the spare kept for the next call. Same numbers as the FMUs."""

    def __init__(self, seed: int, stream: int, channel: int):
        x = ((seed & 0xFFFFFFFF) << 32) | ((stream & 0xFFFF) << 16) | (channel & 0xFFFF)
        self.s = []
        for _ in range(4):
            x, out = _splitmix64(x)
            self.s.append(out)
        self.spare: Optional[float] = None

    def next(self) -> int:
        s = self.s
        result = (_rotl((s[1] * 5) & MASK64, 7) * 9) & MASK64
        t = (s[1] << 17) & MASK64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def uniform(self) -> float:
        return float(self.next() >> 11) * 2.0 ** -53

    def gauss(self) -> float:
        if self.spare is not None:
            z, self.spare = self.spare, None
            return z
        while True:
            a = 2.0 * self.uniform() - 1.0
            b = 2.0 * self.uniform() - 1.0
            s = a * a + b * b
            if 0.0 < s < 1.0:
                break
        f = math.sqrt(-2.0 * math.log(s) / s)
        self.spare = b * f
        return a * f


# =============================================================================================
# references of the three blocks


def drift_reference(seed: int, channel: int, n_updates: int, sigma: float, tau: float,
                    interval: float = 60.0, stationary_start: bool = False) -> List[float]:
    """d_0 .. d_n of Disturbances channel `channel` (1-based)."""
    rng = Rng(seed, STREAM_DISTURBANCES, channel)
    phi = math.exp(-interval / tau) if tau > 0.0 else 0.0
    gain = sigma * math.sqrt(1.0 - phi * phi)
    d = sigma * rng.gauss() if stationary_start else 0.0
    out = [d]
    for _ in range(n_updates):
        d = phi * d + gain * rng.gauss()
        out.append(d)
    return out


def _noise_scale(a: float, b: float) -> float:
    a, b = abs(a), abs(b)
    hi, lo = max(a, b), min(a, b)
    if hi == 0.0:
        return 0.0
    if lo == 0.0:
        return hi
    lo /= hi
    return hi * math.sqrt(1.0 + lo * lo)


def instrument_reference(seed: int, channel: int, u: Sequence[float], dead_samples: int = 0,
                         sigma: float = 0.0, sigma_rel: float = 0.0,
                         alpha: float = 0.5) -> List[float]:
    """y at the samples k = 0, 1, ... of Instruments channel `channel` (1-based) for the true
    values u[k] the FMU sees at those samples (u[0] = the value at initialization)."""
    rng = Rng(seed, STREAM_INSTRUMENTS, channel)
    buf = [u[0]] * dead_samples
    head = 0
    yf = u[0]
    out = []
    for uk in u:
        if dead_samples > 0:
            delayed = buf[head]
            buf[head] = uk
            head = (head + 1) % dead_samples
        else:
            delayed = uk
        noisy = delayed + _noise_scale(sigma, sigma_rel * delayed) * rng.gauss()
        yf += alpha * (noisy - yf)
        out.append(yf)
    return out


@dataclass
class Channel:
    """One Schedule channel: breakpoints (t in s, value) and mode 0 step / 1 ramp."""

    times: List[float]
    values: List[float]
    mode: int = 0

    def __post_init__(self) -> None:
        if len(self.times) != len(self.values) or not self.times:
            raise ValueError("a channel needs as many times as values, at least one")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f"breakpoint times must increase strictly: {self.times}")

    def schedule_values(self, i: int = 1, max_breakpoints: Optional[int] = None) -> Dict[str, float]:
        """Start values of channel i of a Schedule FMU (n, mode, then t, v per breakpoint)."""
        if max_breakpoints is not None and len(self.times) > max_breakpoints:
            raise ValueError(f"{len(self.times)} breakpoints, the Schedule build holds {max_breakpoints}")
        values: Dict[str, float] = {f"n[{i}]": len(self.times), f"mode[{i}]": self.mode}
        for j, (t, v) in enumerate(zip(self.times, self.values), start=1):
            values[f"t[{i},{j}]"] = float(t)
            values[f"v[{i},{j}]"] = float(v)
        return values

    def __call__(self, t: float) -> float:
        """The value at time t, as the Schedule FMU computes it."""
        j = -1
        for k, tk in enumerate(self.times):
            if tk <= t + 1e-9 * max(1.0, abs(tk)):
                j = k
            else:
                break
        if j < 0:
            return self.values[0]
        if j == len(self.times) - 1 or self.mode == 0:
            return self.values[j]
        t0, t1 = self.times[j], self.times[j + 1]
        v0, v1 = self.values[j], self.values[j + 1]
        f = (t - t0) / (t1 - t0)
        if not f > 0.0:
            return v0
        if f >= 1.0:
            return v1
        return v0 + f * (v1 - v0)


def steps_h(*points: Tuple[float, float], mode: int = 0) -> Channel:
    """A channel from (t in h, value) pairs."""
    return Channel([t * HOUR for t, _ in points], [float(v) for _, v in points], mode)


@dataclass
class Timeline:
    """Named Schedule channels (in output order y[1], y[2], ...) and the run length."""

    name: str
    channels: Dict[str, Channel]
    stop_time: float
    notes: str = ""
    initial: Dict[str, float] = field(default_factory=dict)   # open-loop start values (L, V, eta)

    def outputs(self) -> Dict[str, str]:
        """channel name -> Schedule output name"""
        return {name: f"y[{i}]" for i, name in enumerate(self.channels, start=1)}

    def start_values(self, max_breakpoints: int = 16, n_channels: int = 4) -> Dict[str, float]:
        """Start values of the Schedule FMU (default build: 4 channels x 16 breakpoints)."""
        if len(self.channels) > n_channels:
            raise ValueError(f"{self.name}: {len(self.channels)} channels, the FMU has {n_channels}")
        values: Dict[str, float] = {}
        for i, ch in enumerate(self.channels.values(), start=1):
            if len(ch.times) > max_breakpoints:
                raise ValueError(f"{self.name}: {len(ch.times)} breakpoints, the FMU holds {max_breakpoints}")
            values.update(ch.schedule_values(i))
        return values

    def __call__(self, name: str, t: float) -> float:
        return self.channels[name](t)


# =============================================================================================
# S1 §4.3 (docs/sources.md D9) and Tables 6.1-6.4


def open_loop_step_test(base: float, step: float, name: str = "u", period_h: float = 10.0) -> Timeline:
    """docs/sources.md D9: base 0-10 h, base + step 10-20 h, base 20-30 h, base - step 30-40 h, base 40-50 h."""
    p = period_h
    ch = steps_h((0.0, base), (p, base + step), (2 * p, base), (3 * p, base - step), (4 * p, base))
    return Timeline(f"open-loop step test of {name}", {name: ch}, 5 * p * HOUR,
                    notes="default step timing (docs/sources.md D9)")


def table_6_1() -> Timeline:
    """Lab column, combined servo and regulatory test (60 h). Setpoint channels hold the values
    that apply from the 10-h switch-on (bumpless: the measured compositions) on."""
    return Timeline("Table 6.1", {
        "xD_SP": steps_h((0, 0.90), (15, 0.91), (20, 0.92), (25, 0.93)),
        "xB_SP": steps_h((0, 0.014), (15, 0.025), (20, 0.035), (25, 0.025)),
        "F": steps_h((0, 0.35), (30, 0.42), (35, 0.28), (40, 0.35)),
        "z": steps_h((0, 0.3), (45, 0.4), (50, 0.2), (55, 0.3)),
    }, 60 * HOUR, notes="controller on at 10 h", initial={"L": 0.26, "V": 0.37, "eta": 0.80})


HP_OPEN_LOOP = {"L": 180.0, "V": 258.0, "eta": 0.80}


def table_6_2(variant: bool = False) -> Timeline:
    """High-purity servo test; run to 60 h (docs/sources.md D9). variant: the 40-h change at 45 h,
    end at 55 h."""
    last = 45 if variant else 40
    return Timeline("Table 6.2" + (" (variant)" if variant else ""), {
        "xD_SP": steps_h((0, 0.99915), (15, 0.999), (25, 0.9995), (35, 0.999), (last, 0.9985)),
        "xB_SP": steps_h((0, 0.0022), (15, 0.001), (25, 0.0005), (35, 0.001), (last, 0.0015)),
        "F": steps_h((0, 800.0)),
        "z": steps_h((0, 0.12)),
    }, (55 if variant else 60) * HOUR, notes="controller on at 10 h", initial=dict(HP_OPEN_LOOP))


def table_6_3() -> Timeline:
    """High-purity regulatory test with feed-rate upsets (55 h)."""
    return Timeline("Table 6.3", {
        "xD_SP": steps_h((0, 0.99915), (15, 0.999)),
        "xB_SP": steps_h((0, 0.0022), (15, 0.001)),
        "F": steps_h((0, 800.0), (25, 900.0), (35, 800.0), (45, 700.0)),
        "z": steps_h((0, 0.12)),
    }, 55 * HOUR, notes="controller on at 10 h", initial=dict(HP_OPEN_LOOP))


def table_6_4() -> Timeline:
    """High-purity regulatory test with feed-composition upsets (55 h)."""
    return Timeline("Table 6.4", {
        "xD_SP": steps_h((0, 0.99915), (15, 0.999)),
        "xB_SP": steps_h((0, 0.0022), (15, 0.001)),
        "F": steps_h((0, 800.0)),
        "z": steps_h((0, 0.12), (25, 0.14), (35, 0.12), (45, 0.10)),
    }, 55 * HOUR, notes="controller on at 10 h", initial=dict(HP_OPEN_LOOP))


TIMELINES = {"6.1": table_6_1, "6.2": table_6_2, "6.3": table_6_3, "6.4": table_6_4}


# =============================================================================================
# docs/sources.md D3 defaults as FMU start values


@dataclass(frozen=True)
class DriftDefaults:
    nominal: float
    sigma: float
    lower: float
    upper: float


# column -> channel (F, z, eta) -> docs/sources.md D3 drift (efficiency: the Chapter VI value 0.80 for the
# scenarios; the open-loop characterisation of the high-purity column uses 0.85)
DRIFTS = {
    "LabColumn": {"F": DriftDefaults(0.35, 0.007, 0.0, NO_CLIP), "z": DriftDefaults(0.3, 0.007, 0.0, 1.0),
                  "eta": DriftDefaults(0.80, 0.03, 0.3, 1.0)},
    "HighPurityColumn": {"F": DriftDefaults(800.0, 0.7, 0.0, NO_CLIP), "z": DriftDefaults(0.12, 0.003, 0.0, 1.0),
                         "eta": DriftDefaults(0.80, 0.04, 0.3, 1.0)},
}
DRIFT_TAU = 2 * HOUR


def disturbance_start_values(column: str, seed: int, eta: Optional[float] = None,
                             channels: Sequence[str] = ("F", "z", "eta"),
                             tau: float = DRIFT_TAU, interval: float = 60.0) -> Dict[str, float]:
    """Start values of the Disturbances FMU (channel order F, z, eta as in the default build)."""
    values: Dict[str, float] = {"seed": seed}
    for i, name in enumerate(channels, start=1):
        d = DRIFTS[column][name]
        nominal = eta if (name == "eta" and eta is not None) else d.nominal
        values.update({f"nominal[{i}]": nominal, f"sigma[{i}]": d.sigma, f"tau[{i}]": tau,
                       f"interval[{i}]": interval, f"lower[{i}]": d.lower, f"upper[{i}]": d.upper})
    return values


@dataclass(frozen=True)
class NoiseDefaults:
    sigma: float = 0.0
    sigma_rel: float = 0.0
    dead_time: float = 0.0


# docs/sources.md D3 noise table; the 5-min analyzer delay on z, xD, xB of the high-purity column only
NOISE = {
    "LabColumn": {"F": NoiseDefaults(0.00175), "z": NoiseDefaults(0.002), "xD": NoiseDefaults(1e-3),
                  "xB": NoiseDefaults(1e-3), **{n: NoiseDefaults(sigma_rel=0.005) for n in ("L", "V", "D", "B")}},
    "HighPurityColumn": {"F": NoiseDefaults(0.5), "z": NoiseDefaults(0.001, dead_time=300.0),
                         "xD": NoiseDefaults(1e-4, dead_time=300.0), "xB": NoiseDefaults(1e-4, dead_time=300.0),
                         **{n: NoiseDefaults(sigma_rel=0.001) for n in ("L", "V", "D", "B")}},
}


def instrument_start_values(column: str, seed: int, channels: Sequence[str] = ("xD", "xB", "F", "z"),
                            alpha: float = 0.5, interval: float = 60.0) -> Dict[str, float]:
    """Start values of an Instruments FMU measuring `channels` (default build: 4 channels)."""
    values: Dict[str, float] = {"seed": seed}
    for i, name in enumerate(channels, start=1):
        n = NOISE[column][name]
        values.update({f"sigma[{i}]": n.sigma, f"sigmaRel[{i}]": n.sigma_rel,
                       f"deadTime[{i}]": n.dead_time, f"alpha[{i}]": alpha, f"interval[{i}]": interval})
    return values


def filtered_noise_std(sigma: float, alpha: float) -> float:
    """Stationary std of white noise sigma after y += alpha (x - y): sigma sqrt(alpha / (2 - alpha))."""
    return sigma * math.sqrt(alpha / (2.0 - alpha))


def channel_names(names: Iterable[str], prefix: str = "y") -> Dict[str, str]:
    return {n: f"{prefix}[{i}]" for i, n in enumerate(names, start=1)}
