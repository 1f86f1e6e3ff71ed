# Question: a Franka Panda (from example-robot-data) gets a tendon spanning its shoulder (joint 2) and elbow (joint 4),
# like a bi-articular muscle. With the stock arm's total joint torque (4 x 87 + 3 x 12 = 384 N m) split anew among the
# seven motors and the tendon, how much worst-direction tip force does the tendon buy over random postures, and how
# should the torque be split?
#
# Needs the robots extra: pip install ".[robots]" (example-robot-data, about 420 MB, loaded offline). The gripper's
# two prismatic fingers are locked half open and removed from the arm. Forces are in N at the TCP, under gravity.
# Angles in degrees.
name: panda_tendon
title: "Panda with a shoulder-elbow tendon"
seed: 1
arm:
  type: urdf
  robot: panda
  tip_frame: panda_hand_tcp
  task: position
  gravity: [0, 0, -9.81]
  locked_joints: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
actuators:
  - {name: m1, joints: {panda_joint1: 1}, limit: {value: 87, bounds: [40, 120]}}
  - {name: m2, joints: {panda_joint2: 1}, limit: {value: 87, bounds: [40, 120]}}
  - {name: m3, joints: {panda_joint3: 1}, limit: {value: 87, bounds: [40, 120]}}
  - {name: m4, joints: {panda_joint4: 1}, limit: {value: 87, bounds: [40, 120]}}
  - {name: m5, joints: {panda_joint5: 1}, limit: {value: 12, bounds: [6, 40]}}
  - {name: m6, joints: {panda_joint6: 1}, limit: {value: 12, bounds: [6, 40]}}
  - {name: m7, joints: {panda_joint7: 1}, limit: {value: 12, bounds: [6, 40]}}
  - {name: tendon, joints: {panda_joint2: 0.7, panda_joint4: 0.7}, limit: {value: 20, bounds: [0, 100]}}
designs:
  - name: stock
    description: the Panda's seven joint motors (87 and 12 N m)
    actuators: [m1, m2, m3, m4, m5, m6, m7]
    baseline: true
  - name: with_tendon
    description: the stock motors plus a 20 N m tendon (404 N m in all)
postures:
  - type: random
    count: 40
evaluate:
  measures: [MFE]
  representations: [ellipsoid, polytope]
optimize:
  - name: split_stock
    start: stock
    budget: 384
    objective: {measure: MFE, index: w_m, representation: polytope}
  - name: split_with_tendon
    start: with_tendon
    budget: 384
    objective: {measure: MFE, index: w_m, representation: polytope}
figures:
  - {kind: split, name: optimal_split}
