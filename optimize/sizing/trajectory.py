r"""Joint-space trajectories for actuator sizing: samples ``(q, qdot, qddot)``, generated or read from a CSV file.

A :class:`Trajectory` holds ``T`` samples of an ``n``-joint arm; the required joint torques along it are
``arm.inverse_dynamics(traj.q, traj.qdot, traj.qddot, ...)``. :func:`minimum_jerk` generates one through joint or
tip waypoints; :func:`read_trajectory_csv` reads one (the format is described there) and
:func:`write_trajectory_csv` writes that format.

Errors are :class:`~manipulability.errors.ShapeError` and :class:`~manipulability.errors.ValueDomainError`, one line
naming the argument (or the file and line) and the units.
"""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from manipulability._csv import checked_path, read_rows, read_text
from manipulability._validate import MAX_ABS_ANGLE, MAX_ABS_RATE, check_bool, real_array, short_repr
from manipulability.arms.base import Arm
from manipulability.arms.planar import PlanarArm
from manipulability.errors import ArgumentTypeError, ShapeError, ValueDomainError
from manipulability.ik import solve_ik, task_position

__all__ = ["Trajectory", "minimum_jerk", "read_trajectory_csv", "write_trajectory_csv", "MAX_TRAJECTORY_SAMPLES",
           "MAX_CSV_BYTES", "IK_TOLERANCE", "UnreachedWaypoints", "planar_branches"]

#: Most samples one trajectory may hold (generated or read).
MAX_TRAJECTORY_SAMPLES = 1_000_000
#: Largest trajectory CSV file read [bytes] (64 MiB: about 100,000 samples of a 9-joint arm at full precision).
MAX_CSV_BYTES = 64 * 2**20
#: Tip error [m] within which :func:`minimum_jerk` accepts an inverse-kinematics solution of a tip waypoint.
IK_TOLERANCE = 1e-9
#: Inverse-kinematics iterations per waypoint and start (warm start, then ``q0``).
IK_MAX_ITERATIONS = 500

#: Shifts [rad] of the start from which a waypoint the warm start and the start miss is tried again within the joint
#: limits (clipped to them), for an arm that is not a two-link planar one (whose two branches are tried instead).
_RESTARTS = tuple(np.array(v) for v in ([0.9, -1.3, 1.1, -0.7, 0.8, -1.2, 1.0], [-1.1, 1.4, -0.9, 1.2, -1.0, 0.7, -0.8],
                                        [2.0, 0.8, -1.6, 0.5, -2.1, 1.3, 0.6]))
#: Slack [rad] (1e-9 deg, as the study's check of postures against the joint limits) within which a posture counts as
#: within its limits.
_LIMIT_SLACK = float(np.deg2rad(1e-9))


class UnreachedWaypoints(ValueDomainError):
    """Tip waypoints that inverse kinematics does not reach within the joint limits; ``unmet`` holds ``(waypoint
    index, tip error [m])`` of each, in order."""

    def __init__(self, message: str, unmet: tuple[tuple[int, float], ...]):
        super().__init__(message)
        self.unmet = unmet

    def __reduce__(self):
        return type(self), (str(self), self.unmet)


_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_NON_FINITE = re.compile(r"[+-]?(nan|inf|infinity)", re.IGNORECASE)


@dataclass(frozen=True, eq=False)
class Trajectory:
    r"""Samples of a joint-space motion: positions, velocities and accelerations at ``T`` instants.

    Attributes
    ----------
    q : (T, n) joint positions [rad].
    qdot : (T, n) joint velocities [rad/s].
    qddot : (T, n) joint accelerations [rad/s^2].
    times : (T,) sample times [s], strictly increasing, or ``None`` (samples of equal weight, times unknown).

    The arrays are copied and made read-only; a bad shape or a non-finite value is refused naming the field and the
    sample.
    """

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    times: np.ndarray | None = None

    def __post_init__(self):
        q = _field(self.q, "q", "joint positions [rad]", None, MAX_ABS_ANGLE)
        T, n = q.shape
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "qdot", _field(self.qdot, "qdot", "joint velocities [rad/s]", (T, n), MAX_ABS_RATE))
        object.__setattr__(self, "qddot", _field(self.qddot, "qddot", "joint accelerations [rad/s^2]", (T, n),
                                                 MAX_ABS_RATE))
        if self.times is not None:
            t = real_array(self.times, "times", finite=False, what="sample times [s]")
            if t.shape != (T,):
                raise ShapeError(f"times must have shape ({T},) (one time [s] per sample), got {t.shape}")
            if not np.all(np.isfinite(t)):
                i = int(np.argmax(~np.isfinite(t)))
                raise ValueDomainError(f"times must be finite [s], got {t[i]} at sample {i}")
            steps = np.diff(t)
            if np.any(steps <= 0):
                i = int(np.argmax(steps <= 0)) + 1
                raise ValueDomainError(f"times must increase strictly [s], got {t[i]:g} s at sample {i} after "
                                       f"{t[i - 1]:g} s")
            t = np.array(t)
            t.setflags(write=False)
            object.__setattr__(self, "times", t)

    @property
    def n_samples(self) -> int:
        """Number of samples ``T``."""
        return self.q.shape[0]

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return self.q.shape[1]

    @property
    def duration(self) -> float | None:
        """``times[-1] - times[0]`` [s], or ``None`` without times."""
        return None if self.times is None else float(self.times[-1] - self.times[0])

    def weights(self) -> np.ndarray:
        r"""Weights (T,) of the samples in a root mean square over the trajectory, summing to 1.

        Equal weights :math:`w_t = 1/T` without times; with times the trapezoid rule normalised by the duration,

        .. math::
            w_0 = \frac{t_1 - t_0}{2 (t_{T-1} - t_0)},\quad w_t = \frac{t_{t+1} - t_{t-1}}{2 (t_{T-1} - t_0)},\quad
            w_{T-1} = \frac{t_{T-1} - t_{T-2}}{2 (t_{T-1} - t_0)},

        so that :math:`\sum_t w_t u_t^2` is the time average of :math:`u^2` for ``u`` linear between samples' squares
        (one sample: weight 1).

        Returns
        -------
        numpy.ndarray
            (T,) non-negative weights summing to 1.
        """
        T = self.n_samples
        if self.times is None or T == 1:
            return np.full(T, 1.0 / T)
        h = np.diff(self.times)
        w = np.zeros(T)
        w[:-1] += 0.5 * h
        w[1:] += 0.5 * h
        return w / w.sum()


def _field(value, name: str, what: str, shape: tuple[int, int] | None, bound: float) -> np.ndarray:
    """A (T, n) finite float array within ``+-bound``, read-only."""
    arr = real_array(value, name, finite=False, what=what)
    if shape is None:
        if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
            raise ShapeError(f"{name} must be a (T, n) array of {what} with T >= 1 samples and n >= 1 joints, got "
                             f"shape {arr.shape}")
        if arr.shape[0] > MAX_TRAJECTORY_SAMPLES:
            raise ValueDomainError(f"{name} has {arr.shape[0]} samples, more than the limit of "
                                   f"{MAX_TRAJECTORY_SAMPLES}")
    elif arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape} (T samples of {shape[1]} {what}, as q), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        i, j = (int(v) for v in np.argwhere(~np.isfinite(arr))[0])
        raise ValueDomainError(f"{name} must be finite {what}, got {arr[i, j]} at sample {i}, joint {j + 1}")
    if np.any(np.abs(arr) > bound):
        i, j = (int(v) for v in np.argwhere(np.abs(arr) > bound)[0])
        raise ValueDomainError(f"{name} must be within +-{bound:g} ({what}, the representable range), got "
                               f"{arr[i, j]:g} at sample {i}, joint {j + 1}")
    out = np.array(arr)
    out.setflags(write=False)
    return out


# --- minimum jerk -------------------------------------------------------------------------------------------------


def _quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The minimum-jerk blend ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` and its first two derivatives in ``tau``."""
    s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def minimum_jerk(waypoints, durations, *, samples: int = 50, arm: Arm | None = None, task_space: bool = False,
                 q0=None, limits=None, path: str = "joint") -> Trajectory:
    r"""A trajectory of quintic minimum-jerk segments between waypoints, at rest at every waypoint.

    Segment ``s`` goes from posture :math:`q_s` to :math:`q_{s+1}` in :math:`D_s` seconds,

    .. math::
        q(t) = q_s + (q_{s+1} - q_s)\,(10\tau^3 - 15\tau^4 + 6\tau^5),\qquad \tau = (t - t_s)/D_s \in [0, 1],

    the minimum-jerk profile of Flash and Hogan (1985), with zero velocity and acceleration at both ends; ``qdot`` and
    ``qddot`` are its exact derivatives. Between two waypoints the path is a straight line in joint space.

    With ``task_space=True`` the waypoints are tip positions [m]: each is first solved by damped least-squares inverse
    kinematics (:func:`manipulability.ik.solve_ik`, tip error within :data:`IK_TOLERANCE`), warm-started from the
    previous waypoint's posture (the first from ``q0``) and restarted once from ``q0`` if that fails, every step
    clipped to the joint limits (``limits``, default the arm's), so that each posture solved lies within them. Without
    ``q0``, when the default start leads to a posture beyond ``limits`` (given tighter than the arm's) or misses a
    waypoint, the IK is solved again from the middle of ``limits``; a waypoint still missed is tried from each
    elbow branch of a two-link planar arm (:func:`planar_branches`, those within the limits) or from a few shifted
    starts within the limits. A waypoint the IK cannot reach within the limits is refused naming it and the tip
    error [m] (:class:`UnreachedWaypoints`). The path then passes through the tip waypoints; between them it is
    straight in joint space (not in the task space), so within box limits everywhere.

    With ``path="straight"`` (task space only) the tip itself moves on the straight line between waypoints with the
    minimum-jerk profile, :math:`x(t) = x_s + (x_{s+1} - x_s)\,s(\tau)` (the hand path of Flash and Hogan's
    reaching model): each sample's posture is solved by the inverse kinematics warm-started from the previous
    sample's (:func:`straight_path`), and :math:`\dot q = J^+\dot x`, :math:`\ddot q = J^+(\ddot x - \dot J\dot
    q)`. A line that passes a singularity or leaves the joint limits is refused, naming the segment and time.

    Parameters
    ----------
    waypoints : (W, n) joint positions [rad], or with ``task_space`` (W, k) tip positions [m] (``k = arm.task_dim``);
        W >= 2.
    durations : (W - 1,) segment durations [s], or one duration [s] for every segment; positive.
    samples : sample intervals per segment (>= 1): segment ``s`` is sampled at ``samples + 1`` equally spaced times,
        both waypoints included, and consecutive segments share their waypoint's sample, so the trajectory has
        ``T = samples (W - 1) + 1`` samples.
    arm : the arm (needed with ``task_space``; otherwise only checks the number of joints).
    task_space : whether the waypoints are tip positions.
    q0 : (n,) initial guess [rad] of the first tip waypoint's IK, within ``limits`` (default: the middle of each
        bounded joint range of the arm, 0 for unbounded joints, plus 0.1 rad, off the symmetric singularities);
        ignored in joint space.
    limits : ``(lower, upper)``, each (n,) [rad], the joint limits within which the tip waypoints' IK solves (default:
        the arm's ``joint_limits``; e.g. a study's planar joint ranges); intersected with the arm's. Ignored in joint
        space.
    path : ``"joint"`` (straight in joint angles between the waypoints' postures) or ``"straight"`` (straight tip
        path; task space only).

    Returns
    -------
    Trajectory
        with ``times`` (T,) [s] from 0.
    """
    task_space = check_bool(task_space, "task_space")
    if isinstance(samples, (bool, np.bool_)) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueDomainError(f"samples must be a positive integer (sample intervals per segment), got "
                               f"{short_repr(samples)}")
    if arm is not None and not isinstance(arm, Arm):
        raise ArgumentTypeError(f"arm must be an Arm (a PlanarArm or PinocchioArm), got {type(arm).__name__}")
    what = "tip positions [m]" if task_space else "joint positions [rad]"
    P = real_array(waypoints, "waypoints", what=what)
    if P.ndim != 2 or P.shape[0] < 2 or P.shape[1] < 1:
        raise ShapeError(f"waypoints must be a (W, {'k' if task_space else 'n'}) array of {what} with W >= 2, got "
                         f"shape {P.shape}")
    W = P.shape[0]
    D = _durations(durations, W)
    T = samples * (W - 1) + 1
    if T > MAX_TRAJECTORY_SAMPLES:
        raise ValueDomainError(f"samples={samples} over {W - 1} segments gives {T} samples, more than the limit of "
                               f"{MAX_TRAJECTORY_SAMPLES}")
    if path not in ("joint", "straight"):
        raise ValueDomainError(f"path must be 'joint' or 'straight', got {short_repr(path)}")
    if path == "straight" and not task_space:
        raise ValueDomainError("path='straight' needs task_space=True (a straight tip path between tip waypoints)")
    if task_space:
        if arm is None:
            raise ValueDomainError("task_space=True needs arm (the arm whose tip the waypoints [m] are)")
        Q = _solve_waypoints(arm, P, q0, limits)
        if path == "straight":
            return straight_path(arm, P, Q, D, samples, _joint_range(arm, limits))
    else:
        if arm is not None and P.shape[1] != arm.n_joints:
            raise ShapeError(f"waypoints must have {arm.n_joints} columns (joint positions [rad], one per joint of "
                             f"the arm), got {P.shape[1]}")
        if np.any(np.abs(P) > MAX_ABS_ANGLE):
            raise ValueDomainError(f"waypoints must be joint positions within +-{MAX_ABS_ANGLE:g} rad, got "
                                   f"{np.max(np.abs(P)):g}")
        Q = P
    tau = np.arange(samples) / samples  # the start of each segment's samples; its end is the next segment's start
    s, ds, dds = _quintic(tau)
    delta = np.diff(Q, axis=0)  # (W-1, n)
    q = Q[:-1, None, :] + delta[:, None, :] * s[None, :, None]
    qd = delta[:, None, :] * (ds[None, :, None] / D[:, None, None])
    qdd = delta[:, None, :] * (dds[None, :, None] / D[:, None, None] ** 2)
    starts = np.concatenate([[0.0], np.cumsum(D)])
    t = starts[:-1, None] + tau[None, :] * D[:, None]
    n = Q.shape[1]
    return Trajectory(
        np.vstack([q.reshape(-1, n), Q[-1:]]),
        np.vstack([qd.reshape(-1, n), np.zeros((1, n))]),
        np.vstack([qdd.reshape(-1, n), np.zeros((1, n))]),
        np.concatenate([t.ravel(), starts[-1:]]),
    )


#: A straight tip path's inverse kinematics: its largest joint step [rad] along the line, the most steps between two
#: samples, and the largest condition number of J along it (beyond, a singularity: the joint speeds of a straight
#: tip path grow without bound there).
STRAIGHT_SUBSTEP = 0.05
STRAIGHT_MAX_SUBSTEPS = 400
STRAIGHT_MAX_CONDITION = 1e4


def straight_path(arm: Arm, X: np.ndarray, Q: np.ndarray, D: np.ndarray, samples: int,
                  limits: tuple[np.ndarray, np.ndarray]) -> Trajectory:
    r"""The trajectory whose tip moves on the straight lines between tip waypoints ``X`` (W, k) [m] with the
    minimum-jerk profile in ``D`` (W - 1,) [s] per segment, ``samples`` intervals each: from the first waypoint's
    posture ``Q[0]`` [rad] (``Q`` (W, n) the waypoints' postures), the inverse kinematics follows the line within
    ``limits`` in steps of at most :data:`STRAIGHT_SUBSTEP` rad (the linear prediction :math:`J^+\Delta x`), each
    warm-started from the one before, so the path keeps the first waypoint's branch whatever the sampling, and

    .. math::
        \dot q = J^+ \dot x,\qquad
        \ddot q = rac{d\dot q}{dt} = J^+ (\ddot x - \dot J \dot q) + (I - J^+ J)\,\dot J^T (J J^T)^{-1} \dot x

    (the minimum-norm joint motion of a redundant arm; the last term, its null-space part, vanishes for a square
    J; :math:`\dot J` by a central difference along :math:`\dot q`). Refused in one line, naming the segment and the
    time, where a step is not reached within the joint limits, lands off its prediction (a change of branch), needs
    more than :data:`STRAIGHT_MAX_SUBSTEPS` steps, or :math:`J` is worse conditioned than
    :data:`STRAIGHT_MAX_CONDITION` (a singularity, where the joint speeds of a straight tip path grow without
    bound)."""
    lo, hi = limits
    tau = np.arange(samples + 1) / samples
    s, ds, dds = _quintic(tau)
    qs, xd, xdd, ts = [Q[:1]], [np.zeros((1, X.shape[1]))], [np.zeros((1, X.shape[1]))], [np.zeros(1)]
    start, q = 0.0, Q[0].copy()
    for seg in range(X.shape[0] - 1):  # each segment from the last sample's posture (a waypoint's, on its branch)
        delta = X[seg + 1] - X[seg]
        for j in range(1, samples + 1):
            t = start + tau[j] * D[seg]
            q = _follow_line(arm, q, X[seg] + delta * s[j - 1], X[seg] + delta * s[j], (lo, hi),
                             f"the straight tip path from waypoint {seg} to {seg + 1} at t = {t:.4g} s")
            qs.append(q[None])
            xd.append((delta * ds[j] / D[seg])[None])
            xdd.append((delta * dds[j] / D[seg] ** 2)[None])
            ts.append(np.array([t]))
        start += D[seg]
    q_all, xd_all, xdd_all, t_all = (np.vstack(qs), np.vstack(xd), np.vstack(xdd), np.concatenate(ts))
    J = arm.jacobian(q_all)
    cond = np.linalg.cond(J)
    if np.any(~(cond <= STRAIGHT_MAX_CONDITION)):
        i = int(np.argmax(~(cond <= STRAIGHT_MAX_CONDITION)))
        raise ValueDomainError(f"the straight tip path passes near a singularity at t = {t_all[i]:.4g} s (condition "
                               f"number of J {cond[i]:.3g}): its joint speeds grow without bound there; move the "
                               "waypoints, or use path: joint")
    pinv = np.linalg.pinv(J)
    qdot = np.einsum("tnk,tk->tn", pinv, xd_all)
    qddot = np.einsum("tnk,tk->tn", pinv, xdd_all - arm.posture_data(q_all, qdot).jdot_qdot)
    if J.shape[2] > J.shape[1]:  # the null-space part of d/dt (J^+ x'): q'' is then the derivative of q'
        h = 1e-6 / np.maximum(np.max(np.abs(qdot), axis=1, keepdims=True), 1.0)
        Jdot = (arm.jacobian(q_all + h * qdot) - arm.jacobian(q_all - h * qdot)) / (2 * h[:, :, None])
        null = np.eye(J.shape[2])[None] - pinv @ J
        w = np.linalg.solve(J @ np.swapaxes(J, 1, 2), xd_all[:, :, None])[:, :, 0]
        qddot = qddot + np.einsum("tnm,tm->tn", null, np.einsum("tkm,tk->tm", Jdot, w))
    return Trajectory(q_all, qdot, qddot, t_all)


def _follow_line(arm: Arm, q: np.ndarray, x0: np.ndarray, x1: np.ndarray, limits, where: str) -> np.ndarray:
    """The posture [rad] at tip ``x1`` reached from posture ``q`` at ``x0`` along the line between them by the
    inverse kinematics in steps of at most :data:`STRAIGHT_SUBSTEP` rad each (see :func:`straight_path`)."""
    predicted = np.linalg.pinv(arm.jacobian(q[None])[0]) @ (x1 - x0)
    steps = int(np.ceil(np.max(np.abs(predicted)) / STRAIGHT_SUBSTEP)) if np.any(predicted) else 1
    if not 1 <= steps <= STRAIGHT_MAX_SUBSTEPS:
        raise ValueDomainError(f"{where} needs joint steps of {np.max(np.abs(predicted)):.3g} rad for a tip step of "
                               f"{np.linalg.norm(x1 - x0):.3g} m (near a singularity); move the waypoints, or use "
                               "path: joint")
    for k in range(1, steps + 1):
        x = x0 + (x1 - x0) * (k / steps)
        guess = q + np.linalg.pinv(arm.jacobian(q[None])[0]) @ (x - task_position(arm, q[None])[0])
        res = solve_ik(arm, x, q, tolerance=IK_TOLERANCE, max_iterations=IK_MAX_ITERATIONS, limits=limits)
        off = float(np.max(np.abs(res.q - guess)))
        if not res.converged or off > max(4 * STRAIGHT_SUBSTEP, 2 * float(np.max(np.abs(guess - q)))):
            why = (f"is not reached within the joint limits (tip error {res.error:.3g} m)" if not res.converged
                   else f"lands {off:.3g} rad off the posture the line predicts (a joint limit or a change of branch)")
            raise ValueDomainError(f"{where} {why}; add waypoints around it, or use path: joint")
        q = res.q
    return q


def _joint_range(arm: Arm, limits) -> tuple[np.ndarray, np.ndarray]:
    """The arm's joint limits [rad], intersected with ``limits`` (a pair (lower, upper) of (n,) [rad]) where given;
    a one-line error for a pair of the wrong form or a range it leaves empty."""
    lo, hi = (np.array(v, dtype=float) for v in arm.joint_limits)
    if limits is None:
        return lo, hi
    n = arm.n_joints
    if not isinstance(limits, (tuple, list)) or len(limits) != 2:
        raise ShapeError(f"limits must be a pair (lower, upper) of (n,) joint positions [rad], got "
                         f"{short_repr(limits)}")
    lo = np.maximum(lo, real_array(limits[0], "limits[0]", shape=(n,), finite=False, what="lower joint limits [rad]"))
    hi = np.minimum(hi, real_array(limits[1], "limits[1]", shape=(n,), finite=False, what="upper joint limits [rad]"))
    if np.any(np.isnan(lo) | np.isnan(hi)) or np.any(lo > hi):
        j = int(np.argmax(np.isnan(lo) | np.isnan(hi) | (lo > hi)))
        raise ValueDomainError(f"limits must have lower <= upper [rad] within the arm's joint limits: joint "
                               f"{arm.joint_names[j]} has [{lo[j]:g}, {hi[j]:g}] rad")
    return lo, hi


def _durations(durations, W: int) -> np.ndarray:
    """Segment durations (W - 1,) [s], positive and finite."""
    arr = real_array(durations, "durations", finite=False, what="segment durations [s]")
    if arr.ndim == 0:
        arr = np.full(W - 1, float(arr))
    if arr.shape != (W - 1,):
        raise ShapeError(f"durations must have shape ({W - 1},) (one duration [s] per segment between {W} waypoints) "
                         f"or be one number, got {arr.shape}")
    bad = ~np.isfinite(arr) | (arr <= 0)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueDomainError(f"durations must be positive finite times [s], got {arr[i]} for segment {i} "
                               f"(waypoint {i} to {i + 1})")
    return arr


def _solve_waypoints(arm: Arm, X: np.ndarray, q0, limits=None) -> np.ndarray:
    """Postures (W, n) [rad] within the joint limits whose tips are the waypoints ``X`` (W, k) [m], by inverse
    kinematics (see :func:`minimum_jerk`)."""
    if getattr(arm, "task", "planar") == "full":
        raise ValueDomainError("task-space waypoints need a translational task (arm.task 'planar' or 'position'), "
                               "got 'full'")
    k, n = arm.task_dim, arm.n_joints
    if X.shape[1] != k:
        raise ShapeError(f"waypoints must have {k} columns (tip positions [m] in the arm's {k}-D task) with "
                         f"task_space=True, got {X.shape[1]}")
    arm_lo, arm_hi = (np.array(v, dtype=float) for v in arm.joint_limits)
    lo, hi = _joint_range(arm, limits)
    if q0 is not None:
        start = real_array(q0, "q0", shape=(n,), what="joint positions [rad]")
        if np.any(start < lo) or np.any(start > hi):
            j = int(np.argmax((start < lo) | (start > hi)))
            raise ValueDomainError(f"q0 must be within the joint limits: joint {arm.joint_names[j]} is at "
                                   f"{start[j]:g} rad, limits [{lo[j]:g}, {hi[j]:g}] rad")
        out, unmet = _ik_path(arm, X, start, lo, hi, restarts=True)
    else:
        # from the start within the arm's own limits first, as always: a path within ``limits`` keeps its postures
        out, unmet = _ik_path(arm, X, _default_start(arm_lo, arm_hi), arm_lo, arm_hi, restarts=False)
        if unmet or np.any(out < lo - _LIMIT_SLACK) or np.any(out > hi + _LIMIT_SLACK):
            out, unmet = _ik_path(arm, X, _default_start(lo, hi), lo, hi, restarts=True)
    if unmet:
        shown = [f"{w} {np.round(X[w], 6).tolist()} m (tip error {e:.3g} m)" for w, e in unmet]
        many = len(unmet) > 1
        raise UnreachedWaypoints(f"waypoint{'s' if many else ''} {'; '.join(shown)} {'are' if many else 'is'} not "
                                 f"reached by inverse kinematics within the joint limits (tolerance "
                                 f"{IK_TOLERANCE:g} m); {'they' if many else 'it'} may be out of reach or reached "
                                 "only beyond the joint limits", tuple(unmet))
    return out


def _default_start(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The middle of each bounded joint range (0 for unbounded joints) plus 0.1 rad, clipped to the limits [rad]."""
    bounded = np.isfinite(lo) & np.isfinite(hi)
    start = np.zeros(lo.size)
    start[bounded] = 0.5 * (lo[bounded] + hi[bounded])
    return np.clip(start + 0.1, lo, hi)


def _ik_path(arm: Arm, X: np.ndarray, start: np.ndarray, lo: np.ndarray, hi: np.ndarray, *,
             restarts: bool) -> tuple[np.ndarray, list[tuple[int, float]]]:
    """Each waypoint's posture (W, n) [rad] within ``[lo, hi]``, warm-started from the previous one (the first from
    ``start``), restarted from ``start``, then (with ``restarts``) from :func:`_restarts`; and ``(index, tip error
    [m])`` of each waypoint missed."""
    out = np.empty((X.shape[0], arm.n_joints))
    guess = start
    unmet = []  # every waypoint not reached, not only the first
    for w, x in enumerate(X):
        res = solve_ik(arm, x, guess, tolerance=IK_TOLERANCE, max_iterations=IK_MAX_ITERATIONS, limits=(lo, hi))
        if not res.converged and w > 0:
            retry = solve_ik(arm, x, start, tolerance=IK_TOLERANCE, max_iterations=IK_MAX_ITERATIONS,
                             limits=(lo, hi))
            res = retry if retry.error < res.error else res
        for seed in _restarts(arm, x, start, guess, lo, hi) if restarts and not res.converged else ():
            alt = solve_ik(arm, x, seed, tolerance=IK_TOLERANCE, max_iterations=IK_MAX_ITERATIONS, limits=(lo, hi))
            res = alt if alt.error < res.error else res
            if res.converged:
                break
        if not res.converged:
            unmet.append((w, float(res.error)))
            continue
        out[w] = res.q
        guess = res.q
    return out, unmet


def _restarts(arm: Arm, x: np.ndarray, start: np.ndarray, guess: np.ndarray, lo: np.ndarray,
              hi: np.ndarray) -> list[np.ndarray]:
    """Further starts [rad] within ``[lo, hi]`` for waypoint ``x``: a two-link planar arm's elbow branches within the
    limits (nearest ``guess`` first), else ``start`` shifted by :data:`_RESTARTS` and clipped."""
    if isinstance(arm, PlanarArm) and arm.n_joints == 2:
        within = [q for q in planar_branches(arm, x, lo, hi) if q is not None]
        return sorted(within, key=lambda q: float(np.linalg.norm(q - guess)))
    n = arm.n_joints
    return [np.clip(start + np.resize(shift, n), lo, hi) for shift in _RESTARTS]


def planar_branches(arm: PlanarArm, x, lo=None, hi=None) -> list[np.ndarray | None]:
    r"""The two postures [rad] of a two-link planar arm whose tip is at ``x`` (2,) [m]: elbow angle
    :math:`q_2 = \pm\arccos c_2`, positive first, with

    .. math::
        c_2 = \frac{x^2 + y^2 - l_1^2 - l_2^2}{2 l_1 l_2},\qquad
        q_1 = \operatorname{atan2}(y, x) - \operatorname{atan2}(l_2 \sin q_2,\ l_1 + l_2 \cos q_2)

    (the law of cosines), each angle moved by a multiple of :math:`2\pi` into ``[lo, hi]`` [rad] when given (the
    one nearest the principal angle); a branch no such multiple puts within the limits is ``None``. An ``x`` out
    of reach (:math:`|c_2| > 1`) has none: ``[]``.
    """
    lengths = np.asarray(arm.lengths, dtype=float)
    if lengths.size != 2:
        raise ShapeError(f"planar_branches needs a two-link planar arm, got {lengths.size} links")
    l1, l2 = (float(v) for v in lengths)
    px, py = (float(v) for v in np.asarray(x, dtype=float)[:2])
    c2 = (px * px + py * py - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if abs(c2) > 1.0 + 1e-12:
        return []
    c2 = min(1.0, max(-1.0, c2))
    out: list[np.ndarray | None] = []
    for sign in (1.0, -1.0):
        q2 = sign * float(np.arccos(c2))
        q1 = float(np.arctan2(py, px) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
        q = np.array([q1, q2])
        out.append(q if lo is None or hi is None else
                   _wrapped_into(q, np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)))
    return out


def _wrapped_into(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """``q`` [rad] with each angle moved by the multiple of 2 pi nearest 0 that puts it within ``[lo, hi]``; None
    when none does."""
    out = np.array(q, dtype=float)
    for j, v in enumerate(out):
        fits = [v + 2.0 * np.pi * m for m in sorted(range(-3, 4), key=abs)
                if lo[j] - _LIMIT_SLACK <= v + 2.0 * np.pi * m <= hi[j] + _LIMIT_SLACK]
        if not fits:
            return None
        out[j] = min(max(fits[0], lo[j]), hi[j])
    return out


# --- CSV ----------------------------------------------------------------------------------------------------------


def _columns(n: int) -> list[str]:
    return ([f"q{j}" for j in range(1, n + 1)] + [f"qdot{j}" for j in range(1, n + 1)]
            + [f"qddot{j}" for j in range(1, n + 1)])


def read_trajectory_csv(path, n_joints: int) -> Trajectory:
    r"""Read a trajectory from a CSV file (nothing is written).

    Format (UTF-8 text, comma-separated, one sample per line):

    * lines whose first non-blank character is ``#`` are comments; blank lines are skipped;
    * the first other line is the header, required: the column names ``q1 .. qn`` (positions [rad]),
      ``qdot1 .. qdotn`` (velocities [rad/s]), ``qddot1 .. qddotn`` (accelerations [rad/s^2]), each exactly once, in
      any order, and optionally ``t`` (time [s]); no other names;
    * every following line holds one number per column (decimal or exponent notation; NaN, inf and other text are
      refused); ``t``, where given, must increase strictly.

    For example, for a 2-joint arm::

        # pick and place, 2 joints
        t,q1,q2,qdot1,qdot2,qddot1,qddot2
        0.0,0.1,0.2,0,0,0,0
        0.01,0.1001,0.2,0.02,0,4.0,0

    Parameters
    ----------
    path : the CSV file (at most :data:`MAX_CSV_BYTES`, at most :data:`MAX_TRAJECTORY_SAMPLES` samples).
    n_joints : the arm's number of joints ``n``.

    Returns
    -------
    Trajectory
        with ``times`` when the file has a ``t`` column, else ``None``.

    Raises
    ------
    ValueDomainError, ShapeError
        one line naming the file and the line number (a non-numeric, NaN or infinite cell, a ragged row, a missing,
        unknown or repeated column, a time that does not increase), or the file (missing, too large, not UTF-8, no
        samples).
    """
    if isinstance(n_joints, (bool, np.bool_)) or not isinstance(n_joints, (int, np.integer)) or n_joints < 1:
        raise ValueDomainError(f"n_joints must be a positive integer (the arm's number of joints), got "
                               f"{short_repr(n_joints)}")
    n = int(n_joints)
    p = checked_path(path, "trajectory file")
    expected = _columns(n)
    _, index, rows, lines = _parse(p, read_text(p, "trajectory file", MAX_CSV_BYTES), expected)
    data = np.array(rows)
    times = None
    if "t" in index:
        times = data[:, index["t"]]
        steps = np.diff(times)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            raise ValueDomainError(f"{p}, line {lines[i]}: t must increase strictly, got {times[i]:g} s after "
                                   f"{times[i - 1]:g} s on line {lines[i - 1]}")
    cols = [index[c] for c in expected]
    q, qd, qdd = (data[:, cols[j * n:(j + 1) * n]] for j in range(3))
    for arr, name, bound in ((q, "q", MAX_ABS_ANGLE), (qd, "qdot", MAX_ABS_RATE), (qdd, "qddot", MAX_ABS_RATE)):
        bad = np.abs(arr) > bound
        if np.any(bad):
            i, j = (int(v) for v in np.argwhere(bad)[0])
            raise ValueDomainError(f"{p}, line {lines[i]}: {name}{j + 1} = {arr[i, j]:g} is beyond +-{bound:g} "
                                   "(the representable range)")
    return Trajectory(q, qd, qdd, times)


def _parse(p: Path, text: str, expected: list[str]) -> tuple[int, dict[str, int], list[list[float]], list[int]]:
    """The header's line number, column name -> index, the numeric rows and the line number of each row."""
    index: dict[str, int] = {}

    def header(lineno: int, cells: list[str]) -> None:
        index.update(_header(p, lineno, cells, expected))

    _, header_line, rows, lines = read_rows(
        p, text, what="trajectory file", expected=f"expected the columns {_shown(expected)}, and optionally t",
        row_word="samples", cell=lambda lineno, column, cell: _cell(p, lineno, column, cell), on_header=header,
        max_rows=MAX_TRAJECTORY_SAMPLES)
    return header_line, index, rows, lines


def _shown(names: list[str]) -> str:
    return ",".join(names) if len(names) <= 9 else ",".join(names[:3]) + ",...," + names[-1]


def _header(p: Path, lineno: int, cells: list[str], expected: list[str]) -> dict[str, int]:
    """Column name -> index, checked against the expected names."""
    index: dict[str, int] = {}
    allowed = set(expected) | {"t"}
    for c, name in enumerate(cells):
        if name not in allowed:
            hint = " (a header line is required before the samples)" if _NUMBER.fullmatch(name) else ""
            raise ShapeError(f"{p}, line {lineno}: unknown column {short_repr(name, 40)}{hint}; expected t (optional) "
                             f"and {_shown(expected)}")
        if name in index:
            raise ShapeError(f"{p}, line {lineno}: column {name} appears twice (columns {index[name] + 1} and "
                             f"{c + 1})")
        index[name] = c
    missing = [name for name in expected if name not in index]
    if missing:
        raise ShapeError(f"{p}, line {lineno}: missing column {missing[0]}" + (f" (and {len(missing) - 1} more)"
                                                                            if len(missing) > 1 else "")
                         + f"; expected t (optional) and {_shown(expected)}")
    return index


def _cell(p: Path, lineno: int, column: str, cell: str) -> float:
    unit = {"t": "s", "q": "rad", "qdot": "rad/s", "qddot": "rad/s^2"}[column.rstrip("0123456789")]
    if _NUMBER.fullmatch(cell):
        x = float(cell)
        if np.isfinite(x):
            return x
        raise ValueDomainError(f"{p}, line {lineno}, column {column}: {cell[:20]} overflows a float (expected a finite "
                               f"number [{unit}])")
    if _NON_FINITE.fullmatch(cell):
        raise ValueDomainError(f"{p}, line {lineno}, column {column}: {cell} is not finite (expected a finite number "
                               f"[{unit}])")
    raise ValueDomainError(f"{p}, line {lineno}, column {column}: {short_repr(cell, 40)} is not a number "
                           f"(expected a finite number [{unit}])")


def write_trajectory_csv(path, trajectory: Trajectory, *, overwrite: bool = False) -> Path:
    """Write a trajectory in the format :func:`read_trajectory_csv` reads (shortest round-trip float text, so the
    values read back are exact), atomically (a temporary file in the same folder, then renamed).

    Parameters
    ----------
    path : the file to write.
    trajectory : the trajectory.
    overwrite : replace an existing file (default: refuse).

    Returns
    -------
    pathlib.Path
        the file written.
    """
    if not isinstance(trajectory, Trajectory):
        raise ArgumentTypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    overwrite = check_bool(overwrite, "overwrite")
    p = Path(path)
    if p.exists() and not overwrite:
        raise ValueDomainError(f"{p} exists; pass overwrite=True to replace it")
    n = trajectory.n_joints
    names = (["t"] if trajectory.times is not None else []) + _columns(n)
    parts = [trajectory.q, trajectory.qdot, trajectory.qddot]
    if trajectory.times is not None:
        parts.insert(0, trajectory.times[:, None])
    data = np.hstack(parts)
    lines = [f"# actdesign trajectory: {trajectory.n_samples} samples, {n} joints; t [s], q [rad], qdot [rad/s], "
             "qddot [rad/s^2]", ",".join(names)]
    lines += [",".join(repr(float(x)) for x in row) for row in data]
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write("\n".join(lines) + "\n")
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p

