"""Paper Sec. IV: the cubic-spline path through safety altitudes, and its timing.

The path lives in the vertical plane through the start and final points. Its coordinates are
(s, z): s is the horizontal distance from the start along the start -> final direction (ERRATA:
the paper's x^p = |[x y]| only works for a start at the origin). A purely vertical mission (same
x, y) has no such direction; there s is the cumulative vertical distance through the points, so
"constant speed" still means distance = speed * t.

Timing maps t -> s(t): `constant-speed` is the paper's s = k t; `smooth` is a rest-to-rest
minimum-jerk scaling of s whose duration is the shortest that keeps the 3D speed and acceleration
within the mission's limits. Everything here is numpy only (no scipy), since `slung sim` needs it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slungcli.mission import (
    HoverReference,
    Mission,
    PathReference,
    Vehicle,
    WaypointsReference,
)

E3 = np.array([0.0, 0.0, 1.0])
VERTICAL_TOLERANCE_M = 1e-9


@dataclass(frozen=True)
class Spline:
    """Piecewise cubic z(s) = a + b (s - s_start) + c (s - s_start)^2 + d (s - s_start)^3, (16)."""

    kind: str
    knots_s: np.ndarray  # (k+1,) increasing
    knots_z: np.ndarray  # (k+1,)
    coefficients: np.ndarray  # (k, 4): a, b, c, d per segment

    def segment(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.knots_s, s, side="right") - 1, 0,
                       len(self.coefficients) - 1)

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """z, dz/ds, d2z/ds2 at s (clamped to the knots' range)."""
        s = np.clip(np.asarray(s, dtype=float), self.knots_s[0], self.knots_s[-1])
        i = self.segment(s)
        a, b, c, d = self.coefficients[i].T
        u = s - self.knots_s[i]
        z = a + u * (b + u * (c + u * d))
        z = np.where(s >= self.knots_s[-1], self.knots_z[-1], z)  # the end point exactly
        dz = b + u * (2.0 * c + 3.0 * d * u)
        d2z = 2.0 * c + 6.0 * d * u
        return z, dz, d2z

    def segments_json(self) -> list[dict[str, float]]:
        return [
            {"s_start": float(self.knots_s[i]), "s_end": float(self.knots_s[i + 1]),
             "a": float(a), "b": float(b), "c": float(c), "d": float(d)}
            for i, (a, b, c, d) in enumerate(self.coefficients)
        ]


def fit_spline(s: np.ndarray, z: np.ndarray, kind: str) -> Spline:
    """Cubic spline through (s_i, z_i) with natural or not-a-knot end conditions.

    Solved for the knot second derivatives M_i (continuity of z, z', z'' at the interior knots,
    the paper's conditions with ERRATA's s''_i = s''_{i-1}). Natural: M_0 = M_n = 0. Not-a-knot:
    z''' continuous at the first and last interior knot; with three points both conditions sit at
    one knot and the spline is the single quadratic through the points (as de Boor defines it).
    """
    s = np.asarray(s, dtype=float)
    z = np.asarray(z, dtype=float)
    n = len(s) - 1  # segments
    h = np.diff(s)
    if np.any(h <= 0):
        raise ValueError("spline knots must increase")
    if n == 1:
        M = np.zeros(2)
    elif n == 2 and kind == "not-a-knot":
        # the quadratic z = z0 + b u + c u^2 through three points: M = 2c everywhere
        slope0, slope1 = (z[1] - z[0]) / h[0], (z[2] - z[1]) / h[1]
        c = (slope1 - slope0) / (h[0] + h[1])
        M = np.full(3, 2.0 * c)
    else:
        A = np.zeros((n + 1, n + 1))
        rhs = np.zeros(n + 1)
        for i in range(1, n):
            A[i, i - 1] = h[i - 1]
            A[i, i] = 2.0 * (h[i - 1] + h[i])
            A[i, i + 1] = h[i]
            rhs[i] = 6.0 * ((z[i + 1] - z[i]) / h[i] - (z[i] - z[i - 1]) / h[i - 1])
        if kind == "natural-cubic":
            A[0, 0] = A[n, n] = 1.0
        elif kind == "not-a-knot":
            # (M1 - M0)/h0 = (M2 - M1)/h1, and the same at the other end
            A[0, 0], A[0, 1], A[0, 2] = h[1], -(h[0] + h[1]), h[0]
            A[n, n - 2], A[n, n - 1], A[n, n] = h[n - 1], -(h[n - 2] + h[n - 1]), h[n - 2]
        else:
            raise ValueError(f"unknown spline kind {kind!r}")
        M = np.linalg.solve(A, rhs)
    a = z[:-1]
    b = (z[1:] - z[:-1]) / h - h * (2.0 * M[:-1] + M[1:]) / 6.0
    c = M[:-1] / 2.0
    d = (M[1:] - M[:-1]) / (6.0 * h)
    return Spline(kind, s, z, np.column_stack([a, b, c, d]))


# ---------------------------------------------------------------------------------------------
# Timing: s(t), s'(t), s''(t)

MIN_JERK_SAMPLES = 20001


def min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sigma(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives, tau in [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    sigma = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    dsigma = 30.0 * tau**2 * (1.0 - tau) ** 2
    d2sigma = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return sigma, dsigma, d2sigma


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
    if timing.profile == "smooth":
        traj = _smooth_duration(traj, timing.speed_mps, float(timing.max_accel_mps2))
    return traj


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
