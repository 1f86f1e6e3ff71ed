r"""OpenSim musculoskeletal models (``.osim``): coordinates, muscles, moment arms, Jacobian and mass matrix.

Needs the optional extra ``pip install actdesign[osim]`` (PyPI ``opensim`` 4.6); OpenSim is imported only when a
model is loaded, so :mod:`manipulability` imports without it. API (names kept stable)::

    from manipulability.osim import OsimModel

    model = OsimModel("configs/models/planar_arm_6_muscles.osim")
    model.coordinates            # ('shoulder', 'elbow'): the joints, in the model's CoordinateSet order
    model.muscles                # muscle names, in the model's muscle order
    model.max_isometric_forces   # (m,) F_max [N]
    model.limits                 # (zeros, F_max): pull-only boxes, the default limits
    model.joint_limits           # (lower, upper) coordinate ranges [rad]
    arms = model.moment_arm_model()            # an OsimMomentArms (a MomentArmModel)
    arm = model.arm("hand", task="planar")     # an OsimArm (an Arm): J of a point, M, bias torques
    actuation = model.actuation(arm)           # an Actuation with A(q) and the pull-only limits (0, F_max)
    A = arms.moment_arms(arm, q)               # (N, n, m) [m]
    l = arms.length(arm, q)                    # (N, m) [m]
    data = arm.posture_data(q)                 # PostureData (J, M, gravity, coriolis, ...)
    table = model.table(q)                     # a MomentArmTable: save_npz / save_csv, then no OpenSim needed

OpenSim logs every model it loads to stdout at its default level ``Info``, and to a file ``opensim.log`` that it
creates in the working directory. Loading a model through this module sets OpenSim's log level to ``Warn`` if it was
at that default (a level you set yourself is kept) and removes OpenSim's default file sink, once
(``opensim.Logger.addFileSink()`` brings it back).

Model format
------------
Any OpenSim 4 model whose coordinates are independent, one per mobility (pin joints, or custom joints whose
coordinates map one to one onto mobilities; no coupler constraints or locked coordinates). Coordinates are taken
without clamping: a posture outside a coordinate's range is evaluated as given (the ranges are
:attr:`OsimModel.joint_limits`). Muscles are every ``Muscle`` of the model's force set, with any path OpenSim
supports (path points, via points, wrapping); the models shipped in ``configs/models/`` use fixed path points only.

Sign conventions
----------------
The library's alignment is :math:`A(q) = -\partial l/\partial q^T` (:mod:`manipulability.moment_arms`): a positive
tension :math:`u` gives the joint torques :math:`\tau = A(q)\,u`. OpenSim's ``Muscle.computeMomentArm(state,
coordinate)`` has the same sign, :math:`r_{ij} = -\partial l_i/\partial q_j` (positive when the muscle shortens as
the coordinate increases), checked against finite differences of ``getLength`` in ``tests/test_osim.py``; so
:math:`A_{ji} = r_{ij}` with no sign change. The Jacobian is the ground-frame Jacobian of a station (a point fixed
on a body) with respect to the coordinate speeds, columns in coordinate order (``SimbodyMatterSubsystem.
calcStationJacobian``); ``M`` is ``calcM``; gravity and Coriolis torques come from OpenSim's
``InverseDynamicsSolver`` on a copy of the model without its forces (muscles, springs), so that
:math:`\tau = M\ddot q + C(q,\dot q) + G(q)` as in :class:`~manipulability.arms.PostureData`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from ._batch import as_postures
from ._validate import check_instance, short_repr
from .actuation import Actuation
from .arms.base import Arm, PostureData
from .errors import ModelError, ShapeError, ValueDomainError
from .moment_arms import MomentArmModel, MomentArmTable, _n_joints

__all__ = ["OsimModel", "OsimMomentArms", "OsimArm", "OSIM_EXTRA", "load_opensim"]

#: How to install the optional dependency.
OSIM_EXTRA = "pip install actdesign[osim]"
#: Largest .osim file read [bytes].
MAX_OSIM_BYTES = 100_000_000
#: Rows of the ground-frame station Jacobian each task keeps.
OSIM_TASK_ROWS = {"planar": (0, 1), "position": (0, 1, 2)}


def load_opensim() -> Any:
    """The ``opensim`` module, or a one-line :class:`ModelError` naming the extra to install."""
    try:
        import opensim
    except ImportError as e:
        raise ModelError(f"OpenSim models need the optional extra: {OSIM_EXTRA} (the opensim package is not "
                         f"importable: {e})") from None
    global _FILE_SINK_REMOVED
    if not _FILE_SINK_REMOVED:  # else OpenSim's first message creates opensim.log in the working directory
        opensim.Logger.removeFileSink()
        _FILE_SINK_REMOVED = True
    return opensim


_FILE_SINK_REMOVED = False


def _check_file(path) -> Path:
    """``path`` as an existing, readable XML file whose root is an ``OpenSimDocument`` with a ``Model``."""
    if not isinstance(path, (str, Path)):
        raise ModelError(f"an .osim model path must be a str or Path, got {type(path).__name__}")
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"OpenSim model file {p} does not exist or is not a regular file")
    if p.stat().st_size > MAX_OSIM_BYTES:
        raise ModelError(f"OpenSim model file {p} is larger than the limit of {MAX_OSIM_BYTES} bytes")
    try:
        root = ET.parse(p).getroot()
    except (ET.ParseError, OSError, UnicodeDecodeError) as e:
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ModelError(f"OpenSim model file {p} is not readable XML ({first})") from None
    if root.tag != "OpenSimDocument" or root.find("Model") is None:
        raise ModelError(f"{p} is not an OpenSim model (expected an <OpenSimDocument> root holding a <Model>, got "
                         f"<{root.tag}>)")
    return p


class OsimModel:
    r"""An OpenSim model loaded from an ``.osim`` file: its coordinates, muscles and maximum isometric forces.

    Parameters
    ----------
    path : the ``.osim`` file. Missing, unreadable and non-OpenSim files are refused with one line naming it
        (:class:`~manipulability.errors.ModelError`), as are models whose coordinates are not one per mobility.

    Attributes
    ----------
    path : the file.
    coordinates : the coordinate (joint) names, in the model's order: the columns of ``q``.
    muscles : the muscle names, in the model's order: the columns of ``A(q)``.
    max_isometric_forces : (m,) :math:`F_{max}` [N].
    """

    def __init__(self, path):
        p = _check_file(path)
        osim = load_opensim()
        if osim.Logger.getLevelString() == "Info":  # OpenSim's default: "[info] Loaded model ..." on stdout
            osim.Logger.setLevelString("Warn")  # (restoring it would log "[info] Set log level to Info.")
        try:
            model = osim.Model(str(p))
            for c in _items(model.getCoordinateSet()):
                c.setDefaultClamped(False)
            state = model.initSystem()
        except Exception as e:  # OpenSim raises RuntimeError with long texts
            first = (str(e).strip().splitlines() or [type(e).__name__])[0]
            raise ModelError(f"OpenSim model file {p} does not load: {first}") from None
        self.path = p
        self._osim = osim
        self._model = model
        self._state = state
        self._coords = _items(model.getCoordinateSet())
        self._muscles = _items(model.getMuscles())
        self.coordinates: tuple[str, ...] = tuple(c.getName() for c in self._coords)
        self.muscles: tuple[str, ...] = tuple(mu.getName() for mu in self._muscles)
        n = len(self._coords)
        if n == 0:
            raise ModelError(f"OpenSim model {p} has no coordinates (joints)")
        if state.getNU() != n:
            raise ModelError(f"OpenSim model {p} has {n} coordinates but {state.getNU()} mobilities: only models "
                             "with one independent coordinate per mobility are supported")
        self._u_index = self._speed_index()
        F = np.array([mu.getMaxIsometricForce() for mu in self._muscles], dtype=float)
        F.setflags(write=False)
        self.max_isometric_forces = F

    def __repr__(self) -> str:
        return f"OsimModel({str(self.path)!r}: {len(self.coordinates)} coordinates, {len(self.muscles)} muscles)"

    @property
    def n_joints(self) -> int:
        """The number of coordinates ``n``."""
        return len(self.coordinates)

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        r"""The default actuator limits: pull-only boxes :math:`0 \le u_i \le F_{max,i}` [N]."""
        return np.zeros(len(self.muscles)), np.array(self.max_isometric_forces)

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The coordinate ranges ``(lower, upper)`` [rad, or m for translational coordinates]."""
        lo = np.array([c.getRangeMin() for c in self._coords], dtype=float)
        hi = np.array([c.getRangeMax() for c in self._coords], dtype=float)
        return lo, hi

    def _speed_index(self) -> np.ndarray:
        """For each coordinate, its index in the state's generalized speeds ``u`` (the order of Simbody's
        matrices), found by setting one coordinate speed at a time."""
        s = self._state
        nu = s.getNU()
        out = np.empty(len(self._coords), dtype=int)
        for j, c in enumerate(self._coords):
            s.setU(self._osim.Vector(nu, 0.0))
            c.setSpeedValue(s, 1.0)
            u = np.array([s.getU().get(k) for k in range(nu)])
            out[j] = int(np.argmax(np.abs(u)))
        s.setU(self._osim.Vector(nu, 0.0))
        if len(set(out.tolist())) != len(out):
            raise ModelError(f"OpenSim model {self.path}: coordinates do not map one to one onto mobilities")
        return out

    def _set_posture(self, state, q: np.ndarray, qdot: np.ndarray | None = None) -> None:
        for c, v in zip(self._coords, q):
            c.setValue(state, float(v), False)
        if qdot is not None:
            for c, v in zip(self._coords, qdot):
                c.setSpeedValue(state, float(v))

    def _postures(self, q) -> tuple[np.ndarray, bool]:
        return as_postures(q, self.n_joints)

    def muscle_moment_arms(self, q) -> np.ndarray:
        r"""OpenSim's moment arms :math:`A_{ji}(q) = r_{ij} = -\partial l_i/\partial q_j` (``computeMomentArm``):
        (N, n, m) [m] for postures (N, n), (n, m) for one posture."""
        Q, single = self._postures(q)
        s, model = self._state, self._model
        A = np.empty((Q.shape[0], self.n_joints, len(self._muscles)))
        for k, qk in enumerate(Q):
            self._set_posture(s, qk)
            model.realizePosition(s)
            for i, mu in enumerate(self._muscles):
                for j, c in enumerate(self._coords):
                    A[k, j, i] = mu.computeMomentArm(s, c)
        return A[0] if single else A

    def muscle_lengths(self, q) -> np.ndarray:
        """Muscle-tendon path lengths ``l(q)`` (``getLength``): (N, m) [m], (m,) for one posture."""
        Q, single = self._postures(q)
        s, model = self._state, self._model
        out = np.empty((Q.shape[0], len(self._muscles)))
        for k, qk in enumerate(Q):
            self._set_posture(s, qk)
            model.realizePosition(s)
            out[k] = [mu.getLength(s) for mu in self._muscles]
        return out[0] if single else out

    def moment_arm_model(self) -> "OsimMomentArms":
        """The muscles as a :class:`~manipulability.moment_arms.MomentArmModel`."""
        return OsimMomentArms(self)

    def actuation(self, arm: Arm, limits=None, **options) -> Actuation:
        r"""The muscles as an :class:`~manipulability.actuation.Actuation` on ``arm``: :math:`\tau = A(q)\,u` with
        :math:`A(q)` from ``computeMomentArm`` and, by default, the pull-only limits :attr:`limits`
        (:math:`0 \le u \le F_{max}`). ``options`` go to :meth:`MomentArmModel.actuation` (names, speed limits)."""
        return self.moment_arm_model().actuation(arm, self.limits if limits is None else limits, **options)

    def arm(self, frame: str, point=(0.0, 0.0, 0.0), *, task: str = "position", gravity=None) -> "OsimArm":
        """The model's rigid bodies as an :class:`~manipulability.arms.Arm` whose task is a point of ``frame``
        (see :class:`OsimArm`)."""
        return OsimArm(self, frame, point, task=task, gravity=gravity)

    def table(self, q) -> MomentArmTable:
        """A :class:`~manipulability.moment_arms.MomentArmTable` of the muscles at the postures ``q`` (N, n):
        moment arms, lengths and names, to save once (``save_npz`` / ``save_csv``) and use without OpenSim."""
        Q, _ = self._postures(q)
        return MomentArmTable(Q, self.muscle_moment_arms(Q), lengths=self.muscle_lengths(Q), names=self.muscles,
                              source=f"moment-arm table of {self.path.name}")


def _items(object_set) -> list:
    return [object_set.get(i) for i in range(object_set.getSize())]


class OsimMomentArms(MomentArmModel):
    r"""The muscles of an :class:`OsimModel` as a moment-arm model.

    .. math::
        A_{ji}(q) = r_{ij}(q) = -\frac{\partial l_i}{\partial q_j},\qquad \tau = A(q)\,u

    with :math:`r_{ij}` OpenSim's ``Muscle.computeMomentArm`` and :math:`l_i` ``Muscle.getLength``. The ``arm``
    argument of the methods only fixes the number of joints (it must have the model's ``n`` coordinates, in the
    model's order: an :class:`OsimArm` of the model, or an equivalent URDF arm); the geometry is the OpenSim model's.
    """

    def __init__(self, model: OsimModel):
        check_instance(model, OsimModel, "model", "an OsimModel")
        self.model = model
        self.names = model.muscles

    def _check(self, arm: Arm) -> None:
        n = _n_joints(arm)
        if n != self.model.n_joints:
            raise ShapeError(f"the arm has {n} joints but {self.model.path.name} has {self.model.n_joints} "
                             f"coordinates {list(self.model.coordinates)}")

    def length(self, arm: Arm, q) -> np.ndarray:
        """Muscle-tendon lengths ``l(q)``: (N, m) [m], (m,) for one posture."""
        self._check(arm)
        return self.model.muscle_lengths(q)

    def moment_arms(self, arm: Arm, q) -> np.ndarray:
        r""":math:`A(q) = -\partial l/\partial q^T` from ``computeMomentArm``: (N, n, m) [m], (n, m) for one
        posture."""
        self._check(arm)
        return self.model.muscle_moment_arms(q)


class OsimArm(Arm):
    r"""The rigid bodies of an :class:`OsimModel` as an arm: the task is the motion of a point fixed on a frame.

    For the station :math:`p` (``point`` in ``frame``, carried to the frame's body) at postures ``q``:

    .. math::
        J(q) = \frac{\partial x_p}{\partial q}\ (\texttt{calcStationJacobian}),\quad
        M(q)\ (\texttt{calcM}),\quad \dot J\dot q\ (\texttt{calcBiasForStationJacobian}),\quad
        C(q,\dot q) + G(q) = \mathrm{ID}(q, \dot q, 0),\quad G(q) = \mathrm{ID}(q, 0, 0),

    with ID OpenSim's ``InverseDynamicsSolver`` on a copy of the model without forces, all in coordinate order and
    the ground frame (rows x, y for ``task="planar"``, x, y, z for ``"position"``).

    Parameters
    ----------
    model : the :class:`OsimModel`.
    frame : a body or a physical offset frame of the model, by name.
    point : (3,) the point [m] in ``frame``.
    task : ``"planar"`` or ``"position"``.
    gravity : optional (3,) gravity [m/s^2] in ground (default: the model's).
    """

    def __init__(self, model: OsimModel, frame: str, point=(0.0, 0.0, 0.0), *, task: str = "position",
                 gravity=None):
        check_instance(model, OsimModel, "model", "an OsimModel")
        if not isinstance(task, str) or task not in OSIM_TASK_ROWS:
            raise ValueDomainError(f"task must be one of {sorted(OSIM_TASK_ROWS)}, got {short_repr(task)}")
        p = np.asarray(point, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ShapeError(f"point must be 3 finite coordinates [m] in frame {frame!r}, got {short_repr(point)}")
        osim = model._osim
        self.osim_model = model
        self.frame = frame
        self.task = task
        self.rows = np.array(OSIM_TASK_ROWS[task])
        self.n_joints = model.n_joints
        self.task_dim = len(self.rows)
        self.joint_names = model.coordinates
        body_name, self._station = _station(model, frame, p)
        dyn = osim.Model(model._model)  # a copy without forces: inverse dynamics = M qdd + C + G only
        dyn.updForceSet().clearAndDestroy()
        if gravity is not None:
            g = np.asarray(gravity, dtype=float)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise ValueDomainError(f"gravity must be a finite 3-vector [m/s^2], got {short_repr(gravity)}")
            dyn.setGravity(osim.Vec3(*g.tolist()))
        self._dyn = dyn
        self._dyn_state = dyn.initSystem()
        self._dyn_coords = _items(dyn.getCoordinateSet())
        self._body = dyn.getBodySet().get(body_name)
        self._solver = osim.InverseDynamicsSolver(dyn)
        gv = dyn.getGravity()
        self._g_task = np.array([gv.get(0), gv.get(1), gv.get(2)])[self.rows]

    def __repr__(self) -> str:
        return f"OsimArm({self.osim_model.path.name!r}, frame={self.frame!r}, task={self.task!r})"

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The model's coordinate ranges [rad]."""
        return self.osim_model.joint_limits

    def _set(self, q: np.ndarray, qdot: np.ndarray) -> None:
        s = self._dyn_state
        for c, v, w in zip(self._dyn_coords, q, qdot):
            c.setValue(s, float(v), False)
            c.setSpeedValue(s, float(w))
        self._dyn.realizeVelocity(s)

    def _compute(self, q: np.ndarray, qdot: np.ndarray) -> PostureData:
        osim, dyn, s = self.osim_model._osim, self._dyn, self._dyn_state
        ui, rows = self.osim_model._u_index, self.rows
        matter = dyn.getMatterSubsystem()
        mobod = self._body.getMobilizedBodyIndex()
        N, n = q.shape
        J = np.empty((N, self.task_dim, n))
        M = np.empty((N, n, n))
        G = np.empty((N, n))
        C = np.empty((N, n))
        a = np.zeros((N, self.task_dim))
        zero_u = osim.Vector(n, 0.0)
        Js, Ms = osim.Matrix(), osim.Matrix()
        for k in range(N):
            self._set(q[k], np.zeros(n))
            matter.calcStationJacobian(s, mobod, self._station, Js)
            J[k] = Js.to_numpy()[rows][:, ui]
            matter.calcM(s, Ms)
            M[k] = Ms.to_numpy()[np.ix_(ui, ui)]
            G[k] = _vector(self._solver.solve(s, zero_u))[ui]
            if np.any(qdot[k]):
                self._set(q[k], qdot[k])
                C[k] = _vector(self._solver.solve(s, zero_u))[ui] - G[k]
                bias = matter.calcBiasForStationJacobian(s, mobod, self._station)
                a[k] = np.array([bias.get(0), bias.get(1), bias.get(2)])[rows]
            else:
                C[k] = 0.0
        M = 0.5 * (M + np.swapaxes(M, 1, 2))
        return PostureData(q, qdot, J, M, G, C, a, self._g_task.copy())

    def forward_kinematics(self, q) -> np.ndarray:
        """The point's position (N, 3) [m] in ground ((3,) for one posture)."""
        Q, single = as_postures(q, self.n_joints)
        out = np.empty((Q.shape[0], 3))
        for k, qk in enumerate(Q):
            self._set(qk, np.zeros(self.n_joints))
            x = self._body.findStationLocationInGround(self._dyn_state, self._station)
            out[k] = [x.get(0), x.get(1), x.get(2)]
        return out[0] if single else out


def _vector(v) -> np.ndarray:
    return np.array([v.get(i) for i in range(v.size())])


def _station(model: OsimModel, frame: str, point: np.ndarray):
    """The name of the body that carries ``frame`` (a body or a physical offset frame, by name; not fixed to ground)
    and the station on it [m] of ``point`` in ``frame``."""
    osim, m = model._osim, model._model
    names = [b.getName() for b in _items(m.getBodySet())]
    found = None
    offsets = {c.getName(): c.getAbsolutePathString() for c in m.getComponentsList()
               if c.getConcreteClassName() == "PhysicalOffsetFrame"}  # the whole list: a break upsets SWIG
    if frame in names:
        found = m.getBodySet().get(frame)
    elif frame in offsets:
        found = osim.PhysicalFrame.safeDownCast(m.getComponent(offsets[frame]))
    if found is None:
        raise ModelError(f"frame {frame!r} is not a body or offset frame of {model.path.name}; bodies are {names}, "
                         f"offset frames {sorted(offsets)}")
    base = found.findBaseFrame()
    X = found.findTransformInBaseFrame()
    station = X.shiftFrameStationToBase(osim.Vec3(*point.tolist()))
    if base.getName() not in names:
        raise ModelError(f"frame {frame!r} of {model.path.name} is fixed to ground: it has no motion to be a task")
    return base.getName(), station
