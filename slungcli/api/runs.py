"""The API's runs: simulate, read_log and Run (samples, events, warnings, the log, pandas)."""

from __future__ import annotations

import io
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

    Made by `simulate` (in memory, every number as computed) or `read_log` (the numbers as the
    log stores them: 10 significant digits). Every array has one row per logged sample, at the
    mission's log rate (sim.log_rate_hz); vectors are (n, 3) in the inertial frame (z up), SI
    units:

    ====================== ======== ===================================================
    t                      s        sample times (t[0] = 0)
    load_position          m        load position (n, 3)
    load_velocity          m/s      load velocity (n, 3)
    load_position_error    m        load position minus the reference (n, 3)
    cable_direction                 unit vector r from the quadrotor to the load (n, 3)
    cable_angular_velocity rad/s    cable angular velocity w, perpendicular to r (n, 3)
    swing_angle_deg        deg      angle between r and straight down (n,)
    tension_n              N        cable tension, positive when taut (n,)
    quad_position          m        quadrotor position (n, 3)
    quad_velocity          m/s      quadrotor velocity (n, 3)
    attitude                        quaternion body -> inertial, scalar first (n, 4)
    body_rate              rad/s    body angular rate (n, 3)
    tilt_deg               deg      angle between body z and inertial z (n,)
    force_n                N        commanded force f^n (n, 3)
    saturated_force_n      N        saturated force, eq. (14) (n, 3)
    thrust_n               N        thrust (n,)
    torque_nm              N m      torque (n, 3)
    reference_position     m        load reference position (n, 3)
    reference_velocity     m/s      load reference velocity (n, 3)
    reference_acceleration m/s^2    load reference acceleration (n, 3)
    phase                           the reference phase of each sample ("tracking", ...)
    ====================== ======== ===================================================

    Also: `events` (tuple of `Event`: time_s, level, message, name), `warnings` (what
    `slung sim` prints), `status` ("ok", "diverged" or "crashed"), `metadata` (the log's `slung.run`
    record), `mission` (the mission flown), `record` (the underlying `RunRecord`, with the
    per-step extremes), `write(path)`, `to_pandas()`.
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
    def load_position(self) -> np.ndarray:
        """Load position, m, (n, 3)."""
        return self._record.load_position_m

    @property
    def load_velocity(self) -> np.ndarray:
        """Load velocity, m/s, (n, 3)."""
        return self._record.load_velocity_mps

    @property
    def load_position_error(self) -> np.ndarray:
        """Load position minus the reference, m, (n, 3)."""
        return self._record.load_position_error_m

    @property
    def cable_direction(self) -> np.ndarray:
        """Unit vector r from the quadrotor to the load, (n, 3)."""
        return self._record.cable_direction

    @property
    def cable_angular_velocity(self) -> np.ndarray:
        """Cable angular velocity w (perpendicular to r), rad/s, (n, 3)."""
        return self._record.cable_angular_velocity_radps

    @property
    def swing_angle_deg(self) -> np.ndarray:
        """Angle between the cable and straight down, deg, (n,)."""
        return self._record.swing_angle_deg

    @property
    def tension_n(self) -> np.ndarray:
        """Cable tension, N, positive when taut, (n,)."""
        return self._record.tension_n

    @property
    def quad_position(self) -> np.ndarray:
        """Quadrotor position, m, (n, 3)."""
        return self._record.quad_position_m

    @property
    def quad_velocity(self) -> np.ndarray:
        """Quadrotor velocity, m/s, (n, 3)."""
        return self._record.quad_velocity_mps

    @property
    def attitude(self) -> np.ndarray:
        """Attitude quaternion body -> inertial, scalar first [q0, q1, q2, q3], (n, 4)."""
        return self._record.quad_orientation

    @property
    def body_rate(self) -> np.ndarray:
        """Body angular rate, rad/s, (n, 3)."""
        return self._record.body_rate_radps

    @property
    def tilt_deg(self) -> np.ndarray:
        """Tilt: angle between body z and inertial z, deg, (n,)."""
        return self._record.tilt_deg

    @property
    def force_n(self) -> np.ndarray:
        """Commanded force f^n, N, (n, 3)."""
        return self._record.force_n

    @property
    def saturated_force_n(self) -> np.ndarray:
        """Saturated force (eq. (14), corrected), N, (n, 3)."""
        return self._record.saturated_force_n

    @property
    def thrust_n(self) -> np.ndarray:
        """Thrust, N, (n,)."""
        return self._record.thrust_n

    @property
    def torque_nm(self) -> np.ndarray:
        """Torque, N m, (n, 3)."""
        return self._record.torque_nm

    @property
    def reference_position(self) -> np.ndarray:
        """Load reference position, m, (n, 3)."""
        return self._record.reference_position_m

    @property
    def reference_velocity(self) -> np.ndarray:
        """Load reference velocity, m/s, (n, 3)."""
        return self._record.reference_velocity_mps

    @property
    def reference_acceleration(self) -> np.ndarray:
        """Load reference acceleration, m/s^2, (n, 3)."""
        return self._record.reference_acceleration_mps2

    @property
    def phase(self) -> tuple[str, ...]:
        """The reference phase of each sample ("tracking", "hover", "waypoint 2", ...)."""
        names = self._record.phase_names
        return tuple(names[int(k)] for k in self._record.phase_index)

    # -- the log ---------------------------------------------------------------------------

    def log_bytes(self) -> bytes:
        """The MCAP log of this run: for a simulated run the bytes `slung sim` writes for its
        mission; for a run read from a log, the log written anew from the values read."""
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
        `reference.phase`, ...), with the log's values. Raises ImportError naming
        ``pip install "slungcli[pandas]"`` when pandas is not installed."""
        from slungcli.log import export, export_formats

        try:
            import pandas  # noqa: F401  (checked before the columns are made)
        except ImportError:
            raise ImportError(export_formats.PANDAS_MISSING) from None
        columns = (export.record_columns(self._record) if self._log_bytes is None
                   else export.export_columns(io.BytesIO(self._log_bytes)))
        return export_formats.to_pandas(columns)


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


def read_record(path: PathLike, topics: Sequence[str] | None = None) -> RunRecord:
    """The RunRecord of the log at `path` (`topics`: those to read, default all that the record
    holds). Raises LogError with the line `slung analyze` prints for that file."""
    from slungcli.log.reader import read_run
    from slungcli.log.schemas import LogError

    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    if path.is_dir():
        raise LogError(f"{path}: is a folder, not a log")
    try:
        if path.stat().st_size == 0:
            raise LogError(f"{path}: empty file, not an MCAP file")
        with path.open("rb") as handle:
            return read_run(handle, topics=topics)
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
