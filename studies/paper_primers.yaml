# The seed's case: the paper's three primer sites (L3b, L5a, L5b, the shiftable lengths of the
# group's code) at the nominal Aerobat geometry, each screened alone and all three sharing the
# correction (the reference), then flown with the collocation MPC after the seed's 6 rad/s roll
# kick on the roll gimbal and in free flight from the trimmed orbit (the seed's result, issue 11,
# here at the micro servo's speed: 0.98 / 0.93 wingbeats; `primer simulate` with the plant
# file's 100 mm/s actuator gives 1.56 / 0.96). No geometry is optimized: this is the baseline
# the other studies are compared with.
name: paper_primers
description: >-
  The paper's primer sites at the nominal Aerobat geometry, screened for the micro_servo class
  and flown in closed loop (6 rad/s roll kick, MPC, roll gimbal and free flight from trim).
plant: aerobat
seed: 20240521
design_space:
  candidate_sites: [L3b, L5a, L5b]
  sites_per_wing: 1
  mirrored: true
screening:
  actuator: micro_servo
optimizer:
  algorithm: LN_COBYLA
  max_evaluations: 1
  starts: 1
# The flights fly the screened class, the micro servo (15 mm/s, design/design.h); the MPC may
# lead the primers by 0.9 of its linear range (13.5 mm/s; MpcOptions' default 0.1 is meant for
# the plant file's 100 mm/s actuator, 10 mm/s).
validation:
  top_k: 3
  controller: mpc
  mpc: {actuator_margin: 0.9}
  require_attitude_settle: true
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 5}
    - {name: free_flight_kick, stand: free, trim: true, roll_kick_radps: 6, cycles: 5}
compare_with_paper: true
