"""The exact velocity set of redundant arms at musculoskeletal scale (section.velocity_polytope) against references.

Set-up: a random 3 x 7 Jacobian and a random 7 x m alignment (entries in [-1, 1]), speed limits in [0.5, 1.5].
References written here:

* supports: a per-direction HiGHS LP over the joint velocities, ``max (J^T d).qdot s.t. -v <= A^T qdot <= v``, in
  300 random directions: relative 1e-8;
* vertices: a HiGHS LP finds for each vertex x a qdot with ``J qdot = x`` and ``|A^T qdot| <= v (1 + 1e-9)``;
* volume: the existing vertex enumeration of the n-D joint-velocity polytope (``method="general"``) at m = 20: 1e-8.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.optimize import linprog

from manipulability import Actuation
from manipulability import polytopes as P
from manipulability.arms.base import PostureData
from manipulability.errors import ShapeError, SingularPostureError, ValueDomainError
from manipulability.polytopes import polytopes_from_data
from manipulability.section import velocity_polytope, velocity_polytopes, velocity_problem, velocity_support


def _case(seed, m, n=7, k=3):
    rng = np.random.default_rng(seed)
    return rng.random((k, n)) * 2 - 1, rng.random((n, m)) * 2 - 1, 0.5 + rng.random(m)


def _data(J):
    N, k, n = J.shape
    z = np.zeros((N, n))
    return PostureData(q=z, qdot=z, J=J, M=np.tile(np.eye(n), (N, 1, 1)), gravity=z, coriolis=z,
                       jdot_qdot=np.zeros((N, k)), g_task=np.zeros(k))


def _lp_support(J, A, v, d):
    n = A.shape[0]
    res = linprog(-(J.T @ d), A_ub=np.vstack([A.T, -A.T]), b_ub=np.concatenate([v, v]),
                  bounds=[(None, None)] * n, method="highs")
    assert res.status == 0, res.message
    return -res.fun


def _realisable(J, A, v, x) -> bool:
    """A qdot with J qdot = x and |A^T qdot| <= v (1 + 1e-9) (HiGHS)."""
    n = A.shape[0]
    vt = v * (1 + 1e-9)
    res = linprog(np.zeros(n), A_ub=np.vstack([A.T, -A.T]), b_ub=np.concatenate([vt, vt]), A_eq=J, b_eq=x,
                  bounds=[(None, None)] * n, method="highs",
                  options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    return res.status == 0


def _directions(rng, count, k=3):
    D = rng.normal(size=(count, k))
    return D / np.linalg.norm(D, axis=1, keepdims=True)


def _check_exact(J, A, v, poly, count, seed):
    rng = np.random.default_rng(seed)
    D = _directions(rng, count)
    ref = np.array([_lp_support(J, A, v, d) for d in D])
    np.testing.assert_allclose(poly.support(D), ref, rtol=1e-8, atol=0)
    assert all(_realisable(J, A, v, x) for x in poly.vertices)
    s = poly.actuator_torques  # the actuator speeds A^T qdot of each vertex
    assert np.all(np.abs(s) <= v * (1 + 1e-9))


@pytest.mark.parametrize("m", [20, 30])
def test_supports_and_vertices_are_exact(m):
    J, A, v = _case(40 + m, m)
    res = velocity_polytope(J, A, v)
    assert res.fallbacks == 0
    _check_exact(J, A, v, res.polytope, 300, seed=m)


def test_volume_equals_the_vertex_enumeration():
    J, A, v = _case(7, 20)
    act = Actuation(A, limits=np.ones(20), speed_limits=v)
    ref = polytopes_from_data(_data(J[None]), act, "velocity", method="general")
    ours = velocity_polytope(J, A, v).polytope
    np.testing.assert_allclose(ours.volume, ref.volume[0], rtol=1e-8)
    np.testing.assert_allclose(ours.inradius, ref.inradius[0], rtol=1e-8)
    assert len(ours.halfspaces) == len(ref[0].halfspaces)


def test_batched_supports_equal_linprog_from_any_start():
    J, A, v = _case(3, 30)
    prob = velocity_problem(J, A, v)
    rng = np.random.default_rng(1)
    D = _directions(rng, 50)
    starts = np.array([np.sort(rng.choice(30, 7, replace=False)) for _ in D])
    ok = np.linalg.matrix_rank(A[:, starts].transpose(1, 0, 2)) == 7
    X, B, fb = velocity_support(prob, D[ok], bases=starts[ok])
    assert fb == 0
    ref = np.array([_lp_support(J, A, v, d) for d in D[ok]])
    np.testing.assert_allclose(np.sum((X @ J.T) * D[ok], axis=1), ref, rtol=1e-8)
    assert np.all(np.abs(X @ A) <= v * (1 + 1e-11))
    np.testing.assert_allclose(np.abs(np.take_along_axis(X @ A, B, axis=1)), v[B], rtol=1e-12)  # active bases


def test_auto_path_uses_the_hull_and_takes_a_posture_dependent_alignment():
    rng = np.random.default_rng(5)
    J = rng.random((3, 3, 7)) * 2 - 1
    As = rng.random((3, 7, 20)) * 2 - 1
    v = np.ones(20)
    act = Actuation(As, limits=np.ones(20), speed_limits=v)
    auto = polytopes_from_data(_data(J), act, "velocity")
    for i in range(3):
        ref = velocity_polytope(J[i], As[i], v).polytope
        np.testing.assert_allclose(auto.volume[i], ref.volume, rtol=1e-12)
        np.testing.assert_allclose(auto[i].vertices, ref.vertices, rtol=1e-12)
    small = Actuation(As[0][:, :9], limits=np.ones(9), speed_limits=np.ones(9))  # m - n = 2: the enumeration
    assert not P._is_large_velocity(_data(J), small, "velocity")
    assert P._is_large_velocity(_data(J), Actuation(As[0], limits=np.ones(20), speed_limits=v), "velocity")


def test_flat_posture_has_zero_volume_in_the_batch():
    J, A, v = _case(2, 20)
    Js = np.stack([J, np.vstack([J[:2], J[0]])])  # second posture: J loses rank
    batch = velocity_polytopes(_data(Js), Actuation(A, limits=np.ones(20), speed_limits=v))
    assert batch.volume[0] > 0 and batch.volume[1] == 0.0
    with pytest.raises(SingularPostureError, match="flat"):
        batch[1]


def test_validation():
    J, A, v = _case(1, 12)
    with pytest.raises(ShapeError, match="share n"):
        velocity_problem(J, A[:5], v)
    with pytest.raises(ValueDomainError, match="speed limits must be positive, actuator 3"):
        velocity_problem(J, A, np.where(np.arange(12) == 3, 0.0, 1.0))
    A2 = A.copy()
    A2[6] = A2[5]
    with pytest.raises(SingularPostureError, match="unbounded"):
        velocity_problem(J, A2, v)
    with pytest.raises(ShapeError, match="k >= 2"):
        velocity_polytope(J[:1], A, v)
    with pytest.raises(ValueDomainError, match="speed_limits"):
        velocity_polytopes(_data(J[None]), Actuation(A, limits=np.ones(12)))


@pytest.mark.slow
def test_sixty_actuators_exact_and_ten_joints():
    J, A, v = _case(60, 60)
    t0 = time.perf_counter()
    res = velocity_polytope(J, A, v)
    assert time.perf_counter() - t0 < 60
    _check_exact(J, A, v, res.polytope, 300, seed=60)
    J10, A10, v10 = _case(61, 60, n=10)
    _check_exact(J10, A10, v10, velocity_polytope(J10, A10, v10).polytope, 100, seed=61)
