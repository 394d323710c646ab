# Issue 12's claim, searched further: the best trade-off found, NOT the claim's answer. Four
# micro-servo primers per wing (rod 4 length L4, the paper's rocker pins L5a and L5b, the rocker's
# ground pivot P8y) sharing the correction, with six linkage lengths reshaped so that each holds
# at most the micro servo's rated 30 N. Found here (8 COBYLA starts, 1997 evaluations, 20 s at
# load 2-6): L2b -0.43, L2c 7.74, L5c 85.42, P8x 9.36, L2a 34.48, L6 37.70 mm; W 0.039 J per
# correction (23x less than the paper's three sites' 0.90 J; the claim asks 2x), authority
# 15.8e-3 N*m/mm together (the paper's sites 14.3e-3), peak 30 / 14.6 / 20.5 / 27.2 N.
# Flown with the MPC as in claim_mpc.yaml (5-node horizon, micro servo 15 mm/s, lead margin
# 0.9, default cost), after the seed's 6 rad/s roll kick: attitude settles in 1.25 wingbeats on
# the roll gimbal and 1.41 in free flight from the trim (peak 4.6 / 9.5 deg), against the paper's
# sites' 0.98 / 0.93 (peak 4.9 / 6.5 deg). Exit 0 because the design passes its validation; it
# recovers slower than the paper's sites, so the claim is not earned (README, "Design studies").
# The correction-time limit 0.6 wingbeats keeps every site on high-authority geometry (at 0.5
# L5a misses it by 3 %).
name: four_sites_mpc
description: >-
  Four micro-servo primers per wing (L4, L5a, L5b, P8y) with six reshaped linkage lengths,
  flown with the MPC on the roll gimbal and in free flight from trim against the paper's sites.
plant: aerobat
seed: 20240521
design_space:
  geometry:
    - {name: L2b, lower: -1.5, upper: 1.0}
    - {name: L2c, lower: 7.0, upper: 9.5}
    - {name: L5c, lower: 80.0, upper: 87.0}
    - {name: P8x, lower: 8.5, upper: 10.5}
    - {name: L2a, lower: 34.0, upper: 35.2}
    - {name: L6, lower: 36.0, upper: 37.8}
  candidate_sites: [L4, L5a, L5b, P8y]
  sites_per_wing: 4
  mirrored: true
requirement:
  roll_rate_to_stop_radps: 6
  max_correction_wingbeats: 0.6
screening:
  actuator: micro_servo
  num_samples: 60
optimizer:
  algorithm: LN_COBYLA
  max_evaluations: 500
  starts: 8
validation:
  top_k: 1
  controller: mpc
  mpc: {actuator_margin: 0.9}
  require_attitude_settle: true
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 5}
    - {name: free_flight_kick, stand: free, trim: true, roll_kick_radps: 6, cycles: 5}
compare_with_paper: true
