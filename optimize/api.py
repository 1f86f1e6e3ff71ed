r"""Design optimisation entry points: one optimum, a Pareto front, and a ranking of actuator topologies.

.. math::
    d^\star = \arg\max_{d \in \mathcal{D}} f(d),\qquad
    f(d) = \operatorname{agg}_p\, w\big(\mathcal{S}(d, q_p)\big)

over a :class:`~optimize.design_space.DesignSpace` :math:`\mathcal{D}` (the paper's "equal total actuator output",
section 3.1, as a constraint) for an :class:`~optimize.objectives.Objective` built from the indices of eqs. (19)-(21).
``solver="auto"`` uses the convex back end (:mod:`optimize.convex`, global optimum with a duality-gap certificate)
whenever the problem is one of its convex programs and the NLP back end (:mod:`optimize.nlp`, multi-start IPOPT)
otherwise. Every input is validated before any solver runs.
"""

from __future__ import annotations

import logging
import time
from typing import Mapping, Sequence

import numpy as np

from manipulability.actuation import Actuation
from manipulability.arms.base import Arm, PostureData
from manipulability.errors import DesignError, ShapeError, ValueDomainError

from . import convex, fast_convex, nlp
from .design_space import DesignSpace
from .evaluate import SINGULAR_CONDITION, check_singular, evaluate_design, objective_value, posture_values
from .objectives import CombinedObjective, Objective
from .result import Certificate, DesignResult, ParetoFront, TopologyComparison

__all__ = ["SOLVERS", "optimize_design", "pareto_front", "compare_topologies", "choose_backend", "prepare"]

log = logging.getLogger(__name__)

SOLVERS = ("auto", "convex", "cvxpy", "nlp")

#: Worst-case ("min") objectives over more postures than this are solved by constraint generation over postures
#: (:func:`optimize.convex.solve_worst_case`, exact): the solver sees only the postures that matter.
WORST_CASE_SUBSET_ABOVE = 40


# -- validation ------------------------------------------------------------------------------------------------------

def _solver_options(max_iter, tol) -> dict:
    """Validated solver options for the back ends (only those given)."""
    opts = {}
    if max_iter is not None:
        if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
            raise ValueDomainError(f"max_iter must be a positive integer, got {max_iter!r}")
        opts["max_iter"] = int(max_iter)
    if tol is not None:
        if not isinstance(tol, (int, float, np.floating)) or not np.isfinite(tol) or tol <= 0:
            raise ValueDomainError(f"tol must be a positive number, got {tol!r}")
        opts["tol"] = float(tol)
    return opts


def _terms(objective) -> tuple[Objective, ...]:
    if isinstance(objective, CombinedObjective):
        return objective.objectives
    if isinstance(objective, Objective):
        return (objective,)
    raise ValueDomainError(f"objective must be an Objective or CombinedObjective, got {type(objective).__name__}")


def _check_objective(objective, arm: Arm, space: DesignSpace, n_postures: int) -> None:
    for o in _terms(objective):
        if o.weights is not None and o.weights.size != n_postures:
            raise ShapeError(f"objective weights must have one entry per posture ({n_postures}), got {o.weights.size}")
        if o.direction is not None and o.direction.size != arm.task_dim:
            raise ShapeError(f"objective direction must have {arm.task_dim} entries (the task dimension), got "
                             f"{o.direction.size}")
        if o.measure == "IME" and getattr(arm, "task", None) == "full":
            raise ValueDomainError("the IME with a point-mass payload needs a translational task ('planar' or "
                                   "'position'), got 'full'")
        if o.measure == "velocity" and space.start.speed_limits is None:
            raise ValueDomainError("measure 'velocity' needs speed_limits on the design space's start actuation")


def _restrict(objective, keep: np.ndarray):
    """The objective with per-posture weights restricted to the kept postures."""
    def one(o: Objective) -> Objective:
        if o.weights is None:
            return o
        return Objective(o.measure, o.index, o.representation, o.aggregate, o.c_comp, o.payload_mass,
                         o.weights[keep], o.direction, o.failures)

    if isinstance(objective, CombinedObjective):
        return CombinedObjective(tuple((one(o), w) for o, w in objective.terms))
    return one(objective)


def prepare(arm: Arm, space: DesignSpace, postures, objectives, *, singular: str = "raise",
            singular_threshold: float = SINGULAR_CONDITION):
    """Validate everything and compute the posture data once: ``(data, kept_index, skipped_index, objectives)``.

    Raises a one-line error (before any solver runs) for a design space that does not fit the arm, objectives that do
    not fit the postures, and singular postures (unless ``singular="skip"``).
    """
    if not isinstance(arm, Arm):
        raise ValueDomainError(f"arm must be an Arm, got {type(arm).__name__}")
    if not isinstance(space, DesignSpace):
        raise ValueDomainError(f"space must be a DesignSpace, got {type(space).__name__}")
    if space.n_joints != arm.n_joints:
        raise ShapeError(f"the design space's alignment must have {arm.n_joints} rows (one per joint of the arm), "
                         f"got {space.n_joints}")
    if isinstance(postures, PostureData):
        data = postures
    else:
        data = arm.posture_data(postures)
    for obj in objectives:
        _check_objective(obj, arm, space, data.n_postures)
    kept_data, keep, skipped = check_singular(data, singular, singular_threshold)
    if skipped.size:
        log.info("skipping %d singular postures: %s", skipped.size, skipped.tolist())
        objectives = [_restrict(o, keep) for o in objectives]
    return kept_data, keep, skipped, list(objectives)


def choose_backend(space: DesignSpace, objective, data: PostureData, solver: str = "auto",
                   constraint_objective=None) -> str:
    """``"convex"`` or ``"nlp"`` for this problem, or a one-line error saying why neither fits."""
    if solver not in SOLVERS:
        raise ValueDomainError(f"unknown solver {solver!r}; valid solvers are {list(SOLVERS)}")
    why_c = convex.convex_support(space, objective, data)
    if why_c is None and constraint_objective is not None:
        why_c = convex.convex_support(space, constraint_objective, data)
    why_n = nlp.nlp_support(space, objective, data)
    if why_n is None and constraint_objective is not None:
        why_n = nlp.nlp_support(space, constraint_objective, data)
    if solver in ("convex", "cvxpy"):
        if why_c:
            raise ValueDomainError(f"solver {solver!r} cannot solve this problem: {why_c}")
        return "convex"
    if solver == "nlp":
        if why_n:
            raise ValueDomainError(f"solver 'nlp' cannot solve this problem: {why_n}")
        return "nlp"
    if why_c is None:
        return "convex"
    if why_n is None:
        return "nlp"
    raise ValueDomainError(f"no back end solves this problem: convex: {why_c}; nlp: {why_n}")


def _check_run_args(solver: str, starts: int, seed) -> None:
    if solver not in SOLVERS:
        raise ValueDomainError(f"unknown solver {solver!r}; valid solvers are {list(SOLVERS)}")
    if isinstance(starts, bool) or not isinstance(starts, (int, np.integer)) or starts < 1:
        raise ValueDomainError(f"starts must be an integer >= 1, got {starts!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueDomainError(f"seed must be an integer, got {seed!r}")


# -- values of reference designs -------------------------------------------------------------------------------------

def _reference_values(objective, arm, data, space: DesignSpace, conventional_c_comp):
    """Objective values (per term) of the start and of the conventional arm with the same total."""
    start_terms = [objective_value(o, arm, data, space.start) for o in _terms(objective)]
    conv = space.conventional()
    conv_terms = []
    for o in _terms(objective):
        oc = o.with_c_comp(conventional_c_comp) if conventional_c_comp is not None else o
        try:
            conv_terms.append(objective_value(oc, arm, data, conv))
        except DesignError as e:  # e.g. the velocity measure: the conventional arm has no speed limits
            log.info("conventional arm not evaluated for %s: %s", o.label, e)
            conv_terms.append(None)
    return start_terms, conv_terms


def _combined(objective, term_values, reference) -> float:
    if any(v is None for v in term_values):
        return float("nan")
    if isinstance(objective, CombinedObjective):
        out = 0.0
        for lam, v, ref in zip(objective.lambdas, term_values, reference):
            out += lam * (np.log(v / ref) if v > 0 and ref > 0 else -np.inf)
        return float(out)
    return float(term_values[0])


def _ratio(objective, a, b):
    if a is None or b is None or not np.isfinite(a) or not np.isfinite(b):
        return None
    if isinstance(objective, CombinedObjective):
        return float(np.exp(a - b))
    return float(a / b) if b != 0 else None


def _finish(arm, data, space, objective, r, a, *, solver_name, status, iterations, t0, certificate, solver_value,
            skipped, conventional_c_comp, evaluate, references=None, terms=None) -> DesignResult:
    act = space.actuation(r, a)
    start_terms, conv_terms = references or _reference_values(objective, arm, data, space, conventional_c_comp)
    if terms is None:  # else the optimum's term values already evaluated over all postures (worst case)
        terms = [objective_value(o, arm, data, act) for o in _terms(objective)]
    value = _combined(objective, terms, start_terms)
    start_value = _combined(objective, start_terms, start_terms)
    conv_value = _combined(objective, conv_terms, start_terms) if all(v is not None for v in conv_terms) else None
    ev = None
    if evaluate:
        o0 = _terms(objective)[0]
        mp = next((o.payload_mass for o in _terms(objective) if o.payload_mass is not None), None)
        ev = evaluate_design(arm, act, None, data=data, c_comp=o0.c_comp, payload_mass=mp)
    return DesignResult(
        actuation=act, value=value, solver_value=float(solver_value), start_value=start_value,
        conventional_value=conv_value, improvement_over_start=_ratio(objective, value, start_value),
        improvement_over_conventional=_ratio(objective, value, conv_value), evaluation=ev,
        half_range=np.asarray(r, dtype=float).copy(), alignment_values=np.asarray(a, dtype=float).copy(),
        solver=solver_name, status=status, iterations=int(iterations), solve_time=time.perf_counter() - t0,
        certificate=certificate, n_postures=data.n_postures, skipped_postures=tuple(int(i) for i in skipped),
        objective=objective, space=space)


def _convex_certificate(sol: convex.ConvexSolution) -> Certificate:
    return Certificate("global", duality_gap=sol.duality_gap, relative_gap=sol.relative_gap)


def _nlp_certificate(sol: nlp.NlpSolution) -> Certificate:
    failed = tuple(s.status for s in sol.starts if not s.success)
    return Certificate("local", starts=len(sol.starts), starts_at_best=sol.n_at_best, failed_starts=failed)


def _optimize_fast(arm, space, data, objective, opts, *, t0, skipped, conventional_c_comp, evaluate):
    """:func:`optimize_design` by :mod:`optimize.fast_convex`, or ``None`` when it does not reach its gap. The start
    and conventional references are evaluated by the same closed forms where they provably equal
    :func:`optimize.evaluate.objective_value` (tests hold them equal to 1e-12), by the library otherwise."""
    fobj = fast_convex.concave_objective(objective, data, space.start.alignment, space.centre_ratio)
    start_value = fobj.library_value(space.start.half_range)  # first: a start on the budget is where Newton begins
    sol = fast_convex.solve_fast(space, objective, data, fobj=fobj, tol=opts.get("tol", fast_convex.GAP_RTOL),
                                 max_iter=opts.get("max_iter", 200))
    if sol is None:
        return None
    oc = objective.with_c_comp(conventional_c_comp) if conventional_c_comp is not None else objective
    conv_alignment, conv_half_range = space.conventional_limits()
    conv_value = fast_convex.concave_objective(oc, data, conv_alignment).library_value(conv_half_range)
    if np.any(sol.half_range == 0):  # the reported actuation keeps switched-off actuators at a vanishing limit
        value = fobj.library_value(space.actuation(sol.half_range).half_range)
    else:
        value = fobj.library_value(sol.half_range, sol.posture_values)
    # where the closed forms and the library differ (a design that cannot hold the arm, a vanishing actuator of the
    # paper ellipsoid), the library's evaluation is reported
    if start_value is None:
        start_value = objective_value(objective, arm, data, space.start)
    if conv_value is None:
        conv_value = objective_value(oc, arm, data, space.conventional())
    if value is None:
        value = objective_value(objective, arm, data, space.actuation(sol.half_range))
    name = "NEWTON" if sol.method == "newton" else "CUTTING-PLANE/CLARABEL"
    cert = Certificate("global", duality_gap=sol.gap, relative_gap=sol.relative_gap)
    return _finish(arm, data, space, objective, sol.half_range, space.alignment_values(), solver_name=name,
                   status="optimal", iterations=sol.iterations, t0=t0, certificate=cert,
                   solver_value=max(sol.upper_bound, value),
                   skipped=skipped, conventional_c_comp=conventional_c_comp, evaluate=evaluate,
                   references=([start_value], [conv_value]), terms=[value])


def _optimize_fast_combined(arm, space, data, objective, opts, *, t0, skipped, conventional_c_comp, evaluate):
    """:func:`optimize_design` of a combined objective by :func:`optimize.fast_convex.solve_fast_combined`, or
    ``None`` where it does not apply or stalls (the cvxpy formulation then solves it)."""
    references = _reference_values(objective, arm, data, space, conventional_c_comp)
    if not all(v is not None and v > 0 for v in references[0]):
        return None
    out = fast_convex.solve_fast_combined(space, objective, data, references[0],
                                          tol=opts.get("tol", fast_convex.GAP_RTOL), max_iter=opts.get("max_iter", 300))
    if out is None:
        log.info("the fast path does not solve this combined objective; solving the cvxpy formulation")
        return None
    r, value, ub, iterations = out
    cert = Certificate("global", duality_gap=ub - value, relative_gap=(ub - value) / max(1.0, abs(value)))
    return _finish(arm, data, space, objective, r, space.alignment_values(), solver_name="CUTTING-PLANE/CLARABEL",
                   status="optimal", iterations=iterations, t0=t0, certificate=cert, solver_value=ub, skipped=skipped,
                   conventional_c_comp=conventional_c_comp, evaluate=evaluate, references=references)


# -- entry points ----------------------------------------------------------------------------------------------------

def optimize_design(arm: Arm, space: DesignSpace, postures, objective, *, solver: str = "auto", starts: int = 16,
                    seed: int = 0, singular: str = "raise", conventional_c_comp: float | None = 1.0,
                    evaluate: bool = True, max_iter: int | None = None, tol: float | None = None) -> DesignResult:
    r"""The best design of ``space`` for ``objective`` over ``postures``.

    .. math::
        d^\star = \arg\max_{d\in\mathcal D}\ \operatorname{agg}_{p} w(\mathcal S(d, q_p))\quad
        \text{(indices of eqs. 19-21, total output held as in section 3.1)}

    Parameters
    ----------
    arm : the arm.
    space : the :class:`~optimize.design_space.DesignSpace`.
    postures : (N, n) joint angles [rad] (or a precomputed :class:`~manipulability.arms.PostureData`).
    objective : an :class:`~optimize.objectives.Objective` or :class:`~optimize.objectives.CombinedObjective`.
    solver : "auto" (convex whenever the problem is convex), "convex", "cvxpy" or "nlp". The convex back end first
        tries the fast certified path of :mod:`optimize.fast_convex` (Newton or cutting planes in the limits alone)
        and builds the cvxpy formulation only where that path does not apply or does not reach its gap; "cvxpy"
        always builds it.
    starts, seed : IPOPT multi-start count and seed (NLP only).
    singular : "raise" (default: :class:`~manipulability.errors.SingularPostureError` naming the postures whose
        Jacobian condition number exceeds 1e8) or "skip" (drop them; reported in ``skipped_postures``).
    conventional_c_comp : the compensation factor of the conventional reference arm (the paper uses 1); ``None``
        uses the objective's.
    evaluate : also evaluate the optimum under every measure and representation (``DesignResult.evaluation``).
    max_iter, tol : solver iteration limit and tolerance passed to Clarabel or IPOPT (``None``: the back end's
        default, 200 / 1e-11 for Clarabel and 3000 / 1e-10 for IPOPT); for the fast convex path, its limit of
        iterations and the relative gap between its bounds (default 200 / 1e-10).

    Returns
    -------
    DesignResult

    Raises
    ------
    ValueDomainError, ShapeError, SingularPostureError
        Invalid input, before any solver runs.
    SolverError
        When the solver fails (Clarabel's or IPOPT's status attached).
    """
    t0 = time.perf_counter()
    _check_run_args(solver, starts, seed)
    opts = _solver_options(max_iter, tol)
    data, keep, skipped, (objective,) = prepare(arm, space, postures, [objective], singular=singular)
    backend = choose_backend(space, objective, data, solver)
    if backend == "convex":
        if solver != "cvxpy" and isinstance(objective, CombinedObjective):
            res = _optimize_fast_combined(arm, space, data, objective, opts, t0=t0, skipped=skipped,
                                          conventional_c_comp=conventional_c_comp, evaluate=evaluate)
            if res is not None:
                return res
        if solver != "cvxpy" and fast_convex.fast_support(space, objective, data) is None:
            res = _optimize_fast(arm, space, data, objective, opts, t0=t0, skipped=skipped,
                                 conventional_c_comp=conventional_c_comp, evaluate=evaluate)
            if res is not None:
                return res
            log.info("the fast convex path did not reach its gap; solving the cvxpy formulation")
        if convex.worst_case_supported(objective) and data.n_postures > WORST_CASE_SUBSET_ABOVE and not opts:
            def values(r):
                return posture_values(objective, arm, data, space.actuation(r))

            wc = convex.solve_worst_case(space, objective, data, values)
            sol, terms = wc.solution, [wc.value]  # wc.value: the optimum's worst case over all postures
            log.info("worst case over %d postures solved on %d of them in %d rounds", data.n_postures,
                     wc.subset.size, wc.rounds)
        else:
            prob = convex.build_convex_problem(space, objective, data)
            sol, terms = convex.solve_convex_problem(prob, **opts), None
        r, a = sol.half_range, space.alignment_values()
        return _finish(arm, data, space, objective, r, a, solver_name="CLARABEL", status=sol.status,
                       iterations=sol.iterations, t0=t0, certificate=_convex_certificate(sol),
                       solver_value=sol.value, skipped=skipped, conventional_c_comp=conventional_c_comp,
                       evaluate=evaluate, terms=terms)
    prob = nlp.build_nlp_problem(space, objective, data, **opts)
    sol = nlp.solve_nlp_problem(prob, starts=starts, seed=seed)
    return _finish(arm, data, space, objective, sol.half_range, sol.alignment_values, solver_name="IPOPT",
                   status=sol.status, iterations=sol.iterations, t0=t0, certificate=_nlp_certificate(sol),
                   solver_value=sol.value, skipped=skipped, conventional_c_comp=conventional_c_comp,
                   evaluate=evaluate)


def pareto_front(arm: Arm, space: DesignSpace, postures, objective_a, objective_b=None, *, n: int = 11,
                 points: int | None = None, solver: str = "auto", starts: int = 8, seed: int = 0,
                 singular: str = "raise", conventional_c_comp: float | None = 1.0,
                 evaluate: bool = False, max_iter: int | None = None, tol: float | None = None) -> ParetoFront:
    r"""Pareto front of two objectives by the epsilon-constraint method.

    .. math::
        \max_{d\in\mathcal D} f_a(d)\ \ \text{s.t.}\ \ f_b(d) \ge \varepsilon_i,\qquad
        \varepsilon_i \in [f_b(d_a^\star),\ f_b(d_b^\star)]\ \text{equally spaced},

    with :math:`d_a^\star, d_b^\star` the single-objective optima. The problem is built once (the bound is a cvxpy
    Parameter, or an IPOPT constraint bound) and re-solved for each :math:`\varepsilon_i`; the NLP warm-starts each
    point from the previous one.

    Parameters
    ----------
    objective_a, objective_b : two :class:`~optimize.objectives.Objective` (or ``objective_a`` a pair of them).
    n : number of front points (``points`` is an alias), >= 2.
    other parameters : as for :func:`optimize_design`.

    Returns
    -------
    ParetoFront
    """
    if objective_b is None:
        if not isinstance(objective_a, (tuple, list)) or len(objective_a) != 2:
            raise ValueDomainError("pareto_front needs two objectives: objective_a and objective_b (or a pair)")
        objective_a, objective_b = objective_a
    if points is not None:
        n = points
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueDomainError(f"a Pareto front needs n >= 2 points, got {n!r}")
    for o in (objective_a, objective_b):
        if not isinstance(o, Objective):
            raise ValueDomainError(f"pareto_front objectives must be Objectives, got {type(o).__name__}")
    _check_run_args(solver, starts, seed)
    opts = _solver_options(max_iter, tol)
    t0 = time.perf_counter()
    data, keep, skipped, (oa, ob) = prepare(arm, space, postures, [objective_a, objective_b], singular=singular)
    backend = choose_backend(space, oa, data, solver, constraint_objective=ob)
    choose_backend(space, ob, data, "convex" if backend == "convex" else "nlp")
    refs_a = _reference_values(oa, arm, data, space, conventional_c_comp)
    refs_b = _reference_values(ob, arm, data, space, conventional_c_comp)
    kw = dict(skipped=skipped, conventional_c_comp=conventional_c_comp, evaluate=evaluate)

    def result(obj, refs, r, a, name, status, iters, cert, sval):
        return _finish(arm, data, space, obj, r, a, solver_name=name, status=status, iterations=iters, t0=t0,
                       certificate=cert, solver_value=sval, references=refs, **kw)

    results = []
    if backend == "convex" and solver != "cvxpy":
        fast = _pareto_fast(arm, space, data, oa, ob, n, opts, refs_a, result, kw)
        if fast is not None:
            return fast
        log.info("the fast path does not solve this front; solving the cvxpy formulation")
    if backend == "convex":
        sol_b = convex.solve_convex_problem(convex.build_convex_problem(space, ob, data), **opts)
        opt_b = result(ob, refs_b, sol_b.half_range, space.alignment_values(), "CLARABEL", sol_b.status,
                       sol_b.iterations, _convex_certificate(sol_b), sol_b.value)
        prob = convex.build_convex_problem(space, oa, data, constraint_objective=ob)
        lowest = -1e30 if not prob.epsilon_log else 1e-300
        sol_a = convex.solve_convex_problem(prob, epsilon=lowest, **opts)
        opt_a = result(oa, refs_a, sol_a.half_range, space.alignment_values(), "CLARABEL", sol_a.status,
                       sol_a.iterations, _convex_certificate(sol_a), sol_a.value)
        fb_lo = objective_value(ob, arm, data, opt_a.actuation)
        fb_hi = min(opt_b.value, sol_b.value)  # the solver's own optimum: the top bound stays feasible for it
        eps = _epsilons(fb_lo, fb_hi, n)
        for i, e in enumerate(eps):
            sol = sol_a if i == 0 else convex.solve_convex_problem(prob, epsilon=e, **opts)
            results.append(result(oa, refs_a, sol.half_range, space.alignment_values(), "CLARABEL", sol.status,
                                  sol.iterations, _convex_certificate(sol), sol.value))
    else:
        nb = nlp.build_nlp_problem(space, ob, data, **opts)
        sb = nlp.solve_nlp_problem(nb, starts=starts, seed=seed)
        opt_b = result(ob, refs_b, sb.half_range, sb.alignment_values, "IPOPT", sb.status, sb.iterations,
                       _nlp_certificate(sb), sb.value)
        prob = nlp.build_nlp_problem(space, oa, data, constraint_objective=ob, **opts)
        sa = nlp.solve_nlp_problem(prob, starts=starts, seed=seed)
        opt_a = result(oa, refs_a, sa.half_range, sa.alignment_values, "IPOPT", sa.status, sa.iterations,
                       _nlp_certificate(sa), sa.value)
        fb_lo = objective_value(ob, arm, data, opt_a.actuation)
        fb_hi = min(opt_b.value, sb.term_values[0])
        eps = _epsilons(fb_lo, fb_hi, n)
        prev = (sa.half_range, sa.alignment_values)
        for i, e in enumerate(eps):
            if i == 0:
                sol = sa
            else:
                # warm start from the previous point and from the b-optimum; few extra spread-out starts
                sol = nlp.solve_nlp_problem(prob, starts=max(1, starts // 4), seed=seed + i, epsilon=e,
                                            initial=[prev, (sb.half_range, sb.alignment_values)])
            prev = (sol.half_range, sol.alignment_values)
            results.append(result(oa, refs_a, sol.half_range, sol.alignment_values, "IPOPT", sol.status,
                                  sol.iterations, _nlp_certificate(sol), sol.value))
    return _front(arm, data, oa, ob, eps, results, opt_a, opt_b)


#: the largest gap (in log f_a, so relative) a fast-path Pareto point may keep: a bound near the top of f_b leaves a
#: sliver of designs that cutting planes close on slowly (1e-8 to 1e-7 there, 1e-10 elsewhere)
PARETO_GAP = 1e-6


def _pareto_fast(arm, space, data, oa, ob, n, opts, refs_a, result, kw) -> ParetoFront | None:
    """:func:`pareto_front` by the fast path: the two end points by :func:`_optimize_fast`, the others by
    :func:`optimize.fast_convex.solve_fast_constrained`, a point it leaves short of ``PARETO_GAP`` by the cvxpy
    formulation; ``None`` (the cvxpy formulation then solves the front) where an objective or an end point is outside
    the fast path."""
    if any(fast_convex.fast_support(space, o, data) is not None for o in (oa, ob)):
        return None
    ends = [_optimize_fast(arm, space, data, o, opts, t0=time.perf_counter(), **kw) for o in (oa, ob)]
    if any(e is None for e in ends):
        return None
    opt_a, opt_b = ends
    fb_lo = objective_value(ob, arm, data, opt_a.actuation)
    eps = _epsilons(fb_lo, opt_b.value, n)
    tol = opts.get("tol", fast_convex.GAP_RTOL)
    points, prob = [opt_a], None
    for e in eps[1:]:
        out = fast_convex.solve_fast_constrained(space, oa, ob, data, float(e), opt_a.half_range, opt_b.half_range,
                                                 tol=tol)
        if out is None or out[2] - out[1] > PARETO_GAP:  # this point by the cvxpy formulation (built once)
            log.info("front point at epsilon %.6g by the cvxpy formulation", e)
            prob = prob or convex.build_convex_problem(space, oa, data, constraint_objective=ob)
            sol = convex.solve_convex_problem(prob, epsilon=float(e), **opts)
            points.append(result(oa, refs_a, sol.half_range, space.alignment_values(), "CLARABEL", sol.status,
                                 sol.iterations, _convex_certificate(sol), sol.value))
            continue
        r, lv, lub, iterations = out
        rel = float(np.expm1(lub - lv))  # the bound on log f_a as a relative gap on f_a
        cert = Certificate("global", duality_gap=float(np.exp(lv)) * rel, relative_gap=rel)
        points.append(result(oa, refs_a, r, space.alignment_values(), "CUTTING-PLANE/CLARABEL", "optimal",
                             iterations, cert, float(np.exp(lub))))
    return _front(arm, data, oa, ob, eps, points, opt_a, opt_b)


def _front(arm, data, oa, ob, eps, points, opt_a, opt_b) -> ParetoFront:
    va = np.array([p.value for p in points])
    vb = np.array([objective_value(ob, arm, data, p.actuation) for p in points])
    return ParetoFront(va, vb, np.asarray(eps), tuple(points), opt_a, opt_b, oa, ob)


def _epsilons(lo: float, hi: float, n: int) -> np.ndarray:
    """Bounds from f_b at the a-optimum to (just below) the b-optimum; the top one leaves a 1e-7 relative margin
    so that it stays feasible within the solver tolerance."""
    if hi < lo:
        hi = lo
    eps = np.linspace(lo, hi, n)
    eps[-1] = hi - 1e-7 * max(abs(hi), 1e-300)
    eps[0] = min(eps[0], eps[-1])
    return eps


def compare_topologies(arm: Arm, candidates, postures, objective: Objective, *, budget: float | None = None,
                       c_comp=None, conventional_c_comp: float | None = 1.0, solver: str = "auto",
                       starts: int = 8, seed: int = 0, singular: str = "raise",
                       limit_bounds=None, max_iter: int | None = None, tol: float | None = None) -> TopologyComparison:
    r"""Optimise each candidate actuator set under the same total output and rank them (best first).

    .. math::
        \text{rank}_c\ \max_{r : \sum_j r_j = b} f(A_c, r)

    Parameters
    ----------
    candidates : mapping ``name -> Actuation`` (or ``DesignSpace``, used as given), or a sequence (named
        ``topology1, topology2, ...`` unless they are DesignSpaces).
    objective : one :class:`~optimize.objectives.Objective` (combined objectives are relative to each candidate's own
        start, so they cannot rank candidates).
    budget : the common total output; default the first candidate's total output.
    c_comp : optional mapping ``name -> c_comp`` overriding the objective's per candidate. Without an override a
        conventional candidate (alignment = identity) uses ``conventional_c_comp`` (1, as in the paper) and the others
        the objective's ``c_comp``.
    limit_bounds : optional bounds passed to each candidate's DesignSpace (e.g. ``(0, None)`` lets actuators vanish).

    Returns
    -------
    TopologyComparison
    """
    if not isinstance(objective, Objective):
        raise ValueDomainError("compare_topologies needs one Objective (a combined objective is relative to each "
                               "candidate's start and cannot rank them)")
    _check_run_args(solver, starts, seed)
    _solver_options(max_iter, tol)
    if isinstance(candidates, Mapping):
        items = list(candidates.items())
    elif isinstance(candidates, Sequence) and not isinstance(candidates, str):
        items = [(f"topology{i + 1}", c) for i, c in enumerate(candidates)]
    else:
        raise ValueDomainError("candidates must be a mapping name -> Actuation or a sequence of Actuations")
    if len(items) < 2:
        raise ValueDomainError(f"compare_topologies needs at least two candidates, got {len(items)}")
    names = [n for n, _ in items]
    if len(set(names)) != len(names):
        raise ValueDomainError(f"candidate names must be unique, got {names}")
    first = items[0][1]
    total = budget if budget is not None else (first.total if isinstance(first, DesignSpace) else first.total_output)
    c_over = dict(c_comp or {})
    for k in c_over:
        if k not in names:
            raise ValueDomainError(f"c_comp names unknown candidate {k!r}; candidates are {names}")
    spaces = []
    for name, cand in items:
        if isinstance(cand, DesignSpace):
            sp = cand
        elif isinstance(cand, Actuation):
            if cand.n_joints != arm.n_joints:
                raise ShapeError(f"candidate {name!r} must have {arm.n_joints} alignment rows (one per joint of the "
                                 f"arm), got {cand.n_joints}")
            start = cand.with_limits(cand.half_range * total / cand.total_output) if cand.symmetric else cand
            lb = None
            if limit_bounds is not None:
                lo, hi = limit_bounds
                lb = (0.0 if lo is None else lo, np.inf if hi is None else hi)
            sp = DesignSpace(start, budget=total, limit_bounds=lb)
        else:
            raise ValueDomainError(f"candidate {name!r} must be an Actuation or DesignSpace, got "
                                   f"{type(cand).__name__}")
        spaces.append(sp)
    for (name, _), sp in zip(items, spaces):  # validate every candidate before solving any
        prepare(arm, sp, postures, [objective], singular=singular)
    results, values = [], {}
    for (name, _), sp in zip(items, spaces):
        A = sp.start.alignment
        conventional = A.shape[0] == A.shape[1] and np.allclose(A, np.eye(A.shape[0]))
        if name in c_over:
            obj = objective.with_c_comp(c_over[name])
        elif conventional and conventional_c_comp is not None:
            obj = objective.with_c_comp(conventional_c_comp)
        else:
            obj = objective
        res = optimize_design(arm, sp, postures, obj, solver=solver, starts=starts, seed=seed, singular=singular,
                              conventional_c_comp=conventional_c_comp, evaluate=False, max_iter=max_iter, tol=tol)
        results.append(res)
        values[name] = res.value
    ranking = tuple(sorted(names, key=lambda k: -values[k]))
    return TopologyComparison(ranking, values, tuple(results), objective, dict(zip(names, results)))
