"""Optimising the strengths of muscles whose moment arms change with the posture (``Actuation`` with :math:`A(q)`):
every back end (the fast certified path, cvxpy + Clarabel, the cutting planes, IPOPT) takes the per-posture
alignment. References written here: the constant model against the constant alignment, the returned designs
evaluated posture by posture with constant actuations built by hand, a refined grid over the strength split, and
the back ends against each other."""

import numpy as np
import pytest
from scipy.optimize import linprog

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from manipulability.ellipsoids import ellipsoids_from_data
from manipulability.moment_arms import ConstantMomentArms, LineActuators
from manipulability.polytopes import polytopes_from_data
from optimize import solvers
from optimize.api import optimize_design
from optimize.design_space import DesignSpace
from optimize.objectives import Objective
from optimize.problem import design_problem

ARM = PlanarArm([0.3, 0.25], [2.0, 1.2])  # horizontal plane: every box about 0 (the paper's set-up)
MUSCLES = LineActuators([
    ((0, (-0.05, 0.06)), (1, (0.12, 0.02))),  # shoulder flexor
    ((0, (0.04, -0.07)), (1, (0.12, -0.02))),  # shoulder extensor
    ((1, (0.15, 0.03)), (2, (0.04, 0.015))),  # elbow flexor
    ((1, (0.22, -0.03)), (2, (-0.03, -0.01))),  # elbow extensor
    ((0, (-0.04, 0.05)), (2, (0.05, 0.02))),  # bi-articular flexor
], names=["sf", "se", "ef", "ee", "bf"])
Q = np.column_stack([np.radians(np.linspace(15, 75, 7)), np.radians(np.linspace(40, 110, 7))])
SYMMETRIC = MUSCLES.actuation(ARM, np.full(5, 300.0))  # antagonist pairs folded into one symmetric actuator each
ELLIPSOID = Objective("MFE", "w_m", "ellipsoid", "min")
POLYTOPE = Objective("MFE", "w_m", "polytope", "min")
SUPPORT = Objective("MFE", "support", "polytope", "mean", direction=np.array([1.0, 0.5]))


def _by_hand(objective: Objective, actuation: Actuation) -> float:
    """The objective of a design posture by posture: a constant Actuation of A(q_p) at each posture."""
    data = ARM.posture_data(Q)
    A = MUSCLES.moment_arms(ARM, Q)
    vals = []
    for p in range(Q.shape[0]):
        if objective.index == "support":  # max d.f over f = J^-T A u, u in the box (no gravity): an LP per posture
            c = -objective.direction @ np.linalg.solve(data.J[p].T, A[p])
            lp = linprog(c, bounds=list(zip(actuation.lower, actuation.upper)), method="highs")
            vals.append(-lp.fun)
            continue
        const = Actuation(A[p], actuation.limits, names=actuation.names, allow_zero=True)
        one = data.subset(np.array([p]))
        if objective.representation == "ellipsoid":
            vals.append(float(getattr(ellipsoids_from_data(one, const, objective.measure), objective.index)[0]))
        else:
            vals.append(float(getattr(polytopes_from_data(one, const, "MFE").indices(), objective.index)[0]))
    return min(vals) if objective.aggregate == "min" else float(np.mean(vals))


@pytest.mark.parametrize("objective", [ELLIPSOID, POLYTOPE, SUPPORT], ids=["ellipsoid", "polytope", "support"])
@pytest.mark.parametrize("solver", ["fast", "cvxpy_clarabel"])
def test_constant_model_reproduces_the_constant_alignment(objective, solver):
    A0 = MUSCLES.moment_arms(ARM, Q[3])
    fixed = Actuation(A0, np.full(5, 300.0), names=MUSCLES.names)
    varying = ConstantMomentArms(A0, names=MUSCLES.names).actuation(ARM, np.full(5, 300.0))
    a = optimize_design(ARM, DesignSpace(fixed, budget=1500.0), Q, objective, solver=solver, evaluate=False)
    b = optimize_design(ARM, DesignSpace(varying, budget=1500.0), Q, objective, solver=solver, evaluate=False)
    np.testing.assert_allclose(b.value, a.value, rtol=1e-9)
    np.testing.assert_allclose(b.actuation.half_range, a.actuation.half_range, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("objective", [ELLIPSOID, POLYTOPE, SUPPORT], ids=["ellipsoid", "polytope", "support"])
def test_every_convex_back_end_takes_a_q_and_they_agree(objective):
    space = DesignSpace(SYMMETRIC, budget=1500.0)
    problem = design_problem(ARM, space, Q, objective)
    names = [s.NAME for s in solvers.select(problem, "auto")]
    assert "fast" in names and "cvxpy_clarabel" in names
    values = {}
    for name in names:
        if name == "ipopt":
            continue
        res = optimize_design(ARM, space, Q, objective, solver=name, evaluate=False)
        assert res.certificate.kind == "global"
        values[name] = res.value
        # the value the solver reports is the design's, evaluated posture by posture with constant actuations
        np.testing.assert_allclose(_by_hand(objective, res.actuation), res.value, rtol=1e-7)
    ref = values["cvxpy_clarabel"]
    for name, v in values.items():
        np.testing.assert_allclose(v, ref, rtol=1e-6, err_msg=name)


def test_ellipsoid_optimum_is_not_beaten_on_a_refined_grid():
    # three muscles on two joints; the paper's eq. (18) written here: w_m = 1 / sigma_max(L^-1 A(q)^+ J^T) at each
    # posture, the worst over the postures; the budget split on a grid of the simplex (3 N, then 0.1 N near the best)
    three = LineActuators(MUSCLES.paths[::2], names=["sf", "ef", "bf"])
    res = optimize_design(ARM, DesignSpace(three.actuation(ARM, np.full(3, 100.0)), budget=300.0), Q, ELLIPSOID,
                          solver="fast", evaluate=False)
    P = np.linalg.pinv(three.moment_arms(ARM, Q)) @ np.swapaxes(ARM.jacobian(Q), 1, 2)  # A^+ J^T, (N, 3, 2)

    def value(r):  # r (..., 3) -> worst w_m over the postures
        return np.min(1.0 / np.linalg.norm(P / r[..., None, :, None], ord=2, axis=(-2, -1)), axis=-1)

    best_r = None
    for step, span in ((3.0, None), (0.1, 4.0)):
        lo = (step, step) if best_r is None else (best_r[0] - span, best_r[1] - span)
        hi = (300.0, 300.0) if best_r is None else (best_r[0] + span, best_r[1] + span)
        a, b = np.meshgrid(np.arange(lo[0], hi[0], step), np.arange(lo[1], hi[1], step), indexing="ij")
        r = np.stack([a.ravel(), b.ravel(), 300.0 - a.ravel() - b.ravel()], axis=1)
        r = r[np.all(r > 0, axis=1)]
        v = value(r)
        best_r, best = r[np.argmax(v)], float(np.max(v))
    assert res.value >= best * (1 - 1e-9)  # the grid never beats the certified optimum
    assert res.value <= best * (1 + 1e-3)  # and comes within its resolution
    np.testing.assert_allclose(value(np.asarray(res.actuation.half_range)), res.value, rtol=1e-7)


def test_nlp_takes_a_q_and_reaches_the_certified_convex_optimum():
    """IPOPT takes A(q) (each posture's alignment among its constants): on a convex problem its best local optimum
    is the certified global one of the convex back ends."""
    space = DesignSpace(SYMMETRIC, budget=1500.0)
    from optimize.solvers import ipopt

    assert ipopt.supports(design_problem(ARM, space, Q, ELLIPSOID)) is None
    convex = optimize_design(ARM, space, Q, ELLIPSOID, solver="convex", evaluate=False)
    nlp = optimize_design(ARM, space, Q, ELLIPSOID, solver="nlp", starts=3, seed=0, evaluate=False)
    assert convex.certificate.kind == "global" and nlp.solver == "IPOPT"
    assert nlp.value == pytest.approx(convex.value, rel=1e-5)
    np.testing.assert_allclose(nlp.half_range, convex.half_range, rtol=1e-3, atol=1e-3)
