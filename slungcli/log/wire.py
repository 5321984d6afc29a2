"""Protobuf's wire format, for messages of one fixed layout encoded and decoded a whole run at
once with numpy (https://protobuf.dev/programming-guides/encoding/).

A slung log's messages of one topic differ only in their numbers: every double is written (zeros
too, on the 64-bit wire type), booleans and enums are one-byte varints, and the only
variable-length part is the timestamp's nanoseconds varint. So a topic has one byte template per
length of that varint, and a run's messages are the template with the numbers written into it
(`Template.fill`), or read out of it (`Template.take`, the reverse, which also checks every other
byte). `template_of` finds a library message's template: it encodes the message with sentinel
numbers and finds where they went.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

WIRE_VARINT, WIRE_I64, WIRE_LEN, WIRE_I32 = 0, 1, 2, 5
NS_PER_S = 1_000_000_000


def varint(value: int) -> bytes:
    """The canonical (shortest) varint of a non-negative integer."""
    out = bytearray()
    while True:
        low = value & 0x7F
        value >>= 7
        if value:
            out.append(low | 0x80)
        else:
            out.append(low)
            return bytes(out)


def tag(number: int, wire_type: int) -> bytes:
    return varint(number << 3 | wire_type)


def length_delimited(number: int, body: bytes) -> bytes:
    return tag(number, WIRE_LEN) + varint(len(body)) + body


def varint_length(values: np.ndarray) -> np.ndarray:
    """Bytes of the canonical varint of each value (non-negative, below 2^35)."""
    values = np.asarray(values, dtype=np.int64)
    return 1 + sum((values >= (1 << (7 * k))).astype(np.int64) for k in range(1, 5))


def varint_bytes(values: np.ndarray, width: int) -> np.ndarray:
    """(n, width) uint8: each value's varint, which must be exactly `width` bytes long."""
    values = np.asarray(values, dtype=np.int64)
    out = np.empty((values.shape[0], width), dtype=np.uint8)
    for k in range(width):
        more = 0x80 if k < width - 1 else 0
        out[:, k] = ((values >> (7 * k)) & 0x7F) | more
    return out


def timestamp_bytes(sec: int, nanos: int) -> bytes:
    """A canonical google.protobuf.Timestamp body (zero fields left out, as the library does)."""
    return (tag(1, WIRE_VARINT) + varint(sec) if sec else b"") + (
        tag(2, WIRE_VARINT) + varint(nanos) if nanos else b"")


def split_ns(log_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    log_ns = np.asarray(log_ns, dtype=np.int64)
    return log_ns // NS_PER_S, log_ns % NS_PER_S


@dataclass(frozen=True)
class Template:
    """One byte layout of a message: `data` with numbers at known places.

    doubles: the byte offset of each double slot (in the order of the values' columns);
    seconds / nanos: offsets of the timestamp varints (each time the message holds its time);
    nanos_width: the nanoseconds varint's length (0: not written, nanos = 0); seconds_width 5;
    small: offsets of one-byte varints (booleans, enums below 128); words: of fixed32 fields.
    """

    data: bytes
    doubles: tuple[int, ...]
    seconds: tuple[int, ...]
    nanos: tuple[int, ...]
    nanos_width: int
    seconds_width: int = 5
    small: tuple[int, ...] = ()
    words: tuple[int, ...] = ()

    @functools.lru_cache(maxsize=4)  # noqa: B019  (templates live for the process)
    def dtype(self, lead: int = 0) -> np.dtype:
        """A structured dtype over `lead` bytes and one message: fields d0.. (doubles), s0..
        (one-byte varints), w0.. (fixed32), t0.. (seconds varints), n0.. (nanos varints)."""
        names, formats, offsets = [], [], []
        for prefix, places, fmt in (("d", self.doubles, "<f8"), ("s", self.small, "u1"),
                                    ("w", self.words, "<u4"),
                                    ("t", self.seconds, ("u1", (self.seconds_width,))),
                                    ("n", self.nanos, ("u1", (max(self.nanos_width, 1),)))):
            for k, at in enumerate(places):
                names.append(f"{prefix}{k}")
                formats.append(fmt)
                offsets.append(lead + at)
        return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                         "itemsize": lead + len(self.data)})

    def fill(self, values: np.ndarray, sec: np.ndarray, nanos: np.ndarray,
             small: np.ndarray | None = None, words: np.ndarray | None = None,
             lead: int = 0) -> np.ndarray:
        """(n, lead + len(data)) uint8: `lead` bytes left to the caller, then the messages of n
        samples (values (n, len(doubles)) float64, small (n, len(small)) 0..127, words
        (n, len(words)) uint32)."""
        n = values.shape[0]
        out = np.empty((n, lead + len(self.data)), dtype=np.uint8)
        out[:, lead:] = np.frombuffer(self.data, dtype=np.uint8)
        view = out.view(self.dtype(lead)).reshape(n)
        for k in range(len(self.doubles)):
            view[f"d{k}"] = values[:, k]
        for k in range(len(self.small)):
            view[f"s{k}"] = small[:, k]
        for k in range(len(self.words)):
            view[f"w{k}"] = words[:, k]
        if self.seconds:
            sec_bytes = varint_bytes(sec, self.seconds_width)
        for k in range(len(self.seconds)):
            view[f"t{k}"] = sec_bytes
        if self.nanos_width:
            nanos_bytes = varint_bytes(nanos, self.nanos_width)
            for k in range(len(self.nanos)):
                view[f"n{k}"] = nanos_bytes
        return out

    def _double_columns(self) -> np.ndarray:
        return (np.asarray(self.doubles, dtype=np.int64)[:, None] + np.arange(8)).reshape(-1)

    def _word_columns(self) -> np.ndarray:
        return (np.asarray(self.words, dtype=np.int64)[:, None] + np.arange(4)).reshape(-1)

    def constant_columns(self) -> np.ndarray:
        """The byte columns that are the same in every message of this layout."""
        varying = np.zeros(len(self.data), dtype=bool)
        if self.doubles:
            varying[self._double_columns()] = True
        if self.small:
            varying[list(self.small)] = True
        if self.words:
            varying[self._word_columns()] = True
        for at in self.seconds:
            varying[at : at + self.seconds_width] = True
        for at in self.nanos:
            varying[at : at + self.nanos_width] = True
        return np.flatnonzero(~varying)


# Sentinel numbers: doubles whose 8 bytes, and a seconds value whose varint, appear nowhere else
# in a message (each is checked to be found exactly where expected).
_SENTINEL_SECONDS = (1 << 34) + 0x5A5A5  # a 5-byte varint, as every time after 1970 + 17 years
_NANOS_OF_WIDTH = {0: 0, 1: 0x55, 2: 0x2A55, 3: 0x15_2A55, 4: 0x0AA5_2A55, 5: 0x3AA5_2A55}


def sentinel_double(k: int) -> float:
    return struct.unpack("<d", bytes([0xA7, 0x3C, k & 0xFF, (k >> 8) & 0xFF, 0x5D, 0xC3, 0x91,
                                      0x43]))[0]


def _find_all(data: bytes, pattern: bytes) -> list[int]:
    out, at = [], data.find(pattern)
    while at >= 0:
        out.append(at)
        at = data.find(pattern, at + 1)
    return out


def template_of(build: Callable[[list[float], int, int], bytes], n_doubles: int,
                n_times: int, nanos_width: int) -> Template:
    """The template of the message `build(doubles, sec, nanos)` serialises, for timestamps whose
    nanoseconds varint is nanos_width bytes (0: nanos = 0). `n_times`: how many timestamps the
    message holds (all set to the one time)."""
    doubles = [sentinel_double(k) for k in range(n_doubles)]
    data = build(doubles, _SENTINEL_SECONDS, _NANOS_OF_WIDTH[nanos_width])
    where = []
    for value in doubles:
        found = _find_all(data, struct.pack("<d", value))
        if len(found) != 1:
            raise AssertionError(f"sentinel double found {len(found)} times")
        where.append(found[0])
    seconds = _find_all(data, varint(_SENTINEL_SECONDS))
    nanos = _find_all(data, varint(_NANOS_OF_WIDTH[nanos_width])) if nanos_width else []
    if len(seconds) != n_times or len(nanos) != (n_times if nanos_width else 0):
        raise AssertionError("timestamp sentinels not found where expected")
    return Template(data, tuple(where), tuple(seconds), tuple(nanos), nanos_width)


def fill_rows(template: Callable[[int], Template], values: np.ndarray, log_ns: np.ndarray,
              small: np.ndarray | None = None, words: np.ndarray | None = None, lead: int = 0
              ) -> tuple[np.ndarray, np.ndarray]:
    """The messages of n samples as (n, lead + width) uint8 rows (`lead` bytes left to the
    caller) and the messages' lengths (rows are padded to the longest template): each row from
    `template(w)`, w its timestamp's nanos width."""
    sec, nanos = split_ns(log_ns)
    widths = np.where(nanos == 0, 0, varint_length(nanos))
    kinds = [int(w) for w in np.unique(widths)]
    longest = max((len(template(w).data) for w in kinds), default=0)
    if len(kinds) == 1:
        t = template(kinds[0])
        rows = t.fill(values, sec, nanos, small, words, lead)
        return rows, np.full(values.shape[0], len(t.data), dtype=np.int64)
    rows = np.zeros((values.shape[0], lead + longest), dtype=np.uint8)
    lengths = np.zeros(values.shape[0], dtype=np.int64)
    for w in kinds:
        pick = np.flatnonzero(widths == w)
        t = template(w)
        rows[pick, : lead + len(t.data)] = t.fill(
            values[pick], sec[pick], nanos[pick], None if small is None else small[pick],
            None if words is None else words[pick], lead)
        lengths[pick] = len(t.data)
    return rows, lengths


def nanos_widths(log_ns: np.ndarray) -> np.ndarray:
    _, nanos = split_ns(log_ns)
    return np.where(nanos == 0, 0, varint_length(nanos))


def fields(data: bytes) -> dict[int, list]:
    """A message's fields by number, each a list of its values in order: ints for varints,
    bytes for length-delimited fields, 8- and 4-byte values as little-endian ints. ValueError
    for bytes that are not a protobuf message."""
    out: dict[int, list] = {}
    at, end = 0, len(data)

    def read_varint() -> int:
        nonlocal at
        value = shift = 0
        while True:
            if at >= end or shift > 63:
                raise ValueError("a varint runs past the end")
            byte = data[at]
            at += 1
            value |= (byte & 0x7F) << shift
            shift += 7
            if not byte & 0x80:
                return value

    while at < end:
        key = read_varint()
        number, kind = key >> 3, key & 7
        if kind == WIRE_VARINT:
            value: Any = read_varint()
        elif kind in (WIRE_I64, WIRE_I32):
            size = 8 if kind == WIRE_I64 else 4
            if at + size > end:
                raise ValueError("a fixed-size field runs past the end")
            value = int.from_bytes(data[at : at + size], "little")
            at += size
        elif kind == WIRE_LEN:
            size = read_varint()
            if at + size > end:
                raise ValueError("a length-delimited field runs past the end")
            value = bytes(data[at : at + size])
            at += size
        else:
            raise ValueError(f"wire type {kind} is not one slung writes")
        if number == 0:
            raise ValueError("field number 0")
        out.setdefault(number, []).append(value)
    return out
