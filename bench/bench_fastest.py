"""Speed of `slung plan --fastest` (issue 18): scenario 3 with two limits, smooth and shaped
searched, -j 2. Target: at most 10 s on the 2-core machine. Prints the wall time of the whole
command (a subprocess: interpreter start, imports, the worker pool's start, every closed-loop
run), best of N after no warm-up (each call starts its own pool anyway), and how many runs it
flew.

    python bench/bench_fastest.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH.parent))

from bench_sim import Figure, slung_bin  # noqa: E402  (bench/ is not a package)

TARGET_S = 10.0
ARGS = ("plan", "--scenario", "3", "--fastest", "--limit", "swing.peak_deg=8",
        "--limit", "tracking.after_path_max_m=0.1", "-j", "2", "--json")


def figures(repeats: int = 2) -> list[Figure]:
    best, runs, chosen = float("inf"), None, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        proc = subprocess.run([slung_bin(), *ARGS], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            return [Figure("plan --fastest: scenario 3, two limits, -j 2", None, TARGET_S,
                           note=f"exit {proc.returncode}: {proc.stderr.strip()[-300:]}")]
        doc = json.loads(proc.stdout)
        runs, chosen = doc["runs"], doc["chosen"]
        best = min(best, wall)
    note = (f"{runs} closed-loop runs; {chosen['profile']} {chosen['duration_s']:.2f} s, "
            f"binding {doc['binding']}")
    return [Figure(f"plan --fastest: scenario 3, two limits, -j 2 (best of {repeats})", best,
                   TARGET_S, note=note)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    print(f"$ slung {' '.join(ARGS)}")
    for f in figures(args.repeats):
        value = "-" if f.value is None else f"{f.value:.2f} s"
        print(f"{f.name}: {value} (target <= {f.target:g} s) {f.verdict}  {f.note}")


if __name__ == "__main__":
    main()
