r"""Minimum-cost actuator limits for a :class:`~optimize.sizing.problem.SizingProblem`: one LP / SOCP with cvxpy +
Clarabel, certified by its duality gap.

.. math::
    \min_{L, V, z}\ c^T L + c_V^T V \quad\text{s.t.}\quad
    C L \ge f + (1 + \sigma)\,d\ \text{(containment rows)},\quad
    u_s \in \text{box}(L),\ \|W^{1/2}u_{\cdot i}\| \le \rho_i L_i\ \text{(force blocks)},\quad
    |A^T\dot q_s| \le V\ \text{(speed blocks)},\quad \sigma = 0,

with one :math:`\sigma_g` per requirement held at zero: its dual is :math:`\partial\,cost/\partial\sigma_g`, the
price of scaling that requirement's demand (:mod:`optimize.sizing.problem`). Convex in every combination except a
torque-speed envelope with sized speed limits (:math:`|u|/L + |s|/V \le 1` with both free is bilinear), which this
solver declines. Everything is vectorised: the problem has a handful of constraint objects whatever the number of
samples, and containment rows do not grow with them at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from manipulability.errors import SolverError

from ..convex import solve_with_clarabel
from ..sizing.problem import SizingProblem
from ..solution import Certificate, Solution

NAME = "sizing_lp"
PROBLEM = SizingProblem

#: Clarabel's tolerances (the problem is scaled so that limits are near 1)
TOL = 1e-10
#: a limit below this fraction of the largest is an interior-point zero (the actuator is not needed)
VANISHED = 1e-8


def supports(problem) -> str | None:
    """Why this solver cannot solve ``problem``, or ``None``."""
    if not isinstance(problem, SizingProblem):
        return "not a sizing problem"
    if problem.envelope and problem.sized_speeds:
        return ("a torque-speed envelope with sized speed limits is bilinear (|u|/L + |s|/V <= 1 with both L and V "
                "free); pin the speed limits with speed_bounds (lower == upper) to make it an LP")
    return None


@dataclass
class _Model:
    """The cvxpy model and the constraint handles whose duals the result reads."""

    problem: cp.Problem
    x: cp.Variable | None
    y: cp.Variable | None
    sigma: cp.Variable
    facet_cons: list
    block_cons: list
    block_forces: list
    speed_cons: list
    floor_con: object | None
    sigma_con: object | None


def build(problem: SizingProblem, *, limits=None, speeds=None) -> _Model:
    r"""The cvxpy model; with ``limits`` (and ``speeds``) given the design is fixed and one shared scale
    :math:`1 + \sigma` of every demand is maximised instead (the margin of :func:`optimize.sizing.api.
    sizing_margin`; containment rows are then left to its closed form)."""
    m, G = problem.n_actuators, len(problem.requirements)
    tau_s, v_s = problem.scale, _speed_scale(problem)
    margin = limits is not None
    x = cp.Constant(np.asarray(limits) / tau_s) if margin else cp.Variable(m, name="limits", nonneg=True)
    y, y_expr = _speed_variable(problem, margin, speeds, v_s)
    sigma = cp.Variable(1 if margin else G, name="scale")

    def sig(g: int):
        return sigma[0] if margin else sigma[g]

    facet_cons = [] if margin else [
        rows.coeff @ x >= (rows.fixed + rows.demand) / tau_s + (rows.demand / tau_s) * sig(rows.requirement)
        for rows in problem.facets]
    block_cons, block_forces = _force_blocks(problem, x, sig)
    speed_cons = _speed_blocks(problem, y_expr, sig, v_s)
    floor_con = None
    if problem.speed_floor is not None and y_expr is not None and not margin:  # data, not demand: no scale moves it
        floor_con = y_expr >= problem.speed_floor / v_s
    cons = facet_cons + [c for grp in block_cons + speed_cons for c in grp]
    if floor_con is not None:
        cons.append(floor_con)
    sigma_con = None
    objective: cp.Minimize | cp.Maximize
    if margin:
        objective = cp.Maximize(sigma[0])
        cons.append(sigma[0] >= -1)
    else:
        sigma_con = sigma == 0
        cons += [sigma_con] + _bounds(x, problem.limit_bounds, tau_s)
        cost = problem.cost @ x
        if y is not None:
            cons += _bounds(y, problem.speed_bounds, v_s)
            cost = cost + (problem.speed_cost * v_s / tau_s) @ y
        objective = cp.Minimize(cost)
    x_var = x if isinstance(x, cp.Variable) else None
    return _Model(cp.Problem(objective, cons), x_var, y, sigma, facet_cons, block_cons, block_forces, speed_cons,
                  floor_con, sigma_con)


def _speed_variable(problem: SizingProblem, margin: bool, speeds, v_s: float):
    """The speed-limit variable (where sized) and the expression the speed constraints read (or ``None``)."""
    if margin:
        v_fixed = speeds if speeds is not None else problem.fixed_speeds
        return None, (None if v_fixed is None else cp.Constant(np.asarray(v_fixed) / v_s))
    if problem.sized_speeds:
        y = cp.Variable(problem.n_actuators, name="speed_limits", nonneg=True)
        return y, y
    return None, (None if problem.fixed_speeds is None else cp.Constant(problem.fixed_speeds / v_s))


def _bounds(var, bounds, scale: float) -> list:
    lo, hi = bounds
    cons = [var >= lo / scale] if np.any(lo > 0) else []
    fin = np.isfinite(hi)
    if np.any(fin):
        cons.append(var[np.flatnonzero(fin)] <= hi[fin] / scale)
    return cons


def _force_blocks(problem: SizingProblem, x, sig) -> tuple[list, list]:
    r"""Box (and RMS) constraints on the explicit forces :math:`u = A^+\tau + N z` of each force block."""
    m, tau_s = problem.n_actuators, problem.scale
    A = problem.alignment
    pinv, null = np.linalg.pinv(A), _null_basis(A)
    block_cons, block_forces = [], []
    for blk in problem.forces:
        S = blk.fixed.shape[0]
        u_demand = blk.demand @ pinv.T / tau_s
        U = (blk.fixed + blk.demand) @ pinv.T / tau_s + u_demand * sig(blk.requirement)
        if null.shape[1]:
            U = U + cp.Variable((S, null.shape[1]), name="null") @ null.T
        xrow = np.ones((S, 1)) @ cp.reshape(x, (1, m), order="C")
        group = [U <= cp.multiply(blk.upper, xrow), U >= cp.multiply(blk.lower, xrow)]
        if blk.rms is not None:
            group.append(cp.norm(cp.multiply(np.sqrt(blk.weights)[:, None], U), 2, axis=0)
                         <= cp.multiply(blk.rms, x))
        block_cons.append(group)
        block_forces.append(U)
    return block_cons, block_forces


def _speed_blocks(problem: SizingProblem, y_expr, sig, v_s: float) -> list:
    r"""Actuator speeds :math:`|A^T\dot q_s| \le V` of the required joint velocities of each speed block."""
    if not problem.speeds:
        return []
    if y_expr is None:
        raise SolverError("speed requirements need speed limits: give the design's speed_limits", status="NoSpeeds",
                          solver=NAME)
    m = problem.n_actuators
    out = []
    for blk in problem.speeds:
        S, n = blk.base.shape
        Qd = blk.base / v_s + ((blk.base / v_s) * sig(blk.requirement) if blk.scalable else 0)
        d = blk.null.shape[2]
        if d:
            Zv = cp.Variable((S, d), name="velocity_null")
            Qd = Qd + cp.reshape(_block_diagonal(blk.null) @ cp.reshape(Zv, (S * d,), order="C"), (S, n), order="C")
        speeds_expr = Qd @ problem.alignment
        yrow = np.ones((S, 1)) @ cp.reshape(y_expr, (1, m), order="C")
        out.append([speeds_expr <= yrow, speeds_expr >= -yrow])
    return out


def solve(problem: SizingProblem, **_) -> Solution:
    """Solve the sizing LP / SOCP: the limits, speed limits and cost, certified by Clarabel's duality gap; the
    extras hold the duals (``facet_duals``, ``block_duals``, ``speed_duals``, ``floor_dual``), the prices
    (``prices``: d cost / d scale per requirement) and the block forces (``block_forces``)."""
    model = build(problem)
    raw, setup = solve_with_clarabel(model.problem, TOL, 400, refine_first=False)
    status = model.problem.status
    if status not in ("optimal", "optimal_inaccurate") or model.x is None or model.x.value is None:
        raise SolverError(f"Clarabel did not solve the sizing problem: status {raw.status} ({status}); the "
                          "requirements may together exceed the limit bounds", status=str(raw.status), solver=NAME)
    tau_s, v_s = problem.scale, _speed_scale(problem)
    L = _snap(np.asarray(model.x.value, dtype=float) * tau_s)
    V = None
    if model.y is not None:
        V = _snap(np.asarray(model.y.value, dtype=float) * v_s)
    elif problem.fixed_speeds is not None:
        V = problem.fixed_speeds.copy()
    cost = float(problem.cost @ L + (0.0 if model.y is None or V is None else problem.speed_cost @ V))
    p, d = float(raw.obj_val), float(raw.obj_val_dual)
    gap = abs(p - d) * tau_s
    cert = Certificate("global", duality_gap=gap, relative_gap=gap / max(abs(cost), 1e-300))
    prices = -_dual(model.sigma_con).reshape(-1) * tau_s  # cvxpy: the value falls by the dual per unit of sigma
    extras = dict(
        limits=L, speed_limits=V,
        facet_duals=[_dual(c) * tau_s for c in model.facet_cons],
        block_duals=[[_dual(c) * tau_s for c in grp] for grp in model.block_cons],
        speed_duals=[[_dual(c) * tau_s for c in grp] for grp in model.speed_cons],
        floor_dual=None if model.floor_con is None else _dual(model.floor_con) * tau_s,
        block_forces=[np.asarray(U.value, dtype=float) * tau_s for U in model.block_forces],
        prices=prices, setup_time=setup, solve_time=float(raw.solve_time))
    half = L * (problem.upper_shape - problem.lower_shape) / 2
    return Solution(half, np.zeros(0), cost, (cost,), "optimal" if status == "optimal" else status, "CLARABEL", NAME,
                    int(raw.iterations), cert, extras)


def _snap(values: np.ndarray) -> np.ndarray:
    """Interior-point values below :data:`VANISHED` of the largest are actuators the optimum removes: exactly 0."""
    v = np.maximum(values, 0.0)
    return np.where(v < VANISHED * max(float(v.max(initial=0.0)), 1e-300), 0.0, v)


def _dual(c) -> np.ndarray:
    v = c.dual_value
    return np.zeros(0) if v is None else np.asarray(v, dtype=float)


def _speed_scale(problem: SizingProblem) -> float:
    vals = [np.max(np.abs(b.base @ problem.alignment)) for b in problem.speeds if b.base.size]
    if problem.speed_floor is not None:
        vals.append(float(np.max(problem.speed_floor)))
    top = max(vals, default=0.0)
    return top if top > 0 else 1.0


def _null_basis(A: np.ndarray) -> np.ndarray:
    """An orthonormal basis (m, m - rank) of the null space of A."""
    _, s, Vt = np.linalg.svd(A)
    r = int(np.sum(s > 1e-12 * s[0]))
    return Vt[r:].T


def _block_diagonal(null: np.ndarray) -> sp.csr_matrix:
    """The sparse block-diagonal matrix of per-sample bases (S, n, d) -> (S n, S d)."""
    S, n, d = null.shape
    rows = (np.arange(S)[:, None, None] * n + np.arange(n)[None, :, None]) + np.zeros((1, 1, d), dtype=int)
    cols = (np.arange(S)[:, None, None] * d + np.arange(d)[None, None, :]) + np.zeros((1, n, 1), dtype=int)
    return sp.csr_matrix((null.ravel(), (rows.ravel(), cols.ravel())), shape=(S * n, S * d))
