"""actdesign's analysis library: extended manipulability ellipsoids and exact capability sets for arms whose
actuators may span several joints (Yoshida, Hata, Oh, Hori, "Evaluation of Robot Arm Equipped with Bi-articular
Muscles by Extended Manipulability Measures").

Pipeline: arm model -> posture data (J, M, bias) -> actuation (alignment A, limits) -> capability set (ellipsoid or
polytope) -> index (w_v, w_m, w_r). Figures live in :mod:`manipulability.figures` and
:mod:`manipulability.polytope_figures` (they import matplotlib, so they are not imported here); the paper's case
study in :mod:`manipulability.paper`. The words (measures, indices, representations, aggregates) are defined once in
:mod:`manipulability.vocabulary`, the zonotope mathematics in :mod:`manipulability.zonotope`, the torque-to-output
maps in :mod:`manipulability.output_maps`.
"""

from .actuation import Actuation
from .arms import Arm, PinocchioArm, PlanarArm, PostureData
from .ellipsoid_result import EllipsoidResult, indices_from_semi_axes
from .ellipsoids import ELLIPSOID_MEASURES, ellipsoid_indices, ellipsoids_from_data
from .errors import (
    DesignError,
    ModelError,
    PostureDependentError,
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
)
from .section import section_polytope, section_polytopes  # also registers the large-MFE path of polytopes
from .vocabulary import (
    AGGREGATES,
    C_COMP_POLICIES,
    CAPABILITY_INDICES,
    INDICES,
    MEASURES,
    REPRESENTATIONS,
    TORQUE_MEASURES,
)
from .zonotope import unit_ball_volume

__all__ = [
    "section_polytope",
    "section_polytopes",
    "Actuation",
    "Arm",
    "PinocchioArm",
    "PlanarArm",
    "PostureData",
    "MEASURES",
    "TORQUE_MEASURES",
    "ELLIPSOID_MEASURES",
    "CAPABILITY_INDICES",
    "INDICES",
    "REPRESENTATIONS",
    "AGGREGATES",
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
    "PostureDependentError",
    "ProtrusionWarning",
    "ShapeError",
    "SingularPostureError",
    "SolverError",
    "UnactuatedJointError",
    "ValueDomainError",
]
