/* Version-independent part of the FMI 2.0 / 3.0 co-simulation glue: ModelInstance creation and
 * destruction, logging (logMessage of model.h), the state-machine check, value access by value
 * reference with the causality/variability rules of the FMI standard, and FMU-state snapshots
 * with their serialization. Compiled into every FMU together with exactly one of fmi2.c / fmi3.c.
 * No global mutable state: everything lives in the ModelInstance.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"

/* ------------------------------------------------------------------------------------------ */
/* creation / destruction                                                                     */

static char *copy_string(const char *s)
{
    size_t n;
    char *c;
    if (!s) return NULL;
    n = strlen(s);
    c = (char *)malloc(n + 1);
    if (c) memcpy(c, s, n + 1);
    return c;
}

ModelInstance *instance_create(size_t allocSize, const char *instanceName,
                               const char *resourceLocation, bool loggingOn)
{
    ModelInstance *inst;
    char *name;

    if (allocSize < sizeof(ModelInstance)) allocSize = sizeof(ModelInstance);
    inst = (ModelInstance *)calloc(1, allocSize);
    if (!inst) return NULL;

    name = copy_string(instanceName ? instanceName : "");
    if (!name) {
        free(inst);
        return NULL;
    }
    inst->instanceName = name;
    if (resourceLocation) {
        inst->resourceLocation = copy_string(resourceLocation);
        if (!inst->resourceLocation) {
            free(name);
            free(inst);
            return NULL;
        }
    }
    inst->loggingOn = loggingOn;
    inst->state = StartAndEnd;
    return inst;
}

static void set_time(ModelInstance *inst, double t)
{
    unsigned i;
    inst->time = t;
    for (i = 0; i < MODEL_NVARS; i++)
        if (MODEL_VARS[i].causality == C_INDEPENDENT) inst->v[i] = t;
}

void instance_set_time(ModelInstance *inst, double t)
{
    if (inst) set_time(inst, t);
}

void instance_reset(ModelInstance *inst)
{
    unsigned i;
    if (!inst) return;
    for (i = 0; i < MODEL_NVARS; i++) inst->v[i] = MODEL_VARS[i].start;
    memset(inst->xs, 0, sizeof(inst->xs));
    memset(inst->work, 0, sizeof(inst->work));
    inst->modelFlags = 0;
    inst->outputsDirty = true;          /* outputs are computed at the first get from initialization mode on */
    inst->state = Instantiated;
    inst->stopTimeDefined = false;
    inst->stopTime = 0.0;
    set_time(inst, 0.0);
    model_reset(inst);
}

void instance_set_stop_time(ModelInstance *inst, bool defined, double stopTime)
{
    inst->stopTimeDefined = defined;
    inst->stopTime = defined ? stopTime : 0.0;
}

Status instance_check_stop_time(ModelInstance *inst, const char *function, double h)
{
    const double end = inst->time + h;
    if (!inst->stopTimeDefined || end <= inst->stopTime + 1e-9 * fmax(1.0, fabs(inst->stopTime))) return OK;
    logMessage(inst, Error, NULL, "%s: a step from t = %.17g by %.17g ends at %.17g, past the experiment's "
               "stopTime = %.17g", function, inst->time, h, end, inst->stopTime);
    return Error;
}

void instance_free(ModelInstance *inst)
{
    if (!inst) return;
    free((void *)inst->instanceName);
    free(inst->resourceLocation);
    inst->instanceName = NULL;
    inst->resourceLocation = NULL;
    inst->log = NULL;
    inst->state = StartAndEnd;
    free(inst);
}

/* ------------------------------------------------------------------------------------------ */
/* resources                                                                                  */

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

int resource_path(ModelInstance *inst, const char *name, char *out, size_t n)
{
    const char *loc = inst->resourceLocation;
    size_t k = 0;
    bool uri;
    if (!loc || !*loc) {
        logMessage(inst, Error, NULL, "the importer gave no resource location: cannot read resources/%s", name);
        return -1;
    }
    uri = strncmp(loc, "file:", 5) == 0;
    if (uri) {                       /* file:///p, file://localhost/p or file:/p (RFC 8089) */
        loc += 5;
        if (strncmp(loc, "//localhost/", 12) == 0) loc += 11;
        else if (strncmp(loc, "///", 3) == 0) loc += 2;
        else if (strncmp(loc, "//", 2) == 0) {
            logMessage(inst, Error, NULL, "resource location %s is not a local file URI", inst->resourceLocation);
            return -1;
        }
    } else if (strstr(loc, "://")) {
        logMessage(inst, Error, NULL, "resource location %s is not a local file URI", inst->resourceLocation);
        return -1;
    }
    for (; *loc; loc++) {
        int hi, lo;
        char ch = *loc;
        if (uri && ch == '%' && (hi = hex_value(loc[1])) >= 0 && (lo = hex_value(loc[2])) >= 0) {
            ch = (char)(hi * 16 + lo);
            loc += 2;
        }
        if (k + 1 >= n) goto too_long;
        out[k++] = ch;
    }
    if (k == 0 || out[k - 1] != '/') {
        if (k + 1 >= n) goto too_long;
        out[k++] = '/';
    }
    if (k + strlen(name) + 1 > n) goto too_long;
    memcpy(out + k, name, strlen(name) + 1);
    return 0;
too_long:
    logMessage(inst, Error, NULL, "path of resources/%s is too long", name);
    return -1;
}

/* ------------------------------------------------------------------------------------------ */
/* logging                                                                                    */

static const char *default_category(Status status)
{
    switch (status) {
    case OK:      return "logAll";
    case Warning: return "logStatusWarning";
    case Discard: return "logStatusDiscard";
    case Error:   return "logStatusError";
    case Fatal:   return "logStatusFatal";
    }
    return "logAll";
}

void logMessage(ModelInstance *inst, Status status, const char *category, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    int n;

    if (!inst || !inst->log || !fmt) return;
    if ((status == OK || status == Warning) && !inst->loggingOn) return;
    if (!category) category = default_category(status);

    va_start(ap, fmt);
    n = vsnprintf(buf, sizeof(buf), fmt, ap);
    va_end(ap);
    if (n < 0) return;

    if ((size_t)n >= sizeof(buf)) {
        char *big = (char *)malloc((size_t)n + 1);
        if (big) {
            va_start(ap, fmt);
            vsnprintf(big, (size_t)n + 1, fmt, ap);
            va_end(ap);
            inst->log(inst->componentEnvironment, inst->instanceName, (int)status, category, big);
            free(big);
            return;
        }
        /* out of memory: forward the truncated text */
    }
    inst->log(inst->componentEnvironment, inst->instanceName, (int)status, category, buf);
}

/* ------------------------------------------------------------------------------------------ */
/* state machine                                                                              */

const char *instance_state_name(ModelState state)
{
    switch (state) {
    case StartAndEnd:        return "StartAndEnd";
    case Instantiated:       return "Instantiated";
    case InitializationMode: return "InitializationMode";
    case StepComplete:       return "StepComplete";
    case StepFailed:         return "StepFailed";
    case Terminated:         return "Terminated";
    }
    return "unknown";
}

bool instance_allowed(ModelInstance *inst, const char *function, int allowedStates)
{
    if (!inst) return false;
    if (((int)inst->state & allowedStates) == 0) {
        logMessage(inst, Error, NULL, "%s: not allowed in state %s", function,
                   instance_state_name(inst->state));
        return false;
    }
    return true;
}

Status instance_worst(Status a, Status b)
{
    return a > b ? a : b;
}

/* ------------------------------------------------------------------------------------------ */
/* value access                                                                               */

static const char *type_name(VarType t)
{
    switch (t) {
    case T_REAL:    return "Real/Float64";
    case T_INTEGER: return "Integer/Int32";
    case T_BOOLEAN: return "Boolean";
    }
    return "?";
}

static const char *kind_name(const VarInfo *vi)
{
    if (vi->variability == V_CONSTANT) return "constant";
    switch (vi->causality) {
    case C_PARAMETER:            return vi->variability == V_TUNABLE ? "tunable parameter"
                                                                     : "fixed parameter";
    case C_CALCULATED_PARAMETER: return "calculated parameter";
    case C_INPUT:                return "input";
    case C_OUTPUT:               return "output";
    case C_LOCAL:                return "local variable";
    case C_INDEPENDENT:          return "independent variable";
    }
    return "variable";
}

/* States in which the importer may set a variable (FMI 2.0 section 4.2.4, FMI 3.0 section 4.2:
 * parameters and inputs (start values exact/approx) in Instantiated and InitializationMode;
 * after initialization only inputs and tunable parameters; never constants, calculated
 * parameters, outputs, locals or the independent variable). */
static int settable_states(const VarInfo *vi)
{
    if (vi->variability == V_CONSTANT) return 0;
    switch (vi->causality) {
    case C_PARAMETER:
        return vi->variability == V_TUNABLE ? (Instantiated | InitializationMode | StepComplete)
                                            : (Instantiated | InitializationMode);
    case C_INPUT:
        return Instantiated | InitializationMode | StepComplete;
    default:
        return 0;
    }
}

static bool check_vr(ModelInstance *inst, const char *function, unsigned vr, VarType type)
{
    if (vr >= (unsigned)MODEL_NVARS) {
        logMessage(inst, Error, NULL, "%s: value reference %u out of range (0..%u)", function, vr,
                   (unsigned)MODEL_NVARS - 1u);
        return false;
    }
    if (MODEL_VARS[vr].type != type) {
        logMessage(inst, Error, NULL, "%s: variable '%s' (vr %u) is of type %s, not %s", function,
                   MODEL_VARS[vr].name, vr, type_name(MODEL_VARS[vr].type), type_name(type));
        return false;
    }
    return true;
}

void instance_prepare_get(ModelInstance *inst)
{
    if (!inst) return;
    if (inst->outputsDirty && inst->state != Instantiated && inst->state != StartAndEnd) {
        model_update_outputs(inst);
        inst->outputsDirty = false;
    }
}

Status instance_get_value(ModelInstance *inst, const char *function, unsigned vr, VarType type,
                          double *value)
{
    if (!inst || !value) return Error;
    if (!check_vr(inst, function, vr, type)) return Error;
    if (MODEL_VARS[vr].causality == C_INDEPENDENT)
        *value = inst->time;
    else
        *value = inst->v[vr];
    return OK;
}

Status instance_set_value(ModelInstance *inst, const char *function, unsigned vr, VarType type,
                          double value)
{
    const VarInfo *vi;
    Status s;

    if (!inst) return Error;
    if (!check_vr(inst, function, vr, type)) return Error;
    vi = &MODEL_VARS[vr];
    if (((int)inst->state & settable_states(vi)) == 0) {
        logMessage(inst, Error, NULL, "%s: variable '%s' (vr %u, %s) cannot be set in state %s",
                   function, vi->name, vr, kind_name(vi), instance_state_name(inst->state));
        return Error;
    }
    if (type == T_BOOLEAN) value = (value != 0.0) ? 1.0 : 0.0;

    s = model_check_value(inst, vr, &value);
    if (s == OK || s == Warning) {
        /* keep the declared domain even if the model clamped */
        if (type == T_BOOLEAN) value = (value != 0.0) ? 1.0 : 0.0;
        else if (type == T_INTEGER) value = (double)instance_to_int32(value);
        if (inst->v[vr] != value) inst->outputsDirty = true;
        inst->v[vr] = value;
    } else if (s != Discard && s != Error && s != Fatal) {
        s = Error;   /* model returned something that is not a Status */
    }
    return s;
}

Status instance_get_values(ModelInstance *inst, const char *function, const unsigned int vr[],
                           size_t n, VarType type, ValueRep rep, void *values)
{
    Status s = OK;
    size_t i;
    instance_prepare_get(inst);
    for (i = 0; i < n; i++) {
        double d;
        Status si = instance_get_value(inst, function, vr[i], type, &d);
        s = instance_worst(s, si);
        if (si > Warning) continue;
        switch (rep) {
        case REP_DOUBLE:      ((double *)values)[i] = d; break;
        case REP_INT32:       ((int32_t *)values)[i] = instance_to_int32(d); break;
        case REP_INT_BOOLEAN: ((int *)values)[i] = d != 0.0; break;
        case REP_C_BOOL:      ((bool *)values)[i] = d != 0.0; break;
        }
    }
    return s;
}

Status instance_set_values(ModelInstance *inst, const char *function, const unsigned int vr[],
                           size_t n, VarType type, ValueRep rep, const void *values)
{
    Status s = OK;
    size_t i;
    for (i = 0; i < n; i++) {
        double d = 0.0;
        switch (rep) {
        case REP_DOUBLE:      d = ((const double *)values)[i]; break;
        case REP_INT32:       d = (double)((const int32_t *)values)[i]; break;
        case REP_INT_BOOLEAN: d = ((const int *)values)[i] != 0 ? 1.0 : 0.0; break;
        case REP_C_BOOL:      d = ((const bool *)values)[i] ? 1.0 : 0.0; break;
        }
        s = instance_worst(s, instance_set_value(inst, function, vr[i], type, d));
    }
    return s;
}

Status check_declared_value(ModelInstance *inst, unsigned vr, double *value)
{
    const VarInfo *var = &MODEL_VARS[vr];
    if (!isfinite(*value)) {
        logMessage(inst, Error, "logStatusError", "%s = %g refused: the value must be finite", var->name, *value);
        return Error;
    }
    if (var->type == T_BOOLEAN) return OK;
    if (var->type == T_INTEGER && *value != floor(*value)) {
        logMessage(inst, Error, "logStatusError", "%s = %g refused: not an integer", var->name, *value);
        return Error;
    }
    if (*value >= var->min && *value <= var->max) return OK;
    if (var->causality == C_INPUT) {
        double clamped = *value < var->min ? var->min : var->max;
        logMessage(inst, Warning, "logStatusWarning", "%s = %g is outside [%g, %g]; clamped to %g",
                   var->name, *value, var->min, var->max, clamped);
        *value = clamped;
        return Warning;
    }
    logMessage(inst, Error, "logStatusError", "%s = %g refused: outside its range [%g, %g]",
               var->name, *value, var->min, var->max);
    return Error;
}

int32_t instance_to_int32(double value)
{
    if (value != value) return 0;
    if (value >= 2147483647.0) return INT32_MAX;
    if (value <= -2147483648.0) return INT32_MIN;
    return (int32_t)(value < 0 ? -floor(-value + 0.5) : floor(value + 0.5));
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                  */

#define SNAPSHOT_MAGIC 0x4E435353u      /* "NCSS" */
#define SNAPSHOT_DEAD  0xDEADDEADu
#define SERIAL_VERSION 1u
#define NSTATES_USED   (MODEL_NSTATES > 0 ? MODEL_NSTATES : 0)

typedef struct {
    uint32_t magic;
    ModelState state;
    double time;
    double v[MODEL_NVARS];
    double xs[MODEL_NSTATES > 0 ? MODEL_NSTATES : 1];
    int modelFlags;
    bool outputsDirty;
} Snapshot;

static bool valid_state_value(int s)
{
    return s == Instantiated || s == InitializationMode || s == StepComplete ||
           s == StepFailed || s == Terminated;
}

static Snapshot *as_snapshot(ModelInstance *inst, const char *function, const void *p)
{
    Snapshot *snap = (Snapshot *)p;
    if (!snap) {
        logMessage(inst, Error, NULL, "%s: FMU state is NULL", function);
        return NULL;
    }
    if (snap->magic != SNAPSHOT_MAGIC) {
        logMessage(inst, Error, NULL, "%s: argument is not a valid FMU state of this FMU",
                   function);
        return NULL;
    }
    return snap;
}

static void take_snapshot(const ModelInstance *inst, Snapshot *snap)
{
    snap->magic = SNAPSHOT_MAGIC;
    snap->state = inst->state;
    snap->time = inst->time;
    memcpy(snap->v, inst->v, sizeof(snap->v));
    memcpy(snap->xs, inst->xs, sizeof(snap->xs));
    snap->modelFlags = inst->modelFlags;
    snap->outputsDirty = inst->outputsDirty;
}

Status instance_state_get(ModelInstance *inst, const char *function, void **state)
{
    Snapshot *snap;
    if (!inst) return Error;
    if (!state) {
        logMessage(inst, Error, NULL, "%s: FMU state pointer is NULL", function);
        return Error;
    }
    if (*state) {                         /* FMI: reuse a state returned earlier */
        snap = as_snapshot(inst, function, *state);
        if (!snap) return Error;
    } else {
        snap = (Snapshot *)calloc(1, sizeof(Snapshot));
        if (!snap) {
            logMessage(inst, Error, NULL, "%s: out of memory", function);
            return Error;
        }
    }
    take_snapshot(inst, snap);
    *state = snap;
    return OK;
}

Status instance_state_set(ModelInstance *inst, const char *function, const void *state)
{
    const Snapshot *snap;
    if (!inst) return Error;
    snap = as_snapshot(inst, function, state);
    if (!snap) return Error;
    if (!valid_state_value((int)snap->state)) {
        logMessage(inst, Error, NULL, "%s: FMU state is corrupt", function);
        return Error;
    }
    inst->state = snap->state;
    memcpy(inst->v, snap->v, sizeof(inst->v));
    memcpy(inst->xs, snap->xs, sizeof(inst->xs));
    set_time(inst, snap->time);
    inst->modelFlags = snap->modelFlags;
    inst->outputsDirty = snap->outputsDirty;
    return OK;
}

Status instance_state_free(ModelInstance *inst, const char *function, void **state)
{
    Snapshot *snap;
    if (!inst) return Error;
    if (!state) {
        logMessage(inst, Error, NULL, "%s: FMU state pointer is NULL", function);
        return Error;
    }
    if (!*state) return OK;               /* nothing to free */
    snap = as_snapshot(inst, function, *state);
    if (!snap) return Error;
    snap->magic = SNAPSHOT_DEAD;
    free(snap);
    *state = NULL;
    return OK;
}

/* Serialized layout (native byte order; same binary only):
 *   0  char[4]  "NCS1"      4  uint32 format version   8  uint32 MODEL_NVARS
 *  12  uint32 MODEL_NSTATES 16 uint32 FNV-1a hash of MODEL_GUID
 *  20  int32  state        24  int32 modelFlags       28  uint32 outputsDirty (0/1)
 *  32  double time         40  double v[MODEL_NVARS]  ... double xs[MODEL_NSTATES]        */
#define SERIAL_HEADER 40u

static uint32_t guid_hash(void)
{
    const unsigned char *p = (const unsigned char *)MODEL_GUID;
    uint32_t h = 2166136261u;
    while (*p) {
        h ^= *p++;
        h *= 16777619u;
    }
    return h;
}

size_t instance_state_serialized_size(void)
{
    return SERIAL_HEADER + sizeof(double) * ((size_t)MODEL_NVARS + (size_t)NSTATES_USED);
}

static void put_u32(unsigned char *b, size_t off, uint32_t x) { memcpy(b + off, &x, 4); }
static uint32_t get_u32(const unsigned char *b, size_t off)
{
    uint32_t x;
    memcpy(&x, b + off, 4);
    return x;
}

Status instance_state_serialize(ModelInstance *inst, const char *function, const void *state,
                                unsigned char *bytes, size_t size)
{
    const Snapshot *snap;
    size_t need = instance_state_serialized_size();
    int32_t i32;

    if (!inst) return Error;
    snap = as_snapshot(inst, function, state);
    if (!snap) return Error;
    if (!bytes || size < need) {
        logMessage(inst, Error, NULL, "%s: buffer too small (%lu bytes, need %lu)", function,
                   (unsigned long)(bytes ? size : 0), (unsigned long)need);
        return Error;
    }
    memset(bytes, 0, need);
    memcpy(bytes, "NCS1", 4);
    put_u32(bytes, 4, SERIAL_VERSION);
    put_u32(bytes, 8, (uint32_t)MODEL_NVARS);
    put_u32(bytes, 12, (uint32_t)NSTATES_USED);
    put_u32(bytes, 16, guid_hash());
    i32 = (int32_t)snap->state;
    memcpy(bytes + 20, &i32, 4);
    i32 = (int32_t)snap->modelFlags;
    memcpy(bytes + 24, &i32, 4);
    put_u32(bytes, 28, snap->outputsDirty ? 1u : 0u);
    memcpy(bytes + 32, &snap->time, sizeof(double));
    memcpy(bytes + SERIAL_HEADER, snap->v, sizeof(double) * (size_t)MODEL_NVARS);
    if (NSTATES_USED > 0)
        memcpy(bytes + SERIAL_HEADER + sizeof(double) * (size_t)MODEL_NVARS, snap->xs,
               sizeof(double) * (size_t)NSTATES_USED);
    return OK;
}

Status instance_state_deserialize(ModelInstance *inst, const char *function,
                                  const unsigned char *bytes, size_t size, void **state)
{
    Snapshot tmp, *snap;
    int32_t i32;
    uint32_t dirty;

    if (!inst) return Error;
    if (!state) {
        logMessage(inst, Error, NULL, "%s: FMU state pointer is NULL", function);
        return Error;
    }
    if (!bytes || size != instance_state_serialized_size()) {
        logMessage(inst, Error, NULL, "%s: serialized state has %lu bytes, expected %lu",
                   function, (unsigned long)(bytes ? size : 0),
                   (unsigned long)instance_state_serialized_size());
        return Error;
    }
    if (memcmp(bytes, "NCS1", 4) != 0 || get_u32(bytes, 4) != SERIAL_VERSION ||
        get_u32(bytes, 8) != (uint32_t)MODEL_NVARS || get_u32(bytes, 12) != (uint32_t)NSTATES_USED ||
        get_u32(bytes, 16) != guid_hash()) {
        logMessage(inst, Error, NULL, "%s: serialized state was not made by this FMU", function);
        return Error;
    }
    memset(&tmp, 0, sizeof(tmp));
    tmp.magic = SNAPSHOT_MAGIC;
    memcpy(&i32, bytes + 20, 4);
    if (!valid_state_value((int)i32)) {
        logMessage(inst, Error, NULL, "%s: serialized state is corrupt", function);
        return Error;
    }
    tmp.state = (ModelState)i32;
    memcpy(&i32, bytes + 24, 4);
    tmp.modelFlags = (int)i32;
    dirty = get_u32(bytes, 28);
    tmp.outputsDirty = dirty != 0;
    memcpy(&tmp.time, bytes + 32, sizeof(double));
    memcpy(tmp.v, bytes + SERIAL_HEADER, sizeof(double) * (size_t)MODEL_NVARS);
    if (NSTATES_USED > 0)
        memcpy(tmp.xs, bytes + SERIAL_HEADER + sizeof(double) * (size_t)MODEL_NVARS,
               sizeof(double) * (size_t)NSTATES_USED);
    {   /* a state this FMU made holds finite numbers only: anything else is corrupt */
        int k, bad = !isfinite(tmp.time);
        for (k = 0; !bad && k < (int)MODEL_NVARS; k++) bad = !isfinite(tmp.v[k]);
        for (k = 0; !bad && k < (int)NSTATES_USED; k++) bad = !isfinite(tmp.xs[k]);
        if (bad) {
            logMessage(inst, Error, NULL, "%s: serialized state is corrupt (a non-finite time, variable or "
                       "state value)", function);
            return Error;
        }
    }

    if (*state) {
        snap = as_snapshot(inst, function, *state);
        if (!snap) return Error;
    } else {
        snap = (Snapshot *)calloc(1, sizeof(Snapshot));
        if (!snap) {
            logMessage(inst, Error, NULL, "%s: out of memory", function);
            return Error;
        }
    }
    *snap = tmp;
    *state = snap;
    return OK;
}
