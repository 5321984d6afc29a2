"""The figures of one run (`FIGURES`): rendered to PNG bytes or written into a folder."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from slungcli.analysis.figures.axes import _params, mission_name
from slungcli.analysis.figures.flight import _motors_figure, _wind_figure
from slungcli.analysis.figures.loads import _attitude_figure, _thrust_tension_figure, _torque_figure
from slungcli.analysis.figures.path import _path_figure
from slungcli.analysis.figures.style import _style, encoded, write_figure_set
from slungcli.analysis.figures.summary import _summary_figure
from slungcli.analysis.figures.swing import _decay_figure, _swing_figure
from slungcli.analysis.figures.tracking import _error_figure
from slungcli.analysis.params import AnalysisParams
from slungcli.log.record import RunRecord

FIGURES = ("summary", "swing", "swing_decay", "position_error", "thrust_tension", "attitude",
           "torques", "path_3d")
# drawn only for runs that carry their data (issue 10): with rotors, with wind
OPTIONAL_FIGURES = ("motors", "wind")


def figures_of(record: RunRecord) -> tuple[str, ...]:
    """The figures of this run: FIGURES, then those of OPTIONAL_FIGURES it has data for."""
    extra = []
    if record.n_samples and record.motor_speed_radps.shape[0] == record.n_samples:
        extra.append("motors")
    if record.n_samples and record.wind_at_quad_mps.shape[0] == record.n_samples:
        extra.append("wind")
    return (*FIGURES, *extra)


def render_plots(record: RunRecord, metrics: Mapping[str, Any], *,
                 params: AnalysisParams | None = None, verdict: str | None = None,
                 prefix: str = "", formats: Sequence[str] = ("png",)) -> dict[str, bytes]:
    """The figures of one run as bytes, {file name: bytes} in the order of figures_of, each in
    every one of `formats` (png, pdf, svg; see `write_plots`); nothing is written."""
    if record.n_samples == 0:
        raise ValueError("the run has no samples to plot")
    p = _params(record, params)
    name = mission_name(record)
    with _style():
        makers = {
            "summary": lambda: _summary_figure(record, metrics, p, name, verdict),
            "swing": lambda: _swing_figure(record, metrics, p, name),
            "swing_decay": lambda: _decay_figure(record, metrics, p, name),
            "position_error": lambda: _error_figure(record, metrics, p, name),
            "thrust_tension": lambda: _thrust_tension_figure(record, metrics, p, name),
            "attitude": lambda: _attitude_figure(record, metrics, name),
            "torques": lambda: _torque_figure(record, name),
            "path_3d": lambda: _path_figure(record, name),
            "motors": lambda: _motors_figure(record, metrics, name),
            "wind": lambda: _wind_figure(record, metrics, name),
        }
        out: dict[str, bytes] = {}
        for key in figures_of(record):
            out.update(encoded(f"{prefix}{key}", makers[key](), formats))
        return out


def write_plots(record: RunRecord, metrics: Mapping[str, Any], out_dir: str | Path, *,
                params: AnalysisParams | None = None, verdict: str | None = None,
                prefix: str = "", formats: Sequence[str] = ("png",)) -> list[Path]:
    """Write the figures of one run as PNG files in out_dir (created if needed), all or none
    (`write_figure_set`), and return their paths, in the order of FIGURES: summary (the four
    most telling panels, `verdict` in the title, e.g. report.verdict_line(...), the snaps
    marked), swing (r1, r2, r3, w, swing angle, the slack intervals shaded), swing_decay (the
    envelope fit behind the damping ratio, or why it is n/a), position_error, thrust_tension,
    attitude (roll, pitch, yaw, body rates, tilt), torques (commanded, and applied with
    rotors), path_3d (against time when the path spans under 1 m horizontally); then motors
    (rotor speeds and commands with their limits, and the differential speeds, runs with
    rotors) and wind (at the quadrotor and the load, one panel if they are the same; runs with
    wind). `metrics` is compute_metrics'
    output (for settling times, peaks, m_l g); `params` gives the thresholds drawn (default:
    from the stored mission). File names are `<prefix><figure>.png`."""
    figures = render_plots(record, metrics, params=params, verdict=verdict, prefix=prefix)
    return write_figure_set(figures, out_dir)
