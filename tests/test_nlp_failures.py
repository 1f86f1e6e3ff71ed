"""Two failures of the NLP back end (CasADi + IPOPT) that users met, each reproduced through the public API and
checked against references written here: the library's own evaluation of the returned design, random designs of the
budget simplex (with a local search on the library's values from the best of them), and LPs (scipy's HiGHS).

1. The P-form ellipsoid of a redundant arm (DME and IME of a 3-link planar arm, k = 2 < n = 3) failed from every
   start: its shape inverted :math:`A^{+T}L^{-2}A^+`, whose entries blow up as a half-range nears its floor.
2. The exact set's isotropy (MFE polytope w_r) under gravity failed with "Infeasible_Problem_Detected" where no
   design of the space holds the arm with F = 0 inside its force set (w_r is 0 there for every design); it now says
   so, naming the postures, and the hints of the study runner no longer blame the bounds or suggest what the
   problem already has.
"""

from __future__ import annotations

import numpy as np
import pytest
from references import THREE_LINK_ALIGNMENT, three_link
from scipy.optimize import linprog, minimize

from manipulability import Actuation, PlanarArm
from manipulability.ellipsoids import ellipsoid_indices
from manipulability.errors import ValueDomainError
from manipulability.paper import BIARTICULAR_ALIGNMENT, paper_arm
from optimize import nlp
from optimize.api import optimize_design
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value
from optimize.objectives import Objective
from optimize.study.runner import failure_hint

Q3 = np.array([[0.3, 0.8, -0.5], [0.1, 1.2, 0.4], [-0.4, 0.6, 0.9]])
BUDGET = 60.0


def _space3(lower: float | None = None) -> DesignSpace:
    start = Actuation(THREE_LINK_ALIGNMENT, np.full(6, 10.0))
    bounds = None if lower is None else {j: (lower, BUDGET) for j in range(6)}
    return DesignSpace(start, budget=BUDGET, limit_bounds=bounds)


def _simplex(n: int, m: int, total: float, seed: int = 0) -> np.ndarray:
    """Random designs of the budget simplex, with its vertices and edge midpoints, each half-range at least 1e-6 of
    the total (the NLP's floor where a term divides by the half-ranges)."""
    rng = np.random.default_rng(seed)
    eye = np.eye(m)
    edges = [(eye[i] + eye[j]) / 2 for i in range(m) for j in range(i + 1, m)]
    shares = np.vstack([rng.dirichlet(np.ones(m), n), rng.dirichlet(np.full(m, 0.3), n), eye, edges])
    return total * (shares * (1 - m * 1e-6) + 1e-6)


def _best_by_search(value, designs: np.ndarray, total: float, refine: int = 3) -> float:
    """The best library value over ``designs``, then SLSQP on the simplex from the ``refine`` best of them."""
    values = np.array([value(r) for r in designs])
    best = float(np.max(values))
    for r0 in designs[np.argsort(values)[-refine:]]:
        res = minimize(lambda r: -value(np.maximum(r, 1e-6 * total)), r0, method="SLSQP",
                       bounds=[(1e-6 * total, total)] * r0.size,
                       constraints=[{"type": "eq", "fun": lambda r: np.sum(r) - total}], options={"maxiter": 60})
        best = max(best, value(np.maximum(res.x, 1e-6 * total)))
    return best


# -- 1. the P-form ellipsoid of a redundant arm ------------------------------------------------------------------

@pytest.mark.parametrize("measure", ["DME", "IME"])
def test_p_form_shape_is_exact_as_a_half_range_nears_its_floor(measure):
    """The cause: the NLP's P-form w_v at designs with one half-range from 1 down to 1e-6 equals the library's
    (before the fix it was 0.6 % off at 1e-3 and 1e-5 of it at 1e-5, so IPOPT climbed a false slope into the floor)."""
    arm, payload = three_link(), 0.5 if measure == "IME" else None
    obj = Objective(measure, "w_v", representation="ellipsoid", payload_mass=payload)
    term = nlp.build_nlp_problem(_space3(), obj, arm.posture_data(Q3)).terms[0]
    for small in (1.0, 1e-2, 1e-3, 1e-4, 1e-6):
        r = np.array([small, 11.6, 14.2, 12.8, 12.4, 9.0])
        ours = np.array(term.fun.map(3)(r, np.zeros(0), np.zeros((0, 3)), term.const)[0]).ravel()
        lib = ellipsoid_indices(arm, Actuation(THREE_LINK_ALIGNMENT, r), Q3, measure=measure,
                                payload_mass=payload).w_v
        np.testing.assert_allclose(ours, lib, rtol=1e-9)


@pytest.mark.parametrize("measure,index,aggregate", [("DME", "w_v", "min"), ("IME", "w_m", "min"),
                                                     ("DME", "w_m", "mean"), ("IME", "w_v", "mean")])
def test_p_form_ellipsoid_of_a_redundant_arm_is_solved(measure, index, aggregate):
    """IPOPT solves the redundant arm's DME / IME ellipsoid (failed from every start before); its objective is the
    library's value of its design, and no random design of the budget simplex, nor a local search from the best of
    them on the library's values, does better (1e-6). "min" is not concave in the limits: no convex back end takes
    it, and the convex back ends take no P-form at all."""
    arm, payload = three_link(), 0.5 if measure == "IME" else None
    obj = Objective(measure, index, representation="ellipsoid", aggregate=aggregate, payload_mass=payload)
    data = arm.posture_data(Q3)
    res = optimize_design(arm, _space3(), Q3, obj, solver="ipopt", starts=4, evaluate=False)
    assert res.is_optimal()
    lib = objective_value(obj, arm, data, res.actuation)
    assert res.value == pytest.approx(lib, rel=1e-8)

    def value(r):
        return objective_value(obj, arm, data, Actuation(THREE_LINK_ALIGNMENT, r))

    assert _best_by_search(value, _simplex(150, 6, BUDGET), BUDGET) <= lib * (1 + 1e-6)


def test_p_form_isotropy_is_the_librarys_and_unchanged_where_it_worked():
    """w_r of the P-form: with the limits bounded below (a well-posed problem, which IPOPT solved before too) the
    optimum is the library's value of its design and beats the random designs (1e-6); the NLP's value never exceeds
    the library's (before, its rows vanished with the set and it claimed w_r = 1 at designs of 0.58)."""
    arm, obj = three_link(), Objective("DME", "w_r", representation="ellipsoid", aggregate="mean")
    data, space = arm.posture_data(Q3), _space3(lower=1.0)
    problem = nlp.build_nlp_problem(space, obj, data)
    sol = nlp.solve_nlp_problem(problem, starts=4)
    for run in sol.starts:
        if run.success:
            assert run.goal == pytest.approx(objective_value(obj, arm, data, Actuation(THREE_LINK_ALIGNMENT,
                                                                                       run.half_range)), rel=1e-8)
    designs = [r for r in _simplex(300, 6, BUDGET) if np.all(r >= 1.0)]
    best = max(objective_value(obj, arm, data, Actuation(THREE_LINK_ALIGNMENT, r)) for r in designs)
    assert best <= sol.value * (1 + 1e-6)


# -- 2. the exact set's isotropy under gravity -------------------------------------------------------------------

def _holdable(A, g, space: DesignSpace) -> bool:
    """Whether some design of the space holds torque ``g`` with an actuator force inside its box (scipy LP over the
    half-ranges r and forces u: A u = g, |u_j - rho_j r_j| <= r_j, the budget and the bounds)."""
    n, m = A.shape
    rho = space.centre_ratio
    # variables [r (m), u (m)]: u_j - (rho_j + 1) r_j <= 0, (rho_j - 1) r_j - u_j <= 0
    a_ub = np.block([[-np.diag(rho + 1), np.eye(m)], [np.diag(rho - 1), -np.eye(m)]])
    a_eq = np.vstack([np.hstack([np.zeros((n, m)), A]), np.append(space.budget_weights, np.zeros(m))])
    res = linprog(np.zeros(2 * m), A_ub=a_ub, b_ub=np.zeros(2 * m), A_eq=a_eq, b_eq=np.append(g, space.budget),
                  bounds=list(zip(space.lower, space.upper)) + [(None, None)] * m, method="highs")
    return res.status == 0


def _cables_case():
    """A 2-link arm under gravity with five pull-only cables whose shoulder moment arms are all flexing (>= 0): past
    the vertical the shoulder's gravity torque changes sign and no cable can hold it."""
    arm = PlanarArm([0.3, 0.27], [1.8, 1.2], gravity=9.81)
    A = np.array([[0.04, 0.03, 0.0, 0.0, 0.03], [0.0, 0.0, 0.025, -0.02, 0.02]])
    start = Actuation(A, (np.zeros(5), np.full(5, 400.0)))
    space = DesignSpace(start, budget=1000.0, limit_bounds={j: (50.0 if j < 4 else 0.0, 1200.0) for j in range(5)})
    q = np.radians([[20.0, 40.0], [60.0, 60.0], [120.0, 30.0], [150.0, 60.0]])
    return arm, A, space, q


def _paper_case():
    """The paper's arm in a vertical plane (9.81 m/s^2) from case 1 (2/3 each, total 2): no split holds it."""
    start = Actuation(BIARTICULAR_ALIGNMENT, [2 / 3] * 3)
    return paper_arm(gravity=9.81), BIARTICULAR_ALIGNMENT, DesignSpace(start, budget=2.0), \
        np.radians([[30.0, 30.0], [30.0, 90.0], [30.0, 150.0]])


@pytest.mark.parametrize("case", [_paper_case, _cables_case], ids=["paper-case1", "pull-only-cables"])
@pytest.mark.parametrize("aggregate", ["min", "mean"])
def test_isotropy_where_no_design_holds_the_arm_names_the_postures(case, aggregate):
    """Where no design of the space holds the arm (an independent LP over every design and force of the box), the
    origin is outside every design's force set and w_r is 0 there for every design: IPOPT reported
    "Infeasible_Problem_Detected" from every start; the NLP now says so, naming exactly those postures, and the
    study hint for the message is the holding one."""
    arm, A, space, q = case()
    data = arm.posture_data(q)
    unheld = [p for p in range(len(q)) if not _holdable(A, data.gravity[p], space)]
    assert unheld  # the case is what it says
    obj = Objective("MFE", "w_r", representation="polytope", aggregate=aggregate)
    with pytest.raises(ValueDomainError, match=r"operating point .* at postures \[([0-9, ]+)\]") as caught:
        optimize_design(arm, space, q, obj, solver="ipopt", starts=2, evaluate=False)
    named = caught.value.args[0].split("at postures [")[1].split("]")[0]
    assert [int(p) for p in named.split(",")] == unheld
    assert "hold the arm" in failure_hint(str(caught.value))


def test_isotropy_under_gravity_where_designs_hold_the_arm_is_solved():
    """The paper's arm under gravity with a budget that holds it: worst-case isotropy of the exact set; IPOPT's
    objective is the library's value of its design, and no random design of the budget simplex beats it (1e-6)."""
    arm = paper_arm(gravity=9.81)
    q = np.radians([[30.0, t] for t in (20.0, 60.0, 100.0, 140.0)])
    space = DesignSpace(Actuation(BIARTICULAR_ALIGNMENT, [10.0] * 3), budget=30.0)
    data = arm.posture_data(q)
    for aggregate in ("min", "mean"):
        obj = Objective("MFE", "w_r", representation="polytope", aggregate=aggregate)
        res = optimize_design(arm, space, q, obj, solver="ipopt", starts=4, evaluate=False)
        lib = objective_value(obj, arm, data, res.actuation)
        assert res.value == pytest.approx(lib, rel=1e-7)
        best = max(objective_value(obj, arm, data, Actuation(BIARTICULAR_ALIGNMENT, r))
                   for r in _simplex(200, 3, 30.0))
        assert best <= lib * (1 + 1e-6)


# -- the study runner's hints ------------------------------------------------------------------------------------

def test_infeasible_hint_tells_a_solver_failure_from_infeasible_bounds():
    ipopt = failure_hint("IPOPT failed from all 16 starts: ['Infeasible_Problem_Detected'] (solver status "
                         "Infeasible_Problem_Detected)")
    assert "admit no design" not in ipopt and "not infeasible bounds" in ipopt and "solver.starts" in ipopt
    bounds = failure_hint("budget 5 is infeasible: the upper limit bounds sum to only 3")
    assert "admit no design" in bounds
    assert "admit no design" in failure_hint("a total output of 5 cannot be met: the limit bounds ...")


def test_unsolved_hint_does_not_suggest_what_the_problem_has():
    text = "no back end solves this problem: fast: ...; ipopt: polytope w_r of a redundant arm's MFE is not supported"
    polytope = [Objective("MFE", "w_r", representation="polytope")]
    ellipsoid = [Objective("MFE", "w_v", representation="ellipsoid")]
    assert "representation: polytope" not in failure_hint(text, polytope)
    assert "w_m" in failure_hint(text, polytope)
    assert "representation: polytope" in failure_hint(text, ellipsoid)
    assert "representation: polytope" in failure_hint(text, ellipsoid + polytope)
    assert "representation: polytope" in failure_hint(text)


def test_clarabel_primal_infeasible_hints_at_holding_not_at_the_bounds():
    """A 32-link arm under gravity whose budget cannot hold it: Clarabel's PrimalInfeasible was read as infeasible
    bounds ("widen the limit bounds"), which the design space had already checked; the hint is now the holding."""
    hint = failure_hint("Clarabel did not solve the design problem: status PrimalInfeasible (solver CLARABEL)")
    assert "admit no design" not in hint and "hold the arm at every posture" in hint and "budget" in hint
