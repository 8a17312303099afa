/* Shared helpers of the tiny C hosts (host_fmi2.c, host_fmi3.c) that the compliance tests run
 * under AddressSanitizer/UBSan and valgrind: argument parsing, checks that count failures
 * instead of aborting, and dlsym with a NULL check.
 *
 * Usage of both hosts:
 *   host_fmiN <binary.so> <guid/instantiationToken> <resource location> name=vr ...
 * with the value references of F z L V eta xD xB D B hydraulicLimit AT integrator initSteady
 * (taken from the modelDescription.xml by the test), and optionally method=<1|2|3>: the
 * internal integrator every instance runs with (default 1). Exit code 0 = all checks passed;
 * otherwise the number of failed checks (each printed as "FAIL: ..." on stdout).
 */
#ifndef HOST_COMMON_H
#define HOST_COMMON_H

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int g_failures = 0;
static int g_checks = 0;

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

/* value references by name, from the command line */
enum { V_F, V_z, V_L, V_V, V_eta, V_xD, V_xB, V_D, V_B, V_hydraulicLimit, V_AT, V_integrator,
       V_initSteady, V_COUNT };
static const char *VR_NAMES[V_COUNT] = {"F", "z", "L", "V", "eta", "xD", "xB", "D", "B",
                                        "hydraulicLimit", "AT", "integrator", "initSteady"};
static unsigned VR[V_COUNT];
static int g_method = 1;              /* integrator of every instance (method=<n>) */

static int parse_vrs(int argc, char **argv, int first)
{
    int seen[V_COUNT] = {0};
    for (int i = first; i < argc; i++) {
        const char *eq = strchr(argv[i], '=');
        if (!eq) continue;
        if (strncmp(argv[i], "method=", 7) == 0) {
            g_method = atoi(eq + 1);
            continue;
        }
        for (int k = 0; k < V_COUNT; k++) {
            size_t n = strlen(VR_NAMES[k]);
            if ((size_t)(eq - argv[i]) == n && strncmp(argv[i], VR_NAMES[k], n) == 0) {
                VR[k] = (unsigned)strtoul(eq + 1, NULL, 10);
                seen[k] = 1;
            }
        }
    }
    for (int k = 0; k < V_COUNT; k++)
        if (!seen[k]) {
            fprintf(stderr, "missing value reference %s=<vr>\n", VR_NAMES[k]);
            return 0;
        }
    return 1;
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

static int all_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

#endif
