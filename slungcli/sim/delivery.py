"""The delivery's loop (issue 19): the winch's command and the controller at each update, the
cable's mode, the ground contact and the phases after each step, the winch's log columns; the
Python reference of sim/_cwinch.h, called by rk4.py where fp[FP_WINCH] is on.

Phases (PHASE_*): tracking the reference; settling at its final point until the swing is below
settle_swing_deg; lowering (the winch pays out lower_m, the load's reference goes down with the
measured length); resting (from the touchdown); released (after rest_s on the ground the hook
opens); climbing (climb_m, a cubic rise over climb_m / DELIVERY_CLIMB_MPS); hover.

The controller. While it carries the load: the paper's law with the winch's measured length
(the encoder, exact and not delayed) where the paper has l. From the touchdown on (the load's
weight is off the cable, as a tension drop shows a real autopilot): the same law with the load's
mass zero, on the quadrotor's own position and velocity (a virtual load hanging straight below
it: r = -e3, w = 0, so the law is a PD on the quadrotor), holding the point where it was at the
touchdown; after the release the same, then the climb.
"""

from __future__ import annotations

import math

import numpy as np

from slungcli.sim.control import control
from slungcli.sim.flight import (
    FP_CLIMB_M,
    FP_CLIMB_STEPS,
    FP_CONTACT,
    FP_DELIVERY,
    FP_FINAL_STEP,
    FP_GROUND,
    FP_GROUND_Z,
    FP_LOWER_M,
    FP_RELEASE,
    FP_RELEASED_STEPS,
    FP_REST_STEPS,
    FP_RESTITUTION,
    FP_SENSORS,
    FP_SETTLE_COS,
    FP_SIG_POS,
    FP_STEP_S,
    FP_WINCH_ACCEL,
    FP_WINCH_MAX,
    FP_WINCH_MIN,
    FP_WINCH_RATE,
    FP_WINCH_TAU,
    L_CONTACT,
    L_PHASE,
    L_WINCH_COMMAND,
    L_WINCH_LENGTH,
    L_WINCH_RATE,
    L_WINCH_SATURATED,
    N_FLIGHT_STATE,
    W_GROUND_REPORTED,
    W_HOLD,
    W_LENGTH_START,
    W_LENGTH_TARGET,
    W_MEASURED,
    W_PC,
    W_PHASE,
    W_PHASE_STEP,
    W_SLACK,
    W_SNAP_ENERGY,
    W_SNAP_IMPULSE,
    W_STEP,
    W_TOUCH_STEP,
    W_WINCH_RAW,
    W_WINCH_SATURATED,
)
from slungcli.sim.flight_plant import line_of_slack
from slungcli.sim.model import P_G, P_L, P_ML, normalise_constraints
from slungcli.sim.winch import (
    MODE_GROUND,
    MODE_RELEASED,
    MODE_SLACK,
    MODE_TAUT,
    stop_rule_speed_mps,
    winch_quad_slots,
    winch_snap_taut,
)

(PHASE_TRACKING, PHASE_SETTLING, PHASE_LOWERING, PHASE_RESTING, PHASE_RELEASED, PHASE_CLIMBING,
 PHASE_HOVER) = range(7)
PHASE_NAMES = ("tracking", "settling", "lowering", "resting", "released", "climbing", "hover")
# kernel event codes (rk4.py has 1..9): the touchdown (4 rows at its step: the load's speed, then
# its x, y, z), the release, a phase change (value: the new PHASE_*), the load on the ground
# outside a delivery's lowering (value: its speed)
EV_TOUCHDOWN, EV_TOUCHDOWN_X, EV_TOUCHDOWN_Y, EV_TOUCHDOWN_Z = 10, 11, 12, 13
EV_RELEASE, EV_PHASE, EV_LOAD_GROUND = 14, 15, 16
# status codes of rk4.py (not imported: rk4 imports this module)
_ST_RUNNING, _ST_NON_FINITE, _ST_LOAD_ABOVE, _ST_TOO_FAST = 0, 1, 2, 3
_ST_CRASHED_LOAD, _ST_CRASHED_QUAD = 4, 5
_MAX_SPEED_MPS = 100.0


def winch_command(x: np.ndarray, fp: np.ndarray, work: np.ndarray) -> None:
    """At a controller update: the winch's speed command toward work[W_LENGTH_TARGET], a
    proportional law of gain max_accel / max_rate (so that its deceleration near the target stays
    within the limit), clipped to the rate limit (the planned pay-out speed); saturated when
    the acceleration limit acts (the winch cannot follow its command's lag). Writes x[31] (held
    until the next update)."""
    rate = fp[FP_WINCH_RATE]
    if rate == 0.0:
        x[31] = 0.0  # no winch: the length stays
        work[W_WINCH_RAW], work[W_WINCH_SATURATED] = 0.0, 0.0
        return
    raw = fp[FP_WINCH_ACCEL] / rate * (work[W_LENGTH_TARGET] - x[29])
    cmd = raw
    if cmd > rate:
        cmd = rate
    elif cmd < -rate:
        cmd = -rate
    x[31] = cmd
    work[W_WINCH_RAW] = raw
    accel = (cmd - x[30]) / fp[FP_WINCH_TAU]
    saturated = accel > fp[FP_WINCH_ACCEL] or accel < -fp[FP_WINCH_ACCEL]
    work[W_WINCH_SATURATED] = 1.0 if saturated else 0.0


def winch_control(x: np.ndarray, ref: np.ndarray, view: np.ndarray,
                  noise: np.ndarray | None, fp: np.ndarray, work: np.ndarray,
                  u: np.ndarray) -> None:
    """At a controller update: the winch's command, then the controller (the module's
    docstring) on the view: the measured state and quadrotor velocity (22, with sensors), or
    the true state x; noise: this update's sensor numbers (with sensors); writes u."""
    winch_command(x, fp, work)
    pcw = work[W_PC]
    pcw[P_L] = x[29]  # the encoder's length where the paper has l
    phase = work[W_PHASE]
    if phase <= PHASE_LOWERING:
        if phase == PHASE_LOWERING:
            r = ref.copy()
            r[2] = r[2] - (x[29] - work[W_LENGTH_START])
            r[5] = r[5] - x[30]
            control(view, r, pcw, u)
        else:
            control(view, ref, pcw, u)
        return
    pcw[P_ML] = 0.0
    v = np.empty(22)
    sensors = fp[FP_SENSORS] != 0.0
    # the quadrotor's own position (its GNSS: the load's position noise, not delayed) and
    # velocity (measured, or the true one)
    q = 19 if sensors else 22
    for j in range(3):
        v[j] = x[19 + j] + fp[FP_SIG_POS] * noise[j] if sensors else x[19 + j]
        v[3 + j] = view[q + j]
        v[9 + j] = 0.0
    v[6], v[7], v[8] = 0.0, 0.0, -1.0
    for j in range(12, 19):
        v[j] = view[j]
    v[19], v[20], v[21] = v[3], v[4], v[5]
    h = np.zeros(9)
    h[0], h[1], h[2] = work[W_HOLD.start], work[W_HOLD.start + 1], work[W_HOLD.start + 2]
    if phase == PHASE_CLIMBING:
        steps = fp[FP_CLIMB_STEPS]
        s = (work[W_STEP] - work[W_PHASE_STEP]) / steps
        if s > 1.0:
            s = 1.0
        climb = fp[FP_CLIMB_M]
        # the cubic rise from rest to rest: z = climb (3 s^2 - 2 s^3), s = t / T
        t_s = steps * fp[FP_STEP_S]
        h[2] = h[2] + climb * (3.0 * s * s - 2.0 * s * s * s)
        h[5] = climb * (6.0 * s - 6.0 * s * s) / t_s
        h[8] = climb * (6.0 - 12.0 * s) / (t_s * t_s)
    elif phase == PHASE_HOVER:
        h[2] = h[2] + fp[FP_CLIMB_M]
    control(v, h, pcw, u)


def _event(events: np.ndarray, carry: np.ndarray, step: int, code: int, value: float) -> None:
    n = carry[4]  # rk4.C_EVENTS
    if n < events.shape[0]:
        events[n, 0], events[n, 1], events[n, 2] = step, code, value
        carry[4] = n + 1


def _set_phase(work: np.ndarray, step: int, phase: int, events: np.ndarray,
               carry: np.ndarray) -> None:
    """The phase from this step on (step: the chunk's, for the event row)."""
    work[W_PHASE], work[W_PHASE_STEP] = float(phase), work[W_STEP]
    _event(events, carry, step, EV_PHASE, float(phase))


def winch_after_step(i: int, x: np.ndarray, p: np.ndarray, fp: np.ndarray, work: np.ndarray,
                     events: np.ndarray, carry: np.ndarray, stop_on_load_above: bool) -> int:
    """rk4._flight_after_step of the issue-19 plant: the constraints, the cable's mode (a slack
    cable snaps taut at l(t) when the bodies separate faster than the winch pays out), the load's
    contact with the ground, the delivery's phases, the checks. Returns the status."""
    work[W_STEP] = work[W_STEP] + 1.0  # now the run's index of step i + 1
    normalise_constraints(x)
    mode = int(work[W_SLACK])
    if mode == MODE_TAUT:
        winch_quad_slots(x)
    elif mode == MODE_RELEASED:
        # the hook's line, empty, hangs straight down (no swing is left to measure)
        x[6], x[7], x[8] = 0.0, 0.0, -1.0
        x[9], x[10], x[11] = 0.0, 0.0, 0.0
    else:
        d = line_of_slack(x)
        separating = ((x[0] - x[19]) * (x[3] - x[22]) + (x[1] - x[20]) * (x[4] - x[23])
                      + (x[2] - x[21]) * (x[5] - x[24]))
        if d >= x[29] and separating > x[30] * d:
            impulse, energy = winch_snap_taut(x, p)
            work[W_SLACK] = 0.0
            mode = MODE_TAUT
            _event(events, carry, i + 1, 8, impulse)  # rk4.EV_SNAP
            _event(events, carry, i + 1, 9, energy)  # rk4.EV_SNAP_ENERGY
            if impulse > work[W_SNAP_IMPULSE]:
                work[W_SNAP_IMPULSE] = impulse
            work[W_SNAP_ENERGY] = work[W_SNAP_ENERGY] + energy
    for j in range(N_FLIGHT_STATE):
        if not math.isfinite(x[j]):
            return _ST_NON_FINITE
    if fp[FP_GROUND] != 0.0:
        ground = fp[FP_GROUND_Z]
        if x[21] <= ground:
            return _ST_CRASHED_QUAD
        if mode == MODE_GROUND:
            vh = math.sqrt(x[3] * x[3] + x[4] * x[4])
            if vh > 0.0 and vh < stop_rule_speed_mps(fp, p):
                x[3], x[4] = 0.0, 0.0
        elif mode != MODE_RELEASED and x[2] <= ground:
            if fp[FP_CONTACT] == 0.0:
                return _ST_CRASHED_LOAD
            _touchdown(i + 1, x, p, fp, work, events, carry)
    if fp[FP_DELIVERY] != 0.0:
        _phases(i + 1, x, fp, work, events, carry)
    if stop_on_load_above and work[W_SLACK] == 0.0 and x[8] > 0.0:
        return _ST_LOAD_ABOVE
    limit2 = _MAX_SPEED_MPS * _MAX_SPEED_MPS
    if x[3] * x[3] + x[4] * x[4] + x[5] * x[5] > limit2:
        return _ST_TOO_FAST
    if x[22] * x[22] + x[23] * x[23] + x[24] * x[24] > limit2:
        return _ST_TOO_FAST
    return _ST_RUNNING


def _touchdown(step: int, x: np.ndarray, p: np.ndarray, fp: np.ndarray, work: np.ndarray,
               events: np.ndarray, carry: np.ndarray) -> None:
    """The load reaches the ground (it was taut or flying): a contact along z with restitution
    e (v_z -> -e v_z); it rests (MODE_GROUND) unless it rebounds faster than g dt. The first contact
    is the touchdown (speed, position); outside a delivery's lowering and rest it is also
    reported."""
    speed = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])
    x[2] = fp[FP_GROUND_Z]
    bounce = -fp[FP_RESTITUTION] * x[5]
    # a rebound slower than gravity takes away in one step rests instead (else the bounces
    # would shrink geometrically without end and the load would never rest)
    if bounce > p[P_G] * fp[FP_STEP_S]:
        x[5] = bounce
        work[W_SLACK] = float(MODE_SLACK)
    else:
        x[5] = 0.0
        work[W_SLACK] = float(MODE_GROUND)
    if work[W_TOUCH_STEP] < 0.0:
        work[W_TOUCH_STEP] = work[W_STEP]
        _event(events, carry, step, EV_TOUCHDOWN, speed)
        _event(events, carry, step, EV_TOUCHDOWN_X, x[0])
        _event(events, carry, step, EV_TOUCHDOWN_Y, x[1])
        _event(events, carry, step, EV_TOUCHDOWN_Z, x[2])
    # outside a delivery's lowering and rest: reported, once per phase (a load that bounces
    # or is dragged along the ground touches it again and again)
    phase = work[W_PHASE]
    planned = fp[FP_DELIVERY] != 0.0 and phase in (PHASE_LOWERING, PHASE_RESTING)
    if not planned and work[W_GROUND_REPORTED] != phase + 1.0:
        work[W_GROUND_REPORTED] = phase + 1.0
        _event(events, carry, step, EV_LOAD_GROUND, speed)


def _phases(step: int, x: np.ndarray, fp: np.ndarray, work: np.ndarray, events: np.ndarray,
            carry: np.ndarray) -> None:
    """The phase changes after a step (step: the chunk's index, for the event rows; the
    comparisons use the run's, work[W_STEP])."""
    phase = int(work[W_PHASE])
    mode = int(work[W_SLACK])
    now = work[W_STEP]
    if phase == PHASE_TRACKING:
        if now >= fp[FP_FINAL_STEP]:
            _set_phase(work, step, PHASE_SETTLING, events, carry)
    elif phase == PHASE_SETTLING:
        # the swing the controller sees (its measured cable direction, or the true one)
        down = -work[W_MEASURED.start + 8] if fp[FP_SENSORS] != 0.0 else -x[8]
        if mode == MODE_TAUT and down >= fp[FP_SETTLE_COS]:
            work[W_LENGTH_START] = x[29]
            target = x[29] + fp[FP_LOWER_M]
            work[W_LENGTH_TARGET] = min(max(target, fp[FP_WINCH_MIN]), fp[FP_WINCH_MAX])
            _set_phase(work, step, PHASE_LOWERING, events, carry)
    elif phase == PHASE_LOWERING:
        if work[W_TOUCH_STEP] >= 0.0:
            work[W_HOLD.start], work[W_HOLD.start + 1], work[W_HOLD.start + 2] = (
                x[19], x[20], x[21])
            _set_phase(work, step, PHASE_RESTING, events, carry)
    elif phase == PHASE_RESTING:
        if (fp[FP_RELEASE] != 0.0 and mode == MODE_GROUND
                and now - work[W_PHASE_STEP] >= fp[FP_REST_STEPS]):
            work[W_SLACK] = float(MODE_RELEASED)
            _event(events, carry, step, EV_RELEASE, 0.0)
            _set_phase(work, step, PHASE_RELEASED, events, carry)
    elif phase == PHASE_RELEASED:
        if now - work[W_PHASE_STEP] >= fp[FP_RELEASED_STEPS]:
            _set_phase(work, step, PHASE_CLIMBING, events, carry)
    elif phase == PHASE_CLIMBING and now - work[W_PHASE_STEP] >= fp[FP_CLIMB_STEPS]:
        _set_phase(work, step, PHASE_HOVER, events, carry)


def winch_sample(row: np.ndarray, x: np.ndarray, work: np.ndarray) -> None:
    """A logged sample's winch columns (L_WINCH_*, L_PHASE, L_CONTACT)."""
    row[L_WINCH_LENGTH], row[L_WINCH_RATE], row[L_WINCH_COMMAND] = x[29], x[30], x[31]
    row[L_WINCH_SATURATED] = work[W_WINCH_SATURATED]
    row[L_PHASE] = work[W_PHASE]
    mode = work[W_SLACK]
    row[L_CONTACT] = 1.0 if mode == MODE_GROUND else (2.0 if mode == MODE_RELEASED else 0.0)


class DeliveryEvents:
    """The kernel's delivery rows as `Event`s: the touchdown (its four rows: speed, x, y, z,
    one event at the last), the release, each phase change, a load on the ground outside a
    delivery's lowering (a warning: it is not hidden)."""

    def __init__(self) -> None:
        self.touchdown: list[float] = []

    def kernel(self, t: float, code: int, value: float) -> list:
        from slungcli.log.record import Event

        if code in (EV_TOUCHDOWN, EV_TOUCHDOWN_X, EV_TOUCHDOWN_Y):
            self.touchdown.append(value)
            return []
        if code == EV_TOUCHDOWN_Z:
            speed, x, y = self.touchdown[-3:]
            self.touchdown = []
            return [Event(t, "info", f"touchdown at t = {t:.3f} s: the load at ({x:.3f}, "
                          f"{y:.3f}, {value:.3f}) m, {speed:.4g} m/s", "touchdown")]
        if code == EV_RELEASE:
            return [Event(t, "info", f"released at t = {t:.3f} s: the hook opens", "release")]
        if code == EV_PHASE:
            name = PHASE_NAMES[int(value)]
            return [Event(t, "info", f"phase {name} from t = {t:.3f} s", "phase")]
        if code == EV_LOAD_GROUND:
            return [Event(t, "warning", f"the load hit the ground at t = {t:.3f} s at "
                          f"{value:.4g} m/s, outside a delivery's lowering", "load_ground")]
        return []
