"""Synthetic RunRecords for the analysis, report and plot tests.

Each builder makes a record whose interesting signals are closed-form functions of time, so the
tests can compare metrics with analytic answers. Signals a test does not care about default to a
load hanging at rest under a hovering quadrotor.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from slungcli.log.record import Event, RunRecord

QUAD_MASS_KG = 1.0
LOAD_MASS_KG = 0.146
GRAVITY_MPS2 = 9.81
CABLE_LENGTH_M = 0.65


def mission_json(name: str = "synthetic", criteria: dict[str, Any] | None = None,
                 **vehicle: float) -> str:
    data = {
        "name": name,
        "vehicle": {"quad_mass_kg": QUAD_MASS_KG, "load_mass_kg": LOAD_MASS_KG,
                    "cable_length_m": CABLE_LENGTH_M, "gravity_mps2": GRAVITY_MPS2, **vehicle},
        "criteria": criteria or {},
    }
    return json.dumps(data)


def swing_angle_deg(r: np.ndarray) -> np.ndarray:
    """Angle between r and -e3, deg (an independent restatement of the record's definition)."""
    return np.degrees(np.arccos(np.clip(-r[:, 2], -1.0, 1.0)))


def make_record(t: np.ndarray, **fields: Any) -> RunRecord:
    """A RunRecord on the time grid t; any field can be given, the rest default to hover."""
    t = np.asarray(t, dtype=float)
    n = t.shape[0]
    zeros3 = np.zeros((n, 3))
    hover_thrust = (QUAD_MASS_KG + LOAD_MASS_KG) * GRAVITY_MPS2
    r = np.asarray(fields.pop("cable_direction", np.tile([0.0, 0.0, -1.0], (n, 1))), dtype=float)
    load = np.asarray(fields.pop("load_position_m", zeros3), dtype=float)
    error = np.asarray(fields.pop("load_position_error_m", zeros3), dtype=float)
    length = fields.pop("cable_length_m", CABLE_LENGTH_M)
    quat = np.zeros((n, 4))
    quat[:, 0] = 1.0
    values: dict[str, Any] = {
        "time_s": t,
        "load_position_m": load,
        "load_velocity_mps": zeros3,
        "load_position_error_m": error,
        "cable_direction": r,
        "cable_angular_velocity_radps": zeros3,
        "swing_angle_deg": swing_angle_deg(r),
        "tension_n": np.full(n, LOAD_MASS_KG * GRAVITY_MPS2),
        "quad_position_m": load - length * r,
        "quad_velocity_mps": zeros3,
        "quad_orientation": quat,
        "body_rate_radps": zeros3,
        "tilt_deg": np.zeros(n),
        "force_n": np.tile([0.0, 0.0, hover_thrust], (n, 1)),
        "saturated_force_n": np.tile([0.0, 0.0, hover_thrust], (n, 1)),
        "thrust_n": np.full(n, hover_thrust),
        "torque_nm": zeros3,
        "reference_position_m": load - error,
        "reference_velocity_mps": zeros3,
        "reference_acceleration_mps2": zeros3,
        "phase_index": np.zeros(n, dtype=np.int64),
        "phase_names": ("hover",),
        "metadata": {"mission": "synthetic", "version": "0.1.0", "status": "ok"},
        "mission_json": mission_json(),
        "cable_length_m": length,
    }
    values.update(fields)
    return RunRecord(**values)


def grid(duration_s: float, rate_hz: float = 100.0) -> np.ndarray:
    return np.arange(round(duration_s * rate_hz) + 1) / rate_hz


def damped(t: np.ndarray, amplitude: float, zeta: float, omega_n: float) -> np.ndarray:
    """A e^{-zeta omega_n t} cos(omega_d t), omega_d = omega_n sqrt(1 - zeta^2)."""
    omega_d = omega_n * math.sqrt(1.0 - zeta**2)
    return amplitude * np.exp(-zeta * omega_n * t) * np.cos(omega_d * t)


def planar_swing(t: np.ndarray, horizontal: np.ndarray, component: int = 0) -> np.ndarray:
    """Unit cable directions whose component `component` (0: r1, 1: r2) is `horizontal`."""
    r = np.zeros((t.shape[0], 3))
    r[:, component] = horizontal
    r[:, 2] = -np.sqrt(1.0 - horizontal**2)
    return r


def damped_swing_record(zeta: float, omega_n: float, amplitude: float = 0.3,
                        duration_s: float = 20.0, rate_hz: float = 100.0, component: int = 0,
                        offset: float = 0.0, drift_per_s: float = 0.0, noise: float = 0.0,
                        t: np.ndarray | None = None) -> RunRecord:
    """A swing whose r1 (or r2) is offset + drift t + A e^{-zeta wn t} cos(wd t) (+ noise)."""
    t = grid(duration_s, rate_hz) if t is None else t
    x = offset + drift_per_s * t + damped(t, amplitude, zeta, omega_n)
    if noise:
        x = x + noise * np.random.default_rng(1).standard_normal(t.shape[0])
    return make_record(t, cable_direction=planar_swing(t, x, component))


def step_response(t: np.ndarray, zeta: float, omega_n: float) -> np.ndarray:
    """Unit step response of omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2), zero for t < 0."""
    omega_d = omega_n * math.sqrt(1.0 - zeta**2)
    tt = np.maximum(t, 0.0)
    y = 1.0 - np.exp(-zeta * omega_n * tt) * (np.cos(omega_d * tt)
                                               + zeta / math.sqrt(1.0 - zeta**2)
                                               * np.sin(omega_d * tt))
    return np.where(t >= 0.0, y, 0.0)


def step_response_rate(t: np.ndarray, zeta: float, omega_n: float) -> np.ndarray:
    """Time derivative of `step_response`: omega_n / sqrt(1 - zeta^2) e^{-sigma t} sin(wd t)."""
    omega_d = omega_n * math.sqrt(1.0 - zeta**2)
    tt = np.maximum(t, 0.0)
    v = omega_n / math.sqrt(1.0 - zeta**2) * np.exp(-zeta * omega_n * tt) * np.sin(omega_d * tt)
    return np.where(t >= 0.0, v, 0.0)


def waypoint_steps_record(waypoints: np.ndarray, switch_times_s: list[float], zeta: float,
                          omega_n: float, start_m: np.ndarray, duration_s: float,
                          rate_hz: float = 100.0, events: tuple[Event, ...] = (),
                          with_waypoints: bool = True) -> RunRecord:
    """The load follows a second-order step response to waypoint 1 from start_m, and at each
    switch time a new step from where it is to the next waypoint (phase "waypoint k")."""
    t = grid(duration_s, rate_hz)
    n = t.shape[0]
    pos = np.tile(np.asarray(start_m, dtype=float), (n, 1))
    vel = np.zeros((n, 3))
    ref = np.zeros((n, 3))
    phase = np.zeros(n, dtype=np.int64)
    starts = [0.0, *switch_times_s]
    origin = np.asarray(start_m, dtype=float)
    for k, w in enumerate(np.asarray(waypoints, dtype=float)):
        t0 = starts[k]
        t1 = starts[k + 1] if k + 1 < len(starts) else math.inf
        sel = (t >= t0) & (t < t1)
        pos[sel] = origin + (w - origin) * step_response(t[sel] - t0, zeta, omega_n)[:, None]
        vel[sel] = (w - origin) * step_response_rate(t[sel] - t0, zeta, omega_n)[:, None]
        ref[sel] = w
        phase[sel] = k
        if math.isfinite(t1):  # the next step starts from where this one has got to
            origin = origin + (w - origin) * step_response(np.array([t1 - t0]), zeta, omega_n)[0]
    names = tuple(f"waypoint {k + 1}" for k in range(len(waypoints)))
    return make_record(t, load_position_m=pos, load_velocity_mps=vel,
                       load_position_error_m=pos - ref, reference_position_m=ref,
                       phase_index=phase, phase_names=names, events=events,
                       waypoints_m=np.asarray(waypoints, dtype=float) if with_waypoints
                       else np.zeros((0, 3)))


# ---------------------------------------------------------------------------------------------
# Plausible whole runs for the figures (shapes like the paper's scenarios, not physics)


def waypoint_run(rate_hz: float = 100.0) -> RunRecord:
    """A scenario-2-like run: three waypoints, a swing excited at each departure, a short slack
    interval at the first departure, tilt and thrust transients."""
    waypoints = np.array([[0.0, 0.0, 3.0], [20.0, 10.0, 5.0], [-1.0, 1.0, 10.0]])
    switches = [12.0, 32.0]
    base = waypoint_steps_record(waypoints, switches, 0.6, 0.6, np.array([0.0, 0.0, 1.0]), 60.0,
                                 rate_hz)
    t = base.time_s
    n = t.shape[0]
    r1 = np.zeros(n)
    r2 = np.zeros(n)
    for t0, ax, ay in ((0.0, 0.05, 0.0), (12.0, 0.30, 0.15), (32.0, -0.25, -0.1)):
        sel = t >= t0
        r1[sel] += damped(t[sel] - t0, ax, 0.12, 3.9)
        r2[sel] += damped(t[sel] - t0, ay, 0.12, 3.9)
    r = np.column_stack([r1, r2, -np.sqrt(1.0 - r1**2 - r2**2)])
    w = np.gradient(r, t, axis=0)
    tension = LOAD_MASS_KG * GRAVITY_MPS2 * (1.0 + 0.8 * np.exp(-(t - 12.0) ** 2) * np.sin(6 * t))
    tension -= 2.2 * np.exp(-((t - 12.3) / 0.08) ** 2)  # a short slack
    thrust = (QUAD_MASS_KG + LOAD_MASS_KG) * GRAVITY_MPS2 * (
        1.0 + 0.6 * np.exp(-(t - 12.0) ** 2) + 0.4 * np.exp(-(t - 32.0) ** 2))
    tilt = 40.0 * np.abs(r1) / 0.3 + 105.0 * np.exp(-((t - 12.2) / 0.12) ** 2)
    half = np.radians(tilt) / 2.0
    quat = np.column_stack([np.cos(half), np.sin(half) * 0.8, np.sin(half) * 0.6, np.zeros(n)])
    torque = np.column_stack([0.3 * np.gradient(r2, t), -0.3 * np.gradient(r1, t),
                              0.01 * np.sin(t)])
    events = (Event(0.0, "info", "waypoint 1", "phase"),
              Event(12.0, "info", "waypoint 1 reached", "waypoint"),
              Event(12.3, "warning", "cable slack for 0.1 s", "slack"),
              Event(32.0, "info", "waypoint 2 reached", "waypoint"))
    return _replace(base, cable_direction=r, cable_angular_velocity_radps=np.cross(r, w),
                    swing_angle_deg=swing_angle_deg(r), tension_n=tension, thrust_n=thrust,
                    tilt_deg=tilt, quad_orientation=quat, body_rate_radps=np.gradient(quat[:, 1:],
                                                                                      t, axis=0),
                    torque_nm=torque, quad_position_m=base.load_position_m - CABLE_LENGTH_M * r,
                    events=events, mission_json=mission_json("scenario-2-like"),
                    metadata={"mission": "scenario-2-like", "version": "0.1.0",
                              "status": "ok"})


def path_run(duration_s: float = 240.0, rate_hz: float = 100.0, path_end_s: float = 180.0
             ) -> RunRecord:
    """A scenario-3-like run: a parabolic path over a safety point for path_end_s, then hover;
    24,000 samples at the defaults."""
    t = grid(duration_s, rate_hz)[:-1]
    s = np.minimum(t, path_end_s) / path_end_s
    direction = np.array([15.0, -10.0]) / math.hypot(15.0, -10.0)
    horiz = 18.0278 * s
    z = -0.131044 * (horiz) ** 2 + 2.52884 * horiz
    ref = np.column_stack([direction[0] * horiz, direction[1] * horiz, z])
    err = np.column_stack([0.3 * np.exp(-t / 3.0) + 0.01 * np.exp(-np.maximum(t - path_end_s, 0))
                           * (t > path_end_s), -1.0 * np.exp(-t / 2.0), -2.0 * np.exp(-t / 2.5)])
    err[:, 2] += 0.004 * (t < path_end_s)
    load = ref + err
    r1 = damped(t, 0.02, 0.2, 3.9) + np.where(t > path_end_s,
                                              damped(np.maximum(t - path_end_s, 0), 0.02, 0.15,
                                                     3.9), 0.0)
    r2 = damped(t, -0.015, 0.2, 3.9)
    r = np.column_stack([r1, r2, -np.sqrt(1 - r1**2 - r2**2)])
    phase = (t >= path_end_s).astype(np.int64)
    ref_path = ref[::100]
    return make_record(t, load_position_m=load, load_position_error_m=err,
                       reference_position_m=ref, cable_direction=r, phase_index=phase,
                       phase_names=("tracking", "hover"), reference_path_m=ref_path,
                       waypoints_m=np.array([[direction[0] * 8.412, direction[1] * 8.412,
                                              12.0]]),
                       tension_n=LOAD_MASS_KG * GRAVITY_MPS2 * (1 + 0.05 * np.sin(3.9 * t)
                                                                * np.exp(-t / 5)),
                       thrust_n=(QUAD_MASS_KG + LOAD_MASS_KG) * GRAVITY_MPS2
                       * (1 + 0.2 * np.exp(-t / 2)),
                       mission_json=mission_json("scenario-3-like"),
                       metadata={"mission": "scenario-3-like", "version": "0.1.0",
                                 "status": "ok"})


def _replace(record: RunRecord, **changes: Any) -> RunRecord:
    import dataclasses

    return dataclasses.replace(record, **changes)


# --------------------------------------------------------------- real flight (issue 10)
MAX_ROTOR_SPEED_RADPS = 1500.0
MIN_ROTOR_SPEED_RADPS = 100.0
ROTORS = {"layout": "x", "arm_length_m": 0.2, "thrust_coefficient": 1.0e-5,
          "torque_coefficient": 1.5e-7, "min_speed_radps": MIN_ROTOR_SPEED_RADPS,
          "max_speed_radps": MAX_ROTOR_SPEED_RADPS, "time_constant_s": 0.02}


def real_flight_record(features: tuple[str, ...] = ("hybrid_cable", "motors", "wind",
                                                     "measured")) -> RunRecord:
    """10 s at 100 Hz with every real-flight group filled by hand-placed events (the expected
    metric values are in tests/test_flight_analysis.py, derived from these numbers):

    - cable: slack over samples 201..250 (50 x 0.01 s) and 601..620 (20 x 0.01 s), a slack start
      at 201 and 601, and at sample 800 two slack bounces between samples (0.004 s, 2 starts,
      taut again at the sample); snaps at 251 (0.3 N s, 0.05 J), 621 (0.12 N s, 0.01 J), 800
      (0.45 N s, 0.03 J). While slack: tension 0, the load 0.1 m closer.
    - motors: speeds 800 rad/s, one sample (400) at max 1350; saturated at samples 300..309
      (0.01 s each) and 0.004 s at 310 (not saturated at its update).
    - wind: (3, 0, 0) at the quadrotor, (3, 4, 0) at sample 500; at the load (2, 0, 0) but
      (0, 0, -6) at sample 510.
    - measured: the true load position + (0, 0, 0.001), + (0.003, 0.004, 0) at sample 700.
    """
    t = grid(10.0)
    n = t.shape[0]
    fields: dict[str, Any] = {}
    mission = json.loads(mission_json())
    tension = np.full(n, LOAD_MASS_KG * GRAVITY_MPS2)
    load = np.zeros((n, 3))
    quad = np.tile([0.0, 0.0, CABLE_LENGTH_M], (n, 1))
    if "hybrid_cable" in features:
        taut = np.ones(n)
        slack_s = np.zeros(n)
        starts = np.zeros(n)
        impulse = np.zeros(n)
        energy = np.zeros(n)
        taut[201:251] = 0.0
        taut[601:621] = 0.0
        slack_s[201:251] = 0.01
        slack_s[601:621] = 0.01
        starts[[201, 601]] = 1.0
        slack_s[800], starts[800] = 0.004, 2.0
        impulse[[251, 621, 800]] = (0.3, 0.12, 0.45)
        energy[[251, 621, 800]] = (0.05, 0.01, 0.03)
        tension[taut == 0.0] = 0.0
        load[taut == 0.0, 2] = 0.1  # the load 0.1 m above its taut place: slack
        distance = np.linalg.norm(quad - load, axis=1)
        fields.update(cable_taut=taut, cable_distance_m=distance, cable_slack_s=slack_s,
                      cable_slack_starts=starts, cable_snap_impulse_max_ns=impulse,
                      cable_energy_lost_j=energy)
    if "motors" in features:
        mission["vehicle"]["rotors"] = ROTORS
        speed = np.full((n, 4), 800.0)
        speed[400] = (1350.0, 800.0, 800.0, 1200.0)
        command = speed.copy()
        saturated = np.zeros(n)
        saturated[300:310] = 1.0
        saturated_s = np.zeros(n)
        saturated_s[300:310] = 0.01
        saturated_s[310] = 0.004
        fields.update(motor_speed_command_radps=command, motor_speed_radps=speed,
                      motor_saturated=saturated, motor_saturated_s=saturated_s,
                      motor_speed_max_radps=speed.max(axis=1),
                      rotor_thrust_n=ROTORS["thrust_coefficient"] * (speed**2).sum(axis=1),
                      rotor_torque_nm=np.zeros((n, 3)))
    if "wind" in features:
        at_quad = np.tile([3.0, 0.0, 0.0], (n, 1))
        at_quad[500] = (3.0, 4.0, 0.0)
        at_load = np.tile([2.0, 0.0, 0.0], (n, 1))
        at_load[510] = (0.0, 0.0, -6.0)
        fields.update(wind_at_quad_mps=at_quad, wind_at_load_mps=at_load)
    if "measured" in features:
        measured = load + np.array([0.0, 0.0, 0.001])
        measured[700] = load[700] + (0.003, 0.004, 0.0)
        quat = np.zeros((n, 4))
        quat[:, 0] = 1.0
        fields.update(measured_load_position_m=measured,
                      measured_load_velocity_mps=np.full((n, 3), 0.01),
                      measured_cable_direction=np.tile([0.0, 0.0, -1.0], (n, 1)),
                      measured_attitude=quat, measured_body_rate_radps=np.zeros((n, 3)))
    direction = (load - quad) / np.linalg.norm(load - quad, axis=1)[:, None]
    record = make_record(t, load_position_m=load, cable_direction=direction,
                         tension_n=tension, mission_json=json.dumps(mission), **fields)
    return _replace(record, quad_position_m=quad)


def loggable(record: RunRecord) -> RunRecord:
    """`record` with the `slung.run` metadata a log must carry (status, times and rates, a
    stable hover check), as `slung sim` writes it, so that its log reads back."""
    import dataclasses

    t = record.time_s
    rate = 1.0 / float(t[1] - t[0]) if t.shape[0] > 1 else 100.0
    metadata = {"status": "ok", "dt_s": repr(0.001), "log_rate_hz": repr(rate),
                "duration_s": repr(float(t[-1])), "simulated_s": repr(float(t[-1])),
                "stability_stable": "true", "stability_max_real_part_1ps": "-0.5",
                "stability_swing_frequency_radps": "6.0", "stability_swing_damping_ratio": "0.2",
                **record.metadata}
    return dataclasses.replace(record, metadata=metadata)
