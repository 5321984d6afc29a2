"""What `slung plan` shows: the summary table, the sampled trajectory file and the figure.

Pure functions returning renderables or bytes; the CLI writes them.
"""

from __future__ import annotations

import csv
import io
import json

import numpy as np
from rich.table import Table

from slungcli.cli.textsafe import safe_markup, safe_text
from slungcli.mission import Mission
from slungcli.planning.summary import PlanSummary, quasistatic_demands, sample

# a coefficient smaller than this fraction of the largest one in the spline is rounding noise
# of the solve (c = 9.1e-18 of a quadratic through three points), printed as 0
NOISE_FRACTION = 1e-12


def _num(value: float | None, fmt: str = ".4g", unit: str = "") -> str:
    if value is None:
        return "-"
    return f"{value:{fmt}}{(' ' + unit) if unit else ''}"


def denoised(values: np.ndarray) -> np.ndarray:
    """`values` with those below NOISE_FRACTION of the largest magnitude set to 0."""
    values = np.asarray(values, dtype=float)
    scale = float(np.max(np.abs(values))) if values.size else 0.0
    return np.where(np.abs(values) < NOISE_FRACTION * scale, 0.0, values)


def plan_table(mission: Mission, summary: PlanSummary) -> Table:
    table = Table(title=f"slung plan: {safe_markup(mission.name)} ({summary.kind})",
                  show_header=True, title_justify="left")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    traj = summary.trajectory
    if traj is not None:
        table.add_row("plane points (s, z) [m]", "  ".join(
            f"({s:.3f}, {z:.3f})" for s, z in traj.plane_points))
        table.add_row("safety points (x, y, z) [m]", "  ".join(
            "(" + ", ".join(f"{c:.3f}" for c in p) + ")" for p in traj.safety_points_m))
        table.add_row("spline", traj.spline.kind + (" (vertical mission: s = vertical distance)"
                                                    if traj.vertical else ""))
        coefficients = denoised(traj.spline.coefficients)
        for i, seg in enumerate(traj.spline.segments_json(), start=1):
            a, b, c, d = (float(x) + 0.0 for x in coefficients[i - 1])  # + 0.0: no "-0"
            table.add_row(f"  segment {i}: s in [{seg['s_start']:.3f}, {seg['s_end']:.3f}]",
                          f"a={a:.6g}  b={b:.6g}  c={c:.6g}  d={d:.6g}")
        table.add_row("timing", traj.profile)
        if traj.shaper is not None:
            for label, value in shaper_rows(traj):
                table.add_row(label, value)
    else:
        label = "hover point [m]" if summary.kind == "hover" else "waypoints [m]"
        table.add_row(label, "  ".join(
            "(" + ", ".join(f"{c:g}" for c in p) + ")" for p in summary.points_m))
        for i, leg in enumerate(summary.legs_m, start=1):
            table.add_row(f"  leg {i} length", _num(leg, ".3f", "m"))
        if summary.kind == "waypoints":
            table.add_row("reference", "step to each waypoint; moves on when the load is within "
                          f"{mission.reference.arrival_tolerance_m:g} m and slower than "
                          f"{mission.reference.speed_tolerance_mps:g} m/s")
    table.add_row("path length" if traj is not None else "distance from the initial load "
                  "position" if summary.kind == "hover" else "length of the legs",
                  _num(summary.length_m, ".3f", "m"))
    table.add_row("duration", _num(summary.duration_s, ".2f", "s") if summary.duration_s
                  is not None else "set by arrival at each waypoint")
    table.add_row("peak altitude", _num(summary.peak_altitude_m, ".3f", "m"))
    table.add_row("max speed", _num(summary.max_speed_mps, ".4f", "m/s"))
    table.add_row("max acceleration", _num(summary.max_accel_mps2, ".4g", "m/s^2"))
    hover = mission.vehicle.total_mass_kg * mission.vehicle.gravity_mps2
    thrust_note = ("" if summary.max_thrust_n is None
                   else f" ({summary.max_thrust_n / hover:.3f} x hover)")
    table.add_row("max thrust m|a + g e3|", _num(summary.max_thrust_n, ".4f", "N") + thrust_note)
    table.add_row("max quasi-static swing", _num(summary.max_quasistatic_swing_deg, ".3f", "deg"))
    if summary.trajectory is None:
        table.caption = ("step reference: the controller shapes the motion, so the quasi-static "
                         "demands are those at rest; `slung sim` shows the real ones")
    return table


def shaper_rows(traj) -> list[tuple[str, str]]:
    """The shaped timing's rows: the shaper, its impulses, the swing mode and where it came
    from, and the smooth profile it shapes."""
    sh = traj.shaper
    source = {"hover check": "the closed loop's swing mode at the final point (slung check)",
              "mission": "reference.timing keys"}.get(traj.shaper_source, traj.shaper_source)
    return [
        ("  shaper", f"{sh.name.upper()}: {len(sh.amplitudes)} impulses, + {sh.span_s:.3f} s"),
        ("  impulses: A at t (s)", "  ".join(
            f"{a:.4f} at {t:.3f}" for a, t in zip(sh.amplitudes, sh.times_s, strict=True))),
        ("  swing mode", f"{sh.frequency_radps:.4g} rad/s, damping ratio "
                         f"{sh.damping_ratio:.3g} (damped period {sh.damped_period_s:.3f} s)"),
        ("  swing mode from", source),
        ("  smooth profile duration", _num(traj.base_duration_s, ".2f", "s")),
    ]


COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2",
           "az_mps2")
# a waypoints mission's file: one row per waypoint, in the order they are flown to
WAYPOINT_COLUMNS = ("waypoint", "x_m", "y_m", "z_m")


def _samples(mission: Mission, summary: PlanSummary, rate_hz: float) -> np.ndarray:
    """t, position, velocity, acceleration rows of a timed reference (a path, or a hover point
    held over the sim's duration) at `rate_hz`, the end included."""
    if summary.trajectory is not None:
        t, p, v, a = sample(summary.trajectory, rate_hz)
    elif summary.kind == "hover":
        duration = mission.sim.duration_s
        t = np.arange(int(np.floor(duration * rate_hz + 1e-9)) + 1) / rate_hz
        if t[-1] < duration - 1e-12:
            t = np.append(t, duration)
        p = np.broadcast_to(summary.points_m[0], (len(t), 3))
        v = a = np.zeros((len(t), 3))
    else:
        # the step reference moves on when the load arrives: only a simulation can time it
        raise ValueError("a waypoints mission has no timed reference to sample")
    return np.column_stack([t, p, v, a])


def trajectory_file(mission: Mission, summary: PlanSummary, rate_hz: float, suffix: str) -> bytes:
    """The sampled reference as CSV (a header, one row per sample) or JSON (columns as lists).

    A waypoints mission has no time base: its CSV is the header `waypoint,x_m,y_m,z_m` and one
    row per waypoint (1, 2, ...), its JSON the waypoints and the arrival rule. No comment lines:
    a plain CSV reader reads either form.
    """
    if summary.kind == "waypoints":
        ref = mission.reference
        if suffix == ".json":
            doc = {"mission": mission.name, "kind": "waypoints",
                   "waypoints_m": summary.points_m.tolist(),
                   "arrival_tolerance_m": ref.arrival_tolerance_m,
                   "speed_tolerance_mps": ref.speed_tolerance_mps}
            return (json.dumps(doc, allow_nan=False) + "\n").encode()
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(WAYPOINT_COLUMNS)
        for k, point in enumerate(summary.points_m, start=1):
            writer.writerow([k, *(repr(float(c)) for c in point)])
        return buffer.getvalue().encode()
    rows = _samples(mission, summary, rate_hz)
    if suffix == ".json":
        doc = {"mission": mission.name, "kind": summary.kind, "rate_hz": rate_hz,
               **{name: rows[:, i].tolist() for i, name in enumerate(COLUMNS)}}
        return (json.dumps(doc, allow_nan=False) + "\n").encode()
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([repr(float(x)) for x in row])
    return buffer.getvalue().encode()


def plan_figure_png(mission: Mission, summary: PlanSummary) -> bytes:
    """The plan figure (`plan_figure`) as PNG bytes."""
    return plan_figure_files(mission, summary, ("png",))["png"]


def plan_figure_files(mission: Mission, summary: PlanSummary, formats: tuple[str, ...]
                      ) -> dict[str, bytes]:
    """The plan figure in each of formats (png, pdf, svg): {format: bytes}."""
    from slungcli.analysis.figures.style import _style, encode

    with _style():
        fig = plan_figure(mission, summary)
        return {fmt: encode(fig, fmt) for fmt in formats}


def plan_figure(mission: Mission, summary: PlanSummary):
    """3D path with the safety points, axes to scale, the start and the final point told
    apart; and position, speed, acceleration and the quasi-static swing against time.

    A hover point is drawn held over the sim's duration. A waypoints mission has no time base
    (the reference steps to the next waypoint when the load arrives): its panels show each
    leg's target and length against the leg number instead of empty time axes. Call inside
    the figures' style (`analysis.figures.style._style`).
    """
    from slungcli.analysis.figures.style import _figure

    fig = _figure(7.0, 12.0)
    fig.suptitle(safe_text(
        f"{mission.name}: planned load reference ({summary.kind}"
        + (f", {summary.trajectory.spline.kind}, {summary.trajectory.profile}"
           if summary.trajectory is not None else "") + ")"), y=0.985, va="top")
    start = np.asarray(mission.initial_state.load_position_m, dtype=float)
    if _horizontal_span_m(mission, summary, start) < SIDE_VIEW_BELOW_M:
        # a 3D view of a vertical path or a hover is a sliver with overlapping ticks
        ax3 = _SideView(fig.add_axes((0.26, 0.1, 0.26, 0.7)))
    else:
        ax3 = fig.add_axes((0.0, 0.04, 0.5, 0.86), projection="3d", computed_zorder=False)
    drawn = [start[None, :]]
    if summary.trajectory is not None:
        p = _samples(mission, summary, 50.0)[:, 1:4]
        drawn.append(p)
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], color="C0", label="reference path", zorder=2)
        sp = summary.trajectory.safety_points_m
        drawn.append(sp)
        ax3.scatter(*sp.T, color="C4", marker="^", s=50, label="safety points",
                    depthshade=False, zorder=3)
        begin, final = summary.trajectory.start_m, summary.trajectory.final_m
        ax3.scatter(*begin, color="tab:green", edgecolors="k", s=45, marker="o", label="start",
                    depthshade=False, zorder=5)
        ax3.scatter(*final, color="tab:red", edgecolors="k", s=70, marker="X", label="final",
                    depthshade=False, zorder=6)
    else:
        chain = np.vstack([start, summary.points_m])
        drawn.append(chain)
        hover = summary.kind == "hover"
        ax3.plot(*chain.T, color="C0", ls="--", zorder=2,
                 label="initial position to hover point" if hover else "legs (step reference)")
        if len(summary.points_m) > 1:
            ax3.scatter(*summary.points_m[:-1].T, color="C4", marker="^", s=50,
                        label="waypoints", depthshade=False, zorder=3)
        ax3.scatter(*summary.points_m[-1], color="tab:red", edgecolors="k", marker="X", s=70,
                    label="hover point" if hover else "final waypoint", depthshade=False,
                    zorder=6)
        ax3.scatter(*start, color="tab:green", edgecolors="k", s=45, label="initial load position",
                    depthshade=False, zorder=5)
    if isinstance(ax3, _SideView):
        ax3.finish()
    else:
        _to_scale(ax3, np.vstack(drawn))
        ax3.set_xlabel("x [m]")
        ax3.set_ylabel("y [m]")
        ax3.set_zlabel("z [m]")
    ax3.legend(loc="upper left", fontsize=8)
    if summary.kind == "waypoints":
        _waypoint_panels(fig, mission, summary, start)
    else:
        _time_panels(fig, mission, summary)
    return fig


SIDE_VIEW_BELOW_M = 1.0  # as the run's path_3d: narrower paths are drawn from the side


def _horizontal_span_m(mission: Mission, summary: PlanSummary, start: np.ndarray) -> float:
    pts = [start[None, :], np.asarray(summary.points_m, dtype=float).reshape(-1, 3)]
    if summary.trajectory is not None:
        pts.append(_samples(mission, summary, 50.0)[:, 1:4])
    allp = np.vstack(pts)
    return float(np.max(allp[:, :2].max(axis=0) - allp[:, :2].min(axis=0)))


class _SideView:
    """A 2D side view (z against x, to scale) that takes the 3D calls of plan_figure: the
    y coordinate is dropped (the path spans under SIDE_VIEW_BELOW_M horizontally)."""

    def __init__(self, ax) -> None:
        self.ax = ax

    @staticmethod
    def _xz(args: tuple) -> tuple:
        return (args[0], args[2], *args[3:])

    def plot(self, *args, **kwargs):
        kwargs.pop("zorder", None)
        return self.ax.plot(*self._xz(args), **kwargs)

    def scatter(self, *args, **kwargs):
        kwargs.pop("depthshade", None)
        return self.ax.scatter(*self._xz(args), **kwargs)

    def legend(self, *args, **kwargs):
        # in the figure's top left corner, as the 3D view's, left of the panel (which is
        # placed right of it): beside or below, a tall or wide panel's legend would run into
        # the time panels or the axis label
        kwargs.update(loc="upper left", bbox_to_anchor=(0.005, 0.93),
                      bbox_transform=self.ax.figure.transFigure)
        return self.ax.legend(*args, **kwargs)

    def finish(self) -> None:
        ax = self.ax
        lo, hi = ax.get_xlim()
        mid = 0.5 * (lo + hi)
        ax.set_xlim(min(lo, mid - 1.0), max(hi, mid + 1.0))
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        ax.set_title(f"side view, to scale\n(under {SIDE_VIEW_BELOW_M:g} m horizontally)",
                     fontsize=9, loc="left")
        ax.grid(alpha=0.3)


def _to_scale(ax, points: np.ndarray) -> None:
    """Equal scale on x, y and z (as the run's path_3d figure): 1 m is the same length on each
    axis; an axis with no extent gets a tenth of the largest, so a vertical path is a thin
    column, not a point."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 0.1 * max(float(np.max(hi - lo)), 1e-3))
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    ax.set_box_aspect(tuple(span), zoom=0.85)
    ax.text2D(0.99, 0.02, "axes to scale", transform=ax.transAxes, ha="right", fontsize=8,
              color="0.3")


def _time_panels(fig, mission: Mission, summary: PlanSummary) -> None:
    """Position, speed, acceleration and the quasi-static swing against time, one quantity per
    panel (no twin axis); a swing that is zero throughout is said, not drawn flat."""
    rows = _samples(mission, summary, 50.0)
    t, p, v, a = rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10]
    _, swing = quasistatic_demands(a, mission.vehicle)
    flat = not float(np.max(np.abs(swing))) > 1e-9  # deg: zero but for rounding
    n = 3 if flat else 4
    height, gap = (0.24, 0.29) if flat else (0.17, 0.215)
    axes = [fig.add_axes((0.6, 0.88 - height - gap * k, 0.33, height)) for k in range(n)]
    for i, name in enumerate("xyz"):
        axes[0].plot(t, p[:, i], label=name)
    axes[0].set_ylabel("position [m]")
    axes[0].legend(ncol=3, fontsize=8)
    axes[1].plot(t, np.linalg.norm(v, axis=1), color="C0", label="|v|")
    axes[1].plot(t, np.hypot(v[:, 0], v[:, 1]), color="C1", ls="--", label="horizontal")
    axes[1].set_ylabel("speed [m/s]")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, np.linalg.norm(a, axis=1), color="C2", label="|a|")
    axes[2].set_ylabel("acceleration [m/s²]")
    if flat:
        axes[2].plot([], [], " ", label="quasi-static swing:\n0 deg throughout")
    else:
        axes[3].plot(t, swing, color="C3", label="quasi-static swing")
        axes[3].set_ylabel("swing [deg]")
        axes[3].legend(fontsize=8)
    axes[2].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xlim(t[0], max(t[-1], t[0] + 1e-9))
        if ax is not axes[-1]:
            ax.tick_params(labelbottom=False)


def _waypoint_panels(fig, mission: Mission, summary: PlanSummary, start: np.ndarray) -> None:
    """The step reference by leg: the target of each leg and the leg's length."""
    legs = np.arange(1, len(summary.points_m) + 1)
    top = fig.add_axes((0.6, 0.58, 0.33, 0.3))
    for i, name in enumerate("xyz"):
        values = np.concatenate([[start[i]], summary.points_m[:, i]])
        # over leg k (from k - 1 to k) the reference is waypoint k: a step at the leg's start
        top.step(np.concatenate([[0], legs]), values, where="pre", color=f"C{i}",
                 label=f"{name} target")
        top.plot(np.concatenate([[0], legs]), values, "o", color=f"C{i}", ms=4)
    top.set_ylabel("reference position [m]")
    top.set_xticks(np.concatenate([[0], legs]))
    top.set_xticklabels(["start", *(f"at wp {k}" for k in legs)])
    top.set_xlabel("progress (the target steps to the next waypoint on arrival)")
    low, high = top.get_ylim()
    top.set_ylim(low, high + 0.25 * (high - low))  # a band for the legend above the steps
    top.legend(fontsize=8, ncol=3, loc="upper center")
    top.set_title("target of each leg (• the load's start and each waypoint)", fontsize=9)
    bottom = fig.add_axes((0.6, 0.1, 0.33, 0.3))
    bottom.bar(legs, summary.legs_m, color="C0", width=0.6, label="leg length")
    bottom.set_xticks(legs)
    bottom.set_xticklabels([f"to wp {k}" for k in legs])
    bottom.set_ylabel("leg length [m]")
    ref = mission.reference
    bottom.set_title(f"arrival: within {ref.arrival_tolerance_m:g} m, slower than "
                     f"{ref.speed_tolerance_mps:g} m/s; timing: run `slung sim`", fontsize=9)
    bottom.legend(fontsize=8)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
