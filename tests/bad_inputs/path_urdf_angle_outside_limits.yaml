arm: {type: urdf, path: urdf/planar2.urdf, tip_frame: tip, task: planar, gravity: [0, 0, 0]}
actuators:
  - {name: m1, joints: {joint1: 1}, limit: 1}
  - {name: m2, joints: {joint2: 1}, limit: 1}
postures: {type: list, angles: [[30, 200]]}
evaluate: {measures: [MFE]}
