"""From a mission to the real-flight inputs of the loop (sim/flight.py's layouts): the flight
parameters, the controller's model, the initial extended state, and, chunk by chunk, the wind of
the mean and the gusts and the seeded random numbers of the turbulence and the sensors.

Random numbers: numpy's PCG64, one stream per source spawned from `sim.seed`
(SeedSequence(seed).spawn), drawn in step order chunk after chunk: the same seed gives the same
numbers for any chunking, and switching the sensors on does not change the turbulence.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from slungcli.mission import Mission
from slungcli.sim.flight import (
    FP_ARM_M,
    FP_CLIMB_M,
    FP_CLIMB_STEPS,
    FP_CONTACT,
    FP_CONTROL_EVERY,
    FP_CQX,
    FP_CQY,
    FP_CQZ,
    FP_DELAY_STEPS,
    FP_DELIVERY,
    FP_DRAG,
    FP_FINAL_STEP,
    FP_FRICTION,
    FP_GROUND,
    FP_GROUND_Z,
    FP_HYBRID,
    FP_KM,
    FP_KT,
    FP_LOAD_DRAG,
    FP_LOWER_M,
    FP_ON,
    FP_PLUS,
    FP_RELEASE,
    FP_RELEASED_STEPS,
    FP_REST_STEPS,
    FP_RESTITUTION,
    FP_RHO,
    FP_ROTOR_KD,
    FP_ROTOR_KZ,
    FP_ROTORS,
    FP_SENSORS,
    FP_SETTLE_COS,
    FP_SIG_ATT,
    FP_SIG_DIR,
    FP_SIG_POS,
    FP_SIG_RATE,
    FP_SIG_VEL,
    FP_STEP_S,
    FP_TAU_S,
    FP_TURB_DIR_X,
    FP_TURB_DIR_Y,
    FP_TURB_LENGTH,
    FP_TURB_SIGMA,
    FP_TURB_W20,
    FP_TURBULENCE,
    FP_WINCH,
    FP_WINCH_ACCEL,
    FP_WINCH_MAX,
    FP_WINCH_MIN,
    FP_WINCH_RATE,
    FP_WINCH_TAU,
    FP_WIND,
    FP_WMAX,
    FP_WMIN,
    N_FLIGHT_LOG,
    N_FLIGHT_STATE,
    N_FP,
    N_MEASURED,
    N_SENSOR_NOISE,
    N_WORK,
    ROTOR_SPEED,
    W_COUNTDOWN,
    W_LENGTH_TARGET,
    W_MEASURED,
    W_PC,
    W_SPEED_CMD,
    W_TOUCH_STEP,
    W_TURB,
    WINCH_LENGTH,
)
from slungcli.sim.model import N_STATE, parameters


def _get(obj, name: str, default=None):
    return getattr(obj, name, default) if obj is not None else default


def flight_on(mission: Mission) -> bool:
    """Whether the mission asks for anything beyond the paper's model (issue 10)."""
    return bool(flight_parameters(mission)[FP_ON])


def control_every(mission: Mission) -> int:
    """Integration steps per controller update (1: every step, the paper's)."""
    rate = _get(mission.controller, "rate_hz")
    if rate is None:
        return 1
    return max(1, round(1.0 / (rate * mission.sim.dt_s)))


def flight_parameters(mission: Mission) -> np.ndarray:
    """The flight parameter vector fp (FP_* of sim/flight.py)."""
    fp = np.zeros(N_FP)
    vehicle, env = mission.vehicle, _get(mission, "environment")
    rotors, drag = _get(vehicle, "rotors"), _get(vehicle, "drag")
    on = False
    if rotors is not None:
        on = True
        fp[FP_ROTORS] = 1.0
        fp[FP_PLUS] = 1.0 if rotors.layout == "plus" else 0.0
        fp[FP_ARM_M], fp[FP_KT], fp[FP_KM] = (rotors.arm_length_m, rotors.thrust_coefficient,
                                              rotors.torque_coefficient)
        fp[FP_WMIN], fp[FP_WMAX], fp[FP_TAU_S] = (rotors.min_speed_radps,
                                                  rotors.max_speed_radps, rotors.time_constant_s)
        fp[FP_ROTOR_KD] = _get(rotors, "drag_coefficient", 0.0)
        fp[FP_ROTOR_KZ] = _get(rotors, "inflow_coefficient", 0.0)
    rho = _get(env, "air_density_kgpm3", 1.225)
    fp[FP_RHO] = rho
    if drag is not None:
        coefficients = _get(drag, "quad_coefficients")
        cd, area = _get(drag, "load_drag_coefficient"), _get(drag, "load_area_m2")
        if coefficients is not None or (cd is not None and area is not None):
            on = True
            fp[FP_DRAG] = 1.0
            if coefficients is not None:
                fp[FP_CQX], fp[FP_CQY], fp[FP_CQZ] = coefficients
            if cd is not None and area is not None:
                fp[FP_LOAD_DRAG] = 0.5 * rho * cd * area
    cable = _get(mission, "cable")
    if _get(cable, "model", "taut") == "hybrid":
        on = True
        fp[FP_HYBRID] = 1.0
    wind = _get(env, "wind")
    if wind is not None:
        on = True
        fp[FP_WIND] = 1.0
        turbulence = _get(wind, "turbulence")
        if turbulence is not None:
            from slungcli.sim.wind import w20_mps

            fp[FP_TURBULENCE] = 1.0
            # u along the mean wind's horizontal direction (sim/wind.py); none: along x
            mx, my = float(wind.mean_mps[0]), float(wind.mean_mps[1])
            horizontal = math.hypot(mx, my)
            if horizontal > 0.0:
                fp[FP_TURB_DIR_X], fp[FP_TURB_DIR_Y] = mx / horizontal, my / horizontal
            if turbulence.intensity is not None:
                fp[FP_TURB_W20] = w20_mps(turbulence.intensity)
            else:
                fp[FP_TURB_SIGMA] = turbulence.sigma_mps
                fp[FP_TURB_LENGTH] = turbulence.length_scale_m
    ground = _get(env, "ground_altitude_m")
    if ground is not None:
        on = True
        fp[FP_GROUND], fp[FP_GROUND_Z] = 1.0, ground
    sensors = _get(mission, "sensors")
    if sensors is not None:
        on = True
        fp[FP_SENSORS] = 1.0
        fp[FP_SIG_POS], fp[FP_SIG_VEL] = sensors.position_noise_m, sensors.velocity_noise_mps
        fp[FP_SIG_DIR], fp[FP_SIG_ATT] = (sensors.cable_direction_noise_rad,
                                          sensors.attitude_noise_rad)
        fp[FP_SIG_RATE] = sensors.body_rate_noise_radps
        fp[FP_DELAY_STEPS] = round(sensors.delay_s / mission.sim.dt_s)
    fp[FP_CONTROL_EVERY] = control_every(mission)
    if _get(mission.controller, "rate_hz") is not None or _get(mission.controller, "model"):
        on = True
    if _winch_parameters(mission, fp):
        on = True
    fp[FP_ON] = 1.0 if on else 0.0
    fp.setflags(write=False)
    return fp


def _winch_parameters(mission: Mission, fp: np.ndarray) -> bool:
    """fp's issue-19 slots (sim/flight.py FP_WINCH ..); whether any is on."""
    from slungcli.planning.reference import DELIVERY_CLIMB_MPS

    winch = _get(mission.vehicle, "winch")
    env = _get(mission, "environment")
    ground = _get(env, "ground")
    delivery = _get(mission.reference, "delivery")
    if winch is None and ground is None and delivery is None:
        return False
    dt = mission.sim.dt_s
    fp[FP_WINCH], fp[FP_STEP_S] = 1.0, dt
    length = mission.vehicle.cable_length_m
    fp[FP_WINCH_MIN], fp[FP_WINCH_MAX] = length, length
    fp[FP_WINCH_ACCEL], fp[FP_WINCH_TAU] = 1.0, 1.0  # (no winch: rate 0, l'' = -l' = 0)
    if winch is not None:
        fp[FP_WINCH_MIN], fp[FP_WINCH_MAX] = winch.min_length_m, winch.max_length_m
        fp[FP_WINCH_RATE], fp[FP_WINCH_ACCEL] = winch.max_rate_mps, winch.max_accel_mps2
        fp[FP_WINCH_TAU] = winch.time_constant_s
    if ground is not None:
        fp[FP_CONTACT] = 1.0
        fp[FP_FRICTION], fp[FP_RESTITUTION] = ground.friction, ground.restitution
    if delivery is not None:
        fp[FP_DELIVERY], fp[FP_LOWER_M] = 1.0, delivery.lower_m
        fp[FP_SETTLE_COS] = math.cos(math.radians(delivery.settle_swing_deg))
        fp[FP_RELEASE] = 1.0 if delivery.release else 0.0
        fp[FP_REST_STEPS] = round(delivery.rest_s / dt)
        fp[FP_CLIMB_M] = delivery.climb_m
        fp[FP_CLIMB_STEPS] = max(1, round(delivery.climb_m / DELIVERY_CLIMB_MPS / dt))
        fp[FP_RELEASED_STEPS] = round(RELEASED_HOLD_S / dt)
        fp[FP_FINAL_STEP] = 0.0
        if getattr(mission.reference, "kind", "") == "path":
            from slungcli.planning.path import plan_path

            fp[FP_FINAL_STEP] = math.ceil(plan_path(mission.reference,
                                                    mission.vehicle).duration_s / dt)
    return True


# after the release the quadrotor holds this long before it climbs (the release's transient)
RELEASED_HOLD_S = 2.0


def controller_parameters(mission: Mission) -> np.ndarray:
    """model.parameters with the controller's beliefs (controller.model) where given."""
    model = _get(mission.controller, "model")
    vehicle = mission.vehicle
    if model is not None:
        changes = {name: value for name in ("quad_mass_kg", "load_mass_kg", "cable_length_m")
                   if (value := getattr(model, name, None)) is not None}
        vehicle = dataclasses.replace(vehicle, **changes)
    return parameters(vehicle, mission.controller).vector


def hover_speed_radps(mission: Mission, fp: np.ndarray) -> float:
    """The rotor speed at which four rotors carry the vehicle and load, clipped to their range."""
    weight = mission.vehicle.total_mass_kg * mission.vehicle.gravity_mps2
    speed = math.sqrt(weight / (4.0 * fp[FP_KT]))
    return min(max(speed, fp[FP_WMIN]), fp[FP_WMAX])


class FlightInputs:
    """The loop's flight inputs of one run: built once, then `chunk` per range of steps."""

    def __init__(self, mission: Mission, x19: np.ndarray) -> None:
        from slungcli.sim.flight_plant import quad_slots_from_taut

        self.mission = mission
        self.fp = flight_parameters(mission)
        self.pc = controller_parameters(mission)
        self.dt = mission.sim.dt_s
        x = np.zeros(N_FLIGHT_STATE)
        x[:N_STATE] = x19
        quad_slots_from_taut(x, mission.vehicle.cable_length_m)
        self.work = np.zeros(N_WORK)
        if self.fp[FP_WINCH]:
            x[WINCH_LENGTH] = mission.vehicle.cable_length_m
            self.work[W_LENGTH_TARGET] = mission.vehicle.cable_length_m
            self.work[W_TOUCH_STEP] = -1.0
            self.work[W_PC] = self.pc
        if self.fp[FP_ROTORS]:
            # the rotors start at the speed that carries the vehicle: a vehicle in flight
            x[ROTOR_SPEED] = hover_speed_radps(mission, self.fp)
            self.work[W_SPEED_CMD] = x[ROTOR_SPEED]
        self.x = x
        self.work[W_COUNTDOWN] = 0.0  # the controller's first update at step 0
        view = np.concatenate([x[:N_STATE], x[22:25]])
        self.work[W_MEASURED] = view[:N_MEASURED]
        # before the first FP_DELAY_STEPS steps the sensors see the initial state
        self.ring = np.tile(view, (int(self.fp[FP_DELAY_STEPS]) + 1, 1))
        seed = int(mission.sim.seed)
        turbulence_seq, sensor_seq = np.random.SeedSequence(seed).spawn(2)
        self.turbulence_rng = np.random.Generator(np.random.PCG64(turbulence_seq))
        self.sensor_rng = np.random.Generator(np.random.PCG64(sensor_seq))
        if self.fp[FP_TURBULENCE]:
            # the filters start in their stationary state (unit-variance states, sim/wind.py):
            # from rest they would take L/V (minutes at hover) to build up
            self.work[W_TURB] = self.turbulence_rng.standard_normal(5)
        wind = _get(_get(mission, "environment"), "wind")
        self.wind = wind
        self.constant_wind = wind is None or not _get(wind, "gusts")
        if self.constant_wind:
            mean = (0.0, 0.0, 0.0) if wind is None else tuple(wind.mean_mps)
            self.wind_row = np.array([mean], dtype=float)

    def chunk(self, start: int, end: int, n_log: int):
        """The `rk4.FlightChunk` for steps start..end-1 (row 0 = step start), with zeroed log rows.
        Draws the chunk's random numbers: call once per chunk, in order."""
        from slungcli.sim.rk4 import FlightChunk

        n = max(end - start, 0)
        if self.constant_wind:
            wind = self.wind_row
        else:
            from slungcli.sim.wind import gust_wind_sorted

            # each gust on the rows it covers: linear in the gusts (1000 overlapping gusts, the
            # most a mission may have, were once evaluated in full for each gust's rows)
            wind = gust_wind_sorted(np.arange(start, end) * self.dt, self.wind)
        every = int(self.fp[FP_CONTROL_EVERY])
        countdown = int(self.work[W_COUNTDOWN])
        updates = 0 if countdown >= n else 1 + (n - 1 - countdown) // every
        if self.fp[FP_TURBULENCE]:
            turbulence = self.turbulence_rng.standard_normal((updates, 3))
        else:
            turbulence = np.zeros((0, 3))
        if self.fp[FP_SENSORS]:
            sensor_noise = self.sensor_rng.standard_normal((updates, N_SENSOR_NOISE))
        else:
            sensor_noise = np.zeros((0, N_SENSOR_NOISE))
        return FlightChunk(self.fp, self.pc, wind, turbulence, sensor_noise, self.work, self.ring,
                      np.zeros((n_log, N_FLIGHT_LOG)))
