"""Any arm described by a pinocchio model (for example loaded from a URDF)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from .._batch import as_postures
from .._validate import check_instance, real_array, short_repr
from ..errors import ModelError, ValueDomainError
from .base import Arm, PostureData, _tip_torques

__all__ = ["PinocchioArm", "TASK_ROWS"]

#: Rows of pinocchio's 6-D frame twist ``[v; omega]`` (LOCAL_WORLD_ALIGNED) that each task keeps.
TASK_ROWS = {"planar": (0, 1), "position": (0, 1, 2), "full": (0, 1, 2, 3, 4, 5)}


class PinocchioArm(Arm):
    r"""An arm given by a pinocchio model and a tip frame.

    The task Jacobian is the frame Jacobian of ``tip_frame`` in the ``LOCAL_WORLD_ALIGNED`` frame (origin at the tip,
    axes of the world), restricted to the rows of ``task``: ``"planar"`` = (x, y), ``"position"`` = (x, y, z),
    ``"full"`` = the 6-D twist (linear, angular). ``M`` is pinocchio's ``crba``, ``G`` is
    ``computeGeneralizedGravity`` and ``C(q, qdot) = rnea(q, qdot, 0) - G(q)``; ``Jdot qdot`` is the frame's classical
    acceleration at zero joint acceleration.

    Parameters
    ----------
    model : a ``pinocchio.Model`` whose joints all have one degree of freedom (``nq == nv``).
    tip_frame : name of the frame whose motion is the task.
    task : ``"planar"``, ``"position"`` or ``"full"``.
    gravity : optional gravity vector (3,) [m/s^2] written into ``model.gravity`` (pinocchio's default is
        (0, 0, -9.81); a planar arm in the horizontal plane wants (0, 0, 0) or a gravity along -y).
    """

    def __init__(self, model, tip_frame: str, *, task: str = "position", gravity=None):
        if not isinstance(task, str) or task not in TASK_ROWS:
            raise ValueDomainError(f"task must be one of {sorted(TASK_ROWS)}, got {short_repr(task)}")
        check_instance(model, pin.Model, "model", "a pinocchio.Model")
        check_instance(tip_frame, str, "tip_frame", "a frame name (str)")
        if model.nq != model.nv:
            raise ModelError(
                f"PinocchioArm needs joints with one coordinate per degree of freedom (nq == nv), got nq={model.nq}, "
                f"nv={model.nv}; continuous, spherical and free-flyer joints are not supported"
            )
        if not model.existFrame(tip_frame):
            frames = [f.name for f in model.frames]
            raise ModelError(f"tip frame {tip_frame!r} is not in the model; frames are {frames}")
        self.model = model.copy() if hasattr(model, "copy") else model
        if gravity is not None:
            g = real_array(gravity, "gravity", finite=False, what="a 3-vector [m/s^2]")
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise ValueDomainError(f"gravity must be a finite 3-vector [m/s^2], got {short_repr(gravity)}")
            self.model.gravity = pin.Motion(g, np.zeros(3))
        self.data = self.model.createData()
        self.tip_frame = tip_frame
        self.frame_id = self.model.getFrameId(tip_frame)
        self.task = task
        self.rows = np.array(TASK_ROWS[task])
        self.n_joints = self.model.nv
        self.task_dim = len(self.rows)
        self.joint_names = tuple(self.model.names[1:])

    @classmethod
    def from_urdf(cls, path, tip_frame: str, *, task: str = "position", gravity=None) -> "PinocchioArm":
        """Load a URDF (no meshes needed: capability uses only kinematics and inertias)."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as e:  # pinocchio raises ValueError/RuntimeError with long texts
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ModelError(f"URDF {path.name} does not parse: {first}") from e
        return cls(model, tip_frame, task=task, gravity=gravity)

    def __repr__(self) -> str:
        return f"PinocchioArm({self.model.name!r}, tip_frame={self.tip_frame!r}, task={self.task!r})"

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The model's position limits [rad or m]: ``(lowerPositionLimit, upperPositionLimit)``."""
        lo = np.array(self.model.lowerPositionLimit, dtype=float)
        hi = np.array(self.model.upperPositionLimit, dtype=float)
        return lo, hi

    def _compute(self, q: np.ndarray, qdot: np.ndarray) -> PostureData:
        model, data, fid, rows = self.model, self.data, self.frame_id, self.rows
        N, n = q.shape
        k = self.task_dim
        J = np.empty((N, k, n))
        M = np.empty((N, n, n))
        G = np.empty((N, n))
        C = np.empty((N, n))
        a = np.empty((N, k))
        zero = np.zeros(n)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i in range(N):
            qi, vi = q[i], qdot[i]
            J[i] = pin.computeFrameJacobian(model, data, qi, fid, lwa)[rows]
            M[i] = pin.crba(model, data, qi)
            G[i] = pin.computeGeneralizedGravity(model, data, qi)
            if np.any(vi):
                C[i] = pin.rnea(model, data, qi, vi, zero) - G[i]
                pin.forwardKinematics(model, data, qi, vi, zero)
                acc = pin.getFrameClassicalAcceleration(model, data, fid, lwa)
                a[i] = np.concatenate([acc.linear, acc.angular])[rows]
            else:
                C[i] = 0.0
                a[i] = 0.0
        M = 0.5 * (M + np.swapaxes(M, 1, 2))
        g_task = np.concatenate([np.array(model.gravity.linear), np.zeros(3)])[rows]
        return PostureData(q, qdot, J, M, G, C, a, g_task)

    def _inverse_dynamics(self, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, payload_mass: float | None,
                          wrench: np.ndarray | None) -> np.ndarray:
        r"""Pinocchio's recursive Newton-Euler algorithm per sample, plus the payload's and the tip force's torques.

        .. math::
            \tau = \mathrm{rnea}(q, \dot q, \ddot q) + J^T m_p (a_{tip} - g_{task}) + J^T f

        with ``rnea`` under ``model.gravity`` (set by the constructor) and :math:`a_{tip}` the tip frame's classical
        acceleration (``LOCAL_WORLD_ALIGNED``) at ``(q, qdot, qddot)``, i.e. :math:`J\ddot q + \dot J\dot q`.
        """
        model, data, fid, rows = self.model, self.data, self.frame_id, self.rows
        N, n = q.shape
        tau = np.empty((N, n))
        for i in range(N):
            tau[i] = pin.rnea(model, data, q[i], qdot[i], qddot[i])  # a view of data.tau: copied into tau
        if payload_mass is None and wrench is None:
            return tau
        k = self.task_dim
        J = np.empty((N, k, n))
        acc = np.zeros((N, k))
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i in range(N):
            J[i] = pin.computeFrameJacobian(model, data, q[i], fid, lwa)[rows]
            if payload_mass is not None:
                pin.forwardKinematics(model, data, q[i], qdot[i], qddot[i])
                a = pin.getFrameClassicalAcceleration(model, data, fid, lwa)
                acc[i] = np.concatenate([a.linear, a.angular])[rows]
        g_task = np.concatenate([np.array(model.gravity.linear), np.zeros(3)])[rows]
        return tau + _tip_torques(J, acc, g_task, payload_mass, wrench)

    def forward_kinematics(self, q) -> np.ndarray:
        """Tip position (N, 3) [m] in the world frame."""
        Q, single = as_postures(q, self.n_joints)
        out = np.empty((Q.shape[0], 3))
        for i, qi in enumerate(Q):
            pin.framesForwardKinematics(self.model, self.data, qi)
            out[i] = self.data.oMf[self.frame_id].translation
        return out[0] if single else out
