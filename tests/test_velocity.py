r"""Velocity capability: actuator speeds are :math:`A^T\dot q` (power conservation), speed limits bound them.

References: brute-force vertex enumeration of :math:`\{\dot q : |A^T\dot q| \le v\}` (every n-subset of the 2m slab
planes, kept when feasible) mapped by J and hulled; pycapacity's ``human.velocity_polytope(J, N, dl_min, dl_max)``
for :math:`\{J\dot q : -N^T\dot q = \dot l\}`, i.e. ``N = -A``; the classical velocity ellipsoid for ``A = I``.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pycapacity.human as ph
import pytest
from scipy.spatial import ConvexHull

from manipulability import Actuation, ellipsoid_indices
from manipulability.errors import ProtrusionWarning, ValueDomainError
from manipulability.fidelity import fidelity
from manipulability.paper import BIARTICULAR_ALIGNMENT, PAPER_POSTURE, paper_arm
from manipulability.polytopes import capability_polytope
from references import (
    THREE_LINK_ALIGNMENT,
    HullRef,
    hausdorff,
    match_rows,
    nine_actuators,
    sample_6dof,
    three_link,
)

TOL = 1e-9


def brute_velocity_vertices(A, v, J) -> np.ndarray:
    n, m = A.shape
    rows = np.vstack([A.T, -A.T])
    rhs = np.concatenate([v, v])
    pts = []
    for S in itertools.combinations(range(2 * m), n):
        M = rows[list(S)]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        x = np.linalg.solve(M, rhs[list(S)])
        if np.all(rows @ x <= rhs + 1e-10):
            pts.append(x)
    return np.array(pts) @ J.T


CASES = [
    ("paper arm, bi-articular", paper_arm, BIARTICULAR_ALIGNMENT, PAPER_POSTURE),
    ("paper arm, conventional", paper_arm, np.eye(2), PAPER_POSTURE),
    ("3-link planar, 6 actuators", three_link, THREE_LINK_ALIGNMENT, np.array([0.4, 0.9, 0.7])),
    ("6-dof, 9 actuators", sample_6dof, nine_actuators(), np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4])),
]


@pytest.mark.parametrize("label,make_arm,A,q", CASES, ids=[c[0] for c in CASES])
def test_velocity_polytope_equals_brute_force_and_pycapacity(label, make_arm, A, q):
    arm = make_arm()
    rng = np.random.default_rng(7)
    v = rng.uniform(0.5, 2.0, A.shape[1])
    act = Actuation(A, np.ones(A.shape[1]), speed_limits=v)
    P = capability_polytope(arm, act, q, measure="velocity")
    J = arm.jacobian(q)
    ref = HullRef(brute_velocity_vertices(A, v, J))
    scale = float(np.max(np.abs(ref.vertices)))
    assert len(P.vertices) == len(ref.vertices)
    assert hausdorff(P.vertices, ref.vertices) <= TOL * scale
    assert match_rows(P.halfspaces, ref.halfspaces) <= TOL * scale
    np.testing.assert_allclose(P.volume, ref.volume, rtol=TOL)
    np.testing.assert_allclose(P.inradius, ref.inradius(np.zeros(P.task_dim)), rtol=TOL)
    theirs = ph.velocity_polytope(J, N=-A, dl_min=-v, dl_max=v, tol=1e-10)
    V = np.asarray(theirs.vertices).T
    h = ConvexHull(V)
    np.testing.assert_allclose(P.volume, h.volume, rtol=TOL)
    assert hausdorff(P.vertices, V[h.vertices]) <= TOL * scale
    # actuator speeds at each vertex are within the limits and some limit is reached
    s = P.actuator_torques
    assert np.all(np.abs(s) <= v * (1 + 1e-9))
    assert np.all(np.max(np.abs(s) / v, axis=1) > 1 - 1e-9)


def test_velocity_polytope_fast_and_general_paths_agree_for_a_square_alignment():
    act = Actuation([[1.0, 0.5], [0.0, 1.0]], [1.0, 1.0], speed_limits=[2.0, 3.0])
    Q = np.array([[0.3, 1.0], [0.5, 2.0]])
    a = capability_polytope(paper_arm(), act, Q, measure="velocity", method="fast")
    b = capability_polytope(paper_arm(), act, Q, measure="velocity", method="general")
    np.testing.assert_allclose(a.volume, b.volume, rtol=TOL)
    np.testing.assert_allclose(a.inradius, b.inradius, rtol=TOL)
    ref = HullRef(brute_velocity_vertices(act.alignment, act.speed_limits, paper_arm().jacobian(Q[0])))
    assert hausdorff(a[0].vertices, ref.vertices) < 1e-12


def test_velocity_ellipsoid_reduces_to_the_classical_one_for_a_equal_identity():
    """A = I, speed limits v: the ellipsoid {J qdot : |V^-1 qdot| <= 1} has semi-axes sigma_i(J V)."""
    v = np.array([2.0, 3.0])
    act = Actuation.conventional([1.0, 1.0], speed_limits=v)
    res = ellipsoid_indices(paper_arm(), act, PAPER_POSTURE, measure="velocity")
    s = np.linalg.svd(paper_arm().jacobian(PAPER_POSTURE) @ np.diag(v), compute_uv=False)
    np.testing.assert_allclose(res.semi_axes, s[::-1], rtol=1e-12)
    np.testing.assert_allclose(res.center, 0.0)
    res2 = ellipsoid_indices(paper_arm(), act, PAPER_POSTURE, measure="velocity", c_comp=2.0, check_fidelity=False)
    np.testing.assert_allclose(res2.semi_axes, 2.0 * res.semi_axes, rtol=1e-12)


@pytest.mark.parametrize("label,make_arm,A,q", CASES[:3], ids=[c[0] for c in CASES[:3]])
def test_velocity_ellipsoid_with_c_comp_1_is_inside_the_polytope_and_inscribed_touches(label, make_arm, A, q):
    """|w|_inf <= |w|_2: the c_comp = 1 ellipsoid lies inside; the inscribed policy scales it to touch."""
    arm = make_arm()
    act = Actuation(A, np.ones(A.shape[1]), speed_limits=np.linspace(0.8, 1.6, A.shape[1]))
    P = capability_polytope(arm, act, q, measure="velocity")
    with warnings.catch_warnings():
        warnings.simplefilter("error", ProtrusionWarning)
        e1 = ellipsoid_indices(arm, act, q, measure="velocity")
    assert fidelity(e1, P).protrusion <= 1 + 1e-12
    ins = ellipsoid_indices(arm, act, q, measure="velocity", c_comp="inscribed")
    assert ins.c_comp >= 1.0 - 1e-12
    r = fidelity(ins, P)
    np.testing.assert_allclose(r.protrusion, 1.0, rtol=1e-9)
    np.testing.assert_allclose(r.smallest_gap, 0.0, atol=1e-9 * P.circumradius)


def test_a_larger_moment_arm_gives_more_force_and_less_speed():
    """Scaling the bi-articular column of A by 2: the force polytope grows, the velocity polytope shrinks."""
    arm, q = paper_arm(), PAPER_POSTURE
    A2 = BIARTICULAR_ALIGNMENT.copy()
    A2[:, 2] *= 2.0
    lim, v = [0.5, 0.5, 1.0], [1.0, 1.0, 1.0]
    small = Actuation(BIARTICULAR_ALIGNMENT, lim, speed_limits=v)
    large = Actuation(A2, lim, speed_limits=v)
    f1, f2 = (capability_polytope(arm, a, q, measure="MFE") for a in (small, large))
    v1, v2 = (capability_polytope(arm, a, q, measure="velocity") for a in (small, large))
    assert f2.volume > f1.volume * 1.2 and f2.contains(f1.vertices).all()
    assert v2.volume < v1.volume / 1.2 and v1.contains(v2.vertices).all()


def test_velocity_needs_speed_limits():
    with pytest.raises(ValueDomainError, match="velocity ellipsoid needs actuation.speed_limits"):
        ellipsoid_indices(paper_arm(), Actuation.conventional([1.0, 1.0]), PAPER_POSTURE, measure="velocity")
    with pytest.raises(ValueDomainError, match="payload_mass is only used by the IME"):
        ellipsoid_indices(paper_arm(), Actuation.conventional([1.0, 1.0], speed_limits=[1, 1]), PAPER_POSTURE,
                          measure="velocity", payload_mass=1.0)
