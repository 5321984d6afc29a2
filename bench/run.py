"""`make bench`: every speed, memory and size figure of issues 3, 4, 8, 10, 11, 15, 18 and
19, then one table with the targets.

Runs bench_sim.py (the `slung sim` process, the kernel against its Python reference, the long
hover, where the time goes), bench_flight.py (every real-flight feature against plain scenario
3), bench_log.py (the scenario-3 log: size, float64 floor, messages per sample, the writer and
the reader against the mcap library; the memory of long flights), `slung --help`,
bench_analyze.py (`slung analyze`, its memory on a 3600 s log) and bench_sweep.py (`slung
sweep`: the cost per run on top of the kernel, 1000 runs of scenario 3 with -j 2, mode check,
Dask, memory), bench_fastest.py (`slung plan --fastest` on scenario 3 with two limits).
Always exits 0: a missed target is a figure to act on, not a broken build. About
five minutes on the 2-core machine (the sweep's 1000 runs are two and a half of them); --quick
(fewer repeats, 100 sweep runs, no long-flight memory) about two. Figures are best of N or
medians (N is in each name) and are pessimistic when other jobs load the machine: the load is
printed at the start, at the end and beside the whole-process times.

    python bench/run.py [--quick]
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH.parent))

import bench_analyze  # noqa: E402  (bench/ is not a package)
import bench_fastest  # noqa: E402
import bench_flight  # noqa: E402
import bench_log  # noqa: E402
import bench_sim  # noqa: E402
import bench_sweep  # noqa: E402
import bench_winch  # noqa: E402
from bench_sim import Figure, load_text  # noqa: E402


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


def library_shares(figures: list[Figure]) -> list[Figure]:
    """Issue 15: use the mcap library wherever it costs at most 10 % of a command's time. The
    library's writer and reader on the scenario-3 log's messages (bench_log.py) over the whole
    `slung sim --scenario 3` and `slung analyze` processes (medians) of this run."""
    by_name = {f.name.split(" (")[0]: f for f in figures}
    pairs = ((bench_log.MCAP_WRITER, "sim --scenario 3, whole process, warm", "slung sim"),
             (bench_log.MCAP_READER, "analyze, whole command, no plots", "slung analyze"))
    out = []
    for library, command, label in pairs:
        a, b = by_name.get(library.split(" (")[0]), by_name.get(command)
        if a is None or b is None or a.value is None or b.value is None:
            continue
        out.append(Figure(f"mcap library's share of {label} (same messages / the command)",
                          a.value / b.value, unit="", note="the issue: the library where it "
                          "costs <= 10 % of a command"))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (for a quick look)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    print(f"slung benchmarks: Python {platform.python_version()} ({sys.executable}), "
          f"{platform.machine()}; {load_text()}")
    figures = bench_sim.run(quick=args.quick)
    figures += bench_flight.run(quick=args.quick)
    figures += bench_log.run(quick=args.quick, memory=not args.quick)
    figures += bench_winch.run(quick=args.quick)
    figures.append(help_figure(5 if args.quick else 11))
    figures += bench_analyze.run(quick=args.quick, memory=not args.quick)
    figures += bench_sweep.run(quick=args.quick)
    figures += library_shares(figures)
    print("== slung plan --fastest (bench_fastest.py)")
    figures += bench_fastest.figures(1 if args.quick else 2)
    print(f"\n(done in {time.perf_counter() - t0:.0f} s; {load_text()})")
    print_table(figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
