"""Speed of the winch delivery (issue 19, "Speed"): `slung sim` of missions/winch-delivery.yaml
against the same mission without `vehicle.winch`, `reference.delivery` and `environment.ground`
(the same 90 s of flight with every other real-flight feature), measured in the same run,
alternating, best of N each; then both in-process without the log (`closed_loop.run_loop`).
Target: the delivery costs at most 1.3x.

    python bench/bench_winch.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import yaml

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH.parent))

from bench_sim import BUILD, Figure, best_of, slung_bin  # noqa: E402

DELIVERY = BENCH.parent / "slungcli" / "missions" / "winch-delivery.yaml"
TARGET_RATIO = 1.3


def plain_mission_file() -> Path:
    """winch-delivery.yaml without the winch, the delivery and the ground contact."""
    data = yaml.safe_load(DELIVERY.read_text())
    data["vehicle"].pop("winch")
    data["reference"].pop("delivery")
    data["environment"].pop("ground")
    data["criteria"] = {}
    BUILD.mkdir(exist_ok=True)
    path = BUILD / "winch-delivery-plain.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _sim(mission: Path, out: Path) -> float:
    out.unlink(missing_ok=True)
    t0 = time.perf_counter()
    proc = subprocess.run([slung_bin(), "sim", str(mission), "-o", str(out), "--quiet"],
                          capture_output=True, text=True, env=dict(os.environ))
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0 or not out.is_file():
        raise RuntimeError(f"slung sim {mission} failed (exit {proc.returncode}): "
                           f"{proc.stderr.strip()[-300:]}")
    return elapsed


def run(quick: bool = False) -> list[Figure]:
    repeats = 3 if quick else 7
    plain_file = plain_mission_file()
    plain_out, winch_out = BUILD / "winch-plain.mcap", BUILD / "winch-delivery.mcap"
    print("== slung sim: the winch delivery against the same mission without it")
    _sim(plain_file, plain_out)
    _sim(DELIVERY, winch_out)  # warm-up
    plain, winch = [], []
    for _ in range(repeats):  # alternating, so that a load change hits both alike
        plain.append(_sim(plain_file, plain_out))
        winch.append(_sim(DELIVERY, winch_out))
    p, w = min(plain), min(winch)
    ratio = w / p
    print(f"  plain    {p:.3f} s (best of {repeats})")
    print(f"  delivery {w:.3f} s (best of {repeats})")
    print(f"  ratio    {ratio:.2f} (target <= {TARGET_RATIO})")

    import slungcli as slung
    from slungcli.sim.closed_loop import run_loop as simulate

    plain_m, winch_m = slung.load_mission(plain_file), slung.load_mission(DELIVERY)
    sp, _ = best_of(lambda: simulate(plain_m), 3 if quick else 5)
    sw, _ = best_of(lambda: simulate(winch_m), 3 if quick else 5)
    print(f"  in-process, no log: plain {sp:.3f} s, delivery {sw:.3f} s ({sw / sp:.2f}x)")
    return [Figure(f"sim: winch delivery / the same without it (best of {repeats})",
                   ratio, TARGET_RATIO, unit="x",
                   note=f"{w:.3f} s / {p:.3f} s; no log: {sw / sp:.2f}x")]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    run(quick=parser.parse_args().quick)
