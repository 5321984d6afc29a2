"""`slung sweep` speed (issue 11): scenario 3 sweeps with -j 2, the cost per run on top of the
kernel, parallel efficiency, mode check per core, Dask LocalCluster against -j 2, memory per
worker.

    python bench/bench_sweep.py [--runs 1000] [--quick]

- kernel: the time spent in `kernel.rk4_run` of one scenario-3 run (240 s of flight), in
  process; per run (serial): `runner.execute` of one run (mission, simulation, metrics,
  verdict) in process, best of N; on top of the kernel: the difference, in wall time and in
  the thread's CPU time (steadier on a loaded machine);
- -j 2: a random sweep of scenario 3 over load mass and cable length through
  `session.run_sweep` (spawn pool, table written), wall time; parallel efficiency: serial time
  per run x runs / (2 x wall);
- mode check: checks per second with -j 1 (one core);
- Dask: the same sweep (fewer runs) on a LocalCluster of 2 workers against -j 2;
- memory: the largest worker's peak RSS after a sweep of N and of 4N short runs (no growth).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH.parent))
sys.path.insert(0, str(BENCH))

from bench_sim import Figure, load_text  # noqa: E402

TARGET_OVERHEAD_MS = 12.0  # issue 15 (22 ms before, when runs were rounded to log values)

SWEEP = """\
scenario: 3
method: random
runs: {runs}
seed: 1
vary:
  vehicle.load_mass_kg: {{uniform: [0.1, 0.4]}}
  vehicle.cable_length_m: {{uniform: [0.5, 1.5]}}
{extra}
"""


def _spec(folder: Path, runs: int, extra: str = "", name: str = "s.yaml"):
    from slungcli.sweep.spec import load_sweep_file

    path = folder / name
    path.write_text(SWEEP.format(runs=runs, extra=extra))
    return load_sweep_file(path)


def kernel_and_overhead(folder: Path, repeats: int = 3) -> tuple[float, float, float, float]:
    """(kernel s, whole run s) of one scenario-3 run, wall time, best of `repeats`; then the
    same two in CPU time of this thread (a run is single-threaded: on a loaded machine its CPU
    time is the steadier measure of what it costs)."""
    from slungcli.sim import closed_loop, kernel
    from slungcli.sweep.runner import execute, tasks, tune_malloc

    tune_malloc()  # as in every sweep worker (run_batch)
    spec = _spec(folder, 3)
    task = tasks(spec)[0]
    spent = [0.0, 0.0]
    real = kernel.rk4_run

    def timed(*args, **kwargs):
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            return real(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t0
            spent[1] += time.thread_time() - c0

    best = [float("inf")] * 4
    closed_loop.kernel.rk4_run = timed
    try:
        execute(spec, task)  # warm
        for _ in range(repeats):
            spent[:] = [0.0, 0.0]
            t0, c0 = time.perf_counter(), time.thread_time()
            execute(spec, task)
            measured = (spent[0], time.perf_counter() - t0, spent[1], time.thread_time() - c0)
            best = [min(a, b) for a, b in zip(best, measured, strict=True)]
    finally:
        closed_loop.kernel.rk4_run = real
    return best[0], best[1], best[2], best[3]


def sweep_wall(folder: Path, runs: int, jobs: int, dask: str | None = None,
               extra: str = "") -> float:
    return sweep_run(folder, runs, jobs, dask, extra)[0]


def sweep_run(folder: Path, runs: int, jobs: int, dask: str | None = None,
              extra: str = "") -> tuple[float, float]:
    """(wall s, the sum of the rows' wall_s: the time the workers spent inside runs)."""
    from slungcli.sweep import session

    spec = _spec(folder, runs, extra, name=f"s{runs}{jobs}{dask}.yaml")
    t0 = time.perf_counter()
    outcome = session.run_sweep(spec, folder / f"r{runs}-{jobs}-{dask}.csv", jobs=jobs,
                                dask=dask)
    return time.perf_counter() - t0, sum(r["wall_s"] for r in outcome.rows)


_MEMORY = """
import resource, sys
from pathlib import Path
sys.path.insert(0, {repo!r})
from slungcli.sweep import session
from slungcli.sweep.spec import load_sweep_file
spec = load_sweep_file({path!r})
session.run_sweep(spec, Path({out!r}), jobs=2)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)
"""


def worker_peak_mb(folder: Path, runs: int) -> float:
    """The largest worker's peak RSS (MB) after a sweep of `runs` 20-s runs, in a fresh
    process (its children are the workers only)."""
    path = folder / f"m{runs}.yaml"
    path.write_text(SWEEP.format(runs=runs, extra="") .replace(
        "vary:\n", "vary:\n  sim.duration_s: {values: [20.0]}\n"))
    code = _MEMORY.format(repo=str(BENCH.parent), path=str(path), out=str(folder / "m.csv"))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return float(proc.stdout.strip().splitlines()[-1])


def run(runs: int = 1000, quick: bool = False) -> list[Figure]:
    print("== slung sweep (scenario 3, 240 s of flight per run)")
    figures = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        k, whole, k_cpu, whole_cpu = kernel_and_overhead(folder, 3 if quick else 7)
        print(f"  one run in process: {whole * 1e3:.1f} ms, of which the kernel "
              f"{k * 1e3:.1f} ms: {(whole - k) * 1e3:.1f} ms on top; CPU time {whole_cpu * 1e3:.1f}"
              f" ms, kernel {k_cpu * 1e3:.1f} ms: {(whole_cpu - k_cpu) * 1e3:.1f} ms on top "
              f"({load_text()})")
        figures.append(Figure("sweep: per run on top of the kernel (scenario 3, wall)",
                              (whole - k) * 1e3, TARGET_OVERHEAD_MS, unit="ms",
                              note=f"run {whole * 1e3:.0f} ms, kernel {k * 1e3:.0f} ms"))
        figures.append(Figure("sweep: per run on top of the kernel (scenario 3, CPU)",
                              (whole_cpu - k_cpu) * 1e3, TARGET_OVERHEAD_MS, unit="ms",
                              note=f"run {whole_cpu * 1e3:.0f} ms, kernel {k_cpu * 1e3:.0f} ms"))
        n = 60 if quick else runs
        wall, inside = sweep_run(folder, n, 2)
        scaled = wall * 1000 / n
        efficiency = whole * n / (2 * wall)
        busy = inside / (2 * wall)
        print(f"  {n} runs, -j 2: {wall:.1f} s ({n / wall:.1f} runs/s); parallel efficiency "
              f"{100 * efficiency:.0f}% (against {whole * 1e3:.0f} ms per run serial); the "
              f"workers spent {100 * busy:.0f}% of the wall time inside runs (the rest: pool "
              f"start, validation, hand-over), {inside / n * 1e3:.0f} ms per run there")
        figures.append(Figure(f"sweep: 1000 runs of scenario 3, -j 2 ({n} measured)", scaled,
                              45.0))
        figures.append(Figure("sweep: parallel efficiency -j 2 (1 - efficiency)",
                              1 - efficiency, 0.15, unit="",
                              note=f"efficiency {100 * efficiency:.0f}%; workers inside runs "
                              f"{100 * busy:.0f}% of the time (a loaded machine slows both)"))
        m = 200 if quick else 1000
        check_wall = sweep_wall(folder, m, 1, extra="mode: check")
        rate = m / check_wall
        print(f"  mode check, -j 1: {m} checks in {check_wall:.2f} s = {rate:.0f} checks/s")
        figures.append(Figure("sweep: mode check, s per 200 checks on one core",
                              200 / rate, 1.0, note=f"{rate:.0f} checks/s"))
        d = 30 if quick else 200
        try:
            import dask.distributed  # noqa: F401

            local = sweep_wall(folder, d, 2)
            on_dask = sweep_wall(folder, d, 2, dask="local")
            print(f"  {d} runs: -j 2 {local:.1f} s, Dask LocalCluster (2 workers) "
                  f"{on_dask:.1f} s = {on_dask / local:.2f}x")
            figures.append(Figure("sweep: Dask LocalCluster 2 workers / -j 2", on_dask / local,
                                  1.25, unit="x"))
        except ImportError:
            figures.append(Figure("sweep: Dask LocalCluster 2 workers / -j 2", None, 1.25,
                                  unit="x", note="dask not installed"))
        small, big = (30, 120) if quick else (100, 400)
        a, b = worker_peak_mb(folder, small), worker_peak_mb(folder, big)
        print(f"  worker peak RSS: {a:.0f} MB after {small} runs, {b:.0f} MB after {big}")
        figures.append(Figure(f"sweep: worker peak RSS growth {small} -> {big} runs", b - a,
                              10.0, unit="MB", note=f"{a:.0f} -> {b:.0f} MB"))
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for f in run(args.runs, args.quick):
        value = "n/a" if f.value is None else f"{f.value:.3g} {f.unit}".strip()
        print(f"{f.verdict:5} {f.name}: {value} (target {f.target} {f.unit}) {f.note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
