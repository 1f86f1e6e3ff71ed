r"""The result of every ellipsoid of the library: centre, shape, semi-axes and the paper's indices, per posture.

:func:`manipulability.ellipsoids.ellipsoid_indices` (the paper's extended ellipsoids) and
:func:`manipulability.inscribed.max_volume_inscribed_ellipsoid` (the largest ellipsoid inside an exact set) both return
an :class:`EllipsoidResult`; its indices are those of eqs. (19)-(21), :func:`indices_from_semi_axes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ShapeError

__all__ = ["EllipsoidResult", "indices_from_semi_axes"]


def indices_from_semi_axes(semi_axes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The paper's indices from semi-axes :math:`a_i = 1/\sigma_i` (any leading batch shape, axis -1 = axes).

    .. math::
        w_v = \prod_i \sigma_i^{-1},\qquad w_m = \sigma_1^{-1} = \min_i a_i,\qquad
        w_r = \sigma_M / \sigma_1 = \min_i a_i / \max_i a_i \quad \text{(eqs. 19-21)}.
    """
    a = np.asarray(semi_axes, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        if 1 <= a.shape[-1] <= 6:  # elementwise over the few axes: much faster than reductions along a short axis
            cols = [a[..., i] for i in range(a.shape[-1])]
            w_v, w_m, amax = cols[0], cols[0], cols[0]
            for col in cols[1:]:
                w_v, w_m, amax = w_v * col, np.minimum(w_m, col), np.maximum(amax, col)
        else:
            w_v, w_m, amax = np.prod(a, axis=-1), np.min(a, axis=-1), np.max(a, axis=-1)
        w_r = np.where(amax > 0, w_m / np.where(amax > 0, amax, 1.0), 0.0)
        w_r = np.where(np.isinf(amax), 0.0, w_r)
    return w_v, w_m, w_r


@dataclass(frozen=True)
class EllipsoidResult:
    r"""An ellipsoid :math:`\{y : (y - c)^T P^{-1} (y - c) \le 1\}` per posture, with the paper's indices.

    Attributes
    ----------
    measure : "MFE", "DME", "IME" (or "velocity", or "MVIE" for inscribed ellipsoids).
    center : (N, k) centre ``c`` (the bias F_bias of eq. 6; zero at rest in the horizontal plane).
    shape : (N, k, k) shape matrix ``P`` (semi-axes are the square roots of its eigenvalues).
    semi_axes : (N, k) semi-axes in ascending order, ``semi_axes[:, i] = 1 / sigma_i`` with the paper's
        singular values :math:`\sigma_1 \ge \dots \ge \sigma_M`.
    axes : (N, k, k) unit directions; column ``i`` belongs to ``semi_axes[:, i]``.
    singular_values : (N, k) the paper's :math:`\sigma_i`, descending.
    w_v, w_m, w_r : (N,) eqs. (19)-(21).
    c_comp : (N,) the compensation factor used at each posture.
    condition : (N,) condition number of the Jacobian (inf at a singular posture).

    For one posture given as ``(n,)`` the leading axis is dropped.
    """

    measure: str
    center: np.ndarray
    shape: np.ndarray
    semi_axes: np.ndarray
    axes: np.ndarray
    singular_values: np.ndarray
    w_v: np.ndarray
    w_m: np.ndarray
    w_r: np.ndarray
    c_comp: np.ndarray
    condition: np.ndarray

    @property
    def task_dim(self) -> int:
        """The task dimension k."""
        return self.center.shape[-1]

    def support(self, direction) -> np.ndarray:
        r"""Largest output along unit ``direction`` (k,) or (N, k): :math:`c\cdot d + \sqrt{d^T P d}`."""
        d = np.asarray(direction, dtype=float)
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        quad = np.einsum("...i,...ij,...j->...", d, self.shape, d)
        return np.einsum("...i,...i->...", self.center, d) + np.sqrt(np.maximum(quad, 0.0))

    def contains(self, points, tol: float = 1e-9) -> np.ndarray:
        """Whether points (P, k) lie in the ellipsoid (single posture results only)."""
        if self.center.ndim != 1:
            raise ShapeError("contains() needs a single-posture result; index the batch first with .at(i)")
        x = np.atleast_2d(points) - self.center
        val = np.einsum("pi,ij,pj->p", x, np.linalg.pinv(self.shape), x)
        return val <= 1.0 + tol

    def boundary(self, n_points: int = 200) -> np.ndarray:
        """Points on the boundary of a single-posture 2-D ellipse, (n_points, 2), for plotting."""
        if self.center.shape != (2,):
            raise ShapeError("boundary() needs a single-posture 2-D result; index the batch first with .at(i)")
        t = np.linspace(0.0, 2.0 * np.pi, n_points)
        a = np.where(np.isfinite(self.semi_axes), self.semi_axes, 1e6)
        circle = np.stack([np.cos(t), np.sin(t)], axis=1) * a
        return self.center + circle @ self.axes.T

    def at(self, i: int) -> "EllipsoidResult":
        """The result at one posture of a batch."""
        if self.center.ndim == 1:
            return self
        return EllipsoidResult(self.measure, *(getattr(self, f)[i] for f in _FIELDS))


_FIELDS = ("center", "shape", "semi_axes", "axes", "singular_values", "w_v", "w_m", "w_r", "c_comp", "condition")
