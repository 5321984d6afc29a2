# A winch delivery (issue 19): scenario 3's path shape (from the origin over a 12 m safety
# altitude to (15, -10)) flown by a 650 mm quadrotor with a 1 kg parcel on a 2.5 m tether, the
# quadrotor at 10 m over the drop point; there the winch pays out 8 m, the parcel touches down,
# rests 1 s, the hook opens and the quadrotor climbs 3 m. A 3 m/s wind with MIL-F-8785C moderate
# turbulence, rotors with motor lag, drag and noisy, late sensors: every real-flight feature.
# The vehicle and its gains are those of missions/delivery.yaml (where each number comes from).
name: winch-delivery
description: 1 kg parcel lowered 8 m by a winch from 10 m in a 3 m/s wind, moderate turbulence
vehicle:
  # airframe 1.2 kg (frame, four 35xx motors, ESCs), 6S 5000 mAh battery 0.75 kg, avionics, GNSS,
  # winch and release 0.35 kg: a Holybro X650 / Tarot 650 class build
  quad_mass_kg: 2.3
  # a 1 kg parcel (a 25 x 20 x 10 cm box, a book or two), within the 1-2.5 kg that tethered
  # delivery drones lower
  load_mass_kg: 1.0
  # the tether reeled in for the transit (pendulum sqrt(g / l) = 1.98 rad/s); the winch pays
  # out 8 m more over the drop point
  cable_length_m: 2.5
  # four motor + prop + ESC + arm sets of about 0.14 kg at 0.325 m give J_z = 4 m d^2 = 0.059 and
  # J_x = J_y = half that; the central body (battery, avionics) adds little
  inertia_kgm2: [0.03, 0.03, 0.06]
  # a delivery winch (PX4's payload_deliverer drives one): 0.5 m/s either way, 0.5 m/s^2, a
  # 0.1 s speed loop; 15 m of line
  winch:
    min_length_m: 0.3
    max_length_m: 15.0
    max_rate_mps: 0.5
    max_accel_mps2: 0.5
    time_constant_s: 0.1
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
    # RotorPy's body drag form (docs/models.md): c = 1/2 rho C_d A with a frontal area of about
    # 0.055 m^2 (body, battery, legs, arms) and C_d 1.2: 0.040; seen from above about twice that
    quad_coefficients: [0.04, 0.04, 0.08]
    # a box: C_d 1.05 (a cube face-on, Hoerner); A = 0.032 m^2, the mean of the box's three face
    # areas (0.05, 0.025, 0.02 m^2) since a parcel on a tether turns freely
    load_drag_coefficient: 1.05
    load_area_m2: 0.032
cable: {model: hybrid}         # slack when the parcel rests on the ground
controller:
  # delivery.yaml's gains (kp -4, kd -4, k_swing -6) are unstable once the tether is paid out
  # past about 5 m (`slung check` of this mission linearises at 2.5 m and at 10.5 m): the paper's
  # law has one set of gains for every length. These are among the stiffest of a grid (kp -0.5
  # .. -4, kd -1 .. -4, k_swing -1 .. -30) stable at 2.5, 4, 6, 8 and 10.5 m with the sensors'
  # 10 ms delay (a stronger k_swing destabilises the attitude loop at 13 rad/s through the
  # delay): a soft horizontal loop (kp -1: 1 rad/s, the 10.5 m pendulum's 0.97) with strong
  # swing damping. Without an integrator the parcel sits downwind of its reference (about 0.4 m
  # in the 3 m/s mean wind alone).
  kp: [-1.0, -1.0, -4.0]
  kd: [-1.0, -1.0, -3.0]
  k_swing: -10.0
  alpha: 5.0
  k_rate: 0.5422               # 2 * 0.7 * sqrt(alpha * J_x)
  rate_hz: 250                 # the attitude loop rate of PX4-class autopilots
reference:
  kind: path
  start_m: [0.0, 0.0, 2.0]     # the parcel 2 m up (the quadrotor 4.5 m)
  final_m: [15.0, -10.0, 7.5]  # the parcel 7.5 m up, the quadrotor at 10 m
  safety_altitudes_m: [12.0]
  spline: natural-cubic
  timing: {profile: smooth, speed_mps: 2.0, max_accel_mps2: 0.5}
  delivery:
    lower_m: 8.0               # 0.5 m more than the 7.5 m to the ground: it touches down
    # in moderate turbulence the parcel rarely hangs within 2 deg (over 40 s of waiting in some
    # winds at 5 deg): 8 deg is a calm moment, and the swing damping works on the way down
    settle_swing_deg: 8.0
    release: true
    rest_s: 1.0
    climb_m: 3.0
environment:
  air_density_kgpm3: 1.225
  ground_altitude_m: 0.0
  ground: {friction: 0.5, restitution: 0.0}   # a parcel on grass or tarmac
  wind:
    mean_mps: [-1.8, 2.4, 0.0]   # 3 m/s (Beaufort 2) across the route
    turbulence: {model: dryden, intensity: moderate}
sensors:
  # GNSS-RTK and an IMU/EKF, with a tether-angle sensor: centimetre position, a few cm/s of
  # velocity, half a degree of cable angle, 0.1 deg of attitude; 10 ms of latency (5-10 ms
  # for motion capture, the same order for a fused RTK solution)
  position_noise_m: 0.01
  velocity_noise_mps: 0.03
  cable_direction_noise_rad: 0.01
  attitude_noise_rad: 0.002
  body_rate_noise_radps: 0.005
  delay_s: 0.01
sim:
  duration_s: 90               # the 24.7 s path, settling, 16 s of lowering, the release, the climb
  dt_s: 0.001
  log_rate_hz: 100
  seed: 0
criteria:
  delivery.placement_error_m: {max: 0.3}
  delivery.touchdown_speed_mps: {max: 0.6}
