r"""Convex back end (cvxpy + Clarabel): the limits free on a budget, the alignment fixed.

Every problem here is a convex program in the half-ranges :math:`r` (and auxiliary variables), solved to global
optimality with a duality-gap certificate. Building (:func:`build_convex_problem`) is separate from solving
(:func:`solve_convex_problem`); budgets and Pareto bounds are cvxpy Parameters, and with ``parametric=True`` so is the
posture data, so one compiled problem is re-solved cheaply.

Formulations (constraints common to all: :math:`\sum_j w_j r_j = b`, bounds, ties):

* **Polytope inradius** (LP). With unit candidate normals :math:`\hat n_{pi}` and offsets
  :math:`h_{pi}(r) = e_{pi} + C_{pi} r` (see :mod:`optimize._prepare`), the ball of radius :math:`t_p` about
  :math:`y = 0` is inside the set at posture :math:`p` iff :math:`t_p \le h_{pi}(r)` for every :math:`i`. Rows
  implied by another row of the same posture for every :math:`r \ge 0` (e.g. equal rows of the facet pairs
  :math:`\pm\nu`) are left out of the LP; with fixed posture data all rows form one sparse matrix expression.
* **Polytope support** along :math:`d` (LP): :math:`h_p(d) = e_p + C_p r` directly.
* **MVIE volume** (log-det): the ellipsoid :math:`\{P_p x + c_p : \|x\| \le 1\}` is inside iff
  :math:`\|P_p \hat n_{pi}\| + \hat n_{pi}\cdot c_p \le h_{pi}(r)`, jointly convex in :math:`(P_p, c_p, r)`;
  :math:`w_v = \det P_p` and :math:`\log\det P_p` is concave.
* **Paper ellipsoid w_m** (power cones + LMI). With :math:`K = c^{-1}A^+Q` (eq. 18),
  :math:`w_m(r) = \lambda_{max}(\sum_j k_j k_j^T / r_j^2)^{-1/2}`. Its superlevel sets
  :math:`\{r : \sum_j k_j k_j^T / r_j^2 \preceq t^{-2} I\}` are convex and it is positively homogeneous of degree 1,
  so it is **concave** in :math:`r`; exactly

  .. math::
      w_m(r) \ge t \iff \exists \sigma \ge 0:\ \sigma_j^{1/3} r_j^{2/3} \ge t\ \ \forall j,\quad
      \textstyle\sum_j \sigma_j k_j k_j^T \preceq t\, I

  (take :math:`\sigma_j = t^3/r_j^2`). This holds for the MFE of any arm without gravity (square arms also with
  gravity) and for the DME and IME of square arms. **Known limit:** for 3-D tasks the last condition is a 3 x 3 LMI per
  posture, and on random spatial problems Clarabel reports some of these solved up to 0.5% short of the optimum
  (with one scale for all postures; up to 6% with a scale per posture). :func:`optimize.api.optimize_design` solves
  single and combined objectives and Pareto fronts by the certified :mod:`optimize.fast_convex` first, so these
  cases reach this formulation only with ``solver="cvxpy"`` or when the fast path gives up.

Aggregates: for each per-posture concave quantity :math:`t_p` the mean and weighted mean (linear), the minimum (one
epigraph variable) and the geometric mean (:math:`\sum_p \omega_p\log t_p`, exponential cones) are all convex,
except for the MVIE volume, where only ``geomean`` and ``min`` are (the mean of :math:`\det P_p` is not concave).
A :class:`~optimize.objectives.CombinedObjective` of supported terms maximises :math:`\sum_i\lambda_i\log f_i`.
Worst-case objectives over many postures are solved exactly by constraint generation over postures
(:func:`solve_worst_case`): only the postures that bind reach the solver.
Everything else (free alignment, the paper ellipsoid's ``w_v`` and ``w_r``, polytope volume and ``w_r``, velocity)
goes to :mod:`optimize.nlp`.
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from manipulability.arms.base import PostureData
from manipulability.errors import SolverError, ValueDomainError

from . import _prepare
from .design_space import DesignSpace
from .objectives import CombinedObjective, Objective

__all__ = [
    "ConvexProblem",
    "ConvexSolution",
    "convex_support",
    "build_convex_problem",
    "solve_convex_problem",
    "update_postures",
    "WorstCaseSolution",
    "worst_case_supported",
    "solve_worst_case",
]

log = logging.getLogger(__name__)

_OK = ("optimal", "optimal_inaccurate")


def convex_support(space: DesignSpace, objective, data: PostureData) -> str | None:
    """``None`` if the convex back end solves this problem, else the reason it does not (one line)."""
    if not space.limits_free:
        return "the limits are fixed (no budget): only the alignment is free"
    if space.alignment_free:
        return "alignment coefficients are free (bilinear in limits and alignment)"
    terms = objective.objectives if isinstance(objective, CombinedObjective) else (objective,)
    for o in terms:
        why = _term_support(o, data)
        if why:
            return why
    return None


def _term_support(o: Objective, data: PostureData) -> str | None:
    k, n = data.J.shape[1], data.J.shape[2]
    if o.measure == "velocity":
        return "the velocity set does not depend on the torque limits"
    if o.representation == "polytope":
        if o.index == "w_m" or o.index == "support":
            if o.index == "support" and o.measure == "MFE" and k != n:
                return "index 'support' of a redundant arm's MFE is not supported"
            return None
        return f"polytope {o.index} is not a convex program in the limits"
    if o.representation == "mvie":
        if o.failures:
            return "MVIE with failures is not supported by the convex back end"
        if o.posture_aggregate == "mean":
            return "the mean of MVIE volumes is not concave (use 'geomean' or 'min')"
        if k > 3:
            return "MVIE for task dimension > 3 is not supported"
        return None
    if o.index != "w_m":
        return f"the paper ellipsoid's {o.index} is not concave in the limits"
    if not _prepare.s_form(o.measure, data):
        return f"the {o.measure} ellipsoid of this arm (redundant, or MFE with gravity) is not concave in the limits"
    return None


@dataclass(frozen=True, eq=False)
class _Term:
    """One objective term: its aggregate is ``scale * value`` (``log(scale) + log_value``); the variables are
    normalised so that ``value`` is near 1 at the start design (Clarabel's tolerances are absolute near 1)."""

    objective: Objective
    value: cp.Expression | None  # concave; None when only the log is DCP
    log_value: cp.Expression  # concave
    fills: tuple = ()  # (Parameter, callable(data) -> array)
    scale: float = 1.0


@dataclass(frozen=True, eq=False)
class ConvexProblem:
    """A built convex design problem.

    Attributes
    ----------
    problem : the cvxpy problem (maximisation).
    half_range : the cvxpy Variable :math:`r / r_{scale}` (m,): half-ranges in units of ``r_scale`` (the total
        output at build time), so that the variables are near 1.
    budget : Parameter holding the budget.
    epsilon : Parameter of the Pareto bound (``None`` without one); ``epsilon_log`` says whether it bounds the
        constrained objective's log.
    space, objective, constraint_objective : what was built.
    terms : the objective terms (internal), ``constraint_term`` the Pareto one.
    parametric : whether posture data are Parameters (see :func:`update_postures`).
    n_postures : number of postures built for.
    """

    problem: cp.Problem
    half_range: cp.Variable
    budget: cp.Parameter
    epsilon: cp.Parameter | None
    epsilon_log: bool
    space: DesignSpace
    objective: object
    constraint_objective: Objective | None
    terms: tuple
    constraint_term: object
    parametric: bool
    n_postures: int
    build_time: float = 0.0
    r_scale: float = 1.0


@dataclass(frozen=True)
class ConvexSolution:
    """Result of one convex solve.

    Attributes
    ----------
    status : cvxpy status ("optimal", ...); ``solver_status`` Clarabel's own.
    half_range : optimal :math:`r` (m,).
    value : the objective at the optimum as the solver sees it (for a single objective the aggregate itself; for a
        combined one :math:`\\sum\\lambda_i\\log f_i`).
    term_values : each term's aggregate value (f_i).
    primal_objective, dual_objective : Clarabel's primal and dual objective (its minimisation form).
    duality_gap : :math:`|p - d|`; ``relative_gap`` divided by :math:`\\max(1, |p|)`.
    iterations, solve_time, setup_time : from the solver and cvxpy [s].
    """

    status: str
    solver_status: str
    half_range: np.ndarray
    value: float
    term_values: tuple[float, ...]
    primal_objective: float
    dual_objective: float
    duality_gap: float
    relative_gap: float
    iterations: int
    solve_time: float
    setup_time: float = field(default=0.0)


def _sum_matrix(N: int, m: int) -> sp.csr_matrix:
    """(N, N*m) matrix summing each posture's m consecutive entries."""
    return sp.kron(sp.eye(N, format="csr"), np.ones((1, m)), format="csr")


def _maybe_param(arr: np.ndarray, parametric: bool, fills: list, fn, name: str):
    if not parametric:
        return arr
    p = cp.Parameter(arr.shape, name=name, value=arr)
    fills.append((p, fn))
    return p


def _rotated_soc(v, a, b):
    """Elementwise :math:`v^2 \\le a b`, :math:`a, b \\ge 0` as second-order cones."""
    return cp.SOC(a + b, cp.vstack([2 * v, a - b]), axis=0)


def _geo_mean_cone(sigma, r, t, name):
    r"""Elementwise :math:`t \le \sigma^{1/3} r^{2/3}` (i.e. :math:`\sigma r^2 \ge t^3`) with three rotated
    second-order cones each: :math:`v_1^2 \le \sigma r`, :math:`v_2^2 \le r t`, :math:`t^2 \le v_1 v_2` give
    :math:`t \le (\sigma r)^{1/4}(r t)^{1/4}`. Symmetric cones only (Clarabel iterates faster on them than on
    power cones)."""
    n = sigma.shape[0]
    if POWER_CONES:
        return [cp.constraints.PowCone3D(sigma, r, t, 1.0 / 3.0)]
    v1 = cp.Variable(n, name=name("v"), nonneg=True)
    v2 = cp.Variable(n, name=name("v"), nonneg=True)
    return [_rotated_soc(v1, sigma, r), _rotated_soc(v2, r, t), _rotated_soc(t, v1, v2), t >= 0]


#: use Clarabel's power cones for sigma r^2 >= t^3 (False: a tower of second-order cones)
POWER_CONES = True


class _Builder:
    def __init__(self, space: DesignSpace, data: PostureData, parametric: bool, start_limits=None):
        self.space = space
        self.data = data
        self.parametric = parametric
        self.N = data.n_postures
        self.m = space.n_actuators
        # half-ranges in units of the total output: r = total * rs keeps the variables near 1
        self.r_scale = float(space.total)
        self.rs = cp.Variable(self.m, name="half_range", nonneg=True)
        self.r = self.r_scale * self.rs
        r0 = space.project_limits(space.start.half_range) if start_limits is None else start_limits
        self.r0 = np.maximum(r0, 1e-3 * space.total)
        self.constraints: list = []
        self.A = space.start.alignment
        self.rho = space.centre_ratio
        self._count = 0

    def name(self, base: str) -> str:
        self._count += 1
        return f"{base}{self._count}"

    # -- per-posture epigraph variables -------------------------------------------------------------------------
    def _epigraph(self, o: Objective):
        """Epigraph variable(s) ``t`` ((N,) or a scalar for "min"), the aggregate value (or None) and its log."""
        if o.posture_aggregate == "min":
            t = cp.Variable(name=self.name("t"))
            return t, t, cp.log(t)
        w = o.posture_weights(self.N)
        t = cp.Variable(self.N, name=self.name("t"))
        if o.posture_aggregate == "mean":
            val = w @ t
            return t, val, cp.log(val)
        return t, None, w @ cp.log(t)

    def _facet_scale(self, e, C) -> float:
        """Typical facet offset at the start design (normalises the inradius and MVIE constraints)."""
        h = np.abs(e + C @ self.r0)
        kappa = float(np.median(np.mean(h, axis=1)))
        return kappa if np.isfinite(kappa) and kappa > 0 else 1.0

    def _below(self, o: Objective, t, rhs, F: int):
        """Constraint t_p <= rhs rows, rhs has F rows per posture."""
        if o.posture_aggregate == "min":
            return t <= rhs
        return t[np.repeat(np.arange(self.N), F)] <= rhs

    # -- terms ----------------------------------------------------------------------------------------------------
    def term(self, o: Objective) -> _Term:
        if o.representation == "polytope" and o.index == "w_m":
            return self._polytope_inradius(o)
        if o.representation == "polytope" and o.index == "support":
            return self._polytope_support(o)
        if o.representation == "mvie":
            return self._mvie(o)
        return self._ellipsoid_wm(o)

    def _facet_arrays(self, o: Objective, data: PostureData):
        """Normals, offsets ``e`` and ``C`` of the candidate facets (stacked per failed actuator for a failure
        objective), and the gravity-holding rows (:attr:`optimize._prepare.FacetData.hold`)."""
        f = _prepare.facets(data, self.A, self.rho, o.measure, o.payload_mass)
        if f.hold is not None and self.parametric:
            raise ValueDomainError("a parametric problem cannot take the postures' gravity-holding conditions (a joint "
                                   "direction that does not move the tip carries gravity): build it per posture set "
                                   "(parametric=False)")
        if not o.failures:
            return f.normals, f.e, f.C, f.hold
        # worst single failure: stack the facets once per failed actuator, with its column of C zeroed
        Cs, es, ns = [], [], []
        for j in range(self.m):
            Cj = np.array(f.C)
            Cj[:, :, j] = 0.0
            Cs.append(Cj), es.append(f.e), ns.append(f.normals)
        return np.concatenate(ns, axis=1), np.concatenate(es, axis=1), np.concatenate(Cs, axis=1), f.hold

    def _hold(self, hold) -> None:
        """The design holds the arm: the rows ``e + C r >= 0`` of ``hold`` (``None``: none)."""
        if hold is not None:
            self.constraints.append(hold[1] @ self.r + hold[0] >= 0)

    def _rows_below(self, o: Objective, e: np.ndarray, C: np.ndarray, kappa: float):
        r"""The constraints :math:`t_p \le (e_{pi} + C_{pi} r) / \kappa` of fixed data as one sparse matrix
        expression, without the rows implied by another row of the same posture (see
        :func:`optimize._prepare.implied_rows`)."""
        N, F = e.shape
        keep = ~_prepare.implied_rows(e, C).reshape(N * F)
        rows = np.flatnonzero(keep)
        rhs_e = e.reshape(N * F)[rows] / kappa
        Cr = C.reshape(N * F, self.m)[rows] * (self.r_scale / kappa)  # in the scaled half-ranges rs = r / r_scale
        t, val, logv = self._epigraph(o)
        if o.posture_aggregate == "min":
            lhs = t
        else:
            sel = sp.csr_matrix((np.ones(rows.size), (np.arange(rows.size), rows // F)), shape=(rows.size, N))
            lhs = sel @ t
        self.constraints.append(lhs - Cr @ self.rs <= rhs_e)
        return val, logv

    def _polytope_inradius(self, o: Objective) -> _Term:
        fills: list = []
        _, e, C, hold = self._facet_arrays(o, self.data)
        self._hold(hold)
        N, F = e.shape
        if not self.parametric:
            kappa = self._facet_scale(e, C)
            val, logv = self._rows_below(o, e, C, kappa)
            return _Term(o, val, logv, (), kappa)
        C2 = C.reshape(N * F, self.m)
        e2 = e.reshape(N * F)
        Cp = _maybe_param(C2, self.parametric, fills,
                          lambda d: self._facet_arrays(o, d)[2].reshape(N * F, self.m), self.name("C"))
        ep = _maybe_param(e2, self.parametric, fills,
                          lambda d: self._facet_arrays(o, d)[1].reshape(N * F), self.name("e"))
        kappa = self._facet_scale(e, C)
        t, val, logv = self._epigraph(o)
        self.constraints.append(self._below(o, t, (ep + Cp @ self.r) / kappa, F))
        return _Term(o, val, logv, tuple(fills), kappa)

    def _support_arrays(self, o: Objective, data: PostureData):
        e, C = _prepare.support_rows(data, self.A, self.rho, o.measure, o.direction, o.payload_mass)
        if not o.failures:
            return e[:, None], C[:, None, :]
        Cs = []
        for j in range(self.m):
            Cj = np.array(C)
            Cj[:, j] = 0.0
            Cs.append(Cj)
        return np.repeat(e[:, None], self.m, axis=1), np.stack(Cs, axis=1)

    def _polytope_support(self, o: Objective) -> _Term:
        fills: list = []
        e, C = self._support_arrays(o, self.data)
        N, F = e.shape
        if not self.parametric:
            kappa = self._facet_scale(e, C)
            val, logv = self._rows_below(o, e, C, kappa)
            return _Term(o, val, logv, (), kappa)
        Cp = _maybe_param(C.reshape(N * F, self.m), self.parametric, fills,
                          lambda d: self._support_arrays(o, d)[1].reshape(N * F, self.m), self.name("Cs"))
        ep = _maybe_param(e.reshape(N * F), self.parametric, fills,
                          lambda d: self._support_arrays(o, d)[0].reshape(N * F), self.name("es"))
        kappa = self._facet_scale(e, C)
        t, val, logv = self._epigraph(o)
        self.constraints.append(self._below(o, t, (ep + Cp @ self.r) / kappa, F))
        return _Term(o, val, logv, tuple(fills), kappa)

    def _mvie(self, o: Objective) -> _Term:
        fills: list = []
        normals, e, C, hold = self._facet_arrays(o, self.data)
        self._hold(hold)
        N, F, k = normals.shape
        R = N * F
        nk = k * (k + 1) // 2
        tri = {}
        c = 0
        for a in range(k):
            for b in range(a, k):
                tri[(a, b)] = tri[(b, a)] = c
                c += 1
        P = cp.Variable((N, nk), name=self.name("P"))
        cen = cp.Variable((N, k), name=self.name("c"))
        pidx = np.repeat(np.arange(N), F)
        Nn = [_maybe_param(normals[:, :, b].reshape(R), self.parametric, fills,
                           lambda d, b=b: self._facet_arrays(o, d)[0][:, :, b].reshape(R), self.name("n"))
              for b in range(k)]
        Cp = _maybe_param(C.reshape(R, self.m), self.parametric, fills,
                          lambda d: self._facet_arrays(o, d)[2].reshape(R, self.m), self.name("C"))
        ep = _maybe_param(e.reshape(R), self.parametric, fills,
                          lambda d: self._facet_arrays(o, d)[1].reshape(R), self.name("e"))
        rows = []
        for a in range(k):
            rows.append(sum(cp.multiply(Nn[b], P[pidx, tri[(a, b)]]) for b in range(k)))
        ndotc = sum(cp.multiply(Nn[b], cen[pidx, b]) for b in range(k))
        kappa = self._facet_scale(e, C)  # P and c in units of kappa: log det P = log det P~ + k log kappa
        self.constraints.append(cp.SOC((ep + Cp @ self.r) / kappa - ndotc, cp.vstack(rows), axis=0))
        if k == 2:
            u = cp.Variable(N, name=self.name("u"), nonneg=True)
            p11, p12, p22 = P[:, tri[(0, 0)]], P[:, tri[(0, 1)]], P[:, tri[(1, 1)]]
            self.constraints.append(cp.SOC(p11 + p22, cp.vstack([2 * p12, 2 * u, p11 - p22]), axis=0))
            logdet = 2 * cp.log(u)
        else:
            mats = []
            for p in range(N):
                mats.append(cp.log_det(cp.bmat([[P[p, tri[(a, b)]] for b in range(k)] for a in range(k)])))
            logdet = cp.hstack(mats)
        if o.posture_aggregate == "min":
            t = cp.Variable(name=self.name("tl"))
            self.constraints.append(t <= logdet)
            return _Term(o, None, t, tuple(fills), kappa**k)
        w = o.posture_weights(N)
        return _Term(o, None, w @ logdet, tuple(fills), kappa**k)

    def _ellipsoid_wm(self, o: Objective) -> _Term:
        fills: list = []
        data, N, m = self.data, self.N, self.m

        # Per-posture normalisation: K_p -> kappa_p K_p with kappa_p = w_m at the start design, so that every
        # posture's epigraph variable z_p = w_m,p / kappa_p is near 1 (exact for any kappa_p > 0).
        K0 = _prepare.ellipsoid_factor(data, self.A, o.measure, o.c_comp, o.payload_mass)  # (N, m, k)
        S0 = np.einsum("pja,j,pjb->pab", K0, 1.0 / self.r0**2, K0)
        with np.errstate(divide="ignore", invalid="ignore"):
            kp = np.linalg.eigvalsh(S0)[:, -1] ** -0.5
        kp = np.where(np.isfinite(kp) & (kp > 0), kp, 1.0)
        kappa = float(np.median(kp))
        if K0.shape[2] > 2:
            # one scale for every posture: with the 3 x 3 LMIs, Clarabel returns "solved" designs up to 6% short of the
            # optimum when each posture has its own (random spatial problems against the certified fast path)
            kp = np.full_like(kp, kappa)

        T = self.r_scale

        def coeffs(d):
            # in the scaled half-ranges rs = r / T: w_m(K, T rs) = T w_m(K, rs), so K~ = (kappa_p / T) K
            K = (kp / T)[:, None, None] * _prepare.ellipsoid_factor(d, self.A, o.measure, o.c_comp,
                                                                     o.payload_mass)
            k = K.shape[2]
            return {(a, b): (K[:, :, a] * K[:, :, b]).reshape(-1) for a in range(k) for b in range(a, k)}

        co = coeffs(data)
        k = int(round((np.sqrt(8 * len(co) + 1) - 1) / 2))
        sig = cp.Variable(N * m, name=self.name("sigma"), nonneg=True)
        if self.parametric:
            Cab = {}
            for key, arr in co.items():
                Cab[key] = _maybe_param(arr, self.parametric, fills, lambda d, key=key: coeffs(d)[key],
                                        self.name("K"))
            S = _sum_matrix(N, m)
            ent = {key: S @ cp.multiply(Cab[key], sig) for key in Cab}  # (N,) entries of sum_j sigma_j k_j k_j^T
        else:  # fixed data: each entry is one sparse matrix times sigma (fewer expression nodes to canonicalise)
            prow, pcol = np.repeat(np.arange(N), m), np.arange(N * m)
            ent = {key: sp.csr_matrix((arr, (prow, pcol)), shape=(N, N * m)) @ sig for key, arr in co.items()}
        w = o.posture_weights(N)
        jidx = np.tile(np.arange(m), N)
        scale = kappa
        if o.posture_aggregate == "min":  # w_m,p >= kappa T  <=>  z_p = (kappa / kappa_p) T
            T = cp.Variable(name=self.name("t"))
            tN = cp.multiply(kappa / kp, T)
            val, logv = T, cp.log(T)
        else:
            tN = cp.Variable(N, name=self.name("t"))  # z_p = w_m,p / kappa_p
            if o.posture_aggregate == "mean":
                val = (w * kp / kappa) @ tN
                logv = cp.log(val)
            else:
                val, logv = None, w @ cp.log(tN)
                scale = float(np.exp(w @ np.log(kp)))
        tz = tN[np.repeat(np.arange(N), m)]
        live = np.tile(np.any(self.A != 0, axis=0), N)  # a zero column of A has k_j = 0: no cone, no share
        if live.all():
            self.constraints += _geo_mean_cone(sig, self.rs[jidx], tz, self.name)
        else:
            self.constraints += _geo_mean_cone(sig[live], self.rs[jidx[live]], tz[live], self.name)
        if k == 1:
            self.constraints.append(ent[(0, 0)] <= tN)
        elif k == 2:
            a, b, c = ent[(0, 0)], ent[(0, 1)], ent[(1, 1)]
            self.constraints.append(cp.SOC(2 * tN - a - c, cp.vstack([2 * b, c - a]), axis=0))
        else:
            for p in range(N):
                Mp = cp.bmat([[(tN[p] if a == b else 0) - ent[(min(a, b), max(a, b))][p] for b in range(k)]
                              for a in range(k)])
                self.constraints.append(Mp >> 0)
        return _Term(o, val, logv, tuple(fills), scale)

    def design_constraints(self, budget: cp.Parameter):
        sp_ = self.space
        T = self.r_scale  # constraints on the scaled half-ranges rs = r / T
        cons = [sp_.budget_weights @ self.rs == budget / T]
        lo, hi = sp_.lower, sp_.upper
        if np.any(lo > 0):
            cons.append(self.rs >= lo / T)
        fin = np.isfinite(hi)
        if np.any(fin):
            cons.append(self.rs[np.flatnonzero(fin)] <= hi[fin] / T)
        for g in sp_.ties:
            for j in g[1:]:
                cons.append(self.rs[j] == self.rs[g[0]])
        return cons


def build_convex_problem(space: DesignSpace, objective, data: PostureData, *, constraint_objective=None,
                         parametric: bool = False) -> ConvexProblem:
    r"""Build the convex program maximising ``objective`` over the limits of ``space`` at the postures of ``data``.

    .. math::
        \max_{r}\ f(r)\quad \text{s.t.}\quad \textstyle\sum_j w_j r_j = b,\ r^{lo} \le r \le r^{hi},\ \text{ties},
        \ [\,g(r) \ge \varepsilon\,]

    Parameters
    ----------
    space : design space with free limits and a fixed alignment.
    objective : :class:`~optimize.objectives.Objective` or :class:`~optimize.objectives.CombinedObjective` (see the
        module docstring for what is convex).
    data : posture data (singular postures already removed).
    constraint_objective : optional objective :math:`g` held above the Parameter ``epsilon`` (epsilon-constraint
        Pareto fronts).
    parametric : make the posture data cvxpy Parameters (slower first compile, cheap :func:`update_postures`).

    Raises
    ------
    ValueDomainError
        If the problem is not one this back end solves (the message says why).
    """
    return _build(space, objective, data, constraint_objective=constraint_objective, parametric=parametric)


def _build(space: DesignSpace, objective, data: PostureData, *, constraint_objective=None, parametric: bool = False,
           start_limits=None) -> ConvexProblem:
    """:func:`build_convex_problem`, optionally with the start's projected limits already computed."""
    t0 = time.perf_counter()
    why = convex_support(space, objective, data)
    if why is None and constraint_objective is not None:
        why = convex_support(space, constraint_objective, data)
    if why:
        raise ValueDomainError(f"not a convex problem for this back end: {why}")
    b = _Builder(space, data, parametric, start_limits)
    terms = tuple(b.term(o) for o in (objective.objectives if isinstance(objective, CombinedObjective)
                                       else (objective,)))
    if isinstance(objective, CombinedObjective):
        goal = sum(lam * (t.log_value + np.log(t.scale)) for lam, t in zip(objective.lambdas, terms))
    else:
        goal = terms[0].value if terms[0].value is not None else terms[0].log_value
    budget = cp.Parameter(nonneg=True, name="budget", value=space.budget)
    eps, eps_log, cterm, extra = None, False, None, []
    if constraint_objective is not None:
        cterm = b.term(constraint_objective)
        eps = cp.Parameter(name="epsilon", value=0.0)
        if cterm.value is not None:
            extra.append(cterm.value >= eps)
        else:
            eps_log = True
            extra.append(cterm.log_value >= eps)
    cons = b.constraints + b.design_constraints(budget) + extra
    prob = cp.Problem(cp.Maximize(goal), cons)
    if not prob.is_dcp(dpp=parametric):
        raise ValueDomainError("internal error: the built problem is not DCP")
    return ConvexProblem(prob, b.rs, budget, eps, eps_log, space, objective, constraint_objective, terms, cterm,
                         parametric, data.n_postures, time.perf_counter() - t0, b.r_scale)


def update_postures(problem: ConvexProblem, data: PostureData) -> None:
    """Refill a ``parametric=True`` problem with other postures (same number of postures)."""
    if not problem.parametric:
        raise ValueDomainError("update_postures needs a problem built with parametric=True")
    if data.n_postures != problem.n_postures:
        raise ValueDomainError(f"the problem was built for {problem.n_postures} postures, got {data.n_postures}")
    terms = list(problem.terms) + ([problem.constraint_term] if problem.constraint_term is not None else [])
    for t in terms:
        for p, fn in t.fills:
            p.value = fn(data)


def _term_value(t: _Term) -> float:
    if t.value is not None and t.value.value is not None:
        return t.scale * float(t.value.value)
    return t.scale * float(np.exp(t.log_value.value))


def solve_convex_problem(problem: ConvexProblem, *, budget: float | None = None, epsilon: float | None = None,
                         tol: float = 1e-11, max_iter: int = 200) -> ConvexSolution:
    """Solve a built problem with Clarabel (optionally at another ``budget`` or Pareto bound ``epsilon``).

    ``epsilon`` is the bound on the constrained objective's value (its log is taken when the problem bounds the log).

    Raises
    ------
    SolverError
        With Clarabel's status when it does not reach an optimal solution.
    """
    if budget is not None:
        problem.budget.value = float(budget)
    if epsilon is not None:
        if problem.epsilon is None:
            raise ValueDomainError("this problem has no Pareto bound: build it with constraint_objective")
        sc = problem.constraint_term.scale
        if problem.epsilon_log:
            if epsilon <= 0:
                raise ValueDomainError(f"epsilon must be positive for a log-bounded objective, got {epsilon}")
            problem.epsilon.value = float(np.log(epsilon) - np.log(sc))
        else:
            problem.epsilon.value = float(epsilon / sc)
    prob = problem.problem
    t0 = time.perf_counter()
    setup = 0.0
    raw, last_error = None, None
    # Interior-point runs that stall (non-strict complementarity at degenerate optima) are retried with a shorter
    # step or without equilibration, then at tolerances 10, 100 and 1000 times looser; the first fully solved run
    # wins.
    # An LP is first tried without iterative refinement of the KKT solves (about 40% of Clarabel's time on the
    # polytope LPs): the stopping test uses the true residuals, so "Solved" certifies the same tolerances either way,
    # and a run that does not fully solve continues down the ladder with the defaults.
    ladder = [{}, {"max_step_fraction": 0.9}, {"equilibrate_enable": False}, {"_tol": 10.0}, {"_tol": 1e2},
              {"_tol": 1e3}]
    if prob.is_lp():
        ladder.insert(0, {"iterative_refinement_enable": False})
    for extra in ladder:
        t_try = tol * extra.get("_tol", 1.0)
        opts = dict(tol_gap_abs=t_try, tol_gap_rel=t_try, tol_feas=t_try, max_iter=max_iter,
                    **{k: v for k, v in extra.items() if not k.startswith("_")})
        t1 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                data, chain, inv = prob.get_problem_data(cp.CLARABEL, solver_opts=opts)
                t1 = time.perf_counter()
                raw = chain.solve_via_data(prob, data, False, False, opts)
                prob.unpack_results(raw, chain, inv)
        except cp.error.SolverError as e:  # Clarabel stopped without a solution (e.g. InsufficientProgress)
            last_error = e
            raw = None
            setup += t1 - t0
            t0 = time.perf_counter()
            log.info("Clarabel failed with %s; retrying", opts)
            continue
        setup += t1 - t0
        if str(raw.status) == "Solved":
            break
        log.info("Clarabel returned %s with %s; retrying", raw.status, opts)
        t0 = time.perf_counter()
    if raw is None:
        raise SolverError(f"Clarabel failed: {last_error}", status="SolverError", solver="CLARABEL") from last_error
    status = prob.status
    sstat = str(getattr(raw, "status", status))
    if status not in _OK or problem.half_range.value is None:
        raise SolverError(f"Clarabel did not solve the design problem: status {sstat} ({status})", status=sstat,
                          solver="CLARABEL")
    if status != "optimal":
        log.warning("Clarabel returned %s (%s)", status, sstat)
    p, d = float(raw.obj_val), float(raw.obj_val_dual)
    gap = abs(p - d)
    r = np.maximum(np.asarray(problem.half_range.value, dtype=float), 0.0) * problem.r_scale
    b = float(problem.budget.value)
    miss = abs(float(problem.space.budget_weights @ r) - b)
    if miss > 1e-6 * b:  # Clarabel's tolerances are absolute below 1: far from unit scale it can stop off the budget
        raise SolverError(f"Clarabel's answer misses the budget {b:g} by {miss / b:.2g} of it (status {sstat}): the "
                          "problem is badly scaled; express limits in units near 1", status=sstat, solver="CLARABEL")
    tv = tuple(_term_value(t) for t in problem.terms)
    value = float(prob.value) if isinstance(problem.objective, CombinedObjective) else tv[0]
    return ConvexSolution(status, sstat, r, value, tv, p, d,
                          gap, gap / max(1.0, abs(p)), int(raw.iterations), float(raw.solve_time), setup)


@dataclass(frozen=True)
class WorstCaseSolution:
    """Result of :func:`solve_worst_case`: the convex solution on the final posture subset and how it was reached.

    Attributes
    ----------
    solution : the :class:`ConvexSolution` of the last subset problem.
    subset : indices of the postures in the last subset problem.
    rounds : number of subset problems solved.
    value : the design's worst case over *all* postures (evaluated), equal to its worst case over the subset.
    """

    solution: ConvexSolution
    subset: np.ndarray
    rounds: int
    value: float


def worst_case_supported(objective) -> bool:
    """Whether :func:`solve_worst_case` applies: one Objective with the "min" aggregate (not the MVIE)."""
    return (isinstance(objective, Objective) and objective.posture_aggregate == "min"
            and objective.representation != "mvie")


def solve_worst_case(space: DesignSpace, objective: Objective, data: PostureData, posture_values, *,
                     initial: int = 8, add: int = 12, max_rounds: int = 60, rtol: float = 1e-9,
                     tol: float = 1e-11) -> WorstCaseSolution:
    r"""Worst-case objectives by constraint generation over postures (exact).

    .. math::
        \max_r \min_{p \in S} w_p(r) \;\ge\; \max_r \min_{p} w_p(r) \;\ge\; \min_p w_p(r_S^\star)

    Solve the convex problem on a subset ``S`` of the postures (the lowest ones at the start design and evenly spaced
    ones), evaluate the optimum :math:`r_S^\star` at every posture with ``posture_values(r) -> (N,)``, add the
    postures below the subset's worst case and repeat. When no posture outside ``S`` is below
    :math:`\min_{p\in S} w_p(r_S^\star)` (to ``rtol``) both bounds meet: :math:`r_S^\star` is a global optimum over
    all postures, certified by the subset problem's duality gap. Far fewer postures reach the solver, and the subset
    problems are better conditioned than the full one.
    """
    if not worst_case_supported(objective):
        raise ValueDomainError("solve_worst_case needs one Objective with the 'min' aggregate (not the MVIE)")
    N = data.n_postures
    r0 = space.project_limits(space.start.half_range)
    v0 = np.asarray(posture_values(r0), dtype=float)
    order = np.argsort(v0)
    S = set(order[: min(initial // 2, N)].tolist()) | set(np.linspace(0, N - 1, min(initial - initial // 2, N))
                                                            .round().astype(int).tolist())
    for rounds in range(1, max_rounds + 1):
        idx = np.array(sorted(S))
        sol = solve_convex_problem(_build(space, objective, data.subset(idx), start_limits=r0), tol=tol)
        v = np.asarray(posture_values(sol.half_range), dtype=float)
        inner = float(np.min(v[idx]))
        outside = np.setdiff1d(np.arange(N), idx)
        low = outside[v[outside] < inner - rtol * max(abs(inner), 1e-300)]
        if low.size == 0:
            return WorstCaseSolution(sol, idx, rounds, float(np.min(v)))
        S |= set(low[np.argsort(v[low])][:add].tolist())
    raise SolverError(f"constraint generation over postures did not converge in {max_rounds} rounds",
                      status="MaxRounds", solver="CLARABEL")
