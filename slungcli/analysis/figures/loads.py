"""Thrust and tension, attitude (roll, pitch, yaw), and torque figures."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from slungcli.analysis.figures.axes import (
    _clip_y,
    _extreme_band,
    _finish_time_axes,
    _metric,
    _plot,
    _span_shade,
    _t_total,
)
from slungcli.analysis.figures.flight import _slack_shade
from slungcli.analysis.figures.style import _AXIS_COLORS, _SLACK_COLOR, _legend, _stacked
from slungcli.analysis.loads import applied_thrust_n, has_rotors
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.signals import intervals_below
from slungcli.log.record import RunRecord


def _thrust_tension_figure(record: RunRecord, metrics: Mapping[str, Any], p: AnalysisParams,
                           name: str) -> Any:
    t = record.time_s
    fig, axes = _stacked(2, 6.5, f"{name}: quadrotor thrust and cable tension")
    ax = axes[0]
    # the per-step extremes are of the command (/control.thrust_n); with rotors the plant's
    # thrust is their output, drawn and labelled apart
    rotors = has_rotors(record)
    band = _extreme_band(ax, record, "thrust_min_n", "thrust_max_n", color="tab:cyan",
                         label="commanded: min, max\nof every step" if rotors
                         else "min, max of\nevery step")
    thrust = applied_thrust_n(record)
    if rotors:
        _plot(ax, t, record.thrust_n, color="0.55", label="commanded |f^n|", lw=0.8)
    _plot(ax, t, thrust, color="tab:blue",
          label="applied (rotors' output)" if rotors else "thrust T (as commanded)")
    hover = _metric(metrics, "thrust.hover_n")
    if hover is not None:
        ax.axhline(hover, color="0.3", ls="--", lw=1.0,
                   label=f"hover (m_q + m_l) g\n= {hover:.3g} N")
    _clip_y(ax, t, [thrust, record.thrust_n, *band], "N",
            keep=[hover] if hover is not None else [])
    ax.set_ylabel("thrust [N]")
    _legend(ax)
    ax = axes[1]
    if not _slack_shade(ax, record):  # the hybrid cable's own slack intervals, if it has them
        slack = intervals_below(t, record.tension_n, 0.0)
        _span_shade(ax, slack, _SLACK_COLOR, "slack (tension <= 0)", _t_total(record))
    band = _extreme_band(ax, record, "tension_min_n", "tension_max_n", color="tab:orange",
                         label="min, max of\nevery step", zorder=2)
    _plot(ax, t, record.tension_n, color="tab:brown", label="cable tension", zorder=3)
    static = _metric(metrics, "tension.static_n")
    if static is not None:
        ax.axhline(static, color="0.3", ls="--", lw=1.0, label=f"m_l g = {static:.3g} N")
    ax.axhline(0.0, color="tab:red", lw=0.9, label="zero")
    _clip_y(ax, t, [record.tension_n, *band], "N", keep=[0.0] + ([static] if static else []))
    ax.set_ylabel("tension [N]")
    _legend(ax)
    _finish_time_axes(axes, record)
    return fig


def roll_pitch_yaw_deg(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Z-Y-X Euler angles (roll phi, pitch theta, yaw psi), deg, of unit quaternions q (n, 4),
    scalar first, body to inertial: R = Rz(psi) Ry(theta) Rx(phi)."""
    q0, q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(2.0 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    return np.degrees(roll), np.degrees(pitch), np.degrees(yaw)


def _attitude_figure(record: RunRecord, metrics: Mapping[str, Any], name: str) -> Any:
    t = record.time_s
    fig, axes = _stacked(3, 8.0, f"{name}: quadrotor attitude and body rates")
    ax = axes[0]
    roll, pitch, yaw = roll_pitch_yaw_deg(record.quad_orientation)
    for j, (values, label) in enumerate(((roll, "roll"), (pitch, "pitch"), (yaw, "yaw"))):
        _plot(ax, t, values, color=_AXIS_COLORS[j], label=label)
    ax.set_ylabel("roll, pitch, yaw [deg]")
    ax.plot([], [], " ", label="Z-Y-X Euler angles\n(yaw, then pitch,\nthen roll)")
    _legend(ax)
    ax = axes[1]
    for j, axis in enumerate("xyz"):
        _plot(ax, t, record.body_rate_radps[:, j], color=_AXIS_COLORS[j], label=f"Omega {axis}")
    _clip_y(ax, t, [record.body_rate_radps], "rad/s", keep=[0.0])
    ax.set_ylabel("body rate [rad/s]")
    _legend(ax)
    ax = axes[2]
    inverted = intervals_below(t, -record.tilt_deg, -90.0)
    _span_shade(ax, inverted, _SLACK_COLOR, "inverted\n(tilt > 90 deg)", _t_total(record))
    _plot(ax, t, record.tilt_deg, color="tab:purple", label="tilt", zorder=3)
    ax.axhline(90.0, color="tab:red", lw=0.9, label="90 deg")
    tilt = _metric(metrics, "attitude.max_tilt_deg")
    if tilt is not None:
        ax.plot([], [], " ", label=f"max {tilt:.3g} deg")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("tilt [deg]")
    _legend(ax)
    _finish_time_axes(axes, record)
    return fig


def _torque_figure(record: RunRecord, name: str) -> Any:
    """The controller's torque command and, with rotors, the torque the rotors apply (their
    speeds lag and clip the command), each labelled, one panel each on its own scale."""
    t = record.time_s
    rotors = record.n_samples > 0 and record.rotor_torque_nm.shape[0] == record.n_samples
    if not rotors:
        fig, axes = _stacked(1, 4.0, f"{name}: quadrotor torques (body frame; no rotor model: "
                             "applied = commanded)")
        panels = ((axes[0], record.torque_nm, "commanded (= applied)"),)
    else:
        fig, axes = _stacked(2, 6.5, f"{name}: quadrotor torques (body frame), commanded and "
                             "applied by the rotors")
        panels = ((axes[0], record.torque_nm, "commanded"),
                  (axes[1], record.rotor_torque_nm, "applied (rotors)"))
    for ax, values, what in panels:
        for j, axis in enumerate("xyz"):
            _plot(ax, t, values[:, j], color=_AXIS_COLORS[j], label=f"tau {axis}, {what}")
        ax.axhline(0.0, color="0.5", lw=0.7)
        _clip_y(ax, t, [values], "N m", keep=[0.0])
        ax.set_ylabel(f"{what} torque [N m]")
        peak = float(np.max(np.linalg.norm(values, axis=1)))
        ax.plot([], [], " ", label=f"largest |tau| of\nthe samples {peak:.3g} N m")
        _legend(ax)
    _finish_time_axes(axes, record)
    return fig
