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
    check_folder,
    console,
    fail,
    flush_warnings,
    load_mission,
    stderr,
    warn_first_command,
    write_atomic,
)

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
        help="Draw the 3D path and the time profiles to this PNG.", show_default=False)] = None,
    quiet: QuietOpt = False,
) -> None:
    """Plan the load's reference: spline through the safety altitudes, timed (paper Sec. IV).

    Prints the plane points, the spline, the path's length, duration, peak altitude, maximum
    speed and acceleration, and the quasi-static demands: the largest thrust m |a + g e3| and the
    largest steady swing angle atan(|a_h| / (g + a_z)) along the trajectory.
    """
    m = load_mission(mission, scenario)
    if output is not None:
        if output.suffix.lower() not in (".csv", ".json"):
            fail(f"{output}: --output must end in .csv or .json")
        check_folder(output)
    if rate is not None:
        if not (math.isfinite(rate) and 0 < rate <= MAX_SAMPLE_RATE_HZ):
            fail(f"--rate: must be a number of Hz in (0, {MAX_SAMPLE_RATE_HZ:g}], got {rate:g}")
        if m.reference.kind == "waypoints":
            fail("--rate: a waypoints mission has no timed reference to sample (the load moves "
                 "on to the next waypoint when it arrives, which only `slung sim` can tell); "
                 "-o writes its waypoints, one row each")
    else:
        rate = DEFAULT_PLAN_RATE_HZ
    if plot is not None:
        if plot.suffix.lower() != ".png":
            fail(f"{plot}: --plot must end in .png")
        check_folder(plot)
    from slungcli.planning import report as plan_report
    from slungcli.planning.summary import plan_mission

    summary = plan_mission(m)
    warn_first_command(m)
    # render everything first, so a failure leaves no file and prints no half result
    files = []
    if output is not None:
        files.append((output, plan_report.trajectory_file(m, summary, rate,
                                                          output.suffix.lower())))
    if plot is not None:
        files.append((plot, plan_report.plan_figure_png(m, summary)))
    flush_warnings()  # every input checked: the mission's warnings before the result
    if as_json:
        doc = {"mission": m.name, **summary.to_json()}
        print(json.dumps(doc, indent=2, allow_nan=False))
    else:
        console().print(plan_report.plan_table(m, summary))
    for path, data in files:
        write_atomic(path, data)
        if not as_json and not quiet:
            stderr(f"wrote {path}")
