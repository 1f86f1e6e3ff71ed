"""The convex back end against brute force: a grid over the limit simplex, refined locally.

Every convex optimum must be at least as good as every grid point (to 1e-9 relative) and within 1e-6 (relative) of
the best grid point refined by Nelder-Mead, with a "global" certificate. Values are always evaluated by the analysis
library (``optimize.evaluate``: ellipsoids_from_data, polytopes_from_data, the MVIE), never by the convex formulation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grid_reference import ARM3_URDF, _MVIEObjective, grid_then_refine, spatial_postures  # noqa: E402

from manipulability import Actuation, PlanarArm
from manipulability.arms.pinocchio_arm import PinocchioArm
from manipulability.errors import ValueDomainError
from manipulability.paper import PAPER_C_COMP, case1, paper_arm, paper_sweep
from optimize.api import optimize_design
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value, posture_values
from optimize.objectives import Objective, combine

C2 = PAPER_C_COMP


def _paper():
    arm = paper_arm()
    return arm, arm.posture_data(paper_sweep(13)), DesignSpace(case1(), budget=2.0)


PAPER_CASES = [
    Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2),
    Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2),
    Objective("DME", "w_m", "ellipsoid", "geomean", c_comp=C2),
    Objective("IME", "w_m", "ellipsoid", "mean", c_comp=C2, payload_mass=0.5),
    Objective("MFE", "w_m", "polytope", "mean"),
    Objective("DME", "w_m", "polytope", "min"),
    Objective("IME", "w_m", "polytope", "geomean", payload_mass=0.5),
    Objective("MFE", "w_m", "polytope", "mean", failures=True),
    Objective("MFE", "support", "polytope", "mean", direction=[1.0, 1.0]),
    Objective("DME", "w_m", "polytope", "weighted", weights=np.linspace(1.0, 3.0, 13)),
]


#: what each ``solver=`` reports: the fast certified path (Newton or cutting planes) where it applies, else cvxpy
FAST = ("NEWTON", "CUTTING-PLANE/CLARABEL")
SOLVER_NAMES = {"convex": FAST + ("CLARABEL",), "cvxpy": ("CLARABEL",)}


def _check(res, vals, refined, solver="convex"):
    scale = max(abs(refined), 1e-12)
    if solver == "nlp":  # a local optimum, here of a convex problem
        assert res.certificate.kind == "local" and res.solver == "IPOPT"
    else:
        assert res.certificate.kind == "global"
        assert res.solver in SOLVER_NAMES[solver]
        assert res.certificate.relative_gap < 1e-7
    # at least as good as every grid point, and equal to the refined best point to 1e-6 relative
    assert res.value >= np.max(vals) - 1e-9 * scale, (res.value, np.max(vals))
    assert res.value >= refined - 1e-6 * scale, (res.value, refined)
    assert abs(res.value - refined) <= 1e-6 * scale, (res.value, refined)
    # the solver's own objective agrees with the independent evaluation
    np.testing.assert_allclose(res.solver_value, res.value, rtol=1e-6)


@pytest.mark.parametrize("solver", ["convex", "cvxpy"])
@pytest.mark.parametrize("obj", PAPER_CASES, ids=lambda o: o.label.replace(" ", "-"))
def test_convex_optimum_matches_refined_grid(obj, solver):
    """Both convex paths, the fast one (optimize.fast_convex, which takes every case here but the failure objective)
    and the cvxpy formulation, against a 40-step grid over the budget simplex refined by Nelder-Mead."""
    arm, data, space = _paper()
    res = optimize_design(arm, space, data, obj, evaluate=False, solver=solver)
    if solver == "convex" and not obj.failures:
        assert res.solver in FAST
    vals, refined = grid_then_refine(obj, arm, data, space, steps=40)
    _check(res, vals, refined, solver)


def test_mvie_volume_matches_refined_grid():
    arm = paper_arm()
    data = arm.posture_data(paper_sweep(3))
    space = DesignSpace(case1(), budget=2.0)
    for agg in ("geomean", "min"):
        ref = _MVIEObjective("DME", agg)
        res = optimize_design(arm, space, data, ref.objective, evaluate=False)
        vals, refined = grid_then_refine(ref, arm, data, space, steps=10, restarts=2, maxiter=150)
        np.testing.assert_allclose(ref(arm, data, res.actuation), res.value, rtol=1e-7)
        _check(res, vals, refined)


COMBINED = [
    combine((Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2), 1.0),
            (Objective("DME", "w_m", "polytope", "mean"), 2.0)),
    combine((Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2), 1.0),
            (Objective("IME", "w_m", "ellipsoid", "geomean", c_comp=C2, payload_mass=0.5), 0.5)),
    combine((Objective("MFE", "w_m", "polytope", "min"), 1.0),
            (Objective("DME", "support", "polytope", "mean", direction=[1.0, 0.0]), 1.0)),
]


@pytest.mark.parametrize("solver", ["convex", "cvxpy"])
@pytest.mark.parametrize("obj", COMBINED, ids=["ell-mean+poly-mean", "ell-min+ell-geomean", "poly-min+support"])
def test_combined_objective_matches_refined_grid(obj, solver):
    """Weighted sums of log-ratios: by the fast path's cutting planes (one aggregate cut a round, certified by the
    master LP) and by the cvxpy formulation, against a 40-step grid refined by Nelder-Mead."""
    arm, data, space = _paper()
    res = optimize_design(arm, space, data, obj, evaluate=False, solver=solver)
    assert res.solver == ("CUTTING-PLANE/CLARABEL" if solver == "convex" else "CLARABEL")
    assert res.start_value == 0.0
    vals, refined = grid_then_refine(obj, arm, data, space, steps=40)
    assert res.certificate.kind == "global" and res.certificate.duality_gap <= 1e-9
    assert res.value >= np.max(vals) - 1e-9 and abs(res.value - refined) <= 1e-6 * max(1.0, abs(refined))


def test_combined_objective_of_a_spatial_arm_matches_ipopt():
    """A 3-D task with two paper-ellipsoid terms (where the cvxpy formulation's 3 x 3 LMIs are not reliable): the fast
    path's certified optimum is reached by IPOPT from several starts, and no random design beats it."""
    arm = PinocchioArm.from_urdf(ARM3_URDF, "tool", task="position")
    data = arm.posture_data(spatial_postures(3, seed=4))
    space = DesignSpace(Actuation(np.column_stack([np.eye(3), [0.0, 0.8, 0.6], [0.5, 0.5, 0.0]]),
                                  [6.0, 10.0, 6.0, 4.0, 4.0]), budget=30.0)
    obj = combine((Objective("DME", "w_m", "ellipsoid", "min", c_comp=C2), 1.0),
                  (Objective("IME", "w_m", "ellipsoid", "geomean", c_comp=C2, payload_mass=0.5), 1.0))
    res = optimize_design(arm, space, data, obj, evaluate=False)
    assert res.solver == "CUTTING-PLANE/CLARABEL" and res.certificate.kind == "global"
    ipo = optimize_design(arm, space, data, obj, evaluate=False, solver="nlp", starts=6)
    np.testing.assert_allclose(res.value, ipo.value, atol=1e-6)
    assert ipo.value <= res.value + 1e-8
    rng = np.random.default_rng(0)
    ref = [objective_value(o, arm, data, space.start) for o in obj.objectives]
    for r in rng.dirichlet(np.ones(5), 40) * 30.0:
        assert objective_value(obj, arm, data, space.actuation(r), reference=ref) <= res.value + 1e-9


@pytest.mark.parametrize("solver", ["convex", "cvxpy"])
def test_gravity_and_pull_only_muscles_with_ties(solver):
    """Vertical plane (the MFE set shifts by the gravity torque) and three antagonistic pairs of pull-only muscles
    (limits [0, 2 r]), each pair tied to equal strength."""
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5], gravity=9.81)
    A = np.array([[1.0, -1.0, 0.0, 0.0, 1.0, -1.0], [0.0, 0.0, 1.0, -1.0, 1.0, -1.0]])
    start = Actuation(A, (np.zeros(6), np.full(6, 40.0)), names=("sf", "se", "ef", "ee", "bf", "be"))
    space = DesignSpace(start, budget=120.0, ties=[("sf", "se"), ("ef", "ee"), ("bf", "be")])
    data = arm.posture_data(paper_sweep(9))
    for obj in (Objective("MFE", "w_m", "polytope", "mean"), Objective("MFE", "w_m", "polytope", "min")):
        res = optimize_design(arm, space, data, obj, evaluate=False, solver=solver)
        r = res.half_range
        np.testing.assert_allclose(r[0::2], r[1::2], rtol=1e-9, atol=1e-9)  # ties hold
        np.testing.assert_allclose(res.actuation.lower, 0.0, atol=1e-12)  # still pull-only
        vals, refined = grid_then_refine(obj, arm, data, space, steps=40)
        _check(res, vals, refined, solver)


@pytest.mark.parametrize("solver", ["convex", "cvxpy"])
def test_redundant_arm_preimage(solver):
    """A 3-link planar arm (n = 3 > k = 2) with three mono- and one bi-articular actuator: the MFE is a preimage."""
    arm = PlanarArm([0.6, 0.5, 0.4], [1.0, 0.8, 0.5])
    A = np.array([[1.0, 0, 0, 1.0], [0, 1.0, 0, 1.0], [0, 0, 1.0, 0]])
    space = DesignSpace(Actuation(A, [1.0, 1.0, 1.0, 1.0]), budget=4.0)
    rng = np.random.default_rng(0)
    q = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(0.4, 2.4, 6), rng.uniform(0.4, 2.4, 6)])
    data = arm.posture_data(q)
    for obj in (Objective("MFE", "w_m", "polytope", "mean"), Objective("MFE", "w_m", "ellipsoid", "min")):
        res = optimize_design(arm, space, data, obj, evaluate=False, solver=solver)
        vals, refined = grid_then_refine(obj, arm, data, space, steps=16)
        _check(res, vals, refined, solver)


DATA_DIR = Path(__file__).parent / "data"
@pytest.mark.parametrize("solver", ["convex", "cvxpy", "nlp"])
def test_parallel_generators_in_3d(solver):
    """A spatial arm with two actuators on the elbow: their cross product vanishes, a candidate facet without a
    normal. It bounds nothing; inradii are well above 1 (it once capped them at 1, in every back end)."""
    arm = PinocchioArm.from_urdf(ARM3_URDF, "tool", task="position")
    data = arm.posture_data(spatial_postures(3))
    space = DesignSpace(Actuation(np.column_stack([np.eye(3), [0, 0, 1.0]]), [8.0, 10.0, 6.0, 6.0]), budget=30.0)
    obj = Objective("DME", "w_m", "polytope", "min")
    res = optimize_design(arm, space, data, obj, evaluate=False, solver=solver)
    vals, refined = grid_then_refine(obj, arm, data, space, steps=20, restarts=2)
    assert refined > 10.0
    _check(res, vals, refined, solver)


@pytest.mark.parametrize("solver", ["convex", "cvxpy", "nlp"])
def test_joint_that_does_not_move_the_tip_must_be_held(solver):
    """A tool-roll joint whose axis runs through the tool point (J's column is zero for the position task), its body
    off the axis: its motor moves no force, but must hold that body against gravity or the force set is empty. The
    optimum gives it exactly the largest gravity torque over the postures; the library calls a design that gives it
    less empty."""
    arm = PinocchioArm.from_urdf(DATA_DIR / "arm4_roll.urdf", "tool", task="position")
    data = arm.posture_data(spatial_postures(4))
    assert np.abs(data.J[:, :, 3]).max() < 1e-12 and np.abs(data.gravity[:, 3]).max() > 0.05
    space = DesignSpace(Actuation(np.eye(4), [10.0, 12.0, 8.0, 2.0]), budget=32.0)
    obj = Objective("MFE", "w_m", "polytope", "mean")
    res = optimize_design(arm, space, data, obj, evaluate=False, solver=solver)
    hold = np.abs(data.gravity[:, 3]).max()
    np.testing.assert_allclose(res.half_range[3], hold, rtol=1e-6)
    vals, refined = grid_then_refine(obj, arm, data, space, steps=16, restarts=2)
    _check(res, vals, refined, solver)
    weak = space.actuation(res.half_range + np.array([0.01, 0, 0, -0.01]))
    with pytest.raises(ValueDomainError, match="cannot hold a joint direction that does not move the tip"):
        objective_value(obj, arm, data, weak)
    # a lower bound that holds the roll in every design: the fast path's knapsack check lets it solve the problem
    bounded = DesignSpace(space.start, budget=32.0, limit_bounds={"a4": (2 * hold, 5.0)})
    res_b = optimize_design(arm, bounded, data, obj, evaluate=False, solver=solver)
    assert res_b.solver in (FAST if solver == "convex" else SOLVER_NAMES.get(solver, ("IPOPT",)))
    np.testing.assert_allclose(res_b.half_range[3], 2 * hold, rtol=1e-6)
    assert res_b.value <= res.value


@pytest.mark.parametrize("obj", [Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2),
                                 Objective("IME", "w_m", "polytope", "min", payload_mass=0.5)],
                         ids=["ellipsoid", "polytope"])
def test_worst_case_by_constraint_generation_equals_the_full_problem(obj):
    """Over 179 postures the cvxpy path solves worst cases on a subset of postures; the full problem and the fast
    path (cutting planes with one cut per low posture) agree."""
    from optimize import convex

    arm = paper_arm()
    data = arm.posture_data(paper_sweep())
    space = DesignSpace(case1(), budget=2.0)
    res = optimize_design(arm, space, data, obj, evaluate=False, solver="cvxpy")
    fast = optimize_design(arm, space, data, obj, evaluate=False)
    assert fast.solver == "CUTTING-PLANE/CLARABEL"
    np.testing.assert_allclose(fast.value, res.value, rtol=1e-9)

    def values(r):
        return posture_values(obj, arm, data, space.actuation(r))

    wc = convex.solve_worst_case(space, obj, data, values)
    assert wc.subset.size < data.n_postures // 2
    full = convex.solve_convex_problem(convex.build_convex_problem(space, obj, data))
    full_value = objective_value(obj, arm, data, space.actuation(full.half_range))
    np.testing.assert_allclose(res.value, wc.value, rtol=1e-12)
    np.testing.assert_allclose(res.value, full_value, rtol=1e-7)
    assert res.value >= full_value * (1 - 1e-8)


@pytest.mark.parametrize("obj", [Objective("MFE", "w_m", "polytope", "mean"),
                                 Objective("IME", "w_m", "ellipsoid", "geomean", c_comp=C2, payload_mass=0.5)],
                         ids=["lp", "power-cones"])
def test_one_build_resolved_for_another_budget(obj):
    """Built once with the budget as a cvxpy Parameter, re-solved for another budget: the same answer as a fresh
    build."""
    from optimize import convex

    arm = paper_arm()
    d60 = arm.posture_data(paper_sweep(11, theta1_deg=60.0))
    space = DesignSpace(case1(), budget=2.0)
    prob = convex.build_convex_problem(space, obj, d60)

    def fresh(data, sp):
        return convex.solve_convex_problem(convex.build_convex_problem(sp, obj, data))

    again = convex.solve_convex_problem(prob)
    ref = fresh(d60, space)
    np.testing.assert_allclose(again.value, ref.value, rtol=1e-8)
    np.testing.assert_allclose(again.half_range, ref.half_range, atol=2e-5)  # flat optimum: value is the check
    bigger = convex.solve_convex_problem(prob, budget=3.0)
    ref3 = fresh(d60, DesignSpace(case1().with_limits([1.0, 1.0, 1.0]), budget=3.0))
    np.testing.assert_allclose(bigger.value, ref3.value, rtol=1e-8)
    np.testing.assert_allclose(bigger.half_range.sum(), 3.0, rtol=1e-9)


@pytest.mark.parametrize("measure, aggregate", [("DME", "min"), ("MFE", "mean"), ("DME", "mean")])
def test_clarabels_certificate_bounds_the_optimum_the_fast_path_certifies(measure, aggregate):
    """Clarabel's global certificate must cover its distance to the optimum: an independent reference (and the fast
    path, whose knapsack bound is rigorous) beat its value by 1.5e-11, 4x the bare |p - d| it reported, since its
    dual bound holds only to its tolerances. The gap is in the objective's units and adds those tolerances."""
    from manipulability.paper import case2

    q = np.column_stack([np.full(10, np.radians(30)), np.radians(np.linspace(20, 160, 10))])
    o = Objective(measure, "w_m", c_comp=np.sqrt(2), aggregate=aggregate)
    space = DesignSpace(case2(), budget=2.0, limit_bounds=([0, 0, 0], [2, 2, 2]))
    cv = optimize_design(paper_arm(), space, q, o, solver="cvxpy", evaluate=False)
    fast = optimize_design(paper_arm(), space, q, o, evaluate=False)
    assert cv.solver == "CLARABEL" and fast.solver != "CLARABEL" and fast.certificate.kind == "global"
    assert fast.value <= cv.value + cv.certificate.duality_gap
    assert cv.value <= fast.solver_value  # the fast path's upper bound covers Clarabel's design too
