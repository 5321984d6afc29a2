"""Axis helpers shared by the figures: decimation, phase shading, time axes, thresholds, log
scales, robust limits, the divergence line.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from slungcli.analysis.figures.style import (
    _HOVER_COLOR,
    _PHASE_COLORS,
    _SETTLED_COLOR,
    MAX_POINTS,
    _legend,
)
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.tracking import phase_spans
from slungcli.log.record import RunRecord

# ---------------------------------------------------------------------------------------------
# Helpers


def decimation_indices(y: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Sample indices to draw: all if few, else the first and last plus each bucket's min and max
    (of every column), so the drawn line keeps every peak the eye would see."""
    n = y.shape[0]
    if n <= max_points:
        return np.arange(n)
    y2 = y.reshape(n, -1)
    buckets = max(max_points // (2 * y2.shape[1]), 1)
    size = math.ceil(n / buckets)
    pad = buckets * size - n
    idx = [np.array([0, n - 1])]
    for j in range(y2.shape[1]):
        col = np.concatenate([y2[:, j], np.full(pad, y2[-1, j])]).reshape(buckets, size)
        base = np.arange(buckets) * size
        idx.append(np.minimum(base + np.argmin(col, axis=1), n - 1))
        idx.append(np.minimum(base + np.argmax(col, axis=1), n - 1))
    return np.unique(np.concatenate(idx))


def _plot(ax: Any, t: np.ndarray, y: np.ndarray, **kwargs: Any) -> Any:
    i = decimation_indices(y)
    return ax.plot(t[i], y[i], **kwargs)


def _extreme_band(ax: Any, record: RunRecord, low: str, high: str, **kwargs: Any
                  ) -> list[np.ndarray]:
    """Draw, as thin lines under the sampled curve, the per-step extremes `low` and `high`
    (RunRecord fields: the least and largest value over the steps since the sample before), so
    that a peak between log samples shows as the metrics report it (a shaded band of one
    sample's width would be narrower than a pixel); the arrays drawn (for the y limits), none
    when the run lacks them."""
    lo, hi = getattr(record, low), getattr(record, high)
    if lo.shape[0] != record.n_samples or hi.shape[0] != record.n_samples:
        return []
    label = kwargs.pop("label", None)
    t = record.time_s
    for k, values in enumerate((hi, lo)):
        i = decimation_indices(values)
        ax.plot(t[i], values[i], lw=0.8, alpha=0.55, label=label if k == 0 else None, **kwargs)
    return [lo, hi]


def mission_name(record: RunRecord) -> str:
    """The mission name from the run metadata, else from the stored mission, else 'run'."""
    for key in ("mission", "mission_name", "name"):
        if record.metadata.get(key):
            return str(record.metadata[key])
    try:
        data = json.loads(record.mission_json) if record.mission_json.strip() else {}
    except ValueError:
        data = {}
    if isinstance(data, Mapping) and isinstance(data.get("name"), str):
        return data["name"]
    return "run"


def _phase_color(name: str, order: dict[str, int]) -> str:
    if name.strip().lower() == "hover":
        return _HOVER_COLOR
    return _PHASE_COLORS[order[name] % len(_PHASE_COLORS)]


def _shade_phases(axes: Sequence[Any], record: RunRecord, label: bool = True) -> None:
    """Shade each phase span on every axis; with label, name the phases once, just above the
    first axis. A run with a single phase is not shaded (there is nothing to tell apart)."""
    spans = phase_spans(record)
    if len({s.name for s in spans}) < 2:
        return
    from matplotlib.transforms import blended_transform_factory

    order: dict[str, int] = {}
    for s in spans:
        order.setdefault(s.name, len(order))
    for ax in axes:
        for s in spans:
            ax.axvspan(s.t_start_s, s.t_end_s, color=_phase_color(s.name, order), alpha=0.55,
                       lw=0, zorder=0)
    if not label:
        return
    top = axes[0]
    trans = blended_transform_factory(top.transData, top.transAxes)
    t0, t_total = float(record.time_s[0]), _t_total(record)
    fig = top.get_figure()
    width_px = top.get_position().width * fig.get_figwidth() * fig.dpi
    s_per_px = t_total / max(width_px, 1.0)
    # Greedy placement left to right: each name centred on its span if it fits, else pushed
    # right of the previous name (a short first phase still gets its name); a name that would
    # run off the panel is left out.
    right = t0
    labelled: set[str] = set()
    for s in spans:
        if s.name in labelled:
            continue
        half = 0.5 * (6.5 * len(s.name) + 10.0) * s_per_px  # 8 pt text, about 6.5 px a letter
        left = max(0.5 * (s.t_start_s + s.t_end_s) - half, right + 4 * s_per_px, t0)
        if left + 2 * half > t0 + t_total or left > s.t_end_s:
            continue
        labelled.add(s.name)
        right = left + 2 * half
        top.text(left + half, 1.015, s.name, transform=trans, ha="center",
                 va="bottom", fontsize=8, color="0.25", clip_on=False,
                 bbox={"boxstyle": "round,pad=0.2", "fc": _phase_color(s.name, order),
                       "ec": "none"})


def _finish_time_axes(axes: Sequence[Any], record: RunRecord) -> None:
    t = record.time_s
    t_div = divergence_time_s(record)
    for k, ax in enumerate(axes):
        if t_div is not None:
            _divergence_line(ax, record, label=k == 0)
            if k == 0:
                _legend(ax)  # again: the marker joins the top legend
        end = max(float(t[-1]), t_div or 0.0)  # the divergence time may follow the last sample
        ax.set_xlim(float(t[0]), end if end > t[0] else float(t[0]) + 1.0)
    axes[-1].set_xlabel("time [s]")
    _shade_phases(axes, record)


def _params(record: RunRecord, params: AnalysisParams | None) -> AnalysisParams:
    if params is not None:
        return params
    from slungcli.analysis.params import params_from_mission

    return params_from_mission(record.mission_json)


def _metric(metrics: Mapping[str, Any], name: str) -> float | None:
    value = metrics.get(name)
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else None


def _span_shade(ax: Any, intervals: Sequence[tuple[float, float]], color: str, label: str | None,
                t_total: float) -> None:
    """Shade intervals; each at least 0.4 % of the time axis wide, so a 0.1 s slack in a 240 s
    run still shows."""
    min_width = 0.004 * t_total
    for k, (a, b) in enumerate(intervals):
        if b - a < min_width:
            mid = 0.5 * (a + b)
            a, b = mid - 0.5 * min_width, mid + 0.5 * min_width
        ax.axvspan(a, b, color=color, alpha=0.75, lw=0, zorder=1, label=label if k == 0 else None)


def _threshold_band(ax: Any, record: RunRecord, threshold_deg: float, label: str) -> None:
    """The settling band [0, threshold] with its edge drawn, and a y range that shows both the
    swing and the band (the band never fills the panel)."""
    ax.axhspan(0.0, threshold_deg, color=_SETTLED_COLOR, alpha=0.45, lw=0, zorder=1, label=label)
    ax.axhline(threshold_deg, color="tab:green", lw=0.9, zorder=2)
    top = float(np.nanmax(record.swing_angle_deg)) if record.n_samples else 0.0
    ax.set_ylim(0.0, 1.08 * max(top, 2.5 * threshold_deg))


def _log_y(ax: Any) -> None:
    """Log y axis with a tick per decade and no minor ticks: minor ticks cost a tenth of a second
    per panel to draw and add nothing the grid does not show."""
    from matplotlib.ticker import LogLocator, NullLocator

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10.0, numticks=12))
    ax.yaxis.set_minor_locator(NullLocator())


def _t_total(record: RunRecord) -> float:
    return max(float(record.time_s[-1] - record.time_s[0]), 1e-9)


LOG_FLOOR = 1e-6  # log-scale panels draw values below this (exact zeros) at this floor


def _floored(y: np.ndarray, floor: float = LOG_FLOOR) -> tuple[np.ndarray, bool]:
    """y clipped from below at the floor of a log axis, and whether anything was clipped."""
    return np.maximum(y, floor), bool(np.any(y < floor))


def data_floor(y: np.ndarray, floor: float = LOG_FLOOR) -> float:
    """A log axis's floor fitted to the data: the decade below the 1st percentile of the
    positive values (never below `floor`), so that the axis does not spend decades on a floor
    the data never reach (a run whose error starts at exactly 0)."""
    y = np.asarray(y, dtype=float)
    positive = y[np.isfinite(y) & (y > 0.0)]
    if positive.size == 0:
        return floor
    low = float(np.percentile(positive, 1.0))
    return max(floor, 10.0 ** math.floor(math.log10(low)))


def error_floor(error: np.ndarray, tolerance_m: float) -> float:
    """The floor of a log axis of the position error: fitted to the data (`data_floor`), but
    at most the decade of the tolerance, so the tolerance line is always above it."""
    cap = 10.0 ** math.floor(math.log10(tolerance_m)) if tolerance_m > 0 else 1.0
    return min(data_floor(error), cap)


def _floor_line(ax: Any, unit: str, floor: float = LOG_FLOOR, short: bool = False) -> None:
    """Say where a log axis floors its values, so that an exact zero is not read as 1 um."""
    ax.axhline(floor, color="0.45", ls=":", lw=1.0,
               label=f"below {floor:g} {unit}\n(and 0) drawn at it" if short else
               f"floor {floor:g} {unit}:\nsmaller values\n(and zeros) drawn here")
    lo, hi = ax.get_ylim()
    ax.set_ylim(min(lo, floor / 2.0), hi)


def robust_limits(values: Sequence[np.ndarray], spread: float = 4.0, margin: float = 0.08
                  ) -> tuple[float, float] | None:
    """y limits that show the bulk of the data when a few samples are far out (a final spike,
    an initial torque kick): the 1st..99th percentile range, widened by `margin`; None (use
    the full range) when the extremes lie within `spread` times that range of it."""
    data = np.concatenate([np.asarray(v, dtype=float).ravel() for v in values])
    data = data[np.isfinite(data)]
    if data.size < 20:
        return None
    p_lo, p_hi = (float(x) for x in np.percentile(data, [1.0, 99.0]))
    full_lo, full_hi = float(data.min()), float(data.max())
    width = max(p_hi - p_lo, 1e-12 * max(abs(full_lo), abs(full_hi), 1.0))
    if full_hi - full_lo <= spread * width:
        return None
    pad = margin * width
    return p_lo - pad, p_hi + pad


def _clip_y(ax: Any, t: np.ndarray, values: Sequence[np.ndarray], unit: str,
            keep: Sequence[float] = ()) -> None:
    """Robust y limits (`robust_limits`, widened to include the `keep` levels) and, when they
    clip, a note in the panel naming the clipped extremes and when they happen."""
    limits = robust_limits(values)
    if limits is None:
        return
    lo, hi = limits
    for level in keep:
        lo, hi = min(lo, level), max(hi, level)
    pad = 0.04 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    ax.set_ylim(lo, hi)
    notes = []
    stacked = np.column_stack([np.asarray(v, dtype=float).reshape(t.shape[0], -1)
                               for v in values])
    col_max, col_min = np.nanmax(stacked, axis=1), np.nanmin(stacked, axis=1)
    if np.nanmax(col_max) > hi:
        i = int(np.nanargmax(col_max))
        notes.append(f"max {col_max[i]:.4g} {unit} at {t[i]:.4g} s")
    if np.nanmin(col_min) < lo:
        i = int(np.nanargmin(col_min))
        notes.append(f"min {col_min[i]:.4g} {unit} at {t[i]:.4g} s")
    if notes:
        ax.text(0.995, 0.97, "axis clipped (1st..99th percentile): " + "; ".join(notes),
                transform=ax.transAxes, ha="right", va="top", fontsize=7.5, color="0.2",
                bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.6", "alpha": 0.9},
                zorder=10)


def divergence_time_s(record: RunRecord) -> float | None:
    """When a diverged or crashed run stopped: its divergence or crash event, else its last
    sample; None if the run did not stop early."""
    status = str(record.metadata.get("status", "")).strip().lower()
    if status not in ("diverged", "crashed"):
        return None
    times = [e.time_s for e in record.events if e.name in ("divergence", "crash")
             or status in e.message.lower()]
    return float(min(times)) if times else float(record.time_s[-1])


def _divergence_line(ax: Any, record: RunRecord, label: bool = True) -> None:
    t_div = divergence_time_s(record)
    if t_div is not None:
        ax.axvline(t_div, color="tab:red", ls="-.", lw=1.4, zorder=6,
                   label=f"{_stop_word(record)} at {t_div:.4g} s" if label else None)


def _stop_word(record: RunRecord) -> str:
    return "crashed" if str(record.metadata.get("status", "")).strip().lower() == "crashed" \
        else "diverged"


def _is_path(record: RunRecord) -> bool:
    return any(n.strip().lower() == "tracking" for n in record.phase_names)
