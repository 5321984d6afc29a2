"""Opening a log: the MCAP summary (chunk indexes, channels), the `slung.run` metadata and the
attachments, read straight from the file; `LogError` for anything else.
"""

from __future__ import annotations

import struct
import zlib
from typing import Any, BinaryIO, NamedTuple

from slungcli.log.schemas import EVENTS_TOPIC, SAMPLE_TOPIC, LogError

MAGIC = b"\x89MCAP0\r\n"
# the topics whose messages are kept when a file is read record by record: format 3's and
# format 2's (reader_json.py)
KEPT_TOPICS = (SAMPLE_TOPIC, EVENTS_TOPIC, "/load", "/cable", "/quad", "/control", "/reference",
               "/motors", "/wind", "/measured")
MAX_METADATA_BYTES = 16 << 20  # a metadata record or attachment larger than this is refused

# ------------------------------------------------------------------------------- reading


class _Wrapped:
    """Context manager: any exception other than LogError becomes a one-line LogError."""

    def __init__(self, what: str) -> None:
        self.what = what

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: Any, exc: Any, tb: Any) -> bool:
        if exc is None or isinstance(exc, LogError) or not isinstance(exc, Exception):
            return False
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise LogError(f"{self.what}: {detail[:300]}") from exc


class _Cursor:
    """Reads MCAP fields (little-endian integers, u32-prefixed strings and maps) from bytes."""

    def __init__(self, data: bytes, at: int = 0) -> None:
        self.data, self.at = data, at

    def take(self, n: int) -> bytes:
        if n < 0 or self.at + n > len(self.data):
            raise LogError("corrupt MCAP file: a record runs past its end")
        self.at += n
        return self.data[self.at - n : self.at]

    def u16(self) -> int:
        return struct.unpack("<H", self.take(2))[0]

    def u32(self) -> int:
        return struct.unpack("<I", self.take(4))[0]

    def u64(self) -> int:
        return struct.unpack("<Q", self.take(8))[0]

    def str(self) -> str:
        return self.take(self.u32()).decode()

    def str_map(self) -> dict[str, str]:
        end = self.u32() + self.at
        out = {}
        while self.at < end:
            key = self.str()
            out[key] = self.str()
        return out


class _ChunkIndex(NamedTuple):
    chunk_start_offset: int
    chunk_length: int
    message_index_offsets: dict[int, int]  # channel id -> offset of its Message Index record
    message_index_length: int
    compression: str
    uncompressed_size: int


class _Summary(NamedTuple):
    """What the reader takes from an MCAP summary section (parsed here: importing mcap's
    reader and parsing the summary with it cost ~20 ms, 5 % of `slung analyze`)."""

    topics: dict[int, str]  # channel id -> topic
    chunk_indexes: list[_ChunkIndex]
    metadata_at: list[int]  # offsets of the Metadata records
    attachments_at: dict[str, int]  # attachment name -> offset of its record
    metadata_names: tuple[str, ...] = ()  # as the Metadata Index records name them
    # Read by streaming through the file (no usable summary): the attachments' data, and the
    # messages of KEPT_TOPICS as (log times, data) per topic. None on the indexed path.
    attachments: dict[str, bytes] | None = None
    messages: dict[str, tuple[list[int], list[bytes]]] | None = None
    encodings: dict[int, str] | None = None  # channel id -> message encoding
    schemas: dict[str, bytes] | None = None  # schema name -> data


def _records(data: bytes, at: int, end: int):
    """(opcode, body cursor) of each record in data[at:end]."""
    cursor = _Cursor(data, at)
    while cursor.at < end:
        opcode = cursor.take(1)[0]
        body = cursor.take(cursor.u64())
        yield opcode, _Cursor(body)


def _parse_summary(data: bytes) -> _Summary:
    topics, chunk_indexes, metadata_at, attachments_at, names = {}, [], [], {}, []
    encodings, schema_ids, schemas = {}, {}, {}
    for opcode, c in _records(data, 0, len(data)):
        if opcode == 0x03:  # Schema: id, name, encoding, data
            sid, name = c.u16(), c.str()
            c.str()
            schema_ids[sid] = name
            schemas[name] = c.take(c.u32())
        elif opcode == 0x04:  # Channel: id, schema id, topic, message encoding, metadata
            cid, _ = c.u16(), c.u16()
            topics[cid] = c.str()
            encodings[cid] = c.str()
        elif opcode == 0x08:  # Chunk Index
            c.take(16)  # message start and end time
            start, length = c.u64(), c.u64()
            offsets, end = {}, c.u32() + c.at
            while c.at < end:
                cid = c.u16()
                offsets[cid] = c.u64()
            index_length, compression = c.u64(), c.str()
            c.take(8)  # compressed size
            chunk_indexes.append(_ChunkIndex(start, length, offsets, index_length, compression,
                                             c.u64()))
        elif opcode == 0x0D:  # Metadata Index: offset, length, name
            metadata_at.append(c.u64())
            c.take(8)
            names.append(c.str())
        elif opcode == 0x0A:  # Attachment Index: offset, length, log and create time, size, name
            at = c.u64()
            c.take(32)
            attachments_at[c.str()] = at
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise LogError(f"the log has {names.count(twice[0])} metadata records named "
                       f"{twice[0]!r}: a slung log has one")
    return _Summary(topics, chunk_indexes, metadata_at, attachments_at, tuple(names),
                    encodings=encodings, schemas=schemas)


def _stream_file(stream: BinaryIO, messages: bool = True
                 ) -> tuple[_Summary, dict[str, dict[str, str]]]:
    """Everything read_run needs, by reading the file's records from the start (mcap's
    StreamReader: chunks of any compression, CRCs checked): for a valid MCAP file whose summary
    lacks what the indexed path needs (no summary, no metadata or channel records in it).
    messages: keep the messages of READ_TOPICS (read_run), else only metadata, attachments and
    channels (read_metadata, read_attachment)."""
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    _check_record_heads(stream)
    topics: dict[int, str] = {}
    encodings: dict[int, str] = {}
    schemas: dict[str, bytes] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    raw: dict[int, tuple[list[int], list[bytes]]] = {}
    stream.seek(0)
    with _Wrapped("corrupt MCAP file"):
        for record in StreamReader(stream, validate_crcs=True).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
                encodings[record.id] = record.message_encoding
            elif isinstance(record, Schema):
                schemas[record.name] = bytes(record.data)
            elif isinstance(record, Message) and messages:
                times, datas = raw.setdefault(record.channel_id, ([], []))
                times.append(record.log_time)
                datas.append(record.data)
            elif isinstance(record, Metadata):
                if record.name in metadata:
                    raise LogError(f"the log has two metadata records named {record.name!r}: "
                                   "a slung log has one")
                metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Attachment):
                attachments[record.name] = bytes(record.data)
    messages: dict[str, tuple[list[int], list[bytes]]] = {}
    for cid, (times, datas) in raw.items():
        if cid not in topics:
            raise LogError(f"corrupt MCAP file: messages of channel {cid}, which has no "
                           "Channel record")
        if topics[cid] in KEPT_TOPICS:
            got = messages.setdefault(topics[cid], ([], []))
            got[0].extend(times)
            got[1].extend(datas)
    return _Summary(topics, [], [], {}, tuple(metadata), attachments, messages, encodings,
                    schemas), metadata


def _check_record_heads(stream: BinaryIO) -> None:
    """Walk the data section's record heads (opcode, length) before a record-by-record read:
    a file of zeros, or one whose records run past its end, is refused at once instead of being
    parsed for seconds. Only the heads are read: a few hundred seeks for a long log."""
    size = stream.seek(0, 2)
    at = 8
    while at < size - 8:
        stream.seek(at)
        head = stream.read(9)
        if len(head) < 9:
            break
        opcode, length = head[0], struct.unpack_from("<Q", head, 1)[0]
        if opcode == 0x02:  # the footer
            return
        if not 0x01 <= opcode <= 0x10 or at + 9 + length > size:
            raise LogError(f"corrupt MCAP file: no valid record at byte {at} (opcode "
                           f"{opcode:#04x}, length {length})")
        at += 9 + length
    raise LogError("truncated or corrupt MCAP file: its records do not end at its footer")


def _record_at(stream: BinaryIO, at: int, opcode: int) -> _Cursor:
    """The body of the record of `opcode` at byte `at`."""
    stream.seek(at)
    head = stream.read(9)
    if len(head) != 9 or head[0] != opcode:
        raise LogError(f"corrupt MCAP file: no record of opcode {opcode:#04x} at byte {at}")
    (length,) = struct.unpack_from("<Q", head, 1)
    if length > MAX_METADATA_BYTES:
        raise LogError(f"corrupt MCAP file: the record at byte {at} declares {length} bytes")
    body = stream.read(length)
    if len(body) != length:
        raise LogError(f"corrupt MCAP file: the record at byte {at} runs past the end")
    return _Cursor(body)


def _open(stream: BinaryIO, messages: bool = False
          ) -> tuple[BinaryIO, _Summary, dict[str, dict[str, str]]]:
    """Check magic, footer and summary CRC; the summary and every metadata record (read by
    streaming through the file where the summary lacks them, the messages too if asked)."""
    if not stream.seekable():
        import io

        stream = io.BytesIO(stream.read())
    stream.seek(0)
    if stream.read(8) != MAGIC:
        raise LogError("not an MCAP file (it does not start with the MCAP magic bytes)")
    size = stream.seek(0, 2)
    footer_len = 1 + 8 + 20
    if size < 8 + footer_len + 8:
        raise LogError("truncated MCAP file: it ends before its footer (was it written fully?)")
    stream.seek(size - 8 - footer_len)
    tail = stream.read(footer_len + 8)
    if tail[-8:] != MAGIC or tail[0] != 0x02:
        raise LogError("truncated or corrupt MCAP file: no footer at its end (written fully?)")
    summary_start, _, summary_crc = struct.unpack("<QQI", tail[9:29])
    if summary_start > size - 8 - footer_len:
        raise LogError("corrupt MCAP file: its footer points past the end of the file")
    if summary_start == 0:  # valid, but nothing indexed: read the records one by one
        summary, metadata = _stream_file(stream, messages)
        return stream, summary, _slung_metadata(metadata)
    if size - summary_start > MAX_METADATA_BYTES * 4:
        raise LogError(f"corrupt MCAP file: its summary would be {size - summary_start} bytes "
                       "(a slung log's is a few kB)")
    stream.seek(summary_start)
    covered = stream.read(size - 8 - 4 - summary_start)  # summary, footer up to its CRC
    if summary_crc and zlib.crc32(covered) != summary_crc:
        raise LogError("corrupt MCAP file: the summary section fails its CRC check")
    with _Wrapped("corrupt MCAP file"):
        summary = _parse_summary(covered[: size - 8 - footer_len - summary_start])
        if not {"slung.run", "slung.scene"} <= set(summary.metadata_names) \
                or not {"mission.yaml", "mission.json"} <= set(summary.attachments_at) \
                or not summary.topics:
            # a summary without Metadata Index, Attachment Index or Channel records (mcap's
            # Writer with index_types or repeat_channels off): all of it is in the data section
            summary, metadata = _stream_file(stream, messages)
            return stream, summary, _slung_metadata(metadata)
        metadata = {}
        for at in summary.metadata_at:
            record = _record_at(stream, at, 0x0C)  # Metadata: name, map
            name = record.str()
            metadata[name] = record.str_map()
    return stream, summary, _slung_metadata(metadata)


def _slung_metadata(metadata: dict[str, dict[str, str]]) -> dict[str, dict[str, str]]:
    if "slung.run" not in metadata:
        raise LogError("not a slung run log: the MCAP file has no 'slung.run' metadata")
    return metadata


def _attachment(stream: BinaryIO, summary: _Summary, name: str) -> bytes | None:
    """The data of attachment `name` (its CRC checked), None if there is none."""
    if summary.attachments is not None:
        return summary.attachments.get(name)
    if name not in summary.attachments_at:
        return None
    record = _record_at(stream, summary.attachments_at[name], 0x09)
    record.take(16)  # log and create time
    record.str()  # name
    record.str()  # media type
    data = record.take(record.u64())
    (crc,) = struct.unpack("<I", record.take(4))
    if crc and zlib.crc32(record.data[: record.at - 4]) != crc:
        raise LogError(f"corrupt MCAP file: the attachment {name!r} fails its CRC check")
    return data


def read_metadata(stream: BinaryIO) -> dict[str, str]:
    """The `slung.run` metadata of a log (version, mission, integrator, dt, status, ...)."""
    return _open(stream)[2]["slung.run"]


def read_attachment(stream: BinaryIO, name: str) -> bytes:
    """The bytes of the attachment called `name` ("mission.yaml" or "mission.json")."""
    stream, summary, _ = _open(stream)
    with _Wrapped("corrupt MCAP file"):
        data = _attachment(stream, summary, name)
    if data is None:
        raise LogError(f"the log has no attachment {name!r}")
    return data


def read_text_attachment(stream: BinaryIO, name: str) -> str:
    """The attachment called `name` as text: LogError unless it is there and valid UTF-8."""
    return _text(name, read_attachment(stream, name))


def _text(name: str, data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise LogError(f"the attachment {name!r} is not UTF-8 text (byte {error.start} is "
                       f"{data[error.start]:#04x})") from None
