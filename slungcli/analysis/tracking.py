"""Tracking: the load's position error, phase spans, waypoint arrivals and overshoot, path
tracking.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from slungcli.analysis.metrics import _PHASE_WAYPOINT
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.signals import _refine_extremum, _trapezoid
from slungcli.log.record import RunRecord

# ---------------------------------------------------------------------------------------------
# Tracking


def position_error_norm_m(record: RunRecord) -> np.ndarray:
    """|load position - reference| at each sample, m."""
    return np.linalg.norm(record.load_position_error_m, axis=1)


@dataclass(frozen=True)
class PhaseSpan:
    """A maximal run of samples in one phase: samples start .. stop - 1, from t_start to t_end
    (t_end is the first sample of the next phase, or the last sample of the run)."""

    name: str
    start: int
    stop: int
    t_start_s: float
    t_end_s: float


def phase_spans(record: RunRecord) -> list[PhaseSpan]:
    """The phases of a run in order, one span per contiguous run of equal phase index."""
    n = record.n_samples
    if n == 0:
        return []
    idx = np.asarray(record.phase_index).astype(np.int64)
    cuts = np.flatnonzero(np.diff(idx)) + 1
    starts = np.concatenate(([0], cuts))
    stops = np.concatenate((cuts, [n]))
    spans = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        k = int(idx[a])
        name = record.phase_names[k] if 0 <= k < len(record.phase_names) else f"phase {k}"
        t_end = record.time_s[b] if b < n else record.time_s[n - 1]
        spans.append(PhaseSpan(name, a, b, float(record.time_s[a]), float(t_end)))
    return spans


@dataclass(frozen=True)
class WaypointResult:
    """Arrival and overshoot at waypoint k (1-based)."""

    k: int
    position_m: tuple[float, float, float]
    arrival_s: float | None
    overshoot_m: float | None


def _event_arrival(record: RunRecord, k: int) -> float | None:
    # "reached waypoint 2 at t = ...; now waypoint 3" is about waypoint 2 only: the words must
    # be adjacent ("reached waypoint k", "arrived at waypoint k", "waypoint k reached").
    pattern = re.compile(rf"\b(reached|arrived\s+at|arrival\s+at)\s+(the\s+)?waypoint\s*{k}\b"
                         rf"|\bwaypoint\s*{k}\s+((was|is)\s+)?(reached|arrived)\b",
                         re.IGNORECASE)
    times = [e.time_s for e in record.events if pattern.search(e.message)]
    return float(min(times)) if times else None


def waypoint_results(record: RunRecord, params: AnalysisParams | None = None
                     ) -> list[WaypointResult]:
    """Arrival time and overshoot for each phase named "waypoint k".

    Arrival: the time of an event saying waypoint k was reached, else the first sample after the
    phase "waypoint k" ends, else (the phase lasts to the end of the run) the first time the load
    is within the arrival tolerance and slower than the arrival speed; None if none of these.
    Overshoot: with u the unit vector from the load's position when the phase begins to the
    waypoint, the largest (p_load - waypoint) . u during the phase after it first becomes >= 0;
    0 if the load never gets there along u; None (with the arrival) for a waypoint never
    reached."""
    params = params or AnalysisParams()
    spans = phase_spans(record)
    out: list[WaypointResult] = []
    seen: set[int] = set()
    n = record.n_samples
    for span in spans:
        match = _PHASE_WAYPOINT.match(span.name.strip())
        if match is None:
            continue
        k = int(match.group(1))
        if k in seen:  # a phase visited twice: the first visit defines arrival and overshoot
            continue
        seen.add(k)
        if record.waypoints_m.shape[0] >= k:
            w = np.asarray(record.waypoints_m[k - 1], dtype=float)
        else:
            w = np.asarray(record.reference_position_m[span.stop - 1], dtype=float)
        arrival = _event_arrival(record, k)
        if arrival is None and span.stop < n:
            arrival = float(record.time_s[span.stop])
        p = record.load_position_m[span.start:span.stop]
        if arrival is None:
            dist = np.linalg.norm(p - w, axis=1)
            speed = np.linalg.norm(record.load_velocity_mps[span.start:span.stop], axis=1)
            ok = np.flatnonzero((dist <= params.arrival_tolerance_m)
                                & (speed <= params.arrival_speed_mps))
            if ok.size:
                arrival = float(record.time_s[span.start + int(ok[0])])
        approach = w - p[0]
        length = float(np.linalg.norm(approach))
        overshoot: float | None
        if arrival is None:
            overshoot = None  # never reached: nothing to overshoot (n/a, never 0)
        elif length < 1e-9:
            overshoot = None  # no approach direction: the load started on the waypoint
        else:
            s = (p - w) @ (approach / length)
            crossed = np.flatnonzero(s >= 0.0)
            if crossed.size == 0:
                overshoot = 0.0
            else:
                i0 = int(crossed[0])
                tail = s[i0:]
                i = int(np.argmax(tail))
                ts = record.time_s[span.start + i0:span.stop]
                _, peak = _refine_extremum(ts, tail, np.array([i]))
                overshoot = max(float(peak[0]), 0.0)
        out.append(WaypointResult(k, (float(w[0]), float(w[1]), float(w[2])), arrival,
                                  overshoot))
    return sorted(out, key=lambda r: r.k)


def path_tracking_m(record: RunRecord, error_m: np.ndarray | None = None
                    ) -> tuple[float | None, float | None]:
    """(RMS error during the phases named "tracking", largest error after the last of them), m.

    The RMS is time-weighted over each tracking span (its samples up to the first sample of the
    next phase). None where the run has no such phase or no samples after it."""
    e = position_error_norm_m(record) if error_m is None else error_m
    spans = [s for s in phase_spans(record) if s.name.strip().lower() == "tracking"]
    if not spans:
        return None, None
    t = record.time_s
    integral, duration = 0.0, 0.0
    for s in spans:
        stop = min(s.stop + 1, record.n_samples)  # include the segment to the next phase
        integral += _trapezoid(e[s.start:stop] ** 2, t[s.start:stop])
        duration += float(t[stop - 1] - t[s.start])
    rms = math.sqrt(integral / duration) if duration > 0 else float(e[spans[0].start])
    end = spans[-1].stop
    after = float(np.max(e[end:])) if end < record.n_samples else None
    return rms, after


def final_error_m(record: RunRecord, final_point_m: tuple[float, float, float] | None,
                  error_m: np.ndarray | None = None) -> float | None:
    """|load - the mission's final point| at the last sample, m: the goal, not a reference
    that stopped short of it (a run cut short is far from it). Without the final point (a log
    without its mission), the error against the reference's last sample."""
    if record.n_samples == 0:
        return None
    if final_point_m is None:
        e = position_error_norm_m(record) if error_m is None else error_m
        return float(e[-1])
    return float(np.linalg.norm(record.load_position_m[-1] - np.asarray(final_point_m)))


def reference_completed(record: RunRecord, params: AnalysisParams
                        ) -> tuple[bool | None, str]:
    """(True when the reference reached its end, the final phase (the hover after a path or
    the last waypoint), and the load came within the final-point tolerance of the final point
    in it: the mission's tracking.final_m max when it sets one, else the arrival tolerance;
    for a delivery, reaching the hold after the climb; the reason when False). None: no
    samples."""
    n = record.n_samples
    if n == 0:
        return None, ""
    last = len(record.phase_names) - 1
    idx = np.asarray(record.phase_index).astype(np.int64)
    final = np.flatnonzero(idx == last)
    if final.size == 0 or last < 0:
        name = record.phase_names[int(idx[-1])] if 0 <= idx[-1] <= last else "?"
        return False, (f"the run ends at t = {float(record.time_s[-1]):.4g} s in phase "
                       f"'{name}', before its reference reached its end")
    if "released" in record.phase_names:
        # a delivery: its end is the hold after the climb, and the load was put down below the
        # final point, not brought to it (delivery.placement_error_m judges where it lies)
        return True, ""
    point = (np.asarray(params.final_point_m) if params.final_point_m is not None
             else np.asarray(record.reference_position_m[-1]))
    dist = np.linalg.norm(record.load_position_m[final] - point, axis=1)
    tolerance = (params.final_tolerance_m if params.final_tolerance_m is not None
                 else params.arrival_tolerance_m)
    if float(dist.min()) > tolerance:
        return False, (f"the load never came within {tolerance:g} m of the final point "
                       f"(closest {float(dist.min()):.4g} m)")
    return True, ""
