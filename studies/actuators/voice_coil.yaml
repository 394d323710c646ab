# A direct-drive voice-coil linear actuator: a coil moving in a permanent-magnet gap, no gears,
# fast, backdrivable. Every value below is a [choice] of this project, set to the order of
# magnitude of small moving-coil actuators of about 20-30 g; none is a measured datasheet value
# of one product.
name: voice_coil
description: >-
  Direct-drive voice coil (moving coil, no gears): fast and backdrivable, so it must draw
  current to hold a force; its stiffness comes from the position loop.
# [choice] usable travel (mm).
stroke_mm: 6
# [choice] continuous force (N), limited by coil heating.
rated_force_n: 5
# [choice] short-time peak force (N).
peak_force_n: 15
# [choice] speed it can reach under load (mm/s).
max_speed_mmps: 500
# [choice] closed-loop position stiffness the servo can give (N/mm).
stiffness_npmm: 5
# [choice] efficiency when moving.
efficiency: 0.3
# [choice] coil power at rated force (W); it grows with the square of the force held.
holding_power_w: 4
self_locking: false
# [choice] mass (g).
mass_g: 25
