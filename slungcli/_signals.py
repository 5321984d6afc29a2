"""What the first instructions of `slung` need and the CLI shares (`slungcli._startup`,
`slungcli.cli`): the SIGTERM handler and its exception, the stand-in for a closed stdout. Only
the standard library is imported here."""

from __future__ import annotations

import errno

EXIT_SIGINT, EXIT_SIGTERM = 130, 143  # 128 + the signal number, as a shell reports them


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised by `on_sigterm` (installed by `slungcli._startup`, then by
    `slungcli.cli.main`): it unwinds like Ctrl-C (every writer removes its temporary file on
    the way out) and ends with exit 143."""


def on_sigterm(signum, frame) -> None:
    raise Terminated()


class ClosedStream:
    """What stands for stdout when the program was started with it closed (`>&-`): writing to it
    is an error (EBADF), reported like any other write error, but asking whether it is a
    terminal is not."""

    closed = False
    encoding = "utf-8"
    errors = "strict"

    def write(self, text: str) -> int:
        if not text:
            return 0
        raise OSError(errno.EBADF, "the stream was closed when slung started")

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def fileno(self) -> int:
        raise OSError(errno.EBADF, "the stream was closed when slung started")


