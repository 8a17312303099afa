/* Trajectory host of bench/plants.py (compiled there at run time with gcc -O2 against the FMI
 * headers shipped with fmpy; never part of an FMU).
 *
 * It dlopens the shared library of an FMI 2.0 or 3.0 co-simulation FMU and replays a table of
 * inputs: instantiate, set the parameters, enter initialization, set the inputs of row 0, exit
 * initialization (the plant solves its steady state), then for k = 0..n-1
 *
 *     set the inputs of row k -> doStep(t_k, h) -> get the outputs (row k + 1 of the result)
 *
 * timing the stepping loop with clock_gettime(CLOCK_MONOTONIC). The run is repeated `repeats`
 * times (fmiReset and a new initialization in between); the outputs are those of the last run
 * and must be the same in every run (the FMUs are deterministic).
 *
 * usage:
 *   replay FMI SO TOKEN RESOURCE H REPEATS IN_FILE OUT_FILE NPAR {VR i|r VALUE}... NIN VR_IN...
 *          NOUT VR_OUT...
 *   IN_FILE: (n + 1) x NIN doubles (native, row-major); OUT_FILE: (n + 1) x NOUT doubles.
 * prints one line "time <best> <median> cpu <best> <median>" (s, stepping loop only: wall time and
 * the process's CPU time) and exits 0; any FMI status
 * worse than Warning exits with code 2 and a message on stderr.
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

#define HOST_NAME "replay"
#include "fmi_host.h"

#define MAXV 64

static int fmi;


/* CPU time of this (single-threaded) process: on a shared machine, time it was not scheduled
 * does not count */
static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    int a = 1;
    unsigned npar, nin, nout, vr_par[MAXV], vr_in[MAXV], vr_out[MAXV];
    char type_par[MAXV];
    double val_par[MAXV];
    if (argc < 12) die("usage: see the comment at the top of replay.c");
    fmi = atoi(argv[a++]);
    const char *so = argv[a++], *token = argv[a++], *resource = argv[a++];
    const double h = atof(argv[a++]);
    const int repeats = atoi(argv[a++]);
    const char *in_file = argv[a++], *out_file = argv[a++];
    npar = (unsigned)atoi(argv[a++]);
    if (npar > MAXV || a + 3 * (int)npar >= argc) die("bad parameter list");
    for (unsigned i = 0; i < npar; i++) {
        vr_par[i] = (unsigned)strtoul(argv[a++], NULL, 10);
        type_par[i] = argv[a++][0];
        val_par[i] = atof(argv[a++]);
    }
    nin = (unsigned)atoi(argv[a++]);
    if (nin > MAXV || a + (int)nin >= argc) die("bad input list");
    for (unsigned i = 0; i < nin; i++) vr_in[i] = (unsigned)strtoul(argv[a++], NULL, 10);
    nout = (unsigned)atoi(argv[a++]);
    if (nout > MAXV || a + (int)nout > argc) die("bad output list");
    for (unsigned i = 0; i < nout; i++) vr_out[i] = (unsigned)strtoul(argv[a++], NULL, 10);
    if ((fmi != 2 && fmi != 3) || !(h > 0) || repeats < 1) die("bad FMI version, step or repeats");

    FILE *f = fopen(in_file, "rb");
    if (!f) die("cannot open %s", in_file);
    fseek(f, 0, SEEK_END);
    const long rows = ftell(f) / (long)(sizeof(double) * nin);
    fseek(f, 0, SEEK_SET);
    if (rows < 2) die("%s: fewer than two rows", in_file);
    double *in = malloc(sizeof(double) * nin * (size_t)rows), *out = malloc(sizeof(double) * nout * (size_t)rows);
    double *times = malloc(sizeof(double) * (size_t)repeats), *cpu = malloc(sizeof(double) * (size_t)repeats);
    if (!in || !out || !times || !cpu) die("out of memory");
    if (fread(in, sizeof(double) * nin, (size_t)rows, f) != (size_t)rows) die("short read of %s", in_file);
    fclose(f);

    lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) die("dlopen %s: %s", so, dlerror());
    void *comp;
    if (fmi == 2) {
        comp = ((fmi2InstantiateTYPE *)sym("fmi2Instantiate"))("replay", fmi2CoSimulation, token, resource,
                                                                &callbacks2, fmi2False, fmi2False);
    } else {
        comp = ((fmi3InstantiateCoSimulationTYPE *)sym("fmi3InstantiateCoSimulation"))(
            "replay", token, resource, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger3, NULL);
    }
    if (!comp) die("instantiation failed");
    fmi2SetRealTYPE *f2SetReal = fmi == 2 ? (fmi2SetRealTYPE *)sym("fmi2SetReal") : NULL;
    fmi2SetIntegerTYPE *f2SetInteger = fmi == 2 ? (fmi2SetIntegerTYPE *)sym("fmi2SetInteger") : NULL;
    fmi2GetRealTYPE *f2GetReal = fmi == 2 ? (fmi2GetRealTYPE *)sym("fmi2GetReal") : NULL;
    fmi3SetFloat64TYPE *f3SetFloat64 = fmi == 3 ? (fmi3SetFloat64TYPE *)sym("fmi3SetFloat64") : NULL;
    fmi3SetInt32TYPE *f3SetInt32 = fmi == 3 ? (fmi3SetInt32TYPE *)sym("fmi3SetInt32") : NULL;
    fmi3GetFloat64TYPE *f3GetFloat64 = fmi == 3 ? (fmi3GetFloat64TYPE *)sym("fmi3GetFloat64") : NULL;
    const Stepper st = stepper(fmi, comp);

    for (int r = 0; r < repeats; r++) {
        if (r > 0) check(fmi == 2 ? ((fmi2ResetTYPE *)sym("fmi2Reset"))(comp)
                                  : ((fmi3ResetTYPE *)sym("fmi3Reset"))(comp), "reset");
        for (unsigned i = 0; i < npar; i++) {
            if (fmi == 2) {
                fmi2Integer iv = (fmi2Integer)val_par[i];
                check(type_par[i] == 'i' ? f2SetInteger(comp, &vr_par[i], 1, &iv)
                                         : f2SetReal(comp, &vr_par[i], 1, &val_par[i]), "set parameter");
            } else {
                fmi3Int32 iv = (fmi3Int32)val_par[i];
                check(type_par[i] == 'i' ? f3SetInt32(comp, &vr_par[i], 1, &iv, 1)
                                         : f3SetFloat64(comp, &vr_par[i], 1, &val_par[i], 1), "set parameter");
            }
        }
        if (fmi == 2) {
            check(((fmi2SetupExperimentTYPE *)sym("fmi2SetupExperiment"))(comp, fmi2False, 0.0, 0.0, fmi2False, 0.0),
                  "fmi2SetupExperiment");
            check(((fmi2EnterInitializationModeTYPE *)sym("fmi2EnterInitializationMode"))(comp), "enter init");
            check(f2SetReal(comp, vr_in, nin, in), "set inputs");
            check(((fmi2ExitInitializationModeTYPE *)sym("fmi2ExitInitializationMode"))(comp), "exit init");
            check(f2GetReal(comp, vr_out, nout, out), "get outputs");
        } else {
            check(((fmi3EnterInitializationModeTYPE *)sym("fmi3EnterInitializationMode"))(comp, fmi3False, 0.0, 0.0,
                                                                                           fmi3False, 0.0), "enter init");
            check(f3SetFloat64(comp, vr_in, nin, in, nin), "set inputs");
            check(((fmi3ExitInitializationModeTYPE *)sym("fmi3ExitInitializationMode"))(comp), "exit init");
            check(f3GetFloat64(comp, vr_out, nout, out, nout), "get outputs");
        }
        double t = 0.0;
        const double t0 = now(), c0 = cpu_now();
        for (long k = 0; k + 1 < rows; k++) {
            master_step(&st, t, h, vr_in, nin, in + (size_t)k * nin, vr_out, nout, out + (size_t)(k + 1) * nout);
            t += h;
        }
        times[r] = now() - t0;
        cpu[r] = cpu_now() - c0;
    }
    qsort(times, (size_t)repeats, sizeof(double), cmp_double);
    qsort(cpu, (size_t)repeats, sizeof(double), cmp_double);
    f = fopen(out_file, "wb");
    if (!f || fwrite(out, sizeof(double) * nout, (size_t)rows, f) != (size_t)rows) die("cannot write %s", out_file);
    fclose(f);
    printf("time %.9f %.9f cpu %.9f %.9f\n", times[0], times[repeats / 2], cpu[0], cpu[repeats / 2]);
    return 0;
}
