"""Linear stability of the closed loop at hover (ERRATA: the paper's Lyapunov argument fails).

The closed loop is linearised numerically about hover at the mission's final point: the load at
rest there, the cable hanging (r = -e3, w = 0), the vehicle level and still. The 19 states carry
four directions that are not dynamics: |r| = 1, |q| = 1 and w . r = 0 (constraints), and the yaw
angle, which neither the controller nor the plant depends on (the law is invariant under yaw).
The Jacobian is taken in 15 local coordinates that leave those out:
  load position (3), load velocity (3), r tilt (2), w (2, perpendicular to r),
  roll/pitch rotation vector (2), body rates (3).
A mission with rotors, a controller rate, a controller model or a sensor delay is linearised by
stability_flight.py instead (motor lag, zero-order hold, delay, the equilibrium with the model
mismatch) in the same coordinates; its report also says what the check leaves out (wind, noise).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slungcli.mission import Mission, first_reference_point
from slungcli.sim.control import N_CONTROL
from slungcli.sim.kernel import control, plant_derivative
from slungcli.sim.model import N_STATE, parameters

N_REDUCED = 15
SWING_COORDS = (6, 7, 8, 9)
STABLE_MARGIN = 1e-7  # eigenvalues with real part above -margin count as not stable


@dataclass(frozen=True)
class Mode:
    eigenvalue: complex
    frequency_radps: float  # |lambda|
    damping_ratio: float  # -Re(lambda) / |lambda|
    swing_share: float  # fraction of the eigenvector in r, w


@dataclass(frozen=True)
class StabilityReport:
    hover_point_m: np.ndarray
    # (15,) complex, 1/s, largest real part first (real flight: + 4 rotors, + 4 per held command)
    eigenvalues: np.ndarray
    modes: tuple[Mode, ...]
    swing_mode: Mode
    stable: bool
    max_real_part: float
    # real flight (stability_flight.py): None for the paper's model
    flight: object | None = None  # stability_flight.FlightCheck
    left_out: tuple[str, ...] = field(default=())  # e.g. "wind (mean 3 m/s)", "sensor noise"
    drag: bool = False  # the mission has drag (no linear term at hover in still air)


def thrust_to_weight(mission: Mission) -> float | None:
    """4 k w_max^2 / ((m_q + m_l) g): the most the rotors give over the weight they must carry at
    hover; None without rotors (the paper's model gives whatever thrust is asked). Below 1 there
    is no hover to linearise about: `slung check` says NOT FLYABLE instead."""
    rotors = mission.vehicle.rotors
    if rotors is None:
        return None
    return rotors.max_thrust_n / (mission.vehicle.total_mass_kg * mission.vehicle.gravity_mps2)


def hover_point(mission: Mission) -> np.ndarray:
    ref = mission.reference
    if ref.kind == "hover":
        return np.asarray(ref.position_m, dtype=float)
    if ref.kind == "waypoints":
        return np.asarray(ref.waypoints_m[-1], dtype=float)
    return np.asarray(getattr(ref, "final_m", first_reference_point(ref)), dtype=float)


def _full_state(point: np.ndarray, d: np.ndarray) -> np.ndarray:
    x = np.zeros(N_STATE)
    x[0:3] = point + d[0:3]
    x[3:6] = d[3:6]
    r = np.array([d[6], d[7], -1.0])
    r /= np.linalg.norm(r)
    x[6:9] = r
    w = np.array([d[8], d[9], 0.0])
    x[9:12] = w - (w @ r) * r
    half = 0.5 * np.array([d[10], d[11], 0.0])
    angle = np.linalg.norm(half)
    if angle > 0:
        x[12] = np.cos(angle)
        x[13:16] = np.sin(angle) * half / angle
    else:
        x[12] = 1.0
    x[16:19] = d[12:15]
    return x


def _reduced_derivative(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    out = np.zeros(N_REDUCED)
    out[0:6] = dx[0:6]
    # at r near -e3, the tangent coordinates of r are its x, y parts
    out[6:8] = dx[6:8]
    out[8:10] = dx[9:11]
    # rotation vector rate: 2 vec(q* (x) q_dot) for small rotations
    q0, qv = x[12], x[13:16]
    dq0, dqv = dx[12], dx[13:16]
    rate = 2.0 * (q0 * dqv - dq0 * qv - np.cross(qv, dqv))
    out[10:12] = rate[0:2]
    out[12:15] = dx[16:19]
    return out


def closed_loop(mission: Mission, point: np.ndarray):
    """f(d) for the reduced coordinates d about hover at `point`, with the reference held there."""
    p = parameters(mission.vehicle, mission.controller).vector
    ref = np.zeros(9)
    ref[0:3] = point
    u = np.zeros(N_CONTROL)
    dx = np.zeros(N_STATE)

    def f(d: np.ndarray) -> np.ndarray:
        x = _full_state(point, d)
        control(x, ref, p, u)
        plant_derivative(x, u[6], u[7], u[8], u[9], p, dx)
        return _reduced_derivative(x, dx)

    return f


def jacobian(f, n: int = N_REDUCED, eps: float = 1e-6) -> np.ndarray:
    """Central differences (error O(eps^2))."""
    A = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        A[:, j] = (f(e) - f(-e)) / (2.0 * eps)
    return A


def modes_of(values: np.ndarray, vectors: np.ndarray) -> tuple[tuple[Mode, ...], Mode]:
    """The modes of eigenvalues s (sorted) and their eigenvectors in the reduced coordinates
    (first rows), and the swing mode: the oscillatory one with the largest share in r, w."""
    modes = []
    for k, lam in enumerate(values):
        v = np.abs(vectors[:, k]) ** 2
        share = float(v[list(SWING_COORDS)].sum() / v.sum())
        mag = abs(lam)
        zeta = float(-lam.real / mag) if mag > 0 else 1.0
        modes.append(Mode(complex(lam), float(mag), zeta, share))
    oscillatory = [m for m in modes if m.eigenvalue.imag > 1e-9]
    candidates = oscillatory or [m for m in modes]
    swing = max(candidates, key=lambda m: m.swing_share)
    return tuple(modes), swing


def lowered_mission(mission: Mission) -> Mission | None:
    """A delivery mission (issue 19) at the bottom of its lowering, or None for any other: the
    cable at its longest taut length, l0 + min(lower_m, the final point's height above the
    ground), the load hanging that much lower below the same quadrotor, held there (a hover
    reference; the ground, the delivery and its winch target are not part of a linearisation)."""
    delivery = getattr(mission.reference, "delivery", None)
    if delivery is None:
        return None
    point = hover_point(mission)
    ground = mission.environment.ground_altitude_m if mission.environment else None
    drop = delivery.lower_m if ground is None else min(delivery.lower_m, point[2] - ground)
    length = mission.vehicle.cable_length_m + drop
    return mission.with_values({
        "vehicle.cable_length_m": length,
        "reference": {"kind": "hover", "position_m": [float(point[0]), float(point[1]),
                                                      float(point[2] - drop)]},
        "environment.ground_altitude_m": None, "environment.ground": None,
        "initial_state.load_position_m": [float(point[0]), float(point[1]),
                                          float(point[2] - drop)],
    })


def check_hover(mission: Mission) -> StabilityReport:
    point = hover_point(mission)
    from slungcli.sim import stability_flight

    if stability_flight.needs_flight_check(mission):
        values, vectors, flight = stability_flight.check_flight(
            mission, point, (_full_state, _reduced_derivative))
        modes, swing = modes_of(values, vectors)
        max_re = float(values.real.max())
        # a hover the rotors cannot hold (its allocation clipped) is not stable, whatever the
        # linearisation at the clipped commands says
        stable = max_re < -STABLE_MARGIN and not flight.hover_saturated
        return StabilityReport(point, values, modes, swing, stable, max_re, flight=flight,
                               left_out=stability_flight.left_out(mission),
                               drag=stability_flight.has_drag(mission))
    f = closed_loop(mission, point)
    residual = np.abs(f(np.zeros(N_REDUCED))).max()
    if residual > 1e-9:
        raise RuntimeError(f"hover is not an equilibrium of the closed loop (residual "
                           f"{residual:.3g})")
    A = jacobian(f)
    values, vectors = np.linalg.eig(A)
    order = np.argsort(-values.real)
    values, vectors = values[order], vectors[:, order]
    modes, swing = modes_of(values, vectors)
    max_re = float(values.real.max())
    return StabilityReport(point, values, modes, swing, max_re < -STABLE_MARGIN, max_re,
                           left_out=stability_flight.left_out(mission),
                           drag=stability_flight.has_drag(mission))
