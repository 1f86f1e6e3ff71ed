r"""Convex back end (cvxpy + Clarabel): the limits free on a budget, the alignment fixed.

Every problem here is a convex program in the half-ranges :math:`r` (and auxiliary variables), solved to global
optimality with a duality-gap certificate. Building (:func:`build_convex_problem`) is separate from solving
(:func:`solve_convex_problem`); budgets and Pareto bounds are cvxpy Parameters, so one compiled problem is re-solved
cheaply at another bound.

Formulations (constraints common to all: :math:`\sum_j w_j r_j = b`, bounds, ties):

* **Polytope inradius** (LP). With unit candidate normals :math:`\hat n_{pi}` and offsets
  :math:`h_{pi}(r) = e_{pi} + C_{pi} r` (see :mod:`optimize._prepare`), the ball of radius :math:`t_p` about
  :math:`y = 0` is inside the set at posture :math:`p` iff :math:`t_p \le h_{pi}(r)` for every :math:`i`. Rows
  implied by another row of the same posture for every :math:`r \ge 0` (e.g. equal rows of the facet pairs
  :math:`\pm\nu`) are left out of the LP; all rows form one sparse matrix expression.
* **Polytope support** along :math:`d` (LP): :math:`h_p(d) = e_p + C_p r` directly.
* **MVIE volume** (log-det): the ellipsoid :math:`\{P_p x + c_p : \|x\| \le 1\}` is inside iff
  :math:`\|P_p \hat n_{pi}\| + \hat n_{pi}\cdot c_p \le h_{pi}(r)`, jointly convex in :math:`(P_p, c_p, r)`;
  :math:`w_v = \det P_p` and :math:`\log\det P_p` is concave.
* **Paper ellipsoid w_m** (power cones + LMI). With :math:`K = c^{-1}A^+Q` (eq. 18),
  :math:`w_m(r) = \lambda_{max}(\sum_j k_j k_j^T / r_j^2)^{-1/2}`. Its superlevel sets
  :math:`\{r : \sum_j k_j k_j^T / r_j^2 \preceq t^{-2} I\}` are convex and it is positively homogeneous of degree 1,
  so it is **concave** in :math:`r`; exactly

  .. math::
      w_m(r) \ge t \iff \exists \sigma \ge 0:\ \sigma_j^{1/3} r_j^{2/3} \ge t\ \ \forall j,\quad
      \textstyle\sum_j \sigma_j k_j k_j^T \preceq t\, I

  (take :math:`\sigma_j = t^3/r_j^2`). This holds for the MFE of any arm without gravity (square arms also with
  gravity) and for the DME and IME of square arms. **Known limit:** for 3-D tasks the last condition is a 3 x 3 LMI per
  posture, and on random spatial problems Clarabel reports some of these solved up to 0.5% short of the optimum
  (with one scale for all postures; up to 6% with a scale per posture). :func:`optimize.api.optimize_design` solves
  single and combined objectives and Pareto fronts by the certified :mod:`optimize.fast_convex` first, so these
  cases reach this formulation only with ``solver="cvxpy"`` or when the fast path gives up.

Aggregates: for each per-posture concave quantity :math:`t_p` the mean and weighted mean (linear), the minimum (one
epigraph variable) and the geometric mean (:math:`\sum_p \omega_p\log t_p`, exponential cones) are all convex,
except for the MVIE volume, where only ``geomean`` and ``min`` are (the mean of :math:`\det P_p` is not concave).
A :class:`~optimize.objectives.CombinedObjective` of supported terms maximises :math:`\sum_i\lambda_i\log f_i`.
Worst-case objectives over many postures are solved exactly by constraint generation over postures
(:func:`solve_worst_case`): only the postures that bind reach the solver.
Everything else (free alignment, the paper ellipsoid's ``w_v`` and ``w_r``, polytope volume and ``w_r``, velocity)
goes to :mod:`optimize.nlp`.
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from manipulability.arms.base import PostureData
from manipulability.errors import SolverError, ValueDomainError

from . import _prepare
from .design_space import DesignSpace
from .objectives import CombinedObjective, Objective, objective_terms

__all__ = [
    "ConvexProblem",
    "ConvexSolution",
    "solve_with_clarabel",
    "convex_support",
    "build_convex_problem",
    "solve_convex_problem",
    "WorstCaseSolution",
    "worst_case_supported",
    "solve_worst_case",
]

log = logging.getLogger(__name__)

_OK = ("optimal", "optimal_inaccurate")


def convex_support(space: DesignSpace, objective, data: PostureData, constraint=None) -> str | None:
    """``None`` if the convex back end solves this problem (with the Pareto ``constraint``, if given), else the
    reason it does not (one line)."""
    if not space.limits_free:
        return "the limits are fixed (no budget): only the alignment is free"
    if space.alignment_free:
        return "alignment coefficients are free (bilinear in limits and alignment)"
    terms = objective_terms(objective, constraint)
    return next((why for o in terms if (why := _term_support(o, data))), None)


def _term_support(o: Objective, data: PostureData) -> str | None:
    k, n = data.J.shape[1], data.J.shape[2]
    if o.measure == "velocity":
        return "the velocity set does not depend on the torque limits"
    if o.representation == "polytope":
        if o.index == "w_m" or o.index == "support":
            if o.index == "support" and o.measure == "MFE" and k != n:
                return "index 'support' of a redundant arm's MFE is not supported"
            return None
        return f"polytope {o.index} is not a convex program in the limits"
    if o.representation == "mvie":
        if o.failures:
            return "MVIE with failures is not supported by the convex back end"
        if o.posture_aggregate == "mean":
            return "the mean of MVIE volumes is not concave (use 'geomean' or 'min')"
        if k > 3:
            return "MVIE for task dimension > 3 is not supported"
        return None
    if o.index != "w_m":
        return f"the paper ellipsoid's {o.index} is not concave in the limits"
    if not _prepare.s_form(o.measure, data):
        return f"the {o.measure} ellipsoid of this arm (redundant, or MFE with gravity) is not concave in the limits"
    return None


@dataclass(frozen=True, eq=False)
class _Term:
    """One objective term: its aggregate is ``scale * value`` (``log(scale) + log_value``); the variables are
    normalised so that ``value`` is near 1 at the start design (Clarabel's tolerances are absolute near 1)."""

    objective: Objective
    value: cp.Expression | None  # concave; None when only the log is DCP
    log_value: cp.Expression  # concave
    scale: float = 1.0


@dataclass(frozen=True, eq=False)
class ConvexProblem:
    """A built convex design problem.

    Attributes
    ----------
    problem : the cvxpy problem (maximisation).
    half_range : the cvxpy Variable :math:`r / r_{scale}` (m,): half-ranges in units of ``r_scale`` (the total
        output at build time), so that the variables are near 1.
    budget : Parameter holding the budget.
    epsilon : Parameter of the Pareto bound (``None`` without one); ``epsilon_log`` says whether it bounds the
        constrained objective's log.
    space, objective, constraint_objective : what was built.
    terms : the objective terms (internal), ``constraint_term`` the Pareto one.
    """

    problem: cp.Problem
    half_range: cp.Variable
    budget: cp.Parameter
    epsilon: cp.Parameter | None
    epsilon_log: bool
    space: DesignSpace
    objective: Objective | CombinedObjective
    constraint_objective: Objective | None
    terms: tuple[_Term, ...]
    constraint_term: _Term | None
    build_time: float = 0.0
    r_scale: float = 1.0
    holds: tuple = ()


@dataclass(frozen=True)
class ConvexSolution:
    r"""Result of one convex solve.

    Attributes
    ----------
    status : cvxpy status ("optimal", ...); ``solver_status`` Clarabel's own.
    half_range : optimal :math:`r` (m,).
    value : the objective at the optimum as the solver sees it (for a single objective the aggregate itself; for a
        combined one :math:`\sum\lambda_i\log f_i`).
    term_values : each term's aggregate value (f_i).
    primal_objective, dual_objective : Clarabel's primal and dual objective (its minimisation form).
    duality_gap : the gap in the objective's units (:func:`_value_gap`: Clarabel's :math:`|p - d|` scaled, plus its
        tolerances); ``relative_gap`` divided by :math:`\max(1, |value|)`.
    iterations, solve_time, setup_time : from the solver and cvxpy [s].
    """

    status: str
    solver_status: str
    half_range: np.ndarray
    value: float
    term_values: tuple[float, ...]
    primal_objective: float
    dual_objective: float
    duality_gap: float
    relative_gap: float
    iterations: int
    solve_time: float
    setup_time: float = field(default=0.0)


class _Context:
    """What every term builds on: the half-range variable (in units of ``r_scale``, the total output, so that it is
    near 1), the posture data and start design, and the constraints so far."""

    def __init__(self, space: DesignSpace, data: PostureData, start_limits=None):
        self.space, self.data = space, data
        self.N, self.m = data.n_postures, space.n_actuators
        self.r_scale = float(space.total)
        self.rs = cp.Variable(self.m, name="half_range", nonneg=True)
        self.r = self.r_scale * self.rs
        r0 = space.project_limits(space.start.half_range) if start_limits is None else start_limits
        self.r0 = np.maximum(r0, 1e-3 * space.total)
        self.alignment, self.centre_ratio = space.fixed_alignment(data), space.centre_ratio  # (n, m) or A(q)
        self.constraints: list = []
        self.holds: list = []  # the holding rows among them (their duals price the margin, _value_gap)
        self._count = 0

    def name(self, base: str) -> str:
        """A unique name for a variable or Parameter."""
        self._count += 1
        return f"{base}{self._count}"

    def epigraph(self, o: Objective, kp: np.ndarray | None = None, kappa: float = 1.0):
        r"""Epigraph variables of the aggregate of per-posture values ``kappa * z_p``: ``(z, value, log_value,
        scale)`` with the aggregate ``scale * value`` (``value`` ``None`` where only its log is DCP).

        Without ``kp``, ``z`` is (N,), or one scalar for "min". With per-posture scales ``kp`` (N,) the values are
        ``kp * z_p`` instead, and for "min" ``z = (kappa / kp) t`` with the scalar ``t`` the aggregate."""
        agg, N = o.posture_aggregate, self.N
        if agg == "min":
            t = cp.Variable(name=self.name("t"))
            return (t if kp is None else cp.multiply(kappa / kp, t)), t, cp.log(t), kappa
        w = o.posture_weights(N)
        z = cp.Variable(N, name=self.name("t"))
        if agg == "mean":
            value = w @ z if kp is None else (w * kp / kappa) @ z
            return z, value, cp.log(value), kappa
        return z, None, w @ cp.log(z), (kappa if kp is None else float(np.exp(w @ np.log(kp))))

    def facet_scale(self, e, C) -> float:
        """Typical facet offset at the start design (normalises the inradius and MVIE constraints)."""
        h = np.abs(e + C @ self.r0)
        kappa = float(np.median(np.mean(h, axis=1)))
        return kappa if np.isfinite(kappa) and kappa > 0 else 1.0

    def hold(self, hold) -> None:
        """The design holds the arm: the rows ``e + C r >= 0`` of ``hold`` (``None``: none), each kept
        :data:`optimize._prepare.HOLD_MARGIN` clear. A row no design of the space meets (its largest value, a
        knapsack, is below that) is refused here, in words, before Clarabel would call the whole problem
        infeasible."""
        if hold is None:
            return
        ds = self.space.design_set
        if ds is not None and _unmet_alone(ds, *hold):
            raise ValueDomainError(HOLD_REFUSAL)
        row = hold[1] @ self.r + hold[0] >= _prepare.HOLD_MARGIN
        self.holds.append(row)
        self.constraints.append(row)

    def design_constraints(self, budget: cp.Parameter) -> list:
        """Budget, bounds and ties on the scaled half-ranges ``rs = r / r_scale``."""
        space, rs, scale = self.space, self.rs, self.r_scale
        cons = [space.budget_weights @ rs == budget / scale]
        lo, hi = space.lower, space.upper
        if np.any(lo > 0):
            cons.append(rs >= lo / scale)
        fin = np.isfinite(hi)
        if np.any(fin):
            cons.append(rs[np.flatnonzero(fin)] <= hi[fin] / scale)
        cons += [rs[j] == rs[tie[0]] for tie in space.ties for j in tie[1:]]
        return cons


def _facet_rows(ctx: _Context, o: Objective, data: PostureData):
    """Normals, offsets ``e`` and ``C`` of the candidate facets (with failure variants) and the gravity-holding rows
    (:attr:`optimize._prepare.FacetData.hold`)."""
    f = _prepare.facets(data, ctx.alignment, ctx.centre_ratio, o.measure, o.payload_mass)
    if not o.failures:
        return f.normals, f.e, f.C, f.hold
    return (np.concatenate([f.normals] * ctx.m, axis=1),) + _prepare.failure_variants(f.e, f.C) + (f.hold,)


def _support_rows(ctx: _Context, o: Objective, data: PostureData):
    """The support along ``o.direction`` as one row ``(e, C)`` per posture (with failure variants), no normals and
    no holding rows."""
    e, C = _prepare.support_rows(data, ctx.alignment, ctx.centre_ratio, o.measure, o.direction, o.payload_mass)
    e, C = e[:, None], C[:, None, :]
    return (None,) + (_prepare.failure_variants(e, C) if o.failures else (e, C)) + (None,)


def _linear_term(ctx: _Context, o: Objective, rows_of) -> _Term:
    r"""Polytope inradius or support (LP): :math:`\kappa t_p \le e_{pi} + C_{pi} r` for the rows of ``rows_of``,
    :math:`\kappa` the typical facet offset at the start. The rows implied by another row of the same posture
    (:func:`optimize._prepare.implied_rows`) are left out and all rows form one sparse matrix expression."""
    _, e, C, hold = rows_of(ctx, o, ctx.data)
    ctx.hold(hold)
    N, F = e.shape
    kappa = ctx.facet_scale(e, C)
    rows = np.flatnonzero(~_prepare.implied_rows(e, C).reshape(N * F))
    e_rows = e.reshape(N * F)[rows] / kappa  # in the scaled half-ranges rs = r / r_scale
    C_rows = C.reshape(N * F, ctx.m)[rows] * (ctx.r_scale / kappa)
    t, value, log_value, scale = ctx.epigraph(o, kappa=kappa)
    if o.posture_aggregate != "min":
        t = sp.csr_matrix((np.ones(rows.size), (np.arange(rows.size), rows // F)), shape=(rows.size, N)) @ t
    ctx.constraints.append(t - C_rows @ ctx.rs <= e_rows)
    return _Term(o, value, log_value, scale)


def _mvie_term(ctx: _Context, o: Objective) -> _Term:
    r"""MVIE volume (log-det): :math:`\|P_p \hat n_{pi}\| + \hat n_{pi}\cdot c_p \le h_{pi}(r)` with :math:`P_p`
    symmetric (its upper triangle per posture) in units of :math:`\kappa`; :math:`\log\det P_p` by one second-order
    cone for a 2-D task, else cvxpy's ``log_det``."""
    normals, e, C, hold = _facet_rows(ctx, o, ctx.data)
    ctx.hold(hold)
    N, F, k = normals.shape
    R = N * F
    pairs = [(a, b) for a in range(k) for b in range(a, k)]  # the upper triangle of P, by columns of P
    tri = {pair: i for i, pair in enumerate(pairs)} | {pair[::-1]: i for i, pair in enumerate(pairs)}
    P = cp.Variable((N, len(pairs)), name=ctx.name("P"))
    cen = cp.Variable((N, k), name=ctx.name("c"))
    pidx = np.repeat(np.arange(N), F)
    Nn = [normals[:, :, b].reshape(R) for b in range(k)]
    rows = [sum(cp.multiply(Nn[b], P[pidx, tri[(a, b)]]) for b in range(k)) for a in range(k)]
    ndotc = sum(cp.multiply(Nn[b], cen[pidx, b]) for b in range(k))
    kappa = ctx.facet_scale(e, C)  # P and c in units of kappa: log det P = log det P~ + k log kappa
    ctx.constraints.append(cp.SOC((e.reshape(R) + C.reshape(R, ctx.m) @ ctx.r) / kappa - ndotc, cp.vstack(rows),
                                  axis=0))
    if k == 2:
        u = cp.Variable(N, name=ctx.name("u"), nonneg=True)
        p11, p12, p22 = P[:, tri[(0, 0)]], P[:, tri[(0, 1)]], P[:, tri[(1, 1)]]
        ctx.constraints.append(cp.SOC(p11 + p22, cp.vstack([2 * p12, 2 * u, p11 - p22]), axis=0))
        logdet = 2 * cp.log(u)
    else:
        logdet = cp.hstack([cp.log_det(cp.bmat([[P[p, tri[(a, b)]] for b in range(k)] for a in range(k)]))
                            for p in range(N)])
    if o.posture_aggregate == "min":
        t = cp.Variable(name=ctx.name("tl"))
        ctx.constraints.append(t <= logdet)
        return _Term(o, None, t, kappa**k)
    return _Term(o, None, o.posture_weights(N) @ logdet, kappa**k)


def _ellipsoid_wm_term(ctx: _Context, o: Objective) -> _Term:
    r"""The paper ellipsoid's :math:`w_m` (power cones + LMI, see the module): per posture
    :math:`\sigma_j^{1/3} r_j^{2/3} \ge z_p` and :math:`\sum_j \sigma_j k_j k_j^T \preceq z_p I` (a scalar row for a
    1-D task, one second-order cone for 2-D, an LMI for 3-D), the factors scaled so that :math:`z_p` is near 1."""
    data, N, m = ctx.data, ctx.N, ctx.m
    # Per-posture normalisation: K_p -> kappa_p K_p with kappa_p = w_m at the start design, so that every
    # posture's epigraph variable z_p = w_m,p / kappa_p is near 1 (exact for any kappa_p > 0).
    K0 = _prepare.ellipsoid_factor(data, ctx.alignment, o.measure, o.c_comp, o.payload_mass)  # (N, m, k)
    S0 = np.einsum("pja,j,pjb->pab", K0, 1.0 / ctx.r0**2, K0)
    with np.errstate(divide="ignore", invalid="ignore"):
        kp = np.linalg.eigvalsh(S0)[:, -1] ** -0.5
    kp = np.where(np.isfinite(kp) & (kp > 0), kp, 1.0)
    kappa = float(np.median(kp))
    k = K0.shape[2]
    if k > 2:
        # one scale for every posture: with the 3 x 3 LMIs, Clarabel returns "solved" designs up to 6% short of the
        # optimum when each posture has its own (random spatial problems against the certified fast path)
        kp = np.full_like(kp, kappa)
    pairs = [(a, b) for a in range(k) for b in range(a, k)]
    # in the scaled half-ranges rs = r / r_scale: w_m(K, r_scale rs) = r_scale w_m(K, rs), K~ = kp / r_scale K
    K = (kp / ctx.r_scale)[:, None, None] * K0
    sig = cp.Variable(N * m, name=ctx.name("sigma"), nonneg=True)
    # the (N,) entries of sum_j sigma_j k_j k_j^T, each one sparse matrix times sigma
    prow, pcol = np.repeat(np.arange(N), m), np.arange(N * m)
    ent = {(a, b): sp.csr_matrix(((K[:, :, a] * K[:, :, b]).reshape(-1), (prow, pcol)), shape=(N, N * m)) @ sig
           for a, b in pairs}
    z, value, log_value, scale = ctx.epigraph(o, kp, kappa)
    jidx = np.tile(np.arange(m), N)
    A = ctx.alignment  # a zero column of A has k_j = 0: no cone, no share
    live = np.any(A != 0, axis=1).reshape(-1) if A.ndim == 3 else np.tile(np.any(A != 0, axis=0), N)
    zj = z[np.repeat(np.arange(N), m)]
    # z <= sigma^(1/3) rs^(2/3) (sigma rs^2 >= z^3): one power cone per posture and live actuator
    if live.all():
        ctx.constraints.append(cp.constraints.PowCone3D(sig, ctx.rs[jidx], zj, 1.0 / 3.0))
    else:
        ctx.constraints.append(cp.constraints.PowCone3D(sig[live], ctx.rs[jidx[live]], zj[live], 1.0 / 3.0))
    if k == 1:
        ctx.constraints.append(ent[(0, 0)] <= z)
    elif k == 2:
        a, b, c = ent[(0, 0)], ent[(0, 1)], ent[(1, 1)]
        ctx.constraints.append(cp.SOC(2 * z - a - c, cp.vstack([2 * b, c - a]), axis=0))
    else:
        for p in range(N):
            Mp = cp.bmat([[(z[p] if a == b else 0) - ent[(min(a, b), max(a, b))][p] for b in range(k)]
                          for a in range(k)])
            ctx.constraints.append(Mp >> 0)
    return _Term(o, value, log_value, scale)


def _term(ctx: _Context, o: Objective) -> _Term:
    """The encoding of one objective term (the four kinds :func:`convex_support` admits)."""
    if o.representation == "polytope":
        return _linear_term(ctx, o, _facet_rows if o.index == "w_m" else _support_rows)
    if o.representation == "mvie":
        return _mvie_term(ctx, o)
    return _ellipsoid_wm_term(ctx, o)


def build_convex_problem(space: DesignSpace, objective, data: PostureData, *,
                         constraint_objective=None) -> ConvexProblem:
    r"""Build the convex program maximising ``objective`` over the limits of ``space`` at the postures of ``data``.

    .. math::
        \max_{r}\ f(r)\quad \text{s.t.}\quad \textstyle\sum_j w_j r_j = b,\ r^{lo} \le r \le r^{hi},\ \text{ties},
        \ [\,g(r) \ge \varepsilon\,]

    Parameters
    ----------
    space : design space with free limits and a fixed alignment.
    objective : :class:`~optimize.objectives.Objective` or :class:`~optimize.objectives.CombinedObjective` (see the
        module docstring for what is convex).
    data : posture data (singular postures already removed).
    constraint_objective : optional objective :math:`g` held above the Parameter ``epsilon`` (epsilon-constraint
        Pareto fronts).

    Raises
    ------
    ValueDomainError
        If the problem is not one this back end solves (the message says why).
    """
    return _build(space, objective, data, constraint_objective=constraint_objective)


def _build(space: DesignSpace, objective, data: PostureData, *, constraint_objective=None,
           start_limits=None) -> ConvexProblem:
    """:func:`build_convex_problem`, optionally with the start's projected limits already computed."""
    t0 = time.perf_counter()
    why = convex_support(space, objective, data, constraint_objective)
    if why:
        raise ValueDomainError(f"not a convex problem for this back end: {why}")
    ctx = _Context(space, data, start_limits)
    terms = tuple(_term(ctx, o) for o in objective_terms(objective))
    if isinstance(objective, CombinedObjective):
        goal = sum(lam * (t.log_value + np.log(t.scale)) for lam, t in zip(objective.lambdas, terms))
    else:
        goal = terms[0].value if terms[0].value is not None else terms[0].log_value
    budget = cp.Parameter(nonneg=True, name="budget", value=space.budget)
    eps, eps_log, cterm, extra = None, False, None, []
    if constraint_objective is not None:
        cterm = _term(ctx, constraint_objective)
        eps = cp.Parameter(name="epsilon", value=0.0)
        if cterm.value is not None:
            extra.append(cterm.value >= eps)
        else:
            eps_log = True
            extra.append(cterm.log_value >= eps)
    cons = ctx.constraints + ctx.design_constraints(budget) + extra
    prob = cp.Problem(cp.Maximize(goal), cons)
    if not prob.is_dcp():
        raise ValueDomainError("internal error: the built problem is not DCP")
    return ConvexProblem(prob, ctx.rs, budget, eps, eps_log, space, objective, constraint_objective, terms, cterm,
                         time.perf_counter() - t0, ctx.r_scale, tuple(ctx.holds))


def _term_value(t: _Term) -> float:
    """A term's aggregate at the solution."""
    if t.value is not None and t.value.value is not None:
        return t.scale * float(t.value.value)
    return t.scale * float(np.exp(float(t.log_value.value)))


def _set_bounds(problem: ConvexProblem, budget: float | None, epsilon: float | None) -> None:
    """Set the budget and the Pareto bound Parameters (``None``: keep)."""
    if budget is not None:
        problem.budget.value = float(budget)
    if epsilon is None:
        return
    if problem.epsilon is None or problem.constraint_term is None:
        raise ValueDomainError("this problem has no Pareto bound: build it with constraint_objective")
    sc = problem.constraint_term.scale
    if problem.epsilon_log:
        if epsilon <= 0:
            raise ValueDomainError(f"epsilon must be positive for a log-bounded objective, got {epsilon}")
        problem.epsilon.value = float(np.log(epsilon) - np.log(sc))
    else:
        problem.epsilon.value = float(epsilon / sc)


#: Why no design of a space has a force set at some posture (a row of :attr:`optimize._prepare.FacetData.hold`).
HOLD_REFUSAL = ("with any design of the space the actuators cannot hold the arm against gravity at every posture: "
                "along a joint direction that does not move the tip, their largest torque is less than the gravity "
                "torque there (with room to spare), so the force set would be empty")


#: Why no design of a space has a force set at every posture, where each posture alone could have one.
HOLD_REFUSAL_JOINT = ("no design of the space holds the arm against gravity at every posture at once: each posture "
                      "alone can be held by some split of the budget, but no one split holds them all (along a joint "
                      "direction that does not move the tip the actuators' largest torque falls short of the "
                      "gravity torque somewhere, so the force set would be empty there)")


def _unmet_alone(design_set, e: np.ndarray, C: np.ndarray) -> bool:
    """Whether some holding row ``e + C r`` no design of the set keeps :data:`optimize._prepare.HOLD_MARGIN` clear
    (its largest value, a knapsack, is below the margin)."""
    return bool(np.any(design_set.row_max(e, C) < _prepare.HOLD_MARGIN))


def holding_refusal(space: DesignSpace, terms, data: PostureData) -> str | None:
    """Why no design of ``space`` meets the holding rows (:attr:`optimize._prepare.FacetData.hold`) of the exact-set
    MFE ``terms`` at the postures of ``data`` (:data:`HOLD_REFUSAL`: one row alone; :data:`HOLD_REFUSAL_JOINT`: all
    at once, by an LP), or ``None`` if some design does (or the rows depend on a free alignment). Asked only once a
    solver has failed (:func:`optimize.solvers.solve`), so that an infeasible solve is said in words."""
    if space.alignment_free or not space.limits_free:  # rows of a free alignment; no design set without a budget
        return None
    ds = space.design_set
    if ds is None:
        return None
    holds = [_prepare.facets(data, space.fixed_alignment(data), space.centre_ratio, o.measure, o.payload_mass).hold
             for o in terms if o.measure == "MFE" and o.representation != "ellipsoid"]
    rows = [h for h in holds if h is not None]
    if not rows:
        return None
    e, C = np.concatenate([h[0] for h in rows]), np.concatenate([h[1] for h in rows])
    if _unmet_alone(ds, e, C):
        return HOLD_REFUSAL
    y = cp.Variable(ds.n_groups)
    cons = [ds.w @ y == ds.b, y >= ds.lo, (C @ ds.E) @ y + e >= _prepare.HOLD_MARGIN]
    if ds.finite_hi:
        fin = np.flatnonzero(np.isfinite(ds.hi))
        cons.append(y[fin] <= ds.hi[fin])
    prob = cp.Problem(cp.Minimize(0), cons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver=cp.CLARABEL)
    return HOLD_REFUSAL_JOINT if prob.status in ("infeasible", "infeasible_inaccurate") else None


def solve_with_clarabel(prob: cp.Problem, tol: float, max_iter: int, *, refine_first: bool | None = None):
    """Solve with Clarabel down a ladder of settings: ``(raw result, cvxpy setup time)``.

    Interior-point runs that stall (non-strict complementarity at degenerate optima) are retried with a shorter step
    or without equilibration, then at tolerances 10, 100 and 1000 times looser; the first fully solved run wins. An
    LP is first tried without iterative refinement of the KKT solves (about 40% of Clarabel's time on the polytope
    LPs; ``refine_first=False`` asks the same of any problem, e.g. the sizing SOCPs, where it halves the time): the
    stopping test uses the true residuals, so "Solved" certifies the same tolerances either way, and a run that does
    not fully solve continues down the ladder with the defaults."""
    t0 = time.perf_counter()
    setup = 0.0
    raw, last_error = None, None
    ladder: list[dict] = [{}, {"max_step_fraction": 0.9}, {"equilibrate_enable": False}, {"_tol": 10.0},
                          {"_tol": 1e2}, {"_tol": 1e3}]
    if (prob.is_lp() if refine_first is None else not refine_first):
        ladder.insert(0, {"iterative_refinement_enable": False})
    for extra in ladder:
        t_try = tol * extra.get("_tol", 1.0)
        opts = dict(tol_gap_abs=t_try, tol_gap_rel=t_try, tol_feas=t_try, max_iter=max_iter,
                    **{k: v for k, v in extra.items() if not k.startswith("_")})
        t1 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                data, chain, inv = prob.get_problem_data(cp.CLARABEL, solver_opts=opts)
                t1 = time.perf_counter()
                raw = chain.solve_via_data(prob, data, False, False, opts)
                prob.unpack_results(raw, chain, inv)
        except cp.error.SolverError as e:  # Clarabel stopped without a solution (e.g. InsufficientProgress)
            last_error, raw = e, None
            setup += t1 - t0
            t0 = time.perf_counter()
            log.info("Clarabel failed with %s; retrying", opts)
            continue
        setup += t1 - t0
        if str(raw.status) == "Solved":
            break
        log.info("Clarabel returned %s with %s; retrying", raw.status, opts)
        t0 = time.perf_counter()
    if raw is None:
        raise SolverError(f"Clarabel failed: {last_error}", status="SolverError", solver="CLARABEL") from last_error
    return raw, setup


def solve_convex_problem(problem: ConvexProblem, *, budget: float | None = None, epsilon: float | None = None,
                         tol: float = 1e-11, max_iter: int = 200) -> ConvexSolution:
    """Solve a built problem with Clarabel (optionally at another ``budget`` or Pareto bound ``epsilon``).

    ``epsilon`` is the bound on the constrained objective's value (its log is taken when the problem bounds the log).

    Raises
    ------
    SolverError
        With Clarabel's status when it does not reach an optimal solution.
    """
    _set_bounds(problem, budget, epsilon)
    prob = problem.problem
    raw, setup = solve_with_clarabel(prob, tol, max_iter)
    status = prob.status
    sstat = str(getattr(raw, "status", status))
    if status not in _OK or problem.half_range.value is None:
        raise SolverError(f"Clarabel did not solve the design problem: status {sstat} ({status})", status=sstat,
                          solver="CLARABEL")
    if status != "optimal":
        log.warning("Clarabel returned %s (%s)", status, sstat)
    p, d = float(raw.obj_val), float(raw.obj_val_dual)
    r = np.maximum(np.asarray(problem.half_range.value, dtype=float), 0.0) * problem.r_scale
    b = float(problem.budget.value)
    miss = abs(float(problem.space.budget_weights @ r) - b)
    if miss > 1e-6 * b:  # Clarabel's tolerances are absolute below 1: far from unit scale it can stop off the budget
        raise SolverError(f"Clarabel's answer misses the budget {b:g} by {miss / b:.2g} of it (status {sstat}): the "
                          "problem is badly scaled; express limits in units near 1", status=sstat, solver="CLARABEL")
    tv = tuple(_term_value(t) for t in problem.terms)
    value = float(prob.value) if isinstance(problem.objective, CombinedObjective) else tv[0]
    gap = _value_gap(problem, p, d, value, tol)
    return ConvexSolution(status, sstat, r, value, tv, p, d,
                          gap, gap / max(1.0, abs(value)), int(raw.iterations), float(raw.solve_time), setup)


#: Clarabel's answer is feasible and its dual objective a bound only to its tolerances: the certificate adds this
#: many tolerances of the value (an independent optimum beat Clarabel's by 2.3e-11 relative at tol 1e-11, 4x the
#: bare |p - d|).
TOLERANCE_MARGIN = 10.0


def _value_gap(problem: ConvexProblem, p: float, d: float, value: float, tol: float) -> float:
    r"""The certificate's gap in the objective's own units: Clarabel's :math:`|p - d|` of the normalised problem in
    those units (times the term's scale, where the problem maximises ``value / scale``; times the value, to first
    order, where it maximises the log), plus :data:`TOLERANCE_MARGIN` tolerances of the value for the residuals
    within which the dual bound holds. A combined objective is solved in its own units.

    The holding rows are kept :data:`optimize._prepare.HOLD_MARGIN` clear; what the designs closer to them could
    gain is at most that margin times the rows' duals (the optimal value is concave in the rows' offsets), and is
    added."""
    gap = abs(p - d) + _prepare.HOLD_MARGIN * sum(float(np.sum(np.abs(c.dual_value))) for c in problem.holds
                                                  if c.dual_value is not None)
    if not isinstance(problem.objective, CombinedObjective):
        gap *= problem.terms[0].scale if problem.terms[0].value is not None else abs(value)
    return gap + TOLERANCE_MARGIN * tol * max(1.0, abs(value))


@dataclass(frozen=True)
class WorstCaseSolution:
    """Result of :func:`solve_worst_case`: the convex solution on the final posture subset and how it was reached.

    Attributes
    ----------
    solution : the :class:`ConvexSolution` of the last subset problem.
    subset : indices of the postures in the last subset problem.
    rounds : number of subset problems solved.
    value : the design's worst case over *all* postures (evaluated), equal to its worst case over the subset.
    """

    solution: ConvexSolution
    subset: np.ndarray
    rounds: int
    value: float


def worst_case_supported(objective) -> bool:
    """Whether :func:`solve_worst_case` applies: one Objective with the "min" aggregate (not the MVIE)."""
    return (isinstance(objective, Objective) and objective.posture_aggregate == "min"
            and objective.representation != "mvie")


def solve_worst_case(space: DesignSpace, objective: Objective, data: PostureData, posture_values, *,
                     initial: int = 8, add: int = 12, max_rounds: int = 60, rtol: float = 1e-9,
                     tol: float = 1e-11) -> WorstCaseSolution:
    r"""Worst-case objectives by constraint generation over postures (exact).

    .. math::
        \max_r \min_{p \in S} w_p(r) \;\ge\; \max_r \min_{p} w_p(r) \;\ge\; \min_p w_p(r_S^\star)

    Solve the convex problem on a subset ``S`` of the postures (the lowest ones at the start design and evenly spaced
    ones), evaluate the optimum :math:`r_S^\star` at every posture with ``posture_values(r) -> (N,)``, add the
    postures below the subset's worst case and repeat. When no posture outside ``S`` is below
    :math:`\min_{p\in S} w_p(r_S^\star)` (to ``rtol``) both bounds meet: :math:`r_S^\star` is a global optimum over
    all postures, certified by the subset problem's duality gap. Far fewer postures reach the solver, and the subset
    problems are better conditioned than the full one.
    """
    if not worst_case_supported(objective):
        raise ValueDomainError("solve_worst_case needs one Objective with the 'min' aggregate (not the MVIE)")
    N = data.n_postures
    r0 = space.project_limits(space.start.half_range)
    v0 = np.asarray(posture_values(r0), dtype=float)
    order = np.argsort(v0)
    S = set(order[: min(initial // 2, N)].tolist()) | set(np.linspace(0, N - 1, min(initial - initial // 2, N))
                                                            .round().astype(int).tolist())
    for rounds in range(1, max_rounds + 1):
        idx = np.array(sorted(S))
        sol = solve_convex_problem(_build(space, objective, data.subset(idx), start_limits=r0), tol=tol)
        v = np.asarray(posture_values(sol.half_range), dtype=float)
        inner = float(np.min(v[idx]))
        outside = np.setdiff1d(np.arange(N), idx)
        low = outside[v[outside] < inner - rtol * max(abs(inner), 1e-300)]
        if low.size == 0:
            return WorstCaseSolution(sol, idx, rounds, float(np.min(v)))
        S |= set(low[np.argsort(v[low])][:add].tolist())
    raise SolverError(f"constraint generation over postures did not converge in {max_rounds} rounds",
                      status="MaxRounds", solver="CLARABEL")
