"""A reference optimum of any design problem by brute force, independent of the optimiser: the objective on a grid
of the budget simplex (the library's own evaluation of each design), then Nelder-Mead from the best point; and the
MVIE-volume objective through manipulability.inscribed (used by the convex, NLP and Pareto tests)."""

from __future__ import annotations

import functools
import hashlib
import itertools
import pickle
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from manipulability.errors import DesignError
from optimize.evaluate import objective_value
from optimize.objectives import Objective


class _MVIEObjective:
    """The MVIE-volume objective evaluated with manipulability.inscribed (one compiled problem per facet count,
    re-solved with Parameters), so a grid and a local search stay cheap. Same numbers as
    ``objective_value(Objective(measure, "w_v", "mvie", aggregate), ...)`` (checked at the optimum)."""

    def __init__(self, measure, aggregate):
        self.objective = Objective(measure, "w_v", "mvie", aggregate)
        self.cache = {}

    def __call__(self, arm, data, act):
        from manipulability.inscribed import build_mvie_problem, solve_mvie
        from manipulability.polytopes import polytopes_from_data

        batch = polytopes_from_data(data, act, self.objective.measure)
        vals = []
        for p in batch:
            H = p.halfspaces
            p0 = p.vertices.mean(axis=0)
            sc = float(np.max(np.linalg.norm(p.vertices - p0, axis=1)))
            Hs = np.column_stack([H[:, :-1], (H[:, -1] - H[:, :-1] @ p0) / sc])
            key = H.shape
            if key not in self.cache:
                self.cache[key] = build_mvie_problem(*key[:1], H.shape[1] - 1)
            B, _ = solve_mvie(self.cache[key], Hs)
            vals.append(np.linalg.det(B) * sc ** (H.shape[1] - 1))
        return self.objective.aggregate_values(np.array(vals))


def _uses_ellipsoid(obj) -> bool:
    if isinstance(obj, _MVIEObjective):
        return False
    terms = obj.objectives if hasattr(obj, "objectives") else (obj,)
    return any(o.representation == "ellipsoid" for o in terms)


def _value(obj, arm, data, space, y):
    """Objective at group half-ranges y (design invalid or set empty -> -inf).

    The paper's ellipsoid of a design with a vanished actuator is that of a different arm (its A^+ drops the column,
    with the same c_comp), not the limit of shrinking the actuator, so ellipsoid objectives are compared on the open
    simplex (every half-range > 0), where the optimiser works."""
    if np.any(y < 0) or (_uses_ellipsoid(obj) and np.any(y <= 0)):
        return -np.inf
    r = np.asarray(y)[space._group_of]
    try:
        act = space.actuation(r)
        if isinstance(obj, _MVIEObjective):
            return obj(arm, data, act)
        if obj.__class__.__name__ == "CombinedObjective":
            ref = [objective_value(o, arm, data, space.start) for o in obj.objectives]
            return objective_value(obj, arm, data, act, reference=ref)
        v = objective_value(obj, arm, data, act)
    except (DesignError, ValueError, FloatingPointError, RuntimeError):  # RuntimeError: qhull on a near-flat set
        return -np.inf
    return v if np.isfinite(v) else -np.inf


#: references already computed in this process, by the digest of their inputs: the tests of one problem on several
#: solvers share one (conftest.py puts them on one xdist worker)
_REFERENCES: dict[str, tuple] = {}


def grid_then_refine(obj, arm, data, space, steps, restarts=4, maxiter=4000):
    """Best value over a grid of the (group) simplex sum W_g y_g = budget, and Nelder-Mead from the best point (the
    same inputs give the reference computed before, not a second computation)."""
    key = hashlib.sha256(pickle.dumps((_state(obj), _state(space), data, steps, restarts, maxiter))).hexdigest()
    if key not in _REFERENCES:
        _REFERENCES[key] = _grid_then_refine(obj, arm, data, space, steps, restarts, maxiter)
    vals, best = _REFERENCES[key]
    return vals.copy(), best


def _state(obj):
    """What an object is, without what it cached (a solver may have computed a cached property, another not)."""
    if not hasattr(obj, "__dict__"):
        return obj
    return type(obj).__name__, {k: v for k, v in vars(obj).items()
                                if not isinstance(getattr(type(obj), k, None), functools.cached_property)}


def _grid_then_refine(obj, arm, data, space, steps, restarts, maxiter):
    W = np.array([space.budget_weights[list(g)].sum() for g in space.groups])
    G = len(W)
    vals, pts = [], []
    for c in itertools.product(range(steps + 1), repeat=G - 1):
        if sum(c) > steps:
            continue
        frac = np.array(list(c) + [steps - sum(c)]) / steps
        y = space.budget * frac / W
        pts.append(y)
        vals.append(_value(obj, arm, data, space, y))
    vals = np.array(vals)
    y0 = pts[int(np.argmax(vals))]

    def f(z):  # free coordinates: the first G-1 groups; the last closes the budget
        y = np.append(z, (space.budget - W[:-1] @ z) / W[-1])
        v = _value(obj, arm, data, space, y)
        return -v if np.isfinite(v) else 1e9

    z = y0[:-1]
    best = -f(z)
    step = space.budget / steps / W.max()
    for _ in range(restarts):  # restarts shake Nelder-Mead off kinks of min-aggregates
        simplex = np.vstack([z] + [z + step * e for e in np.eye(G - 1)])
        res = minimize(f, z, method="Nelder-Mead",
                       options=dict(xatol=1e-11, fatol=1e-13, maxiter=maxiter, initial_simplex=simplex))
        if -res.fun >= best:
            best, z = -res.fun, res.x
        step *= 0.1
    return vals, best


ARM3_URDF = Path(__file__).resolve().parents[1] / "configs" / "urdf" / "arm3.urdf"


def spatial_postures(n_joints, seed=0):
    rng = np.random.default_rng(seed)
    cols = [rng.uniform(-1, 1, 6), rng.uniform(-0.5, 1.2, 6), rng.uniform(0.4, 2.2, 6), rng.uniform(-2, 2, 6)]
    return np.column_stack(cols[:n_joints])
