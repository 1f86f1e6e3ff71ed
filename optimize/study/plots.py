r"""Figures of a study that the paper does not have: indices over any posture set, optimal splits, Pareto fronts.

The paper's own figures (Figs. 3-9) come from :mod:`manipulability.figures`; these complete them for arms and
problems beyond the paper, in the same style (:data:`manipulability.figures.STYLE`: units on every axis from
:mod:`manipulability.vocabulary`, legends outside the data, titles wrapped to the figure, distinct colours and line
styles). How a posture set is drawn follows what varies in it:

* :func:`fig_indices_over_postures`: one swept joint, the indices against its angle [deg];
* :func:`fig_indices_heatmap`: a grid over two joints, one heatmap per design and index over the two angles;
* :func:`fig_indices_workspace`: any other set (random, listed, inverse-kinematics task points, several sets), the
  indices as colours at the tip positions in the workspace, the arm's base marked.

All use :class:`matplotlib.figure.Figure` directly (no pyplot state), so they are safe in worker processes and
threads.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from typing import Callable, Hashable, Mapping, NamedTuple, Sequence

import matplotlib
import numpy as np
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter, StrMethodFormatter
from matplotlib.transforms import blended_transform_factory

from manipulability.figures import (
    PALETTE,
    STYLE,
    coincident_note,
    figure_legend,
    fit_title,
    halo_width,
    index_label,
    series_style,
    set_log_scale,
    set_title,
    styled,
)
from manipulability.vocabulary import CAPABILITY_INDICES, LIMIT_UNIT

from .recommend import unit_totals

__all__ = ["fig_indices_over_postures", "fig_indices_heatmap", "fig_indices_workspace", "fig_split", "fig_pareto",
           "ParetoTable", "ActuatorTrace", "BindingPanel", "fig_sizing_torques", "fig_torque_speed",
           "fig_binding_workspace", "COLORS", "STYLE", "REPRESENTATION_STYLES", "REPRESENTATION_WORDS", "design_style",
           "angle_ticks"]

#: The colours of the designs of a study, in order (the baseline first, dark grey).
COLORS = PALETTE
#: How each representation of a capability set is drawn when several are (solid: the paper's ellipsoid).
REPRESENTATION_STYLES = {"ellipsoid": "-", "polytope": "--", "mvie": ":"}
#: The representations in a reader's words.
REPRESENTATION_WORDS = {"ellipsoid": "ellipsoid", "polytope": "exact set", "mvie": "MVIE"}
_INDEX_TITLES = {
    "w_v": "$w_v$: volume (product of semi-axes, eq. 19)",
    "w_m": "$w_m$: smallest semi-axis (eq. 20)",
    "w_r": "$w_r$: smallest / largest semi-axis (eq. 21)",
}
#: Values at or below this fraction of the largest value of an index are drawn as zero (a flat ellipsoid of a design
#: with a zero-limit actuator has w_v = 1e-19 instead of 0).
_ZERO = 1e-9

#: ``values[(design, representation)] = {"w_v": (N,), "w_m": (N,), "w_r": (N,)}``, designs in drawing order.
IndexValues = Mapping[tuple[str, str], Mapping[str, np.ndarray]]


def design_style(k: int) -> dict:
    """Colour and marker of the k-th design: :data:`COLORS` in order, then the same colours with markers."""
    return {"color": COLORS[k % len(COLORS)], "marker": (None, "o", "s", "^")[(k // len(COLORS)) % 4]}


def _designs_and_reps(values: IndexValues) -> tuple[list[str], list[str]]:
    designs: list[str] = []
    reps: list[str] = []
    for d, r in values:
        if d not in designs:
            designs.append(d)
        if r not in reps:
            reps.append(r)
    return designs, reps


def _finite(v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a[np.isfinite(a)]


def _log_scale(vals: np.ndarray) -> bool:
    """w_v spans more than a factor of 50 over its non-zero values: a log scale shows all of them."""
    vals = vals[np.isfinite(vals)]
    if not vals.size or vals.max() <= 0:
        return False
    pos = vals[vals > _ZERO * vals.max()]
    return bool(pos.size and pos.max() / pos.min() > 50)


def _same(u: Mapping[str, np.ndarray], v: Mapping[str, np.ndarray]) -> bool:
    """Two series of indices that are equal at every posture (they would be drawn on top of each other)."""
    for w in CAPABILITY_INDICES:
        a, b = np.asarray(u[w], dtype=float), np.asarray(v[w], dtype=float)
        both = np.abs(np.concatenate([a, b]))
        scale = max(float(np.max(both[np.isfinite(both)], initial=0.0)), 1e-300)  # an inf is no scale
        if a.shape != b.shape or not np.allclose(a, b, rtol=1e-7, atol=1e-10 * scale, equal_nan=True):
            return False
    return True


def _headline(measure: str, payload_mass: float | None) -> str:
    """The first words of an indices figure's title: ``IME indices of each design (payload 1.5 kg held at the
    tip)``."""
    held = f" (payload {payload_mass:g} kg held at the tip)" if measure == "IME" and payload_mass is not None else ""
    return f"{measure} indices of each design{held}"


def angle_ticks(ax, axis: str = "x") -> None:
    """Ticks of a joint-angle axis [deg] at multiples of 15, 30, 45 or 90 deg (as a reader counts angles)."""
    from matplotlib.ticker import MaxNLocator

    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(MaxNLocator(nbins=7, steps=[1, 1.5, 3, 4.5, 9, 10]))


@styled
def fig_indices_over_postures(x: np.ndarray, xlabel: str, values: IndexValues, *, measure: str, title: str,
                              task_dim: int = 2, labels: Mapping[str, str] | None = None,
                              notes: Sequence[str] = (), payload_mass: float | None = None) -> Figure:
    r"""The indices :math:`w_v, w_m, w_r` (eqs. 19-21) of each design against one swept joint angle.

    One colour per design (:func:`design_style`), one line style per representation
    (:data:`REPRESENTATION_STYLES`), one legend below the panels. Series equal at every posture are drawn once and
    named together in the legend (``six_muscles = optimum: ...``), so no line hides another.

    Parameters
    ----------
    x : (N,) the swept joint angle of each posture [deg].
    xlabel : its axis label, with its unit.
    values : ``{(design, representation): {"w_v": (N,), ...}}``.
    measure, task_dim : the measure and the task's rows (for the units).
    title : the figure's title.
    labels : optional legend text per design.
    notes : lines added under the title (e.g. what could not be drawn).
    payload_mass : the IME's held payload [kg], given in the title.
    """
    designs, reps = _designs_and_reps(values)
    groups: list[list[tuple[str, str]]] = []
    for key, v in values.items():
        twin = next((g for g in groups if _same(values[g[0]], v)), None)
        if twin is None:
            groups.append([key])
        else:
            twin.append(key)

    def name(key: tuple[str, str], rep: bool = True) -> str:
        d, r = key
        text = (labels or {}).get(d, d)
        return text if len(reps) == 1 or not rep else f"{text}, as the {REPRESENTATION_WORDS.get(r, r)}"

    def group_name(group: list[tuple[str, str]]) -> str:
        kinds = {r for _, r in group}
        if len(kinds) == 1 and len(reps) > 1:  # one representation: say it once
            r = group[0][1]
            return " = ".join(name(g, rep=False) for g in group) + f" (as the {REPRESENTATION_WORDS.get(r, r)})"
        return " = ".join(name(g) for g in group)

    fig = Figure(figsize=(15.5, 5.0 + 0.22 * len(groups)), layout="constrained")
    axes = fig.subplots(1, 3)
    x = np.asarray(x, dtype=float)
    order = np.argsort(x, kind="stable")
    handles, texts = [], []
    for ax, w in zip(axes, CAPABILITY_INDICES):
        allv = np.concatenate([_finite(v[w]) for v in values.values()] or [np.zeros(0)])
        log = w == "w_v" and _log_scale(allv)
        top = float(allv.max()) if allv.size else 1.0
        hidden = []
        for k, group in enumerate(groups):
            d, r = group[0]
            y = np.asarray(values[group[0]][w], dtype=float)[order]
            st = design_style(designs.index(d))
            if log:
                flat = y <= _ZERO * top
                if np.any(flat):
                    hidden.append(name(group[0]))
                y = np.where(flat, np.nan, y)
            (line,) = ax.plot(x[order], y, color=st["color"], ls=REPRESENTATION_STYLES.get(r, "-"),
                              marker=st["marker"] or ("o" if len(x) <= 12 else None), ms=4,
                              lw=halo_width(k, 2.6))
            if ax is axes[0]:
                handles.append(line)
                texts.append(group_name(group))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(index_label(measure, w, task_dim))
        angle_ticks(ax)
        head = _INDEX_TITLES[w] + (", log scale" if log else "")
        note = coincident_note([(" = ".join(g[0] if len(reps) == 1 else f"{g[0]} ({g[1]})" for g in group),
                                 values[group[0]][w]) for group in groups])
        if note:
            head += "\n" + note
        if hidden:
            head += "\nnot drawn where 0 (log scale): " + ", ".join(hidden)
        ax.set_title(fit_title(head, 15.5 / 3, 9.5))
        if log:
            set_log_scale(ax)
        else:
            ax.set_ylim(bottom=0)
    figure_legend(fig, handles, texts, ncol=1 if max(map(len, texts), default=0) > 70 else None)
    set_title(fig, "\n".join([f"{_headline(measure, payload_mass)}. {title}", *notes]))
    return fig


# -- indices as colours: over a grid of two joint angles, or at the tip positions ------------------------------------

@dataclass(frozen=True)
class _Row:
    measure: str
    index: str
    representation: str


def _row_norm(arrays: Sequence[np.ndarray], index: str):
    """The shared colour scale of a row of panels: log for a w_v spanning decades, linear from 0 otherwise."""
    allv = np.concatenate([_finite(a) for a in arrays] or [np.zeros(0)])
    if not allv.size:
        return Normalize(0.0, 1.0), False
    top = float(allv.max())
    if index == "w_v" and _log_scale(allv):
        pos = allv[allv > _ZERO * top]
        return LogNorm(float(pos.min()), float(pos.max())), True
    lo = 0.0 if allv.min() >= 0 else float(allv.min())
    return Normalize(lo, top if top > lo else lo + 1.0), False


def _panel_matrix(values: IndexValues, *, measure: str, task_dim: int, title: str, baseline: str | None,
                  draw: Callable, panel: tuple[float, float], labels: Mapping[str, str] | None,
                  notes: Sequence[str], legend: tuple = (), payload_mass: float | None = None) -> Figure:
    """Rows: (representation, index); columns: designs; one colour scale and bar (with units) per row.

    ``draw(ax, v, norm, cmap)`` draws one panel's values ``v`` (N,) and returns the mappable.
    """
    designs, reps = _designs_and_reps(values)
    rows = [_Row(measure, w, r) for r in reps for w in CAPABILITY_INDICES]
    width = panel[0] * len(designs) + 1.6
    fig = Figure(figsize=(max(width, 7.0), panel[1] * len(rows) + 1.4), layout="constrained")
    axes = fig.subplots(len(rows), len(designs), squeeze=False)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.82")
    for i, row in enumerate(rows):
        arrays = [np.asarray(values[(d, row.representation)][row.index], dtype=float)
                  if (d, row.representation) in values else np.full(0, np.nan) for d in designs]
        norm, log = _row_norm(arrays, row.index)
        mappable = None
        base = None
        if baseline is not None and (baseline, row.representation) in values:
            base = np.asarray(values[(baseline, row.representation)][row.index], dtype=float)
        for j, d in enumerate(designs):
            ax = axes[i, j]
            v = arrays[j]
            if not v.size:
                ax.set_axis_off()
                ax.set_title(fit_title(f"{(labels or {}).get(d, d)}\nnot evaluated", panel[0], 8.5), fontsize=8.5)
                continue
            shown = np.where(v <= _ZERO * norm.vmax, np.nan, v) if log else v
            mappable = draw(ax, shown, norm, cmap)
            mean = float(np.nanmean(v)) if np.any(np.isfinite(v)) else float("nan")
            text = f"mean {mean:.3g}"
            if base is not None and d != baseline and np.isfinite(mean) and np.nanmean(base) > 0:
                text += f", {mean / float(np.nanmean(base)):.2f}x {baseline}"
            if log and np.any(v <= _ZERO * norm.vmax):
                text += "; grey: 0"
            head = f"{(labels or {}).get(d, d)}\n{text}" if i == 0 else text  # the design names the column once
            ax.set_title(fit_title(head, panel[0], 8.5), fontsize=8.5)
        if mappable is not None:
            cb = fig.colorbar(mappable, ax=list(axes[i]), shrink=0.9, pad=0.01, aspect=15)
            if log:
                cb.ax.yaxis.set_major_formatter(StrMethodFormatter("{x:g}"))
                cb.ax.yaxis.set_minor_formatter(NullFormatter())
            cb.set_label(fit_title(f"{measure} {index_label(measure, row.index, task_dim)}, "
                                   f"{REPRESENTATION_WORDS.get(row.representation, row.representation)}"
                                   + (", log scale" if log else ""), panel[1] * 0.95, 8.5), fontsize=8.5)
    if legend:
        figure_legend(fig, *legend)
    set_title(fig, "\n".join([f"{_headline(measure, payload_mass)}. {title}", *notes]))
    return fig


def _cells(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct values of one grid coordinate and the edges of the cells around them."""
    c = np.unique(np.round(u, 9))
    if c.size == 1:
        return c, np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return c, np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


@styled
def fig_indices_heatmap(u: np.ndarray, v: np.ndarray, labels_uv: tuple[str, str], values: IndexValues, *,
                        measure: str, title: str, task_dim: int = 2, baseline: str | None = None,
                        labels: Mapping[str, str] | None = None, notes: Sequence[str] = (),
                        payload_mass: float | None = None) -> Figure:
    r"""Heatmaps of :math:`w_v, w_m, w_r` (eqs. 19-21) over a grid of two joint angles: one row per index (and
    representation), one column per design, one colour scale per row with its colour bar in the index's unit.

    Parameters
    ----------
    u, v : (N,) the two joint angles of each posture [deg] (a full or partial grid; missing cells stay blank).
    labels_uv : their axis labels, with units.
    values : ``{(design, representation): {"w_v": (N,), ...}}``.
    baseline : the design each panel's mean is compared with (``1.40x conventional``).
    payload_mass : the IME's held payload [kg], given in the title.
    """
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    cu, eu = _cells(u)
    cv, ev = _cells(v)
    iu = np.searchsorted(cu, np.round(u, 9))
    iv = np.searchsorted(cv, np.round(v, 9))

    def draw(ax, vals, norm, cmap):
        Z = np.full((cv.size, cu.size), np.nan)
        Z[iv, iu] = vals
        m = ax.pcolormesh(eu, ev, np.ma.masked_invalid(Z), norm=norm, cmap=cmap, shading="flat")
        ax.set_xlabel(labels_uv[0])
        ax.set_ylabel(labels_uv[1])
        if cu.size <= 7:
            ax.set_xticks(cu)
        else:
            angle_ticks(ax, "x")
        if cv.size <= 7:
            ax.set_yticks(cv)
        else:
            angle_ticks(ax, "y")
        ax.grid(False)
        return m

    return _panel_matrix(values, measure=measure, task_dim=task_dim, title=title, baseline=baseline, draw=draw,
                         panel=(2.7, 2.4), labels=labels, notes=notes, payload_mass=payload_mass)


@styled
def fig_indices_workspace(tip: np.ndarray, base: np.ndarray, labels_xy: tuple[str, str], values: IndexValues, *,
                          measure: str, title: str, task_dim: int = 2, baseline: str | None = None,
                          labels: Mapping[str, str] | None = None, notes: Sequence[str] = (),
                          payload_mass: float | None = None) -> Figure:
    r"""The indices :math:`w_v, w_m, w_r` (eqs. 19-21) as colours at the tip position of each posture, the arm's
    base marked: one row per index (and representation), one column per design, one colour bar per row in the
    index's unit.

    Parameters
    ----------
    tip : (N, 2) the tip position of each posture in the drawn plane [m].
    base : (2,) the arm's base in that plane [m].
    labels_xy : the axis labels, with units.
    payload_mass : the IME's held payload [kg], given in the title.
    """
    tip = np.asarray(tip, dtype=float)
    base = np.asarray(base, dtype=float)
    pts = np.vstack([tip, base[None]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * max(float((hi - lo).max()), 1e-6)
    size = float(np.clip(2400.0 / max(tip.shape[0], 1), 10.0, 60.0))

    def draw(ax, vals, norm, cmap):
        finite = np.isfinite(vals)
        if np.any(~finite):
            ax.scatter(tip[~finite, 0], tip[~finite, 1], s=size, c="0.82", edgecolors="0.5", linewidths=0.4)
        m = ax.scatter(tip[finite, 0], tip[finite, 1], c=vals[finite], s=size, norm=norm, cmap=cmap,
                       edgecolors="0.2", linewidths=0.3, zorder=3)
        ax.plot(*base, "s", color="k", mfc="none", mew=1.5, ms=8, zorder=4)  # hollow: tips near it stay visible
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(labels_xy[0])
        ax.set_ylabel(labels_xy[1])
        return m

    legend = ([Line2D([], [], color="k", marker="s", mfc="none", mew=1.5, ls="none", ms=8),
               Line2D([], [], color="0.3", marker="o", ls="none", mfc="0.82", ms=6)],
              ["arm base", "tip position of a posture (colour: the index; grey: no value on the scale, 0 on a log "
                           "scale or unbounded at a singular posture)"])
    return _panel_matrix(values, measure=measure, task_dim=task_dim, title=title, baseline=baseline, draw=draw,
                         panel=(2.8, 2.6), labels=labels, notes=notes, legend=legend, payload_mass=payload_mass)


# -- optimal splits ---------------------------------------------------------------------------------------------------

def _wrap(text: str, width: int) -> str:
    return "\n".join(textwrap.fill(line, width) for line in text.split("\n"))


class SplitRow(NamedTuple):
    """One group of bars of :func:`fig_split`: a problem's (or candidate's, or front point's) readable ``label``,
    its actuator ``names`` and ``half_ranges``; a ``note`` printed under the group (the optimal moment arms); the
    budget ``weights`` of its actuators where the shares are of a weighted budget (else None); and each actuator's
    limit to build, ``peaks`` (F_max of a pull-only box), printed under its share: a share can fall while the limit
    grows; ``removed`` marks the actuators the optimiser removed (:func:`~.recommend.removed_mask`), printed as
    "removed" as the report says it, not as the solver's numerical zero."""

    label: str
    names: Sequence[str]
    half_ranges: np.ndarray
    note: str = ""
    weights: Sequence[float] | None = None
    peaks: np.ndarray | None = None
    removed: Sequence[bool] | None = None


@styled
def fig_split(problems: Sequence[tuple], *, title: str, unit: str | Callable[[Sequence[str]], str] = LIMIT_UNIT,
              xlabel: str = "design problem (what the optimiser maximised)") -> Figure:
    """Optimal limits of each problem as shares of its total output: one group of bars per problem, one colour per
    actuator (named in the legend), the total under each group in ``unit`` (or ``unit(actuator names)``, the unit
    of each group's own actuators).

    ``problems`` is a list of :class:`SplitRow` (or tuples of its fields in order, the first three at least).
    """
    rows = [SplitRow(*p) for p in problems]
    notes = [r.note for r in rows]
    weights = [r.weights for r in rows]
    peaks = [None if r.peaks is None else np.asarray(r.peaks, dtype=float) for r in rows]
    gone = [list(r.removed) if r.removed is not None else [False] * len(r.names) for r in rows]
    problems = [(r.label, r.names, np.asarray(r.half_ranges, dtype=float)
                 * (1.0 if r.weights is None else np.asarray(r.weights, dtype=float))) for r in rows]
    names: list[str] = []
    for _, acts, _ in problems:
        for a in acts:
            if a not in names:
                names.append(a)
    per_group = max(1, len(names))
    width_in = max(6.5, 0.34 * len(problems) * per_group + 0.9 * len(problems) + 3.0)
    fig = Figure(figsize=(min(width_in, 22.0), 5.0), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / per_group
    x = np.arange(len(problems))
    tops = []
    def own_unit(a: str) -> str:
        return unit([a]) if callable(unit) else unit

    # the total a share is of: the weighted budget, else the sum of the limits in the actuator's own unit
    totals = [unit_totals(dict(zip(acts, r)), {a: own_unit(a) for a in acts} if w is None else {}, "")
              for (_, acts, r), w in zip(problems, weights)]
    for k, a in enumerate(names):
        shares = []
        for (_, acts, r), t, w in zip(problems, totals, weights):
            total = t[own_unit(a) if w is None else ""] if a in acts else 0.0
            shares.append(100.0 * float(r[list(acts).index(a)]) / total if a in acts and total > 0 else 0.0)
        st = series_style(k + 1)
        bars = ax.bar(x + (k - (per_group - 1) / 2) * width, shares, width, color=st["color"], label=a,
                      hatch=None if k + 1 < len(PALETTE) else "//", edgecolor="white", linewidth=0.5)
        for b, s, (_, acts, _), pk, out in zip(bars, shares, problems, peaks, gone):
            if a in acts:  # a zero share is shown: the optimiser removed that actuator
                i = list(acts).index(a)
                v = float(pk[i]) if pk is not None else 0.0
                text = ("0\nremoved" if out[i] else f"{s:.0f}" if pk is None else
                        f"{s:.0f}\n{v:.0f}" if v >= 100 else f"{s:.0f}\n{v:.3g}")
                ax.annotate(text, (b.get_x() + b.get_width() / 2, b.get_height()), ha="center", va="bottom",
                            fontsize=7, linespacing=1.0)
        tops.extend(shares)
    chars = max(10, int(0.8 * fig.get_figwidth() * 72 / (0.56 * 8.0) / max(len(problems), 1)))
    ticks = [_wrap(f"{label}\n(" + (("half-range total " if len(t) == 1 else "half-range totals ")
                                     + " + ".join(f"{v:.3g} {u}" for u, v in t.items() if u) if w is None else
                                     f"weighted budget {float(np.sum(r)):.3g}")
                   + (f"; {note})" if note else ")"), chars)
             for (label, _, r), note, t, w in zip(problems, notes, totals, weights)]
    ax.set_xticks(x, ticks, fontsize=8)
    ax.set_xlabel(xlabel)
    mixed = any(len(t) > 1 for t, w in zip(totals, weights) if w is None)
    ylabel = ("share of the total in each actuator's unit [%]" if mixed else
              "share of the total output [%]" if all(w is None for w in weights) else
              "share of the total output or budget [%]")
    if any(pk is not None for pk in peaks):
        ylabel += "\n(above each bar: the share, then the limit to build in its unit)"
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, min(112.0, max(10.0, 10.0 * np.ceil(1.22 * max(tops, default=0.0) / 10.0))))
    ax.grid(True, axis="y")
    ax.grid(False, axis="x")
    figure_legend(fig, *ax.get_legend_handles_labels(), title="actuator", loc="outside right upper", ncol=1)
    ax.set_title(fit_title(title, 0.9 * fig.get_figwidth(), 10.0), fontsize=10.0)
    return fig


# -- Pareto fronts ----------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ParetoTable:
    """What to print beside a Pareto front: a header per column (with units) and one row of text per front point."""

    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""


def _table_head(text: str) -> str:
    """A column head on short lines: the name, then its unit (a coefficient's joint and actuator on two lines)."""
    name, _, unit = text.partition(" [")
    name = name.replace(", ", ",\n") if len(name) > 12 else name
    return f"{name}\n[{unit}" if unit else name


@styled
def fig_pareto(points: np.ndarray, labels: tuple[str, str], *, references: Sequence[tuple[str, float, float]] = (),
               title: str, table: ParetoTable | None = None, failed: Sequence[float] = ()) -> Figure:
    """A Pareto front of two objectives (both maximised), with reference designs marked.

    Parameters
    ----------
    points : (P, 2) the objective values of the front's points; they are numbered 1..P along the front.
    labels : the axis labels (objective, with its unit).
    references : ``(name, a, b)`` of each reference design, evaluated on the same objectives.
    title : the figure's title.
    table : the design of each point (limits, moment arms), drawn as a table beside the front.
    failed : bounds on the second objective (the epsilon of the epsilon-constraint method) at which no design was
        found, marked as ticks on the y axis.
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    wide = table is not None and bool(table.rows)
    ncols = len(table.columns) if table is not None else 0
    table_in = max(4.0, 1.05 * ncols + 0.4)  # the table's width [in]: about an inch per column
    fig = Figure(figsize=(7.6 + table_in if wide else 7.6, 5.6), layout="constrained")
    if wide:
        ax, tax = fig.subplots(1, 2, gridspec_kw={"width_ratios": [7.2, table_in]})
    else:
        ax, tax = fig.subplots(), None
    if P.size:
        ax.plot(P[:, 0], P[:, 1], "-o", color=COLORS[1], lw=1.8, ms=5, label="Pareto-optimal designs", zorder=3)
        for k, (a, b) in enumerate(P):
            ax.annotate(str(k + 1), (a, b), textcoords="offset points", xytext=(5, 4), fontsize=8, color=COLORS[1])
    for k, (name, a, b) in enumerate(references):
        st = series_style(k + 2)
        ax.plot([a], [b], ls="none", marker=("s", "D", "^", "v", "P", "X")[k % 6], color=st["color"], ms=8,
                label=f"{name} (reference design)", zorder=4)
    eps = np.asarray([e for e in failed if np.isfinite(e)], dtype=float)
    if eps.size:
        tr = blended_transform_factory(ax.transAxes, ax.transData)
        ax.plot(np.zeros(eps.size), eps, ls="none", marker=0, ms=12, mew=2.0, color=COLORS[2], transform=tr,
                clip_on=False, label="bound on the y objective with no solution (failed point)", zorder=5)
    # margins so that the point numbers and reference markers stay inside
    allx = np.concatenate([P[:, 0], [r[1] for r in references]]) if P.size or references else np.zeros(0)
    ally = np.concatenate([P[:, 1], [r[2] for r in references], eps]) if P.size or references else eps
    allx, ally = allx[np.isfinite(allx)], ally[np.isfinite(ally)]
    if allx.size and ally.size:
        dx = max(float(np.ptp(allx)), 1e-3 * max(abs(float(allx.max())), 1e-12))
        dy = max(float(np.ptp(ally)), 1e-3 * max(abs(float(ally.max())), 1e-12))
        ax.set_xlim(allx.min() - 0.08 * dx, allx.max() + 0.12 * dx)
        ax.set_ylim(ally.min() - 0.08 * dy, ally.max() + 0.12 * dy)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title("both objectives maximised: up and to the right is better", fontsize=9)
    if not P.size:
        ax.text(0.5, 0.5, "no point of the front was solved", transform=ax.transAxes, ha="center", va="center")
    if tax is not None and table is not None:
        tax.set_axis_off()
        cell_text = [list(r) for r in table.rows]
        heads = [_table_head(c) for c in table.columns]
        lines = max(h.count("\n") + 1 for h in heads)
        t = tax.table(cellText=cell_text, colLabels=heads, rowLabels=[str(k + 1) for k in range(len(table.rows))],
                      colWidths=[0.95 / max(ncols, 1)] * ncols, loc="upper center", cellLoc="center")
        t.auto_set_font_size(False)
        t.set_fontsize(8)
        t.scale(1.0, 1.35)
        for (row, _), cell in t.get_celld().items():
            if row == 0:
                cell.set_height(cell.get_height() * lines)
        tax.set_title(fit_title("the design of each point" + (f"\n{table.note}" if table.note else ""),
                                table_in, 9), fontsize=9)
    figure_legend(fig, *ax.get_legend_handles_labels())
    set_title(fig, title)
    return fig


# -- sizing ---------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ActuatorTrace:
    """One actuator of one sized candidate along a trajectory: its force (T,) [``unit``] and speed (T,)
    [``speed_unit``], its box ``(lower, upper)``, its speed limit (None when not sized) and its RMS limit (None).
    Units: N m and rad/s for a joint-torque actuator, N and m/s for a muscle along a path. ``one_of_many``: the
    force is one feasible split of many (the candidate's alignment has a null space: more actuators than
    independent joint torques), else the only one."""

    force: np.ndarray
    speed: np.ndarray
    box: tuple[float, float]
    speed_limit: float | None = None
    rms_limit: float | None = None
    envelope: bool = False
    unit: str = LIMIT_UNIT
    speed_unit: str = "rad/s"
    one_of_many: bool = False


def _units(traces, attr: str) -> str:
    """The units of some traces, ``N or N m`` where they differ."""
    found = sorted({getattr(t, attr) for t in traces})
    return " or ".join(found) if found else ""


def _effort(unit: str) -> str:
    """``torque [N m]``, ``force [N]`` or ``force or torque [N or N m]``: what an actuator axis shows."""
    word = {"N m": "torque", "N": "force"}.get(unit, "force or torque")
    return f"{word} [{unit}]"


def _grid_axes(fig: Figure, rows: int, cols: int):
    axes = np.atleast_2d(fig.subplots(rows, cols, squeeze=False, sharex="col"))
    return axes


#: The legend of the force that realises a trajectory.
FORCE_LABEL = "actuator force realising the motion"
#: Added to it where the alignment has a null space (more actuators than joints): the force has many splits.
ONE_OF_MANY = "more actuators than joints: one feasible split of many"


def _force_label(traces: Mapping[str, Mapping[str, ActuatorTrace]]) -> str:
    """:data:`FORCE_LABEL`, with :data:`ONE_OF_MANY` where a candidate's force is one split of many (naming those
    candidates where not every one is)."""
    many = [c for c, row in traces.items() if any(t.one_of_many for t in row.values())]
    if not many:
        return FORCE_LABEL
    who = "" if len(many) == len(traces) else f"{', '.join(many)}: "
    return f"{FORCE_LABEL}\n({who}{ONE_OF_MANY})"


@styled
def fig_sizing_torques(times: np.ndarray, xlabel: str, traces: Mapping[str, Mapping[str, ActuatorTrace]], *,
                       title: str) -> Figure:
    """Required against available force of each actuator over a trajectory: one column per sized candidate (cheapest
    first), one row per actuator; the force that realises the motion (solid), the sized limits (dashed band edges),
    the RMS rating where asked (dotted) and the force's own RMS (thin)."""
    candidates = list(traces)
    actuators = _actuators_of(traces)
    force_label = _force_label(traces)
    fig = Figure(figsize=(min(4.2 * len(candidates) + 1.0, 20.0), 1.7 * len(actuators) + 1.6), layout="constrained")
    axes = _grid_axes(fig, len(actuators), len(candidates))
    for col, c in enumerate(candidates):
        for row, a in enumerate(actuators):
            ax = axes[row, col]
            tr = _drawn_trace(ax, traces[c].get(a))
            if tr is None:
                ax.set_yticks([])
            else:
                lo, hi = tr.box
                ax.axhspan(lo, hi, color=PALETTE[1], alpha=0.08, lw=0)
                ax.axhline(hi, color=PALETTE[1], ls="--", lw=1.0, label="sized limit (available)")
                ax.axhline(lo, color=PALETTE[1], ls="--", lw=1.0)
                ax.plot(times, tr.force, color=PALETTE[2], lw=1.4, label=force_label)
                rms = float(np.sqrt(np.mean(np.square(tr.force))))
                ax.axhline(rms, color=PALETTE[3], lw=0.8, label="RMS of the force")
                if tr.rms_limit is not None:
                    ax.axhline(tr.rms_limit, color=PALETTE[3], ls=":", lw=1.2, label="RMS rating (sized)")
                span = max(hi - lo, 1e-12)
                ax.set_ylim(lo - 0.12 * span, hi + 0.12 * span)
            if col == 0:
                ax.set_ylabel(f"{a}\n{_effort(_units([t[a] for t in traces.values() if a in t], 'unit'))}")
            if row == 0:
                ax.set_title(c, fontsize=9.0)
            if row == len(actuators) - 1:
                ax.set_xlabel(xlabel)
    _legend_of_panels(fig, axes, ncol=2 if len(candidates) == 1 else 4)  # one narrow column: two rows of entries
    set_title(fig, title)
    return fig


def _actuators_of(traces: Mapping[str, Mapping[str, ActuatorTrace]]) -> list[str]:
    """Every candidate's actuators, in order of first appearance (one row or column each)."""
    actuators: list[str] = []
    for c in traces:
        actuators += [a for a in traces[c] if a not in actuators]
    return actuators


def _drawn_trace(ax, tr: ActuatorTrace | None, **text) -> ActuatorTrace | None:
    """The trace to draw in a panel, or ``None`` after marking the panel: the candidate lacks the actuator, or sized
    it to 0."""
    if tr is not None and tr.box[1] - tr.box[0] > 1e-9 * max(abs(tr.box[1]), 1.0):
        return tr
    ax.text(0.5, 0.5, "not in this design" if tr is None else "sized to 0: not needed", transform=ax.transAxes,
            ha="center", va="center", color="0.5", **text)
    return None


def _legend_of_panels(fig: Figure, axes: np.ndarray, *, ncol: int) -> None:
    """One legend under the figure for the labelled artists of every panel (``figure_legend`` drops repeats)."""
    handles, labels = [], []
    for ax in axes.flat:
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    figure_legend(fig, handles, labels, ncol=ncol)


@styled
def fig_torque_speed(traces: Mapping[str, Mapping[str, ActuatorTrace]], *, title: str) -> Figure:
    """Operating points of each actuator in the torque-speed plane (one marker per trajectory sample), with its sized
    limits: the box |u| <= L, |s| <= V, or the linear envelope |u|/L + |s|/V <= 1 where asked; one row per candidate
    (cheapest first), one column per actuator."""
    candidates = list(traces)
    actuators = _actuators_of(traces)
    mixed = len({t.unit for row in traces.values() for t in row.values()}) > 1
    fig = Figure(figsize=(min(2.6 * len(actuators) + 1.2, 20.0), 2.5 * len(candidates) + 1.4), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(candidates), len(actuators), squeeze=False))
    for row, c in enumerate(candidates):
        for col, a in enumerate(actuators):
            ax = axes[row, col]
            tr = _drawn_trace(ax, traces[c].get(a), fontsize=8)
            if tr is None:
                ax.set_xticks([])
                ax.set_yticks([])
            else:
                lo, hi = tr.box
                ax.scatter(tr.speed, tr.force, s=6, color=PALETTE[2], label="operating point (sample)", zorder=3)
                if tr.speed_limit is not None:
                    V = tr.speed_limit
                    if tr.envelope:
                        ax.plot([-V, 0, V, 0, -V], [0, hi, 0, lo, 0], color=PALETTE[1], ls="--", lw=1.0,
                                label="sized envelope |u|/L + |s|/V = 1")
                    else:
                        ax.plot([-V, V, V, -V, -V], [lo, lo, hi, hi, lo], color=PALETTE[1], ls="--", lw=1.0,
                                label="sized limits (force and speed)")
                    ax.set_xlim(-1.15 * V, 1.15 * V)
                else:
                    ax.axhline(hi, color=PALETTE[1], ls="--", lw=1.0, label="sized force limit")
                    ax.axhline(lo, color=PALETTE[1], ls="--", lw=1.0)
                span = max(hi - lo, 1e-12)
                ax.set_ylim(lo - 0.12 * span, hi + 0.12 * span)
            if row == 0:  # where the actuators give forces and torques, each column says its own unit
                ax.set_title(f"{a} [{_units([t[a] for t in traces.values() if a in t], 'unit')}]" if mixed else a,
                             fontsize=9.0)
            if col == 0:
                ax.set_ylabel(f"{c}\nforce or torque" if mixed else
                              f"{c}\n{_effort(_units(traces[c].values(), 'unit'))}")
            if row == len(candidates) - 1:
                ax.set_xlabel(f"actuator speed [{_units([t[a] for t in traces.values() if a in t], 'speed_unit')}]")
    _legend_of_panels(fig, axes, ncol=3)
    set_title(fig, title)
    return fig


@dataclass(frozen=True)
class BindingPanel:
    """One candidate's binding postures in the workspace: every required tip position (N, 2) [m], the arm's joint
    points at each binding posture ((J, 2) each, or None for a tip only), their labels, the tips at the binding
    postures, and what identifies each binding posture across panels (its joint angles: the same posture has the
    same colour in every panel; default: its place in the panel)."""

    tips: np.ndarray
    arms: Sequence[np.ndarray | None]
    labels: Sequence[str]
    binding_tips: np.ndarray
    keys: Sequence[Hashable] = ()
    empty_text: str = "no binding posture (RMS or speed only)"  # what a panel without binding postures says


@styled
def fig_binding_workspace(panels: Mapping[str, BindingPanel], labels_xy: tuple[str, str], *, title: str,
                          notes: Sequence[str] = ()) -> Figure:
    """Where each sized candidate's requirements bind, in the workspace: the tip at every required posture or
    trajectory sample (grey), and the arm drawn at its binding postures (coloured, numbered as in the legend)."""
    names = list(panels)
    width = min(4.3 * len(names) + 0.6, 20.0)
    chars = max(30, int(0.8 * (width - 0.6) / len(names) * 72.0 / (0.56 * 7.0)))  # a legend line per panel at 7 pt
    wrapped = {n: [textwrap.fill(lab, chars) for lab in panels[n].labels] for n in names}
    lines = max(sum(lab.count("\n") + 1 for lab in wrapped[n]) + 2 for n in names)  # + tips and base
    fig = Figure(figsize=(width, 5.0 + 0.18 * lines), layout="constrained")  # room for the legends below
    axes = np.atleast_1d(fig.subplots(1, len(names), squeeze=False)[0])
    colour: dict[Hashable, int] = {}  # a binding posture's series, in order of first appearance over the panels
    for name in names:
        for key in panels[name].keys:
            colour.setdefault(key, len(colour))
    for ax, name in zip(axes, names):
        pn = panels[name]
        ax.scatter(pn.tips[:, 0], pn.tips[:, 1], s=5, color="0.6", label="tip at a required posture or sample")
        ax.plot([0], [0], marker="s", color="0.2", ms=6, ls="none", label="base")
        for k, (pts, lab) in enumerate(zip(pn.arms, wrapped[name])):
            st = series_style(1 + (colour[pn.keys[k]] if pn.keys else k))
            if pts is not None:
                ax.plot(pts[:, 0], pts[:, 1], "-o", color=st["color"], lw=2.0, ms=3.5, label=lab)
            else:
                ax.plot([pn.binding_tips[k, 0]], [pn.binding_tips[k, 1]], "o", color=st["color"], ms=7, label=lab)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(labels_xy[0])
        ax.set_ylabel(labels_xy[1])
        ax.set_title(name, fontsize=9.0)
        if not pn.labels:
            ax.text(0.5, 0.05, pn.empty_text, transform=ax.transAxes, ha="center",
                    fontsize=8, color="0.4")
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.16), fontsize=7, frameon=False)
    set_title(fig, title + ("\n" + "; ".join(notes) if notes else ""))
    return fig
