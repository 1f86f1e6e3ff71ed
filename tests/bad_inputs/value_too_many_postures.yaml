arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 0.5}
  - {name: elbow, joints: {joint2: 1}, limit: 0.5}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: 1}
postures: {type: grid, axes: {joint1: {start: 0, stop: 90, num: 1000}, joint2: {start: 1, stop: 179, num: 1000}}}
evaluate: {measures: [MFE, DME]}
