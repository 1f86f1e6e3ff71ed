r"""What a design must be able to do: required task sets at postures and required trajectories.

A :class:`TaskSetRequirement` asks that the exact capability set of a measure (the MFE force set, the DME or IME
acceleration / payload-force set, the velocity set) contain the convex hull of required vertices at every posture; a
set is convex, so containing the vertices is containing their hull. A :class:`TrajectoryRequirement` asks that the
actuators realise the joint torques of a motion (inverse dynamics with payload and tip wrench) within their peak
limits, optionally within a continuous (RMS) rating and their speed limits.

Each requirement splits what it asks of the actuators into a **fixed** part (the arm's own weight, the velocity bias
terms) and a **demand** (the required vertices; a trajectory's torque beyond the arm's own weight: inertia, payload
and wrench). Prices and margins scale the demand and hold the fixed part (:mod:`optimize.sizing.api`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import ConvexHull

from manipulability._validate import check_bool, real_array, real_scalar
from manipulability.errors import ShapeError, ValueDomainError
from manipulability.vocabulary import MEASURES, OUTPUT_UNITS, check_choice

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = ["TaskSetRequirement", "TrajectoryRequirement", "box_vertices", "ball_vertices", "hull_inradius",
           "requirement_unit"]


def hull_inradius(vertices) -> float:
    """The radius of the largest ball about 0 inside the convex hull of ``vertices`` (K, k), 0 where the hull does
    not hold 0 inside: what meeting the vertices guarantees in every direction (the two ends for k = 1)."""
    v = real_array(vertices, "vertices", ndim=2)
    if v.shape[1] == 1:
        return float(max(0.0, min(-v.min(), v.max())))
    if np.linalg.matrix_rank(v - v.mean(axis=0)) < v.shape[1]:
        return 0.0
    return float(max(0.0, -ConvexHull(v).equations[:, -1].max()))


def requirement_unit(measure: str) -> str:
    """The unit of a task set's vertices (the measure's translational output: N, m/s^2 or m/s)."""
    return OUTPUT_UNITS[measure][0]


@dataclass(frozen=True, eq=False)
class TaskSetRequirement:
    r"""The exact set of ``measure`` must contain the convex hull of ``vertices`` at every posture.

    Parameters
    ----------
    measure : ``"MFE"`` (tip forces [N] exerted on the environment while the arm holds its own weight and the
        payload's: joint torque :math:`\tau = J^T f + G(q) - m_p J^T g`), ``"DME"`` (tip accelerations [m/s^2]:
        :math:`\ddot x = J M^{-1}\tau + \ddot x_{bias}`), ``"IME"`` (forces on a held payload [N], ``payload_mass``
        required) or ``"velocity"`` (tip velocities [m/s]: some :math:`\dot q` with :math:`J\dot q = v` and actuator
        speeds :math:`|A^T\dot q| \le V`; sizes the speed limits).
    postures : (N, n) joint angles [rad], or one posture (n,).
    vertices : (K, k) the required set's vertices in the task rows (:func:`box_vertices`, :func:`ball_vertices`).
    payload_mass : a payload [kg] held at the tip (MFE: its weight; IME: required, the mass of eq. 17).
    qdot : (N, n) or (n,) joint velocities [rad/s] for the DME / IME bias terms (default at rest).
    name : what the report calls it (default ``"task set <i> (<measure>)"``).
    """

    measure: str
    postures: np.ndarray
    vertices: np.ndarray
    payload_mass: float | None = None
    qdot: np.ndarray | None = None
    name: str | None = None

    def __init__(self, measure, postures, vertices, *, payload_mass=None, qdot=None, name=None):
        measure = check_choice(measure, MEASURES, "measure")
        q = real_array(postures, "postures", what="joint angles [rad]")
        q = q[None, :] if q.ndim == 1 else q
        if q.ndim != 2 or q.shape[0] == 0:
            raise ShapeError(f"postures must be an (N, n) array of joint angles [rad] with N >= 1, got shape "
                             f"{np.shape(postures)}")
        v = real_array(vertices, "vertices", what=f"required {measure} vertices [{requirement_unit(measure)}]")
        v = v[None, :] if v.ndim == 1 else v
        if v.ndim != 2 or v.shape[0] == 0:
            raise ShapeError(f"vertices must be a (K, k) array of required {measure} vertices "
                             f"[{requirement_unit(measure)}] with K >= 1, got shape {np.shape(vertices)}")
        mp = None if payload_mass is None else real_scalar(payload_mass, "payload_mass", nonnegative=True,
                                                           what="a payload mass [kg]")
        if measure == "IME" and not mp:
            raise ValueDomainError("an IME task set needs a positive payload_mass [kg] (the payload whose forces "
                                   "are required)")
        if measure == "velocity" and mp:
            raise ValueDomainError("payload_mass does not apply to a velocity task set (speeds do not depend on "
                                   "loads); leave it out")
        qd = None
        if qdot is not None:
            qd = real_array(qdot, "qdot", what="joint velocities [rad/s]")
            qd = np.broadcast_to(qd, q.shape).copy() if qd.shape in ((q.shape[1],), q.shape) else qd
            if qd.shape != q.shape:
                raise ShapeError(f"qdot must have shape {q.shape} or ({q.shape[1]},), like the postures, got "
                                 f"{np.shape(qdot)}")
            if measure in ("MFE", "velocity") and np.any(qd):
                raise ValueDomainError(f"qdot applies to the DME and IME bias terms only, not to a {measure} task "
                                       "set")
        for nm, val in (("measure", measure), ("postures", q), ("vertices", v), ("payload_mass", mp),
                        ("qdot", qd), ("name", None if name is None else str(name))):
            object.__setattr__(self, nm, val)

    @property
    def unit(self) -> str:
        """The unit of the vertices."""
        return requirement_unit(self.measure)


@dataclass(frozen=True, eq=False)
class TrajectoryRequirement:
    r"""The actuators must realise a motion's joint torques at every sample.

    .. math::
        \tau(t) = M\ddot q + C(q, \dot q) + G(q) + J^T m_p(J\ddot q + \dot J\dot q - g) + J^T w,\qquad
        A u(t) = \tau(t),\ u(t) \in \text{box}(L)

    (:meth:`~manipulability.arms.base.Arm.inverse_dynamics`), and where asked
    :math:`\mathrm{RMS}_t\, u_i \le \rho_i L_i` and :math:`|a_i^T\dot q(t)| \le V_i`.

    Parameters
    ----------
    q, qdot, qddot : (T, n) joint angles [rad], velocities [rad/s] and accelerations [rad/s^2].
    payload_mass : a payload [kg] rigidly held at the tip.
    wrench : (k,) or (T, k) force [N] the tip exerts on the environment.
    rms_ratio : continuous rating :math:`\rho` as a fraction of the peak limit, a scalar or one per actuator, in
        (0, 1]; ``None``: no RMS limit.
    speed : also require (and size) the actuator speeds :math:`|a_i^T\dot q|` [rad/s].
    times : (T,) sample times [s], increasing; the RMS then weighs samples by the trapezoid rule (equal weights
        without times).
    name : what the report calls it (default ``"trajectory <i>"``).
    """

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    payload_mass: float | None = None
    wrench: np.ndarray | None = None
    rms_ratio: np.ndarray | float | None = None
    speed: bool = False
    times: np.ndarray | None = None
    name: str | None = None

    def __init__(self, q, qdot, qddot, *, payload_mass=None, wrench=None, rms_ratio=None, speed=False, times=None,
                 name=None):
        Q = real_array(q, "q", ndim=2, what="joint angles [rad]")
        if Q.shape[0] == 0:
            raise ShapeError("q must hold at least one sample: a (T, n) array of joint angles [rad] with T >= 1")
        Qd = real_array(qdot, "qdot", shape=Q.shape, what="joint velocities [rad/s]")
        Qdd = real_array(qddot, "qddot", shape=Q.shape, what="joint accelerations [rad/s^2]")
        mp = None if payload_mass is None else real_scalar(payload_mass, "payload_mass", nonnegative=True,
                                                           what="a payload mass [kg]")
        w = None if wrench is None else real_array(wrench, "wrench", what="tip forces [N]")
        if w is not None and (w.ndim not in (1, 2) or (w.ndim == 2 and w.shape[0] != Q.shape[0])):
            raise ShapeError(f"wrench must be (k,) or ({Q.shape[0]}, k) tip forces [N], got shape {w.shape}")
        rho = None
        if rms_ratio is not None:
            rho = real_array(rms_ratio, "rms_ratio", what="RMS-to-peak ratios")
            if rho.ndim > 1 or np.any(rho <= 0) or np.any(rho > 1):
                raise ValueDomainError(f"rms_ratio must be in (0, 1] (the continuous rating as a fraction of the "
                                       f"peak limit), a scalar or one per actuator, got {rms_ratio!r}")
        t = None
        if times is not None:
            t = real_array(times, "times", shape=(Q.shape[0],), what="sample times [s]")
            step = np.diff(t)
            if np.any(step <= 0):
                i = int(np.argmax(step <= 0)) + 1
                raise ValueDomainError(f"times must increase, got {t[i]:g} s at sample {i} after {t[i - 1]:g} s")
        for nm, val in (("q", Q), ("qdot", Qd), ("qddot", Qdd), ("payload_mass", mp), ("wrench", w),
                        ("rms_ratio", rho), ("speed", check_bool(speed, "speed")), ("times", t),
                        ("name", None if name is None else str(name))):
            object.__setattr__(self, nm, val)

    @classmethod
    def from_trajectory(cls, trajectory: Trajectory, **kwargs) -> "TrajectoryRequirement":
        """The requirement of a :class:`~optimize.sizing.trajectory.Trajectory` (its samples and times)."""
        kwargs.setdefault("times", trajectory.times)
        return cls(trajectory.q, trajectory.qdot, trajectory.qddot, **kwargs)

    @property
    def n_samples(self) -> int:
        """The number of samples T."""
        return self.q.shape[0]

    def weights(self) -> np.ndarray:
        """RMS weights (T,), summing to 1: equal without times, the trapezoid rule over ``times`` otherwise."""
        T = self.n_samples
        if self.times is None or T == 1:
            return np.full(T, 1.0 / T)
        dt = np.diff(self.times)
        w = np.zeros(T)
        w[:-1] += dt / 2
        w[1:] += dt / 2
        return w / w.sum()


#: The most dimensions of a required box (the full task of a spatial arm is 6-D).
MAX_BOX_DIM = 6


def box_vertices(half_widths, centre=None) -> np.ndarray:
    r"""The 2^k vertices of the box :math:`|y_i - c_i| \le h_i`, (2^k, k)."""
    h = real_array(half_widths, "half_widths", ndim=1, what="half-widths")
    if np.any(h < 0) or h.size == 0:
        raise ValueDomainError(f"half_widths must be k >= 1 non-negative numbers, got {half_widths!r}")
    if h.size > MAX_BOX_DIM:  # 2^k vertices: a task has at most 6 dimensions
        raise ValueDomainError(f"half_widths must have at most {MAX_BOX_DIM} entries (a task's dimensions; the box "
                               f"has 2^k vertices), got {h.size}")
    c = np.zeros_like(h) if centre is None else real_array(centre, "centre", shape=h.shape)
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * h.size, indexing="ij")).reshape(h.size, -1).T
    return c + signs * h


def ball_vertices(radius, k: int, directions: int, *, contain: bool = False) -> np.ndarray:
    r"""A regular polygon (k = 2) or polyhedron (k = 3) for the ball :math:`\|y\| \le` ``radius``, (directions, k).

    By default the points lie on the sphere, so their hull is inside the ball (an inner approximation: its inradius
    is ``radius cos(pi / directions)`` for k = 2). With ``contain=True`` they are pushed out until their hull holds
    the ball (its inradius is ``radius``), so a design that meets the vertices gives at least ``radius`` in every
    direction. For k = 3 the directions are a Fibonacci lattice (near-uniform); for k = 1 the two ends, exact either
    way."""
    r = real_scalar(radius, "radius", positive=True, what="a ball radius")
    check_bool(contain, "contain")
    if not isinstance(k, (int, np.integer)) or k < 1:
        raise ValueDomainError(f"k must be a positive integer (the task dimension), got {k!r}")
    if k == 1:
        return np.array([[-r], [r]])
    if not isinstance(directions, (int, np.integer)) or directions < k + 1:
        raise ValueDomainError(f"directions must be an integer >= {k + 1} for a ball in {k} dimensions, got "
                               f"{directions!r}")
    if k == 2:
        a = 2 * np.pi * np.arange(directions) / directions
        unit = np.column_stack([np.cos(a), np.sin(a)])
        return (r / np.cos(np.pi / directions) if contain else r) * unit
    if k == 3:
        i = np.arange(directions) + 0.5
        z = 1 - 2 * i / directions
        phi = np.pi * (1 + 5**0.5) * i
        s = np.sqrt(1 - z**2)
        unit = np.column_stack([s * np.cos(phi), s * np.sin(phi), z])
        return (r / hull_inradius(unit) if contain else r) * unit
    raise ValueDomainError(f"ball_vertices supports k = 1, 2 or 3 task rows, got {k}")
