# slung sweep examples/sweep-winch-delivery.yaml
# Issue 19's question: does the winch delivery (missions/winch-delivery.yaml: lowered 8 m from
# 10 m in a 3 m/s wind with moderate turbulence) put the parcel within 0.3 m at under 0.6 m/s
# in at least 95 % of the winds? 100 runs, each with its own turbulence and sensor-noise seed
# (run k's sim.seed comes from the master seed); CI runs 20 (tests/test_winch_sweep.py). A
# delivery that never touches down or never releases fails by default.
mission: ../slungcli/missions/winch-delivery.yaml
method: random
runs: 100
seed: 1
vary:
  reference.delivery.rest_s: {values: [1.0]}   # the mission's own: only the seeds vary
criteria:                       # the mission's own, repeated: the question asked
  delivery.placement_error_m: {max: 0.3}
  delivery.touchdown_speed_mps: {max: 0.6}
require: {pass_rate: 0.95}
