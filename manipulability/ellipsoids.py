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

**Velocity.** By power conservation actuator ``j`` moves at :math:`a_j^T\dot q`; with speed limits :math:`v_{max}`
the ellipsoidal bound :math:`\|c_{comp}^{-1} V^{-1} A^T\dot q\| \le 1`, :math:`V = \mathrm{diag}(v_{max})`, maps
to the tip-velocity ellipsoid with semi-axes :math:`c_{comp}\,\sigma_i(J (V^{-1}A^T)^{+})` (for ``A = I`` the
classical velocity manipulability ellipsoid scaled by the joint speed limits). With ``c_comp = 1`` it lies inside the
exact velocity polytope.

**Compensation policies.** ``c_comp`` is a number (the paper's way), ``"inscribed"`` (per posture the largest
scaling of the paper's ellipsoid about its centre that stays inside the exact set of
:mod:`manipulability.polytopes`) or ``"mvie"`` (the maximum-volume ellipsoid inscribed in the exact set,
:func:`manipulability.inscribed.max_volume_inscribed_ellipsoid`). With a number, ``check_fidelity=True`` compares the
ellipsoid with the exact set and emits a :class:`~manipulability.errors.ProtrusionWarning` when it pokes out.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import replace

import numpy as np

from ._gram2 import geometry_k2, inverse_factor, shape_k2
from ._per_posture import split_postures, varies
from ._validate import check_bool, real_array, short_repr
from .actuation import Actuation
from .arms.base import Arm, PostureData
from .ellipsoid_result import EllipsoidResult, indices_from_semi_axes
from .errors import ProtrusionWarning, ShapeError, SingularPostureError, ValueDomainError
from .inscribed import max_volume_inscribed_ellipsoid
from .output_maps import output_maps, posture_call
from .polytopes import capability_halfspaces, polytopes_from_data
from .vocabulary import C_COMP_POLICIES, C_COMP_RANGE, MEASURES, TORQUE_MEASURES
from .zonotope import Halfspaces

__all__ = ["EllipsoidResult", "ellipsoid_indices", "ellipsoids_from_data", "indices_from_semi_axes", "MEASURES",
           "TORQUE_MEASURES", "ELLIPSOID_MEASURES", "C_COMP_POLICIES", "output_maps", "posture_call"]

log = logging.getLogger(__name__)

#: Every measure :func:`ellipsoid_indices` accepts (all of :data:`manipulability.vocabulary.MEASURES`).
ELLIPSOID_MEASURES = MEASURES
#: Relative tolerance of the protrusion check (support of the ellipsoid over the facet offset).
PROTRUSION_RTOL = 1e-9


def _check_measure(measure: str) -> str:
    if not isinstance(measure, str) or measure not in ELLIPSOID_MEASURES:
        raise ValueDomainError(
            f"measure must be one of {list(TORQUE_MEASURES)}, got {short_repr(measure)}; 'velocity' is also accepted "
            "(it needs actuation.speed_limits)"
        )
    return measure


def ellipsoid_indices(
    arm: Arm,
    actuation: Actuation,
    q,
    *,
    measure: str,
    c_comp: float | str = 1.0,
    payload_mass: float | None = None,
    qdot=None,
    check_fidelity: bool = True,
) -> EllipsoidResult:
    r"""Extended MFE, DME or IME of an arm with any actuator alignment, and its indices, at postures ``q``.

    .. math::
        E = A^{+T}(c_{comp}^{-1}L_{act}^{-1})^2A^{+}\ \text{(18)},\quad
        \text{MFE: } F^T J E J^T F \le 1\ \text{(15)},\quad
        \text{DME: } \ddot x^T (MJ^{+})^T E (MJ^{+}) \ddot x \le 1\ \text{(16)},\quad
        \text{IME: } (F_e - F_{bias})^T Q^T E Q (F_e - F_{bias}) \le 1\ \text{(17)},

    with :math:`Q = J^T + M J^{+} M_p^{-1}`, and the indices :math:`w_v = \prod\sigma_i^{-1}`,
    :math:`w_m = \sigma_1^{-1}`, :math:`w_r = \sigma_M/\sigma_1` of the singular values of
    :math:`c_{comp}^{-1} L_{act}^{-1} A^{+} Q` (eqs. 19-21). For redundant arms and the velocity ellipsoid see the
    module docstring.

    Parameters
    ----------
    arm : a :class:`~manipulability.arms.PlanarArm`, :class:`~manipulability.arms.PinocchioArm` or other ``Arm``.
    actuation : alignment ``A`` (n, m) or :math:`A(q)` (posture ``i`` uses :math:`A(q_i)`) and limits (and
        ``speed_limits`` for ``measure="velocity"``).
    q : (N, n) or (n,) joint angles [rad].
    measure : "MFE", "DME", "IME" or "velocity".
    c_comp : the paper's compensation factor (sqrt(2) in the paper's case study, 1 for the conventional arm), a
        per-posture (N,) array, or a policy: ``"inscribed"`` (largest scaling of the paper's ellipsoid inside the
        exact set, per posture) or ``"mvie"`` (the maximum-volume inscribed ellipsoid of the exact set).
    payload_mass : payload mass [kg] (IME only).
    qdot : joint velocities (N, n) or (n,) [rad/s] for the velocity bias of the DME and IME (default at rest).
    check_fidelity : with a numeric ``c_comp``, compare the ellipsoid with the exact capability set and warn
        (:class:`~manipulability.errors.ProtrusionWarning`) where it protrudes. On by default here: the check is
        vectorised (about the cost of the ellipsoid itself for the paper's arm) and an index from a protruding
        ellipsoid overstates the arm. :func:`ellipsoids_from_data`, the optimiser's batch path, has it off by default.

    Returns
    -------
    EllipsoidResult
    """
    _check_measure(measure)
    check_fidelity = check_bool(check_fidelity, "check_fidelity")
    data, mp, single = posture_call(arm, actuation, q, measure, payload_mass, qdot)
    res = ellipsoids_from_data(data, actuation, measure, c_comp=c_comp, payload_mass=mp, check_fidelity=check_fidelity,
                               _stacklevel=3)
    if single:
        return res.at(0)
    return res


#: A Jacobian condition number beyond which the arm is singular to rounding (its smallest singular value is at the
#: level of rounding of the largest): the ellipsoid's semi-axis along the lost direction is then rounding noise
#: (an MFE w_v of 4.5e15 at theta2 = 0, 1.8e16 at pi), and is set to what it tends to, inf (MFE) or 0 (DME, IME,
#: velocity).
NUMERICALLY_SINGULAR = 1.0 / (64 * np.finfo(float).eps)


def _geometry(data: PostureData, actuation: Actuation, measure: str, payload_mass):
    """The geometry of :func:`_raw_geometry`, with the semi-axis along a lost direction at a posture that is singular
    to rounding set to its limit: inf for a preimage (the MFE's force along the stretched arm), 0 for an image."""
    center, axes, base, r0, cond, maps = _raw_geometry(data, actuation, measure, payload_mass)
    lost = ~(cond < NUMERICALLY_SINGULAR)
    if np.any(lost):
        base = base.copy()
        if maps is not None and maps[0] == "preimage":
            base[lost, -1] = np.inf  # ascending: the last is the direction the Jacobian lost
        else:
            base[lost, 0] = 0.0
    return center, axes, base, r0, cond, maps


def _raw_geometry(data: PostureData, actuation: Actuation, measure: str, payload_mass):
    r"""Ellipsoid at c_comp = 1 before any emptiness check.

    Returns ``center`` (N, k), ``axes`` (N, k, k), ``base`` (N, k) ascending semi-axes at c_comp = 1 ignoring the
    gravity shrink, ``r0`` (N,) the gravity residual: at compensation ``c`` the semi-axes are
    :math:`\sqrt{c^2 - r_0}\,base` (``r0 = 0`` for images), ``cond`` (N,) the Jacobian condition numbers.
    """
    J = data.J
    N = data.n_postures
    cond = data.condition
    if data.task_too_wide:  # k > n: no posture spans the task (its semi-axes would be fewer than k)
        raise SingularPostureError(f"the {measure} ellipsoid is flat or unbounded at every posture: "
                                   f"{data.task_too_wide}")
    if measure == "velocity":
        v = actuation.speed_limits
        if v is None:
            raise ValueDomainError("the velocity ellipsoid needs actuation.speed_limits (one positive speed per "
                                   "actuator)")
        Bv = actuation.alignment.T / v[:, None]  # V^-1 A^T, (m, n)
        H = np.einsum("nki,ia->nka", J, np.linalg.pinv(Bv))
        U, s, _ = np.linalg.svd(H, full_matrices=False)
        return np.zeros((N, J.shape[1])), U[:, :, ::-1], s[:, ::-1], np.zeros(N), cond, None
    B1 = actuation.torque_ellipsoid_factor(1.0)  # (m_a, n)
    tau_c = actuation.alignment @ actuation.centre  # (n,)
    kind, G, bias = output_maps(data, actuation, measure, payload_mass)
    if J.shape[1] == 2:  # closed form for 2-D tasks (_gram2; tested against the SVD path below)
        return (*geometry_k2(kind, G, bias, J, B1, tau_c), cond, (kind, G, bias))
    if kind == "preimage":
        K = np.einsum("ai,nik->nak", B1, G)  # B J^T (N, m_a, k)
        U, s, Vh = np.linalg.svd(K, full_matrices=False)  # s descending (N, k)
        # centre: weighted least squares of J^T F = tau_c - G(q)
        d = tau_c[None, :] - bias
        Bd = np.einsum("ai,ni->na", B1, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            coef = np.einsum("nak,na->nk", U, Bd) / s
        coef = np.where(np.isfinite(coef), coef, 0.0)
        center = np.einsum("nkj,nk->nj", Vh, coef)  # V coef
        resid = np.sum(Bd**2, axis=1) - np.sum(np.einsum("nak,na->nk", U, Bd) ** 2, axis=1)
        with np.errstate(divide="ignore"):
            base = 1.0 / s  # ascending
        axes = np.swapaxes(Vh, 1, 2)  # columns = right singular vectors, matching s descending
        return center, axes, base, np.maximum(resid, 0.0), cond, (kind, G, bias)
    F = inverse_factor(B1)  # (n, n): W^-1 = F F^T = B1^+ B1^+T for the unit-c ellipsoid (row-sorted QR)
    H = np.einsum("nki,ia->nka", G, F)  # (N, k, n)
    U, s, _ = np.linalg.svd(H, full_matrices=False)  # s descending = semi-axes descending
    center = bias + np.einsum("nki,i->nk", G, tau_c)
    return center, U[:, :, ::-1], s[:, ::-1], np.zeros(N), cond, (kind, G, bias)


def _result(measure, center, axes, base, r0, cond, c) -> EllipsoidResult:
    if np.any(c**2 <= r0):
        bad = np.flatnonzero(c**2 <= r0)
        raise ValueDomainError(
            f"the ellipsoid's actuator torques (the ball |L_act^-1 u| <= c_comp of eq. 18) cannot hold the arm "
            f"against gravity at postures {bad.tolist()[:10]}: its static force set is empty (the ball cannot give "
            "the joint torque zero tip force needs, the gravity torque, counted from the torque at the centre of the "
            "actuators' box, which asymmetric limits move off zero even without gravity; the exact set of the "
            "actuators' box, capability_polytope, may still exist)"
        )
    semi = np.sqrt(c**2 - r0)[:, None] * base
    with np.errstate(divide="ignore"):
        sing = 1.0 / semi
    semi_fin = np.where(np.isfinite(semi), semi, np.inf)
    with np.errstate(invalid="ignore"):
        a2 = np.where(np.isfinite(semi_fin), semi_fin**2, 1e300)
    shape = shape_k2(axes, a2) if axes.shape[1] == 2 else np.einsum("nij,nj,nkj->nik", axes, a2, axes)
    w_v, w_m, w_r = indices_from_semi_axes(semi_fin)
    return EllipsoidResult(measure, center, shape, semi_fin, axes, sing, w_v, w_m, w_r, c, cond)


def ellipsoids_from_data(
    data: PostureData,
    actuation: Actuation,
    measure: str,
    *,
    c_comp=1.0,
    payload_mass=None,
    check_fidelity: bool = False,
    _stacklevel: int = 2,
) -> EllipsoidResult:
    """:func:`ellipsoid_indices` on precomputed posture data (batched; used by the optimiser and the polytopes).

    ``check_fidelity`` defaults to False here (the optimiser's hot path); see :func:`ellipsoid_indices`. With
    :math:`A(q)` each posture's ellipsoid is that of the constant actuation :math:`A(q_i)`.
    """
    _check_measure(measure)
    if varies(actuation):  # per posture; the fidelity check once over all postures (one warning)
        res = split_postures(ellipsoids_from_data, data, actuation, measure, c_comp=c_comp, payload_mass=payload_mass)
        if check_fidelity and not isinstance(c_comp, str):
            _warn_if_protruding(res, data, actuation, measure, payload_mass, None, _stacklevel)
        return res
    N = data.n_postures
    if isinstance(c_comp, str):
        if c_comp not in C_COMP_POLICIES:
            raise ValueDomainError(f"c_comp must be a positive number or one of {list(C_COMP_POLICIES)}, got "
                                   f"{c_comp!r}")
        if c_comp == "mvie":
            return _mvie(data, actuation, measure, payload_mass)
        center, axes, base, r0, cond, maps = _geometry(data, actuation, measure, payload_mass)
        t = _inscribed_scale(data, actuation, measure, payload_mass, center, axes, base, maps)
        return _result(measure, center, axes, base, r0, cond, np.sqrt(t**2 + r0))
    c = real_array(c_comp, "c_comp", finite=False, what="a positive number or a per-posture (N,) array")
    if c.ndim > 1 or (c.ndim == 1 and c.shape[0] not in (1, N)):
        raise ShapeError(f"c_comp must be a positive number or a per-posture ({N},) array, got shape {c.shape}")
    c = np.broadcast_to(c, (N,)).copy()
    if not np.all(np.isfinite(c)) or np.any(c <= 0):
        raise ValueDomainError(f"c_comp must be a positive number, got {c_comp}")
    if np.any((c < C_COMP_RANGE[0]) | (c > C_COMP_RANGE[1])):
        raise ValueDomainError(f"c_comp must be within [{C_COMP_RANGE[0]:g}, {C_COMP_RANGE[1]:g}] (the representable "
                               f"range), got {short_repr(c_comp)}")
    center, axes, base, r0, cond, maps = _geometry(data, actuation, measure, payload_mass)
    res = _result(measure, center, axes, base, r0, cond, c)
    if check_fidelity:
        _warn_if_protruding(res, data, actuation, measure, payload_mass, maps, _stacklevel)
    return res


# -- c_comp policies and the protrusion check (exact sets from manipulability.polytopes) ---------------------------
def _reach(normals: np.ndarray, axes: np.ndarray, semi: np.ndarray) -> np.ndarray:
    r"""Support of the centred ellipsoid along each normal, :math:`\sqrt{n^T P n} = \|\mathrm{diag}(a) U^T n\|`,
    (N, F), from the finite semi-axes only (an unbounded axis is orthogonal to every valid facet normal)."""
    a = np.where(np.isfinite(semi), semi, 0.0)
    proj = np.matmul(normals, axes) * a[:, None, :]
    return np.sqrt(np.sum(proj * proj, axis=-1))


def _facet_rows(data, actuation, measure, payload_mass, maps=None):
    """Candidate halfspaces (normals (N, F, k), offsets (N, F), valid (N, F)) of the exact set."""
    hs = capability_halfspaces(data, actuation, measure, payload_mass=payload_mass, maps=maps)
    if hs is not None:
        return hs
    batch = polytopes_from_data(data, actuation, measure, payload_mass=payload_mass)
    rows = [batch[i].halfspaces for i in range(len(batch))]
    F = max(len(r) for r in rows)
    k = rows[0].shape[1] - 1
    nrm = np.zeros((len(rows), F, k))
    off = np.zeros((len(rows), F))
    ok = np.zeros((len(rows), F), dtype=bool)
    for i, r in enumerate(rows):
        nrm[i, : len(r)], off[i, : len(r)], ok[i, : len(r)] = r[:, :-1], r[:, -1], True
    return Halfspaces(nrm, off, ok)


def _inscribed_scale(data, actuation, measure, payload_mass, center, axes, base, maps=None) -> np.ndarray:
    r"""Largest ``t`` with :math:`c + t\,E_1 \subseteq P` per posture:
    :math:`t = \min_f (b_f - n_f\cdot c)/\sqrt{n_f^T S_1 n_f}`."""
    hs = _facet_rows(data, actuation, measure, payload_mass, maps)
    slack = hs.offsets - np.einsum("nfk,nk->nf", hs.normals, center)
    reach = _reach(hs.normals, axes, base)
    scale = np.max(np.where(hs.valid, np.abs(hs.offsets), 0.0), axis=1, keepdims=True)
    bad = np.any(hs.valid & (slack <= 1e-12 * scale), axis=1)
    if np.any(bad):
        idx = np.flatnonzero(bad)
        raise ValueDomainError(
            f"c_comp='inscribed' needs the ellipsoid centre inside the exact set; it is on or outside the boundary "
            f"at postures {idx.tolist()[:10]}"
        )
    with np.errstate(divide="ignore"):
        ratio = np.where(hs.valid & (reach > 0), slack / np.where(reach > 0, reach, 1.0), np.inf)
    return np.min(ratio, axis=1)


def _torque_space_protrusion(actuation: Actuation) -> float:
    r"""How far the unit-``c_comp`` torque ellipsoid of eq. (18) leaves the torque zonotope :math:`\{A u\}`:
    :math:`f = \max_f \sqrt{n_f^T W^{-1} n_f} / (h_f - n_f\cdot\tau_c)` over the zonotope's facets (<= 1: inside).

    Ratios of support functions are invariant under invertible affine maps, and a surjective linear map can only
    lower them, so an ellipsoid scaled by ``c_comp`` leaves an image set (DME, IME, the MFE of a square arm) by at
    most :math:`c_{comp} f`, exactly that when the map is invertible (k = n)."""
    n = actuation.n_joints
    eye, z = np.eye(n)[None], np.zeros((1, n))
    data1 = PostureData(z, z, eye, eye, z, z, z, np.zeros(n))  # J = M = I, no bias: output = joint torque
    center, axes, base, r0, cond, maps = _geometry(data1, actuation, "MFE", None)
    res1 = _result("MFE", center, axes, base, r0, cond, np.ones(1))
    hs = capability_halfspaces(data1, actuation, "MFE", maps=maps)
    slack = hs.offsets - np.einsum("nfk,nk->nf", hs.normals, res1.center)
    reach = _reach(hs.normals, res1.axes, res1.semi_axes)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(hs.valid, reach / np.where(slack > 0, slack, np.nan), 0.0)
    factor = np.where(np.isnan(factor), np.inf, factor)
    return float(np.max(factor))


def _warn_if_protruding(res: EllipsoidResult, data, actuation, measure, payload_mass, maps=None,
                        stacklevel: int = 2) -> None:
    """ProtrusionWarning when the ellipsoid leaves the exact set at some posture (finite postures only).

    Fast path: the torque-space factor of :func:`_torque_space_protrusion` decides at once when no posture can
    protrude (any arm, DME/IME/MFE) and, for square arms, the exact factor at every posture; only a protruding
    redundant arm is checked posture by posture against the exact sets."""
    finite = np.all(np.isfinite(res.semi_axes), axis=1)
    square = data.J.shape[1] == data.J.shape[2]
    if measure != "velocity" and (measure != "MFE" or square) and np.any(finite) and not varies(actuation):
        f = _torque_space_protrusion(actuation)
        worst = np.where(finite, res.c_comp * f, 0.0)
        if np.max(worst) <= 1.0 + PROTRUSION_RTOL:
            return
        if square:
            bad = np.flatnonzero(worst > 1.0 + PROTRUSION_RTOL)
            _protrusion_warning(measure, res, data, bad, int(bad[np.argmax(worst[bad])]), worst, stacklevel + 1)
            return
    try:
        hs = capability_halfspaces(data, actuation, measure, payload_mass=payload_mass, maps=maps)
    except ValueDomainError:
        return  # e.g. the velocity set without speed limits: nothing to compare with
    if hs is None:
        log.debug("protrusion check skipped: the %s set has no closed-form halfspaces here", measure)
        return
    slack = hs.offsets - np.einsum("nfk,nk->nf", hs.normals, res.center)
    reach = _reach(hs.normals, res.axes, res.semi_axes)
    scale = np.max(np.where(hs.valid, np.abs(hs.offsets), 0.0), axis=1, keepdims=True)
    over = hs.valid & (reach - slack > PROTRUSION_RTOL * scale) & finite[:, None]
    if not np.any(over):
        return
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(hs.valid, reach / np.where(slack > 0, slack, np.nan), 0.0)
    factor = np.where(np.isnan(factor), np.inf, factor)
    worst = np.max(np.where(finite[:, None], factor, 0.0), axis=1)
    bad = np.flatnonzero(np.any(over, axis=1))
    _protrusion_warning(measure, res, data, bad, int(bad[np.argmax(worst[bad])]), worst, stacklevel + 1)


def _protrusion_warning(measure, res, data, bad, j, worst, stacklevel) -> None:
    warnings.warn(
        f"the {measure} ellipsoid (c_comp={res.c_comp[j]:.4g}) leaves the exact capability set at {bad.size} of "
        f"{data.n_postures} postures (worst at posture {j}: it must shrink by a factor {worst[j]:.4g} to fit); its "
        "indices overstate the arm. Use c_comp='inscribed' or 'mvie', or compare with capability_polytope()",
        ProtrusionWarning,
        stacklevel=stacklevel + 1,
    )


def _mvie(data, actuation, measure, payload_mass) -> EllipsoidResult:
    batch = polytopes_from_data(data, actuation, measure, payload_mass=payload_mass)
    res = max_volume_inscribed_ellipsoid(batch)
    return replace(res, measure=measure, condition=data.condition)
