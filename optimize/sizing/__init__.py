"""Sizing for requirements: the smallest (cheapest) actuator limits with which an arm meets required task sets and
trajectories, with the distribution of forces among redundant actuators chosen too; exact and certified
(:mod:`optimize.sizing.api`, solved by :mod:`optimize.solvers.sizing_lp`)."""

from .api import compare_sizing, size_actuators, sizing_margin
from .problem import InfeasibleRequirement, SizingProblem, sizing_problem
from .requirements import TaskSetRequirement, TrajectoryRequirement, ball_vertices, box_vertices, hull_inradius
from .result import Binding, Price, SizingComparison, SizingResult

__all__ = [
    "TaskSetRequirement",
    "TrajectoryRequirement",
    "box_vertices",
    "ball_vertices",
    "hull_inradius",
    "size_actuators",
    "compare_sizing",
    "sizing_margin",
    "SizingResult",
    "SizingComparison",
    "SizingProblem",
    "sizing_problem",
    "InfeasibleRequirement",
    "Binding",
    "Price",
]
