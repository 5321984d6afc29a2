"""The log reader: a log gives back its run exactly; logs of other writers and layouts, of
format 2, without indexes; damaged, truncated, tampered and hostile logs are one-line LogErrors,
never a different run."""

from __future__ import annotations

import dataclasses
import io
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from reader_logs import rewrite

from slungcli import load_mission, simulate
from slungcli.log.fields import FIELDS
from slungcli.log.reader import read_run
from slungcli.log.reader_summary import read_metadata, read_text_attachment
from slungcli.log.schemas import LogError

REPO = Path(__file__).resolve().parents[1]
LOGS = REPO / "tests" / "logs"


def _short(mission, seconds: float):
    return dataclasses.replace(mission, sim=dataclasses.replace(mission.sim,
                                                                duration_s=seconds))


@pytest.fixture(scope="module")
def run():
    mission = _short(load_mission(REPO / "slungcli" / "missions" / "slack-snap.yaml"), 3.0)
    return simulate(mission)


@pytest.fixture(scope="module")
def data(run) -> bytes:
    return run.log_bytes()


def _same(a, b) -> None:
    for name in ("time_s", "phase_index", *(f.attr for f in FIELDS)):
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.shape == y.shape and np.array_equal(
            np.ascontiguousarray(x).view(np.uint8), np.ascontiguousarray(y).view(np.uint8)), name
    assert a.phase_names == b.phase_names
    assert a.events == b.events
    assert a.metadata == b.metadata
    assert (a.mission_yaml, a.mission_json) == (b.mission_yaml, b.mission_json)
    assert a.cable_length_m == b.cable_length_m
    assert np.array_equal(a.reference_path_m, b.reference_path_m)


@pytest.mark.fallback
def test_a_log_gives_back_its_run(run, data: bytes) -> None:
    _same(read_run(io.BytesIO(data)), run.record)
    assert read_metadata(io.BytesIO(data)) == run.record.metadata
    assert read_text_attachment(io.BytesIO(data), "mission.yaml") == run.record.mission_yaml


def test_topics_subset(run, data: bytes) -> None:
    events_only = read_run(io.BytesIO(data), topics=["/events"])
    assert events_only.n_samples == 0 and events_only.events == run.record.events
    with pytest.raises(LogError, match="no topic /load"):
        read_run(io.BytesIO(data), topics=["/load"])


def _protobuf_class(data: bytes):
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data)).get_summary()
    schema = next(s for s in summary.schemas.values() if s.name == "slung.Sample")
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("slung.Sample"))


def test_another_writer_and_the_librarys_layout_give_the_same_run(run, data: bytes) -> None:
    """mcap's Writer, small chunks, and each /sample message as the protobuf library writes it
    (zeros left out): the same run."""
    cls = _protobuf_class(data)

    def library(topic: str, sequence: int, log_time: int, body: bytes):
        if topic == "/sample":
            return log_time, cls.FromString(body).SerializeToString()
        return log_time, body

    again = rewrite(data, library)
    assert again != data
    _same(read_run(io.BytesIO(again)), run.record)


def test_a_log_without_chunk_indexes_or_chunks_is_read(run, data: bytes) -> None:
    from mcap.writer import IndexType

    for options in ({"index_types": IndexType.NONE}, {"use_chunking": False},
                    {"use_summary_offsets": False, "repeat_channels": False,
                     "repeat_schemas": False}):
        _same(read_run(io.BytesIO(rewrite(data, **options))), run.record)


def test_a_changed_number_is_read_as_changed(run, data: bytes) -> None:
    """The reader reads what the file says (a test of the test above: it can fail)."""
    cls = _protobuf_class(data)

    def change(topic: str, sequence: int, log_time: int, body: bytes):
        if topic == "/sample" and sequence == 5:
            message = cls.FromString(body)
            message.cable.tension_n = 123.0
            return log_time, message.SerializeToString()
        return log_time, body

    record = read_run(io.BytesIO(rewrite(data, change)))
    assert record.tension_n[5] == 123.0 and record.tension_n[4] == run.record.tension_n[4]


def test_a_timestamp_that_is_not_the_log_time_is_refused(data: bytes) -> None:
    cls = _protobuf_class(data)

    def shift(topic: str, sequence: int, log_time: int, body: bytes):
        if topic == "/sample" and sequence == 3:
            message = cls.FromString(body)
            message.timestamp.nanos += 1
            return log_time, message.SerializeToString()
        return log_time, body

    with pytest.raises(LogError, match="timestamp"):
        read_run(io.BytesIO(rewrite(data, shift)))


def test_times_that_jump_or_go_back_are_refused(data: bytes) -> None:
    cls = _protobuf_class(data)

    def drop(topic: str, sequence: int, log_time: int, body: bytes):
        return None if topic == "/sample" and sequence == 50 else (log_time, body)

    with pytest.raises(LogError, match="jump"):
        read_run(io.BytesIO(rewrite(data, drop)))
    del cls


@pytest.mark.parametrize("name", ["format2-scenario2", "format2-slack-snap"])
def test_format_2_logs_are_read_through_the_plain_path(name: str) -> None:
    """A stored format-2 (JSON) log: read with a note, and its run, written again in format 3
    and read back, gives the same metrics (the plain path reads what the fast path would);
    test_format_2_export_... checks the values against the old reader's export."""
    from slungcli.api.analyses import evaluate_record
    from slungcli.log.writer import encode_run

    notes: list[str] = []
    record = read_run((LOGS / f"{name}.mcap").open("rb"), notes=notes)
    assert record.n_samples == 151 and notes and "format-2" in notes[0]
    again = read_run(io.BytesIO(encode_run(record)))
    assert evaluate_record(record, "2").metrics == evaluate_record(again, "3").metrics


def test_format_2_export_has_the_columns_and_values_of_before() -> None:
    import csv

    from slungcli.log.export import export_columns

    columns = export_columns(LOGS / "format2-scenario2.mcap")
    with (LOGS / "format2-scenario2.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == columns["time_s"].shape[0]
    for name in rows[0]:
        if name == "reference.phase":
            assert list(columns[name]) == [r[name] for r in rows]
        else:
            assert np.array_equal(columns[name], [float(r[name]) for r in rows]), name


# ------------------------------------------------------------------------ hostile logs

def test_not_mcap_truncated_and_empty() -> None:
    with pytest.raises(LogError, match="not an MCAP file"):
        read_run(io.BytesIO(b"hello world, this is not a log at all" * 3))
    with pytest.raises(LogError):
        read_run(io.BytesIO(b""))


def test_every_truncation_is_a_log_error(data: bytes) -> None:
    for cut in np.linspace(8, len(data) - 1, 40).astype(int):
        with pytest.raises(LogError):
            read_run(io.BytesIO(data[:cut]))


def test_a_flipped_byte_is_a_log_error_or_the_same_run(run, data: bytes) -> None:
    """A byte changed anywhere in a chunk, an index or the summary: the reader refuses the
    file, or reads exactly the run (a byte it does not use); never a different run."""
    rng = np.random.default_rng(7)
    refused = 0
    for at in rng.integers(8, len(data) - 8, 120):
        flipped = bytearray(data)
        flipped[at] ^= 0x5A
        try:
            record = read_run(io.BytesIO(bytes(flipped)))
        except LogError:
            refused += 1
            continue
        for f in FIELDS:
            assert np.array_equal(np.asarray(getattr(record, f.attr)),
                                  np.asarray(getattr(run.record, f.attr))), (at, f.attr)
    assert refused > 60


def _chunk_bomb(data: bytes, declared: int) -> bytes:
    """The log with its first chunk declaring `declared` uncompressed bytes."""
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data)).get_summary()
    first = min(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    out = bytearray(data)
    struct.pack_into("<Q", out, first.chunk_start_offset + 9 + 16, declared)
    return bytes(out)


def test_a_decompression_bomb_is_refused_at_once(data: bytes) -> None:
    start = time.perf_counter()
    with pytest.raises(LogError, match="declares"):
        read_run(io.BytesIO(_chunk_bomb(data, 1 << 33)))
    assert time.perf_counter() - start < 1.0


def _rewritten(data: bytes, sample_encoding: str | None = None,
               second_run_record: dict | None = None) -> bytes:
    """The log written again by mcap's Writer, /sample's channel in another message encoding
    or a second `slung.run` metadata record after the first."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    out = io.BytesIO()
    writer = Writer(out)
    writer.start()
    ids = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        sid = writer.register_schema(schema.name, schema.encoding, schema.data)
        encoding = sample_encoding if sample_encoding and channel.topic == "/sample" \
            else channel.message_encoding
        ids[channel.id] = writer.register_channel(channel.topic, encoding, sid)
    for _, channel, m in reader.iter_messages():
        writer.add_message(ids[channel.id], m.log_time, m.data, m.log_time, m.sequence)
    for meta in reader.iter_metadata():
        writer.add_metadata(meta.name, dict(meta.metadata))
        if meta.name == "slung.run" and second_run_record is not None:
            writer.add_metadata(meta.name, {**meta.metadata, **second_run_record})
    for a in reader.iter_attachments():
        writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
    writer.finish()
    return out.getvalue()


def test_two_run_records_are_refused(data: bytes) -> None:
    """A second `slung.run` record (a diverged run's, then one saying ok) is not read as
    either: refused."""
    with pytest.raises(LogError, match=r"metadata records named 'slung\.run'"):
        read_run(io.BytesIO(_rewritten(data, second_run_record={"status": "ok"})))


def test_a_channel_in_another_encoding_is_refused(data: bytes) -> None:
    with pytest.raises(LogError, match="cbor"):
        read_run(io.BytesIO(_rewritten(data, sample_encoding="cbor")))


def test_a_bad_cable_length_or_scene_value_is_refused(data: bytes) -> None:
    for key, value in (("cable_length_m", "NaN"), ("cable_length_m", "-1"),
                       ("phase_names", "{}"), ("features", '["rockets"]'),
                       ("reference_path_m", "[[1, 2]]")):
        changed = rewrite(data, metadata=lambda name, values, key=key, value=value: {
            **values, key: value} if name == "slung.scene" else values)
        with pytest.raises(LogError, match=key):
            read_run(io.BytesIO(changed))


def test_a_large_file_of_zeros_with_a_footer_is_refused_at_once(tmp_path: Path) -> None:
    """Issue 16, 11: the MCAP magic, then 200 MB of zeros (sparse), then a footer without a
    summary: refused from the record heads in well under a second, not parsed for minutes."""
    magic = b"\x89MCAP0\r\n"
    path = tmp_path / "zeros.mcap"
    with path.open("wb") as handle:
        handle.write(magic + struct.pack("<BQII", 0x01, 8, 0, 0))
        handle.truncate(8 + 17 + 200_000_000)
        handle.seek(0, 2)
        handle.write(struct.pack("<BQQQI", 0x02, 20, 0, 0, 0) + magic)
    start = time.perf_counter()
    with pytest.raises(LogError, match="corrupt"), path.open("rb") as handle:
        read_run(handle)
    assert time.perf_counter() - start < 1.0


def test_a_device_or_fifo_is_not_a_log(tmp_path: Path) -> None:
    """Issue 16, 25: /dev/zero was 'empty file'; a FIFO would block the reader."""
    import os

    from slungcli.api.runs import read_record

    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    for path in (Path("/dev/zero"), fifo):
        with pytest.raises(LogError, match="not a regular file"):
            read_record(path)
