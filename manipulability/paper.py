"""The case study of Yoshida, Hata, Oh, Hori: the arm of Table 1, the conventional arm, case 1 and case 2."""

from __future__ import annotations

import numpy as np

from .actuation import Actuation
from .arms.planar import PlanarArm
from .ellipsoids import ellipsoid_indices
from .vocabulary import CAPABILITY_INDICES, TORQUE_MEASURES

__all__ = ["paper_arm", "BIARTICULAR_ALIGNMENT", "conventional", "case1", "case2", "PAPER_C_COMP",
           "PAPER_PAYLOAD_MASS", "PAPER_POSTURE", "paper_sweep", "indices_table"]

#: Alignment of eq. (22): two mono-articular actuators and one bi-articular actuator spanning both joints.
BIARTICULAR_ALIGNMENT = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
#: The paper's compensation factor for the bi-articular cases (the conventional arm uses 1).
PAPER_C_COMP = float(np.sqrt(2.0))
#: Payload of the IME study [kg].
PAPER_PAYLOAD_MASS = 0.5
#: Posture of Figs. 3-5 [rad].
PAPER_POSTURE = np.deg2rad([30.0, 60.0])


def paper_arm(gravity: float = 0.0) -> PlanarArm:
    """Table 1: l1 = l2 = 1 m, m1 = 1 kg, m2 = 0.5 kg, uniform thin rods, horizontal plane."""
    return PlanarArm([1.0, 1.0], [1.0, 0.5], gravity=gravity)


def conventional() -> Actuation:
    """One actuator per joint, L = diag(1, 1) (total output 2)."""
    return Actuation.conventional([1.0, 1.0], names=("shoulder", "elbow"))


def case1() -> Actuation:
    """Eq. (23): all three actuators equal, L_act = diag(2/3, 2/3, 2/3)."""
    return Actuation(BIARTICULAR_ALIGNMENT, [2 / 3, 2 / 3, 2 / 3], names=("shoulder", "elbow", "biarticular"))


def case2() -> Actuation:
    """Eq. (24): the bi-articular actuator twice as strong, L_act = diag(1/2, 1/2, 1)."""
    return Actuation(BIARTICULAR_ALIGNMENT, [0.5, 0.5, 1.0], names=("shoulder", "elbow", "biarticular"))


def paper_sweep(n: int = 179, theta1_deg: float = 30.0, margin_deg: float = 1.0) -> np.ndarray:
    """Postures of Figs. 7-9: theta1 fixed, theta2 swept over the open interval (0, pi), shape (n, 2) [rad]."""
    t2 = np.linspace(np.deg2rad(margin_deg), np.pi - np.deg2rad(margin_deg), n)
    return np.column_stack([np.full(n, np.deg2rad(theta1_deg)), t2])


def indices_table(q=PAPER_POSTURE) -> list[dict]:
    """The paper's indices at one posture: one row per (measure, arm) with w_v, w_m, w_r and ratios to conventional.

    Rows are dicts with keys ``measure, arm, w_v, w_m, w_r, ratio_w_v, ratio_w_m, ratio_w_r``.
    """
    arm = paper_arm()
    arms = (("conventional", conventional(), 1.0), ("case 1", case1(), PAPER_C_COMP), ("case 2", case2(), PAPER_C_COMP))
    rows = []
    for measure in TORQUE_MEASURES:
        mp = PAPER_PAYLOAD_MASS if measure == "IME" else None
        base = None
        for name, act, c in arms:
            res = ellipsoid_indices(arm, act, q, measure=measure, c_comp=c, payload_mass=mp)
            vals = {w: float(getattr(res, w)) for w in CAPABILITY_INDICES}
            base = base or vals
            rows.append({"measure": measure, "arm": name, **vals,
                         **{f"ratio_{w}": vals[w] / base[w] for w in vals}})
    return rows


if __name__ == "__main__":  # the demo lives with the figures it draws (figures.main); this module needs no matplotlib
    from manipulability.figures import main

    raise SystemExit(main())
