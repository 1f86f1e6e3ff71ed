# Question: what are the smallest actuators with which the paper's two-link arm can push any tip force of the box
# |Fx|, |Fy| <= 1 N over its sweep, and does a bi-articular actuator (the paper's case-1 topology) let it be built
# with less total actuator output than one motor per joint?
#
# Yoshida, Hata, Oh, Hori, "Evaluation of Robot Arm Equipped with Bi-articular Muscles by Extended Manipulability
# Measures": l1 = l2 = 1 m, m1 = 1 kg, m2 = 0.5 kg, thin rods in the horizontal plane (no gravity). Postures as the
# paper's Figs. 7-9: theta1 = 30 deg, theta2 from 20 to 160 deg. Each candidate is sized by a linear program: the
# exact force set (the MFE polytope) must contain the box at every posture, at the least total output (the sum of
# the limits, N m). The designs' own limits below are only their starting shapes (symmetric boxes): sizing replaces
# them. All angles are in degrees.
name: paper_sizing_force_box
title: "The paper's arm sized for a 1 N tip-force box: conventional against case 1"
seed: 0
arm:
  type: planar
  lengths: [1.0, 1.0]
  masses: [1.0, 0.5]
  gravity: 0.0
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 1}
  - {name: elbow, joints: {joint2: 1}, limit: 1}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: 1}
designs:
  - name: conventional
    description: one actuator per joint (shoulder, elbow)
    actuators: [shoulder, elbow]
    baseline: true
  - name: case1
    description: the paper's case-1 topology, shoulder, elbow and a bi-articular actuator
    c_comp: sqrt(2)
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 20, stop: 160, num: 141}
evaluate:
  measures: [MFE]
  representations: [polytope]
optimize:
  - name: force_box
    kind: sizing
    candidates: [conventional, case1]
    requirements:
      task_sets:
        - {name: tip_force_box, measure: MFE, box: [1, 1]}
figures:
  - {kind: binding, name: binding_postures}
  - {kind: split, name: sized_limits}
