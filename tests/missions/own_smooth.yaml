# A mission of our own (not the paper's): a smooth rest-to-rest path from a start away from the
# origin over two safety altitudes placed explicitly, natural cubic spline (the default).
name: own-smooth
description: two safety altitudes, smooth timing, start away from the origin
vehicle:
  quad_mass_kg: 1.2
  load_mass_kg: 0.3
  cable_length_m: 1.0
  inertia_kgm2: [0.05, 0.05, 0.09]
controller:
  kp: [-1.75, -1.75, -4.0]
  kd: [-1.5, -1.5, -3.0]
  k_swing: -2.0
  alpha: 20.0
reference:
  kind: path
  start_m: [-4.0, 3.0, 1.0]
  final_m: [20.0, -4.0, 2.0]   # 25 m away horizontally (24, -7)
  safety_altitudes_m: [8.0, 6.0]
  safety_fractions: [0.2, 0.7]
  timing:
    profile: smooth
    speed_mps: 1.5
    max_accel_mps2: 0.4
sim:
  dt_s: 2e-3                   # an exponent without a dot is a number too
