r"""Per-posture constants of the design problems (internal): facet data of zonotopes and ellipsoid factors.

With the alignment fixed and the half-ranges :math:`r` free, every quantity the convex back end needs is linear in
:math:`r` with coefficients that depend on the posture only:

* **Facets.** The output set is a zonotope :math:`b + \sum_j r_j(\rho_j + [-1, 1])\,g_j` (image form, generators
  :math:`g_j = G a_j`) or the preimage :math:`\{y : J^T y + G_{grav} \in Z\}` of the joint-space zonotope
  :math:`Z = \sum_j r_j(\rho_j + [-1, 1])\,a_j` (MFE). Facet normals depend only on generator directions: in image
  form the normals orthogonal to (k-1)-subsets of the :math:`g_j` (perpendiculars in 2-D, cross products in 3-D), in
  preimage form :math:`J\nu` for :math:`\nu` orthogonal to (n-1)-subsets of the :math:`a_j`. The support along a
  normal is

  .. math::
      h(\nu) = \nu\cdot b + \sum_j r_j\,(\rho_j\,\nu\cdot g_j + |\nu\cdot g_j|),

  linear in :math:`r`. Normals of subsets that are not facets for a given :math:`r` still give valid inequalities, so
  :math:`\min_i h(\hat n_i)` over the candidates is exactly the inradius about the operating point. Offsets are
  measured from the operating point of :mod:`manipulability.polytopes` (``F = 0`` for the MFE, the drift ``b`` for
  the DME and IME), so :math:`\nu\cdot b` drops out in image form.
* **Ellipsoid factor** (eq. 18): :math:`K = c_{comp}^{-1} A^{+} Q` (m, k) with :math:`Q = J^T` (MFE) or
  :math:`Q = G^{-1}` (square DME/IME), so that the paper's ellipsoid is :math:`\{y : \|L^{-1} K y\| \le 1\}` and
  :math:`w_m^{-2} = \lambda_{max}(\sum_j k_j k_j^T / r_j^2)`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from manipulability.arms.base import PostureData
from manipulability.errors import ValueDomainError
from manipulability.output_maps import image_generators, output_maps
from manipulability.zonotope import generalized_cross, support_coefficient

__all__ = ["HOLD_MARGIN", "FacetData", "facets", "implied_rows", "failure_variants", "support_rows", "ellipsoid_factor",
           "s_form"]

_TINY = 1e-12

#: The slack every design the solvers return keeps on each row of :attr:`FacetData.hold` (rows of unit size): at zero
#: slack the force set is flat, at -1e-14 (rounding) the library finds it empty, and either way it cannot evaluate
#: the design (a verifier's budget sweep of a redundant arm was refused at 6 N m and certified at 5.5 and 7.5).
HOLD_MARGIN = 1e-9


@dataclass(frozen=True)
class FacetData:
    """Candidate facets per posture: unit normals (N, F, k), offsets ``e + C @ r`` with e (N, F), C (N, F, m).

    ``hold`` (MFE only, else ``None``): the rows ``e_h + C_h @ r >= 0``, (H,) and (H, m), each scaled to unit size,
    that a design must meet for the force set to exist at all: along a joint direction that does not move the tip
    (:math:`J\nu = 0`) the actuators must hold the gravity torque, whatever the force. Rows that every ``r >= 0``
    meets are left out; ``None`` if none is left."""

    normals: np.ndarray
    e: np.ndarray
    C: np.ndarray
    hold: tuple[np.ndarray, np.ndarray] | None = None


def _hold_rows(degenerate: np.ndarray, e: np.ndarray, C: np.ndarray):
    """The rows of :attr:`FacetData.hold` from the degenerate rows (N, F) of offsets e (N, F) and C (N, F, m) in
    torque units, or ``None``."""
    if not degenerate.any():
        return None
    he, hC = e[degenerate], C[degenerate]
    size = np.maximum(np.abs(he), np.max(np.abs(hC), axis=1))
    tol = 1e-12 * max(float(np.max(np.abs(C))), float(np.max(np.abs(e))), 1e-300)
    live = (size > tol) & ((he < -tol) | np.any(hC < 0, axis=1))  # else met by every r >= 0
    if not live.any():
        return None
    rows = np.unique(np.column_stack([he[live] / size[live], hC[live] / size[live, None]]), axis=0)
    return rows[:, 0], rows[:, 1:]


def _null_space_rows(data: PostureData, A: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    r"""The rows (N, H) and (N, H, m) of a redundant arm's force set existing at all, or ``None`` (no redundancy, or
    no gravity: every design has a set).

    With :math:`d = n - k > 0` joint directions :math:`\nu` that do not move the tip (:math:`J\nu = 0`), the set
    :math:`\{f : J^T f + G \in Z\}` is empty unless the actuators give the gravity torque's part along them: the
    projection of :math:`G` onto the null space of :math:`J` lies in the projection of :math:`Z`, a zonotope of
    :math:`d` dimensions whose facet normals are orthogonal to :math:`J`'s rows and to :math:`d - 1` actuator columns
    (generalised cross products of :math:`n - 1` vectors). Each gives the row :math:`-\nu\cdot G + h_Z(\nu) \ge 0`,
    linear in :math:`r`; a design meets them all exactly when its set is not empty, so a design the solvers return
    is one the library evaluates (a design may still give up a posture by leaving zero force outside its set)."""
    N, k, n = data.J.shape
    if k >= n or not np.any(data.gravity):
        return None
    AA = np.broadcast_to(A, (N,) + A.shape[-2:])
    m = AA.shape[2]
    nus = []
    for s in itertools.combinations(range(m), n - k - 1):
        V = np.concatenate([data.J, np.swapaxes(AA[:, :, list(s)], 1, 2)], axis=1)  # (N, n-1, n)
        nus.append(generalized_cross(V))
    nu = np.stack(nus, axis=1)  # (N, S, n)
    nn = np.linalg.norm(nu, axis=2, keepdims=True)
    live = nn > _TINY * np.maximum(nn.max(axis=1, keepdims=True), 1e-300)
    nu = np.where(live, nu / np.where(live, nn, 1.0), 0.0)
    nu = np.concatenate([nu, -nu], axis=1)
    C = support_coefficient(np.einsum("pfn,pnm->pfm", nu, AA), rho[None, None, :])
    return -np.einsum("pfn,pn->pf", nu, data.gravity), C


def _normalise(nu_task: np.ndarray, e: np.ndarray, C: np.ndarray, with_hold: bool = False,
               null_rows: tuple[np.ndarray, np.ndarray] | None = None) -> FacetData:
    """Divide rows by the task normal's length. A row whose task normal vanishes bounds no output (a dependent subset
    of generators, or for the MFE a joint direction that does not move the tip, :math:`J\nu = 0`); it is replaced by a
    copy of the posture's first proper row, so that it changes no minimum, as
    :func:`manipulability.polytopes.preimage_halfspaces` drops it. (It was once ``0 <= 1``, which capped every
    inradius at 1 in the objective's units.) With ``with_hold`` (the MFE) such a row is a condition on the design:
    :attr:`FacetData.hold`, with the rows ``null_rows`` of :func:`_null_space_rows`."""
    nn = np.linalg.norm(nu_task, axis=-1)
    scale = np.max(nn, axis=1, keepdims=True)
    ok = nn > _TINY * np.maximum(scale, 1.0)
    hold = None
    if with_hold:
        he, hC, bad = e, C, ~ok
        if null_rows is not None:
            he, hC = np.concatenate([e, null_rows[0]], axis=1), np.concatenate([C, null_rows[1]], axis=1)
            bad = np.concatenate([bad, np.ones(null_rows[0].shape, dtype=bool)], axis=1)
        hold = _hold_rows(bad, he, hC)
    safe = np.where(ok, nn, 1.0)
    normals = nu_task / safe[..., None]
    e = e / safe
    C = C / safe[..., None]
    if not ok.all():
        rows = np.arange(e.shape[0])
        first = np.argmax(ok, axis=1)  # a posture without any proper row is unbounded: check_singular rejects it
        src = np.where(ok, np.arange(e.shape[1])[None, :], first[:, None])
        normals, e, C = normals[rows[:, None], src], e[rows[:, None], src], C[rows[:, None], src]
    return FacetData(normals, e, C, hold)


def facets(data: PostureData, A: np.ndarray, rho: np.ndarray, measure: str, payload_mass=None) -> FacetData:
    """Candidate facets of the exact output set for alignment ``A`` (n, m), or ``A(q)`` per posture (N, n, m), and
    centre ratios ``rho`` (see module)."""
    n, m = A.shape[-2:]
    if measure == "MFE" and A.ndim == 3:
        return _posture_facets(data, A, rho)
    if measure == "MFE":
        subsets = list(itertools.combinations(range(m), n - 1))
        nus = np.array([generalized_cross(A[:, list(s)].T[None])[0] for s in subsets])  # (S, n)
        nn = np.linalg.norm(nus, axis=1)
        nus = nus[nn > _TINY]
        nus = nus / np.linalg.norm(nus, axis=1, keepdims=True)
        nus = np.vstack([nus, -nus])  # (F, n)
        dots = nus @ A  # (F, m)
        Cj = support_coefficient(dots, rho[None, :])  # (F, m)
        task = np.einsum("pkn,fn->pfk", data.J, nus)  # J nu, (N, F, k)
        e = -np.einsum("fn,pn->pf", nus, data.gravity)
        C = np.broadcast_to(Cj, (data.n_postures,) + Cj.shape)
        return _normalise(task, e, C, with_hold=True, null_rows=_null_space_rows(data, A, rho))
    if measure not in ("DME", "IME"):
        raise ValueDomainError(f"facets are defined for MFE, DME, IME, got {measure!r}")
    g, b = image_generators(data, A, measure, payload_mass)  # (N, m, k)
    k = g.shape[2]
    subsets = list(itertools.combinations(range(m), k - 1))
    nus = np.stack([generalized_cross(g[:, list(s), :]) for s in subsets], axis=1)  # (N, S, k)
    nus = np.concatenate([nus, -nus], axis=1)  # (N, F, k)
    dots = np.einsum("pfk,pjk->pfj", nus, g)  # (N, F, m)
    C = support_coefficient(dots, rho[None, None, :])
    e = np.zeros(C.shape[:2])  # offsets about the operating point, the drift b
    return _normalise(nus, e, C)


def _posture_facets(data: PostureData, A: np.ndarray, rho: np.ndarray) -> FacetData:
    """The MFE's candidate facets with the alignment of each posture, ``A`` (N, n, m): the torque-space normals of
    every (n-1)-subset at each posture; a subset that is dependent at a posture gives a zero row there, which
    :func:`_normalise` replaces by a proper one (it bounds nothing)."""
    n, m = A.shape[1:]
    subsets = list(itertools.combinations(range(m), n - 1))
    nus = np.stack([generalized_cross(np.swapaxes(A[:, :, list(s)], 1, 2)) for s in subsets], axis=1)  # (N, S, n)
    nn = np.linalg.norm(nus, axis=2, keepdims=True)
    live = nn > _TINY
    nus = np.where(live, nus / np.where(live, nn, 1.0), 0.0)
    nus = np.concatenate([nus, -nus], axis=1)  # (N, F, n)
    C = support_coefficient(np.einsum("pfn,pnm->pfm", nus, A), rho[None, None, :])  # (N, F, m)
    task = np.einsum("pkn,pfn->pfk", data.J, nus)  # J nu, (N, F, k)
    e = -np.einsum("pfn,pn->pf", nus, data.gravity)
    return _normalise(task, e, C, with_hold=True, null_rows=_null_space_rows(data, A, rho))


def implied_rows(e: np.ndarray, C: np.ndarray) -> np.ndarray:
    r"""Rows :math:`h_{pi}(r) = e_{pi} + C_{pi} r` implied by another row of the same posture for every
    :math:`r \ge 0`, (N, F) boolean: row :math:`i` is implied by row :math:`k` when :math:`e_{pk} \le e_{pi}` and
    :math:`C_{pk} \le C_{pi}` entrywise (then :math:`h_{pk}(r) \le h_{pi}(r)`); of equal rows the first is kept.
    Dropping them leaves the feasible set of :math:`t_p \le h_{pi}(r)` unchanged (e.g. the facet pairs
    :math:`\pm\nu` of a zonotope with zero centre ratios and no gravity offset are equal)."""
    N, F = e.shape
    X = [e] + [C[:, :, j] for j in range(C.shape[2])]  # the row entries, each (N, F)
    implied = np.zeros((N, F), dtype=bool)
    for k in range(F):
        le = np.ones((N, F), dtype=bool)  # row k <= row i entrywise
        strict = np.zeros((N, F), dtype=bool)  # ... and below it somewhere; of equal rows the first is kept
        for x in X:
            xk = x[:, k : k + 1]
            le &= xk <= x
            strict |= xk < x
        strict[:, k + 1 :] = True
        implied |= le & strict
    return implied


def failure_variants(e: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``(e, C)`` (N, F), (N, F, m) stacked once per failed actuator, its column of ``C`` zeroed (the worst
    single failure): (N, m F), (N, m F, m)."""
    m = C.shape[2]
    return np.concatenate([e] * m, axis=1), np.concatenate([np.where(np.arange(m) == j, 0.0, C) for j in range(m)],
                                                           axis=1)


def support_rows(data: PostureData, A: np.ndarray, rho: np.ndarray, measure: str, direction, payload_mass=None):
    """Support along ``direction`` as ``e + C @ r``: e (N,), C (N, m)."""
    d = np.asarray(direction, dtype=float)
    if measure == "MFE":
        J = data.J
        if J.shape[1] != J.shape[2]:
            raise ValueDomainError("index 'support' of a redundant arm's MFE is not supported")
        nu = np.linalg.solve(J, np.broadcast_to(d, (J.shape[0], d.size))[..., None])[..., 0]  # J^-1 d
        dots = nu @ A if A.ndim == 2 else np.einsum("pn,pnm->pm", nu, A)
        return -np.einsum("pn,pn->p", nu, data.gravity), support_coefficient(dots, rho[None, :])
    g, b = image_generators(data, A, measure, payload_mass)
    dots = np.einsum("k,pjk->pj", d, g)
    return b @ d, support_coefficient(dots, rho[None, :])


def ellipsoid_factor(data: PostureData, A: np.ndarray, measure: str, c_comp: float, payload_mass=None) -> np.ndarray:
    r"""Rows :math:`k_j` of :math:`K = c_{comp}^{-1} A^+ Q` per posture, (N, m, k) (S-form measures only); ``A``
    (n, m), or (N, n, m) where it depends on the posture."""
    Ap = np.linalg.pinv(A)  # (m, n), or (N, m, n)
    if measure == "MFE":
        Q = np.swapaxes(data.J, 1, 2)  # J^T (N, n, k)
    else:
        _, G, _ = output_maps(data, None, measure, payload_mass)
        if G.shape[1] != G.shape[2]:
            raise ValueDomainError(f"the {measure} ellipsoid of a redundant arm is not convex in the limits")
        Q = np.linalg.inv(G)
    N, n, k = Q.shape
    if Ap.ndim == 3:
        return np.einsum("pmn,pnk->pmk", Ap, Q) / c_comp
    # one matrix product (m, n) @ (n, N k) instead of N small ones
    return ((Ap / c_comp) @ np.moveaxis(Q, 1, 0).reshape(n, N * k)).reshape(-1, N, k).transpose(1, 0, 2)


def s_form(measure: str, data: PostureData) -> bool:
    """Whether the paper ellipsoid of ``measure`` is :math:`\\{y : \\|L^{-1}Ky\\| \\le 1\\}` with a constant K."""
    if measure == "MFE":
        return data.J.shape[1] == data.J.shape[2] or not np.any(data.gravity)
    return data.J.shape[1] == data.J.shape[2]
