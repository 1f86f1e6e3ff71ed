r"""A mean of exact-set ``w_m`` where some designs cannot hold the arm: the subset search that certifies it.

The analysis library reports a force set's inradius as 0 where the operating point (zero tip force) is outside the
set: the design cannot hold the arm there (under gravity, or with boxes that exclude zero). The solvers maximise the
signed inradius :math:`r_p(L)` instead, the concave extension. For the worst case over the postures the two have
the same maximisers (:math:`\max(0, \min_p r_p)`), but a mean over postures of :math:`\max(0, r_p)` is not concave:
a design may give up a posture it could hold, count it as 0, and gain more at the others. A design a verifier found
this way had 1.33x the "certified global" optimum of the signed mean.

With :math:`W_p` the normalised weights, :math:`\mathcal R` the postures every design of the space holds
(:math:`\min_{\mathcal D} r_p \ge 0`) and :math:`\mathcal F` the others,

.. math::
    \max_{L\in\mathcal D} \sum_p W_p \max(0, r_p(L)) = \max_{S \subseteq \mathcal F}\ \max_{L\in\mathcal D}
    \Big(\sum_{p\in\mathcal R} W_p r_p(L) + \sum_{p\in S} W_p r_p(L)\Big),

each inner problem concave (a weighted mean the solvers certify). :func:`certify_mean` searches the subsets by
branch and bound: a node fixes some postures in (counted signed) and some out (counted 0) and bounds each free one
by the chord of :math:`\max(0, r)` over :math:`[lo_p, hi_p] \ni r_p(L)` (an affine over-estimate, so the node's bound
is again a weighted mean plus a constant); :math:`lo_p = \min_{\mathcal D} r_p` and an upper bound :math:`hi_p` come
from the facet rows, each linear in the limits, by knapsacks over the design set. A posture with :math:`hi_p \le 0`
is never held and counts 0 for every design. A redundant arm's design that gives a posture up may also leave its
force set empty there, which the library does not evaluate: every node keeps the rows of the sets' existence
(:attr:`optimize._prepare.FacetData.hold`) at every posture, weighted or not, so the search is over the designs the
library evaluates. The certificate stays global, with the search's gap; where the rows
are not available (free alignment, failures, facets too many to list), or the search exceeds
:data:`MAX_NODES`, the optimum is reported as the best found and the certificate says why it is not certified.
"""

from __future__ import annotations

import dataclasses
import heapq
import logging
from collections.abc import Callable

import numpy as np

from manipulability.errors import SolverError, ValueDomainError

from . import fast_convex
from .evaluate import posture_values
from .objectives import Objective
from .problem import DesignProblem
from .solution import Certificate, Solution

__all__ = ["MAX_NODES", "needs_subset_search", "certify_mean", "front_note"]

log = logging.getLogger(__name__)

#: Why a mean of w_m over postures some designs cannot hold needs more than one concave solve (said in notes).
NOT_CONCAVE = "the mean counts a posture a design cannot hold as 0, which is not concave in the limits"
#: Most weighted-mean solves of one subset search; beyond, the best design found is reported, not certified.
MAX_NODES = 64
#: Relative tolerance of the search: a node whose bound is within it of the best value is closed.
SEARCH_RTOL = 1e-9


def needs_subset_search(problem: DesignProblem) -> bool:
    """Whether ``problem`` is a mean (or weighted mean) over several postures of an exact set's ``w_m`` whose
    operating point some design may leave outside: a force set (MFE) under gravity, or with an actuator box that
    excludes zero (the acceleration sets' operating point, the drift, is the image of a torque in the box: always
    inside)."""
    o = problem.objective
    if not (isinstance(o, Objective) and o.representation == "polytope" and o.index == "w_m"
            and o.posture_aggregate == "mean" and o.measure == "MFE" and problem.data.n_postures > 1):
        return False
    rho = problem.space.centre_ratio
    return bool(np.any(problem.data.gravity) or np.any(np.abs(rho) > 1 + 1e-12))


def _rows(problem: DesignProblem) -> "fast_convex._PiecewiseLinear | None":
    """The signed inradius of every posture by its rows (``e`` (N, F), ``C`` (N, F, m); ``values(r)``), or ``None``
    where they are not at hand
    (free alignment, failures, a space without a design set, candidate facets too many, rows the design must meet)."""
    space, o = problem.space, problem.objective
    assert isinstance(o, Objective)  # needs_subset_search
    if o.failures or space.free_alignment or space.budget is None:
        return None
    if fast_convex.fast_support(space, o, problem.data) is not None:
        return None
    fobj = fast_convex.concave_objective(o, problem.data, space.fixed_alignment(problem.data), space.centre_ratio)
    if not isinstance(fobj.quantity, fast_convex._PiecewiseLinear):
        return None  # rows a design must meet to have a set at all (fobj.hold) the solvers keep as constraints
    return fobj.quantity


def _ranges(problem: DesignProblem, e: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Per posture :math:`lo_p = \min_{\mathcal D} r_p` (exact: the minimum over rows of each row's minimum) and an
    upper bound :math:`hi_p \ge \max_{\mathcal D} r_p` (the minimum over rows of each row's maximum). Over the
    design set alone: where the design must also meet holding rows, the designs that do are fewer, so the range is
    wider than needed, never too narrow (the chords stay over-estimates)."""
    ds = problem.space.design_set
    return ds.row_min(e, C).min(axis=1), ds.row_max(e, C).min(axis=1)


@dataclasses.dataclass(order=True)
class _Node:
    bound: float  # negated for the heap: the largest bound first
    inside: frozenset = dataclasses.field(compare=False)
    outside: frozenset = dataclasses.field(compare=False)
    solution: Solution | None = dataclasses.field(compare=False, default=None)


def certify_mean(problem: DesignProblem, first: Solution, solve: Callable[[DesignProblem], Solution]) -> Solution:
    """``first`` (the solver's optimum of the signed mean) where it is the optimum of the mean the library reports,
    else the best design of the subset search (module docstring), with its certificate."""
    o = problem.objective
    assert isinstance(o, Objective)  # needs_subset_search
    rows = _rows(problem)
    N = problem.data.n_postures
    W = o.posture_weights(N)
    if rows is None:
        return _uncertified(problem, first, solve, W,
                            f"{NOT_CONCAVE}, and with free alignment, actuator failures or many actuators the "
                            "designs that give a posture up are not searched")
    lo, hi = _ranges(problem, rows.e, rows.C)
    fragile = [p for p in range(N) if W[p] > 0 and lo[p] < 0 < hi[p]]  # held by some designs, not all
    never = frozenset(p for p in range(N) if hi[p] <= 0)  # held by no design (or only at r_p = 0): 0 for all
    if not fragile and not never:
        return first  # every design holds every posture: the signed mean is the reported mean on the whole space
    slope = {p: hi[p] / (hi[p] - lo[p]) for p in fragile}
    best: list = [first, problem.evaluate(first.half_range, first.alignment_values)[0]]
    solved = [0]
    certified = [first.certificate.kind == "global"]  # a node's bound is one only if its solver certifies it

    def bound(inside: frozenset, outside: frozenset) -> _Node | None:
        weights = np.array([0.0 if p in never or p in outside else
                            W[p] * slope[p] if p in slope and p not in inside else W[p] for p in range(N)])
        constant = sum(-W[p] * slope[p] * lo[p] for p in fragile if p not in inside and p not in outside)
        if not np.any(weights > 0):
            return _Node(-constant, inside, outside)
        sub = dataclasses.replace(problem, objective=dataclasses.replace(o, aggregate="weighted", weights=weights),
                                  cache={})
        try:
            sol = solve(sub)
        except (SolverError, ValueDomainError) as err:  # its designs unbounded: no certificate (e.g. a redundant
            log.info("a subset of the postures did not solve (%s)", err)  # arm's design whose force set is empty)
            certified[0] = False
            return None
        solved[0] += 1
        certified[0] = certified[0] and sol.certificate.kind == "global"
        gap = sol.certificate.duality_gap or 0.0
        upper = (float(sol.value) + max(gap, 0.0)) * float(weights.sum()) + constant
        try:
            value = problem.evaluate(sol.half_range, sol.alignment_values)[0]
        except ValueDomainError:  # the library does not evaluate this design (an empty set): no incumbent from it
            return _Node(-upper, inside, outside, sol)
        if value > best[1]:
            best[:] = [dataclasses.replace(sol, extras={k: v for k, v in sol.extras.items() if k != "references"}),
                       value]
        return _Node(-upper, inside, outside, sol)

    def closed(upper: float) -> bool:
        return upper <= best[1] + SEARCH_RTOL * max(abs(best[1]), 1e-12)

    root = bound(frozenset(), never)
    heap = [root] if root is not None else []
    closed_bound = -np.inf
    while heap and solved[0] < MAX_NODES:
        node = heapq.heappop(heap)
        upper = -node.bound
        if closed(upper):
            closed_bound = max(closed_bound, upper)
            continue
        free = [p for p in fragile if p not in node.inside and p not in node.outside]
        if not free or node.solution is None:  # a leaf: its bound is the inner problem's, exact
            closed_bound = max(closed_bound, upper)
            continue
        r = rows.values(node.solution.half_range)  # each posture's signed inradius there
        p = max(free, key=lambda q: W[q] * (slope[q] * (r[q] - lo[q]) - max(r[q], 0.0)))  # the loosest chord
        for child in (bound(node.inside | {p}, node.outside), bound(node.inside, node.outside | {p})):
            if child is not None:
                heapq.heappush(heap, child)
    heap = [n for n in heap if not closed(-n.bound)]  # nodes left when the search stopped that the best closes
    open_bound = max((-n.bound for n in heap), default=None)
    return _searched(first, best[0], best[1], certified[0], open_bound, closed_bound, solved[0])


def _searched(first: Solution, sol: Solution, value: float, certified: bool, open_bound: float | None,
              closed_bound: float, solved: int) -> Solution:
    """The best design of the subset search, ``value`` its mean, with its certificate: global where every node
    solved to a certificate and none is left open, else not certified, saying why."""
    if not certified:  # local solvers (IPOPT), or a subset that did not solve: the search's bounds are not bounds
        c = first.certificate
        note = (f"{NOT_CONCAVE}: best of {solved} searched subsets of the postures given up, not all solved to a "
                "certificate")
        return dataclasses.replace(sol, value=value, term_values=(value,), certificate=Certificate(
            "local", starts=c.starts, starts_at_best=c.starts_at_best, failed_starts=c.failed_starts, note=note))
    if open_bound is not None:
        note = (f"{NOT_CONCAVE}: best of {solved} searched subsets of the postures given up, search stopped with a "
                f"bound {open_bound:.6g} open")
        gap = max(open_bound, closed_bound, value) - value  # no design of the space exceeds the larger bound
        return dataclasses.replace(sol, value=value, term_values=(value,), certificate=Certificate(
            "local", duality_gap=gap, relative_gap=gap / max(abs(value), 1e-300), note=note))
    upper = max(closed_bound, value)
    gap = upper - value
    note = f"the mean counts a posture a design cannot hold as 0; certified by a search of {solved} subsets of the " \
        "postures given up"
    return dataclasses.replace(sol, value=upper, term_values=(value,), certificate=Certificate(
        "global", duality_gap=gap, relative_gap=gap / max(abs(value), 1e-300), note=note))


def front_note(problem: DesignProblem) -> str | None:
    """Why a Pareto front's points are not certified for an objective of ``problem`` (its mean of ``w_m`` counts a
    posture a design cannot hold as 0, and some designs of the space give one up; the front's epsilon loop keeps the
    solvers' signed mean), or ``None``."""
    if not needs_subset_search(problem):
        return None
    rows = _rows(problem)
    if rows is not None:
        lo, _ = _ranges(problem, rows.e, rows.C)
        if np.all(lo >= 0):
            return None  # every design holds every posture: the signed mean is the reported one
    return (f"{problem.objective.label}: {NOT_CONCAVE}; the front's points maximise the signed mean, not certified "
            "for it")


def _uncertified(problem: DesignProblem, first: Solution, solve, W: np.ndarray, why: str) -> Solution:
    """Where the rows are not at hand: ``first``, or a better design found by leaving out, in turn, the postures the
    best design so far does not hold; not certified (``why``)."""
    o = problem.objective
    assert isinstance(o, Objective)  # needs_subset_search
    best, value = first, problem.evaluate(first.half_range, first.alignment_values)[0]
    given_up = np.zeros(len(W), dtype=bool)
    tried = 1
    while True:
        act = problem.space.actuation(best.half_range, best.alignment_values)
        unheld = (posture_values(o, problem.arm, problem.data, act) <= 0) & (W > 0) & ~given_up
        if not unheld.any() or (given_up | unheld).all():
            break
        given_up |= unheld
        sub = dataclasses.replace(problem, objective=dataclasses.replace(
            o, aggregate="weighted", weights=np.where(given_up, 0.0, W)), cache={})
        try:
            cand = solve(sub)
        except (SolverError, ValueDomainError):
            break
        tried += 1
        cand_value = problem.evaluate(cand.half_range, cand.alignment_values)[0]
        if cand_value <= value:
            break
        best, value = dataclasses.replace(cand, extras={k: v for k, v in cand.extras.items() if k != "references"}), \
            cand_value
    if not np.any(given_up) and best is first:
        act = problem.space.actuation(first.half_range, first.alignment_values)
        if np.all(posture_values(o, problem.arm, problem.data, act) > 0):
            why += "; the optimum holds every posture"
    c = first.certificate
    local = c.kind == "local"  # IPOPT's starts still say how its optimum was found
    return dataclasses.replace(best, value=value, term_values=(value,), certificate=Certificate(
        "local", starts=c.starts if local else None, starts_at_best=c.starts_at_best if local else None,
        failed_starts=c.failed_starts if local else (),
        note=why + (f"; best of {tried} subsets of the postures given up" if tried > 1 else "")))
