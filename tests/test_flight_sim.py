"""The real-flight plant and loop (issue 10): each model equation against something independent.

Missions are made from the paper's scenarios with `Mission.with_values`; runs are kept short so
that the Python reference (the fallback) runs them too.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import slungcli as slung
from slungcli.sim import kernel
from slungcli.sim.closed_loop import run_loop
from slungcli.sim.flight import (
    FP_CONTROL_EVERY,
    FP_DRAG,
    FP_LOAD_DRAG,
    FP_ROTORS,
    FP_TAU_S,
    N_FLIGHT_STATE,
    N_FP,
    W_COUNTDOWN,
)
from slungcli.sim.flight_plant import flight_derivative, snap_taut
from slungcli.sim.model import P_G, P_ML, P_MQ, parameters

ROTORS = {
    "vehicle.rotors": {"layout": "x", "arm_length_m": 0.2, "thrust_coefficient": 1.0e-5,
                       "torque_coefficient": 1.5e-7, "min_speed_radps": 0.0,
                       "max_speed_radps": 1500.0, "time_constant_s": 0.02},
}


def _fields(record, names):
    return {name: getattr(record, name) for name in names}


SAMPLE_FIELDS = ("load_position_m", "load_velocity_mps", "cable_direction",
                 "cable_angular_velocity_radps", "quad_position_m", "quad_velocity_mps",
                 "quad_orientation", "body_rate_radps", "force_n", "thrust_n", "torque_nm",
                 "tension_n", "tension_min_n", "tension_max_n", "thrust_min_n", "thrust_max_n",
                 "torque_max_nm", "tilt_max_deg", "swing_angle_max_deg", "load_speed_max_mps",
                 "quad_speed_max_mps")


def _assert_same_samples(a, b) -> None:
    for name in SAMPLE_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and np.array_equal(x, y), name


@pytest.mark.fallback
def test_hybrid_cable_that_never_goes_slack_flies_as_the_taut_one():
    taut = slung.scenario(3).with_values({"sim.duration_s": 2.0})
    hybrid = taut.with_values({"cable.model": "hybrid"})
    a, b = run_loop(taut).record, run_loop(hybrid).record
    assert b.cable_taut.shape[0] == a.n_samples and np.all(b.cable_taut == 1.0)
    _assert_same_samples(a, b)
    np.testing.assert_allclose(b.cable_distance_m, taut.vehicle.cable_length_m, rtol=1e-12)


@pytest.mark.fallback
def test_a_controller_at_the_step_rate_without_sensors_is_todays_loop():
    plain = slung.scenario(2).with_values({"sim.duration_s": 2.0})
    rated = plain.with_values({"controller.rate_hz": 1.0 / plain.sim.dt_s})
    a, b = run_loop(plain).record, run_loop(rated).record
    _assert_same_samples(a, b)
    assert [e.message for e in a.events] == [e.message for e in b.events]


def _state(rng):
    x = np.zeros(N_FLIGHT_STATE)
    x[0:3] = rng.normal(size=3)
    x[3:6] = rng.normal(size=3)
    x[19:22] = x[0:3] + rng.normal(size=3)
    x[22:25] = rng.normal(size=3)
    q = rng.normal(size=4)
    x[12:16] = q / np.linalg.norm(q)
    return x


def test_a_snap_conserves_momentum_and_loses_the_inelastic_energy():
    m = slung.scenario(3)
    p = parameters(m.vehicle, m.controller).vector
    m_q, m_l = p[P_MQ], p[P_ML]
    rng = np.random.default_rng(7)
    for _ in range(200):
        x = _state(rng)
        n = (x[19:22] - x[0:3]) / np.linalg.norm(x[19:22] - x[0:3])
        vl, vq = x[3:6].copy(), x[22:25].copy()
        momentum = m_l * vl + m_q * vq
        energy_before = 0.5 * m_l * vl @ vl + 0.5 * m_q * vq @ vq
        impulse, lost = snap_taut(x, p)
        vl2, vq2 = x[3:6], x[22:25]
        np.testing.assert_allclose(m_l * vl2 + m_q * vq2, momentum, rtol=0, atol=1e-12)
        expected = 0.5 * m_q * m_l / (m_q + m_l) * (n @ (vq - vl)) ** 2
        assert lost == pytest.approx(expected, rel=1e-12, abs=1e-15)
        energy_after = 0.5 * m_l * vl2 @ vl2 + 0.5 * m_q * vq2 @ vq2
        assert energy_before - energy_after == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert impulse == pytest.approx(m_l * np.linalg.norm(vl2 - vl), rel=1e-12)
        # along the cable the bodies now move together; across it, as before
        assert n @ (vq2 - vl2) == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(np.cross(n, vl2), np.cross(n, vl), atol=1e-12)


def test_while_slack_the_load_falls_at_g_plus_its_drag():
    m = slung.scenario(3)
    p = parameters(m.vehicle, m.controller).vector
    rng = np.random.default_rng(3)
    k_drag = 0.5 * 1.225 * 0.47 * 0.01
    fp = np.zeros(N_FP)
    fp[FP_DRAG], fp[FP_LOAD_DRAG] = 1.0, k_drag
    for _ in range(50):
        x = _state(rng)
        wind = np.concatenate([rng.normal(size=3), rng.normal(size=3)])
        u = rng.normal(size=10)
        dx = np.zeros(N_FLIGHT_STATE)
        flight_derivative(x, u, np.zeros(4), wind, 1, p, fp, dx)
        air = x[3:6] - wind[3:6]
        drag = -k_drag * np.linalg.norm(air) * air
        np.testing.assert_allclose(dx[3:6], drag / p[P_ML] - np.array([0, 0, p[P_G]]),
                                   rtol=1e-13, atol=1e-14)
        np.testing.assert_array_equal(dx[0:3], x[3:6])
        np.testing.assert_array_equal(dx[19:22], x[22:25])


def test_motor_speeds_follow_the_configured_time_constant():
    from slungcli.sim.rk4 import flight_rk4_stepper

    m = slung.scenario(3)
    p = parameters(m.vehicle, m.controller).vector
    fp = np.zeros(N_FP)
    fp[FP_ROTORS], fp[FP_TAU_S] = 1.0, 0.02
    fp[10] = 1.0e-5  # FP_KT
    step = flight_rk4_stepper()
    x = np.zeros(N_FLIGHT_STATE)
    x[12] = 1.0
    x[6:9] = (0.0, 0.0, -1.0)
    x[25:29] = 400.0
    command = np.array([900.0, 1000.0, 1100.0, 1200.0])
    dt = 1e-3
    for k in range(1, 101):
        step(x, np.zeros(10), command, np.zeros(6), 0, p, fp, dt)
        expected = command + (400.0 - command) * math.exp(-k * dt / 0.02)
        np.testing.assert_allclose(x[25:29], expected, rtol=2e-8)


FULL = {
    **ROTORS,
    "vehicle.drag": {"quad_coefficients": [0.01, 0.01, 0.02], "load_drag_coefficient": 0.47,
                     "load_area_m2": 0.01},
    "cable.model": "hybrid",
    "environment": {"air_density_kgpm3": 1.225,
                    "wind": {"mean_mps": [3.0, 0.0, 0.0],
                             "gusts": [{"start_s": 0.5, "duration_s": 1.0,
                                        "peak_mps": [4.0, 0.0, 0.0]}],
                             "turbulence": {"model": "dryden", "intensity": "moderate"}}},
    "sensors": {"position_noise_m": 0.002, "velocity_noise_mps": 0.01,
                "cable_direction_noise_rad": 0.01, "attitude_noise_rad": 0.002,
                "body_rate_noise_radps": 0.005, "delay_s": 0.005},
    "controller.rate_hz": 500.0,
}


def test_the_reference_integrator_flies_every_feature_and_rk4_agrees_with_it():
    m = slung.scenario(3).with_values({**FULL, "sim.duration_s": 2.0})
    rk4 = run_loop(m).record
    ref = run_loop(m.with_values({"sim.integrator": "dop853"})).record
    # the same sampled-data system: RK4's truncation error alone (1e-9 m here)
    np.testing.assert_allclose(rk4.load_position_m, ref.load_position_m, rtol=0, atol=1e-7)
    np.testing.assert_allclose(rk4.motor_speed_radps, ref.motor_speed_radps, rtol=1e-6)
    assert rk4.measured_load_position_m.shape == ref.measured_load_position_m.shape
    assert np.any(rk4.wind_at_quad_mps != rk4.wind_at_quad_mps[0])  # the wind does vary


@pytest.mark.parametrize("break_it", ["none", "ring", "noise", "turbulence", "wind",
                                      "countdown", "row0", "state", "every"])
def test_the_kernel_refuses_flight_inputs_it_would_index_past(break_it):
    """Every index the C loop uses is checked before it runs (ValueError, nothing run)."""
    from slungcli.sim.rk4 import loop_buffers
    from slungcli.sim.setup import _Setup

    m = slung.scenario(3).with_values({**FULL, "sim.duration_s": 0.1})
    setup = _Setup(m)
    n_log = 20
    buffers = loop_buffers(n_log)
    flight = setup.flight.chunk(0, 50, n_log)
    x = setup.flight.x.copy()
    if break_it == "ring":
        flight.ring = np.zeros((flight.ring.shape[0] + 1, flight.ring.shape[1]))
    elif break_it == "noise":
        flight.sensor_noise = flight.sensor_noise[:-1].copy()
    elif break_it == "turbulence":
        flight.turbulence = flight.turbulence[:-1].copy()
    elif break_it == "wind":
        flight.wind = flight.wind[:-1].copy()
    elif break_it == "countdown":
        flight.work[W_COUNTDOWN] = 7.0  # beyond the control period of 2 steps
    elif break_it == "row0":
        flight.noise_row0 = 5  # more than the updates so far
    elif break_it == "state":
        x = x[:19].copy()
    elif break_it == "every":
        fp = flight.fp.copy()
        fp[FP_CONTROL_EVERY] = 0.0
        flight.fp = fp
    def run() -> None:
        kernel.rk4_run(x, setup.p, setup.dt, 0, 50, setup.n_steps, setup.stride, setup.mode,
                       setup.table_rows(0, 50), setup.tolerances, buffers[7], *buffers[:6],
                       buffers[6], flight=flight)

    if break_it == "none":
        run()  # the inputs as made: it runs
        assert buffers[7][3] > 0  # C_LOGGED: samples were logged
        return
    with pytest.raises(ValueError, match="kernel: "):
        run()
