"""FMU state (FMI 2.0 section 2.1.8, FMI 3.0 section 2.2.6): get/set and serialize/deserialize
round trips reproduce a run exactly, also in a second instance; corrupt serialized states are
refused; a serialized state whose time is NaN/Inf is refused."""
from __future__ import annotations

import math
import struct
from typing import List

from .instance import ERROR, WARNING, status_label
from .probe import COMPARE_STEPS, CaseContext, fmt
from .registry import case


def _needs_state(ctx: CaseContext, serialize: bool) -> None:
    if not ctx.cs.canGetAndSetFMUstate:
        ctx.skip("canGetAndSetFMUstate is false")
    if serialize and not ctx.cs.canSerializeFMUstate:
        ctx.skip("canSerializeFMUstate is false")


@case("fmu-state", "get/set FMU state and serialize/deserialize reproduce a run exactly (also in a "
                   "second instance); corrupt serialized states refused; NULL states")
def fmu_state(ctx: CaseContext) -> None:
    _needs_state(ctx, serialize=False)
    pert = ctx.perturbation()
    inst = ctx.initialized("state")
    if pert:
        ctx.ok(f"set {pert[0]}", inst.set({pert[0]: pert[1]}), inst)
    if ctx.record(inst, 5, "before getFMUstate") is None:
        return
    ctx.at("getFMUstate")
    s, state = inst.get_fmu_state()
    if not ctx.ok("getFMUstate", s, inst):
        return
    t1 = inst.time
    first = ctx.record(inst, COMPARE_STEPS, "after getFMUstate")
    ctx.at("setFMUstate")
    if not ctx.ok("setFMUstate", inst.set_fmu_state(state), inst):
        return
    inst.time = t1
    ctx.same_runs("run after setFMUstate", first, ctx.record(inst, COMPARE_STEPS, "after setFMUstate"))
    ctx.at("getFMUstate into the existing state")
    s, state = inst.get_fmu_state(state)
    if not ctx.ok("getFMUstate into an existing state", s, inst):
        return
    t2 = inst.time
    ref = ctx.record(inst, COMPARE_STEPS, "reference run")

    def replay(what: str, target, st) -> None:
        if ctx.ok(f"setFMUstate {what}", target.set_fmu_state(st), target):
            target.time = t2
            ctx.same_runs(f"run after {what}", ref, ctx.record(target, COMPARE_STEPS, what))

    replay("after getFMUstate into the existing state", inst, state)
    serialized = ""
    if ctx.cs.canSerializeFMUstate:
        ctx.at("serializeFMUstate")
        s, data = inst.serialize_state(state)
        if not ctx.ok("serializeFMUstate", s, inst):
            return
        if not data:
            ctx.fail("serializeFMUstate gave no bytes")
            return
        s, state2 = inst.deserialize_state(data)
        if ctx.ok("deserializeFMUstate", s, inst):
            s, again = inst.serialize_state(state2)
            if s <= WARNING and again != data:
                ctx.warn("serializing the deserialized state gives other bytes")
            replay("a deserialized state", inst, state2)
            ctx.ok("freeFMUstate", inst.free_fmu_state(state2), inst)
        other = ctx.initialized("other")
        s, state3 = other.deserialize_state(data)
        if ctx.ok("deserializeFMUstate in a second instance", s, other):
            replay("the state deserialized in a second instance", other, state3)
            ctx.ok("freeFMUstate", other.free_fmu_state(state3), other)
        ctx.free(other)
        _corrupt_states(ctx, data)
        serialized = f", serialized ({len(data)} bytes)"
    ctx.at("freeFMUstate(NULL)")
    ctx.ok("freeFMUstate of a NULL state (ignored)", inst.free_fmu_state(inst.new_state()), inst)
    ctx.ok("freeFMUstate", inst.free_fmu_state(state), inst)
    ctx.free(inst)
    probe = ctx.initialized("null-state")
    ctx.at("setFMUstate(NULL)")
    s = probe.set_fmu_state(probe.new_state())
    if s <= WARNING:
        ctx.warn(f"setFMUstate with a NULL state: {status_label(s)}, expected Error")
    ctx.free(probe)
    ctx.summary = f"round trips exact over {COMPARE_STEPS} steps{serialized}"


def _corrupt_states(ctx: CaseContext, data: bytes) -> None:
    """Each corrupt blob on a fresh instance (an Error ends an instance)."""
    cases: List[tuple] = [(data[:-1], "truncated by one byte", ctx.fail), (b"", "empty", ctx.fail),
                          (data + b"\0", "one byte too long", ctx.warn), (bytes(len(data)), "all zeros", ctx.warn)]
    for blob, what, report in cases:
        inst = ctx.initialized("corrupt")
        ctx.at(f"deserializeFMUstate of a state {what}")
        s, st = inst.deserialize_state(blob)
        if s <= WARNING:
            report(f"deserializeFMUstate of a serialized state {what}: {status_label(s)}, expected Error")
        elif not inst.messages(ERROR):
            ctx.warn(f"deserializeFMUstate of a serialized state {what}: refused without an error message")
        ctx.free(inst)


@case("state-nan-time", "a serialized FMU state whose time is NaN or +Inf is refused (at deserialize, "
                        "setFMUstate or the next doStep)")
def state_nan_time(ctx: CaseContext) -> None:
    _needs_state(ctx, serialize=True)
    # a first step of an unusual length makes the time's bytes unmistakable in the serialized state
    h1 = ctx.h * 0.6180339887498949 if ctx.variable_steps else ctx.h
    inst = ctx.initialized("time")
    blobs, times = [], []
    for h in (h1, ctx.h):
        ctx.at(f"doStep {fmt(h)}, getFMUstate, serializeFMUstate")
        if not ctx.ok("doStep", inst.do_step(h), inst):
            return
        s, st = inst.get_fmu_state()
        if not ctx.ok("getFMUstate", s, inst):
            return
        s, data = inst.serialize_state(st)
        if not ctx.ok("serializeFMUstate", s, inst):
            return
        blobs.append(data)
        times.append(inst.time)
        inst.free_fmu_state(st)
    ctx.free(inst)
    b1, b2 = blobs
    p1, p2 = (struct.pack("d", t) for t in times)
    offsets = [k for k in range(len(b1) - 7) if len(b1) == len(b2) and b1[k:k + 8] == p1 and b2[k:k + 8] == p2]
    if not offsets:
        ctx.skip("the time is not stored as a double at a fixed place of the serialized state")
    for bad in (math.nan, math.inf):
        blob = bytearray(b2)
        for k in offsets:
            blob[k:k + 8] = struct.pack("d", bad)
        _nan_time_probe(ctx, bytes(blob), bad, times[1])
    ctx.summary = f"time at byte {offsets[0]} of {len(b2)}; NaN and Inf there refused"


def _nan_time_probe(ctx: CaseContext, blob: bytes, bad: float, t: float) -> None:
    inst = ctx.initialized("nan-time")
    label = f"a serialized state with time = {fmt(bad)}"
    ctx.at(f"deserializeFMUstate of {label}")
    s, st = inst.deserialize_state(blob)
    where = "deserializeFMUstate"
    if s <= WARNING:
        ctx.at(f"setFMUstate of {label}")
        s, where = inst.set_fmu_state(st), "setFMUstate"
    if s <= WARNING:
        ctx.at(f"doStep after setFMUstate of {label}")
        s, where = inst.do_step(ctx.h, t), "doStep"
        if s <= WARNING:
            _, out = ctx.nonfinite(inst)
            ctx.fail(f"{label} accepted by deserializeFMUstate, setFMUstate and the next doStep "
                     f"({status_label(s)}" + (f"; {', '.join(out[:3])} not finite" if out else "") + ")")
            ctx.free(inst)
            return
        ctx.warn(f"{label} accepted by deserializeFMUstate and setFMUstate, refused only by the next doStep")
    if not inst.messages(ERROR):
        ctx.warn(f"{label}: refused by {where} without an error message")
    ctx.free(inst)
