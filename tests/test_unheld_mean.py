"""A mean over postures of the exact force set's w_m, where some designs cannot hold the arm, is the mean the library
reports (0 where a design cannot hold) and its certificate is for that mean.

A verifier found a "certified global" optimum of 3.7118 on a vertical arm where a design of the same space gives
4.9460: the solvers maximised the signed inradius, which counts a posture no design can hold below 0, and traded
real force at the other posture for it. The reference here is independent of the optimiser: each force polygon is
the hull of the torque box's corners mapped by J^-T (scipy ConvexHull), its inradius about zero force clamped at 0
as the library does, searched over a grid of the budget simplex and polished by Nelder-Mead."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull, QhullError

from references import best_clamped_mean_wm, clamped_mean_wm  # noqa: E402

from manipulability import Actuation, PlanarArm
from optimize import DesignSpace, Objective, optimize_design

A = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
CORNERS = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T  # the unit box's 8 corners
MEAN_W_M = Objective("MFE", "w_m", representation="polytope", aggregate="mean")


CASES = [  # (lengths, masses, budget, postures in deg): the verifier's arm, and three that give up a posture
    ([0.4, 0.3], [2.0, 1.2], 8.0, [[0, 30], [90, 60]]),
    ([0.35, 0.5], [1.5, 2.5], 12.0, [[-60, 40], [20, 120], [150, 80]]),
    ([0.5, 0.3], [2.5, 0.8], 9.0, [[0, 90], [45, 45], [-120, 150]]),
    ([0.3, 0.3], [1.0, 1.0], 4.0, [[-90, 20], [10, 100], [60, 60]]),
]


@pytest.mark.parametrize("lengths, masses, budget, angles", CASES)
def test_the_mean_of_w_m_where_postures_can_be_given_up_is_the_best_design_and_certified(lengths, masses, budget,
                                                                                          angles):
    arm = PlanarArm(lengths, masses, gravity=9.81)
    q = np.radians(angles)
    space = DesignSpace(Actuation(A, np.full(3, budget / 3)), budget=budget,
                        limit_bounds=([0.0] * 3, [budget] * 3))
    reference = best_clamped_mean_wm(arm, q, budget)
    for solver in ("auto", "cvxpy"):
        res = optimize_design(arm, space, q, MEAN_W_M, solver=solver, evaluate=False)
        assert clamped_mean_wm(arm, q, res.actuation.half_range) == pytest.approx(res.value, rel=1e-9, abs=1e-9)
        assert res.value >= reference * (1 - 1e-6) - 1e-9, solver  # no design of the search beats it
        assert res.certificate.kind == "global" and res.certificate.duality_gap <= 1e-6 * max(res.value, 1.0)


def test_a_mean_whose_postures_every_design_holds_keeps_the_solvers_own_certificate():
    """Without gravity zero force is inside every design's set: no subset search, no note."""
    arm = PlanarArm([0.4, 0.3], [2.0, 1.2], gravity=0.0)
    q = np.radians([[0, 30], [90, 60]])
    space = DesignSpace(Actuation(A, np.full(3, 8 / 3)), budget=8.0, limit_bounds=([0.0] * 3, [8.0] * 3))
    res = optimize_design(arm, space, q, MEAN_W_M, evaluate=False)
    assert res.certificate.kind == "global" and res.certificate.note == ""
    assert res.value >= best_clamped_mean_wm(arm, q, 8.0) * (1 - 1e-6)


@pytest.mark.parametrize("gravity", [9.81, 0.0])
def test_a_pareto_front_of_such_a_mean_is_not_called_certified(gravity):
    """The front's epsilon loop keeps the signed mean: under gravity, where designs give up postures, its points
    are reported as not certified (saying why); without gravity every design holds and they stay global."""
    from optimize import pareto_front

    arm = PlanarArm([0.4, 0.3], [2.0, 1.2], gravity=gravity)
    q = np.radians([[0, 30], [90, 60]])
    space = DesignSpace(Actuation(A, np.full(3, 8 / 3)), budget=8.0, limit_bounds=([0.0] * 3, [8.0] * 3))
    front = pareto_front(arm, space, q, MEAN_W_M, Objective("DME", "w_m", representation="polytope",
                                                            aggregate="min"), n=3)
    kinds = {p.certificate.kind for p in front.points}
    if gravity:
        assert kinds == {"local"} and all("signed mean" in p.certificate.note for p in front.points)
    else:
        assert kinds == {"global"} and all(p.certificate.note == "" for p in front.points)


def test_where_the_rows_are_not_at_hand_the_best_design_found_is_not_called_certified():
    """Free alignment (IPOPT): no subset search over listed rows; the best design of the postures given up in turn
    is reported, its value the library's, its certificate local, saying why."""
    from optimize.evaluate import objective_value

    arm = PlanarArm([0.4, 0.3], [2.0, 1.2], gravity=9.81)
    q = np.radians([[0, 30], [90, 60]])
    space = DesignSpace(Actuation(A, np.full(3, 8 / 3)), budget=8.0, limit_bounds=([0.0] * 3, [8.0] * 3),
                        free_alignment={(0, 2): (0.5, 1.5)})
    res = optimize_design(arm, space, q, MEAN_W_M, starts=4, evaluate=False)
    assert res.certificate.kind == "local" and "not concave in the limits" in res.certificate.note
    assert res.value == pytest.approx(objective_value(MEAN_W_M, arm, arm.posture_data(q), res.actuation), rel=1e-12)
    fixed = optimize_design(arm, DesignSpace(Actuation(A, np.full(3, 8 / 3)), budget=8.0,
                                             limit_bounds=([0.0] * 3, [8.0] * 3)), q, MEAN_W_M, evaluate=False)
    assert res.value >= fixed.value * (1 - 1e-6)  # the coefficient's range holds the fixed design's 1


def test_a_subset_that_does_not_solve_leaves_the_search_uncertified():
    """A reviewer's case: a node whose solve failed was dropped and the certificate stayed global ("gap 0, a
    search of 0 subsets" where the root itself failed)."""
    from manipulability.errors import SolverError
    from optimize import solvers
    from optimize.problem import design_problem
    from optimize.unheld import certify_mean

    arm = PlanarArm([0.4, 0.3], [2.0, 1.2], gravity=9.81)
    q = np.radians([[0, 30], [90, 60]])
    space = DesignSpace(Actuation(A, np.full(3, 8 / 3)), budget=8.0, limit_bounds=([0.0] * 3, [8.0] * 3))
    problem = design_problem(arm, space, q, MEAN_W_M)
    first = solvers.solve(problem, "auto")

    def failing(_sub):
        raise SolverError("made to fail", status="GaveUp")

    res = certify_mean(problem, first, failing)
    assert res.certificate.kind == "local" and "not all solved to a certificate" in res.certificate.note
    assert res.term_values[0] == pytest.approx(problem.evaluate(first.half_range)[0])


# -- a redundant arm: a design that gives up a posture may leave its force set empty ---------------------------------
A3 = np.array([[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0]])  # 3 joints, a bi-articular


def _section_mean(arm: PlanarArm, q: np.ndarray, r: np.ndarray) -> float | None:
    """The mean clamped inradius of the force polygons {f : J^T f + G = A u, |u| <= r} of a 3-joint arm, from the
    torque box's edges that cross the plane nu . (A u - G) = 0 (nu spans J's null space), mapped to forces; ``None``
    where a polygon is empty (the library does not evaluate that design)."""
    total = 0.0
    for qi in q:
        J, G = arm.jacobian(qi[None])[0], arm.gravity_torque(qi[None])[0]
        nu = np.linalg.svd(J)[2][-1]
        w, c = nu @ A3, nu @ G
        points = []
        for free in range(4):
            others = [i for i in range(4) if i != free]
            for signs in CORNERS:
                u = np.zeros(4)
                u[others] = signs * r[others]
                if abs(w[free]) > 1e-14 and abs(t := (c - w[others] @ u[others]) / w[free]) <= r[free] + 1e-12:
                    u[free] = t
                    points.append(np.linalg.lstsq(J.T, A3 @ u - G, rcond=None)[0])
        if not points:
            return None
        try:
            total += max(0.0, float(np.min(-ConvexHull(np.array(points)).equations[:, 2])))
        except QhullError:
            continue
    return total / len(q)


def test_a_redundant_arm_gives_up_postures_without_leaving_a_force_set_empty():
    """A reviewer's case, a 3-link vertical arm: the best designs give up three of four postures, and a subset solve
    that gave one up left its force set empty there (the library does not evaluate that design), so the search
    failed and reported 1.855 N, not certified, where random designs give 2.14 N. The sets' existence is now a row
    of each posture (the null-space part of the gravity torque): the optimum, 2.286 N, is certified and matches a
    search of the section polygons (grid of the budget simplex, Nelder-Mead)."""
    arm = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.2, 0.5], gravity=9.81)
    q = np.radians([[0, 30, 20], [90, 60, -30], [-45, 90, 45], [30, -60, 60]])
    budget = 14.0
    space = DesignSpace(Actuation(A3, np.full(4, budget / 4)), budget=budget, limit_bounds=([0.0] * 4, [budget] * 4))

    def value(x):
        r = np.array([*x, budget - sum(x)])
        v = _section_mean(arm, q, r) if np.all(r >= 0) else None
        return -1.0 if v is None else v

    grid = np.linspace(0.0, budget, 15)
    points = sorted(((value(x), x) for x in itertools.product(grid, repeat=3) if sum(x) <= budget),
                    key=lambda t: -t[0])[:4]
    reference = max([points[0][0]] + [-minimize(lambda v: -value(v), x, method="Nelder-Mead",
                                                options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 3000}).fun
                                      for _, x in points])
    for solver in ("auto", "cvxpy"):
        res = optimize_design(arm, space, q, MEAN_W_M, solver=solver, evaluate=False)
        assert _section_mean(arm, q, res.actuation.half_range) == pytest.approx(res.value, rel=1e-9), solver
        assert res.value >= reference * (1 - 1e-7), solver
        assert res.certificate.kind == "global", (solver, res.certificate)


def test_a_start_design_the_library_cannot_evaluate_does_not_stop_the_optimiser():
    """A reviewer's case: a feasible space was refused ("the MFE set is empty at posture 1") because its start
    design's set was empty there; the start is only where the solvers begin. Here the start [1, 1, 1, 11] leaves
    posture 3's set empty; the optimum is the one found from an equal split, and the start's value is not a number."""
    arm = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.2, 0.5], gravity=9.81)
    q = np.radians([[0, 30, 20], [90, 60, -30], [-45, 90, 45], [30, -60, 60]])
    bounds = ([0.0] * 4, [14.0] * 4)
    weak = DesignSpace(Actuation(A3, [1.0, 1.0, 1.0, 11.0]), budget=14.0, limit_bounds=bounds)
    equal = DesignSpace(Actuation(A3, np.full(4, 3.5)), budget=14.0, limit_bounds=bounds)
    res = optimize_design(arm, weak, q, MEAN_W_M, evaluate=False)
    ref = optimize_design(arm, equal, q, MEAN_W_M, evaluate=False)
    assert res.value == pytest.approx(ref.value, rel=1e-8) and res.certificate.kind == "global"
    assert np.isnan(res.start_value) and res.improvement_over_start is None


def _holds_all(arm: PlanarArm, q: np.ndarray, budget: float) -> bool:
    """Whether some split of ``budget`` over the four actuators of :data:`A3` (limits from 0) holds the arm at every
    posture of ``q`` with some tip force: an LP (HiGHS) in the limits r, and per posture the actuator torques u and a
    force f with A u - G = J^T f, |u| <= r."""
    N, m = len(q), A3.shape[1]
    nv = m + N * (m + 2)  # r, then (u, f) per posture
    a_eq, b_eq, a_ub = [np.r_[np.ones(m), np.zeros(nv - m)]], [budget], []
    for p, qi in enumerate(q):
        J, G = arm.jacobian(qi[None])[0], arm.gravity_torque(qi[None])[0]
        u, f = m + p * (m + 2), m + p * (m + 2) + m
        for j in range(3):
            row = np.zeros(nv)
            row[u: u + m], row[f: f + 2] = A3[j], -J[:, j]
            a_eq.append(row)
            b_eq.append(G[j])
        for i in range(m):
            for s in (1.0, -1.0):  # s u_i - r_i <= 0
                row = np.zeros(nv)
                row[u + i], row[i] = s, -1.0
                a_ub.append(row)
    res = linprog(np.zeros(nv), A_ub=np.array(a_ub), b_ub=np.zeros(len(a_ub)), A_eq=np.array(a_eq), b_eq=b_eq,
                  bounds=[(0, None)] * m + [(None, None)] * (nv - m), method="highs")
    return res.status == 0


def test_a_budget_at_which_each_posture_but_not_every_one_can_be_held_is_refused_in_words():
    """A budget of 2.8 N m holds either posture alone but not both with one split (an LP of the limits, torques and
    forces); every solver said "PrimalInfeasible" or "IPOPT failed from all 16 starts" instead of why."""
    arm = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.2, 0.5], gravity=9.81)
    q = np.radians([[41.5, -41.9, 179.0], [173.1, 66.8, 54.2]])
    assert not _holds_all(arm, q, 2.8) and _holds_all(arm, q[:1], 2.8) and _holds_all(arm, q[1:], 2.8)
    assert _holds_all(arm, q, 3.0)
    space = DesignSpace(Actuation(A3, np.full(4, 0.7)), budget=2.8, limit_bounds=([0.0] * 4, [2.8] * 4))
    mvie = Objective("MFE", "w_v", representation="mvie", aggregate="mean")
    for objective, solver in ((MEAN_W_M, "auto"), (MEAN_W_M, "cvxpy"), (MEAN_W_M, "ipopt"), (mvie, "auto")):
        with pytest.raises(ValueError, match="at every posture at once") as err:
            optimize_design(arm, space, q, objective, solver=solver, evaluate=False)
        assert "\n" not in str(err.value)
    held = DesignSpace(Actuation(A3, np.full(4, 0.75)), budget=3.0, limit_bounds=([0.0] * 4, [3.0] * 4))
    assert optimize_design(arm, held, q, mvie, solver="auto", evaluate=False).value > 0  # was "the set is empty"


@pytest.mark.parametrize("budget", [6.0, 9.0])
def test_an_optimum_against_a_holding_row_is_a_design_the_library_evaluates(budget):
    """The verifier's budget sweep of the 2.286 N arm: at 6 N m the optimum pressed on a holding row (-2e-14 by
    rounding) and the library then found its set empty; at 9 N m every subset solve failed the same way and 0 N was
    reported, "local", where a design of 8 N m scaled up gives 0.12 N (larger limits only grow each force set). The
    solvers keep the rows 1e-9 clear and price that in the gap."""
    arm = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.2, 0.5], gravity=9.81)
    q = np.radians([[0, 30, 20], [90, 60, -30], [-45, 90, 45], [30, -60, 60]])
    space = DesignSpace(Actuation(A3, np.full(4, budget / 4)), budget=budget, limit_bounds=([0.0] * 4, [budget] * 4))
    smaller = DesignSpace(Actuation(A3, np.full(4, 2.0)), budget=8.0, limit_bounds=([0.0] * 4, [8.0] * 4))
    for solver in ("auto", "cvxpy"):
        res = optimize_design(arm, space, q, MEAN_W_M, solver=solver, evaluate=False)
        assert res.certificate.kind == "global", (solver, res.certificate)
        assert _section_mean(arm, q, res.actuation.half_range) == pytest.approx(res.value, rel=1e-9, abs=1e-12)
        if budget > 8.0:
            r8 = optimize_design(arm, smaller, q, MEAN_W_M, solver=solver, evaluate=False).actuation.half_range
            scaled = _section_mean(arm, q, r8 * budget / 8.0)
            assert scaled is not None and scaled > 0.1 and res.value >= scaled * (1 - 1e-7), solver
