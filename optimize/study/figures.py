"""The figures of a study (``figures[]`` of the study file) as PNG and SVG bytes.

The paper's own figures (Figs. 3-9) come from :mod:`manipulability.figures`, the others from
:mod:`optimize.study.plots`; this module chooses and feeds them from a :class:`~optimize.study.records.StudyRun`.
"""

from __future__ import annotations

import io
import warnings
from typing import Callable

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from manipulability import figures as F
from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm

from . import plots
from .records import INDEX_NAMES, StudyRun, ime_payload
from .resolve import Design, ResolvedStudy
from .schema import FigureSpec, SweepPostures

__all__ = ["render_figures"]


# ----------------------------------------------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------------------------------------------
def _cases(run: StudyRun, names) -> list[F.Case]:
    designs = {d.name: d for d in run.designs}
    chosen = names if names else [d.name for d in run.study.designs]
    out = []
    order = [d.name for d in run.designs]
    for n in chosen:
        d = designs[n]
        label = d.name + (f" ({d.description})" if d.description and not d.auto and len(d.description) < 48 else "")
        out.append(F.Case(label, d.actuation, d.c_comp, plots.COLORS[order.index(n) % len(plots.COLORS)]))
    return out


def _unextended(d: Design) -> list[F.Case]:
    """The classical MFE of Fig. 3 for a design: without its multi-joint actuators (inner), and with their torque
    added to every joint they span (outer)."""
    A, r = d.actuation.alignment, d.actuation.half_range
    mono = np.count_nonzero(A, axis=0) == 1
    inner = np.array([sum(abs(A[i, j]) * r[j] for j in range(A.shape[1]) if mono[j]) for i in range(A.shape[0])])
    outer = np.abs(A) @ r
    out = []
    if np.all(inner > 0):
        out.append(F.Case(f"unextended, multi-joint actuators removed, L = diag({_diag_text(inner)})",
                          Actuation.conventional(inner), 1.0, "C2"))
    out.append(F.Case(f"unextended, multi-joint torque added per joint, L = diag({_diag_text(outer)})",
                      Actuation.conventional(outer), 1.0, "C1"))
    return out


def _diag_text(values: np.ndarray) -> str:
    return ", ".join(f"{v:.3g}" for v in values)


def _single_sweep(rs: ResolvedStudy) -> SweepPostures | None:
    """The posture set of a study whose postures are one sweep, else None."""
    sets = rs.study.postures
    return sets[0] if len(sets) == 1 and isinstance(sets[0], SweepPostures) else None


def _sweep_axis(rs: ResolvedStudy) -> tuple[np.ndarray, str, int | None]:
    """(x values [deg], label, swept joint index) for a study with one sweep, else posture numbers."""
    sweep = _single_sweep(rs)
    if sweep is not None and sweep.sweep.joint is not None:
        j = list(rs.arm.joint_names).index(sweep.sweep.joint)
        return np.rad2deg(rs.q[:, j]), f"{sweep.sweep.joint} [deg]", j
    return np.arange(rs.q.shape[0], dtype=float), "posture number", None


def _paper_like(rs: ResolvedStudy) -> bool:
    """The paper's setting for Figs. 7-9: 2-link planar arm, theta1 fixed, theta2 swept within (0, 180) deg."""
    sweep = _single_sweep(rs)
    if sweep is None:
        return False
    ax = sweep.sweep
    return ax.joint == "joint2" and 0 <= min(ax.start, ax.stop) and max(ax.start, ax.stop) <= 180


def _capability_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """Ellipsoids and exact sets at one posture (paper Figs. 3-5)."""
    cases = _cases(run, spec.designs)
    last = cases[-1]
    unext = _unextended(next(d for d in run.designs if d.actuation is last.actuation)) if spec.unextended else []
    measure = str(spec.measure)
    posture = np.deg2rad(np.array(spec.posture or [], dtype=float))
    return F.fig_output_regions(run.study.arm, cases, posture, measure=measure,
                                payload_mass=ime_payload(measure, run.study.study.evaluate.payload_mass),
                                unextended=unext)


def _postures_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """Ellipsoid shapes along the arm at several postures (paper Fig. 6)."""
    rs = run.study
    mp = rs.study.evaluate.payload_mass
    posts = spec.postures or [[30, 120], [30, 90], [30, 60], [30, 30]]
    measures = [spec.measure] if spec.measure else list(rs.study.evaluate.measures)
    return F.fig_shapes_along_arm(rs.arm, _cases(run, spec.designs), theta2_deg=[p[1] for p in posts],
                                  theta1_deg=posts[0][0], measures=measures,
                                  payload_mass=mp if mp is not None else 0.5)


def _indices_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """w_v, w_m, w_r over the postures (paper Figs. 7-9 for the paper's sweep)."""
    rs = run.study
    arm = rs.arm
    measure = str(spec.measure)
    representations = rs.study.evaluate.representations
    x, xlabel, j = _sweep_axis(rs)
    names = spec.designs or [d.name for d in run.designs]
    if isinstance(arm, PlanarArm) and arm.n_joints == 2 and j == 1 and representations == ["ellipsoid"] and \
            _paper_like(rs):
        return F.fig_indices_vs_theta2(arm, _cases(run, names), measure=measure, q=rs.q,
                                       payload_mass=ime_payload(measure, rs.study.evaluate.payload_mass))
    series = []
    for n in names:
        for rep in representations:
            s = run.get(n, measure, rep)
            label = n if len(representations) == 1 else f"{n} ({rep})"
            series.append((label, {w: s.values(w) for w in INDEX_NAMES}))
    return plots.fig_indices_over_postures(x, xlabel, series, measure=measure, title=rs.study.title or rs.name)


def _split_figure(run: StudyRun, spec: FigureSpec) -> Figure | None:
    """The optimal limits of every design problem (None when the study has no optimum)."""
    rows = []
    for o in run.outcomes:
        for d in o.optimum:
            label = o.name if len(o.optimum) == 1 else d.name.replace("optimum_", "")
            rows.append((label, list(d.actuation.names), np.asarray(d.actuation.half_range)))
    if not rows:
        return None
    return plots.fig_split(rows, title=f"Optimal split of the total output: {run.study.study.title or run.study.name}")


def _pareto_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """The front of one pareto problem."""
    o = next(o for o in run.outcomes if o.name == spec.problem)
    return plots.fig_pareto(o.front if o.front is not None else np.zeros((0, 2)), (o.objectives[0], o.objectives[1]),
                            references=[], title=f"Pareto front of problem {o.name}")


#: How each kind of figure (``figures[].kind``) is drawn.
_FIGURES: dict[str, Callable[[StudyRun, FigureSpec], Figure | None]] = {
    "capability": _capability_figure,
    "postures": _postures_figure,
    "indices": _indices_figure,
    "split": _split_figure,
    "pareto": _pareto_figure,
}


def render_figures(run: StudyRun, *, dpi: int | None = None) -> dict:
    """``{"figures/<stem>.png": bytes, "figures/<stem>.svg": bytes}`` for every figure of the study.

    A reduced run (a quick check) writes PNG only, at low resolution.
    """
    reduced = run.study.reduced
    dpi = dpi if dpi is not None else (40 if reduced else 110)
    formats = ("png",) if reduced else ("png", "svg")
    out = {}
    with matplotlib.rc_context({"svg.hashsalt": "actdesign", "svg.fonttype": "path"}), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the same warnings were collected as notes while evaluating
        for spec in run.study.study.figures:
            fig = _FIGURES[spec.kind](run, spec)
            if fig is None:
                continue
            for fmt in formats:
                buf = io.BytesIO()
                meta = {"Date": None} if fmt == "svg" else {"Software": None}
                fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta)
                out[f"figures/{spec.stem}.{fmt}"] = buf.getvalue()
    return out
