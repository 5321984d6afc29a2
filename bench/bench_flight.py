"""Speed of the real flight (issue 10, "Speed"): `slung sim` of scenario 3 with every feature on
(bench/scenario3-flight.yaml: rotors, drag, Dryden turbulence, sensors with delay, a 500 Hz
controller, the hybrid cable) against plain `slung sim --scenario 3`, measured in the same run,
alternating, best of N each; then the same two missions in-process without the log
(`closed_loop.run_loop`), to show what the kernel and its inputs cost and what the log does.

    python bench/bench_flight.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH.parent))

from bench_sim import BUILD, Figure, best_of, load_text, slung_bin  # noqa: E402

FLIGHT = BENCH / "scenario3-flight.yaml"
TARGET_RATIO = 1.3


CPU_S: list[float] = []  # CPU time (user + system) of each command timed


def _sim(args: list[str], out: Path) -> float:
    """Wall time of one `slung sim` (its CPU time goes to CPU_S)."""
    import resource

    out.unlink(missing_ok=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([slung_bin(), "sim", *args, "-o", str(out), "--quiet"],
                          capture_output=True, text=True, env=dict(os.environ))
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU_S.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    if proc.returncode != 0 or not out.is_file():
        raise RuntimeError(f"slung sim {' '.join(args)} failed (exit {proc.returncode}): "
                           f"{proc.stderr.strip()[-300:]}")
    return elapsed


def run(quick: bool = False) -> list[Figure]:
    repeats = 3 if quick else 7
    BUILD.mkdir(exist_ok=True)
    plain_out, flight_out = BUILD / "scenario-3.mcap", BUILD / "scenario-3-flight.mcap"
    print("== slung sim: scenario 3 with every real-flight feature against plain scenario 3")
    _sim(["--scenario", "3"], plain_out)
    _sim([str(FLIGHT)], flight_out)  # warm-up
    plain, flight, cpu_ratios = [], [], []
    for _ in range(repeats):  # alternating, so that a load change hits both alike
        plain.append(_sim(["--scenario", "3"], plain_out))
        flight.append(_sim([str(FLIGHT)], flight_out))
        cpu_ratios.append(CPU_S[-1] / CPU_S[-2])
    cpu_ratio = sorted(cpu_ratios)[len(cpu_ratios) // 2]
    p, f = min(plain), min(flight)
    ratio = f / p
    pairs = sorted(b / a for a, b in zip(plain, flight, strict=True))
    pair_median = pairs[len(pairs) // 2]
    print(f"  plain  {p:.3f} s (best of {repeats}), log {plain_out.stat().st_size / 1e6:.2f} MB")
    print(f"  flight {f:.3f} s (best of {repeats}), log {flight_out.stat().st_size / 1e6:.2f} MB")
    print(f"  ratio  {ratio:.2f} of the bests (target <= {TARGET_RATIO}); median of the pairs' "
          f"ratios {pair_median:.2f}, of their CPU times {cpu_ratio:.2f}; {load_text()}")

    import slungcli as slung
    from slungcli.sim.closed_loop import run_loop

    plain_m, flight_m = slung.scenario(3), slung.load_mission(FLIGHT)
    sp, _ = best_of(lambda: run_loop(plain_m), 3 if quick else 5)
    sf, _ = best_of(lambda: run_loop(flight_m), 3 if quick else 5)
    print(f"  in-process, no log: plain {sp:.3f} s, flight {sf:.3f} s ({sf / sp:.2f}x)")
    return [Figure(f"sim: every real-flight feature / plain scenario 3 (best of {repeats})",
                   ratio, TARGET_RATIO, unit="x",
                   note=f"{f:.3f} s / {p:.3f} s; pairs' median {pair_median:.2f}x, CPU "
                   f"{cpu_ratio:.2f}x; no log: {sf / sp:.2f}x")]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    run(quick=parser.parse_args().quick)
