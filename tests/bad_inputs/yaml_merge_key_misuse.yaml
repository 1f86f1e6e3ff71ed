# A merge key (<<) of a scalar: refused naming the line of the mapping.
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: &half 0.5}
  - {name: elbow, joints: {joint2: 1}, limit: {<<: *half}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: 1}
postures: {type: list, angles: [[30, 60], [30, 90]]}
