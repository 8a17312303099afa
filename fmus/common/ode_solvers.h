/* The internal integrators of the plant FMUs (column.c, motor.c, chemostat.c), shared over a
 * model's generated right-hand side:
 *
 *  1 explicit Euler and 2 classical RK4 with fixed substeps: a communication step of `span`
 *    (model time units) is split into the fewest equal substeps no longer than `dt_max`;
 *  3 RODAS3, a linearly implicit (Rosenbrock) method for stiff systems: order 3, four stages,
 *    stiffly accurate and L-stable, with an embedded order-2 solution for the step-size control
 *    (Sandu, Verwer, Blom, Spee, Carmichael, Potra: "Benchmarking stiff ODE solvers for
 *    atmospheric chemistry problems II: Rosenbrock solvers", Atmos. Environ. 31, 1997; in the
 *    form of Hairer & Wanner, Solving ODEs II, Sect. IV.7). Its linear systems
 *    (I/(h*gamma) - J) k = r are solved with the model's sparse Jacobian in a band LU;
 *  4 ROS34PW2, a Rosenbrock-W method (Rang & Angermann, "New Rosenbrock W-methods of order 3 for
 *    partial differential algebraic equations of index 1", BIT 45, 2005): order 3 for any
 *    approximation of the Jacobian, four stages, stiffly accurate and L-stable, embedded order 2.
 *    It keeps its Jacobian and LU over steps and communication steps (equal substeps per
 *    communication step, so the step size, hence the LU, repeats) and re-evaluates the Jacobian
 *    only when a step with an old one is rejected or accepted with an error above half the
 *    tolerance. The kept Jacobian is part of the FMU state when
 *    the model gives it room (OdeModel.keep), so roll-back reproduces the run bit for bit.
 *
 * Steps past the communication point (3, 4; OdeModel.ahead and .cross): while the inputs stay
 * what they were at the previous communication point, a stiff method's last step of a doStep may
 * end beyond it. The state at the communication point is then the cubic Hermite interpolant of the
 * step's ends and slopes, and the pending step is kept (in the FMU state) for the next doSteps,
 * which interpolate in it without stepping, until one reaches its end and steps on from there.
 * Inputs that change discard it: the run then steps to every communication point as without it,
 * so a closed loop whose inputs change at every communication point is stepped exactly as before.
 * (With constant inputs the communication step no longer bounds the step: an open-loop step test
 * costs about one output evaluation per communication step, bench/plants.py.)
 *
 * Every method refuses a step it cannot do (too many internal steps, non-finite states, a step
 * size that collapses) with an Error log message and leaves the state as it was at the start
 * of the communication step.
 *
 * The linear systems may be extended by algebraic unknowns a with residuals F(x, a) = 0 whose
 * solution a(x) the right-hand side computes by recursion (the column's bottom-up vapour
 * recursions): the Jacobian of [-f(x, a); F(x, a)] in (x, a) is then sparse and banded, and
 *     [ alpha*I - f_x   -f_a ] [k]   [r]
 *     [      F_x         F_a ] [w] = [0]
 * gives k = (alpha*I - J)^-1 r for the ODE Jacobian J = f_x - f_a F_a^-1 F_x, which is dense.
 * The generator (python/neurocosim/fmubuild/plant_codegen.py) orders the unknowns for a narrow
 * band and writes the layout below into <stem>_band.h.
 */
#ifndef NEUROCOSIM_ODE_SOLVERS_H
#define NEUROCOSIM_ODE_SOLVERS_H

#include "model.h"

enum { ODE_EULER = 1, ODE_RK4 = 2, ODE_RODAS3 = 3, ODE_ROS34PW2 = 4 };

/* the linearly implicit methods, with error-controlled steps up to dtMaxStiff */
#define ODE_IS_STIFF(method) ((method) == ODE_RODAS3 || (method) == ODE_ROS34PW2)

#define ODE_STEPS_MAX 100000000L       /* internal steps per doStep (any method) */

/* Band storage of the extended matrix (LAPACK's dgbtrf layout, column-major, leading
 * dimension 2*kl + ku + 1, kl rows of fill on top) and where each Jacobian nonzero goes. */
typedef struct {
    int ne;              /* unknowns: states + algebraic unknowns */
    int kl, ku;          /* lower and upper bandwidth in the generator's ordering */
    int nnz;             /* Jacobian nonzeros, in the order of the generated function's output */
    const int *pos;      /* band storage index of each nonzero */
    const int *diag;     /* band storage index of the diagonal entry of state i (i < nx) */
    const int *row;      /* row of state i in the band ordering */
} OdeBand;

/* A model as the integrators see it. Time and the step are in the model's units. */
typedef struct {
    ModelInstance *inst;
    int nx;
    /* dx = f(x) at the current inputs */
    void (*rhs)(ModelInstance *inst, const double *x, double *dx);
    /* dx = f(x) and the nonzeros of the Jacobian of [-f; F] (see above), RODAS3 only */
    void (*rhs_jac)(ModelInstance *inst, const double *x, double *dx, double *jac);
    /* project an accepted state into the model's domain (e.g. clip mole fractions); may be NULL */
    void (*project)(ModelInstance *inst, double *x);
    const OdeBand *band;     /* RODAS3 only */
    const double *scale;     /* RODAS3: absolute scale of each state in the error norm */
    const char *unit;        /* time unit for messages, e.g. "h" */
    double *work;            /* ODE_WORK(nx, band) doubles */
    /* ROS34PW2: ODE_KEEP(nnz) doubles of the FMU state for its Jacobian over communication steps
     * (keep[0] = 1 when keep + 1 holds one; zeroed by a reset); NULL (ode_model's default): the
     * Jacobian is evaluated anew at the start of every communication step */
    double *keep;
    /* RODAS3, ROS34PW2: ODE_AHEAD(nx) doubles of the FMU state for a step pending past the
     * communication point (zeroed by a reset), or NULL (ode_model's default): every doStep ends
     * its last step at the communication point */
    double *ahead;
    /* the inputs are the ones of the previous communication step, so a pending step holds and the
     * last step may end past the communication point (the model decides; ode_model: false) */
    bool cross;
} OdeModel;

#define ODE_KEEP(nnz) ((nnz) + 1)
/* ahead[0] 1 while a step is pending, [1] its length, [2] how far it reaches past the current
 * communication point, then its start x0 and slope f(x0), its end x1 and slope f(x1) */
#define ODE_AHEAD(nx) (4 * (nx) + 3)

/* The OdeModel of a model file (rhs_jac, band, scale: NULL for the explicit methods only). */
OdeModel ode_model(ModelInstance *inst, int nx, void (*rhs)(ModelInstance *, const double *, double *),
                   void (*rhs_jac)(ModelInstance *, const double *, double *, double *),
                   void (*project)(ModelInstance *, double *), const OdeBand *band, const double *scale,
                   const char *unit, double *work);

/* Work space of the integrators (doubles): explicit methods 7 nx; RODAS3 and ROS34PW2
 * additionally the four stage vectors and the linear system (Jacobian values, band matrix,
 * pivots, right-hand side), and what the LU in it was factorized from (the Jacobian values, the
 * diagonal shift, a flag). The Python builders compute the same number
 * (plant_codegen.ode_work_size). */
#define ODE_WORK_BAND(nx, ne, kl, ku, nnz) \
    (7 * (nx) + 4 * (nx) + (nnz) + (2 * (kl) + (ku) + 1) * (ne) + 2 * (ne) + (nnz) + 2)
#define ODE_WORK_EXPLICIT(nx) (7 * (nx))

/* Integrate the state inst->xs[0..nx) over `span` model time units with `method`:
 * explicit methods in ceil(span/dt_max - 1e-9) equal substeps; RODAS3 with the error
 * tolerance `tol` (the largest error of a step over the states, each relative to tol times
 * its scale + |x|) and steps of at most dt_max, starting with the step size *h_hint (a value
 * <= 0: the whole span), which it sets to the step size proposed after its first step (what the
 * next call, after the next change of the inputs, starts with); ROS34PW2 likewise, with equal
 * substeps per communication step, and *h_hint set to its last proposed step. On an Error the
 * state is restored and *h_hint left unchanged. */
Status ode_integrate(const OdeModel *m, int method, double span, double dt_max, double tol,
                     double *h_hint);

/* d = (alpha*I - J(x))^-1 r with the Jacobian at x (the implicit-Euler / Newton direction of a
 * steady-state solve, alpha = 1/dt); false when the system is singular. Uses the
 * work space of m; r and d must lie outside it. */
bool ode_solve_linearized(const OdeModel *m, const double *x, double alpha, const double *r, double *d);

/* alpha*I - J (J from the Jacobian values `jac`) into band storage and LU-factorized with
 * partial pivoting; false when singular. */
bool ode_band_factor(const OdeBand *b, int nx, const double *jac, double alpha, double *ab,
                     double *piv);
/* Solve (alpha*I - J) k = r with a factorization of ode_band_factor; rhs is ne doubles of
 * scratch; r and k may be the same array. */
void ode_band_solve(const OdeBand *b, int nx, const double *ab, const double *piv, const double *r,
                    double *k, double *rhs);

#endif
