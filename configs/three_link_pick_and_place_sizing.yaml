# Question: a three-link planar arm in a vertical plane carries a 1 kg payload from a pick point to a place point
# and back on a minimum-jerk path. What are the cheapest actuators that follow it (peak force at every sample, a
# continuous RMS rating of half the peak, and the actuator speeds), with one motor per joint, with two
# bi-articular actuators added, and with a tri-articular one as well?
#
# Each candidate is sized by one convex program over the trajectory's samples (the actuator forces that realise
# the joint torques are chosen too, since the actuators outnumber the joints): cost = sum of the torque limits
# [N m] plus 0.1 per rad/s of speed limit. Torques come from the arm's inverse dynamics with the payload. The tip
# waypoints are in metres (reached by inverse kinematics), the postures of the evaluation in degrees.
name: three_link_pick_and_place_sizing
title: "Three-link arm under gravity sized for a pick-and-place trajectory"
seed: 0
arm:
  type: planar
  lengths: [0.5, 0.4, 0.3]
  masses: [2.0, 1.5, 0.8]
  gravity: 9.81
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 40}
  - {name: elbow, joints: {joint2: 1}, limit: 20}
  - {name: wrist, joints: {joint3: 1}, limit: 10}
  - {name: bi_shoulder_elbow, joints: {joint1: 1, joint2: 1}, limit: 10}
  - {name: bi_elbow_wrist, joints: {joint2: 1, joint3: 1}, limit: 10}
  - {name: tri, joints: {joint1: 1, joint2: 1, joint3: 1}, limit: 10}
designs:
  - name: conventional
    description: mono-articular, one motor per joint
    actuators: [shoulder, elbow, wrist]
    baseline: true
  - name: mono_bi
    description: monos and the two bi-articular actuators
    actuators: [shoulder, elbow, wrist, bi_shoulder_elbow, bi_elbow_wrist]
  - name: mono_bi_tri
    description: every actuator
postures:
  type: list
  angles: [[-30, 60, 30], [0, 90, 0], [30, 60, -30]]
evaluate:
  measures: [MFE]
  representations: [polytope]
optimize:
  - name: pick_and_place
    kind: sizing
    candidates: [conventional, mono_bi, mono_bi_tri]
    speed_cost: {shoulder: 0.1, elbow: 0.1, wrist: 0.1, bi_shoulder_elbow: 0.1, bi_elbow_wrist: 0.1, tri: 0.1}
    requirements:
      trajectories:
        - name: pick_and_place
          space: task
          waypoints: [[0.7, 0.2], [0.3, 0.6], [0.7, 0.2]]
          durations: [1.2, 1.2]
          samples: 40
          payload_mass: 1.0
          rms_ratio: 0.5
          speed: true
figures:
  - {kind: torques, name: required_torques}
  - {kind: torque_speed, name: torque_speed}
  - {kind: binding, name: binding_postures}
  - {kind: split, name: sized_limits}
