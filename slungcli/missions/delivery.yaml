# A parcel delivery in gusty air: a 2.3 kg quadrotor of the 650 mm class with 13-inch props
# carries a 1 kg parcel on a 2 m tether from the pad at the origin over a 20 m safety altitude
# (rooftops, trees) to a drop point 67 m away, and holds the parcel there. Every feature of the
# real-flight model is on: rotors with motor lag and limits, drag, a steady wind with MIL-F-8785C
# moderate turbulence, noisy and late sensors, a 250 Hz controller, the hybrid cable, the ground.
# Where each number comes from is said next to it, with its source.
name: delivery
description: 1 kg parcel on a 2 m tether, 650 mm quadrotor, 5 m/s crosswind, moderate turbulence
vehicle:
  # airframe 1.2 kg (frame, four 35xx motors, ESCs), 6S 5000 mAh battery 0.75 kg, avionics, GNSS,
  # winch and release 0.35 kg: a Holybro X650 / Tarot 650 class build
  quad_mass_kg: 2.3
  # a 1 kg parcel (a 25 x 20 x 10 cm box, a book or two), within the 1-2.5 kg that tethered
  # delivery drones lower
  load_mass_kg: 1.0
  cable_length_m: 2.0          # tether paid out: pendulum sqrt(g / l) = 2.21 rad/s, 2.8 s period
  # four motor + prop + ESC + arm sets of about 0.14 kg at 0.325 m give J_z = 4 m d^2 = 0.059 and
  # J_x = J_y = half that; the central body (battery, avionics) adds little
  inertia_kgm2: [0.03, 0.03, 0.06]
  rotors:
    layout: x
    arm_length_m: 0.325        # 650 mm between diagonal motors
    # 13 x 4.4 in props (D = 0.330 m), static C_T = 0.11 and C_P = 0.045, typical of two-blade
    # multirotor props of that size (UIUC propeller data); T = C_T rho n^2 D^4 with n in rev/s:
    # k = C_T rho D^4 / (2 pi)^2 = 0.11 * 1.225 * 0.01189 / 39.48 = 4.06e-5 N/(rad/s)^2
    thrust_coefficient: 4.06e-5
    # Q = C_Q rho n^2 D^5 with C_Q = C_P / (2 pi): k_m = 0.00716 * 1.225 * 0.003926 / 39.48
    # = 8.7e-7 N m/(rad/s)^2 (k_m / k = 0.021 m, as for most multirotor props)
    torque_coefficient: 8.7e-7
    # idle: the ESCs keep the motors turning in flight (about 950 rpm), as PX4's idle throttle does
    min_speed_radps: 100
    # a 380 KV motor on 6S (22.2 V) turns about 8400 rpm unloaded, about 6000 rpm (628 rad/s) with
    # this prop: 4 k w_max^2 = 64.0 N against (2.3 + 1.0) 9.81 = 32.4 N, thrust-to-weight 1.98
    max_speed_radps: 628
    # a 13-inch rotor spins up more slowly than RotorPy's 0.5 kg hummingbird (5 ms): about 30 ms
    time_constant_s: 0.03
  drag:
    # RotorPy's body drag form (D = -|v_a| diag(c) v_a): c = 1/2 rho C_d A with a frontal area of about
    # 0.055 m^2 (body, battery, legs, arms) and C_d 1.2: 0.040; seen from above about twice that
    quad_coefficients: [0.04, 0.04, 0.08]
    # a box: C_d 1.05 (a cube face-on, Hoerner); A = 0.032 m^2, the mean of the box's three face
    # areas (0.05, 0.025, 0.02 m^2) since a parcel on a tether turns freely
    load_drag_coefficient: 1.05
    load_area_m2: 0.032
cable: {model: hybrid}         # a tether goes slack when it would push
controller:
  # gains tuned for this vehicle (the paper's are for a 1 kg quad on a 0.65 m cable): a stiffer
  # position loop (kp -4 1/s^2: 2 rad/s, just under the pendulum's 2.21) to hold the parcel
  # against drag without an integrator, swing damping scaled with the tether (-6 m/s on 2 m as
  # the paper's -2 on 0.65 m), and an attitude loop at sqrt(alpha / J_x) = 12.9 rad/s, well
  # below the motors' 1 / tau_m = 33 rad/s, with damping ratio 0.7
  kp: [-4.0, -4.0, -4.0]
  kd: [-4.0, -4.0, -3.0]
  k_swing: -6.0
  alpha: 5.0
  k_rate: 0.5422               # 2 * 0.7 * sqrt(alpha * J_x)
  rate_hz: 250                 # the attitude loop rate of PX4-class autopilots
reference:
  kind: path
  start_m: [0.0, 0.0, 2.0]     # parcel 2 m above the pad (the quadrotor 4 m)
  final_m: [60.0, 30.0, 2.0]   # parcel 2 m above the drop point, ready to be lowered
  safety_altitudes_m: [20.0]   # over the rooftops, half way
  spline: natural-cubic
  # a tethered transit, not a cruise: 5 m/s keeps the parcel's drag below a fifth of its weight
  # in still air; smooth timing (rest to rest) at 1 m/s^2
  timing: {profile: smooth, speed_mps: 5.0, max_accel_mps2: 1.0}
environment:
  air_density_kgpm3: 1.225     # ISA sea level
  ground_altitude_m: 0.0       # the parcel touching the ground ends the run as crashed
  wind:
    mean_mps: [-3.0, 4.0, 0.0] # 5 m/s (Beaufort 3) across the route, from the south-east
    # MIL-F-8785C moderate (W20 = 30 kt, low-altitude forms at the vehicle's height h): over
    # the 20 m rooftops sigma_u = sigma_v = 2.8 m/s, sigma_w = 1.5 m/s, L_u = L_v = 116 m;
    # near the pad and the drop point (h = 2-4 m) sigma_u = 3.0 m/s and L_u = 23-30 m. With the
    # mean wind, the air reaches 8.1-14.6 m/s over the flight (seeds 0-19)
    turbulence: {model: dryden, intensity: moderate}
sensors:
  # GNSS-RTK and an IMU/EKF, with a tether-angle sensor: centimetre position, a few cm/s of
  # velocity, half a degree of cable angle, 0.1 deg of attitude; 10 ms of latency (5-10 ms for
  # motion capture, the same order for a fused RTK solution)
  position_noise_m: 0.01
  velocity_noise_mps: 0.03
  cable_direction_noise_rad: 0.01
  attitude_noise_rad: 0.002
  body_rate_noise_radps: 0.005
  delay_s: 0.01
sim:
  duration_s: 45               # the 27.6 s path and 17 s holding over the drop point
  dt_s: 0.001
  log_rate_hz: 100
  seed: 1
criteria:
  # each limit holds for seeds 0-19 (`vary: {sim.seed: {values: [0, ..., 19]}}`; the worst of
  # those runs in brackets, as this model gives them; the gustiest is seed 19, air to 14.6 m/s;
  # the shipped seed 1 reaches 9.7 m/s)
  swing.peak_deg: {max: 45}          # the parcel's wind-blown swing (25.3 deg)
  swing.residual_deg: {max: 30}      # still swinging in the gusts over the drop point (21.6 deg)
  # the turbulence keeps the swing going, so its envelope's slope over the hold is noise
  # (-0.30 .. +0.21 1/s); the default (> 0 fails) would fail a third of the seeds. The loop's own
  # stability is still gated by the default stability.max_real_part_1ps limit
  swing.growth_rate_1ps: {max: 0.5}
  tracking.path_rms_m: {max: 2.0}    # no integrator against the drag: decimetres (1.01 m)
  tracking.final_m: {max: 1.5}       # the parcel is lowered within 1.5 m of the spot (1.04 m)
  tension.min_n: {min: 4.9}          # the tether stays taut with half the static 9.81 N (7.7 N)
  tension.max_n: {max: 14.7}         # at most 1.5 times the static tension (12.2 N)
  cable.slack_count: {max: 0}        # never slack (0)
  attitude.max_tilt_deg: {max: 40}   # (23.5 deg)
  thrust.max_to_hover: {max: 1.6}    # a fifth of the 1.98 thrust-to-weight kept in reserve (1.33)
  motors.saturation_time_s: {max: 0.5}   # the rotors keep authority (never cut)
  motors.max_speed_fraction: {max: 0.95}  # (0.82 of 628 rad/s)
  sensors.max_estimate_error_m: {max: 0.2}  # noise plus 10 ms of delay at 5 m/s (0.098 m)
