"""How actuators drive joints: the alignment matrix of the paper and the actuator limits."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from ._validate import check_bool, real_array, real_scalar, short_repr
from .errors import ArgumentTypeError, ShapeError, UnactuatedJointError, ValueDomainError

__all__ = ["Actuation"]


def _finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        i = np.argwhere(~np.isfinite(arr))[0]
        raise ValueDomainError(f"{name} must be finite, got {arr[tuple(i)]} at index {tuple(int(v) for v in i)}")


@dataclass(frozen=True, eq=False)
class Actuation:
    r"""Actuators of an arm: alignment matrix ``A`` (eq. 10-11) and actuator limits (eq. 12).

    Joint torques are :math:`\tau = A\,u` with ``u`` the actuator torques (or forces times moment arms folded into
    ``A``). Column ``j`` of ``A`` is actuator ``j``: a mono-articular actuator has one non-zero entry, a bi-articular
    one two.

    Parameters
    ----------
    alignment : (n_joints, n_actuators) the paper's :math:`A_{lign}`.
    limits : either one array (n_actuators,) of positive symmetric limits, :math:`|u_i| \le L_i`, or a tuple
        ``(lower, upper)`` of arrays with ``lower <= upper`` (e.g. pull-only muscles, ``0 <= u_i <= F_max``).
        Zero ranges (a failed or vanishing actuator) need ``allow_zero=True``.
    names : optional actuator names (default ``a1, a2, ...``).
    speed_limits : optional positive (n_actuators,) actuator speed limits, :math:`|A^T \dot q| \le v_{max}`.
    allow_zero : accept actuators with a zero range (failed actuators, actuators an optimiser removed); the remaining
        ones must still actuate every joint.

    The box of actuator torques is written as a centre plus half-ranges,
    :math:`u = u_c + \mathrm{diag}(r)\,s` with :math:`\|s\|_\infty \le 1`; for symmetric limits :math:`u_c = 0` and
    :math:`r = L` (the paper's :math:`L_{act}`).
    """

    alignment: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...]
    speed_limits: np.ndarray | None = None
    symmetric: bool = field(default=True)

    def __init__(self, alignment, limits, *, names=None, speed_limits=None, allow_zero: bool = False):
        A = _alignment(alignment)
        allow_zero = check_bool(allow_zero, "allow_zero")
        n, m = A.shape
        if isinstance(limits, tuple):
            lo, hi = _box_limits(limits, m, allow_zero)
            symmetric = False
        else:
            L = _symmetric_limits(limits, m, allow_zero)
            lo, hi, symmetric = -L, L.copy(), True
        if not np.any(hi > lo):
            raise ValueDomainError("at least one actuator must have a positive range (all limits are zero)")
        names = _names(names, m)
        speed_limits = None if speed_limits is None else _speed_limits(speed_limits, m)
        _check_spans_joints(A[:, hi > lo], n)  # an actuator with zero range contributes nothing
        for nm, val in (("alignment", A), ("lower", lo), ("upper", hi)):
            val.setflags(write=False)
            object.__setattr__(self, nm, val)
        if speed_limits is not None:
            speed_limits.setflags(write=False)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "speed_limits", speed_limits)
        object.__setattr__(self, "symmetric", symmetric)

    @classmethod
    def conventional(cls, limits, *, names=None, speed_limits=None) -> "Actuation":
        """One actuator per joint (``A = I``): the conventional arm of the paper."""
        if isinstance(limits, tuple):
            n = np.atleast_1d(limits[0]).size
        else:
            n = np.atleast_1d(limits).size
        if names is None:
            names = tuple(f"mono{j + 1}" for j in range(n))
        return cls(np.eye(n), limits, names=names, speed_limits=speed_limits)

    # -- derived quantities ---------------------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """The number of joints n (rows of the alignment)."""
        return self.alignment.shape[0]

    @property
    def n_actuators(self) -> int:
        """The number of actuators m (columns of the alignment)."""
        return self.alignment.shape[1]

    @property
    def centre(self) -> np.ndarray:
        """Centre of the actuator box, :math:`u_c = (lower + upper)/2` (zero for symmetric limits)."""
        return 0.5 * (self.lower + self.upper)

    @property
    def half_range(self) -> np.ndarray:
        """Half-ranges :math:`r = (upper - lower)/2`; the paper's :math:`L_{act}` diagonal for symmetric limits."""
        return 0.5 * (self.upper - self.lower)

    @property
    def limits(self):
        """The limits as given: one array for symmetric limits, ``(lower, upper)`` otherwise."""
        return self.upper.copy() if self.symmetric else (self.lower.copy(), self.upper.copy())

    @property
    def is_conventional(self) -> bool:
        """Whether this is the conventional arm's alignment: one actuator per joint, :math:`A = I`."""
        A = self.alignment
        return A.shape[0] == A.shape[1] and bool(np.allclose(A, np.eye(A.shape[0])))

    @property
    def total_output(self) -> float:
        """Sum of the actuator ranges' half-widths (the paper's "total actuator output")."""
        return float(self.half_range.sum())

    def with_limits(self, limits, *, allow_zero: bool = False) -> "Actuation":
        """The same alignment with other limits."""
        return Actuation(self.alignment, limits, names=self.names, speed_limits=self.speed_limits,
                         allow_zero=allow_zero)

    def with_failed(self, actuator: int | str) -> "Actuation":
        """The same actuation with one actuator failed (its limits set to zero)."""
        j = self.index(actuator)
        lo, hi = self.lower.copy(), self.upper.copy()
        lo[j] = hi[j] = 0.0
        lim = hi if self.symmetric else (lo, hi)
        return Actuation(self.alignment, lim, names=self.names, speed_limits=self.speed_limits, allow_zero=True)

    def index(self, actuator: int | str) -> int:
        """Column index of an actuator given by name or index."""
        if isinstance(actuator, str):
            if actuator not in self.names:
                raise ValueDomainError(f"unknown actuator {actuator!r}; actuators are {list(self.names)}")
            return self.names.index(actuator)
        j = int(actuator)
        if not 0 <= j < self.n_actuators:
            raise ValueDomainError(f"actuator index {j} out of range 0..{self.n_actuators - 1}")
        return j

    def with_alignment(self, alignment) -> "Actuation":
        """The same limits with another alignment."""
        return Actuation(alignment, self.limits, names=self.names, speed_limits=self.speed_limits,
                         allow_zero=bool(np.any(self.half_range == 0)))

    def torque_ellipsoid_factor(self, c_comp: float = 1.0) -> np.ndarray:
        r"""The matrix :math:`B = c_{comp}^{-1} L_{act}^{-1} A^{+}` (m, n) of eq. (18): :math:`E = B^T B`.

        Actuators with zero range are left out of :math:`A^+` (they cannot contribute) and contribute no row.
        """
        c_comp = real_scalar(c_comp, "c_comp", finite=False, what="a positive number")
        if not np.isfinite(c_comp) or c_comp <= 0:
            raise ValueDomainError(f"c_comp must be a positive number, got {c_comp}")
        active = self.half_range > 0
        A = self.alignment[:, active]
        return (np.linalg.pinv(A) / self.half_range[active][:, None]) / c_comp

    def __repr__(self) -> str:
        lim = self.upper.tolist() if self.symmetric else (self.lower.tolist(), self.upper.tolist())
        return f"Actuation(alignment={self.alignment.tolist()}, limits={lim}, names={list(self.names)})"


# -- validation of the constructor's arguments (one line per failure, naming the actuator) -------------------------
def _alignment(alignment) -> np.ndarray:
    """The alignment as a finite (n, m) float array (a 1-D row becomes one joint)."""
    A = real_array(alignment, "alignment", finite=False)
    if A.ndim == 1:
        A = A[None, :]
    if A.ndim != 2 or A.size == 0:
        raise ShapeError(f"alignment must be a 2-D array (n_joints, n_actuators), got shape {np.shape(alignment)}")
    _finite("alignment", A)
    return A


def _box_limits(limits: tuple, m: int, allow_zero: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` limits: m entries each, finite, not crossed, a positive range unless ``allow_zero``."""
    if len(limits) != 2:
        raise ShapeError(f"limits as a tuple must be (lower, upper), got a tuple of {len(limits)}")
    lo = np.atleast_1d(real_array(limits[0], "lower limits", finite=False))
    hi = np.atleast_1d(real_array(limits[1], "upper limits", finite=False))
    for nm, arr in (("lower limits", lo), ("upper limits", hi)):
        if arr.shape != (m,):
            raise ShapeError(f"{nm} must have {m} entries (one per actuator, columns of alignment), got shape "
                             f"{arr.shape}")
        _finite(nm, arr)
    if np.any(lo > hi):
        i = int(np.argmax(lo > hi))
        raise ValueDomainError(f"limits are crossed for actuator {i + 1}: lower {lo[i]} > upper {hi[i]}")
    if not allow_zero and np.any(lo == hi):
        i = int(np.argmax(lo == hi))
        raise ValueDomainError(
            f"limits of actuator {i + 1} have zero range (lower = upper = {lo[i]}); expected lower < upper, "
            "or allow_zero=True for a failed actuator"
        )
    return lo, hi


def _symmetric_limits(limits, m: int, allow_zero: bool) -> np.ndarray:
    """Symmetric limits ``L`` (|u| <= L): m finite entries, positive (or zero with ``allow_zero``)."""
    L = np.atleast_1d(real_array(limits, "limits", finite=False))
    if L.shape != (m,):
        raise ShapeError(f"limits must have {m} entries (one per actuator, columns of alignment), got shape "
                         f"{L.shape}")
    _finite("limits", L)
    bad = L < 0 if allow_zero else L <= 0
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueDomainError(
            f"limits must be positive (symmetric |u| <= L), got {L[i]} for actuator {i + 1}"
            + ("" if allow_zero else "; a failed or vanishing actuator needs allow_zero=True")
        )
    return L


def _names(names, m: int) -> tuple[str, ...]:
    """The m unique actuator names (``a1 .. am`` by default)."""
    if names is None:
        return tuple(f"a{j + 1}" for j in range(m))
    if isinstance(names, (str, bytes)) or not isinstance(names, Iterable):
        raise ArgumentTypeError(f"names must be a sequence of {m} strings (one per actuator), got "
                                f"{type(names).__name__} {short_repr(names)}")
    out = tuple(names)
    for s in out:
        if not isinstance(s, str) or not s or s != s.strip() or not s.isprintable():
            raise ArgumentTypeError(f"names must be non-empty strings without control characters or leading or "
                                    f"trailing whitespace, got {short_repr(s)}")
    out = tuple(str(s) for s in out)
    if len(out) != m:
        raise ShapeError(f"names must have {m} entries (one per actuator), got {len(out)}")
    if len(set(out)) != m:
        raise ValueDomainError(f"actuator names must be unique, got {list(out)}")
    return out


def _speed_limits(speed_limits, m: int) -> np.ndarray:
    """The m finite positive actuator speed limits."""
    v = np.atleast_1d(real_array(speed_limits, "speed_limits", finite=False))
    if v.shape != (m,):
        raise ShapeError(f"speed_limits must have {m} entries (one per actuator), got shape {v.shape}")
    _finite("speed_limits", v)
    if np.any(v <= 0):
        i = int(np.argmax(v <= 0))
        raise ValueDomainError(f"speed_limits must be positive, got {v[i]} for actuator {i + 1}")
    return v


def _check_spans_joints(active_alignment: np.ndarray, n: int) -> None:
    """The active actuators' columns must span the n joint torques (no joint left unactuated)."""
    if np.linalg.matrix_rank(active_alignment) < n:
        dead = [i for i in range(n) if not np.any(active_alignment[i] != 0)]
        if dead:
            who = ", ".join(f"joint {i + 1}" for i in dead)
            raise UnactuatedJointError(f"alignment leaves {who} unactuated (row of zeros among active actuators)")
        raise UnactuatedJointError(
            f"alignment has rank {np.linalg.matrix_rank(active_alignment)} < {n} joints: the actuators cannot produce "
            f"every joint torque direction"
        )
