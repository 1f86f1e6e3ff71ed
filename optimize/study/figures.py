"""The figures of a study (``figures[]`` of the study file) as PNG and SVG bytes.

The paper's own figures (Figs. 3-9) come from :mod:`manipulability.figures`, the others from
:mod:`optimize.study.plots`; this module chooses and feeds them from a :class:`~optimize.study.records.StudyRun`:

* ``capability``: ellipsoids over the exact sets at one posture (Figs. 3-5; square and redundant planar arms);
* ``postures``: ellipse shapes along a 2-link arm (Fig. 6);
* ``indices``: the indices over the study's postures, drawn over what varies (:func:`posture_layout`): against the
  swept angle for one sweep (Figs. 7-9 in the paper's setting), as heatmaps over two joint angles for a grid of two
  joints, as colours at the tip positions in the workspace for any other posture set;
* ``split``: the optimal limits of every design problem (or, in a study of Pareto fronts only, of the front's
  points), labelled with actuator names and the problems' objectives;
* ``pareto``: one front with the study's reference designs and the design of each point.

A figure of designs (capability, polytope3d, postures, indices) draws the designs it lists, by default every design
of the run: the reference designs, then the optima and sized candidates; one with a panel per design draws at most
:data:`MAX_PANELS` and names the others in its title. An IME figure gives the payload mass it holds.

Whether a requested figure can be drawn is checked when the study is resolved
(``_check_figures`` in :mod:`optimize.study.resolve`), so ``actdesign check`` refuses one that cannot be made.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field, replace
from typing import Callable

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from manipulability import figures as F
from manipulability import polytope_figures as PF
from manipulability.actuation import Actuation
from manipulability.arms.base import Arm
from manipulability.arms.pinocchio_arm import PinocchioArm
from manipulability.arms.planar import PlanarArm
from manipulability.errors import DesignError
from manipulability.polytopes import Polytope, capability_polytope
from manipulability.vocabulary import ANGLE_UNIT, LENGTH_UNIT, TORQUE_MEASURES, bracket, index_unit
from optimize.evaluate import objective_value

from . import plots
from .muscles import limit_unit
from .recommend import VANISHED_SHARE, drift_words, removed_mask
from .records import INDEX_NAMES, ProblemOutcome, StudyRun, ime_payload, skipped_postures
from .resolve import Design, ProblemPlan, ResolvedStudy, weights_of
from .schema import FigureSpec, SweepPostures

__all__ = ["render_figures", "build_figure", "posture_layout", "objective_text"]

log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------------------------------------------
# words
# ----------------------------------------------------------------------------------------------------------------
_AGGREGATE_WORDS = {"mean": "mean over postures", "min": "worst posture", "geomean": "geometric mean",
                    "weighted": "weighted mean"}


def objective_text(objective, task_dim: int = 2, *, unit: bool = False) -> str:
    """An objective in a reader's words: ``MFE $w_v$, ellipsoid, mean over postures`` (with ``[N$^{2}$]`` when
    ``unit``)."""
    terms = getattr(objective, "terms", None)
    if terms is not None:  # a combined objective: a weighted sum of log-ratios, dimensionless
        text = " + ".join(f"{w:g} log({objective_text(o, task_dim)})" for o, w in terms)
        return text + (f" {bracket('-')}" if unit else "")
    rep = plots.REPRESENTATION_WORDS.get(objective.representation, objective.representation)
    held = _payload_text(objective.measure, getattr(objective, "payload_mass", None))
    text = (f"{objective.measure} ${objective.index}${held}, {rep}, "
            f"{_AGGREGATE_WORDS.get(objective.aggregate, objective.aggregate)}")
    if getattr(objective, "failures", False):
        text += ", worst single failure"
    if unit:
        text += f" {bracket(index_unit(objective.measure, objective.index, task_dim))}"
    return text


def _payload_text(measure: str, payload_mass: float | None) -> str:
    """`` (payload 1.5 kg)`` for the IME, whose sets are the forces on that held payload; ``""`` otherwise."""
    return f" (payload {payload_mass:g} kg)" if measure == "IME" and payload_mass is not None else ""


def _plan(run: StudyRun, name: str) -> ProblemPlan | None:
    return next((p for p in run.study.problems if p.name == name), None)


def _problem_label(run: StudyRun, o: ProblemOutcome) -> str:
    """A problem in a reader's words: what it maximised (its objective), not its id."""
    plan = _plan(run, o.name)
    if plan is None or not plan.objectives:
        return o.name.replace("_", " ")
    task_dim = run.study.arm.task_dim
    if o.kind == "pareto":
        return " vs ".join(objective_text(ob, task_dim) for ob in plan.objectives) + _free_text(plan)
    return "max " + objective_text(plan.objectives[0], task_dim) + _free_text(plan)


def _free_text(plan: ProblemPlan) -> str:
    """What the optimiser could change: ``; limits and moment arms free`` (topologies: the limits, always)."""
    space = plan.space
    if space is None:
        return ""
    free = []
    if space.limits_free and np.any(np.asarray(space.upper) > np.asarray(space.lower) + 1e-12):
        free.append("limits")
    if space.alignment_free:
        free.append("moment arms")
    return f"; {' and '.join(free)} free" if free else ""


def _design_label(d: Design) -> str:
    return d.name + (f" ({d.description})" if d.description and not d.auto and len(d.description) < 48 else "")


def _design_labels(run: StudyRun) -> dict[str, str]:
    """Each design of the run in a reader's words: a reference design by its name (and description), an optimum by
    what it maximises."""
    out = {d.name: _design_label(d) for d in run.designs}
    for o in run.outcomes:
        label = _problem_label(run, o)
        for d in o.optimum:
            if o.kind == "sizing":
                out[d.name] = f"{d.name.removeprefix(f'sized_{o.name}_')} sized for {o.name}"
            elif len(o.optimum) == 1:
                out[d.name] = f"optimum: {label}"
            else:
                out[d.name] = f"optimum of topology {d.name.replace(f'optimum_{o.name}_', '')}: {label}"
    seen: dict[str, int] = {}
    for text in out.values():
        seen[text] = seen.get(text, 0) + 1
    return {name: (f"{text} [{name}]" if seen[text] > 1 else text) for name, text in out.items()}


def _study_title(rs: ResolvedStudy) -> str:
    return rs.study.title or rs.name.replace("_", " ")


# ----------------------------------------------------------------------------------------------------------------
# capability, postures
# ----------------------------------------------------------------------------------------------------------------
#: Designs drawn side by side at most by each kind of figure that has a panel per design (the cases that
#: :func:`manipulability.figures.fig_output_regions` and ``fig_shapes_along_arm`` take, and
#: :func:`manipulability.polytope_figures.fig_polytopes_3d`); the study's check refuses a longer ``designs`` list.
MAX_PANELS = {"capability": 12, "postures": 12, "polytope3d": 6}


def _drawn_designs(run: StudyRun, spec: FigureSpec) -> tuple[list[str], str]:
    """The designs a figure draws, in the run's order where it lists none, and a note on those it leaves out.

    ``spec.designs``, else every design of the run (the reference designs, then the optima and sized candidates:
    "default: all" of ``figures[].designs``); an optimum whose problem failed is left out (the report says why); a
    figure with a panel per design draws the first :data:`MAX_PANELS` and names the others in the note."""
    have = [d.name for d in run.designs]
    drawn = [n for n in (spec.designs or have) if n in have]
    cap = MAX_PANELS.get(spec.kind)
    if cap is None or len(drawn) <= cap:
        return drawn, ""
    at = next((i for i, f in enumerate(run.study.study.figures) if f is spec), None)
    key = "the figure's designs" if at is None else f"figures[{at}].designs"
    return drawn[:cap], (f"not drawn (at most {cap} designs side by side): {', '.join(drawn[cap:])}; list the "
                         f"designs to draw in {key}")


def _with_note(fig: Figure, note: str) -> Figure:
    """``fig`` with ``note`` as a last line of its title."""
    if note:
        with matplotlib.rc_context(F.STYLE):
            F.set_title(fig, f"{fig.get_suptitle()}\n{note}")
    return fig


def _cases(run: StudyRun, names) -> list[F.Case]:
    """The designs ``names`` of the run (those it made) as the cases of a figure, each in its colour of the run."""
    designs = {d.name: d for d in run.designs}
    chosen = [n for n in names if n in designs]  # an optimum whose problem failed is not drawn (the report says why)
    order = [d.name for d in run.designs]
    labels = _design_labels(run)
    return [F.Case(labels[n], designs[n].actuation, designs[n].c_comp,
                   plots.COLORS[order.index(n) % len(plots.COLORS)]) for n in chosen]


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
                          Actuation.conventional(inner), 1.0, plots.COLORS[3]))
    out.append(F.Case(f"unextended, multi-joint torque added per joint, L = diag({_diag_text(outer)})",
                      Actuation.conventional(outer), 1.0, plots.COLORS[5]))
    return out


def _diag_text(values: np.ndarray) -> str:
    return ", ".join(f"{v:.3g}" for v in values)


def _capability_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """Ellipsoids and exact sets at one posture (paper Figs. 3-5), for any planar-task arm."""
    names, note = _drawn_designs(run, spec)
    cases = _cases(run, names)
    last = cases[-1]
    unext = _unextended(next(d for d in run.designs if d.actuation is last.actuation)) if spec.unextended else []
    measure = str(spec.measure)
    posture = np.deg2rad(np.array(spec.posture or [], dtype=float))
    payload = ime_payload(measure, run.study.study.evaluate.payload_mass)
    sized = {id(d.actuation): o.name for o in run.outcomes if o.kind == "sizing" for d in o.optimum}
    g_task = run.study.arm.posture_data(posture[None, :]).g_task if sized else None
    found = [_required_set(run, sized.get(id(c.actuation)), measure, posture, payload, g_task) for c in cases]
    notes = [n for _, n in found if n]
    return _with_note(F.fig_output_regions(run.study.arm, cases, posture, measure=measure, payload_mass=payload,
                                           unextended=unext, required=[v for v, _ in found]),
                      "; ".join([note] * bool(note) + list(dict.fromkeys(notes))))


#: How near [deg] a figure's posture must be to a task set's posture for the set to be drawn there: a posture found
#: by inverse kinematics (task_points) is typed from results.json with a few digits.
REQUIRED_POSTURE_DEG = 0.01


def _required_set(run: StudyRun, problem: str | None, measure: str, posture: np.ndarray, payload,
                  g_task) -> tuple[list[np.ndarray] | None, str]:
    """The vertices (V, 2) of each task set of this measure that a design of the sizing problem named ``problem``
    (``None``: a design not sized) was sized to reach at ``posture`` [rad] (within :data:`REQUIRED_POSTURE_DEG`),
    one array per set, or ``None``; and
    what the figure should say about them (``""``: nothing). An MFE set sized while holding a payload is drawn
    moved by the payload's weight ``g_task`` (k,) [m/s^2] at the posture (the figure's set is without it: holding
    the payload takes that force)."""
    plan = next((p for p in run.study.problems if p.name == problem), None) if problem else None
    if plan is None or plan.sizing is None:
        return None, ""
    found, notes, elsewhere = [], [], []
    for r in plan.sizing.requirements:
        req = r.requirement
        if r.kind != "task_set" or req.measure != measure:
            continue
        if not np.any(np.all(np.abs(np.rad2deg(req.postures - posture)) <= REQUIRED_POSTURE_DEG, axis=1)):
            elsewhere.append(r.name)
            continue
        extra = (req.payload_mass or 0.0) - (payload or 0.0)
        if extra and measure != "MFE":
            notes.append(f"{r.name} is not drawn (sized with another payload than this figure's)")
            continue
        found.append(np.asarray(req.vertices, dtype=float) - extra * g_task)  # each set its own polygon
        if extra:
            notes.append(f"the required set of {r.name} is drawn with its {extra:g} kg payload's weight added (the "
                         "sets drawn are without the payload)")
    if not found and elsewhere:
        notes.append(f"the task sets {', '.join(elsewhere)} it was sized for are at other postures (none within "
                     f"{REQUIRED_POSTURE_DEG:g} deg of this one)")
    return (found or None), "; ".join(notes)


def _skeleton_and_paths(rs: ResolvedStudy, q: np.ndarray, names) -> tuple[np.ndarray | None, list[np.ndarray]]:
    """A URDF arm at posture ``q`` [rad]: its joint origins and tip (K, 3) [m], and the path (P, 3) [m] of each
    actuator of ``names`` defined by attachment or via points (none for joints, table and osim actuators)."""
    arm = rs.arm
    if not isinstance(arm, PinocchioArm):
        return None, []
    import pinocchio as pin  # the arm's own library

    model, data = arm.model, arm.model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    skeleton = np.array([np.array(data.oMi[j].translation) for j in range(1, model.njoints)]
                        + [np.array(data.oMf[arm.frame_id].translation)])
    paths = []
    for a in rs.study.actuators:
        if a.name not in names or not (a.line or a.via_points):
            continue
        points = [a.line.origin, a.line.insertion] if a.line else list(a.via_points or [])
        paths.append(np.array([np.array(data.oMf[model.getFrameId(str(p.body))].act(np.array(p.point, dtype=float)))
                               for p in points]))
    return skeleton, paths


def _polytope3d_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """The exact 3-D sets of a 3-D task at one posture, one panel per design, with the arm and its actuator paths."""
    drawn, left_out = _drawn_designs(run, spec)
    measure = str(spec.measure)
    mp = ime_payload(measure, run.study.study.evaluate.payload_mass)
    if not drawn:
        return _failed_figure(f"{_study_title(run.study)}: exact {measure}{_payload_text(measure, mp)} in 3-D",
                              f"none of the designs {', '.join(spec.designs or [])} was made (their problems "
                              "failed)")
    posture = np.deg2rad(np.array(spec.posture or [], dtype=float))
    shown = ", ".join(f"{v:g}" for v in (spec.posture or []))
    title = f"{_study_title(run.study)}: exact {measure}{_payload_text(measure, mp)} at q = ({shown}) deg"
    cases, polytopes, failed = [], [], []
    for c in _cases(run, drawn):
        c = replace(c, label=F.fit_title(c.label, 4.6, 9.0))  # a panel's first title line, within its 5 in
        try:
            P = capability_polytope(run.study.arm, c.actuation, posture, measure=measure, payload_mass=mp)
            assert isinstance(P, Polytope)  # one posture
        except DesignError as e:  # an empty or flat set at this posture: said on the figure, the others drawn
            failed.append(f"{c.label}: {' '.join(str(e).split())}")
            continue
        cases.append(c)
        polytopes.append(P)
    if not cases:
        return _failed_figure(title, "no set could be drawn: " + "; ".join(failed))
    names = {n for c in cases for n in c.actuation.names}
    skeleton, paths = _skeleton_and_paths(run.study, posture, names)
    falling = bool(np.any(run.study.arm.posture_data(posture[None, :]).g_task))  # under gravity: about free fall
    return PF.fig_polytopes_3d(run.study.arm, cases, posture, measure=measure, payload_mass=mp,
                               title=title + "".join(f"\nnot drawn: {f}" for f in failed)
                               + (f"\n{left_out}" if left_out else ""), polytopes=polytopes,
                               skeleton=skeleton if paths else None, paths=paths,
                               about=drift_words(falling, measure, "w_m") or None)


def _postures_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """Ellipsoid shapes along the arm at several postures (paper Fig. 6)."""
    rs = run.study
    mp = rs.study.evaluate.payload_mass
    posts = spec.postures or [[30, 120], [30, 90], [30, 60], [30, 30]]
    measures = [spec.measure] if spec.measure else [m for m in rs.study.evaluate.measures if m in TORQUE_MEASURES]
    names, note = _drawn_designs(run, spec)
    return _with_note(F.fig_shapes_along_arm(rs.arm, _cases(run, names), theta2_deg=[p[1] for p in posts],
                                             theta1_deg=posts[0][0], measures=measures,
                                             payload_mass=mp if mp is not None else 0.5), note)


# ----------------------------------------------------------------------------------------------------------------
# indices over the postures
# ----------------------------------------------------------------------------------------------------------------
def _varying(q: np.ndarray) -> list[int]:
    """The joints whose angle differs between the postures ``q`` (N, n)."""
    return [j for j in range(q.shape[1]) if np.ptp(q[:, j]) > 1e-9] if q.shape[0] else []


def posture_layout(rs: ResolvedStudy) -> tuple[str, tuple[int, ...]]:
    """How the study's postures are drawn: ``("sweep", (j,))`` against joint j's angle (one sweep, or one grid or
    list that varies one joint), ``("grid", (j, k))`` as heatmaps over two joint angles (one grid of two joints), or
    ``("workspace", ())`` at the tip positions (random, task-point and other sets, several sets)."""
    sets = rs.posture_sets
    moving = _varying(rs.q)
    if len(sets) == 1 and sets[0].kind in ("sweep", "grid", "list") and len(moving) == 1:
        return "sweep", (moving[0],)
    if len(sets) == 1 and sets[0].kind == "grid" and len(moving) == 2:
        return "grid", (moving[0], moving[1])
    if len(sets) == 1 and sets[0].kind == "sweep":  # a sweep of one posture (reduced runs): still an angle
        sweep = rs.study.postures[0]
        if isinstance(sweep, SweepPostures) and sweep.sweep.joint in rs.arm.joint_names:
            return "sweep", (list(rs.arm.joint_names).index(sweep.sweep.joint),)
    return "workspace", ()


def _paper_like(rs: ResolvedStudy) -> bool:
    """The paper's setting for Figs. 7-9: 2-link planar arm, theta1 fixed, theta2 swept within (0, 180) deg."""
    sets = rs.study.postures
    if not (len(sets) == 1 and isinstance(sets[0], SweepPostures)):
        return False
    ax = sets[0].sweep
    return ax.joint == "joint2" and 0 <= min(ax.start, ax.stop) and max(ax.start, ax.stop) <= 180


def _index_values(run: StudyRun, names, measure: str) -> tuple[dict, list[str]]:
    """``{(design, representation): {index: (N,)}}`` of the evaluated series, and a note per series not available."""
    values: dict = {}
    missing = []
    for n in names:
        for rep in run.study.study.evaluate.representations:
            try:
                s = run.get(n, measure, rep)
            except KeyError:
                continue
            why = getattr(s, "unavailable", "")
            if why:
                missing.append(f"{n} ({plots.REPRESENTATION_WORDS.get(rep, rep)}): {why}")
                continue
            values[(n, rep)] = {w: np.asarray(s.values(w), dtype=float) for w in INDEX_NAMES}
    return values, missing


def _notes(missing: list[str]) -> list[str]:
    if not missing:
        return []
    text = "; ".join(missing)
    return [f"not drawn: {text[:240]}" + ("..." if len(text) > 240 else "")]


def _joint_label(rs: ResolvedStudy, j: int) -> str:
    return f"{rs.arm.joint_names[j]} angle {bracket(ANGLE_UNIT)}"


def _base_position(arm: Arm) -> np.ndarray:
    """The arm's base (its first joint) in the world frame [m]: the origin of a planar arm."""
    model = getattr(arm, "model", None)
    if model is not None and len(model.jointPlacements) > 1:
        return np.array(model.jointPlacements[1].translation, dtype=float)
    return np.zeros(2)


def _drawn_axes(tips: np.ndarray) -> tuple[int, int]:
    """The two coordinates of the tip positions ``tips`` (N, 2 or 3) along which they spread most, in order."""
    if tips.shape[1] <= 2:
        return (0, 1)
    first, second = sorted(int(i) for i in np.argsort(np.ptp(tips, axis=0))[::-1][:2])
    return first, second


def _workspace_plane(arm: Arm, q: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, tuple[str, str], str, tuple[int, int]]:
    """Tip positions (N, 2) and base (2,) in the drawn plane, its axis labels, a note on the projection, and the
    coordinates drawn (:func:`_drawn_axes`, to draw more in the same plane): the plane the tip moves most in over
    ``q``."""
    tip = np.atleast_2d(arm.forward_kinematics(q))
    base = _base_position(arm)
    base = np.concatenate([base, np.zeros(max(0, tip.shape[1] - base.size))])[: tip.shape[1]]
    names = "xyz"
    axes = _drawn_axes(tip)
    if tip.shape[1] <= 2:
        note = ""
    else:
        other = next(i for i in range(3) if i not in axes)
        lo, hi = float(tip[:, other].min()), float(tip[:, other].max())
        scale = 1e-9 * max(float(np.ptp(tip)), 1e-300)
        flat = hi - lo <= scale  # a plane the tip never leaves
        at = 0.0 if abs(lo) <= scale else lo  # not "1.2e-17 m" of rounding
        note = (f"tip positions projected on the {names[axes[0]]}-{names[axes[1]]} plane "
                + (f"({names[other]} = {at:.3g} m at every posture)" if flat else
                   f"({names[other]} from {lo:.3g} to {hi:.3g} m)"))
    labels = (f"tip {names[axes[0]]} {bracket(LENGTH_UNIT)}", f"tip {names[axes[1]]} {bracket(LENGTH_UNIT)}")
    return tip[:, list(axes)], base[list(axes)], labels, note, axes


def _indices_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """w_v, w_m, w_r over the postures, drawn over what varies in them (paper Figs. 7-9 for the paper's sweep)."""
    rs = run.study
    arm = rs.arm
    measure = str(spec.measure)
    names, _ = _drawn_designs(run, spec)  # every design: the indices figures have no panel per design
    mp = ime_payload(measure, rs.study.evaluate.payload_mass)
    layout, joints = posture_layout(rs)
    if (isinstance(arm, PlanarArm) and arm.n_joints == 2 and layout == "sweep" and joints == (1,)
            and measure in TORQUE_MEASURES and rs.study.evaluate.representations == ["ellipsoid"] and _paper_like(rs)
            and len(names) <= MAX_PANELS["capability"]):  # the paper's Figs. 7-9 take as many cases as Figs. 3-5
        return F.fig_indices_vs_theta2(arm, _cases(run, names), measure=measure, q=rs.q, payload_mass=mp)
    values, missing = _index_values(run, names, measure)
    if not values:
        return _failed_figure(f"{_study_title(rs)}: {measure}{_payload_text(measure, mp)} indices",
                              "no design's indices are available: " + "; ".join(missing))
    labels = _design_labels(run)
    baseline = next((d.name for d in run.designs if d.baseline and d.name in names), None)
    title = _study_title(rs)
    notes = _notes(missing)
    if layout == "sweep":
        j = joints[0]
        return plots.fig_indices_over_postures(np.rad2deg(rs.q[:, j]), _joint_label(rs, j), values, measure=measure,
                                               title=title, task_dim=arm.task_dim, labels=labels, notes=notes,
                                               payload_mass=mp)
    if layout == "grid":
        j, k = joints
        return plots.fig_indices_heatmap(np.rad2deg(rs.q[:, j]), np.rad2deg(rs.q[:, k]),
                                         (_joint_label(rs, j), _joint_label(rs, k)), values, measure=measure,
                                         title=title, task_dim=arm.task_dim, baseline=baseline, labels=labels,
                                         notes=notes, payload_mass=mp)
    tip, base, xy_labels, note, _ = _workspace_plane(arm, rs.q)
    return plots.fig_indices_workspace(tip, base, xy_labels, values, measure=measure, title=title,
                                       task_dim=arm.task_dim, baseline=baseline, labels=labels,
                                       notes=([note] if note else []) + notes, payload_mass=mp)


# ----------------------------------------------------------------------------------------------------------------
# splits
# ----------------------------------------------------------------------------------------------------------------
def _solved(run: StudyRun) -> list[ProblemOutcome]:
    return [o for o in run.outcomes if not getattr(o, "failed", False)]


def _split_rows(run: StudyRun, problem: str | None = None) -> tuple[list[plots.SplitRow], str, str]:
    """The bars of a split figure and what they show: the optimum of every optimize and topologies problem, else
    (a study of Pareto fronts only) the points of the first front; with ``problem``, that problem's alone (its
    optimum, its topologies' optima, its front or its sized candidates); and the figure's title and x label."""
    rows: list[plots.SplitRow] = []
    labels = _design_labels(run)
    solved = [o for o in _solved(run) if problem is None or o.name == problem]
    for o in solved:
        plan = _plan(run, o.name)
        for d in o.optimum:
            rows.append(_split_row(labels[d.name].removeprefix("optimum: ").removeprefix("optimum of "),
                                   d.actuation, _moment_arm_text(run, plan, d.actuation), d.budget_weights))
    kinds = {o.kind for o in solved if o.optimum}  # the problems that gave the bars
    if rows and kinds == {"sizing"}:
        return rows, "Sized limits of each candidate as shares of its total output", "candidate (sized design)"
    if rows and "sizing" in kinds:
        return (rows, "Optimal split and sized limits as shares of the total output",
                "design problem (what the optimiser maximised) or sized candidate")
    if rows:
        return rows, "Optimal split of the total output", "design problem (what the optimiser maximised)"
    for o in solved:
        plan = _plan(run, o.name)
        n = len(o.front_designs)
        ends = [f"{ob.measure} ${ob.index}$" for ob in plan.objectives] if plan is not None else ["a", "b"]
        for k, act in enumerate(o.front_designs):
            end = f"\n(max {ends[0]})" if k == 0 else (f"\n(max {ends[1]})" if k == n - 1 else "")
            rows.append(_split_row(f"point {k + 1}{end}", act, _moment_arm_text(run, plan, act),
                                   weights_of(plan.space if plan is not None else None)))
        if n:
            free = _free_text(plan).removeprefix("; ") if plan is not None else ""
            return (rows, f"Split of the total output along the Pareto front{f' ({free})' if free else ''}",
                    f"point of the Pareto front of {' and '.join(ends)} (numbered as in its figure)")
    return rows, "Optimal split of the total output", "design problem"


def _split_row(label: str, act: Actuation, note: str, weights) -> plots.SplitRow:
    """The bars of one design: its half-ranges, each actuator's limit to build, ``max(|lower|, |upper|)`` (F_max
    of a pull-only box [0, F_max]), and the actuators the optimiser removed, as the report says."""
    return plots.SplitRow(label, list(act.names), np.asarray(act.half_range), note, weights,
                          np.maximum(np.abs(act.lower), np.abs(act.upper)), removed_mask(act.half_range))


def _moment_arm_text(run: StudyRun, plan: ProblemPlan | None, act: Actuation) -> str:
    """The free moment arms (alignment coefficients) of a design, ``a(joint1, bi) = 1.26``, or ``""``."""
    if plan is None or plan.space is None or not plan.space.free_alignment:
        return ""
    joints = list(run.study.arm.joint_names)
    return "moment arms " + ", ".join(f"a({joints[e.joint]}, {act.names[e.actuator]}) = "
                                      f"{act.alignment[e.joint, e.actuator]:.3g}" for e in plan.space.free_alignment)


def _split_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """The optimal limits of every design problem (or the points of the Pareto fronts of a study that has only
    fronts), or of the problem ``spec.problem`` names; a run whose problems failed gets a figure saying so."""
    rows, what, xlabel = _split_rows(run, spec.problem)
    title = f"{what}: {_study_title(run.study)}"
    if rows:  # each group's total in the unit of its own actuators (N m for motors beside a study's cables)
        return plots.fig_split(rows, title=title, unit=lambda names: limit_unit(run.study.study, names),
                               xlabel=xlabel)
    fig = plots.fig_split([], title=title, unit=limit_unit(run.study.study), xlabel=xlabel)
    failed = f"problem {spec.problem} was not solved" if spec.problem else "no design problem was solved"
    fig.axes[0].text(0.5, 0.5, f"{failed} (see report.md)", transform=fig.axes[0].transAxes, ha="center",
                     va="center")
    return fig


# ----------------------------------------------------------------------------------------------------------------
# Pareto fronts
# ----------------------------------------------------------------------------------------------------------------
def _kept_postures(rs: ResolvedStudy, result) -> np.ndarray:
    skipped = set(skipped_postures(result)) if result is not None else set()
    return np.array([i for i in range(rs.q.shape[0]) if i not in skipped], dtype=int)


def _references(run: StudyRun, plan: ProblemPlan, o: ProblemOutcome) -> list[tuple[str, float, float]]:
    """Each reference design of the study evaluated on the front's two objectives (the ellipsoid with the design's
    own c_comp, as the optimiser's conventional reference); a design that cannot be evaluated is left out."""
    rs = run.study
    keep = _kept_postures(rs, o.result)
    data = rs.arm.posture_data(rs.q[keep])
    out = []
    for d in rs.designs:
        vals = []
        for ob in plan.objectives:
            if getattr(ob, "representation", None) == "ellipsoid" and not isinstance(d.c_comp, str):
                ob = ob.with_c_comp(float(d.c_comp))
            try:
                vals.append(float(objective_value(ob, rs.arm, data, d.actuation)))
            except (DesignError, ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
                log.info("reference design %s not drawn on the front of %s: %s", d.name, plan.name, e)
                break
        if len(vals) == 2 and all(np.isfinite(vals)):
            c = f", c_comp = {d.c_comp:.3g}" if isinstance(d.c_comp, float) and d.c_comp != 1.0 else ""
            out.append((f"{d.name}{c}{_other_total(run, plan, d)}", vals[0], vals[1]))
    return out


def _other_total(run: StudyRun, plan: ProblemPlan, d: Design) -> str:
    """``", total 150 N m, the front's 140"`` where a reference design spends another total than the front's budget
    (counted with its budget weights): it then sits above or below the front for its total, not its split."""
    space = plan.space
    if space is None or space.budget is None:
        return ""
    w = dict(zip(space.start.names, np.asarray(space.budget_weights, dtype=float)))
    spent = float(sum(w.get(a, 1.0) * r for a, r in zip(d.actuation.names, d.actuation.half_range)))
    if abs(spent - space.budget) <= 1e-3 * space.budget:
        return ""
    unit = "" if weights_of(space) is not None else " " + limit_unit(run.study.study, d.actuation.names)
    return f", total {spent:.4g}{unit}, the front's {space.budget:.4g}"


def _front_table(run: StudyRun, plan: ProblemPlan, o: ProblemOutcome) -> plots.ParetoTable:
    """The limits and the free moment arms (alignment coefficients) of each front point, as the report's table
    writes the limits (±u, a box [l, u], 0 where the optimiser's limit is a numerical zero); a coefficient on its
    bound is starred."""
    designs = list(o.front_designs)
    if not designs:
        return plots.ParetoTable((), ())
    names = list(designs[0].names)
    joints = list(run.study.arm.joint_names)
    entries = list(plan.space.free_alignment) if plan.space is not None else []
    cols = [f"{a} [{limit_unit(run.study.study, [a])}]" for a in names]
    cols += [f"a({joints[e.joint]}, {names[e.actuator]}) [-]" for e in entries]
    rows, starred = [], False
    for act in designs:
        cells = ["0" if gone else f"±{up:.4g}" if lo == -up else f"[{lo:.4g}, {up:.4g}]"
                 for lo, up, gone in zip(act.lower, act.upper, removed_mask(act.half_range))]
        for e in entries:
            v = float(act.alignment[e.joint, e.actuator])
            at = min(abs(v - e.low), abs(v - e.high)) <= 1e-5 * max(1.0, abs(e.low), abs(e.high))
            starred |= at
            cells.append(f"{v:.3g}" + ("*" if at else ""))
        rows.append(tuple(cells))
    note = "limits: ±u (symmetric) or [lower, upper]; 0: removed" + (
        "; a(joint, actuator): moment arms (alignment coefficients)" if entries else "") + (
        "; *: on its bound" if starred else "")
    return plots.ParetoTable(tuple(cols), tuple(rows), note)


def _failed_bounds(front) -> list[float]:
    """The epsilon bounds of the points that did not solve (``ParetoFront.failed`` where it exists)."""
    out = []
    for f in getattr(front, "failed", None) or ():
        eps = f if isinstance(f, (int, float, np.floating)) else (
            f.get("epsilon") if isinstance(f, dict) else getattr(f, "epsilon", None))
        if eps is None and isinstance(f, (tuple, list)) and f and isinstance(f[0], (int, float, np.floating)):
            eps = f[0]
        if eps is not None and np.isfinite(float(eps)):
            out.append(float(eps))
    return out


def _pareto_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """The front of one pareto problem, with the reference designs and the design of each point."""
    o = next(o for o in run.outcomes if o.name == spec.problem)
    plan = _plan(run, o.name)
    task_dim = run.study.arm.task_dim
    if plan is not None and len(plan.objectives) == 2:
        falling = bool(np.any(run.study.arm.posture_data(run.study.q[:1]).g_task))  # under gravity
        a, b = (objective_text(ob, task_dim, unit=True) + drift_words(falling, ob.measure, ob.index)
                for ob in plan.objectives)
        axis = (a, b)
    else:
        axis = (f"{o.objectives[0]} (first objective)", f"{o.objectives[1]} (second objective)")
    free = _free_text(plan).removeprefix("; ") if plan is not None else ""
    title = f"Pareto front{f' ({free})' if free else ''}: {_study_title(run.study)}"
    if getattr(o, "failed", False) or o.front is None:
        why = getattr(o, "error", "") or "the problem was not solved"
        return plots.fig_pareto(np.zeros((0, 2)), axis, title=f"{title}\n(failed: {why[:160]})")
    refs = _references(run, plan, o) if plan is not None else []
    table = _front_table(run, plan, o) if plan is not None else None
    return plots.fig_pareto(o.front, axis, references=refs, title=title, table=table,
                            failed=_failed_bounds(o.result))


# ----------------------------------------------------------------------------------------------------------------
# sizing problems
# ----------------------------------------------------------------------------------------------------------------
def _sizing_outcome(run: StudyRun, spec: FigureSpec) -> tuple[ProblemOutcome, ProblemPlan]:
    """The sizing problem a figure draws (``spec.problem``, else the study's first sizing problem)."""
    o = next(o for o in run.outcomes if (o.name == spec.problem if spec.problem else o.kind == "sizing"))
    plan = _plan(run, o.name)
    if plan is None or plan.sizing is None:  # pragma: no cover - the schema checks the problem's kind
        raise ValueError(f"problem {o.name} is not a sizing problem")
    return o, plan


@F.styled
def _failed_figure(title: str, why: str) -> Figure:
    fig = Figure(figsize=(6.5, 2.5), layout="constrained")
    ax = fig.subplots()
    ax.axis("off")
    ax.text(0.5, 0.5, plots._wrap(why, 90), ha="center", va="center", transform=ax.transAxes)
    plots.set_title(fig, title)
    return fig


def _traces(run: StudyRun, o: ProblemOutcome, plan: ProblemPlan, r) -> dict:
    """``{candidate: {actuator: ActuatorTrace}}`` along trajectory requirement ``r``, cheapest candidate first,
    each in its actuator's units (N m and rad/s, or N and m/s for a muscle)."""
    out: dict = {}
    sp = plan.sizing
    assert sp is not None
    qdot = np.asarray(r.requirement.qdot, dtype=float)
    rho = r.requirement.rms_ratio
    used = set()
    for name in o.sizing.ranking:
        lim = np.asarray(o.sizing.results[name].limits, dtype=float)
        used |= {a for a, v in zip(o.sizing.results[name].actuation.names, lim)
                 if v > VANISHED_SHARE * max(lim.sum(), 1e-300)}
    for name in o.sizing.ranking:
        res = o.sizing.results[name]
        act = res.actuation
        forces = np.asarray(res.forces[r.name], dtype=float)
        speeds = np.einsum("tj,tjm->tm", qdot, act.alignments(r.requirement.q))  # a_i(q)^T qdot
        limits = np.asarray(res.limits, dtype=float)
        V = None if res.speed_limits is None else np.asarray(res.speed_limits, dtype=float)
        ratio = None if rho is None else np.broadcast_to(np.asarray(rho, dtype=float), limits.shape)
        unit = {a: limit_unit(run.study.study, [a]) for a in act.names}
        gone = limits <= VANISHED_SHARE * max(float(limits.sum()), 1e-300)  # "not needed", as the report says
        many = _one_of_many(act, r.requirement.q, ~gone)
        out[name] = {a: plots.ActuatorTrace(forces[:, j], speeds[:, j],
                                            (0.0, 0.0) if gone[j] else (float(act.lower[j]), float(act.upper[j])),
                                            None if V is None or not r.requirement.speed else float(V[j]),
                                            None if ratio is None else float(ratio[j] * limits[j]),
                                            bool(res.problem.envelope_mask[j]), unit[a],
                                            "m/s" if unit[a] == "N" else "rad/s", many)
                     for j, a in enumerate(act.names) if a in used}  # an actuator sized to 0 everywhere: none
    return out


def _one_of_many(act: Actuation, q: np.ndarray, kept: np.ndarray) -> bool:
    """Whether the forces of the ``kept`` actuators that realise a motion through the postures ``q`` (T, n) are one
    split of many: their alignment :math:`A(q)` has a null space at some sample (rank below the number of kept
    actuators, as with more actuators than joints), so other forces give the same joint torques."""
    A = np.asarray(act.alignments(q), dtype=float)[:, :, np.asarray(kept, dtype=bool)]  # (T, n, kept)
    return bool(A.shape[2]) and bool(np.any(np.linalg.matrix_rank(A) < A.shape[2]))


def _trajectories(plan: ProblemPlan, spec: FigureSpec) -> list:
    """The problem's trajectory requirements, the one ``spec.trajectory`` names first (resolve checked the name)."""
    trajs = [r for r in (plan.sizing.requirements if plan.sizing else ()) if r.kind == "trajectory"]
    return sorted(trajs, key=lambda r: r.name != spec.trajectory) if spec.trajectory else trajs


def _torques_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """Required against available force of each actuator over a trajectory (``spec.trajectory``, else the first),
    every candidate."""
    o, plan = _sizing_outcome(run, spec)
    title = f"Required and available actuator force over time: {_study_title(run.study)}"
    trajs = _trajectories(plan, spec)
    if o.failed or not trajs:
        return _failed_figure(title, o.error or f"problem {o.name} has no trajectory requirement: nothing varies "
                                                "in time")
    r = trajs[0]
    x = r.times if r.times is not None else np.arange(r.requirement.q.shape[0], dtype=float)
    return plots.fig_sizing_torques(x, "time [s]" if r.times is not None else "sample [-]", _traces(run, o, plan, r),
                                    title=f"{title} (trajectory {r.name}; candidates cheapest first)")


def _torque_speed_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """Operating points of a trajectory (``spec.trajectory``, else the first) in each actuator's torque-speed plane,
    with its sized limits."""
    o, plan = _sizing_outcome(run, spec)
    title = f"Operating points in the torque-speed plane: {_study_title(run.study)}"
    trajs = _trajectories(plan, spec)
    if o.failed or not trajs:
        return _failed_figure(title, o.error or f"problem {o.name} has no trajectory requirement")
    r = trajs[0]
    return plots.fig_torque_speed(_traces(run, o, plan, r), title=f"{title} (trajectory {r.name})")


def _arm_points(rs: ResolvedStudy, q: np.ndarray, axes: tuple[int, int]) -> np.ndarray | None:
    """The base, joints and tip of the arm at posture ``q`` (K, 2) [m] in the drawn plane: a planar arm's, or a
    URDF arm's joint origins and tip projected on the coordinates ``axes`` (those of :func:`_drawn_axes`)."""
    arm = rs.arm
    if not isinstance(arm, PlanarArm):
        skeleton, _ = _skeleton_and_paths(rs, q, ())
        return None if skeleton is None else skeleton[:, list(axes)]
    phi = np.cumsum(q)
    steps = np.column_stack([np.cos(phi), np.sin(phi)]) * np.asarray(arm.lengths, dtype=float)[:, None]
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


#: Binding postures drawn per candidate at most.
MAX_BINDING_DRAWN = 5
#: Actuators at their limit named in a binding figure's legend line at most (the report names them all).
MAX_BINDING_NAMED = 4


def _named_at_limit(actuators) -> str:
    """``a, b, c, d and 14 more`` for a legend line: the first :data:`MAX_BINDING_NAMED` actuators at their limit."""
    names = list(actuators)
    if len(names) <= MAX_BINDING_NAMED + 1:  # "and 1 more" would be longer than the name it hides
        return ", ".join(names)
    return f"{', '.join(names[:MAX_BINDING_NAMED])} and {len(names) - MAX_BINDING_NAMED} more"


def _angles_text(q: np.ndarray) -> str:
    """Joint angles ``q`` [rad] in degrees as the report writes them: ``30, 60`` and ``1.05, 1.22, 0.7`` (4
    significant digits: distinct small angles stay distinct)."""
    return ", ".join(f"{v:.4g}" for v in np.rad2deg(np.asarray(q, dtype=float)))


@dataclass
class _BindingPosture:
    """A posture drawn in a binding figure: its joint angles (n,) [rad], the requirements' samples that bind there
    (``box10 #3``, ``lift t = 0.4 s``) and the actuators at their limit in any of them, in order of first appearance
    (largest price first)."""

    q: np.ndarray
    where: list[str] = field(default_factory=list)
    actuators: list[str] = field(default_factory=list)


def _binding_postures(plan: ProblemPlan, binding) -> dict[tuple, _BindingPosture]:
    """The postures where a candidate's requirements bind (``SizingResult.binding``), at most
    :data:`MAX_BINDING_DRAWN`, largest price first, keyed by their rounded joint angles: the binding rows of every
    vertex, facet and requirement at one posture merged into one."""
    sp = plan.sizing
    assert sp is not None
    out: dict[tuple, _BindingPosture] = {}
    for b in sorted(binding, key=lambda b: -abs(b.dual)):
        r = next((x for x in sp.requirements if x.name == b.requirement), None)
        if r is None or b.sample is None:  # an RMS rating binds over the whole trajectory, at no posture
            continue
        q = np.asarray((r.requirement.postures if r.kind == "task_set" else r.requirement.q)[b.sample], dtype=float)
        key = tuple(np.round(q, 9))
        if key not in out:
            if len(out) >= MAX_BINDING_DRAWN:
                continue  # a posture not drawn; the rows of those drawn are still merged
            out[key] = _BindingPosture(q)
        p = out[key]
        where = (f"{b.requirement} t = {r.times[b.sample]:.3g} s" if r.kind == "trajectory" and r.times is not None
                 else f"{b.requirement} #{b.sample}")
        p.where += [where] if where not in p.where else []
        p.actuators += [a for a in b.actuators if a not in p.actuators]
    return out


def _binding_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """The binding postures of every sized candidate in the workspace."""
    o, plan = _sizing_outcome(run, spec)
    rs = run.study
    title = f"Where the requirements bind: {_study_title(rs)}"
    if o.failed:
        return _failed_figure(title, o.error)
    sp = plan.sizing
    assert sp is not None
    all_q = np.concatenate([r.requirement.postures if r.kind == "task_set" else r.requirement.q
                            for r in sp.requirements], axis=0)
    tips, _, xy_labels, note, axes = _workspace_plane(rs.arm, all_q)
    panels = {}
    for name in o.sizing.ranking:
        res = o.sizing.results[name]
        postures = _binding_postures(plan, res.binding)
        labels = [f"{', '.join(p.where)} ({_angles_text(p.q)} deg): {_named_at_limit(p.actuators)}"
                  for p in postures.values()]
        arms = [_arm_points(rs, p.q, axes) for p in postures.values()]
        btips = [np.atleast_1d(rs.arm.forward_kinematics(p.q))[list(axes)] for p in postures.values()]
        empty = ("no requirement binds: the limit bounds set the limits" if not res.binding else
                 "no binding posture (RMS or speed only)")
        panels[name] = plots.BindingPanel(tips, arms, labels, np.array(btips).reshape(-1, 2), keys=tuple(postures),
                                          empty_text=empty)
    return plots.fig_binding_workspace(panels, xy_labels, title=f"{title} (problem {o.name}; arm drawn at the binding "
                                                                 "postures, largest price first)",
                                       notes=[note] if note else [])


#: The ``savefig`` metadata of each format: no date in an SVG nor software version in a PNG, so that a run's figures
#: are the same bytes each time.
_METADATA = {"svg": {"Date": None}, "png": {"Software": None}}

#: How each kind of figure (``figures[].kind``) is drawn.
_FIGURES: dict[str, Callable[[StudyRun, FigureSpec], Figure]] = {
    "capability": _capability_figure,
    "postures": _postures_figure,
    "indices": _indices_figure,
    "split": _split_figure,
    "pareto": _pareto_figure,
    "polytope3d": _polytope3d_figure,
    "torques": _torques_figure,
    "torque_speed": _torque_speed_figure,
    "binding": _binding_figure,
}


def build_figure(run: StudyRun, spec: FigureSpec) -> Figure:
    """The matplotlib Figure of one ``figures[]`` entry of a run."""
    return _FIGURES[spec.kind](run, spec)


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
            files = F.figure_bytes(build_figure(run, spec), formats, dpi, _METADATA)
            out.update({f"figures/{spec.stem}.{fmt}": data for fmt, data in files.items()})
    return out

