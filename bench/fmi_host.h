/* What the benchmark's C hosts (chost.c, replay.c) share: fatal errors, symbol lookup, status
 * checks, the FMI 2 / 3 loggers (they print errors only), a monotonic clock and the timed
 * master step. A host defines
 * HOST_NAME and includes this after the FMI headers; `lib` is the FMU's dlopen handle. */
#ifndef BENCH_FMI_HOST_H
#define BENCH_FMI_HOST_H

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static void *lib;

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, HOST_NAME ": ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
    exit(2);
}

static void *sym(const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) die("symbol %s not found: %s", name, dlerror());
    return p;
}

static void check(int status, const char *what)
{
    if (status > 1) die("%s returned status %d", what, status);   /* > Warning (same in 2 and 3) */
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    (void)env;
    /* the message is a printf format in FMI 2; our FMUs escape '%', so print it verbatim */
    if (status > fmi2Warning)
        fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "?", (int)status, category ? category : "",
                message ? message : "");
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message)
{
    (void)env;
    if (status > fmi3Warning)
        fprintf(stderr, "[fmi3] %d %s: %s\n", (int)status, category ? category : "", message ? message : "");
}

static fmi2CallbackFunctions callbacks2 = {logger2, calloc, free, NULL, NULL};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* set the inputs -> doStep(t, h) -> get the outputs, the loop both hosts time */
typedef struct {
    int fmi;                           /* 2 or 3 */
    void *comp;                        /* fmi2Component or fmi3Instance */
    fmi2SetRealTYPE *f2SetReal;
    fmi2DoStepTYPE *f2DoStep;
    fmi2GetRealTYPE *f2GetReal;
    fmi3SetFloat64TYPE *f3SetFloat64;
    fmi3DoStepTYPE *f3DoStep;
    fmi3GetFloat64TYPE *f3GetFloat64;
} Stepper;

static Stepper stepper(int fmi, void *comp)
{
    Stepper s = {fmi, comp, NULL, NULL, NULL, NULL, NULL, NULL};
    if (fmi == 2) {
        s.f2SetReal = (fmi2SetRealTYPE *)sym("fmi2SetReal");
        s.f2DoStep = (fmi2DoStepTYPE *)sym("fmi2DoStep");
        s.f2GetReal = (fmi2GetRealTYPE *)sym("fmi2GetReal");
    } else {
        s.f3SetFloat64 = (fmi3SetFloat64TYPE *)sym("fmi3SetFloat64");
        s.f3DoStep = (fmi3DoStepTYPE *)sym("fmi3DoStep");
        s.f3GetFloat64 = (fmi3GetFloat64TYPE *)sym("fmi3GetFloat64");
    }
    return s;
}

static void master_step(const Stepper *s, double t, double h, const unsigned *vr_in, unsigned nin,
                        const double *u, const unsigned *vr_out, unsigned nout, double *y)
{
    if (s->fmi == 2) {
        check(s->f2SetReal(s->comp, vr_in, nin, u), "fmi2SetReal");
        check(s->f2DoStep(s->comp, t, h, fmi2True), "fmi2DoStep");
        check(s->f2GetReal(s->comp, vr_out, nout, y), "fmi2GetReal");
    } else {
        fmi3Boolean event, term, early;
        fmi3Float64 last;
        check(s->f3SetFloat64(s->comp, vr_in, nin, u, nin), "fmi3SetFloat64");
        check(s->f3DoStep(s->comp, t, h, fmi3True, &event, &term, &early, &last), "fmi3DoStep");
        check(s->f3GetFloat64(s->comp, vr_out, nout, y, nout), "fmi3GetFloat64");
    }
}

#endif
