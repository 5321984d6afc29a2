"""Issue 17 B.2: the rotors' drag (RotorPy's H-force and induced inflow) against RotorPy's formula.

RotorPy (spencerfolk/rotorpy, vehicles/multirotor.py, `Multirotor.compute_body_wrench` and
`_s_dot_fn`) is written out again here in its own form, numpy matrices and scalar-last
quaternions, with aero on and its translational lift and flapping off (k_h = k_flap = 0): per
rotor the local airspeed v_i = R^T (v - w) + Omega x r_i, the rotor drag H_i = -w_i diag(k_d, k_d,
k_z) v_i at the hub, the moment sum r_i x (T_i + H_i), the parasitic drag -|v_a| diag(c_D) v_a.
slung's free-flying quadrotor (a slack cable: the load does not touch it) is compared with it,
instantaneously and open loop over 3 s of rotor commands. Vehicle: RotorPy's hummingbird
(realism.md).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

import slungcli as slung
from slungcli.sim.flight import N_FLIGHT_STATE
from slungcli.sim.flight_plant import flight_derivative
from slungcli.sim.flight_setup import flight_parameters
from slungcli.sim.model import parameters
from slungcli.sim.rk4 import flight_rk4_stepper

MASS, INERTIA, ARM = 0.5, np.array([3.65e-3, 3.68e-3, 7.03e-3]), 0.17
K_ETA, K_M, TAU_M, W_MAX = 5.57e-6, 1.36e-7, 0.005, 1500.0
C_D = np.array([0.5e-2, 0.5e-2, 1e-2])
K_D, K_Z = 1.19e-4, 2.32e-4
G = 9.81
WIND = np.array([3.0, -1.0, 0.5])
# slung's rotors (sim/rotors.py): x layout at 45, 135, 225, 315 deg; yaw reaction +k_m w^2 on
# rotors 0 and 2, -k_m w^2 on 1 and 3
ANGLES = np.radians([45.0, 135.0, 225.0, 315.0])
ROTOR_POS = ARM * np.column_stack([np.cos(ANGLES), np.sin(ANGLES), np.zeros(4)])
ROTOR_DIR = np.array([1.0, -1.0, 1.0, -1.0])


def _hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotorpy_wrench(omega: np.ndarray, speeds: np.ndarray, airspeed_body: np.ndarray,
                   k_d: float, k_z: float) -> tuple[np.ndarray, np.ndarray]:
    """RotorPy's compute_body_wrench (aero on, k_h = k_flap = 0): (F, M) in body axes."""
    local = airspeed_body[:, np.newaxis] + _hat(omega) @ ROTOR_POS.T
    T = np.array([0.0, 0.0, K_ETA])[:, np.newaxis] * speeds**2
    D = -np.linalg.norm(airspeed_body) * np.diag(C_D) @ airspeed_body
    H = -speeds * (np.diag([k_d, k_d, k_z]) @ local)
    M_force = np.sum(np.cross(ROTOR_POS, (T + H).T), axis=0)
    M_yaw = ROTOR_DIR * (np.array([0.0, 0.0, K_M])[:, np.newaxis] * speeds**2)
    return np.sum(T + H, axis=1) + D, M_force + np.sum(M_yaw, axis=1)


def rotorpy_s_dot(s: np.ndarray, cmd: np.ndarray, k_d: float, k_z: float) -> np.ndarray:
    """RotorPy's _s_dot_fn: s = [x (3), v (3), q (i, j, k, w), Omega (3), rotor speeds (4)]."""
    v, q, omega, speeds = s[3:6], s[6:10], s[10:13], s[13:17]
    R = Rotation.from_quat(q).as_matrix()
    F, M = rotorpy_wrench(omega, speeds, R.T @ (v - WIND), k_d, k_z)
    J = np.diag(INERTIA)
    q0, q1, q2, q3 = q
    Gq = np.array([[q3, q2, -q1, -q0], [-q2, q3, q0, -q1], [q1, -q0, q3, -q2]])
    out = np.zeros(17)
    out[0:3] = v
    out[3:6] = (np.array([0.0, 0.0, -MASS * G]) + R @ F) / MASS
    out[6:10] = 0.5 * Gq.T @ omega
    out[10:13] = np.linalg.solve(J, M - np.cross(omega, J @ omega))
    out[13:17] = (cmd - speeds) / TAU_M
    return out


def _mission(k_d: float, k_z: float) -> slung.Mission:
    return slung.scenario(3).with_values({
        "cable.model": "hybrid", "vehicle.quad_mass_kg": MASS,
        "vehicle.inertia_kgm2": INERTIA.tolist(),
        "vehicle.rotors": {"layout": "x", "arm_length_m": ARM, "thrust_coefficient": K_ETA,
                           "torque_coefficient": K_M, "min_speed_radps": 0.0,
                           "max_speed_radps": W_MAX, "time_constant_s": TAU_M,
                           "drag_coefficient": k_d, "inflow_coefficient": k_z},
        "vehicle.drag": {"quad_coefficients": C_D.tolist()},
        "reference": {"kind": "hover", "position_m": [0.0, 0.0, 0.0]}})


def _slung_state(s: np.ndarray) -> np.ndarray:
    """slung's 29 states of RotorPy's s: the quadrotor's slots, the load far below (slack)."""
    x = np.zeros(N_FLIGHT_STATE)
    x[19:22], x[22:25] = s[0:3], s[3:6]
    x[12], x[13:16] = s[9], s[6:9]  # scalar first
    x[16:19] = s[10:13]
    x[25:29] = s[13:17]
    x[0:3] = s[0:3] + np.array([0.0, 0.0, -0.5])
    x[6:9] = [0.0, 0.0, -1.0]
    return x


@pytest.mark.parametrize("k_d, k_z", [(K_D, K_Z), (K_D, 0.0), (0.0, K_Z)])
def test_the_quadrotors_accelerations_are_rotorpys_at_random_states(k_d, k_z):
    """At 50 random states (attitude, body rates up to 3 rad/s, velocities up to 5 m/s in a
    wind, rotor speeds around hover), slung's free quadrotor has RotorPy's linear and angular
    accelerations to 1e-12 relative; and without these terms the rotor drag's share (~1 m/s^2
    at 5 m/s) would fail that by far."""
    m = _mission(k_d, k_z)
    fp, p = flight_parameters(m), parameters(m.vehicle, m.controller).vector
    wind6 = np.tile(WIND, 2)
    rng = np.random.default_rng(7)
    dx = np.zeros(N_FLIGHT_STATE)
    share = 0.0
    for _ in range(50):
        q = Rotation.random(random_state=rng).as_quat()
        if q[3] < 0:
            q = -q
        s = np.concatenate([rng.normal(size=3), rng.uniform(-5, 5, 3), q,
                            rng.uniform(-3, 3, 3), rng.uniform(700, 1100, 4)])
        want = rotorpy_s_dot(s, s[13:17], k_d, k_z)
        x = _slung_state(s)
        flight_derivative(x, np.zeros(10), s[13:17], wind6, 1, p, fp, dx)
        np.testing.assert_allclose(dx[22:25], want[3:6], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(dx[16:19], want[10:13], rtol=1e-12, atol=1e-10)
        without = rotorpy_s_dot(s, s[13:17], 0.0, 0.0)
        share = max(share, float(np.abs(want[3:6] - without[3:6]).max()))
    assert share > 0.3


def _commands(t: float) -> np.ndarray:
    """Open-loop rotor commands, piecewise constant: hover, a roll-pitch-yaw doublet (+, -, +:
    the vehicle tilts and comes back near level), a climb, then hover speeds again; in the wind
    the airspeed is a few m/s throughout."""
    hover = np.sqrt(MASS * G / (4.0 * K_ETA))
    doublet = np.array([3.0, 1.0, -3.0, -1.5])
    if t < 0.5:
        return np.full(4, hover)
    if t < 0.8:
        return hover + doublet
    if t < 1.4:
        return hover - doublet
    if t < 1.7:
        return hover + doublet
    if t < 2.2:
        return np.full(4, hover + 8.0)
    return np.full(4, hover)


SEGMENTS = (0.0, 0.5, 0.8, 1.4, 1.7, 2.2, 3.0)


def _open_loop(k_d: float, k_z: float, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """The quadrotor's position every 0.1 s over 3 s of `_commands`: slung's RK4 step (the
    loop's, sim/rk4.py, commands held per step) and RotorPy's model under scipy's DOP853
    (rtol 1e-12) over each constant-command segment."""
    m = _mission(k_d, k_z)
    fp, p = flight_parameters(m), parameters(m.vehicle, m.controller).vector
    wind6 = np.tile(WIND, 2)
    hover = np.sqrt(MASS * G / (4.0 * K_ETA))
    s = np.concatenate([np.zeros(3), np.zeros(3), [0.0, 0.0, 0.0, 1.0], np.zeros(3),
                        np.full(4, hover)])
    x = _slung_state(s)
    step = flight_rk4_stepper()
    n, every = round(SEGMENTS[-1] / dt), round(0.1 / dt)
    ours = []
    for i in range(n):
        step(x, np.zeros(10), _commands((i + 0.5) * dt), wind6, 1, p, fp, dt)
        x[12:16] /= np.linalg.norm(x[12:16])  # as the loop's normalise_constraints
        if (i + 1) % every == 0:
            ours.append(x[19:22].copy())
    theirs = []
    for a, b in itertools.pairwise(SEGMENTS):
        cmd = _commands(0.5 * (a + b))
        t_eval = [min(k * 0.1, b) for k in range(round(a / 0.1) + 1, round(b / 0.1) + 1)]
        sol = solve_ivp(lambda _t, y, c=cmd: rotorpy_s_dot(y, c, k_d, k_z), (a, b), s,
                        method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t_eval)
        theirs.extend(sol.y[0:3].T)
        s = sol.y[:, -1]
    return np.array(ours), np.array(theirs)


def test_open_loop_over_3_s_the_quadrotor_flies_rotorpys_path_with_rotor_drag():
    """3 s of open-loop commands (a doublet and a climb) in a 3.2 m/s wind: slung's position
    every 0.1 s is RotorPy's (k_d, k_z on) to 1e-6 m (measured 6e-9 m; 1e-8 m without the
    rotor drag, where issue 17's independent check reached 2.8e-4 m), while the rotor drag moves
    the vehicle by metres over the 3 s (4.2 m): a missing or mis-signed term, a moment from the
    wrong hub or a wrong frame fails by orders of magnitude."""
    ours, theirs = _open_loop(K_D, K_Z)
    assert ours.shape == theirs.shape == (30, 3)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6)
    without, _ = _open_loop(0.0, 0.0)
    assert np.abs(without - ours).max() > 1.0


def test_slung_checks_linearisation_has_the_rotor_drags_damping():
    """`slung check`'s plant (stability_flight.linearise) at hover: the rotor drag adds, to the
    load's vertical velocity, -4 w_h k_z / (m_q + m_l) (the four hubs move with the vehicle; the
    taut cable carries the force to the load), to the roll rate -2 w_h k_z d^2 / J_x (the hubs
    at +-d sin 45 deg move along z with Omega_x) and to the yaw rate -4 w_h k_d d^2 / J_z (all
    four hubs move in-plane at Omega_z d), w_h the hover speed; nothing else of those rows."""
    from slungcli.sim import stability
    from slungcli.sim.stability_flight import linearise

    chart = (stability._full_state, stability._reduced_derivative)
    point = np.zeros(3)
    A_on, *_rest, v_on = linearise(_mission(K_D, K_Z), point, chart)
    A_off, *_rest, v_off = linearise(_mission(0.0, 0.0), point, chart)
    np.testing.assert_array_equal(v_on, v_off)
    m = _mission(K_D, K_Z)
    w_h = float(v_on.mean())
    total = m.vehicle.quad_mass_kg + m.vehicle.load_mass_kg
    assert w_h == pytest.approx(np.sqrt(total * G / (4.0 * K_ETA)), rel=1e-12)
    diff = A_on - A_off
    expected = np.zeros_like(diff)
    expected[5, 5] = -4.0 * w_h * K_Z / total
    expected[12, 12] = -2.0 * w_h * K_Z * ARM**2 / INERTIA[0]
    expected[13, 13] = -2.0 * w_h * K_Z * ARM**2 / INERTIA[1]
    expected[14, 14] = -4.0 * w_h * K_D * ARM**2 / INERTIA[2]
    for row in (5, 12, 13, 14):
        np.testing.assert_allclose(diff[row], expected[row], rtol=0,
                                   atol=1e-6 * abs(expected[row, row]))
    assert abs(expected[5, 5]) > 0.4 and abs(expected[12, 12]) > 1.0
