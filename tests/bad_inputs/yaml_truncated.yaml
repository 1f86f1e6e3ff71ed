arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit