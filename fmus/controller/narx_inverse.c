/* Inverse NARX control (S3 §4, S2 Figs. 14-16): one model file over the shared FMI glue for the motor's
 * NARX_Inverse and the chemostat's NARX_Chemostat. The nets' C is generated from the ONNX files
 * that travel in resources/ (inverse.onnx, and forward.onnx where NARX_HAS_FORWARD; each checked
 * by SHA-256 at instantiation). The builder names the signals per plant (model_config.h maps the
 * roles below to the variables: VR_REF, VR_Y, VR_U, ...).
 *
 * One controller sample per doStep (the sampling time is the communication step), at its start
 * t_k, with the inputs as they are at t_k: y_k measured, r = r(t_k+1), the output wanted at the next
 * sample. The three structures of S2 Figs. 14-16:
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
 *   integral correction (withIntegral; beyond the sources [S2], [S3]; the direct inverse only: with
 *                    withPID or withIMC it is off, with a warning at initialization) — the direct inverse with an
 *                    integral of the tracking error added to the net's reference input (as GMC adds
 *                    K2 I to the target, [S1] Eq. 5.14), so that the net's static error cannot
 *                    remain: r_now = the reference input of d samples ago (= r(t_k), the output the
 *                    net was asked for at t_k; d = NARX_HORIZON, the net's horizon),
 *                      z += h / tauCorrection (r_now - y_k)  while |r_now - y_k| <= correctionWindow,
 *                      |z| <= correctionMax,  u_nn = NN_inv(r + z, y_k, y_k-1, u_k-1)
 *                    (correctionWindow 0: correctionMax).
 *                    Integrating r_now - y_k (not r - y_k) keeps the preview out of the integral:
 *                    on a ramp r(t+d) - y(t) is the ramp's advance, not an error.
 *                    scheduledCorrection (beyond the sources): z is not one value but linear between
 *                    NARX_CORR_NODES nodes evenly over the net's reference range; each increment goes
 *                    to the two nodes around r(t_k), weighted (w_i / sum w_j^2) so that z there moves by
 *                    exactly h / tauCorrection (r_now - y_k), and the net gets z at its reference input:
 *                    the net's static error differs with the speed, and one value would carry the
 *                    correction of one speed to the next after every jump.
 *
 *   reference governor (withGovernor; beyond the sources) — the reference input r (= r(t_k+d)) is
 *                    rate and acceleration limited before any structure sees it: the governed
 *                    reference r_g moves at the rate v_g toward r,
 *                      v_g,k = clamp(v_r + sign(r - r_g) sqrt(2 refAccelMax |r - r_g|), +/-refRateMax,
 *                                    v_g,k-1 -/+ refAccelMax h),   r_g,k = r_g,k-1 + v_g,k h,
 *                    v_r the reference input's own rate where it is below refRateMax (a sine, a ramp:
 *                    followed unchanged), 0 where it is faster (a jump: approached, then stopped at r);
 *                    r_g = r once it would reach or pass r; refAccelMax = 0: the rate limit alone;
 *                    r_g starting at the first measured speed, so a jump reaches the net as a ramp the
 *                    drive can follow with its command inside the limits: the direct inverse holds no
 *                    command at a limit it does not know about, and does not overshoot when it lets go.
 *                    refLeadHorizons > 0: while the measurement lags r_g by more than refLeadHorizons
 *                    refRateMax d h in the direction r_g moves (a load holding the drive back at a start),
 *                    r_g stands still (v_g = 0) instead of running away from the drive.
 *                    The integral correction (and the PID integral) is held while the governor limits
 *                    and for 2 d samples after (the trajectory's preview, then the inverse's d samples
 *                    to reach it): the errors of a transient are not integrated and returned later.
 *
 *   predictive (NARX_HAS_PREDICTIVE; beyond the sources; the motor study's NARX_MPC) — the forward net
 *                    predicts: its state (ym_k, ym_k-1) is moved to the measurement by mpcObserverGain K,
 *                      p = NN_fwd(ym_k-1, ym_k-2, u_k-1, u_k-2) + d_hat,  ym_k = p + K (y_k - p),
 *                      d_hat += (1 - exp(-h / tauFilter)) (y_k - p)   (the one-step error, as a bias),
 *                    and over N = mpcHorizon samples yhat_j+1 = NN_fwd(yhat_j, yhat_j-1, u_j, u_j-1) + d_hat
 *                    from (ym_k, ym_k-1) for held commands u_0 .. u_M-1 (mpcBlocks move blocks of mpcBlock
 *                    samples, the last to the end). The commands minimise
 *                      sum_j (yhat_j - r_g(t_k+j) - z)^2 + sum_b (u_b - u_b-1)^2 / mpcMoveScale^2  (u_-1 = u_k-1)
 *                    inside [uMin, uMax] (projected Gauss-Newton, mpcIterations, from the better of the last
 *                    command and the inverse net's held); u_k = u_0. r_g(t_k+1 .. t_k+d) are the governed
 *                    references already given, beyond them governor_step goes on with the reference input
 *                    extrapolated at its own rate; z is the integral correction (withIntegral), conditional
 *                    on u_0 at a limit as above. Excludes withPID and withIMC.
 *                    tauBiasRecursion > 0 (the bias split): only d_s, d_hat filtered further (first order,
 *                    tauBiasRecursion), is inside the recursion, the rest d_o = d_hat - d_s is an output offset
 *                    added to every predicted output and not fed back:
 *                      yhat_j+1 = x_j+1 + d_o,  x_j+1 = NN_fwd(x_j, x_j-1, u_j, u_j-1) + d_s,  x_0 = ym_k.
 *                    In the recursion a bias moves the prediction's end by about d / (1 - a1 - a2), a1 + a2
 *                    the net's persistence (dNN_fwd/dy over both lags), noise included; as an output offset by
 *                    d. The one-step prediction (j = 0) is the same either way; in steady state d_s = d_hat.
 *                    0: the whole bias in the recursion (d_s = d_hat, d_o = 0).
 *                    tauBiasSlow > tauFilter (the ageing bias filter): d_hat filters the one-step error e_k =
 *                    y_k - NN_fwd(..) with a time constant tau_k that grows by h per sample from tauFilter up to
 *                    tauBiasSlow (tau_k = tauFilter + the time since the last restart: the gain 1 / samples of a
 *                    constant's estimate), while d_fast += (1 - exp(-h / tauFilter)) (e_k - d_fast) runs beside it;
 *                    when |d_fast - d_hat| > biasJump the filter restarts: d_hat = d_fast, tau_k = tauFilter. A
 *                    load step parts the two within a few samples and is taken up as fast as with tauFilter alone;
 *                    in a steady state the tachometer noise is averaged over tauBiasSlow. 0: tauFilter alone.
 *                    While the filter is young (tau_k < tauBiasSlow) the integral correction z holds, as it does
 *                    behind the governor: the errors of a disturbance the bias is still taking up are a transient,
 *                    and integrated they come back as an offset of the other sign for the correction's 3 s.
 *                    mpcLimitHold > 0 (the limit hold): a last command at a limit stays there while the error
 *                    r(t_k) - y_k still pushes into it by more than mpcLimitHold. Under a load the forward net
 *                    never saw, its prediction (the bias amplified by the net's persistence, the tachometer noise
 *                    in it) can promise an overshoot that does not come and back the command off its limit while
 *                    the speed is still short of the reference (the rated load at 1390 rpm needs exactly 10 V).
 *                    mpcGainFloor > 0 (the sensitivity check): where the mean over the horizon of d yhat_j / du,
 *                    every block raised together, at the chosen commands or at u_k-1 held, is below
 *                    mpcGainFloor G (G = NARX_FULL_SCALE_GAIN, the nets' reference range over their command
 *                    range), u_k = clamp(u_k-1 + h / mpcFallbackTau (r_g(t_k+1) + z - y_k) / G) instead, and
 *                    mpcFallback is set.
 *
 * The forward net's regressor is S3 Eq. 28's (ym_k-1, ym_k-2, u_k-1, u_k-2) above, or with more lags
 * (beyond the sources): NARX_FWD_NY past outputs and NARX_FWD_NU past commands, newest first, as the
 * builder reads them from the net's input names (y_1 .. y_ny, u_1 .. u_nu; fmubuild/narx_fmu.py); the
 * formulas above then hold with the longer histories.
 *
 * u_k = clamp(u_nn + u_pid, uMin, uMax) (the nets' training range) is the output held over
 * (t_k, t_k+1]. While u_k is clamped the PID integral and the correction z are not advanced in the
 * direction that pushes it further (conditional integration: no integration into a saturated
 * command, as in the column controllers; the plant's gain is taken positive, as the PID's Kp >= 0
 * does). Before the first sample
 * y_k-1 = ym_k-1 = ym_k-2 = yStart, u_k-1 = u_k-2 = uStart and the past references are yStart.
 */
#include <math.h>

#include "model.h"
#include "nn_net.h"
#include "nn_resource.h"
#if NARX_HAS_FORWARD
#include "fwd_net.h"
#endif
#if NARX_HAS_PREDICTIVE && !NARX_HAS_FORWARD
#error "the predictive mode needs the forward net (NARX_HAS_FORWARD)"
#endif

/* X_R_HIST .. X_R_HIST + NARX_HORIZON - 1: the reference inputs of the last d samples, newest first;
 * X_ZN ..: the scheduled correction's nodes, evenly over the net's reference range
 * [NARX_REF_LO, NARX_REF_HI] */
/* The forward net's regressor: NARX_FWD_NY past outputs, then NARX_FWD_NU past commands, newest first
 * (S3 Eq. 28: 2 and 2); X_YM_OLD ..: ym_k-2 .., X_U_OLD ..: u_k-3 .. beyond the two of each every net has */
#ifndef NARX_FWD_NY
#define NARX_FWD_NY 2
#endif
#ifndef NARX_FWD_NU
#define NARX_FWD_NU 2
#endif
_Static_assert(NARX_FWD_NY >= 2 && NARX_FWD_NU >= 2, "the forward regressor has at least two lags of each signal");
#if NARX_HAS_FORWARD
_Static_assert(FWD_N_IN == NARX_FWD_NY + NARX_FWD_NU, "the forward net's inputs are NARX_FWD_NY + NARX_FWD_NU lags");
#endif
enum { X_Y_PREV = 0, X_U_PREV, X_U_PREV2, X_INT, X_E_PREV, X_U, X_U_NN, X_U_PID, X_E, X_YM, X_YM_PREV, X_D_HAT,
       X_D_SLOW, X_D_FAST, X_TAU_BIAS, X_Z, X_RG, X_VG, X_R_IN, X_GOV_AGE, X_STARTED, X_R_HIST, X_ZN = X_R_HIST + NARX_HORIZON,
       X_YM_OLD = X_ZN + NARX_CORR_NODES, X_U_OLD = X_YM_OLD + NARX_FWD_NY - 2,
       NARX_NXS = X_U_OLD + NARX_FWD_NU - 2 };
_Static_assert(NARX_NXS == MODEL_NSTATES, "state layout of narx_inverse.c and n_states of fmubuild/narx_fmu.py differ");

#define P(name) (inst->v[VR_##name])

/* the gain of a first-order filter over one sample h of a held input, time constant tau (0: none) */
static inline double first_order_gain(double h, double tau)
{
    return tau > 0.0 ? -expm1(-h / tau) : 1.0;
}

/* position of r between the correction's nodes: the weight of node *j + 1 (that of *j is 1 - it) */
static double node_weight(double r, int *j)
{
    double p = (r - NARX_REF_LO) / (NARX_REF_HI - NARX_REF_LO) * (NARX_CORR_NODES - 1);
    p = fmin(fmax(p, 0.0), NARX_CORR_NODES - 1.0);
    *j = (int)fmin(floor(p), NARX_CORR_NODES - 2.0);
    return p - *j;
}

/* the scheduled correction at the reference r: linear between the nodes */
static double scheduled_correction(const double *nodes, double r)
{
    int j;
    const double w = node_weight(r, &j);
    return (1.0 - w) * nodes[j] + w * nodes[j + 1];
}

/* conditional integration: the correction of the last sample back in nodes, its value at r returned */
static double last_correction(const double *x, int scheduled, double *nodes, double r)
{
    for (int k = 0; k < NARX_CORR_NODES; k++) nodes[k] = x[X_ZN + k];
    return scheduled ? scheduled_correction(nodes, r) : x[X_Z];
}

/* one sample of the reference governor: r_g moves from rg_prev toward r at the rate *vg (updated) */
static double governor_step(const ModelInstance *inst, double rg_prev, double *vg, double r, double v_own, double h)
{
    const double rate = P(refRateMax), acc = P(refAccelMax), gap = r - rg_prev;
    /* v_own plus the fastest rate from which the trajectory can still stop at r with deceleration acc */
    double v_to = v_own + copysign(fmin(2.0 * rate, acc > 0.0 ? sqrt(2.0 * acc * fabs(gap)) : INFINITY), gap);
    v_to = fmin(fmax(v_to, -rate), rate);
    if (acc > 0.0) v_to = fmin(fmax(v_to, *vg - acc * h), *vg + acc * h);
    double rg = rg_prev + v_to * h;
    if ((r - rg) * gap <= 0.0) { rg = r; v_to = v_own; }     /* arrived (or would pass r) */
    *vg = v_to;
    return rg;
}

#if NARX_HAS_FORWARD
/* the forward model's state, newest first: ym_k-1 .. (before this sample's observer update) and u_k-1 .. */
static void model_history(const double *x, double *yh, double *uh)
{
    yh[0] = x[X_YM];
    yh[1] = x[X_YM_PREV];
    for (int k = 2; k < NARX_FWD_NY; k++) yh[k] = x[X_YM_OLD + k - 2];
    uh[0] = x[X_U_PREV];
    uh[1] = x[X_U_PREV2];
    for (int k = 2; k < NARX_FWD_NU; k++) uh[k] = x[X_U_OLD + k - 2];
}

/* the forward net's one-step prediction from the past outputs yh and commands uh, newest first */
static double forward_net(const double *yh, const double *uh)
{
    double fin[FWD_N_IN], fout[FWD_N_OUT];
    for (int k = 0; k < NARX_FWD_NY; k++) fin[k] = yh[k];
    for (int k = 0; k < NARX_FWD_NU; k++) fin[NARX_FWD_NY + k] = uh[k];
    fwd_forward(fin, fout);
    return fout[0];
}
#endif

#if NARX_HAS_PREDICTIVE
/* a history, newest first, moved on by one sample with v the newest */
static void push_history(double *h, int n, double v)
{
    for (int k = n - 1; k > 0; k--) h[k] = h[k - 1];
    h[0] = v;
}

/* The predictive mode (beyond the sources): what the forward net predicts for `blocks` held commands
 * (u[0] over the first `block` samples, u[1] over the next `block`, ..., the last to the horizon's end),
 * from the predictor's state yh with the bias d_hat inside the recursion;
 * eps[j] = prediction - reference at t_k+j+1. */
typedef struct {
    double yh[NARX_FWD_NY];                      /* predictor's outputs at t_k, t_k-1, .. */
    double uh[NARX_FWD_NU];                      /* the commands u_k-1, u_k-2, .. */
    double d_hat, lambda;                        /* the bias in the recursion; move weight */
    int n, block, blocks;
    const double *ref;                           /* r_g(t_k+1 .. t_k+n) */
    double d_out;                                /* the output offset, added to every predicted output, not fed back */
} MpcProblem;

static double mpc_residuals(const MpcProblem *q, const double *u, double *eps)
{
    double ya[NARX_FWD_NY], ua[NARX_FWD_NU], cost = 0.0;
    for (int k = 0; k < NARX_FWD_NY; k++) ya[k] = q->yh[k];
    for (int k = 0; k < NARX_FWD_NU; k++) ua[k] = q->uh[k];
    for (int j = 0; j < q->n; j++) {
        const int b = j / q->block;
        push_history(ua, NARX_FWD_NU, u[b < q->blocks ? b : q->blocks - 1]);
        push_history(ya, NARX_FWD_NY, forward_net(ya, ua) + q->d_hat);
        eps[j] = ya[0] + q->d_out - q->ref[j];
        cost += eps[j] * eps[j];
    }
    for (int b = 0; b < q->blocks; b++) {
        const double m = u[b] - (b > 0 ? u[b - 1] : q->uh[0]);
        cost += q->lambda * m * m;
    }
    return cost;
}

/* solve the symmetric positive definite A s = g in place (Cholesky; A, g of order m); 0 if not definite */
static int spd_solve(double A[NARX_MPC_BLOCKS][NARX_MPC_BLOCKS], double *g, int m)
{
    for (int i = 0; i < m; i++) {
        for (int k = 0; k < i; k++) {
            double v = A[i][k];
            for (int l = 0; l < k; l++) v -= A[i][l] * A[k][l];
            A[i][k] = v / A[k][k];
        }
        double v = A[i][i];
        for (int l = 0; l < i; l++) v -= A[i][l] * A[i][l];
        if (!(v > 0.0)) return 0;
        A[i][i] = sqrt(v);
    }
    for (int i = 0; i < m; i++) {                /* L z = g, then L^T s = z */
        for (int l = 0; l < i; l++) g[i] -= A[i][l] * g[l];
        g[i] /= A[i][i];
    }
    for (int i = m - 1; i >= 0; i--) {
        for (int l = i + 1; l < m; l++) g[i] -= A[l][i] * g[l];
        g[i] /= A[i][i];
    }
    return 1;
}

/* min over lo <= u[b] <= hi of sum eps^2 + lambda sum_b (u[b] - u[b-1])^2 (u[-1] = u_k-1): projected
 * Gauss-Newton with forward-difference sensitivities and step halving, a fixed budget of iterations, from
 * the better of two starts (the last command held, the inverse net's command held). Returns the cost
 * (NaN: the forward net gave a non-finite value), the commands in u. */
static double mpc_solve(const MpcProblem *q, double lo, double hi, double u_guess, int iterations, double *u)
{
    double eps[NARX_MPC_MAX], e1[NARX_MPC_MAX], s[NARX_MPC_BLOCKS * NARX_MPC_MAX];
    double A[NARX_MPC_BLOCKS][NARX_MPC_BLOCKS], g[NARX_MPC_BLOCKS], trial[NARX_MPC_BLOCKS];
    const int m = q->blocks;
    const double du = 1e-4 * (hi - lo), start = fmin(fmax(q->uh[0], lo), hi), guess = fmin(fmax(u_guess, lo), hi);
    for (int b = 0; b < m; b++) { u[b] = start; trial[b] = guess; }
    double cost = mpc_residuals(q, u, eps);
    if (isfinite(guess)) {
        const double c = mpc_residuals(q, trial, e1);
        if (c < cost) { for (int b = 0; b < m; b++) u[b] = guess; cost = mpc_residuals(q, u, eps); }
    }
    if (!isfinite(cost)) return NAN;
    for (int it = 0; it < iterations; it++) {
        /* A = S^T S + lambda D^T D, g = S^T eps + lambda D^T (D u - u_prev e_1): S the sensitivities (each
         * step away from the limit the command sits at), D the moves' difference operator */
        for (int b = 0; b < m; b++) {
            for (int c = 0; c < m; c++) A[b][c] = 0.0;
            g[b] = 0.0;
        }
        for (int b = 0; b < m; b++) {
            const double step = u[b] + du <= hi ? du : -du;
            for (int c = 0; c < m; c++) trial[c] = u[c];
            trial[b] += step;
            mpc_residuals(q, trial, e1);
            for (int j = 0; j < q->n; j++) s[b * q->n + j] = (e1[j] - eps[j]) / step;
        }
        for (int b = 0; b < m; b++) {
            for (int c = 0; c <= b; c++) {
                double v = 0.0;
                for (int j = 0; j < q->n; j++) v += s[b * q->n + j] * s[c * q->n + j];
                A[b][c] = A[c][b] = v;
            }
            for (int j = 0; j < q->n; j++) g[b] += s[b * q->n + j] * eps[j];
            const double move = u[b] - (b > 0 ? u[b - 1] : q->uh[0]);
            A[b][b] += q->lambda;
            g[b] += q->lambda * move;
            if (b > 0) { A[b][b - 1] -= q->lambda; A[b - 1][b] -= q->lambda; A[b - 1][b - 1] += q->lambda;
                         g[b - 1] -= q->lambda * move; }
        }
        for (int b = 0; b < m; b++) A[b][b] += 1e-9 * (1.0 + A[b][b]);   /* a command without effect stays put */
        if (!spd_solve(A, g, m)) break;
        int improved = 0;
        for (int half = 0; half < 4 && !improved; half++) {
            const double f = ldexp(1.0, -half);
            for (int b = 0; b < m; b++) trial[b] = fmin(fmax(u[b] - f * g[b], lo), hi);
            const double c = mpc_residuals(q, trial, e1);
            if (c < cost) {
                cost = c;
                improved = 1;
                for (int b = 0; b < m; b++) u[b] = trial[b];
                for (int j = 0; j < q->n; j++) eps[j] = e1[j];
            }
        }
        if (!improved) break;
    }
    return cost;
}

/* a command at a limit that the error e pushes further into it (the plant's gain taken positive) */
static int presses_limit(double u, double lo, double hi, double e)
{
    return u >= hi ? e > 0.0 : (u <= lo && e < 0.0);
}

/* The mean over the horizon of d yhat_j / du for every block moved together by a small step from u (down
 * where a block sits within the step of the upper limit): the forward net's own answer to "more command" */
static double mpc_sensitivity(const MpcProblem *q, const double *u, double lo, double hi)
{
    double e0[NARX_MPC_MAX], e1[NARX_MPC_MAX], trial[NARX_MPC_BLOCKS], sum = 0.0;
    const double du = 1e-3 * (hi - lo);
    int down = 0;
    for (int b = 0; b < q->blocks; b++) down |= u[b] + du > hi;
    const double step = down ? -du : du;
    for (int b = 0; b < q->blocks; b++) trial[b] = u[b] + step;
    mpc_residuals(q, u, e0);
    mpc_residuals(q, trial, e1);
    for (int j = 0; j < q->n; j++) sum += e1[j] - e0[j];
    return sum / (q->n * step);
}
#endif

/* The integral correction acts on the direct inverse only: the PID and IMC structures remove the
 * offset themselves, and a default-on correction must not make their settings invalid. */
static int corrected(const ModelInstance *inst)
{
    return P(withIntegral) > 0.5 && P(withPID) < 0.5
#if NARX_HAS_FORWARD
           && P(withIMC) < 0.5
#endif
        ;
}

#if NARX_HAS_PREDICTIVE
/* an integer setting within lo..hi (NaN: lo): the values checked at initialization can come back
 * from a restored FMU state unchecked, and a buffer's bound must hold anyway */
static int bounded_int(double v, int lo, int hi)
{
    return v >= lo ? (v <= hi ? (int)v : hi) : lo;
}

static int predictive(const ModelInstance *inst)
{
    return P(predictive) > 0.5;
}
#endif

static void publish(ModelInstance *inst)
{
    const double *x = inst->xs;
    inst->v[VR_U] = x[X_U];
    inst->v[VR_U_NN] = x[X_U_NN];
    inst->v[VR_U_PID] = x[X_U_PID];
    inst->v[VR_error] = x[X_E];
    inst->v[VR_integral] = x[X_INT];
    inst->v[VR_correction] = x[X_Z];
    inst->v[VR_refGoverned] = x[X_RG];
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
    x[X_INT] = x[X_E_PREV] = x[X_U_NN] = x[X_U_PID] = x[X_E] = x[X_D_HAT] = x[X_D_SLOW] = x[X_D_FAST] = x[X_Z] = x[X_STARTED] = 0.0;
    x[X_TAU_BIAS] = inst->v[VR_tauFilter];     /* the ageing bias filter starts young */
    x[X_RG] = inst->v[VR_Y_START];
    x[X_VG] = 0.0;
    x[X_R_IN] = inst->v[VR_Y_START];
    x[X_GOV_AGE] = 1e9;                        /* samples since the governor last limited: none yet */
    for (int k = 0; k < NARX_CORR_NODES; k++) x[X_ZN + k] = 0.0;
    for (int k = 0; k < NARX_HORIZON; k++) x[X_R_HIST + k] = inst->v[VR_Y_START];
    for (int k = 0; k < NARX_FWD_NY - 2; k++) x[X_YM_OLD + k] = inst->v[VR_Y_START];
    for (int k = 0; k < NARX_FWD_NU - 2; k++) x[X_U_OLD + k] = inst->v[VR_U_START];
#if NARX_HAS_PREDICTIVE
    inst->v[VR_mpcCost] = 0.0;
    inst->v[VR_mpcFallback] = 0.0;
#endif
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
    if (corrected(inst) && !(P(tauCorrection) > 0.0)) {
        logMessage(inst, Error, "logStatusError", "withIntegral needs tauCorrection > 0 s, got %g", P(tauCorrection));
        return Error;
    }
    if (P(withGovernor) > 0.5 && !(P(refRateMax) > 0.0)) {
        logMessage(inst, Error, "logStatusError", "withGovernor needs refRateMax > 0, got %g", P(refRateMax));
        return Error;
    }
#if NARX_HAS_PREDICTIVE
    if (P(predictive) > 0.5) {
        if (P(withPID) > 0.5 || P(withIMC) > 0.5) {
            logMessage(inst, Error, "logStatusError", "predictive excludes withPID and withIMC (it is a structure of its own)");
            return Error;
        }
        if (!(P(mpcHorizon) >= 1.0 && P(mpcHorizon) <= NARX_MPC_MAX && P(mpcBlock) >= 1.0 && P(mpcBlocks) >= 1.0 && P(mpcBlocks) <= NARX_MPC_BLOCKS &&
              P(mpcIterations) >= 1.0 &&
              P(mpcMoveScale) >= 0.0 && P(tauFilter) >= 0.0 && P(mpcObserverGain) >= 0.0 && P(mpcObserverGain) <= 1.0 &&
              P(tauBiasRecursion) >= 0.0 && P(tauBiasSlow) >= 0.0 && P(biasJump) >= 0.0 &&
              P(mpcGainFloor) >= 0.0 && (P(mpcGainFloor) == 0.0 || P(mpcFallbackTau) > 0.0))) {
            logMessage(inst, Error, "logStatusError", "predictive needs 1 <= mpcHorizon <= %d, mpcBlock >= 1, 1 <= mpcBlocks <= %d, "
                       "mpcIterations >= 1, mpcMoveScale >= 0, tauFilter >= 0, 0 <= mpcObserverGain <= 1, tauBiasRecursion >= 0, "
                       "tauBiasSlow >= 0, biasJump >= 0, mpcGainFloor >= 0 and (with mpcGainFloor > 0) mpcFallbackTau > 0, "
                       "got %g, %g, %g, %g, %g, %g, %g, %g, %g, %g, %g, %g",
                       NARX_MPC_MAX, NARX_MPC_BLOCKS, P(mpcHorizon), P(mpcBlock), P(mpcBlocks), P(mpcIterations), P(mpcMoveScale),
                       P(tauFilter), P(mpcObserverGain), P(tauBiasRecursion), P(tauBiasSlow), P(biasJump), P(mpcGainFloor),
                       P(mpcFallbackTau));
            return Error;
        }
    }
#endif
    Status s = OK;
    if (P(withIntegral) > 0.5 && !corrected(inst)) {
        logMessage(inst, Warning, "logStatusWarning", "withIntegral is set but %s removes the offset itself: the "
                   "integral correction is off", P(withPID) > 0.5 ? "withPID" : "withIMC");
        s = Warning;
    }
#if NARX_HAS_FORWARD
    if (P(withIMC) > 0.5 && P(withPID) > 0.5) {
        logMessage(inst, Error, "logStatusError", "withIMC and withPID exclude each other (S2 Figs. 15-16 have the "
                   "inverse + PID and the IMC structure, not both)");
        return Error;
    }
#endif
    model_reset(inst);
    inst->xs[X_U] = inst->xs[X_U_PREV] = inst->xs[X_U_PREV2] = fmin(fmax(inst->v[VR_U_START], lo), hi);
    for (int k = 0; k < NARX_FWD_NU - 2; k++) inst->xs[X_U_OLD + k] = inst->xs[X_U];
    publish(inst);
    return s;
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
    const double y = inst->v[VR_Y], r_in = inst->v[VR_REF];
    double r = r_in;
    /* the reference governor: what the net is asked for is a trajectory the drive can follow */
    const double rg_prev = x[X_STARTED] > 0.5 ? x[X_RG] : y;
    double gov_age = x[X_GOV_AGE] + 1.0;
    double vg = x[X_STARTED] > 0.5 ? x[X_VG] : 0.0;
    /* a reference that moves slower than the rate limit is followed at its own rate (the sine,
     * the ramps); a faster move is a jump, approached from rest at r */
    const double v_ref = x[X_STARTED] > 0.5 ? (r - x[X_R_IN]) / h : 0.0;
    const double v_own = fabs(v_ref) <= P(refRateMax) ? v_ref : 0.0;
    if (P(withGovernor) > 0.5) {
        /* refLeadHorizons: a drive held back (a load at the start) is waited for, not left behind by the
         * trajectory: beyond the lead it has by construction (refRateMax d T_s), r_g stands still */
        const double lead = P(refLeadHorizons) * P(refRateMax) * NARX_HORIZON * h, behind = rg_prev - y;
        double rg;
        if (lead > 0.0 && fabs(behind) > lead && behind * (r - rg_prev) > 0.0) {
            rg = rg_prev;
            vg = 0.0;
        } else {
            rg = governor_step(inst, rg_prev, &vg, r, v_own, h);
        }
        if (rg != r) gov_age = 0.0;
        r = rg;
    }
    /* integrators hold during a governed transient and the 2 d samples after it */
    const int governed = gov_age <= 2.0 * NARX_HORIZON;
    double in[NN_N_IN] = {r, y, x[X_Y_PREV], x[X_U_PREV]};
    double out[NN_N_OUT], u, e = r - y, upid = 0.0, integral = x[X_INT];
    double ym = x[X_YM], d_hat = x[X_D_HAT], d_slow = x[X_D_SLOW], d_fast = x[X_D_FAST], tau_bias = x[X_TAU_BIAS];
    int bias_young = 0;            /* the ageing bias filter short of tauBiasSlow: a disturbance being taken up */

#if NARX_HAS_FORWARD
    double yh[NARX_FWD_NY], uh[NARX_FWD_NU];
    model_history(x, yh, uh);
    if (P(withIMC) > 0.5) {
        ym = forward_net(yh, uh);
        if (!isfinite(ym)) return net_failed(inst, "forward", ym, r, y);
        /* first-order filter of the model-plant difference, exact for a sample-and-hold input */
        d_hat += first_order_gain(h, P(tauFilter)) * ((y - ym) - d_hat);
        in[0] = r - d_hat;
        in[1] = ym;
        in[2] = x[X_YM];
    }
#endif
#if NARX_HAS_PREDICTIVE
    if (predictive(inst)) {
        /* the predictor's observer: the forward net plus the bias d_hat, its state corrected toward the
         * measurement by mpcObserverGain, the bias integrating what is left (time constant tauFilter) */
        const double p = forward_net(yh, uh);
        if (!isfinite(p)) return net_failed(inst, "forward", p, r, y);
        const double innovation = y - (p + d_hat);
        ym = p + d_hat + P(mpcObserverGain) * innovation;
        /* the bias: a low-pass of the net's one-step error y_k - p (the innovation is that less d_hat); the
         * ageing filter (tauBiasSlow > tauFilter) restarts from d_fast, the same error's fast filter, when the
         * two part: a load is taken up fast, the noise of a steady state averaged over tauBiasSlow */
        d_fast += first_order_gain(h, P(tauFilter)) * ((y - p) - d_fast);
        if (P(tauBiasSlow) > P(tauFilter)) {
            d_hat += first_order_gain(h, tau_bias) * innovation;
            bias_young = tau_bias < P(tauBiasSlow);
            if (fabs(d_fast - d_hat) > P(biasJump)) {
                d_hat = d_fast;                          /* the restart: young again from the next sample */
                tau_bias = P(tauFilter);
                bias_young = 1;
            } else {
                tau_bias = fmin(tau_bias + h, P(tauBiasSlow));
            }
        } else {
            d_hat += first_order_gain(h, P(tauFilter)) * innovation;
        }
        /* the bias split: the slow part of d_hat for the recursion (tauBiasRecursion 0: all of it) */
        d_slow = P(tauBiasRecursion) > 0.0 ? d_slow + first_order_gain(h, P(tauBiasRecursion)) * (d_hat - d_slow) : d_hat;
    }
#endif
    const double lo = inst->v[VR_U_MIN], hi = inst->v[VR_U_MAX];
    const int with_correction = corrected(inst);
    const double e_now = x[X_R_HIST + NARX_HORIZON - 1] - y;      /* r(t_k) - y_k */
    double z = x[X_Z], nodes[NARX_CORR_NODES];
    const int scheduled = P(scheduledCorrection) > 0.5;
    for (int k = 0; k < NARX_CORR_NODES; k++) nodes[k] = x[X_ZN + k];
    if (with_correction) {
        const double zmax = P(correctionMax), dz = h / P(tauCorrection) * e_now;
        /* an error beyond the correction's range is a transient the inverse is still handling,
         * not a static error: the correction integrates inside that range only */
        const double window = P(correctionWindow) > 0.0 ? P(correctionWindow) : zmax;
        /* nor while the ageing bias filter is young: a disturbance it is still taking up is a transient too */
        const int integrate = !governed && !bias_young && fabs(e_now) <= window;
        if (scheduled) {
            /* the increment goes to the two nodes around r(t_k), the speed the error belongs to,
             * weighted so that the correction there moves by exactly dz */
            int j;
            const double v1 = node_weight(x[X_R_HIST + NARX_HORIZON - 1], &j), v0 = 1.0 - v1;
            const double norm = v0 * v0 + v1 * v1;
            if (integrate) {
                nodes[j] = fmin(fmax(nodes[j] + v0 / norm * dz, -zmax), zmax);
                nodes[j + 1] = fmin(fmax(nodes[j + 1] + v1 / norm * dz, -zmax), zmax);
            }
            z = scheduled_correction(nodes, r);
        } else if (integrate) {
            z = fmin(fmax(z + dz, -zmax), zmax);
        }
        in[0] += z;
    }
    nn_forward(in, out);
    if (!isfinite(out[0])) return net_failed(inst, "inverse", out[0], r, y);
#if NARX_HAS_PREDICTIVE
    const int mpc = predictive(inst);
#else
    const int mpc = 0;
#endif
    /* (the predictive mode applies the rule to its own command below) */
    if (!mpc && with_correction && (out[0] > hi ? e_now > 0.0 : (out[0] < lo && e_now < 0.0)) &&
        (scheduled ? z != scheduled_correction(x + X_ZN, r) : z != x[X_Z])) {
        /* conditional integration: no correction into a saturated command; u with the last z */
        z = last_correction(x, scheduled, nodes, r);
        in[0] = r + z;
        nn_forward(in, out);
        if (!isfinite(out[0])) return net_failed(inst, "inverse", out[0], r, y);
    }
    if (P(withPID) > 0.5) {
        if (!governed) integral += e * h;
        upid = P(Kp) * (e + integral / P(Ti) + P(Td) * (e - x[X_E_PREV]) / h);
    }
    u = fmin(fmax(out[0] + upid, lo), hi);
#if NARX_HAS_PREDICTIVE
    if (predictive(inst)) {
        /* the governed reference over the horizon: r_g(t_k+1 .. t_k+d) is known (the history and r),
         * beyond it the governor goes on with the reference input extrapolated at its own rate */
        const int n = bounded_int(P(mpcHorizon), 1, NARX_MPC_MAX);
        double ref[NARX_MPC_MAX], rg = r, vg_e = vg, r_e = r_in;
        for (int j = 1; j <= n; j++) {
            if (j < NARX_HORIZON) {
                ref[j - 1] = x[X_R_HIST + NARX_HORIZON - 1 - j];
            } else if (j == NARX_HORIZON) {
                ref[j - 1] = r;
            } else {
                r_e += v_own * h;
                rg = P(withGovernor) > 0.5 ? governor_step(inst, rg, &vg_e, r_e, v_own, h) : r_e;
                ref[j - 1] = rg;
            }
        }
        /* withIntegral: the correction z shifts the whole trajectory (d_hat removes the model's static
         * error; z what the command limits leave of it: noise clipped at a limit has a biased mean) */
        const double z_used = with_correction ? z : 0.0;
        for (int j = 0; j < n; j++) ref[j] += z_used;
        const double scale = P(mpcMoveScale), lambda = scale > 0.0 ? 1.0 / (scale * scale) : 0.0;
        const int split = P(tauBiasRecursion) > 0.0;
        MpcProblem q = {.d_hat = split ? d_slow : d_hat, .lambda = lambda, .n = n,
                        .block = bounded_int(P(mpcBlock), 1, NARX_MPC_MAX),
                        .blocks = bounded_int(P(mpcBlocks), 1, NARX_MPC_BLOCKS), .ref = ref,
                        .d_out = split ? d_hat - d_slow : 0.0};
        for (int k = 0; k < NARX_FWD_NY; k++) q.yh[k] = yh[k];          /* ym_k-1 .. */
        push_history(q.yh, NARX_FWD_NY, ym);                            /* ym_k, ym_k-1, .. */
        for (int k = 0; k < NARX_FWD_NU; k++) q.uh[k] = uh[k];          /* u_k-1, u_k-2, .. */
        const int iterations = bounded_int(P(mpcIterations), 1, 50);
        double moves[NARX_MPC_BLOCKS];
        double cost = mpc_solve(&q, lo, hi, out[0], iterations, moves);
        if (!isfinite(cost)) return net_failed(inst, "forward", cost, r, y);
        if (with_correction && presses_limit(moves[0], lo, hi, e_now) &&
            (scheduled ? z != scheduled_correction(x + X_ZN, r) : z != x[X_Z])) {
            /* conditional integration: no correction into a saturated command; the commands with the last z */
            z = last_correction(x, scheduled, nodes, r);
            for (int j = 0; j < n; j++) ref[j] += z - z_used;
            cost = mpc_solve(&q, lo, hi, out[0], iterations, moves);
            if (!isfinite(cost)) return net_failed(inst, "forward", cost, r, y);
        }
        u = moves[0];
        /* the sensitivity check (beyond the sources): the drive's speed rises with its command. Where the
         * forward net says otherwise over the horizon, at the chosen commands or at the last one held, it is
         * off its data (a loaded state the no-load identification never saw: held-out seed 1117, -10 ... -33
         * rpm/V under the rated load against ~+100 elsewhere) and its optimum is not used: the command moves
         * by an integral step on the full-scale gain (the nets' reference range over their command range)
         * instead. Checked at the optimum alone, the controller alternated between the two commands. */
        int fallback = 0;
        if (P(mpcGainFloor) > 0.0) {
            double held[NARX_MPC_BLOCKS];
            for (int b = 0; b < q.blocks; b++) held[b] = fmin(fmax(x[X_U_PREV], lo), hi);
            const double sens = fmin(mpc_sensitivity(&q, moves, lo, hi), mpc_sensitivity(&q, held, lo, hi));
            if (!isfinite(sens)) return net_failed(inst, "forward", sens, r, y);
            if (sens < P(mpcGainFloor) * NARX_FULL_SCALE_GAIN) {
                fallback = 1;
                u = fmin(fmax(x[X_U_PREV] + h / P(mpcFallbackTau) * (ref[0] - y) / NARX_FULL_SCALE_GAIN, lo), hi);
                /* conditional integration, as above: no correction into the saturated command */
                if (with_correction && presses_limit(u, lo, hi, e_now)) z = last_correction(x, scheduled, nodes, r);
            }
        }
        /* the limit hold (beyond the sources): a command at its limit stays there while the error still pushes
         * into it by more than mpcLimitHold; no correction into it then (conditional integration, as above) */
        const double hold = P(mpcLimitHold);
        if (hold > 0.0 && ((x[X_U_PREV] >= hi && e_now > hold) || (x[X_U_PREV] <= lo && e_now < -hold))) {
            u = x[X_U_PREV];
            if (with_correction) z = last_correction(x, scheduled, nodes, r);
        }
        inst->v[VR_mpcCost] = cost;
        inst->v[VR_mpcFallback] = fallback;
    }
#endif
    /* conditional integration: at a limit, the integral keeps only changes back into range */
    if (P(withPID) > 0.5 && u != out[0] + upid && (u - (out[0] + upid)) * e < 0.0) integral = x[X_INT];
    x[X_INT] = integral;
    x[X_RG] = r;
    x[X_VG] = vg;
    x[X_R_IN] = r_in;
    x[X_GOV_AGE] = fmin(gov_age, 1e9);
    x[X_STARTED] = 1.0;
    x[X_Z] = z;
    for (int k = 0; k < NARX_CORR_NODES; k++) x[X_ZN + k] = nodes[k];
    for (int k = NARX_HORIZON - 1; k > 0; k--) x[X_R_HIST + k] = x[X_R_HIST + k - 1];
    x[X_R_HIST] = r;
    x[X_U_NN] = out[0];
    x[X_U_PID] = upid;
    x[X_E] = x[X_E_PREV] = e;
    for (int k = NARX_FWD_NU - 3; k >= 0; k--) x[X_U_OLD + k] = k > 0 ? x[X_U_OLD + k - 1] : x[X_U_PREV2];
    x[X_U_PREV2] = x[X_U_PREV];
    x[X_U] = x[X_U_PREV] = u;
    x[X_Y_PREV] = y;
    for (int k = NARX_FWD_NY - 3; k >= 0; k--) x[X_YM_OLD + k] = k > 0 ? x[X_YM_OLD + k - 1] : x[X_YM_PREV];
    x[X_YM_PREV] = x[X_YM];
    x[X_YM] = ym;
    x[X_D_HAT] = d_hat;
    x[X_D_SLOW] = d_slow;
    x[X_D_FAST] = d_fast;
    x[X_TAU_BIAS] = tau_bias;
    publish(inst);
    return OK;
}
