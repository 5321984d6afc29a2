"""Atomic output: a file appears under its final name whole or not at all (temporary `.part`
file in the same folder, renamed; removed on any error or interrupt).

An existing target that is not a regular file (a device such as /dev/null, a FIFO, or a symlink
to one) is written in place: it is never renamed over, and no mode is taken from it. A symlink
to a regular file is followed: the file it points to is replaced, the link stays.
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO


def new_file_mode(existing: os.stat_result | None) -> int:
    """The permission bits of a file that replaces `existing`: its own when it is a regular file
    (a log made read-only for others stays so), else an ordinary new file's (0o666 less the
    umask), never a device's or a FIFO's (often 0o666 whatever the umask)."""
    if existing is not None and stat.S_ISREG(existing.st_mode):
        return stat.S_IMODE(existing.st_mode)
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def open_in_place(path: Path | str, existing: os.stat_result) -> BinaryIO:
    """An existing device or FIFO opened for writing, as it is (never truncated by a rename). A
    FIFO with no reader is an error (ENXIO) rather than a wait for one that may never come."""
    import errno
    import fcntl

    flags = os.O_WRONLY | getattr(os, "O_CLOEXEC", 0)
    if stat.S_ISFIFO(existing.st_mode):
        try:
            fd = os.open(path, flags | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno == errno.ENXIO:
                raise OSError(errno.ENXIO, "a FIFO with no reader") from None
            raise
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    else:
        fd = os.open(path, flags)
    return os.fdopen(fd, "wb")


@contextlib.contextmanager
def atomic_output(path: Path | str) -> Iterator[BinaryIO]:
    """A binary file to write `path` through: `.NAME.XXXX.part` in the same folder, renamed to
    `path` when the block ends normally, deleted on any exception (KeyboardInterrupt and the
    cli's SIGTERM included). Replacing a file keeps its permission bits; a new one gets the
    umask's. A device or FIFO is written in place. Raises OSError (the folder missing, not
    writable, ...)."""
    import tempfile

    path = Path(path)
    try:
        existing = os.stat(path)
    except FileNotFoundError:
        existing = None
    if existing is not None and not stat.S_ISREG(existing.st_mode) \
            and not stat.S_ISDIR(existing.st_mode):
        with open_in_place(path, existing) as handle:
            yield handle
        return
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    folder = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name[:200]}.", suffix=".part", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
        os.chmod(tmp, new_file_mode(existing))  # mkstemp makes it private
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
