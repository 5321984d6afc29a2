"""Paper Sec. II: the quadrotor with a cable-suspended load, as corrected by ERRATA.

State x (19 numbers, docs/layout.md): load position p_l (0:3), load velocity v_l (3:6), cable
direction r (6:9, unit, quadrotor -> load), cable angular velocity w (9:12, perpendicular to r),
attitude quaternion q (12:16, scalar first, body -> inertial), body rates Omega (16:19).

The plant is driven by the force the rotors really produce, F = T R(q) e3, and the torque tau^b;
the controller's force f^n is only a command. The per-step functions are written component by
component, the way slungcli/sim/_ckernel.c has them: that C port runs the loop, and these are its
reference and its fallback (tests check that both give the same numbers).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from slungcli.mission import Controller, Vehicle

N_STATE = 19
LOAD_POSITION, LOAD_VELOCITY = slice(0, 3), slice(3, 6)
CABLE_DIRECTION, CABLE_RATE = slice(6, 9), slice(9, 12)
ATTITUDE, BODY_RATE = slice(12, 16), slice(16, 19)

# Parameter vector p: vehicle, then controller (see `parameters`)
P_MQ, P_ML, P_L, P_G, P_JX, P_JY, P_JZ = range(7)
P_KP, P_KD = 7, 10  # three each
P_KW, P_ALPHA, P_KF, P_DELTA, P_KRATE, P_RDOT_DAMPING = range(13, 19)
N_PARAMS = 19
# State components smaller than this are set to exactly zero after each step (issue 8, C.1).
# Errors, w, the tilt and the body rates of a long hover decay exponentially; past ~1e-308 they
# become subnormal numbers, whose arithmetic is ~100x slower (a 3600 s hover took 15x the time
# of a 900 s one). Nothing physical is lost: a position, speed or angle of 1e-50 (m, m/s, rad)
# is 34 orders below the rounding (1e-16) of the order-1 values it acts with. Flushed, the loop
# comes to rest within ~100 x TINY_STATE of the exact equilibrium (corrections smaller than the
# threshold are flushed too: a dead band of ~1e-48), and the threshold is chosen for that band:
# the products of up to six such numbers inside a step (1e-288) are still normal numbers. With
# 1e-150 the band (1e-148) let products of three underflow, and the slowdown stayed.
TINY_STATE = 1e-50


@dataclass(frozen=True)
class Parameters:
    """The numbers the kernels need, as one float64 vector (the C kernel takes arrays)."""

    vector: np.ndarray

    @property
    def total_mass_kg(self) -> float:
        return float(self.vector[P_MQ] + self.vector[P_ML])


def parameters(vehicle: Vehicle, controller: Controller) -> Parameters:
    p = np.zeros(N_PARAMS)
    p[P_MQ], p[P_ML], p[P_L], p[P_G] = (vehicle.quad_mass_kg, vehicle.load_mass_kg,
                                        vehicle.cable_length_m, vehicle.gravity_mps2)
    p[P_JX:P_JZ + 1] = vehicle.inertia_kgm2
    p[P_KP:P_KP + 3] = controller.kp
    p[P_KD:P_KD + 3] = controller.kd
    p[P_KW], p[P_ALPHA], p[P_KF], p[P_DELTA], p[P_KRATE] = (
        controller.k_swing, controller.alpha, controller.k_f, controller.delta, controller.k_rate)
    p[P_RDOT_DAMPING] = 1.0 if controller.swing_damping == "rdot" else 0.0
    p.setflags(write=False)
    return Parameters(p)


def cross(ax: float, ay: float, az: float, bx: float, by: float, bz: float
          ) -> tuple[float, float, float]:
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


def body_z_axis(x: np.ndarray) -> tuple[float, float, float]:
    """R(q) e3: the thrust direction in the inertial frame."""
    q0, q1, q2, q3 = x[12], x[13], x[14], x[15]
    return (2.0 * (q1 * q3 + q0 * q2), 2.0 * (q2 * q3 - q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2))


def to_body(x: np.ndarray, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
    """R(q)^T v: an inertial vector in body axes (q* (x) v (x) q in the paper's notation)."""
    q0, q1, q2, q3 = x[12], x[13], x[14], x[15]
    bx = ((1.0 - 2.0 * (q2 * q2 + q3 * q3)) * vx + 2.0 * (q1 * q2 + q0 * q3) * vy
          + 2.0 * (q1 * q3 - q0 * q2) * vz)
    by = (2.0 * (q1 * q2 - q0 * q3) * vx + (1.0 - 2.0 * (q1 * q1 + q3 * q3)) * vy
          + 2.0 * (q2 * q3 + q0 * q1) * vz)
    bz = (2.0 * (q1 * q3 + q0 * q2) * vx + 2.0 * (q2 * q3 - q0 * q1) * vy
          + (1.0 - 2.0 * (q1 * q1 + q2 * q2)) * vz)
    return bx, by, bz


def cable_rate_squared(x: np.ndarray) -> float:
    """|r_dot|^2 with r_dot = w x r (7)."""
    rdx, rdy, rdz = cross(x[9], x[10], x[11], x[6], x[7], x[8])
    return rdx * rdx + rdy * rdy + rdz * rdz


def plant_derivative(x: np.ndarray, thrust_n: float, tau_x: float, tau_y: float, tau_z: float,
                     p: np.ndarray, dx: np.ndarray) -> None:
    """dx/dt of the 19 states under thrust T along body z and body torque tau; writes dx."""
    bx, by, bz = body_z_axis(x)
    # F = T R(q) e3
    taut_derivative(x, thrust_n * bx, thrust_n * by, thrust_n * bz, None, p, dx)
    attitude_derivative(x, tau_x, tau_y, tau_z, p, dx)


def taut_derivative(x: np.ndarray, Fx: float, Fy: float, Fz: float,
                    load_force: tuple[float, float, float] | None, p: np.ndarray,
                    dx: np.ndarray) -> None:
    """dx[0:12] of the taut cable: the force F on the quadrotor (thrust, and its drag where there
    is air) and, where given, a force F_l on the load (its drag), gravity on both; writes dx.

    With F_l: the tension t = (m_q r . F_l - m_l r . F + m_l m_q l |r_dot|^2) / m keeps the
    length (r . (a_l - a_q) = -l |r_dot|^2), so a_l = s r - g e3 + (F_l - (m_q / m)(r . F_l) r)
    / m_l and w_dot = -(r x F) / (m_q l) + (r x F_l) / (m_l l); F_l = 0 is the paper's (6)."""
    m_q, m_l, l, g = p[P_MQ], p[P_ML], p[P_L], p[P_G]
    m = m_q + m_l
    rx, ry, rz = x[6], x[7], x[8]
    wx, wy, wz = x[9], x[10], x[11]
    rdx, rdy, rdz = cross(wx, wy, wz, rx, ry, rz)  # (7) r_dot = w x r
    rdot2 = rdx * rdx + rdy * rdy + rdz * rdz
    # (6) m (a_l + g e3) = (r . F - m_q l |r_dot|^2) r
    s = (rx * Fx + ry * Fy + rz * Fz - m_q * l * rdot2) / m
    dx[0], dx[1], dx[2] = x[3], x[4], x[5]
    dx[3], dx[4], dx[5] = s * rx, s * ry, s * rz - g
    dx[6], dx[7], dx[8] = rdx, rdy, rdz
    # (6) m_q l w_dot = -r x F
    cx, cy, cz = cross(rx, ry, rz, Fx, Fy, Fz)
    k = -1.0 / (m_q * l)
    dx[9], dx[10], dx[11] = k * cx, k * cy, k * cz
    if load_force is not None:
        flx, fly, flz = load_force
        c = m_q / m * (rx * flx + ry * fly + rz * flz)
        dx[3] = dx[3] + (flx - c * rx) / m_l
        dx[4] = dx[4] + (fly - c * ry) / m_l
        dx[5] = dx[5] + (flz - c * rz) / m_l
        ex, ey, ez = cross(rx, ry, rz, flx, fly, flz)
        kl = 1.0 / (m_l * l)
        dx[9], dx[10], dx[11] = dx[9] + kl * ex, dx[10] + kl * ey, dx[11] + kl * ez


def attitude_derivative(x: np.ndarray, tau_x: float, tau_y: float, tau_z: float, p: np.ndarray,
                        dx: np.ndarray) -> None:
    """dx[12:19]: the attitude kinematics and the rigid body under the body torque tau."""
    # (8) q_dot = 1/2 q (x) (0, Omega)
    q0, q1, q2, q3 = x[12], x[13], x[14], x[15]
    ox, oy, oz = x[16], x[17], x[18]
    dx[12] = -0.5 * (q1 * ox + q2 * oy + q3 * oz)
    dx[13] = 0.5 * (q0 * ox + q2 * oz - q3 * oy)
    dx[14] = 0.5 * (q0 * oy + q3 * ox - q1 * oz)
    dx[15] = 0.5 * (q0 * oz + q1 * oy - q2 * ox)
    # (8) Omega_dot = J^-1 (tau - Omega x J Omega)
    jx, jy, jz = p[P_JX], p[P_JY], p[P_JZ]
    gx, gy, gz = cross(ox, oy, oz, jx * ox, jy * oy, jz * oz)
    dx[16], dx[17], dx[18] = (tau_x - gx) / jx, (tau_y - gy) / jy, (tau_z - gz) / jz


def cable_tension_n(x: np.ndarray, thrust_n: float, p: np.ndarray) -> float:
    """Tension, positive when taut (ERRATA): (m_l / m)(m_q l |r_dot|^2 - r . F)."""
    m_q, m_l, l = p[P_MQ], p[P_ML], p[P_L]
    bx, by, bz = body_z_axis(x)
    r_dot_F = thrust_n * (x[6] * bx + x[7] * by + x[8] * bz)
    return m_l / (m_q + m_l) * (m_q * l * cable_rate_squared(x) - r_dot_F)


def normalise_constraints(x: np.ndarray) -> None:
    """After a step: |r| = 1, |q| = 1, w perpendicular to r (the model holds only there); and
    components below TINY_STATE set to zero (they change |r|, |q| and w . r by < 1e-50)."""
    nr = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8])
    x[6], x[7], x[8] = x[6] / nr, x[7] / nr, x[8] / nr
    wr = x[9] * x[6] + x[10] * x[7] + x[11] * x[8]
    x[9], x[10], x[11] = x[9] - wr * x[6], x[10] - wr * x[7], x[11] - wr * x[8]
    nq = math.sqrt(x[12] * x[12] + x[13] * x[13] + x[14] * x[14] + x[15] * x[15])
    x[12], x[13], x[14], x[15] = x[12] / nq, x[13] / nq, x[14] / nq, x[15] / nq
    # then flush what has decayed to nothing before it turns subnormal (TINY_STATE); after the
    # normalisation, whose products (w . r) r could otherwise make subnormal components again
    for j in range(N_STATE):
        if abs(x[j]) < TINY_STATE:
            x[j] = 0.0


# ---------------------------------------------------------------------------------------------
# Derived quantities, vectorised over logged samples (numpy, not compiled)


def quad_position(x: np.ndarray, cable_length_m: float) -> np.ndarray:
    """p_q = p_l - l r (2), for states (n, 19)."""
    return x[:, 0:3] - cable_length_m * x[:, 6:9]


def quad_velocity(x: np.ndarray, cable_length_m: float) -> np.ndarray:
    """V_q = V_l - l r_dot (2)."""
    return x[:, 3:6] - cable_length_m * np.cross(x[:, 9:12], x[:, 6:9])


RAD_TO_DEG = 180.0 / math.pi  # math.degrees' factor; the C kernel has the same constant


def acos_deg(c: np.ndarray) -> np.ndarray:
    """degrees(acos(clip(c, -1, 1))) with the C library's acos, which the kernels use for the
    per-step extremes: numpy's vectorised arccos may differ from it in the last bit, and a sample
    must never exceed the extreme over the steps that include it. `kernel.acos_deg` is the
    compiled twin (one Python call per number costs ~2 ms for scenario 3's 24,000 samples)."""
    clipped = np.clip(np.asarray(c, dtype=float), -1.0, 1.0)
    return np.fromiter(map(math.acos, clipped.tolist()), float, count=clipped.shape[0]) * RAD_TO_DEG


def swing_angle_deg(r: np.ndarray, acos: Callable[[np.ndarray], np.ndarray] = acos_deg
                    ) -> np.ndarray:
    """Angle between r and -e3 (0 when hanging straight down)."""
    return acos(-r[:, 2])


def tilt_deg(q: np.ndarray, acos: Callable[[np.ndarray], np.ndarray] = acos_deg) -> np.ndarray:
    """Angle between body z and inertial z: acos(R33) = acos(1 - 2 (q1^2 + q2^2))."""
    return acos(1.0 - 2.0 * (q[:, 1] * q[:, 1] + q[:, 2] * q[:, 2]))


def initial_state_vector(load_position_m, load_velocity_mps, cable_direction,
                         cable_angular_velocity_radps, attitude, body_rate_radps
                         ) -> tuple[np.ndarray, float]:
    """The 19-state vector, normalised; also the part of w along r that was projected out."""
    x = np.concatenate([load_position_m, load_velocity_mps, cable_direction,
                        cable_angular_velocity_radps, attitude, body_rate_radps]).astype(float)
    r = x[6:9] / np.linalg.norm(x[6:9])
    along = float(x[9:12] @ r)
    x = np.ascontiguousarray(x)
    normalise_constraints(x)
    return x, along
