"""The fast certified convex path (optimize.fast_convex) against independent references.

* its closed-form values against the analysis library (manipulability's ellipsoids and polytopes, through
  ``optimize.evaluate.posture_values``);
* its gradients and Hessians against central differences, and its supergradients against concavity;
* its optima against the cvxpy formulations of optimize.convex (random arms, alignments, bounds, ties, weights),
  with the certified upper bound never below the cvxpy optimum;
* the greedy maximiser over the design set against scipy's LP, and an optimum on a kink of w_m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from random_spaces import fast_objectives as _objectives
from random_spaces import random_q as _random_q
from random_spaces import random_space
from random_spaces import random_split_problem as _random_problem
from scipy.optimize import linprog

from manipulability import PinocchioArm, PlanarArm
from manipulability.actuation import Actuation
from manipulability.errors import ValueDomainError
from manipulability.paper import PAPER_C_COMP, case1, case2, paper_arm, paper_sweep
from optimize import convex
from optimize import fast_convex as fc
from optimize.api import optimize_design
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value, posture_values
from optimize.objectives import Objective

URDF = Path(__file__).resolve().parents[1] / "configs" / "urdf" / "arm3.urdf"
C2 = PAPER_C_COMP


def _arms():
    """(name, arm, alignment) cases: the paper arm, a vertical-plane arm, a redundant 3-link planar arm (MFE preimage
    without gravity) and a spatial 3-joint URDF arm (task dimension 3)."""
    A2 = np.array([[1.0, 0.0, 0.8, 0.3], [0.0, 1.0, 0.6, -0.5]])
    A3 = np.array([[1.0, 0, 0, 1.0, 0.0], [0, 1.0, 0, 1.0, 0.7], [0, 0, 1.0, 0.0, 0.7]])
    spatial = PinocchioArm.from_urdf(URDF, "tool", task="position", gravity=[0.0, 0.0, -9.81])
    return [("paper", paper_arm(), case2().alignment),
            ("vertical", PlanarArm([1.0, 0.8], [1.0, 0.5], gravity=9.81), A2),
            ("redundant", PlanarArm([0.6, 0.5, 0.4], [1.0, 0.8, 0.5]), A3),
            ("spatial", spatial, A3)]


@pytest.mark.parametrize("case", range(4), ids=["paper", "vertical", "redundant", "spatial"])
def test_values_equal_the_analysis_library(case):
    """Per-posture values of every supported objective equal manipulability's ellipsoids and polytopes to 1e-12 at
    random designs, symmetric and pull-only (centre ratios), including a zero limit."""
    name, arm, A = _arms()[case]
    rng = np.random.default_rng(case)
    data = arm.posture_data(_random_q(rng, arm.n_joints, 7))
    m = A.shape[1]
    objs = _objectives(arm, data)
    assert len(objs) >= (9 if name in ("paper", "spatial") else 3)
    scale = 1.0 if not np.any(data.gravity) else 30.0  # limits that hold the arm against gravity
    for trial in range(3):
        r = scale * rng.uniform(0.3, 2.0, m)
        if trial == 2:
            r[-1] = 0.0  # a vanishing actuator (the library drops it from the paper ellipsoid: see below)
        for lower in (None, 0.0):
            limits = r if lower is None else (np.zeros(m), 2 * r)  # pull-only: centre ratio 1
            act = Actuation(A, limits, allow_zero=True)
            rho = np.where(act.half_range > 0, act.centre / np.where(act.half_range > 0, act.half_range, 1), 0)
            for o in objs:
                if o.representation == "ellipsoid" and (lower is not None or trial == 2):
                    continue
                fobj = fc.concave_objective(o, data, A, rho)
                try:
                    ref = posture_values(o, arm, data, act)
                except ValueDomainError:  # the library refuses a set without the operating point inside
                    assert o.representation == "polytope"
                    assert np.min(fobj.values(act.half_range)) <= 1e-12
                    continue
                mine = fobj.values(act.half_range)
                if o.index == "w_m" and o.representation == "polytope":
                    mine = np.maximum(mine, 0.0)  # the library's inradius is 0 outside the set
                np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-12 * np.max(ref),
                                           err_msg=f"{name} {o.label} trial {trial} lower {lower}")
                if fobj.library_value(act.half_range) is None:
                    continue
                assert fobj.library_value(act.half_range) == pytest.approx(objective_value(o, arm, data, act),
                                                                           rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_gradients_and_hessians_match_central_differences(k):
    """w_m of random factor rows: gradients (k = 1, 2, 3) and weighted Hessian sums (k = 1, 2) against central
    differences of the values, to 1e-6 relative."""
    rng = np.random.default_rng(k)
    N, m = 9, 4
    q = fc._EllipsoidWm(rng.normal(size=(N, m, k)))
    r = rng.uniform(0.5, 1.5, m)
    c = rng.uniform(0.5, 2.0, N)
    t, g = q.grads(r)
    np.testing.assert_allclose(t, q.values(r), rtol=1e-14)
    h = 1e-6
    g_fd = np.stack([(q.values(r + h * e) - q.values(r - h * e)) / (2 * h) for e in np.eye(m)], axis=1)
    np.testing.assert_allclose(g, g_fd, rtol=1e-6, atol=1e-9 * np.abs(g).max())
    if k == 3:
        assert not q.smooth
        return
    out = q.hessians(r, lambda t: c)
    assert out is not None
    t2, g2, H = out
    np.testing.assert_allclose(t2, t, rtol=1e-14)
    np.testing.assert_allclose(g2, g, rtol=1e-12, atol=1e-14 * np.abs(g).max())
    H_fd = np.stack([(c @ q.grads(r + h * e)[1] - c @ q.grads(r - h * e)[1]) / (2 * h) for e in np.eye(m)], axis=1)
    np.testing.assert_allclose(H, H_fd, rtol=1e-5, atol=1e-7 * np.abs(H).max())
    np.testing.assert_allclose(H, H.T, rtol=1e-12, atol=1e-14 * np.abs(H).max())
    # concave and positively homogeneous of degree 1: H is negative semidefinite with r in its null space
    assert np.linalg.eigvalsh(H).max() <= 1e-9 * np.abs(H).max()
    np.testing.assert_allclose(H @ r, 0.0, atol=1e-9 * np.abs(H).max())


def test_supergradients_bound_the_function_everywhere():
    """t_p(r') <= t_p(r) + g_p . (r' - r) for random r, r' (ellipsoid in 2-D and 3-D, polytope inradius): the
    inequality every cut and every Frank-Wolfe bound rests on."""
    rng = np.random.default_rng(5)
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(40))
    qs = [fc._EllipsoidWm(rng.normal(size=(30, 4, 2))), fc._EllipsoidWm(rng.normal(size=(30, 4, 3))),
          fc.concave_objective(Objective("MFE", "w_m", "polytope"), data, case2().alignment).quantity,
          fc.concave_objective(Objective("DME", "w_m", "polytope"), data, case2().alignment).quantity]
    for q in qs:
        m = q.live.size
        for _ in range(40):
            r, r2 = rng.uniform(0.05, 2.0, m), rng.uniform(0.05, 2.0, m)
            t, g = q.grads(r)
            bound = t + g @ (r2 - r)
            assert np.all(q.values(r2) <= bound + 1e-12 * np.maximum(1.0, np.abs(bound)))


def test_greedy_vertex_is_the_lp_optimum():
    """The Frank-Wolfe bound's maximiser over the design set (weights, bounds, ties) against scipy's HiGHS LP."""
    rng = np.random.default_rng(2)
    for _ in range(60):
        design_set = random_space(rng).design_set
        c = rng.normal(size=design_set.n_groups)
        y = design_set.knapsack_max(c)
        lo, hi = design_set.lo, design_set.hi
        ref = linprog(-c, A_eq=design_set.w[None], b_eq=[design_set.b],
                      bounds=list(zip(lo, np.where(np.isfinite(hi), hi, None))), method="highs")
        assert design_set.w @ y == pytest.approx(design_set.b, rel=1e-12)
        assert np.all(y >= lo - 1e-12) and np.all(y <= hi + 1e-12)
        assert c @ y == pytest.approx(-ref.fun, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("seed", range(16))
def test_fast_optimum_matches_the_cvxpy_formulation(seed):
    """Random problems, every supported objective: the fast optimum is feasible, at least as good as cvxpy's (to
    1e-8), its certified upper bound is not below cvxpy's optimum, and its gap is below 1e-9."""
    rng = np.random.default_rng(100 + seed)
    arm, space, data = _random_problem(rng)
    objs = [o for o in _objectives(arm, data) if fc.fast_support(space, o, data) is None]
    assert objs
    for o in objs:
        fast = fc.solve_fast(space, o, data)
        assert fast is not None, o.label
        r = fast.half_range
        assert space.budget_weights @ r == pytest.approx(space.budget, rel=1e-10)
        assert np.all(r >= space.lower - 1e-10 * space.budget) and np.all(r <= space.upper + 1e-10 * space.budget)
        for g in space.ties:
            np.testing.assert_allclose(r[list(g)], r[g[0]], rtol=1e-12)
        assert fast.value == pytest.approx(objective_value(o, arm, data, space.actuation(r)), rel=1e-11)
        ref = convex.solve_convex_problem(convex.build_convex_problem(space, o, data))
        ref_value = objective_value(o, arm, data, space.actuation(ref.half_range))
        scale = max(abs(ref_value), 1e-12)
        assert fast.value >= ref_value - 1e-8 * scale, (o.label, fast.value, ref_value)
        # the bound is rigorous for the closed forms, which match the library to rounding (1e-12)
        assert fast.upper_bound >= ref_value - 1e-10 * scale, (o.label, fast.upper_bound, ref_value)
        assert fast.relative_gap <= 1e-9, (o.label, fast.relative_gap)


def test_an_optimum_on_a_kink_is_certified():
    """Over 100 postures of the paper's sweep the MFE w_m mean is maximised where one posture's ellipse is a circle
    (a double eigenvalue, where w_m has a kink): plain Newton cannot certify it, the kink step does, and the optimum
    matches cutting planes and the cvxpy formulation."""
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(100))
    space = DesignSpace(case2(), budget=2.0)
    o = Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2)
    fobj = fc.concave_objective(o, data, space.start.alignment)
    design_set = space.design_set
    y0 = space.project_limits(space.start.half_range)
    assert fc._newton(fobj, design_set, y0, fc.GAP_RTOL) is None
    fast = fc.solve_fast(space, o, data)
    assert fast.method == "newton" and fast.relative_gap <= 1e-10
    assert np.min(fobj.quantity.isotropy(fast.half_range)) < 1e-8  # on the kink
    kelley = fc._kelley(fobj, design_set, y0, 1e-9)
    assert kelley is not None
    assert fast.value >= fobj.value(kelley[0]) - 1e-12
    assert fast.upper_bound >= kelley[1]
    ref = convex.solve_convex_problem(convex.build_convex_problem(space, o, data))
    assert fast.value == pytest.approx(objective_value(o, arm, data, space.actuation(ref.half_range)), rel=1e-8)


def test_a_start_on_a_kink_is_left_for_the_optimum():
    """The paper study's sweep (179 postures) from case 1: the equal split makes one posture's ellipse a circle (the
    Hessian does not exist there) and the optimum sits on another posture's kink. Newton moves off the first, the kink
    step certifies the second, and the value matches the cvxpy formulation."""
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(179))
    space = DesignSpace(case1(), budget=2.0)
    o = Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2)
    fobj = fc.concave_objective(o, data, space.start.alignment)
    assert np.min(fobj.quantity.isotropy(space.start.half_range)) < 1e-12  # the start is on a kink
    fast = fc.solve_fast(space, o, data)
    assert fast.method == "newton" and fast.relative_gap <= 1e-10
    assert np.min(fobj.quantity.isotropy(fast.half_range)) < 1e-8  # and so is the optimum, on another posture's
    ref = convex.solve_convex_problem(convex.build_convex_problem(space, o, data))
    ref_value = objective_value(o, arm, data, space.actuation(ref.half_range))
    assert fast.value >= ref_value * (1 - 1e-9) and fast.upper_bound >= ref_value * (1 - 1e-12)


def test_worst_case_master_holds_few_postures():
    """Over 1,000 postures the worst-case master LP only ever holds cuts of a few postures, and the optimum equals the
    cvxpy constraint generation's."""
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(1000))
    space = DesignSpace(case2(), budget=2.0)
    for o in (Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2), Objective("IME", "w_m", "polytope", "min",
                                                                                payload_mass=0.5)):
        seen = []
        orig = fc._Master.solve

        def spy(self, seen=seen, orig=orig):
            seen.append(set(self.cut_p))
            return orig(self)

        fc._Master.solve = spy
        try:
            fast = fc.solve_fast(space, o, data)
        finally:
            fc._Master.solve = orig
        assert fast.method == "cutting-plane"
        assert len(seen[-1]) <= 40, len(seen[-1])

        def values(r, o=o):
            return posture_values(o, arm, data, space.actuation(r))

        wc = convex.solve_worst_case(space, o, data, values)
        assert fast.value == pytest.approx(wc.value, rel=1e-9)
        assert fast.upper_bound >= wc.value * (1 - 1e-12)


def test_optimize_design_references_and_fallback(monkeypatch):
    """optimize_design on the fast path reports the start and conventional values of the general evaluation, and
    falls back to the cvxpy formulation (solver CLARABEL) when the fast path gives up."""
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(25))
    space = DesignSpace(case1(), budget=2.0)
    for o in (Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2), Objective("DME", "w_m", "polytope", "min")):
        res = optimize_design(arm, space, data, o, evaluate=False)
        assert res.solver in ("NEWTON", "CUTTING-PLANE/CLARABEL")
        assert res.start_value == pytest.approx(objective_value(o, arm, data, space.start), rel=1e-12)
        conv = objective_value(o.with_c_comp(1.0), arm, data, space.conventional())
        assert res.conventional_value == pytest.approx(conv, rel=1e-12)
        assert res.value == pytest.approx(objective_value(o, arm, data, res.actuation), rel=1e-12)
        assert res.solver_value >= res.value
        monkeypatch.setattr(fc, "solve_fast", lambda *a, **k: None)
        back = optimize_design(arm, space, data, o, evaluate=False)
        monkeypatch.undo()
        assert back.solver == "CLARABEL"
        assert back.value == pytest.approx(res.value, rel=1e-7)
        forced = optimize_design(arm, space, data, o, evaluate=False, solver="cvxpy")
        assert forced.solver == "CLARABEL"


def test_references_follow_the_library_where_the_closed_forms_differ():
    """A start with a vanishing bi-articular actuator (the library's paper ellipsoid drops it; the concave extension
    is 0 there) and, under gravity, a start too weak to hold the arm (the library's inradius is 0, the extension
    negative): optimize_design reports the library's values."""
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(15))
    zero = Actuation(case1().alignment, [1.0, 1.0, 0.0], allow_zero=True)
    space = DesignSpace(zero, budget=2.0)
    o = Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2)
    fobj = fc.concave_objective(o, data, zero.alignment)
    assert fobj.value(zero.half_range) == 0.0 and fobj.library_value(zero.half_range) is None
    res = optimize_design(arm, space, data, o, evaluate=False)
    assert res.solver in ("NEWTON", "CUTTING-PLANE/CLARABEL")
    assert res.start_value == pytest.approx(objective_value(o, arm, data, zero), rel=1e-12) and res.start_value > 0
    heavy = PlanarArm([1.0, 1.0], [1.0, 0.5], gravity=9.81)
    hdata = heavy.posture_data(paper_sweep(15))
    weak = DesignSpace(case1().with_limits([4.0, 4.0, 4.0]), budget=60.0)
    p = Objective("MFE", "w_m", "polytope", "mean")
    pobj = fc.concave_objective(p, hdata, weak.start.alignment)
    assert np.min(pobj.values(weak.start.half_range)) < 0 and pobj.library_value(weak.start.half_range) is None
    res = optimize_design(heavy, weak, hdata, p, evaluate=False)
    assert res.start_value == pytest.approx(objective_value(p, heavy, hdata, weak.start), rel=1e-12)
    assert res.value == pytest.approx(objective_value(p, heavy, hdata, res.actuation), rel=1e-12)


def test_fast_support_names_what_it_leaves_to_cvxpy():
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(5))
    space = DesignSpace(case1(), budget=2.0)
    cases = {
        "failure objectives": Objective("MFE", "w_m", "polytope", failures=True),
        "not one of the fast path": Objective("DME", "w_v", "mvie", "geomean"),
    }
    for why, o in cases.items():
        assert why in fc.fast_support(space, o, data)
        assert fc.solve_fast(space, o, data) is None
    free = DesignSpace(case1(), budget=2.0, free_alignment={(0, 2): (0.5, 1.5)})
    assert "fixed alignment" in fc.fast_support(free, Objective("MFE", "w_m", "polytope"), data)
