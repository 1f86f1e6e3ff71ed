r"""A design problem, validated and built once, that every solver of :mod:`optimize.solvers` reads.

.. math::
    \max_{d \in \mathcal D} f(d)\quad [\text{s.t. } g(d) \ge \varepsilon],\qquad
    f(d) = \operatorname{agg}_p\, w\big(\mathcal S(d, q_p)\big)

:func:`design_problem` checks every input (before any solver runs), computes the posture data once and drops
singular postures; :class:`DesignProblem` holds the result with the objective's terms, the optional Pareto constraint
:math:`g`, the solver options and, computed once when first asked for, the values of the reference designs (the start
and the conventional arm).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from manipulability._batch import as_postures
from manipulability._validate import short_repr
from manipulability.arms.base import Arm, PostureData
from manipulability.errors import ArgumentTypeError, DesignError, ShapeError, ValueDomainError

from .design_space import DesignSpace
from .evaluate import SINGULAR_CONDITION, check_singular, objective_value
from .objectives import CombinedObjective, Objective, objective_terms

__all__ = ["DesignProblem", "design_problem", "check_options", "objective_terms"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """A validated design problem (build it with :func:`design_problem`).

    Attributes
    ----------
    arm, space : the arm and the :class:`~optimize.design_space.DesignSpace`.
    data : the posture data of the kept postures; ``skipped`` the indices (into the given postures) dropped as
        singular.
    objective : :class:`~optimize.objectives.Objective` or :class:`~optimize.objectives.CombinedObjective` (per-posture
        weights restricted to the kept postures); ``constraint`` an optional Objective held above a bound (a point of
        an epsilon-constraint Pareto front).
    conventional_c_comp : the compensation factor of the conventional reference arm (``None``: the objective's).
    max_iter, tol : solver iteration limit and tolerance (``None``: each back end's default); ``starts``, ``seed``
        the multi-start count and seed of local solvers.
    cache : what solvers build for this problem and re-solve (e.g. a cvxpy problem with a Pareto bound Parameter).
    """

    arm: Arm
    space: DesignSpace
    data: PostureData
    skipped: np.ndarray
    objective: Objective | CombinedObjective
    constraint: Objective | None = None
    conventional_c_comp: float | None = 1.0
    max_iter: int | None = None
    tol: float | None = None
    starts: int = 16
    seed: int = 0
    cache: dict = field(default_factory=dict, repr=False)

    @property
    def terms(self) -> tuple[Objective, ...]:
        """The objective's terms (one for an :class:`~optimize.objectives.Objective`)."""
        return objective_terms(self.objective)

    @property
    def combined(self) -> bool:
        """Whether the objective is a :class:`~optimize.objectives.CombinedObjective`."""
        return isinstance(self.objective, CombinedObjective)

    @property
    def options(self) -> dict:
        """``max_iter`` and ``tol`` where given (keyword arguments of the back ends)."""
        return {k: v for k, v in (("max_iter", self.max_iter), ("tol", self.tol)) if v is not None}

    def evaluate(self, half_range, alignment_values=None) -> tuple[float, ...]:
        """Each term's value at a design, by :func:`optimize.evaluate.objective_value`."""
        act = self.space.actuation(half_range, alignment_values)
        return tuple(objective_value(o, self.arm, self.data, act) for o in self.terms)

    def constraint_problem(self) -> DesignProblem:
        """The problem of the constraint alone (its own optimum: the end b of a Pareto front)."""
        if self.constraint is None:
            raise ValueDomainError("this design problem has no constraint objective")
        return replace(self, objective=self.constraint, constraint=None, cache={})

    @cached_property
    def references(self) -> tuple[tuple[float | None, ...], tuple[float | None, ...]]:
        """Each term's value at the start and at the conventional arm with the same total (``None`` where it cannot
        be evaluated: the velocity measure without speed limits, or a start whose force set of a redundant arm is
        empty at a posture, which the space's other designs need not share)."""
        conv = self.space.conventional()
        start_terms: list[float | None] = []
        conv_terms: list[float | None] = []
        for o in self.terms:
            oc = o.with_c_comp(self.conventional_c_comp) if self.conventional_c_comp is not None else o
            for design, terms, what in ((self.space.start, start_terms, "start"), (conv, conv_terms, "conventional")):
                try:
                    terms.append(objective_value(oc if what == "conventional" else o, self.arm, self.data, design))
                except DesignError as e:
                    log.info("%s design not evaluated for %s: %s", what, o.label, e)
                    terms.append(None)
        return tuple(start_terms), tuple(conv_terms)


#: The largest count of starts (or Pareto points) accepted: each costs a solve.
MAX_COUNT = 100_000


def check_options(starts, seed, max_iter=None, tol=None) -> None:
    """One-line errors for run options that are not a positive number (of starts, iterations, tolerance): an
    :class:`ArgumentTypeError` for a wrong type, a :class:`ValueDomainError` for a value out of range."""
    _count(starts, "starts", "an integer >= 1", 1, MAX_COUNT, f" (at most {MAX_COUNT})")
    _count(seed, "seed", "an integer", 0, 2**63 - 1, " (in [0, 2**63))")
    if max_iter is not None:
        _count(max_iter, "max_iter", "a positive integer", 1, 2**31 - 1, " (at most 2**31 - 1)")
    if tol is not None:
        if isinstance(tol, (bool, np.bool_)) or not isinstance(tol, (int, float, np.integer, np.floating)):
            raise ArgumentTypeError(f"tol must be a positive number, got {type(tol).__name__} {short_repr(tol)}")
        if not 0 < tol < 1:  # also NaN, infinities and integers too large for a float
            raise ValueDomainError(f"tol must be a positive number below 1, got {short_repr(tol)}")


def _count(value, name: str, what: str, lo: int, hi: int, note: str) -> None:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ArgumentTypeError(f"{name} must be {what}{note}, got {type(value).__name__} {short_repr(value)}")
    if not lo <= value <= hi:
        raise ValueDomainError(f"{name} must be {what}{note}, got {short_repr(value)}")


def _check_objective(objective, arm: Arm, space: DesignSpace, n_postures: int) -> None:
    for o in objective_terms(objective):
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
        return o if o.weights is None else replace(o, weights=o.weights[keep])

    if isinstance(objective, CombinedObjective):
        return CombinedObjective(tuple((one(o), w) for o, w in objective.terms))
    return one(objective)


def design_problem(arm: Arm, space: DesignSpace, postures, objective, *, constraint: Objective | None = None,
                   starts: int = 16, seed: int = 0, max_iter: int | None = None, tol: float | None = None,
                   singular: str = "raise", singular_threshold: float = SINGULAR_CONDITION,
                   conventional_c_comp: float | None = 1.0) -> DesignProblem:
    """Validate everything and build the :class:`DesignProblem` (the posture data computed once).

    Raises a one-line error, before any solver runs, for run options out of range, a design space that does not fit
    the arm, objectives that do not fit the postures, and singular postures (unless ``singular="skip"``: they are
    dropped and their indices kept in ``skipped``).
    """
    check_options(starts, seed, max_iter, tol)
    if not isinstance(arm, Arm):
        raise ValueDomainError(f"arm must be an Arm, got {type(arm).__name__}")
    if not isinstance(space, DesignSpace):
        raise ValueDomainError(f"space must be a DesignSpace, got {type(space).__name__}")
    if space.n_joints != arm.n_joints:
        raise ShapeError(f"the design space's alignment must have {arm.n_joints} rows (one per joint of the arm), "
                         f"got {space.n_joints}")
    data = (postures if isinstance(postures, PostureData)
            else arm.posture_data(as_postures(postures, arm.n_joints, "postures")[0]))
    objectives = [objective] + ([constraint] if constraint is not None else [])
    for obj in objectives:
        _check_objective(obj, arm, space, data.n_postures)
    kept, keep, skipped = check_singular(data, singular, singular_threshold)
    if skipped.size:
        log.info("skipping %d singular postures: %s", skipped.size, skipped.tolist())
        objectives = [_restrict(o, keep) for o in objectives]
    return DesignProblem(arm, space, kept, skipped, objectives[0], objectives[1] if constraint is not None else None,
                         conventional_c_comp, None if max_iter is None else int(max_iter),
                         None if tol is None else float(tol), int(starts), int(seed))
