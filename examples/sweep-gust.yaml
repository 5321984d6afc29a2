# slung sweep examples/sweep-gust.yaml
# How strong a gust can the delivery quadrotor take while it holds its parcel? hover-gust
# (missions/hover-gust.yaml) with the gust's peak from 6 to 12 m/s, against that mission's own
# criteria (the swing's peak and decay, the parcel's position, the tether's tension, the
# rotors' authority). 4 runs of 20 s, a few seconds in all.
mission: ../missions/hover-gust.yaml
method: grid
seed: 1
vary:
  environment.wind.gusts[0].peak_mps[0]: {values: [6.0, 8.0, 10.0, 12.0]}
criteria:                      # added to the mission's own, replacing its bound on the same metric
  wind.max_speed_mps: {max: 12.5}   # the mission's 8.5 m/s is its own gust; here they are larger
require: {pass_rate: 0.5}
