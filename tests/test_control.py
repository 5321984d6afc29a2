"""The controller of Sec. III in its ERRATA form: reactive force (9) and corrected (12),
saturation (14) corrected, attitude torque (13) corrected, thrust (15).

Expected values are written out here from ERRATA's formulas and from the physics (which way a
torque turns the vehicle), independently of slungcli/control.py; both the Python reference and
the compiled kernel are checked.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slungcli.mission import HoverReference, InitialState, load_mission_file, scenario_path
from slungcli.sim import control as ctl
from slungcli.sim import kernel, model
from slungcli.sim.closed_loop import run_loop
from slungcli.sim.model import N_STATE
from slungcli.sim.rk4 import rk4_step

# fast: `make test` runs these again with SLUNG_PURE_PYTHON=1 (the fallbacks)
pytestmark = pytest.mark.fallback

M_Q, M_L, L, G = 1.0, 0.146, 0.65, 9.81
J = (0.04352, 0.04352, 0.07072)
M = M_Q + M_L
# distinct gains per axis, so that k_px in place of k_py (the paper's typo in (12)) shows
KP, KD, K_W = (-1.75, -2.5, -4.0), (-1.5, -0.7, -3.0), -2.0
ALPHA, K_F, DELTA, K_RATE = 20.0, 1.0, 0.001, 0.933

CONTROLLERS = {"python": ctl.control, "kernel": kernel.control}


def params(swing_damping: str = "w", **changes: float) -> np.ndarray:
    values = {"kp": KP, "kd": KD, "k_w": K_W, "alpha": ALPHA, "k_f": K_F, "delta": DELTA,
              "k_rate": K_RATE, **changes}
    p = np.zeros(model.N_PARAMS)
    p[model.P_MQ], p[model.P_ML], p[model.P_L], p[model.P_G] = M_Q, M_L, L, G
    p[model.P_JX:model.P_JZ + 1] = J
    p[model.P_KP:model.P_KP + 3] = values["kp"]
    p[model.P_KD:model.P_KD + 3] = values["kd"]
    p[model.P_KW], p[model.P_ALPHA], p[model.P_KF] = values["k_w"], values["alpha"], values["k_f"]
    p[model.P_DELTA], p[model.P_KRATE] = values["delta"], values["k_rate"]
    p[model.P_RDOT_DAMPING] = 1.0 if swing_damping == "rdot" else 0.0
    return p


def state(p_l=(0.0, 0.0, 0.0), v_l=(0.0, 0.0, 0.0), r=(0.0, 0.0, -1.0), w=(0.0, 0.0, 0.0),
          q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.ascontiguousarray(np.concatenate([p_l, v_l, r, w, q, omega]), dtype=float)


def random_state(rng: np.random.Generator, max_swing_rad: float = math.pi) -> np.ndarray:
    theta, phi = rng.uniform(0.0, max_swing_rad), rng.uniform(0.0, 2 * math.pi)
    r = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                  -math.cos(theta)])
    w = rng.normal(size=3)
    w -= (w @ r) * r
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return state(rng.normal(size=3), rng.normal(size=3), r, w, q, rng.normal(size=3))


def run_control(controller, x: np.ndarray, ref: np.ndarray, p: np.ndarray) -> np.ndarray:
    u = np.zeros(ctl.N_CONTROL)
    controller(np.ascontiguousarray(x), np.ascontiguousarray(ref), p, u)
    return u


def errata_force(x: np.ndarray, ref: np.ndarray, swing_damping: str = "w") -> np.ndarray:
    """ERRATA's (9) and corrected (12), written out:
    f_x = m(k_w w_y + k_px x_e + k_dx x_e' + r1 g + x_d'') + r1 l m_q |r'|^2
    f_y = m(-k_w w_x + k_py y_e + k_dy y_e' + r2 g + y_d'') + r2 l m_q |r'|^2
    f_z = m(k_pz z_e + k_dz z_e' + g + z_d'') + r3 l m_q |r'|^2
    ("rdot" variant: -k_w r'_x and -k_w r'_y in place of the w terms)."""
    r, w = x[6:9], x[9:12]
    r_dot = np.cross(w, r)
    e, e_dot = x[0:3] - ref[0:3], x[3:6] - ref[3:6]
    if swing_damping == "w":
        damp = np.array([K_W * w[1], -K_W * w[0], 0.0])
    else:
        damp = np.array([-K_W * r_dot[0], -K_W * r_dot[1], 0.0])
    gravity = np.array([r[0] * G, r[1] * G, G])
    return (M * (damp + np.multiply(KP, e) + np.multiply(KD, e_dot) + gravity + ref[6:9])
            + r * L * M_Q * (r_dot @ r_dot))


def errata_saturation(f: np.ndarray, alpha: float = ALPHA, k_f: float = K_F,
                      delta: float = DELTA) -> np.ndarray:
    n = np.linalg.norm(f)
    return alpha * (1.0 - math.exp(-k_f * n)) * f / math.sqrt(n * n + delta * delta)


def rotation(q: np.ndarray) -> np.ndarray:
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


# ---------------------------------------------------------------------------------------------
# Hover


@pytest.mark.parametrize("controller", CONTROLLERS.values(), ids=CONTROLLERS.keys())
def test_hover_equilibrium_of_controller_and_plant(controller) -> None:
    """Load at rest hanging at the reference, level and still: thrust (m_q + m_l) g straight up,
    zero torque, tension m_l g, and the closed loop's derivative is zero."""
    p = params()
    point = np.array([3.0, -2.0, 5.0])
    x = state(p_l=point)
    ref = np.concatenate([point, np.zeros(6)])
    u = run_control(controller, x, ref, p)
    np.testing.assert_allclose(u[0:3], [0.0, 0.0, M * G], rtol=1e-15, atol=1e-15)
    assert u[6] == pytest.approx(M * G, rel=1e-15)  # (15) T = |f|
    assert u[3] == 0.0 and u[4] == 0.0 and 0.0 < u[5] < ALPHA  # f_sat straight up
    np.testing.assert_array_equal(u[7:10], 0.0)
    assert model.cable_tension_n(x, u[6], p) == pytest.approx(M_L * G, rel=1e-14)
    dx = np.ones(N_STATE)
    kernel.plant_derivative(x, u[6], u[7], u[8], u[9], p, dx)
    np.testing.assert_allclose(dx, 0.0, rtol=0, atol=1e-14)  # a_l = 0, w_dot = 0, ...


# ---------------------------------------------------------------------------------------------
# Reactive force (9), (12)


@pytest.mark.parametrize("swing_damping", ["w", "rdot"])
@pytest.mark.parametrize("controller", CONTROLLERS.values(), ids=CONTROLLERS.keys())
def test_whole_controller_matches_errata_at_random_states(controller, swing_damping) -> None:
    """f^n, f_sat, T = |f^n| and tau = e3 x R(q)^T f_sat - k_Omega Omega at random states and
    references (with velocity and acceleration feedforward)."""
    rng = np.random.default_rng(10)
    p = params(swing_damping)
    for _ in range(100):
        x = random_state(rng)
        ref = rng.normal(size=9)
        u = run_control(controller, x, ref, p)
        f = errata_force(x, ref, swing_damping)
        np.testing.assert_allclose(u[0:3], f, rtol=1e-13, atol=1e-12)
        f_sat = errata_saturation(f)
        np.testing.assert_allclose(u[3:6], f_sat, rtol=1e-13, atol=1e-13)
        assert u[6] == pytest.approx(np.linalg.norm(f), rel=1e-14)
        f_body = rotation(x[12:16]).T @ f_sat
        tau = np.cross([0.0, 0.0, 1.0], f_body) - K_RATE * x[16:19]
        np.testing.assert_allclose(u[7:10], tau, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("controller", CONTROLLERS.values(), ids=CONTROLLERS.keys())
def test_swing_damping_has_the_same_sign_in_both_planes(controller) -> None:
    """Near hanging, the damping part of f is -m k_w r_dot horizontally in both planes: a force
    along the load's swing velocity (k_w < 0). In the yz plane w_x = +phi_dot, so the printed
    eq. (12) (+k_w w_x) would point the other way and pump the swing (ERRATA)."""
    p = params()
    ref = np.zeros(9)
    f0 = run_control(controller, state(), ref, p)[0:3]
    for w in ([0.3, 0.0, 0.0], [0.0, 0.3, 0.0], [0.2, -0.1, 0.0]):
        x = state(w=w)
        r_dot = np.cross(w, [0.0, 0.0, -1.0])
        df = run_control(controller, x, ref, p)[0:3] - f0
        np.testing.assert_allclose(df[0:2], -M * K_W * r_dot[0:2], rtol=1e-12, atol=1e-15)
        assert df[0:2] @ r_dot[0:2] > 0  # along the swing velocity
    # the yz-plane case alone: w_x > 0 swings the load toward +y; f_y must be positive
    fy = run_control(controller, state(w=[0.3, 0.0, 0.0]), ref, p)[1]
    assert fy == pytest.approx(-M * K_W * 0.3, rel=1e-12) and fy > 0


# ---------------------------------------------------------------------------------------------
# Saturation (14)


def test_saturation_is_bounded_and_keeps_direction() -> None:
    """Property over random f (|f| from 1e-9 to 1e100 N) and random alpha, k_f, Delta:
    |f_sat| < alpha (to rounding), f_sat along f, not against it (the printed
    alpha (1 - e^{+k_f |f|}) is negative and unbounded)."""
    rng = np.random.default_rng(11)
    for _ in range(3000):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        f = direction * 10.0 ** rng.uniform(-9.0, 100.0)
        alpha, k_f = 10 ** rng.uniform(-1, 3.5), 10 ** rng.uniform(-2, 1)
        delta = 10 ** rng.uniform(-4, 0)
        p = params(alpha=alpha, k_f=k_f, delta=delta)
        s = np.array(ctl.saturate(*f, p))
        size = np.linalg.norm(s)
        assert size <= alpha * (1.0 + 1e-15)
        assert size > 0.0
        # same direction: unit vectors agree
        np.testing.assert_allclose(s / size, direction, rtol=0, atol=1e-14)


def test_saturation_is_increasing_and_tends_to_alpha() -> None:
    p = params()
    sizes = [np.linalg.norm(ctl.saturate(0.0, n, 0.0, p)) for n in np.logspace(-6, 6, 200)]
    assert np.all(np.diff(sizes) >= -1e-15 * ALPHA)  # non-decreasing, to rounding
    assert sizes[-1] == pytest.approx(ALPHA, rel=1e-15)
    assert sizes[0] < 1e-7  # alpha k_f |f|^2 / Delta = 2e-8 at |f| = 1e-6


def test_saturation_for_small_forces() -> None:
    """1 - e^{-k_f |f|} = k_f |f| (1 + O(k_f |f|)): f_sat ~ alpha k_f f |f| / sqrt(|f|^2 + Delta^2)
    (which for |f| << Delta is a gain alpha k_f |f| / Delta, zero at f = 0)."""
    rng = np.random.default_rng(12)
    p = params()
    for size in np.logspace(-8, -3, 30):
        d = rng.normal(size=3)
        f = d / np.linalg.norm(d) * size
        s = np.array(ctl.saturate(*f, p))
        approx = ALPHA * K_F * f * size / math.sqrt(size**2 + DELTA**2)
        np.testing.assert_allclose(s, approx, rtol=K_F * size, atol=0)
    assert ctl.saturate(0.0, 0.0, 0.0, p) == (0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# Torque (13)


def body_z_after(x: np.ndarray, tau: np.ndarray, seconds: float = 0.05) -> np.ndarray:
    """Body z in the inertial frame after holding the torque `tau` (no thrust) for `seconds`."""
    p = params()
    u = np.zeros(ctl.N_CONTROL)
    u[7:10] = tau
    work = [np.zeros(N_STATE) for _ in range(5)]
    x = x.copy()
    for _ in range(round(seconds / 1e-3)):
        rk4_step(x, u, p, 1e-3, *work)
    return rotation(x[12:16])[:, 2]


@pytest.mark.parametrize("controller", CONTROLLERS.values(), ids=CONTROLLERS.keys())
def test_torque_turns_body_z_toward_the_desired_force(controller) -> None:
    """At level attitude, a desired force tilted toward +x gives positive torque about body y,
    and the plant's attitude dynamics then turn body z toward +x. Same for any horizontal
    direction (the printed minus sign of (13) turns the vehicle away)."""
    p = params()
    x = state()
    ref = np.zeros(9)
    ref[0] = 0.2  # the reference 0.2 m on the +x side of the load: f tilts toward +x
    u = run_control(controller, x, ref, p)
    assert u[0] > 0 and u[2] > 0
    assert u[8] > 0  # about body y
    assert u[7] == pytest.approx(0.0, abs=1e-15)
    b3 = body_z_after(x, u[7:10])
    assert b3[0] > 1e-3 and abs(b3[1]) < 1e-12
    rng = np.random.default_rng(13)
    for _ in range(10):
        heading = rng.uniform(0, 2 * math.pi)
        d = np.array([math.cos(heading), math.sin(heading)])
        ref = np.zeros(9)
        ref[0:2] = 0.3 * d  # the reference beside the load: f tilts toward d
        u = run_control(controller, x, ref, p)
        f_h = u[0:2] / np.linalg.norm(u[0:2])  # not quite d: the x and y gains differ
        assert f_h @ d > 0.5
        b3 = body_z_after(x, u[7:10])
        assert b3[0:2] @ f_h > 1e-3
        assert abs(b3[0] * f_h[1] - b3[1] * f_h[0]) < 1e-12  # toward f, not sideways


@pytest.mark.parametrize("controller", CONTROLLERS.values(), ids=CONTROLLERS.keys())
def test_torque_levels_a_tilted_vehicle(controller) -> None:
    """Tilted by 0.3 rad about an arbitrary horizontal axis, with the load at the reference and
    an upward demand: the torque reduces the tilt."""
    p = params()
    for axis_angle in (0.0, 1.0, 2.5, 4.0):
        axis = np.array([math.cos(axis_angle), math.sin(axis_angle), 0.0])
        q = np.concatenate([[math.cos(0.15)], math.sin(0.15) * axis])
        x = state(q=q)
        u = run_control(controller, x, np.zeros(9), p)
        b3_before = rotation(q)[:, 2]
        b3 = body_z_after(x, u[7:10])
        assert b3[2] > b3_before[2] + 1e-3


def test_closed_loop_returns_level_from_a_tilted_start() -> None:
    """Scenario 3's controller at hover, starting 30 deg tilted about (1, 1, 0): level again
    (tilt below 0.05 deg) and the load back at the reference within 10 s."""
    m = load_mission_file(scenario_path(3))
    half = math.radians(30.0) / 2
    axis = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    q = (math.cos(half), *(math.sin(half) * axis))
    m = dataclasses.replace(m, reference=HoverReference((0.0, 0.0, 1.0)),
                            initial_state=InitialState((0.0, 0.0, 1.0), attitude=q),
                            sim=dataclasses.replace(m.sim, duration_s=10.0))
    result = run_loop(m)
    rec = result.record
    assert result.status == "ok"
    assert rec.tilt_deg[0] == pytest.approx(30.0, abs=1e-9)
    assert rec.tilt_deg[rec.time_s <= 0.15].min() < 5.0  # it turns back at once
    assert rec.tilt_deg[rec.time_s >= 0.1].max() < 15.0  # and does not tip over
    assert rec.tilt_deg[rec.time_s >= 2.0].max() < 2.0
    assert rec.tilt_deg[-1] < 0.05
    assert np.abs(rec.load_position_error_m[-1]).max() < 2e-3
