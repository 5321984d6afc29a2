"""The hover check of a real flight (sim/stability_flight.py): motor lag, the controller rate, the
sensor delay and the controller's model mismatch.

The references are independent of the linearisation: today's continuous check (the limits tau_m
-> 0 and rate -> 1/dt), the analytic altitude offset of a mass error, and the simulator (RK4
with the controller held between updates and the delay ring buffer): the growth rate of a
perturbation on either side of the rate and delay thresholds, and a free swing decay with
motor lag analysed by linear prediction (Prony).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from slungcli.mission import HoverReference, InitialState, load_mission_file, scenario_path
from slungcli.mission.types import ControllerModel, Rotors, Sensors
from slungcli.sim.closed_loop import run_loop
from slungcli.sim.stability import check_hover

DT = 0.001  # scenario 3's step
ROTORS = Rotors("x", 0.2, 1.0e-5, 1.5e-7, 0.0, 1500.0, 0.02)  # thrust-to-weight 8


@pytest.fixture(scope="module")
def scenario3():
    return load_mission_file(scenario_path(3))


def replace(mission, vehicle=None, sensors=None, sim=None, **controller):
    return dataclasses.replace(
        mission, vehicle=vehicle or mission.vehicle,
        sensors=sensors if sensors is not None else mission.sensors,
        sim=sim or mission.sim,
        controller=dataclasses.replace(mission.controller, **controller))


def with_rotors(mission, **changes):
    return dataclasses.replace(mission.vehicle, rotors=dataclasses.replace(ROTORS, **changes))


def nearest_relative_errors(reference: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.array([np.min(np.abs(values - r)) / abs(r) for r in reference])


def hover_run(mission, duration_s: float, log_rate_hz: float = 200.0, **initial):
    m = dataclasses.replace(mission, reference=HoverReference((0.0, 0.0, 1.0)),
                            initial_state=InitialState((0.0, 0.0, 1.0), **initial),
                            sim=dataclasses.replace(mission.sim, duration_s=duration_s,
                                                    log_rate_hz=log_rate_hz))
    return m


# ---------------------------------------------------------------------------------------------
# Limits: today's continuous check


def test_missions_without_the_new_keys_keep_the_continuous_check(scenario3) -> None:
    report = check_hover(scenario3)
    assert report.flight is None and report.left_out == () and not report.drag
    assert len(report.eigenvalues) == 15


def test_controller_at_every_step_converges_to_the_continuous_eigenvalues(scenario3) -> None:
    """rate = 1/dt: the sampled-data loop differs from the continuous one by O(dt) (the hold acts
    as a delay of dt/2, a relative change of about |lambda| dt / 2 in a mode), so every
    continuous eigenvalue has a discrete twin within 1% at 1 ms, and the error halves with dt."""
    continuous = check_hover(scenario3).eigenvalues
    errors = []
    for dt in (DT, DT / 2):
        m = replace(scenario3, sim=dataclasses.replace(scenario3.sim, dt_s=dt), rate_hz=1.0 / dt)
        report = check_hover(m)
        assert report.flight.discrete and report.flight.control_every == 1
        assert report.flight.n_states == 15 and report.flight.zero_modes == 0
        errors.append(nearest_relative_errors(continuous, report.eigenvalues).max())
    assert errors[0] < 0.01
    assert 1.6 < errors[0] / errors[1] < 2.5


def test_a_fast_motor_converges_to_the_continuous_eigenvalues(scenario3) -> None:
    """tau_m -> 0: the 15 eigenvalues of today's check come back (within O(tau_m)), and the
    four motor modes sit at -1/tau_m (W' = (W_cmd - W)/tau_m to first order, rotors.py)."""
    continuous = check_hover(scenario3).eigenvalues
    report = check_hover(dataclasses.replace(scenario3,
                                             vehicle=with_rotors(scenario3,
                                                                 time_constant_s=1e-5)))
    assert len(report.eigenvalues) == 19
    assert nearest_relative_errors(continuous, report.eigenvalues).max() < 1e-3
    motors = report.eigenvalues[np.abs(report.eigenvalues + 1e5) < 0.05 * 1e5]
    assert len(motors) == 4
    assert not report.flight.hover_saturated
    # all four rotors carry the weight: sqrt((m_q + m_l) g / (4 k))
    assert report.flight.hover_speed_radps == pytest.approx(np.sqrt(1.146 * 9.81 / 4e-5))


# ---------------------------------------------------------------------------------------------
# Thresholds, and the simulator on either side of them


def envelope_slope(record, start_s: float, end_s: float) -> float:
    """The growth rate (1/s) of the roll-rate oscillation: ln of its peak per 1 s window."""
    t, w = record.time_s, record.body_rate_radps[:, 0]
    starts = np.arange(start_s, end_s - 0.5, 1.0)
    peaks = [np.abs(w[(t >= a) & (t < a + 1.0)]).max() for a in starts]
    return float(np.polyfit(starts + 0.5, np.log(peaks), 1)[0])


def rate_mission(mission, every: int):
    return replace(mission, rate_hz=1.0 / (every * DT))


def delay_mission(mission, steps: int):
    return replace(mission, sensors=Sensors(delay_s=steps * DT))


@pytest.mark.parametrize("make,stable_at,unstable_at", [(rate_mission, 89, 90),
                                                        (delay_mission, 31, 32)])
def test_slow_controller_or_long_delay_destabilises_and_the_simulator_agrees(
        scenario3, make, stable_at: int, unstable_at: int) -> None:
    """Scenario 3 is stable up to a control period of 89 steps (11.2 Hz) and a sensor delay of
    31 ms; one step more and the attitude mode (~27 rad/s) grows. The simulator, started with a
    small roll rate, shows the same: its oscillation decays at the first and grows at the
    second, at the predicted rates (within 0.01 1/s)."""
    for steps, stable in ((stable_at, True), (unstable_at, False)):
        m = hover_run(make(scenario3, steps), 12.0, body_rate_radps=(1e-3, 0.0, 0.0))
        report = check_hover(m)
        assert report.stable is stable, steps
        assert report.flight.discrete
        record = run_loop(m).record
        slope = envelope_slope(record, 4.0, 12.0)
        assert (slope < 0) is stable
        assert slope == pytest.approx(report.max_real_part, abs=0.01)
    # far below the thresholds the delay and the rate change the check little
    assert check_hover(rate_mission(scenario3, 2)).max_real_part == pytest.approx(
        check_hover(scenario3).max_real_part, rel=1e-3)


def test_delay_not_a_whole_number_of_periods(scenario3) -> None:
    """D = 5 steps with 2 steps per update: ceil(5/2) = 3 held commands in flight (12 states),
    the update reading the state one step into a period. The attitude mode of the check is the
    one in the simulated roll rate (linear prediction on a 1 kHz log)."""
    m = hover_run(replace(scenario3, rate_hz=500.0, sensors=Sensors(delay_s=0.005)), 2.0,
                  log_rate_hz=1000.0, body_rate_radps=(1e-3, 0.0, 0.0))
    report = check_hover(m)
    assert report.flight.delay_steps == 5 and report.flight.delay_periods == 3
    assert report.flight.n_states == 15 + 4 * 3
    attitude = [md.eigenvalue for md in report.modes
                if 15 < md.eigenvalue.imag < 40 and md.swing_share < 0.05]
    assert len(attitude) == 2  # roll and pitch
    poles = prony_rates(run_loop(m).record.body_rate_radps[:, 0], 1000.0, 16)
    measured = poles[np.argmin(np.abs(poles - attitude[0]))]
    assert abs(measured - attitude[0]) < 0.01 * abs(attitude[0])


# ---------------------------------------------------------------------------------------------
# Model mismatch


@pytest.mark.parametrize("model", [ControllerModel(load_mass_kg=0.2),
                                   ControllerModel(quad_mass_kg=0.9, cable_length_m=0.8)])
def test_mass_error_gives_the_analytic_altitude_offset(scenario3, model) -> None:
    """At rest, hanging and level, the thrust is |f^n| = m_c (g + kp_z e_z) (eq. 9 with the
    controller's total mass m_c) and must carry the true weight m g: e_z = (m - m_c) g /
    (m_c kp_z), with no horizontal offset (and none from the cable length). The simulator
    settles there."""
    m_true, g, kp_z = 1.146, 9.81, -4.0
    m_c = (model.quad_mass_kg or 1.0) + (model.load_mass_kg or 0.146)
    e_z = (m_true - m_c) * g / (m_c * kp_z)
    mission = hover_run(replace(scenario3, model=model), 40.0, log_rate_hz=10.0)
    report = check_hover(mission)
    assert report.stable
    np.testing.assert_allclose(report.flight.offset_m, [0.0, 0.0, e_z], atol=1e-9)
    record = run_loop(mission).record
    np.testing.assert_allclose(record.load_position_m[-1], [0.0, 0.0, 1.0 + e_z], atol=1e-6)


def test_cable_length_error_changes_the_modes_not_the_hover(scenario3) -> None:
    """With sensors the cable rate is r x (v_l - v_q) / l_model: a wrong length scales the swing
    damping the controller applies, not the equilibrium."""
    plain = check_hover(replace(scenario3, sensors=Sensors()))
    wrong = check_hover(replace(scenario3, sensors=Sensors(),
                                model=ControllerModel(cable_length_m=1.3)))
    np.testing.assert_allclose(wrong.flight.offset_m, 0.0, atol=1e-12)
    assert abs(wrong.swing_mode.eigenvalue - plain.swing_mode.eigenvalue) > 0.05


# ---------------------------------------------------------------------------------------------
# Motor lag: the swing mode against a simulated free decay


def prony_rates(signal: np.ndarray, rate_hz: float, order: int) -> np.ndarray:
    """Continuous-time poles of a sum of damped exponentials by linear prediction (least
    squares), s = ln(z) * rate."""
    rows = np.array([signal[k:k + order][::-1] for k in range(len(signal) - order)])
    coeffs = np.linalg.lstsq(rows, signal[order:], rcond=None)[0]
    z = np.roots(np.concatenate([[1.0], -coeffs]))
    return np.log(z.astype(complex)) * rate_hz


def test_swing_mode_with_motor_lag_matches_a_simulated_free_decay(scenario3) -> None:
    """Rotors with a slow motor (tau_m 0.03 s; 0.04 s is unstable at 250 Hz) and a 250 Hz
    controller: the swing of a free decay (the cable started at 0.05 rad/s), analysed by linear
    prediction, has check's swing mode within 0.2%, and is at least 3x closer to it than to
    today's mode without lag and sampling (which differs by 0.7%)."""
    m = replace(scenario3, vehicle=with_rotors(scenario3, time_constant_s=0.03), rate_hz=250.0)
    m = hover_run(m, 6.0, log_rate_hz=100.0, cable_angular_velocity_radps=(0.0, 0.05, 0.0))
    report = check_hover(m)
    assert report.stable and report.flight.discrete and report.flight.control_every == 4
    swing = report.swing_mode.eigenvalue
    result = run_loop(m)
    assert result.status == "ok"
    poles = prony_rates(result.record.cable_direction[:, 0], 100.0, 16)
    measured = poles[np.argmin(np.abs(poles - swing))]
    assert abs(measured - swing) < 0.002 * abs(swing)
    assert abs(measured.imag - swing.imag) < 0.01 * swing.imag  # frequency within 1%
    today = check_hover(scenario3).swing_mode.eigenvalue
    assert abs(measured - today) > 3 * abs(measured - swing)
    slower = replace(scenario3, vehicle=with_rotors(scenario3, time_constant_s=0.04),
                     rate_hz=250.0)
    assert not check_hover(slower).stable


def test_rotors_that_cannot_carry_the_weight_are_not_stable(scenario3) -> None:
    weak = with_rotors(scenario3, max_speed_radps=300.0)  # 4 k w^2 = 3.6 N < 11.2 N
    report = check_hover(dataclasses.replace(scenario3, vehicle=weak))
    assert report.flight.hover_saturated and not report.stable


# ---------------------------------------------------------------------------------------------
# slung check


FLIGHT_KEYS = """
sensors: {position_noise_m: 0.002, delay_s: 0.004}
environment:
  wind:
    mean_mps: [3.0, 0.0, 0.0]
    gusts: [{start_s: 10.0, duration_s: 2.0, peak_mps: [4.0, 0.0, 0.0]}]
    turbulence: {model: dryden, intensity: moderate}
"""


def flight_text(extra_controller: str = "  rate_hz: 500\n") -> str:
    text = scenario_path(3).read_text()
    text = text.replace("  delta: 0.001\n", "  delta: 0.001\n" + extra_controller)
    text = text.replace("  gravity_mps2: 9.81\n", """  gravity_mps2: 9.81
  rotors: {layout: x, arm_length_m: 0.2, thrust_coefficient: 1.0e-5,
           torque_coefficient: 1.5e-7, min_speed_radps: 0, max_speed_radps: 1500,
           time_constant_s: 0.02}
  drag: {quad_coefficients: [0.01, 0.01, 0.02]}
""")
    return text + FLIGHT_KEYS


def test_slung_check_of_a_real_flight_mission(call_slung, write_mission) -> None:
    path = write_mission(flight_text("  rate_hz: 500\n  model: {load_mass_kg: 0.2}\n"))
    code, out, err = call_slung("check", path)
    assert code == 0, err
    assert "discrete time at 500 Hz (every 2 steps of 1 ms" in out
    assert "sensor delay 4 ms (4 steps)" in out
    assert "motors: lag 0.02 s" in out
    assert "load_mass_kg 0.2 (true 0.146)" in out and "+0.1104" in out
    assert "leaves out: wind (mean 3 m/s, 1 gust, Dryden moderate), sensor noise" in out
    assert "no linear term at hover" in out
    code, out, err = call_slung("check", path, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["flight"]["discrete"] and doc["flight"]["control_rate_hz"] == pytest.approx(500)
    assert doc["flight"]["delay_steps"] == 4
    assert doc["flight"]["offset_m"][2] == pytest.approx((1.146 - 1.2) * 9.81 / (1.2 * -4.0))
    assert all(np.hypot(*z) < 1.0 for z in doc["flight"]["z_eigenvalues"])
    assert doc["leaves_out"] == ["wind (mean 3 m/s, 1 gust, Dryden moderate)", "sensor noise"]


def test_slung_check_slow_controller_is_unstable(call_slung, write_mission) -> None:
    code, out, err = call_slung("check", write_mission(flight_text("  rate_hz: 10\n")))
    assert code == 1, err
    assert "UNSTABLE" in out and "discrete time at 10 Hz" in out


def test_slung_check_of_a_vehicle_that_cannot_hover_is_not_flyable(call_slung,
                                                                    write_mission) -> None:
    """Issue 17 A.5: rotors that give less than the weight have no hover to linearise about:
    NOT FLYABLE with the thrust-to-weight, exit 1, and no modes (no eigenvalue table, no swing
    mode), in text and JSON."""
    # 4 k w_max^2 / ((m_q + m_l) g) with k = 1e-5, m = 1.146 kg: w_max for a ratio of 0.894
    w_max = (0.894 * 1.146 * 9.81 / 4e-5) ** 0.5
    text = flight_text().replace("max_speed_radps: 1500", f"max_speed_radps: {w_max:.6f}")
    path = write_mission(text)
    code, out, err = call_slung("check", path)
    assert code == 1, err
    assert "NOT FLYABLE: the rotors cannot carry the hover (thrust-to-weight 0.894)" in out
    assert "UNSTABLE" not in out and "swing mode" not in out and "eigenvalue" not in out
    assert "cannot lift the vehicle" in err  # the mission's own warning, still said
    code, out, err = call_slung("check", path, "--json")
    assert code == 1, err
    doc = json.loads(out)
    assert doc["flyable"] is False and doc["stable"] is False
    assert doc["thrust_to_weight"] == pytest.approx(0.894, abs=1e-6)
    assert doc["eigenvalues"] == [] and doc["swing_mode"] is None
    # a vehicle that can: flyable, with its modes
    code, out, err = call_slung("check", write_mission(flight_text(), "ok.yaml"), "--json")
    assert code == 0 and json.loads(out)["flyable"] is True


def test_check_json_names_the_real_part_as_everywhere_else(call_slung) -> None:
    """Issue 17 D: one name per quantity: `stability.max_real_part_1ps` in analyze and the log,
    `max_real_part_1ps` in check --json (it said `max_real_part_per_s`)."""
    code, out, err = call_slung("check", "--scenario", "3", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert "max_real_part_1ps" in doc and "max_real_part_per_s" not in doc
