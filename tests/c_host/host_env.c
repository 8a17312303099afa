/* Minimal FMI 2.0 / 3.0 co-simulation host for memory checking (ASan/UBSan build, valgrind) of
 * FMUs with any interface: the environment blocks (Disturbances, Instruments, Schedule) and the
 * controllers (GMC_NN_*, PI_FF).
 * Compile with -DFMI_VERSION=2 or -DFMI_VERSION=3.
 *
 *   host_env <binary.so> <guid/instantiationToken> <resource location> <real vrs> <settable real vrs>
 *            [<vr>=<value>,...] [<Boolean vr>=<0|1>,...] [<time scale>]
 *
 * <real vrs>: comma-separated value references of Real variables to read (outputs, locals);
 * <settable real vrs>: Real inputs/parameters that must refuse NaN (before initialization);
 * the optional arguments: Real values, then Boolean values, set before every initialization, then
 * a factor on every step size (default 1: steps of 60 s and 1000 s, one of a day; the motor drive
 * with its 0.1-ms internal steps runs the scenario at 1/2400). The scenario: two instances
 * stepped interleaved (equal to one alone), short and long steps, an absurd step refused,
 * FMU state get/set/serialize/deserialize replays exactly, reset + re-initialization replays,
 * NaN refused, terminate/free. Exit code 0 = all checks passed, else the number of failures
 * (each printed as "FAIL: ...").
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if FMI_VERSION == 2
#include "fmi2FunctionTypes.h"
#else
#include "fmi3FunctionTypes.h"
#endif

static int g_failures = 0, g_checks = 0;

#define CHECK(cond, ...)                                                      \
    do {                                                                      \
        g_checks++;                                                           \
        if (!(cond)) {                                                        \
            g_failures++;                                                     \
            printf("FAIL (%s:%d): ", __FILE__, __LINE__);                     \
            printf(__VA_ARGS__);                                              \
            printf("\n");                                                     \
            fflush(stdout);                                                   \
        }                                                                     \
    } while (0)

#define MAXVR 4096
static unsigned g_out[MAXVR], g_set[MAXVR], g_start_vr[MAXVR], g_bool_vr[MAXVR];
static double g_start[MAXVR], g_bool[MAXVR];
static size_t g_nout = 0, g_nset = 0, g_nstart = 0, g_nbool = 0;
static const char *g_guid, *g_resources;

static size_t parse_list(const char *s, unsigned *out)
{
    size_t n = 0;
    while (*s && n < MAXVR) {
        char *end;
        unsigned long v = strtoul(s, &end, 10);
        if (end == s) break;
        out[n++] = (unsigned)v;
        s = *end == ',' ? end + 1 : end;
    }
    return n;
}

/* "vr=value,vr=value" */
static size_t parse_assignments(const char *s, unsigned *vr, double *value)
{
    size_t n = 0;
    while (*s && n < MAXVR) {
        char *end;
        vr[n] = (unsigned)strtoul(s, &end, 10);
        if (end == s || *end != '=') break;
        s = end + 1;
        value[n] = strtod(s, &end);
        if (end == s) break;
        n++;
        s = *end == ',' ? end + 1 : end;
    }
    return n;
}

static void *need_symbol(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) {
        printf("FAIL: symbol %s not exported: %s\n", name, dlerror());
        g_failures++;
    }
    return p;
}

/* ---- the version layer ----------------------------------------------------------------- */
#if FMI_VERSION == 2
typedef fmi2Component Inst;
typedef fmi2FMUstate State;
#define ST_OK fmi2OK
#define ST_WARNING fmi2Warning
#define ST_ERROR fmi2Error
static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enterInit;
    fmi2ExitInitializationModeTYPE *exitInit;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *getReal;
    fmi2SetRealTYPE *setReal;
    fmi2SetBooleanTYPE *setBool;
    fmi2GetFMUstateTYPE *getState;
    fmi2SetFMUstateTYPE *setState;
    fmi2FreeFMUstateTYPE *freeState;
    fmi2SerializedFMUstateSizeTYPE *serialSize;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2DoStepTYPE *doStep;
} api;
#define LOAD(field, name) api.field = (name##TYPE *)need_symbol(lib, #name)

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    printf("  log [%s|%d|%s] %s\n", name ? name : "?", (int)status, category ? category : "?",
           message ? message : "(NULL)");
}
static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static int load(void *lib)
{
    LOAD(instantiate, fmi2Instantiate); LOAD(freeInstance, fmi2FreeInstance);
    LOAD(setup, fmi2SetupExperiment); LOAD(enterInit, fmi2EnterInitializationMode);
    LOAD(exitInit, fmi2ExitInitializationMode); LOAD(terminate, fmi2Terminate);
    LOAD(reset, fmi2Reset); LOAD(getReal, fmi2GetReal); LOAD(setReal, fmi2SetReal);
    LOAD(setBool, fmi2SetBoolean);
    LOAD(getState, fmi2GetFMUstate); LOAD(setState, fmi2SetFMUstate);
    LOAD(freeState, fmi2FreeFMUstate); LOAD(serialSize, fmi2SerializedFMUstateSize);
    LOAD(serialize, fmi2SerializeFMUstate); LOAD(deserialize, fmi2DeSerializeFMUstate);
    LOAD(doStep, fmi2DoStep);
    return g_failures == 0;
}
static Inst make(const char *name)
{
    Inst c = api.instantiate(name, fmi2CoSimulation, g_guid, g_resources, &callbacks, fmi2False, fmi2True);
    CHECK(c != NULL, "fmi2Instantiate(%s) returned NULL", name);
    return c;
}
static int set_reals(Inst c, const unsigned *vr, size_t n, const double *v);
static int set_bools(Inst c)
{
    fmi2Boolean b[MAXVR];
    size_t i;
    for (i = 0; i < g_nbool; i++) b[i] = g_bool[i] != 0.0 ? fmi2True : fmi2False;
    return api.setBool(c, g_bool_vr, g_nbool, b);
}
static int init(Inst c)
{
    if (g_nstart) CHECK(set_reals(c, g_start_vr, g_nstart, g_start) == ST_OK, "start values refused");
    if (g_nbool) CHECK(set_bools(c) == fmi2OK, "Boolean start values refused");
    int s = api.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    CHECK(s == fmi2OK, "fmi2SetupExperiment: %d", s);
    s = api.enterInit(c);
    CHECK(s == fmi2OK, "fmi2EnterInitializationMode: %d", s);
    s = api.exitInit(c);
    CHECK(s <= fmi2Warning, "fmi2ExitInitializationMode: %d", s);
    return s <= fmi2Warning;
}
static int step(Inst c, double t, double h) { return (int)api.doStep(c, t, h, fmi2True); }
static int get_reals(Inst c, const unsigned *vr, size_t n, double *v) { return (int)api.getReal(c, vr, n, v); }
static int set_reals(Inst c, const unsigned *vr, size_t n, const double *v) { return (int)api.setReal(c, vr, n, v); }
static int state_get(Inst c, State *s) { return (int)api.getState(c, s); }
static int state_set(Inst c, State s) { return (int)api.setState(c, s); }
static int state_free(Inst c, State *s) { return (int)api.freeState(c, s); }
static int state_size(Inst c, State s, size_t *n) { return (int)api.serialSize(c, s, n); }
static int state_serialize(Inst c, State s, unsigned char *b, size_t n) { return (int)api.serialize(c, s, (fmi2Byte *)b, n); }
static int state_deserialize(Inst c, const unsigned char *b, size_t n, State *s) { return (int)api.deserialize(c, (const fmi2Byte *)b, n, s); }
static int do_reset(Inst c) { return (int)api.reset(c); }
static int do_terminate(Inst c) { return (int)api.terminate(c); }
static void do_free(Inst c) { api.freeInstance(c); }
#else
typedef fmi3Instance Inst;
typedef fmi3FMUState State;
#define ST_OK fmi3OK
#define ST_WARNING fmi3Warning
#define ST_ERROR fmi3Error
static struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3FreeInstanceTYPE *freeInstance;
    fmi3EnterInitializationModeTYPE *enterInit;
    fmi3ExitInitializationModeTYPE *exitInit;
    fmi3TerminateTYPE *terminate;
    fmi3ResetTYPE *reset;
    fmi3GetFloat64TYPE *getReal;
    fmi3SetFloat64TYPE *setReal;
    fmi3SetBooleanTYPE *setBool;
    fmi3GetFMUStateTYPE *getState;
    fmi3SetFMUStateTYPE *setState;
    fmi3FreeFMUStateTYPE *freeState;
    fmi3SerializedFMUStateSizeTYPE *serialSize;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
    fmi3DoStepTYPE *doStep;
} api;
#define LOAD(field, name) api.field = (name##TYPE *)need_symbol(lib, #name)

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    printf("  log [%s|%d|%s] %s\n", env ? (const char *)env : "?", (int)status,
           category ? category : "?", message ? message : "(NULL)");
}
static int load(void *lib)
{
    LOAD(instantiate, fmi3InstantiateCoSimulation); LOAD(freeInstance, fmi3FreeInstance);
    LOAD(enterInit, fmi3EnterInitializationMode); LOAD(exitInit, fmi3ExitInitializationMode);
    LOAD(terminate, fmi3Terminate); LOAD(reset, fmi3Reset); LOAD(getReal, fmi3GetFloat64);
    LOAD(setReal, fmi3SetFloat64); LOAD(setBool, fmi3SetBoolean);
    LOAD(getState, fmi3GetFMUState); LOAD(setState, fmi3SetFMUState);
    LOAD(freeState, fmi3FreeFMUState); LOAD(serialSize, fmi3SerializedFMUStateSize);
    LOAD(serialize, fmi3SerializeFMUState); LOAD(deserialize, fmi3DeserializeFMUState);
    LOAD(doStep, fmi3DoStep);
    return g_failures == 0;
}
static Inst make(const char *name)
{
    Inst c = api.instantiate(name, g_guid, g_resources, fmi3False, fmi3True, fmi3False, fmi3False,
                             NULL, 0, (fmi3InstanceEnvironment)name, logger, NULL);
    CHECK(c != NULL, "fmi3InstantiateCoSimulation(%s) returned NULL", name);
    return c;
}
static int set_reals(Inst c, const unsigned *vr, size_t n, const double *v);
static int set_bools(Inst c)
{
    fmi3Boolean b[MAXVR];
    size_t i;
    for (i = 0; i < g_nbool; i++) b[i] = g_bool[i] != 0.0;
    return api.setBool(c, g_bool_vr, g_nbool, b, g_nbool);
}
static int init(Inst c)
{
    if (g_nstart) CHECK(set_reals(c, g_start_vr, g_nstart, g_start) == ST_OK, "start values refused");
    if (g_nbool) CHECK(set_bools(c) == fmi3OK, "Boolean start values refused");
    int s = api.enterInit(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    CHECK(s == fmi3OK, "fmi3EnterInitializationMode: %d", s);
    s = api.exitInit(c);
    CHECK(s <= fmi3Warning, "fmi3ExitInitializationMode: %d", s);
    return s <= fmi3Warning;
}
static int step(Inst c, double t, double h)
{
    fmi3Boolean ev, term, early;
    fmi3Float64 last;
    return (int)api.doStep(c, t, h, fmi3True, &ev, &term, &early, &last);
}
static int get_reals(Inst c, const unsigned *vr, size_t n, double *v) { return (int)api.getReal(c, vr, n, v, n); }
static int set_reals(Inst c, const unsigned *vr, size_t n, const double *v) { return (int)api.setReal(c, vr, n, v, n); }
static int state_get(Inst c, State *s) { return (int)api.getState(c, s); }
static int state_set(Inst c, State s) { return (int)api.setState(c, s); }
static int state_free(Inst c, State *s) { return (int)api.freeState(c, s); }
static int state_size(Inst c, State s, size_t *n) { return (int)api.serialSize(c, s, n); }
static int state_serialize(Inst c, State s, unsigned char *b, size_t n) { return (int)api.serialize(c, s, b, n); }
static int state_deserialize(Inst c, const unsigned char *b, size_t n, State *s) { return (int)api.deserialize(c, b, n, s); }
static int do_reset(Inst c) { return (int)api.reset(c); }
static int do_terminate(Inst c) { return (int)api.terminate(c); }
static void do_free(Inst c) { api.freeInstance(c); }
#endif

/* ---- scenario ------------------------------------------------------------------------------ */

#define NSTEPS 300
static double g_scale = 1.0;           /* time scale of the scenario's steps */
#define H_SHORT (60.0 * g_scale)
#define H_OTHER (1000.0 * g_scale)
#define H_DAY (86400.0 * g_scale)

/* NSTEPS steps of h from t0, the read values after every step into rows (NSTEPS x g_nout). */
static int run(Inst c, double t0, double h, double *rows)
{
    int k;
    for (k = 0; k < NSTEPS; k++) {
        int s = step(c, t0 + k * h, h);
        if (s > ST_WARNING) {
            CHECK(0, "doStep at t = %g: status %d", t0 + k * h, s);
            return 0;
        }
        s = get_reals(c, g_out, g_nout, rows + (size_t)k * g_nout);
        CHECK(s == ST_OK, "getReal after step %d: %d", k, s);
    }
    return 1;
}

static int same(const double *a, const double *b, size_t n)
{
    return memcmp(a, b, n * sizeof(double)) == 0;
}

int main(int argc, char **argv)
{
    void *lib;
    Inst a, b;
    State st = NULL, st2 = NULL;
    double *ref, *rows, *rows2;
    size_t n = (size_t)NSTEPS, size = 0, i;
    unsigned char *bytes;
    int s;

    if (argc < 6) {
        fprintf(stderr, "usage: %s <binary> <guid> <resources> <real vrs> <settable real vrs>\n", argv[0]);
        return 2;
    }
    g_guid = argv[2];
    g_resources = argv[3];
    g_nout = parse_list(argv[4], g_out);
    g_nset = parse_list(argv[5], g_set);
    if (argc > 6) g_nstart = parse_assignments(argv[6], g_start_vr, g_start);
    if (argc > 7) g_nbool = parse_assignments(argv[7], g_bool_vr, g_bool);
    if (argc > 8) g_scale = atof(argv[8]);
    if (!(g_scale > 0.0)) {
        fprintf(stderr, "time scale must be > 0, got %s\n", argv[8]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("FAIL: dlopen: %s\n", dlerror());
        return 1;
    }
    if (!load(lib)) return g_failures;
    ref = calloc(n * g_nout, sizeof(double));
    rows = calloc(n * g_nout, sizeof(double));
    rows2 = calloc(n * g_nout, sizeof(double));

    /* NaN refused for every settable Real before initialization */
    a = make("N");
    if (a) {
        for (i = 0; i < g_nset; i++) {
            double nan = NAN;
            s = set_reals(a, &g_set[i], 1, &nan);
            CHECK(s == ST_ERROR, "NaN into vr %u: %d", g_set[i], s);
        }
        do_free(a);
    }

    /* one instance alone */
    a = make("A");
    if (a && init(a) && run(a, 0.0, H_SHORT, ref)) {
        do_terminate(a);
    }
    if (a) do_free(a);

    /* two instances interleaved; a second one stepping differently */
    a = make("A");
    b = make("B");
    if (a && b && init(a) && init(b)) {
        int k;
        for (k = 0; k < NSTEPS; k++) {
            s = step(a, k * H_SHORT, H_SHORT);
            CHECK(s <= ST_WARNING, "A step %d: %d", k, s);
            get_reals(a, g_out, g_nout, rows + (size_t)k * g_nout);
            s = step(b, k * H_OTHER, H_OTHER);
            CHECK(s <= ST_WARNING, "B step %d: %d", k, s);
        }
        CHECK(same(ref, rows, n * g_nout), "interleaved instance differs from the single run");

        /* FMU state: get, run on, set, replay */
        s = state_get(a, &st);
        CHECK(s == ST_OK && st != NULL, "getFMUstate: %d", s);
        run(a, NSTEPS * H_SHORT, H_SHORT, rows);
        s = state_set(a, st);
        CHECK(s == ST_OK, "setFMUstate: %d", s);
        run(a, NSTEPS * H_SHORT, H_SHORT, rows2);
        CHECK(same(rows, rows2, n * g_nout), "setFMUstate did not replay");
        /* serialize, deserialize into the other instance */
        s = state_size(a, st, &size);
        CHECK(s == ST_OK && size > 0, "serializedFMUstateSize: %d", s);
        bytes = malloc(size);
        s = state_serialize(a, st, bytes, size);
        CHECK(s == ST_OK, "serializeFMUstate: %d", s);
        s = state_deserialize(b, bytes, size, &st2);
        CHECK(s == ST_OK && st2 != NULL, "deSerializeFMUstate: %d", s);
        s = state_set(b, st2);
        CHECK(s == ST_OK, "setFMUstate (deserialized): %d", s);
        run(b, NSTEPS * H_SHORT, H_SHORT, rows2);
        CHECK(same(rows, rows2, n * g_nout), "deserialized state in the other instance differs");
        /* a state with a valid header and garbage values: finite garbage (0x41..., 0xC1...) is
         * accepted and must not crash; NaN garbage (0xFF...) is refused as corrupt */
        {
            const unsigned char patterns[3] = {0xFF, 0x41, 0xC1};
            int k;
            for (k = 0; k < 3; k++) {
                State g = NULL;
                double t = 0.0;
                memset(bytes + 40, patterns[k], size - 40);
                s = state_deserialize(b, bytes, size, &g);
                CHECK(k == 0 ? s == ST_ERROR : s == ST_OK, "deserializing garbage body %d: %d", k, s);
                if (s == ST_OK && state_set(b, g) == ST_OK) {
                    memcpy(&t, bytes + 32, sizeof t);
                    s = step(b, t, H_SHORT);
                    printf("  step on garbage state %d: status %d\n", k, s);
                }
                state_free(b, &g);
            }
        }
        /* corrupt bytes refused */
        memset(bytes, 0x55, size);
        s = state_deserialize(b, bytes, size, &st2);
        CHECK(s == ST_ERROR, "deserializing garbage: %d", s);
        free(bytes);
        state_free(a, &st);
        state_free(b, &st2);

        /* one long step, and an absurd one (refused by the sampled blocks) */
        s = step(a, 2 * NSTEPS * H_SHORT, H_DAY);
        /* a warning is a step taken: a controller whose moves sat at a bound over the day says so */
        CHECK(s == ST_OK || s == ST_WARNING, "one-day step: %d", s);
        s = step(a, 2 * NSTEPS * H_SHORT + H_DAY, 1e300);
        printf("  step of 1e300 s: status %d\n", s);
        get_reals(a, g_out, g_nout, rows);
        for (i = 0; i < g_nout; i++) CHECK(isfinite(rows[i]), "output %u not finite", g_out[i]);

        /* reset + re-initialization replays the single run */
        s = do_reset(a);
        CHECK(s == ST_OK, "reset: %d", s);
        if (init(a) && run(a, 0.0, H_SHORT, rows)) {
            CHECK(same(ref, rows, n * g_nout), "reset + re-initialization differs");
        }
        do_terminate(b);
    }
    if (a) do_free(a);
    if (b) do_free(b);
    free(ref);
    free(rows);
    free(rows2);
    dlclose(lib);
    printf("%d checks, %d failed\n", g_checks, g_failures);
    return g_failures;
}
