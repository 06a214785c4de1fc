/*
 * model_core.c - the FMI-independent half of the glue (see model_core.h): one copy of the start values,
 * the setter checks, RK4 sub-stepping and FMU state serialization for fmi2_glue.c and fmi3_glue.c.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model_core.h"

static const char *const LOG_CATEGORIES[] = {"logStatusError", "logStatusWarning", "logAll"};
#define N_LOG_CATEGORIES (sizeof(LOG_CATEGORIES) / sizeof(LOG_CATEGORIES[0]))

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

void core_reset(Snapshot *s)
{
    s->time = 0.0;
    s->phase = PHASE_INSTANTIATED;
    s->outputs_valid = 0;
    set_start_values(&s->data);
}

int core_known_log_category(const char *category)
{
    size_t j;
    for (j = 0; j < N_LOG_CATEGORIES; j++) {
        if (category && strcmp(category, LOG_CATEGORIES[j]) == 0) {
            return 1;
        }
    }
    return 0;
}

const char *core_phase_name(int phase, const char *error_state)
{
    switch (phase) {
    case PHASE_INSTANTIATED: return "the instantiated state";
    case PHASE_INITIALIZATION: return "initialization mode";
    case PHASE_STEP: return "step mode";
    case PHASE_TERMINATED: return "the terminated state";
    default: return error_state;
    }
}

int core_ensure_outputs(Snapshot *s, char *msg, size_t msg_len)
{
    if (s->outputs_valid) {
        return 0;
    }
    if (s->phase & (PHASE_INSTANTIATED | PHASE_INITIALIZATION)) {
        if (model_initialize(&s->data, msg, msg_len) != 0) {
            return -1;
        }
    }
    model_update_outputs(&s->data);
    s->outputs_valid = 1;
    return 0;
}

int core_exit_initialization(Snapshot *s, char *msg, size_t msg_len)
{
    if (model_initialize(&s->data, msg, msg_len) != 0) {
        return -1;
    }
    s->phase = PHASE_STEP;
    s->outputs_valid = 0;
    return 0;
}

int core_check_real_vr(uint32_t vr, const char *type, char *msg, size_t msg_len)
{
    if (vr >= N_REALS) {
        snprintf(msg, msg_len, "%u is not a value reference of a %s variable", (unsigned)vr, type);
        return -1;
    }
    return 0;
}

int core_check_integer_vr(uint32_t vr, const char *type, char *msg, size_t msg_len)
{
    if (vr < INTEGER_VR_BASE || vr >= INTEGER_VR_BASE + N_INTEGERS) {
        snprintf(msg, msg_len, "%u is not a value reference of an %s variable", (unsigned)vr, type);
        return -1;
    }
    return 0;
}

int core_real_is_computed(uint32_t vr)
{
    const Causality causality = MODEL_REALS[vr].causality;
    return causality == CAUSALITY_OUTPUT || causality == CAUSALITY_CALCULATED_PARAMETER;
}

/* 1 when the variable called name may be set in the current phase; otherwise 0 and the reason in msg. */
static int settable(const Snapshot *s, const char *name, Causality causality, Variability variability, char *msg,
                    size_t msg_len)
{
    const char *why = NULL;
    if (causality == CAUSALITY_OUTPUT) {
        why = "is an output and cannot be set";
    } else if (causality == CAUSALITY_CALCULATED_PARAMETER) {
        why = "is a calculated parameter and cannot be set";
    } else if (s->phase == PHASE_STEP && causality == CAUSALITY_PARAMETER && variability == VARIABILITY_FIXED) {
        why = "is a fixed parameter and can only be set before the end of initialization";
    }
    if (why) {
        snprintf(msg, msg_len, "%s %s", name, why);
        return 0;
    }
    return 1;
}

int core_check_set_real(const Snapshot *s, uint32_t vr, double value, const char *type, char *msg,
                        size_t msg_len)
{
    const RealVariable *v;
    if (core_check_real_vr(vr, type, msg, msg_len) != 0) {
        return -1;
    }
    v = &MODEL_REALS[vr];
    if (!settable(s, v->name, v->causality, v->variability, msg, msg_len)) {
        return -1;
    }
    if (!isfinite(value)) {
        snprintf(msg, msg_len, "%s must be finite (got %g)", v->name, value);
        return -1;
    }
    if (value < v->min || value > v->max) {
        snprintf(msg, msg_len, "%s = %g is out of range [%g, %g]", v->name, value, v->min, v->max);
        return -1;
    }
    return 0;
}

int core_check_set_integer(const Snapshot *s, uint32_t vr, int value, const char *type, char *msg,
                           size_t msg_len)
{
    const IntegerVariable *v;
    if (core_check_integer_vr(vr, type, msg, msg_len) != 0) {
        return -1;
    }
    v = &MODEL_INTEGERS[vr - INTEGER_VR_BASE];
    if (!settable(s, v->name, v->causality, v->variability, msg, msg_len)) {
        return -1;
    }
    if (value < v->min || value > v->max) {
        snprintf(msg, msg_len, "%s = %d is out of range [%d, %d]", v->name, value, v->min, v->max);
        return -1;
    }
    return 0;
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

int core_do_step(Snapshot *s, double current_time, double step, char *msg, size_t msg_len)
{
    double h, remaining, t_end;
    if (!isfinite(step) || step < 0.0) {
        snprintf(msg, msg_len, "communication step size must be finite and >= 0 (got %g)", step);
        return -1;
    }
    if (!isfinite(current_time) || fabs(current_time - s->time) > 1e-9 * (1.0 + fabs(s->time))) {
        snprintf(msg, msg_len, "communication point %.17g does not match the FMU time %.17g", current_time,
                 s->time);
        return -1;
    }
    h = s->data.real[VR_H_INTERNAL];
    t_end = current_time + step;
    /* Fixed internal steps with a shorter last one: any communication step lands exactly on its end
     * point, and the trajectory does not depend on how the master chops time (up to RK4 error). */
    remaining = step;
    while (remaining > 1e-9 * h) {
        double dt = remaining < h * (1.0 + 1e-9) ? remaining : h;
        rk4_step(&s->data, dt);
        remaining -= dt;
    }
    if (!state_is_finite(&s->data)) {
        snprintf(msg, msg_len, "the state became non-finite between t = %g and %g s", s->time, t_end);
        return -1;
    }
    s->time = t_end;
    s->outputs_valid = 0;
    return 0;
}

static void make_header(SerialHeader *header, const char *tag)
{
    memset(header, 0, sizeof *header);
    strncpy(header->tag, tag, STATE_TAG_LENGTH - 1);
    header->payload_size = sizeof(Snapshot);
}

int core_serialize(const Snapshot *state, const char *tag, void *out, size_t size, char *msg, size_t msg_len)
{
    SerialHeader header;
    if (size < SERIALIZED_SIZE) {
        snprintf(msg, msg_len, "buffer of %lu bytes is smaller than the %lu bytes needed", (unsigned long)size,
                 (unsigned long)SERIALIZED_SIZE);
        return -1;
    }
    make_header(&header, tag);
    memcpy(out, &header, sizeof header);
    memcpy((unsigned char *)out + sizeof header, state, sizeof(Snapshot));
    return 0;
}

int core_deserialize(const void *bytes, size_t size, const char *tag, Snapshot *state, char *msg,
                     size_t msg_len)
{
    SerialHeader header, expected;
    Snapshot snap;
    if (size != SERIALIZED_SIZE) {
        snprintf(msg, msg_len, "expected %lu bytes for a %s state, got %lu", (unsigned long)SERIALIZED_SIZE,
                 MODEL_NAME, (unsigned long)size);
        return -1;
    }
    memcpy(&header, bytes, sizeof header);
    make_header(&expected, tag);
    if (memcmp(header.tag, expected.tag, STATE_TAG_LENGTH) != 0 || header.payload_size != sizeof(Snapshot)) {
        snprintf(msg, msg_len, "the bytes are not a serialized %s state", MODEL_NAME);
        return -1;
    }
    memcpy(&snap, (const unsigned char *)bytes + sizeof header, sizeof snap);
    if (!isfinite(snap.time) || !state_is_finite(&snap.data) ||
        (snap.phase != PHASE_INSTANTIATED && snap.phase != PHASE_INITIALIZATION && snap.phase != PHASE_STEP &&
         snap.phase != PHASE_TERMINATED && snap.phase != PHASE_ERROR)) {
        snprintf(msg, msg_len, "the serialized %s state is corrupt", MODEL_NAME);
        return -1;
    }
    memcpy(state, &snap, sizeof snap); /* bytes, padding included: a re-serialized state is identical */
    return 0;
}
