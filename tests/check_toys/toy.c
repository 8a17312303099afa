/* A first-order lag  dy/dt = (k u - y) / T  as an FMI 2.0 or 3.0 co-simulation FMU, written for
 * the tests of `neurocosim check` (tests/test_check.py): well-behaved in every case of the
 * checker by default; each compile-time switch puts in exactly one defect, so the tests can show
 * that the checker reports it in the right case:
 *
 *   BUG_CRASH       NaN inputs accepted, and doStep dereferences NULL when the input is NaN
 *   BUG_HANG        substeps counted by accumulating time: a huge communication step never ends
 *   BUG_ACCEPT_NAN  NaN inputs accepted silently (the overflow check of doStep lets NaN through)
 *   BUG_LEAK        64 KiB allocated in every doStep and never freed
 *   BUG_STOP_TIME   stopTime ignored; deserialized FMU states not checked for finite values
 *
 * gcc -std=c99 -shared -fPIC -fvisibility=hidden -DFMI_VERSION=2|3 [-DBUG_...] -I<fmpy/c-code>
 *     toy.c -o Toy.so -lm
 * Value references (both versions): 0 time, 1 u, 2 y, 3 T, 4 k, 5 y0, 6 dtMax (Real);
 * 7 maxSubsteps (Integer); 8 dy (local); 9 nStates (constant Integer).
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if FMI_VERSION == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif

#define GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
#define S_OK 0
#define S_WARNING 1
#define S_ERROR 3
enum { INSTANTIATED = 1, INITIALIZATION = 2, STEP = 4, TERMINATED = 8 };
enum { VR_TIME, VR_U, VR_Y, VR_T, VR_K, VR_Y0, VR_DTMAX, VR_MAXSUB, VR_DY, VR_NSTATES };
static const char MAGIC[8] = "TOYSTAT";

typedef struct {             /* everything an FMU state holds */
    double time, y, u, T, k, y0, dtMax;
    int32_t maxSub, pad;
} Values;

typedef struct {
    Values v;
    int state, loggingOn, stopDefined;
    double startTime, stopTime;
    char name[128];
#if FMI_VERSION == 2
    fmi2CallbackFunctions cb;
#else
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logMessage;
#endif
} Toy;

static const Values DEFAULTS = {0.0, 0.0, 1.0, 2.0, 1.0, 0.0, 0.01, 100000, 0};

static void say(Toy *t, int status, const char *fmt, ...)
{
    char msg[512], esc[1024];
    va_list ap;
    if (status < S_ERROR && !t->loggingOn) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
#if FMI_VERSION == 2
    size_t j = 0;            /* the FMI 2 message is a printf format: escape '%' */
    for (size_t i = 0; msg[i] && j < sizeof esc - 2; i++) {
        if (msg[i] == '%') esc[j++] = '%';
        esc[j++] = msg[i];
    }
    esc[j] = 0;
    if (t->cb.logger) t->cb.logger(t->cb.componentEnvironment, t->name, (fmi2Status)status,
                                   status >= S_ERROR ? "logStatusError" : "logAll", esc);
#else
    (void)esc;
    if (t->logMessage) t->logMessage(t->env, (fmi3Status)status, status >= S_ERROR ? "logStatusError" : "logAll", msg);
#endif
}

static int in_state(Toy *t, int allowed, const char *fn)
{
    if (!t) return 0;
    if (t->state & allowed) return 1;
    say(t, S_ERROR, "%s must not be called in state %d", fn, t->state);
    return 0;
}

/* ---- the model */
static double derivative(const Values *v) { return (v->k * v->u - v->y) / v->T; }

static int set_real(Toy *t, unsigned vr, double x)
{
    switch (vr) {
    case VR_U:
#if !defined(BUG_CRASH) && !defined(BUG_ACCEPT_NAN)
        if (isnan(x)) { say(t, S_ERROR, "u = NaN refused"); return S_ERROR; }
#endif
        if (isinf(x)) { say(t, S_ERROR, "u = %g refused (not finite)", x); return S_ERROR; }
        t->v.u = x;
        return S_OK;
    case VR_K:
        if (!isfinite(x)) { say(t, S_ERROR, "k = %g refused (not finite)", x); return S_ERROR; }
        t->v.k = x;
        return S_OK;
    case VR_T: case VR_Y0: case VR_DTMAX:
        if (!(t->state & (INSTANTIATED | INITIALIZATION))) {
            say(t, S_ERROR, "fixed parameter (vr %u) cannot be set after initialization", vr);
            return S_ERROR;
        }
        if (!isfinite(x) || (vr == VR_T && (x < 1e-3 || x > 1e6)) || (vr == VR_DTMAX && (x < 1e-9 || x > 1.0))) {
            say(t, S_ERROR, "parameter vr %u = %g refused (not finite or out of range)", vr, x);
            return S_ERROR;
        }
        if (vr == VR_T) t->v.T = x; else if (vr == VR_Y0) t->v.y0 = x; else t->v.dtMax = x;
        return S_OK;
    default:
        say(t, S_ERROR, "variable vr %u cannot be set", vr);
        return S_ERROR;
    }
}

static int get_real(Toy *t, unsigned vr, double *x)
{
    Values v = t->v;
    if (t->state == INITIALIZATION) v.y = v.y0;
    switch (vr) {
    case VR_TIME: *x = v.time; return S_OK;
    case VR_U: *x = v.u; return S_OK;
    case VR_Y: *x = v.y; return S_OK;
    case VR_T: *x = v.T; return S_OK;
    case VR_K: *x = v.k; return S_OK;
    case VR_Y0: *x = v.y0; return S_OK;
    case VR_DTMAX: *x = v.dtMax; return S_OK;
    case VR_DY: *x = derivative(&v); return S_OK;
    default: say(t, S_ERROR, "no Real variable with vr %u", vr); return S_ERROR;
    }
}

static int set_int(Toy *t, unsigned vr, int32_t x)
{
    if (vr != VR_MAXSUB) { say(t, S_ERROR, "Integer vr %u cannot be set", vr); return S_ERROR; }
    if (!(t->state & (INSTANTIATED | INITIALIZATION))) { say(t, S_ERROR, "maxSubsteps is fixed"); return S_ERROR; }
    if (x < 1 || x > 10000000) { say(t, S_ERROR, "maxSubsteps = %d out of [1, 10000000]", (int)x); return S_ERROR; }
    t->v.maxSub = x;
    return S_OK;
}

static int get_int(Toy *t, unsigned vr, int32_t *x)
{
    if (vr == VR_MAXSUB) { *x = t->v.maxSub; return S_OK; }
    if (vr == VR_NSTATES) { *x = 1; return S_OK; }
    say(t, S_ERROR, "no Integer variable with vr %u", vr);
    return S_ERROR;
}

static int get_values(Toy *t, const unsigned vr[], size_t n, void *out, int integer, const char *fn)
{
    if (!in_state(t, INITIALIZATION | STEP | TERMINATED, fn)) return S_ERROR;
    if (n > 0 && (!vr || !out)) { say(t, S_ERROR, "%s: NULL argument", fn); return S_ERROR; }
    for (size_t i = 0; i < n; i++) {
        int s = integer ? get_int(t, vr[i], (int32_t *)out + i) : get_real(t, vr[i], (double *)out + i);
        if (s != S_OK) return s;
    }
    return S_OK;
}

static int set_values(Toy *t, const unsigned vr[], size_t n, const void *in, int integer, const char *fn)
{
    if (!in_state(t, INSTANTIATED | INITIALIZATION | STEP, fn)) return S_ERROR;
    if (n > 0 && (!vr || !in)) { say(t, S_ERROR, "%s: NULL argument", fn); return S_ERROR; }
    for (size_t i = 0; i < n; i++) {
        int s = integer ? set_int(t, vr[i], ((const int32_t *)in)[i]) : set_real(t, vr[i], ((const double *)in)[i]);
        if (s != S_OK) return s;
    }
    return S_OK;
}

static int no_values(Toy *t, size_t n, const char *fn)
{
    if (!in_state(t, INSTANTIATED | INITIALIZATION | STEP | TERMINATED, fn)) return S_ERROR;
    if (n == 0) return S_OK;
    say(t, S_ERROR, "%s: the FMU has no variables of this type", fn);
    return S_ERROR;
}

static int unsupported(Toy *t, const char *fn)
{
    if (t) say(t, S_ERROR, "%s is not supported", fn);
    return S_ERROR;
}

static Toy *make(const char *name, const char *guid, int loggingOn)
{
    if (!guid || strcmp(guid, GUID) != 0) return NULL;
    Toy *t = calloc(1, sizeof(Toy));
    if (!t) return NULL;
    t->v = DEFAULTS;
    t->state = INSTANTIATED;
    t->loggingOn = loggingOn;
    snprintf(t->name, sizeof t->name, "%s", name ? name : "toy");
    return t;
}

static int enter_init(Toy *t, double start, int stopDefined, double stop)
{
    if (!in_state(t, INSTANTIATED, "EnterInitializationMode")) return S_ERROR;
    if (!isfinite(start) || (stopDefined && !(stop >= start))) {
        say(t, S_ERROR, "startTime = %g, stopTime = %g refused", start, stop);
        return S_ERROR;
    }
    t->startTime = start;
    t->stopDefined = stopDefined;
    t->stopTime = stop;
    t->state = INITIALIZATION;
    return S_OK;
}

static int exit_init(Toy *t)
{
    if (!in_state(t, INITIALIZATION, "ExitInitializationMode")) return S_ERROR;
    t->v.y = t->v.y0;
    t->v.time = t->startTime;
    t->state = STEP;
    return S_OK;
}

static int do_step(Toy *t, double tc, double h)
{
    if (!in_state(t, STEP, "DoStep")) return S_ERROR;
    if (!(h > 0) || !isfinite(h)) {
        say(t, S_ERROR, "communicationStepSize = %g must be finite and > 0", h);
        return S_ERROR;
    }
    if (!isfinite(tc) || fabs(tc - t->v.time) > 1e-9 * fmax(1.0, fabs(t->v.time))) {
        say(t, S_ERROR, "currentCommunicationPoint = %.17g, expected %.17g", tc, t->v.time);
        return S_ERROR;
    }
#ifndef BUG_STOP_TIME
    if (t->stopDefined && tc + h > t->stopTime + 1e-9 * fmax(1.0, fabs(t->stopTime))) {
        say(t, S_ERROR, "doStep to %.17g past stopTime = %.17g", tc + h, t->stopTime);
        return S_ERROR;
    }
#endif
#ifdef BUG_CRASH
    if (isnan(t->v.u)) *(volatile double *)NULL = 0.0;
#endif
#ifdef BUG_LEAK
    char *lost = malloc(64 * 1024);
    if (lost) memset(lost, 1, 64 * 1024);
#endif
    Values v = t->v;
#ifdef BUG_HANG
    for (double done = 0; done < h; done += v.dtMax)
        v.y += fmin(v.dtMax, h - done) * derivative(&v);
#else
    double n = ceil(h / v.dtMax);
    if (n > v.maxSub) {
        say(t, S_ERROR, "doStep h = %g needs %g substeps > maxSubsteps = %d", h, n, (int)v.maxSub);
        return S_ERROR;
    }
    for (long i = 0; i < (long)n; i++) v.y += h / n * derivative(&v);
#endif
#ifdef BUG_ACCEPT_NAN
    if (isinf(v.y)) {
#else
    if (!isfinite(v.y)) {
#endif
        say(t, S_ERROR, "doStep from t = %g: the state would become %g (refused, state kept)", tc, v.y);
        return S_ERROR;
    }
    v.time = tc + h;
    t->v = v;
    return S_OK;
}

static int terminate(Toy *t)
{
    if (!in_state(t, STEP, "Terminate")) return S_ERROR;
    t->state = TERMINATED;
    return S_OK;
}

static int reset(Toy *t)
{
    if (!t) return S_ERROR;
    t->v = DEFAULTS;
    t->state = INSTANTIATED;
    t->stopDefined = 0;
    return S_OK;
}

/* ---- FMU state */
static int get_state(Toy *t, void **state)
{
    if (!in_state(t, INITIALIZATION | STEP | TERMINATED, "GetFMUState")) return S_ERROR;
    if (!state) return unsupported(t, "GetFMUState with NULL");
    if (!*state && !(*state = malloc(sizeof(Values)))) return S_ERROR;
    memcpy(*state, &t->v, sizeof(Values));
    return S_OK;
}

static int set_state(Toy *t, void *state)
{
    if (!in_state(t, INITIALIZATION | STEP | TERMINATED, "SetFMUState")) return S_ERROR;
    if (!state) { say(t, S_ERROR, "SetFMUState: NULL state"); return S_ERROR; }
    memcpy(&t->v, state, sizeof(Values));
    return S_OK;
}

static int free_state(Toy *t, void **state)
{
    if (!t) return S_ERROR;
    if (state && *state) {
        free(*state);
        *state = NULL;
    }
    return S_OK;
}

static size_t state_size(void) { return sizeof MAGIC + sizeof(Values); }

static int serialize(Toy *t, void *state, char *bytes, size_t size)
{
    if (!state || !bytes || size != state_size()) {
        say(t, S_ERROR, "SerializeFMUState: bad arguments");
        return S_ERROR;
    }
    memcpy(bytes, MAGIC, sizeof MAGIC);
    memcpy(bytes + sizeof MAGIC, state, sizeof(Values));
    return S_OK;
}

static int deserialize(Toy *t, const char *bytes, size_t size, void **state)
{
    Values v;
    if (!bytes || !state || size != state_size() || memcmp(bytes, MAGIC, sizeof MAGIC) != 0) {
        say(t, S_ERROR, "DeserializeFMUState: not a serialized state of this FMU (%zu bytes)", size);
        return S_ERROR;
    }
    memcpy(&v, bytes + sizeof MAGIC, sizeof v);
#ifndef BUG_STOP_TIME
    if (!isfinite(v.time) || !isfinite(v.y) || !isfinite(v.u) || !isfinite(v.k) || !(v.T >= 1e-3 && v.T <= 1e6)
        || !(v.dtMax >= 1e-9 && v.dtMax <= 1.0) || v.maxSub < 1) {
        say(t, S_ERROR, "DeserializeFMUState: values out of range (time = %g)", v.time);
        return S_ERROR;
    }
#endif
    if (!*state && !(*state = malloc(sizeof(Values)))) return S_ERROR;
    memcpy(*state, &v, sizeof v);
    return S_OK;
}

#if FMI_VERSION == 2
/* ================================================================ FMI 2.0 */
#define T2 ((Toy *)c)
#define R(s) ((fmi2Status)(s))

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)n; (void)cat;
    if (!c) return fmi2Error;
    T2->loggingOn = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)resources; (void)visible;
    if (!cb || !cb->logger) return NULL;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: wrong GUID or not co-simulation");
        return NULL;
    }
    Toy *t = make(name, guid, loggingOn);
    if (t) t->cb = *cb;
    return t;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop)
{
    (void)tolDef; (void)tol;
    if (!in_state(T2, INSTANTIATED, "fmi2SetupExperiment")) return fmi2Error;
    if (!isfinite(start) || (stopDef && !(stop >= start))) {
        say(T2, S_ERROR, "fmi2SetupExperiment: startTime = %g, stopTime = %g refused", start, stop);
        return fmi2Error;
    }
    T2->startTime = start;
    T2->stopDefined = stopDef;
    T2->stopTime = stop;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return c ? R(enter_init(T2, T2->startTime, T2->stopDefined, T2->stopTime)) : fmi2Error;
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return R(exit_init(T2)); }
fmi2Status fmi2Terminate(fmi2Component c) { return R(terminate(T2)); }
fmi2Status fmi2Reset(fmi2Component c) { return R(reset(T2)); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    return R(get_values(T2, vr, n, v, 0, "fmi2GetReal"));
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    return R(get_values(T2, vr, n, v, 1, "fmi2GetInteger"));
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)vr; (void)v;
    return R(no_values(T2, n, "fmi2GetBoolean"));
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)vr; (void)v;
    return R(no_values(T2, n, "fmi2GetString"));
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    return R(set_values(T2, vr, n, v, 0, "fmi2SetReal"));
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    return R(set_values(T2, vr, n, v, 1, "fmi2SetInteger"));
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)vr; (void)v;
    return R(no_values(T2, n, "fmi2SetBoolean"));
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)vr; (void)v;
    return R(no_values(T2, n, "fmi2SetString"));
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return R(get_state(T2, s)); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return R(set_state(T2, s)); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return R(free_state(T2, s)); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    (void)s;
    if (!c || !size) return fmi2Error;
    *size = state_size();
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size)
{
    return c ? R(serialize(T2, s, b, size)) : fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s)
{
    return c ? R(deserialize(T2, b, size, s)) : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return R(unsupported(T2, "fmi2GetDirectionalDerivative"));
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    (void)vr; (void)n; (void)order; (void)v;
    return R(unsupported(T2, "fmi2SetRealInputDerivatives"));
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{
    (void)vr; (void)n; (void)order; (void)v;
    return R(unsupported(T2, "fmi2GetRealOutputDerivatives"));
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    (void)noSetPrior;
    return c ? R(do_step(T2, t, h)) : fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return R(unsupported(T2, "fmi2CancelStep")); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{
    (void)k; (void)v;
    return R(unsupported(T2, "fmi2GetStatus"));
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{
    (void)k; (void)v;
    return R(unsupported(T2, "fmi2GetRealStatus"));
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{
    (void)k; (void)v;
    return R(unsupported(T2, "fmi2GetIntegerStatus"));
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    (void)k; (void)v;
    return R(unsupported(T2, "fmi2GetBooleanStatus"));
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{
    (void)k; (void)v;
    return R(unsupported(T2, "fmi2GetStringStatus"));
}

#else
/* ================================================================ FMI 3.0 */
#define T3 ((Toy *)instance)
#define R(s) ((fmi3Status)(s))

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String cat[])
{
    (void)n; (void)cat;
    if (!instance) return fmi3Error;
    T3->loggingOn = on;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference req[], size_t nReq,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback update)
{
    (void)resources; (void)visible; (void)earlyReturnAllowed; (void)req; (void)nReq; (void)update;
    if (eventModeUsed || !token || strcmp(token, GUID) != 0) {
        if (logMessage) logMessage(env, fmi3Error, "logStatusError", "wrong instantiationToken or eventModeUsed");
        return NULL;
    }
    Toy *t = make(name, token, loggingOn);
    if (t) {
        t->env = env;
        t->logMessage = logMessage;
    }
    return t;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDef, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDef, fmi3Float64 stop)
{
    (void)tolDef; (void)tol;
    return R(enter_init(T3, start, stopDef, stop));
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { return R(exit_init(T3)); }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return R(unsupported(T3, "fmi3EnterEventMode")); }
fmi3Status fmi3Terminate(fmi3Instance instance) { return R(terminate(T3)); }
fmi3Status fmi3Reset(fmi3Instance instance) { return R(reset(T3)); }

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv)
{
    if (nv != n) return R(unsupported(T3, "fmi3GetFloat64 with arrays"));
    return R(get_values(T3, vr, n, v, 0, "fmi3GetFloat64"));
}
fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                          size_t nv)
{
    if (nv != n) return R(unsupported(T3, "fmi3SetFloat64 with arrays"));
    return R(set_values(T3, vr, n, v, 0, "fmi3SetFloat64"));
}
fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv)
{
    if (nv != n) return R(unsupported(T3, "fmi3GetInt32 with arrays"));
    return R(get_values(T3, vr, n, v, 1, "fmi3GetInt32"));
}
fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv)
{
    if (nv != n) return R(unsupported(T3, "fmi3SetInt32 with arrays"));
    return R(set_values(T3, vr, n, v, 1, "fmi3SetInt32"));
}

/* the types the toy has no variables of */
#define NONE_GET(Type, CType)                                                                            \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, CType v[], \
                             size_t nv)                                                                  \
    {                                                                                                    \
        (void)vr; (void)v; (void)nv;                                                                     \
        return R(no_values(T3, n, "fmi3Get" #Type));                                                     \
    }
#define NONE_SET(Type, CType)                                                                            \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,             \
                             const CType v[], size_t nv)                                                 \
    {                                                                                                    \
        (void)vr; (void)v; (void)nv;                                                                     \
        return R(no_values(T3, n, "fmi3Set" #Type));                                                     \
    }
#define NONE(Type, CType) NONE_GET(Type, CType) NONE_SET(Type, CType)
NONE(Float32, fmi3Float32)
NONE(Int8, fmi3Int8)
NONE(UInt8, fmi3UInt8)
NONE(Int16, fmi3Int16)
NONE(UInt16, fmi3UInt16)
NONE(UInt32, fmi3UInt32)
NONE(Int64, fmi3Int64)
NONE(UInt64, fmi3UInt64)
NONE(Boolean, fmi3Boolean)
NONE(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary v[], size_t nv)
{
    (void)vr; (void)sizes; (void)v; (void)nv;
    return R(no_values(T3, n, "fmi3GetBinary"));
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv)
{
    (void)vr; (void)sizes; (void)v; (void)nv;
    return R(no_values(T3, n, "fmi3SetBinary"));
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{
    (void)vr; (void)v;
    return R(no_values(T3, n, "fmi3GetClock"));
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[])
{
    (void)vr; (void)v;
    return R(no_values(T3, n, "fmi3SetClock"));
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n)
{
    (void)vr; (void)n;
    return R(unsupported(T3, "fmi3GetNumberOfVariableDependencies"));
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dep, size_t ed[],
                                       fmi3ValueReference ind[], size_t ei[], fmi3DependencyKind kinds[], size_t n)
{
    (void)dep; (void)ed; (void)ind; (void)ei; (void)kinds; (void)n;
    return R(unsupported(T3, "fmi3GetVariableDependencies"));
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) { return R(get_state(T3, s)); }
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) { return R(set_state(T3, s)); }
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s) { return R(free_state(T3, s)); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *size)
{
    (void)s;
    if (!instance || !size) return fmi3Error;
    *size = state_size();
    return fmi3OK;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte b[], size_t size)
{
    return instance ? R(serialize(T3, s, (char *)b, size)) : fmi3Error;
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte b[], size_t size, fmi3FMUState *s)
{
    return instance ? R(deserialize(T3, (const char *)b, size, s)) : fmi3Error;
}

#define NO_DERIVATIVE(Name)                                                                              \
    fmi3Status fmi3##Name(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,                \
                          const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t ns,  \
                          fmi3Float64 sens[], size_t nsens)                                              \
    {                                                                                                    \
        (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;             \
        return R(unsupported(T3, "fmi3" #Name));                                                         \
    }
NO_DERIVATIVE(GetDirectionalDerivative)
NO_DERIVATIVE(GetAdjointDerivative)

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return R(unsupported(T3, "fmi3EnterConfigurationMode"));
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { return R(unsupported(T3, "fmi3ExitConfigurationMode")); }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 iv[], fmi3IntervalQualifier q[])
{
    (void)vr; (void)n; (void)iv; (void)q;
    return R(unsupported(T3, "fmi3GetIntervalDecimal"));
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 c[], fmi3UInt64 r[], fmi3IntervalQualifier q[])
{
    (void)vr; (void)n; (void)c; (void)r; (void)q;
    return R(unsupported(T3, "fmi3GetIntervalFraction"));
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[])
{
    (void)vr; (void)n; (void)s;
    return R(unsupported(T3, "fmi3GetShiftDecimal"));
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],
                                fmi3UInt64 r[])
{
    (void)vr; (void)n; (void)c; (void)r;
    return R(unsupported(T3, "fmi3GetShiftFraction"));
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 iv[])
{
    (void)vr; (void)n; (void)iv;
    return R(unsupported(T3, "fmi3SetIntervalDecimal"));
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 c[], const fmi3UInt64 r[])
{
    (void)vr; (void)n; (void)c; (void)r;
    return R(unsupported(T3, "fmi3SetIntervalFraction"));
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[])
{
    (void)vr; (void)n; (void)s;
    return R(unsupported(T3, "fmi3SetShiftDecimal"));
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 c[], const fmi3UInt64 r[])
{
    (void)vr; (void)n; (void)c; (void)r;
    return R(unsupported(T3, "fmi3SetShiftFraction"));
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return R(unsupported(T3, "fmi3EvaluateDiscreteStates"));
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c,
                                    fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f)
{
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f;
    return R(unsupported(T3, "fmi3UpdateDiscreteStates"));
}
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return R(unsupported(T3, "fmi3EnterStepMode (no event mode)")); }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 o[], fmi3Float64 v[], size_t nv)
{
    (void)vr; (void)n; (void)o; (void)v; (void)nv;
    return R(unsupported(T3, "fmi3GetOutputDerivatives"));
}
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetPrior;
    if (!instance) return fmi3Error;
    int s = do_step(T3, t, h);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = T3->v.time;
    return R(s);
}
#endif
