/* config.h - Unicycle: identity, value references and sizes (must match modelDescription.xml). */
#ifndef UNICYCLE_CONFIG_H
#define UNICYCLE_CONFIG_H

#define MODEL_IDENTIFIER Unicycle
#define MODEL_GUID "{5b1f7c3e-2a90-4d6b-9e48-7c0a3d12f5b9}"

/* Real value references: the order of the <ModelVariables> in modelDescription.xml. */
typedef enum {
    /* outputs (phi, theta, v, p, q are always 0: the same outputs as Remus100, so one wrapper fits) */
    VR_X, VR_Y, VR_Z, VR_PHI, VR_THETA, VR_PSI,
    VR_U, VR_V, VR_W, VR_P, VR_Q, VR_R,
    /* inputs */
    VR_U_REF, VR_R_REF, VR_Z_REF,
    /* initial pose and speed */
    VR_X0, VR_Y0, VR_Z0, VR_PSI0, VR_U0,
    /* lags and limits */
    VR_TAU_U, VR_TAU_R, VR_TAU_Z,
    VR_U_MIN, VR_U_MAX, VR_R_MAX, VR_W_MAX,
    /* solver */
    VR_H_INTERNAL,
    /* inputs: the water's velocity over ground (after the others, so their value references stay) */
    VR_CURRENT_NORTH, VR_CURRENT_EAST,
    N_REALS
} RealRef;

#define N_INTEGERS 0

/* Continuous state: planar position, depth, heading, surge speed, yaw rate. */
typedef enum { S_X, S_Y, S_Z, S_PSI, S_U, S_R, N_STATES } StateIndex;

/* Constants derived once from the fixed parameters (model_initialize). */
typedef struct {
    double inv_tau_u; /* 1/s */
    double inv_tau_r; /* 1/s */
    double inv_tau_z; /* 1/s */
} ModelConstants;

#endif /* UNICYCLE_CONFIG_H */
