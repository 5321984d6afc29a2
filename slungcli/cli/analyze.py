"""`slung analyze`: metrics of one run or a comparison of runs, criteria and verdict, table,
JSON, JUnit, figures; the exit code.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import (
    EXIT_FAILED,
    QuietOpt,
    app,
    check_folder,
    console,
    fail,
    stderr,
    write_atomic,
)

# ---------------------------------------------------------------------------------------------
# slung analyze

def _read_log(path: Path):
    """The record of a log, read as `slung.analyze` reads it (the same one-line errors)."""
    from slungcli.api.runs import ANALYZE_TOPICS, read_record
    from slungcli.log.schemas import LogError

    try:
        return read_record(path, ANALYZE_TOPICS)
    except LogError as exc:
        fail(str(exc))


@app.command(short_help="Metrics of a run (swing, tension, thrust, tracking); pass/fail.")
def analyze(
    runs: Annotated[list[Path] | None, typer.Argument(
        help="Log(s) written by `slung sim`. Two or more: compare them.",
        show_default=False)] = None,
    json_out: Annotated[str | None, typer.Option(
        "--json", help="Write every metric, the limits and the verdict as JSON to FILE "
        "(- for stdout).", show_default=False, metavar="FILE")] = None,
    junit: Annotated[Path | None, typer.Option(
        help="Write a JUnit XML report, one test case per criterion.", show_default=False,
        metavar="FILE.xml")] = None,
    plots: Annotated[Path | None, typer.Option(
        help="Write PNG figures into this folder (the whole set or nothing).",
        show_default=False, metavar="DIR")] = None,
    criteria_file: Annotated[Path | None, typer.Option(
        "--criteria", help="YAML file of limits: `metric.name: {max: V}` (over the mission's).",
        show_default=False, metavar="FILE.yaml")] = None,
    max_limits: Annotated[list[str] | None, typer.Option(
        "--max", help="Upper limit NAME=VALUE on a metric (repeatable; over --criteria).",
        show_default=False, metavar="NAME=VALUE")] = None,
    min_limits: Annotated[list[str] | None, typer.Option(
        "--min", help="Lower limit NAME=VALUE on a metric (repeatable).", show_default=False,
        metavar="NAME=VALUE")] = None,
    from_s: Annotated[float | None, typer.Option(
        "--from", help="Analyse only from this time on, s (every metric and figure).",
        show_default=False, metavar="S")] = None,
    to_s: Annotated[float | None, typer.Option(
        "--to", help="Analyse only up to this time, s.", show_default=False, metavar="S")
    ] = None,
    residual_window: Annotated[float, typer.Option(
        help="Residual swing: the peak over the last this many seconds.")] = 5.0,
    swing_threshold: Annotated[float, typer.Option(
        help="Swing settling threshold, deg.")] = 2.0,
    tolerance: Annotated[float, typer.Option(
        help="Tracking settling tolerance on the load position error, m.")] = 0.05,
    list_metrics: Annotated[bool, typer.Option(
        "--list-metrics", help="Print every metric name with its unit and meaning, and exit.")
    ] = False,
    quiet: QuietOpt = False,
) -> None:
    """Swing decay, cable tension, thrust, tracking error of a run; pass/fail against limits.

    Limits come from the mission's `criteria`, then --criteria, then --max/--min (the later
    wins). Without a limit of their own, a run unstable at hover
    (stability.max_real_part_1ps > -1e-7) or whose swing grows (swing.growth_rate_1ps > 0)
    fails. Exit 0 when every criterion passes, 1 when any fails (a run that diverged or has no
    known status always fails), 2 for bad input.
    """
    from slungcli.analysis.criteria import (
        CriteriaError,
        parse_criteria_yaml,
        parse_limit_options,
    )
    from slungcli.analysis.documents import analysis_document, junit_report, run_document, to_json
    from slungcli.analysis.metrics import metric_info, metric_names
    from slungcli.analysis.tables import (
        comparison_table,
        mission_diff_table,
        mission_differences,
        render_report,
    )
    from slungcli.analysis.verdict import verdict_line
    from slungcli.analysis.window import window_record

    if list_metrics:
        for name in metric_names():
            info = metric_info(name)
            print(f"{name:<34} {info.unit if info else '':<8} {info.description if info else ''}")
        return
    if not runs:
        fail("give the log(s) to analyze (written by `slung sim`), or --list-metrics")
    for value, flag in ((residual_window, "--residual-window"),
                        (swing_threshold, "--swing-threshold"), (tolerance, "--tolerance")):
        if not (math.isfinite(value) and value > 0):
            fail(f"{flag}: must be a positive number, got {value:g}")
    for value, flag in ((from_s, "--from"), (to_s, "--to")):
        if value is not None and not (math.isfinite(value) and value >= 0):
            fail(f"{flag}: must be a time >= 0 s, got {value:g}")
    if from_s is not None and to_s is not None and not from_s < to_s:
        fail(f"--from {from_s:g} must be before --to {to_s:g}")
    window = {"from_s": from_s, "to_s": to_s}
    for path, suffix, flag in ((junit, ".xml", "--junit"),):
        if path is not None:
            if path.suffix.lower() != suffix:
                fail(f"{path}: {flag} must end in {suffix}")
            if path.is_dir():
                fail(f"{path}: {flag} is a folder; give a file name")
            check_folder(path)
    if json_out not in (None, "-"):
        if Path(json_out).is_dir():
            fail(f"{json_out}: --json is a folder; give a file name (or - for stdout)")
        check_folder(Path(json_out))
    if plots is not None:
        # the nearest existing path on the way up must be a folder, or mkdir fails at the end
        existing = next(p for p in (plots, *plots.parents) if p.exists())
        if not existing.is_dir():
            fail(f"{plots}: --plots must be a folder" if existing == plots
                 else f"{plots}: --plots: {existing} is a file, not a folder")
    try:
        cli_criteria = parse_limit_options(max_limits or (), min_limits or ())
        file_criteria = {}
        if criteria_file is not None:
            if criteria_file.is_dir():
                fail(f"{criteria_file}: is a folder, not a criteria file")
            if not criteria_file.is_file():
                fail(f"{criteria_file}: no such file")
            try:
                text = criteria_file.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                fail(f"{criteria_file}: not a UTF-8 text file (a criteria file is YAML)")
            except OSError as exc:
                fail(f"{criteria_file}: cannot read: {exc.strerror}")
            file_criteria = parse_criteria_yaml(text, str(criteria_file))
    except CriteriaError as exc:
        fail(str(exc))
    # The logs are read on two threads (C code that releases the GIL). rich (~20 ms to import,
    # for the table) is imported after, not on a third thread alongside: on two cores that
    # thread held the GIL the readers wait for between chunks, and cost more than it saved
    # (measured: the whole command ~5 % faster without it).
    records = [_read_log(path) for path in runs]
    if from_s is not None or to_s is not None:
        windowed = []
        for path, record in zip(runs, records, strict=True):
            try:
                windowed.append(window_record(record, from_s, to_s))
            except ValueError as exc:
                fail(f"{path}: --from/--to: {exc}")
        records = windowed
    overrides = {"residual_window_s": residual_window, "swing_threshold_deg": swing_threshold,
                 "tracking_tolerance_m": tolerance}
    labels = _labels(runs)
    results = []
    from slungcli.api.analyses import evaluate_record

    for path, record in zip(runs, records, strict=True):
        try:  # the same function as slung.analyze: the same metrics and verdict
            done = evaluate_record(record, str(path), (file_criteria, cli_criteria),
                                   **overrides, window=window)
        except CriteriaError as exc:
            fail(str(exc))
        results.append((path, record, done.params, done.metrics, done.criteria,
                        done.evaluation))
    out = console(to_stderr=json_out == "-")
    if len(results) == 1:
        path, record, _params, metrics, _criteria, verdict = results[0]
        out.print(render_report(metrics, verdict, record.metadata, window=window))
    else:
        metrics_list = [r[3] for r in results]
        verdicts = [r[5] for r in results]
        out.print(comparison_table(metrics_list, labels, verdicts=verdicts,
                                          window=window))
        differences = mission_differences([r[1].mission_json for r in results])
        out.print(mission_diff_table(differences, labels))
        for label, verdict in zip(labels, verdicts, strict=True):
            out.print(f"{label}: {verdict_line(verdict)}")
    if json_out is not None:
        entries = [run_document(metrics, criteria, verdict, record.metadata,
                                       source=str(path), params=params, label=label,
                                       window=_sample_window(window, record))
                   for (path, record, params, metrics, criteria, verdict), label
                   in zip(results, labels, strict=True)]
        document = analysis_document(entries, [r[1].mission_json for r in results],
                                            window=window)
        text = to_json(document)
        if json_out == "-":
            sys.stdout.write(text)
        else:
            write_atomic(Path(json_out), text.encode())
    if junit is not None:
        # one suite per run, each named by its run's label when runs are compared (they often
        # fly the same mission); a single run keeps its mission name
        suites = [(r[5], r[1].metadata, f"slung analyze {label}" if len(results) > 1 else None)
                  for r, label in zip(results, labels, strict=True)]
        write_atomic(junit, junit_report(suites).encode())
    if plots is not None:
        _write_plots(plots, results, labels, quiet)
    if not all(r[5].passed for r in results):
        raise typer.Exit(EXIT_FAILED)


def _sample_window(window: dict, record) -> dict:
    """The requested window and the times of the first and last sample analysed."""
    t = record.time_s
    return {**window, "start_s": float(t[0]) if t.shape[0] else None,
            "end_s": float(t[-1]) if t.shape[0] else None}


def _write_plots(folder: Path, results: list, labels: list[str], quiet: bool = False) -> None:
    """Every figure drawn in memory first, then written as a set (all or nothing)."""
    from slungcli.analysis.figures.compare import render_comparison_plots
    from slungcli.analysis.figures.run import render_plots
    from slungcli.analysis.figures.style import write_figure_set
    from slungcli.analysis.verdict import verdict_line

    try:
        if len(results) == 1:
            _, record, params, metrics, _, verdict = results[0]
            rendered = render_plots(record, metrics, params=params,
                                            verdict=verdict_line(verdict))
        else:
            rendered = render_comparison_plots([r[1] for r in results], labels,
                                                       params=[r[2] for r in results])
    except ValueError as exc:  # a run without samples
        fail(f"{folder}: cannot draw the figures: {exc}")
    try:
        written = write_figure_set(rendered, folder)
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        fail(f"{folder}: cannot write the figures: {exc.strerror or exc}{where}; "
             "no figure written")
    if not quiet:
        stderr(f"wrote {len(written)} figures to {folder}")


def _labels(paths: list[Path]) -> list[str]:
    """Short distinct names for compared runs: the file stems, or the paths if stems repeat."""
    stems = [p.stem for p in paths]
    return stems if len(set(stems)) == len(stems) else [str(p) for p in paths]
