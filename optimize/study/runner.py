r"""Running a resolved study: evaluate every design, solve every design problem, draw the figures, and render the
outputs (``report.md``, ``results.json``, ``indices.csv``, ``figures/*.png|svg``) as bytes.

The run is split so that it can happen anywhere and be written in one place:

* :func:`run_study` computes (pure numbers, a :class:`StudyRun`);
* :func:`render_outputs` turns a run into ``{relative path: bytes}`` (:class:`StudyOutputs`);
* :func:`execute` does both from a plain payload (what batch workers and Dask receive);
* :func:`optimize.study.output.write_study_dir` writes the files atomically (a temporary folder renamed into place).

For each design ``d``, measure and representation the indices of eqs. (19)-(21) are computed at every posture
:math:`q_p` (ellipsoids from :func:`~manipulability.ellipsoids.ellipsoid_indices` with the design's
:math:`c_{comp}`, exact sets from :func:`~manipulability.polytopes.capability_polytope`) and summarised as

.. math::
    \bar w(d) = \frac{1}{N}\sum_p w(d, q_p),\qquad \text{ratio}(d) = \bar w(d) / \bar w(d_{conv}),

the ratio to the conventional arm's mean (the paper's "1.5 times" statements compare these curves).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import platform
import threading
import time
import warnings
from types import MappingProxyType
from typing import Callable

import numpy as np

from manipulability.actuation import Actuation
from manipulability.ellipsoids import ellipsoid_indices
from manipulability.errors import DesignError, SingularPostureError, UnactuatedJointError, ValueDomainError
from manipulability.holding import unheld_postures
from manipulability.polytopes import capability_polytope
from optimize import api, progress, solvers
from optimize.design_space import DesignSpace
from optimize.evaluate import (
    SINGULAR_CONDITION,
    DesignEvaluation,
    evaluate_design,
    objective_value,
    posture_values,
    singular_postures,
)
from optimize.objectives import objective_terms
from optimize.optimal_face import MAX_ROWS, applies, candidate_rows, optimal_ranges
from optimize.problem import design_problem
from optimize.sizing import InfeasibleRequirement, compare_sizing, sizing_problem
from optimize.sizing.api import no_candidate_text

from . import recommend
from .errors import RunFailure, StudyError
from .records import (
    INDEX_NAMES,
    IndexSeries,
    ProblemOutcome,
    SizingOutcome,
    StudyOutputs,
    StudyRun,
    ime_payload,
    skipped_postures,
)
from .report import render
from .resolve import Design, ProblemPlan, ResolvedStudy, resolve_payload, weights_of
from .serialize import to_plain

__all__ = ["IndexSeries", "ProblemOutcome", "StudyRun", "StudyOutputs", "evaluate_designs", "run_study",
           "render_outputs", "execute", "RunFailure", "INDEX_NAMES", "skipped_postures", "as_built", "failure_hint",
           "VANISHED_SHARE", "unsolvable_problems"]

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------------------------------------------
# Evaluation
# ----------------------------------------------------------------------------------------------------------------
def evaluate_designs(rs: ResolvedStudy, designs, notes: list | None = None, *,
                     stage: str = "evaluate") -> list[IndexSeries]:
    """Indices of each design at every posture of the study, for every evaluated measure and representation.

    An evaluation that cannot be made (the ellipsoid of a design whose actuators cannot hold the arm against gravity
    in the ellipsoid's model, a set that is empty) is kept as not available, with its reason, and the study goes on.
    Warnings (e.g. an ellipsoid protruding from the exact set) and unavailable evaluations are appended to
    ``notes``, naming the design.
    """
    ev = rs.study.evaluate
    out = []
    for k, d in enumerate(designs):
        progress.report(stage, k, len(designs), d.name)
        for measure in ev.measures:
            mp = ime_payload(measure, ev.payload_mass)
            for rep in ev.representations:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    w, why = _evaluate_one(rs, d, measure, rep, mp)
                if notes is not None:
                    _add_notes(notes, caught, f"{d.name}, {measure} {rep}")
                    if why:
                        notes.append(f"{d.name}, {measure} {rep}: not available: {why}")
                out.append(IndexSeries(d.name, measure, rep, w[0], w[1], w[2], unavailable=why))
    progress.report(stage, len(designs), len(designs))
    return out


def _evaluate_one(rs: ResolvedStudy, d: Design, measure: str, rep: str, mp) -> tuple[tuple[np.ndarray, ...], str]:
    """((w_v, w_m, w_r) of one design at every posture, each (N,); "") or (NaN arrays, why it cannot be made)."""
    n = rs.q.shape[0]
    w: tuple
    try:
        if rep == "ellipsoid":
            r = ellipsoid_indices(rs.arm, d.actuation, rs.q, measure=measure, c_comp=d.c_comp, payload_mass=mp)
            w = (r.w_v, r.w_m, r.w_r)
        else:
            idx = capability_polytope(rs.arm, d.actuation, rs.q, measure=measure, payload_mass=mp).indices()
            w = (idx.w_v, idx.w_m, idx.w_r)
    except DesignError as e:
        return tuple(np.full(n, np.nan) for _ in range(3)), " ".join(str(e).split())
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
        return tuple(np.full(n, np.nan) for _ in range(3)), f"{type(e).__name__}: {' '.join(str(e).split())}"
    return tuple(np.array(np.broadcast_to(v, (n,)), dtype=float) for v in w), ""


#: An optimum's actuator whose half-range is below this share of the total output has vanished: the optimiser
#: removed it (its limit is zero within the solver's tolerance), and the design to build has no such actuator.
VANISHED_SHARE = recommend.VANISHED_SHARE


def as_built(actuation: Actuation) -> Actuation:
    """An optimum as it is built: actuators below :data:`VANISHED_SHARE` of the total output removed (zero limits).

    An optimiser's zero is 1e-11 rather than 0; the exact sets do not notice, but the ellipsoid of eq. (18) divides
    by the limits and reports such a design as having no capability at all (w_v = 1e-19).
    """
    r = actuation.half_range
    gone = np.flatnonzero((r > 0) & (r < VANISHED_SHARE * actuation.total_output))
    for j in gone[np.argsort(r[gone])]:
        try:
            actuation = actuation.with_failed(int(j))
        except UnactuatedJointError:  # the last actuator of a joint: removing it would leave the joint passive
            continue
    return actuation


# ----------------------------------------------------------------------------------------------------------------
# Design problems (optimize.api)
# ----------------------------------------------------------------------------------------------------------------
def _solve(rs: ResolvedStudy, plan: ProblemPlan) -> ProblemOutcome:
    """Solve one design problem with :mod:`optimize.api`; a failure is the problem's outcome (its error and a hint),
    not the study's."""
    try:
        return _solved(rs, plan)
    except RunFailure as e:
        text = str(e).removeprefix(f"problem {plan.name}: ")
        log.debug("problem %s failed", plan.name, exc_info=True)  # the traceback that --debug shows
        return ProblemOutcome(plan.name, plan.kind, _labels(plan), error=text,
                              hint=failure_hint(text, plan.objectives))


def _solved(rs: ResolvedStudy, plan: ProblemPlan) -> ProblemOutcome:
    """Solve one design problem; solver failures become :class:`RunFailure`."""
    solve = _SOLVE_KIND.get(plan.kind)
    if solve is None:  # pragma: no cover - the schema admits no other kind
        raise RunFailure(f"problem {plan.name}: unknown kind {plan.kind}")
    options = dict(solver=plan.solver, starts=plan.starts, seed=plan.seed, singular=plan.api_singular,
                   **plan.solver_options)
    try:
        return solve(rs, plan, options)
    except StudyError:  # bad input found only by solving (a sizing requirement no candidate meets): exit 2
        raise
    except SingularPostureError as e:
        raise RunFailure(f"problem {plan.name}: {_singular_failure(rs, plan, e)}") from e
    except DesignError as e:
        status = getattr(e, "status", None)
        extra = f" (solver status {status})" if status else ""
        raise RunFailure(f"problem {plan.name}: {e}{extra}") from e
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:  # a back end failed without saying so
        raise RunFailure(f"problem {plan.name}: the solver failed ({type(e).__name__}: {e})") from e


#: What to try for a failed problem, by what its error says (first match; the last entry is the general advice).
_HINTS: tuple[tuple[tuple[str, ...], str], ...] = (
    (("no back end solves",),
     "choose an objective one of the back ends supports (each one's reason is listed): for a redundant arm or a "
     "force set under gravity, the exact set (representation: polytope) is supported"),
    (("singular",), "drop the singular postures (singular: skip) or move the posture set away from them"),
    (("cannot hold", "gravity", "static force set is empty"),
     "raise the budget or the actuators' upper limit bounds until they hold the arm at every posture, lighten the "
     "payload, or leave out the postures it cannot hold"),
    (("Infeasible_Problem_Detected",),
     "IPOPT stopped as if no design met the objective's constraints, but the bounds, budget and ties do admit "
     "designs (the design space checks that): a failure of the solver from its starts, not infeasible bounds; give "
     "it more starts (solver.starts), bound the limits away from zero (limit_bounds), or use another objective"),
    (("PrimalInfeasible",),
     "the design space admits designs (its bounds, budget and ties are checked before any solve), so Clarabel found "
     "none meeting the problem's further conditions: under gravity, that the actuators hold the arm at every posture "
     "(on a redundant arm, along the joint motions that leave the tip still); raise the budget or the upper limit "
     "bounds of the actuators that carry the weight, or leave out the postures it cannot hold"),
    (("cannot be met", "infeasible", "Infeasible"),
     "the bounds, budget and ties admit no design: widen the limit bounds or change the budget"),
    (("IPOPT", "Maximum_Iterations", "Restoration", "starts"),
     "give the solver more starts (solver.starts), more iterations (solver.max_iter) or a looser tolerance "
     "(solver.tol), or narrow the free coefficients' bounds"),
    (("Clarabel", "cvxpy", "inaccurate"),
     "rescale the problem (limits and budget of order 1-1000) or try solver: ipopt"),
)
#: The "no back end solves" hint when every objective is already the exact set's (the first entry's advice is then
#: what the user has).
_POLYTOPE_UNSOLVED_HINT = ("choose an objective one of the back ends supports (each one's reason is listed): the "
                           "exact set's inradius (index: w_m) is supported for every arm, or combine the index with "
                           "it")
_GENERAL_HINT = "run `actdesign run --debug` for the traceback, and check the problem's bounds and objective"


def failure_hint(error: str, objectives=()) -> str:
    """A sentence on what to try for a problem that failed with ``error``; ``objectives`` (the problem's
    :class:`~optimize.objectives.Objective` terms) keep it from suggesting what the problem already has."""
    for needles, hint in _HINTS:
        if any(n in error for n in needles):
            if needles == ("no back end solves",) and objectives and \
                    all(o.representation == "polytope" for o in objectives):
                return _POLYTOPE_UNSOLVED_HINT
            return hint
    return _GENERAL_HINT


def _labels(plan: ProblemPlan) -> tuple[str, ...]:
    return tuple(o.label for o in plan.objectives)


def _space(plan: ProblemPlan) -> DesignSpace:
    if plan.space is None:  # pragma: no cover - resolve gives every optimize and pareto problem a space
        raise RunFailure(f"problem {plan.name}: a {plan.kind} problem needs a design space")
    return plan.space


def _solve_optimize(rs: ResolvedStudy, plan: ProblemPlan, options: dict) -> ProblemOutcome:
    objective = plan.objectives[0]
    res = api.optimize_design(rs.arm, _space(plan), rs.q, objective, **options, evaluate=False)
    built = as_built(res.actuation)
    res = dataclasses.replace(res, evaluation=_evaluate_optimum(rs, plan, res, built))
    best = Design(f"optimum_{plan.name}", built, objective.c_comp, False, False, f"optimum of {plan.name}",
                  weights_of(plan.space))
    return ProblemOutcome(plan.name, plan.kind, _labels(plan), res, (best,),
                          reference=_fair_reference(rs, plan, options, res), binding=_binding(rs, plan, res, built),
                          optimal_ranges=_optimal_ranges(rs, plan, res))


#: A limit whose range at no loss is wider than this share of the budget makes the optimum "not unique".
FREE_RANGE_SHARE = 1e-3


def _optimal_ranges(rs: ResolvedStudy, plan: ProblemPlan, res) -> dict:
    """``{actuator: [lo, hi]}`` the half-ranges each actuator may take at the certified optimum's value of a worst
    case of the exact set (:func:`optimize.optimal_face.optimal_ranges`), where some range is wider than
    :data:`FREE_RANGE_SHARE` of the budget; ``{}`` otherwise (a unique optimum, another objective, a local one)."""
    if (res.certificate.kind != "global" or plan.space is None or plan.space.budget is None
            or not applies(plan.objectives[0], plan.space)):
        return {}  # before building the problem again: most objectives have no ranges
    problem = design_problem(rs.arm, plan.space, rs.q, plan.objectives[0], singular=plan.api_singular)
    rows = candidate_rows(problem)
    if rows is not None and rows > MAX_ROWS:  # said, so that no ranges is not read as a unique optimum
        return {"unchecked": f"whether other splits reach the same value was not checked: the exact sets have "
                             f"{rows:.3g} candidate facet rows over the postures, more than the {MAX_ROWS:,} the "
                             "check takes"}
    ranges = optimal_ranges(problem, float(res.value))
    if ranges is None or not np.any(ranges[:, 1] - ranges[:, 0] > FREE_RANGE_SHARE * plan.space.total):
        return {}
    return {a: [float(lo), float(hi)] for a, (lo, hi) in zip(plan.space.start.names, ranges)}


def _fair_reference(rs: ResolvedStudy, plan: ProblemPlan, options: dict, res) -> dict:
    """The baseline's actuators optimised for the same objective on the same budget and bounds: what the optimum's
    gain should be measured against (a baseline that barely holds the arm makes any ratio to it large)."""
    base = rs.baseline
    objective = plan.objectives[0]
    c_comp = 1.0 if base.actuation.is_conventional or isinstance(base.c_comp, str) else float(base.c_comp)
    doc: dict = {"design": base.name}
    try:
        kept = np.delete(rs.q, np.asarray(res.skipped_postures, dtype=int), axis=0)
        doc["baseline_value"] = float(objective_value(objective.with_c_comp(c_comp), rs.arm,
                                                      rs.arm.posture_data(kept), base.actuation))
    except (DesignError, ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
        doc["baseline_unavailable"] = " ".join(str(e).split())
    if plan.reference_space is None:
        return {**doc, "unavailable": plan.reference_unavailable}
    try:
        res = api.optimize_design(rs.arm, plan.reference_space, rs.q, objective.with_c_comp(c_comp), **options,
                                  evaluate=False)
        act = as_built(res.actuation)
    except (DesignError, ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
        return {**doc, "unavailable": f"its optimisation failed: {' '.join(str(e).split())}"}
    return {**doc, "value": float(res.value), "c_comp": c_comp,
            "actuators": dict(zip(act.names, (float(r) for r in act.half_range))),
            "certificate": to_plain(res.certificate)}


#: A posture binds a worst-case objective when its value is within this relative distance of the minimum.
BINDING_RTOL = 1e-6
#: Binding postures listed at most.
MAX_BINDING = 5


def _binding(rs: ResolvedStudy, plan: ProblemPlan, res, built: Actuation) -> tuple[dict, ...]:
    """Where a worst-case (``aggregate: min``) optimum is decided: the postures whose value is its minimum, with the
    joint angles [deg] and the tip position [m] (at most :data:`MAX_BINDING`, lowest first)."""
    objective = plan.objectives[0]
    if getattr(objective, "aggregate", None) != "min":
        return ()
    kept = np.setdiff1d(np.arange(rs.q.shape[0]), np.asarray(res.skipped_postures, dtype=int))
    q = rs.q[kept]
    try:
        values = posture_values(objective, rs.arm, rs.arm.posture_data(q), built)
    except (DesignError, ArithmeticError, ValueError, np.linalg.LinAlgError):
        return ()
    low = float(np.min(values))
    close = np.flatnonzero(values <= low + BINDING_RTOL * max(abs(low), 1e-300))
    close = close[np.argsort(values[close], kind="stable")][:MAX_BINDING]
    tips = np.atleast_2d(rs.arm.forward_kinematics(q[close]))
    return tuple({"index": int(kept[i]), "q_deg": np.rad2deg(q[i]).tolist(), "tip": tips[k].tolist(),
                  "value": float(values[i])} for k, i in enumerate(close))


def _evaluate_optimum(rs: ResolvedStudy, plan: ProblemPlan, res, built: Actuation) -> DesignEvaluation | None:
    """Every index of an optimum (as built: :func:`as_built`) as the ellipsoid and the polytope (``evaluation`` in
    results.json), over the postures the problem kept.

    A representation that cannot be evaluated for this design (the paper ellipsoid of an optimum whose actuators
    cannot hold the arm in the ellipsoid's model) is left out with a note; the study goes on.
    """
    terms = objective_terms(plan.objectives[0])
    payload = next((o.payload_mass for o in terms if o.payload_mass is not None), None)
    q = np.delete(rs.q, np.asarray(res.skipped_postures, dtype=int), axis=0)

    both = ("ellipsoid", "polytope")
    ev = evaluate_design(rs.arm, built, q, c_comp=terms[0].c_comp, payload_mass=payload, representations=both)
    failed: dict[str, str] = {}
    for (_, rep), why in ev.unavailable.items():  # a representation is kept whole or left out whole
        failed.setdefault(rep, why)
    if not failed:
        return ev
    for rep, why in failed.items():
        if rep in rs.study.evaluate.representations:  # one the study did not ask for is not worth a note
            warnings.warn(f"problem {plan.name}: its optimum has no {rep} evaluation in results.json: {why}",
                          RuntimeWarning, stacklevel=2)
    kept = tuple(rep for rep in both if rep not in failed)
    if not kept:
        return None
    # the kept representations' values, not evaluated again
    return DesignEvaluation(MappingProxyType({k: v for k, v in ev.values.items() if k[1] in kept}),
                            MappingProxyType({k: v for k, v in ev.per_posture.items() if k[1] in kept}))


def _solve_pareto(rs: ResolvedStudy, plan: ProblemPlan, options: dict) -> ProblemOutcome:
    objective_a, objective_b = plan.objectives
    front = api.pareto_front(rs.arm, _space(plan), rs.q, objective_a, objective_b, n=plan.points, **options)
    values = np.column_stack([front.values_a, front.values_b])
    return ProblemOutcome(plan.name, plan.kind, _labels(plan), front, (), values,
                          tuple(p.actuation for p in front.points))


def _solve_topologies(rs: ResolvedStudy, plan: ProblemPlan, options: dict) -> ProblemOutcome:
    """Each topology's optimal split on the common budget; a multi-joint topology keeps its own numeric c_comp."""
    objective = plan.objectives[0]
    candidates = {d.name: space for d, space in zip(plan.topologies, plan.topology_spaces)}
    c_over = {d.name: float(d.c_comp) for d in plan.topologies
              if not isinstance(d.c_comp, str) and not d.actuation.is_conventional}
    cmp = api.compare_topologies(rs.arm, candidates, rs.q, objective, budget=plan.budget, c_comp=c_over or None,
                                 **options)
    by_name = getattr(cmp, "by_name", None) or dict(zip(candidates, cmp.results))
    optima = tuple(Design(f"optimum_{plan.name}_{d.name}", as_built(by_name[d.name].actuation), c_over.get(d.name, 1.0),
                          False, False, f"optimum of {plan.name} for topology {d.name}", weights_of(space))
                   for d, space in zip(plan.topologies, plan.topology_spaces))
    return ProblemOutcome(plan.name, plan.kind, _labels(plan), cmp, optima)


def _solve_sizing(rs: ResolvedStudy, plan: ProblemPlan, options: dict) -> ProblemOutcome:
    r"""Each candidate sized for the requirements (:func:`optimize.sizing.size_actuators`: the least cost
    :math:`c^T L (+ c_V^T V)` at which its exact sets contain the required sets and its forces realise the
    trajectories), ranked by cost; its sized design is evaluated like the others (``sized_<problem>_<candidate>``).

    A candidate that cannot meet the requirements is reported as such; when none can, the requirement is bad input
    (:class:`StudyError` naming its key, exit code 2).
    """
    sp = plan.sizing
    if sp is None:  # pragma: no cover - resolve gives every sizing problem its plan
        raise RunFailure(f"problem {plan.name}: a sizing problem needs its requirements")
    why = _unsizable(plan)
    if why:
        raise RunFailure(why)
    requirements = [r.requirement for r in sp.requirements]
    options = {d.name: sp.size_options(d) for d in sp.candidates}
    keys = sorted(set().union(*options.values()))  # a bound a candidate does not have is None for it
    per_candidate = {k: {n: o.get(k) for n, o in options.items()} for k in keys}
    try:
        cmp = compare_sizing(rs.arm, {d.name: d.actuation for d in sp.candidates}, requirements, **per_candidate)
    except InfeasibleRequirement as e:  # no candidate's limits meet a requirement
        why = _sizing_words(str(e))
        raise StudyError(_requirement_key(plan, why), why, rs.source) from None  # named as check names it
    sized = tuple(Design(f"sized_{plan.name}_{d.name}", as_built(cmp.results[d.name].actuation), d.c_comp, False, False,
                         f"{d.name} sized for {plan.name}") for d in sp.candidates if d.name in cmp.results)
    outcome = SizingOutcome(dict(cmp.results), {n: _sizing_words(w) for n, w in cmp.infeasible.items()},
                            cmp.ranking, {n: dict(c) for n, c in cmp.contributions.items()})
    return ProblemOutcome(plan.name, plan.kind, (), outcome, sized)


def _requirement_key(plan: ProblemPlan, text: str) -> str:
    """The study key of the requirement an error names (the longest name found in ``text``), else the problem's
    requirements."""
    sp = plan.sizing
    for r in sorted(sp.requirements if sp else (), key=lambda r: -len(r.name)):
        if r.name in text:
            return r.key
    return f"{plan.key}.requirements"


#: How each kind of design problem (``optimize[].kind``) is solved.
_SOLVE_KIND: dict[str, Callable[[ResolvedStudy, ProblemPlan, dict], ProblemOutcome]] = {
    "optimize": _solve_optimize,
    "pareto": _solve_pareto,
    "topologies": _solve_topologies,
    "sizing": _solve_sizing,
}


def unsolvable_problems(rs: ResolvedStudy) -> list[str]:
    """Why each design problem of a study that no solver of its ``solver`` can take would fail (``optimize[i]
    (name): no back end solves this problem: ...``), found without solving: the solver registry's ``supports`` on the
    problem as the run builds it (every topology's space, and a Pareto front's constraint alone); a sizing problem's
    velocity task sets alone (the sized design would have no force limits), or a requirement beyond what every
    candidate's limit bounds allow (found building the problem, as the run would); singular postures a problem
    keeps, in the words of the run's failure."""
    out = []
    for plan in rs.problems:
        if plan.kind == "sizing":
            why = _unsizable(plan)
            if why:
                out.append(f"{plan.key} ({plan.name}): {why}")
            unmet = None if why else _unreachable(rs, plan)
            if unmet:  # in the words and with the key of the run's refusal
                out.append(f"{_requirement_key(plan, unmet)}: {unmet}")
            continue
        a, b = plan.objectives[0], (plan.objectives[1] if len(plan.objectives) > 1 else None)
        for space in (plan.topology_spaces if plan.kind == "topologies" else (_space(plan),)):
            try:
                problem = design_problem(rs.arm, space, rs.q, a, constraint=b, singular=plan.api_singular)
                if plan.kind != "topologies":  # topologies differ in their alignments: a velocity set ranks them
                    api.check_depends_on_design(problem)
                solvers.select(problem, plan.solver)
                if b is not None:
                    solvers.select(problem.constraint_problem(), plan.solver)
            except SingularPostureError as e:  # the run would fail on them: say so now, in the run's words
                out.append(f"{plan.key} ({plan.name}): {' '.join(_singular_failure(rs, plan, e).split())}")
                break
            except ValueDomainError as e:
                out.append(f"{plan.key} ({plan.name}): {' '.join(str(e).split())}")
                break
            except DesignError:
                break
    return out


def _sizing_words(text: str) -> str:
    """A sizing error's text on one line, with the study's names for the API's bounds."""
    return " ".join(text.split()).replace(
        "(limit_bounds)", "(the problem's limit_bounds, else the actuators' limit.bounds)")


def _unreachable(rs: ResolvedStudy, plan: ProblemPlan) -> str | None:
    """``no candidate meets the requirements: ...`` where building the sizing problem of every candidate finds a
    requirement its limit bounds cannot meet (the run refuses the study then), else None."""
    sp = plan.sizing
    if sp is None:  # pragma: no cover - resolve gives every sizing problem its plan
        return None
    requirements = [r.requirement for r in sp.requirements]
    reasons = {}
    for d in sp.candidates:
        try:
            sizing_problem(rs.arm, d.actuation, requirements, **sp.size_options(d))
        except InfeasibleRequirement as e:
            reasons[d.name] = _sizing_words(str(e))
            continue
        return None
    return no_candidate_text(reasons) if reasons else None


def _unsizable(plan: ProblemPlan) -> str | None:
    """Why a sizing problem of a study cannot give a design to evaluate, or None."""
    reqs = [r.requirement for r in plan.sizing.requirements] if plan.sizing else []
    if reqs and all(getattr(r, "measure", None) == "velocity" for r in reqs):
        return ("velocity task sets alone size no force limits, and the study evaluates the sized design (it would "
                "have none): add a requirement that loads the actuators, an MFE, DME or IME task set or a trajectory")
    return None


def _posture_text(q: np.ndarray, index) -> str:
    """``#i (30, 0 deg); #j (...)`` for the first five postures of ``index`` (and how many more)."""
    index = [int(i) for i in index]
    shown = "; ".join(f"#{i} ({', '.join(f'{v:.6g}' for v in np.rad2deg(q[k]))} deg)"
                      for k, i in enumerate(index[:5]))
    return shown + (f" and {len(index) - 5} more" if len(index) > 5 else "")


def _singular_failure(rs: ResolvedStudy, plan: ProblemPlan, error: Exception) -> str:
    """The optimiser's singular-posture error in the study's words: the postures in degrees and the key to set."""
    text = str(error)
    if "singular='skip'" not in text:  # e.g. every posture is singular: nothing to skip to
        return text
    bad = singular_postures(rs.arm.posture_data(rs.q), SINGULAR_CONDITION)
    way_out = f"set {plan.key}.singular: skip (this problem) or evaluate.singular: skip (the whole study) to drop them"
    if not bad.size:  # the optimiser used another threshold: keep its own list
        return text.replace("remove them or pass singular='skip'", f"remove them or {way_out}")
    return (f"{bad.size} singular posture(s) (Jacobian condition number > {SINGULAR_CONDITION:g}): "
            f"{_posture_text(rs.q[bad], bad)}; remove them or {way_out}")


# ----------------------------------------------------------------------------------------------------------------
_RUN_LOCK = threading.Lock()


def run_study(rs: ResolvedStudy) -> StudyRun:
    """Evaluate the reference designs, solve the design problems and evaluate their optima.

    Warnings raised on the way (e.g. :class:`~manipulability.errors.ProtrusionWarning`: an ellipsoid that leaves the
    exact capability set) are collected, deduplicated, into ``StudyRun.notes`` for the report. Runs in one process
    are serialised by a lock (warning capture and matplotlib are process-global), so threads of a Dask worker are
    safe.
    """
    with _RUN_LOCK:
        return _run_recording(rs)


def _run_recording(rs: ResolvedStudy) -> StudyRun:
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = _run_study(rs, notes)
    _add_notes(notes, caught)
    return dataclasses.replace(run, notes=tuple(notes))


def _add_notes(notes: list[str], caught, label: str | None = None) -> None:
    """Append each recorded warning once, on one line, prefixed by ``label`` (default: the warning's class);
    deprecation warnings of libraries and resource warnings (a file or pipe that the garbage collector closes, maybe
    of another study run before in the same worker) are not notes about the study."""
    for w in caught:
        if issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning, ResourceWarning)):
            continue
        text = f"{label or w.category.__name__}: {' '.join(str(w.message).split())}"
        if text not in notes:
            notes.append(text)


def _singular_note(rs: ResolvedStudy) -> str | None:
    """A note naming the singular postures (Jacobian condition number above the optimiser's threshold), if any (none
    are left with ``evaluate.singular: skip``: the report lists those skipped)."""
    bad = singular_postures(rs.arm.posture_data(rs.q), SINGULAR_CONDITION)
    if not bad.size:
        return None
    return (f"{bad.size} singular posture(s) (Jacobian condition number > {SINGULAR_CONDITION:g}): "
            f"{_posture_text(rs.q[bad], bad)}; their indices are 0, inf or meaningless, and so are means and ratios "
            "over the postures (evaluate.singular: skip drops them)")


def _sign_change_note(rs: ResolvedStudy) -> str | None:
    """A note on the path actuators whose moment arm about a joint changes sign over the study's postures: such a
    muscle turns the joint one way at some postures and the other way at others."""
    act = rs.base.actuation
    if not getattr(act, "posture_dependent", False):
        return None
    A = np.asarray(act.alignments(rs.q, spanning=False), dtype=float)  # (N, n, m)
    lo, hi = A.min(axis=0), A.max(axis=0)  # (n, m)
    tol = 1e-3 * max(float(np.max(np.abs(A))), 1e-300)  # a sign change of more than rounding
    pairs = [(j, i) for j in range(A.shape[2]) for i in range(A.shape[1]) if lo[i, j] < -tol and hi[i, j] > tol]
    if not pairs:
        return None
    joints = rs.arm.joint_names
    shown = "; ".join(f"{act.names[j]} about {joints[i]} ({lo[i, j]:.3g} to {hi[i, j]:.3g} m)" for j, i in pairs[:5])
    more = f" and {len(pairs) - 5} more" if len(pairs) > 5 else ""
    return (f"{len(pairs)} moment arm(s) change sign over the postures: the actuator turns the joint one way at some "
            f"postures and the other way at others (pull-only, never both at one): {shown}{more} (the ranges per "
            "actuator are in results.json)")


def _mixed_budget_notes(rs: ResolvedStudy) -> list[str]:
    """A note per design problem whose budget sums forces [N] and torques [N m] with weight 1 each (no
    ``budget_weights``): its total adds unlike quantities, so what the optimiser trades depends on the units."""
    forces = {a.name: a.force for a in rs.study.actuators}
    out = []
    for spec, plan in zip(rs.study.optimize, rs.problems):
        if plan.sizing is not None:
            mixed = [d.name for d in plan.sizing.candidates
                     if len({forces.get(a) for a in d.actuation.names} - {None}) == 2]
            if mixed and not spec.cost:
                out.append(f"problem {plan.name}: its cost adds forces [N] and torques [N m] one to one for "
                           f"{', '.join(mixed)}, so the ranking of the candidates depends on the units; give cost "
                           "per actuator (e.g. a cable's moment arm [m] as its cost, so that its force costs the "
                           "torque it gives)")
            continue
        spaces = [sp for sp in (plan.space, *plan.topology_spaces) if sp is not None and sp.budget is not None]
        if spec.budget_weights is None and any(len({forces.get(a) for a in sp.start.names} - {None}) == 2
                                               for sp in spaces):
            out.append(f"problem {plan.name}: its budget adds forces [N] and torques [N m] of its actuators one to "
                       "one; give budget_weights (e.g. a cable's moment arm [m] as its weight, so that its force "
                       "counts as the torque it gives) for a total that means something")
    return out


def _run_study(rs: ResolvedStudy, notes: list) -> StudyRun:
    timings = {}
    note = _singular_note(rs)
    if note:
        notes.append(note)
    notes += _mixed_budget_notes(rs)
    note = _sign_change_note(rs)
    if note:
        notes.append(note)
    t0 = time.perf_counter()
    series = evaluate_designs(rs, rs.designs, notes)
    timings["evaluate_s"] = time.perf_counter() - t0
    outcomes = []
    for k, plan in enumerate(rs.problems):
        progress.report("problem", k, len(rs.problems), plan.name)
        t1 = time.perf_counter()
        outcome = _solve(rs, plan)
        outcomes.append(outcome)
        timings[f"problem_{plan.name}_s"] = time.perf_counter() - t1
        progress.report("problem", k + 1, len(rs.problems), plan.name, "failed" if outcome.failed else "solved")
    optima = [d for o in outcomes for d in o.optimum]
    t2 = time.perf_counter()
    series += evaluate_designs(rs, optima, notes, stage="evaluate optima")
    timings["evaluate_optima_s"] = time.perf_counter() - t2
    designs = tuple(rs.designs) + tuple(optima)
    unheld = holding(rs, designs)
    notes += [_unheld_note(rs, name, idx) for name, idx in unheld.items()]
    return StudyRun(rs, tuple(series), tuple(outcomes), designs, timings, unheld=unheld)


def holding(rs: ResolvedStudy, designs) -> dict[str, tuple[int, ...]]:
    """The postures (indices into ``rs.q``) at which each design cannot hold the arm against gravity with no force
    at the tip (:func:`manipulability.holding.unheld_postures`), for the designs where there are any; empty for an
    arm without gravity."""
    data = rs.arm.posture_data(rs.q)
    if not np.any(data.gravity):
        return {}
    out = {}
    for d in designs:
        try:
            bad = unheld_postures(data, d.actuation)
        except DesignError as e:  # the test itself failed: a note (run_study records warnings), no verdict
            warnings.warn(f"could not test whether {d.name} holds the arm against gravity: {e}", RuntimeWarning,
                          stacklevel=2)
            continue
        if bad.size:
            out[d.name] = tuple(int(i) for i in bad)
    return out


def _unheld_note(rs: ResolvedStudy, name: str, index: tuple[int, ...]) -> str:
    return (f"{name} cannot hold the arm against gravity at {len(index)} of {rs.q.shape[0]} postures "
            f"({_posture_text(rs.q[list(index)], index)}): its actuators cannot give the gravity torque there, so its "
            "exact force set has no zero-force point (the polytope's MFE w_m and w_r are 0 there, and so is a worst "
            "case over the postures; the paper's ellipsoid, which spreads the torques by A^+, may still show a size)")


def render_outputs(run: StudyRun, *, figures: bool = True) -> StudyOutputs:
    """All output files of a run as bytes (see :mod:`optimize.study.report`)."""
    return render(run, figures=figures)


def execute(payload: dict, *, figures: bool = True) -> StudyOutputs:
    """Resolve, run and render a study from a plain payload (:func:`optimize.study.resolve.study_payload`).

    This is what a batch worker (a local process or a Dask worker) runs; the parent writes the files.
    """
    t0 = time.perf_counter()
    with _RUN_LOCK:
        rs = resolve_payload(payload)
        run = _run_recording(rs)
        out = render_outputs(run, figures=figures)
    out.run.update({"wall_time_s": time.perf_counter() - t0, "worker_pid": os.getpid(),
                    "worker_host": platform.node()})
    return out
