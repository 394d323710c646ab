# A self-locking micro linear servo: a small DC gearmotor driving a lead screw, the class of the
# 15-20 g "micro linear actuators" with a potentiometer for position feedback sold for small
# robots (e.g. the Actuonix PQ12 family). Every value below is a [choice] of this project, set
# to the order of magnitude of that class; none is a measured datasheet value of one product.
name: micro_servo
description: >-
  Self-locking micro linear servo (DC gearmotor + lead screw, position feedback): holds a
  length with no power, moves slowly.
# [choice] usable travel (mm).
stroke_mm: 20
# [choice] force it can hold and move continuously (N).
rated_force_n: 30
# [choice] short-time (stall) force (N).
peak_force_n: 50
# [choice] no-load speed (mm/s); at rated force about half of it.
max_speed_mmps: 15
# [choice] axial stiffness of the screw train when holding (N/mm).
stiffness_npmm: 200
# [choice] electrical to mechanical efficiency when moving (gears and screw included).
efficiency: 0.2
# A self-locking lead screw holds its load without current: 0 W.
holding_power_w: 0
self_locking: true
# [choice] mass (g).
mass_g: 15
