"""Calibration of the lab column's NOT GIVEN geometry on the source's open-loop data.

The dissertation ([S1] Ramchandran 1994) states the lab column's stage count (7, §3.2), pressure,
thermal conditions and efficiency, but its feed stage (a lost cell of S1 Table 3.1) and every tray,
weir and holdup dimension are not given. This module scores candidate geometries against all the
published *open-loop* data of the lab column and picks the best:

* S1 Table 4.1: the ±10 % steady-state gains of L, V, F, z on x_D and x_B (16 numbers);
* S1 Table 4.3: the FOPDT time constants of the same steps (8 numbers, the average of + and −);
* S1 Table 4.5: the relative gain λ(x_D, L) of the L–V pairing;
* S1 §4.4: the worked example (base x_D at L 0.132, V 0.243, η 0.80 and the ±10 % V responses).

The closed-loop Tables 6.5–6.7 never enter: they measure the controllers, not the plant.

Objective (declared; smaller is better), every term a squared log ratio e = ln(ours / published):
    J = J_4.1 + J_4.3 + J_4.5 + J_4.4
    J_4.1 = mean of e² over the 16 gains, J_4.3 = mean of e² over the 8 time constants,
    J_4.5 = e² of λ11, J_4.4 = mean of [e²(K+), e²(K−), ((x_D,base − 0.87615) / 0.0330)²]
(0.0330 mf = the smaller of the two worked-example responses, so a base off by one whole response
counts like a factor e). A term whose sign disagrees with the source costs e = |ln|ours/pub|| +
ln 10: a wrong sign is worse than any magnitude error up to a factor 10.

The steady state of the model does not depend on the holdups (they cancel in the balances at
dM/dt = dx/dt = 0), so J_4.1, J_4.5 and J_4.4 depend on the feed stage alone and J_4.3 on the
geometry too; the search is a full grid (every candidate scored and listed). A geometry is only
admissible if the FMU's default integrator, explicit Euler at the default 0.5-s step (S1 §4.1), is
stable over the operating range: the largest stable Euler step, min over the Jacobian's eigenvalues
of −2·Re λ / |λ|², must exceed it at the base steady state and at the largest L, V of S1 Table 3.1's
normal operating range (where the weir crest is highest and the hydraulics fastest). The time constants see the tray holdup A_T·(h_w + h_ow), not A_T
and h_w apart, so many candidates score alike: those within TIE_BAND of the best J are taken as
equally good and the one nearest the previous default geometry (log distance in A_T, h_w, M_B) is
chosen — the smallest change that fits the data.
The drum holdup follows the reboiler's as M_D = M_B / 30 (S1 §3.2: the reboiler holds about 30 times
the condensate receiver); the weir length stays 0.2 ft (it sets the weir hydraulics, τ_h ≈ 1 s,
which none of the published numbers can see).
"""
from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Sequence, Tuple

import casadi as ca
import numpy as np

from ...plants.column import INPUT_NAMES, LAB, ColumnData, casadi_functions
from ...plants.steady import solve_steady_state
from ...steady.column import LAB as DESIGN_LAB
from . import published
from .open_loop import fit_fopdt
from .sensitivity import rga_lambda11

FEED_STAGES = (2, 3, 4, 5, 6)                        # every tray of the 7-stage column
TRAY_AREAS = (0.015, 0.02, 0.025, 0.03, 0.04)         # ft², tray liquid area A_T
WEIR_HEIGHTS = (0.0417, 0.0625, 0.0833, 0.104)        # ft (0.5, 0.75, 1, 1.25 in)
REBOILER_HOLDUPS = (0.03, 0.045, 0.06, 0.08, 0.1, 0.12)   # lbmol; drum = reboiler / 30
REBOILER_TO_DRUM = 30.0                               # S1 §3.2
HORIZON_H = 6.0                                       # step responses for the FOPDT fits, as `fidelity`
SAMPLE_H = 1.0 / 60.0                                 # 1-min samples, as `fidelity`
SIGN_PENALTY = math.log(10.0)
WORKED_EXAMPLE_SCALE = 0.0330                         # mf, |0.90910 − 0.87615|
EULER_STEP_S = 0.5                                    # the FMU's default dtInternal (lab)
RANGE_TOP = {"L": DESIGN_LAB.ranges["L"][1], "V": DESIGN_LAB.ranges["V"][1]}   # S1 Table 3.1, lbmol/h
TIE_BAND = 0.005                                      # ΔJ the published data cannot resolve (≈ 1 % rms in τ)
OUTPUTS = ("xB", "xD")


@dataclass(frozen=True)
class Geometry:
    """The lab column's NOT GIVEN dimensions: feed stage, tray area (ft²), weir height (ft), reboiler
    holdup (lbmol); the drum holdup is M_B / 30 and the weir length stays at LAB.lw."""

    NF: int
    AT: float
    hw: float
    MB: float

    @property
    def MD(self) -> float:
        return self.MB / REBOILER_TO_DRUM

    def column(self, base: ColumnData = LAB) -> ColumnData:
        return dataclasses.replace(base, NF=self.NF, AT=self.AT, hw=self.hw, MB=self.MB, MD=self.MD)

    def label(self) -> str:
        return f"NF {self.NF}, A_T {self.AT:g} ft², h_w {self.hw:g} ft, M_B {self.MB:g} / M_D {self.MD:.3g} lbmol"


@dataclass
class SteadyTerms:
    """Geometry-independent part: ± gains (Table 4.1 layout), λ11, worked example."""

    NF: int
    base: Dict[str, float]
    gains: Dict[Tuple[str, str, int], float]          # (input, output, sign) -> K
    xD_V: Dict[int, float]                            # x_D after ±10 % V (worked example)

    def average(self, u: str, out: str) -> float:
        return 0.5 * (self.gains[(u, out, 1)] + self.gains[(u, out, -1)])

    @property
    def lambda11(self) -> float:
        return rga_lambda11(self.average("L", "xD"), self.average("V", "xD"),
                            self.average("L", "xB"), self.average("V", "xB"))


@dataclass
class Candidate:
    geometry: Geometry
    steady: SteadyTerms
    tau: Dict[Tuple[str, str], float]                 # (input, output) -> average τ (h)
    euler_limit_s: float                              # largest stable explicit Euler step over the range (s)
    scores: Dict[str, float] = field(default_factory=dict)

    @property
    def admissible(self) -> bool:
        return self.euler_limit_s > EULER_STEP_S

    @property
    def total(self) -> float:
        return sum(self.scores.values())


def log_error(ours: float, pub: float) -> float:
    """e = ln(ours/pub), with the sign penalty when the signs disagree."""
    if ours == 0.0 or np.sign(ours) != np.sign(pub):
        return abs(math.log(max(abs(ours), 1e-12) / abs(pub))) + SIGN_PENALTY
    return math.log(ours / pub)


def steady_terms(NF: int, base: ColumnData = LAB) -> SteadyTerms:
    """Steady states of the CasADi plant model for the Table 4.1 steps at the S1 §4.4 base."""
    col = dataclasses.replace(base, NF=NF)
    x0 = solve_steady_state(col)
    b = {"xD": float(x0[col.N]), "xB": float(x0[0])}
    gains, xD_V = {}, {}
    for u in published.INPUTS:
        for sign in (1, -1):
            u1 = col.inputs[u] * (1 + sign * col.step_fraction)
            xs = solve_steady_state(col, {u: u1}, guess=x0)
            after = {"xD": float(xs[col.N]), "xB": float(xs[0])}
            for out in OUTPUTS:
                gains[(u, out, sign)] = (b[out] - after[out]) / (col.inputs[u] - u1)
            if u == "V":
                xD_V[sign] = after["xD"]
    return SteadyTerms(NF, b, gains, xD_V)


@lru_cache(maxsize=8)
def _integrator(NF: int) -> Tuple[ca.Function, ColumnData]:
    """CVODES over the plant's ODE (time in hours) on the 1-min grid; the geometry is a parameter."""
    col = dataclasses.replace(LAB, NF=NF)
    f = casadi_functions(col)["ode"]
    xs = ca.SX.sym("xs", col.nx)
    up = ca.SX.sym("up", len(INPUT_NAMES) + len(col.parameters))
    ode = f(xs, up[:len(INPUT_NAMES)], up[len(INPUT_NAMES):])
    grid = np.arange(SAMPLE_H, HORIZON_H + 1e-9, SAMPLE_H)
    return ca.integrator("steps", "cvodes", {"x": xs, "p": up, "ode": ode}, 0.0, grid,
                         {"abstol": 1e-12, "reltol": 1e-10}), col


@lru_cache(maxsize=8)
def _jacobian(NF: int) -> ca.Function:
    return casadi_functions(dataclasses.replace(LAB, NF=NF))["jacobian"]


def dynamic_terms(geometry: Geometry) -> Tuple[Dict[Tuple[str, str], float], float]:
    """Average FOPDT τ of the ± steps of L, V, F, z (as `neurocosim fidelity` fits them on the FMU),
    and the largest stable explicit Euler step (s) at the base and at the top of the operating range."""
    integrator, _ = _integrator(geometry.NF)
    col = geometry.column()
    x0 = solve_steady_state(col)
    p = list(col.parameters.values())
    t = np.arange(0.0, HORIZON_H + 1e-9, SAMPLE_H)
    taus: Dict[Tuple[str, str], List[float]] = {}
    for u in published.INPUTS:
        for sign in (1, -1):
            inputs = dict(col.inputs)
            inputs[u] *= 1 + sign * col.step_fraction
            X = np.hstack([x0[:, None], np.array(integrator(x0=x0, p=[inputs[n] for n in INPUT_NAMES] + p)["xf"])])
            du = inputs[u] - col.inputs[u]
            for out, k in (("xD", col.N), ("xB", 0)):
                taus.setdefault((u, out), []).append(fit_fopdt(t, X[k] - x0[k], du).tau)
    limit = min(euler_limit(col, x0, col.inputs),
                euler_limit(col, solve_steady_state(col, RANGE_TOP, guess=x0), {**col.inputs, **RANGE_TOP}))
    return {k: float(np.mean(v)) for k, v in taus.items()}, limit


def euler_limit(col: ColumnData, xs: np.ndarray, inputs: Dict[str, float]) -> float:
    """Largest explicit Euler step (s) stable for the linearisation at xs: min of −2 Re λ / |λ|²."""
    jac = np.array(_jacobian(col.NF)(xs, [inputs[n] for n in INPUT_NAMES], list(col.parameters.values())))
    eig = np.linalg.eigvals(jac) / 3600.0                # per second
    return float(np.min(-2.0 * eig.real / np.abs(eig) ** 2)) if np.all(eig.real < 0) else 0.0


def score(c: Candidate) -> Dict[str, float]:
    pub_gains = published.STEADY_STATE_GAINS["LabColumn"]
    offsets = {("xB", 1): 0, ("xB", -1): 1, ("xD", 1): 3, ("xD", -1): 4}
    g = [log_error(c.steady.gains[(u, out, s)], pub_gains[u][offsets[(out, s)]])
         for u in published.INPUTS for out in OUTPUTS for s in (1, -1)]
    pub_fopdt = published.FOPDT["LabColumn"]
    t = [log_error(c.tau[(u, out)], pub_fopdt[u][out][1]) for u in published.INPUTS for out in OUTPUTS]
    we = published.WORKED_EXAMPLE
    col = LAB
    k_plus = (c.steady.base["xD"] - c.steady.xD_V[1]) / (col.V - col.V * (1 + col.step_fraction))
    k_minus = (c.steady.base["xD"] - c.steady.xD_V[-1]) / (col.V - col.V * (1 - col.step_fraction))
    w = [log_error(k_plus, we["plus"]["K"]), log_error(k_minus, we["minus"]["K"]),
         (c.steady.base["xD"] - we["xD_base"]) / WORKED_EXAMPLE_SCALE]
    return {"J_4.1": float(np.mean(np.square(g))), "J_4.3": float(np.mean(np.square(t))),
            "J_4.5": log_error(c.steady.lambda11, published.RGA_LAMBDA11["LabColumn"]) ** 2,
            "J_4.4": float(np.mean(np.square(w)))}


def grid(feed_stages: Iterable[int] = FEED_STAGES, areas: Iterable[float] = TRAY_AREAS,
         weirs: Iterable[float] = WEIR_HEIGHTS, reboilers: Iterable[float] = REBOILER_HOLDUPS) -> List[Geometry]:
    return [Geometry(nf, at, hw, mb) for nf in feed_stages for at in areas for hw in weirs for mb in reboilers]


def evaluate(geometries: Sequence[Geometry], progress: Callable[[int, int], None] = lambda i, n: None) -> List[Candidate]:
    steady: Dict[int, SteadyTerms] = {}
    out = []
    for i, geo in enumerate(geometries):
        if geo.NF not in steady:
            steady[geo.NF] = steady_terms(geo.NF)
        tau, factor = dynamic_terms(geo)
        c = Candidate(geo, steady[geo.NF], tau, factor)
        c.scores = score(c)
        out.append(c)
        progress(i + 1, len(geometries))
    return out


PREVIOUS_DEFAULT = Geometry(4, 0.03, 0.0833, 0.045)    # the feed stage and geometry before this calibration


def _distance(g: Geometry, ref: Geometry = PREVIOUS_DEFAULT) -> float:
    return sum(math.log(a / b) ** 2 for a, b in ((g.AT, ref.AT), (g.hw, ref.hw), (g.MB, ref.MB)))


def choose(candidates: Sequence[Candidate]) -> Candidate:
    """The lowest J; within TIE_BAND of it, the geometry nearest the previous default."""
    admissible = [c for c in candidates if c.admissible]
    if not admissible:
        raise RuntimeError("no candidate geometry keeps explicit Euler stable at the default step")
    lowest = min(c.total for c in admissible)
    tied = [c for c in admissible if c.total <= lowest + TIE_BAND]
    return min(tied, key=lambda c: _distance(c.geometry))


# ------------------------------------------------------------------------------------ reporting
def _within(ours: float, pub: float, tol: float = 0.30) -> bool:
    return np.sign(ours) == np.sign(pub) and abs(ours - pub) <= tol * abs(pub)


def acceptance(s: SteadyTerms) -> Dict[str, bool]:
    """The issue's test: the four L/V average gains and λ11 within ±30 %, signs and ± asymmetry right."""
    pub = published.STEADY_STATE_GAINS["LabColumn"]
    ok = {}
    for u in ("L", "V"):
        for out, off in (("xB", 0), ("xD", 3)):
            kp, km = s.gains[(u, out, 1)], s.gains[(u, out, -1)]
            pp, pm, pa = pub[u][off:off + 3]
            ok[f"K_{out},{u}"] = (_within(s.average(u, out), pa) and np.sign(kp) == np.sign(pp)
                                  and np.sign(km) == np.sign(pm) and (abs(kp) > abs(km)) == (abs(pp) > abs(pm)))
    ok["λ11"] = _within(s.lambda11, published.RGA_LAMBDA11["LabColumn"])
    return ok


def feed_stage_table(candidates: Sequence[Candidate]) -> str:
    rows = ["| NF | base x_D | base x_B | K_xD,L | K_xD,V | K_xB,L | K_xB,V | λ11 | J_4.1 | J_4.5 | J_4.4 "
            "| best geometry | J_4.3 there | J total | L/V gains and λ11 within ±30 % |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    pub = published.STEADY_STATE_GAINS["LabColumn"]
    rows.append(f"| published | 0.87615 | – | {pub['L'][5]} | {pub['V'][5]} | {pub['L'][2]} | {pub['V'][2]} | "
                f"{published.RGA_LAMBDA11['LabColumn']} | | | | | | | |")
    for nf in sorted({c.geometry.NF for c in candidates}):
        group = [c for c in candidates if c.geometry.NF == nf]
        best = choose(group) if any(c.admissible for c in group) else min(group, key=lambda c: c.total)
        s = best.steady
        ok = acceptance(s)
        missed = [k for k, v in ok.items() if not v]
        rows.append(
            f"| {nf} | {s.base['xD']:.5f} | {s.base['xB']:.5f} | {s.average('L', 'xD'):.3f} | "
            f"{s.average('V', 'xD'):.3f} | {s.average('L', 'xB'):.3f} | {s.average('V', 'xB'):.3f} | "
            f"{s.lambda11:.3g} | {best.scores['J_4.1']:.3f} | {best.scores['J_4.5']:.3f} | "
            f"{best.scores['J_4.4']:.3f} | A_T {best.geometry.AT:g}, h_w {best.geometry.hw:g}, "
            f"M_B {best.geometry.MB:g} | {best.scores['J_4.3']:.3f} | **{best.total:.3f}** | "
            f"{'all' if not missed else 'no: ' + ', '.join(missed)} |")
    return "\n".join(rows)


def candidate_table(candidates: Sequence[Candidate], nf: int) -> str:
    pub = published.FOPDT["LabColumn"]
    keys = [(u, out) for u in published.INPUTS for out in OUTPUTS]
    head = " | ".join(f"τ {out},{u}" for u, out in keys)
    rows = [f"| A_T (ft²) | h_w (ft) | M_B (lbmol) | {head} | stable Euler step up to (s) | J_4.3 | J total |",
            "|" + "---|" * (len(keys) + 6),
            "| published | | | " + " | ".join(f"{pub[u][out][1]:g}" for u, out in keys) + " | | | |"]
    group = sorted((c for c in candidates if c.geometry.NF == nf), key=lambda c: c.total)
    for c in group:
        g = c.geometry
        stab = f"{c.euler_limit_s:.2f}" + ("" if c.admissible else " (not admissible)")
        rows.append(f"| {g.AT:g} | {g.hw:g} | {g.MB:g} | " + " | ".join(f"{c.tau[k]:.3f}" for k in keys)
                    + f" | {stab} | {c.scores['J_4.3']:.3f} | {c.total:.3f} |")
    return "\n".join(rows)


def gains_detail(s: SteadyTerms) -> str:
    pub = published.STEADY_STATE_GAINS["LabColumn"]
    rows = ["| input | output | K (+) ours / pub. | K (−) ours / pub. | K ave ours / pub. | deviation of ave |",
            "|---|---|---|---|---|---|"]
    for u in published.INPUTS:
        for out, off in (("xB", 0), ("xD", 3)):
            pp, pm, pa = pub[u][off:off + 3]
            a = s.average(u, out)
            rows.append(f"| {u} | {out} | {s.gains[(u, out, 1)]:.3g} / {pp:g} | {s.gains[(u, out, -1)]:.3g} / {pm:g} | "
                        f"{a:.3g} / {pa:g} | {100 * (a - pa) / abs(pa):+.0f} % |")
    return "\n".join(rows)


def write_csv(candidates: Sequence[Candidate], path: Path) -> None:
    keys = [(u, out) for u in published.INPUTS for out in OUTPUTS]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["NF", "AT_ft2", "hw_ft", "MB_lbmol", "MD_lbmol", *[f"tau_{o}_{u}_h" for u, o in keys],
                    "lambda11", "euler_limit_s", "J_4.1", "J_4.3", "J_4.5", "J_4.4", "J_total"])
        for c in candidates:
            g = c.geometry
            w.writerow([g.NF, g.AT, g.hw, g.MB, g.MD, *[f"{c.tau[k]:.5g}" for k in keys],
                        f"{c.steady.lambda11:.5g}", f"{c.euler_limit_s:.5g}",
                        *[f"{c.scores[k]:.5g}" for k in ("J_4.1", "J_4.3", "J_4.5", "J_4.4")], f"{c.total:.5g}"])


def reason(best: Candidate, candidates: Sequence[Candidate]) -> str:
    by_nf = {}
    for c in candidates:
        if c.admissible and (c.geometry.NF not in by_nf or c.total < by_nf[c.geometry.NF].total):
            by_nf[c.geometry.NF] = c
    others = [f"NF {nf}: J {c.total:.3f} (λ11 {c.steady.lambda11:.3g})" for nf, c in sorted(by_nf.items())
              if nf != best.geometry.NF]
    ok = acceptance(best.steady)
    lowest = min(c.total for c in candidates if c.admissible)
    tied = sum(1 for c in candidates if c.admissible and c.total <= lowest + TIE_BAND)
    return (f"Chosen: {best.geometry.label()} — J {best.total:.3f}; the lowest J of the "
            f"{sum(c.admissible for c in candidates)} admissible candidates ({len(candidates)} scored) is "
            f"{lowest:.3f}, and {tied} candidates lie within {TIE_BAND} of it (the data fix the tray holdup, not "
            f"A_T and h_w apart); of those, this one is nearest the previous default geometry. "
            f"Best of the other feed stages: {'; '.join(others)}. "
            f"The feed stage decides the steady-state terms (J_4.1 + J_4.5 + J_4.4 = "
            f"{best.scores['J_4.1'] + best.scores['J_4.5'] + best.scores['J_4.4']:.3f}): with the feed on stage "
            f"{best.geometry.NF} λ11 is {best.steady.lambda11:.3g} (published {published.RGA_LAMBDA11['LabColumn']}); "
            f"the L/V gains and λ11 are within ±30 % with the right signs and ± asymmetry: "
            f"{'yes' if all(ok.values()) else 'NO (' + ', '.join(k for k, v in ok.items() if not v) + ')'}. "
            f"The geometry then sets the time constants (J_4.3 = {best.scores['J_4.3']:.3f}, "
            f"explicit Euler stable up to {best.euler_limit_s:.2f} s, default step {EULER_STEP_S} s).")


# Table 6.1's open-loop start (S1 Table 6.1: L 0.26, V 0.37 lbmol/h, η 0.80 for 10 h; the measured
# x_D 0.90 / x_B 0.014 at 10 h are the first setpoints): an open-loop point away from the §4.4 base,
# from one noisy run with drifts, so it is reported beside the objective and does not enter it.
TABLE_6_1_START = {"L": 0.26, "V": 0.37, "xD": 0.90, "xB": 0.014}


def table_6_1_check(geometry: Geometry) -> Dict[str, float]:
    col = geometry.column()
    xs = solve_steady_state(col, {"L": TABLE_6_1_START["L"], "V": TABLE_6_1_START["V"]})
    return {"xD": float(xs[col.N]), "xB": float(xs[0])}


def calibrate(out: Path, echo: Callable[[str], None] = print,
              geometries: Sequence[Geometry] | None = None) -> Candidate:
    """Score every candidate, print and write calibration.md and calibration.csv into `out`."""
    from .design_reconciliation import reconciliation_section

    out.mkdir(parents=True, exist_ok=True)
    geometries = list(geometries or grid())
    echo(f"scoring {len(geometries)} candidate geometries of the lab column (CasADi plant model, CVODES) …")
    step = max(1, len(geometries) // 10)
    candidates = evaluate(geometries, progress=lambda i, n: echo(f"  {i}/{n}") if i % step == 0 else None)
    best = choose(candidates)
    why = reason(best, candidates)
    check = table_6_1_check(best.geometry)
    old = table_6_1_check(PREVIOUS_DEFAULT)
    text = [
        "# Lab column: calibration of the NOT GIVEN geometry on the published open-loop data",
        "",
        "Generated by `neurocosim calibrate lab`. The objective and the candidate grid are declared in "
        "`python/neurocosim/experiments/columns/calibration.py`: J = J_4.1 + J_4.3 + J_4.5 + J_4.4, mean squared "
        "log ratios ours/published over S1 Table 4.1 (16 ± gains), Table 4.3 (8 time constants), Table 4.5 "
        "(λ11) and the §4.4 worked example (K±, base x_D); a wrong sign costs ln 10 on top. The closed-loop "
        "Tables 6.5–6.7 do not enter. Fixed by the source: 7 stages including the reboiler (S1 §3.2), "
        "1 atma, feed and reflux at 120 °F, η 0.80 (S1 Ch. IV), L 0.132 / V 0.243 lbmol/h at the base (§4.4). "
        f"Free: the feed stage, tray area A_T, weir height h_w, reboiler holdup M_B (drum M_B/30, S1 §3.2); "
        f"weir length {LAB.lw:g} ft. Candidates whose default explicit Euler step ({EULER_STEP_S} s) is unstable "
        "are not admissible.",
        "",
        "## Per feed stage (the steady-state terms do not depend on the holdups)",
        "",
        feed_stage_table(candidates),
        "",
        "## Choice",
        "",
        why,
        "",
        f"Independent check, not in the objective — S1 Table 6.1's open-loop start (L 0.26, V 0.37 lbmol/h, "
        f"10 h; measured x_D 0.90, x_B 0.014 in one noisy run): chosen geometry x_D {check['xD']:.4f}, "
        f"x_B {check['xB']:.4f}; the previous default (feed stage {PREVIOUS_DEFAULT.NF}) {old['xD']:.4f}, {old['xB']:.4f}.",
        "",
        f"### Steady-state gains of the choice (S1 Table 4.1)",
        "",
        gains_detail(best.steady),
        "",
        f"### Every geometry at feed stage {best.geometry.NF} (sorted by J; τ in h, S1 Table 4.3)",
        "",
        candidate_table(candidates, best.geometry.NF),
        "",
        "All candidates of every feed stage: calibration.csv.",
        "",
        reconciliation_section(best.geometry.NF),
    ]
    (out / "calibration.md").write_text("\n".join(text) + "\n")
    write_csv(candidates, out / "calibration.csv")
    echo("\n".join(text[8:14]))
    echo(f"wrote {out / 'calibration.md'} and {out / 'calibration.csv'}")
    return best
