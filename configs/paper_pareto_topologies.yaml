# Question: for the paper's arm, what does one give up in worst-direction tip acceleration (DME w_m) to gain
# tip force (MFE w_v), as the total output 2 is re-split? And with the split optimised for each, is the
# bi-articular topology better than the conventional one for the worst-direction force (MFE w_m)?
#
# A Pareto front of the two objectives, and a topology comparison of the conventional arm and the arm with a
# bi-articular actuator, each with its own optimal split of the same total output. All angles are in degrees.
name: paper_pareto_topologies
title: "Tip force against worst-direction acceleration, and which topology"
seed: 0
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
designs:
  - {name: conventional, actuators: [shoulder, elbow], limits: {shoulder: 1, elbow: 1}, baseline: true}
  - {name: case1, c_comp: sqrt(2)}
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 10, stop: 170, num: 17}
evaluate:
  measures: [MFE, DME]
optimize:
  - name: force_vs_acceleration
    kind: pareto
    start: case1
    budget: 2
    objectives:
      - {measure: MFE, index: w_v, c_comp: sqrt(2)}
      - {measure: DME, index: w_m, c_comp: sqrt(2)}
    points: 7
    solver: {starts: 4}
  - name: topology
    kind: topologies
    budget: 2
    topologies: [conventional, case1]
    objective: {measure: MFE, index: w_m}
    solver: {starts: 4}
figures:
  - {kind: pareto, name: pareto_front, problem: force_vs_acceleration}
  - {kind: indices, name: indices_mfe, measure: MFE}
  - {kind: split, name: optimal_split}
