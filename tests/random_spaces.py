"""Random design spaces for tests of the design set's geometry (greedy vertex, projection): 2-5 actuators on two
joints, positive budget weights, some lower and upper bounds, sometimes a tie."""

from __future__ import annotations

import numpy as np

from manipulability import Actuation
from optimize.design_space import DesignSpace


def random_space(rng: np.random.Generator, *, budget_jitter: float = 0.0) -> DesignSpace:
    """A design space whose start is feasible; the budget is the start's weighted total times a factor within
    ``1 +- budget_jitter``."""
    m = int(rng.integers(2, 6))
    A = np.c_[np.eye(2), rng.normal(size=(2, m - 2))]
    w = rng.uniform(0.5, 2.0, m)
    hi = np.where(rng.random(m) < 0.5, rng.uniform(0.6, 3.0, m), np.inf)
    lo = np.where(rng.random(m) < 0.3, rng.uniform(0.0, 0.3, m), 0.0)
    r0 = np.clip(rng.uniform(0.3, 1.5, m), lo, hi)
    ties = None
    if m >= 4 and rng.random() < 0.4:
        r0[1] = r0[0] = min(r0[0], hi[0], hi[1])
        ties = [(0, 1)]
    budget = float(w @ r0) * rng.uniform(1.0 - budget_jitter, 1.0 + budget_jitter)
    return DesignSpace(Actuation(A, r0), budget=budget, budget_weights=w, limit_bounds=(lo, hi), ties=ties)
