# The default design study (scripts/run.sh, README): where should the Aerobat's primers sit,
# and how should three linkage lengths be shaped, so that a roll correction costs the least
# work — each finalist proven by flying it in closed loop.
#
# Design space: one primer per wing (mirrored), chosen among the paper's three sites (L3b, L5a,
# L5b) and the other length parameters the screening finds influential; three geometry
# variables of the coupler and rocker within a few mm of the nominal Aerobat. Objective: work
# per correction W = M_req * F_hat / A at the requirement that stops the seed's 6 rad/s roll
# within one wingbeat, for the micro_servo actuator class; constraints: closure, transmission
# angle no worse than the baseline's, linearity, stroke and force limits, lift and thrust,
# shoulder stroke and fold within 2 deg of the baseline gait, crank torque (design/design.h).
# The paper's sites at the nominal geometry are screened and flown as the reference.
name: default
description: >-
  Aerobat: primer site choice among eight length parameters plus three coupler/rocker lengths,
  COBYLA from two starts per site, the best design of each of the three best site choices
  flown on the roll gimbal after a 6 rad/s roll kick, against the paper's sites.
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
# Validation with the roll-rate PD baseline (design/validation.h) on the roll gimbal: the roll
# rate must settle (within 0.5 rad/s, to the end of the flight); the bank angle the PD leaves is
# reported, not required (require_attitude_settle: false). Every flight flies the screened
# class, the micro servo at its 15 mm/s (design/design.h). Free flight from trim is not flown
# here: the PD holds roll only and the Aerobat's open-loop pitch mode tumbles it. The same
# space flown with the MPC on the gimbal and in free flight from trim is
# studies/claim_mpc.yaml: no finalist recovers there (README), so this default stays a
# roll-rate check.
validation:
  top_k: 3
  controller: pd
  require_attitude_settle: false
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 5}
compare_with_paper: true
