"""`slung plan`: the load's reference path and its timing (paper Sec. IV), as a table, JSON, a
trajectory file or a figure.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import (
    MissionArg,
    QuietOpt,
    ScenarioOpt,
    app,
    console,
    fail,
    flush_warnings,
    load_mission,
    stderr,
    warn_first_command,
)
from slungcli.cli.figformat import FormatOpt, figure_formats
from slungcli.cli.outputs import check_output, write_atomic

MAX_SAMPLE_RATE_HZ = 10_000.0
DEFAULT_PLAN_RATE_HZ = 100.0
# `slung plan -o` of a waypoints mission (plan.report.WAYPOINT_COLUMNS says the same)
WAYPOINT_COLUMNS = ("waypoint", "x_m", "y_m", "z_m")


# ---------------------------------------------------------------------------------------------
# slung plan


@app.command(short_help="Plan the load's reference path and its timing (paper Sec. IV).")
def plan(
    mission: MissionArg = None,
    scenario: ScenarioOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout "
                                          "(plane_points, spline, duration_s, length_m, "
                                          "peak_altitude_m, max_speed_mps, max_accel_mps2, "
                                          "max_thrust_n, max_quasistatic_swing_deg).")] = False,
    output: Annotated[Path | None, typer.Option(
        "--output", "-o", help="Write the sampled reference (t, position, velocity, "
        "acceleration; a hover point held over the mission's duration) as .csv or .json. A "
        "waypoints mission has no timed reference (the load moves on when it arrives, which "
        "only `slung sim` tells): its file lists the waypoints, one row each "
        f"({', '.join(WAYPOINT_COLUMNS)}).", show_default=False)] = None,
    rate: Annotated[float | None, typer.Option(
        help=f"Sample rate of --output, Hz [default: {DEFAULT_PLAN_RATE_HZ:g}].",
        show_default=False)] = None,
    plot: Annotated[Path | None, typer.Option(
        help="Draw the 3D path and the time profiles to this file (.png, .pdf or .svg; "
        "--format adds the others beside it; with --fastest: flight time against each "
        "limited metric).", show_default=False)] = None,
    formats: FormatOpt = None,
    fastest: Annotated[bool, typer.Option(
        "--fastest", help="Find the shortest timing of the path whose closed-loop flight "
        "meets every --limit (default: the mission's criteria): the timing scaled in time, "
        "each candidate flown; -o writes the mission with it (.yaml). Exit 1 when none "
        "does.")] = False,
    limit: Annotated[list[str] | None, typer.Option(
        "--limit", help="--fastest: METRIC=VALUE (a `slung analyze --list-metrics` name; max, "
        "or min for a min_ metric), METRIC<=VALUE or METRIC>=VALUE; repeatable.",
        show_default=False)] = None,
    profile: Annotated[str | None, typer.Option(
        help="--fastest: smooth or shaped [default: both, the faster wins].",
        show_default=False)] = None,
    seeds: Annotated[str | None, typer.Option(
        help="--fastest: seeds that must each meet the limits, e.g. 0-9 or 1,4 [default: the "
        "mission's].", show_default=False)] = None,
    jobs: Annotated[int | None, typer.Option(
        "-j", "--jobs", help="--fastest: worker processes [default: 2, or 1 on one core].",
        show_default=False)] = None,
    quiet: QuietOpt = False,
) -> None:
    """Plan the load's reference: spline through the safety altitudes, timed (paper Sec. IV).

    Prints the plane points, the spline, the path's length, duration, peak altitude, maximum
    speed and acceleration, and the quasi-static demands: the largest thrust m |a + g e3| and the
    largest steady swing angle atan(|a_h| / (g + a_z)) along the trajectory.
    """
    m = load_mission(mission, scenario)
    if fastest:
        if rate is not None:
            fail("--rate: --fastest writes a mission, not a sampled reference")
        from slungcli.cli.plan_fastest import run_fastest

        run_fastest(m, limit, profile, seeds, jobs, output, plot, as_json)
        return
    for name, given in (("--limit", limit), ("--profile", profile), ("--seeds", seeds),
                        ("-j", jobs)):
        if given is not None:
            fail(f"{name} goes with --fastest")
    if output is not None:
        if output.suffix.lower() not in (".csv", ".json"):
            fail(f"{output}: --output must end in .csv or .json")
        check_output(output, "-o", [m.source])
    if rate is not None:
        if not (math.isfinite(rate) and 0 < rate <= MAX_SAMPLE_RATE_HZ):
            fail(f"--rate: must be a number of Hz in (0, {MAX_SAMPLE_RATE_HZ:g}], got {rate:g}")
        if m.reference.kind == "waypoints":
            fail("--rate: a waypoints mission has no timed reference to sample (the load moves "
                 "on to the next waypoint when it arrives, which only `slung sim` can tell); "
                 "-o writes its waypoints, one row each")
    else:
        rate = DEFAULT_PLAN_RATE_HZ
    plot_files: list[Path] = []
    if plot is not None:
        if plot.suffix.lower() not in (".png", ".pdf", ".svg"):
            fail(f"{plot}: --plot must end in .png, .pdf or .svg")
        check_output(plot, "--plot", [m.source])
        # the file named, then any other --format beside it (same name, that suffix)
        asked = figure_formats(formats) if formats else ()
        suffixes = dict.fromkeys([plot.suffix.lower().lstrip("."), *asked])
        plot_files = [plot if fmt == plot.suffix.lower().lstrip(".") else plot.with_suffix(
            f".{fmt}") for fmt in suffixes]
        for extra in plot_files[1:]:
            check_output(extra, "--format", [m.source])
    from slungcli.planning import report as plan_report
    from slungcli.planning.summary import plan_mission

    summary = plan_mission(m)
    warn_first_command(m)
    # render everything first, so a failure leaves no file and prints no half result
    files = []
    if output is not None:
        files.append((output, plan_report.trajectory_file(m, summary, rate,
                                                          output.suffix.lower())))
    if plot_files:
        rendered = plan_report.plan_figure_files(
            m, summary, tuple(f.suffix.lower().lstrip(".") for f in plot_files))
        files.extend((f, rendered[f.suffix.lower().lstrip(".")]) for f in plot_files)
    flush_warnings()  # every input checked: the mission's warnings before the result
    if as_json:
        doc = {"mission": m.name, **summary.to_json()}
        print(json.dumps(doc, indent=2, allow_nan=False))
    else:
        console().print(plan_report.plan_table(m, summary))
    for path, data in files:
        write_atomic(path, data, "-o" if path == output else "--plot")
        if not as_json and not quiet:
            stderr(f"wrote {path}")
