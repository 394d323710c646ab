# A larger search, for a cluster (studies/slurm/study.sbatch): two primers per wing among eight
# length parameters (C(8, 2) = 28 site pairs), six linkage lengths and pivot coordinates
# optimized globally (MLSL with low-discrepancy starts and COBYLA local searches) from four
# starts per pair, and the best design of each of the eight best site pairs flown in closed
# loop. At most 28 x 4 tasks x 400 = 44,800 screening evaluations (about 8 ms each on one
# core of the 2-core development machine, so an hour of one core) plus 8 x 2 flights; run it as
#   mpirun -np N build/src/cli/primer study studies/geometry_search.yaml --jobs M --resume
name: geometry_search
description: >-
  Aerobat: two primers per wing among eight length parameters and six geometry variables of
  the coupler, rod 4, rocker and its pivot, MLSL + COBYLA from four starts per site pair; the
  eight best site pairs flown on the roll gimbal after a 6 rad/s roll kick.
plant: aerobat
seed: 20240521
design_space:
  geometry:
    - {name: L2a, lower: 33.0, upper: 37.0}
    - {name: L2b, lower: 3.0, upper: 5.5}
    - {name: L2c, lower: 1.5, upper: 4.5}
    - {name: L5c, lower: 74.0, upper: 83.0}
    - {name: P8x, lower: 8.0, upper: 10.5}
    - {name: P8y, lower: 18.5, upper: 21.5}
  candidate_sites: [L3b, L5a, L5b, L4, L5d, L6, L7b, L7c]
  sites_per_wing: 2
  mirrored: true
requirement:
  roll_rate_to_stop_radps: 6
screening:
  actuator: micro_servo
  num_samples: 90
optimizer:
  algorithm: G_MLSL_LDS
  local_algorithm: LN_COBYLA
  max_evaluations: 400
  local_max_evaluations: 60
  starts: 4
validation:
  top_k: 8
  controller: pd
  require_attitude_settle: false
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 10}
    - {name: roll_gimbal_small_kick, stand: roll_gimbal, roll_kick_radps: 3, cycles: 10}
compare_with_paper: true
