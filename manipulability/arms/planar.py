"""Analytic n-link planar arm of uniform thin rods, vectorised over postures."""

from __future__ import annotations

import numpy as np

from .._batch import as_postures
from ..errors import ShapeError, ValueDomainError
from .base import Arm, PostureData

__all__ = ["PlanarArm"]


class PlanarArm(Arm):
    r"""n-link planar serial arm of uniform thin rods with revolute joints (relative angles).

    Link ``i`` has length ``l_i``, mass ``m_i``, its centre of mass at mid-length and inertia
    :math:`m_i l_i^2 / 12` about it. With absolute angles :math:`\phi_i = \sum_{j \le i} q_j` the tip is

    .. math::
        x = \sum_i l_i (\cos\phi_i, \sin\phi_i),\qquad
        M(q) = \sum_i m_i J_{c,i}^T J_{c,i} + \tfrac{m_i l_i^2}{12} J_{\omega,i}^T J_{\omega,i},

    with :math:`J_{c,i}` the Jacobian of the centre of mass of link ``i``. The bias torques of eq. (4) are
    :math:`C(q,\dot q) = \sum_i m_i J_{c,i}^T \dot J_{c,i}\dot q` (planar bodies have no gyroscopic term) and
    :math:`G(q) = \sum_i m_i g\, J_{c,i}^T e_y`.

    Parameters
    ----------
    lengths, masses : (n,) positive link lengths [m] and masses [kg]. The paper's arm (Table 1) is
        ``PlanarArm([1.0, 1.0], [1.0, 0.5])``.
    gravity : gravitational acceleration [m/s^2] along -y in the arm's plane; 0 (default) is the paper's
        horizontal plane.
    """

    def __init__(self, lengths, masses, *, gravity: float = 0.0):
        lengths = np.atleast_1d(np.asarray(lengths, dtype=float))
        masses = np.atleast_1d(np.asarray(masses, dtype=float))
        if lengths.ndim != 1 or lengths.size == 0:
            raise ShapeError(f"lengths must be a non-empty 1-D array (one per link), got shape {lengths.shape}")
        if masses.shape != lengths.shape:
            raise ShapeError(f"masses must have {lengths.size} entries (one per link), got shape {masses.shape}")
        for name, arr in (("lengths", lengths), ("masses", masses)):
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                i = int(np.argmax(~np.isfinite(arr) | (arr <= 0)))
                raise ValueDomainError(f"{name} must be finite and positive, got {arr[i]} for link {i + 1}")
        if not np.isfinite(gravity):
            raise ValueDomainError(f"gravity must be finite, got {gravity}")
        self.lengths = lengths
        self.masses = masses
        self.gravity = float(gravity)
        self.n_joints = lengths.size
        self.task_dim = 2
        self.joint_names = tuple(f"joint{i + 1}" for i in range(self.n_joints))

    def __repr__(self) -> str:
        return f"PlanarArm(lengths={self.lengths.tolist()}, masses={self.masses.tolist()}, gravity={self.gravity})"

    def _compute(self, q: np.ndarray, qdot: np.ndarray) -> PostureData:
        N, n = q.shape
        l, m = self.lengths, self.masses
        phi = np.cumsum(q, axis=1)  # absolute link angles (N, n)
        w = np.cumsum(qdot, axis=1)  # absolute link angular velocities (N, n)
        c, s = np.cos(phi), np.sin(phi)
        lower = np.tril(np.ones((n, n)))  # lower[i, j] = 1 if j <= i: link i turns with joint j
        # d(point on link k)/d q_j is nonzero for j <= k; perp[k] = (-sin, cos) * arm length.
        perp = np.stack([-s, c], axis=1)  # (N, 2, n)
        # Tip Jacobian: column j = sum_{k >= j} l_k perp_k.
        J = np.einsum("nak,k,kj->naj", perp, l, lower)
        radial = np.stack([c, s], axis=1)  # (N, 2, n)
        jdot_qdot = -np.einsum("nak,k,nk->na", radial, l, w**2)
        # Centre-of-mass Jacobians: link i uses full lengths of links k < i and half of link i.
        coef = np.tril(np.ones((n, n)), -1) * l[None, :] + np.diag(l / 2)  # coef[i, k]
        # Jc[n, i, a, j] = sum_k coef[i, k] perp[n, a, k] [j <= k]
        Jc = np.einsum("ik,nak,kj->niaj", coef, perp, lower)
        M = np.einsum("i,niaj,niak->njk", m, Jc, Jc) + np.einsum("i,ij,ik->jk", m * l**2 / 12, lower, lower)
        acc_c = -np.einsum("ik,nak,nk->nia", coef, radial, w**2)  # COM accelerations at qdd = 0
        coriolis = np.einsum("i,niaj,nia->nj", m, Jc, acc_c)
        gravity = self.gravity * np.einsum("i,nij->nj", m, Jc[:, :, 1, :])
        g_task = np.array([0.0, -self.gravity])
        return PostureData(q, qdot, J, M, gravity, coriolis, jdot_qdot, g_task)

    def forward_kinematics(self, q) -> np.ndarray:
        """Tip position (N, 2) [m]."""
        Q, single = as_postures(q, self.n_joints)
        phi = np.cumsum(Q, axis=1)
        x = np.stack([np.cos(phi) @ self.lengths, np.sin(phi) @ self.lengths], axis=1)
        return x[0] if single else x

    def to_urdf(self) -> str:
        """A URDF of this arm (revolute joints about z, rods along x) for pinocchio cross-checks."""
        parts = ['<?xml version="1.0"?>', '<robot name="planar_arm">', '  <link name="base"/>']
        parent = "base"
        for i, (li, mi) in enumerate(zip(self.lengths.tolist(), self.masses.tolist())):
            x0 = 0.0 if i == 0 else float(self.lengths[i - 1])
            izz = mi * li**2 / 12.0
            parts += [
                f'  <link name="link{i + 1}">',
                f'    <inertial><origin xyz="{li / 2!r} 0 0"/><mass value="{mi!r}"/>',
                f'      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="{izz!r}" iyz="0" izz="{izz!r}"/></inertial>',
                "  </link>",
                f'  <joint name="joint{i + 1}" type="revolute">',
                f'    <parent link="{parent}"/><child link="link{i + 1}"/>',
                f'    <origin xyz="{x0!r} 0 0"/><axis xyz="0 0 1"/>',
                '    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/>',
                "  </joint>",
            ]
            parent = f"link{i + 1}"
        parts += [
            '  <link name="tip"/>',
            '  <joint name="tip_joint" type="fixed">',
            f'    <parent link="{parent}"/><child link="tip"/><origin xyz="{float(self.lengths[-1])!r} 0 0"/>',
            "  </joint>",
            "</robot>",
        ]
        return "\n".join(parts) + "\n"
