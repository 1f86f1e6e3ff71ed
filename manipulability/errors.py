"""Exception and warning types of actdesign.

Every error raised on purpose by actdesign derives from :class:`DesignError`; each subclass also inherits the
built-in exception it refines, so ``except ValueError`` keeps working for callers that do not know our types.
"""

from __future__ import annotations

__all__ = [
    "DesignError",
    "ShapeError",
    "ValueDomainError",
    "ArgumentTypeError",
    "UnactuatedJointError",
    "PostureDependentError",
    "ModelError",
    "SingularPostureError",
    "SolverError",
    "ProtrusionWarning",
]


class DesignError(Exception):
    """Base class of every error actdesign raises on purpose."""


class ShapeError(DesignError, ValueError):
    """An array has the wrong shape: the message says what was expected and what came."""


class ValueDomainError(DesignError, ValueError):
    """A value is outside its domain (NaN, inf, non-positive limit, crossed bounds, unknown name)."""


class ArgumentTypeError(DesignError, TypeError):
    """An argument has the wrong type (text, complex, bool, an object where real numbers belong)."""


class UnactuatedJointError(DesignError, ValueError):
    """The alignment matrix leaves a joint (or a joint direction) without any actuator."""


class ModelError(DesignError, ValueError):
    """An arm model cannot be built or used (URDF that does not parse, missing frame, unsupported joint)."""


class SingularPostureError(DesignError, ValueError):
    """A posture is singular (the Jacobian loses rank) where a finite answer was required."""


class SolverError(DesignError, RuntimeError):
    """A numerical solver failed; ``status`` carries the solver's own status string."""

    def __init__(self, message: str, status: str | None = None, solver: str | None = None):
        super().__init__(message)
        self.status = status
        self.solver = solver


class ProtrusionWarning(UserWarning):
    """An index was computed from an ellipsoid that leaves the exact capability set (it promises output the arm
    cannot give)."""


class PostureDependentError(ValueDomainError):
    """A posture-dependent actuation was asked for its one alignment matrix; use ``alignments(q)`` instead."""
