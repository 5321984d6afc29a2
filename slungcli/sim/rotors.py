"""Four rotors with speed limits and a first-order motor (issue 10; realism.md "Rotors and motors").

Geometry and signs (body frame: x forward, y left, z up along the thrust; F = T R(q) e3):

- rotor i sits at the arm length d and the angle phi_i from body x towards body y:
  x layout 45, 135, 225, 315 deg (front-left, rear-left, rear-right, front-right);
  plus layout 0, 90, 180, 270 deg (front, left, rear, right);
- rotor i pushes f_i = k w_i^2 along body z (k: thrust_coefficient, w_i >= 0 in rad/s), so its
  moment arm gives tau_x = d sin(phi_i) f_i and tau_y = -d cos(phi_i) f_i (r x f_i e3);
- the spins alternate around the ring: rotors 0 and 2 spin clockwise seen from above (their spin
  vector is -z), rotors 1 and 3 counter-clockwise (+z). The air drags each rotor against its spin
  and the motor's reaction on the body is opposite to the spin, so the yaw torque is
  tau_z = k_m (w_0^2 - w_1^2 + w_2^2 - w_3^2) = (k_m / k) sum sigma_i f_i, sigma = (+1, -1, +1, -1).
  In the x layout the front-right and rear-left rotors spin counter-clockwise, as on PX4's quad x.

With c = k_m / k the wrench is W = A f, A = [[1, 1, 1, 1], [d sin phi_i], [-d cos phi_i],
[c sigma_i]] (`allocation_matrix`). Its inverse in closed form, in both layouts, is
f_i = T/4 + u_i + sigma_i z with z = tau_z / (4 c) and the roll/pitch part u_i
(sum u_i = 0, u_{i+2} = -u_i):
  x:    u = (a_x - a_y, a_x + a_y, -(a_x - a_y), -(a_x + a_y)), a = tau / (4 d sin 45deg)
  plus: u = (-b_y, b_x, b_y, -b_x), b = tau / (2 d)

Saturation (`allocate`): each rotor's thrust is limited to [f_min, f_max] = [k w_min^2, k w_max^2].
The priority keeps the attitude authority, as autopilots do for a loaded vehicle (ArduPilot's
AP_MotorsMatrix::output_armed_stabilizing; PX4's multirotor mixer without airmode likewise, though
it only lowers the thrust): yaw gives way first, then the total thrust, and roll/pitch last.
With thrust kept first, a vehicle asked for more than its maximum thrust has every rotor at
w_max and no torque left, so it cannot hold its attitude and flips; with attitude kept it holds
its attitude and loses some climb rate (or some descent rate near w_min), which the position
controller recovers from. Lexicographically:
1. roll/pitch: (tau_x, tau_y) is scaled by the largest s in [0, 1] for which some thrust in
   [4 f_min, 4 f_max] and some yaw between zero and the one asked (same sign, no larger) keep
   every rotor in range; the direction of (tau_x, tau_y) is kept. s < 1 only when even the best
   thrust cannot make room;
2. thrust: T becomes the thrust nearest the one asked (itself first brought into
   [4 f_min, 4 f_max]) for which, with that roll/pitch, some such yaw keeps every rotor in range:
   shifted down (or up) just enough to make room for the roll/pitch;
3. yaw: tau_z keeps its sign and gets the largest magnitude, at most the one asked, that keeps
   every rotor in range with that thrust and roll/pitch.
So a demand whose only excess is yaw keeps T, tau_x and tau_y exactly, a demand with too much
thrust keeps its roll/pitch exactly and gets less thrust, and a yaw torque is never reversed to
help the others. Closed form (no iteration, so that the C twin is exact): with h = T/4 the mean
rotor thrust, y = |z| the yaw part and f_i = h + s u_i + sigma_i (sign z) y, the rotors the yaw
raises have roll/pitch parts +-s a and the others +-s b (u_{i+2} = -u_i, and rotors i and i+2 spin
alike). With p = h - f_min + y and q = h - f_min - y they stay in range iff
    s a <= p <= span - s a,   s b <= q <= span - s b,   0 <= p - q <= 2 |z|   (span = f_max - f_min)
1. which some p, q satisfy iff 2 s max(a, b) <= span (p = q works: yaw never helps roll/pitch
   when the thrust is free), so s = min(1, span / (2 a), span / (2 b));
2. the smallest and largest (p + q)/2 over those p, q give h in [f_min + lo, f_max - hi] with
   lo = max(s b, s (a + b)/2, s a - |z|), hi = max(s a, s (a + b)/2, s b - |z|) (an asked yaw
   can move the pair with the larger roll/pitch part off its limit), and h is T/4 clipped there;
3. y = min(|z|, f_max - h - s a, h - f_min - s b), the largest the remaining sides allow.
Then w_cmd = sqrt(f_i / k), clipped to [w_min, w_max] (the clips catch rounding only).

The functions are written component by component, the way sim/_crotors.h has them: that C twin
runs in the loop, these are its reference and its fallback (tests check they agree bit for bit).
"""

from __future__ import annotations

import math

import numpy as np

from slungcli.sim.flight import FP_ARM_M, FP_KM, FP_KT, FP_PLUS, FP_TAU_S, FP_WMAX, FP_WMIN

N_ROTORS = 4
# sin 45deg = sqrt(1/2), rounded once (the C twin spells the same double with more digits)
SIN_45 = 0.7071067811865476
# spin sign of each rotor: +1 clockwise seen from above (yaw reaction +z), -1 counter-clockwise
SPIN = (1.0, -1.0, 1.0, -1.0)
ANGLES_DEG = {"x": (45.0, 135.0, 225.0, 315.0), "plus": (0.0, 90.0, 180.0, 270.0)}


def rotor_thrust_limits_n(fp: np.ndarray) -> tuple[float, float]:
    """(k w_min^2, k w_max^2): the thrust range of one rotor."""
    k, w_min, w_max = fp[FP_KT], fp[FP_WMIN], fp[FP_WMAX]
    return k * w_min * w_min, k * w_max * w_max


def max_thrust_n(fp: np.ndarray) -> float:
    """4 k w_max^2: the largest total thrust. Every thrust `rotor_wrench` gives from speeds in
    [0, w_max] is <= this exactly (each rotor's k w w <= k w_max w_max; sums round monotonically
    and four such terms sum to 4 k w_max w_max exactly)."""
    return 4.0 * rotor_thrust_limits_n(fp)[1]


def hover_speed_radps(weight_n: float, fp: np.ndarray) -> float:
    """The speed of each of four equal rotors whose thrust is weight_n: sqrt(weight / (4 k)),
    with allocate's expressions (allocate(weight, 0, 0, 0) commands exactly this). Not clipped:
    compare with w_max (a weight above `max_thrust_n` cannot hover)."""
    return math.sqrt(weight_n / 4.0 / fp[FP_KT])


def allocate(thrust_n: float, tau_x: float, tau_y: float, tau_z: float, fp: np.ndarray,
             speed_cmd: np.ndarray) -> int:
    """Thrust (N) and body torque (N m) -> 4 rotor speed commands (rad/s) written to speed_cmd;
    1 when the command could not be met exactly (yaw reduced, thrust shifted or roll/pitch
    scaled: the module's docstring has the priority), else 0. Finite inputs give speeds in
    [w_min, w_max]; a NaN gives NaN speeds (the loop's non-finite check stops the run)."""
    k, k_m, d = fp[FP_KT], fp[FP_KM], fp[FP_ARM_M]
    w_min, w_max = fp[FP_WMIN], fp[FP_WMAX]
    f_min, f_max = k * w_min * w_min, k * w_max * w_max
    saturated = 0
    # the mixer: the analytic inverse of the allocation matrix (module docstring)
    if fp[FP_PLUS] != 0.0:
        bx, by = tau_x / (2.0 * d), tau_y / (2.0 * d)
        u0, u1, u2, u3 = -by, bx, by, -bx
    else:
        ax, ay = tau_x / (4.0 * d * SIN_45), tau_y / (4.0 * d * SIN_45)
        u0, u1 = ax - ay, ax + ay
        u2, u3 = -u0, -u1
    # yaw z moves f_0, f_2 by +z and f_1, f_3 by -z; a: the roll/pitch of the rotors it raises
    z = tau_z / (4.0 * (k_m / k))
    y_max = abs(z)
    if z >= 0.0:
        a, b = abs(u0), abs(u1)
    else:
        a, b = abs(u1), abs(u0)
    span = f_max - f_min
    # 1. roll/pitch: each opposite pair's spread 2 s a, 2 s b must fit in the rotor range
    s = 1.0
    s = _cap(s, span, 2.0 * a)
    s = _cap(s, span, 2.0 * b)
    if s < 1.0:
        saturated = 1
        # s = 0 exactly must drop an infinite u too (0 * inf is NaN)
        if s > 0.0:
            u0, u1, u2, u3, a, b = s * u0, s * u1, s * u2, s * u3, s * a, s * b
        else:
            u0, u1, u2, u3, a, b = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # 2. thrust: the mean rotor thrust nearest T/4 that leaves room for that roll/pitch
    mid = 0.5 * (a + b)
    lo = b
    if mid > lo:
        lo = mid
    if a - y_max > lo:
        lo = a - y_max
    hi = a
    if mid > hi:
        hi = mid
    if b - y_max > hi:
        hi = b - y_max
    h_asked = thrust_n / 4.0
    h = h_asked
    if h > f_max - hi:
        h = f_max - hi
    if h < f_min + lo:
        h = f_min + lo
    if h != h_asked:
        saturated = 1
    # 3. yaw: the largest y <= y_max that fits (below 0 only by rounding)
    up, down = f_max - h, h - f_min
    y = y_max
    if up - a < y:
        y = up - a
    if down - b < y:
        y = down - b
    if y < 0.0:
        y = 0.0
    if y < y_max:
        saturated = 1
        z = y if z >= 0.0 else -y
    f0, f1, f2, f3 = h + u0 + z, h + u1 - z, h + u2 + z, h + u3 - z
    speed_cmd[0] = _speed(f0, f_min, f_max, k, w_min, w_max)
    speed_cmd[1] = _speed(f1, f_min, f_max, k, w_min, w_max)
    speed_cmd[2] = _speed(f2, f_min, f_max, k, w_min, w_max)
    speed_cmd[3] = _speed(f3, f_min, f_max, k, w_min, w_max)
    return saturated


def _cap(s: float, num: float, den: float) -> float:
    """min(s, num / den) for den > 0 (a zero or NaN den bounds nothing)."""
    if den > 0.0:
        q = num / den
        if q < s:
            s = q
    return s


def _speed(f: float, f_min: float, f_max: float, k: float, w_min: float, w_max: float) -> float:
    """sqrt(f / k) in [w_min, w_max]; the clips catch rounding only (f is in range by then), and
    the one on f keeps sqrt's argument >= 0."""
    if f > f_max:
        f = f_max
    elif f < f_min:
        f = f_min
    w = math.sqrt(f / k)
    if w > w_max:
        w = w_max
    elif w < w_min:
        w = w_min
    return w


def rotor_wrench(speed: np.ndarray, fp: np.ndarray) -> tuple[float, float, float, float]:
    """(T, tau_x, tau_y, tau_z) of the rotors turning at speed (rad/s): A f with f_i = k w_i^2."""
    k, k_m, d = fp[FP_KT], fp[FP_KM], fp[FP_ARM_M]
    w0, w1, w2, w3 = speed[0], speed[1], speed[2], speed[3]
    f0, f1, f2, f3 = k * w0 * w0, k * w1 * w1, k * w2 * w2, k * w3 * w3
    thrust_n = f0 + f1 + f2 + f3
    if fp[FP_PLUS] != 0.0:
        # rotors at 0, 90, 180, 270 deg: sin = (0, 1, 0, -1), cos = (1, 0, -1, 0)
        tau_x = d * (f1 - f3)
        tau_y = d * (f2 - f0)
    else:
        # rotors at 45, 135, 225, 315 deg: sin = s (1, 1, -1, -1), cos = s (1, -1, -1, 1)
        tau_x = d * SIN_45 * ((f0 + f1) - (f2 + f3))
        tau_y = d * SIN_45 * ((f1 + f2) - (f0 + f3))
    # yaw reaction opposite to each rotor's spin (SPIN)
    tau_z = k_m * ((w0 * w0 + w2 * w2) - (w1 * w1 + w3 * w3))
    return thrust_n, tau_x, tau_y, tau_z


def motor_speed_derivative(speed: np.ndarray, speed_cmd: np.ndarray, fp: np.ndarray,
                           out: np.ndarray) -> None:
    """w' = (w_cmd - w) / tau_m for the four rotors (first-order motor, realism.md); writes out."""
    tau_s = fp[FP_TAU_S]
    out[0] = (speed_cmd[0] - speed[0]) / tau_s
    out[1] = (speed_cmd[1] - speed[1]) / tau_s
    out[2] = (speed_cmd[2] - speed[2]) / tau_s
    out[3] = (speed_cmd[3] - speed[3]) / tau_s


# ---------------------------------------------------------------------------------------------
# Matrices for the linearisation (numpy, not compiled)


def allocation_matrix(fp: np.ndarray) -> np.ndarray:
    """A (4 x 4): (T, tau_x, tau_y, tau_z) = A f for the per-rotor thrusts f (N), from the
    geometry (angles, arm, spins) rather than from the mixer's formulas."""
    layout = "plus" if fp[FP_PLUS] != 0.0 else "x"
    phi = np.radians(ANGLES_DEG[layout])
    d, c = fp[FP_ARM_M], fp[FP_KM] / fp[FP_KT]
    return np.array([np.ones(N_ROTORS), d * np.sin(phi), -d * np.cos(phi), c * np.array(SPIN)])


def mixer_matrix(fp: np.ndarray) -> np.ndarray:
    """A^-1 (4 x 4), in closed form as `allocate` uses it (unsaturated: f = A^-1 W)."""
    d, c = fp[FP_ARM_M], fp[FP_KM] / fp[FP_KT]
    if fp[FP_PLUS] != 0.0:
        e = 1.0 / (2.0 * d)
        roll_pitch = np.array([[0.0, -e], [e, 0.0], [0.0, e], [-e, 0.0]])
    else:
        a = 1.0 / (4.0 * d * SIN_45)
        roll_pitch = np.array([[a, -a], [a, a], [-a, a], [-a, -a]])
    return np.column_stack([np.full(N_ROTORS, 0.25), roll_pitch, np.array(SPIN) / (4.0 * c)])


def wrench_jacobian(speed: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """d(T, tau_x, tau_y, tau_z)/d w (4 x 4) at the rotor speeds w: A diag(2 k w).

    At an unsaturated operating point w0 > 0 the speed command's derivative is its inverse
    (w_cmd = sqrt(A^-1 W / k)), so to first order the lag w' = (w_cmd - w)/tau_m makes the
    wrench itself lag: W' = (W_cmd - W)/tau_m, one time constant on each of T, tau_x, tau_y,
    tau_z, whatever the operating point."""
    return allocation_matrix(fp) * (2.0 * fp[FP_KT] * np.asarray(speed, dtype=float))[None, :]
