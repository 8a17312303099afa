"""Figures of `neurocosim reproduce chemostat`, in the layout of the chapter's Figs 18–20: sine
tracking A–D, the square-pulse responses of S, D, P and X under direct inverse control, and direct
inverse against IMC with the feed step and with measurement noise; one more with all three
structures in every test."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

from .control import STRUCTURES, TESTS


def _minutes(r: np.ndarray) -> np.ndarray:
    return np.asarray(r["time"]) / 60.0


def _save(fig, path: Path, dpi: int) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def draw_figures(runs: Dict[Tuple[str, str], np.ndarray], out_dir: Path) -> List[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5))
    for ax, (test, label) in zip(axes.ravel(), (("SineA", "A"), ("SineB", "B"), ("SineC", "C"), ("SineD", "D"))):
        r = runs[(test, "direct")]
        ax.plot(_minutes(r), r["reference.y[1]"], "k", lw=1.6, label="reference")
        ax.plot(_minutes(r), r["chemostat.S"], "--", lw=0.9, label="S, direct inverse")
        ax.set_title(f"{label}: {TESTS[test].description}", fontsize=9)
        ax.set_xlabel("time (min)")
        ax.set_ylabel("S (g/L)")
        ax.legend(fontsize=7)
    fig.suptitle("Fig 18: sine references under direct inverse control")
    paths.append(_save(fig, out_dir / "fig18_sines.png", 100))

    r = runs[("Pulses", "direct")]
    fig, axes = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    axes[0].plot(_minutes(r), r["reference.y[1]"], "k", lw=1.4, label="reference")
    axes[0].plot(_minutes(r), r["chemostat.S"], lw=0.9, label="S")
    axes[0].legend(fontsize=7)
    for ax, (name, label) in zip(axes, (("chemostat.S", "S (g/L)"), ("controller.D", "D (1/min)"),
                                        ("chemostat.P", "P (g/L)"), ("chemostat.X", "X (g/L)"))):
        if name == "controller.D":
            ax.step(_minutes(r), r[name], where="post", lw=0.9)
        elif name != "chemostat.S":
            ax.plot(_minutes(r), r[name], lw=0.9)
        ax.set_ylabel(label)
    axes[-1].set_xlabel("time (min)")
    fig.suptitle("Fig 19: square pulses of the substrate reference, direct inverse control")
    paths.append(_save(fig, out_dir / "fig19_pulses.png", 100))

    fig, axes = plt.subplots(3, 1, figsize=(10, 8))
    for ax, test in zip(axes, ("FeedStep", "Noise", "Mismatch")):
        r = runs[(test, "direct")]
        ax.plot(_minutes(r), r["reference.y[1]"], "k", lw=1.6, label="reference")
        if TESTS[test].noise_rel:
            ax.plot(_minutes(r), r["analyzer.y[1]"], color="0.75", lw=0.5, label="measured (direct)")
        ax.plot(_minutes(r), r["chemostat.S"], lw=0.8, label="direct inverse")
        ax.plot(_minutes(runs[(test, "IMC")]), runs[(test, "IMC")]["chemostat.S"], ":", lw=1.4, label="IMC")
        ax.set_title(f"{test}: {TESTS[test].description}", fontsize=9)
        ax.set_ylabel("S (g/L)")
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (min)")
    fig.suptitle("Fig 20: direct inverse against internal model control")
    paths.append(_save(fig, out_dir / "fig20_direct_vs_imc.png", 100))

    fig, axes = plt.subplots(len(TESTS), 2, figsize=(12, 2.2 * len(TESTS)), sharex="row")
    for row, test in zip(axes, TESTS):
        ref = runs[(test, "direct")]
        row[0].plot(_minutes(ref), ref["reference.y[1]"], "k", lw=1.2)
        for s in STRUCTURES:
            r = runs[(test, s)]
            row[0].plot(_minutes(r), r["chemostat.S"], lw=0.8, label=s)
            row[1].step(_minutes(r), r["controller.D"], where="post", lw=0.7, label=s)
        row[0].set_ylabel("S (g/L)")
        row[1].set_ylabel("D (1/min)")
        row[0].set_title(test, fontsize=9)
        row[0].legend(fontsize=6)
    for ax in axes[-1]:
        ax.set_xlabel("time (min)")
    paths.append(_save(fig, out_dir / "all_structures.png", 90))
    return paths
