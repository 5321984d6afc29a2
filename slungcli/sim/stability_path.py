"""The closed loop linearised along a planned path (`slung check --along-path`, issue 18).

At a sample t_k of the reference (p, v, a), the loop is frozen: the reference is taken to go on
at that velocity and acceleration, p(t) = p + v t + a t^2 / 2. The controller reads only the
errors to the reference and gravity is uniform, so in coordinates relative to that reference
the loop is time-invariant and has an equilibrium, the trim: the load on the reference, the
cable hanging along about -(a + g e3), the vehicle tilted to carry it. It is found by Newton's
method and the loop is linearised there, in the hover check's 15 coordinates:
  load position and velocity errors (6), the cable's tangent coordinates (-r_x/r_z, -r_y/r_z),
  w (its x, y parts before projection), the roll/pitch rotation vector (2), body rates (3).
The coordinates' derivatives are taken through the chart itself (so the eigenvalues are those
of the loop, at any tilt, not of the chart's scaling). Frozen time is a heuristic: a loop
stable at every frozen instant can still be unstable along a fast trajectory, and one unstable
at an instant need not diverge in flight; the warning says where to look.

The paper's model only: rotors, a controller rate, a sensor delay, a controller model and drag
(which, quadratic in airspeed, does have a linear term away from hover) are left out here, and
said so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slungcli.mission import Mission
from slungcli.sim.control import N_CONTROL
from slungcli.sim.kernel import control, plant_derivative
from slungcli.sim.model import N_STATE, parameters
from slungcli.sim.stability import N_REDUCED, STABLE_MARGIN, Mode, jacobian, modes_of

DEFAULT_SAMPLES = 25
TRIM_TOLERANCE = 1e-10  # |f(trim)|, the equilibrium's residual in the reduced coordinates


@dataclass(frozen=True)
class PathPoint:
    t_s: float
    speed_mps: float
    accel_mps2: float
    max_real_part: float
    swing_mode: Mode
    stable: bool
    tilt_deg: float  # the trim's vehicle tilt
    cable_angle_deg: float  # the trim's cable angle from the vertical


@dataclass(frozen=True)
class PathCheck:
    points: tuple[PathPoint, ...]
    duration_s: float
    left_out: tuple[str, ...]

    @property
    def stable(self) -> bool:
        return all(p.stable for p in self.points)

    @property
    def unstable_spans_s(self) -> list[tuple[float, float]]:
        """[t_first, t_last] of each run of consecutive unstable samples."""
        spans: list[tuple[float, float]] = []
        for p in self.points:
            if p.stable:
                continue
            if spans and spans[-1][1] == self._previous(p):
                spans[-1] = (spans[-1][0], p.t_s)
            else:
                spans.append((p.t_s, p.t_s))
        return spans

    def _previous(self, point: PathPoint) -> float | None:
        times = [p.t_s for p in self.points]
        k = times.index(point.t_s)
        return times[k - 1] if k > 0 else None


def _state(ref: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The full state at reduced coordinates d relative to the reference (p, v, a)."""
    x = np.zeros(N_STATE)
    x[0:3] = ref[0:3] + d[0:3]
    x[3:6] = ref[3:6] + d[3:6]
    r = np.array([d[6], d[7], -1.0])
    r /= np.linalg.norm(r)
    x[6:9] = r
    w = np.array([d[8], d[9], 0.0])
    x[9:12] = w - (w @ r) * r
    half = 0.5 * np.array([d[10], d[11], 0.0])
    angle = np.linalg.norm(half)
    x[12] = np.cos(angle)
    if angle > 0:
        x[13:16] = np.sin(angle) * half / angle
    x[16:19] = d[12:15]
    return x


def _chart(ref: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The inverse of `_state` (the yaw part of the attitude dropped, as the hover check does)."""
    d = np.zeros(N_REDUCED)
    d[0:3] = x[0:3] - ref[0:3]
    d[3:6] = x[3:6] - ref[3:6]
    r = x[6:9] / np.linalg.norm(x[6:9])
    d[6], d[7] = -r[0] / r[2], -r[1] / r[2]
    w = x[9:12]
    c = -w[2] / r[2]  # [d8, d9, 0] = w + c r
    d[8], d[9] = w[0] + c * r[0], w[1] + c * r[1]
    q = x[12:16] / np.linalg.norm(x[12:16])
    qv = np.array([q[1], q[2], 0.0])
    s = np.linalg.norm(qv)
    if s > 0:
        d[10:12] = (2.0 * np.arctan2(s, q[0]) * qv / s)[0:2]
    d[12:15] = x[16:19]
    return d


def frozen_loop(mission: Mission, ref: np.ndarray):
    """f(d): the reduced coordinates' derivative relative to the frozen reference `ref`."""
    p = parameters(mission.vehicle, mission.controller).vector
    u = np.zeros(N_CONTROL)
    dx = np.zeros(N_STATE)
    moving = np.zeros(9)  # the reference's own motion, in the state's layout
    moving[0:3] = ref[3:6]
    moving[3:6] = ref[6:9]

    def f(d: np.ndarray) -> np.ndarray:
        x = _state(ref, d)
        control(x, ref, p, u)
        plant_derivative(x, u[6], u[7], u[8], u[9], p, dx)
        # d(chart)/dt along dx, minus the reference's motion (the chart's first 6 coordinates
        # are errors to a reference moving at v with acceleration a)
        h = 1e-6
        out = (_chart(ref, x + h * dx) - _chart(ref, x - h * dx)) / (2.0 * h)
        out[0:6] = dx[0:6] - moving[0:6]
        return out

    return f


def _trim(f, ref: np.ndarray, g: float) -> np.ndarray:
    """Newton from the quasi-static guess: the cable and the thrust along a + g e3."""
    lift = ref[6:9] + np.array([0.0, 0.0, g])
    r = -lift / np.linalg.norm(lift)
    d = np.zeros(N_REDUCED)
    d[6], d[7] = -r[0] / r[2], -r[1] / r[2]
    b3 = -r
    axis = np.cross([0.0, 0.0, 1.0], b3)
    s = np.linalg.norm(axis)
    if s > 0:
        d[10:12] = (np.arctan2(s, b3[2]) * axis / s)[0:2]
    for _ in range(30):
        residual = f(d)
        if np.abs(residual).max() < TRIM_TOLERANCE:
            return d
        d = d - np.linalg.lstsq(jacobian(f), residual, rcond=None)[0]
    if np.abs(f(d)).max() > 1e-7:
        raise RuntimeError(f"no trim found along the path (residual {np.abs(f(d)).max():.3g})")
    return d


def check_along_path(mission: Mission, samples: int = DEFAULT_SAMPLES) -> PathCheck:
    """The loop linearised at `samples` evenly spaced times of the planned reference, the end
    included (a path mission only)."""
    from slungcli.planning.path import plan_path
    from slungcli.sim import stability_flight
    from slungcli.sim.shaped_mode import resolved

    traj = plan_path(resolved(mission).reference, mission.vehicle)
    times = np.linspace(0.0, traj.duration_s, samples)
    pos, vel, acc = traj.evaluate(times)
    points = []
    for k, t in enumerate(times):
        ref = np.concatenate([pos[k], vel[k], acc[k]])
        f = frozen_loop(mission, ref)
        d = _trim(f, ref, mission.vehicle.gravity_mps2)
        A = jacobian(lambda e, d=d, f=f: f(d + e))
        values, vectors = np.linalg.eig(A)
        order = np.argsort(-values.real)
        values, vectors = values[order], vectors[:, order]
        _, swing = modes_of(values, vectors)
        max_re = float(values.real.max())
        x = _state(ref, d)
        tilt = float(np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x[13]**2 + x[14]**2), -1, 1))))
        cable = float(np.degrees(np.arccos(np.clip(-x[8], -1.0, 1.0))))
        points.append(PathPoint(float(t), float(np.linalg.norm(vel[k])),
                                float(np.linalg.norm(acc[k])), max_re, swing,
                                max_re < -STABLE_MARGIN, tilt, cable))
    left = list(stability_flight.left_out(mission))
    if stability_flight.has_drag(mission):  # quadratic in airspeed: it has a linear term here
        left.insert(0, "drag")
    if stability_flight.needs_flight_check(mission):
        left.insert(0, "rotors, controller rate, sensor delay and controller model (the paper's "
                    "continuous model is linearised; `slung check` has them at hover)")
    return PathCheck(tuple(points), traj.duration_s, tuple(left))


def along_path_figure_png(name: str, check: PathCheck) -> bytes:
    """The largest real part (unstable samples shaded), and the swing mode's frequency and
    damping ratio, against the reference's time."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([p.t_s for p in check.points])
    re = np.array([p.max_real_part for p in check.points])
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 8), dpi=100, sharex=True)
    fig.suptitle(f"{name}: closed loop linearised along the path (frozen time, trim at the "
                 f"reference's acceleration)")
    a1.plot(t, re, "o-", ms=3, color="C0")
    a1.axhline(0.0, color="k", lw=0.8)
    for lo, hi in check.unstable_spans_s:
        a1.axvspan(lo, hi, color="C3", alpha=0.25, lw=0)
    a1.set_ylabel("largest Re(lambda) [1/s]")
    a2.plot(t, [p.swing_mode.frequency_radps for p in check.points], "o-", ms=3, color="C1")
    a2.set_ylabel("swing mode |lambda| [rad/s]")
    a3.plot(t, [p.swing_mode.damping_ratio for p in check.points], "o-", ms=3, color="C2")
    a3.set_ylabel("swing damping ratio")
    a3.set_xlabel("reference time [s]")
    for ax in (a1, a2, a3):
        ax.grid(alpha=0.3)
        ax.axvline(check.duration_s, color="0.5", ls=":", lw=1)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()
