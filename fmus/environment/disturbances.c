/* Disturbances: seeded AR(1) drifts around nominal values, DIST_NCH channels (model file over
 * the shared FMI glue; interface generated from python/neurocosim/fmubuild/environment_fmus.py).
 *
 * Channel i (1-based), update interval D = interval[i], phi = exp(-D / tau[i]) (0 for tau = 0):
 *     d_0 = 0                         (stationaryStart = false, the default)
 *     d_0 = sigma * w_0               (stationaryStart = true: drawn from the stationary law)
 *     d_k = phi * d_{k-1} + sigma * sqrt(1 - phi^2) * w_k      at t = k * D
 *     y[i] = min(max(nominal[i] + d, lower[i]), upper[i])
 * with w_k ~ N(0, 1) from the channel's own stream (env_common.h), so d is stationary with
 * standard deviation sigma and lag-1 autocorrelation phi. d is held between updates; nominal[i]
 * is an input and reaches y[i] at once (direct feedthrough), so an upset of the nominal value is
 * instantaneous while the drift continues on top. A doStep processes every update instant
 * k * D in (t, t + h] (start time t0: d_0 belongs to t0, the next update is the first k * D > t0).
 *
 * FMU state xs[], per channel: generator (RNG_NDOUBLES), d, index k of the next update.
 */
#include <math.h>
#include <string.h>

#include "model.h"
#include "env_common.h"

#define NCH DIST_NCH
#define NXS_CH (RNG_NDOUBLES + 2)
#define X_RNG 0
#define X_D RNG_NDOUBLES
#define X_NEXT (RNG_NDOUBLES + 1)
_Static_assert(NCH * NXS_CH == MODEL_NSTATES, "state layout of disturbances.c and n_states of fmubuild/environment_fmus.py differ");
_Static_assert(MODEL_NWORK == MODEL_NSTATES, "work of disturbances.c (a copy of the states) and n_work of fmubuild/environment_fmus.py differ");

static double *chan(ModelInstance *inst, int i) { return inst->xs + (size_t)i * NXS_CH; }

/* the glue stores Integer values as integral doubles within the int32 range */
static int32_t seed_of(const ModelInstance *inst) { return (int32_t)inst->v[VR_seed]; }

static double phi_of(const ModelInstance *inst, int i)
{
    double tau = inst->v[VR_tau_1 + i];
    return tau > 0.0 ? exp(-inst->v[VR_interval_1 + i] / tau) : 0.0;
}

static void compute_outputs(ModelInstance *inst)
{
    int i;
    for (i = 0; i < NCH; i++) {
        double d = chan(inst, i)[X_D];
        double y = inst->v[VR_nominal_1 + i] + d;
        y = fmax(y, inst->v[VR_lower_1 + i]);
        y = fmin(y, inst->v[VR_upper_1 + i]);
        inst->v[VR_d_1 + i] = d;
        inst->v[VR_y_1 + i] = y;
    }
    inst->outputsDirty = false;
}

/* Seed the streams, d_0, first update index; outputs. */
static void initialize(ModelInstance *inst)
{
    int i;
    int32_t seed = seed_of(inst);
    for (i = 0; i < NCH; i++) {
        double *x = chan(inst, i);
        Rng r;
        rng_seed(&r, seed, RNG_STREAM_DISTURBANCES, (uint32_t)(i + 1));
        x[X_D] = inst->v[VR_stationaryStart] > 0.5 ? inst->v[VR_sigma_1 + i] * rng_gauss(&r) : 0.0;
        rng_store(&r, x + X_RNG);
        x[X_NEXT] = env_first_next_index(inst->time, inst->v[VR_interval_1 + i]);
    }
    compute_outputs(inst);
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
    return check_declared_value(inst, vr, value);
}

void model_update_outputs(ModelInstance *inst)
{
    if (inst->state == InitializationMode)
        initialize(inst);
    else
        compute_outputs(inst);
}

Status model_exit_initialization(ModelInstance *inst)
{
    int i;
    Status s = OK;
    for (i = 0; i < NCH; i++) {
        if (!(inst->v[VR_lower_1 + i] <= inst->v[VR_upper_1 + i])) {
            logMessage(inst, Error, "logStatusError",
                       "lower[%d] = %g is above upper[%d] = %g: the clip interval is empty",
                       i + 1, inst->v[VR_lower_1 + i], i + 1, inst->v[VR_upper_1 + i]);
            s = Error;
        }
    }
    if (s != OK) return s;
    initialize(inst);
    logMessage(inst, OK, "logEvents", "%d AR(1) drift channels seeded with seed %d", NCH,
               (int)seed_of(inst));
    return OK;
}

Status model_do_step(ModelInstance *inst, double h)
{
    const double tEnd = inst->time + h;
    double *save = inst->work;
    int i;
    if (env_check_step_length(inst, h, NCH, NXS_CH, X_NEXT, VR_interval_1, "drift updates") != OK)
        return Error;
    memcpy(save, inst->xs, sizeof(double) * MODEL_NSTATES);
    for (i = 0; i < NCH; i++) {
        double *x = chan(inst, i);
        double interval = inst->v[VR_interval_1 + i];
        double phi = phi_of(inst, i);
        double gain = inst->v[VR_sigma_1 + i] * sqrt(1.0 - phi * phi);
        double d = x[X_D], k = x[X_NEXT];
        Rng r;
        rng_load(&r, x + X_RNG);
        while (env_instant_reached(k, interval, tEnd)) {
            d = phi * d + gain * rng_gauss(&r);
            k += 1.0;
        }
        if (!isfinite(d)) {
            memcpy(inst->xs, save, sizeof(double) * MODEL_NSTATES);
            logMessage(inst, Error, "logStatusError",
                       "t = %g s: drift of channel %d became non-finite (sigma[%d] = %g); "
                       "state restored to the start of the step", inst->time, i + 1, i + 1,
                       inst->v[VR_sigma_1 + i]);
            return Error;
        }
        x[X_D] = d;
        x[X_NEXT] = k;
        rng_store(&r, x + X_RNG);
    }
    compute_outputs(inst);
    return OK;
}
