/*
 * Dryden turbulence (MIL-F-8785C low altitude, realism.md "Wind"): the C twin of
 * slungcli/sim/wind.py (dryden_scales, turbulence_step, turbulence_series). wind.py's module
 * docstring derives the discretisation (exact in distribution, unit-variance states) and the
 * airspeed floor. Every expression is in the order of the Python reference: compiled with
 * -ffp-contract=off (setup.py), both give the same numbers bit for bit.
 *
 * Included by _ckernel.c after its includes (math.h, stdint.h, slung_api.h).
 */
#ifndef SLUNG_CWIND_H
#define SLUNG_CWIND_H

/* sim/flight.py's slots, under names of this header's own (the kernel may define the FP_* and
 * W_* names itself): fp FP_TURB_W20, FP_TURB_SIGMA, FP_TURB_LENGTH; work W_TURB (5 filter
 * states: u, v1, v2, w1, w2) and W_TURB_OUT (3); FP_TURB_DIR_X, FP_TURB_DIR_Y (u's axis) */
enum { WIND_FP_W20 = 28, WIND_FP_SIGMA = 29, WIND_FP_LENGTH = 30, WIND_FP_DIR_X = 33,
       WIND_FP_DIR_Y = 34 };
enum { WIND_W_TURB0 = 0, WIND_W_OUT0 = 5 };
enum { TURB_U = 0, TURB_V1 = 1, TURB_V2 = 2, TURB_W1 = 3, TURB_W2 = 4 };

#define WIND_FT_M 0.3048
/* the low-altitude forms' range (wind.py H_MIN_FT, H_MAX_FT: why) */
#define WIND_H_MIN_FT 10.0
#define WIND_H_MAX_FT 1000.0
/* airspeed floor of the frozen-turbulence form (wind.py V_MIN_MPS: why) */
#define WIND_V_MIN_MPS 1.0

static inline void dryden_scales(double h_m, const double *fp, double *l_u, double *l_v,
                                 double *l_w, double *sigma_u, double *sigma_v,
                                 double *sigma_w) {
    double w20 = fp[WIND_FP_W20];
    if (w20 > 0.0) {
        double h_ft = h_m / WIND_FT_M;
        if (!(h_ft > WIND_H_MIN_FT)) h_ft = WIND_H_MIN_FT; /* NaN too */
        if (h_ft > WIND_H_MAX_FT) h_ft = WIND_H_MAX_FT;
        double base = 0.177 + 0.000823 * h_ft;
        double p04 = pow(base, 0.4); /* base^1.2 = (base^0.4)^3 */
        double l_uv = h_ft / (p04 * p04 * p04) * WIND_FT_M;
        double sw = 0.1 * w20;
        double suv = sw / p04;
        *l_u = l_uv; *l_v = l_uv; *l_w = h_ft * WIND_FT_M;
        *sigma_u = suv; *sigma_v = suv; *sigma_w = sw;
        return;
    }
    double sigma = fp[WIND_FP_SIGMA], length = fp[WIND_FP_LENGTH];
    *l_u = length; *l_v = length; *l_w = length;
    *sigma_u = sigma; *sigma_v = sigma; *sigma_w = sigma;
}

/* one step of the unit-variance second-order Dryden process, a = V dt / L, phi = exp(-a);
 * h1 z1 + h2 z2 after it */
static inline double turbulence_second_order(double *work, int i1, int i2, double a, double phi,
                                             double n) {
    double om = 1.0 - phi * phi;
    double s = sqrt(om);
    double z1 = work[i1];
    double z2 = work[i2];
    double z1_new = phi * z1 + s * n;
    double z2_new = om * z1 + phi * z2 - phi * s * n;
    work[i1] = z1_new;
    work[i2] = z2_new;
    double ap = a * phi;
    double r_plus = sqrt(om + ap);
    double r_minus = sqrt(om - ap);
    return ((r_plus + r_minus) * z1_new + (r_minus - r_plus) * z2_new) / (2.0 * s);
}

/* Advance the filters (work[W_TURB]) by dt > 0 with unit normals n0 (u), n1 (v), n2 (w) and
 * write the turbulence velocity after the step into work[W_TURB_OUT] (inertial x, y, z: u along
 * the FP_TURB_DIR direction), m/s. */
static inline void turbulence_step(double *work, double n0, double n1, double n2, double h_m,
                                   double airspeed_mps, const double *fp, double dt) {
    double l_u, l_v, l_w, sigma_u, sigma_v, sigma_w;
    dryden_scales(h_m, fp, &l_u, &l_v, &l_w, &sigma_u, &sigma_v, &sigma_w);
    double v = airspeed_mps > WIND_V_MIN_MPS ? airspeed_mps : WIND_V_MIN_MPS;
    double vdt = v * dt;
    double a_u = vdt / l_u;
    double phi_u = exp(-a_u);
    double z = phi_u * work[WIND_W_TURB0 + TURB_U] + sqrt(1.0 - phi_u * phi_u) * n0;
    work[WIND_W_TURB0 + TURB_U] = z;
    double u = sigma_u * z;
    double a_v = vdt / l_v;
    double phi_v = l_v == l_u ? phi_u : exp(-a_v); /* L_v = L_u in MIL-F-8785C */
    double v_lat = sigma_v * turbulence_second_order(
        work, WIND_W_TURB0 + TURB_V1, WIND_W_TURB0 + TURB_V2, a_v, phi_v, n1);
    /* u along the mean wind (c, s), v to its left; (0, 0): along x */
    double c = fp[WIND_FP_DIR_X], s = fp[WIND_FP_DIR_Y];
    if (c == 0.0 && s == 0.0) {
        work[WIND_W_OUT0] = u; work[WIND_W_OUT0 + 1] = v_lat;
    } else {
        work[WIND_W_OUT0] = c * u - s * v_lat; work[WIND_W_OUT0 + 1] = s * u + c * v_lat;
    }
    double a_w = vdt / l_w;
    work[WIND_W_OUT0 + 2] = sigma_w * turbulence_second_order(
        work, WIND_W_TURB0 + TURB_W1, WIND_W_TURB0 + TURB_W2, a_w, exp(-a_w), n2);
}

/* n steps at constant h and V: noise (n, 3) unit normals, out (n, 3); for tests and the
 * benchmark (wind.turbulence_series is its Python twin) */
SLUNG_API
void slung_turbulence_series(double *work, const double *noise, int64_t n, double h_m,
                             double airspeed_mps, const double *fp, double dt, double *out) {
    for (int64_t k = 0; k < n; k++) {
        turbulence_step(work, noise[3 * k], noise[3 * k + 1], noise[3 * k + 2], h_m,
                        airspeed_mps, fp, dt);
        out[3 * k] = work[WIND_W_OUT0];
        out[3 * k + 1] = work[WIND_W_OUT0 + 1];
        out[3 * k + 2] = work[WIND_W_OUT0 + 2];
    }
}

#endif
