"""The one table of a run's logged fields: name, unit, shape, feature, description.

Every other view of a run's samples is made from `FIELDS`: the `RunRecord` attributes
(`record.py`), the protobuf schema of `/sample` (`schema.py`), its byte layout (`sample.py`),
`Run`'s attributes (`api/runs.py`), `slung export`'s columns (`export.py`), the Foxglove layout's
message paths (`layout.py`) and the log section of the docs (`slung export --fields`).

A field's `name` is its message path under `/sample`: `cable.tension_n` is the part `cable`,
field `tension_n`. Its export columns are the name, or for a vector `name.x`, `.y`, `.z`, for a
quaternion `name.w`, `.x`, `.y`, `.z` (scalar first everywhere in slung: the record's (n, 4)
arrays are [w, x, y, z], and so are the log's `slung.Quaternion` fields 1-4), for the four rotors
`name[0]` .. `name[3]`. The record attribute (`attr`) is the Python name of the same array.

Kinds: scalar (n,), bool (n,) of 1.0 / 0.0, vector (n, 3), quaternion (n, 4), rotors (n, 4).
Extremes are taken over every integration step since the previous sample (sample 0: its own
step), so that short peaks between samples are kept.
"""

from __future__ import annotations

from dataclasses import dataclass

KIND_WIDTH = {"scalar": 0, "bool": 0, "vector": 3, "quaternion": 4, "rotors": 4}
VECTOR_AXES = ("x", "y", "z")
QUATERNION_AXES = ("w", "x", "y", "z")  # scalar first


@dataclass(frozen=True)
class Field:
    """One logged signal."""

    name: str  # message path under /sample: "<part>.<field>"
    attr: str  # the RunRecord / Run attribute
    kind: str  # a key of KIND_WIDTH
    unit: str  # SI unit ("" for unit vectors, quaternions, booleans and counts)
    description: str
    feature: str = ""  # "" (every run) or the real-flight feature that adds it (FEATURES)
    extreme: bool = False  # an extreme (or sum) over the steps since the previous sample

    @property
    def part(self) -> str:
        """The nested message it belongs to (`load`, `cable`, ...)."""
        return self.name.split(".", 1)[0]

    @property
    def leaf(self) -> str:
        """Its name inside the part (`tension_n`)."""
        return self.name.split(".", 1)[1]

    @property
    def width(self) -> int:
        """Columns of its record array: 0 for an (n,) array."""
        return KIND_WIDTH[self.kind]

    @property
    def columns(self) -> tuple[str, ...]:
        """Its `slung export` columns, in the order of its record array's columns."""
        if self.kind == "vector":
            return tuple(f"{self.name}.{a}" for a in VECTOR_AXES)
        if self.kind == "quaternion":
            return tuple(f"{self.name}.{a}" for a in QUATERNION_AXES)
        if self.kind == "rotors":
            return tuple(f"{self.name}[{k}]" for k in range(4))
        return (self.name,)


def _f(name: str, attr: str, kind: str, unit: str, description: str, feature: str = "",
       extreme: bool = False) -> Field:
    return Field(name, attr, kind, unit, description, feature, extreme)


_SINCE = "over the steps since the previous sample"

FIELDS: tuple[Field, ...] = (
    # the paper's model (Sec. II-III): every run
    _f("load.position", "load_position_m", "vector", "m", "load position, inertial frame (z up)"),
    _f("load.velocity", "load_velocity_mps", "vector", "m/s", "load velocity"),
    _f("load.position_error", "load_position_error_m", "vector", "m",
       "load position minus the reference position"),
    _f("load.speed_max_mps", "load_speed_max_mps", "scalar", "m/s", f"largest load speed {_SINCE}",
       extreme=True),
    _f("cable.direction", "cable_direction", "vector", "",
       "unit vector r from the quadrotor to the load (p_l = p_q + l r)"),
    _f("cable.angular_velocity", "cable_angular_velocity_radps", "vector", "rad/s",
       "cable angular velocity w, perpendicular to r (r_dot = w x r)"),
    _f("cable.swing_angle_deg", "swing_angle_deg", "scalar", "deg", "angle between r and -e3"),
    _f("cable.tension_n", "tension_n", "scalar", "N", "cable tension, positive when taut"),
    _f("cable.tension_min_n", "tension_min_n", "scalar", "N", f"least tension {_SINCE}",
       extreme=True),
    _f("cable.tension_max_n", "tension_max_n", "scalar", "N", f"largest tension {_SINCE}",
       extreme=True),
    _f("cable.swing_angle_max_deg", "swing_angle_max_deg", "scalar", "deg",
       f"largest swing angle {_SINCE}", extreme=True),
    _f("cable.taut", "cable_taut", "bool", "", "whether the cable is taut (hybrid cable model)",
       "hybrid_cable"),
    _f("cable.distance_m", "cable_distance_m", "scalar", "m",
       "distance between the quadrotor and the load (the cable length when taut)",
       "hybrid_cable"),
    _f("cable.slack_s", "cable_slack_s", "scalar", "s", f"time the cable was slack {_SINCE}",
       "hybrid_cable", True),
    _f("cable.slack_starts", "cable_slack_starts", "scalar", "",
       f"taut -> slack transitions {_SINCE} (a count)", "hybrid_cable", True),
    _f("cable.snap_impulse_max_ns", "cable_snap_impulse_max_ns", "scalar", "N s",
       f"largest snap-taut impulse {_SINCE} (0: none)", "hybrid_cable", True),
    _f("cable.energy_lost_j", "cable_energy_lost_j", "scalar", "J",
       f"kinetic energy lost at snaps {_SINCE}", "hybrid_cable", True),
    _f("quad.position", "quad_position_m", "vector", "m", "quadrotor position"),
    _f("quad.velocity", "quad_velocity_mps", "vector", "m/s", "quadrotor velocity"),
    _f("quad.orientation", "quad_orientation", "quaternion", "",
       "attitude quaternion q_{n,b}, body to inertial, scalar first"),
    _f("quad.body_rate", "body_rate_radps", "vector", "rad/s", "body angular rates Omega"),
    _f("quad.tilt_deg", "tilt_deg", "scalar", "deg", "angle between body z and inertial z"),
    _f("quad.tilt_max_deg", "tilt_max_deg", "scalar", "deg", f"largest tilt {_SINCE}",
       extreme=True),
    _f("quad.speed_max_mps", "quad_speed_max_mps", "scalar", "m/s",
       f"largest quadrotor speed {_SINCE}", extreme=True),
    _f("control.force", "force_n", "vector", "N", "commanded force f^n (eqs. 9-12)"),
    _f("control.saturated_force", "saturated_force_n", "vector", "N",
       "saturated force f_sat (eq. 14, corrected)"),
    _f("control.thrust_n", "thrust_n", "scalar", "N", "commanded thrust T = |f^n| (eq. 15)"),
    _f("control.torque", "torque_nm", "vector", "N m", "commanded body torque tau (eq. 13)"),
    _f("control.thrust_min_n", "thrust_min_n", "scalar", "N", f"least commanded thrust {_SINCE}",
       extreme=True),
    _f("control.thrust_max_n", "thrust_max_n", "scalar", "N",
       f"largest commanded thrust {_SINCE}", extreme=True),
    _f("control.torque_max_nm", "torque_max_nm", "scalar", "N m",
       f"largest commanded torque norm |tau| {_SINCE}", extreme=True),
    _f("reference.position", "reference_position_m", "vector", "m", "load reference position"),
    _f("reference.velocity", "reference_velocity_mps", "vector", "m/s",
       "load reference velocity"),
    _f("reference.acceleration", "reference_acceleration_mps2", "vector", "m/s^2",
       "load reference acceleration"),
    # real flight: each group only in the runs that have its feature
    _f("motors.speed_command_radps", "motor_speed_command_radps", "rotors", "rad/s",
       "rotor speed commands after allocation and clipping", "motors"),
    _f("motors.speed_radps", "motor_speed_radps", "rotors", "rad/s",
       "actual rotor speeds (lagged by the motor time constant)", "motors"),
    _f("motors.saturated", "motor_saturated", "bool", "",
       "a command was clipped at this sample's controller update", "motors"),
    _f("motors.saturated_s", "motor_saturated_s", "scalar", "s",
       f"time with a clipped command {_SINCE}", "motors", True),
    _f("motors.speed_max_radps", "motor_speed_max_radps", "scalar", "rad/s",
       f"largest rotor speed {_SINCE}", "motors", True),
    _f("motors.thrust_n", "rotor_thrust_n", "scalar", "N",
       "thrust of the actual rotor speeds: what the plant gets", "motors"),
    _f("motors.torque", "rotor_torque_nm", "vector", "N m",
       "body torque of the actual rotor speeds: what the plant gets", "motors"),
    _f("wind.at_quad", "wind_at_quad_mps", "vector", "m/s",
       "air velocity at the quadrotor (mean + gusts + turbulence), inertial frame", "wind"),
    _f("wind.at_load", "wind_at_load_mps", "vector", "m/s", "air velocity at the load", "wind"),
    _f("measured.load_position", "measured_load_position_m", "vector", "m",
       "measured load position (what the controller saw)", "measured"),
    _f("measured.load_velocity", "measured_load_velocity_mps", "vector", "m/s",
       "measured load velocity", "measured"),
    _f("measured.cable_direction", "measured_cable_direction", "vector", "",
       "measured cable direction", "measured"),
    _f("measured.attitude", "measured_attitude", "quaternion", "",
       "measured attitude, scalar first", "measured"),
    _f("measured.body_rate", "measured_body_rate_radps", "vector", "rad/s",
       "measured body rates", "measured"),
    _f("winch.length_m", "winch_length_m", "scalar", "m",
       "cable length l(t) the winch has paid out (its encoder: what the controller uses)",
       "winch"),
    _f("winch.rate_mps", "winch_rate_mps", "scalar", "m/s", "l'(t), positive paying out",
       "winch"),
    _f("winch.command_mps", "winch_command_mps", "scalar", "m/s",
       "the winch's speed command after its rate and acceleration limits", "winch"),
    _f("winch.saturated", "winch_saturated", "bool", "",
       "the command was cut by the winch's limits", "winch"),
    _f("load.contact", "load_contact", "scalar", "",
       "the load's ground contact: 0 off the ground, 1 resting (or sliding) on it, 2 released "
       "there", "winch"),
)

# `reference.phase` is not a number: the record holds `phase_index` into `phase_names`; the log
# an enum (and the waypoint's number); export a string column.
PHASE_FIELD = "reference.phase"
PHASE_DESCRIPTION = ("the reference's phase: tracking, hover, waypoint k, or a delivery's "
                     "settling, lowering, resting, released, climbing")

# the real-flight features, in the order of their parts in the log
FEATURES: tuple[str, ...] = ("hybrid_cable", "motors", "wind", "measured", "winch")
# the nested parts of /sample, in field-number order
PARTS: tuple[str, ...] = ("load", "cable", "quad", "control", "reference", "motors", "wind",
                          "measured", "winch")

BY_ATTR: dict[str, Field] = {f.attr: f for f in FIELDS}
BY_NAME: dict[str, Field] = {f.name: f for f in FIELDS}
# the per-step extremes of every run, in the order of the kernel's `log_extremes` columns
EXTREME_FIELDS: tuple[str, ...] = (
    "tension_min_n", "tension_max_n", "thrust_min_n", "thrust_max_n", "torque_max_nm",
    "tilt_max_deg", "swing_angle_max_deg", "load_speed_max_mps", "quad_speed_max_mps")
FEATURE_FIELDS: dict[str, dict[str, int]] = {
    feature: {f.attr: f.width for f in FIELDS if f.feature == feature} for feature in FEATURES}
BOOL_FIELDS: tuple[str, ...] = tuple(f.attr for f in FIELDS if f.kind == "bool")


def fields_of(features: tuple[str, ...] | frozenset[str] = ()) -> tuple[Field, ...]:
    """The fields a run with these real-flight features logs, in table order."""
    return tuple(f for f in FIELDS if not f.feature or f.feature in features)


def columns_of(features: tuple[str, ...] | frozenset[str] = ()) -> tuple[str, ...]:
    """`slung export`'s columns of such a run: time_s, every field's, reference.phase."""
    out = ["time_s"]
    for f in fields_of(features):
        out += f.columns
        if f.name == "reference.acceleration":
            out.append(PHASE_FIELD)
    return tuple(out)


assert set(EXTREME_FIELDS) == {f.attr for f in FIELDS if f.extreme and not f.feature}
assert len(BY_ATTR) == len(FIELDS) and len(BY_NAME) == len(FIELDS)
assert all(f.feature in ("", *FEATURES) and f.part in PARTS for f in FIELDS)
