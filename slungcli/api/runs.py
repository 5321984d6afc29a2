"""The API's runs: simulate, read_log and Run (samples, events, warnings, the log, pandas)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np
    import pandas

    from slungcli.log.record import Event, RunRecord
    from slungcli.mission import Mission
    from slungcli.sim.closed_loop import SimResult

PathLike = str | os.PathLike

# the topics the metrics read (the 3D scene and the transforms are for viewers only)
# what `slung analyze` reads: None is read_run's default, the sample topics and the events, and
# the real-flight topics (/motors, /wind, /measured) the log has (not /tf or /scene)
ANALYZE_TOPICS: tuple[str, ...] | None = None
# `slung analyze`'s defaults for --residual-window, --swing-threshold and --tolerance
DEFAULT_RESIDUAL_WINDOW_S = 5.0
DEFAULT_SWING_THRESHOLD_DEG = 2.0
DEFAULT_TRACKING_TOLERANCE_M = 0.05

# ---------------------------------------------------------------------------------------------
# Simulate, logs


def warnings_of(record: RunRecord) -> tuple[str, ...]:
    """Every warning of a run, as `slung sim` prints them (without ``warning: ``): the
    mission's own first (`Mission.warnings`), then the run's (unstable at hover, the initial
    state, slack / tilt / load-above intervals, a divergence). From the `warnings` entry of the
    run's metadata; a log written before slung stored it gives the messages of its warning and
    error events instead."""
    raw = record.metadata.get("warnings")
    if raw is not None:
        try:
            values = json.loads(raw)
        except ValueError:
            values = None
        if isinstance(values, list) and all(isinstance(v, str) for v in values):
            return tuple(values)
    return tuple(e.message for e in record.events if e.level in ("warning", "error", "fatal"))


def _stored_mission(record: RunRecord, source: str) -> Mission:
    from slungcli.mission import MissionError, mission_from_stored

    try:
        data = json.loads(record.mission_json)
    except ValueError:
        raise MissionError(source, "", "the stored mission (attachment mission.json) is not "
                           "valid JSON") from None
    mission = mission_from_stored(data, source)
    if record.mission_yaml:
        import dataclasses

        mission = dataclasses.replace(mission, yaml_text=record.mission_yaml)
    return mission


class Run:
    """One closed-loop run: the samples, events, warnings and status (`slung sim`'s log).

    Made by `simulate` (in memory) or `read_log` (from a log): the same numbers either way, bit
    for bit, since the log holds every float64 as computed. The samples are one attribute per
    field of the log's field table (`slung export --fields` lists them with units), named as
    the `RunRecord`'s: `load_position_m`, `tension_n`, `quad_orientation` (scalar first
    [w, x, y, z], body to inertial), ...; one row per logged sample at the mission's log rate
    (sim.log_rate_hz), vectors (n, 3) in the inertial frame (z up), SI units; the real-flight
    fields (motors, wind, measured, hybrid cable) are empty arrays when the run does not have
    the feature. Also `t` (sample times, s), `phase` (the reference's phase per sample),
    `events` (tuple of `Event`: time_s, level, message, name), `warnings` (what `slung sim`
    prints), `status` ("ok", "diverged" or "crashed"), `metadata` (the log's `slung.run`
    record), `mission` (the mission flown), `record` (the underlying `RunRecord`),
    `write(path)`, `to_pandas()`.
    """

    def __init__(self, record: RunRecord, mission: Mission | None = None,
                 source: str | None = None, result: SimResult | None = None) -> None:
        self._record = record
        self._mission = mission
        self._source = source  # the log it was read from (None: simulated)
        self._result = result
        self._log_bytes: bytes | None = None

    def __repr__(self) -> str:
        name = self.metadata.get("mission_name", "?")
        where = f", from {self._source}" if self._source else ""
        return (f"<slung.Run {name!r}: {self._record.n_samples} samples, "
                f"{self.simulated_s:g} s, {self.status}{where}>")

    def __getattr__(self, name: str) -> np.ndarray:
        from slungcli.log.fields import BY_ATTR

        if name.startswith("_") or name not in BY_ATTR:
            import difflib

            near = difflib.get_close_matches(name, BY_ATTR, n=1, cutoff=0.6)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise AttributeError(f"'Run' has no attribute {name!r} (its samples are the log's "
                                 f"fields: `slung export --fields`){hint}")
        return getattr(self._record, name)

    def __dir__(self) -> list[str]:
        from slungcli.log.fields import BY_ATTR

        return sorted({*super().__dir__(), *BY_ATTR})

    # -- what the run is -------------------------------------------------------------------

    @property
    def record(self) -> RunRecord:
        """The underlying RunRecord (every logged field, the per-step extremes)."""
        return self._record

    @property
    def mission(self) -> Mission:
        """The mission flown (a run read from a log: its stored, resolved mission; MissionError
        if that no longer validates)."""
        if self._mission is None:
            self._mission = _stored_mission(self._record, f"{self._source} (stored mission)")
        return self._mission

    @property
    def source(self) -> str | None:
        """The log this run was read from, or None for a run simulated in memory."""
        return self._source

    @property
    def metadata(self) -> dict[str, str | int | float | bool | list]:
        """The `slung.run` metadata, typed: version, mission name and digest, integrator and
        status as strings; dt_s, duration_s, log_rate_hz, simulated_s and the hover stability
        numbers as floats, seed an int, stability_stable a bool, warnings a list of strings
        (the log stores text; this is what it means)."""
        # text whatever it looks like (a mission named "2024" stays a name)
        text_keys = {"mission_name", "mission_sha256", "slung_version", "status", "integrator",
                     "reference_kind"}

        def typed(key: str, text: str) -> str | int | float | bool | list:
            if key in text_keys or not isinstance(text, str):
                return text
            if text in ("true", "false"):
                return text == "true"
            if text.startswith("["):
                try:
                    return list(json.loads(text))
                except ValueError:
                    return text
            try:  # a seed is a whole number; every other number a float, whatever its text
                return int(text) if key == "seed" else float(text)
            except ValueError:
                return text

        return {k: typed(k, v) for k, v in self._record.metadata.items()}

    @property
    def status(self) -> str:
        """ "ok" (the run completed), "diverged" (it stopped early; see `divergence`) or "crashed"
        (a body reached the ground)."""
        return self._record.metadata.get("status", "unknown")

    @property
    def divergence(self) -> str:
        """Why the run stopped early ("" when it completed)."""
        if self._result is not None:
            return self._result.divergence
        return next((e.message for e in self._record.events if e.name == "divergence"), "")

    @property
    def simulated_s(self) -> float:
        """Simulated time, s (less than the duration when the run diverged)."""
        try:
            return float(self._record.metadata.get("simulated_s", "nan"))
        except ValueError:
            return float("nan")

    @property
    def events(self) -> tuple[Event, ...]:
        """The run's events in time order (phases, waypoint arrivals, warnings, divergence)."""
        return tuple(self._record.events)

    @property
    def warnings(self) -> tuple[str, ...]:
        """Every warning `slung sim` prints for this run (see `warnings_of`)."""
        return warnings_of(self._record)

    # -- the samples -----------------------------------------------------------------------

    @property
    def t(self) -> np.ndarray:
        """Sample times, s, (n,)."""
        return self._record.time_s

    @property
    def phase(self) -> tuple[str, ...]:
        """The reference phase of each sample ("tracking", "hover", "waypoint 2", ...)."""
        names = self._record.phase_names
        return tuple(names[int(k)] for k in self._record.phase_index)

    # -- the log ---------------------------------------------------------------------------

    def log_bytes(self) -> bytes:
        """The MCAP log of this run: for a simulated run the bytes `slung sim` writes for its
        mission; for a run read from a log, the log written anew from its values (the same
        numbers: the log holds them exactly)."""
        if self._log_bytes is None:
            from slungcli.log.writer import encode_run

            self._log_bytes = encode_run(self._record)
        return self._log_bytes

    def write(self, path: PathLike) -> Path:
        """Write the MCAP log to `path` (atomically: a temporary file in the same folder,
        renamed when complete; nothing is left on an error). For a simulated run these are the
        bytes `slung sim` writes for the same mission. Raises OSError when it cannot be
        written. Returns the path."""
        from slungcli.log.atomic import atomic_output

        data = self.log_bytes()
        with atomic_output(path) as handle:
            handle.write(data)
        return Path(path)

    def to_pandas(self) -> pandas.DataFrame:
        """The samples as a pandas DataFrame, one row per sample, columns named as in the log
        and in `slung export` (`time_s`, `load.position.x`, `cable.tension_n`,
        `reference.phase`, ...). Raises ImportError naming ``pip install "slungcli[pandas]"``
        when pandas is not installed."""
        from slungcli.log import export, export_formats

        try:
            import pandas  # noqa: F401  (checked before the columns are made)
        except ImportError:
            raise ImportError(export_formats.PANDAS_MISSING) from None
        return export_formats.to_pandas(export.record_columns(self._record))


def simulate(mission: Mission, progress: Callable[[float], None] | None = None) -> Run:
    """Fly the mission in closed loop (`slung sim`, kept in memory): see `Run`.

    `progress(fraction)` is called as the run goes (0 to 1). Deterministic: the same mission
    gives the same numbers, and `run.write` the same bytes as `slung sim`. A run that diverges
    is returned with `status` "diverged" (nothing is raised); a mission whose sim settings
    cannot be run raises MissionError.
    """
    from slungcli.sim import closed_loop as simulation

    result = simulation.run_loop(mission, progress=progress, mission_yaml=mission.yaml_text)
    return Run(result.record, mission=mission, result=result)


def read_record(path: PathLike, topics: Sequence[str] | None = None,
                notes: list[str] | None = None) -> RunRecord:
    """The RunRecord of the log at `path` (`topics`: those to read, default all that the record
    holds; `notes`: gets a line for a log read through a slow path). Raises LogError with the
    line `slung analyze` prints for that file."""
    from slungcli.log.reader import read_run
    from slungcli.log.schemas import LogError

    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    if path.is_dir():
        raise LogError(f"{path}: is a folder, not a log")
    if not path.is_file():  # before opening: a FIFO would block, a device never end
        raise LogError(f"{path}: not a regular file (a device, FIFO or socket), not a log")
    try:
        if path.stat().st_size == 0:
            raise LogError(f"{path}: empty file, not an MCAP file")
        with path.open("rb") as handle:
            return read_run(handle, topics=topics, notes=notes)
    except LogError as exc:
        if str(exc).startswith(f"{path}: "):
            raise
        raise LogError(f"{path}: {exc}") from None
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None


def read_log(path: PathLike) -> Run:
    """The run in the log at `path` (written by `slung sim` or `Run.write`): its samples, events,
    status and warnings from the log's metadata. Raises LogError (the line `slung analyze`
    prints for that file)."""
    return Run(read_record(path), source=str(path))
