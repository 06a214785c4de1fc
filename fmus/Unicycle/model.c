/*
 * model.c - the paper's idealised vehicle: planar unicycle kinematics with first-order speed, yaw-rate
 * and depth responses and hard limits.
 *
 *     x' = u cos(psi) + c_n    y' = u sin(psi) + c_e    psi' = r
 *     u' = (sat(u_ref, u_min, u_max) - u) / tau_u
 *     r' = (sat(r_ref, -r_max, r_max) - r) / tau_r
 *     z' = w = sat((z_ref - z) / tau_z, -w_max, w_max)
 *
 * Integrated by the glue's RK4 like Remus100, rather than in closed form: u and r have exact solutions
 * between input changes, but x and y integrate u cos(psi) with both u and psi changing, which has none.
 * With h_internal <= tau/2 (checked) RK4's error per step is below (h/tau)^5 / 120, about 3e-9 at the
 * defaults, and the lags cannot overshoot their limits, so the state stays inside [u_min, u_max] and
 * |r| <= r_max.
 *
 * The current (c_n, c_e), the water's velocity over ground in NED, is an input: the vehicle moves
 * through the water with u along psi and the water carries it, so over ground it moves with the sum
 * (the kinematics of a vehicle in an irrotational current, Fossen 2021, chapter 10).  u, v stay
 * the velocity through the water.  With no current the sums are skipped, so the arithmetic is the
 * still-water model's to the bit.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

#define PI 3.14159265358979323846
#define INF INFINITY

#define OUT(n) {n, CAUSALITY_OUTPUT, VARIABILITY_CONTINUOUS, 0.0, -INF, INF}
#define IN(n) {n, CAUSALITY_INPUT, VARIABILITY_CONTINUOUS, 0.0, -INF, INF}
#define FIXED(n, start, lo, hi) {n, CAUSALITY_PARAMETER, VARIABILITY_FIXED, start, lo, hi}

const RealVariable MODEL_REALS[N_REALS] = {
    [VR_X] = OUT("x"), [VR_Y] = OUT("y"), [VR_Z] = OUT("z"),
    [VR_PHI] = OUT("phi"), [VR_THETA] = OUT("theta"), [VR_PSI] = OUT("psi"),
    [VR_U] = OUT("u"), [VR_V] = OUT("v"), [VR_W] = OUT("w"),
    [VR_P] = OUT("p"), [VR_Q] = OUT("q"), [VR_R] = OUT("r"),

    [VR_U_REF] = IN("u_ref"), [VR_R_REF] = IN("r_ref"), [VR_Z_REF] = IN("z_ref"),

    [VR_X0] = FIXED("x0", 0.0, -1e7, 1e7),
    [VR_Y0] = FIXED("y0", 0.0, -1e7, 1e7),
    [VR_Z0] = FIXED("z0", 0.0, 0.0, 6000.0),
    [VR_PSI0] = FIXED("psi0", 0.0, -2.0 * PI, 2.0 * PI),
    [VR_U0] = FIXED("u0", 0.0, -10.0, 10.0),

    [VR_TAU_U] = FIXED("tau_u", 0.2, 1e-3, 100.0),
    [VR_TAU_R] = FIXED("tau_r", 0.1, 1e-3, 100.0),
    [VR_TAU_Z] = FIXED("tau_z", 1.0, 1e-3, 1000.0),
    [VR_U_MIN] = FIXED("u_min", 0.0, -10.0, 10.0),
    [VR_U_MAX] = FIXED("u_max", 3.0, -10.0, 10.0),
    [VR_R_MAX] = FIXED("r_max", 1.0, 0.0, 10.0),
    [VR_W_MAX] = FIXED("w_max", 0.5, 0.0, 10.0),

    [VR_H_INTERNAL] = FIXED("h_internal", 0.01, 1e-4, 0.1),

    [VR_CURRENT_NORTH] = {"current_north", CAUSALITY_INPUT, VARIABILITY_CONTINUOUS, 0.0, -5.0, 5.0},
    [VR_CURRENT_EAST] = {"current_east", CAUSALITY_INPUT, VARIABILITY_CONTINUOUS, 0.0, -5.0, 5.0},
};

/* No Integer variables: one unused slot (see model.h). */
const IntegerVariable MODEL_INTEGERS[INTEGER_SLOTS] = {{"", CAUSALITY_PARAMETER, VARIABILITY_FIXED, 0, 0, 0}};

static double clamp(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* Heave rate: the first-order depth response, limited to +-w_max.  Also an output, with direct
 * feedthrough from z_ref. */
static double heave_rate(const ModelData *m, double z)
{
    const double *P = m->real;
    return clamp((P[VR_Z_REF] - z) * m->k.inv_tau_z, -P[VR_W_MAX], P[VR_W_MAX]);
}

int model_initialize(ModelData *m, char *msg, size_t msg_len)
{
    const double *P = m->real;
    const double tau_min = fmin(P[VR_TAU_U], fmin(P[VR_TAU_R], P[VR_TAU_Z]));

    if (P[VR_U_MIN] > P[VR_U_MAX]) {
        snprintf(msg, msg_len, "u_min (%g m/s) must not exceed u_max (%g m/s)", P[VR_U_MIN], P[VR_U_MAX]);
        return -1;
    }
    if (P[VR_U0] < P[VR_U_MIN] || P[VR_U0] > P[VR_U_MAX]) {
        snprintf(msg, msg_len, "u0 (%g m/s) must lie in [u_min, u_max] = [%g, %g] m/s", P[VR_U0], P[VR_U_MIN],
                 P[VR_U_MAX]);
        return -1;
    }
    if (P[VR_H_INTERNAL] > 0.5 * tau_min) {
        snprintf(msg, msg_len, "h_internal (%g s) must not exceed half the shortest time constant (%g s)",
                 P[VR_H_INTERNAL], tau_min);
        return -1;
    }
    m->k.inv_tau_u = 1.0 / P[VR_TAU_U];
    m->k.inv_tau_r = 1.0 / P[VR_TAU_R];
    m->k.inv_tau_z = 1.0 / P[VR_TAU_Z];

    memset(m->x, 0, sizeof m->x);
    m->x[S_X] = P[VR_X0];
    m->x[S_Y] = P[VR_Y0];
    m->x[S_Z] = P[VR_Z0];
    m->x[S_PSI] = P[VR_PSI0];
    m->x[S_U] = P[VR_U0];
    model_after_step(m);
    return 0;
}

void model_derivatives(const ModelData *m, const double *x, double *dx)
{
    const double *P = m->real;
    const double u_target = clamp(P[VR_U_REF], P[VR_U_MIN], P[VR_U_MAX]);
    const double r_target = clamp(P[VR_R_REF], -P[VR_R_MAX], P[VR_R_MAX]);
    dx[S_X] = x[S_U] * cos(x[S_PSI]);
    dx[S_Y] = x[S_U] * sin(x[S_PSI]);
    if (P[VR_CURRENT_NORTH] != 0.0 || P[VR_CURRENT_EAST] != 0.0) {
        dx[S_X] += P[VR_CURRENT_NORTH];
        dx[S_Y] += P[VR_CURRENT_EAST];
    }
    dx[S_Z] = heave_rate(m, x[S_Z]);
    dx[S_PSI] = x[S_R];
    dx[S_U] = (u_target - x[S_U]) * m->k.inv_tau_u;
    dx[S_R] = (r_target - x[S_R]) * m->k.inv_tau_r;
}

void model_after_step(ModelData *m)
{
    double *x = m->x;
    /* Keep psi in (-pi, pi] so that long runs lose no precision; the dynamics are periodic in psi. */
    if (x[S_PSI] > PI || x[S_PSI] <= -PI) {
        x[S_PSI] -= 2.0 * PI * ceil((x[S_PSI] - PI) / (2.0 * PI));
    }
    x[S_U] = clamp(x[S_U], m->real[VR_U_MIN], m->real[VR_U_MAX]);
    x[S_R] = clamp(x[S_R], -m->real[VR_R_MAX], m->real[VR_R_MAX]);
}

void model_update_outputs(ModelData *m)
{
    double *P = m->real;
    const double *x = m->x;
    P[VR_X] = x[S_X];
    P[VR_Y] = x[S_Y];
    P[VR_Z] = x[S_Z];
    P[VR_PHI] = 0.0;
    P[VR_THETA] = 0.0;
    P[VR_PSI] = x[S_PSI];
    P[VR_U] = x[S_U];
    P[VR_V] = 0.0;
    P[VR_W] = heave_rate(m, x[S_Z]);
    P[VR_P] = 0.0;
    P[VR_Q] = 0.0;
    P[VR_R] = x[S_R];
}
