# Question: real muscles only pull. If each actuator of the paper's case 1 is replaced by an antagonistic pair of
# pull-only muscles (six muscles: shoulder, elbow and bi-articular flexor/extensor pairs, each 0 <= u <= F), is the
# arm's capability the same, and how do the ellipsoid of eq. (18) and the exact capability set judge it? Then: how
# should the total output be split between the three pairs?
#
# A flexor/extensor pair with 0 <= u <= F gives joint torques in [-F, F], as one actuator |u| <= F, and counts
# F/2 + F/2 = F in the total output (the sum of half-ranges): six muscles of F = 2/3 have the paper's total 2 and
# exactly the capability set of case 1. The extended ellipsoid of eq. (18) sees six actuators and judges them
# differently: the report shows both.
# All angles are in degrees.
name: pull_only_six_muscles
title: "Six pull-only muscles in three antagonistic pairs"
seed: 0
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder_motor, joints: {joint1: 1}, limit: 1}
  - {name: elbow_motor, joints: {joint2: 1}, limit: 1}
  - {name: shoulder_flexor, joints: {joint1: 1}, limit: {lower: 0, upper: 2/3, bounds: [0, 1]}}
  - {name: shoulder_extensor, joints: {joint1: -1}, limit: {lower: 0, upper: 2/3, bounds: [0, 1]}}
  - {name: elbow_flexor, joints: {joint2: 1}, limit: {lower: 0, upper: 2/3, bounds: [0, 1]}}
  - {name: elbow_extensor, joints: {joint2: -1}, limit: {lower: 0, upper: 2/3, bounds: [0, 1]}}
  - {name: bi_flexor, joints: {joint1: 1, joint2: 1}, limit: {lower: 0, upper: 2/3, bounds: [0, 1]}}
  - {name: bi_extensor, joints: {joint1: -1, joint2: -1}, limit: {lower: 0, upper: 2/3, bounds: [0, 1]}}
designs:
  - name: conventional
    description: two symmetric joint actuators, L = diag(1, 1)
    actuators: [shoulder_motor, elbow_motor]
    baseline: true
  - name: mono_pairs
    description: four pull-only muscles, no bi-articular pair
    actuators: [shoulder_flexor, shoulder_extensor, elbow_flexor, elbow_extensor]
    limits:
      shoulder_flexor: {lower: 0, upper: 1}
      shoulder_extensor: {lower: 0, upper: 1}
      elbow_flexor: {lower: 0, upper: 1}
      elbow_extensor: {lower: 0, upper: 1}
  - name: six_muscles
    description: three antagonistic pairs, each muscle 0..2/3
    actuators: [shoulder_flexor, shoulder_extensor, elbow_flexor, elbow_extensor, bi_flexor, bi_extensor]
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 5, stop: 175, num: 35}
evaluate:
  measures: [MFE, DME]
  representations: [ellipsoid, polytope]
optimize:
  - name: pair_split_polytope
    start: six_muscles
    budget: 2
    ties: [[shoulder_flexor, shoulder_extensor], [elbow_flexor, elbow_extensor], [bi_flexor, bi_extensor]]
    objective: {measure: MFE, index: w_v, representation: polytope}
    solver: {starts: 6}
  - name: pair_split_ellipsoid
    start: six_muscles
    budget: 2
    ties: [[shoulder_flexor, shoulder_extensor], [elbow_flexor, elbow_extensor], [bi_flexor, bi_extensor]]
    objective: {measure: MFE, index: w_v, representation: ellipsoid}
    solver: {starts: 6}
figures:
  - {kind: indices, name: indices_mfe, measure: MFE}
  - {kind: capability, name: force_regions, measure: MFE, posture: [30, 60], designs: [conventional, mono_pairs, six_muscles]}
  - {kind: split, name: optimal_split}
