r"""Nonlinear back end (CasADi + IPOPT): free alignment coefficients, volume and isotropy indices, combinations.

.. math::
    \max_{r, a}\ f(r, a)\quad\text{s.t.}\quad (r, a) \in \mathcal{D},\ [\,g(r, a) \ge \varepsilon\,]

over the half-ranges :math:`r` and the free alignment entries :math:`a`. Each objective is a term of
:mod:`optimize.nlp_terms` (its index per posture, without an SVD), mapped over the postures and aggregated: mean (and
weighted), geomean (:math:`\sum\omega_p\log w_p`) or min (one epigraph variable). IPOPT runs from several seeded,
spread-out starts (:meth:`DesignSpace.starting_designs`); the best successful local optimum wins and the number of
starts that reached it is the certificate.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.optimize

from manipulability.arms.base import PostureData
from manipulability.errors import SolverError, ValueDomainError

from . import _prepare, interrupt, progress
from .design_space import DesignSpace
from .nlp_terms import DesignSymbols, Term, ellipsoid_term, mvie_term, polytope_term, symbolic_alignment, velocity_term
from .objectives import CombinedObjective, Objective, objective_terms

__all__ = ["NlpProblem", "NlpSolution", "NlpStart", "MultiStartError", "nlp_support", "build_nlp_problem",
           "solve_nlp_problem"]

log = logging.getLogger(__name__)

def nlp_support(space: DesignSpace, objective, data: PostureData, constraint=None) -> str | None:
    """Whether the NLP back end handles a problem.

    Parameters
    ----------
    space : the design space.
    objective : an :class:`~optimize.objectives.Objective` or :class:`~optimize.objectives.CombinedObjective`.
    data : the posture data (its shapes decide what is supported).
    constraint : an optional :class:`~optimize.objectives.Objective` held above a Pareto bound.

    Returns
    -------
    ``None`` if every term is supported, else the reason (one line).
    """
    terms = objective_terms(objective, constraint)
    return next((why for o in terms if (why := _term_support(o, space, data))), None)


def _term_support(o: Objective, space: DesignSpace, data: PostureData) -> str | None:
    k, n = data.J.shape[1], data.J.shape[2]
    square = k == n
    if o.measure == "velocity":
        if space.start.speed_limits is None:
            return "measure 'velocity' needs speed_limits on the start actuation"
        if not square:
            return "measure 'velocity' is supported for square arms only"
        if o.index != "w_m":
            return f"velocity index {o.index!r} is not supported by the NLP back end (only w_m)"
        if o.failures:
            return "velocity with failures is not supported"
        return None
    if o.representation == "ellipsoid":
        if o.measure == "MFE" and not _prepare.s_form("MFE", data):
            return "the MFE ellipsoid of a redundant arm under gravity is not supported"
        if space.start.posture_dependent and not _prepare.s_form(o.measure, data):
            return (f"the {o.measure} ellipsoid of a redundant arm (its P-form) is not supported with moment arms that "
                    "change with the posture")
        return None  # Objective itself rejects a support index and failures outside representation 'polytope'
    if o.representation == "mvie":
        if o.measure == "MFE" and not square and space.alignment_free:
            return "MVIE of a redundant arm's MFE with free alignment is not supported"
        return None
    if o.measure == "MFE" and not square and o.index in ("w_v", "w_r", "support"):
        return f"polytope {o.index} of a redundant arm's MFE is not supported"
    if o.failures and o.index == "w_r":
        return "polytope w_r with failures is not supported"
    return None


def _build_term(sym: DesignSymbols, o: Objective) -> Term:
    if o.measure == "velocity":
        return velocity_term(sym, o)
    if o.representation == "ellipsoid":
        return ellipsoid_term(sym, o)
    if o.representation == "mvie":
        return mvie_term(sym, o)
    return polytope_term(sym, o)


@dataclass(frozen=True, eq=False)
class NlpProblem:
    """A built NLP: the IPOPT solver and the layout of the decision vector.

    ``x = [r / r_scale (m), a (n_free), then per term: its aux / aux_scales (n_aux * N), for a "min" term its
    epigraph variable / f_starts]``; constraints ``g = [budget (1 if limits free), ties, column norms, holding rows,
    then per term: its constraints and for a "min" term the epigraph rows, Pareto bound]``, each normalised at the
    start design. ``aggregates`` says where each term's variables sit in ``x`` and how they are scaled.
    """

    solver: ca.Function
    space: DesignSpace
    objective: Objective | CombinedObjective
    constraint_objective: Objective | None
    terms: tuple[Term, ...]
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    n_x: int
    term_values: ca.Function  # x -> (n_terms + has_constraint,) aggregate values f_i
    aggregates: tuple[_Aggregate, ...]
    budget_row: int | None
    epsilon_row: int | None
    epsilon_log: bool
    scale: float
    n_postures: int
    build_time: float = 0.0
    r_scale: float = 1.0
    epsilon_scale: float = 1.0


@dataclass(frozen=True)
class NlpStart:
    """One IPOPT run: its start, status, objective and design."""

    half_range0: np.ndarray
    alignment0: np.ndarray
    status: str
    success: bool
    goal: float
    half_range: np.ndarray
    alignment_values: np.ndarray
    iterations: int


@dataclass(frozen=True)
class NlpSolution:
    """Best of the multi-start IPOPT runs.

    Attributes
    ----------
    status : IPOPT's return status of the best run.
    half_range, alignment_values : the best design.
    value : the objective as the NLP sees it (aggregate for one objective, sum of weighted logs for a combination).
    term_values : each term's aggregate value.
    starts : every run (:class:`NlpStart`), ``n_at_best`` how many successful runs reached the best value (1e-6 rel.).
    iterations : total IPOPT iterations, ``solve_time`` total wall time [s].
    """

    status: str
    half_range: np.ndarray
    alignment_values: np.ndarray
    value: float
    term_values: tuple[float, ...]
    starts: tuple[NlpStart, ...]
    n_at_best: int
    iterations: int
    solve_time: float = field(default=0.0)


class _Stack:
    """Decision variables or constraints as they are assembled: expressions and their bounds, in order."""

    def __init__(self):
        self.exprs: list = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.size = 0

    def add(self, expr, lower, upper) -> int:
        """Append ``expr`` with bounds (broadcast to its size); the index of its first entry."""
        lo, hi = (np.atleast_1d(np.asarray(b, dtype=float)).reshape(-1) for b in (lower, upper))
        n = int(expr.numel())
        self.exprs.append(expr)
        self.lower.append(np.broadcast_to(lo, (n,)))
        self.upper.append(np.broadcast_to(hi, (n,)))
        self.size += n
        return self.size - n

    def vector(self):
        return ca.vertcat(*self.exprs) if self.exprs else ca.MX(0, 1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.concatenate([np.zeros(0)] + self.lower).astype(float),
                np.concatenate([np.zeros(0)] + self.upper).astype(float))


@dataclass(frozen=True)
class _Aggregate:
    """One term aggregated over the postures in the NLP: its value, log value and value at the start design, and
    where its variables sit in ``x``."""

    value: ca.MX
    log_value: ca.MX
    f_start: float
    aux_slice: tuple[int, int]
    aux_scale: np.ndarray
    min_index: int | None


def _limit_bounds(space: DesignSpace, terms) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the half-ranges (the start's when the limits are fixed), with a small positive floor when a term
    divides by them."""
    lo_r = np.array(space.lower if space.limits_free else space.start.half_range, dtype=float)
    hi_r = np.array(space.upper if space.limits_free else space.start.half_range, dtype=float)
    if any(term.needs_positive_r for term in terms) and space.limits_free:
        lo_r = np.maximum(lo_r, 1e-6 * space.total)
    return lo_r, hi_r


def _best_inradius(space: DesignSpace, term: Term, rows: tuple[np.ndarray, np.ndarray], p: int, lo_r,
                   hi_r) -> float:
    r"""The largest inradius about the operating point at posture ``p`` over the design space, an LP (HiGHS):
    :math:`\max t` s.t. :math:`t \le e_i + C_i r` for every facet, the budget, ties, bounds and holding rows."""
    e, C = rows[0][p], rows[1][p]
    m = space.n_actuators
    a_ub = [np.hstack([-C, np.ones((C.shape[0], 1))])] + [np.hstack([-Ch, np.zeros((Ch.shape[0], 1))])
                                                          for _, Ch in term.holds]
    b_ub = [e] + [eh for eh, _ in term.holds]
    a_eq, b_eq = [], []
    if space.budget is not None:
        a_eq.append(np.append(space.budget_weights, 0.0))
        b_eq.append(space.budget)
    for group in space.ties:
        for j in group[1:]:
            row = np.zeros(m + 1)
            row[j], row[group[0]] = 1.0, -1.0
            a_eq.append(row)
            b_eq.append(0.0)
    res = scipy.optimize.linprog(np.append(np.zeros(m), -1.0), A_ub=np.vstack(a_ub), b_ub=np.concatenate(b_ub),
                                 A_eq=np.array(a_eq) if a_eq else None, b_eq=np.array(b_eq) if b_eq else None,
                                 bounds=list(zip(lo_r, hi_r)) + [(None, None)], method="highs")
    return -float(res.fun) if res.status == 0 else -np.inf


def _check_inside(space: DesignSpace, terms, data: PostureData, lo_r, hi_r) -> None:
    """A ValueDomainError naming the postures at which no design of the space has the operating point strictly
    inside the set, for a term whose variables need it there (``Term.inside``): its index is 0 at those postures
    for every design, and the NLP would have no feasible point ("Infeasible_Problem_Detected" from every start). The
    LP runs only for the postures where the start design has the point outside or on the boundary."""
    r0 = np.clip(space.project_limits(space.start.half_range), lo_r, hi_r)
    for term in terms:
        if term.inside is None:
            continue
        e, C = term.inside
        at_start = np.min(e + C @ r0, axis=1)
        tol = 1e-9 * max(float(np.max(np.abs(e + C @ r0))), 1e-300)
        candidates = [int(p) for p in np.flatnonzero(at_start <= tol)]
        if space.limits_free:
            candidates = [p for p in candidates if _best_inradius(space, term, (e, C), p, lo_r, hi_r) <= tol]
        if len(candidates):
            o = term.objective
            point = "F = 0" if o.measure == "MFE" else "the drift"
            hold = "; the actuators cannot hold the arm there with no force at the tip" if o.measure == "MFE" and \
                np.any(data.gravity) else ""
            angles = ", ".join("(" + ", ".join(f"{v:.4g}" for v in np.degrees(data.q[p])) + ")" for p in candidates[:3])
            raise ValueDomainError(
                f"{o.representation} {o.index} of the {o.measure}: no design of the space has the operating point "
                f"({point}) inside the set at postures {candidates} (joint angles [deg] {angles}"
                f"{', ...' if len(candidates) > 3 else ''}), so the index is 0 there for every design{hold}; leave "
                "those postures out, or widen the limit bounds or the budget")


def _design_rows(g: _Stack, space: DesignSpace, rs, a, r_scale: float, terms) -> int | None:
    """The design space's rows on the scaled half-ranges ``rs = r / r_scale`` and the alignment values ``a``: budget,
    ties, column norms and the terms' holding rows; the budget's row (``None`` with fixed limits)."""
    budget_row = None
    if space.budget is not None:  # free limits
        budget_row = g.add(ca.dot(ca.DM(space.budget_weights), rs), space.budget / r_scale, space.budget / r_scale)
    for group in space.ties:
        for j in group[1:]:
            g.add(rs[j] - rs[group[0]], 0.0, 0.0)
    if space.fixed_column_norms:
        A = symbolic_alignment(space, a)
        for j, norm in zip(space.fixed_column_norms, space.column_norms):
            g.add(ca.sumsqr(A[:, j]) / norm**2 - 1.0, 0.0, 0.0)
    for term in terms:  # the design holds the arm along joint directions that do not move the tip, with room
        for e, C in term.holds:  # (IPOPT meets constraints to its tolerance: 10 of the convex solvers' margins)
            g.add(ca.mtimes(ca.DM(C), r_scale * rs) + ca.DM(e), 10 * _prepare.HOLD_MARGIN, np.inf)
    return budget_row


def _aux_start(term: Term, r0, a0, N: int) -> np.ndarray:
    return np.asarray(term.init_aux(r0, a0), dtype=float).reshape(term.n_aux, N) if term.n_aux else np.zeros((0, N))


def _scales(term: Term, r0, a0, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At the start design: the auxiliaries' start (n_aux, N), their typical sizes (n_aux,) and the constraints'
    typical sizes with zero auxiliaries (n_g,)."""
    aux0 = _aux_start(term, r0, a0, N)
    aux_scale = np.ones(term.n_aux)
    for i in range(term.n_aux):
        med = float(np.median(np.abs(aux0[i]))) if N else 0.0
        aux_scale[i] = med if np.isfinite(med) and med > 0 else 0.0
    fallback = aux_scale[aux_scale > 0].max() if np.any(aux_scale > 0) else 1.0
    aux_scale = np.where(aux_scale > 0, aux_scale, fallback)
    if not term.n_g:
        return aux0, aux_scale, np.ones(0)
    g0 = np.abs(np.array(term.fun.map(N)(r0, a0, np.zeros((term.n_aux, N)), term.const)[2]))  # (n_g, N)
    g_scale = np.median(g0, axis=1)
    top = float(np.max(g_scale)) if g_scale.size else 1.0
    g_scale = np.where(np.isfinite(g_scale) & (g_scale > 1e-12 * max(top, 1e-300)), g_scale, max(top, 1e-300))
    return aux0, aux_scale, g_scale


def _add_term(x: _Stack, g: _Stack, term: Term, r, a, r0, a0, N: int) -> _Aggregate:
    """Add a term's variables and constraints, each scaled at the start design, and aggregate it over the
    postures (an epigraph variable for "min")."""
    aux0, aux_scale, g_scale = _scales(term, r0, a0, N)
    mapped = term.fun.map(N)
    aux = ca.MX.sym("aux", term.n_aux, N)
    lb_scaled = np.where(term.aux_lb > 0, 1e-12, term.aux_lb / aux_scale)  # tiny positive floors are relative
    aux_slice = (x.add(ca.vec(aux), np.tile(lb_scaled, N), np.tile(term.aux_ub / aux_scale, N)), term.n_aux)
    value, log_value, rows = mapped(r, a, ca.diag(ca.DM(aux_scale)) @ aux if term.n_aux else aux, ca.DM(term.const))
    if term.n_g:
        g.add(ca.vec(ca.diag(ca.DM(1.0 / g_scale)) @ rows), 0.0, np.inf)
    o = term.objective
    weights = o.posture_weights(N)
    v0 = np.array(mapped(r0, a0, aux0, term.const)[0]).reshape(-1)
    min_index = None
    if o.posture_aggregate == "min":
        f_start = float(np.min(np.abs(v0))) if np.min(np.abs(v0)) > 0 else float(np.max(np.abs(v0)) or 1.0)
        epigraph = ca.MX.sym("T")
        min_index = x.add(epigraph, -np.inf if o.representation == "polytope" and o.index == "w_m" else 1e-12,
                          np.inf)
        g.add((ca.vec(value) - f_start * epigraph) / f_start, 0.0, np.inf)
        agg, log_agg = f_start * epigraph, ca.log(f_start * epigraph)
    elif o.posture_aggregate == "mean":
        f_start = abs(float(weights @ v0)) or 1.0
        agg = ca.mtimes(value, ca.DM(weights))
        log_agg = ca.log(agg)
    else:
        lv0 = np.array(mapped(r0, a0, aux0, term.const)[1]).reshape(-1)
        f_start = float(np.exp(weights @ lv0)) if np.all(np.isfinite(lv0)) else 1.0
        log_agg = ca.mtimes(log_value, ca.DM(weights))
        agg = ca.exp(log_agg)
    f_start = f_start if np.isfinite(f_start) and f_start > 0 else 1.0
    return _Aggregate(agg, log_agg, f_start, aux_slice, aux_scale, min_index)


def _terms(space: DesignSpace, objective, constraint_objective, data: PostureData) -> list[Term]:
    """The terms of the objective and of the constraint objective (last), or a ValueDomainError saying why not."""
    why = nlp_support(space, objective, data, constraint_objective)
    if why:
        raise ValueDomainError(f"not supported by the NLP back end: {why}")
    sym = DesignSymbols(space, data)
    return [_build_term(sym, o) for o in objective_terms(objective, constraint_objective)]


def _goal(objective, aggs: list[_Aggregate]) -> tuple[ca.MX, float]:
    """What IPOPT maximises and its scale: the weighted logs of a combination, the log of a geomean (scale 1), or the
    aggregate over its start value."""
    if isinstance(objective, CombinedObjective):
        return sum(lam * agg.log_value for lam, agg in zip(objective.lambdas, aggs)), 1.0
    if objective.posture_aggregate == "geomean":
        return aggs[0].log_value, 1.0
    return aggs[0].value, aggs[0].f_start


def build_nlp_problem(space: DesignSpace, objective, data: PostureData, *, constraint_objective=None,
                      tol: float = 1e-10, max_iter: int = 3000, ipopt_options=None) -> NlpProblem:
    r"""Build the IPOPT problem maximising ``objective`` over ``space`` at the postures of ``data``.

    .. math::
        \max_{r, a}\ f(r, a)\quad\text{s.t.}\quad (r, a) \in \mathcal{D},\ [\,g(r, a) \ge \varepsilon\,]

    The budget and the Pareto bound :math:`\varepsilon` are constraint bounds, changed per solve without rebuilding.
    Everything IPOPT sees is normalised at the start design (half-ranges by the total output, auxiliary variables and
    constraints by their typical size there, aggregates by their start value), so the answer does not depend on the
    units of the arm.

    Parameters
    ----------
    space : the design space :math:`\mathcal{D}`.
    objective : an :class:`~optimize.objectives.Objective` or a :class:`~optimize.objectives.CombinedObjective`.
    data : the posture data (N postures).
    constraint_objective : an optional :class:`~optimize.objectives.Objective` :math:`g` held above the bound
        ``epsilon`` of :func:`solve_nlp_problem` (a point of an epsilon-constraint Pareto front).
    tol, max_iter, ipopt_options : IPOPT's tolerance, iteration limit and further options.

    Returns
    -------
    NlpProblem

    Raises
    ------
    ValueDomainError
        If a term is not supported (the message says why).
    """
    t0 = time.perf_counter()
    terms = _terms(space, objective, constraint_objective, data)
    N, r_scale = data.n_postures, float(space.total)  # half-ranges in units of the total output
    x, g = _Stack(), _Stack()
    rs, a = ca.MX.sym("rs", space.n_actuators), ca.MX.sym("a", len(space.free_alignment))
    lo_r, hi_r = _limit_bounds(space, terms)
    _check_inside(space, terms, data, lo_r, hi_r)
    x.add(rs, lo_r / r_scale, hi_r / r_scale)
    x.add(a, [e.low for e in space.free_alignment], [e.high for e in space.free_alignment])
    r0, a0 = np.clip(space.project_limits(space.start.half_range), lo_r, hi_r), space.alignment_values()
    budget_row = _design_rows(g, space, rs, a, r_scale, terms)
    aggs = [_add_term(x, g, term, r_scale * rs, a, r0, a0, N) for term in terms]
    eps_row, eps_log, eps_scale = None, False, 1.0
    if constraint_objective is not None:
        eps_log = constraint_objective.posture_aggregate == "geomean"
        eps_scale = 1.0 if eps_log else aggs[-1].f_start
        eps_row = g.add(aggs[-1].log_value if eps_log else aggs[-1].value / eps_scale, -np.inf, np.inf)
    goal, scale = _goal(objective, aggs)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": tol,
            "ipopt.max_iter": max_iter, "ipopt.acceptable_tol": 1e-7, "ipopt.mu_strategy": "adaptive",
            "ipopt.bound_relax_factor": 0.0, "show_eval_warnings": False, **(ipopt_options or {})}
    solver = ca.nlpsol("design", "ipopt", {"x": x.vector(), "f": -goal / scale, "g": g.vector()}, opts)
    (lbx, ubx), (lbg, ubg) = x.bounds(), g.bounds()
    return NlpProblem(
        solver, space, objective, constraint_objective, tuple(terms), lbx, ubx, lbg, ubg, x.size,
        ca.Function("term_values", [x.vector()], [ca.vertcat(*[agg.value for agg in aggs])]),
        tuple(aggs), budget_row, eps_row, eps_log, scale, N, time.perf_counter() - t0, r_scale, eps_scale)


def _x0(problem: NlpProblem, r0: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """Decision vector (scaled) for a start design: half-ranges r0 (physical) and alignment values a0."""
    x, N, r_scale = np.zeros(problem.n_x), problem.n_postures, problem.r_scale
    m, nf = problem.space.n_actuators, len(problem.space.free_alignment)
    r0 = np.clip(r0, problem.lbx[:m] * r_scale, problem.ubx[:m] * r_scale)
    x[:m], x[m:m + nf] = r0 / r_scale, a0
    for term, agg in zip(problem.terms, problem.aggregates):
        (off, na), mi, asc, fs = agg.aux_slice, agg.min_index, agg.aux_scale, agg.f_start
        aux0 = _aux_start(term, r0, a0, N)
        if na:
            lo = problem.lbx[off: off + na] * asc  # physical bounds of the first posture's block
            aux0 = np.clip(aux0, lo[:, None], term.aux_ub[:, None])
            x[off: off + na * N] = (aux0 / asc[:, None]).reshape(-1, order="F")
        if mi is not None:
            v = np.array(term.fun.map(N)(r0, a0, aux0, term.const)[0]).reshape(-1)
            x[mi] = (np.min(v) - 1e-3 * abs(np.min(v))) / fs
    return x


def _constraint_bounds(problem: NlpProblem, budget, epsilon) -> tuple[np.ndarray, np.ndarray]:
    """``lbg, ubg`` with the budget and the Pareto bound of this solve."""
    lbg, ubg = problem.lbg.copy(), problem.ubg.copy()
    if budget is not None:
        if problem.budget_row is None:
            raise ValueDomainError("this problem has fixed limits: no budget to set")
        lbg[problem.budget_row] = ubg[problem.budget_row] = float(budget) / problem.r_scale
    if epsilon is not None:
        if problem.epsilon_row is None:
            raise ValueDomainError("this problem has no Pareto bound: build it with constraint_objective")
        lbg[problem.epsilon_row] = float(np.log(epsilon)) if problem.epsilon_log else float(epsilon) / \
            problem.epsilon_scale
    return lbg, ubg


def _run(problem: NlpProblem, r0, a0, lbg, ubg) -> tuple[NlpStart, np.ndarray]:
    """One IPOPT run from a start design and its final decision vector."""
    m, nf = problem.space.n_actuators, len(problem.space.free_alignment)
    x0 = _x0(problem, r0, a0)
    try:
        sol = problem.solver(x0=x0, lbx=problem.lbx, ubx=problem.ubx, lbg=lbg, ubg=ubg)
        stats = problem.solver.stats()
        status, ok = str(stats.get("return_status", "unknown")), bool(stats.get("success", False))
        x, goal = np.array(sol["x"]).reshape(-1), -float(sol["f"]) * problem.scale
        iters = int(stats.get("iter_count", 0))
    except RuntimeError as e:  # evaluation errors inside IPOPT
        status, ok, x, goal, iters = f"error: {e}", False, x0, -np.inf, 0
    run = NlpStart(r0, a0, status, ok and bool(np.isfinite(goal)), goal, x[:m] * problem.r_scale, x[m:m + nf].copy(),
                   iters)
    return run, x


class MultiStartError(SolverError):
    """Every start of a multi-start IPOPT failed: ``statuses`` holds each start's IPOPT status, in the order run
    (``status`` the first of them in sorted order, as before)."""

    def __init__(self, message: str, statuses: tuple[str, ...]):
        super().__init__(message, status=sorted(statuses)[0], solver="IPOPT")
        self.statuses = statuses


def _failed_everywhere(problem: NlpProblem, runs) -> MultiStartError:
    statuses = sorted({s.status for s in runs})
    hint = ""
    if any(o.index == "w_r" for o in objective_terms(problem.objective)) and problem.space.limits_free:
        hint = ("; w_r does not depend on the size of the set, so its best designs may shrink actuators toward "
                "zero: bound the limits from below (limit_bounds) or combine w_r with w_m")
    if "Maximum_Iterations_Exceeded" in statuses:
        hint += "; the iteration limit (max_iter) was reached: raise max_iter or loosen tol"
    return MultiStartError(f"IPOPT failed from all {len(runs)} starts: {statuses}{hint}",
                           tuple(s.status for s in runs))


def solve_nlp_problem(problem: NlpProblem, *, starts: int = 16, seed: int = 0, budget: float | None = None,
                      epsilon: float | None = None, initial=None, label: str = "") -> NlpSolution:
    r"""Multi-start IPOPT: ``starts`` runs, from the ``initial`` designs and then seeded designs of the space.

    Parameters
    ----------
    problem : from :func:`build_nlp_problem`.
    starts : the number of IPOPT runs in all: the ``initial`` designs first (at most ``starts`` of them), then
        ``starts - len(initial)`` designs of :meth:`DesignSpace.starting_designs` (the start design first, then
        spread-out ones) with ``seed``.
    budget : another total output for this solve (free limits only; the starts are scaled onto it).
    epsilon : the Pareto bound on the constraint objective (its log for a geomean).
    initial : ``(half_range, alignment_values)`` starts tried first (e.g. warm starts along a Pareto front).
    label : what the progress reports of the starts name (e.g. the Pareto point).

    Each run is reported to :func:`optimize.progress.report` as stage ``"start"`` (``done`` of ``starts``; the
    label says which start and whether it is a warm start, the detail IPOPT's status and the value reached).

    Returns
    -------
    NlpSolution
        The best successful run; ``n_at_best`` successful runs reached its value to 1e-6 (relative).

    Raises
    ------
    SolverError
        When no start succeeds, with IPOPT's statuses and how many starts ran.
    """
    if isinstance(starts, (bool, np.bool_)) or not isinstance(starts, (int, np.integer)) or starts < 1:
        raise ValueDomainError(f"starts must be an integer >= 1, got {starts!r}")
    space = problem.space
    lbg, ubg = _constraint_bounds(problem, budget, epsilon)
    warm = list(initial or [])[:starts]
    designs = warm + (space.starting_designs(starts - len(warm), seed) if starts > len(warm) else [])
    if budget is not None:
        designs = [(r * budget / max(space.budget_weights @ r, 1e-300), a) for r, a in designs]
    t0 = time.perf_counter()
    runs, xs = [], []
    prefix = f"{label}: " if label else ""
    progress.report("start", 0, len(designs), f"{prefix}start 1/{len(designs)}")
    with interrupt.watching():  # IPOPT swallows Ctrl-C: raise it after the run instead of starting the next
        for k, (r0, a0) in enumerate(designs):
            run, x = _run(problem, np.asarray(r0, dtype=float), np.asarray(a0, dtype=float), lbg, ubg)
            interrupt.check()
            runs.append(run)
            xs.append(x)
            kind = " (warm)" if k < len(warm) else ""
            progress.report("start", k + 1, len(designs), f"{prefix}start {k + 1}/{len(designs)}{kind}",
                            f"{run.status}, value {run.goal:.6g}" if np.isfinite(run.goal) else run.status)
            if not run.success:
                log.info("IPOPT start %d: %s", len(runs), run.status)
    good = [s for s in runs if s.success]
    if not good:
        raise _failed_everywhere(problem, runs)
    ib = max((i for i, s in enumerate(runs) if s.success), key=lambda i: runs[i].goal)
    best, combined = runs[ib], isinstance(problem.objective, CombinedObjective)
    tol = 1e-6 if combined else 1e-6 * max(abs(best.goal), 1e-300)
    n_best = sum(1 for s in good if abs(s.goal - best.goal) <= tol)
    term_values = tuple(float(v) for v in np.array(problem.term_values(xs[ib])).reshape(-1))
    return NlpSolution(best.status, best.half_range, best.alignment_values, best.goal if combined else term_values[0],
                       term_values, tuple(runs), n_best, sum(s.iterations for s in runs), time.perf_counter() - t0)
