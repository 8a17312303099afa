"""Figures of recorded signals (matplotlib, PNG): one panel per signal, time in hours."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np


def plot_result(result: np.ndarray, path: Path, title: str = "",
                signals: Optional[Sequence[str]] = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names: List[str] = list(signals) if signals else [n for n in result.dtype.names if n != "time"]
    if not names:
        raise ValueError("nothing to plot: no recorded signal")
    fig, axes = plt.subplots(len(names), 1, figsize=(7.5, 1.6 + 1.7 * len(names)), sharex=True, squeeze=False)
    t_h = result["time"] / 3600.0
    for ax, name in zip(axes[:, 0], names):
        ax.plot(t_h, result[name], lw=1.0)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (h)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
