# The four-site design of studies/four_sites_mpc.yaml held near the nominal gait: the best
# trade-off found for issue 12's claim, NOT the claim's answer. Four micro-servo primers per wing
# (L4, L5a, L5b, P8y), nine linkage lengths reshaped, and the gait_deviation constraint: the RMS
# change of the shoulder and distal angles from the nominal gait at most 6 deg (four_sites_mpc's
# design: 12.7 deg, with stroke and fold within 2 deg). Found by continuation (9 variables in
# wide bounds with the limit 8 then 6, then refined twice in a box around the least-violating
# point); this box is the last refinement (8 COBYLA starts, 2761 evaluations, 20 s at load 3).
# The design: L2b 0.325, L2c 8.152, L5c 83.004, P8x 10.487, L2a 34.854, L6 38.043, L5d -5.937,
# L7b 32.399, L7c 12.922 mm; W 0.039 J per correction (23x less than the paper's three sites'
# 0.90 J), authority 16.6e-3 N*m/mm together, peak 30.0 / 14.2 / 27.0 / 28.7 N, gait deviation
# 6.0 deg; its trimmed orbit 5.35 m/s, pitch -43.7 deg mean (nominal 4.82 m/s, -39.0; the
# four_sites_mpc design's 5.79, -49.8). Flown with the MPC as in claim_mpc.yaml (5-node horizon,
# micro servo 15 mm/s, lead margin 0.9, default cost) after the seed's 6 rad/s roll kick:
# attitude settles in 1.24 wingbeats on the roll gimbal and 1.35 in free flight from the trim
# (peak 4.4 / 7.2 deg), against the paper's sites' 0.98 / 0.93 (4.9 / 6.5 deg). Held to 4 deg no
# design was found feasible. Exit 0 because the design passes its validation; it recovers slower
# than the paper's sites (README, "Design studies").
name: four_sites_gait_mpc
description: >-
  Four micro-servo primers per wing (L4, L5a, L5b, P8y), nine reshaped linkage lengths, the gait
  within 6 deg RMS of the nominal, flown with the MPC on the roll gimbal and in free flight.
plant: aerobat
seed: 20240521
design_space:
  geometry:
    - {name: L2b, lower: 0.156055, upper: 0.546055}
    - {name: L2c, lower: 7.853614, upper: 8.363614}
    - {name: L5c, lower: 82.344745, upper: 83.004745}
    - {name: P8x, lower: 10.367130, upper: 10.487130}
    - {name: L2a, lower: 34.853324, upper: 34.925324}
    - {name: L6, lower: 37.823689, upper: 38.063689}
    - {name: L5d, lower: -6.063017, upper: -5.703017}
    - {name: L7b, lower: 32.115846, upper: 32.715846}
    - {name: L7c, lower: 12.723996, upper: 13.203996}
  candidate_sites: [L4, L5a, L5b, P8y]
  sites_per_wing: 4
  mirrored: true
requirement:
  roll_rate_to_stop_radps: 6
  max_correction_wingbeats: 0.6
screening:
  actuator: micro_servo
  num_samples: 60
  gait_deviation_tolerance_deg: 6
optimizer:
  algorithm: LN_COBYLA
  max_evaluations: 800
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
