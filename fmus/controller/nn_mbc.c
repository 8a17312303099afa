/* NN_MBC: constrained neural-net model-based control of a distillation column (S1 §8.4.2, Fig. 8.1,
 * Eq. 8.1); model file over the shared FMI glue, interface generated from
 * python/neurocosim/fmubuild/controller_fmus.py, the forward net's C generated from the ONNX file
 * that travels in resources/forward.onnx (checked by SHA-256 at instantiation).
 *
 * The forward net (experiments/columns/forward_nets.py): (F, z, L/F, V/F) -> (lx_D, lx_B),
 * lx = ln(x/(1-x)) (log-odds: the high-purity x_B ~ 1e-3 and x_D ~ 0.999 alike).
 *
 * Every controller interval dt (= the communication step, in h), from the measured xD, xB, F, z:
 *   model prediction p (log-odds): NN(F, z, L, V) of the moves applied, through a first-order lag of
 *       time constant tauModelD / tauModelB (the steady-state net made a first-order dynamic model),
 *       bias d = lx_measured - p: the mismatch the net does not know (S1 Fig. 8.1's feedback of
 *       measured minus predicted). With a perfect net and lag the law below is exactly GMC.
 *   reference law (S1 Eqs. 5.14/5.15, as GMC_NN): ref += dt/(tauR + dt) (sp - ref);
 *       lawSpace 0: I += (ref - x) dt;  y_SS = x + K1 (ref - x) + K2 I   (mf, the source's form);
 *       lawSpace 1 (default): the same law on the log-odds lx, lref (near a composition the same law
 *       to first order, scaled by 1/(x(1-x)); far from it the targets stay inside (0, 1): in mf a
 *       high-purity x_B error of a few 1e-3 drives y_SS below 0)
 *   Eq. 8.1 over (L, V), bounded: minimise
 *       eta (lt_D - NN_D(u) - d_D)^2 + (1 - eta) (lt_B - NN_B(u) - d_B)^2 + moveWeight |du / span|^2,
 *       lt = logit(y_SS), box = MV range, rate limit and the net's training range of L/F, V/F
 *       (widened by netMargin), by projected Levenberg-Marquardt with a forward-difference
 *       Jacobian of the net, at most maxIterations iterations (step time bounded). Unreachable
 *       targets give the constrained least-squares optimum.
 *   anti-windup (conditional integration, as GMC_NN): the xD (xB) integral is not advanced while
 *       its step pushes an MV further into an active bound (through the net's inverse gain at the
 *       solution), pushes y_SS beyond XEPS from 0 or 1 (the targets are clamped there), or grows a
 *       part of the target the solve cannot meet.
 *   input multiplicity: the sign of det(dNN/d(L, V)) at the solution against the sign at the
 *       centre of the training range; a flip is reported (inputMultiplicity, logged).
 *   manual (auto false): L, V = L_manual, V_manual; the model lag runs; switch-on: reference :=
 *       measured, integrals := 0 (bumpless when the model lag has settled).
 * Measurements outside (0, 1) are logged (ctrl_common.h) and clipped to (XEPS, 1 - XEPS) before the
 * log-odds, the impurity (xB, 1 - xD) of the law's and the bias's further to >= impurityFloor times the
 * reference's (meas_logit); a feed rate <= 0 holds the moves (logged); setpoints outside (0, 1) are clipped (logged).
 */
#include <math.h>

#include "model.h"
#include "ctrl_common.h"
#include "nn_net.h"
#define NN_REBUILD_HINT "neurocosim build --only NN_MBC_<Column> after neurocosim train --forward"
#include "nn_resource.h"

enum { X_INT_D = CTRL_NXS, X_INT_B, X_PRED_D, X_PRED_B, X_SS_D, X_SS_B, X_RES, X_ITER, X_MULT,
       X_DET, X_WARNED, X_Y_D, X_Y_B, MBC_NXS };
_Static_assert(MBC_NXS == MODEL_NSTATES, "state layout of nn_mbc.c and n_states of fmubuild/controller_fmus.py differ");

#define P(name) (inst->v[VR_##name])
#define XEPS 1e-7                 /* compositions kept inside (XEPS, 1 - XEPS) for the log-odds */
#define LX_MAX 16.11809549        /* logit(1 - XEPS) */
#define WARN_SP 1.0               /* X_WARNED bits: setpoint clipped, feed <= 0, multiplicity */
#define WARN_F 2.0
#define WARN_MULT 4.0

static double logit(double x)
{
    x = ctrl_clamp(x, XEPS, 1.0 - XEPS);
    return log(x / (1.0 - x));
}

/* the log-odds of a measurement x with its impurity (x, or 1 - x above 1/2 of the reference) floored at
 * impurityFloor times the reference's: at high purity the analyser noise (1e-4 mf, S1) is of the size of
 * the impurity itself and measurements reach 0; unfloored, the log-odds of such a sample is ~ -16
 * against the reference's -7 and the law's K1 and the bias turn one noisy sample into a target
 * across the whole range (docs/nn-mbc.md: the high-purity limit cycle) */
static double meas_logit(double x, double ref, double frac)
{
    const double r = ctrl_clamp(ref, XEPS, 1.0 - XEPS);
    const double lo = fmax(XEPS, frac * (r < 0.5 ? r : 0.0)), hi = 1.0 - fmax(XEPS, frac * (r < 0.5 ? 0.0 : 1.0 - r));
    return logit(ctrl_clamp(x, lo, hi));
}

static double inv_logit(double l)
{
    return l >= 0.0 ? 1.0 / (1.0 + exp(-l)) : exp(l) / (1.0 + exp(l));
}

/* the net's log-odds at feed F, z and moves L, V */
static void net(double F, double z, double L, double V, double out[2])
{
    const double in[4] = {F, z, L / F, V / F};
    nn_forward(in, out);
}

/* dNN/d(L, V) (log-odds per lbmol/h) by forward differences of 1e-6 of the MV spans */
static void net_jacobian(double F, double z, const double u[2], const double y[2], const double span[2],
                         double J[2][2])
{
    int j;
    for (j = 0; j < 2; j++) {
        double up[2] = {u[0], u[1]}, yp[2], e = 1e-6 * span[j];
        up[j] += e;
        net(F, z, up[0], up[1], yp);
        J[0][j] = (yp[0] - y[0]) / e;
        J[1][j] = (yp[1] - y[1]) / e;
    }
}

typedef struct {
    double F, z, t[2], w[2], mw, u0[2], lo[2], hi[2], span[2];
} Problem;

static double cost(const Problem *p, const double u[2], double y[2])
{
    double c = 0.0;
    int k;
    net(p->F, p->z, u[0], u[1], y);
    for (k = 0; k < 2; k++) {
        const double r = p->t[k] - y[k], m = (u[k] - p->u0[k]) / p->span[k];
        c += p->w[k] * r * r + p->mw * m * m;
    }
    return c;
}

/* Projected Levenberg-Marquardt on the box; u in/out (start inside the box); gives the gradient
 * of the cost at the solution (per lbmol/h) and the iterations used. */
static void solve(const Problem *p, double u[2], int max_it, double grad[2], int *iters)
{
    double y[2], c = cost(p, u, y), lambda = 1e-3;
    int it, done = 0;
    for (it = 0; it < max_it && !done; it++) {
        double J[2][2], H[2][2], g[2], d[2] = {0.0, 0.0}, trial[2], yt[2], ct;
        int free_[2], j, k;
        net_jacobian(p->F, p->z, u, y, p->span, J);
        for (j = 0; j < 2; j++) {           /* in variables scaled by the spans */
            g[j] = 0.0;
            for (k = 0; k < 2; k++) g[j] -= p->w[k] * (p->t[k] - y[k]) * J[k][j] * p->span[j];
            g[j] += p->mw * (u[j] - p->u0[j]) / p->span[j];
            for (k = 0; k < 2; k++)
                H[j][k] = p->w[0] * J[0][j] * J[0][k] * p->span[j] * p->span[k]
                        + p->w[1] * J[1][j] * J[1][k] * p->span[j] * p->span[k] + (j == k ? p->mw : 0.0);
            /* a variable at its bound with the descent pointing out stays fixed */
            free_[j] = !((u[j] <= p->lo[j] && g[j] > 0.0) || (u[j] >= p->hi[j] && g[j] < 0.0));
        }
        if (!free_[0] && !free_[1]) break;
        for (;;) {
            const double a = H[0][0] * (1.0 + lambda) + 1e-12, b = H[0][1], dd = H[1][1] * (1.0 + lambda) + 1e-12;
            if (free_[0] && free_[1]) {
                const double det = a * dd - b * b;
                d[0] = -(dd * g[0] - b * g[1]) / det;
                d[1] = -(a * g[1] - b * g[0]) / det;
            } else if (free_[0]) {
                d[0] = -g[0] / a; d[1] = 0.0;
            } else {
                d[0] = 0.0; d[1] = -g[1] / dd;
            }
            for (j = 0; j < 2; j++) trial[j] = ctrl_clamp(u[j] + d[j] * p->span[j], p->lo[j], p->hi[j]);
            ct = cost(p, trial, yt);
            if (ct < c) {
                const double moved = fabs(trial[0] - u[0]) / p->span[0] + fabs(trial[1] - u[1]) / p->span[1];
                u[0] = trial[0]; u[1] = trial[1];
                y[0] = yt[0]; y[1] = yt[1];
                c = ct;
                lambda = fmax(lambda / 10.0, 1e-12);
                if (moved < 1e-12) done = 1;
                break;
            }
            lambda *= 10.0;
            if (lambda > 1e10) { done = 1; break; }         /* no descent left: a (local) optimum */
        }
    }
    *iters = it;
    {   /* the gradient at the final point (for the bound sides) */
        double J[2][2];
        int j, k;
        net(p->F, p->z, u[0], u[1], y);
        net_jacobian(p->F, p->z, u, y, p->span, J);
        for (j = 0; j < 2; j++) {
            grad[j] = 0.0;
            for (k = 0; k < 2; k++) grad[j] -= p->w[k] * (p->t[k] - y[k]) * J[k][j];
            grad[j] += p->mw * (u[j] - p->u0[j]) / (p->span[j] * p->span[j]);
        }
    }
}

/* feedforwardMoves: the move penalty of Eq. 8.1 measures the moves from the previous ones shifted by
 * what the measured feed change alone asks for: the moves that give, at this feed, the net's log-odds of
 * the previous moves at the previous feed (y_prev; the same bounded solve, unpenalised). Unshifted, the
 * penalty damps the feedforward with the feedback's chatter (docs/nn-mbc.md: after a 25 % z step the
 * high-purity V took an hour to its new level). */
static void feedforward_reference(Problem *p, const double y_prev[2], int max_it)
{
    Problem q = *p;
    double grad[2];
    int iters;
    q.t[0] = y_prev[0];
    q.t[1] = y_prev[1];
    q.mw = 0.0;
    p->u0[0] = ctrl_clamp(p->u0[0], p->lo[0], p->hi[0]);
    p->u0[1] = ctrl_clamp(p->u0[1], p->lo[1], p->hi[1]);
    solve(&q, p->u0, max_it, grad, &iters);
}

static void publish(ModelInstance *inst)
{
    const double *x = inst->xs;
    CTRL_PUBLISH_GMC_LAW(inst, x);
    inst->v[VR_xD_pred] = inv_logit(x[X_PRED_D]);
    inst->v[VR_xB_pred] = inv_logit(x[X_PRED_B]);
    inst->v[VR_solveResidual] = x[X_RES];
    inst->v[VR_solveIterations] = x[X_ITER];
    inst->v[VR_detJ] = x[X_DET];
    inst->v[VR_inputMultiplicity] = x[X_MULT] != 0.0;
    inst->v[VR_L_atBound] = x[X_SAT_L] != 0.0;
    inst->v[VR_V_atBound] = x[X_SAT_V] != 0.0;
    inst->outputsDirty = false;
}

static int warned(ModelInstance *inst, double bit)
{
    const int w = (int)inst->xs[X_WARNED], b = (int)bit;
    if (w & b) return 1;
    inst->xs[X_WARNED] = (double)(w | b);
    return 0;
}

/* the model lag toward the net's log-odds at the moves applied over the last interval (y: the net's
 * log-odds there, at the feed of this interval) */
static void advance_prediction(ModelInstance *inst, double F, double z, double dt, double y[2])
{
    double *x = inst->xs;
    net(F, z, x[X_L], x[X_V], y);
    x[X_PRED_D] = ctrl_lead_lag(x[X_PRED_D], y[0], y[0], 0.0, P(tauModelD), dt);
    x[X_PRED_B] = ctrl_lead_lag(x[X_PRED_B], y[1], y[1], 0.0, P(tauModelB), dt);
}

Status model_instantiate(ModelInstance *inst)
{
    return nn_check_resource(inst);
}

void model_reset(ModelInstance *inst)
{
    double *x = inst->xs;
    x[X_L] = P(L_manual);
    x[X_V] = P(V_manual);
    x[X_SS_D] = P(xD);
    x[X_SS_B] = P(xB);
    x[X_PRED_D] = x[X_Y_D] = logit(P(xD));
    x[X_PRED_B] = x[X_Y_B] = logit(P(xB));
    publish(inst);
}

Status model_check_value(ModelInstance *inst, unsigned vr, double *value)
{
    return check_declared_value(inst, vr, value);
}

void model_update_outputs(ModelInstance *inst)
{
    if (inst->state == InitializationMode) {
        inst->xs[X_L] = P(L_manual);
        inst->xs[X_V] = P(V_manual);
    }
    publish(inst);
}

Status model_exit_initialization(ModelInstance *inst)
{
    double *x = inst->xs, y[2];
    if (ctrl_check_ranges(inst, P(Lmin), P(Lmax), P(Vmin), P(Vmax)) != OK) return Error;
    if (!(P(eta) > 0.0 && P(eta) < 1.0)) {
        logMessage(inst, Error, "logStatusError", "eta = %g: the weight of Eq. 8.1 must lie in (0, 1)", P(eta));
        return Error;
    }
    ctrl_filter_feed(inst, P(F), P(z), P(tauFFlead), P(tauFFlag), 0.0, 1);
    x[X_L] = P(L_manual);
    x[X_V] = P(V_manual);
    /* the model starts at the measurements if the feed makes sense, else at its own prediction */
    if (x[X_FF_F] > 0.0) {
        net(x[X_FF_F], x[X_FF_Z], x[X_L], x[X_V], y);
        x[X_PRED_D] = x[X_Y_D] = y[0];
        x[X_PRED_B] = x[X_Y_B] = y[1];
    }
    x[X_SS_D] = x[X_REF_D] = x[X_OP_D] = P(xD);
    x[X_SS_B] = x[X_REF_B] = x[X_OP_B] = P(xB);
    x[X_WARNED] = 0.0;
    publish(inst);
    return OK;
}

/* the sign of det dNN/d(L, V) at the centre of the training range (the nominal gain directions) */
static double nominal_det(void)
{
    const double F = 0.5 * (MBC_F_LO + MBC_F_HI), z = 0.5 * (MBC_Z_LO + MBC_Z_HI);
    const double u[2] = {F * 0.5 * (MBC_LF_LO + MBC_LF_HI), F * 0.5 * (MBC_VF_LO + MBC_VF_HI)};
    const double span[2] = {F * (MBC_LF_HI - MBC_LF_LO), F * (MBC_VF_HI - MBC_VF_LO)};
    double y[2], J[2][2];
    net(F, z, u[0], u[1], y);
    net_jacobian(F, z, u, y, span, J);
    return J[0][0] * J[1][1] - J[0][1] * J[1][0];
}

Status model_do_step(ModelInstance *inst, double h)
{
    double *x = inst->xs;
    const double dt = h / 3600.0;
    const double xD = P(xD), xB = P(xB);
    Status s = ctrl_check_measurements(inst, xD, xB, P(F), P(z));
    const int log_odds = P(lawSpace) > 0.5;
    double F, z, e[2], ss[2], lss[2], lmeas[2], y_moves[2], L_prev, V_prev, spD = P(xD_sp), spB = P(xB_sp);
    int k, clamped[2];

    ctrl_filter_feed(inst, P(F), P(z), P(tauFFlead), P(tauFFlag), dt, 0);
    F = x[X_FF_F];
    z = x[X_FF_Z];
    if (!(F > 0.0)) {                    /* the net's L/F, V/F are meaningless: hold the moves */
        if (!warned(inst, WARN_F)) {
            logMessage(inst, Warning, "logStatusWarning", "t = %g s: feed rate %g <= 0: moves held at L = %g, "
                       "V = %g lbmol/h", inst->time, F, x[X_L], x[X_V]);
            s = Warning;
        }
        publish(inst);
        return s;
    }
    advance_prediction(inst, F, z, dt, y_moves);
    L_prev = x[X_L];
    V_prev = x[X_V];
    if (ctrl_manual(inst, P(auto) > 0.5, P(L_manual), P(V_manual), xD, xB)) {
        /* the net at this feed and the moves now applied, as automatic keeps it: a manual move just
         * before the switch-on is not taken for a feed change */
        if (x[X_L] != L_prev || x[X_V] != V_prev) net(F, z, x[X_L], x[X_V], y_moves);
        x[X_SS_D] = xD;
        x[X_SS_B] = xB;
        x[X_Y_D] = y_moves[0];
        x[X_Y_B] = y_moves[1];
        publish(inst);
        return s;
    }
    if (!(spD > 0.0 && spD < 1.0 && spB > 0.0 && spB < 1.0)) {
        if (!warned(inst, WARN_SP)) {
            logMessage(inst, Warning, "logStatusWarning", "t = %g s: setpoints xD_sp = %g, xB_sp = %g outside (0, 1) "
                       "clipped to [%g, %g]", inst->time, spD, spB, XEPS, 1.0 - XEPS);
            s = Warning;
        }
        spD = ctrl_clamp(spD, XEPS, 1.0 - XEPS);
        spB = ctrl_clamp(spB, XEPS, 1.0 - XEPS);
    }
    ctrl_setpoints(inst, spD, spB);
    if (x[X_AUTO] < 0.5)                                /* switch-on: bumpless */
        x[X_INT_D] = x[X_INT_B] = 0.0;
    ctrl_advance_references(inst, xD, xB, P(tauRD), P(tauRB), dt);
    /* the measured log-odds (impurity floored, meas_logit) of the law and the bias */
    lmeas[0] = meas_logit(xD, x[X_REF_D], P(impurityFloor));
    lmeas[1] = meas_logit(xB, x[X_REF_B], P(impurityFloor));
    if (log_odds) {                                    /* the law on lx = ln(x/(1-x)) */
        lss[0] = lmeas[0];
        lss[1] = lmeas[1];
        e[0] = logit(x[X_REF_D]) - lss[0];
        e[1] = logit(x[X_REF_B]) - lss[1];
    } else {
        e[0] = x[X_REF_D] - xD;
        e[1] = x[X_REF_B] - xB;
    }
    x[X_INT_D] += e[0] * dt;
    x[X_INT_B] += e[1] * dt;
    if (log_odds) {
        lss[0] += P(K1D) * e[0] + P(K2D) * x[X_INT_D];
        lss[1] += P(K1B) * e[1] + P(K2B) * x[X_INT_B];
        ss[0] = inv_logit(lss[0]);
        ss[1] = inv_logit(lss[1]);
    } else {
        ss[0] = xD + P(K1D) * e[0] + P(K2D) * x[X_INT_D];
        ss[1] = xB + P(K1B) * e[1] + P(K2B) * x[X_INT_B];
        lss[0] = logit(ss[0]);
        lss[1] = logit(ss[1]);
    }
    /* the targets no further than XEPS from 0 and 1 (beyond, the log-odds say nothing more; also
     * keeps huge steps finite); where clamped, integrating further outward is held below */
    for (k = 0; k < 2; k++) {
        if (log_odds) {
            clamped[k] = lss[k] > LX_MAX ? 1 : (lss[k] < -LX_MAX ? -1 : 0);
            lss[k] = ctrl_clamp(lss[k], -LX_MAX, LX_MAX);
            ss[k] = inv_logit(lss[k]);
        } else {                                       /* lss = logit(ss) is clamped already */
            clamped[k] = ss[k] > 1.0 - XEPS ? 1 : (ss[k] < XEPS ? -1 : 0);
        }
    }
    x[X_SS_D] = ss[0];
    x[X_SS_B] = ss[1];
    {
        const double m = P(netMargin);
        const double lfw = MBC_LF_HI - MBC_LF_LO, vfw = MBC_VF_HI - MBC_VF_LO;
        const double push[2] = {P(K2D) * e[0], P(K2B) * e[1]};
        Problem p;
        double u[2], grad[2], y[2], J[2][2], det, res2 = 0.0, Ginv[2][2];
        int iters, j, side[2], hold[2] = {0, 0};
        p.F = F;
        p.z = z;
        p.w[0] = P(eta);
        p.w[1] = 1.0 - P(eta);
        p.mw = P(moveWeight);
        p.u0[0] = x[X_L];
        p.u0[1] = x[X_V];
        /* the scale of the unknowns: the MV range, or the net's range at this feed where narrower
         * (wide or unbounded limits) */
        p.span[0] = fmin(P(Lmax) - P(Lmin), F * lfw);
        p.span[1] = fmin(P(Vmax) - P(Vmin), F * vfw);
        if (!(p.span[0] > 0.0)) p.span[0] = F * lfw;
        if (!(p.span[1] > 0.0)) p.span[1] = F * vfw;
        p.lo[0] = fmax(fmax(P(Lmin), x[X_L] - P(dLmax)), F * (MBC_LF_LO - m * lfw));
        p.hi[0] = fmin(fmin(P(Lmax), x[X_L] + P(dLmax)), F * (MBC_LF_HI + m * lfw));
        p.lo[1] = fmax(fmax(P(Vmin), x[X_V] - P(dVmax)), F * (MBC_VF_LO - m * vfw));
        p.hi[1] = fmin(fmin(P(Vmax), x[X_V] + P(dVmax)), F * (MBC_VF_HI + m * vfw));
        for (j = 0; j < 2; j++)      /* the net's range conflicts with the MV limits: the MV limits rule */
            if (p.lo[j] > p.hi[j]) {
                const double prev = j == 0 ? x[X_L] : x[X_V], dmax = j == 0 ? P(dLmax) : P(dVmax);
                p.lo[j] = fmax(j == 0 ? P(Lmin) : P(Vmin), prev - dmax);
                p.hi[j] = fmin(j == 0 ? P(Lmax) : P(Vmax), prev + dmax);
            }
        if (P(feedforwardMoves) > 0.5)
            feedforward_reference(&p, &x[X_Y_D], (int)P(maxIterations));
        /* targets: the reference law's y_SS in log-odds, less the bias d = lx - p */
        p.t[0] = lss[0] - (lmeas[0] - x[X_PRED_D]);
        p.t[1] = lss[1] - (lmeas[1] - x[X_PRED_B]);
        u[0] = ctrl_clamp(p.u0[0], p.lo[0], p.hi[0]);
        u[1] = ctrl_clamp(p.u0[1], p.lo[1], p.hi[1]);
        solve(&p, u, (int)P(maxIterations), grad, &iters);
        net(F, z, u[0], u[1], y);
        net_jacobian(F, z, u, y, p.span, J);
        for (j = 0; j < 2; j++) {
            const double tol = 1e-9 * p.span[j];
            side[j] = (u[j] >= p.hi[j] - tol && grad[j] < 0.0) ? 1 : ((u[j] <= p.lo[j] + tol && grad[j] > 0.0) ? -1 : 0);
            res2 += (p.t[j] - y[j]) * (p.t[j] - y[j]);
        }
        det = J[0][0] * J[1][1] - J[0][1] * J[1][0];
        /* the inverse gain d(L, V)/d(log-odds target): how a push of target k moves the MVs */
        Ginv[0][0] = J[1][1] / det; Ginv[0][1] = -J[0][1] / det;
        Ginv[1][0] = -J[1][0] / det; Ginv[1][1] = J[0][0] / det;
        for (k = 0; k < 2; k++) {
            const double r = p.t[k] - y[k];
            if (clamped[k] * push[k] > 0.0) hold[k] = 1;
            for (j = 0; j < 2; j++)
                if (side[j] != 0 && isfinite(Ginv[j][k]) && Ginv[j][k] * push[k] * side[j] > 0.0) hold[k] = 1;
            if (fabs(r) > P(residualTol) && r * push[k] > 0.0) hold[k] = 1;
        }
        if (hold[0]) x[X_INT_D] -= e[0] * dt;          /* conditional integration */
        if (hold[1]) x[X_INT_B] -= e[1] * dt;
        x[X_SAT_L] = side[0];
        x[X_SAT_V] = side[1];
        x[X_Y_D] = y[0];                               /* the net's log-odds at the moves, this feed */
        x[X_Y_B] = y[1];
        x[X_L] = u[0];
        x[X_V] = u[1];
        x[X_RES] = sqrt(res2);
        x[X_ITER] = iters;
        x[X_DET] = det;
        {
            const int flip = det * nominal_det() < 0.0;
            if (flip && x[X_MULT] == 0.0 && !warned(inst, WARN_MULT)) {
                logMessage(inst, Warning, "logStatusWarning",
                           "t = %g s: input multiplicity: det dNN/d(L, V) = %g at L = %g, V = %g (F = %g, z = %g) has "
                           "the other sign than at the centre of the training range; the moves may sit on the "
                           "other branch", inst->time, det, u[0], u[1], F, z);
                s = Warning;
            }
            x[X_MULT] = flip;
        }
    }
    s = ctrl_watch_bounds(inst, dt, s);
    publish(inst);
    return s;
}
