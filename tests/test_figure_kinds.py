"""Every kind of study figure, for every way a posture set is drawn, is a figure a reviewer would accept.

Each test builds the matplotlib Figure of a small study (``optimize.study.figures.build_figure``) and checks what a
reader needs, after drawing it:

* every axes that holds data has an x and a y label with a unit in brackets (``[N]``, ``[deg]``, ``[N$^{2}$]``;
  ``[-]`` for a dimensionless quantity such as w_r; an axis of named categories, such as the problems of a split
  chart, needs a label only), and so has the long axis of every colour bar;
* no legend covers a plotted data point (line vertices, scatter points, patch and mesh vertices) of the axes it may
  cover (its own axes, or every axes for a figure legend);
* every title (the figure's and each axes') lies inside the figure.

And a requested figure that cannot be made is refused by ``check`` (the study's resolution) naming its key.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import Collection, QuadMesh
from matplotlib.patches import Patch
from matplotlib.ticker import FixedFormatter, FuncFormatter

from manipulability.vocabulary import index_unit, output_unit, unit_tex
from optimize.study.errors import StudyError
from optimize.study.figures import build_figure, posture_layout
from optimize.study.loader import load_study
from optimize.study.plots import ParetoTable, fig_pareto
from optimize.study.runner import run_study

UNIT = re.compile(r"\[[^\]]+\]")
CONFIGS = Path(__file__).resolve().parents[1] / "configs"

PAPER_ARM = {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]}
PAPER_ACTUATORS = [
    {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
    {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
    {"name": "biarticular", "joints": {"joint1": 1, "joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
]
PAPER_DESIGNS = [
    {"name": "conventional", "actuators": ["shoulder", "elbow"], "limits": {"shoulder": 1, "elbow": 1},
     "baseline": True},
    {"name": "case1", "c_comp": "sqrt(2)"},
]
THREE_LINK = {
    "arm": {"type": "planar", "lengths": [0.5, 0.4, 0.3], "masses": [2.0, 1.5, 0.8]},
    "actuators": [
        {"name": "shoulder", "joints": {"joint1": 1}, "limit": 1.0},
        {"name": "elbow", "joints": {"joint2": 1}, "limit": 1.0},
        {"name": "wrist", "joints": {"joint3": 1}, "limit": 1.0},
        {"name": "bi", "joints": {"joint1": 1, "joint2": 1}, "limit": 0.5},
    ],
    "designs": [{"name": "conventional", "actuators": ["shoulder", "elbow", "wrist"], "baseline": True},
                {"name": "with_bi"}],
}


def _run(tmp_path, study: dict):
    name = study.setdefault("name", "figure_study")
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    return run_study(load_study(path))


def _paper_study(**extra) -> dict:
    study = {"title": "Figure test on the paper's arm", "arm": PAPER_ARM, "actuators": PAPER_ACTUATORS,
             "designs": PAPER_DESIGNS,
             "postures": {"type": "sweep", "fixed": {"joint1": 30}, "sweep": {"joint": "joint2", "start": 20,
                                                                               "stop": 160, "num": 8}},
             "evaluate": {"measures": ["MFE", "DME"]}}
    study.update(extra)
    return study


# -- what a reviewer checks ------------------------------------------------------------------------------------------

def _drawn_points(ax) -> np.ndarray:
    """Display coordinates (P, 2) of every plotted data point of an axes."""
    pts = []
    for line in ax.get_lines():
        xy = np.asarray(line.get_xydata(), dtype=float)
        if xy.size and line.get_visible():
            pts.append(line.get_transform().transform(xy[np.all(np.isfinite(xy), axis=1)]))
    for c in ax.collections:
        if not c.get_visible():
            continue
        if isinstance(c, QuadMesh):
            xy = np.asarray(c.get_coordinates(), dtype=float).reshape(-1, 2)
            pts.append(c.get_transform().transform(xy))
        elif isinstance(c, Collection) and len(c.get_offsets()):
            pts.append(c.get_offset_transform().transform(np.asarray(c.get_offsets(), dtype=float)))
    for p in ax.patches:
        if isinstance(p, Patch) and p.get_visible() and p is not ax.patch:
            pts.append(p.get_transform().transform(p.get_path().vertices))
    return np.vstack(pts) if pts else np.zeros((0, 2))


def _has_data(ax) -> bool:
    return ax.axison and (bool(ax.get_lines()) or bool(ax.collections) or
                          any(p is not ax.patch for p in ax.patches) or bool(ax.images))


def _categorical(axis) -> bool:
    """An axis whose ticks name things (set with ``set_xticks(positions, labels)``), not numbers."""
    texts = [t.get_text() for t in axis.get_ticklabels()]
    return isinstance(axis.get_major_formatter(), (FixedFormatter, FuncFormatter)) and any(
        t and not re.fullmatch(r"[-\u2212+0-9.e$^{}]+", t) for t in texts)


def _is_colorbar(ax) -> bool:
    return getattr(ax, "_colorbar", None) is not None


def check_reviewer(fig) -> dict:
    """Assert the reviewer's checks on a Figure; returns what was seen (for further assertions)."""
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    seen: dict = {"axes": 0, "colorbars": 0, "legends": 0, "labels": []}
    box = fig.bbox
    data_axes = []
    for ax in fig.axes:
        if _is_colorbar(ax):
            cb = ax._colorbar
            label = ax.get_ylabel() if cb.orientation == "vertical" else ax.get_xlabel()
            assert UNIT.search(label), f"colour bar label without a unit: {label!r}"
            seen["colorbars"] += 1
            continue
        if not _has_data(ax):
            continue
        data_axes.append(ax)
        seen["axes"] += 1
        for which, label in (("x", ax.get_xlabel()), ("y", ax.get_ylabel())):
            axis = ax.xaxis if which == "x" else ax.yaxis
            if _categorical(axis):  # categories (problems): a name, no unit
                assert label, f"categorical {which} axis without a label (title {ax.get_title()!r})"
            else:
                assert UNIT.search(label), f"{which} label without a unit: {label!r} (title {ax.get_title()!r})"
            seen["labels"].append(label)
        if hasattr(ax, "get_zlabel"):
            assert UNIT.search(ax.get_zlabel()), ax.get_zlabel()
    assert data_axes, "a figure without data"
    legends = [(leg, data_axes) for leg in fig.legends] + [(ax.get_legend(), [ax]) for ax in fig.axes
                                                           if ax.get_legend() is not None]
    for leg, axes in legends:
        if not leg.get_visible():
            continue
        lb = leg.get_window_extent(renderer)
        for ax in axes:
            if not _has_data(ax) or not ax.get_lines() and not ax.collections and not ax.patches:
                continue
            pts = _drawn_points(ax)
            inside = ((pts[:, 0] > lb.x0 + 0.5) & (pts[:, 0] < lb.x1 - 0.5) &
                      (pts[:, 1] > lb.y0 + 0.5) & (pts[:, 1] < lb.y1 - 0.5))
            # only what the axes shows: points clipped away outside the axes do not count
            ab = ax.get_window_extent(renderer)
            inside &= (pts[:, 0] >= ab.x0) & (pts[:, 0] <= ab.x1) & (pts[:, 1] >= ab.y0) & (pts[:, 1] <= ab.y1)
            assert not inside.any(), f"the legend covers {int(inside.sum())} data points of {ax.get_title()!r}"
        seen["legends"] += 1
    # a figure legend sits outside every axes (it covers no tick label either); the figure's title over none
    for leg in fig.legends:
        lb = leg.get_window_extent(renderer)
        for ax in data_axes:
            assert not lb.overlaps(ax.get_window_extent(renderer)), f"a figure legend over {ax.get_title()!r}"
    if fig._suptitle is not None:
        sb = fig._suptitle.get_window_extent(renderer)
        for ax in fig.axes:
            if ax.get_title():
                assert not sb.overlaps(ax.title.get_window_extent(renderer)), \
                    f"the figure's title over the axes title {ax.get_title()!r}"
    titles = [fig._suptitle] if fig._suptitle is not None else []
    titles += [ax.title for ax in fig.axes if ax.get_title()]
    for t in titles:
        tb = t.get_window_extent(renderer)
        assert tb.x0 >= box.x0 - 1 and tb.x1 <= box.x1 + 1 and tb.y0 >= box.y0 - 1 and tb.y1 <= box.y1 + 1, \
            f"title outside the figure: {t.get_text()!r} {tb} vs {box}"
    return seen


def _figures(run):
    return {spec.stem: build_figure(run, spec) for spec in run.study.study.figures}


# -- indices over each kind of posture set ---------------------------------------------------------------------------

def test_indices_over_a_sweep_are_lines_against_the_swept_angle(tmp_path):
    study = _paper_study(evaluate={"measures": ["MFE"], "representations": ["ellipsoid", "polytope"]},
                         figures=[{"kind": "indices", "name": "sweep", "measure": "MFE"}])
    run = _run(tmp_path, study)
    assert posture_layout(run.study) == ("sweep", (1,))
    fig = _figures(run)["sweep"]
    seen = check_reviewer(fig)
    assert seen["axes"] == 3 and seen["legends"] == 1
    assert {lab for lab in seen["labels"] if "deg" in lab} == {"joint2 angle [deg]"}
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert ylabels == [f"$w_v$ [{unit_tex('N^2')}]", "$w_m$ [N]", "$w_r$ [-]"]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("as the exact set" in t for t in legend) and any("as the ellipsoid" in t for t in legend)


def test_the_paper_sweep_keeps_figs_7_to_9_with_the_legend_outside(tmp_path):
    study = _paper_study(figures=[{"kind": "indices", "name": "fig8", "measure": "DME"}])
    fig = _figures(_run(tmp_path, study))["fig8"]
    seen = check_reviewer(fig)
    assert seen["legends"] == 1 and not any(ax.get_legend() for ax in fig.axes)
    assert [ax.get_ylabel() for ax in fig.axes] == [f"$w_v$ [{unit_tex('(m/s^2)^2')}]", f"$w_m$ [{unit_tex('m/s^2')}]",
                                                    "$w_r$ [-]"]


def test_indices_over_a_grid_of_two_joints_are_heatmaps_with_unit_colour_bars(tmp_path):
    study = {**THREE_LINK, "title": "Three links over a grid",
             "postures": {"type": "grid", "fixed": {"joint1": 0},
                          "axes": {"joint2": {"start": 30, "stop": 120, "num": 3},
                                   "joint3": {"start": 30, "stop": 120, "num": 3}}},
             "evaluate": {"measures": ["DME"]},
             "figures": [{"kind": "indices", "name": "grid", "measure": "DME"}]}
    run = _run(tmp_path, study)
    assert posture_layout(run.study) == ("grid", (1, 2))
    fig = _figures(run)["grid"]
    seen = check_reviewer(fig)
    assert seen["axes"] == 6 and seen["colorbars"] == 3  # 3 indices x 2 designs, one colour bar per index
    assert all(isinstance(c, QuadMesh) for ax in fig.axes if ax.collections and not _is_colorbar(ax)
               for c in ax.collections)
    panels = [ax for ax in fig.axes if ax.collections and not _is_colorbar(ax)]
    assert {ax.get_xlabel() for ax in panels} == {"joint2 angle [deg]"}
    assert {ax.get_ylabel() for ax in panels} == {"joint3 angle [deg]"}
    bars = [ax.get_ylabel() for ax in fig.axes if getattr(ax, "_colorbar", None) is not None]
    assert any(unit_tex(index_unit("DME", "w_v", 2)) in b for b in bars)
    # the heatmap holds the values of the study at the right cells: conventional w_m at (joint2, joint3) = (30, 120)
    mesh = next(ax for ax in fig.axes if ax.collections and ax.get_title().startswith("mean")
                and ax.get_subplotspec().colspan.start == 0).collections[0]
    w_m = run.get("conventional", "DME").w_m
    q = np.rad2deg(run.study.q)
    k = int(np.flatnonzero((np.isclose(q[:, 1], 30)) & np.isclose(q[:, 2], 120))[0])
    assert np.isclose(mesh.get_array().reshape(3, 3)[2, 0], w_m[k])


@pytest.mark.parametrize("postures", [
    {"type": "random", "count": 7, "ranges": {"joint1": [0, 90], "joint2": [20, 160]}},
    [{"type": "task_points", "points": [[1.2, 0.8], [1.0, 1.0], [0.6, 1.2]], "initial": [20, 80]},
     {"type": "list", "angles": [[0, 90], [45, 45]]}],
], ids=["random", "task_points_and_list"])
def test_indices_over_other_posture_sets_are_drawn_at_the_tip_in_the_workspace(tmp_path, postures):
    study = _paper_study(postures=postures, evaluate={"measures": ["MFE"]},
                         figures=[{"kind": "indices", "name": "workspace", "measure": "MFE"}])
    run = _run(tmp_path, study)
    assert posture_layout(run.study) == ("workspace", ())
    fig = _figures(run)["workspace"]
    seen = check_reviewer(fig)
    assert seen["colorbars"] == 3 and seen["legends"] == 1
    assert set(seen["labels"]) == {"tip x [m]", "tip y [m]"}
    tip = run.study.arm.forward_kinematics(run.study.q)
    ax = next(a for a in fig.axes if a.collections)
    np.testing.assert_allclose(np.asarray(ax.collections[-1].get_offsets()), tip, atol=1e-12)
    assert any(np.allclose(line.get_xydata(), [[0.0, 0.0]]) for line in ax.get_lines())  # the arm's base


def test_a_spatial_arm_is_drawn_in_the_plane_its_tip_moves_most_in(tmp_path):
    """A URDF arm with a position task: its yaw held, the tip moves in the x-z plane, where the base (the first
    joint, 0.1 m up) is marked; w_v is a volume, in N^3."""
    shutil.copy(CONFIGS / "urdf" / "arm3.urdf", tmp_path / "arm3.urdf")
    study = {"arm": {"type": "urdf", "path": "arm3.urdf", "tip_frame": "tool", "task": "position",
                     "gravity": [0, 0, 0]},
             "actuators": [{"name": m, "joints": {j: 1}, "limit": 10} for m, j in
                           (("yaw", "base_yaw"), ("shoulder", "shoulder"), ("elbow", "elbow"))],
             "postures": {"type": "random", "count": 6, "ranges": {"shoulder": [0, 60], "elbow": [30, 120]},
                          "fixed": {"base_yaw": 0}},
             "evaluate": {"measures": ["MFE"]},
             "figures": [{"kind": "indices", "name": "space", "measure": "MFE"}]}
    run = _run(tmp_path, study)
    fig = _figures(run)["space"]
    seen = check_reviewer(fig)
    assert set(seen["labels"]) == {"tip x [m]", "tip z [m]"}
    assert "projected on the x-z plane" in fig._suptitle.get_text()
    assert "(y = 0 m at every posture)" in fig._suptitle.get_text()  # not "y from 0 to 0 m"
    bars = [ax.get_ylabel() for ax in fig.axes if getattr(ax, "_colorbar", None) is not None]
    assert any(f"[{unit_tex('N^3')}]" in b for b in bars)
    ax = next(a for a in fig.axes if a.collections)
    assert any(np.allclose(line.get_xydata(), [[0.0, 0.1]]) for line in ax.get_lines())



def test_the_binding_figure_of_a_urdf_arm_draws_the_arm_at_each_binding_posture(tmp_path):
    """A URDF arm sized for a force box under gravity, its yaw held at 0 (the arm moves in the x-z plane): each
    binding posture is drawn as the arm, from the first joint's origin (0.1 m up) through the shoulder (0.2 m up) and
    the elbow (0.4 m along the upper arm, as the URDF says) to the tip at that posture."""
    shutil.copy(CONFIGS / "urdf" / "arm3.urdf", tmp_path / "arm3.urdf")
    study = {"arm": {"type": "urdf", "path": "arm3.urdf", "tip_frame": "tool", "task": "position"},
             "actuators": [{"name": m, "joints": {j: 1}, "limit": 10} for m, j in
                           (("yaw", "base_yaw"), ("shoulder", "shoulder"), ("elbow", "elbow"))],
             "postures": {"type": "list", "angles": [[0, 10, 90], [0, 40, 60], [0, 70, 30]]},
             "evaluate": {"measures": ["MFE"]},
             "optimize": [{"name": "size", "kind": "sizing", "candidates": ["base"],
                           "requirements": {"task_sets": [{"measure": "MFE", "box": [5, 5, 5]}]}}],
             "figures": [{"kind": "binding", "name": "binding"}]}
    run = _run(tmp_path, study)
    fig = _figures(run)["binding"]
    ax = fig.axes[0]
    drawn = [line for line in ax.get_lines() if len(line.get_xydata()) > 1]
    labels = [line.get_label() for line in drawn]
    assert drawn and all(lab.startswith("MFE_1 #") for lab in labels), labels
    for line, lab in zip(drawn, labels):
        q = np.deg2rad([float(v) for v in lab.split("(")[1].split(" deg")[0].split(", ")])
        pts = line.get_xydata()
        tip = run.study.arm.forward_kinematics(q)
        assert pts.shape == (4, 2)
        np.testing.assert_allclose(pts[0], [0.0, 0.1], atol=1e-12)
        np.testing.assert_allclose(pts[1], [0.0, 0.2], atol=1e-12)
        assert np.linalg.norm(pts[2] - pts[1]) == pytest.approx(0.4, rel=1e-12)
        np.testing.assert_allclose(pts[3], tip[[0, 2]], atol=1e-12)


def test_a_binding_posture_has_one_colour_in_every_candidates_panel(tmp_path):
    """Two candidates sized for the same force box bind at postures in different price orders; a posture drawn in
    both panels (its label up to the colon names requirement, sample and angles) has the same colour in both."""
    study = {"arm": {"type": "planar", "lengths": [0.4, 0.3, 0.2], "masses": [2.0, 1.5, 0.5], "gravity": 9.81},
             "actuators": [{"name": "s", "joints": {"joint1": 1}, "limit": 10},
                           {"name": "e", "joints": {"joint2": 1}, "limit": 10},
                           {"name": "w", "joints": {"joint3": 1}, "limit": 10},
                           {"name": "se", "joints": {"joint1": 1, "joint2": 1}, "limit": 10}],
             "designs": [{"name": "mono", "actuators": ["s", "e", "w"]}, {"name": "bi"}],
             "postures": {"type": "list", "angles": [[0, 30, 30], [40, 60, -20], [80, 90, 10], [20, 120, 40],
                                                      [60, 20, 80]]},
             "evaluate": {"measures": ["MFE"]},
             "optimize": [{"name": "size", "kind": "sizing", "candidates": ["mono", "bi"],
                           "requirements": {"task_sets": [{"measure": "MFE", "box": [5, 12]}]}}],
             "figures": [{"kind": "binding", "name": "binding"}]}
    fig = _figures(_run(tmp_path, study))["binding"]
    colours: dict[str, set] = {}
    orders = []
    for ax in fig.axes:
        drawn = [line for line in ax.get_lines() if len(line.get_xydata()) > 1]
        orders.append([line.get_label().split(":")[0] for line in drawn])
        for line in drawn:
            colours.setdefault(line.get_label().split(":")[0], set()).add(line.get_color())
    shared = set(orders[0]) & set(orders[1])
    assert [k for k in orders[0] if k in shared] != [k for k in orders[1] if k in shared]  # other price orders
    assert shared and all(len(colours[k]) == 1 for k in shared), colours
    assert len({next(iter(colours[k])) for k in colours}) == len(colours)  # different postures, different colours


def test_a_torque_speed_figure_of_motors_and_a_cable_gives_each_column_its_unit(tmp_path):
    """Motors [N m, rad/s] and a cable over pulleys [N, m/s] sized for a trajectory: the rows cannot say one unit,
    so each column's title does."""
    study = {"arm": {"type": "planar", "lengths": [0.4, 0.3], "masses": [2.0, 1.2], "gravity": 9.81},
             "actuators": [{"name": "sh", "joints": {"joint1": 1}, "limit": 10},
                           {"name": "el", "joints": {"joint2": 1}, "limit": 10},
                           {"name": "cable", "unit": "N", "joints": {"joint1": 0.04, "joint2": 0.03},
                            "limit": {"lower": 0, "upper": 200}}],
             "postures": {"type": "list", "angles": [[30, 60]]},
             "evaluate": {"measures": ["MFE"]},
             "optimize": [{"name": "size", "kind": "sizing", "candidates": ["base"], "cost": {"cable": 0.01},
                           "requirements": {"trajectories": [{"waypoints": [[0, 30], [60, 90]], "durations": [1.0],
                                                              "samples": 10, "speed": True}]}}],
             "figures": [{"kind": "torque_speed", "name": "ts"}]}
    fig = _figures(_run(tmp_path, study))["ts"]
    assert [ax.get_title() for ax in fig.axes] == ["sh [N m]", "el [N m]", "cable [N]"]
    assert fig.axes[0].get_ylabel() == "base\nforce or torque"
    assert [ax.get_xlabel() for ax in fig.axes] == ["actuator speed [rad/s]"] * 2 + ["actuator speed [m/s]"]


def test_a_split_figure_gives_each_groups_total_in_its_own_actuators_unit(tmp_path):
    """Motors [N m] and a cable [N]: the motors-only candidate's total is in N m, the one with the cable gives one
    total per unit (it gave their sum, 'N or N m'), and each bar is a share of its own unit's total."""
    study = {"arm": {"type": "planar", "lengths": [0.4, 0.3], "masses": [2.0, 1.2], "gravity": 9.81},
             "actuators": [{"name": "sh", "joints": {"joint1": 1}, "limit": 10},
                           {"name": "el", "joints": {"joint2": 1}, "limit": 10},
                           {"name": "cable", "unit": "N", "joints": {"joint1": 0.04, "joint2": 0.03},
                            "limit": {"lower": 0, "upper": 200}}],
             "designs": [{"name": "motors", "actuators": ["sh", "el"], "baseline": True}, {"name": "with_cable"}],
             "postures": {"type": "list", "angles": [[30, 60], [60, 90]]},
             "evaluate": {"measures": ["MFE"]},
             "optimize": [{"name": "size", "kind": "sizing", "candidates": ["motors", "with_cable"],
                           "cost": {"cable": 0.01},
                           "requirements": {"task_sets": [{"measure": "MFE", "box": [20, 20]}]}}],
             "figures": [{"kind": "split", "name": "split"}]}
    fig = _figures(_run(tmp_path, study))["split"]
    ticks = {t.get_text().split(" sized")[0]: t.get_text().replace("\n", " ") for t in fig.axes[0].get_xticklabels()}
    assert re.search(r"half-range total [\d.]+ N m\)", ticks["motors"]), ticks
    assert re.search(r"half-range totals [\d.]+ N m \+ [\d.]+ N\)", ticks["with_cable"]), ticks
    ax = fig.axes[0]
    cable = [p.get_height() for p in ax.containers[2]]  # one bar per candidate; the motors-only one has none
    assert cable[1] == pytest.approx(100.0)  # the only actuator in N: all of the total in N
    motors = [p.get_height() for c in ax.containers[:2] for p in c]
    assert motors[1] + motors[3] == pytest.approx(100.0)  # the motors of with_cable: all of its N m


# -- Pareto fronts, splits ---------------------------------------------------------------------------------------------

PARETO = {"name": "force_vs_acc", "kind": "pareto", "start": "case1", "budget": 2, "points": 3,
          "objectives": [{"measure": "MFE", "index": "w_m", "c_comp": "sqrt(2)"},
                         {"measure": "DME", "index": "w_m", "c_comp": "sqrt(2)"}]}


def test_a_reference_design_of_another_total_says_so_on_the_front(tmp_path):
    """A reference that spends 3 N m sits above the front of a 2 N m budget for its total, not its split: its legend
    entry gives both totals (a designer read it as beating the optimiser)."""
    designs = PAPER_DESIGNS + [{"name": "strong", "actuators": ["shoulder", "elbow"],
                                "limits": {"shoulder": 1.5, "elbow": 1.5}}]
    study = _paper_study(designs=designs, optimize=[PARETO],
                         figures=[{"kind": "pareto", "name": "pareto", "problem": "force_vs_acc"}])
    legend = [t.get_text() for t in _figures(_run(tmp_path, study))["pareto"].legends[0].get_texts()]
    assert "strong, total 3 N m, the front's 2 (reference design)" in legend
    assert "conventional (reference design)" in legend


def test_a_pareto_front_shows_the_reference_designs_units_and_each_points_design(tmp_path):
    study = _paper_study(optimize=[PARETO], figures=[{"kind": "pareto", "name": "pareto", "problem": "force_vs_acc"},
                                                     {"kind": "split", "name": "split"}])
    run = _run(tmp_path, study)
    figs = _figures(run)
    fig = figs["pareto"]
    seen = check_reviewer(fig)
    ax = next(a for a in fig.axes if a.get_lines())
    assert ax.get_xlabel() == "MFE $w_m$, ellipsoid, mean over postures [N]"
    assert ax.get_ylabel() == f"DME $w_m$, ellipsoid, mean over postures [{unit_tex('m/s^2')}]"
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "conventional (reference design)" in legend and "case1, c_comp = 1.41 (reference design)" in legend
    assert seen["legends"] == 1 and "force_vs_acc" not in fig._suptitle.get_text()
    # the reference designs sit where the objectives put them
    from optimize.evaluate import objective_value
    rs = run.study
    plan = rs.problems[0]
    case1 = next(d for d in rs.designs if d.name == "case1")
    a = objective_value(plan.objectives[0], rs.arm, rs.arm.posture_data(rs.q), case1.actuation)
    marks = [line for line in ax.get_lines() if line.get_label().startswith("case1")]
    assert np.isclose(marks[0].get_xdata()[0], a)
    table = next(a for a in fig.axes if a.tables).tables[0]
    cells = table.get_celld()
    assert not any("total" in label for label in legend)  # both reference designs spend the front's budget of 2
    assert [cells[0, j].get_text().get_text() for j in range(3)] == ["shoulder\n[N m]", "elbow\n[N m]",
                                                                     "biarticular\n[N m]"]
    # a Pareto-only study: the split figure shows the front's points, labelled with actuator names
    split = figs["split"]
    check_reviewer(split)
    ax = split.axes[0]
    assert [t.get_text() for t in split.legends[0].get_texts()] == ["shoulder", "elbow", "biarticular"]
    ticks = [t.get_text() for t in ax.get_xticklabels()]
    assert len(ticks) == len(run.outcomes[0].front_designs) and ticks[0].startswith("point 1")
    assert all("N m" in t for t in ticks)


def test_a_front_over_free_moment_arms_tables_them_and_stars_those_on_a_bound(tmp_path):
    problem = {**PARETO, "points": 2, "solver": {"starts": 1},
               "free_alignment": {"biarticular": {"joint1": [0.2, 1.4], "joint2": [0.2, 1.4]}}}
    study = _paper_study(optimize=[problem], figures=[{"kind": "pareto", "name": "pareto", "problem": "force_vs_acc"},
                                                      {"kind": "split", "name": "split"}])
    study["postures"]["sweep"]["num"] = 4
    run = _run(tmp_path, study)
    figs = _figures(run)
    check_reviewer(figs["pareto"])
    cells = next(a for a in figs["pareto"].axes if a.tables).tables[0].get_celld()
    heads = [cells[0, j].get_text().get_text() for j in range(5)]
    assert heads[3:] == ["a(joint1,\nbiarticular)\n[-]", "a(joint2,\nbiarticular)\n[-]"]
    front = run.outcomes[0].result
    for i, point in enumerate(front.points):
        for j, v in enumerate(point.alignment_values):
            text = cells[i + 1, 3 + j].get_text().get_text()
            assert float(text.rstrip("*")) == pytest.approx(v, rel=2e-3)
            assert text.endswith("*") == (min(abs(v - 0.2), abs(v - 1.4)) <= 1e-5 * 1.4)
    assert "limits and moment arms free" in figs["pareto"]._suptitle.get_text()
    check_reviewer(figs["split"])
    ticks = [t.get_text().replace("\n", " ") for t in figs["split"].axes[0].get_xticklabels()]
    assert all("moment arms a(joint1, biarticular) =" in t for t in ticks)


def test_failed_front_points_are_ticks_on_the_epsilon_axis_outside_the_legend():
    fig = fig_pareto(np.array([[3.0, 1.0], [2.8, 1.05], [2.5, 1.1]]), ("a [N]", "b [m/s$^2$]"),
                     references=[("conventional", 2.0, 0.9)], title="A front with two failed points",
                     table=ParetoTable(("shoulder [N m]",), (("0.6",), ("0.7",), ("0.8",))),
                     failed=[1.12, 1.14, float("nan")])
    check_reviewer(fig)
    ax = fig.axes[0]
    ticks = next(line for line in ax.get_lines() if "no solution" in line.get_label())
    np.testing.assert_allclose(ticks.get_ydata(), [1.12, 1.14])
    assert ax.get_ylim()[1] > 1.14  # the failed bounds are inside the axis


def test_split_charts_name_actuators_and_problems_not_ids(tmp_path):
    optimize = [
        {"name": "p_wm", "start": "case1", "budget": 2, "objective": {"measure": "MFE", "index": "w_m",
                                                                       "c_comp": "sqrt(2)"}},
        {"name": "p_worst", "start": "case1", "budget": 2, "objective": {"measure": "DME", "index": "w_m",
                                                                          "aggregate": "min", "c_comp": "sqrt(2)"}},
        {"name": "topo", "kind": "topologies", "budget": 2, "topologies": ["conventional", "case1"],
         "objective": {"measure": "MFE", "index": "w_m"}},
    ]
    study = _paper_study(optimize=optimize, figures=[{"kind": "split", "name": "split"}])
    run = _run(tmp_path, study)
    fig = _figures(run)["split"]
    check_reviewer(fig)
    ax = fig.axes[0]
    assert ax.get_ylabel().startswith("share of the total output [%]")
    # above each bar its share and the limit to build: for symmetric limits that is the share of the total 2 N m
    # (a muscle's share fell while its limit stayed, and read as weakened)
    notes = [t.get_text().split("\n") for t in ax.texts if "\n" in t.get_text()]
    assert len(notes) == 3 + 3 + 2 + 3  # the two optima, the conventional and the case1 topologies
    for share, limit in notes:
        assert float(limit) == pytest.approx(float(share) / 100 * 2, abs=0.011)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["shoulder", "elbow", "biarticular"]
    ticks = [t.get_text().replace("\n", " ") for t in ax.get_xticklabels()]
    assert len(ticks) == 4 and all("total 2 N m" in t for t in ticks)
    assert "max MFE $w_m$, ellipsoid, mean over postures" in ticks[0]
    assert "worst posture" in ticks[1] and ticks[2].startswith("topology conventional")
    assert not any(pid in " ".join(ticks) for pid in ("p_wm", "p_worst", "optimum_"))
    assert "Figure test on the paper" in ax.get_title()


def test_a_split_figure_of_one_problem_draws_that_problem_alone(tmp_path):
    """``problem`` on a split figure selects the problem drawn (it was accepted and ignored): a Pareto front beside an
    optimize problem, which the default figure leaves out, and the optimize problem alone."""
    optimize = [
        {"name": "p_wm", "start": "case1", "budget": 2, "objective": {"measure": "MFE", "index": "w_m"}},
        {"name": "front", "kind": "pareto", "start": "case1", "budget": 2, "points": 3,
         "objectives": [{"measure": "MFE", "index": "w_m"}, {"measure": "DME", "index": "w_m"}]},
    ]
    figures = [{"kind": "split", "name": "every"}, {"kind": "split", "name": "of_front", "problem": "front"},
               {"kind": "split", "name": "of_wm", "problem": "p_wm"}]
    run = _run(tmp_path, _paper_study(optimize=optimize, figures=figures))
    front = next(o for o in run.outcomes if o.name == "front")
    wm = next(o for o in run.outcomes if o.name == "p_wm")
    drawn = {}
    for stem, fig in _figures(run).items():
        check_reviewer(fig)
        ax = fig.axes[0]
        drawn[stem] = [t.get_text().replace("\n", " ") for t in ax.get_xticklabels()]
        heights = sorted(p.get_height() for p in ax.patches if p.get_height() > 0)
        if stem == "of_front":  # one bar group per point, the shares of that point's limits
            want = sorted(np.concatenate([100 * np.asarray(a.half_range) / np.sum(a.half_range)
                                          for a in front.front_designs]))
            np.testing.assert_allclose(heights, want, rtol=1e-3)
    assert len(drawn["every"]) == 1 and drawn["of_wm"] == drawn["every"]
    assert len(drawn["of_front"]) == len(front.front_designs) == 3
    assert drawn["of_front"][0].startswith("point 1")
    assert "Pareto front" in _figures(run)["of_front"].axes[0].get_title()
    assert len(wm.optimum) == 1


@pytest.mark.parametrize("kind, extra", [("indices", {"measure": "MFE"}),
                                          ("capability", {"measure": "MFE", "posture": [30, 60]})])
def test_a_figure_of_designs_refuses_a_problem_it_would_ignore(tmp_path, kind, extra):
    optimize = [{"name": "p_wm", "start": "case1", "budget": 2, "objective": {"measure": "MFE", "index": "w_m"}}]
    study = _paper_study(optimize=optimize, figures=[{"kind": kind, "problem": "p_wm", **extra}])
    path = tmp_path / "refused.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    with pytest.raises(StudyError, match="figure draws designs") as err:
        load_study(path)
    assert err.value.key == "figures[0].problem"


# -- capability regions, postures --------------------------------------------------------------------------------------

def test_the_force_region_of_a_three_joint_arm_is_drawn(tmp_path):
    study = {**THREE_LINK, "postures": {"type": "list", "angles": [[0, 60, 60]]},
             "evaluate": {"measures": ["MFE", "DME"]},
             "figures": [{"kind": "capability", "name": "force", "measure": "MFE", "posture": [0, 60, 60]},
                         {"kind": "capability", "name": "accel", "measure": "DME", "posture": [0, 60, 60]}]}
    run = _run(tmp_path, study)
    for stem, measure in (("force", "MFE"), ("accel", "DME")):
        fig = _figures(run)[stem]
        seen = check_reviewer(fig)
        assert seen["axes"] == 2  # one panel per design
        unit = unit_tex(output_unit(measure, 2))
        assert all(f"[{unit}]" in lab for lab in seen["labels"])
        panel = next(a for a in fig.axes if a.patches)
        polygon = panel.patches[0].get_xy()
        assert len(polygon) >= 4  # the exact set: a polygon (a section of the 3-D torque box)
        assert "3 joints on a planar task" in fig._suptitle.get_text()


def test_a_design_without_a_force_set_says_so_in_its_panel(tmp_path):
    """Under gravity, a design too weak to hold the arm has no static force set: its panel says so, the others draw."""
    study = {**THREE_LINK, "arm": {**THREE_LINK["arm"], "gravity": 9.81},
             "actuators": [{**a, "limit": 12.0} for a in THREE_LINK["actuators"]],
             "designs": [*THREE_LINK["designs"], {"name": "weak", "limits": {"shoulder": 1, "elbow": 1, "wrist": 0.5,
                                                                             "bi": 0.5}}],
             "postures": {"type": "list", "angles": [[0, 30, 30]]}, "evaluate": {"measures": ["MFE"]},
             "figures": [{"kind": "capability", "name": "force", "measure": "MFE", "posture": [0, 30, 30]}]}
    fig = _figures(_run(tmp_path, study))["force"]
    check_reviewer(fig)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert len(titles) == 3 and "cannot hold the arm against gravity" in titles[2].replace("\n", " ")
    assert all("$w_v$" in t for t in titles[:2])


def test_shapes_along_the_arm(tmp_path):
    designs = [{**d, "description": "a description of 46 characters, panel title"}
               for d in PAPER_DESIGNS]
    study = _paper_study(designs=designs, figures=[{"kind": "postures", "name": "fig6", "measure": "MFE",
                                                    "postures": [[30, 120], [30, 60]]}])
    fig = _figures(_run(tmp_path, study))["fig6"]
    seen = check_reviewer(fig)
    assert set(seen["labels"]) == {"x [m]", "y [m]"} and seen["legends"] == 1


# -- figures that cannot be made are refused by check ----------------------------------------------------------------

@pytest.mark.parametrize("change, key, words", [
    (lambda s: s.update(figures=[{"kind": "split"}]), "figures[0].kind", "no design problem"),
    (lambda s: s.update(arm={"type": "planar", "lengths": [1.0, 1.0, 1.0], "masses": [1.0, 1.0, 1.0]},
                        postures={"type": "list", "angles": [[0, 30, 30]]},
                        actuators=[{"name": f"m{j}", "joints": {f"joint{j}": 1}, "limit": 1} for j in (1, 2, 3)],
                        designs=[], figures=[{"kind": "postures", "measure": "MFE"}]),
     "figures[0].kind", "2-link planar arm"),
    (lambda s: s.update(figures=[{"kind": "capability", "measure": "MFE", "posture": [30, 60, 10]}]),
     "figures[0].posture", "expected 2 joint angles"),
    (lambda s: s.update(designs=[{"name": f"d{k}", "limits": {"shoulder": 0.1 + 0.01 * k}} for k in range(12)],
                        figures=[{"kind": "capability", "measure": "MFE", "posture": [30, 60]}]),
     "figures[0].designs", "at most 12 designs"),
])
def test_check_refuses_a_figure_that_cannot_be_made(tmp_path, change, key, words):
    study = _paper_study()
    change(study)
    path = tmp_path / "refused.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    with pytest.raises(StudyError, match=words) as err:
        load_study(path)
    assert err.value.key == key


def test_sizing_traces_name_torques_and_forces_and_keep_the_legend_inside_a_narrow_figure():
    """A motor's axis is a torque [N m] and a cable's a force [N] (motors read "force [N m]" before); with one
    candidate the figure is one narrow column, and its legend (two rows of two) must fit inside it."""
    from optimize.study.plots import ActuatorTrace, fig_sizing_torques

    t = np.linspace(0.0, 1.0, 20)
    traces = {"coupled": {
        "motor": ActuatorTrace(np.sin(3 * t), 3 * np.cos(3 * t), (-1.5, 1.5), rms_limit=0.8),
        "cable": ActuatorTrace(40 + 30 * t, 0.01 + 0 * t, (0.0, 100.0), unit="N", speed_unit="m/s", rms_limit=60.0)}}
    fig = fig_sizing_torques(t, "time [s]", traces, title="sizing")
    FigureCanvasAgg(fig).draw()
    assert [ax.get_ylabel() for ax in fig.axes] == ["motor\ntorque [N m]", "cable\nforce [N]"]
    legend = fig.legends[0]
    box, frame = legend.get_window_extent(), fig.bbox
    assert box.x0 >= frame.x0 - 1 and box.x1 <= frame.x1 + 1, (box, frame)
