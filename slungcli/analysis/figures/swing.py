"""Swing figures: the swing angle with its peaks and settling, and the swing-decay fit."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from slungcli.analysis.figures.axes import (
    _finish_time_axes,
    _log_y,
    _metric,
    _plot,
    _shade_phases,
    _threshold_band,
)
from slungcli.analysis.figures.style import _AXIS_COLORS, _figure, _legend, _margins, _stacked
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.swing import detrended, swing_decay
from slungcli.log.record import RunRecord

# ---------------------------------------------------------------------------------------------
# The figures of one run


def _swing_figure(record: RunRecord, metrics: Mapping[str, Any], p: AnalysisParams,
                  name: str) -> Any:
    t, r, w = record.time_s, record.cable_direction, record.cable_angular_velocity_radps
    fig, axes = _stacked(4, 9.0, f"{name}: swing of the load (cable direction r, quadrotor to "
                         "load)")
    _margins(fig, left_in=1.15)  # r3 near -1 is written in full (no offset): wide tick labels
    ax = axes[0]
    _plot(ax, t, r[:, 0], color=_AXIS_COLORS[0], label="r1 (x)")
    _plot(ax, t, r[:, 1], color=_AXIS_COLORS[1], label="r2 (y)")
    ax.axhline(0.0, color="0.5", lw=0.7)
    ax.set_ylabel("r1, r2 [-]")
    _legend(ax)
    ax = axes[1]
    _plot(ax, t, r[:, 2], color=_AXIS_COLORS[2], label="r3 (z)")
    ax.set_ylabel("r3 [-]")
    _legend(ax)
    ax = axes[2]
    for j, axis in enumerate("xyz"):
        _plot(ax, t, w[:, j], color=_AXIS_COLORS[j], label=f"w{axis}")
    ax.set_ylabel("w [rad/s]")
    _legend(ax)
    ax = axes[3]
    thr = p.swing_threshold_deg
    _threshold_band(ax, record, thr, f"settled band\n< {thr:g} deg")
    _plot(ax, t, record.swing_angle_deg, color="tab:purple", label="swing angle", zorder=3)
    settle = _metric(metrics, "swing.settling_time_s")
    if settle is not None and settle > t[0]:
        ax.axvline(settle, color="tab:green", ls="--", lw=1.2, label=f"settles at {settle:.3g} s")
    peak, peak_t = _metric(metrics, "swing.peak_deg"), _metric(metrics, "swing.peak_time_s")
    if peak is not None and peak_t is not None:
        ax.plot([peak_t], [peak], "v", color="tab:red", ms=6,
                label=f"peak {peak:.3g} deg\nat {peak_t:.3g} s")
    ax.set_ylabel("swing angle [deg]")
    _legend(ax)
    _shade_slack(axes, record)
    _finish_time_axes(axes, record)
    return fig


def _shade_slack(axes: Any, record: RunRecord) -> None:
    """The slack intervals on every panel (a slack cable's direction is not a pendulum's),
    named once, in the top legend: the hybrid cable's own, else where the tension is <= 0."""
    from slungcli.analysis.figures.axes import _span_shade, _t_total
    from slungcli.analysis.figures.flight import _slack_shade
    from slungcli.analysis.figures.style import _SLACK_COLOR
    from slungcli.analysis.signals import intervals_below

    for k, ax in enumerate(axes):
        label = "cable slack" if k == 0 else None
        if not _slack_shade(ax, record, label):
            _span_shade(ax, intervals_below(record.time_s, record.tension_n, 0.0), _SLACK_COLOR,
                        label, _t_total(record))
    _legend(axes[0])


def _decay_figure(record: RunRecord, metrics: Mapping[str, Any], p: AnalysisParams,
                  name: str) -> Any:
    """How fast does the swing die out. Top, the whole run: the swing angle with the window
    of the fit shaded. Below, zoomed to that window: the swing component about its local mean
    with the decaying peaks and the fitted envelope, and the peak amplitudes on a log scale
    (where an exponential decay is a straight line). One quantity per axis, the fit's time
    origin stated."""
    t = record.time_s
    fig = _figure(9.0)
    axes = fig.subplots(3, 1, squeeze=False)[:, 0]
    fig.suptitle(f"{name}: swing decay (envelope fit of the peaks)", y=1.0 - 0.12 / 9.0,
                 va="top")
    _margins(fig, hspace=0.45)
    decay = swing_decay(record, p.swing_noise_floor, p.gravity_mps2)
    fitted = decay.peak_count > 0
    if decay.not_free:  # the metrics say n/a: so does the figure, with the reason
        import textwrap

        fig.suptitle(f"{name}: swing decay n/a ({decay.not_free.split(':')[0]}); the envelope "
                     "fit is drawn for reference only", y=1.0 - 0.12 / 9.0, va="top")
        fig.text(0.5, 1.0 - 0.36 / 9.0, "\n".join(textwrap.wrap(
            f"damping ratio n/a: {decay.not_free}", 150)), ha="center", va="top", fontsize=8.5,
            color="tab:red")
        _margins(fig, hspace=0.45, top_in=1.05)  # room for the reason above the phase names
    ax = axes[0]
    _plot(ax, t, record.swing_angle_deg, color="tab:purple", label="swing angle")
    if fitted:
        half = 0.5 * (2.0 * math.pi / decay.frequency_radps if decay.frequency_radps
                      else decay.window_s)
        w0, w1 = float(decay.peak_times_s[0]) - half, float(decay.peak_times_s[-1]) + half
        ax.axvspan(w0, w1, color="tab:red", alpha=0.15, lw=0, zorder=1,
                   label=f"fitted peaks\n{decay.peak_times_s[0]:.4g} .. "
                   f"{decay.peak_times_s[-1]:.4g} s\n(+- half a period)")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("swing angle [deg]")
    ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    ax.set_xlabel("time [s]")
    _legend(ax)
    _shade_phases([ax], record)
    summary = []
    for key, label, unit in (("swing.damping_ratio", "damping ratio", ""),
                             ("swing.log_decrement", "log decrement", ""),
                             ("swing.decay_rate_1ps", "decay rate", " 1/s"),
                             ("swing.frequency_radps", "frequency", " rad/s"),
                             ("swing.pendulum_frequency_radps", "pendulum", " rad/s")):
        value = _metric(metrics, key)
        summary.append(f"{label} {value:.3g}{unit}" if value is not None else f"{label} n/a")
    if not fitted:
        for ax in axes[1:]:
            ax.text(0.5, 0.5, "no decaying swing peaks above the noise floor "
                    f"({p.swing_noise_floor:g})", transform=ax.transAxes, ha="center",
                    va="center", color="0.3")
            ax.set_xticks([])
            ax.set_yticks([])
        axes[1].plot([], [], " ", label="\n".join(summary))
        _legend(axes[1])
        return fig
    j = 0 if decay.component == "r1" else 1
    comp = decay.component
    td, xd = detrended(t, record.cable_direction[:, j], decay.window_s)
    zoom = (td >= w0) & (td <= w1)
    t0 = float(decay.peak_times_s[0])  # the fit's time origin: the first fitted peak
    ax = axes[1]
    ax.plot(td[zoom], xd[zoom], color=_AXIS_COLORS[j],
            label=f"{comp} less its\n{decay.window_s:.3g} s moving mean")
    ax.plot(decay.peak_times_s, decay.peak_values, "o", ms=4, color="k",
            label="decaying peaks", zorder=4)
    have_fit = decay.envelope_log_intercept is not None and decay.decay_rate_1ps is not None
    if have_fit:
        te = np.linspace(w0, w1, 200)
        env = np.exp(decay.envelope_log_intercept - decay.decay_rate_1ps * te)
        fit_color = "0.55" if decay.not_free else "tab:red"
        ax.plot(te, env, "--", color=fit_color, lw=1.2,
                label="fitted envelope\n(not a free decay:\nn/a)" if decay.not_free
                else "fitted envelope")
        ax.plot(te, -env, "--", color=fit_color, lw=1.2)
    ax.axhline(0.0, color="0.5", lw=0.7)
    ax.set_xlim(w0, w1)
    ax.set_ylabel(f"{comp} about local mean [-]")
    ax.set_xlabel("time [s]")
    ax.plot([], [], " ", label="\n".join(summary))
    _legend(ax)
    ax = axes[2]
    ax.plot(decay.peak_times_s, decay.amplitudes, "o", ms=4, color="k",
            label=f"{comp} peak amplitudes")
    if have_fit:
        te = np.linspace(w0, w1, 50)
        a0 = math.exp(decay.envelope_log_intercept - decay.decay_rate_1ps * t0)
        ax.plot(te, a0 * np.exp(-decay.decay_rate_1ps * (te - t0)), "--",
                color="0.55" if decay.not_free else "tab:red", lw=1.2,
                label=("n/a, for reference:\n" if decay.not_free else "")
                + f"fit A0 exp(-sigma (t - t0))\nA0 = {a0:.3g}\nsigma = "
                f"{decay.decay_rate_1ps:.3g} 1/s\nt0 = {t0:.4g} s (first peak)")
    _log_y(ax)
    ax.set_xlim(w0, w1)
    ax.set_ylabel(f"{comp} amplitude [-] (log)")
    ax.set_xlabel("time [s]")
    _legend(ax)
    return fig
