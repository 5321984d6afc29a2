"""`slung sweep`: Monte Carlo and grid sweeps of a mission (slungcli/sweep/)."""

from __future__ import annotations

import contextlib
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
    BadInputError,
    Terminated,
    app,
    console,
    fail,
    stderr,
)
from slungcli.cli.figformat import FormatOpt, figure_formats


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
                                               help="Write the figures to DIR (--format).")
             ] = None,
    formats: FormatOpt = None,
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
    output = output or Path(f"{sweep_file.stem}-results.csv")
    if output.suffix.lower() not in (".csv", ".parquet"):
        fail(f"{output}: the results table is .csv or .parquet")
    from slungcli.cli.outputs import check_output, check_output_folder, check_stdout

    # every output checked before any run: none may be an input (the sweep file, its mission)
    inputs = [sweep_file, Path(spec.mission.source)]
    check_output(output, "-o", inputs)
    from slungcli.sweep.table import partial_path

    check_output(partial_path(output), "-o (its progress file)", inputs)
    for path, flag in ((json_out, "--json"), (junit_out, "--junit")):
        if path is not None and str(path) != "-":
            check_output(path, flag, [*inputs, output])
        elif path is not None:
            check_stdout(flag)
    for folder, flag in ((logs, "--logs"), (plots, "--plots")):
        if folder is not None:
            check_output_folder(folder, flag)
    runs_to_make = spec.runs
    if jobs is None:
        jobs = min(os.cpu_count() or 1, runs_to_make)
    elif jobs > runs_to_make:
        if not quiet:
            stderr(f"slung sweep: -j {jobs}: the sweep has {runs_to_make} run"
                   f"{'s' if runs_to_make != 1 else ''}, so {runs_to_make} worker"
                   f"{'s' if runs_to_make != 1 else ''}")
        jobs = runs_to_make
    jobs = max(jobs, 1)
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
        if dask != "local":  # before any run: a wrong address fails in seconds, in one line
            from slungcli.sweep.dask import DaskConnectError, probe_scheduler

            try:
                probe_scheduler(dask)
            except DaskConnectError as exc:
                fail(str(exc))
    fig_formats = figure_formats(formats)
    if logs is not None and spec.mode == "check":
        fail("--logs: mode check flies no run, so it has no logs")
    made_logs = logs is not None and not logs.exists()
    if logs is not None:  # the runs write there (--plots: made with its figures, at the end)
        try:
            logs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            fail(f"--logs {logs}: cannot make the folder: {exc.strerror}")

    from slungcli.sweep import session, summary

    progress = _Progress() if sys.stderr.isatty() and not quiet else None
    start = time.perf_counter()
    done: dict = {}

    def finish(rows: list[dict]) -> None:
        """Every report made in memory, then the table, --json and --junit written together
        (all or none); the figures last."""
        import json

        from slungcli.cli.outputs import StagedOutputs
        from slungcli.sweep.table import table_bytes

        doc = summary.summarize(spec, rows, True)
        doc["wall_s"] = time.perf_counter() - start
        text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
        rendered = None
        if plots is not None:
            from slungcli.sweep.figures import figures

            rendered = figures(spec, rows, fig_formats)
        with StagedOutputs() as staged:
            staged.add(output, table_bytes(output, spec.keys, rows, spec.digest), "-o")
            if json_out is not None and str(json_out) != "-":
                staged.add(json_out, text.encode(), "--json")
            if junit_out is not None:
                staged.add(junit_out, summary.junit(doc).encode(), "--junit")
            staged.commit()
        done.update(doc=doc, text=text, rendered=rendered)

    try:
        outcome = session.run_sweep(spec, output, jobs, dask, logs, resume, progress,
                                    finish=finish)
    except BadInputError as exc:  # an output that could not be written at the end
        _remove_if_empty(logs if made_logs else None)
        fail(f"{exc}; {_interrupted_state(output)}")
    except MissionError as exc:
        _remove_if_empty(logs if made_logs else None)
        fail(str(exc))
    except ValueError as exc:
        _remove_if_empty(logs if made_logs else None)
        fail(str(exc))
    except OSError as exc:  # a full disk, a folder made read-only meanwhile: the table's, a log's
        _remove_if_empty(logs if made_logs else None)
        where = exc.filename or output
        fail(f"{where}: cannot write: {exc.strerror or exc}; {_interrupted_state(output)}")
    except KeyboardInterrupt as exc:
        stderr(f"slung: interrupted; {_interrupted_state(output)}")
        raise typer.Exit(EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT
                         ) from None
    doc = done["doc"]
    doc["wall_s"] = outcome.wall_s
    if not quiet:
        _print(doc, spec, outcome, output,
               to_stdout=json_out is not None and str(json_out) == "-")
    if json_out is not None and str(json_out) == "-":
        sys.stdout.write(done["text"])
    if done["rendered"] is not None:
        from slungcli.analysis.figures.style import write_figure_set

        try:
            write_figure_set(done["rendered"], plots)
        except OSError as exc:
            fail(f"--plots {plots}: cannot write the figures: {exc.strerror or exc}; no "
                 f"figure written")
    if doc["require_met"] is False:
        raise typer.Exit(EXIT_FAILED)


def _interrupted_state(output: Path) -> str:
    """What an interrupted sweep leaves, as it is on disk: the finished rows in the progress
    file (if it got that far), the table untouched (written only at the end)."""
    from slungcli.sweep.table import partial_path

    sidecar = partial_path(output)
    if not sidecar.is_file():
        return f"no run finished; {output} not written"
    try:
        with sidecar.open("rb") as handle:
            rows = max(sum(1 for _ in handle) - 1, 0)  # a header line, then one line a row
    except OSError:
        rows = 0
    kept = f"{output} is as it was" if output.exists() else f"{output} not written"
    if rows == 0:
        return f"no run finished ({sidecar}); {kept}"
    return (f"{rows} finished run{'s' if rows != 1 else ''} kept in {sidecar}; {kept}; "
            f"--resume runs the rest")


def _remove_if_empty(folder: Path | None) -> None:
    """The --logs folder this sweep made, when the sweep failed before any log was in it."""
    if folder is not None:
        with contextlib.suppress(OSError):
            folder.rmdir()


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
    from slungcli.cli.outputs import check_output

    check_output(output, "-o", [Path(spec.source), Path(spec.mission.source)])
    from slungcli.cli.common import file_identity, interrupted
    from slungcli.mission import MissionError

    before = file_identity(output)
    try:
        write_run_log(spec, index, output)
    except MissionError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{output}: cannot write: {exc.strerror or exc}")
    except KeyboardInterrupt as exc:
        interrupted(output, exc, before)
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
