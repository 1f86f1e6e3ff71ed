"""What every solver returns: the design it found, its value, and how sure it is (the certificate)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

__all__ = ["Certificate", "Solution"]


@dataclass(frozen=True)
class Certificate:
    """How sure the optimum is.

    Attributes
    ----------
    kind : ``"global"`` (solved as a convex program: the gap bounds the distance to the optimum) or
        ``"local"`` (multi-start IPOPT: a best local optimum).
    duality_gap : absolute gap between Clarabel's primal and dual objectives, or between the upper bound and the value
        of :mod:`optimize.fast_convex` (``global``); for a ``local`` subset search of :mod:`optimize.unheld` stopped
        with a bound open, that bound less the value (no design of the space does better than value + gap).
    relative_gap : ``duality_gap / max(1, |primal|)`` for Clarabel, ``duality_gap / |value|`` for the fast path.
    starts : number of IPOPT starts (``local`` only); ``starts_at_best`` how many successful starts reached the best
        value to 1e-6 relative; ``failed_starts`` the statuses of the starts that did not succeed.

    note : how the certificate was reached where it is not the solver's own: a mean of exact-set ``w_m`` over
        postures some designs cannot hold, certified by a subset search or not (:mod:`optimize.unheld`).
    ``str(certificate)`` reads as a sentence: ``"global (optimality gap 1.2e-11)"`` or ``"local (5 of 8 starts
    reached the best value)"``; test the kind with ``certificate.kind == "global"``.
    """

    kind: str
    duality_gap: float | None = None
    relative_gap: float | None = None
    starts: int | None = None
    starts_at_best: int | None = None
    failed_starts: tuple[str, ...] = ()
    #: how the certificate was reached where it is not the solver's own (:mod:`optimize.unheld`), else ""
    note: str = field(default="", metadata={"omit_if_empty": True})

    def __str__(self) -> str:
        if self.kind == "global":
            return f"global (optimality gap {self.duality_gap:.2e}" + (f"; {self.note})" if self.note else ")")
        if self.note:
            return f"local ({self.note})" if not self.starts else \
                f"local ({self.starts_at_best} of {self.starts} starts reached the best value; {self.note})"
        return f"local ({self.starts_at_best} of {self.starts} starts reached the best value)"


#: solver statuses that mean success (the fast path's, cvxpy's and IPOPT's)
OPTIMAL = ("optimal", "Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True, eq=False)
class Solution:
    """One solver's answer to a :class:`~optimize.problem.DesignProblem`.

    Attributes
    ----------
    half_range, alignment_values : the design variables found, (m,) and (n_free,).
    value : the back end's own objective there (for the fast path its certified upper bound on the optimum).
    term_values : each objective term's value at the design, evaluated by :mod:`optimize.evaluate` or by closed forms
        proven equal to it (what the design result reports).
    status : the solver's status; ``solver`` the name reported in results (``"NEWTON"``, ``"CUTTING-PLANE/CLARABEL"``,
        ``"CLARABEL"``, ``"IPOPT"``); ``backend`` the registry name of the module that solved it
        (:mod:`optimize.solvers`).
    iterations : Newton steps, master LPs or interior-point iterations (summed over starts).
    certificate : see :class:`Certificate`.
    extras : back-end specifics: ``primal_objective``, ``dual_objective`` (Clarabel), ``subset`` and ``rounds``
        (worst case by constraint generation), ``starts`` (IPOPT's runs), ``lower_bound`` (the fast path's value at the
        design) and ``references`` (the start's and the conventional arm's term values, where the fast path computed
        them by its closed forms).
    """

    half_range: np.ndarray
    alignment_values: np.ndarray
    value: float
    term_values: tuple[float, ...]
    status: str
    solver: str
    backend: str
    iterations: int
    certificate: Certificate
    extras: Mapping = field(default_factory=dict)

    def is_optimal(self) -> bool:
        """Whether the solver reported success."""
        return self.status in OPTIMAL
