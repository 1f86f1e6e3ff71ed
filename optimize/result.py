"""What an optimisation returns: the design, its value against the start and the conventional arm, and how sure the
answer is (the :class:`~optimize.solution.Certificate`, defined with the solvers' :class:`~optimize.solution.Solution`
and re-exported here)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from manipulability.actuation import Actuation

from .evaluate import DesignEvaluation
from .solution import OPTIMAL, Certificate

__all__ = ["Certificate", "AtBound", "at_bounds", "DesignResult", "FailedPoint", "ParetoFront", "TopologyComparison"]

#: A design variable within this fraction of its scale of a bound is "at" it (:func:`at_bounds`): the scale is the
#: total output for a limit, ``max(1, |low|, |high|)`` for an alignment coefficient. Interior-point solvers stop a
#: hair inside a bound (IPOPT: ~1e-9 relative; an ellipsoid term keeps half-ranges above 1e-6 of the total output).
AT_BOUND_RTOL = 1e-5


@dataclass(frozen=True)
class AtBound:
    """One design variable of a result that sits on a bound of its design space.

    Attributes
    ----------
    variable : ``"limit"`` (an actuator's half-range) or ``"alignment"`` (a free alignment coefficient).
    actuator : the actuator's name.
    joint : the alignment row (joint index) of a coefficient, ``None`` for a limit; ``joint_name`` its name (the arm's
        ``joint_names``, or ``"joint <i>"`` where the arm was not known).
    side : ``"lower"`` or ``"upper"``, or ``"fixed"`` for a limit the space pins (equal bounds: no bounds of its own).
    value : the variable's value; ``bound`` the bound it sits on.

    ``str()`` reads as a sentence: ``"biarticular joint2 coefficient at its upper bound 1.4"``, ``"elbow limit at
    its lower bound 0"``.
    """

    variable: str
    actuator: str
    joint: int | None
    joint_name: str | None
    side: str
    value: float
    bound: float

    def __str__(self) -> str:
        what = "limit" if self.variable == "limit" else f"{self.joint_name} coefficient"
        return f"{self.actuator} {what} at its {self.side} bound {self.bound:.6g}"


def at_bounds(space, half_range, alignment_values, joint_names=None) -> tuple[AtBound, ...]:
    r"""The design variables of a design that sit on a bound of ``space`` (within :data:`AT_BOUND_RTOL`).

    .. math::
        |r_j - r_j^{lo|hi}| \le \delta\,b,\qquad |a_{ij} - a_{ij}^{lo|hi}| \le \delta\max(1, |a^{lo}|, |a^{hi}|)

    Limits count only where they are free (a design space with a budget); an upper bound of ``inf`` is never reached.
    A limit at its lower bound 0 is an actuator the optimum switches off; a limit whose bounds are equal (pinned: no
    bounds of its own) is on side ``"fixed"``.

    Parameters
    ----------
    space : the :class:`~optimize.design_space.DesignSpace`.
    half_range : (m,) half-ranges; ``alignment_values`` (n_free,) the free coefficients.
    joint_names : optional names of the joints (alignment rows), e.g. ``arm.joint_names``.

    Returns
    -------
    tuple of :class:`AtBound`, limits first (in actuator order), then coefficients (in ``space.free_alignment``
    order).
    """
    names, out = space.start.names, []

    def joint_name(i: int) -> str:
        return joint_names[i] if joint_names is not None and i < len(joint_names) else f"joint {i}"

    if space.limits_free:
        r, tol = np.asarray(half_range, dtype=float), AT_BOUND_RTOL * float(space.total)
        for j in range(space.n_actuators):
            if space.lower[j] == space.upper[j]:  # pinned: no bounds of its own, not a design variable to widen
                out.append(AtBound("limit", names[j], None, None, "fixed", float(r[j]), float(space.lower[j])))
                continue
            for side, bound in (("lower", space.lower[j]), ("upper", space.upper[j])):
                if np.isfinite(bound) and abs(r[j] - bound) <= tol:
                    out.append(AtBound("limit", names[j], None, None, side, float(r[j]), float(bound)))
                    break
    a = np.asarray(alignment_values, dtype=float).reshape(-1)
    for e, v in zip(space.free_alignment, a):
        tol = AT_BOUND_RTOL * max(1.0, abs(e.low), abs(e.high))
        for side, bound in (("lower", e.low), ("upper", e.high)):
            if abs(v - bound) <= tol:
                out.append(AtBound("alignment", names[e.actuator], e.joint, joint_name(e.joint), side, float(v),
                                   float(bound)))
                break
    return tuple(out)


@dataclass(frozen=True, eq=False)
class DesignResult:
    r"""The optimum of one design problem.

    Attributes
    ----------
    actuation : the optimal design.
    value : the objective at the optimum, evaluated by :mod:`optimize.evaluate` (for a combined objective
        :math:`\sum\lambda_i\log(f_i/f_i(start))`), or by the closed forms of :mod:`optimize.fast_convex` when
        that path solved it (tests hold the two equal to 1e-12).
    solver_value : the same as the back end computed it (agrees with ``value`` to the solver tolerance); for the
        fast convex path its certified upper bound on the optimum.
    start_value : the objective of ``space.start``; ``conventional_value`` of the conventional arm (A = I, equal
        split of the same total, ``conventional_c_comp``), ``None`` where it cannot be evaluated (e.g. velocity
        without speed limits).
    improvement_over_start, improvement_over_conventional : value ratios (``exp`` of differences for a combined
        objective); ``None`` where undefined.
    evaluation : every index of the optimum under every measure and representation (what it gains and loses).
    half_range, alignment_values : the design variables at the optimum.
    solver : ``"CLARABEL"`` (cvxpy formulation), ``"NEWTON"`` or ``"CUTTING-PLANE/CLARABEL"`` (the fast convex
        path, :mod:`optimize.fast_convex`) or ``"IPOPT"``; ``status`` its status; ``iterations`` its iteration count
        (summed over starts); ``solve_time`` wall time [s] of building and solving; ``certificate`` see
        :class:`Certificate`.
    n_postures : postures used; ``skipped_postures`` indices (into the given postures) dropped as singular.
    objective, space : what was optimised.
    at_bounds : the design variables of the optimum that sit on a bound of ``space`` (:func:`at_bounds`: limits on
        their limit bounds, free alignment coefficients on theirs), each an :class:`AtBound` that prints as a
        sentence; empty where none does. A bound that binds says where the design space, not the objective, decided
        the optimum: widening it may pay.
    """

    actuation: Actuation
    value: float
    solver_value: float
    start_value: float
    conventional_value: float | None
    improvement_over_start: float | None
    improvement_over_conventional: float | None
    evaluation: DesignEvaluation | None
    half_range: np.ndarray
    alignment_values: np.ndarray
    solver: str
    status: str
    iterations: int
    solve_time: float
    certificate: Certificate
    n_postures: int
    skipped_postures: tuple[int, ...]
    objective: object = field(repr=False)
    space: object = field(repr=False)
    at_bounds: tuple[AtBound, ...] = ()

    def is_optimal(self) -> bool:
        """Whether the solver reported success."""
        return self.status in OPTIMAL

    def __repr__(self) -> str:
        return (f"DesignResult(value={self.value:.6g}, start={self.start_value:.6g}, "
                f"half_range={np.round(self.half_range, 6).tolist()}, solver={self.solver}, "
                f"certificate={self.certificate})")


@dataclass(frozen=True)
class FailedPoint:
    """A point of a Pareto front that did not solve (the front keeps the others).

    Attributes
    ----------
    index : its place among the ``n`` requested points (0 is the end maximising a alone, ``n - 1`` the last bound),
        the index into :attr:`ParetoFront.all_epsilons`.
    epsilon : its lower bound on objective b.
    reason : the solver's message (one line), e.g.
        ``"IPOPT failed from all 4 starts: ['Infeasible_Problem_Detected']"``.
    statuses : the solver's status of each start that failed (or the one status of a convex back end).
    hint : what to try (more starts, more iterations or a looser tolerance, wider coefficient bounds, fewer points).
    """

    index: int
    epsilon: float
    reason: str
    statuses: tuple[str, ...]
    hint: str

    def __str__(self) -> str:
        return f"point {self.index + 1} (bound {self.epsilon:.6g}) failed: {self.reason} (hint: {self.hint})"


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """An epsilon-constraint Pareto front of two objectives (both maximised), with the points that did not solve.

    Attributes
    ----------
    values_a, values_b : (p,) the objectives of each solved front point (evaluated); ``values_a`` non-increasing and
        ``values_b`` non-decreasing along the front (to the solver's tolerance: a local solver's front may hold a
        point that a better local optimum would dominate).
    epsilons : (p,) the lower bound on objective b each solved point was solved for (point 0, the end maximising a
        alone, has ``f_b`` of that end), so ``values_b >= epsilons`` to the solver tolerance.
    points : the :class:`DesignResult` of each solved point (point 0 maximises a alone, the last requested one
        maximises a among the designs within 1e-7 relative of b's optimum: its bound keeps that margin so that it
        stays feasible within the solver's tolerance; ``optimum_b`` is b's optimum itself). ``values_a``,
        ``values_b``, ``epsilons``, ``points`` and ``indices`` have one entry per solved point, in the same order.
    optimum_a, optimum_b : the single-objective optima of a and b (the ends; when either fails there is no front and
        :func:`~optimize.api.pareto_front` raises).
    objective_a, objective_b : the objectives.
    all_epsilons : (n,) the bounds of all ``n`` requested points, solved or not; ``indices`` (p,) the place of each
        solved point among them (``all_epsilons[indices] == epsilons``).
    failed : a :class:`FailedPoint` for each requested point that did not solve (empty when all did), in order.
    """

    values_a: np.ndarray
    values_b: np.ndarray
    epsilons: np.ndarray
    points: tuple[DesignResult, ...]
    optimum_a: DesignResult
    optimum_b: DesignResult
    objective_a: object = field(repr=False)
    objective_b: object = field(repr=False)
    all_epsilons: np.ndarray = field(default_factory=lambda: np.zeros(0))
    indices: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    failed: tuple[FailedPoint, ...] = ()

    @property
    def values(self) -> np.ndarray:
        """(p, 2) front values ``[f_a, f_b]`` of the solved points."""
        return np.column_stack([self.values_a, self.values_b])

    @property
    def n_requested(self) -> int:
        """The number of points asked for (solved and failed)."""
        return int(self.all_epsilons.size) or len(self.points)

    @property
    def complete(self) -> bool:
        """Whether every requested point solved."""
        return not self.failed

    @property
    def designs(self) -> tuple[Actuation, ...]:
        """The design of each solved point."""
        return tuple(p.actuation for p in self.points)

    @property
    def half_ranges(self) -> np.ndarray:
        """(p, m) half-ranges of the solved points."""
        return np.array([p.half_range for p in self.points])

    @property
    def alignment_values(self) -> np.ndarray:
        """(p, n_free) free alignment values of the solved points."""
        return np.array([p.alignment_values for p in self.points])

    @property
    def at_bounds(self) -> tuple[tuple[AtBound, ...], ...]:
        """Per solved point, its design variables on a bound (:attr:`DesignResult.at_bounds`)."""
        return tuple(p.at_bounds for p in self.points)


@dataclass(frozen=True, eq=False)
class TopologyComparison:
    """Candidate actuator sets, each optimised under the same budget, ranked best first.

    Attributes
    ----------
    ranking : candidate names, best first.
    values : mapping name -> optimal objective value.
    results : the :class:`DesignResult` of each candidate, in the order given.
    objective : the objective.
    by_name : mapping name -> :class:`DesignResult`.
    """

    ranking: tuple[str, ...]
    values: dict
    results: tuple
    objective: object = field(repr=False)
    by_name: dict = field(default_factory=dict, repr=False)
