"""Issue 19's physics against independent results: a cable of varying length (a two-body model
with a Lagrange multiplier, the steady pay-out's tension, the adiabatic invariant of a pendulum
of slowly varying length), the touchdown, Coulomb friction on the ground, the release; and the
compiled kernel against its Python reference with the winch and the delivery on."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slungcli.sim import kernel
from slungcli.sim.closed_loop import run_loop as simulate
from slungcli.sim.flight import (
    FP_DRAG,
    FP_FRICTION,
    FP_LOAD_DRAG,
    FP_STEP_S,
    FP_WINCH,
    FP_WINCH_ACCEL,
    FP_WINCH_TAU,
    N_FLIGHT_STATE,
    N_FP,
)
from slungcli.sim.model import N_PARAMS, P_G, P_JX, P_JY, P_JZ, P_L, P_ML, P_MQ, cross
from slungcli.sim.winch import (
    MODE_GROUND,
    moving_taut_derivative,
    moving_tension_n,
    winch_flight_derivative,
)

REPO = Path(__file__).resolve().parents[1]
G = 9.81


def _p(m_q: float, m_l: float, l: float = 1.0) -> np.ndarray:
    p = np.zeros(N_PARAMS)
    p[P_MQ], p[P_ML], p[P_L], p[P_G] = m_q, m_l, l, G
    p[P_JX], p[P_JY], p[P_JZ] = 0.01, 0.01, 0.02
    return p


# ---------------------------------------------------------------------------------------------
# 1. the moving constraint against a two-body model with a Lagrange multiplier


def _length(t: float) -> tuple[float, float, float]:
    """l(t) reeled in and out: 1.5 + 0.4 sin(1.3 t) (0.52 m/s at most), l', l''."""
    return (1.5 + 0.4 * math.sin(1.3 * t), 0.52 * math.cos(1.3 * t),
            -0.676 * math.sin(1.3 * t))


def _force(t: float, m: float) -> tuple[float, float, float]:
    """A thrust that carries both bodies and pushes the quadrotor about (swings to ~30 deg)."""
    return 0.8 * math.sin(2.0 * t), 0.5 * math.cos(1.7 * t), m * G + 0.3 * math.sin(3.0 * t)


def test_the_moving_constraint_agrees_with_a_lagrange_multiplier_model() -> None:
    """p_l of the load-centric model (r, w, l(t)) and of the two bodies in Cartesian coordinates
    with the constraint |p_l - p_q|^2 = l(t)^2 held by a multiplier (its second derivative
    solved for lambda): the same to 1e-8 m over 5 s of reeling in and out, swinging to 30 deg."""
    m_q, m_l = 1.0, 0.5
    m = m_q + m_l
    p = _p(m_q, m_l)
    r0 = np.array([math.sin(math.radians(30.0)), 0.0, -math.cos(math.radians(30.0))])
    w0 = np.array([0.0, 0.8, 0.0])  # perpendicular to r0
    x = np.zeros(N_FLIGHT_STATE)
    dx = np.zeros(N_FLIGHT_STATE)

    def model(t, y):
        x[0:12] = y
        l, ld, ldd = _length(t)
        moving_taut_derivative(x, *_force(t, m), None, p, l, ld, ldd, dx)
        return dx[0:12].copy()

    def lagrange(t, y):
        pl, vl, pq, vq = y[0:3], y[3:6], y[6:9], y[9:12]
        l, ld, ldd = _length(t)
        F = np.array(_force(t, m))
        d, dd = pl - pq, vl - vq
        # (d . d)'' = 2 (l l')': d . d'' = l l'' + l'^2 - |d'|^2, with
        # d'' = -lambda d (1/m_l + 1/m_q) - F / m_q (gravity acts on both alike)
        lam = ((dd @ dd - l * ldd - ld * ld - d @ F / m_q)
               / ((d @ d) * (1.0 / m_l + 1.0 / m_q)))
        al = -G * np.array([0, 0, 1.0]) - lam * d / m_l
        aq = (F - m_q * G * np.array([0, 0, 1.0]) + lam * d) / m_q
        return np.concatenate([vl, al, vq, aq])

    l0, ld0, _ = _length(0.0)
    y_model = np.concatenate([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], r0, w0])
    vq0 = -ld0 * r0 - l0 * np.array(cross(*w0, *r0))
    y_lagrange = np.concatenate([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], -l0 * r0, vq0])
    t_eval = np.linspace(0.0, 5.0, 501)
    kw = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-13, "t_eval": t_eval}
    a = solve_ivp(model, (0.0, 5.0), y_model, **kw)
    b = solve_ivp(lagrange, (0.0, 5.0), y_lagrange, **kw)
    assert a.success and b.success
    error = np.max(np.linalg.norm(a.y[0:3] - b.y[0:3], axis=0))
    assert error < 1e-8, error
    # and it did what it says: swings to 30 deg, the length in and out
    swing = np.degrees(np.arccos(np.clip(-a.y[8], -1, 1)))
    assert swing.max() >= 29.9
    # the fixed-length model (no l'' or Coriolis terms) is far off: the test can fail
    def fixed(t, y):
        x[0:12] = y
        moving_taut_derivative(x, *_force(t, m), None, p, _length(t)[0], 0.0, 0.0, dx)
        return dx[0:12].copy()

    c = solve_ivp(fixed, (0.0, 5.0), y_model, **kw)
    assert np.max(np.linalg.norm(c.y[0:3] - b.y[0:3], axis=0)) > 1e-2


# ---------------------------------------------------------------------------------------------
# 2. the tension of a steady pay-out


@pytest.mark.parametrize("ldd", [0.0, 0.5, -0.5])
def test_the_tension_of_a_pay_out_from_a_still_quadrotor_is_m_l_times_g_minus_l_ddot(ldd):
    """The load hanging straight down, the quadrotor still (its thrust carries its weight and
    the tension), the winch paying out at 0.5 m/s with l'' = ldd: T = m_l (g - l''), and the
    quadrotor's acceleration from the model is zero."""
    m_q, m_l, l, ld = 2.3, 1.0, 3.0, 0.5
    p = _p(m_q, m_l)
    x = np.zeros(N_FLIGHT_STATE)
    x[6:9] = (0.0, 0.0, -1.0)
    x[3:6] = (0.0, 0.0, -ld)  # the load goes down with the cable
    expected = m_l * (G - ldd)
    Fz = m_q * G + expected  # what holds the quadrotor still against the tension
    t = moving_tension_n(x, 0.0, 0.0, Fz, None, p, l, ldd)
    assert abs(t - expected) < 1e-9
    dx = np.zeros(N_FLIGHT_STATE)
    moving_taut_derivative(x, 0.0, 0.0, Fz, None, p, l, ld, ldd, dx)
    # a_q = a_l - l'' r - 2 l' (w x r) - l (w' x r) - l w x (w x r), with w = w' = 0
    a_q = dx[3:6] - ldd * x[6:9]
    assert np.max(np.abs(a_q)) < 1e-12
    assert abs(dx[5] - (-ldd)) < 1e-12  # the load accelerates down with the cable


# ---------------------------------------------------------------------------------------------
# 3. the adiabatic invariant


def test_a_slowly_reeled_in_swing_grows_as_l_to_the_minus_three_quarters() -> None:
    """A 2 deg swing on 2 m reeled in to 1 m at 1 cm/s (100 s, 40 to 56 periods), the
    quadrotor held (its mass 1e7 kg under its own weight), no damping: the amplitude grows as
    l^(-3/4) (E / omega of a pendulum of slowly varying length is invariant) within 2 %."""
    m_q, m_l = 1e7, 0.5
    p = _p(m_q, m_l)
    fp = np.zeros(N_FP)
    fp[FP_WINCH], fp[FP_WINCH_ACCEL], fp[FP_WINCH_TAU] = 1.0, 1.0, 0.1
    rate, l0, duration = -0.01, 2.0, 100.0
    x = np.zeros(N_FLIGHT_STATE)
    x[12] = 1.0  # level
    u = np.zeros(10)
    u[6] = m_q * G  # the quadrotor's weight; the tension's pull on it is 1e-7 g
    dx = np.zeros(N_FLIGHT_STATE)
    wind, speed_cmd = np.zeros(6), np.zeros(4)

    def f(t, y):
        x[0:12], x[29], x[30], x[31] = y[0:12], y[12], y[13], rate
        winch_flight_derivative(x, u, speed_cmd, wind, 0, p, fp, dx)
        return np.concatenate([dx[0:12], dx[29:31]])

    th = math.radians(2.0)
    r0 = np.array([math.sin(th), 0.0, -math.cos(th)])
    y0 = np.concatenate([l0 * r0, rate * r0, r0,
                         [0.0, 0.0, 0.0], [l0, rate]])
    t = np.arange(0.0, duration, 0.005)
    sol = solve_ivp(f, (0.0, duration), y0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t)
    assert sol.success
    theta = np.arcsin(sol.y[6])  # r_x = sin(theta) in the xz-plane
    length = sol.y[12]
    period0, period1 = 2 * math.pi * math.sqrt(l0 / G), 2 * math.pi * math.sqrt(1.0 / G)
    first = t < 2 * period0
    last = t > duration - 2 * period1
    ratio = np.max(np.abs(theta[last])) / np.max(np.abs(theta[first]))
    expected = (np.mean(length[last]) / np.mean(length[first])) ** -0.75
    assert expected > 1.6  # the swing really grows
    assert abs(ratio / expected - 1.0) < 0.02, (ratio, expected)


# ---------------------------------------------------------------------------------------------
# 4. friction on the ground


def _slide(pull_fraction: float, mu: float = 0.5, seconds: float = 1.0) -> np.ndarray:
    """A resting load (1 kg) pulled sideways by pull_fraction * mu m_l g (its drag in a wind
    along x: k w^2), stepped with RK4 in MODE_GROUND for `seconds`; its position."""
    m_l = 1.0
    p = _p(2.0, m_l)
    fp = np.zeros(N_FP)
    fp[FP_WINCH], fp[FP_WINCH_ACCEL], fp[FP_WINCH_TAU] = 1.0, 1.0, 0.1
    fp[FP_FRICTION], fp[FP_STEP_S] = mu, 1e-3
    fp[FP_DRAG], fp[FP_LOAD_DRAG] = 1.0, 0.1
    wind = np.zeros(6)
    wind[3] = math.sqrt(pull_fraction * mu * m_l * G / fp[FP_LOAD_DRAG])
    x = np.zeros(N_FLIGHT_STATE)
    x[12], x[19:22], x[8], x[29] = 1.0, (0.0, 0.0, 5.0), -1.0, 5.0
    u = np.zeros(10)
    u[6] = 2.0 * G
    dt, k = 1e-3, [np.zeros(N_FLIGHT_STATE) for _ in range(4)]
    for _ in range(round(seconds / dt)):
        winch_flight_derivative(x, u, np.zeros(4), wind, MODE_GROUND, p, fp, k[0])
        x1 = x + 0.5 * dt * k[0]
        winch_flight_derivative(x1, u, np.zeros(4), wind, MODE_GROUND, p, fp, k[1])
        x2 = x + 0.5 * dt * k[1]
        winch_flight_derivative(x2, u, np.zeros(4), wind, MODE_GROUND, p, fp, k[2])
        x3 = x + dt * k[2]
        winch_flight_derivative(x3, u, np.zeros(4), wind, MODE_GROUND, p, fp, k[3])
        x = x + dt / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
    return x


def test_friction_holds_a_resting_load_below_mu_m_g_and_lets_it_slide_above() -> None:
    held = _slide(0.95)
    assert held[0] == 0.0 and held[1] == 0.0 and held[3] == 0.0
    # above: it slides with a = (pull - mu N) / m_l; the drag falls as it speeds up
    slid = _slide(1.2)
    assert slid[2] == 0.0 and slid[5] == 0.0  # on the ground
    a0 = 0.2 * 0.5 * G  # the excess force over m_l at rest
    assert 0.3 * a0 < slid[0] < 0.5 * a0 + 1e-9  # below 1/2 a0 t^2 (the drag drops)
    assert slid[3] > 0.0


# ---------------------------------------------------------------------------------------------
# 5. the delivery in the closed loop: touchdown, release


HOVER_DELIVERY = {
    "name": "hover-delivery",
    "vehicle": {"quad_mass_kg": 2.3, "load_mass_kg": 1.0, "cable_length_m": 2.0,
                "inertia_kgm2": [0.03, 0.03, 0.06],
                "winch": {"min_length_m": 0.3, "max_length_m": 15.0, "max_rate_mps": 0.5,
                          "max_accel_mps2": 0.5, "time_constant_s": 0.1}},
    "cable": {"model": "hybrid"},
    "controller": {"kp": [-4.0, -4.0, -4.0], "kd": [-4.0, -4.0, -3.0], "k_swing": -6.0,
                   "alpha": 5.0, "k_rate": 0.5422, "rate_hz": 250},
    "reference": {"kind": "hover", "position_m": [0.0, 0.0, 3.0],
                  "delivery": {"lower_m": 3.5, "rest_s": 1.0, "climb_m": 2.0}},
    "environment": {"ground_altitude_m": 0.0, "ground": {"friction": 0.5}},
    "sim": {"duration_s": 18.0, "dt_s": 0.001, "log_rate_hz": 100},
}


def _hover_delivery(**values):
    import yaml

    from slungcli.mission import load_mission_text

    return load_mission_text(yaml.safe_dump(HOVER_DELIVERY)).with_values(values)


@pytest.fixture(scope="module")
def delivered():
    return simulate(_hover_delivery()).record


def test_the_phases_and_events_of_a_delivery(delivered) -> None:
    r = delivered
    names = [r.phase_names[k] for k in r.phase_index]
    logged = [n for i, n in enumerate(names) if i == 0 or n != names[i - 1]]
    # settling lasts one step here (the load hangs still): between two samples
    assert logged == ["tracking", "lowering", "resting", "released", "climbing", "hover"]
    changes = [e.message.split()[1] for e in r.events if e.name == "phase"]
    assert changes == ["settling", "lowering", "resting", "released", "climbing", "hover"]
    kinds = [e.name for e in r.events]
    assert kinds.count("touchdown") == 1 and kinds.count("release") == 1
    assert "load_ground" not in kinds  # it touched down while lowering, as planned
    # the resting load stays where it was put down; the quadrotor climbs climb_m and holds
    down = r.load_contact > 0
    assert np.ptp(r.load_position_m[down], axis=0).max() < 1e-12
    assert abs(r.load_position_m[down][0, 2]) < 1e-12
    assert abs(r.quad_position_m[-1, 2] - (5.0 + 2.0)) < 0.01


def test_the_touchdown_speed_is_the_winch_rate(delivered) -> None:
    """The quadrotor holds still while the winch pays out at 0.5 m/s: the load meets the
    ground at the winch's rate (within 2 %)."""
    r = delivered
    k = int(np.argmax(r.load_contact > 0))  # the first sample on the ground
    speed = r.load_speed_max_mps[k]  # the steps since the previous sample: up to the contact
    rate = r.winch_rate_mps[k - 1]
    assert rate > 0.45
    assert abs(speed / rate - 1.0) < 0.02, (speed, rate)


def test_the_release_leaves_the_quadrotor_s_weight_and_a_bounded_position_step(delivered):
    """After the release the thrust settles to m_q g; the quadrotor moves less than the peak
    of its height loop's response to a step force m_l g, (1 + overshoot) m_l g / (m_q |k_pz|)
    with overshoot exp(-zeta pi / sqrt(1 - zeta^2)), omega^2 = |k_pz|, 2 zeta omega = |k_dz|
    (1.10 m here: the touchdown takes the load's weight off the cable as the controller drops
    it from its model, so the real step is millimetres)."""
    r = delivered
    m_q, m_l, kp, kd = 2.3, 1.0, 4.0, 3.0
    zeta = kd / (2.0 * math.sqrt(kp))
    bound = (1.0 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta * zeta))) * m_l * G / (m_q * kp)
    phase = np.array([r.phase_names[k] for k in r.phase_index])
    settled = phase == "climbing"
    released = np.flatnonzero(phase == "released")
    assert released.size > 100
    late = released[-10:]  # 2 s after the release
    assert np.max(np.abs(r.thrust_n[late] - m_q * G)) < 1e-3
    resting = np.flatnonzero(phase == "resting")
    hold = r.quad_position_m[resting[0]]
    window = np.concatenate([resting, released])
    step = np.max(np.linalg.norm(r.quad_position_m[window] - hold, axis=1))
    assert step < bound and bound < 1.2
    assert settled.any()


def test_a_load_hitting_the_ground_outside_a_lowering_is_reported() -> None:
    """environment.ground without a delivery: the load rests on the ground instead of crashing
    the run, and a warning says so."""
    m = _hover_delivery(**{"reference.delivery": None, "vehicle.winch": None,
                           "reference.position_m": [0.0, 0.0, 0.3],
                           "initial_state.load_position_m": [0.0, 0.0, 0.3],
                           "initial_state.load_velocity_mps": [0.0, 0.0, -2.0],
                           "sim.duration_s": 1.0})
    result = simulate(m)
    assert result.status == "ok"
    assert "load_ground" in [e.name for e in result.record.events]


def test_a_quadrotor_touching_the_ground_still_crashes() -> None:
    m = _hover_delivery(**{"reference.delivery": None, "initial_state.cable_direction":
                           [0.0, 0.0, -1.0], "reference.position_m": [0.0, 0.0, 0.5],
                           "initial_state.load_position_m": [0.0, 0.0, 0.5],
                           "vehicle.winch.min_length_m": 0.3,
                           "initial_state.load_velocity_mps": [0.0, 0.0, -8.0],
                           "sim.duration_s": 3.0})
    result = simulate(m)
    assert result.status == "crashed"


# ---------------------------------------------------------------------------------------------
# 6. C against the Python reference


def _everything_delivered():
    """The hover delivery with rotors, drag, wind, turbulence, sensors and a bouncing load."""
    return _hover_delivery(**{
        "vehicle.rotors": {"layout": "x", "arm_length_m": 0.325, "thrust_coefficient": 4.06e-5,
                           "torque_coefficient": 8.7e-7, "min_speed_radps": 100.0,
                           "max_speed_radps": 628.0, "time_constant_s": 0.03},
        "vehicle.drag": {"quad_coefficients": [0.04, 0.04, 0.08],
                         "load_drag_coefficient": 1.05, "load_area_m2": 0.032},
        "environment.wind": {"mean_mps": [2.0, 1.0, 0.0],
                             "turbulence": {"intensity": "light"}},
        "environment.ground": {"friction": 0.5, "restitution": 0.3},
        "sensors": {"position_noise_m": 0.01, "velocity_noise_mps": 0.03,
                    "cable_direction_noise_rad": 0.01, "attitude_noise_rad": 0.002,
                    "body_rate_noise_radps": 0.005, "delay_s": 0.01},
        "reference.delivery.settle_swing_deg": 10.0, "sim.duration_s": 12.0})


def test_compiled_and_pure_python_kernels_agree_bit_for_bit_on_a_delivery(tmp_path: Path):
    if not kernel.COMPILED:
        pytest.skip("the compiled kernel is not built here: nothing to compare against")
    out = tmp_path / "pure.npz"
    code = textwrap.dedent(f"""
        import json, numpy as np
        from slungcli.sim import kernel
        from tests.test_flight_physics import _array_fields
        from tests.test_winch_physics import _everything_delivered
        from slungcli.sim.closed_loop import run_loop as simulate
        assert not kernel.COMPILED
        result = simulate(_everything_delivered())
        arrays = dict(_array_fields(result.record))
        arrays["events"] = np.array(json.dumps(
            [(float(e.time_s), e.level, e.message, e.name) for e in result.record.events]))
        np.savez({str(out)!r}, **arrays)
    """)
    env = {**os.environ, "SLUNG_PURE_PYTHON": "1", "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH"))
                                         if p)}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=600, check=False, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    import json

    from tests.test_flight_physics import _array_fields

    pure = np.load(out)
    result = simulate(_everything_delivered())
    names = [e.name for e in result.record.events]
    assert "touchdown" in names  # the comparison covers the contact and the phases
    for name, value in _array_fields(result.record).items():
        np.testing.assert_array_equal(pure[name], value, err_msg=name)
    events = [[float(e.time_s), e.level, e.message, e.name] for e in result.record.events]
    assert json.loads(str(pure["events"])) == events


# ---------------------------------------------------------------------------------------------
# 7. the delivery metrics and their default criteria


def test_the_delivery_metrics_of_a_delivery(delivered) -> None:
    from slungcli.analysis.delivery import delivery_metrics

    values, reasons = delivery_metrics(delivered)
    assert reasons == {}
    assert values["delivery.touched_down"] == 1 and values["delivery.released"] == 1
    assert abs(values["delivery.touchdown_speed_mps"] - 0.5) < 0.01
    assert values["delivery.placement_error_m"] < 1e-9  # still air, straight down
    assert abs(values["delivery.time_s"] - 7.51) < 0.02  # 6.5 s of lowering + 1 s of rest
    # the load's weight comes off the thrust: about -m_l g
    assert abs(values["delivery.release_thrust_step_n"] + 1.0 * G) < 0.05
    assert abs(values["winch.max_rate_mps"] - 0.5) < 1e-9


def test_a_delivery_that_never_touches_down_fails_by_default() -> None:
    from slungcli.analysis.criteria import parse_criteria
    from slungcli.analysis.run_metrics import analyze_record
    from slungcli.analysis.verdict import evaluate

    short = simulate(_hover_delivery(**{"reference.delivery.lower_m": 1.0,
                                        "sim.duration_s": 6.0})).record
    m = analyze_record(short)
    assert m.values["delivery.touched_down"] == 0
    verdict = evaluate(m.values, parse_criteria({}), short.metadata, m.reasons)
    failed = [r.name for r in verdict.results if not r.passed]
    assert "delivery.touched_down" in failed and "delivery.released" in failed
    # a run without a delivery: the defaults are not even mentioned
    plain = simulate(_hover_delivery(**{"reference.delivery": None, "vehicle.winch": None,
                                        "environment.ground": None,
                                        "sim.duration_s": 1.0})).record
    pm = analyze_record(plain)
    names = [r.name for r in evaluate(pm.values, {}, plain.metadata, pm.reasons).results]
    assert not any(n.startswith("delivery.") for n in names)


def test_the_chunk_size_does_not_change_a_delivery() -> None:
    """The phases count the run's steps, not the loop's (which restart at every chunk)."""
    from tests.test_flight_physics import _array_fields

    m = _everything_delivered()
    runs = [simulate(m, chunk_steps=c) for c in (997, 20000)]
    assert "touchdown" in [e.name for e in runs[0].record.events]
    first = _array_fields(runs[0].record)
    assert ([e.message for e in runs[1].record.events]
            == [e.message for e in runs[0].record.events])
    for name, value in _array_fields(runs[1].record).items():
        assert np.array_equal(value, first[name]), name


# ---------------------------------------------------------------------------------------------
# 8. slung check at the bottom of the lowering


def test_check_linearises_a_delivery_also_at_its_longest_cable(call_slung) -> None:
    from slungcli.sim.stability import check_hover, lowered_mission

    m = _hover_delivery()  # the load at 3 m, a 2 m cable, lowered 3.5 m: touches at 5 m
    low = lowered_mission(m)
    assert low.vehicle.cable_length_m == 5.0
    assert list(low.reference.position_m) == [0.0, 0.0, 0.0]
    short, long = check_hover(m), check_hover(low)
    # the swing mode follows the pendulum sqrt(g / l): slower on the longer cable
    assert long.swing_mode.frequency_radps < short.swing_mode.frequency_radps
    assert lowered_mission(_hover_delivery(**{"reference.delivery": None})) is None
    code, out, err = call_slung("check", REPO / "slungcli/missions/winch-delivery.yaml")
    assert code == 0, err
    assert "at the bottom of the lowering (cable 10 m" in " ".join(out.split())


def test_a_bouncing_load_comes_to_rest_and_is_released() -> None:
    """Restitution 0.5: the load touching down at 0.5 m/s rebounds at 0.25 m/s (up
    0.25^2 / 2g = 3.2 mm), each bounce half the last, until a rebound slower than g dt rests."""
    r = simulate(_hover_delivery(**{"environment.ground.restitution": 0.5,
                                    "sim.duration_s": 9.0, "sim.log_rate_hz": 1000.0})).record
    names = [e.name for e in r.events]
    assert names.count("touchdown") == 1 and "release" in names
    k = int(np.argmax(r.load_position_m[:, 2] <= 0.0))
    hop = np.max(r.load_position_m[k:k + 200, 2])
    assert abs(hop - 0.25 ** 2 / (2 * G)) < 2e-4, hop
