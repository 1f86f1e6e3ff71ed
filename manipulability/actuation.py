"""How actuators drive joints: the alignment matrix of the paper and the actuator limits.

The alignment is either one (n, m) matrix for every posture (pulleys, the paper's arm) or depends on the posture,
:math:`A(q)`: per-posture arrays (N, n, m), or a function of the postures evaluated on demand (a moment-arm model of
:mod:`manipulability.moment_arms`, through :meth:`~manipulability.moment_arms.MomentArmModel.actuation`). Every
analysis reads the alignment through :meth:`Actuation.alignments`; :meth:`Actuation.at_posture` gives the constant
actuation of one posture.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from ._batch import as_postures
from ._validate import check_bool, real_array, real_scalar, short_repr
from .errors import ArgumentTypeError, PostureDependentError, ShapeError, UnactuatedJointError, ValueDomainError

__all__ = ["Actuation", "POSTURE_TOLERANCE"]

#: Largest joint-angle difference [rad] at which a posture matches one of ``Actuation(..., postures=)`` (the same as
#: :data:`manipulability.moment_arms.TABLE_TOLERANCE`).
POSTURE_TOLERANCE = 1e-9


def _finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        i = np.argwhere(~np.isfinite(arr))[0]
        raise ValueDomainError(f"{name} must be finite, got {arr[tuple(i)]} at index {tuple(int(v) for v in i)}")


_BOX_FIELDS = ("lower", "upper", "names", "speed_limits", "symmetric", "_shape")
_SAME = object()  # "keep this field" in Actuation._rebuilt


class _ActuatorBox:
    """The actuator box of an :class:`Actuation`: limits, centre, half-ranges, names."""

    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...]
    symmetric: bool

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
    def total_output(self) -> float:
        """Sum of the actuator ranges' half-widths (the paper's "total actuator output")."""
        return float(self.half_range.sum())

    def index(self, actuator: int | str) -> int:
        """Column index of an actuator given by name or index."""
        if isinstance(actuator, str):
            if actuator not in self.names:
                raise ValueDomainError(f"unknown actuator {actuator!r}; actuators are {list(self.names)}")
            return self.names.index(actuator)
        j = int(actuator)
        if not 0 <= j < len(self.names):
            raise ValueDomainError(f"actuator index {j} out of range 0..{len(self.names) - 1}")
        return j


class _PostureAlignment(_ActuatorBox):
    """The alignment of an :class:`Actuation`: constant (n, m), per posture (N, n, m) or a function of the postures."""

    _fixed: np.ndarray | None
    _varying: "_PerPosture | _Evaluated | None"
    _shape: tuple[int, int]

    @property
    def n_joints(self) -> int:
        """The number of joints n (rows of the alignment)."""
        return self._shape[0]

    @property
    def n_actuators(self) -> int:
        """The number of actuators m (columns of the alignment)."""
        return self._shape[1]

    @property
    def is_conventional(self) -> bool:
        """Whether this is the conventional arm's alignment: one actuator per joint, :math:`A = I` (never for
        :math:`A(q)`)."""
        A = self._fixed
        return A is not None and A.shape[0] == A.shape[1] and bool(np.allclose(A, np.eye(A.shape[0])))

    @property
    def posture_dependent(self) -> bool:
        """Whether the alignment depends on the posture (per-posture arrays or a moment-arm model)."""
        return self._fixed is None

    @property
    def alignment(self) -> np.ndarray:
        """The constant alignment (n, m); :class:`PostureDependentError` for :math:`A(q)` (use :meth:`alignments`)."""
        if self._fixed is None:
            raise PostureDependentError("the alignment of this actuation depends on the posture: use "
                                        "actuation.alignments(q) (N, n, m), or at_posture(A) for one posture")
        return self._fixed

    def alignments(self, data_or_q, *, spanning: bool = True) -> np.ndarray:
        r"""The alignment :math:`A(q_i)` at each posture, (N, n, m) (a read-only broadcast for a constant one).

        Parameters
        ----------
        data_or_q : a :class:`~manipulability.arms.PostureData` (its ``q``) or postures (N, n) or (n,).
        spanning : check that the actuators with a range span the joints at every posture of a model (one line naming
            the posture where they do not); ``False`` for quantities that need no spanning set, e.g. a support.
        """
        q = getattr(data_or_q, "q", data_or_q)
        Q, _ = as_postures(q, self.n_joints)
        if self._fixed is not None:
            return np.broadcast_to(self._fixed, (Q.shape[0],) + self._fixed.shape)
        assert self._varying is not None
        return self._varying.at(Q, self.half_range > 0 if spanning else None)

    def _at_checked(self, alignment: np.ndarray) -> "Actuation":
        """:meth:`at_posture` for a row of :meth:`alignments` (already finite, of this shape and spanning the joints
        with the active actuators): the same fields without validating them again (the per-posture analysis path)."""
        out = object.__new__(Actuation)
        A = np.array(alignment, dtype=float)
        A.setflags(write=False)
        for nm, v in {**{f: getattr(self, f) for f in _BOX_FIELDS}, "_fixed": A, "_varying": None}.items():
            object.__setattr__(out, nm, v)
        return out


@dataclass(frozen=True, eq=False)
class Actuation(_PostureAlignment):
    r"""Actuators of an arm: alignment matrix ``A`` (eq. 10-11), constant or :math:`A(q)`, and actuator limits (eq. 12).

    Joint torques are :math:`\tau = A(q)\,u` with ``u`` the actuator torques (or forces, with the moment arms folded
    into ``A``). Column ``j`` of ``A`` is actuator ``j``: a mono-articular actuator has one non-zero entry, a
    bi-articular one two. For a muscle or a linear actuator with length :math:`l_j(q)`,
    :math:`A_{ij}(q) = -\partial l_j/\partial q_i`.

    Parameters
    ----------
    alignment : (n_joints, n_actuators) the paper's :math:`A_{lign}`, the same at every posture; or
        (N, n_joints, n_actuators) one matrix per posture: posture ``i`` of the posture data gets ``alignment[i]``
        (see ``postures``). A moment-arm model gives an actuation evaluated at any posture
        (:meth:`~manipulability.moment_arms.MomentArmModel.actuation`, or :meth:`from_function`).
    limits : either one array (n_actuators,) of positive symmetric limits, :math:`|u_i| \le L_i`, or a tuple
        ``(lower, upper)`` of arrays with ``lower <= upper`` (e.g. pull-only muscles, ``0 <= u_i <= F_max``).
        Zero ranges (a failed or vanishing actuator) need ``allow_zero=True``.
    names : optional actuator names (default ``a1, a2, ...``).
    speed_limits : optional positive (n_actuators,) actuator speed limits, :math:`|A^T \dot q| \le v_{max}`.
    allow_zero : accept actuators with a zero range (failed actuators, actuators an optimiser removed); the remaining
        ones must still actuate every joint (at every posture).
    postures : optional (N, n_joints) postures of a per-posture ``alignment``: the postures of the data are then
        matched to these (within :data:`POSTURE_TOLERANCE` rad, any order, any subset) instead of by position.

    The box of actuator torques is written as a centre plus half-ranges,
    :math:`u = u_c + \mathrm{diag}(r)\,s` with :math:`\|s\|_\infty \le 1`; for symmetric limits :math:`u_c = 0` and
    :math:`r = L` (the paper's :math:`L_{act}`).
    """

    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...]
    speed_limits: np.ndarray | None = None
    symmetric: bool = field(default=True)
    _fixed: np.ndarray | None = field(default=None, repr=False)
    _varying: "_PerPosture | _Evaluated | None" = field(default=None, repr=False)
    _shape: tuple[int, int] = field(default=(0, 0), repr=False)

    def __init__(self, alignment, limits, *, names=None, speed_limits=None, allow_zero: bool = False,
                 postures=None):
        A = _alignment(alignment)
        if A.ndim == 3:
            varying: _PerPosture | None = _PerPosture(A, postures)
        elif postures is not None:
            raise ShapeError(f"postures= goes with per-posture alignments (N, n_joints, n_actuators); got a constant "
                             f"alignment of shape {A.shape}")
        else:
            varying = None
        self._fill(A if varying is None else None, varying, A.shape[-2:], limits, names, speed_limits, allow_zero)

    def _fill(self, fixed, varying, shape, limits, names, speed_limits, allow_zero) -> None:
        """Set every field from validated arguments (:func:`_fields`)."""
        for nm, obj in _fields(fixed, varying, shape, limits, names, speed_limits, allow_zero).items():
            object.__setattr__(self, nm, obj)

    @classmethod
    def from_function(cls, alignment_of: Callable[[np.ndarray], np.ndarray], n_joints: int, n_actuators: int, limits,
                      *, names=None, speed_limits=None, allow_zero: bool = False, label: str = "A(q)"
                      ) -> "Actuation":
        r"""An actuation whose alignment :math:`A(q)` is evaluated at the postures each analysis asks about.

        Parameters
        ----------
        alignment_of : ``Q (N, n_joints) -> (N, n_joints, n_actuators)``, e.g. a moment-arm model's ``moment_arms``.
        n_joints, n_actuators : the shape of one posture's alignment.
        limits, names, speed_limits, allow_zero : as for :class:`Actuation`.
        label : what :func:`repr` shows for the alignment.

        The spanning check (every joint actuated) runs at each evaluation and names the posture where it fails.
        """
        if not callable(alignment_of):
            raise ArgumentTypeError(f"alignment_of must be a function of the postures, got "
                                    f"{type(alignment_of).__name__}")
        shape = (int(n_joints), int(n_actuators))
        if min(shape) < 1:
            raise ShapeError(f"n_joints and n_actuators must be positive, got {shape}")
        self = object.__new__(cls)
        self._fill(None, _Evaluated(alignment_of, shape, str(label)), shape, limits, names, speed_limits, allow_zero)
        return self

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

    def at_posture(self, alignment) -> "Actuation":
        """The constant actuation with one posture's alignment (n, m) (e.g. ``alignments(q)[i]``) and the same
        limits, names, speed limits and failed actuators."""
        A = _alignment(alignment)
        if A.shape != self._shape:
            raise ShapeError(f"at_posture needs one posture's alignment of shape {self._shape}, got {A.shape}")
        return self._rebuilt(A, self.limits, bool(np.any(self.half_range == 0)))

    def _rebuilt(self, alignment, limits, allow_zero: bool, speed_limits: object = _SAME) -> "Actuation":
        """The same actuation with other limits (and another alignment unless ``None``, other speed limits if
        given)."""
        kw = {"names": self.names, "allow_zero": allow_zero,
              "speed_limits": self.speed_limits if speed_limits is _SAME else speed_limits}
        if alignment is not None:
            return Actuation(alignment, limits, **kw)  # type: ignore[arg-type]
        if self._varying is not None:
            return self._varying.rebuilt(self._shape, limits, kw)
        return Actuation(self._fixed, limits, **kw)  # type: ignore[arg-type]

    def with_limits(self, limits, *, allow_zero: bool = False) -> "Actuation":
        """The same alignment (constant or :math:`A(q)`) with other limits."""
        return self._rebuilt(None, limits, allow_zero)

    def with_speed_limits(self, speed_limits) -> "Actuation":
        """The same actuation with other actuator speed limits (``None``: none)."""
        return self._rebuilt(None, self.limits, bool(np.any(self.half_range == 0)), speed_limits)

    def with_failed(self, actuator: int | str) -> "Actuation":
        """The same actuation with one actuator failed (its limits set to zero)."""
        j = self.index(actuator)
        lo, hi = self.lower.copy(), self.upper.copy()
        lo[j] = hi[j] = 0.0
        return self._rebuilt(None, hi if self.symmetric else (lo, hi), True)

    def with_alignment(self, alignment) -> "Actuation":
        """The same limits with another alignment ((n, m), or (N, n, m) per posture)."""
        return self._rebuilt(alignment, self.limits, bool(np.any(self.half_range == 0)))

    def torque_ellipsoid_factor(self, c_comp: float = 1.0) -> np.ndarray:
        r"""The matrix :math:`B = c_{comp}^{-1} L_{act}^{-1} A^{+}` (m, n) of eq. (18): :math:`E = B^T B`.

        Actuators with zero range are left out of :math:`A^+` (they cannot contribute) and contribute no row. For
        :math:`A(q)` it raises :class:`PostureDependentError`: take it from ``at_posture(A_i)``.
        """
        c_comp = real_scalar(c_comp, "c_comp", finite=False, what="a positive number")
        if not np.isfinite(c_comp) or c_comp <= 0:
            raise ValueDomainError(f"c_comp must be a positive number, got {c_comp}")
        active = self.half_range > 0
        A = self.alignment[:, active]
        return (np.linalg.pinv(A) / self.half_range[active][:, None]) / c_comp

    def __repr__(self) -> str:
        lim = self.upper.tolist() if self.symmetric else (self.lower.tolist(), self.upper.tolist())
        al = self._varying.describe(self._shape) if self._varying is not None else repr(self.alignment.tolist())
        return f"Actuation(alignment={al}, limits={lim}, names={list(self.names)})"


# -- posture-dependent alignments ----------------------------------------------------------------------------------
class _PerPosture:
    """Alignments given per posture (N, n, m), matched to the data by position or by ``postures`` (N, n)."""

    def __init__(self, A: np.ndarray, postures):
        self.A = A
        A.setflags(write=False)
        self.postures = None
        if postures is not None:
            P = real_array(postures, "postures", finite=False, what="joint angles [rad]")
            if P.shape != A.shape[:2]:
                raise ShapeError(f"postures must have shape {A.shape[:2]} (one posture (n_joints,) per alignment), "
                                 f"got {P.shape}")
            _finite("postures", P)
            P.setflags(write=False)
            self.postures = P

    def describe(self, shape: tuple[int, int]) -> str:
        return f"<{self.A.shape[0]} postures of {shape}>"

    def rebuilt(self, shape: tuple[int, int], limits, kw: dict) -> Actuation:
        return Actuation(self.A, limits, postures=self.postures, **kw)

    def at(self, Q: np.ndarray, active: np.ndarray | None) -> np.ndarray:
        N = self.A.shape[0]
        if self.postures is None:
            if Q.shape[0] != N:
                raise ShapeError(f"the actuation has alignments for {N} postures (matched by position) but "
                                 f"{Q.shape[0]} postures came; pass postures= to match them by joint angles")
            return self.A
        rows = np.empty(Q.shape[0], dtype=int)
        for i, qi in enumerate(Q):
            dev = np.max(np.abs(self.postures - qi), axis=1)
            k = int(np.argmin(dev))
            if dev[k] > POSTURE_TOLERANCE:
                raise ValueDomainError(f"posture {i} (q = {qi.tolist()} rad) is not among the actuation's "
                                       f"{N} postures (nearest differs by {dev[k]:.3g} rad > {POSTURE_TOLERANCE:g})")
            rows[i] = k
        return self.A[rows]


class _Evaluated:
    """An alignment function ``Q (N, n) -> (N, n, m)``, checked at each evaluation."""

    def __init__(self, function: Callable[[np.ndarray], np.ndarray], shape: tuple[int, int], label: str):
        self.function, self.shape, self.label = function, shape, label

    def describe(self, shape: tuple[int, int]) -> str:
        return f"<{self.label} {shape} per posture>"

    def rebuilt(self, shape: tuple[int, int], limits, kw: dict) -> Actuation:
        return Actuation.from_function(self.function, shape[0], shape[1], limits, label=self.label, **kw)

    def at(self, Q: np.ndarray, active: np.ndarray | None) -> np.ndarray:
        A = real_array(self.function(Q), f"{self.label}", finite=False)
        if A.shape != (Q.shape[0],) + self.shape:
            raise ShapeError(f"{self.label} must give alignments of shape {(Q.shape[0],) + self.shape} at "
                             f"{Q.shape[0]} postures, got {A.shape}")
        bad = ~np.all(np.isfinite(A), axis=(1, 2))
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueDomainError(f"{self.label} is not finite at posture {i} (q = {Q[i].tolist()} rad)")
        if active is not None:
            _check_spans_each(A[:, :, active], self.shape[0], lambda i: f"at posture {i} (q = {Q[i].tolist()} rad)")
        return A


# -- validation of the constructor's arguments (one line per failure, naming the actuator) -------------------------
def _fields(fixed, varying, shape, limits, names, speed_limits, allow_zero) -> dict[str, object]:
    """Every field of an (n, m) actuation: limits, names and speed limits validated, the alignment spanning the joints
    with the active actuators (at every posture of per-posture arrays), arrays read-only."""
    allow_zero = check_bool(allow_zero, "allow_zero")
    n, m = shape
    symmetric = not isinstance(limits, tuple)
    if isinstance(limits, tuple):
        lo, hi = _box_limits(limits, m, allow_zero)
    else:
        L = _symmetric_limits(limits, m, allow_zero)
        lo, hi = -L, L.copy()
    if not np.any(hi > lo):
        raise ValueDomainError("at least one actuator must have a positive range (all limits are zero)")
    names = _names(names, m)
    _check_magnitudes(lo, hi, names)
    speed_limits = None if speed_limits is None else _speed_limits(speed_limits, m)
    if fixed is not None:
        _check_spans_joints(fixed[:, hi > lo], n)  # an actuator with zero range contributes nothing
        fixed.setflags(write=False)
    elif isinstance(varying, _PerPosture):
        _check_spans_each(varying.A[:, :, hi > lo], n, lambda i: f"at posture {i}")
    for val in (lo, hi) if speed_limits is None else (lo, hi, speed_limits):
        val.setflags(write=False)
    return {"lower": lo, "upper": hi, "names": names, "speed_limits": speed_limits, "symmetric": symmetric,
            "_fixed": fixed, "_varying": varying, "_shape": (n, m)}


#: The largest magnitude of a limit or an alignment coefficient, and the smallest largest half-range, that the
#: capability sets compute with in double precision (their squares and products stay representable; a study file
#: caps every number at the same 1e12). Beyond them the indices overflow or underflow to inf, 0 or NaN.
MAX_MAGNITUDE = 1e12
MIN_RANGE = 1e-12
#: The smallest positive half-range beside the largest: far below it the closed forms' squares overflow (a range
#: 1e-100 of the largest gave MFE w_v NaN, 1e-160 w_v and w_m inf). Solvers' near-zeros (1e-16 of the largest) are
#: far above it; an actuator to leave out has the range 0.
MIN_RANGE_RATIO = 1e-60


def _check_magnitudes(lo: np.ndarray, hi: np.ndarray, names: tuple[str, ...]) -> None:
    big = float(max(np.max(np.abs(lo)), np.max(np.abs(hi))))
    if big > MAX_MAGNITUDE:
        raise ValueDomainError(f"limits must have magnitudes at most {MAX_MAGNITUDE:g} (check the units), got {big:g}")
    half = (hi - lo) / 2
    widest = float(np.max(half))
    if widest < MIN_RANGE:
        raise ValueDomainError(f"the largest half-range of the limits is {widest:g}; expected at least {MIN_RANGE:g} "
                               "(check the units)")
    tiny = (half > 0) & (half < MIN_RANGE_RATIO * widest)
    if np.any(tiny):
        j = int(np.argmax(tiny))
        raise ValueDomainError(f"actuator {names[j]}'s half-range {half[j]:g} is below {MIN_RANGE_RATIO:g} of the "
                               f"largest ({widest:g}): double precision cannot compute with both; give it the range 0 "
                               "(allow_zero=True) to leave it out, or a larger limit")


def _alignment(alignment) -> np.ndarray:
    """The alignment as a finite (n, m) or (N, n, m) float array (a 1-D row becomes one joint)."""
    A = real_array(alignment, "alignment", finite=False)
    if A.ndim == 1:
        A = A[None, :]
    if A.ndim not in (2, 3) or A.size == 0:
        raise ShapeError(f"alignment must be a 2-D array (n_joints, n_actuators) or a 3-D array (N postures, "
                         f"n_joints, n_actuators), got shape {np.shape(alignment)}")
    _finite("alignment", A)
    biggest = float(np.max(np.abs(A))) if A.size else 0.0
    if biggest > MAX_MAGNITUDE:
        raise ValueDomainError(f"alignment coefficients must have magnitudes at most {MAX_MAGNITUDE:g} (check the "
                               f"units), got {biggest:g}")
    if 0 < biggest < MIN_RANGE:  # all zero is left to the spanning checks, which name the joints
        raise ValueDomainError(f"the largest alignment coefficient is {biggest:g} in magnitude; expected at least "
                               f"{MIN_RANGE:g} (check the units)")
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


def _check_spans_joints(active_alignment: np.ndarray, n: int, where: str = "") -> None:
    """The active actuators' columns must span the n joint torques (no joint left unactuated)."""
    if np.linalg.matrix_rank(active_alignment) < n:
        at = f" {where}" if where else ""
        dead = [i for i in range(n) if not np.any(active_alignment[i] != 0)]
        if dead:
            who = ", ".join(f"joint {i + 1}" for i in dead)
            raise UnactuatedJointError(f"alignment leaves {who} unactuated{at} (row of zeros among active actuators)")
        raise UnactuatedJointError(
            f"alignment has rank {np.linalg.matrix_rank(active_alignment)} < {n} joints{at}: the actuators cannot "
            f"produce every joint torque direction"
        )


def _check_spans_each(active: np.ndarray, n: int, where: Callable[[int], str]) -> None:
    """:func:`_check_spans_joints` at every posture of (N, n, m_active) alignments, naming the first that fails."""
    if active.shape[2] < n:
        _check_spans_joints(active[0], n, where(0))
    ranks = np.linalg.matrix_rank(active)
    if np.any(ranks < n):
        i = int(np.argmax(ranks < n))
        _check_spans_joints(active[i], n, where(i))
