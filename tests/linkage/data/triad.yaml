# A mechanism that does not decompose into dyads: a crank drives an Assur class-III group (a
# ternary link T held by three binary links, one to the crank, two to the ground), so it is
# solved by Newton on the full loop equations.
name: triad
parameters:
  r: {value: 2, unit: mm}
  l1: {value: 48.41, unit: mm}
  l2: {value: 31.62, unit: mm}
  l3: {value: 32.02, unit: mm}
  tx: {value: 30, unit: mm}
  ux: {value: 15, unit: mm}
  uy: {value: 20, unit: mm}
  g2x: {value: 80, unit: mm}
  g3x: {value: 30, unit: mm}
  g3y: {value: 70, unit: mm}
ground: {O: [0, 0], G2: [g2x, 0], G3: [g3x, g3y]}
links:
  crank: {points: {pivot: [0, 0], tip: [r, 0]}}
  b1: {initial_deg: 38.3, points: {p: [0, 0], q: [l1, 0]}}
  tri: {initial_deg: 0, points: {t1: [0, 0], t2: [tx, 0], t3: [ux, uy]}}
  b2: {initial_deg: 108.4, points: {g: [0, 0], t: [l2, 0]}}
  b3: {initial_deg: -38.66, points: {g: [0, 0], t: [l3, 0]}}
joints:
  - [ground.O, crank.pivot]
  - [crank.tip, b1.p]
  - [b1.q, tri.t1]
  - [tri.t2, b2.t]
  - [ground.G2, b2.g]
  - [tri.t3, b3.t]
  - [ground.G3, b3.g]
input: crank
reference_crank_deg: 0
