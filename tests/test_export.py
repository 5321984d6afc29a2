"""`slung export` and slungcli.log.export: a log's samples as a CSV / Parquet table.

The expected values come from the log read independently: mcap's reader and json (the text of
each message), and `read_run`'s arrays (the project's own reader, compiled scanner); the
expected column names from walking the decoded messages here. Hostile logs are real slung logs
rewritten with mcap's Writer and one thing broken.
"""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from slungcli.log import export, export_formats
from slungcli.log.reader import read_run
from slungcli.log.reader_summary import read_attachment
from slungcli.log.schemas import EPOCH_NS, LogError

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def log3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real `slung sim` log: scenario 3, 3 s (301 samples, the path phase)."""
    path = tmp_path_factory.mktemp("export") / "s3.mcap"
    subprocess.run([sys.executable, "-m", "slungcli", "sim", "--scenario", "3", "--duration",
                    "3", "-q", "-o", str(path)], check=True, cwd=REPO, capture_output=True)
    return path


@pytest.fixture(scope="session")
def log2(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Scenario 2 (a hover target), 12 s: its phase changes during the run."""
    path = tmp_path_factory.mktemp("export") / "s2.mcap"
    subprocess.run([sys.executable, "-m", "slungcli", "sim", "--scenario", "2", "--duration",
                    "12", "-q", "-o", str(path)], check=True, cwd=REPO, capture_output=True)
    return path


def read_json(path: Path) -> tuple[list[str], dict[str, list[tuple[int, dict]]]]:
    """Independent reading: (topics in channel order, topic -> [(log_time, message)])."""
    with path.open("rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        topics = [summary.channels[c].topic for c in sorted(summary.channels)]
        out: dict[str, list] = {t: [] for t in topics}
        for _, channel, message in reader.iter_messages():
            out[channel.topic].append((message.log_time, json.loads(message.data)))
    return topics, out


def leaves(value: Any, prefix: str) -> list[str]:
    out = []
    for key, item in value.items():
        if isinstance(item, dict):
            out += leaves(item, f"{prefix}.{key}")
        else:
            out.append(f"{prefix}.{key}")
    return out


# --------------------------------------------------------------------------- the columns


def test_column_names_come_from_the_log(log3: Path) -> None:
    topics, messages = read_json(log3)
    sample = [t for t in topics if t not in ("/tf", "/events") and not t.startswith("/scene")]
    assert sample[:5] == ["/load", "/cable", "/quad", "/control", "/reference"]
    expected = ["time_s"]
    for topic in sample:
        first = dict(messages[topic][0][1])
        first.pop("timestamp")
        expected += leaves(first, topic[1:])
    columns = export.export_columns(log3)
    assert list(columns) == expected
    for name in ("load.position.x", "cable.tension_n", "cable.direction.x",
                 "quad.orientation.w", "reference.phase", "control.thrust_n"):
        assert name in columns
    assert not [n for n in columns if "timestamp" in n or n.startswith(("scene", "tf", "events"))]


def test_values_equal_the_message_text(log3: Path) -> None:
    """Each column equals json's reading of every message (exact), time_s the sim time."""
    _, messages = read_json(log3)
    columns = export.export_columns(log3)
    n = len(messages["/load"])
    assert n == 301 and all(col.shape == (n,) for col in columns.values())
    log_ns = [t for t, _ in messages["/load"]]
    assert columns["time_s"].tolist() == [(t - EPOCH_NS) / 1e9 for t in log_ns]
    assert columns["time_s"][100] == 1.0  # 100 Hz log: sample 100 at exactly 1 s
    assert columns["time_s"][-1] == 3.0
    checks = {"cable.tension_n": ("/cable", ("tension_n",)),
              "quad.orientation.w": ("/quad", ("orientation", "w")),
              "load.velocity.z": ("/load", ("velocity", "z")),
              "control.torque.y": ("/control", ("torque", "y")),
              "reference.phase": ("/reference", ("phase",))}
    for name, (topic, path) in checks.items():
        values = []
        for _, message in messages[topic]:
            for key in path:
                message = message[key]
            values.append(message)
        assert columns[name].tolist() == values, name
    assert columns["cable.tension_n"].dtype == np.float64
    assert set(columns["reference.phase"].tolist()) == {"tracking"}
    # every topic's timestamp is the log time (what time_s is made of)
    for topic in ("/load", "/cable", "/quad", "/control", "/reference"):
        stamps = [m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"]
                  for _, m in messages[topic]]
        assert stamps == log_ns


def test_values_equal_read_run_arrays(log2: Path) -> None:
    """The project's reader (compiled scanner) and the export agree exactly."""
    with log2.open("rb") as handle:
        record = read_run(handle)
    columns = export.export_columns(log2)
    assert np.array_equal(columns["time_s"], record.time_s)
    pairs = {"load.position": record.load_position_m, "load.velocity": record.load_velocity_mps,
             "cable.direction": record.cable_direction, "quad.body_rate": record.body_rate_radps,
             "control.saturated_force": record.saturated_force_n,
             "reference.acceleration": record.reference_acceleration_mps2}
    for prefix, array in pairs.items():
        for k, axis in enumerate("xyz"):
            assert np.array_equal(columns[f"{prefix}.{axis}"], array[:, k]), (prefix, axis)
    for k, axis in enumerate("wxyz"):  # RunRecord is scalar-first
        assert np.array_equal(columns[f"quad.orientation.{axis}"],
                              record.quad_orientation[:, k])
    assert np.array_equal(columns["cable.tension_n"], record.tension_n)
    assert np.array_equal(columns["quad.tilt_deg"], record.tilt_deg)
    assert np.array_equal(columns["control.thrust_n"], record.thrust_n)
    phases = [record.phase_names[k] for k in record.phase_index]
    assert columns["reference.phase"].tolist() == phases
    assert len(set(phases)) >= 2  # scenario 2 changes phase: the strings are really per row


def test_topics_select_in_the_order_given(log3: Path) -> None:
    columns = export.export_columns(log3, ["/cable", "/load"])
    names = list(columns)
    assert names[0] == "time_s"
    assert all(n.startswith("cable.") for n in names[1:9])
    assert {n.split(".")[0] for n in names[1:]} == {"cable", "load"}
    assert names.index("cable.tension_n") < names.index("load.position.x")
    full = export.export_columns(log3)
    for name in names:
        assert np.array_equal(columns[name], full[name])


def test_streams_and_in_memory_runs(log3: Path) -> None:
    """A stream (seekable or not) reads like the path; an in-memory run gives the columns of
    its log (what the future Run.to_pandas() uses)."""
    columns = export.export_columns(log3)

    class Pipe(io.RawIOBase):  # a stream that cannot seek, like stdin
        def __init__(self, data: bytes) -> None:
            self.inner = io.BytesIO(data)

        def readable(self) -> bool:
            return True

        def readinto(self, buffer: Any) -> int:
            return self.inner.readinto(buffer)

    for stream in (io.BytesIO(log3.read_bytes()), Pipe(log3.read_bytes())):
        got = export.export_columns(stream)
        assert list(got) == list(columns)
        assert all(got[n].tolist() == columns[n].tolist() for n in columns)
    # the log's own mission, flown again in memory
    from slungcli.mission import mission_from_dict
    from slungcli.sim.closed_loop import run_loop

    with log3.open("rb") as handle:
        stored = json.loads(read_attachment(handle, "mission.json"))
    record = run_loop(mission_from_dict(stored, "stored mission")).record
    got = export.record_columns(record)
    assert list(got) == list(columns)
    assert all(got[n].tolist() == columns[n].tolist() for n in columns)


def test_to_pandas(log3: Path) -> None:
    pandas = pytest.importorskip("pandas")
    columns = export.export_columns(log3)
    frame = export_formats.to_pandas(columns)
    assert isinstance(frame, pandas.DataFrame)
    assert list(frame.columns) == list(columns)
    assert frame.shape == (301, len(columns))
    assert frame["cable.tension_n"].dtype == np.float64
    assert np.array_equal(frame["load.position.y"].to_numpy(), columns["load.position.y"])
    assert frame["reference.phase"].tolist() == columns["reference.phase"].tolist()


def test_to_pandas_without_pandas(monkeypatch: pytest.MonkeyPatch, log3: Path) -> None:
    columns = export.export_columns(log3, ["/cable"])
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` raises ImportError
    with pytest.raises(ImportError, match=r'pip install "slungcli\[pandas\]"'):
        export_formats.to_pandas(columns)


# ------------------------------------------------------------------------------- the files


def test_csv_reads_back_exactly(call_slung, log3: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.csv"
    code, stdout, err = call_slung("export", log3, "-o", out)
    assert code == 0, err
    assert stdout == ""
    assert err.strip() == f"wrote {out} (301 rows, {len(export.export_columns(log3))} columns, " \
        f"{out.stat().st_size / 1e6:.2f} MB)"
    data = out.read_bytes()
    assert b"\r" not in data and data.endswith(b"\n") and not data.startswith(b"#")
    columns = export.export_columns(log3)
    rows = list(csv.reader(io.StringIO(data.decode())))
    assert rows[0] == list(columns)
    assert len(rows) == 1 + 301
    for k, name in enumerate(rows[0]):
        cells = [row[k] for row in rows[1:]]
        if name == "reference.phase":
            assert cells == columns[name].tolist()
        else:
            assert [float(c) for c in cells] == columns[name].tolist(), name
    # the same log gives the same bytes
    again = tmp_path / "again.csv"
    assert call_slung("export", log3, "-o", again)[0] == 0
    assert again.read_bytes() == data


def test_csv_reads_in_pandas(call_slung, log3: Path, tmp_path: Path) -> None:
    pandas = pytest.importorskip("pandas")
    out = tmp_path / "run.csv"
    assert call_slung("export", log3, "-o", out)[0] == 0
    frame = pandas.read_csv(out)  # pandas >= 3 parses floats round-trip exactly
    columns = export.export_columns(log3)
    assert list(frame.columns) == list(columns)
    for name, column in columns.items():
        assert frame[name].tolist() == column.tolist(), name


def test_parquet_same_values(call_slung, log3: Path, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    import pyarrow as pa

    out = tmp_path / "run.parquet"
    code, _, err = call_slung("export", log3, "-o", out, "--topics", "/load,/reference")
    assert code == 0, err
    table = pq.read_table(out)
    columns = export.export_columns(log3, ["/load", "/reference"])
    assert table.column_names == list(columns)
    for name, column in columns.items():
        expected_type = pa.string() if name == "reference.phase" else pa.float64()
        assert table.schema.field(name).type == expected_type, name
        assert table.column(name).to_pylist() == column.tolist(), name
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]


def test_write_parquet_api(log3: Path, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    columns = export.export_columns(log3, ["/cable"])
    out = tmp_path / "cable.parquet"
    export_formats.write_parquet(columns, out)
    table = pq.read_table(out)
    assert table.column("cable.tension_n").to_pylist() == columns["cable.tension_n"].tolist()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cable.parquet"]


def test_parquet_without_pyarrow(call_slung, monkeypatch: pytest.MonkeyPatch, log3: Path,
                                 tmp_path: Path) -> None:
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    out = tmp_path / "run.parquet"
    code, _, err = call_slung("export", log3, "-o", out)
    assert code == 2
    assert err.strip().splitlines() == [
        'slung: error: Parquet output needs the pyarrow package: pip install "slungcli[parquet]"']
    assert list(tmp_path.iterdir()) == []
    # CSV needs nothing of it
    assert call_slung("export", log3, "-o", tmp_path / "run.csv")[0] == 0


def test_real_commands(run_slung, log3: Path, tmp_path: Path) -> None:
    """Through a real process: the default output name (the log's stem, here), --topics."""
    code, _, err = run_slung("export", log3, cwd=tmp_path)
    assert code == 0, err
    written = tmp_path / "s3.csv"
    assert err.startswith("wrote s3.csv (301 rows, ")
    header = written.read_text().splitlines()[0].split(",")
    assert header == list(export.export_columns(log3))
    code, _, err = run_slung("export", log3, "--topics", "cable", "-o", "c.parquet",
                             cwd=tmp_path)
    assert code == 0, err
    code, _, err = run_slung("export", log3, "--topics", "/load,/nothing", "-o", "x.csv",
                             cwd=tmp_path)
    assert code == 2
    assert err.strip() == (f"slung: error: {log3}: topic /nothing is not in the log (the log's "
                           "sample topics: /load, /cable, /quad, /control, /reference)")


# ------------------------------------------------------------------------------ bad input


def one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("slung: error: "), err
    return lines[0]


def rewrite(source: Path, target: Path,
            edit: Callable[[str, int, int, bytes], tuple[int, bytes] | None] | None = None,
            extra: list[tuple[str, dict, list[tuple[int, dict]]]] = ()) -> Path:
    """Copy a log with mcap's Writer: messages through `edit(topic, index, log_time, data)`
    -> (log_time, data) or None (dropped); schemas, metadata and attachments kept; `extra`
    topics (name, schema, [(log_time, message)]) added."""
    with source.open("rb") as handle, target.open("wb") as out:
        reader = make_reader(handle)
        summary = reader.get_summary()
        writer = Writer(out)
        writer.start(profile="", library="test")
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data)
                      for sid, s in summary.schemas.items()}
        channel_ids = {cid: writer.register_channel(c.topic, c.message_encoding,
                                                    schema_ids[c.schema_id], c.metadata)
                       for cid, c in sorted(summary.channels.items())}
        extra_ids = []
        for name, schema, _ in extra:
            sid = writer.register_schema(name, "jsonschema", json.dumps(schema).encode())
            extra_ids.append(writer.register_channel(name, "json", sid))
        counts: dict[str, int] = {}
        for _, channel, message in reader.iter_messages():
            k = counts.get(channel.topic, 0)
            counts[channel.topic] = k + 1
            got = (message.log_time, message.data)
            if edit is not None:
                got = edit(channel.topic, k, message.log_time, message.data)
            if got is not None:
                writer.add_message(channel_ids[channel.id], got[0], got[1], got[0])
        for cid, (_, _, messages) in zip(extra_ids, extra, strict=True):
            for t, m in messages:
                writer.add_message(cid, t, json.dumps(m).encode(), t)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, record.metadata)
        for a in reader.iter_attachments():
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        writer.finish()
    return target


def replacing(topic: str, index: int, old: bytes, new: bytes):
    def edit(t: str, k: int, log_time: int, data: bytes):
        if t == topic and k == index:
            assert old in data, data
            data = data.replace(old, new, 1)
        return log_time, data
    return edit


def tension_edit(value: bytes, index: int = 3):
    """/cable message `index`: tension_n set to the raw JSON `value`."""
    def edit(t: str, k: int, log_time: int, data: bytes):
        if t == "/cable" and k == index:
            message = json.loads(data)
            message["tension_n"] = "@"
            data = json.dumps(message).encode().replace(b'"@"', value)
        return log_time, data
    return edit


def test_copy_is_read_like_the_original(log3: Path, tmp_path: Path) -> None:
    """The rewriting helper itself changes nothing that export sees."""
    copy = rewrite(log3, tmp_path / "copy.mcap")
    a, b = export.export_columns(log3), export.export_columns(copy)
    assert list(a) == list(b)
    assert all(np.array_equal(a[n], b[n]) for n in a if n != "reference.phase")


@pytest.mark.parametrize(("value", "said"), [
    (b'"5"', 'is the string "5", not a finite number'),
    (b"null", "is null, not a finite number"),
    (b"true", "is true, not a finite number"),
    (b"NaN", "is the number NaN, not a finite number"),
    (b"1e999", "is the number Infinity, not a finite number"),
    (b"-Infinity", "is the number -Infinity, not a finite number"),
    (b"[1]", "is an array, not a finite number"),
    (b"123456789012345678901234567890", "beyond the float64 exact range"),
])
def test_bad_numbers(call_slung, log3: Path, tmp_path: Path, value: bytes, said: str) -> None:
    bad = rewrite(log3, tmp_path / "bad.mcap", tension_edit(value))
    code, _, err = call_slung("export", bad, "-o", tmp_path / "x.csv")
    assert code == 2
    line = one_line_error(err)
    assert line.startswith(f"slung: error: {bad}: /cable: tension_n at t = 0.03 s "), line
    assert said in line
    assert not (tmp_path / "x.csv").exists()


def test_a_string_in_every_message_where_the_schema_says_number(call_slung, log3, tmp_path):
    def edit(t: str, k: int, log_time: int, data: bytes):
        if t == "/quad":
            message = json.loads(data)
            message["tilt_deg"] = str(message["tilt_deg"])
            data = json.dumps(message).encode()
        return log_time, data
    bad = rewrite(log3, tmp_path / "bad.mcap", edit)
    code, _, err = call_slung("export", bad, "-o", tmp_path / "x.csv")
    assert code == 2
    assert "/quad: tilt_deg at t = 0.0 s is the string" in one_line_error(err)


def test_a_bad_vector_component(call_slung, log3, tmp_path):
    bad = rewrite(log3, tmp_path / "bad.mcap",
                  replacing("/load", 7, b'"velocity":{"x":', b'"velocity":{"x":false,"q":'))
    code, _, err = call_slung("export", bad, "-o", tmp_path / "x.csv")
    assert code == 2
    line = one_line_error(err)
    assert "/load: " in line and "t = 0.07 s" in line, line


@pytest.mark.parametrize(("old", "new", "said"), [
    (b'"swing_angle_deg":', b'"swing_angle_degrees":', "lacks the field swing_angle_deg"),
    (b'"direction":{', b'"direction":{"w":0,', "direction at t = 0.05 s has other fields"),
    (b'"tension_n":', b'"extra_n":1,"tension_n":', "the message at t = 0.05 s has other"),
])
def test_fields_differing_from_the_first_message(call_slung, log3, tmp_path, old, new, said):
    bad = rewrite(log3, tmp_path / "bad.mcap", replacing("/cable", 5, old, new))
    code, _, err = call_slung("export", bad, "-o", tmp_path / "x.csv")
    assert code == 2
    line = one_line_error(err)
    assert line.startswith(f"slung: error: {bad}: /cable: ")
    assert said in line, line


def test_sample_times_that_differ_across_topics(call_slung, log3, tmp_path):
    def shifted(t: str, k: int, log_time: int, data: bytes):
        if t == "/quad" and k == 10:  # moved by 1 ns, its timestamp with it
            log_time += 1
            message = json.loads(data)
            message["timestamp"]["nsec"] += 1
            data = json.dumps(message).encode()
        return log_time, data
    bad = rewrite(log3, tmp_path / "shift.mcap", shifted)
    code, _, err = call_slung("export", bad, "-o", tmp_path / "x.csv")
    assert code == 2
    assert one_line_error(err) == (
        f"slung: error: {bad}: sample times differ across topics: /quad's message 10 is at "
        "t = 0.100000001 s, /load's at t = 0.1 s")
    # only /quad and /control: no /load to differ from -> fine
    assert call_slung("export", bad, "--topics", "/cable,/control", "-o",
                      tmp_path / "y.csv")[0] == 0

    dropped = rewrite(log3, tmp_path / "drop.mcap",
                      lambda t, k, lt, d: None if (t, k) == ("/control", 300) else (lt, d))
    code, _, err = call_slung("export", dropped, "-o", tmp_path / "x.csv")
    assert code == 2
    assert "sample times differ across topics: /control has 300 messages, /load 301" in \
        one_line_error(err)


def test_timestamp_not_the_log_time_and_repeated_times(call_slung, log3, tmp_path):
    bad = rewrite(log3, tmp_path / "stamp.mcap",
                  replacing("/load", 2, b'"nsec":20000000', b'"nsec":20000001'))
    code, _, err = call_slung("export", bad, "-o", tmp_path / "x.csv")
    assert code == 2
    assert "/load: the message at t = 0.02 s has the timestamp 1767225600.020000001 s, not " \
        "its log time" in one_line_error(err)

    def repeated(t: str, k: int, log_time: int, data: bytes):
        if t == "/cable" and k == 4:  # a copy of message 3
            return log_time - 10_000_000, data.replace(b'"nsec":40000000', b'"nsec":30000000')
        return log_time, data
    bad = rewrite(log3, tmp_path / "repeat.mcap", repeated)
    code, _, err = call_slung("export", bad, "-o", tmp_path / "x.csv")
    assert code == 2
    assert "/cable: two messages at t = 0.03 s" in one_line_error(err)


def test_damaged_files(call_slung, log3: Path, tmp_path: Path) -> None:
    data = log3.read_bytes()
    cases = {
        "truncated.mcap": data[: len(data) // 2],
        "tail.mcap": data[:-30],
        "notmcap.mcap": b"time_s,x\n0,1\n" * 10,
        "empty.mcap": b"",
    }
    for name, content in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        code, _, err = call_slung("export", path, "-o", tmp_path / "x.csv")
        assert code == 2, name
        assert one_line_error(err).startswith(f"slung: error: {path}: "), err
    # a chunk broken inside (its CRC fails)
    broken = bytearray(data)
    broken[len(data) // 3] ^= 0xFF
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(broken))
    code, _, err = call_slung("export", path, "-o", tmp_path / "x.csv")
    assert code == 2
    one_line_error(err)
    assert not (tmp_path / "x.csv").exists()


def test_bad_arguments(call_slung, log3: Path, tmp_path: Path) -> None:
    cases = [
        (("export", tmp_path / "none.mcap", "-o", tmp_path / "x.csv"), "no such file"),
        (("export", tmp_path, "-o", tmp_path / "x.csv"), "not a regular file"),
        (("export", log3, "-o", tmp_path / "x.txt"), "must end in .csv or .parquet"),
        (("export", log3, "-o", tmp_path / "no" / "x.csv"), "does not exist"),
        (("export", log3, "--topics", " , ", "-o", tmp_path / "x.csv"), "--topics"),
        (("export", log3, "--topics", "/scene", "-o", tmp_path / "x.csv"),
         "/scene is not a sample topic"),
        (("export", log3, "--topics", "/events", "-o", tmp_path / "x.csv"),
         "/events is not a sample topic"),
    ]
    for args, said in cases:
        code, _, err = call_slung(*args)
        assert code == 2, args
        assert said in one_line_error(err), (args, err)
    copy = tmp_path / "log.csv"
    copy.write_bytes(log3.read_bytes())
    code, _, err = call_slung("export", copy, "-o", copy)
    assert code == 2 and "is the log itself" in one_line_error(err)
    assert copy.read_bytes() == log3.read_bytes()


def test_a_topic_name_with_escape_codes_is_not_printed_raw(call_slung, log3, tmp_path):
    evil = "/\x1b[31mred"
    bad = rewrite(log3, tmp_path / "evil.mcap",
                  extra=[(evil, {"type": "object"}, [(EPOCH_NS, {"a": 1})])])
    code, _, err = call_slung("export", bad, "--topics", "/nope", "-o", tmp_path / "x.csv")
    assert code == 2
    line = one_line_error(err)
    assert "\x1b" not in line and "\\x1b[31mred" in line


# ------------------------------------------------------------------- a log format to come


def test_new_topics_arrays_and_booleans(log3: Path, tmp_path: Path) -> None:
    """A topic the exporter has never heard of (like issue 10's /motors): arrays flattened with
    [i], booleans kept, columns found from the messages; the schema's types enforced."""
    times = export.export_columns(log3, ["/load"])["time_s"]
    motors = []
    for k, t in enumerate(times.tolist()):
        ns = EPOCH_NS + round(t * 1e9)
        motors.append((ns, {"timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9},
                            "speed_radps": [100.0 + k, 200.0, 300.5, 4e-300],
                            "saturated": k % 2 == 0, "mode": {"name": "x", "id": 3}}))
    schema = {"type": "object", "properties": {
        "speed_radps": {"type": "array", "items": {"type": "number"}},
        "saturated": {"type": "boolean"}, "mode": {"type": "object", "properties": {
            "name": {"type": "string"}, "id": {"type": "integer"}}}}}
    path = rewrite(log3, tmp_path / "motors.mcap", extra=[("/motors", schema, motors)])
    columns = export.export_columns(path)
    names = [n for n in columns if n.startswith("motors.")]
    assert names == ["motors.speed_radps[0]", "motors.speed_radps[1]", "motors.speed_radps[2]",
                     "motors.speed_radps[3]", "motors.saturated", "motors.mode.name",
                     "motors.mode.id"]
    assert columns["motors.speed_radps[0]"].tolist() == [100.0 + k for k in range(301)]
    assert columns["motors.speed_radps[3]"][0] == 4e-300
    assert columns["motors.saturated"].dtype == np.bool_
    assert columns["motors.saturated"].tolist() == [k % 2 == 0 for k in range(301)]
    assert columns["motors.mode.id"].dtype == np.float64
    text = export_formats.to_csv_bytes({n: columns[n] for n in ["time_s", *names]}).decode()
    lines = text.splitlines()
    assert lines[1] == "0.0,100.0,200.0,300.5,4e-300,true,x,3.0"
    assert lines[2] == "0.01,101.0,200.0,300.5,4e-300,false,x,3.0"

    # the schema says boolean: a number there is refused
    motors[5][1]["saturated"] = 1
    path = rewrite(log3, tmp_path / "motors2.mcap", extra=[("/motors", schema, motors)])
    with pytest.raises(LogError, match=r"^/motors: saturated at t = 0.05 s is the number 1"
                       r", not a boolean$"):
        export.export_columns(path)


def test_csv_quotes_strings_that_need_it() -> None:
    columns = {"time_s": np.array([0.0, 0.1]), "a.b": np.array(['x,"y"', "line\nbreak"],
                                                              dtype=object),
               "c": np.array([-0.0, 1 / 3])}
    text = export_formats.to_csv_bytes(columns).decode()
    assert text == 'time_s,a.b,c\n0.0,"x,""y""",-0.0\n0.1,"line\nbreak",0.3333333333333333\n'
    assert list(csv.reader(io.StringIO(text))) == [
        ["time_s", "a.b", "c"], ["0.0", 'x,"y"', "-0.0"], ["0.1", "line\nbreak",
                                                            "0.3333333333333333"]]


def test_batches_give_the_same_table(monkeypatch: pytest.MonkeyPatch, log3: Path,
                                     tmp_path: Path) -> None:
    """Decoding and CSV formatting in small batches (as for long logs) change nothing; an
    error in a later batch names its own time; messages out of file order are sorted."""
    columns = export.export_columns(log3)
    csv_bytes = export_formats.to_csv_bytes(columns)
    ns = [EPOCH_NS + 10_000_000 * k for k in range(301)]
    extra = [("/late", {}, [(t, {"v": float(k)}) for k, t in reversed(list(enumerate(ns)))])]
    path = rewrite(log3, tmp_path / "late.mcap", extra=extra)
    monkeypatch.setattr(export, "BATCH_MESSAGES", 7)
    monkeypatch.setattr(export_formats, "CSV_BLOCK_ROWS", 10)
    small = export.export_columns(path)
    assert list(small) == [*columns, "late.v"]
    assert all(small[n].tolist() == columns[n].tolist() for n in columns)
    assert small["late.v"].tolist() == [float(k) for k in range(301)]
    del small["late.v"]
    assert export_formats.to_csv_bytes(small) == csv_bytes
    bad = rewrite(log3, tmp_path / "bad.mcap", tension_edit(b'"5"', index=250))
    with pytest.raises(LogError, match=r"^/cable: tension_n at t = 2.5 s is the string"):
        export.export_columns(bad)
