# Question: a 7-joint human-like arm (spherical shoulder, elbow, 3-joint wrist; configs/urdf/arm7.urdf) is driven by
# 27 pull-only muscles, each a straight line or a path through via points between points fixed on the torso, upper
# arm, forearm and hand. With the same total strength as the literature-like strengths below (the sum of the
# muscles' half-ranges, 5600 N: each muscle pulls with 0 <= u <= F_max, so it counts F_max / 2), how should the
# strength be split between the muscles so that the hand can push as hard as possible in its weakest direction,
# at the worst posture of a reaching set, while the arm holds its own weight?
#
# The moment arms change with posture: A(q) = -dl/dq^T from each muscle's path length l(q), evaluated at every
# posture. Forces in N (a muscle's limit is a tension), lengths in m, angles in degrees. The objective is the exact
# force polytope's inradius about the gravity-loaded origin (w_m, N), worst posture (aggregate min).
# Run with `actdesign run configs/arm7_muscles.yaml --out results/arm7_muscles`.
name: arm7_muscles
title: "Splitting the strength of 27 muscles of a 7-joint arm"
seed: 7

arm:
  type: urdf
  path: urdf/arm7.urdf
  tip_frame: palm
  task: position
  gravity: [0, 0, -9.81]

# Each muscle: a line {origin, insertion} or via_points [origin, ..., insertion], each point {body: a frame of the
# URDF, point: [x, y, z] m in that frame}, and its pull-only limit {lower: 0, upper: F_max [N]}. bounds: the range
# [min, max] of the half-range F_max / 2 the optimiser may choose (here 0.1 to 1.5 times the literature-like F_max).
actuators:
  - name: anterior_deltoid
    line: {origin: {body: torso, point: [0.03, -0.02, 0.04]}, insertion: {body: upper_arm, point: [0.12, 0, 0.015]}}
    limit: {lower: 0, upper: 800, bounds: [40, 600]}
  - name: middle_deltoid
    line: {origin: {body: torso, point: [0, -0.045, 0.04]}, insertion: {body: upper_arm, point: [0.12, -0.015, 0.01]}}
    limit: {lower: 0, upper: 900, bounds: [45, 675]}
  - name: posterior_deltoid
    line: {origin: {body: torso, point: [-0.045, -0.03, 0.03]}, insertion: {body: upper_arm, point: [0.12, -0.012, 0]}}
    limit: {lower: 0, upper: 600, bounds: [30, 450]}
  - name: pectoralis_major
    line: {origin: {body: torso, point: [0.05, 0.13, -0.03]}, insertion: {body: upper_arm, point: [0.08, 0.012, 0]}}
    limit: {lower: 0, upper: 700, bounds: [35, 525]}
  - name: latissimus_dorsi
    line: {origin: {body: torso, point: [-0.08, 0.08, -0.18]}, insertion: {body: upper_arm, point: [0.05, 0.012, -0.01]}}
    limit: {lower: 0, upper: 700, bounds: [35, 525]}
  - name: supraspinatus
    line: {origin: {body: torso, point: [-0.04, 0, 0.05]}, insertion: {body: upper_arm, point: [0.02, 0, 0.022]}}
    limit: {lower: 0, upper: 300, bounds: [15, 225]}
  - name: infraspinatus
    line: {origin: {body: torso, point: [-0.06, -0.05, -0.03]}, insertion: {body: upper_arm, point: [0.02, -0.01, 0.022]}}
    limit: {lower: 0, upper: 450, bounds: [22.5, 337.5]}
  - name: teres_minor
    line: {origin: {body: torso, point: [-0.07, -0.03, -0.06]}, insertion: {body: upper_arm, point: [0.03, -0.015, 0.018]}}
    limit: {lower: 0, upper: 250, bounds: [12.5, 187.5]}
  - name: subscapularis
    line: {origin: {body: torso, point: [-0.03, 0.07, -0.02]}, insertion: {body: upper_arm, point: [0.02, 0.01, 0.022]}}
    limit: {lower: 0, upper: 550, bounds: [27.5, 412.5]}
  - name: teres_major
    line: {origin: {body: torso, point: [-0.07, 0.06, -0.09]}, insertion: {body: upper_arm, point: [0.06, 0.015, -0.005]}}
    limit: {lower: 0, upper: 350, bounds: [17.5, 262.5]}
  - name: coracobrachialis
    line: {origin: {body: torso, point: [0.035, 0.02, 0]}, insertion: {body: upper_arm, point: [0.15, 0.01, 0.005]}}
    limit: {lower: 0, upper: 200, bounds: [10, 150]}
  - name: biceps
    via_points: [{body: torso, point: [0.02, 0, 0.03]}, {body: upper_arm, point: [0.26, 0, 0.025]}, {body: forearm, point: [0.045, 0, 0.01]}]
    limit: {lower: 0, upper: 600, bounds: [30, 450]}
  - name: triceps_long
    via_points: [{body: torso, point: [-0.02, 0, -0.03]}, {body: upper_arm, point: [0.15, 0, -0.022]}, {body: forearm, point: [-0.02, 0, -0.015]}]
    limit: {lower: 0, upper: 650, bounds: [32.5, 487.5]}
  - name: triceps_lateral
    line: {origin: {body: upper_arm, point: [0.1, -0.01, -0.02]}, insertion: {body: forearm, point: [-0.02, 0, -0.015]}}
    limit: {lower: 0, upper: 650, bounds: [32.5, 487.5]}
  - name: brachialis
    line: {origin: {body: upper_arm, point: [0.18, 0, 0.015]}, insertion: {body: forearm, point: [0.03, 0, 0.008]}}
    limit: {lower: 0, upper: 800, bounds: [40, 600]}
  - name: brachioradialis
    line: {origin: {body: upper_arm, point: [0.24, -0.012, 0.01]}, insertion: {body: forearm, point: [0.24, 0, 0.01]}}
    limit: {lower: 0, upper: 250, bounds: [12.5, 187.5]}
  - name: anconeus
    line: {origin: {body: upper_arm, point: [0.29, -0.015, -0.01]}, insertion: {body: forearm, point: [0.03, -0.01, -0.01]}}
    limit: {lower: 0, upper: 150, bounds: [7.5, 112.5]}
  - name: pronator_teres
    via_points: [{body: upper_arm, point: [0.29, 0.02, 0.01]}, {body: forearm, point: [0.15, 0.03, 0]}, {body: wrist_link1, point: [0, 0, 0.02]}]
    limit: {lower: 0, upper: 350, bounds: [17.5, 262.5]}
  - name: supinator
    line: {origin: {body: forearm, point: [0.2, -0.03, 0]}, insertion: {body: wrist_link1, point: [0, 0, 0.02]}}
    limit: {lower: 0, upper: 300, bounds: [15, 225]}
  - name: abductor_pollicis
    line: {origin: {body: forearm, point: [0.15, -0.03, -0.005]}, insertion: {body: wrist_link1, point: [0, 0, 0.02]}}
    limit: {lower: 0, upper: 150, bounds: [7.5, 112.5]}
  - name: pronator_quadratus
    line: {origin: {body: forearm, point: [0.22, 0.03, 0]}, insertion: {body: wrist_link1, point: [0, 0, 0.02]}}
    limit: {lower: 0, upper: 150, bounds: [7.5, 112.5]}
  - name: flexor_carpi_radialis
    via_points: [{body: forearm, point: [0.05, 0.012, 0.012]}, {body: hand, point: [0, 0.014, 0.015]}, {body: hand, point: [0.04, 0.014, 0.008]}]
    limit: {lower: 0, upper: 200, bounds: [10, 150]}
  - name: flexor_carpi_ulnaris
    via_points: [{body: forearm, point: [0.05, -0.012, 0.012]}, {body: hand, point: [0, -0.014, 0.015]}, {body: hand, point: [0.04, -0.014, 0.008]}]
    limit: {lower: 0, upper: 250, bounds: [12.5, 187.5]}
  - name: extensor_carpi_radialis
    via_points: [{body: forearm, point: [0.06, 0.012, -0.012]}, {body: hand, point: [0, 0.014, -0.015]}, {body: hand, point: [0.04, 0.014, -0.008]}]
    limit: {lower: 0, upper: 250, bounds: [12.5, 187.5]}
  - name: extensor_carpi_ulnaris
    via_points: [{body: forearm, point: [0.06, -0.012, -0.012]}, {body: hand, point: [0, -0.014, -0.015]}, {body: hand, point: [0.04, -0.014, -0.008]}]
    limit: {lower: 0, upper: 150, bounds: [7.5, 112.5]}
  - name: flexor_digitorum
    via_points: [{body: upper_arm, point: [0.29, 0.01, 0.01]}, {body: forearm, point: [0.25, 0, 0.012]}, {body: hand, point: [0, 0, 0.015]}, {body: hand, point: [0.07, 0, 0.006]}]
    limit: {lower: 0, upper: 300, bounds: [15, 225]}
  - name: extensor_digitorum
    via_points: [{body: upper_arm, point: [0.29, -0.01, -0.01]}, {body: forearm, point: [0.25, 0, -0.012]}, {body: hand, point: [0, 0, -0.015]}, {body: hand, point: [0.07, 0, -0.006]}]
    limit: {lower: 0, upper: 200, bounds: [10, 150]}

designs:
  - name: literature
    description: literature-like maximum isometric forces (a deltoid 600-900 N, a wrist muscle 150-250 N)
    baseline: true

# Reaching postures: random, shoulder and elbow in a working range, the wrist within 30 deg of neutral.
postures:
  type: random
  count: 50
  ranges: {shoulder_yaw: [-45, 45], shoulder_pitch: [-20, 90], shoulder_roll: [-45, 45], elbow: [20, 120],
           wrist_roll: [-30, 30], wrist_pitch: [-30, 30], wrist_yaw: [-20, 20]}

evaluate:
  measures: [MFE]
  representations: [polytope]

optimize:
  - name: best_split
    start: literature
    budget: 5600
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: min}

# force_polytope_worst: the weakest posture of the set for the literature strengths (posture 7, 1 decimal), where
# the optimum's worst case binds as well; force_polytope: a reference posture (upper arm raised 30 deg, elbow 60 deg).
figures:
  - {kind: polytope3d, name: force_polytope_worst, measure: MFE, posture: [28.9, 21.7, 16.5, 59.8, 27.6, 15.2, -3.2],
     designs: [literature, optimum_best_split]}
  - {kind: polytope3d, name: force_polytope, measure: MFE, posture: [0, 30, 0, 60, 0, 0, 0],
     designs: [literature, optimum_best_split]}
  - {kind: split, name: optimal_split}
  - {kind: indices, name: force_indices, measure: MFE}
