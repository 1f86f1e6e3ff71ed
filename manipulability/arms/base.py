"""What every arm model provides, and the per-posture data the analysis consumes."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._batch import as_postures, like_postures
from .._gram2 import condition_k2
from .._validate import MAX_ABS_RATE, real_array, real_scalar
from ..errors import ShapeError, ValueDomainError
from ..vocabulary import PAYLOAD_RANGE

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

    @property
    def task_too_wide(self) -> str | None:
        """Why no posture of the arm spans its task, where the task has more dimensions than the arm has joints (a
        clause for an error message), else None."""
        k, n = self.J.shape[1], self.J.shape[2]
        if k <= n:
            return None
        return (f"the task has {k} dimensions and the arm {n} joints; choose a task of at most as many dimensions as "
                "joints (e.g. 'position' or 'planar')")

    @cached_property
    def condition(self) -> np.ndarray:
        r"""Condition number :math:`\sigma_{max}(J)/\sigma_{min}(J)` per posture (N,), inf where J loses rank
        (computed once per data; closed form for 2-row Jacobians)."""
        if self.J.shape[1] > self.J.shape[2]:  # more task dimensions than joints: J never has full row rank
            return np.full(self.n_postures, np.inf)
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
        """The data of a subset of the postures (any numpy index along the first axis); condition numbers already
        computed are carried over."""
        out = PostureData(
            self.q[index], self.qdot[index], self.J[index], self.M[index], self.gravity[index],
            self.coriolis[index], self.jdot_qdot[index], self.g_task,
        )
        if "condition" in self.__dict__:  # the cached_property's value
            out.__dict__["condition"] = self.__dict__["condition"][index]
        return out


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

    def inverse_dynamics(self, q, qdot, qddot, *, payload_mass=None, wrench=None) -> np.ndarray:
        r"""Joint torques [N m] that move the arm along ``(q, qdot, qddot)``, holding a payload and pushing on the
        environment.

        .. math::
            \tau = M(q)\ddot q + C(q, \dot q) + G(q)
                   + J^T m_p \left(J \ddot q + \dot J \dot q - g_{task}\right) + J^T f

        (eq. 4 with a point-mass payload :math:`m_p` rigidly held at the tip, whose acceleration is
        :math:`J\ddot q + \dot J\dot q`, and the force :math:`f` the tip exerts on the environment). The base class
        evaluates it from :meth:`posture_data` (the analytic model of a :class:`~manipulability.arms.PlanarArm`);
        :class:`~manipulability.arms.PinocchioArm` uses pinocchio's recursive Newton-Euler algorithm instead.

        Parameters
        ----------
        q : (N, n) joint positions [rad], or (n,) for one sample.
        qdot : (N, n) or (n,) joint velocities [rad/s]; ``None`` is at rest.
        qddot : (N, n) or (n,) joint accelerations [rad/s^2]; ``None`` is zero.
        payload_mass : mass [kg] of a point payload held at the tip (translational task rows only), or ``None``.
        wrench : (k,) or (N, k) force [N] (moments [N m] in the angular rows of a ``"full"`` task) the tip exerts on
            the environment, or ``None``.

        Returns
        -------
        numpy.ndarray
            (N, n) joint torques [N m] ((n,) for one sample).
        """
        Q, single = as_postures(q, self.n_joints)
        N, n = Q.shape
        Qd = _samples(qdot, N, n, "qdot", "joint velocities [rad/s]")
        Qdd = _samples(qddot, N, n, "qddot", "joint accelerations [rad/s^2]")
        mp = None
        if payload_mass is not None:
            mp = real_scalar(payload_mass, "payload_mass", nonnegative=True, what="a payload mass [kg]")
            if mp > PAYLOAD_RANGE[1]:
                raise ValueDomainError(f"payload_mass must be at most {PAYLOAD_RANGE[1]:g} kg, got {mp:g} kg")
            if getattr(self, "task", None) == "full":
                raise ValueDomainError("payload_mass needs a translational task ('planar' or 'position'): a point-mass "
                                       "payload has no rotational inertia for the angular rows of a 'full' task")
            mp = mp or None
        F = None if wrench is None else _samples(wrench, N, self.task_dim, "wrench",
                                                 "tip forces [N] exerted on the environment", None)
        tau = self._inverse_dynamics(Q, Qd, Qdd, mp, F)
        return tau[0] if single else tau

    def _inverse_dynamics(self, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, payload_mass: float | None,
                          wrench: np.ndarray | None) -> np.ndarray:
        """:meth:`inverse_dynamics` on validated ``(N, n)`` arrays, from the posture data."""
        data = self._compute(q, qdot)
        tau = np.einsum("nij,nj->ni", data.M, qddot) + data.coriolis + data.gravity
        tip_acceleration = np.einsum("nkj,nj->nk", data.J, qddot) + data.jdot_qdot
        return tau + _tip_torques(data.J, tip_acceleration, data.g_task, payload_mass, wrench)


def _tip_torques(J: np.ndarray, tip_acceleration: np.ndarray, g_task: np.ndarray, payload_mass: float | None,
                 wrench: np.ndarray | None) -> np.ndarray:
    """``J^T (m_p (a_tip - g_task) + f)`` (N, n) [N m]: the torques of the payload (``a_tip = J qdd + Jdot qd``,
    (N, k) [m/s^2]) and of the tip force ``f`` (N, k) [N]."""
    force = np.zeros(J.shape[:2])
    if payload_mass is not None:
        force = force + payload_mass * (tip_acceleration - g_task)
    if wrench is not None:
        force = force + wrench
    return np.einsum("nkj,nk->nj", J, force)


def _samples(x, N: int, cols: int, name: str, what: str, bound: float | None = MAX_ABS_RATE) -> np.ndarray:
    """An optional per-sample vector (``None``: zeros, ``(cols,)``: every sample, or ``(N, cols)``) as (N, cols),
    finite and within ``+-bound`` (``None``: any finite value)."""
    if x is None:
        return np.zeros((N, cols))
    arr = real_array(x, name, finite=False, what=what)
    if arr.ndim == 1 and arr.shape[0] == cols:
        arr = np.broadcast_to(arr, (N, cols))
    if arr.shape != (N, cols):
        raise ShapeError(f"{name} must have shape ({N}, {cols}) or ({cols},) ({what}, one row per sample), got "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        i, j = (int(v) for v in np.argwhere(~np.isfinite(arr))[0])
        raise ValueDomainError(f"{name} must be finite {what}, got {arr[i, j]} at sample {i}, column {j}")
    if bound is not None and np.any(np.abs(arr) > bound):
        raise ValueDomainError(f"{name} must be within +-{bound:g} ({what}, the representable range), got "
                               f"{np.max(np.abs(arr)):g}")
    return np.array(arr)
