"""`slung analyze`: metrics of one run or a comparison of runs, criteria and verdict, table,
JSON, JUnit, figures; the exit code.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import EXIT_FAILED, QuietOpt, app, console, fail, stderr
from slungcli.cli.figformat import FormatOpt, figure_formats

DECAY_METRICS = ("swing.damping_ratio", "swing.log_decrement", "swing.decay_rate_1ps")
NOT_FREE_PREFIXES = ("driven", "below the noise")  # analysis.swing.free_decay_reason's

# ---------------------------------------------------------------------------------------------
# slung analyze

def _read_log(path: Path):
    """The record of a log, read as `slung.analyze` reads it (the same one-line errors)."""
    from slungcli.api.runs import ANALYZE_TOPICS, read_record
    from slungcli.log.schemas import LogError

    notes: list[str] = []
    try:
        record = read_record(path, ANALYZE_TOPICS, notes)
    except LogError as exc:
        fail(str(exc))
    for note in notes:
        stderr(f"note: {path}: {note}")
    return record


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
        help="Write the figures into this folder (the whole set or nothing; --format).",
        show_default=False, metavar="DIR")] = None,
    formats: FormatOpt = None,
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
    from slungcli.cli.outputs import check_output, check_output_folder, check_stdout

    inputs = [*runs, criteria_file]
    if junit is not None:
        if junit.suffix.lower() != ".xml":
            fail(f"{junit}: --junit must end in .xml")
        check_output(junit, "--junit", inputs)
    if json_out not in (None, "-"):
        check_output(Path(json_out), "--json", inputs)
    elif json_out == "-":
        check_stdout("--json")
    fig_formats = figure_formats(formats)
    if plots is not None:  # before the work: a folder that takes no file fails now, not after
        check_output_folder(plots, "--plots")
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
    results_reasons = []
    from slungcli.api.analyses import evaluate_record

    for path, record in zip(runs, records, strict=True):
        try:  # the same function as slung.analyze: the same metrics and verdict
            done = evaluate_record(record, str(path), (file_criteria, cli_criteria),
                                   **overrides, window=window)
        except CriteriaError as exc:
            fail(str(exc))
        results.append((path, record, done.params, done.metrics, done.criteria,
                        done.evaluation))
        results_reasons.append(done.reasons)
    # Every report is made in memory first (the figures too), then printed and written: an
    # interrupt or an error before the end leaves every earlier output as it was.
    text = junit_text = rendered = None
    if json_out is not None:
        entries = [run_document(metrics, criteria, verdict, record.metadata,
                                source=str(path), params=params, label=label,
                                window=_sample_window(window, record))
                   for (path, record, params, metrics, criteria, verdict), label
                   in zip(results, labels, strict=True)]
        document = analysis_document(entries, [r[1].mission_json for r in results],
                                     window=window)
        text = to_json(document)
    if junit is not None:
        # one suite per run, each named by its run's label when runs are compared (they often
        # fly the same mission); a single run keeps its mission name
        suites = [(r[5], r[1].metadata, f"slung analyze {label}" if len(results) > 1 else None)
                  for r, label in zip(results, labels, strict=True)]
        junit_text = junit_report(suites)
    if plots is not None:
        rendered = _render_plots(plots, results, labels, fig_formats)
    out = console(to_stderr=json_out == "-")
    if len(results) == 1:
        path, record, _params, metrics, _criteria, verdict = results[0]
        # the swing-decay metrics are n/a for a driven or noise-level swing: say why under
        # the table, not only in the figure (the count of peaks alone would not say it)
        reasons = results_reasons[0]
        notes = {name: reasons[name] for name in DECAY_METRICS if metrics.get(name) is None
                 and reasons.get(name, "").startswith(NOT_FREE_PREFIXES)}
        out.print(render_report(metrics, verdict, record.metadata, window=window, notes=notes))
    else:
        metrics_list = [r[3] for r in results]
        verdicts = [r[5] for r in results]
        out.print(comparison_table(metrics_list, labels, verdicts=verdicts,
                                   window=window))
        differences = mission_differences([r[1].mission_json for r in results])
        out.print(mission_diff_table(differences, labels))
        for label, verdict in zip(labels, verdicts, strict=True):
            out.print(f"{label}: {verdict_line(verdict)}")
    from slungcli.cli.outputs import StagedOutputs

    with StagedOutputs() as staged:  # --json and --junit: both or neither
        if text is not None and json_out != "-":
            staged.add(Path(json_out), text.encode(), "--json")
        if junit_text is not None:
            staged.add(junit, junit_text.encode(), "--junit")
        staged.commit()
    if text is not None and json_out == "-":
        sys.stdout.write(text)
    if rendered is not None:
        _write_plots(plots, rendered, quiet)
    if not all(r[5].passed for r in results):
        raise typer.Exit(EXIT_FAILED)


def _sample_window(window: dict, record) -> dict:
    """The requested window and the times of the first and last sample analysed."""
    t = record.time_s
    return {**window, "start_s": float(t[0]) if t.shape[0] else None,
            "end_s": float(t[-1]) if t.shape[0] else None}


def _render_plots(folder: Path, results: list, labels: list[str],
                  formats: tuple[str, ...] = ("png",)) -> list:
    """Every figure drawn in memory (nothing written yet)."""
    from slungcli.analysis.figures.compare import render_comparison_plots
    from slungcli.analysis.figures.run import render_plots
    from slungcli.analysis.verdict import verdict_line

    try:
        if len(results) == 1:
            _, record, params, metrics, _, verdict = results[0]
            return render_plots(record, metrics, params=params, verdict=verdict_line(verdict),
                                formats=formats)
        return render_comparison_plots([r[1] for r in results], labels,
                                       params=[r[2] for r in results], formats=formats)
    except ValueError as exc:  # a run without samples
        fail(f"{folder}: cannot draw the figures: {exc}")


def _write_plots(folder: Path, rendered, quiet: bool = False) -> None:
    """The figures drawn, written as a set (all or nothing)."""
    from slungcli.analysis.figures.style import write_figure_set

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
