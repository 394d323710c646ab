# The Aerobat armwing computational structure (left wing), the one-DOF closed-chain linkage
# driven by one crank that produces the whole flap-and-fold gait.
# Source: ../shared/reference/aerobat-model.md §1 (geometry, from the group's public simulation
# code and papers arXiv 2103.16566, 2207.12353) and §2 (primer ranges). The right wing is the
# mirror image (body y -> -y, angles negated); primer/plant code mirrors it, this file does not.
#
# Plane: linkage x = body +y (outboard), linkage y = body +z (up). Angles from +x, CCW positive.
# Lengths in mm, angles in degrees. Every length and coordinate is a named parameter, so every
# one is a candidate primer site and design variable.
name: aerobat_armwing
description: >-
  Aerobat armwing linkage (Northeastern SiliconSynapse lab): crank, coupler, bent humerus,
  rod, rocker, rod, radius/handwing; ten revolute joints, three RRR dyads solved in order.

parameters:
  # Ground pivots. P5 = 22 mm at 20 deg, P8 = 22 mm at 65 deg from the crank-side origin.
  P1x: {value: -10.0, unit: mm, description: crank pivot x}
  P1y: {value: -9.8, unit: mm, description: crank pivot y}
  P5x: {value: 20.673237657, unit: mm, description: "shoulder (humerus) pivot x, 22 cos 20deg"}
  P5y: {value: 7.524443153, unit: mm, description: "shoulder (humerus) pivot y, 22 sin 20deg"}
  P8x: {value: 9.297601758, unit: mm, description: "rocker pivot x, 22 cos 65deg"}
  P8y: {value: 19.938771315, unit: mm, description: "rocker pivot y, 22 sin 65deg"}
  # Link 1, crank.
  L1: {value: 7.5, unit: mm, description: crank length}
  # Link 2, coupler (three joints): crank pin, humerus lever pin, side branch for rod 4.
  L2a: {value: 35.0, unit: mm, description: "coupler length, crank pin to humerus lever pin"}
  L2b: {value: 4.095760221, unit: mm, description: branch point x in the coupler frame (5 mm at 35deg)}
  L2c: {value: 2.867882182, unit: mm, description: branch point y in the coupler frame (5 mm at 35deg)}
  # Link 3, bent humerus (three joints): shoulder pivot, lever pin, elbow.
  L3a: {value: 50.0, unit: mm, description: "humerus length, shoulder to elbow (along the link)"}
  L3b: {value: 6.71, unit: mm, primer: [5.877, 20.13], description: humerus lever arm (primer site)}
  L3c: {value: 6.0, unit: mm, description: humerus bend offset}
  alpha3: {value: -15.0, unit: deg, description: humerus bend angle}
  # Link 4, rod from the coupler branch to the rocker.
  L4: {value: 36.0, unit: mm, description: rod 4 length}
  # Link 5, rocker (three joints): pivot P8, pin for rod 4 at (-L5a, L5b), pin for rod 6 at (L5c, L5d).
  L5a: {value: 11.18, unit: mm, primer: [9.792, 18.43], description: "rocker pin for rod 4, first coordinate (primer site)"}
  L5b: {value: 10.0, unit: mm, primer: [8.759, 11.655], description: "rocker pin for rod 4, second coordinate (primer site)"}
  L5c: {value: 78.78, unit: mm, description: "rocker pin for rod 6, first coordinate"}
  L5d: {value: -3.89, unit: mm, description: "rocker pin for rod 6, second coordinate"}
  # Link 6, rod from the rocker to the radius.
  L6: {value: 36.0, unit: mm, description: rod 6 length}
  # Link 7, radius / handwing, pivoting at the elbow; rod 6 pins at (L7b, L7c).
  L7a: {value: 90.0, unit: mm, description: radius segment length used for its centre of mass (plant)}
  L7b: {value: 35.0, unit: mm, description: "rod 6 pin on the radius, first coordinate"}
  L7c: {value: 15.0, unit: mm, description: "rod 6 pin on the radius, second coordinate"}
  Ltip: {value: 132.0, unit: mm, description: wingtip distance from the elbow along the radius (plots)}

ground:
  P1: [P1x, P1y]
  P5: [P5x, P5y]
  P8: [P8x, P8y]

# initial_deg: the intended assembly branch at the reference crank angle -90 deg, from the
# starting configuration in aerobat-model.md §1 (0.8912, 1.4493, 0.1980, -0.2806, 0.4953,
# -0.8275 rad).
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
      # R(-alpha3) (-L3b, L3c)
      lever_pin: ["-L3b*cos(alpha3) + L3c*sin(alpha3)", "L3b*sin(alpha3) + L3c*cos(alpha3)"]
      elbow: ["L3a + L3c*sin(alpha3)", "L3c*cos(alpha3)"]
  rod4:
    angle: rod4
    initial_deg: 83.039
    points: {coupler_pin: [0, 0], rocker_pin: [L4, 0]}
  rocker:
    angle: rocker
    initial_deg: 28.379
    points: {pivot: [0, 0], rod4_pin: ["-L5a", L5b], rod6_pin: [L5c, L5d]}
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
  - [coupler.lever_pin, humerus.lever_pin]     # loop A
  - [ground.P5, humerus.pivot]
  - [coupler.branch, rod4.coupler_pin]
  - [rod4.rocker_pin, rocker.rod4_pin]          # loop B
  - [ground.P8, rocker.pivot]
  - [rocker.rod6_pin, rod6.rocker_pin]
  - [rod6.radius_pin, radius.rod6_pin]          # loop C
  - [humerus.elbow, radius.elbow]

input: crank
reference_crank_deg: -90
relative_angles:
  elbow: [distal, shoulder]   # elbow flexion = distal - shoulder
