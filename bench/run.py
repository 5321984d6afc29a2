"""`make bench`: every speed, memory and size figure of issues 3, 4, 8, 10, 11 and 19, then one
table with the targets.

Runs bench_sim.py (the `slung sim` process, the kernel against its Python reference, the long
hover, the log of the real run, where the time goes), bench_log.py (the log encoder on a
synthetic record, the memory of long flights), the scenario-3 log's size and what it is made of,
`slung --help`, bench_analyze.py (`slung analyze`, its memory on a 3600 s log) and
bench_sweep.py (`slung sweep`: 1000 runs of scenario 3 with -j 2, mode check, Dask, memory).
Always exits 0: a missed target is a figure to act on, not a broken build. About four minutes
on the 2-core machine (the sweep's 1000 runs are two and a half of them); figures are best of
N or medians (N is in each name) and are pessimistic when other jobs load the machine (the
load is printed).

    python bench/run.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH.parent))

import bench_analyze  # noqa: E402  (bench/ is not a package)
import bench_flight  # noqa: E402
import bench_sim  # noqa: E402
import bench_sweep  # noqa: E402
import bench_winch  # noqa: E402
from bench_sim import Figure  # noqa: E402


def load_text() -> str:
    try:
        one, five, _ = os.getloadavg()
    except OSError:
        return "load unknown"
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def log_figures() -> list[Figure]:
    """bench_log.py as it is (its own synthetic record), without its slow json.dumps baseline."""
    print("== the log encoder on bench_log.py's synthetic record")
    proc = subprocess.run([sys.executable, str(BENCH / "bench_log.py"), "--no-baseline"],
                          capture_output=True, text=True)
    for line in proc.stdout.splitlines():
        print(f"  {line}")
    match = re.search(r"encode_run: ([0-9.]+) s", proc.stdout)
    if match is None:
        print(f"  bench_log.py failed (exit {proc.returncode}): {proc.stderr.strip()[-500:]}")
        return [Figure("log: encode_run, synthetic record (bench_log.py)", None, 0.3,
                       note="bench_log.py failed")]
    figures = [Figure("log: encode_run, synthetic record (bench_log.py, best of 3)",
                      float(match.group(1)), 0.3)]
    for duration in ("900", "7200"):
        peak = re.search(rf"--duration {duration}: peak memory ([0-9.]+) MB", proc.stdout)
        figures.append(Figure(f"sim --scenario 3 --duration {duration}: peak memory",
                              float(peak.group(1)) if peak else None, 200.0, unit="MB",
                              note="" if peak else "not measured"))
    return figures


def help_figure(repeats: int) -> Figure:
    """`slung --help` as a whole process (median): the CLI must not import heavy modules."""
    import statistics
    import tempfile

    slung = str(Path(sys.executable).with_name("slung"))
    times = []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats + 1):
            t0 = time.perf_counter()
            subprocess.run([slung, "--help"], capture_output=True, cwd=folder, check=True)
            times.append(time.perf_counter() - t0)
    return Figure(f"slung --help, whole process (median of {repeats})",
                  statistics.median(times[1:]), 0.15)


def size_figures() -> list[Figure]:
    """The scenario-3 log's size, and what it is made of: the compressed chunks (the numbers
    in JSON) and the Message Index records (16 bytes per message, never compressed, which
    Foxglove's indexed reader needs)."""
    import tempfile

    from mcap.reader import make_reader

    slung = str(Path(sys.executable).with_name("slung"))
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "s3.mcap"
        subprocess.run([slung, "sim", "--scenario", "3", "-o", str(log), "--quiet"],
                       capture_output=True, check=True)
        size = log.stat().st_size
        with log.open("rb") as handle:
            summary = make_reader(handle).get_summary()
    chunks = sum(c.compressed_size for c in summary.chunk_indexes)
    raw = sum(c.uncompressed_size for c in summary.chunk_indexes)
    index = sum(c.message_index_length for c in summary.chunk_indexes)
    messages = summary.statistics.message_count
    print(f"== the scenario-3 log: {size / 1e6:.2f} MB: chunks {chunks / 1e6:.2f} MB "
          f"({raw / 1e6:.1f} MB of JSON, zstd), message indexes {index / 1e6:.2f} MB "
          f"({messages} messages x 16 bytes), the rest {(size - chunks - index) / 1e6:.2f} MB")
    return [Figure("log size, scenario 3", size / 1e6, 3.5, unit="MB",
                   note=f"message indexes {index / 1e6:.2f} MB, chunks {chunks / 1e6:.2f} MB")]


def format_value(f: Figure) -> str:
    if f.value is None:
        return "-"
    if f.unit == "x":
        return f"{f.value:.2f}x"
    if f.unit == "":
        return f"{f.value:.2g}"
    if f.unit in ("MiB", "MB"):
        return f"{f.value:.2f} {f.unit}" if f.value < 20 else f"{f.value:.0f} {f.unit}"
    if f.unit in ("ns", "ms"):
        return f"{f.value:.0f} {f.unit}" if f.unit == "ns" else f"{f.value:.1f} ms"
    return f"{f.value:.3f} s"


def format_target(f: Figure) -> str:
    if f.target is None:
        return ""
    if f.unit == "x":
        return f"<= {f.target:g}x"
    if f.unit == "":
        return f"<= {f.target:g}"
    if f.unit in ("MiB", "MB", "ms", "ns"):
        return f"<= {f.target:g} {f.unit}"
    return f"<= {f.target:g} s"


def print_table(figures: list[Figure]) -> None:
    width = max(len(f.name) for f in figures)
    print()
    print(f"{'figure':<{width}}  {'measured':>10}  {'target':>9}  result  note")
    print("-" * (width + 40))
    for f in figures:
        print(f"{f.name:<{width}}  {format_value(f):>10}  {format_target(f):>9}  "
              f"{f.verdict:<6}  {f.note}")
    misses = [f for f in figures if f.verdict == "MISS"]
    skipped = [f for f in figures if f.verdict == "SKIP"]
    print(f"\n{sum(f.verdict == 'PASS' for f in figures)} PASS, {len(misses)} MISS, "
          f"{len(skipped)} SKIP")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (for a quick look)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    print(f"slung benchmarks: Python {platform.python_version()} ({sys.executable}), "
          f"{platform.machine()}; {load_text()}")
    figures = bench_sim.run(quick=args.quick)
    figures += bench_flight.run(quick=args.quick)
    figures += bench_winch.run(quick=args.quick)
    figures += log_figures()
    figures += size_figures()
    figures.append(help_figure(5 if args.quick else 11))
    figures += bench_analyze.run(quick=args.quick)
    figures += bench_sweep.run(quick=args.quick)
    print(f"\n(done in {time.perf_counter() - t0:.0f} s; {load_text()})")
    print_table(figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
