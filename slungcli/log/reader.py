"""Reading a run: `read_run` gives the `RunRecord` of a log.

Format 3 (protobuf): the /sample and /events messages are cut out of each chunk by their message
indexes and decoded with numpy against the layout the field table gives (`sample.py`), every
byte but the numbers checked; a log whose messages have another valid protobuf layout (written
by another tool) is decoded with the protobuf package from the log's own schema instead. Logs
without chunk indexes are read record by record through `mcap`. Format 1 and 2 (JSON) logs are
read by `reader_json.py`. Anything wrong is a one-line LogError.
"""

from __future__ import annotations

import json
import struct
import threading
import zlib
from collections.abc import Iterable
from typing import Any, BinaryIO

import numpy as np
from numpy.lib.recfunctions import structured_to_unstructured

from slungcli.log import wire
from slungcli.log.fields import FEATURES
from slungcli.log.reader_summary import _attachment, _open, _Summary, _text, _Wrapped
from slungcli.log.record import EVENT_LEVELS, Event, RunRecord
from slungcli.log.sample import layout_of, phase_name, split_numbers
from slungcli.log.schemas import (
    EPOCH_NS,
    EVENTS_TOPIC,
    LOG_FORMAT,
    SAMPLE_TOPIC,
    TOPICS,
    LogError,
)

READ_TOPICS = (SAMPLE_TOPIC, EVENTS_TOPIC)
READ_FORMATS = ("1", "2", "3")
# Refused before anything is allocated (a chunk of slung's is ~1 MiB and compresses ~2x):
MAX_CHUNK_BYTES = 256 << 20  # a chunk's declared uncompressed size
MAX_CHUNK_RATIO = 200  # uncompressed / compressed


def _at(log_ns: int) -> str:
    return f"t = {(int(log_ns) - EPOCH_NS) / 1e9:.9g} s"


def _map_on_two_threads(fn: Any, items: list) -> list:
    """[fn(x) for x in items], on this thread and one more (zstd releases the GIL); the first
    failing item's exception is raised. Not concurrent.futures: importing it costs ~5 ms."""
    results: list = [None] * len(items)
    errors: dict[int, BaseException] = {}
    taken = iter(range(len(items)))
    lock = threading.Lock()

    def work() -> None:
        while True:
            with lock:
                k = None if errors else next(taken, None)
            if k is None:
                return
            try:
                results[k] = fn(items[k])
            except BaseException as error:  # re-raised below, on this thread
                with lock:
                    errors[k] = error
                return

    helper = threading.Thread(target=work, daemon=True)
    helper.start()
    work()
    helper.join()
    if errors:
        raise errors[min(errors)]
    return results


def read_run(stream: BinaryIO, topics: Iterable[str] | None = None,
             notes: list[str] | None = None) -> RunRecord:
    """The RunRecord of a slung log (`topics`: of READ_TOPICS, default both; the fields of a
    topic not read are empty). Raises LogError (one line) for a file that is not MCAP, is
    truncated or corrupt, was not written by slung, or lacks an asked-for topic. `notes` gets a
    line for a log read through a slow path (format 2)."""
    stream, summary, metadata = _open(stream, messages=True)
    wanted = list(dict.fromkeys(READ_TOPICS if topics is None else topics))
    scene = metadata.get("slung.scene")
    if scene is None:
        raise LogError("not a slung run log: the MCAP file has no 'slung.scene' metadata")
    log_format = scene.get("log_format", "1")
    if log_format not in READ_FORMATS:
        raise LogError(f"the log's format is {log_format!r} (slung.scene log_format); this "
                       f"slung reads formats {', '.join(READ_FORMATS)}: a newer slung wrote it?")
    with _Wrapped("not a valid slung run log"):
        if log_format != LOG_FORMAT:
            from slungcli.log.reader_json import read_json_run

            if notes is not None:
                notes.append(f"a format-{log_format} log (JSON messages): read through the "
                             "plain mcap and json path, slower than format 3")
            record = read_json_run(stream, summary, metadata, wanted)
        else:
            record = _rebuild(stream, summary, metadata, wanted)
    check_run(record, SAMPLE_TOPIC in wanted or log_format != LOG_FORMAT)
    return record


# the `slung.run` metadata every slung log has, and must have readable: a verdict rests on it
_NUMBERS = ("dt_s", "log_rate_hz", "duration_s", "simulated_s")
_STABILITY = ("stability_max_real_part_1ps", "stability_swing_frequency_radps",
              "stability_swing_damping_ratio")
STABLE_MARGIN_1PS = 1e-7  # as stability.STABLE_MARGIN: real parts above -margin are not stable


def _metadata_number(metadata: dict[str, str], key: str) -> float:
    text = metadata.get(key)
    if text is None:
        raise LogError(f"not a complete slung run log: its slung.run metadata lacks {key}")
    try:
        value = float(text) if len(text) <= 40 else float("nan")
    except ValueError:
        value = float("nan")
    if not np.isfinite(value):
        raise LogError(f"slung.run {key} is {text[:40]!r}: it must be a finite number")
    return value


def check_run(record: RunRecord, samples: bool = True) -> None:
    """What makes a log a slung run's, checked before any verdict is drawn from it: the
    mission it flew (attachment mission.json, a JSON object), readable run metadata (status,
    times and rates, the hover stability result, consistent with itself) and, when the samples
    were read, as many as the simulated time and the log rate give."""
    try:
        mission = json.loads(record.mission_json) if record.mission_json else None
    except ValueError:
        mission = None
    if not isinstance(mission, dict):
        raise LogError("not a slung run log: it lacks the mission it flew (attachment "
                       "mission.json, a JSON object)")
    metadata = record.metadata
    if metadata.get("status") not in ("ok", "diverged", "crashed"):
        raise LogError(f"slung.run status is {str(metadata.get('status'))[:40]!r}: it must be "
                       "ok, diverged or crashed")
    values = {key: _metadata_number(metadata, key) for key in (*_NUMBERS, *_STABILITY)}
    stable = metadata.get("stability_stable")
    if stable not in ("true", "false"):
        raise LogError(f"slung.run stability_stable is {str(stable)[:40]!r}: it must be true or "
                       "false")
    if (stable == "true") != (values["stability_max_real_part_1ps"] < -STABLE_MARGIN_1PS):
        raise LogError(f"slung.run stability_stable {stable} contradicts "
                       f"stability_max_real_part_1ps {values['stability_max_real_part_1ps']!r}")
    if min(values["dt_s"], values["log_rate_hz"], values["duration_s"]) <= 0 \
            or values["simulated_s"] < 0 or values["simulated_s"] > values["duration_s"] * (
                1 + 1e-9):
        raise LogError("slung.run dt_s, log_rate_hz, duration_s and simulated_s must be "
                       "positive, simulated_s at most duration_s")
    if metadata["status"] == "ok" and values["simulated_s"] < values["duration_s"] - \
            values["dt_s"] * (1 + 1e-6):
        raise LogError(f"slung.run says the run completed (status ok) but simulated "
                       f"{values['simulated_s']:g} s of its {values['duration_s']:g} s")
    if samples:
        needed = int(np.floor(values["simulated_s"] * values["log_rate_hz"] + 1e-6)) + 1
        if record.n_samples < needed:
            raise LogError(f"the log has {record.n_samples} samples, but its run simulated "
                           f"{values['simulated_s']:g} s at {values['log_rate_hz']:g} Hz: "
                           f"{needed} samples (cut short?)")


def _scene_values(scene: dict[str, str]) -> dict[str, Any]:
    """slung.scene's JSON values, each checked."""
    def load(key: str, default: str) -> Any:
        try:
            return json.loads(scene.get(key, default))
        except ValueError:
            raise LogError(f"slung.scene {key} is not valid JSON") from None

    features = load("features", "[]")
    if not isinstance(features, list) or any(f not in FEATURES for f in features) \
            or features != [f for f in FEATURES if f in features]:
        raise LogError(f"slung.scene features must be a list of {', '.join(FEATURES)} in that "
                       f"order, got {str(features)[:80]}")
    names = load("phase_names", "[]")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise LogError("slung.scene phase_names must be a list of strings")
    length = load("cable_length_m", "1.0")
    if isinstance(length, bool) or not isinstance(length, int | float) \
            or not np.isfinite(length) or length <= 0:
        raise LogError(f"slung.scene cable_length_m must be a positive number, got {length!r}")
    points = {}
    for key in ("reference_path_m", "waypoints_m"):
        value = np.array(load(key, "[]"), dtype=np.float64)
        if value.size and (value.ndim != 2 or value.shape[1] != 3 or
                           not np.all(np.isfinite(value))):
            raise LogError(f"slung.scene {key} must be a list of finite [x, y, z] points")
        points[key] = value.reshape(-1, 3)
    return {"features": tuple(features), "phase_names": tuple(names),
            "cable_length_m": float(length), **points}


class _Messages:
    """One topic's messages cut out of the chunks: their data, log times and sequences."""

    def __init__(self) -> None:
        self.chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (chunk, at, n)
        self.datas: list[bytes] = []  # read record by record (no index)
        self.times: list[int] = []


def _decompress(stream: BinaryIO, ci: Any, file_size: int, lock: threading.Lock) -> np.ndarray:
    """The records of one chunk, sizes checked before anything is allocated."""
    import zstandard

    if ci.compression not in ("zstd", ""):
        raise LogError(f"corrupt MCAP file: chunk at byte {ci.chunk_start_offset} is compressed "
                       f"with {ci.compression!r} (slung writes zstd)")
    if ci.chunk_start_offset + ci.chunk_length > file_size or ci.chunk_length < 40:
        raise LogError(f"corrupt MCAP file: the chunk at byte {ci.chunk_start_offset} runs "
                       "past the end")
    with lock:
        stream.seek(ci.chunk_start_offset)
        record = stream.read(ci.chunk_length)
    if record[0] != 0x06:
        raise LogError(f"corrupt MCAP file: no chunk at byte {ci.chunk_start_offset}")
    _, _, raw_size, crc, n = struct.unpack_from("<QQQII", record, 9)
    name = record[41 : 41 + n].decode(errors="replace")
    (packed_size,) = struct.unpack_from("<Q", record, 41 + n)
    packed = record[49 + n : 49 + n + packed_size]
    if len(packed) != packed_size or name != ci.compression:
        raise LogError(f"corrupt MCAP file: the chunk at byte {ci.chunk_start_offset} is damaged")
    if raw_size > MAX_CHUNK_BYTES or raw_size > MAX_CHUNK_RATIO * packed_size + (1 << 20):
        raise LogError(f"corrupt MCAP file: the chunk at byte {ci.chunk_start_offset} declares "
                       f"{raw_size} bytes from {packed_size} (at most {MAX_CHUNK_RATIO}x, "
                       f"{MAX_CHUNK_BYTES >> 20} MiB): not a slung log")
    if name == "zstd":
        try:
            raw = zstandard.ZstdDecompressor().decompress(packed, max_output_size=raw_size)
        except zstandard.ZstdError as error:
            raise LogError(f"corrupt MCAP file: the chunk at byte {ci.chunk_start_offset} does "
                           f"not decompress: {error}") from None
    else:
        raw = packed
    if len(raw) != raw_size or (crc and zlib.crc32(raw) != crc):
        raise LogError(f"corrupt MCAP file: the chunk at byte {ci.chunk_start_offset} fails its "
                       "size or CRC check")
    return np.frombuffer(raw, dtype=np.uint8)


def _index_entries(stream: BinaryIO, offset: int, channel: int, file_size: int,
                   lock: threading.Lock) -> np.ndarray:
    with lock:
        stream.seek(offset)
        head = stream.read(15)
        if len(head) != 15:
            raise LogError(f"corrupt MCAP file: bad message index at byte {offset}")
        op, _, cid, nbytes = struct.unpack("<BQHI", head)
        if op != 0x07 or cid != channel or nbytes % 16 or offset + 15 + nbytes > file_size:
            raise LogError(f"corrupt MCAP file: bad message index at byte {offset}")
        data = stream.read(nbytes)
    return np.frombuffer(data, dtype="<u8").reshape(-1, 2).astype(np.int64)


def _cut(chunk: np.ndarray, entries: np.ndarray, channel: int, where: str
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(offsets of the message data, data lengths, log times) of the indexed messages of one
    channel in a chunk, every record head checked."""
    at = entries[:, 1]
    if at.size and (at.min() < 0 or at.max() + 31 > chunk.shape[0]):
        raise LogError(f"corrupt MCAP file: message index of {where} points outside its chunk")
    head = chunk[at[:, None] + np.arange(31)].copy().view(
        np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                  ("log_time", "<u8"), ("publish_time", "<u8")])).reshape(-1)
    length = head["length"].astype(np.int64)
    if np.any(head["op"] != 5) or np.any(head["channel"] != channel) or np.any(length < 22) \
            or np.any(at + 9 + length > chunk.shape[0]) \
            or np.any(head["log_time"].astype(np.int64) != entries[:, 0]):
        raise LogError(f"corrupt MCAP file: message index of {where} is wrong")
    return at + 31, length - 22, entries[:, 0]


def _gather(stream: BinaryIO, summary: _Summary, channels: dict[int, str], layout: Any = None
            ) -> dict[str, tuple[list, list]]:
    """Per topic: [(chunk, data offsets, lengths, log times, /sample decoded with `layout` or
    None)] in chunk order, or for a file read record by record [(data, log time)]."""
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    if summary.messages is None and (not chunks or any(not c.message_index_offsets
                                                       for c in chunks)):
        # messages outside chunks, or chunks without message indexes: read record by record
        from slungcli.log.reader_summary import _stream_file

        summary, _ = _stream_file(stream, messages=True)
    if summary.messages is not None:
        return {topic: ([], [(data, t) for t, data in zip(
            *summary.messages.get(topic, ([], [])), strict=True)]) for topic in channels.values()}
    file_size = stream.seek(0, 2)
    lock = threading.Lock()

    def one(ci: Any) -> list:
        wanted = {cid: off for cid, off in ci.message_index_offsets.items() if cid in channels}
        if not wanted:
            return []
        chunk = _decompress(stream, ci, file_size, lock)
        out = []
        for cid, offset in wanted.items():
            entries = _index_entries(stream, offset, cid, file_size, lock)
            cut = _cut(chunk, entries, cid, channels[cid])
            decoded = _decode_block(layout, chunk, *cut) if layout is not None \
                and channels[cid] == SAMPLE_TOPIC else None
            out.append((channels[cid], chunk, *cut, decoded))
        return out

    result: dict[str, tuple[list, list]] = {topic: ([], []) for topic in channels.values()}
    for parts in _map_on_two_threads(one, chunks):
        for topic, *part in parts:
            result[topic][0].append(part)
    return result


def _rebuild(stream: BinaryIO, summary: _Summary, metadata: dict, wanted: list[str]
             ) -> RunRecord:
    for topic in wanted:
        if topic not in TOPICS:
            raise LogError(f"a slung log (format {LOG_FORMAT}) has no topic {topic} (its "
                           f"topics: {', '.join(TOPICS)})")
    present = set(summary.topics.values())
    for topic in wanted:
        if topic not in present:
            raise LogError(f"the log has no topic {topic}")
    for cid, encoding in summary.encodings.items():
        if encoding != "protobuf":
            raise LogError(f"channel {summary.topics.get(cid, cid)} has message encoding "
                           f"{encoding!r}: a slung log (format 3) is protobuf throughout")
    scene = _scene_values(metadata["slung.scene"])
    channels = {cid: topic for cid, topic in summary.topics.items() if topic in wanted}
    layout = layout_of(scene["features"])
    with _Wrapped("corrupt MCAP file"):
        attachments = {name: _attachment(stream, summary, name)
                       for name in ("mission.yaml", "mission.json")}
        gathered = _gather(stream, summary, channels, layout)
    texts = {name: _text(name, data) for name, data in attachments.items() if data is not None}
    arrays: dict[str, np.ndarray] = {}
    log_ns = np.zeros(0, np.int64)
    phase_index = np.zeros(0, np.int64)
    names = list(scene["phase_names"])
    if SAMPLE_TOPIC in wanted:
        log_ns, arrays, phase_index, names = _samples(summary, layout, gathered[SAMPLE_TOPIC],
                                                      names)
    events = _events(gathered[EVENTS_TOPIC]) if EVENTS_TOPIC in wanted else ()
    empty = {f.attr: np.zeros((0, f.width) if f.width else 0) for f in layout_of(
        scene["features"]).numeric + layout.bools}
    return RunRecord(
        time_s=(log_ns - EPOCH_NS) / 1e9,
        **{**empty, **arrays},
        phase_index=phase_index,
        phase_names=tuple(names),
        events=events,
        metadata=dict(metadata["slung.run"]),
        mission_yaml=texts.get("mission.yaml", ""),
        mission_json=texts.get("mission.json", ""),
        cable_length_m=scene["cable_length_m"],
        reference_path_m=scene["reference_path_m"],
        waypoints_m=scene["waypoints_m"],
    )


def _decode_block(layout: Any, buffer: np.ndarray, at: np.ndarray, lengths: np.ndarray,
                  log_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """Numbers (n_doubles, m), one-byte varints (m, .) and words (m, .) of m /sample messages
    of one chunk, and the rows that are not in the layout (for `_decode_generic`)."""
    m = at.shape[0]
    values = np.zeros((layout.n_doubles, m))
    small = np.zeros((m, len(layout.small)), np.uint8)
    words = np.zeros((m, len(layout.words)), np.uint32)
    generic: list[int] = []
    widths = wire.nanos_widths(log_ns)
    doubles = [f"d{k}" for k in range(layout.n_doubles)]
    for w in np.unique(widths).tolist():
        pick = np.flatnonzero(widths == w)
        t = layout.template(int(w))
        fits = lengths[pick] == len(t.data)
        generic += pick[~fits].tolist()
        pick = pick[fits]
        if not pick.size:
            continue
        # a view of every len(t.data)-byte window of the buffer, the messages' picked out: a
        # copy of their bytes only (an index array of them all was half of read_run)
        rows = np.lib.stride_tricks.sliding_window_view(buffer, len(t.data))[at[pick]]
        const = t.constant_columns()
        same = np.all(rows[:, const] == np.frombuffer(t.data, np.uint8)[const], axis=1)
        sec, nanos = wire.split_ns(log_ns[pick])
        view = rows.view(t.dtype()).reshape(-1)
        same &= np.all(view["t0"] == wire.varint_bytes(sec, 5), axis=1)
        if w:
            same &= np.all(view["n0"] == wire.varint_bytes(nanos, w), axis=1)
        generic += pick[~same].tolist()
        if not same.all():
            pick, view = pick[same], view[same]
        values[:, pick] = structured_to_unstructured(view[doubles]).T
        for k in range(len(layout.small)):
            small[pick, k] = view[f"s{k}"]
        for k in range(len(layout.words)):
            words[pick, k] = view[f"w{k}"]
    return values, small, words, generic


def _samples(summary: _Summary, layout: Any, gathered: tuple[list, list], names: list[str]):
    """log times, record arrays, phase indexes and names of the /sample messages."""
    parts, loose = gathered
    if loose:  # read record by record: make one pseudo-chunk of the data
        data = np.frombuffer(b"".join(d for d, _ in loose), np.uint8)
        lengths = np.array([len(d) for d, _ in loose], np.int64)
        parts = [(data, np.cumsum(lengths) - lengths, lengths,
                  np.array([t for _, t in loose], np.int64), None)]
    log_ns = np.concatenate([p[3] for p in parts]) if parts else np.zeros(0, np.int64)
    blocks = [p[4] if p[4] is not None else _decode_block(layout, *p[:4]) for p in parts]
    values = (np.concatenate([b[0] for b in blocks], axis=1) if len(blocks) != 1
              else blocks[0][0]) if blocks else np.zeros((layout.n_doubles, 0))
    small = np.concatenate([b[1] for b in blocks]) if blocks else np.zeros(
        (0, len(layout.small)), np.uint8)
    words = np.concatenate([b[2] for b in blocks]) if blocks else np.zeros(
        (0, len(layout.words)), np.uint32)
    generic, row = [], 0
    for p, b in zip(parts, blocks, strict=True):
        generic += [(p, k, row + k) for k in b[3]]
        row += p[1].shape[0]
    values = values.T  # (n, n_doubles), each column contiguous
    if generic:
        _decode_generic(summary, layout, generic, values, small, words)
    if not np.all(np.isfinite(values)):
        k = int(np.argwhere(~np.isfinite(values))[0, 0])
        raise LogError(f"{SAMPLE_TOPIC}: the message at {_at(log_ns[k])} holds a number that is "
                       "not finite (NaN or Infinity)")
    bools = small[:, : len(layout.bools)]
    if np.any(bools > 1):
        k = int(np.argwhere(bools > 1)[0, 0])
        raise LogError(f"{SAMPLE_TOPIC}: a boolean of the message at {_at(log_ns[k])} is "
                       "neither true nor false")
    _check_times(log_ns)
    arrays = split_numbers(layout, values)
    for k, f in enumerate(layout.bools):
        arrays[f.attr] = bools[:, k].astype(np.float64)
    lookup = {name: k for k, name in enumerate(names)}
    codes = (small[:, -1].astype(np.int64) << 32) | words[:, 0].astype(np.int64)
    unique, inverse = np.unique(codes, return_inverse=True)
    to_index = np.empty(unique.shape[0], np.int64)
    for j, code in enumerate(unique.tolist()):
        try:
            name = phase_name(code >> 32, code & 0xFFFFFFFF)
        except ValueError as error:
            k = int(np.flatnonzero(codes == code)[0])
            raise LogError(f"{SAMPLE_TOPIC}: reference.phase of the message at "
                           f"{_at(log_ns[k])}: {error}") from None
        if name not in lookup:  # a phase missing from slung.scene is kept
            lookup[name] = len(names)
            names.append(name)
        to_index[j] = lookup[name]
    return log_ns, arrays, to_index[inverse.reshape(-1)], names


def _decode_generic(summary: _Summary, layout: Any, rows: list, values: np.ndarray,
                    small: np.ndarray, words: np.ndarray) -> None:
    """Decode the messages `rows` ((chunk part, row in it, row in the run)) with the protobuf
    package, from the log's own schema: any valid encoding of slung.Sample (fields left out
    are zero, in any order)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    from slungcli.log.sample import SampleLayout  # noqa: F401  (layout's type)

    schema = summary.schemas.get("slung.Sample")
    if schema is None:
        raise LogError("the log has no slung.Sample schema")
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema).file:
        pool.Add(fd)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("slung.Sample"))
    for (buffer, at, lengths, times, _), j, k in rows:
        message = cls.FromString(buffer[at[j] : at[j] + lengths[j]].tobytes())
        stamp = message.timestamp
        if not 0 <= stamp.nanos < wire.NS_PER_S or \
                stamp.seconds * wire.NS_PER_S + stamp.nanos != times[j]:
            raise LogError(f"{SAMPLE_TOPIC}: the message logged at {_at(times[j])} has the "
                           f"timestamp {{seconds: {stamp.seconds}, nanos: {stamp.nanos}}} (they "
                           "must be equal)")
        column = 0
        for f in layout.numeric:
            value = getattr(getattr(message, f.part), f.leaf)
            if f.kind == "scalar":
                numbers = [value]
            elif f.kind == "rotors":
                numbers = list(value) if len(value) == 4 else [0.0] * 4
            else:
                numbers = [getattr(value, a) for a in ("xyz" if f.kind == "vector" else "wxyz")]
            values[k, column : column + len(numbers)] = numbers
            column += len(numbers)
        for j, f in enumerate(layout.bools):
            small[k, j] = bool(getattr(getattr(message, f.part), f.leaf))
        small[k, -1] = message.reference.phase
        words[k, 0] = message.reference.waypoint


def _check_times(log_ns: np.ndarray) -> None:
    """Samples' times must increase by about one sample period each: a time that goes
    backwards, repeats or jumps would turn into wrong means, rates and settling times."""
    if log_ns.size < 2:
        return
    step = np.diff(log_ns)
    back = np.flatnonzero(step <= 0)
    if back.size:
        k = int(back[0])
        raise LogError(f"{SAMPLE_TOPIC}: the times go backwards: the message at "
                       f"{_at(log_ns[k + 1])} follows one at {_at(log_ns[k])}")
    period = int(np.partition(step, (step.size - 1) // 2)[(step.size - 1) // 2])
    jump = np.flatnonzero(step > period + period // 2 + 2)
    if jump.size:
        k = int(jump[0])
        raise LogError(f"{SAMPLE_TOPIC}: the times jump by {step[k] / 1e9:.9g} s after the "
                       f"message at {_at(log_ns[k])} (the sample period is {period / 1e9:.9g} s)")


def _events(gathered: tuple[list, list]) -> tuple[Event, ...]:
    """The /events messages (foxglove.Log), decoded by `wire.fields`; in time order."""
    parts, loose = gathered
    items = list(loose)
    for chunk, at, lengths, times, _ in parts:
        items += [(chunk[a : a + n].tobytes(), t) for a, n, t in
                  zip(at.tolist(), lengths.tolist(), times.tolist(), strict=True)]
    items.sort(key=lambda item: item[1])
    events = []
    for data, log_ns in items:
        try:
            fields = wire.fields(data)
            stamp = wire.fields(fields.get(1, [b""])[-1])
            stamp_ns = stamp.get(1, [0])[-1] * wire.NS_PER_S + stamp.get(2, [0])[-1]
            level = fields.get(2, [0])[-1]
            message = fields.get(3, [b""])[-1].decode()
            name = fields.get(4, [b""])[-1].decode()
        except (ValueError, TypeError, AttributeError, UnicodeDecodeError):
            raise LogError(f"{EVENTS_TOPIC}: the message at {_at(log_ns)} is not a valid "
                           "foxglove.Log") from None
        if stamp_ns != log_ns:
            raise LogError(f"{EVENTS_TOPIC}: the message logged at {_at(log_ns)} has the "
                           f"timestamp {_at(stamp_ns)} (they must be equal)")
        events.append(Event(time_s=(log_ns - EPOCH_NS) / 1e9,
                            level=EVENT_LEVELS[level - 1] if 1 <= level <= 5 else "info",
                            message=message, name=name))
    return tuple(events)
