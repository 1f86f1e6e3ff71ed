# 16 axes of 16 points: 16^16 = 2^64 postures, which wraps to 0 in a 64-bit integer.
arm: {type: planar, lengths: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1], masses: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]}
actuators:
  - {name: m1, joints: {joint1: 1}, limit: 1}
  - {name: m2, joints: {joint2: 1}, limit: 1}
  - {name: m3, joints: {joint3: 1}, limit: 1}
  - {name: m4, joints: {joint4: 1}, limit: 1}
  - {name: m5, joints: {joint5: 1}, limit: 1}
  - {name: m6, joints: {joint6: 1}, limit: 1}
  - {name: m7, joints: {joint7: 1}, limit: 1}
  - {name: m8, joints: {joint8: 1}, limit: 1}
  - {name: m9, joints: {joint9: 1}, limit: 1}
  - {name: m10, joints: {joint10: 1}, limit: 1}
  - {name: m11, joints: {joint11: 1}, limit: 1}
  - {name: m12, joints: {joint12: 1}, limit: 1}
  - {name: m13, joints: {joint13: 1}, limit: 1}
  - {name: m14, joints: {joint14: 1}, limit: 1}
  - {name: m15, joints: {joint15: 1}, limit: 1}
  - {name: m16, joints: {joint16: 1}, limit: 1}
postures:
  type: grid
  axes:
    joint1: {start: 0, stop: 90, num: 16}
    joint2: {start: 0, stop: 90, num: 16}
    joint3: {start: 0, stop: 90, num: 16}
    joint4: {start: 0, stop: 90, num: 16}
    joint5: {start: 0, stop: 90, num: 16}
    joint6: {start: 0, stop: 90, num: 16}
    joint7: {start: 0, stop: 90, num: 16}
    joint8: {start: 0, stop: 90, num: 16}
    joint9: {start: 0, stop: 90, num: 16}
    joint10: {start: 0, stop: 90, num: 16}
    joint11: {start: 0, stop: 90, num: 16}
    joint12: {start: 0, stop: 90, num: 16}
    joint13: {start: 0, stop: 90, num: 16}
    joint14: {start: 0, stop: 90, num: 16}
    joint15: {start: 0, stop: 90, num: 16}
    joint16: {start: 0, stop: 90, num: 16}
evaluate: {measures: [MFE]}
