name: bad
mechanism: nosuchmechanism
primer_sites: [L1, bogus]
body: {mass_g: -60, inertia_kgm2: [1, 2]}
humerus: {mass_g: 2, inertia_kgm2: [4.17e-7, 8.17e-7, 1.23e-6], colour: red}
radius: {mass_g: .nan, inertia_kgm2: [5.63e-6, 1.63e-6, 7.27e-6]}
shoulder_offset_x_mm: [1]
gravity_mps2: -9.81
crank: {frequency_hz: 0, regulator_gain_per_s: 400}
aero: {quasi_steady_model: magic}
initial: {forward_speed_mps: 1e400}
