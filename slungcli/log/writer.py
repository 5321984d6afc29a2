"""The log writer: `LogWriter` takes a run in pieces as it is simulated (memory independent of the
flight time), `encode_run` a whole `RunRecord`; the same record gives the same bytes.

The container is written here, not with `mcap.Writer`: measured on scenario 3 (36,000 messages),
its `add_message` loop takes about 0.9 s against 0.35 s for the whole `slung sim` command, while
the messages of a chunk are made here as one numpy array (`wire.py`, `sample.py`), their records
and message index with them. Chunks hold a fixed number of samples (about CHUNK_BYTES) and are
each compressed on their own (zstd, on two threads), so the bytes depend on the run only, not on
how it was handed over. Layout of the file: schemas.py.
"""

from __future__ import annotations

import io
import json
import struct
import zlib
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, BinaryIO

import numpy as np
import zstandard

from slungcli.log import visual, wire
from slungcli.log.fields import BOOL_FIELDS, EXTREME_FIELDS, FEATURE_FIELDS, FEATURES
from slungcli.log.record import Event, RunRecord, features_of
from slungcli.log.sample import layout_of, numbers_of, phase_code
from slungcli.log.schemas import (
    CHANNEL_SCHEMAS,
    EPOCH_NS,
    EPOCH_S,
    EVENTS_TOPIC,
    LIBRARY,
    LOG_FORMAT,
    LOG_LEVELS,
    SAMPLE_TOPIC,
    SCENE_TOPIC,
    SCHEMA_NAMES,
    STATIC_SCENE_PERIOD_NS,
    STATIC_SCENE_TOPIC,
    TF_TOPIC,
    TOPICS,
    schema_data,
)

MAGIC = b"\x89MCAP0\r\n"
CHUNK_BYTES = 1 << 20  # uncompressed chunk size target (cut at sample boundaries)
ZSTD_LEVEL = 1  # measured on these logs: faster than 3 and hardly larger
_ID = {topic: k + 1 for k, topic in enumerate(TOPICS)}  # channel ids
# at equal times: the sample's messages, then the static scene, then events
_KIND_ORDER = {_ID[STATIC_SCENE_TOPIC]: 0, _ID[EVENTS_TOPIC]: 1}
_HEADER = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                    ("log_time", "<u8"), ("publish_time", "<u8")])  # a Message record's head


def _str(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def _map(items: dict[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(items[k]) for k in sorted(items))
    return struct.pack("<I", len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _message(channel: int, sequence: int, log_ns: int, data: bytes) -> bytes:
    return _record(0x05, struct.pack("<HIQQ", channel, sequence, log_ns, log_ns) + data)


def _event_ns(event: Event) -> int:
    return round(event.time_s * 1e9) + EPOCH_NS


# ----------------------------------------------------------------------------- validation

def check_record(record: RunRecord) -> None:
    """Raise ValueError for a record the log cannot represent (shapes, NaN / Infinity, time)."""
    n = record.n_samples
    on = features_of(record)
    from slungcli.log.fields import FIELDS

    for f in FIELDS:
        value = np.asarray(getattr(record, f.attr))
        carried = (f.feature in on) if f.feature else not (f.extreme and value.shape == (0,)
                                                           and n)
        rows = n if carried else 0
        shape = (rows, f.width) if f.width else (rows,)
        if value.shape != shape:
            raise ValueError(f"RunRecord.{f.attr} has shape {value.shape}, expected {shape}")
        if not np.all(np.isfinite(value)):
            bad = int(np.argwhere(~np.isfinite(value.reshape(value.shape[0], -1)))[0, 0])
            raise ValueError(f"RunRecord.{f.attr} is not finite at sample {bad} "
                             f"(t = {record.time_s[bad]} s): a log cannot hold NaN or Infinity")
    carried = [np.asarray(getattr(record, name)).shape != (0,) for name in EXTREME_FIELDS]
    if n and any(carried) and not all(carried):
        raise ValueError("RunRecord: the per-step extremes are all carried or none")
    if np.asarray(record.time_s).shape != (n,) or np.asarray(record.phase_index).shape != (n,):
        raise ValueError("RunRecord.time_s and phase_index must have one row per sample")
    for name in ("reference_path_m", "waypoints_m"):
        value = np.asarray(getattr(record, name), dtype=np.float64)
        if value.size and (value.ndim != 2 or value.shape[1] != 3):
            raise ValueError(f"RunRecord.{name} has shape {value.shape}, expected (k, 3)")
        if not np.all(np.isfinite(value)):
            raise ValueError(f"RunRecord.{name} is not finite")
    if not np.isfinite(record.cable_length_m):
        raise ValueError("RunRecord.cable_length_m is not finite")
    for key, value in record.metadata.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise ValueError(f"metadata {key!r}: keys and values must be strings")


def _check_bool(name: str, value: np.ndarray, time_s: np.ndarray) -> None:
    bad = np.flatnonzero((value != 0.0) & (value != 1.0))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"RunRecord.{name} is {float(value[k])!r} at sample {k} "
                         f"(t = {time_s[k]} s): it must be 1.0 (true) or 0.0 (false)")


def _check_events(events: Iterable[Event]) -> None:
    for event in events:
        if event.level not in LOG_LEVELS:
            raise ValueError(f"event level {event.level!r} is not one of {list(LOG_LEVELS)}")
        if not np.isfinite(event.time_s) or event.time_s < -EPOCH_S:
            raise ValueError(f"event {event.message!r} has time {event.time_s}")


def visual_stride_of(metadata: dict[str, str]) -> int:
    """Samples per /tf and /scene message: log rate / display rate, from `slung.run` metadata
    (1, every sample, when the record does not say)."""
    try:
        ratio = float(metadata["log_rate_hz"]) / float(metadata["visual_rate_hz"])
    except (KeyError, ValueError, ZeroDivisionError):
        return 1
    return max(1, round(ratio)) if np.isfinite(ratio) else 1


# -------------------------------------------------------------------------------- chunks

class _Chunk:
    """The records of samples [first, first + n) and of the static scenes and events among them:
    the uncompressed chunk's bytes and each channel's (log times, offsets) index."""

    def __init__(self, writer: LogWriter, piece: Any, first: int, log_ns: np.ndarray,
                 extra: list[tuple[int, int, int, bytes]]) -> None:
        n = log_ns.shape[0]
        layout = writer.layout
        small = np.zeros((n, len(layout.small)), dtype=np.uint8)
        for k, f in enumerate(layout.bools):
            small[:, k] = np.asarray(getattr(piece, f.attr)) != 0.0
        codes = writer.phase_codes[np.asarray(piece.phase_index, dtype=np.int64)]
        small[:, -1] = codes[:, 0]
        index = np.arange(first, first + n)
        stride = writer.visual_stride
        if first % stride:
            raise AssertionError("a chunk starts on a displayed sample")
        shown = np.flatnonzero(index % stride == 0)
        hybrid, wind = writer.hybrid, writer.wind
        channels = [
            (_ID[SAMPLE_TOPIC], index, slice(None), layout.encode(
                numbers_of(layout, piece), small, codes[:, 1:2], log_ns, lead=31)),
            (_ID[TF_TOPIC], index[shown] // stride, shown, wire.fill_rows(
                visual.tf_template, visual.tf_numbers(piece, shown), log_ns[shown], lead=31)),
            (_ID[SCENE_TOPIC], index[shown] // stride, shown, wire.fill_rows(
                lambda w: visual.scene_template(hybrid, wind, w),
                visual.scene_numbers(piece, shown, hybrid, wind), log_ns[shown], lead=31))]
        for channel, sequence, rows_at, (rows, lens) in channels:
            head = rows[:, :31].view(_HEADER).reshape(rows.shape[0])
            head["op"], head["length"], head["channel"] = 5, 22 + lens, channel
            head["sequence"] = sequence
            head["log_time"] = head["publish_time"] = log_ns[rows_at]
        # The records in file order, as rows of `stride` samples: the first sample's /sample,
        # /tf and /scene records, then the other samples' /sample records (slots), each slot
        # as wide as its longest record; the padding is cut out by the mask.
        groups = -(-n // stride)
        slots = [(0, 0), (1, 0), (2, 0), *((0, j) for j in range(1, stride))]  # (channel, j)
        widths = [channels[c][3][0].shape[1] for c, _ in slots]
        starts_at = np.concatenate([[0], np.cumsum(widths)])
        block = np.empty((groups, int(starts_at[-1])), dtype=np.uint8)
        mask = np.zeros(block.shape, dtype=bool)
        lengths = np.zeros((groups, len(slots)), dtype=np.int64)
        for k, (c, j) in enumerate(slots):
            rows, lens = channels[c][3]
            rows, lens = (rows[j::stride], lens[j::stride]) if c == 0 else (rows, lens)
            m, a = rows.shape[0], int(starts_at[k])
            block[:m, a : a + widths[k]] = rows
            lengths[:m, k] = lens + 31
            # a slot's records differ in length by a few timestamp bytes: mask only those
            tail = widths[k] - int(lengths[:m, k].min()) if m else 0
            mask[:m, a : a + widths[k] - tail] = True
            mask[:m, a + widths[k] - tail : a + widths[k]] = (
                np.arange(widths[k] - tail, widths[k]) < lengths[:m, k, None])
        flat = block[mask]
        starts = (np.cumsum(lengths.reshape(-1)) - lengths.reshape(-1)).reshape(groups, -1)
        # each record's offset, and the end of each sample's records, in `flat`
        record_at = {c: np.zeros(channels[c][1].shape[0], np.int64) for c in range(3)}
        sample_end = np.zeros(n, np.int64)
        for k, (c, j) in enumerate(slots):
            m = -(-(n - j) // stride) if c == 0 else groups
            if c == 0:
                record_at[0][j::stride] = starts[:m, k]
        ends = starts + lengths
        for j in range(stride):
            m = -(-(n - j) // stride)
            last_slot = 2 if j == 0 else 2 + j
            sample_end[j::stride] = ends[:m, last_slot]
        record_at[1] = starts[:, 1]
        record_at[2] = starts[:, 2]
        # the static scenes and events go after the last sample at or before their time
        extra = sorted(extra, key=lambda r: (r[0], _KIND_ORDER[r[1]]))
        records = [_message(ch, seq, ns, data) for ns, ch, seq, data in extra]
        after = np.searchsorted(log_ns, np.array([r[0] for r in extra], np.int64), side="right")
        cut_at = np.concatenate([[0], sample_end])
        inserted = np.cumsum(np.bincount(after, weights=[len(r) for r in records],
                                         minlength=n + 1)).astype(np.int64)
        pieces, at, before = [], 0, 0
        self.index: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        for (ns, ch, _, _), record, k in zip(extra, records, after.tolist(), strict=True):
            cut = int(cut_at[k])
            pieces += [flat[at:cut], np.frombuffer(record, np.uint8)]
            self.index.setdefault(ch, []).append((np.array([ns], np.int64),
                                                  np.array([cut + before], np.int64)))
            at, before = cut, before + len(record)
        self.data = np.concatenate([*pieces, flat[at:]]) if pieces else flat
        for c, (channel, _, rows_at, _) in enumerate(channels):
            sample_of = index[rows_at] - first if c else np.arange(n)
            self.index.setdefault(channel, []).append(
                (log_ns[rows_at], record_at[c] + inserted[sample_of]))
        self.counts = {ch: sum(t.shape[0] for t, _ in v) for ch, v in self.index.items()}
        self.t0 = int(min([log_ns[0], *(r[0] for r in extra)]))
        self.t1 = int(max([log_ns[-1], *(r[0] for r in extra)]))


def _compress(data: np.ndarray) -> tuple[bytes, int, int]:
    raw = data.tobytes()
    packer = zstandard.ZstdCompressor(level=ZSTD_LEVEL, write_checksum=True)
    return packer.compress(raw), len(raw), zlib.crc32(raw)


class LogWriter:
    """Writes one slung log to a binary stream as the samples come (layout: schemas.py).

    `add(piece, events)` takes the next samples (a RunRecord of consecutive samples, absolute
    times; its non-array fields are ignored) and the events up to them, in time order;
    `finish(...)` writes metadata, attachments and the summary.
    """

    def __init__(self, stream: BinaryIO, phase_names: tuple[str, ...],
                 reference_path_m: Any = (), waypoints_m: Any = (), cable_length_m: float = 1.0,
                 threads: int = 2, features: Iterable[str] = (), visual_stride: int = 1) -> None:
        """features: the real-flight features the pieces carry (FEATURES); visual_stride:
        samples per /tf and /scene message (log rate / sim.visual_rate_hz)."""
        features = tuple(features)
        unknown = sorted(set(features) - set(FEATURES))
        if unknown:
            raise ValueError(f"unknown log feature(s) {unknown}: known are {list(FEATURES)}")
        if int(visual_stride) != visual_stride or visual_stride < 1:
            raise ValueError(f"visual_stride must be a whole number >= 1, got {visual_stride}")
        self.stream = stream
        self.phase_names = tuple(phase_names)
        self.phase_codes = np.array([phase_code(p) for p in self.phase_names] or [(0, 0)],
                                    dtype=np.int64)
        self.features = tuple(f for f in FEATURES if f in features)
        self.hybrid, self.wind = "hybrid_cable" in self.features, "wind" in self.features
        self.layout = layout_of(self.features)
        self.visual_stride = int(visual_stride)
        self.scene_meta = {
            "cable_length_m": json.dumps(float(cable_length_m)),
            "features": json.dumps(list(self.features)),
            "log_format": LOG_FORMAT,
            "phase_names": json.dumps(list(self.phase_names)),
            "reference_path_m": json.dumps(np.asarray(reference_path_m, float).reshape(-1, 3)
                                           .tolist()),
            "waypoints_m": json.dumps(np.asarray(waypoints_m, float).reshape(-1, 3).tolist()),
        }
        self.static = visual.static_scene(reference_path_m, waypoints_m)
        per_sample = len(self.layout.template(5).data) + 31 + 2 * 200 // self.visual_stride
        self.per_chunk = max(self.visual_stride,
                             CHUNK_BYTES // per_sample // self.visual_stride * self.visual_stride)
        self.pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None
        self.in_flight: list[tuple[_Chunk, Any]] = []
        self.max_in_flight = max(1, threads)
        self.size = 0
        self.buffered: list[RunRecord] = []
        self.n_buffered = 0
        self.n_samples = 0  # samples handed to chunks so far
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.next_static, self.static_seq = 0, 0
        self.events: list[tuple[int, int, int, bytes]] = []  # (ns, channel, seq, data), pending
        self.event_seq, self.last_event_ns = 0, -1
        self.chunk_indexes: list[bytes] = []
        self.counts = dict.fromkeys(_ID.values(), 0)
        self.t_first: int | None = None
        self.t_last: int | None = None

        self._put(MAGIC)
        self._put(_record(0x01, _str("") + _str(LIBRARY)))
        self.schemas = [
            _record(0x03, struct.pack("<H", k + 1) + _str(name) + _str("protobuf")
                    + struct.pack("<I", len(data)) + data)
            for k, name in enumerate(SCHEMA_NAMES)
            for data in [schema_data(name, self.features if name == "slung.Sample" else ())]
        ]
        self.channels = [
            _record(0x04, struct.pack("<HH", _ID[topic],
                                      SCHEMA_NAMES.index(CHANNEL_SCHEMAS[topic]) + 1)
                    + _str(topic) + _str("protobuf") + _map({}))
            for topic in TOPICS
        ]
        for r in self.schemas + self.channels:
            self._put(r)

    def _put(self, data: bytes) -> int:
        start = self.size
        self.stream.write(data)
        self.size += len(data)
        return start

    # ------------------------------------------------------------------- taking samples

    def add(self, piece: RunRecord | None, events: Iterable[Event] = ()) -> None:
        """The next samples and the events among them (events in non-decreasing time, not
        before any event already given)."""
        events = list(events)
        _check_events(events)
        for event in events:
            ns = _event_ns(event)
            if ns < self.last_event_ns:
                raise ValueError(f"event {event.message!r} at {event.time_s} s is given after a "
                                 "later one: events must come in time order")
            self.last_event_ns = ns
            self.events.append((ns, _ID[EVENTS_TOPIC], self.event_seq,
                                visual.event_bytes(event, ns)))
            self.event_seq += 1
        if piece is not None and piece.n_samples:
            carried = features_of(piece)
            if carried != self.features:
                raise ValueError(f"a piece carries the features {list(carried)}, the writer was "
                                 f"made for {list(self.features)} (LogWriter(features=...))")
            for name in BOOL_FIELDS:
                if any(name in FEATURE_FIELDS[f] for f in self.features):
                    _check_bool(name, np.asarray(getattr(piece, name)), piece.time_s)
            index = np.asarray(piece.phase_index)
            if index.size and (index.min() < 0 or index.max() >= len(self.phase_names)):
                raise ValueError("RunRecord.phase_index points outside phase_names")
            for f in self.layout.numeric:
                if not np.all(np.isfinite(getattr(piece, f.attr))):
                    raise ValueError(f"RunRecord.{f.attr}: a sample is not finite: a log cannot "
                                     "hold NaN or Infinity")
            time_s = np.asarray(piece.time_s, dtype=np.float64)
            log_ns = np.rint(time_s * 1e9).astype(np.int64) + EPOCH_NS
            if (self.last_ns is not None and log_ns[0] < self.last_ns) or np.any(
                    np.diff(log_ns) < 0) or time_s[0] < -EPOCH_S:
                raise ValueError("RunRecord.time_s must be non-decreasing and not before the "
                                 "epoch")
            if self.first_ns is None:
                self.first_ns = int(log_ns[0])
            self.last_ns = int(log_ns[-1])
            self.buffered.append(piece)
            self.n_buffered += piece.n_samples
        # A chunk is complete once a later sample exists: it holds the records before its last
        # sample's time (the rest go with the next chunk, or with the last one).
        while self.n_buffered > self.per_chunk:
            self._emit(self.per_chunk, last=False)

    def _take(self, n: int) -> RunRecord:
        """The first n buffered samples as one piece (the rest stay buffered)."""
        from slungcli.log.fields import FIELDS

        names = ["time_s", "phase_index", *(f.attr for f in FIELDS)]
        joined = {name: np.concatenate([np.asarray(getattr(p, name)) for p in self.buffered])
                  if len(self.buffered) > 1 else np.asarray(getattr(self.buffered[0], name))
                  for name in names}
        head = {name: value[:n] for name, value in joined.items()}
        rest = {name: value[n:] for name, value in joined.items()}
        base = self.buffered[0]
        self.buffered = [_Piece(base, rest)] if rest["time_s"].shape[0] else []
        self.n_buffered -= n
        return _Piece(base, head)

    def _statics_until(self, ns: int, inclusive: bool) -> list[tuple[int, int, int, bytes]]:
        """The /scene/static messages due up to log time ns: at the first sample and then each
        STATIC_SCENE_PERIOD_NS."""
        out = []
        if self.first_ns is None:
            return out
        while True:
            t = self.first_ns + self.next_static * STATIC_SCENE_PERIOD_NS
            if t > ns or (t == ns and not inclusive):
                break
            out.append((t, _ID[STATIC_SCENE_TOPIC], self.static_seq,
                        visual.static_scene_bytes(self.static, t)))
            self.static_seq += 1
            self.next_static += 1
        return out

    def _emit(self, n: int, last: bool) -> None:
        piece = self._take(n) if n else None
        log_ns = (np.rint(np.asarray(piece.time_s, np.float64) * 1e9).astype(np.int64)
                  + EPOCH_NS) if piece is not None else np.zeros(0, np.int64)
        if last:
            limit = None
            statics = self._statics_until(self.last_ns, True) if self.last_ns is not None else []
        else:
            limit = int(log_ns[-1])
            statics = self._statics_until(limit, False)
        take = len(self.events) if limit is None else next(
            (k for k, r in enumerate(self.events) if r[0] >= limit), len(self.events))
        extra = statics + self.events[:take]
        del self.events[:take]
        if piece is None:
            if not extra:
                return
            chunk = _ExtrasChunk(extra)
        else:
            chunk = _Chunk(self, piece, self.n_samples, log_ns, extra)
        self.n_samples += n
        if self.pool is None:
            self._write_chunk(chunk, _compress(chunk.data))
            return
        self.in_flight.append((chunk, self.pool.submit(_compress, chunk.data)))
        while len(self.in_flight) > self.max_in_flight:
            made, future = self.in_flight.pop(0)
            self._write_chunk(made, future.result())

    def _write_chunk(self, chunk: Any, compressed: tuple[bytes, int, int]) -> None:
        packed, raw_size, crc = compressed
        body = (struct.pack("<QQQI", chunk.t0, chunk.t1, raw_size, crc) + _str("zstd")
                + struct.pack("<Q", len(packed)))
        chunk_start = self._put(struct.pack("<BQ", 0x06, len(body) + len(packed)) + body)
        self._put(packed)
        chunk_length = self.size - chunk_start
        offsets = b""
        for channel in sorted(chunk.index):
            times = np.concatenate([t for t, _ in chunk.index[channel]])
            where = np.concatenate([o for _, o in chunk.index[channel]])
            order = np.argsort(where, kind="stable")
            entries = np.empty((times.shape[0], 2), dtype="<u8")
            entries[:, 0], entries[:, 1] = times[order], where[order]
            index = _record(0x07, struct.pack("<HI", channel, entries.nbytes) + entries.tobytes())
            offsets += struct.pack("<HQ", channel, self._put(index))
            self.counts[channel] += chunk.counts[channel]
        self.t_first = chunk.t0 if self.t_first is None else min(self.t_first, chunk.t0)
        self.t_last = chunk.t1 if self.t_last is None else max(self.t_last, chunk.t1)
        self.chunk_indexes.append(_record(0x08, struct.pack(
            "<QQQQI", chunk.t0, chunk.t1, chunk_start, chunk_length, len(offsets)) + offsets
            + struct.pack("<Q", self.size - chunk_start - chunk_length) + _str("zstd")
            + struct.pack("<QQ", len(packed), raw_size)))

    # -------------------------------------------------------------------------- the end

    def finish(self, metadata: dict[str, str], mission_yaml: str = "",
               mission_json: str = "") -> int:
        """Write the last chunk, the metadata, attachments, summary and footer; returns the
        file's size in bytes. The stream is left open."""
        for key, value in metadata.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise ValueError(f"metadata {key!r}: keys and values must be strings")
        self._emit(self.n_buffered, last=True)
        for chunk, future in self.in_flight:
            self._write_chunk(chunk, future.result())
        self.in_flight = []
        self.close()

        metadata_indexes = []
        for name, items in (("slung.run", dict(metadata)), ("slung.scene", self.scene_meta)):
            start = self._put(_record(0x0C, _str(name) + _map(items)))
            metadata_indexes.append(_record(0x0D, struct.pack("<QQ", start, self.size - start)
                                            + _str(name)))
        attachment_indexes = []
        for name, media_type, text in (("mission.yaml", "application/yaml", mission_yaml),
                                       ("mission.json", "application/json", mission_json)):
            data = text.encode()
            body = struct.pack("<QQ", EPOCH_NS, EPOCH_NS) + _str(name) + _str(media_type)
            body += struct.pack("<Q", len(data)) + data
            start = self._put(_record(0x09, body + struct.pack("<I", zlib.crc32(body))))
            attachment_indexes.append(_record(0x0A, struct.pack(
                "<QQQQQ", start, self.size - start, EPOCH_NS, EPOCH_NS, len(data))
                + _str(name) + _str(media_type)))
        # Data End with CRC 0 ("not computed"): each chunk carries the CRC of its records and
        # zstd's own checksum, attachments and the summary theirs; a CRC of the whole data
        # section cost ~10 % of `slung sim`.
        self._put(_record(0x0F, struct.pack("<I", 0)))

        count_map = b"".join(struct.pack("<HQ", ch, self.counts[ch])
                             for ch in sorted(self.counts) if self.counts[ch])
        statistics = _record(0x0B, struct.pack(
            "<QHIIIIQQI", sum(self.counts.values()), len(self.schemas), len(self.channels),
            len(attachment_indexes), len(metadata_indexes), len(self.chunk_indexes),
            self.t_first or 0, self.t_last or 0, len(count_map)) + count_map)
        summary_start = self.size
        groups = [(0x03, self.schemas), (0x04, self.channels), (0x0B, [statistics]),
                  (0x08, self.chunk_indexes), (0x0A, attachment_indexes),
                  (0x0D, metadata_indexes)]
        summary: list[bytes] = []
        offset_records = []
        pos = summary_start
        for opcode, records in groups:
            group = b"".join(records)
            if group:
                offset_records.append(_record(0x0E, struct.pack("<BQQ", opcode, pos, len(group))))
            summary.append(group)
            pos += len(group)
        summary_bytes = b"".join(summary + offset_records)
        footer_head = struct.pack("<BQQQ", 0x02, 20, summary_start, pos)
        summary_crc = zlib.crc32(footer_head, zlib.crc32(summary_bytes))
        for part in (summary_bytes, footer_head, struct.pack("<I", summary_crc), MAGIC):
            self.stream.write(part)
            self.size += len(part)
        return self.size

    def close(self) -> None:
        """Stop the worker threads (after finish, or to abandon the file)."""
        if self.pool is not None:
            for _, future in self.in_flight:
                future.cancel()
            self.pool.shutdown(wait=True)
            self.pool = None


class _Piece:
    """A RunRecord's sample arrays (some rows of them), read by attribute like the record."""

    def __init__(self, base: RunRecord, arrays: dict[str, np.ndarray]) -> None:
        self.__dict__.update(arrays)
        self.cable_length_m = base.cable_length_m

    @property
    def n_samples(self) -> int:
        return int(self.time_s.shape[0])


class _ExtrasChunk:
    """A last chunk with no samples: the static scenes and events after the last one."""

    def __init__(self, extra: list[tuple[int, int, int, bytes]]) -> None:
        extra.sort(key=lambda r: (r[0], _KIND_ORDER[r[1]]))
        records = [_message(ch, seq, ns, data) for ns, ch, seq, data in extra]
        starts = np.cumsum([0] + [len(r) for r in records[:-1]])
        self.data = np.frombuffer(b"".join(records), np.uint8)
        self.index: dict[int, list] = {}
        for (ns, ch, _, _), at in zip(extra, starts.tolist(), strict=True):
            self.index.setdefault(ch, []).append((np.array([ns], np.int64),
                                                  np.array([at], np.int64)))
        self.counts = {ch: len(v) for ch, v in self.index.items()}
        self.t0, self.t1 = min(r[0] for r in extra), max(r[0] for r in extra)


def encode_run(record: RunRecord, visual_stride: int | None = None) -> bytes:
    """The complete MCAP file of one run (layout: schemas.py), deterministic. visual_stride:
    samples per /tf and /scene message (default: from the record's log_rate_hz and
    visual_rate_hz metadata). Raises ValueError if the record holds NaN or Infinity, or arrays of
    the wrong shape."""
    check_record(record)
    out = io.BytesIO()
    writer = LogWriter(out, record.phase_names, record.reference_path_m, record.waypoints_m,
                       record.cable_length_m, features=features_of(record),
                       visual_stride=visual_stride or visual_stride_of(record.metadata))
    try:
        writer.add(record, sorted(record.events, key=lambda e: e.time_s))
        writer.finish(record.metadata, record.mission_yaml, record.mission_json)
    finally:
        writer.close()
    return out.getvalue()
