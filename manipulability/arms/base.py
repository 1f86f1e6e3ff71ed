"""What every arm model provides, and the per-posture data the analysis consumes."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._batch import as_postures, like_postures
from .._gram2 import condition_k2

__all__ = ["Arm", "PostureData"]


@dataclass(frozen=True)
class PostureData:
    """Kinematic and dynamic data of an arm at ``N`` postures: the constants of every design problem.

    Attributes
    ----------
    q, qdot : (N, n) joint positions [rad] and velocities [rad/s].
    J : (N, k, n) task Jacobian.
    M : (N, n, n) joint-space inertia matrix.
    gravity : (N, n) gravity torques ``G(q)`` (eq. 4).
    coriolis : (N, n) Coriolis and centrifugal torques ``C(q, qdot)`` (eq. 4).
    jdot_qdot : (N, k) drift of the task acceleration ``Jdot(q, qdot) qdot``.
    g_task : (k,) gravitational acceleration expressed in the task rows (what a free payload feels).
    """

    q: np.ndarray
    qdot: np.ndarray
    J: np.ndarray
    M: np.ndarray
    gravity: np.ndarray
    coriolis: np.ndarray
    jdot_qdot: np.ndarray
    g_task: np.ndarray

    @property
    def n_postures(self) -> int:
        """Number of postures ``N``."""
        return self.q.shape[0]

    @cached_property
    def condition(self) -> np.ndarray:
        r"""Condition number :math:`\sigma_{max}(J)/\sigma_{min}(J)` per posture (N,), inf where J loses rank
        (computed once per data; closed form for 2-row Jacobians)."""
        if self.J.shape[1] == 2:
            return condition_k2(self.J)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.linalg.svd(self.J, compute_uv=False)
            return np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)

    @property
    def is_static(self) -> bool:
        """True when the arm is at rest and under no gravity: every bias term is zero."""
        return not (np.any(self.qdot) or np.any(self.gravity) or np.any(self.g_task))

    def subset(self, index) -> "PostureData":
        """The data of a subset of the postures (any numpy index along the first axis)."""
        return PostureData(
            self.q[index], self.qdot[index], self.J[index], self.M[index], self.gravity[index],
            self.coriolis[index], self.jdot_qdot[index], self.g_task,
        )


class Arm(ABC):
    """A serial arm seen from the actuation side: joints, a task space of ``task_dim`` rows, and its dynamics.

    All methods are batched: ``q`` has shape ``(N, n)`` (or ``(n,)`` for one posture, and then the leading axis of
    each result is dropped).
    """

    n_joints: int
    task_dim: int
    joint_names: tuple[str, ...]

    @abstractmethod
    def _compute(self, q: np.ndarray, qdot: np.ndarray) -> PostureData:
        """All posture data for ``(N, n)`` arrays."""

    @abstractmethod
    def forward_kinematics(self, q) -> np.ndarray:
        """Tip position [m] at the postures ``q`` (N, n): shape (N, d), ``(d,)`` for one posture; its first
        ``task_dim`` columns are the task's translational rows (``d = 2`` for a planar arm, 3 in space)."""

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint position limits [rad]; unbounded joints are +-inf."""
        return np.full(self.n_joints, -np.inf), np.full(self.n_joints, np.inf)

    def posture_data(self, q, qdot=None) -> PostureData:
        """Kinematics and dynamics at the postures ``q`` (N, n), moving at ``qdot`` (default at rest)."""
        Q, _ = as_postures(q, self.n_joints)
        Qd = like_postures(qdot, Q.shape[0], self.n_joints, "qdot")
        return self._compute(Q, Qd)

    def _one(self, field: str, q, qdot=None) -> np.ndarray:
        Q, single = as_postures(q, self.n_joints)
        out = getattr(self.posture_data(Q, qdot), field)
        return out[0] if single else out

    def jacobian(self, q) -> np.ndarray:
        """Task Jacobian ``J(q)``, shape (N, k, n)."""
        return self._one("J", q)

    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia ``M(q)``, shape (N, n, n)."""
        return self._one("M", q)

    def gravity_torque(self, q) -> np.ndarray:
        """Gravity torques ``G(q)`` [N m], shape (N, n)."""
        return self._one("gravity", q)

    def coriolis_torque(self, q, qdot) -> np.ndarray:
        """Coriolis and centrifugal torques ``C(q, qdot)`` [N m], shape (N, n)."""
        return self._one("coriolis", q, qdot)

    def jdot_qdot(self, q, qdot) -> np.ndarray:
        """Task acceleration drift ``Jdot(q, qdot) qdot``, shape (N, k)."""
        return self._one("jdot_qdot", q, qdot)
