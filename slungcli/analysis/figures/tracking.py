"""The tracking figure: the load's position error with waypoint arrivals."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from slungcli.analysis.figures.axes import (
    _finish_time_axes,
    _floor_line,
    _floored,
    _log_y,
    _metric,
    _plot,
    error_floor,
)
from slungcli.analysis.figures.style import _AXIS_COLORS, _legend, _stacked
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.tracking import position_error_norm_m
from slungcli.log.record import RunRecord


def _arrival_lines(ax: Any, metrics: Mapping[str, Any]) -> None:
    first = True
    for key, value in metrics.items():
        if key.endswith("_arrival_s") and isinstance(value, int | float):
            ax.axvline(value, color="0.25", ls=":", lw=1.2,
                       label="waypoint arrival" if first else None)
            first = False


def _error_figure(record: RunRecord, metrics: Mapping[str, Any], p: AnalysisParams,
                  name: str) -> Any:
    t, e = record.time_s, record.load_position_error_m
    fig, axes = _stacked(2, 6.5, f"{name}: load position error (load minus reference)")
    ax = axes[0]
    for j, axis in enumerate("xyz"):
        _plot(ax, t, e[:, j], color=_AXIS_COLORS[j], label=f"e{axis}")
    ax.axhline(0.0, color="0.5", lw=0.7)
    ax.set_ylabel("error per axis [m]")
    _legend(ax)
    ax = axes[1]
    tol = p.tracking_tolerance_m
    error = position_error_norm_m(record)
    floor = error_floor(error, tol)  # fitted to the data, as the summary's tracking panel
    norm, floored = _floored(error, floor)  # log scale: zeros at the floor
    _plot(ax, t, norm, color="k", label="|e|")
    ax.axhline(tol, color="tab:green", ls="--", lw=1.2, label=f"tolerance {tol:g} m")
    settle = _metric(metrics, "tracking.settling_time_s")
    if settle is not None and settle > t[0]:
        ax.axvline(settle, color="tab:green", lw=1.2,
                   label=f"within tolerance\nfrom {settle:.3g} s")
    _arrival_lines(ax, metrics)
    _log_y(ax)
    ax.set_ylim(floor / 2.0 if floored else max(float(norm.min()) / 2.0, floor / 2.0),
                1.3 * max(float(norm.max()), tol))
    if floored:
        _floor_line(ax, "m", floor)
    ax.set_ylabel("|error| [m] (log scale)")
    final, rms = _metric(metrics, "tracking.final_m"), _metric(metrics, "tracking.rms_m")
    if final is not None and rms is not None:
        ax.plot([], [], " ", label=f"final {final:.3g} m\nRMS {rms:.3g} m")
    _legend(ax)
    _finish_time_axes(axes, record)
    return fig
