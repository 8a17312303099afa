"""Interfaces of the inverse NARX controller FMUs (one model file, fmus/controller/narx_inverse.c):

* `NARX_Inverse` — direct inverse control of the motor drive (S3 §4) with the inverse net of
  fmus/models/InductionMotorDrive/inverse.onnx, optionally with a parallel PID (S2 Fig. 15,
  structure 2); by default with the integral correction of the net's reference (`withIntegral`,
  beyond the source: the static error of the fit cannot remain); the forward net of
  fmus/models/InductionMotorDrive/forward.onnx travels too, for IMC and the `predictive` mode (beyond
  the sources: predictive control with the forward net, the motor study's NARX_MPC);
* `NARX_Chemostat` — the chemostat's three structures of S2 Figs. 14-16: direct inverse, inverse + PID
  (`withPID`) and IMC (`withIMC`: the forward net of fmus/models/Chemostat/forward.onnx in
  parallel with the plant, the filtered model–plant difference fed back to the reference).

Each build names the signals for its plant: the C sees roles (VR_REF, VR_Y, VR_U, …) that
model_config.h maps to the variables declared here. The nets travel in resources/ and their C is
generated from those files."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from ..nn import load_onnx
from .controller_fmus import CTRL_DIR, MODELS_DIR, controller_guid
from .fmu_builder import BUILD_DIR, FmuSources, generated_dir
from .onnx_to_c import write_c
from .variables import FmuModel, Variable

TAU_CORRECTION_HORIZONS = 2.0                  # default tauCorrection = 2 d T_s (see narx_variables)
CORRECTION_NODES = 11                          # nodes of the scheduled correction over the net's reference range
NARX_NXS = 21 + CORRECTION_NODES               # narx_inverse.c's state slots but the d-sample reference history
                                               # and the forward regressor's lags beyond 2 + 2
CORRECTION_SHARE = 0.05                        # default correctionMax: 5 % of the net's reference range
# the motor's reference governor: refRateMax half the breakdown acceleration T_b / J = 1.51 N.m / 0.01 kg.m2
# (1442 rpm/s, experiments/motor_limits.py), the other half the margin the inverter's lag and the slip
# need; refAccelMax reaches that rate in 1.5 inverter time constants (0.3 s). A 700 -> 1390 rpm jump
# becomes a 1.26-s trajectory (docs/motor/control.md measures what it buys and costs)
GOVERNOR_RATE = 720.0                          # rpm/s
GOVERNOR_ACCEL = GOVERNOR_RATE / (1.5 * 0.2)   # rpm/s2
# The governed reference waits while the measured speed is further behind it than 1.25 of the lead its
# trajectory has by construction (refRateMax d T_s; NARX_MPC with d = 6: 600 rpm/s x 6 x 25 ms = 90 rpm, so
# 112 rpm). In R1-R5 the lead reaches about 108 rpm, when the drive starts from rest; in a start from rest
# against a load (experiments.motor.offtest START_CASES) the drive turns backwards while the trajectory runs
# on, the lead was 300+ rpm when the drive caught up, and NARX_MPC overshot by up to 24 %
# (docs/motor/forward-refinement.md, "Loaded starts: the governed reference waits")
REF_LEAD_HORIZONS = 1.25
# the predictive mode (beyond the sources; narx_inverse.c): horizon and first move block in samples, the
# move scale (u unit per y unit: a move of 0.1 V costs as much as 1 rpm of error on one sample), the
# Gauss-Newton budget, the filter of the model-plant difference (s)
MPC_MAX, MPC_MAX_BLOCKS = 80, 6               # largest horizon and number of move blocks (the C's buffers)
MPC_BLOCKS = 2
# the predictive mode's integral correction (withIntegral): slow, 3 s, only to take out what the command limits
# leave of the bias (tachometer noise clipped at 10 V under the rated load has a biased mean; d_hat removes the rest)
MPC_TAU_CORRECTION = 3.0                       # s
MPC_HORIZON, MPC_BLOCK, MPC_ITERATIONS, MPC_FILTER, MPC_OBSERVER_GAIN = 40, 10, 8, 0.2, 1.0
# The move scale and NARX_MPC's governor rate, chosen over the 10 identification seeds of the study (1100-1109)
# and checked on 10 others (1110-1119) with the tachometer noise on (docs/motor/control.md): worst band
# excursion beyond Table 2, median seed, 0.39 -> 0.26 points (held out: 0.47 -> 0.30), R1 met on every
# seed and R5 on every seed but held-out 1117 either way (docs/motor/forward-refinement.md; 1117: the
# sensitivity check below). A smaller move scale damps the answer to the noise fed back through the predictor's
# state; the slower trajectory (600 of the 720 rpm/s the drive's torque allows at half its breakdown
# acceleration) leaves the forward net less dynamic error at its end. Noise-free the smaller scale is not
# better (0.37 -> 0.46 points): it trades dynamic accuracy for noise rejection. With forward nets of more lags
# (identification.FORWARD_ENSEMBLE, seventh session) the move weight is what lags the sine: with 4 + 4 lags 0.015
# V/rpm leaves R3 at -0.7 ... +0.6 % even noise-free, 0.03 -0.4 ... +0.3 % with the noise on. Median seed, study /
# held out: 4 + 4 lags 0.30 / 0.28 -> 0.16 / 0.16 points, 6 + 6 lags (the default) 0.31 / 0.33 -> 0.15 / 0.08
# (docs/motor/forward-refinement.md, "More lags in the forward net").
MPC_MOVE_SCALE = 0.03                          # V/rpm (0.015 with S3 Eq. 28's 2 + 2 lags)
MPC_GOVERNOR_RATE = 600.0                      # rpm/s, NARX_MPC's refRateMax (the FMU's default stays GOVERNOR_RATE)
MPC_TAU_BIAS_RECURSION = 0.0                   # s, the bias split (0: all of the bias in the recursion)
# The ageing bias filter (narx_inverse.c, ninth session): the bias's time constant grows from tauFilter (0.2 s) to
# tauBiasSlow while a filter of the same one-step error with tauFilter stays within biasJump of it, and starts again
# from that filter when they part; the integral correction holds while the filter is young. With the forward
# ensemble on the dynamic record what was left of the bands was the tachometer noise through d_hat (control.md,
# noise-free inside Table 2); one slower filter narrowed them but doubled the load recovery off the tests
# (tauFilter 0.5 s, docs/motor/forward-refinement.md). Median seed beyond Table 2, NARX_MPC alone
# (experiments.motor.sweep; study seeds 1100-1109 / held out 1110-1119): off 0.08 / 0.08 points, tauBiasSlow 1 s
# 0.02 / -0.01, 1.5 s -0.01 / -0.01, 2 s -0.01 / -0.01, 3 s -0.02 / -0.01; R1 and R5 10/10 throughout. 2 s, the
# middle of the plateau. biasJump: the parting under the noise alone has a sd of 0.49 rpm (R1's steady state,
# tauBiasSlow 1 s), 2.5 rpm is 5 of them, and the rated load's passes it in the third sample after the step; 1.5
# rpm (too many restarts) 0.03 points beyond, 4 rpm -0.02 (tauBiasSlow 1.5 s). Off the tests (experiments.motor.
# offtest, study seeds x 3 noise seeds) the load recovery at 600-1000 rpm is faster than with the one 0.2-s
# filter: the correction no longer winds up on the load's dip (forward-refinement.md, "The ageing bias filter").
MPC_TAU_BIAS_SLOW, MPC_BIAS_JUMP = 2.0, 2.5     # s, rpm
# The predictive mode's sensitivity check (narx_inverse.c): where the forward net's mean answer over the horizon
# to more command is below this share of the full-scale gain (the nets' reference range over their command
# range, 150 rpm/V for the motor), its optimum is not used and the command moves by an integral step on the
# full-scale gain, time constant d T_s. The answer is taken at the chosen commands and at the last command held
# (at either the net can be off its data: on the check at the optimum alone the controller alternated between
# the step's command and the net's). Held-out identification seed 1117's net answers -10 ... -33 rpm/V at the
# rated load's states, the nets ~+100 rpm/V along the tests elsewhere. The time constant was chosen on the
# study's seeds (1100-1109, noise on): d T_s leaves their median band excursion at 0.26 points, 2 d T_s
# (tauCorrection's rule) makes it 0.30; both bring seed 1117 back within 1 s (docs/motor/forward-refinement.md).
MPC_GAIN_FLOOR = 0.1
# The predictive mode's limit hold (narx_inverse.c): a last command at its limit stays there while the speed is
# more than one tachometer sigma short of the reference. Under the rated load at 1390 rpm the drive needs exactly
# 10 V; the predictor's bias, noise included and amplified by the net's persistence at a loaded state the no-load
# identification never saw, otherwise backs the command off and the speed hangs 0.5-1 % low until the slow
# correction has wound up (study seeds 1102, 1105, 1108 with 5000 + 5000 identification samples: R5 back within
# 1 s after 1.9 s; with the hold 0.78-0.80 s, bands unchanged within 0.01 points; docs/motor/forward-refinement.md,
# sixth session). correctionWindow (opt-in, 0: correctionMax) narrows the error range the correction integrates
# in: 15 rpm narrows NARX_MPC's bands (median seed 0.17 -> 0.15 points, held out 0.27 -> 0.23) and speeds up the
# median low-speed load recovery off the tests, but one study seed's 600-rpm load run then stays 1 % low for the
# whole load.
MPC_LIMIT_HOLD = 4.5                           # rpm (the tachometer's sigma, identification.NOISE_RPM)
MPC_FALLBACK_HORIZONS = 1.0                    # default mpcFallbackTau = d T_s
INPUTS = ("r_next", "y", "y_1", "u_1")         # the inverse NARX net's graph inputs (nn.narx.INVERSE_INPUTS)
MODEL_FILES = (CTRL_DIR / "narx_inverse.c", CTRL_DIR / "nn_resource.h")


@dataclass(frozen=True)
class NarxController:
    """What differs between the plants: names, units, defaults, nets, timing."""
    identifier: str
    plant: str                                 # fmus/models/<plant>/ holds the nets
    summary: str
    ref: str                                   # reference input r(t+1)
    y: str                                     # measured output y(t)
    u: str                                     # command output
    y_unit: str
    u_unit: str
    y_what: str                                # "speed", "substrate concentration S"
    u_what: str
    y_start: Tuple[str, float]                 # (name, default) of y(t-1) before the first sample
    u_start: Tuple[str, float]
    u_limits: Tuple[str, str]                  # names of the command limits (defaults: the net's range)
    pid: Dict[str, float]                      # Kp (u per y unit), Ti, Td (s)
    kp_unit: str                               # unit of Kp
    integral_unit: str                         # unit of the error's integral
    rate_unit: str                             # unit of the reference's rate (refRateMax)
    accel_unit: str                            # and of its acceleration (refAccelMax)
    sampling_time: float                       # s
    stop_time: float                           # s
    with_integral: bool = False                # default of withIntegral (the integral correction)
    with_governor: bool = False                # default of withGovernor (the reference's rate limit)
    ref_rate: float = 0.0                      # default refRateMax, y unit per s (0: no default rate)
    ref_accel: float = 0.0                     # default refAccelMax, y unit per s² (0: no acceleration limit)
    ref_lead: float = 0.0                      # default refLeadHorizons (0: the governed reference never waits)
    scheduled_correction: bool = False         # default of scheduledCorrection
    with_forward: bool = False                 # IMC: forward net inside
    tau_filter: float = 0.0                    # s, IMC filter time constant default
    y_model: str = ""                          # IMC: the forward net's output variable
    forward_output: Optional[str] = None       # graph output name of forward.onnx (None: any single one)
    with_predictive: bool = False              # the predictive mode with the forward net (needs with_forward)
    extra: Dict[str, str] = field(default_factory=dict)

    def onnx(self, kind: str) -> Path:
        return MODELS_DIR / self.plant / f"{kind}.onnx"

    @property
    def rebuild_hint(self) -> str:
        return f"neurocosim build --only {self.identifier}, around fmus/models/{self.plant}/*.onnx"


MOTOR = NarxController(
    identifier="NARX_Inverse", plant="InductionMotorDrive",
    summary="Direct inverse NARX control of the motor drive, optional parallel PID (S3 §4, S2 Fig. 15)",
    ref="speed_ref", y="speed", u="u", y_unit="rpm", u_unit="V", y_what="speed (tachometer)",
    u_what="inverter command", y_start=("speedStart", 0.0), u_start=("uStart", 0.0), u_limits=("uMin", "uMax"),
    # a slow trim that removes the direct inverse's offset (V per rpm, s)
    pid={"Kp": 0.002, "Ti": 0.5, "Td": 0.0}, kp_unit="V/rpm", integral_unit="rpm.s", rate_unit="rpm/s",
    accel_unit="rpm/s2", sampling_time=0.025, stop_time=12.0,
    # a naively wired speed controller should hold the speed it is given: the correction is on
    with_integral=True,
    # ... and follow a jump of it without overshoot: the reference given to the net is rate limited
    # to what the drive can follow with its command inside the limits (GOVERNOR_RATE)
    with_governor=True, ref_rate=GOVERNOR_RATE, ref_accel=GOVERNOR_ACCEL, scheduled_correction=True,
    # ... and wait for a drive that a load holds back (REF_LEAD_HORIZONS)
    ref_lead=REF_LEAD_HORIZONS,
    # the forward net travels too: IMC and the predictive mode (beyond the sources) run it
    with_forward=True, tau_filter=MPC_FILTER, y_model="speed_model", with_predictive=True)

CHEMOSTAT = NarxController(
    identifier="NARX_Chemostat", plant="Chemostat",
    summary="Inverse NNARX control of the chemostat: direct inverse, inverse + PID or IMC with the forward net "
            "(S2 Figs. 14-16, chemostat example)",
    ref="S_ref", y="S", u="D", y_unit="g/L", u_unit="1/min", y_what="substrate concentration S (measured)",
    u_what="dilution rate", y_start=("S_start", 1.0), u_start=("D_start", 0.25), u_limits=("D_min", "D_max"),
    # Ziegler-Nichols (experiments.chemostat.control.ziegler_nichols, recorded in ssp/tuning/)
    pid={"Kp": 0.0, "Ti": 60.0, "Td": 0.0}, kp_unit="L/(g.min)", integral_unit="g.s/L",
    rate_unit="g/(L.s)", accel_unit="g/(L.s2)", sampling_time=6.0, stop_time=6000.0,
    with_forward=True, tau_filter=30.0, y_model="S_model")

CONTROLLERS = {c.identifier: c for c in (MOTOR, CHEMOSTAT)}


def full_scale_gain(ref_range, u_range) -> float:
    """The nets' reference range over their command range (y unit per u unit): the sensitivity check's scale."""
    return (float(ref_range[1]) - float(ref_range[0])) / (float(u_range[1]) - float(u_range[0]))


def narx_variables(c: NarxController, u_range, horizon: int = 1, ref_range=(0.0, 1.0)) -> List[Variable]:
    """The interface; `ref_range` is the net's training range of its reference input (the default
    bound of the integral correction). The correction's default time constant is 2 d T_s: the
    inverse brings the output to its reference input in about d samples, so the integral around
    that delay has 90° − 1/2 rad ≈ 61° of phase margin."""
    V = Variable
    lo, hi = (float(a) for a in u_range)
    tau_corr = TAU_CORRECTION_HORIZONS * horizon * c.sampling_time
    corr_max = CORRECTION_SHARE * (float(ref_range[1]) - float(ref_range[0]))
    yu, uu = c.y_unit, c.u_unit
    ahead = "the next sample r(t+1)" if horizon == 1 else f"{horizon} samples ahead r(t+{horizon})"
    vs = [
        V("time", "independent", "continuous", unit="s", description="Simulation time"),
        V(c.ref, "input", "continuous", start=c.y_start[1], unit=yu, min=-1e5, max=1e5,
          description=f"Reference for {ahead}, {yu} (the inverse net's horizon)"),
        V(c.y, "input", "continuous", start=c.y_start[1], unit=yu, min=-1e5, max=1e5,
          description=f"Measured {c.y_what} y(t)"),
        V(c.u, "output", "discrete", unit=uu, description=f"{c.u_what[0].upper()}{c.u_what[1:]}, held over the next sample"),
        V(f"{c.u}_nn", "local", "discrete", unit=uu, description="Inverse net's command NN_inv(r(t+1), y(t), y(t-1), u(t-1))"
          + (" (IMC: r* and the model's outputs)" if c.with_forward else "")),
        V(f"{c.u}_pid", "local", "discrete", unit=uu, description="Parallel PID's command (withPID)"),
        V("error", "local", "discrete", unit=yu, description="r - y at the last sample"),
        V("integral", "local", "discrete", unit=c.integral_unit, description="PID integral of the error"),
        V("withPID", "parameter", "fixed", type="Boolean", start=0.0,
          description="Add the parallel PID to the inverse net (S2 Fig. 15)"),
        V("Kp", "parameter", "fixed", start=c.pid["Kp"], unit=c.kp_unit, min=0.0,
          description=f"PID gain ({uu} per {yu})"),
        V("Ti", "parameter", "fixed", start=c.pid["Ti"], unit="s", min=0.0, description="PID integral time"),
        V("Td", "parameter", "fixed", start=c.pid["Td"], unit="s", min=0.0, description="PID derivative time"),
        V("withIntegral", "parameter", "fixed", type="Boolean", start=float(c.with_integral),
          description="Integral correction of the direct inverse (beyond the sources): z += h/tauCorrection "
                      "(r(t) - y(t)) is added to the net's reference input, r(t) being the reference input of d "
                      "samples ago; no integration into a saturated command; off while withPID"
                      + (" or withIMC" if c.with_forward else "") + " is set"),
        V("tauCorrection", "parameter", "fixed", start=tau_corr, unit="s", min=0.0,
          description="Time constant of the integral correction (default 2 d T_s)"),
        V("correctionMax", "parameter", "fixed", start=corr_max, unit=yu, min=0.0,
          description="Bound on |correction|, and (correctionWindow 0) the error beyond which it is not "
                      "integrated (a transient, not a static error; default 5 % of the net's reference range)"),
        V("correctionWindow", "parameter", "fixed", start=0.0, unit=yu, min=0.0,
          description="The error beyond which the correction is not integrated (0: correctionMax)"),
        V("correction", "local", "discrete", unit=yu,
          description="Integral correction z added to the net's reference input (withIntegral)"),
        V("scheduledCorrection", "parameter", "fixed", type="Boolean", start=float(c.scheduled_correction),
          description=f"The integral correction scheduled over the reference (beyond the sources): {CORRECTION_NODES} "
                      "nodes evenly over the net's reference range, the correction at r linear between them, each "
                      "error integrated into the nodes around the reference it belongs to, so that a jump between "
                      "operating points does not carry one point's correction to the other; off: one value"),
        V("withGovernor", "parameter", "fixed", type="Boolean", start=float(c.with_governor),
          description="Reference governor (beyond the sources): the reference input is rate limited to refRateMax "
                      "before the net (and the PID, the correction) sees it, starting at the first measurement; "
                      "the integrators hold while it limits and for 2 d samples after"),
        V("refRateMax", "parameter", "fixed", start=c.ref_rate, unit=c.rate_unit, min=0.0,
          description="Largest rate of the governed reference (withGovernor)"),
        V("refAccelMax", "parameter", "fixed", start=c.ref_accel, unit=c.accel_unit, min=0.0,
          description="Largest acceleration of the governed reference (withGovernor; 0: the rate limit alone)"),
        V("refLeadHorizons", "parameter", "fixed", start=c.ref_lead, unit="1", min=0.0,
          description="Largest lead of the governed reference over the measurement (withGovernor), in units of "
                      "refRateMax d T_s (the lead its trajectory has by construction, d the net's horizon): while "
                      "the governed reference moves away from a measurement further behind than that, it waits "
                      "(rate 0) for the drive; 0: no limit"),
        V("refGoverned", "local", "discrete", unit=yu,
          description="The reference input as the net gets it (withGovernor: rate limited)"),
        V(c.u_limits[0], "parameter", "fixed", start=lo, unit=uu, description="Lower command limit (the net's training range)"),
        V(c.u_limits[1], "parameter", "fixed", start=hi, unit=uu, description="Upper command limit (the net's training range)"),
        V(c.u_start[0], "parameter", "fixed", start=c.u_start[1], unit=uu, description="u(t-1) before the first sample"),
        V(c.y_start[0], "parameter", "fixed", start=c.y_start[1], unit=yu,
          description="y(t-1) (and the model's outputs) before the first sample"),
        V("horizon", "local", "constant", type="Integer", start=horizon,
          description="Horizon d of the inverse net u(t) = NN(y(t+d), y(t), y(t-1), u(t-1)), samples: the reference "
                      "input is r(t+d)"),
    ]
    if c.with_forward:
        vs += [
            V(c.y_model, "local", "discrete", unit=yu,
              description="Forward net's output in parallel with the plant, NN_fwd(ym(t-1), ym(t-2), u(t-1), u(t-2))"),
            V("d_hat", "local", "discrete", unit=yu, description="Filtered model-plant difference fed back (IMC)"),
            V("withIMC", "parameter", "fixed", type="Boolean", start=0.0,
              description="Internal model control with the forward net (S2 Fig. 16)"),
            V("tauFilter", "parameter", "fixed", start=c.tau_filter, unit="s", min=0.0,
              description="Time constant of the IMC filter on the model-plant difference (0: none)"),
        ]
    if c.with_predictive:
        if not c.with_forward:
            raise ValueError(f"{c.identifier}: the predictive mode needs the forward net (with_forward)")
        vs += [
            V("predictive", "parameter", "fixed", type="Boolean", start=0.0,
              description="Predictive control with the forward net (beyond the sources): at every sample the command "
                          "of the first of two move blocks that minimises the squared error of the forward net's "
                          "prediction (parallel model + d_hat, as IMC) to the governed reference over mpcHorizon "
                          "samples plus the weighted squared moves; excludes withPID and withIMC, the integral "
                          "correction is off"),
            V("mpcHorizon", "parameter", "fixed", type="Integer", start=float(MPC_HORIZON), min=1, max=MPC_MAX,
              description=f"Prediction horizon N, samples (at most {MPC_MAX})"),
            V("mpcBlock", "parameter", "fixed", type="Integer", start=float(MPC_BLOCK), min=1,
              description="Length of each move block but the last, samples (the last holds to the horizon's end)"),
            V("mpcBlocks", "parameter", "fixed", type="Integer", start=float(MPC_BLOCKS), min=1, max=MPC_MAX_BLOCKS,
              description=f"Number of move blocks, each a held command the solver chooses (at most {MPC_MAX_BLOCKS})"),
            V("mpcMoveScale", "parameter", "fixed", start=MPC_MOVE_SCALE, unit=c.kp_unit, min=0.0,
              description=f"The command move ({uu}) that costs as much as 1 {yu} of predicted error on one sample: "
                          "the moves (u1 - u(t-1))^2 + (u2 - u1)^2 are weighted by 1 / mpcMoveScale^2 (0: no weight)"),
            V("mpcIterations", "parameter", "fixed", type="Integer", start=float(MPC_ITERATIONS), min=1, max=50,
              description="Gauss-Newton iterations per sample (a fixed budget)"),
            V("mpcObserverGain", "parameter", "fixed", start=MPC_OBSERVER_GAIN, unit="1", min=0.0, max=1.0,
              description="Share of the forward net's one-step error by which the predictor's state is moved to the "
                          "measurement (0: the parallel model of IMC, 1: the measured speeds); the rest is integrated "
                          "into the bias d_hat with the time constant tauFilter"),
            V("tauBiasRecursion", "parameter", "fixed", start=MPC_TAU_BIAS_RECURSION, unit="s", min=0.0,
              description="The bias split (beyond the sources): d_hat filtered further with this time constant is the "
                          "part of the bias inside the prediction's recursion, the rest an output offset added to every "
                          "predicted output and not fed back (in the recursion a bias is amplified by the forward net's "
                          "persistence over the horizon, tachometer noise included); 0: all of d_hat in the recursion"),
            V("tauBiasSlow", "parameter", "fixed", start=MPC_TAU_BIAS_SLOW, unit="s", min=0.0,
              description="The ageing bias filter (beyond the sources): above tauFilter, the bias filter's time "
                          "constant grows by one sampling time per sample from tauFilter up to this while a filter of "
                          "the same one-step error with tauFilter stays within biasJump of the bias; when they part "
                          "by more, the bias is set to that filter's value and the time constant to tauFilter again "
                          "(a load step is followed fast, the noise of a steady state averaged longer); 0: tauFilter"),
            V("biasJump", "parameter", "fixed", start=MPC_BIAS_JUMP, unit=yu, min=0.0,
              description="The ageing bias filter's threshold: the parting of its fast filter (tauFilter) and the bias "
                          f"({yu}) beyond which the bias starts again from the fast filter (tauBiasSlow)"),
            V("mpcLimitHold", "parameter", "fixed", start=MPC_LIMIT_HOLD, unit=yu, min=0.0,
              description="The limit hold (beyond the sources): a last command at its limit stays there while the "
                          f"error r(t) - y(t) pushes into it by more than this ({yu}; 0: off). Under a load the "
                          "forward net never saw its prediction can back the command off the limit the drive needs"),
            V("mpcGainFloor", "parameter", "fixed", start=MPC_GAIN_FLOOR, unit="1", min=0.0,
              description="The sensitivity check (beyond the sources): where the forward net's mean answer over the "
                          "horizon to a raised command is below this share of the full-scale gain "
                          f"({full_scale_gain(ref_range, u_range):g} {yu}/{uu}), "
                          "the prediction is off the net's data and not used: the command moves by "
                          "h / mpcFallbackTau (r_g - y) / full-scale gain instead (0: no check)"),
            V("mpcFallbackTau", "parameter", "fixed", start=MPC_FALLBACK_HORIZONS * horizon * c.sampling_time, unit="s",
              min=0.0, description="Time constant of the integral step the sensitivity check falls back to (default d T_s)"),
            V("mpcFallback", "local", "discrete", type="Boolean", start=0.0,
              description="The last command came from the sensitivity check's integral step, not the prediction"),
            V("mpcCost", "local", "discrete", description=f"The cost of the chosen commands (predictive), {yu} squared"),
        ]
    return vs


def _role_defines(c: NarxController) -> Dict[str, str]:
    from .variables import c_identifier

    roles = {"VR_REF": c.ref, "VR_Y": c.y, "VR_U": c.u, "VR_U_NN": f"{c.u}_nn", "VR_U_PID": f"{c.u}_pid",
             "VR_U_MIN": c.u_limits[0], "VR_U_MAX": c.u_limits[1], "VR_U_START": c.u_start[0],
             "VR_Y_START": c.y_start[0]}
    if c.with_forward:
        roles["VR_Y_MODEL"] = c.y_model
    out = {k: f"VR_{c_identifier(v)}" for k, v in roles.items()}
    out["NARX_HAS_FORWARD"] = "1" if c.with_forward else "0"
    out["NARX_HAS_PREDICTIVE"] = "1" if c.with_predictive else "0"
    out["NARX_MPC_MAX"] = str(MPC_MAX)
    out["NARX_MPC_BLOCKS"] = str(MPC_MAX_BLOCKS)
    out["NN_REBUILD_HINT"] = f'"{c.rebuild_hint}"'
    return out


def forward_net_lags(forward: Path) -> Tuple[int, int]:
    """(n_y, n_u) of a forward NARX net's ONNX file (inputs y_1 … y_ny, u_1 … u_nu, nn.narx.forward_inputs; one
    output); ValueError for another net."""
    from ..nn.narx import forward_lags

    fnet, _ = load_onnx(forward)
    try:
        lags = forward_lags(fnet)
    except ValueError as exc:
        raise ValueError(f"{forward}: {exc}") from None
    if len(fnet.output_names) != 1:
        raise ValueError(f"{forward}: a forward NARX net has one output, got {fnet.output_names}")
    return lags


def narx_model(c: NarxController, inverse: Path, forward: Optional[Path] = None) -> FmuModel:
    net, meta = load_onnx(inverse)
    if tuple(net.input_names) != INPUTS or tuple(net.output_names) != ("u",):
        raise ValueError(f"{inverse}: an inverse NARX net has inputs (r_next, y, y_1, u_1) and output u, "
                         f"got {net.input_names} -> {net.output_names}")
    blobs = [Path(inverse).read_bytes()]
    lags = (2, 2)
    if c.with_forward:
        lags = forward_net_lags(forward)
        blobs.append(Path(forward).read_bytes())
    horizon = int(meta.get("horizon_samples", 1))
    variables = narx_variables(c, net.output_ranges[0], horizon, net.input_ranges[0])
    blobs += [p.read_bytes() for p in MODEL_FILES]
    return FmuModel(identifier=c.identifier,
                    description=f"{c.summary}, with {Path(inverse).name} ({meta.get('model', 'inverse NARX net')})"
                                + (f" and {Path(forward).name}" if c.with_forward else ""),
                    guid=controller_guid(c.identifier, variables, blobs), variables=variables, stop_time=c.stop_time,
                    step_size=c.sampling_time, n_states=NARX_NXS + horizon + sum(lags) - 4, n_work=0,
                    sources=["narx_inverse.c"],
                    c_defines={**_role_defines(c), "NARX_HORIZON": str(horizon), "NARX_CORR_NODES": str(CORRECTION_NODES),
                               "NARX_FWD_NY": str(lags[0]), "NARX_FWD_NU": str(lags[1]),
                               "NARX_REF_LO": repr(float(net.input_ranges[0][0])),
                               "NARX_REF_HI": repr(float(net.input_ranges[0][1])),
                               "NARX_FULL_SCALE_GAIN": repr(full_scale_gain(net.input_ranges[0], net.output_ranges[0]))})


def narx_sources(work_dir: Path = BUILD_DIR, onnx: Optional[Path] = None, forward: Optional[Path] = None,
                 controller: NarxController = MOTOR) -> FmuSources:
    """Sources of one NARX controller build, around the committed nets or the given ones."""
    c = controller
    inverse_path = Path(onnx) if onnx else c.onnx("inverse")
    forward_path = (Path(forward) if forward else c.onnx("forward")) if c.with_forward else None
    model = narx_model(c, inverse_path, forward_path)
    gen_dir = generated_dir(work_dir, model.identifier)
    write_c(inverse_path, gen_dir, prefix="nn", input_names=INPUTS, output_names=("u",), resource_name="inverse.onnx")
    resources = {"inverse.onnx": inverse_path.read_bytes()}
    if forward_path is not None:
        fnet, _ = load_onnx(forward_path)
        write_c(forward_path, gen_dir, prefix="fwd", input_names=tuple(fnet.input_names),
                output_names=tuple(fnet.output_names),
                resource_name="forward.onnx")
        resources["forward.onnx"] = forward_path.read_bytes()
    return FmuSources(model=model, model_files=list(MODEL_FILES), generated_dir=gen_dir, resources=resources)


def chemostat_narx_sources(work_dir: Path = BUILD_DIR, onnx: Optional[Path] = None,
                           forward: Optional[Path] = None) -> FmuSources:
    return narx_sources(work_dir, onnx, forward, CHEMOSTAT)
