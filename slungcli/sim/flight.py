"""The real-flight extensions of the loop (issue 10): their vectors' layouts.

Off (a mission with none of rotors, drag, wind, hybrid cable, sensors, controller rate or model,
ground) the loop runs exactly as the paper's model: the 19-state vector and the parameter
vector of `model.parameters`. On, the loop also takes:

- the flight parameter vector `fp` (FP_* slots below), made by `flight_parameters`;
- a state of N_FLIGHT_STATE numbers: the 19 of model.py, then the quadrotor position and
  velocity (used as states while the cable is slack, kept equal to p_l - l r and
  v_l - l (w x r) while taut) and the four rotor speeds (states when rotors are on);
- the controller's parameter vector `pc` (model.parameters with `controller.model`'s masses and
  cable length where given: what the controller believes);
- per-chunk inputs drawn before the loop (numpy, seeded): the wind of the mean and the gusts at
  each step (a function of time only), unit normal numbers for the turbulence (3 per step) and
  for the sensors (N_SENSOR_NOISE per controller update);
- a persistent work vector (`W_*`: the turbulence filter state, the held control, the rotor
  commands, counters) and the delay ring buffer.

The C kernel (sim/_ckernel.c) has the same layouts; keep both in step.
"""

from __future__ import annotations

# --- the flight parameter vector fp --------------------------------------------------------
(FP_ON, FP_ROTORS, FP_DRAG, FP_HYBRID, FP_WIND, FP_TURBULENCE, FP_SENSORS, FP_GROUND) = range(8)
# rotors: geometry, coefficients, speed range, lag (mission vehicle.rotors)
FP_PLUS = 8  # 0: x layout, 1: plus layout
FP_ARM_M, FP_KT, FP_KM, FP_WMIN, FP_WMAX, FP_TAU_S = range(9, 15)
# drag: quadrotor per body axis (N/(m/s)^2), load 1/2 rho C_d A (kg/m)
FP_CQX, FP_CQY, FP_CQZ, FP_LOAD_DRAG = range(15, 19)
FP_RHO = 19  # air density, kg/m^3
FP_GROUND_Z = 20  # ground altitude, m
FP_CONTROL_EVERY = 21  # integration steps per controller update (a whole number >= 1)
FP_DELAY_STEPS = 22  # sensor delay in integration steps (a whole number >= 0)
# sensor noise standard deviations (white, per controller update)
FP_SIG_POS, FP_SIG_VEL, FP_SIG_DIR, FP_SIG_ATT, FP_SIG_RATE = range(23, 28)
# turbulence (environment.wind.turbulence): the W20 wind speed of the intensity (m/s), or,
# when sigma_mps / length_scale_m are given, those (FP_TURB_W20 = 0 then)
FP_TURB_W20, FP_TURB_SIGMA, FP_TURB_LENGTH = range(28, 31)
# rotor drag (vehicle.rotors.drag_coefficient, inflow_coefficient: RotorPy's k_d, k_z, kg/rad)
FP_ROTOR_KD, FP_ROTOR_KZ = 31, 32
# the turbulence's u axis (horizontal): cos and sin of the mean wind's heading from x; (0, 0)
# (no mean wind) means x
FP_TURB_DIR_X, FP_TURB_DIR_Y = 33, 34
# the winch, the load's ground contact and the delivery (issue 19; sim/winch.py). FP_WINCH: the
# issue-19 plant is on (a winch, or a load that may rest on the ground); without a winch its rate
# is 0 and the length stays the cable's
FP_WINCH, FP_WINCH_MIN, FP_WINCH_MAX, FP_WINCH_RATE, FP_WINCH_ACCEL, FP_WINCH_TAU = range(35, 41)
FP_CONTACT, FP_FRICTION, FP_RESTITUTION = 41, 42, 43  # the load may rest on the ground
# the delivery: on, lowering (m), cos of the settle swing, release (0/1), rest (steps), climb (m)
FP_DELIVERY, FP_LOWER_M, FP_SETTLE_COS, FP_RELEASE, FP_REST_STEPS, FP_CLIMB_M = range(44, 50)
FP_FINAL_STEP = 50  # the step from which the reference holds its final point
FP_CLIMB_STEPS = 51  # steps of the climb after the release
FP_RELEASED_STEPS = 52  # steps the quadrotor holds after the release before it climbs
FP_STEP_S = 53  # the integration step dt, s (the resting load's stop rule)
N_FP = 54

# --- the extended state ----------------------------------------------------------------------
QUAD_POSITION, QUAD_VELOCITY = slice(19, 22), slice(22, 25)
ROTOR_SPEED = slice(25, 29)
WINCH_LENGTH, WINCH_RATE = 29, 30  # l(t) and l'(t) (issue 19; constant without a winch)
WINCH_COMMAND = 31  # the winch's speed command, held between controller updates (x' = 0)
N_FLIGHT_STATE = 32

# --- sensor noise numbers per controller update (unit normal, scaled by FP_SIG_*) -------------
# load position (3), load velocity (3), quadrotor velocity (3), cable direction (3),
# attitude (3), body rate (3)
N_SENSOR_NOISE = 18

# --- per-sample flight log columns (log_flight) ----------------------------------------------
(L_TAUT, L_DISTANCE, L_SLACK_S, L_SLACK_STARTS, L_SNAP_IMPULSE_MAX, L_ENERGY_LOST) = range(6)
L_SPEED_CMD = slice(6, 10)
L_SPEED = slice(10, 14)
L_SATURATED, L_SATURATED_S, L_SPEED_MAX = 14, 15, 16
L_THRUST, L_TORQUE = 17, slice(18, 21)  # the rotors' actual thrust and torque
L_WIND_QUAD, L_WIND_LOAD = slice(21, 24), slice(24, 27)
L_MEAS_POSITION, L_MEAS_VELOCITY = slice(27, 30), slice(30, 33)
L_MEAS_DIRECTION, L_MEAS_ATTITUDE, L_MEAS_RATE = slice(33, 36), slice(36, 40), slice(40, 43)
L_QUAD_POSITION, L_QUAD_VELOCITY = slice(43, 46), slice(46, 49)
# issue 19: the winch (length, rate, command, saturated 0/1), the delivery's phase (PHASE_*), the
# load's contact (0 off the ground, 1 on it, 2 released)
L_WINCH_LENGTH, L_WINCH_RATE, L_WINCH_COMMAND, L_WINCH_SATURATED = 49, 50, 51, 52
L_PHASE, L_CONTACT = 53, 54
N_FLIGHT_LOG = 55

# --- the persistent work vector --------------------------------------------------------------
W_TURB = slice(0, 5)  # turbulence filter state (u: 1, v: 2, w: 2)
W_TURB_OUT = slice(5, 8)  # turbulence velocity at the quadrotor, m/s (u, v, w along x, y, z)
W_U = slice(8, 18)  # the held control output (model.N_CONTROL)
W_SPEED_CMD = slice(18, 22)  # the held rotor speed commands
W_SATURATED = 22
W_SLACK = 23  # 1 while the hybrid cable is slack
W_UPDATES = 24  # controller updates so far (index of the next sensor-noise row)
W_MEASURED = slice(25, 47)  # the last measured state (19 + quadrotor velocity 3)
W_COUNTDOWN = 47  # integration steps until the next controller update
W_RING = 48  # the delay ring buffer's next row
# a snap after a step belongs to the next step's sample window: its impulse and energy wait here
W_SNAP_IMPULSE, W_SNAP_ENERGY = 49, 50
# issue 19 (sim/winch.py): the winch's speed command before its clip, its saturation, the
# delivery's phase and the step it began, the length at the lowering's start and the winch's
# target, the quadrotor's hold point, the step of the touchdown (-1: none yet), and the
# controller's parameters as it uses them (pc with the measured length, and the load's mass 0
# once the load is down)
W_WINCH_RAW, W_WINCH_SATURATED, W_PHASE, W_PHASE_STEP = 51, 52, 53, 54  # raw: unclipped
W_LENGTH_START, W_LENGTH_TARGET = 55, 56
W_HOLD = slice(57, 60)
W_TOUCH_STEP = 60
W_PC = slice(61, 80)
W_STEP = 80  # the run's step index (the loop's i counts from each chunk's start)
W_GROUND_REPORTED = 81  # 1 + the phase in which a load on the ground was last reported (0: none)
N_WORK = 82
N_MEASURED = 22
