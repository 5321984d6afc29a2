"""What `slung plan` shows: the summary table, the sampled trajectory file and the figure.

Pure functions returning renderables or bytes; the CLI writes them.
"""

from __future__ import annotations

import csv
import io
import json

import numpy as np
from rich.table import Table

from slungcli.mission import Mission
from slungcli.planner import PlanSummary, quasistatic_demands, sample


def _num(value: float | None, fmt: str = ".4g", unit: str = "") -> str:
    if value is None:
        return "-"
    return f"{value:{fmt}}{(' ' + unit) if unit else ''}"


def plan_table(mission: Mission, summary: PlanSummary) -> Table:
    table = Table(title=f"slung plan: {mission.name} ({summary.kind})", show_header=True,
                  title_justify="left")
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
        for i, seg in enumerate(traj.spline.segments_json(), start=1):
            table.add_row(f"  segment {i}: s in [{seg['s_start']:.3f}, {seg['s_end']:.3f}]",
                          f"a={seg['a']:.6g}  b={seg['b']:.6g}  c={seg['c']:.6g}  "
                          f"d={seg['d']:.6g}")
        table.add_row("timing", traj.profile)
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


COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2",
           "az_mps2")


def _samples(mission: Mission, summary: PlanSummary, rate_hz: float) -> np.ndarray:
    if summary.trajectory is not None:
        t, p, v, a = sample(summary.trajectory, rate_hz)
    else:
        # hover: the point held over the sim's duration; waypoints: the first waypoint at t = 0
        # and each next one "when arrived", which only a simulation can tell
        duration = mission.sim.duration_s if summary.kind == "hover" else 0.0
        n = int(np.floor(duration * rate_hz + 1e-9)) + 1
        t = np.arange(n) / rate_hz
        p = np.broadcast_to(summary.points_m[0], (n, 3))
        v = a = np.zeros((n, 3))
    return np.column_stack([t, p, v, a])


def trajectory_file(mission: Mission, summary: PlanSummary, rate_hz: float, suffix: str) -> bytes:
    """The sampled reference as CSV (one row per sample) or JSON (columns as lists)."""
    rows = _samples(mission, summary, rate_hz)
    if suffix == ".json":
        doc = {"mission": mission.name, "kind": summary.kind, "rate_hz": rate_hz,
               **{name: rows[:, i].tolist() for i, name in enumerate(COLUMNS)}}
        if summary.kind == "waypoints":
            doc["waypoints_m"] = summary.points_m.tolist()
        return (json.dumps(doc, allow_nan=False) + "\n").encode()
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    if summary.kind == "waypoints":
        buffer.write("# waypoints (visited in order, on arrival): " + "; ".join(
            " ".join(f"{c:g}" for c in p) for p in summary.points_m) + "\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([repr(float(x)) for x in row])
    return buffer.getvalue().encode()


def plan_figure_png(mission: Mission, summary: PlanSummary) -> bytes:
    """3D path with the safety points, and position, speed and acceleration against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = _samples(mission, summary, 50.0)
    t, p, v, a = rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10]
    fig = plt.figure(figsize=(12, 7), dpi=100)
    fig.suptitle(f"{mission.name}: planned load reference ({summary.kind}"
                 + (f", {summary.trajectory.spline.kind}, {summary.trajectory.profile}"
                    if summary.trajectory is not None else "") + ")")
    ax3 = fig.add_axes((0.0, 0.04, 0.5, 0.86), projection="3d")
    if summary.trajectory is not None:
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], color="C0", label="reference path")
        ends = np.vstack([summary.trajectory.start_m, summary.trajectory.final_m])
        ax3.scatter(*ends.T, color="k", s=30, label="start / final")
        sp = summary.trajectory.safety_points_m
        ax3.scatter(*sp.T, color="C3", marker="^", s=50, label="safety points")
    else:
        start = np.asarray(mission.initial_state.load_position_m)
        chain = np.vstack([start, summary.points_m])
        ax3.plot(*chain.T, color="C0", ls="--", label="legs (step reference)")
        ax3.scatter(*summary.points_m.T, color="C3", marker="^", s=50, label="waypoints")
        ax3.scatter(*start, color="k", s=30, label="initial load position")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(loc="upper left", fontsize=8)
    axes = [fig.add_axes((0.6, 0.66 - 0.29 * k, 0.33, 0.24)) for k in range(3)]
    for i, name in enumerate("xyz"):
        axes[0].plot(t, p[:, i], label=name)
    axes[0].set_ylabel("position [m]")
    axes[0].legend(ncol=3, fontsize=8)
    axes[1].plot(t, np.linalg.norm(v, axis=1), color="C0", label="|v|")
    axes[1].plot(t, np.hypot(v[:, 0], v[:, 1]), color="C1", ls="--", label="horizontal")
    axes[1].set_ylabel("speed [m/s]")
    axes[1].legend(fontsize=8)
    _, swing = quasistatic_demands(a, mission.vehicle)
    axes[2].plot(t, np.linalg.norm(a, axis=1), color="C2", label="|a|")
    axes[2].set_ylabel("acceleration [m/s²]")
    axes[2].set_xlabel("time [s]")
    twin = axes[2].twinx()
    twin.plot(t, swing, color="C3", ls=":", label="quasi-static swing")
    twin.set_ylabel("swing [deg]", color="C3")
    for ax in axes:
        ax.grid(alpha=0.3)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()
