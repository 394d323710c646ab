# The Aerobat full plant, the CAD mass set (built in as `aerobat_cad`; the default plant is
# `aerobat`). Source for every value: ../shared/reference/aerobat-model.md (§2 primers, §3 the
# full plant, §4 aerodynamics), which gathers the seed paper ("Actuation and Flight Control of
# High-DOF Dynamic Morphing Wing Flight by Shifting Structure Response"), the group's papers
# (arXiv 2103.16566, 2207.12353, ...) and the group's public simulation code.
# Units: grams, millimetres, degrees and the units the field names state; SI inside.
name: aerobat_cad
description: >-
  Aerobat: floating body plus humerus and radius segments per wing slaved to the armwing
  linkage, crank regulated at 10 Hz, CAD mass set.

# §1: the left armwing linkage (the right wing is its mirror image).
mechanism: aerobat
# §2: the three shiftable lengths of the group's code (each has a primer range in the
# mechanism file).
primer_sites: [L3b, L5a, L5b]

# §3, "CAD model" column. Body: CAD mass and diagonal inertia.
body: {mass_g: 31.3, inertia_kgm2: [2.209e-4, 9.853e-5, 2.208e-4]}
# §3: humerus segment, CAD principal inertia [choice: principal axes taken as the segment frame].
humerus: {mass_g: 1.705, inertia_kgm2: [4.02e-6, 3.70e-6, 3.25e-7]}
# §3: radius segment, CAD principal inertia [same choice].
radius: {mass_g: 3.711, inertia_kgm2: [1.27e-5, 9.99e-6, 2.75e-6]}
# §3: the CAD/MuJoCo layout puts the shoulders near x = 0, at +5.2 and -4.2 mm from the body
# centre of mass (left and right differ in the CAD); the plant's wings are mirror images, so it
# takes their mean, +0.5 mm. (The -42 mm of the `aerobat` plant is the group's *simulation*
# value, not the CAD geometry.) The shoulder's y, z are the linkage's own P5.
shoulder_offset_x_mm: 0.5
# §3: gravity 9.81 m/s².
gravity_mps2: 9.81
# §3: joint damping 0, as in the group's simulations (the MuJoCo model's 0.01 / 0.02 N·m·s/rad
# sit on position-servoed joints; here they would only dissipate motor power).
joint_damping: {shoulder_nms_per_rad: 0, elbow_nms_per_rad: 0}
# §3: body aerodynamic damping 0 on every axis (the wings' own damping is in the strip model;
# see aerobat.yaml and the `aerobat_group` plant for the group's MATLAB values).
body_damping: {roll_nms_per_rad: 0, pitch_nms_per_rad: 0, yaw_nms_per_rad: 0}
# §3: flapping frequency 10 Hz (seed paper); crank regulator k = 400 1/s.
crank: {frequency_hz: 10, regulator_gain_per_s: 400}
# §2 [choice]: primer response, first-order lag 10 ms, rate limit 100 mm/s (stroke limits are
# the primer ranges of the mechanism file).
primer_actuator: {time_constant_ms: 10, rate_limit_mmps: 100}
# §3 [choice]: air density 1.225 kg/m³ (the group's code uses 1.0); §4: Dickinson et al. 1999
# coefficients (default), unsteady Wagner/lifting-line lift (the seed's Σ_Aero), forced by the
# bounded demand 1/2 c U CL_fit(alpha) (see aerobat.yaml).
aero:
  air_density_kgpm3: 1.225
  quasi_steady_model: dickinson1999
  unsteady_lift: true
  circulation_demand: quasi_steady_lift
# §3: the flight condition of the group's Python port, a thruster-assisted 4.75 Hz variant
# (not a trim of this plant): forward speed 2.08 m/s, pitch 16° nose-up, crank starting at
# -90°, aero states zero, body rates zero. [choice] the crank starts at its regulated speed
# (10 Hz) so that flapping is steady from t = 0.
initial:
  forward_speed_mps: 2.08
  pitch_deg: 16
  roll_deg: 0
  yaw_deg: 0
  crank_deg: -90
  crank_rate_hz: 10
  body_rates_radps: [0, 0, 0]
  position_m: [0, 0, 0]
