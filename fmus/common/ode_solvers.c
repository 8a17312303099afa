/* The plant FMUs' internal integrators and their band LU (see ode_solvers.h). Plain C99, libm. */
#include <math.h>
#include <string.h>

#include "ode_solvers.h"

/* work layout: 7 nx for every method, then RODAS3's stages and linear system */
#define W_SAVE(m)  ((m)->work)
#define W_NEXT(m)  ((m)->work + (m)->nx)
#define W_K(m, i)  ((m)->work + (2 + (i)) * (m)->nx)      /* i = 0..3 */
#define W_TMP(m)   ((m)->work + 6 * (m)->nx)
#define W_U(m, i)  ((m)->work + (7 + (i)) * (m)->nx)      /* RODAS3 stages, i = 0..3 */
#define W_JAC(m)   ((m)->work + 11 * (m)->nx)
#define W_AB(m)    (W_JAC(m) + (m)->band->nnz)
#define W_PIV(m)   (W_AB(m) + (2 * (m)->band->kl + (m)->band->ku + 1) * (m)->band->ne)
#define W_RHS(m)   (W_PIV(m) + (m)->band->ne)
#define W_LUJAC(m) (W_RHS(m) + (m)->band->ne)            /* the Jacobian the LU in W_AB is of, */
#define W_LUSHIFT(m) (W_LUJAC(m) + (m)->band->nnz)       /* its diagonal shift alpha, */
#define W_LUOK(m)  (W_LUSHIFT(m) + 1)                    /* 1 if these describe W_AB */

OdeModel ode_model(ModelInstance *inst, int nx, void (*rhs)(ModelInstance *, const double *, double *),
                   void (*rhs_jac)(ModelInstance *, const double *, double *, double *),
                   void (*project)(ModelInstance *, double *), const OdeBand *band, const double *scale,
                   const char *unit, double *work)
{
    OdeModel m;
    m.inst = inst;
    m.nx = nx;
    m.rhs = rhs;
    m.rhs_jac = rhs_jac;
    m.project = project;
    m.band = band;
    m.scale = scale;
    m.unit = unit;
    m.work = work;
    m.keep = NULL;
    m.ahead = NULL;
    m.cross = false;
    return m;
}

static bool all_finite(const double *a, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(a[i])) return false;
    return true;
}

static Status refuse_step_count(const OdeModel *m, double span, double dt_max, double n)
{
    logMessage(m->inst, Error, "logStatusError",
               "t = %g s: a communication step of %g %s needs %.3g internal steps of at most %g %s "
               "(limit %ld): use a shorter communication step or a larger maximum step",
               m->inst->time, span, m->unit, n, dt_max, m->unit, ODE_STEPS_MAX);
    return Error;
}

/* ---- 1, 2: fixed substeps ------------------------------------------------------------------
 * The arithmetic is the one of the generated steps before (plants/rk4.py): Euler x + h f(x),
 * RK4 x + h/6 (k1 + 2 k2 + 2 k3 + k4) with stages at x + h/2 k1, x + h/2 k2, x + h k3; the
 * projection after every substep only. */

/* A stiff method that cannot go on: the state back to the step's start, and why, in the log. */
static Status refuse_stiff_step(const OdeModel *m, const char *method, double *x, const double *save, size_t bytes,
                                bool too_many, double t, double span, double h, double tol)
{
    memcpy(x, save, bytes);
    logMessage(m->inst, Error, "logStatusError",
               "t = %g s: the stiff integrator (%s) %s at %g of %g %s (step %g %s, tolerance %g); "
               "state restored to the start of the step", m->inst->time, method,
               too_many ? "exceeded the step limit" : "could not reduce its error", t, span, m->unit, h, m->unit, tol);
    return Error;
}

static void euler_step(const OdeModel *m, const double *x, double h, double *next)
{
    double *k1 = W_K(m, 0);
    m->rhs(m->inst, x, k1);
    for (int i = 0; i < m->nx; i++) next[i] = x[i] + h * k1[i];
}

static void rk4_step(const OdeModel *m, const double *x, double h, double *next)
{
    double *k1 = W_K(m, 0), *k2 = W_K(m, 1), *k3 = W_K(m, 2), *k4 = W_K(m, 3), *t = W_TMP(m);
    const double h2 = h / 2, h6 = h / 6;
    const int n = m->nx;
    int i;
    m->rhs(m->inst, x, k1);
    for (i = 0; i < n; i++) t[i] = x[i] + h2 * k1[i];
    m->rhs(m->inst, t, k2);
    for (i = 0; i < n; i++) t[i] = x[i] + h2 * k2[i];
    m->rhs(m->inst, t, k3);
    for (i = 0; i < n; i++) t[i] = x[i] + h * k3[i];
    m->rhs(m->inst, t, k4);
    for (i = 0; i < n; i++) next[i] = x[i] + h6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

static Status fixed_steps(const OdeModel *m, int method, double span, double dt_max)
{
    const double n_real = ceil(span / dt_max - 1e-9);
    double *x = m->inst->xs, *save = W_SAVE(m), *next = W_NEXT(m);
    const size_t bytes = sizeof(double) * (size_t)m->nx;
    long n, k;
    double h;
    if (!(n_real <= (double)ODE_STEPS_MAX)) return refuse_step_count(m, span, dt_max, n_real);
    n = n_real < 1.0 ? 1 : (long)n_real;
    h = span / (double)n;
    memcpy(save, x, bytes);
    for (k = 0; k < n; k++) {
        if (method == ODE_RK4) rk4_step(m, x, h, next);
        else euler_step(m, x, h, next);
        if (m->project) m->project(m->inst, next);
        if (!all_finite(next, m->nx)) {
            memcpy(x, save, bytes);
            logMessage(m->inst, Error, "logStatusError",
                       "t = %g s: the state became non-finite in internal step %ld of %ld (%g %s); "
                       "state restored to the start of the step", m->inst->time, k + 1, n, h, m->unit);
            return Error;
        }
        memcpy(x, next, bytes);
    }
    return OK;
}

/* ---- band LU ---------------------------------------------------------------------------------
 * LAPACK's dgbtf2/dgbtrs in plain C: A(i, j) at ab[kl + ku + i - j + j*ld]; the multipliers
 * below the diagonal, U with its kl extra rows of fill above; the diagonal of U is stored
 * inverted. Pivot rows as doubles (the work space is a double array). */

bool ode_band_factor(const OdeBand *b, int nx, const double *jac, double alpha, double *ab,
                     double *piv)
{
    const int n = b->ne, kl = b->kl, ku = b->ku, ld = 2 * kl + ku + 1, kv = kl + ku;
    int i, j, r, c, ju = 0;
    memset(ab, 0, sizeof(double) * (size_t)(ld * n));
    for (i = 0; i < b->nnz; i++) ab[b->pos[i]] = jac[i];
    for (i = 0; i < nx; i++) ab[b->diag[i]] += alpha;
    for (j = 0; j < n; j++) {
        const int km = kl < n - 1 - j ? kl : n - 1 - j;
        double *col = ab + kv + j * ld;             /* col[r] = A(j + r, j) */
        double best = fabs(col[0]), inv;
        int p = 0;
        for (r = 1; r <= km; r++)
            if (fabs(col[r]) > best) { best = fabs(col[r]); p = r; }
        piv[j] = (double)(j + p);
        if (!(best > 0.0) || !isfinite(best)) return false;
        if (j + ku + p > ju) ju = j + ku + p < n - 1 ? j + ku + p : n - 1;
        if (p != 0)
            for (c = j; c <= ju; c++) {
                double *a = ab + kv + j - c + c * ld, t = a[0];
                a[0] = a[p];
                a[p] = t;
            }
        inv = 1.0 / col[0];
        col[0] = inv;
        for (r = 1; r <= km; r++) col[r] *= inv;
        for (c = j + 1; c <= ju; c++) {
            double *a = ab + kv + j - c + c * ld;   /* a[r] = A(j + r, c) */
            const double f = a[0];
            if (f != 0.0)
                for (r = 1; r <= km; r++) a[r] -= f * col[r];
        }
    }
    return true;
}

void ode_band_solve(const OdeBand *b, int nx, const double *ab, const double *piv, const double *r,
                    double *k, double *rhs)
{
    const int n = b->ne, kl = b->kl, ku = b->ku, ld = 2 * kl + ku + 1, kv = kl + ku;
    int i, j;
    memset(rhs, 0, sizeof(double) * (size_t)n);
    for (i = 0; i < nx; i++) rhs[b->row[i]] = r[i];
    for (j = 0; j < n; j++) {                       /* L */
        const int km = kl < n - 1 - j ? kl : n - 1 - j, p = (int)piv[j];
        const double *col = ab + kv + j * ld;
        double bj;
        if (p != j) { bj = rhs[j]; rhs[j] = rhs[p]; rhs[p] = bj; }
        bj = rhs[j];
        if (bj != 0.0)
            for (i = 1; i <= km; i++) rhs[j + i] -= bj * col[i];
    }
    for (j = n - 1; j >= 0; j--) {                  /* U */
        const double *col = ab + kv + j * ld;
        const int lo = j - kv > 0 ? j - kv : 0;
        const double bj = rhs[j] * col[0];
        rhs[j] = bj;
        if (bj != 0.0)
            for (i = lo; i < j; i++) rhs[i] -= bj * col[i - j];
    }
    for (i = 0; i < nx; i++) k[i] = rhs[b->row[i]];
}

bool ode_solve_linearized(const OdeModel *m, const double *x, double alpha, const double *r, double *d)
{
    double *f = W_K(m, 0), *jac = W_JAC(m), *ab = W_AB(m), *piv = W_PIV(m);
    *W_LUOK(m) = 0.0;
    m->rhs_jac(m->inst, x, f, jac);
    if (!ode_band_factor(m->band, m->nx, jac, alpha, ab, piv)) return false;
    ode_band_solve(m->band, m->nx, ab, piv, r, d, W_RHS(m));
    return true;
}

/* ---- 3: RODAS3 --------------------------------------------------------------------------------
 * In the transformed variables of Hairer & Wanner (IV.7.25) with gamma = 1/2, W = 2/h I - J:
 *   W u1 = f(x)                      W u2 = f(x) + 4 u1/h
 *   W u3 = f(x + 2 u1) + (u1 - u2)/h W u4 = f(x + 2 u1 + u3) + (u1 - u2 - 8/3 u3)/h
 *   x_new = x + 2 u1 + u3 + u4; the embedded solution x + 2 u1 + u3 (both stiffly accurate),
 * so u4 is the error estimate. */

#define RODAS3_SAFETY 0.9
#define RODAS3_FAC_MIN 0.2            /* limits of h_new / h */
#define RODAS3_FAC_MAX 5.0
#define RODAS3_MAX_REJECT 50          /* consecutive rejections before the step is refused */

/* One RODAS3 step of h from x into next; returns the weighted error norm (<= 1: accept), or
 * INFINITY when the linear system is singular or a value is not finite. */
static double rodas3_step(const OdeModel *m, const double *x, double h, double tol, double *next)
{
    const int n = m->nx;
    double *u1 = W_U(m, 0), *u2 = W_U(m, 1), *u3 = W_U(m, 2), *u4 = W_U(m, 3);
    double *f = W_K(m, 0), *arg = W_TMP(m), *jac = W_JAC(m), *ab = W_AB(m), *piv = W_PIV(m),
           *rhs = W_RHS(m);
    const double hi = 1.0 / h;
    double err = 0.0;
    int i;
    *W_LUOK(m) = 0.0;
    m->rhs_jac(m->inst, x, f, jac);
    if (!all_finite(f, n) || !all_finite(jac, m->band->nnz)) return INFINITY;
    if (!ode_band_factor(m->band, n, jac, 2.0 * hi, ab, piv)) return INFINITY;
    ode_band_solve(m->band, n, ab, piv, f, u1, rhs);
    for (i = 0; i < n; i++) u2[i] = f[i] + 4.0 * hi * u1[i];
    ode_band_solve(m->band, n, ab, piv, u2, u2, rhs);
    for (i = 0; i < n; i++) arg[i] = x[i] + 2.0 * u1[i];
    m->rhs(m->inst, arg, f);
    for (i = 0; i < n; i++) u3[i] = f[i] + hi * (u1[i] - u2[i]);
    ode_band_solve(m->band, n, ab, piv, u3, u3, rhs);
    for (i = 0; i < n; i++) arg[i] += u3[i];
    m->rhs(m->inst, arg, f);
    for (i = 0; i < n; i++) u4[i] = f[i] + hi * (u1[i] - u2[i] - (8.0 / 3.0) * u3[i]);
    ode_band_solve(m->band, n, ab, piv, u4, u4, rhs);
    for (i = 0; i < n; i++) {
        const double scale = m->scale[i] + fmax(fabs(x[i]), fabs(arg[i] + u4[i]));
        const double e = fabs(u4[i]) / (tol * scale);
        next[i] = arg[i] + u4[i];
        if (!(e <= err)) err = e;                   /* NaN propagates */
    }
    return isfinite(err) ? err : INFINITY;
}

/* ---- a step pending past the communication point (ode_solvers.h) ---------------------------- */
#define AHEAD_X0(m) ((m)->ahead + 3)
#define AHEAD_F0(m) (AHEAD_X0(m) + (m)->nx)
#define AHEAD_X1(m) (AHEAD_F0(m) + (m)->nx)
#define AHEAD_F1(m) (AHEAD_X1(m) + (m)->nx)

/* x at theta (0..1) of the pending step: the cubic Hermite interpolant of its ends and slopes */
static void ahead_interpolate(const OdeModel *m, double theta, double *x)
{
    const double h = m->ahead[1], s = 1.0 - theta;
    const double c00 = (1.0 + 2.0 * theta) * s * s, c10 = theta * s * s * h;
    const double c01 = theta * theta * (3.0 - 2.0 * theta), c11 = -theta * theta * s * h;
    const double *x0 = AHEAD_X0(m), *f0 = AHEAD_F0(m), *x1 = AHEAD_X1(m), *f1 = AHEAD_F1(m);
    for (int i = 0; i < m->nx; i++) x[i] = c00 * x0[i] + c10 * f0[i] + c01 * x1[i] + c11 * f1[i];
    if (m->project) m->project(m->inst, x);
}

/* The start of a stiff doStep with a step pending: true when the step reaches past the new
 * communication point too (x interpolated there, nothing to integrate); otherwise the pending
 * step is dropped - at changed inputs x stays the interpolated state of the last communication
 * point, at the same inputs x and *t become its end, from where the doStep goes on. */
static bool ahead_take(const OdeModel *m, double span, double *t)
{
    double *a = m->ahead;
    if (!a || a[0] != 1.0) return false;
    if (m->cross && span < a[2] * (1.0 - 1e-12)) {
        a[2] -= span;
        ahead_interpolate(m, (a[1] - a[2]) / a[1], m->inst->xs);
        return true;
    }
    if (m->cross) {
        memcpy(m->inst->xs, AHEAD_X1(m), sizeof(double) * (size_t)m->nx);
        *t = a[2] < span ? a[2] : span;
    }
    a[0] = 0.0;
    return false;
}

/* An accepted step from x (slope f0, NULL: evaluated here) to next over h that ends `past` beyond
 * the communication point: kept as the pending step, and x set to its interpolant there. */
static void ahead_keep(const OdeModel *m, double *x, const double *f0, const double *next, double h, double past)
{
    double *a = m->ahead;
    const size_t bytes = sizeof(double) * (size_t)m->nx;
    memcpy(AHEAD_X0(m), x, bytes);
    if (f0) memcpy(AHEAD_F0(m), f0, bytes);
    else m->rhs(m->inst, x, AHEAD_F0(m));
    memcpy(AHEAD_X1(m), next, bytes);
    m->rhs(m->inst, next, AHEAD_F1(m));
    a[1] = h;
    a[2] = past;
    a[0] = 1.0;
    ahead_interpolate(m, (h - past) / h, x);
}

/* An accepted stiff step of h from x (at *t of the span; slope f0, or NULL) to next: projected, and
 * either taken (x = next, *t += h) or, when it ends past the communication point and crossing is
 * allowed, kept as the pending step with x its interpolant at the communication point (*t = span). */
static void accept_step(const OdeModel *m, bool cross, double *x, const double *f0, double *next, double h,
                        double span, double *t)
{
    const double rest = span - *t;
    if (m->project) m->project(m->inst, next);
    if (cross && h > rest * (1.0 + 1e-12)) {
        ahead_keep(m, x, f0, next, h, h - rest);
        *t = span;
    } else {
        memcpy(x, next, sizeof(double) * (size_t)m->nx);
        *t += h;
    }
}

/* The start of an adaptive stiff span: the smallest step that still counts as progress (h_min),
 * the span refused when even steps of dt_max would exceed ODE_STEPS_MAX, and the state saved in
 * W_SAVE for a refused span to restore. */
static Status stiff_begin(const OdeModel *m, double span, double dt_max, double *h_min)
{
    const double n_min = ceil(span / dt_max - 1e-9);
    *h_min = 1e-10 * (span > dt_max ? span : dt_max);
    if (!(n_min <= (double)ODE_STEPS_MAX)) return refuse_step_count(m, span, dt_max, n_min);
    memcpy(W_SAVE(m), m->inst->xs, sizeof(double) * (size_t)m->nx);
    return OK;
}

/* Step-size control of Hairer & Wanner's RODAS (Solving ODEs II, IV.8): h_new = h / fac with
 * fac = err^(1/3) / 0.9 limited to [1/5, 5], on acceptance at least Gustafsson's predictive
 * factor (h_prev/h) (err^2 / err_prev)^(1/3) / 0.9, no growth right after a rejection. */
static Status rodas3_steps(const OdeModel *m, double span, double dt_max, double tol, double *h_hint)
{
    double *x = m->inst->xs, *save = W_SAVE(m), *next = W_NEXT(m);
    const size_t bytes = sizeof(double) * (size_t)m->nx;
    double t = 0.0, h = *h_hint > 0.0 ? *h_hint : span, first = 0.0, h_acc = 0.0, err_acc = 0.0, h_min;
    long steps = 0;
    int rejected = 0;
    const bool cross = m->ahead && m->cross;
    const Status begun = stiff_begin(m, span, dt_max, &h_min);
    if (begun != OK) return begun;
    if (ahead_take(m, span, &t)) return OK;
    while (span - t > 1e-12 * span) {
        const double rest = span - t;
        double err, fac;
        if (h > dt_max) h = dt_max;
        if (!cross) {                                   /* end at the communication point, no sliver before it */
            if (h >= rest * (1.0 - 1e-12)) h = rest;
            else if (h > 0.5 * rest) h = 0.5 * rest;
        }
        if (++steps > ODE_STEPS_MAX || !(h >= h_min) || rejected > RODAS3_MAX_REJECT) {
            return refuse_stiff_step(m, "RODAS3", x, save, bytes, steps > ODE_STEPS_MAX, t, span, h, tol);
        }
        err = rodas3_step(m, x, h, tol, next);
        fac = isfinite(err) ? pow(err, 1.0 / 3.0) / RODAS3_SAFETY : 4.0;
        if (fac < 1.0 / RODAS3_FAC_MAX) fac = 1.0 / RODAS3_FAC_MAX;
        if (fac > 1.0 / RODAS3_FAC_MIN) fac = 1.0 / RODAS3_FAC_MIN;
        if (err <= 1.0) {
            if (h_acc > 0.0) {
                double gus = h_acc / h * pow(err * err / err_acc, 1.0 / 3.0) / RODAS3_SAFETY;
                if (gus < 1.0 / RODAS3_FAC_MAX) gus = 1.0 / RODAS3_FAC_MAX;
                if (gus > 1.0 / RODAS3_FAC_MIN) gus = 1.0 / RODAS3_FAC_MIN;
                if (gus > fac) fac = gus;
            }
            h_acc = h;
            err_acc = err > 1e-2 ? err : 1e-2;
            if (rejected && fac < 1.0) fac = 1.0;     /* no growth right after a rejection */
            rejected = 0;
            accept_step(m, cross, x, NULL, next, h, span, &t);
            h /= fac;
            if (first == 0.0) first = h;
        } else {
            rejected++;
            h /= fac > 2.0 ? fac : 2.0;
        }
    }
    /* the next doStep starts where this one did after its first step: the inputs change at
     * communication points, so its first steps see the same kind of transient (at unchanged
     * inputs it goes on with the last proposed step) */
    if (cross) first = h;
    *h_hint = first < dt_max ? first : dt_max;
    return OK;
}

/* ---- 4: ROS34PW2 ------------------------------------------------------------------------------
 * Rang & Angermann's coefficients (alpha_ij, gamma_ij, b, b^) in the transformed variables of
 * Hairer & Wanner (IV.7.25), gamma = 0.435866521508459, W = I/(h gamma) - J with J the kept
 * Jacobian:  W u_i = f(x + sum_j a_ij u_j) + sum_j c_ij/h u_j,  a = A Gamma^-1,
 * C = diag(1/gamma) - Gamma^-1;  x_new = x + sum_i m_i u_i with m = b Gamma^-1 = (a_4j, 1)
 * (stiffly accurate: x_new = stage 4's argument + u4), error sum_i e_i u_i, e = (b - b^) Gamma^-1. */

#define PW2_GAMMA 0.435866521508459
static const double PW2_A[4][3] = {{0, 0, 0}, {2.0, 0, 0},
                                   {1.4192173174557652, -0.25923221167296978, 0},
                                   {4.1847604823191613, -0.28519201735549599, 2.2942803602790423}};
static const double PW2_C[4][3] = {{0, 0, 0}, {-4.5885607205580836, 0, 0},
                                   {-4.1847604823191613, 0.28519201735549599, 0},
                                   {-6.3681792001283597, -6.7956209444668367, 2.8700986043310555}};
static const double PW2_E[4] = {0.2777499476479681, -1.4032398951759995, 1.772630127667551, 0.5};
#define PW2_STALE 0.5                /* an accepted error above this with an old Jacobian renews it */
#define PW2_HOLD 1.2                  /* a proposed growth below this keeps the step (and the LU) */

/* The LU of alpha*I - jac in W_AB, factorized only if it is not that one already; false when
 * singular. *known: W_AB is known (in this doStep) to be of jac, at the shift in W_LUSHIFT. */
static bool pw2_lu(const OdeModel *m, const double *jac, double alpha, bool *known)
{
    const int nnz = m->band->nnz;
    double *lujac = W_LUJAC(m), *shift = W_LUSHIFT(m), *ok = W_LUOK(m);
    if (!*known)
        *known = *ok == 1.0 && memcmp(lujac, jac, sizeof(double) * (size_t)nnz) == 0;
    /* a shift within 1e-9 of the LU's (the equal substeps' rounding) keeps the LU: a W-method
     * keeps its order for any approximation of the Jacobian, here J + (shift - alpha) I */
    if (*known && fabs(*shift - alpha) <= 1e-9 * alpha) return true;
    *ok = 0.0;
    *known = false;
    if (!ode_band_factor(m->band, m->nx, jac, alpha, W_AB(m), W_PIV(m))) return false;
    memcpy(lujac, jac, sizeof(double) * (size_t)nnz);
    *shift = alpha;
    *ok = 1.0;
    *known = true;
    return true;
}

/* One ROS34PW2 step of h from x (f = f(x)) into next with the LU of W_AB; returns the weighted
 * error norm (<= 1: accept) or INFINITY when a value is not finite. */
static double pw2_step(const OdeModel *m, const double *x, const double *f0, double h, double tol,
                       double *next)
{
    const int n = m->nx;
    double *u[4] = {W_U(m, 0), W_U(m, 1), W_U(m, 2), W_U(m, 3)};
    double *f = W_K(m, 1), *arg = W_TMP(m), *rhs = W_RHS(m);
    const double hi = 1.0 / h;
    double err = 0.0;
    int s, i, j;
    for (s = 0; s < 4; s++) {
        if (s == 0) memcpy(u[0], f0, sizeof(double) * (size_t)n);
        else {
            for (i = 0; i < n; i++) {
                double a = x[i];
                for (j = 0; j < s; j++) a += PW2_A[s][j] * u[j][i];
                arg[i] = a;
            }
            m->rhs(m->inst, arg, f);
            for (i = 0; i < n; i++) {
                double r = f[i];
                for (j = 0; j < s; j++) r += PW2_C[s][j] * hi * u[j][i];
                u[s][i] = r;
            }
        }
        ode_band_solve(m->band, n, W_AB(m), W_PIV(m), u[s], u[s], rhs);
    }
    for (i = 0; i < n; i++) {
        const double xn = arg[i] + u[3][i];
        const double est = PW2_E[0] * u[0][i] + PW2_E[1] * u[1][i] + PW2_E[2] * u[2][i] + PW2_E[3] * u[3][i];
        const double e = fabs(est) / (tol * (m->scale[i] + fmax(fabs(x[i]), fabs(xn))));
        next[i] = xn;
        if (!(e <= err)) err = e;                   /* NaN propagates */
    }
    return isfinite(err) ? err : INFINITY;
}

/* Equal substeps over the rest of the communication step (the step size repeats, so does the
 * LU; a growth below PW2_HOLD keeps the step); the Jacobian is kept until a step made with an
 * older one is rejected or accepted with an error above PW2_STALE. Step-size factor as RODAS3's
 * (err^(1/3) / 0.9 within [1/5, 5]). (Holding the substeps for the whole communication step
 * instead costs more: the transient after an input change wants short steps, its end long ones.) */
static Status pw2_steps(const OdeModel *m, double span, double dt_max, double tol, double *h_hint)
{
    double *x = m->inst->xs, *save = W_SAVE(m), *next = W_NEXT(m), *f = W_K(m, 0);
    const int nnz = m->band->nnz;
    const size_t bytes = sizeof(double) * (size_t)m->nx;
    /* the Jacobian: the kept one (FMU state) until one is evaluated here, then W_JAC */
    const double *jac = m->keep && m->keep[0] == 1.0 ? m->keep + 1 : NULL;
    bool fresh = false, known = false, refreshed = false;
    double t = 0.0, h = *h_hint > 0.0 ? *h_hint : span, h_min;
    long steps = 0;
    int rejected = 0;
    const bool cross = m->ahead && m->cross;
    const Status begun = stiff_begin(m, span, dt_max, &h_min);
    if (begun != OK) return begun;
    if (ahead_take(m, span, &t)) return OK;
    while (span - t > 1e-12 * span) {
        const double rest = span - t;
        /* equal substeps to the communication point, or (inputs unchanged) the step as proposed */
        const double hs = cross ? (h < dt_max ? h : dt_max) : rest / ceil(rest / (h < dt_max ? h : dt_max) - 1e-9);
        double err, fac;
        if (++steps > ODE_STEPS_MAX || !(hs >= h_min) || rejected > RODAS3_MAX_REJECT) {
            return refuse_stiff_step(m, "ROS34PW2", x, save, bytes, steps > ODE_STEPS_MAX, t, span, hs, tol);
        }
        if (!jac) {                                  /* evaluate the Jacobian at x */
            m->rhs_jac(m->inst, x, f, W_JAC(m));
            jac = W_JAC(m);
            fresh = refreshed = true;
            known = false;
        } else if (!fresh) {
            m->rhs(m->inst, x, f);
        }
        err = all_finite(f, m->nx) && all_finite(jac, nnz) && pw2_lu(m, jac, 1.0 / (hs * PW2_GAMMA), &known)
                  ? pw2_step(m, x, f, hs, tol, next) : INFINITY;
        fac = isfinite(err) ? pow(err, 1.0 / 3.0) / RODAS3_SAFETY : 4.0;
        if (fac < 1.0 / RODAS3_FAC_MAX) fac = 1.0 / RODAS3_FAC_MAX;
        if (fac > 1.0 / RODAS3_FAC_MIN) fac = 1.0 / RODAS3_FAC_MIN;
        if (err <= 1.0) {
            if (rejected && fac < 1.0) fac = 1.0;     /* no growth right after a rejection */
            if (fac < 1.0 && fac > 1.0 / PW2_HOLD) fac = 1.0;
            rejected = 0;
            accept_step(m, cross, x, f, next, hs, span, &t);
            if (!fresh && err > PW2_STALE) jac = NULL;   /* near the limit with an old Jacobian */
            fresh = false;
            h = hs / fac;
        } else if (!fresh) {
            jac = NULL;                               /* retry with a Jacobian at x */
        } else {
            rejected++;
            h = hs / (fac > 2.0 ? fac : 2.0);
        }
    }
    if (m->keep && !jac) {
        m->keep[0] = 0.0;                            /* renew it at the start of the next one */
    } else if (m->keep && refreshed) {
        memcpy(m->keep + 1, jac, sizeof(double) * (size_t)nnz);
        m->keep[0] = 1.0;
    }
    *h_hint = h < dt_max ? h : dt_max;
    return OK;
}

Status ode_integrate(const OdeModel *m, int method, double span, double dt_max, double tol,
                     double *h_hint)
{
    if (method == ODE_RODAS3) return rodas3_steps(m, span, dt_max, tol, h_hint);
    if (method == ODE_ROS34PW2) return pw2_steps(m, span, dt_max, tol, h_hint);
    return fixed_steps(m, method, span, dt_max);
}
