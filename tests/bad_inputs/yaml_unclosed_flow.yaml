arm: {type: planar, lengths: [1.0, 1.0
actuators: []
