"""CasADi + IPOPT multi-start (:mod:`optimize.nlp`): free alignment, every index of the paper ellipsoid, polytope
volume and isotropy, combinations. A best local optimum."""

from __future__ import annotations

from .. import nlp
from ..problem import DesignProblem
from ..solution import Certificate, Solution

NAME = "ipopt"


def supports(problem: DesignProblem) -> str | None:
    """Why the NLP does not take ``problem`` (:func:`optimize.nlp.nlp_support`), or ``None``."""
    return nlp.nlp_support(problem.space, problem.objective, problem.data, problem.constraint)


def solve(problem: DesignProblem, *, epsilon: float | None = None, ends=None, previous=None,
          starts: int | None = None, seed: int | None = None, **_) -> Solution:
    """The best of the multi-start IPOPT runs (the NLP built once per problem; ``epsilon`` the Pareto bound).
    ``previous`` and the constraint's optimum ``ends[1]`` are tried first; ``starts`` and ``seed`` override the
    problem's."""
    if NAME not in problem.cache:
        problem.cache[NAME] = nlp.build_nlp_problem(problem.space, problem.objective, problem.data,
                                                    constraint_objective=problem.constraint, **problem.options)
    initial = None if previous is None else [(s.half_range, s.alignment_values) for s in (previous, ends[1])]
    sol = nlp.solve_nlp_problem(problem.cache[NAME], starts=starts or problem.starts,
                                seed=problem.seed if seed is None else seed, epsilon=epsilon, initial=initial)
    failed = tuple(s.status for s in sol.starts if not s.success)
    cert = Certificate("local", starts=len(sol.starts), starts_at_best=sol.n_at_best, failed_starts=failed)
    return Solution(sol.half_range, sol.alignment_values, sol.value,
                    problem.evaluate(sol.half_range, sol.alignment_values), sol.status, "IPOPT", NAME, sol.iterations,
                    cert, {"starts": sol.starts})
