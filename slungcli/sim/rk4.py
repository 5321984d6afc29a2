"""The RK4 loop, the Python reference of the compiled kernel: `rk4_step`, `rk4_run` (chunks of
steps with logging, events and per-step extremes), the state checks, and the loop's codes.

RK4: fixed step dt, the controller evaluated once per step from the state at the step's start
and held over the step, as a digital controller would be; after each step |r| = |q| = 1 and
w . r = 0 are restored. `kernel.rk4_run` runs the C port of this loop (sim/_ckernel.c, built at
install) or, without it, this Python; the two are kept bit-identical by the tests. The reference
integrator (sim/dop853.py) runs this same Python loop with another `step` (DOP853 over each
period), so the loop exists twice only: here and in C.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from slungcli.sim.control import N_CONTROL, control
from slungcli.sim.delivery import winch_after_step, winch_control, winch_sample
from slungcli.sim.flight import (
    FP_CONTROL_EVERY,
    FP_GROUND,
    FP_GROUND_Z,
    FP_HYBRID,
    FP_ROTORS,
    FP_SENSORS,
    FP_TURBULENCE,
    FP_WINCH,
    L_DISTANCE,
    L_ENERGY_LOST,
    L_MEAS_ATTITUDE,
    L_MEAS_DIRECTION,
    L_MEAS_POSITION,
    L_MEAS_RATE,
    L_MEAS_VELOCITY,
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
    L_WIND_LOAD,
    L_WIND_QUAD,
    N_FLIGHT_STATE,
    W_COUNTDOWN,
    W_MEASURED,
    W_RING,
    W_SATURATED,
    W_SLACK,
    W_SNAP_ENERGY,
    W_SNAP_IMPULSE,
    W_SPEED_CMD,
    W_TURB_OUT,
    W_U,
    W_UPDATES,
)
from slungcli.sim.flight_plant import (
    line_of_slack,
    load_force,
    measure,
    quad_air_force,
    quad_slots_from_taut,
    snap_within_step,
    taut_tension_n,
    wrench,
)
from slungcli.sim.model import (
    N_STATE,
    P_L,
    RAD_TO_DEG,
    cable_tension_n,
    normalise_constraints,
    plant_derivative,
)
from slungcli.sim.winch import any_flight_derivative, winch_tension_n

MODE_TABLE, MODE_WAYPOINTS = 0, 1
# kernel event codes
EV_WAYPOINT, EV_SLACK_START, EV_SLACK_END, EV_INVERT_START, EV_INVERT_END = 1, 2, 3, 4, 5
EV_ABOVE_START, EV_ABOVE_END = 6, 7
EV_SNAP, EV_SNAP_ENERGY = 8, 9  # a snap: two rows at its step, the impulse (N s), the energy (J)
# status codes
ST_RUNNING, ST_NON_FINITE, ST_LOAD_ABOVE, ST_TOO_FAST = 0, 1, 2, 3
ST_CRASHED_LOAD, ST_CRASHED_QUAD = 4, 5  # a body at or below the ground (environment)
DIVERGENCE_REASONS = {
    ST_NON_FINITE: "the state became non-finite",
    ST_LOAD_ABOVE: "the load rose above the quadrotor (r3 > 0), outside the model's range",
    ST_TOO_FAST: "a speed exceeded 100 m/s, outside the model's range",
}
CRASH_BODIES = {ST_CRASHED_LOAD: "the load", ST_CRASHED_QUAD: "the quadrotor"}
MAX_SPEED_MPS = 100.0
MAX_EVENTS = 4096
# carry: persistent loop state between chunks
C_WAYPOINT, C_SLACK, C_INVERTED, C_LOGGED, C_EVENTS, C_STATUS, C_STEP, C_ABOVE = range(8)
# tolerances vector: arrival distance (m), arrival speed (m/s), stop when the load is above (0/1)
T_ARRIVAL, T_SPEED, T_STOP_ABOVE = range(3)
# log_extremes columns (issue 8 A.2; record.EXTREME_FIELDS has the same order)
(X_TENSION_MIN, X_TENSION_MAX, X_THRUST_MIN, X_THRUST_MAX, X_TORQUE_MAX, X_TILT_MAX, X_SWING_MAX,
 X_LOAD_SPEED_MAX, X_QUAD_SPEED_MAX) = range(9)
N_EXTREMES = 9


# step(x, u, p, dt): x advanced in place over one control period with u's thrust and torque held,
# the constraints restored after it (rk4_run's integration step; the C kernel has RK4 only)
Step = Callable[[np.ndarray, np.ndarray, np.ndarray, float], None]


def rk4_step(x: np.ndarray, u: np.ndarray, p: np.ndarray, dt: float, k1: np.ndarray,
             k2: np.ndarray, k3: np.ndarray, k4: np.ndarray, xt: np.ndarray) -> None:
    """One classical RK4 step of the plant with the control u held; x is updated in place."""
    T, tx, ty, tz = u[6], u[7], u[8], u[9]
    plant_derivative(x, T, tx, ty, tz, p, k1)
    for j in range(N_STATE):
        xt[j] = x[j] + 0.5 * dt * k1[j]
    plant_derivative(xt, T, tx, ty, tz, p, k2)
    for j in range(N_STATE):
        xt[j] = x[j] + 0.5 * dt * k2[j]
    plant_derivative(xt, T, tx, ty, tz, p, k3)
    for j in range(N_STATE):
        xt[j] = x[j] + dt * k3[j]
    plant_derivative(xt, T, tx, ty, tz, p, k4)
    for j in range(N_STATE):
        x[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    normalise_constraints(x)


def loop_buffers(n_log: int) -> tuple[np.ndarray, ...]:
    """Zeroed arrays for `rk4_run` (and its C twin) over n_log log rows: log_x, log_u, log_ref,
    log_phase, log_tension, log_extremes, then the events rows and the carry."""
    return (np.zeros((n_log, N_STATE)), np.zeros((n_log, N_CONTROL)), np.zeros((n_log, 9)),
            np.zeros(n_log, dtype=np.int64), np.zeros(n_log), np.zeros((n_log, N_EXTREMES)),
            np.zeros((MAX_EVENTS, 3)), np.zeros(8, dtype=np.int64))


def rk4_stepper() -> Step:
    """`rk4_step` with its own work buffers, as a `Step` (rk4_run's default)."""
    k1, k2, k3, k4, xt = (np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE),
                          np.zeros(N_STATE), np.zeros(N_STATE))

    def step(x: np.ndarray, u: np.ndarray, p: np.ndarray, dt: float) -> None:
        rk4_step(x, u, p, dt, k1, k2, k3, k4, xt)

    return step


def rk4_run(x: np.ndarray, p: np.ndarray, dt: float, step_start: int, step_end: int,
            n_steps: int, log_every: int, mode: int, ref_table: np.ndarray,
            tolerances: np.ndarray, carry: np.ndarray, log_x: np.ndarray, log_u: np.ndarray,
            log_ref: np.ndarray, log_phase: np.ndarray, log_tension: np.ndarray,
            log_extremes: np.ndarray, events: np.ndarray, step: Step | None = None,
            flight: FlightChunk | None = None) -> None:
    """Steps step_start..step_end-1 of the closed loop (and the final sample at n_steps).

    mode MODE_TABLE: ref_table has one row per step (or a single row held throughout);
    mode MODE_WAYPOINTS: ref_table rows are the waypoints, visited in order, moving on when the
    load is within tolerances[0] m and slower than tolerances[1] m/s (ERRATA).

    log_extremes[k] (X_* columns) gets the extremes over the steps since the previous sample,
    (k-1)*log_every+1 .. k*log_every (sample 0: step 0), so that peaks between samples are not
    lost. Between samples row k holds the running values in cheap form (|v|^2 for |v|, cos tilt
    and -r3 for the angles, whose acos falls as they rise), converted when sample k is logged.

    step (a `Step`) integrates each period: default RK4 (`rk4_step`), as the C kernel does; the
    reference integrator (sim/dop853.py) passes its DOP853 one, so that both run this one loop.

    flight (a `FlightChunk`, issue 10): rotors, drag, wind, the hybrid cable, sensors and the
    controller's own rate and model (sim/flight.py's layouts; x then has 29 numbers). None: the
    paper's plant, exactly as before.
    """
    ref = np.zeros(9)
    fl = flight
    if fl is None:
        u = np.zeros(N_CONTROL)
        if step is None:
            step = rk4_stepper()
    else:
        u = fl.work[W_U]  # held between updates, and between calls
        fstep = fl.step if fl.step is not None else flight_rk4_stepper()
        fp, work = fl.fp, fl.work
        hybrid = fp[FP_HYBRID] != 0.0
        winch = fp[FP_WINCH] != 0.0  # issue 19: sim/winch.py, sim/delivery.py
        noise_row0 = fl.noise_row0
        wind = np.zeros(6)
        x0, trial = np.zeros(N_FLIGHT_STATE), np.zeros(N_FLIGHT_STATE)  # a slack step's start
    n_ref = ref_table.shape[0]
    l = p[P_L]
    last = min(step_end, n_steps + 1)
    for i in range(step_start, last):
        if mode == MODE_WAYPOINTS:
            k = carry[C_WAYPOINT]
            target = min(k, n_ref - 1)
            for j in range(3):
                ref[j] = ref_table[target, j]
                ref[3 + j] = 0.0
                ref[6 + j] = 0.0
            if k < n_ref:
                dx, dy, dz = x[0] - ref[0], x[1] - ref[1], x[2] - ref[2]
                speed = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])
                if (math.sqrt(dx * dx + dy * dy + dz * dz) < tolerances[T_ARRIVAL]
                        and speed < tolerances[T_SPEED]):
                    _event(events, carry, i, EV_WAYPOINT, k)
                    carry[C_WAYPOINT] = k + 1
                    target = min(k + 1, n_ref - 1)
                    for j in range(3):
                        ref[j] = ref_table[target, j]
            phase = carry[C_WAYPOINT]
        else:
            row = i if n_ref > 1 else 0
            for j in range(9):
                ref[j] = ref_table[row, j]
            phase = 0
        if fl is None:
            control(x, ref, p, u)
            thrust, tau_x, tau_y, tau_z = u[6], u[7], u[8], u[9]
            tension = cable_tension_n(x, u[6], p)
            slack = 1 if tension <= 0.0 else 0
        else:
            _flight_inputs(i, x, ref, p, dt, fl, wind, noise_row0)
            thrust, tau_x, tau_y, tau_z = wrench(x, u, fp)
            if work[W_SLACK] != 0.0:
                tension = 0.0
            elif winch:
                tension = winch_tension_n(x, thrust, wind, p, fp)
                if hybrid and tension <= 0.0:
                    work[W_SLACK] = 1.0
            else:
                vqx, vqy, vqz = x[22], x[23], x[24]
                tension = taut_tension_n(x, thrust, quad_air_force(x, vqx, vqy, vqz, wind, fp),
                                         load_force(x, wind, fp), p)
                if hybrid and tension <= 0.0:
                    work[W_SLACK] = 1.0  # the cable cannot push: both bodies fly freely
            slack = (1 if work[W_SLACK] != 0.0 else 0) if hybrid else (
                1 if tension <= 0.0 else 0)
        started = 0
        if slack != carry[C_SLACK]:
            _event(events, carry, i, EV_SLACK_START if slack else EV_SLACK_END, tension)
            carry[C_SLACK] = slack
            started = slack
            if fl is not None and hybrid and slack:
                tension = 0.0
        inverted = 1 if 1.0 - 2.0 * (x[13] * x[13] + x[14] * x[14]) < 0.0 else 0
        if inverted != carry[C_INVERTED]:
            _event(events, carry, i, EV_INVERT_START if inverted else EV_INVERT_END, 0.0)
            carry[C_INVERTED] = inverted
        above = 1 if x[8] > 0.0 else 0
        if above != carry[C_ABOVE]:
            _event(events, carry, i, EV_ABOVE_START if above else EV_ABOVE_END, 0.0)
            carry[C_ABOVE] = above
        n_row = carry[C_LOGGED]
        if n_row * log_every <= n_steps:  # steps after the last sample belong to no sample
            # the extremes of the logged command (u: /control's thrust and torque), one
            # quantity per field; with rotors the plant gets their output (/motors) instead
            cmd_thrust = u[6]
            torque2 = u[7] * u[7] + u[8] * u[8] + u[9] * u[9]
            cos_tilt = 1.0 - 2.0 * (x[13] * x[13] + x[14] * x[14])
            down = -x[8]
            load2 = x[3] * x[3] + x[4] * x[4] + x[5] * x[5]
            if fl is None:
                # quadrotor velocity V_q = V_l - l (w x r), as model.quad_velocity
                rdx = x[10] * x[8] - x[11] * x[7]
                rdy = x[11] * x[6] - x[9] * x[8]
                rdz = x[9] * x[7] - x[10] * x[6]
                vqx, vqy, vqz = x[3] - l * rdx, x[4] - l * rdy, x[5] - l * rdz
            else:
                vqx, vqy, vqz = x[22], x[23], x[24]  # the same numbers while taut
            quad2 = vqx * vqx + vqy * vqy + vqz * vqz
            e = log_extremes[n_row]
            first = i == 0 or (i - 1) % log_every == 0
            if first:
                e[X_TENSION_MIN], e[X_TENSION_MAX] = tension, tension
                e[X_THRUST_MIN], e[X_THRUST_MAX] = cmd_thrust, cmd_thrust
                e[X_TORQUE_MAX], e[X_TILT_MAX], e[X_SWING_MAX] = torque2, cos_tilt, down
                e[X_LOAD_SPEED_MAX], e[X_QUAD_SPEED_MAX] = load2, quad2
            else:
                if tension < e[X_TENSION_MIN]:
                    e[X_TENSION_MIN] = tension
                if tension > e[X_TENSION_MAX]:
                    e[X_TENSION_MAX] = tension
                if cmd_thrust < e[X_THRUST_MIN]:
                    e[X_THRUST_MIN] = cmd_thrust
                if cmd_thrust > e[X_THRUST_MAX]:
                    e[X_THRUST_MAX] = cmd_thrust
                if torque2 > e[X_TORQUE_MAX]:
                    e[X_TORQUE_MAX] = torque2
                if cos_tilt < e[X_TILT_MAX]:
                    e[X_TILT_MAX] = cos_tilt
                if down < e[X_SWING_MAX]:
                    e[X_SWING_MAX] = down
                if load2 > e[X_LOAD_SPEED_MAX]:
                    e[X_LOAD_SPEED_MAX] = load2
                if quad2 > e[X_QUAD_SPEED_MAX]:
                    e[X_QUAD_SPEED_MAX] = quad2
            if fl is not None:
                _flight_window(fl.log_flight[n_row], first, x, dt, slack, started, fl)
        if i % log_every == 0:
            n = carry[C_LOGGED]
            e = log_extremes[n]
            # sqrt and acos are monotonic: converting the extreme is the extreme converted
            e[X_TORQUE_MAX] = math.sqrt(e[X_TORQUE_MAX])
            e[X_TILT_MAX] = math.acos(_clip_unit(e[X_TILT_MAX])) * RAD_TO_DEG
            e[X_SWING_MAX] = math.acos(_clip_unit(e[X_SWING_MAX])) * RAD_TO_DEG
            e[X_LOAD_SPEED_MAX] = math.sqrt(e[X_LOAD_SPEED_MAX])
            e[X_QUAD_SPEED_MAX] = math.sqrt(e[X_QUAD_SPEED_MAX])
            for j in range(N_STATE):
                log_x[n, j] = x[j]
            for j in range(N_CONTROL):
                log_u[n, j] = u[j]
            for j in range(9):
                log_ref[n, j] = ref[j]
            log_phase[n] = phase
            log_tension[n] = tension
            if fl is not None:
                _flight_sample(fl.log_flight[n], x, wind, thrust, tau_x, tau_y, tau_z, fl)
            carry[C_LOGGED] = n + 1
        carry[C_STEP] = i
        if i == n_steps:
            break
        if fl is None:
            step(x, u, p, dt)  # the C kernel: rk4_step(x, u, p, dt, k1, k2, k3, k4, xt)
            status = _check_state(x, p, tolerances[T_STOP_ABOVE] != 0.0)
        else:
            if winch:
                # the cable's mode (winch.MODE_*): taut, slack, load on the ground, released
                fstep(x, u, work[W_SPEED_CMD], wind, int(work[W_SLACK]), p, fp, dt)
                status = winch_after_step(i, x, p, fp, work, events, carry,
                                          tolerances[T_STOP_ABOVE] != 0.0)
            else:
                if work[W_SLACK] != 0.0:
                    for j in range(N_FLIGHT_STATE):
                        x0[j] = x[j]
                fstep(x, u, work[W_SPEED_CMD], wind, slack, p, fp, dt)
                status = _flight_after_step(i, x, p, fl, events, carry,
                                            tolerances[T_STOP_ABOVE] != 0.0,
                                            (x0, u, wind, dt, fstep, trial))
        if status != ST_RUNNING:
            carry[C_STATUS] = status
            carry[C_STEP] = i + 1
            break


class FlightChunk:
    """The real-flight inputs and state of a run (sim/flight.py's layouts), as `rk4_run` and its
    C twin take them: the flight parameters fp, the controller's parameters pc, the wind of the
    mean and the gusts (rows per step, or one row held), unit normals for the turbulence (3) and
    the sensors (N_SENSOR_NOISE) per controller update from work[W_UPDATES] at the call's start,
    the work vector, the delay ring and the per-sample flight log. `step`: the integration over
    one step (default RK4 of `flight_derivative`; the reference integrator
    gives its own)."""

    def __init__(self, fp: np.ndarray, pc: np.ndarray, wind: np.ndarray, turbulence: np.ndarray,
                 sensor_noise: np.ndarray, work: np.ndarray, ring: np.ndarray,
                 log_flight: np.ndarray, step: FlightStep | None = None) -> None:
        self.fp, self.pc, self.wind, self.turbulence = fp, pc, wind, turbulence
        self.sensor_noise, self.work, self.ring, self.log_flight = (sensor_noise, work, ring,
                                                                    log_flight)
        self.step = step
        # the update index of the noise arrays' row 0 (FlightInputs.chunk: the updates so far)
        self.noise_row0 = int(work[W_UPDATES])


# step(x, u, speed_cmd, wind, slack, p, fp, dt): x (29) advanced over one step with the control,
# the rotor commands and the wind (6) held (no constraint restored: the loop does that)
FlightStep = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, np.ndarray,
                       np.ndarray, float], None]


def flight_rk4_stepper() -> FlightStep:
    """RK4 of `flight_derivative` over one step (sim/winch.py's with a winch or a ground
    contact), with its own work buffers."""
    k1, k2, k3, k4, xt = (np.zeros(N_FLIGHT_STATE) for _ in range(5))

    def step(x: np.ndarray, u: np.ndarray, speed_cmd: np.ndarray, wind: np.ndarray, slack: int,
             p: np.ndarray, fp: np.ndarray, dt: float) -> None:
        any_flight_derivative(x, u, speed_cmd, wind, slack, p, fp, k1)
        for j in range(N_FLIGHT_STATE):
            xt[j] = x[j] + 0.5 * dt * k1[j]
        any_flight_derivative(xt, u, speed_cmd, wind, slack, p, fp, k2)
        for j in range(N_FLIGHT_STATE):
            xt[j] = x[j] + 0.5 * dt * k2[j]
        any_flight_derivative(xt, u, speed_cmd, wind, slack, p, fp, k3)
        for j in range(N_FLIGHT_STATE):
            xt[j] = x[j] + dt * k3[j]
        any_flight_derivative(xt, u, speed_cmd, wind, slack, p, fp, k4)
        for j in range(N_FLIGHT_STATE):
            x[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])

    return step


def _flight_inputs(i: int, x: np.ndarray, ref: np.ndarray, p: np.ndarray, dt: float,
                   fl: FlightChunk, wind: np.ndarray, noise_row0: int) -> None:
    """At the start of step i: the air velocity at both bodies (held over the step), the delay
    ring, and at an update the measurement, the controller and the rotor commands (held)."""
    fp, work = fl.fp, fl.work
    row = i if fl.wind.shape[0] > 1 else 0
    wx, wy, wz = fl.wind[row, 0], fl.wind[row, 1], fl.wind[row, 2]
    update = work[W_COUNTDOWN] == 0.0
    if fp[FP_TURBULENCE] != 0.0:
        if update:
            # the turbulence advances at the controller's updates, over its period (the filter is
            # exact for any step, sim/wind.py; its bandwidth is far below any controller rate)
            from slungcli.sim.wind import turbulence_step

            h = x[21] - fp[FP_GROUND_Z] if fp[FP_GROUND] != 0.0 else x[21]
            ax, ay, az = x[22] - wx, x[23] - wy, x[24] - wz
            airspeed = math.sqrt(ax * ax + ay * ay + az * az)
            k = int(work[W_UPDATES]) - noise_row0
            turbulence_step(work, fl.turbulence[k, 0], fl.turbulence[k, 1], fl.turbulence[k, 2],
                            h, airspeed, fp, dt * fp[FP_CONTROL_EVERY])
        wx, wy, wz = wx + work[W_TURB_OUT.start], wy + work[W_TURB_OUT.start + 1], (
            wz + work[W_TURB_OUT.start + 2])
    # one air velocity for both bodies: the cable (~1 m) is short against the turbulence's
    # length scales (tens of metres and more)
    wind[0], wind[1], wind[2], wind[3], wind[4], wind[5] = wx, wy, wz, wx, wy, wz
    sensors = fp[FP_SENSORS] != 0.0
    if sensors:
        ring = fl.ring
        pos = int(work[W_RING])
        for j in range(N_STATE):
            ring[pos, j] = x[j]
        ring[pos, 19], ring[pos, 20], ring[pos, 21] = x[22], x[23], x[24]
        pos = pos + 1 if pos + 1 < ring.shape[0] else 0
        work[W_RING] = pos  # now also the row of the view FP_DELAY_STEPS steps ago
    if update:
        u = work[W_U]
        winch = fp[FP_WINCH] != 0.0
        if sensors:
            measured = work[W_MEASURED]
            noise = fl.sensor_noise[int(work[W_UPDATES]) - noise_row0]
            # with a winch the controller's length is the encoder's
            measure(fl.ring[int(work[W_RING])], noise, fp, x[29] if winch else fl.pc[P_L],
                    measured)
            if winch:
                winch_control(x, ref, measured, noise, fp, work, u)
            else:
                control(measured, ref, fl.pc, u)
        elif winch:
            winch_control(x, ref, x, None, fp, work, u)
        else:
            control(x, ref, fl.pc, u)
        if fp[FP_ROTORS] != 0.0:
            from slungcli.sim.rotors import allocate

            work[W_SATURATED] = float(allocate(u[6], u[7], u[8], u[9], fp, work[W_SPEED_CMD]))
        work[W_UPDATES] = work[W_UPDATES] + 1.0
        work[W_COUNTDOWN] = fp[FP_CONTROL_EVERY] - 1.0
    else:
        work[W_COUNTDOWN] = work[W_COUNTDOWN] - 1.0


def _flight_window(row: np.ndarray, first: bool, x: np.ndarray, dt: float, slack: int,
                   started: int, fl: FlightChunk) -> None:
    """This step into the sample's flight sums and maxima (reset at the window's first step)."""
    work = fl.work
    speed_max = max(x[25], x[26], x[27], x[28])
    saturated_s = dt if work[W_SATURATED] != 0.0 else 0.0
    if first:
        row[L_SLACK_S] = dt if slack else 0.0
        row[L_SLACK_STARTS] = float(started)
        row[L_SNAP_IMPULSE_MAX] = work[W_SNAP_IMPULSE]
        row[L_ENERGY_LOST] = work[W_SNAP_ENERGY]
        row[L_SATURATED_S] = saturated_s
        row[L_SPEED_MAX] = speed_max
    else:
        if slack:
            row[L_SLACK_S] = row[L_SLACK_S] + dt
        row[L_SLACK_STARTS] = row[L_SLACK_STARTS] + float(started)
        if work[W_SNAP_IMPULSE] > row[L_SNAP_IMPULSE_MAX]:
            row[L_SNAP_IMPULSE_MAX] = work[W_SNAP_IMPULSE]
        row[L_ENERGY_LOST] = row[L_ENERGY_LOST] + work[W_SNAP_ENERGY]
        row[L_SATURATED_S] = row[L_SATURATED_S] + saturated_s
        if speed_max > row[L_SPEED_MAX]:
            row[L_SPEED_MAX] = speed_max
    work[W_SNAP_IMPULSE], work[W_SNAP_ENERGY] = 0.0, 0.0


def _flight_sample(row: np.ndarray, x: np.ndarray, wind: np.ndarray, thrust: float,
                   tau_x: float, tau_y: float, tau_z: float, fl: FlightChunk) -> None:
    """A logged sample's flight columns (L_*): the values at the sample's step."""
    work = fl.work
    slack = work[W_SLACK] != 0.0
    row[L_TAUT] = 0.0 if slack else 1.0
    ex, ey, ez = x[0] - x[19], x[1] - x[20], x[2] - x[21]
    row[L_DISTANCE] = math.sqrt(ex * ex + ey * ey + ez * ez)
    for j in range(4):
        row[L_SPEED_CMD.start + j] = work[W_SPEED_CMD.start + j]
        row[L_SPEED.start + j] = x[25 + j]
    row[L_SATURATED] = work[W_SATURATED]
    row[L_THRUST] = thrust
    row[L_TORQUE.start], row[L_TORQUE.start + 1], row[L_TORQUE.start + 2] = tau_x, tau_y, tau_z
    for j in range(3):
        row[L_WIND_QUAD.start + j] = wind[j]
        row[L_WIND_LOAD.start + j] = wind[3 + j]
        row[L_MEAS_POSITION.start + j] = work[W_MEASURED.start + j]
        row[L_MEAS_VELOCITY.start + j] = work[W_MEASURED.start + 3 + j]
        row[L_MEAS_DIRECTION.start + j] = work[W_MEASURED.start + 6 + j]
        row[L_MEAS_RATE.start + j] = work[W_MEASURED.start + 16 + j]
        row[L_QUAD_POSITION.start + j] = x[19 + j]
        row[L_QUAD_VELOCITY.start + j] = x[22 + j]
    for j in range(4):
        row[L_MEAS_ATTITUDE.start + j] = work[W_MEASURED.start + 12 + j]
    if fl.fp[FP_WINCH] != 0.0:
        winch_sample(row, x, work)


def _flight_after_step(i: int, x: np.ndarray, p: np.ndarray, fl: FlightChunk,
                       events: np.ndarray, carry: np.ndarray, stop_on_load_above: bool,
                       held: tuple) -> int:
    """After step i: the constraints restored (taut) or the line between the bodies (slack),
    and, where the slack cable has reached its length with the bodies separating, the step
    flown again with the snap at the contact (`snap_within_step`; held: the step's start x0,
    the control, the wind, dt, the step function and a buffer); then the ground and the
    divergence checks. Returns the status."""
    fp, work = fl.fp, fl.work
    l = p[P_L]
    normalise_constraints(x)
    if work[W_SLACK] != 0.0:
        d = line_of_slack(x)
        separating = ((x[0] - x[19]) * (x[3] - x[22]) + (x[1] - x[20]) * (x[4] - x[23])
                      + (x[2] - x[21]) * (x[5] - x[24]))
        if d >= l and separating > 0.0:
            x0, u, wind, dt, fstep, trial = held
            impulse, energy = snap_within_step(x0, x, u, work[W_SPEED_CMD], wind, p, fp, dt,
                                               fstep, trial)
            normalise_constraints(x)
            quad_slots_from_taut(x, l)
            work[W_SLACK] = 0.0
            _event(events, carry, i + 1, EV_SNAP, impulse)
            _event(events, carry, i + 1, EV_SNAP_ENERGY, energy)
            if impulse > work[W_SNAP_IMPULSE]:
                work[W_SNAP_IMPULSE] = impulse
            work[W_SNAP_ENERGY] = work[W_SNAP_ENERGY] + energy
    else:
        quad_slots_from_taut(x, l)
    for j in range(N_FLIGHT_STATE):
        if not math.isfinite(x[j]):
            return ST_NON_FINITE
    if fp[FP_GROUND] != 0.0:
        if x[2] <= fp[FP_GROUND_Z]:
            return ST_CRASHED_LOAD
        if x[21] <= fp[FP_GROUND_Z]:
            return ST_CRASHED_QUAD
    if stop_on_load_above and work[W_SLACK] == 0.0 and x[8] > 0.0:
        return ST_LOAD_ABOVE
    limit2 = MAX_SPEED_MPS * MAX_SPEED_MPS
    if x[3] * x[3] + x[4] * x[4] + x[5] * x[5] > limit2:
        return ST_TOO_FAST
    if x[22] * x[22] + x[23] * x[23] + x[24] * x[24] > limit2:
        return ST_TOO_FAST
    return ST_RUNNING


def _clip_unit(c: float) -> float:
    return 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)


def _event(events: np.ndarray, carry: np.ndarray, step: int, code: int, value: float) -> None:
    n = carry[C_EVENTS]
    if n < events.shape[0]:
        events[n, 0], events[n, 1], events[n, 2] = step, code, value
        carry[C_EVENTS] = n + 1


def _check_state(x: np.ndarray, p: np.ndarray, stop_on_load_above: bool) -> int:
    for j in range(N_STATE):
        if not math.isfinite(x[j]):
            return ST_NON_FINITE
    if stop_on_load_above and x[8] > 0.0:
        return ST_LOAD_ABOVE
    l = p[2]
    vlx, vly, vlz = x[3], x[4], x[5]
    if vlx * vlx + vly * vly + vlz * vlz > MAX_SPEED_MPS * MAX_SPEED_MPS:
        return ST_TOO_FAST
    # quadrotor velocity V_q = V_l - l (w x r)
    rdx = x[10] * x[8] - x[11] * x[7]
    rdy = x[11] * x[6] - x[9] * x[8]
    rdz = x[9] * x[7] - x[10] * x[6]
    vqx, vqy, vqz = vlx - l * rdx, vly - l * rdy, vlz - l * rdz
    if vqx * vqx + vqy * vqy + vqz * vqz > MAX_SPEED_MPS * MAX_SPEED_MPS:
        return ST_TOO_FAST
    return ST_RUNNING


# ---------------------------------------------------------------------------------------------
# The run, in Python
