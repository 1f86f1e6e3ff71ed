"""What an optimisation returns: the design, its value against the start and the conventional arm, and how sure the
answer is (the certificate)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from manipulability.actuation import Actuation

from .evaluate import DesignEvaluation

__all__ = ["Certificate", "DesignResult", "ParetoFront", "TopologyComparison"]


@dataclass(frozen=True)
class Certificate:
    """How sure the optimum is.

    Attributes
    ----------
    kind : ``"global"`` (solved as a convex program: the gap bounds the distance to the optimum) or
        ``"local"`` (multi-start IPOPT: a best local optimum).
    duality_gap : absolute gap between Clarabel's primal and dual objectives, or between the upper bound and the value
        of :mod:`optimize.fast_convex` (``global`` only).
    relative_gap : ``duality_gap / max(1, |primal|)`` for Clarabel, ``duality_gap / |value|`` for the fast path.
    starts : number of IPOPT starts (``local`` only); ``starts_at_best`` how many successful starts reached the best
        value to 1e-6 relative; ``failed_starts`` the statuses of the starts that did not succeed.

    ``str(certificate)`` is its kind, so ``certificate == "global"`` style checks read naturally via ``.kind``.
    """

    kind: str
    duality_gap: float | None = None
    relative_gap: float | None = None
    starts: int | None = None
    starts_at_best: int | None = None
    failed_starts: tuple[str, ...] = ()

    def __str__(self) -> str:
        if self.kind == "global":
            return f"global (optimality gap {self.duality_gap:.2e})"
        return f"local ({self.starts_at_best} of {self.starts} starts reached the best value)"


@dataclass(frozen=True, eq=False)
class DesignResult:
    """The optimum of one design problem.

    Attributes
    ----------
    actuation : the optimal design.
    value : the objective at the optimum, evaluated by :mod:`optimize.evaluate` (for a combined objective
        :math:`\\sum\\lambda_i\\log(f_i/f_i(start))`), or by the closed forms of :mod:`optimize.fast_convex` when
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
        (summed over starts); ``solve_time`` wall time [s] of building and solving; ``certificate`` see :class:`Certificate`.
    n_postures : postures used; ``skipped_postures`` indices (into the given postures) dropped as singular.
    objective, space : what was optimised.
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

    def is_optimal(self) -> bool:
        """Whether the solver reported success."""
        return self.status in ("optimal", "Solve_Succeeded", "Solved_To_Acceptable_Level")

    def __repr__(self) -> str:
        return (f"DesignResult(value={self.value:.6g}, start={self.start_value:.6g}, "
                f"half_range={np.round(self.half_range, 6).tolist()}, solver={self.solver}, "
                f"certificate={self.certificate})")


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """An epsilon-constraint Pareto front of two objectives (both maximised).

    Attributes
    ----------
    values_a, values_b : (n,) the objectives of each front point (evaluated); ``values_a`` non-increasing and
        ``values_b`` non-decreasing along the front.
    epsilons : (n,) the lower bounds on objective b used for each point.
    points : the :class:`DesignResult` of each point (point 0 maximises a alone, the last one maximises a among the
        maximisers of b).
    optimum_a, optimum_b : the single-objective optima of a and b.
    objective_a, objective_b : the objectives.
    """

    values_a: np.ndarray
    values_b: np.ndarray
    epsilons: np.ndarray
    points: tuple[DesignResult, ...]
    optimum_a: DesignResult
    optimum_b: DesignResult
    objective_a: object = field(repr=False)
    objective_b: object = field(repr=False)

    @property
    def values(self) -> np.ndarray:
        """(n, 2) front values ``[f_a, f_b]``."""
        return np.column_stack([self.values_a, self.values_b])

    @property
    def designs(self) -> tuple[Actuation, ...]:
        return tuple(p.actuation for p in self.points)

    @property
    def half_ranges(self) -> np.ndarray:
        return np.array([p.half_range for p in self.points])

    @property
    def alignment_values(self) -> np.ndarray:
        return np.array([p.alignment_values for p in self.points])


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
