/*
 * The closed-loop RK4 kernel of slung, compiled when the package is installed.
 *
 * A line-by-line port of slungcli/model.py (plant, eq. 6-8 as corrected by ERRATA),
 * slungcli/control.py (reactive force (9)/(12), saturation (14), torque (13), thrust (15)) and
 * slungcli/sim/rk4.py (rk4_step, rk4_run). The Python functions are the reference: they run as
 * the fallback where this library is absent, and tests check that both give the same numbers.
 * Keep every expression in the same order as the Python source: compiled without fast-math and
 * with -ffp-contract=off, the two then agree bit for bit.
 *
 * Loaded with ctypes (slungcli/kernel.py); PyInit__ckernel exists only so that setuptools can
 * build and install it as an extension module.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>

#include "../slung_api.h"
#include "_crotors.h"
#include "_cwind.h"

#define N_STATE 19
#define N_CONTROL 10

/* parameter vector layout: model.py */
enum { P_MQ, P_ML, P_L, P_G, P_JX, P_JY, P_JZ, P_KP = 7, P_KD = 10, P_KW = 13, P_ALPHA, P_KF,
       P_DELTA, P_KRATE, P_RDOT_DAMPING };
/* rk4.py */
enum { MODE_TABLE = 0, MODE_WAYPOINTS = 1 };
enum { EV_WAYPOINT = 1, EV_SLACK_START, EV_SLACK_END, EV_INVERT_START, EV_INVERT_END,
       EV_ABOVE_START, EV_ABOVE_END };
enum { ST_RUNNING = 0, ST_NON_FINITE, ST_LOAD_ABOVE, ST_TOO_FAST };
enum { C_WAYPOINT, C_SLACK, C_INVERTED, C_LOGGED, C_EVENTS, C_STATUS, C_STEP, C_ABOVE };
enum { T_ARRIVAL, T_SPEED, T_STOP_ABOVE };
#define MAX_SPEED_MPS 100.0
/* model.py TINY_STATE (why this value: there): state components below it are set to zero */
#define TINY_STATE 1e-50
/* math.degrees' factor (180 / pi, rounded once), so that Python and C convert alike */
#define RAD_TO_DEG (180.0 / 3.14159265358979323846)
/* columns of log_extremes (rk4.py X_*) */
enum { X_TENSION_MIN, X_TENSION_MAX, X_THRUST_MIN, X_THRUST_MAX, X_TORQUE_MAX, X_TILT_MAX,
       X_SWING_MAX, X_LOAD_SPEED_MAX, X_QUAD_SPEED_MAX, N_EXTREMES };
enum { EV_SNAP = 8, EV_SNAP_ENERGY = 9 };
enum { ST_CRASHED_LOAD = 4, ST_CRASHED_QUAD = 5 };
/* sim/flight.py: the flight parameter vector fp, the extended state, the work vector, the flight
 * log columns (keep in step) */
enum { FP_ON, FP_ROTORS, FP_DRAG, FP_HYBRID, FP_WIND, FP_TURBULENCE, FP_SENSORS, FP_GROUND,
       FP_PLUS, FP_ARM_M, FP_KT, FP_KM, FP_WMIN, FP_WMAX, FP_TAU_S, FP_CQX, FP_CQY, FP_CQZ,
       FP_LOAD_DRAG, FP_RHO, FP_GROUND_Z, FP_CONTROL_EVERY, FP_DELAY_STEPS, FP_SIG_POS,
       FP_SIG_VEL, FP_SIG_DIR, FP_SIG_ATT, FP_SIG_RATE, FP_ROTOR_KD = 31, FP_ROTOR_KZ = 32 };
/* issue 19 (the winch, the ground contact, the delivery): after the wind's direction, 33, 34 */
enum { FP_WINCH = 35, FP_WINCH_MIN, FP_WINCH_MAX, FP_WINCH_RATE, FP_WINCH_ACCEL, FP_WINCH_TAU,
       FP_CONTACT, FP_FRICTION, FP_RESTITUTION, FP_DELIVERY, FP_LOWER_M, FP_SETTLE_COS,
       FP_RELEASE, FP_REST_STEPS, FP_CLIMB_M, FP_FINAL_STEP, FP_CLIMB_STEPS, FP_RELEASED_STEPS,
       FP_STEP_S };
#define N_FLIGHT_STATE 32
#define N_SENSOR_NOISE 18
#define N_MEASURED 22
enum { L_TAUT, L_DISTANCE, L_SLACK_S, L_SLACK_STARTS, L_SNAP_IMPULSE_MAX, L_ENERGY_LOST,
       L_SPEED_CMD, L_SPEED = 10, L_SATURATED = 14, L_SATURATED_S, L_SPEED_MAX, L_THRUST,
       L_TORQUE, L_WIND_QUAD = 21, L_WIND_LOAD = 24, L_MEAS_POSITION = 27,
       L_MEAS_VELOCITY = 30, L_MEAS_DIRECTION = 33, L_MEAS_ATTITUDE = 36, L_MEAS_RATE = 40,
       L_QUAD_POSITION = 43, L_QUAD_VELOCITY = 46, L_WINCH_LENGTH = 49, L_WINCH_RATE,
       L_WINCH_COMMAND, L_WINCH_SATURATED, L_PHASE, L_CONTACT, N_FLIGHT_LOG };
enum { W_TURB = 0, W_TURB_OUT = 5, W_U = 8, W_SPEED_CMD = 18, W_SATURATED = 22, W_SLACK,
       W_UPDATES, W_MEASURED, W_COUNTDOWN = 47, W_RING, W_SNAP_IMPULSE, W_SNAP_ENERGY,
       W_WINCH_RAW, W_WINCH_SATURATED, W_PHASE, W_PHASE_STEP, W_LENGTH_START, W_LENGTH_TARGET,
       W_HOLD, W_TOUCH_STEP = 60, W_PC, W_STEP = 80, W_GROUND_REPORTED };

static inline void cross(double ax, double ay, double az, double bx, double by, double bz,
                         double *cx, double *cy, double *cz) {
    *cx = ay * bz - az * by;
    *cy = az * bx - ax * bz;
    *cz = ax * by - ay * bx;
}

/* R(q) e3 */
static inline void body_z_axis(const double *x, double *bx, double *by, double *bz) {
    double q0 = x[12], q1 = x[13], q2 = x[14], q3 = x[15];
    *bx = 2.0 * (q1 * q3 + q0 * q2);
    *by = 2.0 * (q2 * q3 - q0 * q1);
    *bz = 1.0 - 2.0 * (q1 * q1 + q2 * q2);
}

/* R(q)^T v */
static inline void to_body(const double *x, double vx, double vy, double vz, double *bx,
                           double *by, double *bz) {
    double q0 = x[12], q1 = x[13], q2 = x[14], q3 = x[15];
    *bx = ((1.0 - 2.0 * (q2 * q2 + q3 * q3)) * vx + 2.0 * (q1 * q2 + q0 * q3) * vy
           + 2.0 * (q1 * q3 - q0 * q2) * vz);
    *by = (2.0 * (q1 * q2 - q0 * q3) * vx + (1.0 - 2.0 * (q1 * q1 + q3 * q3)) * vy
           + 2.0 * (q2 * q3 + q0 * q1) * vz);
    *bz = (2.0 * (q1 * q3 + q0 * q2) * vx + 2.0 * (q2 * q3 - q0 * q1) * vy
           + (1.0 - 2.0 * (q1 * q1 + q2 * q2)) * vz);
}

static inline double cable_rate_squared(const double *x) {
    double rdx, rdy, rdz;
    cross(x[9], x[10], x[11], x[6], x[7], x[8], &rdx, &rdy, &rdz);
    return rdx * rdx + rdy * rdy + rdz * rdz;
}

/* model.taut_derivative: dx[0:12] of the taut cable under F on the quadrotor and, where fl is
 * not NULL, F_l on the load */
static inline void taut_derivative(const double *x, double Fx, double Fy, double Fz,
                                   const double *fl, const double *p, double *dx) {
    double m_q = p[P_MQ], m_l = p[P_ML], l = p[P_L], g = p[P_G];
    double m = m_q + m_l;
    double rx = x[6], ry = x[7], rz = x[8];
    double wx = x[9], wy = x[10], wz = x[11];
    double rdx, rdy, rdz;
    cross(wx, wy, wz, rx, ry, rz, &rdx, &rdy, &rdz); /* (7) */
    double rdot2 = rdx * rdx + rdy * rdy + rdz * rdz;
    /* (6) m (a_l + g e3) = (r . F - m_q l |r_dot|^2) r */
    double s = (rx * Fx + ry * Fy + rz * Fz - m_q * l * rdot2) / m;
    dx[0] = x[3]; dx[1] = x[4]; dx[2] = x[5];
    dx[3] = s * rx; dx[4] = s * ry; dx[5] = s * rz - g;
    dx[6] = rdx; dx[7] = rdy; dx[8] = rdz;
    /* (6) m_q l w_dot = -r x F */
    double cx, cy, cz;
    cross(rx, ry, rz, Fx, Fy, Fz, &cx, &cy, &cz);
    double k = -1.0 / (m_q * l);
    dx[9] = k * cx; dx[10] = k * cy; dx[11] = k * cz;
    if (fl) {
        double c = m_q / m * (rx * fl[0] + ry * fl[1] + rz * fl[2]);
        dx[3] = dx[3] + (fl[0] - c * rx) / m_l;
        dx[4] = dx[4] + (fl[1] - c * ry) / m_l;
        dx[5] = dx[5] + (fl[2] - c * rz) / m_l;
        double ex, ey, ez;
        cross(rx, ry, rz, fl[0], fl[1], fl[2], &ex, &ey, &ez);
        double kl = 1.0 / (m_l * l);
        dx[9] = dx[9] + kl * ex; dx[10] = dx[10] + kl * ey; dx[11] = dx[11] + kl * ez;
    }
}

/* model.attitude_derivative: dx[12:19] */
static inline void attitude_derivative(const double *x, double tau_x, double tau_y,
                                       double tau_z, const double *p, double *dx) {
    /* (8) q_dot = 1/2 q (x) (0, Omega) */
    double q0 = x[12], q1 = x[13], q2 = x[14], q3 = x[15];
    double ox = x[16], oy = x[17], oz = x[18];
    dx[12] = -0.5 * (q1 * ox + q2 * oy + q3 * oz);
    dx[13] = 0.5 * (q0 * ox + q2 * oz - q3 * oy);
    dx[14] = 0.5 * (q0 * oy + q3 * ox - q1 * oz);
    dx[15] = 0.5 * (q0 * oz + q1 * oy - q2 * ox);
    /* (8) Omega_dot = J^-1 (tau - Omega x J Omega) */
    double jx = p[P_JX], jy = p[P_JY], jz = p[P_JZ];
    double gx, gy, gz;
    cross(ox, oy, oz, jx * ox, jy * oy, jz * oz, &gx, &gy, &gz);
    dx[16] = (tau_x - gx) / jx; dx[17] = (tau_y - gy) / jy; dx[18] = (tau_z - gz) / jz;
}

SLUNG_API
void slung_plant_derivative(const double *x, double thrust_n, double tau_x, double tau_y,
                            double tau_z, const double *p, double *dx) {
    double bx, by, bz;
    body_z_axis(x, &bx, &by, &bz);
    /* F = T R(q) e3 */
    taut_derivative(x, thrust_n * bx, thrust_n * by, thrust_n * bz, NULL, p, dx);
    attitude_derivative(x, tau_x, tau_y, tau_z, p, dx);
}

SLUNG_API
double slung_cable_tension_n(const double *x, double thrust_n, const double *p) {
    double m_q = p[P_MQ], m_l = p[P_ML], l = p[P_L];
    double bx, by, bz;
    body_z_axis(x, &bx, &by, &bz);
    double r_dot_F = thrust_n * (x[6] * bx + x[7] * by + x[8] * bz);
    return m_l / (m_q + m_l) * (m_q * l * cable_rate_squared(x) - r_dot_F);
}

static inline void normalise_constraints(double *x) {
    double nr = sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8]);
    x[6] = x[6] / nr; x[7] = x[7] / nr; x[8] = x[8] / nr;
    double wr = x[9] * x[6] + x[10] * x[7] + x[11] * x[8];
    x[9] = x[9] - wr * x[6]; x[10] = x[10] - wr * x[7]; x[11] = x[11] - wr * x[8];
    double nq = sqrt(x[12] * x[12] + x[13] * x[13] + x[14] * x[14] + x[15] * x[15]);
    x[12] = x[12] / nq; x[13] = x[13] / nq; x[14] = x[14] / nq; x[15] = x[15] / nq;
    /* model.py: flush what decays toward zero before it becomes subnormal (slow arithmetic) */
    int j;
    for (j = 0; j < N_STATE; j++)
        if (fabs(x[j]) < TINY_STATE) x[j] = 0.0;
}

/* control.py: reactive force (9), corrected (12), saturation (14), torque (13), thrust (15) */
SLUNG_API
void slung_control(const double *x, const double *ref, const double *p, double *u) {
    double m_q = p[P_MQ], l = p[P_L], g = p[P_G];
    double m = m_q + p[P_ML];
    double rx = x[6], ry = x[7], rz = x[8];
    double wx = x[9], wy = x[10], wz = x[11];
    double rdx, rdy, rdz;
    cross(wx, wy, wz, rx, ry, rz, &rdx, &rdy, &rdz);
    double rdot2 = rdx * rdx + rdy * rdy + rdz * rdz;
    double k_w = p[P_KW];
    double damp_x, damp_y;
    if (p[P_RDOT_DAMPING] != 0.0) {
        damp_x = -k_w * rdx; damp_y = -k_w * rdy;
    } else {
        damp_x = k_w * wy; damp_y = -k_w * wx;
    }
    double ex = x[0] - ref[0], ey = x[1] - ref[1], ez = x[2] - ref[2];
    double evx = x[3] - ref[3], evy = x[4] - ref[4], evz = x[5] - ref[5];
    double swing_comp = l * m_q * rdot2;
    double fx = m * (damp_x + p[P_KP] * ex + p[P_KD] * evx + rx * g + ref[6]) + rx * swing_comp;
    double fy = m * (damp_y + p[P_KP + 1] * ey + p[P_KD + 1] * evy + ry * g + ref[7])
                + ry * swing_comp;
    double fz = m * (p[P_KP + 2] * ez + p[P_KD + 2] * evz + g + ref[8]) + rz * swing_comp;
    /* (14) corrected */
    double norm = sqrt(fx * fx + fy * fy + fz * fz);
    double delta = p[P_DELTA];
    double scale = p[P_ALPHA] * (1.0 - exp(-p[P_KF] * norm)) / sqrt(norm * norm + delta * delta);
    double sx = scale * fx, sy = scale * fy, sz = scale * fz;
    /* (13) corrected: tau = e3 x R^T f_sat - k_Omega Omega */
    double bx, by, bz;
    to_body(x, sx, sy, sz, &bx, &by, &bz);
    double k = p[P_KRATE];
    u[0] = fx; u[1] = fy; u[2] = fz;
    u[3] = sx; u[4] = sy; u[5] = sz;
    u[6] = sqrt(fx * fx + fy * fy + fz * fz); /* (15) */
    u[7] = -by - k * x[16]; u[8] = bx - k * x[17]; u[9] = -k * x[18];
}

static inline double clip_unit(double c) {
    return c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
}

/* model.acos_deg: degrees(acos(clip(c, -1, 1))) of n numbers, with the same libm acos as the
 * Python reference (math.acos) and the same constant */
SLUNG_API
void slung_acos_deg(const double *c, int64_t n, double *out) {
    int64_t i;
    for (i = 0; i < n; i++) out[i] = acos(clip_unit(c[i])) * RAD_TO_DEG;
}

static void rk4_step(double *x, const double *u, const double *p, double dt, double *k1,
                     double *k2, double *k3, double *k4, double *xt) {
    double T = u[6], tx = u[7], ty = u[8], tz = u[9];
    int j;
    slung_plant_derivative(x, T, tx, ty, tz, p, k1);
    for (j = 0; j < N_STATE; j++) xt[j] = x[j] + 0.5 * dt * k1[j];
    slung_plant_derivative(xt, T, tx, ty, tz, p, k2);
    for (j = 0; j < N_STATE; j++) xt[j] = x[j] + 0.5 * dt * k2[j];
    slung_plant_derivative(xt, T, tx, ty, tz, p, k3);
    for (j = 0; j < N_STATE; j++) xt[j] = x[j] + dt * k3[j];
    slung_plant_derivative(xt, T, tx, ty, tz, p, k4);
    for (j = 0; j < N_STATE; j++)
        x[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    normalise_constraints(x);
}

static void add_event(double *events, int64_t max_events, int64_t *carry, int64_t step,
                      int64_t code, double value) {
    int64_t n = carry[C_EVENTS];
    if (n < max_events) {
        events[3 * n] = (double)step;
        events[3 * n + 1] = (double)code;
        events[3 * n + 2] = value;
        carry[C_EVENTS] = n + 1;
    }
}

static int check_state(const double *x, const double *p, int stop_on_load_above) {
    int j;
    for (j = 0; j < N_STATE; j++)
        if (!isfinite(x[j])) return ST_NON_FINITE;
    if (stop_on_load_above && x[8] > 0.0) return ST_LOAD_ABOVE;
    double l = p[2];
    double vlx = x[3], vly = x[4], vlz = x[5];
    if (vlx * vlx + vly * vly + vlz * vlz > MAX_SPEED_MPS * MAX_SPEED_MPS) return ST_TOO_FAST;
    double rdx = x[10] * x[8] - x[11] * x[7];
    double rdy = x[11] * x[6] - x[9] * x[8];
    double rdz = x[9] * x[7] - x[10] * x[6];
    double vqx = vlx - l * rdx, vqy = vly - l * rdy, vqz = vlz - l * rdz;
    if (vqx * vqx + vqy * vqy + vqz * vqz > MAX_SPEED_MPS * MAX_SPEED_MPS) return ST_TOO_FAST;
    return ST_RUNNING;
}

#include "_cflight.h"

/* rk4.rk4_run: steps step_start..step_end-1 (and the final sample at n_steps) */
/* bench/bench_sim.py's floor: n steps of the closed loop's arithmetic alone (control, then the
 * RK4 step with the control held) with none of slung_rk4_run's bookkeeping (reference rows,
 * events, extremes, logging, divergence checks); not used by slung itself */
SLUNG_API
void slung_bare_steps(double *x, const double *ref, const double *p, double dt, int64_t n) {
    double u[N_CONTROL], k1[N_STATE], k2[N_STATE], k3[N_STATE], k4[N_STATE], xt[N_STATE];
    int64_t i;
    for (i = 0; i < n; i++) {
        slung_control(x, ref, p, u);
        rk4_step(x, u, p, dt, k1, k2, k3, k4, xt);
    }
}

/* rk4.rk4_run: steps step_start..step_end-1 (and the final sample at n_steps); fl NULL: the
 * paper's plant */
static void run_loop(double *x, const double *p, double dt, int64_t step_start, int64_t step_end,
                     int64_t n_steps, int64_t log_every, int64_t mode, const double *ref_table,
                     int64_t n_ref, const double *tolerances, int64_t *carry, double *log_x,
                     double *log_u, double *log_ref, int64_t *log_phase, double *log_tension,
                     double *log_extremes, double *events, int64_t max_events,
                     const Flight *fl) {
    double u_plain[N_CONTROL] = {0}, ref[9] = {0};
    double k1[N_FLIGHT_STATE], k2[N_FLIGHT_STATE], k3[N_FLIGHT_STATE], k4[N_FLIGHT_STATE],
        xt[N_FLIGHT_STATE];
    double x0[N_FLIGHT_STATE], trial[N_FLIGHT_STATE]; /* a slack step's start */
    double wind[6] = {0};
    double *u = fl ? fl->work + W_U : u_plain;
    const double *fp = fl ? fl->fp : NULL;
    double *work = fl ? fl->work : NULL;
    int hybrid = fl ? fp[FP_HYBRID] != 0.0 : 0;
    int winch = fl ? fp[FP_WINCH] != 0.0 : 0; /* issue 19: _cwinch.h */
    int64_t noise_row0 = fl ? fl->noise_row0 : 0;
    double l = p[P_L];
    int64_t last = step_end < n_steps + 1 ? step_end : n_steps + 1;
    int64_t i, phase;
    int j;
    for (i = step_start; i < last; i++) {
        if (mode == MODE_WAYPOINTS) {
            int64_t k = carry[C_WAYPOINT];
            int64_t target = k < n_ref - 1 ? k : n_ref - 1;
            for (j = 0; j < 3; j++) {
                ref[j] = ref_table[9 * target + j];
                ref[3 + j] = 0.0;
                ref[6 + j] = 0.0;
            }
            if (k < n_ref) {
                double dx = x[0] - ref[0], dy = x[1] - ref[1], dz = x[2] - ref[2];
                double speed = sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
                if (sqrt(dx * dx + dy * dy + dz * dz) < tolerances[T_ARRIVAL]
                    && speed < tolerances[T_SPEED]) {
                    add_event(events, max_events, carry, i, EV_WAYPOINT, (double)k);
                    carry[C_WAYPOINT] = k + 1;
                    target = k + 1 < n_ref - 1 ? k + 1 : n_ref - 1;
                    for (j = 0; j < 3; j++) ref[j] = ref_table[9 * target + j];
                }
            }
            phase = carry[C_WAYPOINT];
        } else {
            int64_t row = n_ref > 1 ? i : 0;
            for (j = 0; j < 9; j++) ref[j] = ref_table[9 * row + j];
            phase = 0;
        }
        double thrust, tau_x, tau_y, tau_z, tension;
        int64_t slack;
        if (!fl) {
            slung_control(x, ref, p, u);
            thrust = u[6]; tau_x = u[7]; tau_y = u[8]; tau_z = u[9];
            tension = slung_cable_tension_n(x, u[6], p);
            slack = tension <= 0.0 ? 1 : 0;
        } else {
            flight_inputs(i, x, ref, dt, fl, wind, noise_row0);
            flight_wrench(x, u, fp, &thrust, &tau_x, &tau_y, &tau_z);
            if (work[W_SLACK] != 0.0) {
                tension = 0.0;
            } else if (winch) {
                tension = winch_tension(x, thrust, wind, p, fp);
                if (hybrid && tension <= 0.0) work[W_SLACK] = 1.0;
            } else {
                double dq[3], flf[3];
                int has_dq = quad_air_force(x, x[22], x[23], x[24], wind, fp, dq);
                int has_fl = load_force(x, wind, fp, flf);
                tension = taut_tension(x, thrust, has_dq ? dq : NULL, has_fl ? flf : NULL, p);
                if (hybrid && tension <= 0.0) work[W_SLACK] = 1.0;
            }
            slack = hybrid ? (work[W_SLACK] != 0.0 ? 1 : 0) : (tension <= 0.0 ? 1 : 0);
        }
        int started = 0;
        if (slack != carry[C_SLACK]) {
            add_event(events, max_events, carry, i, slack ? EV_SLACK_START : EV_SLACK_END,
                      tension);
            carry[C_SLACK] = slack;
            started = (int)slack;
            if (fl && hybrid && slack) tension = 0.0;
        }
        int64_t inverted = 1.0 - 2.0 * (x[13] * x[13] + x[14] * x[14]) < 0.0 ? 1 : 0;
        if (inverted != carry[C_INVERTED]) {
            add_event(events, max_events, carry, i,
                      inverted ? EV_INVERT_START : EV_INVERT_END, 0.0);
            carry[C_INVERTED] = inverted;
        }
        int64_t above = x[8] > 0.0 ? 1 : 0;
        if (above != carry[C_ABOVE]) {
            add_event(events, max_events, carry, i, above ? EV_ABOVE_START : EV_ABOVE_END, 0.0);
            carry[C_ABOVE] = above;
        }
        /* rk4.py: this step's extremes into the row of the sample it belongs to */
        int64_t n_row = carry[C_LOGGED];
        if (n_row * log_every <= n_steps) {
            double *e = log_extremes + N_EXTREMES * n_row;
            /* rk4.py: the extremes of the logged command u (one quantity per field) */
            double cmd_thrust = u[6];
            double torque2 = u[7] * u[7] + u[8] * u[8] + u[9] * u[9];
            double cos_tilt = 1.0 - 2.0 * (x[13] * x[13] + x[14] * x[14]);
            double down = -x[8];
            double load2 = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
            double vqx, vqy, vqz;
            if (!fl) {
                double rdx = x[10] * x[8] - x[11] * x[7];
                double rdy = x[11] * x[6] - x[9] * x[8];
                double rdz = x[9] * x[7] - x[10] * x[6];
                vqx = x[3] - l * rdx; vqy = x[4] - l * rdy; vqz = x[5] - l * rdz;
            } else {
                vqx = x[22]; vqy = x[23]; vqz = x[24];
            }
            double quad2 = vqx * vqx + vqy * vqy + vqz * vqz;
            int first = i == 0 || (i - 1) % log_every == 0;
            if (first) {
                e[X_TENSION_MIN] = tension; e[X_TENSION_MAX] = tension;
                e[X_THRUST_MIN] = cmd_thrust; e[X_THRUST_MAX] = cmd_thrust;
                e[X_TORQUE_MAX] = torque2; e[X_TILT_MAX] = cos_tilt; e[X_SWING_MAX] = down;
                e[X_LOAD_SPEED_MAX] = load2; e[X_QUAD_SPEED_MAX] = quad2;
            } else {
                if (tension < e[X_TENSION_MIN]) e[X_TENSION_MIN] = tension;
                if (tension > e[X_TENSION_MAX]) e[X_TENSION_MAX] = tension;
                if (cmd_thrust < e[X_THRUST_MIN]) e[X_THRUST_MIN] = cmd_thrust;
                if (cmd_thrust > e[X_THRUST_MAX]) e[X_THRUST_MAX] = cmd_thrust;
                if (torque2 > e[X_TORQUE_MAX]) e[X_TORQUE_MAX] = torque2;
                if (cos_tilt < e[X_TILT_MAX]) e[X_TILT_MAX] = cos_tilt;
                if (down < e[X_SWING_MAX]) e[X_SWING_MAX] = down;
                if (load2 > e[X_LOAD_SPEED_MAX]) e[X_LOAD_SPEED_MAX] = load2;
                if (quad2 > e[X_QUAD_SPEED_MAX]) e[X_QUAD_SPEED_MAX] = quad2;
            }
            if (fl)
                flight_window(fl->log_flight + N_FLIGHT_LOG * n_row, first, x, dt, (int)slack,
                              started, work);
        }
        if (i % log_every == 0) {
            int64_t n = carry[C_LOGGED];
            double *e = log_extremes + N_EXTREMES * n;
            e[X_TORQUE_MAX] = sqrt(e[X_TORQUE_MAX]);
            e[X_TILT_MAX] = acos(clip_unit(e[X_TILT_MAX])) * RAD_TO_DEG;
            e[X_SWING_MAX] = acos(clip_unit(e[X_SWING_MAX])) * RAD_TO_DEG;
            e[X_LOAD_SPEED_MAX] = sqrt(e[X_LOAD_SPEED_MAX]);
            e[X_QUAD_SPEED_MAX] = sqrt(e[X_QUAD_SPEED_MAX]);
            for (j = 0; j < N_STATE; j++) log_x[N_STATE * n + j] = x[j];
            for (j = 0; j < N_CONTROL; j++) log_u[N_CONTROL * n + j] = u[j];
            for (j = 0; j < 9; j++) log_ref[9 * n + j] = ref[j];
            log_phase[n] = phase;
            log_tension[n] = tension;
            if (fl) {
                flight_sample(fl->log_flight + N_FLIGHT_LOG * n, x, wind, thrust, tau_x, tau_y,
                              tau_z, work);
                if (winch) winch_sample(fl->log_flight + N_FLIGHT_LOG * n, x, work);
            }
            carry[C_LOGGED] = n + 1;
        }
        carry[C_STEP] = i;
        if (i == n_steps) break;
        int status;
        if (!fl) {
            rk4_step(x, u, p, dt, k1, k2, k3, k4, xt);
            status = check_state(x, p, tolerances[T_STOP_ABOVE] != 0.0);
        } else if (winch) {
            flight_rk4_step(x, u, work + W_SPEED_CMD, wind, (int)work[W_SLACK], p, fp, dt, k1,
                            k2, k3, k4, xt);
            status = winch_after_step(i, x, p, fp, work, events, max_events, carry,
                                      tolerances[T_STOP_ABOVE] != 0.0);
        } else {
            if (work[W_SLACK] != 0.0)
                for (j = 0; j < N_FLIGHT_STATE; j++) x0[j] = x[j];
            flight_rk4_step(x, u, work + W_SPEED_CMD, wind, (int)slack, p, fp, dt, k1, k2, k3,
                            k4, xt);
            status = flight_after_step(i, x, p, fl, events, max_events, carry,
                                       tolerances[T_STOP_ABOVE] != 0.0, x0, u, wind, dt, trial,
                                       k1, k2, k3, k4, xt);
        }
        if (status != ST_RUNNING) {
            carry[C_STATUS] = status;
            carry[C_STEP] = i + 1;
            break;
        }
    }
}

SLUNG_API
void slung_rk4_run(double *x, const double *p, double dt, int64_t step_start, int64_t step_end,
                   int64_t n_steps, int64_t log_every, int64_t mode, const double *ref_table,
                   int64_t n_ref, const double *tolerances, int64_t *carry, double *log_x,
                   double *log_u, double *log_ref, int64_t *log_phase, double *log_tension,
                   double *log_extremes, double *events, int64_t max_events) {
    run_loop(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table, n_ref,
             tolerances, carry, log_x, log_u, log_ref, log_phase, log_tension, log_extremes,
             events, max_events, NULL);
}

/* the same loop with the real flight's inputs (sim/flight.py's layouts; x has 29 numbers) */
SLUNG_API
void slung_flight_run(double *x, const double *p, double dt, int64_t step_start,
                      int64_t step_end, int64_t n_steps, int64_t log_every, int64_t mode,
                      const double *ref_table, int64_t n_ref, const double *tolerances,
                      int64_t *carry, double *log_x, double *log_u, double *log_ref,
                      int64_t *log_phase, double *log_tension, double *log_extremes,
                      double *events, int64_t max_events, const double *fp, const double *pc,
                      const double *wind, int64_t n_wind, const double *turbulence,
                      int64_t n_turbulence, const double *sensor_noise, int64_t n_noise,
                      int64_t noise_row0, double *work, double *ring, int64_t n_ring,
                      double *log_flight) {
    Flight fl = {fp, pc, wind, turbulence, sensor_noise, n_wind, n_ring, noise_row0, work, ring,
                 log_flight};
    (void)n_turbulence;
    (void)n_noise;
    run_loop(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table, n_ref,
             tolerances, carry, log_x, log_u, log_ref, log_phase, log_tension, log_extremes,
             events, max_events, &fl);
}

/* Only so that setuptools builds and installs this as an importable extension module. */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_ckernel",
                                    "slung's compiled kernel (loaded with ctypes)", -1, NULL};
PyMODINIT_FUNC PyInit__ckernel(void) { return PyModule_Create(&module); }
