/* Parts shared by the column controller FMUs (gmc_nn.c, pi_ff.c): the common interface
 * (inputs xD, xB, F, z, xD_sp, xB_sp, auto; outputs L, V), the sampled reference trajectory, the
 * optional lead-lag on the measured F and z, MV rate and range limits, and the check of
 * physically meaningless measurements.
 *
 * Sampling: one controller execution per doStep, at its start t, with the inputs as they are at
 * t; the outputs after doStep(t, h) are the moves to apply over [t, t + h] (held). Upstream-first
 * (Gauss-Seidel) masters that step the controller before the plant therefore apply the moves
 * without delay; the controller interval is the communication step (1 min by default).
 * Times inside the laws are in hours (the source's units): dt = h / 3600.
 */
#ifndef NEUROCOSIM_CTRL_COMMON_H
#define NEUROCOSIM_CTRL_COMMON_H

#include <math.h>

#include "model.h"

/* State slots shared by both controllers (xs[]); model-specific slots follow CTRL_NXS. */
enum {
    X_AUTO = 0,      /* 1 while in automatic (after the switch-on step) */
    X_REF_D, X_REF_B,/* reference trajectory of the setpoints (mf) */
    X_L, X_V,        /* moves applied over the last interval (lbmol/h) */
    X_FF_F, X_FF_Z,  /* lead-lag outputs for F and z */
    X_F_PREV, X_Z_PREV,
    X_GARBAGE,       /* 1 while the measurements are physically meaningless (logged once) */
    X_OP_D, X_OP_B,  /* operator setpoints in effect (mf) */
    X_SAT_L, X_SAT_V,/* 1 while the move sat at a bound over the last interval (MV limit or the net's output bound) */
    X_BOUND_H,       /* hours the moves have sat at a bound without a break (ctrl_watch_bounds) */
    X_BOUND_WARNED,  /* 1 once that stretch is logged */
    CTRL_NXS
};

static inline double ctrl_clamp(double u, double lo, double hi)
{
    return u < lo ? lo : (u > hi ? hi : u);
}

/* Backward-Euler lead-lag (T_lead s + 1)/(T_lag s + 1) of one sample; T = 0, 0 passes u. */
static inline double ctrl_lead_lag(double y_prev, double u, double u_prev, double T_lead,
                                   double T_lag, double dt)
{
    return (T_lag * y_prev + (T_lead + dt) * u - T_lead * u_prev) / (T_lag + dt);
}

/* First-order reference trajectory toward the operator setpoint (S1 §6.1; docs/sources.md D7). */
static inline double ctrl_reference(double ref, double sp, double tau, double dt)
{
    return ref + dt / (tau + dt) * (sp - ref);
}

/* Which bound holds a limited move: +1 an upper one (the move is below what was asked), -1 a
 * lower one, 0 none. */
static inline int ctrl_side(double applied, double asked)
{
    return applied < asked ? 1 : (applied > asked ? -1 : 0);
}

/* Rate limit (|u - u_prev| <= du_max) then range limit; *limited set when either acted. */
static inline double ctrl_limit(double u, double u_prev, double du_max, double lo, double hi,
                                int *limited)
{
    double r = ctrl_clamp(u, u_prev - du_max, u_prev + du_max);
    double c = ctrl_clamp(r, lo, hi);
    *limited = (c != u);
    return c;
}

/* F and z through the optional lead-lag (T = 0, 0: unchanged); first = initialization. */
static inline void ctrl_filter_feed(ModelInstance *inst, double F, double z, double T_lead, double T_lag,
                                    double dt, int first)
{
    double *x = inst->xs;
    if (first) {
        x[X_FF_F] = F;
        x[X_FF_Z] = z;
    } else {
        x[X_FF_F] = ctrl_lead_lag(x[X_FF_F], F, x[X_F_PREV], T_lead, T_lag, dt);
        x[X_FF_Z] = ctrl_lead_lag(x[X_FF_Z], z, x[X_Z_PREV], T_lead, T_lag, dt);
    }
    x[X_F_PREV] = F;
    x[X_Z_PREV] = z;
}

/* Operator setpoints: in automatic the setpoint inputs rule — the setpoints in effect are the
 * inputs at every interval. Bumpless transfer does not come from holding them: at switch-on the
 * reference trajectory starts at the measurements and moves toward the inputs (ctrl_reference).
 * In manual the setpoints in effect track the measurements (ctrl_manual), so a switch-on with
 * setpoint inputs equal to the measurements moves nothing. (Holding the measured compositions as
 * setpoints, as S1's Chapter VI tests do, is the job of the setpoint schedule, not the controller.) */
static inline void ctrl_setpoints(ModelInstance *inst, double spD, double spB)
{
    inst->xs[X_OP_D] = spD;
    inst->xs[X_OP_B] = spB;
}

/* The references of an interval in automatic (after ctrl_setpoints): at the switch-on (X_AUTO still
 * 0) they start at the measurements — bumpless — and the controller is marked automatic; after it
 * they move toward the setpoints in effect (ctrl_reference, time constants tauD, tauB in h). */
static inline void ctrl_advance_references(ModelInstance *inst, double xD, double xB, double tauD, double tauB,
                                           double dt)
{
    double *x = inst->xs;
    if (x[X_AUTO] < 0.5) {
        x[X_REF_D] = xD;
        x[X_REF_B] = xB;
        x[X_AUTO] = 1.0;
    } else {
        x[X_REF_D] = ctrl_reference(x[X_REF_D], x[X_OP_D], tauD, dt);
        x[X_REF_B] = ctrl_reference(x[X_REF_B], x[X_OP_B], tauB, dt);
    }
}

/* Manual operation (auto false): the moves are the manual values and the reference follows the
 * measurements, so that the switch-on starts from them. Returns 1 when in manual. */
static inline int ctrl_manual(ModelInstance *inst, int is_auto, double L_manual, double V_manual,
                              double xD, double xB)
{
    double *x = inst->xs;
    if (is_auto) return 0;
    x[X_AUTO] = 0.0;
    x[X_L] = L_manual;
    x[X_V] = V_manual;
    x[X_REF_D] = x[X_OP_D] = xD;
    x[X_REF_B] = x[X_OP_B] = xB;
    x[X_SAT_L] = x[X_SAT_V] = 0.0;
    x[X_BOUND_H] = x[X_BOUND_WARNED] = 0.0;
    return 1;
}

/* A move that sits at a bound (X_SAT_L, X_SAT_V: its range or rate limit, or the net's output bound) for
 * CTRL_BOUND_WARN_H at a stretch is logged once per stretch: the loop has lost its move, and the setpoints
 * may not be reachable inside the limits (the stress suite counts such a run out of control). Called at
 * the end of an automatic interval of dt hours with the interval's status s; returns s, raised to
 * Warning on the interval that logs. */
#define CTRL_BOUND_WARN_H 1.0

static inline Status ctrl_watch_bounds(ModelInstance *inst, double dt, Status s)
{
    double *x = inst->xs;
    if (x[X_SAT_L] == 0.0 && x[X_SAT_V] == 0.0) {
        x[X_BOUND_H] = x[X_BOUND_WARNED] = 0.0;
        return s;
    }
    x[X_BOUND_H] += dt;
    if (x[X_BOUND_H] < CTRL_BOUND_WARN_H - 1e-9 || x[X_BOUND_WARNED] > 0.5) return s;
    x[X_BOUND_WARNED] = 1.0;
    logMessage(inst, Warning, "logStatusWarning",
               "t = %g s: the moves have sat at a bound for %g h (L = %g lbmol/h %s, V = %g lbmol/h %s; "
               "a range or rate limit or the net's output bound): the setpoints xD = %g, xB = %g may not be "
               "reachable inside the limits at this feed", inst->time, x[X_BOUND_H],
               x[X_L], x[X_SAT_L] > 0.0 ? "at its top" : (x[X_SAT_L] < 0.0 ? "at its bottom" : "free"),
               x[X_V], x[X_SAT_V] > 0.0 ? "at its top" : (x[X_SAT_V] < 0.0 ? "at its bottom" : "free"),
               x[X_OP_D], x[X_OP_B]);
    return s == OK ? Warning : s;
}

/* The outputs GMC_NN and NN_MBC share (the moves and the GMC reference law's targets, references,
 * setpoints in effect and integrals): a macro, since each model file has its own value references
 * and state slots under the same names. */
#define CTRL_PUBLISH_GMC_LAW(inst, x) do {                                          \
        (inst)->v[VR_L] = (x)[X_L];         (inst)->v[VR_V] = (x)[X_V];             \
        (inst)->v[VR_xD_ss] = (x)[X_SS_D];  (inst)->v[VR_xB_ss] = (x)[X_SS_B];      \
        (inst)->v[VR_xD_ref] = (x)[X_REF_D]; (inst)->v[VR_xB_ref] = (x)[X_REF_B];   \
        (inst)->v[VR_xD_op] = (x)[X_OP_D];  (inst)->v[VR_xB_op] = (x)[X_OP_B];      \
        (inst)->v[VR_intD] = (x)[X_INT_D];  (inst)->v[VR_intB] = (x)[X_INT_B];      \
    } while (0)

/* The MV ranges must not be empty (checked at the exit of initialization). */
static inline Status ctrl_check_ranges(ModelInstance *inst, double Lmin, double Lmax, double Vmin, double Vmax)
{
    if (Lmin <= Lmax && Vmin <= Vmax) return OK;
    logMessage(inst, Error, "logStatusError", "empty MV range: Lmin = %g, Lmax = %g, Vmin = %g, Vmax = %g",
               Lmin, Lmax, Vmin, Vmax);
    return Error;
}

/* Measured values outside their physical domain (compositions outside [0, 1], negative feed)
 * are used as they are — the net's outputs are bounded (S1 §2.2, tanh), the PI's limited — but logged
 * as a warning when they first appear. Returns Warning on that step. */
static inline int ctrl_meaningless(double xD, double xB, double F, double z)
{
    return !(xD >= 0.0 && xD <= 1.0 && xB >= 0.0 && xB <= 1.0 && z >= 0.0 && z <= 1.0 && F >= 0.0);
}

static inline Status ctrl_check_measurements(ModelInstance *inst, double xD, double xB, double F,
                                             double z)
{
    int garbage = ctrl_meaningless(xD, xB, F, z);
    Status s = OK;
    if (garbage && inst->xs[X_GARBAGE] < 0.5) {
        logMessage(inst, Warning, "logStatusWarning",
                   "t = %g s: physically meaningless measurements (xD = %g, xB = %g, F = %g, z = %g) "
                   "used as they are; the moves stay within the MV limits", inst->time, xD, xB, F, z);
        s = Warning;
    }
    inst->xs[X_GARBAGE] = garbage ? 1.0 : 0.0;
    return s;
}

#endif
