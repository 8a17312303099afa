"""Report of `neurocosim identify`: Table-1-style validation statistics beside the paper's, and
figures like the paper's (data set, SSE curves, correlation tests, predictions)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List

import numpy as np

from .settings import HIDDEN, N_TRAIN, PUBLISHED, VALIDATION, failed_tests, net_label, regressor_text


def _figures(data: Dict[str, np.ndarray], models: Dict[str, dict], report_dir: Path) -> List[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    t = data["time"]
    fig, ax = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    ax[0].step(t, data["u"], where="post", lw=0.8)
    ax[0].set_ylabel("u (V)")
    ax[1].plot(t, data["y"], lw=0.5, label="measured (tachometer noise)")
    ax[1].plot(t, data["y_true"], lw=0.8, label="true")
    ax[1].set_ylabel("speed (rpm)")
    ax[1].set_xlabel("time (s)")
    for a in ax:
        a.axvline(t[N_TRAIN], color="k", ls="--", lw=0.8)
    ax[1].legend(loc="lower right")
    ax[0].set_title("Identification data: training | validation")
    fig.tight_layout()
    fig.savefig(report_dir / "data.png", dpi=100)
    plt.close(fig)
    names.append("data.png")

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for a, kind in zip(ax, ("forward", "inverse")):
        if "backprop" not in models[kind]["fits"]:
            continue
        hist = models[kind]["fits"]["backprop"].history
        a.semilogy(np.arange(1, len(hist) + 1), hist)
        a.set_xlabel("epoch")
        a.set_ylabel("training SSE (scaled units)")
        a.set_title(f"{kind} 4-{HIDDEN[kind]}-1, back-propagation with momentum")
    fig.tight_layout()
    fig.savefig(report_dir / "sse.png", dpi=100)
    plt.close(fig)
    names.append("sse.png")

    fig, ax = plt.subplots(2, 2, figsize=(10, 6))
    for row, kind in enumerate(("forward", "inverse")):
        st = models[kind]["stats"][models[kind]["chosen"]]["validation"]
        lim = st["limit"]
        auto, cross = np.array(st["_auto"]), np.array(st["_cross"])
        lags = np.arange(len(auto))
        ax[row, 0].bar(lags[1:], auto[1:], width=0.6)
        ax[row, 1].bar(np.arange(-(len(cross) // 2), len(cross) // 2 + 1), cross, width=0.6)
        for a in ax[row]:
            a.axhline(lim, color="r", ls="--", lw=0.8)
            a.axhline(-lim, color="r", ls="--", lw=0.8)
            a.set_xlabel("lag")
        ax[row, 0].set_title(f"{kind}: residual autocorrelation (99 % limits)")
        ax[row, 1].set_title(f"{kind}: input-residual cross-correlation")
    fig.tight_layout()
    fig.savefig(report_dir / "correlations.png", dpi=100)
    plt.close(fig)
    names.append("correlations.png")

    fig, ax = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for a, kind, unit in zip(ax, ("forward", "inverse"), ("rpm", "V")):
        X, T = models[kind]["sets"]["validation"]
        net = models[kind]["fits"][models[kind]["chosen"]].net
        a.plot(T, lw=0.8, label="measured")
        a.plot(net.forward(X)[:, 0], lw=0.8, label="one-step prediction")
        a.set_ylabel(f"{'speed' if kind == 'forward' else 'u'} ({unit})")
        a.set_title(f"{kind} model on the validation set")
        a.legend(loc="lower right")
    ax[1].set_xlabel("sample")
    fig.tight_layout()
    fig.savefig(report_dir / "predictions.png", dpi=100)
    plt.close(fig)
    names.append("predictions.png")
    return names


def dynamic_record_lines(summary: dict) -> List[str]:
    """The dynamic record's experiment and cover (identification.dynamic_settings), or nothing."""
    rec = summary.get("dynamic_record")
    if not rec:
        return []
    lo, hi = rec["ramp_rate_V_per_s"]
    return [f"The forward ensemble (NARX_MPC's net) is fitted on a second experiment of the same seed, the dynamic "
            f"record ({rec['file']}, {rec['n_train']} training + {rec['n_validation']} validation samples; beyond "
            f"the source): the same excitation but {100 * rec['ramp_share']:.0f} % of its level changes ramps of "
            f"{lo:.1f}–{hi:.1f} V/s, about the rates of the governed closed loop. Table 1's nets and the inverse "
            "net stay on the step record above.", "", *dwell_lines(rec["dwell"]), ""]


def dwell_lines(dwell: Dict[str, dict]) -> List[str]:
    """The excitation's cover of the speed range and its holds, both halves."""
    lines = ["Cover of the operating range (true speed, 10 bins of 150 rpm; an even cover is 0.10 per bin) "
             "and hold times of the command:", "",
             "| half | speed share per bin, 0 → 1500 rpm | min | max | holds | hold min / median / max (s) | "
             "time in holds shorter than one settling time | time in ramps |", "|---|---|---|---|---|---|---|---|"]
    for half, v in dwell.items():
        lines.append(f"| {half} | {' '.join(f'{a:.2f}' for a in v['speed_share'])} | {v['speed_share_min']:.3f} | "
                     f"{v['speed_share_max']:.3f} | {v['holds']} | {v['hold_min_s']:.2f} / {v['hold_median_s']:.2f} / "
                     f"{v['hold_max_s']:.2f} | {100 * v['time_in_holds_below_settling']:.0f} % | "
                     f"{100 * v.get('ramp_share', 0.0):.0f} % |")
    return lines


def _spread(values: List[float], fmt: str) -> str:
    a = np.asarray(values, float)
    return f"{format(np.median(a), fmt)} ({format(a.min(), fmt)} … {format(a.max(), fmt)})"


def refinement_lines(ms: dict) -> List[str]:
    """The forward net's multi-step refinement (identification.refine_forward): every candidate's
    validation errors, the kept one marked."""
    lines = [f"Rollouts of {ms['horizon']} samples from every sample of the validation half (rpm, on the measured "
             "speed, so the tachometer noise is in every number): NARX_MPC's predictor (the filtered one-step error "
             f"as a bias inside the recursion, gain {ms['bias_gain']:.4f} per sample) — the choice — and the parallel "
             "model alone. Candidates: the one-step LM fit, and the same net refitted to the errors of N-step rollouts "
             "('simulation': the parallel model's; 'both': those and the predictor's).", "",
             "| forward net | predictor rms | predictor last-step rms | parallel model rms | parallel model last-step rms "
             "| first-step rms |", "|---|---|---|---|---|---|"]
    for label, v in ms["validation"].items():
        p, sim = v["predictor"], v["simulation"]
        mark = " (kept)" if label == ms["label"] else ""
        lines.append(f"| {label}{mark} | {p['rms']:.2f} | {p['last_rms']:.2f} | {sim['rms']:.2f} | "
                     f"{sim['last_rms']:.2f} | {sim['one_step_rms']:.2f} |")
    return lines


def ensemble_lines(ens: dict) -> List[str]:
    """The forward ensemble (identification.forward_ensemble): every restart's static-map violations and
    validation predictor rms, the members marked, the mean's rms beside the single LM net's."""
    rows = [f"| {k} | {r['violations']} | {r['predictor_rms_rpm']:.2f} | {r['iterations']} | "
            f"{'yes' if k in ens['members'] else ''} |" for k, r in enumerate(ens["restarts"])]
    ny, nu = ens.get("lags", (2, 2))
    return [f"{len(ens['restarts'])} single-start LM fits of the {ny + nu}-{HIDDEN['forward']}-1 forward net "
            f"({regressor_text((ny, nu))}; "
            "start seeds seed · 1000 + k), ranked "
            "by their static map's violations, then by the rms error of NARX_MPC's predictor (the filtered one-step "
            "error as a bias inside the recursion) over its horizon from every sample of the validation half (rpm, on "
            f"the measured speed); the mean of the first {len(ens['members'])} is the forward net "
            "(nn.network.mean_net: their hidden layers side by side, one net). Validation predictor rms: the mean "
            f"{ens['predictor_rms_rpm']:.2f} rpm, the single LM net (the restart choice of the source's statistics) "
            f"{ens['single_predictor_rms_rpm']:.2f} rpm.", "",
            "| restart | static-map violations | predictor rms (rpm) | LM iterations | member |", "|---|---|---|---|---|",
            *rows]


def seed_ensemble_lines(summaries: Dict[int, dict]) -> List[str]:
    """Per seed: the forward ensemble's validation predictor rms beside the single LM net's."""
    rows = []
    for seed, sm in summaries.items():
        ens = sm["forward"].get("ensemble")
        if ens:
            best = min(r["predictor_rms_rpm"] for r in ens["restarts"])
            rows.append(f"| {seed} | {', '.join(map(str, ens['members']))} | {ens['single_predictor_rms_rpm']:.2f} | "
                        f"{best:.2f} | {ens['predictor_rms_rpm']:.2f} |")
    if not rows:
        return []
    return ["", "## The forward net for NARX_MPC (the mean of the best LM restarts, beyond the sources)", "",
            "Validation half, rms error (rpm) of NARX_MPC's predictor over its horizon: the single LM net (the source's "
            "restart choice), the best restart by that rms, and the mean of the members "
            "(experiments/motor/identification.py, `FORWARD_ENSEMBLE`).", "",
            "| seed | members (restarts) | single LM net | best restart | ensemble |", "|---|---|---|---|---|", *rows]


def seed_refinement_lines(summaries: Dict[int, dict]) -> List[str]:
    """Per seed: the forward net kept and its validation errors beside the one-step fit's."""
    rows = []
    for seed, sm in summaries.items():
        ms = sm["forward"].get("multistep")
        if not ms:
            continue
        one, kept = ms["validation"]["one-step"], ms["validation"][ms["label"]]
        rows.append(f"| {seed} | {ms['label']} | {one['predictor']['rms']:.2f} → {kept['predictor']['rms']:.2f} | "
                    f"{one['simulation']['rms']:.2f} → {kept['simulation']['rms']:.2f} | "
                    f"{one['simulation']['one_step_rms']:.2f} → {kept['simulation']['one_step_rms']:.2f} |")
    if not rows:
        return []
    horizon = next(sm["forward"]["multistep"]["horizon"] for sm in summaries.values() if sm["forward"].get("multistep"))
    return ["", "## The forward net for NARX_MPC (multi-step refinement, beyond the sources)", "",
            f"Validation half, rms errors (rpm) of {horizon}-sample rollouts: of NARX_MPC's predictor (the choice) and "
            "of the parallel model, and the first step's; the one-step LM fit → the net kept "
            "(experiments/motor/identification.py, `FORWARD_REFINEMENT`).", "",
            "| seed | kept | predictor rms | parallel model rms | first-step rms |", "|---|---|---|---|---|", *rows]


def write_seed_report(summaries: Dict[int, dict], report_dir: Path) -> Path:
    """docs/motor/identification_seeds.md: the statistics of every identification seed and their spread."""

    report_dir.mkdir(parents=True, exist_ok=True)
    rows, cols = [], {k: [] for k in ("d", "iS", "iM", "fS", "fM", "smin", "smax")}
    for seed, sm in summaries.items():
        inv = sm["inverse"]["stats"]["marquardt"]["validation"]
        fwd = sm["forward"]["stats"]["marquardt"]["validation"]
        dw = sm["dwell"]
        smin = min(v["speed_share_min"] for v in dw.values())
        smax = max(v["speed_share_max"] for v in dw.values())
        d = sm["inverse"]["horizon_samples"]
        rows.append(f"| {seed} | {d} | {inv['S']:.4g} | {inv['M_percent']:.1f} % | {failed_tests(inv)} / 4 | "
                    f"{100 * inv['auto_inside']:.0f} % / {100 * inv['cross_inside']:.0f} % | {fwd['S']:.3g} | "
                    f"{fwd['M_percent']:.2f} % | {failed_tests(fwd)} / 4 | {100 * fwd['auto_inside']:.0f} % / "
                    f"{100 * fwd['cross_inside']:.0f} % | {smin:.3f} – {smax:.3f} |")
        for k, v in zip(cols, (d, inv["S"], inv["M_percent"], fwd["S"], fwd["M_percent"], smin, smax)):
            cols[k].append(v)
    lines = ["# NARX identification of the motor drive over seeds (generated by `neurocosim identify --seeds N` or "
             "`neurocosim reproduce motor --seeds N`)", "",
             f"{len(summaries)} identification seeds ({', '.join(str(s) for s in summaries)}): for each, its own "
             "excitation, tachometer noise and LM starts (experiments/motor/identification.py, LM only — "
             "back-propagation is reported for the main seed in identification.md and never chosen). "
             "Validation-half statistics, residuals normalised by full scale (u ÷ 10 V, speed ÷ 1500 rpm); "
             "failed tests out of Eq. 21, Eq. 22, autocorrelation, cross-correlation (at most 5 % of the lags "
             "outside the 99 % limits); the dwell column is the smallest and largest share of samples in a "
             "150-rpm speed bin over both halves (even cover: 0.100).", "",
             "| seed | d | inverse S_N | inverse M_N | inverse failed | inverse auto / cross inside | forward S_N | "
             "forward M_N | forward failed | forward auto / cross inside | dwell per bin |",
             "|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
             "Spread, median (min … max): horizon d " + _spread(cols["d"], ".0f") + "; inverse S_N "
             + _spread(cols["iS"], ".4g") + "; forward S_N " + _spread(cols["fS"], ".3g") + " ([S3] Table 1: "
             f"{PUBLISHED['S'][1]:.4g}); forward M_N " + _spread(cols["fM"], ".2f") + " % ([S3]: "
             f"{PUBLISHED['M_percent'][1]:.4f} %); smallest speed-bin share " + _spread(cols["smin"], ".3f") + ".",
             *seed_ensemble_lines(summaries), *seed_refinement_lines(summaries)]
    path = report_dir / "identification_seeds.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def write_report(data: Dict[str, np.ndarray], models: Dict[str, dict], summary: dict, report_dir: Path) -> Path:
    report_dir.mkdir(parents=True, exist_ok=True)
    figures = _figures(data, models, report_dir)
    lines = ["# NARX identification of the motor drive (generated by `neurocosim identify`)", "",
             f"InductionMotorDrive FMU driven by a multilevel random-step signal, random in amplitude and hold "
             f"time (experiments/motor/excitation.py), seed {summary['seed']}, tachometer noise "
             f"σ = {summary['noise_rpm']:g} rpm; settling time {summary['settling_time_s']:.3f} s → sampling "
             f"time {1e3 * summary['sampling_time_s']:.0f} ms (÷ 40, [S3] §6); {summary['n_train']} training + "
             f"{summary['n_validation']} validation samples. Residuals normalised by full scale "
             "(speed ÷ 1500 rpm, u ÷ 10 V).", "", *dwell_lines(summary["dwell"]), "", *dynamic_record_lines(summary),
             "## Table 1 (forward model): ours beside the paper's", "",
             "| residual statistic | training (ours) | training [S3] | validation (ours) | validation [S3] |",
             "|---|---|---|---|---|"]
    # Table 1 is the source's one-step statistics: of the better one-step fit (the refined net's are below)
    one_step = [m for m in models["forward"]["stats"] if m not in ("multistep", "ensemble")]
    fwd = models["forward"]["stats"][min(one_step, key=lambda m: models["forward"]["stats"][m]["validation"]["S"])]
    lines.append(f"| mean square S_N | {fwd['training']['S']:.4g} | {PUBLISHED['S'][0]:.4g} | "
                 f"{fwd['validation']['S']:.4g} | {PUBLISHED['S'][1]:.4g} |")
    lines.append(f"| max \\|ε\\| M_N | {fwd['training']['M_percent']:.3f} % | {PUBLISHED['M_percent'][0]:.4f} % | "
                 f"{fwd['validation']['M_percent']:.3f} % | {PUBLISHED['M_percent'][1]:.4f} % |")
    scan = models["inverse"]["horizon_scan"]
    lines += ["", "## Horizon of the inverse model", "",
              "u(t) = NN(y(t+d), y(t), y(t−1), u(t−1)), LM, validation S_N of u (÷ 10 V) per horizon d "
              "(samples of 25 ms); the lowest is kept and in control the net gets r(t+d) for y(t+d). The "
              "one-step inverse of the source's regressor is d = 1. Every fit: LM from "
              f"{summary['lm']['restarts']} random starts, weight decay δ = {summary['inverse_decay']:g}, the "
              "start kept that fails the fewest validation tests (Eq. 21, Eq. 22, residual auto- and "
              "cross-correlation with at most 5 % of the lags outside the 99 % limits), then has the lowest "
              "validation S_N.", "",
              "| d | " + " | ".join(str(d) for d in scan) + " |", "|---|" + "---|" * len(scan),
              "| S_N | " + " | ".join(f"{v:.3g}" for v in scan.values()) + " |", "",
              f"Kept: d = {models['inverse']['horizon']} ({1e3 * models['inverse']['horizon'] * summary['sampling_time_s']:.0f} ms)."]
    if models["forward"].get("ensemble"):
        lines += ["", "## The forward net as an ensemble (for NARX_MPC; beyond the sources)", "",
                  *ensemble_lines(models["forward"]["ensemble"])]
    ms = models["forward"].get("multistep")
    if ms:
        lines += ["", "## The forward net's multi-step refinement (for NARX_MPC; beyond the sources)", "",
                  *refinement_lines(ms)]
    lines += ["", f"Chosen nets (lower validation S_N; back-propagation is the source's method, LM ours"
              + ("; the forward net: the refinement above" if ms else "") + "): "
              f"forward — {models['forward']['chosen']}, inverse — "
              f"{models['inverse']['chosen']}. The tachometer noise alone gives S_N = "
              f"{(summary['noise_rpm'] / 1500) ** 2:.3g} (σ² normalised).", "",
              "## All fits (Eqs. 15–22; μ = 5 % of full scale, γ = 0.1, M = 10 lags; correlations: share of "
              "lags 1–20 inside ±2.58/√N)", "",
              "| model | method | set | S_N | M_N | m_N | ξ | Eq. 21 | Eq. 22 | auto inside | cross inside |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for kind in ("forward", "inverse"):
        for meth, st in models[kind]["stats"].items():
            for k, v in st.items():
                acc = v["accepted"]
                label = net_label(kind, models[kind]["fits"][meth].net).removeprefix("NARX ") + (
                    f" (d = {models[kind]['horizon']})" if kind == "inverse" else "")
                lines.append(f"| {label} | {meth} | {k} | {v['S']:.4g} | {v['M_percent']:.2f} % | "
                             f"{v['m']:.2e} | {v['xi']:.3g} | {'yes' if acc['max_residual'] else 'no'} | "
                             f"{'yes' if acc['xi'] else 'no'} | {100 * v['auto_inside']:.0f} % | "
                             f"{100 * v['cross_inside']:.0f} % |")
    lines += ["", "Training effort:", ""]
    for kind in ("forward", "inverse"):
        for meth, f in models[kind]["fits"].items():
            lines.append(f"* {kind}, {f.method}: {f.epochs_or_iterations} "
                         f"{'epochs' if meth == 'backprop' else 'iterations'}, {f.seconds:.1f} s — {f.stopped}")
    lines += ["", f"Validation defaults: {VALIDATION}.", ""]
    lines += [f"![{n}]({n})" for n in figures]
    path = report_dir / "identification.md"
    path.write_text("\n".join(lines) + "\n")
    return path
