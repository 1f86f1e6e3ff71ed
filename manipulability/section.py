r"""Exact force sets of redundant arms at musculoskeletal scale: an iterative hull of exact supports.

The MFE of a redundant arm (``n > k`` joints, ``m`` actuators) is the section of the n-D torque zonotope by the k-D
range of :math:`J^T` (eqs. 15, 25 of the paper),

.. math::
    P = \{f \in \mathbb{R}^k : \exists u,\ u_{lo} \le u \le u_{hi},\ A u = J^T f + g\}.

:mod:`manipulability.polytopes` builds it from its candidate facets, :math:`\binom{m}{n-1}` of them (15.9 million at
``n = 7, m = 50``). This module never enumerates candidates; it builds the set from exact supports.

**Eliminating f.** With :math:`M = (J J^T)^{-1} J` (k x n) and :math:`P_\perp` (n-k x n) an orthonormal basis of the
null space of ``J`` (the joint directions that do not move the tip), :math:`A u - g \in \mathrm{range}(J^T)` is
:math:`P_\perp (A u - g) = 0`, and then :math:`f = M (A u - g)`. So P is the image under :math:`W = M A` (shifted by
:math:`-M g`) of :math:`Q = \{u \in [u_{lo}, u_{hi}] : E u = e\}`, :math:`E = P_\perp A`, :math:`e = P_\perp g`, and
its support in direction ``d`` is the box LP with only ``r = n - k`` equality rows

.. math::
    h_P(d) = \max_u \{(W^T d)^T u : E u = e,\ u_{lo} \le u \le u_{hi}\} - d^T M g.

**Supports in batches.** These LPs share their constraints and differ only in the objective, so they are solved
together by a bounded-variable dual simplex vectorised over the directions of a round (numpy; r x r basis inverses
kept by rank-one updates and refreshed every 20 steps): from a basis (r columns of ``E``) every non-basic effort sits
at the bound its reduced cost points to, which is dual feasible for any objective; while a basic effort lies outside
its box, it leaves at the violated bound and the dual ratio test picks the effort that enters. Each direction is
warm-started from the optimal basis of a vertex of the facet it probes, so it needs a few steps (2.5 on average at
``m = 50``). Directions that do not converge in ``max_steps`` go to HiGHS one by one (``SectionResult.fallbacks``
counts them; none did in the tests and the benchmark). HiGHS also finds, once per posture, the first basis, or
reports the set empty. Each support is a basic solution, so its ``u`` is exact to rounding and gives the vertex's
actuator efforts.

**Iterative hull.** Start from the supports in :math:`\pm e_i` and the diagonal directions; then repeat: hull the
points found (:class:`scipy.spatial.ConvexHull`), query the support in the outward normal of every facet not yet
final, add each support point lying beyond its facet by more than ``tol`` (times the set's size); a facet whose
support is within ``tol`` is final (it is a face of P up to ``tol``). When no facet gains a point the inner hull is
P: every facet inequality holds for P (it is a support up to ``tol``) and every vertex is in P (it is a support point).

**Complexity.** With V vertices and F facets of P, the hull needs about V + F supports (about 3 V for k = 3) in
O(log V) rounds (each round probes every open facet at once), each support a few dual simplex steps of O(m r + r^2)
from its warm start, plus one hull of the points found per round (qhull, O(V log V) for k = 3): O(V (m r s + log V))
per round for s steps per support, with memory O(D m) for a round of D directions. Nothing depends on
:math:`\binom{m}{n-1}`. Measured (``benchmarks/musculoskeletal.py``, n = 7, k = 3, on 2 shared cores): m = 20, about
500-800 vertices, 0.25-0.35 s per posture; m = 30, 0.3 s; m = 50, about 5,000-6,000 vertices from 16,000 supports
in 12 rounds, 1.6 s, half of it in the supports and half in qhull (whose rebuild of a hull of several thousand
points, at 30-130 ms a round, is what the later rounds cost).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from ._per_posture import split_postures, varies
from .actuation import Actuation
from .arms.base import PostureData
from .errors import ShapeError, SingularPostureError, SolverError, ValueDomainError
from .output_maps import output_maps
from .polytopes import Polytope, PolytopeBatch, _finish, _Rows, use_for_large_mfe

__all__ = ["SectionProblem", "SectionResult", "section_problem", "batch_support", "section_polytope",
           "section_polytopes"]

#: Default gap (relative to the set's size) below which a facet of the inner hull is final.
TOL = 1e-11

#: A basic effort outside its box by more than this fraction of its range is infeasible (the dual simplex goes on).
FEAS = 1e-11


@dataclass(frozen=True, eq=False)
class SectionProblem:
    r"""The support LPs of one posture: :math:`\max (W^T d)^T u` s.t. :math:`E u = e`, :math:`lo \le u \le hi`.

    Attributes
    ----------
    W : (k, m) the map :math:`M A` from actuator efforts to task output.
    shift : (k,) :math:`M g`, subtracted from :math:`W u`.
    E : (r, m) the consistency rows :math:`P_\perp A`, r = n - k (may be 0 for a square arm).
    e : (r,) :math:`P_\perp g`.
    lower, upper : (m,) actuator limits.
    basis : (r,) indices of the basic actuators of a basic feasible solution ``u0``.
    u0 : (m,) that solution (non-basic efforts at a bound).
    """

    W: np.ndarray
    shift: np.ndarray
    E: np.ndarray
    e: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    basis: np.ndarray
    u0: np.ndarray


@dataclass(frozen=True, eq=False)
class SectionResult:
    """What :func:`section_polytope` computed, with its :class:`~manipulability.polytopes.Polytope`.

    Attributes
    ----------
    polytope : the exact set.
    supports : number of support LPs solved.
    rounds : number of hull rounds.
    fallbacks : supports the batched simplex handed to HiGHS.
    """

    polytope: Polytope
    supports: int
    rounds: int
    fallbacks: int


def section_problem(JT, A, lower, upper, bias=None) -> SectionProblem:
    r"""Eliminate ``f`` from :math:`J^T f = A u - g` and find one basic feasible ``u`` (HiGHS, dual simplex).

    Parameters
    ----------
    JT : (n, k) transposed task Jacobian, full column rank.
    A : (n, m) alignment (moment arms).
    lower, upper : (m,) actuator limits, ``lower <= upper``.
    bias : (n,) torque ``g`` the actuators must also supply (gravity; default 0).

    Raises
    ------
    SingularPostureError if ``JT`` loses rank (the set is unbounded); ValueDomainError if no ``u`` in the box satisfies
    the consistency rows (the set is empty).
    """
    JT = np.asarray(JT, dtype=float)
    A = np.asarray(A, dtype=float)
    if JT.ndim != 2 or A.ndim != 2 or A.shape[0] != JT.shape[0]:
        raise ShapeError(f"JT (n, k) and A (n, m) must share n rows, got shapes {JT.shape} and {A.shape}")
    n, k = JT.shape
    m = A.shape[1]
    lo = np.broadcast_to(np.asarray(lower, dtype=float), (m,)).copy()
    hi = np.broadcast_to(np.asarray(upper, dtype=float), (m,)).copy()
    if np.any(hi < lo):
        raise ValueDomainError(f"upper limits must be >= lower limits, actuator {int(np.argmax(hi < lo))} is not")
    g = np.zeros(n) if bias is None else np.asarray(bias, dtype=float)
    if g.shape != (n,):
        raise ShapeError(f"bias must have {n} entries (one per joint), got shape {g.shape}")
    U, s, _ = np.linalg.svd(JT)
    if k > n or s[-1] <= 1e-12 * max(s[0], 1e-300):
        raise SingularPostureError("the MFE set is unbounded: the Jacobian loses rank")
    M = np.linalg.pinv(JT)  # (k, n) = (J J^T)^-1 J
    Pp = U[:, k:].T  # (r, n), orthonormal, P_perp J^T = 0
    W, E, e = M @ A, Pp @ A, Pp @ g
    r = n - k
    if r == 0:
        return SectionProblem(W, M @ g, E, e, lo, hi, np.zeros(0, dtype=int), lo.copy())
    res = linprog(np.zeros(m), A_eq=E, b_eq=e, bounds=list(zip(lo, hi)), method="highs-ds")
    if res.status == 2:
        raise ValueDomainError("the MFE set is empty: the actuators cannot hold a joint direction that does not "
                               "move the tip (against gravity)")
    if res.status != 0:
        raise SolverError(f"feasibility LP failed: {res.message}", status=str(res.status), solver="HiGHS")
    u0, basis = _basic_solution(E, e, lo, hi, np.asarray(res.x, dtype=float))
    return SectionProblem(W, M @ g, E, e, lo, hi, basis, u0)


def _basic_solution(E, e, lo, hi, x):
    """A basis of ``r`` columns containing the efforts strictly inside their box, and the basic solution."""
    r, m = E.shape
    span = np.maximum(hi - lo, 1e-300)
    inside = np.flatnonzero((x - lo > 1e-9 * span) & (hi - x > 1e-9 * span))
    if len(inside) > r:
        raise SolverError(f"the feasibility LP returned {len(inside)} efforts strictly inside their limits, more "
                          f"than the {r} of a basic solution", status="not basic", solver="HiGHS")
    rest = np.setdiff1d(np.arange(m), inside)
    B = E[:, inside]
    Q = scipy.linalg.orth(B) if len(inside) else np.zeros((r, 0))
    R = E[:, rest] - Q @ (Q.T @ E[:, rest])
    _, _, piv = scipy.linalg.qr(R, pivoting=True, mode="economic")
    basis = np.concatenate([inside, rest[piv[: r - len(inside)]]]).astype(int)
    if np.linalg.matrix_rank(E[:, basis]) < r:
        raise SingularPostureError("the consistency rows lose rank: the actuators do not span the joint directions "
                                   "that do not move the tip")
    u = np.where(np.abs(x - lo) <= np.abs(x - hi), lo, hi)
    non = np.ones(m, dtype=bool)
    non[basis] = False
    u[basis] = np.linalg.solve(E[:, basis], e - E[:, non] @ u[non])
    return u, basis


def batch_support(problem: SectionProblem, directions, *, bases=None, max_steps: int | None = None):
    r"""Exact supports :math:`\max\{(W^T d)^T u : E u = e, lo \le u \le hi\}` in D directions at once.

    A bounded-variable dual simplex vectorised over the directions (see the module docstring): from a basis (``r``
    columns of ``E``), every non-basic effort sits at the bound its reduced cost points to (dual feasible), and while
    a basic effort is outside its box it leaves the basis at the violated bound, the entering effort chosen by the
    dual ratio test. Each direction starts from ``bases`` (D, r) (default: the problem's basis); directions that do
    not converge in ``max_steps`` (default ``4 m``) are solved by HiGHS.

    Returns
    -------
    ``(u, basis, fallbacks)``: (D, m) optimal efforts, (D, r) their bases, the number of HiGHS fallbacks.
    """
    P = problem
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    D, m = d.shape[0], P.W.shape[1]
    E, e, lo, hi = P.E, P.e, P.lower, P.upper
    r = E.shape[0]
    C = d @ P.W  # (D, m) objective rows
    if r == 0:
        return np.where(C > 0, hi, lo), np.zeros((D, 0), dtype=int), 0
    basis = np.broadcast_to(P.basis if bases is None else np.asarray(bases, dtype=int), (D, r)).copy()
    x = np.empty((D, m))
    at_hi = np.zeros((D, m), dtype=bool)
    span = hi - lo
    tol_rc = 1e-12 * np.maximum(np.max(np.abs(C), axis=1, keepdims=True), 1e-300)
    limit = 4 * m + 20 if max_steps is None else int(max_steps)
    rows = np.arange(D)  # the directions still iterating, and their working copies
    Ca, hia, Bia, tola = C, at_hi.copy(), basis.copy(), tol_rc
    Binv = np.linalg.inv(E.T[Bia].transpose(0, 2, 1))
    steps = 0
    left = rows[:0]
    while rows.size:
        steps += 1
        if steps % 20 == 0:
            Binv = np.linalg.inv(E.T[Bia].transpose(0, 2, 1))
        a = np.arange(rows.size)
        isb = np.zeros(Ca.shape, dtype=bool)
        isb[a[:, None], Bia] = True
        y = np.einsum("ai,aij->aj", np.take_along_axis(Ca, Bia, axis=1), Binv)  # B^T y = c_B
        s = Ca - y @ E
        hia = np.where(s > tola, True, np.where(s < -tola, False, hia)) & ~isb  # dual feasible bounds
        xa = np.where(hia, hi, lo)
        xa[isb] = 0.0
        xB = np.einsum("aij,aj->ai", Binv, e[None, :] - xa @ E.T)
        np.put_along_axis(xa, Bia, xB, axis=1)
        below = lo[Bia] - xB
        above = xB - hi[Bia]
        viol = np.maximum(below, above) / np.maximum(span[Bia], 1e-300)
        p = np.argmax(viol, axis=1)
        go = viol[a, p] > FEAS
        to_lo = below[a, p] > 0  # the leaving effort goes to this bound
        done = ~go
        if np.any(done):
            x[rows[done]], basis[rows[done]], at_hi[rows[done]] = xa[done], Bia[done], hia[done]
        if steps > limit:
            left = rows[go]
            x[left] = xa[go]
            break
        if np.any(done):
            rows, Ca, hia, Bia, tola, Binv, p, s, isb, to_lo = (
                v[go] for v in (rows, Ca, hia, Bia, tola, Binv, p, s, isb, to_lo))
            a = np.arange(rows.size)
        alpha = np.einsum("ai,im->am", Binv[a, p], E)  # row p of B^-1 E
        eligible = ~isb & np.where(to_lo[:, None], np.where(hia, alpha > 0, alpha < 0),
                                   np.where(hia, alpha < 0, alpha > 0))
        eligible &= np.abs(alpha) > 1e-12 * np.max(np.abs(alpha), axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(eligible, np.abs(s) / np.abs(alpha), np.inf)
        q = np.argmin(ratio, axis=1)
        if not np.all(np.isfinite(ratio[a, q])):
            raise SolverError("a support LP is infeasible (no entering effort in the dual ratio test)",
                              status="infeasible", solver="section")
        leave = Bia[a, p]
        hia[a, leave] = ~to_lo
        Bia[a, p] = q
        w = np.einsum("aij,ja->ai", Binv, E[:, q])  # B^-1 a_q
        piv = Binv[a, p] / w[a, p][:, None]
        Binv -= w[:, :, None] * piv[:, None, :]
        Binv[a, p] = piv
    np.clip(x, lo, hi, out=x)
    fallbacks = 0
    for row in left:  # not converged: HiGHS
        fallbacks += 1
        res = linprog(-C[row], A_eq=E, b_eq=e, bounds=list(zip(lo, hi)), method="highs-ds")
        if res.status != 0:
            raise SolverError(f"support LP failed: {res.message}", status=str(res.status), solver="HiGHS")
        x[row] = res.x
    return x, basis, fallbacks


def _facet_codes(simplices: np.ndarray) -> np.ndarray:
    """One integer per facet from its sorted vertex indices (exact for k = 3 and fewer than 2^20 points; a hash
    beyond, where a collision would only re-query a facet or skip one whose plane another final facet shares)."""
    srt = np.sort(simplices, axis=1).astype(np.int64)
    code = np.zeros(len(srt), dtype=np.int64)
    with np.errstate(over="ignore"):
        for col in srt.T:
            code = code * np.int64(1 << 20) + col
    return code


def _plane_groups(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """One integer per plane ``[normal, offset]`` rounded to 1e-11: equal for the triangles of one polygon."""
    key = np.round(np.column_stack([normals, offsets]) * 1e11).astype(np.int64)
    mix = np.random.default_rng(0).integers(1, 2**61, key.shape[1], dtype=np.int64)
    with np.errstate(over="ignore"):
        return key @ mix


def _start_directions(k: int) -> np.ndarray:
    """The 3^k - 1 directions of a cube's faces, edges and corners (unit)."""
    grid = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T
    grid = grid[np.any(grid != 0, axis=1)]
    return grid / np.linalg.norm(grid, axis=1, keepdims=True)


def section_polytope(JT, A, lower, upper, bias=None, *, measure: str = "MFE", tol: float = TOL,
                     max_rounds: int = 200) -> SectionResult:
    r"""The exact set :math:`\{f : J^T f = A u - g,\ lo \le u \le hi\}` by an iterative hull of exact supports.

    .. math::
        P = \{f \in \mathbb{R}^k : \exists u,\ u_{lo} \le u \le u_{hi},\ A u = J^T f + g\}

    (eqs. 15, 25 of the paper; pycapacity's ``human.force_polytope`` set with ``N = A``, ``torque_bias = g``, without
    its tolerance). See the module docstring for the method and its complexity.

    Parameters
    ----------
    JT : (n, k) transposed task Jacobian, full column rank, k >= 2.
    A : (n, m) alignment (moment arms).
    lower, upper : (m,) actuator limits.
    bias : (n,) torque the actuators also supply (gravity; default 0).
    measure : the name the polytope carries.
    tol : a facet is final when the support in its normal exceeds its offset by at most ``tol`` times the set's size.
    max_rounds : hull rounds before giving up (SolverError).

    Returns
    -------
    SectionResult with the :class:`~manipulability.polytopes.Polytope` (vertices, irredundant halfspaces, volume,
    inradius about ``f = 0``, support, contains; ``actuator_torques`` the basic efforts of each vertex).
    """
    prob = section_problem(JT, A, lower, upper, bias)
    k = prob.W.shape[0]
    if k < 2:
        raise ShapeError(f"section_polytope needs a task dimension k >= 2, got k = {k}")
    dirs = _start_directions(k)
    U, Bs, nfb = batch_support(prob, dirs)
    pts = U @ prob.W.T - prob.shift
    supports, rounds = len(dirs), 0
    final = np.zeros(0, dtype=np.int64)  # the facets found final, by a code of their sorted vertex indices
    hull = None
    fresh = pts  # points not yet in the hull
    while True:
        rounds += 1
        if rounds > max_rounds:
            raise SolverError(f"the iterative hull did not close in {max_rounds} rounds", status="max_rounds",
                              solver="section")
        try:
            if hull is None or len(fresh) > len(pts) // 2:  # rebuilding is cheaper than adding many points
                if hull is not None:
                    hull.close()
                hull = ConvexHull(pts, incremental=True)
            else:
                hull.add_points(fresh)
        except QhullError as e:
            raise SingularPostureError(f"the {measure} set is flat (its supports do not span the {k}-D task "
                                       "space)") from e
        scale = float(np.max(np.linalg.norm(pts[hull.vertices] - pts[hull.vertices].mean(axis=0), axis=1)))
        gap_tol = tol * scale
        nrm, off = hull.equations[:, :-1], -hull.equations[:, -1]
        codes = _facet_codes(hull.simplices)
        idx = np.flatnonzero(~np.isin(codes, final))
        if not idx.size:
            break
        same = _plane_groups(nrm[idx], off[idx] / scale)
        _, first = np.unique(same, return_index=True)
        rep = idx[np.sort(first)]
        starts = Bs[hull.simplices[rep, 0]]
        Un, Bn, fb = batch_support(prob, nrm[rep], bases=starts)
        nfb += fb
        supports += len(rep)
        pn = Un @ prob.W.T - prob.shift
        gap = np.sum(pn * nrm[rep], axis=1) - off[rep]
        new = gap > gap_tol
        closed = np.isin(same, same[np.isin(idx, rep[~new])])  # facets sharing a final facet's plane
        final = np.concatenate([final, codes[idx[closed]]])
        if not np.any(new):
            break
        fresh = pn[new]
        pts = np.concatenate([pts, fresh])
        U = np.concatenate([U, Un[new]])
        Bs = np.concatenate([Bs, Bn[new]])
    assert hull is not None
    vi = hull.vertices
    V, Uv = pts[vi], U[vi]
    nrm, off = hull.equations[:, :-1], -hull.equations[:, -1]
    _, first = np.unique(_plane_groups(nrm, off / scale), return_index=True)
    H = np.column_stack([nrm, off])[np.sort(first)]
    hull.close()
    op = np.zeros(k)
    centre = prob.W @ ((prob.lower + prob.upper) / 2) - prob.shift  # the image of the box centre
    poly = _finish(measure, V, H, op, centre, _Rows(Uv), volume=float(hull.volume))
    return SectionResult(poly, supports, rounds, nfb)


def section_polytopes(data: PostureData, actuation: Actuation, *, measure: str = "MFE",
                      tol: float = TOL) -> PolytopeBatch:
    r"""The exact MFE of a redundant arm at N postures by :func:`section_polytope`, one posture at a time.

    .. math::
        P_i = \{F : J_i^T F = A u - G(q_i),\ u_{lo} \le u \le u_{hi}\}

    Parameters
    ----------
    data : posture data of N postures (``J`` (N, k, n) with n > k; ``gravity`` (N, n)).
    actuation : alignment (n, m), or :math:`A(q)` (posture ``i`` uses :math:`A(q_i)`), and limits.
    measure : "MFE" (the only preimage measure).
    tol : see :func:`section_polytope`.

    Returns
    -------
    PolytopeBatch (volume, inradius, circumradius (N,); ``batch[i]`` the Polytope).
    """
    if measure != "MFE":
        raise ValueDomainError(f"section_polytopes computes the MFE (a section of the torque zonotope), got "
                               f"measure {measure!r}")
    if varies(actuation):
        return split_postures(section_polytopes, data, actuation, measure=measure, tol=tol)
    _, JT, bias = output_maps(data, actuation, measure)
    polys = [section_polytope(JT[i], actuation.alignment, actuation.lower, actuation.upper, bias[i],
                              measure=measure, tol=tol).polytope for i in range(data.n_postures)]
    return PolytopeBatch.from_polytopes(polys, measure)


use_for_large_mfe(section_polytopes)  # capability_polytope's "auto" path for many actuators
