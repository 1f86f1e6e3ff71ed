# Question: a bi-articular muscle has a moment arm at the shoulder and one at the elbow. At a fixed strength (the
# coefficient vector keeps its length sqrt(2), as the paper's [1, 1] column), which ratio elbow / shoulder moment
# arm gives the paper's arm the largest force capability (MFE w_v) over the elbow sweep, and does that change when
# the limits may be re-split at the same time?
#
# Reference designs: the paper's case 1 (ratio 1) and ratios 1/2 and 2 at the same column length; then two
# problems: the ratio alone (limits held at case 1), and the ratio together with the split of the total output 2.
# All angles are in degrees; coefficients are moment arms relative to the paper's unit column.
name: biarticular_moment_arm_ratio
title: "Bi-articular moment-arm ratio"
seed: 0
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
designs:
  - {name: conventional, actuators: [shoulder, elbow], limits: {shoulder: 1, elbow: 1}, baseline: true}
  - name: ratio_0.5
    description: elbow moment arm half the shoulder's
    alignment: {biarticular: {joint1: sqrt(1.6), joint2: sqrt(0.4)}}
    c_comp: sqrt(2)
  - {name: ratio_1, description: the paper's case 1, c_comp: sqrt(2)}
  - name: ratio_2
    description: elbow moment arm twice the shoulder's
    alignment: {biarticular: {joint1: sqrt(0.4), joint2: sqrt(1.6)}}
    c_comp: sqrt(2)
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 5, stop: 175, num: 35}
evaluate:
  measures: [MFE, DME]
optimize:
  - name: ratio_only
    start: ratio_1
    free_alignment: {biarticular: {joint1: [0.2, 1.4], joint2: [0.2, 1.4]}}
    fixed_column_norms: [biarticular]
    limit_bounds: {shoulder: [2/3, 2/3], elbow: [2/3, 2/3], biarticular: [2/3, 2/3]}
    objective: {measure: MFE, index: w_v, c_comp: sqrt(2)}
    solver: {starts: 6}
  - name: ratio_and_split
    start: ratio_1
    budget: 2
    free_alignment: {biarticular: {joint1: [0.2, 1.4], joint2: [0.2, 1.4]}}
    fixed_column_norms: [biarticular]
    objective: {measure: MFE, index: w_v, c_comp: sqrt(2)}
    solver: {starts: 6}
figures:
  - {kind: indices, name: indices_mfe, measure: MFE}
  - {kind: indices, name: indices_dme, measure: DME}
  - {kind: capability, name: force_regions, measure: MFE, posture: [30, 90], designs: [ratio_0.5, ratio_1, ratio_2]}
  - {kind: split, name: optimal_split}
