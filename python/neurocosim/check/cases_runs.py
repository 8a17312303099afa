"""Normal use and its repetitions: the plain life cycle, every declared variable readable with its
declared start value, reset and re-initialization, two independent instances, and a long run whose
memory is measured."""
from __future__ import annotations

import ctypes
import math
import os
import time
from typing import List, Optional, Tuple

from .instance import INT_TYPES, REAL_TYPES, WARNING, status_label
from .probe import COMPARE_STEPS, CaseContext, finite, fmt
from .registry import case

LIFECYCLE_STEPS = 50
MEMORY_SAMPLES = 10


@case("lifecycle", "instantiate, initialize with the start values, steps, getters, terminate, free")
def lifecycle(ctx: CaseContext) -> None:
    lib, v = ctx.library, ctx.version
    version = (lib.fmi2GetVersion() if v == 2 else lib.fmi3GetVersion()).decode(errors="replace")
    if version != f"{v}.0":
        ctx.fail(f"fmi{v}GetVersion returned {version!r}, expected '{v}.0'")
    if v == 2 and lib.fmi2GetTypesPlatform() != b"default":
        ctx.fail(f"fmi2GetTypesPlatform returned {lib.fmi2GetTypesPlatform()!r}, expected 'default'")
    inst = ctx.instantiated("lifecycle")
    ctx.at("enterInitializationMode")
    if not ctx.ok("enterInitializationMode", inst.enter_initialization(ctx.t0), inst):
        return
    s, values = ctx.read_outputs(inst)
    if s > WARNING:
        ctx.fail(f"get outputs in Initialization Mode (legal): {status_label(s)}")
    elif not finite(values):
        ctx.warn(f"outputs in Initialization Mode not finite: {values[:6]}")
    ctx.at("exitInitializationMode")
    if not ctx.ok("exitInitializationMode", inst.exit_initialization(), inst):
        return
    n = min(LIFECYCLE_STEPS, ctx.steps)
    if not ctx.steps_ok(inst, n):
        return
    ctx.ok("get outputs after the steps", ctx.read_outputs(inst)[0], inst)
    ctx.ok("terminate", inst.terminate(), inst)
    ctx.free(inst)
    quiet = ctx.initialized("quiet", logging_on=False)
    ctx.steps_ok(quiet, 5, what="doStep with loggingOn = false")
    ctx.free(quiet)
    ctx.summary = f"{n} steps of {fmt(ctx.h)}, {len(ctx.outputs)} outputs finite"


def _declared_start(var) -> Optional[object]:
    if var.start is None:
        return None
    if var.type == "Boolean":
        return str(var.start).lower() in ("true", "1")
    try:
        return float(var.start) if var.type in REAL_TYPES else int(var.start)
    except (TypeError, ValueError):
        return None


@case("declared-values", "every declared variable readable in Initialization and Step Mode; the start "
                         "values of parameters and inputs are the FMU's")
def declared_values(ctx: CaseContext) -> None:
    readable = [v for v in ctx.md.modelVariables if ctx.scalar(v) and v.causality != "independent"
                and v.type in REAL_TYPES + INT_TYPES + ("Boolean",)]
    inst = ctx.instantiated("declared")
    if not ctx.ok("enterInitializationMode", inst.enter_initialization(ctx.t0), inst):
        return

    def read_all(where: str) -> dict:
        ctx.at(f"get every variable in {where}")
        values = {}
        for v in readable:
            s, got = inst.get_status([v.name])
            if s > WARNING:
                ctx.fail(f"get {v.name} (vr {v.valueReference}, {v.type}) in {where}: {status_label(s)}")
            else:
                values[v.name] = got[0]
        return values

    init = read_all("Initialization Mode")
    mismatches = 0
    for v in readable:
        declared = _declared_start(v)
        if v.causality not in ("parameter", "input") or declared is None or v.name not in init:
            continue
        got = init[v.name]
        if got == declared or (isinstance(got, float) and math.isnan(got) and math.isnan(declared)):
            continue
        mismatches += 1
        close = isinstance(got, float) and abs(got - declared) <= 1e-12 * max(abs(declared), 1e-300)
        (ctx.warn if close else ctx.fail)(f"{v.name}: declared start {v.start}, the FMU has {got!r}")
    if not ctx.ok("exitInitializationMode", inst.exit_initialization(), inst):
        return
    if ctx.ok("doStep", inst.do_step(ctx.h), inst):
        read_all("Step Mode")
    ctx.free(inst)
    ctx.summary = f"{len(readable)} variables readable, start values of parameters and inputs as declared"


def _run(ctx: CaseContext, inst, pert, what: str):
    if pert:
        ctx.ok(f"{what}: set {pert[0]} = {fmt(pert[1])}", inst.set({pert[0]: pert[1]}), inst)
    return ctx.record(inst, COMPARE_STEPS, what)


@case("reset", "reset from Step Mode, Initialization Mode and Terminated restores the start values "
               "and reproduces the first run")
def reset(ctx: CaseContext) -> None:
    pert = ctx.perturbation()
    inst = ctx.initialized("reset")
    first = _run(ctx, inst, pert, "first run")

    def again(what: str) -> None:
        ctx.at(f"initialize after {what}")
        if ctx.ok(f"initialize after {what}", inst.initialize_with(None, ctx.t0), inst):
            ctx.same_runs(f"run after {what}", first, _run(ctx, inst, pert, f"run after {what}"))

    ctx.at("reset in Step Mode")
    if not ctx.ok("reset in Step Mode", inst.reset(), inst):
        return
    if ctx.ok("enterInitializationMode after reset", inst.enter_initialization(ctx.t0), inst):
        if pert:
            start = float(next(v for v in ctx.md.modelVariables if v.name == pert[0]).start)
            s, got = inst.get_status([pert[0]])
            if s <= WARNING and got[0] != start:
                ctx.fail(f"after reset {pert[0]} = {got[0]!r}, not its start value {start!r}")
        if not ctx.ok("reset in Initialization Mode", inst.reset(), inst):
            return
    again("resets in Step and Initialization Mode")
    ctx.ok("terminate", inst.terminate(), inst)
    ctx.at("reset in Terminated")
    if ctx.ok("reset in Terminated", inst.reset(), inst):
        again("reset in Terminated")
    ctx.free(inst)
    ctx.summary = (f"3 resets reproduce a {COMPARE_STEPS}-step run"
                   + (f" with {pert[0]} = {fmt(pert[1])}" if pert else ""))


@case("two-instances", "two instances stepped in turns give the runs of one instance each; messages "
                       "reach their own instance")
def two_instances(ctx: CaseContext) -> None:
    pert = ctx.perturbation()
    alone = {}
    for name, p in (("a", None), ("b", pert)):
        inst = ctx.initialized(f"alone-{name}")
        alone[name] = _run(ctx, inst, p, f"instance {name} alone")
        ctx.free(inst)
    a, b = ctx.initialized("a"), ctx.initialized("b")
    if pert:
        ctx.ok(f"set {pert[0]}", b.set({pert[0]: pert[1]}), b)
    both = {"a": [], "b": []}
    ctx.at("two instances in turns")
    for k in range(COMPARE_STEPS):
        for name, inst in (("a", a), ("b", b)):
            if not ctx.ok(f"instance {name}: doStep {k + 1}", inst.do_step(ctx.h), inst):
                return
            both[name].append(ctx.read_outputs(inst)[1])
    ok = all(ctx.same_runs(f"instance {n} beside the other", alone[n], both[n]) for n in ("a", "b"))
    if pert:
        a.clear_logs()
        b.clear_logs()
        ctx.at(f"NaN into instance b's {pert[0]}")
        b.set({pert[0]: math.nan})
        if a.logs and not b.logs:
            ctx.fail("a message about instance b arrived at instance a's logger")
    ctx.free(a)
    ctx.free(b)
    if ok:
        ctx.summary = f"independent over {COMPARE_STEPS} interleaved steps" + (
            f" (b with {pert[0]} = {fmt(pert[1])})" if pert else " (no input to tell them apart)")


class _Mallinfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                 "fsmblks", "uordblks", "fordblks", "keepcost")]


def _memory() -> Tuple[int, Optional[int]]:
    """(resident set size, bytes in use on the malloc heap or None): the heap counts what the FMU
    allocates even before it touches it; Python's small objects live outside it (pymalloc)."""
    try:
        with open("/proc/self/statm") as f:
            rss = int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        import resource

        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    try:
        fn = ctypes.CDLL(None).mallinfo2
        fn.restype = _Mallinfo2
        info = fn()
        heap: Optional[int] = info.uordblks + info.hblkhd
    except (AttributeError, OSError):
        heap = None
    return rss, heap


@case("memory", "a long run (--steps doSteps): resident and heap memory measured after a warm-up")
def memory(ctx: CaseContext) -> None:
    inst = ctx.initialized("memory", logging_on=False)
    warm = max(10, ctx.steps // 10)
    if not ctx.steps_ok(inst, warm, what="warm-up doStep"):
        return
    rss0, heap0 = _memory()
    samples = [(0, rss0, heap0)]
    n = max(ctx.steps - warm, MEMORY_SAMPLES)
    chunk = max(1, n // MEMORY_SAMPLES)
    started = time.perf_counter()
    ctx.at(f"{n} doSteps")
    done = 0
    while done < n:
        for _ in range(min(chunk, n - done)):
            s = inst.do_step(ctx.h)
            done += 1
            if s > WARNING:
                ctx.fail(f"doStep {warm + done} (t = {fmt(inst.time)}): {status_label(s)}{ctx.logs_hint(inst)}")
                return
        if not ctx.outputs_finite(inst, f"after doStep {warm + done}"):
            return
        samples.append((done, *_memory()))
    seconds = time.perf_counter() - started
    _, rss1, heap1 = samples[-1]
    rss_growth = rss1 - rss0
    growth = heap1 - heap0 if heap0 is not None and heap1 is not None else rss_growth
    ctx.metrics = {"steps": float(n), "seconds_per_step": seconds / n, "rss_start": float(rss0),
                   "rss_end": float(rss1), "rss_growth": float(rss_growth), "growth": float(growth)}
    if heap0 is not None:
        ctx.metrics.update(heap_start=float(heap0), heap_end=float(heap1))
    what = "heap" if heap0 is not None else "resident memory"
    text = (f"{what} grows by {growth / 1024:.0f} KiB over {n} steps ({growth / n:.0f} B/step; "
            f"RSS {rss0 / 2 ** 20:.1f} -> {rss1 / 2 ** 20:.1f} MiB)")
    if growth > ctx.leak_limit:
        ctx.fail(f"{text}: a leak (limit {ctx.leak_limit / 1024:.0f} KiB)")
    else:
        ctx.summary = f"{text}; {seconds / n * 1e6:.0f} us/step"


__all__: List[str] = []
