r"""The words of the design problem, defined once: measures, indices, representations, aggregates, policies.

The library (:mod:`manipulability`), the optimiser (:mod:`optimize.objectives`) and the study files
(:mod:`optimize.study.schema`) all name things with these strings. The tuples below are the valid values (in the
order documentation lists them); the ``Literal`` types say the same to a type checker. The library validates
values with :func:`check_choice` and :func:`check_payload`; the study schema validates the structure of a file and
takes its lists of choices from here.

* **measures**: ``"MFE"`` (tip force, eq. 15), ``"DME"`` (tip acceleration, eq. 16), ``"IME"`` (force on a held
  payload, eq. 17) are the torque measures of the paper; ``"velocity"`` (tip velocity under actuator speed limits,
  :math:`|A^T\dot q| \le v_{max}`) is the fourth;
* **indices** (eqs. 19-21): ``"w_v"`` (volume), ``"w_m"`` (smallest semi-axis / inradius), ``"w_r"`` (isotropy);
  ``"support"`` (largest output along a direction) for exact sets only;
* **representations** of a capability set: ``"ellipsoid"`` (the paper's, eq. 18), ``"mvie"`` (the maximum-volume
  ellipsoid inscribed in the exact set), ``"polytope"`` (the exact set);
* **aggregates** over postures: ``"mean"``, ``"min"``, ``"geomean"``, ``"weighted"`` (a weighted mean);
* **c_comp policies** besides a number: ``"inscribed"``, ``"mvie"``;
* **singular-posture policies**: ``"raise"``, ``"skip"``;
* **failure modes**: ``"none"`` or ``"single"`` (each posture judged at its worst single-actuator failure, the
  ``failures=True`` of an objective);
* **units** of every output and index (:func:`output_unit`, :func:`index_unit`, :func:`unit_tex`), for figures and
  reports: actuator limits are joint torques in N m, lengths in m, so the MFE and IME hold forces in N (moments in
  N m for the rotational rows of a ``"full"`` task), the DME accelerations in m/s^2 (rad/s^2), the velocity measure
  velocities in m/s (rad/s). A semi-axis (``w_m``, ``support``) has the unit of the output, ``w_v`` (the product of
  the k semi-axes, eq. 19) the k-th power (``N^2`` for a planar task, ``N^3 (N m)^3`` for a 6-D one), ``w_r`` none.
"""

from __future__ import annotations

import re
from typing import Literal

import numpy as np

from ._validate import positive_in_range, short_repr
from .errors import ValueDomainError

__all__ = [
    "c_comp_reorders",
    "Measure",
    "Index",
    "Representation",
    "Aggregate",
    "TORQUE_MEASURES",
    "MEASURES",
    "CAPABILITY_INDICES",
    "INDICES",
    "REPRESENTATIONS",
    "AGGREGATES",
    "POSTURE_AGGREGATES",
    "C_COMP_POLICIES",
    "SINGULAR_POLICIES",
    "FAILURE_MODES",
    "check_choice",
    "check_payload",
    "OUTPUT_QUANTITIES",
    "OUTPUT_UNITS",
    "LIMIT_UNIT",
    "ANGLE_UNIT",
    "LENGTH_UNIT",
    "DIMENSIONLESS",
    "task_rows",
    "output_unit",
    "index_unit",
    "unit_tex",
    "bracket",
]

Measure = Literal["MFE", "DME", "IME", "velocity"]
Index = Literal["w_v", "w_m", "w_r", "support"]
Representation = Literal["ellipsoid", "mvie", "polytope"]
Aggregate = Literal["mean", "min", "geomean", "weighted"]

#: The paper's measures: joint torques mapped to the task (eqs. 15-17).
TORQUE_MEASURES: tuple[str, ...] = ("MFE", "DME", "IME")
#: Every measure: the torque measures and the actuator-speed-limited tip velocity.
MEASURES: tuple[str, ...] = TORQUE_MEASURES + ("velocity",)
#: The paper's indices of a capability set (eqs. 19-21).
CAPABILITY_INDICES: tuple[str, ...] = ("w_v", "w_m", "w_r")
#: Every index an objective may name: the paper's and the support along a direction (exact sets only).
INDICES: tuple[str, ...] = CAPABILITY_INDICES + ("support",)
#: Representations of a capability set.
REPRESENTATIONS: tuple[str, ...] = ("ellipsoid", "mvie", "polytope")
#: Aggregates over postures ("weighted" is a weighted mean).
AGGREGATES: tuple[str, ...] = ("mean", "min", "geomean", "weighted")
#: The aggregates as computed ("weighted" is "mean" with weights).
POSTURE_AGGREGATES: tuple[str, ...] = ("mean", "min", "geomean")
#: The named ``c_comp`` policies (besides a number).
C_COMP_POLICIES: tuple[str, ...] = ("inscribed", "mvie")
#: The payload masses [kg] the IME accepts: beyond them its inverse payload inertia overflows or vanishes.
PAYLOAD_RANGE: tuple[float, float] = (1e-30, 1e30)
#: The numeric ``c_comp`` values accepted: beyond them the ellipsoid's semi-axes overflow or vanish.
C_COMP_RANGE: tuple[float, float] = (1e-6, 1e6)
#: What the optimiser does with singular postures.
SINGULAR_POLICIES: tuple[str, ...] = ("raise", "skip")
#: Actuator failures an objective can be judged at ("single": the worst single-actuator failure).
FAILURE_MODES: tuple[str, ...] = ("none", "single")


def check_choice(value, valid: tuple[str, ...], what: str) -> str:
    """``value`` if it is one of ``valid``, else a :class:`ValueDomainError` naming ``what`` and the valid choices.

    Parameters
    ----------
    value : the value to check.
    valid : the valid strings (one of the tuples of this module).
    what : what the value names, for the message (e.g. ``"measure"``).
    """
    if not isinstance(value, str) or value not in valid:
        plural = "indices" if what == "index" else f"{what}s"
        raise ValueDomainError(f"unknown {what} {short_repr(value)}; valid {plural} are {list(valid)}")
    return value


def check_payload(measure: str, payload_mass, task: str | None = None) -> float | None:
    """The payload mass the IME needs (a positive finite float) or ``None`` for the other measures.

    Parameters
    ----------
    measure : the measure.
    payload_mass : the given payload mass [kg] or ``None``.
    task : the arm's task (``"planar"``, ``"position"``, ``"full"``) if known: the IME's point-mass payload needs a
        translational task.

    Raises
    ------
    ValueDomainError
        when the IME has no (or a non-positive, non-finite) payload mass, or the task is ``"full"``, or another measure
        is given a payload mass.
    """
    if measure != "IME":
        if payload_mass is not None:
            raise ValueDomainError(f"payload_mass is only used by the IME, got payload_mass={payload_mass} for "
                                   f"{measure}")
        return None
    if payload_mass is None:
        raise ValueDomainError("the IME needs payload_mass (the mass of the held object, kg)")
    mp = positive_in_range(payload_mass, "payload_mass", "a positive finite mass in kg", PAYLOAD_RANGE, " kg")
    if task == "full":
        raise ValueDomainError("the IME with a point-mass payload needs a translational task ('planar' or 'position'), "
                               "got 'full'")
    return mp


# -- units -----------------------------------------------------------------------------------------------------------

#: What each measure's capability set holds: (the quantity of a translational task row, of a rotational one).
OUTPUT_QUANTITIES: dict[str, tuple[str, str]] = {
    "MFE": ("tip force", "tip moment"),
    "DME": ("tip acceleration", "tip angular acceleration"),
    "IME": ("force on the payload", "moment on the payload"),
    "velocity": ("tip velocity", "tip angular velocity"),
}
#: The units of those quantities (plain text, ``^`` for powers; :func:`unit_tex` for figures), with actuator limits
#: in N m and lengths in m.
OUTPUT_UNITS: dict[str, tuple[str, str]] = {
    "MFE": ("N", "N m"),
    "DME": ("m/s^2", "rad/s^2"),
    "IME": ("N", "N m"),
    "velocity": ("m/s", "rad/s"),
}
#: The unit of an actuator limit (a torque about a revolute joint; the half-range of ``Actuation.limits``).
LIMIT_UNIT = "N m"
#: Joint angles as written in study files and drawn in figures.
ANGLE_UNIT = "deg"
#: Lengths (link lengths, tip positions).
LENGTH_UNIT = "m"
#: How a dimensionless quantity's unit is written (``w_r``, ratios, shares of a fraction).
DIMENSIONLESS = "-"


def task_rows(task_dim: int) -> tuple[int, int]:
    """``(translational, rotational)`` rows of a task of ``task_dim`` rows: a 6-D task is the frame twist
    ``[v; omega]`` (pinocchio's ``"full"``), every other task (``"planar"`` 2, ``"position"`` 3) is translational."""
    if isinstance(task_dim, bool) or not isinstance(task_dim, (int, np.integer)) or task_dim < 1:
        raise ValueDomainError(f"task_dim must be a positive number of task rows, got {short_repr(task_dim)}")
    return (3, 3) if int(task_dim) == 6 else (int(task_dim), 0)


def output_unit(measure: str, task_dim: int = 2) -> str:
    """The unit of a measure's output (and of its semi-axes): ``"N"``; ``"N or N m"`` where a 6-D task mixes
    forces and moments."""
    check_choice(measure, MEASURES, "measure")
    trans, rot = task_rows(task_dim)
    lin, ang = OUTPUT_UNITS[measure]
    return lin if not rot else f"{lin} or {ang}"


def _power(unit: str, k: int) -> str:
    if k == 1:
        return unit
    return f"({unit})^{k}" if (" " in unit or "/" in unit or "^" in unit) else f"{unit}^{k}"


def index_unit(measure: str, index: str, task_dim: int = 2) -> str:
    r"""The unit of an index of a measure's capability set over a task of ``task_dim`` rows (eqs. 19-21).

    .. math::
        [w_v] = [y]^{k} \ (\text{the product of the } k \text{ semi-axes}),\qquad [w_m] = [\text{support}] = [y],
        \qquad [w_r] = 1,

    with mixed rows multiplied out: ``N^3 (N m)^3`` for the MFE of a 6-D task. Returns plain text (``"N^2"``,
    ``"(m/s^2)^2"``, ``"-"`` for the dimensionless ``w_r``).
    """
    check_choice(index, INDICES, "index")
    check_choice(measure, MEASURES, "measure")
    if index == "w_r":
        return DIMENSIONLESS
    if index in ("w_m", "support"):
        return output_unit(measure, task_dim)
    trans, rot = task_rows(task_dim)
    lin, ang = OUTPUT_UNITS[measure]
    parts = [_power(lin, trans)] + ([_power(ang, rot)] if rot else [])
    return " ".join(parts)


def unit_tex(unit: str) -> str:
    """A plain-text unit in matplotlib's mathtext: ``m/s^2`` -> ``m/s$^{2}$``, ``(N m)^3`` -> ``(N m)$^{3}$``."""
    return re.sub(r"\^(-?\d+)", r"$^{\1}$", unit)


def bracket(unit: str, *, tex: bool = True) -> str:
    """An axis label's unit: ``[N]``, ``[m/s$^{2}$]``, ``[-]`` (dimensionless)."""
    return f"[{unit_tex(unit) if tex else unit}]"


def c_comp_reorders(representation: str, index: str) -> bool:
    r"""Whether ``c_comp`` can change the order of designs by an index: only the paper's ellipsoid reads it, and
    there it scales every semi-axis by :math:`\sqrt{c^2 - r_0}` with a residual :math:`r_0` of the design (gravity or
    a box off zero on a redundant arm), so ``w_v``, ``w_m`` and supports may reorder; the isotropy ``w_r`` is a
    ratio of semi-axes and does not move."""
    return representation == "ellipsoid" and index != "w_r"
