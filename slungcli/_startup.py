"""The first instructions of `slung` (the console script) and `python -m slungcli`: signal
handlers and the standard streams, before anything else is imported (typer, rich and the
commands take ~0.1 s to import; a Ctrl-C or SIGTERM in that time is still one line and exit
130 or 143, never a traceback or death by the signal).

This module imports nothing but the standard library and `slungcli._signals` (itself only the
standard library): it runs before the CLI package exists. A signal that arrives before it
(while the interpreter itself starts: its `site` import, ~20 ms) is the interpreter's to
handle.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

from slungcli._signals import EXIT_SIGINT, EXIT_SIGTERM, ClosedStream, Terminated, on_sigterm


def prepare_streams() -> None:
    """File descriptors 0, 1 and 2 held open (on /dev/null when closed at start, so that no file
    slung opens takes their number and receives what is meant for a terminal); a closed stdout
    made a `ClosedStream`, a closed stderr one that discards (nobody can read it)."""
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            new = os.open(os.devnull, os.O_RDWR)
            if new != fd:
                os.dup2(new, fd)
                os.close(new)
    if sys.stdout is None:
        sys.stdout = ClosedStream()
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 (lives as long as the process)


def interrupted_exit(exc: BaseException) -> None:
    """One line and the signal's exit code, now (no teardown: nothing is half written yet)."""
    with contextlib.suppress(OSError, ValueError):
        sys.stderr.write("slung: interrupted\n")
        sys.stderr.flush()
    os._exit(EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT)


def run() -> None:
    """The console script: signal handlers and streams first, then the CLI (`cli.entry`)."""
    try:
        # not the main thread (an embedding program): keep its handler
        with contextlib.suppress(ValueError):
            signal.signal(signal.SIGTERM, on_sigterm)
        prepare_streams()
        from slungcli.cli import entry
    except KeyboardInterrupt as exc:
        interrupted_exit(exc)
    entry()
