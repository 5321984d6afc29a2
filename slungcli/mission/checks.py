"""The checks that involve more than one key (`OTHER_CHECKS`) and the warnings (`WARNINGS`),
each with the text that `slung mission --schema` prints.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from slungcli.mission.checks_rates import (
    _check_controller_rate,
    _check_log_rate,
    _check_sensor_delay,
    _check_visual_rate,
)
from slungcli.mission.schema import (
    MAX_DELAY_STEPS,
    MAX_LOG_SAMPLES,
    MAX_STEPS,
    MIN_KNOT_GAP_M,
    _fmt_num,
)
from slungcli.mission.text import _one_line, _printable, _type_name
from slungcli.mission.types import (
    Cable,
    Controller,
    Environment,
    InitialState,
    MissionError,
    Sensors,
    Vehicle,
)
from slungcli.planning.reference import HoverReference, PathReference, Reference, WaypointsReference

# ---------------------------------------------------------------------------------------------
# Other checks: those that involve more than one key, each with the function that enforces it


def default_duration_s(reference: Reference, vehicle: Vehicle) -> float:
    """`sim.duration_s` where the mission gives none: the reference's own duration and a margin
    (and, with a delivery, the time it may take: `Delivery.allowance_s`)."""
    extra = 0.0
    delivery = getattr(reference, "delivery", None)
    if delivery is not None and vehicle.winch is not None:
        extra = delivery.allowance_s(vehicle.winch.max_rate_mps, vehicle.winch.max_accel_mps2)
    if isinstance(reference, HoverReference):
        return 20.0 + extra
    if isinstance(reference, WaypointsReference):
        return 60.0
    # the planner knows a path's duration (a smooth timing's depends on the spline); the planner
    # imports nothing of mission validation, so this import makes no cycle
    import dataclasses

    from slungcli.planning.path import plan_path

    if reference.timing.profile == "shaped":
        # the smooth profile's duration: the shaper's span (at most one swing period) is inside
        # the margin, and its swing mode may be the hover check's, which a loader cannot find
        reference = dataclasses.replace(reference, timing=dataclasses.replace(
            reference.timing, profile="smooth", swing_mode=None))
    return float(plan_path(reference, vehicle).duration_s) + 60.0 + extra


@dataclass
class _Draft:
    """The mission as far as it is parsed, for the checks that look at several keys."""

    validator: Any  # validate._Validator (that module imports this one): its .fail(key, message)
    name: str
    vehicle: Vehicle
    controller: Controller
    reference: Reference
    initial: InitialState
    sim: dict[str, Any]  # duration_s may still be None (filled by `duration_s()`)
    criteria: Any
    cable: Cable = field(default_factory=Cable)
    environment: Environment | None = None
    sensors: Sensors | None = None

    def fail(self, key: str, message: str) -> MissionError:
        return self.validator.fail(key, message)

    def duration_s(self) -> float:
        if self.sim["duration_s"] is None:
            self.sim["duration_s"] = default_duration_s(self.reference, self.vehicle)
        return self.sim["duration_s"]


def _path_length_bound_m(ref: PathReference) -> float:
    """The range of the path parameter s (horizontal distance, or vertical distance through the
    points for a vertical path): no path is shorter, and no timing moves faster along it than
    speed_mps on average, so length / speed_mps is a lower bound of the planned duration."""
    horizontal = math.dist(ref.start_m[:2], ref.final_m[:2])
    if horizontal >= 1e-9:  # planner.VERTICAL_TOLERANCE_M
        return horizontal
    chain = (ref.start_m[2], *ref.safety_altitudes_m, ref.final_m[2])
    return sum(abs(chain[i] - chain[i - 1]) for i in range(1, len(chain)))


def _check_name(d: _Draft) -> None:
    if not d.name.strip():
        raise d.fail("name", "must not be empty")


def _check_path_ends(d: _Draft) -> None:
    ref = d.reference
    if isinstance(ref, PathReference) and math.dist(ref.start_m, ref.final_m) < 1e-9:
        raise d.fail("reference.final_m", "must differ from reference.start_m")


def _check_vertical_path(d: _Draft) -> None:
    ref = d.reference
    if not isinstance(ref, PathReference) or math.dist(ref.start_m[:2], ref.final_m[:2]) >= 1e-9:
        return
    # vertical mission: s is the vertical distance through the points (planner), so each point
    # must differ in altitude from the one before it
    chain = (ref.start_m[2], *ref.safety_altitudes_m, ref.final_m[2])
    for i in range(1, len(chain)):
        if chain[i] == chain[i - 1]:
            key = ("reference.final_m" if i == len(chain) - 1
                   else f"reference.safety_altitudes_m[{i - 1}]")
            raise d.fail(key, f"a vertical path (same x, y at start and final) needs each "
                         f"altitude to differ from the point before it, got {chain[i]:g} twice")


def _check_fraction_count(d: _Draft) -> None:
    ref = d.reference
    if (isinstance(ref, PathReference) and ref.safety_fractions is not None
            and len(ref.safety_fractions) != len(ref.safety_altitudes_m)):
        raise d.fail("reference.safety_fractions", f"needs one fraction per safety altitude: "
                     f"{len(ref.safety_altitudes_m)}, got {len(ref.safety_fractions)}")


def _check_knot_spacing(d: _Draft) -> None:
    ref = d.reference
    if not isinstance(ref, PathReference) or ref.safety_fractions is None:
        return
    distance = math.dist(ref.start_m[:2], ref.final_m[:2])
    if distance < 1e-9:
        return  # vertical: the fractions are not used
    chain = (0.0, *ref.safety_fractions, 1.0)
    for i in range(1, len(chain)):
        gap = (chain[i] - chain[i - 1]) * distance
        if gap < MIN_KNOT_GAP_M:
            key = f"reference.safety_fractions[{min(i, len(chain) - 2) - 1}]"
            raise d.fail(key, f"puts safety points {_fmt_num(gap)} m apart horizontally (with the "
                         f"ends of the path; allowed: at least {_fmt_num(MIN_KNOT_GAP_M)} m)")


def _check_timing_keys(d: _Draft) -> None:
    ref = d.reference
    if not isinstance(ref, PathReference):
        return
    profile = ref.timing.profile
    if profile in ("smooth", "shaped") and ref.timing.max_accel_mps2 is None:
        raise d.fail("reference.timing.max_accel_mps2", f"missing: the {profile} profile needs "
                     f"a maximum acceleration (and speed_mps as maximum speed)")
    if profile == "constant-speed" and ref.timing.max_accel_mps2 is not None:
        raise d.fail("reference.timing.max_accel_mps2", "only the smooth and shaped profiles "
                     "take a maximum acceleration")
    _check_shaper_keys(d)


# -- shaped timing (issue 18) -----------------------------------------------------------------

SHAPER_KEYS = ("shaper", "swing_frequency_radps", "swing_damping_ratio")


def _check_shaper_keys(d: _Draft) -> None:
    timing = d.reference.timing
    if timing.profile == "shaped":
        return
    for name in SHAPER_KEYS:
        if getattr(timing, name) is not None:
            raise d.fail(f"reference.timing.{name}", "only the shaped profile takes a shaper")


def resolve_shaped_timing(d: _Draft) -> None:
    """A shaped timing's shaper (absent: zvd), and its swing mode when both keys give it (the
    shaper checked against it). Where a key is absent, the mode is the closed loop's at the final
    point, which the simulator's hover check finds when the mission is planned
    (sim/shaped_mode.py: the mission layer imports nothing of the simulator)."""
    import dataclasses

    ref = d.reference
    if not isinstance(ref, PathReference) or ref.timing.profile != "shaped":
        return
    timing = ref.timing
    shaper = timing.shaper or "zvd"
    w, zeta = timing.swing_frequency_radps, timing.swing_damping_ratio
    mode = None
    if w is not None and zeta is not None:
        from slungcli.planning.shaping import design

        try:
            design(shaper, w, zeta)
        except ValueError as exc:
            raise d.fail("reference.timing.shaper", f"{exc} (swing mode {w:.4g} rad/s, damping "
                         f"ratio {zeta:.3g})") from None
        from slungcli.planning.reference import SwingMode

        mode = SwingMode(float(w), float(zeta), "mission", "mission")
    d.reference = dataclasses.replace(ref, timing=dataclasses.replace(
        timing, shaper=shaper, swing_mode=mode))


def _check_path_duration(d: _Draft) -> None:
    ref = d.reference
    if not isinstance(ref, PathReference):
        return
    length_m = _path_length_bound_m(ref)
    least_s = length_m / ref.timing.speed_mps
    if least_s / d.sim["dt_s"] > MAX_STEPS:
        raise d.fail("reference.timing.speed_mps", f"the path ({_fmt_num(length_m)} m at "
                     f"{_fmt_num(ref.timing.speed_mps)} m/s) takes at least "
                     f"{_fmt_num(least_s)} s, more than {_fmt_num(MAX_STEPS)} steps of sim.dt_s "
                     f"= {_fmt_num(d.sim['dt_s'])} s (allowed: length / speed_mps <= "
                     f"{_fmt_num(MAX_STEPS * d.sim['dt_s'])} s)")


def _check_rotors(d: _Draft) -> None:
    rotors = d.vehicle.rotors
    if rotors is None:
        return
    if rotors.min_speed_radps >= rotors.max_speed_radps:
        raise d.fail("vehicle.rotors.min_speed_radps", f"must be below "
                     f"vehicle.rotors.max_speed_radps = {_fmt_num(rotors.max_speed_radps)} "
                     f"rad/s, got {_fmt_num(rotors.min_speed_radps)} rad/s")
    dt = d.sim["dt_s"]
    if d.sim["integrator"] == "rk4" and dt > rotors.time_constant_s:
        # a fixed step longer than the lag: RK4's error on w' = (w_cmd - w)/tau grows from 2% of
        # the step change at dt = tau, and it is unstable beyond dt = 2.785 tau
        raise d.fail("vehicle.rotors.time_constant_s", f"{_fmt_num(rotors.time_constant_s)} s "
                     f"is shorter than one step of sim.dt_s = {_fmt_num(dt)} s: the rk4 step "
                     f"cannot follow the motor lag (allowed: time_constant_s >= sim.dt_s, or "
                     f"sim.integrator dop853)")


def _check_load_drag(d: _Draft) -> None:
    drag = d.vehicle.drag
    if drag is None:
        return
    keys = {"load_drag_coefficient": drag.load_drag_coefficient,
            "load_area_m2": drag.load_area_m2}
    given = [k for k, v in keys.items() if v is not None]
    if len(given) == 1:
        missing = next(k for k in keys if k not in given)
        raise d.fail(f"vehicle.drag.{missing}", f"missing: the load's drag 1/2 rho C_d A "
                     f"|v_a| v_a needs both load_drag_coefficient and load_area_m2 (only "
                     f"{given[0]} is given)")


def _check_turbulence(d: _Draft) -> None:
    env = d.environment
    turb = None if env is None or env.wind is None else env.wind.turbulence
    if turb is None:
        return
    where = "environment.wind.turbulence"
    scales = {"sigma_mps": turb.sigma_mps, "length_scale_m": turb.length_scale_m}
    given = [k for k, v in scales.items() if v is not None]
    if turb.intensity is not None and given:
        raise d.fail(f"{where}.{given[0]}", "not with intensity: give either intensity, or "
                     "sigma_mps and length_scale_m")
    if turb.intensity is None and not given:
        raise d.fail(where, "needs intensity (light, moderate, severe), or both sigma_mps and "
                     "length_scale_m")
    if turb.intensity is None and len(given) == 1:
        missing = next(k for k in scales if k not in given)
        raise d.fail(f"{where}.{missing}", f"missing: {given[0]} needs {missing} too (or give "
                     f"intensity instead of both)")


def _reference_points(ref: Reference) -> list[tuple[str, float]]:
    """(key, z) of every point the reference names: where the load is asked to be."""
    if isinstance(ref, HoverReference):
        return [("reference.position_m", ref.position_m[2])]
    if isinstance(ref, WaypointsReference):
        return [(f"reference.waypoints_m[{i}]", p[2]) for i, p in enumerate(ref.waypoints_m)]
    assert isinstance(ref, PathReference)
    return [("reference.start_m", ref.start_m[2]),
            *((f"reference.safety_altitudes_m[{i}]", z)
              for i, z in enumerate(ref.safety_altitudes_m)),
            ("reference.final_m", ref.final_m[2])]


def _check_ground(d: _Draft) -> None:
    ground = None if d.environment is None else d.environment.ground_altitude_m
    if ground is None:
        return
    init = d.initial
    load_z = init.load_position_m[2]
    # the quadrotor hangs the cable above the load: p_q = p_l - l r
    quad_z = load_z - d.vehicle.cable_length_m * init.cable_direction[2]
    points = [("initial_state.load_position_m", load_z, "the load starts"),
              ("initial_state.cable_direction", quad_z, "the quadrotor starts (p_l - l r)")]
    points += [(key, z, "the reference asks the load to be") for key, z in
               _reference_points(d.reference)]
    for key, z, what in points:
        if z <= ground:  # touching the ground ends the run (status crashed)
            raise d.fail(key, f"{what} at z = {_fmt_num(z)} m, at or below the ground "
                         f"(environment.ground_altitude_m = {_fmt_num(ground)} m): the run "
                         f"would crash (allowed: above the ground)")


def _check_winch(d: _Draft) -> None:
    winch = d.vehicle.winch
    if winch is None:
        return
    if winch.min_length_m >= winch.max_length_m:
        raise d.fail("vehicle.winch.min_length_m", f"{_fmt_num(winch.min_length_m)} m is not "
                     f"below max_length_m = {_fmt_num(winch.max_length_m)} m")
    length = d.vehicle.cable_length_m
    if not winch.min_length_m <= length <= winch.max_length_m:
        raise d.fail("vehicle.cable_length_m", f"{_fmt_num(length)} m is outside the winch's "
                     f"range {_fmt_num(winch.min_length_m)} .. {_fmt_num(winch.max_length_m)} m "
                     f"(vehicle.winch.min_length_m, max_length_m)")


def _check_delivery(d: _Draft) -> None:
    env = d.environment
    if env is not None and env.ground is not None and env.ground_altitude_m is None:
        raise d.fail("environment.ground", "needs environment.ground_altitude_m (the ground's "
                     "altitude)")
    delivery = getattr(d.reference, "delivery", None)
    if delivery is None:
        return
    winch = d.vehicle.winch
    if winch is None:
        raise d.fail("reference.delivery", "needs vehicle.winch (the winch lowers the load)")
    if d.vehicle.cable_length_m + delivery.lower_m > winch.max_length_m:
        raise d.fail("reference.delivery.lower_m", f"{_fmt_num(delivery.lower_m)} m from a "
                     f"{_fmt_num(d.vehicle.cable_length_m)} m cable is more than the winch's "
                     f"max_length_m = {_fmt_num(winch.max_length_m)} m")
    if env is None or env.ground_altitude_m is None:
        raise d.fail("reference.delivery", "needs environment.ground_altitude_m (the ground the "
                     "load is put down on)")
    if d.cable.model != "hybrid":
        raise d.fail("reference.delivery", "needs cable.model hybrid (the cable goes slack when "
                     "the load rests on the ground)")


def _check_steps(d: _Draft) -> None:
    given = d.sim["duration_s"] is not None
    duration, dt = d.duration_s(), d.sim["dt_s"]
    what = "" if given else " (the default: the path's duration + 60 s)"
    if not math.isfinite(duration) or duration / dt > MAX_STEPS:
        raise d.fail("sim.duration_s", f"{_fmt_num(duration)} s{what} is more than "
                     f"{_fmt_num(MAX_STEPS)} steps of sim.dt_s = {_fmt_num(dt)} s (allowed: "
                     f"duration_s / dt_s <= {_fmt_num(MAX_STEPS)})")
    if duration < dt:
        raise d.fail("sim.duration_s", f"{_fmt_num(duration)} s is shorter than one step of "
                     f"sim.dt_s = {_fmt_num(dt)} s")


def _check_samples(d: _Draft) -> None:
    duration, rate = d.duration_s(), d.sim["log_rate_hz"]
    if duration * rate > MAX_LOG_SAMPLES:
        raise d.fail("sim.log_rate_hz", f"{_fmt_num(duration)} s at {_fmt_num(rate)} Hz is "
                     f"more than {_fmt_num(MAX_LOG_SAMPLES)} log samples (allowed: "
                     f"sim.duration_s * sim.log_rate_hz <= {_fmt_num(MAX_LOG_SAMPLES)})")


def _check_criteria(d: _Draft) -> None:
    criteria = d.criteria
    if not isinstance(criteria, dict):
        raise d.fail("criteria", f"must be a mapping of metric limits, got "
                     f"{_type_name(criteria)}")
    if not criteria:
        return
    # report.py (and its metric registry in analysis.py) costs an import; only criteria need it
    from slungcli.analysis.criteria import CriteriaError, parse_criteria

    marker = "criteria"
    for name, bounds in criteria.items():
        try:
            parse_criteria({name: bounds}, marker)
        except OverflowError:  # an integer limit beyond 1.8e308
            raise d.fail(f"criteria.{_printable(str(name))}", "limits must be finite numbers "
                         "(allowed: |limit| < 1.8e308)") from None
        except CriteriaError as exc:
            message = str(exc).removeprefix(f"{marker}: ")
            key = f"criteria.{name}"
            for suffix in (".min", ".max", ""):
                if message.startswith(f"{name}{suffix}: "):
                    key += suffix
                    message = message.removeprefix(f"{name}{suffix}: ")
                    break
            raise d.fail(key, _one_line(message)) from None


Check = tuple[str, Callable[[_Draft], None]]
OTHER_CHECKS: tuple[Check, ...] = (  # in the order they run
    ("`name` is not blank", _check_name),
    ("a path's `final_m` differs from its `start_m`", _check_path_ends),
    ("a vertical path (same x, y at start and final) changes altitude at every point",
     _check_vertical_path),
    ("one `safety_fractions` entry per safety altitude", _check_fraction_count),
    (f"a path's points (start, safety points, final) lie at least {_fmt_num(MIN_KNOT_GAP_M)} m "
     f"apart horizontally", _check_knot_spacing),
    ("a `smooth` or `shaped` timing needs `max_accel_mps2`; `constant-speed` takes none; only "
     "`shaped` takes `shaper`, `swing_frequency_radps`, `swing_damping_ratio`",
     _check_timing_keys),
    (f"a path's length / `speed_mps` (the least its planned duration can be) is at most "
     f"{_fmt_num(MAX_STEPS)} steps of `sim.dt_s`", _check_path_duration),
    ("`sim.log_rate_hz` is at most the step rate 1 / `sim.dt_s` and divides it (a whole number "
     "of steps per logged sample)", _check_log_rate),
    ("`controller.rate_hz` is at most the step rate 1 / `sim.dt_s` and divides it (a whole "
     "number of steps per controller update)", _check_controller_rate),
    ("`sim.visual_rate_hz` is at most `sim.log_rate_hz` and divides it (a whole number of "
     "samples per displayed one)", _check_visual_rate),
    (f"`sensors.delay_s` is a whole number of `sim.dt_s` steps, at most "
     f"{_fmt_num(MAX_DELAY_STEPS)}", _check_sensor_delay),
    ("`vehicle.rotors`: `min_speed_radps` below `max_speed_radps`; with the rk4 integrator, "
     "`time_constant_s` at least `sim.dt_s` (the step must follow the motor lag)",
     _check_rotors),
    ("`vehicle.drag`: the load's drag needs both `load_drag_coefficient` and `load_area_m2`",
     _check_load_drag),
    ("`environment.wind.turbulence`: either `intensity`, or both `sigma_mps` and "
     "`length_scale_m`", _check_turbulence),
    ("with `environment.ground_altitude_m`: the initial load and quadrotor (p_l - l r) and every "
     "reference point (hover point, waypoints, path start, safety altitudes, final) above the "
     "ground", _check_ground),
    ("a `shaped` timing whose `swing_frequency_radps` and `swing_damping_ratio` are given: a "
     "mode its shaper can be designed for (where they are absent, the closed loop's swing mode "
     "at the final point is checked when the mission is planned)", resolve_shaped_timing),
    ("`vehicle.winch`: min_length_m below max_length_m, and the cable's length between them",
     _check_winch),
    ("`reference.delivery` needs `vehicle.winch` (cable_length_m + lower_m within its "
     "max_length_m), `environment.ground_altitude_m` and the hybrid cable; "
     "`environment.ground` needs `environment.ground_altitude_m`", _check_delivery),
    (f"`sim.duration_s` (given, or the default) is at least one step and at most "
     f"{_fmt_num(MAX_STEPS)} steps of `sim.dt_s`", _check_steps),
    (f"`sim.duration_s` * `sim.log_rate_hz` is at most {_fmt_num(MAX_LOG_SAMPLES)} log samples",
     _check_samples),
    ("`criteria`: known metric names (`slung analyze --list-metrics`), limits `min` / `max` that "
     "are finite numbers, min <= max", _check_criteria),
)


# ---------------------------------------------------------------------------------------------
# Warnings: the mission loads, and the user is told


def _warn_safety_dips(d: _Draft) -> list[str]:
    ref = d.reference
    if not isinstance(ref, PathReference):
        return []
    low = min(ref.start_m[2], ref.final_m[2])
    return [f"reference.safety_altitudes_m[{i}]: {_fmt_num(z)} m is below both the start "
            f"({_fmt_num(ref.start_m[2])} m) and the final point ({_fmt_num(ref.final_m[2])} m): "
            f"the path dips instead of climbing over"
            for i, z in enumerate(ref.safety_altitudes_m) if z < low]


def _warn_below_ground(d: _Draft) -> list[str]:
    if d.environment is not None and d.environment.ground_altitude_m is not None:
        return []  # a ground is given: points below it are errors (_check_ground)
    points = _reference_points(d.reference)
    if isinstance(d.reference, PathReference):  # the order this warning always had
        points = [points[0], points[-1], *points[1:-1]]
    points.append(("initial_state.load_position_m", d.initial.load_position_m[2]))
    return [f"{key}: z = {_fmt_num(z)} m is below the ground (z = 0); the mission gives no "
            f"environment.ground_altitude_m, so the load flies through it"
            for key, z in points if z < 0.0]


def _warn_delivery_short(d: _Draft) -> list[str]:
    delivery = getattr(d.reference, "delivery", None)
    if delivery is None or d.environment is None or d.environment.ground_altitude_m is None:
        return []
    ref = d.reference
    final_z = ref.position_m[2] if isinstance(ref, HoverReference) else ref.final_m[2]
    gap = final_z - delivery.lower_m - d.environment.ground_altitude_m
    if gap <= 0.0:
        return []
    return [f"reference.delivery.lower_m: lowering {_fmt_num(delivery.lower_m)} m from z = "
            f"{_fmt_num(final_z)} m ends {_fmt_num(gap)} m above the ground: the load never "
            f"touches down"]


def _warn_thrust_to_weight(d: _Draft) -> list[str]:
    rotors = d.vehicle.rotors
    if rotors is None:
        return []
    weight_n = d.vehicle.total_mass_kg * d.vehicle.gravity_mps2
    ratio = rotors.max_thrust_n / weight_n
    if ratio >= MIN_THRUST_TO_WEIGHT:
        return []
    what = ("cannot lift the vehicle and its load" if ratio < 1.0
            else "leaves little thrust to control with")
    return [f"vehicle.rotors: thrust-to-weight 4 k w_max^2 / ((m_q + m_l) g) = {ratio:.3g} "
            f"{what} (usual: {_fmt_num(MIN_THRUST_TO_WEIGHT)} or more; 2 for a delivery drone)"]


def _warn_frozen_turbulence(d: _Draft) -> list[str]:
    from slungcli.sim.flight import FP_TURB_LENGTH, FP_TURB_SIGMA, FP_TURB_W20, N_FP
    from slungcli.sim.wind import V_MIN_MPS, dryden_scales

    wind = d.environment.wind if d.environment is not None else None
    turbulence = wind.turbulence if wind is not None else None
    if turbulence is None:
        return []
    # at rest (a hover, and the ends of a path or of the waypoints) the airspeed is the mean
    # wind's; sigma_u at the quadrotor's height there (the final point, l above the load)
    ref = d.reference
    final = (ref.position_m if isinstance(ref, HoverReference) else ref.waypoints_m[-1]
             if isinstance(ref, WaypointsReference) else ref.final_m)
    ground = d.environment.ground_altitude_m or 0.0
    fp = [0.0] * N_FP
    if turbulence.intensity is not None:
        fp[FP_TURB_W20] = turbulence.w20_mps
    else:
        fp[FP_TURB_SIGMA], fp[FP_TURB_LENGTH] = turbulence.sigma_mps, turbulence.length_scale_m
    l_u, _, _, sigma_u, _, _ = dryden_scales(final[2] + d.vehicle.cable_length_m - ground, fp)
    mean = math.sqrt(sum(c * c for c in wind.mean_mps))
    # below V_MIN_MPS the filters run at the floor, not at the airspeed: warned too
    floor = max(FROZEN_TURBULENCE_SPEEDS * sigma_u, V_MIN_MPS)
    if mean >= floor:
        return []
    v = max(mean, V_MIN_MPS)
    return [f"environment.wind.turbulence: at rest the airspeed is the mean wind's "
            f"{_fmt_num(mean)} m/s, where Dryden's frozen turbulence does not hold: it needs "
            f"sigma_u / V below {_fmt_num(1.0 / FROZEN_TURBULENCE_SPEEDS)}, and sigma_u / V = "
            f"{sigma_u / v:.3g} at V = {_fmt_num(v)} m/s (the floor is {_fmt_num(V_MIN_MPS)} "
            f"m/s; the gusts change over L_u / V = {l_u / v:.3g} s): read it as a slow random "
            f"wind, or give environment.wind.mean_mps of at least {floor:.3g} m/s"]


# Taylor's frozen-turbulence hypothesis needs the turbulence small against the airspeed (the
# field is swept past faster than it changes); beyond sigma_u / V = 1 the gusts are as fast as
# the sweep and the form means nothing. The bound is at 1, not the stricter 0.5 sometimes quoted:
# at rest is the worst case, and a vehicle that flies a route is faster through the air
FROZEN_TURBULENCE_SPEEDS = 1.0


# below this thrust-to-weight ratio a multirotor hovers at more than 83% of its thrust: too
# little left to tilt, climb and reject gusts (hobby builds aim at 2)
MIN_THRUST_TO_WEIGHT = 1.2

WarningCheck = tuple[str, Callable[[_Draft], list[str]]]
WARNINGS: tuple[WarningCheck, ...] = (
    ("a safety altitude below both end points of its path (the path dips instead of climbing "
     "over)", _warn_safety_dips),
    ("no `environment.ground_altitude_m`, and a reference point, safety altitude or initial "
     "load position below z = 0", _warn_below_ground),
    ("a `reference.delivery` whose lowering ends above the ground (the final point's z - "
     "lower_m above `environment.ground_altitude_m`: the load never touches down)",
     _warn_delivery_short),
    (f"`vehicle.rotors` with a thrust-to-weight ratio 4 k w_max^2 / ((m_q + m_l) g) below "
     f"{_fmt_num(MIN_THRUST_TO_WEIGHT)} (below 1: the vehicle cannot hover)",
     _warn_thrust_to_weight),
    (f"`environment.wind.turbulence` with a mean wind (the airspeed at rest) below "
     f"{_fmt_num(FROZEN_TURBULENCE_SPEEDS)} x sigma_u: the Dryden form, a frozen field swept "
     f"past at V, needs sigma_u / V below {_fmt_num(1.0 / FROZEN_TURBULENCE_SPEEDS)} (the "
     f"filters use V = the speed through the mean wind and gusts, at least 1 m/s: a mean wind "
     f"below 1 m/s is warned too)",
     _warn_frozen_turbulence),
)
