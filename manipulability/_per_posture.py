r"""One home for posture-dependent alignments :math:`A(q)` in the analysis paths (internal).

Every public analysis function keeps its vectorised code for a constant alignment and starts with::

    if actuation.posture_dependent:
        return split_postures(this_function, data, actuation, ...)

:func:`split_postures` evaluates :math:`A(q_i)` once (:meth:`~manipulability.actuation.Actuation.alignments`),
groups the postures whose alignments are bit-identical (a constant moment-arm model gives one group: the constant
path, unchanged), calls the function once per group on that group's posture data with the group's constant actuation
(:meth:`~manipulability.actuation.Actuation.at_posture`), and gathers the group results back into one result of the
same type, in posture order (:func:`gather`). Grouping is only by equal matrices, so it is never an approximation:
for posture ``i`` of the result,

.. math::
    R(q_i;\ A(\cdot)) = R(q_i;\ A \equiv A(q_i)).

Result types register how they are gathered with :func:`gathers` (arrays, tuples, :class:`EllipsoidResult` and
:class:`~manipulability.zonotope.Halfspaces` here; ``PolytopeBatch`` in :mod:`~manipulability.polytopes`,
``FaultTolerance`` in :mod:`~manipulability.faults`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from ._batch import as_postures
from .actuation import Actuation
from .ellipsoid_result import EllipsoidResult
from .zonotope import Halfspaces

__all__ = ["varies", "split_postures", "split_arm_postures", "gather", "gathers", "posture_groups", "where_in_groups"]

#: Keyword arguments that may carry one entry per posture (leading axis N; the value is their number of dimensions
#: when they do) and are then split with the postures; ``maps`` is an :func:`~manipulability.output_maps.output_maps`
#: triple ``(kind, G, bias)``.
PER_POSTURE_KWARGS = {"c_comp": 1, "qdot": 2, "maps": 0}

_GATHERERS: dict[type, Callable[[Sequence, list[np.ndarray], int], object]] = {}


def varies(actuation) -> bool:
    """Whether ``actuation`` is an :class:`~manipulability.actuation.Actuation` with :math:`A(q)` (anything else takes
    the constant path, which checks it)."""
    return isinstance(actuation, Actuation) and actuation.posture_dependent


def gathers(cls: type):
    """Register ``fn(results, groups, N)`` as the way to gather group results of type ``cls`` into one."""

    def register(fn):
        _GATHERERS[cls] = fn
        return fn

    return register


def posture_groups(A: np.ndarray) -> list[np.ndarray]:
    """Indices of the postures with identical alignments (N, n, m), groups in order of first occurrence."""
    N = A.shape[0]
    flat = np.ascontiguousarray(A.reshape(N, -1))
    if N == 1 or np.all(flat == flat[0]):
        return [np.arange(N)]
    _, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    inverse = np.asarray(inverse).ravel()
    return [np.flatnonzero(inverse == g) for g in np.argsort(first)]


def where_in_groups(groups: list[np.ndarray], N: int) -> np.ndarray:
    """(N, 2) int: for each posture, its group and its position in that group."""
    where = np.empty((N, 2), dtype=int)
    for g, idx in enumerate(groups):
        where[idx, 0] = g
        where[idx, 1] = np.arange(idx.size)
    return where


def gather(results: Sequence, groups: list[np.ndarray], N: int):
    """One result, in posture order, from the results of the posture groups (``results[g]`` for ``groups[g]``)."""
    first = results[0]
    if len(results) == 1:
        return first
    if first is None or isinstance(first, (str, int, float)):
        return first  # per-call constants (the kind of an output map); None for "no closed form"
    for cls in type(first).__mro__:
        if cls in _GATHERERS:
            return _GATHERERS[cls](results, groups, N)
    raise TypeError(f"no way to gather per-posture results of type {type(first).__name__}")  # a programming error


@gathers(np.ndarray)
def _gather_arrays(results, groups, N):
    first = np.asarray(results[0])
    out = np.empty((N,) + first.shape[1:], dtype=np.result_type(*results))
    for r, idx in zip(results, groups):
        out[idx] = r
    return out


@gathers(tuple)
def _gather_tuples(results, groups, N):
    return tuple(gather([r[i] for r in results], groups, N) for i in range(len(results[0])))


@gathers(EllipsoidResult)
def _gather_ellipsoids(results, groups, N):
    values = {f.name: gather([getattr(r, f.name) for r in results], groups, N)
              for f in dataclasses.fields(EllipsoidResult) if f.name != "measure"}
    return EllipsoidResult(results[0].measure, **values)


@gathers(Halfspaces)
def _gather_halfspaces(results, groups, N):
    F = max(r.normals.shape[1] for r in results)  # padded to a common count with invalid rows
    k = results[0].normals.shape[2]
    normals, offsets, valid = np.zeros((N, F, k)), np.zeros((N, F)), np.zeros((N, F), dtype=bool)
    for r, idx in zip(results, groups):
        f = r.normals.shape[1]
        normals[idx, :f], offsets[idx, :f], valid[idx, :f] = r.normals, r.offsets, r.valid
    return Halfspaces(normals, offsets, valid)


def _split_kwargs(kwargs: dict, idx: np.ndarray, N: int) -> dict:
    """``kwargs`` with the per-posture ones (:data:`PER_POSTURE_KWARGS`) restricted to the postures ``idx``."""
    out = dict(kwargs)
    for name, ndim in PER_POSTURE_KWARGS.items():
        v = out.get(name)
        if name == "maps" and v is not None:
            out[name] = (v[0],) + tuple(np.asarray(x)[idx] for x in v[1:])
        elif v is not None and not isinstance(v, str) and np.ndim(v) == ndim and np.shape(v)[0] == N:
            out[name] = np.asarray(v)[idx]
    return out


def split_postures(fn: Callable, data, actuation, *args, **kwargs):
    r"""``fn(data, actuation, *args, **kwargs)`` for an actuation with :math:`A(q)`, one call per group of postures
    with equal alignments, gathered in posture order (see the module docstring)."""
    A = actuation.alignments(data)
    groups = posture_groups(A)
    if len(groups) == 1:
        return fn(data, actuation._at_checked(A[0]), *args, **kwargs)
    N = data.n_postures
    _ = data.condition  # computed once, vectorised; the subsets inherit it
    results = []
    for idx in groups:  # a loop, not a comprehension: one frame fewer between a warning and its caller
        results.append(fn(data.subset(idx), actuation._at_checked(A[idx[0]]), *args, **_split_kwargs(kwargs, idx, N)))
    return gather(results, groups, N)


def split_arm_postures(fn: Callable, arm, actuation, q, **kwargs):
    r"""``fn(arm, actuation, q, **kwargs)`` for an actuation with :math:`A(q)` and postures ``q`` (N, n) or (n,),
    split as :func:`split_postures` (``qdot`` (N, n) is split with the postures)."""
    Q, _ = as_postures(q, actuation.n_joints)
    A = actuation.alignments(Q)
    groups = posture_groups(A)
    if len(groups) == 1:
        return fn(arm, actuation._at_checked(A[0]), q, **kwargs)
    results = [fn(arm, actuation._at_checked(A[idx[0]]), Q[idx], **_split_kwargs(kwargs, idx, Q.shape[0]))
               for idx in groups]
    return gather(results, groups, Q.shape[0])
