/* Inverse NARX control (SPEC 11.6, 12.1): one model file over the shared FMI glue for the motor's
 * NARX_Inverse and the chemostat's NARX_Chemostat. The nets' C is generated from the ONNX files
 * that travel in resources/ (inverse.onnx, and forward.onnx where NARX_HAS_FORWARD; each checked
 * by SHA-256 at instantiation). The builder names the signals per plant (model_config.h maps the
 * roles below to the variables: VR_REF, VR_Y, VR_U, ...).
 *
 * One controller sample per doStep (the sampling time is the communication step), at its start
 * t_k, with the inputs as they are at t_k: y_k measured, r = r(t_k+1), the output wanted at the next
 * sample. The three structures of SPEC 12.1:
 *
 *   direct inverse   u_nn = NN_inv(r, y_k, y_k-1, u_k-1)
 *   inverse + PID    the same, plus u_pid = Kp (e + I / Ti + Td (e - e_prev) / h), e = r - y_k, I += e h
 *   IMC (withIMC)    the forward net runs in parallel with the plant on the commands alone,
 *                      ym_k = NN_fwd(ym_k-1, ym_k-2, u_k-1, u_k-2);
 *                    the model-plant difference d_k = y_k - ym_k, filtered (first order, tauFilter),
 *                    is fed back to the reference, r* = r - d_f, and the inverse works in the
 *                    model's world: u_nn = NN_inv(r*, ym_k, ym_k-1, u_k-1). Noise reaches u only
 *                    through the filtered d_f.
 *
 * u_k = clamp(u_nn + u_pid, uMin, uMax) (the nets' training range) is the output held over
 * (t_k, t_k+1]. While u_k is clamped the PID integral is not advanced in the direction that pushes it
 * further (conditional integration). Before the first sample y_k-1 = ym_k-1 = ym_k-2 = yStart and
 * u_k-1 = u_k-2 = uStart.
 */
#include <math.h>

#include "model.h"
#include "nn_net.h"
#include "nn_resource.h"
#if NARX_HAS_FORWARD
#include "fwd_net.h"
#endif

enum { X_Y_PREV = 0, X_U_PREV, X_U_PREV2, X_INT, X_E_PREV, X_U, X_U_NN, X_U_PID, X_E, X_YM, X_YM_PREV, X_D_HAT,
       NARX_NXS };

#define P(name) (inst->v[VR_##name])

static void publish(ModelInstance *inst)
{
    const double *x = inst->xs;
    inst->v[VR_U] = x[X_U];
    inst->v[VR_U_NN] = x[X_U_NN];
    inst->v[VR_U_PID] = x[X_U_PID];
    inst->v[VR_error] = x[X_E];
    inst->v[VR_integral] = x[X_INT];
#if NARX_HAS_FORWARD
    inst->v[VR_Y_MODEL] = x[X_YM];
    inst->v[VR_d_hat] = x[X_D_HAT];
#endif
    inst->outputsDirty = false;
}

Status model_instantiate(ModelInstance *inst)
{
    Status s = nn_check_resource(inst);
#if NARX_HAS_FORWARD
    if (s == OK) s = nn_check_file(inst, FWD_ONNX_FILE, FWD_ONNX_SHA256);
#endif
    return s;
}

void model_reset(ModelInstance *inst)
{
    double *x = inst->xs;
    x[X_Y_PREV] = x[X_YM] = x[X_YM_PREV] = inst->v[VR_Y_START];
    x[X_U_PREV] = x[X_U_PREV2] = x[X_U] = inst->v[VR_U_START];
    x[X_INT] = x[X_E_PREV] = x[X_U_NN] = x[X_U_PID] = x[X_E] = x[X_D_HAT] = 0.0;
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
    const double lo = inst->v[VR_U_MIN], hi = inst->v[VR_U_MAX];
    if (!(lo < hi)) {
        logMessage(inst, Error, "logStatusError", "the lower command limit %g must be below the upper %g", lo, hi);
        return Error;
    }
    if (P(withPID) > 0.5 && !(P(Ti) > 0.0)) {
        logMessage(inst, Error, "logStatusError", "withPID needs Ti > 0 s, got %g", P(Ti));
        return Error;
    }
#if NARX_HAS_FORWARD
    if (P(withIMC) > 0.5 && P(withPID) > 0.5) {
        logMessage(inst, Error, "logStatusError", "withIMC and withPID exclude each other (SPEC 12.1 has the "
                   "inverse + PID and the IMC structure, not both)");
        return Error;
    }
#endif
    model_reset(inst);
    inst->xs[X_U] = inst->xs[X_U_PREV] = inst->xs[X_U_PREV2] = fmin(fmax(inst->v[VR_U_START], lo), hi);
    publish(inst);
    return OK;
}

static Status net_failed(ModelInstance *inst, const char *which, double value, double r, double y)
{
    logMessage(inst, Error, "logStatusError", "t = %g s: the %s net gave %g for r = %g, y = %g; the last command "
               "%g is kept", inst->time, which, value, r, y, inst->xs[X_U]);
    return Error;
}

Status model_do_step(ModelInstance *inst, double h)
{
    double *x = inst->xs;
    const double y = inst->v[VR_Y], r = inst->v[VR_REF];
    double in[NN_N_IN] = {r, y, x[X_Y_PREV], x[X_U_PREV]};
    double out[NN_N_OUT], u, e = r - y, upid = 0.0, integral = x[X_INT];
    double ym = x[X_YM], d_hat = x[X_D_HAT];

#if NARX_HAS_FORWARD
    if (P(withIMC) > 0.5) {
        const double fin[FWD_N_IN] = {x[X_YM], x[X_YM_PREV], x[X_U_PREV], x[X_U_PREV2]};
        double fout[FWD_N_OUT];
        fwd_forward(fin, fout);
        if (!isfinite(fout[0])) return net_failed(inst, "forward", fout[0], r, y);
        ym = fout[0];
        /* first-order filter of the model-plant difference, exact for a sample-and-hold input */
        d_hat += (P(tauFilter) > 0.0 ? -expm1(-h / P(tauFilter)) : 1.0) * ((y - ym) - d_hat);
        in[0] = r - d_hat;
        in[1] = ym;
        in[2] = x[X_YM];
    }
#endif
    nn_forward(in, out);
    if (!isfinite(out[0])) return net_failed(inst, "inverse", out[0], r, y);
    if (P(withPID) > 0.5) {
        integral += e * h;
        upid = P(Kp) * (e + integral / P(Ti) + P(Td) * (e - x[X_E_PREV]) / h);
    }
    u = fmin(fmax(out[0] + upid, inst->v[VR_U_MIN]), inst->v[VR_U_MAX]);
    /* conditional integration: at a limit, the integral keeps only changes back into range */
    if (P(withPID) > 0.5 && u != out[0] + upid && (u - (out[0] + upid)) * e < 0.0) integral = x[X_INT];
    x[X_INT] = integral;
    x[X_U_NN] = out[0];
    x[X_U_PID] = upid;
    x[X_E] = x[X_E_PREV] = e;
    x[X_U_PREV2] = x[X_U_PREV];
    x[X_U] = x[X_U_PREV] = u;
    x[X_Y_PREV] = y;
    x[X_YM_PREV] = x[X_YM];
    x[X_YM] = ym;
    x[X_D_HAT] = d_hat;
    publish(inst);
    return OK;
}
