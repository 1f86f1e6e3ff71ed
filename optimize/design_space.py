r"""What the optimiser may change: actuator limits under a total-output budget, and alignment coefficients.

The paper compares designs "with equal total actuator output" (section 3.1): the conventional arm
``L = diag(1, 1)`` against the bi-articular cases ``diag(2/3, 2/3, 2/3)`` and ``diag(1/2, 1/2, 1)``, all summing to 2.
A :class:`DesignSpace` turns that comparison into a feasible set. Its design variables are

* the actuators' half-ranges :math:`r \in \mathbb{R}^m` (the paper's :math:`L_{act}` diagonal, eq. 12), held on the
  budget :math:`\sum_j w_j r_j = b` and inside per-actuator bounds, optionally tied in groups of equal limits;
* chosen entries of the alignment matrix :math:`A_{lign}` (eq. 11), inside bounds, optionally with the Euclidean norm of
  their column held (so the optimiser chooses the ratio of moment arms, not their scale).

Asymmetric limits (e.g. pull-only muscles, ``0 <= u_j <= 2 r_j``) keep their shape: each actuator's box centre is a
fixed multiple of its half-range, :math:`u_{c,j} = \rho_j r_j` with :math:`\rho_j` taken from the start design.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from scipy.stats import qmc

from manipulability._validate import positive_in_range, real_array, real_scalar, short_repr
from manipulability.actuation import Actuation
from manipulability.errors import ShapeError, UnactuatedJointError, ValueDomainError

__all__ = ["DesignSpace", "DesignSet", "AlignmentEntry"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AlignmentEntry:
    """One free coefficient of the alignment matrix: row ``joint``, column ``actuator``, kept in ``[low, high]``."""

    joint: int
    actuator: int
    low: float
    high: float


def _actuator_index(start: Actuation, key, what: str) -> int:
    if isinstance(key, str):
        if key not in start.names:
            raise ValueDomainError(f"unknown actuator {key!r} in {what}; actuators are {list(start.names)}")
        return start.names.index(key)
    if isinstance(key, (bool, np.bool_)) or not isinstance(key, (int, np.integer)):
        raise ValueDomainError(f"{what} names actuators by name or column index, got {key!r}; "
                               f"actuators are {list(start.names)}")
    j = int(key)
    if not 0 <= j < start.n_actuators:
        raise ValueDomainError(f"actuator index {j} in {what} is out of range 0..{start.n_actuators - 1}; "
                               f"actuators are {list(start.names)}")
    return j


def _as_vector(value, m: int, name: str, default: float) -> np.ndarray:
    if value is None:
        return np.full(m, default)
    arr = real_array(value, name, finite=False)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise ShapeError(f"{name} must be a number or have {m} entries (one per actuator), got shape {arr.shape}")
    if np.any(np.isnan(arr)):
        raise ValueDomainError(f"{name} must not contain NaN")
    return arr


def _pair(pair, name: str) -> tuple[float, float]:
    """A ``(low, high)`` pair of numbers, not NaN, not crossed."""
    if isinstance(pair, (str, bytes)) or np.ndim(pair) != 1 or len(pair) != 2:
        raise ShapeError(f"{name} must be a (low, high) pair of numbers, got {short_repr(pair)}")
    lo, hi = (real_scalar(v, name, finite=False) for v in pair)
    if np.isnan(lo) or np.isnan(hi):
        raise ValueDomainError(f"{name} must not be NaN, got ({lo}, {hi})")
    if lo > hi:
        raise ValueDomainError(f"{name} is crossed: low {lo} > high {hi}")
    return lo, hi


def _budget(budget, **needs_budget) -> float | None:
    """The budget as a positive float, or ``None`` (fixed limits, when none of ``needs_budget`` may be given)."""
    if budget is None:
        for key, value in needs_budget.items():
            if value is not None:
                raise ValueDomainError(f"{key} need a budget: budget=None keeps the limits at the start's values")
        return None
    return check_budget(budget)


#: The budgets (total outputs) accepted: beyond them the scaled limits underflow or overflow.
BUDGET_RANGE: tuple[float, float] = (1e-100, 1e100)


def check_budget(budget) -> float:
    """The budget as a positive finite float within :data:`BUDGET_RANGE`, or a one-line error naming it."""
    return positive_in_range(budget, "budget", "a positive finite total output", BUDGET_RANGE)


def _budget_weights(start: Actuation, budget_weights) -> np.ndarray:
    w = _as_vector(budget_weights, start.n_actuators, "budget_weights", 1.0)
    if np.any(~np.isfinite(w)) or np.any(w <= 0):
        i = int(np.argmax(~np.isfinite(w) | (w <= 0)))
        raise ValueDomainError(f"budget_weights must be positive and finite, got {w[i]} for actuator "
                               f"{start.names[i]!r}")
    return w


def _limit_bounds(start: Actuation, limit_bounds) -> tuple[np.ndarray, np.ndarray]:
    """Per-actuator ``(lower, upper)`` half-range bounds from a pair or a mapping by actuator."""
    m = start.n_actuators
    lo, hi = np.zeros(m), np.full(m, np.inf)
    if isinstance(limit_bounds, Mapping):
        for key, pair in limit_bounds.items():
            j = _actuator_index(start, key, "limit_bounds")
            lo[j], hi[j] = _pair(pair, f"limit_bounds[{start.names[j]!r}]")
    elif limit_bounds is not None:
        if not isinstance(limit_bounds, (tuple, list)) or len(limit_bounds) != 2:
            raise ShapeError("limit_bounds must be (lower, upper) or a mapping {actuator: (lower, upper)}, "
                             f"got {short_repr(limit_bounds)}")
        lo = _as_vector(limit_bounds[0], m, "lower limit bounds", 0.0)
        hi = _as_vector(limit_bounds[1], m, "upper limit bounds", np.inf)
    if np.any(lo < 0) or np.any(~np.isfinite(lo)):
        i = int(np.argmax((lo < 0) | ~np.isfinite(lo)))
        raise ValueDomainError(f"lower limit bound of actuator {start.names[i]!r} must be finite and >= 0, "
                               f"got {lo[i]}")
    if np.any(hi < lo):
        i = int(np.argmax(hi < lo))
        raise ValueDomainError(f"limit bounds of actuator {start.names[i]!r} are crossed: lower {lo[i]} > "
                               f"upper {hi[i]}")
    return lo, hi


def _tie_groups(start: Actuation, ties) -> tuple[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]]:
    """The ties as index groups, and the groups covering every actuator (untied ones alone), by first actuator."""
    groups: list[tuple[int, ...]] = []
    seen: set[int] = set()
    for g in (ties or ()):
        if isinstance(g, (str, int, np.integer)):
            raise ShapeError(f"ties must be groups (lists) of actuators, got {g!r}")
        idx = tuple(_actuator_index(start, k, "ties") for k in g)
        if len(idx) < 2:
            raise ValueDomainError(f"a tie needs at least two actuators, got {list(g)}")
        twice = sorted({i for i in idx if idx.count(i) > 1})
        if twice:
            raise ValueDomainError(f"a tie lists actuator {start.names[twice[0]]!r} twice, {list(g)}; expected each "
                                   "actuator once")
        if seen & set(idx):
            raise ValueDomainError(f"actuator {start.names[min(seen & set(idx))]!r} appears in more than one tie")
        seen |= set(idx)
        groups.append(idx)
    every = sorted(groups + [(j,) for j in range(start.n_actuators) if j not in seen], key=min)
    return tuple(groups), tuple(every)


def _alignment_entries(start: Actuation, free_alignment: Mapping) -> tuple[AlignmentEntry, ...]:
    """The free alignment coefficients, each inside finite bounds that hold the start's value, none twice."""
    entries: list[AlignmentEntry] = []
    n = start.n_joints
    for key, pair in free_alignment.items():
        if not isinstance(key, tuple) or len(key) != 2:
            raise ShapeError(f"free_alignment keys must be (joint, actuator) pairs, got {key!r}")
        ji, ak = key
        if isinstance(ji, (bool, np.bool_)) or not isinstance(ji, (int, np.integer)) or not 0 <= int(ji) < n:
            raise ValueDomainError(f"joint {ji!r} in free_alignment must be a row index 0..{n - 1}")
        i, j = int(ji), _actuator_index(start, ak, "free_alignment")
        where = f"({i}, {start.names[j]!r})"
        low, high = _pair(pair, f"free_alignment[{where}]")
        if not (np.isfinite(low) and np.isfinite(high)):
            raise ValueDomainError(f"free_alignment[{where}] needs finite bounds, got ({low}, {high})")
        a0 = start.alignment[i, j]
        if not low - 1e-12 <= a0 <= high + 1e-12:
            raise ValueDomainError(f"alignment bounds exclude the start: entry (joint {i}, actuator "
                                   f"{start.names[j]!r}) is {a0:.6g}, bounds are [{low:.6g}, {high:.6g}]")
        if any(e.joint == i and e.actuator == j for e in entries):
            raise ValueDomainError(f"alignment entry (joint {i}, actuator {start.names[j]!r}) is listed twice")
        entries.append(AlignmentEntry(i, j, low, high))
    return tuple(entries)


def _fixed_norms(start: Actuation, fixed_column_norms, entries) -> tuple[int, ...]:
    """The actuators whose alignment column keeps its norm: each with a free entry and a nonzero column."""
    norms: list[int] = []
    for key in fixed_column_norms:
        j = _actuator_index(start, key, "fixed_column_norms")
        if not any(e.actuator == j for e in entries):
            raise ValueDomainError(f"fixed_column_norms names actuator {start.names[j]!r}, whose alignment column "
                                   "has no free entry (add it to free_alignment)")
        if np.linalg.norm(start.alignment[:, j]) == 0:
            raise ValueDomainError(f"actuator {start.names[j]!r} has a zero alignment column: its norm cannot be "
                                   "held")
        if j not in norms:
            norms.append(j)
    return tuple(norms)


def _group_bounds(start: Actuation, groups, lo: np.ndarray, hi: np.ndarray, w: np.ndarray,
                  b: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bounds and budget weights of the tie groups, checked against the budget ``b`` and the start."""
    names = start.names
    glo = np.array([lo[list(g)].max() for g in groups])
    ghi = np.array([hi[list(g)].min() for g in groups])
    gw = np.array([w[list(g)].sum() for g in groups])
    for gi, g in enumerate(groups):
        if glo[gi] > ghi[gi]:
            raise ValueDomainError(f"tied actuators {', '.join(names[j] for j in g)} have no common half-range: the "
                                   f"largest lower bound {glo[gi]:.6g} is above the smallest upper bound "
                                   f"{ghi[gi]:.6g}; expected bounds that overlap")
    lo_total, hi_total = float(gw @ glo), float(gw @ ghi)
    if lo_total > b * (1 + 1e-12):
        raise ValueDomainError(f"budget {b:.6g} is infeasible: the lower limit bounds already sum to "
                               f"{lo_total:.6g} (weighted by budget_weights)")
    if hi_total < b * (1 - 1e-12):
        raise ValueDomainError(f"budget {b:.6g} is infeasible: the upper limit bounds sum to only "
                               f"{hi_total:.6g} (weighted by budget_weights)")
    r0 = start.half_range
    bad = (r0 < lo - 1e-12) | (r0 > hi + 1e-12)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueDomainError(f"limit bounds exclude the start: actuator {names[i]!r} has half-range "
                               f"{r0[i]:.6g}, bounds are [{lo[i]:.6g}, {hi[i]:.6g}]")
    return glo, ghi, gw


def _spread_designs(space: "DesignSpace", n: int, seed: int,
                    r_start: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n - 1`` designs by farthest-point sampling from the start (in coordinates scaled by the total and the
    alignment bound widths) out of ``64 n`` Latin-hypercube points mapped to the budget simplex (exponential
    spacings) and to the free alignment bounds: only those inside the limit bounds if there are at least ``n - 1``,
    else projected ones fill up."""
    k_lim = len(space.groups) if space.budget is not None else 0
    k_al = len(space.free_alignment)
    U = qmc.LatinHypercube(d=max(k_lim + k_al, 1), seed=seed).random(64 * n)
    lo_a = np.array([e.low for e in space.free_alignment])
    hi_a = np.array([e.high for e in space.free_alignment])
    pool_r, pool_a, inside = [], [], []
    for u in U:
        if k_lim:
            e = -np.log(np.clip(u[:k_lim], 1e-12, 1.0))
            y = space.total * (e / e.sum()) / space._gw
            ok = bool(np.all(y >= space._glo - 1e-12) and np.all(y <= space._ghi + 1e-12))
            r = y[space._group_of] if ok else space.project_limits(y[space._group_of])
        else:
            r, ok = space.start.half_range.copy(), True
        pool_r.append(r)
        pool_a.append(lo_a + u[k_lim:k_lim + k_al] * (hi_a - lo_a))
        inside.append(ok)
    n_inside = int(np.sum(inside))
    order = np.concatenate([np.flatnonzero(inside), np.flatnonzero(~np.array(inside))])
    R = np.array(pool_r)[order]
    Aa = np.array(pool_a).reshape(len(order), k_al)[order] if k_al else np.zeros((len(order), 0))
    if n_inside >= n - 1:
        R, Aa = R[:n_inside], Aa[:n_inside]
    span = np.where(hi_a > lo_a, hi_a - lo_a, 1.0)
    if space.free_alignment:
        X = np.hstack([R / space.total, (Aa - lo_a) / span])
        x0 = np.concatenate([r_start / space.total, (space.alignment_values() - lo_a) / span])
    else:
        X, x0 = R / space.total, r_start / space.total
    dist = np.linalg.norm(X - x0, axis=1)
    out = []
    for _ in range(n - 1):
        i = int(np.argmax(dist))
        out.append((R[i].copy(), Aa[i].copy()))
        dist = np.minimum(dist, np.linalg.norm(X - X[i], axis=1))
    return out


class DesignSpace:
    r"""The feasible designs: limits on a total-output budget and/or free alignment coefficients.

    .. math::
        \mathcal{D} = \{(r, A) :\ \textstyle\sum_j w_j r_j = b,\ \ r^{lo} \le r \le r^{hi},\ \ r_i = r_j\
        (i, j \text{ tied}),\ \ a^{lo}_{ij} \le A_{ij} \le a^{hi}_{ij}\ ((i,j) \text{ free}),\ \
        \|A_{:,j}\| = \|A^{start}_{:,j}\|\ (j \text{ with fixed norm})\}

    with every other entry of :math:`A` (in particular its structural zeros) held at the start's value. The budget is
    the paper's "equal total actuator output" (section 3.1), the sum of the half-ranges (``Actuation.total_output``).

    Parameters
    ----------
    start : the design to start from and to compare against: alignment, limits, names, speed limits.
    budget : total output :math:`b` of the (weighted) half-ranges; the limits are free on this budget. ``None`` keeps
        the limits at the start's values.
    budget_weights : optional positive (m,) weights :math:`w` (actuators of different cost); default all ones.
    limit_bounds : per-actuator bounds on the half-ranges: ``(lower, upper)`` (numbers or (m,) arrays; ``upper`` may be
        ``inf``) or a mapping ``{actuator: (lower, upper)}`` by name or index (others default to ``(0, inf)``). A lower
        bound of 0 lets an actuator vanish. Needs a budget.
    free_alignment : mapping ``{(joint, actuator): (low, high)}`` of alignment coefficients the optimiser may choose
        (joint by row index, actuator by name or column index).
    fixed_column_norms : actuators whose alignment column keeps the start's Euclidean norm; each needs a free entry.
    ties : groups of actuators held at equal half-ranges (symmetric designs). Needs a budget.

    Raises
    ------
    ValueDomainError
        For an infeasible budget, bounds that exclude the start, unknown actuators, or nothing to optimise.
    """

    def __init__(self, start: Actuation, *, budget: float | None = None, budget_weights=None, limit_bounds=None,
                 free_alignment: Mapping | None = None, fixed_column_norms=None, ties=None):
        if not isinstance(start, Actuation):
            raise ValueDomainError(f"start must be an Actuation, got {type(start).__name__}")
        self.start = start
        self.budget = _budget(budget, limit_bounds=limit_bounds, ties=ties, budget_weights=budget_weights)
        self.budget_weights = _budget_weights(start, budget_weights)
        self.lower, self.upper = _limit_bounds(start, limit_bounds)
        self.ties, self.groups = _tie_groups(start, ties)
        self._group_of = np.empty(start.n_actuators, dtype=int)
        for gi, g in enumerate(self.groups):
            self._group_of[list(g)] = gi
        if self.budget is not None:
            self._glo, self._ghi, self._gw = _group_bounds(start, self.groups, self.lower, self.upper,
                                                           self.budget_weights, self.budget)
        if start.posture_dependent and free_alignment:
            raise ValueDomainError("free_alignment needs a constant alignment: the start's alignment depends on "
                                   "posture (A(q)); only its limits can be free")
        self.free_alignment = _alignment_entries(start, free_alignment or {})
        self.fixed_column_norms = _fixed_norms(start, fixed_column_norms or (), self.free_alignment)
        self.column_norms = np.array([np.linalg.norm(start.alignment[:, j]) for j in self.fixed_column_norms])
        if self.budget is None and not self.free_alignment:
            raise ValueDomainError("the design space has nothing to optimise: give a budget (free limits) and/or "
                                   "free_alignment entries")
        r0, c = start.half_range, start.centre
        self.centre_ratio = np.where(r0 > 0, c / np.where(r0 > 0, r0, 1.0), 0.0)

    # -- sizes and flags ----------------------------------------------------------------------------------------------
    @property
    def n_actuators(self) -> int:
        """Number of actuators m."""
        return self.start.n_actuators

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.start.n_joints

    @property
    def limits_free(self) -> bool:
        """Whether the limits are free (on a budget)."""
        return self.budget is not None

    @property
    def alignment_free(self) -> bool:
        """Whether some alignment coefficients are free."""
        return bool(self.free_alignment)

    @property
    def total(self) -> float:
        """The budget, or the start's total output when the limits are fixed."""
        return self.budget if self.budget is not None else self.start.total_output

    # -- building designs ---------------------------------------------------------------------------------------------
    def alignment_from(self, values=None) -> np.ndarray:
        """The alignment matrix with the free entries set to ``values`` (start values if ``None``)."""
        A = np.array(self.start.alignment, dtype=float)
        if values is not None:
            vals = np.asarray(values, dtype=float).reshape(-1)
            if vals.size != len(self.free_alignment):
                raise ShapeError(f"expected {len(self.free_alignment)} free alignment values, got {vals.size}")
            for e, v in zip(self.free_alignment, vals):
                A[e.joint, e.actuator] = v
        return A

    def fixed_alignment(self, data) -> np.ndarray:
        """The alignment of a design space whose alignment is not free: the start's (n, m), or, where its moment arms
        change with the posture, :math:`A(q)` at the postures of ``data`` (N, n, m)."""
        if self.start.posture_dependent:
            return np.asarray(self.start.alignments(data), dtype=float)
        return self.start.alignment

    def alignment_values(self, alignment=None) -> np.ndarray:
        """The free entries of an alignment matrix (the start's by default), (n_free,)."""
        if not self.free_alignment:  # also for a posture-dependent start, which has no one alignment
            return np.zeros(0)
        A = self.start.alignment if alignment is None else np.asarray(alignment)
        return np.array([A[e.joint, e.actuator] for e in self.free_alignment], dtype=float)

    def actuation(self, half_range=None, alignment_values=None) -> Actuation:
        """The :class:`Actuation` of a design: half-ranges (m,) and free alignment values (n_free,)."""
        r = self.start.half_range if half_range is None else np.asarray(half_range, dtype=float)
        if r.shape != (self.n_actuators,):
            raise ShapeError(f"half_range must have {self.n_actuators} entries, got shape {r.shape}")
        r = np.maximum(r, 0.0)
        A = None if self.start.posture_dependent else self.alignment_from(alignment_values)
        try:
            return self._make(A, r)
        except UnactuatedJointError:
            if not np.any(r == 0):
                raise
        # An optimum on the boundary may switch off actuators the others cannot do without (e.g. a support objective
        # that puts the whole budget into one bi-articular actuator): keep them at a vanishing positive limit.
        tiny = 1e-12 * self.total
        log.info("the design leaves a joint direction without actuators; zero limits set to %g", tiny)
        return self._make(A, np.where(r == 0, tiny, r))

    def _make(self, A, r) -> Actuation:
        """The actuation with half-ranges ``r`` and alignment ``A`` (``None``: the start's A(q))."""
        if self.start.symmetric:
            limits = r
        else:
            c = self.centre_ratio * r
            limits = (c - r, c + r)
        if A is None:
            return self.start.with_limits(limits, allow_zero=bool(np.any(r == 0)))
        return Actuation(A, limits, names=self.start.names, speed_limits=self.start.speed_limits,
                         allow_zero=bool(np.any(r == 0)))

    def conventional(self) -> Actuation:
        """The conventional arm (one actuator per joint, ``A = I``) with the same total output, split equally."""
        return Actuation.conventional(self.conventional_limits()[1])

    def conventional_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Alignment and half-ranges of :meth:`conventional`, without building the Actuation."""
        n = self.n_joints
        return np.eye(n), np.full(n, self.total / n)

    # -- feasibility helpers ------------------------------------------------------------------------------------------
    def project_limits(self, r) -> np.ndarray:
        """Euclidean projection (in tie-group variables) of half-ranges onto the budget, bounds and ties."""
        r = np.asarray(r, dtype=float)
        if self.budget is None:
            return self.start.half_range.copy()
        y = np.array([r[list(g)].mean() for g in self.groups])
        lo, hi, w = self._glo, self._ghi, self._gw
        # y(lam) = clip(y - lam w, lo, hi) and its weighted total are piecewise linear and nonincreasing in lam, with
        # breakpoints where a component reaches a bound: find the segment holding the budget and solve on it
        fin = np.isfinite(hi)
        bps = np.unique(np.concatenate([(y - lo) / w, (y[fin] - hi[fin]) / w[fin]]))
        tot = np.clip(y[None, :] - bps[:, None] * w[None, :], lo, hi) @ w  # nonincreasing
        i = int(np.searchsorted(-tot, -self.budget, side="left"))  # first breakpoint with total <= budget
        if i == 0:
            # left of the first break the components with an upper bound sit on it and the others are free
            free = float(w[~fin] @ w[~fin])  # 0 where every group has an upper bound: it sits on them all
            lam = bps[0] - (self.budget - tot[0]) / free if free > 0 else bps[0]
        elif i == bps.size:
            lam = bps[-1]  # cannot happen for a feasible budget: the totals reach the lower bounds' sum
        else:
            t0, t1 = tot[i - 1], tot[i]
            lam = bps[i] if t0 == t1 else bps[i - 1] + (t0 - self.budget) / (t0 - t1) * (bps[i] - bps[i - 1])
        yy = np.clip(y - lam * w, lo, hi)
        return yy[self._group_of]

    @functools.cached_property
    def design_set(self) -> "DesignSet":
        """The allowed limits in tie-group variables (:class:`DesignSet`), built on first use."""
        if self.budget is None:
            raise ValueDomainError("the design space has no budget: its limits are fixed, there is no design set")
        return DesignSet(self)

    def starting_designs(self, n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
        """``n`` spread-out feasible starting designs ``(half_range, alignment_values)``; the first is the start.

        A pool of ``64 n`` Latin-hypercube points is mapped to the budget simplex (exponential spacings) and to the
        free alignment bounds; the points inside the limit bounds are kept (projected ones fill up if too few) and
        ``n - 1`` of them are picked by farthest-point sampling from the start, so the starts cover the design space
        instead of piling up where the bounds clip.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueDomainError(f"starts must be an integer >= 1, got {n!r}")
        r_start = self.project_limits(self.start.half_range)
        out = [(r_start, self.alignment_values())]
        if n == 1:
            return out
        return out + _spread_designs(self, n, seed, r_start)

    def __repr__(self) -> str:
        free = ", ".join(f"({e.joint}, {self.start.names[e.actuator]!r}): ({e.low}, {e.high})"
                         for e in self.free_alignment)
        return (f"DesignSpace(start={self.start!r}, budget={self.budget}, ties={self.ties}, "
                f"free_alignment={{{free}}}, fixed_column_norms={self.fixed_column_norms})")


class DesignSet:
    r"""The limits a :class:`DesignSpace` allows, in tie-group variables :math:`y` (one per group of tied
    actuators): :math:`w\cdot y = b`, :math:`y^{lo} \le y \le y^{hi}`, half-ranges :math:`r = E y`. The geometry the
    fast convex path (:mod:`optimize.fast_convex`) works in: directions in the budget plane, the maximiser of a linear
    function (a fractional knapsack), steps to the bounds. Built once per design space (:attr:`DesignSpace.design_set`).
    """

    def __init__(self, space: "DesignSpace"):
        self.space = space
        self.of = space._group_of
        self.n_groups = len(space.groups)
        self.w, self.lo, self.hi = space._gw, space._glo, space._ghi
        self.b = float(space.total)
        self.E = np.zeros((space.n_actuators, self.n_groups))
        self.E[np.arange(space.n_actuators), self.of] = 1.0
        self.finite_hi = bool(np.any(np.isfinite(self.hi)))
        self.identity = self.n_groups == space.n_actuators  # no ties: y = r
        self.tol = 1e-9 * self.b / float(np.sum(self.w))  # "on a bound", to rounding
        self.typical = self.b / float(np.sum(self.w))  # a typical half-range, the equal split's
        self._start: np.ndarray | None = None
        self._inner: np.ndarray | None = None
        self.Z = self.basis(np.ones(self.n_groups, dtype=bool))  # the budget plane's directions {d : w . d = 0}

    @property
    def start(self) -> np.ndarray:
        """The start projected onto the design set, moved strictly inside (``w_m`` is 0 at a live zero
        half-range)."""
        if self._start is None:
            y0 = self.space.project_limits(self.space.start.half_range)[[g[0] for g in self.space.groups]]
            self._start = y0 if self.interior(y0) else 0.9 * y0 + 0.1 * self.inner_point()
        return self._start

    def r(self, y: np.ndarray) -> np.ndarray:
        """The half-ranges (m,) of group variables ``y`` (g,)."""
        return y[self.of]

    def basis(self, free: np.ndarray) -> np.ndarray:
        """Orthonormal basis (g, d) of the budget plane's directions that keep the groups outside ``free`` fixed."""
        idx = np.flatnonzero(free)
        Z = np.zeros((self.n_groups, max(idx.size - 1, 0)))
        if idx.size > 1:
            q, _ = np.linalg.qr(np.column_stack([self.w[idx], np.eye(idx.size)]))
            Z[idx] = q[:, 1: idx.size]
        return Z

    def on_bound(self, y) -> np.ndarray:
        """Groups at (within rounding of) a bound."""
        return (y <= self.lo + self.tol) | (y >= self.hi - self.tol)

    def knapsack_max(self, c) -> np.ndarray:
        r""":math:`\arg\max_{y\in\mathcal D} c\cdot y`: from the lower bounds, fill groups in decreasing
        :math:`c_i / w_i` (the weights are positive)."""
        y = self.lo.copy()
        rest = self.b - self.w @ y
        if not self.finite_hi:  # no upper bounds: everything left to the best ratio
            i = int(np.argmax(c / self.w))
            y[i] += max(rest, 0.0) / self.w[i]
            return y
        for i in np.argsort(-c / self.w, kind="stable"):
            if rest <= 0:
                break
            add = min(rest / self.w[i], self.hi[i] - self.lo[i])
            y[i] += add
            rest -= add * self.w[i]
        return y

    def row_max(self, e, C) -> np.ndarray:
        r"""The largest value over the design set of each row :math:`e_i + C_i\cdot r`, ``e`` (..., F) and ``C``
        (..., F, m): a knapsack in the group variables per row (:meth:`knapsack_max`)."""
        Cg = np.asarray(C, dtype=float) @ self.E
        best = np.array([c @ self.knapsack_max(c) for c in Cg.reshape(-1, Cg.shape[-1])])
        return np.asarray(e, dtype=float) + best.reshape(Cg.shape[:-1])

    def row_min(self, e, C) -> np.ndarray:
        r"""The smallest value over the design set of each row :math:`e_i + C_i\cdot r` (see :meth:`row_max`)."""
        return -self.row_max(-np.asarray(e, dtype=float), -np.asarray(C, dtype=float))

    def frank_wolfe_gap(self, y: np.ndarray, grad_r: np.ndarray) -> tuple[np.ndarray, float]:
        r"""The gradient in the group variables of a gradient ``grad_r`` (m,) in the half-ranges, and the
        Frank-Wolfe gap :math:`\max_{y' \in \mathcal D} g\cdot(y' - y)`: for a concave function with that
        (super)gradient at ``y``, its maximum over the design set is at most its value at ``y`` plus the gap."""
        grad_y = grad_r if self.identity else self.E.T @ grad_r
        return grad_y, float(grad_y @ (self.knapsack_max(grad_y) - y))

    def project(self, y) -> np.ndarray:
        """Euclidean projection onto the design set (in group variables)."""
        return self.space.project_limits(y[self.of])[[g[0] for g in self.space.groups]]

    def inner_point(self) -> np.ndarray:
        """A point of the relative interior: the mean of the greedy vertices along +-y_i (computed once)."""
        if self._inner is None:
            eye = np.eye(self.n_groups)
            self._inner = np.mean([self.knapsack_max(s * row) for row in eye for s in (1.0, -1.0)], axis=0)
        return self._inner

    def interior(self, y) -> bool:
        """Strictly inside the bounds (to rounding)."""
        return not self.on_bound(y).any()

    def step_to_bound(self, y, dy) -> float:
        """The largest step along ``dy`` that stays within the bounds."""
        dn, up = dy < 0, dy > 0
        lim = np.inf
        if dn.any():
            lim = float(np.min((self.lo[dn] - y[dn]) / dy[dn]))
        if up.any() and self.finite_hi:
            lim = min(lim, float(np.min((self.hi[up] - y[up]) / dy[up])))
        return lim
