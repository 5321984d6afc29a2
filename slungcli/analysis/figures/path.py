"""The path figure: the load's path against the reference, in 3D to scale, or against time when
it is too narrow for a 3D view (a hover, a vertical mission)."""

from __future__ import annotations

from typing import Any

import numpy as np

from slungcli.analysis.figures.axes import _finish_time_axes, _is_path, _plot, decimation_indices
from slungcli.analysis.figures.style import _PHASE_WAYPOINT_NAME, _figure, _legend, _stacked
from slungcli.log.record import RunRecord


def _reference_line(record: RunRecord) -> np.ndarray:
    if record.reference_path_m.shape[0] >= 2:
        return np.asarray(record.reference_path_m, dtype=float)
    return record.reference_position_m


def _points_label(record: RunRecord) -> str:
    """What record.waypoints_m holds: the simulator stores the waypoints, the path's start,
    safety and final points, or the hover point."""
    if _is_path(record):
        return "start, safety and\nfinal points"
    if any(_PHASE_WAYPOINT_NAME.match(n.strip()) for n in record.phase_names):
        return "waypoints"
    return "hover point"


SIDE_VIEW_BELOW_M = 1.0  # a path narrower than this horizontally is drawn against time


def horizontal_span_m(record: RunRecord) -> float:
    """The larger of the x and y extents of everything the path figure draws (load, quadrotor,
    reference, waypoints), m."""
    parts = [record.load_position_m, record.quad_position_m, _reference_line(record)]
    if record.waypoints_m.shape[0]:
        parts.append(record.waypoints_m)
    allp = np.vstack([p for p in parts if p.shape[0]])
    return float(np.max(allp[:, :2].max(axis=0) - allp[:, :2].min(axis=0)))


def _path_figure(record: RunRecord, name: str) -> Any:
    """The 3D path, axes to scale; a hover or vertical mission (narrower than
    SIDE_VIEW_BELOW_M horizontally) is a sliver in 3D with overlapping ticks, so it is drawn
    against time instead (`_time_view`)."""
    span = horizontal_span_m(record)
    if span < SIDE_VIEW_BELOW_M:
        return _time_view(record, name, span)
    return _path_3d(record, name)


def _time_view(record: RunRecord, name: str, span_m: float) -> Any:
    """x, y and z of the load, the quadrotor and the reference against time, one panel each."""
    t = record.time_s
    pl, pq = record.load_position_m, record.quad_position_m
    allz = np.concatenate([pl[:, 2], pq[:, 2]])
    fig, axes = _stacked(3, 8.0, f"{name}: path of the load and the quadrotor against time")
    fig.text(0.5, 1.0 - 0.42 / 8.0, f"the path spans {span_m:.3g} m horizontally and "
             f"{float(allz.max() - allz.min()):.3g} m vertically: a 3D view would be a sliver",
             ha="center", va="top", fontsize=9, color="0.3")
    fig.subplots_adjust(top=1.0 - 0.95 / 8.0)
    ref = record.reference_position_m
    for j, (ax, axis) in enumerate(zip(axes, "xyz", strict=True)):
        _plot(ax, t, pq[:, j], color="tab:orange", lw=0.9, alpha=0.8, label="quadrotor")
        _plot(ax, t, pl[:, j], color="tab:blue", lw=1.4, label="load")
        if ref.shape[0] == t.shape[0]:
            _plot(ax, t, ref[:, j], color="k", ls="--", lw=1.0, label="load reference")
        ax.plot([t[0]], [pl[0, j]], "o", color="tab:green", mec="k", ms=6, zorder=6,
                label="load start")
        ax.plot([t[-1]], [pl[-1, j]], "X", color="tab:red", mec="k", ms=8, zorder=7,
                label="load end")
        ax.set_ylabel(f"{axis} [m]")
    _legend(axes[0])  # the same curves on every panel: named once
    _finish_time_axes(axes, record)
    return fig


def _path_3d(record: RunRecord, name: str) -> Any:
    fig = _figure(7.5, 9.0)
    # computed_zorder off: the artists' own zorder decides, so the start and end markers are
    # drawn over the lines and the waypoint diamonds (mplot3d otherwise sorts by depth)
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.02, top=0.95)
    fig.suptitle(f"{name}: 3D path of the load and the quadrotor", y=0.985, va="top")
    pl, pq, ref = record.load_position_m, record.quad_position_m, _reference_line(record)
    i = decimation_indices(pl, 2000)
    ax.plot(pq[i, 0], pq[i, 1], pq[i, 2], color="tab:orange", lw=0.9, alpha=0.8,
            label="quadrotor")
    ax.plot(pl[i, 0], pl[i, 1], pl[i, 2], color="tab:blue", lw=1.6, label="load")
    j = decimation_indices(ref, 2000)
    ax.plot(ref[j, 0], ref[j, 1], ref[j, 2], color="k", ls="--", lw=1.0, label="reference")
    wps = record.waypoints_m
    if wps.shape[0]:
        ax.scatter(wps[:, 0], wps[:, 1], wps[:, 2], color="tab:purple", s=45, marker="D",
                   label=_points_label(record), depthshade=False, zorder=4)
        for k, wpt in enumerate(wps, start=1):
            ax.text(wpt[0], wpt[1], wpt[2], f"  {k}", fontsize=9, color="tab:purple")
    ax.scatter(*pl[0], color="tab:green", s=40, marker="o", label="load start",
               depthshade=False, zorder=6, edgecolors="k", linewidths=0.6)
    ax.scatter(*pl[-1], color="tab:red", s=55, marker="X", label="load end", depthshade=False,
               zorder=7, edgecolors="k", linewidths=0.6)
    allp = np.vstack([pl[i], pq[i], ref[j]] + ([wps] if wps.shape[0] else []))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, 0.1 * max(float(np.max(hi - lo)), 1e-3))
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    ax.set_box_aspect(tuple(span), zoom=0.9)  # equal scale on all axes: the path is not distorted
    ax.text2D(0.99, 0.02, "axes to scale (1 m is the same length on x, y and z)",
              transform=ax.transAxes, ha="right", fontsize=8, color="0.3")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, 0.95))
    return fig
