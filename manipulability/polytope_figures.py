r"""Figures of issue 3: exact capability polytopes against the paper's ellipsoids.

* :func:`fig_polytope_ellipses`: the exact 2-D polygon with the paper's ellipse (fixed ``c_comp``), the largest
  scaling of it that fits (``c_comp="inscribed"``) and the maximum-volume inscribed ellipse (MVIE).
* :func:`fig_polytope_3d`: a 3-D view of an exact polytope (k = 3) with its MVIE and the paper's ellipsoid.
* :func:`fig_polytopes_3d`: the exact 3-D polytopes of several designs at one posture side by side, each with the
  largest ball about its operating point inside it (its radius the worst-direction output ``w_m``), on common axes.
* :func:`fig_protrusion_simplex`: the protrusion of the paper's ellipse over the simplex of limit splits of the
  paper's arm (:math:`L_1 + L_2 + L_3 = 2`): where its indices can be trusted (protrusion :math:`\le 1`).
* :func:`polytope_figures`: all of them for the paper's arm and pinocchio's 6-dof sample arm, as PNG and SVG.

Built on :class:`matplotlib.figure.Figure` directly (no pyplot state).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Sequence

import matplotlib
import numpy as np
import pinocchio as pin
from matplotlib.colors import BoundaryNorm
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from matplotlib.tri import Triangulation
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from .actuation import Actuation
from .arms.base import Arm
from .arms.pinocchio_arm import PinocchioArm
from .ellipsoid_result import EllipsoidResult
from .ellipsoids import ellipsoid_indices
from .errors import ShapeError, ValueDomainError
from .fidelity import fidelity
from .figures import _payload, fit_title, save_figure, set_title, styled
from .inscribed import max_volume_inscribed_ellipsoid
from .paper import BIARTICULAR_ALIGNMENT, PAPER_POSTURE, case1, case2, paper_arm
from .polytopes import Polytope, capability_polytope
from .vocabulary import MEASURES, OUTPUT_QUANTITIES, TORQUE_MEASURES, bracket, index_unit, output_unit, unit_tex

__all__ = ["fig_polytope_ellipses", "fig_polytope_3d", "fig_polytopes_3d", "fig_protrusion_simplex", "polytope_figures",
           "protrusion_over_splits"]

log = logging.getLogger(__name__)

#: Quantity and axis unit of each measure's output on a translational task (from :mod:`manipulability.vocabulary`).
UNITS = {m: (OUTPUT_QUANTITIES[m][0], bracket(output_unit(m, 2))) for m in MEASURES}


@styled
def fig_polytope_ellipses(
    arm: Arm,
    actuations: Sequence[tuple[str, Actuation]],
    q,
    *,
    measures: Sequence[str] = TORQUE_MEASURES,
    c_comp: float = float(np.sqrt(2.0)),
    payload_mass: float | None = 0.5,
) -> Figure:
    r"""The exact polygon with three ellipses, one row per measure and one column per actuation.

    .. math::
        P = \{y(u) : u_{lo} \le u \le u_{hi}\},\quad
        \mathcal E_{c} = \{y : \|c^{-1} L^{-1} A^+ Q (y - y_c)\| \le 1\}\ \text{(eqs. 15-18)},\quad
        \mathcal E_{MVIE} = \arg\max\{\mathrm{vol}\,\mathcal E : \mathcal E \subseteq P\}.

    Each title gives the protrusion of the paper's ellipse (> 1: it promises output the arm cannot give) and the
    area of each ellipse as a fraction of the polygon's.
    """
    qv = np.asarray(q, dtype=float)
    if arm.task_dim != 2:
        raise ShapeError(f"fig_polytope_ellipses draws a planar task (2 rows), got task_dim={arm.task_dim}")
    fig = Figure(figsize=(4.9 * len(actuations), 4.6 * len(measures) + 0.9), layout="constrained")
    axes = fig.subplots(len(measures), len(actuations), squeeze=False)
    for r, measure in enumerate(measures):
        for c, (label, act) in enumerate(actuations):
            _draw_polygon_panel(axes[r, c], arm, act, qv, measure, label, c_comp, _payload(measure, payload_mass))
    # one legend for the figure (the worst-protrusion marker appears only where it applies)
    handles, labels = [], []
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=9, frameon=False)
    deg = ", ".join(f"{d:.0f}" for d in np.rad2deg(qv))
    set_title(fig, f"Exact capability polygons and ellipses, posture theta = ({deg}) deg"
              + (f", IME payload {payload_mass:g} kg" if "IME" in measures else ""))
    return fig


def _draw_polygon_panel(ax, arm: Arm, act: Actuation, qv: np.ndarray, measure: str, label: str, c_comp: float,
                        mp: float | None) -> None:
    """One panel of :func:`fig_polytope_ellipses`: the exact polygon, the paper's, the scaled and the MVIE ellipse."""
    qty, unit = UNITS[measure]
    P = capability_polytope(arm, act, qv, measure=measure, payload_mass=mp)
    assert isinstance(P, Polytope)  # one posture
    paper = ellipsoid_indices(arm, act, qv, measure=measure, c_comp=c_comp, payload_mass=mp,
                              check_fidelity=False)
    ins = ellipsoid_indices(arm, act, qv, measure=measure, c_comp="inscribed", payload_mass=mp)
    mvie = max_volume_inscribed_ellipsoid(P)
    rep = fidelity(paper, P)
    ax.add_patch(Polygon(P.vertices, closed=True, facecolor="0.88", edgecolor="0.25", lw=1.3,
                         label="exact polygon"))
    styles = ((paper, "C3", "-", f"paper's ellipse (c_comp = {c_comp:.3g})"),
              (ins, "C0", "--", "paper's ellipse scaled to fit (c_comp = 'inscribed')"),
              (mvie, "C2", ":", "maximum-volume inscribed ellipse (MVIE)"))
    for e, col, ls, lab in styles:
        xy = e.boundary(400)
        ax.plot(xy[:, 0], xy[:, 1], color=col, ls=ls, lw=2.0, label=lab)
    ax.plot(*P.operating_point, "k+", ms=9, label="operating point")
    if rep.protrudes:
        d = rep.protrusion_direction
        tip = paper.center + np.sqrt(d @ paper.shape @ d) * (paper.shape @ d) / (d @ paper.shape @ d)
        ax.plot(*tip, "o", color="C3", ms=6, mfc="none", mew=1.8, label="worst protrusion")
    pts = np.vstack([P.vertices, paper.boundary(400)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.56 * float(np.max(hi - lo))
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.set_xlabel(f"{qty} x {unit}")
    ax.set_ylabel(f"{qty} y {unit}")
    verdict = "PROTRUDES" if rep.protrudes else ("touches" if rep.protrusion > 1 - 1e-9 else "inside")
    ax.set_title(f"{measure}, {label}\npaper's ellipse {verdict}: protrusion {rep.protrusion:.3f}\n"
                 f"ellipse area / polygon area: paper {rep.volume_ratio:.2f}, scaled "
                 f"{np.pi * float(ins.w_v) / P.volume:.2f}, MVIE {np.pi * float(mvie.w_v) / P.volume:.2f}",
                 fontsize=9)


def _ellipsoid_mesh(e: EllipsoidResult, n: int = 28):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2))
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    pts = e.center + (sphere * e.semi_axes) @ e.axes.T
    return pts[..., 0], pts[..., 1], pts[..., 2]


@styled
def fig_polytope_3d(
    arm: Arm,
    actuation: Actuation,
    q,
    *,
    measures: Sequence[str] = ("MFE", "DME"),
    c_comp: float = 1.0,
    payload_mass: float | None = None,
    title: str | None = None,
) -> Figure:
    r"""3-D views (k = 3) of the exact polytope with its MVIE and the paper's ellipsoid, one panel per measure.

    .. math::
        P = \{y(u)\} \subset \mathbb R^3,\qquad \mathcal E_{MVIE} \subseteq P,\qquad
        \mathcal E_c\ \text{(eqs. 15-18)}.
    """

    qv = np.asarray(q, dtype=float)
    if arm.task_dim != 3:
        raise ShapeError(f"fig_polytope_3d draws a 3-D task, got task_dim={arm.task_dim}")
    fig = Figure(figsize=(6.4 * len(measures), 6.6), layout="constrained")
    for j, measure in enumerate(measures):
        ax = fig.add_subplot(1, len(measures), j + 1, projection="3d")
        mp = _payload(measure, payload_mass)
        P = capability_polytope(arm, actuation, qv, measure=measure, payload_mass=mp)
        assert isinstance(P, Polytope)  # one posture
        mvie = max_volume_inscribed_ellipsoid(P)
        paper = ellipsoid_indices(arm, actuation, qv, measure=measure, c_comp=c_comp, payload_mass=mp,
                                  check_fidelity=False)
        rep, rm = fidelity(paper, P), fidelity(mvie, P)
        faces = [f for f in P.facets() if len(f) >= 3]
        ax.add_collection3d(Poly3DCollection(faces, facecolor=(0.6, 0.6, 0.65, 0.18), edgecolor="0.3", lw=0.6))
        X, Y, Z = _ellipsoid_mesh(mvie)
        ax.plot_wireframe(X, Y, Z, color="C2", lw=0.6, alpha=0.9)
        X, Y, Z = _ellipsoid_mesh(paper)
        ax.plot_wireframe(X, Y, Z, color="C3", lw=0.5, alpha=0.55)
        ax.scatter(*P.operating_point, color="k", marker="+", s=60)
        lim = np.vstack([P.vertices, np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])])
        mid = 0.5 * (lim.min(axis=0) + lim.max(axis=0))
        half = 0.5 * float(np.max(lim.max(axis=0) - lim.min(axis=0)))
        for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
            setter(m - half, m + half)
        ax.set_box_aspect((1, 1, 1))
        qty, unit = UNITS[measure]
        ax.set_xlabel(f"x {unit}")
        ax.set_ylabel(f"y {unit}")
        ax.set_zlabel(f"z {unit}")
        ax.set_title(f"{measure}: exact {qty} polytope ({len(P.vertices)} vertices, {len(P.halfspaces)} facets)\n"
                     f"green: MVIE, volume {rm.volume_ratio:.2f} of the polytope\n"
                     f"red: paper ellipsoid, c_comp = {c_comp:.3g}, protrusion {rep.protrusion:.2f}"
                     + (" (PROTRUDES)" if rep.protrudes else " (inside)"), fontsize=9.5)
    set_title(fig, title or "Exact capability polytopes in 3-D")
    return fig


def _sphere_mesh(center: np.ndarray, radius: float, n: int = 24):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2))
    return (center[0] + radius * np.cos(u) * np.sin(v), center[1] + radius * np.sin(u) * np.sin(v),
            center[2] + radius * np.cos(v))


def _draw_polytope_3d(ax, P: Polytope, color: str, limits: tuple[np.ndarray, float], unit: str) -> None:
    """One panel: the hull faces of ``P``, the largest ball about its operating point inside it (radius
    ``P.inradius``), common axis limits."""
    faces = [f for f in P.facets() if len(f) >= 3]
    rgb = matplotlib.colors.to_rgb(color)
    ax.add_collection3d(Poly3DCollection(faces, facecolor=(*rgb, 0.16), edgecolor=(*rgb, 0.75), lw=0.4))
    if P.inradius > 0:
        X, Y, Z = _sphere_mesh(P.operating_point, P.inradius)
        ax.plot_wireframe(X, Y, Z, color="k", lw=0.4, alpha=0.6)
    ax.scatter(*P.operating_point, color="k", marker="+", s=60)
    _equal_axes_3d(ax, *limits, unit)


def _equal_axes_3d(ax, mid, half: float, unit: str) -> None:
    """Equal 3-D axes: a cube of half-width ``half`` about ``mid``, labelled ``x [unit]`` etc."""
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
        setter(m - half, m + half)
    ax.set_box_aspect((1, 1, 1))
    for axis, setter in zip("xyz", (ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
        setter(f"{axis} {unit}", labelpad=2)
    ax.tick_params(labelsize=7, pad=0)


def _draw_arm_3d(ax, skeleton: np.ndarray, paths: Sequence[np.ndarray]) -> None:
    """The arm as a line through its joints and each actuator's path, on equal axes [m]."""
    ax.plot(*skeleton.T, color="0.2", lw=3, marker="o", ms=4)
    for k, path in enumerate(paths):
        ax.plot(*np.asarray(path, dtype=float).T, color=f"C{k % 10}", lw=1.0, alpha=0.85)
    pts = np.vstack([skeleton] + [np.asarray(p, dtype=float) for p in paths])
    mid = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    half = 0.5 * float(np.max(pts.max(axis=0) - pts.min(axis=0))) + 1e-3
    _equal_axes_3d(ax, mid, half, "[m]")
    ax.set_title(f"the arm at this posture, {len(paths)} actuator paths", fontsize=9)


def _about_words(P: Polytope, quantity: str) -> str:
    """`` about zero tip force``: where the ball of ``P.inradius`` is centred, in words, where the operating point
    is zero; `` about the output at zero actuator torque`` elsewhere (the drift under gravity of the DME and IME)."""
    scale = max(float(np.max(np.abs(P.vertices))), 1e-300)
    if np.all(np.abs(P.operating_point) <= 1e-12 * scale):
        return f" about zero {quantity}"
    return " about the output at zero actuator torque"


@styled
def fig_polytopes_3d(arm: Arm, cases: Sequence, q, *, measure: str = "MFE", payload_mass: float | None = None,
                     title: str | None = None, polytopes: Sequence[Polytope] | None = None,
                     skeleton: np.ndarray | None = None, paths: Sequence[np.ndarray] = (),
                     about: str | None = None) -> Figure:
    r"""The exact 3-D capability polytopes of several designs at one posture, side by side on common axes.

    Each panel draws the hull of :math:`P = \{y(u) : \underline u \le u \le \overline u\}` (eqs. 12-14 with the
    design's :math:`A(q)`) and the ball of radius ``P.inradius`` about the operating point ``y_0`` (the output when the
    actuators add nothing, e.g. the tip force while the arm holds its weight): the largest output available in every
    direction, the index :math:`w_m` of the exact set,

    .. math::
        w_m = \min_f \frac{b_f - n_f\cdot y_0}{\lVert n_f\rVert}.

    Parameters
    ----------
    arm : an arm with a 3-D task (``task_dim == 3``).
    cases : :class:`~manipulability.figures.Case` objects (label, actuation, colour), one panel each (at most 6).
    q : (n,) the posture [rad].
    measure : MFE, DME or IME.
    payload_mass : the IME's payload [kg].
    title : the figure's title.
    polytopes : the polytopes already computed, one per case (else computed here).
    skeleton, paths : optionally the arm drawn in a first panel: (K, 3) points [m] joined by a line (base, joints,
        tip) and each actuator's path, a (P, 3) array [m] of its points (origin, via points, insertion).
    about : where the ball is centred, in words after "radius" (`` about free fall``, the caller's words for the
        drift under gravity); default `` about zero <quantity>`` where the operating point is zero, else `` about the
        output at zero actuator torque``. The ball is not the polytope's inscribed ball (its centre is fixed), so its
        radius is called the radius about that point, not the inradius.
    """
    qv = np.asarray(q, dtype=float)
    if arm.task_dim != 3:
        raise ShapeError(f"fig_polytopes_3d draws a 3-D task, got task_dim={arm.task_dim}")
    if not 1 <= len(cases) <= 6:
        raise ValueDomainError(f"fig_polytopes_3d draws 1 to 6 designs side by side, got {len(cases)}")
    if polytopes is None:
        mp = _payload(measure, payload_mass)
        polytopes = []
        for c in cases:
            P = capability_polytope(arm, c.actuation, qv, measure=measure, payload_mass=mp)
            assert isinstance(P, Polytope)  # one posture
            polytopes.append(P)
    allv = np.vstack([P.vertices for P in polytopes])
    mid = 0.5 * (allv.min(axis=0) + allv.max(axis=0))
    half = 0.5 * float(np.max(allv.max(axis=0) - allv.min(axis=0)))
    qty, unit = UNITS[measure]
    size_unit = unit_tex(output_unit(measure, arm.task_dim))
    volume_unit = unit_tex(index_unit(measure, "w_v", arm.task_dim))  # the cube of the output's unit: (m/s^2)^3
    first = 1 if skeleton is not None else 0
    panels = len(cases) + first
    fig = Figure(figsize=(5.0 * panels, 6.2))  # 3-D panels' titles sit high: the layout is set by hand, below
    fig.subplots_adjust(left=0.02, right=0.96, bottom=0.04, top=0.80, wspace=0.12)
    if skeleton is not None:
        _draw_arm_3d(fig.add_subplot(1, panels, 1, projection="3d"), np.asarray(skeleton, dtype=float), paths)
    for j, (c, P) in enumerate(zip(cases, polytopes)):
        ax = fig.add_subplot(1, panels, first + j + 1, projection="3d")
        _draw_polytope_3d(ax, P, c.color, (mid, half), unit)
        words = about if about is not None else _about_words(P, qty)
        ax.set_title(f"{c.label}\nworst-direction {qty} (radius{words}) {P.inradius:.3g} {size_unit}\n"
                     f"volume {P.volume:.3g} {volume_unit} ($w_v$ = volume / (4π/3) = "
                     f"{P.volume / (4 * np.pi / 3):.3g}), {len(P.vertices)} vertices", fontsize=9)
    set_title(fig, title or f"Exact {measure} polytopes in 3-D, ball: largest {qty} in every direction about the "
                            "operating point")
    return fig


def protrusion_over_splits(arm: Arm, q, *, measure: str = "MFE", c_comp: float = float(np.sqrt(2.0)),
                           total: float = 2.0, steps: int = 30, alignment=None, payload_mass=None):
    r"""Protrusion of the paper's ellipse for every limit split :math:`L_1 + L_2 + L_3 = total` on a grid.

    Returns ``(L, protrusion, w_m_ratio)``: the splits (S, 3) (interior grid points of the simplex with ``steps``
    divisions), the protrusion (S,) and the paper's :math:`w_m` over the exact set's (S,): the radius of the largest
    ball about the operating point inside the set (``Polytope.inradius``).
    """
    A = BIARTICULAR_ALIGNMENT if alignment is None else np.asarray(alignment, dtype=float)
    if A.shape[1] != 3:
        raise ShapeError(f"the split simplex needs three actuators, got an alignment with {A.shape[1]} columns")
    qv = np.asarray(q, dtype=float)
    mp = _payload(measure, payload_mass)
    splits, prot, wm = [], [], []
    for i in range(1, steps):
        for j in range(1, steps - i):
            L = total * np.array([i, j, steps - i - j]) / steps
            act = Actuation(A, L)
            P = capability_polytope(arm, act, qv, measure=measure, payload_mass=mp)
            assert isinstance(P, Polytope)  # one posture
            e = ellipsoid_indices(arm, act, qv, measure=measure, c_comp=c_comp, payload_mass=mp, check_fidelity=False)
            splits.append(L)
            prot.append(fidelity(e, P).protrusion)
            wm.append(float(e.w_m) / P.inradius)
    return np.array(splits), np.array(prot), np.array(wm)


@styled
def fig_protrusion_simplex(arm: Arm, q, *, measure: str = "MFE", c_comp: float = float(np.sqrt(2.0)),
                           total: float = 2.0, steps: int = 40, payload_mass=None) -> Figure:
    r"""Where the paper's ellipse can be trusted: its protrusion over the simplex of limit splits.

    .. math::
        \rho(L) = \max_{\|d\| = 1} \frac{h_{\mathcal E_c(L)}(d)}{h_{P(L)}(d)},\qquad L_1 + L_2 + L_3 = total,

    left; right, the paper's :math:`w_m` (shortest semi-axis) over the exact set's (the radius of the largest ball
    about the operating point inside it; > 1: the index overstates the smallest output available in every
    direction).
    """

    if measure not in UNITS or measure == "velocity":
        raise ValueDomainError(f"measure must be one of ['MFE', 'DME', 'IME'], got {measure!r}")
    L, prot, wm = protrusion_over_splits(arm, q, measure=measure, c_comp=c_comp, total=total, steps=steps,
                                         payload_mass=payload_mass)
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    xy = (L / total) @ corners
    tri = Triangulation(xy[:, 0], xy[:, 1])
    fig = Figure(figsize=(13.5, 6.4), layout="constrained")
    axes = fig.subplots(1, 2)
    marks = [("case 1", [2 / 3, 2 / 3, 2 / 3]), ("case 2", [0.5, 0.5, 1.0]), ("L = (1.5, 0.4, 0.1)", [1.5, 0.4, 0.1])]

    panels = ((axes[0], prot, "protrusion of the paper's ellipse over the exact polygon",
               "protrusion [-] (< 1 inside, 1 touches, > 1 pokes out)",
               "inside the black line the ellipse stays in the exact set: its indices can be trusted"),
              (axes[1], wm, "paper's $w_m$ (shortest semi-axis) / exact $w_m$ (radius about the operating point)",
               "$w_m$ ratio [-] (> 1: overstates the weakest direction)",
               "inside the black lines $w_m$ overstates the force available in every direction"))
    # Splits with two equal limits lie on the medians of the triangle; there the ellipse exactly touches (a ridge
    # of protrusion 1). The boundary line is drawn without those points so that it outlines the regions.
    Ls = np.sort(L, axis=1)
    ridge = np.isclose(Ls[:, 0], Ls[:, 1]) | np.isclose(Ls[:, 1], Ls[:, 2])
    tri_line = Triangulation(xy[~ridge, 0], xy[~ridge, 1])
    for ax, val, name, cbar, note in panels:
        hi = max(float(val.max()), 1.0 + 1e-3)
        lo = min(float(val.min()), 1.0 - 1e-3)
        levels = np.unique(np.concatenate([np.linspace(lo, 1.0, 9), np.linspace(1.0, hi, 11)]))
        cmap = matplotlib.colormaps["RdYlGn_r"]
        norm = BoundaryNorm(levels, cmap.N)
        cs = ax.tricontourf(tri, val, levels=levels, cmap=cmap, norm=norm)
        ax.tricontour(tri_line, val[~ridge], levels=[1.0 + 1e-9], colors="k", linewidths=2.0)
        cb = fig.colorbar(cs, ax=ax, shrink=0.8, label=cbar, spacing="uniform")
        cb.set_ticks(list(levels[::2]))
        cb.ax.set_yticklabels([f"{t:.3f}" for t in levels[::2]])
        ax.plot(*np.vstack([corners, corners[:1]]).T, color="0.2", lw=1.0)
        if ax is axes[0]:
            for a in range(3):  # medians: two equal limits
                mid = 0.5 * (corners[(a + 1) % 3] + corners[(a + 2) % 3])
                ax.plot(*np.vstack([corners[a], mid]).T, color="0.15", lw=0.8, ls=(0, (4, 3)),
                        label="two equal limits: the ellipse touches (protrusion 1)" if a == 0 else None)
            ax.legend(loc="lower center", fontsize=8.5, frameon=False)
        for lab, split in marks:
            p = (np.array(split) / total) @ corners
            ax.plot(*p, "o", color="k", ms=6)
            ax.annotate(lab, p, textcoords="offset points", xytext=(6, 6), fontsize=9)
        ax.text(*corners[0] + [-0.02, -0.05], f"shoulder mono\n$L_1$ = {total:g}", ha="center", va="top", fontsize=9)
        ax.text(*corners[1] + [0.02, -0.05], f"elbow mono\n$L_2$ = {total:g}", ha="center", va="top", fontsize=9)
        ax.text(*corners[2] + [0.0, 0.03], f"bi-articular $L_3$ = {total:g}", ha="center", va="bottom", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(-0.2, 1.2)
        ax.set_ylim(-0.2, 1.0)
        ax.axis("off")
        ax.set_title(fit_title(f"{name}\n{note}", 0.42 * fig.get_figwidth(), 10), fontsize=10)
    deg = ", ".join(f"{d:.0f}" for d in np.rad2deg(np.asarray(q, dtype=float)))
    set_title(fig, f"{measure} of the paper's arm, c_comp = {c_comp:.4g}, actuator limits split as "
                   f"$L_1 + L_2 + L_3$ = {total:g} N m, posture theta = ({deg}) deg\n(the protrusion is the same for "
                   "every posture and for MFE, DME and IME: all are linear images of the torque set)")
    return fig


def polytope_figures(out_dir, formats: Sequence[str] = ("png", "svg"), dpi: int = 130) -> list[Path]:
    """All figures of this module for the paper's arm and the 6-dof sample arm, written to ``out_dir``."""

    arm = paper_arm()
    acts = [("case 1", case1()), ("case 2", case2()),
            ("L = (1.5, 0.4, 0.1)", Actuation(BIARTICULAR_ALIGNMENT, [1.5, 0.4, 0.1]))]
    A = np.hstack([np.eye(6), np.zeros((6, 3))])
    A[[1, 3], 6] = [1.0, 0.8]
    A[[3, 4], 7] = [0.6, 0.5]
    A[[0, 2], 8] = [0.7, 0.9]
    arm6 = PinocchioArm(pin.buildSampleModelManipulator(), "effector_body", task="position", gravity=[0, 0, 0])
    q6 = np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4])
    figs = {
        "polytope_ellipses_2d": fig_polytope_ellipses(arm, acts, PAPER_POSTURE),
        "polytope_3d_6dof": fig_polytope_3d(
            arm6, Actuation(A, np.linspace(0.5, 1.5, 9)), q6,
            title="pinocchio sample arm (6 joints), 6 mono- and 3 bi-articular actuators, limits 0.5 ... 1.5 N m; "
                  "tip position task"),
        "protrusion_simplex": fig_protrusion_simplex(arm, PAPER_POSTURE),
    }
    return [p for stem, fig in figs.items() for p in save_figure(fig, out_dir, stem, formats, dpi)]
