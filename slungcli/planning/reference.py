"""What the load must follow (hover point, waypoints, or a path with its timing): the reference
dataclasses of a mission, here so that the planner needs nothing of mission validation.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class SwingMode:
    """The mode a shaped timing is designed for, and where each number came from."""

    frequency_radps: float  # natural frequency w_n
    damping_ratio: float
    frequency_from: str  # "mission" (the key) | "hover check" (slung check at the final point)
    damping_from: str

    @property
    def source(self) -> str:
        if self.frequency_from == self.damping_from:
            return self.frequency_from
        return f"frequency: {self.frequency_from}, damping: {self.damping_from}"


@dataclass(frozen=True)
class Timing:
    profile: str  # "constant-speed" | "smooth" | "shaped"
    speed_mps: float  # constant-speed: horizontal speed; smooth, shaped: the smooth profile's max
    max_accel_mps2: float | None = None  # smooth and shaped only
    # shaped only (issue 18): the shaper and the mode it cancels, as the mission gives them
    shaper: str | None = None  # zv | zvd | ei (the loader fills in zvd)
    swing_frequency_radps: float | None = None  # absent: the closed loop's swing mode
    swing_damping_ratio: float | None = None
    # the mode used, filled in by the loader (the keys, or slung check's hover check at the
    # final point where they are absent); not part of the resolved mission's JSON
    swing_mode: SwingMode | None = None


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
