"""Checks of the independent references in tests/references.py against each other."""

from __future__ import annotations

import numpy as np

from manipulability import Actuation, PlanarArm
from references import HullRef, box_corners, hausdorff, lp_support, nine_actuators, preimage_basic_points, sample_6dof


def test_basic_solutions_match_lp_support_on_the_6dof_arm():
    arm = sample_6dof()
    A = nine_actuators()
    rng = np.random.default_rng(3)
    act = Actuation(A, rng.uniform(0.5, 2.0, 9))
    q = rng.uniform(-1.0, 1.0, 6)
    JT = arm.jacobian(q).T
    pts = preimage_basic_points(JT, A, act.lower, act.upper, np.zeros(6))
    for d in rng.normal(size=(5, 3)):
        np.testing.assert_allclose(np.max(pts @ d), lp_support(JT, A, act.lower, act.upper, np.zeros(6), d),
                                   rtol=1e-9, atol=1e-9)


def test_corner_images_equal_basic_solutions_for_a_square_arm():
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    act = Actuation([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]], [0.5, 0.5, 1.0])
    q = np.array([0.3, 1.1])
    JT = arm.jacobian(q).T
    a = HullRef(preimage_basic_points(JT, act.alignment, act.lower, act.upper, np.zeros(2)))
    b = HullRef(np.linalg.solve(JT, (box_corners(act) @ act.alignment.T).T).T)
    assert hausdorff(a.vertices, b.vertices) < 1e-12
