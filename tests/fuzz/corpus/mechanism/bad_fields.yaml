name: bad
parameters:
  a: {value: 20, unit: inch}
  b: {value: -60, unit: mm, colour: red}
  c: {value: [50], unit: mm}
ground:
  O: [0, 0, 0]
  C: [gx + 1, 0]
links:
  crank: {angle: crank, points: {pivot: [0, 0], tip: [a, 1.5]}}
joints:
  - [ground.O, crank.nowhere]
  - [crank.tip]
input: rocker
