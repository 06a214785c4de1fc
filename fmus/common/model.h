/*
 * model.h - the contract between the shared FMI glue (model_core.c with fmi2_glue.c or fmi3_glue.c)
 * and one vehicle model.
 *
 * Each model folder provides a config.h (identifier, GUID, value references, sizes, the struct of
 * derived constants) and a model.c implementing the functions below.  The glue owns everything FMI:
 * the instance life cycle, value access with causality/variability and range checks, sub-stepping with
 * a fixed-step RK4 integrator, FMU state save/restore and serialization.  A model is therefore a table of
 * variables plus an ODE right-hand side; it never sees an FMI type.
 *
 * All model state lives in ModelData, a plain struct without pointers, so that saving, restoring and
 * serializing an FMU state is a byte copy of fixed size.
 */
#ifndef AUV_MODEL_H
#define AUV_MODEL_H

#include <stddef.h>

#include "config.h"

/* C99 has no zero-length arrays; a model without Integer variables still gets one unused slot. */
#define INTEGER_SLOTS (N_INTEGERS > 0 ? N_INTEGERS : 1)

/* Integer value references follow the Real ones so that every value reference is unique. */
#define INTEGER_VR_BASE N_REALS

typedef enum {
    CAUSALITY_PARAMETER,
    CAUSALITY_CALCULATED_PARAMETER,
    CAUSALITY_INPUT,
    CAUSALITY_OUTPUT
} Causality;

typedef enum {
    VARIABILITY_FIXED,
    VARIABILITY_TUNABLE,
    VARIABILITY_CONTINUOUS,
    VARIABILITY_DISCRETE
} Variability;

/* One Real variable; the index in MODEL_REALS is its value reference.  Setters reject values outside
 * [min, max] (inputs use +-INFINITY: they only have to be finite and are saturated by the model). */
typedef struct {
    const char *name;
    Causality causality;
    Variability variability;
    double start;
    double min;
    double max;
} RealVariable;

typedef struct {
    const char *name;
    Causality causality;
    Variability variability;
    int start;
    int min;
    int max;
} IntegerVariable;

typedef struct {
    double real[N_REALS];
    int integer[INTEGER_SLOTS];
    double x[N_STATES];   /* continuous state integrated by the glue */
    ModelConstants k;     /* derived from the parameters by model_initialize */
} ModelData;

extern const RealVariable MODEL_REALS[N_REALS];
extern const IntegerVariable MODEL_INTEGERS[INTEGER_SLOTS];

/* Checks the parameters against each other, derives the constants and sets the initial state from the
 * parameters.  Returns 0, or -1 after writing a message naming the offending parameters into msg. */
int model_initialize(ModelData *m, char *msg, size_t msg_len);

/* The right-hand side dx = f(x) of the closed-loop ODE; inputs and parameters are read from m.  Must not
 * allocate, and must return finite values for finite x. */
void model_derivatives(const ModelData *m, const double *x, double *dx);

/* Projects the state back onto its manifold after each internal step (unit quaternion, bounded
 * actuators, wrapped angles). */
void model_after_step(ModelData *m);

/* Writes the output variables into m->real from the state (and from the inputs, for outputs with
 * direct feedthrough). */
void model_update_outputs(ModelData *m);

#endif /* AUV_MODEL_H */
