"""Figures of recorded signals (matplotlib, PNG), time in s, min or h by the run's length.

With the run report of the master (`report["signals"]`, `["connections"]`, `["units"]`) the
signals are grouped by quantity: a plant's value, its measurement and its setpoint share a panel
with a legend, e.g. column.xD, instruments.y[1] (measured) and schedule.y[1] (setpoint). Two
signals are the same quantity when a connection joins them, when they are channel i of a block
(Instruments' u[i] -> y[i], Disturbances' nominal[i] -> y[i]), or when one is the setpoint input
X_sp of a component whose input X is the other. Units come from the FMUs' modelDescriptions.
Constant Boolean channels and unused constant channels are left out unless `all_channels`;
times where a Schedule FMU's outputs step are marked by vertical lines."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from .durations import time_unit

_CHANNEL = re.compile(r"^(u|nominal)\[(\d+)\]$")
SETPOINT_SUFFIXES = ("_sp", "_ref")     # an input X_sp / X_ref is the setpoint of the input X
MAX_MARKS = 30          # more changes than this are a ramp or a sine, not steps


def _split(full: str) -> Tuple[str, str]:
    """"component.variable" at the last dot before a variable name (names may contain [..])."""
    head, _, var = full.rpartition(".")
    return head, var


class _Groups:
    def __init__(self) -> None:
        self.parent: Dict[str, str] = {}

    def find(self, a: str) -> str:
        self.parent.setdefault(a, a)
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def join(self, a: str, b: str) -> None:
        self.parent[self.find(a)] = self.find(b)


def quantity_groups(names: Sequence[str], connections: Sequence[Sequence[str]]) -> List[List[str]]:
    """The recorded `names` grouped by quantity (see the module text), in recording order."""
    g = _Groups()
    variables = set(names) | {n for con in connections for n in con}
    for src, dst in connections:
        g.join(src, dst)
    by_comp: Dict[str, set] = {}
    for full in variables:
        comp, var = _split(full)
        by_comp.setdefault(comp, set()).add(var)
    for comp, vars_ in by_comp.items():
        for var in vars_:
            m = _CHANNEL.match(var)
            if m and f"y[{m.group(2)}]" in vars_:
                g.join(f"{comp}.{var}", f"{comp}.y[{m.group(2)}]")
            b = re.match(r"^b\[(\d+)\]$", var)       # Schedule: b[i] is y[i] >= 0.5
            if b and f"y[{b.group(1)}]" in vars_:
                g.join(f"{comp}.{var}", f"{comp}.y[{b.group(1)}]")
            for suffix in SETPOINT_SUFFIXES:
                if var.endswith(suffix) and var[:-len(suffix)] in vars_:
                    g.join(f"{comp}.{var}", f"{comp}.{var[:-len(suffix)]}")
    groups: Dict[str, List[str]] = {}
    for n in names:
        groups.setdefault(g.find(n), []).append(n)
    return list(groups.values())


def _role(name: str, connections: Sequence[Sequence[str]]) -> str:
    """The legend text of a signal: its name, with what it is when it is not the value itself."""
    comp, var = _split(name)
    targets = {dst for _, dst in connections}
    if any(src == name and dst.endswith(SETPOINT_SUFFIXES) for src, dst in connections):
        return f"{name} (setpoint)"
    if any(src == name and _split(dst)[1].startswith("nominal[") for src, dst in connections):
        return f"{name} (nominal)"
    if var.startswith("y[") and f"{comp}.u[{var[2:-1]}]" in targets:
        return f"{name} (measured)"
    if var.startswith("y[") and f"{comp}.nominal[{var[2:-1]}]" in targets:
        return f"{name} (with drifts)"
    return name


def _is_channel(full: str) -> bool:
    return bool(re.match(r"^(u|y|b|nominal)\[\d+\]$", _split(full)[1]))


def schedule_steps(result: np.ndarray, signals: Mapping[str, Mapping]) -> List[float]:
    """Times (s) where a recorded output of a Schedule FMU changes; [] for ramps and sines."""
    times: set = set()
    for name, info in signals.items():
        if not str(info.get("fmu", "")).startswith("Schedule") or name not in result.dtype.names:
            continue
        y = np.asarray(result[name], dtype=float)
        idx = np.nonzero(np.diff(y) != 0.0)[0] + 1
        times.update(float(result["time"][i]) for i in idx)
    return sorted(times) if len(times) <= MAX_MARKS else []


def _is_constant(y: np.ndarray) -> bool:
    return len(y) == 0 or bool(np.all(y == y[0]))


def figure(result: np.ndarray, title: str = "", signals: Optional[Sequence[str]] = None,
           report: Optional[Mapping] = None, all_channels: bool = False):
    """The matplotlib figure of `result` (a structured array from the master); see the module text."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    report = report or {}
    info: Mapping[str, Mapping] = report.get("signals", {})
    connections = [tuple(c) for c in report.get("connections", [])]
    units: Dict[str, Optional[str]] = {**dict(report.get("units", {})),
                                       **{n: i.get("unit") for n, i in info.items()}}
    names: List[str] = list(signals) if signals else [n for n in result.dtype.names if n != "time"]
    if not names:
        raise ValueError("nothing to plot: no recorded signal")
    fed = {src for src, _ in connections}
    groups = []
    for group in quantity_groups(names, connections):
        used = any(n in fed for n in group)       # an unused channel feeds nothing, nor does its group
        keep = [n for n in group if all_channels or not (
            _is_constant(result[n]) and (info.get(n, {}).get("type") == "Boolean" or not used))]
        if keep:
            groups.append(keep)
    if not groups:
        raise ValueError("nothing to plot: every recorded signal is a constant Boolean or unused channel "
                         "(all_channels=True / --plot-all draws them)")
    fig, axes = plt.subplots(len(groups), 1, figsize=(8.0, 1.2 + 1.8 * len(groups)), sharex=True, squeeze=False,
                             layout="constrained")           # the suptitle above the panels, not over one
    span = float(result["time"][-1] - result["time"][0]) if len(result) else 0.0
    t_unit, t_scale = time_unit(span)
    t_h = result["time"] / t_scale
    marks = [t / t_scale for t in schedule_steps(result, info)]
    everything = sorted(set(names) | {n for c in connections for n in c})
    closures = quantity_groups(everything, connections)
    for ax, group in zip(axes[:, 0], groups):
        closure = next((c for c in closures if group[0] in c), group)
        # the quantity's name and unit: a recorded plant/controller variable first, then any in the closure
        candidates = group + [n for n in closure if n not in group]
        named = [n for n in candidates if units.get(n) and not _is_channel(n)] or \
            [n for n in candidates if units.get(n)] or [n for n in candidates if not _is_channel(n)] or group
        quantity = named[0]
        unit = units.get(quantity)
        for n in sorted(group, key=lambda n: _role(n, connections) != n):     # the values first
            boolean = info.get(n, {}).get("type") == "Boolean"
            role = _role(n, connections)
            style = {"where": "post"} if boolean else {}
            if role.endswith("(setpoint)"):
                style.update(color="k", ls="--")
            elif role != n:                       # measurements under the values they measure
                style.update(alpha=0.6, zorder=1)
            else:
                style.update(zorder=3)
            (ax.step if boolean else ax.plot)(t_h, np.asarray(result[n], dtype=float), lw=1.0, label=role, **style)
        label = _split(quantity)[1]
        ax.set_ylabel(f"{label} ({unit})" if unit else label, fontsize=8)
        description = info.get(quantity, {}).get("description")
        ax.set_title(f"{quantity}: {description}" if description else quantity, fontsize=8, loc="left")
        if len(group) > 1:
            ax.legend(fontsize=7, loc="best")
        for t in marks:
            ax.axvline(t, color="0.5", lw=0.6, ls=":")
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel(f"time ({t_unit})")
    if title:
        fig.suptitle(title)
    return fig


def plot_result(result: np.ndarray, path: Path, title: str = "",
                signals: Optional[Sequence[str]] = None, report: Optional[Mapping] = None,
                all_channels: bool = False) -> Path:
    """Write `figure(...)` as a PNG to `path`; returns `path`."""
    import matplotlib.pyplot as plt

    fig = figure(result, title, signals, report, all_channels)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
