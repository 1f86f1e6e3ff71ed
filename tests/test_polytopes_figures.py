"""The figures of issue 3 are drawn, and the protrusion over limit splits has the invariances its figure states."""

from __future__ import annotations

import numpy as np
import pytest

from manipulability.errors import ShapeError, ValueDomainError
from manipulability.paper import PAPER_POSTURE, case1, paper_arm
from manipulability.polytope_figures import (
    fig_polytope_3d,
    fig_polytope_ellipses,
    fig_protrusion_simplex,
    polytope_figures,
    protrusion_over_splits,
)


def test_protrusion_over_splits_is_the_same_for_every_posture_and_measure():
    """Every measure of the square paper arm is a linear image of the torque hexagon and its ellipse."""
    L, p, _ = protrusion_over_splits(paper_arm(), PAPER_POSTURE, steps=8)
    assert L.shape == (21, 3) and np.allclose(L.sum(axis=1), 2.0)
    for q, measure, mp in ((np.array([0.3, 2.0]), "DME", None), (np.array([1.0, 0.7]), "IME", 0.5)):
        _, p2, _ = protrusion_over_splits(paper_arm(), q, steps=8, measure=measure, payload_mass=mp)
        np.testing.assert_allclose(p2, p, rtol=1e-9)
    # two equal limits: the ellipse touches; the skewed corners protrude
    two_equal = np.isclose(L[:, 0], L[:, 1]) | np.isclose(L[:, 1], L[:, 2]) | np.isclose(L[:, 0], L[:, 2])
    np.testing.assert_allclose(p[two_equal], 1.0, rtol=1e-12)
    assert p.max() > 1.02 and p.min() < 0.98  # coarse grid: 1.022 and 0.971 (1.23 near the edges, fig.)


def test_the_figures_are_written(tmp_path):
    paths = polytope_figures(tmp_path, formats=("png",), dpi=60)
    assert [p.name for p in paths] == ["polytope_ellipses_2d.png", "polytope_3d_6dof.png", "protrusion_simplex.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_figure_argument_validation():
    with pytest.raises(ShapeError, match="draws a 3-D task, got task_dim=2"):
        fig_polytope_3d(paper_arm(), case1(), PAPER_POSTURE)
    with pytest.raises(ValueDomainError, match=r"measure must be one of \['MFE', 'DME', 'IME'\], got 'velocity'"):
        fig_protrusion_simplex(paper_arm(), PAPER_POSTURE, measure="velocity")
    from references import sample_3dof

    with pytest.raises(ShapeError, match="draws a planar task"):
        fig_polytope_ellipses(sample_3dof(), [("x", case1())], np.zeros(3))
    with pytest.raises(ShapeError, match="needs three actuators"):
        protrusion_over_splits(paper_arm(), PAPER_POSTURE, alignment=np.eye(2))


def _laid_out_figure():
    """A small figure under constrained layout, with long labels and a title for the layout to make room for."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 3.5), layout="constrained")
    for k, ax in enumerate(fig.subplots(1, 2)):
        ax.plot([0, 1, 2], [k, 2 * k, 1])
        ax.set_xlabel("tip force along the first task axis [N]")
        ax.set_ylabel(f"panel {k}: tip force, y [N]")
    fig.suptitle("two panels whose labels the layout must fit")
    return fig


def test_figure_bytes_lays_out_once_as_savefig_does():
    """The first format is savefig's own bytes; the next reuse its layout, which puts the axes within 2 % of the
    figure of where savefig's own layout of that format does (text extents differ a little between resolutions);
    the figure keeps its layout engine."""
    import io

    from manipulability.figures import figure_bytes

    fig = _laid_out_figure()
    engine = fig.get_layout_engine()
    assert engine is not None
    files = figure_bytes(fig, ("png", "svg"), 110, {"png": {"Software": None}})
    assert list(files) == ["png", "svg"] and fig.get_layout_engine() is engine
    laid_out = [ax.get_position().bounds for ax in fig.axes]
    ref = _laid_out_figure()
    png = io.BytesIO()
    ref.savefig(png, format="png", dpi=110, metadata={"Software": None})
    assert files["png"] == png.getvalue()
    ref.savefig(io.BytesIO(), format="svg", dpi=110)
    np.testing.assert_allclose(laid_out, [ax.get_position().bounds for ax in ref.axes], atol=0.02)
    assert files["svg"].lstrip().startswith(b"<?xml") and b"</svg>" in files["svg"]
