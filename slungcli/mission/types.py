"""The typed mission: frozen dataclasses (vehicle, controller, initial state, sim settings, the
real-flight parts of issue 10: rotors, drag, cable, environment, sensors; `Mission`) and
`MissionError`.

Every real-flight field defaults to "off" (None, or the paper's behaviour), so that code building
these dataclasses without them keeps working; only `Cable` defaults to the hybrid model, which
the loader gives every mission file without a `cable:` key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from slungcli.planning.reference import Delivery, Reference, Vec3

__all__ = ["Delivery"]  # re-exported: reference.delivery lives with the reference dataclasses


class MissionError(ValueError):
    """A mission file that cannot be flown, with the file and key path that are wrong."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source = source
        self.key = key
        self.message = message
        where = f"{source}: {key}: " if key else f"{source}: "
        super().__init__(where + message)


# ---------------------------------------------------------------------------------------------
# The typed mission


@dataclass(frozen=True)
class Rotors:
    """vehicle.rotors: four rotors (RotorPy's model, realism.md "Rotors and motors"): thrust
    k w^2 and yaw reaction k_m w^2 per rotor, w' = (w_cmd - w) / tau_m, w_cmd clipped to
    [min_speed_radps, max_speed_radps]; the rotor drag -w_i diag(k_d, k_d, k_z) v_i at each hub
    (v_i its air-relative velocity, body axes). All keys but the drag's are required when the
    section is present."""

    layout: str  # "x" (rotors at 45, 135, 225, 315 deg) | "plus" (0, 90, 180, 270 deg)
    arm_length_m: float
    thrust_coefficient: float  # k, N/(rad/s)^2
    torque_coefficient: float  # k_m, N m/(rad/s)^2
    min_speed_radps: float
    max_speed_radps: float
    time_constant_s: float  # tau_m, first-order motor lag
    # rotor drag -w_i diag(k_d, k_d, k_z) v_i at each hub (RotorPy's H-force, induced inflow)
    drag_coefficient: float = 0.0  # k_d, kg/rad
    inflow_coefficient: float = 0.0  # k_z, kg/rad

    @property
    def max_thrust_n(self) -> float:
        """4 k w_max^2: the most thrust the four rotors can give."""
        return 4.0 * self.thrust_coefficient * self.max_speed_radps ** 2


@dataclass(frozen=True)
class Drag:
    """vehicle.drag: each key optional (absent: no drag of that kind)."""

    # N/(m/s)^2 along body x, y, z: D = -|v_a| diag(c) v_a in the body frame (RotorPy)
    quad_coefficients: Vec3 | None = None
    # the load's 1/2 rho C_d A |v - w| (v - w) (ArduPilot SITL): needs both of these
    load_drag_coefficient: float | None = None
    load_area_m2: float | None = None


@dataclass(frozen=True)
class Winch:
    """vehicle.winch (issue 19): the cable's length l(t) is a state; the winch's speed follows
    its command with a first-order lag (time_constant_s), the command clipped to max_rate_mps,
    the acceleration to max_accel_mps2, the length kept in [min_length_m, max_length_m]."""

    min_length_m: float = 0.3
    max_length_m: float = 15.0
    max_rate_mps: float = 0.5
    max_accel_mps2: float = 0.5
    time_constant_s: float = 0.1


@dataclass(frozen=True)
class Vehicle:
    quad_mass_kg: float
    load_mass_kg: float
    cable_length_m: float
    inertia_kgm2: Vec3
    gravity_mps2: float = 9.81
    rotors: Rotors | None = None  # None: thrust and torque as commanded (the paper)
    drag: Drag | None = None  # None: no drag
    winch: Winch | None = None  # None: a cable of fixed length (cable_length_m)

    @property
    def total_mass_kg(self) -> float:
        return self.quad_mass_kg + self.load_mass_kg


@dataclass(frozen=True)
class Cable:
    # "hybrid": goes slack when the taut model's tension would be <= 0, snaps taut at full
    # length (RotorTM's jump map, realism.md); "taut": the paper's rigid link, tension may go < 0
    model: str = "hybrid"


@dataclass(frozen=True)
class Gust:
    """A 1-cosine discrete gust: (peak/2)(1 - cos(2 pi (t - start)/duration)) for start <= t <=
    start + duration (realism.md "Wind")."""

    start_s: float
    duration_s: float
    peak_mps: Vec3


# W20, the wind speed at 20 ft of each MIL-F-8785C intensity, kt (realism.md "Wind")
TURBULENCE_W20_KT = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
KNOT_MPS = 1852.0 / 3600.0  # the international knot


@dataclass(frozen=True)
class Turbulence:
    model: str = "dryden"  # MIL-F-8785C low-altitude forms
    intensity: str | None = None  # "light" | "moderate" | "severe" (W20 = 15, 30, 45 kt)
    sigma_mps: float | None = None  # or both of these given instead of intensity: the same
    length_scale_m: float | None = None  # sigma and length for u, v, w

    @property
    def w20_mps(self) -> float | None:
        """W20 of the intensity in m/s, or None when sigma_mps / length_scale_m are given."""
        if self.intensity is None:
            return None
        return TURBULENCE_W20_KT[self.intensity] * KNOT_MPS


@dataclass(frozen=True)
class Wind:
    mean_mps: Vec3 = (0.0, 0.0, 0.0)
    gusts: tuple[Gust, ...] = ()
    turbulence: Turbulence | None = None


@dataclass(frozen=True)
class Ground:
    """environment.ground (issue 19): the load's contact with the ground."""

    friction: float = 0.5  # Coulomb coefficient mu (static = kinetic)
    restitution: float = 0.0  # 0: the load stops on contact (inelastic)


@dataclass(frozen=True)
class Environment:
    air_density_kgpm3: float = 1.225  # ISA sea level
    ground_altitude_m: float | None = None  # None: no ground
    wind: Wind | None = None  # None: still air
    ground: Ground | None = None  # None: a load touching the ground crashes the run


@dataclass(frozen=True)
class Sensors:
    """What the controller sees: white noise of these standard deviations per controller
    update, and a delay (a whole number of integration steps); keys absent: 0."""

    position_noise_m: float = 0.0
    velocity_noise_mps: float = 0.0
    cable_direction_noise_rad: float = 0.0
    attitude_noise_rad: float = 0.0
    body_rate_noise_radps: float = 0.0
    delay_s: float = 0.0


@dataclass(frozen=True)
class ControllerModel:
    """controller.model: what the controller believes; None: the true value."""

    quad_mass_kg: float | None = None
    load_mass_kg: float | None = None
    cable_length_m: float | None = None


@dataclass(frozen=True)
class Controller:
    kp: Vec3  # position gains x, y, z (1/s^2, negative)
    kd: Vec3  # velocity gains x, y, z (1/s, negative)
    k_swing: float  # k_w, cable angular-velocity damping (negative)
    alpha: float  # saturation level of eq. (14), about the roll/pitch stiffness in N m/rad
    k_f: float  # saturation steepness, 1/N
    delta: float  # Delta of eq. (14), N
    k_rate: float  # k_Omega, body-rate damping, N m s/rad
    swing_damping: str = "w"  # "w": paper's k_w w terms (ERRATA sign); "rdot": -k_w r_dot form
    rate_hz: float | None = None  # None: updated at every integration step (held over it)
    model: ControllerModel | None = None  # None: the controller knows the true vehicle


@dataclass(frozen=True)
class InitialState:
    load_position_m: Vec3
    load_velocity_mps: Vec3 = (0.0, 0.0, 0.0)
    cable_direction: Vec3 = (0.0, 0.0, -1.0)
    cable_angular_velocity_radps: Vec3 = (0.0, 0.0, 0.0)
    attitude: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    body_rate_radps: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SimSettings:
    duration_s: float
    dt_s: float = 0.001
    log_rate_hz: float = 100.0
    visual_rate_hz: float | None = None  # None: the largest rate up to 25 Hz dividing the log's
    integrator: str = "rk4"
    seed: int = 0
    allow_load_above: bool = False


@dataclass(frozen=True)
class Mission:
    name: str
    vehicle: Vehicle
    controller: Controller
    reference: Reference
    initial_state: InitialState
    sim: SimSettings
    description: str = ""
    criteria: Mapping[str, Any] = field(default_factory=dict)
    cable: Cable = Cable()
    environment: Environment | None = None  # None: still air at 1.225 kg/m^3, no ground
    sensors: Sensors | None = None  # None: the controller sees the true state
    source: str = "<mission>"  # the file it came from, for messages
    # what loads but deserves a word (e.g. a load starting below the ground); one line each, not
    # part of the resolved mission (JSON, digest) and not compared
    warnings: tuple[str, ...] = field(default=(), compare=False)
    # the YAML text it was loaded from ("" when built from data): the log's mission.yaml
    # attachment, as `slung sim` stores it; not part of the resolved mission
    yaml_text: str = field(default="", compare=False, repr=False)
    # the data as given (before any default was filled in) and the digest of the mission it
    # gave: `with_values` edits this, so that every derived default (controller.k_rate,
    # sim.duration_s, initial_state.load_position_m) is derived again as an edited file's is.
    # A copy changed with dataclasses.replace no longer matches its digest and falls back to
    # the resolved mission.
    given: Mapping[str, Any] | None = field(default=None, compare=False, repr=False)
    given_digest: str = field(default="", compare=False, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The resolved mission (every default filled in), as plain JSON-able data."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name in _NOT_RESOLVED:
                continue
            value = getattr(self, f.name)
            out[f.name] = _plain(dataclasses.asdict(value) if dataclasses.is_dataclass(value)
                                 else value)
        timing = out["reference"].get("timing")
        if isinstance(timing, dict):  # a shaped timing's keys (issue 18)
            timing.pop("swing_mode", None)  # the loader's resolved mode: derived, not a key
            for name in ("shaper", "swing_frequency_radps", "swing_damping_ratio"):
                if timing.get(name) is None:  # absent: the JSON of other timings as before
                    timing.pop(name, None)
        # issue 19's keys, absent: left out, so that a mission without them keeps its digest
        for section, name in (("vehicle", "winch"), ("reference", "delivery"),
                              ("environment", "ground"), ("sim", "visual_rate_hz")):
            part = out.get(section)
            if isinstance(part, dict) and part.get(name, 0) is None:
                part.pop(name)
        return out

    def given_data(self) -> dict[str, Any]:
        """The mission as its file gives it (derived defaults left out), as plain data: what
        `with_values` edits; the resolved mission when that is not known (a mission built from
        data, or changed with dataclasses.replace since)."""
        if self.given is not None and self.given_digest == self.digest():
            return _plain(self.given)
        return self.to_dict()

    def with_values(self, values: Mapping[str, Any]) -> Mission:
        """A copy with `values` set, validated exactly like a mission file.

        `values` maps dotted keys to values: ``{"vehicle.load_mass_kg": 0.3,
        "controller.kp[2]": -4.0, "criteria.swing.peak_deg.max": 10}`` (``[i]`` indexes a
        list, from 0; under `criteria` the metric name is everything up to a final ``.max`` or
        ``.min``). The values are set in the mission as its file gives it (`given_data()`) and
        the result is validated exactly as the edited file would be: an unknown key or a bad
        value raises MissionError naming the key, and every default derived from other keys
        (`controller.k_rate` from `alpha`, `sim.duration_s` from the reference,
        `initial_state.load_position_m` from its first point) is derived again. The copy's
        `yaml_text` is the changed mission (loading it gives the copy).
        """
        return _with_values[0](self, values)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)

    def digest(self) -> str:
        """sha256 of the resolved mission: two missions fly the same iff their digests agree."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()


_NOT_RESOLVED = ("source", "warnings", "yaml_text", "given", "given_digest")

# `mission.overrides.with_values`, put here by the `slungcli.mission` package when it is imported
# (before any Mission can exist: importing this module runs the package first): the dataclass
# cannot import the validator that builds it without an import cycle
_with_values: list[Any] = []


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and hasattr(value, "dtype") and getattr(value, "ndim", 1) == 0:
        return value.item()  # a numpy number: its Python twin (YAML and JSON write those)
    return value
