"""The first command of a run against what the vehicle can give (issue 17 A.6).

A reference that starts far from the load (a hover 30 m above it, a waypoint 5000 m away) makes
the reactive law ask, at t = 0, for a thrust no vehicle has: the loop diverges in milliseconds
while the hover check (linear, about the final point) says stable. `plan`, `check` and `sim`
say so before flying. The command is the controller's own (control.control at the initial
state and the reference's first row); the limit is the rotors' 4 k w_max^2, or, without rotors
(the paper's model gives any thrust asked), 5 x hover, beyond which no real multirotor goes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from slungcli.mission import Mission
from slungcli.planning.reference import HoverReference, WaypointsReference

NO_ROTORS_LIMIT_TO_HOVER = 5.0  # thrust over hover a vehicle without rotors is taken to give


def first_reference_row(mission: Mission, traj: Any = None) -> tuple[np.ndarray, str]:
    """The reference at t = 0 (position, velocity, acceleration: 9) and the key that sets it;
    `traj`: the path's planned trajectory when the caller has it (a run's set-up: a sweep plans
    one path once), else it is planned here."""
    ref = mission.reference
    row = np.zeros(9)
    if isinstance(ref, HoverReference):
        row[:3] = ref.position_m
        return row, "reference.position_m"
    if isinstance(ref, WaypointsReference):
        row[:3] = ref.waypoints_m[0]
        return row, "reference.waypoints_m[0]"
    if traj is None:
        from slungcli.planning.path import plan_path

        traj = plan_path(ref, mission.vehicle)
    p, v, a = traj.evaluate(np.array([0.0]))
    row[:3], row[3:6], row[6:9] = p[0], v[0], a[0]
    return row, "reference.start_m"


def first_thrust_n(mission: Mission, traj: Any = None) -> tuple[float, float, str]:
    """(the thrust the controller asks at t = 0, the most the vehicle gives, what that is), N."""
    from slungcli.sim.control import N_CONTROL
    from slungcli.sim.kernel import control
    from slungcli.sim.model import initial_state_vector, parameters

    ini = mission.initial_state
    x, _ = initial_state_vector(ini.load_position_m, ini.load_velocity_mps, ini.cable_direction,
                                ini.cable_angular_velocity_radps, ini.attitude,
                                ini.body_rate_radps)
    row, _ = first_reference_row(mission, traj)
    u = np.zeros(N_CONTROL)
    control(x, row, parameters(mission.vehicle, mission.controller).vector, u)
    vehicle = mission.vehicle
    if vehicle.rotors is not None:
        return float(u[6]), vehicle.rotors.max_thrust_n, "the rotors' 4 k w_max^2"
    hover = vehicle.total_mass_kg * vehicle.gravity_mps2
    return (float(u[6]), NO_ROTORS_LIMIT_TO_HOVER * hover,
            f"{NO_ROTORS_LIMIT_TO_HOVER:g} x hover, no rotors in the mission")


def first_command_warning(mission: Mission, traj: Any = None) -> str | None:
    """A warning when the first command exceeds what the vehicle can give, naming the key to
    change; None when it does not."""
    thrust, limit, what = first_thrust_n(mission, traj)
    if not thrust > limit:
        return None
    row, key = first_reference_row(mission, traj)
    ini = np.asarray(mission.initial_state.load_position_m, dtype=float)
    step = float(np.linalg.norm(row[:3] - ini))
    fix = ("start the path at the load (reference.start_m) or move initial_state.load_position_m"
           if key == "reference.start_m" else
           f"use a path (reference.kind: path) or smaller steps ({key}, or "
           f"initial_state.load_position_m)")
    return (f"the first command asks {thrust:.4g} N of thrust, above what the vehicle can give "
            f"({limit:.4g} N, {what}): the load starts {step:.4g} m from {key}, a step the "
            f"loop cannot fly; {fix}")
