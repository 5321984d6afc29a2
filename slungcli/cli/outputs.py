"""Where a command writes: every output path checked before the work (not an input, not a
folder, not too long, in a folder that exists and takes files), then written whole or not at all,
with one line and exit 2 for any write error (issue 16 items 1, 4, 16, 17, 18).

An existing output that is not a regular file (a character device such as /dev/null or
/dev/full, a FIFO, or a symlink to one) is written in place, never renamed over: a device is not
replaced by a regular file, nor a mode taken from it. A symlink to a regular file is followed: the
file it points to is replaced, the link stays. Inputs are compared by identity (device and inode,
so a hard link or another spelling of the same file counts), not by name.
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Iterable
from pathlib import Path

from slungcli.cli.common import fail

try:
    PATH_MAX = os.pathconf("/", "PC_PATH_MAX")
    NAME_MAX = os.pathconf("/", "PC_NAME_MAX")
except (OSError, ValueError, AttributeError):  # not POSIX: the common Linux limits
    PATH_MAX, NAME_MAX = 4096, 255


def _shown(path: Path | str, limit: int = 80) -> str:
    text = str(path)
    return text if len(text) <= limit else f"{text[:limit // 2]}...{text[-limit // 2:]}"


def _check_length(path: Path, flag: str) -> None:
    raw = os.fsencode(str(path))
    if len(raw) >= PATH_MAX:
        fail(f"{flag} {_shown(path)}: the path is {len(raw)} bytes long; the system's limit is "
             f"{PATH_MAX - 1}")
    longest = max((len(part) for part in raw.split(b"/")), default=0)
    if longest > NAME_MAX:
        fail(f"{flag} {_shown(path)}: a name in the path is {longest} bytes long; the system's "
             f"limit is {NAME_MAX}")


def _stat(path: Path, flag: str) -> os.stat_result | None:
    """os.stat (following links), None when nothing is there; one line for anything else."""
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno == errno.ENOTDIR:
            fail(f"{flag} {_shown(path)}: a part of the path is a file, not a folder")
        fail(f"{flag} {_shown(path)}: {exc.strerror}")


def _probe_folder(folder: Path, shown: str, flag: str) -> None:
    """The folder exists and takes a new file (not a read-only file system or folder, not a
    full disk, not past the file-size limit): tried with a one-byte temporary file, since root
    passes every permission check."""
    import tempfile

    if not folder.is_dir():
        fail(f"{flag} {shown}: folder {_shown(folder)} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".slung-probe.", dir=folder)
    except OSError as exc:
        fail(f"{flag} {shown}: cannot write in {_shown(folder)}: {exc.strerror}")
    try:
        os.write(fd, b"\0")
    except OSError as exc:
        fail(f"{flag} {shown}: cannot write in {_shown(folder)}: {exc.strerror}")
    finally:
        os.close(fd)
        os.unlink(tmp)


def _same_file(st: os.stat_result, other: Path | None) -> bool:
    if other is None:
        return False
    try:
        o = os.stat(other)
    except (OSError, ValueError):
        return False
    return (o.st_dev, o.st_ino) == (st.st_dev, st.st_ino)


def check_output(path: Path | str, flag: str, inputs: Iterable[Path | str | None] = ()) -> None:
    """An output file the command will write: refuse (exit 2, one line) a path that is too
    long, a folder, one of the command's `inputs` (by identity), or one whose folder is missing
    or takes no file; before any work is done."""
    path = Path(path)
    _check_length(path, flag)
    st = _stat(path, flag)
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            fail(f"{flag} {_shown(path)}: is a folder; give a file name")
        for other in inputs:
            if other is not None and _same_file(st, Path(other)):
                fail(f"{flag} {_shown(path)}: is the input {_shown(other)} itself; it would be "
                     f"overwritten: give another file")
        if not stat.S_ISREG(st.st_mode):
            return  # a device or a FIFO: written in place
    target = Path(os.path.realpath(path))
    _probe_folder(target.parent, _shown(path), flag)


def check_stdout(flag: str) -> None:
    """`FLAG -` (write to stdout) when slung was started with stdout closed: refused before
    the work, not after it."""
    import sys

    from slungcli._signals import ClosedStream

    if isinstance(getattr(sys.stdout, "_stream", sys.stdout), ClosedStream):
        fail(f"{flag} -: stdout is closed (the command was started with it closed)")


def check_output_folder(folder: Path | str, flag: str) -> None:
    """An output folder (made if missing): refuse a path that is too long, a file, or one whose
    nearest existing folder takes no file; before any work is done."""
    folder = Path(folder)
    _check_length(folder, flag)
    for candidate in (folder, *folder.parents):
        st = _stat(candidate, flag)
        if st is None:
            continue
        if not stat.S_ISDIR(st.st_mode):
            fail(f"{flag} {_shown(folder)}: must be a folder" if candidate == folder
                 else f"{flag} {_shown(folder)}: {_shown(candidate)} is a file, not a folder")
        _probe_folder(candidate, _shown(folder), flag)
        return


def output_mode(st: os.stat_result | None) -> int:
    """Permission bits for a file that replaces the regular file `st` (a user who made a log
    read-only for others keeps it so), else an ordinary file's (0o666 less the umask); never
    those of a device, a FIFO or a folder."""
    if st is not None and stat.S_ISREG(st.st_mode):
        return stat.S_IMODE(st.st_mode)
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


class StagedOutputs:
    """Several outputs written whole or not at all, together: each is written to a temporary
    file beside its target first (a device or FIFO in place: nothing to undo), and only when
    every one is written are they renamed into place. Any write error is one line (exit 2) and
    leaves no temporary file and no output replaced."""

    def __init__(self) -> None:
        self._staged: list[tuple[str, Path]] = []

    def __enter__(self) -> StagedOutputs:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is not None:
            self.discard()

    def discard(self) -> None:
        for tmp, _ in self._staged:
            Path(tmp).unlink(missing_ok=True)
        self._staged.clear()

    def add(self, path: Path | str, data: bytes, flag: str = "") -> None:
        import tempfile

        path = Path(path)
        where = f"{flag} {_shown(path)}" if flag else _shown(path)
        try:
            st = os.stat(path)
        except FileNotFoundError:
            st = None
        except OSError as exc:
            fail(f"{where}: cannot write: {exc.strerror}")
        if st is not None and stat.S_ISDIR(st.st_mode):
            fail(f"{where}: is a folder; give a file name")
        if st is not None and not stat.S_ISREG(st.st_mode):
            from slungcli.log.atomic import open_in_place

            try:
                with open_in_place(path, st) as handle:
                    handle.write(data)
            except OSError as exc:
                fail(f"{where}: cannot write: {exc.strerror}; nothing written")
            return
        target = Path(os.path.realpath(path))
        folder = target.parent
        if not folder.is_dir():
            fail(f"{where}: folder {_shown(folder)} does not exist")
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name[:200]}.", suffix=".part",
                                       dir=folder)
        except OSError as exc:
            fail(f"{where}: cannot write: {exc.strerror}; nothing written")
        self._staged.append((tmp, target))
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
            os.chmod(tmp, output_mode(st))  # mkstemp makes it private
        except OSError as exc:
            fail(f"{where}: cannot write: {exc.strerror}; nothing written")

    def commit(self) -> None:
        """Rename every staged file into place (a rename in one folder needs no space)."""
        try:
            for tmp, target in self._staged:
                os.replace(tmp, target)
        except OSError as exc:
            self.discard()
            fail(f"{_shown(exc.filename or '')}: cannot write: {exc.strerror}")
        self._staged.clear()


def write_output(path: Path | str, data: bytes, flag: str = "") -> None:
    """Write `data` to `path`: a device or FIFO in place; else through a temporary file in the
    target's folder, renamed over it (a symlink's target replaced, the link kept). Any error is
    one line (exit 2) and leaves no temporary file."""
    with StagedOutputs() as outputs:
        outputs.add(path, data, flag)
        outputs.commit()


write_atomic = write_output  # the name the commands used when it lived in cli.common
