r"""A sizing problem: the requirements turned into constants that are linear in the actuator limits.

**Variables.** Actuator ``i`` keeps the shape of its box in ``start`` and is scaled by its *limit*
:math:`L_i = \max(|lower_i|, |upper_i|)` (the peak magnitude; the paper's :math:`L` for symmetric actuators):
:math:`u_i \in L_i\,[\ell_i, \upsilon_i]`. Speed limits :math:`V_i` bound :math:`|a_i^T\dot q|`.

**Containment rows (exact, no per-sample variables).** A required point ``d`` lies in the zonotope
:math:`Z(L) = \{E A u : u \in \text{box}(L)\}` (``E`` the identity for joint torques, the output map :math:`G` of
the DME / IME at a posture) if and only if, for every facet normal :math:`\nu` of the generators :math:`E a_i`,

.. math::
    \nu\cdot d \le \sum_i L_i\, \max(\ell_i\,\nu\cdot E a_i,\ \upsilon_i\,\nu\cdot E a_i),

since the facet normals of the generators of a zonotope do not depend on their lengths (every zonotope
:math:`Z(L)`, :math:`L \ge 0`, has its facets among them). So a whole set of points with one map ``E`` (every sample
of a trajectory, every posture and vertex of an MFE task set) becomes one row per normal, at the sample that
projects furthest: :math:`2\binom{m}{k-1}` rows whatever the number of samples (:class:`FacetRows`). A posture
where the generators lose rank is described in the subspace they span, and a required point outside it is refused.

**Force blocks.** A trajectory with an RMS rating or a torque-speed envelope couples its samples through the actuator
forces, which are then variables: :math:`u_t = A^+\tau_t + N z_t` (``N`` a null-space basis of ``A``), with the box
at every sample and :math:`\|W^{1/2} u_{\cdot i}\| \le \rho_i L_i` (:class:`ForceBlock`).

**Speed blocks.** Required tip velocities: :math:`\dot q = J^+ v + N_J z` with :math:`|A^T\dot q| \le V`
(:class:`SpeedBlock`); a trajectory's actuator speeds are data, :math:`V_i \ge \max_t |a_i^T\dot q_t|`.

**Moment arms that change with the posture** (``start.posture_dependent``: muscles, line actuators, tables):
every posture or sample has its own map :math:`A(q)`, so the rows above are per map (one map per posture of a
task set, per sample of a trajectory; still exact), force blocks take :math:`u_t = A(q_t)^+\tau_t + N(q_t) z_t`
and speeds :math:`a_i(q_t)^T\dot q_t`. The limits stay posture-independent (a muscle's maximum force).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from math import ceil, comb, floor, log10

import numpy as np

from manipulability._validate import check_instance, real_array
from manipulability.actuation import Actuation
from manipulability.arms.base import Arm
from manipulability.errors import ArgumentTypeError, ShapeError, ValueDomainError
from manipulability.output_maps import output_maps
from manipulability.vocabulary import LIMIT_UNIT
from manipulability.zonotope import zonotope_facet_normals

from .requirements import TaskSetRequirement, TrajectoryRequirement

__all__ = ["SizingProblem", "FacetRows", "ForceBlock", "SpeedBlock", "Targets", "sizing_problem",
           "InfeasibleRequirement", "MAX_FACET_CANDIDATES"]

#: generators whose smallest singular value is below this fraction of the largest span a subspace only
RANK_RTOL = 1e-9
#: above this many facet candidates C(m, k-1) a torque-space requirement uses force variables instead of rows
MAX_FACET_CANDIDATES = 20_000
#: entries of one (rows x samples) projection chunk
_CHUNK = 4_000_000
SPEED_UNIT = "rad/s"


#: How the refusal of requirements that ask for no torque at all begins (:func:`sizing_problem`).
NOTHING_REQUIRED = "the requirements ask for no joint torque at any posture"


class InfeasibleRequirement(ValueDomainError):
    """A requirement no design of the candidate's actuators can meet (a direction they cannot push, a singular
    posture, a speed or torque beyond every bound); the message names the requirement, where and why."""


@dataclass(frozen=True, eq=False)
class Targets:
    """Required points ``fixed + demand`` (P, S, k) in the output of generators (P, k, m): P maps, S points each
    (an MFE task set and a trajectory: one map, the joint torques; a DME / IME task set: one map per posture)."""

    generators: np.ndarray
    fixed: np.ndarray
    demand: np.ndarray


@dataclass(frozen=True, eq=False)
class FacetRows:
    r"""Containment rows :math:`coeff\,L \ge fixed + (1 + \sigma)\,demand` of one requirement (R rows).

    Attributes
    ----------
    requirement : index of the requirement.
    coeff : (R, m) support of the zonotope along each row's normal per unit limit.
    fixed, demand : (R,) the row's normal times the fixed part and the demand of its furthest sample.
    sample : (R,) that sample, ``map * S + point`` in the requirement's :class:`Targets`.
    at_limit : (R, m) the actuators at a non-zero limit wherever the row binds.
    kind : ``"peak"`` (the requirement's outputs), or ``"hold"`` for the rows that hold a redundant arm still at
        a DME task set's postures (:meth:`_Builder._hold_still`; their samples name a posture, not a vertex).
    """

    requirement: int
    coeff: np.ndarray
    fixed: np.ndarray
    demand: np.ndarray
    sample: np.ndarray
    at_limit: np.ndarray
    kind: str = "peak"


@dataclass(frozen=True, eq=False)
class ForceBlock:
    r"""Samples of a torque requirement with explicit actuator forces :math:`u_s = A^+(fixed_s + demand_s) + N z_s`.

    Attributes
    ----------
    requirement : index of the requirement.
    fixed, demand : (S, n) joint torques [N m].
    lower, upper : (S, m) the box per unit limit at each sample (the actuator's shape times the envelope factor).
    rms : (m,) RMS ratios, or ``None``; ``weights`` (S,) the RMS weights (sum 1).
    alignment : (S, n, m) the alignment at each sample where it depends on the posture (moment arms that change
        with the posture), ``None`` for the start's constant alignment.
    """

    requirement: int
    fixed: np.ndarray
    demand: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    rms: np.ndarray | None
    weights: np.ndarray
    alignment: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class SpeedBlock:
    r"""Required joint velocities :math:`\dot q_s = base_s + null_s z_s` (S, n) and (S, n, d); their actuator speeds
    :math:`A^T\dot q_s` must lie within the speed limits. ``scalable``: the base is demand (tip velocities), not
    data (a trajectory's own speeds). ``alignment`` (S, n, m) where it depends on the posture, else ``None``."""

    requirement: int
    base: np.ndarray
    null: np.ndarray
    scalable: bool
    alignment: np.ndarray | None = None

    def actuator_speeds(self, problem: "SizingProblem") -> np.ndarray:
        r"""The actuator speeds :math:`A^T\dot q_s` (S, m) of the base joint velocities: with the block's own
        alignment per sample, else the problem's constant one."""
        if self.alignment is None:
            return self.base @ problem.alignment
        return np.einsum("sn,snm->sm", self.base, self.alignment)


@dataclass(frozen=True, eq=False)
class SizingProblem:
    """A sizing problem, built once by :func:`sizing_problem`: what every sizing solver reads.

    Attributes
    ----------
    arm, start : the arm and the candidate actuators (alignment, names, box shapes).
    requirements, names : the requirements and what results call them.
    lower_shape, upper_shape : (m,) each actuator's box per unit limit (``max(|lower|, |upper|) = 1``).
    cost, speed_cost : (m,) weights of the limits and of the speed limits in the total cost.
    limit_bounds, speed_bounds : ``(lower, upper)`` arrays (m,), upper may be inf.
    sized_speeds : whether speed limits are variables (a requirement involves speeds).
    fixed_speeds : (m,) the given speed limits where they are not sized (or pinned by ``speed_bounds``), else None.
    envelope_mask : (m,) the actuators the torque-speed envelope applies to on trajectories (``envelope``: any).
    facets, forces, speeds : the rows and blocks of the requirements.
    targets : per requirement, its :class:`Targets` where it is encoded by rows (to recover its actuator forces).
    speed_floor, speed_floor_sample : (m,) the largest actuator speed a trajectory requires and where
        (requirement, sample), -1 where none.
    scale : a torque scale [N m] (the largest required torque), for the solver's units.
    limit_units : (m,) each actuator's unit of its limit, ``"N m"`` (a torque; speeds in rad/s) or ``"N"`` (a
        force; speeds in m/s), for messages (empty: inferred as by :func:`sizing_problem`).
    """

    arm: Arm
    start: Actuation
    requirements: tuple
    names: tuple[str, ...]
    lower_shape: np.ndarray
    upper_shape: np.ndarray
    cost: np.ndarray
    speed_cost: np.ndarray
    limit_bounds: tuple[np.ndarray, np.ndarray]
    speed_bounds: tuple[np.ndarray, np.ndarray]
    sized_speeds: bool
    fixed_speeds: np.ndarray | None
    envelope_mask: np.ndarray
    facets: tuple[FacetRows, ...]
    forces: tuple[ForceBlock, ...]
    speeds: tuple[SpeedBlock, ...]
    targets: dict = field(default_factory=dict)
    speed_floor: np.ndarray | None = None
    speed_floor_sample: np.ndarray | None = None
    scale: float = 1.0
    limit_units: tuple[str, ...] = ()

    @property
    def n_actuators(self) -> int:
        """The number of actuators m."""
        return self.start.n_actuators

    @property
    def alignment(self) -> np.ndarray:
        """The alignment A (n, m) of a constant alignment (a posture-dependent one raises: blocks then carry their
        samples' alignments)."""
        return self.start.alignment

    @property
    def posture_dependent(self) -> bool:
        """Whether the candidates' moment arms change with the posture (then blocks carry their own alignments)."""
        return self.start.posture_dependent

    @property
    def envelope(self) -> bool:
        """Whether the torque-speed envelope applies to any actuator."""
        return bool(np.any(self.envelope_mask))

    def where(self, requirement: int, sample: int) -> str:
        """Where a sample of a requirement is, in words: ``"posture 3 (30, 45 deg), vertex 2 (1, -1 N)"`` or
        ``"sample 17 (t = 0.34 s)"``."""
        return _where(self.requirements[requirement], int(sample))


# ----------------------------------------------------------------------------------------------------------------
# Building
# ----------------------------------------------------------------------------------------------------------------
def sizing_problem(arm: Arm, start: Actuation, requirements, *, cost=None, speed_cost=None, limit_bounds=None,
                   speed_bounds=None, envelope=False, units=None) -> SizingProblem:
    """Validate the inputs and build the rows and blocks of every requirement (see the module docstring).

    ``units``: each actuator's unit of its limit for the messages, ``"N m"`` (a joint torque) or ``"N"`` (a force:
    a tendon over pulleys of fixed radius, a muscle), m names or a mapping name -> unit; default ``"N"`` where the
    moment arms change with the posture (muscles, lines), else ``"N m"``.

    Raises
    ------
    ValueDomainError, ShapeError
        One line naming the argument, requirement, posture or sample, and the units; a requirement no design can
        meet (a required output at a singular posture, a torque no actuator can give, a speed beyond every bound)
        is refused here.
    """
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    check_instance(start, Actuation, "start", "an Actuation (the candidate actuators and their alignment)")
    if start.n_joints != arm.n_joints:
        raise ShapeError(f"start's alignment must have {arm.n_joints} rows (one per joint of the arm), got "
                         f"{start.n_joints}")
    reqs = _requirements(requirements)
    names = _names(reqs)
    m = start.n_actuators
    lo_shape, hi_shape = _box_shape(start)
    cost_v = _weights(cost, m, "cost")
    speed_cost_v = _weights(speed_cost, m, "speed_cost")
    lbounds = _bounds(limit_bounds, m, "limit_bounds", LIMIT_UNIT)
    sbounds = _bounds(speed_bounds, m, "speed_bounds", SPEED_UNIT)
    mask = _envelope_mask(envelope, start)
    sized = any(_needs_speeds(r) for r in reqs)
    fixed_speeds = _fixed_speeds(start, sized, sbounds, bool(mask.any()))
    if sized and fixed_speeds is not None:
        sized = False
    limit_units = _units(units, start)
    builder = _Builder(arm, start, reqs, names, lo_shape, hi_shape, mask, fixed_speeds, limit_units)
    for i, req in enumerate(reqs):
        builder.add(i, req)
    if builder._torque == 0 and not any(_needs_speeds(r) for r in reqs):  # no torque noted by any requirement
        asked = any(np.any(r.vertices != 0) for r in reqs if isinstance(r, TaskSetRequirement))
        why = ("the outputs required need no joint torque at these postures (the arm's structure takes them, as a "
               "force along a stretched arm) and nothing weighs on the arm" if asked else
               "every required output is 0 and nothing weighs on the arm")
        raise InfeasibleRequirement(f"{NOTHING_REQUIRED} ({why}), so they size nothing; give the outputs the design "
                                    "must reach" + (" at postures where they load the joints" if asked else ""))
    floor, floor_at = builder.speed_floor()
    problem = SizingProblem(
        arm, start, reqs, names, lo_shape, hi_shape, cost_v, speed_cost_v, lbounds, sbounds, sized, fixed_speeds,
        mask, tuple(builder.facets), tuple(builder.force_blocks), tuple(builder.speed_blocks),
        builder.targets, floor, floor_at, builder.scale(), limit_units)
    _check_reachable(problem)
    return problem


def _requirements(requirements) -> tuple:
    if isinstance(requirements, (TaskSetRequirement, TrajectoryRequirement)):
        requirements = (requirements,)
    try:
        reqs = tuple(requirements)
    except TypeError:
        raise ArgumentTypeError("requirements must be a TaskSetRequirement, a TrajectoryRequirement or a list of "
                                f"them, got {type(requirements).__name__}") from None
    if not reqs:
        raise ValueDomainError("requirements must hold at least one TaskSetRequirement or TrajectoryRequirement")
    for i, r in enumerate(reqs):
        if not isinstance(r, (TaskSetRequirement, TrajectoryRequirement)):
            raise ArgumentTypeError(f"requirements[{i}] must be a TaskSetRequirement or a TrajectoryRequirement, "
                                    f"got {type(r).__name__}")
    return reqs


def _names(reqs: tuple) -> tuple[str, ...]:
    names = []
    for i, r in enumerate(reqs):
        default = (f"task set {i + 1} ({r.measure})" if isinstance(r, TaskSetRequirement) else f"trajectory {i + 1}")
        names.append(r.name or default)
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueDomainError(f"requirement names must be unique, {sorted(dup)[0]!r} is given twice")
    return tuple(names)


def _box_shape(start: Actuation) -> tuple[np.ndarray, np.ndarray]:
    """Each actuator's box per unit limit; an actuator with a zero range in ``start`` is taken as symmetric."""
    peak = np.maximum(np.abs(start.lower), np.abs(start.upper))
    safe = np.where(peak > 0, peak, 1.0)
    lo = np.where(peak > 0, start.lower / safe, -1.0)
    hi = np.where(peak > 0, start.upper / safe, 1.0)
    return lo, hi


def _weights(value, m: int, name: str) -> np.ndarray:
    if value is None:
        return np.ones(m)
    w = real_array(value, name, what="cost weights")
    w = np.broadcast_to(w, (m,)).copy() if w.ndim == 0 else w
    if w.shape != (m,) or np.any(w < 0):
        raise ValueDomainError(f"{name} must be {m} non-negative weights (one per actuator), got {value!r}")
    if np.any(w > MAX_COST_WEIGHT):  # as a study file's weights; at 1e12 Clarabel reported a feasible LP infeasible
        raise ValueDomainError(f"{name} weights must be at most {MAX_COST_WEIGHT:g} (only their ratios matter: scale "
                               f"them down), got {float(np.max(w)):g}")
    return w


#: The largest cost weight (a study file's weights have the same cap).
MAX_COST_WEIGHT = 1e6


def _bounds(value, m: int, name: str, unit: str) -> tuple[np.ndarray, np.ndarray]:
    if value is None:
        return np.zeros(m), np.full(m, np.inf)
    if isinstance(value, np.ndarray) and value.shape == (m, 2):  # one [lower, upper] row per actuator
        value = (value[:, 0], value[:, 1])
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ArgumentTypeError(f"{name} must be a (lower, upper) pair of arrays [{unit}] or an ({m}, 2) array, got "
                                f"{value!r}")
    lo = np.broadcast_to(real_array(value[0], f"{name} lower", what=f"bounds [{unit}]"), (m,)).copy()
    hi = np.broadcast_to(real_array(value[1], f"{name} upper", finite=False, what=f"bounds [{unit}]"), (m,)).copy()
    if np.any(lo < 0) or np.any(hi < lo) or np.any(np.isnan(hi)):
        raise ValueDomainError(f"{name} must satisfy 0 <= lower <= upper [{unit}] for every actuator, got {value!r}")
    return lo, hi


#: an actuator's unit of speed by the unit of its limit: rad/s for a joint torque, m/s for a force along a path
_SPEED_UNITS = {LIMIT_UNIT: SPEED_UNIT, "N": "m/s"}


def _units(value, start: Actuation) -> tuple[str, ...]:
    """Each actuator's unit of its limit, ``"N m"`` or ``"N"``: ``value`` (m units or a mapping name -> unit, the
    actuators it leaves out by default), by default N where the moment arms change with the posture, else N m."""
    names = start.names
    default = "N" if start.posture_dependent else LIMIT_UNIT
    if value is None:
        return tuple(default for _ in names)
    if isinstance(value, Mapping):
        unknown = [a for a in value if a not in names]
        if unknown:
            raise ValueDomainError(f"units names unknown actuator {unknown[0]!r}; the actuators are {list(names)}")
        given = [value.get(a, default) for a in names]
    elif isinstance(value, (list, tuple)) and len(value) == len(names):
        given = list(value)
    else:
        raise ArgumentTypeError(f"units must be {len(names)} units (one per actuator) or a mapping actuator -> "
                                f"unit, got {value!r}")
    bad = [u for u in given if u not in _SPEED_UNITS]
    if bad:
        raise ValueDomainError(f"units must be {LIMIT_UNIT!r} (a joint torque) or 'N' (a force) per actuator, got "
                               f"{bad[0]!r}")
    return tuple(given)


def _envelope_mask(envelope, start: Actuation) -> np.ndarray:
    """``envelope`` as a mask of the actuators it applies to: True / False for all, or a list of actuator names or
    of m flags."""
    m = start.n_actuators
    if isinstance(envelope, (bool, np.bool_)):
        return np.full(m, bool(envelope))
    try:
        items = list(envelope)
    except TypeError:
        raise ArgumentTypeError(f"envelope must be True, False, actuator names or {m} flags, got "
                                f"{type(envelope).__name__}") from None
    if all(isinstance(x, str) for x in items):
        unknown = [x for x in items if x not in start.names]
        if unknown:
            raise ValueDomainError(f"envelope names unknown actuator {unknown[0]!r}; the actuators are "
                                   f"{list(start.names)}")
        return np.array([a in items for a in start.names])
    if len(items) != m or not all(isinstance(x, (bool, np.bool_)) for x in items):
        raise ValueDomainError(f"envelope must be True, False, actuator names or {m} flags (one per actuator), got "
                               f"{envelope!r}")
    return np.array(items, dtype=bool)


def _needs_speeds(req) -> bool:
    return (isinstance(req, TaskSetRequirement) and req.measure == "velocity") or (
        isinstance(req, TrajectoryRequirement) and req.speed)


def _fixed_speeds(start: Actuation, sized: bool, sbounds, envelope: bool) -> np.ndarray | None:
    """The speed limits when they are not variables: pinned by ``speed_bounds`` (lower == upper), or the start's
    where no requirement sizes them; a torque-speed envelope needs them from one of the two."""
    lo, hi = sbounds
    if np.all(lo == hi) and np.all(np.isfinite(hi)) and np.all(hi > 0):
        return hi.copy()
    if not sized and start.speed_limits is not None:
        return np.array(start.speed_limits, dtype=float)
    if envelope and not sized:
        raise ValueDomainError("envelope=True needs the actuators' speed limits (no-load speeds) [rad/s]: give "
                               "start.speed_limits, or pin them with speed_bounds (lower == upper)")
    return None


class _Builder:
    """Collects the rows and blocks of the requirements one at a time (``add``)."""

    def __init__(self, arm, start, reqs, names, lo, hi, envelope_mask, fixed_speeds, limit_units):
        self.arm, self.start, self.reqs, self.names = arm, start, reqs, names
        self.speed_units = tuple(_SPEED_UNITS[u] for u in limit_units)
        self.varies = start.posture_dependent
        self.lo, self.hi = lo, hi
        self.envelope_mask, self.fixed_speeds = envelope_mask, fixed_speeds
        self.envelope = bool(np.any(envelope_mask))
        self.facets: list[FacetRows] = []
        self.force_blocks: list[ForceBlock] = []
        self.speed_blocks: list[SpeedBlock] = []
        self.targets: dict[int, Targets] = {}
        self._floors: list[tuple[int, np.ndarray]] = []
        self._torque = 0.0

    def add(self, i: int, req) -> None:
        if isinstance(req, TrajectoryRequirement):
            self._trajectory(i, req)
        elif req.measure == "velocity":
            blk = _velocity_block(self.arm, self.names[i], i, req)
            if self.varies:
                K = req.vertices.shape[0]
                blk = replace(blk, alignment=np.repeat(self.start.alignments(req.postures), K, axis=0))
            self.speed_blocks.append(blk)
        else:
            self._task_set(i, req)

    def scale(self) -> float:
        return self._torque if self._torque > 0 else 1.0

    def _note(self, *arrays) -> None:
        for a in arrays:
            if a.size:
                self._torque = max(self._torque, float(np.max(np.abs(a))))

    # -- task sets ------------------------------------------------------------------------------------------------
    def _task_set(self, i: int, req: TaskSetRequirement) -> None:
        n = self.arm.n_joints
        if req.postures.shape[1] != n:
            raise ShapeError(f"{self.names[i]}: postures must have {n} columns (one per joint), got "
                             f"{req.postures.shape[1]}")
        k = self.arm.task_dim
        if req.vertices.shape[1] != k:
            raise ShapeError(f"{self.names[i]}: vertices must have {k} columns (the arm's task rows), got "
                             f"{req.vertices.shape[1]}")
        data = self.arm.posture_data(req.postures, req.qdot)
        N, K = data.n_postures, req.vertices.shape[0]
        A = self.start.alignments(data.q) if self.varies else self.start.alignment
        if req.measure == "MFE":
            demand = np.einsum("pjk,vk->pvj", np.swapaxes(data.J, 1, 2), req.vertices)  # (N, K, n)
            targets = self._torque_targets(A, _holding_torque(data, req.payload_mass), demand)
        else:
            if req.measure == "DME" and n > k and np.any(data.gravity):
                self._hold_still(i, req, data, A, K)
            _, G, bias = output_maps(data, None, req.measure, req.payload_mass)
            demand = np.broadcast_to(req.vertices[None], (N, K, k))
            fixed = np.broadcast_to(-bias[:, None, :], (N, K, k))
            targets = Targets(G @ A, np.ascontiguousarray(fixed), np.ascontiguousarray(demand))
        self._rows(i, targets, torque_space=req.measure == "MFE")

    def _hold_still(self, i: int, req: TaskSetRequirement, data, A: np.ndarray, K: int) -> None:
        """A DME task set's vertices at rest (no ``qdot``) are accelerations from rest, the arm holding its weight.
        On a redundant arm zero tip acceleration does not hold the joints still (they may fall in the null space of
        J), so the actuators must also give the gravity torque at each posture: the rows of ``A u = G(q)`` (payload
        included), with the set's sample layout (each posture's row repeated per vertex), before the set's own rows.
        (At a posture with ``qdot`` the arm is moving: its vertex 0 is zero tip acceleration at that speed, and it
        gets no row: its target is zero torque, met by zero forces where every actuator's box holds zero; a set that
        mixes moving postures with postures at rest and an actuator whose box excludes zero keeps no rows.)"""
        rest = np.ones(data.n_postures, dtype=bool) if req.qdot is None else ~np.any(
            np.broadcast_to(req.qdot, data.q.shape) != 0, axis=1)
        if not rest.any() or (not rest.all() and np.any((self.lo > 0) | (self.hi < 0))):
            return
        demand = np.zeros((data.n_postures, K, self.arm.n_joints))
        hold = np.where(rest[:, None], _holding_torque(data, req.payload_mass), 0.0)
        self._rows(i, self._torque_targets(A, hold, demand), torque_space=True, kind="hold")

    def _torque_targets(self, A: np.ndarray, hold: np.ndarray, demand: np.ndarray) -> Targets:
        """Joint-torque targets ``A u = hold_p + demand_pv``: ``hold`` (N, n) per posture, ``demand`` (N, K, n) per
        posture and vertex; one map per posture where the alignment varies with it, else one map for all."""
        N, K, n = demand.shape
        fixed = np.broadcast_to(hold[:, None, :], demand.shape)
        if self.varies:
            return Targets(A, np.ascontiguousarray(fixed), demand)
        return Targets(A[None], fixed.reshape(1, N * K, n), demand.reshape(1, N * K, n))

    # -- trajectories ---------------------------------------------------------------------------------------------
    def _trajectory(self, i: int, req: TrajectoryRequirement) -> None:
        arm, n = self.arm, self.arm.n_joints
        if req.q.shape[1] != n:
            raise ShapeError(f"{self.names[i]}: q must have {n} columns (one per joint), got {req.q.shape[1]}")
        if req.wrench is not None and req.wrench.shape[-1] != arm.task_dim:
            raise ShapeError(f"{self.names[i]}: wrench must have {arm.task_dim} entries (the arm's task rows) "
                             f"[N], got {req.wrench.shape[-1]}")
        tau = arm.inverse_dynamics(req.q, req.qdot, req.qddot, payload_mass=req.payload_mass, wrench=req.wrench)
        tau = np.atleast_2d(tau)
        # the arm's own weight G(q) as its inverse dynamics at rest (equal to gravity_torque, which builds the whole
        # posture data per sample: 7x slower on a pinocchio arm)
        rest = np.zeros_like(req.q)
        own = np.atleast_2d(arm.inverse_dynamics(req.q, rest, rest))
        A_t = self.start.alignments(req.q)  # (T, n, m)
        speeds = np.einsum("tj,tjm->tm", req.qdot, A_t)  # (T, m) actuator speeds a_i(q)^T qdot
        if req.speed:
            self._floors.append((i, np.abs(speeds)))
        m = self.start.n_actuators
        lower = np.broadcast_to(self.lo, (req.n_samples, m))
        upper = np.broadcast_to(self.hi, (req.n_samples, m))
        if self.envelope:
            factor = _envelope_factor(self.names[i], req, self.start.names, np.abs(speeds) * self.envelope_mask,
                                      self.fixed_speeds, self.speed_units)
            lower, upper = lower * factor, upper * factor
        self._note(tau)
        if req.rms_ratio is not None or self.envelope or _too_many(m, n, req.n_samples if self.varies else 1):
            rms = None
            if req.rms_ratio is not None:
                ratio = np.asarray(req.rms_ratio, dtype=float)
                if ratio.ndim == 1 and ratio.size != m:
                    raise ShapeError(f"{self.names[i]}: rms_ratio must be a scalar or {m} ratios (one per actuator), "
                                     f"got {ratio.size}")
                rms = np.broadcast_to(ratio, (m,)).copy()
            if self.varies:
                _check_in_span(self.names[i], req, A_t, tau[:, None, :])
            else:
                _check_in_span(self.names[i], req, A_t[:1], tau[None])
            self.force_blocks.append(ForceBlock(i, own, tau - own, np.array(lower), np.array(upper), rms,
                                                req.weights(), np.array(A_t) if self.varies else None))
            return
        if self.varies:  # one map per sample
            self._rows(i, Targets(np.array(A_t), own[:, None, :], (tau - own)[:, None, :]), torque_space=True)
        else:
            self._rows(i, Targets(A_t[:1], own[None], (tau - own)[None]), torque_space=True)

    def speed_floor(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        if not self._floors:
            return None, None
        m = self.start.n_actuators
        floor, at = np.zeros(m), np.full((m, 2), -1)
        for i, speeds in self._floors:
            t = np.argmax(speeds, axis=0)
            top = speeds[t, np.arange(m)]
            better = top > floor
            floor = np.where(better, top, floor)
            at[better] = np.column_stack([np.full(m, i), t])[better]
        return floor, at

    # -- rows -----------------------------------------------------------------------------------------------------
    def _rows(self, i: int, targets: Targets, *, torque_space: bool, kind: str = "peak") -> None:
        gens = targets.generators
        P, k, m = gens.shape
        self._note(targets.fixed + targets.demand)
        if torque_space and _too_many(m, k, P):
            n = k
            fixed, demand = targets.fixed.reshape(-1, n), targets.demand.reshape(-1, n)
            _check_in_span(self.names[i], self.reqs[i], gens, targets.fixed + targets.demand)
            S = fixed.shape[0]
            per_sample = None if P == 1 else np.repeat(gens, targets.fixed.shape[1], axis=0)  # (S, n, m)
            self.force_blocks.append(ForceBlock(i, fixed, demand, np.broadcast_to(self.lo, (S, m)).copy(),
                                                np.broadcast_to(self.hi, (S, m)).copy(), None, np.full(S, 1 / S),
                                                per_sample))
            return
        self.targets[i] = targets
        _check_in_span(self.names[i], self.reqs[i], gens, targets.fixed + targets.demand)
        rows = [_collapse(ns, targets) for ns in facet_normals(targets, self.lo, self.hi)]
        coeff, fixed, demand, sample, at_limit = (np.concatenate(x) for x in zip(*rows))
        self.facets.append(FacetRows(i, coeff, fixed, demand, sample, at_limit, kind))
        _check_rows(self.names[i], self.reqs[i], self.facets[-1])


@dataclass(frozen=True, eq=False)
class NormalSet:
    """Facet normals of some maps of a :class:`Targets` (both signs): ``maps`` (P',), ``normals`` (P', F, k),
    ``valid`` (P', F), ``coeff`` (P', F, m) the support per unit limit along each normal, ``at_limit`` (P', F, m)."""

    maps: np.ndarray
    normals: np.ndarray
    valid: np.ndarray
    coeff: np.ndarray
    at_limit: np.ndarray


def _holding_torque(data, payload_mass) -> np.ndarray:
    """The joint torque (N, n) that holds the arm (and a payload, if any) still at each posture."""
    return data.gravity - (payload_mass or 0.0) * (np.swapaxes(data.J, 1, 2) @ data.g_task)


def _reduced_maps(generators: np.ndarray):
    """The maps whose generators (P, k, m) lose rank, with an orthonormal basis (k, r) of what they span."""
    s = np.linalg.svd(generators, compute_uv=False)
    for p in np.flatnonzero(~(s[:, -1] > RANK_RTOL * s[:, 0])):
        U, sv, _ = np.linalg.svd(generators[p])
        r = int(np.sum(sv > RANK_RTOL * sv[0])) if sv[0] > 0 else 0
        yield int(p), U[:, :r]


def facet_normals(targets: Targets, lower: np.ndarray, upper: np.ndarray) -> list[NormalSet]:
    """The facet normals of every map of ``targets``: batched for the maps of full rank, in the spanned subspace
    (lifted back) for the others; ``lower``, ``upper`` (m,) the box per unit limit."""
    gens = targets.generators
    sets = []
    s = np.linalg.svd(gens, compute_uv=False)
    full = np.flatnonzero(s[:, -1] > RANK_RTOL * s[:, 0])
    if full.size:
        nu, valid, _ = zonotope_facet_normals(gens[full])
        sets.append(_normal_set(full, nu, valid, gens[full], lower, upper))
    for p, basis in _reduced_maps(gens):
        r = basis.shape[1]
        if r == 0:
            continue
        if r == 1:
            nu_r, valid = np.ones((1, 1, 1)), np.ones((1, 1), dtype=bool)
        else:
            nu_r, valid = zonotope_facet_normals((basis.T @ gens[p])[None])[:2]
        sets.append(_normal_set(np.array([p]), nu_r @ basis.T, valid, gens[p][None], lower, upper))
    return sets


def _normal_set(maps, nu, valid, gens, lower, upper) -> NormalSet:
    nu = np.concatenate([nu, -nu], axis=1)
    valid = np.concatenate([valid, valid], axis=1)
    dots = nu @ gens  # (P', 2F, m): normal . generator
    coeff = np.maximum(lower * dots, upper * dots)
    # on the facet each actuator sits at the bound that maximises its term; at a limit when that bound is not 0
    # (a pull-only muscle pointing the other way rests at zero force, it is not at its limit)
    scale = np.max(np.abs(coeff), axis=-1, keepdims=True)
    at_limit = np.abs(coeff) > 1e-9 * np.where(scale > 0, scale, 1.0)
    return NormalSet(maps, nu, valid, coeff, at_limit)


def projections(ns: NormalSet, targets: Targets, which: str, start: int, stop: int) -> np.ndarray:
    """The normals times the points ``start:stop`` of ``targets.fixed``, ``.demand`` or their sum (``which``):
    (P', F, stop - start)."""
    pts = {"fixed": targets.fixed, "demand": targets.demand}.get(which)
    if pts is None:
        pts = targets.fixed[ns.maps, start:stop] + targets.demand[ns.maps, start:stop]
    else:
        pts = pts[ns.maps, start:stop]
    return ns.normals @ np.swapaxes(pts, 1, 2)


def chunk(ns: NormalSet) -> int:
    """Points per projection chunk (bounded memory)."""
    return max(1, _CHUNK // max(1, ns.normals.shape[0] * ns.normals.shape[1]))


def _collapse(ns: NormalSet, targets: Targets):
    """One row per valid normal, at the point that projects furthest along it (the rest are then met too)."""
    S = targets.fixed.shape[1]
    best_val = np.full(ns.valid.shape, -np.inf)
    best_at = np.zeros(ns.valid.shape, dtype=int)
    step = chunk(ns)
    for a in range(0, S, step):
        proj = projections(ns, targets, "total", a, a + step)
        j = np.argmax(proj, axis=2)
        val = np.take_along_axis(proj, j[..., None], axis=2)[..., 0]
        better = val > best_val
        best_val = np.where(better, val, best_val)
        best_at = np.where(better, j + a, best_at)
    fx = np.take_along_axis(targets.fixed[ns.maps], best_at[..., None], axis=1)  # (P', F, k)
    dm = np.take_along_axis(targets.demand[ns.maps], best_at[..., None], axis=1)
    fixed, demand = np.sum(ns.normals * fx, axis=-1), np.sum(ns.normals * dm, axis=-1)
    keep = ns.valid & ((best_val > 0) | np.any(ns.coeff < 0, axis=-1))
    sample = ns.maps[:, None] * S + best_at
    return ns.coeff[keep], fixed[keep], demand[keep], sample[keep], ns.at_limit[keep]


def _envelope_factor(name: str, req, actuators, speeds: np.ndarray, V: np.ndarray | None,
                     speed_units: tuple[str, ...]) -> np.ndarray:
    """The torque left at each sample's actuator speeds (S, m) by the envelope ``|u|/L + |s|/V <= 1`` with given
    ``V`` (a fraction of the limit); ones where ``V`` is sized (bilinear: :mod:`optimize.solvers.sizing_ipopt`)."""
    if V is None:
        return np.ones_like(speeds)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = 1.0 - speeds / V
    if np.any(factor < 0):
        t, a = np.argwhere(factor < 0)[0]
        unit = speed_units[a]
        raise InfeasibleRequirement(
            f"{name}: no design can meet it: at {_where(req, int(t))} actuator {actuators[a]} moves at "
            f"{speeds[t, a]:.4g} {unit}, beyond its no-load speed {V[a]:.4g} {unit} (the torque-speed "
            "envelope leaves no torque there)")
    return factor


def _check_in_span(name: str, req, generators: np.ndarray, points: np.ndarray) -> None:
    """Required points (P, S, k) of maps whose generators (P, k, m) span a subspace only (a singular posture, a
    joint no actuator spans) must lie in it; the first that does not is refused, naming where."""
    for p, basis in _reduced_maps(generators):
        outside = _first_outside(points[p], basis)
        if outside >= 0:
            torques = isinstance(req, TrajectoryRequirement) or req.measure == "MFE"
            raise InfeasibleRequirement(
                f"{name}: no design can meet it: at {_where(req, p * points.shape[1] + outside)} the actuators cannot "
                f"produce the required {'joint torques' if torques else req.measure} (they span {basis.shape[1]} of "
                f"{basis.shape[0]} directions there: a singular posture or a joint no actuator spans)")


def _first_outside(points: np.ndarray, basis: np.ndarray) -> int:
    """The first of the points (S, k) not in the span of the orthonormal ``basis`` (k, r), or -1."""
    resid = points - (points @ basis) @ basis.T
    bad = np.linalg.norm(resid, axis=1) > 1e-9 * max(1.0, float(np.max(np.abs(points), initial=0.0)))
    return int(np.argmax(bad)) if np.any(bad) else -1


def _check_rows(name: str, req, rows: FacetRows) -> None:
    """A row no limits can meet (a torque direction no actuator pushes, e.g. pull-only muscles) is refused with
    the sample it comes from."""
    need = rows.fixed + rows.demand
    # a coefficient below 1e-9 of the largest is a rounding zero (a facet normal a_i x a_j dotted with a_i); the
    # limits it would need are beyond the 1e6 capacity ratio a design may have
    pushes = rows.coeff > 1e-9 * float(np.max(np.abs(rows.coeff), initial=0.0))
    bad = ~pushes.any(axis=1) & (need > 1e-9 * max(1.0, float(np.max(np.abs(need), initial=0.0))))
    if np.any(bad):
        raise InfeasibleRequirement(
            f"{name}: no design can meet it: at {_where(req, int(rows.sample[int(np.argmax(bad))]))} the required "
            "output needs a torque in a direction no actuator gives, alone or with the others (check the actuators' "
            "moment arms and pull-only limits)")


def _velocity_block(arm: Arm, name: str, i: int, req: TaskSetRequirement) -> SpeedBlock:
    r"""The joint velocities of required tip velocities: :math:`\dot q = J^+ v + N_J z` at each posture and vertex;
    a velocity outside the Jacobian's range (a singular posture) is refused."""
    n, k = arm.n_joints, arm.task_dim
    if req.postures.shape[1] != n or req.vertices.shape[1] != k:
        raise ShapeError(f"{name}: postures must have {n} columns and vertices {k} (the arm's task rows), got "
                         f"{req.postures.shape[1]} and {req.vertices.shape[1]}")
    J = arm.jacobian(req.postures)
    J = J[None] if J.ndim == 2 else J
    U, s, Vt = np.linalg.svd(J)  # (N, k, k), (N, k), (N, n, n)
    rank = np.sum(s > RANK_RTOL * s[:, :1], axis=1)
    N, K = J.shape[0], req.vertices.shape[0]
    d = n - int(rank.min())
    base, null = np.zeros((N, K, n)), np.zeros((N, K, n, d))
    v = req.vertices  # (K, k)
    for p in range(N):
        r = int(rank[p])
        outside = _first_outside(v, U[p][:, :r])
        if outside >= 0:
            raise InfeasibleRequirement(
                f"{name}: no design can meet it: at {_where(req, p * K + outside)} the tip cannot move in that "
                f"direction (a singular posture: the Jacobian has rank {r} < {k})")
        base[p] = (v @ U[p][:, :r]) / s[p, :r] @ Vt[p][:r]
        null[p, :, :, : n - r] = Vt[p][r:].T
    return SpeedBlock(i, base.reshape(N * K, n), null.reshape(N * K, n, d), True)


def _where(req, sample: int) -> str:
    """A sample of a requirement in words: ``"posture 3 (30, 45 deg), vertex 2 (1, -1 N)"`` (task sets: sample
    ``posture * K + vertex``) or ``"sample 17 (t = 0.34 s)"`` (trajectories)."""
    if isinstance(req, TrajectoryRequirement):
        return f"sample {sample}" + ("" if req.times is None else f" (t = {req.times[sample]:.4g} s)")
    p, k = divmod(int(sample), req.vertices.shape[0])
    deg = ", ".join(f"{v:.4g}" for v in np.degrees(req.postures[p]))
    vert = ", ".join(f"{v:.4g}" for v in req.vertices[k])
    return f"posture {p} ({deg} deg), vertex {k} ({vert} {req.unit})"


def _too_many(m: int, k: int, maps: int = 1) -> bool:
    """Whether ``maps`` maps of m generators in k-D have too many facet candidates for rows (then force variables)."""
    return k >= 2 and maps * comb(m, k - 1) > MAX_FACET_CANDIDATES


def _check_reachable(problem: SizingProblem) -> None:
    """Requirements beyond every bound: a speed above every speed limit allowed, a containment row above what the
    limit bounds allow. The message names the actuators that hold it back, in their own units (see
    :func:`_unreachable_text`)."""
    names = problem.start.names
    units = _problem_units(problem)
    if problem.speed_floor is not None:
        cap = problem.speed_bounds[1] if problem.fixed_speeds is None else problem.fixed_speeds
        over = problem.speed_floor > cap * (1 + 1e-7)
        if np.any(over):
            a = int(np.argmax(over))
            i, t = problem.speed_floor_sample[a]  # type: ignore[index]
            unit = _SPEED_UNITS[units[a]]  # rad/s for a joint torque, m/s for a force along a path or tendon
            more = int(np.sum(over)) - 1
            raise InfeasibleRequirement(
                f"{problem.names[i]}: no design can meet it: at {problem.where(int(i), int(t))} actuator {names[a]} "
                f"must move at {problem.speed_floor[a]:.4g} {unit}, above its largest allowed speed limit "
                f"{cap[a]:.4g} {unit} (speed_bounds)" + (f"; so must {more} more actuator{'s' if more > 1 else ''}"
                                                          if more else ""))
    lo, hi = problem.limit_bounds
    for rows in problem.facets:
        most = _most(rows.coeff, lo, hi)
        need = rows.fixed + rows.demand
        short = most < need * (1 - 1e-9) - 1e-12 * problem.scale
        if np.any(short):
            raise InfeasibleRequirement(_unreachable_text(problem, rows, short))


def _problem_units(problem: SizingProblem) -> tuple[str, ...]:
    return problem.limit_units or _units(None, problem.start)


def _most(coeff: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The largest ``coeff . L`` of each row (..., m) over the limit bounds ``lo <= L <= hi``: each actuator at its
    upper bound where its coefficient is positive, at its lower one where negative (``0 * inf`` counts 0)."""
    with np.errstate(invalid="ignore"):
        return np.where(coeff > 0, coeff * hi, np.where(coeff < 0, coeff * lo, 0.0)).sum(axis=-1)


def _single_fixes(problem: SizingProblem, rows: FacetRows, short: np.ndarray) -> list[tuple[int, float]]:
    r"""The actuators whose upper limit bound alone closes every short row, with the upper bound each needs, the
    cheapest raise (cost weight times the raise) first.

    A row is linear in the limits, :math:`coeff\,L \ge need`; the largest allowed limits give
    :math:`most = \sum_i coeff_i\,(hi_i \text{ if } coeff_i > 0 \text{ else } lo_i)`. Raising actuator ``j``'s
    upper bound (``coeff_j > 0``, so it sits at it) to :math:`hi_j + (need - most)/coeff_j` closes the row and
    opens no other (a raise never lowers ``most``), so the largest such value over the short rows is exactly the
    bound that alone makes the rows of the requirement feasible (with coefficients of one sign, all limits at their
    upper bounds meet every row at once)."""
    lo, hi = problem.limit_bounds
    coeff = rows.coeff[short]
    gap = (rows.fixed + rows.demand)[short] - _most(coeff, lo, hi)
    # a coefficient below 1e-9 of the row's largest is a rounding zero (as in _check_rows): it closes nothing
    pushes = coeff > 1e-9 * np.max(np.abs(coeff), axis=1, keepdims=True)
    fixes = []
    for j in np.flatnonzero(pushes.all(axis=0) & np.isfinite(hi)):
        fixes.append((int(j), float(hi[j] + np.max(gap / coeff[:, j]))))
    return sorted(fixes, key=lambda f: (problem.cost[f[0]] * (f[1] - hi[f[0]]), f[1] - hi[f[0]]))


def demand_scales(problem: SizingProblem, targets: Targets, capacity):
    r"""The scales ``s`` of a requirement's demand that limits meet, sample by sample: for each normal set and chunk
    of samples, ``(ns, start, lo, hi, flat)`` with :math:`\nu\cdot f + s\,\nu\cdot d \le cap_\nu` for every facet
    normal :math:`\nu` exactly for ``lo <= s <= hi`` (each (P', points)), and ``flat`` where a normal the demand
    does not move is beyond ``cap`` already (the fixed part alone fails: no scale helps). ``capacity(coeff)`` gives
    ``cap`` (..., F) from a normal set's coefficients (``coeff @ L`` for limits ``L``)."""
    S = targets.fixed.shape[1]
    for ns in facet_normals(targets, problem.lower_shape, problem.upper_shape):
        cap = capacity(ns.coeff)[..., None]  # (P', F, 1)
        tol = 1e-9 * max(1.0, float(np.max(np.abs(cap[np.isfinite(cap)]), initial=0.0)))
        step = chunk(ns)
        for a in range(0, S, step):
            pf = projections(ns, targets, "fixed", a, a + step)
            pd = projections(ns, targets, "demand", a, a + step)
            room = np.where(ns.valid[..., None], cap - pf, np.inf)
            up, dn = pd > tol * 1e-3, pd < -tol * 1e-3
            with np.errstate(divide="ignore", invalid="ignore"):
                hi = np.min(np.where(up, room / pd, np.inf), axis=1)
                lo = np.max(np.where(dn, room / pd, -np.inf), axis=1)
            yield ns, a, lo, hi, np.any(~up & ~dn & (room < -tol), axis=1)


def _reach(problem: SizingProblem, requirement: int) -> tuple[int, float | None]:
    r"""The sample of a rows-encoded requirement that the largest allowed limits meet least, and the largest share
    ``t <= 1`` of its demand they meet there (:func:`demand_scales`, as :func:`optimize.sizing.sizing_margin`, per
    sample); ``None`` where no share from 0 up is met (then not even the fixed part: the arm's weight, the
    payload's, the velocity bias)."""
    targets = problem.targets[requirement]
    lo, hi = problem.limit_bounds
    S = targets.fixed.shape[1]
    best, where = np.inf, 0
    for ns, a, t_lo, t_hi, flat in demand_scales(problem, targets, lambda coeff: _most(coeff, lo, hi)):
        share = np.where(flat | (t_lo > np.minimum(t_hi, 1.0)) | (t_hi < 0), -np.inf, np.minimum(t_hi, 1.0))
        p, k = np.unravel_index(int(np.argmin(share)), share.shape)
        if share[p, k] < best:
            best, where = float(share[p, k]), int(ns.maps[p]) * S + a + int(k)
    return where, (None if best < 0 else best)


def _limit_text(x: float) -> str:
    """A required limit rounded up to 4 significant digits (so that it suffices), trailing zeros kept."""
    if not np.isfinite(x) or x <= 0:
        return f"{x:.4g}"
    decimals = 3 - floor(log10(x))
    step = 10.0 ** -decimals
    return f"{ceil(x / step) * step:.{max(0, decimals)}f}"


def _percent(t: float) -> str:
    """A share as a percentage rounded down (the actuators reach *only* that much)."""
    p = 100 * t
    return f"{floor(p * 10) / 10:g}" if p >= 1 else f"{p:.2g}"


def _unreachable_text(problem: SizingProblem, rows: FacetRows, short: np.ndarray) -> str:
    """One line: the requirement, the sample the largest allowed limits meet least and what share of it, and the
    one or two actuators whose upper bound alone would meet it (their peak limit and its half-range, in their own
    units), or those that must rise together."""
    i = rows.requirement
    req = problem.requirements[i]
    names, units = problem.start.names, _problem_units(problem)
    lo, hi = problem.limit_bounds
    sample, share = _reach(problem, i)
    what = ("the vertex" if isinstance(req, TaskSetRequirement)
            else "the joint torques it requires beyond the arm's own weight")
    if share is None:
        reached = ("the actuators cannot even hold the fixed part there (the arm's own weight, the payload's weight "
                   "or the velocity bias)")
    else:
        reached = f"the actuators reach only {_percent(min(share, 0.99999))} % of {what}"
    text = (f"{problem.names[i]}: no design within the limit bounds (limit_bounds) can meet it: at "
            f"{problem.where(i, sample)} {reached} with every limit at its largest allowed value; ")
    fixes = _single_fixes(problem, rows, short)
    if not fixes:
        coeff = rows.coeff[short]
        held = np.flatnonzero(np.any(coeff > 1e-9 * np.max(np.abs(coeff), axis=1, keepdims=True), axis=0))
        listed = ", ".join(names[j] for j in held)
        return text + (f"no one actuator's upper bound alone meets it: raise those of {listed} together, or lower "
                       "the requirement")
    parts = []
    for n, (j, need) in enumerate(fixes[:2]):
        u = units[j]
        half = (problem.upper_shape[j] - problem.lower_shape[j]) / 2  # half-range per unit peak limit
        allow = f"it is pinned at {hi[j]:.4g} {u}" if lo[j] == hi[j] else f"its bounds allow {hi[j]:.4g} {u}"
        part = f"{names[j]}'s peak limit at {_limit_text(need)} {u} where {allow}" if n == 0 else (
            f"{names[j]}'s at {_limit_text(need)} {u} where {allow}")
        if abs(half - 1) > 1e-12:
            part += f" (half-range {_limit_text(need * half)} {u} where {hi[j] * half:.4g} {u})"
        parts.append(part)
    alone = " (either alone)" if len(parts) > 1 else ""
    return text + "it needs " + ", or ".join(parts) + alone + ", or a lower requirement"
