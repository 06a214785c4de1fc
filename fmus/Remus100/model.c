/*
 * model.c - REMUS 100 AUV: Fossen's 6-DOF model with actuator lags and an onboard low-level autopilot.
 *
 *     M nu_r' + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau          (Fossen 2021, eq. 8.1 with currents)
 *
 * M is rigid-body plus added mass (Lamb's k-factors for a prolate spheroid), C the rigid-body and
 * added-mass Coriolis/centripetal terms, D linear damping that fades with speed plus quadratic hull
 * lift/drag and sway/yaw cross-flow drag, g the restoring moments of a neutrally buoyant hull with the
 * centre of gravity below the origin, tau the propeller thrust and torque and the fin lift and drag.
 * Constants, propeller fit and calibration follow PythonVehicleSimulator's remus100.py (Fossen); the
 * code is our own.  Departures, each for robustness outside the reference's operating envelope:
 *   - attitude is a unit quaternion (MSS remus100.m offers the same), so loops through +-90 deg pitch at
 *     full stern plane stay regular; phi, theta, psi are computed from it for the outputs;
 *   - the current is rotated into the body with the full rotation matrix and the rigid-body Coriolis term
 *     uses the linear-velocity-independent form, so the relative-velocity formulation is exact for an
 *     irrotational current (Fossen 2021, property 8.1);
 *   - hull lift uses the angle of attack and the dynamic pressure of the flow in the vertical plane, so
 *     a vehicle at rest in a current from astern does not see alpha = pi, nor one in a beam current an
 *     axial drag (sway is resisted by the cross-flow drag);
 *   - the propeller advance speed uses the speed through the water, and the propeller does not reverse.
 *
 * The low-level autopilot (control_mode = 1) is part of the same ODE: its loops' integrators and speed
 * reference model are states, so the closed loop is one system that RK4 integrates independently of
 * the communication step (the controller is continuous-time, not sampled at the communication step).
 *
 * Numerics: the glue integrates all 21 states (body velocity, position, quaternion, the three actuator
 * lags, the autopilot states) together with classical RK4 at h_internal = 0.02 s.  The fastest modes
 * are the fin lags (1/T_fin = 10 1/s, h lambda = 0.2) and the lightly damped roll pendulum (omega about
 * 6.2 rad/s, zeta = 0.3, poles -1.9 +- 5.9i, |h lambda| = 0.12).  RK4's local error there is about
 * |h lambda|^5 / 120 = 3e-7 per step, while the reference's forward Euler at the same step removes
 * about a fifth of the roll damping (decay 1.5 instead of 1.9 1/s).  Four right-hand sides per step cost
 * about 1 us in C.  Stepping the whole state at once keeps plant, actuators and controller consistent
 * inside each step; splitting them (controller sampled, plant integrated) would make the result depend
 * on the communication step.  Saturations and anti-windup switches are not smooth, which makes RK4
 * locally first order at the switching instants: between h = 0.01 and 0.02 s the track moves by about
 * 6e-5 m over a 60 s manoeuvre, far below anything the formation controller can see.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

#define PI 3.14159265358979323846
#define GRAVITY 9.81

/* Propeller of Allen et al. (2000) as fitted by Fossen: 3 blades, blade-area ratio 0.718, KT and KQ
 * linear in the advance number between J = 0 and J_max = 0.6632 (Wageningen series). */
#define KT_0 0.4566
#define KQ_0 0.0700
#define KT_MAX 0.1798
#define KQ_MAX 0.0312
#define J_MAX 0.6632
#define WAKE_FACTOR 0.944     /* Va = (1 - w) U with wake fraction w = 0.056 */
#define PROP_ROLL_SCALE 0.1   /* Fossen scales the propeller roll moment by 1/10 to match trials */
#define OSWALD 0.7            /* Oswald efficiency of the hull "wing" */
#define LINEAR_DAMPING_FADE 3.0 /* 1/(m/s): surge and sway linear damping fade as exp(-3 U_r) */

#define INF INFINITY
#define DEG (PI / 180.0)

#define OUT(n) {n, CAUSALITY_OUTPUT, VARIABILITY_CONTINUOUS, 0.0, -INF, INF}
#define IN(n) {n, CAUSALITY_INPUT, VARIABILITY_CONTINUOUS, 0.0, -INF, INF}
#define FIXED(n, start, lo, hi) {n, CAUSALITY_PARAMETER, VARIABILITY_FIXED, start, lo, hi}
#define TUNABLE(n, start, lo, hi) {n, CAUSALITY_PARAMETER, VARIABILITY_TUNABLE, start, lo, hi}

const RealVariable MODEL_REALS[N_REALS] = {
    [VR_X] = OUT("x"), [VR_Y] = OUT("y"), [VR_Z] = OUT("z"),
    [VR_PHI] = OUT("phi"), [VR_THETA] = OUT("theta"), [VR_PSI] = OUT("psi"),
    [VR_U] = OUT("u"), [VR_V] = OUT("v"), [VR_W] = OUT("w"),
    [VR_P] = OUT("p"), [VR_Q] = OUT("q"), [VR_R] = OUT("r"),
    [VR_RUDDER] = OUT("rudder"), [VR_STERN] = OUT("stern"), [VR_RPM] = OUT("rpm"),

    [VR_RUDDER_CMD] = IN("rudder_cmd"), [VR_STERN_CMD] = IN("stern_cmd"), [VR_RPM_CMD] = IN("rpm_cmd"),
    [VR_U_REF] = IN("u_ref"), [VR_R_REF] = IN("r_ref"), [VR_Z_REF] = IN("z_ref"),

    [VR_X0] = FIXED("x0", 0.0, -1e7, 1e7),
    [VR_Y0] = FIXED("y0", 0.0, -1e7, 1e7),
    [VR_Z0] = FIXED("z0", 0.0, 0.0, 6000.0),
    [VR_PSI0] = FIXED("psi0", 0.0, -2.0 * PI, 2.0 * PI),
    [VR_U0] = FIXED("u0", 0.0, 0.0, 3.0),

    [VR_CURRENT_SPEED] = TUNABLE("current_speed", 0.0, 0.0, 3.0),
    [VR_CURRENT_DIRECTION] = TUNABLE("current_direction", 0.0, -2.0 * PI, 2.0 * PI),

    [VR_H_INTERNAL] = FIXED("h_internal", 0.02, 1e-4, 0.05),

    [VR_SPEED_KP] = TUNABLE("speed_kp", 400.0, 0.0, 1e5),
    [VR_SPEED_KI] = TUNABLE("speed_ki", 100.0, 0.0, 1e5),
    [VR_SPEED_TAU] = TUNABLE("speed_tau", 2.0, 0.1, 100.0),
    [VR_YAW_KP] = TUNABLE("yaw_kp", 5.0, 0.0, 1e3),
    [VR_YAW_KI] = TUNABLE("yaw_ki", 3.0, 0.0, 1e3),
    [VR_DEPTH_KP] = TUNABLE("depth_kp", 0.2, 0.0, 10.0),
    [VR_DEPTH_KI] = TUNABLE("depth_ki", 0.001, 0.0, 10.0),
    [VR_PITCH_KP] = TUNABLE("pitch_kp", 5.0, 0.0, 1e3),
    [VR_PITCH_KI] = TUNABLE("pitch_ki", 0.3, 0.0, 1e3),
    [VR_PITCH_KD] = TUNABLE("pitch_kd", 2.0, 0.0, 1e3),
    [VR_THETA_MAX] = TUNABLE("theta_max", 0.3, 0.01, 1.2),
    [VR_R_MAX] = TUNABLE("r_max", 5.0 * DEG, 0.0, 1.0),
    [VR_TURN_RADIUS_MIN] = TUNABLE("turn_radius_min", 22.0, 1.0, 1000.0),

    [VR_LENGTH] = FIXED("length", 1.6, 0.3, 20.0),
    [VR_DIAMETER] = FIXED("diameter", 0.19, 0.02, 2.0),
    [VR_RHO] = FIXED("rho", 1026.0, 900.0, 1100.0),
    [VR_Z_G] = FIXED("z_g", 0.02, 1e-3, 0.5),
    [VR_CD_HULL] = FIXED("Cd_hull", 0.42, 0.0, 2.0),
    [VR_CD_CROSSFLOW] = FIXED("Cd_crossflow", 1.1977, 0.0, 5.0),
    [VR_FIN_AREA] = FIXED("fin_area", 0.00665, 0.0, 1.0),
    [VR_CL_RUDDER] = FIXED("CL_rudder", 0.5, 0.0, 5.0),
    [VR_CL_STERN] = FIXED("CL_stern", 0.7, 0.0, 5.0),
    [VR_FIN_MAX] = FIXED("fin_max", 15.0 * DEG, 0.0, 0.7),
    [VR_T_FIN] = FIXED("T_fin", 0.1, 0.01, 10.0),
    [VR_RPM_MAX] = FIXED("rpm_max", 1525.0, 1.0, 1e4),
    [VR_T_PROP] = FIXED("T_prop", 1.0, 0.01, 100.0),
    [VR_PROP_DIAMETER] = FIXED("prop_diameter", 0.14, 0.01, 2.0),
    [VR_THRUST_DEDUCTION] = FIXED("thrust_deduction", 0.1, 0.0, 0.9),
    [VR_T_SURGE] = FIXED("T_surge", 20.0, 0.1, 1e4),
    [VR_T_SWAY] = FIXED("T_sway", 20.0, 0.1, 1e4),
    [VR_T_HEAVE] = FIXED("T_heave", 20.0, 0.1, 1e4),
    [VR_T_YAW] = FIXED("T_yaw", 1.0, 0.01, 1e4),
    [VR_ZETA_ROLL] = FIXED("zeta_roll", 0.3, 0.0, 5.0),
    [VR_ZETA_PITCH] = FIXED("zeta_pitch", 0.8, 0.0, 5.0),
    [VR_R44] = FIXED("r44", 0.3, 0.0, 5.0),

    [VR_MASS] = {"mass", CAUSALITY_CALCULATED_PARAMETER, VARIABILITY_FIXED, 0.0, -INF, INF},

    /* Speed range and yaw-rate cap for the formation's trajectory planners (the model does not read
     * them): below the 2.55 m/s this model reaches at rpm_max, so the speed loop keeps a margin, and a
     * yaw rate a little above r_max (Fossen's REMUS 100 heading autopilot caps near 5 deg/s, see
     * PythonVehicleSimulator's remus100.py), so requests saturate in the autopilot, not the planner. */
    [VR_PLAN_U_MIN] = TUNABLE("plan_u_min", 0.5, 0.0, 3.0),
    [VR_PLAN_U_MAX] = TUNABLE("plan_u_max", 2.4, 0.0, 3.0),
    [VR_PLAN_U_CRUISE] = TUNABLE("plan_u_cruise", 1.5, 0.0, 3.0),
    [VR_PLAN_R_MAX] = TUNABLE("plan_r_max", 0.09, 0.0, 1.0),
};

const IntegerVariable MODEL_INTEGERS[INTEGER_SLOTS] = {
    [IX_CONTROL_MODE] = {"control_mode", CAUSALITY_PARAMETER, VARIABILITY_FIXED, CONTROL_MODE_AUTOPILOT,
                         CONTROL_MODE_ACTUATORS, CONTROL_MODE_AUTOPILOT},
};

/* ---------------------------------------------------------------------------------------------- */

static double clamp(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static double sq(double v)
{
    return v * v;
}

/* Rotation body -> NED from the unit quaternion (w, x, y, z) (Fossen 2021, eq. 2.72). */
static void rotation(const double *q, double R[3][3])
{
    const double w = q[0], a = q[1], b = q[2], c = q[3];
    R[0][0] = 1.0 - 2.0 * (b * b + c * c);
    R[0][1] = 2.0 * (a * b - c * w);
    R[0][2] = 2.0 * (a * c + b * w);
    R[1][0] = 2.0 * (a * b + c * w);
    R[1][1] = 1.0 - 2.0 * (a * a + c * c);
    R[1][2] = 2.0 * (b * c - a * w);
    R[2][0] = 2.0 * (a * c - b * w);
    R[2][1] = 2.0 * (b * c + a * w);
    R[2][2] = 1.0 - 2.0 * (a * a + b * b);
}

/* Inverts the 6x6 matrix a (destroyed) by Gauss-Jordan elimination with partial pivoting. */
static int invert6(double a[6][6], double inv[6][6])
{
    int i, j, k;
    for (i = 0; i < 6; i++) {
        for (j = 0; j < 6; j++) inv[i][j] = (i == j) ? 1.0 : 0.0;
    }
    for (k = 0; k < 6; k++) {
        int pivot = k;
        double f;
        for (i = k + 1; i < 6; i++) {
            if (fabs(a[i][k]) > fabs(a[pivot][k])) pivot = i;
        }
        if (fabs(a[pivot][k]) < 1e-12) return -1;
        for (j = 0; j < 6; j++) {
            double t = a[k][j]; a[k][j] = a[pivot][j]; a[pivot][j] = t;
            t = inv[k][j]; inv[k][j] = inv[pivot][j]; inv[pivot][j] = t;
        }
        f = 1.0 / a[k][k];
        for (j = 0; j < 6; j++) { a[k][j] *= f; inv[k][j] *= f; }
        for (i = 0; i < 6; i++) {
            if (i == k) continue;
            f = a[i][k];
            for (j = 0; j < 6; j++) { a[i][j] -= f * a[k][j]; inv[i][j] -= f * inv[k][j]; }
        }
    }
    return 0;
}

/* Water current in body axes for an irrotational, horizontal NED current. */
static void body_current(const double *P, double R[3][3], double vc[3])
{
    double cn, ce;
    int i;
    if (P[VR_CURRENT_SPEED] == 0.0) { /* the common case; skips two trigonometric calls per evaluation */
        vc[0] = vc[1] = vc[2] = 0.0;
        return;
    }
    cn = P[VR_CURRENT_SPEED] * cos(P[VR_CURRENT_DIRECTION]);
    ce = P[VR_CURRENT_SPEED] * sin(P[VR_CURRENT_DIRECTION]);
    for (i = 0; i < 3; i++) vc[i] = R[0][i] * cn + R[1][i] * ce; /* R^T v_NED */
}

/* Propeller thrust X and roll moment K for n >= 0 rpm at advance speed Va (Fossen's linear KT/KQ fit). */
static void propeller(const ModelData *m, double n_rpm, double va, double *X, double *K)
{
    const double n = n_rpm / 60.0;
    const double j_term = va / m->real[VR_PROP_DIAMETER]; /* advance number times n */
    *X = m->k.prop_thrust * (KT_0 * n * n + (KT_MAX - KT_0) / J_MAX * j_term * n);
    *K = m->k.prop_torque * (KQ_0 * n * n + (KQ_MAX - KQ_0) / J_MAX * j_term * n);
}

/* Propeller rpm that balances hull drag at a steady straight run with speed ur through the water:
 * the quadratic (1-t) X_prop(n, ur) = drag(ur), solved for n.  Used for the trim start (u0) and as the
 * speed loop's feedforward. */
static double trim_rpm(const ModelData *m, double ur)
{
    const double *P = m->real;
    const ModelConstants *k = &m->k;
    double drag, thrust, d, a, b, c;
    if (ur <= 0.0) return 0.0;
    drag = 0.5 * P[VR_RHO] * ur * ur * k->hull_area * k->hull_cd0 +
           k->damping[0] * exp(-LINEAR_DAMPING_FADE * ur) * ur;
    thrust = drag / (1.0 - P[VR_THRUST_DEDUCTION]);
    d = P[VR_PROP_DIAMETER];
    a = KT_0;
    b = (KT_MAX - KT_0) / J_MAX * WAKE_FACTOR * ur / d;
    c = thrust / k->prop_thrust;
    return 60.0 * (-b + sqrt(b * b + 4.0 * a * c)) / (2.0 * a);
}

/* Integral rate with conditional-integration anti-windup: the integral (kept in output units, added
 * to the output) holds while the output is saturated and the error would push it further into the
 * limit.  Not back-calculation: when the proportional term alone saturates (a 5 m depth step), that
 * drives the integral to cancel the term, and the loop then stops short of the target and creeps in on
 * the slow integral. */
static double integral_rate(double ki, double error, double raw, double limited)
{
    const double rate = ki * error;
    if ((raw > limited && rate > 0.0) || (raw < limited && rate < 0.0)) return 0.0;
    return rate;
}

/* Actuator commands from the inputs (control_mode 0) or the low-level autopilot (control_mode 1);
 * writes the integrator rates into dx. */
static void commands(const ModelData *m, const double *x, double theta, double uc, double ur, double cmd[3],
                     double *dx)
{
    const double *P = m->real;
    const double fin_max = P[VR_FIN_MAX], rpm_max = P[VR_RPM_MAX];
    double u_ref, e, raw, r_cap, r_ref, theta_raw, theta_ref;

    dx[S_U_MODEL] = dx[S_I_SPEED] = dx[S_I_YAW] = dx[S_I_DEPTH] = dx[S_I_PITCH] = 0.0;
    if (m->integer[IX_CONTROL_MODE] == CONTROL_MODE_ACTUATORS) {
        cmd[0] = clamp(P[VR_RUDDER_CMD], -fin_max, fin_max);
        cmd[1] = clamp(P[VR_STERN_CMD], -fin_max, fin_max);
        cmd[2] = clamp(P[VR_RPM_CMD], 0.0, rpm_max);
        return;
    }

    /* Surge speed (over ground, as the formation controller sees it), two degrees of freedom: the
     * feedforward from the trim map (at the speed through the water that u_ref needs) does the work, and
     * a PI acts on the deviation from a first-order model of the intended response.  The PI then only
     * sees model error (fin drag in turns, current), so its integral does not wind up during a step and
     * the step does not overshoot. */
    u_ref = fmax(P[VR_U_REF], 0.0);
    dx[S_U_MODEL] = (u_ref - x[S_U_MODEL]) / P[VR_SPEED_TAU];
    e = x[S_U_MODEL] - x[S_U];
    raw = trim_rpm(m, u_ref - uc) + P[VR_SPEED_KP] * e + x[S_I_SPEED];
    cmd[2] = clamp(raw, 0.0, rpm_max);
    dx[S_I_SPEED] = integral_rate(P[VR_SPEED_KI], e, raw, cmd[2]);

    /* Yaw rate: the reference is capped to what the hull can turn at the current speed through the water
     * (r = U / R_min) and to r_max, so an infeasible request saturates instead of winding up. */
    r_cap = fmin(P[VR_R_MAX], fmax(ur, 0.0) / P[VR_TURN_RADIUS_MIN]);
    r_ref = clamp(P[VR_R_REF], -r_cap, r_cap);
    e = r_ref - x[S_R];
    raw = P[VR_YAW_KP] * e + x[S_I_YAW];
    cmd[0] = clamp(raw, -fin_max, fin_max);
    dx[S_I_YAW] = integral_rate(P[VR_YAW_KI], e, raw, cmd[0]);

    /* Depth cascade: depth PI -> pitch reference (nose down, theta < 0, to go deeper) -> pitch PID with
     * the derivative on the measured pitch rate (no kick on reference steps).  A positive stern plane
     * pitches the nose down. */
    e = x[S_D] - P[VR_Z_REF];
    theta_raw = P[VR_DEPTH_KP] * e + x[S_I_DEPTH];
    theta_ref = clamp(theta_raw, -P[VR_THETA_MAX], P[VR_THETA_MAX]);
    dx[S_I_DEPTH] = integral_rate(P[VR_DEPTH_KI], e, theta_raw, theta_ref);

    /* Feedforward: the stern-plane angle whose moment balances the restoring moment at theta_ref,
     * -x_fin Z_s = W z_g sin(theta_ref); the PID then only corrects.  Without it the pitch integral has
     * to hold that angle and, unwinding slowly, makes the depth overshoot. */
    e = theta - theta_ref;
    raw = -m->k.weight * P[VR_Z_G] * sin(theta_ref) / (-m->k.x_fin * m->k.stern_gain * fmax(ur * ur, 0.25)) +
          P[VR_PITCH_KP] * e + P[VR_PITCH_KD] * x[S_Q] + x[S_I_PITCH];
    cmd[1] = clamp(raw, -fin_max, fin_max);
    dx[S_I_PITCH] = integral_rate(P[VR_PITCH_KI], e, raw, cmd[1]);
}

/* ---------------------------------------------------------------------------------------------- */

int model_initialize(ModelData *m, char *msg, size_t msg_len)
{
    double *P = m->real;
    ModelConstants *k = &m->k;
    const double L = P[VR_LENGTH], D = P[VR_DIAMETER], rho = P[VR_RHO], zg = P[VR_Z_G];
    const double a = L / 2.0, b = D / 2.0;
    double mass, Ix, Iy, Iz, e, lg, alpha0, beta0, k1, k2, kprime, M[6][6], w_roll, w_pitch, dxs;
    double R[3][3], vc[3], n0;
    int i, j;

    if (L < 2.0 * D) {
        snprintf(msg, msg_len, "length (%g m) must be at least twice the diameter (%g m): the hydrodynamics"
                 " are those of a slender spheroid", L, D);
        return -1;
    }
    if (P[VR_H_INTERNAL] > 0.5 * P[VR_T_FIN] || P[VR_H_INTERNAL] > 0.5 * P[VR_T_PROP]) {
        snprintf(msg, msg_len, "h_internal (%g s) must not exceed half of T_fin (%g s) and of T_prop (%g s)",
                 P[VR_H_INTERNAL], P[VR_T_FIN], P[VR_T_PROP]);
        return -1;
    }

    /* Rigid body: a neutrally buoyant prolate spheroid with the CG z_g below the origin. */
    mass = 4.0 / 3.0 * PI * rho * a * b * b;
    Ix = 0.4 * mass * b * b;
    Iy = 0.2 * mass * (a * a + b * b);
    Iz = Iy;
    k->mass = mass;
    k->weight = mass * GRAVITY;
    k->inertia[0] = Ix + mass * zg * zg;
    k->inertia[1] = Iy + mass * zg * zg;
    k->inertia[2] = Iz;

    /* Added mass from Lamb's k-factors (Fossen 2021, section 8.4.2); roll added inertia r44 Ix. */
    e = sqrt(1.0 - sq(b / a));
    lg = log((1.0 + e) / (1.0 - e));
    alpha0 = 2.0 * (1.0 - e * e) / pow(e, 3) * (0.5 * lg - e);
    beta0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * pow(e, 3)) * lg;
    k1 = alpha0 / (2.0 - alpha0);
    k2 = beta0 / (2.0 - beta0);
    kprime = pow(e, 4) * (beta0 - alpha0) /
             ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (beta0 - alpha0)));
    k->added[0] = mass * k1;
    k->added[1] = mass * k2;
    k->added[2] = mass * k2;
    k->added[3] = P[VR_R44] * Ix;
    k->added[4] = kprime * Iy;
    k->added[5] = kprime * Iy;

    /* M = M_RB (about the origin, CG offset r_g = [0 0 z_g]) + M_A. */
    memset(M, 0, sizeof M);
    for (i = 0; i < 3; i++) M[i][i] = mass;
    for (i = 0; i < 3; i++) M[3 + i][3 + i] = k->inertia[i];
    M[0][4] = M[4][0] = mass * zg;
    M[1][3] = M[3][1] = -mass * zg;
    for (i = 0; i < 6; i++) M[i][i] += k->added[i];

    /* Linear damping: time constants in surge, sway, heave and yaw; damping ratios of the roll and pitch
     * pendulum modes set by the metacentric height z_g. */
    w_roll = sqrt(k->weight * zg / M[3][3]);
    w_pitch = sqrt(k->weight * zg / M[4][4]);
    k->damping[0] = M[0][0] / P[VR_T_SURGE];
    k->damping[1] = M[1][1] / P[VR_T_SWAY];
    k->damping[2] = M[2][2] / P[VR_T_HEAVE];
    k->damping[3] = M[3][3] * 2.0 * P[VR_ZETA_ROLL] * w_roll;
    k->damping[4] = M[4][4] * 2.0 * P[VR_ZETA_PITCH] * w_pitch;
    k->damping[5] = M[5][5] / P[VR_T_YAW];

    if (invert6(M, k->Minv) != 0) {
        snprintf(msg, msg_len, "the mass matrix is singular for these vehicle constants");
        return -1;
    }

    /* The hull as a low-aspect-ratio wing (Beard and McLain): planform 70 % of L x D. */
    k->hull_area = 0.7 * L * D;
    k->hull_cd0 = P[VR_CD_HULL] * PI * b * b / k->hull_area;
    k->hull_aspect = D * D / k->hull_area;
    k->hull_cl_alpha = PI * k->hull_aspect / (1.0 + sqrt(1.0 + sq(k->hull_aspect / 2.0)));

    /* Rudder (one, two blades) and stern planes (two) at the tail. */
    k->rudder_gain = 0.5 * rho * 2.0 * P[VR_FIN_AREA] * P[VR_CL_RUDDER];
    k->stern_gain = 0.5 * rho * 2.0 * P[VR_FIN_AREA] * P[VR_CL_STERN];
    k->x_fin = -a;
    k->prop_thrust = rho * pow(P[VR_PROP_DIAMETER], 4);
    k->prop_torque = rho * pow(P[VR_PROP_DIAMETER], 5);

    /* Cross-flow drag by strip theory over the hull length, midpoint rule. */
    dxs = L / N_STRIPS;
    for (i = 0; i < N_STRIPS; i++) k->strip_x[i] = -a + (i + 0.5) * dxs;
    k->crossflow_gain = 0.5 * rho * D * P[VR_CD_CROSSFLOW] * dxs;

    P[VR_MASS] = mass;

    /* Initial state: level, heading psi0, surging at u0 with the propeller at the matching trim rpm. */
    memset(m->x, 0, sizeof m->x);
    m->x[S_U] = P[VR_U0];
    m->x[S_U_MODEL] = P[VR_U0];
    m->x[S_N] = P[VR_X0];
    m->x[S_E] = P[VR_Y0];
    m->x[S_D] = P[VR_Z0];
    m->x[S_QW] = cos(0.5 * P[VR_PSI0]);
    m->x[S_QZ] = sin(0.5 * P[VR_PSI0]);
    rotation(&m->x[S_QW], R);
    body_current(P, R, vc);
    n0 = trim_rpm(m, P[VR_U0] - vc[0]);
    if (n0 > P[VR_RPM_MAX]) {
        snprintf(msg, msg_len, "u0 = %g m/s needs %.0f rpm in trim, more than rpm_max = %g", P[VR_U0], n0,
                 P[VR_RPM_MAX]);
        return -1;
    }
    m->x[S_RPM] = n0;
    for (i = 0; i < 6; i++) {
        for (j = 0; j < 6; j++) {
            if (!isfinite(k->Minv[i][j])) {
                snprintf(msg, msg_len, "the vehicle constants give a non-finite mass matrix");
                return -1;
            }
        }
    }
    return 0;
}

void model_derivatives(const ModelData *m, const double *x, double *dx)
{
    const double *P = m->real;
    const ModelConstants *k = &m->k;
    const double rho = P[VR_RHO], fin_max = P[VR_FIN_MAX];
    const double u = x[S_U], v = x[S_V], w = x[S_W], p = x[S_P], q = x[S_Q], r = x[S_R];
    const double *quat = &x[S_QW];
    double R[3][3], vc[3], ur, vr, wr, U_r, theta, cmd[3], dr, ds, n;
    double tau[6], X_prop, K_prop, U_rh2, U_rv2, Z_s, Y_r;
    double alpha, cl, cd, F_lift, F_drag, cu, cw, Y_cf, N_cf;
    double fade, f[6], Ar[6];
    double Iw[3];
    int i, j;

    rotation(quat, R);
    body_current(P, R, vc);
    ur = u - vc[0];
    vr = v - vc[1];
    wr = w - vc[2];
    U_r = sqrt(ur * ur + vr * vr + wr * wr);
    theta = -asin(clamp(R[2][0], -1.0, 1.0));

    /* Actuators: first-order lags towards saturated commands. */
    commands(m, x, theta, vc[0], ur, cmd, dx);
    dx[S_RUDDER] = (cmd[0] - x[S_RUDDER]) / P[VR_T_FIN];
    dx[S_STERN] = (cmd[1] - x[S_STERN]) / P[VR_T_FIN];
    dx[S_RPM] = (cmd[2] - x[S_RPM]) / P[VR_T_PROP];
    dr = clamp(x[S_RUDDER], -fin_max, fin_max);
    ds = clamp(x[S_STERN], -fin_max, fin_max);
    n = clamp(x[S_RPM], 0.0, P[VR_RPM_MAX]);

    /* Control forces: propeller, and fin lift (sway/heave) and drag (surge) at the tail. */
    propeller(m, n, WAKE_FACTOR * U_r, &X_prop, &K_prop);
    U_rh2 = ur * ur + vr * vr;
    U_rv2 = ur * ur + wr * wr;
    Y_r = -k->rudder_gain * U_rh2 * dr;
    Z_s = -k->stern_gain * U_rv2 * ds;
    tau[0] = (1.0 - P[VR_THRUST_DEDUCTION]) * X_prop - k->rudder_gain * U_rh2 * dr * dr -
             k->stern_gain * U_rv2 * ds * ds;
    tau[1] = Y_r;
    tau[2] = Z_s;
    tau[3] = PROP_ROLL_SCALE * K_prop;
    tau[4] = -k->x_fin * Z_s;
    tau[5] = k->x_fin * Y_r;

    /* Hull lift and drag in the vertical plane.  The angle of attack is that of the flow meeting the
     * hull, in (-pi/2, pi/2]; for flow from astern the force directions flip with the flow.  The dynamic
     * pressure uses the speed in that plane (Fossen: the total speed, the same in straight runs), so a
     * beam current, which the cross-flow drag below already resists, adds no axial force whose sign
     * would flip with a vanishing surge speed. */
    if (U_rv2 > 0.0) {
        /* (cu, cw) = unit vector of the relative flow in the x-z plane = sgn(u_r) (cos alpha, sin alpha) */
        const double inv = 1.0 / sqrt(U_rv2);
        cu = ur * inv;
        cw = wr * inv;
        alpha = ur != 0.0 ? atan(wr / ur) : (wr > 0.0 ? 0.5 * PI : -0.5 * PI);
    } else {
        cu = 1.0;
        cw = 0.0;
        alpha = 0.0;
    }
    cl = k->hull_cl_alpha * alpha;
    cd = k->hull_cd0 + cl * cl / (PI * OSWALD * k->hull_aspect);
    F_drag = 0.5 * rho * U_rv2 * k->hull_area * cd;
    F_lift = 0.5 * rho * U_rv2 * k->hull_area * cl;
    tau[0] += -F_drag * cu + F_lift * cw;
    tau[2] += -F_drag * cw - F_lift * cu;

    /* Cross-flow drag in sway and yaw (strip theory, Hoerner's 2-D coefficient). */
    Y_cf = N_cf = 0.0;
    for (i = 0; i < N_STRIPS; i++) {
        const double xs = k->strip_x[i], vl = vr + xs * r;
        const double fl = k->crossflow_gain * fabs(vl) * vl;
        Y_cf -= fl;
        N_cf -= xs * fl;
    }
    tau[1] += Y_cf;
    tau[5] += N_cf;

    /* Rigid-body Coriolis/centripetal, linear-velocity-independent form applied to nu_r:
     *   f_lin = m [w x v_r + w x (w x r_g)],  f_ang = m r_g x (w x v_r) + w x (I_b w). */
    {
        const double mz = k->mass * P[VR_Z_G];
        const double wxv[3] = {q * wr - r * vr, r * ur - p * wr, p * vr - q * ur};
        /* w x r_g with r_g = (0, 0, z_g) */
        const double wxrg[3] = {q * P[VR_Z_G], -p * P[VR_Z_G], 0.0};
        const double wxwxrg[3] = {q * wxrg[2] - r * wxrg[1], r * wxrg[0] - p * wxrg[2],
                                  p * wxrg[1] - q * wxrg[0]};
        Iw[0] = k->inertia[0] * p;
        Iw[1] = k->inertia[1] * q;
        Iw[2] = k->inertia[2] * r;
        f[0] = k->mass * (wxv[0] + wxwxrg[0]);
        f[1] = k->mass * (wxv[1] + wxwxrg[1]);
        f[2] = k->mass * (wxv[2] + wxwxrg[2]);
        /* r_g x (w x v_r) with r_g = (0, 0, z_g) */
        f[3] = -mz * wxv[1] + (q * Iw[2] - r * Iw[1]);
        f[4] = mz * wxv[0] + (r * Iw[0] - p * Iw[2]);
        f[5] = p * Iw[1] - q * Iw[0];
    }

    /* Added-mass Coriolis/centripetal with the Munk moments and the surge couplings through q and r
     * removed, as in Fossen's model: without quadratic rotational damping they destabilise the hull. */
    for (i = 0; i < 6; i++) Ar[i] = k->added[i];
    f[1] += -Ar[2] * wr * p;
    f[2] += Ar[1] * vr * p;
    f[3] += (Ar[2] - Ar[1]) * vr * wr + (Ar[5] - Ar[4]) * q * r;
    f[4] += (Ar[3] - Ar[5]) * p * r;
    f[5] += (Ar[4] - Ar[3]) * p * q;

    /* Linear damping; in surge and sway it fades with speed where quadratic drag and lift dominate. */
    fade = exp(-LINEAR_DAMPING_FADE * U_r);
    f[0] += k->damping[0] * fade * ur;
    f[1] += k->damping[1] * fade * vr;
    f[2] += k->damping[2] * wr;
    f[3] += k->damping[3] * p;
    f[4] += k->damping[4] * q;
    f[5] += k->damping[5] * r;

    /* Restoring moments of the neutrally buoyant hull: g = [0; W r_g x (R^T e_z)] with sign as in
     * Fossen's g(eta), i.e. g_K = W z_g cos(theta) sin(phi), g_M = W z_g sin(theta). */
    f[3] += k->weight * P[VR_Z_G] * R[2][1];
    f[4] -= k->weight * P[VR_Z_G] * R[2][0];

    /* nu_dot = nu_c_dot + M^-1 (tau - C nu_r - D nu_r - g); for a current constant in NED,
     * d/dt (R^T v_c) = v_c_body x w. */
    for (i = 0; i < 6; i++) {
        double acc = 0.0;
        for (j = 0; j < 6; j++) acc += k->Minv[i][j] * (tau[j] - f[j]);
        dx[S_U + i] = acc;
    }
    dx[S_U] += vc[1] * r - vc[2] * q;
    dx[S_V] += vc[2] * p - vc[0] * r;
    dx[S_W] += vc[0] * q - vc[1] * p;

    /* Kinematics: position over ground, quaternion q' = 0.5 q (x) (0, w). */
    for (i = 0; i < 3; i++) dx[S_N + i] = R[i][0] * u + R[i][1] * v + R[i][2] * w;
    dx[S_QW] = 0.5 * (-quat[1] * p - quat[2] * q - quat[3] * r);
    dx[S_QX] = 0.5 * (quat[0] * p - quat[3] * q + quat[2] * r);
    dx[S_QY] = 0.5 * (quat[3] * p + quat[0] * q - quat[1] * r);
    dx[S_QZ] = 0.5 * (-quat[2] * p + quat[1] * q + quat[0] * r);
}

void model_after_step(ModelData *m)
{
    double *x = m->x;
    const double norm = sqrt(sq(x[S_QW]) + sq(x[S_QX]) + sq(x[S_QY]) + sq(x[S_QZ]));
    const double fin_max = m->real[VR_FIN_MAX];
    int i;
    if (norm > 0.0) {
        for (i = 0; i < 4; i++) x[S_QW + i] /= norm;
    }
    /* The lags cannot leave their limits in exact arithmetic; keep rounding from doing it either. */
    x[S_RUDDER] = clamp(x[S_RUDDER], -fin_max, fin_max);
    x[S_STERN] = clamp(x[S_STERN], -fin_max, fin_max);
    x[S_RPM] = clamp(x[S_RPM], 0.0, m->real[VR_RPM_MAX]);
}

void model_update_outputs(ModelData *m)
{
    double *P = m->real;
    const double *x = m->x;
    double R[3][3], psi;
    int i;
    rotation(&x[S_QW], R);
    P[VR_X] = x[S_N];
    P[VR_Y] = x[S_E];
    P[VR_Z] = x[S_D];
    P[VR_PHI] = atan2(R[2][1], R[2][2]);
    P[VR_THETA] = -asin(clamp(R[2][0], -1.0, 1.0));
    psi = atan2(R[1][0], R[0][0]);
    P[VR_PSI] = psi <= -PI ? psi + 2.0 * PI : psi; /* (-pi, pi] */
    for (i = 0; i < 6; i++) P[VR_U + i] = x[S_U + i];
    P[VR_RUDDER] = x[S_RUDDER];
    P[VR_STERN] = x[S_STERN];
    P[VR_RPM] = x[S_RPM];
}
