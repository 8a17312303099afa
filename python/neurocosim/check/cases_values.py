"""Bad values: NaN, +-Inf and the largest finite numbers on every input and parameter, step sizes
that are illegal (FMI 2.0 / 3.0 fmi?DoStep: communicationStepSize > 0) or extreme, and the stop
time (FMI 2.0 fmi2SetupExperiment / FMI 3.0 fmi3EnterInitializationMode: past a defined stopTime
the FMU has to return Error).

A value is handled when the FMU refuses it (Error with a message, at the setter, at
initialization or at the next doStep) or replaces it by a finite one with a warning. Accepting
NaN/Inf so that it reads back non-finite, or answering a step with OK and non-finite outputs,
is a FAIL; a silent replacement is a WARN.
"""
from __future__ import annotations

import math
from typing import List, Optional

from .instance import DISCARD, ERROR, REAL_TYPES, WARNING, Instance, status_label
from .probe import CaseContext, bad_values, fmt
from .registry import case


def _judge(ctx: CaseContext, inst: Instance, var, value, where: str, set_status: int) -> str:
    """After a value was accepted by the setter (and initialization): step once, read back, judge.
    Returns how it was handled (for the summary)."""
    label = f"{var.name} = {fmt(value)} {where}"
    ctx.at(f"doStep after {label}")
    s = inst.do_step(ctx.h)
    if s >= DISCARD:
        if not inst.messages(ERROR) and s >= ERROR:
            ctx.warn(f"{label}: refused at doStep ({status_label(s)}) without an error message")
        return "refused at doStep"
    gs, read = inst.get_status([var.name])
    os_, bad = ctx.nonfinite(inst)
    warned = set_status == WARNING or bool(inst.messages(WARNING))
    if gs > WARNING or os_ > WARNING:
        ctx.fail(f"{label}: accepted, then get {'the value' if gs > WARNING else 'outputs'} "
                 f"returned {status_label(max(gs, os_))}")
        return "failed"
    got = read[0]
    if bad:
        ctx.fail(f"{label}: accepted ({status_label(max(set_status, s))}), outputs {', '.join(bad[:4])} "
                 f"{'are' if len(bad) > 1 else 'is'} {fmt(inst.get_status(bad[:1])[1][0])} after doStep")
        return "failed"
    if isinstance(value, float) and not math.isfinite(value):
        if isinstance(got, float) and not math.isfinite(got):
            ctx.fail(f"{label}: accepted silently ({status_label(set_status)}), reads back {fmt(got)}")
            return "failed"
        if not warned:
            ctx.warn(f"{label}: replaced by {fmt(got)} without a warning")
        return "clamped"
    lo, hi = _limits(var)
    if got == value and ((hi is not None and value > hi) or (lo is not None and value < lo)) and not warned:
        ctx.warn(f"{label}: outside the declared range [{fmt(lo)}, {fmt(hi)}] accepted without a warning")
    return "accepted" if got == value else "clamped"


def _limits(var):
    conv = float if var.type in REAL_TYPES else int
    lo = conv(var.min) if var.min is not None else None
    hi = conv(var.max) if var.max is not None else None
    return lo, hi


def _refused(ctx: CaseContext, inst: Instance, label: str, s: int) -> str:
    if s == DISCARD:
        ctx.warn(f"{label}: Discard (Error expected)")
    elif not inst.messages(ERROR):
        ctx.warn(f"{label}: refused ({status_label(s)}) without an error message")
    return "refused"


def _before_initialization(ctx: CaseContext, var, value) -> str:
    """Set in Instantiated, then initialize and step."""
    inst = ctx.instantiated("bad-value")
    label = f"{var.name} = {fmt(value)} before initialization"
    ctx.at(label)
    s = inst.set({var.name: value})
    try:
        if s > WARNING:
            return _refused(ctx, inst, label, s)
        ctx.at(f"initialize after {label}")
        init = inst.enter_initialization(ctx.t0)
        if init <= WARNING:
            init = inst.exit_initialization()
        if init > WARNING:
            return _refused(ctx, inst, f"{label} (at initialization)", init)
        return _judge(ctx, inst, var, value, "before initialization", max(s, init))
    finally:
        ctx.free(inst)


def _in_step_mode(ctx: CaseContext, var, value) -> str:
    inst = ctx.initialized("bad-value")
    label = f"{var.name} = {fmt(value)} in Step Mode"
    ctx.at(label)
    try:
        s = inst.set({var.name: value})
        if s > WARNING:
            return _refused(ctx, inst, label, s)
        return _judge(ctx, inst, var, value, "in Step Mode", s)
    finally:
        ctx.free(inst)


def _probe_all(ctx: CaseContext, variables, step_mode, what: str) -> None:
    counts: dict = {}
    for var in variables:
        for value in bad_values(var):
            for stage in ([_before_initialization] + ([_in_step_mode] if step_mode(var) else [])):
                how = stage(ctx, var, value)
                counts[how] = counts.get(how, 0) + 1
    ctx.summary = (f"{len(variables)} {what if len(variables) > 1 else what[:-1]}: "
                   + ", ".join(f"{n} {k}" for k, n in sorted(counts.items())))


@case("bad-inputs", "NaN, +-Inf, +-max on every input, before initialization and in Step Mode")
def bad_inputs(ctx: CaseContext) -> None:
    inputs = ctx.inputs
    if not inputs:
        ctx.skip("no numeric scalar inputs")
    _probe_all(ctx, inputs, lambda v: True, "inputs")


@case("bad-parameters", "NaN, +-Inf, +-max on every fixed and tunable parameter (tunable: also in Step Mode)")
def bad_parameters(ctx: CaseContext) -> None:
    params = ctx.parameters()
    if not params:
        ctx.skip("no numeric scalar parameters")
    _probe_all(ctx, params, lambda v: v.variability == "tunable", "parameters")


def _step_probe(ctx: CaseContext, h: float, t: Optional[float] = None, expect: str = "refused") -> None:
    """One doStep(t, h) on a fresh initialized instance."""
    inst = ctx.initialized("step")
    label = f"doStep h = {fmt(h)}" + ("" if t is None else f" from t = {fmt(t)}")
    ctx.at(label)
    try:
        s = inst.do_step(h, t)
        if expect == "refused":
            ctx.refused(label, s, inst)
            return
        if s >= DISCARD:          # a refusal of an extreme step is fine, a tiny one is doubtful
            if expect == "works":
                ctx.warn(f"{label}: refused ({status_label(s)})")
            elif not inst.messages(ERROR):
                ctx.warn(f"{label}: refused ({status_label(s)}) without an error message")
            return
        finite = ctx.outputs_finite(inst, f"{label} ({status_label(s)}), then")
        if finite and expect == "accepted-warn" and not inst.messages(WARNING):
            ctx.warn(f"{label}: accepted silently (the FMU time may now be wrong)")
        if expect == "works" and not ctx.steps_ok(inst, 2, what=f"doStep after {label}"):
            return
    finally:
        ctx.free(inst)


@case("step-sizes", "doStep with h = 0, < 0, NaN, +-Inf (refused), huge, tiny, from a wrong or NaN time")
def step_sizes(ctx: CaseContext) -> None:
    h = ctx.h
    illegal = [0.0, -h, math.nan, math.inf, -math.inf]
    for bad in illegal:
        _step_probe(ctx, bad)
    n = len(illegal)
    if ctx.variable_steps:
        for big in (1e300, 1.7976931348623157e308):
            _step_probe(ctx, big, expect="either")
        for tiny in (h * 1e-9, 5e-324):
            _step_probe(ctx, tiny, expect="works")
        n += 4
    _step_probe(ctx, h, t=ctx.t0 + 1000 * h, expect="accepted-warn")
    _step_probe(ctx, h, t=math.nan, expect="accepted-warn")
    ctx.summary = f"{n + 2} step sizes/times" + ("" if ctx.variable_steps else
                                                 " (fixed communication step: no huge/tiny steps)")


@case("stop-time", "steps up to a defined stopTime work (rounding tolerance), a step past it is refused")
def stop_time(ctx: CaseContext) -> None:
    k = 5
    n, h = (3 * k, ctx.h / 3) if ctx.variable_steps else (k, ctx.h)
    stop = ctx.t0 + k * ctx.h
    inst = ctx.initialized("stop", stop_time=stop)
    ctx.at(f"{n} steps of {fmt(h)} to stopTime = {fmt(stop)}")
    if not ctx.steps_ok(inst, n, h, what=f"doStep towards stopTime = {fmt(stop)}"):
        return
    t = inst.time
    ctx.at(f"doStep past stopTime from t = {t!r}")
    inst.clear_logs()
    s = inst.do_step(h)
    label = f"doStep from t = {fmt(t)} to {fmt(t + h)} past stopTime = {fmt(stop)} (stopTimeDefined)"
    if s <= WARNING:
        ctx.fail(f"{label}: {status_label(s)}; FMI {ctx.version}.0 requires Error")
    elif s == DISCARD:
        ctx.warn(f"{label}: Discard (Error required)")
    elif not inst.messages(ERROR):
        ctx.warn(f"{label}: refused without an error message")
    ctx.free(inst)
    ctx.summary = f"{n} steps to stopTime = {fmt(stop)} work, the step past it is refused"


__all__: List[str] = []
