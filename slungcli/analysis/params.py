"""What the analysis needs of the mission (`AnalysisParams`), read from the resolved mission JSON
stored in the log.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

# ---------------------------------------------------------------------------------------------
# Parameters


@dataclass(frozen=True)
class AnalysisParams:
    """What the metrics need besides the record (masses None: the metrics needing them are None)."""

    load_mass_kg: float | None = None
    quad_mass_kg: float | None = None
    gravity_mps2: float = 9.81
    residual_window_s: float = 5.0  # residual swing: peak over the last N seconds
    swing_threshold_deg: float = 2.0  # swing settling threshold
    tracking_tolerance_m: float = 0.05  # tracking settling tolerance
    # Swing oscillations smaller than this (in units of r1, r2, i.e. about rad) are noise: they are
    # not counted as peaks. 1e-3 is 0.06 deg, far below anything a user sees and far above the
    # integrator's noise.
    swing_noise_floor: float = 1e-3
    # Waypoint arrival when neither the phases nor the events say it (last waypoint).
    arrival_tolerance_m: float = 0.1
    arrival_speed_mps: float = 0.1
    # the mission's final point (hover: its position; waypoints: the last; path: final_m):
    # tracking.final_m and reference.completed are measured against it (None: a log without
    # the mission; the reference's last sample stands in)
    final_point_m: tuple[float, float, float] | None = None
    # how close the load must come to it for reference.completed: the mission's own limit on
    # tracking.final_m when it sets one (a windy delivery is met at 1.5 m), else the arrival
    # tolerance
    final_tolerance_m: float | None = None


def _get(data: Any, path: str) -> Any:
    for key in path.split("."):
        if not isinstance(data, Mapping) or key not in data:
            return None
        data = data[key]
    return data


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def mission_data(mission_json: str | Mapping[str, Any]) -> Mapping[str, Any]:
    """The resolved mission stored in a log, as data; {} when it is empty or not valid JSON
    (the metrics that need it are then None, and a comparison lists no differences)."""
    if not isinstance(mission_json, str):
        return mission_json
    try:
        data = json.loads(mission_json) if mission_json.strip() else {}
    except ValueError:
        return {}
    return data if isinstance(data, Mapping) else {}


def params_from_mission(mission_json: str | Mapping[str, Any], **overrides: Any) -> AnalysisParams:
    """Parameters from the resolved mission (JSON text or dict): vehicle.load_mass_kg,
    vehicle.quad_mass_kg, vehicle.gravity_mps2, reference.arrival_tolerance_m and
    reference.speed_tolerance_mps; missing or malformed keys keep the defaults. `overrides` are
    AnalysisParams fields (e.g. swing_threshold_deg from the command line) and win."""
    data = mission_data(mission_json)
    values: dict[str, Any] = {}
    for name, path in (("load_mass_kg", "vehicle.load_mass_kg"),
                       ("quad_mass_kg", "vehicle.quad_mass_kg"),
                       ("gravity_mps2", "vehicle.gravity_mps2"),
                       ("arrival_tolerance_m", "reference.arrival_tolerance_m"),
                       ("arrival_speed_mps", "reference.speed_tolerance_mps")):
        value = _number(_get(data, path))
        if value is not None:
            values[name] = value
    point = final_point(data)
    if point is not None:
        values["final_point_m"] = point
    criteria = _get(data, "criteria")
    bounds = criteria.get("tracking.final_m") if isinstance(criteria, Mapping) else None
    limit = _number(bounds.get("max")) if isinstance(bounds, Mapping) else None
    if limit is not None:
        values["final_tolerance_m"] = limit
    values.update(overrides)
    return AnalysisParams(**values)


def final_point(data: Mapping[str, Any]) -> tuple[float, float, float] | None:
    """The resolved mission's final point (hover position, last waypoint, path final_m), or
    None when the data do not give one."""
    ref = _get(data, "reference")
    if not isinstance(ref, Mapping):
        return None
    kind = ref.get("kind")
    raw = (ref.get("position_m") if kind == "hover" else
           ref.get("waypoints_m")[-1] if kind == "waypoints" and ref.get("waypoints_m") else
           ref.get("final_m") if kind == "path" else None)
    if not isinstance(raw, list | tuple) or len(raw) != 3:
        return None
    xs = [_number(v) for v in raw]
    return None if any(v is None for v in xs) else (xs[0], xs[1], xs[2])
