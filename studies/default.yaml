# The default design study (scripts/run.sh, README): where should the Aerobat's primers sit,
# and how should its coupler and rocker be shaped, so that a roll correction costs the least
# work, the primers are fast enough to make it, and the robot flies stably with them — each
# finalist proven by flying it in closed loop with the collocation MPC.
#
# Design space: three primers per wing (mirrored), chosen among the paper's three sites (L3b,
# L5a, L5b) and three more the screening finds influential (L4, L5d, P8y): twenty triples; six
# coupler and rocker lengths. Objective: work per correction W = M_req * F_hat / A at the
# requirement that stops the seed's 6 rad/s roll within one wingbeat, for the micro_servo
# actuator class; constraints: closure, transmission angle no worse than the baseline's,
# linearity, stroke and force limits, lift and thrust, shoulder stroke and fold within 2 deg of
# the baseline gait, crank torque (design/design.h), and the correction made within half a
# wingbeat at the micro servo's 15 mm/s (max_correction_wingbeats).
#
# Why three sites and this box: a single micro-servo site that is cheap in W (L6, L7b, L5d; W
# 0.07-0.08 J) has about a twentieth of the paper's sites' authority, needs 5-7 wingbeats per
# correction at 15 mm/s, and does not bring the bank back with the MPC (README, "The claim of
# issue 12"); no single site or pair is fast enough within the 30 N rating. Three sites sharing
# the correction are, once the coupler's branch point moves out (L2c 7-9 mm against the
# nominal 2.87) and the rocker pin back (L5c 82-86 against 78.78): the box below is that
# neighbourhood, found by the wider searches the README lists (the nominal geometry is outside
# it; COBYLA started there finds nothing feasible for the micro servo).
# The paper's sites at the nominal geometry are screened and flown as the reference.
name: default
description: >-
  Aerobat: three micro-servo primers per wing chosen among six length parameters, six coupler
  and rocker lengths, COBYLA from four starts per site triple; the best feasible designs flown
  with the MPC on the roll gimbal and in free flight from trim after a 6 rad/s roll kick,
  against the paper's sites.
plant: aerobat
seed: 20240521
design_space:
  geometry:
    - {name: L2b, lower: -1.5, upper: 1.0}
    - {name: L2c, lower: 6.0, upper: 9.3}
    - {name: L5c, lower: 80.0, upper: 86.0}
    - {name: P8x, lower: 8.8, upper: 10.5}
    - {name: L2a, lower: 34.0, upper: 35.5}
    - {name: L6, lower: 36.0, upper: 38.0}
  candidate_sites: [L3b, L4, L5a, L5b, L5d, P8y]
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
  max_evaluations: 200
  starts: 4
# Validation with the collocation MPC (control/mpc_controller.h; 5-node horizon, lead margin
# 0.9 of the micro servo's speed) on the roll gimbal and in free flight from the trimmed orbit:
# the attitude must settle, not only the roll rate: to the end of the flight the bank within
# 2 deg and the roll rate within 0.5 rad/s (in free flight also the pitch within 2 deg of the
# undisturbed flight's and the yaw rate within 0.5 rad/s; design/validation.h). Every flight flies the screened class, the micro
# servo at its 15 mm/s (design/design.h).
validation:
  top_k: 3
  controller: mpc
  mpc: {actuator_margin: 0.9}
  require_attitude_settle: true
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 5}
    - {name: free_flight_kick, stand: free, trim: true, roll_kick_radps: 6, cycles: 5}
compare_with_paper: true
