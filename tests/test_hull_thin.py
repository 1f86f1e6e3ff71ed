"""Long thin exact sets on the iterative-hull path (:mod:`manipulability.hull`) are hulled, not refused as flat.

On a long thin set tilted off the axes every start direction of the iterative hull can find one of the same two
opposite vertices; the hull then has to ask for the supports across that segment before it may call the set flat.
The cases are an independent verifier's: a 5-link planar arm with 30 actuators at nearly stretched postures (MFE), a
7-joint arm with 30 actuators (MFE, k = 3) and the velocity set of a 3-link arm with 6 actuators. References:

* 2-D: the polygon traced by HiGHS LP supports (hull of the LP support points, then LPs in each edge's normal
  until none lies beyond), with the Jacobian written out here: area, inradius and vertices;
* 3-D: every vertex realised by efforts in the box (checked against the set's equation with pinocchio's Jacobian
  and gravity), every facet a supporting plane (an HiGHS LP in its normal), supports in random directions; then
  the volume of the hull of the vertices and the smallest LP offset (the inradius);
* a set flat to rounding (a stretched arm's velocity set, points in a tilted plane) is still refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from references import hausdorff
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from manipulability import Actuation, PinocchioArm, PlanarArm, capability_polytope
from manipulability.errors import SingularPostureError
from manipulability.hull import iterative_hull, start_directions

ARM7 = Path(__file__).resolve().parents[1] / "configs" / "urdf" / "arm7.urdf"
HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def _planar_jacobian(lengths, q) -> np.ndarray:
    """Tip Jacobian of a planar serial arm: column j sums l_i (-sin phi_i, cos phi_i) over links i >= j."""
    phi = np.cumsum(q)
    cols = np.stack([-lengths * np.sin(phi), lengths * np.cos(phi)])  # (2, n), link i's contribution
    return np.cumsum(cols[:, ::-1], axis=1)[:, ::-1]


def _mfe_support(J, A, lo, hi, grav):
    """d -> (h(d), x(d)): max d.f s.t. J^T f = A u - grav, lo <= u <= hi (HiGHS over (f, u))."""
    k, m = J.shape[0], A.shape[1]

    def support(d):
        res = linprog(np.concatenate([-d, np.zeros(m)]), A_eq=np.hstack([J.T, -A]), b_eq=-grav,
                      bounds=[(None, None)] * k + list(zip(lo, hi)), method="highs", options=HIGHS)
        assert res.status == 0, res.message
        return -res.fun, res.x[:k]

    return support


def _velocity_support(J, A, v):
    """d -> (h(d), x(d)): max d.J qd s.t. |A^T qd| <= v (HiGHS)."""
    n = J.shape[1]

    def support(d):
        res = linprog(-(J.T @ d), A_ub=np.vstack([A.T, -A.T]), b_ub=np.concatenate([v, v]),
                      bounds=[(None, None)] * n, method="highs", options=HIGHS)
        assert res.status == 0, res.message
        return -res.fun, J @ res.x

    return support


def _lp_traced_polygon(support, rtol=1e-10):
    """The polygon of an LP support function: the hull of its support points in 360 directions and in both normals
    of the segment between the two points farthest apart (on these thin sets every one of the 360 can find one of
    the two ends: the side vertices' normals lie within 1e-4 rad of the segment's), then supports in every edge
    normal until no support point lies beyond its edge (by rtol of the size). Returns the ConvexHull."""
    t = np.linspace(0.0, 2.0 * np.pi, 361)[:-1]
    pts = [support(np.array([np.cos(a), np.sin(a)]))[1] for a in t]
    P = np.array(pts)
    i, j = np.unravel_index(np.argmax(np.sum((P[:, None] - P[None]) ** 2, axis=2)), (len(P), len(P)))
    e = (P[i] - P[j]) / np.linalg.norm(P[i] - P[j])
    pts += [support(s * np.array([-e[1], e[0]]))[1] for s in (1.0, -1.0)]
    for _ in range(100):
        hull = ConvexHull(np.array(pts))
        size = np.max(np.linalg.norm(hull.points[hull.vertices], axis=1))
        new = []
        for eq in hull.equations:
            h, x = support(eq[:2])
            if h > -eq[2] + rtol * size:
                new.append(x)
        if not new:
            return hull
        pts += new
    raise AssertionError("the LP-traced reference polygon did not close")


def _assert_matches_polygon(poly, ref: ConvexHull):
    size = np.max(np.linalg.norm(ref.points[ref.vertices], axis=1))
    np.testing.assert_allclose(poly.volume, ref.volume, rtol=1e-9)
    np.testing.assert_allclose(poly.inradius, np.min(-ref.equations[:, -1]), rtol=1e-7, atol=1e-10 * size)
    assert hausdorff(poly.vertices, ref.points[ref.vertices]) <= 1e-8 * size


def _five_link_cases():
    """The verifier's trials (seed 10): 30 random alignments and limits, postures near the stretched arm."""
    rng = np.random.default_rng(10)
    n, m = 5, 30
    for _ in range(30):
        A = rng.normal(size=(n, m))
        half = rng.uniform(1, 3, m)
        q = np.concatenate([[rng.uniform(-3, 3)], rng.normal(scale=10 ** rng.uniform(-4, -1), size=n - 1)])
        yield A, half, q


def test_thin_mfe_of_a_five_link_arm_matches_the_lp_traced_polygon():
    """Trial 0 of the verifier (cond J 6.6e3; a sliver 6.7e4 N long and 10 N wide, tilted 58 degrees): refused
    as flat before; its area 535528 and inradius 5.096 are those of the LP-traced polygon."""
    A, half, q = next(_five_link_cases())
    n, m = A.shape
    arm = PlanarArm(np.ones(n), np.ones(n))
    J = _planar_jacobian(np.ones(n), q)
    assert 1e3 < np.linalg.cond(J) < 1e4
    poly = capability_polytope(arm, Actuation(A, half), q, measure="MFE")
    ref = _lp_traced_polygon(_mfe_support(J, A, -half, half, np.zeros(n)))
    _assert_matches_polygon(poly, ref)
    np.testing.assert_allclose(poly.volume, 535527.974798, rtol=1e-9)  # the verifier's LP-traced area


def test_every_thin_mfe_of_the_verifiers_trials_is_hulled():
    """All 30 trials (28 were refused as flat): supports along the axes and 8 other directions agree with HiGHS."""
    rng = np.random.default_rng(3)
    D = np.concatenate([np.eye(2), -np.eye(2), rng.normal(size=(8, 2))])
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    for A, half, q in _five_link_cases():
        n = A.shape[0]
        poly = capability_polytope(PlanarArm(np.ones(n), np.ones(n)), Actuation(A, half), q, measure="MFE")
        support = _mfe_support(_planar_jacobian(np.ones(n), q), A, -half, half, np.zeros(n))
        ref = np.array([support(d)[0] for d in D])
        np.testing.assert_allclose(np.max(D @ poly.vertices.T, axis=1), ref, rtol=1e-8)
        assert poly.volume > 0 and poly.inradius > 0


def test_thin_velocity_set_of_a_redundant_arm_matches_the_lp_traced_polygon():
    """A 3-link arm with 6 actuators (cond J 11.4): every start direction found the same two vertices, so the set
    was refused as flat; its area (33.27) and inradius come from the LP-traced polygon, also in a posture batch."""
    A = np.array([
        [-0.3800463587234437, -0.3807245274302773, 0.14571541614429506, -0.4058477253877734, -0.2206432799059143,
         1.1253091573152683],
        [-0.1052717343087524, -0.8319642068952974, 0.6358107660131501, 0.8338444363563777, 0.6638489855015758,
         -1.234488746628342],
        [0.9707334676085666, 0.09684234603163891, 0.1802987343157222, 0.13859430045355556, 0.5018673529944249,
         0.5308799563380994]])
    v = np.array([2.246813562092716, 2.0313763586507703, 3.549120393243623, 4.105169492027072, 1.417078358850602,
                  3.5651415900931163])
    q = np.array([0.7734218953736272, -0.18503630257439285, 0.5832582972432436])
    lengths = np.array([0.7066725931060376, 1.005821927836029, 1.0740821098730373])
    arm = PlanarArm(lengths, [1.323128742380309, 0.4024633180924565, 0.7797533212363204])
    act = Actuation(A, np.full(6, 5.0), speed_limits=v)
    J = _planar_jacobian(lengths, q)
    support = _velocity_support(J, A, v)
    np.testing.assert_allclose([support(d)[0] for d in np.eye(2)], [11.24, 8.44], atol=5e-3)  # the verifier's
    ref = _lp_traced_polygon(support)
    poly = capability_polytope(arm, act, q, measure="velocity")
    _assert_matches_polygon(poly, ref)
    np.testing.assert_allclose(poly.volume, 33.2712889911, rtol=1e-9)  # the verifier's method="general" area
    batch = capability_polytope(arm, act, np.stack([q, q + 0.3]), measure="velocity")  # was 0 for a "flat" one
    np.testing.assert_allclose(batch.volume[0], ref.volume, rtol=1e-9)


def test_thin_mfe_of_a_seven_joint_arm_is_the_exact_polytope():
    """arm7, 30 actuators, trial 3 of the verifier (seed 21): refused as flat before. Every vertex is realised by
    efforts in the box, every facet plane is an LP support, so the hull is the set: its volume and inradius are
    those of the vertices' hull and of the LP offsets."""
    import pinocchio as pin

    rng = np.random.default_rng(21)
    n, m = 7, 30
    for trial in range(4):  # the verifier's trials 0..3, drawn in its order (trials 0..2 then drew 30 directions)
        A = rng.normal(size=(n, m))
        half = rng.uniform(20, 60, m)
        lo = -half * rng.uniform(0, 1, m)
        hi = lo + 2 * half
        q = rng.uniform(-1.5, 1.5, n)
        q = 10 ** rng.uniform(-4, -1.5) * rng.normal(size=n)
        q[0] = rng.uniform(-2, 2)
        if trial < 3:
            rng.normal(size=(30, 3))
    model = pin.buildModelFromUrdf(str(ARM7))
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, model.getFrameId("palm"), pin.LOCAL_WORLD_ALIGNED)[:3]
    grav = pin.computeGeneralizedGravity(model, data, q)
    assert np.linalg.cond(J) > 500  # 800: nearly stretched

    poly = capability_polytope(PinocchioArm.from_urdf(ARM7, "palm"), Actuation(A, (lo, hi)), q, measure="MFE")
    size = float(np.max(np.linalg.norm(poly.vertices, axis=1)))
    U = poly.actuator_torques  # every vertex is in the set
    assert np.all(U >= lo - 1e-9 * half) and np.all(U <= hi + 1e-9 * half)
    np.testing.assert_allclose(U @ A.T - grav, poly.vertices @ J, atol=1e-12 * size * np.abs(J).max() * m)
    support = _mfe_support(J, A, lo, hi, grav)
    nrm, off = poly.halfspaces[:, :-1], poly.halfspaces[:, -1]
    lp_off = np.array([support(d)[0] for d in nrm])  # every facet plane supports the set
    np.testing.assert_allclose(lp_off, off, rtol=0, atol=1e-9 * size)
    D = rng.normal(size=(50, 3))
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    np.testing.assert_allclose(np.max(D @ poly.vertices.T, axis=1), [support(d)[0] for d in D], rtol=1e-9)
    outer = HalfspaceIntersection(np.column_stack([nrm, -lp_off]), np.mean(poly.vertices, axis=0))
    np.testing.assert_allclose(poly.volume, ConvexHull(outer.intersections).volume, rtol=1e-8)
    np.testing.assert_allclose(poly.volume, ConvexHull(poly.vertices).volume, rtol=1e-10)
    np.testing.assert_allclose(poly.inradius, np.min(lp_off - nrm @ poly.operating_point), rtol=1e-8)


def _cloud_oracle(cloud):
    def oracle(dirs, warm):
        i = np.argmax(dirs @ cloud.T, axis=1)
        return cloud[i], cloud[i], i, 0

    return oracle


def _tilted(rng, k):
    return np.linalg.qr(rng.normal(size=(k, k)))[0]


@pytest.mark.parametrize("width", [1e-3, 1e-6, 1e-9])
def test_a_thin_tilted_polygon_whose_start_supports_coincide_is_hulled(width):
    """A thin quadrilateral along (cos t, sin t) with t off every cube direction: its 8 start supports are its two
    end vertices; the hull asks across them, finds the two side vertices and returns the exact quadrilateral."""
    t = 0.3
    u, w = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
    quad = np.array([1e3 * u, -1e3 * u, 1e3 * width * w + 10 * u, -1e3 * width * w - 10 * u])
    dirs = start_directions(2)
    assert len(np.unique(np.argmax(dirs @ quad.T, axis=1))) == 2  # only the two ends
    res = iterative_hull(_cloud_oracle(quad), 2, tol=1e-11)
    ref = ConvexHull(quad)
    np.testing.assert_allclose(res.volume, ref.volume, rtol=1e-9)
    assert hausdorff(res.vertices, quad) <= 1e-12 * 1e3


def test_a_3d_set_whose_start_supports_are_collinear_is_hulled():
    """A thin tetrahedron-like cloud along a tilted axis: the start supports are two points, two rounds across."""
    rng = np.random.default_rng(5)
    Q = _tilted(rng, 3)
    cloud = np.array([[1e3, 0, 0], [-1e3, 0, 0], [0, 1, 0], [0, -1, 0.0], [0, 0, 1e-2], [0, 0, -1e-2]]) @ Q.T
    assert len(np.unique(np.argmax(start_directions(3) @ cloud.T, axis=1))) == 2
    res = iterative_hull(_cloud_oracle(cloud), 3, tol=1e-11)
    np.testing.assert_allclose(res.volume, ConvexHull(cloud).volume, rtol=1e-9)
    assert len(res.vertices) == 6


def test_a_set_flat_to_rounding_is_still_refused():
    """Points in a tilted plane (off it by rounding only), a segment and a single point are flat; so is the velocity
    set of a stretched 3-link arm (its Jacobian has rank 1)."""
    rng = np.random.default_rng(6)
    Q = _tilted(rng, 3)
    plane = np.column_stack([rng.normal(size=(40, 2)) * [1e3, 1.0], np.zeros(40)]) @ Q.T
    segment = np.outer(np.linspace(-1, 1, 5), Q[:, 0]) * 1e3
    point = np.tile(Q[:, 0], (3, 1))
    for cloud in (plane, segment, point):
        with pytest.raises(SingularPostureError, match=r"the thin set is flat \(its supports do not span the 3-D"):
            iterative_hull(_cloud_oracle(cloud), 3, tol=1e-11, name="thin")
    arm = PlanarArm([0.6, 0.5, 0.4], [1.2, 0.8, 0.5])
    A = np.array([[1.0, 0.0, 0.0, 0.9, 0.0, 0.5], [0.0, 1.0, 0.0, 1.1, 0.7, 0.6], [0.0, 0.0, 1.0, 0.0, 0.8, 0.4]])
    act = Actuation(A, np.ones(6), speed_limits=np.full(6, 2.0))
    with pytest.raises(SingularPostureError, match="the velocity set is flat"):
        capability_polytope(arm, act, np.array([0.4, 0.0, 0.0]), measure="velocity")
