"""What the load must follow (hover point, waypoints, or a path with its timing): the reference
dataclasses of a mission, here so that the planner needs nothing of mission validation.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Timing:
    profile: str  # "constant-speed" | "smooth"
    speed_mps: float  # constant-speed: horizontal speed; smooth: maximum speed along the path
    max_accel_mps2: float | None = None  # smooth only


# the quadrotor's climb after a release: a smooth (cubic) rise at this mean speed
DELIVERY_CLIMB_MPS = 0.5
# the default sim.duration_s of a delivery allows this long for the swing to settle
DELIVERY_SETTLE_ALLOWANCE_S = 30.0


@dataclass(frozen=True)
class Delivery:
    """reference.delivery (issue 19): at the final point (path or hover) the load settles, is
    lowered by the winch, rests on the ground, is released, and the quadrotor climbs."""

    lower_m: float = 8.0  # pay out this much once over the final point and settled
    settle_swing_deg: float = 2.0  # the swing below which lowering starts
    release: bool = True  # open the hook once the load has rested rest_s on the ground
    rest_s: float = 1.0
    climb_m: float = 3.0  # after the release the quadrotor climbs this much and holds

    def allowance_s(self, max_rate_mps: float, max_accel_mps2: float) -> float:
        """Time the delivery may take after the final point is reached (the default duration's
        margin): settling, the pay-out at the winch's rate, the rest, the climb, 10 s of hover."""
        lowering = self.lower_m / max_rate_mps + 2.0 * max_rate_mps / max_accel_mps2 + 2.0
        return (DELIVERY_SETTLE_ALLOWANCE_S + lowering + self.rest_s
                + self.climb_m / DELIVERY_CLIMB_MPS + 10.0)


@dataclass(frozen=True)
class HoverReference:
    position_m: Vec3
    kind: str = "hover"
    delivery: Delivery | None = None  # None: nothing happens at the point


@dataclass(frozen=True)
class WaypointsReference:
    waypoints_m: tuple[Vec3, ...]
    arrival_tolerance_m: float = 0.1
    speed_tolerance_mps: float = 0.1
    kind: str = "waypoints"


@dataclass(frozen=True)
class PathReference:
    start_m: Vec3
    final_m: Vec3
    safety_altitudes_m: tuple[float, ...]
    timing: Timing
    safety_fractions: tuple[float, ...] | None = None
    spline: str = "natural-cubic"
    kind: str = "path"
    delivery: Delivery | None = None  # None: nothing happens at the final point


Reference = HoverReference | WaypointsReference | PathReference


def first_reference_point(reference: Reference) -> Vec3:
    if isinstance(reference, HoverReference):
        return reference.position_m
    if isinstance(reference, WaypointsReference):
        return reference.waypoints_m[0]
    return reference.start_m
