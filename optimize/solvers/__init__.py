"""The solvers of a :class:`~optimize.problem.DesignProblem` (and of a sizing problem) and the one dispatch over
them.

Each module here has ``NAME``, ``supports(problem) -> str | None`` (why it cannot solve the problem, ``None`` if it
can) and ``solve(problem, **options) -> Solution | None`` (``None``: it gave up and the next solver tries; options it
does not know it ignores); and ``PROBLEM``, the problem type it solves, where that is not a
:class:`~optimize.problem.DesignProblem` (a :class:`~optimize.sizing.problem.SizingProblem`). :data:`REGISTRY`
orders them: ``solver="auto"`` tries every one that supports the problem in this order, the other user-facing names
(:data:`ALIASES`) a part of it, and a registry name that solver alone.
"""

from __future__ import annotations

import logging

from manipulability.errors import SolverError, ValueDomainError

from .. import convex
from ..problem import DesignProblem
from ..solution import Solution
from . import cutting_plane, cvxpy_clarabel, fast, ipopt, sizing_ipopt, sizing_lp

__all__ = ["REGISTRY", "ALIASES", "SOLVERS", "check_name", "select", "solve"]

log = logging.getLogger(__name__)

#: every solver, in the order ``"auto"`` tries them (a new solver: one module and one entry here). The enumerating
#: solvers of polytope objectives (fast, cvxpy_clarabel, ipopt) decline above
#: :data:`~optimize.solvers.cutting_plane.ENUMERATION_LIMIT` candidate facets per posture, where ``cutting_plane``
#: (exact separation, no candidates) takes them; ipopt also declines a posture-dependent alignment
REGISTRY = (fast, cvxpy_clarabel, cutting_plane, ipopt, sizing_lp, sizing_ipopt)

#: the user-facing solver names and the registry names each tries (in registry order; ``"auto"``: all). Where none
#: supports a problem, the error gives the reason of the one listed last (the alias's most general solver)
ALIASES = {"auto": tuple(s.NAME for s in REGISTRY), "convex": (fast.NAME, cutting_plane.NAME, cvxpy_clarabel.NAME,
                                                                 sizing_lp.NAME),
           "cvxpy": (cvxpy_clarabel.NAME, sizing_lp.NAME), "nlp": (ipopt.NAME, sizing_ipopt.NAME)}
SOLVERS = tuple(ALIASES)


def check_name(solver) -> None:
    """A one-line error for a solver name that is neither a user-facing name nor a registry name."""
    names = [s.NAME for s in REGISTRY]
    if solver not in ALIASES and solver not in names:
        raise ValueDomainError(f"unknown solver {solver!r}; valid solvers are {list(SOLVERS)} or one of the "
                               f"registered solvers {names}")


def select(problem, solver: str = "auto") -> tuple:
    """The solver modules that ``solver`` names and that support ``problem`` (a design or a sizing problem), in
    registry order; a one-line error with the reason where none does."""
    check_name(solver)
    wanted = ALIASES.get(solver, (solver,))
    candidates = [s for s in REGISTRY if s.NAME in wanted and isinstance(problem, getattr(s, "PROBLEM", DesignProblem))]
    if not candidates:
        able = [s.NAME for s in REGISTRY if isinstance(problem, getattr(s, "PROBLEM", DesignProblem))]
        raise ValueDomainError(f"solver {solver!r} does not solve a {type(problem).__name__}; the solvers that do: "
                               f"{able}")
    reasons = {s.NAME: s.supports(problem) for s in candidates}
    chain = tuple(s for s in candidates if reasons[s.NAME] is None)
    if chain:
        return chain
    if solver == "auto":
        raise ValueDomainError("no back end solves this problem: " + "; ".join(f"{n}: {w}" for n, w in reasons.items()))
    last = max(candidates, key=lambda s: wanted.index(s.NAME))  # the alias's most general solver says why
    raise ValueDomainError(f"solver {solver!r} cannot solve this problem: {reasons[last.NAME]}")


def _holding_refusal(problem: DesignProblem) -> str | None:
    """:func:`optimize.convex.holding_refusal` of the problem's terms, asked once per problem (the points of a Pareto
    front that fail share it)."""
    if "holding_refusal" not in problem.cache:
        terms = problem.terms + ((problem.constraint,) if problem.constraint else ())
        problem.cache["holding_refusal"] = convex.holding_refusal(problem.space, terms, problem.data)
    return problem.cache["holding_refusal"]


def solve(problem, solver="auto", **options) -> Solution:
    """Solve ``problem`` by the first solver of ``solver`` (a name, or a chain from :func:`select`) that does not give
    up; ``options`` (a Pareto bound ``epsilon``, warm starts) go to each solver's ``solve``. Raises
    :class:`~manipulability.errors.ValueDomainError` where no solver of that name supports the problem,
    :class:`~manipulability.errors.SolverError` where a solver fails or every one gives up."""
    chain = select(problem, solver) if isinstance(solver, str) else tuple(solver)
    for s in chain:
        try:
            sol = s.solve(problem, **options)
        except SolverError as e:  # an infeasible solve where no design holds the arm is said in words
            why = _holding_refusal(problem) if isinstance(problem, DesignProblem) else None
            if why is not None:
                raise ValueDomainError(why) from e
            raise
        if sol is not None:
            return sol
        log.info("solver %s gave up on this problem; trying the next one", s.NAME)
    raise SolverError(f"every solver gave up: {[s.NAME for s in chain]}", status="GaveUp",
                      solver=chain[-1].NAME if chain else None)
