r"""From a validated study to the objects a run needs: the arm, one :class:`~manipulability.Actuation` per design,
postures in radians, and the content hash.

Everything that needs the arm is checked here (joint and frame names, joint counts, joint limits, alignments that
leave a joint unactuated), so a study that resolves will run; errors are :class:`~optimize.study.errors.StudyError`
naming the key path.

**Designs.** The actuators' own limits form the ``base`` design (the default start of every design problem). The
reference designs (``designs:``) are evaluated side by side; if none is marked ``baseline: true`` (or named
``conventional``), a conventional arm is added: one mono-articular actuator per joint (:math:`A = I`), equal
symmetric limits with the same total output as the base design, :math:`c_{comp} = 1` (as the paper compares its
cases with :math:`L = \mathrm{diag}(1, 1)` at equal total output 2).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any
from xml.parsers import expat

import numpy as np
import pinocchio as pin

from manipulability._validate import MAX_ABS_ANGLE
from manipulability.actuation import Actuation
from manipulability.arms.base import Arm
from manipulability.arms.pinocchio_arm import PinocchioArm
from manipulability.arms.planar import PlanarArm
from manipulability.errors import DesignError, UnactuatedJointError
from optimize.design_space import DesignSpace
from optimize.evaluate import SINGULAR_CONDITION, singular_postures
from optimize.objectives import Objective

from .errors import StudyError, printable
from .muscles import StudyMomentArms, actuation_of, build_model, study_file, with_model_limits
from .postures import PostureSet, build_postures, check_within_limits
from .schema import (
    MAX_CAPACITY_SPREAD,
    NAME_PATTERN,
    RANGES,
    DesignSpec,
    LimitSpec,
    PlanarArmSpec,
    ProblemSpec,
    Study,
    UrdfArmSpec,
)

__all__ = ["Design", "ProblemPlan", "SizingPlan", "RequirementPlan", "ResolvedStudy", "resolve_study",
           "study_payload", "resolve_payload", "RESULTS_SCHEMA",
           "MAX_URDF_BYTES", "MAX_URDF_JOINTS", "MAX_URDF_DEPTH", "REDUCED_STARTS", "REDUCED_PARETO_POINTS"]

#: Version tag of results.json; part of the content hash so a new layout never skips a stale result.
RESULTS_SCHEMA = "actdesign.results/1"
#: Largest URDF file read [bytes].
MAX_URDF_BYTES = 8 << 20
#: Most ``<joint>`` elements of a URDF (pinocchio's recursive loader crashes the interpreter near 5,000; a real arm
#: has a few dozen); a URDF has at most one more ``<link>`` than joints.
MAX_URDF_JOINTS = 200
#: Deepest nesting of XML elements in a URDF (a real one nests about 5 deep).
MAX_URDF_DEPTH = 32
REDUCED_STARTS = 4  # two left IPOPT failing at both starts of the scale-free w_r problem of optimal_split_mfe
REDUCED_PARETO_POINTS = 3


@dataclass(frozen=True)
class Design:
    """A design evaluated by the study: the actuation, its ``c_comp`` and whether it is the conventional baseline."""

    name: str
    actuation: Actuation
    c_comp: float | str = 1.0  # a number, or the policy "inscribed" or "mvie"
    baseline: bool = False
    auto: bool = False
    description: str = ""
    #: the budget weight of each actuator where the design is the optimum of a problem with budget_weights: its
    #: shares are then of that weighted budget
    budget_weights: tuple[float, ...] | None = None


def weights_of(space) -> tuple[float, ...] | None:
    """The budget weights of a design space where they are not all 1 (None: shares of the plain total)."""
    if space is None:
        return None
    w = np.asarray(space.budget_weights, dtype=float)
    return tuple(w.tolist()) if np.any(w != 1.0) else None


@dataclass(frozen=True)
class ResolvedStudy:
    """A study ready to run.

    Attributes
    ----------
    name : study name (names the output folder).
    study : the validated :class:`~optimize.study.schema.Study` (angles as written, in degrees).
    arm : the arm model.
    posture_sets : each entry of ``postures`` in radians.
    q : (N, n) every posture [rad], the posture sets concatenated.
    base : the actuators with their own limits (start of the design problems).
    designs : the designs evaluated side by side, the baseline first.
    reduced : whether the study was shrunk for a quick run.
    content_hash : sha256 of the validated study (and URDF text, reduced flag, results schema).
    source : the study file, if any.
    urdf_xml : the URDF text of a URDF arm read from a file (sent to workers instead of the path).
    problems : the design problems, ready for :mod:`optimize.api`.
    skipped_index, skipped_q : singular postures dropped by ``evaluate.singular: skip``: their places in the
        postures as built (before dropping) and their angles (k, n) [rad]; empty otherwise.
    """

    name: str
    study: Study
    arm: Arm
    posture_sets: tuple[PostureSet, ...]
    q: np.ndarray
    base: Design
    designs: tuple[Design, ...]
    reduced: bool
    content_hash: str
    source: str | None = None
    urdf_xml: str | None = None
    problems: tuple["ProblemPlan", ...] = field(default_factory=tuple)
    skipped_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    skipped_q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def baseline(self) -> Design:
        """The design ratios are taken against (the conventional arm unless one is marked ``baseline``)."""
        return next(d for d in self.designs if d.baseline)

    def design(self, name: str) -> Design:
        """The design called ``name`` (a reference design or ``base``); ``KeyError`` if there is none."""
        for d in self.designs:
            if d.name == name:
                return d
        if name == self.base.name:
            return self.base
        raise KeyError(name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The arm's joint names, in its joint order."""
        return tuple(self.arm.joint_names)


# ----------------------------------------------------------------------------------------------------------------
def _read_urdf(path: Path) -> str:
    size = study_file(path, "arm.path", "URDF", missing=f"URDF file not found: {path}").st_size
    if size > MAX_URDF_BYTES:
        raise StudyError("arm.path", f"URDF file {path.name} has {size} bytes, more than the limit of "
                                     f"{MAX_URDF_BYTES} bytes")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_URDF_BYTES + 1)
    except OSError as e:
        raise StudyError("arm.path", f"cannot read URDF file {path.name}: {e.strerror or e}") from None
    if len(raw) > MAX_URDF_BYTES:
        raise StudyError("arm.path", f"URDF file {path.name} has more than the limit of {MAX_URDF_BYTES} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise StudyError("arm.path", f"URDF file {path.name} is not UTF-8 text (byte offset {e.start})") from None


class _native_stderr:
    """Capture what native code writes to file descriptor 2 while the block runs (``.text`` afterwards)."""

    def __enter__(self):
        sys.stderr.flush()
        self._file = tempfile.TemporaryFile()
        self._saved = os.dup(2)
        os.dup2(self._file.fileno(), 2)
        self.text = ""
        return self

    def __exit__(self, *exc):
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._file.seek(0)
        self.text = self._file.read(64 << 10).decode("utf-8", errors="replace")
        self._file.close()
        return False


def _prismatic(joint) -> bool:
    """Whether a pinocchio joint model is prismatic (its coordinate is a length [m], not an angle)."""
    return "Prismatic" in joint.shortname() or joint.shortname() in ("JointModelPX", "JointModelPY", "JointModelPZ")


def _check_moving_joints(model, tip_frame: str, where: str) -> None:
    """Every joint left movable is revolute (a study's postures are angles in degrees; a prismatic joint is locked,
    in metres) and the tip frame moves with at least one of them (``arm.path`` or ``arm.tip_frame`` names the fault)."""
    for jid in range(1, model.njoints):
        if _prismatic(model.joints[jid]):
            j = model.names[jid]
            raise StudyError("arm.path", f"{where}: joint {j} is prismatic; a study's postures, joint ranges and "
                                         f"waypoints are angles in degrees, so a prismatic joint must be locked at a "
                                         f"length (arm.locked_joints: {{{j}: <metres>}}); the Python API "
                                         "(PinocchioArm) takes it in metres")
    if model.frames[model.getFrameId(tip_frame)].parentJoint == 0:
        raise StudyError("arm.tip_frame", f"frame {tip_frame!r} of the {where} is not moved by any joint (it is "
                                          "fixed to the base); expected a frame on a link the joints move")


def _check_joint_limits(model, where: str) -> None:
    """No joint of a URDF model has its lower position limit above its upper one (``arm.path`` names the joint)."""
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        if joint.nq != 1:
            continue
        lo, hi = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
        if lo > hi:
            shown = f"{lo:g} > upper {hi:g} m" if _prismatic(joint) else \
                f"{lo:g} rad > upper {hi:g} rad ({np.rad2deg(lo):g} > {np.rad2deg(hi):g} deg)"
            raise StudyError("arm.path", f"{where}: joint {model.names[jid]} has crossed limits, <limit> lower "
                                         f"{shown}; expected lower <= upper")


def _lock_joints(model, locked: dict[str, float], where: str):
    """The model with ``locked`` joints held at their values (degrees for revolute joints, metres for prismatic) and
    removed: pinocchio's ``buildReducedModel``, whose inertias then include the bodies the locked joints carry."""
    names = list(model.names)[1:]
    q = pin.neutral(model)
    ids = []
    for j, v in locked.items():
        if j not in names:
            shown = ", ".join(names[:25]) + (", ..." if len(names) > 25 else "")
            raise StudyError(f"arm.locked_joints.{j}", f"unknown joint {j!r} in the {where}; joints are {shown}")
        jid = model.getJointId(j)
        joint = model.joints[jid]
        if joint.nq != 1:
            raise StudyError(f"arm.locked_joints.{j}", f"joint {j!r} has {joint.nq} coordinates; only one-coordinate "
                                                       "(revolute or prismatic) joints can be locked")
        prismatic = _prismatic(joint)
        value = float(v) if prismatic else float(np.deg2rad(v))
        lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
        if not lo <= value <= hi:
            unit, show_lo, show_hi = ("m", lo, hi) if prismatic else ("deg", np.rad2deg(lo), np.rad2deg(hi))
            raise StudyError(f"arm.locked_joints.{j}", f"value {v:g} {unit} is outside the joint's limits "
                                                       f"[{show_lo:g}, {show_hi:g}] {unit}")
        q[joint.idx_q] = value
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q)


def _robot_model(robot: str):
    """The pinocchio model of an example-robot-data robot (an optional package)."""
    try:
        import example_robot_data  # noqa: F401  (optional)
    except ImportError:
        raise StudyError("arm.robot", f"robot {robot!r} needs the example-robot-data package, which is not "
                                      "installed (pip install example-robot-data-loaders, or the project's "
                                      "[robots] extra); or give arm.path to a URDF file") from None
    try:
        return example_robot_data.load(robot).model
    except Exception as e:  # noqa: BLE001 - the package raises many kinds
        raise StudyError("arm.robot", f"example-robot-data cannot load {robot!r}: "
                                      f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from None


class _UrdfTooLarge(Exception):
    pass


def check_urdf_size(urdf_xml: str, where: str) -> int:
    """Read a URDF text with a streaming XML parser (expat: no tree, no entity declarations, no recursion) before
    pinocchio sees it; returns its number of joints.

    Raises
    ------
    StudyError
        (``arm.path``) when the text is not XML, declares entities, nests deeper than :data:`MAX_URDF_DEPTH`, has
        more than :data:`MAX_URDF_JOINTS` joints (or one link more), a link's mass or inertia a study cannot
        compute with (:func:`_inertial_problem`), a joint's origin or a moving joint's axis
        (:func:`_placement_problem`), or xacro (``<xacro:...>`` elements, ``${...}`` in attributes; comments aside).
    """
    parser = expat.ParserCreate()
    counts = {"joint": 0, "link": 0}
    caps = {"joint": MAX_URDF_JOINTS, "link": MAX_URDF_JOINTS + 1}
    stack: list[str] = []
    link = [""]
    kind = [""]  # the type of the joint being read

    def start(name, attrs):
        stack.append(name)
        if name.startswith("xacro:") or any("${" in str(v) for v in attrs.values()):
            raise _UrdfTooLarge(f"{where} is a xacro file (it has <xacro:...> elements or ${{...}} expressions, line "
                                f"{parser.CurrentLineNumber}), not a URDF; expand it first (xacro model.urdf.xacro "
                                "> model.urdf) and give the expanded file")
        if len(stack) > MAX_URDF_DEPTH:
            raise _UrdfTooLarge(f"{where} nests XML elements deeper than {MAX_URDF_DEPTH} levels (line "
                                f"{parser.CurrentLineNumber}); a URDF needs about 5")
        if len(stack) == 2 and name in counts:
            counts[name] += 1
            link[0] = str(attrs.get("name", "?"))
            kind[0] = str(attrs.get("type", ""))
        if len(stack) == 4 and stack[1] == "link" and stack[2] == "inertial":
            problem = _inertial_problem(name, attrs) or _placement_problem(name, attrs)
            if problem:
                raise _UrdfTooLarge(f"{where}: link {link[0]} has {problem} (line {parser.CurrentLineNumber})")
        if len(stack) == 3 and stack[1] == "joint":
            problem = _placement_problem(name, attrs) if name == "origin" or kind[0] != "fixed" else None
            if problem:
                raise _UrdfTooLarge(f"{where}: joint {link[0]} has {problem} (line {parser.CurrentLineNumber})")

    def end(_name):
        stack.pop()

    def entity(*_):
        raise _UrdfTooLarge(f"{where} declares XML entities (<!ENTITY>, line {parser.CurrentLineNumber}); a URDF "
                            "needs none and they are refused")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.EntityDeclHandler = entity
    try:
        parser.Parse(urdf_xml, True)
    except _UrdfTooLarge as e:
        raise StudyError("arm.path", str(e)) from None
    except expat.ExpatError as e:
        raise StudyError("arm.path", f"{where} does not parse: not XML ({expat.errors.messages[e.code]}, line "
                                     f"{e.lineno}, column {e.offset + 1})") from None
    for name, count in counts.items():
        if count > caps[name]:
            raise StudyError("arm.path", f"{where} has {count} {name}s, more than the limit of {caps[name]}: a model "
                                         "this large is refused before it is loaded into pinocchio")
    return counts["joint"]


def _mimic_joints(urdf_xml: str) -> dict[str, str]:
    """The joints of a URDF (checked by :func:`check_urdf_size`) that ``<mimic>`` another: ``{joint: leader}``."""
    parser = expat.ParserCreate()
    out: dict[str, str] = {}
    stack: list[tuple[str, str]] = []

    def start(name, attrs):
        stack.append((name, str(attrs.get("name", ""))))
        if name == "mimic" and len(stack) == 3 and stack[1][0] == "joint":
            out[stack[1][1]] = str(attrs.get("joint", "?"))

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda _name: stack.pop()
    parser.Parse(urdf_xml, True)
    return out


def _tree_problem(urdf_xml: str) -> str | None:
    """Why the joints of a URDF (checked by :func:`check_urdf_size`) do not form a tree, or ``None``: a link that is
    the child of two joints (a closed loop, which a URDF cannot hold)."""
    parser = expat.ParserCreate()
    parents: dict[str, list[str]] = {}
    stack: list[tuple[str, str]] = []

    def start(name, attrs):
        stack.append((name, str(attrs.get("name", ""))))
        if name == "child" and len(stack) == 3 and stack[1][0] == "joint":
            parents.setdefault(str(attrs.get("link", "")), []).append(stack[1][1])

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda _name: stack.pop()
    parser.Parse(urdf_xml, True)
    for link, joints in parents.items():
        if len(joints) > 1:
            named = ", ".join(printable(j, 80) for j in joints[:4])
            return (f"link {printable(link, 80)} is the child of {len(joints)} joints ({named}): "
                    "the links and joints of a URDF form a tree, each link with one parent joint (a closed loop "
                    "cannot be modelled; model its actuators as one that spans the loop's joints)")
    return None


def _parser_errors(text: str) -> list[str]:
    """The error lines urdfdom wrote (``Error:   <message>``, each followed by an ``at line ... in <source>`` line)."""
    return [ln.strip().removeprefix("Error:").strip() for ln in text.splitlines()
            if ln.strip().startswith("Error:") and ln.strip().removeprefix("Error:").strip()]


def _urdf_model(urdf_xml: str, where: str):
    """The pinocchio model of a URDF text; a parse error is one line (urdfdom's own text on fd 2 is kept off).

    urdfdom also reports some errors without failing (an inertial it cannot read leaves its link massless): those
    are refused as well, with urdfdom's message."""
    check_urdf_size(urdf_xml, where)
    try:
        with _native_stderr() as native:  # urdfdom prints its parse errors on fd 2: keep stderr one line
            model = pin.buildModelFromXML(urdf_xml)
    except Exception as e:  # noqa: BLE001 - pinocchio raises ValueError/RuntimeError with long texts
        tree = _tree_problem(urdf_xml)  # urdfdom's text for a loop names a body it has, as missing
        if tree:
            raise StudyError("arm.path", f"{where}: {tree}") from None
        detail = [ln.strip().removeprefix("Error:").strip() for ln in native.text.splitlines() if ln.strip()]
        first = detail[0] if detail else (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise StudyError("arm.path", f"{where} does not parse: {first[:200]}") from None
    errors = _parser_errors(native.text)
    if errors:
        raise StudyError("arm.path", f"{where} does not parse: {'; '.join(errors)[:300]} (urdfdom)")
    return model


#: The components of a URDF ``<inertia>`` element [kg m^2].
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _inertial_problem(element: str, attrs) -> str | None:
    r"""What a study cannot compute with in one element of a link's ``<inertial>`` (``mass`` or ``inertia``), or None.

    A mass is 0 (a massless link) or within the schema's mass range (:data:`~optimize.study.schema.RANGES`,
    :math:`10^{-6} \le m \le 10^{6}` kg); an inertia's components are finite, the diagonal ones non-negative, each of
    magnitude at most :math:`m_{max} l_{max}^2` (the largest mass at the longest link length). Values that are not
    numbers are left to urdfdom, whose message :func:`_urdf_model` reports."""
    mass, length = RANGES["mass"], RANGES["length"]
    inertia_max = mass.hi * length.hi ** 2

    def number(name):
        try:
            return float(attrs.get(name, "0"))
        except ValueError:
            return None  # not a number: urdfdom reports it

    if element == "mass":
        m = number("value")
        if m is not None and not (m == 0 or mass.lo <= m <= mass.hi):
            return f"mass {m:g} kg; expected 0 or a mass from {mass.lo:g} to {mass.hi:g} kg"
    elif element == "inertia":
        for k in _INERTIA_KEYS:
            v = number(k)
            diagonal = k[1] == k[2]
            if v is not None and (not np.isfinite(v) or abs(v) > inertia_max or (diagonal and v < 0)):
                return (f"inertia {k} = {v:g} kg m^2; expected a finite {'non-negative ' if diagonal else ''}value of "
                        f"magnitude at most {inertia_max:g} kg m^2")
    return None


def _placement_problem(element: str, attrs) -> str | None:
    """What a study cannot compute with in a joint's (or a link's centre of mass') ``<origin xyz>`` (an offset longer
    than the schema's longest link length, :data:`~optimize.study.schema.RANGES`) or a joint's ``<axis xyz>`` (zero:
    pinocchio keeps such a joint, which then moves nothing), or None. Values that are not three numbers are left to
    urdfdom."""
    if element not in ("origin", "axis") or "xyz" not in attrs:
        return None
    try:
        xyz = np.array([float(v) for v in str(attrs["xyz"]).split()])
    except ValueError:
        return None
    if xyz.shape != (3,) or not np.all(np.isfinite(xyz)):
        return None
    longest = RANGES["length"].hi
    if element == "origin" and np.abs(xyz).max() > longest:
        return f"origin xyz {attrs['xyz']}; expected an offset of at most {longest:g} m along each axis"
    if element == "axis" and not np.any(xyz):
        return "axis xyz 0 0 0; expected a non-zero axis (a joint about no axis moves nothing)"
    return None


def _build_urdf_arm(spec: UrdfArmSpec, base_dir: Path | None, urdf_xml: str | None):
    if spec.path is None:  # the schema gives exactly one of path and robot
        model, where = _robot_model(str(spec.robot)), f"robot {spec.robot}"
    else:
        if urdf_xml is None:
            p = Path(spec.path)
            if not p.is_absolute():
                p = (base_dir or Path.cwd()) / p
            urdf_xml = _read_urdf(p)
        where = f"URDF {spec.path}"  # as the study file names it: two models of one name in two folders differ
        model = _urdf_model(urdf_xml, where)
        _check_joint_limits(model, where)
        free = {j: leader for j, leader in _mimic_joints(urdf_xml).items() if j not in (spec.locked_joints or {})}
        if free:  # pinocchio's URDF reader drops the coupling: the joint would move on its own
            j, leader = next(iter(free.items()))
            raise StudyError("arm.path", f"{where}: joint {j} mimics joint {leader} (<mimic>), a coupling actdesign "
                                         "does not model (each joint would move on its own); lock it "
                                         "(arm.locked_joints), or remove the <mimic> and couple the joints by an "
                                         "actuator that spans both")
    if spec.locked_joints:
        model = _lock_joints(model, spec.locked_joints, where)
    if model.nv == 0:
        if spec.locked_joints:
            raise StudyError("arm.locked_joints", f"locking {', '.join(spec.locked_joints)} leaves the {where} no "
                                                  "movable joints")
        raise StudyError("arm.path", f"{where} has no movable joints")
    if not model.existFrame(spec.tip_frame):
        frames = [f.name for f in model.frames if f.name != "universe"]
        shown = ", ".join(frames[:25]) + (", ..." if len(frames) > 25 else "")
        raise StudyError("arm.tip_frame", f"frame {spec.tip_frame!r} is not in the {where}; frames are {shown}")
    _check_moving_joints(model, spec.tip_frame, where)
    for name in model.names[1:]:  # reports and indices.csv name the joints: one line each
        if printable(name) != name:
            raise StudyError("arm.path" if spec.path is not None else "arm.robot",
                             f"{where}: joint name {printable(name, 80)} holds a control character (a newline, a tab, "
                             "...); rename the joint in the URDF")
    try:
        arm = PinocchioArm(model, spec.tip_frame, task=spec.task, gravity=np.array(spec.gravity))
    except DesignError as e:
        raise StudyError("arm", str(e)) from None
    return arm, urdf_xml


def _build_arm(study: Study, base_dir: Path | None, urdf_xml: str | None):
    spec = study.arm
    if isinstance(spec, PlanarArmSpec):
        if len(spec.lengths) < 2:
            raise StudyError("arm.lengths", f"a planar arm needs at least 2 links, got {len(spec.lengths)}: its task "
                                            "is planar (2 rows, x and y), and one joint moves the tip along one "
                                            "direction only, so every posture is singular")
        try:
            arm = PlanarArm(spec.lengths, spec.masses, gravity=spec.gravity)
        except DesignError as e:
            raise StudyError("arm", str(e)) from None
        for j in spec.joint_limits or {}:
            if j not in arm.joint_names:
                raise StudyError(f"arm.joint_limits.{j}", f"unknown joint {j!r}; joints of the arm are "
                                                          f"{', '.join(arm.joint_names)}")
        return arm, None
    return _build_urdf_arm(spec, base_dir, urdf_xml)


def _column(arm: Arm, joints: dict[str, float], key: str) -> np.ndarray:
    col = np.zeros(arm.n_joints)
    names = list(arm.joint_names)
    for j, c in joints.items():
        if j not in names:
            shown = ", ".join(names[:20]) + (", ..." if len(names) > 20 else "")
            raise StudyError(f"{key}.{j}", f"unknown joint {j!r}; joints of the arm are {shown}")
        col[names.index(j)] = c
    return col


def _limits(specs) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Actuation limits from LimitSpecs: one array if all symmetric, else (lower, upper)."""
    if all(s.value is not None for s in specs):
        return np.array([s.value for s in specs])
    boxes = [s.box for s in specs]
    return np.array([lo for lo, _ in boxes]), np.array([hi for _, hi in boxes])


def _actuation(arm: Arm, columns: list[np.ndarray], limit_specs, names, key: str, speeds=None) -> Actuation:
    speed_limits = None
    if speeds is not None and any(v is not None for v in speeds):
        if any(v is None for v in speeds):
            missing = names[[v is None for v in speeds].index(True)]
            raise StudyError(key, f"actuator {missing} has no speed_limit; give a speed limit to every actuator "
                                  "or to none")
        speed_limits = np.array(speeds, dtype=float)
    A = np.column_stack(columns)
    _check_capacity_spread(A, limit_specs, names, key)
    try:
        return Actuation(A, _limits(limit_specs), names=names, speed_limits=speed_limits)
    except UnactuatedJointError as e:  # name the joints (every study limit has a positive range)
        dead = [j for j, row in zip(arm.joint_names, A) if not np.any(row != 0)]
        if not dead:
            raise StudyError(key, str(e)) from None
        them = "them" if len(dead) > 1 else "it"
        hint = "" if isinstance(arm, PlanarArm) else f", or lock {them} (arm.locked_joints)"
        raise StudyError(key, f"no actuator spans joint{'s' if len(dead) > 1 else ''} {', '.join(dead)}; add "
                              f"an actuator on {them}{hint}") from None
    except DesignError as e:
        raise StudyError(key, str(e)) from None


def _check_capacity_spread(A: np.ndarray, limit_specs, names, key: str) -> None:
    """Refuse a design whose actuators' capacities (half-range times the length of the coefficient column) differ by
    more than :data:`~optimize.study.schema.MAX_CAPACITY_SPREAD`: the paper's ellipsoid, whose factor holds the
    inverse limits, loses its precision beyond (at 1e8 its long axis is infinite)."""
    capacity = np.array([s.half_range for s in limit_specs]) * np.linalg.norm(A, axis=0)
    big, small = int(np.argmax(capacity)), int(np.argmin(capacity))
    idle = np.flatnonzero(np.linalg.norm(A, axis=0) == 0)
    if idle.size:  # a zero column: the actuator drives no joint
        raise StudyError(key, f"actuator {names[int(idle[0])]} drives no joint in this design (its column of moment "
                              "arms is 0); expected at least one non-zero moment arm, or leave it out of the design")
    if capacity[big] > MAX_CAPACITY_SPREAD * capacity[small]:
        raise StudyError(key, f"actuator {names[small]}'s capacity (limit times moment arm, {capacity[small]:.3g}) is "
                              f"{capacity[big] / capacity[small]:.3g} times smaller than {names[big]}'s "
                              f"({capacity[big]:.3g}); within one design they may differ by a factor of at most "
                              f"{MAX_CAPACITY_SPREAD:g} (the representable range of a study)")


def _own_limit(a) -> LimitSpec:
    """An actuator's own limit (an osim muscle's default is filled in by :func:`with_model_limits`)."""
    if a.limit is None:  # pragma: no cover - resolve_study fills every default first
        raise StudyError("actuators", f"actuator {a.name} has no limit")
    return a.limit


def _varying(study: Study, names) -> list[str]:
    """The actuators among ``names`` whose moment arms change with posture (line, via_points, table, osim)."""
    by_name = {a.name: a for a in study.actuators}
    return [a for a in names if not by_name[a].constant]


def _model_design(arm: Arm, study: Study, model: StudyMomentArms, names, limit_specs, key: str) -> Actuation:
    """The actuation of actuators ``names`` of which some have posture-dependent moment arms."""
    by_name = {a.name: a for a in study.actuators}
    speeds = [by_name[a].speed_limit for a in names]
    if any(v is not None for v in speeds) and any(v is None for v in speeds):
        missing = names[[v is None for v in speeds].index(True)]
        raise StudyError(key, f"actuator {missing} has no speed_limit; give a speed limit to every actuator or to "
                              "none")
    speed_limits = None if all(v is None for v in speeds) else np.array(speeds, dtype=float)
    return actuation_of(model, arm, _limits(limit_specs), list(names), speed_limits, key)


def _design(arm: Arm, study: Study, i: int, d: DesignSpec, model: StudyMomentArms | None = None) -> Design:
    key = f"designs[{i}]"
    by_name = {a.name: a for a in study.actuators}
    names = d.actuators if d.actuators is not None else [a.name for a in study.actuators]
    varying = _varying(study, names)
    if model is not None and varying:
        if d.alignment is not None:
            raise StudyError(f"{key}.alignment", f"design {d.name} has actuators whose moment arms change with "
                                                 f"posture ({', '.join(varying)}): their alignment comes from their "
                                                 "paths, tables or models and cannot be overridden")
        limits = _design_limits(study, d, names, key)
        return Design(d.name, _model_design(arm, study, model, names, limits, key), d.c_comp, d.baseline, False,
                      d.description)
    cols = [_column(arm, by_name[a].joints or {}, f"actuators[{[x.name for x in study.actuators].index(a)}].joints")
            for a in names]
    if isinstance(d.alignment, list):
        if len(d.alignment) != arm.n_joints:
            raise StudyError(f"{key}.alignment", f"expected {arm.n_joints} rows (one per joint: "
                                                 f"{', '.join(arm.joint_names)}), got {len(d.alignment)}")
        A = np.array(d.alignment, dtype=float)
        cols = [A[:, j] for j in range(A.shape[1])]
    elif isinstance(d.alignment, dict):
        for a, joints in d.alignment.items():
            cols[names.index(a)] = _column(arm, joints, f"{key}.alignment.{a}")
    limits = _design_limits(study, d, names, key)
    act = _actuation(arm, cols, limits, names, key, [by_name[a].speed_limit for a in names])
    return Design(d.name, act, d.c_comp, d.baseline, False, d.description)


def _design_limits(study: Study, d: DesignSpec, names, key: str) -> list[LimitSpec]:
    """The limit of each of a design's actuators ``names``: the design's, else the actuator's own. A number (a
    symmetric limit) for an actuator whose own limit is one-sided (a pull-only cable or muscle, lower >= 0, or a
    push-only one, upper <= 0) is refused: it would silently let it push (pull) too."""
    by_name = {a.name: a for a in study.actuators}
    for a, given in (d.limits or {}).items():
        own = _own_limit(by_name[a])
        if given.value is None or own.value is not None or own.lower is None or own.upper is None:
            continue
        if own.lower >= 0 or own.upper <= 0:
            unit = "N" if by_name[a].force else "N m"
            v = f"{given.value:g}"
            one_sided = f"{{lower: 0, upper: {v}}}" if own.lower >= 0 else f"{{lower: -{v}, upper: 0}}"
            raise StudyError(f"{key}.limits.{a}", f"{a} is {'pull' if own.lower >= 0 else 'push'}-only (its limit is "
                                                  f"lower {own.lower:g}, upper {own.upper:g} {unit}), but the number "
                                                  f"{v} is a symmetric limit [-{v}, {v}] {unit} that would make it "
                                                  f"push and pull; expected a box: {one_sided} for this design, or "
                                                  f"{{lower: -{v}, upper: {v}}} if it really is two-sided here")
    return [(d.limits or {}).get(a, _own_limit(by_name[a])) for a in names]


def _conventional(arm: Arm, total: float) -> Design:
    n = arm.n_joints
    names = tuple(f"mono_{j}" for j in arm.joint_names)
    act = Actuation.conventional(np.full(n, total / n), names=names)
    return Design("conventional", act, 1.0, True, True,
                  f"one actuator per joint (A = I), equal limits {total / n:.6g} each: the same total output "
                  f"{total:.6g} as the base design, c_comp = 1 (added automatically)")


def study_files(study: Study, base_dir: Path | None) -> dict[str, Path]:
    """Every file a study reads besides its URDF (whose text :func:`content_hash` takes as it was read), under its
    key: moment-arm tables (``actuators[i].table.file``), OpenSim models (``actuators[i].osim.file``) and trajectory
    files (``optimize[i].requirements.trajectories[j].file``); paths relative to ``base_dir`` (the study's folder)
    or, without one, to the working folder."""
    def place(name: str) -> Path:
        p = Path(name)
        return p if p.is_absolute() else (base_dir or Path.cwd()) / p

    out: dict[str, Path] = {}
    for i, a in enumerate(study.actuators):
        for kind, ref in (("table", a.table), ("osim", a.osim)):
            if ref is not None:
                out[f"actuators[{i}].{kind}.file"] = place(ref.file)
    for i, p in enumerate(study.optimize):
        for j, t in enumerate(p.requirements.trajectories if p.requirements is not None else ()):
            if t.file is not None:
                out[f"optimize[{i}].requirements.trajectories[{j}].file"] = place(t.file)
    return out


def _file_digests(files: dict[str, Path]) -> dict[str, str]:
    """sha256 of the bytes of each file, under its key."""
    out = {}
    for key, path in files.items():
        digest = hashlib.sha256()
        try:
            with open(path, "rb") as fh:
                while chunk := fh.read(1 << 20):
                    digest.update(chunk)
        except OSError as e:
            raise StudyError(key, f"cannot read {path.name}: {e.strerror or type(e).__name__}") from None
        out[key] = digest.hexdigest()
    return out


def content_hash(study: Study, urdf_xml: str | None, reduced: bool, name: str,
                 files: dict[str, str] | None = None) -> str:
    """sha256 of the validated study: what a result depends on (not comments, key order or number spelling), with
    the URDF text and the sha256 of every other file the study reads (``files``: key -> digest, see
    :func:`study_files`; a study that reads none hashes as before there was this entry)."""
    try:
        pkg = version("actdesign")
    except PackageNotFoundError:  # not installed as a distribution
        pkg = "unknown"
    doc = {
        "results_schema": RESULTS_SCHEMA,
        "actdesign": pkg,
        "name": name,
        "reduced": bool(reduced),
        "study": study.model_dump(mode="json"),
        "urdf_sha256": hashlib.sha256(urdf_xml.encode()).hexdigest() if urdf_xml is not None else None,
    }
    if files:
        doc["files_sha256"] = dict(sorted(files.items()))
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _name(study: Study, source: Path | None) -> str:
    if study.name is not None:
        return study.name
    if source is None:
        return "study"
    stem = Path(source).stem
    if not NAME_PATTERN.match(stem):
        raise StudyError("name", f"the file name {stem!r} is not a valid study name (letters, digits, _ . -); give "
                                 "name: in the file")
    return stem


def resolve_study(study: Study, *, source: Path | str | None = None, reduced: bool = False,
                  urdf_xml: str | None = None) -> ResolvedStudy:
    """Resolve a validated study against its arm (see the module docstring)."""
    source = Path(source) if source is not None else None
    base_dir = source.parent if source is not None else None
    name = _name(study, source)
    arm, urdf_xml = _build_arm(study, base_dir, urdf_xml)
    planar_limits = study.arm.joint_limits if isinstance(study.arm, PlanarArmSpec) else None

    names = [a.name for a in study.actuators]
    model = build_model(arm, study, base_dir)
    study = with_model_limits(study, model)
    found = _Problems()  # the checks that do not build on each other all run: a file's problems come together
    if model is None:
        cols = [found.run(_column, arm, a.joints or {}, f"actuators[{i}].joints")
                for i, a in enumerate(study.actuators)]
        base_act = found.after(_actuation, arm, cols, [_own_limit(a) for a in study.actuators], names, "actuators",
                               [a.speed_limit for a in study.actuators])
    else:
        base_act = _model_design(arm, study, model, names, [_own_limit(a) for a in study.actuators], "actuators")
    found.run(_check_candidates, arm, study)
    built = not found.problems  # the designs build on the actuators (and a candidate's fault is named as its own)
    designs = [found.run(_design, arm, study, i, d, model) if built else None for i, d in enumerate(study.designs)]
    postures = found.run(_postures, arm, study, reduced, planar_limits)
    found.run(_check_figures, arm, study, planar_limits)
    found.check()
    base = Design("base", base_act, 1.0, False, False, "the actuators with their own limits")
    forces = any(a.force for a in study.actuators)  # muscles or tendons: no automatic conventional arm of torques
    base, designs = _with_baseline(arm, study, base, designs, forces=forces)

    if "velocity" in study.evaluate.measures:
        for d in designs:
            if d.actuation.speed_limits is None:
                raise StudyError("evaluate.measures", f"the velocity measure needs a speed_limit on every actuator; "
                                                      f"design {d.name} has none")
    posture_sets, skipped, skipped_q, q = postures
    if model is not None:
        model.check(arm, q)
    if forces:
        _check_figure_designs(study, designs)
    # where each posture of the run sits among the postures as written (objective weights are given per those)
    offset, parts = 0, []
    for ps in posture_sets:
        parts.append(offset + (ps.kept if ps.kept is not None else np.arange(ps.q.shape[0])))
        offset += ps.full_count
    weights_index = np.concatenate(parts)
    plans = _plan_problems(arm, study, base, designs, offset, weights_index, reduced, base_dir)
    _check_trajectory_figures(study, plans)

    return ResolvedStudy(name=name, study=study, arm=arm, posture_sets=posture_sets, q=q, base=base,
                         designs=tuple(designs), reduced=reduced,
                         content_hash=content_hash(study, urdf_xml, reduced, name,
                                                   _file_digests(study_files(study, base_dir))),
                         source=str(source) if source is not None else None, urdf_xml=urdf_xml,
                         problems=plans, skipped_index=skipped, skipped_q=skipped_q)


class _Problems:
    """The problems of checks that do not build on each other, gathered so that one :class:`StudyError` names them
    all (a check's refusal of the arm's or the library's, a :class:`DesignError`, keeps its message, with no key)."""

    def __init__(self):
        self.problems: list[tuple[str, str]] = []

    def run(self, check, *args):
        """``check(*args)``, or ``None`` with its problems kept."""
        try:
            return check(*args)
        except StudyError as e:
            self.problems.extend(e.problems)
        except DesignError as e:
            self.problems.append(("", " ".join(str(e).split())))
        return None

    def after(self, check, *args):
        """``check(*args)`` where every check so far passed (else ``None``: it builds on them)."""
        return None if self.problems else self.run(check, *args)

    def check(self) -> None:
        """Raise the problems gathered, if any."""
        if self.problems:
            raise StudyError.of(self.problems)


def _with_baseline(arm: Arm, study: Study, base: Design, designs: list, *, forces: bool):
    """The study's designs with exactly one baseline, first: the one marked, else a design called conventional, else
    an automatic conventional arm of the base's total (joint torques), or, where any actuator gives a force (a
    muscle, a tendon), the base design itself (forces [N] and joint torques [N m] have no common total). Returns
    ``(base, designs)``."""
    if not any(d.baseline for d in designs):
        conv = [k for k, d in enumerate(designs) if d.name == "conventional"]
        if conv:
            d = designs[conv[0]]
            designs[conv[0]] = Design(d.name, d.actuation, d.c_comp, True, False, d.description)
        elif forces:
            own = [k for k, d in enumerate(designs) if d.name == base.name]
            if own:  # the file's own design named base is the baseline
                d = designs[own[0]]
                designs[own[0]] = Design(d.name, d.actuation, d.c_comp, True, False, d.description)
            elif study.designs:
                designs.insert(0, Design(base.name, base.actuation, 1.0, True, False, base.description))
            else:
                base = Design(base.name, base.actuation, 1.0, True, False, base.description)
                designs.append(base)
        else:
            designs.insert(0, _conventional(arm, base.actuation.total_output))
            if not study.designs:
                designs.append(base)
    if not study.designs and len(designs) == 1 and designs[0].name != base.name:
        designs.append(base)
    designs.sort(key=lambda d: not d.baseline)  # baseline first, the rest in file order
    return base, designs


def check_angle_range(arm: Arm, posture_sets) -> None:
    """Every posture angle is within the representable range, :data:`~manipulability._validate.MAX_ABS_ANGLE` rad
    (an angle beyond it has no precision left for its sine and cosine); else a :class:`StudyError` naming the posture
    set's key and the angle in degrees, as written."""
    for ps in posture_sets:
        bad = np.argwhere(~(np.abs(ps.q) <= MAX_ABS_ANGLE))
        if bad.size:
            p, j = (int(v) for v in bad[0])
            written = int(ps.kept[p]) if ps.kept is not None else p
            key = f"{ps.key}.angles[{written}][{j}]" if ps.kind == "list" else f"{ps.key} (posture {written})"
            raise StudyError(key, _beyond_angle_range(arm, j, float(np.rad2deg(ps.q[p, j]))))


def _beyond_angle_range(arm: Arm, j: int, degrees: float) -> str:
    """The refusal of joint ``j`` at an angle beyond :data:`~manipulability._validate.MAX_ABS_ANGLE`, in degrees."""
    return (f"joint {arm.joint_names[j]} at {degrees:g} deg is beyond the representable range of angles, "
            f"+-{np.rad2deg(MAX_ABS_ANGLE):g} deg ({MAX_ABS_ANGLE:g} rad)")


def _postures(arm: Arm, study: Study, reduced: bool, planar_limits):
    """The study's posture sets in radians (singular ones dropped under ``evaluate.singular: skip``), the dropped
    ones' places and angles, and every posture (N, n) [rad]."""
    posture_sets = tuple(build_postures(arm, study.postures, seed=study.seed, reduced=reduced,
                                        planar_limits=planar_limits))
    check_angle_range(arm, posture_sets)
    skipped = np.zeros(0, dtype=int)
    skipped_q = np.zeros((0, arm.n_joints))
    if study.evaluate.singular == "skip":
        posture_sets, skipped, skipped_q = _drop_singular(arm, posture_sets)
    q = np.concatenate([p.q for p in posture_sets], axis=0)
    q.setflags(write=False)
    return posture_sets, skipped, skipped_q, q


def _check_figure_designs(study: Study, designs: list[Design]) -> None:
    """A figure of a study with force actuators (muscles, tendons) draws designs it has: there is no automatic
    conventional arm (the schema admits one by name, not knowing the actuators' kinds)."""
    have = [d.name for d in designs]
    for i, f in enumerate(study.figures):
        for j, name in enumerate(f.designs or []):
            if name not in have and not name.startswith(("optimum_", "sized_")):
                raise StudyError(f"figures[{i}].designs[{j}]", f"unknown design {name!r}; a study with force actuators "
                                                               "(muscles, tendons) has no automatic conventional "
                                                               f"arm; designs are {', '.join(have)}")


def _check_trajectory_figures(study: Study, plans) -> None:
    """A torques or torque_speed figure that names a trajectory names one of its sizing problem's trajectories."""
    for i, f in enumerate(study.figures):
        if f.trajectory is None:
            continue
        plan = next((p for p in plans if (p.name == f.problem if f.problem else p.sizing is not None)), None)
        names = [r.name for r in (plan.sizing.requirements if plan is not None and plan.sizing else ())
                 if r.kind == "trajectory"]
        if f.trajectory not in names:
            raise StudyError(f"figures[{i}].trajectory", f"unknown trajectory {f.trajectory!r}; the trajectories "
                                                         f"of problem {plan.name if plan else '?'}: "
                                                         f"{', '.join(names) or 'none'}")


def _drop_singular(arm: Arm, posture_sets):
    """The posture sets without their singular postures (``evaluate.singular: skip``), the places of the dropped ones
    among all postures as built, and their angles [rad]."""
    q = np.concatenate([p.q for p in posture_sets], axis=0)
    bad = singular_postures(arm.posture_data(q), SINGULAR_CONDITION)
    if bad.size == q.shape[0]:
        raise StudyError("evaluate.singular", f"every posture is singular (Jacobian condition number > "
                                              f"{SINGULAR_CONDITION:g}): nothing is left once they are skipped")
    if not bad.size:
        return posture_sets, bad, q[:0]
    out, offset = [], 0
    for ps in posture_sets:
        n = ps.q.shape[0]
        keep = np.setdiff1d(np.arange(n), bad[(bad >= offset) & (bad < offset + n)] - offset)
        offset += n
        q_kept = np.ascontiguousarray(ps.q[keep])
        q_kept.setflags(write=False)
        full_index = ps.kept[keep] if ps.kept is not None else keep
        out.append(PostureSet(ps.kind, q_kept, ps.key, full_index, ps.full_count))
    skipped_q = q[bad].copy()
    skipped_q.setflags(write=False)
    return tuple(out), bad, skipped_q


def _check_figure_angles(arm: Arm, posture, key: str) -> None:
    """A figure's posture [deg] is within the representable range of angles (named in degrees, with its key)."""
    for j, v in enumerate(posture):
        if not abs(v) <= np.rad2deg(MAX_ABS_ANGLE):
            raise StudyError(f"{key}[{j}]", _beyond_angle_range(arm, j, v))


def _check_figure_posture(arm: Arm, posture, key: str) -> None:
    """A figure's posture [deg] is not singular: its sets would be unbounded (MFE) or flat (DME, IME), and the
    figure, drawn after every design problem, would fail the whole run."""
    cond = float(arm.posture_data(np.deg2rad(np.array([posture], dtype=float))).condition[0])
    if not cond <= SINGULAR_CONDITION:
        shown = ", ".join(f"{v:g}" for v in posture)
        raise StudyError(key, f"the posture ({shown}) deg is singular (Jacobian condition number "
                              f"{'inf' if not np.isfinite(cond) else f'{cond:.3g}'} > {SINGULAR_CONDITION:g}): its "
                              "force set is unbounded and its acceleration sets flat; choose another posture")


def _check_polytope3d(arm: Arm, f, key: str, drawn: int, planar_limits) -> None:
    """A polytope3d figure draws a 3-D task at a posture of the arm, at most 6 designs."""
    if arm.task_dim != 3:
        raise StudyError(f"{key}.kind", f"a polytope3d figure draws a 3-D task (arm.task: position), the arm has "
                                        f"{arm.task_dim} task rows")
    if len(f.posture or []) != arm.n_joints:
        raise StudyError(f"{key}.posture", f"expected {arm.n_joints} joint angles [deg], got {len(f.posture or [])}")
    _check_figure_angles(arm, f.posture or [], f"{key}.posture")
    check_within_limits(arm, np.deg2rad([f.posture or []]), f"{key}.posture", planar_limits)
    _check_figure_posture(arm, f.posture or [], f"{key}.posture")
    if drawn > 6:
        raise StudyError(f"{key}.designs", f"a polytope3d figure draws at most 6 designs side by side; the study has "
                                           f"{drawn - 1}: list the ones to draw in {key}.designs")


def _check_figures(arm: Arm, study: Study, planar_limits) -> None:
    """Every requested figure can be drawn for this arm and study (what the schema cannot know: the arm's task and
    joints, the kinds of problems), else a :class:`StudyError` naming the figure's key; ``actdesign check`` runs
    this, so no requested figure is silently left out of a run."""
    from manipulability.vocabulary import TORQUE_MEASURES

    planar2 = isinstance(arm, PlanarArm) and arm.n_joints == 2
    torque = ", ".join(TORQUE_MEASURES)
    for i, f in enumerate(study.figures):
        key = f"figures[{i}]"
        drawn = len(f.designs) if f.designs else len(study.designs) + 1  # + the automatic conventional arm
        if f.kind == "capability":
            if arm.task_dim != 2:
                raise StudyError(f"{key}.kind", f"a capability figure draws a planar task (2 rows), the arm has "
                                                f"{arm.task_dim}" + ("; for a 3-D task use kind: polytope3d (the exact "
                                                                     "3-D sets at one posture, a panel per design)"
                                                                     if arm.task_dim == 3 else ""))
            if f.measure not in TORQUE_MEASURES:
                raise StudyError(f"{key}.measure", f"a capability figure draws the sets of {torque}, got "
                                                   f"{f.measure}")
            posture = f.posture or []
            if len(posture) != arm.n_joints:
                raise StudyError(f"{key}.posture", f"expected {arm.n_joints} joint angles [deg], got {len(posture)}")
            _check_figure_angles(arm, posture, f"{key}.posture")
            check_within_limits(arm, np.deg2rad([posture]), f"{key}.posture", planar_limits)
            _check_figure_posture(arm, posture, f"{key}.posture")
        if f.kind == "polytope3d":
            _check_polytope3d(arm, f, key, drawn, planar_limits)
        if f.kind in ("capability", "postures") and drawn > 12:
            raise StudyError(f"{key}.designs", f"a {f.kind} figure draws at most 12 designs side by side; the study "
                                               f"has {drawn - 1}: list the ones to draw in {key}.designs")
        if f.kind == "postures":
            if not planar2:
                raise StudyError(f"{key}.kind", "a postures figure (paper Fig. 6) draws a 2-link planar arm")
            measures = [f.measure] if f.measure else list(study.evaluate.measures)
            if not any(m in TORQUE_MEASURES for m in measures):
                raise StudyError(f"{key}.measure", f"a postures figure draws the ellipses of {torque}, got "
                                                   f"{', '.join(str(m) for m in measures)}")
            postures = f.postures or []
            for j, p in enumerate(postures):
                if len(p) != 2:
                    raise StudyError(f"{key}.postures[{j}]", f"expected 2 joint angles [deg], got {len(p)}")
                if p[0] != postures[0][0]:
                    raise StudyError(f"{key}.postures[{j}]", "the postures of a Fig. 6 figure share theta1 "
                                                             f"({postures[0][0]:g} deg)")
        if f.kind == "split" and not study.optimize:
            raise StudyError(f"{key}.kind", "a split figure shows the limits of optimised designs, and the study has "
                                            "no design problem: add one under optimize (kind optimize, topologies "
                                            "or pareto) or remove the figure")


@dataclass(frozen=True)
class ProblemPlan:
    """A design problem ready for :mod:`optimize.api`: start design, design space, objective(s), solver options."""

    name: str
    kind: str
    key: str
    start: Design
    space: DesignSpace | None  # None for a topologies problem (each topology gets its own space in optimize.api)
    objectives: tuple[Objective, ...]
    topologies: tuple[Design, ...]
    solver: str
    starts: int
    seed: int
    points: int
    budget: float | None = None
    singular: str = "error"  # the study's policy: error or skip
    solver_options: dict = field(default_factory=dict)  # max_iter, tol when set
    topology_spaces: tuple[DesignSpace, ...] = ()  # kind topologies: each topology's space on the common budget
    #: kind optimize: the baseline's actuators free on the same budget and bounds (the fair comparison), or why not
    reference_space: DesignSpace | None = None
    reference_unavailable: str = ""
    sizing: "SizingPlan | None" = None  # kind sizing: the requirements, candidates and costs

    @property
    def api_singular(self) -> str:
        """The policy in optimize.api's words (``"raise"`` or ``"skip"``)."""
        return "skip" if self.singular == "skip" else "raise"


def _objective(arm: Arm, study: Study, o, key: str, weights_index: np.ndarray, n_written: int):
    """The objective of a problem; ``weights`` (one per posture as written, ``n_written``) are taken at
    ``weights_index``, the postures the run keeps (all of them, or fewer in reduced mode or when skipping)."""
    mp = o.payload_mass if o.payload_mass is not None else (study.evaluate.payload_mass if o.measure == "IME" else None)
    w = None
    if o.weights is not None:
        if len(o.weights) != n_written:
            raise StudyError(f"{key}.weights", f"expected {n_written} weights (one per posture), got "
                                               f"{len(o.weights)}")
        w = np.array(o.weights)[weights_index]
    if o.direction is not None and len(o.direction) != arm.task_dim:
        raise StudyError(f"{key}.direction", f"expected {arm.task_dim} components (one per task row of the arm), got "
                                             f"{len(o.direction)}")
    try:
        return Objective(o.measure, o.index, representation=o.representation, aggregate=o.aggregate,
                         c_comp=o.c_comp, payload_mass=mp, weights=w,
                         direction=None if o.direction is None else np.array(o.direction), failures=o.failures)
    except DesignError as e:
        raise StudyError(key, str(e)) from None


def problem_bounds(study: Study, p: ProblemSpec, start: Design) -> dict[str, tuple[float, float]]:
    """Bounds of every actuator's half-range in a problem: ``limit_bounds``, else the actuator's ``limit.bounds``,
    else fixed at the start design's value."""
    by_name = {a.name: a for a in study.actuators}
    out: dict[str, tuple[float, float]] = {}
    for j, a in enumerate(start.actuation.names):
        r = float(start.actuation.half_range[j])
        own = _own_limit(by_name[a]).bounds if a in by_name else None
        if p.limit_bounds and a in p.limit_bounds:
            lo, hi = p.limit_bounds[a]
        elif own is not None:
            lo, hi = own
        else:
            lo, hi = r, r
        out[a] = (lo, hi)
    return out


def _check_reachable(budget: float, weights: np.ndarray, bounds, key: str, what: str = "") -> None:
    """The budget lies between the weighted sums of the lower and the upper limit bounds."""
    lo = float(weights @ np.array([b[0] for b in bounds]))
    hi = float(weights @ np.array([b[1] for b in bounds]))
    if not lo * (1 - 1e-12) <= budget <= hi * (1 + 1e-12):
        raise StudyError(key, f"a total output of {budget:g} cannot be met{what}: the limit bounds (and fixed "
                              f"limits) allow totals from {lo:g} to {hi:g}")


def _topology_space(study: Study, p: ProblemSpec, d: Design, total: float, key: str) -> DesignSpace:
    """A topology's design space on the common budget: every limit free within ``limit_bounds``, else the actuator's
    own ``limit.bounds``, else [0, inf) (the automatic conventional arm's actuators); the start is the topology's
    split scaled to the budget and moved into the bounds."""
    by_name = {a.name: a for a in study.actuators}
    act = d.actuation
    bounds = []
    for a in act.names:
        if p.limit_bounds and a in p.limit_bounds:
            bounds.append((p.limit_bounds[a][0], p.limit_bounds[a][1]))
        elif a in by_name and (own := _own_limit(by_name[a]).bounds) is not None:
            bounds.append((own[0], own[1]))
        else:
            bounds.append((0.0, np.inf))
    weights = topology_weights(p, act.names)
    _check_reachable(total, weights, bounds, key, f" by topology {d.name}")
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    r = act.half_range * total / float(weights @ act.half_range)
    start = act.with_limits(_into_bounds(r, lo, hi, total, weights)) if act.symmetric else act
    try:
        return DesignSpace(start, budget=total, limit_bounds=dict(zip(act.names, bounds)),
                           budget_weights=weights if p.budget_weights else None)
    except DesignError as e:
        raise StudyError(key, str(e)) from None


#: Relative difference below which the topologies' weighted totals count as one (the default budget).
TOTALS_RTOL = 1e-9


def _topologies_total(p: ProblemSpec, tops: tuple[Design, ...], key: str) -> float:
    """The default budget of a topologies problem: the topologies' common total output (each half-range times its
    budget weight), whatever their order; refused when the totals differ (which budget is fair is the user's call)."""
    totals = [float(topology_weights(p, d.actuation.names) @ d.actuation.half_range) for d in tops]
    low, high = min(totals), max(totals)
    if high - low > TOTALS_RTOL * high:
        shown = ", ".join(f"{d.name} {t:.6g}" for d, t in zip(tops, totals))
        raise StudyError(f"{key}.budget", f"no budget is given and the topologies' total outputs (the sum of their "
                                          f"half-ranges, each times its budget weight) differ: {shown}; expected a "
                                          "budget, the total output every topology gets")
    return low


def topology_weights(p: ProblemSpec, names) -> np.ndarray:
    """The budget weight of each of ``names`` in problem ``p`` (``budget_weights``, default 1)."""
    return np.array([(p.budget_weights or {}).get(a, 1.0) for a in names], dtype=float)


def _into_bounds(r: np.ndarray, lo: np.ndarray, hi: np.ndarray, total: float,
                 weights: np.ndarray | None = None) -> np.ndarray:
    """The half-ranges ``clip(r + c, lo, hi)`` whose (weighted) sum is ``total``: the start moved into its bounds by
    one common shift ``c`` (the sum is continuous and non-decreasing in ``c``; bisection; the budget is
    reachable)."""
    if np.all((lo <= r) & (r <= hi)):
        return r
    w = np.ones_like(r) if weights is None else weights

    def total_at(c: float) -> float:
        return float(w @ np.clip(r + c, lo, hi))

    a, b = -float(r.max()) - 1.0, total + 1.0
    for _ in range(200):
        c = 0.5 * (a + b)
        a, b = (c, b) if total_at(c) < total else (a, c)
    return np.clip(r + 0.5 * (a + b), lo, hi)


def _space(arm: Arm, study: Study, p: ProblemSpec, start: Design, key: str):
    names = list(start.actuation.names)
    for field_name, entries in (("limit_bounds", p.limit_bounds or {}), ("free_alignment", p.free_alignment or {}),
                                ("budget_weights", p.budget_weights or {})):
        for a in entries:
            if a not in names:
                raise StudyError(f"{key}.{field_name}.{a}", f"actuator {a} is not in the start design {start.name} "
                                                            f"({', '.join(names)})")
    for j, group in enumerate(p.ties or []):
        for k, a in enumerate(group):
            if a not in names:
                raise StudyError(f"{key}.ties[{j}][{k}]", f"actuator {a} is not in the start design {start.name}")
    for j, a in enumerate(p.fixed_column_norms or []):
        if a not in names:
            raise StudyError(f"{key}.fixed_column_norms[{j}]", f"actuator {a} is not in the start design "
                                                               f"{start.name}")
    free_al = {}
    for a, joints in (p.free_alignment or {}).items():
        for jn, pair in joints.items():
            if jn not in arm.joint_names:
                raise StudyError(f"{key}.free_alignment.{a}.{jn}", f"unknown joint {jn!r}; joints of the arm are "
                                                                   f"{', '.join(arm.joint_names)}")
            free_al[(list(arm.joint_names).index(jn), a)] = tuple(pair)
    bounds = problem_bounds(study, p, start)
    any_free = any(lo != hi for lo, hi in bounds.values())
    weights = np.array([(p.budget_weights or {}).get(a, 1.0) for a in names])
    # the default is the start design's own total, weighted as the budget is, so that the start meets it
    own = float(weights @ start.actuation.half_range) if p.budget_weights else start.actuation.total_output
    budget = p.budget if p.budget is not None else (own if any_free else None)
    if budget is not None:
        _check_reachable(budget, weights, [bounds[a] for a in names], f"{key}.budget")
    try:
        return DesignSpace(
            start.actuation,
            budget=budget,
            budget_weights=None if (budget is None or p.budget_weights is None) else
            [(p.budget_weights or {}).get(a, 1.0) for a in names],
            limit_bounds=None if budget is None else bounds,
            free_alignment=free_al or None,
            fixed_column_norms=p.fixed_column_norms,
            ties=p.ties if budget is not None else None,
        )
    except DesignError as e:
        raise StudyError(key, str(e)) from None


def _reference_space(study: Study, p: ProblemSpec, start: Design, baseline: Design, space: DesignSpace | None,
                     key: str) -> tuple[DesignSpace | None, str]:
    """The fair comparison of an optimize problem: the baseline's actuators with their limits free on the same
    budget and bounds (:func:`_topology_space`), or None and why it is not made."""
    if space is None or space.budget is None:
        return None, "the problem does not move the limits (no budget)"
    if p.objective is not None and p.objective.measure == "velocity":
        return None, ("the velocity set of the baseline's actuators, whose alignment is fixed, does not depend on "
                      "their limits: there is no split of them to optimise; the baseline as given is the reference")
    if set(baseline.actuation.names) == set(start.actuation.names) and not p.free_alignment:
        return None, f"the problem optimises the baseline {baseline.name}'s own actuators"
    try:
        return _topology_space(study, p, baseline, space.budget, key), ""
    except StudyError as e:
        return None, e.message


def _plan_problems(arm: Arm, study: Study, base: Design, designs: list[Design], n_written: int,
                   weights_index: np.ndarray, reduced: bool, base_dir: Path | None = None) -> tuple[ProblemPlan, ...]:
    """Every design problem's plan; the problems of every problem are reported together (one StudyError)."""
    by_name = {d.name: d for d in designs}
    baseline = next(d for d in designs if d.baseline)
    plans: list[ProblemPlan] = []
    problems: list[tuple[str, str]] = []
    for i, p in enumerate(study.optimize):
        try:
            plans.append(_plan_problem(arm, study, p, f"optimize[{i}]", by_name, base, baseline, n_written,
                                       weights_index, reduced, base_dir))
        except StudyError as e:
            problems += e.problems
    if problems:
        raise StudyError.of(problems)
    return tuple(plans)


def _plan_problem(arm: Arm, study: Study, p: ProblemSpec, key: str, by_name: dict, base: Design, baseline: Design,
                  n_written: int, weights_index: np.ndarray, reduced: bool, base_dir: Path | None) -> ProblemPlan:
    """The plan of one design problem (``key`` its place in the file)."""
    if p.kind == "sizing":
        sizing = _sizing_plan(arm, study, p, key, by_name, base_dir, reduced)
        return ProblemPlan(p.name, p.kind, key, sizing.candidates[0], None, (), sizing.candidates,
                           p.solver.name, 1, study.seed, 1, None, "error", _solver_options(p, key),
                           sizing=sizing)
    start = by_name[p.start] if p.start is not None else base
    if p.objective is not None:
        objs = (_objective(arm, study, p.objective, f"{key}.objective", weights_index, n_written),)
    else:
        objs = tuple(_objective(arm, study, o, f"{key}.objectives[{j}]", weights_index, n_written)
                     for j, o in enumerate(p.objectives or []))
    tops = tuple(by_name[t] for t in (p.topologies or []))
    for j, t in enumerate(p.topologies or []):
        first = list(p.topologies or []).index(t)
        if first != j:
            raise StudyError(f"{key}.topologies[{j}]", f"design {t} is already topologies[{first}]; each "
                                                       "topology is compared once")
    top_spaces: tuple[DesignSpace, ...] = ()
    if p.kind == "topologies":
        space = None  # each topology gets its own design space on the common budget
        for field_name in ("free_alignment", "fixed_column_norms", "ties"):
            if getattr(p, field_name) is not None:
                raise StudyError(f"{key}.{field_name}", "a topologies problem takes only budget, "
                                                        "budget_weights, limit_bounds, topologies, objective and "
                                                        "solver")
        named = {a for d in tops for a in d.actuation.names}
        for a in p.budget_weights or {}:
            if a not in named:
                raise StudyError(f"{key}.budget_weights.{a}", f"actuator {a} is in none of the topologies "
                                                              f"({', '.join(p.topologies or [])})")
        total = p.budget if p.budget is not None else _topologies_total(p, tops, key)
        top_spaces = tuple(_topology_space(study, p, d, total, f"{key}.topologies[{j}]")
                           for j, d in enumerate(tops))
    else:
        space = _space(arm, study, p, start, key)
    starts = min(p.solver.starts, REDUCED_STARTS) if reduced else p.solver.starts
    points = min(p.points, REDUCED_PARETO_POINTS) if reduced else p.points
    seed = p.solver.seed if p.solver.seed is not None else study.seed
    budget = space.budget if space is not None else p.budget
    options = _solver_options(p, key)
    singular = p.singular if p.singular is not None else study.evaluate.singular
    ref_space, ref_why = _reference_space(study, p, start, baseline, space, key) if p.kind == "optimize" else \
        (None, "")
    return ProblemPlan(p.name, p.kind, key, start, space, objs, tops, p.solver.name, starts, seed, points,
                       budget, singular, options, top_spaces, ref_space, ref_why)


# ----------------------------------------------------------------------------------------------------------------
# Sizing problems (kind: sizing): the requirements as optimize.sizing objects, the candidates, the costs
# ----------------------------------------------------------------------------------------------------------------
#: Largest trajectory CSV file read [bytes].
MAX_TRAJECTORY_BYTES = 32 << 20


@dataclass(frozen=True)
class RequirementPlan:
    """One requirement of a sizing problem: the :mod:`optimize.sizing` object, its key in the study file, what it is
    (``"task_set"`` or ``"trajectory"``) and, for a trajectory, its sample times [s]."""

    name: str
    key: str
    kind: str
    requirement: Any  # TaskSetRequirement or TrajectoryRequirement
    times: np.ndarray | None = None
    unit: str = ""
    ball: float | None = None  # a ball task set's radius (met as a polygon or polyhedron inside or around it)
    ball_fit: str = "inner"  # inside the ball or around it (BallSpec.fit)
    # a task-space waypoint path's postures solved at its tip waypoints (W, n) [rad], the initial guess of the IK
    # (n,) [rad] (None: minimum_jerk's default) and where it came from ("initial", "postures" or "default")
    joint_waypoints: np.ndarray | None = None
    ik_initial: np.ndarray | None = None
    ik_initial_from: str | None = None
    path: str = "joint"  # a task-space path: straight in the joint angles, or a straight tip path (TrajectorySpec)


@dataclass(frozen=True)
class SizingPlan:
    """A sizing problem ready for :func:`optimize.sizing.size_actuators`: each candidate design, the requirements,
    and per actuator (by name) its cost weight, speed cost weight, limit bounds and speed bounds."""

    candidates: tuple[Design, ...]
    requirements: tuple[RequirementPlan, ...]
    cost: dict = field(default_factory=dict)
    speed_cost: dict = field(default_factory=dict)
    limit_bounds: dict = field(default_factory=dict)
    speed_bounds: dict = field(default_factory=dict)
    envelope: bool | tuple[str, ...] = False  # every actuator, or the names of those with an envelope
    sizes_speeds: bool = False
    #: actuators[].limit.bounds (of the half-range, like limit_bounds) of the actuators limit_bounds does not name
    actuator_bounds: dict = field(default_factory=dict)
    #: each actuator's unit of its limit, "N m" (a joint torque) or "N" (a force), for the sizing's messages
    units: dict = field(default_factory=dict)

    def key_of(self, requirement: str) -> str | None:
        """The study key of the requirement called ``requirement`` (None if there is none)."""
        return next((r.key for r in self.requirements if r.name == requirement), None)

    def size_options(self, design: Design) -> dict:
        """The keyword arguments of :func:`~optimize.sizing.size_actuators` for one candidate: cost, speed cost,
        bounds (arrays in the candidate's actuator order) and the envelope."""
        names = list(design.actuation.names)
        envelope = self.envelope if isinstance(self.envelope, bool) else [a for a in names if a in self.envelope]
        opts: dict = {"cost": np.array([self.cost.get(a, 1.0) for a in names], dtype=float), "envelope": envelope}
        if self.sizes_speeds:
            opts["speed_cost"] = np.array([self.speed_cost.get(a, 1.0) for a in names], dtype=float)
        for key, given in (("limit_bounds", self.limit_bounds_of(design)), ("speed_bounds", self.speed_bounds)):
            if given and any(a in given for a in names):
                lo = np.array([given.get(a, (0.0, np.inf))[0] for a in names], dtype=float)
                hi = np.array([given.get(a, (0.0, np.inf))[1] for a in names], dtype=float)
                opts[key] = (lo, hi)
        opts["units"] = {a: self.units[a] for a in names if a in self.units}
        return opts

    def limit_bounds_of(self, design: Design) -> dict:
        """Actuator -> ``(lower, upper)`` bounds of its sized limit (the peak ``max(|lower|, |upper|)`` of its box):
        the problem's ``limit_bounds``, else the actuator's ``limit.bounds``; both bound the half-range, as in every
        other problem, and are scaled to the peak by the candidate's box (x2 for a pull-only box [0, F])."""
        act = design.actuation
        out = {}
        for i, a in enumerate(act.names):
            given = self.limit_bounds.get(a, self.actuator_bounds.get(a))
            if given is not None:
                peak = max(abs(float(act.lower[i])), abs(float(act.upper[i])))
                per_half_range = peak / float(act.half_range[i])
                out[a] = tuple(per_half_range * float(b) for b in given)
        return out


def _check_candidates(arm: Arm, study: Study) -> None:
    """Every candidate of a sizing problem spans every joint: a joint without an actuator cannot be moved or held by
    any limits (checked before the designs, so that the error names the sizing problem)."""
    by_name = {a.name: a for a in study.actuators}
    designs = {d.name: d for d in study.designs}
    names = list(arm.joint_names)
    for i, p in enumerate(study.optimize):
        if p.kind != "sizing":
            continue
        for j, c in enumerate(p.candidates or []):
            d = designs.get(c)  # None: the study has no designs and names its one, base (the actuators as given)
            own = d.actuators if d is not None and d.actuators is not None else list(by_name)
            if _varying(study, own):
                continue  # moment arms that change with posture: the actuation checks every posture it meets
            spanned = {jn for a in own for jn in by_name[a].joints or {}}
            if d is not None and isinstance(d.alignment, dict):
                spanned |= {jn for col in d.alignment.values() for jn in col}
            if d is not None and isinstance(d.alignment, list):
                spanned = {names[r] for r, row in enumerate(d.alignment) if r < len(names) and any(row)}
            dead = [jn for jn in names if jn not in spanned]
            if dead:
                raise StudyError(f"optimize[{i}].candidates[{j}]",
                                 f"candidate {c} has no actuator on joint{'s' if len(dead) > 1 else ''} "
                                 f"{', '.join(dead)}: no limits let it move or hold {'them' if len(dead) > 1 else 'it'}"
                                 f"; add an actuator spanning {dead[0]} to design {c} or leave it out of the "
                                 "candidates")


def _affine_rank(v: np.ndarray) -> int:
    return int(np.linalg.matrix_rank(v - v[0])) if v.shape[0] > 1 else 0


def _task_set_plan(arm: Arm, study: Study, spec, key: str, name: str, reduced: bool,
                   planar_limits) -> RequirementPlan:
    from optimize.sizing import TaskSetRequirement, ball_vertices, box_vertices

    from .schema import REQUIREMENT_UNITS

    k = arm.task_dim
    unit = REQUIREMENT_UNITS[spec.measure]
    rows = ", ".join(("x", "y", "z", "rx", "ry", "rz")[:k]) if k <= 3 else f"{k} task rows"
    if spec.box is not None:
        if len(spec.box) != k:
            raise StudyError(f"{key}.box", f"expected {k} half-widths [{unit}] (one per task row: {rows}), got "
                                           f"{len(spec.box)}")
        vertices = box_vertices(np.array(spec.box, dtype=float))
    elif spec.vertices is not None:
        if len(spec.vertices[0]) != k:
            raise StudyError(f"{key}.vertices", f"expected vertices of {k} coordinates [{unit}] (one per task row: "
                                                f"{rows}), got {len(spec.vertices[0])}")
        vertices = np.array(spec.vertices, dtype=float)
    else:
        vertices = ball_vertices(float(spec.ball.radius), k, int(spec.ball.directions),
                                 contain=spec.ball.fit == "outer")
    sets = build_postures(arm, spec.postures if spec.postures is not None else study.postures,
                          key=f"{key}.postures" if spec.postures is not None else "postures", seed=study.seed,
                          reduced=reduced, planar_limits=planar_limits)
    check_angle_range(arm, sets)
    q = np.concatenate([s.q for s in sets], axis=0)
    if spec.measure in ("DME", "IME", "velocity") and _affine_rank(vertices) == k:
        bad = singular_postures(arm.posture_data(q), SINGULAR_CONDITION)
        if bad.size:
            p = int(bad[0])
            angles = ", ".join(f"{v:.6g}" for v in np.rad2deg(q[p]))
            raise StudyError(key, f"requirement {name}: at posture #{p} ({angles} deg) the arm is singular "
                                  f"(Jacobian condition number > {SINGULAR_CONDITION:g}): no actuators produce "
                                  f"{spec.measure} outputs [{unit}] along every direction there; move the postures "
                                  "away from it")
    try:
        req = TaskSetRequirement(spec.measure, q, vertices, payload_mass=spec.payload_mass, name=name)
    except DesignError as e:
        raise StudyError(key, f"requirement {name}: {' '.join(str(e).split())}") from None
    return RequirementPlan(name, key, "task_set", req, None, unit,
                           float(spec.ball.radius) if spec.ball is not None else None,
                           spec.ball.fit if spec.ball is not None else "inner")


def _read_trajectory(path: Path, n_joints: int, key: str, name: str):
    from optimize.sizing.trajectory import read_trajectory_csv

    where = f"{key}.file"
    size = study_file(path, where, "trajectory", missing=f"trajectory file not found: {path}").st_size
    if size > MAX_TRAJECTORY_BYTES:
        raise StudyError(where, f"trajectory file {path.name} has {size} bytes, more than the limit of "
                                f"{MAX_TRAJECTORY_BYTES} bytes")
    try:
        return read_trajectory_csv(path, n_joints)
    except (DesignError, ValueError, OSError, UnicodeDecodeError) as e:
        raise StudyError(where, f"requirement {name}: {' '.join(str(e).split())}") from None


def _trajectory_plan(arm: Arm, spec, key: str, name: str, base_dir: Path | None,
                     planar_limits, postures_initial: list[float] | None = None) -> RequirementPlan:
    from optimize.sizing import TrajectoryRequirement
    from optimize.sizing.trajectory import UnreachedWaypoints, minimum_jerk

    n, k = arm.n_joints, arm.task_dim
    solved = None  # a task-space path's (joint waypoints, initial guess, where the guess came from)
    if spec.file is not None:
        p = Path(spec.file)
        traj = _read_trajectory(p if p.is_absolute() else (base_dir or Path.cwd()) / p, n, key, name)
    else:
        task = spec.space == "task"
        width = k if task else n
        what = "tip coordinates [m] (one per task row)" if task else f"joint angles [deg] (one per joint: " \
                                                                     f"{', '.join(arm.joint_names)})"
        if len(spec.waypoints[0]) != width:
            raise StudyError(f"{key}.waypoints[0]", f"expected {width} {what}, got {len(spec.waypoints[0])}")
        if task and getattr(arm, "task", "planar") == "full":
            raise StudyError(f"{key}.space", "task-space waypoints need a translational task (arm.task planar or "
                                             "position), got full")
        points = np.array(spec.waypoints, dtype=float)
        q0, limits, initial_from = (_ik_start(arm, spec, key, planar_limits, postures_initial) if task
                                    else (None, None, None))
        try:
            traj = minimum_jerk(points if task else np.deg2rad(points), np.array(spec.durations, dtype=float),
                                samples=spec.samples, arm=arm if task else None, task_space=task, q0=q0,
                                limits=limits, path=spec.path)
        except UnreachedWaypoints as e:
            raise StudyError(_unreached_key(key, e), _unreached(arm, name, points, e, planar_limits)) from None
        except DesignError as e:
            raise StudyError(f"{key}.waypoints", f"requirement {name}: {' '.join(str(e).split())}") from None
        if task:
            at = np.arange(points.shape[0]) * spec.samples  # the waypoints' samples (segments share their ends)
            solved = (np.array(traj.q[at], dtype=float), q0, initial_from)
    times = None if traj.times is None else np.asarray(traj.times, dtype=float)
    source = "file" if spec.file is not None else "waypoints"
    check_within_limits(arm, np.asarray(traj.q), key, planar_limits,
                        labels=lambda s, j: f"{key}.{source} (sample {s}"
                                            + (f", t = {times[s]:.4g} s)" if times is not None else ")"))
    if spec.wrench is not None and len(spec.wrench) != k:
        raise StudyError(f"{key}.wrench", f"expected {k} force components [N] (one per task row), got "
                                          f"{len(spec.wrench)}")
    try:
        req = TrajectoryRequirement.from_trajectory(
            traj, payload_mass=spec.payload_mass, wrench=None if spec.wrench is None else np.array(spec.wrench),
            rms_ratio=spec.rms_ratio, speed=spec.speed, name=name)
    except DesignError as e:
        raise StudyError(key, f"requirement {name}: {' '.join(str(e).split())}") from None
    if solved is None:
        return RequirementPlan(name, key, "trajectory", req, times, "N m")
    return RequirementPlan(name, key, "trajectory", req, times, "N m", joint_waypoints=solved[0],
                           ik_initial=solved[1], ik_initial_from=solved[2], path=spec.path)


def _ik_start(arm: Arm, spec, key: str, planar_limits,
              postures_initial: list[float] | None) -> tuple[np.ndarray | None, tuple | None, str]:
    """The initial guess [rad] of a task-space path's IK (None: the default of
    :func:`~optimize.sizing.trajectory.minimum_jerk`), the joint limits [rad] it solves within (None: the arm's) and
    where the guess came from: the trajectory's ``initial``, the study's task_points ``initial``, or the default."""
    from .postures import _limits_deg

    lo, hi = _limits_deg(arm, planar_limits)
    limits = (np.deg2rad(lo), np.deg2rad(hi)) if planar_limits else None
    if spec.initial is not None:
        given, where, source = spec.initial, f"{key}.initial", "initial"
    elif postures_initial is not None:
        given, where, source = postures_initial, "postures", "postures"
    else:
        return None, limits, "default"
    if len(given) != arm.n_joints:
        raise StudyError(where, f"expected {arm.n_joints} joint angles [deg] (one per joint: "
                                f"{', '.join(arm.joint_names)}), got {len(given)}")
    q0 = np.deg2rad(np.array(given, dtype=float))
    check_within_limits(arm, q0[None], where, planar_limits, labels=lambda _p, _j: where)
    return q0, limits, source


def _postures_initial(study: Study) -> list[float] | None:
    """The ``initial`` [deg] the task_points sets of the study's postures give, when those that give one give the
    same (the default initial guess of a task-space trajectory's IK), else None."""
    from .schema import TaskPointPostures

    given = {tuple(s.initial) for s in study.postures if isinstance(s, TaskPointPostures) and s.initial is not None}
    return list(given.pop()) if len(given) == 1 else None


def _unreached_key(key: str, e) -> str:
    """The key of the waypoints a task-space path's IK missed: the one waypoint, or all of them."""
    return f"{key}.waypoints[{e.unmet[0][0]}]" if len(e.unmet) == 1 else f"{key}.waypoints"


def _unreached(arm: Arm, name: str, points: np.ndarray, e, planar_limits) -> str:
    """One line on the tip waypoints no posture within the joint limits reaches, with the limits [deg] and, for a
    two-link planar arm, where its two elbow branches put the joints."""
    from optimize.sizing.trajectory import planar_branches

    from .postures import _limits_deg

    lo, hi = _limits_deg(arm, planar_limits)
    bounded = [j for j in range(arm.n_joints) if np.isfinite(lo[j]) or np.isfinite(hi[j])]
    shown = "; ".join(f"{arm.joint_names[j]} [{lo[j]:g}, {hi[j]:g}] deg" for j in bounded)
    limits = f" within the joint limits ({shown})" if bounded else ""
    parts = []
    for w, error in e.unmet:
        text = f"waypoint {w} {np.round(points[w], 6).tolist()} m"
        branches = planar_branches(arm, points[w]) if isinstance(arm, PlanarArm) and arm.n_joints == 2 else None
        if branches == []:
            text += " is out of reach"
        elif branches:
            both = " and ".join("(" + ", ".join(f"{v:.4g}" for v in np.rad2deg(q)) + ") deg" for q in branches
                                if q is not None)
            text += f" is reached only at {both}, outside the limits"
        else:
            text += f" is not reached (tip error {error:.3g} m)"
        parts.append(text)
    planar2 = isinstance(arm, PlanarArm) and arm.n_joints == 2  # its branches are exact: nothing else is missed
    found = "no posture" if planar2 else "inverse kinematics found no posture"
    hint = "" if planar2 else ("; if it is within reach, give the trajectory an initial guess near the path "
                               "(initial: [deg, ...])")
    return (f"requirement {name}: {found}{limits} puts the tip on the waypoints: {'; '.join(parts)}; expected tip "
            "waypoints within the arm's reach" + (" and joint limits" if bounded else "") + hint)


def _sizing_plan(arm: Arm, study: Study, p: ProblemSpec, key: str, designs: dict, base_dir: Path | None,
                 reduced: bool) -> SizingPlan:
    planar_limits = study.arm.joint_limits if isinstance(study.arm, PlanarArmSpec) else None
    spec = p.requirements
    if spec is None or p.candidates is None:  # pragma: no cover - the schema requires both
        raise StudyError(key, "a sizing problem needs requirements and candidates")
    names = dict(spec.names())
    plans = [_task_set_plan(arm, study, t, f"{key}.requirements.task_sets[{j}]", names[f"task_sets[{j}].name"],
                            reduced, planar_limits) for j, t in enumerate(spec.task_sets)]
    postures_initial = _postures_initial(study)
    plans += [_trajectory_plan(arm, t, f"{key}.requirements.trajectories[{j}]", names[f"trajectories[{j}].name"],
                               base_dir, planar_limits, postures_initial) for j, t in enumerate(spec.trajectories)]
    candidates = tuple(designs[c] for c in p.candidates)
    used = {a for d in candidates for a in d.actuation.names}
    envelope: bool | tuple[str, ...] = p.envelope if isinstance(p.envelope, bool) else tuple(p.envelope)
    for a in () if isinstance(envelope, bool) else envelope:
        if a not in used:
            raise StudyError(f"{key}.envelope", f"actuator {a} is in none of the candidates "
                                                f"({', '.join(p.candidates)})")
    for field_name in ("cost", "speed_cost", "limit_bounds", "speed_bounds"):
        for a in getattr(p, field_name) or {}:
            if a not in used:
                raise StudyError(f"{key}.{field_name}.{a}", f"actuator {a} is in none of the candidates "
                                                            f"({', '.join(p.candidates)})")
    cost = dict(p.cost or {})
    for d in candidates:  # a candidate that costs 0 whatever its limits: every design of it is optimal
        if all(cost.get(a, 1.0) == 0 for a in d.actuation.names):
            raise StudyError(f"{key}.cost", f"every actuator of candidate {d.name} has cost weight 0, so any limits "
                                            "cost it nothing and none can be chosen; expected a positive weight for "
                                            "at least one of them")
    given = {a: tuple(b) for a, b in (p.limit_bounds or {}).items()}
    inherited = {}
    for spec_a in study.actuators:
        own = _own_limit(spec_a).bounds
        if spec_a.name in used and spec_a.name not in given and own is not None:
            inherited[spec_a.name] = tuple(own)
    return SizingPlan(candidates, tuple(plans), dict(p.cost or {}), dict(p.speed_cost or {}), given,
                      {a: tuple(b) for a, b in (p.speed_bounds or {}).items()}, envelope, spec.sizes_speeds,
                      inherited, {a.name: "N" if a.force else "N m" for a in study.actuators})


#: Solver options of a study passed to optimize.api by name when set (``solver.<option>``); every entry point
#: (optimize_design, pareto_front, compare_topologies) takes them.
SOLVER_OPTIONS = ("max_iter", "tol")


def _solver_options(p: ProblemSpec, key: str) -> dict:
    """``{option: value}`` of the problem's solver options beyond name, starts and seed that the study sets."""
    return {o: getattr(p.solver, o) for o in SOLVER_OPTIONS if getattr(p.solver, o) is not None}


# ----------------------------------------------------------------------------------------------------------------
def study_payload(rs: ResolvedStudy) -> dict:
    """Plain, picklable data from which a worker (another process or a Dask worker) rebuilds the study."""
    return {
        # only what the file set (defaults are filled in again): a validator that asks whether a key was given
        # (a trajectory file's space) sees the file as written
        "study": rs.study.model_dump(mode="json", exclude_none=True, exclude_unset=True),
        "source": rs.source,
        "name": rs.name,
        "reduced": rs.reduced,
        "urdf_xml": rs.urdf_xml,
        "content_hash": rs.content_hash,
    }


def resolve_payload(payload: dict) -> ResolvedStudy:
    """Inverse of :func:`study_payload`."""
    study = Study.model_validate(payload["study"])
    rs = resolve_study(study, source=payload["source"], reduced=payload["reduced"], urdf_xml=payload["urdf_xml"])
    if rs.content_hash != payload["content_hash"]:
        raise StudyError("", "the study changed between validation and run (content hash differs)")
    return rs
