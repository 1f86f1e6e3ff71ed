"""What sizing returns: the limits to build, their cost and certificate, what binds, what each requirement costs, and
the actuator forces that realise every sample."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Mapping

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from manipulability.actuation import Actuation
from manipulability.errors import SolverError, UnactuatedJointError
from manipulability.vocabulary import LIMIT_UNIT

from ..convex import solve_with_clarabel
from ..solution import Certificate, Solution
from .problem import SizingProblem, Targets
from .requirements import TaskSetRequirement, TrajectoryRequirement

__all__ = ["Binding", "Price", "SizingResult", "SizingComparison", "BINDING_RTOL", "PRICE_RTOL", "ACTIVE_RTOL",
           "MAX_BINDING"]

#: a constraint binds where its dual exceeds this fraction of the largest dual (of the requirements that bind)
BINDING_RTOL = 1e-6
#: A requirement's price (d cost / d scale) at most this fraction of the cost (or the duality gap, if larger) is the
#: solver's rounding of 0: scaling the requirement does not move the cost (the report leaves such prices out too).
PRICE_RTOL = 1e-6
#: A constraint whose slack at the sized limits exceeds this fraction of its capacity is met with margin (inactive).
ACTIVE_RTOL = 1e-6
#: A limit below this share of the sum of the limits is an interior-point zero: the actuator is sized to zero, not
#: built, and never "at its limit" (the study report's "not needed": ``optimize.study.recommend.VANISHED_SHARE``).
SIZED_TO_ZERO_SHARE = 1e-6
#: the binding constraints a result lists (largest duals first)
MAX_BINDING = 20


@dataclass(frozen=True)
class Binding:
    """A requirement that holds the cost up: where, which actuators are at a limit there, and its dual.

    Attributes
    ----------
    requirement : the requirement's name.
    kind : ``"peak"`` (an actuator's torque limit), ``"rms"`` (its continuous rating, over the whole trajectory),
        ``"speed"`` (its speed limit) or ``"hold"`` (its torque limit, holding a redundant arm still at a DME task
        set's posture: no vertex).
    sample : the posture (task sets) or time sample (trajectories); ``None`` for an RMS rating.
    vertex : the required vertex (task sets), else ``None``.
    actuators : the actuators at their limit there.
    dual : the constraint's dual (cost per unit of the constraint, N m per N m for torque rows).
    where : the same in words (posture angles, vertex values, time).
    """

    requirement: str
    kind: str
    sample: int | None
    vertex: int | None
    actuators: tuple[str, ...]
    dual: float
    where: str


@dataclass(frozen=True)
class Price:
    """What a requirement costs at the margin.

    Attributes
    ----------
    per_scale : d cost / d s [N m] with the requirement's demand scaled by ``s`` (at s = 1): "1 % more of it costs
        ``per_scale / 100``".
    per_unit : ``per_scale / size``: the cost [N m] of one more unit of its size.
    size : the demand's size: the largest vertex norm of a task set, the largest demanded joint torque of a
        trajectory; ``unit`` its unit.
    """

    per_scale: float
    per_unit: float
    size: float
    unit: str


@dataclass(frozen=True, eq=False)
class SizingResult:
    """The minimum-cost limits that meet every requirement (:func:`~optimize.sizing.api.size_actuators`).

    Attributes
    ----------
    problem : the :class:`~optimize.sizing.problem.SizingProblem` solved; ``solution`` the solver's answer.
    """

    problem: SizingProblem
    solution: Solution

    @property
    def limits(self) -> np.ndarray:
        r"""The sized limits :math:`L_i = \max(|lower_i|, |upper_i|)` [N m] (m,)."""
        return np.asarray(self.solution.extras["limits"])

    @property
    def speed_limits(self) -> np.ndarray | None:
        """The sized (or given) speed limits [rad/s] (m,), ``None`` where no requirement involves speeds."""
        v = self.solution.extras.get("speed_limits")
        return None if v is None else np.asarray(v)

    @property
    def cost(self) -> float:
        """The total cost :math:`c^T L + c_V^T V` (with the default weights, the total actuator output [N m])."""
        return float(self.solution.value)

    @property
    def certificate(self) -> Certificate:
        """Clarabel's duality gap (``kind == "global"``)."""
        return self.solution.certificate

    @property
    def status(self) -> str:
        """The solver's status."""
        return self.solution.status

    @property
    def solver(self) -> str:
        """The solver's name (``"CLARABEL"``)."""
        return self.solution.solver

    @property
    def requirement_names(self) -> tuple[str, ...]:
        """The requirements' names, in order."""
        return self.problem.names

    @cached_property
    def actuation(self) -> Actuation:
        """The design to build: the start's actuators with the sized limits (zero limits allowed: removed)."""
        p, L = self.problem, self.limits
        limits = L.copy() if p.start.symmetric else (L * p.lower_shape, L * p.upper_shape)
        try:
            if p.posture_dependent:
                return p.start.with_limits(limits, allow_zero=True).with_speed_limits(self._positive_speeds())
            return Actuation(p.alignment, limits, names=p.start.names, speed_limits=self._positive_speeds(),
                             allow_zero=True)
        except UnactuatedJointError as e:
            raise UnactuatedJointError(
                f"the sized design cannot be built as it is: {e} (the requirements load only some joint directions, "
                "e.g. a DME or velocity task set of a redundant arm); add a requirement that loads every joint (a "
                "trajectory, an MFE task set) or positive lower limit_bounds") from None

    def _positive_speeds(self):
        v = self.speed_limits
        return None if v is None or np.any(v <= 0) else v

    @cached_property
    def prices(self) -> dict[str, Price]:
        """Per requirement, what scaling its demand costs (the dual of its scale)."""
        per = np.asarray(self.solution.extras["prices"], dtype=float)
        out = {}
        for i, (name, req) in enumerate(zip(self.problem.names, self.problem.requirements)):
            size, unit = _size(self.problem, i, req)
            price = float(per[i]) + 0.0  # no -0.0
            out[name] = Price(price, price / size if size > 0 else 0.0, size, unit)
        return out

    @cached_property
    def binding(self) -> tuple[Binding, ...]:
        r"""The binding constraints, largest dual first (at most :data:`MAX_BINDING`); empty where no requirement
        holds the cost up (every limit set by its limit bound, the requirements met with margin).

        A constraint :math:`g_j \le 0` binds where its dual :math:`y_j` is a price of the optimum, not the
        interior-point solver's residue: Clarabel ends with :math:`y_j s_j \approx \mu > 0` on every constraint
        (:math:`s_j` its slack), so a constraint met with margin keeps a small positive dual. That residue is small
        in absolute terms, against the cost, however large it is against the other duals; so a constraint binds
        where

        * its dual exceeds :data:`BINDING_RTOL` of the largest dual of the constraints that pass the next test, and
        * its requirement is **priced**: :math:`|\partial\,\text{cost} / \partial s| > \max(\epsilon\,
          |\text{cost}|, \text{gap})` with :math:`\epsilon` = :data:`PRICE_RTOL` and the duality gap of the
          certificate (scaling the requirement's demand by :math:`s` moves the cost by more than the solver's
          rounding), **or** the constraint is **active**: its slack at the sized limits is at most
          :data:`ACTIVE_RTOL` of its capacity (a facet row's :math:`\sum_i |c_{ji}| L_i`, the largest limit for a
          box, RMS or speed row), complementary slackness read from the primal side. The second covers what the
          price cannot see: a requirement held by its fixed part alone (the arm's own weight on a hold with no
          demand, a trajectory's own actuator speeds). Speed rows of required tip velocities with a null space
          (their joint velocities are solver variables) are judged by the price alone.

        When every price is ~0 and every constraint slack (the limits on their lower bounds, today's actuators
        already stronger than asked), nothing binds: the bounds, not the requirements, set the limits."""
        return _bindings(self.problem, self.solution, self.limits)

    @cached_property
    def forces(self) -> dict[str, np.ndarray]:
        """Per torque requirement, actuator forces [N m] that realise it within the sized limits: (N, K, m) for a
        task set (posture, vertex), (T, m) for a trajectory. Where the solver did not need them as variables they
        are computed here (on first use), as the most centred forces: the least-squares distance to the middle of
        each actuator's box, in units of its half-range."""
        return _forces(self.problem, self.solution.extras, self.limits)

    def __repr__(self) -> str:
        parts = ", ".join(f"{n}={v:.4g}" for n, v in zip(self.problem.start.names, self.limits))
        unit = "" if self.problem.sized_speeds else f" {LIMIT_UNIT}"
        return f"SizingResult(cost={self.cost:.6g}{unit}, limits [{LIMIT_UNIT}]: {parts}, {self.certificate})"


@dataclass(frozen=True, eq=False)
class SizingComparison:
    """Candidate topologies sized for the same requirements (:func:`~optimize.sizing.api.compare_sizing`).

    Attributes
    ----------
    results : name -> :class:`SizingResult`.
    ranking : the names, cheapest first.
    contributions : name -> {actuator: its share of that design's cost}.
    infeasible : name -> why that candidate's actuators cannot meet the requirements (not in ``results``).
    """

    results: Mapping[str, SizingResult]
    ranking: tuple[str, ...]
    contributions: Mapping[str, Mapping[str, float]]
    infeasible: Mapping[str, str] = field(default_factory=dict)

    @property
    def best(self) -> str:
        """The cheapest candidate."""
        return self.ranking[0]

    def ratio(self, name: str, reference: str) -> float:
        """``cost(name) / cost(reference)``."""
        return self.results[name].cost / self.results[reference].cost


# ----------------------------------------------------------------------------------------------------------------
def _size(problem: SizingProblem, i: int, req) -> tuple[float, str]:
    if isinstance(req, TaskSetRequirement):
        return float(np.max(np.linalg.norm(req.vertices, axis=1))), req.unit
    demand = [b.demand for b in problem.forces if b.requirement == i]
    if i in problem.targets:
        demand.append(problem.targets[i].demand)
    return float(max((np.max(np.abs(d)) for d in demand if d.size), default=0.0)), LIMIT_UNIT


def _decode(problem: SizingProblem, i: int, sample: int) -> tuple[int, int | None]:
    req = problem.requirements[i]
    if isinstance(req, TrajectoryRequirement):
        return int(sample), None
    p, k = divmod(int(sample), req.vertices.shape[0])
    return p, k


def _bindings(problem: SizingProblem, solution: Solution, L: np.ndarray) -> tuple[Binding, ...]:
    """Every constraint with a positive dual of a priced requirement or that is active, merged per (requirement,
    kind, sample), largest first (:attr:`SizingResult.binding`)."""
    extras = solution.extras
    priced = _priced(solution, len(problem.requirements))
    found = {key: v for key, v in _positive_duals(problem, extras, L).items() if priced[key[0]] or v[2]}
    if not found:
        return ()
    names = problem.start.names
    top = max(v[1] for v in found.values())
    out = []
    for (i, kind, sample), (acts, dual, _) in sorted(found.items(), key=lambda kv: -kv[1][1]):
        if dual <= BINDING_RTOL * top:
            continue
        where = "the whole trajectory" if sample is None else problem.where(i, sample)
        pos, vertex = (None, None) if sample is None else _decode(problem, i, sample)
        if kind == "hold":  # a posture's row of holding the arm still: no vertex
            where, vertex = where.split(", vertex ")[0] + ", holding the arm still", None
        ordered = tuple(a for a in names if a in acts)
        out.append(Binding(problem.names[i], kind, pos, vertex, ordered, dual, where))
        if len(out) == MAX_BINDING:
            break
    return tuple(out)


def _priced(solution: Solution, G: int) -> np.ndarray:
    """(G,) whether each requirement's price exceeds the solver's rounding of 0 (:data:`PRICE_RTOL` of the cost,
    or the duality gap where larger)."""
    per = np.abs(np.asarray(solution.extras.get("prices", np.zeros(G)), dtype=float).reshape(-1))
    if per.size != G:
        return np.ones(G, dtype=bool)  # no price per requirement (a margin model): every one may bind
    gap = solution.certificate.duality_gap
    floor = max(PRICE_RTOL * abs(float(solution.value)), float(gap) if gap is not None and np.isfinite(gap) else 0.0)
    return per > floor


def _row_sample(problem: SizingProblem, rows, j: int) -> int:
    """The sample of row ``j``: a holding row's is its posture's first (its rows repeat per vertex), one entry per
    posture."""
    sample = int(rows.sample[j])
    if rows.kind == "hold":
        sample -= sample % problem.requirements[rows.requirement].vertices.shape[0]
    return sample


def _positive_duals(problem: SizingProblem, extras, L: np.ndarray) -> dict[tuple, list]:
    """(requirement, kind, sample) -> [actuators at their limit (those whose constraint is active at the limits ``L``,
    :data:`ACTIVE_RTOL`, where any is; else every one with a positive dual), the sum of the positive duals, whether
    any of those constraints is active]."""
    names = problem.start.names
    found: dict[tuple, list] = {}
    built = L > SIZED_TO_ZERO_SHARE * float(np.sum(L))  # an actuator sized to 0 is not built
    tol = ACTIVE_RTOL * float(np.max(L, initial=0.0))  # the solver works to the largest limit

    def add(i: int, kind: str, sample: int | None, acts, dual: float, active: bool) -> None:
        entry = found.setdefault((i, kind, sample), [set(), 0.0, False, set()])
        entry[3 if active else 0].update(acts)  # the actuators at their limit there, and those only with a dual
        entry[1] += dual
        entry[2] = entry[2] or bool(active)

    for rows, y in zip(problem.facets, extras["facet_duals"]):
        slack = rows.coeff @ L - (rows.fixed + rows.demand)
        active = slack <= ACTIVE_RTOL * (np.abs(rows.coeff) @ L)
        for j in np.flatnonzero(y > 0):
            acts = {names[a] for a in np.flatnonzero(rows.at_limit[j] & built)}
            add(rows.requirement, rows.kind, _row_sample(problem, rows, int(j)), acts, float(y[j]), active[j])
    forces = extras.get("block_forces") or [None] * len(problem.forces)
    for blk, duals, U in zip(problem.forces, extras["block_duals"], forces):
        hi, lo = duals[0], duals[1]
        at_hi = at_lo = np.zeros(hi.shape, dtype=bool)
        at_rms = np.zeros(hi.shape[1], dtype=bool)
        if U is not None:
            U = np.asarray(U, dtype=float).reshape(hi.shape)
            at_hi, at_lo = blk.upper * L - U <= tol, U - blk.lower * L <= tol
            if blk.rms is not None:
                at_rms = blk.rms * L - np.sqrt(blk.weights @ U ** 2) <= tol
        lower = problem.lower_shape != 0  # resting at a zero lower bound is not being at a limit
        both = hi + lo * lower
        active = ((hi > 0) & at_hi) | ((lo > 0) & lower & at_lo)
        for t, a in np.argwhere((both > 0) & built[None, :]):
            add(blk.requirement, "peak", int(t), {names[a]}, float(both[t, a]), active[t, a])
        if len(duals) > 2:
            for a in np.flatnonzero((duals[2] > 0) & built):
                add(blk.requirement, "rms", None, {names[a]}, float(duals[2][a]), at_rms[a])
    V = extras.get("speed_limits")
    v_tol = ACTIVE_RTOL * float(np.max(V, initial=0.0)) if V is not None else 0.0
    for sblk, duals in zip(problem.speeds, extras["speed_duals"]):
        both = duals[0] + duals[1]
        at = _speeds_at_limit(problem, sblk, V, v_tol, both.shape)
        for s, a in np.argwhere(both > 0):
            add(sblk.requirement, "speed", int(s), {names[a]}, float(both[s, a]), at[s, a])
    floor = extras.get("floor_dual")
    if floor is not None and problem.speed_floor_sample is not None:
        for a in np.flatnonzero(floor > 0):
            i, t = problem.speed_floor_sample[a]
            active = (V is not None and problem.speed_floor is not None
                      and V[a] - problem.speed_floor[a] <= v_tol)
            add(int(i), "speed", int(t), {names[a]}, float(floor[a]), active)
    for entry in found.values():  # where the forces are known, only the actuators at their limit are named
        entry[0] = entry[3] or entry[0]
        del entry[3]
    return found


def _speeds_at_limit(problem: SizingProblem, blk, V, tol: float, shape) -> np.ndarray:
    r"""(S, m) where a speed block's actuator speeds :math:`|a_i^T\dot q_s|` reach the speed limits ``V``: known
    only where the joint velocities are data (no null space); elsewhere ``False`` (the price decides)."""
    if V is None or blk.null.shape[2]:
        return np.zeros(shape, dtype=bool)
    return np.asarray(V, dtype=float) - np.abs(blk.actuator_speeds(problem)) <= tol


def _forces(problem: SizingProblem, extras, L: np.ndarray) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for blk, U in zip(problem.forces, extras["block_forces"]):
        req = problem.requirements[blk.requirement]
        if isinstance(req, TaskSetRequirement):
            U = U.reshape(req.postures.shape[0], req.vertices.shape[0], -1)
        out[problem.names[blk.requirement]] = U
    for i, targets in problem.targets.items():
        req = problem.requirements[i]
        u = realise(targets, L * problem.lower_shape, L * problem.upper_shape)  # (P, S, m)
        if isinstance(req, TaskSetRequirement):
            u = u.reshape(req.postures.shape[0], req.vertices.shape[0], -1)
        else:
            u = u.reshape(-1, u.shape[-1])  # one map with T points, or T maps (moment arms that vary) with one each
        out[problem.names[i]] = u
    return out


def realise(targets: Targets, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    r"""The most centred actuator forces :math:`u_{ps}` (P, S, m) with :math:`g_p u_{ps} = t_{ps}` inside the box
    ``[lower, upper]``: :math:`\min \sum \|(u - c)/h\|^2`, one sparse QP (Clarabel) over every point.

    The box is widened by 1e-9 of the largest limit so that points on the boundary (the binding samples) keep an
    interior, and the answer is clipped back to it."""
    gens = targets.generators
    P, k, m = gens.shape
    S = targets.fixed.shape[1]
    t = (targets.fixed + targets.demand).reshape(-1)
    rows = (np.arange(P * S)[:, None, None] * k + np.arange(k)[None, :, None]) + np.zeros((1, 1, m), dtype=int)
    cols = (np.arange(P * S)[:, None, None] * m + np.arange(m)[None, None, :]) + np.zeros((1, k, 1), dtype=int)
    vals = np.repeat(gens, S, axis=0)  # (P S, k, m)
    B = sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(P * S * k, P * S * m))
    scale = float(max(np.max(np.abs(upper)), np.max(np.abs(lower)), 1e-300))
    slack = 1e-9 * scale
    lo = np.tile(lower - slack, P * S)
    hi = np.tile(upper + slack, P * S)
    centre = np.tile((lower + upper) / 2, P * S)
    half = np.tile(np.where(upper > lower, (upper - lower) / 2, scale), P * S)
    u = cp.Variable(P * S * m)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(1 / half, u - centre))),
                      [B @ u == t, u >= lo, u <= hi])
    solve_with_clarabel(prob, 1e-10, 400)
    if u.value is None:
        raise SolverError("the actuator forces of the sized design could not be recovered (Clarabel: "
                          f"{prob.status})", status=str(prob.status), solver="CLARABEL")
    return np.clip(np.asarray(u.value), np.tile(lower, P * S), np.tile(upper, P * S)).reshape(P, S, m)
