r"""Figures of the paper's case study (Figs. 3-9), regenerated; each function takes the arm and the actuations so a
study can draw the same figures for its own designs.

* :func:`fig_output_regions` (Figs. 3-5): an extended ellipsoid over the exact output region of the actuators (any
  planar task: square arms and redundant ones, e.g. three joints),
* :func:`fig_shapes_along_arm` (Fig. 6): ellipse shapes at the tip of the arm for several elbow angles,
* :func:`fig_indices_vs_theta2` (Figs. 7-9): :math:`w_v, w_m, w_r` against the elbow angle,
* :func:`paper_figures`: all of them for the paper's arm, written as PNG and SVG.

Every figure of the project (these, :mod:`manipulability.polytope_figures` and the study figures of
:mod:`optimize.study.plots`) is drawn in one style: :data:`STYLE` (rc parameters applied by :func:`styled` while a
figure is built), :data:`PALETTE` and :data:`LINESTYLES` (:func:`series_style`), legends outside the data
(:func:`figure_legend`), titles wrapped to the figure (:func:`fit_title`) and units on every axis from
:mod:`manipulability.vocabulary` (:func:`index_label`, :func:`output_label`).

The figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot state), so they work under any
backend and in worker processes.
"""

from __future__ import annotations

import argparse
import collections.abc
import functools
import io
import logging
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Literal, Sequence, TypeVar

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from ._batch import as_postures
from ._validate import check_instance, positive_in_range, real_array, real_scalar, short_repr
from .actuation import Actuation
from .arms.base import Arm
from .ellipsoid_result import EllipsoidResult
from .ellipsoids import ellipsoid_indices
from .errors import ArgumentTypeError, ShapeError, ValueDomainError
from .paper import (
    PAPER_C_COMP,
    PAPER_PAYLOAD_MASS,
    PAPER_POSTURE,
    case1,
    case2,
    conventional,
    indices_table,
    paper_arm,
    paper_sweep,
)
from .polytopes import Polytope, capability_polytope
from .vocabulary import (
    ANGLE_UNIT,
    CAPABILITY_INDICES,
    LENGTH_UNIT,
    OUTPUT_QUANTITIES,
    PAYLOAD_RANGE,
    TORQUE_MEASURES,
    bracket,
    check_payload,
    index_unit,
    output_unit,
    unit_tex,
)

__all__ = [
    "Case",
    "paper_cases",
    "fig_output_regions",
    "fig_shapes_along_arm",
    "fig_indices_vs_theta2",
    "figure_bytes",
    "save_figure",
    "paper_figures",
    "OUTPUT_UNITS",
    "INDEX_UNITS",
    "STYLE",
    "PALETTE",
    "LINESTYLES",
    "series_style",
    "halo_width",
    "coincident",
    "coincident_note",
    "set_log_scale",
    "styled",
    "figure_legend",
    "fit_title",
    "set_title",
    "index_label",
    "output_label",
]

log = logging.getLogger(__name__)


# -- one style for every figure ----------------------------------------------------------------------------------------

#: Eight colours a reader tells apart (Okabe-Ito, colour-blind safe, with a dark grey first for a baseline).
PALETTE: tuple[str, ...] = ("0.25", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#8C510A")
#: Line styles, cycled once the colours run out (series 8 to 15 are dashed, ...).
LINESTYLES: tuple = ("-", "--", ":", "-.")
#: rc parameters of every figure (:func:`styled` applies them while a figure is built). The colour cycle stays
#: matplotlib's: a colour named "C1" is resolved when the figure is saved, outside this context; series take
#: explicit colours from :data:`PALETTE` instead.
STYLE: dict = {
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 8.0,
    "legend.title_fontsize": 8.0,
    "legend.frameon": False,
    "figure.titlesize": 11.0,
    "axes.grid": True,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.6,
    "axes.formatter.useoffset": False,  # an axis of values near 1 reads 0.98 ... 1.02, not "1e-12 + 1"
    "lines.linewidth": 1.8,
    "image.cmap": "viridis",
    "savefig.facecolor": "white",
}
#: The average width of a character in units of the font size (DejaVu Sans, with a margin), for wrapping titles.
_CHAR_WIDTH = 0.56

_F = TypeVar("_F", bound=Callable)


def styled(fn: _F) -> _F:
    """Decorator: build the figure under :data:`STYLE` (fonts, grid, colours are read when artists are made)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def series_style(k: int) -> dict:
    """``{"color", "linestyle"}`` of the k-th series: :data:`PALETTE` in order, then the next line style."""
    return {"color": PALETTE[k % len(PALETTE)], "linestyle": LINESTYLES[(k // len(PALETTE)) % len(LINESTYLES)]}


def fit_title(text: str, width_in: float, fontsize: float) -> str:
    """``text`` with each line wrapped to ``width_in`` inches at ``fontsize`` points (titles never run off)."""
    chars = max(12, int(width_in * 72.0 / (_CHAR_WIDTH * fontsize)))
    return "\n".join(textwrap.fill(line, chars) if len(line) > chars else line for line in text.split("\n"))


def set_title(fig: Figure, text: str, fontsize: float | None = None):
    """The figure's title, wrapped to the figure's width."""
    size = float(fontsize if fontsize is not None else matplotlib.rcParams["figure.titlesize"])
    return fig.suptitle(fit_title(text, 0.96 * fig.get_figwidth(), size), fontsize=size)


def figure_legend(fig: Figure, handles, labels, *, ncol: int | None = None, title: str | None = None,
                  loc: Literal["outside lower center", "outside right upper"] = "outside lower center"):
    """One legend for the whole figure, outside every axes (below by default, so it never covers data); ``None``
    when there is nothing to show."""
    pairs: list[tuple] = []
    for h, lab in zip(handles, labels):
        if lab and not lab.startswith("_") and lab not in [p[1] for p in pairs]:
            pairs.append((h, lab))
    if not pairs:
        return None
    if ncol is None:
        longest = max(len(lab) for _, lab in pairs)
        per_row = max(1, int(fig.get_figwidth() * 72.0 / (_CHAR_WIDTH * 8.0 * (longest + 6))))
        ncol = min(len(pairs), per_row)
    return fig.legend([h for h, _ in pairs], [lab for _, lab in pairs], loc=loc, ncol=ncol, title=title)


def halo_width(k: int, first: float = 2.4) -> float:
    """The line width of the k-th of several series: each a little thinner than the one before, so that a series
    drawn over an equal one leaves the earlier one visible as a rim (equal curves never hide each other)."""
    return max(0.9, first - 0.35 * k)


def coincident(series: Sequence[tuple[str, np.ndarray]]) -> list[list[str]]:
    """Groups (of two or more) of series that are equal at every point: lines a reader cannot tell apart, to be named
    in the panel (``conventional = case 1``)."""
    groups: list[tuple[np.ndarray, list[str]]] = []
    for name, y in series:
        y = np.asarray(y, dtype=float)
        for ref, names in groups:
            both = np.abs(np.concatenate([ref, y]))
            scale = max(float(np.max(both[np.isfinite(both)], initial=0.0)), 1e-300)  # an inf is no scale
            if ref.shape == y.shape and np.allclose(ref, y, rtol=1e-7, atol=1e-10 * scale, equal_nan=True):
                names.append(name)
                break
        else:
            groups.append((y, [name]))
    return [names for _, names in groups if len(names) > 1]


def coincident_note(series: Sequence[tuple[str, np.ndarray]]) -> str:
    """``"on top of each other: a = b"`` for the coincident series of a panel, or ``""``."""
    groups = coincident(series)
    return ("on top of each other: " + "; ".join(" = ".join(g) for g in groups)) if groups else ""


def set_log_scale(ax, axis: str = "y") -> None:
    """A log scale whose ticks read as plain numbers (0.5, 1, 2, 5, 10, ...), never overlapping minor labels such as
    ``2x10^0 3x10^0``."""
    from matplotlib.ticker import LogLocator, NullFormatter, StrMethodFormatter

    target = ax.yaxis if axis == "y" else ax.xaxis
    (ax.set_yscale if axis == "y" else ax.set_xscale)("log")
    target.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    target.set_major_formatter(StrMethodFormatter("{x:g}"))
    target.set_minor_formatter(NullFormatter())


def index_label(measure: str, index: str, task_dim: int = 2, *, prefix: str = "") -> str:
    """An axis or colour-bar label of an index with its unit: ``$w_v$ [N$^{2}$]``, ``$w_r$ [-]``."""
    return f"{prefix}${index}$ {bracket(index_unit(measure, index, task_dim))}"


def output_label(measure: str, axis: str, task_dim: int = 2) -> str:
    """An axis label of a measure's output along one task axis: ``tip force x [N]``."""
    return f"{OUTPUT_QUANTITIES[measure][0]}, {axis} {bracket(output_unit(measure, task_dim))}"


#: Quantity and unit (mathtext) of each measure's output on a planar task (torques in N m, lengths in m).
OUTPUT_UNITS = {m: (OUTPUT_QUANTITIES[m][0], unit_tex(output_unit(m, 2))) for m in TORQUE_MEASURES}
#: Units (mathtext) of the indices of each measure on a planar task (w_v is an area).
INDEX_UNITS = {m: {w: unit_tex(index_unit(m, w, 2)) for w in CAPABILITY_INDICES} for m in TORQUE_MEASURES}
_INDEX_NAMES = {
    "w_v": "$w_v$: ellipse area / $\\pi$ (eq. 19)",
    "w_m": "$w_m$: shortest semi-axis (eq. 20)",
    "w_r": "$w_r$: shortest / longest semi-axis (eq. 21)",
}
_PLURAL = {"MFE": "tip forces", "DME": "tip accelerations", "IME": "forces on the payload"}
_MEASURE_NAMES = {
    "MFE": "manipulating-force ellipsoid (MFE)",
    "DME": "dynamic manipulability ellipsoid (DME)",
    "IME": "impedance matching ellipsoid (IME)",
}


@dataclass(frozen=True)
class Case:
    """One actuation design to draw: a label for legends, the actuation and its compensation factor ``c_comp``."""

    label: str
    actuation: Actuation
    c_comp: float | str = 1.0  # a number, or the policy "inscribed" or "mvie"
    color: str = "C0"


def _c_comp_text(c_comp: float | str) -> str:
    return c_comp if isinstance(c_comp, str) else f"{c_comp:.4g}"


def paper_cases() -> list[Case]:
    """The paper's three arms at equal total output: conventional (c_comp = 1), case 1 and case 2 (sqrt 2)."""
    return [
        Case("conventional, L = diag(1, 1)", conventional(), 1.0, "0.25"),
        Case("case 1, L_act = diag(2/3, 2/3, 2/3)", case1(), PAPER_C_COMP, "C0"),
        Case("case 2, L_act = diag(1/2, 1/2, 1)", case2(), PAPER_C_COMP, "C3"),
    ]


def _payload(measure: str, payload_mass: float | None) -> float | None:
    return payload_mass if measure == "IME" else None


def _output_region(arm: Arm, actuation: Actuation, q, measure: str, payload_mass: float | None) -> np.ndarray:
    r"""Vertices (V, 2), counter-clockwise, of the exact set of outputs the actuators can produce at one posture
    (:func:`_exact_set`)."""
    return _exact_set(arm, actuation, q, measure, payload_mass).vertices


def _exact_set(arm: Arm, actuation: Actuation, q, measure: str, payload_mass: float | None) -> Polytope:
    r"""The exact set of outputs the actuators can produce at one posture of a planar task.

    The exact capability polytope of :func:`manipulability.polytopes.capability_polytope`:
    :math:`\{F : J^T F = A u - G\}` (MFE, square or redundant arms), :math:`\{G_y A u + b\}` (DME, IME; see
    :func:`~manipulability.ellipsoids.output_maps`), :math:`u_{lo} \le u \le u_{hi}`.
    """
    Q, _ = as_postures(q, arm.n_joints)
    if Q.shape[0] != 1:
        raise ShapeError(f"the output region is drawn at one posture, got {Q.shape[0]}")
    if arm.task_dim != 2:
        raise ShapeError(f"the output region is drawn for a planar task (2 rows), got task_dim={arm.task_dim}")
    polytope = capability_polytope(arm, actuation, Q[0], measure=measure, payload_mass=payload_mass)
    assert isinstance(polytope, Polytope)  # one posture
    return polytope


def _ellipse(arm: Arm, case: Case, q, measure: str, payload_mass: float | None) -> EllipsoidResult:
    return ellipsoid_indices(arm, case.actuation, q, measure=measure, c_comp=case.c_comp,
                             payload_mass=_payload(measure, payload_mass))


def _index_text(res, measure: str, task_dim: int = 2, what: str = "ellipsoid") -> str:
    """``what w_v = ..., w_m = ..., w_r = ...`` of an ellipsoid result or a polytope's indices."""
    u = {w: unit_tex(index_unit(measure, w, task_dim)) for w in CAPABILITY_INDICES}
    return (f"{what} $w_v$ = {res.w_v:.3g} {u['w_v']}, $w_m$ = {res.w_m:.3g} {u['w_m']}, "
            f"$w_r$ = {res.w_r:.3g}")


def _why_empty(error: Exception) -> str:
    """Why a capability set is empty, in a few words (the full message is in the study's notes)."""
    text = str(error)
    if "gravity" in text:
        return "the actuators cannot hold the arm against gravity"
    if "cannot hold" in text:
        return "the actuators cannot hold a joint direction"
    return text.split(":")[0][:80]


def _draw_region_panel(ax, lax, arm: Arm, case: Case, q, measure: str, payload_mass,
                       unextended: Sequence[Case] = (), width_in: float = 5.6, required=None):
    """Draw one panel of Figs. 3-5; returns all drawn points (for common axis limits). ``required``: the vertices
    (V, 2) of a required set the design was sized for at this posture, or a list of such sets (each drawn dashed,
    a convex polygon), or ``None``.

    Where the design has no such set at this posture (a redundant arm whose actuators cannot hold it against gravity:
    the static force set is empty) the panel says so instead of failing the figure.
    """
    qty = OUTPUT_QUANTITIES[measure][0]
    pts = []
    missing: list[str] = []
    try:
        exact: Polytope | None = _exact_set(arm, case.actuation, q, measure, _payload(measure, payload_mass))
    except ValueDomainError as err:  # the set is empty: the actuators cannot hold the arm at this posture
        exact = None
        missing.append(f"no exact set ({_why_empty(err)})")
    region = None if exact is None else exact.vertices
    if exact is not None:
        ax.add_patch(Polygon(exact.vertices, closed=True, facecolor="0.85", edgecolor="0.3", lw=1.2,
                             label=f"exact region: every {qty} within the actuator limits"))
        ax.plot(*exact.operating_point, "x", color="k", ms=7, mew=1.6, ls="none",
                label="operating point (the exact set's $w_m$ is measured from it)")
        pts.append(exact.vertices)
    try:
        res: EllipsoidResult | None = _ellipse(arm, case, q, measure, payload_mass)
    except ValueDomainError as err:  # as the exact set: the ellipsoid's torques cannot hold the arm
        res = None
        held = exact is not None and exact.indices().w_m > 0  # the exact set holds the operating point
        missing.append("no ellipse (its pseudo-inverse torques cannot hold the arm; the exact set can)"
                       if held and "gravity" in str(err) else f"no ellipse ({_why_empty(err)})")
    if res is not None:
        b = res.boundary(400)
        ax.plot(b[:, 0], b[:, 1], color=case.color, lw=2.2,
                label=f"extended {measure} (c_comp = {_c_comp_text(case.c_comp)})")
        for i, (style, name) in enumerate(((":", "shortest"), ("--", "longest"))):
            tip = res.center + res.semi_axes[i] * res.axes[:, i]
            ax.plot([res.center[0], tip[0]], [res.center[1], tip[1]], linestyle=style, color=case.color, lw=1.2,
                    label=f"{name} semi-axis")
        ax.plot(*res.center, "+", color="k", ms=8, ls="none", label="ellipse centre")
        pts.append(b)
    for extra, dash in zip(unextended, ("-.", (0, (5, 1, 1, 1)))):
        try:
            e = _ellipse(arm, extra, q, measure, payload_mass).boundary(400)
        except ValueDomainError:
            missing.append(f"no {extra.label.split(',')[0]} ellipse")
            continue
        ax.plot(e[:, 0], e[:, 1], linestyle=dash, color=extra.color, lw=1.6, label=extra.label)
        pts.append(e)
    sets = [] if required is None else [required] if np.ndim(required) == 2 else list(required)
    for k, V in enumerate(np.asarray(v, dtype=float) for v in sets):  # each required set's hull, dashed
        order = np.argsort(np.arctan2(*(V - V.mean(axis=0)).T[::-1]))  # a convex set's vertices around its centre
        ax.add_patch(Polygon(V[order], closed=True, fill=False, edgecolor="C3", ls="--", lw=1.6,
                             label=f"required set (every {qty} the sizing requires here)" if k == 0 else None))
        pts.append(V)
    if region is None and res is None:
        ax.text(0.5, 0.5, f"no {qty} set at this posture", transform=ax.transAxes, ha="center", va="center")
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(output_label(measure, "x", arm.task_dim))
    ax.set_ylabel(output_label(measure, "y", arm.task_dim))
    head = case.label
    if exact is not None:  # the exact set's first: it is what the actuators can do, and may rank designs otherwise
        head += "\n" + _index_text(exact.indices(), measure, arm.task_dim, "exact")
    if res is not None:
        head += "\n" + _index_text(res, measure, arm.task_dim)
    if missing:
        head += "\n" + "; ".join(dict.fromkeys(missing))
    ax.set_title(fit_title(head, width_in, 9.0), fontsize=9.0)
    lax.axis("off")
    handles, labels = ax.get_legend_handles_labels()
    if labels:
        lax.legend(handles, labels, loc="upper center")
    return np.vstack(pts) if pts else np.zeros((0, 2))


#: Panels side by side at most in :func:`fig_output_regions`; more cases continue on the next row.
MAX_REGION_COLUMNS = 4


@styled
def fig_output_regions(
    arm: Arm,
    cases: Sequence[Case],
    q,
    *,
    measure: str,
    payload_mass: float | None = None,
    unextended: Sequence[Case] = (),
    title: str | None = None,
    required: Sequence = (),
) -> Figure:
    r"""Figs. 3-5: the extended ellipsoid of each case over its exact output region, side by side.

    .. math::
        \text{region} = \{\,y(\tau) : \tau = A u,\ u_{lo} \le u \le u_{hi}\,\},\qquad
        \text{ellipsoid (eqs. 15-17)} = \{\,y : (y - c)^T Q^T E\, Q\, (y - c) \le 1\,\}.

    For a redundant arm (more joints than the 2 task rows) the MFE region is the static preimage
    :math:`\{F : J^T F = A u - g\}` (a polygon, a section of the torque zonotope) and the DME / IME regions are
    images of the torque zonotope (:func:`~manipulability.polytopes.capability_polytope`); the ellipses are those of
    :func:`~manipulability.ellipsoids.ellipsoid_indices`.

    Parameters
    ----------
    arm : an arm with a planar task (2 rows) and any number of joints.
    cases : one panel per case.
    q : (n,) the posture [rad].
    measure : "MFE", "DME" or "IME".
    payload_mass : payload [kg] for the IME.
    unextended : optional cases (conventional actuations) whose classical ellipsoids are drawn on the last panel,
        e.g. the inner and outer MFE of Fig. 3.
    title : the figure's title (default: what is drawn, the measure and the posture).
    required : per case, the vertices (V, 2) of a set it was sized to contain at this posture, or a list of such
        sets (each drawn dashed over its exact region), or ``None``; shorter than ``cases``: none for the rest.
    """
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    if not isinstance(measure, str) or measure not in OUTPUT_UNITS:
        raise ValueDomainError(f"measure must be one of {list(OUTPUT_UNITS)}, got {short_repr(measure)}")
    q = real_array(q, "q")
    if q.shape != (arm.n_joints,):
        raise ShapeError(f"q must be one posture of {arm.n_joints} joint angles [rad], got shape {q.shape}")
    if arm.task_dim != 2:
        raise ShapeError(f"the output region is drawn for a planar task (2 rows), got task_dim={arm.task_dim}")
    if measure == "IME":
        check_payload(measure, payload_mass)
    cases = _cases(cases)
    width = 5.6
    cols = min(len(cases), MAX_REGION_COLUMNS)  # more cases wrap into rows: a figure stays readable on a page
    rows = -(-len(cases) // cols)
    fig = Figure(figsize=(width * max(cols, 1.6), 7.6 * rows), layout="constrained")
    grid = fig.subplots(2 * rows, cols, squeeze=False, gridspec_kw={"height_ratios": [5.0, 1.3] * rows})
    axes = [grid[2 * (j // cols), j % cols] for j in range(len(cases))]
    for j in range(len(cases), rows * cols):  # the last row's empty places
        grid[2 * (j // cols), j % cols].set_visible(False)
        grid[2 * (j // cols) + 1, j % cols].set_visible(False)
    drawn = [_draw_region_panel(ax, grid[2 * (j // cols) + 1, j % cols], arm, case, q, measure, payload_mass,
                                unextended if j == len(cases) - 1 else (), width,
                                required[j] if j < len(required) else None)
             for j, (ax, case) in enumerate(zip(axes, cases))]
    allpts = np.vstack(drawn)  # one scale for every panel, so the cases compare at a glance
    if allpts.size:
        lo, hi = allpts.min(axis=0), allpts.max(axis=0)
        half = max(0.54 * float((hi - lo).max()), 1e-9)
        mid = 0.5 * (lo + hi)
        for ax in axes:
            ax.set_xlim(mid[0] - half, mid[0] + half)
            ax.set_ylim(mid[1] - half, mid[1] + half)
    deg = np.rad2deg(np.asarray(q, dtype=float))
    posture = ", ".join(f"{d:.0f}" for d in deg)
    extra = f", payload {payload_mass:g} kg" if measure == "IME" else ""
    joints = "" if arm.n_joints == 2 else f"; {arm.n_joints} joints on a planar task (redundant)"
    set_title(fig, title or (f"Extended {_MEASURE_NAMES[measure]} over the exact region of {_PLURAL[measure]}\n"
                             f"posture theta = ({posture}) deg{extra}{joints}; the same axis scale in every panel"))
    return fig


def _cases(cases) -> list[Case]:
    """The cases of a figure: a non-empty sequence of :class:`Case` (at most 12 panels)."""
    if isinstance(cases, Case):
        cases = [cases]
    out = list(check_instance(cases, collections.abc.Sequence, "cases", "a sequence of Case"))
    if not 1 <= len(out) <= 12 or not all(isinstance(c, Case) for c in out):
        raise ArgumentTypeError(f"cases must be 1 to 12 Case objects, got {short_repr(out)}")
    return out


def _arm_points(lengths: np.ndarray, q: np.ndarray) -> np.ndarray:
    phi = np.cumsum(q)
    steps = np.stack([lengths * np.cos(phi), lengths * np.sin(phi)], axis=1)
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


@styled
def fig_shapes_along_arm(
    arm: Arm,
    cases: Sequence[Case],
    *,
    theta2_deg: Sequence[float] = (120.0, 90.0, 60.0, 30.0),
    theta1_deg: float = 30.0,
    measures: Sequence[str] = TORQUE_MEASURES,
    payload_mass: float = 0.5,
    size: float | None = None,
) -> Figure:
    r"""Fig. 6: the ellipse of each measure drawn at the tip of the arm for several elbow angles.

    One row per measure, one column per case. Ellipses are scaled by one factor per row (printed in the row's
    titles) so that the largest semi-axis in the row is ``size`` metres (default 0.15 of the arm's reach, 0.3 m for
    the paper's arm); shapes and sizes are comparable along a row, and the arm is drawn to scale in metres.

    .. math::
        \{\,x_{tip}(\theta) + s\,(y - c) : (y - c)^T Q^T E\, Q\, (y - c) \le 1\,\}.
    """
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    lengths = getattr(arm, "lengths", None)
    if lengths is None or arm.n_joints != 2:
        raise ShapeError("fig_shapes_along_arm draws a 2-link planar arm (PlanarArm with 2 links)")
    elbow = np.atleast_1d(real_array(theta2_deg, "theta2_deg"))
    if elbow.ndim != 1 or not 1 <= elbow.size <= 12 or np.any(np.abs(elbow) > 360):
        raise ShapeError(f"theta2_deg must be 1 to 12 elbow angles within [-360, 360] deg, got "
                         f"{short_repr(theta2_deg)}")
    theta2_deg = elbow.tolist()
    theta1_deg = real_scalar(theta1_deg, "theta1_deg", what="a shoulder angle [deg]")
    if abs(theta1_deg) > 360:
        raise ValueDomainError(f"theta1_deg must be a shoulder angle within [-360, 360] deg, got {theta1_deg:g}")
    if size is not None:
        size = positive_in_range(size, "size", "a positive ellipse size [m]", (1e-6, 1e3), " m")
    payload_mass = positive_in_range(payload_mass, "payload_mass", "a payload mass [kg]", PAYLOAD_RANGE, " kg")
    if (isinstance(measures, str) or not isinstance(measures, (list, tuple)) or not measures
            or not all(isinstance(m, str) and m in OUTPUT_UNITS for m in measures)):
        raise ValueDomainError(f"measures must be a non-empty sequence of {list(OUTPUT_UNITS)}, got "
                               f"{short_repr(measures)}")
    cases = _cases(cases)
    lengths = np.asarray(lengths, dtype=float)
    size = 0.15 * float(np.sum(lengths)) if size is None else size
    q = np.column_stack([np.full(len(theta2_deg), np.deg2rad(theta1_deg)), np.deg2rad(theta2_deg)])
    fig = Figure(figsize=(4.6 * len(cases), 4.4 * len(measures) + 1.2), layout="constrained")
    axes = fig.subplots(len(measures), len(cases), squeeze=False)
    shades = PALETTE[1:]
    drawn = []
    for r, measure in enumerate(measures):
        results = [_ellipse(arm, case, q, measure, payload_mass) for case in cases]
        biggest = max(float(np.max(res.semi_axes)) for res in results)
        scale = size / biggest
        unit = unit_tex(output_unit(measure, arm.task_dim))
        for c, (case, res) in enumerate(zip(cases, results)):
            ax = axes[r, c]
            for i in range(len(q)):
                pts = _arm_points(lengths, q[i])
                ax.plot(pts[:, 0], pts[:, 1], "-o", color="0.55", lw=2.0, ms=3.5, zorder=1)
                e = res.at(i)
                b = (e.boundary(200) - e.center) * scale + pts[-1]
                color = shades[i % len(shades)]
                ax.fill(b[:, 0], b[:, 1], color=color, alpha=0.35, zorder=2)
                ax.plot(b[:, 0], b[:, 1], color=color, lw=1.6, zorder=3,
                        label=f"$\\theta_2$ = {theta2_deg[i]:g} deg")
                drawn += [pts, b]
            ax.plot([0], [0], "ks", ms=6, label="arm base")
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlabel(f"x {bracket(LENGTH_UNIT)}")
            ax.set_ylabel(f"y {bracket(LENGTH_UNIT)}")
            ax.set_title(fit_title(f"{measure} ({OUTPUT_QUANTITIES[measure][0]}): {case.label}\n"
                                   f"ellipse scale: 1 {unit} = {scale:.3g} m", 4.4, 9.5), fontsize=9.5)
    allpts = np.vstack(drawn)
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    pad = 0.06 * float((hi - lo).max())
    for ax in axes.ravel():
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure_legend(fig, handles, labels)
    payload = f" (IME payload {payload_mass:g} kg)" if "IME" in measures else ""
    set_title(fig, f"Ellipse shapes at the tip of the arm, theta1 = {theta1_deg:g} deg{payload}; ellipses drawn to a "
                   "common scale per row")
    return fig


@styled
def fig_indices_vs_theta2(
    arm: Arm,
    cases: Sequence[Case],
    *,
    measure: str,
    q=None,
    payload_mass: float | None = None,
) -> Figure:
    r"""Figs. 7-9: :math:`w_v, w_m, w_r` (eqs. 19-21) of one measure against the elbow angle, one line per case.

    .. math::
        w_v = \prod_i \sigma_i^{-1},\quad w_m = \sigma_1^{-1},\quad w_r = \sigma_M/\sigma_1,\qquad
        \sigma_i = \sigma_i(c_{comp}^{-1} L_{act}^{-1} A^{+} Q(\theta)).

    ``q`` (N, 2) defaults to the paper's sweep (theta1 = 30 deg, theta2 over (0, 180) deg).
    """
    check_instance(arm, Arm, "arm", "an Arm (PlanarArm, PinocchioArm, ...)")
    if not isinstance(measure, str) or measure not in OUTPUT_UNITS:
        raise ValueDomainError(f"measure must be one of {list(OUTPUT_UNITS)}, got {short_repr(measure)}")
    if q is None:
        q = paper_sweep()
    cases = _cases(cases)
    Q, _ = as_postures(q, arm.n_joints)
    t2 = np.rad2deg(Q[:, 1])
    results = [_ellipse(arm, case, Q, measure, payload_mass) for case in cases]
    fig = Figure(figsize=(15.5, 5.2), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, w in zip(axes, CAPABILITY_INDICES):
        for k, (case, res) in enumerate(zip(cases, results)):
            ax.plot(t2, getattr(res, w), color=case.color, lw=halo_width(k), label=case.label)
        ax.set_xlabel(f"elbow angle $\\theta_2$ {bracket(ANGLE_UNIT)}")
        ax.set_ylabel(index_label(measure, w, arm.task_dim))
        ax.set_xlim(0, 180)
        ax.set_xticks(np.arange(0, 181, 30))
        head = _INDEX_NAMES[w]
        if w == "w_v":  # the area vanishes or diverges at the singular postures theta2 = 0, 180 deg
            set_log_scale(ax)
            head += ", log scale"
        else:
            ax.set_ylim(bottom=0)
        note = coincident_note([(case.label.split(" (")[0].split(", ")[0], getattr(res, w))
                                for case, res in zip(cases, results)])
        ax.set_title(fit_title(head + (f"\n{note}" if note else ""), 15.5 / 3, 10), fontsize=10)
    figure_legend(fig, *axes[0].get_legend_handles_labels())
    theta1 = np.rad2deg(Q[0, 0])
    extra = f", payload {payload_mass:g} kg" if measure == "IME" else ""
    totals = {round(case.actuation.total_output, 9) for case in cases}
    budget = f" (equal total actuator output {totals.pop():g} N m)" if len(totals) == 1 else ""
    set_title(fig, f"Indices of the {_MEASURE_NAMES[measure]} against the elbow angle, theta1 = {theta1:.0f} deg"
                   f"{extra}{budget}")
    return fig


def figure_bytes(fig: Figure, formats: Sequence[str], dpi: float, metadata: dict | None = None) -> dict[str, bytes]:
    """``{format: bytes}`` of ``fig`` in each of ``formats``, laid out once.

    ``savefig`` lays a figure out (constrained layout, a full draw without rendering) before each format it writes;
    here the first format lays it out and the others reuse that layout, which saves about a third of the time of
    a PNG-and-SVG pair. ``metadata`` maps a format to its ``savefig`` metadata.
    """
    engine = fig.get_layout_engine()
    out = {}
    # set_layout_engine(None) follows these rc parameters: with both off it removes the engine
    with matplotlib.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        try:
            for fmt in formats:
                buf = io.BytesIO()
                fig.savefig(buf, format=fmt, dpi=dpi, metadata=(metadata or {}).get(fmt))
                out[fmt] = buf.getvalue()
                fig.set_layout_engine(None)  # laid out: the next formats draw with the same positions
        finally:
            fig.set_layout_engine(engine)
    return out


def save_figure(fig: Figure, out_dir, stem: str, formats: Sequence[str] = ("png", "svg"), dpi: int = 130) -> list[Path]:
    """Write ``fig`` as ``out_dir/stem.<fmt>`` for each format (laid out once: :func:`figure_bytes`); returns the
    paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt, data in figure_bytes(fig, formats, dpi).items():
        p = out / f"{stem}.{fmt}"
        p.write_bytes(data)
        paths.append(p)
        log.info("wrote %s", p)
    return paths


def paper_figures(out_dir) -> list[Path]:
    """Figs. 3-9 of the paper for its arm (Table 1) and its three actuations, as PNG and SVG in ``out_dir``."""
    arm = paper_arm()
    conv, c1, c2 = paper_cases()
    half = c2.actuation.half_range  # tau1, tau2, tau3 of case 2
    inner = Case(f"unextended MFE without the bi-articular actuator, L = diag({half[0]:g}, {half[1]:g})",
                 Actuation.conventional(half[:2]), 1.0, "C2")
    outer = Case(f"unextended MFE, bi-articular torque added to each joint, L = diag({half[0] + half[2]:g}, "
                 f"{half[1] + half[2]:g})", Actuation.conventional(half[:2] + half[2]), 1.0, "C1")
    paths: list[Path] = []
    figs = {
        "fig3_mfe_force_region": fig_output_regions(arm, [conv, c2], PAPER_POSTURE, measure="MFE",
                                                    unextended=[inner, outer]),
        "fig4_dme_acceleration_region": fig_output_regions(arm, [conv, c2], PAPER_POSTURE, measure="DME"),
        "fig5_ime_payload_force_region": fig_output_regions(arm, [conv, c2], PAPER_POSTURE, measure="IME",
                                                            payload_mass=PAPER_PAYLOAD_MASS),
        "fig6_shapes_along_arm": fig_shapes_along_arm(arm, [conv, c1, c2], payload_mass=PAPER_PAYLOAD_MASS),
        "fig7_mfe_indices": fig_indices_vs_theta2(arm, [conv, c1, c2], measure="MFE"),
        "fig8_dme_indices": fig_indices_vs_theta2(arm, [conv, c1, c2], measure="DME"),
        "fig9_ime_indices": fig_indices_vs_theta2(arm, [conv, c1, c2], measure="IME",
                                                  payload_mass=PAPER_PAYLOAD_MASS),
    }
    for stem, fig in figs.items():
        paths += save_figure(fig, out_dir, stem)
    return paths


def main(argv=None) -> int:
    """``python -m manipulability.paper --out results/paper``: the paper's indices as a table, and Figs. 3-9."""
    parser = argparse.ArgumentParser(
        prog="python -m manipulability.paper",
        description="Reproduce the case study of Yoshida, Hata, Oh, Hori: extended MFE/DME/IME indices of the "
        "conventional arm and of the bi-articular cases 1 and 2, and the paper's Figs. 3-9.",
    )
    parser.add_argument("--out", default="results/paper", help="folder for the figures (default: results/paper)")
    parser.add_argument("--no-figures", action="store_true", help="print the table only")
    args = parser.parse_args(argv)

    deg = np.rad2deg(PAPER_POSTURE)
    print(f"Extended manipulability indices at theta = ({deg[0]:.0f}, {deg[1]:.0f}) deg "
          f"(arm of Table 1, horizontal plane, c_comp = sqrt(2) for cases 1 and 2, "
          f"IME payload {PAPER_PAYLOAD_MASS} kg)")
    print("units: w_v in N^2 (MFE, IME) or (m/s^2)^2 (DME), w_m in N or m/s^2, w_r dimensionless; "
          "x = ratio to the conventional arm")
    header = f"{'measure':<8}{'arm':<14}{'w_v':>10}{'':>9}{'w_m':>10}{'':>9}{'w_r':>10}{'':>9}"
    print(header)
    print("-" * len(header))
    for row in indices_table():
        cells = "".join(f"{row[w]:>10.4f}{'(' + format(row['ratio_' + w], '.3f') + 'x)':>9}"
                        for w in CAPABILITY_INDICES)
        print(f"{row['measure']:<8}{row['arm']:<14}{cells}")
    if not args.no_figures:
        matplotlib.use("Agg")
        out = Path(args.out)
        paths = paper_figures(out)
        print(f"\nwrote {len(paths)} figure files (Figs. 3-9, PNG and SVG) to {out.resolve()}:")
        for p in paths:
            print(f"  {p}")
    return 0
