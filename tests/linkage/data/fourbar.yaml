# A crank-rocker four-bar (Grashof: 20 + 60 <= 45 + 50), for Freudenstein's equation.
name: fourbar
parameters:
  a: {value: 20, unit: mm, description: crank}
  b: {value: 60, unit: mm, description: coupler}
  c: {value: 45, unit: mm, description: rocker}
  d: {value: 50, unit: mm, description: ground link}
ground: {O: [0, 0], C: [d, 0]}
links:
  crank: {points: {pivot: [0, 0], tip: [a, 0]}}
  coupler: {initial_deg: 40, points: {a: [0, 0], b: [b, 0]}}
  rocker: {initial_deg: 100, points: {pivot: [0, 0], tip: [c, 0]}}
joints:
  - [ground.O, crank.pivot]
  - [crank.tip, coupler.a]
  - [coupler.b, rocker.tip]
  - [ground.C, rocker.pivot]
input: crank
reference_crank_deg: 0
