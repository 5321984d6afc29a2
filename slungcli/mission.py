"""Mission files: YAML -> frozen dataclasses, with validation that names the file and the key.

Every error is a `MissionError` whose `str()` is one line: ``FILE: key.path: what is wrong (what is
allowed)``. The loader never lets a YAML or Python exception through.

The reference of each key (type, unit, default, rule) lives in `SCHEMA` below, so the checks, the
defaults and `slung mission --schema` come from one table.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

Vec3 = tuple[float, float, float]


class MissionError(ValueError):
    """A mission file that cannot be flown, with the file and key path that are wrong."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source = source
        self.key = key
        self.message = message
        where = f"{source}: {key}: " if key else f"{source}: "
        super().__init__(where + message)


# ---------------------------------------------------------------------------------------------
# The typed mission


@dataclass(frozen=True)
class Vehicle:
    quad_mass_kg: float
    load_mass_kg: float
    cable_length_m: float
    inertia_kgm2: Vec3
    gravity_mps2: float = 9.81

    @property
    def total_mass_kg(self) -> float:
        return self.quad_mass_kg + self.load_mass_kg


@dataclass(frozen=True)
class Controller:
    kp: Vec3  # position gains x, y, z (1/s^2, negative)
    kd: Vec3  # velocity gains x, y, z (1/s, negative)
    k_swing: float  # k_w, cable angular-velocity damping (negative)
    alpha: float  # saturation level of eq. (14), about the roll/pitch stiffness in N m/rad
    k_f: float  # saturation steepness, 1/N
    delta: float  # Delta of eq. (14), N
    k_rate: float  # k_Omega, body-rate damping, N m s/rad
    swing_damping: str = "w"  # "w": paper's k_w w terms (ERRATA sign); "rdot": -k_w r_dot form


@dataclass(frozen=True)
class Timing:
    profile: str  # "constant-speed" | "smooth"
    speed_mps: float  # constant-speed: horizontal speed; smooth: maximum speed along the path
    max_accel_mps2: float | None = None  # smooth only


@dataclass(frozen=True)
class HoverReference:
    position_m: Vec3
    kind: str = "hover"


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


Reference = HoverReference | WaypointsReference | PathReference


@dataclass(frozen=True)
class InitialState:
    load_position_m: Vec3
    load_velocity_mps: Vec3 = (0.0, 0.0, 0.0)
    cable_direction: Vec3 = (0.0, 0.0, -1.0)
    cable_angular_velocity_radps: Vec3 = (0.0, 0.0, 0.0)
    attitude: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    body_rate_radps: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SimSettings:
    duration_s: float
    dt_s: float = 0.001
    log_rate_hz: float = 100.0
    integrator: str = "rk4"
    seed: int = 0
    allow_load_above: bool = False


@dataclass(frozen=True)
class Mission:
    name: str
    vehicle: Vehicle
    controller: Controller
    reference: Reference
    initial_state: InitialState
    sim: SimSettings
    description: str = ""
    criteria: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<mission>"  # the file it came from, for messages

    def to_dict(self) -> dict[str, Any]:
        """The resolved mission (every default filled in), as plain JSON-able data."""
        out = _plain(dataclasses.asdict(self))
        out.pop("source", None)
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)

    def digest(self) -> str:
        """sha256 of the resolved mission: two missions fly the same iff their digests agree."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


# ---------------------------------------------------------------------------------------------
# The schema: one row per key


@dataclass(frozen=True)
class Key:
    kind: str  # number | vec3 | quat | numbers | points | string | int | bool | map
    doc: str
    required: bool = False
    default: Any = None
    rule: str = ""  # "positive" | "negative" | "nonneg" | "unit" | "fraction" | ""
    choices: tuple[str, ...] = ()


SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("string", "mission name, used in titles and default file names", True),
        "description": Key("string", "free text", default=""),
        "vehicle": Key("map", "the quadrotor, the load and the cable", True),
        "controller": Key("map", "gains of the reactive force and attitude controllers", True),
        "reference": Key("map", "what the load must follow: hover, waypoints or path", True),
        "initial_state": Key("map", "state at t = 0 (defaults: load at rest, hanging, level)"),
        "sim": Key("map", "simulation settings"),
        "criteria": Key("map", "pass/fail limits for `slung analyze`, by metric name"),
    },
    "vehicle": {
        "quad_mass_kg": Key("number", "quadrotor mass m_q, kg", True, rule="positive"),
        "load_mass_kg": Key("number", "load mass m_l, kg", True, rule="positive"),
        "cable_length_m": Key("number", "cable length l, m", True, rule="positive"),
        "inertia_kgm2": Key("vec3", "J_x, J_y, J_z of the quadrotor, kg m^2", True,
                            rule="positive"),
        "gravity_mps2": Key("number", "g, m/s^2", default=9.81, rule="positive"),
    },
    "controller": {
        "kp": Key("vec3", "position gains k_px, k_py, k_pz, 1/s^2", True, rule="negative"),
        "kd": Key("vec3", "velocity gains k_dx, k_dy, k_dz, 1/s", True, rule="negative"),
        "k_swing": Key("number", "swing damping gain k_w, m/s", True, rule="negative"),
        "alpha": Key("number", "saturation level alpha of eq. (14), N m/rad", True,
                     rule="positive"),
        "k_f": Key("number", "saturation steepness k_f of eq. (14), 1/N", default=1.0,
                   rule="positive"),
        "delta": Key("number", "Delta of eq. (14), N", default=0.001, rule="positive"),
        "k_rate": Key("number", "body-rate gain k_Omega, N m s/rad "
                      "(default 2 * 0.5 * sqrt(alpha * J_x), ERRATA)", rule="positive"),
        "swing_damping": Key("string", "form of the swing damping term", default="w",
                             choices=("w", "rdot")),
    },
    "reference": {
        "kind": Key("string", "reference kind", True, choices=("hover", "waypoints", "path")),
        "position_m": Key("vec3", "hover: the point the load holds, m"),
        "waypoints_m": Key("points", "waypoints: the points visited in order, m"),
        "arrival_tolerance_m": Key("number", "waypoints: arrival distance, m", default=0.1,
                                   rule="positive"),
        "speed_tolerance_mps": Key("number", "waypoints: arrival speed, m/s", default=0.1,
                                   rule="positive"),
        "start_m": Key("vec3", "path: start point, m"),
        "final_m": Key("vec3", "path: final point, m"),
        "safety_altitudes_m": Key("numbers", "path: altitudes the path passes through, m"),
        "safety_fractions": Key("numbers", "path: where each safety point lies, as a fraction of "
                                "the horizontal distance (default: evenly spaced)",
                                rule="fraction"),
        "spline": Key("string", "path: spline end conditions", default="natural-cubic",
                      choices=("natural-cubic", "not-a-knot")),
        "timing": Key("map", "path: time parameterisation"),
    },
    "reference.timing": {
        "profile": Key("string", "constant-speed (the paper: horizontal distance = speed t) or "
                       "smooth (rest to rest, minimum jerk)", True,
                       choices=("constant-speed", "smooth")),
        "speed_mps": Key("number", "constant-speed: horizontal speed; smooth: maximum speed "
                         "along the path, m/s", True, rule="positive"),
        "max_accel_mps2": Key("number", "smooth: maximum acceleration along the path, m/s^2",
                              rule="positive"),
    },
    "initial_state": {
        "load_position_m": Key("vec3", "load position, m (default: the reference's first point)"),
        "load_velocity_mps": Key("vec3", "load velocity, m/s", default=(0.0, 0.0, 0.0)),
        "cable_direction": Key("vec3", "unit vector r from quadrotor to load", rule="unit",
                               default=(0.0, 0.0, -1.0)),
        "cable_angular_velocity_radps": Key("vec3", "w, rad/s (its part along r is projected "
                                            "out)", default=(0.0, 0.0, 0.0)),
        "attitude": Key("quat", "unit quaternion q0, q1, q2, q3 (scalar first), body to inertial",
                        rule="unit", default=(1.0, 0.0, 0.0, 0.0)),
        "body_rate_radps": Key("vec3", "Omega, rad/s", default=(0.0, 0.0, 0.0)),
    },
    "sim": {
        "duration_s": Key("number", "simulated time, s (default: hover 20, waypoints 60, "
                          "path: its duration + 60)", rule="positive"),
        "dt_s": Key("number", "integration step, s", default=0.001, rule="positive"),
        "log_rate_hz": Key("number", "log rate, Hz", default=100.0, rule="positive"),
        "integrator": Key("string", "rk4 (fixed step, controller held over the step) or dop853 "
                          "(adaptive reference)", default="rk4", choices=("rk4", "dop853")),
        "seed": Key("int", "random seed (reserved; runs are deterministic)", default=0,
                    rule="nonneg"),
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
UNIT_TOLERANCE = 1e-3  # how far from unit length a direction or quaternion may be


def schema_reference() -> str:
    """The key reference as text, for `slung mission --schema` and the README."""
    lines = []
    for section, keys in SCHEMA.items():
        lines.append(f"{section or '(top level)'}:")
        for name, key in keys.items():
            note = "required" if key.required else (
                f"default {_fmt_default(key.default)}" if key.default is not None else "optional")
            if key.choices:
                note += "; one of " + ", ".join(key.choices)
            lines.append(f"  {name:<30} {key.kind:<8} {key.doc} [{note}]")
    lines.append("reference kinds need: " + "; ".join(
        f"{k}: {', '.join(v)}" for k, v in REQUIRED_BY_KIND.items()))
    return "\n".join(lines)


def _fmt_default(value: Any) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return str(value)


# ---------------------------------------------------------------------------------------------
# Parsing


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys instead of keeping the last one silently."""


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode) -> dict:
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node)
        mark = key_node.start_mark
        try:
            duplicate = key in seen
        except TypeError:  # a list or mapping used as a key: no mission key is one
            raise yaml.constructor.ConstructorError(
                None, None, f"a key must be a plain name, not {_type_name(key)}", mark) from None
        if duplicate:
            raise yaml.constructor.ConstructorError(
                None, None,
                f"duplicate key {key!r} (line {mark.line + 1}, column {mark.column + 1})", None)
        seen[key] = True
    return loader.construct_mapping(node)


_UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)
# YAML 1.1 (PyYAML) reads 1e-3 as a string because it has no dot; YAML 1.2 and users read a
# number. Resolve exponent floats without a dot as floats too (the ones with a dot already are).
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def load_mission_file(path: str | Path) -> Mission:
    """Read and validate a mission file."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise MissionError(source, "", "no such file")
    if path.is_dir():
        raise MissionError(source, "", "is a folder, not a mission file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise MissionError(source, "", "not a text file (a mission is YAML)") from None
    except OSError as exc:
        raise MissionError(source, "", f"cannot read: {exc.strerror}") from None
    return load_mission_text(text, source)


def load_mission_text(text: str, source: str = "<mission>") -> Mission:
    """Parse and validate mission YAML text; `source` names it in messages."""
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = _one_line(exc.problem or exc.context or "invalid YAML")
        raise MissionError(source, "", f"{where}YAML syntax error: {problem}") from None
    except yaml.reader.ReaderError as exc:  # e.g. NUL or other control bytes: not a text file
        raise MissionError(source, "", f"not a text file (a mission is YAML): "
                           f"{_one_line(exc.reason)} at character {exc.position}") from None
    except yaml.YAMLError as exc:
        raise MissionError(source, "", f"YAML error: {_one_line(str(exc))}") from None
    if data is None:
        raise MissionError(source, "", "empty file (a mission needs at least name, vehicle, "
                           "controller and reference)")
    if not isinstance(data, dict):
        raise MissionError(source, "", f"not a mission: the top level must be a mapping of keys, "
                           f"got {_type_name(data)}")
    return _Validator(source).mission(data)


def _one_line(text: str) -> str:
    """The message on one line: the CLI promises one line per error."""
    return " ".join(str(text).split())


def _type_name(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


class _Validator:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, message: str) -> MissionError:
        return MissionError(self.source, key, message)

    def section(self, data: Any, section: str, where: str | None = None) -> dict[str, Any]:
        """Check one mapping against SCHEMA[section]; return the values with defaults filled."""
        where = section if where is None else where
        keys = SCHEMA[section]
        if not isinstance(data, dict):
            raise self.fail(where, f"must be a mapping of keys ({', '.join(keys)}), "
                            f"got {_type_name(data)}")
        for name in data:
            if name not in keys:
                near = difflib.get_close_matches(str(name), list(keys), n=1, cutoff=0.5)
                hint = f"; did you mean '{near[0]}'?" if near else ""
                raise self.fail(_join(where, str(name)), f"unknown key{hint} (allowed: "
                                f"{', '.join(keys)})")
        out: dict[str, Any] = {}
        for name, key in keys.items():
            path = _join(where, name)
            if name not in data or data[name] is None:
                if name in data and data[name] is None and key.required:
                    raise self.fail(path, f"is empty; required: {key.doc}")
                if key.required:
                    raise self.fail(path, f"missing required key: {key.doc}")
                out[name] = key.default
                continue
            out[name] = self.value(data[name], key, path)
        return out

    def value(self, raw: Any, key: Key, path: str) -> Any:
        kind = key.kind
        if kind == "map":
            return raw  # checked by its own section
        if kind == "string":
            if not isinstance(raw, str):
                raise self.fail(path, f"must be a string, got {_type_name(raw)}")
            if key.choices and raw not in key.choices:
                near = difflib.get_close_matches(raw, key.choices, n=1, cutoff=0.5)
                hint = f"; did you mean '{near[0]}'?" if near else ""
                raise self.fail(path, f"'{raw}' is not allowed{hint} (one of: "
                                f"{', '.join(key.choices)})")
            return raw
        if kind == "bool":
            if not isinstance(raw, bool):
                raise self.fail(path, f"must be true or false, got {_type_name(raw)}")
            return raw
        if kind == "int":
            if isinstance(raw, bool) or not isinstance(raw, int):
                raise self.fail(path, f"must be an integer, got {_type_name(raw)}")
            if key.rule == "nonneg" and raw < 0:
                raise self.fail(path, f"must be >= 0, got {raw}")
            return raw
        if kind == "number":
            return self.number(raw, key.rule, path)
        if kind in ("vec3", "quat"):
            size = 3 if kind == "vec3" else 4
            values = self.numbers(raw, path, size=size)
            if key.rule == "unit":
                norm = math.sqrt(sum(v * v for v in values))
                if abs(norm - 1.0) > UNIT_TOLERANCE:
                    what = "a unit quaternion" if kind == "quat" else "a unit vector"
                    raise self.fail(path, f"must be {what} (length 1 within {UNIT_TOLERANCE}), "
                                    f"got length {norm:.6g}")
            elif key.rule in ("positive", "negative"):
                for i, v in enumerate(values):
                    self.number(v, key.rule, f"{path}[{i}]")
            return values
        if kind == "numbers":
            values = self.numbers(raw, path)
            if key.rule == "fraction":
                for i, v in enumerate(values):
                    if not 0.0 < v < 1.0:
                        raise self.fail(f"{path}[{i}]", f"must lie strictly between 0 and 1, "
                                        f"got {v:g}")
                for i in range(1, len(values)):
                    if values[i] <= values[i - 1]:
                        raise self.fail(f"{path}[{i}]", f"fractions must increase, got "
                                        f"{values[i - 1]:g} then {values[i]:g}")
            return values
        if kind == "points":
            if not isinstance(raw, list) or not raw:
                raise self.fail(path, f"must be a non-empty list of [x, y, z] points, got "
                                f"{_type_name(raw)}")
            return tuple(self.numbers(p, f"{path}[{i}]", size=3) for i, p in enumerate(raw))
        raise AssertionError(kind)

    def number(self, raw: Any, rule: str, path: str) -> float:
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise self.fail(path, f"must be a number, got {_type_name(raw)}")
        value = float(raw)
        if not math.isfinite(value):
            raise self.fail(path, f"must be a finite number, got {raw}")
        if rule == "positive" and value <= 0:
            raise self.fail(path, f"must be > 0, got {value:g}")
        if rule == "negative" and value >= 0:
            raise self.fail(path, f"must be < 0, got {value:g} (the paper's appendix requires "
                            f"kp, kd, k_swing < 0 for a Hurwitz closed loop)")
        return value

    def numbers(self, raw: Any, path: str, size: int | None = None) -> tuple[float, ...]:
        if isinstance(raw, int | float) and not isinstance(raw, bool) and size is None:
            raw = [raw]
        if not isinstance(raw, list):
            shape = f"a list of {size} numbers" if size else "a list of numbers"
            raise self.fail(path, f"must be {shape}, got {_type_name(raw)}")
        if size is not None and len(raw) != size:
            raise self.fail(path, f"must have {size} numbers, got {len(raw)}")
        if not raw:
            raise self.fail(path, "must not be empty")
        return tuple(self.number(v, "", f"{path}[{i}]") for i, v in enumerate(raw))

    # -- sections --------------------------------------------------------------------------

    def mission(self, data: dict[str, Any]) -> Mission:
        top = self.section(data, "", "")
        if not top["name"].strip():
            raise self.fail("name", "must not be empty")
        vehicle = Vehicle(**self.section(top["vehicle"], "vehicle"))
        ctrl = self.section(top["controller"], "controller")
        if ctrl["k_rate"] is None:
            # ERRATA: roll/pitch stiffness ~ alpha N m/rad; zeta = 0.5 -> k = 2 zeta sqrt(alpha J_x)
            ctrl["k_rate"] = 2.0 * 0.5 * math.sqrt(ctrl["alpha"] * vehicle.inertia_kgm2[0])
        controller = Controller(**ctrl)
        reference = self.reference(top["reference"])
        initial = self.initial_state(top["initial_state"], reference)
        sim = self.section(top["sim"] if top["sim"] is not None else {}, "sim")
        if sim["duration_s"] is None:
            sim["duration_s"] = self.default_duration(reference, vehicle)
        if sim["dt_s"] > 0.1:
            raise self.fail("sim.dt_s", f"must be <= 0.1 s for a stable integration, got "
                            f"{sim['dt_s']:g}")
        if sim["log_rate_hz"] * sim["dt_s"] > 1.0 + 1e-9:
            raise self.fail("sim.log_rate_hz", f"must be at most 1/dt_s = "
                            f"{1.0 / sim['dt_s']:g} Hz, got {sim['log_rate_hz']:g}")
        criteria = top["criteria"] if top["criteria"] is not None else {}
        if not isinstance(criteria, dict):
            raise self.fail("criteria", f"must be a mapping of metric limits, got "
                            f"{_type_name(criteria)}")
        return Mission(
            name=top["name"], description=top["description"] or "", vehicle=vehicle,
            controller=controller, reference=reference, initial_state=initial,
            sim=SimSettings(**sim), criteria=criteria, source=self.source)

    def reference(self, raw: Any) -> Reference:
        ref = self.section(raw, "reference")
        kind = ref["kind"]
        allowed = set(REQUIRED_BY_KIND[kind]) | {"kind"}
        if kind == "waypoints":
            allowed |= {"arrival_tolerance_m", "speed_tolerance_mps"}
        if kind == "path":
            allowed |= {"safety_fractions", "spline"}
        for name in raw:
            if name not in allowed:
                raise self.fail(f"reference.{name}", f"not used by a '{kind}' reference "
                                f"(it takes: {', '.join(sorted(allowed))})")
        for name in REQUIRED_BY_KIND[kind]:
            if ref[name] is None:
                raise self.fail(f"reference.{name}", f"missing: a '{kind}' reference needs "
                                f"{', '.join(REQUIRED_BY_KIND[kind])}")
        if kind == "hover":
            return HoverReference(position_m=ref["position_m"])
        if kind == "waypoints":
            return WaypointsReference(
                waypoints_m=ref["waypoints_m"], arrival_tolerance_m=ref["arrival_tolerance_m"],
                speed_tolerance_mps=ref["speed_tolerance_mps"])
        start, final = ref["start_m"], ref["final_m"]
        if math.dist(start, final) < 1e-9:
            raise self.fail("reference.final_m", "must differ from reference.start_m")
        altitudes = ref["safety_altitudes_m"]
        fractions = ref["safety_fractions"]
        if math.dist(start[:2], final[:2]) < 1e-9:
            # vertical mission: s is the vertical distance through the points (planner), so each
            # point must differ in altitude from the one before it
            chain = (start[2], *altitudes, final[2])
            for i in range(1, len(chain)):
                if chain[i] == chain[i - 1]:
                    key = ("reference.final_m" if i == len(chain) - 1
                           else f"reference.safety_altitudes_m[{i - 1}]")
                    raise self.fail(key, f"a vertical path (same x, y at start and final) needs "
                                    f"each altitude to differ from the point before it, got "
                                    f"{chain[i]:g} twice")
        if fractions is not None and len(fractions) != len(altitudes):
            raise self.fail("reference.safety_fractions", f"needs one fraction per safety "
                            f"altitude: {len(altitudes)}, got {len(fractions)}")
        timing = self.section(ref["timing"], "reference.timing")
        if timing["profile"] == "smooth" and timing["max_accel_mps2"] is None:
            raise self.fail("reference.timing.max_accel_mps2", "missing: the smooth profile "
                            "needs a maximum acceleration (and speed_mps as maximum speed)")
        if timing["profile"] == "constant-speed" and timing["max_accel_mps2"] is not None:
            raise self.fail("reference.timing.max_accel_mps2", "only the smooth profile takes "
                            "a maximum acceleration")
        return PathReference(
            start_m=start, final_m=final, safety_altitudes_m=altitudes,
            safety_fractions=fractions, spline=ref["spline"], timing=Timing(**timing))

    def initial_state(self, raw: Any, reference: Reference) -> InitialState:
        values = self.section(raw if raw is not None else {}, "initial_state")
        if values["load_position_m"] is None:
            values["load_position_m"] = first_reference_point(reference)
        return InitialState(**values)

    @staticmethod
    def default_duration(reference: Reference, vehicle: Vehicle) -> float:
        if isinstance(reference, HoverReference):
            return 20.0
        if isinstance(reference, WaypointsReference):
            return 60.0
        from slungcli.planner import plan_path  # the planner knows the path's duration

        return plan_path(reference, vehicle).duration_s + 60.0


def first_reference_point(reference: Reference) -> Vec3:
    if isinstance(reference, HoverReference):
        return reference.position_m
    if isinstance(reference, WaypointsReference):
        return reference.waypoints_m[0]
    return reference.start_m


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


# ---------------------------------------------------------------------------------------------
# Shipped scenarios

SCENARIO_DIR = Path(__file__).parent / "missions"


def scenario_path(number: int) -> Path:
    path = SCENARIO_DIR / f"scenario{number}.yaml"
    if not path.exists():
        available = sorted(p.stem.removeprefix("scenario") for p in SCENARIO_DIR.glob("scenario*"))
        raise MissionError(f"--scenario {number}", "", f"no such scenario (available: "
                           f"{', '.join(available)})")
    return path


def mission_from_dict(data: dict[str, Any], source: str = "<mission>") -> Mission:
    """Validate already-parsed mission data (e.g. the resolved mission stored in a log)."""
    return _Validator(source).mission(data)
