/* FMI 3.0 Co-Simulation API of the NeuroCoSim FMUs (shared glue).
 * One FMU binary = instance.c + this file + one model file + model_vars.c + generated code.
 * Every call is checked against the instance state (states of model.h: Instantiated,
 * InitializationMode, StepComplete = FMI 3 Step Mode, StepFailed = after a failed step /
 * error, Terminated) and refused with a log message "fmi3Xxx: not allowed in state <name>".
 * Variables are scalars of type Float64, Int32 or Boolean only. No event mode, no early return,
 * no clocks, no intermediate update; Model Exchange and Scheduled Execution functions return
 * fmi3Error. Never compile together with fmi2.c.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "instance.h"

#define FMI3_GLUE_MAGIC 0x464D4933u   /* "FMI3" */
#define FMI3_GLUE_DEAD  0xDEADF003u

/* The FMI 3 instance: ModelInstance first, then what the importer gave us. */
typedef struct {
    ModelInstance m;
    uint32_t magic;
    fmi3LogMessageCallback logMessage;  /* may be NULL: then nothing is logged */
    fmi3InstanceEnvironment environment;
} Fmi3Instance;

#define S_ANY        ANY_INSTANCE_STATE
#define S_GET        (InitializationMode | StepComplete | StepFailed | Terminated)  /* not Instantiated */
#define S_SET        (Instantiated | InitializationMode | StepComplete)
#define S_TERMINATE  (StepComplete | StepFailed)

/* ---- logging adaptor ------------------------------------------------------------------------ */

static void log_adaptor(void *componentEnvironment, const char *instanceName, int status,
                        const char *category, const char *message)
{
    Fmi3Instance *w = (Fmi3Instance *)componentEnvironment;
    (void)instanceName;   /* the FMI 3 callback has no instance name argument */
    if (!w || !w->logMessage || !message) return;
    w->logMessage(w->environment, (fmi3Status)status, category, message);
}

static void early_error(fmi3LogMessageCallback logMessageCb, fmi3InstanceEnvironment env,
                        const char *fmt, ...)
{
    char buf[512];
    va_list ap;
    if (!logMessageCb) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof(buf), fmt, ap);
    va_end(ap);
    logMessageCb(env, fmi3Error, "logStatusError", buf);
}

/* ---- instance access -------------------------------------------------------------------------- */

static ModelInstance *get_instance(fmi3Instance instance)
{
    Fmi3Instance *w = (Fmi3Instance *)instance;
    if (!w || w->magic != FMI3_GLUE_MAGIC) return NULL;
    return &w->m;
}

static ModelInstance *checked(fmi3Instance instance, const char *function, int allowedStates)
{
    ModelInstance *inst = get_instance(instance);
    if (!inst) return NULL;
    if (!instance_allowed(inst, function, allowedStates)) return NULL;
    return inst;
}

#define BEGIN(mask)                                                 \
    ModelInstance *inst = checked(instance, __func__, (mask));      \
    if (!inst) return fmi3Error

/* Scalar variables only: nValues must equal nValueReferences; arrays non-NULL when used. */
static bool arrays_ok(ModelInstance *inst, const char *function, const void *vr, size_t nvr,
                      const void *values, size_t nValues)
{
    if (nvr > 0 && (!vr || !values)) {
        logMessage(inst, Error, NULL, "%s: NULL array argument with nValueReferences = %lu",
                   function, (unsigned long)nvr);
        return false;
    }
    if (nValues != nvr) {
        logMessage(inst, Error, NULL,
                   "%s: nValues = %lu must equal nValueReferences = %lu (all variables are scalars)",
                   function, (unsigned long)nValues, (unsigned long)nvr);
        return false;
    }
    return true;
}

static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *what)
{
    ModelInstance *inst = get_instance(instance);
    if (inst) logMessage(inst, Error, NULL, "%s: %s", function, what);
    return fmi3Error;
}

#define NO_ME(i) unsupported((i), __func__, "Model Exchange is not supported by this FMU (Co-Simulation only)")
#define NO_SE(i) unsupported((i), __func__, "Scheduled Execution is not supported by this FMU (Co-Simulation only)")
#define NO_CLOCKS(i) unsupported((i), __func__, "the model has no clocks")
#define NO_EVENTS(i) unsupported((i), __func__, "event mode is not supported by this FMU (eventModeUsed must be false)")

/* Getters/setters of types the model does not have. */
static fmi3Status no_variables(fmi3Instance instance, const char *function, int mask,
                               const void *vr, size_t nvr)
{
    ModelInstance *inst = checked(instance, function, mask);
    if (!inst) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    if (!vr) {
        logMessage(inst, Error, NULL, "%s: valueReferences is NULL", function);
        return fmi3Error;
    }
    logMessage(inst, Error, NULL, "%s: no variables of this type (value reference %u)",
               function, (unsigned)((const fmi3ValueReference *)vr)[0]);
    return fmi3Error;
}

/* ---- common functions ------------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    BEGIN(S_ANY);
    if (nCategories > 0 && !categories) {
        logMessage(inst, Error, NULL, "%s: categories is NULL with nCategories = %lu", __func__,
                   (unsigned long)nCategories);
        return fmi3Error;
    }
    /* categories are not filtered individually: loggingOn switches all OK/Warning messages */
    inst->loggingOn = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessageCb)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn;
    early_error(logMessageCb, instanceEnvironment,
                "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessageCb,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    ModelInstance *inst;
    Fmi3Instance *w;
    (void)visible;
    (void)earlyReturnAllowed;   /* accepted: the FMU simply never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;   /* never called: no intermediate update mode */

    if (!instanceName || instanceName[0] == '\0') {
        early_error(logMessageCb, instanceEnvironment,
                    "fmi3InstantiateCoSimulation: missing instance name");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        early_error(logMessageCb, instanceEnvironment,
                    "fmi3InstantiateCoSimulation: wrong instantiationToken %s, expected %s",
                    instantiationToken ? instantiationToken : "(NULL)", MODEL_GUID);
        return NULL;
    }
    if (eventModeUsed) {
        early_error(logMessageCb, instanceEnvironment,
                    "fmi3InstantiateCoSimulation: eventModeUsed = true is not supported "
                    "(the model has no events)");
        return NULL;
    }

    inst = instance_create(sizeof(Fmi3Instance), instanceName, resourcePath, loggingOn);
    if (!inst) {
        early_error(logMessageCb, instanceEnvironment, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    w = (Fmi3Instance *)inst;
    w->magic = FMI3_GLUE_MAGIC;
    w->logMessage = logMessageCb;
    w->environment = instanceEnvironment;
    inst->log = log_adaptor;
    inst->componentEnvironment = w;
    if (nRequiredIntermediateVariables > 0)
        logMessage(inst, Warning, NULL,
                   "fmi3InstantiateCoSimulation: requiredIntermediateVariables ignored "
                   "(no intermediate update)");
    instance_reset(inst);
    if (model_instantiate(inst) > Warning) {       /* the model logged why */
        w->magic = FMI3_GLUE_DEAD;
        instance_free(inst);
        return NULL;
    }
    return w;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName,
                                               fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessageCb,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    early_error(logMessageCb, instanceEnvironment,
                "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    Fmi3Instance *w = (Fmi3Instance *)instance;
    if (!get_instance(instance)) return;
    w->magic = FMI3_GLUE_DEAD;
    instance_free(&w->m);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    BEGIN(Instantiated);
    (void)toleranceDefined;
    (void)tolerance;   /* fixed internal step: the tolerance is not used */
    if (!isfinite(startTime)) {
        logMessage(inst, Error, NULL, "%s: startTime = %g is not finite", __func__, startTime);
        return fmi3Error;
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        logMessage(inst, Error, NULL, "%s: stopTime = %g is before startTime = %g", __func__,
                   stopTime, startTime);
        return fmi3Error;
    }
    instance_set_time(inst, startTime);
    instance_set_stop_time(inst, stopTimeDefined != 0, stopTime);
    inst->state = InitializationMode;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    Status s;
    BEGIN(InitializationMode);
    s = model_exit_initialization(inst);
    if (s == OK || s == Warning) {
        inst->state = StepComplete;   /* eventModeUsed = false: directly into Step Mode */
        inst->outputsDirty = false;
        return (fmi3Status)s;
    }
    logMessage(inst, Error, NULL, "%s: initialization of the model failed", __func__);
    inst->state = StepFailed;
    return s == Fatal ? fmi3Fatal : (s == Discard ? fmi3Discard : fmi3Error);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return NO_EVENTS(instance); }

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    BEGIN(S_TERMINATE);
    inst->state = Terminated;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    BEGIN(S_ANY);
    instance_reset(inst);
    return fmi3OK;
}

/* ---- get / set of the supported types --------------------------------------------------------- */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    BEGIN(S_GET);
    if (!arrays_ok(inst, __func__, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    return (fmi3Status)instance_get_values(inst, __func__, valueReferences, nValueReferences,
                                                       T_REAL, REP_DOUBLE, values);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    BEGIN(S_GET);
    if (!arrays_ok(inst, __func__, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    return (fmi3Status)instance_get_values(inst, __func__, valueReferences, nValueReferences,
                                                       T_INTEGER, REP_INT32, values);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    BEGIN(S_GET);
    if (!arrays_ok(inst, __func__, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    return (fmi3Status)instance_get_values(inst, __func__, valueReferences, nValueReferences,
                                                       T_BOOLEAN, REP_C_BOOL, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    BEGIN(S_SET);
    if (!arrays_ok(inst, __func__, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    return (fmi3Status)instance_set_values(inst, __func__, valueReferences, nValueReferences,
                                                       T_REAL, REP_DOUBLE, values);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    BEGIN(S_SET);
    if (!arrays_ok(inst, __func__, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    return (fmi3Status)instance_set_values(inst, __func__, valueReferences, nValueReferences,
                                                       T_INTEGER, REP_INT32, values);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    BEGIN(S_SET);
    if (!arrays_ok(inst, __func__, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    return (fmi3Status)instance_set_values(inst, __func__, valueReferences, nValueReferences,
                                                       T_BOOLEAN, REP_C_BOOL, values);
}

/* ---- get / set of types the model does not have --------------------------------------------- */

#define NO_TYPE_GET(fn, T)                                                                    \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                  size_t nValueReferences, T values[], size_t nValues)                         \
    {                                                                                         \
        (void)values; (void)nValues;                                                          \
        return no_variables(instance, #fn, S_GET, valueReferences, nValueReferences);         \
    }
#define NO_TYPE_SET(fn, T)                                                                    \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                  size_t nValueReferences, const T values[], size_t nValues)                   \
    {                                                                                         \
        (void)values; (void)nValues;                                                          \
        return no_variables(instance, #fn, S_SET, valueReferences, nValueReferences);         \
    }

NO_TYPE_GET(fmi3GetFloat32, fmi3Float32)
NO_TYPE_GET(fmi3GetInt8, fmi3Int8)
NO_TYPE_GET(fmi3GetUInt8, fmi3UInt8)
NO_TYPE_GET(fmi3GetInt16, fmi3Int16)
NO_TYPE_GET(fmi3GetUInt16, fmi3UInt16)
NO_TYPE_GET(fmi3GetUInt32, fmi3UInt32)
NO_TYPE_GET(fmi3GetInt64, fmi3Int64)
NO_TYPE_GET(fmi3GetUInt64, fmi3UInt64)
NO_TYPE_GET(fmi3GetString, fmi3String)

NO_TYPE_SET(fmi3SetFloat32, fmi3Float32)
NO_TYPE_SET(fmi3SetInt8, fmi3Int8)
NO_TYPE_SET(fmi3SetUInt8, fmi3UInt8)
NO_TYPE_SET(fmi3SetInt16, fmi3Int16)
NO_TYPE_SET(fmi3SetUInt16, fmi3UInt16)
NO_TYPE_SET(fmi3SetUInt32, fmi3UInt32)
NO_TYPE_SET(fmi3SetInt64, fmi3Int64)
NO_TYPE_SET(fmi3SetUInt64, fmi3UInt64)
NO_TYPE_SET(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, __func__, S_GET, valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, __func__, S_SET, valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, __func__, S_GET, valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, __func__, S_SET, valueReferences, nValueReferences);
}

/* ---- variable dependencies --------------------------------------------------------------------- */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    return unsupported(instance, __func__,
                       "not supported (dependencies are given in modelDescription.xml)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return unsupported(instance, __func__,
                       "not supported (dependencies are given in modelDescription.xml)");
}

/* ---- FMU state ------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN(S_ANY);
    return (fmi3Status)instance_state_get(inst, __func__, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    BEGIN(S_ANY);
    return (fmi3Status)instance_state_set(inst, __func__, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN(S_ANY);
    return (fmi3Status)instance_state_free(inst, __func__, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    BEGIN(S_ANY);
    (void)FMUState;
    if (!size) {
        logMessage(inst, Error, NULL, "%s: size is NULL", __func__);
        return fmi3Error;
    }
    *size = instance_state_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    BEGIN(S_ANY);
    return (fmi3Status)instance_state_serialize(inst, __func__, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    BEGIN(S_ANY);
    return (fmi3Status)instance_state_deserialize(inst, __func__, serializedState, size,
                                                  FMUState);
}

/* ---- derivatives ----------------------------------------------------------------------------- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(instance, __func__, "directional derivatives are not provided by this FMU");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(instance, __func__, "adjoint derivatives are not provided by this FMU");
}

/* ---- configuration mode, clocks, discrete states: not supported ---------------------------- */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, __func__, "the model has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, __func__, "the model has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return NO_CLOCKS(instance);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { return NO_EVENTS(instance); }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined; (void)nextEventTime;
    return NO_EVENTS(instance);
}

/* ---- Model Exchange: not supported -------------------------------------------------------- */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { return NO_ME(instance); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return NO_ME(instance);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return NO_ME(instance);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return NO_ME(instance);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives; (void)nContinuousStates;
    return NO_ME(instance);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    (void)eventIndicators; (void)nEventIndicators;
    return NO_ME(instance);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return NO_ME(instance);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    (void)nominals; (void)nContinuousStates;
    return NO_ME(instance);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return NO_ME(instance);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return NO_ME(instance);
}

/* ---- Co-Simulation ------------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    BEGIN(S_ANY);
    logMessage(inst, Error, NULL, "%s: not allowed in state %s (event mode is not used)",
               __func__, instance_state_name(inst->state));
    return fmi3Error;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return unsupported(instance, __func__,
                       "output derivatives are not supported (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    const double t = currentCommunicationPoint, h = communicationStepSize;
    Status s;
    BEGIN(StepComplete);
    (void)noSetFMUStatePriorToCurrentPoint;

    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        logMessage(inst, Error, NULL, "%s: NULL output argument", __func__);
        return fmi3Error;
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->time;

    if (!(h > 0.0) || !isfinite(h)) {
        logMessage(inst, Error, NULL, "%s: communicationStepSize = %g must be positive and finite",
                   __func__, h);
        return fmi3Error;
    }
    if (!isfinite(t) || fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(inst->time))) {
        logMessage(inst, Error, NULL,
                   "%s: currentCommunicationPoint = %.17g does not match the FMU time %.17g",
                   __func__, t, inst->time);
        return fmi3Error;
    }
    if (instance_check_stop_time(inst, __func__, h) != OK) return fmi3Error;
    s = model_do_step(inst, h);
    if (s == OK || s == Warning) {
        instance_set_time(inst, t + h);
        inst->outputsDirty = false;
        *lastSuccessfulTime = inst->time;
        return (fmi3Status)s;
    }
    inst->state = StepFailed;
    logMessage(inst, Error, NULL, "%s: step from t = %g with h = %g failed", __func__, t, h);
    return s == Fatal ? fmi3Fatal : (s == Discard ? fmi3Discard : fmi3Error);
}

/* ---- Scheduled Execution: not supported ----------------------------------------------------- */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return NO_SE(instance);
}
