"""`neurocosim identify chemostat`: NNARX identification of the chemostat (S2 chemostat example, Eqs. 40–41; docs/sources.md D13).

1. A pseudo-random dilution rate, random in amplitude (uniform in 0.15–0.35 min⁻¹, the D13
   range, below washout at 0.4545) and in hold time (uniform 1–8 min, whole samples; the
   minimum hold 1 min), seeded, drives the `Chemostat` FMU in co-simulation (our master,
   Gauss–Seidel): a `Schedule1x256` carries the levels, an `Instruments` block samples S every
   0.1 min twice — channel 1 noise-free, channel 2 with 7.5 % relative Gaussian noise (σ = 0.075·S,
   the noise level of the chapter's control test). 1000 samples: the first 500 train, the last 500
   validate.

   Deviation from the default of docs/sources.md D13 (binary levels 0.15 / 0.35): with two levels the inverse
   net's target D(k) takes only two values, and the steady dilution rates of the control tests
   (0.21–0.28 min⁻¹) would be extrapolations between them. An amplitude-modulated PRBS is the
   usual excitation for a nonlinear NARX model (Nørgaard et al. 2000, §2.2).
2. Forward NNARX ŝ(k) = NN[s(k−1), s(k−2), D(k−1), D(k−2)] and inverse D(k) = NN⁻¹[s(k+1), s(k),
   s(k−1), D(k−1)] (docs/sources.md D13), 6 tanh hidden neurons and a linear output each, trained
   by Levenberg–Marquardt (`nn.narx.train_marquardt`), once on the noise-free and once on the
   noisy data; validation statistics Eqs. 15–22 with the residual whiteness tests (the motor
   paper's, `nn.validation`) on both halves.
3. fmus/models/Chemostat/{forward,inverse}.onnx (noise-free data: the controllers' nets),
   {forward,inverse}_noisy.onnx, identification.csv and training.json; the report goes to
   docs/chemostat/identification.md with figures.

Time: the FMUs count seconds (FMI), the model and every number here minutes. Sampling
convention as in motor_identification: u[k] is held over (t_k, t_k+1], y[k] is read at t_k.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Dict, Optional, Tuple

import numpy as np

from ...fmubuild.fmu_builder import DIST_DIR
from ...environment import Channel
from ...nn.narx import FORWARD_INPUTS, INVERSE_INPUTS, forward_regressors, inverse_regressors, narx_net, train_marquardt
from ...nn.onnx_export import OnnxPredictor, save_onnx
from ...nn.validation import validation_summary
from ...resources import MODELS_DIR
from .settings import HIDDEN, N_TRAIN, N_VALIDATION, NOISE_REL, SAMPLE_MIN, SAMPLE_S, VALIDATION
from ..common.ssp_files import SCHEDULE_VARIANT

MODEL_DIR = MODELS_DIR / "Chemostat"                # the committed nets (read)
REPORT_DIR = Path("docs") / "chemostat"             # the committed report, in the checkout (--update-repo)
SEED = 1300
D_RANGE = (0.15, 0.35)               # 1/min, docs/sources.md D13 PRBS range (the nets' and controllers' D range)
HOLD_MIN = (1.0, 8.0)                # min
S_RANGE = (0.0, 3.0)                 # g/L: scaling range of the nets (s at D = 0.35 is 2.33 g/L)
LM = dict(restarts=10, max_iterations=200, init_range=0.5)
S_NOMINAL = 1.0                      # g/L
DATA_SETS = ("noise_free", "noisy")


def prbs(n_samples: int, seed: int = SEED) -> Tuple[np.ndarray, np.ndarray]:
    """Breakpoint times (s, multiples of the sample) and levels (1/min) of the excitation."""
    rng = np.random.default_rng(seed)
    times, levels, t = [0.0], [float(rng.uniform(*D_RANGE))], 0.0
    horizon = (n_samples + 2) * SAMPLE_S
    while True:
        t += max(1, round(rng.uniform(*HOLD_MIN) / SAMPLE_MIN)) * SAMPLE_S
        if t >= horizon:
            break
        times.append(t)
        levels.append(float(rng.uniform(*D_RANGE)))
    return np.array(times), np.array(levels)


def identification_system(times: np.ndarray, levels: np.ndarray, seed: int, dist: Path = DIST_DIR):
    from ...master import ComponentSpec, ConnectionSpec, SystemSpec

    fmi2 = dist / "fmi2"
    if len(times) > 256:
        raise ValueError(f"{len(times)} PRBS levels do not fit the {SCHEDULE_VARIANT} build (256)")
    schedule = Channel(list(times), list(levels)).schedule_values()
    instruments = {"seed": seed}
    for ch, rel in ((1, 0.0), (2, NOISE_REL)):
        instruments.update({f"sigma[{ch}]": 0.0, f"sigmaRel[{ch}]": rel, f"alpha[{ch}]": 1.0,
                            f"interval[{ch}]": SAMPLE_S, f"deadTime[{ch}]": 0.0})
    return SystemSpec("chemostat_identification", [
        ComponentSpec("prbs", str(fmi2 / f"{SCHEDULE_VARIANT}.fmu"), schedule),
        ComponentSpec("chemostat", str(fmi2 / "Chemostat.fmu"), {"D": float(levels[0])}),
        ComponentSpec("analyzer", str(fmi2 / "Instruments.fmu"), instruments),
    ], [ConnectionSpec("prbs", "y[1]", "chemostat", "D"), ConnectionSpec("chemostat", "S", "analyzer", "u[1]"),
        ConnectionSpec("chemostat", "S", "analyzer", "u[2]")])


def acquire(n_samples: int = N_TRAIN + N_VALIDATION, seed: int = SEED, dist: Path = DIST_DIR) -> Dict[str, np.ndarray]:
    """Run the experiment; time (min), D (1/min, DAQ convention), S noise-free and noisy (g/L)."""
    from ...master import simulate_system

    times, levels = prbs(n_samples, seed)
    system = identification_system(times, levels, seed + 1, dist)
    r = simulate_system(system, stop_time=(n_samples + 1) * SAMPLE_S, step_size=SAMPLE_S,
                        output=["prbs.y[1]", "analyzer.y[1]", "analyzer.y[2]", "chemostat.X"])
    u_rec = np.asarray(r["prbs.y[1]"])
    return {"time": np.asarray(r["time"])[:n_samples] / 60.0, "D": u_rec[1:n_samples + 1],
            "S": np.asarray(r["analyzer.y[1]"])[:n_samples], "S_noisy": np.asarray(r["analyzer.y[2]"])[:n_samples],
            "X": np.asarray(r["chemostat.X"])[:n_samples]}


def templates():
    forward = narx_net(FORWARD_INPUTS, ("g/L", "g/L", "1/min", "1/min"), [S_RANGE, S_RANGE, D_RANGE, D_RANGE],
                       "y", "g/L", S_RANGE, HIDDEN)
    inverse = narx_net(INVERSE_INPUTS, ("g/L", "g/L", "g/L", "1/min"), [S_RANGE, S_RANGE, S_RANGE, D_RANGE],
                       "u", "1/min", D_RANGE, HIDDEN)
    return {"forward": forward, "inverse": inverse}


def _scales(kind: str) -> Tuple[float, float]:
    """(residual unit, input unit) of the statistics: s̄ for s, the D range for D."""
    width = D_RANGE[1] - D_RANGE[0]
    return (S_NOMINAL, width) if kind == "forward" else (width, width)


def fit_nets(y: np.ndarray, u: np.ndarray, seed: int = SEED, echo: Callable[[str], None] = print,
             label: str = "") -> Dict[str, dict]:
    """Forward and inverse nets by LM on the first half of (y, u); statistics on both halves."""
    n = len(y) // 2
    halves = {"training": slice(0, n), "validation": slice(n, len(y))}
    out: Dict[str, dict] = {}
    for kind, template in templates().items():
        regress = forward_regressors if kind == "forward" else inverse_regressors
        sets = {k: regress(y[s], u[s]) for k, s in halves.items()}
        # the input the residual is correlated with: u(t−1) for the forward model, u(t) for the inverse
        aligned = {k: (u[s][1:-1] if kind == "forward" else u[s][:-2]) for k, s in halves.items()}
        net, res = train_marquardt(template, *sets["training"], seed=seed, **LM)
        e_unit, u_unit = _scales(kind)
        stats = {k: validation_summary((sets[k][1] - net.forward(sets[k][0])[:, 0]) / e_unit,
                                       (aligned[k] - D_RANGE[0]) / u_unit, **VALIDATION) for k in halves}
        out[kind] = {"net": net, "iterations": int(res.iterations), "stopped": str(res.message), "stats": stats,
                     "sets": sets}
        echo(f"  {label} {kind} 4-{HIDDEN}-1 LM: {res.iterations} iterations, S_N train "
             f"{stats['training']['S']:.3g} / validation {stats['validation']['S']:.3g}, M_N validation "
             f"{stats['validation']['M_percent']:.2f} %, residual autocorrelation inside 99 % "
             f"{100 * stats['validation']['auto_inside']:.0f} %")
    return out


def net_file(kind: str, data_set: str) -> str:
    return f"{kind}.onnx" if data_set == "noise_free" else f"{kind}_noisy.onnx"


def identify(out_dir: Path, report_dir: Optional[Path] = None, dist: Path = DIST_DIR,
             seed: int = SEED, echo: Callable[[str], None] = print) -> Dict[str, object]:
    data = acquire(seed=seed, dist=dist)
    echo(f"{len(data['S'])} samples at {SAMPLE_MIN:g} min: D {data['D'].min():.3f}-{data['D'].max():.3f} 1/min, "
         f"S {data['S'].min():.3f}-{data['S'].max():.3f} g/L, noisy channel sigma {100 * NOISE_REL:g} % of S")
    nets = {ds: fit_nets(data["S" if ds == "noise_free" else "S_noisy"], data["D"], seed, echo, ds)
            for ds in DATA_SETS}
    out_dir.mkdir(parents=True, exist_ok=True)
    np.savetxt(out_dir / "identification.csv",
               np.column_stack([data["time"], data["D"], data["S"], data["S_noisy"], data["X"]]), delimiter=",",
               header="time [min],D [1/min],S [g/L],S_noisy [g/L],X [g/L]", comments="", fmt="%.17g")
    summary: Dict[str, object] = {"sampling_time_min": SAMPLE_MIN, "seed": seed, "noise_rel": NOISE_REL,
                                  "n_train": N_TRAIN, "n_validation": N_VALIDATION, "D_range": D_RANGE,
                                  "hold_min": HOLD_MIN, "lm": LM, "validation_defaults": VALIDATION}
    for ds, models in nets.items():
        for kind, m in models.items():
            path = save_onnx(m["net"], out_dir / net_file(kind, ds),
                             {"model": f"NNARX {kind} 4-{HIDDEN}-1 of the chemostat (S2 Eqs. 40-41)",
                              "method": "levenberg-marquardt", "sampling_time_min": SAMPLE_MIN,
                              "data": f"identification.csv ({ds.replace('_', '-')})"})
            X = m["sets"]["validation"][0]
            parity = float(np.max(np.abs(OnnxPredictor(path).predict(X) - m["net"].forward(X))))
            summary[f"{kind}_{ds}"] = {
                "onnx": path.name, "onnx_vs_numpy_max_abs": parity, "iterations": m["iterations"],
                "stopped": m["stopped"],
                "stats": {k: {a: b for a, b in v.items() if not a.startswith("_")} for k, v in m["stats"].items()}}
    (out_dir / "training.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    if report_dir is not None:
        from .report import write_identification_report
        write_identification_report(data, nets, summary, report_dir)
        echo(f"report: {report_dir / 'identification.md'}")
    return {"data": data, "nets": nets, "summary": summary}
