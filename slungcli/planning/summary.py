"""The plan of a whole mission: duration, sampled reference and the quasi-static thrust and
tilt it asks for (`plan_mission`), what `slung plan` reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from slungcli.planning.path import Trajectory, plan_path
from slungcli.planning.reference import HoverReference, WaypointsReference
from slungcli.planning.spline import E3

if TYPE_CHECKING:  # annotations only: the planner imports nothing of mission validation
    from slungcli.mission.types import Mission, Vehicle

# ---------------------------------------------------------------------------------------------
# Summary: what a user must know before flying


@dataclass(frozen=True)
class PlanSummary:
    kind: str  # hover | waypoints | path
    trajectory: Trajectory | None
    points_m: np.ndarray  # hover point, waypoints, or start / safety points / final
    length_m: float
    duration_s: float | None
    peak_altitude_m: float
    max_speed_mps: float | None
    max_accel_mps2: float | None
    max_thrust_n: float | None
    max_quasistatic_swing_deg: float | None
    legs_m: tuple[float, ...] = ()

    def to_json(self) -> dict:
        out: dict = {
            "kind": self.kind,
            "duration_s": self.duration_s,
            "length_m": self.length_m,
            "peak_altitude_m": self.peak_altitude_m,
            "max_speed_mps": self.max_speed_mps,
            "max_accel_mps2": self.max_accel_mps2,
            "max_thrust_n": self.max_thrust_n,
            "max_quasistatic_swing_deg": self.max_quasistatic_swing_deg,
        }
        if self.trajectory is not None:
            out["plane_points"] = self.trajectory.plane_points.tolist()
            out["spline"] = {"kind": self.trajectory.spline.kind,
                             "segments": self.trajectory.spline.segments_json()}
            out["timing"] = {"profile": self.trajectory.profile}
            sh = self.trajectory.shaper
            if sh is not None:  # shaped (issue 18)
                out["timing"]["smooth_duration_s"] = self.trajectory.base_duration_s
                out["timing"]["shaper"] = {
                    "name": sh.name, "amplitudes": list(sh.amplitudes),
                    "times_s": list(sh.times_s), "frequency_radps": sh.frequency_radps,
                    "damping_ratio": sh.damping_ratio, "source": self.trajectory.shaper_source}
            out["safety_points_m"] = self.trajectory.safety_points_m.tolist()
        else:
            out["points_m"] = self.points_m.tolist()
        if self.legs_m:
            out["legs_m"] = list(self.legs_m)
        return out


SUMMARY_RATE_HZ = 1000.0


def quasistatic_demands(acc: np.ndarray, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Thrust m |a + g e3| (N) and steady swing atan(|a_h| / (g + a_z)) (deg) for accelerations a.

    A load carried at a steady acceleration a hangs along -(a + g e3); the swing angle is that
    direction's angle from the vertical.
    """
    g = vehicle.gravity_mps2
    thrust = vehicle.total_mass_kg * np.linalg.norm(acc + g * E3, axis=1)
    swing = np.degrees(np.arctan2(np.hypot(acc[:, 0], acc[:, 1]), g + acc[:, 2]))
    return thrust, swing


def plan_mission(mission: Mission) -> PlanSummary:
    """Plan any mission: a path is fitted and timed; hover and waypoints are planned trivially."""
    ref = mission.reference
    vehicle = mission.vehicle
    hover_thrust = vehicle.total_mass_kg * vehicle.gravity_mps2
    if isinstance(ref, HoverReference):
        point = np.asarray([ref.position_m], dtype=float)
        start = np.asarray(mission.initial_state.load_position_m, dtype=float)
        return PlanSummary("hover", None, point, float(np.linalg.norm(point[0] - start)),
                           mission.sim.duration_s, float(max(point[0, 2], start[2])), None, None,
                           hover_thrust, 0.0)
    if isinstance(ref, WaypointsReference):
        points = np.asarray(ref.waypoints_m, dtype=float)
        chain = np.vstack([np.asarray(mission.initial_state.load_position_m), points])
        legs = tuple(float(x) for x in np.linalg.norm(np.diff(chain, axis=0), axis=1))
        return PlanSummary("waypoints", None, points, float(sum(legs)), None,
                           float(chain[:, 2].max()), None, None, hover_thrust, 0.0, legs)
    traj = plan_path(ref, vehicle)
    t = np.linspace(0.0, traj.duration_s, int(traj.duration_s * SUMMARY_RATE_HZ) + 2)
    _p, v, a = traj.evaluate(t)
    thrust, swing = quasistatic_demands(a, vehicle)
    dense_s = np.linspace(0.0, traj.length_s_m, 20001)
    dense_p, _, _ = traj.geometry(dense_s)
    length = float(np.sum(np.linalg.norm(np.diff(dense_p, axis=0), axis=1)))
    points = np.vstack([traj.start_m, traj.safety_points_m, traj.final_m])
    return PlanSummary("path", traj, points, length, traj.duration_s, float(dense_p[:, 2].max()),
                       float(np.linalg.norm(v, axis=1).max()),
                       float(np.linalg.norm(a, axis=1).max()), float(thrust.max()),
                       float(swing.max()))


def sample(traj: Trajectory, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                      np.ndarray]:
    """t, position, velocity, acceleration at `rate_hz` over the path, end point included."""
    n = math.floor(traj.duration_s * rate_hz + 1e-9) + 1
    t = np.arange(n) / rate_hz
    if t[-1] < traj.duration_s - 1e-12:
        t = np.append(t, traj.duration_s)
    p, v, a = traj.evaluate(t)
    return t, p, v, a
