# Question: the OpenSim model configs/models/planar_arm_6_muscles.osim is a two-joint arm (shoulder, elbow) in a
# vertical plane with six Thelen muscles: a shoulder flexor and extensor, a brachialis and a lateral triceps at the
# elbow, and the bi-articular biceps and long triceps. Its moment arms A(q) come from OpenSim's computeMomentArm at
# each posture and its strengths from the model's maximum isometric forces. How hard can the hand push in its
# weakest direction over the reach, while holding the arm up, and how should the same total strength be split
# between the six muscles to make the worst posture as strong as possible?
#
# The arm is the model's equivalent URDF (configs/models/planar_arm.urdf: the same bodies, joints and inertias;
# its Jacobian and mass matrix equal OpenSim's). Needs the osim extra: pip install 'actdesign[osim]'.
# Forces in N, lengths in m, angles in degrees.
name: osim_planar_arm
title: "Six OpenSim muscles of a two-joint arm: worst-posture strength split"
seed: 0

arm:
  type: urdf
  path: models/planar_arm.urdf
  tip_frame: hand
  task: planar
  gravity: [0, -9.81, 0]

# Each actuator is a muscle of the model (osim.muscle defaults to the actuator's name); without a limit it is the
# muscle's pull-only box [0, max isometric force]. bounds: the range of the half-range F_max / 2 the optimiser may
# choose.
actuators:
  - {name: shoulder_flexor, osim: {file: models/planar_arm_6_muscles.osim}, limit: {lower: 0, upper: 800, bounds: [25, 1000]}}
  - {name: shoulder_extensor, osim: {file: models/planar_arm_6_muscles.osim}, limit: {lower: 0, upper: 800, bounds: [25, 1000]}}
  - {name: brachialis, osim: {file: models/planar_arm_6_muscles.osim}}
  - {name: triceps_lateral, osim: {file: models/planar_arm_6_muscles.osim}}
  - {name: biceps, osim: {file: models/planar_arm_6_muscles.osim}}
  - {name: triceps_long, osim: {file: models/planar_arm_6_muscles.osim}}

designs:
  - name: model_strengths
    description: the model's maximum isometric forces
    baseline: true
  - name: mono_only
    description: the four mono-articular muscles, with the model's strengths
    actuators: [shoulder_flexor, shoulder_extensor, brachialis, triceps_lateral]

postures:
  type: grid
  axes:
    shoulder: {start: -20, stop: 100, num: 7}
    elbow: {start: 15, stop: 125, num: 6}

evaluate:
  measures: [MFE]
  representations: [ellipsoid, polytope]

optimize:
  - name: best_split
    start: model_strengths
    limit_bounds: {brachialis: [25, 1000], triceps_lateral: [25, 1000], biceps: [25, 1000], triceps_long: [25, 1000]}
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: min}

figures:
  - {kind: capability, name: force_region, measure: MFE, posture: [30, 60], designs: [model_strengths, mono_only, optimum_best_split]}
  - {kind: indices, name: force_indices, measure: MFE}
  - {kind: split, name: optimal_split}
