r"""How faithful an ellipsoid is to the exact capability set it stands for.

For an ellipsoid :math:`\mathcal E` (centre ``c``, shape ``P``) and the exact polytope
:math:`P = \{y : n_f\cdot y \le b_f\}`, both measured from a reference point ``o`` inside the polytope (by default the
polytope's operating point: zero tip force for the MFE, the drift for the DME/IME, zero velocity), with support
functions :math:`h_{\mathcal E}(d) = c\cdot d + \sqrt{d^T P d}` and :math:`h_P(d) = \max_v d\cdot v`:

.. math::
    \text{protrusion} = \max_{\|d\| = 1} \frac{h_{\mathcal E}(d) - d\cdot o}{h_P(d) - d\cdot o}
    = \max_f \frac{h_{\mathcal E}(n_f) - n_f\cdot o}{b_f - n_f\cdot o},\qquad
    \text{coverage} = \min_{\|d\| = 1} \frac{h_{\mathcal E}(d) - d\cdot o}{h_P(d) - d\cdot o}.

A protrusion above 1 means the ellipsoid promises, in some direction, more output than the arm can give (the
maximum over all directions is attained at a facet normal, because :math:`\mathcal E - o \subseteq t(P - o)` is
checked facet by facet). The coverage is the largest ``t`` with :math:`o + t(P - o) \subseteq \mathcal E`, found at a
vertex: the fraction of the exact reach the ellipsoid shows in its worst direction. The smallest gap
:math:`\min_f (b_f - h_{\mathcal E}(n_f))` is in output units: 0 when the ellipsoid touches the set, negative by the
distance it pokes out. These are the fidelity measures of issue 3; the paper's ellipsoids (eqs. 15-18) are the ones
to check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import check_instance, real_array, real_scalar
from .ellipsoid_result import EllipsoidResult
from .errors import ShapeError, ValueDomainError
from .polytopes import Polytope, PolytopeBatch, unit_ball_volume

__all__ = ["FidelityReport", "fidelity"]


@dataclass(frozen=True)
class FidelityReport:
    """Ellipsoid against exact set at one posture (floats and (k,) arrays) or at N postures ((N,) and (N, k)).

    Attributes
    ----------
    volume_ratio : vol(ellipsoid) / vol(polytope).
    protrusion : max over directions of the ratio of support functions from ``origin``; > 1 overstates the arm.
    protrusion_direction : the unit direction (a facet normal) where it is attained.
    coverage : min over directions of the same ratio (0 if ``origin`` is outside the ellipsoid).
    coverage_direction : the unit direction where it is attained.
    smallest_gap : min over facets of offset minus ellipsoid support, in output units (< 0: pokes out by that much).
    origin : the reference point used.
    tol : relative tolerance of :attr:`protrudes`.
    """

    volume_ratio: float | np.ndarray
    protrusion: float | np.ndarray
    protrusion_direction: np.ndarray
    coverage: float | np.ndarray
    coverage_direction: np.ndarray
    smallest_gap: float | np.ndarray
    origin: np.ndarray
    tol: float = 1e-9

    @property
    def protrudes(self) -> bool | np.ndarray:
        """True where the ellipsoid leaves the exact set (protrusion above ``1 + tol``)."""
        return np.asarray(self.protrusion) > 1.0 + self.tol if np.ndim(self.protrusion) else (
            bool(self.protrusion > 1.0 + self.tol))


_PER_POSTURE = ("volume_ratio", "protrusion", "protrusion_direction", "coverage", "coverage_direction",
                "smallest_gap", "origin")


def _origin(ell: EllipsoidResult, poly: Polytope) -> np.ndarray:
    if poly.inradius > 0:
        return np.asarray(poly.operating_point, dtype=float)
    H = poly.halfspaces
    scale = float(np.max(np.linalg.norm(poly.vertices - poly.center, axis=1)))
    c = np.asarray(ell.center, dtype=float)
    if np.all(H[:, -1] - H[:, :-1] @ c > 1e-9 * scale):
        return c
    return poly.vertices.mean(axis=0)


def _one(ell: EllipsoidResult, poly: Polytope, origin, tol: float) -> FidelityReport:
    k = poly.task_dim
    if ell.center.shape != (k,):
        raise ShapeError(f"the ellipsoid has task dimension {ell.center.shape[-1]}, the polytope {k}")
    o = _origin(ell, poly) if origin is None else np.asarray(origin, dtype=float)
    if o.shape != (k,):
        raise ShapeError(f"origin must have {k} entries, got shape {o.shape}")
    H = poly.halfspaces
    nrm, b = H[:, :-1], H[:, -1]
    room = b - nrm @ o
    scale = float(np.max(np.linalg.norm(poly.vertices - o, axis=1)))
    if np.any(room <= 1e-12 * scale):
        raise ValueDomainError("the fidelity origin must lie strictly inside the polytope")
    c = np.asarray(ell.center, dtype=float)
    a = np.where(np.isfinite(ell.semi_axes), ell.semi_axes, np.inf)
    with np.errstate(invalid="ignore"):
        proj = (nrm @ ell.axes) * a  # (F, k)
        reach = np.sqrt(np.sum(np.where(np.isfinite(proj), proj**2, np.inf), axis=1))
    hE = nrm @ c + reach
    ratio = (hE - nrm @ o) / room
    f = int(np.argmax(ratio))
    gap = b - hE
    # coverage: for each vertex v the largest t with o + t (v - o) in the ellipsoid
    if np.all(np.isfinite(a)) and np.all(a > 0):
        Qi = ell.axes @ np.diag(1.0 / a**2) @ ell.axes.T
        x = poly.vertices - o
        e = c - o
        xQx = np.einsum("vi,ij,vj->v", x, Qi, x)
        xQe = x @ Qi @ e
        eQe = float(e @ Qi @ e)
        if eQe >= 1.0:
            cov, cdir = 0.0, np.full(k, np.nan)
        else:
            t = (xQe + np.sqrt(np.maximum(xQe**2 - xQx * (eQe - 1.0), 0.0))) / xQx
            j = int(np.argmin(t))
            cov = float(t[j])
            g = Qi @ (t[j] * x[j] - e)
            cdir = g / np.linalg.norm(g)
        vol_e = unit_ball_volume(k) * float(np.prod(a))
    else:
        cov, cdir = np.inf, np.full(k, np.nan)
        vol_e = np.inf if np.all(a > 0) else 0.0
    return FidelityReport(vol_e / poly.volume, float(ratio[f]), nrm[f].copy(), cov, cdir, float(np.min(gap)), o,
                          tol=tol)


def fidelity(ellipsoid: EllipsoidResult, polytope: Polytope | PolytopeBatch, *, origin=None,
             tol: float = 1e-9) -> FidelityReport:
    r"""Compare an ellipsoid with the exact capability set: volume ratio, protrusion, coverage, smallest gap.

    .. math::
        \rho = \max_f \frac{h_{\mathcal E}(n_f) - n_f\cdot o}{b_f - n_f\cdot o},\quad
        \kappa = \min_{v} \max\{t : o + t(v - o) \in \mathcal E\},\quad
        g = \min_f\, b_f - h_{\mathcal E}(n_f).

    Parameters
    ----------
    ellipsoid : an :class:`~manipulability.ellipsoids.EllipsoidResult` (one posture, or a batch matching the
        polytope batch), e.g. the paper's ellipsoid from :func:`~manipulability.ellipsoids.ellipsoid_indices` or an
        MVIE from :func:`~manipulability.inscribed.max_volume_inscribed_ellipsoid`.
    polytope : the exact set (:func:`~manipulability.polytopes.capability_polytope`) for the same measure and
        posture(s).
    origin : reference point (k,) inside the polytope. Default: the polytope's operating point if it lies strictly
        inside, else the ellipsoid centre if that does, else the mean of the vertices.
    tol : relative tolerance for :attr:`FidelityReport.protrudes`.

    Returns
    -------
    FidelityReport
    """
    check_instance(ellipsoid, EllipsoidResult, "ellipsoid", "an EllipsoidResult")
    tol = real_scalar(tol, "tol", nonnegative=True, what="a non-negative tolerance")
    exact = str(getattr(polytope, "measure", "")).split(",")[0]  # "MFE, worst single failure" is an MFE set
    if ellipsoid.measure != "MVIE" and exact and ellipsoid.measure != exact:
        raise ValueDomainError(f"the ellipsoid is of the {ellipsoid.measure} and the polytope of the {exact}: "
                               "expected the same measure (or an MVIE, which is of its polytope's)")
    if origin is not None:
        origin = real_array(origin, "origin", what="a task-space point")
    if isinstance(polytope, Polytope):
        if ellipsoid.center.ndim != 1:
            raise ShapeError("a single polytope needs a single-posture ellipsoid; index the batch with .at(i)")
        return _one(ellipsoid, polytope, origin, tol)
    if not isinstance(polytope, PolytopeBatch):
        raise ShapeError(f"polytope: expected a Polytope or PolytopeBatch, got {type(polytope).__name__}")
    N = len(polytope)
    if ellipsoid.center.ndim != 2 or ellipsoid.center.shape[0] != N:
        raise ShapeError(f"the ellipsoid batch must have {N} postures like the polytope batch, got "
                         f"{ellipsoid.center.shape[:-1]}")
    if origin is None:
        origins = [None] * N
    else:
        o = np.asarray(origin, dtype=float)
        origins = list(np.broadcast_to(o, (N, o.shape[-1])))
    rows = [_one(ellipsoid.at(i), polytope[i], origins[i], tol) for i in range(N)]
    return FidelityReport(**{f: np.array([getattr(r, f) for r in rows]) for f in _PER_POSTURE}, tol=tol)
