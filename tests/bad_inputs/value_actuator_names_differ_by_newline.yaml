# Two actuator names that differ only by a trailing newline.
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 0.5}
  - {name: "shoulder\n", joints: {joint2: 1}, limit: 0.5}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE]}  # the mistake above is the only one of this file
