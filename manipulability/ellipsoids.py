r"""Extended manipulability ellipsoids (MFE, DME, IME) for any actuator alignment, and their indices.

The paper (Yoshida, Hata, Oh, Hori) bounds the normalised actuator torques by the unit ball and maps that ball
through the pseudo-inverse of the alignment (eq. 13-18):

.. math::
    \tau^T E\,\tau \le 1,\qquad E = A^{+T} (c_{comp}^{-1} L_{act}^{-1})^2 A^{+} = B^T B,\qquad
    B = c_{comp}^{-1} L_{act}^{-1} A^{+}.

Each measure then maps joint torques to a task-space output ``y`` through the arm:

* **MFE** (tip force ``F``, statics): :math:`\tau = J^T F` (eq. 15). The ellipsoid is
  :math:`\{F : \|B J^T F\| \le 1\}`, so its semi-axes are :math:`1/\sigma_i(B J^T)`.
* **DME** (tip acceleration): :math:`\ddot x = J M^{-1}\tau + \ddot x_{bias}`. The ellipsoid is the image of the
  torque ellipsoid, semi-axes :math:`\sigma_i(J M^{-1} B^{+})`.
* **IME** (force on a payload of mass :math:`M_p`, Kurazume-Hasegawa): with the payload rigidly held,
  :math:`(M + M_p J^T J)\ddot q = \tau - \dots` and :math:`F_e = M_p (\ddot x - g)`, so
  :math:`F_e = G_p \tau + F_{bias}` with :math:`G_p = M_p J (M + M_p J^T J)^{-1}`; semi-axes
  :math:`\sigma_i(G_p B^{+})`.

For a square arm (k = n) these are exactly eqs. (15)-(17): :math:`G = Q^{-1}` with :math:`Q = J^T`, :math:`M J^{-1}`
and :math:`J^T + M J^{-1} M_p^{-1}`, so the semi-axes are :math:`1/\sigma_i(c_{comp}^{-1} L_{act}^{-1} A^{+} Q)`, the
paper's eq. (19)-(21) with ``c_comp`` inverted as in eq. (18).

**Redundant arms (n > k).** A joint-space torque then has more directions than the task. The static force needs
:math:`\tau = J^T F` exactly, so the MFE stays a preimage. For the DME and IME the paper's :math:`Q = M J^{+}` picks
one joint acceleration (the minimum-norm one) per task acceleration and so gives only an inner part of what the
torque ellipsoid can produce; we use the exact image of the torque ellipsoid under the forward dynamics instead,
which equals the paper's ellipsoid whenever k = n and never understates a redundant arm. The exact capability sets
(polytopes) are in :mod:`manipulability.polytopes`.

**Bias (eq. 6, derived from eqs. 4-5).** With :math:`\tau = M\ddot q + C + G + J^T F_e`, :math:`F_e = M_p(\ddot x -
g)` and :math:`\ddot x = J\ddot q + \dot J\dot q`, eliminating :math:`\ddot q` gives

.. math::
    F_e = G_p(\tau - C - G) + (I - G_p J^T) M_p (\dot J\dot q - g),

which for a square arm is :math:`F_{bias} = Q^{-1}[M J^{-1}(\dot J \dot q - g) - C - G]` (the printed eq. 6 has
:math:`\ddot q` for :math:`\dot q` and loses the sign of ``g``, the gravitational acceleration vector). The DME
bias is :math:`\dot J\dot q - J M^{-1}(C + G)` and the MFE centre solves :math:`J^T F = A u_c - G`.
Asymmetric actuator limits shift every centre by the image of the box centre :math:`u_c`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._batch import as_postures, squeeze
from .actuation import Actuation
from .arms.base import Arm, PostureData
from .errors import ShapeError, ValueDomainError

__all__ = ["EllipsoidResult", "ellipsoid_indices", "indices_from_semi_axes", "MEASURES", "output_maps"]

MEASURES = ("MFE", "DME", "IME")


def indices_from_semi_axes(semi_axes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The paper's indices from semi-axes :math:`a_i = 1/\sigma_i` (any leading batch shape, axis -1 = axes).

    .. math::
        w_v = \prod_i \sigma_i^{-1},\qquad w_m = \sigma_1^{-1} = \min_i a_i,\qquad
        w_r = \sigma_M / \sigma_1 = \min_i a_i / \max_i a_i \quad \text{(eqs. 19-21)}.
    """
    a = np.asarray(semi_axes, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        w_v = np.prod(a, axis=-1)
        w_m = np.min(a, axis=-1)
        amax = np.max(a, axis=-1)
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


def _check_measure(measure: str) -> str:
    if measure not in MEASURES:
        raise ValueDomainError(f"measure must be one of {list(MEASURES)}, got {measure!r}")
    return measure


def _check_payload(measure: str, payload_mass, task_dim: int, arm: Arm) -> float | None:
    if measure != "IME":
        if payload_mass is not None:
            raise ValueDomainError(f"payload_mass is only used by the IME, got payload_mass={payload_mass} for {measure}")
        return None
    if payload_mass is None:
        raise ValueDomainError("the IME needs payload_mass (the mass of the held object, kg)")
    mp = float(payload_mass)
    if not np.isfinite(mp) or mp <= 0:
        raise ValueDomainError(f"payload_mass must be a positive finite mass in kg, got {payload_mass}")
    if getattr(arm, "task", None) == "full":
        raise ValueDomainError("the IME with a point-mass payload needs a translational task ('planar' or 'position'), got 'full'")
    return mp


def output_maps(data: PostureData, actuation: Actuation, measure: str, payload_mass=None):
    r"""Affine maps from joint torque to the measure's output, per posture.

    Returns ``(kind, G, bias)``:

    * ``kind == "preimage"`` (MFE): outputs ``y`` with :math:`J^T y = \tau - G(q)`; ``G`` is :math:`J^T` (N, n, k),
      ``bias`` the gravity torque (N, n) to subtract from :math:`\tau`.
    * ``kind == "image"`` (DME, IME): :math:`y = G\tau + bias` with ``G`` (N, k, n) and ``bias`` (N, k).
    """
    J, M = data.J, data.M
    drift = data.coriolis + data.gravity  # C + G, (N, n)
    if measure == "MFE":
        if np.any(data.qdot):
            raise ValueDomainError("the MFE is static: qdot must be zero or None (use the DME or IME for a moving arm)")
        return "preimage", np.swapaxes(J, 1, 2), data.gravity
    if measure == "DME":
        Minv_JT = np.linalg.solve(M, np.swapaxes(J, 1, 2))  # (N, n, k)
        G = np.swapaxes(Minv_JT, 1, 2)  # J M^-1 (M symmetric)
        bias = data.jdot_qdot - np.einsum("nkj,nj->nk", G, drift)
        return "image", G, bias
    if measure == "IME":
        mp = float(payload_mass)
        JT = np.swapaxes(J, 1, 2)
        Mtot = M + mp * JT @ J
        G = mp * np.swapaxes(np.linalg.solve(Mtot, JT), 1, 2)  # Mp J Mtot^-1, (N, k, n)
        free = mp * (data.jdot_qdot - data.g_task[None, :])  # Mp (Jdot qdot - g)
        bias = -np.einsum("nkj,nj->nk", G, drift) + free - np.einsum("nkj,njl,nl->nk", G, JT, free)
        return "image", G, bias
    raise ValueDomainError(f"measure must be one of {list(MEASURES)}, got {measure!r}")


def ellipsoid_indices(
    arm: Arm,
    actuation: Actuation,
    q,
    *,
    measure: str,
    c_comp: float = 1.0,
    payload_mass: float | None = None,
    qdot=None,
) -> EllipsoidResult:
    r"""Extended MFE, DME or IME of an arm with any actuator alignment, and its indices, at postures ``q``.

    .. math::
        E = A^{+T}(c_{comp}^{-1}L_{act}^{-1})^2A^{+}\ \text{(18)},\quad
        \text{MFE: } F^T J E J^T F \le 1\ \text{(15)},\quad
        \text{DME: } \ddot x^T (MJ^{+})^T E (MJ^{+}) \ddot x \le 1\ \text{(16)},\quad
        \text{IME: } (F_e - F_{bias})^T Q^T E Q (F_e - F_{bias}) \le 1\ \text{(17)},

    with :math:`Q = J^T + M J^{+} M_p^{-1}`, and the indices :math:`w_v = \prod\sigma_i^{-1}`,
    :math:`w_m = \sigma_1^{-1}`, :math:`w_r = \sigma_M/\sigma_1` of the singular values of
    :math:`c_{comp}^{-1} L_{act}^{-1} A^{+} Q` (eqs. 19-21). For redundant arms see the module docstring.

    Parameters
    ----------
    arm : a :class:`~manipulability.arms.PlanarArm`, :class:`~manipulability.arms.PinocchioArm` or other ``Arm``.
    actuation : alignment ``A`` (n, m) and limits.
    q : (N, n) or (n,) joint angles [rad].
    measure : "MFE", "DME" or "IME".
    c_comp : the paper's compensation factor (sqrt(2) in the paper's case study, 1 for the conventional arm).
    payload_mass : payload mass [kg] (IME only).
    qdot : joint velocities (N, n) or (n,) [rad/s] for the velocity bias of the DME and IME (default at rest).

    Returns
    -------
    EllipsoidResult
    """
    _check_measure(measure)
    if actuation.n_joints != arm.n_joints:
        raise ShapeError(
            f"alignment must have {arm.n_joints} rows (one per joint of the arm), got {actuation.n_joints}"
        )
    mp = _check_payload(measure, payload_mass, arm.task_dim, arm)
    Q, single = as_postures(q, arm.n_joints)
    data = arm.posture_data(Q, qdot)
    res = ellipsoids_from_data(data, actuation, measure, c_comp=c_comp, payload_mass=mp)
    if single:
        return res.at(0)
    return res


def ellipsoids_from_data(
    data: PostureData, actuation: Actuation, measure: str, *, c_comp=1.0, payload_mass=None
) -> EllipsoidResult:
    """:func:`ellipsoid_indices` on precomputed posture data (batched; used by the optimiser and the polytopes)."""
    _check_measure(measure)
    N = data.n_postures
    c = np.broadcast_to(np.asarray(c_comp, dtype=float), (N,)).copy()
    if not np.all(np.isfinite(c)) or np.any(c <= 0):
        raise ValueDomainError(f"c_comp must be a positive number, got {c_comp}")
    B1 = actuation.torque_ellipsoid_factor(1.0)  # (m_a, n), c_comp applied per posture below
    tau_c = actuation.alignment @ actuation.centre  # (n,)
    kind, G, bias = output_maps(data, actuation, measure, payload_mass)
    J = data.J
    with np.errstate(divide="ignore", invalid="ignore"):
        sJ = np.linalg.svd(J, compute_uv=False)
        cond = np.where(sJ[:, -1] > 0, sJ[:, 0] / sJ[:, -1], np.inf)
    if kind == "preimage":
        K = np.einsum("ai,nik->nak", B1, G)  # B J^T (N, m_a, k)
        K = K / c[:, None, None]
        U, s, Vh = np.linalg.svd(K, full_matrices=False)  # s descending (N, k)
        # centre: weighted least squares of J^T F = tau_c - G(q)
        d = tau_c[None, :] - bias
        Bd = np.einsum("ai,ni->na", B1, d) / c[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            coef = np.einsum("nak,na->nk", U, Bd) / s
        coef = np.where(np.isfinite(coef), coef, 0.0)
        center = np.einsum("nkj,nk->nj", Vh, coef)  # V coef
        resid = np.sum(Bd**2, axis=1) - np.sum(np.einsum("nak,na->nk", U, Bd) ** 2, axis=1)
        resid = np.maximum(resid, 0.0)
        if np.any(resid >= 1.0):
            bad = np.flatnonzero(resid >= 1.0)
            raise ValueDomainError(
                f"the actuators cannot hold the arm against gravity at postures {bad.tolist()[:10]}: the static "
                "force set is empty"
            )
        shrink = np.sqrt(1.0 - resid)
        with np.errstate(divide="ignore"):
            semi = shrink[:, None] / s  # ascending
        axes = np.swapaxes(Vh, 1, 2)  # columns = right singular vectors, matching s descending
        sing = s / shrink[:, None]
    else:
        Bp = np.linalg.pinv(B1)  # (n, m_a): W^-1 = Bp Bp^T for the unit-c ellipsoid
        H = np.einsum("nki,ia->nka", G, Bp) * c[:, None, None]  # (N, k, m_a)
        U, s, _ = np.linalg.svd(H, full_matrices=False)  # s descending = semi-axes descending
        semi = s[:, ::-1]  # ascending
        axes = U[:, :, ::-1]
        with np.errstate(divide="ignore"):
            sing = 1.0 / semi
        center = bias + np.einsum("nki,i->nk", G, tau_c)
    semi_fin = np.where(np.isfinite(semi), semi, np.inf)
    with np.errstate(invalid="ignore"):
        a2 = np.where(np.isfinite(semi_fin), semi_fin**2, 1e300)
    shape = np.einsum("nij,nj,nkj->nik", axes, a2, axes)
    w_v, w_m, w_r = indices_from_semi_axes(semi_fin)
    return EllipsoidResult(measure, center, shape, semi_fin, axes, sing, w_v, w_m, w_r, c, cond)
