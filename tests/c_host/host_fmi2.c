/* Minimal FMI 2.0 co-simulation host for memory checking (ASan/UBSan build, valgrind).
 * Loads the FMU binary with dlopen and drives it through normal use, FMU-state round trips,
 * bad values and illegal call sequences; every call's status is checked.
 * See host_common.h for the command line.
 */
#include <stdarg.h>

#include "fmi2FunctionTypes.h"
#include "host_common.h"

static int g_log_count = 0;
static int g_log_errors = 0;
static char g_last_log[2048];

/* FMI 2 logger: the message is a printf format with its arguments */
static void logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env;
    va_start(ap, message);
    vsnprintf(g_last_log, sizeof(g_last_log), message, ap);
    va_end(ap);
    g_log_count++;
    if (status >= fmi2Error) g_log_errors++;
    printf("  log [%s|%d|%s] %s\n", instanceName ? instanceName : "?", (int)status,
           category ? category : "?", g_last_log);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInit;
    fmi2ExitInitializationModeTYPE *exitInit;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *getReal;
    fmi2GetIntegerTYPE *getInteger;
    fmi2GetBooleanTYPE *getBoolean;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2GetFMUstateTYPE *getState;
    fmi2SetFMUstateTYPE *setState;
    fmi2FreeFMUstateTYPE *freeState;
    fmi2SerializedFMUstateSizeTYPE *serialSize;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2DoStepTYPE *doStep;
    fmi2GetRealStatusTYPE *getRealStatus;
    fmi2GetBooleanStatusTYPE *getBooleanStatus;
    fmi2GetStatusTYPE *getStatus;
    fmi2SetDebugLoggingTYPE *setDebugLogging;
    fmi2GetVersionTYPE *getVersion;
    fmi2GetTypesPlatformTYPE *getTypesPlatform;
} api;

static const char *g_guid, *g_resources;

#define LOAD(field, name) api.field = (name##TYPE *)need_symbol(lib, #name)

/* the internal method of the run (method=<n> on the command line) */
static void set_method(fmi2Component c)
{
    fmi2ValueReference r = VR[V_integrator];
    fmi2Integer m = g_method;
    CHECK(api.setInteger(c, &r, 1, &m) == fmi2OK, "integrator = %d refused", g_method);
}

static fmi2Component make(const char *name)
{
    fmi2Component c = api.instantiate(name, fmi2CoSimulation, g_guid, g_resources, &CALLBACKS,
                                      fmi2False, fmi2True);
    CHECK(c != NULL, "fmi2Instantiate(%s) returned NULL", name);
    if (c) set_method(c);
    return c;
}

static int init(fmi2Component c)
{
    fmi2Status s = api.setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    CHECK(s == fmi2OK, "fmi2SetupExperiment: %d", (int)s);
    s = api.enterInit(c);
    CHECK(s == fmi2OK, "fmi2EnterInitializationMode: %d", (int)s);
    s = api.exitInit(c);
    CHECK(s <= fmi2Warning, "fmi2ExitInitializationMode: %d", (int)s);
    return s <= fmi2Warning;
}

static void outputs(fmi2Component c, double out[4])
{
    fmi2ValueReference vr[4] = {VR[V_xD], VR[V_xB], VR[V_D], VR[V_B]};
    for (int i = 0; i < 4; i++) out[i] = NAN;
    fmi2Status s = api.getReal(c, vr, 4, out);
    CHECK(s == fmi2OK, "fmi2GetReal(outputs): %d", (int)s);
}

/* n steps of h from *t; returns the last outputs */
static void run(fmi2Component c, double *t, int n, double h, double out[4])
{
    for (int k = 0; k < n; k++) {
        fmi2Status s = api.doStep(c, *t, h, fmi2True);
        CHECK(s <= fmi2Warning, "fmi2DoStep(t=%g, h=%g): %d", *t, h, (int)s);
        if (s <= fmi2Warning) *t += h;
        outputs(c, out);
        CHECK(all_finite(out, 4), "non-finite output after step %d: %g %g %g %g", k, out[0],
              out[1], out[2], out[3]);
    }
}

static fmi2Status set1(fmi2Component c, unsigned vr, double v)
{
    fmi2ValueReference r = vr;
    return api.setReal(c, &r, 1, &v);
}

static double get1(fmi2Component c, unsigned vr)
{
    fmi2ValueReference r = vr;
    double v = NAN;
    fmi2Status s = api.getReal(c, &r, 1, &v);
    CHECK(s == fmi2OK, "fmi2GetReal(vr %u): %d", vr, (int)s);
    return v;
}

static void expect_refused(fmi2Status s, const char *what)
{
    int before = g_log_errors;
    (void)before;
    CHECK(s == fmi2Error, "%s: status %d, expected fmi2Error", what, (int)s);
}

#define REFUSED(call, what)                                                          \
    do {                                                                             \
        int errs_before_ = g_log_errors;                                             \
        fmi2Status st_ = (call);                                                     \
        expect_refused(st_, what);                                                   \
        CHECK(g_log_errors > errs_before_, "%s: no error message logged", what);     \
    } while (0)

int main(int argc, char **argv)
{
    if (argc < 4 || !parse_vrs(argc, argv, 4)) {
        fprintf(stderr, "usage: %s <binary.so> <guid> <resourceURI> name=vr ...\n", argv[0]);
        return 2;
    }
    g_guid = argv[2];
    g_resources = argv[3];
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("FAIL: dlopen %s: %s\n", argv[1], dlerror());
        return 1;
    }
    LOAD(instantiate, fmi2Instantiate);
    LOAD(freeInstance, fmi2FreeInstance);
    LOAD(setupExperiment, fmi2SetupExperiment);
    LOAD(enterInit, fmi2EnterInitializationMode);
    LOAD(exitInit, fmi2ExitInitializationMode);
    LOAD(terminate, fmi2Terminate);
    LOAD(reset, fmi2Reset);
    LOAD(getReal, fmi2GetReal);
    LOAD(getInteger, fmi2GetInteger);
    LOAD(getBoolean, fmi2GetBoolean);
    LOAD(setReal, fmi2SetReal);
    LOAD(setInteger, fmi2SetInteger);
    LOAD(setBoolean, fmi2SetBoolean);
    LOAD(getState, fmi2GetFMUstate);
    LOAD(setState, fmi2SetFMUstate);
    LOAD(freeState, fmi2FreeFMUstate);
    LOAD(serialSize, fmi2SerializedFMUstateSize);
    LOAD(serialize, fmi2SerializeFMUstate);
    LOAD(deserialize, fmi2DeSerializeFMUstate);
    LOAD(doStep, fmi2DoStep);
    LOAD(getRealStatus, fmi2GetRealStatus);
    LOAD(getBooleanStatus, fmi2GetBooleanStatus);
    LOAD(getStatus, fmi2GetStatus);
    LOAD(setDebugLogging, fmi2SetDebugLogging);
    LOAD(getVersion, fmi2GetVersion);
    LOAD(getTypesPlatform, fmi2GetTypesPlatform);
    if (g_failures) return g_failures;

    CHECK(strcmp(api.getVersion(), "2.0") == 0, "fmi2GetVersion = %s", api.getVersion());
    CHECK(strcmp(api.getTypesPlatform(), "default") == 0, "fmi2GetTypesPlatform = %s",
          api.getTypesPlatform());

    double out[4], ref[4], t;

    /* ---- refused instantiations (a '%' in the GUID must not be taken as a format) */
    int logs_before = g_log_count;
    fmi2Component bad = api.instantiate("bad", fmi2CoSimulation, "{%s%n%s-not-the-guid}",
                                        g_resources, &CALLBACKS, fmi2False, fmi2True);
    CHECK(bad == NULL, "instantiate with a wrong GUID succeeded");
    CHECK(g_log_count > logs_before, "wrong GUID: no message");
    if (bad) api.freeInstance(bad);
    bad = api.instantiate("bad", fmi2ModelExchange, g_guid, g_resources, &CALLBACKS, fmi2False,
                          fmi2True);
    CHECK(bad == NULL, "instantiate as Model Exchange succeeded");
    if (bad) api.freeInstance(bad);
    bad = api.instantiate("", fmi2CoSimulation, g_guid, g_resources, &CALLBACKS, fmi2False,
                          fmi2True);
    CHECK(bad == NULL, "instantiate with an empty instance name succeeded");
    if (bad) api.freeInstance(bad);
    bad = api.instantiate("bad", fmi2CoSimulation, g_guid, g_resources, NULL, fmi2False,
                          fmi2True);
    CHECK(bad == NULL, "instantiate without callbacks succeeded");
    if (bad) api.freeInstance(bad);

    /* ---- free right after instantiate */
    fmi2Component c = make("freed-at-once");
    if (c) api.freeInstance(c);

    /* ---- illegal calls before initialization */
    c = make("main");
    if (!c) return g_failures;
    REFUSED(api.doStep(c, 0.0, 60.0, fmi2True), "doStep before initialization");
    REFUSED(api.exitInit(c), "exitInitializationMode before enter");
    REFUSED(api.terminate(c), "terminate before initialization");
    REFUSED(set1(c, VR[V_AT], 0.0), "AT = 0");
    REFUSED(set1(c, VR[V_xD], 0.5), "set an output");
    {
        fmi2ValueReference r = VR[V_integrator];
        fmi2Integer five = 5, four = 4, three = 3, two = 2;
        REFUSED(api.setInteger(c, &r, 1, &five), "integrator = 5");
        CHECK(api.setInteger(c, &r, 1, &four) == fmi2OK, "integrator = 4 refused");
        CHECK(api.setInteger(c, &r, 1, &three) == fmi2OK, "integrator = 3 refused");
        CHECK(api.setInteger(c, &r, 1, &two) == fmi2OK, "integrator = 2 refused");
        CHECK(api.setInteger(c, &r, 1, (fmi2Integer[]){1}) == fmi2OK, "integrator = 1 refused");
        set_method(c);
        fmi2ValueReference big = 1000000u;
        double d = 0;
        REFUSED(api.getReal(c, &big, 1, &d), "getReal of an unknown value reference");
        REFUSED(api.setReal(c, &r, 1, &d), "setReal on an Integer variable");
        REFUSED(api.getReal(c, NULL, 1, &d), "getReal with NULL vr array");
    }
    if (!init(c)) return g_failures;
    REFUSED(api.exitInit(c), "exitInitializationMode twice");
    REFUSED(api.enterInit(c), "enterInitializationMode after initialization");
    REFUSED(api.setupExperiment(c, fmi2False, 0, 0, fmi2False, 0), "setupExperiment after init");
    REFUSED(set1(c, VR[V_AT], 0.05), "fixed parameter after initialization");

    /* ---- normal stepping */
    t = 0.0;
    outputs(c, ref);
    CHECK(all_finite(ref, 4), "non-finite initial outputs");
    CHECK(set1(c, VR[V_V], 1.1 * get1(c, VR[V_V])) == fmi2OK, "V +10 %% refused");
    run(c, &t, 100, 60.0, out);
    {
        double last;
        CHECK(api.getRealStatus(c, fmi2LastSuccessfulTime, &last) == fmi2OK &&
                  fabs(last - t) < 1e-9,
              "fmi2GetRealStatus(LastSuccessfulTime)");
        fmi2Boolean term = fmi2True;
        CHECK(api.getBooleanStatus(c, fmi2Terminated, &term) == fmi2OK && !term,
              "fmi2GetBooleanStatus(Terminated)");
        fmi2Status st;
        fmi2Status s = api.getStatus(c, fmi2DoStepStatus, &st);
        CHECK(s != fmi2OK || st == fmi2OK, "fmi2GetStatus");
    }

    /* ---- bad step arguments */
    REFUSED(api.doStep(c, t, -60.0, fmi2True), "doStep h < 0");
    REFUSED(api.doStep(c, t, 0.0, fmi2True), "doStep h = 0");
    REFUSED(api.doStep(c, t, NAN, fmi2True), "doStep h = NaN");
    REFUSED(api.doStep(c, t, INFINITY, fmi2True), "doStep h = Inf");
    REFUSED(api.doStep(c, t + 1000.0, 60.0, fmi2True), "doStep at a wrong time");
    REFUSED(api.doStep(c, NAN, 60.0, fmi2True), "doStep at t = NaN");

    /* ---- FMU state round trip and serialization */
    {
        fmi2FMUstate s1 = NULL, s2 = NULL;
        double t1 = t, a[4], b[4];
        CHECK(api.getState(c, &s1) == fmi2OK && s1, "getFMUstate");
        run(c, &t, 10, 60.0, a);
        CHECK(api.setState(c, s1) == fmi2OK, "setFMUstate");
        t = t1;
        run(c, &t, 10, 60.0, b);
        CHECK(memcmp(a, b, sizeof(a)) == 0, "state round trip differs: %.17g vs %.17g", a[0], b[0]);

        size_t size = 0;
        CHECK(api.serialSize(c, s1, &size) == fmi2OK && size > 0, "serializedFMUstateSize");
        fmi2Byte *bytes = (fmi2Byte *)malloc(size);
        CHECK(api.serialize(c, s1, bytes, size) == fmi2OK, "serializeFMUstate");
        REFUSED(api.serialize(c, s1, bytes, size - 1), "serialize into a short buffer");
        CHECK(api.deserialize(c, bytes, size, &s2) == fmi2OK && s2, "deSerializeFMUstate (new)");
        REFUSED(api.deserialize(c, bytes, size - 1, &s2), "deserialize a truncated state");
        CHECK(api.deserialize(c, bytes, size, &s1) == fmi2OK, "deSerializeFMUstate (reuse)");
        bytes[0] ^= 0x55;
        REFUSED(api.deserialize(c, bytes, size, &s2), "deserialize a corrupt state");
        free(bytes);
        CHECK(api.setState(c, s2) == fmi2OK, "setFMUstate(deserialized)");
        t = t1;
        run(c, &t, 10, 60.0, b);
        CHECK(memcmp(a, b, sizeof(a)) == 0, "deserialized round trip differs");
        CHECK(api.getState(c, &s2) == fmi2OK, "getFMUstate reusing a state");
        REFUSED(api.setState(c, NULL), "setFMUstate(NULL)");
        CHECK(api.freeState(c, &s1) == fmi2OK && s1 == NULL, "freeFMUstate");
        CHECK(api.freeState(c, &s2) == fmi2OK && s2 == NULL, "freeFMUstate");
        CHECK(api.freeState(c, &s2) == fmi2OK, "freeFMUstate of NULL");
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
            fmi2Status s = set1(c, VR[inputs[i]], -0.5);
            CHECK(s == fmi2Warning, "negative %s: status %d, expected warning",
                  VR_NAMES[inputs[i]], (int)s);
            run(c, &t, 2, 60.0, out);
            s = set1(c, VR[inputs[i]], 1e3);
            CHECK(s <= fmi2Warning, "large %s: status %d", VR_NAMES[inputs[i]], (int)s);
            run(c, &t, 2, 60.0, out);
            CHECK(set1(c, VR[inputs[i]], nominal) == fmi2OK, "restore nominal");
        }
        outputs(c, out);
        CHECK(all_finite(out, 4), "outputs not finite after bad values");
    }

    /* ---- L = 2 V: hydraulic limit, no NaN */
    {
        double V = get1(c, VR[V_V]);
        CHECK(set1(c, VR[V_L], 2.0 * V) == fmi2OK, "L = 2V refused");
        run(c, &t, 120, 60.0, out);
        fmi2ValueReference r = VR[V_hydraulicLimit];
        fmi2Boolean hl = fmi2False;
        CHECK(api.getBoolean(c, &r, 1, &hl) == fmi2OK && hl, "hydraulicLimit not set at L = 2V");
        fmi2ValueReference ri = VR[V_integrator];
        fmi2Integer integ = 0;
        CHECK(api.getInteger(c, &ri, 1, &integ) == fmi2OK && integ == g_method, "getInteger(integrator)");
    }

    /* ---- logging switches */
    CHECK(api.setDebugLogging(c, fmi2False, 0, NULL) == fmi2OK, "setDebugLogging off");
    CHECK(api.setDebugLogging(c, fmi2True, 1, (fmi2String[]){"logAll"}) == fmi2OK,
          "setDebugLogging on");
    REFUSED(api.setDebugLogging(c, fmi2True, 1, NULL), "setDebugLogging NULL categories");

    /* ---- terminate, then what is (il)legal afterwards */
    CHECK(api.terminate(c) == fmi2OK, "terminate");
    outputs(c, out);   /* getters are allowed in Terminated */
    CHECK(all_finite(out, 4), "outputs after terminate");
    REFUSED(api.doStep(c, t, 60.0, fmi2True), "doStep after terminate");
    REFUSED(api.terminate(c), "terminate twice");
    REFUSED(set1(c, VR[V_F], 0.3), "setReal after terminate");

    /* ---- reset and re-initialize: same results as the first run */
    {
        double first[4], second[4];
        CHECK(api.reset(c) == fmi2OK, "reset");
        set_method(c);
        if (init(c)) {
            t = 0.0;
            run(c, &t, 20, 60.0, first);
        }
        CHECK(api.reset(c) == fmi2OK, "reset 2");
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
        fmi2Component a = make("A"), b = make("B");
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
            CHECK(api.terminate(a) == fmi2OK, "terminate A");
        }
        if (a) api.freeInstance(a);
        if (b) api.freeInstance(b);
    }

    /* ---- initSteady = false: start from x_start / M_start */
    c = make("cold");
    if (c) {
        fmi2ValueReference r = VR[V_initSteady];
        fmi2Boolean f = fmi2False;
        CHECK(api.setBoolean(c, &r, 1, &f) == fmi2OK, "initSteady = false");
        if (init(c)) {
            t = 0.0;
            run(c, &t, 10, 60.0, out);
        }
        /* a refused step, then free */
        REFUSED(api.doStep(c, t, -1.0, fmi2True), "doStep h < 0 (before free)");
        api.freeInstance(c);
    }

    dlclose(lib);
    printf("%d checks, %d failed\n", g_checks, g_failures);
    return g_failures > 100 ? 100 : g_failures;
}
