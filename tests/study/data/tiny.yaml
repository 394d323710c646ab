# A tiny study for the tests (a few evaluations, one short validation flight): two candidate
# sites, one geometry variable, COBYLA for 4 evaluations from one start each.
name: tiny
description: test study
plant: aerobat
seed: 11
design_space:
  geometry:
    - {name: L4, lower: 20, upper: 60}
  candidate_sites: [L3b, L6]
requirement: {roll_rate_to_stop_radps: 6}
screening: {num_samples: 32}
optimizer: {algorithm: LN_COBYLA, max_evaluations: 4, starts: 1}
validation:
  top_k: 1
  scenarios:
    - {name: gimbal, stand: roll_gimbal, cycles: 2}
  require_attitude_settle: false
compare_with_paper: false
