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
from typing import Callable

import numpy as np

from manipulability.ellipsoids import ellipsoid_indices
from manipulability.errors import DesignError, SingularPostureError
from manipulability.polytopes import capability_polytope
from optimize import api
from optimize.design_space import DesignSpace
from optimize.evaluate import SINGULAR_CONDITION, DesignEvaluation, evaluate_design, singular_postures
from optimize.objectives import objective_terms

from .errors import RunFailure
from .records import INDEX_NAMES, IndexSeries, ProblemOutcome, StudyOutputs, StudyRun, ime_payload, skipped_postures
from .report import render
from .resolve import Design, ProblemPlan, ResolvedStudy, resolve_payload

__all__ = ["IndexSeries", "ProblemOutcome", "StudyRun", "StudyOutputs", "evaluate_designs", "run_study",
           "render_outputs", "execute", "RunFailure", "INDEX_NAMES", "skipped_postures"]

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------------------------------------------
# Evaluation
# ----------------------------------------------------------------------------------------------------------------
def evaluate_designs(rs: ResolvedStudy, designs, notes: list | None = None) -> list[IndexSeries]:
    """Indices of each design at every posture of the study, for every evaluated measure and representation.

    Warnings (e.g. an ellipsoid protruding from the exact set) are appended to ``notes``, naming the design.
    """
    ev = rs.study.evaluate
    out = []
    for d in designs:
        for measure in ev.measures:
            mp = ime_payload(measure, ev.payload_mass)
            for rep in ev.representations:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    w = _evaluate_one(rs, d, measure, rep, mp)
                if notes is not None:
                    _add_notes(notes, caught, f"{d.name}, {measure} {rep}")
                out.append(IndexSeries(d.name, measure, rep, *w))
    return out


def _evaluate_one(rs: ResolvedStudy, d: Design, measure: str, rep: str, mp) -> tuple[np.ndarray, ...]:
    """(w_v, w_m, w_r) of one design at every posture, each (N,)."""
    w: tuple
    try:
        if rep == "ellipsoid":
            r = ellipsoid_indices(rs.arm, d.actuation, rs.q, measure=measure, c_comp=d.c_comp, payload_mass=mp)
            w = (r.w_v, r.w_m, r.w_r)
        else:
            idx = capability_polytope(rs.arm, d.actuation, rs.q, measure=measure, payload_mass=mp).indices()
            w = (idx.w_v, idx.w_m, idx.w_r)
    except DesignError as e:
        raise RunFailure(f"design {d.name}, {measure} {rep}: {e}") from e
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
        raise RunFailure(f"design {d.name}, {measure} {rep}: {type(e).__name__}: {e}") from e
    return tuple(np.array(np.broadcast_to(v, (rs.q.shape[0],)), dtype=float) for v in w)


# ----------------------------------------------------------------------------------------------------------------
# Design problems (optimize.api)
# ----------------------------------------------------------------------------------------------------------------
def _solve(rs: ResolvedStudy, plan: ProblemPlan) -> ProblemOutcome:
    """Solve one design problem with :mod:`optimize.api`; solver failures become :class:`RunFailure`."""
    solve = _SOLVE_KIND.get(plan.kind)
    if solve is None:  # pragma: no cover - the schema admits no other kind
        raise RunFailure(f"problem {plan.name}: unknown kind {plan.kind}")
    options = dict(solver=plan.solver, starts=plan.starts, seed=plan.seed, singular=plan.api_singular,
                   **plan.solver_options)
    try:
        return solve(rs, plan, options)
    except SingularPostureError as e:
        raise RunFailure(f"problem {plan.name}: {_singular_failure(rs, plan, e)}") from e
    except DesignError as e:
        status = getattr(e, "status", None)
        extra = f" (solver status {status})" if status else ""
        raise RunFailure(f"problem {plan.name}: {e}{extra}") from e
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:  # a back end failed without saying so
        raise RunFailure(f"problem {plan.name}: the solver failed ({type(e).__name__}: {e})") from e


def _labels(plan: ProblemPlan) -> tuple[str, ...]:
    return tuple(o.label for o in plan.objectives)


def _space(plan: ProblemPlan) -> DesignSpace:
    if plan.space is None:  # pragma: no cover - resolve gives every optimize and pareto problem a space
        raise RunFailure(f"problem {plan.name}: a {plan.kind} problem needs a design space")
    return plan.space


def _solve_optimize(rs: ResolvedStudy, plan: ProblemPlan, options: dict) -> ProblemOutcome:
    objective = plan.objectives[0]
    res = api.optimize_design(rs.arm, _space(plan), rs.q, objective, **options, evaluate=False)
    res = dataclasses.replace(res, evaluation=_evaluate_optimum(rs, plan, res))
    best = Design(f"optimum_{plan.name}", res.actuation, objective.c_comp, False, False, f"optimum of {plan.name}")
    return ProblemOutcome(plan.name, plan.kind, _labels(plan), res, (best,))


def _evaluate_optimum(rs: ResolvedStudy, plan: ProblemPlan, res) -> DesignEvaluation | None:
    """Every index of an optimum as the ellipsoid and the polytope (``evaluation`` in results.json), over the postures
    the problem kept.

    A representation the study did not ask for that cannot be evaluated for this design (the paper ellipsoid of an
    optimum whose actuators cannot hold the arm in the ellipsoid's model) is left out with a note, instead of
    failing a study that never asked for it; a representation it asked for fails the problem, naming it.
    """
    terms = objective_terms(plan.objectives[0])
    payload = next((o.payload_mass for o in terms if o.payload_mass is not None), None)
    q = np.delete(rs.q, np.asarray(res.skipped_postures, dtype=int), axis=0)

    def evaluate(representations: tuple[str, ...]) -> DesignEvaluation:
        return evaluate_design(rs.arm, res.actuation, q, c_comp=terms[0].c_comp, payload_mass=payload,
                               representations=representations)

    both = ("ellipsoid", "polytope")
    try:
        return evaluate(both)
    except DesignError:
        pass
    failed: dict[str, DesignError] = {}
    for rep in both:
        try:
            evaluate((rep,))
        except DesignError as error:
            failed[rep] = error
    asked = set(rs.study.evaluate.representations)
    for rep, why in failed.items():
        if rep in asked:
            raise RunFailure(f"problem {plan.name}: its optimum cannot be evaluated as the {rep}: {why}") from why
        warnings.warn(f"problem {plan.name}: its optimum has no {rep} evaluation in results.json (the study "
                      f"evaluates {', '.join(sorted(asked))}): {why}", RuntimeWarning, stacklevel=2)
    kept = tuple(rep for rep in both if rep not in failed)
    return evaluate(kept) if kept else None


def _solve_pareto(rs: ResolvedStudy, plan: ProblemPlan, options: dict) -> ProblemOutcome:
    objective_a, objective_b = plan.objectives
    front = api.pareto_front(rs.arm, _space(plan), rs.q, objective_a, objective_b, n=plan.points, **options)
    values = np.column_stack([front.values_a, front.values_b])
    return ProblemOutcome(plan.name, plan.kind, _labels(plan), front, (), values,
                          tuple(p.actuation for p in front.points))


def _solve_topologies(rs: ResolvedStudy, plan: ProblemPlan, options: dict) -> ProblemOutcome:
    """Each topology's optimal split on the common budget; a multi-joint topology keeps its own numeric c_comp."""
    objective = plan.objectives[0]
    candidates = {d.name: d.actuation for d in plan.topologies}
    c_over = {d.name: float(d.c_comp) for d in plan.topologies
              if not isinstance(d.c_comp, str) and not np.array_equal(d.actuation.alignment, np.eye(rs.arm.n_joints))}
    cmp = api.compare_topologies(rs.arm, candidates, rs.q, objective, budget=plan.budget, c_comp=c_over or None,
                                 **options)
    by_name = getattr(cmp, "by_name", None) or dict(zip(candidates, cmp.results))
    optima = tuple(Design(f"optimum_{plan.name}_{d.name}", by_name[d.name].actuation, c_over.get(d.name, 1.0), False,
                          False, f"optimum of {plan.name} for topology {d.name}") for d in plan.topologies)
    return ProblemOutcome(plan.name, plan.kind, _labels(plan), cmp, optima)


#: How each kind of design problem (``optimize[].kind``) is solved.
_SOLVE_KIND: dict[str, Callable[[ResolvedStudy, ProblemPlan, dict], ProblemOutcome]] = {
    "optimize": _solve_optimize,
    "pareto": _solve_pareto,
    "topologies": _solve_topologies,
}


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
    deprecation warnings of libraries are not notes about the study."""
    for w in caught:
        if issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning)):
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


def _run_study(rs: ResolvedStudy, notes: list) -> StudyRun:
    timings = {}
    note = _singular_note(rs)
    if note:
        notes.append(note)
    t0 = time.perf_counter()
    series = evaluate_designs(rs, rs.designs, notes)
    timings["evaluate_s"] = time.perf_counter() - t0
    outcomes = []
    for plan in rs.problems:
        t1 = time.perf_counter()
        outcomes.append(_solve(rs, plan))
        timings[f"problem_{plan.name}_s"] = time.perf_counter() - t1
    optima = [d for o in outcomes for d in o.optimum]
    t2 = time.perf_counter()
    series += evaluate_designs(rs, optima, notes)
    timings["evaluate_optima_s"] = time.perf_counter() - t2
    return StudyRun(rs, tuple(series), tuple(outcomes), tuple(rs.designs) + tuple(optima), timings)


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
