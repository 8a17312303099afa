/* The GMC law of the column controllers with a steady-state inverse net, GMC_NN (gmc_nn.c) and
 * GMC_ETA (gmc_eta.c): Generic Model Control (S1 §5.2, Eqs. 5.10-5.15), xD-L and xB-V. Included by
 * the model file after it defines
 *   static void gmc_net(const ModelInstance *inst, double F, double z, double xD, double xB, double out[2])
 * (the inverse net: the moves (L, V) at feed F, z and targets xD, xB) and, optionally,
 * GMC_PUBLISH_EXTRA(inst) (its own outputs); the model file's model_* functions call the gmc_*
 * ones here. The law's state slots follow CTRL_NXS up to GMC_LAW_NXS.
 *
 * Every controller interval dt (= the communication step, in h), from the measured xD, xB, F, z:
 *   manual (auto false): L, V = L_manual, V_manual; xD_ss, xB_ss = the targets for which the net
 *       gives those L, V (start-up targets, solved every interval so they are ready at switch-on);
 *   switch-on (auto false -> true): reference := measured, integrals := 0,
 *       bias b = x_ss0 - x (Eqs. 5.12/5.13, once), x_ss0 the start-up targets: the first move is
 *       the current L, V (bumpless);
 *   automatic: ref += dt/(tauR + dt) (sp - ref);  I += (ref - x) dt;
 *       x_ss = b + x + K1 (ref - x) + K2 I        (Eqs. 5.14/5.15, not clipped unless targetBox >= 0)
 *       (L, V) = NN(F_f, z_f, xD_ss, xB_ss)       (F_f, z_f: F, z through the optional lead-lag;
 *                                                 with F_ref > 0: (F_f / F_ref) NN(F_ref, z_f, ...);
 *                                                 with crossCoupling < 1 each move takes the other
 *                                                 loop's target only partly, moves())
 *       (+ constant MV offsets when no targets reproduce the moves at switch-on, see there)
 *       rate and range limits on L, V. Anti-windup (conditional integration): the xD (xB)
 *       integral is not advanced while its step would push L (V) further into a bound — the MV's
 *       range or rate limit, or the net's own output bound (a tanh net cannot give more than its
 *       output range: a saturated net output is a saturated MV) — nor while it pushes the target
 *       into a region where the net has lost its gain (below gainFloor of the gain at the centre
 *       of its training range). Back toward the inside it integrates at once, so the targets come
 *       back as soon as the upset lets them. L_atBound / V_atBound report the bounds.
 *       targetBox >= 0 (beyond the source; default -1 = off, issue 15): the targets are clamped to
 *       the net's training box widened by targetBox range widths (stretched to hold the switch-on
 *       targets), and the whole target, K1 e included, is held where the net's move reaches an MV
 *       range limit or the net's output bound; while held the integral does not push it further and
 *       its own share b + ref + K2 I is back-calculated into the box. clampFeed: the net sees F, z
 *       clamped to its training ranges. splitCorridor >= 0: the moves' distillate V - L is kept near
 *       the material balance's (split_corridor). logOffsetD / logOffsetB > 0: that loop's error,
 *       integral, bias and target in the shifted log ratio of its composition (to_law).
 *   setpoints: in automatic the inputs xD_sp, xB_sp rule; the reference trajectory starts at the
 *       measurements at switch-on (bumpless) and moves toward them (ctrl_common.h).
 * Measurements are not clipped (the net's outputs are bounded, tanh: S1 §2.2); meaningless ones are
 * logged once (ctrl_common.h).
 */
#ifndef NEUROCOSIM_GMC_LAW_H
#define NEUROCOSIM_GMC_LAW_H

#include <math.h>

#include "model.h"
#include "ctrl_common.h"

#ifndef GMC_PUBLISH_EXTRA
#define GMC_PUBLISH_EXTRA(inst) ((void)(inst))
#endif

enum { X_INT_D = CTRL_NXS, X_INT_B, X_BIAS_D, X_BIAS_B, X_SS_D, X_SS_B, X_OFF_L, X_OFF_V, X_SS0_D, X_SS0_B,
       GMC_LAW_NXS };

/* the net's output bounds (lbmol/h; the training outputs' range of a tanh output layer; +-inf for
 * a net without our metadata), and how close to one counts as at it (fraction of the range: of the
 * outputs, or of their logarithms for a net with log-scaled outputs, GMC_OUT_LOG 1, GMC_ETA's net B,
 * whose tanh reaches its lower bound only far below the linear range's bottom 1 %) */
static const double NET_OUT_LO[2] = {GMC_L_LO, GMC_V_LO}, NET_OUT_HI[2] = {GMC_L_HI, GMC_V_HI};
#define NET_BOUND_MARGIN 0.01
#ifndef GMC_OUT_LOG
#define GMC_OUT_LOG 0
#endif

#define P(name) (inst->v[VR_##name])

/* The moves the net asks for at feed F, z and targets xD, xB. With F_ref > 0 the net is taken at
 * F_ref and its moves scaled by F / F_ref: ratio feedforward around the net, exact wherever the
 * tray efficiency does not depend on the loading (L/F, V/F depend on z, xD, xB only; S1 §8.4.7,
 * the source's 8.4.7), also where the targets lie outside the training range and the net's own
 * F-dependence has no data behind it. F_ref = 0: the net takes F itself (the source's form).
 * gmc_net is the including model file's net (GMC_NN: NN(F, z, xD, xB); GMC_ETA: with the estimate).
 * clampFeed: the net sees F (or F_ref) and z clamped to its training ranges — below z's range the
 * tanh net's extrapolation pins L, V at its output bounds (issue 15, high purity z -40 %). */
static void net(const ModelInstance *inst, double F, double z, double xD, double xB, double out[2])
{
    const double Fref = P(F_ref);
    const int clamp = P(clampFeed) > 0.5;
    const double Fn = Fref > 0.0 ? Fref : F;
    gmc_net(inst, clamp ? ctrl_clamp(Fn, GMC_F_LO, GMC_F_HI) : Fn, clamp ? ctrl_clamp(z, GMC_Z_LO, GMC_Z_HI) : z,
            xD, xB, out);
    if (Fref > 0.0) {
        out[0] *= F / Fref;
        out[1] *= F / Fref;
    }
}

/* logOffsetD, logOffsetB > 0 (beyond the source, issue 15; default 0: mole fractions, the source's
 * S1 Eqs. 5.12-5.15): the loop's GMC law (error, integral, bias, target) runs in the shifted log
 * ratio Y = ln((x + c) / (1 - x + c)) of its composition, c the offset, and the target goes back to a
 * mole fraction for the net. K1 and K2 keep their meaning (the GMC's desired response dY/dt = K1 e +
 * K2 int e, S1 Eq. 5.10), but an excursion toward the impure side counts in ratios: a high-purity x_D
 * fallen to 0.99 against a setpoint of 0.999 no longer asks a target of 1.02, which the net answers
 * with L and V at its corner and x_D falls further (docs/results.md), and a target can never leave
 * (-c, 1 + c). Small c amplifies the noise of a near-pure measurement; c -> infinity is the source's
 * law again. Measured on the stress suite, docs/results.md. */
static double law_offset(const ModelInstance *inst, int k)
{
    return k == 0 ? P(logOffsetD) : P(logOffsetB);
}

static double to_law(const ModelInstance *inst, int k, double x)
{
    const double c = law_offset(inst, k);
    if (!(c > 0.0)) return x;
    x = ctrl_clamp(x, -0.5 * c, 1.0 + 0.5 * c);
    return log((x + c) / (1.0 - x + c));
}

/* dx/dY of the law's variable at x (1 in mole fractions): near -c or 1 + c a target no longer moves */
static double law_slope(const ModelInstance *inst, int k, double x)
{
    const double c = law_offset(inst, k);
    if (!(c > 0.0)) return 1.0;
    x = ctrl_clamp(x, -c, 1.0 + c);
    return (x + c) * (1.0 - x + c) / (1.0 + 2.0 * c);
}

static double from_law(const ModelInstance *inst, int k, double y)
{
    const double c = law_offset(inst, k);
    double e;
    if (!(c > 0.0)) return y;
    e = exp(-fabs(y));                               /* no overflow for any y */
    return y >= 0.0 ? ((1.0 + c) - c * e) / (1.0 + e) : ((1.0 + c) * e - c) / (e + 1.0);
}

/* The anchor of loop k: its target without feedback, from_law(bias + reference) — the switch-on
 * target moved by the reference since (Eqs. 5.12-5.15 with e = 0 and I = 0) */
static double anchor(const ModelInstance *inst, int k)
{
    const double *x = inst->xs;
    return k == 0 ? from_law(inst, 0, x[X_BIAS_D] + to_law(inst, 0, x[X_REF_D]))
                  : from_law(inst, 1, x[X_BIAS_B] + to_law(inst, 1, x[X_REF_B]));
}

/* The moves of the automatic law at targets s. crossCoupling w = 1 (the source, S1 Eq. 5.11): (L, V) =
 * NN(F, z, xD_ss, xB_ss). w < 1 (beyond the source, issue 15): L = NN_L(F, z, xD_ss, a_B + w (xB_ss - a_B)),
 * V = NN_V(F, z, a_D + w (xD_ss - a_D), xB_ss), a the anchors: at w = 0 each loop's feedback moves only
 * its own MV, with the net's diagonal gain, while the setpoints' and the feed's feedforward stays the
 * whole net's. Why: the column's steady-state gain is ill-conditioned (lab RGA λ11 ≈ 80 at the stress
 * suite's low flows), so the net's inverse, right within its training error, can have the other sign of
 * determinant than the plant's (14 % of the lab net's training box, 25 % of the high-purity one's);
 * there the product of plant gain and full inverse has a negative eigenvalue and the targets run off
 * along it (docs/results.md). The diagonal feedback is integrally stable whenever the plant's
 * λ11 > 0 and the net's diagonal gains have the design model's signs (S1 §7.3), as for a PI pair. */
static void moves(const ModelInstance *inst, double F, double z, const double s[2], double out[2])
{
    const double w = P(crossCoupling);
    double aD, aB, y[2];
    if (!(w < 1.0)) {
        net(inst, F, z, s[0], s[1], out);
        return;
    }
    aD = anchor(inst, 0);
    aB = anchor(inst, 1);
    net(inst, F, z, s[0], aB + w * (s[1] - aB), y);
    out[0] = y[0];
    net(inst, F, z, aD + w * (s[0] - aD), s[1], y);
    out[1] = y[1];
}

/* The diagonal gain dout[k]/dtarget[k] at the targets s (k = 0: dL/dxD_ss, 1: dV/dxB_ss), by a
 * forward difference of 1e-6 training-range widths: of the law's moves(), or with `bare` of the net
 * itself at s (both targets its inputs) */
static double gain_at(const ModelInstance *inst, double F, double z, const double s[2], int k, int bare)
{
    const double width[2] = {GMC_XD_HI - GMC_XD_LO, GMC_XB_HI - GMC_XB_LO};
    double e = 1e-6 * width[k], sp[2] = {s[0], s[1]}, y0[2], y1[2];
    sp[k] += e;
    if (bare) {
        net(inst, F, z, s[0], s[1], y0);
        net(inst, F, z, sp[0], sp[1], y1);
    } else {
        moves(inst, F, z, s, y0);
        moves(inst, F, z, sp, y1);
    }
    return (y1[k] - y0[k]) / e;
}

static double diagonal_gain(const ModelInstance *inst, double F, double z, const double s[2], int k)
{
    return gain_at(inst, F, z, s, k, 0);
}

/* Conditional integration for the net: the integral of loop k is held while its change dv moves
 * target s[k] away from the centre of the training range into a region where the net has lost
 * its gain — below `floor` times (or of the other sign than) the diagonal gain at the centre, for
 * the same F, z. There the saturated tanh net no longer answers and integrating only winds up;
 * back toward the centre, and wherever the net still answers (S1 §5.2.1: the targets are not
 * clipped), integration goes on. */
static int stalled(const ModelInstance *inst, double F, double z, const double s[2], int k, double dv, double floor)
{
    const double centre[2] = {0.5 * (GMC_XD_LO + GMC_XD_HI), 0.5 * (GMC_XB_LO + GMC_XB_HI)};
    double g0, g;
    if (dv == 0.0 || (s[k] - centre[k]) * dv <= 0.0) return 0;       /* not moving away */
    g0 = gain_at(inst, F, z, centre, k, 1) * law_slope(inst, k, centre[k]);      /* the net's own, at the centre */
    g = diagonal_gain(inst, F, z, s, k) * law_slope(inst, k, s[k]);
    return !(g / g0 >= floor);
}

/* The box the targets are kept in: the net's training (xD, xB) ranges widened by `margin` range
 * widths on each side, within the mole-fraction range [0, 1], and stretched to hold the switch-on
 * targets s0 (where the net reproduced the plant's moves: the switch-on stays bumpless); margin < 0:
 * unbounded (the source's unclipped targets, S1 §5.2.1). Outside the box the net's L and V
 * saturate one by one and their difference, the distillate D = V - L, is no longer the plant's: an
 * unclipped target there drives L, V to the net's corner (issue 15). */
static void target_box(double margin, double s0D, double s0B, double lo[2], double hi[2])
{
    const double l[2] = {GMC_XD_LO, GMC_XB_LO}, h[2] = {GMC_XD_HI, GMC_XB_HI}, s0[2] = {s0D, s0B};
    int k;
    for (k = 0; k < 2; k++) {
        if (margin < 0.0) {
            lo[k] = -INFINITY;
            hi[k] = INFINITY;
        } else {
            lo[k] = fmin(fmax(0.0, l[k] - margin * (h[k] - l[k])), s0[k]);
            hi[k] = fmax(fmin(1.0, h[k] + margin * (h[k] - l[k])), s0[k]);
        }
    }
}

/* +1 / -1: the net's output n of move k (0: L, 1: V) at its upper / lower bound; 0: inside. n is the
 * output net() gives: with F_ref > 0 scaled by F_f / F_ref, so it is compared with the bounds scaled
 * alike (the unscaled bounds missed the ratio variant's saturation below F_ref). */
static int net_bound_side(const ModelInstance *inst, int k, double n)
{
    const double scale = P(F_ref) > 0.0 ? inst->xs[X_FF_F] / P(F_ref) : 1.0;
#if GMC_OUT_LOG
    const double lo = log(NET_OUT_LO[k]), hi = log(NET_OUT_HI[k]), span = hi - lo;
    if (!(n > 0.0 && scale > 0.0)) return -1;                  /* exp() is positive: only at the bottom */
    if (log(n / scale) >= hi - NET_BOUND_MARGIN * span) return 1;
    if (log(n / scale) <= lo + NET_BOUND_MARGIN * span) return -1;
#else
    const double span = scale * (NET_OUT_HI[k] - NET_OUT_LO[k]);
    if (n >= scale * NET_OUT_HI[k] - NET_BOUND_MARGIN * span) return 1;
    if (n <= scale * NET_OUT_LO[k] + NET_BOUND_MARGIN * span) return -1;
#endif
    return 0;
}

/* +1 / -1: the move m (net output n plus offset) at or beyond the MV's upper / lower range limit,
 * or the net's output n at its upper / lower bound; 0: inside (rate limits do not count here) */
static int range_side(const ModelInstance *inst, int k, double m, double n, double mv_lo, double mv_hi)
{
    const int net_side = net_bound_side(inst, k, n);
    if (m >= mv_hi || net_side > 0) return 1;
    if (m <= mv_lo || net_side < 0) return -1;
    return 0;
}

/* The targets s = (xD_ss, xB_ss) with NN(F, z, s) = (L, V): Levenberg-Marquardt on the 2x2 system
 * with finite-difference Jacobians in variables scaled by the operating ranges. Starts from s
 * (in/out). Returns the remaining relative residual max |NN - (L, V)| / (L, V). */
static double startup_targets(const ModelInstance *inst, double F, double z, double L, double V, double margin,
                              double s[2])
{
    /* the training ranges (build-time) scale the unknowns; the search stays within `margin`
     * range widths outside them, where the tanh net still extrapolates smoothly (beyond,
     * saturated units give spurious inverse solutions with wrong-signed gains) */
    const double scale[2] = {GMC_XD_HI - GMC_XD_LO, GMC_XB_HI - GMC_XB_LO};
    const double lo[2] = {GMC_XD_LO - margin * scale[0], GMC_XB_LO - margin * scale[1]};
    const double hi[2] = {GMC_XD_HI + margin * scale[0], GMC_XB_HI + margin * scale[1]};
    double lambda = 1e-3, r[2], y[2], res;
    int it;
    net(inst, F, z, s[0], s[1], y);
    r[0] = (y[0] - L) / L;
    r[1] = (y[1] - V) / V;
    res = fmax(fabs(r[0]), fabs(r[1]));
    for (it = 0; it < 60 && res > 1e-12; it++) {
        double J[2][2], a, b, c, d, g0, g1, det, d0, d1, trial[2], yt[2], rt[2], rest;
        int k;
        for (k = 0; k < 2; k++) {
            double e = 1e-7 * scale[k], sp[2] = {s[0], s[1]}, yp[2];
            sp[k] += e;
            net(inst, F, z, sp[0], sp[1], yp);
            J[0][k] = (yp[0] - y[0]) / L / e * scale[k];
            J[1][k] = (yp[1] - y[1]) / V / e * scale[k];
        }
        a = J[0][0] * J[0][0] + J[1][0] * J[1][0];
        b = J[0][0] * J[0][1] + J[1][0] * J[1][1];
        d = J[0][1] * J[0][1] + J[1][1] * J[1][1];
        g0 = J[0][0] * r[0] + J[1][0] * r[1];
        g1 = J[0][1] * r[0] + J[1][1] * r[1];
        for (;;) {
            double a2 = a * (1 + lambda), d2 = d * (1 + lambda);
            c = b;
            det = a2 * d2 - b * c;
            if (!(fabs(det) > 0)) { lambda *= 10; if (lambda > 1e12) return res; continue; }
            d0 = -(d2 * g0 - b * g1) / det;
            d1 = -(a2 * g1 - c * g0) / det;
            trial[0] = ctrl_clamp(s[0] + d0 * scale[0], lo[0], hi[0]);
            trial[1] = ctrl_clamp(s[1] + d1 * scale[1], lo[1], hi[1]);
            net(inst, F, z, trial[0], trial[1], yt);
            rt[0] = (yt[0] - L) / L;
            rt[1] = (yt[1] - V) / V;
            rest = fmax(fabs(rt[0]), fabs(rt[1]));
            if (rt[0] * rt[0] + rt[1] * rt[1] < r[0] * r[0] + r[1] * r[1]) {
                s[0] = trial[0]; s[1] = trial[1];
                y[0] = yt[0]; y[1] = yt[1];
                r[0] = rt[0]; r[1] = rt[1];
                res = rest;
                lambda = fmax(lambda / 10, 1e-12);
                break;
            }
            lambda *= 10;
            if (lambda > 1e12) return res;     /* no descent: (L, V) outside the net's range */
        }
    }
    return res;
}

static void publish(ModelInstance *inst)
{
    const double *x = inst->xs;
    CTRL_PUBLISH_GMC_LAW(inst, x);
    inst->v[VR_biasD] = x[X_BIAS_D];
    inst->v[VR_biasB] = x[X_BIAS_B];
    inst->v[VR_L_atBound] = x[X_SAT_L] != 0.0;
    inst->v[VR_V_atBound] = x[X_SAT_V] != 0.0;
    GMC_PUBLISH_EXTRA(inst);
    inst->outputsDirty = false;
}

/* manual moves and the targets closest to reproducing them; returns the remaining relative
 * residual (0 when the net reproduces the moves exactly) */
static double track_manual(ModelInstance *inst, double F, double z)
{
    double *x = inst->xs, s[2] = {P(xD_ss_guess), P(xB_ss_guess)};     /* same start every time */
    double res;
    x[X_L] = P(L_manual);
    x[X_V] = P(V_manual);
    res = startup_targets(inst, F, z, x[X_L], x[X_V], P(targetMargin), s);
    x[X_SS_D] = s[0];
    x[X_SS_B] = s[1];
    return res;
}

static void gmc_reset(ModelInstance *inst)
{
    double *x = inst->xs;
    x[X_L] = P(L_manual);
    x[X_V] = P(V_manual);
    x[X_SS_D] = P(xD_ss_guess);
    x[X_SS_B] = P(xB_ss_guess);
    publish(inst);
}

static void gmc_update_outputs(ModelInstance *inst)
{
    if (inst->state == InitializationMode) {         /* manual until the first controller step */
        inst->xs[X_L] = P(L_manual);
        inst->xs[X_V] = P(V_manual);
    }
    publish(inst);
}

static Status gmc_exit_initialization(ModelInstance *inst)
{
    double *x = inst->xs;
    if (ctrl_check_ranges(inst, P(Lmin), P(Lmax), P(Vmin), P(Vmax)) != OK) return Error;
    x[X_SS_D] = P(xD_ss_guess);
    x[X_SS_B] = P(xB_ss_guess);
    ctrl_filter_feed(inst, P(F), P(z), P(tauFFlead), P(tauFFlag), 0.0, 1);
    track_manual(inst, x[X_FF_F], x[X_FF_Z]);
    x[X_REF_D] = x[X_OP_D] = P(xD);                  /* manual: the setpoints track the measurements */
    x[X_REF_B] = x[X_OP_B] = P(xB);
    publish(inst);
    return OK;
}

/* splitCorridor >= 0 (beyond the source): the distillate of the moves, V - L, is kept within (1 +- c) times
 * the material balance's at the references and the measured feed, D = F (z - xB_ref) / (xD_ref - xB_ref),
 * by shifting L down and V up (or the reverse) by half the excess each. Outside its training range the
 * net's corner has V <= L: no distillate (docs/results.md, issue 15's windup), which no plant follows. */
static void split_corridor(const ModelInstance *inst, double F, double z, double want[2])
{
    const double *x = inst->xs, c = P(splitCorridor), den = x[X_REF_D] - x[X_REF_B];
    double d_mb, d, shift = 0.0;
    if (!(c >= 0.0) || !(den > 0.0)) return;
    d_mb = F * (z - x[X_REF_B]) / den;
    if (!(d_mb > 0.0) || !isfinite(d_mb)) return;
    d = want[1] - want[0];
    if (d < (1.0 - c) * d_mb) shift = (1.0 - c) * d_mb - d;
    else if (d > (1.0 + c) * d_mb) shift = (1.0 + c) * d_mb - d;
    want[0] -= 0.5 * shift;
    want[1] += 0.5 * shift;
}

static Status gmc_do_step(ModelInstance *inst, double h)
{
    double *x = inst->xs;
    const double dt = h / 3600.0;
    const double xD = P(xD), xB = P(xB);
    Status s = ctrl_check_measurements(inst, xD, xB, P(F), P(z));
    double out[2], eD, eB, res;

    ctrl_filter_feed(inst, P(F), P(z), P(tauFFlead), P(tauFFlag), dt, 0);
    if (ctrl_manual(inst, P(auto) > 0.5, P(L_manual), P(V_manual), xD, xB)) {
        track_manual(inst, x[X_FF_F], x[X_FF_Z]);
        publish(inst);
        return s;
    }
    if (x[X_AUTO] < 0.5) {                             /* switch-on: Eqs. 5.12/5.13, once */
        res = track_manual(inst, x[X_FF_F], x[X_FF_Z]);  /* targets of the moves being applied */
        x[X_OFF_L] = x[X_OFF_V] = 0.0;
        if (res > 1e-6) {
            /* no targets reproduce the current moves: keep the rest as a constant MV offset, so
             * that the switch-on stays bumpless (an extension of Eqs. 5.12/5.13, logged) */
            net(inst, x[X_FF_F], x[X_FF_Z], x[X_SS_D], x[X_SS_B], out);
            x[X_OFF_L] = x[X_L] - out[0];
            x[X_OFF_V] = x[X_V] - out[1];
            logMessage(inst, Warning, "logStatusWarning",
                       "t = %g s, switch-on: the net reproduces the current L = %g, V = %g lbmol/h only to "
                       "%.2g (relative) at F = %g, z = %g (outside its range); bias from the closest targets "
                       "xD_ss = %g, xB_ss = %g and the rest, %g / %g lbmol/h, kept as MV offsets",
                       inst->time, x[X_L], x[X_V], res, x[X_FF_F], x[X_FF_Z], x[X_SS_D], x[X_SS_B],
                       x[X_OFF_L], x[X_OFF_V]);
            s = Warning;
        }
        x[X_BIAS_D] = to_law(inst, 0, x[X_SS_D]) - to_law(inst, 0, xD);
        x[X_BIAS_B] = to_law(inst, 1, x[X_SS_B]) - to_law(inst, 1, xB);
        x[X_SS0_D] = x[X_SS_D];                        /* the target box holds them (target_box) */
        x[X_SS0_B] = x[X_SS_B];
        x[X_INT_D] = x[X_INT_B] = 0.0;
    }
    ctrl_setpoints(inst, P(xD_sp), P(xB_sp));
    ctrl_advance_references(inst, xD, xB, P(tauRD), P(tauRB), dt);
    eD = to_law(inst, 0, x[X_REF_D]) - to_law(inst, 0, xD);
    eB = to_law(inst, 1, x[X_REF_B]) - to_law(inst, 1, xB);
    x[X_INT_D] += eD * dt;
    x[X_INT_B] += eB * dt;
    {
        const double e[2] = {eD, eB}, K2[2] = {P(K2D), P(K2B)};
        const double push[2] = {K2[0] * eD, K2[1] * eB};      /* where this step's integration moves the targets */
        const double prev[2] = {x[X_SS_D], x[X_SS_B]};
        const double floor = P(gainFloor);
        double ss[2], raw[2], want[2], asked[2], mv[2], lo[2], hi[2];
        int lim, k, held[2] = {0, 0};
        raw[0] = from_law(inst, 0, x[X_BIAS_D] + to_law(inst, 0, xD) + P(K1D) * eD + K2[0] * x[X_INT_D]);   /* Eqs. 5.14/5.15 */
        raw[1] = from_law(inst, 1, x[X_BIAS_B] + to_law(inst, 1, xB) + P(K1B) * eB + K2[1] * x[X_INT_B]);
        target_box(P(targetBox), x[X_SS0_D], x[X_SS0_B], lo, hi);
        for (k = 0; k < 2; k++) {
            ss[k] = ctrl_clamp(raw[k], lo[k], hi[k]);
            held[k] = ss[k] != raw[k];
        }
        moves(inst, x[X_FF_F], x[X_FF_Z], ss, out);
        /* the whole target held where the net's move sits at an MV range limit or at the net's output
         * bound and the target's change pushes it further in (the Jacobian's diagonal sign at the
         * current targets): K1 e, not only K2 I, stops there */
        if (P(targetBox) >= 0.0) {
            int again = 0;
            for (k = 0; k < 2; k++) {
                const double m = out[k] + (k == 0 ? x[X_OFF_L] : x[X_OFF_V]);
                const int side = range_side(inst, k, m, out[k], k == 0 ? P(Lmin) : P(Vmin), k == 0 ? P(Lmax) : P(Vmax));
                const double d = ss[k] - prev[k];
                if (side != 0 && d != 0.0
                    && d * diagonal_gain(inst, x[X_FF_F], x[X_FF_Z], ss, k) * side > 0) {
                    ss[k] = ctrl_clamp(prev[k], lo[k], hi[k]);
                    held[k] = again = 1;
                }
            }
            if (again) moves(inst, x[X_FF_F], x[X_FF_Z], ss, out);
        }
        x[X_SS_D] = ss[0];
        x[X_SS_B] = ss[1];
        want[0] = asked[0] = out[0] + x[X_OFF_L];
        want[1] = asked[1] = out[1] + x[X_OFF_V];
        split_corridor(inst, x[X_FF_F], x[X_FF_Z], want);
        mv[0] = ctrl_limit(want[0], x[X_L], P(dLmax), P(Lmin), P(Lmax), &lim);
        mv[1] = ctrl_limit(want[1], x[X_V], P(dVmax), P(Vmin), P(Vmax), &lim);
        for (k = 0; k < 2; k++) {
            /* +1: held at an upper bound (MV limit below the net's move, or the net at its top),
             * -1: at a lower one, 0: free */
            double *I = &x[k == 0 ? X_INT_D : X_INT_B];
            int side = ctrl_side(mv[k], asked[k]);
            if (side == 0) side = net_bound_side(inst, k, out[k]);
            x[k == 0 ? X_SAT_L : X_SAT_V] = side;
            if (held[k]) {
                /* the whole target held: no integration that pushes it further out, and the
                 * integral's own share b + ref + K2 I back-calculated into the box, so that K1 e +
                 * K2 I cannot hold a target outside it: it comes back as soon as the error lets it */
                const double ref = to_law(inst, k, k == 0 ? x[X_REF_D] : x[X_REF_B]), b = k == 0 ? x[X_BIAS_D] : x[X_BIAS_B];
                if ((raw[k] - ss[k]) * push[k] > 0) *I -= e[k] * dt;
                if (K2[k] > 0.0) *I = ctrl_clamp(b + ref + K2[k] * *I, to_law(inst, k, lo[k]), to_law(inst, k, hi[k])) / K2[k] - (b + ref) / K2[k];
            } else if ((side != 0 && push[k] * diagonal_gain(inst, x[X_FF_F], x[X_FF_Z], ss, k) * side > 0)
                       || stalled(inst, x[X_FF_F], x[X_FF_Z], ss, k, push[k], floor))
                *I -= e[k] * dt;                                                /* conditional integration */
        }
        x[X_L] = mv[0];
        x[X_V] = mv[1];
    }
    s = ctrl_watch_bounds(inst, dt, s);
    publish(inst);
    return s;
}

#endif
