/* Induction-motor drive model file (InductionMotorDrive) over the shared FMI glue.
 *
 * The physics is generated C (motor_funcs*.c, from python/neurocosim/plants/motor.py by
 * `neurocosim build`): the dq machine and the V/f inverter, and their Jacobian. The integrators
 * are the shared ones of fmus/common/ode_solvers.c (the default RK4 in substeps of dtInternal,
 * 100 us: the electrical time constant sigma*Ls/Rs is about 1 ms), with the finite-value guard
 * and roll-back. This file owns parameter checks and the output mapping. The drive starts at
 * rest, unexcited (all states 0).
 * Time in seconds, speed in rpm, torque in N.m, current in A rms.
 */
#include <math.h>
#include <string.h>

#include "model.h"
#include "motor_funcs.h"
#include "motor_funcs_jac.h"
#include "motor_funcs_band.h"

#define NX MOT_NX
#define XS_HINT NX                     /* xs[NX]: RODAS3's next step (s), part of the FMU state */

/* scratch layout in inst->work */
#define W_CASADI 0
#define W_ODE    (W_CASADI + MOT_CASADI_W)
#define W_OUT    (W_ODE + ODE_WORK_BAND(NX, MOT_NE, MOT_KL, MOT_KU, MOT_JAC_NNZ))
#define W_END    (W_OUT + 4)
_Static_assert(MODEL_NWORK == W_END, "work layout of motor.c and n_work of fmubuild/motor_fmu.py differ");
_Static_assert(MODEL_NSTATES == NX + 1, "state layout of motor.c and n_states of fmubuild/motor_fmu.py differ");

/* RODAS3's error scales: fluxes 1 Wb, speed 100 rad/s, frequency 50 Hz (the rated magnitudes) */
static const double ERROR_SCALE[NX] = {1.0, 1.0, 1.0, 1.0, 100.0, 50.0};

typedef int (*CasadiFn)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

static void gather(const ModelInstance *inst, double u[2], double p[MOT_NP]) {
    u[0] = inst->v[VR_u];
    u[1] = inst->v[VR_tau_load];
    p[0] = inst->v[VR_Rs]; p[1] = inst->v[VR_Rr]; p[2] = inst->v[VR_Ls]; p[3] = inst->v[VR_Lr];
    p[4] = inst->v[VR_Lm]; p[5] = inst->v[VR_J]; p[6] = inst->v[VR_b]; p[7] = inst->v[VR_tau_inv];
    p[8] = inst->v[VR_V_n]; p[9] = inst->v[VR_f_n]; p[10] = inst->v[VR_boost]; p[11] = inst->v[VR_pole_pairs];
}

/* One generated function of (x, u, p) into out0 (and out1). */
static void call(ModelInstance *inst, CasadiFn fn, const double *xs, double *out0, double *out1) {
    double u[2], p[MOT_NP];
    gather(inst, u, p);
    const casadi_real *arg[MOT_CASADI_ARG > 3 ? MOT_CASADI_ARG : 3] = {0};
    casadi_real *res[MOT_CASADI_RES > 2 ? MOT_CASADI_RES : 2] = {0};
    casadi_int iw[1];
    arg[0] = xs;
    arg[1] = u;
    arg[2] = p;
    res[0] = out0;
    res[1] = out1;
    fn(arg, res, iw, inst->work + W_CASADI, 0);
}

static void rhs(ModelInstance *inst, const double *x, double *dx) {
    call(inst, mot_ode, x, dx, NULL);
}

static void rhs_jac(ModelInstance *inst, const double *x, double *dx, double *jac) {
    call(inst, mot_fjac, x, dx, jac);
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
    memset(inst->xs, 0, sizeof(double) * (NX + 1));   /* at rest, unexcited; no RODAS3 step yet */
    inst->modelFlags = 0;
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value) {
    return check_declared_value(inst, vr, value);   /* NaN/Inf refused, u and tau_load clamped */
}

static void compute_outputs(ModelInstance *inst) {
    double *out = inst->work + W_OUT;
    call(inst, mot_outputs, inst->xs, out, NULL);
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

Status model_do_step(ModelInstance *inst, double h) {
    const int method = (int)inst->v[VR_integrator];
    const OdeModel m = ode_model(inst, NX, rhs, rhs_jac, NULL, &mot_band, ERROR_SCALE, "s", inst->work + W_ODE);
    const Status s = ode_integrate(&m, method, h, ODE_IS_STIFF(method) ? inst->v[VR_dtMaxStiff] : inst->v[VR_dtInternal],
                                   inst->v[VR_tolStiff], &inst->xs[XS_HINT]);
    if (s != OK)
        logMessage(inst, Error, "logStatusError", "t = %g s: step refused at u = %g V, tau_load = %g N.m",
                   inst->time, inst->v[VR_u], inst->v[VR_tau_load]);
    compute_outputs(inst);
    return s;
}
