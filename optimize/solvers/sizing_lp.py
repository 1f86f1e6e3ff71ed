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
samples, and containment rows do not grow with them at all. An RMS-rated trajectory is solved by exact constraint
generation (:func:`_solve_rounds`): its box only at a working set of samples, the other samples in the RMS cones
through a small factor of their forces (:class:`_CompressedBlock`), samples whose forces break the box added until
none do, so the conic model stays small however long the trajectory (10,000 samples of a 9-actuator arm: 0.1 s
instead of 9 s for the model with the box at every sample; same optimum).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from manipulability.errors import SolverError

from ..convex import solve_with_clarabel
from ..sizing.problem import InfeasibleRequirement, SizingProblem
from ..solution import Certificate, Solution

NAME = "sizing_lp"
PROBLEM = SizingProblem

#: Clarabel's tolerances (the problem is scaled so that limits are near 1)
TOL = 1e-8
#: tolerances of the compressed rounds (:func:`_solve_rounds`): their problems are small, and a limit of 1e-3 of
#: the largest still meets its rows to 1e-7 of itself
TIGHT = 1e-9
#: a limit below this fraction of the largest is an interior-point zero (the actuator is not needed)
VANISHED = 1e-8
#: the largest relative growth of the limits that closes the interior point's shortfall (:func:`_cover`)
MAX_COVER = 1e-5
#: a force block of at least this many samples keeps its box only at a working set of them (:func:`_solve_rounds`)
COMPRESS_MIN = 2
#: the most samples a round adds per actuator (the worst that break its box)
ADD_PER_ROUND = 500
#: rounds of added samples before the full model is solved instead
MAX_ROUNDS = 12
#: a working set above this fraction of its block's samples gives way to the full block (box at every sample)
CROWDED = 0.5
#: a break of the box by more than this fraction of the limit adds the sample to the working set (smaller ones are
#: the solver's tolerance, closed by :func:`_cover`)
BROKEN = 1e-9



def supports(problem) -> str | None:
    """Why this solver cannot solve ``problem``, or ``None``."""
    if not isinstance(problem, SizingProblem):
        return "not a sizing problem"
    if problem.envelope and problem.sized_speeds:
        return ("a torque-speed envelope with sized speed limits is bilinear (|u|/L + |s|/V <= 1 with both L and V "
                "free): sizing_ipopt solves it from exact LP starts (a local optimum); pin the speed limits with "
                "speed_bounds (lower == upper) to make it an LP")
    return None


@dataclass
class _Model:
    """The cvxpy model and the constraint handles whose duals the result reads."""

    problem: cp.Problem
    x: cp.Variable | None
    y: cp.Variable | None
    sigma: cp.Variable
    facet_cons: list
    blocks: list
    speed_cons: list
    floor_con: object | None
    sigma_con: object | None


def build(problem: SizingProblem, *, limits=None, speeds=None, working: dict | None = None) -> _Model:
    r"""The cvxpy model; with ``limits`` (and ``speeds``) given the design is fixed and one shared scale
    :math:`1 + \sigma` of every demand is maximised instead (the margin of :func:`optimize.sizing.api.
    sizing_margin`; containment rows are then left to its closed form). ``working`` maps the index of a force
    block to the samples where its box is kept (:class:`_CompressedBlock`; the others keep it at every sample)."""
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
    blocks = _force_blocks(problem, x, sig, margin, working or {})
    speed_cons = _speed_blocks(problem, y_expr, sig, v_s)
    floor_con = None
    if problem.speed_floor is not None and y_expr is not None and not margin:  # data, not demand: no scale moves it
        floor_con = y_expr >= problem.speed_floor / v_s
    cons = facet_cons + [c for b in blocks for c in b.constraints] + [c for grp in speed_cons for c in grp]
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
    return _Model(cp.Problem(objective, cons), x_var, y, sigma, facet_cons, blocks, speed_cons, floor_con, sigma_con)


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


class _BlockModel:
    r"""One force block in the model: the actuators the null space of ``A`` moves ("free") get forces
    :math:`u = A^+\tau + N z` with the box at every sample and their RMS as a cone; the others are determined by the
    torques (their null-space rows vanish: :math:`u_i = (A^+\tau)_i`), so their box collapses to one row per side
    at the sample that needs most, and their RMS to one linear row (exact at the held scale; the margin keeps the
    cone). Same optimum, a third fewer rows on the issue's 7-joint, 9-actuator arm."""

    def __init__(self, problem: SizingProblem, blk, x, sig, pinv: np.ndarray, null: np.ndarray, margin: bool,
                 ranges):
        tau_s, m = problem.scale, problem.n_actuators
        S = blk.fixed.shape[0]
        self.S, self.m, self.blk = S, m, blk
        per_sample = pinv.ndim == 3  # (S, m, n) and null (S, m, d): moment arms that change with the posture
        if per_sample:
            u_total = np.einsum("smn,sn->sm", pinv, blk.fixed + blk.demand) / tau_s
            u_demand = np.einsum("smn,sn->sm", pinv, blk.demand) / tau_s
            still = np.all(np.abs(null) < 1e-12, axis=(0, 2))
        else:
            u_total = (blk.fixed + blk.demand) @ pinv.T / tau_s
            u_demand = blk.demand @ pinv.T / tau_s
            still = np.all(np.abs(null) < 1e-12, axis=1)
        box_ok = np.all(blk.lower <= 0, axis=0) & np.all(blk.upper >= 0, axis=0)
        self.det = np.flatnonzero(still & box_ok)
        self.free = np.setdiff1d(np.arange(m), self.det)
        self.u_det = u_total[:, self.det]  # at the held scale sigma = 0
        self.sigma = sig(blk.requirement)
        self.constraints: list = []
        self.U: Any = None
        self.rms = None
        self._ranges = ranges  # bases of the range of A^T completing ``null``: (m, r), or one (m, r_s) per sample
        self._rank = ranges.shape[1] if isinstance(ranges, np.ndarray) else max(b.shape[1] for b in ranges)
        if self.free.size:
            self._free_rows(x, u_total, u_demand, null, per_sample)
        self._determined(problem, blk, x, u_total, u_demand, margin)

    def _free_rows(self, x, u_total, u_demand, null, per_sample: bool) -> None:
        """The box at every sample and the RMS cone of the free actuators."""
        f, S, blk = self.free, self.S, self.blk
        U = u_total[:, f] + u_demand[:, f] * self.sigma
        d = null.shape[-1]
        if d and _by_torques(self._rank, f.size, d):
            U = self._forces_by_torques(u_total, u_demand, per_sample)
        elif d and per_sample:
            Z = cp.Variable((S, d), name="null")
            U = U + cp.reshape(_block_diagonal(null[:, f, :]) @ cp.reshape(Z, (S * d,), order="C"),
                               (S, f.size), order="C")
        elif d:
            U = U + cp.Variable((S, d), name="null") @ null[f].T
        xrow = np.ones((S, 1)) @ cp.reshape(x[f], (1, f.size), order="C")
        self.hi = U <= cp.multiply(blk.upper[:, f], xrow)
        self.lo = U >= cp.multiply(blk.lower[:, f], xrow)
        self.constraints += [self.hi, self.lo]
        if blk.rms is not None:
            self.rms = (cp.norm(cp.multiply(np.sqrt(blk.weights)[:, None], U), 2, axis=0)
                        <= cp.multiply(blk.rms[f], x[f]))
            self.constraints.append(self.rms)
        self.U = U

    def _forces_by_torques(self, u_total, u_demand, per_sample: bool, samples=None) -> cp.Variable:
        r"""The free actuators' forces at ``samples`` (default all) as variables held to the samples' torques:
        :math:`B^T(u - A^+\tau) = 0` with B an orthonormal basis of the range of :math:`A^T` (its rows at the free
        actuators; the determined actuators' rows of the null space vanish). Sparser than :math:`A^+\tau + N z` when
        the null space is wide (40 muscles on 3 joints: 37 columns of N in every force)."""
        f = self.free
        W = np.arange(self.S) if samples is None else np.asarray(samples, dtype=int)
        U = cp.Variable((W.size, f.size), name="forces")
        base, slope = u_total[np.ix_(W, f)], u_demand[np.ix_(W, f)]
        if not per_sample:
            B = self._ranges[f]
            self.constraints.append(U @ B == base @ B + (slope @ B) * self.sigma)
            return U
        rows, cols, vals, at = [], [], [], 0
        for k, s in enumerate(W):
            B = self._ranges[s][f]  # (nf, r_s)
            r = B.shape[1]
            rows.append(np.repeat(at + np.arange(r), f.size))
            cols.append(np.tile(k * f.size + np.arange(f.size), r))
            vals.append(B.T.ravel())
            at += r
        M = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(at, W.size * f.size))
        self.constraints.append(M @ cp.reshape(U, (W.size * f.size,), order="C")
                                == M @ base.ravel() + (M @ slope.ravel()) * self.sigma)
        return U

    def _determined(self, problem, blk, x, u_total, u_demand, margin: bool) -> None:
        d = self.det
        self.det_rows: list = []
        self.det_need = np.zeros(d.size)  # the smallest limits of the determined actuators (scaled, sigma = 0)
        if not d.size:
            return
        ut, ud = u_total[:, d], u_demand[:, d]
        for side, bound in (("upper", blk.upper[:, d]), ("lower", blk.lower[:, d])):
            with np.errstate(divide="ignore", invalid="ignore"):
                need = np.where(bound != 0, ut / bound, np.where(ut * (1 if side == "upper" else -1) > 1e-12,
                                                                 np.inf, -np.inf))
            if np.any(np.isinf(need) & (need > 0)):
                t, a = np.argwhere(np.isinf(need) & (need > 0))[0]
                raise InfeasibleRequirement(
                    f"{problem.names[blk.requirement]}: no design can meet it: at {problem.where(blk.requirement, t)} "
                    f"actuator {problem.start.names[d[a]]} alone must give {ut[t, a] * problem.scale:.4g} N m, "
                    f"outside its box (pull-only, or at its no-load speed)")
            t = np.argmax(need, axis=0)
            cols = np.arange(d.size)
            self.det_need = np.maximum(self.det_need, need[t, cols])
            b, u0, u1 = bound[t, cols], ut[t, cols], ud[t, cols]
            row = (cp.multiply(b, x[d]) >= u0 + u1 * self.sigma) if side == "upper" else \
                (cp.multiply(b, x[d]) <= u0 + u1 * self.sigma)
            self.det_rows.append((row, t))
            self.constraints.append(row)
        self.det_rms = None
        if blk.rms is not None:
            w = blk.weights
            if margin:
                self.det_rms = (cp.norm(cp.multiply(np.sqrt(w)[:, None], ut + ud * self.sigma), 2, axis=0)
                                <= cp.multiply(blk.rms[d], x[d]))
            else:
                r0 = np.sqrt(w @ ut**2)
                with np.errstate(divide="ignore", invalid="ignore"):
                    self.det_need = np.maximum(self.det_need, np.where(blk.rms[d] > 0, r0 / blk.rms[d], 0.0))
                slope = np.where(r0 > 0, (w @ (ut * ud)) / np.where(r0 > 0, r0, 1.0), 0.0)
                self.det_rms = cp.multiply(blk.rms[d], x[d]) >= r0 + slope * self.sigma
            self.constraints.append(self.det_rms)

    def _box_samples(self) -> np.ndarray:
        """The samples whose box rows the model holds: all of them."""
        return np.arange(self.S)

    def duals(self, tau_s: float) -> list:
        """The duals as (S, m) arrays for the upper and lower box, and (m,) for the RMS where rated."""
        hi, lo = np.zeros((self.S, self.m)), np.zeros((self.S, self.m))
        rms = np.zeros(self.m)
        if self.free.size:
            W = self._box_samples()
            if W.size:
                hi[np.ix_(W, self.free)] = _dual(self.hi) * tau_s
                lo[np.ix_(W, self.free)] = _dual(self.lo) * tau_s
            if self.rms is not None:
                rms[self.free] = _dual(self.rms) * tau_s
        cols = np.arange(self.det.size)
        for (row, t), out in zip(self.det_rows, (hi, lo)):
            out[t, self.det[cols]] += np.abs(_dual(row)) * tau_s
        if self.det.size and self.det_rms is not None:
            rms[self.det] = np.abs(_dual(self.det_rms)) * tau_s
        return [hi, lo] + ([rms] if self.blk.rms is not None else [])

    def forces(self, tau_s: float) -> np.ndarray:
        """The actuator forces (S, m) at the solution [N m]."""
        u = np.zeros((self.S, self.m))
        if self.free.size:
            u[:, self.free] = np.asarray(self.U.value, dtype=float)
        u[:, self.det] = self.u_det
        return u * tau_s


class _CompressedBlock(_BlockModel):
    r"""A force block with an RMS rating and the start's constant alignment, its box kept only at the working
    samples :math:`W` (:func:`solve` adds the samples whose forces break it until none do).

    The other samples' null-space forces enter only the RMS norms, and there the optimum takes them in the span of
    the samples' own forces: with :math:`X = W^{1/2}[P\ D]` over the rest (:math:`P, D` the free actuators'
    minimum-norm forces of the held and the scaled demand), any :math:`z_s = K[p_s; d_s] + y_s` with :math:`y`
    orthogonal to the range of :math:`X` only adds :math:`\|y\,n_i\|^2` to every norm, so :math:`y = 0`, and
    with :math:`X = QR`

    .. math::
        \sum_{s \notin W} w_s u_{si}^2 = \|R\,(e_i + \sigma e_{n_f + i} + K^T n_i)\|^2,

    a cone of :math:`2 n_f + |W| + 1` rows whatever the number of samples. This relaxation (the box at
    :math:`W` only) is solved exactly; once its forces meet the box at every sample they are feasible for the full
    problem, hence optimal, and the dropped rows' duals are zero."""

    def __init__(self, problem: SizingProblem, blk, x, sig, pinv: np.ndarray, null: np.ndarray, ranges: np.ndarray,
                 working: np.ndarray):
        self.working = np.asarray(working, dtype=int)
        super().__init__(problem, blk, x, sig, pinv, null, False, ranges)

    def _free_rows(self, x, u_total, u_demand, null, per_sample: bool) -> None:
        f, blk, W = self.free, self.blk, self.working
        nf, d = f.size, null.shape[-1]
        self._P, self._D, self._N = u_total[:, f], u_demand[:, f], null[f]
        rest = np.ones(self.S, dtype=bool)
        rest[W] = False
        sw = np.sqrt(blk.weights)
        R, self._to_K = _row_factor(sw[rest, None] * np.hstack([self._P[rest], self._D[rest]]))
        rows = R @ (np.vstack([np.eye(nf), np.zeros((nf, nf))]) + np.vstack([np.zeros((nf, nf)), np.eye(nf)])
                    * self.sigma)
        self.K = None
        if d and R.shape[0]:  # R K, free because R has full row rank: d entries a row, not all of K's
            self.K = cp.Variable((R.shape[0], d), name="span")
            rows = rows + self.K @ self._N.T
        parts = [rows] if R.shape[0] else []
        if W.size:
            UW = self._P[W] + self._D[W] * self.sigma
            if d and _by_torques(self._rank, nf, d):
                UW = self._forces_by_torques(u_total, u_demand, False, W)
            elif d:
                UW = UW + cp.Variable((W.size, d), name="null") @ self._N.T
            xrow = np.ones((W.size, 1)) @ cp.reshape(x[f], (1, nf), order="C")
            self.hi = UW <= cp.multiply(blk.upper[W][:, f], xrow)
            self.lo = UW >= cp.multiply(blk.lower[W][:, f], xrow)
            self.constraints += [self.hi, self.lo]
            parts.append(cp.multiply(sw[W][:, None], UW))
            self.U = UW
        self.rms = cp.norm(cp.vstack(parts) if len(parts) > 1 else parts[0], 2, axis=0) <= cp.multiply(
            blk.rms[f], x[f])
        self.constraints.append(self.rms)

    def _box_samples(self) -> np.ndarray:
        """The working samples (the box is held there only; the other rows' duals are zero)."""
        return self.working

    def forces(self, tau_s: float) -> np.ndarray:
        u = np.zeros((self.S, self.m))
        if self.free.size:
            s = float(np.asarray(self.sigma.value).reshape(-1)[0]) if self.sigma.value is not None else 0.0
            uf = self._P + self._D * s
            if self.K is not None and self.K.value is not None:  # None: every sample is in W
                K = self._to_K @ np.asarray(self.K.value, dtype=float)  # one K with R K = the variable
                uf = uf + (np.hstack([self._P, self._D]) @ K) @ self._N.T
            if self.working.size:
                uf[self.working] = np.asarray(self.U.value, dtype=float)
            u[:, self.free] = uf
        u[:, self.det] = self.u_det
        return u * tau_s

    def broken(self, limits: np.ndarray, most: int) -> np.ndarray:
        """The samples outside :math:`W` whose forces break the box at the (scaled) ``limits`` by more than
        :data:`BROKEN` of the largest limit: per actuator at most ``most``, the worst. All of them, not only the
        worst: where the optimum holds a force at its limit over a stretch of time, the relaxation breaks the box over
        all of it, and adding one sample a round would take as many rounds as the stretch has samples; with the samples
        next to them."""
        f = self.free
        if not f.size:
            return np.zeros(0, dtype=int)
        u = self.forces(1.0)[:, f]
        xf = limits[f]
        excess = np.maximum(u - self.blk.upper[:, f] * xf, self.blk.lower[:, f] * xf - u)
        excess[self.working] = 0.0
        excess -= BROKEN * (xf + float(np.max(limits, initial=0.0)))  # the solver works to the largest limit
        out = [np.zeros(0, dtype=int)]
        for i in range(f.size):
            bad = np.flatnonzero(excess[:, i] > 0)
            if bad.size > most:
                bad = bad[np.argpartition(-excess[bad, i], most)[:most]]
            out.append(bad)
        add = np.unique(np.concatenate(out))
        if add.size:  # and their neighbours in time: such a stretch tends to widen by a sample as it is met
            add = np.unique(np.clip(np.concatenate([add - 1, add, add + 1]), 0, self.S - 1))
            add = add[~np.isin(add, self.working)]
        return add


def _by_torques(r: int, nf: int, d: int) -> bool:
    """Whether free forces held to the torques (:meth:`_BlockModel._forces_by_torques`) are at least 4 times
    sparser than the null-space form: ``nf (r + 3)`` against ``3 nf d`` nonzeros a sample (the box above and below
    and the RMS each read every force; r the rank of A). The null-space form, with fewer variables and no equality
    rows, stays where the null space is narrow (every config's arm but the muscle ones)."""
    return 4 * (r + 3) < 3 * d


def _row_factor(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""``(R, R^+)`` with :math:`\|X c\| = \|R c\|` for every c and R of full row rank (the rank of X), from the
    SVD :math:`R = \Sigma_r V_r^T`: the cone reads :math:`R\,(E + K N^T)` through the variable :math:`R K` alone,
    d entries a row, where :math:`R K N^T` had every entry of K in every row (dense for many actuators: 4.2 million
    nonzeros for 40 muscles)."""
    if X.shape[0] == 0:
        return np.zeros((0, X.shape[1])), np.zeros((X.shape[1], 0))
    _, sv, Vt = np.linalg.svd(X, full_matrices=False)
    r = int(np.sum(sv > 1e-13 * sv[0])) if sv.size and sv[0] > 0 else 0
    return sv[:r, None] * Vt[:r], Vt[:r].T / sv[:r]


def _force_blocks(problem: SizingProblem, x, sig, margin: bool, working: dict) -> list[_BlockModel]:
    """The model of each force block (:class:`_BlockModel`); a block with its own alignment per sample (moment arms
    that change with the posture) gets per-sample pseudo-inverses and null spaces."""
    if problem.forces and not problem.posture_dependent:
        pinv, (ranges, null) = np.linalg.pinv(problem.alignment), _split_basis(problem.alignment)
    out: list[_BlockModel] = []
    for k, blk in enumerate(problem.forces):
        if k in working:
            out.append(_CompressedBlock(problem, blk, x, sig, pinv, null, ranges, working[k]))
        elif blk.alignment is not None:
            per_ranges, per_null = _split_bases(blk.alignment)
            out.append(_BlockModel(problem, blk, x, sig, np.linalg.pinv(blk.alignment), per_null, margin, per_ranges))
        else:
            out.append(_BlockModel(problem, blk, x, sig, pinv, null, margin, ranges))
    return out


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
        if blk.alignment is None:
            speeds_expr = Qd @ problem.alignment
        else:  # a_i(q_s)^T qdot_s at each sample
            At = np.swapaxes(blk.alignment, 1, 2)  # (S, m, n)
            speeds_expr = cp.reshape(_block_diagonal(At) @ cp.reshape(Qd, (S * n,), order="C"), (S, m), order="C")
        yrow = np.ones((S, 1)) @ cp.reshape(y_expr, (1, m), order="C")
        out.append([speeds_expr <= yrow, speeds_expr >= -yrow])
    return out


def solve(problem: SizingProblem, **_) -> Solution:
    """Solve the sizing LP / SOCP: the limits, speed limits and cost, certified by Clarabel's duality gap; the
    extras hold the duals (``facet_duals``, ``block_duals``, ``speed_duals``, ``floor_dual``), the prices
    (``prices``: d cost / d scale per requirement), the block forces (``block_forces``), the rounds of constraint
    generation (``rounds``) and the samples each compressed block kept its box at (``working``, by block)."""
    model, raw, (setup, solve_s), iterations, rounds, working = _solve_rounds(problem)
    status = model.problem.status
    tau_s, v_s = problem.scale, _speed_scale(problem)
    L = _snap(np.asarray(model.x.value, dtype=float) * tau_s)
    for b in model.blocks:  # the determined actuators' rows are bounds: met exactly, not to the solver's tolerance
        L[b.det] = np.maximum(L[b.det], b.det_need * tau_s)
    L = np.clip(L, *problem.limit_bounds)  # bounds are exact
    forces = [b.forces(tau_s) for b in model.blocks]
    L = np.minimum(_cover(problem, L, forces), problem.limit_bounds[1])
    V = None
    if model.y is not None:
        V = np.clip(_snap(np.asarray(model.y.value, dtype=float) * v_s), *problem.speed_bounds)
        if problem.speed_floor is not None:  # a trajectory's own actuator speeds, met exactly (not to Clarabel's tol)
            V = np.minimum(np.maximum(V, problem.speed_floor), problem.speed_bounds[1])
    elif problem.fixed_speeds is not None:
        V = problem.fixed_speeds.copy()
    cost = float(problem.cost @ L + (0.0 if model.y is None or V is None else problem.speed_cost @ V))
    p, d = float(raw.obj_val), float(raw.obj_val_dual)
    gap = abs(p - d) * tau_s + max(0.0, cost - p * tau_s)  # what the bounds and the cover step add to the cost
    cert = Certificate("global", duality_gap=gap, relative_gap=gap / max(abs(cost), 1e-300))
    prices = -_dual(model.sigma_con).reshape(-1) * tau_s  # cvxpy: the value falls by the dual per unit of sigma
    extras = dict(
        limits=L, speed_limits=V,
        facet_duals=[_dual(c) * tau_s for c in model.facet_cons],
        block_duals=[b.duals(tau_s) for b in model.blocks],
        speed_duals=[[_dual(c) * tau_s for c in grp] for grp in model.speed_cons],
        floor_dual=None if model.floor_con is None else _dual(model.floor_con) * tau_s,
        block_forces=forces,
        prices=prices, setup_time=setup, solve_time=solve_s, rounds=rounds,
        working=working)
    half = L * (problem.upper_shape - problem.lower_shape) / 2
    return Solution(half, np.zeros(0), cost, (cost,), "optimal" if status == "optimal" else status, "CLARABEL", NAME,
                    iterations, cert, extras)


def _solve_rounds(problem: SizingProblem):
    r"""Solve the model with the box of each RMS-rated force block kept at a working set of samples
    (:class:`_CompressedBlock`), adding the samples whose forces break it and solving again until none do: the
    last relaxation's optimum is then feasible for the full problem, hence its optimum. The working set starts at
    each actuator's extreme minimum-norm forces; after :data:`MAX_ROUNDS` the full model is solved instead, and a
    block whose working set outgrows :data:`CROWDED` of its samples keeps its box at every sample.
    Returns ``(model, last raw result, (setup, solve) times and iterations over all rounds, rounds, the last
    working sets)``."""
    working = _start_working(problem)
    setup = solve_s = 0.0
    iterations = 0
    for rounds in range(1, MAX_ROUNDS + 2):
        compressed = working if rounds <= MAX_ROUNDS else {}
        model = build(problem, working=compressed)
        raw, t_setup = solve_with_clarabel(model.problem, TIGHT if compressed else TOL, 400)
        setup += t_setup
        iterations += int(raw.iterations)
        solve_s += float(raw.solve_time)
        status = model.problem.status
        if status not in ("optimal", "optimal_inaccurate") or model.x is None or model.x.value is None:
            raise SolverError(f"Clarabel did not solve the sizing problem: status {raw.status} ({status}); the "
                              "requirements may together exceed the limit bounds", status=str(raw.status),
                              solver=NAME)
        x = np.asarray(model.x.value, dtype=float)
        grown = False
        for k, blk in enumerate(model.blocks):
            if isinstance(blk, _CompressedBlock):
                add = blk.broken(x, ADD_PER_ROUND)
                if add.size:
                    working[k] = np.union1d(working[k], add)
                    grown = True
                    if working[k].size > CROWDED * blk.S:  # no smaller than the full block: solve that instead
                        del working[k]
        if not grown:
            break
    return model, raw, (setup, solve_s), iterations, rounds, compressed


def _start_working(problem: SizingProblem) -> dict:
    """The first working set of every RMS-rated force block with the start's alignment (of at least
    :data:`COMPRESS_MIN` samples): the samples of each actuator's largest and smallest minimum-norm force."""
    out: dict = {}
    if not problem.forces or problem.posture_dependent:
        return out
    pinv = np.linalg.pinv(problem.alignment)
    for k, blk in enumerate(problem.forces):
        if blk.rms is None or blk.alignment is not None or blk.fixed.shape[0] < COMPRESS_MIN:
            continue
        u = (blk.fixed + blk.demand) @ pinv.T
        out[k] = np.unique(np.concatenate([np.argmax(u, axis=0), np.argmin(u, axis=0)]))
    return out


def _cover(problem: SizingProblem, L: np.ndarray, forces: list) -> np.ndarray:
    """The limits (>= ``L``) that meet every force block's box and RMS rating and every containment row exactly:
    Clarabel stops within its tolerance (about 1e-7 of the torques), and a design that misses a required point by
    that much is refused by an exact feasibility check. Each actuator first grows by its own shortfall (its box and
    rating read its forces and its limit only), then all by the containment rows' largest (a row with a positive
    left side is met by scaling). At most :data:`MAX_COVER` each; a larger shortfall is the solver's failure, left
    as it is (the gap then says so)."""
    own = np.ones_like(L)
    with np.errstate(divide="ignore", invalid="ignore"):
        for blk, U in zip(problem.forces, forces):
            hi, lo = blk.upper * L, blk.lower * L
            up = np.where((U > 0) & (hi > 0), U / hi, 1.0)
            down = np.where((U < 0) & (lo < 0), U / lo, 1.0)
            own = np.maximum(own, np.maximum(up.max(axis=0, initial=1.0), down.max(axis=0, initial=1.0)))
            if blk.rms is not None:
                rms, cap = np.sqrt(blk.weights @ U**2), blk.rms * L
                own = np.maximum(own, np.where(cap > 0, rms / cap, 1.0))
        grown = L * own
        ratios = [1.0]
        for rows in problem.facets:
            have, need = rows.coeff @ grown, rows.fixed + rows.demand
            ok = have > 0
            ratios.append(float(np.max(need[ok] / have[ok], initial=1.0)))
    if max(float(own.max(initial=1.0)), max(ratios)) > 1.0 + MAX_COVER:
        return L
    return grown * max(ratios)


def _snap(values: np.ndarray) -> np.ndarray:
    """Interior-point values below :data:`VANISHED` of the largest are actuators the optimum removes: exactly 0."""
    v = np.maximum(values, 0.0)
    return np.where(v < VANISHED * max(float(v.max(initial=0.0)), 1e-300), 0.0, v)


def _dual(c) -> np.ndarray:
    v = c.dual_value
    return np.zeros(0) if v is None else np.asarray(v, dtype=float)


def _speed_scale(problem: SizingProblem) -> float:
    vals = [np.max(np.abs(b.actuator_speeds(problem))) for b in problem.speeds if b.base.size]
    if problem.speed_floor is not None:
        vals.append(float(np.max(problem.speed_floor)))
    top = max(vals, default=0.0)
    return top if top > 0 else 1.0


#: A singular value of an alignment below this fraction of its largest is 0: the rank of its null space and range.
RANK_RTOL = 1e-12


def _split_bases(A: np.ndarray) -> tuple[list, np.ndarray]:
    """Per-sample alignments (S, n, m), from one SVD at one rank threshold (:data:`RANK_RTOL`): orthonormal bases
    (m, r_s) of the ranges of their transposes, one per sample, and of their null spaces (S, m, d), d = m - the
    smallest rank (columns beyond a sample's own null space are zero). Each range completes its null space."""
    _, s, Vt = np.linalg.svd(A)  # Vt (S, m, m)
    rank = np.sum(s > RANK_RTOL * s[:, :1], axis=1)
    S, m = A.shape[0], A.shape[2]
    d = m - int(rank.min())
    null = np.zeros((S, m, d))
    for r in np.unique(rank):
        at = rank == r
        null[at, :, : m - r] = np.swapaxes(Vt[at][:, r:, :], 1, 2)
    return [Vt[i, : rank[i]].T for i in range(S)], null


def _split_basis(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases (m, r) of the range of :math:`A^T` and (m, m - r) of the null space of A (n, m), from one
    SVD at one rank threshold, so that they complete each other (a range taken from :math:`A^+` instead could lose
    the strongest direction of an ill-conditioned A)."""
    _, s, Vt = np.linalg.svd(A)
    r = int(np.sum(s > RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
    return Vt[:r].T, Vt[r:].T


def _block_diagonal(null: np.ndarray) -> sp.csr_matrix:
    """The sparse block-diagonal matrix of per-sample bases (S, n, d) -> (S n, S d)."""
    S, n, d = null.shape
    rows = (np.arange(S)[:, None, None] * n + np.arange(n)[None, :, None]) + np.zeros((1, 1, d), dtype=int)
    cols = (np.arange(S)[:, None, None] * d + np.arange(d)[None, None, :]) + np.zeros((1, n, 1), dtype=int)
    return sp.csr_matrix((null.ravel(), (rows.ravel(), cols.ravel())), shape=(S * n, S * d))
