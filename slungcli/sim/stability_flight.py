"""The hover check of a real flight (issue 10): motor lag, a digital controller, a sensor delay and
the controller's model mismatch in the linearisation; wind and noise left out.

The plant is sim/flight_plant.flight_derivative with the cable taut (a hybrid cable is taut at
hover: its tension is the weight of the load), in the 15 reduced coordinates of stability.py plus,
with vehicle.rotors, the four rotor speeds (w' = (w_cmd - w) / tau_m). Its input is what the
controller holds between updates: the four rotor speed commands (allocate's, sim/rotors.py) with
rotors, else the thrust and torque. The controller is control.control with the controller's own
parameters (controller_parameters: controller.model's masses and cable length) and, with sensors,
sees the state through flight_plant.measure with the noise set to zero (its cable rate is
r x (v_l - v_q) / l_model, so a wrong cable length scales the rate it sees).

Equilibrium: with a model mismatch the loop does not settle at the reference (a wrong total mass
leaves an altitude offset: T = m_c (g + kp_z e_z) must carry m g, so e_z = (m - m_c) g /
(m_c kp_z)); it is solved for numerically (scipy.optimize.root on the reduced state, the rotors at
the allocation of the controller's command there) and the loop is linearised there.

Time: without controller.rate_hz and without a sensor delay the controller is taken as continuous
(as stability.py: A + B K). With either, the closed loop is a sampled-data system: the linearised
plant is discretised with a zero-order hold (expm of [[A, B], [0, 0]] t), the controller's output
is computed from the sampled (delayed) state and held over the control period T_c = N dt (N =
control_every). The sensor delay D (whole integration steps, FP_DELAY_STEPS) is modelled at the
step level, exactly as the loop's ring buffer has it: write D = Q N - s (Q = ceil(D / N), 0 <= s <
N); the update of period k reads the state s steps into period k - Q. The controller is static, so
delaying its input is delaying its output: the lifted state is [x_k, p_{k-1}, ..., p_{k-Q}] with
p_j = K x(j N + s) the command computed from period j's sample, applied in period j + Q:
  x_{k+1} = Phi(T_c) x_k + Gamma(T_c) p_{k-Q},   p_k = K (Phi(s dt) x_k + Gamma(s dt) p_{k-Q}).
Its eigenvalues z are stable iff |z| < 1; they are reported as s = ln(z) / T_c as well, so that the
largest real part and the swing mode keep their continuous-time meaning.

Drag: quadratic in the airspeed, so at hover in still air its linearisation is zero (left in the
plant, it changes nothing). The rotors' drag (vehicle.rotors.drag_coefficient, inflow_coefficient:
-w_i diag(k_d, k_d, k_z) v_i at each hub) is linear in the hubs' air velocity: it is in the plant
and in the linearisation, damping the translation (4 w k_d, 4 w k_z per m/s) and the body rates
(the hubs' velocity Omega x r_i, with its moment r_i x H_i). Wind (mean, gusts, turbulence)
and sensor noise are left out: the check is about the still-air equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slungcli.mission import Mission

# The lifted state grows by N_INPUT per control period of sensor delay, and its eigenvalues
# cost O(size^3) time and O(size^2) memory: at most MAX_DELAY_PERIODS periods (a lifted state of
# at most 19 + 4 x 100 = 419: 1.4 MB a matrix, ~0.5 s on one core), else the check is refused
# in one line (a delay of 1 s at a 1 kHz controller would be 4015 states: 63 s and ~1 GB).
MAX_DELAY_PERIODS = 100


class HoverCheckError(ValueError):
    """The hover check cannot be made for this mission (bad input: one line naming the key)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key, self.message = key, message


N_INPUT = 4  # held between updates: rotor speed commands, or (T, tau_x, tau_y, tau_z)
ZERO_Z = 1e-12  # |z| below this: a mode of the delay line with no dynamics (s = -inf)


@dataclass(frozen=True)
class FlightCheck:
    """What the real-flight linearisation adds to a StabilityReport."""

    discrete: bool
    control_period_s: float  # T_c (dt when the controller runs at every step)
    control_every: int  # integration steps per update
    delay_steps: int  # sensor delay D, integration steps
    delay_s: float
    delay_periods: int  # Q = ceil(D / N): held commands in flight
    z_eigenvalues: np.ndarray  # the period map's (empty when continuous), largest |z| first
    max_abs_z: float  # nan when continuous
    n_states: int  # of the linear model (15, + 4 rotors, + 4 Q delay)
    motor_time_constant_s: float | None  # None: no rotors
    hover_speed_radps: float | None
    hover_saturated: bool  # the allocation at the equilibrium clips (no linear hover there)
    reference_m: np.ndarray
    equilibrium_m: np.ndarray  # where the load settles
    offset_m: np.ndarray  # equilibrium - reference
    model_mismatch: tuple[str, ...]  # e.g. "load_mass_kg 0.2 (true 0.146)"
    zero_modes: int  # |z| < ZERO_Z (delay line), not in the eigenvalue list
    rotor_drag: tuple[float, float] | None = None  # (k_d, k_z), kg/rad; None: no rotor drag


def needs_flight_check(mission: Mission) -> bool:
    """Whether the linearisation differs from stability.py's: rotors, a controller rate, a
    controller model or a sensor delay. (Drag, wind, noise, ground, a hybrid cable: same
    linearisation, the notes of `left_out` aside.)"""
    from slungcli.sim.flight import FP_DELAY_STEPS, FP_SENSORS
    from slungcli.sim.flight_setup import flight_parameters

    c = mission.controller
    if getattr(mission.vehicle, "rotors", None) is not None:
        return True
    if getattr(c, "rate_hz", None) is not None or _mismatch(mission):
        return True
    if getattr(mission, "sensors", None) is not None:
        fp = flight_parameters(mission)
        return bool(fp[FP_SENSORS] and fp[FP_DELAY_STEPS] > 0)
    return False


def _mismatch(mission: Mission) -> tuple[str, ...]:
    model = getattr(mission.controller, "model", None)
    if model is None:
        return ()
    out = []
    for name in ("quad_mass_kg", "load_mass_kg", "cable_length_m"):
        believed, true = getattr(model, name, None), getattr(mission.vehicle, name)
        if believed is not None and believed != true:
            out.append(f"{name} {believed:g} (true {true:g})")
    return tuple(out)


def left_out(mission: Mission) -> tuple[str, ...]:
    """What the hover check leaves out of the mission, one phrase each ("wind (mean 3 m/s,
    1 gust, Dryden moderate)", "sensor noise"); empty when nothing is."""
    out = []
    env = getattr(mission, "environment", None)
    wind = getattr(env, "wind", None) if env is not None else None
    if wind is not None:
        parts = []
        mean = float(np.linalg.norm(wind.mean_mps))
        if mean > 0.0:
            parts.append(f"mean {mean:g} m/s")
        if wind.gusts:
            parts.append(f"{len(wind.gusts)} gust" + ("s" if len(wind.gusts) > 1 else ""))
        turbulence = wind.turbulence
        if turbulence is not None:
            level = (turbulence.intensity if turbulence.intensity is not None
                     else f"sigma {turbulence.sigma_mps:g} m/s")
            parts.append(f"Dryden {level}")
        if parts:
            out.append("wind (" + ", ".join(parts) + ")")
    sensors = getattr(mission, "sensors", None)
    if sensors is not None and any(
            getattr(sensors, k) > 0.0 for k in ("position_noise_m", "velocity_noise_mps",
                                                "cable_direction_noise_rad",
                                                "attitude_noise_rad", "body_rate_noise_radps")):
        out.append("sensor noise")
    return tuple(out)


def has_drag(mission: Mission) -> bool:
    from slungcli.sim.flight import FP_DRAG
    from slungcli.sim.flight_setup import flight_parameters

    return bool(flight_parameters(mission)[FP_DRAG])


class _Loop:
    """The plant f(d, w, v) and the controller g(d) in reduced coordinates d (15) about the
    reference, w the rotor speeds (4, with rotors), v the held input (4). `chart`: stability.py's
    (full_state, reduced_derivative) of those coordinates (passed in: stability.py imports this
    module, not the other way round)."""

    def __init__(self, mission: Mission, reference_m: np.ndarray, chart) -> None:
        from slungcli.sim.flight import FP_ROTORS, FP_SENSORS, N_FLIGHT_STATE
        from slungcli.sim.flight_setup import controller_parameters, flight_parameters
        from slungcli.sim.model import P_L, parameters

        self.mission = mission
        self.full_state, self.reduced_derivative = chart
        self.point = reference_m
        self.p = parameters(mission.vehicle, mission.controller).vector
        self.pc = controller_parameters(mission)
        self.fp = flight_parameters(mission)
        self.rotors = bool(self.fp[FP_ROTORS])
        self.sensors = bool(self.fp[FP_SENSORS])
        self.l_true, self.l_model = float(self.p[P_L]), float(self.pc[P_L])
        self.n = 15 + (4 if self.rotors else 0)
        self.ref = np.zeros(9)
        self.ref[0:3] = reference_m
        self.x = np.zeros(N_FLIGHT_STATE)
        self.dx = np.zeros(N_FLIGHT_STATE)
        self.u = np.zeros(10)
        self.uc = np.zeros(10)
        self.cmd = np.zeros(4)
        self.wind = np.zeros(6)
        self.noise = np.zeros(18)
        self.view = np.zeros(22)
        self.measured = np.zeros(22)
        self.saturated = 0

    def _state(self, d: np.ndarray) -> np.ndarray:
        from slungcli.sim.flight_plant import quad_slots_from_taut

        self.x[:19] = self.full_state(self.point, d[:15])
        self.x[29] = self.l_true  # the winch's length (issue 19), at rest
        quad_slots_from_taut(self.x, self.l_true)
        return self.x

    def f(self, d: np.ndarray, w: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The reduced derivative (n) with rotor speeds w and the held input v."""
        from slungcli.sim.winch import any_flight_derivative

        x = self._state(d)
        if self.rotors:
            x[25:29] = w
            speed_cmd, self.u[6:10] = v, 0.0
        else:
            speed_cmd, self.u[6:10] = self.cmd, v
        any_flight_derivative(x, self.u, speed_cmd, self.wind, 0, self.p, self.fp, self.dx)
        out = self.reduced_derivative(x, self.dx[:19])
        return np.concatenate([out, self.dx[25:29]]) if self.rotors else out

    def g(self, d: np.ndarray) -> np.ndarray:
        """The held input the controller computes from the (undelayed, noise-free) state d."""
        from slungcli.sim.flight_plant import measure
        from slungcli.sim.kernel import control

        x = self._state(d)
        if self.sensors:
            self.view[:19], self.view[19:22] = x[:19], x[22:25]
            measure(self.view, self.noise, self.fp, self.l_model, self.measured)
            control(np.ascontiguousarray(self.measured[:19]), self.ref, self.pc, self.uc)
        else:
            control(np.ascontiguousarray(x[:19]), self.ref, self.pc, self.uc)
        if not self.rotors:
            return self.uc[6:10].copy()
        from slungcli.sim.rotors import allocate

        out = np.zeros(4)
        self.saturated = allocate(self.uc[6], self.uc[7], self.uc[8], self.uc[9], self.fp, out)
        return out

    def settled(self, d: np.ndarray) -> np.ndarray:
        """The reduced derivative with the rotors at their commands (their lag at rest)."""
        v = self.g(d)
        return self.f(d, v, v)[:15]


def _jacobian(fun, x0: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central differences, steps relative to |x| (rotor speeds are hundreds of rad/s)."""
    cols = []
    for j in range(x0.shape[0]):
        h = eps * max(1.0, abs(x0[j]))
        e = np.zeros_like(x0)
        e[j] = h
        cols.append((fun(x0 + e) - fun(x0 - e)) / (2.0 * h))
    return np.column_stack(cols)


def _zoh(A: np.ndarray, B: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi = e^{A t}, Gamma = int_0^t e^{A s} ds B: the exact step of x' = A x + B v, v held."""
    from scipy.linalg import expm

    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, B
    e = expm(aug * t)
    return e[:n, :n], e[:n, n:]


def period_map(A: np.ndarray, B: np.ndarray, K: np.ndarray, dt: float, every: int,
               delay_steps: int) -> np.ndarray:
    """The lifted map over one control period (module docstring): [x_k, p_{k-1}..p_{k-Q}]."""
    n, m = B.shape
    T_c = every * dt
    phi, gamma = _zoh(A, B, T_c)
    if delay_steps == 0:
        return phi + gamma @ K
    q = -(-delay_steps // every)  # ceil
    s = q * every - delay_steps
    phi_s, gamma_s = _zoh(A, B, s * dt) if s else (np.eye(n), np.zeros((n, m)))
    size = n + m * q
    M = np.zeros((size, size))
    last = slice(n + m * (q - 1), n + m * q)  # p_{k-Q}: the command applied now
    M[:n, :n] = phi
    M[:n, last] = gamma
    M[n:n + m, :n] = K @ phi_s
    M[n:n + m, last] += K @ gamma_s
    for j in range(1, q):  # shift p_{k-j} -> p_{k-j-1}
        M[n + m * j:n + m * (j + 1), n + m * (j - 1):n + m * j] = np.eye(m)
    return M


def linearise(mission: Mission, reference_m: np.ndarray, chart):
    """(A, B, K, loop, d_eq, v_eq) at the closed loop's equilibrium: x' = A x + B v, v = K x."""
    loop = _Loop(mission, reference_m, chart)
    d_eq = np.zeros(15)
    residual = float(np.abs(loop.settled(d_eq)).max())
    if loop.rotors and _cannot_hover(mission, loop.fp):
        pass  # no equilibrium: linearised at the reference with the clipped commands, unstable
    elif residual > 1e-9:
        from scipy.optimize import root

        sol = root(loop.settled, d_eq, method="hybr", options={"xtol": 1e-13})
        d_eq = sol.x
        residual = float(np.abs(loop.settled(d_eq)).max())
        if not residual <= 1e-9:
            raise HoverCheckError("controller.model", f"the closed loop with the controller's "
                                  f"model has no hover equilibrium (residual {residual:.3g}): "
                                  f"the model is too far from the vehicle to hover")
        if np.abs(d_eq[3:]).max() > 1e-6:
            raise HoverCheckError("controller.model", "the closed loop's hover equilibrium "
                                  "with the controller's model is not at rest and level")
        d_eq[3:] = 0.0  # the chart of stability.py is exact for positions only
    v_eq = loop.g(d_eq)
    if loop.rotors:
        w_eq = v_eq.copy()
        z = np.concatenate([d_eq, w_eq])

        def plant_x(zz: np.ndarray) -> np.ndarray:
            return loop.f(zz[:15], zz[15:], v_eq)

        def ctrl_x(zz: np.ndarray) -> np.ndarray:
            return loop.g(zz)
    else:
        z = d_eq

        def plant_x(zz: np.ndarray) -> np.ndarray:
            return loop.f(zz, v_eq, v_eq)

        def ctrl_x(zz: np.ndarray) -> np.ndarray:
            return loop.g(zz)

    A = _jacobian(plant_x, z)
    B = _jacobian(lambda vv: loop.f(d_eq, z[15:] if loop.rotors else vv, vv), v_eq)
    K = np.zeros((N_INPUT, z.shape[0]))
    K[:, :15] = _jacobian(ctrl_x, z[:15])  # the controller does not see the rotor speeds
    loop.g(d_eq)  # leaves loop.saturated at the equilibrium's
    return A, B, K, loop, d_eq, v_eq


def _rotor_drag(fp: np.ndarray) -> tuple[float, float] | None:
    from slungcli.sim.flight import FP_ROTOR_KD, FP_ROTOR_KZ

    kd, kz = float(fp[FP_ROTOR_KD]), float(fp[FP_ROTOR_KZ])
    return (kd, kz) if kd != 0.0 or kz != 0.0 else None


def _cannot_hover(mission: Mission, fp: np.ndarray) -> bool:
    """The weight outside the four rotors' thrust range [4 k w_min^2, 4 k w_max^2]: no hover."""
    from slungcli.sim.rotors import rotor_thrust_limits_n

    f_min, f_max = rotor_thrust_limits_n(fp)
    weight_n = mission.vehicle.total_mass_kg * mission.vehicle.gravity_mps2
    return not 4.0 * f_min <= weight_n <= 4.0 * f_max


def _sorted_eig(M: np.ndarray, key) -> tuple[np.ndarray, np.ndarray]:
    values, vectors = np.linalg.eig(M)
    order = np.argsort(key(values))
    return values[order], vectors[:, order]


def check_flight(mission: Mission, reference_m: np.ndarray, chart
                 ) -> tuple[np.ndarray, np.ndarray, FlightCheck]:
    """The linearisation of a real-flight mission (module docstring): the eigenvalues s (1/s,
    largest real part first; ln(z)/T_c when discrete, the modes at z = 0 left out), their
    eigenvectors' first 15 rows (the reduced coordinates) and the FlightCheck."""
    from slungcli.sim.flight import FP_DELAY_STEPS, FP_SENSORS, FP_TAU_S
    from slungcli.sim.flight_setup import control_every

    A, B, K, loop, d_eq, v_eq = linearise(mission, reference_m, chart)
    dt = mission.sim.dt_s
    every = control_every(mission)
    delay = int(loop.fp[FP_DELAY_STEPS]) if loop.fp[FP_SENSORS] else 0
    discrete = getattr(mission.controller, "rate_hz", None) is not None or delay > 0
    T_c = every * dt
    zero_modes = 0
    periods = -(-delay // every)
    if discrete and periods > MAX_DELAY_PERIODS:
        raise HoverCheckError("sensors.delay_s", f"{delay * dt:g} s is {periods} control "
                              f"periods of {T_c:g} s: the hover check models at most "
                              f"{MAX_DELAY_PERIODS} (its state grows by {N_INPUT} a period); "
                              f"give a shorter delay or a lower controller.rate_hz")
    if discrete:
        M = period_map(A, B, K, dt, every, delay)
        z, vectors = _sorted_eig(M, lambda v: -np.abs(v))
        keep = np.abs(z) >= ZERO_Z
        zero_modes = int((~keep).sum())
        z_all = z
        z, vectors = z[keep], vectors[:, keep]
        s = np.log(z) / T_c
        max_abs_z = float(np.abs(z_all).max())
        order = np.argsort(-s.real, kind="stable")
        s, vectors = s[order], vectors[:, order]
        n_states = len(z_all)
    else:
        s, vectors = _sorted_eig(A + B @ K, lambda v: -v.real)
        z_all, max_abs_z = np.zeros(0, complex), float("nan")
        n_states = int(vectors.shape[0])
    equilibrium = reference_m + d_eq[0:3]
    tau = float(loop.fp[FP_TAU_S]) if loop.rotors else None
    flight = FlightCheck(
        discrete=discrete, control_period_s=T_c, control_every=every, delay_steps=delay,
        delay_s=delay * dt, delay_periods=-(-delay // every) if discrete else 0,
        z_eigenvalues=z_all, max_abs_z=max_abs_z, n_states=n_states,
        motor_time_constant_s=tau,
        hover_speed_radps=float(v_eq.mean()) if loop.rotors else None,
        hover_saturated=bool(loop.saturated), reference_m=reference_m,
        equilibrium_m=equilibrium, offset_m=equilibrium - reference_m,
        model_mismatch=_mismatch(mission), zero_modes=zero_modes,
        rotor_drag=_rotor_drag(loop.fp) if loop.rotors else None)
    # the swing share over the 15 reduced coordinates (rotor speeds are in rad/s, hundreds)
    return s, vectors[:15], flight
