/* PI_FF: two PI loops (xD-L, xB-V) in velocity form with static feedforward from the measured F
 * and z, no decouplers (S1 §6.1, the source's conventional benchmark); model file over the shared
 * FMI glue, interface generated from python/neurocosim/fmubuild/controller_fmus.py.
 *
 * Every controller interval dt (= the communication step, in h):
 *   feedforward (docs/sources.md D8, with F_f, z_f through the optional lead-lag):
 *       L_FF = F_f/F0 (L0 + kLz (z_f - z0)),  V_FF = F_f/F0 (V0 + kVz (z_f - z0))
 *   manual (auto false): L, V = L_manual, V_manual;
 *   switch-on (auto false -> true): reference := measured, feedback parts u_fb := (L, V) - FF, so
 *       the first moves are the current ones (bumpless);
 *   automatic: ref += dt/(tauR + dt) (sp - ref);  e = ref - x;
 *       u_fb += Kc ((e - e_prev) + dt/tauI e)    (velocity form; Kc of the xB-V loop < 0)
 *       u = FF + u_fb, rate and range limited; the feedback part is then set to u - FF, so that
 *       no integral winds up behind a limit (anti-windup of the velocity form); L_atBound /
 *       V_atBound report the limits.
 *   setpoints: in automatic the inputs xD_sp, xB_sp rule; the reference trajectory starts at the
 *       measurements at switch-on (bumpless) and moves toward them (ctrl_common.h).
 */
#include <math.h>

#include "model.h"
#include "ctrl_common.h"

enum { X_FB_L = CTRL_NXS, X_FB_V, X_E_D, X_E_B, PI_NXS };
_Static_assert(PI_NXS == MODEL_NSTATES, "state layout of pi_ff.c and n_states of fmubuild/controller_fmus.py differ");

#define P(name) (inst->v[VR_##name])

static void feedforward(ModelInstance *inst, double F, double z, double *L, double *V)
{
    double ratio = F / P(F0);
    *L = ratio * (P(L0) + P(kLz) * (z - P(z0)));
    *V = ratio * (P(V0) + P(kVz) * (z - P(z0)));
}

static void publish(ModelInstance *inst)
{
    const double *x = inst->xs;
    double Lff, Vff;
    feedforward(inst, x[X_FF_F], x[X_FF_Z], &Lff, &Vff);
    inst->v[VR_L] = x[X_L];
    inst->v[VR_V] = x[X_V];
    inst->v[VR_L_ff] = Lff;
    inst->v[VR_V_ff] = Vff;
    inst->v[VR_xD_ref] = x[X_REF_D];
    inst->v[VR_xB_ref] = x[X_REF_B];
    inst->v[VR_xD_op] = x[X_OP_D];
    inst->v[VR_xB_op] = x[X_OP_B];
    inst->v[VR_L_atBound] = x[X_SAT_L] != 0.0;
    inst->v[VR_V_atBound] = x[X_SAT_V] != 0.0;
    inst->outputsDirty = false;
}

Status model_instantiate(ModelInstance *inst)
{
    (void)inst;                     /* no resources */
    return OK;
}

void model_reset(ModelInstance *inst)
{
    inst->xs[X_L] = P(L_manual);
    inst->xs[X_V] = P(V_manual);
    inst->xs[X_FF_F] = P(F0);
    inst->xs[X_FF_Z] = P(z0);
    publish(inst);
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value)
{
    return check_declared_value(inst, vr, value);
}

void model_update_outputs(ModelInstance *inst)
{
    if (inst->state == InitializationMode) {
        inst->xs[X_L] = P(L_manual);
        inst->xs[X_V] = P(V_manual);
        inst->xs[X_FF_F] = P(F);
        inst->xs[X_FF_Z] = P(z);
    }
    publish(inst);
}

Status model_exit_initialization(ModelInstance *inst)
{
    double *x = inst->xs;
    if (ctrl_check_ranges(inst, P(Lmin), P(Lmax), P(Vmin), P(Vmax)) != OK) return Error;
    ctrl_filter_feed(inst, P(F), P(z), P(tauFFlead), P(tauFFlag), 0.0, 1);
    x[X_L] = P(L_manual);
    x[X_V] = P(V_manual);
    x[X_REF_D] = x[X_OP_D] = P(xD);                  /* manual: the setpoints track the measurements */
    x[X_REF_B] = x[X_OP_B] = P(xB);
    publish(inst);
    return OK;
}

Status model_do_step(ModelInstance *inst, double h)
{
    double *x = inst->xs;
    const double dt = h / 3600.0;
    const double xD = P(xD), xB = P(xB);
    Status s = ctrl_check_measurements(inst, xD, xB, P(F), P(z));
    double Lff, Vff, eD, eB, L, V;
    int limL, limV;

    ctrl_filter_feed(inst, P(F), P(z), P(tauFFlead), P(tauFFlag), dt, 0);
    feedforward(inst, x[X_FF_F], x[X_FF_Z], &Lff, &Vff);
    if (ctrl_manual(inst, P(auto) > 0.5, P(L_manual), P(V_manual), xD, xB)) {
        publish(inst);
        return s;
    }
    if (x[X_AUTO] < 0.5) {                             /* switch-on: bumpless */
        x[X_FB_L] = x[X_L] - Lff;
        x[X_FB_V] = x[X_V] - Vff;
        x[X_E_D] = x[X_E_B] = 0.0;
    }
    ctrl_setpoints(inst, P(xD_sp), P(xB_sp));
    ctrl_advance_references(inst, xD, xB, P(tauRD), P(tauRB), dt);
    eD = x[X_REF_D] - xD;
    eB = x[X_REF_B] - xB;
    x[X_FB_L] += P(KcD) * ((eD - x[X_E_D]) + dt / P(tauID) * eD);
    x[X_FB_V] += P(KcB) * ((eB - x[X_E_B]) + dt / P(tauIB) * eB);
    x[X_E_D] = eD;
    x[X_E_B] = eB;
    L = ctrl_limit(Lff + x[X_FB_L], x[X_L], P(dLmax), P(Lmin), P(Lmax), &limL);
    V = ctrl_limit(Vff + x[X_FB_V], x[X_V], P(dVmax), P(Vmin), P(Vmax), &limV);
    x[X_SAT_L] = ctrl_side(L, Lff + x[X_FB_L]);
    x[X_SAT_V] = ctrl_side(V, Vff + x[X_FB_V]);
    if (limL) x[X_FB_L] = L - Lff;                     /* anti-windup */
    if (limV) x[X_FB_V] = V - Vff;
    x[X_L] = L;
    x[X_V] = V;
    s = ctrl_watch_bounds(inst, dt, s);
    publish(inst);
    return s;
}
