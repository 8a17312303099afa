/* Contract between the shared FMI 2.0 / 3.0 co-simulation glue (fmi2.c, fmi3.c, instance.c)
 * and one model file (e.g. fmus/column/column.c).
 *
 * Every FMU is one model file + a generated "model_config.h" (sizes, identifiers) +
 * a generated "model_vars.c" (the variable table, generated from the same Python list as the
 * modelDescription.xml, so the two cannot disagree).
 *
 * Values of all variables live in inst->v[], indexed by value reference (vr = index into
 * MODEL_VARS, 0-based). vr 0 is always the independent variable "time" (causality independent).
 * Integer and Boolean variables are stored as doubles (0.0 / 1.0 for Booleans).
 */
#ifndef NEUROCOSIM_MODEL_H
#define NEUROCOSIM_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "model_config.h"   /* MODEL_IDENTIFIER, MODEL_GUID, MODEL_NVARS, MODEL_NSTATES,
                               MODEL_NWORK (size of a scratch double array, may be 0) */

typedef enum { OK = 0, Warning = 1, Discard = 2, Error = 3, Fatal = 4 } Status;  /* = fmi2Status = fmi3Status */

typedef enum { T_REAL, T_INTEGER, T_BOOLEAN } VarType;
typedef enum { C_PARAMETER, C_CALCULATED_PARAMETER, C_INPUT, C_OUTPUT, C_LOCAL, C_INDEPENDENT } Causality;
typedef enum { V_CONSTANT, V_FIXED, V_TUNABLE, V_DISCRETE, V_CONTINUOUS } Variability;

typedef struct {
    const char *name;
    VarType type;
    Causality causality;
    Variability variability;
    double start;          /* start value (also for outputs/locals: the value before initialization) */
    double min, max;       /* declared range; -INFINITY / INFINITY when none */
} VarInfo;

extern const VarInfo MODEL_VARS[MODEL_NVARS];

typedef enum {
    StartAndEnd        = 1 << 0,
    Instantiated       = 1 << 1,
    InitializationMode = 1 << 2,
    StepComplete       = 1 << 3,  /* FMI 2 "slaveInitialized"/FMI 3 "stepMode" */
    StepFailed         = 1 << 4,
    Terminated         = 1 << 5
} ModelState;

typedef void (*LogFn)(void *componentEnvironment, const char *instanceName, int status,
                      const char *category, const char *message);

typedef struct ModelInstance {
    const char *instanceName;      /* owned copy */
    char *resourceLocation;        /* owned copy, may be NULL */
    void *componentEnvironment;
    LogFn log;                     /* adaptor set by fmi2.c / fmi3.c; may be NULL */
    bool loggingOn;
    ModelState state;
    double time;                   /* current communication point, s */
    bool stopTimeDefined;          /* the experiment's stopTime (setup), not part of the FMU state */
    double stopTime;
    double v[MODEL_NVARS];         /* all variable values by value reference */
    double xs[MODEL_NSTATES > 0 ? MODEL_NSTATES : 1];   /* continuous states of the model and
                                   whatever else the next doStep depends on (the plants: RODAS3's
                                   step-size proposal), so that FMU states carry it */
    double work[MODEL_NWORK > 0 ? MODEL_NWORK : 1];     /* model scratch space, not part of the FMU state */
    bool outputsDirty;             /* an input changed since outputs were last computed */
    int modelFlags;                /* model-private flags that ARE part of the FMU state */
} ModelInstance;

/* Logging helper implemented by the glue (instance.c): printf-style, honours loggingOn for
 * OK/Warning messages, always forwards Error/Fatal. */
void logMessage(ModelInstance *inst, Status status, const char *category, const char *fmt, ...);

/* The usual model_check_value, implemented by the glue (instance.c) for every model to call:
 * NaN/Inf refused, Integer domain, declared [min, max] — inputs (they come from other blocks)
 * clamped with a warning, everything else refused with an error; each with a log message. */
Status check_declared_value(ModelInstance *inst, unsigned vr, double *value);

/* Path of the file `name` in the FMU's resources folder, from inst->resourceLocation (FMI 2: a
 * file:// URI, percent-encoded; FMI 3: a path ending in a separator). Writes at most n bytes
 * (NUL included) into out; returns 0, or -1 (with an Error log message) when there is no
 * resource location, it is not a local file URI, or the path does not fit. */
int resource_path(ModelInstance *inst, const char *name, char *out, size_t n);

/* ---- implemented by each model file ---- */

/* Called once per instance right after instantiation (after the first model_reset), e.g. to
 * check the files in resources/. Error (with a log message) makes the instantiation fail: the
 * glue frees the instance and fmi2Instantiate / fmi3InstantiateCoSimulation return NULL. */
Status model_instantiate(ModelInstance *inst);

/* Called after the table's start values were copied into v[] (instantiate and reset). */
void model_reset(ModelInstance *inst);

/* Called by set* for every vr before the value is stored, in the states where setting it is
 * legal. May clamp *value (return Warning, with a log message) or refuse (return Error, log,
 * value not stored). The model decides about NaN/Inf and ranges; the glue only checks
 * causality/variability against the instance state and the Boolean/Integer domain. */
Status model_check_value(ModelInstance *inst, unsigned vr, double *value);

/* Exit of initialization mode: compute the initial state (e.g. steady state) and outputs. */
Status model_exit_initialization(ModelInstance *inst);

/* Advance the model states from inst->time to inst->time + h (h > 0); the glue then advances
 * inst->time on OK/Warning. Must recompute outputs before returning. */
Status model_do_step(ModelInstance *inst, double h);

/* Recompute outputs and locals in v[] from xs[] and the current inputs. The glue calls it before
 * a get* when outputsDirty is set (direct feedthrough of inputs into outputs). */
void model_update_outputs(ModelInstance *inst);

#endif
