# Hovering through a gust: the delivery quadrotor (missions/delivery.yaml, same vehicle, parcel,
# tether, sensors and 250 Hz controller) holds its 1 kg parcel 10 m up in still air when a
# 1-cosine gust of 8 m/s sweeps past (the 1-cosine discrete gust of MIL-F-8785C: w = (peak / 2)(1 - cos(2 pi (t - t0) / d))).
# The gust pushes the quadrotor (its drag, 0.04 * 8^2 = 2.6 N at the peak) and the parcel (1/2 rho
# C_d A v^2 = 1.3 N, a quasi-static swing of atan(1.3 / 9.8) = 7.6 deg); the point is the swing it
# leaves and how fast the controller damps it. No turbulence and no mean wind, so that the decay
# is the loop's own: compare swing.damping_ratio with `slung check`'s swing mode.
name: hover-gust
description: delivery quadrotor holding a 1 kg parcel on 2 m through an 8 m/s 1-cosine gust
vehicle:
  quad_mass_kg: 2.3            # the numbers' sources are in missions/delivery.yaml
  load_mass_kg: 1.0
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
    load_drag_coefficient: 1.05
    load_area_m2: 0.032
cable: {model: hybrid}
controller:
  kp: [-4.0, -4.0, -4.0]
  kd: [-4.0, -4.0, -3.0]
  k_swing: -6.0
  alpha: 5.0
  k_rate: 0.5422
  rate_hz: 250
reference:
  kind: hover
  position_m: [0.0, 0.0, 10.0]
environment:
  ground_altitude_m: 0.0
  wind:
    # a gust front from the west: 8 m/s (16 kt) at its peak, 2 s from start to end, near the
    # 2.4 s period of the loaded swing mode (2.66 rad/s in `slung check`), so it excites it well;
    # it comes at 8 s so that the last half of the run (swing.growth_rate_1ps's window) holds
    # the decay, not only the sensor noise's jitter
    gusts:
      - {start_s: 8.0, duration_s: 2.0, peak_mps: [8.0, 0.0, 0.0]}
sensors:
  position_noise_m: 0.01
  velocity_noise_mps: 0.03
  cable_direction_noise_rad: 0.01
  attitude_noise_rad: 0.002
  body_rate_noise_radps: 0.005
  delay_s: 0.01
sim:
  duration_s: 20
  dt_s: 0.001
  log_rate_hz: 100
  seed: 1
criteria:
  # each limit holds for seeds 0-29 (the worst of those runs in brackets); the default
  # swing.growth_rate_1ps limit (> 0 fails) is kept: the decay gives -0.70 .. -0.45 1/s
  swing.peak_deg: {max: 15}          # the gust's swing (10.0 deg)
  swing.settling_time_s: {max: 15}   # below 2 deg within 5 s of the gust's end at t = 10 s (12.57 s)
  swing.residual_deg: {max: 1.0}     # the last 5 s: only the sensor noise's jitter (0.63 deg)
  swing.damping_ratio: {min: 0.1}    # the decay's own damping (0.161; `slung check`: 0.218)
  tracking.max_m: {max: 0.75}        # the gust's push on the parcel's position (0.44 m)
  tracking.final_m: {max: 0.02}      # back over the spot (7 mm)
  tension.min_n: {min: 4.9}          # never near slack (9.7 N)
  motors.saturation_time_s: {max: 0.0}    # the gust never costs the rotors their authority (0)
  wind.max_speed_mps: {max: 8.5}          # the gust as flown: 8 m/s at its peak, no turbulence
