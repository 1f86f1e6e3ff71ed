# Merge keys (<<) reuse a mapping; keys written beside them override the merged ones.
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: &lim {value: 0.5, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {<<: *lim, value: 0.7}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {<<: [*lim]}}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE]}
