"""Speed and memory of `slung analyze` (issue 4, "Speed"; issue 8, B.3 and C.3).

Targets: the whole command on the scenario-3 log without plots at most 0.2 s (issue 15; issue 8
C.3 asked 0.25 s);
with all plots (`--plots DIR`) at most 5 s. Each time is the median of N runs of the command as
a subprocess after one warm-up (the machine is shared: a median, not the best). Memory: the peak
resident set (max RSS) of `slung analyze` on a 3600 s scenario-3 log, which the reader must
bring close to the numeric columns it holds (issue 8, B.3: 929 MB before); the note gives those
columns' size. When the command does not exist yet (`slung analyze --help` exits non-zero) this
says so ("analyze: not available yet") instead of failing. Either way it then times the library
functions the command uses (reading the log, the metrics, the plots) in process, to show where
the time goes.

    python bench/bench_analyze.py [--quick] [--no-memory]
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
BUILD = BENCH / "build"
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH.parent))

from bench_sim import Figure, best_of, load_text, slung_bin  # noqa: E402  (bench/: no package)

TARGET_TABLE_S = 0.2  # issue 15 (issue 8 C.3 asked 0.25 s)
TARGET_PLOTS_S = 5.0
LONG_DURATION_S = 3600.0  # the flight time of the log whose analysis memory is measured


def analyze_available() -> bool:
    proc = subprocess.run([slung_bin(), "analyze", "--help"], capture_output=True, text=True)
    return proc.returncode == 0


def scenario_log() -> Path:
    """The scenario-3 log, written afresh by `slung sim` into bench/build/ (the format may
    have changed since the last run)."""
    BUILD.mkdir(exist_ok=True)
    log = BUILD / "scenario-3-analyze.mcap"
    subprocess.run([slung_bin(), "sim", "--scenario", "3", "-o", str(log), "--quiet"],
                   check=True, capture_output=True)
    return log


CPU_S: list[float] = []  # CPU time (user + system) of each command timed


def time_command(argv: list[str], env: dict[str, str] | None = None) -> float:
    """Wall time of one run (its CPU time goes to CPU_S); exit 0 (all criteria pass) and 1 (one
    fails) are both results."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, env=env or dict(os.environ))
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU_S.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(argv)}: exit {proc.returncode}: {proc.stderr.strip()}")
    return elapsed


def median(values: list[float]) -> float:
    ordered = sorted(values)
    mid = len(ordered) // 2
    return ordered[mid] if len(ordered) % 2 else (ordered[mid - 1] + ordered[mid]) / 2


def max_rss_mib(argv: list[str]) -> tuple[float, int]:
    """Peak resident set of one run of argv (this child alone, from wait4), MiB; exit code."""
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_maxrss / 1024, proc.returncode  # ru_maxrss is in KiB on Linux


def memory_figure() -> Figure:
    """Max RSS of `slung analyze` on a 3600 s scenario-3 log (written first by `slung sim`)."""
    BUILD.mkdir(exist_ok=True)
    log = BUILD / "scenario-3-3600s.mcap"
    subprocess.run([slung_bin(), "sim", "--scenario", "3", "--duration", str(LONG_DURATION_S),
                    "-o", str(log), "--quiet"], check=True, capture_output=True)
    try:
        from slungcli.log.reader import read_run

        with log.open("rb") as handle:
            record = read_run(handle)
        columns_mib = sum(v.nbytes for v in vars(record).values()
                          if hasattr(v, "nbytes")) / 2**20
        peak, code = max_rss_mib([slung_bin(), "analyze", str(log)])
    finally:
        log.unlink(missing_ok=True)
    if code not in (0, 1):
        return Figure("analyze of a 3600 s log: max RSS", None, unit="MiB",
                      note=f"exit {code}")
    print(f"  slung analyze of a {LONG_DURATION_S:g} s scenario-3 log: max RSS {peak:.0f} MiB "
          f"(the record's arrays: {columns_mib:.0f} MiB)")
    return Figure(f"analyze of a {LONG_DURATION_S:g} s log: max RSS", peak, unit="MiB",
                  note=f"record arrays {columns_mib:.0f} MiB")


def command_figures(log: Path, repeats: int, plot_repeats: int) -> list[Figure]:
    argv = [slung_bin(), "analyze", str(log)]
    time_command(argv)  # warm-up
    load = load_text()
    CPU_S.clear()
    times = [time_command(argv) for _ in range(repeats)]
    table_s, cpu = median(times), median(CPU_S)
    print(f"  slung analyze LOG: {table_s:.3f} s (median of {repeats} after 1 warm-up; best "
          f"{min(times):.3f} s; median CPU time {cpu:.3f} s; {load})")
    figures = [Figure(f"analyze, whole command, no plots (median of {repeats})", table_s,
                      TARGET_TABLE_S, note=f"best {min(times):.3f} s, CPU time {cpu:.2f} s; "
                      f"{load.split(' (')[0]}")]
    # A user's machine keeps the bytecode of slung's own modules; this environment may not
    # (PYTHONDONTWRITEBYTECODE), so show that case too: bytecode kept under bench/build.
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        env_pyc = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env_pyc["PYTHONPYCACHEPREFIX"] = str(BUILD / "pycache")
        time_command(argv, env_pyc)  # warm-up: writes the .pyc files
        pyc_s = median([time_command(argv, env_pyc) for _ in range(repeats)])
        print(f"  same, with .pyc files kept (PYTHONDONTWRITEBYTECODE unset): {pyc_s:.3f} s "
              f"(median of {repeats})")
        figures.append(Figure(f"  same, .pyc kept (median of {repeats})", pyc_s,
                              TARGET_TABLE_S))
    plots = Path(tempfile.mkdtemp(prefix="plots-", dir=BUILD))
    try:
        argv_plots = [*argv, "--plots", str(plots)]
        time_command(argv_plots)
        plots_s = min(time_command(argv_plots) for _ in range(plot_repeats))
        n_png = len(list(plots.glob("*.png")))
    finally:
        shutil.rmtree(plots, ignore_errors=True)
    print(f"  slung analyze LOG --plots DIR: {plots_s:.3f} s (best of {plot_repeats} after 1 "
          f"warm-up), {n_png} PNG files")
    return [*figures, Figure(f"analyze --plots, whole command (best of {plot_repeats})",
                             plots_s, TARGET_PLOTS_S, note=f"{n_png} PNGs")]


def library_breakdown(log: Path) -> None:
    """In-process times of the parts of analyze: read the topics, compute, plot."""
    try:
        from slungcli.analysis.params import params_from_mission
        from slungcli.analysis.run_metrics import compute_metrics
        from slungcli.log.reader import READ_TOPICS, read_run

        data = log.read_bytes()
        topics = list(READ_TOPICS)
        t0 = time.perf_counter()
        import mcap.reader  # noqa: F401

        import_s = time.perf_counter() - t0
        read_s, record = best_of(lambda: read_run(io.BytesIO(data), topics), 2, 0)
        print(f"  in process: read_run (topics {topics}): {read_s:.3f} s (best of 2; "
              f"importing mcap took {import_s:.3f} s)")
        params = params_from_mission(record.mission_json)
        metrics_s, metrics = best_of(lambda: compute_metrics(record, params), 3)
        print(f"  in process: compute_metrics: {metrics_s:.3f} s (best of 3)")
        from slungcli.analysis.figures.run import write_plots

        folder = Path(tempfile.mkdtemp(prefix="plots-", dir=BUILD))
        try:
            t0 = time.perf_counter()
            write_plots(record, metrics, folder)
            plots_s = time.perf_counter() - t0
            n_png = len(list(folder.glob("*.png")))
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        print(f"  in process: write_plots: {plots_s:.3f} s (one call, matplotlib import "
              f"included), {n_png} PNG files")
    except Exception as exc:  # the modules may still be changing: a breakdown, not a figure
        print(f"  in-process breakdown skipped: {type(exc).__name__}: {exc}")


def run(quick: bool = False, memory: bool = True) -> list[Figure]:
    print("== slung analyze of the scenario-3 log")
    log = scenario_log()
    if not analyze_available():
        print("  analyze: not available yet (`slung analyze --help` exits non-zero)")
        library_breakdown(log)
        return [Figure("analyze, whole command, no plots", None, TARGET_TABLE_S,
                       note="not available yet"),
                Figure("analyze --plots, whole command", None, TARGET_PLOTS_S,
                       note="not available yet")]
    figures = command_figures(log, 3 if quick else 7, 1)
    library_breakdown(log)
    if memory:
        figures.append(memory_figure())
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--no-memory", action="store_true",
                        help="skip the memory figure (it flies and analyzes a 3600 s run)")
    args = parser.parse_args()
    for f in run(args.quick, memory=not args.no_memory):
        print(f"{f.name}: {f.value} (target {f.target}) {f.verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
