"""The design space (feasible sets, starts) and the premises of the convex formulations, as properties."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from random_spaces import random_space

from manipulability import Actuation, PlanarArm
from manipulability.ellipsoids import ellipsoids_from_data
from manipulability.paper import BIARTICULAR_ALIGNMENT, case1, case2, paper_arm, paper_sweep
from optimize.api import optimize_design
from optimize.design_space import DesignSpace
from optimize.objectives import Objective

POS = st.floats(0.05, 3.0)


def _feasible(space: DesignSpace, r, tol=1e-9):
    assert abs(space.budget_weights @ r - space.budget) <= tol * space.budget
    assert np.all(r >= space.lower - tol) and np.all(r <= space.upper + tol)
    for g in space.ties:
        np.testing.assert_allclose(r[list(g)], r[g[0]], atol=tol)


@settings(max_examples=40, deadline=None)
@given(st.lists(POS, min_size=3, max_size=3), st.lists(st.floats(0.0, 5.0), min_size=3, max_size=3))
def test_projection_lands_on_the_feasible_set(weights, z):
    start = Actuation(BIARTICULAR_ALIGNMENT, [0.5, 0.5, 1.0])
    w = np.array(weights)
    budget = float(w @ start.half_range)
    space = DesignSpace(start, budget=budget, budget_weights=w, limit_bounds=([0.1, 0.0, 0.2], [2.0, 1.5, np.inf]))
    _feasible(space, space.project_limits(np.array(z)))


def test_starting_designs_are_feasible_spread_and_seeded():
    space = DesignSpace(case2(), budget=2.0, ties=[("shoulder", "elbow")], limit_bounds=([0.1] * 3, [1.5] * 3))
    starts = space.starting_designs(12, seed=4)
    assert len(starts) == 12
    np.testing.assert_allclose(starts[0][0], case2().half_range)  # the start design comes first
    R = np.array([r for r, _ in starts])
    for r in R:
        _feasible(space, r)
    d = np.linalg.norm(R[:, None] - R[None], axis=2)[np.triu_indices(12, 1)]
    assert d.min() > 1e-3  # spread out
    R2 = np.array([r for r, _ in space.starting_designs(12, seed=4)])
    np.testing.assert_array_equal(R, R2)


def test_asymmetric_limits_keep_their_shape_and_conventional_reference():
    start = Actuation(np.array([[1.0, -1.0], [0.0, 1.0]]), (np.array([0.0, -1.0]), np.array([2.0, 3.0])))
    space = DesignSpace(start, budget=6.0)
    act = space.actuation(np.array([1.0, 5.0]))
    np.testing.assert_allclose(act.lower, [0.0, -2.5])  # pull-only stays pull-only; centre ratio 0.5 kept
    np.testing.assert_allclose(act.upper, [2.0, 7.5])
    np.testing.assert_allclose(space.conventional().half_range, [3.0, 3.0])
    np.testing.assert_allclose(space.conventional().alignment, np.eye(2))


@settings(max_examples=60, deadline=None)
@given(st.lists(POS, min_size=3, max_size=3), st.lists(POS, min_size=3, max_size=3),
       st.floats(-1.5, 1.5), st.floats(0.2, 2.9), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
       st.sampled_from(["MFE", "DME", "IME"]))
def test_paper_ellipsoid_w_m_is_concave_and_homogeneous_in_the_limits(r1, r2, q1, q2, b1, b2, measure):
    """The premise of the convex back end for the paper ellipsoid's w_m (eq. 20): w_m(r) is positively homogeneous
    of degree 1 and concave in the half-ranges r (midpoint concavity checked with ellipsoids_from_data)."""
    arm = PlanarArm([1.0, 0.7], [1.0, 0.5])
    A = np.array([[1.0, 0.0, 1.0 + b1], [0.0, 1.0, 1.0 + b2]])
    data = arm.posture_data(np.array([[q1, q2]]))
    mp = 0.5 if measure == "IME" else None

    def wm(r):
        return float(ellipsoids_from_data(data, Actuation(A, r), measure, c_comp=1.3, payload_mass=mp).w_m[0])

    ra, rb = np.array(r1), np.array(r2)
    mid = wm(0.5 * (ra + rb))
    assert mid >= 0.5 * (wm(ra) + wm(rb)) * (1 - 1e-9)
    np.testing.assert_allclose(wm(2.5 * ra), 2.5 * wm(ra), rtol=1e-9)


def test_optimum_scales_with_the_budget():
    """Scaling the budget by s scales every limit of the optimum by s and the force inradius by s."""
    arm, q = paper_arm(), paper_sweep(9)
    obj = Objective("MFE", "w_m", "polytope", "mean")
    a = optimize_design(arm, DesignSpace(case1(), budget=2.0), q, obj, evaluate=False)
    b = optimize_design(arm, DesignSpace(case1().with_limits(case1().half_range * 3), budget=6.0), q, obj,
                        evaluate=False)
    np.testing.assert_allclose(b.half_range, 3 * a.half_range, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(b.value, 3 * a.value, rtol=1e-7)


def test_projection_is_the_euclidean_projection():
    """project_limits (exact breakpoints of the clipped budget line) against cvxpy + Clarabel's QP in the tie-group
    variables, for random weights, bounds and ties, to 1e-7."""
    import cvxpy as cp

    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(120):
        space = random_space(rng, budget_jitter=0.1)
        m, w, lo, hi = space.n_actuators, space.budget_weights, space.lower, space.upper
        x = rng.normal(size=m) * 2.0
        groups = [list(g) for g in space.groups]
        ybar = np.array([x[g].mean() for g in groups])
        gw = np.array([w[g].sum() for g in groups])
        glo = np.array([lo[g].max() for g in groups])
        ghi = np.array([hi[g].min() for g in groups])
        y = cp.Variable(len(groups))
        cons = [gw @ y == space.budget, y >= glo]
        fin = np.isfinite(ghi)
        if fin.any():
            cons.append(y[np.flatnonzero(fin)] <= ghi[fin])
        cp.Problem(cp.Minimize(cp.sum_squares(y - ybar)), cons).solve(solver=cp.CLARABEL, tol_gap_abs=1e-12,
                                                                       tol_gap_rel=1e-12, tol_feas=1e-12)
        want = np.empty(m)
        for g, v in zip(groups, y.value):
            want[g] = v
        np.testing.assert_allclose(space.project_limits(x), want, atol=1e-7)
        checked += 1
    assert checked == 120


def test_a_space_whose_every_limit_is_pinned_solves_without_a_numpy_warning():
    """Every limit held at one value by its bounds (lower == upper, on the budget): the projection divided 0 by 0
    (a RuntimeWarning a hostile tester saw printed), though the answer was right: the pinned design itself."""
    import warnings

    from manipulability import PlanarArm
    from optimize import Objective, optimize_design

    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    space = DesignSpace(Actuation(np.array([[1.0, 0, 1], [0, 1, 1]]), [1.0, 1.0, 1.0]), budget=3.0,
                        limit_bounds=([1.0] * 3, [1.0] * 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = optimize_design(arm, space, np.radians([[30, 60], [30, 90]]),
                              Objective("MFE", "w_m", "polytope", "mean"), evaluate=False)
    np.testing.assert_allclose(res.half_range, [1.0, 1.0, 1.0], rtol=1e-12)
