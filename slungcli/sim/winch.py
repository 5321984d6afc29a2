"""A cable of varying length, the load on the ground, and the delivery (issue 19): the plant.

The winch: l(t) = x[29] and l'(t) = x[30] are states; l'' = (c - l') / tau clipped to the winch's
acceleration limit, c = x[31] the speed command held between controller updates (clipped to the
rate limit there). The taut cable keeps |p_l - p_q| = l(t) (realism.md "A cable of varying
length"): with p_q = p_l - l r,

    a_q = a_l - l'' r - 2 l' (w x r) - l (w' x r) - l w x (w x r),

and the two bodies' equations (m_l a_l = -T r - m_l g e3 + F_l, m_q a_q = F - m_q g e3 + T r)
projected on r and across it give

    T  = m_l / m (m_q l |w x r|^2 - m_q l'' - r . F) + m_q / m (r . F_l),
    w' = -(r x F) / (m_q l) + (r x F_l) / (m_l l) - (2 l' / l) w,

the fixed-length model (model.taut_derivative) plus -mu l'' in the tension (mu = m_q m_l / m) and
the Coriolis term in w'. The cable's mode is work[W_SLACK] (MODE_*): taut; slack (both bodies fly
freely, the hybrid cable of flight_plant); slack with the load resting or sliding on the ground
(normal force, Coulomb friction); released (the load is gone from the quadrotor's dynamics and
stays where it was put down).

Scalar code component by component, as model.py: sim/_cwinch.h is the C twin.
"""

from __future__ import annotations

import math

import numpy as np

from slungcli.sim.flight import (
    FP_FRICTION,
    FP_ROTORS,
    FP_STEP_S,
    FP_TAU_S,
    FP_WINCH,
    FP_WINCH_ACCEL,
    FP_WINCH_TAU,
)
from slungcli.sim.flight_plant import flight_derivative, load_force, quad_drag, wrench
from slungcli.sim.model import P_G, P_ML, P_MQ, attitude_derivative, body_z_axis, cross

MODE_TAUT, MODE_SLACK, MODE_GROUND, MODE_RELEASED = 0, 1, 2, 3


def winch_acceleration(x: np.ndarray, fp: np.ndarray) -> float:
    """l'' = (c - l') / tau, clipped to the winch's acceleration limit."""
    a = (x[31] - x[30]) / fp[FP_WINCH_TAU]
    amax = fp[FP_WINCH_ACCEL]
    if a > amax:
        return amax
    if a < -amax:
        return -amax
    return a


def taut_quad_velocity(x: np.ndarray) -> tuple[float, float, float]:
    """V_q = V_l - l' r - l (w x r): the quadrotor of a taut cable of length x[29]."""
    l, ld = x[29], x[30]
    rdx = x[10] * x[8] - x[11] * x[7]
    rdy = x[11] * x[6] - x[9] * x[8]
    rdz = x[9] * x[7] - x[10] * x[6]
    return (x[3] - ld * x[6] - l * rdx, x[4] - ld * x[7] - l * rdy,
            x[5] - ld * x[8] - l * rdz)


def winch_quad_slots(x: np.ndarray) -> None:
    """x[19:25] = p_l - l r, V_q of a taut state (`taut_quad_velocity`)."""
    l = x[29]
    x[19], x[20], x[21] = x[0] - l * x[6], x[1] - l * x[7], x[2] - l * x[8]
    vqx, vqy, vqz = taut_quad_velocity(x)
    x[22], x[23], x[24] = vqx, vqy, vqz


def moving_taut_derivative(x: np.ndarray, Fx: float, Fy: float, Fz: float,
                           fl: tuple[float, float, float] | None, p: np.ndarray, l: float,
                           ld: float, ldd: float, dx: np.ndarray) -> None:
    """dx[0:12] of the taut cable of length l(t) (l' = ld, l'' = ldd): model.taut_derivative
    with the moving constraint's terms, s = (r . F - m_q l |r_dot|^2 + m_q l'') / m and
    w' -= (2 l' / l) w (the module's docstring has the derivation)."""
    m_q, m_l, g = p[P_MQ], p[P_ML], p[P_G]
    m = m_q + m_l
    rx, ry, rz = x[6], x[7], x[8]
    wx, wy, wz = x[9], x[10], x[11]
    rdx, rdy, rdz = cross(wx, wy, wz, rx, ry, rz)
    rdot2 = rdx * rdx + rdy * rdy + rdz * rdz
    s = (rx * Fx + ry * Fy + rz * Fz - m_q * l * rdot2 + m_q * ldd) / m
    dx[0], dx[1], dx[2] = x[3], x[4], x[5]
    dx[3], dx[4], dx[5] = s * rx, s * ry, s * rz - g
    dx[6], dx[7], dx[8] = rdx, rdy, rdz
    cx, cy, cz = cross(rx, ry, rz, Fx, Fy, Fz)
    k = -1.0 / (m_q * l)
    c = -2.0 * ld / l
    dx[9], dx[10], dx[11] = k * cx + c * wx, k * cy + c * wy, k * cz + c * wz
    if fl is not None:
        flx, fly, flz = fl
        cl = m_q / m * (rx * flx + ry * fly + rz * flz)
        dx[3] = dx[3] + (flx - cl * rx) / m_l
        dx[4] = dx[4] + (fly - cl * ry) / m_l
        dx[5] = dx[5] + (flz - cl * rz) / m_l
        ex, ey, ez = cross(rx, ry, rz, flx, fly, flz)
        kl = 1.0 / (m_l * l)
        dx[9], dx[10], dx[11] = dx[9] + kl * ex, dx[10] + kl * ey, dx[11] + kl * ez


def moving_tension_n(x: np.ndarray, Fx: float, Fy: float, Fz: float,
                     fl: tuple[float, float, float] | None, p: np.ndarray, l: float,
                     ldd: float) -> float:
    """T = m_l / m (m_q l |r_dot|^2 - m_q l'' - r . F) + m_q / m (r . F_l)."""
    m_q, m_l = p[P_MQ], p[P_ML]
    rdx, rdy, rdz = cross(x[9], x[10], x[11], x[6], x[7], x[8])
    r_dot_F = x[6] * Fx + x[7] * Fy + x[8] * Fz
    t = m_l / (m_q + m_l) * (m_q * l * (rdx * rdx + rdy * rdy + rdz * rdz) - m_q * ldd - r_dot_F)
    if fl is not None:
        t = t + m_q / (m_q + m_l) * (x[6] * fl[0] + x[7] * fl[1] + x[8] * fl[2])
    return t


def _quad_force(x: np.ndarray, thrust_n: float, vqx: float, vqy: float, vqz: float,
                wind: np.ndarray, fp: np.ndarray) -> tuple[float, float, float]:
    """F = T R(q) e3 + the quadrotor's drag."""
    bx, by, bz = body_z_axis(x)
    Fx, Fy, Fz = thrust_n * bx, thrust_n * by, thrust_n * bz
    dq = quad_drag(x, vqx, vqy, vqz, wind, fp)
    if dq is not None:
        Fx, Fy, Fz = Fx + dq[0], Fy + dq[1], Fz + dq[2]
    return Fx, Fy, Fz


def winch_tension_n(x: np.ndarray, thrust_n: float, wind: np.ndarray, p: np.ndarray,
                    fp: np.ndarray) -> float:
    """The taut cable's tension at the state (the quadrotor's velocity from x[22:25], set from
    the taut state after each step)."""
    Fx, Fy, Fz = _quad_force(x, thrust_n, x[22], x[23], x[24], wind, fp)
    return moving_tension_n(x, Fx, Fy, Fz, load_force(x, wind, fp), p, x[29],
                            winch_acceleration(x, fp))


def ground_load_derivative(x: np.ndarray, fl: tuple[float, float, float] | None,
                           p: np.ndarray, fp: np.ndarray, dx: np.ndarray) -> None:
    """dx[0:6] of a load on the ground (z and v_z held): the normal force N = m_l g - F_lz
    (none below 0), Coulomb friction mu N against the sliding velocity; at rest it holds while
    the horizontal force is at most mu N, else the load starts to slide along the force."""
    m_l, g = p[P_ML], p[P_G]
    mu = fp[FP_FRICTION]
    fx, fy, fz = (0.0, 0.0, 0.0) if fl is None else fl
    normal = m_l * g - fz
    if normal < 0.0:
        normal = 0.0
    dx[0], dx[1], dx[2] = x[3], x[4], 0.0
    dx[5] = 0.0
    vh = math.sqrt(x[3] * x[3] + x[4] * x[4])
    if vh > 0.0:
        ux, uy = x[3] / vh, x[4] / vh
    else:
        fh = math.sqrt(fx * fx + fy * fy)
        if fh <= mu * normal:
            dx[3], dx[4] = 0.0, 0.0  # static friction holds it
            return
        ux, uy = fx / fh, fy / fh
    dx[3] = (fx - mu * normal * ux) / m_l
    dx[4] = (fy - mu * normal * uy) / m_l


def winch_flight_derivative(x: np.ndarray, u: np.ndarray, speed_cmd: np.ndarray,
                            wind: np.ndarray, mode: int, p: np.ndarray, fp: np.ndarray,
                            dx: np.ndarray) -> None:
    """flight_plant.flight_derivative of the issue-19 plant: the cable of length x[29] in its
    mode (MODE_*), the winch's l and l'; writes dx (N_FLIGHT_STATE)."""
    thrust_n, tau_x, tau_y, tau_z = wrench(x, u, fp)
    l, ld = x[29], x[30]
    ldd = winch_acceleration(x, fp)
    if mode == MODE_TAUT:
        vqx, vqy, vqz = taut_quad_velocity(x)
    else:
        vqx, vqy, vqz = x[22], x[23], x[24]
    Fx, Fy, Fz = _quad_force(x, thrust_n, vqx, vqy, vqz, wind, fp)
    fl = load_force(x, wind, fp)
    if mode == MODE_TAUT:
        moving_taut_derivative(x, Fx, Fy, Fz, fl, p, l, ld, ldd, dx)
        for j in range(19, 25):
            dx[j] = 0.0  # the quadrotor follows from p_l - l r (set after each step)
    else:
        m_q, m_l, g = p[P_MQ], p[P_ML], p[P_G]
        if mode == MODE_SLACK:
            dx[0], dx[1], dx[2] = x[3], x[4], x[5]
            if fl is None:
                dx[3], dx[4], dx[5] = 0.0, 0.0, -g
            else:
                dx[3], dx[4], dx[5] = fl[0] / m_l, fl[1] / m_l, fl[2] / m_l - g
        elif mode == MODE_GROUND:
            ground_load_derivative(x, fl, p, fp, dx)
        else:
            for j in range(6):
                dx[j] = 0.0  # released: the load stays where it was put down
        for j in range(6, 12):
            dx[j] = 0.0
        dx[19], dx[20], dx[21] = vqx, vqy, vqz
        dx[22], dx[23], dx[24] = Fx / m_q, Fy / m_q, Fz / m_q - g
    attitude_derivative(x, tau_x, tau_y, tau_z, p, dx)
    if fp[FP_ROTORS] != 0.0:
        tau_m = fp[FP_TAU_S]
        for j in range(4):
            dx[25 + j] = (speed_cmd[j] - x[25 + j]) / tau_m
    else:
        for j in range(4):
            dx[25 + j] = 0.0
    dx[29], dx[30], dx[31] = ld, ldd, 0.0


def any_flight_derivative(x: np.ndarray, u: np.ndarray, speed_cmd: np.ndarray,
                          wind: np.ndarray, slack: int, p: np.ndarray, fp: np.ndarray,
                          dx: np.ndarray) -> None:
    """The real flight's derivative: this module's where fp[FP_WINCH] is on (slack: the cable's
    mode), else flight_plant.flight_derivative (the C kernel's slung_flight_derivative picks the
    same way)."""
    if fp[FP_WINCH] != 0.0:
        winch_flight_derivative(x, u, speed_cmd, wind, slack, p, fp, dx)
    else:
        flight_derivative(x, u, speed_cmd, wind, slack, p, fp, dx)


def winch_snap_taut(x: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """flight_plant.snap_taut with the winch moving: along n = (p_q - p_l)/d the bodies keep
    their common momentum and leave with n . (v_q - v_l) = l' (the cable's own rate), across it
    they keep their velocities. Returns the impulse on the load (N s) and the energy lost
    1/2 mu ((n . (v_q - v_l))^2 - l'^2) (J)."""
    m_q, m_l = p[P_MQ], p[P_ML]
    m = m_q + m_l
    l, ld = x[29], x[30]
    ex, ey, ez = x[19] - x[0], x[20] - x[1], x[21] - x[2]
    d = math.sqrt(ex * ex + ey * ey + ez * ez)
    nx, ny, nz = ex / d, ey / d, ez / d
    vlx, vly, vlz = x[3], x[4], x[5]
    vqx, vqy, vqz = x[22], x[23], x[24]
    nvl = nx * vlx + ny * vly + nz * vlz
    nvq = nx * vqx + ny * vqy + nz * vqz
    nbar = (m_l * nvl + m_q * nvq) / m
    dl = nbar - m_q / m * ld - nvl
    dq = nbar + m_l / m * ld - nvq
    x[3], x[4], x[5] = vlx + dl * nx, vly + dl * ny, vlz + dl * nz
    x[22], x[23], x[24] = vqx + dq * nx, vqy + dq * ny, vqz + dq * nz
    impulse = m_l * abs(dl)
    rel = nvq - nvl
    energy = 0.5 * m_l * m_q / m * (rel * rel - ld * ld)
    rx, ry, rz = -nx, -ny, -nz
    x[6], x[7], x[8] = rx, ry, rz
    wx, wy, wz = cross(rx, ry, rz, x[3] - x[22], x[4] - x[23], x[5] - x[24])
    x[9], x[10], x[11] = wx / l, wy / l, wz / l
    winch_quad_slots(x)
    return impulse, energy


def stop_rule_speed_mps(fp: np.ndarray, p: np.ndarray) -> float:
    """A sliding load slower than the speed friction takes away in one step (mu g dt) stops
    (the step would otherwise carry it through zero and back)."""
    return fp[FP_FRICTION] * p[P_G] * fp[FP_STEP_S]
