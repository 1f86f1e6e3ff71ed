# Question: for the paper's arm, how should a fixed total actuator output of 2 be split between the shoulder, the
# elbow and a bi-articular actuator to maximise the DME (tip acceleration, dynamics), and does the answer depend
# on which index is asked for (volume w_v, worst direction w_m on average, or w_m at the worst posture)?
#
# Three problems on the same design space (limits free within [0, 2] on the budget 2, the paper's c_comp =
# sqrt(2)) over theta1 = 30 deg, theta2 from 5 to 175 deg. (The isotropy w_r of the DME is left out: its optimum
# is degenerate and IPOPT converges on it only sometimes.) The paper's conventional arm and its cases 1 and 2 are
# evaluated beside the optima. All angles are in degrees.
name: optimal_split_dme
title: "Optimal split of the total output for the DME"
seed: 0
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
designs:
  - {name: conventional, actuators: [shoulder, elbow], limits: {shoulder: 1, elbow: 1}, baseline: true}
  - {name: case1, limits: {shoulder: 2/3, elbow: 2/3, biarticular: 2/3}, c_comp: sqrt(2)}
  - {name: case2, limits: {shoulder: 1/2, elbow: 1/2, biarticular: 1}, c_comp: sqrt(2)}
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 5, stop: 175, num: 18}
evaluate:
  measures: [DME]
optimize:
  - {name: dme_w_v, start: case1, budget: 2, objective: {measure: DME, index: w_v, c_comp: sqrt(2)}, solver: {starts: 4}}
  - {name: dme_w_m, start: case1, budget: 2, objective: {measure: DME, index: w_m, c_comp: sqrt(2)}, solver: {starts: 4}}
  - {name: dme_w_m_worst, start: case1, budget: 2, objective: {measure: DME, index: w_m, aggregate: min, c_comp: sqrt(2)}, solver: {starts: 4}}
figures:
  - {kind: indices, name: indices_dme, measure: DME}
  - {kind: split, name: optimal_split}
