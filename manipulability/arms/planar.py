"""Analytic n-link planar arm of uniform thin rods, vectorised over postures."""

from __future__ import annotations

import numpy as np

from .._batch import as_postures
from .._validate import real_array, real_scalar, short_repr
from ..errors import ShapeError, ValueDomainError
from .base import Arm, PostureData

__all__ = ["PlanarArm", "LENGTH_RANGE", "MASS_RANGE", "GRAVITY_MAX", "MAX_LENGTH_SPREAD", "MAX_MASS_SPREAD",
           "MAX_LINKS"]

#: The link lengths and masses a planar arm may have, and the largest gravity, in any consistent units (a test
#: gives the arm in mm): beyond them the mass matrix and the Jacobian lose their precision (a 1e-300 m link makes
#: the mass matrix singular, 1e200 m overflows). A study file, in m, kg and m/s^2, has narrower ranges of its own.
LENGTH_RANGE = (1e-6, 1e6)
MASS_RANGE = (1e-6, 1e9)
GRAVITY_MAX = 1e6
#: Most the longest link may exceed the shortest (beyond it every posture is singular, the Jacobian's condition
#: number over 1e8, and the mass matrix loses its precision), and the heaviest link the lightest (beyond it the
#: exact DME sets lose their precision).
MAX_LENGTH_SPREAD = 1e3
MAX_MASS_SPREAD = 1e4
#: Most links a planar arm may have: its dynamics tensors (``_tensors``) hold n^4 numbers (134 MB at 64 links; 200
#: links had taken 12.7 GB and minutes). A study file allows fewer (``MAX_URDF_JOINTS``, 32 links of a planar arm).
MAX_LINKS = 64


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
        lengths = np.atleast_1d(real_array(lengths, "lengths", finite=False, what="link lengths [m]"))
        masses = np.atleast_1d(real_array(masses, "masses", finite=False, what="link masses [kg]"))
        if lengths.ndim != 1 or lengths.size == 0:
            raise ShapeError(f"lengths must be a non-empty 1-D array (one per link), got shape {lengths.shape}")
        if lengths.size > MAX_LINKS:
            raise ValueDomainError(f"a PlanarArm has at most {MAX_LINKS} links (its dynamics grow as the fourth power "
                                   f"of their number), got {lengths.size}; for a longer chain build a PinocchioArm")
        for name, arr in (("lengths", lengths), ("masses", masses)):
            if name == "masses" and masses.shape != lengths.shape:
                raise ShapeError(f"masses must have {lengths.size} entries (one per link, as many as lengths), got "
                                 f"shape {masses.shape}")
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                i = int(np.argmax(~np.isfinite(arr) | (arr <= 0)))
                raise ValueDomainError(f"{name} must be finite and positive, got {arr[i]} for link {i + 1}")
            (lo, hi), spread, unit = ((LENGTH_RANGE, MAX_LENGTH_SPREAD, "m") if name == "lengths" else
                                      (MASS_RANGE, MAX_MASS_SPREAD, "kg"))
            if np.any((arr < lo) | (arr > hi)):
                i = int(np.argmax((arr < lo) | (arr > hi)))
                raise ValueDomainError(f"{name} must lie within [{lo:g}, {hi:g}] ({unit}), got {arr[i]:g} for link "
                                       f"{i + 1}")
            if arr.max() > spread * arr.min():
                raise ValueDomainError(f"{name}: the largest ({arr.max():g} {unit}) may be at most {spread:g} times "
                                       f"the smallest ({arr.min():g} {unit}); beyond it the arm's quantities lose "
                                       "their precision")
        if isinstance(gravity, (list, tuple, np.ndarray)):
            raise ShapeError(f"gravity of a planar arm must be a scalar acceleration [m/s^2] along -y, got "
                             f"{type(gravity).__name__} {short_repr(gravity)}")
        gravity = real_scalar(gravity, "gravity", what="a scalar acceleration [m/s^2] along -y")
        if abs(gravity) > GRAVITY_MAX:
            raise ValueDomainError(f"gravity must be at most {GRAVITY_MAX:g} m/s^2 in magnitude, got {gravity:g}")
        self.lengths = lengths
        self.masses = masses
        self.gravity = float(gravity)
        self.n_joints = lengths.size
        self.task_dim = 2
        self.joint_names = tuple(f"joint{i + 1}" for i in range(self.n_joints))

    def __repr__(self) -> str:
        return f"PlanarArm(lengths={self.lengths.tolist()}, masses={self.masses.tolist()}, gravity={self.gravity})"

    def _compute(self, q: np.ndarray, qdot: np.ndarray) -> PostureData:
        # Everything is a constant tensor (built once in _tensors) applied to trigonometric products, so each
        # quantity is one BLAS product over all postures. With absolute angles phi, unit vectors
        # radial_k = (cos phi_k, sin phi_k) and perp_k = (-sin phi_k, cos phi_k): perp_p . perp_r = cos(phi_p - phi_r)
        # and perp_p . radial_k = sin(phi_k - phi_p).
        N, n = q.shape
        l = self.lengths
        W, V, Wg, Mrot, lower = self._tensors()
        phi = np.cumsum(q, axis=1)  # absolute link angles (N, n)
        c, s = np.cos(phi), np.sin(phi)
        # Tip Jacobian: column j = sum_{k >= j} l_k perp_k.
        J = np.stack([(-s * l) @ lower, (c * l) @ lower], axis=1)  # (N, 2, n)
        cos_diff = c[:, :, None] * c[:, None, :] + s[:, :, None] * s[:, None, :]  # cos(phi_p - phi_r)
        M = (cos_diff.reshape(N, n * n) @ W).reshape(N, n, n) + Mrot
        if np.any(qdot):
            w2 = np.cumsum(qdot, axis=1) ** 2  # squared absolute link angular velocities (N, n)
            jdot_qdot = -np.stack([(c * w2) @ l, (s * w2) @ l], axis=1)
            sin_diff = s[:, None, :] * c[:, :, None] - c[:, None, :] * s[:, :, None]  # [p, k] = sin(phi_k - phi_p)
            coriolis = -(sin_diff * w2[:, None, :]).reshape(N, n * n) @ V
        else:
            jdot_qdot = np.zeros((N, 2))
            coriolis = np.zeros((N, n))
        gravity = self.gravity * (c @ Wg) if self.gravity != 0.0 else np.zeros((N, n))
        g_task = np.array([0.0, -self.gravity])
        return PostureData(q, qdot, J, M, gravity, coriolis, jdot_qdot, g_task)

    def _tensors(self):
        r"""Constant tensors of the dynamics (cached).

        With ``coef[i, k]`` the lever of link ``k`` in the centre of mass of link ``i`` (``l_k`` for k < i,
        ``l_i/2`` for k = i) and ``T[i, p, j] = coef[i, p] [j <= p]`` (the COM Jacobian of link i is
        :math:`J_{c,i}[:, j] = \sum_p T_{ipj}\, perp_p`):

        * ``W[(p, r), (j, k)] = sum_i m_i T[i,p,j] T[i,r,k]``: :math:`M_{jk} = \sum_{p,r} W\cos(\phi_p-\phi_r)`
          plus the rotational part ``Mrot``;
        * ``V[(p, k), j] = sum_i m_i T[i,p,j] coef[i,k]``: :math:`C_j = -\sum_{p,k} V \sin(\phi_k-\phi_p)\,\omega_k^2`;
        * ``Wg[p, j] = sum_i m_i T[i,p,j]``: :math:`G_j = g \sum_p Wg \cos\phi_p`.
        """
        cached = getattr(self, "_cached_tensors", None)
        if cached is not None:
            return cached
        n, l, m = self.n_joints, self.lengths, self.masses
        lower = np.tril(np.ones((n, n)))  # lower[k, j] = 1 if j <= k: link k turns with joint j
        coef = np.tril(np.ones((n, n)), -1) * l[None, :] + np.diag(l / 2)  # coef[i, k]
        T = coef[:, :, None] * lower[None, :, :]  # (i, p, j)
        W = np.einsum("i,ipj,irk->prjk", m, T, T).reshape(n * n, n * n)
        V = np.einsum("i,ipj,ik->pkj", m, T, coef).reshape(n * n, n)
        Wg = np.einsum("i,ipj->pj", m, T)
        Mrot = np.einsum("i,ij,ik->jk", m * l**2 / 12, lower, lower)
        self._cached_tensors = (W, V, Wg, Mrot, lower)
        return self._cached_tensors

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
