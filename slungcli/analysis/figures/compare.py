"""Comparison overlays of several runs: swing, tracking error, tension."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slungcli.analysis.figures.axes import (
    LOG_FLOOR,
    _clip_y,
    _floor_line,
    _floored,
    _log_y,
    _params,
    _plot,
    error_floor,
    mission_name,
)
from slungcli.analysis.figures.style import _legend, _stacked, _style, encoded, write_figure_set
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.tracking import position_error_norm_m
from slungcli.log.record import RunRecord

# ---------------------------------------------------------------------------------------------
# Comparison overlays

COMPARISON_FIGURES = ("compare_swing", "compare_error", "compare_tension")


def write_comparison_plots(records: Sequence[RunRecord], labels: Sequence[str],
                           out_dir: str | Path, *, params: Sequence[AnalysisParams] | None = None
                           ) -> list[Path]:
    """Write the comparison figures (`render_comparison_plots`) into out_dir, all or none."""
    figures = render_comparison_plots(records, labels, params=params)
    return write_figure_set(figures, out_dir) if figures else []


def render_comparison_plots(records: Sequence[RunRecord], labels: Sequence[str], *,
                            params: Sequence[AnalysisParams] | None = None,
                            formats: Sequence[str] = ("png",)) -> dict[str, bytes]:
    """Overlay figures of several runs, one line per run with a legend naming it:
    compare_swing.png (swing angle, and |(r1, r2)| on a log scale to compare decay rates),
    compare_error.png (|load position error|, log), compare_tension.png (tension, with each
    run's m_l g dashed). Phases are not shaded: they differ between runs. Returns the paths, in
    the order of COMPARISON_FIGURES."""
    if len(records) != len(labels):
        raise ValueError("one label per run")
    if not records:
        return {}
    if any(r.n_samples == 0 for r in records):
        raise ValueError("a run has no samples to plot")
    ps = list(params) if params is not None else [_params(r, None) for r in records]
    colors = [f"C{k % 10}" for k in range(len(records))]
    names = list(dict.fromkeys(mission_name(r) for r in records))
    title_names = " vs ".join(names) if len(names) <= 3 else f"{len(records)} runs"
    t_max = max(float(r.time_s[-1]) for r in records)
    paths: dict[str, bytes] = {}
    base = records[0]

    def differences(ax: Any, signal: Any, unit: str) -> None:
        """Each run's signal less the first run's, on the first run's time grid where both
        have samples (linear interpolation): the gap an overlay cannot show."""
        t0, y0 = base.time_s, signal(base)
        for rec, label, color in zip(records[1:], labels[1:], colors[1:], strict=True):
            inside = (t0 >= rec.time_s[0]) & (t0 <= rec.time_s[-1])
            if not inside.any():
                continue
            d = np.interp(t0[inside], rec.time_s, signal(rec)) - y0[inside]
            _plot(ax, t0[inside], d, color=color, label=f"{label} - {labels[0]}")
            k = int(np.argmax(np.abs(d)))
            ax.plot([], [], " ", label=f"largest |difference|\n{abs(d[k]):.3g} {unit} at "
                    f"{t0[inside][k]:.4g} s")
        ax.axhline(0.0, color="0.5", lw=0.7)
        _legend(ax)

    with _style():
        fig, axes = _stacked(3, 9.0, f"{title_names}: swing compared")
        for rec, label, color in zip(records, labels, colors, strict=True):
            _plot(axes[0], rec.time_s, rec.swing_angle_deg, color=color, label=label)
            planar, _ = _floored(np.hypot(rec.cable_direction[:, 0], rec.cable_direction[:, 1]))
            _plot(axes[1], rec.time_s, planar, color=color, label=label)
        thr = ps[0].swing_threshold_deg
        axes[0].axhline(thr, color="tab:green", ls="--", lw=1.2, label=f"threshold {thr:g} deg")
        axes[0].set_ylim(bottom=0.0)
        axes[0].set_ylabel("swing angle [deg]")
        _log_y(axes[1])
        if any(np.any(np.hypot(r.cable_direction[:, 0], r.cable_direction[:, 1]) < LOG_FLOOR)
               for r in records):
            _floor_line(axes[1], "")
        _legend(axes[1])
        axes[1].set_ylabel("|(r1, r2)| [-] (log scale)")
        differences(axes[2], lambda r: r.swing_angle_deg, "deg")
        axes[2].set_ylabel("swing angle\ndifference [deg]")
        _finish_overlay(axes, t_max)
        paths.update(encoded("compare_swing", fig, formats))

        fig, axes = _stacked(2, 7.0, f"{title_names}: load position error compared")
        any_floored = False
        tol = ps[0].tracking_tolerance_m
        errors = [position_error_norm_m(rec) for rec in records]
        # one floor for all runs, fitted to their data (as the summary's tracking panel)
        floor = min(error_floor(e, tol) for e in errors)
        for rec, error, label, color in zip(records, errors, labels, colors, strict=True):
            norm, floored = _floored(error, floor)
            any_floored |= floored
            _plot(axes[0], rec.time_s, norm, color=color, label=label)
        axes[0].axhline(tol, color="tab:green", ls="--", lw=1.2, label=f"tolerance {tol:g} m")
        _log_y(axes[0])
        if any_floored:
            _floor_line(axes[0], "m", floor)
        axes[0].set_ylabel("|load position error| [m] (log scale)")
        # how far apart the loads are at the same time (linear scale: a 1 mm gap shows)
        ax = axes[1]
        for rec, label, color in zip(records[1:], labels[1:], colors[1:], strict=True):
            t0 = base.time_s
            inside = (t0 >= rec.time_s[0]) & (t0 <= rec.time_s[-1])
            if not inside.any():
                continue
            other = np.column_stack([np.interp(t0[inside], rec.time_s, rec.load_position_m[:, j])
                                     for j in range(3)])
            gap = np.linalg.norm(other - base.load_position_m[inside], axis=1)
            _plot(ax, t0[inside], gap, color=color, label=f"|p {label} - p {labels[0]}|")
            k = int(np.argmax(gap))
            ax.plot([], [], " ", label=f"largest {gap[k]:.3g} m\nat {t0[inside][k]:.4g} s")
        ax.set_ylim(bottom=0.0)
        _legend(ax)
        axes[1].set_ylabel("distance between\nthe loads [m]")
        _finish_overlay(axes, t_max)
        paths.update(encoded("compare_error", fig, formats))

        fig, axes = _stacked(2, 7.0, f"{title_names}: cable tension compared")
        for rec, p, label, color in zip(records, ps, labels, colors, strict=True):
            _plot(axes[0], rec.time_s, rec.tension_n, color=color, label=label)
            if p.load_mass_kg is not None:
                axes[0].axhline(p.load_mass_kg * p.gravity_mps2, color=color, ls="--", lw=0.9)
        axes[0].axhline(0.0, color="tab:red", lw=0.9, label="zero\n(slack below)")
        axes[0].plot([], [], "k--", lw=0.9, label="m_l g of each run")
        _clip_y(axes[0], base.time_s, [base.tension_n], "N", keep=[0.0])
        axes[0].set_ylabel("cable tension [N]")
        differences(axes[1], lambda r: r.tension_n, "N")
        axes[1].set_ylabel("tension\ndifference [N]")
        _finish_overlay(axes, t_max)
        paths.update(encoded("compare_tension", fig, formats))
    return paths


def _finish_overlay(axes: Sequence[Any], t_max: float) -> None:
    for ax in axes:
        ax.set_xlim(0.0, t_max if t_max > 0 else 1.0)
    _legend(axes[0])
    axes[-1].set_xlabel("time [s]")
