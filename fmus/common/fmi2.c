/* FMI 2.0 Co-Simulation API of the NeuroCoSim FMUs (shared glue).
 * One FMU binary = instance.c + this file + one model file + model_vars.c + generated code.
 * Every call is checked against the instance state (states of model.h: Instantiated,
 * InitializationMode, StepComplete = FMI 2 slaveInitialized, StepFailed = stepFailed / error,
 * Terminated) and refused with a log message "fmi2Xxx: not allowed in state <name>".
 * Model-exchange functions, input/output derivatives, directional derivatives and asynchronous
 * stepping are not supported and return fmi2Error. Never compile together with fmi3.c.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"

#define FMI2_GLUE_MAGIC 0x464D4932u   /* "FMI2" */
#define FMI2_GLUE_DEAD  0xDEADF002u

/* The FMI 2 instance: ModelInstance first, then what the importer gave us. */
typedef struct {
    ModelInstance m;
    uint32_t magic;
    fmi2CallbackLogger logger;          /* may be NULL: then nothing is logged */
    fmi2ComponentEnvironment environment;
} Fmi2Instance;

/* States in which the calls are allowed */
#define S_ANY        ANY_INSTANCE_STATE
#define S_GET        (InitializationMode | StepComplete | StepFailed | Terminated)  /* not Instantiated */
#define S_SET        (Instantiated | InitializationMode | StepComplete)
#define S_TERMINATE  (StepComplete | StepFailed)
#define S_STATUS     (StepComplete | StepFailed | Terminated)

/* ---- logging adaptor ---------------------------------------------------------------------- */

/* The FMI 2 logger treats the message as a printf format: escape '%' before passing it. */
static void call_logger(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name,
                        fmi2Status status, const char *category, const char *message)
{
    size_t n = 0, pct = 0;
    const char *p;
    char *esc, *q;

    if (!logger) return;
    for (p = message; *p; p++, n++)
        if (*p == '%') pct++;
    if (pct == 0) {
        logger(env, name, status, category, message);
        return;
    }
    esc = (char *)malloc(n + pct + 1);
    if (!esc) {
        logger(env, name, status, category, "(message dropped: out of memory)");
        return;
    }
    for (p = message, q = esc; *p; p++) {
        *q++ = *p;
        if (*p == '%') *q++ = '%';
    }
    *q = '\0';
    logger(env, name, status, category, esc);
    free(esc);
}

static void log_adaptor(void *componentEnvironment, const char *instanceName, int status,
                        const char *category, const char *message)
{
    Fmi2Instance *w = (Fmi2Instance *)componentEnvironment;
    if (!w || !message) return;
    call_logger(w->logger, w->environment, instanceName, (fmi2Status)status, category, message);
}

/* Logging before an instance exists (fmi2Instantiate refusals). */
static void early_error(const fmi2CallbackFunctions *functions, const char *name,
                        const char *fmt, ...)
{
    char buf[512];
    va_list ap;
    if (!functions || !functions->logger) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof(buf), fmt, ap);
    va_end(ap);
    call_logger(functions->logger, functions->componentEnvironment, name ? name : "?", fmi2Error,
                "logStatusError", buf);
}

/* ---- instance access --------------------------------------------------------------------- */

static ModelInstance *get_instance(fmi2Component c)
{
    Fmi2Instance *w = (Fmi2Instance *)c;
    if (!w || w->magic != FMI2_GLUE_MAGIC) return NULL;
    return &w->m;
}

/* NULL when c is not an instance or the call is not allowed in its state (logged). */
static ModelInstance *checked(fmi2Component c, const char *function, int allowedStates)
{
    ModelInstance *inst = get_instance(c);
    if (!inst) return NULL;
    if (!instance_allowed(inst, function, allowedStates)) return NULL;
    return inst;
}

#define BEGIN(mask)                                                 \
    ModelInstance *inst = checked(c, __func__, (mask));             \
    if (!inst) return fmi2Error

static bool arrays_ok(ModelInstance *inst, const char *function, const void *vr, size_t nvr,
                      const void *values)
{
    if (nvr > 0 && (!vr || !values)) {
        logMessage(inst, Error, NULL, "%s: NULL array argument with nvr = %lu", function,
                   (unsigned long)nvr);
        return false;
    }
    return true;
}

static fmi2Status unsupported(fmi2Component c, const char *function, const char *what)
{
    ModelInstance *inst = get_instance(c);
    if (inst) logMessage(inst, Error, NULL, "%s: %s", function, what);
    return fmi2Error;
}

#define NO_ME(c) unsupported((c), __func__, "Model Exchange is not supported by this FMU (Co-Simulation only)")

/* ---- common functions -------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    BEGIN(S_ANY);
    if (nCategories > 0 && !categories) {
        logMessage(inst, Error, NULL, "%s: categories is NULL with nCategories = %lu", __func__,
                   (unsigned long)nCategories);
        return fmi2Error;
    }
    /* categories are not filtered individually: loggingOn switches all OK/Warning messages */
    inst->loggingOn = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    ModelInstance *inst;
    Fmi2Instance *w;
    (void)visible;

    if (!functions) return NULL;   /* cannot even log */
    if (!instanceName || instanceName[0] == '\0') {
        early_error(functions, instanceName, "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        early_error(functions, instanceName,
                    "fmi2Instantiate: this FMU supports Co-Simulation only (fmuType = %d)",
                    (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        early_error(functions, instanceName, "fmi2Instantiate: wrong GUID %s, expected %s",
                    fmuGUID ? fmuGUID : "(NULL)", MODEL_GUID);
        return NULL;
    }

    inst = instance_create(sizeof(Fmi2Instance), instanceName, fmuResourceLocation,
                           loggingOn != fmi2False);
    if (!inst) {
        early_error(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    w = (Fmi2Instance *)inst;
    w->magic = FMI2_GLUE_MAGIC;
    w->logger = functions->logger;
    w->environment = functions->componentEnvironment;
    inst->log = log_adaptor;
    inst->componentEnvironment = w;
    instance_reset(inst);
    if (model_instantiate(inst) > Warning) {       /* the model logged why */
        w->magic = FMI2_GLUE_DEAD;
        instance_free(inst);
        return NULL;
    }
    return w;
}

void fmi2FreeInstance(fmi2Component c)
{
    Fmi2Instance *w = (Fmi2Instance *)c;
    if (!get_instance(c)) return;
    w->magic = FMI2_GLUE_DEAD;
    instance_free(&w->m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime)
{
    BEGIN(Instantiated);
    (void)toleranceDefined;
    (void)tolerance;   /* fixed internal step: the tolerance is not used */
    if (!isfinite(startTime)) {
        logMessage(inst, Error, NULL, "%s: startTime = %g is not finite", __func__, startTime);
        return fmi2Error;
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        logMessage(inst, Error, NULL, "%s: stopTime = %g is before startTime = %g", __func__,
                   stopTime, startTime);
        return fmi2Error;
    }
    instance_set_time(inst, startTime);
    instance_set_stop_time(inst, stopTimeDefined != 0, stopTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BEGIN(Instantiated);
    inst->state = InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Status s;
    BEGIN(InitializationMode);
    s = model_exit_initialization(inst);
    if (s == OK || s == Warning) {
        inst->state = StepComplete;
        inst->outputsDirty = false;
        return (fmi2Status)s;
    }
    logMessage(inst, Error, NULL, "%s: initialization of the model failed", __func__);
    inst->state = StepFailed;
    return s == Fatal ? fmi2Fatal : (s == Discard ? fmi2Discard : fmi2Error);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BEGIN(S_TERMINATE);
    inst->state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN(S_ANY);
    instance_reset(inst);
    return fmi2OK;
}

/* ---- get / set ------------------------------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    BEGIN(S_GET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    return (fmi2Status)instance_get_values(inst, __func__, vr, nvr, T_REAL, REP_DOUBLE, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    BEGIN(S_GET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    return (fmi2Status)instance_get_values(inst, __func__, vr, nvr, T_INTEGER, REP_INT32, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    BEGIN(S_GET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    return (fmi2Status)instance_get_values(inst, __func__, vr, nvr, T_BOOLEAN, REP_INT_BOOLEAN, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    BEGIN(S_GET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logMessage(inst, Error, NULL, "%s: the model has no String variables", __func__);
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    BEGIN(S_SET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    return (fmi2Status)instance_set_values(inst, __func__, vr, nvr, T_REAL, REP_DOUBLE, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    BEGIN(S_SET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    return (fmi2Status)instance_set_values(inst, __func__, vr, nvr, T_INTEGER, REP_INT32, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    BEGIN(S_SET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    return (fmi2Status)instance_set_values(inst, __func__, vr, nvr, T_BOOLEAN, REP_INT_BOOLEAN, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    BEGIN(S_SET);
    if (!arrays_ok(inst, __func__, vr, nvr, value)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logMessage(inst, Error, NULL, "%s: the model has no String variables", __func__);
    return fmi2Error;
}

/* ---- FMU state ------------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN(S_ANY);
    return (fmi2Status)instance_state_get(inst, __func__, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    BEGIN(S_ANY);
    return (fmi2Status)instance_state_set(inst, __func__, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN(S_ANY);
    return (fmi2Status)instance_state_free(inst, __func__, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN(S_ANY);
    (void)FMUstate;
    if (!size) {
        logMessage(inst, Error, NULL, "%s: size is NULL", __func__);
        return fmi2Error;
    }
    *size = instance_state_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    BEGIN(S_ANY);
    return (fmi2Status)instance_state_serialize(inst, __func__, FMUstate,
                                                (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    BEGIN(S_ANY);
    return (fmi2Status)instance_state_deserialize(
        inst, __func__, (const unsigned char *)serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown;
    (void)dvKnown; (void)dvUnknown;
    return unsupported(c, __func__, "directional derivatives are not provided by this FMU");
}

/* ---- Model Exchange: not supported ----------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) { return NO_ME(c); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    (void)eventInfo;
    return NO_ME(c);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return NO_ME(c); }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return NO_ME(c);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    (void)time;
    return NO_ME(c);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    (void)x; (void)nx;
    return NO_ME(c);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    (void)derivatives; (void)nx;
    return NO_ME(c);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators; (void)ni;
    return NO_ME(c);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    (void)x; (void)nx;
    return NO_ME(c);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    (void)x_nominal; (void)nx;
    return NO_ME(c);
}

/* ---- Co-Simulation ------------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, __func__, "input derivatives are not supported (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, __func__, "output derivatives are not supported (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    const double t = currentCommunicationPoint, h = communicationStepSize;
    Status s;
    BEGIN(StepComplete);
    (void)noSetFMUStatePriorToCurrentPoint;

    if (!(h > 0.0) || !isfinite(h)) {
        logMessage(inst, Error, NULL, "%s: communicationStepSize = %g must be positive and finite",
                   __func__, h);
        return fmi2Error;
    }
    if (!isfinite(t) || fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(inst->time))) {
        logMessage(inst, Error, NULL,
                   "%s: currentCommunicationPoint = %.17g does not match the FMU time %.17g",
                   __func__, t, inst->time);
        return fmi2Error;
    }
    if (instance_check_stop_time(inst, __func__, h) != OK) return fmi2Error;
    s = model_do_step(inst, h);
    if (s == OK || s == Warning) {
        instance_set_time(inst, t + h);
        inst->outputsDirty = false;
        return (fmi2Status)s;
    }
    inst->state = StepFailed;
    logMessage(inst, Error, NULL, "%s: step from t = %g with h = %g failed", __func__, t, h);
    return s == Fatal ? fmi2Fatal : (s == Discard ? fmi2Discard : fmi2Error);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    BEGIN(S_ANY);
    logMessage(inst, Error, NULL, "%s: not allowed in state %s (fmi2DoStep never returns fmi2Pending)",
               __func__, instance_state_name(inst->state));
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN(S_STATUS);
    if (!value) {
        logMessage(inst, Error, NULL, "%s: value is NULL", __func__);
        return fmi2Error;
    }
    logMessage(inst, Warning, NULL, "%s: status kind %d not available (no asynchronous steps)",
               __func__, (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN(S_STATUS);
    if (!value) {
        logMessage(inst, Error, NULL, "%s: value is NULL", __func__);
        return fmi2Error;
    }
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->time;
        return fmi2OK;
    }
    logMessage(inst, Warning, NULL, "%s: status kind %d not available", __func__, (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    BEGIN(S_STATUS);
    if (!value) {
        logMessage(inst, Error, NULL, "%s: value is NULL", __func__);
        return fmi2Error;
    }
    logMessage(inst, Warning, NULL, "%s: status kind %d not available", __func__, (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN(S_STATUS);
    if (!value) {
        logMessage(inst, Error, NULL, "%s: value is NULL", __func__);
        return fmi2Error;
    }
    if (s == fmi2Terminated) {   /* the FMU never asks the master to stop */
        *value = fmi2False;
        return fmi2OK;
    }
    logMessage(inst, Warning, NULL, "%s: status kind %d not available", __func__, (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN(S_STATUS);
    if (!value) {
        logMessage(inst, Error, NULL, "%s: value is NULL", __func__);
        return fmi2Error;
    }
    logMessage(inst, Warning, NULL, "%s: status kind %d not available", __func__, (int)s);
    return fmi2Discard;
}
