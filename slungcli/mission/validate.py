"""Validation: parsed YAML data -> `Mission`, every key checked against the schema, then the
other checks and warnings.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
from typing import Any

from slungcli.mission.checks import OTHER_CHECKS, WARNINGS, _Draft
from slungcli.mission.schema import (
    REQUIRED_BY_KIND,
    SCHEMA,
    UNIT_TOLERANCE,
    Key,
    Range,
    _fmt_num,
    _join,
)
from slungcli.mission.text import _check_strings, _one_line, _type_name
from slungcli.mission.types import (
    Cable,
    Controller,
    ControllerModel,
    Drag,
    Environment,
    Ground,
    Gust,
    InitialState,
    Mission,
    MissionError,
    Rotors,
    Sensors,
    SimSettings,
    Turbulence,
    Vehicle,
    Winch,
    Wind,
)
from slungcli.planning.reference import (
    Delivery,
    HoverReference,
    PathReference,
    Reference,
    Timing,
    WaypointsReference,
    first_reference_point,
)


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
                raise self.fail(path, f"must be >= 0, got {_fmt_num(raw)}")
            if key.range is not None and not key.range.contains(raw):
                raise self.fail(path, f"{key.range.violated(raw)}, got {_fmt_num(raw)} "
                                f"(allowed: {key.range.text()})")
            return raw
        if kind == "number":
            return self.number(raw, key.rule, path, key.range)
        if kind in ("vec3", "quat"):
            size = 3 if kind == "vec3" else 4
            each = key.range if key.range is not None and not key.range.norm else None
            values = self.numbers(raw, path, size=size, rule=key.rule, each=each)
            if key.rule == "unit":
                norm = math.sqrt(sum(v * v for v in values))
                if abs(norm - 1.0) > UNIT_TOLERANCE:
                    what = "a unit quaternion" if kind == "quat" else "a unit vector"
                    raise self.fail(path, f"must be {what} (length 1 within {UNIT_TOLERANCE}), "
                                    f"got length {norm:.6g}")
            if key.range is not None and key.range.norm:
                norm = math.hypot(*values)
                if not key.range.contains(norm):
                    raise self.fail(path, f"its length {key.range.violated(norm)}, got "
                                    f"{_fmt_num(norm)} (allowed: {key.range.text()})")
            return values
        if kind == "numbers":
            values = self.numbers(raw, path, each=key.range, max_items=key.max_items)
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
        if kind == "maps":
            item_keys = ", ".join(SCHEMA[key.items])
            if not isinstance(raw, list):
                raise self.fail(path, f"must be a list of mappings (each with {item_keys}), got "
                                f"{_type_name(raw)}")
            if key.max_items is not None and len(raw) > key.max_items:
                raise self.fail(path, f"has {len(raw)} entries (allowed: at most "
                                f"{_fmt_num(key.max_items)})")
            return tuple(self.section(item, key.items, f"{path}[{i}]")
                         for i, item in enumerate(raw))
        if kind == "points":
            if not isinstance(raw, list) or not raw:
                raise self.fail(path, f"must be a non-empty list of [x, y, z] points, got "
                                f"{_type_name(raw)}")
            if key.max_items is not None and len(raw) > key.max_items:
                raise self.fail(path, f"has {len(raw)} points (allowed: at most "
                                f"{_fmt_num(key.max_items)})")
            return tuple(self.numbers(p, f"{path}[{i}]", size=3, each=key.range)
                         for i, p in enumerate(raw))
        raise AssertionError(kind)

    def number(self, raw: Any, rule: str, path: str, bounds: Range | None = None) -> float:
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise self.fail(path, f"must be a number, got {_type_name(raw)}")
        allowed = f" (allowed: {bounds.text()})" if bounds is not None else ""
        try:
            value = float(raw)
        except OverflowError:  # an integer beyond 1.8e308
            raise self.fail(path, f"out of range, got {_fmt_num(raw)}{allowed}") from None
        if not math.isfinite(value):
            raise self.fail(path, f"must be a finite number, got {raw}{allowed}")
        if rule == "positive" and value <= 0:
            raise self.fail(path, f"must be > 0, got {value:g}{allowed}")
        if rule == "negative" and value >= 0:
            raise self.fail(path, f"must be < 0, got {value:g} (the paper's appendix requires "
                            f"kp, kd, k_swing < 0 for a Hurwitz closed loop)")
        if bounds is not None and not bounds.contains(value):
            raise self.fail(path, f"{bounds.violated(value)}, got {_fmt_num(raw)}{allowed}")
        return value

    def numbers(self, raw: Any, path: str, size: int | None = None, rule: str = "",
                each: Range | None = None, max_items: int | None = None) -> tuple[float, ...]:
        if isinstance(raw, int | float) and not isinstance(raw, bool) and size is None:
            raw = [raw]
        if not isinstance(raw, list):
            shape = f"a list of {size} numbers" if size else "a list of numbers"
            raise self.fail(path, f"must be {shape}, got {_type_name(raw)}")
        if size is not None and len(raw) != size:
            raise self.fail(path, f"must have {size} numbers, got {len(raw)}")
        if not raw:
            raise self.fail(path, "must not be empty")
        if max_items is not None and len(raw) > max_items:
            raise self.fail(path, f"has {len(raw)} values (allowed: at most "
                            f"{_fmt_num(max_items)})")
        rule = rule if rule in ("positive", "negative") else ""
        return tuple(self.number(v, rule, f"{path}[{i}]", each) for i, v in enumerate(raw))

    # -- sections --------------------------------------------------------------------------

    def optional(self, raw: Any, section: str, cls: type[Any]) -> Any:
        """An optional section as its dataclass, or None where the file leaves it out."""
        return None if raw is None else cls(**self.section(raw, section))

    def mission(self, data: dict[str, Any]) -> Mission:
        _check_strings(data, self.fail)
        given = copy.deepcopy(data) if isinstance(data, dict) else None
        top = self.section(data, "", "")
        veh = self.section(top["vehicle"], "vehicle")
        veh["rotors"] = self.optional(veh["rotors"], "vehicle.rotors", Rotors)
        veh["drag"] = self.optional(veh["drag"], "vehicle.drag", Drag)
        veh["winch"] = self.optional(veh["winch"], "vehicle.winch", Winch)
        vehicle = Vehicle(**veh)
        cable = Cable() if top["cable"] is None else Cable(**self.section(top["cable"], "cable"))
        ctrl = self.section(top["controller"], "controller")
        if ctrl["k_rate"] is None:
            # ERRATA: roll/pitch stiffness ~ alpha N m/rad; zeta = 0.5 -> k = 2 zeta sqrt(alpha J_x)
            ctrl["k_rate"] = 2.0 * 0.5 * math.sqrt(ctrl["alpha"] * vehicle.inertia_kgm2[0])
        ctrl["model"] = self.optional(ctrl["model"], "controller.model", ControllerModel)
        controller = Controller(**ctrl)
        reference = self.reference(top["reference"])
        initial = self.initial_state(top["initial_state"], reference)
        environment = self.environment(top["environment"])
        sensors = self.optional(top["sensors"], "sensors", Sensors)
        sim = self.section(top["sim"] if top["sim"] is not None else {}, "sim")
        criteria = top["criteria"] if top["criteria"] is not None else {}
        draft = _Draft(self, top["name"], vehicle, controller, reference, initial, sim, criteria,
                       cable=cable, environment=environment, sensors=sensors)
        for _text, check in OTHER_CHECKS:
            check(draft)
        reference = draft.reference  # a shaped timing with its swing mode resolved
        draft.duration_s()
        warnings = tuple(_one_line(w) for _text, warn in WARNINGS for w in warn(draft))
        mission = Mission(
            name=top["name"], description=top["description"] or "", vehicle=vehicle,
            controller=controller, reference=reference, initial_state=initial,
            sim=SimSettings(**sim), criteria=criteria, cable=cable, environment=environment,
            sensors=sensors, source=self.source, warnings=warnings)
        return dataclasses.replace(mission, given=given, given_digest=mission.digest())

    def environment(self, raw: Any) -> Environment | None:
        if raw is None:
            return None
        env = self.section(raw, "environment")
        if env["wind"] is not None:
            wind = self.section(env["wind"], "environment.wind")
            wind["gusts"] = tuple(Gust(**gust) for gust in wind["gusts"])
            wind["turbulence"] = self.optional(wind["turbulence"], "environment.wind.turbulence",
                                               Turbulence)
            env["wind"] = Wind(**wind)
        env["ground"] = self.optional(env["ground"], "environment.ground", Ground)
        return Environment(**env)

    def reference(self, raw: Any) -> Reference:
        ref = self.section(raw, "reference")
        kind = ref["kind"]
        allowed = set(REQUIRED_BY_KIND[kind]) | {"kind"}
        if kind in ("hover", "path"):
            allowed |= {"delivery"}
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
        delivery = self.optional(ref["delivery"], "reference.delivery", Delivery)
        if kind == "hover":
            return HoverReference(position_m=ref["position_m"], delivery=delivery)
        if kind == "waypoints":
            return WaypointsReference(
                waypoints_m=ref["waypoints_m"], arrival_tolerance_m=ref["arrival_tolerance_m"],
                speed_tolerance_mps=ref["speed_tolerance_mps"])
        timing = self.section(ref["timing"], "reference.timing")
        return PathReference(
            start_m=ref["start_m"], final_m=ref["final_m"],
            safety_altitudes_m=ref["safety_altitudes_m"], safety_fractions=ref["safety_fractions"],
            spline=ref["spline"], timing=Timing(**timing), delivery=delivery)

    def initial_state(self, raw: Any, reference: Reference) -> InitialState:
        values = self.section(raw if raw is not None else {}, "initial_state")
        if values["load_position_m"] is None:
            values["load_position_m"] = first_reference_point(reference)
        return InitialState(**values)


def mission_from_dict(data: dict[str, Any], source: str = "<mission>") -> Mission:
    """Validate already-parsed mission data (e.g. the resolved mission stored in a log)."""
    return _Validator(source).mission(data)


def mission_from_stored(data: Any, source: str = "<mission>") -> Mission:
    """The resolved mission stored in a log (attachment mission.json), validated.

    A resolved mission carries every key, `cable` included, since issue 10; one without it was
    written before the hybrid cable existed, and was flown with the taut model, so it is read as
    `cable: {model: taut}` (a file without `cable:` would get the hybrid model)."""
    if isinstance(data, dict) and "cable" not in data:
        data = {**data, "cable": {"model": "taut"}}
    return _Validator(source).mission(data)
