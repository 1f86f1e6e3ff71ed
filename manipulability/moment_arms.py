r"""Moment-arm models: actuator path lengths ``l(q)`` and the posture-dependent alignment ``A(q)``.

An actuator that pulls with tension ``u`` [N] along a path of length ``l(q)`` [m] does the virtual work
:math:`-u\,\delta l`, so its joint torques are :math:`\tau = -u\,\partial l / \partial q`. For ``m`` actuators

.. math::
    A(q) = -\frac{\partial l}{\partial q}^T \in \mathbb{R}^{n\times m},\qquad \tau = A(q)\,u,\qquad
    v = -\frac{dl}{dt} = A(q)^T \dot q,

the principle of virtual work (e.g. Delp and Loan, "A graphics-based software system to develop and analyze models
of musculoskeletal structures", 1995; Spong, Hutchinson, Vidyasagar, *Robot Modeling and Control*, sec. 4.10). A
positive tension pulls the path shorter; ``A[j, i] > 0`` means actuator ``i`` shortens when joint ``j`` turns
positively. With ``A(q)`` constant this is the paper's alignment matrix (eqs. 10-11).

Models (all batched: postures ``(N, n)`` give ``(N, m)`` lengths and ``(N, n, m)`` moment arms; one posture ``(n,)``
drops the leading axis):

* :class:`ConstantMomentArms`: pulleys of constant radius, today's :class:`~manipulability.actuation.Actuation`;
  :math:`l(q) = l_0 - A^T q`.
* :class:`ViaPointActuators`: each actuator a path of straight segments through points fixed on bodies of the arm
  (origin, via points, insertion); :class:`LineActuators` the special case of one segment. The via points are fixed
  on their bodies: there are no wrapping surfaces (cylinders, spheres) and no conditional via points.
* :class:`MomentArmTable`: ``A(q)`` given at listed postures (measured, or exported from OpenSim); no interpolation
  except, on request, linear interpolation of 1-joint tables.

Bodies. For a :class:`~manipulability.arms.planar.PlanarArm` a body is a link index ``0`` (the base, the world
frame) .. ``n``; a point is ``(x, y)`` [m] in that link's frame, whose origin is the link's proximal joint and whose
x axis runs along the link (the frames of :meth:`PlanarArm.to_urdf` ``link1 .. linkn``; ``base`` = 0). For a
:class:`~manipulability.arms.pinocchio_arm.PinocchioArm` a body is a pinocchio frame name (a URDF link or joint) and
a point is ``(x, y, z)`` [m] in that frame.

Table files
-----------
NPZ (``numpy.savez``, read with ``allow_pickle=False``), keys:

* ``postures``: (N, n) joint angles [rad], required, finite, no two within the lookup tolerance;
* ``moment_arms``: (N, n, m) ``A`` at each posture [m for revolute joints], required, finite;
* ``lengths``: (N, m) actuator path lengths [m], optional, finite;
* ``names``: (m,) actuator names (a unicode array), optional.

CSV (UTF-8, comma-separated, wide: one posture per line). Lines whose first non-blank character is ``#`` are
comments, blank lines are skipped; the first other line is the header:

* ``q1 .. qn``: the joint angles [rad], each once;
* ``A<j>:<name>``: the moment arm of actuator ``<name>`` at joint ``j`` (1-based) [m], one column for every joint
  and every actuator (actuators are ordered by their first column);
* ``l:<name>``: optionally the path length of actuator ``<name>`` [m], for every actuator or none.

For example, two joints and two actuators::

    # biceps and triceps of a 2-joint arm
    q1,q2,A1:biceps,A2:biceps,A1:triceps,A2:triceps,l:biceps,l:triceps
    0.0,0.5,0.03,0.02,-0.03,-0.025,0.31,0.28

Every bad file (missing, not UTF-8, a ragged row, a non-numeric, NaN or infinite cell, a missing, unknown or
repeated column, a wrong shape, a repeated posture) is refused with one line naming the file and the line or key.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ._batch import as_postures, like_postures
from ._csv import checked_path, read_rows, read_text
from ._validate import real_array, real_scalar, short_repr
from .actuation import POSTURE_TOLERANCE, Actuation
from .arms.base import Arm
from .arms.pinocchio_arm import PinocchioArm
from .arms.planar import PlanarArm
from .errors import ArgumentTypeError, ShapeError, SingularPostureError, ValueDomainError

__all__ = [
    "MomentArmModel",
    "ConstantMomentArms",
    "Attachment",
    "ViaPointActuators",
    "LineActuators",
    "MomentArmTable",
    "TABLE_TOLERANCE",
    "MIN_SEGMENT_LENGTH",
]

#: Largest difference [rad] (per joint) at which a posture counts as a posture of a :class:`MomentArmTable`.
TABLE_TOLERANCE = POSTURE_TOLERANCE
#: Shortest segment [m] of a via-point path: below it the segment's direction, and so ``A(q)``, is undefined.
MIN_SEGMENT_LENGTH = 1e-12


def _default_names(names, m: int, where: str = "") -> tuple[str, ...]:
    """``names`` as ``m`` unique non-empty strings (default ``a1 .. am``); ``where`` prefixes the messages."""
    if names is None:
        return tuple(f"a{i + 1}" for i in range(m))
    if isinstance(names, str) or not isinstance(names, Sequence | np.ndarray):
        raise ArgumentTypeError(f"{where}names must be a sequence of {m} actuator names, got {short_repr(names)}")
    out = tuple(names)
    if len(out) != m or not all(isinstance(s, str) and s for s in out):
        raise ShapeError(f"{where}names must be {m} non-empty strings (one per actuator), got {short_repr(names)}")
    if len(set(out)) != m:
        dup = next(s for s in out if out.count(s) > 1)
        raise ValueDomainError(f"{where}actuator names must be unique, got {dup!r} twice")
    return out


def _n_joints(arm) -> int:
    n = getattr(arm, "n_joints", None)
    if not isinstance(arm, Arm) or not isinstance(n, int):
        raise ArgumentTypeError(f"arm must be a manipulability Arm (PlanarArm, PinocchioArm), got {type(arm).__name__}")
    return n


class MomentArmModel(ABC):
    r"""Actuator path lengths ``l(q)`` and moment arms :math:`A(q) = -\partial l/\partial q^T` of ``m`` actuators.

    Subclasses give :meth:`moment_arms` and, where the model knows them, :meth:`length`; :meth:`speed` follows.

    .. math::
        \tau = A(q)\,u,\qquad A(q) = -\frac{\partial l}{\partial q}^T,\qquad -\frac{dl}{dt} = A(q)^T\dot q
    """

    names: tuple[str, ...]

    @property
    def n_actuators(self) -> int:
        """The number of actuators ``m``."""
        return len(self.names)

    @abstractmethod
    def length(self, arm: Arm, q) -> np.ndarray:
        """Actuator path lengths ``l(q)``: (N, m) [m] for postures (N, n), (m,) for one posture (n,)."""

    @abstractmethod
    def moment_arms(self, arm: Arm, q) -> np.ndarray:
        r"""The alignment :math:`A(q) = -\partial l/\partial q^T`: (N, n, m) [m] for postures (N, n), (n, m) for
        one posture (n,)."""

    def speed(self, arm: Arm, q, qdot) -> np.ndarray:
        r"""Actuator shortening speeds :math:`-dl/dt = A(q)^T\dot q`: (N, m) [m/s], (m,) for one posture.

        ``qdot`` [rad/s] has the shape of ``q`` or is one (n,) velocity for every posture.
        """
        n = _n_joints(arm)
        Q, single = as_postures(q, n)
        qd = like_postures(qdot, Q.shape[0], n, "qdot")
        A = np.asarray(self.moment_arms(arm, Q))
        v = np.einsum("kjm,kj->km", A, qd)
        return v[0] if single else v

    def actuation(self, arm: Arm, limits, *, names=None, speed_limits=None, allow_zero: bool = False) -> Actuation:
        r"""The :class:`~manipulability.actuation.Actuation` of these actuators on ``arm``: :math:`\tau = A(q)\,u`
        with :math:`A(q)` from :meth:`moment_arms`, evaluated at whatever postures an analysis is asked about.

        Parameters
        ----------
        arm : the arm the moment arms are evaluated on.
        limits, speed_limits, allow_zero : as for :class:`~manipulability.actuation.Actuation` (forces [N] for
            actuators whose moment arms are in metres).
        names : actuator names (default: the model's names).

        Every evaluation checks that the actuators leave no joint unactuated and names the posture where they do.
        """
        n = _n_joints(arm)
        return Actuation.from_function(_ModelAlignment(self, arm), n, self.n_actuators, limits,
                                       names=self.names if names is None else names, speed_limits=speed_limits,
                                       allow_zero=allow_zero, label=f"{type(self).__name__}.moment_arms")


class _ModelAlignment:
    """``Q -> model.moment_arms(arm, Q)`` (N, n, m): the alignment function of :meth:`MomentArmModel.actuation` (a
    class, not a closure, so that an actuation pickles with its model and arm)."""

    def __init__(self, model: MomentArmModel, arm: Arm):
        self.model, self.arm = model, arm

    def __call__(self, Q: np.ndarray) -> np.ndarray:
        return np.asarray(self.model.moment_arms(self.arm, Q))


class ConstantMomentArms(MomentArmModel):
    r"""Constant moment arms (pulleys of constant radius): the alignment of today's :class:`Actuation`.

    .. math::
        l(q) = l_0 - A^T q,\qquad A(q) = A

    Parameters
    ----------
    alignment : (n, m) the moment arms ``A`` [m] (joint torque = ``A @ u``).
    names : optional actuator names (default ``a1, a2, ...``).
    rest_lengths : optional (m,) lengths ``l_0`` [m] at ``q = 0`` (default 0: only changes of length matter).
    """

    def __init__(self, alignment, names=None, *, rest_lengths=None):
        A = real_array(alignment, "alignment", ndim=2, what="moment arms [m]")
        n, m = A.shape
        if n == 0 or m == 0:
            raise ShapeError(f"alignment must be (n_joints, n_actuators) with both >= 1, got shape {A.shape}")
        l0 = np.zeros(m) if rest_lengths is None else real_array(rest_lengths, "rest_lengths", shape=(m,),
                                                                  what="actuator lengths [m] at q = 0")
        A.setflags(write=False)
        l0.setflags(write=False)
        self.alignment = A
        self.rest_lengths = l0
        self.names = _default_names(names, m)

    @classmethod
    def from_actuation(cls, actuation: Actuation) -> "ConstantMomentArms":
        """The constant model of an :class:`Actuation` (its alignment and actuator names)."""
        if not isinstance(actuation, Actuation):
            raise ArgumentTypeError(f"actuation must be an Actuation, got {type(actuation).__name__}")
        return cls(actuation.alignment, actuation.names)

    def _postures(self, arm: Arm, q) -> tuple[np.ndarray, bool]:
        n = _n_joints(arm)
        if n != self.alignment.shape[0]:
            raise ShapeError(f"alignment has {self.alignment.shape[0]} rows (one per joint) but the arm has {n} "
                             "joints")
        return as_postures(q, n)

    def length(self, arm: Arm, q) -> np.ndarray:
        r""":math:`l(q) = l_0 - A^T q`: (N, m) [m]."""
        Q, single = self._postures(arm, q)
        out = self.rest_lengths[None, :] - Q @ self.alignment
        return out[0] if single else out

    def moment_arms(self, arm: Arm, q) -> np.ndarray:
        r""":math:`A(q) = A` at every posture: (N, n, m) [m] (copies of :attr:`alignment`)."""
        Q, single = self._postures(arm, q)
        out = np.repeat(self.alignment[None], Q.shape[0], axis=0)
        return out[0] if single else out


class Attachment(NamedTuple):
    """A point fixed on a body of the arm: a planar link index (0 = base) or a pinocchio frame name, and its
    coordinates [m] in that body's frame ((x, y) planar, (x, y, z) pinocchio)."""

    body: int | str
    point: tuple[float, ...]


def _attachment(item, where: str) -> Attachment:
    if not isinstance(item, Sequence) or isinstance(item, str) or len(item) != 2:
        raise ShapeError(f"{where} must be a (body, point) pair, got {short_repr(item)}")
    body, point = item
    if isinstance(body, (bool, np.bool_)) or not isinstance(body, (int, np.integer, str)):
        raise ArgumentTypeError(f"{where}: body must be a link index (int) or a frame name (str), got "
                                f"{short_repr(body)}")
    p = real_array(point, f"{where} point", ndim=1, what="coordinates [m] in the body's frame")
    if p.size not in (2, 3):
        raise ShapeError(f"{where}: point must have 2 (planar) or 3 (pinocchio) coordinates [m], got {p.size}")
    return Attachment(body if isinstance(body, str) else int(body), tuple(float(v) for v in p))


class ViaPointActuators(MomentArmModel):
    r"""Actuators along paths of straight segments through points fixed on bodies of the arm.

    Actuator ``i`` runs through points :math:`p_0, \dots, p_K` (origin, via points, insertion), each fixed on a
    body. With :math:`d_k = p_{k+1} - p_k`, :math:`e_k = d_k / |d_k|` and :math:`J_{p}` the point Jacobians

    .. math::
        l(q) = \sum_k |d_k|,\qquad
        \frac{\partial l}{\partial q} = \sum_k e_k^T (J_{p_{k+1}} - J_{p_k}),\qquad
        A(q) = -\frac{\partial l}{\partial q}^T .

    Via points are fixed on their bodies: no wrapping surfaces and no conditional via points, so ``l`` is smooth
    wherever no segment has zero length (refused below :data:`MIN_SEGMENT_LENGTH`).

    Parameters
    ----------
    paths : a sequence of ``m`` paths, each a sequence of at least two ``(body, point)`` pairs (see
        :class:`Attachment` and the module docstring for bodies and coordinates).
    names : optional actuator names (default ``a1, a2, ...``).
    """

    def __init__(self, paths, names=None):
        if isinstance(paths, str) or not isinstance(paths, Sequence) or len(paths) == 0:
            raise ShapeError(f"paths must be a non-empty sequence of actuator paths, got {short_repr(paths)}")
        built: list[tuple[Attachment, ...]] = []
        for i, path in enumerate(paths):
            if isinstance(path, str) or not isinstance(path, Sequence) or len(path) < 2:
                raise ShapeError(f"path of actuator {i + 1} must hold at least 2 (body, point) pairs (origin and "
                                 f"insertion), got {short_repr(path)}")
            built.append(tuple(_attachment(a, f"actuator {i + 1}, point {k + 1}") for k, a in enumerate(path)))
        self.paths = tuple(built)
        self.names = _default_names(names, len(built))

    # -- kinematics of the attachment points --------------------------------------------------------------------

    def _unique_points(self) -> tuple[list[Attachment], list[list[int]]]:
        points: list[Attachment] = []
        index: dict[Attachment, int] = {}
        paths = []
        for path in self.paths:
            idx = []
            for a in path:
                if a not in index:
                    index[a] = len(points)
                    points.append(a)
                idx.append(index[a])
            paths.append(idx)
        return points, paths

    def _label(self, att: Attachment) -> str:
        for i, path in enumerate(self.paths):
            for k, a in enumerate(path):
                if a == att:
                    return f"actuator {self.names[i]!r}, point {k + 1}"
        return "a point"  # pragma: no cover - every point comes from a path

    def _kinematics(self, arm: Arm, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[list[int]]]:
        """Positions (N, P, d) [m] and point Jacobians (N, P, d, n) of the unique points, and each path's indices."""
        points, paths = self._unique_points()
        if isinstance(arm, PlanarArm):
            x, J = self._planar(arm, Q, points)
        elif isinstance(arm, PinocchioArm):
            x, J = self._pinocchio(arm, Q, points)
        else:
            raise ArgumentTypeError(f"arm must be a PlanarArm or a PinocchioArm for attachment points, got "
                                    f"{type(arm).__name__}")
        return x, J, paths

    def _planar(self, arm: PlanarArm, Q: np.ndarray, points: list[Attachment]):
        r"""Point ``p`` on link ``b``: :math:`x = o_b + R(\phi_b) p`; column ``j`` of its Jacobian is
        :math:`\hat z \times (x - o_j)` for ``j <= b`` (joint ``j`` sits at the origin :math:`o_j` of link ``j``)."""
        n, N = arm.n_joints, Q.shape[0]
        phi = np.cumsum(Q, axis=1)
        c, s = np.cos(phi), np.sin(phi)
        ends = np.cumsum(np.stack([c, s], axis=2) * arm.lengths[None, :, None], axis=1)  # (N, n, 2)
        origins = np.concatenate([np.zeros((N, 1, 2)), ends[:, :-1]], axis=1)  # origin of link j+1 at [:, j]
        x = np.empty((N, len(points), 2))
        J = np.zeros((N, len(points), 2, n))
        for k, att in enumerate(points):
            b = att.body
            if not isinstance(b, int) or not 0 <= b <= n:
                raise ValueDomainError(f"{self._label(att)}: body must be a link index 0 (base) .. {n} of the planar "
                                       f"arm, got {short_repr(b)}")
            if len(att.point) != 2:
                raise ShapeError(f"{self._label(att)}: a planar arm's point has 2 coordinates (x, y) [m] in link "
                                 f"{b}'s frame, got {len(att.point)}")
            px, py = att.point
            if b == 0:
                x[:, k] = (px, py)
                continue
            cb, sb = c[:, b - 1], s[:, b - 1]
            x[:, k, 0] = origins[:, b - 1, 0] + cb * px - sb * py
            x[:, k, 1] = origins[:, b - 1, 1] + sb * px + cb * py
            r = x[:, k, None, :] - origins[:, :b, :]  # (N, b, 2): from each moving joint to the point
            J[:, k, 0, :b] = -r[..., 1]
            J[:, k, 1, :b] = r[..., 0]
        return x, J

    def _pinocchio(self, arm: PinocchioArm, Q: np.ndarray, points: list[Attachment]):
        r"""Point ``p`` in frame ``f``: :math:`x = o_f + R_f p`, :math:`J_x = J_v - [R_f p]_\times J_\omega` with
        :math:`(J_v; J_\omega)` the frame Jacobian in ``LOCAL_WORLD_ALIGNED`` (pinocchio's ``getFrameJacobian``)."""
        import pinocchio as pin  # the arm object's own library (PinocchioArm imports it)

        model, data = arm.model, arm.data
        frames: dict[str, int] = {}
        for att in points:
            if not isinstance(att.body, str) or not model.existFrame(att.body):
                raise ValueDomainError(f"{self._label(att)}: body must be a frame of the model, got "
                                       f"{short_repr(att.body)}; frames are {[f.name for f in model.frames]}")
            if len(att.point) != 3:
                raise ShapeError(f"{self._label(att)}: a pinocchio arm's point has 3 coordinates (x, y, z) [m] in "
                                 f"frame {att.body!r}, got {len(att.point)}")
            frames[att.body] = model.getFrameId(att.body)
        N, n = Q.shape
        P = np.array([att.point for att in points])  # (P, 3)
        x = np.empty((N, len(points), 3))
        J = np.empty((N, len(points), 3, n))
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i in range(N):
            pin.computeJointJacobians(model, data, Q[i])  # also the forward kinematics
            pin.updateFramePlacements(model, data)
            cache: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
            for name, fid in frames.items():
                oMf = data.oMf[fid]
                cache[name] = (np.array(oMf.translation), np.array(oMf.rotation),
                               np.array(pin.getFrameJacobian(model, data, fid, lwa)))
            for k, att in enumerate(points):
                o, R, Jf = cache[str(att.body)]
                r = R @ P[k]
                x[i, k] = o + r
                skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
                J[i, k] = Jf[:3] - skew @ Jf[3:]
        return x, J

    # -- lengths and moment arms ------------------------------------------------------------------------------

    def _segments(self, arm: Arm, q, with_jacobian: bool):
        n = _n_joints(arm)
        Q, single = as_postures(q, n)
        x, Jp, paths = self._kinematics(arm, Q)
        N = Q.shape[0]
        l = np.zeros((N, len(paths)))
        dl = np.zeros((N, n, len(paths)))
        for i, idx in enumerate(paths):
            for k, (a, b) in enumerate(zip(idx[:-1], idx[1:])):
                d = x[:, b] - x[:, a]  # (N, d)
                norm = np.linalg.norm(d, axis=1)
                if with_jacobian and np.any(norm < MIN_SEGMENT_LENGTH):
                    t = int(np.argmax(norm < MIN_SEGMENT_LENGTH))
                    raise SingularPostureError(
                        f"actuator {self.names[i]!r}: segment {k + 1} (points {k + 1} and {k + 2}) has length "
                        f"{norm[t]:.3g} m < {MIN_SEGMENT_LENGTH:g} m at posture {t} (q = {Q[t].tolist()} rad): its "
                        "direction, and so the moment arm, is undefined")
                l[:, i] += norm
                if with_jacobian:
                    e = d / norm[:, None]
                    dl[:, :, i] += np.einsum("kd,kdj->kj", e, Jp[:, b] - Jp[:, a])
        return l, dl, single

    def length(self, arm: Arm, q) -> np.ndarray:
        r""":math:`l(q) = \sum_k |p_{k+1}(q) - p_k(q)|`: (N, m) [m]."""
        l, _, single = self._segments(arm, q, with_jacobian=False)
        return l[0] if single else l

    def moment_arms(self, arm: Arm, q) -> np.ndarray:
        r""":math:`A(q) = -\sum_k (J_{p_{k+1}} - J_{p_k})^T e_k`: (N, n, m) [m] (analytic)."""
        _, dl, single = self._segments(arm, q, with_jacobian=True)
        A = -dl
        return A[0] if single else A


class LineActuators(ViaPointActuators):
    r"""Straight-line actuators, each between a point on one body and a point on another.

    .. math::
        l = |p_2 - p_1|,\qquad A(q) = -(J_{p_2} - J_{p_1})^T e,\qquad e = (p_2 - p_1)/l

    Parameters
    ----------
    attachments : a sequence of ``m`` pairs ``((origin_body, origin_point), (insertion_body, insertion_point))``.
    names : optional actuator names (default ``a1, a2, ...``).
    """

    def __init__(self, attachments, names=None):
        if isinstance(attachments, str) or not isinstance(attachments, Sequence):
            raise ShapeError(f"attachments must be a sequence of (origin, insertion) pairs, got "
                             f"{short_repr(attachments)}")
        for i, pair in enumerate(attachments):
            if isinstance(pair, str) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise ShapeError(f"attachments of actuator {i + 1} must be an (origin, insertion) pair of "
                                 f"(body, point), got {short_repr(pair)}")
        super().__init__(attachments, names)


# -- tables --------------------------------------------------------------------------------------------------------

#: Largest table file read [bytes].
MAX_TABLE_BYTES = 200_000_000


class MomentArmTable(MomentArmModel):
    r"""Moment arms given at listed postures (measured, or exported from a musculoskeletal model).

    At a posture of the table (every joint within ``tolerance`` [rad]) :math:`A(q)` is the table's entry; other
    postures are refused, naming them: the table is not interpolated, except that a 1-joint table with
    ``interpolate=True`` is interpolated linearly between its postures (and refuses postures outside their range).
    File formats: see the module docstring.

    Parameters
    ----------
    postures : (N, n) joint angles [rad], finite, no two within ``tolerance``.
    moment_arms : (N, n, m) ``A`` at each posture [m for revolute joints].
    lengths : optional (N, m) actuator path lengths [m] (else :meth:`length` is refused).
    names : optional actuator names (default ``a1, a2, ...``).
    tolerance : the lookup tolerance [rad] (default :data:`TABLE_TOLERANCE`).
    interpolate : interpolate linearly (1-joint tables only).
    source : where the table came from, for messages (a file name).
    """

    def __init__(self, postures, moment_arms, *, lengths=None, names=None, tolerance: float = TABLE_TOLERANCE,
                 interpolate: bool = False, source: str = "moment-arm table"):
        self.source = str(source)
        q = real_array(postures, f"{self.source}: postures", ndim=2, what="joint angles [rad]")
        A = real_array(moment_arms, f"{self.source}: moment_arms", ndim=3, what="moment arms [m]")
        N, n = q.shape
        if N == 0 or n == 0:
            raise ShapeError(f"{self.source}: postures must be (N, n) with N, n >= 1, got shape {q.shape}")
        if A.shape[:2] != (N, n) or A.shape[2] == 0:
            raise ShapeError(f"{self.source}: moment_arms must have shape ({N}, {n}, m) (one (n, m) matrix per "
                             f"posture, m >= 1), got {A.shape}")
        m = A.shape[2]
        if lengths is not None:
            lengths = real_array(lengths, f"{self.source}: lengths", shape=(N, m), what="actuator lengths [m]")
            lengths.setflags(write=False)
        tolerance = real_scalar(tolerance, "tolerance", nonnegative=True, what="a lookup tolerance [rad]")
        if interpolate is not False and interpolate is not True:
            raise ArgumentTypeError(f"interpolate must be True or False, got {short_repr(interpolate)}")
        if interpolate and n != 1:
            raise ValueDomainError(f"{self.source}: interpolate=True is for 1-joint tables only, this one has {n} "
                                   "joints (no interpolation in several joints)")
        _check_distinct(q, tolerance, self.source)
        for arr in (q, A):
            arr.setflags(write=False)
        self.postures = q
        self.table = A
        self.lengths = lengths
        self.names = _default_names(names, m, f"{self.source}: ")
        self.tolerance = float(tolerance)
        self.interpolate = bool(interpolate)

    @property
    def n_joints(self) -> int:
        """The number of joints ``n`` of the table's postures."""
        return int(self.postures.shape[1])

    def _rows(self, arm: Arm, q) -> tuple[np.ndarray, np.ndarray, bool]:
        n = _n_joints(arm)
        if n != self.n_joints:
            raise ShapeError(f"{self.source} has postures of {self.n_joints} joints but the arm has {n}")
        Q, single = as_postures(q, n)
        rows = np.empty(Q.shape[0], dtype=int)
        for i, qi in enumerate(Q):
            dev = np.max(np.abs(self.postures - qi), axis=1)
            k = int(np.argmin(dev))
            if dev[k] > self.tolerance:
                raise ValueDomainError(
                    f"posture {i} (q = {qi.tolist()} rad) is not in {self.source} (nearest differs by {dev[k]:.3g} "
                    f"rad > {self.tolerance:g} rad); the table is not interpolated")
            rows[i] = k
        return Q, rows, single

    def _interp(self, Q: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Linear interpolation of ``values`` (N_table, ...) at the 1-joint postures ``Q`` (N, 1)."""
        grid = self.postures[:, 0]
        order = np.argsort(grid)
        grid, vals = grid[order], values[order].reshape(len(grid), -1)
        x = Q[:, 0]
        outside = (x < grid[0] - self.tolerance) | (x > grid[-1] + self.tolerance)
        if np.any(outside):
            i = int(np.argmax(outside))
            raise ValueDomainError(f"posture {i} (q = {x[i]:g} rad) is outside the range [{grid[0]:g}, "
                                   f"{grid[-1]:g}] rad of {self.source} (no extrapolation)")
        x = np.clip(x, grid[0], grid[-1])
        out = np.stack([np.interp(x, grid, vals[:, c]) for c in range(vals.shape[1])], axis=1)
        return out.reshape((len(x),) + values.shape[1:])

    def moment_arms(self, arm: Arm, q) -> np.ndarray:
        r"""The table's :math:`A(q)` at postures of the table: (N, n, m) [m]; other postures are refused."""
        if self.interpolate:
            Q, single = as_postures(q, self._n_for(arm))
            A = self._interp(Q, self.table)
        else:
            _, rows, single = self._rows(arm, q)
            A = self.table[rows].copy()
        return A[0] if single else A

    def length(self, arm: Arm, q) -> np.ndarray:
        r"""The table's lengths ``l(q)`` at postures of the table: (N, m) [m]; refused if the table has none."""
        if self.lengths is None:
            raise ValueDomainError(f"{self.source} has no actuator lengths (NPZ key 'lengths', CSV columns "
                                   "'l:<name>')")
        if self.interpolate:
            Q, single = as_postures(q, self._n_for(arm))
            l = self._interp(Q, self.lengths)
        else:
            _, rows, single = self._rows(arm, q)
            l = self.lengths[rows].copy()
        return l[0] if single else l

    def _n_for(self, arm: Arm) -> int:
        n = _n_joints(arm)
        if n != self.n_joints:
            raise ShapeError(f"{self.source} has postures of {self.n_joints} joints but the arm has {n}")
        return n

    # -- files ----------------------------------------------------------------------------------------------------

    @classmethod
    def from_npz(cls, path, **options) -> "MomentArmTable":
        """Read a table from an NPZ file (keys in the module docstring); ``options`` go to the constructor."""
        p = _table_path(path)
        try:
            with np.load(p, allow_pickle=False) as z:
                content = {k: z[k] for k in z.files}
        except ValueError as e:
            first = (str(e).strip().splitlines() or [type(e).__name__])[0]
            raise ValueDomainError(f"{p}: not a plain NPZ file of numeric arrays ({first})") from None
        except (OSError, EOFError) as e:
            raise ValueDomainError(f"{p}: not a readable NPZ file ({type(e).__name__})") from None
        known = {"postures", "moment_arms", "lengths", "names"}
        unknown = sorted(set(content) - known)
        if unknown:
            raise ValueDomainError(f"{p}: unknown key {unknown[0]!r}; keys are {sorted(known)}")
        for key in ("postures", "moment_arms"):
            if key not in content:
                raise ShapeError(f"{p}: missing key {key!r} (required: 'postures' (N, n) [rad], 'moment_arms' "
                                 "(N, n, m) [m])")
        names = content.get("names")
        if names is not None:
            if names.dtype.kind != "U" or names.ndim != 1:
                raise ShapeError(f"{p}: key 'names' must be a 1-D array of strings (one per actuator), got "
                                 f"dtype {names.dtype} shape {names.shape}")
            names = [str(s) for s in names]
        return cls(content["postures"], content["moment_arms"], lengths=content.get("lengths"), names=names,
                   source=str(p), **options)

    def save_npz(self, path) -> None:
        """Write the table to an NPZ file that :meth:`from_npz` reads back (keys in the module docstring)."""
        arrays = {"postures": np.asarray(self.postures), "moment_arms": np.asarray(self.table),
                  "names": np.array(self.names, dtype=str)}
        if self.lengths is not None:
            arrays["lengths"] = np.asarray(self.lengths)
        with open(Path(path), "wb") as f:
            np.savez(f, **arrays)  # type: ignore[arg-type]

    @classmethod
    def from_csv(cls, path, **options) -> "MomentArmTable":
        """Read a table from a wide CSV file (format in the module docstring); ``options`` go to the constructor."""
        p = _table_path(path)
        header, header_line, rows = _read_csv(p)
        q_cols, a_cols, l_cols, names = _csv_columns(p, header_line, header)
        data = np.array(rows)
        q = data[:, q_cols]
        A = np.stack([data[:, a_cols[:, i]] for i in range(len(names))], axis=2)
        lengths = data[:, l_cols] if l_cols is not None else None
        return cls(q, A, lengths=lengths, names=names, source=str(p), **options)

    def save_csv(self, path) -> None:
        """Write the table as a wide CSV file that :meth:`from_csv` reads back (full ``repr`` precision)."""
        n, m = self.n_joints, self.n_actuators
        header = [f"q{j + 1}" for j in range(n)]
        header += [f"A{j + 1}:{name}" for name in self.names for j in range(n)]
        if self.lengths is not None:
            header += [f"l:{name}" for name in self.names]
        lines = ["# moment-arm table: q [rad], A [m], l [m]", ",".join(header)]
        for k in range(self.postures.shape[0]):
            vals = list(self.postures[k]) + [self.table[k, j, i] for i in range(m) for j in range(n)]
            if self.lengths is not None:
                vals += list(self.lengths[k])
            lines.append(",".join(repr(float(v)) for v in vals))
        Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def _check_distinct(q: np.ndarray, tolerance: float, source: str) -> None:
    """Refuse two postures within ``tolerance`` on every joint (compared inside windows of the first joint)."""
    order = np.argsort(q[:, 0], kind="stable")
    qs = q[order]
    ends = np.searchsorted(qs[:, 0], qs[:, 0] + tolerance, side="right")
    for a in np.flatnonzero(ends > np.arange(len(qs)) + 1):
        close = np.max(np.abs(qs[a + 1:ends[a]] - qs[a]), axis=1) <= tolerance
        if np.any(close):
            i, j = sorted((int(order[a]), int(order[a + 1 + int(np.argmax(close))])))
            raise ValueDomainError(f"{source}: postures {i} and {j} are the same posture (within {tolerance:g} "
                                   f"rad): {q[i].tolist()} rad")


def _table_path(path) -> Path:
    p = checked_path(path, "moment-arm table file")
    if p.stat().st_size > MAX_TABLE_BYTES:
        raise ValueDomainError(f"moment-arm table file {p} is larger than the limit of {MAX_TABLE_BYTES} bytes")
    return p


def _read_csv(p: Path) -> tuple[list[str], int, list[list[float]]]:
    header, header_line, rows, _ = read_rows(
        p, read_text(p, "moment-arm table file", MAX_TABLE_BYTES), what="moment-arm table file",
        expected="expected q1 .. qn, A<j>:<name>, optionally l:<name>", row_word="postures",
        cell=lambda lineno, column, cell: _table_cell(p, lineno, column, cell))
    return header, header_line, rows


def _table_cell(p: Path, lineno: int, column: str, cell: str) -> float:
    try:
        v = float(cell)
    except ValueError:
        raise ValueDomainError(f"{p}, line {lineno}: column {column!r} must be a number, got "
                               f"{short_repr(cell)}") from None
    if not np.isfinite(v):
        raise ValueDomainError(f"{p}, line {lineno}: column {column!r} must be finite, got {cell}")
    return v


def _classify(where: str, header: list[str]):
    """Header column name -> index maps for q<j>, A<j>:<name>, l:<name>, and the actuator names in order."""
    seen: set[str] = set()
    q_of: dict[int, int] = {}
    a_of: dict[tuple[int, str], int] = {}
    l_of: dict[str, int] = {}
    names: list[str] = []
    for c, col in enumerate(header):
        if col in seen:
            raise ValueDomainError(f"{where}: column {col!r} appears twice")
        seen.add(col)
        kind, _, name = col.partition(":")
        if not name and kind[:1] == "q" and kind[1:].isdigit() and int(kind[1:]) >= 1:
            q_of[int(kind[1:])] = c
        elif name and kind[:1] == "A" and kind[1:].isdigit() and int(kind[1:]) >= 1:
            a_of[(int(kind[1:]), name)] = c
            if name not in names:
                names.append(name)
        elif name and kind == "l":
            l_of[name] = c
        else:
            raise ValueDomainError(f"{where}: unknown column {col!r} (expected q<j>, A<j>:<actuator>, l:<actuator>)")
    return q_of, a_of, l_of, names


def _csv_columns(p: Path, line: int, header: list[str]):
    """Column indices of q (n,), A (n, m) and l (m,) or None, and the actuator names, from the header."""
    where = f"{p}, line {line}"
    q_of, a_of, l_of, names = _classify(where, header)
    n = len(q_of)
    if n == 0 or sorted(q_of) != list(range(1, n + 1)):
        missing = next((j for j in range(1, max(q_of, default=0) + 2) if j not in q_of), 1)
        raise ValueDomainError(f"{where}: missing column 'q{missing}' (joint angles q1 .. qn [rad], each once)")
    if not names:
        raise ValueDomainError(f"{where}: no moment-arm columns (expected A<j>:<actuator> for j = 1 .. {n})")
    extra = sorted(j for j, _ in a_of if j > n)
    if extra:
        raise ValueDomainError(f"{where}: a moment-arm column for joint {extra[0]} but the table has joints q1 .. "
                               f"q{n} only")
    for name in names:
        for j in range(1, n + 1):
            if (j, name) not in a_of:
                raise ValueDomainError(f"{where}: missing column 'A{j}:{name}' (every actuator needs a moment arm at "
                                       f"every joint q1 .. q{n})")
    if l_of:
        unknown = sorted(set(l_of) - set(names))
        if unknown:
            raise ValueDomainError(f"{where}: length column 'l:{unknown[0]}' names no actuator of the A columns")
        missing_l = [nm for nm in names if nm not in l_of]
        if missing_l:
            raise ValueDomainError(f"{where}: missing column 'l:{missing_l[0]}' (lengths for every actuator or none)")
    q_cols = [q_of[j] for j in range(1, n + 1)]
    a_cols = np.array([[a_of[(j, name)] for name in names] for j in range(1, n + 1)])
    l_cols = [l_of[name] for name in names] if l_of else None
    return q_cols, a_cols, l_cols, names
