"""Terminal tables: the metrics of a run with its verdict, and the comparison of runs (metrics
side by side, the missions' differences).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from slungcli.analysis.criteria import DEFAULT_SOURCE, STATUS_CRITERION, Limit, MetricValue
from slungcli.analysis.flight import FEATURE_METRIC_PREFIXES
from slungcli.analysis.metrics import HEADINGS, format_value, metric_info
from slungcli.analysis.params import mission_data
from slungcli.analysis.verdict import Verdict, run_summary, verdict_line

# ---------------------------------------------------------------------------------------------
# Terminal table


def _by_heading(names: Sequence[str]) -> list[tuple[str, list[str]]]:
    """The metric names grouped under their table headings, in table order; empty groups out."""
    groups = [(h, [n for n in names if _heading_of(n) == h]) for h in (*HEADINGS, "Other")]
    return [(h, rows) for h, rows in groups if rows]


def _heading_of(name: str) -> str:
    info = metric_info(name)
    return info.heading if info else "Other"


def metrics_table(metrics: Mapping[str, MetricValue], verdict: Verdict | None = None,
                  title: str | None = None) -> Any:
    """A rich Table: one section per heading, a row per metric with value, unit, limit and
    PASS / FAIL where a limit is set (SKIP: a default limit on a metric this run does not
    define); the run status row first."""
    from rich.table import Table
    from rich.text import Text

    results = {r.name: r for r in verdict.results} if verdict else {}
    heads = ("Metric", "Value", "Unit", "Limit", "Result")
    rows: list[tuple[Text, ...] | None] = []  # None: a section line

    def result_cell(name: str) -> Text:
        r = results.get(name)
        if r is None:
            return Text("")
        if r.skipped:
            return Text("SKIP", style="bold yellow")
        return Text("PASS", style="bold green") if r.passed else Text("FAIL", style="bold red")

    def heading(text: str) -> None:
        rows.append((Text(text, style="bold"), Text(""), Text(""), Text(""), Text("")))

    status = results.get(STATUS_CRITERION)
    if status is not None:
        heading("Run")
        rows.append((Text(f"  {STATUS_CRITERION}"), Text(str(status.value)), Text(""),
                     Text("ok"), result_cell(STATUS_CRITERION)))
    names = list(metrics) + [n for n in results if n not in metrics and n != STATUS_CRITERION]
    # a feature the run does not have (no rotors, ...) is not a row of n/a, unless a criterion
    # asks for it (it then fails with the reason)
    names = [n for n in names if not (n.startswith(FEATURE_METRIC_PREFIXES)
                                      and metrics.get(n) is None and n not in results)]
    for head, group in _by_heading(names):
        if rows:
            rows.append(None)
        heading(head)
        for name in group:
            info = metric_info(name)
            r = results.get(name)
            limit = Limit(name, r.min, r.max).describe() if r else ""
            if r and r.source == DEFAULT_SOURCE:
                limit = f"{limit} (default)" if r.value is not None else "(default: n/a)"
            rows.append((Text(f"  {name}"), Text(format_value(metrics.get(name))),
                         Text(info.unit if info else ""), Text(limit), result_cell(name)))
    # Each column as wide as its widest cell, given: rich then skips measuring every cell,
    # a quarter of the time it takes to print the table.
    cells = [row for row in rows if row is not None]
    widths = [max([len(h), *(row[k].cell_len for row in cells)]) for k, h in enumerate(heads)]
    table = Table(title=title, show_lines=False, header_style="bold")
    for head, width, justify in zip(heads, widths, ("left", "right", "left", "right", "left"),
                                    strict=True):
        table.add_column(head, justify=justify, no_wrap=True, width=width)
    for row in rows:
        if row is None:
            table.add_section()
        else:
            table.add_row(*row)
    return table


def window_text(window: Mapping[str, Any] | None) -> str:
    """'t = 10 .. 60 s' for an analysis window {from_s, to_s} (None: start / end), '' if none."""
    if not window or (window.get("from_s") is None and window.get("to_s") is None):
        return ""
    lo, hi = window.get("from_s"), window.get("to_s")
    return (f"t = {format_value(lo) if lo is not None else 'start'} .. "
            f"{format_value(hi) if hi is not None else 'end'} s")


def render_report(metrics: Mapping[str, MetricValue], verdict: Verdict,
                  metadata: Mapping[str, str] | None = None,
                  window: Mapping[str, Any] | None = None,
                  notes: Mapping[str, str] | None = None) -> Any:
    """The table titled with the mission name (and the analysis window, if restricted), then
    the verdict line, then one line per reason in `notes` (metric name -> why it is n/a;
    metrics with the same reason share a line) (a rich Group)."""
    from rich.console import Group
    from rich.markup import escape
    from rich.text import Text

    run = run_summary(metadata or {})
    # the name comes from the log: printed as it is, never read as markup
    title = f"slung analyze: {escape(run['mission'])}" if run["mission"] else "slung analyze"
    if window_text(window):
        title += f" ({window_text(window)})"
    line = Text(verdict_line(verdict), style="bold green" if verdict.passed else "bold red")
    grouped: dict[str, list[str]] = {}
    for name, why in (notes or {}).items():
        grouped.setdefault(why, []).append(name)
    lines = [Text(f"{', '.join(names)} n/a: {why}", style="yellow")
             for why, names in grouped.items()]
    return Group(metrics_table(metrics, verdict, title), line, *lines)


# ---------------------------------------------------------------------------------------------
# Comparison of runs


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, Mapping):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
        if not data and prefix:
            out[prefix] = {}
        return out
    return {prefix: data}


def mission_differences(missions: Sequence[str | Mapping[str, Any]]
                        ) -> list[tuple[str, list[Any]]]:
    """Keys of the flattened resolved missions (dotted paths; lists compared whole) whose values
    differ between runs, with each run's value (None where a run lacks the key), sorted by key."""
    flats = [_flatten(mission_data(mission)) for mission in missions]
    keys = sorted(set().union(*flats)) if flats else []
    out = []
    for key in keys:
        values = [f.get(key) for f in flats]
        if any(v != values[0] for v in values[1:]):
            out.append((key, values))
    return out


def _difference(a: MetricValue, b: MetricValue) -> float | int | None:
    if a is None or b is None:
        return None
    d = b - a
    return d if isinstance(d, int) or math.isfinite(d) else None


def _metric_union(metrics_list: Sequence[Mapping[str, MetricValue]]) -> list[str]:
    names: dict[str, None] = {}
    for metrics in metrics_list:
        names.update(dict.fromkeys(metrics))
    order = {h: i for i, h in enumerate((*HEADINGS, "Other"))}
    # stable within a heading: first-seen order
    return sorted(names, key=lambda n: order[_heading_of(n)])


def comparison_table(metrics_list: Sequence[Mapping[str, MetricValue]], labels: Sequence[str],
                     verdicts: Sequence[Verdict] | None = None,
                     window: Mapping[str, Any] | None = None) -> Any:
    """A rich Table with a column per run and the difference of each run from the first
    (B - A, C - A, ...), grouped by heading; with verdicts, a first row of PASS / FAIL."""
    from rich.table import Table

    if len(metrics_list) != len(labels):
        raise ValueError("one label per run")
    title = "slung analyze: comparison"
    if window_text(window):
        title += f" ({window_text(window)})"
    table = Table(title=title, header_style="bold")
    table.add_column("Metric", no_wrap=True)
    table.add_column("Unit", no_wrap=True)
    for label in labels:
        table.add_column(label, justify="right", no_wrap=True)
    for label in labels[1:]:
        table.add_column(f"{label} - {labels[0]}", justify="right", no_wrap=True)
    if verdicts:
        cells = ["[bold green]PASS[/]" if v.passed else "[bold red]FAIL[/]" for v in verdicts]
        table.add_row("[bold]verdict[/]", "", *cells, *([""] * (len(labels) - 1)))
    names = _metric_union(metrics_list)
    for heading, rows in _by_heading(names):
        if table.row_count:
            table.add_section()
        table.add_row(f"[bold]{heading}[/]", *([""] * (2 * len(labels))))
        for name in rows:
            info = metric_info(name)
            values = [m.get(name) for m in metrics_list]
            diffs = [_difference(values[0], v) for v in values[1:]]
            table.add_row(f"  {name}", info.unit if info else "",
                          *(format_value(v) for v in values),
                          *(_signed(d) for d in diffs))
    return table


def _signed(value: float | int | None) -> str:
    if value is None:
        return ""
    if value == 0:
        return "0"
    text = format_value(value)
    return text if text.startswith("-") else "+" + text


def mission_diff_table(differences: Sequence[tuple[str, list[Any]]], labels: Sequence[str]) -> Any:
    """A rich Table of the mission parameters that differ between runs."""
    from rich.table import Table

    table = Table(title="mission differences", header_style="bold")
    table.add_column("Parameter", no_wrap=True)
    for label in labels:
        table.add_column(label)
    if not differences:
        table.add_row("(none: the runs fly the same mission)", *([""] * len(labels)))
    for key, values in differences:
        table.add_row(key, *("(absent)" if v is None else json.dumps(v) for v in values))
    return table
