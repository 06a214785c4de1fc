/*
 * fmi2_glue.c - FMI 2.0 Co-Simulation entry points shared by every vehicle model (see model.h).
 *
 * Written once for all models: life cycle and state machine, value access with causality, variability
 * and range checks, fixed-step RK4 sub-stepping in fmi2DoStep, FMU state get/set and serialization.
 * Every failure returns fmi2Error with a message through the environment's logger and puts the instance
 * into the error state, from which fmi2Reset or fmi2SetFMUstate recover it (FMI 2.0, section 2.1.3).
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define STRINGIFY_(x) #x
#define STRINGIFY(x) STRINGIFY_(x)
#define MODEL_NAME STRINGIFY(MODEL_IDENTIFIER)

#define MESSAGE_LENGTH 512
#define STATE_TAG_LENGTH 16

typedef enum {
    PHASE_INSTANTIATED = 1,
    PHASE_INITIALIZATION = 2,
    PHASE_STEP = 4,
    PHASE_TERMINATED = 8,
    PHASE_ERROR = 16
} Phase;

#define ANY_PHASE (PHASE_INSTANTIATED | PHASE_INITIALIZATION | PHASE_STEP | PHASE_TERMINATED | PHASE_ERROR)

/* Everything that determines the simulation: an FMU state is a copy of this struct, and its
 * serialization is a fixed header followed by these bytes. */
typedef struct {
    double time;
    int phase;
    int outputs_valid;
    ModelData data;
} Snapshot;

typedef struct {
    char tag[STATE_TAG_LENGTH]; /* model identifier, so a Unicycle state is never loaded into Remus100 */
    uint64_t payload_size;
} SerialHeader;

#define SERIALIZED_SIZE (sizeof(SerialHeader) + sizeof(Snapshot))

typedef struct {
    Snapshot s;
    fmi2CallbackFunctions cb;
    char *name;
    int logging_on;
} Instance;

static const char *const LOG_CATEGORIES[] = {"logStatusError", "logStatusWarning", "logAll"};
#define N_LOG_CATEGORIES (sizeof(LOG_CATEGORIES) / sizeof(LOG_CATEGORIES[0]))

/* ---------------------------------------------------------------------------------------------- */
/* Logging and errors                                                                               */

static void vlog_message(const Instance *inst, fmi2Status status, const char *category, const char *fmt,
                         va_list ap)
{
    char text[MESSAGE_LENGTH], escaped[2 * MESSAGE_LENGTH];
    size_t i, j;
    if (!inst->cb.logger) {
        return;
    }
    /* Errors are always reported; everything else only with debug logging on. */
    if (status < fmi2Error && !inst->logging_on) {
        return;
    }
    vsnprintf(text, sizeof text, fmt, ap);
    /* The logger treats its message as a printf format.  Hand over the finished text with every '%'
     * doubled and no arguments: correct for loggers that format, and readable for ctypes-based ones
     * (such as fmpy's) that cannot reach variadic arguments. */
    for (i = 0, j = 0; text[i] != '\0'; i++) {
        if (text[i] == '%') {
            escaped[j++] = '%';
        }
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, category, escaped);
}

static fmi2Status fail(Instance *inst, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog_message(inst, fmi2Error, "logStatusError", fmt, ap);
    va_end(ap);
    inst->s.phase = PHASE_ERROR;
    return fmi2Error;
}

static const char *phase_name(int phase)
{
    switch (phase) {
    case PHASE_INSTANTIATED: return "the instantiated state";
    case PHASE_INITIALIZATION: return "initialization mode";
    case PHASE_STEP: return "step mode";
    case PHASE_TERMINATED: return "the terminated state";
    default: return "the error state left by an earlier error (recover with fmi2Reset or fmi2SetFMUstate)";
    }
}

/* Returns 1 when fn may be called in the current phase; otherwise fails the instance. */
static int allowed(Instance *inst, const char *fn, int phases)
{
    if (inst->s.phase & phases) {
        return 1;
    }
    fail(inst, "%s is not allowed in %s", fn, phase_name(inst->s.phase));
    return 0;
}

static void *allocate(const Instance *inst, size_t size)
{
    return inst->cb.allocateMemory ? inst->cb.allocateMemory(1, size) : calloc(1, size);
}

static void release(const Instance *inst, void *p)
{
    if (inst->cb.freeMemory) {
        inst->cb.freeMemory(p);
    } else {
        free(p);
    }
}

/* ---------------------------------------------------------------------------------------------- */
/* Model data helpers                                                                               */

static void set_start_values(ModelData *m)
{
    char msg[MESSAGE_LENGTH];
    size_t i;
    int j;
    memset(m, 0, sizeof *m);
    for (i = 0; i < N_REALS; i++) {
        m->real[i] = MODEL_REALS[i].start;
    }
    for (j = 0; j < (int)N_INTEGERS; j++) { /* signed: N_INTEGERS may be 0 */
        m->integer[j] = MODEL_INTEGERS[j].start;
    }
    /* The defaults are consistent by construction, so this only fills x and the constants. */
    (void)model_initialize(m, msg, sizeof msg);
}

/* Outputs are computed on demand: after a step, a restore, or a change of an input with feedthrough. */
static fmi2Status ensure_outputs(Instance *inst)
{
    char msg[MESSAGE_LENGTH];
    if (inst->s.outputs_valid) {
        return fmi2OK;
    }
    if (inst->s.phase & (PHASE_INSTANTIATED | PHASE_INITIALIZATION)) {
        /* Before the first step the outputs follow from the parameters set so far. */
        if (model_initialize(&inst->s.data, msg, sizeof msg) != 0) {
            return fail(inst, "%s", msg);
        }
    }
    model_update_outputs(&inst->s.data);
    inst->s.outputs_valid = 1;
    return fmi2OK;
}

static const char *settable_error(const Instance *inst, Causality causality, Variability variability)
{
    if (causality == CAUSALITY_OUTPUT) {
        return "is an output and cannot be set";
    }
    if (causality == CAUSALITY_CALCULATED_PARAMETER) {
        return "is a calculated parameter and cannot be set";
    }
    if (inst->s.phase == PHASE_STEP && causality == CAUSALITY_PARAMETER && variability == VARIABILITY_FIXED) {
        return "is a fixed parameter and can only be set before the end of initialization";
    }
    return NULL;
}

static int state_is_finite(const ModelData *m)
{
    size_t i;
    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(m->x[i])) {
            return 0;
        }
    }
    return 1;
}

/* One classical Runge-Kutta step of size h on m->x; all buffers live on the stack (no allocation).
 * RK4 is shared by every model: fourth order for the smooth parts of vehicle dynamics at a fixed step,
 * explicit (no Jacobian, no allocation), and its stability region covers the stiffest modes of the
 * models at their default steps with a wide margin (see each model.c for the numbers). */
static void rk4_step(ModelData *m, double h)
{
    double x0[N_STATES], k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], xt[N_STATES];
    size_t i;

    memcpy(x0, m->x, sizeof x0);
    model_derivatives(m, x0, k1);
    for (i = 0; i < N_STATES; i++) xt[i] = x0[i] + 0.5 * h * k1[i];
    model_derivatives(m, xt, k2);
    for (i = 0; i < N_STATES; i++) xt[i] = x0[i] + 0.5 * h * k2[i];
    model_derivatives(m, xt, k3);
    for (i = 0; i < N_STATES; i++) xt[i] = x0[i] + h * k3[i];
    model_derivatives(m, xt, k4);
    for (i = 0; i < N_STATES; i++) {
        m->x[i] = x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    model_after_step(m);
}

/* ---------------------------------------------------------------------------------------------- */
/* Inquire platform and version, logging                                                           */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *inst = (Instance *)c;
    size_t i, j;
    if (!inst) {
        return fmi2Error;
    }
    for (i = 0; i < nCategories; i++) {
        int known = 0;
        for (j = 0; j < N_LOG_CATEGORIES; j++) {
            known |= categories && categories[i] && strcmp(categories[i], LOG_CATEGORIES[j]) == 0;
        }
        if (!known) {
            return fail(inst, "fmi2SetDebugLogging: unknown log category '%s'",
                        categories && categories[i] ? categories[i] : "(null)");
        }
    }
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Creation and destruction                                                                        */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance probe, *inst;
    const char *name = instanceName ? instanceName : MODEL_NAME;
    size_t name_len = strlen(name) + 1;

    (void)fmuResourceLocation; /* the models need no resources */
    (void)visible;
    if (!functions) {
        return NULL;
    }
    memset(&probe, 0, sizeof probe);
    probe.cb = *functions;
    probe.name = (char *)name;

    if (fmuType != fmi2CoSimulation) {
        fail(&probe, "fmi2Instantiate: %s supports Co-Simulation only", MODEL_NAME);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        fail(&probe, "fmi2Instantiate: GUID '%s' does not match %s's '%s'",
             fmuGUID ? fmuGUID : "(null)", MODEL_NAME, MODEL_GUID);
        return NULL;
    }
    inst = (Instance *)allocate(&probe, sizeof *inst);
    if (!inst) {
        fail(&probe, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memset(inst, 0, sizeof *inst);
    inst->cb = *functions;
    inst->name = (char *)allocate(inst, name_len);
    if (!inst->name) {
        release(inst, inst);
        fail(&probe, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(inst->name, name, name_len);
    inst->logging_on = loggingOn ? 1 : 0;
    inst->s.phase = PHASE_INSTANTIATED;
    set_start_values(&inst->s.data);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (!inst) {
        return;
    }
    release(inst, inst->name);
    release(inst, inst);
}

/* ---------------------------------------------------------------------------------------------- */
/* Initialization, termination, reset                                                              */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *inst = (Instance *)c;
    (void)toleranceDefined; /* fixed-step model: the tolerance does not apply */
    (void)tolerance;
    (void)stopTimeDefined; /* the models run for any horizon */
    (void)stopTime;
    if (!inst || !allowed(inst, "fmi2SetupExperiment", PHASE_INSTANTIATED)) {
        return fmi2Error;
    }
    if (!isfinite(startTime)) {
        return fail(inst, "fmi2SetupExperiment: start time must be finite (got %g)", startTime);
    }
    inst->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (!inst || !allowed(inst, "fmi2EnterInitializationMode", PHASE_INSTANTIATED)) {
        return fmi2Error;
    }
    inst->s.phase = PHASE_INITIALIZATION;
    inst->s.outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    char msg[MESSAGE_LENGTH];
    if (!inst || !allowed(inst, "fmi2ExitInitializationMode", PHASE_INITIALIZATION)) {
        return fmi2Error;
    }
    if (model_initialize(&inst->s.data, msg, sizeof msg) != 0) {
        return fail(inst, "%s", msg);
    }
    inst->s.phase = PHASE_STEP;
    inst->s.outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (!inst || !allowed(inst, "fmi2Terminate", PHASE_STEP)) {
        return fmi2Error;
    }
    inst->s.phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (!inst) {
        return fmi2Error;
    }
    inst->s.time = 0.0;
    inst->s.phase = PHASE_INSTANTIATED;
    inst->s.outputs_valid = 0;
    set_start_values(&inst->s.data);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Getting and setting variable values                                                             */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    size_t i;
    int computed = 0;
    if (!inst || !allowed(inst, "fmi2GetReal", ANY_PHASE)) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    if (!vr || !value) {
        return fail(inst, "fmi2GetReal: null argument");
    }
    for (i = 0; i < nvr; i++) {
        Causality causality;
        if (vr[i] >= N_REALS) {
            return fail(inst, "fmi2GetReal: %u is not a value reference of a Real variable", vr[i]);
        }
        causality = MODEL_REALS[vr[i]].causality;
        if (causality == CAUSALITY_OUTPUT || causality == CAUSALITY_CALCULATED_PARAMETER) {
            computed = 1;
        }
    }
    if (computed && ensure_outputs(inst) != fmi2OK) {
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        value[i] = inst->s.data.real[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *inst = (Instance *)c;
    size_t i;
    if (!inst || !allowed(inst, "fmi2GetInteger", ANY_PHASE)) {
        return fmi2Error;
    }
    if (nvr > 0 && (!vr || !value)) {
        return fail(inst, "fmi2GetInteger: null argument");
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] < INTEGER_VR_BASE || vr[i] >= INTEGER_VR_BASE + N_INTEGERS) {
            return fail(inst, "fmi2GetInteger: %u is not a value reference of an Integer variable", vr[i]);
        }
        value[i] = inst->s.data.integer[vr[i] - INTEGER_VR_BASE];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    Instance *inst = (Instance *)c;
    (void)vr;
    (void)value;
    if (!inst || !allowed(inst, "fmi2GetBoolean", ANY_PHASE)) {
        return fmi2Error;
    }
    return nvr == 0 ? fmi2OK : fail(inst, "fmi2GetBoolean: %s has no Boolean variables", MODEL_NAME);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    Instance *inst = (Instance *)c;
    (void)vr;
    (void)value;
    if (!inst || !allowed(inst, "fmi2GetString", ANY_PHASE)) {
        return fmi2Error;
    }
    return nvr == 0 ? fmi2OK : fail(inst, "fmi2GetString: %s has no String variables", MODEL_NAME);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    size_t i;
    const int phases = PHASE_INSTANTIATED | PHASE_INITIALIZATION | PHASE_STEP;
    if (!inst || !allowed(inst, "fmi2SetReal", phases)) {
        return fmi2Error;
    }
    if (nvr > 0 && (!vr || !value)) {
        return fail(inst, "fmi2SetReal: null argument");
    }
    /* Check everything first so that a rejected call changes nothing. */
    for (i = 0; i < nvr; i++) {
        const RealVariable *v;
        const char *why;
        if (vr[i] >= N_REALS) {
            return fail(inst, "fmi2SetReal: %u is not a value reference of a Real variable", vr[i]);
        }
        v = &MODEL_REALS[vr[i]];
        why = settable_error(inst, v->causality, v->variability);
        if (why) {
            return fail(inst, "fmi2SetReal: %s %s", v->name, why);
        }
        if (!isfinite(value[i])) {
            return fail(inst, "fmi2SetReal: %s must be finite (got %g)", v->name, value[i]);
        }
        if (value[i] < v->min || value[i] > v->max) {
            return fail(inst, "fmi2SetReal: %s = %g is out of range [%g, %g]", v->name, value[i], v->min,
                        v->max);
        }
    }
    for (i = 0; i < nvr; i++) {
        inst->s.data.real[vr[i]] = value[i];
    }
    if (nvr > 0) {
        inst->s.outputs_valid = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    Instance *inst = (Instance *)c;
    size_t i;
    const int phases = PHASE_INSTANTIATED | PHASE_INITIALIZATION | PHASE_STEP;
    if (!inst || !allowed(inst, "fmi2SetInteger", phases)) {
        return fmi2Error;
    }
    if (nvr > 0 && (!vr || !value)) {
        return fail(inst, "fmi2SetInteger: null argument");
    }
    for (i = 0; i < nvr; i++) {
        const IntegerVariable *v;
        const char *why;
        if (vr[i] < INTEGER_VR_BASE || vr[i] >= INTEGER_VR_BASE + N_INTEGERS) {
            return fail(inst, "fmi2SetInteger: %u is not a value reference of an Integer variable", vr[i]);
        }
        v = &MODEL_INTEGERS[vr[i] - INTEGER_VR_BASE];
        why = settable_error(inst, v->causality, v->variability);
        if (why) {
            return fail(inst, "fmi2SetInteger: %s %s", v->name, why);
        }
        if (value[i] < v->min || value[i] > v->max) {
            return fail(inst, "fmi2SetInteger: %s = %d is out of range [%d, %d]", v->name, value[i], v->min,
                        v->max);
        }
    }
    for (i = 0; i < nvr; i++) {
        inst->s.data.integer[vr[i] - INTEGER_VR_BASE] = value[i];
    }
    if (nvr > 0) {
        inst->s.outputs_valid = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    Instance *inst = (Instance *)c;
    (void)vr;
    (void)value;
    if (!inst || !allowed(inst, "fmi2SetBoolean", ANY_PHASE & ~PHASE_ERROR)) {
        return fmi2Error;
    }
    return nvr == 0 ? fmi2OK : fail(inst, "fmi2SetBoolean: %s has no Boolean variables", MODEL_NAME);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    Instance *inst = (Instance *)c;
    (void)vr;
    (void)value;
    if (!inst || !allowed(inst, "fmi2SetString", ANY_PHASE & ~PHASE_ERROR)) {
        return fmi2Error;
    }
    return nvr == 0 ? fmi2OK : fail(inst, "fmi2SetString: %s has no String variables", MODEL_NAME);
}

/* ---------------------------------------------------------------------------------------------- */
/* FMU state: get, set, free, serialize                                                             */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = (Instance *)c;
    if (!inst || !allowed(inst, "fmi2GetFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!FMUstate) {
        return fail(inst, "fmi2GetFMUstate: null argument");
    }
    if (!*FMUstate) {
        *FMUstate = allocate(inst, sizeof(Snapshot));
        if (!*FMUstate) {
            return fail(inst, "fmi2GetFMUstate: out of memory");
        }
    }
    memcpy(*FMUstate, &inst->s, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *inst = (Instance *)c;
    if (!inst || !allowed(inst, "fmi2SetFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!FMUstate) {
        return fail(inst, "fmi2SetFMUstate: null state");
    }
    memcpy(&inst->s, FMUstate, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = (Instance *)c;
    if (!inst) {
        return fmi2Error;
    }
    if (FMUstate && *FMUstate) {
        release(inst, *FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *inst = (Instance *)c;
    (void)FMUstate;
    if (!inst || !allowed(inst, "fmi2SerializedFMUstateSize", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!size) {
        return fail(inst, "fmi2SerializedFMUstateSize: null argument");
    }
    *size = SERIALIZED_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    Instance *inst = (Instance *)c;
    SerialHeader header;
    if (!inst || !allowed(inst, "fmi2SerializeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!FMUstate || !serializedState) {
        return fail(inst, "fmi2SerializeFMUstate: null argument");
    }
    if (size < SERIALIZED_SIZE) {
        return fail(inst, "fmi2SerializeFMUstate: buffer of %lu bytes is smaller than the %lu bytes needed",
                    (unsigned long)size, (unsigned long)SERIALIZED_SIZE);
    }
    memset(&header, 0, sizeof header);
    strncpy(header.tag, MODEL_NAME, STATE_TAG_LENGTH - 1);
    header.payload_size = sizeof(Snapshot);
    memcpy(serializedState, &header, sizeof header);
    memcpy(serializedState + sizeof header, FMUstate, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    Instance *inst = (Instance *)c;
    SerialHeader header;
    Snapshot snap;
    char tag[STATE_TAG_LENGTH];
    if (!inst || !allowed(inst, "fmi2DeSerializeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!serializedState || !FMUstate) {
        return fail(inst, "fmi2DeSerializeFMUstate: null argument");
    }
    if (size != SERIALIZED_SIZE) {
        return fail(inst, "fmi2DeSerializeFMUstate: expected %lu bytes for a %s state, got %lu",
                    (unsigned long)SERIALIZED_SIZE, MODEL_NAME, (unsigned long)size);
    }
    memcpy(&header, serializedState, sizeof header);
    memset(tag, 0, sizeof tag);
    strncpy(tag, MODEL_NAME, STATE_TAG_LENGTH - 1);
    if (memcmp(header.tag, tag, STATE_TAG_LENGTH) != 0 || header.payload_size != sizeof(Snapshot)) {
        return fail(inst, "fmi2DeSerializeFMUstate: the bytes are not a serialized %s state", MODEL_NAME);
    }
    memcpy(&snap, serializedState + sizeof header, sizeof snap);
    if (!isfinite(snap.time) || !state_is_finite(&snap.data) ||
        (snap.phase != PHASE_INSTANTIATED && snap.phase != PHASE_INITIALIZATION && snap.phase != PHASE_STEP &&
         snap.phase != PHASE_TERMINATED && snap.phase != PHASE_ERROR)) {
        return fail(inst, "fmi2DeSerializeFMUstate: the serialized %s state is corrupt", MODEL_NAME);
    }
    if (!*FMUstate) {
        *FMUstate = allocate(inst, sizeof(Snapshot));
        if (!*FMUstate) {
            return fail(inst, "fmi2DeSerializeFMUstate: out of memory");
        }
    }
    memcpy(*FMUstate, &snap, sizeof snap);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    Instance *inst = (Instance *)c;
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return inst ? fail(inst, "fmi2GetDirectionalDerivative: not provided by %s", MODEL_NAME) : fmi2Error;
}

/* ---------------------------------------------------------------------------------------------- */
/* Co-Simulation                                                                                    */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    (void)vr;
    (void)order;
    (void)value;
    if (!inst) {
        return fmi2Error;
    }
    return nvr == 0 ? fmi2OK : fail(inst, "fmi2SetRealInputDerivatives: %s cannot interpolate inputs", MODEL_NAME);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    (void)vr;
    (void)order;
    (void)value;
    if (!inst) {
        return fmi2Error;
    }
    return nvr == 0 ? fmi2OK : fail(inst, "fmi2GetRealOutputDerivatives: not provided by %s", MODEL_NAME);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *inst = (Instance *)c;
    double h, remaining, t_end;
    (void)noSetFMUStatePriorToCurrentPoint; /* nothing is buffered for rollback */

    if (!inst || !allowed(inst, "fmi2DoStep", PHASE_STEP)) {
        return fmi2Error;
    }
    if (!isfinite(communicationStepSize) || communicationStepSize < 0.0) {
        return fail(inst, "fmi2DoStep: communication step size must be finite and >= 0 (got %g)",
                    communicationStepSize);
    }
    if (!isfinite(currentCommunicationPoint) ||
        fabs(currentCommunicationPoint - inst->s.time) > 1e-9 * (1.0 + fabs(inst->s.time))) {
        return fail(inst, "fmi2DoStep: communication point %.17g does not match the FMU time %.17g",
                    currentCommunicationPoint, inst->s.time);
    }
    h = inst->s.data.real[VR_H_INTERNAL];
    t_end = currentCommunicationPoint + communicationStepSize;
    /* Fixed internal steps with a shorter last one: any communication step lands exactly on its end
     * point, and the trajectory does not depend on how the master chops time (up to RK4 error). */
    remaining = communicationStepSize;
    while (remaining > 1e-9 * h) {
        double dt = remaining < h * (1.0 + 1e-9) ? remaining : h;
        rk4_step(&inst->s.data, dt);
        remaining -= dt;
    }
    if (!state_is_finite(&inst->s.data)) {
        return fail(inst, "fmi2DoStep: the state became non-finite between t = %g and %g s", inst->s.time,
                    t_end);
    }
    inst->s.time = t_end;
    inst->s.outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    return inst ? fail(inst, "fmi2CancelStep: %s steps synchronously", MODEL_NAME) : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    Instance *inst = (Instance *)c;
    (void)s;
    (void)value;
    /* Only meaningful for asynchronous steps, which these FMUs never return. */
    return inst ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *inst = (Instance *)c;
    if (!inst || !value) {
        return fmi2Error;
    }
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->s.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return c ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (!c || !value) {
        return fmi2Error;
    }
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the models never ask the master to stop */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return c ? fmi2Discard : fmi2Error;
}
