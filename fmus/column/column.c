/* Column plant model file (LabColumn, HighPurityColumn) over the shared FMI glue.
 *
 * The physics is generated C (column_funcs*.c, from python/neurocosim/plants/column.py by
 * `neurocosim build`): the right-hand side with the values of its bottom-up recursions, the
 * sparse Jacobian of the extended system and the outputs. The integrators are the shared ones of
 * fmus/common/ode_solvers.c; this file owns what the FMU adds around them: input checks, the
 * steady-state initialization and the output mapping.
 * Internal time is hours (flows in lbmol/h); FMI time is seconds.
 */
#include <math.h>
#include <string.h>

#include "model.h"
#include "column_funcs.h"
#include "column_funcs_jac.h"
#include "column_funcs_band.h"

#define NX COL_NX
#define N1 (COL_N + 1)                 /* compositions x[1..N+1] come first in xs */
#define XS_HINT NX                     /* xs[NX]: RODAS3's / ROS34PW2's next step (h), part of the FMU state */
#define XS_KEEP (NX + 1)               /* xs[XS_KEEP...]: ROS34PW2's kept Jacobian (ode_solvers.h) */
#define XS_AHEAD (XS_KEEP + ODE_KEEP(COL_JAC_NNZ))   /* the stiff methods' step pending past the
                                                       communication point (ode_solvers.h) */
#define XS_INPUTS (XS_AHEAD + ODE_AHEAD(NX))  /* 1, then the inputs of the last doStep (0: none yet) */
#define NXS (XS_INPUTS + 1 + COL_NU)
#define SECONDS_PER_HOUR 3600.0
#define M_MIN 1e-9
#define FLAG_HYDRAULIC_LIMIT 1         /* modelFlags bit: limit was active after the last step */

/* scratch layout in inst->work */
#define W_CASADI 0
#define W_ODE    (W_CASADI + COL_CASADI_W)
#define W_RES    (W_ODE + ODE_WORK_BAND(NX, COL_NE, COL_KL, COL_KU, COL_JAC_NNZ))
#define W_DX     (W_RES + NX)
#define W_TRIAL  (W_DX + NX)
#define W_SCALE  (W_TRIAL + NX)
#define W_CHAIN  (W_SCALE + NX)
#define W_OUT    (W_CHAIN + COL_NA)
#define W_END    (W_OUT + COL_NOUT)
_Static_assert(MODEL_NWORK == W_END, "work layout of column.c and n_work of fmubuild/column_fmu.py differ");
_Static_assert(MODEL_NSTATES == NXS, "state layout of column.c and n_states of fmubuild/column_fmu.py differ");

typedef int (*CasadiFn)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

static void gather_inputs(const ModelInstance *inst, double u[COL_NU]) {
    u[0] = inst->v[VR_F]; u[1] = inst->v[VR_z]; u[2] = inst->v[VR_L];
    u[3] = inst->v[VR_V]; u[4] = inst->v[VR_eta];
}

static void gather_parameters(const ModelInstance *inst, double p[COL_NP]) {
    p[0] = inst->v[VR_AT]; p[1] = inst->v[VR_hw]; p[2] = inst->v[VR_lw];
    p[3] = inst->v[VR_MB]; p[4] = inst->v[VR_MD];
    p[5] = inst->v[VR_faithfulVLE];
}

/* Evaluate a generated function of (xs[, a], u, p) into up to three outputs (NULL: not needed).
 * arg[] and res[] are as long as the generated code needs (its subfunction calls use the rest). */
static void call(ModelInstance *inst, CasadiFn fn, const double *xs, const double *a, double *out0,
                 double *out1, double *out2) {
    double u[COL_NU], p[COL_NP];
    const casadi_real *arg[COL_CASADI_ARG > 4 ? COL_CASADI_ARG : 4] = {0};
    casadi_real *res[COL_CASADI_RES > 3 ? COL_CASADI_RES : 3] = {0};
    casadi_int iw[1];
    int k = 0;
    res[0] = out0;
    res[1] = out1;
    res[2] = out2;
    gather_inputs(inst, u);
    gather_parameters(inst, p);
    arg[k++] = xs;
    if (a) arg[k++] = a;
    arg[k++] = u;
    arg[k++] = p;
    fn(arg, res, iw, inst->work + W_CASADI, 0);
}

static void rhs(ModelInstance *inst, const double *x, double *dx) {
    call(inst, col_ode, x, NULL, dx, NULL, NULL);
}

static void rhs_jac(ModelInstance *inst, const double *x, double *dx, double *jac) {
    call(inst, col_fjac, x, NULL, dx, NULL, jac);
}

static void clip_states(ModelInstance *inst, double *xs) {
    (void)inst;
    for (int i = 0; i < N1; i++) xs[i] = xs[i] < 0.0 ? 0.0 : (xs[i] > 1.0 ? 1.0 : xs[i]);
    for (int i = N1; i < NX; i++) if (xs[i] < M_MIN) xs[i] = M_MIN;
}

/* the stiff methods' error scales: mole fractions absolute, holdups relative to the tray's start holdup */
static void error_scales(const ModelInstance *inst, double *scale) {
    for (int i = 0; i < N1; i++) scale[i] = 1.0;
    for (int i = N1; i < NX; i++) scale[i] = inst->v[VR_M_start_2 + (i - N1)];
}

/* the integrators' view of this model; the error scales are filled before a stiff run */
static OdeModel column_ode(ModelInstance *inst) {
    OdeModel m = ode_model(inst, NX, rhs, rhs_jac, clip_states, &col_band, inst->work + W_SCALE, "h",
                           inst->work + W_ODE);
    m.keep = inst->xs + XS_KEEP;
    m.ahead = inst->xs + XS_AHEAD;
    return m;
}

static bool all_finite(const double *a, int n) {
    for (int i = 0; i < n; i++) if (!isfinite(a[i])) return false;
    return true;
}

Status model_instantiate(ModelInstance *inst)
{
    (void)inst;                     /* no resources to check */
    return OK;
}

void model_reset(ModelInstance *inst) {
    for (int i = 0; i < COL_N + 1; i++) inst->xs[i] = inst->v[VR_x_start_1 + i];
    for (int i = 0; i < COL_N - 1; i++) inst->xs[N1 + i] = inst->v[VR_M_start_2 + i];
    memset(inst->xs + XS_HINT, 0, sizeof(double) * (NXS - XS_HINT));   /* no stiff step yet */
    inst->modelFlags = 0;
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value) {
    return check_declared_value(inst, vr, value);   /* flows clamped at 0, eta to [0.01, 1], ... */
}

/* Outputs and locals in v[] from the current states and inputs. */
static void compute_outputs(ModelInstance *inst) {
    double *out = inst->work + W_OUT, *chain = inst->work + W_CHAIN;
    call(inst, col_ode, inst->xs, NULL, inst->work + W_DX, chain, NULL);
    call(inst, col_outputs, inst->xs, chain, out, NULL, NULL);
    if (!all_finite(out, COL_NOUT)) {   /* keep the last finite outputs; the step is refused too */
        logMessage(inst, Error, "logStatusError",
                   "t = %g s: non-finite outputs for F=%g z=%g L=%g V=%g eta=%g; outputs not updated",
                   inst->time, inst->v[VR_F], inst->v[VR_z], inst->v[VR_L], inst->v[VR_V], inst->v[VR_eta]);
        return;
    }
    inst->v[VR_xD] = out[COL_OUT_xD];
    inst->v[VR_xB] = out[COL_OUT_xB];
    inst->v[VR_D] = out[COL_OUT_D];
    inst->v[VR_B] = out[COL_OUT_B];
    inst->v[VR_hydraulicLimit] = out[COL_OUT_hydraulicLimit] > 0.5 ? 1.0 : 0.0;
    for (int i = 0; i < COL_N + 1; i++) inst->v[VR_x_1 + i] = inst->xs[i];
    inst->v[VR_M_1] = inst->v[VR_MB];
    for (int i = 0; i < COL_N - 1; i++) inst->v[VR_M_2 + i] = inst->xs[N1 + i];
    inst->v[VR_M_1 + COL_N] = inst->v[VR_MD];
    for (int i = 0; i < COL_N; i++) {
        inst->v[VR_T_1 + i] = out[COL_OUT_T + i];
        inst->v[VR_y_1 + i] = out[COL_OUT_y + i];
        inst->v[VR_Lt_2 + i] = out[COL_OUT_Lt + i];
        inst->v[VR_Vt_1 + i] = out[COL_OUT_Vt + i];
    }
    inst->outputsDirty = false;
}

static double max_abs(const double *a, int n) {
    double m = 0.0;
    for (int i = 0; i < n; i++) if (fabs(a[i]) > m) m = fabs(a[i]);
    return m;
}

#define STEADY_ROUNDING_TOL 1e-8   /* per h: accepted once the iterations stop improving */
#define STEADY_RESTARTS 4          /* continuation runs from the kept state before giving up */
#define STEADY_TRANSIENT_STEPS 20  /* implicit-Euler time steps (dt 0.01 h growing 1.5x) before a restart */

/* One implicit-Euler step of pseudo time dt from the kept state inst->xs (r: its residual):
 * trial = xs + d with (I/dt - J) d = r, clipped, and r overwritten by the trial's residual. */
static bool steady_trial(ModelInstance *inst, const OdeModel *m, double dt, double *r, double *d, double *trial) {
    if (!ode_solve_linearized(m, inst->xs, 1.0 / dt, r, d)) return false;
    for (int j = 0; j < NX; j++) trial[j] = inst->xs[j] + d[j];
    clip_states(inst, trial);
    rhs(inst, trial, r);
    return true;
}

/* Steady state by pseudo-transient continuation: implicit-Euler steps (I/dt - J)*d = f with a
 * pseudo time step dt (h) that grows while the residual falls, ending in plain Newton steps. */
static Status solve_steady_state(ModelInstance *inst) {
    const OdeModel m = column_ode(inst);
    double *r = inst->work + W_RES, *d = inst->work + W_DX, *trial = inst->work + W_TRIAL;
    rhs(inst, inst->xs, r);
    double rnorm = max_abs(r, NX);
    /* A collapse of dt (the monotone search stuck where the residual must rise before it falls)
     * restarts it after a stretch of plain implicit-Euler time steps, taken whatever the residual
     * does: the physical path around the obstacle. A sequence that converges at once is unchanged. */
    for (int restart = 0, it = 0; restart < STEADY_RESTARTS; restart++) {
        double dt = 0.01;
        if (restart > 0) {
            for (int k = 0; k < STEADY_TRANSIENT_STEPS; k++, it++, dt *= 1.5) {
                if (!steady_trial(inst, &m, dt, r, d, trial)) break;
                if (!all_finite(r, NX)) { rhs(inst, inst->xs, r); break; }
                memcpy(inst->xs, trial, sizeof(double) * NX);
            }
            rnorm = max_abs(r, NX);
            dt = 0.01;
        }
        for (int k = 0; k < 400; k++, it++) {
            if (rnorm < 1e-11) {
                logMessage(inst, OK, "logEvents", "steady state found after %d iterations (|f| = %.3g per h)", it, rnorm);
                return OK;
            }
            if (!steady_trial(inst, &m, dt, r, d, trial)) { dt *= 0.25; continue; }
            double tnorm = all_finite(r, NX) ? max_abs(r, NX) : INFINITY;
            if (tnorm < 1.5 * rnorm) {
                memcpy(inst->xs, trial, sizeof(double) * NX);
                rnorm = tnorm;
                if (dt < 1e8) dt *= 2.0;
            } else {
                rhs(inst, inst->xs, r);    /* restore the residual of the kept state */
                dt *= 0.25;
                if (dt < 1e-9) break;
            }
        }
        if (rnorm < STEADY_ROUNDING_TOL) break;
    }
    /* Newton stalls at the rounding level of the large flows' balances (1e-10 per h at a few
     * hundred lbmol/h) before reaching 1e-11: a state drifting 1e-3 mf in 1e5 h is a steady state. */
    if (rnorm < STEADY_ROUNDING_TOL) {
        logMessage(inst, OK, "logEvents", "steady state found at the rounding level (|f| = %.3g per h)", rnorm);
        return OK;
    }
    logMessage(inst, Error, "logStatusError",
               "no steady state found for F=%g z=%g L=%g V=%g eta=%g (residual %.3g per h); "
               "set initSteady=false to start from x_start/M_start",
               inst->v[VR_F], inst->v[VR_z], inst->v[VR_L], inst->v[VR_V], inst->v[VR_eta], rnorm);
    return Error;
}

static void note_hydraulic_limit(ModelInstance *inst) {
    bool active = inst->v[VR_hydraulicLimit] > 0.5;
    bool was = (inst->modelFlags & FLAG_HYDRAULIC_LIMIT) != 0;
    if (active && !was)
        logMessage(inst, Warning, "logStatusWarning",
                   "t = %g s: hydraulic limit, D or B clipped at 0 (L=%g, V=%g, Lt[2]=%g, Vt[N]=%g lbmol/h)",
                   inst->time, inst->v[VR_L], inst->v[VR_V], inst->v[VR_Lt_2], inst->v[VR_Vt_1 + COL_N - 1]);
    inst->modelFlags = active ? (inst->modelFlags | FLAG_HYDRAULIC_LIMIT) : (inst->modelFlags & ~FLAG_HYDRAULIC_LIMIT);
}

/* x_start / M_start, or the steady state for the current inputs solved from them as first guess. */
static Status initial_state(ModelInstance *inst) {
    model_reset(inst);
    return inst->v[VR_initSteady] > 0.5 ? solve_steady_state(inst) : OK;
}

void model_update_outputs(ModelInstance *inst) {
    /* In initialization mode the outputs belong to the initial state of the current values. */
    if (inst->state == InitializationMode) initial_state(inst);
    compute_outputs(inst);
}

Status model_exit_initialization(ModelInstance *inst) {
    Status s = initial_state(inst);
    if (s > Warning) return s;
    compute_outputs(inst);
    note_hydraulic_limit(inst);
    return OK;
}

/* Whether the inputs are the ones of the previous doStep (then a stiff step may reach past the
 * communication point); remembers them for the next. */
static bool inputs_unchanged(ModelInstance *inst) {
    double u[COL_NU], *last = inst->xs + XS_INPUTS;
    bool same;
    gather_inputs(inst, u);
    same = last[0] == 1.0 && memcmp(last + 1, u, sizeof u) == 0;
    memcpy(last + 1, u, sizeof u);
    last[0] = 1.0;
    return same;
}

Status model_do_step(ModelInstance *inst, double h) {
    OdeModel m = column_ode(inst);
    const int method = (int)inst->v[VR_integrator];
    const double dt = ODE_IS_STIFF(method) ? inst->v[VR_dtMaxStiff] : inst->v[VR_dtInternal];
    m.cross = inputs_unchanged(inst);
    if (ODE_IS_STIFF(method)) error_scales(inst, inst->work + W_SCALE);
    Status s = ode_integrate(&m, method, h / SECONDS_PER_HOUR, dt / SECONDS_PER_HOUR, inst->v[VR_tolStiff],
                             &inst->xs[XS_HINT]);
    if (s > Warning) return s;
    compute_outputs(inst);
    note_hydraulic_limit(inst);
    return OK;
}
