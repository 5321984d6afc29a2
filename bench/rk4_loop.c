/*
 * The closed-loop RK4 loop of slung, written in C: the yardstick for the compiled kernel.
 *
 * A faithful port of slungcli.simulate.rk4_run in its reference-table mode (MODE_TABLE, a path or
 * a hover): slungcli.model.plant_derivative, slungcli.control.control, cable_tension_n,
 * normalise_constraints, _check_state, and the same RK4 step with the control held over the step.
 * Every expression keeps the operand order of the Python source, so that without -ffast-math and
 * without FMA contraction the numbers match the numba kernel bit for bit. The same per-step work
 * is done: the reference row is read, the slack / inverted / load-above flags are tracked as
 * events, every log_every-th step is logged (state, control, reference, tension), and the state
 * is checked for divergence after each step.
 *
 * Built by bench/bench_sim.py:  cc -O2 -ffp-contract=off -shared -fPIC rk4_loop.c -lm
 */
#include <math.h>
#include <stdint.h>

#define N_STATE 19
#define N_CONTROL 10

/* parameter vector layout (slungcli.model) */
enum { P_MQ, P_ML, P_L, P_G, P_JX, P_JY, P_JZ };
#define P_KP 7
#define P_KD 10
enum { P_KW = 13, P_ALPHA, P_KF, P_DELTA, P_KRATE, P_RDOT_DAMPING };

/* carry slots, event and status codes (slungcli.simulate) */
enum { C_WAYPOINT, C_SLACK, C_INVERTED, C_LOGGED, C_EVENTS, C_STATUS, C_STEP, C_ABOVE };
enum { EV_WAYPOINT = 1, EV_SLACK_START, EV_SLACK_END, EV_INVERT_START, EV_INVERT_END,
       EV_ABOVE_START, EV_ABOVE_END };
enum { ST_RUNNING, ST_NON_FINITE, ST_LOAD_ABOVE, ST_TOO_FAST };
#define MAX_SPEED_MPS 100.0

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

/* model.plant_derivative: dx/dt under thrust T along body z and body torque tau */
static inline void plant_derivative(const double *x, double thrust_n, double tau_x,
                                    double tau_y, double tau_z, const double *p, double *dx) {
    double m_q = p[P_MQ], m_l = p[P_ML], l = p[P_L], g = p[P_G];
    double m = m_q + m_l;
    double rx = x[6], ry = x[7], rz = x[8];
    double wx = x[9], wy = x[10], wz = x[11];
    double bx, by, bz;
    body_z_axis(x, &bx, &by, &bz);
    double Fx = thrust_n * bx, Fy = thrust_n * by, Fz = thrust_n * bz;
    double rdx, rdy, rdz;
    cross(wx, wy, wz, rx, ry, rz, &rdx, &rdy, &rdz);
    double rdot2 = rdx * rdx + rdy * rdy + rdz * rdz;
    double s = (rx * Fx + ry * Fy + rz * Fz - m_q * l * rdot2) / m;
    dx[0] = x[3];
    dx[1] = x[4];
    dx[2] = x[5];
    dx[3] = s * rx;
    dx[4] = s * ry;
    dx[5] = s * rz - g;
    dx[6] = rdx;
    dx[7] = rdy;
    dx[8] = rdz;
    double cx, cy, cz;
    cross(rx, ry, rz, Fx, Fy, Fz, &cx, &cy, &cz);
    double k = -1.0 / (m_q * l);
    dx[9] = k * cx;
    dx[10] = k * cy;
    dx[11] = k * cz;
    double q0 = x[12], q1 = x[13], q2 = x[14], q3 = x[15];
    double ox = x[16], oy = x[17], oz = x[18];
    dx[12] = -0.5 * (q1 * ox + q2 * oy + q3 * oz);
    dx[13] = 0.5 * (q0 * ox + q2 * oz - q3 * oy);
    dx[14] = 0.5 * (q0 * oy + q3 * ox - q1 * oz);
    dx[15] = 0.5 * (q0 * oz + q1 * oy - q2 * ox);
    double jx = p[P_JX], jy = p[P_JY], jz = p[P_JZ];
    double gx, gy, gz;
    cross(ox, oy, oz, jx * ox, jy * oy, jz * oz, &gx, &gy, &gz);
    dx[16] = (tau_x - gx) / jx;
    dx[17] = (tau_y - gy) / jy;
    dx[18] = (tau_z - gz) / jz;
}

static inline double cable_tension_n(const double *x, double thrust_n, const double *p) {
    double m_q = p[P_MQ], m_l = p[P_ML], l = p[P_L];
    double bx, by, bz;
    body_z_axis(x, &bx, &by, &bz);
    double r_dot_F = thrust_n * (x[6] * bx + x[7] * by + x[8] * bz);
    return m_l / (m_q + m_l) * (m_q * l * cable_rate_squared(x) - r_dot_F);
}

static inline void normalise_constraints(double *x) {
    double nr = sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8]);
    x[6] = x[6] / nr;
    x[7] = x[7] / nr;
    x[8] = x[8] / nr;
    double wr = x[9] * x[6] + x[10] * x[7] + x[11] * x[8];
    x[9] = x[9] - wr * x[6];
    x[10] = x[10] - wr * x[7];
    x[11] = x[11] - wr * x[8];
    double nq = sqrt(x[12] * x[12] + x[13] * x[13] + x[14] * x[14] + x[15] * x[15]);
    x[12] = x[12] / nq;
    x[13] = x[13] / nq;
    x[14] = x[14] / nq;
    x[15] = x[15] / nq;
}

/* control.control: u = [f^n (3), f_sat (3), T, tau^b (3)] */
static inline void control(const double *x, const double *ref, const double *p, double *u) {
    /* reactive_force, (9) and corrected (12) */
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
        damp_x = -k_w * rdx;
        damp_y = -k_w * rdy;
    } else {
        damp_x = k_w * wy;
        damp_y = -k_w * wx;
    }
    double ex = x[0] - ref[0], ey = x[1] - ref[1], ez = x[2] - ref[2];
    double evx = x[3] - ref[3], evy = x[4] - ref[4], evz = x[5] - ref[5];
    double swing_comp = l * m_q * rdot2;
    double fx = m * (damp_x + p[P_KP] * ex + p[P_KD] * evx + rx * g + ref[6]) + rx * swing_comp;
    double fy = m * (damp_y + p[P_KP + 1] * ey + p[P_KD + 1] * evy + ry * g + ref[7])
                + ry * swing_comp;
    double fz = m * (p[P_KP + 2] * ez + p[P_KD + 2] * evz + g + ref[8]) + rz * swing_comp;
    /* saturate, (14) corrected */
    double norm = sqrt(fx * fx + fy * fy + fz * fz);
    double delta = p[P_DELTA];
    double scale = p[P_ALPHA] * (1.0 - exp(-p[P_KF] * norm)) / sqrt(norm * norm + delta * delta);
    double sx = scale * fx, sy = scale * fy, sz = scale * fz;
    /* attitude_torque, (13) corrected */
    double bx, by, bz;
    to_body(x, sx, sy, sz, &bx, &by, &bz);
    (void)bz;
    double k = p[P_KRATE];
    u[0] = fx;
    u[1] = fy;
    u[2] = fz;
    u[3] = sx;
    u[4] = sy;
    u[5] = sz;
    u[6] = sqrt(fx * fx + fy * fy + fz * fz); /* (15) */
    u[7] = -by - k * x[16];
    u[8] = bx - k * x[17];
    u[9] = -k * x[18];
}

static inline void rk4_step(double *x, const double *u, const double *p, double dt) {
    double k1[N_STATE], k2[N_STATE], k3[N_STATE], k4[N_STATE], xt[N_STATE];
    double T = u[6], tx = u[7], ty = u[8], tz = u[9];
    int j;
    plant_derivative(x, T, tx, ty, tz, p, k1);
    for (j = 0; j < N_STATE; j++) xt[j] = x[j] + 0.5 * dt * k1[j];
    plant_derivative(xt, T, tx, ty, tz, p, k2);
    for (j = 0; j < N_STATE; j++) xt[j] = x[j] + 0.5 * dt * k2[j];
    plant_derivative(xt, T, tx, ty, tz, p, k3);
    for (j = 0; j < N_STATE; j++) xt[j] = x[j] + dt * k3[j];
    plant_derivative(xt, T, tx, ty, tz, p, k4);
    for (j = 0; j < N_STATE; j++)
        x[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    normalise_constraints(x);
}

static inline int check_state(const double *x, const double *p, int stop_on_load_above) {
    for (int j = 0; j < N_STATE; j++)
        if (!isfinite(x[j])) return ST_NON_FINITE;
    if (stop_on_load_above && x[8] > 0.0) return ST_LOAD_ABOVE;
    double l = p[P_L];
    double vlx = x[3], vly = x[4], vlz = x[5];
    if (vlx * vlx + vly * vly + vlz * vlz > MAX_SPEED_MPS * MAX_SPEED_MPS) return ST_TOO_FAST;
    double rdx = x[10] * x[8] - x[11] * x[7];
    double rdy = x[11] * x[6] - x[9] * x[8];
    double rdz = x[9] * x[7] - x[10] * x[6];
    double vqx = vlx - l * rdx, vqy = vly - l * rdy, vqz = vlz - l * rdz;
    if (vqx * vqx + vqy * vqy + vqz * vqz > MAX_SPEED_MPS * MAX_SPEED_MPS) return ST_TOO_FAST;
    return ST_RUNNING;
}

static inline void event(double *events, int64_t max_events, int64_t *carry, int64_t step,
                         int code, double value) {
    int64_t n = carry[C_EVENTS];
    if (n < max_events) {
        events[3 * n] = (double)step;
        events[3 * n + 1] = (double)code;
        events[3 * n + 2] = value;
        carry[C_EVENTS] = n + 1;
    }
}

/*
 * Steps 0..n_steps-1 of the closed loop, and the sample at n_steps, like
 * rk4_run(x, p, dt, 0, n_steps + 1, n_steps, log_every, MODE_TABLE, ref_table, ...).
 * ref_table: n_ref rows of 9 (one per step, or a single row held); log_x (n_log, 19),
 * log_u (n_log, 10), log_ref (n_log, 9), log_tension (n_log,); events (max_events, 3);
 * carry (8,) as in slungcli.simulate. x is updated in place. Returns the status code.
 */
int rk4_loop(double *x, const double *p, double dt, int64_t n_steps, int64_t log_every,
             const double *ref_table, int64_t n_ref, int stop_on_load_above, int64_t *carry,
             double *log_x, double *log_u, double *log_ref, double *log_tension,
             double *events, int64_t max_events) {
    double u[N_CONTROL] = {0};
    double ref[9];
    int j;
    for (int64_t i = 0; i <= n_steps; i++) {
        const double *row = ref_table + 9 * (n_ref > 1 ? i : 0);
        for (j = 0; j < 9; j++) ref[j] = row[j];
        control(x, ref, p, u);
        double tension = cable_tension_n(x, u[6], p);
        int slack = tension <= 0.0 ? 1 : 0;
        if (slack != carry[C_SLACK]) {
            event(events, max_events, carry, i, slack ? EV_SLACK_START : EV_SLACK_END, tension);
            carry[C_SLACK] = slack;
        }
        int inverted = 1.0 - 2.0 * (x[13] * x[13] + x[14] * x[14]) < 0.0 ? 1 : 0;
        if (inverted != carry[C_INVERTED]) {
            event(events, max_events, carry, i, inverted ? EV_INVERT_START : EV_INVERT_END, 0.0);
            carry[C_INVERTED] = inverted;
        }
        int above = x[8] > 0.0 ? 1 : 0;
        if (above != carry[C_ABOVE]) {
            event(events, max_events, carry, i, above ? EV_ABOVE_START : EV_ABOVE_END, 0.0);
            carry[C_ABOVE] = above;
        }
        if (i % log_every == 0) {
            int64_t n = carry[C_LOGGED];
            for (j = 0; j < N_STATE; j++) log_x[N_STATE * n + j] = x[j];
            for (j = 0; j < N_CONTROL; j++) log_u[N_CONTROL * n + j] = u[j];
            for (j = 0; j < 9; j++) log_ref[9 * n + j] = ref[j];
            log_tension[n] = tension;
            carry[C_LOGGED] = n + 1;
        }
        carry[C_STEP] = i;
        if (i == n_steps) break;
        rk4_step(x, u, p, dt);
        int status = check_state(x, p, stop_on_load_above);
        if (status != ST_RUNNING) {
            carry[C_STATUS] = status;
            carry[C_STEP] = i + 1;
            return status;
        }
    }
    return ST_RUNNING;
}
