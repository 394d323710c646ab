# The Aerobat full plant with the group's body damping (built in as `aerobat_group`): the
# `aerobat` plant (the group's simulation mass set) plus the body damping of the group's MATLAB
# parameter block. Source for every value: ../shared/reference/aerobat-model.md (§2 primers, §3 the
# full plant, §4 aerodynamics), which gathers the seed paper ("Actuation and Flight Control of
# High-DOF Dynamic Morphing Wing Flight by Shifting Structure Response"), the group's papers
# (arXiv 2103.16566, 2207.12353, ...) and the group's public simulation code.
# Units: grams, millimetres, degrees and the units the field names state; SI inside.
name: aerobat_group
description: >-
  Aerobat: floating body plus humerus and radius segments per wing slaved to the armwing
  linkage, crank regulated at 10 Hz, group's simulation mass set, group's body damping
  (0.01, 0.05, 0.01) N·m·s/rad.

# §1: the left armwing linkage (the right wing is its mirror image).
mechanism: aerobat
# §2: the three shiftable lengths of the group's code (each has a primer range in the
# mechanism file).
primer_sites: [L3b, L5a, L5b]

# §3, "group's simulation" column. Body: cylinder r = 25 mm, l = 40 mm, axis along x.
body: {mass_g: 60, inertia_kgm2: [1.875e-5, 1.738e-5, 1.738e-5]}
# §3: humerus segment, plate 50 x 70 x 0.5 mm (segment frame: x chord, y span, z normal).
humerus: {mass_g: 2, inertia_kgm2: [4.17e-7, 8.17e-7, 1.23e-6]}
# §3: radius segment, plate 130 x 70 x 0.5 mm (span y 130, chord x 70, thickness t 0.5), 4 g:
# Ix = m (b_y² + t²)/12, Iy = m (c_x² + t²)/12, Iz = m (b_y² + c_x²)/12, to 4 digits. A thin
# plate sits on the triangle inequality's boundary (Ix + Iy - Iz = m t²/6): 3 digits gave
# Ix + Iy = 7.26e-6 < Iz = 7.27e-6 (rejected); 4 digits are 1.4e-4 over, within the rounding
# slack the plant allows.
radius: {mass_g: 4, inertia_kgm2: [5.633e-6, 1.633e-6, 7.267e-6]}
# §3: offset_x = -42 mm, wing root behind the body centre of mass (the shoulder's y, z are the
# linkage's own P5).
shoulder_offset_x_mm: -42
# §3: gravity 9.81 m/s².
gravity_mps2: 9.81
# §3: joint damping 0, as in the group's simulations. The MuJoCo model's 0.01 / 0.02 N·m·s/rad
# sit on position-servoed joints; with the crank regulated they do nothing to the body and only
# add about 94 W per wing to the motor (40-100x the aerodynamic power).
joint_damping: {shoulder_nms_per_rad: 0, elbow_nms_per_rad: 0}
# The group's MATLAB parameter block: body damping (0.01, 0.05, 0.01) N·m·s/rad for roll,
# pitch, yaw (its Python port uses a yaw-only 0.15). What it does: with the robot's roll inertia
# (about 1e-4 kg·m² with the wings spread) the roll damper has a time constant I_xx/C of about
# 10 ms; measured in free flight from the reference start, a 6 rad/s roll rate (the seed's
# disturbance) falls to 2.4 rad/s in 10 ms and below 0.5 rad/s in 25 ms, a quarter of a
# wingbeat (without it the wings' own damping takes about 40 ms to reach 1 rad/s): the roll
# rejection the seed's controller is asked for then happens without any control. A modelling
# choice to compare against, not a default.
body_damping: {roll_nms_per_rad: 0.01, pitch_nms_per_rad: 0.05, yaw_nms_per_rad: 0.01}
# §3: flapping frequency 10 Hz (seed paper); crank regulator k = 400 1/s.
crank: {frequency_hz: 10, regulator_gain_per_s: 400}
# §2 [choice]: primer response, first-order lag 10 ms, rate limit 100 mm/s (stroke limits are
# the primer ranges of the mechanism file).
primer_actuator: {time_constant_ms: 10, rate_limit_mmps: 100}
# §3 [choice]: air density 1.225 kg/m³ (the group's code uses 1.0); §4: Dickinson et al. 1999
# coefficients (default), unsteady Wagner/lifting-line lift (the seed's Σ_Aero), forced by the
# bounded demand 1/2 c U CL_fit(alpha) (§4: the linear demand 1/2 a0 c U alpha gives CL = 6-9 on
# the distal strips at alpha = 60-80 deg and tumbles the robot; src/aero/aero_model.h).
aero:
  air_density_kgpm3: 1.225
  quasi_steady_model: dickinson1999
  unsteady_lift: true
  circulation_demand: quasi_steady_lift
# §3: the flight condition of the group's Python port: forward speed 2.08 m/s, pitch 16°
# nose-up, crank starting at -90°, aero states zero, body rates zero. It comes from a
# thruster-assisted 4.75 Hz variant of the group's code (tail option, roll -5°); it is NOT a
# trim of this 10 Hz tailless plant, which is neither trimmed nor statically stable there
# (`primer trim` finds this plant's periodic orbit). [choice] the crank starts at its
# regulated speed (10 Hz) so that flapping is steady from t = 0.
initial:
  forward_speed_mps: 2.08
  pitch_deg: 16
  roll_deg: 0
  yaw_deg: 0
  crank_deg: -90
  crank_rate_hz: 10
  body_rates_radps: [0, 0, 0]
  position_m: [0, 0, 0]
