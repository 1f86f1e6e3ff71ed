r"""Size the actuators for the tasks they must do: the minimum-cost limits that meet every requirement, the topology
ranking by that cost, and a design's margin on its requirements.

Which combinations are convex (and solved exactly, with a duality-gap certificate, by :mod:`optimize.solvers.
sizing_lp`): task sets of every measure, trajectories with peak limits, RMS ratings, actuator speeds (sized or
given), several requirements at once, limit and speed bounds, and a linear torque-speed envelope
:math:`|u_i|/L_i + |s_i|/V_i \le 1` where the speed limits ``V`` are given (``start.speed_limits``) or pinned
(``speed_bounds`` lower == upper). With both ``L`` and ``V`` free the envelope is bilinear: :mod:`optimize.solvers.
sizing_ipopt` then searches the speed factor by exact LPs and polishes with IPOPT, a ``"local"`` certificate.

Speed limits are sized for every candidate actuator, also one whose limit comes out 0 (the convex problem the
certificate covers); an actuator the optimum does not need is best dropped by sizing the candidate without it.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from manipulability._validate import check_instance
from manipulability.actuation import Actuation
from manipulability.arms.base import Arm
from manipulability.errors import ArgumentTypeError, SolverError, ValueDomainError

from .. import solvers
from ..convex import solve_with_clarabel
from ..solvers import sizing_lp
from .problem import (
    NOTHING_REQUIRED,
    InfeasibleRequirement,
    SizingProblem,
    _names,
    _requirements,
    demand_scales,
    sizing_problem,
)
from .result import SizingComparison, SizingResult

__all__ = ["size_actuators", "compare_sizing", "sizing_margin"]


def size_actuators(arm: Arm, start: Actuation, requirements, *, cost=None, speed_cost=None, limit_bounds=None,
                   speed_bounds=None, envelope=False, units=None, solver="auto") -> SizingResult:
    r"""The cheapest actuator limits (and speed limits) with which ``arm`` meets every requirement.

    .. math::
        \min_{L \ge 0,\ V \ge 0}\ c^T L + c_V^T V\quad\text{s.t. every requirement is met}

    where the actuator forces that realise each sample are chosen too (they are free when actuators outnumber
    joints).

    Parameters
    ----------
    arm : the arm (planar or URDF).
    start : an :class:`~manipulability.actuation.Actuation` naming the candidate actuators, their alignment and the
        shape of each box (symmetric, pull-only ``[0, F]``, any ratio); its limit values are not used.
    requirements : a :class:`~optimize.sizing.requirements.TaskSetRequirement` or
        :class:`~optimize.sizing.requirements.TrajectoryRequirement`, or a list of them.
    cost : (m,) weights of the limits (default 1: the cost is the total actuator output [N m]).
    speed_cost : (m,) weights of the speed limits where speeds are sized (default 1).
    limit_bounds, speed_bounds : ``(lower, upper)`` per actuator [N m], [rad/s]; upper may be inf.
    envelope : apply a linear torque-speed envelope on trajectories (see the module docstring): True for every
        actuator, or the names (or m flags) of the actuators whose type has one.
    units : each actuator's unit of its limit for the messages, ``"N m"`` or ``"N"`` (m units or a mapping name ->
        unit; default N where the moment arms change with the posture, else N m).
    solver : ``"auto"`` or a registered sizing solver's name (:mod:`optimize.solvers`).

    Returns
    -------
    SizingResult
        ``limits``, ``speed_limits``, ``cost``, ``certificate``, ``binding``, ``prices``, ``forces``, ``actuation``.

    Raises
    ------
    ValueDomainError
        A requirement no design can meet, named with its posture or sample and units; no solver for the problem.
    """
    problem = sizing_problem(arm, start, requirements, cost=cost, speed_cost=speed_cost, limit_bounds=limit_bounds,
                             speed_bounds=speed_bounds, envelope=envelope, units=units)
    return SizingResult(problem, solvers.solve(problem, solver))


def compare_sizing(arm: Arm, candidates: Mapping[str, Actuation], requirements, **size_kwargs) -> SizingComparison:
    """Size every candidate topology for the same requirements and rank them by cost.

    Parameters
    ----------
    candidates : name -> :class:`~manipulability.actuation.Actuation` (conventional, with bi-articular actuators,
        ...), or a list of them (named ``"candidate 1"``, ...); ``cost`` and bounds in ``size_kwargs`` apply to
        each (so they must fit each candidate's actuators, or be a dict name -> value).
    size_kwargs : passed to :func:`size_actuators`; a dict value keyed by candidate name applies per candidate.

    Returns
    -------
    SizingComparison
        ``results``, ``ranking`` (cheapest first; a tie to 1e-6 goes to fewer actuators to build), ``contributions``
        (each actuator's share of its design's cost, its speed limit's cost included) and ``infeasible`` (the
        candidates that cannot meet a requirement, and why).

    Raises
    ------
    InfeasibleRequirement
        When no candidate can meet the requirements.
    """
    if isinstance(candidates, (list, tuple)):
        candidates = {f"candidate {i + 1}": act for i, act in enumerate(candidates)}
    if not isinstance(candidates, Mapping) or not candidates:
        raise ArgumentTypeError("candidates must be a non-empty mapping name -> Actuation (or a list of "
                                f"Actuations), got {type(candidates).__name__}")
    results, infeasible = {}, {}
    for name, act in candidates.items():
        check_instance(act, Actuation, f"candidates[{name!r}]", "an Actuation")
        kwargs = {k: (v[name] if isinstance(v, Mapping) else v) for k, v in size_kwargs.items()}
        try:
            results[str(name)] = size_actuators(arm, act, requirements, **kwargs)
        except InfeasibleRequirement as e:  # this candidate's actuators cannot; the others are still ranked
            infeasible[str(name)] = str(e)
        except SolverError as e:  # a program with no feasible point: its bounds and requirements together
            if "infeasible" not in str(getattr(e, "status", "") or "").lower():
                raise
            infeasible[str(name)] = _jointly_infeasible_text(arm, act, requirements, kwargs, str(e.status))
    if not results:
        raise InfeasibleRequirement(no_candidate_text(infeasible))
    contributions = {}
    for name, res in results.items():
        share = res.problem.cost * res.limits
        if res.speed_limits is not None and res.problem.sized_speeds:
            share = share + res.problem.speed_cost * res.speed_limits
        total = float(share.sum())
        contributions[name] = {a: (float(v / total) if total > 0 else 0.0)
                               for a, v in zip(res.problem.start.names, share)}
    return SizingComparison(results, _rank(results), contributions, infeasible)


def _jointly_infeasible_text(arm: Arm, start: Actuation, requirements, kwargs: dict, status: str) -> str:
    """Why a candidate's sizing program has no feasible point: the requirements that alone cannot be met within the
    limit bounds (each sized alone; its own reason where it gives one), or that each alone can but not all with one
    set of limits."""
    reqs = _requirements(requirements)  # already checked: the program was built once
    alone = []
    for name, req in zip(_names(reqs), reqs):
        try:
            size_actuators(arm, start, [req], **kwargs)
        except InfeasibleRequirement as e:
            alone.append(str(e))
        except SolverError:
            alone.append(f"{name} alone cannot be met within the limit bounds")
    text = f"no limits within its bounds meet every requirement at once (the sizing program is infeasible: {status})"
    if alone:
        return f"{text}: {'; '.join(alone)}; raise the upper limit bounds of the actuators that carry it, or lighten it"
    return f"{text}: each requirement alone can be met, but not all with one set of limits; widen the limit bounds"


def no_candidate_text(infeasible: Mapping[str, str]) -> str:
    """``no candidate meets the requirements: ...`` with each candidate's reason (the reason alone for one, or for
    several that share it); requirements that ask for nothing are said as such (every candidate meets them)."""
    reasons = set(infeasible.values())
    if reasons and all(r.startswith(NOTHING_REQUIRED) for r in reasons):
        return next(iter(reasons))
    return "no candidate meets the requirements: " + (
        next(iter(reasons)) if len(reasons) == 1 else
        "; ".join(f"candidate {name}: {why}" for name, why in infeasible.items()))


#: Two candidates whose costs differ by less than this relative amount tie: the one with fewer actuators to build
#: (non-zero limits) ranks first, then the one with fewer actuators at all, then the order given.
TIE_RTOL = 1e-6


def _rank(results: Mapping[str, SizingResult]) -> tuple[str, ...]:
    """Candidates by cost, cheapest first; within a tie (:data:`TIE_RTOL`) fewer actuators to build first."""
    order = list(results)
    best = min(r.cost for r in results.values())
    scale = max(abs(best), 1e-300)
    return tuple(sorted(order, key=lambda n: (round(results[n].cost / scale / TIE_RTOL),
                                              int(np.count_nonzero(results[n].limits)), results[n].limits.size,
                                              order.index(n))))


def sizing_margin(arm: Arm, actuation: Actuation, requirements, *, envelope=False) -> float:
    r"""The largest factor ``s`` by which the requirements' demand can grow and ``actuation`` still meets them.

    A task set's vertices scale by ``s``; a trajectory's torque beyond the arm's own weight (inertia, payload,
    wrench) scales by ``s``; the arm's own weight, the payload's weight in an MFE task set and the velocity bias
    terms do not. ``s >= 1``: the design meets the requirements with that margin; ``s < 1``: it does not meet them
    (it would at ``s``). Containment rows are checked in closed form at every sample; force and speed blocks (RMS
    ratings, envelopes, required tip velocities) by one LP / SOCP with the design fixed.

    Raises
    ------
    ValueDomainError
        When the design fails even with no demand (it cannot hold its own weight): no scale helps.
    """
    check_instance(actuation, Actuation, "actuation", "an Actuation")
    problem = sizing_problem(arm, actuation, requirements, envelope=envelope,
                             speed_bounds=_pinned(actuation.speed_limits, actuation.n_actuators))
    if (problem.speeds or problem.speed_floor is not None) and actuation.speed_limits is None:
        raise ValueDomainError("the requirements involve actuator speeds, so the design needs speed_limits [rad/s] "
                               "for its margin")
    L = np.maximum(np.abs(actuation.lower), np.abs(actuation.upper))
    lo_s, hi_s = _facet_margin(problem, L)
    if problem.forces or problem.speeds:
        lo_b, hi_b = _block_margin(problem, L, actuation.speed_limits)
        lo_s, hi_s = max(lo_s, lo_b), min(hi_s, hi_b)
    if lo_s > hi_s * (1 + 1e-9) + 1e-12 or hi_s < 0:
        raise ValueDomainError("the design does not meet the requirements at any scale of their demand (it cannot "
                               "hold the fixed part: its own weight, the payload's weight or the velocity bias)")
    return float(hi_s)


def _pinned(speeds, m: int):
    return None if speeds is None else (np.asarray(speeds, dtype=float), np.asarray(speeds, dtype=float))


def _facet_margin(problem: SizingProblem, L: np.ndarray) -> tuple[float, float]:
    r"""The interval of scales ``s`` with :math:`\nu\cdot f + s\,\nu\cdot d \le coeff\,L` at every row and point."""
    lo_s, hi_s = 0.0, np.inf
    for targets in problem.targets.values():
        for _, _, lo, hi, flat in demand_scales(problem, targets, lambda coeff: coeff @ L):
            hi_s, lo_s = min(hi_s, float(np.min(hi))), max(lo_s, float(np.max(lo)))
            if np.any(flat):
                raise ValueDomainError("the design does not meet the requirements at any scale of their demand (it "
                                       "cannot hold the fixed part: its own weight, the payload's weight or the "
                                       "velocity bias)")
    return lo_s, hi_s


def _block_margin(problem: SizingProblem, L: np.ndarray, speeds) -> tuple[float, float]:
    """The largest scale the force and speed blocks allow, by one LP / SOCP with the design fixed."""
    model = sizing_lp.build(problem, limits=L, speeds=speeds)
    try:
        solve_with_clarabel(model.problem, 1e-10, 400)
    except SolverError:
        return 0.0, -1.0
    if model.problem.status not in ("optimal", "optimal_inaccurate"):
        return 0.0, -1.0 if model.problem.status.startswith("infeasible") else np.inf
    value = model.sigma.value
    return 0.0, 1.0 + float(np.asarray(value).reshape(-1)[0])
