r"""Evaluate a design: every index of every capability set, posture by posture, from the analysis library.

This is the ground truth the optimiser's answers are checked against: it never uses the optimiser's formulations.

* ``"ellipsoid"``: :func:`manipulability.ellipsoids.ellipsoids_from_data` (eqs. 15-21 with the given ``c_comp``).
* ``"polytope"``: the exact capability set of :func:`manipulability.polytopes.polytopes_from_data`,

  .. math::
      w_v = \mathrm{vol}(P)/\mathrm{vol}(\mathbb{B}^k),\qquad w_m = r_{in},\qquad w_r = r_{in}/r_{out},

  with the in- and circumradius about the operating point (``F = 0`` for the MFE, the drift for the DME and IME,
  zero velocity); ``support`` is :math:`\max_{y \in P} d\cdot y`. With ``failures`` the worst single failure as
  :func:`manipulability.faults.single_failures` defines it, :math:`\min_j w(P_{-j})` (0 when a failure leaves a
  joint unactuated), each failed set from ``polytopes_from_data``.
* ``"mvie"``: :func:`manipulability.inscribed.max_volume_inscribed_ellipsoid` of that polytope, its ``w_v``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from manipulability._batch import as_postures
from manipulability._validate import check_instance
from manipulability.actuation import Actuation
from manipulability.arms.base import Arm, PostureData
from manipulability.ellipsoids import ellipsoids_from_data
from manipulability.errors import DesignError, ShapeError, SingularPostureError, UnactuatedJointError, ValueDomainError
from manipulability.inscribed import max_volume_inscribed_ellipsoid
from manipulability.output_maps import image_maps
from manipulability.polytopes import polytopes_from_data
from manipulability.vocabulary import AGGREGATES, CAPABILITY_INDICES, REPRESENTATIONS, SINGULAR_POLICIES, check_choice

from .objectives import CombinedObjective, Objective, aggregate_values

__all__ = [
    "SINGULAR_CONDITION",
    "DesignEvaluation",
    "evaluate_design",
    "posture_values",
    "objective_value",
    "singular_postures",
    "check_singular",
    "jacobian_condition",
]

log = logging.getLogger(__name__)

#: Postures whose Jacobian has a condition number above this are singular for the optimiser.
SINGULAR_CONDITION = 1e8


def jacobian_condition(data: PostureData) -> np.ndarray:
    """Condition number of each posture's Jacobian (N,), inf where it loses rank (:attr:`PostureData.condition`)."""
    return data.condition


def singular_postures(data: PostureData, threshold: float = SINGULAR_CONDITION) -> np.ndarray:
    """Indices of postures whose Jacobian condition number exceeds ``threshold``."""
    return np.flatnonzero(~(jacobian_condition(data) <= threshold))


def check_singular(data: PostureData, singular: str = "raise", threshold: float = SINGULAR_CONDITION):
    """Return ``(data_kept, kept_index, skipped_index)``; raise :class:`SingularPostureError` for singular postures
    if ``singular='raise'``."""
    if singular not in SINGULAR_POLICIES:
        raise ValueDomainError(f"singular must be 'raise' or 'skip', got {singular!r}")
    if data.task_too_wide:  # not a matter of postures: no posture of such an arm spans the task
        raise ValueDomainError(f"every posture is singular: {data.task_too_wide}")
    bad = singular_postures(data, threshold)
    keep = np.setdiff1d(np.arange(data.n_postures), bad) if bad.size else np.arange(data.n_postures)
    if bad.size and singular == "raise":
        qs = "; ".join(f"#{i} q={np.round(data.q[i], 6).tolist()}" for i in bad[:5])
        more = f" and {bad.size - 5} more" if bad.size > 5 else ""
        raise SingularPostureError(
            f"{bad.size} singular posture(s) (Jacobian condition number > {threshold:g}): {qs}{more}; "
            "remove them or pass singular='skip'")
    if keep.size == 0:
        raise SingularPostureError(f"every posture is singular (Jacobian condition number > {threshold:g})")
    return (data.subset(keep) if bad.size else data), keep, bad


# -- helpers ------------------------------------------------------------------------------------------------------

def _arrays(actuation: Actuation, data: PostureData):
    """Alignment at each posture (N, n, m), box centre and half-ranges. The support needs no spanning actuators (an
    optimum may put a whole budget into one bi-articular muscle)."""
    return actuation.alignments(data, spanning=False), actuation.centre, actuation.half_range


def _failed_arrays(actuation: Actuation, data: PostureData, j: int):
    A, c, r = _arrays(actuation, data)
    c, r = c.copy(), r.copy()
    c[j] = r[j] = 0.0
    return A, c, r


def _support(data: PostureData, arrays, measure: str, payload_mass, direction) -> np.ndarray:
    r"""Support along ``direction`` d of the zonotope :math:`\{G A (u_c + \mathrm{diag}(r) s) + b\}`, (N,):
    :math:`d\cdot(G A u_c + b) + \sum_i r_i |d\cdot G a_i|` (closed form, no corners; A per posture (N, n, m))."""
    A, centre, r = arrays
    if measure == "MFE" and data.J.shape[1] != data.J.shape[2]:
        raise ValueDomainError("index 'support' of a redundant arm's MFE is not supported")
    G, b = image_maps(data, measure, payload_mass)
    d = np.asarray(direction, dtype=float)
    dots = np.einsum("k,pkn,pnm->pm", d, G, A)  # d . G a_i at each posture
    return b @ d + dots @ centre + np.abs(dots) @ r


def _worst_failure(data: PostureData, actuation: Actuation, o: Objective) -> np.ndarray:
    """Minimum of the index over single-actuator failures (as :func:`manipulability.faults.single_failures`: 0 where
    a failure leaves a joint unactuated or the arm unable to hold itself), (N,)."""
    worst = np.full(data.n_postures, np.inf)
    for j in range(actuation.n_actuators):
        try:
            act_j = actuation.with_failed(j)
            ind = polytopes_from_data(data, act_j, o.measure, payload_mass=o.payload_mass).indices()
            vals = np.asarray(getattr(ind, o.index), dtype=float)
        except (UnactuatedJointError, ValueDomainError):
            vals = np.zeros(data.n_postures)
        worst = np.minimum(worst, vals)
    return worst


def posture_values(objective: Objective, arm: Arm, data: PostureData, actuation: Actuation) -> np.ndarray:
    """The objective's index at each posture (N,), before aggregation (worst failure if ``objective.failures``)."""
    if actuation.n_joints != data.J.shape[2]:
        raise ShapeError(f"alignment must have {data.J.shape[2]} rows (one per joint), got {actuation.n_joints}")
    o = objective
    if o.representation == "ellipsoid":
        res = ellipsoids_from_data(data, actuation, o.measure, c_comp=o.c_comp, payload_mass=o.payload_mass)
        return np.asarray(getattr(res, o.index), dtype=float)
    if o.measure == "velocity" and actuation.speed_limits is None:
        raise ValueDomainError("measure 'velocity' needs Actuation.speed_limits")
    if o.index == "support":
        arrays = [_arrays(actuation, data)] if not o.failures else [
            _failed_arrays(actuation, data, j) for j in range(actuation.n_actuators)]
        return np.min(np.vstack([_support(data, a, o.measure, o.payload_mass, o.direction) for a in arrays]), axis=0)
    if o.failures:
        if o.representation == "mvie":
            raise ValueDomainError("representation 'mvie' with failures is not supported")
        return _worst_failure(data, actuation, o)
    batch = polytopes_from_data(data, actuation, o.measure, payload_mass=o.payload_mass)
    if o.representation == "mvie":
        return np.asarray(max_volume_inscribed_ellipsoid(batch).w_v, dtype=float)
    return np.asarray(getattr(batch.indices(), o.index), dtype=float)


def objective_value(objective, arm: Arm, data: PostureData, actuation: Actuation, reference=None) -> float:
    """The objective's value for a design (an :class:`Objective`, or a combined one against ``reference``)."""
    if isinstance(objective, Objective):
        return objective.aggregate_values(posture_values(objective, arm, data, actuation))
    if not isinstance(objective, CombinedObjective):
        raise ValueDomainError(f"objective must be an Objective or CombinedObjective, got {type(objective).__name__}")
    if reference is None:
        raise ValueDomainError("a combined objective needs a reference design")
    return objective.log_ratio([objective_value(o, arm, data, actuation) for o in objective.objectives], reference)


# -- the all-measures table ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DesignEvaluation:
    """Every index of a design under every measure and representation asked for.

    Attributes
    ----------
    values : mapping ``(measure, representation, index, aggregate) -> value``.
    per_posture : mapping ``(measure, representation, index) -> (N,) array``.
    unavailable : mapping ``(measure, representation) -> why`` of the sets this design does not have (e.g. the
        paper ellipsoid of a design whose ball of actuator torques cannot give the torque zero tip force needs, or
        the exact set of a design that leaves a joint unactuated); they have no values.
    """

    values: Mapping[tuple[str, str, str, str], float]
    per_posture: Mapping[tuple[str, str, str], np.ndarray] = field(repr=False)
    unavailable: Mapping[tuple[str, str], str] = field(default_factory=lambda: MappingProxyType({}),
                                                       metadata={"omit_if_empty": True})

    def get(self, measure: str, representation: str, index: str, aggregate: str = "mean") -> float:
        """The value of one ``(measure, representation, index, aggregate)``; a :class:`ValueDomainError` saying why
        where the set is not available, or naming some evaluated keys if it was not evaluated."""
        key = (measure, representation, index, aggregate)
        if (measure, representation) in self.unavailable:
            raise ValueDomainError(f"the {measure} {representation} of this design is not available: "
                                   f"{self.unavailable[(measure, representation)]}")
        if key not in self.values:
            raise ValueDomainError(f"no value for {key}; evaluated keys are e.g. {list(self.values)[:6]}")
        return self.values[key]

    def rows(self) -> list[tuple[str, str, str, str, float]]:
        """``(measure, representation, index, aggregate, value)`` rows for a report."""
        return [(*k, v) for k, v in self.values.items()]


def evaluate_design(arm: Arm, actuation: Actuation, postures, *, c_comp: float = 1.0, payload_mass=None,
                    measures=None, representations=("ellipsoid", "polytope"), aggregates=("mean", "min"),
                    data: PostureData | None = None) -> DesignEvaluation:
    r"""All indices :math:`w_v, w_m, w_r` (eqs. 19-21) of a design for each measure and representation.

    .. math::
        \{\operatorname{agg}_p w(\mathcal{S}_{measure}(q_p)) : measure, representation, w, agg\}

    Parameters
    ----------
    arm, actuation, postures : the arm, the design and postures (N, n).
    c_comp : compensation factor of the ellipsoid representation.
    payload_mass : payload for the IME; the IME is skipped when ``None``.
    measures : default all of "MFE", "DME", "IME" (if ``payload_mass``) and "velocity" (if speed limits).
    representations : any of "ellipsoid", "polytope", "mvie" ("mvie" solves one conic problem per posture).
    aggregates : any of "mean", "min", "geomean".
    data : precomputed posture data (skips ``arm.posture_data``).
    """
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    check_instance(actuation, Actuation, "actuation", "an Actuation")
    if actuation.n_joints != arm.n_joints:
        raise ShapeError(f"alignment must have {arm.n_joints} rows (one per joint of the arm), got "
                         f"{actuation.n_joints}")
    if data is None:
        data = arm.posture_data(as_postures(postures, arm.n_joints, "postures")[0])
    for a in aggregates:
        check_choice(a, AGGREGATES, "aggregate")
    for rep in representations:
        check_choice(rep, REPRESENTATIONS, "representation")
    if measures is None:
        measures = ["MFE", "DME"] + (["IME"] if payload_mass is not None else [])
        if actuation.speed_limits is not None:
            measures.append("velocity")
    values, per, unavailable = {}, {}, {}
    for meas in measures:
        reps = ["polytope"] if meas == "velocity" else list(representations)
        for rep in reps:
            try:
                arrs = _index_arrays(data, actuation, meas, rep, c_comp, payload_mass if meas == "IME" else None)
            except DesignError as e:  # this design has no such set: say why, and evaluate the others
                unavailable[(meas, rep)] = " ".join(str(e).split())
                continue
            for w, arr in arrs.items():
                per[(meas, rep, w)] = np.asarray(arr)
                for a in aggregates:
                    values[(meas, rep, w, a)] = aggregate_values(arr, a)
    return DesignEvaluation(MappingProxyType(values), MappingProxyType(per), MappingProxyType(unavailable))


def _index_arrays(data: PostureData, actuation: Actuation, measure: str, rep: str, c_comp: float,
                  payload_mass) -> dict[str, Any]:
    """The per-posture indices of one measure and representation (``w_v`` only for the MVIE)."""
    if rep == "ellipsoid":
        res = ellipsoids_from_data(data, actuation, measure, c_comp=c_comp, payload_mass=payload_mass)
        return {w: getattr(res, w) for w in CAPABILITY_INDICES}
    batch = polytopes_from_data(data, actuation, measure, payload_mass=payload_mass)
    if rep == "mvie":
        return {"w_v": max_volume_inscribed_ellipsoid(batch).w_v}
    ind = batch.indices()
    return {"w_v": ind.w_v, "w_m": ind.w_m, "w_r": ind.w_r}
