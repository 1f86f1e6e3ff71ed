r"""An exact iterative hull of a convex polytope known only through its supports (internal; one home for the hull).

A support oracle returns, for D unit directions :math:`d`, a point :math:`x(d) \in P` with
:math:`d^T x(d) = h_P(d) = \max_{x \in P} d^T x`, together with a row of realisation data per point (the actuator
efforts or speeds of the vertex) and a warm start for the next LPs near it (a simplex basis). Both exact sets of
redundant arms use it: the MFE (a section of the torque zonotope, :mod:`manipulability.section`) and the velocity
set (the image under ``J`` of the joint-velocity polytope :math:`|A^T\dot q| \le v`).

**Method.** Start from the supports in the :math:`3^k - 1` directions of a cube's faces, edges and corners plus
``extra`` quasi-uniform ones; then repeat: hull the points found (:class:`scipy.spatial.ConvexHull`), query the
support in the outward normal of every facet not yet final (one representative per plane: the triangles of one
polygon share it), add each support point lying beyond its facet by more than ``tol`` times the set's size; a facet
whose support is within ``tol`` is final (it is a face of P up to ``tol``). When no facet gains a point the inner hull
is P: every facet inequality holds on P (it is a support up to ``tol``) and every vertex is in P (a support point).

**Thin sets.** On a long thin set tilted off the axes every start direction can find one of the same two opposite
vertices (a 5-link arm's force set near a stretched posture), so the start points lie on a line (or a plane for
k = 3) and have no hull. Then :func:`_span_start` asks for the supports along both signs of an orthonormal basis of
the complement of their span, and repeats until the points span the task space; only a set whose width along some
complement direction, :math:`h_P(c) + h_P(-c)`, is at most ``tol`` times its size is flat (SingularPostureError):
the supports cannot tell it from its projection. Start points that span are used as found. As everywhere, the
facets are final to ``tol`` times the set's size, so a set only a few ``tol`` thick has its area right to that
distance times its perimeter, not to ``tol`` relative (a 3-link arm's velocity set 4e-11 of its size thick: 16% low).

**Joggled early rounds.** While many points are new in a round (more than an eighth, from :data:`JOGGLE_FROM` points
on) the hull only has to say which directions to probe next, so it is built with qhull's ``QJ`` (joggled input, no
facet merging: about half the time of an exact hull on these coplanar-rich sets) and each triangle's plane is
recomputed from its exact points, so the triangles of one exact polygon still share one key. The last rounds use the
exact hull (updated incrementally), and the loop only ends on an exact hull whose every plane is final, so the result
is the same exact polytope.

**Complexity.** With V vertices and F facets, about V + F supports in O(log V) rounds (every open facet is probed in
the same round), plus one hull of the points found per round (qhull, O(V log V) for k = 3).
Measured at n = 7, m = 50 (about 6,400 vertices, 11 rounds): the supports and the hulls take about half each.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .errors import SingularPostureError, SolverError
from .zonotope import generalized_cross

__all__ = ["HullResult", "SupportOracle", "iterative_hull", "start_directions"]

#: ``oracle(directions (D, k), warm (D, ...) or None) -> (points (D, k), rows (D, p), warm (D, ...), fallbacks)``.
SupportOracle = Callable[[np.ndarray, "np.ndarray | None"], tuple[np.ndarray, np.ndarray, np.ndarray, int]]


@dataclass(frozen=True, eq=False)
class HullResult:
    """The exact polytope from :func:`iterative_hull`.

    Attributes
    ----------
    vertices : (V, k) the vertices.
    halfspaces : (F, k + 1) irredundant rows ``[normal, offset]`` (``normal . x <= offset``), one per facet plane.
    rows : (V, p) the oracle's realisation rows of the vertices.
    volume : the k-D volume.
    supports, rounds, fallbacks : LPs solved, hull rounds, LPs the oracle handed to its fallback solver.
    """

    vertices: np.ndarray
    halfspaces: np.ndarray
    rows: np.ndarray
    volume: float
    supports: int
    rounds: int
    fallbacks: int


def _row_keys(X: np.ndarray) -> np.ndarray:
    """One int64 per row of the integer-valued array ``X`` (a fixed random linear hash): equal rows, equal keys."""
    mix = np.random.default_rng(0).integers(1, 2**61, X.shape[1], dtype=np.int64)
    with np.errstate(over="ignore"):
        return np.round(X).astype(np.int64) @ mix


def _plane_groups(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """One integer per plane ``[normal, offset]`` rounded to 1e-11: equal for the triangles of one polygon."""
    return _row_keys(np.column_stack([normals, offsets]) * 1e11)


def _first_of_each(keys: np.ndarray) -> np.ndarray:
    """Sorted positions of the first occurrence of each distinct key (a 1-D unique: cheaper than rows' unique)."""
    return np.sort(np.unique(keys, return_index=True)[1])


def start_directions(k: int, extra: int = 0) -> np.ndarray:
    """The :math:`3^k - 1` directions of a cube's faces, edges and corners and ``extra`` Fibonacci-sphere ones (k = 3)
    or Gaussian ones (other k, fixed seed); unit rows."""
    grid = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T
    grid = grid[np.any(grid != 0, axis=1)]
    if extra > 0 and k == 3:
        i = np.arange(extra) + 0.5
        z = 1 - 2 * i / extra
        phi = np.pi * (1 + 5**0.5) * i
        rho = np.sqrt(1 - z**2)
        grid = np.concatenate([grid, np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])])
    elif extra > 0:
        grid = np.concatenate([grid, np.random.default_rng(0).normal(size=(extra, k))])
    return grid / np.linalg.norm(grid, axis=1, keepdims=True)


#: From this many points on, the hull of a round where many points are new is joggled (qhull ``QJ``: no facet
#: merging, about half the time of an exact hull on these coplanar-rich point sets); its triangles' planes are then
#: recomputed from the exact points. The exact hull takes over for the last rounds (see :func:`iterative_hull`).
JOGGLE_FROM = 500


def _build(hull, pts, fresh, name, k, *, joggle: bool = False, was_joggled: bool = False):
    """The hull of ``pts``: ``fresh`` added to ``hull``, or built anew (cheaper for many new points, after a joggled
    hull, and when qhull's incremental merge fails on nearly coplanar points: a "wide merge" precision error, seen on
    a 27-muscle arm); ``joggle``: built anew with qhull's ``QJ`` (triangles of points of ``pts``, inexact planes)."""
    if joggle:
        if hull is not None:
            hull.close()
        return ConvexHull(pts, qhull_options="QJ")
    if hull is not None and not was_joggled and len(fresh) <= len(pts) // 8:
        try:
            hull.add_points(fresh)
            return hull
        except QhullError:
            pass
    if hull is not None:
        hull.close()
    try:  # Q5 Q8: no outer-plane and near-interior bookkeeping (used neither), about 15% of qhull's time here
        hull = ConvexHull(pts, incremental=True, qhull_options="Q5 Q8")
    except QhullError as e:
        sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        if sv.size == k and sv[-1] > 1e-9 * sv[0]:
            raise SolverError(f"qhull could not hull the {name} set's {len(pts)} support points (they span the "
                              f"{k}-D task space): {str(e).splitlines()[0]}", status="qhull", solver="hull") from e
        raise SingularPostureError(f"the {name} set is flat (its supports do not span the {k}-D task space)") from e
    return hull


def _span_start(oracle: SupportOracle, pts, R, Ws, k: int, tol: float, name: str):
    """The start points ``pts`` (rows ``R``, warm starts ``Ws``) with supports added along both signs of an
    orthonormal basis of the complement of their span until they span the k-D task space (see the module docstring:
    thin sets); SingularPostureError when the set's width along a complement direction is at most ``tol`` times
    its size. Points that already span are returned unchanged. Returns ``pts, [R, ...], Ws, supports, fallbacks``."""
    rows, supports, nfb = [R], 0, 0
    for _ in range(k):  # a pass that does not raise adds the set's width along every thin axis
        c = pts - pts.mean(axis=0)
        axes = np.linalg.svd(c)[2]  # (k, k) orthonormal rows: the span's principal axes, then its complement
        spread = np.ptp(c @ axes.T, axis=0)
        scale = float(np.max(np.linalg.norm(c, axis=1)))
        thin = spread <= tol * scale
        if not np.any(thin):
            break
        C = axes[thin]
        D = np.concatenate([C, -C])
        pn, Rn, Wn, fb = oracle(D, Ws[np.argmax(D @ pts.T, axis=1)])  # warm: the start point furthest along d
        supports, nfb = supports + len(D), nfb + fb
        width = np.sum(C * (pn[: len(C)] - pn[len(C):]), axis=1)  # h(c) + h(-c)
        if np.any(width <= tol * max(scale, float(np.max(width)))):  # exact supports: P is flat along that c
            raise SingularPostureError(f"the {name} set is flat (its supports do not span the {k}-D task space)")
        pts, Ws = np.concatenate([pts, pn]), np.concatenate([Ws, Wn])
        rows.append(Rn)
    return pts, rows, Ws, supports, nfb


def _planes(hull, pts: np.ndarray, joggled: bool) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals (F, k) and offsets (F,) of the hull's facets; of a joggled hull, recomputed from the
    exact points of each triangle (oriented as qhull's), so that the triangles of one exact polygon share a plane."""
    nrm, off = hull.equations[:, :-1], -hull.equations[:, -1]
    if not joggled:
        return nrm, off
    T = pts[hull.simplices]  # (F, k, k)
    n = generalized_cross(T[:, 1:] - T[:, :1])
    size = np.linalg.norm(n, axis=1)
    flat = ~(size > 1e-9 * np.max(size))  # slivers between repeated or collinear points: qhull's joggled plane
    n[flat], size[flat] = nrm[flat], 1.0
    n *= np.where(np.sum(n * nrm, axis=1) < 0, -1.0, 1.0)[:, None] / size[:, None]
    o = np.sum(n * T[:, 0], axis=1)
    o[flat] = off[flat]
    return n, o


def iterative_hull(oracle: SupportOracle, k: int, *, tol: float, max_rounds: int = 200, name: str = "",
                   extra: int = 0) -> HullResult:
    r"""The exact polytope :math:`P = \mathrm{conv}\{x(d)\}` from its support oracle (see the module docstring).

    .. math::
        P = \bigcap_{F} \{x : n_F^T x \le h_P(n_F)\} = \mathrm{conv}\{x(n_F)\}

    Parameters
    ----------
    oracle : the support oracle (:data:`SupportOracle`).
    k : the dimension, k >= 2.
    tol : a facet is final when the support in its normal exceeds its offset by at most ``tol`` times the set's size.
    max_rounds : hull rounds before giving up (SolverError).
    name : the set's name in error messages.
    extra : start directions beyond the cube's (:func:`start_directions`).
    """
    dirs = start_directions(k, extra)
    pts, R, Ws, nfb = oracle(dirs, None)
    pts, rows, Ws, more, fb = _span_start(oracle, pts, R, Ws, k, tol, name)  # rows: of pts, gathered at the end
    supports, rounds, nfb = len(dirs) + more, 0, nfb + fb
    final = np.zeros(0, dtype=np.int64)  # the planes found final (a support in their normal is on them), by key
    hull, key_scale = None, 0.0
    fresh, joggled = pts, False
    while True:
        rounds += 1
        if rounds > max_rounds:
            raise SolverError(f"the iterative hull did not close in {max_rounds} rounds", status="max_rounds",
                              solver="hull")
        was_joggled, joggled = joggled, len(pts) >= JOGGLE_FROM and len(fresh) > len(pts) // 8
        hull = _build(hull, pts, fresh, name, k, joggle=joggled, was_joggled=was_joggled)
        scale = float(np.max(np.linalg.norm(pts[hull.vertices] - pts[hull.vertices].mean(axis=0), axis=1)))
        key_scale = key_scale or scale  # one normalisation for the plane keys of every round
        nrm, off = _planes(hull, pts, joggled)
        planes = _plane_groups(nrm, off / key_scale)  # a rebuilt hull triangulates a final polygon anew: same key
        idx = np.flatnonzero(~np.isin(planes, final))
        if not idx.size:  # every plane final: P, once the hull is exact
            if not joggled:
                break
            fresh = pts[:0]
            continue
        rep = idx[_first_of_each(planes[idx])]
        pn, Rn, Wn, fb = oracle(nrm[rep], Ws[hull.simplices[rep, 0]])
        nfb += fb
        supports += len(rep)
        new = np.sum(pn * nrm[rep], axis=1) - off[rep] > tol * scale
        final = np.concatenate([final, planes[rep[~new]]])
        keep = np.flatnonzero(new)  # one copy of a vertex found from several facets (repeats slow qhull down)
        keep = keep[_first_of_each(_row_keys(pn[keep] / (max(0.1 * tol, 1e-15) * scale)))]
        if not keep.size and not joggled:
            break
        fresh = pn[keep]  # (empty after a joggled round without news: the exact hull closes the loop)
        pts = np.concatenate([pts, fresh])
        rows.append(Rn[keep])
        Ws = np.concatenate([Ws, Wn[keep]])
    vi = hull.vertices
    nrm, off = hull.equations[:, :-1], -hull.equations[:, -1]
    H = np.column_stack([nrm, off])[_first_of_each(_plane_groups(nrm, off / key_scale))]
    volume = float(hull.volume)
    hull.close()
    return HullResult(pts[vi], H, np.concatenate(rows)[vi], volume, supports, rounds, nfb)
