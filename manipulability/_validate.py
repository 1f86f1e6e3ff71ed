"""Coercion of public arguments to real float arrays and scalars, refusing what is not a real number.

Every public constructor and function of actdesign passes its numeric arguments through :func:`real_array` or
:func:`real_scalar`, so text, complex numbers (even with a zero imaginary part), bools, ragged lists, object arrays
and non-finite values are refused with one line naming the argument instead of failing inside numpy.
"""

from __future__ import annotations

import numbers

import numpy as np

from .errors import ArgumentTypeError, ShapeError, ValueDomainError

__all__ = ["real_array", "real_scalar", "check_bool", "check_instance", "MAX_ABS_ANGLE", "MAX_ABS_RATE", "short_repr"]

#: The largest joint angle magnitude [rad] accepted: beyond it sums of angles and their sines lose all precision.
MAX_ABS_ANGLE = 1e6
#: The largest joint speed magnitude [rad/s] accepted: its square must stay representable in the velocity bias.
MAX_ABS_RATE = 1e6

_KIND_NAMES = {"c": "complex", "b": "bool", "U": "str", "S": "bytes", "O": "object", "V": "void", "M": "datetime",
               "m": "timedelta"}


def _type_name(value) -> str:
    return type(value).__name__


def real_array(value, name: str, *, ndim: int | None = None, shape: tuple[int | None, ...] | None = None,
               finite: bool = True, what: str = "real numbers") -> np.ndarray:
    """``value`` as a float array, or a project error naming ``name``.

    Parameters
    ----------
    value : the argument.
    name : the argument's name, for the message.
    ndim : the required number of dimensions (``None``: any).
    shape : the required shape; ``None`` entries match any length (``None``: any).
    finite : refuse NaN and infinite entries.
    what : what the entries are, for the message (e.g. ``"joint angles [rad]"``).
    """
    if value is None or isinstance(value, (str, bytes, dict, set)):
        raise ArgumentTypeError(f"{name} must be {what}, got {_type_name(value)}")
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        raise ShapeError(f"{name} must be a rectangular array of {what}, got a ragged sequence") from None
    kind = arr.dtype.kind
    if kind in _KIND_NAMES:
        raise ArgumentTypeError(f"{name} must be {what}, got {_KIND_NAMES[kind]}")
    try:
        arr = arr.astype(float)
    except (ValueError, TypeError, OverflowError):
        raise ArgumentTypeError(f"{name} must be {what}, got {arr.dtype}") from None
    if ndim is not None and arr.ndim != ndim:
        raise ShapeError(f"{name} must be a {ndim}-D array of {what}, got shape {arr.shape}")
    if shape is not None and (arr.ndim != len(shape) or any(s is not None and s != n
                                                             for s, n in zip(shape, arr.shape))):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
        raise ShapeError(f"{name} must be a {want} array of {what}, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        i = tuple(int(v) for v in np.argwhere(~np.isfinite(arr))[0]) if arr.ndim else ()
        at = f" at index {i}" if arr.ndim else ""
        raise ValueDomainError(f"{name} must be finite, got {arr[i]}{at}")
    return arr


def real_scalar(value, name: str, *, finite: bool = True, positive: bool = False, nonnegative: bool = False,
                what: str = "a real number") -> float:
    """``value`` as a float, or a project error naming ``name``.

    Parameters
    ----------
    value : the argument.
    name : the argument's name, for the message.
    finite : refuse NaN and infinity (else the caller checks them).
    positive, nonnegative : refuse values ``<= 0`` (``< 0``).
    what : what the value is, for the message (e.g. ``"a payload mass [kg]"``).
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.ndarray, np.generic)):
        raise ArgumentTypeError(f"{name} must be {what}, got {_type_name(value)}")
    arr = real_array(value, name, finite=False, what=what)
    if arr.ndim != 0:
        raise ShapeError(f"{name} must be {what} (a scalar), got shape {arr.shape}")
    x = float(arr)
    if finite and not np.isfinite(x):
        raise ValueDomainError(f"{name} must be finite, got {x}")
    if (positive and not x > 0) or (nonnegative and not x >= 0):
        raise ValueDomainError(f"{name} must be {'positive' if positive else 'non-negative'}, got {x}")
    return x


def positive_in_range(value, name: str, what: str, bounds: tuple[float, float], unit: str = "") -> float:
    """``value`` as a positive finite float within ``bounds`` (the representable range), or a one-line error naming
    ``name`` and ``what`` it should be."""
    x = real_scalar(value, name, finite=False, what=what)
    if not np.isfinite(x) or x <= 0:
        raise ValueDomainError(f"{name} must be {what}, got {value}")
    if not bounds[0] <= x <= bounds[1]:
        raise ValueDomainError(f"{name} must be within [{bounds[0]:g}, {bounds[1]:g}]{unit} (the representable "
                               f"range), got {x:g}")
    return x


def check_bool(value, name: str) -> bool:
    """``value`` if it is a bool (Python or numpy), else an :class:`ArgumentTypeError` naming ``name``."""
    if not isinstance(value, (bool, np.bool_)):
        raise ArgumentTypeError(f"{name} must be True or False, got {_type_name(value)} {short_repr(value)}")
    return bool(value)


def check_instance(value, cls: type, name: str, what: str):
    """``value`` if it is an instance of ``cls``, else an :class:`ArgumentTypeError` naming ``name`` and ``what``."""
    if not isinstance(value, cls):
        raise ArgumentTypeError(f"{name} must be {what}, got {_type_name(value)}")
    return value


def short_repr(value, cap: int = 80) -> str:
    """``repr(value)`` on one line, at most ``cap`` characters (for echoing user input in a message)."""
    text = " ".join(repr(value).split())
    return text if len(text) <= cap else text[: cap - 3] + "..."
