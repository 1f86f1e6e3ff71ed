"""Random design spaces for tests of the design set's geometry (greedy vertex, projection): 2-5 actuators on two
joints, positive budget weights, some lower and upper bounds, sometimes a tie; random split problems and the fast
path's objectives for the back-end cross-checks."""

from __future__ import annotations

import numpy as np

from manipulability import Actuation, PlanarArm
from manipulability.paper import PAPER_C_COMP
from optimize import fast_convex as fc
from optimize.objectives import Objective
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


def random_q(rng, n, N):
    """N random postures of an n-link arm away from the elbow singularities."""
    return np.column_stack([rng.uniform(-1.0, 1.0, N)] + [rng.uniform(0.4, 2.6, N) for _ in range(n - 1)])


def fast_objectives(arm, data):
    """Objectives of the fast convex path for this arm (ellipsoid and polytope w_m, support; three aggregates)."""
    out = []
    for measure in ("MFE", "DME", "IME"):
        mp = 0.5 if measure == "IME" else None
        for agg in ("mean", "min", "geomean"):
            out.append(Objective(measure, "w_m", "ellipsoid", agg, c_comp=PAPER_C_COMP, payload_mass=mp))
            out.append(Objective(measure, "w_m", "polytope", agg, payload_mass=mp))
        out.append(Objective(measure, "support", "polytope", "mean", payload_mass=mp,
                             direction=np.ones(arm.task_dim)))
    return [o for o in out if fc.fast_support(DesignSpace(Actuation(np.eye(arm.n_joints), np.ones(arm.n_joints)),
                                                          budget=1.0), o, data) is None]


def random_split_problem(rng):
    """A random split problem: 2- or 3-link planar arm (gravity or not), mono- plus random multi-articular
    actuators, optional weights, bounds and ties."""
    n = int(rng.integers(2, 4))
    gravity = 9.81 if n == 2 and rng.random() < 0.4 else 0.0
    arm = PlanarArm(list(rng.uniform(0.5, 1.2, n)), list(rng.uniform(0.3, 1.5, n)), gravity=gravity)
    extra = int(rng.integers(1, 3))
    A = np.c_[np.eye(n), rng.uniform(-1.0, 1.0, (n, extra))]
    m = A.shape[1]
    r0 = rng.uniform(0.5, 1.5, m) * (30.0 if gravity else 1.0)  # limits that hold the arm against gravity
    budget = float(r0.sum())
    kw = {}
    if rng.random() < 0.3 and m >= 4:
        r0[1] = r0[0]
        kw["ties"] = [(0, 1)]
    if rng.random() < 0.4:
        kw["limit_bounds"] = (np.zeros(m), np.where(rng.random(m) < 0.5, r0 * rng.uniform(1.05, 1.6, m), np.inf))
    if rng.random() < 0.3:
        kw["budget_weights"] = rng.uniform(0.7, 1.5, m)
        budget = float(kw["budget_weights"] @ r0)
    space = DesignSpace(Actuation(A, r0), budget=budget, **kw)
    data = arm.posture_data(random_q(rng, n, int(rng.integers(5, 30))))
    return arm, space, data
