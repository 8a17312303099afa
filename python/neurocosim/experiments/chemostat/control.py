"""The bioprocess chapter's control experiments (S2, chemostat example, Figs 18–20) as SSP systems, the
Ziegler–Nichols tuning of the parallel PID, and `neurocosim reproduce chemostat`.

    reference (Schedule1x256: steps or ramps) ──▶ controller.S_ref            (r(t+1))
    feed (Schedule, channel 1) ─────────────────▶ chemostat.S_feed             (the step disturbance)
    controller.D ──▶ chemostat ──▶ analyzer (Instruments, 0.1-min samples) ──▶ controller.S   (y(t))

The controller is `NARX_Chemostat` in one of three structures (S2 Figs. 14–16): `direct` inverse,
`PID` (inverse + parallel PID, Ziegler–Nichols), `IMC` (forward net in parallel, filtered
model–plant difference fed back to the reference). Every test starts at the plant's steady state for
S = s̄ = 1 g/L (D 0.25 min⁻¹; 0.2 min⁻¹ for the Mismatch plant), the controller from D 0.25 min⁻¹. Timelines (docs/sources.md D13; minutes, the FMUs count seconds):

* SineA–SineD (Fig 18): r = s̄ + 0.2 s̄ sin(2π f t), f = 0.0125, 0.025, 0.2, 0.1 min⁻¹ (the printed
  order, C 0.2 and D 0.1), over two periods and at least 40 min;
* Pulses (Fig 19): square pulses ±30 % of s̄, 20 min each: 1.3, 0.7, 1.3, 0.7 g/L from 5 min, 1.0
  from 85 min, 100 min;
* FeedStep (Fig 20 a): r = s̄; the feed substrate steps 10 → 7 g/L at 20 min (an unmeasured
  environmental disturbance, n2), 60 min;
* Noise (Fig 20 b): the Pulses reference with 7.5 % relative Gaussian noise on the S measurement
  (σ = 0.075·S, seeded);
* Mismatch: the Pulses reference on a plant with μ_M 20 % below the nets' (0.4 min⁻¹: an internal
  process change the nets never saw, n1/n3).

Tracking ISE per run (g²/L²·min): Σ (S − r)² Δt over the run, the true S (the measurement noise is
the analyzer's, not the controller's error), r(t_k) against S(t_k). `neurocosim reproduce chemostat`
prints it per test and structure with the IMC/direct and PID/direct ratios.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from ...fmubuild.narx_fmu import CHEMOSTAT
from ...environment import Channel
from ...plants.chemostat import ChemostatData, steady_state
from ...resources import shown
from ...ssp.model import DefaultExperiment, System, SystemDescription
from .identification import NOISE_REL, SAMPLE_MIN, SAMPLE_S, SCHEDULE_VARIANT
from ..common.narx_loop import narx_loop
from ..common.ssp_files import SSP_DIR, dist_fmus, write_systems

S_BAR = 1.0                         # g/L, nominal substrate (docs/sources.md D13)
SEED = 1400
CONTROLLER = CHEMOSTAT.identifier
STRUCTURES = ("direct", "PID", "IMC")
TUNING_FILE = SSP_DIR / "tuning" / f"{CONTROLLER}.json"
PLANT_MU_MAX = 0.5                  # 1/min, the identification's plant


@dataclass(frozen=True)
class ChemostatTest:
    name: str
    description: str
    figure: str
    stop_min: float
    times_min: Tuple[float, ...]           # reference breakpoints
    values: Tuple[float, ...]              # g/L
    ramp: bool
    feed: Tuple[Tuple[float, float], ...] = ((0.0, 10.0),)   # (min, g/L) held
    noise_rel: float = 0.0
    mu_max: float = PLANT_MU_MAX


def _sine(name: str, f: float) -> ChemostatTest:
    stop = max(2.0 / f, 40.0)
    t = np.linspace(0.0, stop, 256)
    return ChemostatTest(name, f"sine, f = {f:g} 1/min, amplitude 20 %", "Fig 18", stop, tuple(float(a) for a in t),
                         tuple(float(S_BAR * (1.0 + 0.2 * math.sin(2 * math.pi * f * a))) for a in t), True)


PULSE_TIMES = (0.0, 5.0, 25.0, 45.0, 65.0, 85.0)
PULSE_VALUES = tuple(S_BAR * v for v in (1.0, 1.3, 0.7, 1.3, 0.7, 1.0))
TESTS: Dict[str, ChemostatTest] = {
    "SineA": _sine("SineA", 0.0125), "SineB": _sine("SineB", 0.025),
    "SineC": _sine("SineC", 0.2), "SineD": _sine("SineD", 0.1),
    "Pulses": ChemostatTest("Pulses", "square pulses +-30 %, 20 min", "Fig 19", 100.0, PULSE_TIMES, PULSE_VALUES,
                            False),
    "FeedStep": ChemostatTest("FeedStep", "feed substrate 10 -> 7 g/L at 20 min, r = 1 g/L", "Fig 20", 60.0,
                              (0.0,), (S_BAR,), False, ((0.0, 10.0), (20.0, 7.0))),
    "Noise": ChemostatTest("Noise", f"square pulses, {100 * NOISE_REL:g} % measurement noise", "Fig 20", 100.0,
                           PULSE_TIMES, PULSE_VALUES, False, noise_rel=NOISE_REL),
    "Mismatch": ChemostatTest("Mismatch", "square pulses, plant mu_max 0.4 1/min (nets: 0.5)", "-", 100.0,
                              PULSE_TIMES, PULSE_VALUES, False, mu_max=0.4),
}


def system_name(test: str, structure: str) -> str:
    return f"Chemostat_{test}_{structure}"


def load_tuning(path: Path = TUNING_FILE) -> Dict[str, float]:
    """Kp (1/min per g/L), Ti, Td (s) of the recorded Ziegler–Nichols tuning."""
    from ..common.ziegler_nichols import load

    return load(path, f"neurocosim tune --controller {CONTROLLER}")


def controller_values(structure: str, tuning: Optional[Dict[str, float]] = None) -> Dict[str, float]:
    if structure == "direct":
        return {}
    if structure == "PID":
        return {"withPID": True, **(tuning if tuning is not None else load_tuning())}
    if structure == "IMC":
        return {"withIMC": True}
    raise ValueError(f"structure must be one of {STRUCTURES}, not {structure!r}")


def chemostat_system(test: str, structure: str, tuning: Optional[Dict[str, float]] = None,
                     definition: Optional[ChemostatTest] = None) -> SystemDescription:
    """The SSP of test `test` (of TESTS, or `definition` under that name) with one structure."""
    tt = definition or TESTS[test]
    ref = Channel([60.0 * t for t in tt.times_min], list(tt.values), 1 if tt.ramp else 0).schedule_values()
    feed = Channel([60.0 * t for t, _ in tt.feed], [v for _, v in tt.feed]).schedule_values()
    seed = SEED + (list(TESTS).index(test) if test in TESTS else len(TESTS))
    analyzer = {"seed": seed, "sigma[1]": 0.0, "sigmaRel[1]": tt.noise_rel, "alpha[1]": 1.0,
                "interval[1]": SAMPLE_S, "deadTime[1]": 0.0}
    # the plant starts at its steady state for S = s̄ (D = μ_M s̄ / (K_s + s̄): 0.25 1/min for the nets' μ_M),
    # whatever D the controller gives at t = 0
    data = ChemostatData(mu_max=tt.mu_max)
    x0, s0, p0 = steady_state(data, tt.mu_max * S_BAR / (data.K_s + S_BAR), tt.feed[0][1])
    plant = {"mu_max": tt.mu_max, "initSteady": False, "X_start": x0, "S_start": s0, "P_start": p0}
    components, connections = narx_loop(CHEMOSTAT, ("chemostat", "Chemostat", plant), ("feed", "S_feed", feed),
                                        ("analyzer", analyzer), ref, controller_values(structure, tuning))
    name = system_name(test, structure)
    noise = f"{100 * tt.noise_rel:g} % relative noise (seed {seed})" if tt.noise_rel else "no measurement noise"
    system = System(name, elements=components, connections=connections,
                    description=f"S2 chemostat test {test} ({tt.description}) with the {structure} structure; from the "
                                f"nominal steady state, {noise}, sampling {SAMPLE_MIN:g} min")
    return SystemDescription(name, system, default_experiment=DefaultExperiment(0.0, 60.0 * tt.stop_min),
                             meta={"generationTool": "neurocosim make-ssps"})


def all_chemostat_tests() -> List[Tuple[str, str]]:
    return [(t, s) for t in TESTS for s in STRUCTURES]


FMU_NAMES = (SCHEDULE_VARIANT, "Schedule", CONTROLLER, "Chemostat", "Instruments")


def chemostat_fmus(controller: Optional[Path] = None) -> Dict[str, str]:
    """{archive path: FMU file} of the tests' FMUs (the built ones), optionally another NARX_Chemostat build."""
    fmus = dist_fmus(FMU_NAMES)
    if controller is not None:
        fmus[f"resources/{CONTROLLER}.fmu"] = str(controller)
    return fmus


def write_chemostat_ssps(out_dir: Path, pack: bool = True, controller: Optional[Path] = None,
                         tuning_file: Path = TUNING_FILE) -> List[Path]:
    fmus = chemostat_fmus(controller)
    tuning = load_tuning(tuning_file)
    return write_systems([(chemostat_system(t, s, tuning), fmus) for t, s in all_chemostat_tests()], out_dir, pack)


RECORD = ["reference.y[1]", "chemostat.S", "analyzer.y[1]", "controller.D", "controller.D_nn", "chemostat.X",
          "chemostat.P", "feed.y[1]", "controller.S_model", "controller.d_hat"]


def run_chemostat_test(ssp: Path, algorithm: str = "gauss-seidel") -> np.ndarray:
    from ...master import SimulationError, simulate_ssp

    try:
        return simulate_ssp(str(ssp), step_size=SAMPLE_S, output=RECORD, algorithm=algorithm)
    except SimulationError as exc:                  # keep what was recorded
        return exc.result


def tracking_ise(r: np.ndarray) -> float:
    """Σ (S − r)² Δt (g²/L²·min) over the recorded run."""
    e = np.asarray(r["chemostat.S"]) - np.asarray(r["reference.y[1]"])
    return float(np.sum(e[1:] ** 2) * SAMPLE_MIN)


def metrics(r: np.ndarray) -> Dict[str, float]:
    """ISE, IAE (g/L·min), D travel Σ|ΔD| (1/min), and the final offset: mean |S − r| (g/L) over
    the last 5 min, where every test holds its reference."""
    D = np.asarray(r["controller.D"])
    e = np.asarray(r["chemostat.S"]) - np.asarray(r["reference.y[1]"])
    t = np.asarray(r["time"]) / 60.0
    return {"ise": tracking_ise(r), "iae": float(np.sum(np.abs(e[1:])) * SAMPLE_MIN),
            "travel": float(np.sum(np.abs(np.diff(D)))), "final_offset": float(np.mean(np.abs(e[t >= t[-1] - 5.0])))}


# ---------------------------------------------------------------------------------------------
# Ziegler–Nichols tuning of the parallel PID (S2 Fig. 15: "tuned by Ziegler–Nichols around a working point")

def _p_only_run(ssp_dir: Path, kp: float, minutes: float = 30.0, controller: Optional[Path] = None) -> np.ndarray:
    """The inverse + P loop (Ti → ∞) at the working point after a small reference step."""
    from ...master import simulate_ssp
    from ...ssp import save_ssp

    tt = ChemostatTest("ZN", "working point", "-", minutes, (0.0, 1.0), (S_BAR, (1.0 + STEP) * S_BAR), False)
    sd = chemostat_system("ZN", "PID", {"Kp": kp, "Ti": 1e12, "Td": 0.0}, definition=tt)
    fmus = chemostat_fmus(controller)
    path = save_ssp(sd, ssp_dir / f"zn_{kp:.6g}.ssp", resources=fmus)
    return simulate_ssp(str(path), step_size=SAMPLE_S, output=["chemostat.S", "controller.D"])


STEP = 0.01            # relative reference step of the ultimate-gain runs (small: D stays off its limits)


def ziegler_nichols(work_dir: Path, echo: Callable[[str], None] = print,
                    controller: Optional[Path] = None) -> Dict[str, object]:
    """Ku, Pu of the inverse + P loop at S 1 -> 1.01 g/L and the classic ZN PID (experiments.common.ziegler_nichols)."""
    from ..common import ziegler_nichols as zn

    work_dir.mkdir(parents=True, exist_ok=True)
    return zn.tune(lambda kp: np.asarray(_p_only_run(work_dir, kp, controller=controller)["chemostat.S"]), SAMPLE_S, 0.05,
                   "(1/min)/(g/L)", echo)


def tune_chemostat(out: Path, echo: Callable[[str], None] = print, controller: Optional[Path] = None,
                   nets: str = "fmus/models/Chemostat/{inverse,forward}.onnx") -> Path:
    import tempfile

    from ..common import ziegler_nichols as zn

    with tempfile.TemporaryDirectory() as tmp:
        result = ziegler_nichols(Path(tmp), echo, controller)
    return zn.record(out, CONTROLLER, "Ziegler-Nichols ultimate gain of the inverse + P loop (Ti infinite) at the "
                     "working point S 1 -> 1.01 g/L, D 0.25 1/min: Kp raised by 1.25x until the oscillation no longer "
                     "decays, then bisection; classic PID rule Kp = 0.6 Ku, Ti = Pu/2, Td = Pu/8 (experiments/common/ziegler_nichols.py)",
                     nets, result, echo)


# ---------------------------------------------------------------------------------------------


def report_lines(results: Dict[Tuple[str, str], Dict[str, float]], tuning: Dict[str, float],
                 tuning_file: Path = TUNING_FILE) -> List[str]:
    lines = ["# Chemostat control tests (generated by `neurocosim reproduce chemostat`)", "",
             "Tracking ISE Σ(S − r)²Δt in (g/L)²·min on the true S; D travel Σ|ΔD| in 1/min. "
             f"PID: Ziegler–Nichols Kp {tuning['Kp']:.3g} (1/min)/(g/L), Ti {tuning['Ti']:.3g} s, Td {tuning['Td']:.3g} s "
             f"({shown(tuning_file)}). IMC filter τ {CHEMOSTAT.tau_filter:g} s.", "",
             "| test | figure | ISE direct | ISE PID | ISE IMC | IMC / direct | PID / direct | travel direct / PID / IMC "
             "| final offset direct / PID / IMC (g/L) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for test, tt in TESTS.items():
        m = {s: results[(test, s)] for s in STRUCTURES}
        ratio = lambda s: m[s]["ise"] / m["direct"]["ise"] if m["direct"]["ise"] > 0 else float("nan")
        lines.append(f"| {test}: {tt.description} | {tt.figure} | {m['direct']['ise']:.3g} | {m['PID']['ise']:.3g} | "
                     f"{m['IMC']['ise']:.3g} | {ratio('IMC'):.3g} | {ratio('PID'):.3g} | "
                     f"{m['direct']['travel']:.3g} / {m['PID']['travel']:.3g} / {m['IMC']['travel']:.3g} | "
                     f"{m['direct']['final_offset']:.2g} / {m['PID']['final_offset']:.2g} / "
                     f"{m['IMC']['final_offset']:.2g} |")
    lines += ["", "Claim of the chapter (S2 Figs. 16, 20): IMC rejects disturbances and noise that direct inverse "
              "control cannot."]
    for test in ("FeedStep", "Noise", "Mismatch"):
        d, i = results[(test, "direct")], results[(test, "IMC")]
        r = i["ise"] / d["ise"]
        lines.append(f"* {test} ({TESTS[test].description}): IMC / direct ISE = {r:.3g}, IAE {i['iae'] / d['iae']:.3g}, "
                     f"D travel {i['travel'] / d['travel']:.3g}, final offset {d['final_offset']:.2g} -> "
                     f"{i['final_offset']:.2g} g/L: {'holds' if r < 1.0 else 'does not hold'}")
    return lines
