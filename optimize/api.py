r"""Design optimisation entry points: one optimum, a Pareto front, and a ranking of actuator topologies.

.. math::
    d^\star = \arg\max_{d \in \mathcal{D}} f(d),\qquad
    f(d) = \operatorname{agg}_p\, w\big(\mathcal{S}(d, q_p)\big)

over a :class:`~optimize.design_space.DesignSpace` :math:`\mathcal{D}` (the paper's "equal total actuator output",
section 3.1, as a constraint) for an :class:`~optimize.objectives.Objective` built from the indices of eqs. (19)-(21).
Each entry point builds one :class:`~optimize.problem.DesignProblem` (every input validated before any solver
runs) and hands it to the one dispatch of :mod:`optimize.solvers`: ``solver="auto"`` tries the registered solvers in
order (the fast certified path, cvxpy + Clarabel, both global with a gap certificate, then multi-start IPOPT) and
takes the first that supports the problem and does not give up.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Mapping, Sequence

import numpy as np

from manipulability._validate import check_instance, short_repr
from manipulability.actuation import Actuation
from manipulability.arms.base import Arm
from manipulability.errors import ShapeError, SolverError, ValueDomainError

from . import progress, solvers, unheld
from .design_space import DesignSpace, check_budget
from .evaluate import evaluate_design, objective_value
from .objectives import CombinedObjective, Objective
from .problem import MAX_COUNT, DesignProblem, check_options, design_problem
from .result import DesignResult, FailedPoint, ParetoFront, TopologyComparison, at_bounds
from .solution import Certificate, Solution
from .solvers import SOLVERS

__all__ = ["SOLVERS", "optimize_design", "pareto_front", "compare_topologies"]

log = logging.getLogger(__name__)


def _combined(objective, term_values, reference) -> float:
    if any(v is None for v in term_values):
        return float("nan")
    if isinstance(objective, CombinedObjective):
        return objective.log_ratio(term_values, reference)
    return float(term_values[0])


def _ratio(objective, a, b):
    if a is None or b is None or not np.isfinite(a) or not np.isfinite(b):
        return None
    if isinstance(objective, CombinedObjective):
        return float(np.exp(a - b))
    return float(a / b) if b != 0 else None


def _finish(problem: DesignProblem, sol: Solution, *, t0: float, evaluate: bool) -> DesignResult:
    """The :class:`DesignResult` of a solver's :class:`Solution`: values against the start and the conventional arm
    (the problem's references, or the ones the solver computed), and optionally every index of the design."""
    objective, act = problem.objective, problem.space.actuation(sol.half_range, sol.alignment_values)
    start_terms, conv_terms = sol.extras.get("references") or problem.references
    value = _combined(objective, sol.term_values, start_terms)
    start_value = _combined(objective, start_terms, start_terms)
    conv_value = _combined(objective, conv_terms, start_terms) if all(v is not None for v in conv_terms) else None
    ev = None
    if evaluate:
        mp = next((o.payload_mass for o in problem.terms if o.payload_mass is not None), None)
        ev = evaluate_design(problem.arm, act, None, data=problem.data, c_comp=problem.terms[0].c_comp,
                             payload_mass=mp)
    return DesignResult(
        actuation=act, value=value, solver_value=float(sol.value), start_value=start_value,
        conventional_value=conv_value, improvement_over_start=_ratio(objective, value, start_value),
        improvement_over_conventional=_ratio(objective, value, conv_value), evaluation=ev,
        half_range=np.asarray(sol.half_range, dtype=float).copy(),
        alignment_values=np.asarray(sol.alignment_values, dtype=float).copy(), solver=sol.solver, status=sol.status,
        iterations=int(sol.iterations), solve_time=time.perf_counter() - t0, certificate=sol.certificate,
        n_postures=problem.data.n_postures, skipped_postures=tuple(int(i) for i in problem.skipped),
        objective=objective, space=problem.space,
        at_bounds=at_bounds(problem.space, sol.half_range, sol.alignment_values,
                            getattr(problem.arm, "joint_names", None)))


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
    solver : "auto" (convex whenever the problem is convex), "convex", "cvxpy" or "nlp", or a registry name of
        :mod:`optimize.solvers` ("fast", "cvxpy_clarabel", "ipopt"). The convex back end first tries the fast
        certified path of :mod:`optimize.fast_convex` (Newton or cutting planes in the limits alone) and builds the
        cvxpy formulation only where that path does not apply or does not reach its gap; "cvxpy" always builds it.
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
    solvers.check_name(solver)
    problem = design_problem(arm, space, postures, objective, starts=starts, seed=seed, max_iter=max_iter, tol=tol,
                             singular=singular, conventional_c_comp=conventional_c_comp)
    check_depends_on_design(problem)
    check_combined_reference(problem)
    return _finish(problem, _solve(problem, solver), t0=t0, evaluate=evaluate)


def check_combined_reference(problem: DesignProblem) -> None:
    """Refuse a combined objective whose reference, the start design, scores 0 (or cannot be evaluated) on a term:
    its value, the sum of the terms' weighted log-ratios to the start's, would be -inf for every design, reported
    as a certified optimum (a verifier's case). The optimum itself does not depend on the reference."""
    if not problem.combined:
        return
    start_terms, _ = problem.references
    for o, v in zip(problem.terms, start_terms):
        if v is None or not v > 0:
            raise ValueDomainError(
                f"the combined objective compares each term with the start design's value, and the start's "
                f"{o.label} is {'not available' if v is None else f'{v:.4g}'}: every design's log-ratio would be "
                "-inf; start from a design that scores above 0 on every term (e.g. one that holds the arm at every "
                "posture), or optimise the terms one at a time")


def _solve(problem: DesignProblem, solver: str) -> Solution:
    """:func:`optimize.solvers.solve`, except that a geometric mean that is 0 for every design (whose log no solver
    can maximise) is refused saying so: it is 0 exactly where the best worst case over the postures is 0; and a mean
    of exact-set ``w_m`` over postures some designs cannot hold is certified by a subset search
    (:func:`optimize.unheld.certify_mean`: the solvers maximise the signed inradius, which counts a posture given up
    below 0, the library at 0)."""
    try:
        sol = solvers.solve(problem, solver)
    except SolverError:
        o = problem.objective
        if isinstance(o, Objective) and o.aggregate == "geomean":
            worst = dataclasses.replace(problem, objective=dataclasses.replace(o, aggregate="min", weights=None),
                                        cache={})
            try:
                best_worst = solvers.solve(worst, solver).value
            except (SolverError, ValueDomainError):
                best_worst = None
            if best_worst is not None and best_worst <= 0:
                raise ValueDomainError(
                    f"the geometric mean of {o.measure} {o.representation} {o.index} is 0 for every design of this "
                    "space: every design has a posture where it is 0 (the best worst case over the postures is 0); "
                    "every design is as good by it, so choose aggregate mean, or an index that is positive at every "
                    "posture (one-sided actuators without a load give force sets that touch zero)") from None
        raise
    if unheld.needs_subset_search(problem):
        return unheld.certify_mean(problem, sol, lambda sub: solvers.solve(sub, solver))
    return sol


def check_depends_on_design(problem: DesignProblem) -> None:
    """Refuse an objective term that no design of the space can change: the velocity set depends on the alignment
    and the speed limits, not on the torque limits, so with the alignment fixed every design scores the same (an
    optimum would be any design, and IPOPT would call its start one)."""
    constant = all(o.measure == "velocity" for o in problem.terms) or (
        problem.constraint is not None and problem.constraint.measure == "velocity")
    if not problem.space.alignment_free and constant:
        raise ValueDomainError(
            "measure 'velocity' does not depend on the torque limits this design space frees (the velocity set is "
            "the alignment's and the speed limits'): every design scores the same; free alignment coefficients "
            "(free_alignment), compare topologies (kind: topologies, compare_topologies), or evaluate the velocity "
            "of the designs instead")


def pareto_front(arm: Arm, space: DesignSpace, postures, objective_a, objective_b=None, *, n: int = 11,
                 points: int | None = None, solver: str = "auto", starts: int = 8, seed: int = 0,
                 singular: str = "raise", conventional_c_comp: float | None = 1.0,
                 evaluate: bool = False, max_iter: int | None = None, tol: float | None = None) -> ParetoFront:
    r"""Pareto front of two objectives by the epsilon-constraint method.

    .. math::
        \max_{d\in\mathcal D} f_a(d)\ \ \text{s.t.}\ \ f_b(d) \ge \varepsilon_i,\qquad
        \varepsilon_i \in [f_b(d_a^\star),\ f_b(d_b^\star)]\ \text{equally spaced},

    with :math:`d_a^\star, d_b^\star` the single-objective optima (the ends). One loop for every solver: the two ends
    by the first solver (in registry order) that solves both, then each bound, from the a end towards the b end, by
    the same solver chain (a solver builds its problem once and re-solves it per bound).

    A local solver (IPOPT) runs ``starts`` starts per point: each end from ``starts`` designs of the space, each
    bounded point from the previous solved point's design and the b end's optimum (warm starts, which count among the
    ``starts``) and then designs of the space up to ``starts``. After the sweep, a bounded point that failed, or that
    a solved point with a higher bound beats on objective a (a poorer local optimum), is solved once more from that
    neighbour's design (one more start; kept if it solves and does better). Every start and point is reported to
    :func:`optimize.progress.report` (stages ``"start"`` and ``"pareto point"``).

    A point whose solve fails, or whose design misses its bound (by more than 1e-6 relative, e.g. a run IPOPT
    accepted at a looser tolerance), is left out of the front and recorded in :attr:`ParetoFront.failed` with the
    solver's reason and a hint; the front keeps every point that solved. An end that fails leaves no front to bound:
    :class:`~manipulability.errors.SolverError`.

    Parameters
    ----------
    objective_a, objective_b : two :class:`~optimize.objectives.Objective` (or ``objective_a`` a pair of them).
    n : number of front points requested (``points`` is an alias), >= 2: the a end and ``n - 1`` bounds.
    starts : IPOPT starts per point (see above; the convex back ends ignore it).
    other parameters : as for :func:`optimize_design`.

    Returns
    -------
    ParetoFront
        The solved points (``values_a``, ``values_b``, ``epsilons``, ``points``), their places among the requested
        bounds (``indices`` into ``all_epsilons``) and the points that failed (``failed``).

    Raises
    ------
    SolverError
        When an end (a single-objective optimum) fails, naming it, with the solver's reason and a hint.
    """
    if objective_b is None:
        if not isinstance(objective_a, (tuple, list)) or len(objective_a) != 2:
            raise ValueDomainError("pareto_front needs two objectives: objective_a and objective_b (or a pair)")
        objective_a, objective_b = objective_a
    if points is not None:
        n = points
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 2 <= n <= MAX_COUNT:
        raise ValueDomainError(f"a Pareto front needs an integer n of 2 to {MAX_COUNT} points, got {short_repr(n)}")
    for o in (objective_a, objective_b):
        if not isinstance(o, Objective):
            raise ValueDomainError(f"pareto_front objectives (objective_a, objective_b) must be Objectives, got "
                                   f"{type(o).__name__}")
    if objective_a.ranks_as(objective_b):
        raise ValueDomainError(f"pareto_front objectives are the same ({objective_a.label}"
                               + ("" if objective_a.c_comp == objective_b.c_comp else ", but for c_comp, which "
                                  "does not change the order of their values") + "): the front is one point; give two "
                               "objectives to trade off")
    n = int(n)
    t0 = time.perf_counter()
    solvers.check_name(solver)
    pa = design_problem(arm, space, postures, objective_a, constraint=objective_b, starts=starts, seed=seed,
                        max_iter=max_iter, tol=tol, singular=singular, conventional_c_comp=conventional_c_comp)
    check_depends_on_design(pa)
    pb = pa.constraint_problem()
    chain = solvers.select(pa, solver)
    sol_a, sol_b, chain = _front_ends(pa, pb, chain, n)
    opt_a, opt_b = _finish(pa, sol_a, t0=t0, evaluate=evaluate), _finish(pb, sol_b, t0=t0, evaluate=evaluate)
    fb_lo = objective_value(pb.objective, arm, pa.data, opt_a.actuation)
    eps = _epsilons(fb_lo, min(opt_b.value, sol_b.value), n)  # the solver's own optimum: the top bound stays feasible
    sweep = _FrontSweep(pa, pb, chain, eps, (sol_a, sol_b))
    sweep.forward()
    if sol_a.certificate.kind == "local":  # a global solver's failure or optimum does not change with its start
        sweep.backward()
    note = unheld.front_note(pa) or unheld.front_note(pb)
    if note:  # the ends and points are of the signed mean: say so rather than certify them
        def uncertified(s: Solution) -> Solution:
            c = s.certificate
            return dataclasses.replace(s, certificate=Certificate("local", starts=c.starts,
                                                                  starts_at_best=c.starts_at_best, note=note))
        opt_a, opt_b = (_finish(p, uncertified(s), t0=t0, evaluate=evaluate) for p, s in ((pa, sol_a), (pb, sol_b)))
        sweep.solved = {i: uncertified(s) for i, s in sweep.solved.items()}
    results, kept = [opt_a], [0]
    for i in range(1, n):
        if i in sweep.solved:
            results.append(_finish(pa, sweep.solved[i], t0=t0, evaluate=evaluate))
            kept.append(i)
    vb = np.array([sweep.fb[i] for i in kept])
    failed = tuple(sweep.failed[i] for i in sorted(sweep.failed))
    return ParetoFront(np.array([p.value for p in results]), vb, eps[kept], tuple(results), opt_a, opt_b,
                       pa.objective, pb.objective, all_epsilons=eps, indices=np.array(kept, dtype=int),
                       failed=failed)


def _front_ends(pa: DesignProblem, pb: DesignProblem, chain: tuple, n: int) -> tuple[Solution, Solution, tuple]:
    """The two ends of a front by one solver (the first of ``chain`` that solves both: the bounds come from its
    optima), and the chain from that solver on; a :class:`SolverError` naming the end that failed."""
    labels = (f"point 1/{n}, {pa.objective.label} alone", f"end b, {pb.objective.label} alone (bounds the front)")

    def end(k: int, p: DesignProblem, ch: tuple) -> Solution:
        progress.report("pareto point", 0 if k == 0 else 1, n, labels[k])
        try:
            sol = solvers.solve(p, ch, front=True, label=labels[k])
        except SolverError as e:
            reason = " ".join(str(e).split())
            what = "a" if k == 0 else "b"
            raise SolverError(f"Pareto front: the end maximising {p.objective.label} alone (objective {what}) "
                              f"failed, so the front cannot be bounded: {reason} (hint: "
                              f"{_hint(_statuses(e), pa, end=True)})", status=e.status, solver=e.solver) from e
        progress.report("pareto point", 1, n, labels[k], f"solved, {p.objective.label} = {sol.value:.6g}")
        return sol

    ends = [end(k, p, chain) for k, p in enumerate((pa, pb))]
    order = [s.NAME for s in chain]
    k = max(order.index(e.backend) for e in ends)  # both ends by one solver: the bounds come from its optima
    chain = chain[k:]
    sol_a, sol_b = (e if e.backend == order[k] else end(j, p, chain) for j, (e, p) in enumerate(zip(ends, (pa, pb))))
    return sol_a, sol_b, chain


class _FrontSweep:
    """The bounded points of a front (1 .. n-1), solved from the a end towards the b end, each warm-started from
    the last solved one; ``solved`` and ``failed`` by point index, ``fb`` objective b of each solved design."""

    def __init__(self, pa: DesignProblem, pb: DesignProblem, chain: tuple, eps: np.ndarray, ends):
        self.pa, self.pb, self.chain, self.eps, self.ends = pa, pb, chain, eps, ends
        self.n = int(eps.size)
        self.solved: dict[int, Solution] = {0: ends[0]}
        self.fb: dict[int, float] = {0: self._fb(ends[0])}
        self.failed: dict[int, FailedPoint] = {}

    def _fb(self, sol: Solution) -> float:
        act = self.pa.space.actuation(sol.half_range, sol.alignment_values)
        return objective_value(self.pb.objective, self.pa.arm, self.pa.data, act)

    def label(self, i: int) -> str:
        return f"point {i + 1}/{self.n}, {self.pb.objective.label} >= {self.eps[i]:.6g}"

    def _solve(self, i: int, previous: Solution, starts: int, label: str) -> Solution | FailedPoint:
        """Point ``i`` from ``previous`` (and the b end), or the :class:`FailedPoint` saying why not."""
        e = float(self.eps[i])
        try:
            sol = solvers.solve(self.pa, self.chain, epsilon=e, ends=self.ends, previous=previous, starts=starts,
                                seed=self.pa.seed + i, label=label)
        except SolverError as err:
            return FailedPoint(i, e, " ".join(str(err).split()), _statuses(err), _hint(_statuses(err), self.pa))
        fb = self._fb(sol)
        if not fb >= e - BOUND_RTOL * max(abs(e), 1e-300):
            why = (f"{sol.solver} ended ({sol.status}) at {self.pb.objective.label} = {fb:.9g}, below the bound "
                   f"{e:.9g} by {(e - fb) / max(abs(e), 1e-300):.2e} (relative)")
            return FailedPoint(i, e, why, (sol.status,), _hint((sol.status,), self.pa))
        self.fb[i] = fb
        return sol

    def forward(self) -> None:
        previous = self.ends[0]
        for i in range(1, self.n):
            label = self.label(i)
            progress.report("pareto point", i, self.n, label)
            out = self._solve(i, previous, self.pa.starts, label)
            if isinstance(out, FailedPoint):
                self.failed[i] = out
                log.info("Pareto %s failed: %s", label, out.reason)
                progress.report("pareto point", i + 1, self.n, label, f"failed: {out.reason}")
                continue
            self.solved[i] = previous = out
            progress.report("pareto point", i + 1, self.n, label,
                            f"solved, {self.pa.objective.label} = {out.value:.6g}")

    def backward(self) -> None:
        """Once more, from the b side: a bounded point that failed, or that its next solved neighbour (a design that
        meets its bound too) beats on objective a, from that neighbour's design (one start)."""
        nxt: int | None = None
        for i in range(self.n - 1, 0, -1):
            here = self.solved.get(i)
            if nxt is not None and (here is None or self._beaten(here, self.solved[nxt])):
                label = f"{self.label(i)} (again, from point {nxt + 1})"
                progress.report("pareto point", self.n, self.n, label)
                out = self._solve(i, self.solved[nxt], 1, label)
                if isinstance(out, Solution) and (here is None or out.value > here.value):
                    self.solved[i] = here = out
                    self.failed.pop(i, None)
                    detail = f"solved, {self.pa.objective.label} = {out.value:.6g}"
                else:
                    detail = "no better: kept" if here is not None else f"failed again: {out}"
                progress.report("pareto point", self.n, self.n, label, detail)
            if here is not None:
                nxt = i

    def _beaten(self, here: Solution, other: Solution) -> bool:
        return other.value > here.value + 1e-7 * max(abs(here.value), 1e-300)


#: A front point whose design misses its bound on objective b by more than this (relative) is a failed point.
BOUND_RTOL = 1e-6


def _statuses(e: SolverError) -> tuple[str, ...]:
    """Each failed start's status (:class:`~optimize.nlp.MultiStartError`), else the solver's one status."""
    statuses = getattr(e, "statuses", None)
    return tuple(statuses) if statuses else ((e.status,) if e.status else ())


def _hint(statuses, problem: DesignProblem, *, end: bool = False) -> str:
    """What to try for a front point (or an end) that failed with these solver statuses."""
    tips = []
    if any("Maximum_Iterations" in s or "MaxIterations" in s for s in statuses):
        tips.append(f"more iterations (max_iter, now {problem.max_iter or 'the default'}) or a looser tol")
    if any("Acceptable" in s for s in statuses):
        tips.append("a tighter tol (the solver stopped at its acceptable level)")
    out_of_reach = not end and any("Infeasible" in s or "Restoration" in s for s in statuses)
    tips.append(f"more starts (starts, now {problem.starts})" +
                (": from these starts the solver found no design that meets the bound" if out_of_reach else ""))
    if not end:
        tips.append("fewer points (a coarser front)")
    if problem.space.alignment_free:
        tips.append("wider bounds of the free alignment coefficients (free_alignment) where the neighbouring "
                    "designs sit on them (at_bounds)")
    return "; ".join(tips)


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
    solvers.check_name(solver)
    check_options(starts, seed, max_iter, tol)
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    if budget is not None:
        budget = check_budget(budget)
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
    for name, cand in items:  # before the first is read for the common total
        if not isinstance(cand, (Actuation, DesignSpace)):
            raise ValueDomainError(f"candidates: {name!r} must be an Actuation or DesignSpace, got "
                                   f"{type(cand).__name__}")
    first = items[0][1]
    total = budget if budget is not None else (first.total if isinstance(first, DesignSpace) else first.total_output)
    c_over = dict(c_comp or {})
    for k in c_over:
        if k not in names:
            raise ValueDomainError(f"c_comp names unknown candidate {k!r}; candidates are {names}")
    problems = []  # every candidate validated before any is solved
    for name, cand in items:
        sp = _candidate_space(arm, name, cand, total, limit_bounds)
        conventional = sp.start.is_conventional
        if name in c_over:
            obj = objective.with_c_comp(c_over[name])
        elif conventional and conventional_c_comp is not None:
            obj = objective.with_c_comp(conventional_c_comp)
        else:
            obj = objective
        problems.append(design_problem(arm, sp, postures, obj, starts=starts, seed=seed, max_iter=max_iter, tol=tol,
                                       singular=singular, conventional_c_comp=conventional_c_comp))
    results = []
    for problem in problems:
        t0 = time.perf_counter()
        results.append(_finish(problem, _solve(problem, solver), t0=t0, evaluate=False))
    values = {name: res.value for name, res in zip(names, results)}
    ranking = tuple(sorted(names, key=lambda k: -values[k]))
    return TopologyComparison(ranking, values, tuple(results), objective, dict(zip(names, results)))


def _candidate_space(arm: Arm, name: str, cand, total: float, limit_bounds) -> DesignSpace:
    """A candidate's design space: as given, or its Actuation scaled to the common total output."""
    if isinstance(cand, DesignSpace):
        return cand
    if cand.n_joints != arm.n_joints:
        raise ShapeError(f"candidate {name!r} must have {arm.n_joints} alignment rows (one per joint of the arm), got "
                         f"{cand.n_joints}")
    start = cand.with_limits(cand.half_range * total / cand.total_output) if cand.symmetric else cand
    lb = None
    if limit_bounds is not None:
        if not isinstance(limit_bounds, (tuple, list)) or len(limit_bounds) != 2:
            raise ValueDomainError(f"limit_bounds must be a (lower, upper) pair for every candidate's limits (None for "
                                   f"no bound), got {short_repr(limit_bounds)}")
        lo, hi = limit_bounds
        lb = (0.0 if lo is None else lo, np.inf if hi is None else hi)
    return DesignSpace(start, budget=total, limit_bounds=lb)
