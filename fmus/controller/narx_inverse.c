/* NARX_Inverse: direct inverse neural control of the motor drive (SPEC 11.6), optionally with a
 * parallel PID (SPEC 12.1, structure 2); model file over the shared FMI glue. The inverse NARX
 * net's C is generated from the ONNX file that travels in resources/inverse.onnx (checked by
 * SHA-256 at instantiation).
 *
 * One controller sample per doStep (the sampling time is the communication step, 25 ms by
 * default), at its start t_k, with the inputs as they are at t_k: y_k = speed (measured), the
 * reference speed_ref = r(t_k+1), the speed wanted at the next sample. Then
 *
 *     u_nn = NN_inv(r(t_k+1), y_k, y_k-1, u_k-1)                   (SPEC 11.3 / 11.6 regressor)
 *     e = r - y_k;  u_pid = Kp (e + I / Ti + Td (e - e_prev) / h)  (withPID only; I += e h)
 *     u_k = clamp(u_nn + u_pid, uMin, uMax)                         (the training range of u)
 *
 * and u_k is the output held over (t_k, t_k+1]. While u_k is clamped the PID integral is not
 * advanced in the direction that pushes it further (conditional integration). The first sample
 * takes y_k-1 = speedStart and u_k-1 = uStart (the drive at rest by default).
 */
#include <math.h>

#include "model.h"
#include "nn_net.h"
#define NN_REBUILD_HINT "neurocosim build --only NARX_Inverse, around fmus/models/InductionMotorDrive/inverse.onnx"
#include "nn_resource.h"

enum { X_Y_PREV = 0, X_U_PREV, X_INT, X_E_PREV, X_U, X_U_NN, X_U_PID, X_E, NARX_NXS };

#define P(name) (inst->v[VR_##name])

static void publish(ModelInstance *inst)
{
    const double *x = inst->xs;
    inst->v[VR_u] = x[X_U];
    inst->v[VR_u_nn] = x[X_U_NN];
    inst->v[VR_u_pid] = x[X_U_PID];
    inst->v[VR_error] = x[X_E];
    inst->v[VR_integral] = x[X_INT];
    inst->outputsDirty = false;
}

Status model_instantiate(ModelInstance *inst)
{
    return nn_check_resource(inst);
}

void model_reset(ModelInstance *inst)
{
    double *x = inst->xs;
    x[X_Y_PREV] = P(speedStart);
    x[X_U_PREV] = x[X_U] = P(uStart);
    x[X_INT] = x[X_E_PREV] = x[X_U_NN] = x[X_U_PID] = x[X_E] = 0.0;
    publish(inst);
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value)
{
    return check_declared_value(inst, vr, value);
}

void model_update_outputs(ModelInstance *inst)
{
    if (inst->state == InitializationMode) model_reset(inst);   /* u = uStart until the first sample */
    publish(inst);
}

Status model_exit_initialization(ModelInstance *inst)
{
    if (!(P(uMin) < P(uMax))) {
        logMessage(inst, Error, "logStatusError", "uMin = %g V must be below uMax = %g V", P(uMin), P(uMax));
        return Error;
    }
    if (P(withPID) > 0.5 && !(P(Ti) > 0.0)) {
        logMessage(inst, Error, "logStatusError", "withPID needs Ti > 0 s, got %g", P(Ti));
        return Error;
    }
    model_reset(inst);
    inst->xs[X_U] = inst->xs[X_U_PREV] = fmin(fmax(P(uStart), P(uMin)), P(uMax));
    publish(inst);
    return OK;
}

Status model_do_step(ModelInstance *inst, double h)
{
    double *x = inst->xs;
    const double y = P(speed), r = P(speed_ref);
    const double in[NN_N_IN] = {r, y, x[X_Y_PREV], x[X_U_PREV]};
    double out[NN_N_OUT], u, e = r - y, upid = 0.0, integral = x[X_INT];

    nn_forward(in, out);
    if (!isfinite(out[0])) {
        logMessage(inst, Error, "logStatusError", "t = %g s: the inverse net gave %g for r = %g, y = %g rpm; "
                   "the last command %g V is kept", inst->time, out[0], r, y, x[X_U]);
        return Error;
    }
    if (P(withPID) > 0.5) {
        integral += e * h;
        upid = P(Kp) * (e + integral / P(Ti) + P(Td) * (e - x[X_E_PREV]) / h);
    }
    u = fmin(fmax(out[0] + upid, P(uMin)), P(uMax));
    /* conditional integration: at a limit, the integral keeps only changes back into range */
    if (P(withPID) > 0.5 && u != out[0] + upid && (u - (out[0] + upid)) * e < 0.0) integral = x[X_INT];
    x[X_INT] = integral;
    x[X_U_NN] = out[0];
    x[X_U_PID] = upid;
    x[X_E] = x[X_E_PREV] = e;
    x[X_U] = x[X_U_PREV] = u;
    x[X_Y_PREV] = y;
    publish(inst);
    return OK;
}
