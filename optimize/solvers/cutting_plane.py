r"""Polytope objectives with the limits free at musculoskeletal scale, by cutting planes with exact separation.

The exact set of one posture (MFE: a section of the torque zonotope; DME / IME: an image of it) is

.. math::
    P(r) = \{T A u - T g + b :\ P_\perp A u = P_\perp g,\ r_j(\rho_j - 1) \le u_j \le r_j(\rho_j + 1)\}

with, for the MFE, :math:`T = (J J^T)^{-1} J` and :math:`P_\perp` a basis of the null space of ``J`` (``b = 0``),
and for the DME / IME :math:`T = G` of :func:`manipulability.output_maps.output_maps`, its bias ``b``, no
:math:`P_\perp` rows and ``g = 0``. For ANY torque-space multiplier :math:`\lambda` (``J\lambda = d``) the set lies in
the halfspace

.. math::
    d\cdot y \le h(\lambda, r) = \sum_j r_j\,(\rho_j\, a_j\cdot\lambda + |a_j\cdot\lambda|) - \lambda\cdot g
    + d\cdot b,

linear in the half-ranges ``r``; its support in ``d`` is the minimum over such :math:`\lambda` (LP duality), reached
at the dual :math:`\lambda = T^T d - P_\perp^T y` of the support LP (``y`` its equality duals). So the inradius about
the operating point ``o`` (``0`` for the MFE, ``b`` for the DME / IME) is
:math:`\min_{\|d\| = 1} \min_\lambda h(\lambda, r) - d\cdot o`, a minimum of functions linear in ``r``, and

.. math::
    \max_{r \in \mathcal D,\, t}\ t\quad \text{s.t. } t \le h(\lambda, r) - d\cdot o \ \text{ for every } (\lambda, d)
    \text{ of every posture}

is an LP with finitely many (the facets', but :math:`\binom{m}{n-1}` candidate) rows. This module never lists them:
Kelley's cutting planes with an in-out stabilisation (Ben-Ameur and Neto 2007). The master LP on the rows found so
far gives ``r_out`` and an upper bound; the exact separation at a point ``r_s`` between the best design ``r_in`` and
``r_out`` builds each posture's set :math:`P(r_s)` by an iterative hull of exact supports (the batched dual simplex of
:mod:`manipulability.section`), localised: only facets of the inner hull closer to ``o`` than the master's bound are
refined, so it ends with the exact inradius where it is below the bound and "at least the bound" elsewhere. Every
support LP of the hull gives a row (its dual); the exact value at ``r_s`` is a lower bound. When no new row cuts off
``r_out``, ``r_out`` itself is separated. It stops when upper - lower <= ``tol`` relative: certificate ``global``.

Supported: the MFE (any arm, gravity included: a design whose set is empty gets a row of the hold LP, the torque a
joint direction that does not move the tip needs), the DME and IME; index ``w_m`` (inradius) and ``support``; single
failures (a component per failed actuator, its box zero); aggregates ``min`` and ``mean`` / ``weighted`` (a ``t`` per
posture). Not: ``geomean`` (the master would be a cone program), ``w_v``, ``w_r``, the velocity set, free alignment.
Per-posture alignments :math:`A(q)` (N, n, m) are taken natively.

Order in :data:`optimize.solvers.REGISTRY`: after the enumerating solvers, which decline (:func:`enumeration_reason`)
above :data:`ENUMERATION_LIMIT` candidate facets per posture; this solver says yes whenever it can.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from manipulability.errors import DesignError, SingularPostureError, SolverError, ValueDomainError
from manipulability.output_maps import output_maps
from manipulability.section import SectionProblem, batch_support, section_problem

from ..objectives import Objective
from ..problem import DesignProblem
from ..solution import Certificate, Solution

__all__ = ["NAME", "supports", "solve", "SplitProblem", "CuttingPlaneResult", "split_problem", "mfe_split",
           "cutting_plane",
           "exact_values", "enumeration_reason", "ENUMERATION_LIMIT"]

NAME = "cutting_plane"

#: Candidate facet pairs per posture (:math:`\binom{m}{n-1}` for the MFE, :math:`\binom{m}{k-1}` for an image) above
#: which the enumerating solvers (fast, cvxpy_clarabel, ipopt) decline a polytope objective and this one takes it.
ENUMERATION_LIMIT = 20_000

#: Default relative gap between the upper and the lower bound.
GAP_RTOL = 1e-6

#: A facet of the inner hull is final when the support in its normal exceeds it by at most this times the set's size.
HULL_TOL = 1e-11

log = logging.getLogger(__name__)


# -- which problems ----------------------------------------------------------------------------------------------------

def posture_dependent(actuation) -> bool:
    """Whether an actuation's alignment changes with posture (``Actuation.posture_dependent``, where it exists)."""
    return bool(getattr(actuation, "posture_dependent", False))


def candidate_count(o: Objective, n: int, k: int, m: int) -> int:
    """Candidate facet pairs (``+-`` normals) per posture the enumerating solvers build for objective ``o``."""
    if o.measure == "MFE":
        return math.comb(m, n - 1) if k != n or o.index == "w_m" else 1
    return math.comb(m, k - 1)


def enumeration_reason(problem: DesignProblem) -> str | None:
    """Why an enumerating solver declines ``problem`` (``None`` if it may take it): a polytope term with more than
    :data:`ENUMERATION_LIMIT` candidate facet pairs per posture (with A(q), every posture has its own)."""
    n, k, m = problem.space.n_joints, problem.data.J.shape[1], problem.space.n_actuators
    terms = problem.terms + ((problem.constraint,) if problem.constraint is not None else ())
    for o in terms:
        if o.representation == "polytope" and o.measure != "velocity" and o.index in ("w_m", "support"):
            count = candidate_count(o, n, k, m)
            if count > ENUMERATION_LIMIT:
                what = f"C({m}, {n - 1})" if o.measure == "MFE" else f"C({m}, {k - 1})"
                return (f"{what} = {count:,} candidate facet pairs per posture, above {ENUMERATION_LIMIT:,}; "
                        "solver 'cutting_plane' separates them exactly instead")
    return None


def supports(problem: DesignProblem) -> str | None:
    """Why the cutting-plane solver does not take ``problem`` (``None`` if it does): one polytope ``w_m`` or
    ``support`` term of the MFE, DME or IME, aggregated by ``min``, ``mean`` or ``weighted``, with the limits free
    and the alignment fixed, no Pareto constraint."""
    space, o = problem.space, problem.objective
    if not space.limits_free:
        return "the limits are fixed (no budget)"
    if space.alignment_free:
        return "alignment coefficients are free (bilinear in limits and alignment)"
    if problem.combined or problem.constraint is not None:
        return "combined objectives and Pareto constraints are not on the cutting-plane path"
    assert isinstance(o, Objective)
    if o.representation != "polytope":
        return f"representation {o.representation!r} is not a polytope"
    if o.measure == "velocity":
        return "the velocity set does not depend on the torque limits"
    if o.index not in ("w_m", "support"):
        return f"polytope {o.index} is not a minimum of functions linear in the limits"
    if o.posture_aggregate not in ("min", "mean"):
        return f"aggregate {o.aggregate!r} needs a cone program (the cutting planes take 'min', 'mean', 'weighted')"
    if problem.data.J.shape[1] < 2 and o.index == "w_m":
        return "the inradius needs a task dimension of at least 2"
    return None


# -- the problem on arrays ---------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class SplitProblem:
    r"""A strength split on arrays: maximise the aggregate of an index of :math:`P_p(r)` over the design set.

    Attributes
    ----------
    T : (N, k, n) output map from torque (see the module); ``Pp`` (N, r, n) the consistency rows (r = 0 for images);
        ``JT`` (N, n, k) the transposed Jacobians of the MFE (``None`` for images).
    g : (N, n) torque bias; ``b`` (N, k) output bias; ``op`` (N, k) operating point of the inradius.
    A : (N, n, m) alignment per posture.
    rho : (m,) centre ratios (box :math:`r_j(\rho_j + [-1, 1])`: 0 symmetric, 1 pull-only).
    index : "w_m" or "support" (with ``direction`` (k,)); ``aggregate`` "min" or "mean" with ``weights`` (N,)
        summing to 1; ``failures``: each posture at its worst single-actuator failure.
    E, w, lo, hi, budget : the design set in group variables ``z``: ``r = E z``, ``w . z = budget``,
        ``lo <= z <= hi``.
    """

    T: np.ndarray
    Pp: np.ndarray
    g: np.ndarray
    b: np.ndarray
    op: np.ndarray
    A: np.ndarray
    rho: np.ndarray
    index: str
    aggregate: str
    weights: np.ndarray
    E: np.ndarray
    w: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    budget: float
    direction: np.ndarray | None = None
    failures: bool = False
    JT: np.ndarray | None = None

    @property
    def n_postures(self) -> int:
        """N."""
        return self.T.shape[0]

    @property
    def owners(self) -> int:
        """Number of bound variables t of the master (1 for "min", N for "mean")."""
        return 1 if self.aggregate == "min" else self.n_postures


def _mfe_maps(J: np.ndarray, g: np.ndarray):
    """T = (J J^T)^-1 J and P_perp per posture, computed as :func:`manipulability.section.section_problem` does."""
    N, k, n = J.shape
    T, Pp = np.empty((N, k, n)), np.empty((N, n - k, n))
    JT = np.ascontiguousarray(np.swapaxes(J, 1, 2))
    for i in range(N):
        U, _, _ = np.linalg.svd(JT[i])
        T[i], Pp[i] = np.linalg.pinv(JT[i]), U[:, k:].T
    return T, Pp, JT


def split_problem(problem: DesignProblem) -> SplitProblem:
    """The :class:`SplitProblem` of a design problem this solver :func:`supports`."""
    space, data, o = problem.space, problem.data, problem.objective
    assert isinstance(o, Objective)
    N, k, n = data.J.shape
    A = alignments(space.start, data)
    if o.measure == "MFE":
        _, _, g = output_maps(data, None, "MFE")
        T, Pp, JT = _mfe_maps(data.J, g)
        b = op = np.zeros((N, k))
    else:
        _, T, b = output_maps(data, None, o.measure, o.payload_mass)
        Pp, g, op, JT = np.zeros((N, 0, n)), np.zeros((N, n)), b, None
    ds = space.design_set
    return SplitProblem(T, Pp, np.asarray(g, dtype=float), b, op, A, np.asarray(space.centre_ratio, dtype=float),
                        o.index, o.posture_aggregate, o.posture_weights(N), ds.E, ds.w, ds.lo, ds.hi, ds.b,
                        o.direction, o.failures, JT)


def mfe_split(J, A, rho, budget: float, *, gravity=None, budget_weights=None, lower=None, upper=None,
              index: str = "w_m", aggregate: str = "min", weights=None, direction=None,
              failures: bool = False) -> SplitProblem:
    r"""A :class:`SplitProblem` of the MFE from plain arrays (no arm, no design space): the way benchmarks and
    tests call it on random matrices.

    .. math::
        \max_{r}\ \operatorname{agg}_p\ w\big(\{f : J_p^T f + g_p = A_p u,\ r_j(\rho_j - 1) \le u_j \le
        r_j(\rho_j + 1)\}\big)\quad \text{s.t. } w\cdot r = b,\ r^{lo} \le r \le r^{hi}

    Parameters
    ----------
    J : (N, k, n) task Jacobians; ``A`` (n, m) or (N, n, m) alignments; ``rho`` (m,) centre ratios (0 symmetric,
        1 pull-only); ``budget`` b; ``gravity`` (N, n) torques g (default 0); ``budget_weights`` w (default 1);
        ``lower``, ``upper`` (m,) half-range bounds (default 0, inf); ``index`` "w_m" or "support" (with
        ``direction`` (k,), unit); ``aggregate`` "min" or "mean" (``weights`` (N,), default equal); ``failures``.
    """
    J = np.asarray(J, dtype=float)
    N, k, n = J.shape
    A = np.broadcast_to(np.asarray(A, dtype=float), (N, n, np.shape(A)[-1]))
    m = A.shape[2]
    g = np.zeros((N, n)) if gravity is None else np.asarray(gravity, dtype=float)
    T, Pp, JT = _mfe_maps(J, g)
    wt = np.full(N, 1.0 / N) if weights is None else np.asarray(weights, dtype=float) / np.sum(weights)
    d = None if direction is None else np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return SplitProblem(T, Pp, g, np.zeros((N, k)), np.zeros((N, k)), A, np.broadcast_to(np.asarray(rho, float), (m,)),
                        index, aggregate, wt, np.eye(m), np.ones(m) if budget_weights is None
                        else np.asarray(budget_weights, dtype=float), np.zeros(m) if lower is None
                        else np.asarray(lower, dtype=float), np.full(m, np.inf) if upper is None
                        else np.asarray(upper, dtype=float), float(budget), d, failures, JT)


def alignments(actuation, data) -> np.ndarray:
    """The alignment at each posture, (N, n, m): ``actuation.alignments(data)`` where the alignment depends on
    posture, the constant one broadcast otherwise."""
    N = data.n_postures
    if posture_dependent(actuation):
        A = np.asarray(actuation.alignments(data), dtype=float)
        return np.broadcast_to(A, (N,) + A.shape[-2:])
    A = np.asarray(actuation.alignment, dtype=float)
    return np.broadcast_to(A, (N,) + A.shape)


# -- the rows ----------------------------------------------------------------------------------------------------------

@dataclass(eq=False)
class _Rows:
    """The master's rows ``t_owner <= coef . r + c0`` (``owner = -1``: a hold row ``0 <= coef . r + c0``)."""

    m: int
    coef: list = field(default_factory=list)
    c0: list = field(default_factory=list)
    owner: list = field(default_factory=list)

    def add(self, coef: np.ndarray, c0: np.ndarray, owner: int) -> None:
        self.coef.append(np.atleast_2d(coef))
        self.c0.append(np.atleast_1d(c0))
        self.owner.append(np.full(len(np.atleast_1d(c0)), owner))

    def arrays(self):
        return np.vstack(self.coef), np.concatenate(self.c0), np.concatenate(self.owner)

    def model(self, r: np.ndarray, n_owners: int) -> np.ndarray:
        """The model's bound on each owner's t at ``r`` (N_owners,)."""
        C, c0, own = self.arrays()
        vals = C @ r + c0
        out = np.full(n_owners, np.inf)
        live = own >= 0
        np.minimum.at(out, own[live], vals[live])
        return out


def _component(sp: SplitProblem, p: int, failed: int, r: np.ndarray, basis=None):
    """The support LPs of posture ``p`` with actuator ``failed`` (-1: none) switched off, on the actuators with a
    live box at ``r``: ``(SectionProblem, active columns)``. Its basis is ``basis`` (r,) (actuator indices, e.g. of a
    facet found at an earlier design) where it is one, else r well-conditioned columns of the consistency rows
    (pivoted QR): the batched dual simplex needs a basis, not a feasible one; an empty set shows as an infeasible
    support LP (:func:`_supports`)."""
    act = r > 1e-14 * max(float(np.max(r)), 1e-300)
    if failed >= 0:
        act[failed] = False
    cols = np.flatnonzero(act)
    A = sp.A[p][:, cols]
    lo, hi = r[cols] * (sp.rho[cols] - 1), r[cols] * (sp.rho[cols] + 1)
    W, E = sp.T[p] @ A, sp.Pp[p] @ A
    rr = E.shape[0]
    B = None
    if rr and basis is not None:
        where = np.searchsorted(cols, basis)
        if np.all(where < cols.size) and np.all(cols[np.minimum(where, cols.size - 1)] == basis):
            B = where
            if np.linalg.cond(E[:, B]) > 1e10:
                B = None
    if rr and B is None:
        if cols.size < rr:
            raise SingularPostureError(f"posture {p}: {cols.size} live actuators cannot span the {rr} joint "
                                       "directions that do not move the tip")
        _, _, piv = scipy.linalg.qr(E, pivoting=True, mode="economic")
        B = np.sort(piv[:rr])
    prob = SectionProblem(W, sp.T[p] @ sp.g[p] - sp.b[p], E, sp.Pp[p] @ sp.g[p], lo, hi,
                          np.zeros(0, dtype=int) if B is None else B.astype(int), lo.copy())
    return prob, cols


def _supports(sp: SplitProblem, p: int, prob: SectionProblem, cols, d, bases=None):
    """:func:`manipulability.section.batch_support` in directions ``d``; an infeasible LP is checked by HiGHS
    (:func:`manipulability.section.section_problem`: ValueDomainError for an empty set) and retried from its
    basis."""
    try:
        return batch_support(prob, d, bases=bases)
    except SolverError:
        if sp.JT is None:
            raise
        again = section_problem(sp.JT[p], sp.A[p][:, cols], prob.lower, prob.upper, sp.g[p])
        return batch_support(again, d)


def _cuts(sp: SplitProblem, p: int, failed: int, prob: SectionProblem, d: np.ndarray, bases: np.ndarray,
          h: np.ndarray, r: np.ndarray, about_op: bool):
    r"""Rows ``(coef (D, m), c0 (D,))`` of the directions ``d`` (D, k) from the duals of their support LPs (bases
    (D, r)); ``h`` (D,) the supports at ``r`` (a dual that does not reproduce its support is recomputed by HiGHS).

    .. math:: \lambda = T^T d - P_\perp^T y,\quad s = A^T\lambda,\quad
        \text{coef}_j = \rho_j s_j + |s_j|,\quad c_0 = -\lambda\cdot g + d\cdot b\ [- d\cdot o]
    """
    D = d.shape[0]
    rr = prob.E.shape[0]
    y = np.zeros((D, rr))
    if rr:
        c = d @ prob.W  # (D, m_active)
        EB = prob.E.T[bases]  # (D, r, r): rows are basic columns
        try:
            y = np.linalg.solve(EB, np.take_along_axis(c, bases, axis=1)[..., None])[..., 0]
        except np.linalg.LinAlgError:
            y = np.full((D, rr), np.nan)
    coef, c0 = _rows_of(sp, p, failed, d, y, about_op)
    bad = ~np.isfinite(coef @ r + c0) | (np.abs(coef @ r + c0 - h) > 1e-9 * (1.0 + np.abs(h)))
    for i in np.flatnonzero(bad):
        y[i] = _dual_by_highs(prob, d[i])
        coef[i], c0[i] = (v[0] for v in _rows_of(sp, p, failed, d[i:i + 1], y[i:i + 1], about_op))
    return coef, c0


def _rows_of(sp: SplitProblem, p: int, failed: int, d, y, about_op: bool):
    lam = d @ sp.T[p] - y @ sp.Pp[p]  # (D, n)
    s = lam @ sp.A[p]  # (D, m)
    if failed >= 0:
        s[:, failed] = 0.0
    coef = sp.rho * s + np.abs(s)
    c0 = -lam @ sp.g[p] + d @ sp.b[p] - (d @ sp.op[p] if about_op else 0.0)
    return coef, c0


def _dual_by_highs(prob: SectionProblem, d: np.ndarray) -> np.ndarray:
    """The equality duals ``y`` of the support LP in ``d`` by HiGHS."""
    res = linprog(-(d @ prob.W), A_eq=prob.E, b_eq=prob.e, bounds=list(zip(prob.lower, prob.upper)), method="highs")
    if res.status != 0:
        raise SolverError(f"support LP failed: {res.message}", status=str(res.status), solver="HiGHS")
    return -np.asarray(res.eqlin.marginals, dtype=float)


def _hold_cut(sp: SplitProblem, p: int, failed: int, r: np.ndarray):
    r"""A row ``0 <= coef . r + c0`` that ``r`` violates, for a posture whose set is empty at ``r``: the minimum of
    :math:`\sum_j r_j(\rho_j s_j + |s_j|) - \lambda\cdot g` over :math:`\lambda = P_\perp^T z`, :math:`|z| \le 1`
    (an LP in ``(z, a)`` with :math:`a_j \ge |s_j|`)."""
    Pp, A, g = sp.Pp[p], sp.A[p].copy(), sp.g[p]
    if failed >= 0:
        A[:, failed] = 0.0
    rr, m = Pp.shape[0], A.shape[1]
    S = (Pp @ A).T  # s = S z, (m, r)
    cost = np.concatenate([S.T @ (r * sp.rho) - Pp @ g, r])
    A_ub = np.block([[S, -np.eye(m)], [-S, -np.eye(m)]])
    res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(2 * m), bounds=[(-1, 1)] * rr + [(0, None)] * m, method="highs")
    if res.status != 0 or res.fun >= 0:
        raise SolverError(f"posture {p}: the set is empty but the hold LP finds no violated row ({res.message})",
                          status=str(res.status), solver="HiGHS")
    lam = res.x[:rr] @ Pp
    s = lam @ A
    return (sp.rho * s + np.abs(s))[None], np.array([-lam @ g])


# -- exact separation --------------------------------------------------------------------------------------------------

def _start_directions(k: int) -> np.ndarray:
    grid = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T
    grid = grid[np.any(grid != 0, axis=1)]
    return grid / np.linalg.norm(grid, axis=1, keepdims=True)


_MIX = np.random.default_rng(0).integers(1, 2**61, 64, dtype=np.int64)


def _plane_keys(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """One integer per plane ``[normal, offset]`` rounded to 1e-10 (equal for the triangles of one polygon)."""
    key = np.round(np.column_stack([normals, offsets]) * 1e10).astype(np.int64)
    with np.errstate(over="ignore"):
        return key @ _MIX[: key.shape[1]]


#: Singular values of the support points below this times the largest: the set is flat (or thin: more supports).
FLAT = 1e-12


def _hull(pts: np.ndarray, op: np.ndarray):
    """The convex hull of ``pts`` (V, k), built in whitened coordinates (qhull keeps its precision on a thin set),
    with its facets' unit outward normals and offsets about ``op`` in the original coordinates."""
    c = pts.mean(axis=0)
    _, sv, Vt = np.linalg.svd(pts - c, full_matrices=False)
    try:
        hull = ConvexHull((pts - c) @ Vt.T / sv)
    except QhullError as e:
        raise SingularPostureError(f"the exact set is flat (its supports do not span the {pts.shape[1]}-D "
                                   "output)") from e
    nx = (hull.equations[:, :-1] / sv) @ Vt
    size = np.linalg.norm(nx, axis=1)
    nrm = nx / size[:, None]
    off = (nx @ c - hull.equations[:, -1]) / size - nrm @ op
    return hull, nrm, off


def local_inradius(prob: SectionProblem, op: np.ndarray, target: float, extra=None, extra_bases=None,
                   tol: float = HULL_TOL, max_rounds: int = 200, support=batch_support):
    r"""The inradius about ``op`` of the exact set of ``prob`` where it is below ``target``, by an iterative hull that
    refines only the facets closer to ``op`` than ``target``.

    The inner hull ``Q`` of exact support points lies in the set ``P``, so :math:`h_Q \le h_P` and the inradius of
    ``Q`` is at most that of ``P``. The loop ends when every facet of ``Q`` closer than ``target`` is final (its
    support is its offset, to ``tol``): then if there is one, the nearest is the inradius of ``P``; if there is none,
    the inradius of ``P`` is at least ``target``.

    ``extra`` (E, k) are further first directions, with ``extra_bases`` (E, r) their first bases; ``support`` solves
    the support LPs (``support(prob, d, bases=)``, as :func:`manipulability.section.batch_support`). (One function
    of about 75 lines, about half of it docstring and the thin-set prelude: the points, bases and queried
    directions carry over from round to round.)

    Returns
    -------
    ``(value, lower, d, bases, h, (normals, bases))``: the inradius (``None``: at least ``target``), a lower bound
    on it (the inner hull's: at least ``target`` when ``value`` is ``None``), every direction
    queried (D, k) with its support LP's basis (D, r) and its support about ``op`` (D,), and the normals of the
    final hull's :data:`WARM_DIRECTIONS` facets nearest ``op`` with a vertex's basis each (where to start at a
    nearby design).
    """
    k = prob.W.shape[0]
    dirs = _start_directions(k)
    bases = np.broadcast_to(prob.basis, (len(dirs), prob.basis.size))
    if extra is not None and len(extra):
        if extra_bases is None:
            extra_bases = np.broadcast_to(prob.basis, (len(extra), prob.basis.size))
        else:  # each start direction from the basis of the nearest earlier facet
            bases = extra_bases[np.argmax(dirs @ extra.T, axis=1)]
        dirs, bases = np.vstack([dirs, extra]), np.vstack([bases, extra_bases])
    U, B, _ = support(prob, dirs, bases=bases)
    pts = U @ prob.W.T - prob.shift
    qd, qb, qh = [dirs], [B], [np.sum(pts * dirs, axis=1) - dirs @ op]
    for _ in range(k):  # a thin set: the supports across it, until it spans the output or is flat
        X = pts - pts.mean(axis=0)
        _, sv, Vt = np.linalg.svd(X, full_matrices=False)
        if sv[-1] > FLAT * sv[0]:
            break
        nd = np.vstack([Vt[-1], -Vt[-1]])
        Un, Bn, _ = support(prob, nd, bases=B[:2])
        pn = Un @ prob.W.T - prob.shift
        hn = np.sum(pn * nd, axis=1) - nd @ op
        qd.append(nd)
        qb.append(Bn)
        qh.append(hn)
        pts, B = np.concatenate([pts, pn]), np.concatenate([B, Bn])
        if hn.sum() <= FLAT * sv[0]:  # the set has no width across nd: its inradius is min(h(nd))
            v = float(np.min(hn))
            return v, v, np.vstack(qd), np.vstack(qb), np.concatenate(qh), (nd, Bn)
    final = np.zeros(0, dtype=np.int64)
    for _ in range(max_rounds):
        hull, nrm, off = _hull(pts, op)
        scale = float(np.max(np.linalg.norm(pts[hull.vertices] - op, axis=1)))
        keys = _plane_keys(nrm, off / max(scale, 1e-300))
        low = off < target
        open_ = low & ~np.isin(keys, final)
        if not open_.any():
            break
        idx = np.flatnonzero(open_)
        _, first = np.unique(keys[idx], return_index=True)
        rep = idx[np.sort(first)]
        Un, Bn, _ = support(prob, nrm[rep], bases=B[hull.simplices[rep, 0]])
        pn = Un @ prob.W.T - prob.shift
        h = np.sum(pn * nrm[rep], axis=1) - nrm[rep] @ op
        qd.append(nrm[rep])
        qb.append(Bn)
        qh.append(h)
        width = np.ptp(pts[hull.vertices] @ nrm[rep].T, axis=0)  # the set's width across each facet
        new = h - off[rep] > tol * width
        final = np.concatenate([final, keys[rep[~new]]])
        pts, B = np.concatenate([pts, pn[new]]), np.concatenate([B, Bn[new]])
    else:
        raise SolverError(f"the localised hull did not close in {max_rounds} rounds", status="max_rounds",
                          solver=NAME)
    value = float(np.min(off[low])) if low.any() else None
    _, first = np.unique(keys, return_index=True)
    near = first[np.argsort(off[first])[:WARM_DIRECTIONS]]
    hull_warm = (nrm[near], B[hull.simplices[near, 0]])
    return value, float(np.min(off)), np.vstack(qd), np.vstack(qb), np.concatenate(qh), hull_warm


def _components(sp: SplitProblem):
    """The exact sets of the objective: ``(posture, failed actuator or -1, owner)``."""
    m = sp.A.shape[2]
    failed = range(m) if sp.failures else (-1,)
    return [(p, j, 0 if sp.aggregate == "min" else p) for p in range(sp.n_postures) for j in failed]


#: Facets of a component's last hull (the nearest to the operating point) its next separation starts from.
WARM_DIRECTIONS = 100

#: Rows a component adds per separation at most (its most violated): the master stays small.
ROWS_PER_SEPARATION = 200


def _separate_one(sp: SplitProblem, comp, r: np.ndarray, target: float, warm: dict):
    """The exact value of one component at ``r`` where below ``target`` (``None``: at least ``target``; ``-inf``: the
    set is empty), a lower bound on it, and its rows ``(coef, c0, hold)`` violated at ``r`` (the
    :data:`ROWS_PER_SEPARATION` most violated). ``warm[(p, j)]``: the directions and bases (actuator indices) of
    its last hull's nearest facets, where it starts."""
    p, j, _ = comp
    wd, wb = warm.get(comp[:2], (None, None))
    try:
        prob, cols = _component(sp, p, j, r, None if wb is None else wb[0])
        if sp.index == "support":
            d = _direction(sp)
            u, B, _ = _supports(sp, p, prob, cols, d)
            h = np.sum((u @ prob.W.T - prob.shift) * d, axis=1)
            coef, c0 = _cuts(sp, p, j, prob, d, B, h, r, about_op=False)
            return float(h[0]), float(h[0]), coef, c0, False
        eb = None
        if wb is not None and prob.basis.size:
            where = np.searchsorted(cols, wb)
            ok = np.all((where < cols.size) & (cols[np.minimum(where, cols.size - 1)] == wb))
            eb = where if ok else None
        value, lower, d, B, h, (hd, hb) = local_inradius(prob, sp.op[p], target, wd, eb,
                                        support=lambda q, dd, bases: _supports(sp, p, q, cols, dd, bases))
    except ValueDomainError:  # empty set: the design cannot hold the arm
        coef, c0 = _hold_cut(sp, p, j, r)
        return -np.inf, -np.inf, coef, c0, True
    scale = max(abs(target) if np.isfinite(target) else 0.0, float(np.max(np.abs(h))))
    bad = np.flatnonzero(h < target - 1e-12 * scale)
    bad = bad[np.argsort(h[bad])[:ROWS_PER_SEPARATION]]
    coef, c0 = _cuts(sp, p, j, prob, d[bad], B[bad], h[bad], r, about_op=True)
    warm[comp[:2]] = (hd, cols[hb] if hb.shape[1] else None)
    return value, lower, coef, c0, False


@dataclass(eq=False)
class _Memory:
    """What separations keep per component ``(p, j)``: ``warm`` its last hull's nearest facets (directions, bases),
    ``bounds`` the designs separated with a lower bound of its value there (for :meth:`lower_bound`)."""

    homogeneous: bool
    warm: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)

    def lower_bound(self, key, r: np.ndarray) -> float:
        r"""A lower bound on the inradius of component ``key`` at ``r`` from the designs already separated, where
        the sets are homogeneous (no torque bias, boxes holding 0: :math:`P(s r) = s P(r)` about the operating
        point, and larger half-ranges give a larger set): concave and 1-homogeneous, the inradius is superadditive,
        so :math:`v(r) \ge \sum_i \mu_i v(r_i)` for :math:`\mu \ge 0`, :math:`\sum_i \mu_i r_i \le r`;
        the bound is the best single term, :math:`\max_i v(r_i) \min_j r_j / r_{ij}`."""
        if not self.homogeneous or key not in self.bounds:
            return -np.inf
        R, v = (np.array(x) for x in zip(*self.bounds[key]))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(R > 0, r[None, :] / R, np.inf)
        return float(np.max(np.min(ratio, axis=1) * v))

    def remember(self, key, r: np.ndarray, value: float) -> None:
        if self.homogeneous and np.isfinite(value) and value > 0:
            self.bounds.setdefault(key, []).append((r.copy(), value))
            del self.bounds[key][:-BOUND_DESIGNS]


#: Designs per component :class:`_Memory` keeps for its lower bounds.
BOUND_DESIGNS = 40


def separate(sp: SplitProblem, r: np.ndarray, rows: _Rows, memory: _Memory, running: bool = False) -> np.ndarray:
    """The exact value of each owner (N_owners,) at ``r``, adding to ``rows`` every row violated there. Each
    component is separated against the model's bound at ``r`` (with ``running`` and ``min``: against the lowest
    exact value found so far, when lower: the exact minimum at less cost); a component whose lower bound
    (:meth:`_Memory.lower_bound`) is already at that target is skipped."""
    model = rows.model(r, sp.owners)
    out = np.full(sp.owners, np.inf)
    for comp in _components(sp):
        o = comp[2]
        target = min(model[o], out[o]) if running else model[o]
        if sp.index == "w_m" and memory.lower_bound(comp[:2], r) >= target:
            out[o] = min(out[o], target)
            continue
        value, lower, coef, c0, hold = _separate_one(sp, comp, r, target, memory.warm)
        if len(c0):
            rows.add(coef, c0, -1 if hold else o)
        v = target if value is None else value
        memory.remember(comp[:2], r, v if value is not None else max(lower, target))
        out[o] = min(out[o], v)
    return out


def _direction(sp: SplitProblem) -> np.ndarray:
    """The support direction as one row (1, k)."""
    assert sp.direction is not None
    return sp.direction[None, :]


def _initial_rows(sp: SplitProblem) -> _Rows:
    """Rows valid for every design (the dual y = 0): the directions +-e_i (inradius) or the support direction."""
    m, k = sp.A.shape[2], sp.T.shape[1]
    rows = _Rows(m)
    d = _direction(sp) if sp.index == "support" else np.vstack([np.eye(k), -np.eye(k)])
    for p, j, o in _components(sp):
        coef, c0 = _rows_of(sp, p, j, d, np.zeros((d.shape[0], sp.Pp.shape[1])), sp.index == "w_m")
        rows.add(coef, c0, o)
    return rows


def _master(sp: SplitProblem, rows: _Rows, zscale: float, tscale: float):
    r"""The master LP :math:`\max \sum_o \omega_o t_o` over the design set and the rows (HiGHS), in variables scaled
    to about 1: ``(z, t (N_owners,), upper bound)``."""
    C, c0, own = rows.arrays()
    G, n_t = sp.E.shape[1], sp.owners
    Cz = (C @ sp.E) * (zscale / tscale)
    T = np.zeros((len(c0), n_t))
    live = own >= 0
    T[np.flatnonzero(live), own[live]] = 1.0
    wt = np.ones(1) if sp.aggregate == "min" else sp.weights
    hi = [None if not np.isfinite(h) else h / zscale for h in sp.hi]
    res = linprog(np.concatenate([np.zeros(G), -wt]), A_ub=np.hstack([-Cz, T]), b_ub=c0 / tscale,
                  A_eq=np.concatenate([sp.w * zscale / sp.budget, np.zeros(n_t)])[None], b_eq=[1.0],
                  bounds=[(lo / zscale, h) for lo, h in zip(sp.lo, hi)] + [(None, None)] * n_t, method="highs",
                  options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    if res.status != 0:
        raise SolverError(f"the cutting-plane master LP failed: {res.message}", status=str(res.status),
                          solver="HiGHS")
    z, t = res.x[:G] * zscale, res.x[G:] * tscale
    return z, t, float(wt @ t)


@dataclass(frozen=True, eq=False)
class CuttingPlaneResult:
    """What :func:`cutting_plane` found: the best design ``half_range`` (m,), its exact ``value`` (a lower bound on
    the optimum) and ``owner_values`` (per posture for "mean"), the master's ``upper`` bound, the ``iterations``
    (master LPs), ``rows`` in the master at the end, ``separations`` (points separated), ``converged``,
    ``seconds``, and ``scale``, the size of the values (a row's value at the equal split; gaps near 0 are
    measured against 1e-9 of it)."""

    half_range: np.ndarray
    value: float
    owner_values: np.ndarray
    upper: float
    iterations: int
    rows: int
    separations: int
    converged: bool
    seconds: float
    scale: float = 1.0

    @property
    def gap(self) -> float:
        """The certified gap: upper bound minus value."""
        return self.upper - self.value


def _aggregate(sp: SplitProblem, f: np.ndarray) -> float:
    return float(f[0]) if sp.aggregate == "min" else float(sp.weights @ f)


def cutting_plane(sp: SplitProblem, z0: np.ndarray | None = None, *, tol: float = GAP_RTOL, max_iter: int = 200,
                  alpha: float = 0.5) -> CuttingPlaneResult:
    r"""Maximise the split problem by in-out cutting planes with exact separation (see the module docstring).

    Parameters
    ----------
    sp : the problem.
    z0 : a design in group variables strictly inside the design set (the first inner point; default the equal
        split :math:`z_i = b / \sum_i w_i`, which must then lie inside the bounds).
    tol : stop when :math:`U - L \le tol\,|U|` (U the master's bound, L the best exact value).
    max_iter : master LPs before stopping unconverged.
    alpha : the separation point :math:`r_{in} + \alpha (r_{out} - r_{in})`.
    """
    t0 = time.perf_counter()
    rows, warm = _initial_rows(sp), _Memory(_homogeneous(sp))
    if z0 is None:
        z0 = np.full(sp.E.shape[1], sp.budget / float(np.sum(sp.w)))
        if np.any(z0 <= sp.lo) or np.any(z0 >= sp.hi):
            raise ValueDomainError("the equal split is not strictly inside the half-range bounds: give z0")
    z_in = np.asarray(z0, dtype=float)
    f_in = separate(sp, sp.E @ z_in, rows, warm, running=True)
    best = _aggregate(sp, f_in)
    zscale = sp.budget / float(np.sum(sp.w))
    tscale = float(np.max(np.abs(rows.arrays()[0]))) * zscale or 1.0  # the size of a row's value at a typical split

    def done(upper: float) -> bool:  # the gap, relative, or absolute at 1e-9 of the values' size near 0
        return upper - best <= tol * max(abs(upper), 1e-9 * tscale)

    upper, it, seps = np.inf, 0, 1
    while it < max_iter:
        it += 1
        z_out, t_out, upper = _master(sp, rows, zscale, tscale)
        if done(upper):
            break
        z_s = z_in + alpha * (z_out - z_in)
        f_s = separate(sp, sp.E @ z_s, rows, warm)
        seps += 1
        if _aggregate(sp, f_s) > best:
            z_in, f_in, best = z_s, f_s, _aggregate(sp, f_s)
        r_out = sp.E @ z_out
        cut_off = _aggregate(sp, np.minimum(t_out, rows.model(r_out, sp.owners))) < upper - 1e-9 * abs(upper)
        if not cut_off:
            try:
                f_o = separate(sp, r_out, rows, warm)
                seps += 1
            except (DesignError, SolverError) as e:  # a degenerate vertex of the design set: move closer instead
                log.info("separation at the master's design failed (%s); alpha %.3g -> %.3g", e, alpha,
                         (1 + alpha) / 2)
                alpha = (1 + alpha) / 2
                continue
            if _aggregate(sp, f_o) > best:
                z_in, f_in, best = z_out, f_o, _aggregate(sp, f_o)
    converged = done(upper)
    return CuttingPlaneResult(sp.E @ z_in, best, f_in, upper, it, len(rows.arrays()[1]), seps, converged,
                              time.perf_counter() - t0, tscale)


def exact_values(sp: SplitProblem, r: np.ndarray) -> np.ndarray:
    """The exact value of each owner of ``sp`` at half-ranges ``r`` (for "min" one value, the worst case)."""
    return separate(sp, np.asarray(r, dtype=float), _initial_rows(sp), _Memory(False), running=True)


def _homogeneous(sp: SplitProblem) -> bool:
    """Whether every set is 1-homogeneous in ``r`` about its operating point and grows with ``r``."""
    return not np.any(sp.g) and bool(np.all(np.abs(sp.rho) <= 1.0))


# -- the registry entry ------------------------------------------------------------------------------------------------

def solve(problem: DesignProblem, **_) -> Solution | None:
    """The certified optimum of ``problem`` by :func:`cutting_plane` from the design set's start, or ``None`` short
    of its gap in ``max_iter`` master LPs."""
    sp = split_problem(problem)
    tol = problem.tol or GAP_RTOL
    res = cutting_plane(sp, problem.space.design_set.start, tol=tol, max_iter=problem.max_iter or 200)
    log.info("cutting planes: %d master LPs, %d separations, %d rows, gap %.3g in %.2f s", res.iterations,
             res.separations, res.rows, res.gap, res.seconds)
    if not res.converged:
        log.info("the cutting planes stop at gap %.3g after %d master LPs", res.gap, res.iterations)
        return None
    o = problem.objective
    assert isinstance(o, Objective)
    extras: dict = {"lower_bound": res.value, "rows": res.rows, "separations": res.separations,
                    "seconds": res.seconds}
    term = None
    if enumeration_reason(problem) is None:
        try:
            term = problem.evaluate(res.half_range)
        except DesignError as e:  # e.g. the support of a redundant arm's MFE, which the library does not evaluate
            log.info("the library does not evaluate this objective (%s): the exact values found are reported", e)
    if term is None:  # at scale the library would build these sets again: the exact values found are reported
        term = (_library_value(sp, res),)
        start = _library_value(sp, None, exact_values(sp, problem.space.start.half_range))
        extras["references"] = ((start,), _conventional(problem))
    gap = max(res.gap, 0.0)
    cert = Certificate("global", duality_gap=gap, relative_gap=gap / max(abs(res.value), 1e-9 * res.scale))
    return Solution(res.half_range, problem.space.alignment_values(), max(res.upper, term[0]), term, "optimal",
                    "CUTTING-PLANE/HIGHS", NAME, res.iterations, cert, extras)


def _library_value(sp: SplitProblem, res: CuttingPlaneResult | None, f=None) -> float:
    """The objective as the library evaluates it: an inradius below zero (the operating point outside) is 0."""
    f = res.owner_values if res is not None else f
    if sp.index == "w_m":
        f = np.maximum(f, 0.0)
    return _aggregate(sp, f)


def _conventional(problem: DesignProblem) -> tuple:
    """The conventional arm's value (one actuator per joint: few candidates, the library evaluates it)."""
    from ..evaluate import objective_value

    o = problem.objective
    assert isinstance(o, Objective)
    oc = o.with_c_comp(problem.conventional_c_comp) if problem.conventional_c_comp is not None else o
    try:
        return (objective_value(oc, problem.arm, problem.data, problem.space.conventional()),)
    except DesignError as e:
        log.info("conventional arm not evaluated: %s", e)
        return (None,)
