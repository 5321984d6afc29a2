"""`slung sim`: fly a mission in closed loop and write the MCAP log (options that override mission
keys, a re-run from a log's mission, the progress bar, --live).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from slungcli.cli.common import (
    EXIT_FAILED,
    ScenarioOpt,
    _pending_warnings,
    app,
    console,
    fail,
    flush_warnings,
    interrupted,
    load_mission,
    mission_from_log,
    stderr,
    warn_first_command,
    warn_mission,
)
from slungcli.cli.textsafe import safe_markup, safe_stem

if TYPE_CHECKING:
    pass


# ---------------------------------------------------------------------------------------------
# slung sim


# the sim options that override a mission key, with the flag the user typed
SIM_FLAGS = {"duration_s": "--duration", "dt_s": "--dt", "log_rate_hz": "--log-rate",
             "integrator": "--integrator", "seed": "--seed"}


def _typed(overrides: dict[str, object], *keys: str) -> str:
    """The flags among `keys` that the user gave, as typed: "--dt 0.003 and --log-rate 70"."""
    return " and ".join(f"{SIM_FLAGS[k]} {overrides[k]:g}" if isinstance(overrides[k], float)
                        else f"{SIM_FLAGS[k]} {overrides[k]}"
                        for k in keys if overrides.get(k) is not None)


class _PhaseBar:
    """The progress bar's callback: the fraction done and the phase ("planning", "simulating",
    "writing") it is in. A callback that reports its phase (the streaming writer's) names it;
    one that does not is in the phase the CLI last set."""

    def __init__(self, bar, task) -> None:
        self.bar, self.task = bar, task

    def phase(self, name: str, completed: float | None = None) -> None:
        if completed is None:
            self.bar.update(self.task, description=name)
        else:
            self.bar.update(self.task, description=name, completed=completed)

    def __call__(self, fraction: float, phase: str | None = None) -> None:
        if phase is not None:
            self.bar.update(self.task, description=phase, completed=fraction)
        else:  # the streaming run writes the log as it integrates; the rest is the summary
            name = "planning" if fraction <= 0.02 else "simulating" if fraction < 0.98 else \
                "writing"
            self.bar.update(self.task, description=name, completed=fraction)


def _check_overridden_ratio(overrides: dict[str, object], sim: dict) -> None:
    """--dt / --log-rate that break the whole-steps-per-sample rule: name the flags the user
    typed and where the other side comes from, not an installed file they never opened."""
    from slungcli.mission import steps_per_sample

    typed = _typed(overrides, "dt_s", "log_rate_hz")
    dt, rate = sim.get("dt_s"), sim.get("log_rate_hz")
    if not typed or not all(isinstance(v, float | int) and math.isfinite(v) and v > 0
                            for v in (dt, rate)):
        return  # nothing typed, or a value the range checks refuse with their own message
    if steps_per_sample(dt, rate) is not None:
        return
    other = [] if overrides.get("dt_s") is not None else [f"dt {dt:g} s (sim.dt_s)"]
    if overrides.get("log_rate_hz") is None:
        other.append(f"log rate {rate:g} Hz (sim.log_rate_hz)")
    given = f" with the mission's {other[0]}" if other else ""
    fail(f"{typed}{given}: 1 / (dt x log rate) = {1.0 / (dt * rate):.6g} integration steps "
         f"per logged sample, which must be a whole number")


def _live_option(ctx: typer.Context, value: bool) -> bool:
    """--live: the SDK must be there (checked before the run, not after it); the options that
    only --live reads are refused without it."""
    if value:
        from slungcli.sim.live import LiveUnavailableError, require_sdk

        try:
            require_sdk()
        except LiveUnavailableError as exc:
            fail(str(exc))
    else:
        # a default --live is processed after every option given on the command line
        for name in ("speed", "port", "host"):
            source = ctx.get_parameter_source(name)
            if source is not None and source.name == "COMMANDLINE":
                fail(f"--{name} applies only with --live")
    return value


def _speed_option(value: float) -> float:
    from slungcli.sim.live import check_speed

    try:
        return check_speed(value)
    except ValueError as exc:
        fail(str(exc))


def _live_view(log: Path, speed: float, host: str, port: int, quiet: bool) -> None:
    """sim --live: stream the log just written; Ctrl-C stops it (exit 130), the log stays."""
    from slungcli.sim.live import LiveError, LiveServer, stream_log

    def ready(server: LiveServer) -> None:
        # said even with --quiet: without it nobody knows where to connect
        stderr(f"live: serving {server.ws_url}; waiting for the Foxglove app (Open connection > "
               f"Foxglove WebSocket, or {server.app_url}); Ctrl-C stops")

    try:
        stats = stream_log(log, speed, host, port, on_ready=ready)
    except LiveError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        stderr(f"slung: interrupted; live view stopped ({log} is written)")
        raise typer.Exit(130) from None
    if not quiet:
        stderr(f"live: streamed {stats.messages} messages ({stats.simulated_s:.2f} s of flight "
               f"at {speed:g}x) in {stats.wall_s:.2f} s")


@app.command(short_help="Fly a mission in closed loop and write the MCAP log.")
def sim(
    mission: Annotated[Path | None, typer.Argument(
        help="Mission YAML file, or a log (.mcap) whose stored mission is run again.",
        show_default=False)] = None,
    scenario: ScenarioOpt = None,
    output: Annotated[Path | None, typer.Option(
        "--output", "-o",
        help="Log file to write (.mcap). Default: NAME.mcap in the current folder, NAME the "
        "mission's name with anything but letters, digits and . _ - replaced (at most 64 "
        "characters; \"run\" if nothing is left).",
        show_default=False)] = None,
    duration: Annotated[float | None, typer.Option(
        help="Simulated time, s (overrides sim.duration_s).", show_default=False)] = None,
    dt: Annotated[float | None, typer.Option(
        help="Integration step, s (overrides sim.dt_s).", show_default=False)] = None,
    log_rate: Annotated[float | None, typer.Option(
        "--log-rate", help="Log sample rate, Hz (overrides sim.log_rate_hz); 1 / (dt x rate) "
        "must be a whole number of steps.", show_default=False, metavar="HZ")] = None,
    integrator: Annotated[str | None, typer.Option(
        help="rk4 (fixed step, the control held over each step) or dop853 (the reference: "
        "the same held control, integrated to high accuracy between control updates).",
        show_default=False)] = None,
    seed: Annotated[int | None, typer.Option(
        help="Seed of every random source: turbulence, sensor noise (overrides sim.seed; "
        "stored in the log).", show_default=False, metavar="N")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar and no summary; "
                                        "warnings still go to stderr.")] = False,
    live: Annotated[bool, typer.Option(
        "--live", callback=_live_option,
        help="Then stream the run to the Foxglove app (Open connection > Foxglove WebSocket) "
             "once it connects, at --speed times real time; needs slungcli[live].")] = False,
    speed: Annotated[float, typer.Option(
        callback=_speed_option, help="--live: times real time.")] = 1.0,
    port: Annotated[int, typer.Option(
        min=0, max=65535, help="--live: WebSocket port (0: any free one).")] = 8765,
    host: Annotated[str, typer.Option(help="--live: address to listen on.")] = "127.0.0.1",
) -> None:
    """Fly a mission in closed loop and write the MCAP log (opens in Foxglove / Lichtblick).

    Exit 0 when the run completes, 1 when it diverges (the log is kept up to that point and
    marked diverged or crashed), 2 for bad input, 130 on Ctrl-C and 143 on SIGTERM (no log written).
    """
    import time

    wall_start = time.perf_counter()
    if mission is not None and mission.suffix.lower() == ".mcap" and scenario is None:
        m, text = mission_from_log(mission)
    else:
        m = load_mission(mission, scenario)
        from slungcli.mission import read_mission_file

        text = read_mission_file(m.source)
    from slungcli.mission import MissionError, mission_from_dict

    overrides = {"duration_s": duration, "dt_s": dt, "log_rate_hz": log_rate,
                 "integrator": integrator, "seed": seed}
    if any(v is not None for v in overrides.values()):
        from slungcli.mission.overrides import changed_yaml

        # the file as given, changed: a default derived from an overridden key follows it
        data = m.given_data()
        given = {k: v for k, v in overrides.items() if v is not None}
        if not isinstance(data.get("sim"), dict):
            data["sim"] = {}
        data["sim"].update(given)
        _check_overridden_ratio(overrides, {**m.to_dict()["sim"], **data["sim"]})
        try:
            m = mission_from_dict(data, m.source)
            # the log's mission.yaml is the mission flown, not the file before the flags
            text = changed_yaml(data, {f"sim.{k}": v for k, v in given.items()})
        except MissionError as exc:
            key = exc.key.removeprefix("sim.")
            if overrides.get(key) is not None:
                fail(f"{SIM_FLAGS[key]}: {exc.message}")
            # another key that the override broke (controller.rate_hz or sensors.delay_s against
            # a new --dt): the file's key, and the flag that made it wrong
            typed = _typed(overrides, *SIM_FLAGS)
            fail(f"{exc} (with {typed})" if typed else str(exc))
        warn_mission(m)  # what the overridden values add
    out = output if output is not None else Path(f"{safe_stem(m.name)}.mcap")
    if out.suffix.lower() != ".mcap":
        fail(f"{out}: the log must be an .mcap file")
    from slungcli.cli.outputs import check_output

    if mission is not None and mission.exists() and out.resolve() == mission.resolve():
        fail(f"{out}: would overwrite the log being re-run; give another --output")
    # before the run: a folder, an input, a path too long or a folder that takes no file
    check_output(out, "-o", [mission])
    # The hover check (the log's stability metadata) before anything is said: a mission it
    # cannot be made for is bad input, one line; the run is given the same report again.
    from slungcli.sim import setup as sim_setup
    from slungcli.sim.closed_loop import run_loop_to_file
    from slungcli.sim.stability_flight import HoverCheckError

    with sim_setup.reusing_hover_checks():
        try:
            sim_setup._check_hover(m)
        except HoverCheckError as exc:
            fail(f"{m.source}: {exc}")
    # Every input checked: say what the mission warns of now, the rest after the run. What
    # is printed is `slung.Run.warnings` (api.runs.warnings_of: the mission's own, then the
    # run's), in that order; the mission's warnings, queued as it was loaded, are among them.
    warn_first_command(m)
    early = list(_pending_warnings)
    flush_warnings()

    def run(progress=None):  # the log is written as the run goes (memory bounded)
        try:
            with sim_setup.reusing_hover_checks():  # the report made above
                return run_loop_to_file(m, out, progress=progress, mission_yaml=text)
        except OSError as exc:
            fail(f"{out}: cannot write: {exc.strerror or exc}")
        except HoverCheckError as exc:  # the hover check the log's metadata holds
            fail(f"{m.source}: {exc}; {out} not written")

    from slungcli.cli.common import file_identity

    before = file_identity(out)  # to tell, on an interrupt, whether the log was written
    show_progress = not quiet and sys.stderr.isatty()
    bar = None
    if show_progress:
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        bar = Progress(TextColumn(f"[bold]{safe_markup(m.name)}"),
                       TextColumn("{task.description:<10}"), BarColumn(),
                       TextColumn("{task.percentage:>5.1f}%"), TimeRemainingColumn(),
                       console=console(to_stderr=True), transient=True)
        bar.start()
        phases = _PhaseBar(bar, bar.add_task("planning", total=1.0))
    try:
        result = run(phases if bar is not None else None)
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.stop()
        interrupted(out, exc, before)
    if bar is not None:
        bar.stop()
    from slungcli.api.runs import warnings_of

    late = [w for w in warnings_of(result.record) if w not in early]
    for warning in late:
        stderr(f"warning: {warning}")
    wall = time.perf_counter() - wall_start
    if not quiet:
        size = result.log_bytes
        size_text = f"{size / 1e6:.2f} MB" if size >= 1e5 else f"{size / 1e3:.1f} kB"
        n_warn = len(early) + len(late)
        # DOP853 adapts its steps between control updates: dt_s is the control period there
        step = (f"dt {m.sim.dt_s:g} s" if m.sim.integrator == "rk4"
                else f"control period {m.sim.dt_s:g} s")
        stderr(f"{m.name}: simulated {result.simulated_s:.2f} s in {wall:.2f} s wall "
               f"({result.simulated_s / max(wall, 1e-9):.0f}x real time, {m.sim.integrator}, "
               f"{step}), wrote {out} ({size_text}), "
               f"{n_warn} warning{'s' if n_warn != 1 else ''}")
    if live:
        _live_view(out, speed, host, port, quiet)
    if result.status != "ok":
        stderr(f"slung: {m.name}: {result.divergence} (log marked {result.status}: {out})")
        raise typer.Exit(EXIT_FAILED)
