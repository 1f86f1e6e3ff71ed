r"""How far each limit may move at no loss: the optimal face of a worst-case exact-set problem.

A worst case over postures of the polytope's inradius (or support) is :math:`F(y) = \min_{p,i}(e_{pi} + C_{pi}Ey)`,
piecewise linear in the tie-group variables :math:`y` of the design set :math:`\mathcal D`; its maximisers form a
polytope, often not a point (a posture that binds whatever the split leaves the other limits free). With the
optimum :math:`F^\star` known, each group's range over the designs within a relative ``rtol`` of it is two linear
programs,

.. math::
    \min / \max\ y_g \quad\text{s.t.}\quad e_{pi} + C_{pi}Ey \ge (1 - \mathrm{rtol})F^\star,\ \
    e_h + C_h E y \ge 0,\ \ y \in \mathcal D,

solved by HiGHS. The ranges are each limit's own; they do not all hold at once (moving one limit uses the budget
another needs).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from . import fast_convex
from .objectives import Objective
from .problem import DesignProblem
from .solvers.cutting_plane import candidate_count

__all__ = ["optimal_ranges", "applies", "candidate_rows", "MAX_ROWS"]

#: Most (posture, facet) rows the programs take (each is solved twice per tie group): a muscle arm's worst case
#: has millions of candidate facets, which only the cutting-plane solver's lazy rows handle; its ranges are not
#: computed.
MAX_ROWS = 200_000


def applies(objective, space, constraint=None) -> bool:
    """Whether :func:`optimal_ranges` computes ranges for this objective and design space: a worst case of the
    polytope's ``w_m`` or support, the alignment fixed, no Pareto bound (decided before any problem is built)."""
    o = objective
    return (isinstance(o, Objective) and o.representation == "polytope" and o.index in ("w_m", "support")
            and o.aggregate == "min" and not o.failures and not space.alignment_free and constraint is None)


def candidate_rows(problem: DesignProblem) -> int | None:
    """The number of (posture, facet) rows the programs of :func:`optimal_ranges` would take for ``problem``, counted
    without building them; ``None`` where it computes no ranges (:func:`applies`)."""
    o, space = problem.objective, problem.space
    if not isinstance(o, Objective) or not applies(o, space, problem.constraint):
        return None
    k, n = problem.data.J.shape[1], problem.data.J.shape[2]
    per_posture = 1 if o.index == "support" else 2 * candidate_count(o, n, k, space.n_actuators)
    return problem.data.n_postures * per_posture


def optimal_ranges(problem: DesignProblem, value: float, rtol: float = 1e-6) -> np.ndarray | None:
    """``(m, 2)`` the smallest and largest half-range of each actuator over the designs whose objective is within
    ``rtol`` of ``value`` (the certified optimum), for a worst case (aggregate ``min``) of the polytope's ``w_m`` or
    support with the alignment fixed; ``None`` for any other problem, beyond :data:`MAX_ROWS` rows
    (:func:`candidate_rows`), or if a program fails."""
    o, space = problem.objective, problem.space
    rows_needed = candidate_rows(problem)
    if rows_needed is None or not isinstance(o, Objective) or not np.isfinite(value) or value <= 0:
        return None
    if rows_needed > MAX_ROWS:
        return None  # before building any row: a muscle arm has millions
    if fast_convex.fast_support(space, o, problem.data) is not None:
        return None  # not a problem of the fixed-alignment facet rows
    fobj = fast_convex.concave_objective(o, problem.data, space.fixed_alignment(problem.data), space.centre_ratio)
    q = fobj.quantity
    if not isinstance(q, fast_convex._PiecewiseLinear):  # pragma: no cover - a polytope w_m or support always is
        return None
    ds = space.design_set
    if q.e.size > MAX_ROWS:
        return None
    e, C = q.e.reshape(-1), (q.C @ ds.E).reshape(-1, ds.n_groups)  # every (posture, row), in group variables
    rows, rhs = [-C], [e - (1.0 - rtol) * value]
    if fobj.hold is not None:
        eh, Ch = fobj.hold
        rows.append(-(Ch @ ds.E))
        rhs.append(eh)
    A_ub, b_ub = np.vstack(rows), np.concatenate(rhs)
    bounds = list(zip(ds.lo, [None if not np.isfinite(h) else h for h in ds.hi]))
    out = np.empty((ds.n_groups, 2))
    for g in range(ds.n_groups):
        for k, sign in enumerate((1.0, -1.0)):
            c = np.zeros(ds.n_groups)
            c[g] = sign
            res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=ds.w[None, :], b_eq=[ds.b], bounds=bounds, method="highs")
            if res.status != 0:
                return None
            out[g, k] = res.x[g]
    return out[ds.of]
