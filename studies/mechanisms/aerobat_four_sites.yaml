# The Aerobat armwing with the linkage of studies/four_sites_mpc.yaml's best design: six lengths
# reshaped (L2b -0.431, L2c 7.745, L5c 85.424, P8x 9.362, L2a 34.482, L6 37.702 mm) so that four
# micro-servo primers per wing (L4, L5a, L5b, P8y) each hold at most 30 N; everything else as
# studies/mechanisms/aerobat.yaml, the paper's primer sites L3b, L5a, L5b with their ranges.
# studies/paper_sites_reshaped_mpc.yaml flies the paper's sites and the four sites on it.
name: aerobat_armwing_four_sites
description: "Aerobat armwing linkage (Northeastern SiliconSynapse lab): crank, coupler, bent humerus, rod, rocker, rod, radius/handwing; ten revolute joints, three RRR dyads solved in order."
parameters:
  P1x: {value: -10, unit: mm, description: crank pivot x}
  P1y: {value: -9.8000000000000007, unit: mm, description: crank pivot y}
  P5x: {value: 20.673237657000001, unit: mm, description: "shoulder (humerus) pivot x, 22 cos 20deg"}
  P5y: {value: 7.524443153, unit: mm, description: "shoulder (humerus) pivot y, 22 sin 20deg"}
  P8x: {value: 9.3623040400114519, unit: mm, description: "rocker pivot x, reshaped (four_sites_mpc; nominal 22 cos 65deg)"}
  P8y: {value: 19.938771315, unit: mm, description: "rocker pivot y, 22 sin 65deg"}
  L1: {value: 7.5, unit: mm, description: crank length}
  L2a: {value: 34.481712258389379, unit: mm, description: "coupler length, crank pin to humerus lever pin, reshaped (four_sites_mpc)"}
  L2b: {value: -0.43106281735930008, unit: mm, description: "branch point x in the coupler frame, reshaped (four_sites_mpc; nominal 5 mm at 35deg)"}
  L2c: {value: 7.744738410250303, unit: mm, description: "branch point y in the coupler frame, reshaped (four_sites_mpc; nominal 5 mm at 35deg)"}
  L3a: {value: 50, unit: mm, description: "humerus length, shoulder to elbow (along the link)"}
  L3b: {value: 6.71, unit: mm, primer: [5.877, 20.13], description: humerus lever arm (primer site)}
  L3c: {value: 6, unit: mm, description: humerus bend offset}
  alpha3: {value: -15, unit: deg, description: humerus bend angle}
  L4: {value: 36, unit: mm, description: rod 4 length}
  L5a: {value: 11.18, unit: mm, primer: [9.7919999999999998, 18.43], description: "rocker pin for rod 4, first coordinate (primer site)"}
  L5b: {value: 10, unit: mm, primer: [8.7590000000000003, 11.654999999999999], description: "rocker pin for rod 4, second coordinate (primer site)"}
  L5c: {value: 85.423610546480859, unit: mm, description: "rocker pin for rod 6, first coordinate, reshaped (four_sites_mpc)"}
  L5d: {value: -3.8900000000000001, unit: mm, description: "rocker pin for rod 6, second coordinate"}
  L6: {value: 37.702489995832046, unit: mm, description: "rod 6 length, reshaped (four_sites_mpc)"}
  L7a: {value: 90, unit: mm, description: radius segment length used for its centre of mass (plant)}
  L7b: {value: 35, unit: mm, description: "rod 6 pin on the radius, first coordinate"}
  L7c: {value: 15, unit: mm, description: "rod 6 pin on the radius, second coordinate"}
  Ltip: {value: 132, unit: mm, description: wingtip distance from the elbow along the radius (plots)}
ground:
  P1: [P1x, P1y]
  P5: [P5x, P5y]
  P8: [P8x, P8y]
links:
  crank:
    angle: crank
    points: {pivot: [0, 0], tip: [L1, 0]}
  coupler:
    angle: coupler
    initial_deg: 51.062
    points: {crank_pin: [0, 0], lever_pin: [L2a, 0], branch: [L2b, L2c]}
  humerus:
    angle: shoulder
    initial_deg: 11.345
    points:
      pivot: [0, 0]
      lever_pin: [-L3b*cos(alpha3) + L3c*sin(alpha3), L3b*sin(alpha3) + L3c*cos(alpha3)]
      elbow: [L3a + L3c*sin(alpha3), L3c*cos(alpha3)]
  rod4:
    angle: rod4
    initial_deg: 83.039
    points: {coupler_pin: [0, 0], rocker_pin: [L4, 0]}
  rocker:
    angle: rocker
    initial_deg: 28.379
    points: {pivot: [0, 0], rod4_pin: [-L5a, L5b], rod6_pin: [L5c, L5d]}
  rod6:
    angle: rod6
    initial_deg: -47.412
    points: {rocker_pin: [0, 0], radius_pin: [L6, 0]}
  radius:
    angle: distal
    initial_deg: -16.077
    points: {elbow: [0, 0], rod6_pin: [L7b, L7c], tip: [Ltip, 0]}
joints:
  - [ground.P1, crank.pivot]
  - [crank.tip, coupler.crank_pin]
  - [coupler.lever_pin, humerus.lever_pin]
  - [ground.P5, humerus.pivot]
  - [coupler.branch, rod4.coupler_pin]
  - [rod4.rocker_pin, rocker.rod4_pin]
  - [ground.P8, rocker.pivot]
  - [rocker.rod6_pin, rod6.rocker_pin]
  - [rod6.radius_pin, radius.rod6_pin]
  - [humerus.elbow, radius.elbow]
input: crank
reference_crank_deg: -90
relative_angles:
  elbow: [distal, shoulder]
