/* Version-independent part of the FMI co-simulation glue (implemented in instance.c):
 * creation and destruction of a ModelInstance, the state-machine check, value access by
 * value reference with all legality checks, and the FMU-state (snapshot) helpers.
 * Used by fmi2.c and fmi3.c; never seen by the model files (they only see model.h).
 */
#ifndef NEUROCOSIM_INSTANCE_H
#define NEUROCOSIM_INSTANCE_H

#include "model.h"

/* All states except StartAndEnd. */
#define ANY_INSTANCE_STATE (Instantiated | InitializationMode | StepComplete | StepFailed | Terminated)

/* Allocate (calloc) an instance of allocSize >= sizeof(ModelInstance) bytes, so that the FMI
 * layer can embed ModelInstance as the first member of its own struct (which carries the
 * importer's callbacks; inst->componentEnvironment then points to that adaptor context).
 * Copies instanceName and resourceLocation (may be NULL). Values are NOT initialized yet:
 * the caller installs inst->log / componentEnvironment first, then calls instance_reset() so
 * that messages from model_reset() can already be logged. Returns NULL when out of memory. */
ModelInstance *instance_create(size_t allocSize, const char *instanceName,
                               const char *resourceLocation, bool loggingOn);

/* Start values into v[], time = 0, xs[] = 0, modelFlags = 0, outputsDirty = false,
 * state = Instantiated, then model_reset(). */
void instance_reset(ModelInstance *inst);

/* inst->time = t, and the same value into v[] of the independent variable(s). */
void instance_set_time(ModelInstance *inst, double t);

/* The experiment's stop time from setup (FMI 2 setupExperiment, FMI 3 enterInitializationMode). */
void instance_set_stop_time(ModelInstance *inst, bool defined, double stopTime);

/* OK when a step of h from the FMU time stays within the experiment's stopTime (with a rounding
 * tolerance of 1e-9 relative); Error with a log message otherwise (FMI 2.0 4.2.2, FMI 3.0 4.2.1:
 * stepping beyond a defined stopTime is an error). */
Status instance_check_stop_time(ModelInstance *inst, const char *function, double h);

/* Frees the owned strings and the instance block itself. NULL is ignored. */
void instance_free(ModelInstance *inst);

/* Name of a state for log messages. */
const char *instance_state_name(ModelState state);

/* true when inst->state is in allowedStates; otherwise logs
 * "<function>: not allowed in state <name>" (Error) and returns false. */
bool instance_allowed(ModelInstance *inst, const char *function, int allowedStates);

/* ---- value access (one value per call; the FMI layer converts the C type) ---- */

/* Before a series of gets: recompute outputs if an input/parameter changed and the instance
 * is past Instantiated. */
void instance_prepare_get(ModelInstance *inst);

/* Value of vr as double after range and type checks (Error with a message otherwise).
 * The independent variable returns inst->time. */
Status instance_get_value(ModelInstance *inst, const char *function, unsigned vr, VarType type,
                          double *value);

/* Range, type, causality/variability-versus-state checks, Boolean/Integer domain, then
 * model_check_value(); stores on OK/Warning and marks outputs dirty. */
Status instance_set_value(ModelInstance *inst, const char *function, unsigned vr, VarType type,
                          double value);

/* How the values of an FMI get/set array are stored in C. */
typedef enum {
    REP_DOUBLE,        /* fmi2Real, fmi3Float64 */
    REP_INT32,         /* fmi2Integer, fmi3Int32 */
    REP_INT_BOOLEAN,   /* fmi2Boolean (int; any non-zero is true) */
    REP_C_BOOL         /* fmi3Boolean (bool) */
} ValueRep;

/* instance_get_value / instance_set_value over arrays of n value references, converting from
 * and to the C representation; returns the worst status. Values of refused references are left
 * untouched (get) or not stored (set). The caller has checked the arrays and the state. */
Status instance_get_values(ModelInstance *inst, const char *function, const unsigned int vr[],
                           size_t n, VarType type, ValueRep rep, void *values);
Status instance_set_values(ModelInstance *inst, const char *function, const unsigned int vr[],
                           size_t n, VarType type, ValueRep rep, const void *values);

/* double -> integer without undefined behaviour (NaN -> 0, saturates at the int32 range). */
int32_t instance_to_int32(double value);

/* Worse of two statuses. */
Status instance_worst(Status a, Status b);

/* ---- FMU state (snapshot of the value part of the instance) ---- */

/* Snapshot into *state; reuses *state when it is non-NULL and a valid snapshot, else allocates. */
Status instance_state_get(ModelInstance *inst, const char *function, void **state);
/* Restore a snapshot (state enum, time, v[], xs[], modelFlags, outputsDirty). */
Status instance_state_set(ModelInstance *inst, const char *function, const void *state);
/* Free *state (if non-NULL) and set *state = NULL. */
Status instance_state_free(ModelInstance *inst, const char *function, void **state);

size_t instance_state_serialized_size(void);
Status instance_state_serialize(ModelInstance *inst, const char *function, const void *state,
                                unsigned char *bytes, size_t size);
/* Creates (or overwrites, like instance_state_get) *state from a byte vector made by
 * instance_state_serialize() of the same FMU. */
Status instance_state_deserialize(ModelInstance *inst, const char *function,
                                  const unsigned char *bytes, size_t size, void **state);

#endif
