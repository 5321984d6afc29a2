"""The reference integrator (`sim.integrator: dop853`): the RK4 run's system, integrated exactly.

The system is the one a digital controller flies and the RK4 run integrates: at the start of each
control period (the mission's dt_s) the controller is evaluated from the state there and its
thrust and torque are held until the next update; waypoint switching, the slack, tilt and
load-above events, the divergence checks and the logged samples happen at the updates: the
reference runs the RK4 loop itself (`rk4.rk4_run`, the Python twin of the C kernel) with its
`step` argument set to `HeldStepper.held_dop853_step`, so only the integration between updates
differs, and the loop is written once. With the control held
the plant is a smooth ODE over each period, integrated here with the 8th-order Dormand-Prince
formulas (scipy's DOP853 tableau) in equal substeps per period, as many as its embedded error
estimate needs for the tolerances (one 1 ms substep meets 1e-12 on the paper's scenarios). So
RK4's difference from this reference is RK4's own truncation error alone (tests/test_dop853.py:
< 1e-6 m on scenario 3, and halving the substep changes the reference by < 1e-9 m).

A controller evaluated continuously is a different system: `continuous_control_run` integrates
that one, for measuring what the zero-order hold itself does (it is O(dt), 1.05 mm on scenario 3
at 1 ms: `python -m slungcli.sim.dop853`).

scipy's solve_ivp would restart at every update (the control jumps there) and costs about 1 ms a
period in overhead; the stepper below calls the C plant through ctypes with its buffers' pointers
made once (kernel._LIB, the library kernel.py loaded), about 35 us a period; the Python loop
around it (rk4_run, with the Python controller) about as much again: 15 s for scenario 3's
240,280 periods on an idle core.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable

import numpy as np

from slungcli.sim import kernel
from slungcli.sim.control import N_CONTROL
from slungcli.sim.flight import N_FLIGHT_STATE
from slungcli.sim.model import N_STATE, normalise_constraints
from slungcli.sim.rk4 import (
    C_EVENTS,
    C_LOGGED,
    C_STATUS,
    C_STEP,
    ST_RUNNING,
    T_ARRIVAL,
    T_SPEED,
    T_STOP_ABOVE,
    loop_buffers,
    rk4_run,
)

# scipy's DOP853 error norm is an RMS over the 19 states of error / (atol + rtol |x|)
RTOL, ATOL = 1e-12, 1e-12
# a period is split into at most this many substeps (a diverging state makes the error estimate
# non-finite; the step is then taken and the divergence check after it stops the run)
MAX_SUBSTEPS = 1024

_double_p = ctypes.POINTER(ctypes.c_double)


def _ptr(a: np.ndarray):
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_double_p)


class HeldStepper:
    """The plant over one control period with thrust and torque held: DOP853 in n equal substeps,
    n doubled until every substep's error estimate meets the tolerances (and halved again, down to
    min_substeps, after a period that met them by a wide margin)."""

    def __init__(self, p: np.ndarray, rtol: float = RTOL, atol: float = ATOL,
                 min_substeps: int = 1, fp: np.ndarray | None = None) -> None:
        """fp: the real flight's parameters (sim/flight.py): the stepper then integrates
        `flight_derivative` on the N_FLIGHT_STATE vector (`held_flight_step`)."""
        from scipy.integrate import DOP853

        self.rtol, self.atol = rtol, atol
        self.min_substeps = max(1, int(min_substeps))
        self.substeps = self.min_substeps
        self.max_substeps_used = self.substeps
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        n_stages = DOP853.n_stages  # 12 for the 8th-order solution, a 13th for the error
        self._n_stages = n_stages
        self._tableau = (DOP853.A[:n_stages, :n_stages], DOP853.B, DOP853.E5, DOP853.E3)
        self._h = math.nan
        self.fp = None
        n_state = N_STATE if fp is None else N_FLIGHT_STATE
        self.n_state = n_state
        # rows: the substep's start y, then the stage derivatives k_0..k_12; every combination
        # of them is one product with a coefficient row [1, h a_s0, h a_s1, ...] (numpy calls on
        # 19 numbers cost their overhead, not their arithmetic: one call per stage)
        self._rows = np.zeros((n_stages + 2, n_state))
        self._heads = [self._rows[:s + 1] for s in range(n_stages + 2)]
        self._stage = np.zeros(n_state)
        self._y_new = np.zeros(n_state)
        self._scale = np.zeros(n_state)
        self._err = np.zeros((2, n_state))
        lib = getattr(kernel, "_LIB", None)
        self._compiled = lib is not None
        if fp is not None:
            self._flight_plant(lib, np.ascontiguousarray(fp, dtype=np.float64))
        elif lib is not None:
            # the compiled plant, its buffers' addresses taken once (7 us a call through
            # kernel.plant_derivative, 1.2 us so)
            plant = lib.slung_plant_derivative
            pp = _ptr(self.p)
            start_p, stage_p, new_p = _ptr(self._rows[0]), _ptr(self._stage), _ptr(self._y_new)
            out_p = [_ptr(self._rows[1 + s]) for s in range(n_stages + 1)]
            inputs = [start_p] + [stage_p] * (n_stages - 1) + [new_p]

            def f(s: int, thrust_n, tx, ty, tz) -> None:  # ctypes.c_double each
                plant(inputs[s], thrust_n, tx, ty, tz, pp, out_p[s])
        else:
            from slungcli.sim.model import plant_derivative

            inputs_a = ([self._rows[0]] + [self._stage] * (n_stages - 1) + [self._y_new])

            def f(s: int, thrust_n: float, tx: float, ty: float, tz: float) -> None:
                plant_derivative(inputs_a[s], thrust_n, tx, ty, tz, self.p, self._rows[1 + s])

        if fp is None:
            self._f = f

    def _flight_plant(self, lib, fp: np.ndarray) -> None:
        """The stage function of the real flight: flight_derivative with the held inputs of
        `held_flight_step` (control, rotor commands, wind, slack), compiled when built."""
        n_stages = self._n_stages
        self.fp = fp
        self._u, self._speed_cmd, self._wind = np.zeros(N_CONTROL), np.zeros(4), np.zeros(6)
        self._slack = 0
        inputs_a = ([self._rows[0]] + [self._stage] * (n_stages - 1) + [self._y_new])
        if lib is not None:
            plant = lib.slung_flight_derivative
            pp, fpp = _ptr(self.p), _ptr(fp)
            up, sp, wp = _ptr(self._u), _ptr(self._speed_cmd), _ptr(self._wind)
            in_p = [_ptr(a) for a in inputs_a]
            out_p = [_ptr(self._rows[1 + s]) for s in range(n_stages + 1)]

            def f(s: int, *_held) -> None:
                plant(in_p[s], up, sp, wp, self._slack, pp, fpp, out_p[s])
        else:
            from slungcli.sim.winch import any_flight_derivative

            def f(s: int, *_held) -> None:
                any_flight_derivative(inputs_a[s], self._u, self._speed_cmd, self._wind,
                                  self._slack, self.p, fp, self._rows[1 + s])

        self._f = f

    def held_flight_step(self, x: np.ndarray, u: np.ndarray, speed_cmd: np.ndarray,
                         wind: np.ndarray, slack: int, p: np.ndarray, fp: np.ndarray,
                         period_s: float) -> None:
        """`rk4.rk4_run`'s flight step (`rk4.FlightStep`): the period with the inputs held (the
        loop restores the constraints and handles a snap after it)."""
        self._u[:], self._speed_cmd[:], self._wind[:] = u, speed_cmd, wind
        self._slack = int(slack)
        self.advance(x, self._u, period_s)

    def _coefficients(self, h: float) -> None:
        a, b, e5, e3 = self._tableau
        n = self._n_stages
        rows = np.zeros((n + 1, n + 2))
        rows[:, 0] = 1.0
        rows[:n, 1:n + 1] = h * a
        rows[n, 1:n + 1] = h * b
        self._stage_coef = [np.ascontiguousarray(rows[s, :s + 1]) for s in range(n)]
        self._new_coef = np.ascontiguousarray(rows[n, :n + 1])
        err = np.zeros((2, n + 2))
        err[0, 1:], err[1, 1:] = h * e5, h * e3
        self._err_coef = err
        self._h = h

    def _substep(self, thrust_n, tx, ty, tz) -> float:
        """One DOP853 step of size h from rows[0] into y_new; returns scipy's error norm."""
        f, heads, coef, stage = self._f, self._heads, self._stage_coef, self._stage
        f(0, thrust_n, tx, ty, tz)
        for s in range(1, self._n_stages):
            np.dot(coef[s], heads[s], out=stage)
            f(s, thrust_n, tx, ty, tz)
        np.dot(self._new_coef, heads[self._n_stages], out=self._y_new)
        f(self._n_stages, thrust_n, tx, ty, tz)
        # scipy.integrate.DOP853's estimate (Hairer's 5th/3rd-order combination), h included,
        # with the scale atol + rtol |y| of the period's start
        err = self._err
        np.dot(self._err_coef, self._rows, out=err)
        err /= self._scale
        e5 = float(np.dot(err[0], err[0]))
        e3 = float(np.dot(err[1], err[1]))
        denom = e5 + 0.01 * e3
        if denom == 0.0:
            return 0.0
        return e5 / math.sqrt(denom * self.n_state)

    def advance(self, x: np.ndarray, u: np.ndarray, period_s: float) -> None:
        """x (in place) at the end of a period of period_s with u's thrust and torque held."""
        thrust_n, tx, ty, tz = float(u[6]), float(u[7]), float(u[8]), float(u[9])
        if self._compiled and self.fp is None:
            # converted once for the period's 13+ calls (ctypes converts a float at each call)
            thrust_n, tx, ty, tz = (ctypes.c_double(v) for v in (thrust_n, tx, ty, tz))
        np.abs(x, out=self._scale)
        self._scale *= self.rtol
        self._scale += self.atol
        start = self._rows[0]
        n = self.substeps
        while True:
            h = period_s / n
            if h != self._h:
                self._coefficients(h)
            start[:] = x
            worst = 0.0
            for _ in range(n):
                error = self._substep(thrust_n, tx, ty, tz)
                if not error <= 1.0:  # also when it is NaN
                    worst = math.inf
                    break
                worst = max(worst, error)
                start[:] = self._y_new
            if worst <= 1.0 or n >= MAX_SUBSTEPS:
                break
            n *= 2
        if worst == math.inf:
            # n reached MAX_SUBSTEPS on a blown-up state: take the period anyway, in n substeps,
            # so that the divergence check after it sees the non-finite state
            start[:] = x
            for _ in range(n):
                self._substep(thrust_n, tx, ty, tz)
                start[:] = self._y_new
        x[:] = start
        self.max_substeps_used = max(self.max_substeps_used, n)
        # error ~ h^8: half the substeps multiplies it by 256; go back when that still fits
        self.substeps = max(self.min_substeps, n // 2) if worst < 1.0 / 512.0 else n

    def held_dop853_step(self, x: np.ndarray, u: np.ndarray, p: np.ndarray,
                         period_s: float) -> None:
        """`rk4.rk4_run`'s step (`rk4.Step`): `advance`, then the constraints restored as after an
        RK4 step. p is the stepper's own (its address is held by the compiled plant)."""
        self.advance(x, u, period_s)
        # on Python floats (the same IEEE arithmetic as numpy's scalars, 3x faster to index)
        xs = x.tolist()
        normalise_constraints(xs)
        x[:] = xs


def _control_function(lib, x: np.ndarray, ref: np.ndarray, p: np.ndarray, u: np.ndarray
                      ) -> Callable[[], None]:
    """control(x, ref, p, u) with these buffers (compiled, pointers made once, when built)."""
    if lib is None:
        from slungcli.sim.control import control as python_control

        return lambda: python_control(x, ref, p, u)
    c = lib.slung_control
    xp, rp, pp, up = _ptr(x), _ptr(ref), _ptr(p), _ptr(u)
    return lambda: c(xp, rp, pp, up)


def run_dop853(x0: np.ndarray, p: np.ndarray, dt: float, n_steps: int, stride: int, mode: int,
               table: np.ndarray, tolerances: np.ndarray, n_log: int,
               progress: Callable[[float], None] | None = None, chunk_steps: int = 2000,
               rtol: float = RTOL, atol: float = ATOL, min_substeps: int = 1,
               flight=None) -> tuple:
    """The whole run with the reference integrator; returns what the RK4 loop gives
    (`closed_loop._run_chunks`): (log_x, log_u, log_ref, log_phase, log_tension, log_extremes,
    kernel_events, status_code, last_step), and with `flight` (a `flight_setup.FlightInputs`:
    the real flight) the per-sample flight log after log_extremes."""
    (log_x, log_u, log_ref, log_phase, log_tension, log_extremes, events,
     carry) = loop_buffers(n_log)
    x = np.ascontiguousarray(x0 if flight is None else flight.x, dtype=np.float64).copy()
    p = np.ascontiguousarray(p, dtype=np.float64)
    # the RK4 run's loop (rk4.rk4_run: waypoints, control, events, extremes, log, divergence
    # checks), each period integrated by the DOP853 stepper instead of rk4_step
    stepper = HeldStepper(p, rtol, atol, min_substeps,
                          fp=None if flight is None else flight.fp)
    whole = None
    if flight is not None:
        # the whole run's inputs at once (rows = steps and updates from 0: this loop, unlike
        # the RK4 run's, is not renumbered per chunk)
        whole = flight.chunk(0, n_steps + 1, n_log)
        whole.step = stepper.held_flight_step
    start = 0
    while start <= n_steps:
        end = min(start + chunk_steps, n_steps + 1)
        rk4_run(x, p, dt, start, end, n_steps, stride, mode, table, tolerances, carry, log_x,
                log_u, log_ref, log_phase, log_tension, log_extremes, events,
                step=stepper.held_dop853_step, flight=whole)
        if carry[C_STATUS] != ST_RUNNING:
            break
        if progress is not None:
            progress(min(1.0, end / (n_steps + 1)))
        start = end
    n = int(carry[C_LOGGED])
    out = (log_x[:n], log_u[:n], log_ref[:n], log_phase[:n], log_tension[:n],
           log_extremes[:n])
    if whole is not None:
        out = (*out, whole.log_flight[:n])
    return (*out, events[: int(carry[C_EVENTS])].copy(), int(carry[C_STATUS]),
            int(carry[C_STEP]))


def run_mission(mission, rtol: float = RTOL, atol: float = ATOL, min_substeps: int = 1,
                chunk_steps: int = 2000) -> tuple:
    """`run_dop853` on a mission, set up as `closed_loop.run_loop` sets it up (for measurements and
    tests that need the integrator's options or its log_extremes)."""
    from slungcli.mission import WaypointsReference
    from slungcli.sim.model import initial_state_vector, parameters
    from slungcli.sim.setup import log_stride, n_steps_of, reference_table

    stride = log_stride(mission)
    n_steps = n_steps_of(mission)
    p = parameters(mission.vehicle, mission.controller).vector
    ini = mission.initial_state
    x, _ = initial_state_vector(ini.load_position_m, ini.load_velocity_mps, ini.cable_direction,
                                ini.cable_angular_velocity_radps, ini.attitude,
                                ini.body_rate_radps)
    mode, table, _ = reference_table(mission, n_steps)
    tolerances = np.zeros(3)
    if isinstance(mission.reference, WaypointsReference):
        tolerances[T_ARRIVAL] = mission.reference.arrival_tolerance_m
        tolerances[T_SPEED] = mission.reference.speed_tolerance_mps
    tolerances[T_STOP_ABOVE] = 0.0 if mission.sim.allow_load_above else 1.0
    return run_dop853(x, p, mission.sim.dt_s, n_steps, stride, mode, table, tolerances,
                      n_steps // stride + 1, None, chunk_steps, rtol, atol, min_substeps)


# ---------------------------------------------------------------------------------------------
# The controller evaluated continuously: a different system, for measuring the hold's effect


def continuous_control_run(mission, step_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Times and load positions at the log samples of the mission flown with the controller
    evaluated continuously (at every stage of a fixed-step DOP853, step_s, default the mission's
    dt_s; it must divide the log period), hover and path missions only (waypoint switching is a
    discontinuity the fixed step would not resolve). No events or divergence checks: a
    measurement, not a run."""
    from scipy.integrate import DOP853

    from slungcli.mission import WaypointsReference
    from slungcli.sim.model import initial_state_vector, parameters
    from slungcli.sim.setup import log_stride, n_steps_of, reference_table

    if isinstance(mission.reference, WaypointsReference):
        raise ValueError("continuous_control_run: hover and path missions only")
    dt = mission.sim.dt_s
    stride = log_stride(mission)
    n_log = n_steps_of(mission) // stride + 1
    period_s = stride * dt
    h = dt if step_s is None else step_s
    per_sample = round(period_s / h)
    if per_sample < 1 or abs(per_sample * h - period_s) > 1e-9 * period_s:
        raise ValueError(f"step_s {h:g} s does not divide the log period {period_s:g} s")
    h = period_s / per_sample
    p = np.ascontiguousarray(parameters(mission.vehicle, mission.controller).vector)
    ini = mission.initial_state
    x, _ = initial_state_vector(ini.load_position_m, ini.load_velocity_mps, ini.cable_direction,
                                ini.cable_angular_velocity_radps, ini.attitude,
                                ini.body_rate_radps)
    _, table, traj = reference_table(mission, 0)
    n_stages = DOP853.n_stages
    a = DOP853.A[:n_stages, :n_stages] * h
    b = DOP853.B * h
    c = DOP853.C[:n_stages]
    lib = getattr(kernel, "_LIB", None)
    ks = np.zeros((n_stages, N_STATE))
    stage = np.zeros(N_STATE)
    ref = np.zeros(9)
    u = np.zeros(N_CONTROL)
    control = _control_function(lib, stage, ref, p, u)
    if lib is not None:
        plant, sp, pp = lib.slung_plant_derivative, _ptr(stage), _ptr(p)
        k_p = [_ptr(ks[s]) for s in range(n_stages)]

        def f(s: int) -> None:
            plant(sp, u[6], u[7], u[8], u[9], pp, k_p[s])
    else:
        from slungcli.sim.model import plant_derivative

        def f(s: int) -> None:
            plant_derivative(stage, u[6], u[7], u[8], u[9], p, ks[s])

    load_m = np.zeros((n_log, 3))
    load_m[0] = x[:3]
    chunk = 1000  # samples whose stage references are evaluated at once
    for k0 in range(0, n_log - 1, chunk):
        k1 = min(k0 + chunk, n_log - 1)
        steps = np.arange(k0 * per_sample, k1 * per_sample)
        if traj is None:
            refs = np.broadcast_to(table[0], (steps.shape[0], n_stages, 9))
        else:
            t = ((steps[:, None] + c[None, :]) * h).ravel()
            pr, vr, ar = traj.evaluate(t)
            refs = np.concatenate([pr, vr, ar], axis=1).reshape(steps.shape[0], n_stages, 9)
        for j in range(steps.shape[0]):
            for s in range(n_stages):
                np.dot(a[s, :s], ks[:s], out=stage)
                stage += x
                ref[:] = refs[j, s]
                control()
                f(s)
            x += b @ ks
            normalise_constraints(x)
            if (j + 1) % per_sample == 0:
                load_m[k0 + (j + 1) // per_sample] = x[:3]
    return np.arange(n_log) * period_s, load_m
