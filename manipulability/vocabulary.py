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
  ``failures=True`` of an objective).
"""

from __future__ import annotations

from typing import Literal

from ._validate import positive_in_range, short_repr
from .errors import ValueDomainError

__all__ = [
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
        raise ValueDomainError(f"unknown {what} {short_repr(value)}; valid {what}s are {list(valid)}")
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
