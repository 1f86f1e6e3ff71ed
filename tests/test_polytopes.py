"""Exact capability polytopes against brute force: hulls of all actuator-box corner images (square arms, and the
DME / IME of redundant arms), basic-solution enumeration and LP support queries (the MFE of redundant arms).
Tolerance: 1e-9 relative to the size of the set, for vertices, halfspaces, volume, inradius and circumradius."""

from __future__ import annotations

import numpy as np
import pytest

from manipulability import Actuation, PlanarArm
from manipulability.ellipsoids import output_maps
from manipulability.errors import ShapeError, SingularPostureError, ValueDomainError
from manipulability.paper import BIARTICULAR_ALIGNMENT, PAPER_POSTURE, case1, case2, conventional, paper_arm
from manipulability.polytopes import (
    Polytope,
    PolytopeBatch,
    capability_halfspaces,
    capability_polytope,
    polytopes_from_data,
    preimage_halfspaces,
    unit_ball_volume,
    zonotope_facet_normals,
)
from references import (
    PAIRED_ALIGNMENT,
    THREE_LINK_ALIGNMENT,
    HullRef,
    corner_images,
    hausdorff,
    lp_support,
    match_rows,
    nine_actuators,
    preimage_basic_points,
    pull_only,
    sample_3dof,
    sample_6dof,
    three_link,
)

TOL = 1e-9


def _mp(measure):
    return 0.5 if measure == "IME" else None


def _check_against_hull(P: Polytope, ref: HullRef, what: str):
    scale = max(1.0, float(np.max(np.abs(ref.vertices))))
    assert len(P.vertices) == len(ref.vertices), what
    assert hausdorff(P.vertices, ref.vertices) <= TOL * scale, what
    assert P.halfspaces.shape == ref.halfspaces.shape, what
    assert match_rows(P.halfspaces, ref.halfspaces) <= TOL * scale, what
    np.testing.assert_allclose(np.linalg.norm(P.halfspaces[:, :-1], axis=1), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(P.volume, ref.volume, rtol=TOL, err_msg=what)
    np.testing.assert_allclose(P.inradius, ref.inradius(P.operating_point), rtol=0, atol=TOL * scale, err_msg=what)
    np.testing.assert_allclose(P.circumradius, ref.circumradius(P.operating_point), rtol=TOL, err_msg=what)


# -- square arms: hull of every box-corner image --------------------------------------------------------------------

SQUARE_CASES = [
    ("paper arm, case 1", paper_arm, case1, [0.52, 1.05]),
    ("paper arm, case 2", paper_arm, case2, [0.3, 2.0]),
    ("paper arm, conventional", paper_arm, conventional, [1.0, 0.4]),
    ("paper arm under gravity, case 2", lambda: paper_arm(gravity=9.81), case2, [0.52, 1.05]),
    ("paper arm, pull-only biarticular", paper_arm, lambda: pull_only(BIARTICULAR_ALIGNMENT, [1.0, 1.0, 1.0]),
     [0.52, 1.05]),
    ("paper arm, pull-only antagonist pairs", paper_arm,
     lambda: pull_only(PAIRED_ALIGNMENT, [1.0, 0.8, 0.9, 0.7, 0.6, 0.5]), [0.52, 1.05]),
    ("3-dof spatial arm, 5 actuators", sample_3dof,
     lambda: Actuation(np.array([[1, 0, 0, 0.5, 0.0], [0, 1, 0, 1.0, 0.7], [0, 0, 1, 0.0, 0.9]]),
                       [1.0, 1.5, 0.8, 0.6, 0.7]), [0.3, 0.5, 0.9]),
    ("3-dof spatial arm, pull-only", sample_3dof,
     lambda: pull_only(np.array([[1, -1, 0, 0, 0, 0, 0.5], [0, 0, 1, -1, 0, 0, 1.0], [0, 0, 0, 0, 1, -1, 0.8]]),
                       [1.0, 0.9, 1.2, 1.1, 0.8, 0.7, 0.6]), [0.3, 0.5, 0.9]),
]


@pytest.mark.parametrize("label,make_arm,make_act,q", SQUARE_CASES, ids=[c[0] for c in SQUARE_CASES])
@pytest.mark.parametrize("measure", ["MFE", "DME", "IME"])
@pytest.mark.parametrize("method", ["fast", "general"])
def test_square_arms_equal_the_hull_of_box_corner_images(label, make_arm, make_act, q, measure, method):
    arm, act = make_arm(), make_act()
    q = np.asarray(q, dtype=float)
    P = capability_polytope(arm, act, q, measure=measure, payload_mass=_mp(measure), method=method)
    kind, G, bias = output_maps(arm.posture_data(q[None]), act, measure, _mp(measure))
    ref = HullRef(corner_images(kind, G, bias, act))
    _check_against_hull(P, ref, f"{label}, {measure}, {method}")
    # the actuator torques realise each vertex and stay in the box
    u = P.actuator_torques
    assert np.all(u >= act.lower - 1e-12) and np.all(u <= act.upper + 1e-12)
    tau = u @ act.alignment.T
    out = tau @ G[0].T + bias[0] if kind == "image" else np.linalg.solve(G[0], (tau - bias[0]).T).T
    np.testing.assert_allclose(out, P.vertices, rtol=0, atol=TOL * max(1.0, float(np.max(np.abs(P.vertices)))))


def test_pull_only_without_antagonists_puts_the_operating_point_on_a_vertex():
    """Muscles that only pull, one per direction of torque: zero tip force is a vertex, so the inradius is 0."""
    act = pull_only(BIARTICULAR_ALIGNMENT, [1.0, 1.0, 1.0])
    P = capability_polytope(paper_arm(), act, PAPER_POSTURE, measure="MFE")
    assert P.inradius == 0.0
    assert np.min(np.linalg.norm(P.vertices, axis=1)) < 1e-12
    paired = capability_polytope(paper_arm(), pull_only(PAIRED_ALIGNMENT, np.ones(6)), PAPER_POSTURE, measure="MFE")
    assert paired.inradius > 0.1


def test_gravity_shifts_the_force_polytope_by_the_gravity_torque():
    """Under gravity the MFE set is the gravity-free set shifted by -J^-T G(q); the DME by -J M^-1 G(q)."""
    q = np.array([0.52, 1.05])
    flat = capability_polytope(paper_arm(), case2(), q, measure="MFE")
    vert = capability_polytope(paper_arm(gravity=9.81), case2(), q, measure="MFE")
    data = paper_arm(gravity=9.81).posture_data(q[None])
    shift = -np.linalg.solve(data.J[0].T, data.gravity[0])
    assert hausdorff(flat.vertices + shift, vert.vertices) < 1e-12
    np.testing.assert_allclose(vert.operating_point, 0.0)
    np.testing.assert_allclose(vert.center, shift, atol=1e-12)
    # the operating point of the DME is the drift at zero torque
    d = capability_polytope(paper_arm(gravity=9.81), case2(), q, measure="DME")
    _, G, bias = output_maps(data, case2(), "DME")
    np.testing.assert_allclose(d.operating_point, bias[0], atol=1e-12)


def test_velocity_bias_of_the_dme_moves_the_operating_point():
    arm, q, qd = paper_arm(), np.array([0.5, 1.2]), np.array([2.0, -1.0])
    P = capability_polytope(arm, case1(), q, measure="DME", qdot=qd)
    P0 = capability_polytope(arm, case1(), q, measure="DME")
    _, _, bias = output_maps(arm.posture_data(q[None], qd[None]), case1(), "DME")
    assert hausdorff(P0.vertices + bias[0], P.vertices) < 1e-12
    np.testing.assert_allclose(P.operating_point, bias[0])


# -- redundant arms -----------------------------------------------------------------------------------------------

REDUNDANT = [
    ("3-link planar, 6 actuators", three_link, lambda: Actuation(THREE_LINK_ALIGNMENT, [1.0, 0.8, 0.6, 0.7, 0.5, 0.4]),
     [0.4, 0.9, 0.7]),
    ("3-link planar, pull-only", three_link,
     lambda: pull_only(np.hstack([THREE_LINK_ALIGNMENT, -THREE_LINK_ALIGNMENT[:, :3]]),
                       [1.0, 0.8, 0.6, 0.7, 0.5, 0.4, 0.9, 0.8, 0.7]), [0.4, 0.9, 0.7]),
    ("6-dof, 9 actuators", sample_6dof, lambda: Actuation(nine_actuators(), [1.0, 1.5, 0.8, 1.2, 0.6, 0.9, 0.7, 0.5,
                                                                               0.8]), [0.2, -0.5, 0.7, 1.0, -0.3, 0.4]),
    ("6-dof under gravity, 9 actuators", lambda: sample_6dof(gravity=(0.0, 0.0, -9.81)),
     lambda: Actuation(nine_actuators(), 60.0 * np.array([1.0, 1.5, 0.8, 1.2, 0.6, 0.9, 0.7, 0.5, 0.8])),
     [0.2, -0.5, 0.7, 1.0, -0.3, 0.4]),
]


@pytest.mark.parametrize("label,make_arm,make_act,q", REDUNDANT, ids=[c[0] for c in REDUNDANT])
def test_redundant_mfe_equals_basic_solution_enumeration_and_lp_supports(label, make_arm, make_act, q):
    arm, act = make_arm(), make_act()
    q = np.asarray(q, dtype=float)
    P = capability_polytope(arm, act, q, measure="MFE")
    data = arm.posture_data(q[None])
    JT, grav = data.J[0].T, data.gravity[0]
    ref = HullRef(preimage_basic_points(JT, act.alignment, act.lower, act.upper, grav))
    _check_against_hull(P, ref, label)
    rng = np.random.default_rng(11)
    scale = float(np.max(np.abs(P.vertices)))
    for d in rng.normal(size=(6, P.task_dim)):
        d /= np.linalg.norm(d)
        np.testing.assert_allclose(P.support(d), lp_support(JT, act.alignment, act.lower, act.upper, grav, d),
                                   rtol=0, atol=TOL * scale)
    u = P.actuator_torques
    assert np.all(u >= act.lower - 1e-9) and np.all(u <= act.upper + 1e-9)
    np.testing.assert_allclose(act.alignment @ u.T, JT @ P.vertices.T + grav[:, None], atol=1e-8 * scale)


@pytest.mark.parametrize("label,make_arm,make_act,q", REDUNDANT, ids=[c[0] for c in REDUNDANT])
@pytest.mark.parametrize("measure", ["DME", "IME"])
def test_redundant_dme_ime_equal_the_hull_of_box_corner_images(label, make_arm, make_act, q, measure):
    arm, act = make_arm(), make_act()
    q = np.asarray(q, dtype=float)
    kind, G, bias = output_maps(arm.posture_data(q[None]), act, measure, _mp(measure))
    ref = HullRef(corner_images(kind, G, bias, act))
    for method in ("fast", "general"):
        P = capability_polytope(arm, act, q, measure=measure, payload_mass=_mp(measure), method=method)
        _check_against_hull(P, ref, f"{label}, {measure}, {method}")


# -- fast path against the general path over batches ------------------------------------------------------------


@pytest.mark.parametrize("measure", ["MFE", "DME", "IME"])
def test_fast_and_general_paths_agree_over_a_batch(measure):
    rng = np.random.default_rng(5)
    for arm, act, Q in (
        (paper_arm(), case2(), rng.uniform(0.2, 2.9, (12, 2))),
        (sample_3dof(), Actuation(np.array([[1, 0, 0, 0.5], [0, 1, 0, 1.0], [0, 0, 1, 0.7]]), [1.0, 1.5, 0.8, 0.6]),
         rng.uniform(-1.0, 1.0, (6, 3))),
    ):
        a = capability_polytope(arm, act, Q, measure=measure, payload_mass=_mp(measure), method="fast")
        b = capability_polytope(arm, act, Q, measure=measure, payload_mass=_mp(measure), method="general")
        np.testing.assert_allclose(a.volume, b.volume, rtol=TOL)
        np.testing.assert_allclose(a.inradius, b.inradius, rtol=TOL, atol=1e-12)
        np.testing.assert_allclose(a.circumradius, b.circumradius, rtol=TOL)
        for i in (0, len(Q) - 1):
            assert hausdorff(a[i].vertices, b[i].vertices) < TOL * a.circumradius[i]
            assert match_rows(a[i].halfspaces, b[i].halfspaces) < TOL * a.circumradius[i]


def test_coplanar_generators_in_3d_are_handled_by_the_fast_path():
    """Mono-articular 1 and 2 and a bi-articular 1+2 actuator: three coplanar torque generators in 3-D."""
    arm, q = sample_3dof(), np.array([0.3, 0.5, 0.9])
    A = np.array([[1, 0, 0, 1.0], [0, 1, 0, 1.0], [0, 0, 1, 0.0]])
    act = Actuation(A, [1.0, 0.7, 0.9, 0.8])
    kind, G, bias = output_maps(arm.posture_data(q[None]), act, "DME", None)
    ref = HullRef(corner_images(kind, G, bias, act))
    for method in ("fast", "general"):
        _check_against_hull(capability_polytope(arm, act, q, measure="DME", method=method), ref, method)


def test_zonotope_volume_formula_and_indices():
    """Area of the case-1 torque hexagon (A = the paper's alignment, J = I): 4 sum |det| = 4 * 3 * (2/3)^2."""
    act = case1()
    P = capability_polytope(paper_arm(), act, PAPER_POSTURE, measure="MFE")
    J = paper_arm().jacobian(PAPER_POSTURE)
    np.testing.assert_allclose(P.volume, 4 * 3 * (2 / 3) ** 2 / abs(np.linalg.det(J)), rtol=1e-12)
    w_v, w_m, w_r = P.indices()
    np.testing.assert_allclose(w_v, P.volume / np.pi)
    assert w_m == P.inradius
    np.testing.assert_allclose(w_r, P.inradius / P.circumradius)
    np.testing.assert_allclose(unit_ball_volume(3), 4 * np.pi / 3)


def test_batch_container_indexes_iterates_and_matches_single_postures():
    Q = np.array([[0.3, 1.0], [0.6, 2.0], [1.0, 0.5]])
    batch = capability_polytope(paper_arm(), case2(), Q, measure="DME")
    assert isinstance(batch, PolytopeBatch) and len(batch) == 3
    assert batch.volume.shape == batch.inradius.shape == batch.circumradius.shape == (3,)
    for i, P in enumerate(batch):
        one = capability_polytope(paper_arm(), case2(), Q[i], measure="DME")
        assert isinstance(one, Polytope)
        np.testing.assert_allclose(one.vertices, P.vertices)
        np.testing.assert_allclose(one.volume, batch.volume[i])
    assert batch[-1] is batch[2]
    with pytest.raises(IndexError, match="posture index 3 out of range for a batch of 3"):
        batch[3]
    ind = batch.indices()
    np.testing.assert_allclose(ind.w_v, batch.volume / np.pi)


def test_support_and_contains():
    P = capability_polytope(paper_arm(), case1(), PAPER_POSTURE, measure="MFE")
    d = np.array([0.3, -0.8])
    d /= np.linalg.norm(d)
    np.testing.assert_allclose(P.support(d), np.max(P.vertices @ d))
    np.testing.assert_allclose(P.support(3 * d), P.support(d))  # directions are normalised
    assert P.contains(P.vertices).all()
    assert P.contains(np.zeros(2)).all()
    assert not P.contains(P.vertices * 1.001).any()
    with pytest.raises(ShapeError, match="points must have 2 columns"):
        P.contains(np.zeros((1, 3)))
    with pytest.raises(ShapeError, match="direction must have 2 entries"):
        P.support([1.0, 0.0, 0.0])


def test_facet_normals_and_halfspace_functions():
    g = np.array([[1.0, 0.0, 1.0, 2.0], [0.0, 1.0, 1.0, 2.0], [0.0, 0.0, 0.0, 1.0]])
    nu, valid, subsets = zonotope_facet_normals(g)
    assert subsets.shape == (6, 2) and nu.shape == (6, 3)
    # generators 0, 1, 2 are coplanar: the pairs (0, 1), (0, 2), (1, 2) all give the normal +-e_z
    for pair in ((0, 1), (0, 2), (1, 2)):
        row = [tuple(s) for s in subsets].index(pair)
        assert valid[row] and abs(abs(nu[row, 2]) - 1.0) < 1e-12
    assert valid.all()
    np.testing.assert_allclose(np.linalg.norm(nu, axis=1), 1.0)
    for row, (i, j) in enumerate(subsets):  # each normal is orthogonal to its own generators
        np.testing.assert_allclose(nu[row] @ g[:, [i, j]], 0.0, atol=1e-14)
    par = np.array([[1.0, 2.0], [1.0, 2.0], [0.0, 0.0]])  # parallel pair
    _, v2, _ = zonotope_facet_normals(par)
    assert not v2.any()
    # preimage halfspaces of a square arm equal the zonotope halfspaces of J^-T Z
    data = paper_arm().posture_data(PAPER_POSTURE[None])
    hs = capability_halfspaces(data, case2(), "MFE")
    P = capability_polytope(paper_arm(), case2(), PAPER_POSTURE, measure="MFE")
    assert match_rows(hs.at(0), P.halfspaces) < 1e-12
    hp = preimage_halfspaces(data.J.transpose(0, 2, 1), np.zeros((1, 2)), case2().alignment * case2().half_range)
    assert match_rows(hp.at(0), P.halfspaces) < 1e-12


def test_a_nearly_singular_force_set_is_refused_saying_how_thin_it_is():
    """1e-10 rad from stretched the force set is finite but about 1e-11 as wide as long: it is refused as flat to
    working precision, with its thinness (the singular values of its generators J^-T A L, computed here by numpy)."""
    arm, act, q = paper_arm(), case2(), np.array([0.3, 1e-10])
    J = arm.jacobian(q[None])[0]
    s = np.linalg.svd(np.linalg.solve(J.T, act.alignment @ np.diag(act.half_range)), compute_uv=False)
    with pytest.raises(SingularPostureError, match=rf"to working precision: it is {s[-1] / s[0]:.1e} times as wide"):
        capability_polytope(arm, act, q, measure="MFE")[0]


def test_singular_postures():
    """At theta2 = 0 the arm is stretched: the force set is unbounded, the acceleration set flat."""
    q = np.array([[0.5, 0.0], [0.5, 1.0]])
    mfe = capability_polytope(paper_arm(), case1(), q, measure="MFE")
    assert np.isinf(mfe.volume[0]) and np.isinf(mfe.circumradius[0]) and mfe.inradius[0] > 0
    assert mfe.indices().w_r[0] == 0.0
    with pytest.raises(SingularPostureError, match="unbounded at posture 0"):
        mfe[0]
    dme = capability_polytope(paper_arm(), case1(), q, measure="DME")
    assert dme.volume[0] < 1e-12 and dme.inradius[0] == 0.0
    with pytest.raises(SingularPostureError, match="flat at posture 0"):
        dme[0]
    general = capability_polytope(paper_arm(), case1(), q, measure="DME", method="general")
    assert general.volume[0] == 0.0 and general.inradius[0] == 0.0
    np.testing.assert_allclose(general.volume[1], dme.volume[1], rtol=1e-9)


def test_from_halfspaces_builds_the_same_polytope():
    P = capability_polytope(sample_3dof(), case_like_3(), np.array([0.3, 0.5, 0.9]), measure="DME")
    Q = Polytope.from_halfspaces(np.vstack([P.halfspaces, 2.0 * P.halfspaces]), measure="DME",
                                 operating_point=P.operating_point)
    assert hausdorff(P.vertices, Q.vertices) < 1e-9 * P.circumradius
    np.testing.assert_allclose(Q.volume, P.volume, rtol=1e-9)
    np.testing.assert_allclose(Q.inradius, P.inradius, rtol=1e-9)
    assert len(Q.facets()) == len(P.halfspaces)
    with pytest.raises(ValueDomainError, match="no actuator torques"):
        Q.actuator_torques
    with pytest.raises(ValueDomainError, match="do not enclose a full-dimensional set"):
        Polytope.from_halfspaces([[1.0, 0.0, -1.0], [-1.0, 0.0, -1.0], [0.0, 1.0, 1.0], [0.0, -1.0, 1.0]],
                                 measure="x", operating_point=[0.0, 0.0])


def case_like_3() -> Actuation:
    return Actuation(np.array([[1, 0, 0, 0.5], [0, 1, 0, 1.0], [0, 0, 1, 0.7]]), [1.0, 1.5, 0.8, 0.6])


def test_argument_validation():
    arm, q = paper_arm(), PAPER_POSTURE
    with pytest.raises(ValueDomainError, match=r"measure must be one of \['MFE', 'DME', 'IME', 'velocity'\], got 'FME'"):
        capability_polytope(arm, case1(), q, measure="FME")
    with pytest.raises(ValueDomainError, match=r"method must be one of \['auto', 'fast', 'general'\], got 'quick'"):
        capability_polytope(arm, case1(), q, measure="MFE", method="quick")
    with pytest.raises(ShapeError, match=r"alignment must have 2 rows \(one per joint of the arm\), got 3"):
        capability_polytope(arm, Actuation.conventional([1.0, 1.0, 1.0]), q, measure="MFE")
    with pytest.raises(ValueDomainError, match="the IME needs payload_mass"):
        capability_polytope(arm, case1(), q, measure="IME")
    with pytest.raises(ValueDomainError, match="payload_mass is only used by the IME"):
        capability_polytope(arm, case1(), q, measure="DME", payload_mass=1.0)
    with pytest.raises(ValueDomainError, match="payload_mass is only used by the IME"):
        capability_polytope(arm, case1(), q, measure="velocity", payload_mass=1.0)
    with pytest.raises(ValueDomainError, match="needs actuation.speed_limits"):
        capability_polytope(arm, case1(), q, measure="velocity")
    with pytest.raises(ValueDomainError, match="the MFE is static"):
        capability_polytope(arm, case1(), q, measure="MFE", qdot=[1.0, 0.0])
    with pytest.raises(ShapeError, match=r"q must have shape \(N, 2\) or \(2,\)"):
        capability_polytope(arm, case1(), [0.1, 0.2, 0.3], measure="MFE")
    data = three_link().posture_data(np.array([[0.4, 0.9, 0.7]]))
    with pytest.raises(ValueDomainError, match="method='fast' needs a zonotope"):
        polytopes_from_data(data, Actuation(THREE_LINK_ALIGNMENT, np.ones(6)), "MFE", method="fast")


def test_redundant_mfe_that_cannot_hold_itself_is_an_error():
    arm = sample_6dof(gravity=(0.0, 0.0, -9.81))
    act = Actuation(nine_actuators(), 0.01 * np.ones(9))
    with pytest.raises(ValueDomainError, match="set is empty (or flat )?at posture 0: the actuators cannot hold"):
        capability_polytope(arm, act, np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4]), measure="MFE")


def test_redundant_mfe_that_is_flat_has_no_volume():
    """A vanishing shoulder actuator (as an optimum may leave one) flattens a redundant arm's force set: the batch
    reports volume and inradius 0, as for a flat zonotope, and the Polytope itself is a SingularPostureError."""
    from manipulability.polytopes import polytopes_from_data

    arm = three_link()
    act = Actuation(np.column_stack([np.eye(3), [0.0, 1.0, 1.0]]), [1e-13, 1.0, 1.0, 1.0])
    batch = polytopes_from_data(arm.posture_data(np.array([[0.3, 1.0, 0.8], [0.1, 1.4, 1.1]])), act, "MFE")
    np.testing.assert_array_equal(batch.volume, 0.0)
    np.testing.assert_array_equal(batch.inradius, 0.0)
    with pytest.raises(SingularPostureError, match="flat at posture 0"):
        batch[0]


def test_planar_arm_rejects_nothing_it_should_accept():
    """A 2-link arm with an alignment whose columns include a zero-range (failed) actuator still works."""
    act = case2().with_failed("elbow")
    P = capability_polytope(PlanarArm([1.0, 1.0], [1.0, 0.5]), act, PAPER_POSTURE, measure="MFE")
    kind, G, bias = output_maps(paper_arm().posture_data(PAPER_POSTURE[None]), act, "MFE", None)
    _check_against_hull(P, HullRef(corner_images(kind, G, bias, act)), "failed elbow actuator")
    assert np.all(P.actuator_torques[:, 1] == 0.0)


@pytest.mark.parametrize("columns", [
    [[1.0, 0.0], [-2.0, 0.0], [0.0, 1.0]],  # horizontal generators, one pointing at angle pi
    [[1.0, -1e-17], [0.0, 1.0], [-1.0, 1.0]],  # a generator just below the horizontal
    [[1.0, 1.0], [2.0, 2.0], [-1.0, -1.0], [0.0, 1.0]],  # parallel and antiparallel generators
    [[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [0.5, -0.3]],  # a zero generator
    [[0.0, 1.0], [0.0, -3.0], [1.0, 0.0], [-1.0, 0.0]],  # two pairs of antiparallel generators
])
def test_degenerate_2d_generators_on_the_fast_path(columns):
    """Synthetic posture data with J = M = I, so the DME set is the torque zonotope A diag(r) [-1, 1]^m itself."""
    from manipulability.arms.base import PostureData

    A = np.array(columns, dtype=float).T
    act = Actuation(A, np.linspace(0.5, 1.5, A.shape[1]))
    z = np.zeros((1, 2))
    data = PostureData(z, z, np.eye(2)[None], np.eye(2)[None], z, z, z, np.zeros(2))
    kind, G, bias = output_maps(data, act, "DME")
    ref = HullRef(corner_images(kind, G, bias, act))
    for method in ("fast", "general"):
        P = polytopes_from_data(data, act, "DME", method=method)[0]
        _check_against_hull(P, ref, f"{columns}, {method}")


@pytest.mark.parametrize("measure", ["MFE", "DME"])
def test_general_path_in_six_dimensions(measure):
    """The 6-D wrench / twist-acceleration task of the 6-dof arm (k = n = 6, 9 actuators): only the general path
    applies. References: the brute-force support over all 512 box-corner images in random directions, the zonotope
    volume 2^k sum |det| over 6-subsets of generators, and every vertex being a corner image. (qhull's hull of the
    corner images is not used here: in 6-D it also reports points inside faces as vertices.)"""
    import itertools

    arm = sample_6dof()
    arm6 = type(arm)(arm.model, "effector_body", task="full", gravity=[0.0, 0.0, 0.0])
    act = Actuation(nine_actuators(), np.linspace(0.5, 1.5, 9))
    q = np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4])
    P = capability_polytope(arm6, act, q, measure=measure)
    kind, G, bias = output_maps(arm6.posture_data(q[None]), act, measure, None)
    pts = corner_images(kind, G, bias, act)
    scale = float(np.max(np.abs(pts)))
    for d in np.random.default_rng(2).normal(size=(20, 6)):
        d /= np.linalg.norm(d)
        np.testing.assert_allclose(P.support(d), np.max(pts @ d), rtol=0, atol=TOL * scale)
    D = np.linalg.norm(P.vertices[:, None, :] - pts[None, :, :], axis=-1)
    assert np.max(D.min(axis=1)) < TOL * scale
    gen = (G[0] @ act.alignment * act.half_range) if kind == "image" else np.linalg.solve(G[0], act.alignment
                                                                                            * act.half_range)
    vol = 2**6 * sum(abs(np.linalg.det(gen[:, list(S)])) for S in itertools.combinations(range(9), 6))
    np.testing.assert_allclose(P.volume, vol, rtol=1e-9)
    slack = P.halfspaces[:, -1][None, :] - pts @ P.halfspaces[:, :-1].T
    assert slack.min() > -TOL * scale and np.all(slack.min(axis=0) < TOL * scale)  # valid and tight
    assert P.contains(pts).all()


@pytest.mark.parametrize("measure, payload", [("MFE", None), ("DME", None), ("IME", 0.5)])
def test_batch_vertex_chains_equal_corner_hulls(measure, payload):
    """The vectorised 2-D vertex chains of a batch are the hull vertices of all box-corner images (brute force),
    in counter-clockwise order, for symmetric and pull-only limits, with gravity and joint velocities."""
    from references import HullRef, corner_images, hausdorff, pull_only

    rng = np.random.default_rng(21)
    arm = PlanarArm([1.0, 0.7], [1.0, 0.5], gravity=9.81)
    A = np.array([[1.0, 0.0, 1.0, 0.4], [0.0, 1.0, 1.0, -0.8]])
    q = np.column_stack([rng.uniform(-1, 1, 8), rng.uniform(0.3, 2.8, 8)])
    qdot = None if measure == "MFE" else rng.normal(size=(8, 2))
    for act in (Actuation(A, [20.0, 15.0, 10.0, 5.0]), pull_only(A, np.array([20.0, 15.0, 10.0, 5.0]))):
        batch = capability_polytope(arm, act, q, measure=measure, payload_mass=payload, qdot=qdot)
        assert batch.vertex_chains.shape == (8, 2 * act.n_actuators, 2)
        kind, G, bias = output_maps(arm.posture_data(q, qdot), act, measure, payload)
        for i in range(8):
            ref = HullRef(corner_images(kind, G, bias, act, i))
            chain = batch.vertex_chains[i]
            size = np.max(np.linalg.norm(ref.vertices - ref.vertices.mean(axis=0), axis=1))
            assert hausdorff(chain, ref.vertices) <= 1e-9 * size
            d = chain - chain.mean(axis=0)
            turn = np.cross(d, np.roll(d, -1, axis=0))
            assert np.all(turn >= -1e-9 * size**2)  # counter-clockwise


def test_facets_of_a_sliver_facet_are_finite_and_ordered_around_it():
    """A 3-D facet row whose points on it are collinear with the first at their centroid (a sliver facet of a
    numerically built hull: an edge and its midpoint): its points come back finite, along the edge; the others
    ordered around their facet (each consecutive pair an edge of the square face)."""
    cube = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
    mid = np.array([[1.0, 1.0, 0.0]])  # the midpoint of the edge x = y = 1, listed first
    vertices = np.vstack([mid, cube])
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    halfspaces = np.array([[1, 0, 0, 1], [-1, 0, 0, 1], [0, 1, 0, 1], [0, -1, 0, 1], [0, 0, 1, 1], [0, 0, -1, 1],
                           [*n, np.sqrt(2.0)]], dtype=float)
    P = Polytope("MFE", vertices, halfspaces, np.zeros(3), np.zeros(3), 8.0, 1.0, np.sqrt(3.0))
    faces = P.facets()
    assert len(faces) == len(halfspaces) and all(np.isfinite(f).all() for f in faces)
    sliver = faces[-1]
    assert len(sliver) == 3 and np.allclose(sliver[:, :2], 1.0)
    assert sorted(sliver[:, 2]) == [-1.0, 0.0, 1.0] and sliver[1, 2] == 0.0  # along the edge, the midpoint between
    top = faces[4]  # z = 1: the square's corners in order, each step along one edge of length 2
    assert len(top) == 4 and all(np.isclose(np.linalg.norm(top[i] - top[i - 1]), 2.0) for i in range(4))
