r"""Figures of a study that the paper does not have: indices over any posture set, optimal splits, Pareto fronts.

The paper's own figures (Figs. 3-9) come from :mod:`manipulability.figures`; these complete them for arms and
problems beyond the paper. All use :class:`matplotlib.figure.Figure` directly (no pyplot state), so they are safe in
worker processes and threads.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = ["fig_indices_over_postures", "fig_split", "fig_pareto", "COLORS"]

COLORS = ("0.25", "C0", "C3", "C2", "C1", "C4", "C5", "C6", "C8", "C9")
_INDEX_TITLES = {
    "w_v": "$w_v$: volume (product of semi-axes, eq. 19)",
    "w_m": "$w_m$: smallest semi-axis (eq. 20)",
    "w_r": "$w_r$: smallest / largest semi-axis (eq. 21)",
}


def fig_indices_over_postures(x: np.ndarray, xlabel: str, series: Sequence[tuple[str, dict[str, np.ndarray]]], *,
                              measure: str, title: str) -> Figure:
    r"""The indices :math:`w_v, w_m, w_r` (eqs. 19-21) of each design against a posture coordinate.

    ``series`` is a list of ``(label, {"w_v": (N,), "w_m": (N,), "w_r": (N,)})``; ``x`` (N,) is the swept joint
    angle [deg] or the posture number.
    """
    fig = Figure(figsize=(15.5, 4.8), layout="constrained")
    axes = fig.subplots(1, 3)
    order = np.argsort(x, kind="stable")
    for ax, w in zip(axes, ("w_v", "w_m", "w_r")):
        for k, (label, indices) in enumerate(series):
            y = np.asarray(indices[w], dtype=float)
            style = "-" if len(x) > 12 else "-o"
            ax.plot(np.asarray(x)[order], y[order], style, color=COLORS[k % len(COLORS)], lw=1.8, ms=4, label=label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"${w}$")
        ax.set_title(_INDEX_TITLES[w], fontsize=10)
        vals = np.concatenate([np.asarray(v[w], dtype=float) for _, v in series])
        finite = vals[np.isfinite(vals)]
        if w == "w_v" and finite.size and finite.min() > 0 and finite.max() / finite.min() > 50:
            ax.set_yscale("log")
        else:
            ax.set_ylim(bottom=0)
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.legend(fontsize=8)
    fig.suptitle(f"{measure} indices of each design. {title}", fontsize=11)
    return fig


def fig_split(problems: Sequence[tuple[str, Sequence[str], np.ndarray]], *, title: str) -> Figure:
    """Optimal limits of each problem as shares of its total output: one group of bars per problem.

    ``problems`` is a list of ``(problem name, actuator names, half-ranges)``.
    """
    names: list[str] = []
    for _, acts, _ in problems:
        for a in acts:
            if a not in names:
                names.append(a)
    fig = Figure(figsize=(max(6.0, 1.3 * len(problems) * max(1, len(names)) / 2 + 3), 4.6), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / max(1, len(names))
    x = np.arange(len(problems))
    for k, a in enumerate(names):
        shares = []
        for _, acts, r in problems:
            total = float(np.sum(r))
            shares.append(100.0 * float(r[list(acts).index(a)]) / total if a in acts and total > 0 else 0.0)
        bars = ax.bar(x + (k - (len(names) - 1) / 2) * width, shares, width, color=COLORS[(k + 1) % len(COLORS)],
                      label=a)
        for b, s in zip(bars, shares):
            if s > 0:
                ax.annotate(f"{s:.0f}", (b.get_x() + b.get_width() / 2, b.get_height()), ha="center", va="bottom",
                            fontsize=7)
    ax.set_xticks(x, [p for p, _, _ in problems], rotation=15, ha="right", fontsize=8)
    ax.set_ylabel("share of the total output [%]")
    ax.set_ylim(0, 105)
    ax.grid(True, axis="y", lw=0.4, alpha=0.6)
    ax.legend(fontsize=8, title="actuator", title_fontsize=8)
    ax.set_title(title, fontsize=10)
    return fig


def fig_pareto(points: np.ndarray, labels: tuple[str, str], *, references: Sequence[tuple[str, float, float]] = (),
               title: str) -> Figure:
    """A Pareto front of two objectives (both maximised), with reference designs marked."""
    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax = fig.subplots()
    P = np.asarray(points, dtype=float)
    if P.size:
        order = np.argsort(P[:, 0])
        ax.plot(P[order, 0], P[order, 1], "-o", color="C0", lw=1.8, ms=5, label="Pareto-optimal splits")
    for k, (name, a, b) in enumerate(references):
        ax.plot([a], [b], "s", color=COLORS[(k + 2) % len(COLORS)], ms=8, label=name)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return fig
