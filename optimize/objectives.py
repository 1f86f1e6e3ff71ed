r"""What a design is judged by: an index of a capability set, aggregated over postures, and combinations of them.

An :class:`Objective` names

* the **measure**: ``"MFE"`` (tip force), ``"DME"`` (tip acceleration), ``"IME"`` (force on a payload) of the paper
  (eqs. 15-17), or ``"velocity"`` (tip velocity under actuator speed limits, :math:`|A^T\dot q| \le v_{max}`);
* the **representation** of the capability set: ``"ellipsoid"`` (the paper's extended ellipsoid, eq. 18 with a fixed
  ``c_comp``), ``"mvie"`` (the maximum-volume ellipsoid inscribed in the exact set) or ``"polytope"`` (the exact set);
* the **index** (eqs. 19-21): ``"w_v"`` (volume over the unit ball's: the product of semi-axes for an ellipsoid),
  ``"w_m"`` (the smallest semi-axis; for a polytope the inradius about the operating point ``y = 0``), ``"w_r"``
  (smallest over largest semi-axis; for a polytope inradius over circumradius about ``y = 0``), or ``"support"`` (the
  largest output along a ``direction``, polytopes only);
* the **aggregate** over postures :math:`q_1..q_N` with optional weights :math:`\omega_p`:

.. math::
    \text{mean: } \frac{\sum_p \omega_p w(q_p)}{\sum_p \omega_p},\qquad
    \text{min: } \min_p w(q_p),\qquad
    \text{geomean: } \exp\frac{\sum_p \omega_p \log w(q_p)}{\sum_p \omega_p},

and ``failures=True`` replaces :math:`w(q_p)` by the worst case over single-actuator failures,
:math:`\min_j w_j(q_p)` with actuator ``j``'s limits set to zero.

A :class:`CombinedObjective` is a weighted sum of log-ratios against a reference design,
:math:`\sum_i \lambda_i \log(f_i(d) / f_i(d_{ref}))`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from manipulability._validate import check_bool, real_array, real_scalar, short_repr
from manipulability.errors import ShapeError, ValueDomainError
from manipulability.vocabulary import (
    AGGREGATES,
    C_COMP_RANGE,
    INDICES,
    MEASURES,
    REPRESENTATIONS,
    c_comp_reorders,
    check_choice,
    check_payload,
)

__all__ = [
    "MEASURES",
    "INDICES",
    "REPRESENTATIONS",
    "AGGREGATES",
    "Objective",
    "CombinedObjective",
    "combine",
    "objective_terms",
    "aggregate_values",
]


@dataclass(frozen=True, eq=False)
class Objective:
    r"""One index of one capability set, aggregated over postures (to be maximised).

    .. math::
        f(d) = \operatorname{agg}_{p=1..N}\ w\big(\mathcal{S}_{measure}(d, q_p)\big),\qquad
        w \in \{w_v, w_m, w_r\}\ \text{(eqs. 19-21)}

    Parameters
    ----------
    measure : "MFE", "DME", "IME" or "velocity".
    index : "w_v", "w_m", "w_r" or "support" (with ``direction``).
    representation : "ellipsoid" (the paper's, eq. 18), "mvie" (``w_v`` only: the index of the largest inscribed
        ellipsoid), "polytope" (the exact set).
    aggregate : "mean", "min" (worst case), "geomean", or "weighted" (weighted mean; needs ``weights``).
    c_comp : the paper's compensation factor for the ellipsoid (sqrt(2) for the paper's bi-articular cases).
    payload_mass : payload mass [kg] (IME only).
    weights : optional non-negative per-posture weights (N,) for "mean", "geomean" and "weighted".
    direction : (k,) task direction for the "support" index.
    failures : evaluate each posture at its worst single-actuator failure (polytope representation).
    """

    measure: str
    index: str
    representation: str = "ellipsoid"
    aggregate: str = "mean"
    c_comp: float = 1.0
    payload_mass: float | None = None
    weights: np.ndarray | None = None
    direction: np.ndarray | None = None
    failures: bool = False

    def __post_init__(self):
        check_choice(self.measure, MEASURES, "measure")
        check_choice(self.index, INDICES, "index")
        check_choice(self.representation, REPRESENTATIONS, "representation")
        check_choice(self.aggregate, AGGREGATES, "aggregate")
        c = real_scalar(self.c_comp, "c_comp", finite=False, what="a positive finite number")
        if not np.isfinite(c) or c <= 0 or not C_COMP_RANGE[0] <= c <= C_COMP_RANGE[1]:
            raise ValueDomainError(f"c_comp must be a positive finite number within [{C_COMP_RANGE[0]:g}, "
                                   f"{C_COMP_RANGE[1]:g}], got {self.c_comp}")
        object.__setattr__(self, "c_comp", c)
        object.__setattr__(self, "failures", check_bool(self.failures, "failures"))
        object.__setattr__(self, "payload_mass", check_payload(self.measure, self.payload_mass))
        self._check_index()
        if self.direction is not None:
            object.__setattr__(self, "direction", _unit_direction(self.direction))
        self._check_representation()
        if self.weights is not None:
            if self.aggregate == "min":
                raise ValueDomainError("weights are not used by aggregate 'min'; use 'mean', 'geomean' or 'weighted'")
            object.__setattr__(self, "weights", _posture_weights(self.weights))
        elif self.aggregate == "weighted":
            raise ValueDomainError("aggregate 'weighted' needs weights (one per posture)")

    def _check_index(self) -> None:
        """The index must go with the representation, and a direction with the support."""
        if self.representation == "mvie" and self.index != "w_v":
            raise ValueDomainError(
                f"representation 'mvie' supports index 'w_v' only, got {self.index!r}: the w_m and w_r of the "
                "maximum-volume ellipsoid make a bilevel problem; use representation 'polytope' for the inradius")
        if self.index == "support":
            if self.representation != "polytope":
                raise ValueDomainError(f"index 'support' needs representation 'polytope', got {self.representation!r}")
            if self.direction is None:
                raise ValueDomainError("index 'support' needs a direction (k,) in task space")
        if self.direction is not None and self.index != "support":
            raise ValueDomainError(f"direction is only used by index 'support', got index {self.index!r}")

    def _check_representation(self) -> None:
        """The velocity and the failures need the exact set."""
        if self.measure == "velocity" and self.representation != "polytope":
            raise ValueDomainError(f"measure 'velocity' needs representation 'polytope', got {self.representation!r}")
        if self.failures and self.representation != "polytope":
            raise ValueDomainError(
                f"failures=True needs representation 'polytope', got {self.representation!r}: the extended "
                "ellipsoid of a failed actuator set is not the limit of shrinking its limits")

    # -- helpers ------------------------------------------------------------------------------------------------------
    @property
    def posture_aggregate(self) -> str:
        """"mean", "min" or "geomean" ("weighted" is a weighted mean)."""
        return "mean" if self.aggregate == "weighted" else self.aggregate

    def posture_weights(self, n_postures: int) -> np.ndarray:
        """Normalised weights (N,) summing to 1."""
        if self.weights is None:
            return np.full(n_postures, 1.0 / n_postures)
        if self.weights.size != n_postures:
            raise ShapeError(f"objective weights must have one entry per posture ({n_postures}), got "
                             f"{self.weights.size}")
        return self.weights / self.weights.sum()

    def aggregate_values(self, values) -> float:
        """Aggregate per-posture index values (N,) as this objective does."""
        return aggregate_values(values, self.posture_aggregate, self.weights)

    @property
    def label(self) -> str:
        """A short name, e.g. ``MFE ellipsoid w_v mean``."""
        parts = [self.measure, self.representation, self.index, self.aggregate]
        if self.failures:
            parts.append("worst-failure")
        return " ".join(parts)

    def ranks_as(self, other: "Objective") -> bool:
        r"""Whether ``other`` ranks every design as this objective does, so that a Pareto front between them is one
        point: the same objective, or the same but for a ``c_comp`` that cannot change its values' order. That is
        the isotropy ``w_r`` (``c_comp`` scales every semi-axis alike) and any set but the paper's ellipsoid (which
        alone reads it); the ellipsoid's ``w_v`` and ``w_m`` scale by :math:`\sqrt{c^2 - r_0}` with a residual
        :math:`r_0` of the design and posture (gravity or a box off zero on a redundant arm), and a support adds the
        centre, which ``c_comp`` does not scale, so their order may change with ``c_comp``."""
        def key(o: "Objective", c: bool) -> tuple:
            return (o.measure, o.index, o.representation, o.aggregate, o.payload_mass, o.failures,
                    None if o.weights is None else tuple(np.asarray(o.weights, dtype=float).ravel()),
                    None if o.direction is None else tuple(np.asarray(o.direction, dtype=float).ravel()),
                    o.c_comp if c else None)
        reads_c = c_comp_reorders(self.representation, self.index)
        return key(self, reads_c) == key(other, reads_c)

    def with_c_comp(self, c_comp: float) -> "Objective":
        """The same objective with another compensation factor."""
        return Objective(self.measure, self.index, self.representation, self.aggregate, c_comp, self.payload_mass,
                         self.weights, self.direction, self.failures)

    def __repr__(self) -> str:
        return f"Objective({self.label!r}, c_comp={self.c_comp:.6g})"


def _unit_direction(direction) -> np.ndarray:
    """The support direction as a read-only unit vector."""
    d = real_array(direction, "direction", finite=False, what="a task direction (k,)").reshape(-1)
    if d.size == 0 or not np.all(np.isfinite(d)) or np.max(np.abs(d)) == 0:
        raise ValueDomainError(f"direction must be a finite non-zero vector, got {short_repr(direction)}")
    d = d / np.max(np.abs(d))  # first to the unit box, so that the norm neither overflows nor underflows
    d = d / np.linalg.norm(d)
    d.setflags(write=False)
    return d


def _posture_weights(weights) -> np.ndarray:
    """The per-posture weights as a read-only array, checked finite, non-negative and not all zero."""
    wt = real_array(weights, "weights", finite=False, what="per-posture weights (N,)").reshape(-1)
    if wt.size == 0 or not np.all(np.isfinite(wt)) or np.any(wt < 0) or not np.any(wt > 0):
        raise ValueDomainError("weights must be finite, non-negative and not all zero")
    if not np.isfinite(wt.sum()) or not np.isfinite(1.0 / wt.sum()):
        big = np.finfo(float).max
        raise ValueDomainError(f"weights must have a finite positive sum (each below {big / wt.size:.3g} and their sum "
                               f"above {1 / big:.3g}), got sum {wt.sum():g}")
    wt.setflags(write=False)
    return wt


def aggregate_values(values, aggregate: str, weights=None) -> float:
    r"""Aggregate per-posture values :math:`w_p` (N,): "mean", "min" or "geomean" (weighted if ``weights``)."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0:
        raise ShapeError("no postures to aggregate")
    if weights is None:
        wt = np.full(v.size, 1.0 / v.size)
    else:
        wt = np.asarray(weights, dtype=float).reshape(-1)
        if wt.size != v.size:
            raise ShapeError(f"weights must have one entry per posture ({v.size}), got {wt.size}")
        wt = wt / wt.sum()
    if aggregate in ("mean", "weighted"):
        return float(wt @ v)
    if aggregate == "min":
        return float(np.min(v))
    if aggregate == "geomean":
        if np.any(v[wt > 0] <= 0):
            return 0.0
        with np.errstate(divide="ignore"):
            return float(np.exp(wt[wt > 0] @ np.log(v[wt > 0])))
    raise ValueDomainError(f"unknown aggregate {aggregate!r}; valid aggregates are {list(AGGREGATES)}")


@dataclass(frozen=True, eq=False)
class CombinedObjective:
    r"""A weighted sum of log-ratios of objectives against a reference design (to be maximised).

    .. math::
        f(d) = \sum_i \lambda_i \log \frac{f_i(d)}{f_i(d_{ref})},\qquad \lambda_i > 0,

    with the reference :math:`d_{ref}` the design space's start. Maximising it trades the objectives off at fixed
    exchange rates (1 % of :math:`f_1` is worth :math:`\lambda_2/\lambda_1` % of :math:`f_2`).
    """

    terms: tuple[tuple[Objective, float], ...]

    def __post_init__(self):
        if not self.terms:
            raise ValueDomainError("a combined objective needs at least one (objective, weight) term")
        for obj, w in self.terms:
            if not isinstance(obj, Objective):
                raise ValueDomainError(f"combined objective terms must be Objectives, got {type(obj).__name__}")
            w = real_scalar(w, "combined objective weight", finite=False)
            if not np.isfinite(w) or w <= 0:
                raise ValueDomainError(f"combined objective weights must be positive, got {w} for {obj.label}")

    @property
    def label(self) -> str:
        """A short name, e.g. ``1*log(MFE ellipsoid w_v mean) + 0.5*log(DME polytope w_m min)``."""
        return " + ".join(f"{w:g}*log({o.label})" for o, w in self.terms)

    @property
    def objectives(self) -> tuple[Objective, ...]:
        """The objectives of the terms, in order."""
        return tuple(o for o, _ in self.terms)

    @property
    def lambdas(self) -> np.ndarray:
        r"""The weights :math:`\lambda_i` of the terms, (T,)."""
        return np.array([w for _, w in self.terms], dtype=float)

    def log_ratio(self, values, reference) -> float:
        r"""The combined value of the terms' values :math:`f_i` against the reference's :math:`f_i^{ref}`.

        .. math::
            \sum_i \lambda_i \log(f_i / f_i^{ref})\quad(-\infty \text{ where some } f_i \text{ or } f_i^{ref}
            \text{ is not positive})
        """
        out = 0.0
        for lam, v, ref in zip(self.lambdas, values, reference):
            out += lam * (np.log(v / ref) if v > 0 and ref > 0 else -np.inf)
        return float(out)


def objective_terms(objective, constraint: Objective | None = None) -> tuple[Objective, ...]:
    """The terms of an :class:`Objective` (itself) or of a :class:`CombinedObjective`, then the Pareto
    ``constraint`` (an objective held above a bound) if there is one."""
    extra = () if constraint is None else (constraint,)
    if isinstance(objective, CombinedObjective):
        return objective.objectives + extra
    if isinstance(objective, Objective):
        return (objective,) + extra
    raise ValueDomainError(f"objective must be an Objective or CombinedObjective, got {type(objective).__name__}")


def combine(*terms: tuple[Objective, float]) -> CombinedObjective:
    """``combine((obj_a, 1.0), (obj_b, 0.5))``: a :class:`CombinedObjective` of weighted log-ratios."""
    for k, t in enumerate(terms):
        if not isinstance(t, tuple) or len(t) != 2 or not isinstance(t[0], Objective):
            raise ValueDomainError("combine takes (Objective, weight) pairs, e.g. combine((obj_a, 1.0), "
                                   f"(obj_b, 0.5)); term {k} is {short_repr(t)}")
    return CombinedObjective(tuple((o, real_scalar(w, "combined objective weight", finite=False)) for o, w in terms))
