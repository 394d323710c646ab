# The best answer found to issue 12's claim (README): three primers per wing, at the rod 4
# length L4, the paper's rocker pin L5b and the rocker's ground pivot P8y, sharing the
# correction, with the coupler, rocker and rod 6 reshaped so that each holds at most the micro
# servo's 30 N. A search over [L1, L2a, L4, L5a, L5b, P8y] three at a time (COBYLA, four
# geometry variables L2b in [0.5, 5.5], L2c [0.5, 5], L5c [74, 83], P8x [8, 10.5]) found this
# triple best; with L2a and L6 added and L2b, L2c widened it came within 0.2 % of feasible at
# L2b -0.43, L2c 8.65, L5c 83 (its bound), P8x 9.54, L2a 34.55, L6 36.93 mm. This study
# refines it in a box around that point and flies it with the MPC against the paper's sites:
# both on the micro servo's 15 mm/s, the MPC leading the primers by 0.9 of that range.
# The correction-time limit (0.5 wingbeats, each site's share of the stroke) keeps the
# optimizer on high-authority geometry. Exit 0: the design passes its validation, but it recovers
# slower than the paper's sites (README), so it is not the claim's answer.
name: three_sites_mpc
description: >-
  Three micro-servo primers per wing (L4, L5b, P8y) with six reshaped linkage lengths, flown
  with the MPC on the roll gimbal and in free flight from trim against the paper's sites.
plant: aerobat
seed: 20240521
design_space:
  geometry:
    - {name: L2b, lower: -1.0, upper: 0.0}
    - {name: L2c, lower: 8.0, upper: 9.3}
    - {name: L5c, lower: 82.0, upper: 86.0}
    - {name: P8x, lower: 9.2, upper: 9.9}
    - {name: L2a, lower: 34.2, upper: 34.9}
    - {name: L6, lower: 36.5, upper: 37.4}
  candidate_sites: [L4, L5b, P8y]
  sites_per_wing: 3
  mirrored: true
requirement:
  roll_rate_to_stop_radps: 6
  max_correction_wingbeats: 0.5
screening:
  actuator: micro_servo
  num_samples: 60
optimizer:
  algorithm: LN_COBYLA
  max_evaluations: 400
  starts: 6
validation:
  top_k: 1
  controller: mpc
  mpc: {actuator_margin: 0.9}
  require_attitude_settle: true
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 5}
    - {name: free_flight_kick, stand: free, trim: true, roll_kick_radps: 6, cycles: 5}
compare_with_paper: true
