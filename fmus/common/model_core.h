/*
 * model_core.h - what the FMI 2.0 glue (fmi2_glue.c) and the FMI 3.0 glue (fmi3_glue.c) share.
 *
 * An instance's simulation state (Snapshot) and its phases, start values, outputs on demand, the checks
 * of every value a master sets, fixed-step RK4 sub-stepping and the byte layout of a serialized FMU
 * state.  No FMI type appears here: both glues call this one copy, so both versions of a model step
 * identically, and each glue keeps only its FMI API (types, logging, memory, function names).
 *
 * A function that can fail returns 0, or -1 after writing into msg a message that does not name the FMI
 * function; the glue prefixes the name, logs it and puts the instance into the error state.  Nothing here
 * allocates or keeps static data.
 */
#ifndef AUV_MODEL_CORE_H
#define AUV_MODEL_CORE_H

#include <stddef.h>
#include <stdint.h>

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
#define SETTABLE_PHASES (PHASE_INSTANTIATED | PHASE_INITIALIZATION | PHASE_STEP)

/* Everything that determines the simulation: an FMU state is a copy of this struct, and its
 * serialization is a fixed header followed by these bytes. */
typedef struct {
    double time;
    int phase;
    int outputs_valid;
    ModelData data;
} Snapshot;

typedef struct {
    char tag[STATE_TAG_LENGTH]; /* model identifier (and FMI version), so other FMUs' states are refused */
    uint64_t payload_size;
} SerialHeader;

#define SERIALIZED_SIZE (sizeof(SerialHeader) + sizeof(Snapshot))

/* A fresh instance, also after a reset: time 0, the instantiated state, the start values. */
void core_reset(Snapshot *s);

/* 1 when category is one of the log categories the model descriptions declare. */
int core_known_log_category(const char *category);

/* The phase as text for "... is not allowed in <phase>"; error_state names the error state, whose way
 * out differs between the FMI versions. */
const char *core_phase_name(int phase, const char *error_state);

/* Outputs are computed on demand: after a step, a restore, or a change of an input with feedthrough.
 * Before the first step they follow from the parameters set so far. */
int core_ensure_outputs(Snapshot *s, char *msg, size_t msg_len);

/* Leaves initialization mode: derives the constants from the parameters and enters step mode. */
int core_exit_initialization(Snapshot *s, char *msg, size_t msg_len);

/* Value references.  type is the FMI version's name of the variable type ("Real" or "Float64",
 * "Integer" or "Int32"), for the messages. */
int core_check_real_vr(uint32_t vr, const char *type, char *msg, size_t msg_len);
int core_check_integer_vr(uint32_t vr, const char *type, char *msg, size_t msg_len);

/* 1 when reading the Real variable vr needs the outputs brought up to date (vr already checked). */
int core_real_is_computed(uint32_t vr);

/* Whether value may be written to vr now: an existing, settable variable in the current phase, and for
 * Reals a finite value; every value within the variable's [min, max].  Writes nothing. */
int core_check_set_real(const Snapshot *s, uint32_t vr, double value, const char *type, char *msg,
                        size_t msg_len);
int core_check_set_integer(const Snapshot *s, uint32_t vr, int value, const char *type, char *msg,
                           size_t msg_len);

/* Advances the model from current_time by step with fixed internal RK4 steps (the last one shorter),
 * after checking the step and that current_time is the FMU's time.  No allocation. */
int core_do_step(Snapshot *s, double current_time, double step, char *msg, size_t msg_len);

/* Writes a SerialHeader with tag and the snapshot into out (size bytes, at least SERIALIZED_SIZE). */
int core_serialize(const Snapshot *state, const char *tag, void *out, size_t size, char *msg, size_t msg_len);

/* Reads bytes written by core_serialize with the same tag into *state, refusing a wrong size, another
 * FMU's or version's tag, a non-finite time or state and an unknown phase. */
int core_deserialize(const void *bytes, size_t size, const char *tag, Snapshot *state, char *msg,
                     size_t msg_len);

#endif /* AUV_MODEL_CORE_H */
