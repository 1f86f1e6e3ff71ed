name: sizing_bad
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 1}
  - {name: elbow, joints: {joint2: 1}, limit: 1}
designs:
  - {name: conventional, actuators: [shoulder, elbow], baseline: true}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: size
    kind: sizing
    candidates: [conventional]

    requirements:
      trajectories:
        - {name: move, file: sizing_csv/nan.csv}
