"""`slung check`: linearise at hover: eigenvalues, swing mode, stable or not."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import (
    EXIT_FAILED,
    MissionArg,
    ScenarioOpt,
    app,
    console,
    fail,
    flush_warnings,
    load_mission,
    stderr,
    warn_first_command,
)
from slungcli.cli.outputs import write_atomic
from slungcli.cli.textsafe import safe_markup

# ---------------------------------------------------------------------------------------------
# slung check


@app.command(short_help="Linearise at hover: eigenvalues, swing mode, stable or not.")
def check(
    mission: MissionArg = None,
    scenario: ScenarioOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
    along_path: Annotated[bool, typer.Option(
        "--along-path", help="Linearise at samples of the planned path instead (trim at the "
        "reference's acceleration, frozen time): the largest real part and the swing mode "
        "along it; exit 1 when any sample is unstable.")] = False,
    samples: Annotated[int | None, typer.Option(
        help="--along-path: samples of the reference, its ends included [default: 25].",
        show_default=False)] = None,
    plot: Annotated[Path | None, typer.Option(
        help="--along-path: draw the largest real part and the swing mode against time to "
        "this PNG.", show_default=False)] = None,
) -> None:
    """Linearise the closed loop at hover about the final point: eigenvalues, swing mode, verdict.

    Exit 0 when every mode is stable, 1 when any is not, or when the rotors cannot carry the
    hover at all (NOT FLYABLE: no modes).
    """
    m = load_mission(mission, scenario)
    if along_path or samples is not None or plot is not None:
        _along_path(m, along_path, samples, plot, as_json)
        return
    from slungcli.sim import stability
    from slungcli.sim.stability_flight import HoverCheckError

    ratio = stability.thrust_to_weight(m)
    if ratio is not None and ratio < 1.0:
        _not_flyable(m, ratio, as_json)
    try:
        report = stability.check_hover(m)
        # a delivery (issue 19): also at the bottom of the lowering, the longest cable
        lowered_mission = stability.lowered_mission(m)
        lowered = (stability.check_hover(lowered_mission) if lowered_mission is not None
                   else None)
    except HoverCheckError as exc:  # no equilibrium, a delay too long to model: the key
        fail(f"{m.source}: {exc}")
    # stable about the final point says nothing of the step to it: a first command the
    # vehicle cannot give is said too
    warn_first_command(m)
    flush_warnings()  # the mission's warnings before the result
    stable = report.stable and (lowered is None or lowered.stable)
    verdict = "STABLE" if stable else "UNSTABLE"
    swing = report.swing_mode
    if as_json:
        doc = {
            "mission": m.name, "stable": report.stable, "flyable": True,
            "hover_point_m": report.hover_point_m.tolist(),
            "max_real_part_1ps": report.max_real_part,
            "eigenvalues": [[v.real, v.imag] for v in report.eigenvalues],
            "swing_mode": {"eigenvalue": [swing.eigenvalue.real, swing.eigenvalue.imag],
                           "frequency_radps": swing.frequency_radps,
                           "damping_ratio": swing.damping_ratio},
        }
        doc.update(_flight_json(report))
        if lowered is not None:
            doc["stable"] = stable
            low = lowered.swing_mode
            doc["lowered"] = {
                "cable_length_m": lowered_mission.vehicle.cable_length_m,
                "hover_point_m": lowered.hover_point_m.tolist(), "stable": lowered.stable,
                "max_real_part_per_s": lowered.max_real_part,
                "eigenvalues": [[v.real, v.imag] for v in lowered.eigenvalues],
                "swing_mode": {"eigenvalue": [low.eigenvalue.real, low.eigenvalue.imag],
                               "frequency_radps": low.frequency_radps,
                               "damping_ratio": low.damping_ratio}}
        print(json.dumps(doc, indent=2, allow_nan=False))
    else:
        from rich.table import Table

        table = Table(title=f"slung check: {safe_markup(m.name)}, hover at "
                      f"({', '.join(f'{c:g}' for c in report.hover_point_m)}) m "
                      f"(alpha {m.controller.alpha:g}, k_rate {m.controller.k_rate:.4g})",
                      title_justify="left")
        for col in ("eigenvalue [1/s]", "|lambda| [rad/s]", "damping ratio", "swing share"):
            table.add_column(col, justify="right")
        for mode in report.modes:
            if mode.eigenvalue.imag < -1e-9:
                continue  # one of each conjugate pair
            lam = mode.eigenvalue
            text = f"{lam.real:+.4f}" + (f" ± {lam.imag:.4f}j" if lam.imag > 1e-9 else "")
            style = "red" if lam.real >= -stability.STABLE_MARGIN else None
            table.add_row(text, f"{mode.frequency_radps:.4f}", f"{mode.damping_ratio:.3f}",
                          f"{mode.swing_share:.2f}", style=style)
        table.caption = ("x and y are symmetric at hover, so most modes appear twice; "
                         "the yaw angle and the constraint directions are left out")
        if report.flight is not None and report.flight.discrete:
            table.caption += ("; s = ln(z)/T_c of the period map's z (the commands held in "
                              "flight add fast modes)")
        out = console()
        out.print(table)
        out.print(f"swing mode: {swing.frequency_radps:.3f} rad/s, damping ratio "
                      f"{swing.damping_ratio:.3f} (pendulum sqrt(g/l) = "
                      f"{(m.vehicle.gravity_mps2 / m.vehicle.cable_length_m) ** 0.5:.3f} rad/s)")
        for line in _flight_lines(report, m):
            out.print(line)
        largest = report.max_real_part
        if lowered is not None:
            low, lm = lowered.swing_mode, lowered_mission
            largest = max(largest, lowered.max_real_part)
            out.print(f"at the bottom of the lowering (cable {lm.vehicle.cable_length_m:g} m, "
                      f"hover at ({', '.join(f'{c:g}' for c in lowered.hover_point_m)}) m): "
                      f"swing mode {low.frequency_radps:.3f} rad/s, damping ratio "
                      f"{low.damping_ratio:.3f} (pendulum sqrt(g/l) = "
                      f"{(lm.vehicle.gravity_mps2 / lm.vehicle.cable_length_m) ** 0.5:.3f} "
                      f"rad/s); {'stable' if lowered.stable else 'UNSTABLE'} (largest real "
                      f"part {lowered.max_real_part:+.4g} 1/s)")
        out.print(f"verdict: [bold]{verdict}[/bold] (largest real part "
                      f"{largest:+.4g} 1/s)")
    if not stable:
        raise typer.Exit(EXIT_FAILED)


def _not_flyable(m, ratio: float, as_json: bool) -> None:
    """No hover to linearise about: the rotors at full speed give less than the weight. A
    linearisation at the clipped commands would print modes of a vehicle that falls."""
    flush_warnings()
    if as_json:
        print(json.dumps({"mission": m.name, "stable": False, "flyable": False,
                          "thrust_to_weight": ratio, "max_real_part_1ps": None,
                          "eigenvalues": [], "swing_mode": None}, indent=2, allow_nan=False))
    else:
        console().print(f"verdict: [bold]NOT FLYABLE[/bold]: the rotors cannot carry the hover "
                        f"(thrust-to-weight {ratio:.3g})")
    raise typer.Exit(EXIT_FAILED)


def _flight_lines(report, m) -> list[str]:
    """What the real-flight check adds (nothing for the paper's model)."""
    lines = []
    fc = report.flight
    if fc is not None:
        if fc.motor_time_constant_s is not None:
            state = ("SATURATED: the allocation clips there, no linear hover" if fc.hover_saturated
                     else "not saturated")
            lines.append(f"motors: lag {fc.motor_time_constant_s:g} s, rotors at "
                         f"{fc.hover_speed_radps:.1f} rad/s at hover ({state})")
        if fc.discrete:
            every = (f"every {fc.control_every} steps" if fc.control_every > 1
                     else "every step")
            delay = (f", sensor delay {fc.delay_s * 1e3:g} ms ({fc.delay_steps} steps)"
                     if fc.delay_steps else "")
            lines.append(f"controller: discrete time at {1.0 / fc.control_period_s:g} Hz ({every} "
                         f"of {m.sim.dt_s * 1e3:g} ms, zero-order hold){delay}; "
                         f"{fc.n_states} states, largest |z| {fc.max_abs_z:.6f}, shown as "
                         f"s = ln(z)/T_c")
        else:
            lines.append("controller: continuous (updated every step: no controller.rate_hz, "
                         "no sensor delay)")
        if fc.model_mismatch:
            dz = fc.offset_m
            lines.append(f"controller model: {', '.join(fc.model_mismatch)}: the load settles at "
                         f"({', '.join(f'{c:.4g}' for c in fc.equilibrium_m)}) m, offset "
                         f"({', '.join(f'{c:+.4g}' for c in dz)}) m from the reference; "
                         f"linearised there")
    if fc is not None and fc.rotor_drag is not None:
        lines.append(f"rotor drag: k_d {fc.rotor_drag[0]:g}, k_z {fc.rotor_drag[1]:g} kg/rad, "
                     f"linear in the hubs' air velocity: in the linearisation")
    if report.drag:
        lines.append("drag: quadratic in airspeed, no linear term at hover in still air")
    if report.left_out:
        lines.append("leaves out: " + ", ".join(safe_markup(t) for t in report.left_out))
    return lines


def _flight_json(report) -> dict:
    doc: dict = {}
    fc = report.flight
    if fc is not None:
        doc["flight"] = {
            "discrete": fc.discrete,
            "control_rate_hz": 1.0 / fc.control_period_s if fc.discrete else None,
            "control_every_steps": fc.control_every,
            "delay_steps": fc.delay_steps, "delay_s": fc.delay_s,
            "states": fc.n_states,
            "max_abs_z": fc.max_abs_z if fc.discrete else None,
            "z_eigenvalues": [[z.real, z.imag] for z in fc.z_eigenvalues],
            "motor_time_constant_s": fc.motor_time_constant_s,
            "hover_speed_radps": fc.hover_speed_radps,
            "hover_saturated": fc.hover_saturated,
            "equilibrium_m": fc.equilibrium_m.tolist(),
            "offset_m": fc.offset_m.tolist(),
            "model_mismatch": list(fc.model_mismatch),
            "rotor_drag": None if fc.rotor_drag is None else {
                "drag_coefficient": fc.rotor_drag[0], "inflow_coefficient": fc.rotor_drag[1]},
        }
    if report.drag:
        doc["drag_linear_at_hover"] = False
    if report.left_out:
        doc["leaves_out"] = list(report.left_out)
    return doc


# -- slung check --along-path (issue 18) ------------------------------------------------------

MAX_PATH_SAMPLES = 1000


def _along_path(m, along_path: bool, samples: int | None, plot: Path | None,
                as_json: bool) -> None:
    """The loop linearised along the planned path: a table (or JSON), a warning for each span
    of unstable samples, the figure; exit 1 when any sample is unstable."""
    from slungcli.sim import stability_path

    if not along_path:
        fail("--samples and --plot go with --along-path")
    if m.reference.kind != "path":
        fail(f"--along-path: a '{m.reference.kind}' mission has no planned path (a path "
             f"reference only; `slung check` linearises at hover)")
    n = stability_path.DEFAULT_SAMPLES if samples is None else samples
    if not 2 <= n <= MAX_PATH_SAMPLES:
        fail(f"--samples: must be 2 .. {MAX_PATH_SAMPLES}, got {n}")
    if plot is not None:
        if plot.suffix.lower() != ".png":
            fail(f"{plot}: --plot must end in .png")
        from slungcli.cli.outputs import check_output

        check_output(plot, "--plot", [m.source])
    report = stability_path.check_along_path(m, n)
    png = None if plot is None else stability_path.along_path_figure_png(m.name, report)
    flush_warnings()
    spans = report.unstable_spans_s
    warnings = []
    for lo, hi in spans:
        worst = max(p.max_real_part for p in report.points if lo <= p.t_s <= hi)
        warnings.append(f"warning: the frozen-time linearisation is unstable at t = {lo:.3g}"
                        + (f" .. {hi:.3g}" if hi > lo else "") + f" s (largest real part "
                        f"{worst:+.3g} 1/s): a fast plan flies far from hover there; fly it "
                        f"(`slung sim`) to see whether it diverges")
    if as_json:
        doc = {"mission": m.name, "stable": report.stable, "duration_s": report.duration_s,
               "unstable_spans_s": [list(s) for s in spans], "leaves_out": list(report.left_out),
               "points": [{"t_s": p.t_s, "speed_mps": p.speed_mps, "accel_mps2": p.accel_mps2,
                           "cable_angle_deg": p.cable_angle_deg, "tilt_deg": p.tilt_deg,
                           "max_real_part_per_s": p.max_real_part, "stable": p.stable,
                           "swing_frequency_radps": p.swing_mode.frequency_radps,
                           "swing_damping_ratio": p.swing_mode.damping_ratio}
                          for p in report.points]}
        print(json.dumps(doc, indent=2, allow_nan=False))
        for line in warnings:
            stderr(line)
    else:
        from rich.table import Table

        table = Table(title=f"slung check --along-path: {safe_markup(m.name)}, "
                      f"{m.reference.timing.profile} timing, {report.duration_s:.2f} s, "
                      f"{n} samples", title_justify="left")
        for col in ("t (s)", "speed (m/s)", "accel (m/s^2)", "cable angle (deg)",
                    "largest Re (1/s)", "swing (rad/s)", "swing damping"):
            table.add_column(col, justify="right")
        for p in report.points:
            table.add_row(f"{p.t_s:.3f}", f"{p.speed_mps:.3f}", f"{p.accel_mps2:.3f}",
                          f"{p.cable_angle_deg:.2f}", f"{p.max_real_part:+.4f}",
                          f"{p.swing_mode.frequency_radps:.3f}",
                          f"{p.swing_mode.damping_ratio:.3f}",
                          style=None if p.stable else "red")
        table.caption = ("each sample: the loop frozen at the reference's velocity and "
                         "acceleration, linearised about its trim (the hover check's 15 "
                         "coordinates)")
        out = console()
        out.print(table)
        if report.left_out:
            out.print("leaves out: " + ", ".join(safe_markup(t) for t in report.left_out))
        for line in warnings:
            out.print(safe_markup(line), style="yellow")
        worst = max(report.points, key=lambda p: p.max_real_part)
        out.print(f"verdict: [bold]{'STABLE' if report.stable else 'UNSTABLE'}[/bold] along "
                  f"the path (largest real part {worst.max_real_part:+.4g} 1/s at t = "
                  f"{worst.t_s:.3g} s)")
    if plot is not None:
        write_atomic(plot, png)
        if not as_json:
            stderr(f"wrote {plot}")
    if not report.stable:
        raise typer.Exit(EXIT_FAILED)
