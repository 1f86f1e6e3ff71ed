r"""Exact force and velocity sets of redundant arms at musculoskeletal scale: an iterative hull of exact supports.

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
by a bounded-variable dual simplex over the directions of a round, compiled with numba
(:mod:`manipulability._dual_simplex`; r x r basis inverses kept by rank-one updates and refreshed every 20 steps; a
numpy form vectorised over the directions spent most of its time on per-step array overheads, 2.5x slower at
``m = 50``): from a basis (r columns of ``E``) every non-basic effort sits
at the bound its reduced cost points to, which is dual feasible for any objective; while a basic effort lies outside
its box, it leaves at the violated bound and the dual ratio test picks the effort that enters. Each direction is
warm-started from the optimal basis of a vertex of the facet it probes, so it needs a few steps (2.5 on average at
``m = 50``). Directions that do not converge in ``max_steps`` go to HiGHS one by one (``SectionResult.fallbacks``
counts them; none did in the tests and the benchmark). HiGHS also finds, once per posture, the first basis, or
reports the set empty. Each support is a basic solution, so its ``u`` is exact to rounding and gives the vertex's
actuator efforts.

**Iterative hull** (:func:`manipulability.hull.iterative_hull`, shared with the velocity set below). Start from the
supports in :math:`\pm e_i` and the diagonal directions; then repeat: hull the points found, query the support in the
outward normal of every facet plane not yet final, add each support point lying beyond its facet by more than
``tol`` (times the set's size); a plane whose support is within ``tol`` is final (a face of P up to ``tol``). When no
facet gains a point the inner hull is P: every facet inequality holds for P (it is a support up to ``tol``) and every
vertex is in P (it is a support point).

**Velocity sets.** The velocity set of a redundant arm, :math:`\{J\dot q : |A^T\dot q| \le v\}` (k < n < m), is the
image of an n-D polytope with 2m facets, whose vertices :mod:`manipulability.polytopes` enumerates (3.9 s at
n = 7, m = 30). Its support :math:`\max (J^T d)^T\dot q` s.t. :math:`|A^T\dot q| \le v` is the second LP kind here
(:func:`velocity_support`): the dual :math:`\min \sum_i v_i |y_i|` s.t. :math:`A y = J^T d` by a dual simplex on
bases of n actuators (the limits held active), vectorised over directions like the MFE's; O(m n) per step.

**Complexity.** With V vertices and F facets of P, the hull needs about V + F supports (about 2-2.5 V for k = 3) in
O(log V) rounds (each round probes every open facet at once), each support a few dual simplex steps of O(m r + r^2)
from its warm start, plus one hull of the points found per round (qhull, O(V log V) for k = 3): O(V (m r s + log V))
per round for s steps per support, with memory O(D m) for a round of D directions. Nothing depends on
:math:`\binom{m}{n-1}`. Measured (``benchmarks/musculoskeletal.py``, n = 7, k = 3, on 2 cores shared with other
sessions): m = 50, about 5,000-6,500 vertices from 12,000-15,000 supports in 11-12 rounds, about 1 s of CPU per
posture, half in the supports and half in qhull (a hull of several thousand coplanar-rich points costs 20-100 ms a
round). Velocity sets (n = 7): m = 20 0.07 s, m = 30 0.13 s, m = 60 0.23 s per posture; n = 10, m = 60 0.7 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import linprog

from ._dual_simplex import INFEASIBLE, STEP_LIMIT, dual_simplex
from ._per_posture import split_postures, varies
from .actuation import Actuation
from .arms.base import PostureData
from .errors import ShapeError, SingularPostureError, SolverError, ValueDomainError
from .hull import iterative_hull
from .output_maps import output_maps
from .polytopes import Polytope, PolytopeBatch, _finish, _Rows, use_for_large_mfe, use_for_large_velocity

__all__ = ["SectionProblem", "SectionResult", "section_problem", "batch_support", "section_polytope",
           "section_polytopes", "VelocityProblem", "velocity_problem", "velocity_support", "velocity_polytope",
           "velocity_polytopes"]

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


def compile_kernel() -> None:
    """Compile the support kernel of :func:`batch_support` (numba), or load it from numba's cache: the first time
    in a checkout takes about 40 s on a 2-core machine. ``make test`` calls it beside mypy, so that the test worker
    processes load the kernel from the cache instead of each compiling it."""
    JT = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])  # a 3-joint arm, 2-D task: one consistency row
    batch_support(section_problem(JT, np.eye(3), -1.0, 1.0), np.eye(2))


def batch_support(problem: SectionProblem, directions, *, bases=None, max_steps: int | None = None):
    r"""Exact supports :math:`\max\{(W^T d)^T u : E u = e, lo \le u \le hi\}` in D directions at once.

    A bounded-variable dual simplex per direction (:func:`manipulability._dual_simplex.dual_simplex`, compiled; see
    the module docstring): from a basis (``r`` columns of ``E``), every non-basic effort sits at the bound its
    reduced cost points to (dual feasible), and while a basic effort is outside its box it leaves the basis at the
    violated bound, the entering effort chosen by the dual ratio test. Each direction starts from ``bases`` (D, r)
    (default: the problem's basis); directions that do not converge in ``max_steps`` (default ``4 m``) are solved by
    HiGHS.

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
    # a writable C-ordered int64 copy, so that one compiled signature serves every call (a broadcast row is
    # read-only, a gathered block may be Fortran-ordered)
    basis = np.array(np.broadcast_to(P.basis if bases is None else np.asarray(bases), (D, r)), dtype=np.int64,
                     order="C")
    limit = 4 * m + 20 if max_steps is None else int(max_steps)
    x, basis, status = dual_simplex(np.ascontiguousarray(C), np.ascontiguousarray(E), e, lo, hi, basis, limit, FEAS)
    if np.any(status == INFEASIBLE):
        raise SolverError("a support LP is infeasible (no entering effort in the dual ratio test)",
                          status="infeasible", solver="section")
    left = np.flatnonzero(status == STEP_LIMIT)
    fallbacks = 0
    for row in left:  # not converged: HiGHS
        fallbacks += 1
        res = linprog(-C[row], A_eq=E, b_eq=e, bounds=list(zip(lo, hi)), method="highs-ds")
        if res.status != 0:
            raise SolverError(f"support LP failed: {res.message}", status=str(res.status), solver="HiGHS")
        x[row] = res.x
    return x, basis, fallbacks


def _oracle(problem: SectionProblem):
    """The support oracle of ``problem`` for :func:`~manipulability.hull.iterative_hull`: points :math:`W u - Mg`,
    rows ``u``, warm starts the optimal bases."""

    def oracle(directions, warm):
        U, B, fb = batch_support(problem, directions, bases=warm)
        return U @ problem.W.T - problem.shift, U, B, fb

    return oracle


def _hull_result(prob: SectionProblem, measure: str, tol: float, max_rounds: int, extra: int) -> SectionResult:
    k = prob.W.shape[0]
    if k < 2:
        raise ShapeError(f"the iterative hull needs a task dimension k >= 2, got k = {k}")
    res = iterative_hull(_oracle(prob), k, tol=tol, max_rounds=max_rounds, name=measure, extra=extra)
    centre = prob.W @ ((prob.lower + prob.upper) / 2) - prob.shift  # the image of the box centre
    poly = _finish(measure, res.vertices, res.halfspaces, np.zeros(k), centre, _Rows(res.rows), volume=res.volume)
    return SectionResult(poly, res.supports, res.rounds, res.fallbacks)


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
    return _hull_result(prob, measure, tol, max_rounds, 0)


@dataclass(frozen=True, eq=False)
class VelocityProblem:
    r"""The support LPs of the velocity set at one posture: :math:`\max (J^T d)^T \dot q` s.t.
    :math:`|A^T \dot q| \le v`.

    Attributes
    ----------
    J : (k, n) task Jacobian.
    A : (n, m) alignment, full row rank.
    v : (m,) speed limits.
    basis : (n,) actuators whose columns of ``A`` are independent (a start for any direction).
    """

    J: np.ndarray
    A: np.ndarray
    v: np.ndarray
    basis: np.ndarray


def velocity_problem(J, A, speed_limits) -> VelocityProblem:
    r"""Check the velocity set's data and find a start basis (QR with column pivoting of ``A``).

    Parameters
    ----------
    J : (k, n) task Jacobian.
    A : (n, m) alignment, m >= n.
    speed_limits : (m,) positive actuator speed limits ``v``.

    Raises
    ------
    SingularPostureError if ``A`` loses row rank (a joint velocity moves no actuator: the set is unbounded).
    """
    J = np.asarray(J, dtype=float)
    A = np.asarray(A, dtype=float)
    if J.ndim != 2 or A.ndim != 2 or A.shape[0] != J.shape[1]:
        raise ShapeError(f"J (k, n) and A (n, m) must share n, got shapes {J.shape} and {A.shape}")
    n, m = A.shape
    v = np.broadcast_to(np.asarray(speed_limits, dtype=float), (m,)).copy()
    if np.any(~(v > 0)):
        raise ValueDomainError(f"speed limits must be positive, actuator {int(np.argmax(~(v > 0)))} is not")
    _, R, piv = scipy.linalg.qr(A, pivoting=True, mode="economic")
    if m < n or abs(R[n - 1, n - 1]) <= 1e-12 * max(abs(R[0, 0]), 1e-300):
        raise SingularPostureError("the velocity set is unbounded: the alignment loses row rank (a joint velocity "
                                   "moves no actuator)")
    return VelocityProblem(J, A, v, np.sort(piv[:n]).astype(int))


def velocity_support(problem: VelocityProblem, directions, *, bases=None, max_steps: int | None = None):
    r"""Exact supports :math:`\max\{(J^T d)^T \dot q : |A^T \dot q| \le v\}` in D directions at once.

    The dual of each LP is :math:`\min \sum_i v_i |y_i|` s.t. :math:`A y = J^T d`. A dual simplex vectorised over the
    directions works on bases of n actuators ``B`` (the rows of :math:`|A^T\dot q| \le v` held active): the
    multipliers :math:`y_B = A_B^{-1} J^T d` are dual feasible with the active side :math:`\sigma = \mathrm{sign}
    (y_B)`, and :math:`\dot q = A_B^{-T} (\sigma v_B)`; while some actuator ``j`` exceeds its limit it enters on the
    side it exceeds, and the dual ratio test (:math:`\min |y_i| / w_i` over :math:`w_i = \sigma_i \tau_j
    (A_B^{-1} a_j)_i > 0`) picks the actuator that leaves. n x n inverses by rank-one updates, refreshed every 20
    steps; O(m n) per step. Directions that do not converge in ``max_steps`` (default ``4 m + 20``) go to HiGHS.
    (About 75 lines, one loop, for the reason given in :func:`batch_support`.)

    Returns
    -------
    ``(qdot, basis, fallbacks)``: (D, n) optimal joint velocities, (D, n) their bases, the number of HiGHS fallbacks.
    """
    P = problem
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    A, v = P.A, P.v
    n, m = A.shape
    C = d @ P.J  # (D, n) objectives J^T d
    D = C.shape[0]
    basis = np.broadcast_to(P.basis if bases is None else np.asarray(bases, dtype=int), (D, n)).copy()
    X = np.empty((D, n))
    limit = 4 * m + 20 if max_steps is None else int(max_steps)
    rows = np.arange(D)
    Ca, Ba = C, basis.copy()
    tola = 1e-12 * np.maximum(np.max(np.abs(C), axis=1, keepdims=True), 1e-300)
    Binv = np.linalg.inv(A.T[Ba])  # A.T[B] is A_B^T; its inverse is A_B^-T
    sig = np.ones((D, n))
    steps = 0
    left = rows[:0]
    while rows.size:
        steps += 1
        if steps % 20 == 0:
            Binv = np.linalg.inv(A.T[Ba])
        a = np.arange(rows.size)
        y = np.einsum("aji,aj->ai", Binv, Ca)  # A_B y = c: y = (A_B^-T)^T c
        sig = np.where(y > tola, 1.0, np.where(y < -tola, -1.0, sig))
        xa = np.einsum("aij,aj->ai", Binv, sig * v[Ba])  # A_B^T x = sigma v_B
        t = xa @ A
        viol = (np.abs(t) - v) / v
        j = np.argmax(viol, axis=1)
        go = viol[a, j] > FEAS
        done = ~go
        if np.any(done):
            X[rows[done]], basis[rows[done]] = xa[done], Ba[done]
        if steps > limit:
            left = rows[go]
            X[left] = xa[go]
            break
        if np.any(done):
            rows, Ca, Ba, tola, Binv, sig, y, t, j = (v_[go] for v_ in (rows, Ca, Ba, tola, Binv, sig, y, t, j))
            a = np.arange(rows.size)
        tau = np.sign(t[a, j])
        alpha = np.einsum("aji,ja->ai", Binv, A[:, j])  # A_B^-1 a_j
        w = sig * tau[:, None] * alpha
        ok = w > 1e-12 * np.max(np.abs(w), axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(ok, np.abs(y) / w, np.inf)
        p = np.argmin(ratio, axis=1)
        if not np.all(np.isfinite(ratio[a, p])):
            raise SolverError("a velocity support LP is unbounded (no leaving actuator in the dual ratio test)",
                              status="unbounded", solver="section")
        Ba[a, p] = j
        sig[a, p] = tau
        piv = Binv[a, :, p] / alpha[a, p][:, None]  # column p of A_B^-T (row p of A_B^-1)
        Binv -= piv[:, :, None] * alpha[:, None, :]
        Binv[a, :, p] = piv
    fallbacks = 0
    for row in left:  # not converged: HiGHS
        fallbacks += 1
        res = linprog(-C[row], A_ub=np.vstack([A.T, -A.T]), b_ub=np.concatenate([v, v]),
                      bounds=[(None, None)] * n, method="highs-ds")
        if res.status != 0:
            raise SolverError(f"velocity support LP failed: {res.message}", status=str(res.status), solver="HiGHS")
        X[row] = res.x
    return X, basis, fallbacks


def velocity_polytope(J, A, speed_limits, *, tol: float = TOL, max_rounds: int = 200) -> SectionResult:
    r"""The exact velocity set of a redundant arm by an iterative hull of exact supports.

    .. math::
        P_{vel} = \{J\dot q : |A^T\dot q| \le v\}

    (the velocity polytope of :func:`~manipulability.polytopes.capability_polytope`, eq. 17 of the paper without the
    ellipsoid), built without enumerating the vertices of the n-D joint-velocity polytope: its supports are the
    section LPs of :func:`velocity_problem`.

    Parameters
    ----------
    J : (k, n) task Jacobian, k >= 2.
    A : (n, m) alignment of full row rank.
    speed_limits : (m,) positive actuator speed limits.
    tol, max_rounds : see :func:`section_polytope`.

    Returns
    -------
    SectionResult with the Polytope (``actuator_torques`` holds the actuator speeds :math:`A^T\dot q` of each vertex).
    """
    prob = velocity_problem(J, A, speed_limits)
    k = prob.J.shape[0]
    if k < 2:
        raise ShapeError(f"the iterative hull needs a task dimension k >= 2, got k = {k}")

    def oracle(directions, warm):
        X, B, fb = velocity_support(prob, directions, bases=warm)
        return X @ prob.J.T, X @ prob.A, B, fb

    res = iterative_hull(oracle, k, tol=tol, max_rounds=max_rounds, name="velocity")
    poly = _finish("velocity", res.vertices, res.halfspaces, np.zeros(k), np.zeros(k), _Rows(res.rows),
                   volume=res.volume)
    return SectionResult(poly, res.supports, res.rounds, res.fallbacks)


def velocity_polytopes(data: PostureData, actuation: Actuation, *, measure: str = "velocity",
                       tol: float = TOL) -> PolytopeBatch:
    r"""The exact velocity sets :math:`\{J_i \dot q : |A^T \dot q| \le v\}` at N postures by
    :func:`velocity_polytope`, one posture at a time (with :math:`A(q)`, posture ``i`` uses :math:`A(q_i)`).

    Parameters
    ----------
    data : posture data of N postures (``J`` (N, k, n)).
    actuation : alignment (n, m) or :math:`A(q)`, and ``speed_limits`` (m,).
    measure : "velocity".

    Returns
    -------
    PolytopeBatch (volume, inradius, circumradius (N,); ``batch[i]`` the Polytope).
    """
    if measure != "velocity":
        raise ValueDomainError(f"velocity_polytopes computes the velocity set, got measure {measure!r}")
    if varies(actuation):
        return split_postures(velocity_polytopes, data, actuation, measure=measure, tol=tol)
    v = actuation.speed_limits
    if v is None:
        raise ValueDomainError("the velocity polytope needs actuation.speed_limits (one positive speed per actuator)")
    N, k = data.n_postures, data.J.shape[1]
    polys: dict[int, Polytope] = {}
    vol, rin, rout = np.zeros(N), np.zeros(N), np.full(N, np.nan)
    for i in range(N):
        try:  # a flat set (J loses rank) has no volume, as on the enumeration path
            polys[i] = p = velocity_polytope(data.J[i], actuation.alignment, v, tol=tol).polytope
        except SingularPostureError:
            continue
        vol[i], rin[i], rout[i] = p.volume, p.inradius, p.circumradius

    def build(i: int) -> Polytope:
        return polys[i] if i in polys else velocity_polytope(data.J[i], actuation.alignment, v, tol=tol).polytope

    zeros = np.zeros((N, k))
    return PolytopeBatch(measure, vol, rin, rout, zeros, zeros.copy(), build)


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
use_for_large_velocity(velocity_polytopes)
