"""The run log of scenario 3 (log format 3, issue 15 "Targets"): its size against the float64
floor, messages per sample, the writer and the reader against the mcap library on the same
messages, and the peak memory of long flights.

Figures, all on the real scenario-3 run (simulated once in this process):
- the log's size (target <= 8.5 MB) and what it is made of (chunks, message indexes, the rest;
  each topic's messages compressed alone);
- the float64 floor: the run's /sample numbers alone (the layout's values matrix,
  `sample.numbers_of`: n samples x every double of the message) as float64 bytes, zstd at the
  writer's level and at level 19, sample-major (as in the messages) and field-major (each
  signal's samples together, the best a columnar layout could do); the log's size over it;
- messages per sample (target <= 1.6): every message of the log over the /sample messages;
- `encode_run` (best of N) against the same messages (read back from the log) written through
  `mcap.writer.Writer` with zstd chunks of the same size, the loop alone;
- `read_run` of the log (best of N) against `mcap.reader` with mcap-protobuf-support decoding
  the same /sample and /events messages to protobuf objects (no numbers gathered: a floor for
  any reader built on the library);
- peak memory of `slung sim --scenario 3` for 900 s and 7200 s (the log is streamed).

    python bench/bench_log.py [--quick] [--no-memory]
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH.parent))

from bench_sim import Figure, best_of  # noqa: E402  (bench/ is not a package)

SIZE_TARGET_MB = 8.5
MESSAGES_PER_SAMPLE_TARGET = 1.6
ENCODE_TARGET_S = 0.3  # issue 8: encoding the scenario-3 log
MEMORY_TARGET_MB = 200  # issue 8 B.3, for 7200 s of scenario 3
# the names of the library figures (run.py sets them against the whole commands' times)
MCAP_WRITER = "log: mcap.writer.Writer, the same messages (the loop)"
MCAP_READER = "log: mcap reader + mcap-protobuf-support, the same messages"


def scenario3_record():
    from slungcli.mission import load_mission_file, scenario_path
    from slungcli.sim.closed_loop import run_loop as simulate

    mission = load_mission_file(scenario_path(3))
    text = Path(mission.source).read_text(encoding="utf-8")
    return simulate(mission, mission_yaml=text).record


def floor_figures(record, size: int, quick: bool) -> list[Figure]:
    """The float64 floor of /sample under zstd, and the log's size over it (quick: the slow
    field-major level 19 is left out)."""
    import numpy as np
    import zstandard

    from slungcli.log.record import features_of
    from slungcli.log.sample import layout_of, numbers_of
    from slungcli.log.writer import ZSTD_LEVEL

    values = np.ascontiguousarray(numbers_of(layout_of(features_of(record)), record),
                                  dtype=np.float64)
    rows = values.tobytes()
    columns = np.asfortranarray(values).tobytes(order="F")
    sizes: dict[tuple[str, int], int] = {}
    for level in (ZSTD_LEVEL, 19):
        packer = zstandard.ZstdCompressor(level=level)
        for name, raw in (("sample-major", rows), ("field-major", columns)):
            if not (quick and level == 19 and name == "field-major"):
                sizes[name, level] = len(packer.compress(raw))
    print(f"  float64 floor: /sample's numbers alone, {values.shape[0]} samples x "
          f"{values.shape[1]} doubles = {len(rows) / 1e6:.2f} MB raw; zstd:")
    for (name, level), n in sizes.items():
        print(f"    level {level:>2}, {name:<12}: {n / 1e6:.2f} MB (the log is "
              f"{size / n:.2f}x it)")
    field_19 = sizes.get(("field-major", 19))
    floor = sizes["sample-major", 19]  # the issue's floor: the messages' order, best zstd
    return [Figure(f"log: float64 floor of /sample, zstd {ZSTD_LEVEL} (the writer's level)",
                   sizes["sample-major", ZSTD_LEVEL] / 1e6, unit="MB",
                   note=f"sample-major; field-major {sizes['field-major', ZSTD_LEVEL] / 1e6:.2f} "
                   "MB"),
            Figure("log: float64 floor of /sample, zstd 19", floor / 1e6, unit="MB",
                   note="sample-major" + (f"; field-major {field_19 / 1e6:.2f} MB"
                                          if field_19 else "")),
            Figure("log: scenario-3 size / float64 floor (zstd 19)", size / floor, unit="x",
                   note="the issue expects about 1.3x")]


def size_figures(data: bytes) -> tuple[list[Figure], dict[str, int]]:
    """Size of the log, what it is made of, and messages per sample."""
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data)).get_summary()
    chunks = sum(c.compressed_size for c in summary.chunk_indexes)
    raw = sum(c.uncompressed_size for c in summary.chunk_indexes)
    index = sum(c.message_index_length for c in summary.chunk_indexes)
    stats = summary.statistics
    counts = {summary.channels[k].topic: v for k, v in stats.channel_message_counts.items()}
    per_sample = stats.message_count / counts["/sample"]
    size = len(data)
    print(f"  scenario-3 log: {size / 1e6:.2f} MB: {len(summary.chunk_indexes)} chunks "
          f"{chunks / 1e6:.2f} MB ({raw / 1e6:.1f} MB of protobuf messages, zstd), message "
          f"indexes {index / 1e6:.2f} MB ({stats.message_count} messages x 16 bytes), the rest "
          f"{(size - chunks - index) / 1e6:.2f} MB")
    print(f"  messages: {', '.join(f'{t} {n}' for t, n in counts.items())}: "
          f"{per_sample:.3f} per sample")
    print("  each topic's messages alone, zstd in pieces of the writer's chunk size: "
          + ", ".join(f"{t} {raw_mb:.2f} -> {packed_mb:.2f} MB"
                      for t, (raw_mb, packed_mb) in topic_sizes(data).items()))
    return [Figure("log: size, scenario 3", size / 1e6, SIZE_TARGET_MB, unit="MB",
                   note=f"chunks {chunks / 1e6:.2f} MB, message indexes {index / 1e6:.2f} MB"),
            Figure("log: messages per sample, scenario 3", per_sample,
                   MESSAGES_PER_SAMPLE_TARGET, unit="",
                   note=f"{stats.message_count} messages, {counts['/sample']} samples")], counts


def topic_sizes(data: bytes) -> dict[str, tuple[float, float]]:
    """Per topic: its messages' bytes (MB) and those compressed alone as the writer would (zstd
    at its level, CHUNK_BYTES pieces): what each topic costs in the log."""
    import zstandard
    from mcap.reader import make_reader

    from slungcli.log.writer import CHUNK_BYTES, ZSTD_LEVEL

    by_topic: dict[str, list[bytes]] = {}
    for _, channel, message in make_reader(io.BytesIO(data)).iter_messages(
            log_time_order=False):
        by_topic.setdefault(channel.topic, []).append(message.data)
    packer = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
    out = {}
    for topic, messages in by_topic.items():
        raw = b"".join(messages)
        packed = sum(len(packer.compress(raw[k : k + CHUNK_BYTES]))
                     for k in range(0, len(raw), CHUNK_BYTES))
        out[topic] = (len(raw) / 1e6, packed / 1e6)
    return out


def mcap_writer_s(data: bytes, repeats: int) -> float:
    """The log's messages (read back first) written again through mcap.writer.Writer, zstd
    (its fixed level 3, against the writer's 1), chunks of the writer's size: the best time of
    the add_message loop and finish."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    from slungcli.log.writer import CHUNK_BYTES

    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    messages = [(m.channel_id, m.log_time, m.data, m.publish_time, m.sequence)
                for _, _, m in reader.iter_messages(log_time_order=False)]

    def write() -> int:
        out = io.BytesIO()
        writer = Writer(out, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        writer.start("", "bench")
        for schema in summary.schemas.values():
            writer.register_schema(schema.name, schema.encoding, schema.data)
        for channel in summary.channels.values():
            writer.register_channel(channel.topic, channel.message_encoding, channel.schema_id)
        for channel, log_time, body, publish_time, sequence in messages:
            writer.add_message(channel, log_time, body, publish_time, sequence)
        writer.finish()
        return out.tell()

    seconds, _ = best_of(write, repeats, warmup=0)
    return seconds


def mcap_reader_s(data: bytes, repeats: int) -> float:
    """mcap.reader + mcap-protobuf-support: every /sample and /events message decoded to a
    protobuf object (best time)."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    def read() -> int:
        reader = make_reader(io.BytesIO(data), decoder_factories=[DecoderFactory()])
        return sum(1 for _ in reader.iter_decoded_messages(topics=["/sample", "/events"]))

    seconds, _ = best_of(read, repeats, warmup=0)
    return seconds


def speed_figures(record, data: bytes, repeats: int) -> list[Figure]:
    from slungcli.log.reader import read_run
    from slungcli.log.writer import encode_run

    t0 = time.perf_counter()
    encode_run(record)
    first = time.perf_counter() - t0
    encode_s, _ = best_of(lambda: encode_run(record), repeats, warmup=0)
    library_s = mcap_writer_s(data, max(1, repeats // 2))
    print(f"  encode_run ({record.n_samples} samples): first call {first:.3f} s, best of "
          f"{repeats} {encode_s:.3f} s; the same messages through mcap.writer.Writer (zstd "
          f"chunks, the loop alone): {library_s:.3f} s = {library_s / encode_s:.1f}x")
    read_s, _ = best_of(lambda: read_run(io.BytesIO(data)), repeats)
    try:
        library_read_s = mcap_reader_s(data, max(1, repeats // 2))
        read_note = (f"mcap reader + mcap-protobuf-support decoding the same messages "
                     f"{library_read_s:.3f} s = {library_read_s / read_s:.1f}x")
    except ImportError as error:
        library_read_s, read_note = None, f"mcap-protobuf-support missing: {error}"
    print(f"  read_run (/sample, /events): best of {repeats} {read_s:.3f} s; {read_note}")
    figures = [Figure(f"log: encode_run, scenario 3 (best of {repeats})", encode_s,
                      ENCODE_TARGET_S, note=f"first call {first:.3f} s"),
               Figure(MCAP_WRITER, library_s, note=f"{library_s / encode_s:.1f}x encode_run")]
    figures.append(Figure(f"log: read_run, scenario 3 (best of {repeats})", read_s))
    if library_read_s is not None:
        figures.append(Figure(MCAP_READER, library_read_s,
                              note=f"{library_read_s / read_s:.1f}x read_run"))
    return figures


def sim_peak_mb(duration_s: float, out: Path) -> float:
    """Peak memory (VmHWM, MB) of a whole `slung sim --scenario 3` process (the log streamed
    as it is simulated: it should not grow with the duration)."""
    code = (
        "import resource, sys\n"
        "from slungcli import cli\n"
        "sys.argv = ['slung', 'sim', '--scenario', '3', '--duration', sys.argv[1], '-q', '-o',"
        " sys.argv[2]]\n"
        "try:\n    cli.main()\nexcept SystemExit:\n    pass\n"
        "try:\n"
        "    hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]\n"
        "    print(int(hwm.split()[1]) / 1024)\n"
        "except OSError:\n"
        "    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(BENCH.parent)}
    proc = subprocess.run([sys.executable, "-c", code, str(duration_s), str(out)], env=env,
                          capture_output=True, text=True, timeout=600, check=True)
    return float(proc.stdout.split()[-1])


def memory_figures(durations: tuple[int, ...]) -> list[Figure]:
    import tempfile

    figures = []
    with tempfile.TemporaryDirectory() as folder:
        for duration in durations:
            peak = sim_peak_mb(duration, Path(folder) / "run.mcap")
            print(f"  slung sim --scenario 3 --duration {duration}: peak memory {peak:.0f} MB")
            figures.append(Figure(f"sim --scenario 3 --duration {duration}: peak memory", peak,
                                  MEMORY_TARGET_MB, unit="MB"))
    return figures


def run(quick: bool = False, memory: bool = True) -> list[Figure]:
    from slungcli.log.writer import encode_run

    print("== the scenario-3 log (format 3)")
    t0 = time.perf_counter()
    record = scenario3_record()
    data = encode_run(record)
    print(f"  simulated and encoded in {time.perf_counter() - t0:.2f} s")
    figures, _ = size_figures(data)
    figures += floor_figures(record, len(data), quick)
    figures += speed_figures(record, data, 3 if quick else 5)
    if memory:
        figures += memory_figures((900, 7200))
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--no-memory", action="store_true",
                        help="skip the peak memory of slung sim for 900 s and 7200 s")
    args = parser.parse_args()
    for f in run(args.quick, memory=not args.no_memory):
        print(f"{f.verdict:5} {f.name}: {f.value} {f.unit} (target {f.target}) {f.note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
