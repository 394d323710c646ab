# Two loops: a four-bar plus a dyad hung from the coupler and a second ground pivot.
name: sixbar
parameters:
  a: {value: 15, unit: mm}
  b: {value: 55, unit: mm}
  c: {value: 45, unit: mm}
  gx: {value: 45, unit: mm}
  dx: {value: 10, unit: mm}
  dy: {value: 60, unit: mm}
  e: {value: 45, unit: mm}
  f: {value: 40, unit: mm}
ground:
  O: [0, 0]
  C: [gx, 0]
  D: [dx, dy]
links:
  crank: {angle: crank, points: {pivot: [0, 0], tip: [a, 0]}}
  coupler: {angle: coupler, initial_deg: 60, points: {a_pin: [0, 0], b_pin: [b, 0], e_pin: ["b/2", "a/2"]}}
  rocker: {angle: rocker, initial_deg: 100, points: {pivot: [0, 0], pin: [c, 0]}}
  link5: {angle: five, initial_deg: 80, points: {p: [0, 0], q: [e, 0]}}
  link6: {angle: six, initial_deg: -20, points: {p: [0, 0], q: [f, 0]}}
joints:
  - [ground.O, crank.pivot]
  - [crank.tip, coupler.a_pin]
  - [coupler.b_pin, rocker.pin]
  - [ground.C, rocker.pivot]
  - [coupler.e_pin, link5.p]
  - [link5.q, link6.q]
  - [ground.D, link6.p]
input: crank
relative_angles:
  knee: [five, six]
