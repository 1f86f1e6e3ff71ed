"""The fast certified path of :mod:`optimize.fast_convex`: concave split objectives (fixed alignment, free limits)
as closed forms of the limits, Newton or cutting planes with a certified gap. Gives up (``None``: the next solver
tries) where it does not reach its gap."""

from __future__ import annotations

import logging

import numpy as np

from .. import fast_convex
from ..objectives import CombinedObjective, Objective
from ..problem import DesignProblem
from ..solution import Certificate, Solution
from .cutting_plane import enumeration_reason

NAME = "fast"

#: the largest gap (in log f_a, so relative) a Pareto point may keep: a bound near the top of f_b leaves a sliver of
#: designs that cutting planes close on slowly (1e-8 to 1e-7 there, 1e-10 elsewhere)
PARETO_GAP = 1e-6

log = logging.getLogger(__name__)


def supports(problem: DesignProblem) -> str | None:
    """Why the fast path does not take ``problem`` (``None`` if it does): every term and the constraint must be one
    of its concave objectives (:func:`optimize.fast_convex.fast_support`)."""
    if (why := enumeration_reason(problem)) is not None:
        return why
    if problem.combined and problem.constraint is not None:
        return "a constrained combined objective is not on the fast path"
    terms = problem.terms + ((problem.constraint,) if problem.constraint is not None else ())
    return next((why for o in terms if (why := fast_convex.fast_support(problem.space, o, problem.data))), None)


def solve(problem: DesignProblem, *, epsilon: float | None = None, ends=None, **_) -> Solution | None:
    """The optimum of ``problem`` (with ``epsilon``: of its objective with the constraint above ``epsilon``, given
    the Solutions ``ends`` of the objective and of the constraint alone), or ``None``."""
    tol, o = problem.tol or fast_convex.GAP_RTOL, problem.objective
    if isinstance(o, CombinedObjective):
        return _combined(problem, o, tol)
    if problem.constraint is not None and epsilon is not None:
        return _constrained(problem, o, problem.constraint, float(epsilon), ends, tol)
    return _single(problem, o, tol)


def _single(problem: DesignProblem, o: Objective, tol: float) -> Solution | None:
    """One objective by :func:`optimize.fast_convex.solve_fast`. The start and conventional references come from the
    same closed forms where they provably equal :func:`optimize.evaluate.objective_value` (tests hold them equal to
    1e-12), from the library otherwise."""
    space, data = problem.space, problem.data
    fobj = fast_convex.concave_objective(o, data, space.fixed_alignment(data), space.centre_ratio)
    start_value = fobj.library_value(space.start.half_range)  # first: a start on the budget is where Newton begins
    sol = fast_convex.solve_fast(space, o, data, fobj=fobj, tol=tol, max_iter=problem.max_iter or 200)
    if sol is None:
        return None
    oc = o.with_c_comp(problem.conventional_c_comp) if problem.conventional_c_comp is not None else o
    conv_alignment, conv_half_range = space.conventional_limits()
    conv_value = fast_convex.concave_objective(oc, data, conv_alignment).library_value(conv_half_range)
    if np.any(sol.half_range == 0):  # the reported actuation keeps switched-off actuators at a vanishing limit
        value = fobj.library_value(space.actuation(sol.half_range).half_range)
    else:
        value = fobj.library_value(sol.half_range, sol.posture_values)
    # where the closed forms and the library differ (a design that cannot hold the arm, a vanishing actuator of the
    # paper ellipsoid), the library's evaluation is reported
    refs = ((start_value,), (conv_value,)) if start_value is not None and conv_value is not None \
        else problem.references
    if value is None:
        value = problem.evaluate(sol.half_range)[0]
    name = "NEWTON" if sol.method == "newton" else "CUTTING-PLANE/CLARABEL"
    cert = Certificate("global", duality_gap=sol.gap, relative_gap=sol.relative_gap)
    return Solution(sol.half_range, space.alignment_values(), max(sol.upper_bound, value), (value,), "optimal", name,
                    NAME, sol.iterations, cert, {"references": refs, "lower_bound": sol.value})


def _combined(problem: DesignProblem, objective: CombinedObjective, tol: float) -> Solution | None:
    """A combined objective by :func:`optimize.fast_convex.solve_fast_combined` (relative to the start's values)."""
    start = problem.references[0]
    if not all(v is not None and v > 0 for v in start):
        return None
    out = fast_convex.solve_fast_combined(problem.space, objective, problem.data, start, tol=tol,
                                          max_iter=problem.max_iter or 300)
    if out is None:
        log.info("the fast path does not solve this combined objective")
        return None
    r, value, ub, iterations = out
    cert = Certificate("global", duality_gap=ub - value, relative_gap=(ub - value) / max(1.0, abs(value)))
    return Solution(r, problem.space.alignment_values(), ub, problem.evaluate(r), "optimal", "CUTTING-PLANE/CLARABEL",
                    NAME, iterations, cert)


def _constrained(problem: DesignProblem, objective: Objective, constraint: Objective, epsilon: float, ends,
                 tol: float) -> Solution | None:
    """A Pareto point by :func:`optimize.fast_convex.solve_fast_constrained`; ``None`` short of ``PARETO_GAP``."""
    space, (sol_a, sol_b) = problem.space, ends
    out = fast_convex.solve_fast_constrained(space, objective, constraint, problem.data, epsilon, sol_a.half_range,
                                             sol_b.half_range, tol=tol)
    if out is None or out[2] - out[1] > PARETO_GAP:
        log.info("the fast path leaves the front point at epsilon %.6g short of its gap", epsilon)
        return None
    r, log_value, log_bound, iterations = out
    rel = float(np.expm1(log_bound - log_value))  # the bound on log f_a as a relative gap on f_a
    cert = Certificate("global", duality_gap=float(np.exp(log_value)) * rel, relative_gap=rel)
    return Solution(r, space.alignment_values(), float(np.exp(log_bound)), problem.evaluate(r), "optimal",
                    "CUTTING-PLANE/CLARABEL", NAME, iterations, cert)
