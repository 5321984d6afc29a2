"""`/sample`'s byte layout, from the field table: one `slung.Sample` message per sample.

`slung.Sample` has one nested message per part of the table (field numbers: `PARTS` order from
1, the timestamp 15), each part's fields numbered in table order from 1 (`slung.Reference`:
position, velocity, acceleration, then `phase`, an enum, and `waypoint`, a fixed32: the waypoint
number in phase WAYPOINT, else 0). Vectors are `slung.Vector3 {x = 1, y = 2, z = 3}`, quaternions
`slung.Quaternion {w = 1, x = 2, y = 3, z = 4}` (scalar first, as the record), the four rotors a
packed `repeated double`. Every field is written in every message, zeros included, and the
timestamp goes last (its field number is the highest): so all samples share one byte layout but
for the timestamp's nanoseconds varint, and a run is encoded (`SampleLayout.encode`) and decoded
(`SampleLayout.decode`) with numpy at once. `schema.py` makes the same messages' protobuf
descriptors, and tests/test_log_format.py checks that the protobuf library reads these bytes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from slungcli.log import wire
from slungcli.log.fields import FIELDS, PARTS, Field, fields_of

TIMESTAMP_NUMBER = 15
PART_NUMBER = {part: k + 1 for k, part in enumerate(PARTS)}
# each field's number inside its part: table order, whatever the features
FIELD_NUMBER: dict[str, int] = {}
for _part in PARTS:
    for _k, _field in enumerate(f for f in FIELDS if f.part == _part):
        FIELD_NUMBER[_field.name] = _k + 1
PHASE_NUMBER = len([f for f in FIELDS if f.part == "reference"]) + 1  # Reference.phase
WAYPOINT_NUMBER = PHASE_NUMBER + 1  # Reference.waypoint
# slung.Reference.Phase: the enum's values (0: unspecified, never written by slung)
PHASES = ("tracking", "hover", "waypoint", "settling", "lowering", "resting", "released",
          "climbing")


def phase_code(name: str) -> tuple[int, int]:
    """(enum value, waypoint number) of a phase name ("waypoint 3" -> (WAYPOINT, 3))."""
    if name.startswith("waypoint "):
        number = name[len("waypoint "):]
        if number.isdigit() and 0 < int(number) < 2**32:
            return PHASES.index("waypoint") + 1, int(number)
    if name in PHASES and name != "waypoint":
        return PHASES.index(name) + 1, 0
    raise ValueError(f"phase {name!r} has no code in the log (known: {', '.join(PHASES)}, "
                     "'waypoint N')")


def phase_name(enum: int, waypoint: int) -> str:
    if not 1 <= enum <= len(PHASES):
        raise ValueError(f"phase enum {enum} is unknown")
    name = PHASES[enum - 1]
    return f"waypoint {waypoint}" if name == "waypoint" else name


def _double(number: int) -> bytes:
    return wire.tag(number, wire.WIRE_I64)


@dataclass(frozen=True)
class SampleLayout:
    """The /sample layout of a run with these real-flight features."""

    features: tuple[str, ...]
    body: bytes  # every part, numbers zero
    doubles: tuple[int, ...]  # offsets of the double slots, in `numeric` column order
    small: tuple[int, ...]  # offsets of the one-byte varints: each bool, then the phase enum
    words: tuple[int, ...]  # offset of the waypoint's fixed32
    numeric: tuple[Field, ...]  # the non-bool fields, in byte order
    bools: tuple[Field, ...]

    @functools.cache  # noqa: B019  (a layout is one of a few, kept for the process)
    def template(self, nanos_width: int) -> wire.Template:
        """The whole message for timestamps whose nanoseconds varint is nanos_width bytes."""
        body_len = len(self.body)
        nanos = wire._NANOS_OF_WIDTH[nanos_width]
        ts = wire.timestamp_bytes(wire._SENTINEL_SECONDS, nanos)
        tail = wire.length_delimited(TIMESTAMP_NUMBER, ts)
        seconds_at = body_len + len(tail) - len(ts) + 1
        nanos_at = (seconds_at + 5 + 1,) if nanos_width else ()
        return wire.Template(self.body + tail, self.doubles, (seconds_at,), nanos_at,
                             nanos_width, small=self.small, words=self.words)

    @property
    def n_doubles(self) -> int:
        return len(self.doubles)

    def encode(self, values: np.ndarray, small: np.ndarray, words: np.ndarray,
               log_ns: np.ndarray, lead: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The messages of n samples as rows (n, lead + longest) uint8 after `lead` bytes left
        to the caller, and their lengths: the body (the same layout for every sample) filled
        at once, then each sample's timestamp (`template(w)` for its nanos varint width w)."""
        n, body = values.shape[0], len(self.body)
        body_template = wire.Template(self.body, self.doubles, (), (), 0, small=self.small,
                                      words=self.words)
        widths = wire.nanos_widths(log_ns)
        kinds = [int(w) for w in np.unique(widths)]
        longest = max((len(self.template(w).data) for w in kinds), default=body)
        rows = np.empty((n, lead + longest), dtype=np.uint8)
        rows[:, lead : lead + body] = body_template.fill(values, log_ns, log_ns, small, words)
        sec, nanos = wire.split_ns(log_ns)
        lengths = np.empty(n, dtype=np.int64)
        for w in kinds:
            t = self.template(w)
            pick = np.flatnonzero(widths == w) if len(kinds) > 1 else slice(None)
            tail = np.frombuffer(t.data[body:], dtype=np.uint8)
            block = np.empty((rows[pick].shape[0], tail.shape[0]), dtype=np.uint8)
            block[:] = tail
            block[:, t.seconds[0] - body : t.seconds[0] - body + 5] = wire.varint_bytes(
                sec[pick], 5)
            if w:
                block[:, t.nanos[0] - body : t.nanos[0] - body + w] = wire.varint_bytes(
                    nanos[pick], w)
            rows[pick, lead + body : lead + len(t.data)] = block
            lengths[pick] = len(t.data)
        return rows, lengths


@functools.cache
def layout_of(features: tuple[str, ...]) -> SampleLayout:
    """The layout of /sample for a run with these features (FEATURES order)."""
    present = fields_of(features)
    body = bytearray()
    doubles: list[int] = []
    small: list[int] = []
    words: list[int] = []
    numeric: list[Field] = []
    bools: list[Field] = []
    phase_small: list[int] = []
    for part in PARTS:
        part_fields = [f for f in present if f.part == part]
        if not part_fields:
            continue
        content = bytearray()
        slots: list[tuple[str, int]] = []  # (kind, offset in content)

        def put(kind: str, data: bytes, content=content, slots=slots) -> None:
            slots.append((kind, len(content) + len(data) - (8 if kind == "d" else
                                                            1 if kind in "bp" else 4)))
            content.extend(data)

        for f in part_fields:
            number = FIELD_NUMBER[f.name]
            if f.kind == "scalar":
                put("d", _double(number) + bytes(8))
            elif f.kind == "bool":
                put("b", wire.tag(number, wire.WIRE_VARINT) + b"\x00")
            elif f.kind == "rotors":
                inner = bytes(32)
                content.extend(wire.tag(number, wire.WIRE_LEN) + wire.varint(len(inner)))
                for k in range(4):
                    slots.append(("d", len(content) + 8 * k))
                content.extend(inner)
            else:  # vector (x, y, z) or quaternion (w, x, y, z): fields 1.. of a submessage
                n = 3 if f.kind == "vector" else 4
                inner = b"".join(_double(k + 1) + bytes(8) for k in range(n))
                content.extend(wire.tag(number, wire.WIRE_LEN) + wire.varint(len(inner)))
                for k in range(n):
                    slots.append(("d", len(content) + 9 * k + 1))
                content.extend(inner)
            (bools if f.kind == "bool" else numeric).append(f)
            if part == "reference" and f.name == "reference.acceleration":
                put("p", wire.tag(PHASE_NUMBER, wire.WIRE_VARINT) + b"\x00")
                put("w", wire.tag(WAYPOINT_NUMBER, wire.WIRE_I32) + bytes(4))
        head = wire.tag(PART_NUMBER[part], wire.WIRE_LEN) + wire.varint(len(content))
        base = len(body) + len(head)
        for kind, at in slots:
            {"d": doubles, "b": small, "p": phase_small, "w": words}[kind].append(base + at)
        body.extend(head + content)
    return SampleLayout(tuple(features), bytes(body), tuple(doubles),
                        tuple(small + phase_small), tuple(words), tuple(numeric), tuple(bools))


def numbers_of(layout: SampleLayout, record, rows: slice | None = None) -> np.ndarray:
    """(n, n_doubles) float64: the record's numbers in the layout's column order."""
    from slungcli.log.record import _SAMPLED

    parts = []
    n = np.asarray(record.time_s).shape[0]
    for f in layout.numeric:
        value = np.asarray(getattr(record, f.attr), dtype=np.float64)
        if f.extreme and not f.feature and value.shape[0] == 0 and n:
            value = _SAMPLED[f.attr](record)  # a record without them: the sampled values
        if rows is not None:
            value = value[rows]
        parts.append(value.reshape(value.shape[0], f.width or 1))
    return np.concatenate(parts, axis=1) if parts else np.zeros((0, 0))


def split_numbers(layout: SampleLayout, values: np.ndarray) -> dict[str, np.ndarray]:
    """The record arrays (by attribute) of the layout's numbers (the reverse of numbers_of)."""
    out, at = {}, 0
    for f in layout.numeric:
        width = f.width or 1
        block = values[:, at : at + width]
        # (n,) columns of the reader's field-major numbers are contiguous as they are
        out[f.attr] = np.ascontiguousarray(block) if f.width else block[:, 0]
        at += width
    return out
