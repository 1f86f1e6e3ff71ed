"""CasADi + IPOPT multi-start (:mod:`optimize.nlp`): free alignment, every index of the paper ellipsoid, polytope
volume and isotropy, combinations. A best local optimum."""

from __future__ import annotations

import numpy as np

from manipulability.errors import DesignError

from .. import nlp
from ..problem import DesignProblem
from ..solution import Certificate, Solution
from .cutting_plane import enumeration_reason

NAME = "ipopt"
#: whether its answers carry a global certificate (multi-start IPOPT: a best local optimum)
GLOBAL = False


def supports(problem: DesignProblem) -> str | None:
    """Why the NLP does not take ``problem`` (:func:`optimize.nlp.nlp_support`), or ``None``."""
    if (why := enumeration_reason(problem)) is not None:
        return why
    return nlp.nlp_support(problem.space, problem.objective, problem.data, problem.constraint)


def warm_starts(previous=None, ends=None) -> list[tuple[np.ndarray, np.ndarray]]:
    """The warm starts of a Pareto point, in the order tried: the ``previous`` point's design, then the optimum of
    the constraint alone (``ends[1]``, the far end of the front, which meets every bound), each once."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for s in (previous, None if ends is None else ends[1]):
        if s is None:
            continue
        design = (np.asarray(s.half_range, dtype=float), np.asarray(s.alignment_values, dtype=float))
        if not any(np.array_equal(design[0], r) and np.array_equal(design[1], a) for r, a in out):
            out.append(design)
    return out


def solve(problem: DesignProblem, *, epsilon: float | None = None, ends=None, previous=None,
          starts: int | None = None, seed: int | None = None, initial=None, label: str = "", **_) -> Solution:
    """The best of the multi-start IPOPT runs (the NLP built once per problem; ``epsilon`` the Pareto bound).

    ``starts`` (default the problem's) is the number of IPOPT runs in all: the warm starts first (``initial``
    designs, else :func:`warm_starts` of ``previous`` and ``ends``), at most ``starts`` of them, then seeded designs
    of the space (:meth:`~optimize.design_space.DesignSpace.starting_designs`) up to the count. ``seed`` overrides
    the problem's; ``label`` prefixes the progress reports of the starts."""
    if NAME not in problem.cache:
        problem.cache[NAME] = nlp.build_nlp_problem(problem.space, problem.objective, problem.data,
                                                    constraint_objective=problem.constraint, **problem.options)
    n = problem.starts if starts is None else int(starts)
    warm = list(initial) if initial is not None else warm_starts(previous, ends)
    sol = nlp.solve_nlp_problem(problem.cache[NAME], starts=n, seed=problem.seed if seed is None else seed,
                                epsilon=epsilon, initial=warm[:n], label=label)
    failed = tuple(s.status for s in sol.starts if not s.success)
    cert = Certificate("local", starts=len(sol.starts), starts_at_best=sol.n_at_best, failed_starts=failed)
    terms = problem.evaluate(sol.half_range, sol.alignment_values)
    rescued = _unconverged_best(problem, sol, terms[0]) if epsilon is None else None
    if rescued is not None:
        (r, a, values), run = rescued
        space = problem.space
        edge = [name for name, v, lo in zip(space.start.names, r, space.lower) if v - lo < 1e-2 * space.total]
        note = (f"best design found, where an IPOPT start stopped before converging ({run.status}): the library's "
                f"value there, {values[0]:.8g}, beats every converged start's ({sol.value:.8g}, reached by "
                f"{sol.n_at_best} of {len(sol.starts)} starts)"
                + (f"; it lies at the edge of the design space ({', '.join(edge)} within 1 % of the budget of "
                   f"{'its lower bound' if len(edge) == 1 else 'their lower bounds'}), towards which the objective "
                   "may keep growing without an optimum" if edge else ""))
        return Solution(r, a, values[0], values, run.status, "IPOPT", NAME, sol.iterations,
                        Certificate("local", failed_starts=failed, note=note), {"starts": sol.starts})
    return Solution(sol.half_range, sol.alignment_values, sol.value, terms, sol.status, "IPOPT", NAME,
                    sol.iterations, cert, {"starts": sol.starts})


def _unconverged_best(problem: DesignProblem, sol, best: float):
    """The design (half-ranges, alignment values, term values) and run of the best start that IPOPT stopped before
    converging, where its last iterate, projected onto the design space's limits, is a design the library evaluates
    to more than ``best`` (the best converged start's value) by 1e-6 relative; else ``None``. A single objective of
    the limits only (a free alignment's iterate may be off its norm rows; a combined objective's value needs its
    reference; a Pareto point's bound is not re-checked here)."""
    space = problem.space
    if problem.combined or problem.constraint is not None or space.alignment_free or not space.limits_free:
        return None
    found = None
    for run in sorted((s for s in sol.starts if not s.success and np.isfinite(s.goal)), key=lambda s: -s.goal):
        r = space.project_limits(np.asarray(run.half_range, dtype=float))
        try:
            values = problem.evaluate(r, run.alignment_values)
        except DesignError:  # the iterate's set is empty or flat: not a design to report
            continue
        top = found[0][2][0] if found else best
        if np.isfinite(values[0]) and values[0] > top + 1e-6 * max(abs(top), 1e-300):
            found = ((r, np.asarray(run.alignment_values, dtype=float), values), run)
    return found
