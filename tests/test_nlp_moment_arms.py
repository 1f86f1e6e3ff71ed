"""The NLP back end (CasADi + IPOPT) with moment arms that change with the posture, ``A(q)``: the objectives only it
solves (the paper ellipsoid's w_v and w_r, the exact set's volume and isotropy, the MVIE) for muscles along
paths.

References, independent of the per-posture terms under test:

* the same constant alignment given once (the NLP's constant-A terms) and as a per-posture stack (its A(q) terms):
  the same optimum;
* with line muscles, the library's own value of the optimum (``objective_value``, through the analysis library's
  ellipsoids and polytopes) equals the NLP's, and no design of a random sample of the budget simplex beats it;
* a concave objective (the exact set's w_m): the certified convex optimum of the fast path.
"""

from __future__ import annotations

import numpy as np
import pytest

from manipulability import Actuation, PlanarArm
from manipulability.moment_arms import LineActuators
from manipulability.paper import case1, paper_arm
from optimize import DesignSpace, Objective, optimize_design
from optimize.evaluate import objective_value

C2 = float(np.sqrt(2.0))
Q2 = np.column_stack([np.full(5, 0.5), np.linspace(0.4, 2.4, 5)])  # the paper's arm, shoulder at ~30 deg
THREE = PlanarArm([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])
A3 = np.array([[1.0, 0.0, 0.0, 0.6], [0.0, 1.0, 0.0, 0.6], [0.0, 0.0, 1.0, 0.0]])
Q3 = np.column_stack([np.linspace(-0.4, 0.6, 4), np.linspace(0.5, 1.5, 4), np.linspace(0.6, 1.2, 4)])


def _stacked(act: Actuation, q: np.ndarray) -> Actuation:
    """The constant alignment of ``act`` given at each posture of ``q`` (an A(q) that happens not to change)."""
    stack = np.broadcast_to(act.alignment, (q.shape[0],) + act.alignment.shape).copy()
    return Actuation(stack, act.limits, names=act.names, postures=q)


CASES = [
    ("MFE ellipsoid w_v", paper_arm(), case1(), Q2, Objective("MFE", "w_v", "ellipsoid", "mean", c_comp=C2)),
    ("MFE ellipsoid w_r", paper_arm(), case1(), Q2, Objective("MFE", "w_r", "ellipsoid", "mean", c_comp=C2)),
    ("MFE polytope w_v", paper_arm(), case1(), Q2, Objective("MFE", "w_v", "polytope", "mean")),
    ("MFE polytope w_r", paper_arm(), case1(), Q2, Objective("MFE", "w_r", "polytope", "geomean")),
    ("DME polytope w_v", paper_arm(), case1(), Q2, Objective("DME", "w_v", "polytope", "mean")),
    ("DME polytope w_r", paper_arm(), case1(), Q2, Objective("DME", "w_r", "polytope", "geomean")),
    ("MFE mvie w_v", paper_arm(), case1(), Q2, Objective("MFE", "w_v", "mvie", "mean")),
    ("3-link MFE ellipsoid w_v", THREE, Actuation(A3, np.ones(4)), Q3, Objective("MFE", "w_v", "ellipsoid", "mean")),
    ("3-link IME polytope w_v", THREE, Actuation(A3, np.ones(4)), Q3,
     Objective("IME", "w_v", "polytope", "min", payload_mass=0.5)),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_a_constant_alignment_given_per_posture_has_the_same_nlp_optimum(case):
    _, arm, act, q, objective = case
    budget = float(np.sum(act.half_range))
    # enough starts that both reach the best local optimum (3 starts of the constant terms stop at a poorer one of
    # the MFE ellipsoid's w_r, 0.527 against 0.549)
    fixed = optimize_design(arm, DesignSpace(act, budget=budget), q, objective, solver="nlp", starts=8, seed=1,
                            evaluate=False)
    stacked_act = _stacked(act, q)
    assert stacked_act.posture_dependent
    stacked = optimize_design(arm, DesignSpace(stacked_act, budget=budget), q, objective, solver="nlp", starts=8,
                              seed=1, evaluate=False)
    assert stacked.solver == fixed.solver == "IPOPT"
    assert stacked.value == pytest.approx(fixed.value, rel=1e-5)
    np.testing.assert_allclose(stacked.half_range, fixed.half_range, rtol=1e-3, atol=1e-4 * budget)


def _muscle_arm():
    """A planar arm under gravity with six pull-only line muscles (antagonists at each joint, a bi-articular pair)."""
    lines = [((0, (0.1, 0.06)), (1, (0.3, 0.04))), ((0, (0.1, -0.06)), (1, (0.3, -0.04))),
             ((1, (0.6, 0.05)), (2, (0.2, 0.03))), ((1, (0.6, -0.05)), (2, (0.2, -0.03))),
             ((0, (-0.1, 0.1)), (2, (0.2, 0.06))), ((0, (-0.1, -0.1)), (2, (0.2, -0.06)))]
    arm = PlanarArm([1.0, 0.8], [0.3, 0.2], gravity=9.81)
    q = np.column_stack([np.linspace(-0.6, 0.9, 5), np.linspace(0.4, 2.2, 5)])
    force = np.full(6, 300.0)
    return arm, LineActuators(lines).actuation(arm, (np.zeros(6), force)), q


@pytest.mark.parametrize("objective", [Objective("MFE", "w_v", "polytope", "mean"),
                                       Objective("DME", "w_v", "ellipsoid", "mean"),
                                       Objective("DME", "w_v", "polytope", "mean")],
                         ids=lambda o: o.label.replace(" ", "-"))
def test_line_muscles_nlp_optimum_is_what_the_library_says_and_no_sampled_design_beats_it(objective):
    arm, act, q = _muscle_arm()
    space = DesignSpace(act, budget=900.0)
    res = optimize_design(arm, space, q, objective, solver="nlp", starts=4, seed=0, evaluate=False)
    data = arm.posture_data(q)
    assert res.actuation.posture_dependent
    assert res.half_range.sum() == pytest.approx(900.0, rel=1e-6)
    assert objective_value(objective, arm, data, res.actuation) == pytest.approx(res.value, rel=1e-6)
    assert res.value >= res.start_value * (1 - 1e-9)
    rng = np.random.default_rng(7)
    best = -np.inf
    for w in rng.dirichlet(np.ones(6), size=60):
        design = Actuation(act.alignments(data), (np.zeros(6), 2 * 900.0 * w), names=act.names, postures=q)
        try:
            best = max(best, objective_value(objective, arm, data, design))
        except Exception:  # a sampled design that cannot hold the arm has no set: not a candidate
            continue
    assert np.isfinite(best) and res.value >= best * (1 - 1e-6)


def test_line_muscles_nlp_reaches_the_certified_convex_optimum_of_a_concave_objective():
    arm, act, q = _muscle_arm()
    objective = Objective("MFE", "w_m", "polytope", "mean")
    space = DesignSpace(act, budget=900.0)
    convex = optimize_design(arm, space, q, objective, solver="convex", evaluate=False)
    nlp = optimize_design(arm, space, q, objective, solver="nlp", starts=3, seed=0, evaluate=False)
    assert convex.certificate.kind == "global"
    assert nlp.value == pytest.approx(convex.value, rel=1e-5)


def test_the_p_form_ellipsoid_of_a_redundant_arm_with_a_q_is_declined_with_the_reason():
    """A redundant arm's DME ellipsoid (its P-form) is not taken with A(q): IPOPT says so in one line, and the
    problem fails naming it rather than solving something else."""
    from optimize.problem import design_problem
    from optimize.solvers import ipopt

    act = _stacked(Actuation(A3, np.ones(4)), Q3)
    problem = design_problem(THREE, DesignSpace(act, budget=4.0), Q3, Objective("DME", "w_v", "ellipsoid", "mean"))
    assert "P-form" in ipopt.supports(problem) and "posture" in ipopt.supports(problem)
    with pytest.raises(Exception, match="P-form"):
        optimize_design(THREE, DesignSpace(act, budget=4.0), Q3, Objective("DME", "w_v", "ellipsoid", "mean"),
                        solver="nlp", starts=1)
