/* ToyLag: a first-order lag tau dy/dt = K u - y, the smallest plant over the shared FMI glue
 * (fmus/common); the registry test (tests/test_registry_toy.py) copies this folder elsewhere,
 * registers it and builds, checks and runs it. Exact discretization over each step h:
 *     y(t + h) = K u + (y(t) - K u) exp(-h / tau)        (u held over the step)
 */
#include <math.h>

#include "model.h"

enum { X_Y, LAG_NXS };
_Static_assert(LAG_NXS == MODEL_NSTATES, "state layout of lag.c and n_states of component.py differ");

#define P(name) (inst->v[VR_##name])

static void publish(ModelInstance *inst)
{
    inst->v[VR_y] = inst->xs[X_Y];
    inst->outputsDirty = false;
}

Status model_instantiate(ModelInstance *inst)
{
    (void)inst;
    return OK;
}

void model_reset(ModelInstance *inst)
{
    inst->xs[X_Y] = P(y_start);
    publish(inst);
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value)
{
    return check_declared_value(inst, vr, value);
}

void model_update_outputs(ModelInstance *inst)
{
    if (inst->state == InitializationMode) inst->xs[X_Y] = P(y_start);
    publish(inst);
}

Status model_exit_initialization(ModelInstance *inst)
{
    inst->xs[X_Y] = P(y_start);
    publish(inst);
    return OK;
}

Status model_do_step(ModelInstance *inst, double h)
{
    const double target = P(K) * P(u);
    inst->xs[X_Y] = target + (inst->xs[X_Y] - target) * exp(-h / P(tau));
    publish(inst);
    return OK;
}
