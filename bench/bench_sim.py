"""Speed of `slung sim --scenario 3` (issue 3, "Speed"): the process, the loop, the log.

Figures (each best of N or median of N, N printed; the log of the run: bench_log.py):
- the whole `slung sim --scenario 3 -o FILE --quiet` process, start to written file, warm caches
  (median, with the machine's load) and as on a fresh install: nothing is compiled at run time
  (the C kernel is built by pip), so the cold case is a run with no bytecode cache at all
  (PYTHONPYCACHEPREFIX pointing to a new, empty folder: every module of slung and its
  dependencies is compiled from source);
- a 180 s flight (`--duration 180`), next to the baselines the issue cites;
- the integration loop alone: slung's kernel (the function `simulate` calls) over all 240,277
  steps, in ns per step (no copy of the physics lives in bench/: the kernel is compared with the
  Python reference below);
- the Python reference (sim/rk4.py, the pure-Python fallback) over a short span, extrapolated,
  its agreement with the kernel and the kernel's speed-up over it;
- where the time of the process goes: a phase breakdown and imports by package.

    python bench/bench_sim.py [--quick] [--profile]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
BUILD = BENCH / "build"
sys.path.insert(0, str(ROOT))

SCENARIO = 3
TARGET_PROCESS_S = 0.35  # issue 15: `slung sim --scenario 3`, whole process
FLIGHT_S_BASELINE = 180.0
# the baselines on this 2-core machine (not run here)
BASELINES = (("udaan (200 Hz)", 29.0), ("RotorPy (1 kHz)", 312.0))
FALLBACK_STEPS = 2000


@dataclass(frozen=True)
class Figure:
    """One measured number for the final table; seconds unless `unit` says otherwise."""

    name: str
    value: float | None  # None: not measured (the note says why)
    target: float | None = None
    unit: str = "s"
    note: str = ""

    @property
    def verdict(self) -> str:
        if self.value is None:
            return "SKIP"
        if self.target is None:
            return "-"
        return "PASS" if self.value <= self.target else "MISS"


def load_text() -> str:
    """The machine's load, for beside a timing (a busy machine inflates every wall time)."""
    try:
        one, five, _ = os.getloadavg()
    except OSError:
        return "load unknown"
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def median(values: list[float]) -> float:
    ordered = sorted(values)
    mid = len(ordered) // 2
    return ordered[mid] if len(ordered) % 2 else (ordered[mid - 1] + ordered[mid]) / 2


def slung_bin() -> str:
    """The `slung` console script of the interpreter running this (the project's venv)."""
    candidate = Path(sys.executable).parent / "slung"
    return str(candidate) if candidate.exists() else shutil.which("slung") or "slung"


def best_of(fn: Callable[[], object], repeats: int, warmup: int = 1) -> tuple[float, object]:
    """Best wall time of `repeats` calls after `warmup` untimed ones; and the last result."""
    result = None
    for _ in range(warmup):
        result = fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


# ---------------------------------------------------------------------------------------------
# The whole process


def _sim_argv(out: Path, *extra: str) -> list[str]:
    return [slung_bin(), "sim", "--scenario", str(SCENARIO), "-o", str(out), "--quiet", *extra]


CPU_S: list[float] = []  # CPU time (user + system) of each process timed, for the report


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def time_process(env: dict[str, str], out: Path, *extra: str) -> float:
    """Wall time of one `slung sim` subprocess, start to exit (the file is written by then).

    Its CPU time goes to CPU_S: on a loaded machine it is the steadier of the two numbers.
    """
    out.unlink(missing_ok=True)
    cpu0 = _children_cpu_s()
    t0 = time.perf_counter()
    proc = subprocess.run(_sim_argv(out, *extra), env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    CPU_S.append(_children_cpu_s() - cpu0)
    if proc.returncode != 0 or not out.is_file() or out.stat().st_size == 0:
        raise RuntimeError(f"slung sim failed (exit {proc.returncode}): {proc.stderr.strip()}")
    return elapsed


def _timed_runs(n: int, env: dict[str, str], out: Path, *extra: str) -> tuple[list[float], float]:
    """n runs: their wall times and the median CPU time among them."""
    CPU_S.clear()
    times = [time_process(env, out, *extra) for _ in range(n)]
    return times, median(CPU_S)


def process_figures(repeats: int, fresh_repeats: int) -> list[Figure]:
    BUILD.mkdir(exist_ok=True)
    out = BUILD / "scenario-3.mcap"
    env = dict(os.environ)
    figures = []

    time_process(env, out)  # warm-up
    load = load_text()
    times, cpu = _timed_runs(repeats, env, out)
    warm = median(times)
    print(f"  warm caches, median of {repeats} after 1 warm-up: {warm:.3f} s "
          f"(all: {', '.join(f'{t:.2f}' for t in times)}; median CPU time {cpu:.3f} s; {load})")
    # issue 15: at most 0.35 s on an idle 2-core machine (issue 8 asked 0.4 s, issue 3 1 s)
    figures.append(Figure(f"sim --scenario 3, whole process, warm (median of {repeats})", warm,
                          TARGET_PROCESS_S, note=f"best {min(times):.3f} s, CPU time {cpu:.2f} "
                          f"s; {load.split(' (')[0]}"))

    # a user's machine keeps the bytecode of slung's own modules; this environment may not
    # (PYTHONDONTWRITEBYTECODE), so show that case too: bytecode kept under bench/build
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        env_pyc = {k: v for k, v in env.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env_pyc["PYTHONPYCACHEPREFIX"] = str(BUILD / "pycache")
        time_process(env_pyc, out)  # warm-up: writes the .pyc files
        n = max(2, repeats - 2)
        times, cpu = _timed_runs(n, env_pyc, out)
        print(f"  warm, with .pyc files kept (PYTHONDONTWRITEBYTECODE unset), median of {n}: "
              f"{median(times):.3f} s (median CPU time {cpu:.3f} s)")
        figures.append(Figure(f"  same, .pyc kept (median of {n})", median(times),
                              TARGET_PROCESS_S, note=f"CPU time {cpu:.2f} s"))

    fresh = []
    CPU_S.clear()
    for _ in range(fresh_repeats):
        cache = Path(tempfile.mkdtemp(prefix="pycache-", dir=BUILD))
        try:
            cold = {k: v for k, v in env.items() if k != "PYTHONDONTWRITEBYTECODE"}
            fresh.append(time_process({**cold, "PYTHONPYCACHEPREFIX": str(cache)}, out))
        finally:
            shutil.rmtree(cache, ignore_errors=True)
    print(f"  as on a fresh install (no bytecode cache: everything compiled from source), best of "
          f"{fresh_repeats}: {min(fresh):.3f} s (all: {', '.join(f'{t:.2f}' for t in fresh)}; "
          f"least CPU time {min(CPU_S):.3f} s)")
    figures.append(Figure(f"sim --scenario 3, whole process, no bytecode cache (best of "
                          f"{fresh_repeats})", min(fresh), 3.0,
                          note=f"CPU time {min(CPU_S):.2f} s"))

    n = max(2, repeats - 2)
    times, cpu = _timed_runs(n, env, out, "--duration", str(FLIGHT_S_BASELINE))
    short = min(times)
    print(f"  a {FLIGHT_S_BASELINE:g} s flight (--duration {FLIGHT_S_BASELINE:g}, 1 kHz), best "
          f"of {n}: {short:.3f} s (least CPU time {cpu:.3f} s)")
    for name, seconds in BASELINES:
        print(f"    {name}: ~{seconds:g} s for the same 180 s (issue's figure, not run here): "
              f"slung is {seconds / short:.0f}x faster")
    figures.append(Figure(f"180 s flight, whole process (best of {n})", short, None,
                          note=f"udaan ~29 s, RotorPy ~312 s: {BASELINES[0][1] / short:.0f}x, "
                          f"{BASELINES[1][1] / short:.0f}x faster"))
    return figures


# ---------------------------------------------------------------------------------------------
# The loop: slung's kernel against the same loop in C


@dataclass
class LoopSetup:
    """Everything `_run_rk4` hands the kernel for scenario 3."""

    x0: np.ndarray
    p: np.ndarray
    dt: float
    n_steps: int
    stride: int
    mode: int
    table: np.ndarray
    tolerances: np.ndarray


def loop_setup() -> LoopSetup:
    from slungcli.mission import load_mission_file, scenario_path
    from slungcli.sim.model import initial_state_vector, parameters
    from slungcli.sim.rk4 import T_STOP_ABOVE
    from slungcli.sim.setup import log_stride, n_steps_of, reference_table

    mission = load_mission_file(scenario_path(SCENARIO))
    ini = mission.initial_state
    x0, _ = initial_state_vector(ini.load_position_m, ini.load_velocity_mps,
                                 ini.cable_direction, ini.cable_angular_velocity_radps,
                                 ini.attitude, ini.body_rate_radps)
    n_steps = n_steps_of(mission)
    mode, table, _ = reference_table(mission, n_steps)
    tolerances = np.zeros(3)
    tolerances[T_STOP_ABOVE] = 0.0 if mission.sim.allow_load_above else 1.0
    p = np.ascontiguousarray(parameters(mission.vehicle, mission.controller).vector)
    return LoopSetup(x0, p, mission.sim.dt_s, n_steps, log_stride(mission), mode,
                     np.ascontiguousarray(table, dtype=float), tolerances)


@dataclass
class LoopArrays:
    x: np.ndarray
    carry: np.ndarray
    log_x: np.ndarray
    log_u: np.ndarray
    log_ref: np.ndarray
    log_phase: np.ndarray
    log_tension: np.ndarray
    events: np.ndarray
    log_extremes: np.ndarray


def loop_arrays(s: LoopSetup, n_steps: int) -> LoopArrays:
    n_log = n_steps // s.stride + 1
    return LoopArrays(s.x0.copy(), np.zeros(8, dtype=np.int64), np.zeros((n_log, 19)),
                      np.zeros((n_log, 10)), np.zeros((n_log, 9)), np.zeros(n_log, np.int64),
                      np.zeros(n_log), np.zeros((4096, 3)), np.zeros((n_log, 9)))


def slung_kernel() -> tuple[Callable, str]:
    """The RK4 loop `simulate` runs, and what it is."""
    from slungcli.sim import kernel

    what = "C extension via ctypes (kernel.rk4_run)" if kernel.COMPILED else "pure Python"
    return kernel.rk4_run, what


def run_kernel(fn: Callable, s: LoopSetup, n_steps: int | None = None,
               a: LoopArrays | None = None) -> LoopArrays:
    """All steps in one call (steps 0..n_steps-1 and the sample at n_steps), as one chunk."""
    n = s.n_steps if n_steps is None else n_steps
    a = loop_arrays(s, s.n_steps) if a is None else a
    fn(a.x, s.p, s.dt, 0, n if n < s.n_steps else s.n_steps + 1, s.n_steps, s.stride, s.mode,
       s.table, s.tolerances, a.carry, a.log_x, a.log_u, a.log_ref, a.log_phase, a.log_tension,
       a.log_extremes, a.events)
    return a


def time_loop(call: Callable[[LoopArrays], LoopArrays], s: LoopSetup, repeats: int
              ) -> tuple[float, LoopArrays]:
    """Best of `repeats` after a warm-up; fresh arrays for each run, allocated (and their pages
    touched) outside the timed call."""
    call(loop_arrays(s, s.n_steps))
    best, a = float("inf"), None
    for _ in range(repeats):
        a = loop_arrays(s, s.n_steps)
        for array in (a.log_x, a.log_u, a.log_ref, a.log_phase, a.log_tension, a.events,
                      a.log_extremes):
            array.fill(0)
        t0 = time.perf_counter()
        call(a)
        best = min(best, time.perf_counter() - t0)
    return best, a


def bare_steps_s(s: LoopSetup, repeats: int) -> float | None:
    """The floor of the loop: the same number of steps of the closed loop's arithmetic alone
    (control + RK4 step, the compiled functions the kernel calls, in one C call:
    `slung_bare_steps`), with none of the kernel's bookkeeping; None without the kernel."""
    import ctypes

    from slungcli.sim import kernel

    lib = getattr(kernel, "_LIB", None)
    bare = getattr(lib, "slung_bare_steps", None) if lib is not None else None
    if bare is None:
        return None
    dbl_p = ctypes.POINTER(ctypes.c_double)
    bare.restype = None
    bare.argtypes = [dbl_p, dbl_p, dbl_p, ctypes.c_double, ctypes.c_int64]
    ref = np.ascontiguousarray(s.table[-1])  # hover at the final point: the same arithmetic
    best = float("inf")
    for _ in range(repeats):
        x = s.x0.copy()
        t0 = time.perf_counter()
        bare(x.ctypes.data_as(dbl_p), ref.ctypes.data_as(dbl_p), s.p.ctypes.data_as(dbl_p),
             s.dt, s.n_steps)
        best = min(best, time.perf_counter() - t0)
    return best


def loop_figures(repeats: int) -> list[Figure]:
    """The kernel over every step of scenario 3 against its floor, the same steps' arithmetic
    alone in one C call (its speed-up over the Python reference is in `fallback_figures`)."""
    s = loop_setup()
    fn, what = slung_kernel()
    print(f"  scenario 3: {s.n_steps} steps at dt {s.dt:g} s, log every {s.stride} steps, "
          f"reference table {s.table.shape[0]} x {s.table.shape[1]}")
    t_kernel, _ = time_loop(lambda a: run_kernel(fn, s, a=a), s, repeats)
    per_step = t_kernel / s.n_steps
    print(f"  slung kernel [{what}]: {t_kernel:.4f} s (best of {repeats}, warm), "
          f"{per_step * 1e9:.0f} ns/step, so ~{per_step * 180_000:.3f} s per 180 s of flight "
          f"at 1 kHz")
    figures = [Figure(f"loop: slung kernel, {s.n_steps} steps (best of {repeats})", t_kernel,
                      note=what)]
    figures.append(Figure("loop: slung kernel per step", per_step * 1e9, unit="ns", note=what))
    floor = bare_steps_s(s, repeats)
    if floor is not None:
        print(f"  floor: the same {s.n_steps} steps' control + RK4 arithmetic alone: "
              f"{floor:.4f} s ({floor / s.n_steps * 1e9:.0f} ns/step)")
        figures.append(Figure("loop: kernel / floor (control + RK4 alone, same steps)",
                              t_kernel / floor, 2.0, unit="x",
                              note=f"floor {floor / s.n_steps * 1e9:.0f} ns/step"))
    return figures


# ---------------------------------------------------------------------------------------------
# Long hovers (issue 8, C.1): cost linear in flight time


def hover_figures(repeats: int) -> list[Figure]:
    """`simulate` of scenario 1 for 900 s and 3600 s in this process, best of `repeats` each:
    the ratio 3600 s / (4 x 900 s) must be at most 1.3. (Before state components were flushed
    below model.TINY_STATE, errors decayed into subnormal numbers and it was ~15x.)"""
    import dataclasses

    from slungcli.mission import load_mission_file, scenario_path
    from slungcli.sim.closed_loop import run_loop

    m = load_mission_file(scenario_path(1))
    times = {}
    for duration_s in (900.0, 3600.0):
        mm = dataclasses.replace(m, sim=dataclasses.replace(m.sim, duration_s=duration_s))
        times[duration_s], _ = best_of(lambda mm=mm: run_loop(mm), repeats, warmup=0)
    ratio = times[3600.0] / (4.0 * times[900.0])
    print(f"  scenario 1 hover, run_loop() in process, best of {repeats}: 900 s in "
          f"{times[900.0]:.3f} s, 3600 s in {times[3600.0]:.3f} s; 3600 s / (4 x 900 s) = "
          f"{ratio:.2f} (target <= 1.3)")
    return [Figure(f"hover 3600 s / (4 x 900 s), scenario 1 (best of {repeats})", ratio, 1.3,
                   unit="x", note=f"900 s: {times[900.0]:.2f} s, 3600 s: {times[3600.0]:.2f} s")]


# ---------------------------------------------------------------------------------------------
# The pure-Python fallback, in a child process with every compiled path switched off


def fallback_child(n_steps: int, repeats: int) -> None:
    """Run by the parent with SLUNG_PURE_PYTHON=1 NUMBA_DISABLE_JIT=1; prints one JSON line."""
    from slungcli.sim.rk4 import rk4_run

    s = loop_setup()
    seconds, a = best_of(lambda: run_kernel(rk4_run, s, n_steps), repeats, warmup=0)
    print(json.dumps({"seconds": seconds, "x": a.x.tolist(), "log_x": a.log_x[:a.carry[3]]
                      .tolist()}))


def fallback_figures(n_steps: int = FALLBACK_STEPS, repeats: int = 2) -> list[Figure]:
    env = {**os.environ, "SLUNG_PURE_PYTHON": "1", "NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run([sys.executable, __file__, "--fallback-child", str(n_steps),
                           str(repeats)], env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"  pure-Python fallback failed: {proc.stderr.strip()[-500:]}")
        return [Figure("pure-Python fallback", None, note="failed")]
    child = json.loads(proc.stdout.strip().splitlines()[-1])
    s = loop_setup()
    fn, _ = slung_kernel()
    t_kernel, a = best_of(lambda: run_kernel(fn, s, n_steps), 3)
    diff = float(np.max(np.abs(np.array(child["x"]) - a.x)))
    log = np.array(child["log_x"])
    diff_log = float(np.max(np.abs(log - a.log_x[:len(log)])))
    per_step = child["seconds"] / n_steps
    whole = per_step * s.n_steps
    print(f"  pure-Python fallback: {child['seconds']:.3f} s for {n_steps} steps (best of "
          f"{repeats}), {per_step * 1e6:.0f} us/step -> ~{whole:.0f} s for all {s.n_steps} steps")
    print(f"  fallback vs kernel after {n_steps} steps: max |final state diff| = {diff:.3g}, "
          f"logged states {diff_log:.3g}")
    speedup = child["seconds"] / t_kernel
    print(f"  kernel vs the Python reference (sim/rk4.py) over {n_steps} steps: {speedup:.0f}x "
          f"faster")
    return [Figure(f"pure-Python loop, extrapolated from {n_steps} steps (best of {repeats})",
                   whole, note=f"{per_step * 1e6:.0f} us/step; |diff| vs kernel {diff:.1g}"),
            Figure("loop speed-up kernel / Python reference (sim/rk4.py)", speedup, unit="x")]


# ---------------------------------------------------------------------------------------------
# Where the process's time goes


def phase_breakdown() -> float:
    """Print the phases of one warm `slung sim` process; returns the process wall time."""
    out = BUILD / "scenario-3-phases.mcap"
    t_start = time.time()
    proc = subprocess.run([sys.executable, str(BENCH / "sim_phases.py"), str(out)],
                          capture_output=True, text=True)
    t_end = time.time()
    if proc.returncode != 0:
        print(f"  phase breakdown failed: {proc.stderr.strip()[-800:]}")
        return float("nan")
    child = json.loads(proc.stdout.strip().splitlines()[-1])
    rows = [("interpreter start-up and site", child["t_enter"] - t_start), *child["rows"],
            ("interpreter exit", t_end - child["t_exit"])]
    # the child's extra warm encode (after the command) is not part of the process
    total = t_end - t_start - (child["t_exit"] - child["t_app_done"])
    print(f"  one warm run, in process, {total:.3f} s in all:")
    for name, seconds in rows:
        print(f"    {seconds * 1000:7.1f} ms  {name}")
    return total


def import_breakdown() -> None:
    """`python -X importtime` of the whole sim command, self time summed by top-level package."""
    out = BUILD / "scenario-3-importtime.mcap"
    code = ("import sys; from slungcli.cli import main; sys.argv = ['slung', 'sim', "
            f"'--scenario', '{SCENARIO}', '-o', {str(out)!r}, '--quiet']; main()")
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True,
                          text=True)
    by_package: dict[str, int] = {}
    for line in proc.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|\s*(\S+)", line)
        if m:
            root = m.group(3).split(".")[0]
            by_package[root] = by_package.get(root, 0) + int(m.group(1))
    total = sum(by_package.values())
    top = sorted(by_package.items(), key=lambda kv: -kv[1])[:12]
    print(f"  imports during `slung sim` (python -X importtime, which inflates them), "
          f"{total / 1e6:.2f} s in all, self time by package:")
    print("    " + ", ".join(f"{name} {us / 1000:.0f} ms" for name, us in top))


def profile(n_lines: int = 25) -> None:
    """cProfile of the command in this process (imports included), by cumulative time."""
    import cProfile
    import pstats

    out = BUILD / "scenario-3-profile.mcap"
    profiler = cProfile.Profile()
    profiler.enable()
    from slungcli import cli

    cli.app(["sim", "--scenario", str(SCENARIO), "-o", str(out), "--quiet"],
            standalone_mode=False)
    profiler.disable()
    pstats.Stats(profiler).sort_stats("cumulative").print_stats(n_lines)


# ---------------------------------------------------------------------------------------------


def run(quick: bool = False, with_profile: bool = False) -> list[Figure]:
    """Every figure of this benchmark, printed as it goes; returns them for the final table."""
    BUILD.mkdir(exist_ok=True)
    repeats = 3 if quick else 5
    figures: list[Figure] = []
    print(f"== slung sim --scenario {SCENARIO}: the whole process ({slung_bin()})")
    figures += process_figures(repeats, 1 if quick else 2)
    print("== the integration loop alone")
    figures += loop_figures(repeats)
    print("== long hovers: cost linear in flight time")
    figures += hover_figures(3)
    figures += fallback_figures()
    print("== where the process's time goes")
    phase_breakdown()
    import_breakdown()
    if with_profile:
        profile()
    return figures


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--fallback-child":
        fallback_child(int(sys.argv[2]), int(sys.argv[3]))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--profile", action="store_true", help="also print a cProfile")
    args = parser.parse_args()
    for f in run(args.quick, args.profile):
        print(f"{f.name}: {f.value} {f.unit} (target {f.target}) {f.verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
