"""Mission files: every bad file gets one line naming the file and the key; good ones load.

The bad files are built from a small valid mission (conftest `mission_dict`) with one key broken,
and go both through `load_mission_text` (the key path is checked on the exception) and through the
real CLI entry point (`slung plan FILE`: exit 2, one line on stderr, no traceback). A few go
through a real subprocess as well (test_cli_plan.py and the end of this file).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from slungcli.mission import (
    HoverReference,
    MissionError,
    PathReference,
    WaypointsReference,
    load_mission_file,
    load_mission_text,
    scenario_path,
)

DELETE = object()
INF, NAN = float("inf"), float("nan")


def _edit(data: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """Set (or delete, with DELETE) the value at a dotted key path; return data."""
    *parents, last = key.split(".")
    node = data
    for name in parents:
        node = node[name]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return data


def _rename(data: dict[str, Any], key: str, new_name: str) -> dict[str, Any]:
    *parents, last = key.split(".")
    node = data
    for name in parents:
        node = node[name]
    node[new_name] = node.pop(last)
    return data


HOVER = {"kind": "hover", "position_m": [0.0, 0.0, 2.0]}
WAYPOINTS = {"kind": "waypoints", "waypoints_m": [[0.0, 0.0, 3.0], [20.0, 10.0, 5.0]]}

# (id, edits, key path the message must name, words the message must contain)
# edits: list of ("set", key, value) / ("rename", key, new name)
BAD_CASES: list[tuple[str, list[tuple], str, tuple[str, ...]]] = [
    # unknown keys, with the nearest valid key suggested
    ("unknown-top", [("rename", "vehicle", "vehicel")], "vehicel",
     ("unknown key", "did you mean 'vehicle'")),
    ("unknown-vehicle", [("rename", "vehicle.quad_mass_kg", "quad_mass")], "vehicle.quad_mass",
     ("unknown key", "did you mean 'quad_mass_kg'")),
    ("unknown-timing", [("rename", "reference.timing.speed_mps", "sped_mps")],
     "reference.timing.sped_mps", ("did you mean 'speed_mps'",)),
    # missing required keys
    ("missing-name", [("set", "name", DELETE)], "name", ("missing",)),
    ("missing-controller", [("set", "controller", DELETE)], "controller", ("missing",)),
    ("missing-cable", [("set", "vehicle.cable_length_m", DELETE)], "vehicle.cable_length_m",
     ("missing",)),
    ("missing-kind", [("set", "reference.kind", DELETE)], "reference.kind", ("missing",)),
    ("missing-timing", [("set", "reference.timing", DELETE)], "reference.timing", ("missing",)),
    ("missing-speed", [("set", "reference.timing.speed_mps", DELETE)],
     "reference.timing.speed_mps", ("missing",)),
    ("missing-hover-point", [("set", "reference", {"kind": "hover"})], "reference.position_m",
     ("missing",)),
    ("empty-required", [("set", "vehicle.quad_mass_kg", None)], "vehicle.quad_mass_kg",
     ("empty",)),
    # wrong types
    ("string-for-number", [("set", "vehicle.quad_mass_kg", "heavy")], "vehicle.quad_mass_kg",
     ("must be a number", "string")),
    ("quoted-number", [("set", "sim.dt_s", "0.001")], "sim.dt_s", ("must be a number",)),
    ("number-for-list", [("set", "vehicle.inertia_kgm2", 0.04)], "vehicle.inertia_kgm2",
     ("list of 3 numbers",)),
    ("bool-for-number", [("set", "controller.k_swing", True)], "controller.k_swing",
     ("must be a number", "boolean")),
    ("list-for-number", [("set", "vehicle.load_mass_kg", [0.1])], "vehicle.load_mass_kg",
     ("must be a number", "list")),
    ("short-vector", [("set", "reference.start_m", [0.0, 0.0])], "reference.start_m",
     ("3 numbers",)),
    ("string-in-vector", [("set", "controller.kd", [-1.5, "x", -3.0])], "controller.kd[1]",
     ("must be a number",)),
    ("number-for-name", [("set", "name", 5)], "name", ("string",)),
    ("scalar-for-section", [("set", "sim", "fast")], "sim", ("mapping",)),
    ("bad-choice", [("set", "reference.spline", "cubic")], "reference.spline",
     ("not allowed", "natural-cubic", "not-a-knot")),
    ("bad-kind", [("set", "reference.kind", "circle")], "reference.kind",
     ("hover", "waypoints", "path")),
    ("point-not-list", [("set", "reference", {"kind": "waypoints", "waypoints_m": [1, 2, 3]})],
     "reference.waypoints_m[0]", ("3 numbers",)),
    # non-finite numbers
    ("inf-mass", [("set", "vehicle.quad_mass_kg", INF)], "vehicle.quad_mass_kg", ("finite",)),
    ("nan-length", [("set", "vehicle.cable_length_m", NAN)], "vehicle.cable_length_m",
     ("finite",)),
    ("nan-in-gain", [("set", "controller.kp", [-1.75, NAN, -4.0])], "controller.kp[1]",
     ("finite",)),
    ("inf-start", [("set", "reference.start_m", [0.0, -INF, 0.0])], "reference.start_m[1]",
     ("finite",)),
    # non-positive masses, length, inertia, dt, duration
    ("zero-quad-mass", [("set", "vehicle.quad_mass_kg", 0)], "vehicle.quad_mass_kg", ("> 0",)),
    ("negative-load-mass", [("set", "vehicle.load_mass_kg", -0.1)], "vehicle.load_mass_kg",
     ("> 0",)),
    ("zero-length", [("set", "vehicle.cable_length_m", 0.0)], "vehicle.cable_length_m",
     ("> 0",)),
    ("zero-inertia", [("set", "vehicle.inertia_kgm2", [0.04, 0.0, 0.07])],
     "vehicle.inertia_kgm2[1]", ("> 0",)),
    ("negative-inertia", [("set", "vehicle.inertia_kgm2", [0.04, 0.04, -0.07])],
     "vehicle.inertia_kgm2[2]", ("> 0",)),
    ("zero-dt", [("set", "sim.dt_s", 0.0)], "sim.dt_s", ("> 0",)),
    ("negative-dt", [("set", "sim.dt_s", -0.001)], "sim.dt_s", ("> 0",)),
    ("zero-duration", [("set", "sim.duration_s", 0)], "sim.duration_s", ("> 0",)),
    ("negative-duration", [("set", "sim.duration_s", -5.0)], "sim.duration_s", ("> 0",)),
    ("zero-gravity", [("set", "vehicle.gravity_mps2", 0.0)], "vehicle.gravity_mps2", ("> 0",)),
    ("zero-speed", [("set", "reference.timing.speed_mps", 0.0)], "reference.timing.speed_mps",
     ("> 0",)),
    # cable direction and attitude not (close to) unit length
    ("long-cable-direction", [("set", "initial_state.cable_direction", [0.0, 0.0, -2.0])],
     "initial_state.cable_direction", ("unit vector",)),
    ("short-cable-direction", [("set", "initial_state.cable_direction", [0.5, 0.0, -0.5])],
     "initial_state.cable_direction", ("unit vector",)),
    ("zero-cable-direction", [("set", "initial_state.cable_direction", [0.0, 0.0, 0.0])],
     "initial_state.cable_direction", ("unit vector",)),
    ("bad-quaternion", [("set", "initial_state.attitude", [1.0, 0.1, 0.0, 0.0])],
     "initial_state.attitude", ("unit quaternion",)),
    # gains with the wrong sign: the appendix requires kp, kd, k_swing < 0
    ("positive-kp", [("set", "controller.kp", [-1.75, 1.75, -4.0])], "controller.kp[1]",
     ("< 0", "appendix")),
    ("zero-kd", [("set", "controller.kd", [-1.5, -1.5, 0.0])], "controller.kd[2]",
     ("< 0", "appendix")),
    ("positive-k-swing", [("set", "controller.k_swing", 2.0)], "controller.k_swing",
     ("< 0", "appendix")),
    ("zero-k-swing", [("set", "controller.k_swing", 0)], "controller.k_swing",
     ("< 0", "appendix")),
    # path geometry
    ("start-equals-final", [("set", "reference.final_m", [1.0, 2.0, 0.5])], "reference.final_m",
     ("differ",)),
    ("no-safety-altitude", [("set", "reference.safety_altitudes_m", [])],
     "reference.safety_altitudes_m", ("empty",)),
    ("fraction-zero", [("set", "reference.safety_fractions", [0.0])],
     "reference.safety_fractions[0]", ("between 0 and 1",)),
    ("fraction-one", [("set", "reference.safety_fractions", [1.0])],
     "reference.safety_fractions[0]", ("between 0 and 1",)),
    ("fraction-above-one", [("set", "reference.safety_fractions", [1.5])],
     "reference.safety_fractions[0]", ("between 0 and 1",)),
    ("fraction-negative", [("set", "reference.safety_fractions", [-0.2])],
     "reference.safety_fractions[0]", ("between 0 and 1",)),
    ("fractions-decreasing", [("set", "reference.safety_altitudes_m", [6.0, 5.0]),
                              ("set", "reference.safety_fractions", [0.6, 0.4])],
     "reference.safety_fractions[1]", ("increase",)),
    ("fractions-equal", [("set", "reference.safety_altitudes_m", [6.0, 5.0]),
                         ("set", "reference.safety_fractions", [0.5, 0.5])],
     "reference.safety_fractions[1]", ("increase",)),
    ("fractions-count", [("set", "reference.safety_fractions", [0.3, 0.6])],
     "reference.safety_fractions", ("one fraction per safety altitude",)),
    ("vertical-repeated-altitude", [("set", "reference.final_m", [1.0, 2.0, 4.0]),
                                    ("set", "reference.safety_altitudes_m", [0.5])],
     "reference.safety_altitudes_m[0]", ("vertical",)),
    ("vertical-final-at-last-altitude", [("set", "reference.final_m", [1.0, 2.0, 6.0])],
     "reference.final_m", ("vertical",)),
    ("smooth-without-accel", [("set", "reference.timing.profile", "smooth")],
     "reference.timing.max_accel_mps2", ("smooth",)),
    ("constant-speed-with-accel", [("set", "reference.timing.max_accel_mps2", 1.0)],
     "reference.timing.max_accel_mps2", ("smooth",)),
    # a reference key used with the wrong kind
    ("waypoints-on-hover", [("set", "reference", {**HOVER, "waypoints_m": [[0, 0, 1]]})],
     "reference.waypoints_m", ("not used by a 'hover' reference",)),
    ("spline-on-waypoints", [("set", "reference", {**WAYPOINTS, "spline": "not-a-knot"})],
     "reference.spline", ("not used by a 'waypoints' reference",)),
    ("position-on-path", [("set", "reference.position_m", [0, 0, 1])], "reference.position_m",
     ("not used by a 'path' reference",)),
    # sim settings that cannot work
    ("dt-too-large", [("set", "sim.dt_s", 0.5)], "sim.dt_s", ("<= 0.1",)),
    ("log-faster-than-dt", [("set", "sim.log_rate_hz", 5000.0)], "sim.log_rate_hz",
     ("1/dt_s",)),
    ("criteria-not-mapping", [("set", "criteria", [1, 2])], "criteria", ("mapping",)),
    # B.2: every number within a stated physical range, the range in the message
    ("tiny-dt", [("set", "sim.dt_s", 1e-300)], "sim.dt_s", (">= 1e-6 s", "1e-6 .. 0.1 s")),
    ("small-dt", [("set", "sim.dt_s", 1e-20)], "sim.dt_s", (">= 1e-6 s",)),
    ("tiny-log-rate", [("set", "sim.log_rate_hz", 1e-300)], "sim.log_rate_hz",
     (">= 0.001 Hz", "0.001 .. 1e6 Hz")),
    ("long-duration", [("set", "sim.duration_s", 1e9)], "sim.duration_s", ("<= 1e7 s",)),
    ("duration-too-many-steps", [("set", "sim.duration_s", 1e5 + 1.0)], "sim.duration_s",
     ("1e8 steps", "sim.dt_s")),
    ("duration-too-many-samples", [("set", "sim.dt_s", 0.01), ("set", "sim.duration_s", 2e5)],
     "sim.log_rate_hz", ("1e7 log samples",)),
    ("duration-under-one-step", [("set", "sim.duration_s", 1e-4)], "sim.duration_s",
     ("one step",)),
    ("huge-mass", [("set", "vehicle.quad_mass_kg", 1e308)], "vehicle.quad_mass_kg",
     ("<= 1e4 kg", "0.001 .. 1e4 kg")),
    ("tiny-load-mass", [("set", "vehicle.load_mass_kg", 1e-5)], "vehicle.load_mass_kg",
     (">= 0.001 kg",)),
    ("400-digit-mass", [("set", "vehicle.load_mass_kg", 10**399)], "vehicle.load_mass_kg",
     ("an integer of 400 digits", "0.001 .. 1e4 kg")),
    ("400-digit-seed", [("set", "sim.seed", 10**399)], "sim.seed",
     ("an integer of 400 digits", "0 .. 2^63 - 1")),
    ("seed-2-to-63", [("set", "sim.seed", 2**63)], "sim.seed", ("<= 2^63 - 1",)),
    ("long-cable", [("set", "vehicle.cable_length_m", 5e3)], "vehicle.cable_length_m",
     ("<= 1000 m",)),
    ("huge-inertia", [("set", "vehicle.inertia_kgm2", [0.04, 1e300, 0.07])],
     "vehicle.inertia_kgm2[1]", ("<= 1e4 kg m^2",)),
    ("huge-gravity", [("set", "vehicle.gravity_mps2", 1e6)], "vehicle.gravity_mps2",
     ("<= 100 m/s^2",)),
    ("huge-gain", [("set", "controller.kp", [-1e300, -1.75, -4.0])], "controller.kp[0]",
     (">= -1e4 1/s^2",)),
    ("huge-alpha", [("set", "controller.alpha", 1e300)], "controller.alpha", ("<= 1e5 N m/rad",)),
    ("tiny-delta", [("set", "controller.delta", 1e-300)], "controller.delta", (">= 1e-9 N",)),
    ("far-start", [("set", "reference.start_m", [1e7, 2.0, 0.5])], "reference.start_m[0]",
     ("<= 1e6 m",)),
    ("far-safety-altitude", [("set", "reference.safety_altitudes_m", [-1e300])],
     "reference.safety_altitudes_m[0]", (">= -1e6 m",)),
    ("huge-velocity", [("set", "initial_state.load_velocity_mps", [80.0, 0.0, 70.0])],
     "initial_state.load_velocity_mps", ("length must be <= 100 m/s", "106.3")),
    ("huge-body-rate", [("set", "initial_state.body_rate_radps", [0.0, 1e200, 0.0])],
     "initial_state.body_rate_radps", ("<= 100 rad/s",)),
    ("tiny-path-speed", [("set", "reference.timing.speed_mps", 1e-300)],
     "reference.timing.speed_mps", (">= 0.001 m/s",)),
    ("slow-long-path", [("set", "reference.final_m", [9.0e5, 8.0, 2.5]),
                        ("set", "reference.timing.speed_mps", 1e-3)],
     "reference.timing.speed_mps", ("1e8 steps", "sim.dt_s")),
    ("close-safety-point", [("set", "reference.safety_fractions", [1e-5])],
     "reference.safety_fractions[0]", ("0.001 m",)),
    ("many-safety-points", [("set", "reference.safety_altitudes_m", [6.0] * 101)],
     "reference.safety_altitudes_m", ("at most 100",)),
    # the log rate must divide the step rate: named with both keys at load
    ("log-rate-not-dividing", [("set", "sim.dt_s", 0.003)], "sim.log_rate_hz",
     ("sim.dt_s", "sim.log_rate_hz", "3.33333", "whole number")),
    # A.5: criteria checked at load
    ("criteria-unknown-metric", [("set", "criteria", {"tracking.finall_m": {"max": 1}})],
     "criteria.tracking.finall_m", ("unknown metric", "tracking.final_m")),
    ("criteria-bool-bound", [("set", "criteria", {"tracking.final_m": {"max": True}})],
     "criteria.tracking.final_m.max", ("must be a number",)),
    ("criteria-nan-bound", [("set", "criteria", {"tracking.final_m": {"min": NAN}})],
     "criteria.tracking.final_m.min", ("finite",)),
    ("criteria-string-bound", [("set", "criteria", {"tracking.final_m": {"max": "0.1"}})],
     "criteria.tracking.final_m.max", ("must be a number",)),
    ("criteria-min-above-max", [("set", "criteria", {"tension.min_n": {"min": 2, "max": 1}})],
     "criteria.tension.min_n", ("min 2 is above max 1",)),
    ("criteria-bad-limit-key", [("set", "criteria", {"tension.min_n": {"below": 2}})],
     "criteria.tension.min_n", ("unknown limit key",)),
    ("criteria-huge-int", [("set", "criteria", {"tension.min_n": {"min": 10**400}})],
     "criteria.tension.min_n", ("finite",)),
]


def _apply(data: dict[str, Any], edits: list[tuple]) -> dict[str, Any]:
    for op, key, value in edits:
        _edit(data, key, value) if op == "set" else _rename(data, key, value)
    return data


def _assert_one_line(code: int, out: str, err: str, path: Path, key: str) -> str:
    assert code == 2, (code, out, err)
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert str(path) in lines[0]
    assert key in lines[0]
    return lines[0]


def test_base_mission_is_valid(mission_dict) -> None:
    """The cases below break one key each: the unbroken mission must load (else they prove
    nothing)."""
    mission = load_mission_text(yaml.safe_dump(mission_dict()), "base.yaml")
    assert isinstance(mission.reference, PathReference)


@pytest.mark.parametrize(("edits", "key", "words"), [c[1:] for c in BAD_CASES],
                         ids=[c[0] for c in BAD_CASES])
def test_bad_mission_is_refused(mission_dict, write_mission, call_slung, edits, key, words):
    data = _apply(mission_dict(), edits)
    text = yaml.safe_dump(data, sort_keys=False)
    with pytest.raises(MissionError) as info:
        load_mission_text(text, "m.yaml")
    err = info.value
    assert err.key == key
    assert str(err).startswith(f"m.yaml: {key}: ")
    assert "\n" not in str(err)
    for word in words:
        assert word in str(err)
    # the same file through the real CLI entry point
    path = write_mission(text, "bad.yaml")
    line = _assert_one_line(*call_slung("plan", path), path, key)
    assert line.startswith("slung: error: ")
    for word in words:
        assert word in line


def _text_error(text: str) -> MissionError:
    with pytest.raises(MissionError) as info:
        load_mission_text(text, "t.yaml")
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("t.yaml: ")
    return info.value


def test_yaml_syntax_error_names_line_and_column() -> None:
    # the second ':' of "  load_mass_kg: 0.146: 2" is on line 4, column 22
    text = "name: x\nvehicle:\n  quad_mass_kg: 1.0\n  load_mass_kg: 0.146: 2\n"
    err = _text_error(text)
    assert "line 4, column 22" in str(err)
    assert "YAML syntax error" in str(err)
    err = _text_error("name: [1, 2\nx: 3\n")  # unclosed list: the ':' on line 2 is unexpected
    assert re.search(r"line 2, column \d+", str(err))
    err = _text_error("\tname: x\n")
    assert "line 1, column 1" in str(err)


@pytest.mark.parametrize("text", ["name: a\nname: b\n",
                                  "name: a\nvehicle:\n  quad_mass_kg: 1\n  quad_mass_kg: 2\n"],
                         ids=["top", "nested"])
def test_duplicate_key_is_refused(text: str) -> None:
    err = _text_error(text)
    assert "duplicate key" in str(err)
    assert re.search(r"line \d+", str(err))


def test_unhashable_key_is_refused_without_traceback() -> None:
    assert "key" in str(_text_error("? [1, 2]\n: 3\n"))


@pytest.mark.parametrize(("text", "words"), [
    ("", ("empty",)),
    ("# only a comment\n\n", ("empty",)),
    ("- 1\n- 2\n", ("top level", "list")),
    ("just a string\n", ("top level", "string")),
    ("42\n", ("top level", "number")),
], ids=["empty", "comments-only", "list", "string", "number"])
def test_not_a_mission_document(text: str, words: tuple[str, ...]) -> None:
    err = _text_error(text)
    for word in words:
        assert word in str(err)


@pytest.mark.parametrize(("content", "words"), [
    (b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x00binary", ("not a text file",)),
    (b"name: x\x00\x01\x02\n", ("not a text file",)),  # valid UTF-8, but NUL is not YAML
], ids=["not-utf8", "nul-bytes"])
def test_binary_file_is_refused(write_mission, call_slung, content: bytes, words) -> None:
    path = write_mission(content, "binary.yaml")
    with pytest.raises(MissionError) as info:
        load_mission_file(path)
    assert "\n" not in str(info.value)
    for word in words:
        assert word in str(info.value)
    code, _out, err = call_slung("plan", path)
    assert code == 2 and len(err.splitlines()) == 1 and str(path) in err


def test_missing_file_and_folder_are_refused(tmp_path: Path, call_slung) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(MissionError, match="no such file"):
        load_mission_file(missing)
    with pytest.raises(MissionError, match="folder"):
        load_mission_file(tmp_path)
    for path in (missing, tmp_path):
        code, _out, err = call_slung("plan", path)
        assert code == 2 and len(err.splitlines()) == 1 and str(path) in err, err


def test_exponent_without_dot_is_a_number(mission_dict) -> None:
    """PyYAML (YAML 1.1) reads 1e-3 as a string; a mission reads it as the number a user means,
    without changing yaml.safe_load for anyone else."""
    text = yaml.safe_dump(mission_dict()).replace("dt_s: 0.001", "dt_s: 1e-3")
    assert "dt_s: 1e-3" in text
    assert load_mission_text(text).sim.dt_s == 0.001
    assert yaml.safe_load("x: 1e-3") == {"x": "1e-3"}


# ---------------------------------------------------------------------------------------------
# good missions: defaults


MINIMAL = """
name: minimal
vehicle: {quad_mass_kg: 2.0, load_mass_kg: 0.5, cable_length_m: 1.0, inertia_kgm2: [0.1, 0.1, 0.2]}
controller: {kp: [-1, -1, -2], kd: [-1, -1, -2], k_swing: -1, alpha: 20}
"""


def test_defaults_of_a_hover_mission() -> None:
    m = load_mission_text(MINIMAL + "reference: {kind: hover, position_m: [1, 2, 3]}\n")
    assert m.vehicle.gravity_mps2 == 9.81
    assert m.vehicle.total_mass_kg == 2.5
    # ERRATA: k_Omega = 2 zeta sqrt(alpha J_x) with zeta = 0.5
    assert m.controller.k_rate == pytest.approx(math.sqrt(20 * 0.1), rel=1e-12)
    assert (m.controller.k_f, m.controller.delta) == (1.0, 0.001)
    assert isinstance(m.reference, HoverReference)
    assert m.reference.position_m == (1.0, 2.0, 3.0)
    init = m.initial_state
    assert init.load_position_m == (1.0, 2.0, 3.0)  # the reference's first point
    assert init.load_velocity_mps == (0.0, 0.0, 0.0)
    assert init.cable_direction == (0.0, 0.0, -1.0)  # hanging
    assert init.attitude == (1.0, 0.0, 0.0, 0.0)  # level
    assert init.body_rate_radps == (0.0, 0.0, 0.0)
    assert (m.sim.duration_s, m.sim.dt_s, m.sim.log_rate_hz) == (20.0, 0.001, 100.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.name = "changed"  # type: ignore[misc]
    json.dumps(m.to_dict(), allow_nan=False)


def test_defaults_of_waypoints_and_path_missions() -> None:
    m = load_mission_text(MINIMAL + "reference: {kind: waypoints, waypoints_m: [[0, 0, 3]]}\n")
    assert isinstance(m.reference, WaypointsReference)
    assert (m.reference.arrival_tolerance_m, m.reference.speed_tolerance_mps) == (0.1, 0.1)
    assert m.sim.duration_s == 60.0
    m = load_mission_text(MINIMAL + "reference: {kind: path, start_m: [0, 0, 0], final_m: "
                          "[3, 4, 0], safety_altitudes_m: 2, timing: {profile: constant-speed, "
                          "speed_mps: 0.5}}\n")
    assert isinstance(m.reference, PathReference)
    assert m.reference.spline == "natural-cubic"
    assert m.reference.safety_altitudes_m == (2.0,)
    assert m.reference.safety_fractions is None
    assert m.sim.duration_s == pytest.approx(5.0 / 0.5 + 60.0)  # the path, then 60 s of hover


def test_hand_written_good_missions_load(missions_dir: Path) -> None:
    own = load_mission_file(missions_dir / "own_smooth.yaml")
    assert own.reference.timing.profile == "smooth"
    assert own.sim.dt_s == 0.002
    vertical = load_mission_file(missions_dir / "vertical.yaml")
    assert vertical.reference.start_m[:2] == vertical.reference.final_m[:2]


@pytest.mark.parametrize(("name", "key"), [("bad_syntax.yaml", "line 4"),
                                           ("bad_unknown_key.yaml", "vehicel"),
                                           ("bad_gain_sign.yaml", "controller.k_swing")])
def test_hand_written_bad_missions(missions_dir: Path, name: str, key: str) -> None:
    with pytest.raises(MissionError, match=re.escape(key)):
        load_mission_file(missions_dir / name)


# ---------------------------------------------------------------------------------------------
# the shipped scenarios carry the paper's values (Sec. V, Table I), with ERRATA's changes


@pytest.mark.parametrize("number", [1, 2, 3])
def test_shipped_scenario_carries_table_one_and_the_gains(number: int) -> None:
    m = load_mission_file(scenario_path(number))
    v, c = m.vehicle, m.controller
    # Table I
    assert (v.quad_mass_kg, v.load_mass_kg, v.cable_length_m) == (1.0, 0.146, 0.65)
    assert v.inertia_kgm2 == (0.04352, 0.04352, 0.07072)
    assert v.gravity_mps2 == 9.81
    # Sec. V-A gains, the same in all three scenarios
    assert c.kp == (-1.75, -1.75, -4.0)
    assert c.kd == (-1.5, -1.5, -3.0)
    assert c.k_swing == -2.0
    assert (c.k_f, c.delta) == (1.0, 0.001)
    # ERRATA: alpha = 3 cannot work; scenarios 1, 2 use alpha 1000, k_Omega 6.6, scenario 3
    # alpha 20 with k_Omega = 2 * 0.5 * sqrt(20 * 0.04352)
    if number == 3:
        assert c.alpha == 20.0
        assert c.k_rate == pytest.approx(math.sqrt(20 * 0.04352), abs=5e-4)
    else:
        assert (c.alpha, c.k_rate) == (1000.0, 6.6)
    assert m.initial_state.load_velocity_mps == (0.0, 0.0, 0.0)
    assert m.initial_state.attitude == (1.0, 0.0, 0.0, 0.0)
    assert m.initial_state.body_rate_radps == (0.0, 0.0, 0.0)


def test_scenario_1_initial_conditions() -> None:
    m = load_mission_file(scenario_path(1))
    assert isinstance(m.reference, HoverReference)
    assert m.reference.position_m == (0.0, 0.0, 2.0)
    assert m.initial_state.load_position_m == (0.0, 0.0, 1.0)
    r = (math.sin(1.56) * math.cos(math.pi / 4), math.sin(1.56) * math.sin(math.pi / 4),
         -math.cos(1.56))
    assert m.initial_state.cable_direction == pytest.approx(r, abs=1e-12)
    assert m.initial_state.cable_angular_velocity_radps == (0.0, 0.2, 0.0)  # as printed
    assert m.sim.duration_s == 20.0


def test_scenario_2_waypoints() -> None:
    m = load_mission_file(scenario_path(2))
    ref = m.reference
    assert isinstance(ref, WaypointsReference)
    # the paper's per-axis lists x_d = [0, 20, -1], y_d = [0, 10, 1], z_d = [3, 5, 10]
    assert ref.waypoints_m == ((0.0, 0.0, 3.0), (20.0, 10.0, 5.0), (-1.0, 1.0, 10.0))
    assert (ref.arrival_tolerance_m, ref.speed_tolerance_mps) == (0.1, 0.1)
    assert m.initial_state.load_position_m == (0.0, 0.0, 1.0)
    assert m.initial_state.cable_direction == (0.0, 0.0, -1.0)
    assert m.initial_state.cable_angular_velocity_radps == (0.0, 0.0, 0.0)
    assert m.sim.duration_s == 60.0


def test_scenario_3_path() -> None:
    m = load_mission_file(scenario_path(3))
    ref = m.reference
    assert isinstance(ref, PathReference)
    assert ref.start_m == (0.0, 0.0, 0.0)
    assert ref.final_m == (15.0, -10.0, 3.0)
    assert ref.safety_altitudes_m == (12.0,)
    assert ref.safety_fractions == pytest.approx((7 / 15,), abs=1e-12)
    assert ref.spline == "not-a-knot"
    assert (ref.timing.profile, ref.timing.speed_mps) == ("constant-speed", 0.1)
    assert m.initial_state.load_position_m == (0.0, -1.0, -2.0)
    assert m.initial_state.cable_direction == (0.0, 0.0, -1.0)
    # ERRATA: the path (sqrt(15^2 + 10^2) / 0.1 s) then 60 s of hover
    assert m.sim.duration_s == pytest.approx(math.sqrt(325) / 0.1 + 60.0, rel=1e-12)


def test_scenarios_are_package_data() -> None:
    import slungcli

    package = Path(slungcli.__file__).resolve().parent
    for number in (1, 2, 3):
        path = scenario_path(number).resolve()
        assert path.is_file()
        assert package in path.parents
    with pytest.raises(MissionError, match="no such scenario"):
        scenario_path(9)


def test_bad_files_through_a_real_subprocess(missions_dir: Path, tmp_path: Path,
                                             run_slung) -> None:
    """Representative bad inputs through the real `slung` command (one subprocess each)."""
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)))
    cases = [(missions_dir / "bad_syntax.yaml", "line 4, column 22"),
             (missions_dir / "bad_unknown_key.yaml", "did you mean 'vehicle'"),
             (missions_dir / "bad_gain_sign.yaml", "controller.k_swing"),
             (binary, "not a text file"),
             (tmp_path / "missing.yaml", "no such file"),
             (tmp_path, "folder")]
    for path, words in cases:
        code, out, err = run_slung("plan", path)
        assert code == 2, (path, out, err)
        assert out == ""
        assert "Traceback" not in err
        assert len(err.splitlines()) == 1, err
        assert str(path) in err and words in err, err


# ---------------------------------------------------------------------------------------------
# B.1: control characters in names and text are refused at load


CONTROL_NAMES = [("nul", "a\0b"), ("esc", "cargo\x1b[2J"), ("cr", "a\rb"), ("lf", "a\nb"),
                 ("tab", "a\tb"), ("del", "a\x7fb"), ("c1-nel", "a\x85b"), ("c1-csi", "a\x9b2J"),
                 ("bidi-override", "a\u202eb"), ("line-separator", "a\u2028b")]


@pytest.mark.parametrize("name", [c[1] for c in CONTROL_NAMES], ids=[c[0] for c in CONTROL_NAMES])
@pytest.mark.parametrize("key", ["name", "description"])
def test_control_characters_are_refused(mission_dict, write_mission, call_slung, key: str,
                                        name: str) -> None:
    data = mission_dict()
    data[key] = name
    text = yaml.safe_dump(data)  # writes the character as a double-quoted escape
    assert all(ord(c) >= 0x20 or c == "\n" for c in text)
    err = _text_error(text)
    assert err.key == key
    assert "control character" in str(err)
    first = next(c for c in name if not c.isprintable())
    assert f"U+{ord(first):04X}" in str(err)
    assert str(err).isprintable()  # the message itself carries no raw control character
    code, out, err_text = call_slung("plan", write_mission(text))
    assert code == 2 and out == "" and len(err_text.splitlines()) == 1
    assert err_text.rstrip("\n").isprintable()


def test_control_characters_in_keys_and_criteria_are_not_echoed(mission_dict) -> None:
    data = mission_dict()
    data["vehicle"]["quad\x1b[31m_mass"] = 1.0
    err = _text_error(yaml.safe_dump(data))
    assert err.key == "vehicle.quad\\x1b[31m_mass"
    assert str(err).isprintable()
    data = mission_dict()
    data["criteria"] = {"tracking.final\x1b]0;owned\x07_m": {"max": 1}}
    err = _text_error(yaml.safe_dump(data))
    assert err.key == "criteria.tracking.final\\x1b]0;owned\\x07_m"
    assert str(err).isprintable()


def test_stored_mission_with_a_control_character_is_refused(mission_dict) -> None:
    """A crafted log's resolved mission goes through mission_from_dict: same check."""
    from slungcli.mission import mission_from_dict

    data = load_mission_text(yaml.safe_dump(mission_dict())).to_dict()
    data["name"] = "../x\x1b[8m"
    with pytest.raises(MissionError, match="control character") as info:
        mission_from_dict(data, "run.mcap (stored mission)")
    assert info.value.key == "name"


def test_printable_names_are_kept_unchanged(mission_dict) -> None:
    data = mission_dict()
    data["name"] = "Lastträger ✈ ../ x"  # the cli makes a safe file name of it; load keeps it
    data["description"] = "mit Umlauten: äöü, and 'quotes'"
    m = load_mission_text(yaml.safe_dump(data, allow_unicode=True))
    assert m.name == "Lastträger ✈ ../ x"
    assert m.description == data["description"]


# ---------------------------------------------------------------------------------------------
# B.2: ranges at their edges, and the path timing checked without the planner


def test_range_edges_are_allowed(mission_dict) -> None:
    """Each bound is inclusive where the schema says so: the extreme allowed values load."""
    data = mission_dict()
    data["vehicle"].update(quad_mass_kg=1e4, load_mass_kg=1e-3, cable_length_m=1e3)
    data["sim"].update(dt_s=1e-6, duration_s=1.0, log_rate_hz=1e6, seed=2**63 - 1)
    data["initial_state"]["load_velocity_mps"] = [60.0, 0.0, 80.0]  # length exactly 100 m/s
    m = load_mission_text(yaml.safe_dump(data))
    assert (m.vehicle.quad_mass_kg, m.vehicle.load_mass_kg) == (1e4, 1e-3)
    assert m.sim.seed == 2**63 - 1
    # the step bound: 1e5 s at 1 ms is 1e8 steps and 1e7 samples at 100 Hz, exactly allowed
    data = mission_dict()
    data["sim"]["duration_s"] = 1e5
    assert load_mission_text(yaml.safe_dump(data)).sim.duration_s == 1e5


def test_messages_carry_the_schema_range(mission_dict) -> None:
    """The range in a message is the one `slung mission --schema` prints for that key."""
    from slungcli.mission import schema_reference
    from slungcli.mission.schema import SCHEMA

    table = schema_reference()
    for section, name, value in [("vehicle", "quad_mass_kg", 2e4), ("sim", "dt_s", 1.0),
                                 ("reference.timing", "speed_mps", 1e3)]:
        data = mission_dict()
        node = data
        for part in section.split("."):
            node = node[part]
        node[name] = value
        err = _text_error(yaml.safe_dump(data))
        allowed = SCHEMA[section][name].range.text()
        assert f"(allowed: {allowed})" in str(err)
        assert f"| `{section}.{name}` |" in table
        row = next(line for line in table.splitlines() if f"`{section}.{name}`" in line)
        assert row.rstrip(" |").endswith(allowed)


def test_path_timing_is_checked_without_the_planner(mission_dict, run_python) -> None:
    """A path whose planned duration exceeds the step bound is refused at load, before (and
    without) the planner: length / speed_mps is a lower bound of any timing's duration."""
    data = mission_dict()
    data["reference"]["final_m"] = [1e6, 2.0, 0.5]
    data["reference"]["timing"] = {"profile": "smooth", "speed_mps": 0.01,
                                   "max_accel_mps2": 1.0}
    code = (
        "import sys, time, yaml\n"
        "from slungcli.mission import load_mission_text, MissionError\n"
        f"text = {yaml.safe_dump(data)!r}\n"
        "t = time.perf_counter()\n"
        "try:\n"
        "    load_mission_text(text, 'm.yaml')\n"
        "except MissionError as e:\n"
        "    print(e.key, time.perf_counter() - t, 'slungcli.planning.path' in sys.modules)\n")
    rc, out, err = run_python(code)
    assert rc == 0, err
    key, seconds, planner = out.split()
    assert key == "reference.timing.speed_mps"
    assert float(seconds) < 0.5
    assert planner == "False"


def test_default_duration_over_the_step_bound_is_refused(mission_dict) -> None:
    """A smooth path whose spline is steep: length / speed is short, but the planned duration
    (the planner's) exceeds the step bound; the default duration is refused, naming it."""
    data = mission_dict()
    del data["sim"]["duration_s"]
    data["sim"]["dt_s"] = 1e-6  # 1e8 steps = 100 s
    data["reference"]["timing"] = {"profile": "constant-speed", "speed_mps": 0.05}
    # horizontal distance 10 m at 0.05 m/s: 200 s of path alone, + 60 s, over 100 s
    err = _text_error(yaml.safe_dump(data))
    assert err.key == "reference.timing.speed_mps"
    data["reference"]["timing"] = {"profile": "constant-speed", "speed_mps": 0.5}
    # 20 s of path + 60 s = 80 s: 8e7 steps, allowed; log samples 8e3
    m = load_mission_text(yaml.safe_dump(data))
    assert m.sim.duration_s == pytest.approx(10.0 / 0.5 + 60.0)
    data["reference"]["timing"] = {"profile": "constant-speed", "speed_mps": 0.2}
    # 50 s of path (allowed by the path check: 5e7 steps) + 60 s = 110 s: 1.1e8 steps
    err = _text_error(yaml.safe_dump(data))
    assert err.key == "sim.duration_s"
    assert "the default" in str(err) and "1e8 steps" in str(err)


@pytest.mark.parametrize("args", [("--dt", "1e-300"), ("--dt", "1e-20"), ("--duration", "1e9")],
                         ids=["dt-1e-300", "dt-1e-20", "duration-1e9"])
def test_extreme_sim_options_exit_2_at_once(tmp_path: Path, run_slung, args) -> None:
    """Once SIGFPE, a 10-minute run, a MemoryError: now one line and exit 2, in seconds."""
    code, out, err = run_slung("sim", "--scenario", "1", *args, "-o", tmp_path / "x.mcap",
                               timeout=30.0)
    assert code == 2, (code, out, err)
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "x.mcap").exists()


# ---------------------------------------------------------------------------------------------
# B.4: files that are not regular files, or too large, or YAML that expands


def test_fifo_is_refused_without_blocking(tmp_path: Path, run_slung) -> None:
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    with pytest.raises(MissionError, match="FIFO") as info:
        load_mission_file(fifo)  # would block forever in open() if it were opened for reading
    assert "regular file" in str(info.value)
    code, _out, err = run_slung("mission", fifo, timeout=20.0)
    assert code == 2 and len(err.splitlines()) == 1 and "FIFO" in err


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero and /dev/urandom")
def test_devices_are_refused_also_through_a_symlink(tmp_path: Path, run_slung) -> None:
    link = tmp_path / "zero.yaml"
    link.symlink_to("/dev/zero")
    for path in (link, Path("/dev/urandom")):
        with pytest.raises(MissionError, match="device"):
            load_mission_file(path)
    code, _out, err = run_slung("sim", link, timeout=20.0)
    assert code == 2 and len(err.splitlines()) == 1 and "device" in err and str(link) in err


def test_file_kind_is_checked_on_the_open_descriptor(tmp_path: Path, monkeypatch) -> None:
    """A file swapped for a FIFO between stat and open is caught by fstat: the descriptor is
    opened non-blocking, so even then nothing blocks."""
    from slungcli.mission import files as mission_files

    fifo = tmp_path / "swapped.yaml"
    os.mkfifo(fifo)
    real_stat = os.stat
    regular = real_stat(Path(mission_files.__file__))
    monkeypatch.setattr(mission_files.os, "stat", lambda p, *a, **k: regular)  # "was regular"
    with pytest.raises(MissionError, match="FIFO"):
        load_mission_file(fifo)


def test_size_limit(mission_dict, write_mission) -> None:
    from slungcli.mission.schema import MAX_FILE_BYTES

    base = yaml.safe_dump(mission_dict())
    padded = base + "#" * (MAX_FILE_BYTES - len(base.encode()) - 1) + "\n"  # exactly 1 MiB
    assert len(padded.encode()) == MAX_FILE_BYTES
    assert load_mission_file(write_mission(padded, "big.yaml")).name == "test-mission"
    with pytest.raises(MissionError, match="1 MiB"):
        load_mission_file(write_mission(padded + "\n", "bigger.yaml"))


def test_non_utf8_names_the_byte(write_mission) -> None:
    path = write_mission(b"name: caf\xe9\n", "latin1.yaml")
    with pytest.raises(MissionError) as info:
        load_mission_file(path)
    assert str(info.value) == (f"{path}: not a text file (a mission is UTF-8 YAML): byte 0xe9 at "
                               f"offset 9 is not UTF-8")


BILLION_LAUGHS = """name: bomb
criteria:
  a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
  b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
  c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
  d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
  e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
  f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
  g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
  h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]
  i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]
"""


def test_alias_bomb_is_refused_in_under_a_second(mission_dict, write_mission,
                                                 run_slung) -> None:
    import time

    start = time.perf_counter()
    err = _text_error(BILLION_LAUGHS)  # 9^9 = 3.9e8 strings once expanded
    assert time.perf_counter() - start < 1.0
    assert "alias" in str(err) and "1e5 nodes" in str(err)
    # the same bomb appended to a valid mission, through `slung sim` (which used to hang)
    text = yaml.safe_dump(mission_dict()) + BILLION_LAUGHS.replace("name: bomb\n", "")
    path = write_mission(text, "bomb.yaml")
    start = time.perf_counter()
    code, _out, err_text = run_slung("sim", path, "-o", path.with_suffix(".mcap"), timeout=30.0)
    assert code == 2 and len(err_text.splitlines()) == 1 and "alias" in err_text
    assert time.perf_counter() - start < 10.0  # a subprocess start, not the bomb


def test_a_few_aliases_are_fine(mission_dict) -> None:
    text = yaml.safe_dump(mission_dict()).replace(
        "kd:\n  - -1.5\n  - -1.5\n  - -3.0\n", "kd: &gains [-1.5, -1.5, -3.0]\n")
    text = text.replace("kp:\n  - -1.75\n  - -1.75\n  - -4.0\n", "kp: *gains\n")
    assert "*gains" in text and "&gains" in text
    m = load_mission_text(text)
    assert m.controller.kp == m.controller.kd == (-1.5, -1.5, -3.0)


@pytest.mark.parametrize(("text", "words"), [
    ("name: &a [*a]\n", "recursive alias"),
    ("name: " + "[" * 5000 + "]" * 5000 + "\n", "nested more than 32 levels"),
    ("name: x\nsim: {seed: " + "9" * 5000 + "}\n", "5000 digits"),
], ids=["recursive-alias", "deep-nesting", "5000-digit-integer"])
def test_yaml_that_would_crash_the_parser(text: str, words: str) -> None:
    err = _text_error(text)
    assert words in str(err)


# ---------------------------------------------------------------------------------------------
# E: warnings, the schema reference, and the shipped scenarios unchanged


def test_scenario_3_warns_that_the_load_starts_below_the_ground() -> None:
    m = load_mission_file(scenario_path(3))
    assert m.warnings == ("initial_state.load_position_m: z = -2 m is below the ground (z = 0); "
                          "the mission gives no environment.ground_altitude_m, so the load flies "
                          "through it",)
    for number in (1, 2):
        assert load_mission_file(scenario_path(number)).warnings == ()


def test_safety_altitude_below_both_ends_warns(mission_dict) -> None:
    data = mission_dict()  # start z 0.5, final z 2.5
    data["reference"]["safety_altitudes_m"] = [6.0, 0.4, -1.0]
    m = load_mission_text(yaml.safe_dump(data))
    dips = [w for w in m.warnings if "dips" in w]
    assert [w.split(":")[0] for w in dips] == ["reference.safety_altitudes_m[1]",
                                               "reference.safety_altitudes_m[2]"]
    assert any(w.startswith("reference.safety_altitudes_m[2]: z = -1 m is below the ground")
               for w in m.warnings)
    # warnings are not part of the mission: same digest, equal missions
    data["reference"]["safety_altitudes_m"] = [6.0, 0.4, -1.0]
    quiet = dataclasses.replace(m, warnings=())
    assert quiet == m and quiet.digest() == m.digest()
    assert "warning" not in m.to_json()


def test_schema_reference_is_markdown_with_every_key_and_check() -> None:
    from slungcli.mission import schema_reference
    from slungcli.mission.checks import OTHER_CHECKS, WARNINGS
    from slungcli.mission.schema import SCHEMA

    text = schema_reference()
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    assert len(rows) == sum(len(keys) for keys in SCHEMA.values())
    assert all(row.count(" | ") == 4 for row in rows)  # five columns, no stray '|'
    assert "| key | type | meaning, unit | default | allowed |" in text
    for _description, check in OTHER_CHECKS:
        assert callable(check)
    for description, _check in (*OTHER_CHECKS, *WARNINGS):
        assert f"- {description}\n" in text + "\n"
    assert "0.001 .. 1e4 kg" in text and "1e-6 .. 0.1 s" in text and "0 .. 2^63 - 1" in text


def test_every_other_check_is_enforced(mission_dict) -> None:
    """Each OTHER_CHECKS function refuses something: a list entry without a check behind it
    would fail here. The mission that breaks it is given per check."""
    from slungcli.mission.checks import OTHER_CHECKS

    breaks = {
        "_check_name": [("set", "name", "  ")],
        "_check_path_ends": [("set", "reference.final_m", [1.0, 2.0, 0.5])],
        "_check_vertical_path": [("set", "reference.final_m", [1.0, 2.0, 6.0])],
        "_check_fraction_count": [("set", "reference.safety_fractions", [0.3, 0.6])],
        "_check_knot_spacing": [("set", "reference.safety_fractions", [0.99995])],
        "_check_timing_keys": [("set", "reference.timing.max_accel_mps2", 1.0)],
        "_check_path_duration": [("set", "reference.final_m", [9.0e5, 8.0, 2.5]),
                                 ("set", "reference.timing.speed_mps", 1e-3)],
        "_check_log_rate": [("set", "sim.log_rate_hz", 300.0)],
        "_check_steps": [("set", "sim.duration_s", 2e5)],
        "_check_samples": [("set", "sim.dt_s", 0.01), ("set", "sim.duration_s", 2e5)],
        "_check_criteria": [("set", "criteria", {"no.such_metric": {"max": 1}})],
        # issue 10's keys (tests/test_mission_flight.py has their cases)
        "_check_controller_rate": [("set", "controller.rate_hz", 300.0)],
        "_check_visual_rate": [("set", "sim.visual_rate_hz", 30.0)],
        "_check_sensor_delay": [("set", "sensors", {"delay_s": 0.0015})],
        "_check_rotors": [("set", "vehicle.rotors", {
            "layout": "x", "arm_length_m": 0.2, "thrust_coefficient": 1e-5,
            "torque_coefficient": 1.5e-7, "min_speed_radps": 1500.0, "max_speed_radps": 1500.0,
            "time_constant_s": 0.02})],
        "_check_load_drag": [("set", "vehicle.drag", {"load_area_m2": 0.01})],
        "_check_turbulence": [("set", "environment", {"wind": {"turbulence": {}}})],
        "_check_ground": [("set", "environment", {"ground_altitude_m": 0.5})],
        # issue 18: a shaped timing whose shaper cannot be made for its mode
        "resolve_shaped_timing": [("set", "reference.timing", {
            "profile": "shaped", "speed_mps": 1.0, "max_accel_mps2": 1.0, "shaper": "ei",
            "swing_frequency_radps": 6.0, "swing_damping_ratio": 0.85})],
        # issue 19's keys (tests/test_mission_winch.py has their cases)
        "_check_winch": [("set", "vehicle.winch", {"min_length_m": 2.0, "max_length_m": 1.0})],
        "_check_delivery": [("set", "reference.delivery", {"lower_m": 1.0})],
    }
    assert set(breaks) == {check.__name__ for _d, check in OTHER_CHECKS}
    for name, edits in breaks.items():
        with pytest.raises(MissionError):
            load_mission_text(yaml.safe_dump(_apply(mission_dict(), edits)), name)


@pytest.mark.parametrize("number", [1, 2, 3])
def test_shipped_scenarios_resolve_as_before(missions_dir: Path, number: int) -> None:
    """The resolved JSON of each scenario, as the loader wrote it before issue 8's checks."""
    expected = (missions_dir / "resolved" / f"scenario{number}.json").read_text().strip()
    assert load_mission_file(scenario_path(number)).to_json() == expected


@pytest.mark.parametrize("command", ["mission", "plan", "check", "sim"])
def test_bad_criteria_exit_2_in_every_command(mission_dict, write_mission, call_slung,
                                              tmp_path: Path, command: str) -> None:
    data = mission_dict()
    data["criteria"] = {"tracking.final_m": {"min": 1.0, "max": 0.5}}
    path = write_mission(data, "criteria.yaml")
    extra = ("-o", tmp_path / "out.mcap") if command == "sim" else ()
    line = _assert_one_line(*call_slung(command, path, *extra), path,
                            "criteria.tracking.final_m")
    assert "min 1 is above max 0.5" in line
    assert not (tmp_path / "out.mcap").exists()


def test_the_docs_reference_is_slung_mission_schema() -> None:
    """docs/missions.md's key reference is `slung mission --schema`'s output as it is: the
    table, the rules and the other checks come from one place (issue 8, E; issue 17, E)."""
    from slungcli.docgen import regenerated
    from slungcli.mission import schema_reference

    page = (Path(__file__).resolve().parent.parent / "docs" / "missions.md").read_text(
        encoding="utf-8")
    assert schema_reference().strip() in page
    # and nothing else between the markers (a stale copy of an older table beside it)
    assert regenerated("missions.md", page) == page, (
        "docs/missions.md is stale: run `make docs-reference`")
