"""What an optimisation returns: the design, its value against the start and the conventional arm, and how sure the
answer is (the :class:`~optimize.solution.Certificate`, defined with the solvers' :class:`~optimize.solution.Solution`
and re-exported here)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from manipulability.actuation import Actuation

from .evaluate import DesignEvaluation
from .solution import OPTIMAL, Certificate

__all__ = ["Certificate", "DesignResult", "ParetoFront", "TopologyComparison"]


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
        return self.status in OPTIMAL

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
        """The design of each front point."""
        return tuple(p.actuation for p in self.points)

    @property
    def half_ranges(self) -> np.ndarray:
        """(n, m) half-ranges of the front points."""
        return np.array([p.half_range for p in self.points])

    @property
    def alignment_values(self) -> np.ndarray:
        """(n, n_free) free alignment values of the front points."""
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
