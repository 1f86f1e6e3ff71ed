"""The maximum-volume inscribed ellipsoid (MVIE) and the ``"inscribed"`` / ``"mvie"`` c_comp policies.

References: closed forms (the MVIE of a box is the axis-aligned ellipse of its half-sides; of a triangle the Steiner
inellipse, area pi / (3 sqrt 3) of the triangle's), affine invariance, and the paper's sqrt(2) ellipses.
Tolerances: Clarabel is run to 1e-10 (gap and feasibility); shapes and indices agree to 1e-7.
"""

from __future__ import annotations

import numpy as np
import pytest

from manipulability import Actuation, PlanarArm, ellipsoid_indices
from manipulability.errors import ShapeError, ValueDomainError
from manipulability.fidelity import fidelity
from manipulability.inscribed import build_mvie_problem, max_volume_inscribed_ellipsoid, solve_mvie
from manipulability.paper import (
    BIARTICULAR_ALIGNMENT,
    PAPER_C_COMP,
    PAPER_POSTURE,
    case1,
    case2,
    paper_arm,
    paper_sweep,
)
from manipulability.polytopes import Polytope, capability_polytope
from references import nine_actuators, sample_6dof

MEASURES = [("MFE", None), ("DME", None), ("IME", 0.5)]


def _support(ell, normals):
    return normals @ ell.center + np.sqrt(np.einsum("fi,ij,fj->f", normals, ell.shape, normals))


def _assert_inside_and_touching(ell, P, rtol=1e-7):
    H = P.halfspaces
    gap = H[:, -1] - _support(ell, H[:, :-1])
    scale = P.circumradius
    assert np.all(gap >= -rtol * scale), gap.min()
    # the MVIE touches at least k + 1 facets (it could otherwise grow)
    assert np.count_nonzero(gap <= 1e-6 * scale) >= P.task_dim + 1


def _poly(H, op=None):
    H = np.asarray(H, dtype=float)
    return Polytope.from_halfspaces(H, measure="test", operating_point=np.zeros(H.shape[1] - 1) if op is None else op)


def test_mvie_of_a_box_and_of_a_triangle():
    box = _poly([[1, 0, 2.0], [-1, 0, 2.0], [0, 1, 0.5], [0, -1, 0.5]])
    e = max_volume_inscribed_ellipsoid(box)
    np.testing.assert_allclose(e.semi_axes, [0.5, 2.0], rtol=1e-8)
    np.testing.assert_allclose(e.center, 0.0, atol=1e-8)
    assert e.measure == "MVIE" and np.isnan(e.c_comp)
    tri = np.array([[0.0, 0.0], [3.0, 0.0], [1.0, 2.0]])
    rows = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        d = tri[b] - tri[a]
        n = np.array([d[1], -d[0]]) / np.linalg.norm(d)
        rows.append(np.append(n, n @ tri[a]))
    t = Polytope.from_halfspaces(np.array(rows), measure="test", operating_point=tri.mean(axis=0))
    e = max_volume_inscribed_ellipsoid(t)
    np.testing.assert_allclose(np.pi * e.w_v, t.volume * np.pi / (3 * np.sqrt(3)), rtol=1e-7)
    # the Steiner inellipse is centred at the centroid; log det is flat to second order in the centre, so an objective
    # solved to 1e-10 pins the centre only to about 1e-5 of the triangle's size
    np.testing.assert_allclose(e.center, tri.mean(axis=0), atol=3e-5)


def test_mvie_is_affine_equivariant():
    P = capability_polytope(paper_arm(), case2(), PAPER_POSTURE, measure="MFE")
    T = np.array([[2.0, 0.3], [-0.4, 0.7]])
    shift = np.array([0.5, -1.0])
    Ti = np.linalg.inv(T)
    # y = T x + shift: n.x <= b  <=>  (T^-T n).y <= b + (T^-T n).shift
    H = []
    for row in P.halfspaces:
        n = Ti.T @ row[:-1]
        H.append(np.append(n, row[-1] + n @ shift))
    Q = Polytope.from_halfspaces(np.array(H), measure="test", operating_point=shift)
    a, b = max_volume_inscribed_ellipsoid(P), max_volume_inscribed_ellipsoid(Q)
    np.testing.assert_allclose(b.shape, T @ a.shape @ T.T, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(b.center, T @ a.center + shift, atol=1e-7)


@pytest.mark.parametrize("measure,mp", MEASURES)
def test_mvie_of_case_1_is_the_paper_sqrt2_ellipse(measure, mp):
    Q = np.vstack([PAPER_POSTURE, paper_sweep(5)])
    batch = capability_polytope(paper_arm(), case1(), Q, measure=measure, payload_mass=mp)
    mvie = max_volume_inscribed_ellipsoid(batch)
    paper = ellipsoid_indices(paper_arm(), case1(), Q, measure=measure, c_comp=PAPER_C_COMP, payload_mass=mp)
    scale = np.max(np.abs(paper.shape), axis=(1, 2))[:, None, None]
    np.testing.assert_allclose(mvie.shape / scale, paper.shape / scale, rtol=0, atol=1e-7)
    np.testing.assert_allclose(mvie.w_v, paper.w_v, rtol=1e-7)
    np.testing.assert_allclose(mvie.w_m, paper.w_m, rtol=1e-7)


@pytest.mark.parametrize("measure,mp", MEASURES)
def test_mvie_of_case_2_is_larger_than_the_paper_ellipse_which_is_inside(measure, mp):
    P = capability_polytope(paper_arm(), case2(), PAPER_POSTURE, measure=measure, payload_mass=mp)
    mvie = max_volume_inscribed_ellipsoid(P)
    paper = ellipsoid_indices(paper_arm(), case2(), PAPER_POSTURE, measure=measure, c_comp=PAPER_C_COMP,
                              payload_mass=mp)
    assert mvie.w_v > 1.1 * paper.w_v  # 1.633 vs 1.414 in units of the case's area / pi, see the report
    np.testing.assert_allclose(mvie.w_v / paper.w_v, 1.632993 / 1.414214, rtol=1e-5)
    assert fidelity(paper, P).protrusion <= 1.0 + 1e-9


@pytest.mark.parametrize("make", [
    lambda: capability_polytope(paper_arm(), Actuation(BIARTICULAR_ALIGNMENT, [1.5, 0.4, 0.1]), PAPER_POSTURE,
                                measure="DME"),
    lambda: capability_polytope(sample_6dof(), Actuation(nine_actuators(), np.linspace(0.5, 1.5, 9)),
                                np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4]), measure="DME"),
    lambda: capability_polytope(sample_6dof(), Actuation(nine_actuators(), np.linspace(0.5, 1.5, 9)),
                                np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4]), measure="MFE"),
    lambda: capability_polytope(paper_arm(gravity=9.81), Actuation(BIARTICULAR_ALIGNMENT, ([-5, -1, -2], [8, 3, 2])),
                                PAPER_POSTURE, measure="MFE"),
], ids=["skewed split DME", "6-dof DME (3-D)", "6-dof MFE (preimage)", "asymmetric limits under gravity"])
def test_mvie_is_inside_and_touches(make):
    P = make()
    e = max_volume_inscribed_ellipsoid(P)
    _assert_inside_and_touching(e, P)
    assert np.all(e.semi_axes[:-1] <= e.semi_axes[1:])  # ascending
    np.testing.assert_allclose(e.singular_values, 1.0 / e.semi_axes)


@pytest.mark.parametrize("measure,mp", MEASURES)
def test_inscribed_policy_gives_sqrt2_back_for_equal_limits(measure, mp):
    Q = np.vstack([PAPER_POSTURE, paper_sweep(7)])
    for L in (2 / 3, 0.3, 5.0):
        act = Actuation(BIARTICULAR_ALIGNMENT, [L, L, L])
        res = ellipsoid_indices(paper_arm(), act, Q, measure=measure, c_comp="inscribed", payload_mass=mp)
        np.testing.assert_allclose(res.c_comp, np.sqrt(2.0), rtol=1e-12)


def test_inscribed_policy_is_inside_and_touches_for_any_split():
    Q = paper_sweep(5)
    for L in ([1.5, 0.4, 0.1], [0.2, 0.9, 0.9], [0.5, 0.5, 1.0]):
        act = Actuation(BIARTICULAR_ALIGNMENT, L)
        res = ellipsoid_indices(paper_arm(), act, Q, measure="DME", c_comp="inscribed")
        batch = capability_polytope(paper_arm(), act, Q, measure="DME")
        rep = fidelity(res, batch)
        np.testing.assert_allclose(rep.protrusion, 1.0, rtol=1e-9)
        # per-posture scaling: the paper's c_comp times 1 / protrusion of the paper ellipse
        paper = ellipsoid_indices(paper_arm(), act, Q, measure="DME", c_comp=PAPER_C_COMP, check_fidelity=False)
        np.testing.assert_allclose(res.c_comp, PAPER_C_COMP / fidelity(paper, batch).protrusion, rtol=1e-9)


def test_inscribed_policy_for_a_redundant_mfe_under_gravity():
    """Preimage with a gravity residual: semi-axes scale like sqrt(c^2 - r0); the result still touches."""
    arm = sample_6dof(gravity=(0.0, 0.0, -9.81))
    act = Actuation(nine_actuators(), 40.0 * np.linspace(0.5, 1.5, 9))
    q = np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4])
    res = ellipsoid_indices(arm, act, q, measure="MFE", c_comp="inscribed")
    P = capability_polytope(arm, act, q, measure="MFE")
    rep = fidelity(res, P, origin=res.center)
    np.testing.assert_allclose(rep.protrusion, 1.0, rtol=1e-9)


def test_mvie_policy_equals_the_mvie_of_the_batch():
    Q = paper_sweep(3)
    res = ellipsoid_indices(paper_arm(), case2(), Q, measure="IME", c_comp="mvie", payload_mass=0.5)
    direct = max_volume_inscribed_ellipsoid(capability_polytope(paper_arm(), case2(), Q, measure="IME",
                                                                payload_mass=0.5))
    assert res.measure == "IME" and direct.measure == "MVIE"
    np.testing.assert_allclose(res.shape, direct.shape, rtol=1e-9, atol=1e-12)
    assert np.all(np.isnan(res.c_comp)) and np.all(np.isfinite(res.condition))


def test_build_and_solve_are_separate_and_reusable():
    prob = build_mvie_problem(4, 2)
    assert prob.problem.is_dcp() and prob.problem.is_dpp()
    B, d = solve_mvie(prob, np.array([[1, 0, 1.0], [-1, 0, 1.0], [0, 1, 1.0], [0, -1, 1.0]]))
    np.testing.assert_allclose(B, np.eye(2), atol=1e-8)
    B, d = solve_mvie(prob, np.array([[1, 0, 3.0], [-1, 0, 1.0], [0, 1, 1.0], [0, -1, 1.0]]))
    np.testing.assert_allclose(d, [1.0, 0.0], atol=1e-8)
    np.testing.assert_allclose(np.linalg.eigvalsh(B), [1.0, 2.0], atol=1e-8)


def test_validation():
    with pytest.raises(ShapeError, match="needs at least 3 halfspaces, got 2"):
        build_mvie_problem(2, 2)
    with pytest.raises(ShapeError, match="expected a Polytope or PolytopeBatch, got ndarray"):
        max_volume_inscribed_ellipsoid(np.eye(2))
    with pytest.raises(ValueDomainError, match="c_comp must be a positive number or one of"):
        ellipsoid_indices(paper_arm(), case1(), PAPER_POSTURE, measure="MFE", c_comp="largest")
    # a redundant arm under gravity with asymmetric limits: the paper's MFE centre (the weighted least-squares force
    # of J^T F = A u_c - G) lies outside the exact force set, so no scaling about it fits
    arm = PlanarArm([0.6, 0.5, 0.4], [1.2, 0.8, 0.5], gravity=9.81)
    A = np.hstack([np.eye(3), [[-1.2356], [-1.3436], [-0.8319]]])
    act = Actuation(A, ([-0.4068, -0.0118, -0.0761, -5.854], [1.7081, 2.6842, 2.3113, 5.9128]))
    q = np.array([0.4028, 0.1030, -0.2872])
    with pytest.raises(ValueDomainError, match="c_comp='inscribed' needs the ellipsoid centre inside the exact set"):
        ellipsoid_indices(arm, act, q, measure="MFE", c_comp="inscribed")
    P = capability_polytope(arm, act, q, measure="MFE")
    paper = ellipsoid_indices(arm, act, q, measure="MFE", c_comp=3.0, check_fidelity=False)  # centre needs no c
    assert not P.contains(paper.center)[0]
