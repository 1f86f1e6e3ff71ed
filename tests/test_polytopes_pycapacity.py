"""Our polytopes against pycapacity on the same inputs (random arms, alignments and limits).

pycapacity: ``human.force_polytope(J, N, F_min, F_max, tol, torque_bias)`` documents the set
``{f : J^T f = N F + torque_bias, F_min <= F <= F_max}`` (iterative convex hull method, GLPK LPs) but its code
subtracts the bias (``x_bias = -pinv(J^T) bias``; checked with J = N = I: a bias of +0.5 gives f in [-1.5, 0.5]),
so the same inputs are ``N = A`` and ``torque_bias = +G(q)`` for our :math:`J^T F = A u - G(q)`;
``human.acceleration_polytope(J, N, M, F_min, F_max)`` is ``{J M^-1 N F}`` (hyperplane shifting). Compared: volume
(rtol 1e-9) and the Hausdorff distance between the vertex sets (1e-9 of the set's size). pycapacity returns every
point it evaluated, so its vertex set is taken from the convex hull of those points.
"""

from __future__ import annotations

import numpy as np
import pycapacity.human as ph
import pytest
from scipy.spatial import ConvexHull

from manipulability import Actuation, PlanarArm
from manipulability.polytopes import capability_polytope
from references import THREE_LINK_ALIGNMENT, hausdorff, nine_actuators, sample_6dof, three_link

TOL = 1e-9


def _their_vertices(poly) -> tuple[np.ndarray, float]:
    V = np.asarray(poly.vertices, dtype=float).T
    h = ConvexHull(V)
    return V[h.vertices], h.volume


def _compare(ours, theirs):
    V, vol = _their_vertices(theirs)
    scale = float(np.max(np.linalg.norm(ours.vertices, axis=1)))
    np.testing.assert_allclose(ours.volume, vol, rtol=TOL)
    assert len(ours.vertices) == len(V)
    assert hausdorff(ours.vertices, V) <= TOL * scale


def _random_planar_case(rng):
    arm = PlanarArm(rng.uniform(0.5, 1.5, 2), rng.uniform(0.3, 1.5, 2), gravity=float(rng.choice([0.0, 9.81])))
    m = int(rng.integers(3, 5))
    A = np.hstack([np.eye(2), rng.uniform(0.2, 1.5, (2, m - 2)) * rng.choice([-1.0, 1.0], (2, m - 2))])
    hi = rng.uniform(2.0, 30.0, m)
    lo = -hi if rng.random() < 0.5 else -rng.uniform(0.0, 1.0, m) * hi  # symmetric or asymmetric
    q = np.array([rng.uniform(-1.0, 1.0), rng.uniform(0.3, 2.8)])
    return arm, Actuation(A, (lo, hi)), q


@pytest.mark.parametrize("seed", range(6))
def test_force_polytope_equals_pycapacity_on_random_planar_arms(seed):
    rng = np.random.default_rng(100 + seed)
    for _ in range(20):  # redraw limits too weak to hold the arm (the library refuses those: tested elsewhere)
        arm, act, q = _random_planar_case(rng)
        try:
            ours = capability_polytope(arm, act, q, measure="MFE")
            break
        except ValueError:
            continue
    else:
        raise AssertionError("20 random draws could not hold the arm")
    data = arm.posture_data(q[None])
    theirs = ph.force_polytope(data.J[0], act.alignment, act.lower, act.upper, 1e-10, torque_bias=data.gravity[0])
    _compare(ours, theirs)


@pytest.mark.parametrize("seed", range(3))
def test_force_polytope_equals_pycapacity_on_a_redundant_planar_arm(seed):
    rng = np.random.default_rng(200 + seed)
    arm = three_link()
    act = Actuation(THREE_LINK_ALIGNMENT, rng.uniform(0.5, 2.0, 6))
    q = rng.uniform(0.2, 1.5, 3)
    ours = capability_polytope(arm, act, q, measure="MFE")
    theirs = ph.force_polytope(arm.jacobian(q), act.alignment, act.lower, act.upper, 1e-10)
    _compare(ours, theirs)


@pytest.mark.parametrize("seed", range(4))
def test_force_polytope_equals_pycapacity_on_the_6dof_arm_with_9_actuators(seed):
    """pinocchio.buildSampleModelManipulator(), 3-D tip force, 6 mono- and 3 bi-articular actuators; the last two
    seeds with gravity (torque_bias = G(q), see the module docstring) and asymmetric limits."""
    rng = np.random.default_rng(300 + seed)
    gravity = (0.0, 0.0, -9.81) if seed >= 2 else (0.0, 0.0, 0.0)
    arm = sample_6dof(gravity)
    hi = rng.uniform(20.0, 40.0, 9)
    lo = -hi if seed % 2 == 0 else -rng.uniform(0.5, 1.0, 9) * hi
    act = Actuation(nine_actuators(), (lo, hi))
    q = rng.uniform(-1.0, 1.0, 6)
    data = arm.posture_data(q[None])
    ours = capability_polytope(arm, act, q, measure="MFE")
    theirs = ph.force_polytope(data.J[0], act.alignment, act.lower, act.upper, 1e-10, torque_bias=data.gravity[0])
    _compare(ours, theirs)


@pytest.mark.parametrize("seed", range(3))
def test_acceleration_polytope_equals_pycapacity(seed):
    rng = np.random.default_rng(400 + seed)
    arm = sample_6dof()
    act = Actuation(nine_actuators(), rng.uniform(0.5, 2.0, 9))
    q = rng.uniform(-1.0, 1.0, 6)
    ours = capability_polytope(arm, act, q, measure="DME")
    theirs = ph.acceleration_polytope(arm.jacobian(q), act.alignment, arm.mass_matrix(q), act.lower, act.upper)
    _compare(ours, theirs)
