"""Extended MFE / DME / IME against independent references.

References: the classical Yoshikawa / Kurazume-Hasegawa formulas and eq. (18) written out per posture with numpy;
pinocchio forward dynamics (``aba``) with the payload attached to the tip; the exact output polygons built with
scipy's ConvexHull from the images of the actuator-box corners; sampling of the torque ellipsoid.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

from manipulability import (
    Actuation,
    PinocchioArm,
    PlanarArm,
    ProtrusionWarning,
    ShapeError,
    ValueDomainError,
    ellipsoid_indices,
    indices_from_semi_axes,
)
from manipulability.ellipsoids import ellipsoids_from_data, output_maps
from manipulability.paper import (
    BIARTICULAR_ALIGNMENT,
    PAPER_C_COMP,
    PAPER_POSTURE,
    case1,
    case2,
    conventional,
    paper_arm,
    paper_sweep,
)

DATA = Path(__file__).parent / "data"
G0 = 9.81
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _postures(n_joints: int, count: int, seed: int) -> np.ndarray:
    """Random postures away from the stretched/folded singularities (every relative angle in 0.3..2.8 rad)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.3, 2.8, (count, n_joints)) * rng.choice([-1.0, 1.0], (count, n_joints))
    q[:, 0] = rng.uniform(-np.pi, np.pi, count)
    return q


def _mp(measure, mass=0.5):
    return mass if measure == "IME" else None


# -- closed forms --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("measure", ["MFE", "DME", "IME"])
def test_identity_alignment_reduces_to_classical_formulas(measure):
    r"""A = I, c_comp = 1: the Yoshikawa MFE/DME and the Kurazume-Hasegawa IME,
    :math:`y^T Q^T L^{-2} Q y \le 1` with :math:`Q = J^T,\ M J^{-1},\ J^T + M J^{-1} M_p^{-1}` (eqs. 1, 2, 9)."""
    arm = PlanarArm([0.9, 0.7], [1.3, 0.6])
    Lj = np.array([1.3, 0.7])
    act = Actuation(np.eye(2), Lj)
    mp = 0.8
    q = _postures(2, 30, seed=11)
    res = ellipsoid_indices(arm, act, q, measure=measure, payload_mass=_mp(measure, mp))
    for i, qi in enumerate(q):
        q1, q2 = qi
        l1, l2 = 0.9, 0.7
        J = np.array([
            [-l1 * np.sin(q1) - l2 * np.sin(q1 + q2), -l2 * np.sin(q1 + q2)],
            [l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l2 * np.cos(q1 + q2)],
        ])
        M = arm.mass_matrix(qi)  # checked against the textbook formula and pinocchio in test_arms.py
        Q = {"MFE": J.T, "DME": M @ np.linalg.inv(J), "IME": J.T + M @ np.linalg.inv(J) / mp}[measure]
        K = np.diag(1.0 / Lj) @ Q
        sigma = np.linalg.svd(K, compute_uv=False)  # descending, the paper's sigma_1 >= sigma_2
        np.testing.assert_allclose(res.singular_values[i], sigma, rtol=1e-10)
        np.testing.assert_allclose(res.semi_axes[i], 1.0 / sigma, rtol=1e-10)
        np.testing.assert_allclose(res.shape[i], np.linalg.inv(K.T @ K), rtol=1e-9, atol=1e-12)
        assert res.w_v[i] == pytest.approx(1.0 / np.prod(sigma), rel=1e-10)
        assert res.w_m[i] == pytest.approx(1.0 / sigma[0], rel=1e-10)
        assert res.w_r[i] == pytest.approx(sigma[-1] / sigma[0], rel=1e-10)
        np.testing.assert_allclose(res.center[i], 0.0, atol=1e-14)
        # the axis of the longest semi-axis is the direction of the smallest singular value of K (right vector)
        v_min = np.linalg.svd(K)[2][-1]
        assert abs(abs(res.axes[i][:, -1] @ v_min) - 1.0) < 1e-9


@pytest.mark.parametrize("measure", ["MFE", "DME", "IME"])
@pytest.mark.parametrize("make", [case1, case2], ids=["case1", "case2"])
def test_square_arm_matches_eq18(measure, make):
    r"""Square arm with the bi-articular alignment: singular values of :math:`c^{-1}L_{act}^{-1}A^+Q` (eq. 18)."""
    arm = paper_arm()
    act = make()
    c = PAPER_C_COMP
    q = _postures(2, 20, seed=5)
    res = ellipsoid_indices(arm, act, q, measure=measure, c_comp=c, payload_mass=_mp(measure))
    A = BIARTICULAR_ALIGNMENT
    Aplus = A.T @ np.linalg.inv(A @ A.T)
    for i, qi in enumerate(q):
        J, M = arm.jacobian(qi), arm.mass_matrix(qi)
        Q = {"MFE": J.T, "DME": M @ np.linalg.inv(J), "IME": J.T + M @ np.linalg.inv(J) / 0.5}[measure]
        K = np.diag(1.0 / (c * act.half_range)) @ Aplus @ Q
        sigma = np.linalg.svd(K, compute_uv=False)
        np.testing.assert_allclose(res.singular_values[i], sigma, rtol=1e-10)
        np.testing.assert_allclose(res.shape[i], np.linalg.inv(K.T @ K), rtol=1e-9, atol=1e-12)


def test_indices_from_semi_axes():
    w_v, w_m, w_r = indices_from_semi_axes(np.array([[0.5, 2.0], [1.0, 1.0], [0.0, 3.0]]))
    np.testing.assert_allclose(w_v, [1.0, 1.0, 0.0])
    np.testing.assert_allclose(w_m, [0.5, 1.0, 0.0])
    np.testing.assert_allclose(w_r, [0.25, 1.0, 0.0])
    _, _, w_r = indices_from_semi_axes(np.array([1.0, np.inf]))
    assert w_r == 0.0


@pytest.mark.parametrize("measure", ["MFE", "DME", "IME"])
def test_scaling_limits_scales_outputs(measure):
    """All limits times s: semi-axes times s, so w_m times s, w_v times s^k, w_r unchanged."""
    arm = paper_arm()
    q = paper_sweep(25)
    s = 3.7
    a = ellipsoid_indices(arm, case2(), q, measure=measure, c_comp=PAPER_C_COMP, payload_mass=_mp(measure))
    b = ellipsoid_indices(arm, case2().with_limits([0.5 * s, 0.5 * s, s]), q, measure=measure,
                          c_comp=PAPER_C_COMP, payload_mass=_mp(measure))
    np.testing.assert_allclose(b.semi_axes, s * a.semi_axes, rtol=1e-10)
    np.testing.assert_allclose(b.w_v, s**2 * a.w_v, rtol=1e-10)
    np.testing.assert_allclose(b.w_m, s * a.w_m, rtol=1e-10)
    np.testing.assert_allclose(b.w_r, a.w_r, rtol=1e-10)


# -- limits of the IME (section 2.1: M_p -> 0 gives the DME, M_p -> infinity the MFE) -----------------------------


@pytest.mark.parametrize("make,c", [(conventional, 1.0), (case1, PAPER_C_COMP), (case2, PAPER_C_COMP)],
                         ids=["conventional", "case1", "case2"])
def test_ime_tends_to_mfe_for_heavy_payload(make, c):
    """The error is O(1/M_p): semi-axes within rtol 1e-4 at M_p = 1e8 kg, and 100x closer at 1e10 kg."""
    arm, act, q = paper_arm(), make(), paper_sweep(60)
    mfe = ellipsoid_indices(arm, act, q, measure="MFE", c_comp=c)
    errs = []
    for mp in (1e8, 1e10):
        ime = ellipsoid_indices(arm, act, q, measure="IME", c_comp=c, payload_mass=mp)
        rel = np.abs(ime.semi_axes / mfe.semi_axes - 1.0).max()
        shape_rel = (np.linalg.norm(ime.shape - mfe.shape, axis=(1, 2)) / np.linalg.norm(mfe.shape, axis=(1, 2))).max()
        assert rel < 1e-4 and shape_rel < 1e-4
        errs.append(rel)
    assert errs[1] < 0.02 * errs[0]


@pytest.mark.parametrize("make,c", [(conventional, 1.0), (case1, PAPER_C_COMP), (case2, PAPER_C_COMP)],
                         ids=["conventional", "case1", "case2"])
def test_ime_tends_to_mass_times_dme_for_light_payload(make, c):
    """F_e = M_p xdd: the IME semi-axes over M_p tend to the DME's, error O(M_p): rtol 1e-4 at M_p = 1e-8 kg."""
    arm, act, q = paper_arm(), make(), paper_sweep(60)
    dme = ellipsoid_indices(arm, act, q, measure="DME", c_comp=c)
    errs = []
    for mp in (1e-8, 1e-10):
        ime = ellipsoid_indices(arm, act, q, measure="IME", c_comp=c, payload_mass=mp)
        rel = np.abs(ime.semi_axes / (mp * dme.semi_axes) - 1.0).max()
        shape_rel = (np.linalg.norm(ime.shape / mp**2 - dme.shape, axis=(1, 2))
                     / np.linalg.norm(dme.shape, axis=(1, 2))).max()
        assert rel < 1e-4 and shape_rel < 1e-4
        # axis directions agree (up to sign)
        cosines = np.abs(np.einsum("nki,nki->ni", ime.axes, dme.axes))
        np.testing.assert_allclose(cosines, 1.0, atol=1e-6)
        errs.append(rel)
    assert errs[1] < 0.02 * errs[0]


# -- centres against physics -------------------------------------------------------------------------------------


def _pinocchio_arm(name: str) -> PinocchioArm:
    return PinocchioArm.from_urdf(DATA / f"{name}.urdf", "tip", task="planar", gravity=[0.0, -G0, 0.0])


def _actuation_for(n: int) -> Actuation:
    """Asymmetric limits (so the box centre shifts the ellipsoid) with a bi-articular actuator per joint pair."""
    A = np.hstack([np.eye(n), np.eye(n, n - 1) + np.eye(n, n - 1, -1)])
    m = A.shape[1]
    return Actuation(A, (-np.linspace(0.5, 1.0, m), np.linspace(1.5, 2.5, m)))


@pytest.mark.parametrize("name", ["planar2", "planar3"])
def test_ime_centre_against_pinocchio_forward_dynamics(name):
    r"""Payload of mass M_p as a point mass at the tip: ``aba`` gives qdd, the tip's classical acceleration xdd,
    :math:`F = M_p(\ddot x - g)` must equal ``center + G (tau - A u_c)`` (tolerance 1e-10)."""
    arm = _pinocchio_arm(name)
    act = _actuation_for(arm.n_joints)
    mp = 0.7
    model = arm.model.copy()
    frame = model.frames[arm.frame_id]
    model.appendBodyToJoint(frame.parentJoint, pin.Inertia(mp, frame.placement.translation, np.zeros((3, 3))),
                            pin.SE3.Identity())
    data = model.createData()
    rng = np.random.default_rng(3)
    q = _postures(arm.n_joints, 6, seed=4)
    qd = rng.normal(scale=1.5, size=q.shape)
    res = ellipsoid_indices(arm, act, q, measure="IME", payload_mass=mp, qdot=qd, c_comp=1.3)
    _, G, _ = output_maps(arm.posture_data(q, qd), act, "IME", mp)
    g = np.array([0.0, -G0])
    for i in range(q.shape[0]):
        u = rng.uniform(act.lower, act.upper)
        tau = act.alignment @ u
        qdd = pin.aba(model, data, q[i], qd[i], tau)
        pin.forwardKinematics(model, data, q[i], qd[i], qdd)
        xdd = pin.getFrameClassicalAcceleration(model, data, arm.frame_id, LWA).linear[:2]
        F = mp * (xdd - g)
        pred = res.center[i] + G[i] @ (tau - act.alignment @ act.centre)
        np.testing.assert_allclose(F, pred, rtol=0, atol=1e-10)
    # the bias is not negligible here: gravity and velocity shift the centre by a visible amount
    assert np.min(np.linalg.norm(res.center, axis=1)) > 0.1


@pytest.mark.parametrize("name", ["planar2", "planar3"])
def test_dme_centre_against_pinocchio_forward_dynamics(name):
    """No payload: the tip's classical acceleration under ``aba`` equals ``center + G (tau - A u_c)``."""
    arm = _pinocchio_arm(name)
    act = _actuation_for(arm.n_joints)
    model, data = arm.model, arm.model.createData()
    rng = np.random.default_rng(8)
    q = _postures(arm.n_joints, 6, seed=9)
    qd = rng.normal(scale=1.5, size=q.shape)
    res = ellipsoid_indices(arm, act, q, measure="DME", qdot=qd)
    _, G, _ = output_maps(arm.posture_data(q, qd), act, "DME")
    for i in range(q.shape[0]):
        tau = act.alignment @ rng.uniform(act.lower, act.upper)
        qdd = pin.aba(model, data, q[i], qd[i], tau)
        pin.forwardKinematics(model, data, q[i], qd[i], qdd)
        xdd = pin.getFrameClassicalAcceleration(model, data, arm.frame_id, LWA).linear[:2]
        np.testing.assert_allclose(xdd, res.center[i] + G[i] @ (tau - act.alignment @ act.centre), rtol=0, atol=1e-10)


def test_mfe_centre_holds_the_arm_against_gravity():
    r"""Static arm under gravity: :math:`J^T F = A u_c - G(q)` at the centre; the centre moves, the shape does not."""
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5], gravity=G0)
    flat = PlanarArm([1.0, 1.0], [1.0, 0.5])
    act = Actuation(BIARTICULAR_ALIGNMENT, ([-4.0, -3.0, -2.0], [6.0, 5.0, 4.0]))
    q = _postures(2, 10, seed=2)
    res = ellipsoid_indices(arm, act, q, measure="MFE")
    ref = ellipsoid_indices(flat, act, q, measure="MFE")
    pino = _pinocchio_arm("planar2")
    for i, qi in enumerate(q):
        G = pino.gravity_torque(qi)
        J = pino.jacobian(qi)
        np.testing.assert_allclose(J.T @ res.center[i], act.alignment @ act.centre - G, rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.shape, ref.shape, rtol=1e-10)
    np.testing.assert_allclose(ref.center, np.linalg.solve(np.swapaxes(flat.jacobian(q), 1, 2),
                                                           act.alignment @ act.centre), rtol=0, atol=1e-12)


def test_static_horizontal_centres_are_zero():
    arm, q = paper_arm(), paper_sweep(20)
    for measure in ("MFE", "DME", "IME"):
        res = ellipsoid_indices(arm, case2(), q, measure=measure, c_comp=PAPER_C_COMP, payload_mass=_mp(measure))
        np.testing.assert_array_equal(res.center, 0.0)
    assert arm.posture_data(q).is_static


# -- the ellipsoid touches the exact output polygon (section 3.2, Fig. 3) --------------------------------------------


def _facets_of_force_polygon(arm, act, q):
    """Facets (unit normal n, offset b: n.F <= b) of the static force set: hull of the box-corner images."""
    corners = np.array(np.meshgrid(*zip(act.lower, act.upper))).reshape(act.n_actuators, -1).T
    tau = corners @ act.alignment.T
    F = np.linalg.solve(arm.jacobian(q).T, tau.T).T
    hull = ConvexHull(F)
    return hull.equations[:, :2], -hull.equations[:, 2]


@pytest.mark.parametrize("theta_deg", [(30.0, 60.0), (30.0, 120.0), (-50.0, 20.0), (10.0, 160.0)])
def test_conventional_mfe_touches_every_side_of_the_square(theta_deg):
    arm, act = paper_arm(), conventional()
    q = np.deg2rad(theta_deg)
    normals, offsets = _facets_of_force_polygon(arm, act, q)
    assert len(offsets) == 4
    res = ellipsoid_indices(arm, act, q, measure="MFE")
    np.testing.assert_allclose(res.support(normals), offsets, rtol=0, atol=1e-9)


@pytest.mark.parametrize("theta_deg", [(30.0, 60.0), (30.0, 120.0), (-50.0, 20.0), (10.0, 160.0)])
def test_case1_mfe_with_sqrt2_touches_all_six_sides_of_the_hexagon(theta_deg):
    arm, act = paper_arm(), case1()
    q = np.deg2rad(theta_deg)
    normals, offsets = _facets_of_force_polygon(arm, act, q)
    assert len(offsets) == 6
    res = ellipsoid_indices(arm, act, q, measure="MFE", c_comp=PAPER_C_COMP)
    np.testing.assert_allclose(res.support(normals), offsets, rtol=0, atol=1e-9)
    # and it stays inside: every boundary point satisfies every facet
    pts = res.boundary(400)
    assert np.all(pts @ normals.T <= offsets + 1e-9)


def test_case2_mfe_with_sqrt2_stays_inside_its_hexagon():
    """Case 2 (unequal limits): inscribed in the hexagon, touching at least two opposite sides."""
    arm, act = paper_arm(), case2()
    normals, offsets = _facets_of_force_polygon(arm, act, PAPER_POSTURE)
    res = ellipsoid_indices(arm, act, PAPER_POSTURE, measure="MFE", c_comp=PAPER_C_COMP)
    gap = offsets - res.support(normals)
    assert np.all(gap >= -1e-9)
    assert np.sum(gap < 1e-9) >= 2


# -- redundant arm: the DME is the image of the torque ellipsoid -------------------------------------------------------


def test_redundant_dme_is_the_image_of_the_torque_ellipsoid():
    arm = PlanarArm([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])
    A = np.array([[1.0, 0, 0, 1, 0], [0, 1, 0, 1, 1], [0, 0, 1, 0, 1]])
    act = Actuation(A, [1.0, 0.8, 0.5, 0.7, 0.4])
    c = 1.2
    q = _postures(3, 5, seed=21)
    res = ellipsoid_indices(arm, act, q, measure="DME", c_comp=c)
    Aplus = np.linalg.pinv(A)
    E = Aplus.T @ np.diag(1.0 / (c * act.half_range) ** 2) @ Aplus  # eq. (18), (3, 3) positive definite
    w, V = np.linalg.eigh(E)
    E_inv_half = V @ np.diag(w**-0.5) @ V.T
    rng = np.random.default_rng(0)
    s = rng.normal(size=(4000, 3))
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    tau = s @ E_inv_half  # boundary of tau^T E tau <= 1
    angles = np.linspace(0, np.pi, 13)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    for i, qi in enumerate(q):
        G = arm.jacobian(qi) @ np.linalg.inv(arm.mass_matrix(qi))  # J M^-1 (2, 3)
        y = tau @ G.T
        Pinv = np.linalg.inv(res.shape[i])
        assert np.all(np.einsum("pi,ij,pj->p", y, Pinv, y) <= 1.0 + 1e-9)
        exact = np.sqrt(np.einsum("di,ij,dj->d", dirs, G @ np.linalg.inv(E) @ G.T, dirs))
        np.testing.assert_allclose(res.at(i).support(dirs), exact, rtol=1e-10)
        sampled = (y @ dirs.T).max(axis=0)
        assert np.all(sampled <= exact + 1e-12) and np.all(sampled >= 0.98 * exact)
        # the paper's Q = M J^+ (eq. 16) gives an ellipsoid inside ours: P_ours - P_paper is positive semidefinite
        Qp = arm.mass_matrix(qi) @ np.linalg.pinv(arm.jacobian(qi))
        P_paper = np.linalg.inv(Qp.T @ E @ Qp)
        assert np.linalg.eigvalsh(res.shape[i] - P_paper).min() > -1e-10


def test_redundant_mfe_is_the_preimage():
    r"""n > k MFE: :math:`\{F : \|B J^T F\| \le 1\}`, support :math:`\sqrt{d^T (J E J^T)^{-1} d}`."""
    arm = PlanarArm([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])
    act = Actuation(np.eye(3), [1.0, 0.6, 0.3])
    q = _postures(3, 5, seed=22)
    res = ellipsoid_indices(arm, act, q, measure="MFE")
    E = np.diag(1.0 / act.half_range**2)
    d = np.array([[1.0, 0.0], [0.0, 1.0], [0.6, 0.8], [-0.8, 0.6]])
    for i, qi in enumerate(q):
        J = arm.jacobian(qi)
        exact = np.sqrt(np.einsum("di,ij,dj->d", d, np.linalg.inv(J @ E @ J.T), d))
        np.testing.assert_allclose(res.at(i).support(d), exact, rtol=1e-10)


def test_redundant_mfe_under_gravity_shrinks_and_can_be_empty():
    """Holding the arm costs torque that J^T F cannot give back: the section shrinks; too weak actuators fail."""
    q = np.array([0.4, 0.9, -0.5])
    heavy = PlanarArm([0.8, 0.6, 0.4], [1.2, 0.7, 0.3], gravity=G0)
    flat = PlanarArm([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])
    strong = Actuation(np.eye(3), [40.0, 30.0, 20.0])
    a = ellipsoid_indices(heavy, strong, q, measure="MFE")
    b = ellipsoid_indices(flat, strong, q, measure="MFE")
    assert np.all(a.semi_axes < b.semi_axes)
    # brute force: the centre satisfies the weighted normal equations J B^T B (J^T F + G) = 0
    J, Gq = heavy.jacobian(q), heavy.gravity_torque(q)
    B = strong.torque_ellipsoid_factor()
    np.testing.assert_allclose(J @ B.T @ B @ (J.T @ a.center + Gq), 0.0, atol=1e-10)
    with pytest.raises(ValueDomainError, match=r"cannot hold the arm against gravity at postures \[0\]"):
        ellipsoid_indices(heavy, Actuation(np.eye(3), [1.0, 1.0, 1.0]), q, measure="MFE")


# -- the result object ---------------------------------------------------------------------------------------------


def test_result_geometry_methods():
    res = ellipsoid_indices(paper_arm(), case2(), paper_sweep(7), measure="DME", c_comp=PAPER_C_COMP)
    one = res.at(3)
    assert one.task_dim == 2 and one.center.shape == (2,)
    assert one.at(0) is one
    pts = one.boundary(100)
    assert pts.shape == (100, 2)
    assert np.all(one.contains(pts, tol=1e-9))
    assert not np.any(one.contains(1.01 * pts, tol=1e-9))
    d = np.array([0.3, -0.4])
    assert one.support(d) == pytest.approx((pts @ d / 0.5).max(), rel=1e-3)
    np.testing.assert_allclose(res.support(d)[3], one.support(d), rtol=1e-14)
    # shape = axes diag(a^2) axes^T, axes orthonormal, semi-axes ascending, singular values descending
    eye = np.broadcast_to(np.eye(2), (7, 2, 2))
    np.testing.assert_allclose(np.swapaxes(res.axes, 1, 2) @ res.axes, eye, atol=1e-12)
    assert np.all(np.diff(res.semi_axes, axis=1) >= 0) and np.all(np.diff(res.singular_values, axis=1) <= 0)
    np.testing.assert_allclose(res.semi_axes, 1.0 / res.singular_values, rtol=1e-14)
    assert np.all(np.isfinite(res.condition)) and np.all(res.condition >= 1.0)
    with pytest.raises(ShapeError, match=r"contains\(\) needs a single-posture result; index the batch first"):
        res.contains(pts)
    with pytest.raises(ShapeError, match=r"boundary\(\) needs a single-posture 2-D result"):
        res.boundary()
    arm3 = PinocchioArm.from_urdf(DATA / "planar3.urdf", "tip", task="position", gravity=[0.0, 0.0, 0.0])
    res3 = ellipsoid_indices(arm3, Actuation.conventional([1.0, 1.0, 1.0]), [0.3, 0.5, 0.7], measure="DME")
    with pytest.raises(ShapeError, match=r"boundary\(\) needs a single-posture 2-D result"):
        res3.boundary()


def test_ellipsoids_from_data_matches_and_takes_per_posture_c_comp():
    arm, q = paper_arm(), paper_sweep(9)
    data = arm.posture_data(q)
    c = np.linspace(1.0, 1.4, 9)  # up to sqrt(2): inside the exact hexagon, so no ProtrusionWarning
    res = ellipsoids_from_data(data, case1(), "MFE", c_comp=c)
    for i in (0, 4, 8):
        one = ellipsoid_indices(arm, case1(), q[i], measure="MFE", c_comp=c[i])
        np.testing.assert_allclose(res.semi_axes[i], one.semi_axes, rtol=1e-12)
    np.testing.assert_array_equal(res.c_comp, c)


# -- validation of ellipsoid_indices / ellipsoids_from_data / output_maps -------------------------------------------


def test_ellipsoid_argument_validation():
    arm, q = paper_arm(), PAPER_POSTURE
    with pytest.raises(ValueDomainError, match=r"measure must be one of \['MFE', 'DME', 'IME'\], got 'FME'"):
        ellipsoid_indices(arm, case1(), q, measure="FME")
    with pytest.raises(ValueDomainError, match=r"measure must be one of \['MFE', 'DME', 'IME'\], got 'mfe'"):
        ellipsoids_from_data(arm.posture_data(q), case1(), "mfe")
    with pytest.raises(ValueDomainError, match="measure must be one of"):
        output_maps(arm.posture_data(q), case1(), "velocity")
    with pytest.raises(ShapeError, match=r"alignment must have 2 rows \(one per joint of the arm\), got 3"):
        ellipsoid_indices(arm, Actuation.conventional([1.0, 1.0, 1.0]), q, measure="MFE")
    with pytest.raises(ShapeError, match=r"q must have shape \(N, 2\) or \(2,\)"):
        ellipsoid_indices(arm, case1(), [0.1, 0.2, 0.3], measure="MFE")
    for measure in ("MFE", "DME"):
        msg = f"payload_mass is only used by the IME, got payload_mass=0.5 for {measure}"
        with pytest.raises(ValueDomainError, match=msg):
            ellipsoid_indices(arm, case1(), q, measure=measure, payload_mass=0.5)
    with pytest.raises(ValueDomainError, match=r"the IME needs payload_mass \(the mass of the held object, kg\)"):
        ellipsoid_indices(arm, case1(), q, measure="IME")
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueDomainError, match="payload_mass must be a positive finite mass in kg, got"):
            ellipsoid_indices(arm, case1(), q, measure="IME", payload_mass=bad)
    full = PinocchioArm.from_urdf(DATA / "planar2.urdf", "tip", task="full", gravity=[0.0, 0.0, 0.0])
    with pytest.raises(ValueDomainError, match="the IME with a point-mass payload needs a translational task"):
        ellipsoid_indices(full, case1(), q, measure="IME", payload_mass=0.5)
    with pytest.raises(ValueDomainError, match=r"the MFE is static: qdot must be zero or None"):
        ellipsoid_indices(arm, case1(), q, measure="MFE", qdot=[0.0, 1.0])
    res = ellipsoid_indices(arm, case1(), q, measure="MFE", qdot=[0.0, 0.0])  # zero velocity is at rest
    assert np.isfinite(res.w_v)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueDomainError, match="c_comp must be a positive number, got"):
            ellipsoid_indices(arm, case1(), q, measure="DME", c_comp=bad)
    with pytest.raises(ValueDomainError, match="c_comp must be a positive number"):
        ellipsoids_from_data(arm.posture_data(paper_sweep(3)), case1(), "MFE", c_comp=[1.0, 0.0, 1.0])
    with pytest.raises(ValueDomainError, match=r"qdot must be finite"):
        ellipsoid_indices(arm, case1(), q, measure="DME", qdot=[np.nan, 0.0])


# -- the closed-form 2-D path against batched SVDs written here ------------------------------------------------------


def _svd_reference(kind, G, bias, J, B1, tau_c):
    """(center, axes, base, r0) at c_comp = 1 by numpy SVD and least squares, one posture at a time."""
    N, k = J.shape[0], J.shape[1]
    center, axes, base, r0 = np.zeros((N, k)), np.zeros((N, k, k)), np.zeros((N, k)), np.zeros(N)
    for i in range(N):
        if kind == "preimage":
            K = B1 @ J[i].T
            _, s, Vh = np.linalg.svd(K)
            base[i], axes[i] = 1.0 / s, Vh.T
            rhs = B1 @ (tau_c - bias[i])
            center[i] = np.linalg.lstsq(K, rhs, rcond=None)[0]
            r0[i] = np.sum((K @ center[i] - rhs) ** 2)
        else:
            U, s, _ = np.linalg.svd(G[i] @ np.linalg.pinv(B1), full_matrices=False)
            base[i], axes[i] = s[::-1], U[:, ::-1]
            center[i] = bias[i] + G[i] @ tau_c
    return center, axes, base, r0


@pytest.mark.parametrize("measure", ["MFE", "DME"])
@pytest.mark.parametrize("limits, column", [((1e-6, 1.0, 1e6), (1.0, 1.0)), ((1.0, 1.0, 1.0), (1.0, 1.0 + 1e-8)),
                                            ((1e-9, 1.0, 1e9), (1.0, 1.0))])
def test_ellipsoid_indices_keep_their_digits_for_ill_conditioned_limits_and_columns(measure, limits, column):
    """The 2-D closed form formed B^T B and factored it by an eigendecomposition, squaring the condition number:
    limits 1e-9 and 1e9 gave w_v = inf and a DME of zeros, nearly parallel columns w_v 3x off, all without a word.
    Reference: numpy's SVD of the definitions, B = L^-1 A^+ (MFE: 1 / sigma(B J^T); DME: sigma(J M^-1 B^+))."""
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    A = np.array([[1.0, column[0], 0.5], [0.0, column[1], 0.5]]) if column[1] != 1.0 else \
        np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    L = np.array(limits)
    q = np.array([[0.5, 1.0], [0.3, 2.0]])
    res = ellipsoid_indices(arm, Actuation(A, L), q, measure=measure, check_fidelity=False)
    B = np.linalg.pinv(A) / L[:, None]
    for i, qi in enumerate(q):
        J, M = arm.jacobian(qi), arm.mass_matrix(qi)
        if measure == "MFE":
            axes = 1.0 / np.linalg.svd(B @ J.T, compute_uv=False)
        else:
            axes = np.linalg.svd(J @ np.linalg.solve(M, np.linalg.pinv(B)), compute_uv=False)
        np.testing.assert_allclose([res.w_v[i], res.w_m[i], res.w_r[i]],
                                   [axes.prod(), axes.min(), axes.min() / axes.max()], rtol=1e-6)


@pytest.mark.parametrize("measure", ["MFE", "DME", "IME"])
@pytest.mark.parametrize("n", [2, 3])
def test_closed_form_2d_geometry_matches_svd(measure, n):
    from manipulability import _gram2

    lengths, masses = ([1.0, 1.0], [1.0, 0.5]) if n == 2 else ([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])
    arm = PlanarArm(lengths, masses, gravity=G0)
    A = np.hstack([np.eye(n), np.eye(n, n - 1) + np.eye(n, n - 1, -1)])
    m = A.shape[1]
    act = Actuation(A, (-np.linspace(20.0, 40.0, m), np.linspace(30.0, 50.0, m)))  # strong enough to hold the arm
    rng = np.random.default_rng(n)
    q = np.vstack([_postures(n, 40, seed=n), [[0.3] + [1e-3] * (n - 1)]])  # plus one nearly stretched posture
    qd = None if measure == "MFE" else rng.normal(size=q.shape)
    data = arm.posture_data(q, qd)
    B1 = act.torque_ellipsoid_factor(1.0)
    tau_c = act.alignment @ act.centre
    kind, G, bias = output_maps(data, act, measure, _mp(measure))
    center, axes, base, r0 = _gram2.geometry_k2(kind, G, bias, data.J, B1, tau_c)
    cond = _gram2.condition_k2(data.J)
    c_ref, ax_ref, b_ref, r_ref = _svd_reference(kind, G, bias, data.J, B1, tau_c)
    np.testing.assert_allclose(base, b_ref, rtol=1e-9)
    np.testing.assert_allclose(center, c_ref, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(r0, r_ref, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.einsum("nki,nki->ni", axes, ax_ref)), 1.0, atol=1e-9)
    s = np.linalg.svd(data.J, compute_uv=False)
    np.testing.assert_allclose(cond, s[:, 0] / s[:, -1], rtol=1e-9)
    # shapes from axes and squared semi-axes agree with the general einsum
    a2 = base**2
    np.testing.assert_allclose(_gram2.shape_k2(axes, a2), np.einsum("nij,nj,nkj->nik", axes, a2, axes), rtol=1e-12,
                               atol=1e-15 * a2.max())


@pytest.mark.parametrize("theta2", [0.0, np.pi, 2 * np.pi])
def test_at_a_posture_singular_to_rounding_the_lost_semi_axis_is_its_limit(theta2):
    """At a stretched or folded arm the semi-axis along the lost direction was rounding noise (MFE w_v 4.5e15 at 0,
    inf at 2 pi, 1.8e16 at pi, with a ProtrusionWarning for a straight 3-link arm); it is now its limit: the MFE
    unbounded there (w_v = inf, w_r = 0), the DME flat (w_v = w_m = 0). The other semi-axis is the limit of nearby
    postures (theta2 + 1e-7, condition about 1e7, computed as usual)."""
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    act = Actuation(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]), np.array([2, 2, 2]) / 3)
    q = np.array([[0.5, theta2], [0.5, theta2 + 1e-7]])
    with warnings.catch_warnings():
        warnings.simplefilter("error", ProtrusionWarning)
        mfe = ellipsoid_indices(arm, act, q, measure="MFE")
        dme = ellipsoid_indices(arm, act, q, measure="DME")
    assert mfe.w_v[0] == np.inf and mfe.w_r[0] == 0.0 and np.isfinite(mfe.w_v[1])
    np.testing.assert_allclose(mfe.w_m[0], mfe.w_m[1], rtol=1e-5)
    assert dme.w_v[0] == 0.0 and dme.w_m[0] == 0.0 and dme.w_r[0] == 0.0 and dme.w_v[1] > 0
    np.testing.assert_allclose(dme.semi_axes[0, 1], dme.semi_axes[1, 1], rtol=1e-5)
    three = PlanarArm([0.5, 0.4, 0.3], [2.0, 1.5, 0.8])
    A3 = np.hstack([np.eye(3), [[1.0], [1.0], [0.0]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error", ProtrusionWarning)
        straight = ellipsoid_indices(three, Actuation(A3, np.ones(4)), [0.3, theta2, 0.0], measure="MFE")
    assert straight.w_v == np.inf


@pytest.mark.parametrize("s", [1e-4, 1e-8, 1e-12, 1e-20])
def test_dme_of_a_limit_far_below_the_others_keeps_its_digits(s):
    """The image ellipsoids took B1^+ from the SVD of B1 = L^-1 A^+, whose huge row (a limit s of the others) ate the
    small singular values: DME w_m was 7.4e-5 off at s = 1e-12 and 1.2e-56 for 1.57e-20 at s = 1e-20 (an independent
    verifier). Reference here: the semi-axes 1 / sigma(L^-1 A^+ M J^-1) in 80-digit decimal arithmetic."""
    from decimal import Decimal, getcontext

    from manipulability.paper import BIARTICULAR_ALIGNMENT, paper_arm

    getcontext().prec = 80
    arm, q = paper_arm(), np.array([0.3, 1.0])
    data = arm.posture_data(q[None, :])

    def dec(a):
        return [[Decimal(float(x)) for x in row] for row in np.atleast_2d(a)]

    def mul(a, b):
        return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))] for i in range(len(a))]

    def tr(a):
        return [list(r) for r in zip(*a)]

    def inv2(a):
        det = a[0][0] * a[1][1] - a[0][1] * a[1][0]
        return [[a[1][1] / det, -a[0][1] / det], [-a[1][0] / det, a[0][0] / det]]

    A = dec(BIARTICULAR_ALIGNMENT)
    Linv = [[Decimal(1) / Decimal(x) if i == j else Decimal(0) for j, x in enumerate([s, 1.0, 1.0])]
            for i in range(3)]
    K = mul(mul(Linv, mul(tr(A), inv2(mul(A, tr(A))))), mul(dec(data.M[0]), inv2(dec(data.J[0]))))
    G = mul(tr(K), K)
    t, det = G[0][0] + G[1][1], G[0][0] * G[1][1] - G[0][1] * G[1][0]
    big = (t + (t * t - 4 * det).sqrt()) / 2
    semi = sorted([float(1 / big.sqrt()), float(1 / (det / big).sqrt())])
    res = ellipsoid_indices(arm, Actuation(BIARTICULAR_ALIGNMENT, np.array([s, 1.0, 1.0])), q, measure="DME")
    np.testing.assert_allclose([float(res.w_m), float(res.w_v)], [semi[0], semi[0] * semi[1]], rtol=1e-12)
