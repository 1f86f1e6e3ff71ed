r"""Fault tolerance: the capability left when one actuator fails, and the worst case over single failures.

A failed actuator produces no torque: its limits become :math:`u_j \in [0, 0]`
(:meth:`~manipulability.actuation.Actuation.with_failed`). For each ``j`` the remaining set is

.. math::
    P_{-j} = \{\,y(u) : u \in \mathcal U,\ u_j = 0\,\} \subseteq P,

and the set available whichever single actuator fails is the intersection :math:`P_{\cap} = \bigcap_j P_{-j}`
(a halfspace intersection of the facets of all :math:`P_{-j}`). If the other actuators do not span every joint
(a conventional arm with one motor per joint), :math:`P_{-j}` is flat: the arm loses every output along some direction,
and its indices are zero. A bi-articular actuator makes every single failure survivable for the paper's arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._batch import as_postures
from ._per_posture import gather, gathers, split_arm_postures, varies
from ._validate import check_instance
from .actuation import Actuation
from .arms.base import Arm
from .errors import SingularPostureError, UnactuatedJointError, ValueDomainError
from .polytopes import CapabilityIndices, Polytope, PolytopeBatch, capability_polytope

__all__ = ["FaultTolerance", "single_failures"]


@dataclass(frozen=True, eq=False)
class FaultTolerance:
    """Capability after each single actuator failure, at N postures.

    Attributes
    ----------
    measure : the measure.
    actuator_names : the actuators, in column order of the alignment.
    intact : the capability with every actuator working (PolytopeBatch).
    failed : per actuator, the PolytopeBatch with that actuator failed, or None when its failure leaves a joint
        unactuated (the set is flat).
    w_v, w_m, w_r : (m, N) indices after each failure (0 where the set is flat).
    worst : :class:`~manipulability.polytopes.CapabilityIndices` of (N,) arrays, the minimum of each index over the
        single failures.
    critical : (3, N) int, the actuator whose failure gives the minimum of w_v, w_m and w_r.
    guaranteed : PolytopeBatch of the intersection of all single-failure sets (outputs available whichever actuator
        fails), or None when some failure leaves a flat set; its ``indices()`` are the guaranteed capability.
    """

    measure: str
    actuator_names: tuple[str, ...]
    intact: PolytopeBatch
    failed: tuple[PolytopeBatch | None, ...]
    w_v: np.ndarray
    w_m: np.ndarray
    w_r: np.ndarray
    worst: CapabilityIndices
    critical: np.ndarray
    guaranteed: PolytopeBatch | None


@gathers(FaultTolerance)
def _gather_faults(results, groups, N) -> FaultTolerance:
    """One FaultTolerance in posture order from those of posture groups (an actuation with :math:`A(q)`); a failed
    set or the guaranteed set is None if it is None in any group."""
    def maybe(items):
        return None if any(x is None for x in items) else gather(list(items), groups, N)

    def columns(name: str) -> np.ndarray:  # (rows, N) arrays: postures along the last axis
        return gather([getattr(r, name).T for r in results], groups, N).T

    first = results[0]
    worst = CapabilityIndices(*(gather([np.asarray(getattr(r.worst, f)) for r in results], groups, N)
                                for f in ("w_v", "w_m", "w_r")))
    failed = tuple(maybe([r.failed[j] for r in results]) for j in range(len(first.failed)))
    return FaultTolerance(first.measure, first.actuator_names, gather([r.intact for r in results], groups, N), failed,
                          columns("w_v"), columns("w_m"), columns("w_r"), worst, columns("critical"),
                          maybe([r.guaranteed for r in results]))


def _intersection(polys: list[Polytope], measure: str) -> Polytope:
    H = np.vstack([p.halfspaces for p in polys])
    op = polys[0].operating_point
    inside = all(p.inradius > 0 for p in polys)
    return Polytope.from_halfspaces(H, measure=f"{measure}, worst single failure", operating_point=op,
                                    interior_point=op if inside else None)


def single_failures(
    arm: Arm,
    actuation: Actuation,
    q,
    *,
    measure: str,
    payload_mass: float | None = None,
    qdot=None,
) -> FaultTolerance:
    r"""Capability polytopes with each actuator failed in turn, their indices, and the worst case.

    .. math::
        P_{-j} = \{y(u) : u_{lo} \le u \le u_{hi},\ u_j = 0\},\qquad
        w^{worst} = \min_j w(P_{-j}),\qquad P_\cap = \bigcap_j P_{-j}.

    Parameters
    ----------
    arm, actuation, q, measure, payload_mass, qdot : as for
        :func:`~manipulability.polytopes.capability_polytope` (``q`` may be one posture or a batch; the result is
        always batched, N = 1 for one posture).

    With :math:`A(q)` each posture is that of the constant actuation :math:`A(q_i)`: a failure that leaves a joint
    unactuated at some postures only has ``failed[j] = None`` and zero indices at those postures.

    Returns
    -------
    FaultTolerance
    """
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    check_instance(actuation, Actuation, "actuation", "an Actuation")
    if actuation.n_actuators < 2:
        raise ValueDomainError("single failures need at least 2 actuators (with one, its failure leaves no actuation), "
                               f"got {actuation.n_actuators}")
    if varies(actuation):
        return split_arm_postures(single_failures, arm, actuation, q, measure=measure, payload_mass=payload_mass,
                                  qdot=qdot)
    Q, _ = as_postures(q, arm.n_joints)
    N, m = Q.shape[0], actuation.n_actuators

    def batch_of(act: Actuation) -> PolytopeBatch:
        batch = capability_polytope(arm, act, Q, measure=measure, payload_mass=payload_mass, qdot=qdot)
        assert isinstance(batch, PolytopeBatch)  # Q is (N, n)
        return batch

    intact = batch_of(actuation)
    failed: list[PolytopeBatch | None] = []
    w = np.zeros((3, m, N))
    for j in range(m):
        try:
            act_j = actuation.with_failed(j)
        except UnactuatedJointError:
            failed.append(None)
            continue
        try:
            batch = batch_of(act_j)
        except ValueDomainError:  # e.g. the static force set is empty: the arm cannot hold itself
            failed.append(None)
            continue
        failed.append(batch)
        w[:, j] = np.array(list(batch.indices()))
    worst = CapabilityIndices(*(np.min(w[i], axis=0) for i in range(3)))
    critical = np.argmin(w, axis=1)
    guaranteed = None
    if all(f is not None for f in failed):
        polys = []
        for i in range(N):
            try:
                polys.append(_intersection([f[i] for f in failed if f is not None], measure))
            except (ValueDomainError, SingularPostureError):
                polys = []
                break
        if polys:
            guaranteed = PolytopeBatch.from_polytopes(polys)
    return FaultTolerance(measure, actuation.names, intact, tuple(failed), w[0], w[1], w[2], worst, critical,
                          guaranteed)
