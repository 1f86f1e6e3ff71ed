"""The paper's claims (section 3.6, Figs. 7-9), each as its own test, over its sweep: theta1 = 30 deg, theta2 over
(0, pi) (179 postures, 1 deg apart, 1 deg margin at both ends).

"Ratio" below is the case's index divided by the conventional arm's at the same posture. The library's indices are
first checked against singular values of :math:`c^{-1}L_{act}^{-1}A^+Q` computed here posture by posture (eq. 18).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from manipulability import ellipsoid_indices
from manipulability.paper import (
    PAPER_C_COMP,
    PAPER_PAYLOAD_MASS,
    PAPER_POSTURE,
    case1,
    case2,
    conventional,
    paper_arm,
    paper_sweep,
)

CASES = {"conventional": (conventional, 1.0), "case1": (case1, PAPER_C_COMP), "case2": (case2, PAPER_C_COMP)}
MEASURES = ("MFE", "DME", "IME")
INDICES = ("w_v", "w_m", "w_r")
Q = paper_sweep()
THETA2_DEG = np.rad2deg(Q[:, 1])


@lru_cache(maxsize=None)
def _indices(measure: str, case: str) -> dict[str, np.ndarray]:
    make, c = CASES[case]
    res = ellipsoid_indices(paper_arm(), make(), Q, measure=measure, c_comp=c,
                            payload_mass=PAPER_PAYLOAD_MASS if measure == "IME" else None)
    return {w: getattr(res, w) for w in INDICES}


def ratio(measure: str, case: str, index: str) -> np.ndarray:
    return _indices(measure, case)[index] / _indices(measure, "conventional")[index]


def _reference_indices(measure: str, case: str) -> dict[str, np.ndarray]:
    """Eqs. (15)-(21) for the square 2-link arm, one posture at a time with numpy (analytic J and M written here)."""
    make, c = CASES[case]
    act = make()
    A = act.alignment
    Aplus = np.linalg.pinv(A)
    Linv = np.diag(1.0 / act.half_range)
    l1 = l2 = 1.0
    m1, m2 = 1.0, 0.5
    mp = PAPER_PAYLOAD_MASS
    out = {w: np.empty(len(Q)) for w in INDICES}
    for i, (q1, q2) in enumerate(Q):
        J = np.array([
            [-l1 * np.sin(q1) - l2 * np.sin(q1 + q2), -l2 * np.sin(q1 + q2)],
            [l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l2 * np.cos(q1 + q2)],
        ])
        m11 = m1 * l1**2 / 3 + m2 * (l1**2 + l2**2 / 3 + l1 * l2 * np.cos(q2))
        m12 = m2 * (l2**2 / 3 + l1 * l2 * np.cos(q2) / 2)
        M = np.array([[m11, m12], [m12, m2 * l2**2 / 3]])
        Qm = {"MFE": J.T, "DME": M @ np.linalg.inv(J), "IME": J.T + M @ np.linalg.inv(J) / mp}[measure]
        s = np.linalg.svd(Linv @ Aplus @ Qm / c, compute_uv=False)
        out["w_v"][i], out["w_m"][i], out["w_r"][i] = 1.0 / np.prod(s), 1.0 / s[0], s[-1] / s[0]
    return out


@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize("case", sorted(CASES))
def test_sweep_indices_match_per_posture_svd(measure, case):
    ref = _reference_indices(measure, case)
    for w in INDICES:
        np.testing.assert_allclose(_indices(measure, case)[w], ref[w], rtol=1e-10, err_msg=w)


def _w_v_ratio_closed_form(case: str) -> float:
    r"""Square arm: :math:`w_v = 1/\sqrt{\det(Q^T E Q)} = 1/(|\det Q|\sqrt{\det E})`, so the ratio to the
    conventional arm (E = I) is :math:`1/\sqrt{\det E}` at every posture, for every measure."""
    make, c = CASES[case]
    act = make()
    Aplus = np.linalg.pinv(act.alignment)
    E = Aplus.T @ np.diag((1.0 / (c * act.half_range)) ** 2) @ Aplus  # eq. (18)
    return 1.0 / np.sqrt(np.linalg.det(E))


# -- MFE (Fig. 7) ---------------------------------------------------------------------------------------------------


def test_mfe_case1_w_v_is_1_5_times_conventional_at_every_posture():
    """Paper: "1.5 times" for case 1; the exact value is 8 / (3 sqrt 3) = 1.5396."""
    r = ratio("MFE", "case1", "w_v")
    assert _w_v_ratio_closed_form("case1") == pytest.approx(8.0 / (3.0 * np.sqrt(3.0)), rel=1e-12)
    np.testing.assert_allclose(r, _w_v_ratio_closed_form("case1"), rtol=1e-10)
    np.testing.assert_allclose(r, 1.540, atol=5e-4)


def test_mfe_case2_w_v_is_1_2_times_conventional_at_every_posture():
    """Paper: "1.2 times" for case 2; the exact value is sqrt(3/2) = 1.2247."""
    r = ratio("MFE", "case2", "w_v")
    assert _w_v_ratio_closed_form("case2") == pytest.approx(np.sqrt(1.5), rel=1e-12)
    np.testing.assert_allclose(r, _w_v_ratio_closed_form("case2"), rtol=1e-10)
    np.testing.assert_allclose(r, 1.2247, atol=5e-5)


def test_mfe_case1_w_m_above_conventional_at_every_posture():
    r = ratio("MFE", "case1", "w_m")
    assert np.all(r > 1.1), r.min()  # measured minimum 1.155


def test_mfe_case1_w_r_above_over_most_of_the_range_below_when_deeply_bent():
    r = ratio("MFE", "case1", "w_r")
    above = r > 1.0
    assert above.mean() > 0.75  # measured 80 % of the sweep
    below = THETA2_DEG[~above]
    assert below.size > 0, "expected w_r below conventional somewhere in the deeply bent range"
    assert below.min() > 120.0  # measured: below only for theta2 >= 145 deg
    assert np.all(above[THETA2_DEG < 120.0])
    # "slightly below": never worse than 15 % (measured minimum 0.866)
    assert r.min() > 0.85


# -- DME (Fig. 8) ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_dme_w_v_above_conventional_in_both_cases(case):
    r = ratio("DME", case, "w_v")
    assert np.all(r > 1.0)
    np.testing.assert_allclose(r, _w_v_ratio_closed_form(case), rtol=1e-10)


def test_dme_case1_w_m_above_conventional_over_the_whole_range():
    r = ratio("DME", "case1", "w_m")
    assert np.all(r > 1.0), r.min()  # measured minimum 1.071


def test_dme_case2_w_m_below_conventional_over_most_of_the_range():
    r = ratio("DME", "case2", "w_m")
    below = r < 1.0
    assert below.mean() > 0.65  # measured 71 % of the sweep
    # the exception is the stretched arm: case 2 is ahead only for theta2 below about 53 deg
    assert THETA2_DEG[~below].max() < 60.0
    assert np.all(below[THETA2_DEG >= 60.0])


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_dme_w_r_below_conventional_in_both_cases_at_every_posture(case):
    r = ratio("DME", case, "w_r")
    assert np.all(r < 1.0), r.max()  # measured maxima 0.988 (case 1), 0.849 (case 2)


# -- IME (Fig. 9): between the MFE and the DME ----------------------------------------------------------------------


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_ime_w_v_ratio_equals_the_mfe_and_dme_ratio(case):
    """All three measures share the posture-independent volume ratio 1/sqrt(det E)."""
    for measure in MEASURES:
        np.testing.assert_allclose(ratio(measure, case, "w_v"), _w_v_ratio_closed_form(case), rtol=1e-10)


@pytest.mark.parametrize("case,index", [("case1", "w_r"), ("case2", "w_m"), ("case2", "w_r")])
def test_ime_share_of_postures_where_the_case_wins_lies_between_mfe_and_dme(case, index):
    """Share of the sweep where the case beats the conventional arm: MFE > IME > DME (strictly).

    Measured: case 1 w_r 80 % / 54 % / 0 %; case 2 w_m 79 % / 56 % / 29 %; case 2 w_r 72 % / 25 % / 0 %.
    (Case 1 w_m wins at every posture for all three measures: see the next test.)"""
    share = {m: np.mean(ratio(m, case, index) > 1.0) for m in MEASURES}
    assert share["MFE"] > share["IME"] > share["DME"], share


def test_ime_case1_w_m_above_conventional_at_every_posture_like_mfe_and_dme():
    for measure in MEASURES:
        assert np.all(ratio(measure, "case1", "w_m") > 1.0), measure


@pytest.mark.parametrize("case", ["case1", "case2"])
@pytest.mark.parametrize("index", ["w_m", "w_r"])
def test_ime_ratio_between_mfe_and_dme_per_posture_except_deeply_bent(case, index):
    """Posture by posture, DME ratio <= IME ratio <= MFE ratio for theta2 <= 130 deg. Beyond (deeply bent) the IME
    ratio dips slightly below the DME's from 131-137 deg on (measured by at most 0.036): it stays below the MFE's
    and within 0.05 of the DME's. That is what holds: the paper's "intermediate" is true of the shares above and of
    most postures, not of every posture."""
    r_mfe, r_ime, r_dme = (ratio(m, case, index) for m in ("MFE", "IME", "DME"))
    assert np.all(r_dme <= r_mfe)
    mild = THETA2_DEG <= 130.0
    assert np.all((r_dme[mild] <= r_ime[mild]) & (r_ime[mild] <= r_mfe[mild]))
    assert np.all(r_ime[~mild] <= r_mfe[~mild])
    assert np.all(np.abs(r_ime[~mild] - r_dme[~mild]) < 0.05)


# -- the demo and the figures ----------------------------------------------------------------------------------------


def test_output_region_of_the_figures_is_the_exact_polygon():
    """Figs. 3-5 draw the hull of the box-corner images: a parallelogram (conventional), a hexagon (case 2) that
    contains its extended ellipsoid (c_comp = sqrt 2, tolerance 1e-9)."""
    from matplotlib.path import Path as MplPath

    from manipulability.figures import _output_region
    from manipulability.paper import PAPER_POSTURE

    arm = paper_arm()
    assert _output_region(arm, conventional(), PAPER_POSTURE, "MFE", None).shape == (4, 2)
    for measure in MEASURES:
        mp = PAPER_PAYLOAD_MASS if measure == "IME" else None
        verts = _output_region(arm, case2(), PAPER_POSTURE, measure, mp)
        assert verts.shape == (6, 2)
        res = ellipsoid_indices(arm, case2(), PAPER_POSTURE, measure=measure, c_comp=PAPER_C_COMP, payload_mass=mp)
        boundary = res.center + 0.999999999 * (res.boundary(300) - res.center)
        assert MplPath(verts).contains_points(boundary).all(), measure


def _demo_table(out: str) -> None:
    """The demo's printed table: every measure of the three arms at the paper's posture, and the paper's ratios."""
    assert "theta = (30, 60) deg" in out
    for measure in MEASURES:
        for arm in ("conventional", "case 1", "case 2"):
            assert any(line.startswith(measure) and arm in line for line in out.splitlines()), (measure, arm)
    assert "(1.540x)" in out and "(1.225x)" in out  # the MFE volume ratios of cases 1 and 2


def test_demo_prints_the_table(tmp_path, capsys):
    """The table of ``python -m manipulability.paper --no-figures``, writing nothing (the fast tier: Figs. 3-9 are
    drawn there by the paper study's run in tests/test_cli.py, through the same figure functions)."""
    from manipulability.figures import main

    assert main(["--out", str(tmp_path / "figs"), "--no-figures"]) == 0
    _demo_table(capsys.readouterr().out)
    assert not (tmp_path / "figs").exists()


def test_demo_prints_the_table_and_writes_every_figure(tmp_path, capsys):
    from manipulability.figures import main

    assert main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    _demo_table(out)
    files = sorted(p.name for p in tmp_path.iterdir())
    stems = ["fig3_mfe_force_region", "fig4_dme_acceleration_region", "fig5_ime_payload_force_region",
             "fig6_shapes_along_arm", "fig7_mfe_indices", "fig8_dme_indices", "fig9_ime_indices"]
    assert files == sorted(f"{s}.{ext}" for s in stems for ext in ("png", "svg"))
    assert all((tmp_path / f).stat().st_size > 10_000 for f in files)
    assert str(tmp_path) in out


def test_figure_argument_validation():
    from pathlib import Path

    from manipulability import Actuation, PinocchioArm, PlanarArm, ShapeError, ValueDomainError
    from manipulability.figures import (
        _output_region,
        fig_indices_vs_theta2,
        fig_output_regions,
        fig_shapes_along_arm,
        paper_cases,
    )
    from manipulability.paper import PAPER_POSTURE

    arm = paper_arm()
    with pytest.raises(ValueDomainError, match=r"measure must be one of \['MFE', 'DME', 'IME'\], got 'XYZ'"):
        fig_output_regions(arm, paper_cases(), PAPER_POSTURE, measure="XYZ")
    with pytest.raises(ValueDomainError, match=r"measure must be one of \['MFE', 'DME', 'IME'\], got 'mfe'"):
        fig_indices_vs_theta2(arm, paper_cases(), measure="mfe")
    with pytest.raises(ShapeError, match="the output region is drawn at one posture, got 2"):
        _output_region(arm, case2(), Q[:2], "MFE", None)
    spatial = PinocchioArm.from_urdf(Path(__file__).parent / "data" / "planar2.urdf", "tip", task="position",
                                     gravity=[0.0, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"drawn for a planar task \(2 rows\), got task_dim=3"):
        _output_region(spatial, case2(), PAPER_POSTURE, "DME", None)
    arm3 = PlanarArm([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])
    mono3 = Actuation.conventional([1.0, 1.0, 1.0])
    # the exact polytopes also give the MFE region of a redundant arm (a section of the 3-D torque box)
    assert _output_region(arm3, mono3, [0.1, 0.2, 0.3], "MFE", None).shape[1] == 2
    assert _output_region(arm3, mono3, [0.1, 0.2, 0.3], "DME", None).shape[1] == 2  # images work for n > k
    with pytest.raises(ShapeError, match="fig_shapes_along_arm draws a 2-link planar arm"):
        fig_shapes_along_arm(arm3, paper_cases())


def test_capability_panels_give_the_exact_sets_indices_beside_the_ellipses():
    """A designer read the ellipse's w_m from the panel title as the arm's (58.8 N against an exact 67.9 N, ranking
    designs the other way): each panel now heads with the exact set's indices. The conventional paper arm's set at
    (30, 60) deg is the parallelogram J^-T [-1, 1]^2: area 4 / |det J|, w_m its smallest half-width about 0."""
    from manipulability.figures import fig_output_regions, paper_cases

    arm = paper_arm()
    Jt_inv = np.linalg.inv(arm.jacobian(PAPER_POSTURE).T)
    area = 4.0 * abs(np.linalg.det(Jt_inv))
    normals = np.linalg.inv(Jt_inv)  # facet normals: the rows of J^T, the half-widths 1 / |row|
    w_m = float(np.min(1.0 / np.linalg.norm(normals, axis=1)))
    fig = fig_output_regions(arm, paper_cases()[:1], PAPER_POSTURE, measure="MFE")
    title = fig.axes[0].get_title()
    assert f"exact $w_v$ = {area / np.pi:.3g}" in title and f"$w_m$ = {w_m:.3g} N" in title
    assert title.index("exact") < title.index("ellipsoid")
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any(lab.startswith("operating point") for lab in labels)
