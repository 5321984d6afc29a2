"""Reading mission files safely: regular files of bounded size only, YAML with bounded depth,
aliases and integers, duplicate keys refused; the shipped scenarios.
"""

from __future__ import annotations

import dataclasses
import os
import stat
from pathlib import Path

import yaml

from slungcli.mission.schema import (
    MAX_FILE_BYTES,
)
from slungcli.mission.text import _one_line, _type_name
from slungcli.mission.types import Mission, MissionError
from slungcli.mission.validate import _Validator
from slungcli.mission.yaml_loader import _UniqueKeyLoader, _YamlLimitError

# ---------------------------------------------------------------------------------------------
# Reading: only a regular file, at most MAX_FILE_BYTES, never blocking


def read_mission_file(path: str | Path) -> str:
    """The text of a mission file, refusing anything but a regular UTF-8 file of at most 1 MiB.

    A FIFO, socket or device (also behind a symlink) is refused from `os.stat` without being
    opened; the file is opened non-blocking and checked again on the open descriptor (it may have
    been swapped in between), and at most MAX_FILE_BYTES + 1 bytes are ever read.
    """
    source = str(path)
    try:
        info = os.stat(path)  # follows symlinks: the file that would be read
    except FileNotFoundError:
        raise MissionError(source, "", "no such file") from None
    except OSError as exc:
        raise MissionError(source, "", f"cannot read: {exc.strerror}") from None
    _check_file_kind(info, source)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise MissionError(source, "", f"cannot read: {exc.strerror}") from None
    try:
        _check_file_kind(os.fstat(fd), source)
        chunks: list[bytes] = []
        left = MAX_FILE_BYTES + 1
        while left > 0:
            chunk = os.read(fd, left)
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        raise MissionError(source, "", f"cannot read: {exc.strerror}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > MAX_FILE_BYTES:
        raise MissionError(source, "", f"larger than {MAX_FILE_BYTES // (1 << 20)} MiB: not a "
                           f"mission file (allowed: at most {MAX_FILE_BYTES} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MissionError(source, "", f"not a text file (a mission is UTF-8 YAML): byte "
                           f"0x{data[exc.start]:02x} at offset {exc.start} is not "
                           f"UTF-8") from None


def _check_file_kind(info: os.stat_result, source: str) -> None:
    mode = info.st_mode
    if stat.S_ISDIR(mode):
        raise MissionError(source, "", "is a folder, not a mission file")
    if not stat.S_ISREG(mode):
        kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a file")
        raise MissionError(source, "", f"is {kind}, not a regular file (a mission is a YAML "
                           f"file)")
    if info.st_size > MAX_FILE_BYTES:
        raise MissionError(source, "", f"is {info.st_size} bytes: larger than "
                           f"{MAX_FILE_BYTES // (1 << 20)} MiB, not a mission file (allowed: at "
                           f"most {MAX_FILE_BYTES} bytes)")


# ---------------------------------------------------------------------------------------------
# Parsing


def load_mission_file(path: str | Path) -> Mission:
    """Read and validate a mission file (see `read_mission_file` for what is refused)."""
    return load_mission_text(read_mission_file(path), str(path))


def load_mission_text(text: str, source: str = "<mission>") -> Mission:
    """Parse and validate mission YAML text; `source` names it in messages."""
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = _one_line(exc.problem or exc.context or "invalid YAML")
        what = "refused" if isinstance(exc, _YamlLimitError) else "YAML syntax error"
        raise MissionError(source, "", f"{where}{what}: {problem}") from None
    except yaml.reader.ReaderError as exc:  # e.g. NUL or other control bytes: not a text file
        raise MissionError(source, "", f"not a text file (a mission is YAML): "
                           f"{_one_line(exc.reason)} at character {exc.position}") from None
    except yaml.YAMLError as exc:
        raise MissionError(source, "", f"YAML error: {_one_line(str(exc))}") from None
    except (ValueError, OverflowError, RecursionError) as exc:  # e.g. a timestamp out of range
        raise MissionError(source, "", f"YAML value error: {_one_line(str(exc))}") from None
    if data is None:
        raise MissionError(source, "", "empty file (a mission needs at least name, vehicle, "
                           "controller and reference)")
    if not isinstance(data, dict):
        raise MissionError(source, "", f"not a mission: the top level must be a mapping of keys, "
                           f"got {_type_name(data)}")
    return dataclasses.replace(_Validator(source).mission(data), yaml_text=text)


# ---------------------------------------------------------------------------------------------
# Shipped scenarios

SCENARIO_DIR = Path(__file__).parent.parent / "missions"  # slungcli/missions, package data


def scenario_path(number: int) -> Path:
    path = SCENARIO_DIR / f"scenario{number}.yaml"
    if not path.exists():
        available = sorted(p.stem.removeprefix("scenario") for p in SCENARIO_DIR.glob("scenario*"))
        raise MissionError(f"--scenario {number}", "", f"no such scenario (available: "
                           f"{', '.join(available)})")
    return path
