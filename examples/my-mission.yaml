# A delivery of our own: a heavier load carried over two obstacles on a smooth (rest-to-rest,
# minimum-jerk) profile, from a start away from the origin.
name: rooftop-delivery
description: 0.4 kg parcel over two rooftops, smooth timing, natural cubic spline
vehicle:
  quad_mass_kg: 1.5
  load_mass_kg: 0.4
  cable_length_m: 1.0
  inertia_kgm2: [0.03, 0.03, 0.05]
controller:
  kp: [-1.75, -1.75, -4.0]
  kd: [-1.5, -1.5, -3.0]
  k_swing: -2.0
  alpha: 20.0            # k_rate left out: 2 * 0.5 * sqrt(alpha * J_x) (ERRATA)
reference:
  kind: path
  start_m: [5.0, 2.0, 1.0]
  final_m: [35.0, 22.0, 2.0]
  safety_altitudes_m: [8.0, 10.0]   # evenly spaced at 1/3 and 2/3 of the way
  spline: natural-cubic
  timing:
    profile: smooth
    speed_mps: 1.5
    max_accel_mps2: 0.5
sim:
  dt_s: 0.001
  log_rate_hz: 100.0
criteria:
  tracking.path_rms_m: {max: 0.1}
  swing.residual_deg: {max: 0.5}
  tension.min_n: {min: 0.0}
