"""Open-loop characterisation of the column FMUs (S1 §4.3–4.4).

Steady-state gains of ± steps in L, V, F, z (Tables 4.1/4.2), FOPDT fits of the step responses
(Tables 4.3/4.4), the RGA from the average gains (Tables 4.5/4.6) and the lab worked example,
each printed beside the published value; figures in the layout of Figs. 4.2–4.9.
The plants run deterministically (no drift or noise): the gains are those of the model itself.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from scipy.optimize import least_squares

from ...fmubuild.fmu_builder import DIST_DIR
from ...fmu_session import FmuSession, run_schedule
from ...plants.column import COLUMNS, ColumnData
from ...plants.steady import reflux_and_boilup_for
from . import published
from .sensitivity import rga_lambda11, sensitivity_table

HOUR = 3600.0
# how long each step response is recorded for the FOPDT fit (h): several slowest time constants
FIT_HORIZON_H = {"LabColumn": 6.0, "HighPurityColumn": 40.0}
# docs/sources.md D9 timeline: base, "+" step, base, "−" step, base — 10 h each
PHASE_H = 10.0


@dataclass
class Fopdt:
    K: float        # gain, mf per input unit
    tau: float      # time constant, h
    theta: float    # dead time, h
    rms: float      # fit residual, mf


@dataclass
class StepTest:
    input: str
    sign: int
    du: float
    xD: float       # new steady state
    xB: float
    K_xD: float     # (x_BC − x_step)/(u_BC − u_step)
    K_xB: float
    fit_xD: Fopdt
    fit_xB: Fopdt


def fmu_path(name: str, fmi_version: int = 2) -> Path:
    path = DIST_DIR / f"fmi{fmi_version}" / f"{name}.fmu"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `neurocosim build` first")
    return path


def steady_state(path: Path, inputs: Mapping[str, float]) -> Dict[str, float]:
    """The FMU's own steady state for constant `inputs` (it solves it at initialization)."""
    with FmuSession(path) as s:
        s.initialize(inputs)
        xD, xB, D, B = s.get("xD", "xB", "D", "B")
    return {"xD": xD, "xB": xB, "D": D, "B": B}


def fit_fopdt(t_h: np.ndarray, dy: np.ndarray, du: float) -> Fopdt:
    """Least-squares fit of dy(t) = K·du·(1 − exp(−(t − θ)/τ)) for t > θ (else 0)."""
    final = dy[-1]
    target = 0.632 * final
    crossed = np.nonzero(np.abs(dy) >= abs(target))[0]
    tau0 = max(t_h[crossed[0]] if crossed.size else t_h[-1] / 3, 1e-3)
    scale = max(abs(final), 1e-15)

    def model(p: np.ndarray) -> np.ndarray:
        K, tau, theta = p
        s = np.clip(t_h - theta, 0.0, None)
        return K * du * (1.0 - np.exp(-s / tau))

    res = least_squares(lambda p: (model(p) - dy) / scale, x0=[final / du, tau0, 0.01 * t_h[-1]],
                        bounds=([-np.inf, 1e-4, 0.0], [np.inf, 10 * t_h[-1], 0.5 * t_h[-1]]),
                        x_scale=[abs(final / du) or 1.0, tau0, 0.1])
    K, tau, theta = res.x
    return Fopdt(float(K), float(tau), float(theta), float(np.sqrt(np.mean((model(res.x) - dy) ** 2))))


def step_test(col: ColumnData, path: Path, name: str, sign: int, base: Dict[str, float]) -> StepTest:
    inputs = col.inputs
    u0 = inputs[name]
    u1 = u0 * (1.0 + sign * col.step_fraction)
    after = steady_state(path, {**inputs, name: u1})
    horizon = FIT_HORIZON_H[col.name] * HOUR
    rec = run_schedule(path, horizon, 60.0, [(0.0, {name: u1})], start_values=inputs)
    t_h = rec["time"] / HOUR
    du = u1 - u0
    return StepTest(
        input=name, sign=sign, du=du, xD=after["xD"], xB=after["xB"],
        K_xD=(base["xD"] - after["xD"]) / (u0 - u1), K_xB=(base["xB"] - after["xB"]) / (u0 - u1),
        fit_xD=fit_fopdt(t_h, rec["xD"] - rec["xD"][0], du),
        fit_xB=fit_fopdt(t_h, rec["xB"] - rec["xB"][0], du))


@dataclass
class Characterisation:
    column: str
    eta: float
    base: Dict[str, float]
    steps: List[StepTest]
    L: float
    V: float
    label: str = ""

    def test(self, name: str, sign: int) -> StepTest:
        return next(s for s in self.steps if s.input == name and s.sign == sign)

    def average_gain(self, name: str, output: str) -> float:
        return 0.5 * (getattr(self.test(name, 1), f"K_{output}") + getattr(self.test(name, -1), f"K_{output}"))

    def average_fit(self, name: str, output: str) -> Fopdt:
        a, b = getattr(self.test(name, 1), f"fit_{output}"), getattr(self.test(name, -1), f"fit_{output}")
        return Fopdt(*(0.5 * (getattr(a, f) + getattr(b, f)) for f in ("K", "tau", "theta", "rms")))

    def rga(self) -> float:
        return rga_lambda11(self.average_gain("L", "xD"), self.average_gain("V", "xD"),
                            self.average_gain("L", "xB"), self.average_gain("V", "xB"))


def characterise(col: ColumnData, path: Path, label: str = "") -> Characterisation:
    base = steady_state(path, col.inputs)
    steps = [step_test(col, path, name, sign, base) for name in published.INPUTS for sign in (1, -1)]
    return Characterisation(col.name, col.eta, base, steps, col.L, col.V, label)


# Open-loop base cases per column: (label, target product compositions or None for Table 3.1 L, V).
# The lab source states its base L, V (worked example, §4.4). For the high-purity column the
# source's dynamic base sits at about xD = 0.999 (S1 Figs. 4.6–4.9 and Table 4.2), which this
# model reaches at slightly different L, V than the CAD values of Table 3.1; the gains of a
# high-purity column depend strongly on that base purity, so both bases are reported.
BASE_CASES: Dict[str, List[Tuple[str, Optional[Tuple[float, float]]]]] = {
    "LabColumn": [("Table 3.1 L, V (the base of the worked example)", None)],
    "HighPurityColumn": [("L, V that give the Table 3.1 compositions xD = 0.999, xB = 0.001", (0.999, 0.001)),
                         ("Table 3.1 L, V", None)],
}


def base_case(col: ColumnData, target: Optional[Tuple[float, float]]) -> ColumnData:
    if target is None:
        return col
    lv = reflux_and_boilup_for(col, *target)
    # 10 significant digits: the solve's last bits differ between machines, and the committed
    # SSDs written from this base case must not
    return dataclasses.replace(col, L=float(f"{lv['L']:.10g}"), V=float(f"{lv['V']:.10g}"))


# ---------------------------------------------------------------------------------- reporting
def _g(v: Optional[float]) -> str:
    return "–" if v is None else f"{v:.3g}"


def _pct(ours: float, ref: float) -> str:
    return f"{100.0 * (ours - ref) / abs(ref):+.0f} %"


def gains_table(ch: Characterisation) -> Tuple[str, List[str]]:
    """Markdown table of Tables 4.1/4.2 (ours | published) and the list of findings."""
    pub = published.STEADY_STATE_GAINS[ch.column]
    lines = ["| input | output | K (+) ours | K (+) pub. | K (−) ours | K (−) pub. | K ave ours | K ave pub. | ave deviation | signs | ± asymmetry |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    outside = []
    for name in published.INPUTS:
        for out, offset in (("xB", 0), ("xD", 3)):
            kp, km = getattr(ch.test(name, 1), f"K_{out}"), getattr(ch.test(name, -1), f"K_{out}")
            ave = 0.5 * (kp + km)
            pp, pm, pa = pub[name][offset:offset + 3]
            signs_ok = np.sign(kp) == np.sign(pp) and np.sign(km) == np.sign(pm)
            asym_ok = (abs(kp) > abs(km)) == (abs(pp) > abs(pm))
            dev = (ave - pa) / abs(pa)
            if abs(dev) > 0.30:
                note = ""
                k43 = published.FOPDT[ch.column][name][out][0]
                if abs(k43 - pa) > 0.30 * abs(pa):       # the source's two tables disagree on this gain
                    note = (f"; the source's own FOPDT table gives {k43:g} for it, ours "
                            f"{100 * (ave - k43) / abs(k43):+.0f} % from that")
                outside.append(f"K_{out},{name} average {ave:.3g} vs {pa:.3g} ({100 * dev:+.0f} %{note})")
            lines.append(f"| {name} | {out} | {kp:.3g} | {pp:.3g} | {km:.3g} | {pm:.3g} | {ave:.3g} | {pa:.3g} | "
                         f"{100 * dev:+.0f} % | {'ok' if signs_ok else 'WRONG'} | {'same' if asym_ok else 'REVERSED'} |")
    return "\n".join(lines), outside


def fopdt_table(ch: Characterisation) -> str:
    pub = published.FOPDT[ch.column]
    lines = ["| input | output | K ours | K pub. | τ ours (h) | τ pub. (h) | θ ours (h) | θ pub. (h) | τ(+) / τ(−) ours (h) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in published.INPUTS:
        for out in ("xB", "xD"):
            f = ch.average_fit(name, out)
            K, tau, theta = pub[name][out]
            tp, tm = getattr(ch.test(name, 1), f"fit_{out}").tau, getattr(ch.test(name, -1), f"fit_{out}").tau
            lines.append(f"| {name} | {out} | {f.K:.3g} | {K:.3g} | {f.tau:.3g} | {tau:.3g} | {f.theta:.3g} | "
                         f"{_g(theta)} | {tp:.3g} / {tm:.3g} |")
    return "\n".join(lines)


def rga_table(ch: Characterisation) -> str:
    lam, ref = ch.rga(), published.RGA_LAMBDA11[ch.column]
    return ("| | λ(xD,L) = λ(xB,V) | λ(xD,V) = λ(xB,L) |\n|---|---|---|\n"
            f"| ours | {lam:.4g} | {1 - lam:.4g} |\n| published | {ref:.4g} | {1 - ref:.4g} |\n"
            f"| deviation of λ11 | {_pct(lam, ref)} | |")


def worked_example_table(ch: Characterisation) -> str:
    we = published.WORKED_EXAMPLE
    p, m = ch.test("V", 1), ch.test("V", -1)
    return ("| | base xD | xD at +10 % V | K (+) | xD at −10 % V | K (−) |\n|---|---|---|---|---|---|\n"
            f"| ours | {ch.base['xD']:.5f} | {p.xD:.5f} | {p.K_xD:.4f} | {m.xD:.5f} | {m.K_xD:.4f} |\n"
            f"| published (§4.4) | {we['xD_base']:.5f} | {we['plus']['xD']:.5f} | {we['plus']['K']:.4f} | "
            f"{we['minus']['xD']:.5f} | {we['minus']['K']:.4f} |")


def report(ch: Characterisation) -> str:
    col = COLUMNS[ch.column]
    gains, outside = gains_table(ch)
    lam, ref = ch.rga(), published.RGA_LAMBDA11[ch.column]
    pct = int(round(100 * col.step_fraction))
    parts = [f"## {ch.column}: ±{pct} % steps, η = {ch.eta:.2f}, deterministic plant",
             f"Base case: {ch.label}.", "",
             f"Base steady state: xD = {ch.base['xD']:.6f}, xB = {ch.base['xB']:.6f}, "
             f"D = {ch.base['D']:.5g}, B = {ch.base['B']:.5g} lbmol/h "
             f"(F = {col.F:g}, z = {col.z:g}, L = {ch.L:.6g}, V = {ch.V:.6g} lbmol/h).",
             "", f"### Steady-state gains (Table {'4.1' if ch.column == 'LabColumn' else '4.2'})", "", gains, "",
             "Average gains outside ±30 %: " + ("; ".join(outside) if outside else "none") + ".", "",
             f"### FOPDT fits, average of the + and − step (Table {'4.3' if ch.column == 'LabColumn' else '4.4'})",
             "", fopdt_table(ch), "",
             f"### RGA from the average gains (Table {'4.5' if ch.column == 'LabColumn' else '4.6'})", "",
             rga_table(ch), "",
             f"λ11 within ±30 % of {ref:g}: {'yes' if abs(lam - ref) <= 0.3 * abs(ref) else 'NO'}."]
    if ch.column == "LabColumn":
        parts += ["", "### Worked example, boilup steps (§4.4)", "", worked_example_table(ch)]
        if ch.label == BASE_CASES["LabColumn"][0][0]:
            from .design_reconciliation import table_3_1_comparison

            parts += ["", "### Calibration and the design model", "",
                      f"The lab column's feed stage ({col.NF}), weir height ({col.hw:g} ft), tray area ({col.AT:g} ft²) "
                      f"and holdups (M_B {col.MB:g}, M_D {col.MD:.3g} lbmol) are NOT GIVEN in S1; they are the choice "
                      "of `neurocosim calibrate lab` on the published open-loop data above (S1 Tables 4.1, 4.3, 4.5, "
                      "§4.4): every candidate's score, the objective and the reason are in "
                      "[calibration.md](calibration.md).", "", table_3_1_comparison(col.NF), "",
                      "Why the lab column's Table 3.1 L, V cannot come from a 7-stage 75 % column (every reading of "
                      "the CAD column measured): [calibration.md](calibration.md), last section."]
    return "\n".join(parts) + "\n"


# ------------------------------------------------------------------------------------ figures
def timeline(col: ColumnData, path: Path, name: str) -> np.ndarray:
    """The Figs. 4.2–4.9 protocol: base, + step, base, − step, base, 10 h each (60 s samples)."""
    u0 = col.inputs[name]
    sched = [(PHASE_H * HOUR, {name: u0 * (1 + col.step_fraction)}), (2 * PHASE_H * HOUR, {name: u0}),
             (3 * PHASE_H * HOUR, {name: u0 * (1 - col.step_fraction)}), (4 * PHASE_H * HOUR, {name: u0})]
    return run_schedule(path, 5 * PHASE_H * HOUR, 60.0, sched, start_values=col.inputs,
                        outputs=("xD", "xB", name))


FIGURE_NUMBERS = {"LabColumn": {"V": "4.2", "L": "4.3", "F": "4.4", "z": "4.5"},
                  "HighPurityColumn": {"V": "4.6", "L": "4.7", "F": "4.8", "z": "4.9"}}
UNITS = {"L": "lbmol/h", "V": "lbmol/h", "F": "lbmol/h", "z": "mf"}


def plot_timelines(col: ColumnData, path: Path, out: Path) -> List[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for name in published.INPUTS:
        rec = timeline(col, path, name)
        t = rec["time"] / HOUR
        fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
        axes[0].plot(t, rec["xD"], color="tab:blue")
        axes[0].set_ylabel("xD (mf)")
        axes[1].plot(t, rec["xB"], color="tab:red")
        axes[1].set_ylabel("xB (mf)")
        axes[2].plot(t, rec[name], color="k")
        axes[2].set_ylabel(f"{name} ({UNITS[name]})")
        axes[2].set_xlabel("time (h)")
        pct = int(round(100 * col.step_fraction))
        fig.suptitle(f"Fig. {FIGURE_NUMBERS[col.name][name]} layout: {col.name}, ±{pct} % step in {name}")
        for ax in axes:
            ax.grid(alpha=0.3)
        fig.tight_layout()
        file = out / f"fig{FIGURE_NUMBERS[col.name][name].replace('.', '_')}_{col.name}_{name}.png"
        fig.savefig(file, dpi=110)
        plt.close(fig)
        files.append(file)
    return files


def run_fidelity(out: Path, columns: Optional[Sequence[str]] = None, fmi_version: int = 2,
                 plot: bool = True, echo: Callable[[str], None] = print) -> Dict[str, Characterisation]:
    """Characterise the columns, print the comparison, write report.md, results.json and figures."""
    out.mkdir(parents=True, exist_ok=True)
    results: Dict[str, Characterisation] = {}
    text = ["# Open-loop fidelity: our column FMUs beside the published Tables 4.1–4.6\n",
            "Generated by `neurocosim fidelity`. Gains: K = (x_BC − x_step)/(u_BC − u_step) between the "
            "steady states the FMU solves for the base and the stepped input; FOPDT: least-squares fit of "
            "K·Δu·(1 − e^(−(t−θ)/τ)) to the step response from the base steady state.\n"]
    for name in columns or list(COLUMNS):
        path = fmu_path(name, fmi_version)
        for k, (label, target) in enumerate(BASE_CASES[name]):
            col = base_case(COLUMNS[name], target)
            echo(f"characterising {name} ({path}), base case: {label} …")
            ch = characterise(col, path, label)
            results[f"{name} | {label}"] = ch
            section = report(ch)
            echo(section)
            text.append(section)
            if plot and k == 0:
                for f in plot_timelines(col, path, out):
                    echo(f"  wrote {f}")
        section = "\n### Sensitivity of the RGA (CasADi model, same equations, Table 3.1 L, V)\n\n" + \
            sensitivity_table(name)
        echo(section)
        text.append(section)
    (out / "report.md").write_text("\n".join(text))
    (out / "results.json").write_text(json.dumps({k: asdict(v) for k, v in results.items()}, indent=1))
    echo(f"wrote {out / 'report.md'}")
    return results
