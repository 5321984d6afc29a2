"""The `slung` command: the only module that touches files, the terminal and exit codes.

Exit codes: 0 success, 1 the run or check failed (diverged, unstable, a criterion failed), 2 bad
input (one line on stderr naming the file and the field, never a traceback).
Heavy modules (numpy, scipy, matplotlib, numba) are imported inside the commands that need them,
so that `slung --help` stays fast.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn

import typer

from slungcli import __version__

if TYPE_CHECKING:
    from slungcli.mission import Mission

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2

app = typer.Typer(
    name="slung",
    help="Plan, simulate and analyse missions of a quadrotor carrying a slung load.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


class BadInputError(Exception):
    """Raised inside a command for input the user must fix: exit 2 with this one line."""


def fail(message: str) -> NoReturn:
    raise BadInputError(message)


def stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def write_atomic(path: Path, data: bytes) -> None:
    """Write `data` to `path` through a temporary file in the same folder, then rename.

    A reader never sees a half-written file under the final name, even after Ctrl-C.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        fail(f"{path}: folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_mission(mission: Path | None, scenario: int | None) -> Mission:
    from slungcli.mission import MissionError, load_mission_file, scenario_path

    if (mission is None) == (scenario is None):
        fail("give a mission file or --scenario N (1, 2 or 3), not both")
    try:
        path = scenario_path(scenario) if scenario is not None else mission
        return load_mission_file(path)
    except MissionError as exc:
        fail(str(exc))


def version_callback(value: bool) -> None:
    if value:
        print(f"slung {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.",
                                          callback=version_callback, is_eager=True)] = False,
) -> None:
    """Plan, simulate and analyse missions of a quadrotor carrying a slung load."""


MissionArg = Annotated[Path | None, typer.Argument(
    help="Mission YAML file (see `slung mission --schema`).", show_default=False)]
ScenarioOpt = Annotated[int | None, typer.Option(
    "--scenario", "-s", help="Use the paper's scenario N (1, 2 or 3) shipped with slung.",
    show_default=False)]


# ---------------------------------------------------------------------------------------------
# slung plan


@app.command()
def plan(
    mission: MissionArg = None,
    scenario: ScenarioOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout "
                                          "(plane_points, spline, duration_s, length_m, "
                                          "peak_altitude_m, max_speed_mps, max_accel_mps2, "
                                          "max_thrust_n, max_quasistatic_swing_deg).")] = False,
    output: Annotated[Path | None, typer.Option(
        "--output", "-o", help="Write the sampled trajectory (t, position, velocity, "
        "acceleration) as .csv or .json.", show_default=False)] = None,
    rate: Annotated[float, typer.Option(help="Sample rate of --output, Hz.")] = 100.0,
    plot: Annotated[Path | None, typer.Option(
        help="Draw the 3D path and the time profiles to this PNG.", show_default=False)] = None,
) -> None:
    """Plan the load's reference: spline through the safety altitudes, timed (paper Sec. IV).

    Prints the plane points, the spline, the path's length, duration, peak altitude, maximum
    speed and acceleration, and the quasi-static demands: the largest thrust m |a + g e3| and the
    largest steady swing angle atan(|a_h| / (g + a_z)) along the trajectory.
    """
    m = load_mission(mission, scenario)
    if output is not None and output.suffix.lower() not in (".csv", ".json"):
        fail(f"{output}: --output must end in .csv or .json")
    if not rate > 0:
        fail(f"--rate: must be > 0 Hz, got {rate:g}")
    if plot is not None and plot.suffix.lower() != ".png":
        fail(f"{plot}: --plot must end in .png")
    from slungcli import planner

    summary = planner.plan_mission(m)
    if as_json:
        doc = {"mission": m.name, **summary.to_json()}
        print(json.dumps(doc, indent=2, allow_nan=False))
    else:
        from rich.console import Console

        from slungcli.plan_report import plan_table

        Console().print(plan_table(m, summary))
    if output is not None:
        from slungcli.plan_report import trajectory_file

        write_atomic(output, trajectory_file(m, summary, rate, output.suffix.lower()))
        if not as_json:
            stderr(f"wrote {output}")
    if plot is not None:
        from slungcli.plan_report import plan_figure_png

        write_atomic(plot, plan_figure_png(m, summary))
        if not as_json:
            stderr(f"wrote {plot}")


# ---------------------------------------------------------------------------------------------
# slung mission


@app.command("mission")
def mission_cmd(
    mission: MissionArg = None,
    scenario: ScenarioOpt = None,
    schema: Annotated[bool, typer.Option("--schema", help="Print every mission key: type, "
                                         "unit, default, rule.")] = False,
    resolved: Annotated[bool, typer.Option("--resolved", help="Print the mission with every "
                                           "default filled in, as JSON.")] = False,
) -> None:
    """Validate a mission file, or print the mission-file reference (--schema)."""
    if schema:
        from slungcli.mission import schema_reference

        print(schema_reference())
        return
    m = load_mission(mission, scenario)
    if resolved:
        print(json.dumps(m.to_dict(), indent=2, allow_nan=False))
    else:
        print(f"{m.source}: ok ({m.name}: {m.reference.kind}, {m.sim.duration_s:g} s)")


def main() -> None:
    try:
        app()
    except BadInputError as exc:
        stderr(f"slung: error: {exc}")
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        stderr("slung: interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
