/*
 * The real flight (issue 10): the C twin of slungcli/sim/flight_plant.py (rotors, drag, the
 * taut cable with a load force, free flight while slack, the snap, the sensors) and of
 * slungcli/sim/rk4.py's _flight_* functions (the wind, the delay ring and the controller's
 * updates, the per-sample flight log, the checks after a step), with its RK4 step.
 *
 * Not a stand-alone header: _ckernel.c includes it after the plant, the controller and the
 * layouts it uses (cross, body_z_axis, to_body, taut_derivative, attitude_derivative,
 * normalise_constraints, slung_control, the FP_ / W_ / L_ enums), and after _crotors.h and
 * _cwind.h. Keep every expression in the order of the Python, as in _ckernel.c.
 */
#ifndef SLUNG_CFLIGHT_H
#define SLUNG_CFLIGHT_H

/* ---- the real flight (sim/flight_plant.py, sim/rk4.py's _flight_* functions) ---- */

typedef struct {
    const double *fp, *pc, *wind, *turbulence, *sensor_noise;
    int64_t n_wind, n_ring, noise_row0;
    double *work, *ring, *log_flight;
} Flight;

/* flight_plant.from_body: R(q) b */
static inline void from_body(const double *x, double bx, double by, double bz, double *vx,
                             double *vy, double *vz) {
    double q0 = x[12], q1 = x[13], q2 = x[14], q3 = x[15];
    *vx = ((1.0 - 2.0 * (q2 * q2 + q3 * q3)) * bx + 2.0 * (q1 * q2 - q0 * q3) * by
           + 2.0 * (q1 * q3 + q0 * q2) * bz);
    *vy = (2.0 * (q1 * q2 + q0 * q3) * bx + (1.0 - 2.0 * (q1 * q1 + q3 * q3)) * by
           + 2.0 * (q2 * q3 - q0 * q1) * bz);
    *vz = (2.0 * (q1 * q3 - q0 * q2) * bx + 2.0 * (q2 * q3 + q0 * q1) * by
           + (1.0 - 2.0 * (q1 * q1 + q2 * q2)) * bz);
}

/* flight_plant.quad_velocity_of */
static inline void quad_velocity_of(const double *x, int slack, double l, double *vx,
                                    double *vy, double *vz) {
    if (slack) {
        *vx = x[22]; *vy = x[23]; *vz = x[24];
        return;
    }
    double rdx = x[10] * x[8] - x[11] * x[7];
    double rdy = x[11] * x[6] - x[9] * x[8];
    double rdz = x[9] * x[7] - x[10] * x[6];
    *vx = x[3] - l * rdx; *vy = x[4] - l * rdy; *vz = x[5] - l * rdz;
}

/* flight_plant.wrench */
static inline void flight_wrench(const double *x, const double *u, const double *fp,
                                 double *T, double *tx, double *ty, double *tz) {
    if (fp[FP_ROTORS] != 0.0) {
        rotor_wrench(x + 25, fp, T, tx, ty, tz);
        return;
    }
    *T = u[6]; *tx = u[7]; *ty = u[8]; *tz = u[9];
}

/* flight_plant.quad_drag: 1 and d (inertial) when there is quadrotor drag, else 0 */
static inline int quad_drag(const double *x, double vqx, double vqy, double vqz,
                            const double *wind, const double *fp, double *d) {
    if (fp[FP_DRAG] == 0.0 || (fp[FP_CQX] == 0.0 && fp[FP_CQY] == 0.0 && fp[FP_CQZ] == 0.0))
        return 0;
    double ax = vqx - wind[0], ay = vqy - wind[1], az = vqz - wind[2];
    double speed = sqrt(ax * ax + ay * ay + az * az);
    double abx, aby, abz;
    to_body(x, ax, ay, az, &abx, &aby, &abz);
    from_body(x, -speed * fp[FP_CQX] * abx, -speed * fp[FP_CQY] * aby,
              -speed * fp[FP_CQZ] * abz, &d[0], &d[1], &d[2]);
    return 1;
}

/* flight_plant._rotor_position: rotor i's hub in body x, y */
static inline void rotor_position(int i, double d, const double *fp, double *rx, double *ry) {
    if (fp[FP_PLUS] != 0.0) {
        switch (i) {
        case 0: *rx = d; *ry = 0.0; return;
        case 1: *rx = 0.0; *ry = d; return;
        case 2: *rx = -d; *ry = 0.0; return;
        default: *rx = 0.0; *ry = -d; return;
        }
    }
    double s = d * ROTOR_SIN_45;
    switch (i) {
    case 0: *rx = s; *ry = s; return;
    case 1: *rx = -s; *ry = s; return;
    case 2: *rx = -s; *ry = -s; return;
    default: *rx = s; *ry = -s; return;
    }
}

/* flight_plant.rotor_drag: 1 and out = (force inertial 3, moment body 3), else 0 */
static inline int rotor_drag(const double *x, double vqx, double vqy, double vqz,
                             const double *wind, const double *fp, double *out) {
    double kd = fp[FP_ROTOR_KD], kz = fp[FP_ROTOR_KZ];
    if (fp[FP_ROTORS] == 0.0 || (kd == 0.0 && kz == 0.0)) return 0;
    double ax, ay, az;
    to_body(x, vqx - wind[0], vqy - wind[1], vqz - wind[2], &ax, &ay, &az);
    double ox = x[16], oy = x[17], oz = x[18];
    double d = fp[FP_ARM_M];
    double hx = 0.0, hy = 0.0, hz = 0.0, mx = 0.0, my = 0.0, mz = 0.0;
    int i;
    for (i = 0; i < 4; i++) {
        double rx, ry;
        rotor_position(i, d, fp, &rx, &ry);
        double vx = ax - oz * ry, vy = ay + oz * rx, vz = az + (ox * ry - oy * rx);
        double w = x[25 + i];
        double fx = -w * kd * vx, fy = -w * kd * vy, fz = -w * kz * vz;
        hx = hx + fx; hy = hy + fy; hz = hz + fz;
        mx = mx + ry * fz; my = my - rx * fz; mz = mz + (rx * fy - ry * fx);
    }
    from_body(x, hx, hy, hz, &out[0], &out[1], &out[2]);
    out[3] = mx; out[4] = my; out[5] = mz;
    return 1;
}

/* flight_plant.quad_air_force: 1 and d (inertial) when the air pushes the quadrotor, else 0 */
static inline int quad_air_force(const double *x, double vqx, double vqy, double vqz,
                                 const double *wind, const double *fp, double *d) {
    double dq[3], rd[6];
    int has_dq = quad_drag(x, vqx, vqy, vqz, wind, fp, dq);
    if (!rotor_drag(x, vqx, vqy, vqz, wind, fp, rd)) {
        if (has_dq) { d[0] = dq[0]; d[1] = dq[1]; d[2] = dq[2]; }
        return has_dq;
    }
    if (!has_dq) {
        d[0] = rd[0]; d[1] = rd[1]; d[2] = rd[2];
    } else {
        d[0] = dq[0] + rd[0]; d[1] = dq[1] + rd[1]; d[2] = dq[2] + rd[2];
    }
    return 1;
}

/* flight_plant.load_force: 1 and fl when there is load drag, else 0 */
static inline int load_force(const double *x, const double *wind, const double *fp,
                             double *fl) {
    double k = fp[FP_LOAD_DRAG];
    if (fp[FP_DRAG] == 0.0 || k == 0.0) return 0;
    double ax = x[3] - wind[3], ay = x[4] - wind[4], az = x[5] - wind[5];
    double speed = sqrt(ax * ax + ay * ay + az * az);
    fl[0] = -k * speed * ax; fl[1] = -k * speed * ay; fl[2] = -k * speed * az;
    return 1;
}

/* issue 19: _cwinch.h (included at the end) */
static void winch_flight_derivative(const double *x, const double *u, const double *speed_cmd,
                                    const double *wind, int64_t mode, const double *p,
                                    const double *fp, double *dx);
static void winch_control(double *x, const double *ref, const double *view,
                          const double *noise, const double *fp, double *work, double *u);

/* flight_plant.flight_derivative */
SLUNG_API
void slung_flight_derivative(const double *x, const double *u, const double *speed_cmd,
                             const double *wind, int64_t slack, const double *p,
                             const double *fp, double *dx) {
    if (fp[FP_WINCH] != 0.0) {
        winch_flight_derivative(x, u, speed_cmd, wind, slack, p, fp, dx);
        return;
    }
    double thrust_n, tau_x, tau_y, tau_z;
    flight_wrench(x, u, fp, &thrust_n, &tau_x, &tau_y, &tau_z);
    double l = p[P_L];
    double vqx, vqy, vqz;
    quad_velocity_of(x, (int)slack, l, &vqx, &vqy, &vqz);
    double bx, by, bz;
    body_z_axis(x, &bx, &by, &bz);
    double Fx = thrust_n * bx, Fy = thrust_n * by, Fz = thrust_n * bz;
    double dq[3], fl[3];
    if (quad_drag(x, vqx, vqy, vqz, wind, fp, dq)) {
        Fx = Fx + dq[0]; Fy = Fy + dq[1]; Fz = Fz + dq[2];
    }
    double rd[6];
    if (rotor_drag(x, vqx, vqy, vqz, wind, fp, rd)) {
        Fx = Fx + rd[0]; Fy = Fy + rd[1]; Fz = Fz + rd[2];
        tau_x = tau_x + rd[3]; tau_y = tau_y + rd[4]; tau_z = tau_z + rd[5];
    }
    int has_fl = load_force(x, wind, fp, fl);
    int j;
    if (slack) {
        double m_q = p[P_MQ], m_l = p[P_ML], g = p[P_G];
        dx[0] = x[3]; dx[1] = x[4]; dx[2] = x[5];
        if (!has_fl) {
            dx[3] = 0.0; dx[4] = 0.0; dx[5] = -g;
        } else {
            dx[3] = fl[0] / m_l; dx[4] = fl[1] / m_l; dx[5] = fl[2] / m_l - g;
        }
        for (j = 6; j < 12; j++) dx[j] = 0.0;
        dx[19] = vqx; dx[20] = vqy; dx[21] = vqz;
        dx[22] = Fx / m_q; dx[23] = Fy / m_q; dx[24] = Fz / m_q - g;
    } else {
        taut_derivative(x, Fx, Fy, Fz, has_fl ? fl : NULL, p, dx);
        for (j = 19; j < 25; j++) dx[j] = 0.0;
    }
    attitude_derivative(x, tau_x, tau_y, tau_z, p, dx);
    if (fp[FP_ROTORS] != 0.0) {
        double tau_m = fp[FP_TAU_S];
        for (j = 0; j < 4; j++) dx[25 + j] = (speed_cmd[j] - x[25 + j]) / tau_m;
    } else {
        for (j = 0; j < 4; j++) dx[25 + j] = 0.0;
    }
    dx[29] = 0.0; dx[30] = 0.0; dx[31] = 0.0; /* issue 19's winch slots: fixed here */
}

/* flight_plant.taut_tension_n */
static inline double taut_tension(const double *x, double thrust_n, const double *dq,
                                  const double *fl, const double *p) {
    double m_q = p[P_MQ], m_l = p[P_ML], l = p[P_L];
    double bx, by, bz;
    body_z_axis(x, &bx, &by, &bz);
    double r_dot_F = thrust_n * (x[6] * bx + x[7] * by + x[8] * bz);
    if (dq) r_dot_F = r_dot_F + (x[6] * dq[0] + x[7] * dq[1] + x[8] * dq[2]);
    double rdx, rdy, rdz;
    cross(x[9], x[10], x[11], x[6], x[7], x[8], &rdx, &rdy, &rdz);
    double t = m_l / (m_q + m_l) * (m_q * l * (rdx * rdx + rdy * rdy + rdz * rdz) - r_dot_F);
    if (fl) t = t + m_q / (m_q + m_l) * (x[6] * fl[0] + x[7] * fl[1] + x[8] * fl[2]);
    return t;
}

/* flight_plant.quad_slots_from_taut */
static inline void quad_slots_from_taut(double *x, double l) {
    x[19] = x[0] - l * x[6]; x[20] = x[1] - l * x[7]; x[21] = x[2] - l * x[8];
    double vqx, vqy, vqz;
    quad_velocity_of(x, 0, l, &vqx, &vqy, &vqz);
    x[22] = vqx; x[23] = vqy; x[24] = vqz;
}

/* flight_plant.line_of_slack */
static inline double line_of_slack(double *x) {
    double ex = x[0] - x[19], ey = x[1] - x[20], ez = x[2] - x[21];
    double d = sqrt(ex * ex + ey * ey + ez * ez);
    if (d > 0.0) {
        x[6] = ex / d; x[7] = ey / d; x[8] = ez / d;
        double vx = x[3] - x[22], vy = x[4] - x[23], vz = x[5] - x[24];
        double wx, wy, wz;
        cross(x[6], x[7], x[8], vx, vy, vz, &wx, &wy, &wz);
        x[9] = wx / d; x[10] = wy / d; x[11] = wz / d;
    }
    return d;
}

/* flight_plant.snap_taut */
static inline void snap_taut(double *x, const double *p, double *impulse, double *energy) {
    double m_q = p[P_MQ], m_l = p[P_ML], l = p[P_L];
    double m = m_q + m_l;
    double ex = x[19] - x[0], ey = x[20] - x[1], ez = x[21] - x[2];
    double d = sqrt(ex * ex + ey * ey + ez * ez);
    double nx = ex / d, ny = ey / d, nz = ez / d;
    double vlx = x[3], vly = x[4], vlz = x[5];
    double vqx = x[22], vqy = x[23], vqz = x[24];
    double nvl = nx * vlx + ny * vly + nz * vlz;
    double nvq = nx * vqx + ny * vqy + nz * vqz;
    double nbar = (m_l * nvl + m_q * nvq) / m;
    double dl = nbar - nvl, dq = nbar - nvq;
    x[3] = vlx + dl * nx; x[4] = vly + dl * ny; x[5] = vlz + dl * nz;
    x[22] = vqx + dq * nx; x[23] = vqy + dq * ny; x[24] = vqz + dq * nz;
    *impulse = m_l * fabs(dl);
    double rel = nvq - nvl;
    *energy = 0.5 * m_l * m_q / m * (rel * rel);
    double rx = -nx, ry = -ny, rz = -nz;
    x[6] = rx; x[7] = ry; x[8] = rz;
    double wx, wy, wz;
    cross(rx, ry, rz, x[3] - x[22], x[4] - x[23], x[5] - x[24], &wx, &wy, &wz);
    x[9] = wx / l; x[10] = wy / l; x[11] = wz / l;
    quad_slots_from_taut(x, l);
}

static void flight_rk4_step(double *x, const double *u, const double *speed_cmd,
                            const double *wind, int slack, const double *p, const double *fp,
                            double dt, double *k1, double *k2, double *k3, double *k4,
                            double *xt);

/* flight_plant.SNAP_BISECTIONS */
#define SNAP_BISECTIONS 48

/* flight_plant.snap_within_step (the step: flight_rk4_step with the buffers k) */
static void snap_within_step(const double *x0, double *x, const double *u,
                             const double *speed_cmd, const double *wind, const double *p,
                             const double *fp, double dt, double *trial, double *k1,
                             double *k2, double *k3, double *k4, double *xt, double *impulse,
                             double *energy) {
    double l = p[P_L];
    double lo = 0.0, hi = 1.0;
    int it, j;
    for (it = 0; it < SNAP_BISECTIONS; it++) {
        double mid = 0.5 * (lo + hi);
        for (j = 0; j < N_FLIGHT_STATE; j++) trial[j] = x0[j];
        flight_rk4_step(trial, u, speed_cmd, wind, 1, p, fp, mid * dt, k1, k2, k3, k4, xt);
        double ex = trial[0] - trial[19], ey = trial[1] - trial[20], ez = trial[2] - trial[21];
        if (sqrt(ex * ex + ey * ey + ez * ez) >= l)
            hi = mid;
        else
            lo = mid;
    }
    for (j = 0; j < N_FLIGHT_STATE; j++) x[j] = x0[j];
    flight_rk4_step(x, u, speed_cmd, wind, 1, p, fp, hi * dt, k1, k2, k3, k4, xt);
    normalise_constraints(x);
    line_of_slack(x);
    snap_taut(x, p, impulse, energy);
    double rest = dt - hi * dt;
    if (rest > 0.0) flight_rk4_step(x, u, speed_cmd, wind, 0, p, fp, rest, k1, k2, k3, k4, xt);
}

/* flight_plant.measure */
static inline void measure(const double *view, const double *noise, const double *fp,
                           double l_model, double *out) {
    double sp = fp[FP_SIG_POS], sv = fp[FP_SIG_VEL], sd = fp[FP_SIG_DIR], sa = fp[FP_SIG_ATT],
           sr = fp[FP_SIG_RATE];
    int j;
    for (j = 0; j < 3; j++) {
        out[j] = view[j] + sp * noise[j];
        out[3 + j] = view[3 + j] + sv * noise[3 + j];
        out[19 + j] = view[19 + j] + sv * noise[6 + j];
        out[16 + j] = view[16 + j] + sr * noise[15 + j];
    }
    double rx = view[6] + sd * noise[9], ry = view[7] + sd * noise[10],
           rz = view[8] + sd * noise[11];
    double nr = sqrt(rx * rx + ry * ry + rz * rz);
    rx = rx / nr; ry = ry / nr; rz = rz / nr;
    out[6] = rx; out[7] = ry; out[8] = rz;
    double wx, wy, wz;
    cross(rx, ry, rz, out[3] - out[19], out[4] - out[20], out[5] - out[21], &wx, &wy, &wz);
    out[9] = wx / l_model; out[10] = wy / l_model; out[11] = wz / l_model;
    double q0 = view[12], q1 = view[13], q2 = view[14], q3 = view[15];
    double ax = 0.5 * sa * noise[12], ay = 0.5 * sa * noise[13], az = 0.5 * sa * noise[14];
    double p0 = q0 - (q1 * ax + q2 * ay + q3 * az);
    double p1 = q1 + (q0 * ax + q2 * az - q3 * ay);
    double p2 = q2 + (q0 * ay + q3 * ax - q1 * az);
    double p3 = q3 + (q0 * az + q1 * ay - q2 * ax);
    double nq = sqrt(p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3);
    out[12] = p0 / nq; out[13] = p1 / nq; out[14] = p2 / nq; out[15] = p3 / nq;
}

/* rk4._flight_inputs */
static void flight_inputs(int64_t i, double *x, const double *ref, double dt,
                          const Flight *fl, double *wind, int64_t noise_row0) {
    const double *fp = fl->fp;
    double *work = fl->work;
    int64_t row = fl->n_wind > 1 ? i : 0;
    double wx = fl->wind[3 * row], wy = fl->wind[3 * row + 1], wz = fl->wind[3 * row + 2];
    int update = work[W_COUNTDOWN] == 0.0;
    if (fp[FP_TURBULENCE] != 0.0) {
        if (update) {
            double h = fp[FP_GROUND] != 0.0 ? x[21] - fp[FP_GROUND_Z] : x[21];
            double ax = x[22] - wx, ay = x[23] - wy, az = x[24] - wz;
            double airspeed = sqrt(ax * ax + ay * ay + az * az);
            int64_t k = (int64_t)work[W_UPDATES] - noise_row0;
            turbulence_step(work, fl->turbulence[3 * k], fl->turbulence[3 * k + 1],
                            fl->turbulence[3 * k + 2], h, airspeed, fp,
                            dt * fp[FP_CONTROL_EVERY]);
        }
        wx = wx + work[W_TURB_OUT]; wy = wy + work[W_TURB_OUT + 1];
        wz = wz + work[W_TURB_OUT + 2];
    }
    wind[0] = wx; wind[1] = wy; wind[2] = wz; wind[3] = wx; wind[4] = wy; wind[5] = wz;
    int sensors = fp[FP_SENSORS] != 0.0;
    int j;
    if (sensors) {
        int64_t pos = (int64_t)work[W_RING];
        double *r = fl->ring + N_MEASURED * pos;
        for (j = 0; j < N_STATE; j++) r[j] = x[j];
        r[19] = x[22]; r[20] = x[23]; r[21] = x[24];
        pos = pos + 1 < fl->n_ring ? pos + 1 : 0;
        work[W_RING] = (double)pos;
    }
    if (update) {
        double *u = work + W_U;
        int winch = fp[FP_WINCH] != 0.0;
        if (sensors) {
            double *measured = work + W_MEASURED;
            int64_t k = (int64_t)work[W_UPDATES] - noise_row0;
            const double *noise = fl->sensor_noise + N_SENSOR_NOISE * k;
            measure(fl->ring + N_MEASURED * (int64_t)work[W_RING], noise, fp,
                    winch ? x[29] : fl->pc[P_L], measured);
            if (winch)
                winch_control(x, ref, measured, noise, fp, work, u);
            else
                slung_control(measured, ref, fl->pc, u);
        } else if (winch) {
            winch_control(x, ref, x, NULL, fp, work, u);
        } else {
            slung_control(x, ref, fl->pc, u);
        }
        if (fp[FP_ROTORS] != 0.0)
            work[W_SATURATED] = (double)slung_allocate(u[6], u[7], u[8], u[9], fp,
                                                       work + W_SPEED_CMD);
        work[W_UPDATES] = work[W_UPDATES] + 1.0;
        work[W_COUNTDOWN] = fp[FP_CONTROL_EVERY] - 1.0;
    } else {
        work[W_COUNTDOWN] = work[W_COUNTDOWN] - 1.0;
    }
}

/* rk4._flight_window */
static inline void flight_window(double *row, int first, const double *x, double dt, int slack,
                                 int started, double *work) {
    double speed_max = x[25];
    if (x[26] > speed_max) speed_max = x[26];
    if (x[27] > speed_max) speed_max = x[27];
    if (x[28] > speed_max) speed_max = x[28];
    double saturated_s = work[W_SATURATED] != 0.0 ? dt : 0.0;
    if (first) {
        row[L_SLACK_S] = slack ? dt : 0.0;
        row[L_SLACK_STARTS] = (double)started;
        row[L_SNAP_IMPULSE_MAX] = work[W_SNAP_IMPULSE];
        row[L_ENERGY_LOST] = work[W_SNAP_ENERGY];
        row[L_SATURATED_S] = saturated_s;
        row[L_SPEED_MAX] = speed_max;
    } else {
        if (slack) row[L_SLACK_S] = row[L_SLACK_S] + dt;
        row[L_SLACK_STARTS] = row[L_SLACK_STARTS] + (double)started;
        if (work[W_SNAP_IMPULSE] > row[L_SNAP_IMPULSE_MAX])
            row[L_SNAP_IMPULSE_MAX] = work[W_SNAP_IMPULSE];
        row[L_ENERGY_LOST] = row[L_ENERGY_LOST] + work[W_SNAP_ENERGY];
        row[L_SATURATED_S] = row[L_SATURATED_S] + saturated_s;
        if (speed_max > row[L_SPEED_MAX]) row[L_SPEED_MAX] = speed_max;
    }
    work[W_SNAP_IMPULSE] = 0.0;
    work[W_SNAP_ENERGY] = 0.0;
}

/* rk4._flight_sample */
static inline void flight_sample(double *row, const double *x, const double *wind,
                                 double thrust, double tau_x, double tau_y, double tau_z,
                                 const double *work) {
    int slack = work[W_SLACK] != 0.0;
    row[L_TAUT] = slack ? 0.0 : 1.0;
    double ex = x[0] - x[19], ey = x[1] - x[20], ez = x[2] - x[21];
    row[L_DISTANCE] = sqrt(ex * ex + ey * ey + ez * ez);
    int j;
    for (j = 0; j < 4; j++) {
        row[L_SPEED_CMD + j] = work[W_SPEED_CMD + j];
        row[L_SPEED + j] = x[25 + j];
    }
    row[L_SATURATED] = work[W_SATURATED];
    row[L_THRUST] = thrust;
    row[L_TORQUE] = tau_x; row[L_TORQUE + 1] = tau_y; row[L_TORQUE + 2] = tau_z;
    for (j = 0; j < 3; j++) {
        row[L_WIND_QUAD + j] = wind[j];
        row[L_WIND_LOAD + j] = wind[3 + j];
        row[L_MEAS_POSITION + j] = work[W_MEASURED + j];
        row[L_MEAS_VELOCITY + j] = work[W_MEASURED + 3 + j];
        row[L_MEAS_DIRECTION + j] = work[W_MEASURED + 6 + j];
        row[L_MEAS_RATE + j] = work[W_MEASURED + 16 + j];
        row[L_QUAD_POSITION + j] = x[19 + j];
        row[L_QUAD_VELOCITY + j] = x[22 + j];
    }
    for (j = 0; j < 4; j++) row[L_MEAS_ATTITUDE + j] = work[W_MEASURED + 12 + j];
}

static void add_event(double *events, int64_t max_events, int64_t *carry, int64_t step,
                      int64_t code, double value);

/* rk4._flight_after_step */
static int flight_after_step(int64_t i, double *x, const double *p, const Flight *fl,
                             double *events, int64_t max_events, int64_t *carry,
                             int stop_on_load_above, const double *x0, const double *u,
                             const double *wind, double dt, double *trial, double *k1,
                             double *k2, double *k3, double *k4, double *xt) {
    const double *fp = fl->fp;
    double *work = fl->work;
    double l = p[P_L];
    normalise_constraints(x);
    if (work[W_SLACK] != 0.0) {
        double d = line_of_slack(x);
        double separating = ((x[0] - x[19]) * (x[3] - x[22]) + (x[1] - x[20]) * (x[4] - x[23])
                             + (x[2] - x[21]) * (x[5] - x[24]));
        if (d >= l && separating > 0.0) {
            double impulse, energy;
            snap_within_step(x0, x, u, work + W_SPEED_CMD, wind, p, fp, dt, trial, k1, k2, k3,
                             k4, xt, &impulse, &energy);
            normalise_constraints(x);
            quad_slots_from_taut(x, l);
            work[W_SLACK] = 0.0;
            add_event(events, max_events, carry, i + 1, EV_SNAP, impulse);
            add_event(events, max_events, carry, i + 1, EV_SNAP_ENERGY, energy);
            if (impulse > work[W_SNAP_IMPULSE]) work[W_SNAP_IMPULSE] = impulse;
            work[W_SNAP_ENERGY] = work[W_SNAP_ENERGY] + energy;
        }
    } else {
        quad_slots_from_taut(x, l);
    }
    int j;
    for (j = 0; j < N_FLIGHT_STATE; j++)
        if (!isfinite(x[j])) return ST_NON_FINITE;
    if (fp[FP_GROUND] != 0.0) {
        if (x[2] <= fp[FP_GROUND_Z]) return ST_CRASHED_LOAD;
        if (x[21] <= fp[FP_GROUND_Z]) return ST_CRASHED_QUAD;
    }
    if (stop_on_load_above && work[W_SLACK] == 0.0 && x[8] > 0.0) return ST_LOAD_ABOVE;
    double limit2 = MAX_SPEED_MPS * MAX_SPEED_MPS;
    if (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] > limit2) return ST_TOO_FAST;
    if (x[22] * x[22] + x[23] * x[23] + x[24] * x[24] > limit2) return ST_TOO_FAST;
    return ST_RUNNING;
}

/* rk4.flight_rk4_stepper */
static void flight_rk4_step(double *x, const double *u, const double *speed_cmd,
                            const double *wind, int slack, const double *p, const double *fp,
                            double dt, double *k1, double *k2, double *k3, double *k4,
                            double *xt) {
    int j;
    slung_flight_derivative(x, u, speed_cmd, wind, slack, p, fp, k1);
    for (j = 0; j < N_FLIGHT_STATE; j++) xt[j] = x[j] + 0.5 * dt * k1[j];
    slung_flight_derivative(xt, u, speed_cmd, wind, slack, p, fp, k2);
    for (j = 0; j < N_FLIGHT_STATE; j++) xt[j] = x[j] + 0.5 * dt * k2[j];
    slung_flight_derivative(xt, u, speed_cmd, wind, slack, p, fp, k3);
    for (j = 0; j < N_FLIGHT_STATE; j++) xt[j] = x[j] + dt * k3[j];
    slung_flight_derivative(xt, u, speed_cmd, wind, slack, p, fp, k4);
    for (j = 0; j < N_FLIGHT_STATE; j++)
        x[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
}

#include "_cwinch.h"

#endif
