r"""Zonotope mathematics shared by the library and every solver: normals, facets, volumes, supports, corners.

A zonotope is :math:`Z = \{c + \sum_j s_j g_j : |s_j| \le 1\}` with generators :math:`g_j \in \mathbb{R}^k`. Every
capability set of the paper's arm is one (or the section of one, the MFE of a redundant arm), see
:mod:`manipulability.polytopes`; the optimiser writes the same formulas linearly in the half-ranges (the convex back
ends) or symbolically (CasADi). This module is their one home:

* **generalised cross product** :math:`\nu = \times(v_1, \dots, v_{k-1})`, orthogonal to k-1 vectors, with components
  the signed minors :math:`\nu_i = (-1)^i \det V_{:,\hat i}` of the (k-1, k) matrix of rows :math:`v_j` (the
  perpendicular :math:`(-v_y, v_x)` for k = 2, the cross product for k = 3): :func:`generalized_cross` (numpy,
  batched) and :func:`cofactor_normal` (any array library with a ``det``, e.g. CasADi);
* **facets**: every facet normal of ``Z`` is :math:`\pm\nu_S` for a (k-1)-subset ``S`` of generators, with offset
  :math:`\pm\nu_S\cdot c + \sum_j |\nu_S\cdot g_j|`: :func:`zonotope_facet_normals`, :func:`zonotope_halfspaces`,
  :func:`preimage_halfspaces` (the section :math:`\{F : J^T F \in Z\}`);
* **support** :math:`h_Z(d) = d\cdot c + \sum_j |d\cdot g_j|`; for the actuator box written with half-ranges
  :math:`r_j` and centre ratios :math:`\rho_j` (:math:`u_c = \rho\,r`) it is linear in ``r``,
  :math:`h(d) = d\cdot b + \sum_j r_j(\rho_j\, d\cdot g_j + |d\cdot g_j|)`: :func:`support_coefficient`;
* **volume** :math:`\mathrm{vol}(Z) = 2^k \sum_{|S| = k} |\det g_S|` (Shephard, McMullen): :func:`zonotope_volume`
  (numpy, batched) and :func:`zonotope_volume_expr` (any array library, with per-generator scales);
* **corners**: the images of the corners of the actuator box, the sign patterns :math:`s \in \{-1, 1\}^m`:
  :func:`sign_patterns`, :func:`corner_images`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .errors import ShapeError

__all__ = [
    "RTOL",
    "Halfspaces",
    "unit_ball_volume",
    "cofactor_normal",
    "generalized_cross",
    "zonotope_facet_normals",
    "zonotope_halfspaces",
    "preimage_halfspaces",
    "support_coefficient",
    "zonotope_volume",
    "zonotope_volume_expr",
    "sign_patterns",
    "corner_images",
]

#: Relative tolerance below which a generator combination counts as degenerate (parallel / coplanar / zero).
RTOL = 1e-10


def unit_ball_volume(k: int) -> float:
    r"""Volume of the unit ball in k dimensions, :math:`\pi^{k/2}/\Gamma(k/2 + 1)` (pi for k = 2)."""
    return math.pi ** (k / 2) / math.gamma(k / 2 + 1)


# ----------------------------------------------------------------------------------------------------------------
# Generalised cross product
# ----------------------------------------------------------------------------------------------------------------
def cofactor_normal(V: Any, det: Callable[[Any], Any]) -> list:
    r"""Components of the vector orthogonal to the k-1 rows of ``V``, in any array library.

    .. math::
        \nu_i = (-1)^i \det V_{:, \hat i}\quad (k \ge 3),\qquad \nu = (-v_y, v_x)\quad (k = 2),

    the k = 2 sign being the counter-clockwise perpendicular (the signed-minor formula gives its negative).

    Parameters
    ----------
    V : a (k-1, k) matrix indexable as ``V[i, j]`` and ``V[:, columns]``: a CasADi ``SX``/``MX``, or a numpy array
        with the (k-1, k) axes first and any batch axes after them.
    det : determinant of a (k-1, k-1) matrix of that library (``casadi.det``; for numpy with trailing batch axes a
        function that moves them to the front before ``np.linalg.det``).

    Returns
    -------
    list of k components (the caller stacks them: ``casadi.vertcat(*nu)``, ``np.stack(nu, -1)``).
    """
    k = V.shape[1]
    if k == 2:
        return [-V[0, 1], V[0, 0]]
    return [(-1.0) ** i * det(V[:, [j for j in range(k) if j != i]]) for i in range(k)]


def _det_leading(M: np.ndarray) -> np.ndarray:
    """``np.linalg.det`` of a matrix stored with its two axes first and batch axes after them."""
    return np.linalg.det(np.moveaxis(M, (0, 1), (-2, -1)))


def generalized_cross(V) -> np.ndarray:
    r"""Vector orthogonal to the rows of ``V`` (..., k-1, k), batched: :math:`\nu_i = (-1)^i \det V_{:,\hat i}`.

    .. math::
        \nu = \times(v_1, \dots, v_{k-1}),\qquad \nu \perp v_j,\qquad \|\nu\| = \mathrm{vol}_{k-1}(v_1..v_{k-1}),

    the perpendicular ``(-v_y, v_x)`` of the single row for k = 2, the cross product for k = 3 (computed with
    ``np.cross``), signed minors in general (:func:`cofactor_normal`); ones for k = 1 (no rows).
    """
    V = np.asarray(V, dtype=float)
    k = V.shape[-1]
    if V.shape[-2] != k - 1:
        raise ShapeError(f"generalized_cross needs (k-1, k) rows, got {V.shape[-2:]}")
    if k == 1:
        return np.ones(V.shape[:-2] + (1,))
    if k == 3:
        return np.cross(V[..., 0, :], V[..., 1, :])
    return np.stack(cofactor_normal(np.moveaxis(V, (-2, -1), (0, 1)), _det_leading), axis=-1)


# ----------------------------------------------------------------------------------------------------------------
# Facets
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Halfspaces:
    r"""Candidate halfspaces :math:`n_f\cdot y \le b_f` per posture (unit normals), padded to a common count.

    Every valid row contains the set and every facet of the set is among the valid rows; some valid rows may be
    redundant (they touch the set in a lower-dimensional face or not at all). That is enough for exact inradii,
    containment tests and support checks: the minimum slack over valid rows is the distance to the boundary.

    Attributes
    ----------
    normals : (N, F, k) unit normals.
    offsets : (N, F) offsets.
    valid : (N, F) which rows are real (degenerate generator combinations are marked invalid).
    """

    normals: np.ndarray
    offsets: np.ndarray
    valid: np.ndarray

    def slack(self, points: np.ndarray) -> np.ndarray:
        r"""Slack :math:`b_f - n_f\cdot p` of points (N, k) in every row, +inf for invalid rows, (N, F)."""
        s = self.offsets - (self.normals @ points[..., None])[..., 0]
        return np.where(self.valid, s, np.inf)

    def at(self, i: int) -> np.ndarray:
        """The valid rows of posture ``i`` as an (F_i, k + 1) array ``[normal, offset]``."""
        v = self.valid[i]
        return np.column_stack([self.normals[i][v], self.offsets[i][v]])

    def rows(self, index) -> "Halfspaces":
        """The halfspaces of the postures ``index`` (a slice, an integer array or a boolean mask)."""
        return Halfspaces(self.normals[index], self.offsets[index], self.valid[index])


def zonotope_facet_normals(generators, *, rtol: float = RTOL):
    r"""Candidate facet normals of the zonotope :math:`\{c + \sum_j s_j g_j : |s_j| \le 1\}` in k dimensions.

    .. math::
        \nu_S \perp g_j\ (j \in S),\quad |S| = k - 1,\quad \|\nu_S\| = 1,

    one per (k-1)-subset ``S`` of generators (the perpendicular of each generator for k = 2, the cross product of
    each pair for k = 3, signed minors in general). Every facet normal of the zonotope is :math:`\pm\nu_S` for some
    valid ``S``, and every valid :math:`\pm\nu_S` is a facet normal (a zonotope's facets are spanned by generators).

    Parameters
    ----------
    generators : (..., k, m) generators as columns (any leading batch shape).
    rtol : a subset is invalid (its generators are linearly dependent, or zero) when
        :math:`\|\tilde\nu_S\| \le rtol \prod_{j\in S}\|g_j\|` for the un-normalised normal.

    Returns
    -------
    normals : (..., F, k) unit normals, F = C(m, k - 1) (zeros where invalid).
    valid : (..., F) bool.
    subsets : (F, k - 1) int, the generator indices of each row.
    """
    g = np.asarray(generators, dtype=float)
    k, m = g.shape[-2], g.shape[-1]
    if k < 1 or m < k - 1:
        raise ShapeError(f"generators must be (..., k, m) with m >= k - 1, got shape {g.shape}")
    combos = list(itertools.combinations(range(m), k - 1))
    subsets = np.array(combos, dtype=int).reshape(len(combos), k - 1)  # (1, 0) for k = 1: the one empty subset
    cols = np.moveaxis(g[..., :, subsets], -3, -2)  # (..., F, k, k-1): the generators of each subset as columns
    raw = generalized_cross(np.swapaxes(cols, -1, -2))
    norm = np.linalg.norm(raw, axis=-1)
    gn = np.linalg.norm(g, axis=-2)  # (..., m)
    ref = np.prod(gn[..., subsets], axis=-1) if k > 1 else np.ones(norm.shape)
    valid = (norm > rtol * ref) & (ref > 0) if k > 1 else np.ones(norm.shape, dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = np.where(valid[..., None], raw / np.where(norm > 0, norm, 1.0)[..., None], 0.0)
    return normals, valid, subsets


def zonotope_halfspaces(centre, generators, *, rtol: float = RTOL) -> Halfspaces:
    r"""The H-representation of a zonotope, both signs of every candidate normal (batched over postures).

    .. math::
        \pm\nu_S\cdot y \le \pm\nu_S\cdot c + \sum_j |\nu_S\cdot g_j|.

    Parameters
    ----------
    centre : (N, k) centres.
    generators : (N, k, m) generators as columns.
    rtol : degeneracy tolerance of :func:`zonotope_facet_normals`.

    Returns
    -------
    Halfspaces with 2 C(m, k-1) rows per posture (the ``+`` rows, then the ``-`` rows).
    """
    c = np.asarray(centre, dtype=float)
    g = np.asarray(generators, dtype=float)
    nu, valid, _ = zonotope_facet_normals(g, rtol=rtol)  # (N, F, k)
    reach = np.sum(np.abs(nu @ g), axis=-1)
    nc = (nu @ c[..., None])[..., 0]
    normals = np.concatenate([nu, -nu], axis=1)
    offsets = np.concatenate([nc + reach, -nc + reach], axis=1)
    return Halfspaces(normals, offsets, np.concatenate([valid, valid], axis=1))


def preimage_halfspaces(JT, torque_centre, torque_generators, *, rtol: float = RTOL) -> Halfspaces:
    r"""Halfspaces of the preimage :math:`\{F : J^T F \in Z\}` of a torque zonotope, pulled back through :math:`J^T`.

    .. math::
        Z = \{t_c + \textstyle\sum_j s_j h_j\},\qquad
        \pm (J\nu_S)\cdot F \le \pm\nu_S\cdot t_c + \sum_j |\nu_S\cdot h_j|,

    with :math:`\nu_S` the facet normals of ``Z`` in the n-D torque space (:func:`zonotope_facet_normals`), each row
    scaled to a unit normal. A row whose pulled-back normal vanishes (:math:`J\nu_S = 0`, a joint direction that does
    not move the tip) bounds no force; it is marked invalid if the torques reach its offset and otherwise kept as the
    valid row ``0 . F <= -1``: the set is then empty (the actuators cannot hold that direction, e.g. against gravity).
    The facets of the k-D section are among the valid rows. For the MFE: ``JT`` = :math:`J^T`, ``torque_centre`` =
    :math:`A u_c - G(q)`, ``torque_generators`` = :math:`A\,\mathrm{diag}(r)`.

    Parameters
    ----------
    JT : (N, n, k) transposed Jacobians.
    torque_centre : (N, n) torque centres.
    torque_generators : (n, m) or (N, n, m) torque generators as columns.
    rtol : degeneracy tolerance of :func:`zonotope_facet_normals` (and of :math:`J\nu_S = 0`).

    Returns
    -------
    Halfspaces with 2 C(m, n-1) rows per posture.
    """
    JT = np.asarray(JT, dtype=float)
    tc = np.asarray(torque_centre, dtype=float)
    h = np.asarray(torque_generators, dtype=float)
    nu, valid, _ = zonotope_facet_normals(h, rtol=rtol)  # (F, n) or (N, F, n)
    if nu.ndim == 2:
        reach = np.sum(np.abs(nu @ h), axis=-1)[None, :]  # (1, F)
        w = nu @ JT  # (N, F, k): rows (J nu)^T
        nc = tc @ nu.T
        valid = np.broadcast_to(valid, nc.shape)
    else:
        reach = np.sum(np.abs(nu @ h), axis=-1)
        w = nu @ JT
        nc = (nu @ tc[..., None])[..., 0]
    wn = np.linalg.norm(w, axis=-1)
    scale = np.linalg.norm(JT, axis=(1, 2))[:, None]
    ok = valid & (wn > rtol * scale)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(ok, 1.0 / np.where(ok, wn, 1.0), 0.0)
    normals = np.concatenate([w * inv[..., None], -w * inv[..., None]], axis=1)
    up, dn = nc + reach, -nc + reach
    offsets = np.concatenate([up * inv, dn * inv], axis=1)
    # J nu = 0: the torques must reach -+ nu . t_c along nu whatever the force, or the set is empty
    tol = rtol * (np.abs(nc) + reach)
    flat = valid & ~ok
    empty = np.concatenate([flat & (up < -tol), flat & (dn < -tol)], axis=1)
    offsets = np.where(empty, -1.0, offsets)
    return Halfspaces(normals, offsets, np.concatenate([ok, ok], axis=1) | empty)


# ----------------------------------------------------------------------------------------------------------------
# Support, volume, corners
# ----------------------------------------------------------------------------------------------------------------
def support_coefficient(dot, rho, fabs: Callable[[Any], Any] = np.abs):
    r"""Coefficient of :math:`r_j` in the support of a box image: :math:`\rho_j\,(d\cdot g_j) + |d\cdot g_j|`.

    .. math::
        h(d) = d\cdot b + \sum_j r_j\,\big(\rho_j\, d\cdot g_j + |d\cdot g_j|\big)

    is the support along ``d`` of :math:`\{b + \sum_j u_j g_j : |u_j - \rho_j r_j| \le r_j\}` (the actuator box with
    half-ranges ``r`` and centres :math:`\rho r`), linear in ``r``. ``dot`` and ``rho`` broadcast (numpy arrays), or
    are scalars / CasADi expressions with ``fabs=casadi.fabs``.
    """
    return rho * dot + fabs(dot)


def zonotope_volume(generators) -> np.ndarray:
    r"""Volume :math:`2^k \sum_{|S| = k} |\det g_S|` of zonotopes with generators (N, k, m) as columns, (N,).

    .. math::
        \mathrm{vol}\{c + \textstyle\sum_j s_j g_j : |s_j| \le 1\} = 2^k \sum_{S \subseteq \{1..m\},\ |S| = k}
        |\det [g_j]_{j \in S}|

    (zero when m < k). :func:`zonotope_volume_expr` is the same sum for symbolic generators.
    """
    gen = np.asarray(generators, dtype=float)
    N, k, m = gen.shape
    if m < k:
        return np.zeros(N)
    subsets = np.array(list(itertools.combinations(range(m), k)), dtype=int)
    dets = np.linalg.det(np.moveaxis(gen[:, :, subsets], 1, 2))  # (N, S, k, k)
    return (2.0**k) * np.sum(np.abs(dets), axis=1)


def zonotope_volume_expr(generators: Sequence[Any], scales: Sequence[Any], *, det: Callable[[Any], Any],
                         fabs: Callable[[Any], Any], hstack: Callable[..., Any]):
    r"""Volume of the zonotope with generators :math:`r_j g_j`, in any array library (e.g. CasADi).

    .. math::
        \mathrm{vol} = 2^k \sum_{|S| = k} |\det g_S| \prod_{j \in S} r_j \qquad (r_j \ge 0),

    the formula of :func:`zonotope_volume` with the scales (half-ranges) taken out of the determinants.

    Parameters
    ----------
    generators : m column vectors of length k (e.g. CasADi ``SX`` (k, 1)).
    scales : m non-negative scales :math:`r_j`.
    det, fabs, hstack : the library's determinant, absolute value and column concatenation
        (``casadi.det``, ``casadi.fabs``, ``casadi.horzcat``).
    """
    k = generators[0].shape[0]
    total: Any = 0
    for S in itertools.combinations(range(len(generators)), k):
        prod: Any = 1
        for j in S:
            prod = prod * scales[j]
        total = total + fabs(det(hstack(*[generators[j] for j in S]))) * prod
    return (2.0**k) * total


def sign_patterns(m: int) -> np.ndarray:
    r"""Every corner of the cube :math:`[-1, 1]^m` as rows, (2^m, m), in ``itertools.product`` order."""
    return np.array(list(itertools.product((-1.0, 1.0), repeat=m))).reshape(-1, m)


def corner_images(G: np.ndarray, bias: np.ndarray, A: np.ndarray, centre: np.ndarray, r: np.ndarray) -> np.ndarray:
    r"""Outputs at every corner of the actuator box, :math:`y_s = G A (u_c + \mathrm{diag}(r) s) + b`, (N, 2^m, k).

    Parameters
    ----------
    G : (N, k, n) torque-to-output maps; bias : (N, k) their offsets.
    A : (n, m) alignment; centre : (m,) box centre :math:`u_c`; r : (m,) half-ranges.
    """
    S = sign_patterns(A.shape[1])
    U = centre[None, :] + S * r[None, :]  # (2^m, m)
    tau = U @ A.T  # (2^m, n)
    return np.einsum("nkj,cj->nck", G, tau) + bias[:, None, :]
