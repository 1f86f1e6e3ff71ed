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

from manipulability import _gram2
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
        self.last_isotropy: np.ndarray | None = None  # (N,) of the last Hessian evaluation (k = 2), see isotropy()
        self.all_live = bool(np.all(self.live))
        if self.k == 1:
            self.Ktr = K[:, :, 0] ** 2
        elif self.k == 2:
            k1, k2 = K[:, :, 0] ** 2, K[:, :, 1] ** 2
            self.K3 = np.stack([0.5 * (k1 + k2), 0.5 * (k1 - k2), K[:, :, 0] * K[:, :, 1]])  # (3, N, m)
            self.Ktr, self.Kd, self.Kb = self.K3

    def subset(self, idx) -> "_EllipsoidWm":
        """The same quantity at the postures ``idx``."""
        return _EllipsoidWm(self.K[idx], self.live)

    def _s(self, r):
        """:math:`s_j = r_j^{-2}` (0 for a dead actuator)."""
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
        """h, b, rho and the top eigenvalue of S per posture (k = 2; :func:`manipulability._gram2.top_eigenvalue`)."""
        abar, h, b = self.K3 @ s
        lam, rho = _gram2.top_eigenvalue(abar, h, b)
        return h, b, rho, lam

    def _S(self, s) -> np.ndarray:
        r""":math:`S = \sum_j s_j k_j k_j^T` per posture (N, k, k)."""
        return np.einsum("pja,j,pjb->pab", self.K, s, self.K)

    def isotropy(self, r) -> np.ndarray:
        r""":math:`(\lambda_1 - \lambda_2) / \lambda_1` of :math:`S` per posture (k = 2): 0 at a kink of
        :math:`w_m`."""
        _, _, rho, lam = self._eig2(self._s(r))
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
        return np.linalg.eigvalsh(self._S(s))[:, -1] ** -0.5

    def _lam_ds(self, s):
        r"""Top eigenvalue (N,) and :math:`\partial\lambda/\partial s` (N, m); with h, b, rho for k = 2."""
        if self.k == 1:
            return self.Ktr @ s, self.Ktr, None
        h, b, rho, lam = self._eig2(s)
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
            ev, V = np.linalg.eigh(self._S(s))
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
    quantity: "_EllipsoidWm | _PiecewiseLinear"
    weights: np.ndarray  # (N,) posture weights of the mean, weighted mean and geometric mean
    hold: tuple | None = None  # rows e + C r >= 0 the design must meet (optimize._prepare.FacetData.hold)
    _last: list = field(default_factory=lambda: [None, None], repr=False)  # the last (r, values)
    aggregate: str = field(init=False)  # "mean", "min" or "geomean"
    geo: bool = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "aggregate", self.objective.posture_aggregate)
        object.__setattr__(self, "geo", self.aggregate == "geomean")

    def values(self, r) -> np.ndarray:
        """The index per posture (N,) at half-ranges ``r`` (the last call's is kept)."""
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
        r""":math:`\partial\phi/\partial t_p` (N,): the weights, or ``w / t`` for the log of the geometric mean."""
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
    """The :class:`ConcaveObjective` of ``objective`` for a fixed alignment (n, m), or ``A(q)`` (N, n, m) per posture
    (and centre ratios, for polytopes)."""
    o = objective
    A = np.asarray(alignment, dtype=float)
    rho = np.zeros(A.shape[-1]) if centre_ratio is None else np.asarray(centre_ratio, dtype=float)
    hold = None
    q: _EllipsoidWm | _PiecewiseLinear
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

def _newton(fobj: ConcaveObjective, design_set: DesignSet, y0: np.ndarray, tol: float, max_iter: int = 60, last=None,
            stop_at_kink: bool = False, f0: float | None = None, skip=None, early: bool = False):
    """Newton's method on the budget plane for a smooth concave aggregate: ``(y, phi, bound, iterations)`` with
    ``phi`` the maximised function (F, or log F for the geometric mean) and ``bound`` the Frank-Wolfe gap, or ``None``
    if it cannot finish inside the bounds or at a smooth point (the caller then tries :func:`_kink_newton` from
    ``last[0]``, the last iterate, and then cutting planes). With ``stop_at_kink`` it also stops as soon as a
    posture's ellipse is nearly a circle (isotropy below 1e-4, or with ``early`` below 1e-2 and halving; postures in
    the boolean mask ``skip`` excepted), where Newton's quadratic model stops being one. (One loop of about 60 lines:
    the free groups, the trust in full steps and the isotropy carry over from step to step.)"""
    q = fobj.quantity
    assert isinstance(q, _EllipsoidWm)
    scale = fobj.gap_scale

    def phi(y):
        return fobj.phi(q.values(design_set.r(y)))

    y, f = y0.copy(), (phi(y0) if f0 is None else f0)
    free = ~design_set.on_bound(y)  # groups Newton moves; a bound that blocks two steps in a row fixes its group
    Z = design_set.Z if free.all() else design_set.basis(free)
    at_bound, near, trusted, iso_prev = 0, False, True, np.inf
    for it in range(1, max_iter + 1):
        if last is not None:
            last[:] = [y, it]
        if near:  # after a small Newton step the bound is likely met: check it with the gradient alone first
            t, gt = q.grads(design_set.r(y))
            f = fobj.phi(t)
            fw = design_set.frank_wolfe_gap(y, fobj.dphi(t) @ gt)[1]
            if fw <= tol * scale(f):
                return y, f, max(fw, 0.0), it, t
        out = q.hessians(design_set.r(y), fobj.dphi)
        if out is None:
            return None
        t, gt, Hr = out
        f_prev, f = f, fobj.phi(t)
        trusted = trusted and not f < f_prev - 1e-12 * abs(f_prev)  # else a step lost ground: check every one
        gr, Hr = _phi_derivatives(fobj.weights, fobj.geo, t, gt, Hr)
        gy, fw = design_set.frank_wolfe_gap(y, gr)  # phi* <= phi(y) + fw, over the whole design set
        if fw <= tol * scale(f):
            return y, f, max(fw, 0.0), it, t
        if stop_at_kink:
            assert q.last_isotropy is not None  # set by every Hessian of a 2-D task
            iso = float(np.min(np.where(skip, np.inf, q.last_isotropy)))
            if _into_kink(iso, iso_prev, it, early):
                return None
            iso_prev = iso
        direction = _newton_direction(Z, gy, Hr if design_set.identity else design_set.E.T @ Hr @ design_set.E)
        if direction is None:
            return None
        dy, dec = direction
        near = dec <= 1e-3 * np.sqrt(tol) * scale(f)  # quadratic convergence: the next bound ~ dec^2
        to_bound = design_set.step_to_bound(y, dy)
        at_bound = at_bound + 1 if to_bound <= 1.0 else 0  # a step that would cross a bound goes half way
        if at_bound > 1:  # twice in a row: stop on the bound and fix its group
            y_b = y + to_bound * dy
            f_b = phi(y_b)
            if f_b >= f:
                y, f = y_b, f_b
                free = free & ~design_set.on_bound(y)
                Z = design_set.basis(free)
                at_bound, near = 0, False
                continue
        moved = _damped_step(phi, y, f, dy, dec, min(1.0, 0.5 * to_bound), trusted, scale(f), design_set.b)
        if moved is None:
            return None
        y, f = moved
    return None


def _into_kink(iso: float, iso_prev: float, it: int, early: bool) -> bool:
    """At a kink (the roundest posture's isotropy below 1e-4), or (``early``) heading into one: still short of the
    bound after three steps while that isotropy keeps halving, the linear convergence of Newton's method at a kink."""
    return iso < 1e-4 or (early and it >= 3 and iso < 1e-2 and iso < 0.5 * iso_prev)


def _newton_direction(Z: np.ndarray, gy: np.ndarray, Hy: np.ndarray):
    """The Newton step ``dy`` in the directions ``Z`` and its decrement squared ``dec`` (the predicted increase is
    ``dec / 2``), or ``None`` where no direction is left or the reduced Hessian is not negative definite."""
    if Z.shape[1] == 0:  # every group fixed and still no certificate
        return None
    gz, Hz = Z.T @ gy, Z.T @ Hy @ Z
    dz = _solve_small(Hz, -gz)
    if dz is None:
        return None
    dec = float(gz @ dz)
    if not np.all(np.isfinite(dz)) or dec <= 0:
        return None
    return Z @ dz, dec


def _damped_step(phi, y, f, dy, dec, step, trusted, f_scale, budget):
    """The next iterate ``(y, phi(y))`` along the Newton step ``dy`` of decrement ``dec``, at most ``step``, or
    ``None``. In the quadratic phase the full step (its value is checked by the next evaluation, and the bound);
    else a line search: phi is concave along dy, with slope dec at 0. Try the step; where it gains less than half the
    model's prediction, fit a parabola through phi(0), the slope and phi(step) and try its maximum too (then
    backtrack); the better point wins."""
    if dec <= 1e-13 * f_scale and np.all(step * np.abs(dy) <= 1e-15 * budget):
        return None  # no move left and still no certificate
    if step == 1.0 and trusted and dec <= 1e-6 * f_scale:
        return y + dy, f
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
    return y + step * dy, f_new


def _solve_small(H: np.ndarray, rhs: np.ndarray):
    """``H^-1 rhs`` for a small symmetric matrix (closed form up to 2 x 2), or ``None`` if it is singular or the
    answer is not finite."""
    n = rhs.size
    if n == 1:
        return rhs / H[0, 0] if H[0, 0] != 0 else None
    if n == 2:
        det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
        if det == 0 or not np.isfinite(det):
            return None
        return np.array([H[1, 1] * rhs[0] - H[0, 1] * rhs[1], H[0, 0] * rhs[1] - H[1, 0] * rhs[0]]) / det
    try:
        x = np.linalg.solve(H, rhs)
    except np.linalg.LinAlgError:
        return None
    return x if np.all(np.isfinite(x)) else None


def _smooth(fobj: ConcaveObjective, design_set: DesignSet, y0: np.ndarray, tol: float, max_iter: int):
    """:func:`_newton` from the better of the start and the equal split (the problem is convex: the start is only
    where the damped phase begins). Where it nears a kink (a posture whose top eigenvalue is almost double),
    :func:`_kink_newton` on that posture; if the optimum is not on that kink, Newton resumes from a point moved off it,
    a few times at most."""
    q = fobj.quantity
    assert isinstance(q, _EllipsoidWm)
    centre = np.full(design_set.n_groups, design_set.typical)
    if np.any(centre < design_set.lo) or np.any(centre > design_set.hi):
        centre = design_set.project(centre)
    f_start, f_centre = (fobj.phi(fobj.values(design_set.r(y))) for y in (y0, centre))
    if f_centre > f_start:
        y0 = centre
    f0 = max(f_start, f_centre)
    its = 0
    kinks = q.k == 2
    skip = np.zeros(q.N, dtype=bool)  # postures whose kink was tried
    for attempt in range(4):
        last: list = [y0, 0]
        out = _newton(fobj, design_set, y0, tol, max_iter=max_iter, last=last, stop_at_kink=kinks,
                      f0=f0 if its == 0 else None, skip=skip, early=attempt == 0)
        if out is not None:
            return out[0], out[1], out[2], its + out[3], out[4]
        y, n_it = last
        its += n_it
        if not kinks:
            return None
        ratio = np.where(skip, np.inf, q.isotropy(design_set.r(y)))
        for p in np.argsort(ratio)[:2]:
            if ratio[p] > 1e-2:
                break
            skip[p] = True
            out = _kink_newton(fobj, design_set, y, np.array([p]), tol)
            if out is not None:
                return out[0], out[1], out[2], its + out[3], out[4]
        # not on those kinks: resume a little off them (the Hessian does not exist on a kink)
        y0 = y + 1e-3 * (design_set.inner_point() - y)
    return None


def _kink_newton(fobj: ConcaveObjective, design_set: DesignSet, y0: np.ndarray, kinks: np.ndarray, tol: float,
                 max_iter: int = 30):
    r"""The optimum on a kink: postures ``kinks`` whose :math:`S_p` is isotropic there (a double top eigenvalue).

    On the manifold :math:`h_p(y) = (a_p - c_p)/2 = 0,\ b_p(y) = 0` their :math:`w_p` equals the smooth
    :math:`\hat w_p = ((a_p + c_p)/2)^{-1/2}`; Newton's method on the KKT system of

    .. math::
        \max \textstyle\sum_{p \notin K} c_p w_p + \sum_{p \in K} c_p \hat w_p\quad\text{s.t.}\quad
        w\cdot y = b,\ h_p = b_p = 0\ (p \in K)

    gives multipliers :math:`(\alpha_p, \beta_p)`. The subdifferential of :math:`w_p` at the kink is
    :math:`\nabla\hat w_p - \frac12\lambda_p^{-3/2}\{\tilde\alpha\nabla h_p + \tilde\beta\nabla b_p :
    \tilde\alpha^2 + \tilde\beta^2 \le 1\}`, so the multipliers scaled by :math:`2\lambda_p^{3/2}/c_p` inside the unit
    disk give a supergradient of the true objective: its Frank-Wolfe bound certifies the point. ``None`` if the
    iteration fails or the multipliers leave the disk (the optimum is not on this kink)."""
    q, w, geo = fobj.quantity, fobj.weights, fobj.geo
    assert isinstance(q, _EllipsoidWm)
    rest = np.setdiff1d(np.arange(q.N), kinks)
    q_rest = q.subset(rest)
    tr, hh, bb = q.K3[:, kinks]  # (s, m) each: (a + c) / 2 = tr . s, h = hh . s, b = bb . s
    q_hat = _EllipsoidWm(np.sqrt(tr)[:, :, None], q.live)  # w_hat as a task of dimension 1
    ng, E = design_set.n_groups, design_set.E
    y, nu, ab = y0.copy(), 0.0, np.zeros(2 * kinks.size)
    w_rest, w_kink = w[rest], w[kinks]

    def parts(y):
        r = design_set.r(y)
        o1 = q_rest.hessians(r, lambda t: _dphi(w_rest, geo, t))
        o2 = q_hat.hessians(r, lambda t: _dphi(w_kink, geo, t))
        if o1 is None or o2 is None:
            return None
        (t1, g1, H1), (t2, g2, H2) = o1, o2
        gr1, Hr1 = _phi_derivatives(w_rest, geo, t1, g1, H1)
        gr2, Hr2 = _phi_derivatives(w_kink, geo, t2, g2, H2)
        s1, s2 = q._ds_dr(r)
        sv = q._s(r)
        cons = np.concatenate([hh @ sv, bb @ sv])  # (2 s): h_p, then b_p
        C = np.vstack([hh, bb])  # (2 s, m) coefficients in s
        return t2, gr1 + gr2, Hr1 + Hr2, cons, C * s1, C, s2

    for it in range(1, max_iter + 1):
        out = parts(y)
        if out is None:
            return None
        t_hat, gr, Hr, cons, dcons, C, s2 = out
        gy = E.T @ gr
        Jc = dcons @ E  # (2 s, ng): constraint gradients in y
        res = np.concatenate([gy - nu * design_set.w - Jc.T @ ab, [design_set.w @ y - design_set.b], cons])
        # converged when each block is small on its own scale: gradients, the budget, the entries of S
        lam_k = t_hat ** -2.0
        if (np.max(np.abs(res[:ng])) <= 1e-12 * np.max(np.abs(gy)) and abs(res[ng]) <= 1e-13 * design_set.b
                and np.all(np.abs(cons) <= 1e-12 * np.concatenate([lam_k, lam_k]))):
            return _kink_certificate(fobj, design_set, y, gy - Jc.T @ ab, ab, t_hat, w_kink, tol, it)
        Ly = E.T @ (Hr - np.diag(s2 * (ab @ C))) @ E  # Hessian of the Lagrangian
        rows = np.vstack([design_set.w, Jc])  # the budget and the kink conditions
        d = _solve_small(np.block([[Ly, -rows.T], [rows, np.zeros((len(rows), len(rows)))]]), -res)
        if d is None:
            return None
        y, nu, ab = y + d[:ng], nu + d[ng], ab + d[ng + 1:]
        if not design_set.interior(y):
            return None
    return None


def _kink_certificate(fobj: ConcaveObjective, design_set: DesignSet, y, sup, ab, t_hat, w_kink, tol: float,
                      it: int):
    """The result of :func:`_kink_newton` at its KKT point ``y``, or ``None``: the multipliers ``ab``, scaled, give a
    supergradient ``sup`` of the true objective if they are inside the unit disk; its Frank-Wolfe bound must meet
    ``tol``."""
    s_k = t_hat.size
    lam = t_hat ** -2.0  # the double eigenvalue, (a + c) / 2
    scale = 2.0 * lam ** 1.5 / _dphi(w_kink, fobj.geo, t_hat)  # multiplier -> disk coordinates
    disk = np.hypot(ab[:s_k] * scale, ab[s_k:] * scale)
    if np.any(disk > 1.0 + 1e-9):
        return None
    t = fobj.quantity.values(design_set.r(y))
    phi = fobj.phi(t)
    fw = float(sup @ (design_set.knapsack_max(sup) - y))  # sup = nu w + residual
    if fw > tol * fobj.gap_scale(phi):
        return None
    return y, phi, max(fw, 0.0), it, t


# -- Kelley's cutting planes -----------------------------------------------------------------------------------------

class _Master:
    r"""The cutting-plane master LP :math:`\max\{\tau : \tau - g_k\cdot y \le f_k,\ -h_l\cdot y \le c_l,\
    y \in \mathcal D\}`, in units where the half-ranges and the objective are near 1 (Clarabel's tolerances are
    absolute near 1). The rows :math:`l` are cuts of a concave constraint (a Pareto point's bound on the other
    objective), none by default."""

    def __init__(self, design_set: DesignSet, f_scale: float):
        self.design_set = design_set
        self.ys = design_set.typical
        self.fs = f_scale
        ng = design_set.n_groups
        self.cut_g: list[np.ndarray] = []
        self.cut_f: list[float] = []
        self.cut_p: list[int] = []  # posture of each cut (-1: a cut of the aggregate)
        self.con_g: list[np.ndarray] = []  # constraint cuts, scaled like the objective's
        self.con_f: list[float] = []
        fin = np.flatnonzero(np.isfinite(design_set.hi))
        box = [np.c_[-np.eye(ng), np.zeros(ng)]]  # -x <= -lo / ys, with y = ys x
        rhs = [-design_set.lo / self.ys]
        if fin.size:
            box.append(np.c_[np.eye(ng)[fin], np.zeros(fin.size)])  # x <= hi / ys
            rhs.append(design_set.hi[fin] / self.ys)
        self.budget_row = np.r_[design_set.w * self.ys / design_set.b, 0.0][None]  # w . y / b = 1
        self.box, self.box_rhs = np.vstack(box), np.concatenate(rhs)
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self.settings.max_iter = 100
        self.duals = np.zeros(0)
        self.vertex: np.ndarray = design_set.lo.copy()  # where the last bound peaks (a vertex of the design set)

    def add(self, grad_y: np.ndarray, f_at: float, y_at: np.ndarray, posture: int = -1,
            constraint: bool = False) -> None:
        r"""The cut :math:`\tau \le f + g\cdot(y - y_{at})` (unscaled), or with ``constraint`` the cut
        :math:`0 \le f + g\cdot(y - y_{at})` of the constraint (``f`` already less its bound); a non-finite one is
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
        ng, nc, nl = self.design_set.n_groups, len(self.cut_g), len(self.con_g)
        rows = [self.budget_row, np.c_[-np.asarray(self.cut_g), np.ones(nc)]]
        if nl:
            rows.append(np.c_[-np.asarray(self.con_g), np.zeros(nl)])
        lhs = sp.csc_matrix(np.vstack(rows + [self.box]))
        rhs = np.concatenate([[1.0], self.cut_f, self.con_f, self.box_rhs])
        cones = [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(nc + nl + self.box.shape[0])]
        cost = np.zeros(ng + 1)
        cost[-1] = -1.0  # max tau
        P = sp.csc_matrix((ng + 1, ng + 1))
        # the bound below is valid for any nonnegative duals, so an inaccurate run (nearly parallel cuts late in a
        # run) still gives a valid bound and a usable point; a run that fails outright is retried without
        # equilibration at a looser tolerance (steep cuts next to shallow ones), and only then is it a failure
        for equilibrate, tol in ((True, 1e-13), (False, 1e-10)):
            self.settings.equilibrate_enable = equilibrate
            for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
                setattr(self.settings, name, tol)
            sol = clarabel.DefaultSolver(P, cost, lhs, rhs, cones, self.settings).solve()
            if str(sol.status) in ("Solved", "AlmostSolved", "InsufficientProgress", "MaxIterations"):
                break
        else:
            log.info("cutting-plane master: Clarabel returned %s", sol.status)
            return None
        x = np.asarray(sol.x)
        z = np.maximum(np.asarray(sol.z), 0.0)
        self.duals = z[1: 1 + nc]
        y = np.clip(x[:ng] * self.ys, self.design_set.lo, self.design_set.hi)
        if abs(self.design_set.w @ y - self.design_set.b) > 1e-12 * self.design_set.b:
            y = self.design_set.project(y)  # an inexact run (steep cuts) can leave the budget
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
        self.vertex = self.design_set.knapsack_max(c)  # where the combination peaks: a vertex of the design set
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


def _minimax_kkt(q, design_set: DesignSet, y: np.ndarray, mu: np.ndarray, free: np.ndarray, max_iter: int = 30):
    r"""Newton's method on the KKT system of :math:`\max\tau` s.t. :math:`t_p(y) \ge \tau` (all ``q``'s postures
    binding), :math:`w\cdot y = b`, the groups outside ``free`` held on their bounds:

    .. math::
        \textstyle\sum_p \mu_p\nabla_F t_p = \nu w_F,\quad \sum_p \mu_p = 1,\quad t_p(y) = \tau,\quad
        w\cdot y = b.

    Returns ``y`` (the free groups inside their bounds, multipliers :math:`\mu \ge 0`) or ``None``; the caller
    certifies it with cuts there."""
    s = q.N
    free_idx = np.flatnonzero(free)
    nf = free_idx.size
    mu = mu / mu.sum()
    tau = float(np.min(q.values(design_set.r(y))))
    nu = 0.0
    wF = design_set.w[free_idx]
    zeros = np.zeros
    for _ in range(max_iter):
        out = q.hessians(design_set.r(y), lambda t, weights=mu: weights)  # the multipliers of this step
        if out is None:
            return None
        t, gt, Hr = out
        gy = (gt @ design_set.E)[:, free_idx]  # (s, nf)
        Hy = (design_set.E.T @ Hr @ design_set.E)[np.ix_(free_idx, free_idx)]
        res = np.concatenate([mu @ gy - nu * wF, [1.0 - mu.sum()], t - tau, [design_set.w @ y - design_set.b]])
        # converged when each block is small on its own scale: gradients, multipliers, values, the budget
        if (np.max(np.abs(res[:nf])) <= 1e-12 * np.max(np.abs(gy)) and abs(res[nf]) <= 1e-13
                and np.max(np.abs(t - tau)) <= 1e-13 * np.max(np.abs(t)) and abs(res[-1]) <= 1e-13 * design_set.b):
            break
        # unknowns (y_free, tau, mu, nu)
        Jm = np.block([[Hy, zeros((nf, 1)), gy.T, -wF[:, None]], [zeros((1, nf + 1)), -np.ones((1, s)), zeros((1, 1))],
                       [gy, -np.ones((s, 1)), zeros((s, s + 1))], [wF[None], zeros((1, s + 2))]])
        d = _solve_small(Jm, -res)
        if d is None:
            return None
        y = y.copy()
        y[free_idx] += d[:nf]
        tau, mu, nu = tau + d[nf], mu + d[nf + 1: nf + 1 + s], nu + d[nf + 1 + s]
        if design_set.on_bound(y)[free_idx].any() or np.any(y < design_set.lo) or np.any(y > design_set.hi):
            return None
    else:
        return None
    return y if np.all(mu >= -1e-9) else None


class _Run:
    """One cutting-plane run: its master LP, the pull-in of points that give no usable cut, the best design so far
    and the master's bound (the three loops below share it)."""

    def __init__(self, design_set: DesignSet, f_scale: float, best_y: np.ndarray, best: float,
                 floor: float = 1.0):
        self.master = _Master(design_set, f_scale)
        self.best_y, self.best = best_y, best
        self.ub, self.stall, self.floor = np.inf, 0, floor
        self.atol, self.theta = 1e-9 * design_set.b, 0.5
        self.last: np.ndarray | None = None  # the last point pulled in

    def usable(self, y: np.ndarray, anchor: np.ndarray, cut):
        """``(y, cut(y))``, or where ``cut(y)`` is ``None`` (steep, or off where the function vanishes) the first
        usable point on the way to ``anchor``, starting half way and nearer ``y`` each time the master returns the
        same point (any point gives a valid cut; only its usefulness changes); ``None`` if there is none."""
        c = cut(y)
        if c is not None:
            return y, c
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

    def keep(self, y: np.ndarray, value: float) -> None:
        """Keep ``y`` if it is the best design so far."""
        if value > self.best:
            self.best, self.best_y = value, y.copy()

    def next_point(self) -> np.ndarray | None:
        """Solve the master: its point, with the bound and the count of rounds without progress updated; ``None``
        when Clarabel does not solve it."""
        out = self.master.solve()
        if out is None:
            return None
        y, ub = out
        self.stall = self.stall + 1 if ub >= self.ub - 1e-12 * max(abs(ub), self.floor) else 0
        self.ub = min(self.ub, ub)
        return y

    @property
    def gap(self) -> float:
        return self.ub - self.best


def _steep(q, r: np.ndarray, ys: float) -> bool:
    """Whether a cut at ``r`` would be steep: an ellipsoid term (``w_m`` vanishes with an infinite gradient at a live
    zero half-range) with a live actuator below 1e-3 of the typical half-range ``ys``. Steep cuts stall the master,
    so such points are cut nearer the middle."""
    return isinstance(q, _EllipsoidWm) and not np.all(r[q.live] > 1e-3 * ys)


def _kelley(fobj: ConcaveObjective, design_set: DesignSet, y0: np.ndarray, tol: float, max_iter: int = 200):
    """Kelley's method: ``(y, phi, gap, master solves, None)`` or ``None`` when the gap is not reached. A worst case
    adds cuts of a few postures a round (:func:`_add_cuts`); for smooth postures the binding set is then solved by
    :func:`_minimax_kkt`, whose cuts close the gap."""
    q, geo = fobj.quantity, fobj.geo
    ys = design_set.typical

    def usable(y):
        """``(r, t, phi)`` at ``y``, or ``None`` where its cut would be steep (also log t at t near 0)."""
        r = design_set.r(y)
        t = q.values(r)
        if _steep(q, r, ys):
            return None
        ok = np.min(t) > 0 and np.min(t) > 1e-3 * t_ref if geo else np.isfinite(np.min(t))
        return (r, t, fobj.phi(t)) if ok else None

    t0 = q.values(design_set.r(y0))
    t_ref = max(float(np.median(t0)), 0.0)  # typical index at the start (0 if it cannot hold the arm)
    f0 = fobj.phi(t0)
    run = _Run(design_set, 1.0 if geo else max(abs(f0), 1e-300), y0.copy(), f0, floor=1e-300)  # log F is O(1)
    best_ok = usable(y0) is not None
    centre = design_set.inner_point()
    y, tried = y0.copy(), set[tuple]()
    for it in range(1, max_iter + 1):
        out = run.usable(y, run.best_y if best_ok else centre, usable)  # unusable: cut toward the best or middle
        if out is None:
            return None  # no usable point to cut from
        y, (r, t, F) = out
        if F > run.best:
            run.best, run.best_y, best_ok = F, y.copy(), True
        _add_cuts(run, fobj, design_set, y, r, t, F)
        y_next = run.next_point()
        if y_next is None:
            return None
        if run.stall >= 25:  # the bound has not moved in 25 rounds (cuts that cannot reach the master's point)
            log.info("cutting planes stalled at gap %.3g", run.gap)
            return None
        if run.gap <= tol * fobj.gap_scale(run.best):
            # an optimum at a vertex of the design set (e.g. a support objective) is that vertex exactly, where the
            # master's interior-point answer is only near it
            vertex = run.master.vertex
            run.keep(vertex, fobj.phi(q.values(design_set.r(vertex))))
            return run.best_y, run.best, max(run.gap, 0.0), it, None
        y = y_next
        if fobj.aggregate == "min" and q.smooth and run.gap <= 1e-3 * abs(run.best):
            y_kkt = _binding_kkt(run, q, design_set, tried)
            y = y if y_kkt is None else y_kkt  # cut the binding postures at the KKT point: the next master closes
    log.info("cutting planes stopped at %d master solves with gap %.3g", max_iter, run.gap)
    return None


def _add_cuts(run: _Run, fobj: ConcaveObjective, design_set: DesignSet, y, r, t, F) -> None:
    """Cuts at ``y``: for a worst case the postures below the master's bound, lowest first, up to 8 a round with
    their exact rows (polytopes) or 2 with one tangent each (ellipsoids); else one tangent of the aggregate."""
    q, E = fobj.quantity, design_set.E
    if fobj.aggregate != "min":
        t, gt = q.grads(r)
        run.master.add(fobj.dphi(t) @ gt @ E, F, y)
        return
    exact_rows = isinstance(q, _PiecewiseLinear)
    low = np.argsort(t, kind="stable")[:8 if exact_rows else 2]
    low = low[t[low] < run.ub] if np.isfinite(run.ub) else low
    if isinstance(q, _PiecewiseLinear):
        for p in low:
            for i in range(q.C.shape[1]):
                run.master.add(q.C[p, i] @ E, float(q.e[p, i] + q.C[p, i] @ r), y, int(p))
    else:
        for p, tp, gp in zip(low, *q.subset(low).grads(r)):
            run.master.add(gp @ E, float(tp), y, int(p))


def _binding_kkt(run: _Run, q, design_set: DesignSet, tried: set) -> np.ndarray | None:
    """The KKT point of the postures that bind in the master (:func:`_minimax_kkt` from the best design), once per
    set of binding postures, or ``None``."""
    post, mu = run.master.binding_postures()
    key = tuple(sorted(post.tolist()))
    if not post.size or key in tried:
        return None
    tried.add(key)
    return _minimax_kkt(q.subset(post), design_set, run.best_y, mu, ~design_set.on_bound(run.best_y))


def _above(fobj: ConcaveObjective, design_set: DesignSet, level: float):
    """The test ``log F(y) >= level`` of an objective in the group variables."""
    def ok(y):
        o = _log_aggregate(fobj, design_set.r(y))
        return o is not None and o[0] >= level
    return ok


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
    parts = [concave_objective(o, data, space.fixed_alignment(data), space.centre_ratio) for o in objectives]
    return parts if all(_holds_everywhere(space.design_set, f.hold) for f in parts) else None


def _log_cut(fobj: ConcaveObjective, r: np.ndarray, floor: float, ys: float):
    """:func:`_log_aggregate`, or ``None`` where its cut would be steep: the value below ``floor``, or
    :func:`_steep`."""
    if _steep(fobj.quantity, r, ys):
        return None
    o = _log_aggregate(fobj, r)
    return o if o is not None and o[0] >= floor else None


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
    design_set = space.design_set
    lam = np.asarray(objective.lambdas, dtype=float)
    log_ref = np.log(np.asarray(reference, dtype=float))

    def evaluate(y):
        """The objective and its supergradient at ``y``, or ``None`` where a cut would be steep (a term below 1e-3 of
        its reference: :func:`_log_cut`)."""
        out = [_log_cut(f, design_set.r(y), lr + np.log(1e-3), design_set.typical) for f, lr in zip(parts, log_ref)]
        if any(o is None for o in out):
            return None
        return (float(sum(li * (o[0] - lr) for li, o, lr in zip(lam, out, log_ref))),
                sum(li * o[1] for li, o in zip(lam, out)))

    run = _Run(design_set, 1.0, design_set.inner_point().copy(), -np.inf)  # any usable point is better than the middle
    y = design_set.start.copy()
    for it in range(1, max_iter + 1):
        out = run.usable(y, run.best_y, evaluate)  # a term (nearly) vanishes at y: cut nearer the best point
        if out is None:
            return None
        y, (F, grad) = out
        run.keep(y, F)
        run.master.add(grad @ design_set.E, F, y)
        y_next = run.next_point()
        if y_next is None:
            return None
        y = y_next
        if run.gap <= tol * max(abs(run.best), 1.0):
            at_vertex = evaluate(run.master.vertex)
            if at_vertex is not None:
                run.keep(run.master.vertex, at_vertex[0])
            return design_set.r(run.best_y), run.best, max(run.ub, run.best), it
        if run.stall >= 25:
            log.info("cutting planes (combined) stalled at gap %.3g", run.gap)
            return None
    log.info("cutting planes (combined) stopped at %d master solves with gap %.3g", max_iter, run.gap)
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
    design_set = space.design_set
    first = [group[0] for group in space.groups]
    ya, yb = np.asarray(r_a, dtype=float)[first], np.asarray(r_b, dtype=float)[first]
    top, la = _log_aggregate(fb, design_set.r(yb)), _log_aggregate(fa, design_set.r(ya))
    if top is None or la is None or epsilon <= 0 or not top[0] > np.log(epsilon):
        return None
    leps = float(np.log(epsilon))
    floor_a = la[0] + np.log(1e-3)  # cuts below 1e-3 of f_a's maximum would be steep
    feasible = _above(fb, design_set, leps)
    anchor = _farthest(yb, ya, _above(fb, design_set, 0.5 * (leps + top[0])))

    def repair(y):
        """The point nearest y on the segment to the anchor that meets the bound."""
        return y if feasible(y) else _farthest(anchor, y, feasible)

    def cuts(pt):
        """Both cuts at ``pt``, or ``None`` where one would be steep (:func:`_log_cut`)."""
        r = design_set.r(pt)
        oa_, ob_ = _log_cut(fa, r, floor_a, design_set.typical), _log_cut(fb, r, -np.inf, design_set.typical)
        return None if oa_ is None or ob_ is None else (oa_, ob_)

    at_anchor = _log_aggregate(fa, design_set.r(anchor))
    run = _Run(design_set, 1.0, anchor.copy(), at_anchor[0] if at_anchor else -np.inf)
    y = repair(design_set.start.copy())
    for it in range(1, max_iter + 1):
        out = run.usable(y, anchor, cuts)  # no usable cut here: cut between the master's point and the anchor
        if out is None:
            return None
        y, c = out
        for pt in (y, repair(y)):
            c_pt = c if pt is y else cuts(pt)
            if c_pt is None:
                continue
            (va, ga), (vb, gb) = c_pt
            run.master.add(ga @ design_set.E, va, pt)
            run.master.add(gb @ design_set.E, vb - leps, pt, constraint=True)
            if vb >= leps:
                run.keep(pt, va)
        y_next = run.next_point()
        if y_next is None:
            return None
        y = y_next
        if run.gap <= tol * max(abs(run.best), 1.0):
            return design_set.r(run.best_y), run.best, max(run.ub, run.best), it
        if run.stall >= (5 if run.gap <= 1e3 * tol * max(abs(run.best), 1.0) else 25):
            break
    # not at the gap: with a bound near its top the feasible set is a sliver the cuts close on slowly; the best
    # feasible design is still certified to its gap, which the caller may accept
    log.info("cutting planes (epsilon %.6g) stopped at gap %.3g", epsilon, run.gap)
    return design_set.r(run.best_y), run.best, max(run.ub, run.best), it


# -- entry point -----------------------------------------------------------------------------------------------------

def _holds_everywhere(design_set: DesignSet, hold) -> bool:
    """Whether every design of ``design_set`` meets the rows ``(e, C)`` of ``hold``, ``e + C r >= 0`` (``None``: no
    rows), :data:`optimize._prepare.HOLD_MARGIN` clear: their minimum over the design set is a knapsack in the group
    variables."""
    if hold is None:
        return True
    return bool(np.all(design_set.row_min(*hold) >= _prepare.HOLD_MARGIN))


def _meets(hold, r: np.ndarray) -> bool:
    """Whether half-ranges ``r`` meet the rows ``(e, C)`` of ``hold`` (:data:`optimize._prepare.HOLD_MARGIN`
    clear): an optimum over the design set that does is the optimum over its designs that meet them, with the same
    bounds."""
    e, C = hold
    return bool(np.all(e + C @ r >= _prepare.HOLD_MARGIN))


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
    fobj = fobj or concave_objective(objective, data, space.fixed_alignment(data), space.centre_ratio)
    design_set = space.design_set
    held = _holds_everywhere(design_set, fobj.hold)  # else conditions beyond the design set's, met by the optimum
    y0 = design_set.start.copy()  # or taken as constraints by the cvxpy formulation
    out, method = None, "newton"
    q = fobj.quantity
    if q.smooth and fobj.aggregate != "min" and np.all(q.live):
        out = _smooth(fobj, design_set, y0, tol, max_iter=min(max_iter, 60))
    if out is None:
        method = "cutting-plane"
        out = _kelley(fobj, design_set, y0, tol, max_iter=max_iter)
    if out is None:
        return None
    y, phi, gap, it, t = out
    r = design_set.r(y)
    if not held and not _meets(fobj.hold, r):
        return None
    if t is None:
        t = fobj.values(r)
    value = fobj.value(r, t)
    ub = float(np.exp(phi + gap)) if fobj.aggregate == "geomean" else phi + gap
    ub = max(ub, value)
    return FastSolution(r, value, ub, t, ub - value, (ub - value) / max(abs(value), 1e-300), method, it,
                        time.perf_counter() - t0)
