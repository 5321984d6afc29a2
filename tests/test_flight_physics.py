"""Issue 10's "Must show", in simulated runs: each against physics or an independent computation.

- hovering in a constant wind with load drag only, the cable settles at atan(D / (m_l g));
- while slack, the logged load moves as -g e3 plus its drag (an independent integration of the
  load's equation over each logged step, and finite differences);
- at every snap of a run, momentum is conserved and the energy lost is the inelastic one;
- rotors: thrust never above 4 k w_max^2, the motor lag's time constant, the saturation metric;
- the Dryden turbulence in the loop has the standard's sigma and correlation at the hover point;
- sensors: the controller sees the true state delay_s earlier plus sigma times the seeded noise,
  to the bit;
- determinism (same seed, same bytes; re-run from a log; any chunking), C against the Python
  reference with every feature on, and a crash into the ground.

The expected numbers come from the formulas (realism.md), numpy's documented random streams and
hand-written integrations here, never from the simulator's output.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import slungcli as slung
from slungcli.log.record import RunRecord
from slungcli.mission import scenario_path
from slungcli.sim import kernel
from slungcli.sim.closed_loop import run_loop

REPO = Path(__file__).resolve().parents[1]
G = 9.81  # the scenarios' gravity_mps2
M_Q, M_L, L_CABLE = 1.0, 0.146, 0.65  # the scenarios' vehicle (Table I)
RHO = 1.225  # the default air density

ROTORS = {"layout": "x", "arm_length_m": 0.2, "thrust_coefficient": 1.0e-5,
          "torque_coefficient": 1.5e-7, "min_speed_radps": 0.0, "max_speed_radps": 1500.0,
          "time_constant_s": 0.02}
SENSORS = {"position_noise_m": 0.002, "velocity_noise_mps": 0.01,
           "cable_direction_noise_rad": 0.01, "attitude_noise_rad": 0.002,
           "body_rate_noise_radps": 0.005, "delay_s": 0.012}


def _hover3(**values: Any) -> slung.Mission:
    """Scenario 3's vehicle and gains hovering where its load starts (0, -1, -2)."""
    return slung.scenario(3).with_values({
        "reference": {"kind": "hover", "position_m": [0.0, -1.0, -2.0]}, **values})


def _kinetic_j(vl: np.ndarray, vq: np.ndarray) -> float:
    return 0.5 * M_L * float(vl @ vl) + 0.5 * M_Q * float(vq @ vq)


# ---------------------------------------------------------------------------------------------
# 1. hovering in a constant wind: the cable at atan(D / (m_l g))


@pytest.mark.parametrize(("wind_mps", "cd", "area_m2"), [
    ((5.0, 0.0, 0.0), 0.47, 0.05),
    ((4.0, -3.0, 0.0), 1.05, 0.02),  # |w| = 5 m/s diagonal: the cable leans along the wind
    ((0.0, 8.0, 0.0), 0.47, 0.01),
])
def test_a_hover_in_a_constant_wind_leans_the_cable_at_the_drag_angle(wind_mps, cd, area_m2):
    """Load drag only, no quadrotor drag, no turbulence: at rest the load feels its weight
    m_l g, the drag D = 1/2 rho C_d A w^2 along the wind and the cable's pull; the cable
    (quadrotor -> load) then leans downwind at atan(D / (m_l g)) from the vertical and carries
    sqrt(D^2 + (m_l g)^2).

    The run starts with the cable vertical: the lean builds up through the swing mode, whose
    slowest decay rate (the hover check's, stored in the metadata) bounds what is left after
    40 s: theta_eq * 10 * exp(Re(lambda) 40 s) (10 for the transient growth of a non-normal
    system), which is below 1e-4 deg here."""
    duration_s = 40.0
    m = _hover3(**{"sim.duration_s": duration_s,
                   "vehicle.drag": {"load_drag_coefficient": cd, "load_area_m2": area_m2},
                   "environment": {"wind": {"mean_mps": list(wind_mps)}}})
    result = run_loop(m)
    rec = result.record
    assert result.status == "ok"
    w = np.array(wind_mps)
    speed = float(np.linalg.norm(w))
    drag_n = 0.5 * RHO * cd * area_m2 * speed**2
    expected_rad = math.atan(drag_n / (M_L * G))
    rate_1ps = float(rec.metadata["stability_max_real_part_1ps"])
    assert rate_1ps < 0.0
    tolerance_rad = expected_rad * 10.0 * math.exp(rate_1ps * duration_s)
    assert tolerance_rad < math.radians(1e-4)
    r = rec.cable_direction[-1]
    lean_rad = math.acos(-r[2])
    assert lean_rad == pytest.approx(expected_rad, abs=tolerance_rad)
    # the lean is downwind: the cable's horizontal part along the wind
    np.testing.assert_allclose(r[:2] / np.linalg.norm(r[:2]), w[:2] / speed, atol=1e-6)
    # the load at rest (downwind of its reference: the law has no integral action and feeds
    # the lean back), the cable pulling against its weight and drag
    np.testing.assert_allclose(rec.load_velocity_mps[-1], 0.0, atol=1e-6)
    assert rec.tension_n[-1] == pytest.approx(math.hypot(drag_n, M_L * G), rel=1e-6)
    np.testing.assert_array_equal(rec.wind_at_load_mps[-1], w)


# ---------------------------------------------------------------------------------------------
# 2. while slack: -g e3 plus the load's drag


def _slack_run():
    """Scenario 1 with the hybrid cable goes slack at 6 ms and snaps taut at 0.234 s; with a
    large load drag in a 4.5 m/s wind the drag is ~7 m/s^2 of the load's acceleration."""
    k_kgpm = 0.5 * RHO * 1.0 * 0.1
    wind = np.array([4.0, -2.0, 0.0])
    m = slung.scenario(1).with_values({
        "cable.model": "hybrid", "sim.duration_s": 0.5, "sim.log_rate_hz": 1000.0,
        "vehicle.drag": {"load_drag_coefficient": 1.0, "load_area_m2": 0.1},
        "environment": {"wind": {"mean_mps": wind.tolist()}}})
    return run_loop(m).record, k_kgpm, wind


def _load_acceleration(v: np.ndarray, k_kgpm: float, wind: np.ndarray) -> np.ndarray:
    """RotorTM's slack load: x_L'' = -g e3 - (k / m_l) |v - w| (v - w), k = 1/2 rho C_d A."""
    air = v - wind
    return (-k_kgpm / M_L * np.linalg.norm(air, axis=-1, keepdims=True) * air
            - np.array([0.0, 0.0, G]))


def _slack_steps(rec: RunRecord) -> np.ndarray:
    """Samples k (one per step) whose step k -> k+1 was flown slack with no snap after it."""
    k = np.arange(rec.n_samples - 1)
    return k[(rec.cable_taut[:-1] == 0.0) & (rec.cable_snap_impulse_max_ns[1:] == 0.0)]


@pytest.mark.fallback
def test_while_slack_the_logged_load_falls_at_g_plus_its_drag():
    """Each logged slack step against an independent integration of the load's equation alone
    (RK4 with 100 substeps, vectorised here): the simulator's one RK4 step differs from the
    exact flow by its local truncation error, about dt^5 |x^(5)| / 120 < 1e-14 here
    (|x^(5)| ~ (k |v - w| / m_l)^4 |a| ~ 600 m/s^5), far below the drag's own share of a step
    (~7e-3 m/s): a wrong gravity, drag or mass fails by orders of magnitude."""
    rec, k_kgpm, wind = _slack_run()
    steps = _slack_steps(rec)
    assert len(steps) > 200  # 6 ms .. 0.234 s
    assert np.all(rec.tension_n[steps] == 0.0)
    dt = 1e-3
    p, v = rec.load_position_m[steps], rec.load_velocity_mps[steps]
    h = dt / 100
    y = np.concatenate([p, v], axis=1)

    def f(y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[:, 3:], _load_acceleration(y[:, 3:], k_kgpm, wind)], axis=1)

    for _ in range(100):
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(rec.load_position_m[steps + 1], y[:, :3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.load_velocity_mps[steps + 1], y[:, 3:], rtol=0, atol=1e-12)
    gravity = np.array([0.0, 0.0, G])
    drag_share = np.abs(_load_acceleration(v, k_kgpm, wind) + gravity).max() * dt
    assert drag_share > 1e-3


@pytest.mark.fallback
def test_while_slack_finite_differences_of_the_log_give_g_plus_drag():
    """(v[k+1] - v[k]) / dt is the mean acceleration over the step: the trapezoid of the model's
    accelerations at both ends, to dt^2 / 12 max|a''| (a'' estimated from the samples' second
    differences, with a factor 2 of margin) plus the RK4 error, a few 1e-5 m/s^2 here against
    the drag's ~7 m/s^2."""
    rec, k_kgpm, wind = _slack_run()
    steps = _slack_steps(rec)
    dt = 1e-3
    v0, v1 = rec.load_velocity_mps[steps], rec.load_velocity_mps[steps + 1]
    measured = (v1 - v0) / dt
    a0, a1 = _load_acceleration(v0, k_kgpm, wind), _load_acceleration(v1, k_kgpm, wind)
    a = _load_acceleration(rec.load_velocity_mps[steps[0]:steps[-1] + 2], k_kgpm, wind)
    a2 = np.abs(np.diff(a, 2, axis=0)).max() / dt**2
    bound = 2.0 * dt**2 / 12.0 * a2 + 1e-9
    assert bound < 1e-3
    np.testing.assert_allclose(measured, (a0 + a1) / 2, rtol=0, atol=bound)
    # and the positions: second differences at the step rate
    p = rec.load_position_m
    inner = steps[(steps > steps[0]) & np.isin(steps - 1, steps)]
    second = (p[inner + 1] - 2 * p[inner] + p[inner - 1]) / dt**2
    a_at = _load_acceleration(rec.load_velocity_mps[inner], k_kgpm, wind)
    np.testing.assert_allclose(second, a_at, rtol=0, atol=bound)


# ---------------------------------------------------------------------------------------------
# 3. every snap of a run: momentum and the inelastic energy


def _step_by_step_snaps(m: slung.Mission) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Run the mission through the kernel one step per call (log rate = step rate) and, at each
    step after which the cable snapped, return (the state just before the snap, the state just
    after, the reported impulse, the reported energy). The state before the snap is the contact
    found here: the step redone from its start with the control, rotor commands and wind it
    held, over the fraction of it at which the distance reaches l (scipy's brentq on the
    fraction; the snap is located within the step, issue 17); the state after is the jump map
    (`snap_taut`) applied to it."""
    from scipy.optimize import brentq

    from slungcli.sim.flight import W_SLACK, W_SPEED_CMD, W_U
    from slungcli.sim.flight_plant import line_of_slack, snap_taut
    from slungcli.sim.model import normalise_constraints
    from slungcli.sim.rk4 import (
        C_EVENTS,
        C_LOGGED,
        C_STATUS,
        EV_SNAP,
        EV_SNAP_ENERGY,
        ST_RUNNING,
        flight_rk4_stepper,
        loop_buffers,
    )
    from slungcli.sim.setup import _Setup

    setup = _Setup(m)
    inputs = setup.flight
    assert setup.stride == 1 and inputs is not None and inputs.constant_wind
    wind = np.tile(inputs.wind_row[0], 2)  # no turbulence: the mean at both bodies
    (log_x, log_u, log_ref, log_phase, log_tension, log_extremes, events,
     carry) = loop_buffers(2)
    x = inputs.x.copy()
    step = flight_rk4_stepper()
    snaps = []
    for start in range(setup.n_steps):
        carry[C_LOGGED] = 0
        carry[C_EVENTS] = 0
        flight = inputs.chunk(start, start + 1, 2)
        before = x.copy()
        kernel.rk4_run(x, setup.p, setup.dt, 0, 1, setup.n_steps - start, 1, setup.mode,
                       setup.table_rows(start, start + 1), setup.tolerances, carry, log_x,
                       log_u, log_ref, log_phase, log_tension, log_extremes, events,
                       flight=flight)
        assert carry[C_STATUS] == ST_RUNNING
        rows = events[: int(carry[C_EVENTS])]
        if EV_SNAP in rows[:, 1]:
            assert flight.work[W_SLACK] == 0.0
            held = flight.work[W_U].copy(), flight.work[W_SPEED_CMD].copy()

            def flown(s: float, held=held, before=before, fp=flight.fp) -> np.ndarray:
                y = before.copy()
                step(y, held[0], held[1], wind, 1, setup.p, fp, s * setup.dt)
                return y

            def gap(s: float) -> float:
                y = flown(s)
                return float(np.linalg.norm(y[0:3] - y[19:22])) - L_CABLE

            assert gap(0.0) < 0.0 < gap(1.0)  # the step passed the cable's length
            pre = flown(brentq(gap, 0.0, 1.0, xtol=1e-15, rtol=1e-15))
            normalise_constraints(pre)
            line_of_slack(pre)
            post = pre.copy()
            snap_taut(post, setup.p)
            impulse = float(rows[rows[:, 1] == EV_SNAP][0, 2])
            energy = float(rows[rows[:, 1] == EV_SNAP_ENERGY][0, 2])
            snaps.append((pre, post, impulse, energy))
    return snaps


@pytest.mark.fallback
def test_every_snap_of_a_run_conserves_momentum_and_loses_the_inelastic_energy():
    """Scenario 1's slack start (hybrid cable) with three initial swing rates, with and without
    load drag in a wind: at each snap, across the jump, m_l v_l + m_q v_q is kept to 1e-12,
    the kinetic energy lost is 1/2 m_q m_l / (m_q + m_l) (n . dv)^2 (n along the cable, dv
    the bodies' relative velocity before the snap), the event reports that energy and the
    impulse m_l |dv_l|, and the bodies leave with no relative velocity along the cable."""
    mu = M_Q * M_L / (M_Q + M_L)
    count = 0
    for rate_radps in (0.2, 2.0, 4.0):
        for drag in (False, True):
            values: dict[str, Any] = {
                "cable.model": "hybrid", "sim.duration_s": 0.3, "sim.log_rate_hz": 1000.0,
                "initial_state.cable_angular_velocity_radps": [0.0, rate_radps, 0.0]}
            if drag:
                values["vehicle.drag"] = {"load_drag_coefficient": 1.0, "load_area_m2": 0.1}
                values["environment"] = {"wind": {"mean_mps": [4.0, -2.0, 0.0]}}
            snaps = _step_by_step_snaps(slung.scenario(1).with_values(values))
            assert len(snaps) == 1
            for pre, post, impulse, energy in snaps:
                count += 1
                vl, vq, vl2, vq2 = pre[3:6], pre[22:25], post[3:6], post[22:25]
                n = pre[19:22] - pre[0:3]
                distance = float(np.linalg.norm(n))
                n = n / distance
                assert distance == pytest.approx(L_CABLE, rel=1e-12)  # at the cable's length
                assert float(n @ (vq - vl)) > 0.0  # with the bodies separating
                np.testing.assert_allclose(M_L * vl2 + M_Q * vq2, M_L * vl + M_Q * vq,
                                           rtol=0, atol=1e-12)
                expected_j = 0.5 * mu * float(n @ (vq - vl)) ** 2
                assert expected_j > 1e-5
                lost_j = _kinetic_j(vl, vq) - _kinetic_j(vl2, vq2)
                assert lost_j == pytest.approx(expected_j, rel=1e-9, abs=1e-12)
                assert energy == pytest.approx(expected_j, rel=1e-12, abs=1e-15)
                assert impulse == pytest.approx(M_L * float(np.linalg.norm(vl2 - vl)),
                                                rel=1e-12)
                assert float(n @ (vq2 - vl2)) == pytest.approx(0.0, abs=1e-12)
                # taut again, the load where it was, the quadrotor l away from it
                np.testing.assert_array_equal(post[0:3], pre[0:3])
                assert float(np.linalg.norm(post[19:22] - post[0:3])) == pytest.approx(
                    L_CABLE, rel=1e-14)
    assert count == 6


# ---------------------------------------------------------------------------------------------
# 4. rotors: the thrust limit, the motor lag, the saturation metric


def _saturating_rotors() -> tuple[slung.Mission, float]:
    """Scenario 2 (it asks 57 N of an 11.2 N vehicle) with rotors of thrust-to-weight 1.5."""
    k = ROTORS["thrust_coefficient"]
    w_max = math.sqrt(1.5 * (M_Q + M_L) * G / (4.0 * k))
    m = slung.scenario(2).with_values({"vehicle.rotors": {**ROTORS, "max_speed_radps": w_max},
                                       "sim.duration_s": 10.0})
    return m, w_max


def test_rotor_thrust_never_exceeds_four_k_w_max_squared():
    from slungcli.analysis.run_metrics import compute_metrics

    m, w_max = _saturating_rotors()
    result = run_loop(m)
    rec = result.record
    assert result.status == "ok"
    limit_n = 4.0 * ROTORS["thrust_coefficient"] * w_max**2
    # per logged sample; over every step between samples the rotor speeds' per-step maxima
    # (below) bound it: k w^2 per rotor (issue 17 A.3: thrust_max_n is the command's extreme)
    assert rec.rotor_thrust_n.max() <= limit_n * (1 + 1e-15)
    assert rec.rotor_thrust_n.max() > 0.999 * limit_n  # the limit is reached, not just respected
    assert rec.thrust_n.max() > 2.0 * limit_n  # the controller asks far more
    assert rec.thrust_max_n.max() >= rec.thrust_n.max()  # and its extreme is of the command
    assert rec.motor_speed_radps.max() <= w_max
    assert rec.motor_speed_max_radps.max() <= w_max
    assert rec.motor_speed_command_radps.max() <= w_max
    assert rec.motor_saturated.sum() > 0
    saturated_s = compute_metrics(rec)["motors.saturation_time_s"]
    assert saturated_s > 0.1
    # the time saturated: the steps at which a command was clipped (dt each)
    assert saturated_s == pytest.approx(float(rec.motor_saturated_s.sum()), rel=1e-12)


def test_a_gentle_hover_never_saturates():
    from slungcli.analysis.run_metrics import compute_metrics

    rec = run_loop(_hover3(**{"vehicle.rotors": ROTORS, "sim.duration_s": 5.0})).record
    assert compute_metrics(rec)["motors.saturation_time_s"] == 0.0
    assert rec.motor_saturated.sum() == 0


def test_motor_speeds_in_a_run_follow_the_configured_time_constant():
    """A 50 Hz controller holds each rotor command for 20 steps (one time constant, 0.02 s):
    each update is a step in the command. Between updates, w' = (w_cmd - w) / tau_m gives
    (w_cmd - w[k+1]) / (w_cmd - w[k]) = exp(-dt / tau_m); RK4 gives its amplification factor
    1 - h + h^2/2 - h^3/6 + h^4/24 (h = dt / tau_m), which is exp(-h) + O(h^5): the time
    constant read off the log is tau_m (1 + h^4/120), 5e-8 from it. After a whole hold (one
    time constant) each rotor has gone 1 - 1/e of the way to its command."""
    dt, tau = 1e-3, ROTORS["time_constant_s"]
    m = _hover3(**{"reference": {"kind": "hover", "position_m": [0.0, 0.0, -1.0]},
                   "vehicle.rotors": ROTORS, "controller.rate_hz": 50.0,
                   "sim.log_rate_hz": 1000.0, "sim.duration_s": 4.0})
    result = run_loop(m)
    assert result.status == "ok"
    rec = result.record
    w, command = rec.motor_speed_radps, rec.motor_speed_command_radps
    gap0, gap1 = command[:-1] - w[:-1], command[:-1] - w[1:]
    moving = np.abs(gap0) > 1.0
    assert moving.sum() > 1000
    tau_read = -dt / np.log(gap1[moving] / gap0[moving])
    h = dt / tau
    np.testing.assert_allclose(tau_read, tau * (1 + h**4 / 120), rtol=1e-7)
    # the commands step at the updates only (every 20 steps), by up to hundreds of rad/s
    changes = np.nonzero(np.any(np.diff(command, axis=0) != 0.0, axis=1))[0] + 1
    assert np.all(changes % 20 == 0)
    k = changes[np.argmax(np.abs(command[changes] - command[changes - 1]).max(axis=1))]
    assert np.abs(command[k] - command[k - 1]).max() > 100.0
    fraction = (w[k + 20] - w[k]) / (command[k] - w[k])
    np.testing.assert_allclose(fraction, 1.0 - math.exp(-1.0), rtol=1e-6)


# ---------------------------------------------------------------------------------------------
# 5. the Dryden turbulence in the loop


def test_the_dryden_turbulence_in_the_loop_has_the_standards_sigma_and_correlation():
    """A 900 s hover in a 20 m/s mean wind from a heading of 120 deg (from x towards y) with
    moderate turbulence and no drag (the wind acts on nothing, so the hover stays put and the
    airspeed is the mean wind's 20 m/s, well above the 1 m/s floor). The quadrotor hovers 3.65 m
    above the ground: MIL-F-8785C low altitude gives L_u = L_v = 27.3 m, L_w = 3.65 m, sigma_u =
    sigma_v = 3.02 m/s, sigma_w = 1.54 m/s. u is along the mean wind, v across it (issue 17):
    the logged wind minus the mean is projected on those axes and z.

    Each component's standard deviation within 10% of sigma. The
    run is 660 L_u / V long: the relative error of a sample standard deviation is about
    sqrt(L / (2 V T)) = 2.8% for u (less for v and w), so 10% is over 3 of them, while a wrong
    sigma formula (or the wrong intensity) misses by more. The correlation at a lag of L / V,
    exp(-1) for u and exp(-1) / 2 for v and w (the Fourier pairs of the Dryden spectra), checks
    that the filters use this L and V; within 0.08 (about 2.5 standard errors). With u along x
    instead, the along-wind correlation would be cos^2 120 exp(-1) + sin^2 120 exp(-1) / 2 =
    0.23, outside that."""
    from slungcli.sim.flight_setup import flight_parameters
    from slungcli.sim.wind import dryden_scales

    mean_mps, ground_m, duration_s = 20.0, -5.0, 900.0
    heading = math.radians(120.0)
    along = np.array([math.cos(heading), math.sin(heading), 0.0])
    across = np.array([-math.sin(heading), math.cos(heading), 0.0])
    mean = mean_mps * along
    m = _hover3(**{"sim.duration_s": duration_s, "sim.seed": 4, "environment": {
        "ground_altitude_m": ground_m, "wind": {
            "mean_mps": mean.tolist(),
            "turbulence": {"model": "dryden", "intensity": "moderate"}}}})
    result = run_loop(m)
    assert result.status == "ok"
    rec = result.record
    height_m = rec.quad_position_m[:, 2] - ground_m
    assert np.ptp(height_m) < 1e-9  # the wind does not act: a still hover
    h = float(height_m.mean())
    assert h == pytest.approx(-2.0 + L_CABLE - ground_m)
    # MIL-F-8785C written out (h in ft): sigma_w = 0.1 W20, W20 = 30 kt (moderate)
    h_ft = h / 0.3048
    base = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * 30.0 * 1852.0 / 3600.0
    sigma_uv = sigma_w / base**0.4
    l_uv, l_w = h_ft / base**1.2 * 0.3048, h
    np.testing.assert_allclose(dryden_scales(h, flight_parameters(m)),
                               (l_uv, l_uv, l_w, sigma_uv, sigma_uv, sigma_w), rtol=1e-12)
    assert l_uv / mean_mps * 600 < duration_s
    turbulence = (rec.wind_at_quad_mps - mean) @ np.column_stack([along, across, [0, 0, 1]])
    np.testing.assert_array_equal(rec.wind_at_load_mps, rec.wind_at_quad_mps)
    ratio = turbulence.std(axis=0) / [sigma_uv, sigma_uv, sigma_w]
    np.testing.assert_allclose(ratio, 1.0, atol=0.10)
    np.testing.assert_allclose(turbulence.mean(axis=0) / [sigma_uv, sigma_uv, sigma_w], 0.0,
                               atol=0.2)
    dt_log = float(rec.time_s[1] - rec.time_s[0])

    def correlation(x: np.ndarray, lag: int) -> float:
        x = x - x.mean()
        return float(x[:-lag] @ x[lag:] / (x @ x))

    lag_uv, lag_w = round(l_uv / mean_mps / dt_log), round(l_w / mean_mps / dt_log)
    a_uv, a_w = lag_uv * dt_log * mean_mps / l_uv, lag_w * dt_log * mean_mps / l_w
    assert correlation(turbulence[:, 0], lag_uv) == pytest.approx(math.exp(-a_uv), abs=0.08)
    assert correlation(turbulence[:, 1], lag_uv) == pytest.approx(
        (1 - a_uv / 2) * math.exp(-a_uv), abs=0.08)
    assert correlation(turbulence[:, 2], lag_w) == pytest.approx(
        (1 - a_w / 2) * math.exp(-a_w), abs=0.08)


# ---------------------------------------------------------------------------------------------
# 6. sensors: what the controller sees


def _sensor_run(seed: int = 7):
    """Scenario 3 flying from its start to a hover 1.4 m away with a 250 Hz controller logged at
    250 Hz, every sensor on, delay 12 ms = 3 controller periods."""
    m = _hover3(**{"reference": {"kind": "hover", "position_m": [0.0, 0.0, -1.0]},
                   "sensors": SENSORS, "controller.rate_hz": 250.0, "sim.log_rate_hz": 250.0,
                   "sim.duration_s": 20.0, "sim.seed": seed})
    result = run_loop(m)
    assert result.status == "ok"
    return m, result.record


def _sensor_noise(seed: int, n_updates: int) -> np.ndarray:
    """The sensors' unit normals as numpy documents them: PCG64 on the second child of
    SeedSequence(seed), standard_normal in draw order (18 per controller update)."""
    child = np.random.SeedSequence(seed).spawn(2)[1]
    return np.random.Generator(np.random.PCG64(child)).standard_normal((n_updates, 18))


def _hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    p0, p1, p2, p3 = p.T
    q0, q1, q2, q3 = q.T
    return np.stack([p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
                     p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
                     p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
                     p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0], axis=1)


def _delayed(a: np.ndarray, d: int) -> np.ndarray:
    """a d samples earlier; before the first d samples, the initial value (the ring's start)."""
    return np.concatenate([np.repeat(a[:1], d, axis=0), a[:-d]])


def test_the_controller_sees_the_state_delay_s_earlier_plus_the_seeded_noise_to_the_bit():
    """/measured at each controller update = the true state 3 updates (12 ms) earlier + sigma
    times the sensors' stream regenerated here: position, velocity and body rate to the bit, the
    cable direction (r + sigma n)/|.| and the attitude q (x) (1, sigma n / 2)/|.| to 1e-15. At
    any other delay the equality fails: the delay is exactly delay_s."""
    seed = 7
    _m, rec = _sensor_run(seed)
    n = rec.n_samples
    d = 3
    noise = _sensor_noise(seed, n)  # one update per sample
    for field, true_field, sigma, cols in (
            ("measured_load_position_m", "load_position_m", SENSORS["position_noise_m"], 0),
            ("measured_load_velocity_mps", "load_velocity_mps", SENSORS["velocity_noise_mps"], 3),
            ("measured_body_rate_radps", "body_rate_radps", SENSORS["body_rate_noise_radps"],
             15)):
        measured, true = getattr(rec, field), getattr(rec, true_field)
        np.testing.assert_array_equal(measured, _delayed(true, d) + sigma * noise[:, cols:cols + 3],
                                      err_msg=field)
        for other in (1, 2, 4, 5, 6):
            assert not np.array_equal(measured, _delayed(true, other)
                                      + sigma * noise[:, cols:cols + 3]), (field, other)
    r = _delayed(rec.cable_direction, d) + SENSORS["cable_direction_noise_rad"] * noise[:, 9:12]
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    np.testing.assert_allclose(rec.measured_cable_direction, r, rtol=0, atol=1e-15)
    turn = np.column_stack([np.ones(n), 0.5 * SENSORS["attitude_noise_rad"] * noise[:, 12:15]])
    q = _hamilton(_delayed(rec.quad_orientation, d), turn)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    np.testing.assert_allclose(rec.measured_attitude, q, rtol=0, atol=1e-15)


def test_the_controller_acts_on_what_was_measured():
    """The logged control output of each update is the controller's law applied to the logged
    measurement (with the quadrotor velocity the sensors saw, regenerated from the seed, and the
    cable rate r x (v_l - v_q) / l it derives): the measurement logged is the one used."""
    from slungcli.sim.control import control
    from slungcli.sim.model import parameters

    seed = 7
    m, rec = _sensor_run(seed)
    noise = _sensor_noise(seed, rec.n_samples)
    vq = _delayed(rec.quad_velocity_mps, 3) + SENSORS["velocity_noise_mps"] * noise[:, 6:9]
    p = parameters(m.vehicle, m.controller).vector
    u = np.zeros(10)
    for k in range(0, rec.n_samples, 97):
        x = np.zeros(19)
        x[0:3], x[3:6] = rec.measured_load_position_m[k], rec.measured_load_velocity_mps[k]
        r = rec.measured_cable_direction[k]
        x[6:9] = r
        x[9:12] = np.cross(r, x[3:6] - vq[k]) / L_CABLE
        x[12:16], x[16:19] = rec.measured_attitude[k], rec.measured_body_rate_radps[k]
        ref = np.concatenate([rec.reference_position_m[k], rec.reference_velocity_mps[k],
                              rec.reference_acceleration_mps2[k]])
        control(x, ref, p, u)
        logged = np.concatenate([rec.force_n[k], rec.saturated_force_n[k], [rec.thrust_n[k]],
                                 rec.torque_nm[k]])
        np.testing.assert_allclose(u, logged, rtol=1e-12, atol=1e-12, err_msg=f"sample {k}")


def test_the_measurement_errors_have_the_sensors_standard_deviations():
    """The statistical form (no knowledge of the stream): (measured - true delay_s earlier) /
    sigma has standard deviation 1 within 3% (5000 updates x 3 axes: the standard error is
    0.6%) and mean 0 within 4 standard errors; the cable direction is off by an angle of rms
    sqrt(2) sigma (two components across it), the attitude by a rotation of rms sqrt(3) sigma."""
    _m, rec = _sensor_run(11)
    d = 3
    for field, true_field, sigma in (
            ("measured_load_position_m", "load_position_m", SENSORS["position_noise_m"]),
            ("measured_load_velocity_mps", "load_velocity_mps", SENSORS["velocity_noise_mps"]),
            ("measured_body_rate_radps", "body_rate_radps", SENSORS["body_rate_noise_radps"])):
        z = ((getattr(rec, field) - _delayed(getattr(rec, true_field), d)) / sigma)[d:]
        assert z.std() == pytest.approx(1.0, abs=0.03), field
        assert abs(z.mean()) < 4.0 / math.sqrt(z.size), field
    cos = np.sum(rec.measured_cable_direction * _delayed(rec.cable_direction, d), axis=1)[d:]
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    rms = math.sqrt(float(np.mean(angle**2)))
    assert rms / (math.sqrt(2.0) * SENSORS["cable_direction_noise_rad"]) == pytest.approx(
        1.0, abs=0.03)
    q_true = _delayed(rec.quad_orientation, d)[d:]
    q_true[:, 1:] *= -1.0  # the conjugate
    turn = _hamilton(q_true, rec.measured_attitude[d:])
    angle = 2.0 * np.arctan2(np.linalg.norm(turn[:, 1:], axis=1), np.abs(turn[:, 0]))
    rms = math.sqrt(float(np.mean(angle**2)))
    assert rms / (math.sqrt(3.0) * SENSORS["attitude_noise_rad"]) == pytest.approx(
        1.0, abs=0.03)


# ---------------------------------------------------------------------------------------------
# 7. determinism


def _write_yaml(path: Path, n: int, edit) -> Path:
    data = yaml.safe_load(scenario_path(n).read_text(encoding="utf-8"))
    edit(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def _noisy_hover(data: dict[str, Any], seed: int = 1) -> None:
    data["reference"] = {"kind": "hover", "position_m": [0.0, -1.0, -2.0]}
    data["environment"] = {"ground_altitude_m": -5.0, "wind": {
        "mean_mps": [5.0, 0.0, 0.0], "turbulence": {"model": "dryden", "intensity": "moderate"}}}
    data["vehicle"]["drag"] = {"load_drag_coefficient": 0.47, "load_area_m2": 0.01}
    data["sensors"] = {"position_noise_m": 0.002, "velocity_noise_mps": 0.01, "delay_s": 0.004}
    data["controller"]["rate_hz"] = 250
    data["sim"]["duration_s"] = 3.0
    data["sim"]["seed"] = seed


def test_same_seed_same_bytes_another_seed_other_bytes_and_a_rerun_from_the_log(
        call_slung, tmp_path: Path):
    one = _write_yaml(tmp_path / "one.yaml", 3, _noisy_hover)
    two = _write_yaml(tmp_path / "two.yaml", 3, lambda d: _noisy_hover(d, seed=2))
    logs = {}
    for name, mission in (("a", one), ("b", one), ("c", two)):
        out = tmp_path / f"{name}.mcap"
        code, _out, err = call_slung("sim", "-q", mission, "-o", out)
        assert code == 0, err
        logs[name] = out.read_bytes()
    code, _out, err = call_slung("sim", "-q", tmp_path / "a.mcap", "-o", tmp_path / "r.mcap")
    assert code == 0, err
    assert logs["a"] == logs["b"]
    assert logs["a"] != logs["c"]
    assert (tmp_path / "r.mcap").read_bytes() == logs["a"]
    # the seed is in the log, and the numbers differ, not only the metadata
    a, c = slung.read_log(tmp_path / "a.mcap"), slung.read_log(tmp_path / "c.mcap")
    assert a.metadata["seed"] == 1 and c.metadata["seed"] == 2  # typed (issue 17 D)
    assert not np.array_equal(a.record.wind_at_quad_mps, c.record.wind_at_quad_mps)
    assert not np.array_equal(a.record.measured_load_position_m,
                              c.record.measured_load_position_m)


def _array_fields(record: RunRecord) -> dict[str, np.ndarray]:
    return {f.name: getattr(record, f.name) for f in dataclasses.fields(record)
            if isinstance(getattr(record, f.name), np.ndarray)}


def _everything(seed: int = 3) -> slung.Mission:
    """Scenario 1 with every feature: rotors (they saturate) and their drag, quadrotor and load
    drag, the hybrid cable (the load thrown down at 4 m/s on a near-horizontal cable: slack from
    about 1.1 s, snaps from 1.3 s; the load may rise above the quadrotor), mean wind, a gust and
    Dryden turbulence, every sensor, a 500 Hz controller with a wrong model of the vehicle, a ground
    (reached at about 2 s: the run stops before)."""
    return slung.scenario(1).with_values({
        "vehicle.rotors": {**ROTORS, "max_speed_radps": 2500.0, "drag_coefficient": 1.0e-5,
                           "inflow_coefficient": 2.0e-5},
        "vehicle.drag": {"quad_coefficients": [0.01, 0.01, 0.02],
                         "load_drag_coefficient": 0.47, "load_area_m2": 0.01},
        "cable.model": "hybrid",
        "environment": {"air_density_kgpm3": 1.2, "ground_altitude_m": -5.0, "wind": {
            "mean_mps": [3.0, -1.0, 0.0],
            "gusts": [{"start_s": 0.1, "duration_s": 0.2, "peak_mps": [4.0, 0.0, 1.0]}],
            "turbulence": {"model": "dryden", "intensity": "moderate"}}},
        "sensors": {**SENSORS, "delay_s": 0.004},
        "controller.rate_hz": 500.0,
        "controller.model": {"quad_mass_kg": 1.05, "load_mass_kg": 0.16, "cable_length_m": 0.6},
        "initial_state.load_velocity_mps": [0.0, 0.0, -4.0], "sim.allow_load_above": True,
        "sim.seed": seed, "sim.duration_s": 1.9})


@pytest.mark.fallback
@pytest.mark.parametrize(("rate_hz", "log_rate_hz"), [(500.0, 100.0), (250.0, 100.0)])
def test_the_chunk_size_does_not_change_a_run_with_every_feature(rate_hz, log_rate_hz):
    """Chunks of 10 (7 rounded up to the log stride), 340 and 20000 steps: the random numbers
    are drawn chunk by chunk, and at 250 Hz the controller updates fall at different places in
    each chunk (4 steps per update, 10 per sample)."""
    m = _everything().with_values({"controller.rate_hz": rate_hz,
                                   "sim.log_rate_hz": log_rate_hz})
    runs = [run_loop(m, chunk_steps=c) for c in (7, 333, 20000)]
    names = [e.name for e in runs[0].record.events]
    assert {"slack", "snap"} <= set(names)
    first = _array_fields(runs[0].record)
    assert first["measured_load_position_m"].shape[0] > 0
    for other in runs[1:]:
        assert other.status == runs[0].status and other.simulated_s == runs[0].simulated_s
        assert ([e.message for e in other.record.events]
                == [e.message for e in runs[0].record.events])
        for name, value in _array_fields(other.record).items():
            assert value.shape == first[name].shape and np.array_equal(value, first[name]), name


# ---------------------------------------------------------------------------------------------
# 8. C against the Python reference


def test_compiled_and_pure_python_kernels_agree_bit_for_bit_with_every_feature(tmp_path: Path):
    """The run of `_everything` (both rotor layouts) with SLUNG_PURE_PYTHON=1 in a subprocess
    and with the compiled kernel here: every array of the record and every event equal."""
    if not kernel.COMPILED:
        pytest.skip("the compiled kernel is not built here: nothing to compare against")
    out = tmp_path / "pure.npz"
    code = textwrap.dedent(f"""
        import dataclasses, json, numpy as np
        from slungcli.sim import kernel
        from tests.test_flight_physics import _array_fields, _everything
        from slungcli.sim.closed_loop import run_loop
        assert not kernel.COMPILED
        arrays = {{}}
        for layout in ("x", "plus"):
            m = _everything().with_values({{"vehicle.rotors.layout": layout}})
            result = run_loop(m)
            for name, value in _array_fields(result.record).items():
                arrays[layout + "/" + name] = value
            arrays[layout + "/events"] = np.array(json.dumps(
                [(float(e.time_s), e.level, e.message, e.name) for e in result.record.events]))
        np.savez({str(out)!r}, **arrays)
    """)
    env = {**os.environ, "SLUNG_PURE_PYTHON": "1", "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH"))
                                         if p)}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120, check=False, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    import json

    pure = np.load(out)
    for layout in ("x", "plus"):
        result = run_loop(_everything().with_values({"vehicle.rotors.layout": layout}))
        compiled = _array_fields(result.record)
        assert compiled["motor_speed_radps"].shape[0] > 0
        for name, value in compiled.items():
            np.testing.assert_array_equal(pure[f"{layout}/{name}"], value,
                                          err_msg=f"{layout}: {name}")
        events = [[float(e.time_s), e.level, e.message, e.name] for e in result.record.events]
        assert json.loads(str(pure[f"{layout}/events"])) == events


# ---------------------------------------------------------------------------------------------
# 9. the ground


def _crash(data: dict[str, Any]) -> None:
    data["environment"] = {"ground_altitude_m": 0.9}
    data["cable"] = {"model": "hybrid"}
    data["sim"]["duration_s"] = 2.0


@pytest.mark.fallback
def test_a_load_that_falls_to_the_ground_ends_the_run_crashed(call_slung, tmp_path: Path):
    """Scenario 1's load starts at z = 1 m, at rest, on a near-horizontal cable that goes slack
    at once: it falls freely, and reaches a ground at 0.9 m after sqrt(2 * 0.1 m / g) = 0.1428 s,
    so the first step at or below it ends at 0.143 s (a step or two later at most for the 2 ms
    the cable is taut first). `slung sim` exits 1 and `slung analyze` fails the run's status."""
    mission = _write_yaml(tmp_path / "crash.yaml", 1, _crash)
    out = tmp_path / "crash.mcap"
    code, _out, err = call_slung("sim", "-q", mission, "-o", out)
    assert code == 1, err
    assert "crashed" in err and "the load hit the ground" in err
    run = slung.read_log(out)
    assert run.metadata["status"] == "crashed"
    (crash,) = [e for e in run.events if e.name == "crash"]
    assert crash.level == "error" and "the load" in crash.message
    fall_s = math.sqrt(2 * 0.1 / G)
    assert fall_s <= crash.time_s <= fall_s + 0.003
    assert f"t = {crash.time_s:.3f} s" in crash.message
    assert float(run.metadata["simulated_s"]) == pytest.approx(crash.time_s)
    assert np.all(run.record.load_position_m[:, 2] > 0.9)  # the log stops there
    code, stdout, err = call_slung("analyze", out, "--json", "-")
    assert code == 1, err
    report = yaml.safe_load(stdout)
    (status,) = [c for c in report["runs"][0]["criteria"] if c["name"] == "run.status"]
    assert not status["passed"] and status["value"] == "crashed"


@pytest.mark.fallback
def test_a_quadrotor_that_descends_into_the_ground_is_named():
    """The load above the quadrotor (allowed), both moving down at 2 m/s, 0.1 m above the
    ground: the quadrotor hits it first, within 0.1 m / 2 m/s = 0.05 s and a few steps of
    the controller's braking; the event names it."""
    m = slung.scenario(1).with_values({
        "cable.model": "hybrid", "sim.duration_s": 1.0, "sim.allow_load_above": True,
        "environment.ground_altitude_m": -0.25,
        "initial_state.load_position_m": [0.0, 0.0, 0.5],
        "initial_state.load_velocity_mps": [0.0, 0.0, -2.0],
        "initial_state.cable_direction": [0.0, 0.0, 1.0],
        "initial_state.cable_angular_velocity_radps": [0.0, 0.0, 0.0]})
    result = run_loop(m)
    assert result.status == "crashed"
    (crash,) = [e for e in result.record.events if e.name == "crash"]
    assert "the quadrotor hit the ground" in crash.message
    assert 0.05 <= crash.time_s <= 0.1
    assert result.simulated_s == pytest.approx(crash.time_s)


def test_slung_sim_says_the_log_is_marked_crashed(call_slung, tmp_path: Path):
    mission = _write_yaml(tmp_path / "crash.yaml", 1, _crash)
    code, _out, err = call_slung("sim", mission, "-o", tmp_path / "crash.mcap")
    assert code == 1
    assert "log marked diverged" not in err
    assert "log marked crashed" in err
