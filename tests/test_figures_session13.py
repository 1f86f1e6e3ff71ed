"""Faults a designer found in the study figures (session 13), each checked against facts the figure does not make.

* A binding figure names, at each posture it draws, every actuator at its limit there: those whose force (from the
  sizing result's forces, ``SizingResult.forces``) reaches the sized limit at any binding vertex of any requirement
  at that posture; and it prints the posture's angles so that the study file's angles can be read back.
* A figure of designs (capability, polytope3d, postures) draws by default every design of the run, the optima and
  sized candidates too (``figures[].designs``: "default: all"); the exact sets it draws are those computed here from
  each design; one with a panel per design names those it cannot fit.
  Side by side, the panels' titles keep white space between them.
* An IME figure gives the payload mass of the study file.
* A split figure is built under the house style, as every other figure (its ``@styled`` had slipped onto the
  ``SplitRow`` record above it).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_support import run_yaml_study, study_figure  # noqa: E402
from matplotlib.patches import Polygon

from manipulability.polytopes import capability_polytope
from optimize.study.figures import MAX_BINDING_NAMED
from optimize.study.loader import load_study
from optimize.study.plots import STYLE, SplitRow, fig_split

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

FINGER = {
    "name": "finger",
    "title": "Tendon finger sized for fingertip force",
    "arm": {"type": "planar", "lengths": [0.045, 0.028, 0.022], "masses": [0.025, 0.012, 0.008], "gravity": 9.81},
    "actuators": [
        {"name": "FDP", "joints": {"joint1": 0.010, "joint2": 0.008, "joint3": 0.006}, "unit": "N",
         "limit": {"lower": 0, "upper": 200, "bounds": [0, 400]}},
        {"name": "FDS", "joints": {"joint1": 0.010, "joint2": 0.008}, "unit": "N",
         "limit": {"lower": 0, "upper": 200, "bounds": [0, 400]}},
        {"name": "EDC", "joints": {"joint1": -0.009, "joint2": -0.006, "joint3": -0.004}, "unit": "N",
         "limit": {"lower": 0, "upper": 200, "bounds": [0, 400]}},
        {"name": "intrinsic", "joints": {"joint1": 0.007, "joint2": -0.005, "joint3": -0.004}, "unit": "N",
         "limit": {"lower": 0, "upper": 200, "bounds": [0, 400]}},
        {"name": "ORL", "joints": {"joint1": -0.004, "joint2": 0.004, "joint3": -0.003}, "unit": "N",
         "limit": {"lower": 0, "upper": 200, "bounds": [0, 400]}},
    ],
    "designs": [{"name": "five_tendons", "baseline": True},
                {"name": "four_tendons", "actuators": ["FDP", "EDC", "intrinsic", "ORL"]}],
    "evaluate": {"measures": ["MFE"], "representations": ["ellipsoid", "polytope"]},
    "optimize": [{"name": "fingertip", "kind": "sizing", "candidates": ["five_tendons", "four_tendons"],
                  "requirements": {"task_sets": [{"name": "box10", "measure": "MFE", "box": [10, 10]},
                                                 {"name": "ball", "measure": "MFE",
                                                  "ball": {"radius": 14, "directions": 24, "fit": "outer"}}]}}],
}

PAPER = {
    "title": "Paper arm with an optimised split",
    "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
    "actuators": [
        {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
        {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
        {"name": "biarticular", "joints": {"joint1": 1, "joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
    ],
    "designs": [{"name": "conventional", "actuators": ["shoulder", "elbow"], "limits": {"shoulder": 1, "elbow": 1},
                 "baseline": True},
                {"name": "case1"}],
    "postures": {"type": "sweep", "fixed": {"joint1": 30}, "sweep": {"joint": "joint2", "start": 20, "stop": 160,
                                                                      "num": 5}},
    "evaluate": {"measures": ["MFE", "DME"]},
    "optimize": [{"name": "best_w_m", "start": "case1", "budget": 2,
                  "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope", "aggregate": "min"}}],
}

URDF = {
    "title": "Differential drive on a 3-joint URDF arm",
    "arm": {"type": "urdf", "path": str(CONFIGS / "urdf" / "arm3.urdf"), "tip_frame": "tool", "task": "position"},
    "actuators": [
        {"name": "yaw_m", "joints": {"base_yaw": 1}, "limit": {"value": 8, "bounds": [2, 20]}},
        {"name": "shoulder_m", "joints": {"shoulder": 1}, "limit": {"value": 16, "bounds": [0, 25]}},
        {"name": "elbow_m", "joints": {"elbow": 1}, "limit": {"value": 12, "bounds": [0, 25]}},
        {"name": "diff_a", "joints": {"shoulder": 0.5, "elbow": 0.5}, "limit": {"value": 14, "bounds": [0, 25]}},
        {"name": "diff_b", "joints": {"shoulder": 0.5, "elbow": -0.5}, "limit": {"value": 14, "bounds": [0, 25]}},
    ],
    "designs": [{"name": "direct", "actuators": ["yaw_m", "shoulder_m", "elbow_m"], "baseline": True},
                {"name": "differential", "actuators": ["yaw_m", "diff_a", "diff_b"]}],
    "postures": [{"type": "task_points", "points": [[0.4, 0.0, 0.35], [0.45, 0.1, 0.3], [0.5, -0.1, 0.25]],
                  "initial": [0, 30, 60]}],
    "evaluate": {"measures": ["MFE", "IME"], "representations": ["polytope"], "payload_mass": 1.5},
    "optimize": [{"name": "split_ime", "start": "differential", "budget": 36,
                  "objective": {"measure": "IME", "index": "w_m", "representation": "polytope", "aggregate": "min"}},
                 {"name": "direct_vs_diff", "kind": "topologies", "budget": 36,
                  "topologies": ["direct", "differential"],
                  "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope"}}],
}




# -- the binding figure ------------------------------------------------------------------------------------------------

def _at_limit(res, requirement: str, sample: int, vertex: int) -> set[str]:
    """The actuators whose force at a vertex of a task set reaches the sized limit max(|lower|, |upper|)."""
    act = res.actuation
    limit = np.maximum(np.abs(act.lower), np.abs(act.upper))
    force = np.asarray(res.forces[requirement], dtype=float)[sample, vertex]
    return {a for a, f, lim in zip(act.names, force, limit) if lim > 0 and abs(f) >= (1 - 1e-4) * lim}


_BINDING_LINE = re.compile(r"\((?P<angles>[^()]*) deg\): (?P<actuators>.*)$")


@pytest.mark.parametrize("angles", [
    [[20, 30, 20], [40, 50, 30], [10, 20, 10], [60, 70, 40]],
    # angles a designer typed in radians: distinct, all under 1.3 deg
    [[0.35, 0.52, 0.35], [0.7, 0.87, 0.52], [0.17, 0.35, 0.17], [1.05, 1.22, 0.7]],
])
def test_a_binding_posture_names_every_actuator_at_its_limit_there(tmp_path, angles):
    """Several vertices (of one or two requirements) bind at one posture, each with other actuators at their limit:
    the posture's legend line names all of them, and its angles read back as the study file's."""
    run = run_yaml_study(tmp_path, {**FINGER, "postures": {"type": "list", "angles": angles},
                          "figures": [{"kind": "binding", "name": "binding"}]})
    sizing = next(o for o in run.outcomes if o.kind == "sizing").sizing
    fig = study_figure(run, "binding")
    merged = 0
    for ax in fig.axes:
        res = sizing.results[ax.get_title()]
        expected: dict[int, set[str]] = {}  # posture -> actuators at their limit at a binding vertex there
        for b in res.binding:
            expected.setdefault(b.sample, set()).update(_at_limit(res, b.requirement, b.sample, b.vertex))
        found: dict[int, set[str]] = {}
        for text in ax.get_legend().get_texts():
            m = _BINDING_LINE.search(text.get_text().replace("\n", " "))
            if m is None:  # the grey tips and the base
                continue
            shown = np.array([float(v) for v in m["angles"].split(",")])
            posture = [k for k, a in enumerate(angles) if np.allclose(shown, a, rtol=1e-3, atol=1e-9)]
            assert len(posture) == 1, (m["angles"], angles)
            named, _, more = m["actuators"].partition(" and ")
            found[posture[0]] = set(named.split(", "))
            if more:  # "a, b, c, d and 2 more": the first ones named, the others counted
                assert len(found[posture[0]]) == MAX_BINDING_NAMED
                assert found[posture[0]] < expected[posture[0]], (m["actuators"], expected[posture[0]])
                assert more == f"{len(expected[posture[0]]) - MAX_BINDING_NAMED} more"
                found[posture[0]] = expected[posture[0]]
        assert found == expected, ax.get_title()
        merged += sum(len({b.vertex for b in res.binding if b.sample == s}) > 1 for s in expected)
    assert merged  # the case of the fault: one posture, several binding vertices with their own actuators


# -- the designs a figure draws ----------------------------------------------------------------------------------------

def _polygons(fig) -> list[np.ndarray]:
    return [p.get_xy()[:-1] for ax in fig.axes for p in ax.patches if isinstance(p, Polygon)]


def _same_vertices(a: np.ndarray, b: np.ndarray) -> bool:
    """Two polygons with the same vertices, in any order (each vertex of one within 1e-6 of the scale of one of the
    other's)."""
    if a.shape != b.shape:
        return False
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    tol = 1e-6 * max(float(np.abs(a).max()), 1e-12)
    return bool(np.all(d.min(axis=1) <= tol) and np.all(d.min(axis=0) <= tol))


def test_a_capability_figure_draws_every_design_of_the_run_by_default(tmp_path):
    """No ``designs``: the exact force set of each design of the run (references and the optimum) is drawn once."""
    run = run_yaml_study(tmp_path, {**PAPER, "figures": [{"kind": "capability", "name": "force", "measure": "MFE",
                                                "posture": [30, 90]},
                                               {"kind": "postures", "name": "shapes", "measure": "MFE",
                                                "postures": [[30, 120], [30, 60]]}]})
    assert any(d.name.startswith("optimum_") for d in run.designs)
    q = np.deg2rad([30.0, 90.0])
    polygons = _polygons(study_figure(run, "force"))
    assert len(polygons) == len(run.designs)
    for d in run.designs:
        exact = capability_polytope(run.study.arm, d.actuation, q, measure="MFE").vertices
        assert sum(_same_vertices(exact, p) for p in polygons) == 1, d.name
    shapes = study_figure(run, "shapes")
    assert len([ax for ax in shapes.axes if ax.get_title()]) == len(run.designs)  # one panel per design (one row)


@pytest.fixture(scope="module")
def many_designs_run(tmp_path_factory):
    """Eleven reference designs and two optima on the paper's arm and sweep: more than a figure's 12 panels."""
    designs = [{"name": f"d{k}", "limits": {"shoulder": 0.4 + 0.05 * k, "elbow": 0.6, "biarticular": 0.5}}
               for k in range(10)]
    problems = [{**PAPER["optimize"][0], "start": "d0"},
                {"name": "best_w_v", "start": "d1", "budget": 2, "objective": {"measure": "MFE", "index": "w_v"}}]
    return run_yaml_study(tmp_path_factory.mktemp("many"), {
        **PAPER, "designs": [PAPER["designs"][0], *designs], "optimize": problems,
        "figures": [{"kind": "capability", "name": "force", "measure": "MFE", "posture": [30, 90]},
                    {"kind": "indices", "name": "indices", "measure": "MFE"}]})


def test_a_capability_figure_with_more_designs_than_panels_names_those_left_out(many_designs_run):
    """Twelve panels are drawn, and the title names the rest."""
    run = many_designs_run
    assert len(run.designs) > 12
    fig = study_figure(run, "force")
    polygons = _polygons(fig)
    assert len(polygons) == 12
    q = np.deg2rad([30.0, 90.0])
    title = fig.get_suptitle().replace("\n", " ")
    for d in run.designs:
        exact = capability_polytope(run.study.arm, d.actuation, q, measure="MFE").vertices
        drawn = any(_same_vertices(exact, p) for p in polygons)
        named = re.search(rf"\b{re.escape(d.name)}\b", title.split("not drawn", 1)[-1]) is not None
        assert drawn != named, d.name  # drawn, or named as not drawn: never both, never neither
    assert "figures[0].designs" in title


def test_an_indices_figure_of_more_designs_than_the_papers_figures_draws_every_one(many_designs_run):
    """The paper's Figs. 7-9 take 12 designs; with more, the sweep is drawn with a line of w_m per design."""
    run = many_designs_run
    fig = study_figure(run, "indices")
    drawn = [np.asarray(line.get_ydata(), dtype=float) for ax in fig.axes for line in ax.get_lines()]
    x = np.rad2deg(run.study.q[:, 1])
    for d in run.designs:
        w_m = np.asarray(run.get(d.name, "MFE").values("w_m"), dtype=float)[np.argsort(x, kind="stable")]
        assert any(y.shape == w_m.shape and np.allclose(y, w_m, rtol=1e-9) for y in drawn), d.name


@pytest.fixture(scope="module")
def urdf_run(tmp_path_factory):
    return run_yaml_study(tmp_path_factory.mktemp("urdf"), {**URDF, "figures": [
        {"kind": "polytope3d", "name": "force3d", "measure": "MFE", "posture": [0, 30, 60]},
        {"kind": "polytope3d", "name": "payload3d", "measure": "IME", "posture": [0, 30, 60]},
        {"kind": "indices", "name": "indices_ime", "measure": "IME"}]})


@pytest.mark.parametrize("stem, measure, mp", [("force3d", "MFE", None), ("payload3d", "IME", 1.5)])
def test_a_polytope3d_figure_draws_every_design_of_the_run_by_default(urdf_run, stem, measure, mp):
    """No ``designs``: one 3-D panel per design of the run (the optimum too), its inradius that of the exact set
    computed here; the panels' titles, side by side, keep white space between them."""
    run = urdf_run
    assert any(d.name.startswith("optimum_") for d in run.designs)
    q = np.deg2rad([0.0, 30.0, 60.0])
    fig = study_figure(run, stem)
    panels = [ax for ax in fig.axes if hasattr(ax, "get_zlabel")]
    shown = sorted(float(re.search(r"\(radius about [^)]*\) ([0-9.e+-]+)", ax.get_title())[1]) for ax in panels)
    exact = sorted(capability_polytope(run.study.arm, d.actuation, q, measure=measure, payload_mass=mp).inradius
                   for d in run.designs)
    np.testing.assert_allclose(shown, exact, rtol=5e-3)  # printed with 3 significant digits
    renderer = fig.canvas.get_renderer()
    boxes = sorted((ax.title.get_window_extent(renderer) for ax in panels), key=lambda b: b.x0)
    gaps = [b.x0 - a.x1 for a, b in zip(boxes, boxes[1:])]
    assert min(gaps) >= 0.2 * fig.dpi, f"panel titles run into each other: gaps {gaps} px"  # 0.2 in of white


@pytest.mark.parametrize("stem", ["payload3d", "indices_ime"])
def test_an_ime_figure_gives_the_payload_mass_of_the_study(urdf_run, stem):
    title = study_figure(urdf_run, stem).get_suptitle().replace("\n", " ")
    masses = [float(v) for v in re.findall(r"payload ([0-9.]+) kg", title)]
    assert masses == [URDF["evaluate"]["payload_mass"]], title


# -- the split figure ------------------------------------------------------------------------------------------------

def test_a_split_figure_is_drawn_in_the_house_style():
    """The bars of a split are SplitRow records, and the figure is built under the house style (its fonts, no legend
    frame) as every other figure of a study."""
    row = SplitRow("max MFE w_m", ["shoulder", "elbow"], np.array([1.0, 2.0]))
    assert isinstance(row, SplitRow) and row.note == ""
    fig = fig_split([row], title="Optimal split")
    ax = fig.axes[0]
    assert ax.yaxis.label.get_fontsize() == pytest.approx(STYLE["axes.labelsize"])
    assert fig.legends[0].get_frame_on() is STYLE["legend.frameon"]


def test_a_capability_figure_of_a_3d_task_is_refused_naming_the_kind_that_draws_it(tmp_path):
    """The refusal said the arm's task has 3 rows and stopped: a designer had to find polytope3d in the docs."""
    from optimize.study.errors import StudyError

    path = tmp_path / "cap3d.yaml"
    path.write_text(yaml.safe_dump({"name": "cap3d", **URDF, "optimize": [], "figures": [
        {"kind": "capability", "name": "force", "measure": "MFE", "posture": [0, 30, 60]}]}, sort_keys=False))
    with pytest.raises(StudyError) as err:
        load_study(path)
    assert err.value.key == "figures[0].kind"
    assert "the arm has 3; for a 3-D task use kind: polytope3d" in err.value.message


def test_a_capability_figure_of_many_designs_wraps_into_rows():
    """Five designs side by side made a 3080 px wide figure whose last title ran off the edge: at most
    MAX_REGION_COLUMNS panels a row, the same axes in each."""
    from manipulability import figures as F
    from manipulability.paper import case1, case2, conventional, paper_arm

    cases = [F.Case(f"design {i}", act, 1.0, "C0") for i, act in enumerate([conventional(), case1(), case2()] * 2)]
    fig = F.fig_output_regions(paper_arm(), cases[:5], np.radians([30.0, 60.0]), measure="MFE")
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.get_xlabel()]
    assert len(panels) == 5
    rows = sorted({round(ax.get_position().y0, 3) for ax in panels})
    assert len(rows) == 2 and max(sum(round(a.get_position().y0, 3) == y for a in panels) for y in rows) \
        == F.MAX_REGION_COLUMNS
    assert len({ax.get_xlim() for ax in panels}) == 1  # one scale for every panel
