# The paper's sites on a reshaped linkage, against the four-site design on the same linkage: the
# geometry of studies/four_sites_mpc.yaml's best design (mechanisms/aerobat_four_sites.yaml)
# with the paper's primers L3b, L5a, L5b (the reference), and with four primers per wing at L4,
# L5a, L5b, P8y (the design, the same as four_sites_mpc's). Both flown with the MPC as in
# claim_mpc.yaml (5-node horizon, micro servo 15 mm/s, lead margin 0.9, default cost) after the
# seed's 6 rad/s roll kick. No geometry is searched; "nominal geometry" and "the paper's sites"
# in this study's outputs mean this reshaped linkage. Found (4 s):
# - the reshaping lowers the paper's sites' W from 0.90 J to 0.11 J (L3b's roll authority grows
#   12x, to 1.1e-3 N*m/mm), but they are still no design for the micro servo: L3b holds 47 N
#   and its linearity error is 0.93 (L5a and L5b now fit: 15 and 21 N);
# - flown, the paper's sites settle in 0.96 wingbeats on the gimbal and 1.67 in free flight
#   (peak 5.0 / 9.9 deg), against 0.98 / 0.93 on the nominal linkage; the four sites 1.25 / 1.41
#   (W 0.039 J); L5a and L5b alone (W 0.039 J) 1.18 / 1.91.
# So the reshaped linkage costs free flight whichever sites fly on it: its gait differs from the
# nominal by 12.7 deg RMS (stroke and fold within 2 deg) and its trimmed orbit is steeper and
# faster (5.79 m/s, pitch -49.8 deg mean, against 4.82 m/s, -39.0 deg). Exit 0: the four-site
# design passes its validation (it is not the claim's answer, README "Design studies").
name: paper_sites_reshaped_mpc
description: >-
  The paper's primer sites and four micro-servo sites per wing on the reshaped linkage of
  four_sites_mpc, flown with the MPC on the roll gimbal and in free flight from trim.
plant: aerobat
mechanism: mechanisms/aerobat_four_sites.yaml
seed: 20240521
design_space:
  geometry: []
  candidate_sites: [L4, L5a, L5b, P8y]
  sites_per_wing: 4
  mirrored: true
requirement:
  # M_req of the nominal Aerobat (stops 6 rad/s within one wingbeat): the default would take the
  # roll inertia over this linkage's gait, a slightly different correction.
  requirement_nm: 0.006282818163916711
screening:
  actuator: micro_servo
  num_samples: 60
optimizer:
  algorithm: LN_COBYLA
  max_evaluations: 1
  starts: 1
validation:
  top_k: 1
  controller: mpc
  mpc: {actuator_margin: 0.9}
  require_attitude_settle: true
  scenarios:
    - {name: roll_gimbal_kick, stand: roll_gimbal, roll_kick_radps: 6, cycles: 5}
    - {name: free_flight_kick, stand: free, trim: true, roll_kick_radps: 6, cycles: 5}
compare_with_paper: true
