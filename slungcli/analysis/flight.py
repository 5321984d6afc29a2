"""Real-flight metrics (issue 10): the hybrid cable's slack and snaps, motor saturation and
speed, the wind, the controller's estimate error. Each is None when its feature was off (its
RunRecord fields are empty), with the reason a criterion on it then fails with.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from slungcli.log.record import RunRecord

NO_HYBRID_CABLE = ("the cable is not the hybrid model (mission cable.model: taut, or a log "
                   "without slack data)")
NO_ROTORS = "no rotors in the mission (vehicle.rotors): thrust and torque as commanded"
NO_WIND = "no wind in the mission (environment.wind)"
NO_SENSORS = "no sensors in the mission (sensors:): the controller saw the true state"
# the metrics of a feature a run may not have: the terminal table leaves them out when n/a and
# no criterion asks for them (the JSON keeps them, with null)
FEATURE_METRIC_PREFIXES = ("cable.", "motors.", "wind.", "sensors.", "delivery.", "winch.")


def rotor_speed_limits_radps(mission_json: str) -> tuple[float | None, float | None]:
    """(min_speed_radps, max_speed_radps) of vehicle.rotors in the resolved mission, None where
    absent or not a finite number."""
    try:
        rotors = json.loads(mission_json or "{}").get("vehicle", {}).get("rotors") or {}
    except (ValueError, AttributeError):
        return None, None
    if not isinstance(rotors, dict):
        return None, None

    def number(key: str) -> float | None:
        value = rotors.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        return float(value) if math.isfinite(value) else None

    return number("min_speed_radps"), number("max_speed_radps")


def flight_metrics(record: RunRecord) -> tuple[dict[str, Any], dict[str, str]]:
    """The real-flight metrics of a run and, for each one that is None, why."""
    out: dict[str, Any] = {}
    reasons: dict[str, str] = {}
    n = record.n_samples
    cable = ("cable.slack_count", "cable.slack_time_s", "cable.max_snap_impulse_ns",
             "cable.energy_lost_j")
    if n and record.cable_taut.shape[0] == n:
        # the per-sample counts and times cover every integration step since the previous
        # sample: their sums are the run's totals (short slack bounces between samples too)
        out["cable.slack_count"] = round(float(np.sum(record.cable_slack_starts)))
        out["cable.slack_time_s"] = float(np.sum(record.cable_slack_s))
        out["cable.max_snap_impulse_ns"] = float(np.max(record.cable_snap_impulse_max_ns))
        out["cable.energy_lost_j"] = float(np.sum(record.cable_energy_lost_j))
    elif n:
        reasons.update(dict.fromkeys(cable, NO_HYBRID_CABLE))
    motors = ("motors.saturation_time_s", "motors.max_speed_fraction")
    if n and record.motor_speed_radps.shape[0] == n:
        out["motors.saturation_time_s"] = float(np.sum(record.motor_saturated_s))
        _, max_speed = rotor_speed_limits_radps(record.mission_json)
        if max_speed is not None and max_speed > 0.0:
            out["motors.max_speed_fraction"] = float(np.max(record.motor_speed_max_radps)) \
                / max_speed
        else:
            reasons["motors.max_speed_fraction"] = (
                "the log's mission gives no vehicle.rotors.max_speed_radps > 0")
    elif n:
        reasons.update(dict.fromkeys(motors, NO_ROTORS))
    if n and record.wind_at_quad_mps.shape[0] == n:
        out["wind.max_speed_mps"] = float(max(
            np.max(np.linalg.norm(record.wind_at_quad_mps, axis=1)),
            np.max(np.linalg.norm(record.wind_at_load_mps, axis=1))))
    elif n:
        reasons["wind.max_speed_mps"] = NO_WIND
    if n and record.measured_load_position_m.shape[0] == n:
        error = record.measured_load_position_m - record.load_position_m
        out["sensors.max_estimate_error_m"] = float(np.max(np.linalg.norm(error, axis=1)))
    elif n:
        reasons["sensors.max_estimate_error_m"] = NO_SENSORS
    return out, reasons
