/* Minimal direct C host for the benchmark in bench/plants.py (compiled there at run time with
 * gcc -O2 against the FMI headers shipped with fmpy; never part of an FMU).
 *
 * It dlopens the shared library extracted from an FMI 2.0 or 3.0 co-simulation FMU, instantiates
 * it, sets two parameters (integrator, dtInternal), initializes (steady state), and then times
 * blocks of the plain master loop
 *
 *     set the inputs -> doStep(t, h) -> get the outputs
 *
 * with clock_gettime(CLOCK_MONOTONIC). It is driven line by line over stdin/stdout so that
 * bench/plants.py can interleave its blocks with those of the fmpy loop (side by side):
 *
 * usage:
 *   chost FMI SO TOKEN RESOURCE VR_INTEGRATOR INTEGRATOR VR_DT DT H
 *         NIN VR_IN... VALUE_IN... NOUT VR_OUT...
 *   FMI 2 or 3; TOKEN = GUID (FMI 2) / instantiationToken (FMI 3); RESOURCE = resource URI
 *   (FMI 2) / resource path (FMI 3); H = communication step (s).
 * protocol (one line each):
 *   -> "ready"                      after initialization
 *   <- "block <n>"   -> "time <s>"  run n communication steps, report their wall time
 *   <- "final"       -> "final <outputs...>"  outputs after the last step
 *   <- "quit"                       terminate, free, exit 0 (also on end of input)
 * Any FMI status worse than Warning aborts with exit code 2.
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define HOST_NAME "chost"
#include "fmi_host.h"

#define MAXV 64

static int fmi;                       /* 2 or 3 */
static void *comp;                    /* fmi2Component or fmi3Instance */
static double t_now;                  /* current communication point */
static double h_step;
static unsigned nin, nout;
static unsigned vr_in[MAXV], vr_out[MAXV];
static double val_in[MAXV], val_out[MAXV];

/* FMI 2 */
static fmi2InstantiateTYPE *f2Instantiate;
static fmi2SetupExperimentTYPE *f2SetupExperiment;
static fmi2EnterInitializationModeTYPE *f2EnterInit;
static fmi2ExitInitializationModeTYPE *f2ExitInit;
static fmi2SetRealTYPE *f2SetReal;
static fmi2SetIntegerTYPE *f2SetInteger;
static fmi2TerminateTYPE *f2Terminate;
static fmi2FreeInstanceTYPE *f2FreeInstance;
/* FMI 3 */
static fmi3InstantiateCoSimulationTYPE *f3Instantiate;
static fmi3EnterInitializationModeTYPE *f3EnterInit;
static fmi3ExitInitializationModeTYPE *f3ExitInit;
static fmi3SetFloat64TYPE *f3SetFloat64;
static fmi3SetInt32TYPE *f3SetInt32;
static fmi3TerminateTYPE *f3Terminate;
static fmi3FreeInstanceTYPE *f3FreeInstance;


/* n communication steps of the master loop; returns the wall time */
static double run_block(long n)
{
    const Stepper st = stepper(fmi, comp);
    double t0 = now();
    for (long k = 0; k < n; k++) {
        master_step(&st, t_now, h_step, vr_in, nin, val_in, vr_out, nout, val_out);
        t_now += h_step;
    }
    return now() - t0;
}

int main(int argc, char **argv)
{
    int a = 1;
    if (argc < 12) die("usage: see the comment at the top of chost.c");
    fmi = atoi(argv[a++]);
    const char *so = argv[a++];
    const char *token = argv[a++];
    const char *resource = argv[a++];
    unsigned vr_integrator = (unsigned)strtoul(argv[a++], NULL, 10);
    int integrator = atoi(argv[a++]);
    unsigned vr_dt = (unsigned)strtoul(argv[a++], NULL, 10);
    double dt = atof(argv[a++]);
    h_step = atof(argv[a++]);
    nin = (unsigned)atoi(argv[a++]);
    if (nin > MAXV || a + 2 * (int)nin >= argc) die("bad input list");
    for (unsigned i = 0; i < nin; i++) vr_in[i] = (unsigned)strtoul(argv[a++], NULL, 10);
    for (unsigned i = 0; i < nin; i++) val_in[i] = atof(argv[a++]);
    nout = (unsigned)atoi(argv[a++]);
    if (nout > MAXV || a + (int)nout > argc) die("bad output list");
    for (unsigned i = 0; i < nout; i++) vr_out[i] = (unsigned)strtoul(argv[a++], NULL, 10);
    if (fmi != 2 && fmi != 3) die("FMI version must be 2 or 3");
    if (!(h_step > 0)) die("bad H");

    lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) die("dlopen %s: %s", so, dlerror());

    if (fmi == 2) {
        f2Instantiate = (fmi2InstantiateTYPE *)sym("fmi2Instantiate");
        f2SetupExperiment = (fmi2SetupExperimentTYPE *)sym("fmi2SetupExperiment");
        f2EnterInit = (fmi2EnterInitializationModeTYPE *)sym("fmi2EnterInitializationMode");
        f2ExitInit = (fmi2ExitInitializationModeTYPE *)sym("fmi2ExitInitializationMode");
        f2SetReal = (fmi2SetRealTYPE *)sym("fmi2SetReal");
        f2SetInteger = (fmi2SetIntegerTYPE *)sym("fmi2SetInteger");
        f2Terminate = (fmi2TerminateTYPE *)sym("fmi2Terminate");
        f2FreeInstance = (fmi2FreeInstanceTYPE *)sym("fmi2FreeInstance");

        comp = f2Instantiate("chost", fmi2CoSimulation, token, resource, &callbacks2, fmi2False,
                             fmi2False);
        if (!comp) die("fmi2Instantiate failed");
        fmi2Integer ival = integrator;
        fmi2Real dval = dt;
        fmi2ValueReference vri = vr_integrator, vrd = vr_dt;
        check(f2SetInteger(comp, &vri, 1, &ival), "fmi2SetInteger(integrator)");
        check(f2SetReal(comp, &vrd, 1, &dval), "fmi2SetReal(dtInternal)");
        check(f2SetupExperiment(comp, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
        check(f2EnterInit(comp), "fmi2EnterInitializationMode");
        check(f2SetReal(comp, vr_in, nin, val_in), "fmi2SetReal(inputs)");
        check(f2ExitInit(comp), "fmi2ExitInitializationMode");
    } else {
        f3Instantiate = (fmi3InstantiateCoSimulationTYPE *)sym("fmi3InstantiateCoSimulation");
        f3EnterInit = (fmi3EnterInitializationModeTYPE *)sym("fmi3EnterInitializationMode");
        f3ExitInit = (fmi3ExitInitializationModeTYPE *)sym("fmi3ExitInitializationMode");
        f3SetFloat64 = (fmi3SetFloat64TYPE *)sym("fmi3SetFloat64");
        f3SetInt32 = (fmi3SetInt32TYPE *)sym("fmi3SetInt32");
        f3Terminate = (fmi3TerminateTYPE *)sym("fmi3Terminate");
        f3FreeInstance = (fmi3FreeInstanceTYPE *)sym("fmi3FreeInstance");

        comp = f3Instantiate("chost", token, resource, fmi3False, fmi3False, fmi3False, fmi3False,
                             NULL, 0, NULL, logger3, NULL);
        if (!comp) die("fmi3InstantiateCoSimulation failed");
        fmi3Int32 ival = integrator;
        fmi3Float64 dval = dt;
        fmi3ValueReference vri = vr_integrator, vrd = vr_dt;
        check(f3SetInt32(comp, &vri, 1, &ival, 1), "fmi3SetInt32(integrator)");
        check(f3SetFloat64(comp, &vrd, 1, &dval, 1), "fmi3SetFloat64(dtInternal)");
        check(f3EnterInit(comp, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode");
        check(f3SetFloat64(comp, vr_in, nin, val_in, nin), "fmi3SetFloat64(inputs)");
        check(f3ExitInit(comp), "fmi3ExitInitializationMode");
    }
    t_now = 0.0;

    printf("ready\n");
    fflush(stdout);
    char line[256];
    while (fgets(line, sizeof(line), stdin)) {
        long n;
        if (sscanf(line, "block %ld", &n) == 1 && n > 0) {
            printf("time %.9f\n", run_block(n));
        } else if (strncmp(line, "final", 5) == 0) {
            printf("final");
            for (unsigned i = 0; i < nout; i++) printf(" %.17g", val_out[i]);
            printf("\n");
        } else if (strncmp(line, "quit", 4) == 0) {
            break;
        } else {
            die("unknown command: %s", line);
        }
        fflush(stdout);
    }

    if (fmi == 2) {
        check(f2Terminate(comp), "fmi2Terminate");
        f2FreeInstance(comp);
    } else {
        check(f3Terminate(comp), "fmi3Terminate");
        f3FreeInstance(comp);
    }
    /* no dlclose: some FMUs register atexit handlers */
    return 0;
}
