name: own_mechanism
mechanism: studies/mechanisms/aerobat.yaml
body: {mass_g: 60, inertia_kgm2: [1.875e-5, 1.738e-5, 1.738e-5]}
humerus: {mass_g: 2, inertia_kgm2: [4.17e-7, 8.17e-7, 1.23e-6]}
radius: {mass_g: 4, inertia_kgm2: [5.63e-6, 1.63e-6, 7.27e-6]}
shoulder_offset_x_mm: -42
gravity_mps2: 9.81
joint_damping: {shoulder_nms_per_rad: 0.01, elbow_nms_per_rad: 0.02}
crank: {frequency_hz: 10, regulator_gain_per_s: 400}
primer_actuator: {time_constant_ms: 10, rate_limit_mmps: 100}
initial: {forward_speed_mps: 2.08, pitch_deg: 16, crank_deg: -90}
