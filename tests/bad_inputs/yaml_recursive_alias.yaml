arm: &a {type: planar, lengths: [1, 1], masses: [1, 1], self: *a}
