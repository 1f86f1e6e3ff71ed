"""The contract of every registered solver (optimize.solvers): on each problem it supports (as its ``supports``
says) it returns a Solution of its own name whose design lies in the design space and whose values agree with the
library's evaluation of that design (optimize.evaluate.objective_value), and the solvers agree with each other on the
optimum: the global ones (the fast path, cvxpy + Clarabel) to 1e-6 relative, IPOPT (local; here from the start design
alone) to 1e-4."""

import types

import numpy as np
import pytest

from manipulability.errors import SolverError, ValueDomainError
from manipulability.paper import PAPER_C_COMP, case1, paper_arm, paper_sweep
from optimize import solvers
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value
from optimize.objectives import Objective, combine
from optimize.problem import design_problem
from optimize.solution import Solution

ARM = paper_arm()
SPACE = DesignSpace(case1(), budget=2.0)
Q = paper_sweep(9)
GLOBAL_RTOL, LOCAL_RTOL = 1e-6, 1e-4
WEIGHTS = np.linspace(1.0, 3.0, len(Q))

OBJECTIVES = {
    "MFE polytope w_m mean": Objective("MFE", "w_m", "polytope", "mean"),
    "DME polytope w_m min": Objective("DME", "w_m", "polytope", "min"),
    "MFE ellipsoid w_m mean": Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=PAPER_C_COMP),
    "MFE ellipsoid w_m min": Objective("MFE", "w_m", "ellipsoid", "min", c_comp=PAPER_C_COMP),
    "DME ellipsoid w_m geomean": Objective("DME", "w_m", "ellipsoid", "geomean", c_comp=PAPER_C_COMP),
    "MFE polytope support weighted": Objective("MFE", "support", "polytope", "weighted", weights=WEIGHTS,
                                               direction=np.array([1.0, 0.0])),
    "DME polytope w_m geomean": Objective("DME", "w_m", "polytope", "geomean"),
    "DME mvie w_v geomean": Objective("DME", "w_v", "mvie", "geomean"),  # not on the fast path
    "MFE ellipsoid w_v mean": Objective("MFE", "w_v", "ellipsoid", "mean", c_comp=PAPER_C_COMP),  # IPOPT only
    "combined MFE ellipsoid + DME polytope": combine(
        (Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=PAPER_C_COMP), 1.0),
        (Objective("DME", "w_m", "polytope", "mean"), 0.5)),
}


def _score(problem, term_values) -> float:
    """The objective from evaluated term values: the value itself, or sum(lambda log(f / f_start)) combined."""
    if not problem.combined:
        return float(term_values[0])
    start = problem.references[0]
    return float(sum(lam * np.log(v / s) for lam, v, s in zip(problem.objective.lambdas, term_values, start)))


@pytest.mark.parametrize("name", list(OBJECTIVES))
def test_every_supporting_solver_keeps_the_contract(name):
    problem = design_problem(ARM, SPACE, Q, OBJECTIVES[name], starts=1)
    supporting = [s for s in solvers.REGISTRY if s.supports(problem) is None]
    answers = {}
    for solver in supporting:
        sol = solver.solve(problem)
        assert sol is not None, f"{solver.NAME} gave up on {name}"  # allowed by the registry, not on these problems
        assert isinstance(sol, Solution) and sol.backend == solver.NAME and sol.is_optimal()
        local = not getattr(solver, "GLOBAL", True)  # a solver module says GLOBAL = False when its optima are local
        assert sol.certificate.kind == ("local" if local else "global")
        np.testing.assert_allclose(SPACE.budget_weights @ sol.half_range, 2.0, rtol=1e-8)
        act = SPACE.actuation(sol.half_range, sol.alignment_values)
        evaluated = [objective_value(o, ARM, problem.data, act) for o in problem.terms]
        np.testing.assert_allclose(sol.term_values, evaluated, rtol=1e-9)
        if not problem.combined:  # a combined value is on each back end's own scale; its terms are checked above
            rtol = LOCAL_RTOL if local else GLOBAL_RTOL
            np.testing.assert_allclose(sol.value, evaluated[0], rtol=rtol)
        answers[solver.NAME] = (_score(problem, evaluated), local)
    certified = [v for v, local in answers.values() if not local]
    best = max(certified) if certified else max(v for v, _ in answers.values())
    for solver_name, (value, local) in answers.items():
        np.testing.assert_allclose(value, best, rtol=LOCAL_RTOL if local else GLOBAL_RTOL, atol=1e-12,
                                   err_msg=f"{name}: {solver_name}")


def test_worst_case_over_many_postures_by_constraint_generation():
    """Above WORST_CASE_SUBSET_ABOVE postures the cvxpy solver solves a worst case on a subset of them (exact): the
    same optimum as the fast path's, with the subset in its extras."""
    from optimize.solvers import cvxpy_clarabel, fast

    q = paper_sweep(cvxpy_clarabel.WORST_CASE_SUBSET_ABOVE + 5)
    problem = design_problem(ARM, SPACE, q, Objective("MFE", "w_m", "ellipsoid", "min", c_comp=PAPER_C_COMP))
    sub, ref = cvxpy_clarabel.solve(problem), fast.solve(problem)
    assert ref is not None
    assert sub.extras["subset"].size < len(q)
    act = SPACE.actuation(sub.half_range)
    np.testing.assert_allclose(sub.term_values[0], objective_value(problem.objective, ARM, problem.data, act),
                               rtol=1e-12)
    np.testing.assert_allclose(sub.term_values[0], ref.term_values[0], rtol=GLOBAL_RTOL)


def _fake(name, answer=None, why=None):
    return types.SimpleNamespace(NAME=name, supports=lambda problem: why, solve=lambda problem, **_: answer)


def test_dispatch_order_giving_up_and_reasons(monkeypatch):
    """One dispatch: ``auto`` tries the registry in order, a solver that gives up (None) hands on to the next, a
    registry name selects that solver alone, and a problem no solver supports names every reason."""
    problem = design_problem(ARM, SPACE, Q, OBJECTIVES["MFE polytope w_m mean"])
    real = solvers.solve(problem, "cvxpy_clarabel")
    assert real.solver == "CLARABEL" and real.backend == "cvxpy_clarabel"
    monkeypatch.setattr(solvers, "REGISTRY", (_fake("quits"), _fake("no", why="never"), _fake("last", answer=real)))
    monkeypatch.setattr(solvers, "ALIASES", {"auto": ("quits", "no", "last")})
    assert [s.NAME for s in solvers.select(problem)] == ["quits", "last"]
    assert solvers.solve(problem) is real
    with pytest.raises(ValueDomainError, match="solver 'no' cannot solve this problem: never"):
        solvers.solve(problem, "no")
    with pytest.raises(SolverError, match=r"every solver gave up: \['quits'\]"):
        solvers.solve(problem, "quits")
    monkeypatch.setattr(solvers, "REGISTRY", (_fake("a", why="why a"), _fake("b", why="why b")))
    monkeypatch.setattr(solvers, "ALIASES", {"auto": ("a", "b")})
    with pytest.raises(ValueDomainError, match="no back end solves this problem: a: why a; b: why b"):
        solvers.solve(problem)
