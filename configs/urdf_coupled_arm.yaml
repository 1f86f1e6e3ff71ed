# Question: a spatial three-joint arm read from a URDF (base yaw, shoulder and elbow pitch, under gravity) gets two
# extra coupled actuators: a tendon spanning shoulder and elbow (like a bi-articular muscle) and a differential
# coupling of yaw and shoulder. With the same total output as three joint motors, how much worst-direction tip force
# and acceleration does the coupling buy at task points in front of the robot, and how should the output be split?
# (Judged on the exact capability sets: with five actuators on three joints the ellipsoid of eq. (18) at c_comp = 1
# understates the coupled arm, which the report shows side by side.)
#
# Postures: tip points on a line reached by damped least-squares inverse kinematics on pinocchio's frame Jacobian,
# and seeded random postures within the URDF's joint limits. Torques in N m; coefficients are moment arms relative
# to a joint motor. The URDF needs no meshes. All angles are in degrees.
name: urdf_coupled_arm
title: "URDF arm with coupled actuators"
seed: 3
arm:
  type: urdf
  path: urdf/arm3.urdf
  tip_frame: tool
  task: position
  gravity: [0, 0, -9.81]
actuators:
  - {name: yaw_motor, joints: {base_yaw: 1}, limit: {value: 6, bounds: [1, 20]}}
  - {name: shoulder_motor, joints: {shoulder: 1}, limit: {value: 10, bounds: [6, 20]}}
  - {name: elbow_motor, joints: {elbow: 1}, limit: {value: 6, bounds: [2, 20]}}
  - {name: shoulder_elbow_tendon, joints: {shoulder: 0.8, elbow: 0.6}, limit: {value: 4, bounds: [0, 12]}}
  - {name: yaw_shoulder_differential, joints: {base_yaw: 0.5, shoulder: 0.5}, limit: {value: 4, bounds: [0, 12]}}
designs:
  - name: conventional
    description: three joint motors, 10 N m each
    actuators: [yaw_motor, shoulder_motor, elbow_motor]
    limits: {yaw_motor: 10, shoulder_motor: 10, elbow_motor: 10}
    baseline: true
  - name: coupled
    description: motors plus tendon and differential, total 30 N m
postures:
  - type: task_points
    points: [[0.35, 0.1, 0.45], [0.4, 0.1, 0.4], [0.45, 0.1, 0.35], [0.5, 0.1, 0.3], [0.55, 0.1, 0.25]]
    initial: [10, 30, 60]
  - type: random
    count: 12
    ranges: {elbow: [20, 140], shoulder: [-30, 90]}
evaluate:
  measures: [MFE, DME]
  representations: [ellipsoid, polytope]
optimize:
  - name: split_mfe_w_m_exact
    start: coupled
    budget: 30
    objective: {measure: MFE, index: w_m, representation: polytope}
  - name: split_dme_w_m_exact
    start: coupled
    budget: 30
    objective: {measure: DME, index: w_m, representation: polytope}
figures:
  - {kind: indices, name: indices_mfe, measure: MFE}
  - {kind: split, name: optimal_split}
