"""An independent reader of slung's logs: tests/js/check.mjs (Node: @mcap/core's indexed and
stream readers, protobufjs decoding each message from the log's own FileDescriptorSet; nothing
of slung's) reads every message of real logs, and every number of /sample it decodes equals the
simulator's float64 bit for bit.

The runs: scenario 3 (a paper run: no real-flight feature), missions/delivery.yaml, which has
every real-flight feature (hybrid cable, motors, wind, measured: the parts `motors`, `wind`,
`measured` and the hybrid cable's fields of `cable`), and missions/slack-snap.yaml for its
events (`/events`, between samples). Skipped when node or npm is missing; runs
`npm install` into tests/js when its node_modules is missing.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from slungcli import load_mission, scenario, simulate
from slungcli.log.export import TIME_COLUMN, record_columns
from slungcli.log.fields import FEATURES, PHASE_FIELD
from slungcli.log.record import features_of
from slungcli.log.schemas import EPOCH_NS

REPO = Path(__file__).resolve().parents[1]
JS_DIR = REPO / "tests" / "js"
WAYPOINT_FIELD = "reference.waypoint"  # the log's waypoint number beside the phase enum


def _short(mission, seconds: float):
    return dataclasses.replace(mission, sim=dataclasses.replace(mission.sim,
                                                                duration_s=seconds))


@pytest.fixture(scope="module")
def node() -> str:
    node, npm = shutil.which("node"), shutil.which("npm")
    if not node or not npm:
        pytest.skip("node or npm is not installed")
    modules = JS_DIR / "node_modules"
    if not ((modules / "@mcap" / "core").exists() and (modules / "protobufjs").exists()):
        try:
            subprocess.run([npm, "install", "--no-audit", "--no-fund", "--silent"], cwd=JS_DIR,
                           check=True, capture_output=True, timeout=300)
        except (subprocess.SubprocessError, OSError) as error:
            pytest.skip(f"npm install failed in tests/js: {error}")
    return node


def _check(node: str, path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([node, "check.mjs", str(path)], cwd=JS_DIR, capture_output=True,
                          text=True, timeout=120)


def _number(value) -> float:
    # check.mjs writes the doubles JSON cannot ("-0", "NaN", ...) as strings
    return float(value)


MISSIONS = REPO / "slungcli" / "missions"
RUNS = {
    "scenario3": lambda: _short(scenario(3), 1.0),
    "delivery": lambda: _short(load_mission(MISSIONS / "delivery.yaml"), 2.0),
    # events (foxglove.Log) between samples: slack at 0.611 s, snap, the phase at 2.7745... s
    "slack-snap": lambda: _short(load_mission(MISSIONS / "slack-snap.yaml"), 3.0),
    "winch-delivery": lambda: _short(load_mission(MISSIONS / "winch-delivery.yaml"), 1.0),
}


@functools.cache
def _run(name: str):
    return simulate(RUNS[name]())


@pytest.fixture(scope="module", params=sorted(RUNS))
def run(request):
    return _run(request.param)


def test_the_runs_cover_every_real_flight_feature_and_events() -> None:
    # the delivery run is here for its features, slack-snap for its events: the test must not
    # silently lose them
    covered = set(features_of(_run("delivery").record)) | set(
        features_of(_run("winch-delivery").record))
    assert covered == set(FEATURES)
    assert len(_run("slack-snap").record.events) >= 3


def test_node_reads_every_message_and_the_same_numbers(node: str, run, tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    path.write_bytes(run.log_bytes())
    result = _check(node, path)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    record = run.record
    n = record.n_samples
    assert n > 50
    assert report["topics"]["/sample"] == n
    # /tf and /scene at the display rate: on every stride-th sample, the first included
    stride = round(float(record.metadata["log_rate_hz"])
                   / float(record.metadata["visual_rate_hz"]))
    assert stride == 4  # 100 Hz and the default 25 Hz: this test's runs
    assert report["topics"]["/tf"] == report["topics"]["/scene"] == (n - 1) // stride + 1
    assert report["topics"].get("/events", 0) == len(record.events)
    assert report["messages"] == sum(report["topics"].values())
    assert report["metadata"] == ["slung.run", "slung.scene"]
    assert report["attachments"] == ["mission.yaml", "mission.json"]

    times = np.array([int(t) for t in report["sample_log_time_ns"]], dtype=np.int64)
    expected_times = EPOCH_NS + np.array([round(t * 1e9) for t in record.time_s],
                                         dtype=np.int64)
    assert np.array_equal(times, expected_times)

    sample = report["sample"]
    columns = record_columns(record)
    names = [c for c in columns if c not in (TIME_COLUMN, PHASE_FIELD)]
    assert sorted(sample) == sorted([*names, PHASE_FIELD, WAYPOINT_FIELD])
    compared = 0
    for name in names:
        want = columns[name]
        assert len(sample[name]) == n, name
        if want.dtype == bool:
            got = np.array(sample[name])
            assert got.dtype == bool and np.array_equal(got, want), name
        else:
            got = np.array([_number(v) for v in sample[name]], dtype=np.float64)
            exact = np.ascontiguousarray(want, dtype=np.float64).view(np.uint64)
            assert np.array_equal(got.view(np.uint64), exact), name
        compared += 1
    assert compared == len(names) > 50
    # the phase: the enum's value name and the waypoint number (0 unless in a waypoint phase)
    for got_phase, got_waypoint, want in zip(sample[PHASE_FIELD], sample[WAYPOINT_FIELD],
                                             columns[PHASE_FIELD], strict=True):
        word, _, number = want.partition(" ")
        assert (got_phase, got_waypoint) == (word.upper(), int(number or 0))


def test_node_refuses_a_timestamp_off_its_log_time_and_an_unknown_field(
        node: str, tmp_path: Path) -> None:
    # the checks of check.mjs can fail: the same log with one /sample message changed
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader
    from reader_logs import rewrite

    data = _run("scenario3").log_bytes()
    schema = next(s for s in make_reader(io.BytesIO(data)).get_summary().schemas.values()
                  if s.name == "slung.Sample")
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("slung.Sample"))

    def shift(topic: str, sequence: int, log_time: int, body: bytes):
        if topic == "/sample" and sequence == 3:
            message = cls.FromString(body)
            message.timestamp.nanos += 1
            return log_time, message.SerializeToString()
        return log_time, body

    def extra(topic: str, sequence: int, log_time: int, body: bytes):
        # field 99, a varint: in no schema of the log
        return log_time, body + (bytes([0x98, 0x06, 0x01]) if topic == "/sample"
                                 and sequence == 5 else b"")

    for edit, message in ((shift, "timestamp"), (extra, "field 99 is not in slung.Sample")):
        path = tmp_path / f"{edit.__name__}.mcap"
        path.write_bytes(rewrite(data, edit))
        result = _check(node, path)
        assert result.returncode == 1 and message in result.stderr, result.stderr
    path = tmp_path / "same.mcap"
    path.write_bytes(rewrite(data))
    assert _check(node, path).returncode == 0
