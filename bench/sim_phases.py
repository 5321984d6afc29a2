"""One `slung sim --scenario 3` in this process, with a timer around each phase (for bench_sim).

Only the standard library is imported before the first timer, so the import phases are those
of the real command. The imports that `slung sim` does lazily are done here one by one first,
then the command runs through typer exactly as `slung` runs it, with timers wrapped around
the functions it calls. Prints one JSON line: wall-clock marks and (phase, seconds) rows.

    python bench/sim_phases.py OUT.mcap
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

T_ENTER = time.time()
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
SCENARIO = 3


def main(out: str) -> None:
    marks: list[tuple[str, float]] = []
    last = [time.perf_counter()]

    def mark(name: str) -> None:
        now = time.perf_counter()
        marks.append((name, now - last[0]))
        last[0] = now

    import typer

    mark("import typer (its click, rich)")
    from slungcli import cli

    mark("import slungcli.cli")
    import numpy  # noqa: F401

    mark("import numpy")
    from slungcli import mission  # noqa: F401

    mark("import slungcli.mission (yaml)")
    from slungcli.planning import path  # noqa: F401

    mark("import slungcli.planning.path")
    from slungcli.cli import sim as cli_sim
    from slungcli.sim import closed_loop
    from slungcli.sim import setup as sim_setup

    mark("import slungcli.sim.closed_loop (model, control, kernel)")
    from slungcli.log import writer  # noqa: F401

    mark("import slungcli.log.writer (zstandard, protobuf descriptors)")
    from slungcli.sim import stability

    mark("import slungcli.sim.stability")
    try:
        import typer._adapters

        mark("import pydantic (typer 0.2x coerces options with it)")
    except ImportError:
        pass
    del typer
    timers: dict[str, float] = {}
    entered: dict[str, float] = {}

    def wrap(module, name: str, label: str) -> None:
        original = getattr(module, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            entered.setdefault(label, t0)
            try:
                return original(*args, **kwargs)
            finally:
                timers[label] = timers.get(label, 0.0) + time.perf_counter() - t0

        setattr(module, name, timed)

    load, check, ref, run = ("mission load (YAML, validation)", "stability check at hover",
                             "reference set-up (plan)",
                             "run_loop_to_file (set-up, kernel, encode, compress, write)")
    wrap(cli_sim, "load_mission", load)
    wrap(stability, "check_hover", check)
    wrap(sim_setup, "_reference_setup", ref)
    wrap(closed_loop, "run_loop_to_file", run)
    t_app = time.perf_counter()
    cli.app(["sim", "--scenario", str(SCENARIO), "-o", out, "--quiet"], standalone_mode=False)
    app_s = time.perf_counter() - t_app
    t_app_done = time.time()
    t = dict(timers)
    typer_s = entered[load] - t_app
    # the log is encoded, compressed and written chunk by chunk as the kernel runs: one phase
    rows = [*marks,
            ("typer: option parsing before the command body", typer_s),
            (load, t[load]), (check, t[check]), (ref, t[ref]),
            ("kernel + encode + compress + write (streamed)", t[run] - t[check] - t[ref])]
    accounted = typer_s + t[load] + t[run]
    rows.append(("rest of the command (checks, warnings)", app_s - accounted))
    print(json.dumps({"t_enter": T_ENTER, "t_app_done": t_app_done, "t_exit": time.time(),
                      "rows": rows}))


if __name__ == "__main__":
    main(sys.argv[1])
