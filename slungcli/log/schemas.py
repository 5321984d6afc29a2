"""The log format: topics, the fixed epoch, the format version, `LogError`, and the protobuf
schemas (FileDescriptorSets, built with the protobuf package when a log is written).

A slung log (format 3) is MCAP with zstd chunks and message indexes; every message protobuf:

- `/sample` `slung.Sample`: one per sample at the log rate, every field of the field table
  (`fields.py`) the run has, exact float64 (layout: `sample.py`).
- `/tf` `foxglove.FrameTransforms` (world -> quad, world -> load) and `/scene`
  `foxglove.SceneUpdate` (the cable, and the wind arrow): at the display rate
  `sim.visual_rate_hz`, on the samples whose index is a multiple of the log rate / it.
- `/scene/static` `foxglove.SceneUpdate`: the quadrotor, rotors, load sphere and reference path,
  frame-locked with lifetime 0, at the first sample and every second (players backfill the last
  message of a topic after a seek).
- `/events` `foxglove.Log`: one message per `Event`, at its time.

At a sample's time its messages come in the order /sample, /tf, /scene, then /scene/static and
events of that time; log_time = publish_time = EPOCH_NS + round(t * 1e9) = the in-message
timestamp; sequence 0, 1, ... per topic. Metadata `slung.run` (the run) and `slung.scene`
(`log_format`, `features`, `phase_names`, `cable_length_m`, `reference_path_m`, `waypoints_m`,
as exact JSON); attachments `mission.yaml` and `mission.json`.
"""

from __future__ import annotations

import functools

from slungcli.log.fields import FIELDS, PARTS, fields_of
from slungcli.log.record import EVENT_LEVELS

EPOCH_S = 1_767_225_600  # 2026-01-01T00:00:00Z: simulated t = 0 (never 0, which tools mishandle)
EPOCH_NS = EPOCH_S * 1_000_000_000
LOG_FORMAT = "3"  # bump when the layout above changes incompatibly
LIBRARY = "slung log " + LOG_FORMAT  # no version or host: the bytes must not depend on them

SAMPLE_TOPIC = "/sample"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
STATIC_SCENE_TOPIC = "/scene/static"
EVENTS_TOPIC = "/events"
TOPICS = (SAMPLE_TOPIC, TF_TOPIC, SCENE_TOPIC, STATIC_SCENE_TOPIC, EVENTS_TOPIC)  # id = pos + 1
SCHEMA_NAMES = ("slung.Sample", "foxglove.FrameTransforms", "foxglove.SceneUpdate",
                "foxglove.Log")  # schema id = position + 1
CHANNEL_SCHEMAS = {SAMPLE_TOPIC: "slung.Sample", TF_TOPIC: "foxglove.FrameTransforms",
                   SCENE_TOPIC: "foxglove.SceneUpdate",
                   STATIC_SCENE_TOPIC: "foxglove.SceneUpdate", EVENTS_TOPIC: "foxglove.Log"}
STATIC_SCENE_PERIOD_NS = 1_000_000_000  # /scene/static again every second
LOG_LEVELS = {name: k + 1 for k, name in enumerate(EVENT_LEVELS)}  # debug 1 ... fatal 5


class LogError(ValueError):
    """A run log that cannot be read: not MCAP, damaged, not slung's, or lacking a topic."""


# --------------------------------------------------------------------------- descriptors

_PROTO_TYPE = {"scalar": "TYPE_DOUBLE", "bool": "TYPE_BOOL", "rotors": "TYPE_DOUBLE"}


def _part_message_name(part: str) -> str:
    return part.capitalize()


def sample_file_descriptor(features: tuple[str, ...]):
    """The FileDescriptorProto of `slung/sample.proto` for a run with these features: only the
    fields (and parts) the run logs, each with its table number (sample.py)."""
    from google.protobuf import descriptor_pb2

    from slungcli.log.sample import (
        FIELD_NUMBER,
        PART_NUMBER,
        PHASE_NUMBER,
        PHASES,
        TIMESTAMP_NUMBER,
        WAYPOINT_NUMBER,
    )

    fd = descriptor_pb2.FileDescriptorProto(
        name="slung/sample.proto", package="slung", syntax="proto3",
        dependency=["google/protobuf/timestamp.proto"])
    T = descriptor_pb2.FieldDescriptorProto

    def add(message, name: str, number: int, kind: str, type_name: str = "",
            repeated: bool = False) -> None:
        field = message.field.add(name=name, number=number, type=getattr(T, kind),
                                  label=T.LABEL_REPEATED if repeated else T.LABEL_OPTIONAL)
        if type_name:
            field.type_name = type_name

    vector = fd.message_type.add(name="Vector3")
    for k, axis in enumerate("xyz"):
        add(vector, axis, k + 1, "TYPE_DOUBLE")
    quaternion = fd.message_type.add(name="Quaternion")
    for k, axis in enumerate("wxyz"):
        add(quaternion, axis, k + 1, "TYPE_DOUBLE")
    present = fields_of(features)
    sample = descriptor_pb2.DescriptorProto(name="Sample")
    for part in PARTS:
        part_fields = [f for f in present if f.part == part]
        if not part_fields:
            continue
        message = fd.message_type.add(name=_part_message_name(part))
        for f in part_fields:
            number = FIELD_NUMBER[f.name]
            if f.kind in _PROTO_TYPE:
                add(message, f.leaf, number, _PROTO_TYPE[f.kind], repeated=f.kind == "rotors")
            else:
                add(message, f.leaf, number, "TYPE_MESSAGE",
                    ".slung.Vector3" if f.kind == "vector" else ".slung.Quaternion")
        if part == "reference":
            enum = message.enum_type.add(name="Phase")
            enum.value.add(name="PHASE_UNSPECIFIED", number=0)
            for k, name in enumerate(PHASES):
                enum.value.add(name=name.upper(), number=k + 1)
            add(message, "phase", PHASE_NUMBER, "TYPE_ENUM", ".slung.Reference.Phase")
            add(message, "waypoint", WAYPOINT_NUMBER, "TYPE_FIXED32")
        add(sample, part, PART_NUMBER[part], "TYPE_MESSAGE", f".slung.{_part_message_name(part)}")
    add(sample, "timestamp", TIMESTAMP_NUMBER, "TYPE_MESSAGE", ".google.protobuf.Timestamp")
    fd.message_type.append(sample)
    return fd


def _file_descriptor_set(files) -> bytes:
    from google.protobuf import descriptor_pb2

    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.extend(files)
    return fds.SerializeToString(deterministic=True)


def _with_imports(file_descriptor) -> list:
    """A library file's FileDescriptorProto after those of everything it imports."""
    from google.protobuf import descriptor_pb2

    out, seen = [], set()

    def visit(fd) -> None:
        for dep in fd.dependencies:
            if dep.name not in seen:
                seen.add(dep.name)
                visit(dep)
        proto = descriptor_pb2.FileDescriptorProto()
        fd.CopyToProto(proto)
        out.append(proto)

    visit(file_descriptor)
    return out


@functools.cache
def schema_data(name: str, features: tuple[str, ...] = ()) -> bytes:
    """The registered schema of `name` (SCHEMA_NAMES): a binary FileDescriptorSet with every
    import, deterministic bytes."""
    if name == "slung.Sample":
        from google.protobuf import timestamp_pb2

        return _file_descriptor_set([*_with_imports(timestamp_pb2.DESCRIPTOR),
                                     sample_file_descriptor(features)])
    return _file_descriptor_set(_with_imports(foxglove_class(name).DESCRIPTOR.file))


def foxglove_class(name: str):
    """The protobuf class of one of Foxglove's schemas (package foxglove-schemas-protobuf)."""
    short = name.split(".", 1)[1]
    module = __import__(f"foxglove_schemas_protobuf.{short}_pb2", fromlist=[short])
    return getattr(module, short)


assert all(f.part in PARTS for f in FIELDS)
