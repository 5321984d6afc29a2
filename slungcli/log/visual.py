"""The viewer's messages, in Foxglove's protobuf schemas: `/tf` and `/scene` for the samples at
the display rate (byte templates filled with numpy, `wire.py`), `/scene/static` and `/events`
(made with the protobuf classes of foxglove-schemas-protobuf, a few hundred per run).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from slungcli.log import scene, wire
from slungcli.log.record import Event
from slungcli.log.schemas import LOG_LEVELS, foxglove_class

WORLD, QUAD, LOAD = "world", "quad", "load"


def _set_time(stamp: Any, sec: int, nanos: int) -> None:
    stamp.seconds, stamp.nanos = sec, nanos


def _xyz(target: Any, values: Any) -> None:
    target.x, target.y, target.z = (float(v) for v in values)


def _identity(orientation: Any) -> None:
    orientation.x = orientation.y = orientation.z = 0.0
    orientation.w = 1.0


def _rgba(color: Any, rgba: Any) -> None:
    color.r, color.g, color.b, color.a = (float(v) for v in rgba)


# ------------------------------------------------------------------------------- /tf

def _tf_message(d: list[float], sec: int, nanos: int) -> bytes:
    """world -> quad (d[0:3] position, d[3:7] orientation x, y, z, w), world -> load (d[7:10])."""
    message = foxglove_class("foxglove.FrameTransforms")()
    for child, position, rotation in ((QUAD, d[0:3], d[3:7]), (LOAD, d[7:10], None)):
        t = message.transforms.add(parent_frame_id=WORLD, child_frame_id=child)
        _set_time(t.timestamp, sec, nanos)
        _xyz(t.translation, position)
        if rotation is None:
            _identity(t.rotation)
        else:
            t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = rotation
    return message.SerializeToString()


@functools.cache
def tf_template(nanos_width: int) -> wire.Template:
    return wire.template_of(_tf_message, 10, 2, nanos_width)


def tf_numbers(record: Any, rows: Any) -> np.ndarray:
    q = record.quad_orientation[rows]
    return np.concatenate([record.quad_position_m[rows], q[:, 1:4], q[:, 0:1],
                           record.load_position_m[rows]], axis=1)


# ---------------------------------------------------------------------------- /scene

def _scene_message(hybrid: bool, wind: bool, d: list[float], sec: int, nanos: int) -> bytes:
    """The cable (a line in `world`: 2 points, or the hybrid cable's CABLE_POINTS and colour)
    and, with wind, the wind arrow at the quadrotor (in the same entity: an entity of its own
    would cost ~300 bytes a message)."""
    message = foxglove_class("foxglove.SceneUpdate")()
    entity = message.entities.add(frame_id=WORLD, id="cable", frame_locked=False)
    _set_time(entity.timestamp, sec, nanos)
    entity.lifetime.SetInParent()
    line = entity.lines.add(thickness=scene.CABLE_THICKNESS_M, scale_invariant=False)
    _identity(line.pose.orientation)
    n_points = scene.CABLE_POINTS if hybrid else 2
    for k in range(n_points):
        _xyz(line.points.add(), d[3 * k : 3 * k + 3])
    at = 3 * n_points
    if hybrid:
        _rgba(line.color, d[at : at + 4])
        at += 4
    else:
        _rgba(line.color, scene.TAUT_COLOR)
    if wind:
        arrow = entity.arrows.add(shaft_diameter=scene.WIND_SHAFT_DIAMETER_M,
                                  head_diameter=scene.WIND_HEAD_DIAMETER_M)
        _xyz(arrow.pose.position, d[at : at + 3])
        o = arrow.pose.orientation
        o.x, o.y, o.z, o.w = d[at + 3 : at + 7]
        arrow.shaft_length, arrow.head_length = d[at + 7], d[at + 8]
        _rgba(arrow.color, scene.WIND_COLOR)
    return message.SerializeToString()


def _scene_doubles(hybrid: bool, wind: bool) -> int:
    return 3 * (scene.CABLE_POINTS if hybrid else 2) + (4 if hybrid else 0) + (9 if wind else 0)


@functools.cache
def scene_template(hybrid: bool, wind: bool, nanos_width: int) -> wire.Template:
    return wire.template_of(functools.partial(_scene_message, hybrid, wind),
                            _scene_doubles(hybrid, wind), 1, nanos_width)


def scene_numbers(record: Any, rows: Any, hybrid: bool, wind: bool) -> np.ndarray:
    quad_p, load_p = record.quad_position_m[rows], record.load_position_m[rows]
    parts = []
    if hybrid:
        taut = record.cable_taut[rows]
        winch = np.asarray(getattr(record, "winch_length_m", np.zeros(0)))
        length = winch[rows] if winch.shape[0] else record.cable_length_m  # paid out, or fixed
        points = scene.cable_polyline(quad_p, load_p, taut, length)
        parts.append(points.reshape(points.shape[0], -1))
        parts.append(np.where((taut != 0.0)[:, None], np.array(scene.TAUT_COLOR),
                              np.array(scene.SLACK_COLOR)))
    else:
        parts += [quad_p, load_p]
    if wind:
        shaft, head, q = scene.wind_arrow(record.wind_at_quad_mps[rows])
        parts += [quad_p, q, shaft[:, None], head[:, None]]
    return np.concatenate(parts, axis=1)


# --------------------------------------------------------------------- /scene/static

def static_scene(reference_path_m: Any, waypoints_m: Any) -> Any:
    """The /scene/static message (timestamps left to set): what does not move in its frame,
    each entity frame-locked with lifetime 0: the quadrotor and rotors (`quad`), the load sphere
    (`load`), the reference path and its points (`world`)."""
    message = foxglove_class("foxglove.SceneUpdate")()

    def entity(frame: str, name: str) -> Any:
        e = message.entities.add(frame_id=frame, id=name, frame_locked=True)
        e.lifetime.SetInParent()
        return e

    quad = entity(QUAD, "quadrotor")
    body = quad.cubes.add()
    _identity(body.pose.orientation)
    _xyz(body.size, scene.BODY_SIZE_M)
    _rgba(body.color, (0.15, 0.15, 0.15, 1.0))
    r = scene.ARM_SPAN_M / 2 / np.sqrt(2.0)  # rotor centre offset along x and y ("x" frame)
    rotor_z = scene.BODY_SIZE_M[2] / 2 + scene.ROTOR_THICKNESS_M / 2
    for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
        rotor = quad.cylinders.add(bottom_scale=1.0, top_scale=1.0)
        _xyz(rotor.pose.position, (sx * r, sy * r, rotor_z))
        _identity(rotor.pose.orientation)
        _xyz(rotor.size, (scene.ROTOR_DIAMETER_M, scene.ROTOR_DIAMETER_M,
                          scene.ROTOR_THICKNESS_M))
        _rgba(rotor.color, (0.85, 0.2, 0.2, 0.8) if sx > 0 else (0.2, 0.4, 0.9, 0.8))
    load = entity(LOAD, "load").spheres.add()
    _identity(load.pose.orientation)
    _xyz(load.size, (2 * scene.LOAD_RADIUS_M,) * 3)
    _rgba(load.color, (0.95, 0.6, 0.1, 1.0))
    course = entity(WORLD, "reference")
    path = scene._scene_path(np.asarray(reference_path_m, dtype=np.float64).reshape(-1, 3))
    if path.shape[0] >= 2:
        line = course.lines.add(thickness=scene.PATH_THICKNESS_M)
        _identity(line.pose.orientation)
        for p in path:
            _xyz(line.points.add(), p)
        _rgba(line.color, (0.2, 0.8, 0.3, 0.8))
    for p in np.asarray(waypoints_m, dtype=np.float64).reshape(-1, 3):
        point = course.spheres.add()
        _xyz(point.pose.position, np.round(p, 3))
        _identity(point.pose.orientation)
        _xyz(point.size, (2 * scene.POINT_RADIUS_M,) * 3)
        _rgba(point.color, (0.6, 0.2, 0.8, 0.9))
    return message


def static_scene_bytes(message: Any, log_ns: int) -> bytes:
    sec, nanos = divmod(log_ns, wire.NS_PER_S)
    for e in message.entities:
        _set_time(e.timestamp, sec, nanos)
    return message.SerializeToString()


# ---------------------------------------------------------------------------- /events

def event_bytes(event: Event, log_ns: int) -> bytes:
    message = foxglove_class("foxglove.Log")(level=LOG_LEVELS[event.level],
                                             message=event.message, name=event.name)
    _set_time(message.timestamp, *divmod(log_ns, wire.NS_PER_S))
    return message.SerializeToString()
