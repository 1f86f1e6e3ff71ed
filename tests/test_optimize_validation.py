"""Bad input fails with a clear one-line error before any solver runs."""

from __future__ import annotations

import numpy as np
import pytest

from manipulability import Actuation
from manipulability.errors import ArgumentTypeError, ShapeError, SingularPostureError, ValueDomainError
from manipulability.paper import BIARTICULAR_ALIGNMENT, PAPER_C_COMP, case1, case2, conventional, paper_arm, paper_sweep
from optimize import api, convex, fast_convex, nlp
from optimize.design_space import DesignSpace
from optimize.objectives import AGGREGATES, INDICES, MEASURES, REPRESENTATIONS, Objective

ARM = paper_arm()
Q = paper_sweep(7)


@pytest.fixture
def no_solver(monkeypatch):
    """Any solver call fails the test: errors must come first."""
    def boom(*a, **k):
        raise AssertionError("a solver ran before the input was validated")

    for mod, names in ((convex, ("build_convex_problem", "solve_convex_problem")),
                       (fast_convex, ("concave_objective", "solve_fast", "solve_fast_combined",
                                      "solve_fast_constrained")),
                       (nlp, ("build_nlp_problem", "solve_nlp_problem"))):
        for n in names:
            monkeypatch.setattr(mod, n, boom)


# -- design space ------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    (dict(budget=2.0, limit_bounds=([1.0, 1.0, 0.5], [2, 2, 2])), "budget 2 is infeasible: the lower limit bounds"),
    (dict(budget=2.0, limit_bounds=([0.6, 0.6, 0.6], [0.7, 0.65, 0.62])), "excluded|infeasible: the upper limit"),
    (dict(budget=2.0, limit_bounds={"biarticular": (0.8, 1.0)}), "limit bounds exclude the start: actuator "
                                                                    "'biarticular' has half-range 0.666667"),
    (dict(budget=-1.0), "budget must be a positive finite total output"),
    (dict(budget=2.0, limit_bounds={"wrist": (0, 1)}), r"unknown actuator 'wrist' in limit_bounds; actuators are "
                                                       r"\['shoulder', 'elbow', 'biarticular'\]"),
    (dict(budget=2.0, ties=[("shoulder",)]), "a tie needs at least two actuators"),
    (dict(budget=2.0, ties=[("shoulder", "elbow"), ("elbow", "biarticular")]), "appears in more than one tie"),
    (dict(budget=2.0, ties=[("shoulder", "shoulder")]), "a tie lists actuator 'shoulder' twice"),
    (dict(limit_bounds=([0, 0, 0], [1, 1, 1])), "limit_bounds need a budget"),
    (dict(), "nothing to optimise"),
    (dict(free_alignment={(0, "biarticular"): (0.0, 0.5)}), r"alignment bounds exclude the start: entry \(joint 0, "
                                                            r"actuator 'biarticular'\) is 1"),
    (dict(free_alignment={(2, "biarticular"): (0.0, 2.0)}), "joint 2 in free_alignment must be a row index 0..1"),
    (dict(free_alignment={(0, 2): (0.0, 2.0)}, fixed_column_norms=["elbow"]), "has no free entry"),
    (dict(budget=2.0, budget_weights=[1.0, 0.0, 1.0]), "budget_weights must be positive"),
])
def test_design_space_errors(kwargs, match):
    with pytest.raises(ValueDomainError, match=match):
        DesignSpace(case1(), **kwargs)


def test_tied_bounds_without_common_value():
    with pytest.raises(ValueDomainError, match="no common half-range: the largest lower bound 0.4 is above the "
                                               "smallest upper bound 0.3"):
        DesignSpace(case2(), budget=2.0, limit_bounds=([0.4, 0.0, 0.0], [0.6, 0.3, 2.0]), ties=[("shoulder", "elbow")])


# -- objectives --------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, kwargs, match", [
    (("MFF", "w_v"), {}, r"unknown measure 'MFF'; valid measures are \['MFE', 'DME', 'IME', 'velocity'\]"),
    (("MFE", "w_x"), {}, r"unknown index 'w_x'; valid indices are \['w_v', 'w_m', 'w_r', 'support'\]"),
    (("MFE", "w_v"), dict(representation="box"), r"unknown representation 'box'; valid representations are"),
    (("MFE", "w_v"), dict(aggregate="median"), r"unknown aggregate 'median'; valid aggregates are"),
    (("MFE", "w_m"), dict(representation="mvie"), "representation 'mvie' supports index 'w_v' only"),
    (("IME", "w_m"), {}, "the IME needs payload_mass"),
    (("DME", "w_m"), dict(payload_mass=0.5), "payload_mass is only used by the IME"),
    (("MFE", "support"), dict(representation="polytope"), "needs a direction"),
    (("MFE", "w_m"), dict(direction=[1, 0]), "direction is only used by index 'support'"),
    (("MFE", "w_m"), dict(aggregate="min", weights=np.ones(3)), "weights are not used by aggregate 'min'"),
    (("MFE", "w_m"), dict(aggregate="weighted"), "aggregate 'weighted' needs weights"),
    (("MFE", "w_m"), dict(failures=True), "failures=True needs representation 'polytope'"),
    (("velocity", "w_m"), {}, "measure 'velocity' needs representation 'polytope'"),
    (("MFE", "w_m"), dict(c_comp=0.0), "c_comp must be a positive finite number"),
])
def test_objective_errors(args, kwargs, match):
    with pytest.raises(ValueDomainError, match=match):
        Objective(*args, **kwargs)


def test_name_lists_are_the_documented_ones():
    assert MEASURES == ("MFE", "DME", "IME", "velocity")
    assert INDICES == ("w_v", "w_m", "w_r", "support")
    assert REPRESENTATIONS == ("ellipsoid", "mvie", "polytope")
    assert AGGREGATES == ("mean", "min", "geomean", "weighted")


# -- optimize_design arguments (no solver may run) ---------------------------------------------------------------------

SPACE = DesignSpace(case1(), budget=2.0)
OBJ = Objective("MFE", "w_m", "polytope", "mean")


@pytest.mark.parametrize("call, exc, match", [
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, solver="gurobi"), ValueDomainError,
     r"unknown solver 'gurobi'; valid solvers are \['auto', 'convex', 'cvxpy', 'nlp'\]"),
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, starts=0), ValueDomainError, "starts must be an integer >= 1"),
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, starts="4"), ArgumentTypeError,
     "starts must be an integer >= 1 .* got str '4'"),
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, seed=1.5), ArgumentTypeError, "seed must be an integer"),
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, max_iter=True), ArgumentTypeError,
     "max_iter must be a positive integer"),
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, tol="1e-8"), ArgumentTypeError, "tol must be a positive number"),
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, tol=-1.0), ValueDomainError, "tol must be a positive number"),
    (lambda: api.optimize_design(ARM, SPACE, Q, Objective("MFE", "w_m", "polytope", weights=np.ones(3))),
     ShapeError, r"objective weights must have one entry per posture \(7\), got 3"),
    (lambda: api.optimize_design(ARM, SPACE, Q, Objective("MFE", "support", "polytope", direction=[1, 0, 0])),
     ShapeError, "direction must have 2 entries"),
    (lambda: api.optimize_design(ARM, SPACE, Q[:, :1], OBJ), ShapeError, "must have shape"),
    (lambda: api.optimize_design(ARM, DesignSpace(Actuation(np.eye(3), [1, 1, 1]), budget=3.0), Q, OBJ), ShapeError,
     "must have 2 rows"),
    (lambda: api.optimize_design(ARM, SPACE, Q, Objective("MFE", "w_v", "ellipsoid"), solver="convex"),
     ValueDomainError, "solver 'convex' cannot solve this problem: the paper ellipsoid's w_v is not concave"),
    (lambda: api.optimize_design(ARM, SPACE, Q, Objective("velocity", "w_m", "polytope")), ValueDomainError,
     "needs speed_limits"),
    (lambda: api.optimize_design(ARM, SPACE, Q, OBJ, singular="ignore"), ValueDomainError,
     "singular must be 'raise' or 'skip'"),
    (lambda: api.pareto_front(ARM, SPACE, Q, OBJ, OBJ, n=1), ValueDomainError, "needs an integer n of 2 to"),
    (lambda: api.compare_topologies(ARM, {"a": case1()}, Q, OBJ, budget=2.0), ValueDomainError,
     "at least two candidates"),
    (lambda: api.compare_topologies(ARM, {"a": case1(), "b": conventional()}, Q, OBJ, c_comp={"c": 1.0}),
     ValueDomainError, "c_comp names unknown candidate 'c'"),
])
def test_errors_before_any_solver(no_solver, call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_singular_postures_raise_by_name_or_are_skipped():
    q = paper_sweep(7)
    q[2, 1] = 0.0  # stretched arm: J loses rank
    q[5, 1] = np.pi
    with pytest.raises(SingularPostureError, match=r"2 singular posture\(s\).*#2 q=\[0.523599, 0.0\]; #5"):
        api.optimize_design(ARM, SPACE, q, OBJ)
    res = api.optimize_design(ARM, SPACE, q, Objective("MFE", "w_m", "polytope", weights=np.arange(1.0, 8.0)),
                              singular="skip")
    assert res.skipped_postures == (2, 5) and res.n_postures == 5
    ref = api.optimize_design(ARM, SPACE, np.delete(q, [2, 5], axis=0),
                              Objective("MFE", "w_m", "polytope", weights=np.delete(np.arange(1.0, 8.0), [2, 5])))
    np.testing.assert_allclose(res.value, ref.value, rtol=1e-9)


def test_solver_failure_carries_status(monkeypatch):
    from manipulability.errors import SolverError

    space = DesignSpace(case1(), budget=2.0)
    prob = convex.build_convex_problem(space, OBJ, ARM.posture_data(Q))
    with pytest.raises(SolverError) as info:
        convex.solve_convex_problem(prob, max_iter=1)
    assert info.value.solver == "CLARABEL" and info.value.status == "MaxIterations"
    assert PAPER_C_COMP > 1


@pytest.mark.parametrize("bounds", [5, (0, 1, 2), "0-1"])
def test_compare_topologies_refuses_limit_bounds_that_are_not_a_pair(bounds):
    """limit_bounds=5 gave 'TypeError: cannot unpack non-iterable int object', (0, 1, 2) 'too many values'."""
    from manipulability.paper import case1, conventional, paper_arm
    from optimize import compare_topologies

    with pytest.raises(ValueDomainError, match=r"limit_bounds must be a \(lower, upper\) pair"):
        compare_topologies(paper_arm(), [conventional(), case1()], [[0.5, 1.0]], Objective("MFE", "w_m"),
                           limit_bounds=bounds)


@pytest.mark.parametrize("terms", [([Objective("MFE", "w_m"), Objective("DME", "w_m")], [1, 1]),
                                   (Objective("MFE", "w_m"),), ((Objective("MFE", "w_m"),),)])
def test_combine_refuses_what_is_not_objective_weight_pairs(terms):
    """combine([o1, o2], [1, 1]) gave 'TypeError: float() argument must be ...', combine((o,)) 'not enough values'."""
    from optimize import combine

    with pytest.raises(ValueDomainError, match=r"combine takes \(Objective, weight\) pairs"):
        combine(*terms)


def test_the_paper_module_exports_only_what_it_has():
    """``from manipulability.paper import *`` failed: __all__ listed main, which lives in manipulability.figures."""
    import manipulability.paper as paper

    assert all(hasattr(paper, name) for name in paper.__all__)


def test_a_design_problem_of_a_task_wider_than_the_arm_says_so():
    """A 3-D position task on a 2-joint arm was reported as '3 singular posture(s) ... pass singular='skip'', and
    with skip 'every posture is singular'; the cause is the task's dimension."""
    from pathlib import Path

    from manipulability import PinocchioArm
    from optimize.problem import design_problem

    urdf = Path(__file__).parent / "data" / "planar2.urdf"
    arm = PinocchioArm.from_urdf(str(urdf), "tip", task="position", gravity=[0.0, 0.0, 0.0])
    space = DesignSpace(conventional(), budget=2.0)
    for singular in ("raise", "skip"):
        with pytest.raises(ValueDomainError, match="the task has 3 dimensions and the arm 2 joints"):
            design_problem(arm, space, [[0.3, 1.0], [0.2, 0.5]], Objective("MFE", "w_m", "polytope"),
                           singular=singular)


def test_a_geometric_mean_that_is_zero_for_every_design_says_so():
    """Pull-only actuators and no load: the exact force set touches zero at every posture of every design (the
    origin is the image of the box corner u = 0), so the geomean of w_m is log(0) for all of them; Clarabel ran out
    of iterations ('MaxIterations (user_limit)', no limit set) and the user was told nothing useful."""
    act = Actuation(BIARTICULAR_ALIGNMENT, (np.zeros(3), np.ones(3)))
    space = DesignSpace(act, budget=1.5, limit_bounds=(0.1, 2))
    q = np.deg2rad([[30.0, 60.0], [30.0, 90.0]])
    worst = api.optimize_design(paper_arm(), space, q, Objective("MFE", "w_m", "polytope", "min"))
    assert worst.value == 0.0  # the independent fact: 0 is in every design's set, on its boundary
    with pytest.raises(ValueDomainError, match="the geometric mean of MFE polytope w_m is 0 for every design"):
        api.optimize_design(paper_arm(), space, q, Objective("MFE", "w_m", "polytope", "geomean"))
