/* Chemostat plant model file over the shared FMI glue (docs/sources.md D13).
 *
 * The physics is generated C (chemostat_funcs*.c, from python/neurocosim/plants/chemostat.py by
 * `neurocosim build`): Monod growth, substrate and product balances and their Jacobian; the
 * integrators are the shared ones of fmus/common/ode_solvers.c (the default RK4 in substeps of
 * dtInternal, roll-back on a non-finite state), the concentrations clipped at 0 after every step.
 * This file adds the start state (the steady state of the start inputs, in closed form: growing if
 * D < mu_max and the growth steady state needs less substrate than the feed holds, else washout),
 * the washout flag and the output mapping. FMI time in s, model time in min.
 */
#include <math.h>

#include "model.h"
#include "chemostat_funcs.h"
#include "chemostat_funcs_jac.h"
#include "chemostat_funcs_band.h"

#define NX CHEM_NX
#define SECONDS_PER_MINUTE 60.0
#define WASHOUT_X 1e-6                 /* g/L: below it the culture counts as washed out */
#define FLAG_WASHED_OUT 1
#define XS_HINT NX                     /* xs[NX]: RODAS3's next step (min), part of the FMU state */

#define W_CASADI 0
#define W_ODE    (W_CASADI + CHEM_CASADI_W)
#define W_OUT    (W_ODE + ODE_WORK_BAND(NX, CHEM_NE, CHEM_KL, CHEM_KU, CHEM_JAC_NNZ))
#define W_END    (W_OUT + 4)
_Static_assert(MODEL_NWORK == W_END, "work layout of chemostat.c and n_work of fmubuild/chemostat_fmu.py differ");
_Static_assert(MODEL_NSTATES == NX + 1, "state layout of chemostat.c and n_states of fmubuild/chemostat_fmu.py differ");

/* RODAS3's error scales: 1 g/L for every concentration */
static const double ERROR_SCALE[NX] = {1.0, 1.0, 1.0};

typedef int (*CasadiFn)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

static void call(ModelInstance *inst, CasadiFn fn, const double *xs, double *out0, double *out1) {
    const double u[2] = {inst->v[VR_D], inst->v[VR_S_feed]};
    const double p[CHEM_NP] = {inst->v[VR_mu_max], inst->v[VR_K_s], inst->v[VR_Y_xs], inst->v[VR_Y_px]};
    const casadi_real *arg[CHEM_CASADI_ARG > 3 ? CHEM_CASADI_ARG : 3] = {0};
    casadi_real *res[CHEM_CASADI_RES > 2 ? CHEM_CASADI_RES : 2] = {0};
    casadi_int iw[1];
    arg[0] = xs;
    arg[1] = u;
    arg[2] = p;
    res[0] = out0;
    res[1] = out1;
    fn(arg, res, iw, inst->work + W_CASADI, 0);
}

static void rhs(ModelInstance *inst, const double *x, double *dx) {
    call(inst, chem_ode, x, dx, NULL);
}

static void rhs_jac(ModelInstance *inst, const double *x, double *dx, double *jac) {
    call(inst, chem_fjac, x, dx, jac);
}

/* a concentration below zero is round-off, not chemistry (fmax as the generated step before) */
static void clip_at_zero(ModelInstance *inst, double *x) {
    (void)inst;
    for (int i = 0; i < NX; i++) x[i] = fmax(x[i], 0.0);
}

Status model_instantiate(ModelInstance *inst) {
    (void)inst;
    return OK;
}

void model_reset(ModelInstance *inst) {
    inst->xs[0] = inst->v[VR_X_start];
    inst->xs[1] = inst->v[VR_S_start];
    inst->xs[2] = inst->v[VR_P_start];
    inst->xs[XS_HINT] = 0.0;
    inst->modelFlags = 0;
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value) {
    return check_declared_value(inst, vr, value);   /* NaN/Inf refused, D and S_feed clamped */
}

/* x, s, p at the steady state of the current inputs (the closed form of plants/chemostat.py) */
static void steady_state(ModelInstance *inst) {
    const double D = inst->v[VR_D], SF = inst->v[VR_S_feed], mu = inst->v[VR_mu_max], Ks = inst->v[VR_K_s];
    if (D > 0.0 && D < mu) {
        const double s = Ks * D / (mu - D);
        if (s < SF) {
            inst->xs[0] = inst->v[VR_Y_xs] * (SF - s);
            inst->xs[1] = s;
            inst->xs[2] = inst->v[VR_Y_px] * inst->xs[0];
            return;
        }
    }
    inst->xs[0] = 0.0;                   /* washout */
    inst->xs[1] = SF;
    inst->xs[2] = 0.0;
}

static void compute_outputs(ModelInstance *inst) {
    double *out = inst->work + W_OUT;
    call(inst, chem_outputs, inst->xs, out, NULL);
    inst->v[VR_X] = out[0];
    inst->v[VR_S] = out[1];
    inst->v[VR_P] = out[2];
    inst->v[VR_mu] = out[3];
    inst->v[VR_washedOut] = out[0] < WASHOUT_X ? 1.0 : 0.0;
    inst->outputsDirty = false;
}

static void note_washout(ModelInstance *inst) {
    const bool now = inst->v[VR_washedOut] > 0.5, was = (inst->modelFlags & FLAG_WASHED_OUT) != 0;
    if (now && !was)
        logMessage(inst, Warning, "logStatusWarning", "t = %g s: the biomass is washed out (X = %g g/L at D = %g "
                   "1/min, S_feed = %g g/L); it does not grow back by itself", inst->time, inst->v[VR_X],
                   inst->v[VR_D], inst->v[VR_S_feed]);
    inst->modelFlags = now ? (inst->modelFlags | FLAG_WASHED_OUT) : (inst->modelFlags & ~FLAG_WASHED_OUT);
}

static void initial_state(ModelInstance *inst) {
    model_reset(inst);
    if (inst->v[VR_initSteady] > 0.5) steady_state(inst);
}

void model_update_outputs(ModelInstance *inst) {
    if (inst->state == InitializationMode) initial_state(inst);
    compute_outputs(inst);
}

Status model_exit_initialization(ModelInstance *inst) {
    initial_state(inst);
    compute_outputs(inst);
    if (inst->v[VR_washedOut] > 0.5) inst->modelFlags |= FLAG_WASHED_OUT;
    return OK;
}

Status model_do_step(ModelInstance *inst, double h) {
    const int method = (int)inst->v[VR_integrator];
    const OdeModel m = ode_model(inst, NX, rhs, rhs_jac, clip_at_zero, &chem_band, ERROR_SCALE, "min", inst->work + W_ODE);
    const Status s = ode_integrate(&m, method, h / SECONDS_PER_MINUTE,
                                   ODE_IS_STIFF(method) ? inst->v[VR_dtMaxStiff] : inst->v[VR_dtInternal],
                                   inst->v[VR_tolStiff], &inst->xs[XS_HINT]);
    if (s != OK)
        logMessage(inst, Error, "logStatusError", "t = %g s: step refused at D = %g 1/min, S_feed = %g g/L",
                   inst->time, inst->v[VR_D], inst->v[VR_S_feed]);
    compute_outputs(inst);
    if (s == OK) note_washout(inst);
    return s;
}
