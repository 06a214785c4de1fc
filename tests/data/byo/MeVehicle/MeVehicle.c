/*
 * MeVehicle.c - a kinematic AUV as an FMI 2.0 Model Exchange FMU, for the tests: the master integrates
 * it.  NED, SI.  States x y z psi u:  x' = u cos psi,  y' = u sin psi,  z' = (z_ref - z) / tau_z,
 * psi' = sat(r_ref, r_max),  u' = (u_ref - u) / tau_u.  Plain C99, one instance struct, no globals.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{6f0b3c1e-9a47-4d2b-8e15-3c7a2f9d1b04}"
#define NX 5

/* value references: outputs/states 0-4, inputs 5-7, parameters 8-15, derivatives 16-20 */
enum { X, Y, Z, PSI, U, U_REF, R_REF, Z_REF, X0, Y0, Z0, PSI0, U0, TAU_U, TAU_Z, R_MAX, DER, NV = DER + NX };

typedef struct {
    double v[NV];
    double time;
    fmi2CallbackFunctions cb;
} Instance;

static void derivatives(const Instance *m, double *dx)
{
    const double *v = m->v;
    const double r = fmax(-v[R_MAX], fmin(v[R_MAX], v[R_REF]));
    dx[0] = v[U] * cos(v[PSI]);
    dx[1] = v[U] * sin(v[PSI]);
    dx[2] = (v[Z_REF] - v[Z]) / v[TAU_Z];
    dx[3] = r;
    dx[4] = (v[U_REF] - v[U]) / v[TAU_U];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Instance *m;
    (void)name; (void)resources; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || !guid || strcmp(guid, GUID) != 0 || !cb) return NULL;
    m = (Instance *)calloc(1, sizeof *m);
    if (!m) return NULL;
    m->cb = *cb;
    m->v[TAU_U] = 0.5;
    m->v[TAU_Z] = 1.0;
    m->v[R_MAX] = 0.2;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop)
{
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Instance *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    m->v[X] = m->v[X0]; m->v[Y] = m->v[Y0]; m->v[Z] = m->v[Z0]; m->v[PSI] = m->v[PSI0]; m->v[U] = m->v[U0];
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    Instance *m = (Instance *)c;
    double dx[NX];
    size_t i;
    derivatives(m, dx);
    for (i = 0; i < n; i++) {
        if (vr[i] >= NV) return fmi2Error;
        value[i] = vr[i] >= DER ? dx[vr[i] - DER] : m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] < U_REF || vr[i] > R_MAX || !isfinite(value[i])) return fmi2Error; /* inputs, parameters */
        if ((vr[i] == TAU_U || vr[i] == TAU_Z) && !(value[i] > 0.0)) return fmi2Error;
    }
    for (i = 0; i < n; i++) m->v[vr[i]] = value[i];
    return fmi2OK;
}

#define NO_VARIABLES(fn, T) \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, T value[]) \
    { (void)c; (void)vr; (void)value; return n == 0 ? fmi2OK : fmi2Error; }
NO_VARIABLES(fmi2GetInteger, fmi2Integer)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean)
NO_VARIABLES(fmi2GetString, fmi2String)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean)
NO_VARIABLES(fmi2SetString, const fmi2String)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[])
{ (void)c; (void)u; (void)nu; (void)k; (void)nk; (void)dk; (void)du; return fmi2Error; }

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)c;
    memset(info, 0, sizeof *info);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter, fmi2Boolean *stop)
{
    (void)c; (void)noSet;
    *enter = fmi2False;
    *stop = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { ((Instance *)c)->time = time; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Instance *m = (Instance *)c;
    if (nx != NX) return fmi2Error;
    memcpy(m->v, x, NX * sizeof x[0]); /* the states are value references 0-4 */
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    if (nx != NX) return fmi2Error;
    derivatives((Instance *)c, dx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) { (void)c; (void)z; return nz ? fmi2Error : fmi2OK; }

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    if (nx != NX) return fmi2Error;
    memcpy(x, ((Instance *)c)->v, NX * sizeof x[0]);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    size_t i;
    (void)c;
    for (i = 0; i < nx; i++) x[i] = 1.0;
    return fmi2OK;
}
