"""Log format 3: the /sample layout against the protobuf library, exact float64 for every field
of real runs (decoded by mcap-protobuf-support, an independent reader), the message counts and
order, determinism."""

from __future__ import annotations

import dataclasses
import io
import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from slungcli import analyze, load_mission, scenario, simulate
from slungcli.log import wire
from slungcli.log.fields import FEATURES, FIELDS, columns_of, fields_of
from slungcli.log.record import features_of
from slungcli.log.sample import PHASES, layout_of, phase_code
from slungcli.log.schemas import EPOCH_NS, SCHEMA_NAMES, TOPICS, schema_data
from slungcli.log.writer import LogWriter, encode_run

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "slungcli" / "missions"


def _message_class(features: tuple[str, ...]):
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(
            schema_data("slung.Sample", features)).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("slung.Sample"))


def _all_feature_sets():
    for k in range(len(FEATURES) + 1):
        yield from itertools.combinations(FEATURES, k)


@pytest.mark.parametrize("features", list(_all_feature_sets()))
def test_sample_bytes_are_what_the_protobuf_library_writes(features) -> None:
    """With every number non-zero (the library leaves zeros out), the layout's bytes are the
    library's serialisation of the same values, from the schema the log carries; with zeros,
    the library reads them back as zeros."""
    layout = layout_of(features)
    cls = _message_class(features)
    rng = np.random.default_rng(len(features))
    n = 4
    values = rng.normal(size=(n, layout.n_doubles)) * 1e3
    small = np.ones((n, len(layout.small)), np.uint8)
    small[:, -1] = PHASES.index("waypoint") + 1
    words = np.full((n, 1), 7, np.uint32)
    log_ns = EPOCH_NS + np.array([0, 40_000_000, 990_000_000, 1_000_000_123])
    rows, lengths = layout.encode(values, small, words, log_ns)
    for k in range(n):
        data = rows[k, : lengths[k]].tobytes()
        message = cls.FromString(data)
        assert message.SerializeToString() == data
        assert message.timestamp.ToNanoseconds() == log_ns[k]
        assert message.reference.waypoint == 7
        column = 0
        for f in layout.numeric:
            value = getattr(getattr(message, f.part), f.leaf)
            if f.kind == "scalar":
                got = [value]
            elif f.kind == "rotors":
                got = list(value)
            else:
                got = [getattr(value, a) for a in ("xyz" if f.kind == "vector" else "wxyz")]
            assert got == values[k, column : column + len(got)].tolist(), f.name
            column += len(got)
    zeros, _ = layout.encode(np.zeros((1, layout.n_doubles)), np.zeros_like(small[:1]),
                             np.zeros((1, 1), np.uint32), log_ns[:1])
    message = cls.FromString(zeros[0, : lengths[0]].tobytes())
    assert message.load.position.x == 0.0 and message.reference.phase == 0
    # every field of the table the run has is in the schema, and nothing else
    names = {f"{fd.name}" for fd in cls.DESCRIPTOR.fields}
    assert names == {f.part for f in fields_of(features)} | {"timestamp"}


def test_schemas_are_complete_file_descriptor_sets() -> None:
    for name in SCHEMA_NAMES:
        fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data(name, FEATURES))
        files = [fd.name for fd in fds.file]
        pool = descriptor_pool.DescriptorPool()
        for fd in fds.file:
            for dep in fd.dependency:
                assert dep in files[: files.index(fd.name)], (name, dep)
            pool.Add(fd)
        assert pool.FindMessageTypeByName(name).full_name == name


def test_phase_codes_round_trip() -> None:
    from slungcli.log.sample import phase_name

    for name in ("tracking", "hover", "waypoint 1", "waypoint 12", "settling", "lowering",
                 "resting", "released", "climbing"):
        assert phase_name(*phase_code(name)) == name
    with pytest.raises(ValueError):
        phase_code("waypoint x")


# ------------------------------------------------------------------------- real runs

def _short(mission, seconds: float):
    return dataclasses.replace(mission, sim=dataclasses.replace(mission.sim,
                                                                duration_s=seconds))


RUNS = {
    "scenario1": lambda: _short(scenario(1), 2.0),
    "scenario2": lambda: _short(scenario(2), 2.0),
    "scenario3": lambda: _short(scenario(3), 2.0),
    "delivery": lambda: _short(load_mission(MISSIONS / "delivery.yaml"), 1.0),
    "hover-gust": lambda: _short(load_mission(MISSIONS / "hover-gust.yaml"), 1.0),
    "slack-snap": lambda: _short(load_mission(MISSIONS / "slack-snap.yaml"), 3.0),
    "winch-delivery": lambda: _short(load_mission(MISSIONS / "winch-delivery.yaml"), 1.0),
}


@pytest.fixture(scope="module", params=sorted(RUNS))
def run_and_log(request):
    run = simulate(RUNS[request.param]())
    return run, run.log_bytes()


def _bits(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)


def test_every_number_is_the_simulators_bit_for_bit(run_and_log) -> None:
    """Decoded by mcap-protobuf-support (the protobuf library, from the log's own schema), every
    numeric field of every /sample message is the simulator's float64, bit for bit."""
    run, data = run_and_log
    record = run.record
    reader = make_reader(io.BytesIO(data), decoder_factories=[DecoderFactory()])
    decoded = [m for _, ch, _, m in reader.iter_decoded_messages(topics=["/sample"])]
    assert len(decoded) == record.n_samples
    for f in fields_of(features_of(record)):
        expected = np.asarray(getattr(record, f.attr))
        got = []
        for m in decoded:
            value = getattr(getattr(m, f.part), f.leaf)
            if f.kind in ("scalar", "bool"):
                got.append(float(value))
            elif f.kind == "rotors":
                got.append(list(value))
            else:
                got.append([getattr(value, a) for a in ("xyz" if f.kind == "vector" else "wxyz")])
        assert np.array_equal(_bits(got), _bits(expected)), f.name
    times = [m.timestamp.ToNanoseconds() for m in decoded]
    assert np.array_equal((np.array(times) - EPOCH_NS) / 1e9, record.time_s)


def test_analyze_of_the_run_equals_analyze_of_its_log(run_and_log, tmp_path: Path) -> None:
    run, data = run_and_log
    path = tmp_path / "run.mcap"
    path.write_bytes(data)
    in_memory, from_log = analyze(run), analyze(path)
    assert in_memory.metrics == from_log.metrics  # == : the same bits, no tolerance
    assert in_memory.passed == from_log.passed


def test_messages_per_sample_order_and_times(run_and_log) -> None:
    run, data = run_and_log
    record = run.record
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert sorted(ch.topic for ch in summary.channels.values()) == sorted(TOPICS)
    assert all(ch.message_encoding == "protobuf" for ch in summary.channels.values())
    assert all(s.encoding == "protobuf" for s in summary.schemas.values())
    n = record.n_samples
    stride = round(float(record.metadata["log_rate_hz"])
                   / float(record.metadata["visual_rate_hz"]))
    counts = {summary.channels[c].topic: k
              for c, k in summary.statistics.channel_message_counts.items()}
    assert counts["/sample"] == n
    assert counts["/tf"] == counts["/scene"] == -(-n // stride)
    assert counts["/scene/static"] == int(record.time_s[-1]) + 1
    assert counts.get("/events", 0) == len(record.events)
    if n >= 100:
        assert (counts["/sample"] + counts["/tf"] + counts["/scene"]) / n <= 1.6
    last, order, sequences = 0, [], {}
    for _, channel, message in reader.iter_messages(log_time_order=False):
        assert message.log_time >= last and message.publish_time == message.log_time
        last = message.log_time
        seq = sequences.setdefault(channel.topic, 0)
        assert message.sequence == seq
        sequences[channel.topic] = seq + 1
        order.append(channel.topic)
    # at a displayed sample: /sample, then /tf (before /scene: the 3D view needs the frame)
    first = [t for t in order if t in ("/sample", "/tf", "/scene")][:3]
    assert first == ["/sample", "/tf", "/scene"]


def test_the_same_run_gives_the_same_bytes_and_pieces_do_not_matter() -> None:
    mission = RUNS["slack-snap"]()
    first, second = simulate(mission).log_bytes(), simulate(mission).log_bytes()
    assert first == second
    record = simulate(mission).record
    for cut in (1, 7, 333):
        out = io.BytesIO()
        writer = LogWriter(out, record.phase_names, record.reference_path_m, record.waypoints_m,
                           record.cable_length_m, features=features_of(record),
                           visual_stride=4)
        from slungcli.log.writer import _Piece

        for start in range(0, record.n_samples, cut):
            rows = slice(start, start + cut)
            piece = _Piece(record, {name: np.asarray(getattr(record, name))[rows] for name in
                                    ("time_s", "phase_index", *(f.attr for f in FIELDS))})
            events = [e for e in record.events
                      if record.time_s[rows][0] <= e.time_s
                      and (start + cut >= record.n_samples or e.time_s < record.time_s[
                          min(start + cut, record.n_samples - 1)])]
            writer.add(piece, events)
        writer.finish(record.metadata, record.mission_yaml, record.mission_json)
        assert out.getvalue() == first, cut


@pytest.mark.fallback
def test_the_pure_python_kernel_writes_the_same_bytes(tmp_path: Path) -> None:
    """`slung sim` with the compiled kernel and with SLUNG_PURE_PYTHON=1: identical logs."""
    import os

    paths = []
    for pure in ("0", "1"):
        path = tmp_path / f"s{pure}.mcap"
        env = {**os.environ, "SLUNG_PURE_PYTHON": pure}
        if pure == "0":
            env.pop("SLUNG_PURE_PYTHON")
        subprocess.run([sys.executable, "-m", "slungcli", "sim", "--scenario", "3",
                        "--duration", "0.5", "-o", str(path), "--quiet"], check=True, env=env,
                       capture_output=True)
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_visual_rate() -> None:
    from slungcli.mission import MissionError

    mission = _short(scenario(3), 1.0)
    for rate, stride in ((None, 4), (50.0, 2), (100.0, 1), (10.0, 10)):
        m = dataclasses.replace(mission, sim=dataclasses.replace(mission.sim,
                                                                 visual_rate_hz=rate))
        data = simulate(m).log_bytes()
        summary = make_reader(io.BytesIO(data)).get_summary()
        counts = {summary.channels[c].topic: k
                  for c, k in summary.statistics.channel_message_counts.items()}
        assert counts["/tf"] == -(-101 // stride), rate
    for bad in (30.0, 200.0):
        with pytest.raises(MissionError, match=r"sim\.visual_rate_hz"):
            mission.with_values({"sim.visual_rate_hz": bad})


def test_columns_are_the_tables() -> None:
    columns = columns_of(FEATURES)
    assert columns[0] == "time_s" and "quad.orientation.w" in columns
    assert columns.index("quad.orientation.w") < columns.index("quad.orientation.x")
    assert "reference.phase" in columns and "motors.speed_radps[3]" in columns
    assert len(set(columns)) == len(columns)


def test_template_finds_its_numbers() -> None:
    """A template of a library message has each sentinel number once, and filling it with the
    numbers gives the library's bytes for them (the /tf message of two samples)."""
    from slungcli.log import visual

    rng = np.random.default_rng(3)
    values = rng.normal(size=(3, 10))
    log_ns = EPOCH_NS + np.array([0, 40_000_000, 960_000_000])
    rows, lengths = wire.fill_rows(visual.tf_template, values, log_ns)
    for k in range(3):
        sec, nanos = divmod(int(log_ns[k]), 1_000_000_000)
        assert rows[k, : lengths[k]].tobytes() == visual._tf_message(
            values[k].tolist(), sec, nanos)


def test_encode_refuses_what_a_log_cannot_hold() -> None:
    record = simulate(_short(scenario(3), 0.1)).record
    bad = record.tension_n.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="tension_n"):
        encode_run(dataclasses.replace(record, tension_n=bad))
    with pytest.raises(ValueError, match="shape"):
        encode_run(dataclasses.replace(record, tension_n=bad[:-1]))
