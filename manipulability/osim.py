r"""OpenSim musculoskeletal models (``.osim``): coordinates, muscles, moment arms, Jacobian and mass matrix.

Needs the optional extra ``pip install actdesign[osim]`` (PyPI ``opensim`` 4.6). OpenSim never loads in the caller's
process: each :class:`OsimModel` runs it in a child interpreter of its own (``manipulability/_osim_worker.py``) and
asks it for arrays, because OpenSim 4.6 ships its own CasADi library under the soname of the ``casadi`` package that
:mod:`optimize` imports, and whichever of the two loads second in a process fails on a missing symbol. So
:mod:`manipulability` imports without OpenSim, and OpenSim models and the optimiser work in one program. The child
stops with :meth:`OsimModel.close`, at the end of a ``with`` block, when the model is collected, or at exit. API (names
kept stable)::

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

In the child, OpenSim logs at level ``Warn`` to stderr only (not its default ``opensim.log`` in the working
directory, nor "Loaded model" on stdout for every load).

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

import contextlib
import importlib.util
import pickle
import struct
import subprocess
import sys
import tempfile
import threading
import weakref
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

import numpy as np

from ._batch import as_postures
from ._validate import check_instance, short_repr
from .actuation import Actuation
from .arms.base import Arm, PostureData
from .errors import ModelError, ShapeError, ValueDomainError
from .moment_arms import MomentArmModel, MomentArmTable, _n_joints

__all__ = ["OsimModel", "OsimMomentArms", "OsimArm", "OSIM_EXTRA", "opensim_installed"]

#: How to install the optional dependency.
OSIM_EXTRA = "pip install actdesign[osim]"
#: Largest .osim file read [bytes].
MAX_OSIM_BYTES = 100_000_000
#: Rows of the ground-frame station Jacobian each task keeps.
OSIM_TASK_ROWS = {"planar": (0, 1), "position": (0, 1, 2)}
#: The script the child interpreter runs.
WORKER = Path(__file__).with_name("_osim_worker.py")


def opensim_installed() -> bool:
    """Whether the ``opensim`` package is installed (found without importing it: see the module docstring)."""
    try:
        return importlib.util.find_spec("opensim") is not None
    except (ImportError, ValueError):
        return False


def _refuse_doctype(p: Path) -> None:
    """A model file that declares a DTD or entities is refused by name: OpenSim cannot read one (it fails with
    "The given Node was not an Element"), and a model needs none."""
    parser = expat.ParserCreate()

    def doctype(name, *_):
        raise ModelError(f"OpenSim model file {p} declares a DTD (<!DOCTYPE {name}>, line {parser.CurrentLineNumber})"
                         "; OpenSim cannot read one and a model needs none: remove it")

    parser.StartDoctypeDeclHandler = doctype
    with open(p, "rb") as fh:
        parser.ParseFile(fh)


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
        _refuse_doctype(p)
        root = ET.parse(p).getroot()
    except (ET.ParseError, expat.ExpatError, OSError, UnicodeDecodeError) as e:
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ModelError(f"OpenSim model file {p} is not readable XML ({first})") from None
    if root.tag != "OpenSimDocument" or root.find("Model") is None:
        raise ModelError(f"{p} is not an OpenSim model (expected an <OpenSimDocument> root holding a <Model>, got "
                         f"<{root.tag}>)")
    return p


def _stop(proc: subprocess.Popen, log) -> None:
    """End the child: ask it to exit, then kill it if it does not within 5 s."""
    if proc.poll() is None:
        try:
            data = pickle.dumps(("exit",))
            assert proc.stdin is not None
            proc.stdin.write(struct.pack("<Q", len(data)) + data)
            proc.stdin.close()
            proc.wait(timeout=5)
        except (OSError, ValueError, subprocess.TimeoutExpired):
            proc.kill()
            proc.wait()
    for pipe in (proc.stdin, proc.stdout):  # closed here, not by the garbage collector (a ResourceWarning)
        if pipe is not None:
            with contextlib.suppress(OSError, ValueError):
                pipe.close()
    log.close()


class _Worker:
    """The child interpreter that runs OpenSim for one model (see the module docstring)."""

    def __init__(self, label: str):
        self.label = label
        self._log = tempfile.TemporaryFile()  # the child's stderr, for the message if it dies
        self._proc = subprocess.Popen([sys.executable, str(WORKER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=self._log)
        self._finalizer = weakref.finalize(self, _stop, self._proc, self._log)
        self._lock = threading.Lock()  # one request at a time: the frames of two threads must not interleave
        self._answer()  # "ready", or the import failure

    def close(self) -> None:
        self._finalizer()

    def call(self, op: str, *args):
        if not self._finalizer.alive:
            raise ModelError(f"the OpenSim model {self.label} is closed")
        data = pickle.dumps((op, *args), protocol=pickle.HIGHEST_PROTOCOL)
        with self._lock:
            try:
                assert self._proc.stdin is not None
                self._proc.stdin.write(struct.pack("<Q", len(data)) + data)
                self._proc.stdin.flush()
            except OSError:
                self._died()
            return self._answer()

    def _answer(self):
        assert self._proc.stdout is not None
        head = self._proc.stdout.read(8)
        if len(head) < 8:
            self._died()
        status, value = pickle.loads(self._proc.stdout.read(struct.unpack("<Q", head)[0]))
        if status != "ok":
            raise ModelError(value)
        return value

    def _died(self):
        code = self._proc.wait()
        self._log.seek(0)
        lines = [ln for ln in self._log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
        self.close()
        raise ModelError(f"the OpenSim process for {self.label} stopped (exit code {code})"
                         + (f": {lines[-1].strip()}" if lines else ""))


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
        if not opensim_installed():
            raise ModelError(f"OpenSim models need the optional extra: {OSIM_EXTRA} (the opensim package is not "
                             f"installed; needed for {p})")
        self.path = p
        self._worker = _Worker(p.name)
        try:
            info = self._worker.call("load", str(p.resolve()))
        except ModelError:
            self._worker.close()
            raise
        self.coordinates: tuple[str, ...] = info["coordinates"]
        self.muscles: tuple[str, ...] = info["muscles"]
        F = info["max_isometric_forces"]
        F.setflags(write=False)
        self.max_isometric_forces = F
        self._ranges = info["ranges"]

    def __repr__(self) -> str:
        return f"OsimModel({str(self.path)!r}: {len(self.coordinates)} coordinates, {len(self.muscles)} muscles)"

    def __reduce__(self):
        """A copy in another process (pickle, multiprocessing) loads the file again, with a child of its own."""
        return (OsimModel, (str(self.path),))

    def close(self) -> None:
        """Stop the OpenSim process (later calls are refused; tables already made stay usable)."""
        self._worker.close()

    def __enter__(self) -> "OsimModel":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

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
        return self._ranges[:, 0].copy(), self._ranges[:, 1].copy()

    def _postures(self, q) -> tuple[np.ndarray, bool]:
        return as_postures(q, self.n_joints)

    def muscle_moment_arms(self, q) -> np.ndarray:
        r"""OpenSim's moment arms :math:`A_{ji}(q) = r_{ij} = -\partial l_i/\partial q_j` (``computeMomentArm``):
        (N, n, m) [m] for postures (N, n), (n, m) for one posture."""
        Q, single = self._postures(q)
        A = self._worker.call("moment_arms", Q)
        return A[0] if single else A

    def muscle_lengths(self, q) -> np.ndarray:
        """Muscle-tendon path lengths ``l(q)`` (``getLength``): (N, m) [m], (m,) for one posture."""
        Q, single = self._postures(q)
        out = self._worker.call("lengths", Q)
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
        if gravity is not None:
            g = np.asarray(gravity, dtype=float)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise ValueDomainError(f"gravity must be a finite 3-vector [m/s^2], got {short_repr(gravity)}")
            gravity = g
        if not isinstance(frame, str):
            raise ModelError(f"frame must be a body or offset frame name (str), got {short_repr(frame)}")
        self.osim_model = model
        self.frame = frame
        self.task = task
        self.rows = np.array(OSIM_TASK_ROWS[task])
        self.n_joints = model.n_joints
        self.task_dim = len(self.rows)
        self.joint_names = model.coordinates
        self._id, g_world = model._worker.call("arm", frame, p, gravity)
        self._g_task = np.asarray(g_world)[self.rows]
        self._args = (frame, tuple(p.tolist()), task, None if gravity is None else tuple(gravity.tolist()))

    def __reduce__(self):
        """A copy in another process is made again from its model's copy (an arm lives in its model's child)."""
        frame, point, task, gravity = self._args
        return (_rebuilt_arm, (self.osim_model, frame, point, task, gravity))

    def __repr__(self) -> str:
        return f"OsimArm({self.osim_model.path.name!r}, frame={self.frame!r}, task={self.task!r})"

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The model's coordinate ranges [rad]."""
        return self.osim_model.joint_limits

    def _compute(self, q: np.ndarray, qdot: np.ndarray) -> PostureData:
        J, M, G, C, a = self.osim_model._worker.call("posture_data", self._id, q, qdot)
        M = 0.5 * (M + np.swapaxes(M, 1, 2))
        return PostureData(q, qdot, J[:, self.rows], M, G, C, a[:, self.rows], self._g_task.copy())

    def forward_kinematics(self, q) -> np.ndarray:
        """The point's position (N, 3) [m] in ground ((3,) for one posture)."""
        Q, single = as_postures(q, self.n_joints)
        out = self.osim_model._worker.call("positions", self._id, Q)
        return out[0] if single else out


def _rebuilt_arm(model: OsimModel, frame: str, point, task: str, gravity) -> OsimArm:
    return OsimArm(model, frame, point, task=task, gravity=gravity)
