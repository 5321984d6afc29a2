"""`slung check`: linearise at hover: eigenvalues, swing mode, stable or not."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from slungcli.cli.common import (
    EXIT_FAILED,
    MissionArg,
    ScenarioOpt,
    app,
    console,
    flush_warnings,
    load_mission,
    warn_first_command,
)
from slungcli.cli.textsafe import safe_markup

# ---------------------------------------------------------------------------------------------
# slung check


@app.command(short_help="Linearise at hover: eigenvalues, swing mode, stable or not.")
def check(
    mission: MissionArg = None,
    scenario: ScenarioOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Linearise the closed loop at hover about the final point: eigenvalues, swing mode, verdict.

    Exit 0 when every mode is stable, 1 when any is not, or when the rotors cannot carry the
    hover at all (NOT FLYABLE: no modes).
    """
    m = load_mission(mission, scenario)
    from slungcli.sim import stability

    ratio = stability.thrust_to_weight(m)
    if ratio is not None and ratio < 1.0:
        _not_flyable(m, ratio, as_json)
    report = stability.check_hover(m)
    # stable about the final point says nothing of the step to it: a first command the
    # vehicle cannot give is said too
    warn_first_command(m)
    flush_warnings()  # the mission's warnings before the result
    verdict = "STABLE" if report.stable else "UNSTABLE"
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
        out.print(f"verdict: [bold]{verdict}[/bold] (largest real part "
                      f"{report.max_real_part:+.4g} 1/s)")
    if not report.stable:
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
        }
    if report.drag:
        doc["drag_linear_at_hover"] = False
    if report.left_out:
        doc["leaves_out"] = list(report.left_out)
    return doc
