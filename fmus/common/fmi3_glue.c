/*
 * fmi3_glue.c - FMI 3.0 Co-Simulation entry points shared by every vehicle model (see model.h).
 *
 * The FMI 3 counterpart of fmi2_glue.c, over the same model interface, so that one model.c builds as
 * either version (the Modelica Reference-FMUs split their glue the same way).  Life cycle and state
 * machine, value access with causality, variability and range checks, fixed-step RK4 sub-stepping in
 * fmi3DoStep, FMU state get/set and serialization.  No event mode, no clocks, no intermediate update:
 * the calls that need them fail with a message.  Value references: the Reals, then the Integers (as in
 * FMI 2), then the independent variable `time`.  Every failure returns fmi3Error with a message through
 * the environment's logger and puts the instance into the error state, from which fmi3Reset or
 * fmi3SetFMUState recover it.  What does not depend on the FMI version (the checks, the integrator,
 * the state layout) is in model_core.c, shared with fmi2_glue.c.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model_core.h"

#define TIME_VR (INTEGER_VR_BASE + N_INTEGERS)

/* The serialized state's tag: model identifier and version, so FMI 2 states of the model are refused. */
#define STATE_TAG MODEL_NAME "/3"

typedef struct {
    Snapshot s;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int logging_on;
} Instance;

/* ---------------------------------------------------------------------------------------------- */
/* Logging and errors                                                                               */

static void log_message(const Instance *inst, fmi3Status status, const char *category, const char *fmt, ...)
{
    char text[MESSAGE_LENGTH];
    va_list ap;
    if (!inst->log || (status < fmi3Error && !inst->logging_on)) {
        return;
    }
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    /* FMI 3 loggers take finished text (no format arguments), so '%' needs no escaping. */
    inst->log(inst->env, status, category, text);
}

static fmi3Status fail(Instance *inst, const char *fmt, ...)
{
    char text[MESSAGE_LENGTH];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    log_message(inst, fmi3Error, "logStatusError", "%s", text);
    inst->s.phase = PHASE_ERROR;
    return fmi3Error;
}

static int allowed(Instance *inst, const char *fn, int phases)
{
    if (inst->s.phase & phases) {
        return 1;
    }
    fail(inst, "%s is not allowed in %s", fn,
         core_phase_name(inst->s.phase,
                         "the error state left by an earlier error (recover with fmi3Reset or fmi3SetFMUState)"));
    return 0;
}

/* Fails fn with the message a model_core function wrote. */
static fmi3Status fail_with(Instance *inst, const char *fn, const char *msg)
{
    return fail(inst, "%s: %s", fn, msg);
}

/* FMI 3 passes the number of values beside the number of value references; they must agree. */
static fmi3Status check_arrays(Instance *inst, const char *fn, const void *valueReferences,
                               size_t nValueReferences, const void *values, size_t nValues)
{
    if (nValueReferences > 0 && (!valueReferences || !values)) {
        return fail(inst, "%s: null argument", fn);
    }
    if (nValues != nValueReferences) {
        return fail(inst, "%s: %lu values for %lu scalar variables", fn, (unsigned long)nValues,
                    (unsigned long)nValueReferences);
    }
    return fmi3OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Calls this FMU does not provide                                                                  */

static fmi3Status unsupported(fmi3Instance instance, const char *fn)
{
    Instance *inst = (Instance *)instance;
    return inst ? fail(inst, "%s is not supported by %s (co-simulation without event mode)", fn, MODEL_NAME)
                : fmi3Error;
}

static fmi3Status no_variables(fmi3Instance instance, const char *fn, const char *type, size_t n)
{
    Instance *inst = (Instance *)instance;
    if (!inst || !allowed(inst, fn, ANY_PHASE)) {
        return fmi3Error;
    }
    return n == 0 ? fmi3OK : fail(inst, "%s: %s has no %s variables", fn, MODEL_NAME, type);
}

/* ---------------------------------------------------------------------------------------------- */
/* Inquire version, logging                                                                         */

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    Instance *inst = (Instance *)instance;
    size_t i;
    if (!inst) {
        return fmi3Error;
    }
    for (i = 0; i < nCategories; i++) {
        if (!core_known_log_category(categories ? categories[i] : NULL)) {
            return fail(inst, "fmi3SetDebugLogging: unknown log category '%s'",
                        categories && categories[i] ? categories[i] : "(null)");
        }
    }
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Creation and destruction                                                                        */

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    if (logMessage) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: " MODEL_NAME " supports Co-Simulation only");
    }
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    Instance probe, *inst;
    (void)instanceName; /* the FMI 3 logger callback carries the environment, not the name */
    (void)resourcePath; /* the models need no resources */
    (void)visible;
    (void)earlyReturnAllowed; /* never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    memset(&probe, 0, sizeof probe);
    probe.env = instanceEnvironment;
    probe.log = logMessage;

    if (eventModeUsed) {
        fail(&probe, "fmi3InstantiateCoSimulation: %s has no event mode", MODEL_NAME);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        fail(&probe, "fmi3InstantiateCoSimulation: %s provides no intermediate update", MODEL_NAME);
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        fail(&probe, "fmi3InstantiateCoSimulation: instantiation token '%s' does not match %s's '%s'",
             instantiationToken ? instantiationToken : "(null)", MODEL_NAME, MODEL_GUID);
        return NULL;
    }
    /* FMI 3 has no memory callbacks: the instance comes from the C library, once, here. */
    inst = (Instance *)calloc(1, sizeof *inst);
    if (!inst) {
        fail(&probe, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    inst->env = instanceEnvironment;
    inst->log = logMessage;
    inst->logging_on = loggingOn ? 1 : 0;
    core_reset(&inst->s);
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: " MODEL_NAME " supports Co-Simulation only");
    }
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    free(instance);
}

/* ---------------------------------------------------------------------------------------------- */
/* Initialization, termination, reset                                                              */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *inst = (Instance *)instance;
    (void)toleranceDefined; /* fixed-step model: the tolerance does not apply */
    (void)tolerance;
    (void)stopTimeDefined; /* the models run for any horizon */
    (void)stopTime;
    if (!inst || !allowed(inst, "fmi3EnterInitializationMode", PHASE_INSTANTIATED)) {
        return fmi3Error;
    }
    if (!isfinite(startTime)) {
        return fail(inst, "fmi3EnterInitializationMode: start time must be finite (got %g)", startTime);
    }
    inst->s.time = startTime;
    inst->s.phase = PHASE_INITIALIZATION;
    inst->s.outputs_valid = 0;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    if (!inst || !allowed(inst, "fmi3ExitInitializationMode", PHASE_INITIALIZATION)) {
        return fmi3Error;
    }
    /* no event mode: straight to step mode */
    if (core_exit_initialization(&inst->s, msg, sizeof msg) != 0) {
        return fail(inst, "%s", msg);
    }
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    Instance *inst = (Instance *)instance;
    if (!inst || !allowed(inst, "fmi3Terminate", PHASE_STEP)) {
        return fmi3Error;
    }
    inst->s.phase = PHASE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    Instance *inst = (Instance *)instance;
    if (!inst) {
        return fmi3Error;
    }
    core_reset(&inst->s);
    return fmi3OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Getting and setting variable values                                                             */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    size_t i;
    int computed = 0;
    if (!inst || !allowed(inst, "fmi3GetFloat64", ANY_PHASE)) {
        return fmi3Error;
    }
    if (nValueReferences == 0) {
        return fmi3OK;
    }
    if (check_arrays(inst, "fmi3GetFloat64", valueReferences, nValueReferences, values, nValues) != fmi3OK) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        if (valueReferences[i] == TIME_VR) {
            continue;
        }
        if (core_check_real_vr(valueReferences[i], "Float64", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi3GetFloat64", msg);
        }
        computed |= core_real_is_computed(valueReferences[i]);
    }
    if (computed && core_ensure_outputs(&inst->s, msg, sizeof msg) != 0) {
        return fail(inst, "%s", msg);
    }
    for (i = 0; i < nValueReferences; i++) {
        values[i] = valueReferences[i] == TIME_VR ? inst->s.time : inst->s.data.real[valueReferences[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    size_t i;
    if (!inst || !allowed(inst, "fmi3SetFloat64", SETTABLE_PHASES)) {
        return fmi3Error;
    }
    if (check_arrays(inst, "fmi3SetFloat64", valueReferences, nValueReferences, values, nValues) != fmi3OK) {
        return fmi3Error;
    }
    /* Check everything first so that a rejected call changes nothing. */
    for (i = 0; i < nValueReferences; i++) {
        if (valueReferences[i] == TIME_VR) {
            return fail(inst, "fmi3SetFloat64: time is the independent variable and cannot be set");
        }
        if (core_check_set_real(&inst->s, valueReferences[i], values[i], "Float64", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi3SetFloat64", msg);
        }
    }
    for (i = 0; i < nValueReferences; i++) {
        inst->s.data.real[valueReferences[i]] = values[i];
    }
    if (nValueReferences > 0) {
        inst->s.outputs_valid = 0;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    size_t i;
    if (!inst || !allowed(inst, "fmi3GetInt32", ANY_PHASE)) {
        return fmi3Error;
    }
    if (check_arrays(inst, "fmi3GetInt32", valueReferences, nValueReferences, values, nValues) != fmi3OK) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        if (core_check_integer_vr(valueReferences[i], "Int32", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi3GetInt32", msg);
        }
        values[i] = inst->s.data.integer[valueReferences[i] - INTEGER_VR_BASE];
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    size_t i;
    if (!inst || !allowed(inst, "fmi3SetInt32", SETTABLE_PHASES)) {
        return fmi3Error;
    }
    if (check_arrays(inst, "fmi3SetInt32", valueReferences, nValueReferences, values, nValues) != fmi3OK) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        if (core_check_set_integer(&inst->s, valueReferences[i], (int)values[i], "Int32", msg, sizeof msg) != 0) {
            return fail_with(inst, "fmi3SetInt32", msg);
        }
    }
    for (i = 0; i < nValueReferences; i++) {
        inst->s.data.integer[valueReferences[i] - INTEGER_VR_BASE] = values[i];
    }
    if (nValueReferences > 0) {
        inst->s.outputs_valid = 0;
    }
    return fmi3OK;
}

/* The types these models have no variables of: zero value references succeed, any other fails. */
#define NO_VARIABLES(T)                                                                                      \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                          size_t nValueReferences, fmi3##T values[], size_t nValues)                         \
    {                                                                                                        \
        (void)valueReferences;                                                                               \
        (void)values;                                                                                        \
        (void)nValues;                                                                                       \
        return no_variables(instance, "fmi3Get" #T, #T, nValueReferences);                                   \
    }                                                                                                        \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues)                   \
    {                                                                                                        \
        (void)valueReferences;                                                                               \
        (void)values;                                                                                        \
        (void)nValues;                                                                                       \
        return no_variables(instance, "fmi3Set" #T, #T, nValueReferences);                                   \
    }

NO_VARIABLES(Float32)
NO_VARIABLES(Int8)
NO_VARIABLES(UInt8)
NO_VARIABLES(Int16)
NO_VARIABLES(UInt16)
NO_VARIABLES(UInt32)
NO_VARIABLES(Int64)
NO_VARIABLES(UInt64)
NO_VARIABLES(Boolean)
NO_VARIABLES(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(instance, "fmi3GetBinary", "Binary", nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                         size_t nValues)
{
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(instance, "fmi3SetBinary", "Binary", nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)valueReferences;
    (void)values;
    return no_variables(instance, "fmi3GetClock", "Clock", nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)valueReferences;
    (void)values;
    return no_variables(instance, "fmi3SetClock", "Clock", nValueReferences);
}

/* ---------------------------------------------------------------------------------------------- */
/* Dependencies and derivatives: the model description's ModelStructure is the only source          */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity)
{
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                    size_t nSensitivity)
{
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative");
}

/* ---------------------------------------------------------------------------------------------- */
/* FMU state: get, set, free, serialize                                                             */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    Instance *inst = (Instance *)instance;
    if (!inst || !allowed(inst, "fmi3GetFMUState", ANY_PHASE)) {
        return fmi3Error;
    }
    if (!FMUState) {
        return fail(inst, "fmi3GetFMUState: null argument");
    }
    if (!*FMUState) {
        *FMUState = calloc(1, sizeof(Snapshot));
        if (!*FMUState) {
            return fail(inst, "fmi3GetFMUState: out of memory");
        }
    }
    memcpy(*FMUState, &inst->s, sizeof(Snapshot));
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    Instance *inst = (Instance *)instance;
    if (!inst || !allowed(inst, "fmi3SetFMUState", ANY_PHASE)) {
        return fmi3Error;
    }
    if (!FMUState) {
        return fail(inst, "fmi3SetFMUState: null state");
    }
    memcpy(&inst->s, FMUState, sizeof(Snapshot));
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    if (!instance) {
        return fmi3Error;
    }
    if (FMUState && *FMUState) {
        free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    Instance *inst = (Instance *)instance;
    (void)FMUState;
    if (!inst || !allowed(inst, "fmi3SerializedFMUStateSize", ANY_PHASE)) {
        return fmi3Error;
    }
    if (!size) {
        return fail(inst, "fmi3SerializedFMUStateSize: null argument");
    }
    *size = SERIALIZED_SIZE;
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    if (!inst || !allowed(inst, "fmi3SerializeFMUState", ANY_PHASE)) {
        return fmi3Error;
    }
    if (!FMUState || !serializedState) {
        return fail(inst, "fmi3SerializeFMUState: null argument");
    }
    if (core_serialize((const Snapshot *)FMUState, STATE_TAG, serializedState, size, msg, sizeof msg) != 0) {
        return fail_with(inst, "fmi3SerializeFMUState", msg);
    }
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    Snapshot snap;
    if (!inst || !allowed(inst, "fmi3DeserializeFMUState", ANY_PHASE)) {
        return fmi3Error;
    }
    if (!serializedState || !FMUState) {
        return fail(inst, "fmi3DeserializeFMUState: null argument");
    }
    if (core_deserialize(serializedState, size, STATE_TAG, &snap, msg, sizeof msg) != 0) {
        return fail_with(inst, "fmi3DeserializeFMUState", msg);
    }
    if (!*FMUState) {
        *FMUState = calloc(1, sizeof(Snapshot));
        if (!*FMUState) {
            return fail(inst, "fmi3DeserializeFMUState: out of memory");
        }
    }
    memcpy(*FMUState, &snap, sizeof snap);
    return fmi3OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Configuration, clocks, event mode and model exchange: not provided                               */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterConfigurationMode");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates");
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return unsupported(instance, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators;
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    (void)nominals;
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    Instance *inst = (Instance *)instance;
    if (!inst || !nEventIndicators) {
        return fmi3Error;
    }
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    Instance *inst = (Instance *)instance;
    if (!inst || !nContinuousStates) {
        return fmi3Error;
    }
    *nContinuousStates = 0; /* the states are internal to co-simulation */
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition");
}

/* ---------------------------------------------------------------------------------------------- */
/* Co-Simulation                                                                                    */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterStepMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    (void)valueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return nValueReferences == 0 && instance ? fmi3OK : unsupported(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    Instance *inst = (Instance *)instance;
    char msg[MESSAGE_LENGTH];
    (void)noSetFMUStatePriorToCurrentPoint; /* nothing is buffered for rollback */

    if (!inst || !allowed(inst, "fmi3DoStep", PHASE_STEP)) {
        return fmi3Error;
    }
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        return fail(inst, "fmi3DoStep: null argument");
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->s.time;
    if (core_do_step(&inst->s, currentCommunicationPoint, communicationStepSize, msg, sizeof msg) != 0) {
        return fail_with(inst, "fmi3DoStep", msg);
    }
    *lastSuccessfulTime = inst->s.time;
    return fmi3OK;
}
