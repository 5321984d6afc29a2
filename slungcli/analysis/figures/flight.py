"""Real-flight figures (issue 10): rotor speeds with their limits (runs with rotors) and the
wind at the quadrotor and the load (runs with wind); the hybrid cable's slack intervals."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from slungcli.analysis.figures.axes import (
    _clip_y,
    _finish_time_axes,
    _metric,
    _plot,
    _span_shade,
    _t_total,
)
from slungcli.analysis.figures.style import _AXIS_COLORS, _SLACK_COLOR, _legend, _stacked
from slungcli.analysis.flight import rotor_speed_limits_radps
from slungcli.log.record import RunRecord

_SATURATED_COLOR = "#f6d28b"


def runs_of(flag: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample index of each run of consecutive non-zero entries of flag."""
    on = np.concatenate([[False], np.asarray(flag) != 0.0, [False]])
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def slack_intervals_s(record: RunRecord) -> list[tuple[float, float]]:
    """The hybrid cable's slack intervals (s): each run of slack samples, from the time it went
    slack (its first sample's time minus the slack time since the sample before) to the snap
    (its last sample's time plus the slack time of the next sample's interval); a slack bounce
    between two taut samples is an interval of its slack time ending at its sample."""
    t, slack = record.time_s, record.cable_slack_s
    out = []
    for a, b in runs_of(record.cable_taut == 0.0):
        end = t[b] + (slack[b + 1] if b + 1 < t.shape[0] else 0.0)
        out.append((float(t[a] - slack[a]), float(end)))
    # slack within a sample interval that starts and ends taut
    taut = record.cable_taut != 0.0
    before_taut = np.concatenate([[True], taut[:-1]])
    for k in np.flatnonzero(taut & before_taut & (record.cable_slack_s > 0.0)).tolist():
        out.append((float(t[k] - slack[k]), float(t[k])))
    return sorted(out)


def _motors_figure(record: RunRecord, metrics: Mapping[str, Any], name: str) -> Any:
    t = record.time_s
    fig, axes = _stacked(3, 9.0, f"{name}: rotor speeds and their limits")
    ax = axes[0]
    saturated = [(float(t[a]), float(t[b])) for a, b in runs_of(record.motor_saturated)]
    _span_shade(ax, saturated, _SATURATED_COLOR, "command clipped", _t_total(record))
    for j in range(4):
        _plot(ax, t, record.motor_speed_radps[:, j], color=_AXIS_COLORS[j],
              label=f"rotor {j + 1}", zorder=3)
    low, high = rotor_speed_limits_radps(record.mission_json)
    if high is not None:
        ax.axhline(high, color="tab:red", lw=1.0, ls="--", label=f"max {high:.4g} rad/s")
    if low is not None:
        ax.axhline(low, color="tab:red", lw=1.0, ls=":", label=f"min {low:.4g} rad/s")
    fraction = _metric(metrics, "motors.max_speed_fraction")
    if fraction is not None:
        ax.plot([], [], " ", label=f"peak {fraction:.3g} of max")
    ax.set_ylabel("rotor speed [rad/s]")
    _legend(ax)
    ax = axes[1]
    for j in range(4):
        _plot(ax, t, record.motor_speed_command_radps[:, j], color=_AXIS_COLORS[j],
              label=f"command {j + 1}", zorder=3)
    if high is not None:
        ax.axhline(high, color="tab:red", lw=1.0, ls="--", label="max")
    if low is not None:
        ax.axhline(low, color="tab:red", lw=1.0, ls=":", label="min")
    total = _metric(metrics, "motors.saturation_time_s")
    if total is not None:
        ax.plot([], [], " ", label=f"clipped {total:.3g} s")
    ax.set_ylabel("speed command [rad/s]")
    _legend(ax)
    # The four speeds differ by a fraction of a percent (they overlap above): their differences
    # from the mean are what turn the vehicle (the torque), so they get their own scale.
    ax = axes[2]
    speed = record.motor_speed_radps
    differential = speed - speed.mean(axis=1, keepdims=True)
    for j in range(4):
        _plot(ax, t, differential[:, j], color=_AXIS_COLORS[j], label=f"rotor {j + 1}", zorder=3)
    ax.axhline(0.0, color="0.5", lw=0.7)
    ax.plot([], [], " ", label="speed less the mean\nof the four: what\ncarries the torque")
    _clip_y(ax, t, [differential], "rad/s", keep=[0.0])
    ax.set_ylabel("differential speed [rad/s]")
    _legend(ax)
    _finish_time_axes(axes, record)
    return fig


def _wind_figure(record: RunRecord, metrics: Mapping[str, Any], name: str) -> Any:
    t = record.time_s
    same = record.wind_at_load_mps.shape == record.wind_at_quad_mps.shape and bool(
        np.array_equal(record.wind_at_load_mps, record.wind_at_quad_mps))
    if same:  # one air velocity for both bodies (a uniform wind): one panel, said so
        fig, axes = _stacked(1, 4.2, f"{name}: wind (the same air velocity at the quadrotor "
                             "and the load)")
        panels = ((axes[0], record.wind_at_quad_mps, "quadrotor and the load"),)
    else:
        fig, axes = _stacked(2, 6.5, f"{name}: wind at the quadrotor and the load")
        panels = ((axes[0], record.wind_at_quad_mps, "quadrotor"),
                  (axes[1], record.wind_at_load_mps, "load"))
    for ax, values, where in panels:
        for j, axis in enumerate("xyz"):
            _plot(ax, t, values[:, j], color=_AXIS_COLORS[j], label=f"w {axis}")
        _plot(ax, t, np.linalg.norm(values, axis=1), color="0.2", lw=1.2, label="|w|")
        ax.axhline(0.0, color="0.5", lw=0.7)
        ax.set_ylabel("wind [m/s]" if same else f"wind at the {where} [m/s]")
        _legend(ax)
    top = _metric(metrics, "wind.max_speed_mps")
    if top is not None:
        axes[0].plot([], [], " ", label=f"max |w| {top:.3g} m/s")
        _legend(axes[0])
    _finish_time_axes(axes, record)
    return fig


def _slack_shade(ax: Any, record: RunRecord, label: str | None = "slack (hybrid cable)"
                 ) -> bool:
    """Shade the hybrid cable's slack intervals; False when the run has none of its data."""
    if record.cable_taut.shape[0] != record.n_samples or record.n_samples == 0:
        return False
    _span_shade(ax, slack_intervals_s(record), _SLACK_COLOR, label, _t_total(record))
    return True
