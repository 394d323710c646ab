# Every optional field: description, primer range, expressions, reference angle, relative angle.
name: fourbar_full
description: >-
  a crank-rocker with a bent coupler
parameters:
  a: {value: 20, unit: mm, primer: [18, 22], description: crank length}
  b: {value: 60, unit: mm}
  c: {value: 50, unit: mm, primer: [45.5, 55]}
  gx: {value: 50, unit: mm}
  gy: {value: -2.5, unit: mm}
  bend: {value: 12, unit: deg, primer: [-5, 30], description: coupler bend}
ground:
  O: [0, 0]
  C: [gx, gy]
links:
  crank:
    angle: crank
    points: {pivot: [0, 0], tip: [a, 0]}
  coupler:
    angle: coupler
    initial_deg: 55
    points:
      a_pin: [0, 0]
      b_pin: ["b*cos(bend)", "b*sin(bend)"]
      tracer: ["b*sqrt(0.25) - a/10", "-(c - a)/2"]
  rocker:
    angle: rocker
    initial_deg: 95
    points: {pivot: [0, 0], pin: [c, 0]}
joints:
  - [ground.O, crank.pivot]
  - [crank.tip, coupler.a_pin]
  - [coupler.b_pin, rocker.pin]
  - [ground.C, rocker.pivot]
input: crank
reference_crank_deg: 0
relative_angles:
  transmission: [coupler, rocker]
