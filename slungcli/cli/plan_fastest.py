"""`slung plan --fastest`: the shortest timing within limits on the flown metrics (issue 18)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import typer

from slungcli.cli.common import (
    EXIT_FAILED,
    console,
    fail,
    flush_warnings,
    stderr,
)
from slungcli.cli.outputs import check_output, write_atomic
from slungcli.cli.textsafe import safe_markup


def run_fastest(m, limits: list[str] | None, profile: str | None, seeds: str | None,
                jobs: int | None, output: Path | None, plot: Path | None,
                as_json: bool) -> None:
    from slungcli.sweep import fastest as search
    from slungcli.sweep import fastest_outputs as outputs

    if output is not None:
        if output.suffix.lower() not in (".yaml", ".yml"):
            fail(f"{output}: with --fastest, --output is the mission written out and must end "
                 f"in .yaml or .yml")
        check_output(output, "-o", [m.source])
    if plot is not None:
        if plot.suffix.lower() != ".png":
            fail(f"{plot}: --plot must end in .png")
        check_output(plot, "--plot", [m.source])
    if jobs is not None and jobs < 1:
        fail(f"-j {jobs}: must be at least 1")
    try:
        parsed = search.parse_limits(limits) if limits else None
        seed_list = search.parse_seeds(seeds) if seeds is not None else None
        chosen, report = search.fastest(m, parsed, profile=profile, seeds=seed_list,
                                        jobs=jobs or min(2, os.cpu_count() or 1))
    except search.FastestError as exc:
        fail(str(exc))
    files = []
    if output is not None:
        files.append((output, outputs.written_mission_yaml(chosen, report).encode()))
    if plot is not None:
        extra = [outputs.own_timing_candidate(m, report.limits)]
        files.append((plot, outputs.fastest_figure_png(m.name, report, extra)))
    flush_warnings()
    if as_json:
        print(json.dumps({"mission": m.name, **report.to_json()}, indent=2, allow_nan=False,
                         default=_finite))
    else:
        _table(m, report)
    for path, data in files:
        write_atomic(path, data)
        if not as_json:
            stderr(f"wrote {path}")
    if not report.met:
        raise typer.Exit(EXIT_FAILED)


def _finite(value):
    raise TypeError(f"not JSON: {value!r}")


def _table(m, report) -> None:
    from rich.table import Table

    c = report.chosen
    title = (f"slung plan --fastest: {safe_markup(m.name)}, "
             + ("the fastest timing within the limits" if report.met
                else "NO timing within the timing's bounds meets the limits: the closest"))
    table = Table(title=title, title_justify="left")
    for col in ("profile", "duration (s)", "speed (m/s)", "accel (m/s^2)",
                *(x.text() for x in report.limits), "verdict"):
        table.add_column(safe_markup(col), justify="right")
    rows = sorted(report.best_by_profile.values(), key=lambda k: k.duration_s)
    if not report.met:
        rows = [c]
    for k in rows:
        table.add_row(k.profile, f"{k.duration_s:.3f}", f"{k.speed_mps:.4g}",
                      f"{k.accel_mps2:.4g}",
                      *(_value(k, x) for x in report.limits),
                      ("chosen" if k is c else "meets") if k.passed else "FAILS",
                      style="bold" if k is c else None)
    out = console()
    out.print(table)
    seeds = report.seeds
    out.print(f"seeds: {', '.join(map(str, seeds))} (each must meet every limit); "
              f"{report.runs} closed-loop runs")
    if report.swing_mode is not None and c.profile == "shaped":
        w, zeta, source = report.swing_mode
        where = ("the closed loop's swing mode at the final point (slung check)"
                 if source == "hover check" else source)
        out.print(f"shaper: {m.reference.timing.shaper or 'zvd'} on {w:.4g} rad/s, damping "
                  f"ratio {zeta:.3g} ({safe_markup(where)})")
    if report.met:
        faster = report.faster
        tail = (f"; {faster.duration_s:.3f} s breaks it" if faster is not None else "")
        out.print(f"binding: {safe_markup(report.binding)} (margin "
                  f"{100 * c.margins.get(report.binding, float('nan')):.2f} % at "
                  f"{c.duration_s:.3f} s{tail})")
    else:
        out.print(f"fails: {safe_markup(', '.join(c.failing))} (closest at "
                  f"{c.duration_s:.3f} s, {c.profile})")


def _value(k, limit) -> str:
    v = k.values.get(limit.metric)
    if v is None:
        return "undefined"
    mark = "" if k.margins[limit.text()] >= 0 else " (!)"
    return f"{v:.4g}{mark}"
