r"""The maximum-volume ellipsoid inscribed in a capability polytope (cvxpy + Clarabel, log-det).

For a polytope :math:`P = \{y : n_f\cdot y \le b_f\}` the largest ellipsoid :math:`\{B u + d : \|u\| \le 1\}` inside it
solves the convex problem (Boyd and Vandenberghe, *Convex Optimization*, sec. 8.4.2)

.. math::
    \max_{B \succeq 0,\ d}\ \log\det B \quad \text{s.t.}\quad \|B n_f\|_2 + n_f\cdot d \le b_f\ \ \forall f.

Its indices are those of the extended ellipsoids (eqs. 19-21 of the paper) with :math:`\sigma_i = 1/\lambda_i(B)`.
Unlike the paper's ellipsoid with a fixed ``c_comp`` it never promises output the arm cannot give, and among all
such ellipsoids it has the largest volume. Building the problem (:func:`build_mvie_problem`, cvxpy Parameters so one
compiled problem is re-solved across postures) is separate from solving it (:func:`solve_mvie`). Each polytope is
solved in a frame scaled to its size and, should Clarabel's optimum be inaccurate there, again in the frame that whitens
its vertices.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .ellipsoid_result import EllipsoidResult, indices_from_semi_axes
from .errors import ShapeError, SolverError, ValueDomainError
from .polytopes import Polytope, PolytopeBatch

__all__ = ["MVIEProblem", "build_mvie_problem", "solve_mvie", "max_volume_inscribed_ellipsoid"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class MVIEProblem:
    """A compiled MVIE problem for ``n_halfspaces`` facets in ``k`` dimensions.

    Attributes
    ----------
    problem : the ``cvxpy.Problem``.
    B : (k, k) symmetric PSD variable (the ellipsoid is ``B u + d``, ``|u| <= 1``).
    d : (k,) centre variable.
    normals : (F, k) Parameter of unit facet normals; offsets : (F,) Parameter of offsets.
    """

    problem: Any  # cvxpy objects (cvxpy ships no type information)
    B: Any
    d: Any
    normals: Any
    offsets: Any


def build_mvie_problem(n_halfspaces: int, k: int) -> MVIEProblem:
    r"""Build :math:`\max \log\det B` s.t. :math:`\|B n_f\| + n_f\cdot d \le b_f` with the facets as Parameters."""
    import cvxpy as cp

    if n_halfspaces < k + 1 or k < 1:
        raise ShapeError(f"a bounded polytope in {k} dimensions needs at least {k + 1} halfspaces, got {n_halfspaces}")
    B = cp.Variable((k, k), PSD=True)
    d = cp.Variable(k)
    Nrm = cp.Parameter((n_halfspaces, k))
    off = cp.Parameter(n_halfspaces)
    cons = [cp.norm(Nrm @ B, 2, axis=1) + Nrm @ d <= off]
    prob = cp.Problem(cp.Maximize(cp.log_det(B)), cons)
    return MVIEProblem(prob, B, d, Nrm, off)


#: Clarabel tolerances for the MVIE (tighter than the defaults: the tests compare shapes to 1e-8).
CLARABEL_OPTIONS = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}


def solve_mvie(problem: MVIEProblem, halfspaces, *, solver: str = "CLARABEL") -> tuple[np.ndarray, np.ndarray]:
    """Solve a built MVIE problem for rows ``[unit normal, offset]`` (already well scaled); returns ``(B, d)``."""
    B, d, status = _solve(problem, halfspaces, solver)
    if status != "optimal":
        log.warning("MVIE solved inaccurately by %s", solver)
    return B, d


def _solve(problem: MVIEProblem, halfspaces, solver: str):
    """``(B, d, status)``: tight tolerances first, the solver's defaults if those stall; an inaccurate optimum is
    returned with its status, anything worse raises."""
    import cvxpy as cp

    H = np.asarray(halfspaces, dtype=float)
    problem.normals.value = H[:, :-1]
    problem.offsets.value = H[:, -1]
    tight = CLARABEL_OPTIONS if solver.upper() == "CLARABEL" else {}
    status = None
    for opts in ((tight, {}) if tight else ({},)):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # cvxpy's "may be inaccurate": we check the status
                problem.problem.solve(solver=solver, **opts)
        except cp.error.SolverError as e:
            raise SolverError(f"the MVIE problem failed in {solver}: {e}", status="error", solver=solver) from e
        status = problem.problem.status
        if status == cp.OPTIMAL:
            break
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SolverError(f"the MVIE problem ended with status {status!r} in {solver}", status=status, solver=solver)
    B = problem.B.value
    return 0.5 * (B + B.T), np.asarray(problem.d.value, dtype=float), status


def _frames(V: np.ndarray):
    """Affine frames ``(p0, T)`` to solve in, ``y = p0 + T y'``: the vertex mean and the scale of the vertices; then,
    should the solver be inaccurate there, the frame that whitens the vertices (the MVIE is affine-equivariant, and
    the solver's accuracy is not)."""
    p0 = V.mean(axis=0)
    s = float(np.max(np.linalg.norm(V - p0, axis=1)))
    if not np.isfinite(s) or s <= 0:
        raise ValueDomainError("the MVIE needs a bounded, full-dimensional polytope")
    yield p0, s * np.eye(V.shape[1])
    ev, U = np.linalg.eigh(np.cov((V - p0).T, bias=True))
    if ev[0] > 1e-12 * ev[-1]:
        T = (U * np.sqrt(ev)) @ U.T
        yield p0, T / float(np.max(np.linalg.norm(np.linalg.solve(T, (V - p0).T), axis=0)))


def _one(poly: Polytope, cache: dict, solver: str):
    H = poly.halfspaces
    k = poly.task_dim
    key = (len(H), k)
    if key not in cache:
        cache[key] = build_mvie_problem(*key)
    for p0, T in _frames(poly.vertices):
        # n . y <= b  becomes  (T^T n) . y' <= b - n . p0, rescaled to unit normals
        Nt = H[:, :-1] @ T
        nt = np.linalg.norm(Nt, axis=1)
        B, d, status = _solve(cache[key], np.column_stack([Nt, H[:, -1] - H[:, :-1] @ p0]) / nt[:, None], solver)
        if status == "optimal":
            break
    else:
        log.warning("MVIE solved inaccurately by %s", solver)
    # the ellipsoid p0 + T (B u + d): its shape is (T B)(T B)^T
    lam, U = np.linalg.eigh((T @ B) @ (T @ B).T)
    return p0 + T @ d, U, np.sqrt(np.maximum(lam, 0.0))


def max_volume_inscribed_ellipsoid(polytope: Polytope | PolytopeBatch, *, solver: str = "CLARABEL") -> EllipsoidResult:
    r"""The maximum-volume inscribed ellipsoid (MVIE) of one polytope or of each polytope of a batch.

    .. math::
        \max_{B \succeq 0,\, d} \log\det B\ \ \text{s.t.}\ \ \|B n_f\| + n_f\cdot d \le b_f,\qquad
        \mathcal{E} = \{B u + d : \|u\| \le 1\},\ \ P_{shape} = B^2,

    with indices :math:`w_v = \prod\lambda_i(B)`, :math:`w_m = \min\lambda_i`, :math:`w_r = \min/\max` (eqs. 19-21).

    Parameters
    ----------
    polytope : a :class:`~manipulability.polytopes.Polytope` or :class:`~manipulability.polytopes.PolytopeBatch`.
    solver : cvxpy solver name (Clarabel by default).

    Returns
    -------
    EllipsoidResult with ``measure="MVIE"``, ``c_comp`` and ``condition`` set to NaN (no compensation factor, no
    Jacobian), batched like the input.
    """
    cache: dict = {}
    if isinstance(polytope, Polytope):
        polys, single = [polytope], True
    elif isinstance(polytope, PolytopeBatch):
        polys, single = list(polytope), False
    else:
        raise ShapeError(f"polytope: expected a Polytope or PolytopeBatch, got {type(polytope).__name__}")
    centers, axes, semis = [], [], []
    for p in polys:
        c, U, lam = _one(p, cache, solver)
        centers.append(c)
        axes.append(U)
        semis.append(lam)
    center, ax, semi = np.array(centers), np.array(axes), np.array(semis)  # eigh: ascending = our convention
    shape = np.einsum("nij,nj,nkj->nik", ax, semi**2, ax)
    with np.errstate(divide="ignore"):
        sing = 1.0 / semi
    w_v, w_m, w_r = indices_from_semi_axes(semi)
    nan = np.full(len(polys), np.nan)
    res = EllipsoidResult("MVIE", center, shape, semi, ax, sing, w_v, w_m, w_r, nan, nan.copy())
    return res.at(0) if single else res
