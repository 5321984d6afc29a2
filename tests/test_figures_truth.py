"""Issue 17 C, figures that tell the truth: each test inspects the matplotlib objects a figure
is drawn with (axes, scales, legends, labels, offset texts), on short synthetic runs."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from synthetic_runs import (
    damped_swing_record,
    grid,
    make_record,
    mission_json,
    path_run,
    planar_swing,
    real_flight_record,
)

from slungcli.analysis.figures.style import _style, parse_formats
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.run_metrics import analyze_record
from slungcli.analysis.swing import swing_decay

OMEGA_N = math.sqrt(9.81 / 0.65)  # the synthetic runs' cable: the pendulum frequency


def _drawn(maker, *args):
    with _style():
        fig = maker(*args)
        fig.canvas.draw()
    return fig


def _metrics(record):
    return analyze_record(record, AnalysisParams()).values


# --------------------------------------------------------------------------- path_3d
def test_path_of_a_hover_is_drawn_against_time_not_as_a_3d_sliver():
    from slungcli.analysis.figures.path import _path_figure

    t = grid(5.0)
    load = np.zeros((t.shape[0], 3))
    load[:, 2] = 10.0 - 2.0 * t / t[-1]  # 2 m straight down, no horizontal motion
    fig = _drawn(_path_figure, make_record(t, load_position_m=load), "hover")
    assert not any(ax.name == "3d" for ax in fig.axes)
    assert [ax.get_ylabel() for ax in fig.axes] == ["x [m]", "y [m]", "z [m]"]
    fig = _drawn(_path_figure, path_run(20.0, 20.0, 15.0), "path")
    assert [ax.name for ax in fig.axes] == ["3d"]  # a path spanning metres stays 3D


# --------------------------------------------------------------------------- offsets
def test_no_axis_shows_an_offset_label():
    """A small swing: r3 = -sqrt(1 - r1^2) spans -1 .. -1 + 8e-6, where matplotlib's default
    writes an offset ('1e-5-9.9999e-1') above the axis; the style turns offsets off."""
    from slungcli.analysis.figures.swing import _swing_figure

    record = damped_swing_record(0.05, OMEGA_N, amplitude=0.004, duration_s=5.0)
    fig = _drawn(_swing_figure, record, _metrics(record), AnalysisParams(), "offsets")
    for ax in fig.axes:
        assert ax.yaxis.get_offset_text().get_text() == "", ax.get_ylabel()
        assert ax.xaxis.get_offset_text().get_text() == ""


# --------------------------------------------------------------------------- swing decay
def _random_swing(amplitude: float, seed: int = 0, duration_s: float = 40.0) -> np.ndarray:
    """A lightly damped pendulum (zeta 0.01) driven by white-noise forcing, scaled to
    `amplitude` rms: a swing that never decays freely."""
    t = grid(duration_s)
    dt = t[1] - t[0]
    rng = np.random.default_rng(seed)
    x, v, out = 0.0, 0.0, np.zeros(t.shape[0])
    for k in range(t.shape[0]):
        a = -2.0 * 0.01 * OMEGA_N * v - OMEGA_N**2 * x + 20.0 * rng.standard_normal()
        v += a * dt
        x += v * dt
        out[k] = x
    return amplitude * out / np.sqrt(np.mean(out**2))


def test_a_clean_decaying_swing_has_a_damping_ratio():
    record = damped_swing_record(0.05, OMEGA_N, amplitude=0.2, duration_s=20.0)
    decay = swing_decay(record)
    assert decay.not_free == ""
    values = _metrics(record)
    assert values["swing.damping_ratio"] == pytest.approx(0.05, rel=0.02)


def test_a_turbulence_driven_swing_has_no_damping_ratio():
    """The same clean decay, with a wind that varies over the fitted peaks: driven, n/a."""
    record = damped_swing_record(0.05, OMEGA_N, amplitude=0.2, duration_s=20.0)
    n = record.n_samples
    wind = np.tile([5.0, 0.0, 0.0], (n, 1)) + np.random.default_rng(2).normal(0.0, 1.0, (n, 3))
    driven = dataclasses.replace(record, wind_at_load_mps=wind, wind_at_quad_mps=wind)
    decay = swing_decay(driven)
    assert decay.not_free.startswith("driven"), decay.not_free
    result = analyze_record(driven, AnalysisParams())
    for name in ("swing.damping_ratio", "swing.log_decrement", "swing.decay_rate_1ps"):
        assert result.values[name] is None
        assert "turbulence" in result.reasons[name]
    steady = dataclasses.replace(record, wind_at_load_mps=np.tile([5.0, 0.0, 0.0], (n, 1)),
                                 wind_at_quad_mps=np.tile([5.0, 0.0, 0.0], (n, 1)))
    assert swing_decay(steady).not_free == ""  # a steady wind does not drive the swing


def test_a_noisy_swing_below_the_sensor_noise_has_no_damping_ratio():
    """A random (noise-driven) swing of 0.004 rms with a cable sensor noise of 0.01 rad: what
    the fit finds is not a decay (slack-snap: 0.0037 was reported)."""
    t = grid(40.0)
    x = _random_swing(0.004)
    mission = json.loads(mission_json())
    mission["sensors"] = {"cable_direction_noise_rad": 0.01}
    record = make_record(t, cable_direction=planar_swing(t, x), mission_json=json.dumps(mission))
    decay = swing_decay(record)
    assert decay.damping_ratio is not None  # the fit alone finds a "decay" ...
    assert decay.not_free.startswith("below the noise"), decay.not_free  # ... which is not one
    result = analyze_record(record, AnalysisParams())
    assert result.values["swing.damping_ratio"] is None
    assert "noise" in result.reasons["swing.damping_ratio"]
    # without the sensor noise, the random swing is still told from a free decay: it comes back
    quiet = make_record(t, cable_direction=planar_swing(t, _random_swing(0.05)))
    assert swing_decay(quiet).damping_ratio is not None
    assert "comes back" in swing_decay(quiet).not_free


def test_the_decay_figure_says_na_and_why():
    from slungcli.analysis.figures.swing import _decay_figure

    record = damped_swing_record(0.05, OMEGA_N, amplitude=0.2, duration_s=20.0)
    n = record.n_samples
    wind = np.random.default_rng(2).normal(0.0, 1.0, (n, 3))
    driven = dataclasses.replace(record, wind_at_load_mps=wind, wind_at_quad_mps=wind)
    fig = _drawn(_decay_figure, driven, _metrics(driven), AnalysisParams(), "driven")
    texts = [fig._suptitle.get_text(), *(t.get_text() for t in fig.texts)]
    assert any("n/a" in t for t in texts) and any("turbulence" in t for t in texts)
    legend = " ".join(t.get_text() for ax in fig.axes if ax.get_legend()
                      for t in ax.get_legend().get_texts())
    assert "damping ratio n/a" in legend


# --------------------------------------------------------------------------- summary
def _data_points_px(ax) -> np.ndarray:
    """Display coordinates of the drawn vertices of the data lines (not axhline/axvline)."""
    pts = []
    for line in ax.lines:
        if line.get_transform() != ax.transData or len(line.get_xdata()) < 2:
            continue
        xy = np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float)
        pts.append(ax.transData.transform(xy[np.all(np.isfinite(xy), axis=1)]))
    return np.vstack(pts) if pts else np.zeros((0, 2))


def test_summary_tracking_axis_fits_the_data_and_legends_leave_it_free():
    from slungcli.analysis.figures.summary import _summary_figure

    t = grid(10.0)
    error = np.zeros((t.shape[0], 3))
    error[:, 0] = 0.5 * np.exp(-t) + 2e-3  # from 0.5 m to 2 mm; exactly 0 at the first sample
    error[0] = 0.0
    r = planar_swing(t, 0.05 * np.exp(-0.3 * t) * np.cos(OMEGA_N * t))
    record = make_record(t, load_position_error_m=error, cable_direction=r)
    fig = _drawn(_summary_figure, record, _metrics(record), AnalysisParams(), "fit", "PASS")
    tracking = next(ax for ax in fig.axes if ax.get_title(loc="left").startswith("tracking"))
    low, high = tracking.get_ylim()
    assert low >= 1e-4, low  # not five decades of a 1e-6 floor the data never reach
    assert high <= 10.0
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None or ax.get_title(loc="left").startswith("path"):
            continue
        box = legend.get_window_extent(renderer)
        pts = _data_points_px(ax)
        inside = ((pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1) & (pts[:, 1] >= box.y0)
                  & (pts[:, 1] <= box.y1))
        assert not inside.any(), ax.get_title(loc="left")
        title = ax.title if ax.title.get_text() else ax._left_title
        assert not box.overlaps(title.get_window_extent(renderer)), ax.get_title(loc="left")


def test_summary_marks_the_snap_and_swing_figure_shades_the_slack():
    from slungcli.analysis.figures.summary import _summary_figure
    from slungcli.analysis.figures.swing import _swing_figure

    record = real_flight_record()
    metrics = _metrics(record)
    fig = _drawn(_summary_figure, record, metrics, AnalysisParams(), "snap", "PASS")
    tension = next(ax for ax in fig.axes if ax.get_title(loc="left").startswith("cable"))
    labels = [t.get_text() for t in tension.get_legend().get_texts()]
    assert any(label.startswith("snaps (3)") and "0.45 N s" in label for label in labels)
    fig = _drawn(_swing_figure, record, metrics, AnalysisParams(), "slack")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "cable slack" in labels
    for ax in fig.axes:  # every panel shaded over the slack interval 2.0 .. 2.5 s
        spans = [p for p in ax.patches if abs(p.get_x() - 2.0) < 0.02]
        assert spans, ax.get_ylabel()


# --------------------------------------------------------------------------- real flight
def test_motors_draw_the_differential_speeds():
    from slungcli.analysis.figures.flight import _motors_figure

    record = real_flight_record()
    fig = _drawn(_motors_figure, record, _metrics(record), "motors")
    assert len(fig.axes) == 3
    diff = fig.axes[2]
    assert diff.get_ylabel() == "differential speed [rad/s]"
    # sample 400: speeds (1350, 800, 800, 1200), mean 1037.5: rotor 1 is 312.5 above it
    assert max(float(np.max(line.get_ydata())) for line in diff.lines[:1]) == 312.5


def test_wind_is_one_panel_when_both_bodies_get_one_air_velocity():
    from slungcli.analysis.figures.flight import _wind_figure

    record = real_flight_record()
    fig = _drawn(_wind_figure, record, _metrics(record), "two")
    assert len(fig.axes) == 2  # the synthetic run's load and quadrotor winds differ
    same = dataclasses.replace(record, wind_at_load_mps=record.wind_at_quad_mps.copy())
    fig = _drawn(_wind_figure, same, _metrics(same), "one")
    assert len(fig.axes) == 1
    assert "same air velocity" in fig._suptitle.get_text()


def test_torques_are_commanded_and_applied_each_labelled():
    from slungcli.analysis.figures.loads import _torque_figure

    record = real_flight_record()
    applied = np.zeros((record.n_samples, 3))
    applied[:, 0] = 0.1
    record = dataclasses.replace(record, rotor_torque_nm=applied,
                                 torque_nm=np.tile([0.5, 0.0, 0.0], (record.n_samples, 1)))
    fig = _drawn(_torque_figure, record, "torques")
    assert [ax.get_ylabel() for ax in fig.axes] == ["commanded torque [N m]",
                                                    "applied (rotors) torque [N m]"]
    top = [line.get_label() for line in fig.axes[0].lines]
    bottom = [line for line in fig.axes[1].lines if line.get_label() == "tau x, applied (rotors)"]
    assert "tau x, commanded" in top
    assert np.allclose(bottom[0].get_ydata(), 0.1)  # the applied curve is the rotors' torque
    fig = _drawn(_torque_figure, make_record(grid(2.0)), "no rotors")
    assert len(fig.axes) == 1 and "applied = commanded" in fig._suptitle.get_text()


# --------------------------------------------------------------------------- sweep figures
class _Spec:
    keys = ("vehicle.load_mass_kg",)
    method = "random"
    vary = ()


def _rows(values, passed=True):
    return [{"run": k, "passed": passed, "vehicle.load_mass_kg": 0.1 + 0.01 * k,
             "metrics": {"tracking.final_m": v}} for k, v in enumerate(values)]


def test_sweep_histogram_log_for_decades_and_says_all_equal():
    from slungcli.sweep.figures import histogram_figure

    with _style():
        fig = histogram_figure(_rows([1e-11, 3e-11, 1e-10, 2e-9, 1.5e-8]), "tracking.final_m",
                               None, 0.01)
        assert fig.axes[0].get_xscale() == "log"
        fig = histogram_figure(_rows([0.25] * 6), "tracking.final_m", None, 0.01)
        assert any("all 6 values equal" in t.get_text() for t in fig.axes[0].texts)


def test_sweep_figures_count_na_runs_and_colour_by_the_metric():
    from slungcli.sweep.figures import histogram_figure, scatter_figure

    rows = _rows([0.001, 0.002, None, 0.02, None], passed=False)  # every run failed overall
    with _style():
        fig = histogram_figure(rows, "tracking.final_m", None, 0.01)
        assert "3 of 5 runs, 2 n/a" in fig._suptitle.get_text()
        fig = scatter_figure(_Spec(), rows, "tracking.final_m", None, 0.01)
        assert "3 of 5 runs, 2 n/a" in fig._suptitle.get_text()
        labels = [c.get_label() for c in fig.axes[0].collections]
        # two runs meet this metric's limit though the runs failed on another criterion
        assert any(label.startswith("within its\nlimits (2)") for label in labels)
        assert any(label.startswith("outside its\nlimits (1)") for label in labels)


def test_sweep_scatter_and_heatmap_log_scales_for_decades():
    from slungcli.sweep.figures import heatmap_figure, scatter_figure

    class Grid:
        method = "grid"
        keys = ("a", "b")

        class _V:
            def __init__(self, key, points):
                self.key, self.points = key, points

        vary = (_V("a", [0.001, 0.1, 10.0]), _V("b", [1.0, 2.0]))

    rows = [{"run": k, "passed": True, "a": Grid.vary[0].points[k // 2],
             "b": Grid.vary[1].points[k % 2], "metrics": {"m": 10.0 ** (-k)}} for k in range(6)]
    with _style():
        fig = scatter_figure(Grid(), rows, "m", None, None)
        assert fig.axes[0].get_xscale() == "log" and fig.axes[0].get_yscale() == "log"
        assert fig.axes[1].get_xscale() == "linear"  # b spans a factor 2 only
        fig = heatmap_figure(Grid(), rows, "m", None, None)
        from matplotlib.colors import LogNorm

        assert isinstance(fig.axes[0].collections[0].norm, LogNorm)


def test_sweep_title_does_not_clip():
    from slungcli.sweep.figures import scatter_figure

    name = "tracking.waypoint_12_overshoot_m_with_a_long_name_for_the_test"
    rows = [{"run": k, "passed": True, "vehicle.load_mass_kg": 0.1 * k,
             "metrics": {name: 0.1 * k}} for k in range(3)]
    with _style():
        fig = scatter_figure(_Spec(), rows, name, None, None)
        fig.canvas.draw()
        box = fig._suptitle.get_window_extent(fig.canvas.get_renderer())
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width


# --------------------------------------------------------------------------- formats
def test_formats_parse_and_render():
    from slungcli.analysis.figures.run import render_plots

    assert parse_formats(None) == ("png",)
    assert parse_formats(["png,pdf", "svg", "pdf"]) == ("png", "pdf", "svg")
    with pytest.raises(ValueError, match="jpg"):
        parse_formats(["jpg"])
    from slungcli.analysis.figures.loads import _torque_figure
    from slungcli.analysis.figures.style import encode

    record = make_record(grid(1.0, 50.0))
    out = render_plots(record, _metrics(record), formats=("svg",))
    assert "summary.svg" in out and "summary.png" not in out
    assert b"<svg" in out["summary.svg"][:500]
    with _style():  # no creation date: the same figure gives the same bytes
        first = {fmt: encode(_torque_figure(record, "t"), fmt) for fmt in ("pdf", "svg")}
        again = {fmt: encode(_torque_figure(record, "t"), fmt) for fmt in ("pdf", "svg")}
    assert first["pdf"][:5] == b"%PDF-"
    assert first == again
