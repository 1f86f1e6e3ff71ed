"""Beyond one optimum: epsilon-constraint Pareto fronts and the ranking of actuator topologies."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from manipulability import Actuation, PlanarArm, ellipsoid_indices
from manipulability.errors import ValueDomainError
from manipulability.paper import BIARTICULAR_ALIGNMENT, PAPER_C_COMP, case1, case2, conventional, paper_arm, paper_sweep
from optimize.api import compare_topologies, optimize_design, pareto_front
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value
from optimize.objectives import Objective
from random_spaces import fast_objectives, random_split_problem

C2 = PAPER_C_COMP
ARM = paper_arm()
Q = paper_sweep(9)


def _check_front(front, rtol=1e-6):
    va, vb = front.values_a, front.values_b
    sa, sb = np.abs(va).max(), np.abs(vb).max()
    assert np.all(np.diff(va) <= 1e-7 * sa), va  # a never improves as b is pushed up
    assert np.all(np.diff(vb) >= -1e-7 * sb), vb
    assert vb[-1] > vb[0] and va[0] > va[-1]  # a real trade-off
    # end points: the two single-objective optima
    np.testing.assert_allclose(va[0], front.optimum_a.value, rtol=rtol)
    np.testing.assert_allclose(vb[-1], front.optimum_b.value, rtol=rtol)
    # each point meets its bound
    assert np.all(vb >= front.epsilons - 1e-7 * sb)


def test_mfe_dme_front_is_monotone_and_not_dominated_by_any_grid_point():
    """The trade-off the paper points at: bi-articular actuators help force (MFE) more than acceleration (DME)."""
    space = DesignSpace(case1(), budget=2.0)
    oa = Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2)
    ob = Objective("DME", "w_m", "ellipsoid", "mean", c_comp=C2)
    front = pareto_front(ARM, space, Q, oa, ob, n=7)
    _check_front(front)
    assert all(p.certificate.kind == "global" for p in front.points)
    # the end points are the single-objective optima found by optimize_design
    np.testing.assert_allclose(front.values_a[0], optimize_design(ARM, space, Q, oa, evaluate=False).value, rtol=1e-6)
    np.testing.assert_allclose(front.values_b[-1], optimize_design(ARM, space, Q, ob, evaluate=False).value, rtol=1e-6)
    # no split of the simplex beats a front point in both objectives (independent evaluation of 231 splits)
    data = ARM.posture_data(Q)
    steps = 20
    pts = []
    for i, j in itertools.product(range(1, steps), repeat=2):
        if i + j < steps:
            act = space.actuation(2.0 * np.array([i, j, steps - i - j]) / steps)
            pts.append((objective_value(oa, ARM, data, act), objective_value(ob, ARM, data, act)))
    pts = np.array(pts)
    for a, b in front.values:
        assert not np.any((pts[:, 0] > a * (1 + 1e-7)) & (pts[:, 1] > b * (1 + 1e-7)))


@pytest.mark.parametrize("oa, ob", [
    (Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2), Objective("DME", "w_m", "ellipsoid", "mean", c_comp=C2)),
    (Objective("MFE", "w_m", "polytope", "mean"), Objective("DME", "w_m", "polytope", "min")),
    (Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2), Objective("IME", "w_m", "polytope", "geomean",
                                                                         payload_mass=0.5)),
], ids=["ellipsoids", "polytopes", "worst-case-and-geomean"])
def test_fast_front_equals_the_cvxpy_front(oa, ob):
    """The fast path's front (cutting planes with the bound on objective b as cuts, every point certified and exactly
    feasible) against the cvxpy formulation's, point by point."""
    space = DesignSpace(case1(), budget=2.0)
    fast = pareto_front(ARM, space, Q, oa, ob, n=6)
    ref = pareto_front(ARM, space, Q, oa, ob, n=6, solver="cvxpy")
    assert all(p.solver in ("NEWTON", "CUTTING-PLANE/CLARABEL") for p in fast.points)
    assert all(p.certificate.kind == "global" and p.certificate.relative_gap <= 1e-6 for p in fast.points)
    _check_front(fast)
    assert np.all(fast.values_b >= fast.epsilons * (1 - 1e-12))  # the bound holds exactly, not to a tolerance
    np.testing.assert_allclose(fast.values_b, ref.values_b, rtol=1e-7)
    # the last point sits where f_a falls steeply with f_b: cvxpy's meets its bound only to Clarabel's tolerance
    np.testing.assert_allclose(fast.values_a[:-1], ref.values_a[:-1], rtol=1e-7)
    np.testing.assert_allclose(fast.values_a[-1], ref.values_a[-1], rtol=1e-5)


def test_spatial_front_with_a_paper_ellipsoid_term_matches_ipopt():
    """A 3-D task (where the cvxpy formulation's ellipsoid LMIs are not reliable): the fast path's front against
    multi-start IPOPT's."""
    from grid_reference import ARM3_URDF, spatial_postures

    from manipulability.arms.pinocchio_arm import PinocchioArm

    arm = PinocchioArm.from_urdf(ARM3_URDF, "tool", task="position")
    q = spatial_postures(3, seed=4)
    space = DesignSpace(Actuation(np.column_stack([np.eye(3), [0.0, 0.8, 0.6], [0.5, 0.5, 0.0]]),
                                  [6.0, 10.0, 6.0, 4.0, 4.0]), budget=30.0)
    oa = Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2)
    ob = Objective("DME", "w_m", "polytope", "min")
    fast = pareto_front(arm, space, q, oa, ob, n=4)
    ipo = pareto_front(arm, space, q, oa, ob, n=4, solver="nlp", starts=4)
    assert all(p.solver in ("NEWTON", "CUTTING-PLANE/CLARABEL") for p in fast.points)
    _check_front(fast)
    np.testing.assert_allclose(fast.values_b, ipo.values_b, rtol=1e-5)
    np.testing.assert_allclose(fast.values_a, ipo.values_a, rtol=1e-5)


@pytest.mark.parametrize("seed", [15, 16, 28])
def test_random_fronts_match_ipopt(seed):
    """Random split problems (test_fast_convex's generator) whose cvxpy fronts stop short inside (a point 2.4e-3 below
    the optimum for its bound, seed 15): the fast path's front equals multi-start IPOPT's point by point, and every
    point is a design of the space (seed 16's last point once left the budget by 6e-4, and so beat the optimum of b)."""
    from optimize import fast_convex as fc

    rng = np.random.default_rng(5000 + seed)
    arm, space, data = random_split_problem(rng)
    objs = [o for o in fast_objectives(arm, data) if fc.fast_support(space, o, data) is None and o.index == "w_m"]
    i, j = rng.choice(len(objs), 2, replace=False)
    fast = pareto_front(arm, space, data, objs[i], objs[j], n=5)
    # the reference needs 4 starts: from 2, both reach IPOPT's iteration limit on seed 28 with today's versions
    ipo = pareto_front(arm, space, data, objs[i], objs[j], n=5, solver="nlp", starts=4)
    _check_front(fast)
    for p in fast.points:
        np.testing.assert_allclose(space.budget_weights @ p.half_range, space.budget, rtol=1e-10)
    assert fast.values_b.max() <= fast.optimum_b.value * (1 + 1e-9)
    np.testing.assert_allclose(fast.values_b, ipo.values_b, rtol=1e-6)
    np.testing.assert_allclose(fast.values_a, ipo.values_a, rtol=1e-6)


def test_force_speed_front_over_moment_arms():
    """MFE against the velocity capability over the bi-articular moment arms (no norm constraint): larger moment
    arms give more force and less speed."""
    start = Actuation(BIARTICULAR_ALIGNMENT, [2 / 3] * 3, names=("shoulder", "elbow", "bi"),
                      speed_limits=[2.0, 2.0, 2.0])
    space = DesignSpace(start, free_alignment={(0, "bi"): (0.2, 2.0), (1, "bi"): (0.2, 2.0)})
    oa = Objective("MFE", "w_m", "polytope", "mean")
    ob = Objective("velocity", "w_m", "polytope", "mean")
    front = pareto_front(ARM, space, Q, oa, ob, n=6, starts=4)
    _check_front(front)
    assert all(p.solver == "IPOPT" for p in front.points)
    al = front.alignment_values
    assert np.all(al[0] > al[-1])  # force end: long moment arms; speed end: shorter ones
    # the end points equal separately solved single-objective problems
    np.testing.assert_allclose(front.values_a[0], optimize_design(ARM, space, Q, oa, starts=4, evaluate=False).value,
                               rtol=1e-6)
    np.testing.assert_allclose(front.values_b[-1],
                               optimize_design(ARM, space, Q, ob, starts=4, evaluate=False).value, rtol=1e-6)


@pytest.mark.parametrize("index", ["w_v", "w_m", "w_r"])
def test_conventional_arm_ranks_last_on_the_papers_mfe_criteria(index):
    """Same total output 2; c_comp = sqrt(2) for the bi-articular design, 1 for the conventional arm (the paper's
    rule, applied automatically to an identity alignment)."""
    obj = Objective("MFE", index, "ellipsoid", "mean", c_comp=C2)
    cands = {"conventional": conventional(), "biarticular": case2()}
    cmp = compare_topologies(ARM, cands, Q, obj, budget=2.0, starts=3)
    assert cmp.ranking[-1] == "conventional"
    assert cmp.values["biarticular"] > cmp.values["conventional"]
    conv = cmp.by_name["conventional"]
    assert conv.objective.c_comp == 1.0 and cmp.by_name["biarticular"].objective.c_comp == C2
    # each candidate was optimised: at least as good as its start scaled to the budget
    assert cmp.values["biarticular"] >= objective_value(obj, ARM, ARM.posture_data(Q), case2()) * (1 - 1e-9)


def test_topologies_with_a_third_candidate_and_the_exact_set():
    obj_list = [Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2), Objective("MFE", "w_m", "polytope", "mean")]
    cands = {"conventional": conventional(), "biarticular": case1(),
             "shoulder+bi": Actuation([[1.0, 1.0], [0.0, 1.0]], [1.0, 1.0])}
    for obj in obj_list:
        cmp = compare_topologies(ARM, cands, Q, obj, budget=2.0, c_comp={"shoulder+bi": 1.0})
        assert cmp.ranking == ("biarticular", "shoulder+bi", "conventional")
        assert len(cmp.results) == 3 and cmp.results[0] is cmp.by_name["conventional"]


def test_three_link_topologies_conventional_bi_and_tri_articular():
    """A 3-link planar arm (redundant for the 2-D tip force): one motor per joint, + two bi-articular actuators,
    + a tri-articular one, each optimised under the same total output on the exact force set (preimage LP)."""
    from manipulability import PlanarArm

    arm = PlanarArm([0.5, 0.4, 0.3], [1.0, 0.8, 0.5])
    rng = np.random.default_rng(2)
    q = np.column_stack([rng.uniform(-0.5, 0.5, 8), rng.uniform(0.4, 2.2, 8), rng.uniform(0.4, 2.2, 8)])
    mono = np.eye(3)
    bi = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cands = {"conventional": Actuation(mono, [1.0] * 3),
             "+bi": Actuation(np.hstack([mono, bi]), [0.6] * 5),
             "+bi+tri": Actuation(np.hstack([mono, bi, np.ones((3, 1))]), [0.5] * 6)}
    obj = Objective("MFE", "w_m", "polytope", "mean")
    cmp = compare_topologies(arm, cands, q, obj, budget=3.0)
    assert cmp.ranking[-1] == "conventional"
    assert all(r.certificate.kind == "global" for r in cmp.results)
    for name, res in cmp.by_name.items():
        np.testing.assert_allclose(res.half_range.sum(), 3.0, rtol=1e-9)
    # adding an actuator can only help: the richer topology contains the poorer one (its extra limits at 0)
    assert cmp.values["+bi+tri"] >= cmp.values["+bi"] * (1 - 1e-7) >= cmp.values["conventional"]


@pytest.mark.parametrize("c_b", [C2, 1.0])
def test_a_front_between_objectives_that_rank_alike_is_refused(c_b):
    """w_r at c_comp = 1 and at sqrt(2) are equal at every design (c_comp scales every semi-axis alike): one ranking,
    so the front is one point repeated. Refused by name, like two equal objectives."""
    arm, q = paper_arm(), paper_sweep()[::20]
    a = Objective("MFE", "w_r", c_comp=1.0)
    b = Objective("MFE", "w_r", c_comp=c_b)
    values = [objective_value(o, arm, arm.posture_data(q), case1()) for o in (a, b)]
    np.testing.assert_allclose(values[1], values[0], rtol=1e-12)  # the fact the refusal rests on
    space = DesignSpace(case1(), budget=2.0)
    with pytest.raises(ValueDomainError, match="pareto_front objectives are the same"):
        pareto_front(arm, space, q, a, b, n=3)


def test_c_comp_can_change_the_order_of_the_ellipsoids_w_m_so_such_a_front_is_accepted():
    """On a redundant arm under gravity the semi-axes scale by sqrt(c^2 - r0) with r0 of the design: two designs'
    w_m ratio moves with c_comp (a reviewer found their order flip), so objectives that differ only in c_comp are a
    real trade-off and not refused."""
    arm = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.5, 0.5], gravity=9.81)
    q = np.radians([[30, 60, 20]])
    X = Actuation(np.eye(3), np.array([30.0, 12.0, 4.0]))
    Y = Actuation(np.array([[1, 0, 0, 1.0], [0, 1, 0, 1], [0, 0, 1, 0]]), np.array([20.0, 6.0, 3.0, 15.0]))
    ratio = [ellipsoid_indices(arm, X, q, measure="MFE", c_comp=c).w_m[0]
             / ellipsoid_indices(arm, Y, q, measure="MFE", c_comp=c).w_m[0] for c in (1.0, 2.0)]
    assert abs(ratio[0] - ratio[1]) > 1e-3 * ratio[0]  # not a constant factor
    a, b = Objective("MFE", "w_m", c_comp=1.0), Objective("MFE", "w_m", c_comp=2.0)
    assert not a.ranks_as(b) and Objective("MFE", "w_r").ranks_as(Objective("MFE", "w_r", c_comp=2.0))


@pytest.mark.parametrize("candidates", [["a", "b"], {"x": "a", "y": case1()}, [None, None], [case1(), 3.0]])
def test_compare_topologies_names_a_candidate_that_is_not_an_actuation(candidates):
    """A list of names raised a bare AttributeError ('str' object has no attribute 'total_output') before the
    per-candidate check: every candidate is checked first."""
    with pytest.raises(ValueDomainError, match=r"candidates: '\w+' must be an Actuation or DesignSpace, got "):
        compare_topologies(paper_arm(), candidates, paper_sweep()[::40], Objective("MFE", "w_m"))
