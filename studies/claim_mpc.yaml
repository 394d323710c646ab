# The product claim of issue 12 checked with the real controller: the default study's design
# space (studies/default.yaml), every finalist and the paper's three sites flown with the
# collocation MPC (the seed's 5-node horizon) after the seed's 6 rad/s roll kick, on the roll
# gimbal and in free flight from the trimmed orbit. The claim: a design needing at least 2x less
# work per correction than the paper's sites, recovering at least as fast. Every flight flies the
# screened actuator class, the micro servo (15 mm/s, design/design.h); the MPC may lead the
# primers by 0.9 of that actuator's linear range (13.5 mm/s; MpcOptions' default 0.1 is meant
# for the plant file's 100 mm/s actuator). Exit 1 today: no cheap site recovers (README).
name: claim_mpc
description: >-
  The default study's design space with every finalist and the paper's sites flown with the
  MPC (roll gimbal and free flight from trim, 6 rad/s roll kick, micro servo speed): the
  check of issue 12's claim.
plant: aerobat
seed: 20240521
design_space:
  geometry:
    - {name: L2b, lower: 3.0, upper: 5.5}
    - {name: L2c, lower: 1.5, upper: 4.5}
    - {name: L5c, lower: 75.0, upper: 82.0}
  candidate_sites: [L3b, L5a, L5b, L4, L5d, L6, L7b, L7c]
  sites_per_wing: 1
  mirrored: true
requirement:
  roll_rate_to_stop_radps: 6
screening:
  actuator: micro_servo
  num_samples: 60
optimizer:
  algorithm: LN_COBYLA
  max_evaluations: 40
  starts: 2
validation:
  top_k: 3
  controller: mpc
  mpc: {actuator_margin: 0.9}
  require_attitude_settle: true
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 5}
    - {name: free_flight_kick, stand: free, trim: true, roll_kick_radps: 6, cycles: 5}
compare_with_paper: true
