"""Fidelity of the paper's ellipsoids against the exact sets, and the ProtrusionWarning.

References: dense sampling of directions (the definitions of protrusion and coverage as max / min of ratios of
support functions), and an independent torque-space computation: for the paper's square arm at rest in the
horizontal plane, every measure is a linear image of the torque set, and ratios of support functions are invariant
under linear maps, so the protrusion equals that of the ellipse :math:`\\|B\\tau\\| \\le 1` over the torque hexagon.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from manipulability import Actuation, ellipsoid_indices
from manipulability.errors import ProtrusionWarning, ShapeError, ValueDomainError
from manipulability.fidelity import fidelity
from manipulability.inscribed import max_volume_inscribed_ellipsoid
from manipulability.paper import (
    BIARTICULAR_ALIGNMENT,
    PAPER_C_COMP,
    PAPER_POSTURE,
    case1,
    case2,
    paper_arm,
    paper_sweep,
)
from manipulability.polytopes import capability_polytope
from references import pull_only

MEASURES = [("MFE", None), ("DME", None), ("IME", 0.5)]
SKEWED = [1.5, 0.4, 0.1]


def torque_space_protrusion(L, c=PAPER_C_COMP) -> float:
    """max over hexagon facets of the ellipse support over the facet offset, in torque space."""
    A = BIARTICULAR_ALIGNMENT
    L = np.asarray(L, dtype=float)
    B = np.linalg.pinv(A) / L[:, None] / c
    S = np.linalg.inv(B.T @ B)  # shape of {tau : |B tau| <= 1}
    worst = 0.0
    for j in range(3):
        n = np.array([-A[1, j], A[0, j]])
        n /= np.linalg.norm(n)
        b = np.sum(np.abs(n @ A) * L)
        worst = max(worst, np.sqrt(n @ S @ n) / b)
    return worst


def _paper(act, q, measure, mp, **kw):
    return ellipsoid_indices(paper_arm(), act, q, measure=measure, c_comp=PAPER_C_COMP, payload_mass=mp, **kw)


@pytest.mark.parametrize("measure,mp", MEASURES)
def test_the_paper_ellipse_protrudes_for_a_skewed_split_and_not_for_cases_1_and_2(measure, mp):
    Q = np.vstack([PAPER_POSTURE, paper_sweep(6)])
    for act, protrudes in ((case1(), False), (case2(), False), (Actuation(BIARTICULAR_ALIGNMENT, SKEWED), True)):
        batch = capability_polytope(paper_arm(), act, Q, measure=measure, payload_mass=mp)
        rep = fidelity(_paper(act, Q, measure, mp, check_fidelity=False), batch)
        assert np.all(rep.protrudes == protrudes)
        expected = torque_space_protrusion(act.half_range)
        np.testing.assert_allclose(rep.protrusion, expected, rtol=1e-9)  # same for every posture and measure
        if protrudes:
            assert np.all(rep.protrusion > 1.13) and np.all(rep.smallest_gap < 0)
        else:
            np.testing.assert_allclose(rep.protrusion, 1.0, rtol=1e-12)  # both touch their hexagon
            np.testing.assert_allclose(rep.smallest_gap, 0.0, atol=1e-12 * batch.circumradius.max())


def test_the_warning_fires_exactly_when_the_ellipse_protrudes():
    with pytest.warns(ProtrusionWarning, match=r"leaves the exact capability set at 1 of 1 postures .* shrink by a "
                                               r"factor 1.134"):
        _paper(Actuation(BIARTICULAR_ALIGNMENT, SKEWED), PAPER_POSTURE, "MFE", None)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ProtrusionWarning)
        for act in (case1(), case2()):
            for measure, mp in MEASURES:
                _paper(act, paper_sweep(9), measure, mp)
        ellipsoid_indices(paper_arm(), Actuation(BIARTICULAR_ALIGNMENT, SKEWED), PAPER_POSTURE, measure="DME",
                          c_comp=PAPER_C_COMP, check_fidelity=False)
        ellipsoid_indices(paper_arm(), Actuation(BIARTICULAR_ALIGNMENT, SKEWED), PAPER_POSTURE, measure="DME",
                          c_comp="inscribed")
    # c_comp = 2 for the conventional arm: the ellipse |L^-1 tau| <= 2 is twice the one inscribed in its rectangle
    with pytest.warns(ProtrusionWarning, match="shrink by a factor 2 to fit"):
        ellipsoid_indices(paper_arm(), Actuation.conventional([1.0, 1.0]), PAPER_POSTURE, measure="DME", c_comp=2.0)


def test_protrusion_and_coverage_match_dense_direction_sampling():
    act = Actuation(BIARTICULAR_ALIGNMENT, SKEWED)
    P = capability_polytope(paper_arm(gravity=9.81), act, np.array([0.4, 1.3]), measure="DME")
    E = ellipsoid_indices(paper_arm(gravity=9.81), act, np.array([0.4, 1.3]), measure="DME", c_comp=PAPER_C_COMP,
                          check_fidelity=False)
    rep = fidelity(E, P)
    t = np.linspace(0, 2 * np.pi, 200001)
    D = np.stack([np.cos(t), np.sin(t)], axis=1)
    o = rep.origin
    hE = D @ E.center + np.sqrt(np.einsum("di,ij,dj->d", D, E.shape, D)) - D @ o
    hP = P.support(D) - D @ o
    ratio = hE / hP
    # the maximum sits at a kink of h_P (a facet normal): sampling every 3e-5 rad misses it by about 1e-5
    np.testing.assert_allclose(rep.protrusion, ratio.max(), rtol=3e-5)
    np.testing.assert_allclose(rep.coverage, ratio.min(), rtol=1e-6)
    assert rep.protrusion >= ratio.max() - 1e-12 and rep.coverage <= ratio.min() + 1e-12
    np.testing.assert_allclose(rep.volume_ratio, np.pi * E.w_v / P.volume, rtol=1e-12)
    np.testing.assert_allclose(o, P.operating_point)  # the drift under gravity, strictly inside
    def ratio_at(d):
        d = d / np.linalg.norm(d)
        return (d @ E.center + np.sqrt(d @ E.shape @ d) - d @ o) / (P.support(d) - d @ o)

    np.testing.assert_allclose(ratio_at(rep.protrusion_direction), rep.protrusion, rtol=1e-12)
    np.testing.assert_allclose(ratio_at(rep.coverage_direction), rep.coverage, rtol=1e-9)


def test_the_mvie_never_protrudes_and_touches():
    for act in (case2(), Actuation(BIARTICULAR_ALIGNMENT, SKEWED)):
        P = capability_polytope(paper_arm(), act, PAPER_POSTURE, measure="IME", payload_mass=0.5)
        rep = fidelity(max_volume_inscribed_ellipsoid(P), P)
        assert not rep.protrudes
        assert abs(rep.smallest_gap) < 1e-7 * P.circumradius
        assert 0.0 < rep.volume_ratio < 1.0


def test_origin_falls_back_to_the_ellipsoid_centre_when_the_operating_point_is_on_the_boundary():
    """Pull-only muscles: zero tip force is a vertex of the force set; the box centre is inside."""
    act = pull_only(BIARTICULAR_ALIGNMENT, [1.0, 1.0, 1.0])
    P = capability_polytope(paper_arm(), act, PAPER_POSTURE, measure="MFE")
    E = ellipsoid_indices(paper_arm(), act, PAPER_POSTURE, measure="MFE", c_comp=PAPER_C_COMP)
    assert P.inradius == 0.0
    rep = fidelity(E, P)
    np.testing.assert_allclose(rep.origin, E.center)
    np.testing.assert_allclose(rep.protrusion, 1.0, rtol=1e-12)  # equal ranges: the sqrt(2) ellipse touches
    with pytest.raises(ValueDomainError, match="origin must lie strictly inside the polytope"):
        fidelity(E, P, origin=np.zeros(2))


def test_batch_report_equals_per_posture_reports_and_validation():
    Q = paper_sweep(4)
    act = Actuation(BIARTICULAR_ALIGNMENT, SKEWED)
    batch = capability_polytope(paper_arm(), act, Q, measure="DME")
    E = ellipsoid_indices(paper_arm(), act, Q, measure="DME", c_comp=PAPER_C_COMP, check_fidelity=False)
    rep = fidelity(E, batch)
    for i in range(len(Q)):
        one = fidelity(E.at(i), batch[i])
        np.testing.assert_allclose(rep.protrusion[i], one.protrusion)
        np.testing.assert_allclose(rep.coverage[i], one.coverage)
        np.testing.assert_allclose(rep.smallest_gap[i], one.smallest_gap)
    assert rep.protrudes.shape == (4,) and rep.protrudes.all()
    with pytest.raises(ShapeError, match="must have 4 postures like the polytope batch"):
        fidelity(E.at(0), batch)
    with pytest.raises(ShapeError, match="needs a single-posture ellipsoid"):
        fidelity(E, batch[0])
    with pytest.raises(ShapeError, match="expected a Polytope or PolytopeBatch"):
        fidelity(E, "hexagon")
