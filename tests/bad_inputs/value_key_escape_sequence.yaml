# An unknown key holding a terminal escape sequence (ESC [ 2 J clears the screen): echoed escaped.
"\e[2J\e[31mred": 1
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 0.5}
  - {name: elbow, joints: {joint2: 1}, limit: 0.5}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: 1}
postures: {type: list, angles: [[30, 60], [30, 90]]}
