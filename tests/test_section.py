"""The exact MFE of redundant arms at musculoskeletal scale (manipulability.section) against independent references.

pycapacity's benchmark set-up: a random 3 x 7 Jacobian, a random 7 x m moment-arm matrix, muscle forces in [0, 1]
(pull only) or [-1, 1] (symmetric). References:

* supports: a per-direction HiGHS LP over (f, u) jointly, ``max d.f s.t. J^T f = A u - g``, in 500 random
  directions (no elimination of f, no warm start): relative 1e-8;
* vertices: a HiGHS feasibility LP finds u for each vertex (and the returned efforts satisfy the set's equations):
  1e-9;
* volume: the outer polytope cut by our facet normals at the HiGHS support offsets (an independent halfspace
  intersection) to 1e-6, and at least pycapacity's (``human.force_polytope`` at tol 1e-3, an inner approximation);
* the existing candidate-facet enumeration of :mod:`manipulability.polytopes` at m = 8..12: 1e-9.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pycapacity.human as ph
import pytest
from references import hausdorff
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from manipulability import Actuation
from manipulability import polytopes as P
from manipulability.arms.base import PostureData
from manipulability.errors import ShapeError, SingularPostureError, ValueDomainError
from manipulability.polytopes import polytopes_from_data
from manipulability.section import batch_support, section_polytope, section_polytopes, section_problem


def _case(seed, m, lower, n=7, k=3, gravity=False):
    rng = np.random.default_rng(seed)
    J = rng.random((k, n)) * 2 - 1
    A = rng.random((n, m)) * 2 - 1
    g = 0.2 * (rng.random(n) * 2 - 1) if gravity else np.zeros(n)
    return J, A, np.full(m, float(lower)), np.ones(m), g


def _lp_support(J, A, lo, hi, g, d):
    """max d.f over (f, u): J^T f - A u = -g, lo <= u <= hi (HiGHS)."""
    k, n = J.shape
    m = A.shape[1]
    res = linprog(np.concatenate([-d, np.zeros(m)]), A_eq=np.hstack([J.T, -A]), b_eq=-g,
                  bounds=[(None, None)] * k + list(zip(lo, hi)), method="highs")
    assert res.status == 0, res.message
    return -res.fun


def _feasible(J, A, lo, hi, g, f) -> bool:
    m = A.shape[1]
    res = linprog(np.zeros(m), A_eq=A, b_eq=J.T @ f + g, bounds=list(zip(lo, hi)), method="highs",
                  options={"primal_feasibility_tolerance": 1e-9})
    return res.status == 0


def _directions(rng, count, k=3):
    D = rng.normal(size=(count, k))
    return D / np.linalg.norm(D, axis=1, keepdims=True)


def _check_exact(seed, m, lower, *, gravity=False, n_dirs=500, n_vertex_lps=None):
    J, A, lo, hi, g = _case(seed, m, lower, gravity=gravity)
    res = section_polytope(J.T, A, lo, hi, g)
    P = res.polytope
    assert res.fallbacks == 0
    rng = np.random.default_rng(seed + 1)
    D = _directions(rng, n_dirs)
    ref = np.array([_lp_support(J, A, lo, hi, g, d) for d in D])
    np.testing.assert_allclose(P.support(D), ref, rtol=1e-8, atol=1e-8 * np.max(np.abs(ref)))
    # every vertex: its efforts are in the box and realise it; an LP finds efforts for it
    U = P.actuator_torques
    scale = float(np.max(np.abs(P.vertices)))
    assert np.all(U >= lo - 1e-12) and np.all(U <= hi + 1e-12)
    assert np.max(np.abs(A @ U.T - J.T @ P.vertices.T - g[:, None])) <= 1e-9 * max(scale, 1.0)
    pick = np.arange(len(P.vertices)) if n_vertex_lps is None else rng.choice(len(P.vertices), n_vertex_lps, False)
    assert all(_feasible(J, A, lo, hi, g, P.vertices[i]) for i in pick)
    # volume: the outer polytope at the LP offsets of our facet normals, by halfspace intersection
    H = P.halfspaces
    off = np.array([_lp_support(J, A, lo, hi, g, nv) for nv in H[:, :-1]])
    np.testing.assert_allclose(H[:, -1], off, rtol=0, atol=1e-9 * scale)
    outer = HalfspaceIntersection(np.column_stack([H[:, :-1], -off]), P.vertices.mean(axis=0)).intersections
    np.testing.assert_allclose(P.volume, ConvexHull(outer).volume, rtol=1e-6)
    theirs = ph.force_polytope(J, A, lo, hi, 1e-3, torque_bias=g)
    assert P.volume >= ConvexHull(np.asarray(theirs.vertices).T).volume
    return P


def test_exact_at_7_joints_20_pull_only_actuators():
    _check_exact(34, 20, 0.0, n_vertex_lps=200)


@pytest.mark.parametrize("m, lower", [(20, -1.0), (30, 0.0), (30, -1.0), (50, 0.0), (50, -1.0)])
def test_exact_at_7_joints_heavier(m, lower):
    """The slow tier (tests/conftest.py SLOW): 20 symmetric, 30 and 50 actuators (vertex LPs on 300 vertices)."""
    _check_exact(14 + m, m, lower, n_vertex_lps=None if m == 20 else 300)


def test_exact_with_gravity_and_10_joints():
    rng = np.random.default_rng(5)
    J, A = rng.random((3, 10)) * 2 - 1, rng.random((10, 24)) * 2 - 1
    u_hold = rng.random(24)
    g = A @ u_hold  # held by a feasible effort, so the set is not empty
    lo, hi = np.zeros(24), np.ones(24)
    P = section_polytope(J.T, A, lo, hi, g).polytope
    D = _directions(rng, 100)
    ref = np.array([_lp_support(J, A, lo, hi, g, d) for d in D])
    np.testing.assert_allclose(P.support(D), ref, rtol=1e-8, atol=1e-8 * np.max(np.abs(ref)))


def test_planar_task_k2():
    J, A, lo, hi, g = _case(3, 20, -1.0, n=7, k=2)
    P = section_polytope(J.T, A, lo, hi, g).polytope
    D = _directions(np.random.default_rng(0), 200, k=2)
    ref = np.array([_lp_support(J, A, lo, hi, g, d) for d in D])
    np.testing.assert_allclose(P.support(D), ref, rtol=1e-8, atol=1e-8 * np.max(np.abs(ref)))


def _data(J, g):
    k, n = J.shape
    return PostureData(q=np.zeros((1, n)), qdot=np.zeros((1, n)), J=J[None], M=np.eye(n)[None], gravity=g[None],
                       coriolis=np.zeros((1, n)), jdot_qdot=np.zeros((1, k)), g_task=np.zeros(k))


@pytest.mark.parametrize("m, lower", [(8, 0.0), (10, -1.0), (12, 0.0), (12, -0.5)])
def test_agrees_with_the_candidate_facet_enumeration(m, lower):
    J, A, lo, hi, g = _case(100 + m, m, lower, gravity=True)
    g = A @ ((lo + hi) / 2) * 0.3  # gravity the actuators can hold
    act = Actuation(A, (lo, hi), allow_zero=True)
    theirs = polytopes_from_data(_data(J, g), act, "MFE")[0]
    batch = section_polytopes(_data(J, g), act)
    ours = batch[0]
    scale = float(np.max(np.linalg.norm(theirs.vertices, axis=1)))
    np.testing.assert_allclose(ours.volume, theirs.volume, rtol=1e-9)
    np.testing.assert_allclose(ours.inradius, theirs.inradius, rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(ours.circumradius, theirs.circumradius, rtol=1e-9)
    assert len(ours.vertices) == len(theirs.vertices)
    assert hausdorff(ours.vertices, theirs.vertices) <= 1e-9 * scale
    assert len(ours.halfspaces) == len(theirs.halfspaces)
    assert hausdorff(ours.halfspaces, theirs.halfspaces) <= 1e-9 * max(scale, 1.0)
    assert np.all(ours.contains(theirs.vertices))
    np.testing.assert_allclose(batch.volume, [theirs.volume], rtol=1e-9)


def test_batch_support_matches_highs_from_any_start_basis():
    J, A, lo, hi, g = _case(7, 30, 0.0)
    prob = section_problem(J.T, A, lo, hi, g)
    rng = np.random.default_rng(1)
    D = _directions(rng, 50)
    U, B, fallbacks = batch_support(prob, D)
    ref = np.array([_lp_support(J, A, lo, hi, g, d) for d in D])
    np.testing.assert_allclose(np.sum((U @ prob.W.T - prob.shift) * D, axis=1), ref, rtol=1e-10)
    assert fallbacks == 0 and B.shape == (50, 4)
    # a direction capped at 0 simplex steps goes to HiGHS and still comes back exact
    U2, _, fb = batch_support(prob, D[:3], max_steps=0)
    assert fb == 3
    np.testing.assert_allclose(np.sum((U2 @ prob.W.T - prob.shift) * D[:3], axis=1), ref[:3], rtol=1e-8)


def test_refusals():
    J, A, lo, hi, g = _case(1, 12, 0.0)
    with pytest.raises(ValueDomainError, match="empty"):
        section_polytope(J.T, A, lo, hi, 100.0 * np.ones(7))
    with pytest.raises(SingularPostureError, match="unbounded"):
        section_polytope(np.zeros((7, 3)), A, lo, hi)
    with pytest.raises(ShapeError, match="share n rows"):
        section_polytope(J.T, A[:6], lo, hi)
    with pytest.raises(ValueDomainError, match="upper limits"):
        section_polytope(J.T, A, hi, lo)
    with pytest.raises(ShapeError, match="bias must have 7"):
        section_polytope(J.T, A, lo, hi, np.zeros(6))
    with pytest.raises(ValueDomainError, match="computes the MFE"):
        section_polytopes(_data(J, np.zeros(7)), Actuation(A, (lo, hi), allow_zero=True), measure="DME")


def test_capability_polytope_hands_many_actuators_to_the_section_and_few_to_the_enumeration():
    """polytopes_from_data's "auto" path: above SECTION_ABOVE facet candidates the MFE of a redundant arm is the
    iterative hull (the same set as section_polytopes), below it the enumeration; both paths agree where both run."""
    rng = np.random.default_rng(11)
    n, k, N = 7, 3, 2

    def data_for(m):
        J = rng.normal(size=(N, k, n))
        return PostureData(np.zeros((N, n)), np.zeros((N, n)), J, np.tile(np.eye(n), (N, 1, 1)),
                           np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, k)), np.zeros(k)), rng.normal(size=(n, m))
    data, A = data_for(20)
    act = Actuation(A, (np.zeros(20), np.ones(20)))
    assert P._is_large_mfe(data, act, "MFE")
    auto = P.polytopes_from_data(data, act, "MFE")
    direct = section_polytopes(data, act)
    np.testing.assert_allclose(auto.volume, direct.volume, rtol=1e-12)
    data, A = data_for(10)
    act = Actuation(A, (np.zeros(10), np.ones(10)))
    assert not P._is_large_mfe(data, act, "MFE")
    np.testing.assert_allclose(P.polytopes_from_data(data, act, "MFE").volume, section_polytopes(data, act).volume,
                               rtol=1e-9)


def test_iterative_hull_recovers_a_polytope_from_its_vertex_oracle():
    """manipulability.hull alone: the oracle is the max over a known point cloud (with repeats and points on facets),
    the reference its qhull hull; the warm start passed back is the index of the point found."""
    from manipulability.hull import iterative_hull

    rng = np.random.default_rng(8)
    base = rng.normal(size=(60, 3))
    cube = np.array(np.meshgrid([-2.0, 2.0], [-2.0, 2.0], [-2.0, 2.0])).reshape(3, -1).T
    face = np.column_stack([np.full(5, 2.0), rng.uniform(-1, 1, (5, 2))])  # on a cube face: not vertices
    cloud = np.concatenate([base, cube, face, cube[:3]])
    warm_seen = []

    def oracle(dirs, warm):
        warm_seen.append(warm is None or warm.shape == (len(dirs),))
        i = np.argmax(dirs @ cloud.T, axis=1)
        return cloud[i], cloud[i] * 10, i, 0

    res = iterative_hull(oracle, 3, tol=1e-11)
    ref = ConvexHull(cloud)
    np.testing.assert_allclose(res.volume, ref.volume, rtol=1e-12)
    assert len(res.vertices) == len(np.unique(np.round(cloud[ref.vertices], 12), axis=0))
    np.testing.assert_allclose(res.rows, res.vertices * 10)
    assert np.all(res.vertices @ res.halfspaces[:, :-1].T <= res.halfspaces[:, -1] + 1e-12)
    D = _directions(rng, 200)
    np.testing.assert_allclose(np.max(D @ res.vertices.T, axis=1), np.max(D @ cloud.T, axis=1), rtol=1e-12)
    assert all(warm_seen)


def test_iterative_hull_through_joggled_rounds_on_a_coplanar_rich_cloud(monkeypatch):
    """Past ``JOGGLE_FROM`` points the early rounds hull with qhull's QJ and recompute the planes from the exact
    points: on a zonotope's vertices plus points inside its faces and repeats (slivers between repeated points in
    the joggled hull), the result is still the exact hull of the cloud (reference: one qhull hull of it)."""
    from manipulability import hull

    rng = np.random.default_rng(11)
    G = rng.normal(size=(30, 3))  # a zonotope: about 870 vertices, its faces zonogons (coplanar vertices)
    dirs = _directions(rng, 200_000)
    corners = np.unique(np.round(np.sign(dirs @ G.T) @ G, 12), axis=0)
    zono = corners[ConvexHull(corners).vertices]
    eq = ConvexHull(zono).equations
    on_faces = []
    for n in eq[rng.choice(len(eq), 200)]:  # points inside facets (coplanar with vertices, not vertices)
        w = rng.dirichlet(np.ones(3))
        tri = zono[np.argsort(zono @ n[:3])[-3:]]
        on_faces.append(w @ tri)
    cloud = np.concatenate([zono, np.array(on_faces), zono[:100], 0.5 * zono])
    assert len(cloud) > hull.JOGGLE_FROM

    def oracle(dirs, warm):
        assert np.all(np.isfinite(dirs)) and np.allclose(np.linalg.norm(dirs, axis=1), 1.0)  # unit probes only
        i = np.argmax(dirs @ cloud.T, axis=1)
        return cloud[i], cloud[i], i, 0

    joggled = []
    build = hull._build

    def spy(*args, **kw):
        joggled.append(kw.get("joggle", False))
        return build(*args, **kw)

    monkeypatch.setattr(hull, "_build", spy)
    res = hull.iterative_hull(oracle, 3, tol=1e-11)
    assert any(joggled) and not joggled[-1]  # early rounds joggled, the last exact
    ref = ConvexHull(cloud)
    np.testing.assert_allclose(res.volume, ref.volume, rtol=1e-12)
    assert len(res.vertices) == len(zono)
    D = _directions(rng, 300)
    np.testing.assert_allclose(np.max(D @ res.vertices.T, axis=1), np.max(D @ cloud.T, axis=1), rtol=1e-12)
    assert np.all(cloud @ res.halfspaces[:, :-1].T <= res.halfspaces[:, -1] + 1e-9)
    # many start directions find the same vertices: repeated points, zero-area triangles in the joggled hull
    joggled.clear()
    again = hull.iterative_hull(oracle, 3, tol=1e-11, extra=600)
    assert any(joggled)
    np.testing.assert_allclose(again.volume, ref.volume, rtol=1e-12)
    assert len(again.vertices) == len(zono)


def test_a_nearly_coplanar_support_set_is_hulled_not_called_flat():
    # a 7-joint arm with 27 pull-only muscles under gravity at one posture (configs/arm7_muscles.yaml, elbow at 27
    # deg): qhull's incremental merge failed there ("wide merge", a precision error), which was reported as a flat
    # set although the supports span 3-D by hundreds of N; the hull is now rebuilt instead
    z = np.load(Path(__file__).parent / "data" / "section_wide_merge.npz")
    J, g, A, lo, hi = z["J"], z["g"], z["A"], z["lo"], z["hi"]
    P = section_polytope(J.T, A, lo, hi, g).polytope
    D = _directions(np.random.default_rng(3), 150)
    ref = np.array([_lp_support(J, A, lo, hi, g, d) for d in D])
    np.testing.assert_allclose(P.support(D), ref, rtol=1e-8, atol=1e-8 * np.max(np.abs(ref)))
    assert all(_feasible(J, A, lo, hi, g, v) for v in P.vertices[:: max(1, len(P.vertices) // 40)])


def test_a_near_point_force_set_far_from_zero_force_does_not_contain_it():
    """A reviewer's redundant 4-link arm under gravity whose force set is a near-point (three vertices 1e-7 N apart)
    at f = (1.43, -29.26) N: its facets were cut to one row (the vertices closer than the offsets' rounding), and
    the library said w_m = 10.71 N with zero force inside. An LP of our own (A u = G within the box) says zero force
    is outside: w_m is 0."""
    from manipulability import PlanarArm

    arm = PlanarArm([0.4, 0.35, 0.25, 0.2], [2.0, 1.2, 0.8, 0.5], gravity=9.81)
    A = np.array([[1, 0, 0, 0, 1, 0], [0, 1, 0, 0, 1, 1], [0, 0, 1, 0, 0, 1], [0, 0, 0, 1, 0, 0.0]])
    q = np.array([[0.1827359369342532, 1.8224271071348774, 1.3230442736512422, -2.082924099704673]])
    r = np.array([0.2705679052815646, 2.810557038496808, 1.9105706792094281, 1.9854621277656055, 5.83265703278607,
                  1.190185216460525])
    data = arm.posture_data(q)
    poly = polytopes_from_data(data, Actuation(A, r), "MFE")[0]
    held = linprog(np.zeros(6), A_eq=A, b_eq=data.gravity[0], bounds=[(-x, x) for x in r], method="highs")
    assert held.status == 2  # infeasible: zero tip force cannot be held
    assert not poly.contains(np.zeros(2))[0] and poly.inradius == 0.0
    assert np.ptp(poly.vertices, axis=0).max() < 1e-5  # the near-point itself is kept
