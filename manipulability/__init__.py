"""actdesign's analysis library: extended manipulability ellipsoids and exact capability sets for arms whose
actuators may span several joints (Yoshida, Hata, Oh, Hori, "Evaluation of Robot Arm Equipped with Bi-articular
Muscles by Extended Manipulability Measures").

Pipeline: arm model -> posture data (J, M, bias) -> actuation (alignment A, limits) -> capability set (ellipsoid or
polytope) -> index (w_v, w_m, w_r). Figures live in :mod:`manipulability.figures` and
:mod:`manipulability.polytope_figures` (they import matplotlib, so they are not imported here); the paper's case
study in :mod:`manipulability.paper`.
"""

from .actuation import Actuation
from .arms import Arm, PinocchioArm, PlanarArm, PostureData
from .ellipsoids import (
    C_COMP_POLICIES,
    ELLIPSOID_MEASURES,
    MEASURES,
    EllipsoidResult,
    ellipsoid_indices,
    ellipsoids_from_data,
    indices_from_semi_axes,
)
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
from .faults import FaultTolerance, single_failures
from .fidelity import FidelityReport, fidelity
from .inscribed import max_volume_inscribed_ellipsoid
from .polytopes import (
    POLYTOPE_MEASURES,
    CapabilityIndices,
    Polytope,
    PolytopeBatch,
    capability_polytope,
    polytopes_from_data,
    unit_ball_volume,
)

__all__ = [
    "Actuation",
    "Arm",
    "PinocchioArm",
    "PlanarArm",
    "PostureData",
    "MEASURES",
    "ELLIPSOID_MEASURES",
    "C_COMP_POLICIES",
    "EllipsoidResult",
    "ellipsoid_indices",
    "ellipsoids_from_data",
    "indices_from_semi_axes",
    "POLYTOPE_MEASURES",
    "CapabilityIndices",
    "Polytope",
    "PolytopeBatch",
    "capability_polytope",
    "polytopes_from_data",
    "unit_ball_volume",
    "max_volume_inscribed_ellipsoid",
    "FidelityReport",
    "fidelity",
    "FaultTolerance",
    "single_failures",
    "DesignError",
    "ModelError",
    "ProtrusionWarning",
    "ShapeError",
    "SingularPostureError",
    "SolverError",
    "UnactuatedJointError",
    "ValueDomainError",
]
