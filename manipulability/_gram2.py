r"""Closed forms for a 2-D task (k = 2): the ellipsoid geometry from 2x2 Gram matrices instead of batched SVDs.

For a map ``X`` (N, 2, r) the semi-axes of its image of the unit ball are the square roots of the eigenvalues of
the 2x2 Gram matrix :math:`XX^T = [[a, b], [b, d]]`:

.. math::
    \lambda_{max} = \tfrac{a+d}{2} + \sqrt{\big(\tfrac{a-d}{2}\big)^2 + b^2},\qquad
    \lambda_{min} = \det(XX^T)/\lambda_{max},\qquad
    \det(XX^T) = \sum_{i<j} (X_{0i}X_{1j} - X_{0j}X_{1i})^2 \ \text{(Cauchy-Binet)},

with the major eigenvector at angle :math:`\tfrac12\operatorname{atan2}(2b, a-d)`. Computing the determinant from
the 2x2 minors keeps :math:`\lambda_{min}` accurate to a few ulps relative near singular postures (no cancellation in
:math:`ad - b^2`). :func:`geometry_k2` returns exactly what the general SVD path of
:mod:`manipulability.ellipsoids` returns (tested against it).
"""

from __future__ import annotations

import numpy as np

__all__ = ["top_eigenvalue", "sym2", "gram_factor", "inverse_factor", "times", "condition_k2", "geometry_k2",
           "shape_k2"]


def top_eigenvalue(mean: np.ndarray, half: np.ndarray, off: np.ndarray):
    r"""``(lam_max, rho)`` of the symmetric 2x2 matrices :math:`[[m + h, b], [b, m - h]]` (batched): eigenvalues
    :math:`m \pm \rho` with :math:`\rho = \sqrt{h^2 + b^2}` (the fast path's closed-form Hessians build on
    this very expression)."""
    rho = np.sqrt(half * half + off * off)
    return mean + rho, rho


def sym2(X: np.ndarray):
    """``(a, b, d, lam_max, lam_min, u)`` of the Gram matrix :math:`XX^T` of ``X`` (N, 2, r); ``u`` (N, 2) is the
    unit eigenvector of ``lam_max`` (the other eigenvector is its left perpendicular)."""
    x0, x1 = X[:, 0, :], X[:, 1, :]
    a = np.einsum("ni,ni->n", x0, x0)
    b = np.einsum("ni,ni->n", x0, x1)
    d = np.einsum("ni,ni->n", x1, x1)
    r = X.shape[2]
    if r == 2:
        det = (x0[:, 0] * x1[:, 1] - x0[:, 1] * x1[:, 0]) ** 2
    else:
        i, j = np.triu_indices(r, 1)
        det = np.sum((x0[:, i] * x1[:, j] - x0[:, j] * x1[:, i]) ** 2, axis=1)
    half = 0.5 * (a - d)
    lam_max, _ = top_eigenvalue(0.5 * (a + d), half, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_min = np.where(lam_max > 0, det / np.where(lam_max > 0, lam_max, 1.0), 0.0)
    theta = 0.5 * np.arctan2(b, half)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return a, b, d, lam_max, np.maximum(lam_min, 0.0), u


def gram_factor(B: np.ndarray) -> np.ndarray:
    """A factor ``R`` with ``R R^T = B^T B`` from the SVD of ``B`` itself, ``R = V diag(s)``: forming ``B^T B`` first
    squares the condition number of ``B`` (limits 1e-6 and 1e6 side by side lost 5 digits of the ellipsoid, nearly
    parallel columns all of them)."""
    _, s, Vt = np.linalg.svd(B, full_matrices=False)
    return Vt.T * s


def inverse_factor(B: np.ndarray) -> np.ndarray:
    r"""``F`` (n, n) with :math:`FF^T = (B^TB)^{-1}` for ``B`` (m, n) of full column rank: :math:`F = R^{-1}` from
    the QR factorisation of B with its rows sorted by decreasing norm. The image ellipsoid
    :math:`\{\tau : \|B\tau\| \le 1\}` is :math:`\{F z : \|z\| \le 1\}`. ``B = L^{-1} A^+`` has rows scaled by the
    inverse limits; Householder QR of rows in decreasing order keeps every row's digits (row-wise backward stable),
    where the SVD of ``B`` (``pinv``) loses the small singular values to the large rows: a limit 1e-20 of the
    others gave a DME w_m of 1.2e-56 where it is 1.57e-20."""
    order = np.argsort(-np.linalg.norm(B, axis=1), kind="stable")
    R: np.ndarray = np.asarray(np.linalg.qr(B[order], mode="r"))
    return np.linalg.solve(R, np.eye(R.shape[0]))


def times(X: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``X @ R`` for ``X`` (N, r, n) and one (n, p) matrix, as a single BLAS product."""
    N, r, n = X.shape
    return (X.reshape(N * r, n) @ R).reshape(N, r, R.shape[1])


def condition_k2(J: np.ndarray) -> np.ndarray:
    """Condition number :math:`\\sigma_{max}/\\sigma_{min}` of each 2-row Jacobian (N, 2, n); inf if singular."""
    _, _, _, lmax, lmin, _ = sym2(J)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(lmin > 0, np.sqrt(lmax / np.where(lmin > 0, lmin, 1.0)), np.inf)


def _perp(u: np.ndarray) -> np.ndarray:
    return np.stack([-u[:, 1], u[:, 0]], axis=1)


def geometry_k2(kind: str, G: np.ndarray, bias: np.ndarray, J: np.ndarray, B1: np.ndarray, tau_c: np.ndarray):
    r"""The ellipsoid at ``c_comp = 1`` for a 2-D task: ``(center, axes, base, r0)`` as the SVD path.

    * ``kind == "preimage"`` (MFE; ``G = J^T``): :math:`K = B_1 J^T`, :math:`K^TK = J E J^T` with
      :math:`E = B_1^T B_1 = R R^T`; ``base`` = :math:`1/\sigma_i(K)` ascending, ``axes[:, :, i]`` its right singular
      vectors; the centre is the weighted least-squares solution of :math:`J^T F = \tau_c - G(q)` and ``r0`` its
      squared residual :math:`\|B_1(\tau_c - G - J^TF)\|^2`.
    * ``kind == "image"`` (DME, IME): :math:`H = G B_1^{+}`, :math:`HH^T = (GR)(GR)^T` with
      :math:`R R^T = B_1^{+}B_1^{+T}`; ``base`` = :math:`\sigma_i(H)` ascending, ``center = bias + G\tau_c``,
      ``r0 = 0``.
    """
    N = J.shape[0]
    if kind == "preimage":
        R = gram_factor(B1)
        X = times(J, R)  # J R: its Gram matrix is K^T K
        _, _, _, lam1, lam2, u = sym2(X)
        v = _perp(u)
        d = tau_c[None, :] - bias
        if np.any(d):
            y = d @ R  # R^T d per posture
            rhs = np.einsum("nai,ni->na", X, y)  # J E d
            ru, rv = np.einsum("na,na->n", u, rhs), np.einsum("na,na->n", v, rhs)
            with np.errstate(divide="ignore", invalid="ignore"):
                cu = np.where(lam1 > 0, ru / np.where(lam1 > 0, lam1, 1.0), 0.0)
                cv = np.where(lam2 > 0, rv / np.where(lam2 > 0, lam2, 1.0), 0.0)
            center = cu[:, None] * u + cv[:, None] * v
            r0 = np.maximum(np.einsum("ni,ni->n", y, y) - cu * ru - cv * rv, 0.0)
        else:
            center = np.zeros((N, 2))
            r0 = np.zeros(N)
        with np.errstate(divide="ignore"):
            base = np.stack([1.0 / np.sqrt(lam1), 1.0 / np.sqrt(lam2)], axis=1)  # ascending
        axes = np.stack([u, v], axis=2)  # column 0: direction of the largest singular value
        return center, axes, base, r0
    X = times(G, inverse_factor(B1))  # G F: its Gram matrix is H H^T (F F^T = B1^+ B1^+T)
    _, _, _, lam1, lam2, u = sym2(X)
    base = np.stack([np.sqrt(lam2), np.sqrt(lam1)], axis=1)  # ascending
    axes = np.stack([_perp(u), u], axis=2)
    center = bias + G @ tau_c
    return center, axes, base, np.zeros(N)


def shape_k2(axes: np.ndarray, a2: np.ndarray) -> np.ndarray:
    """Shape matrices :math:`P = \\sum_i a_i^2\\, e_i e_i^T` (N, 2, 2) from axes (N, 2, 2) and squared semi-axes."""
    p, r = axes[:, :, 0], axes[:, :, 1]
    return a2[:, 0, None, None] * p[:, :, None] * p[:, None, :] + a2[:, 1, None, None] * r[:, :, None] * r[:, None, :]
