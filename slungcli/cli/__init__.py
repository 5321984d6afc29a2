"""The `slung` command: the only place that touches files, the terminal and exit codes.

This package is a thin shell over the library: `common` holds what the commands share, one
module per command registers it on the app (importing them here, in the order `slung --help`
lists them), and `main` / `entry` below turn every outcome into an exit code.

Exit codes: 0 success, 1 the run or check failed (diverged, unstable, a criterion failed), 2 bad
input (one line on stderr naming the file and the field, never a traceback), 3 an internal error
(a bug in slung: one line; SLUNG_DEBUG=1 shows the traceback), 130 / 143 for SIGINT / SIGTERM,
141 (silently) when stdout's reader has gone. The console script starts in `slungcli._startup`,
which installs the signal handlers before this package (typer, the commands) is imported.
Heavy modules (numpy, scipy, matplotlib, mcap) are imported inside the commands that need them,
so that `slung --help` stays fast.
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import sys

import typer

# isort: off
# the commands, registered on `app` as they are imported (this order is the order of --help)
from slungcli.cli import plan, sim, check, analyze, mission, layout, export, sweep  # noqa: F401
# isort: on
from slungcli.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_SIGINT,
    EXIT_SIGPIPE,
    EXIT_SIGTERM,
    BadInputError,
    GuardedStream,
    StreamWriteError,
    Terminated,
    _pending_warnings,
    app,
    flush_warnings,
    stderr,
)

__all__ = ["Terminated", "app", "entry", "main"]


def _nearest_command(typo: str, names: list[str]) -> str | None:
    """The command a mistyped one most likely meant: one it starts with ("simulate" -> sim), one
    that starts with it ("ana" -> analyze), else the closest spelling ("analyse" -> analyze)."""
    import difflib

    for candidate in sorted(names, key=len, reverse=True):
        if typo.startswith(candidate) or (len(typo) >= 2 and candidate.startswith(typo)):
            return candidate
    close = difflib.get_close_matches(typo, names, n=1, cutoff=0.5)
    return close[0] if close else None


def _usage_message(exc) -> str:
    """One line for a click usage error: the message and where the help is."""
    import re

    ctx = exc.ctx
    message = " ".join(exc.format_message().split())
    unknown = re.match(r"No such command (['\"])(.*)\1\.?$", message)
    if unknown and ctx is not None:
        nearest = _nearest_command(unknown.group(2), list(getattr(ctx.command, "commands", {})))
        message = unknown.group(0).rstrip(".") + "." + (
            f" Did you mean '{nearest}'?" if nearest else "")
    if ctx is not None:
        where = ctx.command_path
    else:  # some parser errors carry no context: the command is the first known word
        names = {c.name for c in app.registered_commands} | {
            c.callback.__name__ for c in app.registered_commands if c.callback}
        word = next((a for a in sys.argv[1:] if a in names), None)
        where = f"slung {word}" if word else "slung"
    return f"{message} (see {where} --help)"


_terminated = False


def _on_sigterm(signum, frame) -> None:
    global _terminated
    _terminated = True
    raise Terminated()


# One style of placeholder in every --help (click's: upper case), for what a declaration
# leaves to typer's defaults (`<int>`, `<path>`, `[mission]`): by the value's type
_METAVARS = {"integer": "N", "int": "N", "integer range": "N", "int range": "N",
             "float": "NUMBER", "float range": "NUMBER", "str": "TEXT", "string": "TEXT",
             "text": "TEXT"}
# where the name says more than the type: the unit or the kind of file (as --from S, --json FILE)
_NAMED = {"duration": "S", "dt": "S", "residual_window": "S", "swing_threshold": "DEG",
          "tolerance": "M", "rate": "HZ", "speed": "X", "port": "PORT", "host": "HOST",
          "integrator": "rk4|dop853", "topics": "TOPICS", "output": "FILE", "plot": "FILE.png",
          "runs": "LOG.mcap...", "log": "LOG.mcap", "scenario": "N"}


def command():
    """The click command of `app`, each option's and argument's placeholder in one style."""
    import typer.main

    group = typer.main.get_command(app)
    for sub in getattr(group, "commands", {}).values():
        for param in sub.params:
            if getattr(param, "is_flag", False) or param.metavar is not None:
                continue
            if param.name in _NAMED:
                param.metavar = _NAMED[param.name]
                continue
            if param.param_type_name == "argument":
                param.metavar = param.name.upper()
                continue
            kind = str(getattr(param.type, "name", "")).lower()
            param.metavar = ("PATH" if "PATH" in type(param.type).__name__.upper()
                             else _METAVARS.get(kind, kind.upper() or "VALUE"))
    return group


def main() -> None:
    """Run the app: every outcome is an exit code; bad input is one line on stderr.

    Click's own usage errors (an unknown option, a value that is not a number) are caught here
    rather than drawn as a box, numpy's RuntimeWarnings are kept off stderr (a number that
    matters is checked and reported by slung itself), and SIGTERM unwinds like Ctrl-C.
    """
    import warnings

    try:
        from typer._click import exceptions as click_exc  # typer >= 0.26 vendors click
    except ImportError:
        from click import exceptions as click_exc
    no_args_error = getattr(click_exc, "NoArgsIsHelpError", ())  # click >= 8.2

    for k, arg in enumerate(sys.argv[1:], start=1):
        if "\x00" in arg:
            stderr(f"slung: error: argument {k} contains a NUL character")
            sys.exit(EXIT_BAD_INPUT)
    global _terminated
    _terminated = False
    previous = None
    # not in the main thread (an embedding program), SIGTERM keeps its own handler
    with contextlib.suppress(ValueError):
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    stdout = sys.stdout
    sys.stdout = GuardedStream(stdout)
    try:
        with warnings.catch_warnings():
            if os.environ.get("SLUNG_DEBUG") != "1":
                warnings.simplefilter("ignore")
            code = command()(prog_name="slung", standalone_mode=False)
        sys.stdout.flush()  # here, so that a write error is reported like any other
    except StreamWriteError as exc:
        _discard_stdout(stdout)
        if exc.error.errno == errno.EPIPE:
            sys.exit(EXIT_SIGPIPE)  # the reader has what it wanted (`| head`): silent
        _pending_warnings.clear()
        stderr(f"slung: error: cannot write the output to stdout: {exc}")
        sys.exit(EXIT_BAD_INPUT)
    except BadInputError as exc:
        _pending_warnings.clear()
        stderr(f"slung: error: {exc}")
        sys.exit(EXIT_BAD_INPUT)
    except no_args_error as exc:
        message = exc.format_message()  # rich has printed the help already; plain click has not
        if message.strip():
            print(message)
        sys.exit(EXIT_BAD_INPUT)
    except click_exc.UsageError as exc:
        stderr(f"slung: error: {_usage_message(exc)}")
        sys.exit(EXIT_BAD_INPUT)
    except click_exc.ClickException as exc:
        stderr(f"slung: error: {' '.join(exc.format_message().split())}")
        sys.exit(EXIT_BAD_INPUT)
    except typer.Abort:
        stderr("slung: interrupted")
        sys.exit(EXIT_SIGINT)
    except Terminated:
        stderr("slung: interrupted")
        sys.exit(EXIT_SIGTERM)
    except KeyboardInterrupt:
        stderr("slung: interrupted")
        sys.exit(EXIT_SIGINT)
    finally:
        sys.stdout = stdout
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    flush_warnings()  # a command that printed nothing of its own
    if isinstance(code, int) and code:
        # typer turns a KeyboardInterrupt it sees into Exit(130), SIGTERM's included
        sys.exit(EXIT_SIGTERM if code == EXIT_SIGINT and _terminated else code)


def _discard_stdout(stdout) -> None:
    """What is still buffered for a stdout that cannot be written goes nowhere: the final flush
    must not fail again (nor print Python's "Exception ignored" lines)."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stdout.fileno())
        os.close(devnull)


def entry() -> None:
    """The console script: `main`, then leave without the interpreter's teardown.

    Tearing down numpy, scipy and matplotlib modules costs ~0.2 s per run, which CI jobs that run
    many missions pay for nothing; the garbage collector has no cycles worth chasing here either.
    Output is flushed and files are closed (renamed into place) before this point.
    """
    import gc

    gc.disable()
    # numpy's OpenBLAS starts one thread per core at import, which then spin and compete with
    # the log reader's two threads: ~30 ms of CPU per command on 2 cores, for nothing, since
    # slung's matrices (19 x 19 at most) are far below the size at which OpenBLAS splits work
    # across threads (so the numbers are the same). A user's own setting wins.
    if "OPENBLAS_NUM_THREADS" not in os.environ and "OMP_NUM_THREADS" not in os.environ:
        os.environ["OPENBLAS_NUM_THREADS"] = "1"
    code = 0
    try:
        main()
    except KeyboardInterrupt as exc:  # a signal outside the commands (between them and exit)
        stderr("slung: interrupted")
        code = EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT
    except Exception as exc:  # a bug in slung, not bad input: say so, with its own exit code
        if os.environ.get("SLUNG_DEBUG") == "1":
            raise
        stderr(f"slung: internal error: {type(exc).__name__}: {exc} (please report it; "
               f"SLUNG_DEBUG=1 shows the traceback)")
        code = EXIT_INTERNAL
    except SystemExit as exc:
        if isinstance(exc.code, str):
            stderr(exc.code)
            code = 1
        else:
            code = exc.code or 0
    # the outcome is decided: a signal now would only turn it into a traceback
    with contextlib.suppress(ValueError):  # not the main thread
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)

