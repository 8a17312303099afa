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
 * moves L, V applied over the last interval (manual or automatic alike):
 *   etaRaw = clip(A(F, z, xD, xB, L, V), ETA_LO, ETA_HI)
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
    raw = eta_raw(inst);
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
