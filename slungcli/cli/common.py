"""What every command shares: the typer app and its root options, exit codes, bad input
(`fail`), stderr and the safe console, pending mission warnings, loading the
mission named on the command line.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn

import typer

from slungcli import __version__
from slungcli._signals import Terminated
from slungcli.cli.textsafe import safe_text

if TYPE_CHECKING:
    from slungcli.mission import Mission


EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_SIGINT, EXIT_SIGTERM = 130, 143  # 128 + the signal number, as a shell reports them
# stdout's reader went away (`slung ... | head -1`): 128 + SIGPIPE, what a shell reports for a
# program the signal ended, as for SIGINT and SIGTERM; nothing is printed
EXIT_SIGPIPE = 141

app = typer.Typer(
    name="slung",
    help="Plan, simulate and analyse missions of a quadrotor carrying a slung load.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    # plain click help: rich's help formatter imports rich.markdown, rich.traceback and more,
    # half of `slung --help`'s 0.15 s budget (0.14 s against 0.07 s of CPU, measured)
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


class BadInputError(Exception):
    """Raised inside a command for input the user must fix: exit 2 with this one line."""


class StreamWriteError(Exception):
    """Writing to stdout failed (a full disk, a closed stream, a reader that left: EPIPE). Not
    an OSError, so that nothing on the way (rich catches BrokenPipeError) takes it for its own;
    `main` turns it into exit 2 and one line, or 141 for a broken pipe."""

    def __init__(self, error: OSError) -> None:
        super().__init__(error.strerror or str(error))
        self.error = error


class GuardedStream:
    """stdout as the commands see it while `main` runs: a write or flush error becomes a
    `StreamWriteError`; everything else is the stream's own."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except OSError as exc:
            raise StreamWriteError(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except OSError as exc:
            raise StreamWriteError(exc) from None

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def fail(message: str) -> NoReturn:
    raise BadInputError(message)


def stderr(message: str) -> None:
    """One message on stderr; control characters (from names, messages, paths in files) are
    printed in their escaped form, never as raw escape codes."""
    with contextlib.suppress(OSError, ValueError):  # stderr full or gone: the exit code says it
        print(safe_text(message), file=sys.stderr, flush=True)


_pending_warnings: list[str] = []


def warn_mission(mission: Mission) -> None:
    """Queue the mission's own warnings (`Mission.warnings`), printed by `flush_warnings` once
    the command's input has passed every check: bad input stays one line on stderr."""
    for warning in mission.warnings:
        if warning not in _pending_warnings:
            _pending_warnings.append(warning)


def warn_first_command(mission: Mission) -> None:
    """Queue the warning of a first command the vehicle cannot give (sim.first_command), with
    the mission's own: plan, check and sim say it before flying."""
    from slungcli.sim.first_command import first_command_warning

    warning = first_command_warning(mission)
    if warning is not None and warning not in _pending_warnings:
        _pending_warnings.append(warning)


def flush_warnings() -> int:
    """Print the queued mission warnings, one `warning:` line each; how many there were."""
    n = len(_pending_warnings)
    for warning in _pending_warnings:
        stderr(f"warning: {warning}")
    _pending_warnings.clear()
    return n


PIPED_WIDTH = 120  # columns of a table when the output is a file or a pipe (COLUMNS overrides)


def console(to_stderr: bool = False):
    """A rich console that never passes a control character through from the text it prints.

    On a terminal it wraps at the terminal's width. Into a file or a pipe it never wraps a line
    (a CI log or a grep must see each message whole); tables are laid out COLUMNS (default 120)
    wide there.
    """
    from rich.console import Console
    from rich.segment import Segment

    from slungcli.cli.textsafe import safe_segment_text

    class SafeConsole(Console):
        # The last point where the text and rich's own control codes are still apart: each
        # segment's text is made safe, then rich adds its styles and cursor moves.
        def _render_buffer(self, buffer):
            return super()._render_buffer(
                segment if segment.control else
                Segment(safe_segment_text(segment.text), segment.style, segment.control)
                for segment in buffer)

    stream = sys.stderr if to_stderr else sys.stdout
    if stream.isatty():
        return SafeConsole(stderr=to_stderr)
    try:
        width = int(os.environ.get("COLUMNS", ""))
    except ValueError:
        width = PIPED_WIDTH
    return SafeConsole(stderr=to_stderr, width=max(width, 40) if width > 0 else PIPED_WIDTH,
                       soft_wrap=True)


def file_identity(path: Path) -> tuple[int, int, int] | None:
    """(device, inode, mtime) of the file at `path`, None when there is none: an atomic write
    renames a new file into place, so a write shows as a new identity."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino, st.st_mtime_ns


def interrupted(output: Path, exc: BaseException | None = None,
                before: tuple[int, int, int] | None = None) -> NoReturn:
    """Ctrl-C or SIGTERM: say what is on disk, exit 130 or 143 as a shell would report the
    signal. The writer renames its file into place at its very end, so a signal can land
    after that: `before` (`file_identity` of the output when the work began) tells the two
    apart, and the message says which it is."""
    now = file_identity(output)
    if now is not None and now != before:
        stderr(f"slung: interrupted; {output} had been written already (complete)")
    else:
        stderr(f"slung: interrupted; {output} not written")
    raise typer.Exit(EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT)


def check_folder(path: Path) -> None:
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        fail(f"{path}: folder {folder} does not exist")


def mission_from_log(path: Path) -> tuple[Mission, str]:
    """The resolved mission and the YAML text stored in a log written by `slung sim`."""
    from slungcli.log.reader_summary import read_text_attachment
    from slungcli.log.schemas import LogError
    from slungcli.mission import MissionError, mission_from_stored

    if not path.is_file():
        fail(f"{path}: no such file" if not path.exists() else f"{path}: not a regular file")
    try:
        with path.open("rb") as handle:
            resolved = read_text_attachment(handle, "mission.json")
            handle.seek(0)
            text = read_text_attachment(handle, "mission.yaml")
    except LogError as exc:
        fail(f"{path}: {exc}")
    except OSError as exc:
        fail(f"{path}: cannot read: {exc.strerror}")
    try:
        m = mission_from_stored(json.loads(resolved), f"{path} (stored mission)")
    except (MissionError, ValueError) as exc:
        fail(str(exc) if isinstance(exc, MissionError)
             else f"{path}: attachment mission.json is not valid JSON: {exc}")
    warn_mission(m)
    return m, text



def load_mission(mission: Path | None, scenario: int | None) -> Mission:
    """The mission named on the command line (a file, a log whose stored mission is used, as
    `slung sim` does, or --scenario N); its warnings queued."""
    from slungcli.mission import MissionError, load_mission_file, scenario_path

    if mission is None and scenario is None:
        fail("no mission given: give a mission file (see `slung mission --schema`) or "
             "--scenario N (1, 2 or 3)")
    if mission is not None and scenario is not None:
        fail(f"give a mission file or --scenario N, not both (got {mission} and "
             f"--scenario {scenario})")
    if mission is not None and mission.suffix.lower() == ".mcap":
        return mission_from_log(mission)[0]
    try:
        path = scenario_path(scenario) if scenario is not None else mission
        loaded = load_mission_file(path)
        if getattr(loaded.reference, "timing", None) is not None and (
                loaded.reference.timing.profile == "shaped"):
            from slungcli.sim.shaped_mode import resolved

            loaded = resolved(loaded)  # the hover check's swing mode, where the keys leave it
    except MissionError as exc:
        fail(str(exc))
    warn_mission(loaded)
    return loaded


def version_callback(value: bool) -> None:
    if value:
        from slungcli.sim.kernel import kernel_description

        print(f"slung {__version__} (kernel: {kernel_description()})")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.",
                                          callback=version_callback, is_eager=True)] = False,
) -> None:
    """Plan, simulate and analyse missions of a quadrotor carrying a slung load."""


MissionArg = Annotated[Path | None, typer.Argument(
    help="Mission YAML file (see `slung mission --schema`), or a log (.mcap) whose stored "
    "mission is used.", show_default=False)]
ScenarioOpt = Annotated[int | None, typer.Option(
    "--scenario", "-s", help="Use the paper's scenario N (1, 2 or 3) shipped with slung.",
    show_default=False)]
QuietOpt = Annotated[bool, typer.Option(
    "--quiet", "-q", help="No progress or 'wrote ...' lines on stderr (warnings and errors still "
    "go there).")]
