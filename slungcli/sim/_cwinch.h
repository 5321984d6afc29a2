/*
 * The winch, the load on the ground and the delivery (issue 19): the C twin of
 * slungcli/sim/winch.py (the moving constraint's taut model, the ground contact, the snap with
 * the winch moving) and slungcli/sim/delivery.py (the winch's command and the controller at an
 * update, the checks, the contact and the phases after a step, the log columns).
 *
 * Not a stand-alone header: _cflight.h includes it at its end, after the plant, the controller,
 * the layouts and the flight helpers it uses. Keep every expression in the order of the Python.
 */
#ifndef SLUNG_CWINCH_H
#define SLUNG_CWINCH_H

enum { MODE_TAUT = 0, MODE_SLACK, MODE_GROUND, MODE_RELEASED };
enum { PHASE_TRACKING = 0, PHASE_SETTLING, PHASE_LOWERING, PHASE_RESTING, PHASE_RELEASED,
       PHASE_CLIMBING, PHASE_HOVER };
enum { EV_TOUCHDOWN = 10, EV_TOUCHDOWN_X, EV_TOUCHDOWN_Y, EV_TOUCHDOWN_Z, EV_RELEASE, EV_PHASE,
       EV_LOAD_GROUND };

/* winch.winch_acceleration */
static inline double winch_acceleration(const double *x, const double *fp) {
    double a = (x[31] - x[30]) / fp[FP_WINCH_TAU];
    double amax = fp[FP_WINCH_ACCEL];
    if (a > amax) return amax;
    if (a < -amax) return -amax;
    return a;
}

/* winch.taut_quad_velocity */
static inline void taut_quad_velocity(const double *x, double *vx, double *vy, double *vz) {
    double l = x[29], ld = x[30];
    double rdx = x[10] * x[8] - x[11] * x[7];
    double rdy = x[11] * x[6] - x[9] * x[8];
    double rdz = x[9] * x[7] - x[10] * x[6];
    *vx = x[3] - ld * x[6] - l * rdx;
    *vy = x[4] - ld * x[7] - l * rdy;
    *vz = x[5] - ld * x[8] - l * rdz;
}

/* winch.winch_quad_slots */
static inline void winch_quad_slots(double *x) {
    double l = x[29];
    x[19] = x[0] - l * x[6]; x[20] = x[1] - l * x[7]; x[21] = x[2] - l * x[8];
    double vqx, vqy, vqz;
    taut_quad_velocity(x, &vqx, &vqy, &vqz);
    x[22] = vqx; x[23] = vqy; x[24] = vqz;
}

/* winch.moving_taut_derivative */
SLUNG_API
void slung_moving_taut_derivative(const double *x, double Fx, double Fy, double Fz,
                                  const double *fl, const double *p, double l, double ld,
                                  double ldd, double *dx) {
    double m_q = p[P_MQ], m_l = p[P_ML], g = p[P_G];
    double m = m_q + m_l;
    double rx = x[6], ry = x[7], rz = x[8];
    double wx = x[9], wy = x[10], wz = x[11];
    double rdx, rdy, rdz;
    cross(wx, wy, wz, rx, ry, rz, &rdx, &rdy, &rdz);
    double rdot2 = rdx * rdx + rdy * rdy + rdz * rdz;
    double s = (rx * Fx + ry * Fy + rz * Fz - m_q * l * rdot2 + m_q * ldd) / m;
    dx[0] = x[3]; dx[1] = x[4]; dx[2] = x[5];
    dx[3] = s * rx; dx[4] = s * ry; dx[5] = s * rz - g;
    dx[6] = rdx; dx[7] = rdy; dx[8] = rdz;
    double cx, cy, cz;
    cross(rx, ry, rz, Fx, Fy, Fz, &cx, &cy, &cz);
    double k = -1.0 / (m_q * l);
    double c = -2.0 * ld / l;
    dx[9] = k * cx + c * wx; dx[10] = k * cy + c * wy; dx[11] = k * cz + c * wz;
    if (fl) {
        double flx = fl[0], fly = fl[1], flz = fl[2];
        double cl = m_q / m * (rx * flx + ry * fly + rz * flz);
        dx[3] = dx[3] + (flx - cl * rx) / m_l;
        dx[4] = dx[4] + (fly - cl * ry) / m_l;
        dx[5] = dx[5] + (flz - cl * rz) / m_l;
        double ex, ey, ez;
        cross(rx, ry, rz, flx, fly, flz, &ex, &ey, &ez);
        double kl = 1.0 / (m_l * l);
        dx[9] = dx[9] + kl * ex; dx[10] = dx[10] + kl * ey; dx[11] = dx[11] + kl * ez;
    }
}

/* winch.moving_tension_n */
static inline double moving_tension(const double *x, double Fx, double Fy, double Fz,
                                    const double *fl, const double *p, double l, double ldd) {
    double m_q = p[P_MQ], m_l = p[P_ML];
    double rdx, rdy, rdz;
    cross(x[9], x[10], x[11], x[6], x[7], x[8], &rdx, &rdy, &rdz);
    double r_dot_F = x[6] * Fx + x[7] * Fy + x[8] * Fz;
    double t = m_l / (m_q + m_l) * (m_q * l * (rdx * rdx + rdy * rdy + rdz * rdz) - m_q * ldd
                                    - r_dot_F);
    if (fl) t = t + m_q / (m_q + m_l) * (x[6] * fl[0] + x[7] * fl[1] + x[8] * fl[2]);
    return t;
}

/* winch._quad_force */
static inline void winch_quad_force(const double *x, double thrust_n, double vqx, double vqy,
                                    double vqz, const double *wind, const double *fp,
                                    double *Fx, double *Fy, double *Fz) {
    double bx, by, bz;
    body_z_axis(x, &bx, &by, &bz);
    *Fx = thrust_n * bx; *Fy = thrust_n * by; *Fz = thrust_n * bz;
    double dq[3];
    if (quad_drag(x, vqx, vqy, vqz, wind, fp, dq)) {
        *Fx = *Fx + dq[0]; *Fy = *Fy + dq[1]; *Fz = *Fz + dq[2];
    }
}

/* winch.winch_tension_n */
static inline double winch_tension(const double *x, double thrust_n, const double *wind,
                                   const double *p, const double *fp) {
    double Fx, Fy, Fz, flf[3];
    winch_quad_force(x, thrust_n, x[22], x[23], x[24], wind, fp, &Fx, &Fy, &Fz);
    int has_fl = load_force(x, wind, fp, flf);
    return moving_tension(x, Fx, Fy, Fz, has_fl ? flf : NULL, p, x[29],
                          winch_acceleration(x, fp));
}

/* winch.ground_load_derivative */
static inline void ground_load_derivative(const double *x, const double *fl, const double *p,
                                          const double *fp, double *dx) {
    double m_l = p[P_ML], g = p[P_G];
    double mu = fp[FP_FRICTION];
    double fx = 0.0, fy = 0.0, fz = 0.0;
    if (fl) { fx = fl[0]; fy = fl[1]; fz = fl[2]; }
    double normal = m_l * g - fz;
    if (normal < 0.0) normal = 0.0;
    dx[0] = x[3]; dx[1] = x[4]; dx[2] = 0.0;
    dx[5] = 0.0;
    double vh = sqrt(x[3] * x[3] + x[4] * x[4]);
    double ux, uy;
    if (vh > 0.0) {
        ux = x[3] / vh; uy = x[4] / vh;
    } else {
        double fh = sqrt(fx * fx + fy * fy);
        if (fh <= mu * normal) {
            dx[3] = 0.0; dx[4] = 0.0;
            return;
        }
        ux = fx / fh; uy = fy / fh;
    }
    dx[3] = (fx - mu * normal * ux) / m_l;
    dx[4] = (fy - mu * normal * uy) / m_l;
}

/* winch.winch_flight_derivative */
static void winch_flight_derivative(const double *x, const double *u, const double *speed_cmd,
                                    const double *wind, int64_t mode, const double *p,
                                    const double *fp, double *dx) {
    double thrust_n, tau_x, tau_y, tau_z;
    flight_wrench(x, u, fp, &thrust_n, &tau_x, &tau_y, &tau_z);
    double l = x[29], ld = x[30];
    double ldd = winch_acceleration(x, fp);
    double vqx, vqy, vqz;
    if (mode == MODE_TAUT) {
        taut_quad_velocity(x, &vqx, &vqy, &vqz);
    } else {
        vqx = x[22]; vqy = x[23]; vqz = x[24];
    }
    double Fx, Fy, Fz, flf[3];
    winch_quad_force(x, thrust_n, vqx, vqy, vqz, wind, fp, &Fx, &Fy, &Fz);
    int has_fl = load_force(x, wind, fp, flf);
    const double *fl = has_fl ? flf : NULL;
    int j;
    if (mode == MODE_TAUT) {
        slung_moving_taut_derivative(x, Fx, Fy, Fz, fl, p, l, ld, ldd, dx);
        for (j = 19; j < 25; j++) dx[j] = 0.0;
    } else {
        double m_q = p[P_MQ], m_l = p[P_ML], g = p[P_G];
        if (mode == MODE_SLACK) {
            dx[0] = x[3]; dx[1] = x[4]; dx[2] = x[5];
            if (!fl) {
                dx[3] = 0.0; dx[4] = 0.0; dx[5] = -g;
            } else {
                dx[3] = fl[0] / m_l; dx[4] = fl[1] / m_l; dx[5] = fl[2] / m_l - g;
            }
        } else if (mode == MODE_GROUND) {
            ground_load_derivative(x, fl, p, fp, dx);
        } else {
            for (j = 0; j < 6; j++) dx[j] = 0.0;
        }
        for (j = 6; j < 12; j++) dx[j] = 0.0;
        dx[19] = vqx; dx[20] = vqy; dx[21] = vqz;
        dx[22] = Fx / m_q; dx[23] = Fy / m_q; dx[24] = Fz / m_q - g;
    }
    attitude_derivative(x, tau_x, tau_y, tau_z, p, dx);
    if (fp[FP_ROTORS] != 0.0) {
        double tau_m = fp[FP_TAU_S];
        for (j = 0; j < 4; j++) dx[25 + j] = (speed_cmd[j] - x[25 + j]) / tau_m;
    } else {
        for (j = 0; j < 4; j++) dx[25 + j] = 0.0;
    }
    dx[29] = ld; dx[30] = ldd; dx[31] = 0.0;
}

/* winch.winch_snap_taut */
static inline void winch_snap_taut(double *x, const double *p, double *impulse,
                                   double *energy) {
    double m_q = p[P_MQ], m_l = p[P_ML];
    double m = m_q + m_l;
    double l = x[29], ld = x[30];
    double ex = x[19] - x[0], ey = x[20] - x[1], ez = x[21] - x[2];
    double d = sqrt(ex * ex + ey * ey + ez * ez);
    double nx = ex / d, ny = ey / d, nz = ez / d;
    double vlx = x[3], vly = x[4], vlz = x[5];
    double vqx = x[22], vqy = x[23], vqz = x[24];
    double nvl = nx * vlx + ny * vly + nz * vlz;
    double nvq = nx * vqx + ny * vqy + nz * vqz;
    double nbar = (m_l * nvl + m_q * nvq) / m;
    double dl = nbar - m_q / m * ld - nvl;
    double dq = nbar + m_l / m * ld - nvq;
    x[3] = vlx + dl * nx; x[4] = vly + dl * ny; x[5] = vlz + dl * nz;
    x[22] = vqx + dq * nx; x[23] = vqy + dq * ny; x[24] = vqz + dq * nz;
    *impulse = m_l * fabs(dl);
    double rel = nvq - nvl;
    *energy = 0.5 * m_l * m_q / m * (rel * rel - ld * ld);
    double rx = -nx, ry = -ny, rz = -nz;
    x[6] = rx; x[7] = ry; x[8] = rz;
    double wx, wy, wz;
    cross(rx, ry, rz, x[3] - x[22], x[4] - x[23], x[5] - x[24], &wx, &wy, &wz);
    x[9] = wx / l; x[10] = wy / l; x[11] = wz / l;
    winch_quad_slots(x);
}

/* delivery.winch_command */
static inline void winch_command(double *x, const double *fp, double *work) {
    double rate = fp[FP_WINCH_RATE];
    if (rate == 0.0) {
        x[31] = 0.0;
        work[W_WINCH_RAW] = 0.0; work[W_WINCH_SATURATED] = 0.0;
        return;
    }
    double raw = fp[FP_WINCH_ACCEL] / rate * (work[W_LENGTH_TARGET] - x[29]);
    double cmd = raw;
    if (cmd > rate) cmd = rate;
    else if (cmd < -rate) cmd = -rate;
    x[31] = cmd;
    work[W_WINCH_RAW] = raw;
    double accel = (cmd - x[30]) / fp[FP_WINCH_TAU];
    int saturated = accel > fp[FP_WINCH_ACCEL] || accel < -fp[FP_WINCH_ACCEL];
    work[W_WINCH_SATURATED] = saturated ? 1.0 : 0.0;
}

/* delivery.winch_control: view is the measured state (22) with sensors, else x (noise NULL) */
static void winch_control(double *x, const double *ref, const double *view,
                          const double *noise, const double *fp, double *work, double *u) {
    winch_command(x, fp, work);
    double *pcw = work + W_PC;
    pcw[P_L] = x[29];
    double phase = work[W_PHASE];
    int j;
    if (phase <= PHASE_LOWERING) {
        if (phase == PHASE_LOWERING) {
            double r[9];
            for (j = 0; j < 9; j++) r[j] = ref[j];
            r[2] = r[2] - (x[29] - work[W_LENGTH_START]);
            r[5] = r[5] - x[30];
            slung_control(view, r, pcw, u);
        } else {
            slung_control(view, ref, pcw, u);
        }
        return;
    }
    pcw[P_ML] = 0.0;
    double v[22];
    int sensors = fp[FP_SENSORS] != 0.0;
    int q = sensors ? 19 : 22;
    for (j = 0; j < 3; j++) {
        v[j] = sensors ? x[19 + j] + fp[FP_SIG_POS] * noise[j] : x[19 + j];
        v[3 + j] = view[q + j];
        v[9 + j] = 0.0;
    }
    v[6] = 0.0; v[7] = 0.0; v[8] = -1.0;
    for (j = 12; j < 19; j++) v[j] = view[j];
    v[19] = v[3]; v[20] = v[4]; v[21] = v[5];
    double h[9] = {0};
    h[0] = work[W_HOLD]; h[1] = work[W_HOLD + 1]; h[2] = work[W_HOLD + 2];
    if (phase == PHASE_CLIMBING) {
        double steps = fp[FP_CLIMB_STEPS];
        double s = (work[W_STEP] - work[W_PHASE_STEP]) / steps;
        if (s > 1.0) s = 1.0;
        double climb = fp[FP_CLIMB_M];
        double t_s = steps * fp[FP_STEP_S];
        h[2] = h[2] + climb * (3.0 * s * s - 2.0 * s * s * s);
        h[5] = climb * (6.0 * s - 6.0 * s * s) / t_s;
        h[8] = climb * (6.0 - 12.0 * s) / (t_s * t_s);
    } else if (phase == PHASE_HOVER) {
        h[2] = h[2] + fp[FP_CLIMB_M];
    }
    slung_control(v, h, pcw, u);
}

static inline void set_phase(double *work, int64_t step, int phase, double *events,
                             int64_t max_events, int64_t *carry) {
    work[W_PHASE] = (double)phase; work[W_PHASE_STEP] = work[W_STEP];
    add_event(events, max_events, carry, step, EV_PHASE, (double)phase);
}

/* delivery._touchdown */
static void winch_touchdown(int64_t step, double *x, const double *p, const double *fp,
                            double *work, double *events, int64_t max_events, int64_t *carry) {
    double speed = sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
    x[2] = fp[FP_GROUND_Z];
    double bounce = -fp[FP_RESTITUTION] * x[5];
    if (bounce > p[P_G] * fp[FP_STEP_S]) {
        x[5] = bounce;
        work[W_SLACK] = (double)MODE_SLACK;
    } else {
        x[5] = 0.0;
        work[W_SLACK] = (double)MODE_GROUND;
    }
    if (work[W_TOUCH_STEP] < 0.0) {
        work[W_TOUCH_STEP] = work[W_STEP];
        add_event(events, max_events, carry, step, EV_TOUCHDOWN, speed);
        add_event(events, max_events, carry, step, EV_TOUCHDOWN_X, x[0]);
        add_event(events, max_events, carry, step, EV_TOUCHDOWN_Y, x[1]);
        add_event(events, max_events, carry, step, EV_TOUCHDOWN_Z, x[2]);
    }
    double phase = work[W_PHASE];
    int planned = fp[FP_DELIVERY] != 0.0 && (phase == PHASE_LOWERING || phase == PHASE_RESTING);
    if (!planned && work[W_GROUND_REPORTED] != phase + 1.0) {
        work[W_GROUND_REPORTED] = phase + 1.0;
        add_event(events, max_events, carry, step, EV_LOAD_GROUND, speed);
    }
}

/* delivery._phases */
static void winch_phases(int64_t step, const double *x, const double *fp, double *work,
                         double *events, int64_t max_events, int64_t *carry) {
    int phase = (int)work[W_PHASE];
    int mode = (int)work[W_SLACK];
    double now = work[W_STEP];
    if (phase == PHASE_TRACKING) {
        if (now >= fp[FP_FINAL_STEP])
            set_phase(work, step, PHASE_SETTLING, events, max_events, carry);
    } else if (phase == PHASE_SETTLING) {
        double down = fp[FP_SENSORS] != 0.0 ? -work[W_MEASURED + 8] : -x[8];
        if (mode == MODE_TAUT && down >= fp[FP_SETTLE_COS]) {
            work[W_LENGTH_START] = x[29];
            double target = x[29] + fp[FP_LOWER_M];
            if (fp[FP_WINCH_MIN] > target) target = fp[FP_WINCH_MIN];
            if (fp[FP_WINCH_MAX] < target) target = fp[FP_WINCH_MAX];
            work[W_LENGTH_TARGET] = target;
            set_phase(work, step, PHASE_LOWERING, events, max_events, carry);
        }
    } else if (phase == PHASE_LOWERING) {
        if (work[W_TOUCH_STEP] >= 0.0) {
            work[W_HOLD] = x[19]; work[W_HOLD + 1] = x[20]; work[W_HOLD + 2] = x[21];
            set_phase(work, step, PHASE_RESTING, events, max_events, carry);
        }
    } else if (phase == PHASE_RESTING) {
        if (fp[FP_RELEASE] != 0.0 && mode == MODE_GROUND
            && now - work[W_PHASE_STEP] >= fp[FP_REST_STEPS]) {
            work[W_SLACK] = (double)MODE_RELEASED;
            add_event(events, max_events, carry, step, EV_RELEASE, 0.0);
            set_phase(work, step, PHASE_RELEASED, events, max_events, carry);
        }
    } else if (phase == PHASE_RELEASED) {
        if (now - work[W_PHASE_STEP] >= fp[FP_RELEASED_STEPS])
            set_phase(work, step, PHASE_CLIMBING, events, max_events, carry);
    } else if (phase == PHASE_CLIMBING
               && now - work[W_PHASE_STEP] >= fp[FP_CLIMB_STEPS]) {
        set_phase(work, step, PHASE_HOVER, events, max_events, carry);
    }
}

/* delivery.winch_after_step */
static int winch_after_step(int64_t i, double *x, const double *p, const double *fp,
                            double *work, double *events, int64_t max_events, int64_t *carry,
                            int stop_on_load_above) {
    work[W_STEP] = work[W_STEP] + 1.0;
    normalise_constraints(x);
    int mode = (int)work[W_SLACK];
    if (mode == MODE_TAUT) {
        winch_quad_slots(x);
    } else if (mode == MODE_RELEASED) {
        x[6] = 0.0; x[7] = 0.0; x[8] = -1.0;
        x[9] = 0.0; x[10] = 0.0; x[11] = 0.0;
    } else {
        double d = line_of_slack(x);
        double separating = ((x[0] - x[19]) * (x[3] - x[22]) + (x[1] - x[20]) * (x[4] - x[23])
                             + (x[2] - x[21]) * (x[5] - x[24]));
        if (d >= x[29] && separating > x[30] * d) {
            double impulse, energy;
            winch_snap_taut(x, p, &impulse, &energy);
            work[W_SLACK] = 0.0;
            mode = MODE_TAUT;
            add_event(events, max_events, carry, i + 1, EV_SNAP, impulse);
            add_event(events, max_events, carry, i + 1, EV_SNAP_ENERGY, energy);
            if (impulse > work[W_SNAP_IMPULSE]) work[W_SNAP_IMPULSE] = impulse;
            work[W_SNAP_ENERGY] = work[W_SNAP_ENERGY] + energy;
        }
    }
    int j;
    for (j = 0; j < N_FLIGHT_STATE; j++)
        if (!isfinite(x[j])) return ST_NON_FINITE;
    if (fp[FP_GROUND] != 0.0) {
        double ground = fp[FP_GROUND_Z];
        if (x[21] <= ground) return ST_CRASHED_QUAD;
        if (mode == MODE_GROUND) {
            double vh = sqrt(x[3] * x[3] + x[4] * x[4]);
            if (vh > 0.0 && vh < fp[FP_FRICTION] * p[P_G] * fp[FP_STEP_S]) {
                x[3] = 0.0; x[4] = 0.0;
            }
        } else if (mode != MODE_RELEASED && x[2] <= ground) {
            if (fp[FP_CONTACT] == 0.0) return ST_CRASHED_LOAD;
            winch_touchdown(i + 1, x, p, fp, work, events, max_events, carry);
        }
    }
    if (fp[FP_DELIVERY] != 0.0) winch_phases(i + 1, x, fp, work, events, max_events, carry);
    if (stop_on_load_above && work[W_SLACK] == 0.0 && x[8] > 0.0) return ST_LOAD_ABOVE;
    double limit2 = MAX_SPEED_MPS * MAX_SPEED_MPS;
    if (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] > limit2) return ST_TOO_FAST;
    if (x[22] * x[22] + x[23] * x[23] + x[24] * x[24] > limit2) return ST_TOO_FAST;
    return ST_RUNNING;
}

/* delivery.winch_sample */
static inline void winch_sample(double *row, const double *x, const double *work) {
    row[L_WINCH_LENGTH] = x[29]; row[L_WINCH_RATE] = x[30]; row[L_WINCH_COMMAND] = x[31];
    row[L_WINCH_SATURATED] = work[W_WINCH_SATURATED];
    row[L_PHASE] = work[W_PHASE];
    double mode = work[W_SLACK];
    row[L_CONTACT] = mode == MODE_GROUND ? 1.0 : (mode == MODE_RELEASED ? 2.0 : 0.0);
}

#endif
