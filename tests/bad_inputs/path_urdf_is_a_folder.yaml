arm: {type: urdf, path: urdf/a_folder.urdf, tip_frame: tip, task: planar, gravity: [0, 0, 0]}
actuators:
  - {name: m1, joints: {joint1: 1}, limit: 1}
  - {name: m2, joints: {joint2: 1}, limit: 1}
postures: {type: list, angles: [[30, 60]]}
evaluate: {measures: [MFE]}
