"""The cvxpy + Clarabel formulations of :mod:`optimize.convex` (fixed alignment, free limits): polytope LPs, MVIE
log-det, the paper ellipsoid's w_m; worst cases over many postures by constraint generation over postures."""

from __future__ import annotations

import logging
from functools import partial

from .. import convex
from ..evaluate import posture_values
from ..objectives import Objective
from ..problem import DesignProblem
from ..solution import Certificate, Solution
from .cutting_plane import enumeration_reason

NAME = "cvxpy_clarabel"

#: Worst-case ("min") objectives over more postures than this are solved by constraint generation over postures
#: (:func:`optimize.convex.solve_worst_case`, exact): the solver sees only the postures that matter.
WORST_CASE_SUBSET_ABOVE = 40

log = logging.getLogger(__name__)


def supports(problem: DesignProblem) -> str | None:
    """Why the convex formulations do not take ``problem`` (:func:`optimize.convex.convex_support`), or ``None``."""
    if (why := enumeration_reason(problem)) is not None:
        return why
    return convex.convex_support(problem.space, problem.objective, problem.data, problem.constraint)


def solve(problem: DesignProblem, *, epsilon: float | None = None, front: bool = False, **_) -> Solution:
    """The optimum by Clarabel (with a constraint: the problem with the bound as a Parameter, built once and re-solved
    at each ``epsilon``; ``None`` leaves the bound at its lowest). A worst case over many postures, outside a
    Pareto ``front`` and with the default options, is solved by constraint generation over postures."""
    space, data, o, opts = problem.space, problem.data, problem.objective, problem.options
    if problem.constraint is not None:
        if NAME not in problem.cache:
            problem.cache[NAME] = convex.build_convex_problem(space, o, data, constraint_objective=problem.constraint)
        built = problem.cache[NAME]
        if epsilon is None:
            epsilon = 1e-300 if built.epsilon_log else -1e30
        return _solution(problem, convex.solve_convex_problem(built, epsilon=epsilon, **opts))
    if not front and not opts and isinstance(o, Objective) and convex.worst_case_supported(o) \
            and data.n_postures > WORST_CASE_SUBSET_ABOVE:
        wc = convex.solve_worst_case(space, o, data, partial(_posture_values, problem, o))
        log.info("worst case over %d postures solved on %d of them in %d rounds", data.n_postures, wc.subset.size,
                 wc.rounds)  # wc.value: the optimum's worst case over all postures
        return _solution(problem, wc.solution, (wc.value,), subset=wc.subset, rounds=wc.rounds)
    return _solution(problem, convex.solve_convex_problem(convex.build_convex_problem(space, o, data), **opts))


def _posture_values(problem: DesignProblem, o: Objective, half_range):
    return posture_values(o, problem.arm, problem.data, problem.space.actuation(half_range))


def _solution(problem: DesignProblem, sol: convex.ConvexSolution, term_values=None, **extras) -> Solution:
    a = problem.space.alignment_values()
    cert = Certificate("global", duality_gap=sol.duality_gap, relative_gap=sol.relative_gap)
    return Solution(sol.half_range, a, sol.value, term_values or problem.evaluate(sol.half_range, a), sol.status,
                    "CLARABEL", NAME, sol.iterations, cert,
                    dict(primal_objective=sol.primal_objective, dual_objective=sol.dual_objective, **extras))
