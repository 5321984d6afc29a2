"""The planned path reference: spline geometry and timing together, position / velocity /
acceleration of the load at any time (`plan_path`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from slungcli.planning.reference import PathReference
from slungcli.planning.shaping import Shaper, design
from slungcli.planning.spline import VERTICAL_TOLERANCE_M, Spline, fit_spline
from slungcli.planning.timing import MIN_JERK_SAMPLES, min_jerk, shaped_min_jerk

if TYPE_CHECKING:  # annotations only: the planner imports nothing of mission validation
    from slungcli.mission.types import Vehicle


@dataclass(frozen=True)
class Trajectory:
    """A planned path reference: position, velocity, acceleration of the load at any time.

    After `duration_s` the reference holds the final point at rest (hover).
    """

    start_m: np.ndarray
    final_m: np.ndarray
    direction_h: np.ndarray  # unit horizontal start -> final; zero for a vertical mission
    vertical: bool
    spline: Spline
    profile: str
    length_s_m: float  # the range of s: horizontal distance (or vertical distance if vertical)
    duration_s: float
    speed_mps: float  # constant-speed: ds/dt
    safety_points_m: np.ndarray  # (k, 3)
    # shaped: the smooth profile's own duration and the shaper its s(t) is convolved with
    base_duration_s: float = 0.0
    shaper: Shaper | None = None
    shaper_source: str = ""  # where the shaper's mode came from (SwingMode.source)

    @property
    def plane_points(self) -> np.ndarray:
        return np.column_stack([self.spline.knots_s, self.spline.knots_z])

    def s_of_t(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        if self.profile == "constant-speed":
            moving = t < self.duration_s
            s = np.where(moving, self.speed_mps * np.clip(t, 0.0, None), self.length_s_m)
            ds = np.where(moving & (t >= 0.0), self.speed_mps, 0.0)
            return s, ds, np.zeros_like(t)
        if self.profile == "shaped":
            s, ds, d2s = shaped_min_jerk(t, self.length_s_m, self.base_duration_s,
                                         self.shaper.amplitudes, self.shaper.times_s)
            # sum A_i is 1 to an ulp: at rest after the end, the path's end exactly
            return np.where(t >= self.duration_s, self.length_s_m, s), ds, d2s
        sigma, dsigma, d2sigma = min_jerk(t / self.duration_s)
        T = self.duration_s
        return (self.length_s_m * sigma, self.length_s_m * dsigma / T,
                self.length_s_m * d2sigma / T**2)

    def geometry(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position p(s) and its derivatives dp/ds, d2p/ds2, each (n, 3)."""
        z, dz, d2z = self.spline.evaluate(s)
        s = np.asarray(s, dtype=float)
        if self.vertical:
            base = np.broadcast_to(self.start_m[:2], (len(s), 2))
            p = np.column_stack([base, z])
            dp = np.column_stack([np.zeros((len(s), 2)), dz])
        else:
            p = self.start_m[None, :2] + s[:, None] * self.direction_h[None, :2]
            p = np.column_stack([p, z])
            dp = np.column_stack([np.broadcast_to(self.direction_h[:2], (len(s), 2)), dz])
        d2p = np.column_stack([np.zeros((len(s), 2)), d2z])
        # the end of the path is the final point exactly (start + L u is off by an ulp in x, y)
        p = np.where((s >= self.length_s_m)[:, None], self.final_m[None, :], p)
        return p, dp, d2p

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position (m), velocity (m/s), acceleration (m/s^2) at times t, each (n, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, ds, d2s = self.s_of_t(t)
        p, dp, d2p = self.geometry(s)
        v = dp * ds[:, None]
        a = d2p * (ds**2)[:, None] + dp * d2s[:, None]
        return p, v, a


def plan_path(reference: PathReference, vehicle: Vehicle | None = None) -> Trajectory:
    """Build the spline path and its timing (paper Sec. IV with ERRATA's corrections)."""
    start = np.asarray(reference.start_m, dtype=float)
    final = np.asarray(reference.final_m, dtype=float)
    horizontal = final[:2] - start[:2]
    distance_h = float(np.hypot(*horizontal))
    altitudes = np.asarray(reference.safety_altitudes_m, dtype=float)
    n_safety = len(altitudes)
    if reference.safety_fractions is None:
        fractions = np.arange(1, n_safety + 1) / (n_safety + 1)  # evenly spaced (ERRATA)
    else:
        fractions = np.asarray(reference.safety_fractions, dtype=float)
    knots_z = np.concatenate([[start[2]], altitudes, [final[2]]])
    vertical = distance_h < VERTICAL_TOLERANCE_M
    if vertical:
        direction = np.zeros(3)
        knots_s = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(knots_z)))])
        if np.any(np.diff(knots_s) <= 0):
            raise ValueError("a vertical path needs each safety altitude to differ from the "
                             "point before it")
        safety_points = np.column_stack([np.broadcast_to(start[:2], (n_safety, 2)), altitudes])
    else:
        direction = np.array([horizontal[0] / distance_h, horizontal[1] / distance_h, 0.0])
        knots_s = np.concatenate([[0.0], fractions * distance_h, [distance_h]])
        safety_points = np.column_stack(
            [start[:2] + np.outer(fractions * distance_h, direction[:2]), altitudes])
    spline = fit_spline(knots_s, knots_z, reference.spline)
    length_s = float(knots_s[-1])
    timing = reference.timing
    traj = Trajectory(start, final, direction, vertical, spline, timing.profile, length_s,
                      duration_s=length_s / timing.speed_mps, speed_mps=timing.speed_mps,
                      safety_points_m=safety_points)
    if timing.profile in ("smooth", "shaped"):
        traj = _smooth_duration(traj, timing.speed_mps, float(timing.max_accel_mps2))
    if timing.profile == "shaped":
        traj = _shaped(traj, timing)
    return traj


def _shaped(smooth: Trajectory, timing) -> Trajectory:
    """The smooth timing convolved with the shaper for the timing's swing mode: longer by the
    shaper's span (ZV half a damped period, ZVD and EI one)."""
    mode = timing.swing_mode
    if mode is None:
        if timing.swing_frequency_radps is None:
            raise ValueError("a shaped timing needs its swing mode: swing_frequency_radps, or "
                             "the mission resolved by slungcli.sim.shaped_mode.resolved (which "
                             "finds it with the hover check)")
        from slungcli.planning.reference import SwingMode

        mode = SwingMode(timing.swing_frequency_radps, timing.swing_damping_ratio or 0.0,
                         "mission", "mission")
    shaper = design(timing.shaper or "zvd", mode.frequency_radps, mode.damping_ratio)
    return dataclasses.replace(smooth, profile="shaped", base_duration_s=smooth.duration_s,
                               duration_s=smooth.duration_s + shaper.span_s, shaper=shaper,
                               shaper_source=mode.source)


def _smooth_duration(traj: Trajectory, max_speed: float, max_accel: float) -> Trajectory:
    """The shortest minimum-jerk duration T with |v| <= max_speed and |a| <= max_accel.

    With s = L sigma(t/T): v = p'(s) L sigma'/T and a = (p''(s) L^2 sigma'^2 + p'(s) L sigma'')/T^2,
    so the peak speed scales as 1/T and the peak acceleration as 1/T^2 exactly.
    """
    tau = np.linspace(0.0, 1.0, MIN_JERK_SAMPLES)
    sigma, dsigma, d2sigma = min_jerk(tau)
    L = traj.length_s_m
    _, dp, d2p = traj.geometry(L * sigma)
    v1 = np.linalg.norm(dp * (L * dsigma)[:, None], axis=1)
    a1 = np.linalg.norm(d2p * ((L * dsigma) ** 2)[:, None] + dp * (L * d2sigma)[:, None], axis=1)
    T = max(v1.max() / max_speed, math.sqrt(a1.max() / max_accel))
    T *= 1.0 + 1e-6  # the peaks between grid points exceed the sampled ones by O(1e-9)
    return Trajectory(traj.start_m, traj.final_m, traj.direction_h, traj.vertical, traj.spline,
                      "smooth", L, T, max_speed, traj.safety_points_m)
