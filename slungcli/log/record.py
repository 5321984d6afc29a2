"""The run record: what one closed-loop run produced, sampled at the log rate.

This is the value that flows from the simulation to the log writer, and from the log reader to
the analysis. Its sample arrays are made from the field table (`fields.FIELDS`: one attribute
per field, float64, one row per logged sample; vectors (n, 3), quaternions (n, 4) scalar first
[w, x, y, z], body to inertial), plus `time_s`, the reference's phase (`phase_index` into
`phase_names`) and the run's events, metadata, mission and scene geometry. The per-step extremes
and the real-flight fields are empty arrays when the run does not carry them. Nothing here reads
or writes files.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from slungcli.log.fields import (
    BOOL_FIELDS,
    EXTREME_FIELDS,
    FEATURE_FIELDS,
    FEATURES,
    FIELDS,
)

__all__ = ["BOOL_FIELDS", "EVENT_LEVELS", "EXTREME_FIELDS", "FEATURES", "FEATURE_FIELDS",
           "Event", "RunRecord", "features_of"]

EVENT_LEVELS = ("debug", "info", "warning", "error", "fatal")


@dataclass(frozen=True)
class Event:
    """Something the user must see: a phase change, a waypoint arrival, a warning."""

    time_s: float
    level: str  # one of EVENT_LEVELS
    message: str
    name: str = "slung"  # what raised it: "phase", "waypoint", "slack", "tilt", "divergence", ...


def _empty(width: int):
    return field(default_factory=lambda: np.zeros((0, width) if width else 0))


class _RecordMethods:
    time_s: np.ndarray

    @property
    def n_samples(self) -> int:
        return int(self.time_s.shape[0])

    def extreme(self, name: str) -> np.ndarray:
        """The per-step extreme `name` (one of EXTREME_FIELDS) per sample, or where the run does
        not carry it, the sampled value it bounds."""
        values = getattr(self, name)
        if values.shape[0] == self.n_samples:
            return values
        return _SAMPLED[name](self)

    def phase(self, i: int) -> str:
        return self.phase_names[int(self.phase_index[i])]


_REQUIRED = [(f.attr, np.ndarray) for f in FIELDS if not f.feature and not f.extreme]
_OPTIONAL = [(f.attr, np.ndarray, _empty(f.width)) for f in FIELDS if f.feature or f.extreme]

RunRecord = dataclasses.make_dataclass(
    "RunRecord",
    [("time_s", np.ndarray), *_REQUIRED,
     ("phase_index", np.ndarray),  # (n,) int, index into phase_names
     ("phase_names", tuple),  # e.g. ("tracking", "hover") or ("waypoint 1", ..., "hover")
     ("events", tuple, field(default=())),
     ("metadata", dict, field(default_factory=dict)),  # the `slung.run` metadata record
     ("mission_yaml", str, field(default="")),  # the mission file as given
     ("mission_json", str, field(default="")),  # the resolved mission, as JSON
     # geometry for the 3D scene
     ("cable_length_m", float, field(default=1.0)),
     ("reference_path_m", np.ndarray, field(default_factory=lambda: np.zeros((0, 3)))),
     ("waypoints_m", np.ndarray, field(default_factory=lambda: np.zeros((0, 3)))),
     *_OPTIONAL],
    bases=(_RecordMethods,),
    frozen=True,
)
RunRecord.__module__ = __name__
RunRecord.__doc__ = ("One run of `slung sim`, sampled at the log rate (time_s[0] = 0): one "
                     "attribute per field of `slungcli.log.fields.FIELDS`.")


def features_of(record: RunRecord) -> tuple[str, ...]:
    """The real-flight features a record carries (in FEATURES order): those whose first field
    has rows (the writer checks that the others have as many)."""
    return tuple(name for name, fields in FEATURE_FIELDS.items()
                 if np.asarray(getattr(record, next(iter(fields)))).shape[0] > 0)


_SAMPLED = {
    "tension_min_n": lambda r: r.tension_n,
    "tension_max_n": lambda r: r.tension_n,
    "thrust_min_n": lambda r: r.thrust_n,
    "thrust_max_n": lambda r: r.thrust_n,
    "torque_max_nm": lambda r: np.linalg.norm(r.torque_nm, axis=1),
    "tilt_max_deg": lambda r: r.tilt_deg,
    "swing_angle_max_deg": lambda r: r.swing_angle_deg,
    "load_speed_max_mps": lambda r: np.linalg.norm(r.load_velocity_mps, axis=1),
    "quad_speed_max_mps": lambda r: np.linalg.norm(r.quad_velocity_mps, axis=1),
}
assert set(_SAMPLED) == set(EXTREME_FIELDS)
assert tuple(FEATURE_FIELDS) == FEATURES
