r"""Inverse kinematics of the tip position: damped least squares on the arm's task Jacobian.

Used by the study's task-point posture sets and by task-space trajectories (minimum-jerk paths through tip
waypoints); it needs a translational task (a planar arm, or a :class:`~manipulability.arms.PinocchioArm` with task
``"planar"`` or ``"position"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arms.base import Arm

__all__ = ["IKResult", "solve_ik", "task_position"]


@dataclass(frozen=True)
class IKResult:
    """Result of :func:`solve_ik` for one target: the posture [rad], its tip error [m] and iterations used."""

    q: np.ndarray
    error: float
    iterations: int
    converged: bool


def task_position(arm: Arm, q: np.ndarray) -> np.ndarray:
    r"""Tip position [m] in the task's translational rows, shape (N, k) (one posture ``(n,)`` gives ``(1, k)``).

    .. math::
        x(q) = \mathrm{FK}(q)_{1..k}

    Parameters
    ----------
    arm : the arm; ``k = arm.task_dim``.
    q : (N, n) or (n,) postures [rad].
    """
    x = np.atleast_2d(arm.forward_kinematics(q))
    k = arm.task_dim
    return x[:, :k]


def solve_ik(arm: Arm, target, q0, *, tolerance: float = 1e-6, max_iterations: int = 200,
             damping: float = 1e-2, limits=None) -> IKResult:
    r"""Damped least-squares inverse kinematics on the arm's task Jacobian (pinocchio's frame Jacobian for URDF arms).

    .. math::
        \Delta q = J^T (J J^T + \lambda^2 I)^{-1} (x^* - x(q)),\qquad q \leftarrow \mathrm{clip}(q + \Delta q)

    (Wampler's damped least squares / Levenberg-Marquardt), with the step clipped to the joint limits.

    Parameters
    ----------
    arm : an arm with a translational task (``planar`` or ``position``).
    target : (k,) tip position [m].
    q0 : (n,) initial posture [rad].
    tolerance : stop when the tip error is below this [m].
    max_iterations : iteration cap.
    damping : :math:`\lambda`.
    limits : optional ``(lower, upper)`` [rad] to clip to.

    Returns
    -------
    IKResult
        the last posture, its tip error [m], the iterations used and whether the error is within ``tolerance``.
    """
    x_star = np.asarray(target, dtype=float)
    q = np.array(q0, dtype=float)
    lo, hi = limits if limits is not None else (np.full(q.size, -np.inf), np.full(q.size, np.inf))
    lam2 = damping**2
    err = np.inf
    for it in range(1, max_iterations + 1):
        e = x_star - task_position(arm, q)[0]
        err = float(np.linalg.norm(e))
        if err <= tolerance:
            return IKResult(q, err, it - 1, True)
        J = arm.jacobian(q)
        dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(J.shape[0]), e)
        if not np.all(np.isfinite(dq)):
            return IKResult(q, err, it, False)
        # limit the step for robustness far from the solution
        step = np.linalg.norm(dq)
        if step > 0.5:
            dq *= 0.5 / step
        q = np.clip(q + dq, lo, hi)
    e = x_star - task_position(arm, q)[0]
    err = float(np.linalg.norm(e))
    return IKResult(q, err, max_iterations, err <= tolerance)
