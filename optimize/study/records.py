"""What a study run holds: the numbers :mod:`optimize.study.runner` computes and :mod:`optimize.study.report`
renders (index series per design, the outcome of each design problem, the run as a whole, the rendered files)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from manipulability.actuation import Actuation
from manipulability.vocabulary import CAPABILITY_INDICES

from .resolve import Design, ResolvedStudy

__all__ = ["INDEX_NAMES", "IndexSeries", "ProblemOutcome", "SizingOutcome", "StudyRun", "StudyOutputs",
           "skipped_postures", "ime_payload"]

#: The indices every evaluated design gets at every posture (eqs. 19-21).
INDEX_NAMES = CAPABILITY_INDICES


@dataclass(frozen=True)
class IndexSeries:
    """Indices of one design under one measure and representation at every posture (each (N,))."""

    design: str
    measure: str
    representation: str
    w_v: np.ndarray
    w_m: np.ndarray
    w_r: np.ndarray
    unavailable: str = ""  # why this evaluation could not be made (its values are NaN); "" when it was made

    @property
    def available(self) -> bool:
        """Whether the evaluation was made (else ``unavailable`` says why)."""
        return not self.unavailable

    def values(self, index: str) -> np.ndarray:
        """The (N,) values of ``index`` (one of :data:`INDEX_NAMES`)."""
        return getattr(self, index)


@dataclass(frozen=True)
class ProblemOutcome:
    """What one design problem gave: the optimiser's result(s) and the optimum designs to evaluate."""

    name: str
    kind: str
    objectives: tuple[str, ...]
    result: object = None  # DesignResult (optimize), front object (pareto), comparison object (topologies)
    optimum: tuple[Design, ...] = ()
    front: np.ndarray | None = None  # (P, 2) objective values of a pareto front
    front_designs: tuple[Actuation, ...] = ()
    error: str = ""  # why the problem failed ("" when it solved); the other problems are still reported
    hint: str = ""  # what to try when it failed
    #: kind optimize: the baseline's actuators optimised on the same budget and bounds (the fair comparison):
    #: {design, value, actuators {name: half-range}, certificate} or {design, unavailable: why}
    reference: dict | None = None
    #: kind optimize with a worst-case objective: the postures where the optimum attains it [{index, q_deg, tip,
    #: value}]
    binding: tuple[dict, ...] = ()
    #: kind optimize with a worst case of the exact set: {actuator: [lo, hi]}, the half-ranges each actuator may take
    #: at no loss (:func:`optimize.optimal_face.optimal_ranges`), where the optimum is not unique; else empty
    optimal_ranges: dict = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        """Whether the problem failed (``error`` says why, ``hint`` what to try)."""
        return bool(self.error)

    @property
    def sizing(self) -> "SizingOutcome":
        """The result of a sizing problem (``TypeError`` for another kind)."""
        if not isinstance(self.result, SizingOutcome):
            raise TypeError(f"problem {self.name} ({self.kind}) is not a solved sizing problem")
        return self.result


@dataclass(frozen=True)
class SizingOutcome:
    """What a sizing problem gave (from :func:`optimize.sizing.compare_sizing`): each candidate's
    :class:`~optimize.sizing.SizingResult` (the candidates that meet the requirements), why the others cannot, the
    ranking by cost (cheapest first) and each actuator's share of its candidate's cost."""

    results: dict  # candidate name -> SizingResult
    infeasible: dict = field(default_factory=dict)  # candidate name -> why no limits meet the requirements
    ranking: tuple[str, ...] = ()
    contributions: dict = field(default_factory=dict)  # candidate -> {actuator: share of its cost}

    @property
    def best(self) -> str | None:
        """The cheapest candidate (None when none meets the requirements)."""
        return self.ranking[0] if self.ranking else None


@dataclass(frozen=True)
class StudyRun:
    """Everything a study computed (numbers only; figures are drawn when rendering)."""

    study: ResolvedStudy
    series: tuple[IndexSeries, ...]
    outcomes: tuple[ProblemOutcome, ...]
    designs: tuple[Design, ...]  # reference designs and optimum designs, in report order
    timings: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    unheld: dict = field(default_factory=dict)  # design name -> postures where it cannot hold the arm (gravity)

    def get(self, design: str, measure: str, representation: str = "ellipsoid") -> IndexSeries:
        """The series of one design, measure and representation (``KeyError`` if it was not evaluated)."""
        for s in self.series:
            if (s.design, s.measure, s.representation) == (design, measure, representation):
                return s
        raise KeyError((design, measure, representation))


@dataclass(frozen=True)
class StudyOutputs:
    """Rendered outputs of a study: ``files`` maps a relative path to its bytes; ``run`` is the run metadata."""

    name: str
    content_hash: str
    files: dict
    run: dict


def skipped_postures(result) -> tuple[int, ...]:
    """Postures (indices into the study's postures) an optimiser result dropped as singular."""
    for candidate in (result, getattr(result, "optimum_a", None), *(getattr(result, "results", None) or ())):
        if candidate is not None and getattr(candidate, "skipped_postures", None) is not None:
            return tuple(int(i) for i in candidate.skipped_postures)
    return ()


def ime_payload(measure: str, payload_mass: float | None) -> float | None:
    """The payload mass a measure takes: the IME's held payload [kg], None for every other measure."""
    return payload_mass if measure == "IME" else None
