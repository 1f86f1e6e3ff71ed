"""actdesign's design layer: the indices of :mod:`manipulability` become objectives over sets of postures, and an
optimiser chooses actuator limits and alignment coefficients under a total-output budget.

Pipeline: design space -> objective over postures -> design problem (:mod:`optimize.problem`) -> solver (the
registry of :mod:`optimize.solvers`: convex: a certified fast path in the limits alone, :mod:`optimize.fast_convex`,
and the cvxpy + Clarabel formulations of :mod:`optimize.convex`, both with a gap certificate; nonlinear: CasADi +
IPOPT, multi-start, :mod:`optimize.nlp`; each returns a :class:`~optimize.solution.Solution`) -> design result ->
study report (:mod:`optimize.study`, the ``actdesign`` command in :mod:`optimize.cli`).
"""

from .api import SOLVERS, compare_topologies, optimize_design, pareto_front
from .design_space import AlignmentEntry, DesignSpace
from .evaluate import DesignEvaluation, evaluate_design, objective_value
from .objectives import AGGREGATES, INDICES, REPRESENTATIONS, CombinedObjective, Objective, combine
from .problem import DesignProblem, design_problem
from .result import AtBound, DesignResult, FailedPoint, ParetoFront, TopologyComparison, at_bounds
from .solution import Certificate, Solution

__all__ = [
    "DesignSpace",
    "AlignmentEntry",
    "Objective",
    "CombinedObjective",
    "combine",
    "INDICES",
    "REPRESENTATIONS",
    "AGGREGATES",
    "optimize_design",
    "pareto_front",
    "compare_topologies",
    "SOLVERS",
    "DesignProblem",
    "design_problem",
    "Solution",
    "evaluate_design",
    "objective_value",
    "DesignEvaluation",
    "DesignResult",
    "FailedPoint",
    "AtBound",
    "at_bounds",
    "Certificate",
    "ParetoFront",
    "TopologyComparison",
]
