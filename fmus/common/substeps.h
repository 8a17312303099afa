/* Fixed-step substepping with roll-back, shared by the plant model files whose physics is one
 * generated explicit step (motor.c, chemostat.c): a communication step of `span` (model time
 * units) is split into the fewest equal internal steps no longer than `dt_max`; a step that
 * would need more than SUBSTEPS_MAX, or that makes the state non-finite, is refused with an
 * Error log message and leaves the state as it was at the start of the communication step. */
#ifndef NEUROCOSIM_SUBSTEPS_H
#define NEUROCOSIM_SUBSTEPS_H

#include <math.h>
#include <string.h>

#include "model.h"

#define SUBSTEPS_MAX 100000000L          /* internal steps per doStep */

/* one internal step of length h from x into next */
typedef void (*InternalStep)(ModelInstance *inst, const double *x, double h, double *next);

static Status substeps(ModelInstance *inst, InternalStep step, int nx, double span, double dt_max,
                       const char *unit, double *save, double *next)
{
    const double n_real = ceil(span / dt_max - 1e-9);
    long n, k;
    int i;
    if (!(n_real <= (double)SUBSTEPS_MAX)) {
        logMessage(inst, Error, "logStatusError",
                   "a communication step of %g %s needs %.3g internal steps of %g %s (at most %ld): "
                   "use a shorter communication step or a larger dtInternal", span, unit, n_real, dt_max, unit,
                   SUBSTEPS_MAX);
        return Error;
    }
    n = n_real < 1.0 ? 1 : (long)n_real;
    memcpy(save, inst->xs, sizeof(double) * (size_t)nx);
    for (k = 0; k < n; k++) {
        step(inst, inst->xs, span / (double)n, next);
        for (i = 0; i < nx; i++) {
            if (!isfinite(next[i])) {
                memcpy(inst->xs, save, sizeof(double) * (size_t)nx);
                logMessage(inst, Error, "logStatusError",
                           "t = %g s: the state became non-finite in internal step %ld of %ld; "
                           "state restored to the start of the step", inst->time, k + 1, n);
                return Error;
            }
        }
        memcpy(inst->xs, next, sizeof(double) * (size_t)nx);
    }
    return OK;
}

#endif
