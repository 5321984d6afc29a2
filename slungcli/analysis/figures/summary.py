"""The summary figure: the run on one page, with the phase legend."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from slungcli.analysis.figures.axes import (
    _clip_y,
    _divergence_line,
    _extreme_band,
    _floor_line,
    _floored,
    _log_y,
    _metric,
    _phase_color,
    _plot,
    _shade_phases,
    _span_shade,
    _t_total,
    _threshold_band,
    decimation_indices,
    divergence_time_s,
    error_floor,
)
from slungcli.analysis.figures.flight import _slack_shade
from slungcli.analysis.figures.path import _points_label, _reference_line
from slungcli.analysis.figures.style import _SLACK_COLOR, _figure, _margins
from slungcli.analysis.figures.tracking import _arrival_lines
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.signals import intervals_below
from slungcli.analysis.tracking import phase_spans, position_error_norm_m
from slungcli.log.record import RunRecord


def _summary_figure(record: RunRecord, metrics: Mapping[str, Any], p: AnalysisParams, name: str,
                    verdict: str | None) -> Any:
    t = record.time_s
    fig = _figure(8.6, 12.0)
    grid = fig.subplots(2, 2)
    _margins(fig, left_in=0.8, right_in=0.3, top_in=1.3, bottom_in=0.95, hspace=0.72,
             wspace=0.22)
    head = f"{name}: {verdict}" if verdict else f"{name}: summary"
    color = "tab:red" if verdict and verdict.upper().startswith("FAIL") else (
        "tab:green" if verdict and verdict.upper().startswith("PASS") else "k")
    # a long verdict (a diverged run's) wraps onto a second line instead of running off
    import textwrap

    lines = textwrap.wrap(head, 125)
    if len(lines) > 2:
        lines = [lines[0], textwrap.shorten(" ".join(lines[1:]), 125, placeholder=" ...")]
    fig.suptitle("\n".join(lines), color=color, y=0.99, va="top",
                 fontsize=12 if len(lines) == 1 else 10.5)
    t_end = max(float(t[-1]), divergence_time_s(record) or 0.0)
    t_end = t_end if t_end > t[0] else float(t[0]) + 1.0
    # swing angle
    ax = grid[0, 0]
    _threshold_band(ax, record, p.swing_threshold_deg, f"< {p.swing_threshold_deg:g} deg")
    _plot(ax, t, record.swing_angle_deg, color="tab:purple", label="swing angle", zorder=3)
    settle = _metric(metrics, "swing.settling_time_s")
    if settle is not None and settle > t[0]:
        ax.axvline(settle, color="tab:green", ls="--", lw=1.2, label=f"settles {settle:.3g} s")
    ax.set_ylabel("swing angle [deg]")
    peak = _metric(metrics, "swing.peak_deg")
    ax.set_title("swing" + (f" (peak {peak:.3g} deg)" if peak is not None else ""), loc="left",
                 y=1.0)
    # error magnitude
    ax = grid[0, 1]
    error = position_error_norm_m(record)
    tol = p.tracking_tolerance_m
    # the axis fitted to the data, not to a fixed 1e-6 m, but always showing the tolerance
    floor = error_floor(error, tol)
    norm, floored = _floored(error, floor)
    _plot(ax, t, norm, color="k", label="|e|")
    ax.axhline(tol, color="tab:green", ls="--", lw=1.2, label=f"tolerance {tol:g} m")
    _arrival_lines(ax, metrics)
    _log_y(ax)
    top = 1.3 * max(float(norm.max()), tol)
    ax.set_ylim(floor / 2.0 if floored else max(float(norm.min()) / 2.0, floor / 2.0), top)
    if floored:
        _floor_line(ax, "m", floor, short=True)
    ax.set_ylabel("|load position error| [m] (log scale)")
    final = _metric(metrics, "tracking.final_m")
    ax.set_title("tracking" + (f" (final {final:.3g} m)" if final is not None else ""),
                 loc="left", y=1.0)
    # tension
    ax = grid[1, 0]
    if not _slack_shade(ax, record, "slack"):  # the hybrid cable's own intervals, if any
        _span_shade(ax, intervals_below(t, record.tension_n, 0.0), _SLACK_COLOR, "slack",
                    _t_total(record))
    band = _extreme_band(ax, record, "tension_min_n", "tension_max_n", color="tab:orange",
                         label="every step", zorder=2)
    _plot(ax, t, record.tension_n, color="tab:brown", label="tension", zorder=3)
    static = _metric(metrics, "tension.static_n")
    if static is not None:
        ax.axhline(static, color="0.3", ls="--", lw=1.0, label="m_l g")
    ax.axhline(0.0, color="tab:red", lw=0.9)
    _clip_y(ax, t, [record.tension_n, *band], "N", keep=[0.0] + ([static] if static else []))
    _snap_marks(ax, record)
    ax.set_ylabel("cable tension [N]")
    slack = _metric(metrics, "tension.slack_time_s")
    ax.set_title("cable tension" + (f" (slack {slack:.3g} s)" if slack else ""), loc="left",
                 y=1.0)
    for a in (grid[0, 0], grid[0, 1], grid[1, 0]):
        _divergence_line(a, record)
        a.set_xlim(float(t[0]), t_end)
        a.set_xlabel("time [s]")
        _shade_phases([a], record, label=False)
        # above the panel, right of its title: a legend inside would cover the data (the
        # error spans the whole log axis, the swing and tension the whole time axis)
        entries = len(a.get_legend_handles_labels()[1])
        legend = a.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.2,
                          ncols=4 if entries == 4 else 3, fontsize=7.5, handlelength=1.5,
                          columnspacing=1.0)
        # the title above the legend, never under it: pad by the legend's own height
        height_pt = legend.get_window_extent(fig.canvas.get_renderer()).height * 72.0 / fig.dpi
        a.set_title(a.get_title(loc="left"), loc="left", pad=max(30.0, height_pt + 4.0))
    _phase_legend(fig, record)
    # top view
    ax = grid[1, 1]
    pl, ref = record.load_position_m, _reference_line(record)
    i, j = decimation_indices(pl), decimation_indices(ref)
    ax.plot(ref[j, 0], ref[j, 1], "k--", lw=1.0, label="reference")
    ax.plot(pl[i, 0], pl[i, 1], color="tab:blue", lw=1.4, label="load")
    if record.waypoints_m.shape[0]:
        ax.plot(record.waypoints_m[:, 0], record.waypoints_m[:, 1], "D", color="tab:purple",
                label=_points_label(record), zorder=4)
    # start and end over everything else (they often sit on a waypoint)
    ax.plot(pl[0, 0], pl[0, 1], "o", color="tab:green", mec="k", label="start", zorder=6)
    ax.plot(pl[-1, 0], pl[-1, 1], "X", color="tab:red", mec="k", ms=8, label="end", zorder=7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("path seen from above", loc="left", pad=30.0)
    ax.legend(loc="best")
    return fig


def _snap_marks(ax: Any, record: RunRecord) -> None:
    """Mark each snap of the hybrid cable (the taut-again impulse) at its sample, on the
    tension curve, with the largest impulse in the legend."""
    impulse = record.cable_snap_impulse_max_ns
    if impulse.shape[0] != record.n_samples or not np.any(impulse > 0.0):
        return
    k = np.flatnonzero(impulse > 0.0)
    top = float(impulse.max())
    many = k.shape[0] > 1
    ax.plot(record.time_s[k], record.tension_n[k], "v", color="tab:red", mec="k", ms=7,
            zorder=8, label=(f"snaps ({k.shape[0]}),\nlargest {top:.3g} N s" if many
                             else f"snap, impulse\n{top:.3g} N s"))


def _phase_legend(fig: Any, record: RunRecord) -> None:
    """One legend of the phase colours for a figure whose panels are shaded but not labelled."""
    from matplotlib.patches import Patch

    spans = phase_spans(record)
    order: dict[str, int] = {}
    for s in spans:
        order.setdefault(s.name, len(order))
    if len(order) < 2:
        return
    handles = [Patch(color=_phase_color(n, order), label=n) for n in order]
    fig.legend(handles=handles, loc="lower center", ncols=min(len(handles), 8),
               title="phases (background)", frameon=False, bbox_to_anchor=(0.5, 0.0))
