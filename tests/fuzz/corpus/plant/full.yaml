name: full
description: every optional key, quasi-steady aero, a disturbed start
mechanism: aerobat
primer_sites: [L3b, L5b]
body: {mass_g: 55, inertia_kgm2: [2e-5, 1.7e-5, 1.7e-5]}
humerus: {mass_g: 2.5, inertia_kgm2: [4e-7, 8e-7, 1.2e-6]}
radius: {mass_g: 3.5, inertia_kgm2: [5.6e-6, 1.6e-6, 7.3e-6]}
shoulder_offset_x_mm: -40
gravity_mps2: 0
joint_damping: {shoulder_nms_per_rad: 0, elbow_nms_per_rad: 0.05}
crank: {frequency_hz: 12, regulator_gain_per_s: 200}
primer_actuator: {time_constant_ms: 5, rate_limit_mmps: 50}
aero: {air_density_kgpm3: 1.0, quasi_steady_model: dickinson1999, unsteady_lift: false, circulation_demand: linear_lift_slope}
initial:
  forward_speed_mps: 0
  pitch_deg: -10
  roll_deg: 30
  yaw_deg: -5
  crank_deg: 90
  crank_rate_hz: 0
  body_rates_radps: [2, -1, 0.5]
  position_m: [0, 0, 1]
