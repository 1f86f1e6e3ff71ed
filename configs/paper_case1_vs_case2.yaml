# Question: does a bi-articular actuator make the paper's two-link arm stronger, faster and better balanced at
# equal total actuator output, and how should that total be split between the three actuators?
#
# Yoshida, Hata, Oh, Hori, "Evaluation of Robot Arm Equipped with Bi-articular Muscles by Extended Manipulability
# Measures". Table 1: l1 = l2 = 1 m, m1 = 1 kg, m2 = 0.5 kg, thin rods in the horizontal plane. The conventional
# arm has L = diag(1, 1); case 1 (eq. 23) shares the same total output 2 equally among shoulder, elbow and a
# bi-articular actuator, case 2 (eq. 24) gives the bi-articular actuator half of it. Figures 3-5 compare the
# extended ellipsoids with the exact output regions at theta = (30, 60) deg, Fig. 6 the shapes over the elbow
# angle, Figs. 7-9 the indices w_v, w_m, w_r over theta2 with theta1 = 30 deg. The design problems then ask for
# the split of the total output 2 that maximises, over the same sweep, the mean force-ellipse area (MFE w_v) and
# the mean worst-direction output of each measure (w_m of the MFE, DME and IME).
# All angles are in degrees.
name: paper_case1_vs_case2
title: "The paper's arm: conventional, case 1 and case 2, and the optimal split"
seed: 0
arm:
  type: planar
  lengths: [1.0, 1.0]
  masses: [1.0, 0.5]
  gravity: 0.0
actuators:
  - name: shoulder
    joints: {joint1: 1}
    limit: {value: 2/3, bounds: [0, 2]}
  - name: elbow
    joints: {joint2: 1}
    limit: {value: 2/3, bounds: [0, 2]}
  - name: biarticular
    joints: {joint1: 1, joint2: 1}
    limit: {value: 2/3, bounds: [0, 2]}
designs:
  - name: conventional
    description: one actuator per joint, L = diag(1, 1)
    actuators: [shoulder, elbow]
    limits: {shoulder: 1, elbow: 1}
    c_comp: 1
    baseline: true
  - name: case1
    description: eq. (23), L_act = diag(2/3, 2/3, 2/3)
    limits: {shoulder: 2/3, elbow: 2/3, biarticular: 2/3}
    c_comp: sqrt(2)
  - name: case2
    description: eq. (24), L_act = diag(1/2, 1/2, 1)
    limits: {shoulder: 1/2, elbow: 1/2, biarticular: 1}
    c_comp: sqrt(2)
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 1, stop: 179, num: 179}
evaluate:
  measures: [MFE, DME, IME]
  payload_mass: 0.5
optimize:
  - name: split_mfe_wv
    start: case1
    budget: 2
    objective: {measure: MFE, index: w_v, aggregate: mean, c_comp: sqrt(2)}
  - name: split_mfe_wm
    start: case1
    budget: 2
    objective: {measure: MFE, index: w_m, aggregate: mean, c_comp: sqrt(2)}
  - name: split_dme_wm
    start: case1
    budget: 2
    objective: {measure: DME, index: w_m, aggregate: mean, c_comp: sqrt(2)}
  - name: split_ime_wm
    start: case1
    budget: 2
    objective: {measure: IME, index: w_m, aggregate: mean, c_comp: sqrt(2)}
figures:
  - {kind: capability, name: fig3_mfe_force_region, measure: MFE, posture: [30, 60], designs: [conventional, case2], unextended: true}
  - {kind: capability, name: fig4_dme_acceleration_region, measure: DME, posture: [30, 60], designs: [conventional, case2]}
  - {kind: capability, name: fig5_ime_payload_force_region, measure: IME, posture: [30, 60], designs: [conventional, case2]}
  - {kind: postures, name: fig6_shapes_along_arm, measure: MFE, postures: [[30, 120], [30, 90], [30, 60], [30, 30]], designs: [conventional, case1, case2]}
  - {kind: indices, name: fig7_mfe_indices, measure: MFE, designs: [conventional, case1, case2]}
  - {kind: indices, name: fig8_dme_indices, measure: DME, designs: [conventional, case1, case2]}
  - {kind: indices, name: fig9_ime_indices, measure: IME, designs: [conventional, case1, case2]}
  - {kind: split, name: optimal_split}
