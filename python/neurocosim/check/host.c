/* neurocosim check --valgrind: a small FMI 2.0 / 3.0 co-simulation host the checker runs under
 * valgrind. It drives the FMU through what the other cases do (a run, FMU state round trip and
 * serialization, a truncated serialized state, reset and re-initialization, NaN on every Real
 * input and parameter, doStep before initialization, freeInstance(NULL)), follows the FMI rules
 * after an Error (free the instance), and judges nothing itself: valgrind reports invalid
 * accesses, uses of uninitialised values and leaks.
 *
 * usage: host 2|3 <binary> <guid/token> <resources> <t0> <h> <steps> <state 0|1> <serialize 0|1>
 *             [i:<vr> | p:<vr> | o:<vr>] ...   (Real inputs, Real parameters, Real outputs)
 * exit: 0 done, 1 the FMU could not be instantiated or initialized, 2 usage, 3 missing function
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define MAX_VRS 4096
#define ERR 3 /* fmi2Error == fmi3Error */

typedef struct {
    int n;
    unsigned vr[MAX_VRS];
} Vrs;

static Vrs g_in, g_par, g_out;
static void *g_lib;
static const char *g_guid, *g_res;
static double g_out_buf[MAX_VRS];

static void *sym(const char *name)
{
    void *p = dlsym(g_lib, name);
    if (!p) {
        fprintf(stderr, "host: %s not exported\n", name);
        exit(3);
    }
    return p;
}

/* the FMI version behind one small interface, so the scenario below is written once */
typedef struct {
    void *(*instantiate)(const char *name);
    int (*initialize)(void *c, double t0);
    int (*step)(void *c, double t, double h);
    int (*get_real)(void *c, const Vrs *vrs, double *out);
    int (*set_real)(void *c, unsigned vr, double value);
    int (*get_state)(void *c, void **state);
    int (*set_state)(void *c, void *state);
    int (*free_state)(void *c, void **state);
    int (*serialize)(void *c, void *state, char **bytes, size_t *size);
    int (*deserialize)(void *c, const char *bytes, size_t size, void **state);
    int (*reset)(void *c);
    int (*terminate)(void *c);
    void (*free_instance)(void *c);
} Api;

/* ---- FMI 2 */
static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    (void)env; (void)name; (void)status; (void)category; (void)message;
}
static const fmi2CallbackFunctions CB2 = {logger2, calloc, free, NULL, NULL};

static void *inst2(const char *name)
{
    return ((fmi2InstantiateTYPE *)sym("fmi2Instantiate"))(name, fmi2CoSimulation, g_guid, g_res, &CB2,
                                                           fmi2False, fmi2True);
}
static int init2(void *c, double t0)
{
    int s = ((fmi2SetupExperimentTYPE *)sym("fmi2SetupExperiment"))(c, fmi2False, 0.0, t0, fmi2False, 0.0);
    if (s < ERR) s = ((fmi2EnterInitializationModeTYPE *)sym("fmi2EnterInitializationMode"))(c);
    if (s < ERR) s = ((fmi2ExitInitializationModeTYPE *)sym("fmi2ExitInitializationMode"))(c);
    return s;
}
static int step2(void *c, double t, double h) { return ((fmi2DoStepTYPE *)sym("fmi2DoStep"))(c, t, h, fmi2True); }
static int get2(void *c, const Vrs *v, double *out)
{
    return ((fmi2GetRealTYPE *)sym("fmi2GetReal"))(c, v->vr, (size_t)v->n, out);
}
static int set2(void *c, unsigned vr, double x)
{
    return ((fmi2SetRealTYPE *)sym("fmi2SetReal"))(c, &vr, 1, &x);
}
static int gst2(void *c, void **s) { return ((fmi2GetFMUstateTYPE *)sym("fmi2GetFMUstate"))(c, s); }
static int sst2(void *c, void *s) { return ((fmi2SetFMUstateTYPE *)sym("fmi2SetFMUstate"))(c, s); }
static int fst2(void *c, void **s) { return ((fmi2FreeFMUstateTYPE *)sym("fmi2FreeFMUstate"))(c, s); }
static int ser2(void *c, void *s, char **bytes, size_t *size)
{
    int st = ((fmi2SerializedFMUstateSizeTYPE *)sym("fmi2SerializedFMUstateSize"))(c, s, size);
    if (st >= ERR) return st;
    *bytes = malloc(*size ? *size : 1);
    return ((fmi2SerializeFMUstateTYPE *)sym("fmi2SerializeFMUstate"))(c, s, *bytes, *size);
}
static int des2(void *c, const char *bytes, size_t size, void **s)
{
    return ((fmi2DeSerializeFMUstateTYPE *)sym("fmi2DeSerializeFMUstate"))(c, bytes, size, s);
}
static int reset2(void *c) { return ((fmi2ResetTYPE *)sym("fmi2Reset"))(c); }
static int term2(void *c) { return ((fmi2TerminateTYPE *)sym("fmi2Terminate"))(c); }
static void free2(void *c) { ((fmi2FreeInstanceTYPE *)sym("fmi2FreeInstance"))(c); }
static const Api API2 = {inst2, init2, step2, get2, set2, gst2, sst2, fst2, ser2, des2, reset2, term2, free2};

/* ---- FMI 3 */
static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env; (void)status; (void)category; (void)message;
}

static void *inst3(const char *name)
{
    return ((fmi3InstantiateCoSimulationTYPE *)sym("fmi3InstantiateCoSimulation"))(
        name, g_guid, g_res, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL, logger3, NULL);
}
static int init3(void *c, double t0)
{
    int s = ((fmi3EnterInitializationModeTYPE *)sym("fmi3EnterInitializationMode"))(c, fmi3False, 0.0, t0,
                                                                                   fmi3False, 0.0);
    if (s < ERR) s = ((fmi3ExitInitializationModeTYPE *)sym("fmi3ExitInitializationMode"))(c);
    return s;
}
static int step3(void *c, double t, double h)
{
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    return ((fmi3DoStepTYPE *)sym("fmi3DoStep"))(c, t, h, fmi3True, &event, &terminate, &early, &last);
}
static int get3(void *c, const Vrs *v, double *out)
{
    return ((fmi3GetFloat64TYPE *)sym("fmi3GetFloat64"))(c, v->vr, (size_t)v->n, out, (size_t)v->n);
}
static int set3(void *c, unsigned vr, double x)
{
    return ((fmi3SetFloat64TYPE *)sym("fmi3SetFloat64"))(c, &vr, 1, &x, 1);
}
static int gst3(void *c, void **s) { return ((fmi3GetFMUStateTYPE *)sym("fmi3GetFMUState"))(c, s); }
static int sst3(void *c, void *s) { return ((fmi3SetFMUStateTYPE *)sym("fmi3SetFMUState"))(c, s); }
static int fst3(void *c, void **s) { return ((fmi3FreeFMUStateTYPE *)sym("fmi3FreeFMUState"))(c, s); }
static int ser3(void *c, void *s, char **bytes, size_t *size)
{
    int st = ((fmi3SerializedFMUStateSizeTYPE *)sym("fmi3SerializedFMUStateSize"))(c, s, size);
    if (st >= ERR) return st;
    *bytes = malloc(*size ? *size : 1);
    return ((fmi3SerializeFMUStateTYPE *)sym("fmi3SerializeFMUState"))(c, s, (fmi3Byte *)*bytes, *size);
}
static int des3(void *c, const char *bytes, size_t size, void **s)
{
    return ((fmi3DeserializeFMUStateTYPE *)sym("fmi3DeserializeFMUState"))(c, (const fmi3Byte *)bytes, size, s);
}
static int reset3(void *c) { return ((fmi3ResetTYPE *)sym("fmi3Reset"))(c); }
static int term3(void *c) { return ((fmi3TerminateTYPE *)sym("fmi3Terminate"))(c); }
static void free3(void *c) { ((fmi3FreeInstanceTYPE *)sym("fmi3FreeInstance"))(c); }
static const Api API3 = {inst3, init3, step3, get3, set3, gst3, sst3, fst3, ser3, des3, reset3, term3, free3};

/* ---- the scenario */
static int run(const Api *api, void *c, double *t, double h, int n)
{
    for (int k = 0; k < n; k++) {
        if (api->step(c, *t, h) >= ERR) return 0;
        *t += h;
        if (g_out.n && api->get_real(c, &g_out, g_out_buf) >= ERR) return 0;
    }
    return 1;
}

static void state_round_trip(const Api *api, void *c, double *t, double h, int n, int serialize)
{
    void *s = NULL, *s2 = NULL;
    if (api->get_state(c, &s) >= ERR) return;
    double t1 = *t;
    run(api, c, t, h, n);
    if (api->set_state(c, s) < ERR) *t = t1;
    if (serialize) {
        char *bytes = NULL;
        size_t size = 0;
        if (api->serialize(c, s, &bytes, &size) < ERR) {
            if (api->deserialize(c, bytes, size, &s2) < ERR && api->set_state(c, s2) < ERR) *t = t1;
            api->free_state(c, &s2);
        }
        free(bytes);
    }
    api->free_state(c, &s);
}

/* a serialized state one byte short, on a fresh instance (an Error ends it) */
static void truncated_state(const Api *api, double t0)
{
    void *c = api->instantiate("truncated"), *s = NULL, *s2 = NULL;
    char *bytes = NULL;
    size_t size = 0;
    if (c && api->initialize(c, t0) < ERR && api->get_state(c, &s) < ERR) {
        int ok = api->serialize(c, s, &bytes, &size) < ERR && size > 0;
        api->free_state(c, &s);
        if (ok && api->deserialize(c, bytes, size - 1, &s2) < ERR) api->free_state(c, &s2);
    }
    free(bytes);
    if (c) api->free_instance(c);
}

static int scenario(const Api *api, double t0, double h, int n, int state, int serialize)
{
    void *c = api->instantiate("host");
    if (!c) return 1;
    double t = t0;
    if (api->initialize(c, t0) >= ERR) {
        api->free_instance(c);
        return 1;
    }
    if (run(api, c, &t, h, n)) {
        if (state) state_round_trip(api, c, &t, h, n / 2 + 1, serialize);
        run(api, c, &t, h, n / 4 + 1);
    }
    if (api->reset(c) < ERR && api->initialize(c, t0) < ERR) {
        t = t0;
        run(api, c, &t, h, n / 4 + 1);
        api->terminate(c);
    }
    api->free_instance(c);
    if (state && serialize) truncated_state(api, t0);

    const Vrs *groups[2] = {&g_in, &g_par};       /* NaN on each, on a fresh instance */
    for (int g = 0; g < 2; g++)
        for (int i = 0; i < groups[g]->n; i++) {
            c = api->instantiate("nan");
            if (!c) continue;
            t = t0;
            if (api->set_real(c, groups[g]->vr[i], NAN) < ERR && api->initialize(c, t0) < ERR)
                run(api, c, &t, h, 2);
            api->free_instance(c);
        }
    c = api->instantiate("illegal");                 /* doStep before initialization */
    if (c) {
        api->step(c, t0, h);
        api->free_instance(c);
    }
    api->free_instance(NULL);                        /* ignored (FMI 2.0 2.1.5, FMI 3.0 2.3.1) */
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 10 || (argv[1][0] != '2' && argv[1][0] != '3')) {
        fprintf(stderr, "usage: %s 2|3 <binary> <guid> <resources> <t0> <h> <steps> <state> <serialize> "
                        "[i|p|o:vr]...\n", argv[0]);
        return 2;
    }
    for (int a = 10; a < argc; a++) {
        Vrs *v = argv[a][0] == 'i' ? &g_in : argv[a][0] == 'p' ? &g_par : &g_out;
        if (v->n < MAX_VRS) v->vr[v->n++] = (unsigned)strtoul(argv[a] + 2, NULL, 10);
    }
    g_lib = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!g_lib) {
        fprintf(stderr, "host: dlopen %s: %s\n", argv[2], dlerror());
        return 1;
    }
    g_guid = argv[3];
    g_res = argv[4];
    int rc = scenario(argv[1][0] == '2' ? &API2 : &API3, atof(argv[5]), atof(argv[6]), atoi(argv[7]),
                      atoi(argv[8]), atoi(argv[9]));
    dlclose(g_lib);
    return rc;
}
