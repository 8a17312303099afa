/* Instruments: sampled measurement chain, INSTR_NCH channels (model file over the shared FMI
 * glue; interface generated from python/neurocosim/fmubuild/environment_fmus.py).
 *
 * Channel i (1-based), sample interval D = interval[i], sample instants t = k * D:
 *     true value u[i] --> dead time (m = round(deadTime[i] / D) samples, ring buffer)
 *                     --> + Gaussian noise, std s = sqrt(sigma[i]^2 + (sigmaRel[i] * delayed)^2)
 *                     --> first-order filter  yf_k = yf_{k-1} + alpha[i] * (noisy_k - yf_{k-1})
 *                     --> y[i] = yf, held until the next sample
 * (the order of docs/sources.md D3). One N(0, 1) variate per sample and channel, drawn even when s = 0, so the
 * noise sequence of a seed does not depend on the sigmas.
 *
 * Co-simulation timing: a doStep from t to t + h takes every sample instant k * D in (t, t + h]
 * with the input value set at the step start t (the inputs are held over the communication
 * step); a step spanning several instants processes all of them. There is no direct
 * feedthrough: y[i] changes only in doStep (and at initialization).
 * Initialization (start time t0): the delay line is filled with u[i](t0) and the filter starts
 * at u[i](t0); then the sample of t0 is taken, so y[i](t0) = u + alpha * noise: no start-up
 * transient. The next sample is the first k * D > t0.
 *
 * FMU state xs[], per channel: generator (RNG_NDOUBLES), next sample index, filter state,
 * ring-buffer head, delay length m, ring buffer (INSTR_MAX_DELAY samples).
 */
#include <math.h>
#include <string.h>

#include "model.h"
#include "env_common.h"

#define NCH INSTR_NCH
#define MAXD INSTR_MAX_DELAY
#define X_RNG 0
#define X_NEXT (RNG_NDOUBLES + 0)
#define X_FILTER (RNG_NDOUBLES + 1)
#define X_HEAD (RNG_NDOUBLES + 2)
#define X_M (RNG_NDOUBLES + 3)
#define X_BUF (RNG_NDOUBLES + 4)
#define NXS_CH (X_BUF + MAXD)
_Static_assert(NCH * NXS_CH == MODEL_NSTATES, "state layout of instruments.c and n_states of fmubuild/environment_fmus.py differ");
_Static_assert(MODEL_NWORK == MODEL_NSTATES + MODEL_NVARS, "work of instruments.c (a copy of states and values) and n_work of fmubuild/environment_fmus.py differ");

static double *chan(ModelInstance *inst, int i) { return inst->xs + (size_t)i * NXS_CH; }

static int32_t seed_of(const ModelInstance *inst) { return (int32_t)inst->v[VR_seed]; }

/* deadTime / interval in samples, rounded to the nearest integer (may exceed MAXD) */
static double delay_samples(const ModelInstance *inst, int i)
{
    return floor(inst->v[VR_deadTime_1 + i] / inst->v[VR_interval_1 + i] + 0.5);
}

/* hypot without overflow, from IEEE-exact operations only (bit-reproducible) */
static double noise_scale(double a, double b)
{
    double hi, lo;
    a = fabs(a);
    b = fabs(b);
    hi = a > b ? a : b;
    lo = a > b ? b : a;
    if (hi == 0.0) return 0.0;
    if (lo == 0.0) return hi;
    lo /= hi;
    return hi * sqrt(1.0 + lo * lo);
}

/* One sample of channel i with the true value u: dead time, noise, filter. */
static void take_sample(ModelInstance *inst, int i, double *x, Rng *r, double u)
{
    /* range-checked: a corrupt deserialized state must not index outside the buffer */
    int m = (x[X_M] >= 0.0 && x[X_M] <= (double)MAXD) ? (int)x[X_M] : 0;
    double delayed, noisy, s;
    if (m > 0) {
        int head = (x[X_HEAD] >= 0.0 && x[X_HEAD] < (double)m) ? (int)x[X_HEAD] : 0;
        delayed = x[X_BUF + head];
        x[X_BUF + head] = u;
        x[X_HEAD] = (double)((head + 1) % m);
    } else {
        delayed = u;
    }
    s = noise_scale(inst->v[VR_sigma_1 + i], inst->v[VR_sigmaRel_1 + i] * delayed);
    noisy = delayed + s * rng_gauss(r);
    x[X_FILTER] += inst->v[VR_alpha_1 + i] * (noisy - x[X_FILTER]);
    inst->v[VR_delayed_1 + i] = delayed;
    inst->v[VR_noisy_1 + i] = noisy;
}

static void copy_outputs(ModelInstance *inst)
{
    int i;
    for (i = 0; i < NCH; i++) inst->v[VR_y_1 + i] = chan(inst, i)[X_FILTER];
    inst->outputsDirty = false;
}

static void initialize(ModelInstance *inst)
{
    int i, j;
    int32_t seed = seed_of(inst);
    for (i = 0; i < NCH; i++) {
        double *x = chan(inst, i);
        double u = inst->v[VR_u_1 + i];
        double m = delay_samples(inst, i);
        Rng r;
        if (!(m >= 0.0)) m = 0.0;
        if (m > MAXD) m = MAXD;          /* refused at exit of initialization; never overflow */
        rng_seed(&r, seed, RNG_STREAM_INSTRUMENTS, (uint32_t)(i + 1));
        x[X_M] = m;
        x[X_HEAD] = 0.0;
        for (j = 0; j < MAXD; j++) x[X_BUF + j] = u;
        x[X_FILTER] = u;
        take_sample(inst, i, x, &r, u);
        rng_store(&r, x + X_RNG);
        x[X_NEXT] = env_first_next_index(inst->time, inst->v[VR_interval_1 + i]);
    }
    copy_outputs(inst);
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
    /* Initialization mode: the outputs of the initial sample of the current values. Otherwise
     * the held outputs stand (no direct feedthrough). */
    if (inst->state == InitializationMode)
        initialize(inst);
    else
        inst->outputsDirty = false;
}

Status model_exit_initialization(ModelInstance *inst)
{
    int i;
    Status s = OK;
    for (i = 0; i < NCH; i++) {
        double D = inst->v[VR_deadTime_1 + i], dt = inst->v[VR_interval_1 + i];
        double m = delay_samples(inst, i);
        if (m > MAXD) {
            logMessage(inst, Error, "logStatusError",
                       "deadTime[%d] = %g s is %g samples of interval[%d] = %g s; this build holds "
                       "at most %d samples per channel (INSTR_MAX_DELAY): use a longer interval or "
                       "build a variant with instruments_model(max_delay_samples=...)",
                       i + 1, D, m, i + 1, dt, MAXD);
            s = Error;
        } else if (fabs(D - m * dt) > 1e-9 * fmax(D, dt)) {
            logMessage(inst, Warning, "logStatusWarning",
                       "deadTime[%d] = %g s is not a multiple of interval[%d] = %g s; "
                       "rounded to %g samples = %g s", i + 1, D, i + 1, dt, m, m * dt);
            if (s < Warning) s = Warning;
        }
    }
    if (s > Warning) return s;
    initialize(inst);
    logMessage(inst, OK, "logEvents", "%d measurement channels initialized with seed %d", NCH,
               (int)seed_of(inst));
    return s;
}

Status model_do_step(ModelInstance *inst, double h)
{
    const double tEnd = inst->time + h;
    double *save = inst->work;
    int i;
    if (env_check_step_length(inst, h, NCH, NXS_CH, X_NEXT, VR_interval_1, "samples") != OK)
        return Error;
    memcpy(save, inst->xs, sizeof(double) * MODEL_NSTATES);
    memcpy(save + MODEL_NSTATES, inst->v, sizeof(double) * MODEL_NVARS);
    for (i = 0; i < NCH; i++) {
        double *x = chan(inst, i);
        double interval = inst->v[VR_interval_1 + i];
        double u = inst->v[VR_u_1 + i];
        double k = x[X_NEXT];
        Rng r;
        rng_load(&r, x + X_RNG);
        while (env_instant_reached(k, interval, tEnd)) {
            take_sample(inst, i, x, &r, u);
            k += 1.0;
        }
        if (!isfinite(x[X_FILTER]) || !isfinite(inst->v[VR_noisy_1 + i])) {
            memcpy(inst->xs, save, sizeof(double) * MODEL_NSTATES);
            memcpy(inst->v, save + MODEL_NSTATES, sizeof(double) * MODEL_NVARS);
            logMessage(inst, Error, "logStatusError",
                       "t = %g s: measurement of channel %d became non-finite (u[%d] = %g, "
                       "sigma = %g, sigmaRel = %g); state restored to the start of the step",
                       inst->time, i + 1, i + 1, u, inst->v[VR_sigma_1 + i],
                       inst->v[VR_sigmaRel_1 + i]);
            return Error;
        }
        x[X_NEXT] = k;
        rng_store(&r, x + X_RNG);
    }
    copy_outputs(inst);
    return OK;
}
