r"""Output maps: how a joint torque becomes each measure's task-space output, per posture.

With :math:`\tau = M\ddot q + C + G + J^T F_e` and :math:`\ddot x = J\ddot q + \dot J\dot q` (eqs. 4-6 of the paper):

* **MFE** (statics, a preimage): :math:`J^T F = \tau - G(q)`;
* **DME** (an image): :math:`\ddot x = J M^{-1}\tau + \ddot x_{bias}`, :math:`\ddot x_{bias} = \dot J\dot q -
  J M^{-1}(C + G)`;
* **IME** (an image, payload :math:`M_p` rigidly held): :math:`F_e = G_p\tau + F_{bias}` with
  :math:`G_p = M_p J (M + M_p J^T J)^{-1}` and :math:`F_{bias} = f - G_p(C + G + J^T f)`,
  :math:`f = M_p(\dot J\dot q - g)`.

For a square arm the MFE is also an image, :math:`F = J^{-T}\tau - J^{-T}G(q)` (:func:`image_maps`). Ellipsoids
(:mod:`manipulability.ellipsoids`), polytopes (:mod:`manipulability.polytopes`) and every solver of the optimiser
read these maps from here.
"""

from __future__ import annotations

import numpy as np

from ._batch import as_postures
from ._validate import check_instance
from .actuation import Actuation
from .arms.base import Arm, PostureData
from .errors import ShapeError, ValueDomainError
from .vocabulary import TORQUE_MEASURES, check_payload

__all__ = ["output_maps", "image_maps", "image_generators", "posture_call"]


def output_maps(data: PostureData, actuation=None, measure: str = "MFE", payload_mass=None):
    r"""Affine maps from joint torque to the measure's output, per posture.

    .. math::
        \text{MFE: } J^T F = \tau - G(q),\qquad \text{DME, IME: } y = G_y\tau + y_{bias}

    (eqs. 15-17 of the paper, with the biases of eq. 6; see the module docstring).

    Parameters
    ----------
    data : posture data of N postures.
    actuation : unused (the maps do not depend on the actuators); kept so that existing calls keep working.
    measure : "MFE", "DME" or "IME".
    payload_mass : payload mass [kg] (IME only, checked by the callers).

    Returns
    -------
    ``(kind, G, bias)``:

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
        bias = free - np.einsum("nkj,nj->nk", G, drift + np.einsum("njl,nl->nj", JT, free))  # free - G_p(C+G+J^T f)
        return "image", G, bias
    raise ValueDomainError(f"measure must be one of {list(TORQUE_MEASURES)}, got {measure!r}")


def image_maps(data: PostureData, measure: str, payload_mass=None) -> tuple[np.ndarray, np.ndarray]:
    r"""Affine maps :math:`y = G\tau + b` from joint torque to output, (N, k, n) and (N, k), for measures that are
    images of the torque box: the DME and IME of any arm, and the MFE of a square arm.

    .. math::
        \text{MFE (k = n): } G = J^{-T},\ b = -J^{-T}G(q);\qquad \text{DME, IME: as } :func:`output_maps`.
    """
    if measure == "MFE":
        J = data.J
        if J.shape[1] != J.shape[2]:
            raise ValueDomainError("the MFE of a redundant arm is a preimage, not an image of joint torques")
        JinvT = np.linalg.inv(np.swapaxes(J, 1, 2))
        return JinvT, -np.einsum("nkj,nj->nk", JinvT, data.gravity)
    _, G, b = output_maps(data, None, measure, payload_mass)
    return G, b


def image_generators(data: PostureData, A: np.ndarray, measure: str, payload_mass=None):
    r"""Task-space directions :math:`G a_j` of the actuators (N, m, k) and the bias ``b`` (N, k) for the DME and IME.

    .. math::
        y = b + \sum_j u_j\, G a_j,

    with ``G`` and ``b`` from :func:`output_maps` and :math:`a_j` the columns of the alignment ``A`` (n, m), or of
    :math:`A(q_i)` for per-posture alignments (N, n, m) (e.g. ``actuation.alignments(data)``).
    """
    _, G, b = output_maps(data, None, measure, payload_mass)
    if np.ndim(A) == 3:
        return np.einsum("nki,nij->njk", G, A), b
    return np.einsum("nki,ij->njk", G, A), b


def posture_call(arm: Arm, actuation: Actuation, q, measure: str, payload_mass, qdot
                 ) -> tuple[PostureData, float | None, bool]:
    """The posture data the per-arm entry points (ellipsoids and polytopes) map, after their shared checks.

    The alignment must fit the arm and the payload goes with the IME only (:func:`~manipulability.vocabulary.
    check_payload`); returns ``(posture data, payload mass or None, whether one posture (n,) was given)``.
    """
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    check_instance(actuation, Actuation, "actuation", "an Actuation")
    if actuation.n_joints != arm.n_joints:
        raise ShapeError(
            f"alignment must have {arm.n_joints} rows (one per joint of the arm), got {actuation.n_joints}"
        )
    mp = check_payload(measure, payload_mass, getattr(arm, "task", None))
    Q, single = as_postures(q, arm.n_joints)
    return arm.posture_data(Q, qdot), mp, single
