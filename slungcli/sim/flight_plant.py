"""The plant of a real flight (issue 10): rotors, drag, the wind, and a cable that goes slack.

On the extended state of sim/flight.py (29 numbers). The rotor speeds are states with the first-
order motor lag w' = (w_cmd - w) / tau_m (realism.md, RotorPy), and the plant gets the thrust and
torque of the actual speeds (sim/rotors.py). Drag: on the load 1/2 rho C_d A |v_l - w| (v_l - w)
against the air velocity, on the quadrotor -|v_a| diag(c) v_a per body axis (v_a = v_q - w, in body
axes: RotorPy's parasitic drag), and on each rotor -w_i diag(k_d, k_d, k_z) v_i at its hub
(RotorPy's rotor drag and induced inflow, `rotor_drag`). The air velocity is held over each step,
as the control is.

The cable (RotorTM's hybrid model, realism.md): taut, the load-centric model of the paper with
the forces above (model.taut_derivative); slack, the quadrotor and the load fly freely, their
positions and velocities the states (the cable slots r, w then hold the direction and rate of
the line between them, for the controller and the log). It leaves taut when its tension would be
zero or below, and snaps taut when the distance reaches l with the bodies separating: an
inelastic impulse along the cable (`snap_taut`) that conserves linear momentum, applied at the
contact within the step (`snap_within_step`).

Scalar code component by component, as model.py: sim/_ckernel.c has the C twin.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from slungcli.sim.flight import (
    FP_ARM_M,
    FP_CQX,
    FP_CQY,
    FP_CQZ,
    FP_DRAG,
    FP_LOAD_DRAG,
    FP_PLUS,
    FP_ROTOR_KD,
    FP_ROTOR_KZ,
    FP_ROTORS,
    FP_SIG_ATT,
    FP_SIG_DIR,
    FP_SIG_POS,
    FP_SIG_RATE,
    FP_SIG_VEL,
    FP_TAU_S,
)
from slungcli.sim.model import (
    P_G,
    P_L,
    P_ML,
    P_MQ,
    attitude_derivative,
    body_z_axis,
    cross,
    normalise_constraints,
    taut_derivative,
    to_body,
)
from slungcli.sim.rotors import SIN_45


def from_body(x: np.ndarray, bx: float, by: float, bz: float) -> tuple[float, float, float]:
    """R(q) b: a body-axes vector in the inertial frame."""
    q0, q1, q2, q3 = x[12], x[13], x[14], x[15]
    vx = ((1.0 - 2.0 * (q2 * q2 + q3 * q3)) * bx + 2.0 * (q1 * q2 - q0 * q3) * by
          + 2.0 * (q1 * q3 + q0 * q2) * bz)
    vy = (2.0 * (q1 * q2 + q0 * q3) * bx + (1.0 - 2.0 * (q1 * q1 + q3 * q3)) * by
          + 2.0 * (q2 * q3 - q0 * q1) * bz)
    vz = (2.0 * (q1 * q3 - q0 * q2) * bx + 2.0 * (q2 * q3 + q0 * q1) * by
          + (1.0 - 2.0 * (q1 * q1 + q2 * q2)) * bz)
    return vx, vy, vz


def quad_velocity_of(x: np.ndarray, slack: int, l: float) -> tuple[float, float, float]:
    """V_q: the state's own while slack, V_l - l (w x r) (2) while taut."""
    if slack:
        return x[22], x[23], x[24]
    rdx = x[10] * x[8] - x[11] * x[7]
    rdy = x[11] * x[6] - x[9] * x[8]
    rdz = x[9] * x[7] - x[10] * x[6]
    return x[3] - l * rdx, x[4] - l * rdy, x[5] - l * rdz


def wrench(x: np.ndarray, u: np.ndarray, fp: np.ndarray) -> tuple[float, float, float, float]:
    """The thrust and body torque the plant gets: the rotors' (from their speeds) or, without
    rotors, the controller's command u (as the paper's model)."""
    if fp[FP_ROTORS] != 0.0:
        from slungcli.sim.rotors import rotor_wrench

        return rotor_wrench(x[25:29], fp)
    return u[6], u[7], u[8], u[9]


def quad_drag(x: np.ndarray, vqx: float, vqy: float, vqz: float, wind: np.ndarray,
              fp: np.ndarray) -> tuple[float, float, float] | None:
    """The quadrotor's drag -|v_a| diag(c) v_a in body axes (v_a = V_q - w), in the inertial
    frame; None without quadrotor drag."""
    if fp[FP_DRAG] == 0.0 or (fp[FP_CQX] == 0.0 and fp[FP_CQY] == 0.0 and fp[FP_CQZ] == 0.0):
        return None
    ax, ay, az = vqx - wind[0], vqy - wind[1], vqz - wind[2]
    speed = math.sqrt(ax * ax + ay * ay + az * az)
    abx, aby, abz = to_body(x, ax, ay, az)
    return from_body(x, -speed * fp[FP_CQX] * abx, -speed * fp[FP_CQY] * aby,
                     -speed * fp[FP_CQZ] * abz)


def rotor_drag(x: np.ndarray, vqx: float, vqy: float, vqz: float, wind: np.ndarray,
               fp: np.ndarray) -> tuple[float, float, float, float, float, float] | None:
    """The rotors' drag (RotorPy's H-force and induced inflow, realism.md "Rotors and motors"):
    rotor i at r_i (body, in the rotor plane) with the local air velocity v_i = v_a + Omega x r_i
    (body axes, v_a = V_q - w) feels H_i = -w_i diag(k_d, k_d, k_z) v_i at its hub. Returns the
    sum of the H_i in the inertial frame and their moment sum r_i x H_i in body axes; None
    without rotors or with both coefficients zero."""
    kd, kz = fp[FP_ROTOR_KD], fp[FP_ROTOR_KZ]
    if fp[FP_ROTORS] == 0.0 or (kd == 0.0 and kz == 0.0):
        return None
    ax, ay, az = to_body(x, vqx - wind[0], vqy - wind[1], vqz - wind[2])
    ox, oy, oz = x[16], x[17], x[18]
    d = fp[FP_ARM_M]
    hx, hy, hz, mx, my, mz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(4):
        rx, ry = _rotor_position(i, d, fp)
        # v_i = v_a + Omega x r_i, r_i = (rx, ry, 0)
        vx, vy, vz = ax - oz * ry, ay + oz * rx, az + (ox * ry - oy * rx)
        w = x[25 + i]
        fx, fy, fz = -w * kd * vx, -w * kd * vy, -w * kz * vz
        hx, hy, hz = hx + fx, hy + fy, hz + fz
        # r_i x H_i
        mx, my, mz = mx + ry * fz, my - rx * fz, mz + (rx * fy - ry * fx)
    fx, fy, fz = from_body(x, hx, hy, hz)
    return fx, fy, fz, mx, my, mz


def _rotor_position(i: int, d: float, fp: np.ndarray) -> tuple[float, float]:
    """Rotor i's hub in body x, y (sim/rotors.py's geometry: x layout at 45, 135, 225, 315 deg,
    plus at 0, 90, 180, 270 deg)."""
    if fp[FP_PLUS] != 0.0:
        return ((d, 0.0), (0.0, d), (-d, 0.0), (0.0, -d))[i]
    s = d * SIN_45
    return ((s, s), (-s, s), (-s, -s), (s, -s))[i]


def quad_air_force(x: np.ndarray, vqx: float, vqy: float, vqz: float, wind: np.ndarray,
                   fp: np.ndarray) -> tuple[float, float, float] | None:
    """The air's force on the quadrotor (its drag and its rotors' drag, inertial), or None
    when there is none: what the taut cable's tension sees besides the thrust."""
    dq = quad_drag(x, vqx, vqy, vqz, wind, fp)
    rd = rotor_drag(x, vqx, vqy, vqz, wind, fp)
    if rd is None:
        return dq
    if dq is None:
        return rd[0], rd[1], rd[2]
    return dq[0] + rd[0], dq[1] + rd[1], dq[2] + rd[2]


def load_force(x: np.ndarray, wind: np.ndarray, fp: np.ndarray
               ) -> tuple[float, float, float] | None:
    """The load's drag -1/2 rho C_d A |v_l - w| (v_l - w), or None without load drag."""
    k = fp[FP_LOAD_DRAG]
    if fp[FP_DRAG] == 0.0 or k == 0.0:
        return None
    ax, ay, az = x[3] - wind[3], x[4] - wind[4], x[5] - wind[5]
    speed = math.sqrt(ax * ax + ay * ay + az * az)
    return -k * speed * ax, -k * speed * ay, -k * speed * az


def flight_derivative(x: np.ndarray, u: np.ndarray, speed_cmd: np.ndarray, wind: np.ndarray,
                      slack: int, p: np.ndarray, fp: np.ndarray, dx: np.ndarray) -> None:
    """dx/dt of the 29 states with the control u and the rotor commands held, the wind (6:
    at the quadrotor, at the load) held, the cable taut (slack 0) or slack (1); writes dx.
    With the winch or the ground contact (issue 19) the plant is sim/winch.py's
    (`winch.any_flight_derivative` picks it)."""
    thrust_n, tau_x, tau_y, tau_z = wrench(x, u, fp)
    l = p[P_L]
    vqx, vqy, vqz = quad_velocity_of(x, slack, l)
    bx, by, bz = body_z_axis(x)
    Fx, Fy, Fz = thrust_n * bx, thrust_n * by, thrust_n * bz  # F = T R(q) e3
    dq = quad_drag(x, vqx, vqy, vqz, wind, fp)
    if dq is not None:
        Fx, Fy, Fz = Fx + dq[0], Fy + dq[1], Fz + dq[2]
    rd = rotor_drag(x, vqx, vqy, vqz, wind, fp)
    if rd is not None:
        Fx, Fy, Fz = Fx + rd[0], Fy + rd[1], Fz + rd[2]
        tau_x, tau_y, tau_z = tau_x + rd[3], tau_y + rd[4], tau_z + rd[5]
    fl = load_force(x, wind, fp)
    if slack:
        m_q, m_l, g = p[P_MQ], p[P_ML], p[P_G]
        # free flight (RotorTM): x_L'' = -g e3 + drag / m_l, x_Q'' = F / m_q - g e3
        dx[0], dx[1], dx[2] = x[3], x[4], x[5]
        if fl is None:
            dx[3], dx[4], dx[5] = 0.0, 0.0, -g
        else:
            dx[3], dx[4], dx[5] = fl[0] / m_l, fl[1] / m_l, fl[2] / m_l - g
        for j in range(6, 12):
            dx[j] = 0.0  # the line's direction and rate follow from the positions (after a step)
        dx[19], dx[20], dx[21] = vqx, vqy, vqz
        dx[22], dx[23], dx[24] = Fx / m_q, Fy / m_q, Fz / m_q - g
    else:
        taut_derivative(x, Fx, Fy, Fz, fl, p, dx)
        for j in range(19, 25):
            dx[j] = 0.0  # taut: the quadrotor follows from p_l - l r (set after each step)
    attitude_derivative(x, tau_x, tau_y, tau_z, p, dx)
    if fp[FP_ROTORS] != 0.0:
        tau_m = fp[FP_TAU_S]
        for j in range(4):
            dx[25 + j] = (speed_cmd[j] - x[25 + j]) / tau_m  # w' = (w_cmd - w) / tau_m
    else:
        for j in range(4):
            dx[25 + j] = 0.0
    dx[29], dx[30], dx[31] = 0.0, 0.0, 0.0  # issue 19's winch slots: fixed here


def taut_tension_n(x: np.ndarray, thrust_n: float,
                   quad_drag: tuple[float, float, float] | None,
                   fl: tuple[float, float, float] | None, p: np.ndarray) -> float:
    """The taut cable's tension t = (m_q r . F_l - m_l r . F + m_l m_q l |r_dot|^2) / m with
    F = T R(q) e3 + the quadrotor's drag; written as model.cable_tension_n where there is no
    drag (the same bits: a hybrid cable that never goes slack flies as the taut one)."""
    m_q, m_l, l = p[P_MQ], p[P_ML], p[P_L]
    bx, by, bz = body_z_axis(x)
    r_dot_F = thrust_n * (x[6] * bx + x[7] * by + x[8] * bz)
    if quad_drag is not None:
        r_dot_F = r_dot_F + (x[6] * quad_drag[0] + x[7] * quad_drag[1] + x[8] * quad_drag[2])
    rdx, rdy, rdz = cross(x[9], x[10], x[11], x[6], x[7], x[8])
    t = m_l / (m_q + m_l) * (m_q * l * (rdx * rdx + rdy * rdy + rdz * rdz) - r_dot_F)
    if fl is not None:
        t = t + m_q / (m_q + m_l) * (x[6] * fl[0] + x[7] * fl[1] + x[8] * fl[2])
    return t


def quad_slots_from_taut(x: np.ndarray, l: float) -> None:
    """x[19:25] = p_l - l r, V_l - l (w x r): the quadrotor of a taut state (2)."""
    x[19], x[20], x[21] = x[0] - l * x[6], x[1] - l * x[7], x[2] - l * x[8]
    vqx, vqy, vqz = quad_velocity_of(x, 0, l)
    x[22], x[23], x[24] = vqx, vqy, vqz


def line_of_slack(x: np.ndarray) -> float:
    """While slack: x[6:9] = (p_l - p_q)/d and x[9:12] = r x (v_l - v_q)/d (the line's direction
    and angular rate, perpendicular to it); returns the distance d."""
    ex, ey, ez = x[0] - x[19], x[1] - x[20], x[2] - x[21]
    d = math.sqrt(ex * ex + ey * ey + ez * ez)
    if d > 0.0:
        x[6], x[7], x[8] = ex / d, ey / d, ez / d
        vx, vy, vz = x[3] - x[22], x[4] - x[23], x[5] - x[24]
        wx, wy, wz = cross(x[6], x[7], x[8], vx, vy, vz)
        x[9], x[10], x[11] = wx / d, wy / d, wz / d
    return d


def snap_taut(x: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """The cable snaps taut (RotorTM's jump map, realism.md): along n = (p_q - p_l)/d both bodies
    take the common velocity v_bar = (m_l P v_l + m_q P v_q)/m, P = n n^T; across it they keep
    theirs. Linear momentum is conserved. Then the state is made taut again: r = -n, p_l kept,
    w = r x (v_l - v_q)/l (the relative velocity is now across the cable), so the quadrotor is
    placed at p_l - l r. Returns the impulse on the load |m_l dv_l| (N s) and the kinetic energy
    lost, 1/2 m_l m_q / m (n . (v_q - v_l))^2 (J)."""
    m_q, m_l, l = p[P_MQ], p[P_ML], p[P_L]
    m = m_q + m_l
    ex, ey, ez = x[19] - x[0], x[20] - x[1], x[21] - x[2]
    d = math.sqrt(ex * ex + ey * ey + ez * ez)
    nx, ny, nz = ex / d, ey / d, ez / d
    vlx, vly, vlz = x[3], x[4], x[5]
    vqx, vqy, vqz = x[22], x[23], x[24]
    nvl = nx * vlx + ny * vly + nz * vlz
    nvq = nx * vqx + ny * vqy + nz * vqz
    nbar = (m_l * nvl + m_q * nvq) / m
    # v+ = v_bar + (I - P) v = v + (n . v_bar - n . v) n
    dl, dq = nbar - nvl, nbar - nvq
    x[3], x[4], x[5] = vlx + dl * nx, vly + dl * ny, vlz + dl * nz
    x[22], x[23], x[24] = vqx + dq * nx, vqy + dq * ny, vqz + dq * nz
    impulse = m_l * abs(dl)
    rel = nvq - nvl
    energy = 0.5 * m_l * m_q / m * (rel * rel)
    rx, ry, rz = -nx, -ny, -nz
    x[6], x[7], x[8] = rx, ry, rz
    wx, wy, wz = cross(rx, ry, rz, x[3] - x[22], x[4] - x[23], x[5] - x[24])
    x[9], x[10], x[11] = wx / l, wy / l, wz / l
    quad_slots_from_taut(x, l)
    return impulse, energy


# bisections of the step's fraction at which a slack cable reaches its length: 2^-48 of a step
# (2e-18 s at 1 ms), far below anything the contact's place or time could show
SNAP_BISECTIONS = 48


def snap_within_step(x0: np.ndarray, x: np.ndarray, u: np.ndarray, speed_cmd: np.ndarray,
                     wind: np.ndarray, p: np.ndarray, fp: np.ndarray, dt: float,
                     step: Callable[..., None], trial: np.ndarray) -> tuple[float, float]:
    """A slack step from x0 that ended with the distance past l (x, the bodies separating):
    the snap where it happened. The distance |p_l - p_q| is smooth along the free flight, so
    the step's fraction s at which it reaches l is found by bisection on the step itself
    (`step` over s dt from x0, the inputs held); there the jump map is applied (`snap_taut`,
    the quadrotor's correction to exactly l is of the bisection's size) and the rest of the
    step, (1 - s) dt, is flown taut. x gets the end of the step (the loop then restores the
    constraints); returns the impulse and the energy lost at the contact. Without this, the
    snap came at the step's end with the quadrotor pulled back by the overshoot (|n . dv| dt,
    millimetres): the energy lost depended on dt and the centre of mass jumped."""
    l = p[P_L]
    lo, hi = 0.0, 1.0
    for _ in range(SNAP_BISECTIONS):
        mid = 0.5 * (lo + hi)
        for j in range(x0.shape[0]):
            trial[j] = x0[j]
        step(trial, u, speed_cmd, wind, 1, p, fp, mid * dt)
        ex, ey, ez = trial[0] - trial[19], trial[1] - trial[20], trial[2] - trial[21]
        if math.sqrt(ex * ex + ey * ey + ez * ez) >= l:
            hi = mid
        else:
            lo = mid
    for j in range(x0.shape[0]):
        x[j] = x0[j]
    step(x, u, speed_cmd, wind, 1, p, fp, hi * dt)
    normalise_constraints(x)
    line_of_slack(x)
    impulse, energy = snap_taut(x, p)
    rest = dt - hi * dt
    if rest > 0.0:
        step(x, u, speed_cmd, wind, 0, p, fp, rest)
    return impulse, energy


def measure(view: np.ndarray, noise: np.ndarray, fp: np.ndarray, l_model: float,
            out: np.ndarray) -> None:
    """What the controller sees: the (delayed) true view (19 states + the quadrotor velocity)
    with white noise of the sensors' standard deviations: position and velocity added; the cable
    direction perturbed and renormalised; the attitude turned by the small rotation
    (noise * sigma) (q (x) (1, sigma n / 2), renormalised); the body rate added. The cable rate
    is not sensed: it is w = r x (v_l - v_q) / l from the measured velocities of the load and the
    quadrotor and the controller's cable length. Writes out (19 + 3)."""
    sp, sv, sd, sa, sr = (fp[FP_SIG_POS], fp[FP_SIG_VEL], fp[FP_SIG_DIR], fp[FP_SIG_ATT],
                          fp[FP_SIG_RATE])
    for j in range(3):
        out[j] = view[j] + sp * noise[j]
        out[3 + j] = view[3 + j] + sv * noise[3 + j]
        out[19 + j] = view[19 + j] + sv * noise[6 + j]
        out[16 + j] = view[16 + j] + sr * noise[15 + j]
    rx, ry, rz = view[6] + sd * noise[9], view[7] + sd * noise[10], view[8] + sd * noise[11]
    nr = math.sqrt(rx * rx + ry * ry + rz * rz)
    rx, ry, rz = rx / nr, ry / nr, rz / nr
    out[6], out[7], out[8] = rx, ry, rz
    wx, wy, wz = cross(rx, ry, rz, out[3] - out[19], out[4] - out[20], out[5] - out[21])
    out[9], out[10], out[11] = wx / l_model, wy / l_model, wz / l_model
    q0, q1, q2, q3 = view[12], view[13], view[14], view[15]
    ax, ay, az = 0.5 * sa * noise[12], 0.5 * sa * noise[13], 0.5 * sa * noise[14]
    # q (x) (1, a)
    p0 = q0 - (q1 * ax + q2 * ay + q3 * az)
    p1 = q1 + (q0 * ax + q2 * az - q3 * ay)
    p2 = q2 + (q0 * ay + q3 * ax - q1 * az)
    p3 = q3 + (q0 * az + q1 * ay - q2 * ax)
    nq = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3)
    out[12], out[13], out[14], out[15] = p0 / nq, p1 / nq, p2 / nq, p3 / nq
