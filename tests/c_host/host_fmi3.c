/* Minimal FMI 3.0 co-simulation host for memory checking (ASan/UBSan build, valgrind).
 * Same scenario as host_fmi2.c with the FMI 3.0 API. See host_common.h for the command line.
 */
#include "fmi3FunctionTypes.h"
#include "host_common.h"

static int g_log_count = 0;
static int g_log_errors = 0;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    g_log_count++;
    if (status >= fmi3Error) g_log_errors++;
    printf("  log [%s|%d|%s] %s\n", env ? (const char *)env : "?", (int)status,
           category ? category : "?", message ? message : "(NULL)");
}

static struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3InstantiateModelExchangeTYPE *instantiateME;
    fmi3FreeInstanceTYPE *freeInstance;
    fmi3EnterInitializationModeTYPE *enterInit;
    fmi3ExitInitializationModeTYPE *exitInit;
    fmi3EnterStepModeTYPE *enterStepMode;
    fmi3EnterEventModeTYPE *enterEventMode;
    fmi3TerminateTYPE *terminate;
    fmi3ResetTYPE *reset;
    fmi3GetFloat64TYPE *getFloat64;
    fmi3GetInt32TYPE *getInt32;
    fmi3GetBooleanTYPE *getBoolean;
    fmi3GetStringTYPE *getString;
    fmi3SetFloat64TYPE *setFloat64;
    fmi3SetInt32TYPE *setInt32;
    fmi3SetBooleanTYPE *setBoolean;
    fmi3GetFMUStateTYPE *getState;
    fmi3SetFMUStateTYPE *setState;
    fmi3FreeFMUStateTYPE *freeState;
    fmi3SerializedFMUStateSizeTYPE *serialSize;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
    fmi3DoStepTYPE *doStep;
    fmi3SetDebugLoggingTYPE *setDebugLogging;
    fmi3GetVersionTYPE *getVersion;
} api;

static const char *g_token, *g_resources;

#define LOAD(field, name) api.field = (name##TYPE *)need_symbol(lib, #name)

static fmi3Instance make_ex(const char *name, const char *token, fmi3Boolean eventModeUsed)
{
    return api.instantiate(name, token, g_resources, fmi3False, fmi3True, eventModeUsed,
                           fmi3False, NULL, 0, (fmi3InstanceEnvironment)name, logger, NULL);
}

/* the internal method of the run (method=<n> on the command line) */
static void set_method(fmi3Instance c)
{
    fmi3ValueReference r = VR[V_integrator];
    fmi3Int32 m = g_method;
    CHECK(api.setInt32(c, &r, 1, &m, 1) == fmi3OK, "integrator = %d refused", g_method);
}

static fmi3Instance make(const char *name)
{
    fmi3Instance c = make_ex(name, g_token, fmi3False);
    CHECK(c != NULL, "fmi3InstantiateCoSimulation(%s) returned NULL", name);
    if (c) set_method(c);
    return c;
}

static int init(fmi3Instance c)
{
    fmi3Status s = api.enterInit(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    CHECK(s == fmi3OK, "fmi3EnterInitializationMode: %d", (int)s);
    s = api.exitInit(c);
    CHECK(s <= fmi3Warning, "fmi3ExitInitializationMode: %d", (int)s);
    return s <= fmi3Warning;
}

static fmi3Status step(fmi3Instance c, double t, double h)
{
    fmi3Boolean ev = fmi3True, term = fmi3True, early = fmi3True;
    fmi3Float64 last = NAN;
    fmi3Status s = api.doStep(c, t, h, fmi3True, &ev, &term, &early, &last);
    if (s <= fmi3Warning) {
        CHECK(!ev && !term && !early, "doStep flags: event %d terminate %d early %d", ev, term,
              early);
        CHECK(fabs(last - (t + h)) <= 1e-9 * fmax(1.0, fabs(t + h)),
              "lastSuccessfulTime = %g, expected %g", last, t + h);
    }
    return s;
}

static void outputs(fmi3Instance c, double out[4])
{
    fmi3ValueReference vr[4] = {VR[V_xD], VR[V_xB], VR[V_D], VR[V_B]};
    for (int i = 0; i < 4; i++) out[i] = NAN;
    fmi3Status s = api.getFloat64(c, vr, 4, out, 4);
    CHECK(s == fmi3OK, "fmi3GetFloat64(outputs): %d", (int)s);
}

static void run(fmi3Instance c, double *t, int n, double h, double out[4])
{
    for (int k = 0; k < n; k++) {
        fmi3Status s = step(c, *t, h);
        CHECK(s <= fmi3Warning, "fmi3DoStep(t=%g, h=%g): %d", *t, h, (int)s);
        if (s <= fmi3Warning) *t += h;
        outputs(c, out);
        CHECK(all_finite(out, 4), "non-finite output after step %d: %g %g %g %g", k, out[0],
              out[1], out[2], out[3]);
    }
}

static fmi3Status set1(fmi3Instance c, unsigned vr, double v)
{
    fmi3ValueReference r = vr;
    return api.setFloat64(c, &r, 1, &v, 1);
}

static double get1(fmi3Instance c, unsigned vr)
{
    fmi3ValueReference r = vr;
    double v = NAN;
    fmi3Status s = api.getFloat64(c, &r, 1, &v, 1);
    CHECK(s == fmi3OK, "fmi3GetFloat64(vr %u): %d", vr, (int)s);
    return v;
}

#define REFUSED(call, what)                                                            \
    do {                                                                               \
        int errs_before_ = g_log_errors;                                               \
        fmi3Status st_ = (call);                                                       \
        CHECK(st_ == fmi3Error, "%s: status %d, expected fmi3Error", what, (int)st_);  \
        CHECK(g_log_errors > errs_before_, "%s: no error message logged", what);       \
    } while (0)

int main(int argc, char **argv)
{
    if (argc < 4 || !parse_vrs(argc, argv, 4)) {
        fprintf(stderr, "usage: %s <binary.so> <token> <resource path> name=vr ...\n", argv[0]);
        return 2;
    }
    g_token = argv[2];
    g_resources = argv[3];
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("FAIL: dlopen %s: %s\n", argv[1], dlerror());
        return 1;
    }
    LOAD(instantiate, fmi3InstantiateCoSimulation);
    LOAD(instantiateME, fmi3InstantiateModelExchange);
    LOAD(freeInstance, fmi3FreeInstance);
    LOAD(enterInit, fmi3EnterInitializationMode);
    LOAD(exitInit, fmi3ExitInitializationMode);
    LOAD(enterStepMode, fmi3EnterStepMode);
    LOAD(enterEventMode, fmi3EnterEventMode);
    LOAD(terminate, fmi3Terminate);
    LOAD(reset, fmi3Reset);
    LOAD(getFloat64, fmi3GetFloat64);
    LOAD(getInt32, fmi3GetInt32);
    LOAD(getBoolean, fmi3GetBoolean);
    LOAD(getString, fmi3GetString);
    LOAD(setFloat64, fmi3SetFloat64);
    LOAD(setInt32, fmi3SetInt32);
    LOAD(setBoolean, fmi3SetBoolean);
    LOAD(getState, fmi3GetFMUState);
    LOAD(setState, fmi3SetFMUState);
    LOAD(freeState, fmi3FreeFMUState);
    LOAD(serialSize, fmi3SerializedFMUStateSize);
    LOAD(serialize, fmi3SerializeFMUState);
    LOAD(deserialize, fmi3DeserializeFMUState);
    LOAD(doStep, fmi3DoStep);
    LOAD(setDebugLogging, fmi3SetDebugLogging);
    LOAD(getVersion, fmi3GetVersion);
    if (g_failures) return g_failures;

    CHECK(strncmp(api.getVersion(), "3.", 2) == 0, "fmi3GetVersion = %s", api.getVersion());

    double out[4], ref[4], t;

    /* ---- refused instantiations */
    int logs_before = g_log_count;
    fmi3Instance bad = make_ex("bad", "{%s%n%s-not-the-token}", fmi3False);
    CHECK(bad == NULL, "instantiate with a wrong token succeeded");
    CHECK(g_log_count > logs_before, "wrong token: no message");
    if (bad) api.freeInstance(bad);
    bad = make_ex("bad", g_token, fmi3True);
    CHECK(bad == NULL, "instantiate with eventModeUsed succeeded");
    if (bad) api.freeInstance(bad);
    bad = make_ex("", g_token, fmi3False);
    CHECK(bad == NULL, "instantiate with an empty name succeeded");
    if (bad) api.freeInstance(bad);
    bad = api.instantiateME("bad", g_token, g_resources, fmi3False, fmi3True, NULL, logger);
    CHECK(bad == NULL, "instantiate Model Exchange succeeded");
    if (bad) api.freeInstance(bad);
    bad = api.instantiate("nolog", g_token, g_resources, fmi3False, fmi3True, fmi3False, fmi3False,
                          NULL, 0, NULL, NULL, NULL);   /* no logger: must still work */
    CHECK(bad != NULL, "instantiate without a logger failed");
    if (bad) {
        CHECK(set1(bad, VR[V_F], NAN) == fmi3Error, "NaN without a logger");
        api.freeInstance(bad);
    }

    /* ---- free right after instantiate */
    fmi3Instance c = make("freed-at-once");
    if (c) api.freeInstance(c);

    /* ---- illegal calls before initialization */
    c = make("main");
    if (!c) return g_failures;
    {
        fmi3Boolean ev, term, early;
        fmi3Float64 last;
        REFUSED(api.doStep(c, 0.0, 60.0, fmi3True, &ev, &term, &early, &last),
                "doStep before initialization");
    }
    REFUSED(api.exitInit(c), "exitInitializationMode before enter");
    REFUSED(api.terminate(c), "terminate before initialization");
    REFUSED(api.enterStepMode(c), "enterStepMode");
    REFUSED(set1(c, VR[V_AT], 0.0), "AT = 0");
    REFUSED(set1(c, VR[V_xD], 0.5), "set an output");
    {
        fmi3ValueReference r = VR[V_integrator];
        fmi3Int32 five = 5, four = 4, three = 3, two = 2, one = 1;
        REFUSED(api.setInt32(c, &r, 1, &five, 1), "integrator = 5");
        CHECK(api.setInt32(c, &r, 1, &four, 1) == fmi3OK, "integrator = 4 refused");
        CHECK(api.setInt32(c, &r, 1, &three, 1) == fmi3OK, "integrator = 3 refused");
        CHECK(api.setInt32(c, &r, 1, &two, 1) == fmi3OK, "integrator = 2 refused");
        CHECK(api.setInt32(c, &r, 1, &one, 1) == fmi3OK, "integrator = 1 refused");
        set_method(c);
        fmi3ValueReference big = 1000000u;
        double d[2] = {0, 0};
        REFUSED(api.getFloat64(c, &big, 1, d, 1), "getFloat64 of an unknown value reference");
        REFUSED(api.setFloat64(c, &r, 1, d, 1), "setFloat64 on an Int32 variable");
        REFUSED(api.getFloat64(c, NULL, 1, d, 1), "getFloat64 with NULL vr array");
        fmi3ValueReference xd = VR[V_xD];
        REFUSED(api.getFloat64(c, &xd, 1, d, 2), "getFloat64 with nValues != nvr");
        fmi3String str = NULL;
        REFUSED(api.getString(c, &xd, 1, &str, 1), "getString (no String variables)");
    }
    if (!init(c)) return g_failures;
    REFUSED(api.exitInit(c), "exitInitializationMode twice");
    REFUSED(api.enterInit(c, fmi3False, 0, 0, fmi3False, 0), "enterInitializationMode again");
    REFUSED(api.enterEventMode(c), "enterEventMode");
    REFUSED(set1(c, VR[V_AT], 0.05), "fixed parameter after initialization");

    /* ---- normal stepping */
    t = 0.0;
    outputs(c, ref);
    CHECK(all_finite(ref, 4), "non-finite initial outputs");
    CHECK(set1(c, VR[V_V], 1.1 * get1(c, VR[V_V])) == fmi3OK, "V +10 %% refused");
    run(c, &t, 100, 60.0, out);

    /* ---- bad step arguments */
    REFUSED(step(c, t, -60.0), "doStep h < 0");
    REFUSED(step(c, t, 0.0), "doStep h = 0");
    REFUSED(step(c, t, NAN), "doStep h = NaN");
    REFUSED(step(c, t, INFINITY), "doStep h = Inf");
    REFUSED(step(c, t + 1000.0, 60.0), "doStep at a wrong time");
    REFUSED(api.doStep(c, t, 60.0, fmi3True, NULL, NULL, NULL, NULL), "doStep NULL outputs");

    /* ---- FMU state round trip and serialization */
    {
        fmi3FMUState s1 = NULL, s2 = NULL;
        double t1 = t, a[4], b[4];
        CHECK(api.getState(c, &s1) == fmi3OK && s1, "getFMUState");
        run(c, &t, 10, 60.0, a);
        CHECK(api.setState(c, s1) == fmi3OK, "setFMUState");
        t = t1;
        run(c, &t, 10, 60.0, b);
        CHECK(memcmp(a, b, sizeof(a)) == 0, "state round trip differs: %.17g vs %.17g", a[0], b[0]);

        size_t size = 0;
        CHECK(api.serialSize(c, s1, &size) == fmi3OK && size > 0, "serializedFMUStateSize");
        fmi3Byte *bytes = (fmi3Byte *)malloc(size);
        CHECK(api.serialize(c, s1, bytes, size) == fmi3OK, "serializeFMUState");
        REFUSED(api.serialize(c, s1, bytes, size - 1), "serialize into a short buffer");
        CHECK(api.deserialize(c, bytes, size, &s2) == fmi3OK && s2, "deserializeFMUState (new)");
        REFUSED(api.deserialize(c, bytes, size - 1, &s2), "deserialize a truncated state");
        CHECK(api.deserialize(c, bytes, size, &s1) == fmi3OK, "deserializeFMUState (reuse)");
        bytes[0] ^= 0x55;
        REFUSED(api.deserialize(c, bytes, size, &s2), "deserialize a corrupt state");
        free(bytes);
        CHECK(api.setState(c, s2) == fmi3OK, "setFMUState(deserialized)");
        t = t1;
        run(c, &t, 10, 60.0, b);
        CHECK(memcmp(a, b, sizeof(a)) == 0, "deserialized round trip differs");
        REFUSED(api.setState(c, NULL), "setFMUState(NULL)");
        CHECK(api.freeState(c, &s1) == fmi3OK && s1 == NULL, "freeFMUState");
        CHECK(api.freeState(c, &s2) == fmi3OK && s2 == NULL, "freeFMUState");
    }

    /* ---- bad input values */
    {
        const int inputs[5] = {V_F, V_z, V_L, V_V, V_eta};
        const double bad_values[3] = {NAN, INFINITY, -INFINITY};
        for (int i = 0; i < 5; i++) {
            double nominal = get1(c, VR[inputs[i]]);
            for (int k = 0; k < 3; k++) {
                REFUSED(set1(c, VR[inputs[i]], bad_values[k]), "non-finite input");
                CHECK(get1(c, VR[inputs[i]]) == nominal, "refused value was stored");
            }
            fmi3Status s = set1(c, VR[inputs[i]], -0.5);
            CHECK(s == fmi3Warning, "negative %s: status %d, expected warning",
                  VR_NAMES[inputs[i]], (int)s);
            run(c, &t, 2, 60.0, out);
            CHECK(set1(c, VR[inputs[i]], nominal) == fmi3OK, "restore nominal");
        }
    }

    /* ---- L = 2 V: hydraulic limit, no NaN */
    {
        double V = get1(c, VR[V_V]);
        CHECK(set1(c, VR[V_L], 2.0 * V) == fmi3OK, "L = 2V refused");
        run(c, &t, 120, 60.0, out);
        fmi3ValueReference r = VR[V_hydraulicLimit];
        fmi3Boolean hl = fmi3False;
        CHECK(api.getBoolean(c, &r, 1, &hl, 1) == fmi3OK && hl, "hydraulicLimit not set at L = 2V");
        fmi3ValueReference ri = VR[V_integrator];
        fmi3Int32 integ = 0;
        CHECK(api.getInt32(c, &ri, 1, &integ, 1) == fmi3OK && integ == g_method, "getInt32(integrator)");
    }

    CHECK(api.setDebugLogging(c, fmi3False, 0, NULL) == fmi3OK, "setDebugLogging off");
    CHECK(api.setDebugLogging(c, fmi3True, 1, (fmi3String[]){"logAll"}) == fmi3OK,
          "setDebugLogging on");

    /* ---- terminate, then what is (il)legal afterwards */
    CHECK(api.terminate(c) == fmi3OK, "terminate");
    outputs(c, out);
    CHECK(all_finite(out, 4), "outputs after terminate");
    REFUSED(step(c, t, 60.0), "doStep after terminate");
    REFUSED(api.terminate(c), "terminate twice");
    REFUSED(set1(c, VR[V_F], 0.3), "setFloat64 after terminate");

    /* ---- reset and re-initialize: same results as the first run */
    {
        double first[4], second[4];
        CHECK(api.reset(c) == fmi3OK, "reset");
        set_method(c);
        if (init(c)) {
            t = 0.0;
            run(c, &t, 20, 60.0, first);
        }
        CHECK(api.reset(c) == fmi3OK, "reset 2");
        set_method(c);
        if (init(c)) {
            t = 0.0;
            run(c, &t, 20, 60.0, second);
            CHECK(memcmp(first, second, sizeof(first)) == 0, "reset: results differ");
        }
    }
    api.freeInstance(c);   /* free without terminate after init */

    /* ---- two instances at once, different inputs */
    {
        fmi3Instance a = make("A"), b = make("B");
        if (a && b) {
            double oa[4], ob[4], ta = 0.0, tb = 0.0;
            init(a);
            init(b);
            set1(b, VR[V_V], 1.01 * get1(b, VR[V_V]));
            for (int k = 0; k < 20; k++) {
                run(a, &ta, 1, 60.0, oa);
                run(b, &tb, 1, 60.0, ob);
            }
            CHECK(oa[0] != ob[0], "two instances gave the same xD");
            CHECK(api.terminate(a) == fmi3OK, "terminate A");
        }
        if (a) api.freeInstance(a);
        if (b) api.freeInstance(b);
    }

    /* ---- initSteady = false, a refused step, then free */
    c = make("cold");
    if (c) {
        fmi3ValueReference r = VR[V_initSteady];
        fmi3Boolean f = fmi3False;
        CHECK(api.setBoolean(c, &r, 1, &f, 1) == fmi3OK, "initSteady = false");
        if (init(c)) {
            t = 0.0;
            run(c, &t, 10, 60.0, out);
        }
        REFUSED(step(c, t, -1.0), "doStep h < 0 (before free)");
        api.freeInstance(c);
    }

    dlclose(lib);
    printf("%d checks, %d failed\n", g_checks, g_failures);
    return g_failures > 100 ? 100 : g_failures;
}
