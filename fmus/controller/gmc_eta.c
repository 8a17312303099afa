/* GMC_ETA: the efficiency-adaptive GMC of a distillation column (S1 §8.4.8): the GMC law of GMC_NN
 * (gmc_law.h: S1 §5.2, Eqs. 5.10-5.15, conditional integration, bumpless switch-on) around an
 * inverse net that takes the tray efficiency, with the efficiency estimated on line by a second
 * net. Model file over the shared FMI glue, interface generated from
 * python/neurocosim/fmubuild/controller_fmus.py, both nets' C generated from their ONNX files,
 * which travel in resources/ (checked by SHA-256 at instantiation):
 *   net A, resources/eta_estimator.onnx (eta_net.h): (F, z, xD, xB, L, V) -> eta,
 *   net B, resources/inverse_eta.onnx (nn_net.h):   (F, z, xD, xB, eta) -> (L, V)
 * (trained on design-model data over ETA_LO..ETA_HI; experiments/columns/eta_nets.py).
 *
 * Every controller interval dt (h), before the GMC law, from the measured F, z, xD, xB and the
 * moves L, V applied over the last interval:
 *   etaRaw = clip(A(F, z, xD, xB, L, V), ETA_LO, ETA_HI)        (automatic; manual unless etaStartFromInverse)
 *   etaRaw = argmin over [ETA_LO, ETA_HI] of |B(F, z, xD, xB, eta) / (L, V) - 1|^2
 *                                                             (manual with etaStartFromInverse, eta_of_moves)
 *   etaHat += dt / (tauEta + dt) (etaRaw - etaHat)      (declared first-order filter; starts at eta0)
 * held (etaHeld) while the measurements are physically meaningless (ctrl_common.h) and, in
 * automatic, while the compositions are more than etaGate from their setpoints in effect or an MV
 * sat at a bound over the last interval: the estimate is updated at (near) steady state only, S1
 * §8.4.8's "periodically (i.e., at steady-state conditions)". Updated in a transient it runs away:
 * A(x, B(x, eta)) = eta, so the estimate has no restoring force of its own, and the moves a
 * transient brings with compositions not yet moved read as an ever lower efficiency (lab, plant
 * efficiency 0.80 -> 0.65 with etaGate 1, i.e. off: etaHat 0.80 -> 0.70 within the hour, L and V to
 * the net's bound, xB 0.27; with the default gate the setpoints are held, tests/test_gmc_eta.py).
 * The GMC law then asks
 * net B for the moves at its targets and etaHat: (L, V) = B(F, z, xD_ss, xB_ss, etaHat). The
 * integral terms remove what the estimate leaves (S1 §8.4.8: the integral absorbs the mismatch).
 * Setpoints outside [0, 1] are used as they are (the net's outputs are bounded) and logged once.
 */
#include "model.h"
#include "ctrl_common.h"
#include "nn_net.h"
#include "eta_net.h"
#define NN_REBUILD_HINT "neurocosim build --only GMC_ETA_<Column> after neurocosim train --eta"
#include "nn_resource.h"

static void gmc_net(const ModelInstance *inst, double F, double z, double xD, double xB, double out[2]);
#define GMC_PUBLISH_EXTRA(inst) eta_publish(inst)
static void eta_publish(ModelInstance *inst);

#include "gmc_law.h"

enum { X_ETA = GMC_LAW_NXS, X_ETA_RAW, X_ETA_HELD, X_ETA_WARNED, ETA_NXS };
_Static_assert(ETA_NXS == MODEL_NSTATES, "state layout of gmc_eta.c and n_states of fmubuild/controller_fmus.py differ");
#define WARN_SP 1.0                   /* X_ETA_WARNED: setpoint outside [0, 1] logged */

static void gmc_net(const ModelInstance *inst, double F, double z, double xD, double xB, double out[2])
{
    const double in[5] = {F, z, xD, xB, inst->xs[X_ETA]};
    nn_forward(in, out);
}

static void eta_publish(ModelInstance *inst)
{
    inst->v[VR_etaHat] = inst->xs[X_ETA];
    inst->v[VR_etaRaw] = inst->xs[X_ETA_RAW];
    inst->v[VR_etaHeld] = inst->xs[X_ETA_HELD] != 0.0;
}

/* net A at the measurements and the moves of the last interval, clipped to the trained range */
static double eta_raw(const ModelInstance *inst)
{
    const double in[6] = {P(F), P(z), P(xD), P(xB), inst->xs[X_L], inst->xs[X_V]};
    double out[1];
    eta_forward(in, out);
    return ctrl_clamp(out[0], ETA_LO, ETA_HI);
}

/* How far net B at the measurements and efficiency eta is from the moves (relative, squared) */
static double moves_misfit(const ModelInstance *inst, double eta)
{
    const double in[5] = {P(F), P(z), P(xD), P(xB), eta};
    double out[2], rL, rV;
    nn_forward(in, out);
    rL = out[0] / inst->xs[X_L] - 1.0;
    rV = out[1] / inst->xs[X_V] - 1.0;
    return rL * rL + rV * rV;
}

/* The efficiency at which net B gives the moves being applied: the best of a grid over the nets'
 * range, refined by golden section in the grid cells beside it; a fixed budget of net evaluations
 * (a grid, not a local search: the misfit need not have one minimum). Moves that are not positive
 * (no relative misfit) fall back on net A. At the lab's open-loop states net A's efficiency and this
 * one are 0.24 apart at the median; starting from this one the switch-on bias holds only what the
 * efficiency does not explain (measured: controller_fmus.ETA_DEFAULTS). */
static double eta_of_moves(const ModelInstance *inst)
{
    enum { CELLS = 50, GOLDEN_STEPS = 30 };
    const double phi = 0.6180339887498949, cell = (ETA_HI - ETA_LO) / CELLS;
    double best = ETA_LO, f_best, a, b, c, d, fc, fd;
    int i;
    if (!(inst->xs[X_L] > 0.0 && inst->xs[X_V] > 0.0)) return eta_raw(inst);
    f_best = moves_misfit(inst, ETA_LO);
    for (i = 1; i <= CELLS; i++) {
        const double e = ETA_LO + cell * i, f = moves_misfit(inst, e);
        if (f < f_best) { f_best = f; best = e; }
    }
    a = fmax(ETA_LO, best - cell);
    b = fmin(ETA_HI, best + cell);
    c = b - phi * (b - a);
    d = a + phi * (b - a);
    fc = moves_misfit(inst, c);
    fd = moves_misfit(inst, d);
    for (i = 0; i < GOLDEN_STEPS; i++) {
        if (fc < fd) { b = d; d = c; fd = fc; c = b - phi * (b - a); fc = moves_misfit(inst, c); }
        else         { a = c; c = d; fc = fd; d = a + phi * (b - a); fd = moves_misfit(inst, d); }
    }
    c = 0.5 * (a + b);
    return moves_misfit(inst, c) <= f_best ? c : best;
}

/* the estimate is held: meaningless measurements (logged by the law), or in automatic away from
 * the setpoints or at a bound */
static int eta_held(const ModelInstance *inst)
{
    const double *x = inst->xs, gate = P(etaGate);
    if (ctrl_meaningless(P(xD), P(xB), P(F), P(z))) return 1;
    if (x[X_AUTO] < 0.5) return 0;
    return !(fabs(P(xD) - x[X_OP_D]) <= gate && fabs(P(xB) - x[X_OP_B]) <= gate) || x[X_SAT_L] != 0.0
           || x[X_SAT_V] != 0.0;
}

static void eta_update(ModelInstance *inst, double dt)
{
    double *x = inst->xs, raw;
    x[X_ETA_HELD] = eta_held(inst);
    if (x[X_ETA_HELD] != 0.0) return;
    raw = x[X_AUTO] < 0.5 && P(etaStartFromInverse) > 0.5 ? eta_of_moves(inst) : eta_raw(inst);
    if (!isfinite(raw)) { x[X_ETA_HELD] = 1.0; return; }
    x[X_ETA_RAW] = raw;
    x[X_ETA] += dt / (P(tauEta) + dt) * (raw - x[X_ETA]);
}

Status model_instantiate(ModelInstance *inst)
{
    Status s = nn_check_resource(inst);
    if (s == OK) s = nn_check_file(inst, ETA_ONNX_FILE, ETA_ONNX_SHA256);
    return s;
}

void model_reset(ModelInstance *inst)
{
    inst->xs[X_ETA] = inst->xs[X_ETA_RAW] = ctrl_clamp(P(eta0), ETA_LO, ETA_HI);
    gmc_reset(inst);
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value)
{
    return check_declared_value(inst, vr, value);
}

void model_update_outputs(ModelInstance *inst)
{
    gmc_update_outputs(inst);
}

Status model_exit_initialization(ModelInstance *inst)
{
    if (!(P(eta0) >= ETA_LO && P(eta0) <= ETA_HI))
        logMessage(inst, Warning, "logStatusWarning", "eta0 = %g outside the nets' efficiency range [%g, %g]: "
                   "the estimate starts at the nearest end", P(eta0), ETA_LO, ETA_HI);
    inst->xs[X_ETA] = inst->xs[X_ETA_RAW] = ctrl_clamp(P(eta0), ETA_LO, ETA_HI);
    inst->xs[X_ETA_WARNED] = inst->xs[X_ETA_HELD] = 0.0;
    return gmc_exit_initialization(inst);
}

Status model_do_step(ModelInstance *inst, double h)
{
    Status s;
    const int sp_bad = !(P(xD_sp) >= 0.0 && P(xD_sp) <= 1.0 && P(xB_sp) >= 0.0 && P(xB_sp) <= 1.0);
    eta_update(inst, h / 3600.0);
    s = gmc_do_step(inst, h);
    if (sp_bad && P(auto) > 0.5 && inst->xs[X_ETA_WARNED] < WARN_SP) {
        logMessage(inst, Warning, "logStatusWarning", "t = %g s: setpoints xD_sp = %g, xB_sp = %g outside [0, 1], "
                   "used as they are (the moves stay within the net's bounds and the MV limits)",
                   inst->time, P(xD_sp), P(xB_sp));
        inst->xs[X_ETA_WARNED] = WARN_SP;
        if (s == OK) s = Warning;
    }
    return s;
}
