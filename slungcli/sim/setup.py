"""What a run needs before its first step: step and sample counts, the reference table for the
kernel, the initial state, the hover stability check (`_Setup`).
"""

from __future__ import annotations

import json
import math
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from slungcli import __version__
from slungcli.log.record import EXTREME_FIELDS, FEATURES, Event, RunRecord
from slungcli.mission import HoverReference, Mission, MissionError, WaypointsReference
from slungcli.mission.checks_rates import visual_stride
from slungcli.sim import kernel
from slungcli.sim.events import _EventMessages
from slungcli.sim.flight import (
    FP_HYBRID,
    FP_ROTORS,
    FP_SENSORS,
    FP_WINCH,
    FP_WIND,
    L_CONTACT,
    L_DISTANCE,
    L_ENERGY_LOST,
    L_MEAS_ATTITUDE,
    L_MEAS_DIRECTION,
    L_MEAS_POSITION,
    L_MEAS_RATE,
    L_MEAS_VELOCITY,
    L_PHASE,
    L_QUAD_POSITION,
    L_QUAD_VELOCITY,
    L_SATURATED,
    L_SATURATED_S,
    L_SLACK_S,
    L_SLACK_STARTS,
    L_SNAP_IMPULSE_MAX,
    L_SPEED,
    L_SPEED_CMD,
    L_SPEED_MAX,
    L_TAUT,
    L_THRUST,
    L_TORQUE,
    L_WINCH_COMMAND,
    L_WINCH_LENGTH,
    L_WINCH_RATE,
    L_WINCH_SATURATED,
    L_WIND_LOAD,
    L_WIND_QUAD,
)
from slungcli.sim.model import (
    initial_state_vector,
    parameters,
    quad_position,
    quad_velocity,
    swing_angle_deg,
    tilt_deg,
)
from slungcli.sim.rk4 import MODE_TABLE, MODE_WAYPOINTS, T_ARRIVAL, T_SPEED, T_STOP_ABOVE


def log_stride(mission: Mission) -> int:
    """Integration steps per logged sample; the log rate must divide the step rate."""
    ratio = 1.0 / (mission.sim.dt_s * mission.sim.log_rate_hz)
    stride = round(ratio)
    if stride < 1 or abs(ratio - stride) > 1e-6 * ratio:
        raise MissionError(mission.source, "sim.log_rate_hz",
                           f"1 / (dt_s * log_rate_hz) must be a whole number of steps, got "
                           f"{ratio:.6g} (dt {mission.sim.dt_s:g} s, "
                           f"{mission.sim.log_rate_hz:g} Hz)")
    return stride


def n_steps_of(mission: Mission) -> int:
    """Whole steps in the duration (a final part step is not taken)."""
    return math.floor(mission.sim.duration_s / mission.sim.dt_s + 1e-9)


def _reference_setup(mission: Mission):
    """The reference for the kernel (mode and, except for a path, the whole table), the phase
    names, the path (for the scene) and its marks, the planned trajectory (None unless a path).

    A path's table (one row per step) is made chunk by chunk (`_table_rows`), so that its memory
    does not grow with the flight time. A shaped timing's swing mode is resolved first."""
    from slungcli.sim.shaped_mode import resolved

    ref = resolved(mission, _check_hover).reference
    if isinstance(ref, HoverReference):
        table = np.zeros((1, 9))
        table[0, :3] = ref.position_m
        return MODE_TABLE, table, ("hover",), table[:, :3].copy(), table[:, :3].copy(), None
    if isinstance(ref, WaypointsReference):
        table = np.zeros((len(ref.waypoints_m), 9))
        table[:, :3] = ref.waypoints_m
        names = (*tuple(f"waypoint {k + 1}" for k in range(len(ref.waypoints_m))), "hover")
        path = np.vstack([np.asarray(mission.initial_state.load_position_m), table[:, :3]])
        return MODE_WAYPOINTS, table, names, path, table[:, :3].copy(), None
    traj = _planned(ref, mission.vehicle)
    n_path = max(2, min(400, int(traj.length_s_m * 10) + 2))
    path_pts, _, _ = traj.geometry(np.linspace(0.0, traj.length_s_m, n_path))
    marks = np.vstack([traj.start_m, traj.safety_points_m, traj.final_m])
    return MODE_TABLE, None, ("tracking", "hover"), path_pts, marks, traj


# A sweep flies one path many times (the vehicle, the gains, the wind varied): its plan is made
# once. plan_path reads the reference alone (as _PATH_ROWS below assumes too), and a smooth
# timing's minimum-jerk search costs ~4 ms of a run. Keyed by the reference's repr (its exact
# floats); the last PLANS plans are kept. A Trajectory is frozen and its users make new arrays.
PLANS = 16
_PLANS: OrderedDict[str, object] = OrderedDict()


def _planned(ref, vehicle):
    from slungcli.planning.path import plan_path

    def plan():
        traj = plan_path(ref, vehicle)
        for part in (traj, traj.spline):  # shared by the runs: read-only, so none can alter it
            for value in vars(part).values():
                if isinstance(value, np.ndarray):
                    value.flags.writeable = False
        return traj

    return _kept(_PLANS, PLANS, repr(ref), plan)


def _kept(cache: OrderedDict, limit: int, key, make):
    """cache[key], made by make() when absent; the `limit` most recently used entries kept."""
    value = cache.get(key)
    if value is None:
        value = make()
        cache[key] = value
        while len(cache) > limit:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return value


def reference_table(mission: Mission, n_steps: int):
    """(mode, table, trajectory): the kernel's reference for steps 0..n_steps in one table (the
    whole table of a path, which `_Setup.table_rows` makes chunk by chunk instead)."""
    mode, table, _, _, _, traj = _reference_setup(mission)
    if traj is not None:
        t = np.arange(n_steps + 1) * mission.sim.dt_s
        p, v, a = traj.evaluate(t)
        table = np.ascontiguousarray(np.column_stack([p, v, a]))
    return mode, table, traj


class _Setup:
    """Everything a run needs before its first step (shared by run_loop and run_loop_to_file)."""

    def __init__(self, mission: Mission, extra_events: tuple[Event, ...] = ()) -> None:
        sim = mission.sim
        self.mission = mission
        self.stride = log_stride(mission)
        self.visual_stride = visual_stride(sim.log_rate_hz, sim.visual_rate_hz)
        self.n_steps = n_steps_of(mission)
        self.dt = sim.dt_s
        self.p = parameters(mission.vehicle, mission.controller).vector
        self.cable_length_m = mission.vehicle.cable_length_m
        ini = mission.initial_state
        self.x, w_along_r = initial_state_vector(
            ini.load_position_m, ini.load_velocity_mps, ini.cable_direction,
            ini.cable_angular_velocity_radps, ini.attitude, ini.body_rate_radps)
        self.warnings: list[str] = []
        self.events: list[Event] = list(extra_events)  # at t = 0, before the run's own
        self.stability = _hover_stability(mission, self.warnings, self.events)
        if abs(w_along_r) > 1e-12:
            w = self.x[9:12]
            msg = (f"initial cable angular velocity had a component {w_along_r:.4g} rad/s along "
                   f"the cable, which has no physical meaning: projected out, w = "
                   f"[{w[0]:.4g}, {w[1]:.4g}, {w[2]:.4g}] rad/s")
            self.warnings.append(msg)
            self.events.append(Event(0.0, "warning", msg, "initial_state"))
        (self.mode, self.table, self.phase_names, self.path_pts, self.marks,
         self.traj) = _reference_setup(mission)
        from slungcli.sim.shaped_mode import resolved

        self.planned_reference = resolved(mission, _check_hover).reference
        self.delivery = getattr(mission.reference, "delivery", None) is not None
        if self.delivery:
            from slungcli.sim.delivery import PHASE_NAMES

            self.phase_names = PHASE_NAMES
        if self.traj is not None and self.traj.duration_s > sim.duration_s:
            # a verdict on a path cut short would measure the error against a reference that
            # stopped, not against the goal: said before flying, and stored in the log
            msg = (f"sim.duration_s = {sim.duration_s:g} s ends before the path does "
                   f"({self.traj.duration_s:.2f} s): the load does not reach reference.final_m, "
                   f"and reference.completed will be false")
            self.warnings.append(msg)
            self.events.append(Event(0.0, "warning", msg, "reference"))
        from slungcli.sim.first_command import first_command_warning

        msg = first_command_warning(mission, self.traj)
        if msg is not None:  # a step the loop cannot fly: said before it diverges
            self.warnings.append(msg)
            self.events.append(Event(0.0, "warning", msg, "command"))
        self.tolerances = np.zeros(3)
        if isinstance(mission.reference, WaypointsReference):
            self.tolerances[T_ARRIVAL] = mission.reference.arrival_tolerance_m
            self.tolerances[T_SPEED] = mission.reference.speed_tolerance_mps
        self.tolerances[T_STOP_ABOVE] = 0.0 if sim.allow_load_above else 1.0
        self.messages = _EventMessages(self)
        from slungcli.sim.flight_setup import FlightInputs, flight_on

        # the real-flight inputs (issue 10), None for the paper's model
        self.flight = FlightInputs(mission, self.x) if flight_on(mission) else None

    def table_rows(self, start: int, end: int) -> np.ndarray:
        """The kernel's reference table for steps start..end-1, row 0 = step start (not to be
        written to: a path's rows are shared by the runs that fly the same path)."""
        if self.traj is None:
            return self.table
        # keyed by the planned reference (a shaped timing's resolved mode included)
        key = (self.planned_reference, self.dt, start, end)
        return _kept(_PATH_ROWS, PATH_ROWS_CHUNKS, key,
                     lambda: _path_rows(self.traj, self.dt, start, end))

    def metadata(self, status: str, simulated_s: float, warnings: tuple[str, ...] = ()
                 ) -> dict[str, str]:
        """The `slung.run` metadata record. `warnings`: every warning of the run, a JSON list
        of strings, the mission's own (`Mission.warnings`) first, then the run's
        (`SimResult.warnings`): what `slung sim` prints and `slung.Run.warnings` holds."""
        mission, sim = self.mission, self.mission.sim
        return {
            "warnings": json.dumps([*mission.warnings, *warnings]),
            "slung_version": __version__,
            "mission_name": mission.name,
            "mission_sha256": mission.digest(),
            "integrator": sim.integrator,
            # float(): a derived duration may be a numpy float, whose repr is not a number
            "dt_s": repr(float(self.dt)),
            "log_rate_hz": repr(float(sim.log_rate_hz)),
            "visual_rate_hz": repr(float(sim.log_rate_hz) / self.visual_stride),
            "duration_s": repr(float(sim.duration_s)),
            "simulated_s": repr(float(simulated_s)),
            "seed": str(sim.seed),
            "status": status,
            "reference_kind": mission.reference.kind,
            **self.stability,
            **self._shaper_metadata(),
        }

    def _shaper_metadata(self) -> dict[str, str]:
        """A shaped timing's shaper (issue 18): which, for what mode, the mode from where."""
        sh = None if self.traj is None else self.traj.shaper
        if sh is None:
            return {}
        return {"shaper": sh.name, "shaper_frequency_radps": repr(float(sh.frequency_radps)),
                "shaper_damping_ratio": repr(float(sh.damping_ratio)),
                "shaper_source": self.traj.shaper_source,
                "shaper_times_s": json.dumps([float(t) for t in sh.times_s]),
                "shaper_amplitudes": json.dumps([float(a) for a in sh.amplitudes])}

    def record(self, k0: int, log_x: np.ndarray, log_u: np.ndarray, log_ref: np.ndarray,
               log_phase: np.ndarray, log_tension: np.ndarray, log_extremes: np.ndarray,
               log_flight: np.ndarray | None = None, events: tuple[Event, ...] = (),
               metadata: dict | None = None, mission_yaml: str = "") -> RunRecord:
        """The RunRecord of samples k0, k0 + 1, ... (every value elementwise: a record made
        piece by piece has the same numbers as one made at once)."""
        n = log_x.shape[0]
        # in whole nanoseconds, as the log keeps time (so a log gives back these very times)
        time_s = np.rint(np.arange(k0, k0 + n) * (self.stride * self.dt * 1e9)) / 1e9
        if self.traj is not None:
            log_phase = (time_s >= self.traj.duration_s).astype(np.int64)
        l = self.cable_length_m
        flight = {} if log_flight is None else self._flight_fields(log_flight)
        if "winch_length_m" in flight and self.delivery:  # issue 19: the delivery's phases
            log_phase = log_flight[:, L_PHASE].astype(np.int64)
        if "cable_taut" in flight or "winch_length_m" in flight:
            # the quadrotor's own position (the cable slack, or of varying length)
            quad = (log_flight[:, L_QUAD_POSITION], log_flight[:, L_QUAD_VELOCITY])
        else:
            quad = (quad_position(log_x, l), quad_velocity(log_x, l))
        return RunRecord(
            time_s=time_s,
            load_position_m=log_x[:, 0:3], load_velocity_mps=log_x[:, 3:6],
            load_position_error_m=log_x[:, 0:3] - log_ref[:, 0:3],
            cable_direction=log_x[:, 6:9], cable_angular_velocity_radps=log_x[:, 9:12],
            swing_angle_deg=swing_angle_deg(log_x[:, 6:9], kernel.acos_deg),
            tension_n=log_tension,
            quad_position_m=np.ascontiguousarray(quad[0]),
            quad_velocity_mps=np.ascontiguousarray(quad[1]),
            quad_orientation=log_x[:, 12:16], body_rate_radps=log_x[:, 16:19],
            tilt_deg=tilt_deg(log_x[:, 12:16], kernel.acos_deg),
            force_n=log_u[:, 0:3], saturated_force_n=log_u[:, 3:6], thrust_n=log_u[:, 6],
            torque_nm=log_u[:, 7:10],
            reference_position_m=log_ref[:, 0:3], reference_velocity_mps=log_ref[:, 3:6],
            reference_acceleration_mps2=log_ref[:, 6:9],
            phase_index=np.asarray(log_phase, dtype=np.int64), phase_names=self.phase_names,
            events=events, metadata=metadata or {}, mission_yaml=mission_yaml,
            mission_json=self.mission.to_json(), cable_length_m=l,
            reference_path_m=self.path_pts, waypoints_m=self.marks,
            **{name: np.ascontiguousarray(log_extremes[:, k])
               for k, name in enumerate(EXTREME_FIELDS)},
            **flight,
        )

    def features(self) -> tuple[str, ...]:
        """The real-flight features of the run's log (record.FEATURES order)."""
        if self.flight is None:
            return ()
        fp = self.flight.fp
        on = {"hybrid_cable": fp[FP_HYBRID], "motors": fp[FP_ROTORS], "wind": fp[FP_WIND],
              "measured": fp[FP_SENSORS], "winch": fp[FP_WINCH]}
        return tuple(name for name in FEATURES if on[name])

    def _flight_fields(self, f: np.ndarray) -> dict[str, np.ndarray]:
        """The RunRecord fields of the features the mission has (the others stay empty)."""
        fp, out = self.flight.fp, {}

        def col(c) -> np.ndarray:
            return np.ascontiguousarray(f[:, c])

        if fp[FP_HYBRID]:
            out.update(cable_taut=col(L_TAUT), cable_distance_m=col(L_DISTANCE),
                       cable_slack_s=col(L_SLACK_S), cable_slack_starts=col(L_SLACK_STARTS),
                       cable_snap_impulse_max_ns=col(L_SNAP_IMPULSE_MAX),
                       cable_energy_lost_j=col(L_ENERGY_LOST))
        if fp[FP_ROTORS]:
            out.update(motor_speed_command_radps=col(L_SPEED_CMD), motor_speed_radps=col(L_SPEED),
                       motor_saturated=col(L_SATURATED), motor_saturated_s=col(L_SATURATED_S),
                       motor_speed_max_radps=col(L_SPEED_MAX), rotor_thrust_n=col(L_THRUST),
                       rotor_torque_nm=col(L_TORQUE))
        if fp[FP_WIND]:
            out.update(wind_at_quad_mps=col(L_WIND_QUAD), wind_at_load_mps=col(L_WIND_LOAD))
        if fp[FP_WINCH]:
            out.update(winch_length_m=col(L_WINCH_LENGTH), winch_rate_mps=col(L_WINCH_RATE),
                       winch_command_mps=col(L_WINCH_COMMAND),
                       winch_saturated=col(L_WINCH_SATURATED), load_contact=col(L_CONTACT))
        if fp[FP_SENSORS]:
            out.update(measured_load_position_m=col(L_MEAS_POSITION),
                       measured_load_velocity_mps=col(L_MEAS_VELOCITY),
                       measured_cable_direction=col(L_MEAS_DIRECTION),
                       measured_attitude=col(L_MEAS_ATTITUDE),
                       measured_body_rate_radps=col(L_MEAS_RATE))
        return out


def _hover_stability(mission: Mission, warnings: list[str], events: list[Event]
                     ) -> dict[str, str]:
    """The linear stability at hover (stability.check_hover) as `slung.run` metadata, and the
    warning, first of all and at t = 0, when the closed loop is unstable there."""
    report = _check_hover(mission)
    if not report.stable:
        msg = (f"the closed loop is unstable at hover (largest eigenvalue real part "
               f"{report.max_real_part:+.3g} 1/s): run `slung check` for the modes")
        warnings.append(msg)
        events.append(Event(0.0, "warning", msg, "stability"))
    return {
        "stability_stable": "true" if report.stable else "false",
        "stability_max_real_part_1ps": repr(float(report.max_real_part)),
        "stability_swing_frequency_radps": repr(float(report.swing_mode.frequency_radps)),
        "stability_swing_damping_ratio": repr(float(report.swing_mode.damping_ratio)),
    }


# A Monte Carlo sweep flies one vehicle and controller many times, with other seeds (the
# turbulence, the sensor noise) or other criteria: its hover check is the same each time, and
# with rotors, a controller rate or a sensor delay it costs ~5-10 ms of a run (the linearised
# loop and its period map). Inside `reusing_hover_checks()` (a sweep's batch of runs) a report
# is kept and given again for the same key: the resolved mission's JSON (floats by repr: -0.0
# and 0.0 stay apart, so it is the report of these exact numbers) without what the check does
# not read: sim.seed, sim.duration_s, the criteria, the name and the description. The last
# STABILITY_REPORTS reports are kept (a few kB each). Elsewhere (slung sim, check) every run
# checks anew.
STABILITY_REPORTS = 32
_STABILITY: OrderedDict[str, object] = OrderedDict()
_REUSE = [False]


@contextmanager
def reusing_hover_checks() -> Iterator[None]:
    """Runs inside reuse the hover check of an earlier run with the same key (see above)."""
    before = _REUSE[0]
    _REUSE[0] = True
    try:
        yield
    finally:
        _REUSE[0] = before


def _check_hover(mission: Mission):
    from slungcli.sim import stability

    if not _REUSE[0]:
        return stability.check_hover(mission)
    data = mission.to_dict()
    for name in ("criteria", "name", "description"):
        data.pop(name, None)
    data["sim"] = {k: v for k, v in data["sim"].items() if k not in ("seed", "duration_s")}
    return _kept(_STABILITY, STABILITY_REPORTS, json.dumps(data, default=repr),
                 lambda: stability.check_hover(mission))


# A sweep flies one path many times: the rows of the last chunks made are kept (least recently
# used first out), so that its runs do not evaluate the same path again (~30 ms of a scenario-3
# run). The path is a function of the reference alone (`plan_path`), so the frozen reference,
# dt and the step range name the rows exactly. At most PATH_ROWS_CHUNKS chunks: ~23 MB.
PATH_ROWS_CHUNKS = 16
_PATH_ROWS: OrderedDict[tuple, np.ndarray] = OrderedDict()


def _path_rows(traj, dt: float, start: int, end: int) -> np.ndarray:
    t = np.arange(start, max(end, start + 1)) * dt
    # From the path's end on, the reference holds the final point at rest: every such row is
    # the same function of the same clipped values (Trajectory.evaluate is elementwise), so one
    # row is evaluated and repeated (a quarter of scenario 3's steps, ~10 ms).
    moving = int(np.searchsorted(t, traj.duration_s, side="left"))
    table = np.empty((t.shape[0], 9))
    for rows, times in ((slice(0, moving), t[:moving]),
                        (slice(moving, None), t[moving : moving + 1])):
        if times.shape[0]:
            p, v, a = traj.evaluate(times)
            table[rows, 0:3], table[rows, 3:6], table[rows, 6:9] = p, v, a
    return table
