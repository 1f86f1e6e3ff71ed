r"""Fast certified path of the convex back end: the concave split problems solved in the design variables alone.

With the alignment fixed, the single-objective convex problems of :mod:`optimize.convex` maximise a concave function
:math:`F(r)` of the half-ranges whose per-posture values and supergradients have closed forms
(:mod:`optimize._prepare` gives the constants):

* the **paper ellipsoid's** :math:`w_m(r) = \lambda_{max}(S)^{-1/2}`, :math:`S = \sum_j k_j k_j^T / r_j^2` (eq. 18
  with :math:`K = c_{comp}^{-1}A^+Q`), concave and positively homogeneous of degree 1, with
  :math:`\partial w_m/\partial r_j = \lambda^{-3/2}(k_j\cdot v)^2 / r_j^3` (:math:`v` the top eigenvector of
  :math:`S`) and, for a task of dimension 1 or 2, a closed-form Hessian;
* the **polytope inradius** :math:`\min_i (e_i + C_i r)` and **support** :math:`e + C r`, piecewise linear.

The design set :math:`\mathcal D = \{y : w\cdot y = b,\ y^{lo} \le y \le y^{hi}\}` is a polytope in the tie-group
variables :math:`y` (:class:`~optimize.design_space.DesignSpace`, :math:`r = y_{group(j)}`). Concavity makes every
linearisation an upper bound, :math:`F(y') \le F(y) + g\cdot(y' - y)` for a supergradient :math:`g` at any
:math:`y`, and both methods here stop on such a bound:

* **Newton with a Frank-Wolfe bound** (smooth aggregates: the paper ellipsoid's mean, weighted mean and geometric
  mean for a task of dimension 1 or 2). Damped Newton steps on the budget plane (groups that a bound blocks are held
  on it) until :math:`F^\star \le F(y) + \max_{y' \in \mathcal D} \nabla F\cdot(y' - y)` is tight; that maximum is
  a fractional knapsack. Where the optimum sits on a kink of :math:`w_m` (a posture whose ellipse is a circle there,
  which a dense sweep of postures makes likely), Newton's method on the kink manifold finds it, and multipliers
  inside the subdifferential certify it (:func:`_kink_newton`).
* **Kelley's cutting planes** (worst cases over postures, polytopes, 3-D tasks, and whatever Newton leaves). The
  master LP :math:`\max\{\tau : \tau \le f_k + g_k\cdot(y - y_k),\ y \in \mathcal D\}` over the cuts so far is
  solved by Clarabel; any nonnegative combination of the cuts, maximised over :math:`\mathcal D` (a knapsack again),
  bounds :math:`F^\star` from above, so the bound is rigorous whatever Clarabel's accuracy; the best design evaluated
  bounds it from below. A worst case adds the exact rows (polytopes) or one tangent (ellipsoids) of a few low
  postures a round, so only binding postures enter the master; for smooth postures the binding set is then solved by
  Newton's method on its KKT system (:math:`\max\tau` s.t. :math:`t_p(y) \ge \tau`), whose cuts close the gap.

A **combined objective** :math:`\sum_i\lambda_i\log(f_i/f_i^{ref})` of such terms is concave too;
:func:`solve_fast_combined` runs Kelley's method on it with one cut of the whole sum a round. A **Pareto point**
:math:`\max f_a` s.t. :math:`f_b \ge \varepsilon` (:func:`solve_fast_constrained`) takes cuts of
:math:`\log f_b` as constraints of the master, pulls each master point toward the b-optimum until it meets the bound
(so every design it keeps is feasible exactly), and bounds the optimum with the master's duals.

The result carries both bounds. Everything is tested against the cvxpy formulations of :mod:`optimize.convex`, which
remain the general path: :func:`solve_fast` returns ``None`` for a problem outside this module (the MVIE, failures,
combined objectives, which :func:`solve_fast_combined` takes) or a run that does not reach its gap, and
:func:`optimize.api.optimize_design` then builds the cvxpy problem.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import clarabel
import numpy as np
import scipy.sparse as sp

from manipulability.arms.base import PostureData

from . import _prepare, convex
from .design_space import DesignSet, DesignSpace
from .objectives import CombinedObjective, Objective

__all__ = ["GAP_RTOL", "FastSolution", "ConcaveObjective", "fast_support", "concave_objective", "solve_fast"]

log = logging.getLogger(__name__)

#: default relative gap between the upper and the lower bound at which the fast path stops
GAP_RTOL = 1e-10


@dataclass(frozen=True)
class FastSolution:
    """Result of :func:`solve_fast`.

    Attributes
    ----------
    half_range : the optimal half-ranges (m,).
    value : the objective there (a lower bound on the optimum); ``upper_bound`` the certified upper bound;
        ``posture_values`` the per-posture index there (N,).
    gap, relative_gap : ``upper_bound - value`` and that over ``|value|``.
    method : ``"newton"`` or ``"cutting-plane"``; ``iterations`` Newton steps or master LPs solved.
    solve_time : [s].
    """

    half_range: np.ndarray
    value: float
    upper_bound: float
    posture_values: np.ndarray
    gap: float
    relative_gap: float
    method: str
    iterations: int
    solve_time: float


# -- per-posture concave quantities ----------------------------------------------------------------------------------

class _EllipsoidWm:
    r"""The paper ellipsoid's :math:`w_m` per posture from the factor rows :math:`k_j` (N, m, k).

    For a task of dimension 2, :math:`S = \sum_j s_j k_j k_j^T` (:math:`s_j = r_j^{-2}`) has mean eigenvalue
    :math:`\bar a = K_{tr} s`, half-difference :math:`h = K_d s` and off-diagonal :math:`b = K_b s`, so
    :math:`\lambda_{max} = \bar a + \rho`, :math:`\rho = |(h, b)|`, with the (N, m) matrices
    :math:`K_{tr} = (k_{j1}^2 + k_{j2}^2)/2`, :math:`K_d = (k_{j1}^2 - k_{j2}^2)/2`, :math:`K_b = k_{j1}k_{j2}`.
    """

    def __init__(self, K: np.ndarray, live: np.ndarray | None = None):
        self.N, self.m, self.k = K.shape
        self.K = K
        # a zero row k_j (a zero column of A) has no say in S, at any posture
        self.live = np.any(K != 0, axis=(0, 2)) if live is None else live
        self.smooth = self.k <= 2
        self.last_isotropy = None  # (N,) of the last Hessian evaluation (k = 2), see isotropy()
        self.all_live = bool(np.all(self.live))
        if self.k == 1:
            self.Ktr = K[:, :, 0] ** 2
        elif self.k == 2:
            k1, k2 = K[:, :, 0] ** 2, K[:, :, 1] ** 2
            self.K3 = np.stack([0.5 * (k1 + k2), 0.5 * (k1 - k2), K[:, :, 0] * K[:, :, 1]])  # (3, N, m)
            self.Ktr, self.Kd, self.Kb = self.K3

    def subset(self, idx) -> "_EllipsoidWm":
        return _EllipsoidWm(self.K[idx], self.live)

    def _s(self, r):
        if self.all_live:
            return 1.0 / (r * r)
        return np.where(self.live, 1.0 / np.where(self.live, r, 1.0) ** 2, 0.0)

    def _ds_dr(self, r):
        """First and second derivatives of :math:`s_j = r_j^{-2}` (0 for a dead actuator)."""
        if self.all_live:
            r2 = r * r
            return -2.0 / (r2 * r), 6.0 / (r2 * r2)
        rr = np.where(self.live, r, 1.0)
        return np.where(self.live, -2.0 * rr ** -3, 0.0), np.where(self.live, 6.0 * rr ** -4, 0.0)

    def _eig2(self, s):
        """Mean eigenvalue, h, b, rho and the top eigenvalue of S per posture (k = 2)."""
        abar, h, b = self.K3 @ s
        rho = np.sqrt(h * h + b * b)
        return abar, h, b, rho, abar + rho

    def isotropy(self, r) -> np.ndarray:
        """:math:`(\lambda_1 - \lambda_2) / \lambda_1` of :math:`S` per posture (k = 2): 0 at a kink of
        :math:`w_m`."""
        abar, h, b, rho, lam = self._eig2(self._s(r))
        return 2.0 * rho / lam

    def values(self, r) -> np.ndarray:
        """:math:`w_m` per posture (N,); 0 where a live actuator has a zero half-range."""
        if (r.min() <= 0) if self.all_live else np.any(r[self.live] <= 0):
            return np.zeros(self.N)
        s = self._s(r)
        if self.k == 1:
            return 1.0 / np.sqrt(self.Ktr @ s)
        if self.k == 2:
            return 1.0 / np.sqrt(self._eig2(s)[-1])
        S = np.einsum("pja,j,pjb->pab", self.K, s, self.K)
        return np.linalg.eigvalsh(S)[:, -1] ** -0.5

    def _lam_ds(self, s):
        r"""Top eigenvalue (N,) and :math:`\partial\lambda/\partial s` (N, m); with h, b, rho for k = 2."""
        if self.k == 1:
            return self.Ktr @ s, self.Ktr, None
        abar, h, b, rho, lam = self._eig2(s)
        if rho.min() > 0:
            inv = 1.0 / rho
            hr, br = h * inv, b * inv
        else:  # a circle: any direction is a top eigenvector
            safe = np.where(rho > 0, rho, 1.0)
            hr, br = np.where(rho > 0, h / safe, 1.0), np.where(rho > 0, b / safe, 0.0)
        return lam, self.Ktr + hr[:, None] * self.Kd + br[:, None] * self.Kb, (h, b, rho)

    def grads(self, r):
        """Values (N,) and gradients (N, m) at ``r`` with every live half-range positive."""
        s = self._s(r)
        if self.k <= 2:
            lam, dl, _ = self._lam_ds(s)
        else:
            S = np.einsum("pja,j,pjb->pab", self.K, s, self.K)
            ev, V = np.linalg.eigh(S)
            lam = ev[:, -1]
            dl = np.einsum("pjk,pk->pj", self.K, V[:, :, -1]) ** 2  # (k_j . v)^2
        s1, _ = self._ds_dr(r)
        w = 1.0 / np.sqrt(lam)
        return w, (-0.5 * w / lam)[:, None] * dl * s1

    def hessians(self, r, coef):
        r"""Values (N,), gradients (N, m) and :math:`\sum_p c_p \nabla^2 w_p` (m, m) with ``c = coef(values)``, for a
        task of dimension 1 or 2; ``None`` where a posture's top eigenvalue is (nearly) double, as there the Hessian
        does not exist.

        :math:`w = \lambda^{-1/2}` with :math:`\lambda = \bar a + \rho` (see the class): in :math:`s`,
        :math:`\nabla_s\lambda = X = K_{tr} + (h K_d + b K_b)/\rho` and
        :math:`\nabla_s^2\lambda = Y^T Y/\rho^3` with :math:`Y = b K_d - h K_b` (the Hessian of :math:`\rho` is
        rank one), so :math:`\sum_p c_p\nabla_s^2 w_p = X^T \mathrm{diag}(c w'') X + Y^T \mathrm{diag}(c w'/\rho^3) Y`
        with :math:`w' = -\tfrac12\lambda^{-3/2}`, :math:`w'' = \tfrac34\lambda^{-5/2}`; then the chain rule
        through :math:`s(r)`.
        """
        s = self._s(r)
        lam, X, hbr = self._lam_ds(s)
        if hbr is not None:
            self.last_isotropy = 2.0 * hbr[2] / lam
            if self.last_isotropy.min() <= 2e-7:
                return None
        w = 1.0 / np.sqrt(lam)
        w1 = -0.5 * w / lam
        cw = coef(w)
        Hs = (X * (cw * (-1.5 * w1 / lam))[:, None]).T @ X  # w'' = -3/2 w' / lam
        if hbr is not None:
            h, b, rho = hbr
            Y = b[:, None] * self.Kd - h[:, None] * self.Kb
            Hs += (Y * (cw * w1 / rho ** 3)[:, None]).T @ Y
        s1, s2 = self._ds_dr(r)
        ds = w1[:, None] * X  # dw/ds (N, m)
        return w, ds * s1, Hs * np.outer(s1, s1) + np.diag(s2 * (cw @ ds))


class _PiecewiseLinear:
    r"""Per posture :math:`t_p(r) = \min_i (e_{pi} + C_{pi} r)` (polytope inradius; with one row, the support)."""

    smooth = False

    def __init__(self, e: np.ndarray, C: np.ndarray):
        self.e, self.C = e, C
        self.N = e.shape[0]
        self.live = np.ones(C.shape[2], dtype=bool)
        self._rows = np.arange(self.N)

    def values(self, r) -> np.ndarray:
        return np.min(self.e + self.C @ r, axis=1)

    def grads(self, r):
        h = self.e + self.C @ r
        i = np.argmin(h, axis=1)
        return h[self._rows, i], self.C[self._rows, i]


@dataclass(frozen=True, eq=False)
class ConcaveObjective:
    """An :class:`~optimize.objectives.Objective` as a concave function of the half-ranges (fixed alignment).

    ``values(r)`` is the index per posture (N,) and ``value(r)`` its aggregate, equal to
    :func:`optimize.evaluate.objective_value` for the same design (tested).
    """

    objective: Objective
    quantity: object
    weights: np.ndarray  # (N,) posture weights of the mean, weighted mean and geometric mean
    hold: tuple | None = None  # rows e + C r >= 0 the design must meet (optimize._prepare.FacetData.hold)
    _last: list = field(default_factory=lambda: [None, None], repr=False)  # the last (r, values)
    aggregate: str = field(init=False)  # "mean", "min" or "geomean"
    geo: bool = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "aggregate", self.objective.posture_aggregate)
        object.__setattr__(self, "geo", self.aggregate == "geomean")

    def values(self, r) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        if self._last[0] is not None and np.array_equal(self._last[0], r):
            return self._last[1]
        t = self.quantity.values(r)
        self._last[:] = [r.copy(), t]
        return t

    def library_value(self, r, values=None) -> float | None:
        """:meth:`value` where it provably equals :func:`optimize.evaluate.objective_value` of the same design, else
        ``None``: the analysis library reports a polytope's inradius as 0 where the operating point is outside the set
        (here it is negative, the concave extension the optimiser needs), and builds the paper ellipsoid of a design
        with a vanishing actuator without that actuator (here ``w_m`` tends to 0 as its half-range does)."""
        r = np.asarray(r, dtype=float)
        if isinstance(self.quantity, _EllipsoidWm) and np.any(r[self.quantity.live] <= 0):
            return None
        t = self.values(r) if values is None else values
        if isinstance(self.quantity, _PiecewiseLinear) and self.objective.index == "w_m" and np.min(t) < 0:
            return None
        return self.value(r, t)

    def value(self, r, values=None) -> float:
        """The aggregate at half-ranges ``r`` (``values``: the per-posture values there, if already known)."""
        return self.objective.aggregate_values(self.values(r) if values is None else values)  # as the library

    def dphi(self, t) -> np.ndarray:
        """:math:`\partial\phi/\partial t_p` (N,): the weights, or ``w / t`` for the log of the geometric mean."""
        return _dphi(self.weights, self.geo, t)

    def gap_scale(self, f: float) -> float:
        """What a relative gap of ``phi = f`` is relative to (a gap in log F is a relative gap of F already)."""
        return 1.0 if self.geo else max(abs(f), 1e-300)

    def phi(self, t) -> float:
        """The function the solvers maximise, from per-posture values ``t``: the aggregate, or for the geometric mean
        its logarithm (concave as well; -inf where a weighted posture is not positive)."""
        if self.aggregate == "min":
            return float(np.min(t))
        if self.aggregate == "geomean":
            w = self.weights
            pos = w > 0
            return float(w[pos] @ np.log(t[pos])) if np.all(t[pos] > 0) else -np.inf
        return float(self.weights @ t)


def _dphi(w: np.ndarray, geo: bool, t: np.ndarray) -> np.ndarray:
    return w / t if geo else w


def _phi_derivatives(w: np.ndarray, geo: bool, t, gt, H):
    r"""Gradient and Hessian in r of :math:`\phi = \sum_p w_p t_p` (or :math:`\sum_p w_p \log t_p`) from the
    per-posture values ``t``, gradients ``gt`` (N, m) and :math:`\sum_p (\partial\phi/\partial t_p)\nabla^2 t_p`."""
    c = _dphi(w, geo, t)
    if not geo:
        return c @ gt, H
    return c @ gt, H - (gt * (c / t)[:, None]).T @ gt


def fast_support(space: DesignSpace, objective, data: PostureData) -> str | None:
    """``None`` if :func:`solve_fast` handles this problem, else why not (one line): a convex problem of
    :mod:`optimize.convex` (see :func:`~optimize.convex.convex_support`) with one objective, no failures and no
    MVIE."""
    why = convex.convex_support(space, objective, data)
    if why:
        return f"not a convex split problem (free limits, fixed alignment): {why}"
    if not isinstance(objective, Objective):
        return "combined objectives go to solve_fast_combined"
    if objective.failures:
        return "failure objectives use the cvxpy formulation"
    if objective.representation == "mvie":
        return "mvie w_v is not one of the fast path's concave objectives (the cvxpy formulation solves it)"
    return None


def concave_objective(objective: Objective, data: PostureData, alignment: np.ndarray,
                      centre_ratio: np.ndarray | None = None) -> ConcaveObjective:
    """The :class:`ConcaveObjective` of ``objective`` for a fixed alignment (and centre ratios, for polytopes)."""
    o = objective
    A = np.asarray(alignment, dtype=float)
    rho = np.zeros(A.shape[1]) if centre_ratio is None else np.asarray(centre_ratio, dtype=float)
    hold = None
    if o.representation == "ellipsoid":
        q = _EllipsoidWm(_prepare.ellipsoid_factor(data, A, o.measure, o.c_comp, o.payload_mass))
    elif o.index == "w_m":
        f = _prepare.facets(data, A, rho, o.measure, o.payload_mass)
        q = _PiecewiseLinear(*_without_implied_rows(f.e, f.C))
        hold = f.hold
    else:
        e, C = _prepare.support_rows(data, A, rho, o.measure, o.direction, o.payload_mass)
        q = _PiecewiseLinear(e[:, None], C[:, None, :])
    return ConcaveObjective(o, q, o.posture_weights(data.n_postures), hold)


def _without_implied_rows(e, C):
    """Facet rows without those implied by another row of the same posture (the minimum is unchanged); postures with
    fewer rows left repeat one of their kept rows."""
    keep = ~_prepare.implied_rows(e, C)
    if keep.all():
        return e, C
    F = int(keep.sum(axis=1).max())
    order = np.argsort(~keep, axis=1, kind="stable")[:, :F]  # kept rows first
    rows = np.arange(e.shape[0])[:, None]
    e2, C2 = e[rows, order], C[rows, order]
    pad = ~keep[rows, order]
    return np.where(pad, e2[:, :1], e2), np.where(pad[..., None], C2[:, :1], C2)


# -- Newton with a Frank-Wolfe bound ---------------------------------------------------------------------------------

def _newton(fobj: ConcaveObjective, G: DesignSet, y0: np.ndarray, tol: float, max_iter: int = 60, last=None,
            stop_at_kink: bool = False, f0: float | None = None, skip=None, early: bool = False):
    """Newton's method on the budget plane for a smooth concave aggregate: ``(y, phi, bound, iterations)`` with
    ``phi`` the maximised function (F, or log F for the geometric mean) and ``bound`` the Frank-Wolfe gap, or ``None``
    if it cannot finish inside the bounds or at a smooth point (the caller then tries :func:`_kink_newton` from
    ``last[0]``, the last iterate, and then cutting planes). With ``stop_at_kink`` it also stops as soon as a
    posture's ellipse is nearly a circle (isotropy below 1e-4, or with ``early`` below 1e-2 and halving; postures in
    the boolean mask ``skip`` excepted), where Newton's quadratic model stops being one."""
    q = fobj.quantity
    scale = fobj.gap_scale

    def phi(y):
        return fobj.phi(q.values(G.r(y)))

    def bound(y, t, gt):  # the Frank-Wolfe bound phi* - phi(y) <= fw
        gy = fobj.dphi(t) @ gt
        gy = gy if G.identity else G.E.T @ gy
        return float(gy @ (G.knapsack_max(gy) - y))

    y, f = y0.copy(), (phi(y0) if f0 is None else f0)
    free = ~G.on_bound(y)  # groups Newton moves; a bound that blocks two steps in a row fixes its group
    Z = G.Z if free.all() else G.basis(free)
    at_bound, near, trusted, iso_prev = 0, False, True, np.inf
    for it in range(1, max_iter + 1):
        if last is not None:
            last[:] = [y, it]
        if near:  # after a small Newton step the bound is likely met: check it with the gradient alone first
            t, gt = q.grads(G.r(y))
            f = fobj.phi(t)
            fw = bound(y, t, gt)
            if fw <= tol * scale(f):
                return y, f, max(fw, 0.0), it, t
        out = q.hessians(G.r(y), fobj.dphi)
        if out is None:
            return None
        t, gt, Hr = out
        f_prev, f = f, fobj.phi(t)
        if f < f_prev - 1e-12 * abs(f_prev):  # an unchecked step lost ground: check every step from now on
            trusted = False
        gr, Hr = _phi_derivatives(fobj.weights, fobj.geo, t, gt, Hr)
        gy, Hy = (gr, Hr) if G.identity else (G.E.T @ gr, G.E.T @ Hr @ G.E)
        fw = float(gy @ (G.knapsack_max(gy) - y))  # phi* <= phi(y) + fw, over the whole design set
        if fw <= tol * scale(f):
            return y, f, max(fw, 0.0), it, t
        iso = np.min(np.where(skip, np.inf, q.last_isotropy)) if stop_at_kink else np.inf
        # at a kink, or (early) heading into one: still short of the bound after three steps while the roundest
        # posture keeps halving its isotropy, the linear convergence of Newton's method at a kink
        if iso < 1e-4 or (early and it >= 3 and iso < 1e-2 and iso < 0.5 * iso_prev):
            return None
        iso_prev = iso
        if Z.shape[1] == 0:  # every group fixed and still no certificate
            return None
        gz, Hz = Z.T @ gy, Z.T @ Hy @ Z
        dz = _solve_small(Hz, -gz)
        if dz is None:
            return None
        dec = float(gz @ dz)  # Newton decrement squared: the predicted increase is dec / 2
        if not np.all(np.isfinite(dz)) or dec <= 0:  # Hz is not negative definite here
            return None
        near = dec <= 1e-3 * np.sqrt(tol) * scale(f)  # quadratic convergence: the next bound ~ dec^2
        dy = Z @ dz
        to_bound = G.step_to_bound(y, dy)
        if to_bound <= 1.0:  # the step would cross a bound: go half way; twice in a row, stop on it and fix it
            at_bound += 1
            if at_bound > 1:
                y_b = y + to_bound * dy
                f_b = phi(y_b)
                if f_b >= f:
                    y, f = y_b, f_b
                    free = free & ~G.on_bound(y)
                    Z = G.basis(free)
                    at_bound, near = 0, False
                    continue
        else:
            at_bound = 0
        step = min(1.0, 0.5 * to_bound)
        if dec <= 1e-13 * scale(f) and np.all(step * np.abs(dy) <= 1e-15 * G.b):
            return None  # no move left and still no certificate
        if step == 1.0 and trusted and dec <= 1e-6 * scale(f):
            y = y + dy  # the quadratic phase: the full step, checked by the next evaluation (and the bound)
            continue
        # line search: phi is concave along dy, with slope dec at 0. Try the step; where it gains less than half the
        # model's prediction, fit a parabola through phi(0), the slope and phi(step) and try its maximum too (then
        # backtrack); the better point wins.
        f_new = phi(y + step * dy)
        if not f_new >= f + 0.25 * step * dec:
            curv = 2.0 * (f + step * dec - f_new) / step ** 2  # > 0 for a concave phi (inf if f_new = -inf)
            trial = min(step, dec / curv) if np.isfinite(curv) and curv > 0 else 0.5 * step
            for _ in range(40):
                f_t = phi(y + trial * dy)
                if f_t >= f + 1e-4 * trial * dec:
                    break
                trial *= 0.5
            else:
                return None
            if not f_new >= f_t:
                step, f_new = trial, f_t
        y, f = y + step * dy, f_new
    return None


def _solve_small(H: np.ndarray, g: np.ndarray):
    """``H^-1 g`` for a small symmetric matrix (closed form up to 2 x 2), or ``None`` if it is singular."""
    n = g.size
    if n == 1:
        return g / H[0, 0] if H[0, 0] != 0 else None
    if n == 2:
        det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
        if det == 0 or not np.isfinite(det):
            return None
        return np.array([H[1, 1] * g[0] - H[0, 1] * g[1], H[0, 0] * g[1] - H[1, 0] * g[0]]) / det
    try:
        return np.linalg.solve(H, g)
    except np.linalg.LinAlgError:
        return None


def _kkt_step(Jm: np.ndarray, res: np.ndarray):
    """The Newton step ``-Jm^-1 res`` of a KKT system, or ``None`` if ``Jm`` is singular or the step not finite."""
    try:
        d = np.linalg.solve(Jm, -res)
    except np.linalg.LinAlgError:
        return None
    return d if np.all(np.isfinite(d)) else None


def _smooth(fobj: ConcaveObjective, G: DesignSet, y0: np.ndarray, tol: float, max_iter: int):
    """:func:`_newton` from the better of the start and the equal split (the problem is convex: the start is only
    where the damped phase begins). Where it nears a kink (a posture whose top eigenvalue is almost double),
    :func:`_kink_newton` on that posture; if the optimum is not on that kink, Newton resumes from a point moved off it,
    a few times at most."""
    q = fobj.quantity
    centre = np.full(G.g, G.b / float(np.sum(G.w)))
    if np.any(centre < G.lo) or np.any(centre > G.hi):
        centre = G.project(centre)
    f_start, f_centre = (fobj.phi(fobj.values(G.r(y))) for y in (y0, centre))
    if f_centre > f_start:
        y0 = centre
    f0 = max(f_start, f_centre)
    its = 0
    kinks = q.k == 2
    skip = np.zeros(q.N, dtype=bool)  # postures whose kink was tried
    for attempt in range(4):
        last = [y0, 0]
        out = _newton(fobj, G, y0, tol, max_iter=max_iter, last=last, stop_at_kink=kinks, f0=f0 if its == 0 else None,
                      skip=skip, early=attempt == 0)
        if out is not None:
            return out[0], out[1], out[2], its + out[3], out[4]
        y, n_it = last
        its += n_it
        if not kinks:
            return None
        ratio = np.where(skip, np.inf, q.isotropy(G.r(y)))
        for p in np.argsort(ratio)[:2]:
            if ratio[p] > 1e-2:
                break
            skip[p] = True
            out = _kink_newton(fobj, G, y, np.array([p]), tol)
            if out is not None:
                return out[0], out[1], out[2], its + out[3], out[4]
        # not on those kinks: resume a little off them (the Hessian does not exist on a kink)
        y0 = y + 1e-3 * (G.inner_point() - y)
    return None


def _kink_newton(fobj: ConcaveObjective, G: DesignSet, y0: np.ndarray, kinks: np.ndarray, tol: float,
                 max_iter: int = 30):
    r"""The optimum on a kink: postures ``kinks`` whose :math:`S_p` is isotropic there (a double top eigenvalue).

    On the manifold :math:`h_p(y) = (a_p - c_p)/2 = 0,\ b_p(y) = 0` their :math:`w_p` equals the smooth
    :math:`\hat w_p = ((a_p + c_p)/2)^{-1/2}`; Newton's method on the KKT system of

    .. math::
        \max 	extstyle\sum_{p 
otin K} c_p w_p + \sum_{p \in K} c_p \hat w_p\quad	ext{s.t.}\quad
        w\cdot y = b,\ h_p = b_p = 0\ (p \in K)

    gives multipliers :math:`(lpha_p, eta_p)`. The subdifferential of :math:`w_p` at the kink is
    :math:`
abla\hat w_p - 	frac12\lambda_p^{-3/2}\{	ildelpha
abla h_p + 	ildeeta
abla b_p :
    	ildelpha^2 + 	ildeeta^2 \le 1\}`, so the multipliers scaled by :math:`2\lambda_p^{3/2}/c_p` inside the unit
    disk give a supergradient of the true objective: its Frank-Wolfe bound certifies the point. ``None`` if the
    iteration fails or the multipliers leave the disk (the optimum is not on this kink)."""
    q, w, geo = fobj.quantity, fobj.weights, fobj.geo
    N = q.N
    rest = np.setdiff1d(np.arange(N), kinks)
    q_rest = q.subset(rest)
    Kk = q.K[kinks]  # (s, m, 2)
    tr = 0.5 * (Kk[:, :, 0] ** 2 + Kk[:, :, 1] ** 2)  # (a + c) / 2 = tr . s
    hh = 0.5 * (Kk[:, :, 0] ** 2 - Kk[:, :, 1] ** 2)  # h = hh . s
    bb = Kk[:, :, 0] * Kk[:, :, 1]  # b = bb . s
    q_hat = _EllipsoidWm(np.sqrt(tr)[:, :, None], q.live)  # w_hat as a task of dimension 1
    s_k = kinks.size
    g = G.g
    y, nu, ab = y0.copy(), 0.0, np.zeros(2 * s_k)

    w_rest, w_kink = w[rest], w[kinks]

    def parts(y):
        r = G.r(y)
        o1 = q_rest.hessians(r, lambda t: _dphi(w_rest, geo, t))
        o2 = q_hat.hessians(r, lambda t: _dphi(w_kink, geo, t))
        if o1 is None or o2 is None:
            return None
        (t1, g1, H1), (t2, g2, H2) = o1, o2
        gr1, Hr1 = _phi_derivatives(w_rest, geo, t1, g1, H1)
        gr2, Hr2 = _phi_derivatives(w_kink, geo, t2, g2, H2)
        gr, Hr = gr1 + gr2, Hr1 + Hr2
        s1, s2 = q._ds_dr(r)
        sv = q._s(r)
        cons = np.concatenate([hh @ sv, bb @ sv])  # (2 s): h_p, then b_p
        C = np.vstack([hh, bb])  # (2 s, m) coefficients in s
        return r, t2, gr, Hr, cons, C * s1, C, s2

    for it in range(1, max_iter + 1):
        out = parts(y)
        if out is None:
            return None
        r, t_hat, gr, Hr, cons, dcons, C, s2 = out
        gy = G.E.T @ gr
        Jc = dcons @ G.E  # (2 s, g): constraint gradients in y
        L = Hr - np.diag(s2 * (ab @ C))  # Hessian of the Lagrangian in r
        Ly = G.E.T @ L @ G.E
        res = np.concatenate([gy - nu * G.w - Jc.T @ ab, [G.w @ y - G.b], cons])
        # converged when each block is small on its own scale: gradients, the budget, the entries of S
        lam_k = t_hat ** -2.0
        if (np.max(np.abs(res[:g])) <= 1e-12 * np.max(np.abs(gy)) and abs(res[g]) <= 1e-13 * G.b
                and np.all(np.abs(cons) <= 1e-12 * np.concatenate([lam_k, lam_k]))):
            break
        n = g + 1 + 2 * s_k
        Jm = np.zeros((n, n))
        Jm[:g, :g] = Ly
        Jm[:g, g] = -G.w
        Jm[:g, g + 1:] = -Jc.T
        Jm[g, :g] = G.w
        Jm[g + 1:, :g] = Jc
        d = _kkt_step(Jm, res)
        if d is None:
            return None
        y, nu, ab = y + d[:g], nu + d[g], ab + d[g + 1:]
        if not G.interior(y):
            return None
    else:
        return None
    # the certificate: a supergradient of the true objective from the scaled multipliers, if they are in the disk
    lam = t_hat ** -2.0  # the double eigenvalue, (a + c) / 2
    cw = _dphi(w_kink, geo, t_hat)
    scale = 2.0 * lam ** 1.5 / cw  # multiplier -> disk coordinates
    disk = np.hypot(ab[:s_k] * scale, ab[s_k:] * scale)
    if np.any(disk > 1.0 + 1e-9):
        return None
    t = q.values(r)
    phi = fobj.phi(t)
    sup = gy - Jc.T @ ab  # = nu w + residual
    fw = float(sup @ (G.knapsack_max(sup) - y))
    if fw > tol * fobj.gap_scale(phi):
        return None
    return y, phi, max(fw, 0.0), it, t


# -- Kelley's cutting planes -----------------------------------------------------------------------------------------

class _Master:
    r"""The cutting-plane master LP :math:`\max\{\tau : \tau - g_k\cdot y \le f_k,\ -h_l\cdot y \le c_l,\
    y \in \mathcal D\}`, in units where the half-ranges and the objective are near 1 (Clarabel's tolerances are
    absolute near 1). The rows :math:`l` are cuts of a concave constraint (a Pareto point's bound on the other
    objective), none by default."""

    def __init__(self, G: DesignSet, f_scale: float):
        self.G = G
        self.ys = G.b / float(np.sum(G.w))  # a typical half-range
        self.fs = f_scale
        g = G.g
        self.cut_g: list[np.ndarray] = []
        self.cut_f: list[float] = []
        self.cut_p: list[int] = []  # posture of each cut (-1: a cut of the aggregate)
        self.con_g: list[np.ndarray] = []  # constraint cuts, scaled like the objective's
        self.con_f: list[float] = []
        fin = np.flatnonzero(np.isfinite(G.hi))
        box = [np.c_[-np.eye(g), np.zeros(g)]]  # -x <= -lo / ys, with y = ys x
        rhs = [-G.lo / self.ys]
        if fin.size:
            box.append(np.c_[np.eye(g)[fin], np.zeros(fin.size)])  # x <= hi / ys
            rhs.append(G.hi[fin] / self.ys)
        self.budget_row = np.r_[G.w * self.ys / G.b, 0.0][None]  # w . y / b = 1
        self.box, self.box_rhs = np.vstack(box), np.concatenate(rhs)
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self.settings.max_iter = 100
        self.duals = np.zeros(0)
        self.vertex = None

    def add(self, grad_y: np.ndarray, f_at: float, y_at: np.ndarray, posture: int = -1,
            constraint: bool = False) -> None:
        """The cut :math:`\\tau \\le f + g\\cdot(y - y_{at})` (unscaled), or with ``constraint`` the cut
        :math:`0 \\le f + g\\cdot(y - y_{at})` of the constraint (``f`` already less its bound); a non-finite one is
        left out."""
        if not (np.isfinite(f_at) and np.all(np.isfinite(grad_y))):
            return
        if constraint:
            self.con_g.append(grad_y * self.ys / self.fs)
            self.con_f.append((f_at - grad_y @ y_at) / self.fs)
            return
        self.cut_g.append(grad_y * self.ys / self.fs)
        self.cut_f.append((f_at - grad_y @ y_at) / self.fs)
        self.cut_p.append(posture)

    def solve(self):
        """``(y, upper_bound)``, or ``None`` when Clarabel does not solve the master."""
        g, nc, nl = self.G.g, len(self.cut_g), len(self.con_g)
        rows = [self.budget_row, np.c_[-np.asarray(self.cut_g), np.ones(nc)]]
        if nl:
            rows.append(np.c_[-np.asarray(self.con_g), np.zeros(nl)])
        A = sp.csc_matrix(np.vstack(rows + [self.box]))
        b = np.concatenate([[1.0], self.cut_f, self.con_f, self.box_rhs])
        cones = [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(nc + nl + self.box.shape[0])]
        q = np.zeros(g + 1)
        q[-1] = -1.0
        P = sp.csc_matrix((g + 1, g + 1))
        # the bound below is valid for any nonnegative duals, so an inaccurate run (nearly parallel cuts late in a
        # run) still gives a valid bound and a usable point; a run that fails outright is retried without
        # equilibration at a looser tolerance (steep cuts next to shallow ones), and only then is it a failure
        for equilibrate, tol in ((True, 1e-13), (False, 1e-10)):
            self.settings.equilibrate_enable = equilibrate
            for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
                setattr(self.settings, name, tol)
            sol = clarabel.DefaultSolver(P, q, A, b, cones, self.settings).solve()
            if str(sol.status) in ("Solved", "AlmostSolved", "InsufficientProgress", "MaxIterations"):
                break
        else:
            log.info("cutting-plane master: Clarabel returned %s", sol.status)
            return None
        x = np.asarray(sol.x)
        z = np.maximum(np.asarray(sol.z), 0.0)
        self.duals = z[1: 1 + nc]
        y = np.clip(x[:g] * self.ys, self.G.lo, self.G.hi)
        if abs(self.G.w @ y - self.G.b) > 1e-12 * self.G.b:  # an inexact run (steep cuts) can leave the budget
            y = self.G.project(y)
        return y, self.bound(self.duals, z[1 + nc: 1 + nc + nl])

    def bound(self, z: np.ndarray, mu: np.ndarray | None = None) -> float:
        r"""An upper bound on the objective from cut weights :math:`z \ge 0` (and :math:`\mu \ge 0` on the constraint
        cuts): the combination :math:`(\sum_k z_k (f_k + g_k\cdot y) + \sum_l \mu_l (c_l + h_l\cdot y)) / \sum_k z_k`
        lies above every cut's minimum wherever the constraint holds, and its maximum over the design set is a
        knapsack. Valid for any weights, so Clarabel's accuracy only affects how tight it is."""
        total = float(np.sum(z))
        if not np.isfinite(total) or total <= 0:
            return np.inf
        zw = z / total
        c = zw @ np.asarray(self.cut_g)
        off = float(zw @ np.asarray(self.cut_f))
        if self.con_g:
            muw = np.asarray(mu) / total
            c, off = c + muw @ np.asarray(self.con_g), off + float(muw @ np.asarray(self.con_f))
        c = c / self.ys  # the combined slope in y (scaled objective units)
        self.vertex = self.G.knapsack_max(c)  # where the combination peaks: a vertex of the design set
        return self.fs * (off + float(c @ self.vertex))

    def binding_postures(self) -> tuple[np.ndarray, np.ndarray]:
        """Postures whose cuts carry the master's duals, and their summed duals (the multipliers of the KKT
        system), largest first."""
        p = np.asarray(self.cut_p)
        keep = (p >= 0) & (self.duals > 1e-9)
        post = np.unique(p[keep])
        mu = np.array([self.duals[keep & (p == k)].sum() for k in post])
        order = np.argsort(-mu)
        return post[order], mu[order]


def _minimax_kkt(q, G: DesignSet, y: np.ndarray, mu: np.ndarray, free: np.ndarray, max_iter: int = 30):
    r"""Newton's method on the KKT system of :math:`\max\tau` s.t. :math:`t_p(y) \ge \tau` (all ``q``'s postures
    binding), :math:`w\cdot y = b`, the groups outside ``free`` held on their bounds:

    .. math::
        \textstyle\sum_p \mu_p\nabla_F t_p = \nu w_F,\quad \sum_p \mu_p = 1,\quad t_p(y) = \tau,\quad
        w\cdot y = b.

    Returns ``y`` (the free groups inside their bounds, multipliers :math:`\mu \ge 0`) or ``None``; the caller
    certifies it with cuts there."""
    s = q.N
    F = np.flatnonzero(free)
    f = F.size
    mu = mu / mu.sum()
    tau = float(np.min(q.values(G.r(y))))
    nu = 0.0
    wF = G.w[F]
    for _ in range(max_iter):
        out = q.hessians(G.r(y), lambda t: mu)
        if out is None:
            return None
        t, gt, Hr = out
        gy = (gt @ G.E)[:, F]  # (s, f)
        Hy = (G.E.T @ Hr @ G.E)[np.ix_(F, F)]
        res = np.concatenate([mu @ gy - nu * wF, [1.0 - mu.sum()], t - tau, [G.w @ y - G.b]])
        # converged when each block is small on its own scale: gradients, multipliers, values, the budget
        if (np.max(np.abs(res[:f])) <= 1e-12 * np.max(np.abs(gy)) and abs(res[f]) <= 1e-13
                and np.max(np.abs(t - tau)) <= 1e-13 * np.max(np.abs(t)) and abs(res[-1]) <= 1e-13 * G.b):
            break
        n = f + 1 + s + 1
        Jm = np.zeros((n, n))
        iy, it_, imu, inu = slice(0, f), f, slice(f + 1, f + 1 + s), f + 1 + s
        Jm[iy, iy] = Hy
        Jm[iy, imu] = gy.T
        Jm[iy, inu] = -wF
        Jm[it_, imu] = -1.0
        Jm[imu, iy] = gy
        Jm[imu, it_] = -1.0
        Jm[inu, iy] = wF
        d = _kkt_step(Jm, res)
        if d is None:
            return None
        y = y.copy()
        y[F] += d[iy]
        tau, mu, nu = tau + d[it_], mu + d[imu], nu + d[inu]
        if G.on_bound(y)[F].any() or np.any(y < G.lo) or np.any(y > G.hi):
            return None
    else:
        return None
    return y if np.all(mu >= -1e-9) else None


def _kelley(fobj: ConcaveObjective, G: DesignSet, y0: np.ndarray, tol: float, max_iter: int = 200):
    """Kelley's method: ``(y, phi, gap, master solves)`` or ``None`` when the gap is not reached. A worst case adds
    up to ``band`` postures a round: all rows of a polytope's posture (exact), one tangent of an ellipsoid's."""
    q, agg, geo = fobj.quantity, fobj.aggregate, fobj.geo
    centre = G.inner_point()

    def evaluate(y):
        r = G.r(y)
        t = q.values(r)
        return r, t, fobj.phi(t)

    def usable(r, t):
        # a well-scaled cut: w_m vanishes with an infinite gradient at a live zero half-range, and so does log t at
        # t = 0; steep cuts stall the master, so such points are cut nearer the middle
        if ell and not np.all(r[q.live] > 1e-3 * ys):
            return False
        if geo:
            return bool(np.min(t) > 0 and np.min(t) > 1e-3 * t_ref)
        return bool(np.isfinite(np.min(t)))

    ell = isinstance(q, _EllipsoidWm)
    ys = G.b / float(np.sum(G.w))
    exact_rows = isinstance(q, _PiecewiseLinear)
    band = 8 if exact_rows else 2
    r, t, F = evaluate(y0)
    t_ref = max(float(np.median(t)), 0.0)  # typical index at the start (0 if it cannot hold the arm)
    master = _Master(G, 1.0 if geo else max(abs(F), 1e-300))  # log values are O(1) already
    best_y, best, best_ok = y0.copy(), F, usable(r, t)
    y, tried, ub, stall = y0.copy(), set(), np.inf, 0
    pull = _PullIn(G)

    def usable_at(yt):
        ev = evaluate(yt)
        return ev if usable(ev[0], ev[1]) else None

    for it in range(1, max_iter + 1):
        if not usable(r, t):
            # cut between the master's point and a usable one instead: the best design so far, or the middle
            out = pull(y, best_y if best_ok else centre, usable_at)
            if out is None:
                return None  # no usable point to cut from
            y, (r, t, F) = out
        if F > best:
            best, best_y, best_ok = F, y.copy(), usable(r, t)
        if agg == "min":
            # the postures below the master's bound: their exact rows (polytopes) or tangent cuts, lowest first
            low = np.argsort(t, kind="stable")[:band]
            low = low[t[low] < ub] if np.isfinite(ub) else low
            if exact_rows:
                for p in low:
                    for i in range(q.C.shape[1]):
                        master.add(q.C[p, i] @ G.E, float(q.e[p, i] + q.C[p, i] @ r), y, int(p))
            else:
                tl, gl = q.subset(low).grads(r)
                for p, tp, gp in zip(low, tl, gl):
                    master.add(gp @ G.E, float(tp), y, int(p))
        else:
            t, gt = q.grads(r)
            master.add(fobj.dphi(t) @ gt @ G.E, F, y)
        out = master.solve()
        if out is None:
            return None
        y, ub_new = out
        stall = stall + 1 if ub_new >= ub - 1e-12 * max(abs(ub_new), 1e-300) else 0
        ub = min(ub, ub_new)
        if stall >= 25:  # the bound has not moved in 25 rounds (cuts that cannot reach the master's point)
            log.info("cutting planes stalled at gap %.3g", ub - best)
            return None
        if ub - best <= tol * fobj.gap_scale(best):
            # an optimum at a vertex of the design set (e.g. a support objective) is that vertex exactly, where the
            # master's interior-point answer is only near it
            _, _, Fv = evaluate(master.vertex)
            if Fv > best:
                best, best_y = Fv, master.vertex.copy()
            return best_y, best, max(ub - best, 0.0), it, None
        if agg == "min" and q.smooth and ub - best <= 1e-3 * abs(best):
            post, mu = master.binding_postures()
            key = tuple(sorted(post.tolist()))
            if post.size and key not in tried:
                tried.add(key)
                yk = _minimax_kkt(q.subset(post), G, best_y, mu, ~G.on_bound(best_y))
                if yk is not None:  # cut the binding postures at the KKT point: the next master closes the gap
                    y = yk
        r, t, F = evaluate(y)
    log.info("cutting planes stopped at %d master solves with gap %.3g", max_iter, ub - best)
    return None


class _PullIn:
    """Where a master point gives no usable cut (steep, or off where the function vanishes): the first usable point
    on the way to an anchor, starting half way and nearer the master's point each time the master returns the same
    point. Any point gives a valid cut; only its usefulness changes."""

    def __init__(self, G: DesignSet):
        self.atol, self.last, self.theta = 1e-9 * G.b, None, 0.5

    def __call__(self, y: np.ndarray, anchor: np.ndarray, cut):
        """``(point, cut(point))`` for the first point where ``cut`` is not ``None``, or ``None``."""
        same = self.last is not None and np.allclose(y, self.last, rtol=0, atol=self.atol)
        self.last, self.theta = y.copy(), (self.theta / 8 if same else 0.5)
        for _ in range(60):
            yt = y + self.theta * (anchor - y)
            c = cut(yt)
            if c is not None:
                return yt, c
            if self.theta == 1.0:
                return None
            self.theta = min(1.0, 2 * self.theta)
        return None


def _farthest(a: np.ndarray, b: np.ndarray, ok) -> np.ndarray:
    """The point of the segment from ``a`` (where ``ok`` holds) toward ``b`` farthest from ``a`` where ``ok`` still
    holds, by bisection (``ok`` holds on an interval from ``a``: a superlevel set of a concave function)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(a + mid * (b - a)) else (lo, mid)
    return a + lo * (b - a)


def _fast_parts(space: DesignSpace, objectives, data: PostureData) -> list[ConcaveObjective] | None:
    """The :class:`ConcaveObjective` of each objective, or ``None`` if one is outside the fast path or has
    gravity-holding conditions beyond the design set's."""
    if any(fast_support(space, o, data) is not None for o in objectives):
        return None
    parts = [concave_objective(o, data, space.start.alignment, space.centre_ratio) for o in objectives]
    return parts if all(_holds_everywhere(space.design_set, f.hold) for f in parts) else None


def _log_cut(fobj: ConcaveObjective, r: np.ndarray, floor: float, ys: float):
    """:func:`_log_aggregate`, or ``None`` where its cut would be steep: the value below ``floor``, or a live actuator
    of an ellipsoid term below 1e-3 of the typical half-range ``ys``."""
    q = fobj.quantity
    if isinstance(q, _EllipsoidWm) and not np.all(r[q.live] > 1e-3 * ys):
        return None
    o = _log_aggregate(fobj, r)
    return o if o is not None and o[0] >= floor else None


def _master_round(master, ub: float, stall: int):
    """Solve a master LP: ``(its point, the best bound so far, rounds in a row without progress)``, or ``None``."""
    out = master.solve()
    if out is None:
        return None
    y, ub_new = out
    stall = stall + 1 if ub_new >= ub - 1e-12 * max(abs(ub_new), 1.0) else 0
    return y, min(ub, ub_new), stall


def _log_aggregate(fobj: ConcaveObjective, r: np.ndarray):
    """``log F`` of an aggregate and a supergradient in the half-ranges, or ``None`` where ``F <= 0``."""
    q = fobj.quantity
    if isinstance(q, _EllipsoidWm) and np.any(r[q.live] <= 0):
        return None  # w_m = 0 there
    with np.errstate(divide="ignore", invalid="ignore"):
        t, gt = q.grads(r)
        if fobj.aggregate == "min":
            p = int(np.argmin(t))
            val, grad = (np.log(t[p]), gt[p] / t[p]) if t[p] > 0 else (-np.inf, None)
        elif fobj.geo:
            w = fobj.weights
            val = fobj.phi(t)
            grad = np.where(w > 0, w / np.where(w > 0, t, 1.0), 0.0) @ gt if np.isfinite(val) else None
        else:
            f = float(fobj.weights @ t)
            val, grad = (np.log(f), (fobj.weights @ gt) / f) if f > 0 else (-np.inf, None)
    if not np.isfinite(val) or grad is None or not np.all(np.isfinite(grad)):
        return None
    return float(val), grad


def solve_fast_combined(space: DesignSpace, objective: CombinedObjective, data: PostureData, reference,
                        *, tol: float = GAP_RTOL, max_iter: int = 300) -> tuple[np.ndarray, float, float, int] | None:
    r""":math:`\max_{r \in \mathcal D} \sum_i \lambda_i \log(f_i(r) / f_i^{ref})` (concave: each :math:`f_i` is one of
    the fast path's concave objectives) by Kelley's cutting planes on one aggregate cut, with the master LP's certified
    bound: ``(r, value, upper_bound, master solves)``, or ``None`` (a term outside the fast path, a stall, or no
    usable point). ``reference`` holds the :math:`f_i^{ref}` (the start's values)."""
    parts = _fast_parts(space, objective.objectives, data)
    if parts is None:
        return None
    G = space.design_set
    lam = np.asarray(objective.lambdas, dtype=float)
    log_ref = np.log(np.asarray(reference, dtype=float))
    ys = G.b / float(np.sum(G.w))

    def evaluate(y):
        """The objective and its supergradient at ``y``, or ``None`` where a cut would be steep (a term below 1e-3 of
        its reference: :func:`_log_cut`)."""
        out = [_log_cut(f, G.r(y), lr + np.log(1e-3), ys) for f, lr in zip(parts, log_ref)]
        if any(o is None for o in out):
            return None
        return (float(sum(li * (o[0] - lr) for li, o, lr in zip(lam, out, log_ref))),
                sum(li * o[1] for li, o in zip(lam, out)))

    centre = G.inner_point()
    master, pull = _Master(G, 1.0), _PullIn(G)
    y = G.start.copy()
    best_y, best, ub, stall = None, -np.inf, np.inf, 0
    for it in range(1, max_iter + 1):
        ev = evaluate(y)
        if ev is None:  # a term (nearly) vanishes here: cut nearer the best point or the middle instead
            out = pull(y, best_y if best_y is not None else centre, evaluate)
            if out is None:
                return None
            y, ev = out
        F, g = ev
        if F > best:
            best, best_y = F, y.copy()
        master.add(g @ G.E, F, y)
        out = _master_round(master, ub, stall)
        if out is None:
            return None
        y, ub, stall = out
        if ub - best <= tol * max(abs(best), 1.0):
            ev = evaluate(master.vertex)
            if ev is not None and ev[0] > best:
                best, best_y = ev[0], master.vertex.copy()
            return G.r(best_y), best, max(ub, best), it
        if stall >= 25:
            log.info("cutting planes (combined) stalled at gap %.3g", ub - best)
            return None
    log.info("cutting planes (combined) stopped at %d master solves with gap %.3g", max_iter, ub - best)
    return None


def solve_fast_constrained(space: DesignSpace, objective: Objective, constraint: Objective, data: PostureData,
                           epsilon: float, r_a: np.ndarray, r_b: np.ndarray, *, tol: float = GAP_RTOL,
                           max_iter: int = 300):
    r""":math:`\max f_a(r)` s.t. :math:`f_b(r) \ge \varepsilon`, :math:`r \in \mathcal D` (a point of an
    epsilon-constraint Pareto front), by Kelley's method on :math:`\log f_a` with cuts of :math:`\log f_b` as
    constraints: ``(r, log f_a(r), upper bound on log f_a, master solves)`` or ``None``. ``r_a`` and ``r_b`` are the
    single-objective optima (:math:`f_b(r_b) > \varepsilon`). The anchor is the point of the segment from ``r_b`` to
    ``r_a`` where :math:`\log f_b` is half way between its maximum and :math:`\log\varepsilon`: strictly feasible, and
    away from the vanishing actuators an optimum of b may have. Each master point is pulled toward it until it meets
    the bound, which gives the feasible designs whose best is returned."""
    parts = _fast_parts(space, (objective, constraint), data)
    if parts is None:
        return None
    fa, fb = parts
    G = space.design_set
    first = [g[0] for g in space.groups]
    ya, yb = np.asarray(r_a, dtype=float)[first], np.asarray(r_b, dtype=float)[first]
    top, la = _log_aggregate(fb, G.r(yb)), _log_aggregate(fa, G.r(ya))
    if top is None or la is None or epsilon <= 0 or not top[0] > np.log(epsilon):
        return None
    leps = float(np.log(epsilon))
    floor_a = la[0] + np.log(1e-3)  # cuts below 1e-3 of f_a's maximum would be steep
    ys = G.b / float(np.sum(G.w))

    def above(level):
        def ok(y):
            o = _log_aggregate(fb, G.r(y))
            return o is not None and o[0] >= level
        return ok

    feasible = above(leps)
    anchor = _farthest(yb, ya, above(0.5 * (leps + top[0])))

    def repair(y):
        """The point nearest y on the segment to the anchor that meets the bound."""
        return y if feasible(y) else _farthest(anchor, y, feasible)

    def cuts(pt):
        """Both cuts at ``pt``, or ``None`` where one would be steep (:func:`_log_cut`)."""
        r = G.r(pt)
        oa_, ob_ = _log_cut(fa, r, floor_a, ys), _log_cut(fb, r, -np.inf, ys)
        return None if oa_ is None or ob_ is None else (oa_, ob_)

    master, pull = _Master(G, 1.0), _PullIn(G)
    at_anchor = _log_aggregate(fa, G.r(anchor))
    best_y, best, ub, stall = anchor.copy(), (at_anchor[0] if at_anchor else -np.inf), np.inf, 0
    y = repair(G.start.copy())
    for it in range(1, max_iter + 1):
        c = cuts(y)
        if c is None:  # cut between the master's point and the anchor instead
            out = pull(y, anchor, cuts)
            if out is None:
                return None
            y, c = out
        for pt in (y, repair(y)):
            cp_ = c if pt is y else cuts(pt)
            if cp_ is None:
                continue
            (va, ga), (vb, gb) = cp_
            master.add(ga @ G.E, va, pt)
            master.add(gb @ G.E, vb - leps, pt, constraint=True)
            if vb >= leps and va > best:
                best, best_y = va, pt.copy()
        out = _master_round(master, ub, stall)
        if out is None:
            return None
        y, ub, stall = out
        if ub - best <= tol * max(abs(best), 1.0):
            return G.r(best_y), best, max(ub, best), it
        if stall >= (5 if ub - best <= 1e3 * tol * max(abs(best), 1.0) else 25):
            break
    # not at the gap: with a bound near its top the feasible set is a sliver the cuts close on slowly; the best
    # feasible design is still certified to its gap, which the caller may accept
    log.info("cutting planes (epsilon %.6g) stopped at gap %.3g", epsilon, ub - best)
    return G.r(best_y), best, max(ub, best), it


# -- entry point -----------------------------------------------------------------------------------------------------

def _holds_everywhere(G: DesignSet, hold) -> bool:
    """Whether every design of ``G`` meets the rows ``(e, C)`` of ``hold``, ``e + C r >= 0`` (``None``: no rows):
    their minimum over the design set is a knapsack in the group variables."""
    if hold is None:
        return True
    e, C = hold
    Cg = C @ G.E
    return all(ei + c @ G.knapsack_max(-c) >= -1e-12 for ei, c in zip(e, Cg))


def solve_fast(space: DesignSpace, objective: Objective, data: PostureData, *, fobj: ConcaveObjective | None = None,
               tol: float = GAP_RTOL, max_iter: int = 200) -> FastSolution | None:
    r"""Maximise a concave split objective over the design set with a certified gap, or ``None`` (see the module).

    .. math::
        F(r^\star) \le \max_{r \in \mathcal D} F(r) \le F(r^\star) + \text{gap}

    Parameters
    ----------
    space : free limits on a budget, fixed alignment (:func:`fast_support` says what is handled).
    objective, data : the objective and the (non-singular) posture data.
    fobj : its :class:`ConcaveObjective`, if already built.
    tol : relative gap at which to stop; ``max_iter`` the limit of cutting-plane master solves.
    """
    t0 = time.perf_counter()
    if fast_support(space, objective, data) is not None:
        return None
    fobj = fobj or concave_objective(objective, data, space.start.alignment, space.centre_ratio)
    G = space.design_set
    if not _holds_everywhere(G, fobj.hold):
        return None  # conditions beyond the design set's: the cvxpy formulation takes them as constraints
    y0 = G.start.copy()
    out, method = None, "newton"
    q = fobj.quantity
    if q.smooth and fobj.aggregate != "min" and np.all(q.live):
        out = _smooth(fobj, G, y0, tol, max_iter=min(max_iter, 60))
    if out is None:
        method = "cutting-plane"
        out = _kelley(fobj, G, y0, tol, max_iter=max_iter)
    if out is None:
        return None
    y, phi, gap, it, t = out
    r = G.r(y)
    if t is None:
        t = fobj.values(r)
    value = fobj.value(r, t)
    ub = float(np.exp(phi + gap)) if fobj.aggregate == "geomean" else phi + gap
    ub = max(ub, value)
    return FastSolution(r, value, ub, t, ub - value, (ub - value) / max(abs(value), 1e-300), method, it,
                        time.perf_counter() - t0)
