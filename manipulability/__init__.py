"""actdesign's analysis library: extended manipulability ellipsoids and exact capability sets for arms whose
actuators may span several joints (Yoshida, Hata, Oh, Hori, "Evaluation of Robot Arm Equipped with Bi-articular
Muscles by Extended Manipulability Measures").

Pipeline: arm model -> posture data (J, M, bias) -> actuation (alignment A, limits) -> capability set (ellipsoid or
polytope) -> index (w_v, w_m, w_r).
"""

from .actuation import Actuation
from .arms import Arm, PinocchioArm, PlanarArm, PostureData
from .ellipsoids import MEASURES, EllipsoidResult, ellipsoid_indices, indices_from_semi_axes
from .errors import (
    DesignError,
    ModelError,
    ProtrusionWarning,
    ShapeError,
    SingularPostureError,
    SolverError,
    UnactuatedJointError,
    ValueDomainError,
)

__all__ = [
    "Actuation",
    "Arm",
    "PinocchioArm",
    "PlanarArm",
    "PostureData",
    "MEASURES",
    "EllipsoidResult",
    "ellipsoid_indices",
    "indices_from_semi_axes",
    "DesignError",
    "ModelError",
    "ProtrusionWarning",
    "ShapeError",
    "SingularPostureError",
    "SolverError",
    "UnactuatedJointError",
    "ValueDomainError",
]
