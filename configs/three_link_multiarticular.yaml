# Question: a three-link planar arm can have mono-articular actuators (one joint each), bi-articular ones (shoulder
# + elbow, elbow + wrist) and a tri-articular one (all three joints). At a fixed total output, which of them are
# worth having, and how should the output be split between them for tip force (MFE: volume w_v and worst
# direction w_m of the ellipsoid) and for tip acceleration (DME: volume of the exact capability set)?
#
# The arm is redundant for the planar tip task (3 joints, 2 task rows), so the exact capability sets (polytopes) are
# evaluated beside the ellipsoids. The optimiser may give any actuator a zero limit (remove it). Postures: the
# shoulder at 0 deg, elbow and wrist over a grid. All angles are in degrees.
name: three_link_multiarticular
title: "Three-link planar arm with mono-, bi- and tri-articular actuators"
seed: 0
arm:
  type: planar
  lengths: [0.5, 0.4, 0.3]
  masses: [2.0, 1.5, 0.8]
  gravity: 0.0
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 0.5, bounds: [0, 3]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 0.5, bounds: [0, 3]}}
  - {name: wrist, joints: {joint3: 1}, limit: {value: 0.5, bounds: [0, 3]}}
  - {name: bi_shoulder_elbow, joints: {joint1: 1, joint2: 1}, limit: {value: 0.5, bounds: [0, 3]}}
  - {name: bi_elbow_wrist, joints: {joint2: 1, joint3: 1}, limit: {value: 0.5, bounds: [0, 3]}}
  - {name: tri, joints: {joint1: 1, joint2: 1, joint3: 1}, limit: {value: 0.5, bounds: [0, 3]}}
designs:
  - name: conventional
    actuators: [shoulder, elbow, wrist]
    limits: {shoulder: 1, elbow: 1, wrist: 1}
    baseline: true
  - name: mono_bi
    description: monos and the two bi-articular actuators
    actuators: [shoulder, elbow, wrist, bi_shoulder_elbow, bi_elbow_wrist]
    limits: {shoulder: 0.6, elbow: 0.6, wrist: 0.6, bi_shoulder_elbow: 0.6, bi_elbow_wrist: 0.6}
  - name: all_six
    description: every actuator, equal limits
postures:
  type: grid
  fixed: {joint1: 0}
  axes:
    joint2: {start: 20, stop: 140, num: 5}
    joint3: {start: 20, stop: 140, num: 5}
evaluate:
  measures: [MFE, DME]
  representations: [ellipsoid, polytope]
optimize:
  - {name: split_mfe_w_v, start: all_six, budget: 3, objective: {measure: MFE, index: w_v}, solver: {starts: 6}}
  - {name: split_mfe_w_m, start: all_six, budget: 3, objective: {measure: MFE, index: w_m}, solver: {starts: 6}}
  - name: split_dme_w_v_exact
    start: all_six
    budget: 3
    objective: {measure: DME, index: w_v, representation: polytope}
    solver: {starts: 6}
figures:
  - {kind: indices, name: indices_mfe, measure: MFE}
  - {kind: indices, name: indices_dme, measure: DME}
  - {kind: split, name: optimal_split}
