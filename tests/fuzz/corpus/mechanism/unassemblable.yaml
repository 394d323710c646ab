# Assembles at the reference crank angle, but no link can turn fully (non-Grashof): the loop
# cannot close for part of the cycle, a GaitSummary status rather than an error.
name: triple_rocker
parameters:
  a: {value: 35, unit: mm}
  b: {value: 40, unit: mm}
  c: {value: 30, unit: mm}
  gx: {value: 50, unit: mm}
ground:
  O: [0, 0]
  C: [gx, 0]
links:
  crank: {angle: crank, points: {pivot: [0, 0], tip: [a, 0]}}
  coupler: {angle: coupler, initial_deg: 40, points: {a_pin: [0, 0], b_pin: [b, 0]}}
  rocker: {angle: rocker, initial_deg: 120, points: {pivot: [0, 0], pin: [c, 0]}}
joints:
  - [ground.O, crank.pivot]
  - [crank.tip, coupler.a_pin]
  - [coupler.b_pin, rocker.pin]
  - [ground.C, rocker.pivot]
input: crank
