r"""Study actuators whose moment arms change with posture: line, via-point, table and osim actuators, resolved to
one moment-arm model.

A study actuator says where its column of the alignment comes from (``actuators[i]``: ``joints``, ``line``,
``via_points``, ``table`` or ``osim``). :func:`build_model` turns the actuators of a study into one
:class:`StudyMomentArms`: the constant ones (``joints``) a :class:`~manipulability.moment_arms.ConstantMomentArms`,
the line and via-point ones one :class:`~manipulability.moment_arms.ViaPointActuators`, each table file one
:class:`~manipulability.moment_arms.MomentArmTable` (read once), each ``.osim`` file one OpenSim model; its
:meth:`StudyMomentArms.moment_arms` stacks their columns in the study's actuator order,

.. math::
    A(q) = \big[a_1(q)\ \cdots\ a_m(q)\big] \in \mathbb{R}^{n\times m},\qquad
    a_i(q) = -\frac{\partial l_i}{\partial q},\qquad \tau = A(q)\,u,

with :math:`l_i(q)` the path length of actuator ``i`` (see :mod:`manipulability.moment_arms`). A design's actuation
is :func:`actuation_of` its subset of the model: the one call that hands the model to
:class:`~manipulability.actuation.Actuation`, which evaluates ``A(q)`` at each posture.

Every problem of a file is a :class:`~optimize.study.errors.StudyError` naming the key: an unknown body or frame
(listing the valid ones), a point of the wrong dimension, a missing table or model file, a table whose joints do not
match the arm, a muscle that is not in its table or model.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import numpy as np

from manipulability.actuation import Actuation
from manipulability.arms.base import Arm
from manipulability.arms.pinocchio_arm import PinocchioArm
from manipulability.arms.planar import PlanarArm
from manipulability.errors import DesignError
from manipulability.moment_arms import ConstantMomentArms, MomentArmModel, MomentArmTable, ViaPointActuators

from .errors import StudyError
from .schema import RANGES, ActuatorSpec, LimitSpec, PointSpec, Study

__all__ = ["StudyMomentArms", "build_model", "with_model_limits", "actuation_of", "limit_unit", "study_file"]


class StudyMomentArms(MomentArmModel):
    r"""The moment arms of a study's actuators: the columns of several moment-arm models in the study's order.

    .. math::
        A(q)_{:, i} = A_{p(i)}(q)_{:, c(i)}

    with part :math:`p(i)` and its column :math:`c(i)` of actuator ``i``.

    Parameters
    ----------
    parts : the models, each with the study actuators it holds: ``(model, names)``, ``names[c]`` the study name of
        the model's column ``c``.
    names : the study's actuator names, in order (each in exactly one part).
    keys : actuator name -> its key path in the study file (for messages).
    """

    def __init__(self, parts: list[tuple[MomentArmModel, tuple[str, ...]]], names, keys: dict[str, str],
                 default_limits: dict[str, float] | None = None):
        self.parts = tuple(parts)
        self.default_limits = dict(default_limits or {})  # osim muscle -> its max isometric force [N]
        self.names = tuple(names)
        self.keys = dict(keys)
        self._where = {}
        for p, (_, cols) in enumerate(self.parts):
            for c, name in enumerate(cols):
                self._where[name] = (p, c)

    def subset(self, names) -> "StudyMomentArms":
        """The model of the actuators ``names`` only (a design's actuators), in that order."""
        return StudyMomentArms(list(self.parts), list(names), self.keys, self.default_limits)

    def _parts_used(self) -> list[int]:
        return sorted({self._where[n][0] for n in self.names})

    def _stacked(self, per_part: dict[int, np.ndarray]) -> np.ndarray:
        cols = [per_part[self._where[n][0]][..., self._where[n][1]] for n in self.names]
        return np.stack(cols, axis=-1)

    def moment_arms(self, arm: Arm, q) -> np.ndarray:
        r""":math:`A(q)`: (N, n, m) [m] for postures (N, n), (n, m) for one posture (n,)."""
        return self._stacked({p: np.asarray(self.parts[p][0].moment_arms(arm, q)) for p in self._parts_used()})

    def length(self, arm: Arm, q) -> np.ndarray:
        r"""Path lengths :math:`l(q)`: (N, m) [m], (m,) for one posture (refused where a part has none)."""
        return self._stacked({p: np.asarray(self.parts[p][0].length(arm, q)) for p in self._parts_used()})

    @property
    def posture_dependent(self) -> bool:
        """Whether any actuator's moment arms change with posture (a part that is not constant)."""
        return any(not isinstance(self.parts[p][0], ConstantMomentArms) for p in self._parts_used())

    def check(self, arm: Arm, q: np.ndarray) -> None:
        """Evaluate every part at the study's postures ``q`` (N, n) [rad]: a posture outside a table, a path segment
        of zero length, raise a :class:`StudyError` naming the key of an actuator of the part at fault."""
        for p in self._parts_used():
            model, cols = self.parts[p]
            try:
                A = np.asarray(model.moment_arms(arm, q), dtype=float)
            except DesignError as e:
                key = "postures" if isinstance(model, MomentArmTable) else self.keys[cols[0]]
                raise StudyError(key, " ".join(str(e).split())) from None
            if isinstance(model, ViaPointActuators):  # a path with both ends on one body moves no joint
                scale = float(np.max(np.abs(A))) if A.size else 0.0
                for c, name in enumerate(cols):
                    if not np.max(np.abs(A[..., c])) > 1e-12 * scale:  # rounding zeros of a rigid segment too
                        raise StudyError(self.keys[name], f"the path of {name} has a zero moment arm about every "
                                                          "joint at every posture (its points lie on one body?): it "
                                                          "moves no joint; attach it across a joint")


# -- building -------------------------------------------------------------------------------------------------------
def _bodies_text(arm: Arm) -> str:
    if isinstance(arm, PlanarArm):
        return f"0 (the base) .. {arm.n_joints} (link index)"
    frames = _frames(arm) if isinstance(arm, PinocchioArm) else []
    return ", ".join(frames[:40]) + (", ..." if len(frames) > 40 else "")


def _frames(arm: PinocchioArm) -> list[str]:
    return [f.name for f in arm.model.frames if f.name != "universe"]


def _point(arm: Arm, p: PointSpec, key: str) -> tuple[Any, tuple[float, ...]]:
    """``(body, point)`` of one attachment or via point, checked against the arm."""
    if isinstance(arm, PlanarArm):
        if not isinstance(p.body, int) or not 0 <= p.body <= arm.n_joints:
            raise StudyError(f"{key}.body", f"unknown body {p.body!r}; the bodies of this planar arm are "
                                            f"{_bodies_text(arm)}")
        if len(p.point) != 2:
            raise StudyError(f"{key}.point", f"expected 2 coordinates (x, y) [m] in link {p.body}'s frame (a planar "
                                             f"arm), got {len(p.point)}")
    elif isinstance(arm, PinocchioArm):
        if not isinstance(p.body, str) or not arm.model.existFrame(p.body):
            raise StudyError(f"{key}.body", f"unknown frame {p.body!r}; the frames of this URDF arm are "
                                            f"{_bodies_text(arm)}")
        if len(p.point) != 3:
            raise StudyError(f"{key}.point", f"expected 3 coordinates (x, y, z) [m] in frame {p.body}'s frame (a "
                                             f"URDF arm), got {len(p.point)}")
    else:  # pragma: no cover - a study builds only these two arms
        raise StudyError(key, f"attachment points need a planar or URDF arm, got {type(arm).__name__}")
    return p.body, tuple(p.point)


def _path(arm: Arm, a: ActuatorSpec, key: str) -> list[tuple[Any, tuple[float, ...]]]:
    if a.line is not None:
        return [_point(arm, a.line.origin, f"{key}.line.origin"),
                _point(arm, a.line.insertion, f"{key}.line.insertion")]
    return [_point(arm, p, f"{key}.via_points[{k}]") for k, p in enumerate(a.via_points or [])]


def study_file(path: Path, key: str, what: str, *, hint: str = "", missing: str | None = None) -> os.stat_result:
    """The ``stat`` of a file a study reads (``path``, at key ``key``): a regular file, else a :class:`StudyError`
    naming the key; an operating-system error (a file name too long, a loop of links, no permission) is one line
    naming the key too, never an ``OSError``."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise StudyError(key, missing or f"no such {what} file: {path}{hint}") from None
    except ValueError:  # os.stat refuses a NUL character
        raise StudyError(key, f"the {what} file name contains a NUL character (\\x00); expected a file name") from None
    except OSError as e:
        shown = path.name if len(path.name) <= 60 else f"{path.name[:40]}... ({len(path.name)} characters)"
        raise StudyError(key, f"cannot read {what} file {shown}: {e.strerror or type(e).__name__}") from None
    if stat.S_ISDIR(st.st_mode):
        raise StudyError(key, f"{path} is a folder; expected a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise StudyError(key, f"{path} is not a regular file; expected a {what} file")
    return st


def _file(base_dir: Path | None, name: str, key: str, what: str) -> Path:
    path = Path(name) if base_dir is None or Path(name).is_absolute() else base_dir / name
    study_file(path, key, what, hint=" (paths are relative to the study file)" if base_dir is not None else "")
    return path


def _table(arm: Arm, path: Path, key: str) -> MomentArmTable:
    try:
        if path.suffix.lower() == ".npz":
            table = MomentArmTable.from_npz(path)
        elif path.suffix.lower() == ".csv":
            table = MomentArmTable.from_csv(path)
        else:
            raise StudyError(key, f"expected a moment-arm table file ending in .csv or .npz, got {path.name}")
    except DesignError as e:
        if isinstance(e, StudyError):
            raise
        raise StudyError(key, " ".join(str(e).split())) from None
    except OSError as e:
        raise StudyError(key, f"cannot read moment-arm table file {path.name}: {e.strerror or type(e).__name__}") \
            from None
    if table.n_joints != arm.n_joints:
        raise StudyError(key, f"table {path.name} has postures of {table.n_joints} joints but the arm has "
                              f"{arm.n_joints} ({', '.join(arm.joint_names)})")
    return table


def _osim_model(arm: Arm, path: Path, key: str) -> MomentArmModel:
    """The muscles of an ``.osim`` model as a moment-arm model (OpenSim's ``computeMomentArm`` at each posture asked,
    :mod:`manipulability.osim`); its coordinates must be the arm's joints, in order (the study's arm is the model's
    equivalent URDF or planar arm)."""
    from manipulability.osim import OsimModel  # OpenSim itself is imported when a model is loaded

    try:
        model = OsimModel(path)
    except DesignError as e:  # a missing extra is a ModelError naming it
        raise StudyError(key, " ".join(str(e).split())) from None
    if tuple(model.coordinates) != tuple(arm.joint_names):
        raise StudyError(key, f"model {path.name} has coordinates {', '.join(model.coordinates)} but the arm's joints "
                              f"are {', '.join(arm.joint_names)}: the arm must be the model's equivalent (the same "
                              "joints in the same order)")
    return model.moment_arm_model()


def _column_of(model, wanted: str, key: str, what: str, source: str) -> int:
    names = list(model.names)
    if wanted not in names:
        shown = ", ".join(names[:40]) + (", ..." if len(names) > 40 else "")
        raise StudyError(key, f"{what} {wanted!r} is not in {source}; it has {shown}")
    return names.index(wanted)


def _check_table_column(arm: Arm, table: MomentArmTable, c: int, wanted: str, source: str, key: str) -> None:
    """Column ``c`` of a moment-arm table holds moment arms a study can use: each of magnitude at most the
    coefficient range's (:data:`~optimize.study.schema.RANGES`, as a constant actuator's), and not zero at every
    posture (an actuator that moves no joint)."""
    r = RANGES["coefficient"]
    col = np.asarray(table.table[:, :, c], dtype=float)  # (N, n) [m]
    big = np.argwhere(np.abs(col) > r.hi)
    if big.size:
        p, j = (int(v) for v in big[0])
        raise StudyError(key, f"column {wanted} of {source}: moment arm {col[p, j]:g} {r.unit or 'm'} about joint "
                              f"{arm.joint_names[j]} at table posture #{p} has a magnitude over {r.hi:g} m, the range "
                              "of a study's moment arms")
    if not np.any(col != 0):
        raise StudyError(key, f"column {wanted} of {source}: every moment arm is zero (at all {col.shape[0]} table "
                              "postures): the actuator moves no joint")


def _constant_part(arm: Arm, specs: list[tuple[int, ActuatorSpec]]) -> MomentArmModel:
    names = list(arm.joint_names)
    A = np.zeros((arm.n_joints, len(specs)))
    for c, (i, a) in enumerate(specs):
        for j, coefficient in (a.joints or {}).items():
            if j not in names:
                raise StudyError(f"actuators[{i}].joints.{j}", f"unknown joint {j!r}; joints of the arm are "
                                                               f"{', '.join(names)}")
            A[names.index(j), c] = coefficient
    return ConstantMomentArms(A, [a.name for _, a in specs])


def _file_parts(arm: Arm, items: list[tuple[int, ActuatorSpec]], base_dir: Path | None, kind: str):
    """One part per table or osim file: the model, read once, restricted to the columns the study names."""
    groups: dict[Path, list[tuple[int, ActuatorSpec, str]]] = {}
    models: dict[Path, Any] = {}
    for i, a in items:
        ref = a.table if kind == "table" else a.osim
        assert ref is not None
        key = f"actuators[{i}].{kind}"
        path = _file(base_dir, ref.file, f"{key}.file", "moment-arm table" if kind == "table" else "OpenSim model")
        if path not in models:
            models[path] = (_table(arm, path, f"{key}.file") if kind == "table"
                            else _osim_model(arm, path, f"{key}.file"))
        wanted = (ref.column if kind == "table" else ref.muscle) or a.name  # type: ignore[union-attr]
        sub = "column" if kind == "table" else "muscle"
        where = f"{key}.{sub}" if getattr(ref, sub) else f"actuators[{i}].name"
        c = _column_of(models[path], wanted, where, "actuator" if kind == "table" else "muscle", path.name)
        if kind == "table":
            _check_table_column(arm, models[path], c, wanted, path.name, f"{key}.file")
        twice = next((b.name for _, b, w in groups.get(path, []) if w == wanted), None)
        if twice is not None:
            raise StudyError(where, f"{sub} {wanted!r} of {path.name} is already actuator {twice}; each {sub} of a "
                                    "file is one actuator")
        groups.setdefault(path, []).append((i, a, wanted))
    parts = []
    for path, members in groups.items():
        model = models[path]
        # the model's columns under the study's names; the ones the study does not use under names it cannot have
        study_names = [f"\x00{name}" for name in model.names]
        for _, a, wanted in members:
            study_names[list(model.names).index(wanted)] = a.name
        parts.append((model, tuple(study_names)))
    return parts


def build_model(arm: Arm, study: Study, base_dir: Path | None) -> StudyMomentArms | None:
    """The moment-arm model of a study's actuators, or ``None`` when every one is constant (``joints``: today's
    constant alignment, resolved as before)."""
    acts = list(enumerate(study.actuators))
    if all(a.constant for _, a in acts):
        return None
    keys = {a.name: f"actuators[{i}].{a.source}" for i, a in acts}
    parts: list[tuple[MomentArmModel, tuple[str, ...]]] = []
    constant = [(i, a) for i, a in acts if a.constant]
    if constant:
        parts.append((_constant_part(arm, constant), tuple(a.name for _, a in constant)))
    paths = [(i, a) for i, a in acts if a.source in ("line", "via_points")]
    if paths:
        built = [_path(arm, a, f"actuators[{i}]") for i, a in paths]
        try:
            model = ViaPointActuators(built, [a.name for _, a in paths])
        except DesignError as e:
            raise StudyError(f"actuators[{paths[0][0]}]", " ".join(str(e).split())) from None
        parts.append((model, tuple(a.name for _, a in paths)))
    for kind in ("table", "osim"):
        items = [(i, a) for i, a in acts if a.source == kind]
        if items:
            parts += _file_parts(arm, items, base_dir, kind)
    defaults = {}
    for part, cols in parts:
        forces = getattr(getattr(part, "model", None), "max_isometric_forces", None)  # an OsimMomentArms
        if forces is not None:
            defaults.update({c: float(f) for c, f in zip(cols, forces) if not c.startswith("\x00")})
    return StudyMomentArms(parts, [a.name for _, a in acts], keys, defaults)


def with_model_limits(study: Study, model: StudyMomentArms | None) -> Study:
    """The study with every osim muscle that gives no limit at its model's pull-only box ``[0, F_max]`` [N]."""
    if model is None or all(a.limit is not None for a in study.actuators):
        return study
    acts = [a if a.limit is not None else
            a.model_copy(update={"limit": LimitSpec(lower=0.0, upper=model.default_limits[a.name])})
            for a in study.actuators]
    return study.model_copy(update={"actuators": acts})


def actuation_of(model: StudyMomentArms, arm: Arm, limits, names, speed_limits, key: str) -> Actuation:
    """The actuation of a design whose moment arms come from ``model`` (its actuators ``names``): the one call that
    hands a moment-arm model to :class:`~manipulability.actuation.Actuation` (``A(q)`` evaluated at each posture)."""
    sub = model.subset(names)
    make = getattr(sub, "actuation", None)
    if make is None:
        raise StudyError(key, "actuators whose moment arms change with posture (line, via_points, table, osim) need "
                              "manipulability's posture-dependent Actuation (MomentArmModel.actuation), which this "
                              "installation does not have yet")
    try:
        return make(arm, limits, names=tuple(names), speed_limits=speed_limits)
    except DesignError as e:
        raise StudyError(key, " ".join(str(e).split())) from None


def limit_unit(study: Study, names=None) -> str:
    """The unit of the limits of a study's actuators (``names`` only, if given): N m for joint torques (``joints``),
    N for forces (along a path: line, via_points, table, osim; or ``joints`` with ``unit: N``), ``N or N m`` when a
    design mixes them."""
    acts = [a for a in study.actuators if names is None or a.name in names]
    forces = {a.force for a in acts}
    if forces == {True}:
        return "N"
    if forces == {False} or not forces:
        return "N m"
    return "N or N m"
