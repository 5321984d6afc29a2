"""The mission-file schema: every key with its type, unit, default and allowed range (`SCHEMA`),
and the limits that keep every command finite.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

# ---------------------------------------------------------------------------------------------
# Limits: what no real quadrotor mission exceeds, and what keeps every command fast and finite

MAX_FILE_BYTES = 1 << 20  # a mission is a few hundred bytes; 1 MiB is plenty
MAX_YAML_DEPTH = 32  # nesting levels (a mission uses 4)
MAX_YAML_NODES = 100_000  # nodes of the document with every alias expanded (a mission: ~150)
MAX_INT_DIGITS = 1000  # longer integers are refused while parsing (Python's own limit: 4300)
MAX_STEPS = 10**8  # integration steps of one run (1e5 s at the default 1 ms step)
MAX_LOG_SAMPLES = 10**7  # logged samples of one run (1e5 s at the default 100 Hz)
MAX_WAYPOINTS = 10_000
MAX_SAFETY_POINTS = 100  # the spline solve is dense in the number of knots
MAX_GUSTS = 1000  # the wind of every gust is summed at every step
MAX_DELAY_STEPS = 100_000  # the sensor delay's ring buffer holds this many states (~18 MB)
MIN_KNOT_GAP_M = 1e-3  # the spline's knots: closer ones make its slope unbounded
UNIT_TOLERANCE = 1e-3  # how far from unit length a direction or quaternion may be
INT64_MAX = 2**63 - 1


def _fmt_num(value: float) -> str:
    """A bound or value for a message or the schema: 0.001, 100, 1e4, 1e-6, 2^63 - 1."""
    if isinstance(value, int) and not isinstance(value, bool):
        if value == INT64_MAX:
            return "2^63 - 1"
        digits = len(str(abs(value)))
        if digits > 16:
            return f"an integer of {digits} digits"
        if abs(value) < 10_000:
            return str(value)
        value = float(value)
    if value != 0 and (abs(value) >= 10_000 or abs(value) < 1e-3):
        mantissa, exponent = f"{value:.5e}".split("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    return f"{value:.6g}"


@dataclass(frozen=True)
class Range:
    """The allowed values of a number, of each element of a list, or (norm) of a vector's length.

    `lo` / `hi` are inclusive unless `lo_open` / `hi_open`; None is unbounded on that side.
    """

    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False
    norm: bool = False  # the bound is on the vector's length, not on each element

    def contains(self, value: float) -> bool:
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return False
        return not (self.hi is not None and (value > self.hi or (self.hi_open
                                                                  and value == self.hi)))

    def violated(self, value: float) -> str:
        """The bound `value` breaks, as 'must be >= 0.001 kg'."""
        u = f" {self.unit}" if self.unit else ""
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return f"must be {'>' if self.lo_open else '>='} {_fmt_num(self.lo)}{u}"
        assert self.hi is not None
        return f"must be {'<' if self.hi_open else '<='} {_fmt_num(self.hi)}{u}"

    def text(self) -> str:
        """'0.001 .. 1e4 kg', '-1e4 .. < 0', 'length <= 100 m/s', '> 0'."""
        u = f" {self.unit}" if self.unit else ""
        var = "length" if self.norm else ""  # no '|': the text goes into a Markdown table
        if self.lo is not None and self.hi is not None and not var:
            lo = f"> {_fmt_num(self.lo)}" if self.lo_open else _fmt_num(self.lo)
            hi = f"< {_fmt_num(self.hi)}" if self.hi_open else _fmt_num(self.hi)
            return f"{lo} .. {hi}{u}"
        parts = []
        if self.lo is not None:
            parts.append(f"{var}{' ' if var else ''}{'>' if self.lo_open else '>='} "
                         f"{_fmt_num(self.lo)}")
        if self.hi is not None:
            parts.append(f"{var}{' ' if var else ''}{'<' if self.hi_open else '<='} "
                         f"{_fmt_num(self.hi)}")
        return ", ".join(parts) + u


# the ranges shared by several keys
MASS = Range(1e-3, 1e4, "kg")
POSITION = Range(-1e6, 1e6, "m")
SPEED = Range(hi=100.0, unit="m/s", norm=True)  # the simulator's divergence limit (ST_TOO_FAST)
RATE = Range(hi=100.0, unit="rad/s", norm=True)  # 5700 deg/s; racing quadrotors reach ~35 rad/s


# ---------------------------------------------------------------------------------------------
# The schema: one row per key


@dataclass(frozen=True)
class Key:
    kind: str  # number | vec3 | quat | numbers | points | string | int | bool | map | maps
    doc: str
    required: bool = False
    default: Any = None
    rule: str = ""  # "positive" | "negative" | "nonneg" | "unit" | "fraction" | ""
    choices: tuple[str, ...] = ()
    range: Range | None = None  # every number (each element, or the length if range.norm)
    max_items: int | None = None  # numbers / points / maps: the longest list
    items: str = ""  # maps: the SCHEMA section that each mapping of the list is checked against

    def rule_text(self) -> str:
        """What values are allowed, for the schema's rule column."""
        parts = []
        if self.kind == "string":
            parts.append("one of " + ", ".join(f"`{c}`" for c in self.choices) if self.choices
                         else "printable text (no control characters)")
        elif self.kind == "bool":
            parts.append("true or false")
        elif self.kind == "map":
            return ""
        elif self.kind == "maps":
            parts.append(f"a list of mappings, each with the keys `{self.items}.*`")
        if self.rule == "unit":
            parts.append(f"unit length (within {_fmt_num(UNIT_TOLERANCE)})")
        elif self.rule == "fraction":
            parts.append("each in (0, 1), increasing")
        if self.range is not None:
            each = "each " if self.kind in ("vec3", "numbers", "points") and not self.range.norm \
                else ""
            parts.append(each + self.range.text())
        elif self.rule == "positive":
            parts.append("> 0")
        if self.rule == "negative":
            parts[-1] += " (appendix)"
        if self.max_items is not None:
            noun = {"points": "points", "maps": "entries"}.get(self.kind, "values")
            parts.append(f"at most {_fmt_num(self.max_items)} {noun}")
        return "; ".join(parts)


SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("string", "mission name, used in titles and default file names", True),
        "description": Key("string", "free text", default=""),
        "vehicle": Key("map", "the quadrotor, the load and the cable", True),
        "cable": Key("map", "the cable model (absent: hybrid)"),
        "controller": Key("map", "gains of the reactive force and attitude controllers", True),
        "reference": Key("map", "what the load must follow: hover, waypoints or path", True),
        "initial_state": Key("map", "state at t = 0 (defaults: load at rest, hanging, level)"),
        "environment": Key("map", "air, wind and ground (absent: still air at 1.225 kg/m^3, no "
                           "ground)"),
        "sensors": Key("map", "what the controller sees (absent: the true state)"),
        "sim": Key("map", "simulation settings"),
        "criteria": Key("map", "pass/fail limits for `slung analyze`, by metric name"),
    },
    "vehicle": {
        "quad_mass_kg": Key("number", "quadrotor mass m_q, kg", True, rule="positive",
                            range=MASS),
        "load_mass_kg": Key("number", "load mass m_l, kg", True, rule="positive", range=MASS),
        "cable_length_m": Key("number", "cable length l, m", True, rule="positive",
                              range=Range(1e-3, 1e3, "m")),
        "inertia_kgm2": Key("vec3", "J_x, J_y, J_z of the quadrotor, kg m^2", True,
                            rule="positive", range=Range(1e-8, 1e4, "kg m^2")),
        "gravity_mps2": Key("number", "g, m/s^2", default=9.81, rule="positive",
                            range=Range(0.1, 100.0, "m/s^2")),
        "rotors": Key("map", "four rotors with motor limits and lag (absent: thrust and torque "
                      "as commanded; present: every key of it given but the rotor drag's)"),
        "drag": Key("map", "aerodynamic drag (absent, or a key of it absent: no drag of that "
                    "kind)"),
        "winch": Key("map", "a winch that pays the cable out and in (absent: the cable keeps "
                     "cable_length_m)"),
    },
    # issue 19: l(t) a state, l' following its command with a first-order lag
    "vehicle.winch": {
        "min_length_m": Key("number", "shortest cable the winch reels in to, m", default=0.3,
                            rule="positive", range=Range(1e-3, 1e3, "m")),
        "max_length_m": Key("number", "longest cable the winch pays out, m", default=15.0,
                            rule="positive", range=Range(1e-3, 1e3, "m")),
        "max_rate_mps": Key("number", "pay-out and reel-in speed limit, m/s", default=0.5,
                            rule="positive", range=Range(1e-3, 10.0, "m/s")),
        "max_accel_mps2": Key("number", "the winch's acceleration limit, m/s^2", default=0.5,
                              rule="positive", range=Range(1e-3, 100.0, "m/s^2")),
        "time_constant_s": Key("number", "first-order response of the winch's speed to its "
                               "command, s", default=0.1, rule="positive",
                               range=Range(1e-3, 10.0, "s")),
    },
    # RotorPy's rotor and motor model (realism.md "Rotors and motors"); the ranges span a
    # Crazyflie (k 2.3e-8, tau 0.072 s, w_max 2500 rad/s) to a heavy-lift octocopter's rotor
    "vehicle.rotors": {
        "layout": Key("string", "rotor layout: x (rotors at 45, 135, 225, 315 deg from body x) "
                      "or plus (0, 90, 180, 270 deg)", True, choices=("x", "plus")),
        "arm_length_m": Key("number", "distance from the centre of mass to each rotor, m", True,
                            rule="positive", range=Range(1e-3, 10.0, "m")),
        "thrust_coefficient": Key("number", "k: thrust per rotor k w^2, N/(rad/s)^2", True,
                                  rule="positive", range=Range(1e-10, 0.1, "N/(rad/s)^2")),
        "torque_coefficient": Key("number", "k_m: yaw reaction torque per rotor k_m w^2, "
                                  "N m/(rad/s)^2", True, rule="positive",
                                  range=Range(1e-14, 0.01, "N m/(rad/s)^2")),
        "min_speed_radps": Key("number", "lowest rotor speed a command is clipped to, rad/s",
                               True, range=Range(0.0, 1e4, "rad/s")),
        "max_speed_radps": Key("number", "highest rotor speed a command is clipped to, rad/s",
                               True, rule="positive",
                               range=Range(0.0, 1e4, "rad/s", lo_open=True)),
        "time_constant_s": Key("number", "tau_m of the first-order motor lag w' = (w_cmd - w) "
                               "/ tau_m, s", True, rule="positive", range=Range(1e-4, 10.0, "s")),
        # RotorPy's rotor drag (H-force) and induced inflow; its hummingbird: 1.19e-4, 2.32e-4
        "drag_coefficient": Key("number", "k_d: each rotor's in-plane drag -w k_d times its "
                                "hub's air-relative velocity (body x, y), at the hub, kg/rad",
                                default=0.0, rule="nonneg", range=Range(0.0, 0.1, "kg/rad")),
        "inflow_coefficient": Key("number", "k_z: each rotor's induced-inflow force -w k_z times "
                                  "its hub's air-relative velocity along body z, kg/rad",
                                  default=0.0, rule="nonneg", range=Range(0.0, 0.1, "kg/rad")),
    },
    "vehicle.drag": {
        # no '|' in a doc: it goes into a Markdown table
        "quad_coefficients": Key("vec3", "c_x, c_y, c_z of the quadrotor's drag along body x, "
                                 "y, z: -c_i times the airspeed times the air-relative "
                                 "velocity's component i, N/(m/s)^2",
                                 range=Range(0.0, 10.0, "N/(m/s)^2")),
        "load_drag_coefficient": Key("number", "C_d of the load's drag 1/2 rho C_d A times the "
                                     "airspeed squared, against the air-relative velocity (a "
                                     "sphere: 0.47; needs load_area_m2)",
                                     range=Range(0.0, 5.0)),
        "load_area_m2": Key("number", "A, the load's frontal area, m^2 (needs "
                            "load_drag_coefficient)", range=Range(0.0, 100.0, "m^2")),
    },
    "cable": {
        "model": Key("string", "hybrid (goes slack when its tension would be <= 0, snaps taut "
                     "at full length) or taut (the paper's rigid link: its tension may go "
                     "negative)", default="hybrid", choices=("hybrid", "taut")),
    },
    "controller": {
        "kp": Key("vec3", "position gains k_px, k_py, k_pz, 1/s^2", True, rule="negative",
                  range=Range(-1e4, 0.0, "1/s^2", hi_open=True)),
        "kd": Key("vec3", "velocity gains k_dx, k_dy, k_dz, 1/s", True, rule="negative",
                  range=Range(-1e3, 0.0, "1/s", hi_open=True)),
        "k_swing": Key("number", "swing damping gain k_w, m/s", True, rule="negative",
                       range=Range(-1e3, 0.0, "m/s", hi_open=True)),
        "alpha": Key("number", "saturation level alpha of eq. (14), N m/rad", True,
                     rule="positive", range=Range(1e-6, 1e5, "N m/rad")),
        "k_f": Key("number", "saturation steepness k_f of eq. (14), 1/N", default=1.0,
                   rule="positive", range=Range(1e-6, 1e3, "1/N")),
        "delta": Key("number", "Delta of eq. (14), N", default=0.001, rule="positive",
                     range=Range(1e-9, 1e3, "N")),
        "k_rate": Key("number", "body-rate gain k_Omega, N m s/rad "
                      "(default 2 * 0.5 * sqrt(alpha * J_x), ERRATA)", rule="positive",
                      range=Range(1e-8, 1e5, "N m s/rad")),
        "swing_damping": Key("string", "form of the swing damping term", default="w",
                             choices=("w", "rdot")),
        "rate_hz": Key("number", "controller update rate, its output held between updates, "
                       "Hz (absent: every integration step)", rule="positive",
                       range=Range(1.0, 1e6, "Hz")),
        "model": Key("map", "what the controller believes of the vehicle (absent: the true "
                     "values)"),
    },
    "controller.model": {
        "quad_mass_kg": Key("number", "the quadrotor mass the controller uses, kg (absent: "
                            "vehicle.quad_mass_kg)", rule="positive", range=MASS),
        "load_mass_kg": Key("number", "the load mass the controller uses, kg (absent: "
                            "vehicle.load_mass_kg)", rule="positive", range=MASS),
        "cable_length_m": Key("number", "the cable length the controller uses, m (absent: "
                              "vehicle.cable_length_m)", rule="positive",
                              range=Range(1e-3, 1e3, "m")),
    },
    "reference": {
        "kind": Key("string", "reference kind", True, choices=("hover", "waypoints", "path")),
        "position_m": Key("vec3", "hover: the point the load holds, m", range=POSITION),
        "waypoints_m": Key("points", "waypoints: the points visited in order, m",
                           range=POSITION, max_items=MAX_WAYPOINTS),
        "arrival_tolerance_m": Key("number", "waypoints: arrival distance, m", default=0.1,
                                   rule="positive", range=Range(1e-6, 1e3, "m")),
        "speed_tolerance_mps": Key("number", "waypoints: arrival speed, m/s", default=0.1,
                                   rule="positive", range=Range(1e-6, 100.0, "m/s")),
        "start_m": Key("vec3", "path: start point, m", range=POSITION),
        "final_m": Key("vec3", "path: final point, m", range=POSITION),
        "safety_altitudes_m": Key("numbers", "path: altitudes the path passes through, m",
                                  range=POSITION, max_items=MAX_SAFETY_POINTS),
        "safety_fractions": Key("numbers", "path: where each safety point lies, as a fraction of "
                                "the horizontal distance (default: evenly spaced)",
                                rule="fraction", max_items=MAX_SAFETY_POINTS),
        "spline": Key("string", "path: spline end conditions", default="natural-cubic",
                      choices=("natural-cubic", "not-a-knot")),
        "timing": Key("map", "path: time parameterisation"),
        "delivery": Key("map", "hover or path: lower the load at the final point, put it down "
                        "and release it (absent: nothing happens there)"),
    },
    "reference.delivery": {
        "lower_m": Key("number", "pay out this much cable once the load is over the final point "
                       "and its swing is below settle_swing_deg, m", default=8.0,
                       rule="positive", range=Range(1e-3, 1e3, "m")),
        "settle_swing_deg": Key("number", "the swing below which the lowering starts, deg",
                                default=2.0, rule="positive",
                                range=Range(0.0, 90.0, "deg", lo_open=True)),
        "release": Key("bool", "open the hook when the load rests on the ground",
                       default=True),
        "rest_s": Key("number", "how long the load rests before the hook opens, s",
                      default=1.0, range=Range(0.0, 1e4, "s")),
        "climb_m": Key("number", "after the release, the quadrotor climbs this much and holds, "
                       "m", default=3.0, range=Range(0.0, 1e3, "m")),
    },
    "reference.timing": {
        "profile": Key("string", "constant-speed (the paper: horizontal distance = speed t), "
                       "smooth (rest to rest, minimum jerk) or shaped (smooth convolved with an "
                       "input shaper for the swing mode)", True,
                       choices=("constant-speed", "smooth", "shaped")),
        "speed_mps": Key("number", "constant-speed: horizontal speed; smooth, shaped: maximum "
                         "speed of the smooth profile along the path, m/s", True,
                         rule="positive", range=Range(1e-3, 100.0, "m/s")),
        "max_accel_mps2": Key("number", "smooth, shaped: maximum acceleration of the smooth "
                              "profile along the path, m/s^2", rule="positive",
                              range=Range(1e-3, 1e3, "m/s^2")),
        # -- shaped timing (issue 18) --
        "shaper": Key("string", "shaped: the input shaper, zv (2 impulses, + half a swing "
                      "period), zvd or ei (3 impulses, + one period) (absent: zvd)",
                      choices=("zv", "zvd", "ei")),
        "swing_frequency_radps": Key("number", "shaped: natural frequency of the swing mode "
                                     "the shaper cancels, rad/s (absent: the closed loop's "
                                     "swing mode at the final point, as `slung check` finds it)",
                                     rule="positive", range=Range(1e-2, 1e3, "rad/s")),
        "swing_damping_ratio": Key("number", "shaped: damping ratio of that mode (absent: the "
                                   "closed loop's, as `slung check` finds it)",
                                   range=Range(0.0, 0.9, "")),
    },
    "initial_state": {
        "load_position_m": Key("vec3", "load position, m (default: the reference's first point)",
                               range=POSITION),
        "load_velocity_mps": Key("vec3", "load velocity, m/s", default=(0.0, 0.0, 0.0),
                                 range=SPEED),
        "cable_direction": Key("vec3", "unit vector r from quadrotor to load", rule="unit",
                               default=(0.0, 0.0, -1.0)),
        "cable_angular_velocity_radps": Key("vec3", "w, rad/s (its part along r is projected "
                                            "out)", default=(0.0, 0.0, 0.0), range=RATE),
        "attitude": Key("quat", "unit quaternion q0, q1, q2, q3 (scalar first), body to inertial",
                        rule="unit", default=(1.0, 0.0, 0.0, 0.0)),
        "body_rate_radps": Key("vec3", "Omega, rad/s", default=(0.0, 0.0, 0.0), range=RATE),
    },
    "environment": {
        "air_density_kgpm3": Key("number", "air density rho, kg/m^3 (ISA sea level: 1.225)",
                                 default=1.225, rule="positive",
                                 range=Range(1e-3, 100.0, "kg/m^3")),  # Mars 0.02, Venus 65
        "ground_altitude_m": Key("number", "the ground's z, m: the load or the quadrotor at or "
                                 "below it ends the run as crashed (absent: no ground)",
                                 range=POSITION),
        "wind": Key("map", "the air's velocity: mean + gusts + turbulence (absent: still air)"),
        "ground": Key("map", "contact of the load with the ground: it rests there instead of "
                      "crashing the run (needs ground_altitude_m; absent: crash)"),
    },
    "environment.ground": {
        "friction": Key("number", "Coulomb coefficient mu of the resting load", default=0.5,
                        range=Range(0.0, 10.0)),
        "restitution": Key("number", "coefficient of restitution (0: the load stops on "
                           "contact)", default=0.0, range=Range(0.0, 1.0)),
    },
    "environment.wind": {
        "mean_mps": Key("vec3", "steady wind velocity, m/s", default=(0.0, 0.0, 0.0),
                        range=SPEED),
        "gusts": Key("maps", "1-cosine discrete gusts, added to the mean", default=(),
                     max_items=MAX_GUSTS, items="environment.wind.gusts[i]"),
        "turbulence": Key("map", "Dryden turbulence, seeded by sim.seed (absent: none)"),
    },
    # (peak/2)(1 - cos(2 pi (t - start_s)/duration_s)) for start_s <= t <= start_s + duration_s
    "environment.wind.gusts[i]": {
        "start_s": Key("number", "time the gust starts, s", True, range=Range(0.0, 1e7, "s")),
        "duration_s": Key("number", "how long the gust lasts, s", True, rule="positive",
                          range=Range(0.0, 1e7, "s", lo_open=True)),
        "peak_mps": Key("vec3", "the gust's wind velocity at its middle, m/s", True,
                        range=SPEED),
    },
    "environment.wind.turbulence": {
        "model": Key("string", "turbulence model: dryden (MIL-F-8785C, low-altitude forms, at "
                     "the quadrotor's altitude and airspeed)", default="dryden",
                     choices=("dryden",)),
        "intensity": Key("string", "MIL-F-8785C intensity: W20 (wind at 20 ft) 15, 30 or 45 kt; "
                         "or give sigma_mps and length_scale_m instead", choices=("light",
                                                                                   "moderate",
                                                                                   "severe")),
        # MIL-F-8785C severe at 10 ft: sigma_u = 0.1 * 45 kt / 0.185^0.4 = 4.6 m/s
        "sigma_mps": Key("number", "standard deviation of each of u, v, w, m/s (with "
                         "length_scale_m, instead of intensity)", rule="positive",
                         range=Range(0.0, 30.0, "m/s", lo_open=True)),
        "length_scale_m": Key("number", "scale length of each of u, v, w, m (with sigma_mps, "
                              "instead of intensity)", rule="positive",
                              range=Range(1.0, 1e4, "m")),
    },
    # standard deviations of white noise drawn at each controller update (realism.md
    # "Sensors": motion capture ~1 mm and 5-10 ms)
    "sensors": {
        "position_noise_m": Key("number", "load position noise, m", default=0.0,
                                range=Range(0.0, 10.0, "m")),
        "velocity_noise_mps": Key("number", "load and quadrotor velocity noise, m/s",
                                  default=0.0, range=Range(0.0, 10.0, "m/s")),
        "cable_direction_noise_rad": Key("number", "cable direction noise (an angle), rad",
                                         default=0.0, range=Range(0.0, 1.0, "rad")),
        "attitude_noise_rad": Key("number", "attitude noise (an angle), rad", default=0.0,
                                  range=Range(0.0, 1.0, "rad")),
        "body_rate_noise_radps": Key("number", "body rate noise, rad/s", default=0.0,
                                     range=Range(0.0, 10.0, "rad/s")),
        "delay_s": Key("number", "age of the state the controller sees, s (a whole number of "
                       "sim.dt_s steps)", default=0.0, range=Range(0.0, 1.0, "s")),
    },
    "sim": {
        "duration_s": Key("number", "simulated time, s (default: hover 20, waypoints 60, "
                          "path: its duration + 60)", rule="positive",
                          range=Range(0.0, 1e7, "s", lo_open=True)),
        "dt_s": Key("number", "integration step, s", default=0.001, rule="positive",
                    range=Range(1e-6, 0.1, "s")),
        "log_rate_hz": Key("number", "log rate, Hz", default=100.0, rule="positive",
                           range=Range(1e-3, 1e6, "Hz")),
        "visual_rate_hz": Key("number", "display rate of the 3D view's /tf and /scene, Hz (at "
                              "most the log rate and dividing it; default: the largest such "
                              "rate up to 25 Hz)", rule="positive",
                              range=Range(1e-3, 1e6, "Hz")),
        "integrator": Key("string", "rk4 (fixed step, controller held over the step) or dop853 "
                          "(reference: the same held control, 8th order to 1e-12 between "
                          "updates)", default="rk4", choices=("rk4", "dop853")),
        "seed": Key("int", "random seed of every random source (turbulence, sensor noise): "
                    "the same seed flies the same run, byte for byte", default=0,
                    rule="nonneg", range=Range(0, INT64_MAX)),
        "allow_load_above": Key("bool", "go on (with a warning) when the load rises above the "
                                "quadrotor, instead of stopping the run as diverged",
                                default=False),
    },
}

REQUIRED_BY_KIND = {
    "hover": ("position_m",),
    "waypoints": ("waypoints_m",),
    "path": ("start_m", "final_m", "safety_altitudes_m", "timing"),
}

# What is checked of the file itself, before any key (enforced in `read_mission_file` and the
# YAML loader from these constants).
FILE_CHECKS: tuple[str, ...] = (
    f"a regular file (a folder, FIFO, socket or device is refused without being read), at most "
    f"{MAX_FILE_BYTES // (1 << 20)} MiB, UTF-8 text",
    f"YAML nested at most {MAX_YAML_DEPTH} levels, at most {_fmt_num(MAX_YAML_NODES)} nodes "
    f"with every alias expanded (no recursive aliases), integers of at most {MAX_INT_DIGITS} "
    f"digits, no duplicate keys",
    "no control characters (C0, DEL, C1, line and paragraph separators, bidirectional controls) "
    "in any key or string: names reach file names and the terminal",
)


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name
