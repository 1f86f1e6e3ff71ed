"""Small helpers for batched posture arrays (internal)."""

from __future__ import annotations

import numpy as np

from ._validate import MAX_ABS_ANGLE, MAX_ABS_RATE, real_array
from .errors import ShapeError, ValueDomainError


def as_postures(q, n: int, name: str = "q") -> tuple[np.ndarray, bool]:
    """Return ``q`` as a float array of shape ``(N, n)`` and whether a single posture ``(n,)`` was given."""
    arr = real_array(q, name, finite=False, what="joint angles [rad]")
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n:
        raise ShapeError(f"{name} must have shape (N, {n}) or ({n},) for an arm with {n} joints, got {np.shape(q)}")
    if arr.shape[0] == 0:
        raise ShapeError(f"{name} must hold at least one posture: a (N, {n}) array of joint angles [rad] with N >= 1, "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueDomainError(f"{name} must be finite, got {arr[tuple(bad)]} at posture {bad[0]}, joint {bad[1]}")
    if np.any(np.abs(arr) > MAX_ABS_ANGLE):
        raise ValueDomainError(f"{name} must be joint angles within +-{MAX_ABS_ANGLE:g} rad (the representable range), "
                               f"got {np.max(np.abs(arr)):g}")
    return arr, single


def like_postures(x, N: int, n: int, name: str) -> np.ndarray:
    """Broadcast an optional per-posture vector (``None``, ``(n,)`` or ``(N, n)``) to ``(N, n)``."""
    if x is None:
        return np.zeros((N, n))
    arr = real_array(x, name, finite=False)
    if arr.ndim == 1:
        arr = np.broadcast_to(arr, (N, arr.shape[0]))
    if arr.shape != (N, n):
        raise ShapeError(f"{name} must have shape ({N}, {n}) or ({n},), got {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise ValueDomainError(f"{name} must be finite")
    if np.any(np.abs(arr) > MAX_ABS_RATE):
        raise ValueDomainError(f"{name} must be within +-{MAX_ABS_RATE:g} (the representable range), got "
                               f"{np.max(np.abs(arr)):g}")
    return np.array(arr)


def squeeze(x: np.ndarray, single: bool) -> np.ndarray:
    return x[0] if single else x
