"""Metrics on synthetic runs whose answers are known in closed form.

Expected values come from formulas (damped oscillator, second-order step response, sine
integrals) or from an independent dense evaluation of the closed-form signal, never from the code
under test. Each tolerance is stated next to its assertion, with why it is that size.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from scipy.optimize import brentq
from synthetic_runs import (
    GRAVITY_MPS2,
    LOAD_MASS_KG,
    QUAD_MASS_KG,
    damped,
    damped_swing_record,
    grid,
    make_record,
    path_run,
    planar_swing,
    waypoint_steps_record,
)

from slungcli.analysis.metrics import METRICS, metric_info, metric_names
from slungcli.analysis.params import AnalysisParams, params_from_mission
from slungcli.analysis.run_metrics import analyze_record, compute_metrics
from slungcli.analysis.signals import extrema, settling_time_s, time_below
from slungcli.analysis.swing import (
    damping_ratio_from_decrement,
    pendulum_frequency_radps,
    swing_decay,
    swing_growth,
)
from slungcli.analysis.tracking import phase_spans, waypoint_results
from slungcli.analysis.window import window_record
from slungcli.log.record import Event

PARAMS = AnalysisParams(load_mass_kg=LOAD_MASS_KG, quad_mass_kg=QUAD_MASS_KG,
                        gravity_mps2=GRAVITY_MPS2)


def log_decrement(zeta: float) -> float:
    """delta = 2 pi zeta / sqrt(1 - zeta^2), per full cycle."""
    return 2.0 * math.pi * zeta / math.sqrt(1.0 - zeta**2)


# ---------------------------------------------------------------------------------------------
# Swing: envelope decay, frequency, settling


@pytest.mark.parametrize(("zeta", "omega_n", "component"),
                         [(0.05, 3.9, 0), (0.12, 5.5, 1), (0.25, 4.5, 0)])
def test_damped_swing_decrement_damping_ratio_and_frequency(zeta, omega_n, component):
    rec = damped_swing_record(zeta, omega_n, amplitude=0.3, component=component)
    m = compute_metrics(rec, PARAMS)
    omega_d = omega_n * math.sqrt(1.0 - zeta**2)
    # Peaks are parabola-refined on 100 Hz samples: 1 % on delta, 0.2 % on frequency.
    assert m["swing.log_decrement"] == pytest.approx(log_decrement(zeta), rel=0.01)
    assert m["swing.damping_ratio"] == pytest.approx(zeta, rel=0.01)
    assert m["swing.decay_rate_1ps"] == pytest.approx(zeta * omega_n, rel=0.01)
    assert m["swing.frequency_radps"] == pytest.approx(omega_d, rel=0.002)
    assert m["swing.frequency_hz"] == pytest.approx(omega_d / (2 * math.pi), rel=0.002)
    assert m["swing.decay_peak_count"] >= 3
    decay = swing_decay(rec)
    assert decay.component == ("r1", "r2")[component]
    # the fitted envelope passes through the amplitudes it was fitted to
    envelope = np.exp(decay.envelope_log_intercept - decay.decay_rate_1ps * decay.peak_times_s)
    np.testing.assert_allclose(decay.amplitudes, envelope, rtol=0.02)
    np.testing.assert_allclose(np.abs(decay.peak_values), decay.amplitudes, rtol=0.05)


def test_decrement_ignores_offset_drift_and_noise_below_the_floor():
    # A quasi-static cable tilt that drifts (0.1 + 0.01 t) and noise of 2e-4 (floor 1e-3).
    rec = damped_swing_record(0.1, 4.0, amplitude=0.2, offset=0.1, drift_per_s=0.01, noise=2e-4)
    m = compute_metrics(rec, PARAMS)
    assert m["swing.damping_ratio"] == pytest.approx(0.1, rel=0.02)
    assert m["swing.frequency_radps"] == pytest.approx(4.0 * math.sqrt(0.99), rel=0.005)


def test_decrement_uses_the_decaying_part_only():
    # Decay with zeta 0.1 from t = 0, then a second, more damped excitation from t = 12 s (as at
    # the next waypoint): the first decay is the one reported.
    t = grid(24.0)
    wn, z2 = 4.0, 0.35
    second = np.where(t >= 12.0, 0.1 * np.exp(-z2 * wn * (t - 12.0))
                      * np.sin(wn * math.sqrt(1 - z2**2) * (t - 12.0)), 0.0)
    rec = make_record(t, cable_direction=planar_swing(t, damped(t, 0.3, 0.1, wn) + second))
    decay = swing_decay(rec)
    assert decay.damping_ratio == pytest.approx(0.1, rel=0.02)
    assert decay.peak_times_s.max() < 12.0


def test_damping_ratio_inverts_the_decrement():
    for zeta in (0.01, 0.2, 0.7):
        assert damping_ratio_from_decrement(log_decrement(zeta)) == pytest.approx(zeta, rel=1e-12)


def test_no_oscillation_gives_no_decrement():
    rec = make_record(grid(10.0))
    m = compute_metrics(rec, PARAMS)
    for name in ("swing.log_decrement", "swing.damping_ratio", "swing.frequency_radps",
                 "swing.frequency_hz", "swing.frequency_ratio", "swing.decay_rate_1ps"):
        assert m[name] is None, name
    assert m["swing.decay_peak_count"] == 0
    assert m["swing.settling_time_s"] == 0.0
    assert m["swing.peak_deg"] == 0.0


def test_pendulum_frequency_is_sqrt_g_over_l():
    rec = damped_swing_record(0.1, 4.0)
    m = compute_metrics(rec, AnalysisParams(gravity_mps2=3.71))
    assert m["swing.pendulum_frequency_radps"] == pytest.approx(math.sqrt(3.71 / 0.65))
    assert m["swing.frequency_ratio"] == pytest.approx(
        4.0 * math.sqrt(0.99) / math.sqrt(3.71 / 0.65), rel=0.002)
    assert pendulum_frequency_radps(9.81, 1.0) == pytest.approx(math.sqrt(9.81))


def test_swing_settling_time_matches_the_last_threshold_crossing():
    zeta, wn, amp = 0.1, 4.0, 0.3
    rec = damped_swing_record(zeta, wn, amplitude=amp, duration_s=20.0)
    m = compute_metrics(rec, PARAMS)
    # angle < 2 deg  <=>  |r1| < sin(2 deg); find the last crossing of the closed form on a dense
    # grid, then refine it with brentq.
    s = math.sin(math.radians(2.0))

    def f(t):
        return abs(damped(np.asarray(t, float), amp, zeta, wn)) - s

    dense = np.linspace(0.0, 20.0, 2_000_001)
    above = np.flatnonzero(f(dense) >= 0)
    i = int(above[-1])
    expected = brentq(f, dense[i], dense[i + 1], xtol=1e-12)
    # linear interpolation between 100 Hz samples: well under 1 ms here
    assert m["swing.settling_time_s"] == pytest.approx(expected, abs=1e-3)
    # and it lies where the envelope says: within half a period before the envelope crossing
    envelope = math.log(amp / s) / (zeta * wn)
    assert envelope - math.pi / (wn * math.sqrt(1 - zeta**2)) <= expected <= envelope


def test_swing_peak_and_residual():
    zeta, wn, amp = 0.1, 4.0, 0.3
    rec = damped_swing_record(zeta, wn, amplitude=amp, duration_s=20.0)
    m = compute_metrics(rec, AnalysisParams(residual_window_s=5.0))
    assert m["swing.peak_deg"] == pytest.approx(math.degrees(math.asin(amp)), rel=1e-12)
    assert m["swing.peak_time_s"] == 0.0
    dense = np.linspace(15.0, 20.0, 500_001)
    expected = math.degrees(math.asin(np.max(np.abs(damped(dense, amp, zeta, wn)))))
    # sampled max vs true max: A w^2 dt^2 / 8 is about 3e-6 rad here
    assert m["swing.residual_deg"] == pytest.approx(expected, abs=1e-3)


def test_swing_never_settles():
    rec = damped_swing_record(0.01, 4.0, amplitude=0.3, duration_s=10.0)
    assert compute_metrics(rec)["swing.settling_time_s"] is None


def test_extrema_ignore_noise_below_the_hysteresis():
    t = grid(10.0)
    noise = 1e-4 * np.random.default_rng(0).standard_normal(t.shape[0])
    times, _ = extrema(t, noise, 1e-3)
    assert times.size == 0
    times, values = extrema(t, np.sin(2 * math.pi * t) + noise, 1e-3)
    assert times.size == 20  # 10 maxima and 10 minima inside (0, 10)
    assert np.all(np.abs(np.abs(values) - 1.0) < 1e-3)


# ---------------------------------------------------------------------------------------------
# Cable tension, thrust, attitude, effort


def test_tension_slack_intervals_and_time():
    period, t0_n, amp = 2.0, LOAD_MASS_KG * GRAVITY_MPS2, 3.0
    omega = 2 * math.pi / period
    t = grid(10.0, 1000.0)
    rec = make_record(t, tension_n=t0_n + amp * np.sin(omega * t))
    m = compute_metrics(rec, PARAMS)
    # slack where sin(omega t) <= -T0 / A: an interval of (pi - 2 asin(T0 / A)) / omega per
    # period, centred on t = 1.5 + 2 k: five of them in 10 s
    per_period = (math.pi - 2 * math.asin(t0_n / amp)) / omega
    assert m["tension.slack_count"] == 5
    assert m["tension.slack_time_s"] == pytest.approx(5 * per_period, abs=1e-5)
    assert m["tension.min_n"] == pytest.approx(t0_n - amp, abs=1e-9)
    assert m["tension.max_n"] == pytest.approx(t0_n + amp, abs=1e-9)
    # time-weighted mean over whole periods is the offset
    assert m["tension.mean_n"] == pytest.approx(t0_n, abs=1e-9)
    assert m["tension.static_n"] == pytest.approx(0.146 * 9.81)
    assert m["tension.peak_to_static"] == pytest.approx((t0_n + amp) / (0.146 * 9.81))


def test_time_below_on_a_piecewise_linear_signal():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    y = np.array([1.0, -1.0, 1.0, 0.0, 0.0, 2.0])
    total, count = time_below(t, y, 0.0)
    # 0.5 .. 1.5 below zero, then 3 .. 4 at zero (slack counts tension <= 0)
    assert total == pytest.approx(2.0)
    assert count == 2


def test_thrust_extremes_and_impulse():
    a, b, c, w, d = 12.0, 0.1, 2.0, 2.0, 10.0
    t = grid(d)
    rec = make_record(t, thrust_n=a + b * t + c * np.sin(w * t))
    m = compute_metrics(rec, PARAMS)
    expected = a * d + b * d**2 / 2 + c * (1 - math.cos(w * d)) / w
    # trapezoid error c w^2 D dt^2 / 12 ~ 7e-5 N s out of 125 N s
    assert m["effort.thrust_impulse_ns"] == pytest.approx(expected, rel=1e-5)
    hover = (QUAD_MASS_KG + LOAD_MASS_KG) * GRAVITY_MPS2
    assert m["thrust.hover_n"] == pytest.approx(hover)
    dense = np.linspace(0, d, 1_000_001)
    profile = a + b * dense + c * np.sin(w * dense)
    assert m["thrust.max_n"] == pytest.approx(profile.max(), abs=1e-3)
    assert m["thrust.min_n"] == pytest.approx(profile.min(), abs=1e-3)
    assert m["thrust.max_to_hover"] == pytest.approx(profile.max() / hover, abs=1e-4)


def test_torque_peak_tilt_and_inverted_time():
    d = 10.0
    t = grid(d)
    torque = np.column_stack([3.0 * np.cos(t), 4.0 * np.sin(t), np.zeros_like(t)])
    tilt = 120.0 * np.sin(math.pi * t / d)
    rec = make_record(t, torque_nm=torque, tilt_deg=tilt)
    m = compute_metrics(rec)
    assert m["torque.peak_nm"] == pytest.approx(4.0, abs=1e-3)  # at t = pi / 2
    assert m["attitude.max_tilt_deg"] == pytest.approx(120.0)
    # tilt > 90 deg while sin(pi t / D) > 0.75
    assert m["attitude.inverted_time_s"] == pytest.approx(
        d * (math.pi - 2 * math.asin(0.75)) / math.pi, abs=1e-3)


# ---------------------------------------------------------------------------------------------
# Tracking


def test_rms_max_final_of_a_known_error():
    a, period = 0.2, 4.0
    t = grid(20.0)
    err = np.zeros((t.shape[0], 3))
    err[:, 0] = a * np.sin(2 * math.pi * t / period)
    rec = make_record(t, load_position_error_m=err)
    m = compute_metrics(rec)
    assert m["tracking.rms_m"] == pytest.approx(a / math.sqrt(2), rel=1e-9)  # whole periods
    assert m["tracking.max_m"] == pytest.approx(a)
    assert m["tracking.final_m"] == pytest.approx(0.0, abs=1e-12)


def test_tracking_settling_time_of_an_exponential():
    t = grid(20.0)
    err = np.zeros((t.shape[0], 3))
    err[:, 1] = 1.0 * np.exp(-t / 2.0)
    rec = make_record(t, load_position_error_m=err)
    m = compute_metrics(rec, AnalysisParams(tracking_tolerance_m=0.05))
    assert m["tracking.settling_time_s"] == pytest.approx(2.0 * math.log(1.0 / 0.05), abs=1e-3)
    assert settling_time_s(t, np.full(t.shape, 1.0), 0.5) is None


def test_step_response_overshoot_and_phase_change_arrival():
    zeta, wn = 0.3, 2.0
    p0 = np.array([0.0, 0.0, 1.0])
    w1, w2 = np.array([2.0, 1.0, 3.0]), np.array([-4.0, 5.0, 3.5])
    switch = 10.0
    rec = waypoint_steps_record(np.array([w1, w2]), [switch], zeta, wn, p0, 25.0)
    m = compute_metrics(rec)
    ratio = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))  # overshoot of a unit step
    assert m["tracking.waypoint_1_overshoot_m"] == pytest.approx(3.0 * ratio, abs=1e-4)
    assert m["tracking.waypoint_1_arrival_s"] == pytest.approx(switch)
    # the second step starts where the first had got to at t = 10 s (closed form again)
    sigma, wd = zeta * wn, wn * math.sqrt(1 - zeta**2)
    y10 = 1 - math.exp(-sigma * switch) * (math.cos(wd * switch)
                                            + zeta / math.sqrt(1 - zeta**2) * math.sin(wd * switch))
    origin = p0 + (w1 - p0) * y10
    assert m["tracking.waypoint_2_overshoot_m"] == pytest.approx(
        float(np.linalg.norm(w2 - origin)) * ratio, abs=1e-4)
    # the last waypoint: first time within 0.1 m and slower than 0.1 m/s, after its overshoot
    arrival = m["tracking.waypoint_2_arrival_s"]
    assert arrival is not None and switch + math.pi / wd < arrival < 25.0


def test_arrival_from_events_wins_over_the_phase_change():
    p0, w1, w2 = np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    events = (Event(7.25, "info", "reached waypoint 1 at t = 7.25 s; now waypoint 2", "waypoint"),
              Event(8.0, "info", "waypoint 12 reached", "waypoint"))
    rec = waypoint_steps_record(np.array([w1, w2]), [10.0], 0.5, 2.0, p0, 20.0, events=events)
    first, second = waypoint_results(rec)
    assert first.arrival_s == 7.25
    # "now waypoint 2" is not an arrival at waypoint 2: that comes from the data (the phase
    # lasts to the end, so tolerance and speed decide)
    assert second.arrival_s is not None and second.arrival_s > 10.0
    rec = waypoint_steps_record(np.array([w1, w2]), [10.0], 0.5, 2.0, p0, 20.0,
                                events=(Event(6.5, "info", "Waypoint 1 was reached", "x"),))
    assert waypoint_results(rec)[0].arrival_s == 6.5


def test_last_waypoint_arrival_from_tolerance_and_speed():
    # load moves at 1 m/s along x from 0 to 5 m, then rests at the waypoint: within 0.1 m from
    # t = 4.9 s but slower than 0.1 m/s only from t = 5 s
    t = grid(10.0)
    x = np.minimum(t, 5.0)
    pos = np.column_stack([x, np.zeros_like(t), np.zeros_like(t)])
    vel = np.column_stack([(t < 5.0).astype(float), np.zeros_like(t), np.zeros_like(t)])
    w = np.array([5.0, 0.0, 0.0])
    rec = make_record(t, load_position_m=pos, load_velocity_mps=vel,
                      load_position_error_m=pos - w, phase_names=("waypoint 1",),
                      waypoints_m=w[None, :])
    m = compute_metrics(rec)
    assert m["tracking.waypoint_1_arrival_s"] == pytest.approx(5.0)
    assert m["tracking.waypoint_1_overshoot_m"] == 0.0


def test_waypoint_position_from_reference_when_not_stored():
    rec = waypoint_steps_record(np.array([[2.0, 1.0, 3.0]]), [], 0.3, 2.0, np.array([0, 0, 1.0]),
                                15.0, with_waypoints=False)
    (res,) = waypoint_results(rec)
    assert res.position_m == (2.0, 1.0, 3.0)
    assert res.overshoot_m == pytest.approx(3.0 * math.exp(-0.3 * math.pi / math.sqrt(0.91)),
                                            abs=1e-4)


def test_path_rms_and_error_after_the_path():
    t = grid(20.0)
    e = np.full(t.shape[0], 0.1)
    bump = (t >= 10.0) & (t <= 15.0)
    e[bump] += 0.2 * np.sin(math.pi * (t[bump] - 10.0) / 5.0)
    err = np.column_stack([np.zeros_like(t), e, np.zeros_like(t)])
    rec = make_record(t, load_position_error_m=err, phase_index=(t >= 10.0).astype(np.int64),
                      phase_names=("tracking", "hover"))
    m = compute_metrics(rec)
    assert m["tracking.path_rms_m"] == pytest.approx(0.1, rel=1e-12)
    assert m["tracking.after_path_max_m"] == pytest.approx(0.3, rel=1e-12)  # at t = 12.5 s
    assert [s.name for s in phase_spans(rec)] == ["tracking", "hover"]
    assert phase_spans(rec)[0].t_end_s == 10.0


def test_no_path_and_no_waypoints_give_none_and_no_waypoint_names():
    m = compute_metrics(make_record(grid(5.0)))
    assert m["tracking.path_rms_m"] is None and m["tracking.after_path_max_m"] is None
    assert not [k for k in m if "waypoint" in k]


# ---------------------------------------------------------------------------------------------
# Sampling, names, parameters, speed


def _mixed_record(t: np.ndarray):
    err = np.column_stack([0.3 * np.exp(-t / 3.0) * np.cos(t), np.zeros_like(t),
                           np.zeros_like(t)])
    return make_record(t, cable_direction=planar_swing(t, damped(t, 0.3, 0.1, 4.0)),
                       tension_n=1.4 + 3.0 * np.sin(math.pi * t), thrust_n=11.0 + np.sin(t),
                       load_position_error_m=err)


def test_metrics_barely_depend_on_the_log_rate():
    fine = compute_metrics(_mixed_record(grid(20.0, 100.0)), PARAMS)
    coarse = compute_metrics(_mixed_record(grid(20.0, 40.0)), PARAMS)
    jitter = np.random.default_rng(3).uniform(-0.3, 0.3, 2001) * 0.01
    uneven_t = np.clip(grid(20.0, 100.0) + jitter, 0.0, 20.0)
    uneven_t[0], uneven_t[-1] = 0.0, 20.0
    uneven = compute_metrics(_mixed_record(np.sort(uneven_t)), PARAMS)
    for other in (coarse, uneven):
        assert other["swing.damping_ratio"] == pytest.approx(fine["swing.damping_ratio"], rel=0.01)
        assert other["swing.settling_time_s"] == pytest.approx(fine["swing.settling_time_s"],
                                                               abs=5e-3)
        assert other["tension.slack_time_s"] == pytest.approx(fine["tension.slack_time_s"],
                                                              abs=5e-3)
        assert other["tension.mean_n"] == pytest.approx(fine["tension.mean_n"], abs=1e-3)
        assert other["tracking.rms_m"] == pytest.approx(fine["tracking.rms_m"], rel=1e-3)
        assert other["effort.thrust_impulse_ns"] == pytest.approx(
            fine["effort.thrust_impulse_ns"], rel=1e-4)


def test_every_registered_metric_is_computed_and_json_safe():
    rec = waypoint_steps_record(np.array([[1.0, 0, 2], [0, 1.0, 2]]), [8.0], 0.4, 2.0,
                                np.zeros(3), 16.0)
    m = compute_metrics(rec, PARAMS)
    names = list(m)
    assert [n for n in names if metric_info(n) is None] == []
    assert {x.name for x in METRICS} <= set(names)
    # waypoint metrics follow the other tracking metrics, effort comes last
    assert names.index("tracking.waypoint_1_arrival_s") > names.index("tracking.after_path_max_m")
    assert names[-1] == "effort.thrust_impulse_ns"
    for value in m.values():
        assert value is None or (isinstance(value, int | float) and math.isfinite(value))
    json.dumps(m, allow_nan=False)
    assert all(x.heading and x.description for x in METRICS)
    assert "tracking.waypoint_<k>_arrival_s" in metric_names()
    assert metric_info("tracking.waypoint_3_overshoot_m").unit == "m"
    assert metric_info("tracking.waypoint_0_arrival_s") is None


def test_non_finite_samples_become_none():
    t = grid(5.0)
    tension = np.full(t.shape[0], 1.4)
    tension[-3:] = np.nan  # a run that blew up at its end
    m = compute_metrics(make_record(t, tension_n=tension), PARAMS)
    assert m["tension.max_n"] is None and m["tension.mean_n"] is None
    json.dumps(m, allow_nan=False)


def test_missing_masses_give_none_with_a_reason():
    m = compute_metrics(damped_swing_record(0.1, 4.0), AnalysisParams())
    for name in ("tension.static_n", "tension.peak_to_static", "thrust.hover_n",
                 "thrust.max_to_hover"):
        assert m[name] is None
        assert metric_info(name).undefined_when


def test_params_from_mission():
    text = json.dumps({"vehicle": {"quad_mass_kg": 2.0, "load_mass_kg": 0.5,
                                   "gravity_mps2": 9.8},
                       "reference": {"arrival_tolerance_m": 0.2, "speed_tolerance_mps": 0.3}})
    p = params_from_mission(text, swing_threshold_deg=1.0)
    assert (p.quad_mass_kg, p.load_mass_kg, p.gravity_mps2) == (2.0, 0.5, 9.8)
    assert (p.arrival_tolerance_m, p.arrival_speed_mps, p.swing_threshold_deg) == (0.2, 0.3, 1.0)
    assert params_from_mission("not json") == AnalysisParams()
    assert params_from_mission(json.dumps({"vehicle": {"load_mass_kg": True}})).load_mass_kg \
        is None


def test_metrics_of_24000_samples_take_well_under_100_ms():
    rec = path_run()
    assert rec.n_samples == 24_000
    compute_metrics(rec, PARAMS)  # warm up
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        compute_metrics(rec, PARAMS)
        best = min(best, time.perf_counter() - start)
    assert best < 0.1


def test_a_pause_before_an_excitation_is_not_a_half_period():
    # A small swing dies out, the load rests, then a larger swing starts at t = 10 s (abruptly,
    # like a cable released at an angle). The extremum that straddles the pause has neighbours
    # seconds apart: it belongs to no oscillation and must not start the fit.
    t = grid(30.0)
    later = np.where(t >= 10.0, damped(np.maximum(t - 10.0, 0.0), 0.2, 0.15, 4.0), 0.0)
    rec = make_record(t, cable_direction=planar_swing(t, damped(t, 0.02, 0.15, 4.0) + later))
    decay = swing_decay(rec)
    assert decay.damping_ratio == pytest.approx(0.15, rel=0.02)
    assert decay.peak_times_s.min() > 10.0


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_tiny_runs_do_not_break(n):
    m = compute_metrics(make_record(np.arange(n) * 0.01), PARAMS)
    json.dumps(m, allow_nan=False)
    assert m["swing.log_decrement"] is None
    if n == 0:
        assert m["tracking.final_m"] is None and m["swing.peak_deg"] is None
    else:
        assert m["tracking.final_m"] == 0.0


# ---------------------------------------------------------------------------------------------
# Issue 8 A.1: swing envelope growth, stability from the log, a swing that never settles


def exp_sine_record(s_1ps: float, omega_radps: float, amplitude: float, duration_s: float,
                    component: int = 0, rate_hz: float = 100.0, **fields):
    """r1 (or r2) = A e^{s t} sin(w t): the envelope grows (s > 0) or decays (s < 0) at s."""
    t = grid(duration_s, rate_hz)
    x = amplitude * np.exp(s_1ps * t) * np.sin(omega_radps * t)
    return make_record(t, cable_direction=planar_swing(t, x, component), **fields)


@pytest.mark.parametrize(("s_1ps", "amplitude"), [(0.02, 0.01), (0.15, 0.002), (-0.02, 0.2),
                                                  (-0.1, 0.3)])
@pytest.mark.parametrize("component", [0, 1])
def test_growth_rate_of_an_exponentially_growing_or_decaying_swing(s_1ps, amplitude, component):
    """The envelope of A e^{s t} sin(w t) is A e^{s t}: the fitted rate is s exactly (the moving
    mean is linear and time-invariant, so e^{(s + i w) t} stays itself, only scaled; the
    parabolic peak refinement leaves about 1e-4 relative error at 100 Hz)."""
    omega = 4.05  # the unstable case's swing mode, rad/s
    duration = 40.0
    rec = exp_sine_record(s_1ps, omega, amplitude, duration, component)
    m = compute_metrics(rec)
    assert m["swing.growth_rate_1ps"] == pytest.approx(s_1ps, rel=2e-3, abs=2e-4)
    g = swing_growth(rec)
    assert g.component == ("r1", "r2")[component]
    assert g.window_start_s == pytest.approx(duration / 2)  # the last half of the run
    assert np.all(g.peak_times_s >= duration / 2)
    # a peak every half period of the window, less those measured with samples before it (half
    # a moving-mean window and one half period) and the last half window (no moving mean)
    window_s = 2 * math.pi * math.sqrt(rec.cable_length_m / GRAVITY_MPS2)
    assert g.peak_count >= int((duration / 2 - window_s) / (math.pi / omega)) - 2


def test_growth_rate_sign_is_what_a_user_reads():
    assert compute_metrics(exp_sine_record(0.05, 3.0, 0.01, 30.0))["swing.growth_rate_1ps"] > 0
    assert compute_metrics(exp_sine_record(-0.05, 3.0, 0.3, 30.0))["swing.growth_rate_1ps"] < 0


def test_growth_rate_is_fitted_from_the_last_phase_change():
    """A new transient (the next waypoint) in the last half is not growth: the fit starts at
    the last phase change if that is later than the half."""
    t = grid(30.0)
    omega, sigma = 4.0, 0.4
    # a decaying swing from t = 0, then a fresh, larger one from t = 20 s (phase 2)
    x = np.where(t < 20.0, 0.1 * np.exp(-sigma * t) * np.sin(omega * t),
                 0.2 * np.exp(-sigma * (t - 20.0)) * np.sin(omega * (t - 20.0)))
    phase = (t >= 20.0).astype(np.int64)
    rec = make_record(t, cable_direction=planar_swing(t, x), phase_index=phase,
                      phase_names=("waypoint 1", "waypoint 2"))
    g = swing_growth(rec)
    assert g.window_start_s == 20.0
    assert g.growth_rate_1ps == pytest.approx(-sigma, rel=2e-3)


def test_growth_needs_three_peaks_and_says_why():
    rec = make_record(grid(20.0))  # hanging still: no peaks at all
    result = analyze_record(rec)
    assert result.values["swing.growth_rate_1ps"] is None
    assert result.reasons["swing.growth_rate_1ps"] == (
        "0 swing peaks above the noise floor 0.001 from t = 10 s to the end (3 needed)")


def test_a_growing_swing_never_settles_and_the_reason_says_so():
    rec = exp_sine_record(0.02, 4.05, 0.05, 100.0)  # 0.05 e^{2} = 0.37 rad at the end
    result = analyze_record(rec)
    assert result.values["swing.settling_time_s"] is None
    assert result.reasons["swing.settling_time_s"].startswith("never settled: the swing angle")
    # the last value is shown, recomputed here from r1
    last = math.degrees(math.asin(abs(0.05 * math.exp(2.0) * math.sin(4.05 * 100.0))))
    assert f"{last:.4g} deg" in result.reasons["swing.settling_time_s"]
    # never above the threshold: 0 is right (it is below from the start)
    calm = exp_sine_record(0.001, 4.05, 0.01, 30.0)  # 0.57 deg at most
    assert compute_metrics(calm)["swing.settling_time_s"] == 0.0


def test_stability_metrics_come_from_the_run_metadata():
    meta = {"mission": "m", "status": "ok", "stability_stable": "false",
            "stability_max_real_part_1ps": repr(0.021548929424053176),
            "stability_swing_frequency_radps": "4.046", "stability_swing_damping_ratio": "-0.0053"}
    m = compute_metrics(make_record(grid(5.0), metadata=meta))
    assert m["stability.max_real_part_1ps"] == 0.021548929424053176  # repr round-trips exactly
    assert m["stability.swing_frequency_radps"] == 4.046
    assert m["stability.swing_damping_ratio"] == -0.0053
    old = analyze_record(make_record(grid(5.0)))  # a log without them
    assert old.values["stability.max_real_part_1ps"] is None
    assert "no hover stability result" in old.reasons["stability.max_real_part_1ps"]
    bad = analyze_record(make_record(grid(5.0), metadata={
        **meta, "stability_max_real_part_1ps": "nan", "stability_swing_damping_ratio": "x"}))
    assert bad.values["stability.max_real_part_1ps"] is None
    assert "not a finite number" in bad.reasons["stability.max_real_part_1ps"]
    assert "is not a number" in bad.reasons["stability.swing_damping_ratio"]


def test_every_none_metric_has_a_reason():
    for rec in (make_record(grid(5.0)), make_record(np.zeros(0)), path_run(),
                damped_swing_record(0.1, 4.0)):
        result = analyze_record(rec, PARAMS)
        for name, value in result.values.items():
            if value is None:
                assert result.reasons.get(name), name


# ---------------------------------------------------------------------------------------------
# Issue 8 A.2: the extremes over every integration step


def test_extreme_metrics_use_the_per_step_extremes():
    """A record whose extremes lie beyond its samples (a short peak between two samples): the
    metrics are the extremes, not the samples."""
    t = grid(10.0)
    n = t.shape[0]
    rec0 = make_record(t)
    bump = np.zeros(n)
    bump[400] = 1.0  # one log interval holds a short peak
    v = np.zeros((n, 3))
    v[:, 0] = 0.5
    fields = {
        "tension_min_n": rec0.tension_n - 2.0 * bump,
        "tension_max_n": rec0.tension_n + 3.0 * bump,
        "thrust_min_n": rec0.thrust_n - 1.0 * bump,
        "thrust_max_n": rec0.thrust_n + 4.0 * bump,
        "torque_max_nm": 0.25 * bump,
        "tilt_max_deg": 7.0 * bump,
        "swing_angle_max_deg": 9.0 * bump,
        "load_speed_max_mps": 0.5 + 0.7 * bump,
        "quad_speed_max_mps": 0.5 + 1.1 * bump,
    }
    rec = make_record(t, load_velocity_mps=v, quad_velocity_mps=v, **fields)
    m = compute_metrics(rec, PARAMS)
    static = LOAD_MASS_KG * GRAVITY_MPS2
    hover = (QUAD_MASS_KG + LOAD_MASS_KG) * GRAVITY_MPS2
    assert m["tension.min_n"] == pytest.approx(static - 2.0, abs=1e-12)
    assert m["tension.max_n"] == pytest.approx(static + 3.0, abs=1e-12)
    assert m["tension.peak_to_static"] == pytest.approx((static + 3.0) / static)
    assert m["thrust.min_n"] == pytest.approx(hover - 1.0, abs=1e-12)
    assert m["thrust.max_n"] == pytest.approx(hover + 4.0, abs=1e-12)
    assert m["thrust.max_to_hover"] == pytest.approx((hover + 4.0) / hover)
    assert m["torque.peak_nm"] == 0.25
    assert m["attitude.max_tilt_deg"] == 7.0
    assert m["swing.peak_deg"] == 9.0 and m["swing.peak_time_s"] == pytest.approx(4.0)
    assert m["speed.load_max_mps"] == pytest.approx(1.2)
    assert m["speed.quad_max_mps"] == pytest.approx(1.6)
    # the same record without extremes (a format-1 log): the sampled values
    m1 = compute_metrics(rec0, PARAMS)
    assert m1["tension.max_n"] == pytest.approx(static) and m1["swing.peak_deg"] == 0.0
    assert m1["speed.load_max_mps"] == 0.0


@pytest.mark.parametrize("stride", [1, 10, 50])
def test_extremes_make_the_peak_independent_of_the_log_rate(stride):
    """A 1 kHz tension with a 2 ms spike, logged every `stride` steps with the max since the
    previous sample (issue 8 A.2): tension.max_n is the 1 kHz max at any log rate."""
    t_full = np.arange(20_001) / 1000.0
    tension = 1.4 + 0.1 * np.sin(3.0 * t_full)
    tension[12_345:12_347] += 5.0  # a 2 ms spike between log samples
    idx = np.arange(0, t_full.shape[0], stride)
    # per sample k: max over steps (k-1) stride + 1 .. k stride (sample 0: its own step)
    maxima = np.array([tension[max(i - stride + 1, 0):i + 1].max() for i in idx])
    rec = make_record(t_full[idx], tension_n=tension[idx], tension_max_n=maxima,
                      **{f: np.zeros(0) for f in ("tension_min_n",)})
    assert compute_metrics(rec)["tension.max_n"] == pytest.approx(tension.max(), rel=1e-12)


# ---------------------------------------------------------------------------------------------
# Issue 8 E: an analysis window (--from / --to)


def test_window_record_restricts_every_metric():
    """The damped swing of a record restricted to [5, 18] s is the same swing, 5 s older: the
    damping ratio is unchanged, the peak is the largest in the window, times stay absolute."""
    zeta, wn, amp = 0.05, 4.0, 0.3
    rec = damped_swing_record(zeta, wn, amplitude=amp, duration_s=20.0)
    win = window_record(rec, 5.0, 18.0)
    assert win.time_s[0] == 5.0 and win.time_s[-1] == 18.0
    assert win.n_samples == 1301 and win.load_position_m.shape == (1301, 3)
    m = compute_metrics(win)
    assert m["swing.damping_ratio"] == pytest.approx(zeta, rel=0.02)
    # the largest |r1| in [5, 18] s from the closed form, densely (sampled max: 1e-3 rel)
    dense = np.linspace(5.0, 18.0, 1_300_001)
    peak = math.degrees(math.asin(float(np.max(np.abs(damped(dense, amp, zeta, wn))))))
    assert m["swing.peak_deg"] == pytest.approx(peak, rel=1e-3)
    assert m["swing.peak_time_s"] >= 5.0
    assert m["swing.growth_rate_1ps"] == pytest.approx(-zeta * wn, rel=0.02)
    assert window_record(rec, None, 10.0).time_s[-1] == 10.0
    assert window_record(rec, 10.0, None).time_s[0] == 10.0
    with pytest.raises(ValueError, match="holds 0 samples"):
        window_record(rec, 30.0, 40.0)


def test_window_drops_the_first_samples_extremes_and_the_events_outside():
    t = grid(10.0)
    rec0 = make_record(t)
    spike = rec0.tension_n.copy()
    spike[500] += 10.0  # an extreme in the interval (4.99, 5.00] s, before --from 5.0
    rec = make_record(t, tension_max_n=spike,
                      events=(Event(1.0, "info", "a"), Event(6.0, "info", "b")))
    win = window_record(rec, 5.0, None)
    assert win.tension_max_n[0] == rec.tension_n[500]  # the sampled value, not the spike
    assert compute_metrics(win)["tension.max_n"] == pytest.approx(rec.tension_n[500])
    assert [e.message for e in win.events] == ["b"]
