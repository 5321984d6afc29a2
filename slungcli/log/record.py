"""The run record: what one closed-loop run produced, sampled at the log rate.

This is the value that flows from the simulation to the log writer, and from the log reader to
the analysis. Arrays are float64, one row per logged sample; vectors are (n, 3), the attitude
quaternion is (n, 4) scalar first [q0, q1, q2, q3] (body to inertial), as everywhere in slung.
Nothing here reads or writes files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

EVENT_LEVELS = ("debug", "info", "warning", "error", "fatal")


@dataclass(frozen=True)
class Event:
    """Something the user must see: a phase change, a waypoint arrival, a warning."""

    time_s: float
    level: str  # one of EVENT_LEVELS
    message: str
    name: str = "slung"  # what raised it: "phase", "waypoint", "slack", "tilt", "divergence", ...


@dataclass(frozen=True)
class RunRecord:
    """One run of `slung sim`, sampled at the log rate (time_s[0] = 0)."""

    time_s: np.ndarray  # (n,)
    # /load
    load_position_m: np.ndarray  # (n, 3)
    load_velocity_mps: np.ndarray  # (n, 3)
    load_position_error_m: np.ndarray  # (n, 3) load minus reference
    # /cable
    cable_direction: np.ndarray  # (n, 3) unit vector r, quadrotor -> load
    cable_angular_velocity_radps: np.ndarray  # (n, 3) w, perpendicular to r
    swing_angle_deg: np.ndarray  # (n,) angle between r and -e3
    tension_n: np.ndarray  # (n,) positive when taut
    # /quad
    quad_position_m: np.ndarray  # (n, 3)
    quad_velocity_mps: np.ndarray  # (n, 3)
    quad_orientation: np.ndarray  # (n, 4) scalar first
    body_rate_radps: np.ndarray  # (n, 3)
    tilt_deg: np.ndarray  # (n,) angle between body z and inertial z
    # /control
    force_n: np.ndarray  # (n, 3) commanded f^n
    saturated_force_n: np.ndarray  # (n, 3) f_sat, eq. (14) corrected
    thrust_n: np.ndarray  # (n,)
    torque_nm: np.ndarray  # (n, 3)
    # /reference
    reference_position_m: np.ndarray  # (n, 3)
    reference_velocity_mps: np.ndarray  # (n, 3)
    reference_acceleration_mps2: np.ndarray  # (n, 3)
    phase_index: np.ndarray  # (n,) int, index into phase_names
    phase_names: tuple[str, ...]  # e.g. ("tracking", "hover") or ("waypoint 1", "waypoint 2", ...)
    # everything else
    events: tuple[Event, ...] = ()
    metadata: dict[str, str] = field(default_factory=dict)  # the `slung.run` metadata record
    mission_yaml: str = ""  # the mission file as given
    mission_json: str = ""  # the resolved mission, as JSON
    # geometry for the 3D scene
    cable_length_m: float = 1.0
    reference_path_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # polyline
    waypoints_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # or safety points
    # extremes over every integration step since the previous sample (sample 0: its own step),
    # so that short peaks between log samples are not lost; (n,) each, or empty when the run
    # does not carry them (a format-1 log): `extreme` then falls back to the sampled values
    tension_min_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tension_max_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    thrust_min_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    thrust_max_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_max_nm: np.ndarray = field(default_factory=lambda: np.zeros(0))  # |tau|
    tilt_max_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    swing_angle_max_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    load_speed_max_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    quad_speed_max_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # Real flight (issue 10): each group is empty (0 rows) when its feature is off, and its
    # fields (and topic) are then not written. All per sample, "since the previous sample" =
    # over the integration steps since then (sample 0: its own step).
    # hybrid cable (mission cable.model "hybrid"): extra /cable fields
    cable_taut: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n,) 1.0 taut, 0.0
    cable_distance_m: np.ndarray = field(default_factory=lambda: np.zeros(0))  # |p_q - p_l|
    cable_slack_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # time slack
    cable_slack_starts: np.ndarray = field(default_factory=lambda: np.zeros(0))  # taut->slack
    cable_snap_impulse_max_ns: np.ndarray = field(default_factory=lambda: np.zeros(0))  # 0: none
    cable_energy_lost_j: np.ndarray = field(default_factory=lambda: np.zeros(0))  # at snaps
    # rotors (vehicle.rotors): /motors
    motor_speed_command_radps: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    motor_speed_radps: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    motor_saturated: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n,) 1.0/0.0
    motor_saturated_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    motor_speed_max_radps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rotor_thrust_n: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the plant's
    rotor_torque_nm: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # wind (environment.wind): /wind, the air velocity (m/s)
    wind_at_quad_mps: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    wind_at_load_mps: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # sensors (sensors:): /measured, what the controller saw
    measured_load_position_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    measured_load_velocity_mps: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    measured_cable_direction: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    measured_attitude: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # q0 first
    measured_body_rate_radps: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # winch (issue 19: vehicle.winch, environment.ground or reference.delivery): /winch
    winch_length_m: np.ndarray = field(default_factory=lambda: np.zeros(0))  # l(t), the encoder
    winch_rate_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))  # l'(t), > 0 out
    winch_command_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))  # clipped
    winch_saturated: np.ndarray = field(default_factory=lambda: np.zeros(0))  # 1.0 / 0.0
    # 0.0 off the ground, 1.0 resting (or sliding) on it, 2.0 released there
    load_contact: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_samples(self) -> int:
        return int(self.time_s.shape[0])

    def extreme(self, name: str) -> np.ndarray:
        """The per-step extreme `name` (one of EXTREME_FIELDS) per sample, or where the run does
        not carry it, the sampled value it bounds."""
        values = getattr(self, name)
        if values.shape[0] == self.n_samples:
            return values
        return _SAMPLED[name](self)

    def phase(self, i: int) -> str:
        return self.phase_names[int(self.phase_index[i])]


# The real-flight field groups (issue 10): feature -> {field: width (0: a (n,) array)}. A
# feature is on when its fields have the record's rows, off when they are all empty.
FEATURE_FIELDS: dict[str, dict[str, int]] = {
    "hybrid_cable": {"cable_taut": 0, "cable_distance_m": 0, "cable_slack_s": 0,
                     "cable_slack_starts": 0, "cable_snap_impulse_max_ns": 0,
                     "cable_energy_lost_j": 0},
    "motors": {"motor_speed_command_radps": 4, "motor_speed_radps": 4, "motor_saturated": 0,
               "motor_saturated_s": 0, "motor_speed_max_radps": 0, "rotor_thrust_n": 0,
               "rotor_torque_nm": 3},
    "wind": {"wind_at_quad_mps": 3, "wind_at_load_mps": 3},
    "measured": {"measured_load_position_m": 3, "measured_load_velocity_mps": 3,
                 "measured_cable_direction": 3, "measured_attitude": 4,
                 "measured_body_rate_radps": 3},
}
FEATURES = tuple(FEATURE_FIELDS)
# Issue 19's feature, not yet in FEATURE_FIELDS: the log writer and reader (being replaced by
# the protobuf log, issue 15) cover FEATURE_FIELDS exactly; the lead moves this there when the
# new log carries /winch. Until then a run's record has these fields, its log file does not.
PENDING_FEATURE_FIELDS: dict[str, dict[str, int]] = {
    "winch": {"winch_length_m": 0, "winch_rate_mps": 0, "winch_command_mps": 0,
              "winch_saturated": 0, "load_contact": 0},
}
BOOL_FIELDS = ("cable_taut", "motor_saturated")  # 1.0 / 0.0, written as JSON true / false


def features_of(record: RunRecord) -> tuple[str, ...]:
    """The real-flight features a record carries (in FEATURES order): those whose first field
    has rows (the writer checks that the others have as many)."""
    return tuple(name for name, fields in FEATURE_FIELDS.items()
                 if np.asarray(getattr(record, next(iter(fields)))).shape[0] > 0)


# the per-step extremes, in the order of the kernel's `log_extremes` columns
EXTREME_FIELDS = ("tension_min_n", "tension_max_n", "thrust_min_n", "thrust_max_n",
                  "torque_max_nm", "tilt_max_deg", "swing_angle_max_deg", "load_speed_max_mps",
                  "quad_speed_max_mps")

_SAMPLED = {
    "tension_min_n": lambda r: r.tension_n,
    "tension_max_n": lambda r: r.tension_n,
    "thrust_min_n": lambda r: r.thrust_n,
    "thrust_max_n": lambda r: r.thrust_n,
    "torque_max_nm": lambda r: np.linalg.norm(r.torque_nm, axis=1),
    "tilt_max_deg": lambda r: r.tilt_deg,
    "swing_angle_max_deg": lambda r: r.swing_angle_deg,
    "load_speed_max_mps": lambda r: np.linalg.norm(r.load_velocity_mps, axis=1),
    "quad_speed_max_mps": lambda r: np.linalg.norm(r.quad_velocity_mps, axis=1),
}
