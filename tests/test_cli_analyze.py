"""`slung analyze` through the CLI: exit codes, bad input, each output format, the criteria merge,
run comparison, the paper's claims on real runs, and the CI swing gate of examples/.

The logs are flown once for the module (`logs`): scenario 1 for 6 s, scenario 3 for 30 s and for
its full 240 s, a run that diverges (scenario 1 with the paper's alpha = 3, no criteria) and
scenario 1 with weaker swing damping (k_swing -1.0) for the gate. Most runs call the entry point
in this process (`call_slung`); a few go through a real process (`run_slung`) for the exit codes
the shell sees and a JSON document on a pipe.

Expected values come from the logs read back with `read_run` and recomputed here with
numpy (angles from r and the quaternion, errors from positions), or from the closed-form swing
mode of ERRATA's characteristic polynomial; none is copied from the command's own output.
"""

from __future__ import annotations

import io
import json
import math
import re
import struct
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer

import slungcli
from slungcli import cli
from slungcli.analysis.figures.compare import COMPARISON_FIGURES
from slungcli.analysis.figures.run import FIGURES
from slungcli.analysis.metrics import metric_names
from slungcli.log.reader import read_run
from slungcli.log.record import RunRecord
from slungcli.log.schemas import LOG_FORMAT
from slungcli.mission import scenario_path

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# The names the issue promises in the JSON document, with the unit their suffix implies.
STABLE_NAMES = {
    "swing.peak_deg": "deg", "swing.settling_time_s": "s", "swing.damping_ratio": "",
    "tension.min_n": "N", "tension.slack_time_s": "s", "tracking.rms_m": "m",
    "tracking.final_m": "m", "thrust.max_n": "N", "attitude.max_tilt_deg": "deg",
}

WEAK_K_SWING = -1.0  # the gate variant's swing damping gain (shipped: -2.0)
WEAK_DURATION_S = 12.0  # > 1.5x the swing settling time predicted for it (7.6 s, see the gate)


# ---------------------------------------------------------------------------------------------
# Helpers


def _run_in_process(*args: Any) -> int:
    """`slung ARGS` through cli.main in this process; the exit code."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("sys.argv", ["slung", *map(str, args)])
        try:
            cli.main()
        except SystemExit as exc:
            return 0 if exc.code is None else int(exc.code)
    return 0


def _scenario(n: int) -> dict[str, Any]:
    return yaml.safe_load(scenario_path(n).read_text(encoding="utf-8"))


def _write_yaml(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def read(path: Path) -> RunRecord:
    with path.open("rb") as handle:
        return read_run(handle)


def strict_json(text: str) -> Any:
    """json.loads that refuses NaN and Infinity (as every JavaScript reader does)."""

    def refuse(name: str) -> Any:
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def one_line_error(code: int, out: str, err: str) -> str:
    """Bad input: exit 2, nothing on stdout, one line `slung: error: ...` on stderr."""
    assert "Traceback" not in err, err
    assert code == 2, (code, err)
    assert out == "", out
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("slung: error: "), err
    return lines[0]


def table_row(text: str, name: str) -> str:
    """The table row of metric `name` (the line whose first cell is the name)."""
    rows = [line for line in text.splitlines() if re.search(rf"[│|]\s+{re.escape(name)}\s+[│|]",
                                                            line)]
    assert len(rows) == 1, (name, text)
    return rows[0]


def verdict_text(text: str) -> str:
    """What follows the single-run table: the verdict line (rich may wrap it at 120 columns)."""
    tail = text[text.rindex("└"):].splitlines()[1:]
    return " ".join(line.strip() for line in tail if line.strip())


def swing_angle_deg(record: RunRecord) -> np.ndarray:
    """Angle between r and -e3 from the logged cable direction, deg."""
    return np.degrees(np.arccos(np.clip(-record.cable_direction[:, 2], -1.0, 1.0)))


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, path
    assert data[12:16] == b"IHDR", path
    return struct.unpack(">II", data[16:24])


def copy_log(src: Path, dst: Path, drop_topics: frozenset[str] = frozenset(),
             edit_metadata: Any = None, keep_message: Any = None,
             keep_attachments: tuple[str, ...] | None = None) -> Path:
    """Rewrite a log with mcap's own Writer, leaving out `drop_topics`: same schemas, channels,
    messages, metadata and attachments otherwise (`edit_metadata(name, dict) -> dict` may
    change a metadata record, `keep_message(topic, log_time) -> bool` drop messages,
    `keep_attachments` name the attachments kept)."""
    with src.open("rb") as fin, dst.open("wb") as fout:
        reader = make_reader(fin)
        header, summary = reader.get_header(), reader.get_summary()
        writer = Writer(fout)
        writer.start(header.profile, header.library)
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data)
                   for sid, s in summary.schemas.items()}
        channels = {cid: writer.register_channel(c.topic, c.message_encoding,
                                                 schemas[c.schema_id], dict(c.metadata))
                    for cid, c in summary.channels.items() if c.topic not in drop_topics}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id in channels and (keep_message is None or keep_message(
                    channel.topic, message.log_time)):
                writer.add_message(channels[channel.id], message.log_time, message.data,
                                   message.publish_time, message.sequence)
        for record in reader.iter_metadata():
            data = dict(record.metadata)
            if edit_metadata is not None:
                data = edit_metadata(record.name, data)
            writer.add_metadata(record.name, data)
        for attachment in reader.iter_attachments():
            if keep_attachments is None or attachment.name in keep_attachments:
                writer.add_attachment(attachment.create_time, attachment.log_time,
                                      attachment.name, attachment.media_type, attachment.data)
        writer.finish()
    return dst


def foreign_log(path: Path) -> Path:
    """A valid MCAP file that another tool wrote: one random topic, no slung metadata."""
    with path.open("wb") as handle:
        writer = Writer(handle)
        writer.start("", "some-other-tool 1.0")
        schema = writer.register_schema("acme.Reading", "jsonschema",
                                        b'{"type":"object","properties":{"v":{"type":"number"}}}')
        channel = writer.register_channel("/acme/x7f3/reading", "json", schema)
        for i in range(50):
            writer.add_message(channel, 1_000_000 * (i + 1), json.dumps({"v": i * 0.5}).encode(),
                               1_000_000 * (i + 1), i)
        writer.finish()
    return path


def chunk_indexes(path: Path) -> list[Any]:
    summary = make_reader(io.BytesIO(path.read_bytes())).get_summary()
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def flipped(src: Path, dst: Path, offset: int, count: int) -> Path:
    """A copy of src with `count` bytes from `offset` inverted."""
    data = bytearray(src.read_bytes())
    for k in range(offset, offset + count):
        data[k] ^= 0xFF
    dst.write_bytes(bytes(data))
    return dst


# ---------------------------------------------------------------------------------------------
# The logs, flown once


@dataclass(frozen=True)
class Logs:
    folder: Path
    s1: Path  # scenario 1, 6 s
    s3: Path  # scenario 3, 30 s (on the path)
    s3_full: Path  # scenario 3, its full 240.28 s
    diverged: Path  # scenario 1 with alpha = 3 and no criteria: diverges
    weak: Path  # scenario 1 with k_swing = WEAK_K_SWING, WEAK_DURATION_S


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Logs:
    folder = tmp_path_factory.mktemp("analyze")
    s1, s3, s3_full = folder / "s1.mcap", folder / "s3.mcap", folder / "s3full.mcap"
    diverged, weak = folder / "diverged.mcap", folder / "weak.mcap"

    # ERRATA: the paper's alpha = 3 is unstable at hover for every k_Omega; scenario 1 diverges.
    # Without criteria, so that only the run status can fail it.
    alpha3 = _scenario(1)
    alpha3["name"] = "scenario-1-alpha-3"
    alpha3["controller"]["alpha"] = 3.0
    del alpha3["controller"]["k_rate"]  # slung's default for alpha = 3 (zeta 0.5)
    del alpha3["criteria"]
    weaker = _scenario(1)
    weaker["controller"]["k_swing"] = WEAK_K_SWING  # everything else as shipped, criteria too

    assert _run_in_process("sim", "--scenario", "1", "--duration", "6", "-q", "-o", s1) == 0
    assert _run_in_process("sim", "--scenario", "3", "--duration", "30", "-q", "-o", s3) == 0
    assert _run_in_process("sim", "--scenario", "3", "-q", "-o", s3_full) == 0
    assert _run_in_process("sim", _write_yaml(folder / "alpha3.yaml", alpha3), "-q",
                           "-o", diverged) == 1
    assert _run_in_process("sim", _write_yaml(folder / "weak.yaml", weaker), "-q",
                           "--duration", WEAK_DURATION_S, "-o", weak) == 0
    return Logs(folder, s1, s3, s3_full, diverged, weak)


def single(doc: dict[str, Any]) -> dict[str, Any]:
    """The one run of a single run's document (a comparison of one), checking the shape that a
    single run and a comparison share: overall passed / verdict and the runs."""
    assert doc["format"] == "slung.analysis" and doc["format_version"] == 2
    assert len(doc["runs"]) == 1 and doc["differences"] == {}
    run = doc["runs"][0]
    assert doc["passed"] is run["passed"] and doc["verdict"] == run["verdict"]
    assert doc["labels"] == [run["label"]]
    return run


def analyze_json(call_slung, *args: Any) -> tuple[int, dict[str, Any], str]:
    """`slung analyze ARGS --json -` of one run: exit code, that run's entry of the document
    (see `single`), stderr (the table)."""
    code, out, err = call_slung("analyze", *args, "--json", "-")
    assert "Traceback" not in err, err
    return code, single(strict_json(out)), err


# ---------------------------------------------------------------------------------------------
# Exit codes and the verdict


def test_all_criteria_pass_exit_0(call_slung, logs: Logs) -> None:
    """Scenario 1 ships swing.settling_time_s <= 4 s; the run meets it."""
    code, out, err = call_slung("analyze", logs.s1)
    assert code == 0, err
    assert err == ""
    assert "slung analyze: scenario-1" in out
    assert re.search(r"PASS\s*[│|]", table_row(out, "swing.settling_time_s"))
    assert "FAIL" not in out
    assert verdict_text(out).startswith("PASS: ")


def test_a_failed_criterion_exits_1_and_the_table_says_which(call_slung, logs: Logs) -> None:
    code, out, err = call_slung("analyze", logs.s1, "--max", "swing.peak_deg=0.001")
    assert code == 1, err
    assert "Traceback" not in err
    row = table_row(out, "swing.peak_deg")
    assert "FAIL" in row and "<= 0.001" in row
    assert "PASS" in table_row(out, "swing.settling_time_s")  # the mission's criterion still met
    verdict = verdict_text(out)
    assert verdict.startswith("FAIL: 1 of "), verdict
    assert "swing.peak_deg" in verdict and "> max 0.001 deg" in verdict


def test_diverged_log_fails_without_criteria_and_is_analysed_to_its_end(call_slung,
                                                                         logs: Logs) -> None:
    record = read(logs.diverged)
    assert record.metadata["status"] == "diverged"
    assert record.time_s[-1] < 5.0  # it stopped long before the mission's 20 s

    code, out, err = call_slung("analyze", logs.diverged)
    assert code == 1, err
    assert "Traceback" not in err
    row = table_row(out, "run.status")
    assert "diverged" in row and "FAIL" in row
    # the status and the two default limits: alpha 3 is unstable at hover (sim stores the
    # check's result), the swing growth is not defined on 0.4 s (not applied)
    # and the load never reached its hover point: the reference is not completed either
    assert verdict_text(out).startswith("FAIL: 3 of 3 criteria failed, 1 skipped "
                                        "(swing.growth_rate_1ps n/a): the run diverged")
    assert "stability.max_real_part_1ps" in table_row(out, "stability.max_real_part_1ps")

    code, doc, _ = analyze_json(call_slung, logs.diverged)
    assert code == 1
    assert doc["limits"] == {}  # no criteria at all: the status alone fails it
    assert doc["verdict"] == "fail" and doc["passed"] is False
    assert doc["run"]["status"] == "diverged"
    assert [c["name"] for c in doc["criteria"]] == ["run.status",
                                                     "stability.max_real_part_1ps",
                                                     "swing.growth_rate_1ps",
                                                     "reference.completed"]
    assert [c["name"] for c in doc["criteria"] if c["result"] == "fail"] == [
        "run.status", "stability.max_real_part_1ps",  # alpha 3: unstable at hover (ERRATA)
        "reference.completed"]
    # every sample up to the last one counts
    m = doc["metrics"]
    t = record.time_s
    error_end = np.linalg.norm(record.load_position_m[-1] - record.reference_position_m[-1])
    assert m["tracking.final_m"] == pytest.approx(error_end, abs=1e-8)
    # the largest thrust over every step (the samples' own where the log has no extremes)
    assert m["thrust.max_n"] == pytest.approx(float(np.max(record.extreme("thrust_max_n"))),
                                              abs=1e-9)
    assert m["thrust.max_n"] >= float(np.max(record.thrust_n)) - 1e-9
    impulse = float(np.sum(0.5 * (record.thrust_n[1:] + record.thrust_n[:-1]) * np.diff(t)))
    assert m["effort.thrust_impulse_ns"] == pytest.approx(impulse, rel=1e-9)
    # the residual window (last 5 s) covers the whole short run: residual = peak
    assert m["swing.residual_deg"] == pytest.approx(m["swing.peak_deg"])


# ---------------------------------------------------------------------------------------------
# Bad input: exit 2, one line naming the file and what is wrong


@dataclass(frozen=True)
class BadFiles:
    text: Path
    empty: Path
    truncated: Path
    corrupt_payload: Path
    corrupt_crc: Path
    foreign: Path
    no_cable: Path
    intact_copy: Path
    folder: Path
    missing: Path


@pytest.fixture(scope="module")
def bad(logs: Logs, tmp_path_factory: pytest.TempPathFactory) -> BadFiles:
    folder = tmp_path_factory.mktemp("bad")
    text = folder / "notes.mcap"
    text.write_text("t,x\n0,1\n", encoding="utf-8")
    empty = folder / "empty.mcap"
    empty.write_bytes(b"")
    whole = logs.s1.read_bytes()
    truncated = folder / "truncated.mcap"
    truncated.write_bytes(whole[: len(whole) // 2])
    # a chunk record: opcode 1, length 8, start 8, end 8, uncompressed size 8, CRC 4, then the
    # compression name and the compressed records
    chunk = chunk_indexes(logs.s1)[-1]
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    corrupt_payload = flipped(logs.s1, folder / "corrupt-payload.mcap", middle, 16)
    corrupt_crc = flipped(logs.s1, folder / "corrupt-crc.mcap", chunk.chunk_start_offset + 33, 1)
    dir_ = folder / "a-folder.mcap"
    dir_.mkdir()
    return BadFiles(text, empty, truncated, corrupt_payload, corrupt_crc,
                    foreign_log(folder / "foreign.mcap"),
                    copy_log(logs.s1, folder / "no-sample.mcap", frozenset({"/sample"})),
                    copy_log(logs.s1, folder / "intact-copy.mcap"), dir_,
                    folder / "does-not-exist.mcap")


# (file attribute, words the message must hold besides the file name)
BAD_LOGS = [
    ("missing", ("no such file",)),
    ("folder", ("folder",)),
    ("text", ("not an MCAP file",)),
    ("empty", ("not an MCAP file",)),
    ("truncated", ("truncated",)),
    ("corrupt_payload", ("corrupt",)),
    ("corrupt_crc", ("corrupt", "CRC")),
    ("foreign", ("not a slung run log",)),
    ("no_cable", ("/sample",)),
]


@pytest.mark.parametrize(("which", "words"), BAD_LOGS, ids=[b[0] for b in BAD_LOGS])
def test_bad_log_exits_2_with_one_line(call_slung, bad: BadFiles, which: str,
                                       words: tuple[str, ...]) -> None:
    path = getattr(bad, which)
    line = one_line_error(*call_slung("analyze", path))
    assert str(path) in line
    for word in words:
        assert word in line, line


def test_a_copy_with_every_topic_is_accepted(call_slung, logs: Logs, bad: BadFiles) -> None:
    """Control for the missing-topic case: the same copy with /sample kept reads and passes, so
    the error above is the missing topic, not the rewrite."""
    code, doc, err = analyze_json(call_slung, bad.intact_copy)
    assert code == 0, err
    _, base, _ = analyze_json(call_slung, logs.s1)
    assert doc["metrics"] == base["metrics"]


def test_bad_second_log_is_named(call_slung, logs: Logs, bad: BadFiles) -> None:
    line = one_line_error(*call_slung("analyze", logs.s1, bad.truncated))
    assert str(bad.truncated) in line and "truncated" in line


def test_damaged_message_index_is_refused_or_harmless(call_slung, logs: Logs,
                                                      tmp_path: Path) -> None:
    """Move one /sample index entry's log time 3 s later: the chunk data (CRC-checked) are
    intact, so a reader must either refuse the file or give the intact file's numbers."""
    summary = make_reader(io.BytesIO(logs.s1.read_bytes())).get_summary()
    cable = next(cid for cid, ch in summary.channels.items() if ch.topic == "/sample")
    chunk = chunk_indexes(logs.s1)[0]
    entry = chunk.message_index_offsets[cable] + 15 + 16 * 10  # header 15, (time, offset) pairs
    data = bytearray(logs.s1.read_bytes())
    (log_time,) = struct.unpack_from("<Q", data, entry)
    struct.pack_into("<Q", data, entry, log_time + 3_000_000_000)
    damaged = tmp_path / "damaged-index.mcap"
    damaged.write_bytes(bytes(data))
    code, out, err = call_slung("analyze", damaged, "--json", "-")
    assert "Traceback" not in err
    if code != 2:
        _, base, _ = analyze_json(call_slung, logs.s1)
        assert single(strict_json(out))["metrics"] == base["metrics"]


def _criteria_file(folder: Path, name: str, content: str | bytes) -> Path:
    path = folder / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def test_unknown_metric_in_max_names_the_nearest(call_slung, logs: Logs) -> None:
    line = one_line_error(*call_slung("analyze", logs.s1, "--max", "swing.peek_deg=3"))
    assert "unknown metric 'swing.peek_deg'" in line
    assert "did you mean 'swing.peak_deg'" in line
    assert "--list-metrics" in line
    assert sum(name in line for name in metric_names()) <= 3


@pytest.mark.parametrize(("args", "words"), [
    (("--max", "foo"), ("--max 'foo'", "NAME=VALUE")),
    (("--max", "=3"), ("NAME=VALUE",)),
    (("--min", "tension.min_n="), ("--min", "NAME=VALUE")),
    (("--max", "swing.peak_deg=abc"), ("swing.peak_deg", "'abc' is not a number")),
    (("--max", "swing.peak_deg=nan"), ("finite",)),
    (("--min", "swing.peak_deg=5", "--max", "swing.peak_deg=1"), ("min 5 is above max 1",)),
    (("--max", "run.status=0"), ("run.status", "always checked")),
    (("--tolerance", "0"), ("--tolerance", "positive")),
], ids=["no-equals", "no-name", "no-value", "not-a-number", "nan", "min-above-max",
        "status-takes-no-limit", "bad-tolerance"])
def test_malformed_limit_option(call_slung, logs: Logs, args: tuple[str, ...],
                                words: tuple[str, ...]) -> None:
    line = one_line_error(*call_slung("analyze", logs.s1, *args))
    for word in words:
        assert word in line, line


@pytest.mark.parametrize(("content", "words"), [
    ("swing.settling_time_s: {max: 4}\nswing.wobble_deg: {max: 1}\n",
     ("unknown metric 'swing.wobble_deg'", "did you mean 'swing.peak_deg'",
      "--list-metrics")),
    ("tracking.final_m: {max: one centimetre}\n", ("tracking.final_m.max", "must be a number")),
    ("tracking.final_m: {maximum: 0.01}\n", ("unknown limit key 'maximum'",)),
    ("tracking.final_m: {max: [0.01\n", ("not valid YAML",)),
    (b"\xff\xfe\x00tracking", ("not a UTF-8 text file",)),
], ids=["unknown-name", "non-numeric", "bad-key", "bad-yaml", "not-utf8"])
def test_bad_criteria_file_is_named(call_slung, logs: Logs, tmp_path: Path,
                                    content: str | bytes, words: tuple[str, ...]) -> None:
    path = _criteria_file(tmp_path, "limits.yaml", content)
    line = one_line_error(*call_slung("analyze", logs.s1, "--criteria", path))
    assert str(path) in line
    for word in words:
        assert word in line, line


def test_bad_output_paths(call_slung, logs: Logs, tmp_path: Path) -> None:
    """Checked before the log is read: nothing is printed or written."""
    text_file = tmp_path / "notes.txt"
    text_file.write_text("x", encoding="utf-8")
    (tmp_path / "folder.xml").mkdir()
    (tmp_path / "folder.json").mkdir()
    cases = [
        (("--junit", tmp_path / "x.txt"), ("x.txt", "--junit must end in .xml")),
        (("--junit", tmp_path / "folder.xml"), ("folder.xml", "folder")),
        (("--junit", tmp_path / "nope" / "r.xml"), ("nope", "does not exist")),
        (("--json", tmp_path / "folder.json"), ("folder.json", "folder")),
        (("--json", tmp_path / "nope" / "m.json"), ("nope", "does not exist")),
        (("--plots", text_file), ("notes.txt", "must be a folder")),
        (("--plots", text_file / "figs"), ("notes.txt", "not a folder")),
        (("--criteria", tmp_path / "none.yaml"), ("none.yaml", "no such file")),
    ]
    before = sorted(p.name for p in tmp_path.iterdir())
    for args, words in cases:
        line = one_line_error(*call_slung("analyze", logs.s1, *args))
        for word in words:
            assert word in line, (args, line)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# ---------------------------------------------------------------------------------------------
# Output formats


def test_json_file_has_the_stable_names_verdict_and_run(call_slung, logs: Logs,
                                                        tmp_path: Path) -> None:
    out_file = tmp_path / "metrics.json"
    code, out, err = call_slung("analyze", logs.s1, "--json", out_file)
    assert code == 0, err
    assert "swing.peak_deg" in out  # the table still goes to the terminal
    doc = single(strict_json(out_file.read_text(encoding="utf-8")))
    assert doc["verdict"] == "pass" and doc["passed"] is True
    assert doc["label"] == "s1" and doc["window"]["from_s"] is None
    assert doc["window"]["start_s"] == 0.0 and doc["window"]["end_s"] == pytest.approx(6.0)
    run = doc["run"]
    assert run["mission"] == "scenario-1"
    assert run["slung_version"] == slungcli.__version__
    assert run["status"] == "ok"
    m, units = doc["metrics"], doc["units"]
    for name, unit in STABLE_NAMES.items():
        assert isinstance(m[name], float), name
        assert units[name] == unit, name
    assert doc["limits"]["swing.settling_time_s"]["max"] == 4.0
    assert {c["name"] for c in doc["criteria"]} == {"run.status", "swing.settling_time_s",
                                                    "stability.max_real_part_1ps",
                                                    "swing.growth_rate_1ps",
                                                    "reference.completed"}

    # the values are those of this log's signals (recomputed here from the raw fields)
    record = read(logs.s1)
    t, angle = record.time_s, swing_angle_deg(record)
    assert angle.max() - 1e-6 <= m["swing.peak_deg"] <= angle.max() + 0.5
    last_above = int(np.flatnonzero(angle >= 2.0)[-1])  # default threshold 2 deg
    assert t[last_above] <= m["swing.settling_time_s"] <= t[last_above + 1]
    assert 0.0 < m["swing.damping_ratio"] < 1.0
    # extremes over every step (issue 8 A.2; the samples' own in a log without them)
    assert m["tension.min_n"] == pytest.approx(float(record.extreme("tension_min_n").min()),
                                               abs=1e-9)
    assert m["tension.min_n"] <= float(record.tension_n.min()) + 1e-9
    slack = record.tension_n <= 0.0
    intervals = int(slack[0]) + int(np.count_nonzero(slack[1:] & ~slack[:-1]))
    dt = float(np.median(np.diff(t)))
    assert (slack.sum() - intervals) * dt <= m["tension.slack_time_s"] \
        <= (slack.sum() + intervals) * dt
    assert m["thrust.max_n"] == pytest.approx(float(record.extreme("thrust_max_n").max()),
                                              abs=1e-9)
    assert m["thrust.max_n"] >= float(record.thrust_n.max()) - 1e-9
    q = record.quad_orientation  # scalar first: R33 = 1 - 2 (q1^2 + q2^2)
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1, 1)))
    assert float(tilt.max()) - 1e-3 <= m["attitude.max_tilt_deg"]
    assert m["attitude.max_tilt_deg"] == pytest.approx(
        float(record.extreme("tilt_max_deg").max()), abs=1e-9)
    error = np.linalg.norm(record.load_position_m - record.reference_position_m, axis=1)
    assert m["tracking.final_m"] == pytest.approx(float(error[-1]), abs=1e-8)
    rms = math.sqrt(float(np.sum(0.5 * (error[1:] ** 2 + error[:-1] ** 2) * np.diff(t)))
                    / float(t[-1] - t[0]))
    assert m["tracking.rms_m"] == pytest.approx(rms, rel=1e-6)


def test_json_to_stdout_is_only_json_and_the_table_goes_to_stderr(call_slung,
                                                                  logs: Logs) -> None:
    code, out, err = call_slung("analyze", logs.s1, "--json", "-")
    assert code == 0, err
    doc = strict_json(out)  # the whole of stdout is one document
    assert doc["format"] == "slung.analysis"
    single(doc)
    assert "slung analyze: scenario-1" in err and "swing.settling_time_s" in err
    assert "PASS: " in err


def test_json_to_stdout_through_a_pipe(run_slung, logs: Logs) -> None:
    """The console path flushes and leaves with os._exit: the document must still be whole."""
    code, out, err = run_slung("analyze", logs.s3_full, "--json", "-")
    assert code == 0, err
    doc = single(strict_json(out))
    assert doc["run"]["mission"] == "scenario-3"
    assert set(STABLE_NAMES) <= set(doc["metrics"])


def test_junit_has_one_testcase_per_criterion(call_slung, logs: Logs, tmp_path: Path) -> None:
    report = tmp_path / "report.xml"
    code, _, err = call_slung("analyze", logs.s1, "--max", "swing.peak_deg=0.001",
                              "--min", "tension.min_n=-100", "--junit", report)
    assert code == 1, err
    root = ET.parse(report).getroot()
    cases = {case.get("name"): case for case in root.iter("testcase")}
    # run status, the two default limits, the mission's criterion, and the two options
    assert set(cases) == {"run.status", "stability.max_real_part_1ps", "swing.growth_rate_1ps",
                          "swing.settling_time_s", "swing.peak_deg", "tension.min_n",
                          "reference.completed"}
    assert len(list(root.iter("testcase"))) == 7
    failed = {name for name, case in cases.items() if case.find("failure") is not None}
    assert failed == {"swing.peak_deg"}
    failure = cases["swing.peak_deg"].find("failure")
    assert "swing.peak_deg" in failure.get("message") and "0.001" in failure.get("message")
    # one shape for one run and for a comparison: <testsuites> with the totals, a suite per run
    assert root.tag == "testsuites" and len(root.findall("testsuite")) == 1
    assert root.find("testsuite").get("failures") == "1" and root.get("failures") == "1"
    assert root.find("testsuite").get("tests") == "7" and root.get("tests") == "7"
    assert root.find("testsuite").get("name") == "slung analyze scenario-1"


def test_plots_writes_the_figures(call_slung, logs: Logs, tmp_path: Path) -> None:
    folder = tmp_path / "figs" / "s1"  # created, parents too
    code, _, err = call_slung("analyze", logs.s1, "--plots", folder)
    assert code == 0, err
    assert sorted(p.name for p in folder.iterdir()) == sorted(f"{f}.png" for f in FIGURES)
    for name in FIGURES:
        path = folder / f"{name}.png"
        width, height = png_size(path)
        assert width >= 600 and height >= 300, (name, width, height)
        assert path.stat().st_size > 10_000, name  # drawn, not an empty canvas
    assert f"wrote {len(FIGURES)} figures to {folder}" in err


def test_plots_in_each_format(call_slung, logs: Logs, tmp_path: Path) -> None:
    """`--format` (repeatable, comma lists) writes each figure in each format; a bad one is
    one line, exit 2, nothing written."""
    folder = tmp_path / "figs"
    # the set of files only (each format's bytes: test_figures_truth.py), on a short window
    code, _, err = call_slung("analyze", logs.s1, "--to", "2", "--plots", folder,
                              "--format", "pdf,svg", "--format", "pdf")
    assert code == 1, err  # the 2 s window fails the mission's criteria; figures all the same
    names = {p.name for p in folder.iterdir()}
    assert names == {f"{f}.{ext}" for f in FIGURES for ext in ("pdf", "svg")}
    assert (folder / "summary.pdf").read_bytes()[:5] == b"%PDF-"
    code, _, err = call_slung("analyze", logs.s1, "--plots", tmp_path / "bad", "--format", "gif")
    assert code == 2 and "--format" in err and "gif" in err and "Traceback" not in err
    assert not (tmp_path / "bad").exists()


def test_list_metrics(call_slung) -> None:
    code, out, err = call_slung("analyze", "--list-metrics")  # no log needed
    assert code == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == len(metric_names())
    by_name = {line.split()[0]: line for line in lines}
    for name, unit in STABLE_NAMES.items():
        fields = by_name[name].split()
        if unit:
            assert fields[1] == unit, by_name[name]
        assert len(fields) >= 3, by_name[name]  # a description follows
    for pattern, unit in (("tracking.waypoint_<k>_arrival_s", "s"),
                          ("tracking.waypoint_<k>_overshoot_m", "m")):
        fields = by_name[pattern].split()
        assert fields[1] == unit and "waypoint k" in by_name[pattern], by_name[pattern]


def test_no_log_is_bad_input(call_slung) -> None:
    line = one_line_error(*call_slung("analyze"))
    assert "--list-metrics" in line


# ---------------------------------------------------------------------------------------------
# Criteria: mission, then --criteria FILE, then --max / --min


def test_mission_criteria_are_applied(call_slung, logs: Logs) -> None:
    """Scenario 3 ships tracking.final_m <= 0.01 m; scenario 1 ships swing.settling_time_s <= 4 s,
    which the weaker-damping run fails with no option given."""
    code, doc, err = analyze_json(call_slung, logs.s3)
    limit = doc["limits"]["tracking.final_m"]
    assert limit["max"] == 0.01 and limit["min"] is None
    assert "mission criteria" in limit["max_source"]
    value = doc["metrics"]["tracking.final_m"]
    assert code == (0 if value <= 0.01 else 1)
    assert "<= 0.01" in table_row(err, "tracking.final_m")

    code, doc, err = analyze_json(call_slung, logs.weak)
    assert code == 1
    [failure] = [c for c in doc["criteria"] if c["result"] == "fail"]
    assert failure["name"] == "swing.settling_time_s" and failure["max"] == 4.0
    assert "mission criteria" in failure["source"]


def test_file_overrides_mission_and_options_override_file(call_slung, logs: Logs,
                                                          tmp_path: Path) -> None:
    # the whole run (a run cut short fails reference.completed whatever its limits)
    _, doc, _ = analyze_json(call_slung, logs.s3_full)
    value = doc["metrics"]["tracking.final_m"]
    assert 0.0 <= value < 1e-6  # hovering at the final point (to the last bit, here)
    strict, loose = value - 1e-3, value + 1e-3

    tight = _criteria_file(tmp_path, "tight.yaml", f"tracking.final_m: {{max: {strict!r}}}\n")
    code, doc, _ = analyze_json(call_slung, logs.s3_full, "--criteria", tight)
    assert code == 1  # the file's max replaced the mission's 0.01
    assert doc["limits"]["tracking.final_m"]["max"] == strict
    assert doc["limits"]["tracking.final_m"]["max_source"] == str(tight)

    code, doc, _ = analyze_json(call_slung, logs.s3_full, "--criteria", tight,
                                "--max", f"tracking.final_m={loose!r}")
    assert code == 0  # the option's max replaced the file's
    assert doc["limits"]["tracking.final_m"]["max"] == loose
    assert doc["limits"]["tracking.final_m"]["max_source"] == "command line"

    # bound by bound, and a file may hold a mission's section as is (under `criteria:`)
    floor = _criteria_file(tmp_path, "floor.yaml",
                           "criteria:\n  tracking.final_m: {min: 0.0}\n"
                           "  tension.min_n: {min: 0.0}\n")
    code, doc, _ = analyze_json(call_slung, logs.s3_full, "--criteria", floor,
                                "--max", "swing.peak_deg=90")
    limit = doc["limits"]["tracking.final_m"]
    assert limit["min"] == 0.0 and limit["min_source"] == str(floor)
    assert limit["max"] == 0.01 and "mission criteria" in limit["max_source"]
    assert set(doc["limits"]) == {"tracking.final_m", "tension.min_n", "swing.peak_deg"}
    assert code == 0


# ---------------------------------------------------------------------------------------------
# Comparison


def test_compare_two_runs(call_slung, logs: Logs, tmp_path: Path) -> None:
    doc_file, figs, junit = tmp_path / "compare.json", tmp_path / "compare", tmp_path / "c.xml"
    code, out, err = call_slung("analyze", logs.s1, logs.weak, "--json", doc_file,
                                "--plots", figs, "--junit", junit)
    assert code == 1, err  # the weak run fails scenario 1's settling criterion
    assert "Traceback" not in err
    doc = strict_json(doc_file.read_text(encoding="utf-8"))
    assert doc["format"] == "slung.analysis" and doc["format_version"] == 2
    assert doc["labels"] == ["s1", "weak"]
    assert doc["passed"] is False and doc["verdict"] == "fail"  # one run failed
    assert [run["label"] for run in doc["runs"]] == ["s1", "weak"]
    assert all({"limits", "criteria", "units", "window"} <= set(run) for run in doc["runs"])
    a, b = (run["metrics"] for run in doc["runs"])
    assert [run["verdict"] for run in doc["runs"]] == ["pass", "fail"]
    assert [run["run"]["mission"] for run in doc["runs"]] == ["scenario-1", "scenario-1"]
    diff = doc["differences"]["weak - s1"]
    for name in ("swing.settling_time_s", "swing.damping_ratio", "tracking.rms_m"):
        assert diff[name] == pytest.approx(b[name] - a[name], rel=1e-12, abs=1e-15)
    assert b["swing.settling_time_s"] > a["swing.settling_time_s"]
    assert b["swing.damping_ratio"] < a["swing.damping_ratio"]
    changed = {d["key"]: d["values"] for d in doc["mission_differences"]}
    assert changed == {"controller.k_swing": [-2.0, WEAK_K_SWING],
                       "sim.duration_s": [6.0, WEAK_DURATION_S]}

    # one table: a column per run and the difference
    header = next(line for line in out.splitlines() if "Metric" in line)
    assert re.search(r"[┃|]\s+s1\s+[┃|]\s+weak\s+[┃|]\s+weak - s1\s+[┃|]", header), header
    row = table_row(out, "swing.settling_time_s")
    cells = [c.strip() for c in re.split(r"[│|]", row)[1:-1]]
    assert cells[0] == "swing.settling_time_s" and cells[1] == "s"
    assert float(cells[2]) == pytest.approx(a["swing.settling_time_s"], rel=1e-3)
    assert float(cells[3]) == pytest.approx(b["swing.settling_time_s"], rel=1e-3)
    assert cells[4].startswith("+")
    assert float(cells[4]) == pytest.approx(diff["swing.settling_time_s"], rel=1e-3)
    # the mission parameters that differ, and only those
    k_row = table_row(out, "controller.k_swing")
    assert "-2.0" in k_row and str(WEAK_K_SWING) in k_row
    assert "controller.alpha" not in out and "controller.kp" not in out
    assert re.search(r"^s1: PASS", out, re.M) and re.search(r"^weak: FAIL", out, re.M)

    # JUnit: a suite per run, named by its label (both runs fly "scenario-1")
    root = ET.parse(junit).getroot()
    suites = {suite.get("name"): suite for suite in root.iter("testsuite")}
    assert set(suites) == {"slung analyze s1", "slung analyze weak"}
    assert root.tag == "testsuites" and root.get("name") == "slung analyze"
    assert root.get("tests") == str(sum(int(x.get("tests")) for x in suites.values()))
    assert root.get("failures") == "1"
    assert suites["slung analyze s1"].get("failures") == "0"
    [failed] = [case for case in suites["slung analyze weak"].iter("testcase")
                if case.find("failure") is not None]
    assert failed.get("name") == "swing.settling_time_s"

    assert sorted(p.name for p in figs.iterdir()) == sorted(f"{f}.png"
                                                            for f in COMPARISON_FIGURES)
    for name in COMPARISON_FIGURES:
        width, height = png_size(figs / f"{name}.png")
        assert width >= 600 and height >= 300
        assert (figs / f"{name}.png").stat().st_size > 10_000


def test_compare_json_to_stdout(call_slung, logs: Logs) -> None:
    code, out, err = call_slung("analyze", logs.s3, logs.s3_full, "--json", "-")
    assert code == 1, err  # s3 stops at 30 s of its 180 s path (issue 17 A.1)
    doc = strict_json(out)
    assert doc["labels"] == ["s3", "s3full"] and doc["passed"] is False
    assert [r["passed"] for r in doc["runs"]] == [False, True]
    assert [c["name"] for c in doc["runs"][0]["criteria"] if c["result"] == "fail"] == [
        "reference.completed", "tracking.final_m"]
    assert [d["key"] for d in doc["mission_differences"]] == ["sim.duration_s"]
    assert "slung analyze: comparison" in err


# ---------------------------------------------------------------------------------------------
# The paper's claims, on real runs


def test_scenario1_swing_below_005_within_4s(call_slung, logs: Logs) -> None:
    """Paper Sec. V-A: |r1|, |r2| below 0.05 within 4 s (and they stay there)."""
    record = read(logs.s1)
    t, r = record.time_s, record.cable_direction
    planar = np.maximum(np.abs(r[:, 0]), np.abs(r[:, 1]))
    assert planar[0] > 0.5  # it does start from a large swing
    last_above = int(np.flatnonzero(planar >= 0.05)[-1])
    assert t[last_above] < 4.0
    assert t[-1] >= 6.0 - 1e-9  # and they stay below up to the end of the 6 s run

    # Through the CLI: sin(swing angle) = |(r1, r2)|, so an angle below asin(0.05) puts both
    # components below 0.05.
    threshold_deg = math.degrees(math.asin(0.05))
    code, doc, err = analyze_json(call_slung, logs.s1, "--swing-threshold",
                                  f"{threshold_deg:.6f}", "--max", "swing.settling_time_s=4")
    assert code == 0, err
    assert doc["metrics"]["swing.settling_time_s"] < 4.0
    assert doc["parameters"]["swing_threshold_deg"] == pytest.approx(threshold_deg, abs=1e-6)


def test_scenario3_final_error_below_1cm(call_slung, logs: Logs) -> None:
    """Paper Sec. V-C: the load ends within 1 cm of X_f (the mission's own criterion)."""
    record = read(logs.s3_full)
    mission = _scenario(3)
    path_s = math.dist((0.0, 0.0), (15.0, -10.0)) / 0.1  # horizontal distance / k
    assert record.time_s[-1] == pytest.approx(path_s + 60.0, abs=0.01)  # the full run
    final = np.array(mission["reference"]["final_m"])
    assert np.linalg.norm(record.load_position_m[-1] - final) < 0.01

    code, doc, err = analyze_json(call_slung, logs.s3_full)
    assert code == 0, err
    assert doc["metrics"]["tracking.final_m"] < 0.01
    assert doc["limits"]["tracking.final_m"]["max"] == 0.01


# ---------------------------------------------------------------------------------------------
# The CI gate of examples/ci-swing-gate.yml


def swing_mode_decay_rate_1ps(mission: dict[str, Any]) -> float:
    """-Re of the swing pole pair of ERRATA's x-plane polynomial with perfect attitude:
    l m_q s^4 - k_w m s^3 + 2 g m s^2 - g k_d m s - g k_p m (the swing pair is the faster one,
    near the pendulum frequency; the slower pair is the position loop)."""
    v, c = mission["vehicle"], mission["controller"]
    mq, ml, g, length = (v["quad_mass_kg"], v["load_mass_kg"], v["gravity_mps2"],
                         v["cable_length_m"])
    m = mq + ml
    roots = np.roots([length * mq, -c["k_swing"] * m, 2 * g * m, -g * c["kd"][0] * m,
                      -g * c["kp"][0] * m])
    swing = roots[np.argmax(np.abs(roots.imag))]
    return float(-swing.real)


def test_ci_gate_fails_when_a_gain_change_makes_the_swing_settle_slower(run_slung,
                                                                        logs: Logs) -> None:
    """Choose the limit X from physics, then gate both runs with it as the CI job does.

    Scenario 1's attitude loop (alpha 1000, ~150 rad/s) is far faster than the swing (~5.5 rad/s),
    so the perfect-attitude polynomial gives the swing's decay rate sigma. An envelope decaying
    as theta0 e^(-sigma t) from the initial swing theta0 falls below the 2 deg threshold at
    t = ln(theta0 / 2 deg) / sigma: ~2.7 s with k_swing -2 (sigma 1.40 1/s) and ~7.6 s with
    k_swing -1 (sigma 0.50 1/s). X is their geometric mean (~4.5 s), which leaves a factor ~1.7
    of model error (the first swing is large and nonlinear) on either side.
    """
    shipped, weaker = _scenario(1), _scenario(1)
    weaker["controller"]["k_swing"] = WEAK_K_SWING
    r3 = shipped["initial_state"]["cable_direction"][2]
    theta0_deg = math.degrees(math.acos(-r3))
    sigma_shipped, sigma_weak = (swing_mode_decay_rate_1ps(m) for m in (shipped, weaker))
    assert sigma_shipped > 2.0 * sigma_weak > 0.0  # a real difference, both stable
    t_shipped, t_weak = (math.log(theta0_deg / 2.0) / s for s in (sigma_shipped, sigma_weak))
    limit = round(math.sqrt(t_shipped * t_weak), 2)
    assert t_weak < WEAK_DURATION_S / 1.5  # the weak run is long enough to settle
    gate = ("--max", f"swing.settling_time_s={limit}")

    code, out, err = run_slung("analyze", logs.s1, *gate)
    assert code == 0, out + err
    assert "FAIL" not in out

    code, out, err = run_slung("analyze", logs.weak, *gate)
    assert code == 1, out + err
    assert "Traceback" not in err
    row = table_row(out, "swing.settling_time_s")
    assert "FAIL" in row and f"<= {limit:g}" in row
    assert "swing.settling_time_s" in verdict_text(out)


def test_exit_codes_seen_by_the_shell(run_slung, logs: Logs, bad: BadFiles) -> None:
    code, _, err = run_slung("analyze", logs.s1)
    assert code == 0, err
    code, _, err = run_slung("analyze", logs.diverged)
    assert code == 1, err
    code, out, err = run_slung("analyze", bad.corrupt_payload)
    line = one_line_error(code, out, err)
    assert str(bad.corrupt_payload) in line


# ---------------------------------------------------------------------------------------------
# Issue 8 A.1: an unstable closed loop must not pass


def unstable_mission(k_rate: float) -> dict[str, Any]:
    """The issue's path mission: a 1.5 m cable, a 0.3 kg load, k_swing -1.5, alpha 20, with a
    body-rate gain that makes the swing mode unstable at hover; 400 s, no criteria, the load
    starting at rest on the path (so the swing starts small and grows)."""
    d = _scenario(3)
    d["name"] = "unstable-swing"
    d["vehicle"]["cable_length_m"] = 1.5
    d["vehicle"]["load_mass_kg"] = 0.3
    d["controller"].update(k_swing=-1.5, alpha=20.0, k_rate=k_rate)
    d["sim"]["duration_s"] = 400.0
    del d["criteria"], d["initial_state"]
    return d


def test_an_unstable_closed_loop_fails_analyze_through_the_real_commands(run_slung,
                                                                         tmp_path: Path) -> None:
    """check says UNSTABLE, sim flies it, and analyze, with no criteria at all, fails it: the
    swing grows (and, where the log carries the hover stability result, the loop is unstable).
    A mission relaxes that only explicitly, with limits of its own."""
    mission = _write_yaml(tmp_path / "unstable.yaml", unstable_mission(1.37))
    code, out, err = run_slung("check", mission, "--json")
    assert code == 1, err
    check = json.loads(out)
    assert check["stable"] is False
    max_re = check["max_real_part_1ps"]
    assert 0.003 < max_re < 0.02  # a slow instability: the swing grows over minutes

    log = tmp_path / "unstable.mcap"
    code, _, err = run_slung("sim", mission, "-q", "-o", log)
    assert code == 0, err
    record = read(log)
    angle = swing_angle_deg(record)
    t = record.time_s
    assert t[-1] == pytest.approx(400.0)
    early, late = angle[(t > 50) & (t < 100)].max(), angle[t > 350].max()
    assert late > 3.0 * early and late > 2.0  # it grows, and ends above the 2 deg threshold

    code, out, err = run_slung("analyze", log, "--json", "-")
    assert code == 1, err
    run = single(json.loads(out))
    m = run["metrics"]
    # the linear growth rate of the swing mode is Re(lambda); the swing of several degrees is
    # already slowed by the nonlinearity, never sped up: 0 < growth <= Re(lambda)
    assert 0.0 < m["swing.growth_rate_1ps"] <= max_re * 1.05
    assert m["swing.settling_time_s"] is None  # above the threshold at the end: never 0
    failed = {c["name"]: c["message"] for c in run["criteria"] if not c["passed"]}
    assert "swing.growth_rate_1ps" in failed
    assert "the swing grows fails" in failed["swing.growth_rate_1ps"]
    if m["stability.max_real_part_1ps"] is not None:  # sim stores check's result (issue 8 A.1)
        assert m["stability.max_real_part_1ps"] == pytest.approx(max_re, rel=1e-9)
        assert "unstable at hover fails" in failed["stability.max_real_part_1ps"]
    assert "run.status" not in failed
    assert "FAIL" in err and "swing.growth_rate_1ps" in err  # the verdict line says why

    code, out, err = run_slung("analyze", log, "--max", "swing.settling_time_s=10")
    assert code == 1
    assert "never settled: the swing angle is" in verdict_text(out)

    # relaxed explicitly: limits of its own replace the defaults (a limit on a metric the log
    # does not carry would fail, so the stability one only where sim stored it)
    relax = ["--max", "swing.growth_rate_1ps=0.05"]
    if m["stability.max_real_part_1ps"] is not None:
        relax += ["--max", "stability.max_real_part_1ps=0.05"]
    code, out, err = run_slung("analyze", log, *relax)
    assert code == 0, out + err
    # run.status, the two relaxed limits and the default reference.completed
    assert verdict_text(out).startswith("PASS: all 4 criteria met")


def test_a_stable_run_passes_the_default_limits(call_slung, logs: Logs) -> None:
    """Scenario 3's full run: stable at hover, its swing decays at the end."""
    code, doc, err = analyze_json(call_slung, logs.s3_full)
    assert code == 0, err
    by_name = {c["name"]: c for c in doc["criteria"]}
    assert by_name["swing.growth_rate_1ps"]["source"] == "default"
    growth = doc["metrics"]["swing.growth_rate_1ps"]
    # met when defined; skipped (neither met nor failed) when the swing has no peaks
    expected = "skipped" if growth is None else "pass"
    assert by_name["swing.growth_rate_1ps"]["result"] == expected
    assert growth is None or growth < 0.0


# ---------------------------------------------------------------------------------------------
# Issue 8 A.2: extremes at every integration step, at any log rate


@pytest.mark.skipif(LOG_FORMAT == "1",
                    reason="needs the per-step extremes in the log (issue 8 A.2, log format 2: the "
                    "kernel and writer branches)")
def test_scenario2_peaks_equal_the_full_rate_values_at_any_log_rate(call_slung,
                                                                    tmp_path: Path) -> None:
    """Scenario 2's tension and thrust peaks from a 100 Hz log equal the largest of a 1000 Hz
    log's samples (every 1 ms step) to 0.1 %: analyze must use the logged extremes (the
    100 Hz samples alone under-report them: 6.748 N against 7.264 N in the issue)."""
    full = _scenario(2)
    full["sim"]["log_rate_hz"] = 1000.0  # = 1 / dt: every integration step is a sample
    assert full["sim"]["dt_s"] == 0.001
    full_log, log = tmp_path / "full.mcap", tmp_path / "s2.mcap"
    assert call_slung("sim", _write_yaml(tmp_path / "full.yaml", full), "-q", "-o",
                      full_log)[0] == 0
    assert call_slung("sim", "--scenario", "2", "-q", "-o", log)[0] == 0
    record_full = read(full_log)
    tension_full = float(np.max(record_full.tension_n))
    thrust_full = float(np.max(record_full.thrust_n))
    sampled = read(log)
    # the 100 Hz samples miss the peak (the check that this test can fail)
    assert float(np.max(sampled.tension_n)) < tension_full * (1 - 0.001)
    code, doc, err = analyze_json(call_slung, log)
    assert code == 0, err
    m = doc["metrics"]
    assert m["tension.max_n"] == pytest.approx(tension_full, rel=1e-3)
    assert m["thrust.max_n"] == pytest.approx(thrust_full, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# Issue 8 A.3 / A.4: the real reason, and a status that must say the run completed


def test_a_criterion_on_an_undefined_metric_fails_with_the_reason(call_slung, logs: Logs) -> None:
    """The diverged run (0.4 s) has no decaying swing peaks: the criterion's message gives
    the count found, not a generic 'no value'."""
    code, doc, _ = analyze_json(call_slung, logs.diverged, "--min", "swing.damping_ratio=0.1",
                                "--max", "swing.settling_time_s=4")
    assert code == 1
    failed = {c["name"]: c["message"] for c in doc["criteria"] if not c["passed"]}
    assert "decaying swing peaks above the noise floor 0.001 (3 needed)" in \
        failed["swing.damping_ratio"]
    assert "never settled: the swing angle is" in failed["swing.settling_time_s"]


@pytest.mark.parametrize("status", [None, "finished", ""])
def test_a_log_with_a_missing_or_unknown_status_is_refused(call_slung, logs: Logs,
                                                           tmp_path: Path,
                                                           status: str | None) -> None:
    """The run status is required metadata: missing or unknown, the log is refused (exit 2,
    one line naming it), never judged."""
    def edit(name: str, data: dict[str, str]) -> dict[str, str]:
        if name == "slung.run":
            data.pop("status", None)
            if status is not None:
                data["status"] = status
        return data

    copy = copy_log(logs.s1, tmp_path / "copy.mcap", edit_metadata=edit)
    line = one_line_error(*call_slung("analyze", copy))
    assert "status" in line and str(copy) in line
    # the same copy with its status kept is read: the refusal is the status alone
    assert analyze_json(call_slung, copy_log(logs.s1, tmp_path / "ok.mcap"))[0] in (0, 1)


@pytest.mark.parametrize(("key", "value"), [
    ("stability_max_real_part_1ps", None), ("stability_max_real_part_1ps", "nan"),
    ("stability_max_real_part_1ps", "-inf"), ("stability_max_real_part_1ps", "text"),
    ("stability_max_real_part_1ps", ""), ("stability_max_real_part_1ps", "1" * 5000),
    ("stability_stable", None), ("stability_stable", "maybe"), ("simulated_s", "nan")])
def test_unreadable_run_metadata_is_refused(call_slung, logs: Logs, tmp_path: Path, key: str,
                                            value: str | None) -> None:
    """Issue 16, 6: missing or unreadable stability metadata was read as 'no result' and
    turned an unstable run's FAIL into PASS; now the log is refused (exit 2, one line)."""
    def edit(name: str, data: dict[str, str]) -> dict[str, str]:
        if name == "slung.run":
            data.pop(key, None)
            if value is not None:
                data[key] = value
        return data

    copy = copy_log(logs.s1, tmp_path / "copy.mcap", edit_metadata=edit)
    line = one_line_error(*call_slung("analyze", copy))
    assert key in line and len(line) < 300


def test_stability_false_fails_and_a_contradiction_is_refused(call_slung, logs: Logs,
                                                              tmp_path: Path) -> None:
    """An unstable hover check fails the run (scenario 1's log: alpha as shipped is stable;
    here the metadata says unstable with a positive real part, as an unstable run writes it);
    `stability_stable: false` beside a stable real part contradicts itself: refused."""
    def unstable(name: str, data: dict[str, str]) -> dict[str, str]:
        if name == "slung.run":
            data.update(stability_stable="false", stability_max_real_part_1ps="0.5")
        return data

    code, doc, _ = analyze_json(call_slung, copy_log(logs.s1, tmp_path / "u.mcap",
                                                     edit_metadata=unstable))
    assert code == 1 and "stability.max_real_part_1ps" in [
        c["name"] for c in doc["criteria"] if not c["passed"]]

    def contradiction(name: str, data: dict[str, str]) -> dict[str, str]:
        if name == "slung.run":
            data.update(stability_stable="false", stability_max_real_part_1ps="-0.5")
        return data

    line = one_line_error(*call_slung("analyze", copy_log(logs.s1, tmp_path / "c.mcap",
                                                          edit_metadata=contradiction)))
    assert "stability_stable" in line


def test_a_log_cut_short_is_refused(call_slung, logs: Logs, tmp_path: Path) -> None:
    """Issue 16, 7: a log with fewer samples than its run simulated (cut at 0.5 s of 3 s, or
    down to 0, 1 or 2 samples) passed; now refused, naming both counts."""
    from slungcli.log.schemas import EPOCH_NS

    for keep_s in (0.5, 0.0, 0.01, 0.02, -1.0):
        out = copy_log(logs.s1, tmp_path / f"cut-{keep_s}.mcap", keep_message=lambda topic, t,
                       keep_s=keep_s: topic != "/sample" or t - EPOCH_NS <= keep_s * 1e9 + 1)
        line = one_line_error(*call_slung("analyze", out))
        assert "samples" in line and "cut short" in line, (keep_s, line)


def test_a_log_without_its_mission_is_refused(call_slung, logs: Logs, tmp_path: Path) -> None:
    """Issue 16, 5: without its mission.json attachment a log lost its criteria (FAIL became
    'PASS: no limits set'); a slung log without its mission is not one: exit 2."""
    for keep in ((), ("mission.yaml",)):
        out = copy_log(logs.s1, tmp_path / f"no-mission-{len(keep)}.mcap", keep_attachments=keep)
        line = one_line_error(*call_slung("analyze", out))
        assert "mission" in line, line


# ---------------------------------------------------------------------------------------------
# Issue 8 E: --from / --to


def test_from_to_restricts_every_metric_and_is_shown(call_slung, logs: Logs) -> None:
    record = read(logs.s3_full)
    t = record.time_s
    lo, hi = 185.0, 235.0  # the hover after the path
    code, doc, err = analyze_json(call_slung, logs.s3_full, "--from", lo, "--to", hi)
    assert code in (0, 1), err
    assert doc["window"] == {"from_s": lo, "to_s": hi, "start_s": pytest.approx(lo),
                             "end_s": pytest.approx(hi)}
    assert "slung analyze: scenario-3 (t = 185 .. 235 s)" in err
    m = doc["metrics"]
    sel = (t >= lo) & (t <= hi)
    error = np.linalg.norm(record.load_position_m - record.reference_position_m, axis=1)
    assert m["tracking.final_m"] == pytest.approx(float(error[sel][-1]), abs=1e-9)
    assert m["tracking.max_m"] == pytest.approx(float(error[sel].max()), abs=1e-9)
    impulse = float(np.sum(0.5 * (record.thrust_n[sel][1:] + record.thrust_n[sel][:-1])
                           * np.diff(t[sel])))
    assert m["effort.thrust_impulse_ns"] == pytest.approx(impulse, rel=1e-9)
    assert m["swing.peak_deg"] <= float(swing_angle_deg(record)[sel].max()) + 0.5
    code, _, whole_err = analyze_json(call_slung, logs.s3_full)
    assert "(t = " not in whole_err


@pytest.mark.parametrize(("args", "words"), [
    (("--from", "30", "--to", "10"), "--from 30 must be before --to 10"),
    (("--from", "-1"), "--from: must be a time >= 0 s"),
    (("--from", "500"), "--from/--to: the window [500 s, end] holds 0 samples"),
])
def test_bad_windows_are_bad_input(call_slung, logs: Logs, args: tuple[str, ...],
                                   words: str) -> None:
    line = one_line_error(*call_slung("analyze", logs.s1, *args))
    assert words in line, line


# ---------------------------------------------------------------------------------------------
# Issue 8 B.5 / E: --plots writes the whole set or nothing


def test_plots_into_a_read_only_folder_is_bad_input_and_writes_nothing(call_slung, logs: Logs,
                                                                       tmp_path: Path) -> None:
    import os

    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        line = one_line_error(*call_slung("analyze", logs.s1, "--plots", folder))
        assert str(folder) in line and "no figure written" in line
        assert list(folder.iterdir()) == []
    finally:
        folder.chmod(0o755)
    assert [p.name for p in tmp_path.iterdir()] == ["ro"]  # no staging folder left


def test_plots_failing_midway_leave_no_partial_set(call_slung, logs: Logs, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """A full disk on the 5th figure: exit 2, one line, the folder as it was (an old figure
    set kept whole), no staging folder left."""
    import errno

    folder = tmp_path / "figs"
    folder.mkdir()
    old = {f"{name}.png": f"old {name}".encode() for name in FIGURES}
    for name, data in old.items():
        (folder / name).write_bytes(data)
    real_write = Path.write_bytes
    calls = {"n": 0}

    def write_bytes(self: Path, data: bytes) -> int:
        calls["n"] += 1
        if calls["n"] == 5:
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real_write(self, data)

    monkeypatch.setattr(Path, "write_bytes", write_bytes)
    code, out, err = call_slung("analyze", logs.s1, "--plots", folder)
    monkeypatch.undo()
    assert "slung analyze: scenario-1" in out  # the table came first; stderr: one line
    line = one_line_error(code, "", err)
    assert "No space left on device" in line and "no figure written" in line
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figs"]
    # and a failure while moving the set in puts the old files back
    real_replace = __import__("os").replace
    moves = {"n": 0}

    def replace(src: Any, dst: Any) -> None:
        moves["n"] += 1
        if moves["n"] == 6:
            raise OSError(errno.EIO, "Input/output error", str(dst))
        real_replace(src, dst)

    monkeypatch.setattr("os.replace", replace)
    code, out, err = call_slung("analyze", logs.s1, "--plots", folder)
    monkeypatch.undo()
    assert "Input/output error" in one_line_error(code, "", err)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figs"]
    # a new folder that cannot be filled is removed again
    fresh = tmp_path / "fresh"
    calls["n"] = 0
    monkeypatch.setattr(Path, "write_bytes", write_bytes)
    code, out, err = call_slung("analyze", logs.s1, "--plots", fresh)
    monkeypatch.undo()
    assert code == 2 and not fresh.exists()
