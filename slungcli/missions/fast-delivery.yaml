# A fast delivery along scenario 3's path (issue 18): the fastest shaped timing whose closed-loop
# flight keeps the load within 5 deg of swing, as `slung plan --fastest --profile shaped
# --limit swing.peak_deg=5` finds it (12.67 s, against the paper's constant-speed 180.28 s).
# Reproduce: the same mission with `timing: {profile: shaped, speed_mps: 2, max_accel_mps2: 1}`
# and `sim.duration_s: 40`, then `slung plan THAT.yaml --fastest --profile shaped -o fast.yaml`.
name: fast-delivery
description: scenario 3's path flown in 12.7 s with a ZVD-shaped timing, swing peak within 5 deg
vehicle:                       # scenario 3's (paper Table I, ERRATA's inertia)
  quad_mass_kg: 1.0
  load_mass_kg: 0.146
  cable_length_m: 0.65
  inertia_kgm2: [0.04352, 0.04352, 0.07072]
  gravity_mps2: 9.81
cable: {model: taut}
controller:                    # scenario 3's gains (alpha = 20: the paper's 3 is unstable)
  kp: [-1.75, -1.75, -4.0]
  kd: [-1.5, -1.5, -3.0]
  k_swing: -2.0
  alpha: 20.0
  k_rate: 0.933
  k_f: 1.0
  delta: 0.001
reference:
  kind: path
  start_m: [0.0, 0.0, 0.0]
  final_m: [15.0, -10.0, 3.0]
  safety_altitudes_m: [12.0]
  safety_fractions: [0.4666666666666667]
  spline: not-a-knot
  timing:
    profile: shaped
    # the minimum-jerk profile's limits, scaled by the search (speed / c, acceleration / c^2):
    # the smooth part takes 11.62 s, the shaper adds one damped swing period (1.044 s)
    speed_mps: 4.215388663223085
    max_accel_mps2: 4.442375395507427
    shaper: zvd
    # the closed loop's swing mode at the final point, as `slung check` finds it (written out
    # so that the file flies exactly what the search flew)
    swing_frequency_radps: 6.148300603353721
    swing_damping_ratio: 0.20465947926339234
# the load starts at rest at the pickup point (scenario 3 starts it 2.2 m off the path, and
# that start alone swings it 6.5 deg whatever the timing)
initial_state:
  load_position_m: [0.0, 0.0, 0.0]
sim:
  duration_s: 27.123141715540605  # the 12.67 s path and 14.45 s over the drop point
  dt_s: 0.001
  log_rate_hz: 100.0
criteria:
  swing.peak_deg: {max: 5}         # the limit the timing was found for (4.994 deg)
  tracking.final_m: {max: 0.01}    # settled over the drop point
