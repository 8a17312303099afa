"""Illegal call sequences (FMI 2.0 section 4.2.4 state machine of co-simulation, FMI 3.0 sections
2.3 and 4.2 states Instantiated, Initialization Mode, Step Mode, Terminated): each call on a fresh
instance brought to the state by legal calls; the FMU must return Error with a message, not
crash. And the legal but rarely used life-cycle calls (free in every state, freeInstance(NULL),
two instances of one name, a wrong GUID)."""
from __future__ import annotations

from typing import Callable, List, Optional, Tuple

from .instance import WARNING, Instance, InstantiationError, status_label, status_of
from .probe import Abort, CaseContext, finite
from .registry import case

Probe = Tuple[str, Callable[[Instance], int]]


def _calculated(v) -> bool:
    """Not settable before initialization either (initial exact/approx would be, FMI 2.0 4.2.4)."""
    return v.initial in (None, "calculated")


def _first(vars_) -> Optional[object]:
    return vars_[0] if vars_ else None


def _set_typed_probe(what: str, var, value) -> Probe:
    return (f"{what} ({var.name})", lambda inst: inst.set({var.name: value if var.type != "Boolean" else True}))


def _unknown_value_reference(ctx: CaseContext) -> int:
    return max(v.valueReference for v in ctx.md.modelVariables) + 1000


def _get_unknown(inst: Instance, vr: int) -> int:
    return inst.get_by_vr("Real" if inst.version == 2 else "Float64", [vr])[0]


def _run_probes(ctx: CaseContext, state: str, probes: List[Probe], prepare: Callable[[Instance], None]) -> None:
    for what, call in probes:
        inst = ctx.instantiated("probe")
        prepare(inst)
        inst.clear_logs()
        ctx.at(f"{what} in {state}")
        ctx.refused(f"{what} in {state}", call(inst), inst)
        ctx.free(inst)
    ctx.summary = f"{len(probes)} illegal calls in {state} refused"


def _common_setters(ctx: CaseContext, after_init: bool) -> List[Probe]:
    probes: List[Probe] = []
    md = ctx.md
    out = _first([v for v in ctx.variables("output", ("Real", "Float64"))
                  if after_init or _calculated(v)])
    if out is not None:
        probes.append(_set_typed_probe("set an output", out, 0.5))
    local = _first([v for v in md.modelVariables if v.causality in ("local", "calculatedParameter")
                    and ctx.scalar(v) and v.type in ("Real", "Float64") and (after_init or _calculated(v))])
    if local is not None:
        probes.append(_set_typed_probe(f"set a {local.causality}", local, 0.5))
    const = _first([v for v in md.modelVariables if v.variability == "constant" and ctx.scalar(v)
                    and v.type in ("Real", "Float64", "Integer", "Int32", "Boolean")])
    if const is not None:
        probes.append(_set_typed_probe("set a constant", const, 3))
    indep = _first([v for v in md.modelVariables if v.causality == "independent"
                    and v.type in ("Real", "Float64")])
    if indep is not None:
        probes.append(_set_typed_probe("set the independent variable", indep, 5.0))
    return probes


@case("calls-instantiated", "doStep, exitInitializationMode, terminate, getters and illegal setters "
                            "before initialization")
def calls_instantiated(ctx: CaseContext) -> None:
    probes: List[Probe] = [
        ("doStep before initialization", lambda inst: inst.do_step(ctx.h, ctx.t0)),
        ("exitInitializationMode before enterInitializationMode", lambda inst: inst.exit_initialization()),
        ("terminate before initialization", lambda inst: inst.terminate()),
    ]
    if ctx.real_outputs:
        name = ctx.real_outputs[0]
        probes.append((f"get an output ({name})", lambda inst: inst.get_status([name])[0]))
    probes += _common_setters(ctx, after_init=False)
    vr = _unknown_value_reference(ctx)
    probes.append((f"get an unknown value reference ({vr})", lambda inst: _get_unknown(inst, vr)))
    if ctx.version == 3:
        probes.append(("enterStepMode", lambda inst: status_of(inst.slave.fmi3EnterStepMode, inst.component)))
        probes.append(("enterEventMode (eventModeUsed = false)",
                       lambda inst: status_of(inst.slave.fmi3EnterEventMode, inst.component)))
    _run_probes(ctx, "Instantiated", probes, lambda inst: None)


def _enter_init(ctx: CaseContext, inst: Instance) -> None:
    ctx.at("enterInitializationMode")
    s = inst.enter_initialization(ctx.t0)
    if s > WARNING:
        raise Abort(f"enterInitializationMode: {status_label(s)}{ctx.logs_hint(inst)}")


def _setup_experiment(ctx: CaseContext):
    return lambda inst: inst.setup_experiment(ctx.t0)


@case("calls-initialization", "enterInitializationMode twice, doStep, setupExperiment/enterStepMode "
                              "in Initialization Mode")
def calls_initialization(ctx: CaseContext) -> None:
    probes: List[Probe] = [
        ("enterInitializationMode twice", lambda inst: inst.enter_initialization_mode(ctx.t0)),
        ("doStep", lambda inst: inst.do_step(ctx.h, ctx.t0)),
    ]
    if ctx.version == 2:
        probes.append(("setupExperiment", _setup_experiment(ctx)))
    else:
        probes.append(("enterStepMode", lambda inst: status_of(inst.slave.fmi3EnterStepMode, inst.component)))
    _run_probes(ctx, "Initialization Mode", probes, lambda inst: _enter_init(ctx, inst))


def _initialize(ctx: CaseContext, inst: Instance) -> None:
    _enter_init(ctx, inst)
    ctx.at("exitInitializationMode")
    s = inst.exit_initialization()
    if s > WARNING:
        raise Abort(f"exitInitializationMode: {status_label(s)}{ctx.logs_hint(inst)}")


@case("calls-step", "initialization calls again, fixed parameters and outputs set in Step Mode")
def calls_step(ctx: CaseContext) -> None:
    probes: List[Probe] = [
        ("enterInitializationMode again", lambda inst: inst.enter_initialization_mode(ctx.t0)),
        ("exitInitializationMode again", lambda inst: inst.exit_initialization()),
    ]
    if ctx.version == 2:
        probes.append(("setupExperiment", _setup_experiment(ctx)))
    else:
        probes.append(("enterEventMode (eventModeUsed = false)",
                       lambda inst: status_of(inst.slave.fmi3EnterEventMode, inst.component)))
        probes.append(("enterStepMode", lambda inst: status_of(inst.slave.fmi3EnterStepMode, inst.component)))
    fixed = _first(ctx.parameters(("fixed",)))
    if fixed is not None:
        value = 1 if fixed.type not in ("Real", "Float64", "Float32") else 0.5
        probes.append(_set_typed_probe("set a fixed parameter", fixed, value))
    probes += [p for p in _common_setters(ctx, after_init=True) if not p[0].startswith("set a constant")]
    _run_probes(ctx, "Step Mode", probes, lambda inst: _initialize(ctx, inst))


def _terminated(ctx: CaseContext, inst: Instance) -> None:
    _initialize(ctx, inst)
    ctx.at("doStep, terminate")
    if not ctx.ok("doStep", inst.do_step(ctx.h), inst) or not ctx.ok("terminate", inst.terminate(), inst):
        raise Abort("could not reach Terminated")


@case("calls-terminated", "getters (legal) and doStep, terminate, setters, initialization after terminate")
def calls_terminated(ctx: CaseContext) -> None:
    inst = ctx.instantiated("getter")
    _initialize(ctx, inst)
    ctx.ok("doStep", inst.do_step(ctx.h), inst)
    before = ctx.read_outputs(inst)
    ctx.ok("terminate", inst.terminate(), inst)
    ctx.at("get outputs after terminate")
    after = ctx.read_outputs(inst)
    if after[0] > WARNING:
        ctx.fail(f"get outputs after terminate (legal): {status_label(after[0])}")
    elif after[1] != before[1] and finite(before[1]):
        ctx.warn(f"outputs change at terminate: {before[1]} -> {after[1]}")
    ctx.free(inst)
    probes: List[Probe] = [
        ("doStep", lambda inst: inst.do_step(ctx.h)),
        ("terminate twice", lambda inst: inst.terminate()),
        ("enterInitializationMode", lambda inst: inst.enter_initialization_mode(ctx.t0)),
        ("exitInitializationMode", lambda inst: inst.exit_initialization()),
    ]
    settable = _first(ctx.inputs) or _first(ctx.parameters(("tunable",)))
    if settable is not None:
        probes.append(_set_typed_probe("set a value", settable, settable.start or 0))
    _run_probes(ctx, "Terminated", probes, lambda inst: _terminated(ctx, inst))


@case("instances", "freeInstance in every state and of NULL, two instances of one name, a wrong GUID")
def instances(ctx: CaseContext) -> None:
    v = ctx.version
    ctx.at("freeInstance(NULL)")
    getattr(ctx.library, f"fmi{v}FreeInstance")(None)           # FMI 2.0 2.1.5, FMI 3.0 2.3.1: ignored

    def in_state(state: str) -> None:
        inst = ctx.instantiated(f"free-{state}")
        if state != "instantiated":
            _enter_init(ctx, inst)
        if state in ("step", "refused-step", "terminated"):
            ctx.ok("exitInitializationMode", inst.exit_initialization(), inst)
        if state == "refused-step":
            ctx.at("doStep h < 0 before free")
            inst.do_step(-ctx.h)
        if state == "terminated":
            ctx.ok("doStep", inst.do_step(ctx.h), inst)
            ctx.ok("terminate", inst.terminate(), inst)
        ctx.free(inst)

    states = ("instantiated", "initialization", "step", "refused-step", "terminated")
    for state in states:
        in_state(state)
    # two instances of the same name at once
    a, b = ctx.initialized("twin"), ctx.initialized("twin")
    for inst in (a, b):
        ctx.ok("doStep of one of two instances named 'twin'", inst.do_step(ctx.h), inst)
    ctx.free(a)
    ctx.ok("doStep of the remaining 'twin' after freeing the other", b.do_step(ctx.h), b)
    ctx.free(b)
    # a wrong GUID / instantiation token must be refused (FMI 2.0 2.1.5 fmi2Instantiate)
    inst = ctx.instance("wrong-guid")
    ctx.at("instantiate with a wrong GUID")
    try:
        inst.instantiate(guid="{00000000-0000-0000-0000-000000000000}")
        ctx.warn("instantiate with a wrong GUID/instantiationToken returned an instance")
    except InstantiationError:
        pass
    ctx.free(inst)
    if v == 2 and ctx.md.modelExchange is None:
        inst = ctx.instance("as-me")
        ctx.at("instantiate as model exchange")
        try:
            inst.instantiate(model_exchange=True)
            ctx.warn("fmi2Instantiate(fmi2ModelExchange) of a co-simulation-only FMU returned an instance")
        except InstantiationError:
            pass
        ctx.free(inst)
    ctx.summary = (f"freeInstance(NULL) and in {len(states)} states, two instances of one name, "
                   "a wrong GUID refused")

