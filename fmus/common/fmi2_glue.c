/*
 * fmi2_glue.c - FMI 2.0 Co-Simulation entry points shared by every vehicle model (see model.h).
 *
 * Written once for all models: life cycle and state machine, value access with causality, variability
 * and range checks, fixed-step RK4 sub-stepping in fmi2DoStep, FMU state get/set and serialization.
 * What does not depend on the FMI version (the checks, the integrator, the state layout) is in
 * model_core.c, shared with fmi3_glue.c; this file holds the FMI 2 API around it.
 * Every failure returns fmi2Error with a message through the environment's logger and puts the instance
 * into the error state, from which fmi2Reset or fmi2SetFMUstate recover it (FMI 2.0, section 2.1.3).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_core.h"

/* The serialized state's tag: the model identifier, so a Unicycle state is never loaded into Remus100. */
#define STATE_TAG MODEL_NAME

typedef struct {
    Snapshot s;
    fmi2CallbackFunctions cb;
    char *name;
    int logging_on;
} Instance;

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

/* Returns 1 when fn may be called in the current phase; otherwise fails the instance. */
static int allowed(Instance *inst, const char *fn, int phases)
{
    if (inst->s.phase & phases) {
        return 1;
    }
    fail(inst, "%s is not allowed in %s", fn,
         core_phase_name(inst->s.phase,
                         "the error state left by an earlier error (recover with fmi2Reset or fmi2SetFMUstate)"));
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

/* Fails fn with the message a model_core function wrote. */
static fmi2Status fail_with(Instance *inst, const char *fn, const char *msg)
{
    return fail(inst, "%s: %s", fn, msg);
}

/* Access to a type these models have no variables of: zero value references succeed, any other fails. */
static fmi2Status no_variables(fmi2Component c, const char *fn, const char *type, size_t n, int phases)
{
    Instance *inst = (Instance *)c;
    if (!inst || !allowed(inst, fn, phases)) {
        return fmi2Error;
    }
    return n == 0 ? fmi2OK : fail(inst, "%s: %s has no %s variables", fn, MODEL_NAME, type);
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
    size_t i;
    if (!inst) {
        return fmi2Error;
    }
    for (i = 0; i < nCategories; i++) {
        if (!core_known_log_category(categories ? categories[i] : NULL)) {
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
    core_reset(&inst->s);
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
    if (core_exit_initialization(&inst->s, msg, sizeof msg) != 0) {
        return fail(inst, "%s", msg);
    }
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
    core_reset(&inst->s);
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Getting and setting variable values                                                             */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    char msg[MESSAGE_LENGTH];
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
        if (core_check_real_vr(vr[i], "Real", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi2GetReal", msg);
        }
        computed |= core_real_is_computed(vr[i]);
    }
    if (computed && core_ensure_outputs(&inst->s, msg, sizeof msg) != 0) {
        return fail(inst, "%s", msg);
    }
    for (i = 0; i < nvr; i++) {
        value[i] = inst->s.data.real[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *inst = (Instance *)c;
    char msg[MESSAGE_LENGTH];
    size_t i;
    if (!inst || !allowed(inst, "fmi2GetInteger", ANY_PHASE)) {
        return fmi2Error;
    }
    if (nvr > 0 && (!vr || !value)) {
        return fail(inst, "fmi2GetInteger: null argument");
    }
    for (i = 0; i < nvr; i++) {
        if (core_check_integer_vr(vr[i], "Integer", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi2GetInteger", msg);
        }
        value[i] = inst->s.data.integer[vr[i] - INTEGER_VR_BASE];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2GetBoolean", "Boolean", nvr, ANY_PHASE);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2GetString", "String", nvr, ANY_PHASE);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    char msg[MESSAGE_LENGTH];
    size_t i;
    if (!inst || !allowed(inst, "fmi2SetReal", SETTABLE_PHASES)) {
        return fmi2Error;
    }
    if (nvr > 0 && (!vr || !value)) {
        return fail(inst, "fmi2SetReal: null argument");
    }
    /* Check everything first so that a rejected call changes nothing. */
    for (i = 0; i < nvr; i++) {
        if (core_check_set_real(&inst->s, vr[i], value[i], "Real", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi2SetReal", msg);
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
    char msg[MESSAGE_LENGTH];
    size_t i;
    if (!inst || !allowed(inst, "fmi2SetInteger", SETTABLE_PHASES)) {
        return fmi2Error;
    }
    if (nvr > 0 && (!vr || !value)) {
        return fail(inst, "fmi2SetInteger: null argument");
    }
    for (i = 0; i < nvr; i++) {
        if (core_check_set_integer(&inst->s, vr[i], value[i], "Integer", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi2SetInteger", msg);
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
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2SetBoolean", "Boolean", nvr, ANY_PHASE & ~PHASE_ERROR);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr;
    (void)value;
    return no_variables(c, "fmi2SetString", "String", nvr, ANY_PHASE & ~PHASE_ERROR);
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
    char msg[MESSAGE_LENGTH];
    if (!inst || !allowed(inst, "fmi2SerializeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!FMUstate || !serializedState) {
        return fail(inst, "fmi2SerializeFMUstate: null argument");
    }
    if (core_serialize((const Snapshot *)FMUstate, STATE_TAG, serializedState, size, msg, sizeof msg) != 0) {
        return fail_with(inst, "fmi2SerializeFMUstate", msg);
    }
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    Instance *inst = (Instance *)c;
    char msg[MESSAGE_LENGTH];
    Snapshot snap;
    if (!inst || !allowed(inst, "fmi2DeSerializeFMUstate", ANY_PHASE)) {
        return fmi2Error;
    }
    if (!serializedState || !FMUstate) {
        return fail(inst, "fmi2DeSerializeFMUstate: null argument");
    }
    if (core_deserialize(serializedState, size, STATE_TAG, &snap, msg, sizeof msg) != 0) {
        return fail_with(inst, "fmi2DeSerializeFMUstate", msg);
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
    char msg[MESSAGE_LENGTH];
    (void)noSetFMUStatePriorToCurrentPoint; /* nothing is buffered for rollback */

    if (!inst || !allowed(inst, "fmi2DoStep", PHASE_STEP)) {
        return fmi2Error;
    }
    if (core_do_step(&inst->s, currentCommunicationPoint, communicationStepSize, msg, sizeof msg) != 0) {
        return fail_with(inst, "fmi2DoStep", msg);
    }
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
