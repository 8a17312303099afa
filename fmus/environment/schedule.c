/* Schedule: piecewise-constant or ramp signals from time tables, SCHED_NCH channels of at most
 * SCHED_MAX_BREAKPOINTS breakpoints (model file over the shared FMI glue; interface generated
 * from python/neurocosim/fmubuild/environment_fmus.py).
 *
 * Channel i (1-based) uses the first n[i] breakpoints (t[i,j], v[i,j]), j = 1..n[i], with
 * strictly increasing times (checked at the exit of initialization). At time t:
 *     t < t[i,1]                 : y[i] = v[i,1]
 *     t >= t[i,n[i]]             : y[i] = v[i,n[i]]
 *     t[i,j] <= t < t[i,j+1]     : mode[i] = 0 (step): y[i] = v[i,j]
 *                                  mode[i] = 1 (ramp): y[i] = v[i,j] + f (v[i,j+1] - v[i,j]),
 *                                                      f = (t - t[i,j]) / (t[i,j+1] - t[i,j])
 * A breakpoint counts as reached within the glue's time tolerance (1e-9 relative), so
 * communication points that are sums of step sizes switch exactly at the listed times.
 * b[i] = (y[i] >= 0.5) gives each channel as a Boolean too (a controller's auto switch).
 * Outputs are evaluated at every communication point (the end of each doStep); no states.
 */
#include <math.h>

#include "model.h"
#include "env_common.h"

#define NCH SCHED_NCH
#define MAXB SCHED_MAX_BREAKPOINTS

#define T_AT(inst, i, j) ((inst)->v[VR_t_1_1 + (i) * MAXB + (j)])
#define V_AT(inst, i, j) ((inst)->v[VR_v_1_1 + (i) * MAXB + (j)])

static int count_of(const ModelInstance *inst, int i)
{
    double n = inst->v[VR_n_1 + i];
    return n < 1.0 ? 1 : (n > MAXB ? MAXB : (int)n);
}

static double evaluate(const ModelInstance *inst, int i, double t)
{
    int n = count_of(inst, i), j = -1, k;
    for (k = 0; k < n; k++) {
        double tk = T_AT(inst, i, k);
        if (tk <= t + 1e-9 * fmax(1.0, fabs(tk))) j = k;
        else break;
    }
    if (j < 0) return V_AT(inst, i, 0);
    if (j == n - 1 || inst->v[VR_mode_1 + i] < 0.5) return V_AT(inst, i, j);
    {
        double t0 = T_AT(inst, i, j), t1 = T_AT(inst, i, j + 1);
        double v0 = V_AT(inst, i, j), v1 = V_AT(inst, i, j + 1);
        double f = (t - t0) / (t1 - t0);
        if (!(f > 0.0)) return v0;     /* also a table that is not increasing (init mode) */
        if (f >= 1.0) return v1;
        return v0 + f * (v1 - v0);
    }
}

static void compute_outputs(ModelInstance *inst, double t)
{
    int i;
    for (i = 0; i < NCH; i++) {
        inst->v[VR_y_1 + i] = evaluate(inst, i, t);
        inst->v[VR_b_1 + i] = inst->v[VR_y_1 + i] >= 0.5 ? 1.0 : 0.0;
    }
    inst->outputsDirty = false;
}

Status model_instantiate(ModelInstance *inst)
{
    (void)inst;                     /* no resources to check */
    return OK;
}

void model_reset(ModelInstance *inst)
{
    (void)inst;   /* nothing beyond the glue's reset: start values copied, outputs marked dirty */
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value)
{
    if (vr >= VR_n_1 && vr < VR_n_1 + NCH && isfinite(*value) && *value > MAXB) {
        logMessage(inst, Error, "logStatusError",
                   "%s = %g refused: this build holds at most %d breakpoints per channel "
                   "(SCHED_MAX_BREAKPOINTS); build a variant with schedule_model(max_breakpoints=...)",
                   MODEL_VARS[vr].name, *value, MAXB);
        return Error;
    }
    return check_declared_value(inst, vr, value);
}

void model_update_outputs(ModelInstance *inst)
{
    compute_outputs(inst, inst->time);
}

Status model_exit_initialization(ModelInstance *inst)
{
    int i, j;
    Status s = OK;
    for (i = 0; i < NCH; i++) {
        int n = count_of(inst, i);
        for (j = 1; j < n; j++) {
            if (!(T_AT(inst, i, j) > T_AT(inst, i, j - 1))) {
                logMessage(inst, Error, "logStatusError",
                           "t[%d,%d] = %g s is not after t[%d,%d] = %g s: the breakpoint times of "
                           "channel %d must increase strictly over its n[%d] = %d breakpoints",
                           i + 1, j + 1, T_AT(inst, i, j), i + 1, j, T_AT(inst, i, j - 1),
                           i + 1, i + 1, n);
                s = Error;
                break;
            }
        }
    }
    if (s != OK) return s;
    compute_outputs(inst, inst->time);
    return OK;
}

Status model_do_step(ModelInstance *inst, double h)
{
    compute_outputs(inst, inst->time + h);
    return OK;
}
