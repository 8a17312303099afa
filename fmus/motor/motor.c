/* Induction-motor drive model file (InductionMotorDrive) over the shared FMI glue.
 *
 * The physics is generated C (motor_funcs.c, from python/neurocosim/plants/motor.py by
 * `neurocosim build`): the dq machine, the V/f inverter and one classical RK4 step. This file
 * owns what the FMU adds around it: parameter checks, fixed-step substepping (the electrical
 * time constant sigma*Ls/Rs is about 1 ms: internal steps of dtInternal, default 100 us), the finite-value
 * guard with roll-back, and the output mapping. The drive starts at rest, unexcited (all states 0).
 * Time in seconds, speed in rpm, torque in N.m, current in A rms.
 */
#include <math.h>
#include <string.h>

#include "model.h"
#include "motor_funcs.h"
#include "substeps.h"

#define NX MOT_NX

/* scratch layout in inst->work */
#define W_CASADI 0
#define W_SAVE   (W_CASADI + MOT_CASADI_W)
#define W_NEXT   (W_SAVE + NX)
#define W_OUT    (W_NEXT + NX)

typedef int (*CasadiFn)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

static void gather(const ModelInstance *inst, double u[2], double p[MOT_NP]) {
    u[0] = inst->v[VR_u];
    u[1] = inst->v[VR_tau_load];
    p[0] = inst->v[VR_Rs]; p[1] = inst->v[VR_Rr]; p[2] = inst->v[VR_Ls]; p[3] = inst->v[VR_Lr];
    p[4] = inst->v[VR_Lm]; p[5] = inst->v[VR_J]; p[6] = inst->v[VR_b]; p[7] = inst->v[VR_tau_inv];
    p[8] = inst->v[VR_V_n]; p[9] = inst->v[VR_f_n]; p[10] = inst->v[VR_boost]; p[11] = inst->v[VR_pole_pairs];
}

/* One generated function of (x, u, p[, h]) into out. */
static void call(ModelInstance *inst, CasadiFn fn, const double *xs, double h, double *out) {
    double u[2], p[MOT_NP];
    gather(inst, u, p);
    const casadi_real *arg[4] = {xs, u, p, &h};
    casadi_real *res[1] = {out};
    casadi_int iw[1];
    fn(arg, res, iw, inst->work + W_CASADI, 0);
}

static bool all_finite(const double *a, int n) {
    for (int i = 0; i < n; i++) if (!isfinite(a[i])) return false;
    return true;
}

Status model_instantiate(ModelInstance *inst) {
    (void)inst;                     /* no resources to check */
    return OK;
}

void model_reset(ModelInstance *inst) {
    memset(inst->xs, 0, sizeof(double) * NX);   /* at rest, unexcited */
    inst->modelFlags = 0;
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value) {
    return check_declared_value(inst, vr, value);   /* NaN/Inf refused, u and tau_load clamped */
}

static void compute_outputs(ModelInstance *inst) {
    double *out = inst->work + W_OUT;
    call(inst, mot_outputs, inst->xs, 0.0, out);
    if (!all_finite(out, 4)) {
        logMessage(inst, Error, "logStatusError", "t = %g s: non-finite outputs (u = %g V, tau_load = %g N.m); "
                   "outputs not updated", inst->time, inst->v[VR_u], inst->v[VR_tau_load]);
        return;
    }
    inst->v[VR_speed] = out[0];
    inst->v[VR_torque] = out[1];
    inst->v[VR_current] = out[2];
    inst->v[VR_frequency] = out[3];
    for (int i = 0; i < NX; i++) inst->v[VR_x_1 + i] = inst->xs[i];
    inst->outputsDirty = false;
}

void model_update_outputs(ModelInstance *inst) {
    compute_outputs(inst);
}

Status model_exit_initialization(ModelInstance *inst) {
    const double Ls = inst->v[VR_Ls], Lr = inst->v[VR_Lr], Lm = inst->v[VR_Lm];
    if (!(Ls * Lr > Lm * Lm)) {
        logMessage(inst, Error, "logStatusError",
                   "Ls * Lr = %g H^2 must exceed Lm^2 = %g H^2 (leakage inductances must be positive)",
                   Ls * Lr, Lm * Lm);
        return Error;
    }
    model_reset(inst);
    compute_outputs(inst);
    return OK;
}

static void rk4(ModelInstance *inst, const double *x, double h, double *next) {
    call(inst, mot_step_rk4, x, h, next);
}

Status model_do_step(ModelInstance *inst, double h) {
    const Status s = substeps(inst, rk4, NX, h, inst->v[VR_dtInternal], "s", inst->work + W_SAVE, inst->work + W_NEXT);
    if (s != OK)
        logMessage(inst, Error, "logStatusError", "t = %g s: step refused at u = %g V, tau_load = %g N.m",
                   inst->time, inst->v[VR_u], inst->v[VR_tau_load]);
    compute_outputs(inst);
    return s;
}
