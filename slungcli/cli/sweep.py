"""`slung sweep`: Monte Carlo and grid sweeps of a mission (slungcli/sweep/)."""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, TextIO

import typer

from slungcli.cli.common import (
    EXIT_FAILED,
    EXIT_SIGINT,
    EXIT_SIGTERM,
    Terminated,
    app,
    check_folder,
    console,
    fail,
    stderr,
)


class _Progress:
    """runs done / total, runs/s and ETA on one stderr line, redrawn at most every 0.1 s (the
    CLI makes one only when stderr is a terminal and not --quiet). The rate counts the runs
    made since the first call, so the rows a --resume keeps do not inflate it."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter,
                 stream: TextIO | None = None) -> None:
        self.clock = clock
        self.stream = stream if stream is not None else sys.stderr
        self.start = clock()
        self.first: int | None = None
        self.shown = -math.inf

    def __call__(self, done: int, total: int) -> None:
        now = self.clock()
        if self.first is None:
            self.first, self.start = done, now
        if done < total and now - self.shown < 0.1:
            return
        self.shown = now
        made = done - self.first
        rate = made / (now - self.start) if now > self.start and made else 0.0
        eta = f"{(total - done) / rate:.0f} s" if rate > 0 else "?"
        width = 30
        fill = int(width * done / total) if total else width
        self.stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{total} runs  "
                          f"{rate:.1f} runs/s  ETA {eta}   ")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


@app.command(short_help="Monte Carlo and grid sweeps of a mission, with a pass rate.")
def sweep(
    sweep_file: Annotated[Path | None, typer.Argument(
        metavar="SWEEP.yaml", help="The sweep file (see `slung sweep --schema`).",
        show_default=False)] = None,
    schema: Annotated[bool, typer.Option("--schema", help="Print every key of a sweep file: "
                                         "type, meaning, default, allowed.")] = False,
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="Results table (.csv or .parquet; default SWEEP-results.csv "
        "here); with --run K: the run's log (.mcap).")] = None,
    jobs: Annotated[int | None, typer.Option(
        "-j", "--jobs", help="Worker processes (default: every core).")] = None,
    dask: Annotated[str | None, typer.Option(
        "--dask", metavar="ADDRESS|local", help="Run on a Dask scheduler at ADDRESS, or on a "
        "LocalCluster of -j workers ('local').")] = None,
    plots: Annotated[Path | None, typer.Option("--plots", metavar="DIR",
                                               help="Write the figures to DIR.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", metavar="FILE",
                                                  help="Write the summary as JSON ('-': stdout).")
                        ] = None,
    junit_out: Annotated[Path | None, typer.Option("--junit", metavar="FILE",
                                                   help="Write a JUnit report.")] = None,
    logs: Annotated[Path | None, typer.Option("--logs", metavar="DIR",
                                              help="Also write every run's MCAP log to DIR.")
                    ] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Keep the rows an earlier run of this sweep wrote (its .partial "
        "sidecar, or the -o table itself) and run only the missing ones.")] = False,
    run: Annotated[int | None, typer.Option(
        "--run", metavar="K", help="Only run K: write its full log to -o runK.mcap.")] = None,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="No progress bar and no summary table (the exit code, --json and "
        "--junit still give the verdict).")] = False,
) -> None:
    """Run a mission many times over varied keys; write one row per run, summarise, gate.

    Exit 0 when the pass rate meets `require` (or none is set), 1 below it, 2 for bad input,
    130 when interrupted (the finished rows are kept; --resume runs the rest).
    """
    if schema:
        from slungcli.sweep.reference_doc import sweep_reference

        print(sweep_reference())
        return
    if sweep_file is None:
        fail("no sweep file given: give SWEEP.yaml (see `slung sweep --schema`)")
    from slungcli.mission import MissionError
    from slungcli.sweep.spec import load_sweep_file

    try:
        spec = load_sweep_file(sweep_file)
    except MissionError as exc:
        fail(str(exc))
    if run is not None:
        _one_run(spec, run, output)
        return
    if jobs is not None and jobs < 1:
        fail(f"-j {jobs}: must be at least 1")
    jobs = jobs or os.cpu_count() or 1
    output = output or Path(f"{sweep_file.stem}-results.csv")
    if output.suffix.lower() not in (".csv", ".parquet"):
        fail(f"{output}: the results table is .csv or .parquet")
    check_folder(output)
    if output.suffix.lower() == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            from slungcli.sweep.table import PARQUET_MISSING

            fail(PARQUET_MISSING)
    if dask is not None:
        import importlib.util

        if importlib.util.find_spec("dask") is None or importlib.util.find_spec(
                "dask.distributed") is None:
            from slungcli.sweep.dask import DASK_MISSING

            fail(DASK_MISSING)
    for folder, flag in ((logs, "--logs"), (plots, "--plots")):
        if folder is not None:
            if folder.exists() and not folder.is_dir():
                fail(f"{flag} {folder}: not a folder")
            folder.mkdir(parents=True, exist_ok=True)
    if logs is not None and spec.mode == "check":
        fail("--logs: mode check flies no run, so it has no logs")

    from slungcli.sweep import session, summary

    progress = _Progress() if sys.stderr.isatty() and not quiet else None
    try:
        outcome = session.run_sweep(spec, output, jobs, dask, logs, resume, progress)
    except MissionError as exc:
        fail(str(exc))
    except ValueError as exc:
        fail(str(exc))
    except KeyboardInterrupt as exc:
        stderr(f"slung: interrupted; the finished runs are in {output} (incomplete: "
               f"{output}.partial; --resume runs the rest)")
        raise typer.Exit(EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT
                         ) from None
    doc = summary.summarize(spec, outcome.rows, outcome.complete)
    doc["wall_s"] = outcome.wall_s
    if not quiet:
        _print(doc, spec, outcome, output,
               to_stdout=json_out is not None and str(json_out) == "-")
    if json_out is not None:
        import json

        text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
        if str(json_out) == "-":
            sys.stdout.write(text)
        else:
            _write(json_out, text.encode())
    if junit_out is not None:
        _write(junit_out, summary.junit(doc).encode())
    if plots is not None:
        from slungcli.sweep.figures import write_figures

        write_figures(spec, outcome.rows, plots)
    if doc["require_met"] is False:
        raise typer.Exit(EXIT_FAILED)


def _write(path: Path, data: bytes) -> None:
    from slungcli.cli.common import write_atomic

    check_folder(path)
    write_atomic(path, data)


def _one_run(spec, index: int, output: Path | None) -> None:
    from slungcli.sweep.runner import write_run_log

    if not 0 <= index < spec.runs:
        fail(f"--run {index}: the sweep has runs 0 .. {spec.runs - 1}")
    if output is None:
        output = Path(f"run{index}.mcap")
    if output.suffix.lower() != ".mcap":
        fail(f"{output}: --run K writes the run's log: give -o runK.mcap")
    if spec.mode == "check":
        fail("--run: mode check flies no run (run it with slung check on the run's mission)")
    check_folder(output)
    from slungcli.mission import MissionError

    try:
        write_run_log(spec, index, output)
    except MissionError as exc:
        fail(str(exc))
    except KeyboardInterrupt as exc:
        from slungcli.cli.common import interrupted

        interrupted(output, exc)
    stderr(f"slung sweep: run {index} written to {output} (slung analyze {output})")


def _print(doc, spec, outcome, output: Path, to_stdout: bool) -> None:
    from rich.table import Table

    from slungcli.cli.textsafe import safe_markup
    from slungcli.sweep import summary

    out = console(to_stderr=to_stdout)
    title = (f"slung sweep: {safe_markup(spec.source)} ({spec.mission_label}, {spec.method}, "
             f"{spec.mode}, {doc['completed']} runs"
             + (f", {outcome.resumed} resumed" if outcome.resumed else "") + ")")
    table = Table(title=title, title_justify="left")
    for col in ("metric", "min", "p5", "median", "p95", "max"):
        table.add_column(col, justify="left" if col == "metric" else "right")
    judged = {c["metric"] for c in doc["criteria"]}
    for name, stats in doc["metrics"].items():
        if name in judged or spec.mode == "check":
            table.add_row(name, *(summary._fmt(stats[k]) for k in
                                  ("min", "p5", "median", "p95", "max")))
    out.print(table)
    for line in summary.lines(doc):
        out.print(safe_markup(line), highlight=False)
    rate = doc["require_pass_rate"]
    verdict = ("no pass rate required" if rate is None else
               f"require pass_rate >= {rate:g}: " + ("MET" if doc["require_met"] else "NOT MET"))
    out.print(f"{verdict}; results: {safe_markup(str(output))} ({outcome.wall_s:.1f} s)",
              highlight=False)
