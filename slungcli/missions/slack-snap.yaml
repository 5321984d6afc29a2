# A slack tether snapping taut: the delivery quadrotor (missions/delivery.yaml) with a light,
# bulky parcel drops 10 m fast (7.5 m/s^2 at the start of a rest-to-rest descent, 6.8 m/s at
# the fastest) and stops. Early in the descent the controller asks for little
# thrust, and the air holds the parcel back more than the quadrotor: its drag per kilogram,
# 1/2 rho C_d A / m_l = 0.236 1/m, is seven times the quadrotor's c_z / m_q = 0.035 1/m, so the
# two fall apart, the tether's tension would go negative and the hybrid cable goes slack.
# When the quadrotor brakes, the parcel falls on until the tether is straight again and it snaps
# taut: an inelastic impulse along the tether (RotorTM's jump map) that loses
# (1/2) m_q m_l / (m_q + m_l) (n . dv)^2 of kinetic energy. Then the loop settles the parcel.
# A steeper or longer drop is a different story: a 14 m drop at 7.5 m/s^2 diverges (the
# quadrotor, asking for almost no thrust, tilts after the noisy direction of its small force
# and falls past its parcel), and a drop with a sideways part makes the slack cable's direction
# swing and the vehicle flip: both are out of this controller's range (its force law assumes a
# taut cable). 7.0 and 8.0 m/s^2 still pass these criteria.
name: slack-snap
description: fast 10 m descent with a light bulky parcel; the tether goes slack and snaps taut
vehicle:
  quad_mass_kg: 2.3            # the vehicle's sources are in missions/delivery.yaml
  # a light, bulky parcel: 0.3 kg in a 40 x 30 x 30 cm box (a pillow, clothing)
  load_mass_kg: 0.3
  cable_length_m: 2.0
  inertia_kgm2: [0.03, 0.03, 0.06]
  rotors:
    layout: x
    arm_length_m: 0.325
    thrust_coefficient: 4.06e-5
    torque_coefficient: 8.7e-7
    min_speed_radps: 100
    max_speed_radps: 628
    time_constant_s: 0.03
  drag:
    quad_coefficients: [0.04, 0.04, 0.08]
    load_drag_coefficient: 1.05 # a box (Hoerner)
    load_area_m2: 0.11          # the mean of the box's face areas (0.12, 0.12, 0.09 m^2)
cable: {model: hybrid}
controller:
  kp: [-4.0, -4.0, -4.0]
  kd: [-4.0, -4.0, -3.0]
  k_swing: -6.0
  alpha: 5.0
  k_rate: 0.5422
  rate_hz: 500
reference:
  kind: path                   # a vertical path: s is the vertical distance
  start_m: [0.0, 0.0, 25.0]
  final_m: [0.0, 0.0, 15.0]
  safety_altitudes_m: [20.0]
  # rest to rest (minimum jerk) in 2.78 s: peak acceleration 7.5 m/s^2, peak speed 6.8 m/s
  timing: {profile: smooth, speed_mps: 30.0, max_accel_mps2: 7.5}
environment:
  ground_altitude_m: 0.0       # calm air (no wind)
sensors:
  position_noise_m: 0.01
  velocity_noise_mps: 0.03
  cable_direction_noise_rad: 0.01
  attitude_noise_rad: 0.002
  body_rate_noise_radps: 0.005
  delay_s: 0.01
sim:
  duration_s: 12
  dt_s: 0.001
  log_rate_hz: 100
  seed: 1
criteria:
  # each limit holds for seeds 0-29 (the worst of those runs in brackets)
  # the tether goes slack (once; a few seeds add a short second bounce after the snap: 2)
  cable.slack_count: {min: 1, max: 2}
  cable.slack_time_s: {max: 2.0}       # (1.60 s)
  # the snap happens, and the tether's jerk stays within 2.5 N s: a speed along the tether of
  # at most 2.5 / mu = 9.4 m/s between the bodies, mu = m_q m_l / (m_q + m_l) = 0.265 kg (1.50)
  cable.max_snap_impulse_ns: {min: 0.5, max: 2.5}
  cable.energy_lost_j: {min: 1.0, max: 10.0}   # mu (n . dv)^2 / 2 (4.27 J)
  tension.max_n: {max: 12}             # after the snap (7.3 N, 2.5 times the static 2.9 N)
  swing.peak_deg: {max: 5}             # a vertical snap leaves no swing (0.29 deg)
  attitude.max_tilt_deg: {max: 20}     # the vehicle stays upright through it (2.2 deg)
  tracking.settling_time_s: {max: 6}   # the parcel back within 5 cm of the reference (4.15 s)
  tracking.final_m: {max: 0.02}        # (8 mm)
  # braking the drop takes every rotor to its limit for a moment (seeds 0-7: 0.28 .. 0.32 s)
  motors.saturation_time_s: {max: 1.0}
