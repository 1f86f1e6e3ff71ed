"""Session 14: the words of a study's report, figures and batch summary say what their numbers are.

A tester found: w_m of an exact set under gravity called its "inradius" (it is the radius of the largest ball about
zero force, or about free fall, inside the set: 75.0 N for the conventional exo leg at (-90, -45) deg, whose inscribed
ball has 88.9 N); the 3-D acceleration figures without "about free fall" and with a volume unit "m/s²³"; the
torques figure's "one feasible split of many" under a 2-actuator, 2-joint design; a Pareto point's removed actuator
printed as 2.4e-05 in the split figure and missing from the table's "on a bound" column; an uncertified mean's
jargon with no plain sentence; "consider a design without them ... and compare" right above the fair reference that
is that design; and a batch summary whose shares ignored the budget weights and that had no certificate column.

The references here are independent of the code under test: the force parallelogram of a 2-joint arm written out
by hand, pinocchio's forward dynamics for free fall, the rank of the alignment, the results document's own
half-ranges, bounds and weights, and a brute-force search of the budget simplex (:mod:`test_unheld_mean`).
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from cli_support import run_yaml_study, study_figure  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg
from cli_support import report_section as _section  # noqa: E402
from cli_support import run_cli as _run_cli  # noqa: E402
from references import best_clamped_mean_wm  # noqa: E402

from manipulability import Actuation, PlanarArm
from manipulability.figures import Case
from manipulability.polytope_figures import fig_polytopes_3d
from manipulability.polytopes import capability_polytope

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ARM3 = CONFIGS / "urdf" / "arm3.urdf"




# -- A: w_m of an exact set under gravity is a radius about zero force, not the inradius --------------------------

EXO = """
name: exo_words
arm: {type: planar, lengths: [0.45, 0.45], masses: [8.0, 4.0], gravity: 9.81}
actuators:
  - {name: hip, joints: {joint1: 1}, limit: 80}
  - {name: knee, joints: {joint2: 1}, limit: 40}
designs: [{name: conventional, baseline: true}]
postures: {type: list, angles: [[-90, -45]]}
evaluate: {measures: [MFE, DME], representations: [polytope]}
"""


def _parallelogram_radii(q1: float, q2: float) -> tuple[float, float]:
    """The MFE set of a 2-joint arm of thin rods (0.45 m, 8 and 4 kg, g 9.81) with limits 80 and 40 N m is the
    parallelogram |j_i . F + G_i| <= L_i (j_i the columns of J): its distance from F = 0 to the nearest side,
    min (L_i - |G_i|) / |j_i|, and its inscribed (Chebyshev) radius, half its smaller width, min L_i / |j_i|."""
    l1 = l2 = 0.45
    m1, m2, g = 8.0, 4.0, 9.81
    c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q1 + q2), np.sin(q1 + q2)
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    G = g * np.array([m1 * l1 / 2 * c1 + m2 * (l1 * c1 + l2 / 2 * c12), m2 * l2 / 2 * c12])
    L = np.array([80.0, 40.0])
    norms = np.linalg.norm(J, axis=0)
    return float(np.min((L - np.abs(G)) / norms)), float(np.min(L / norms))


def test_the_report_calls_w_m_under_gravity_a_radius_about_zero_force_not_the_inradius(tmp_path):
    proc, out = _run_cli(tmp_path, EXO, "exo_words")
    assert proc.returncode == 0, proc.stderr
    about_zero, inscribed = _parallelogram_radii(np.radians(-90.0), np.radians(-45.0))
    doc = json.loads((out / "results.json").read_text())
    w_m = doc["indices"]["conventional"]["MFE"]["polytope"]["w_m"]["values"][0]
    assert w_m == pytest.approx(about_zero, rel=1e-6)  # 75.0 N
    assert inscribed > 1.15 * w_m  # 88.9 N: the inradius is another number
    indices = _section((out / "report.md").read_text(), "Indices")
    assert "inradius" not in indices
    assert "the radius of the largest ball about zero output inside it, or about free fall" in indices


ARM3_STUDY = {
    "arm": {"type": "urdf", "path": str(ARM3), "tip_frame": "tool", "task": "position"},
    "actuators": [
        {"name": "yaw_m", "joints": {"base_yaw": 1}, "limit": 8},
        {"name": "shoulder_m", "joints": {"shoulder": 1}, "limit": 16},
        {"name": "elbow_m", "joints": {"elbow": 1}, "limit": 12},
        {"name": "diff_a", "joints": {"shoulder": 0.5, "elbow": 0.5}, "limit": 14},
        {"name": "diff_b", "joints": {"shoulder": 0.5, "elbow": -0.5}, "limit": 14},
    ],
    "designs": [{"name": "direct", "actuators": ["yaw_m", "shoulder_m", "elbow_m"], "baseline": True},
                {"name": "differential", "actuators": ["yaw_m", "diff_a", "diff_b"]}],
    "postures": [{"type": "list", "angles": [[0, 30, 60]]}],
    "evaluate": {"measures": ["MFE", "DME"], "representations": ["polytope"]},
    "figures": [{"kind": "polytope3d", "name": "force3d", "measure": "MFE", "posture": [0, 30, 60]},
                {"kind": "polytope3d", "name": "accel3d", "measure": "DME", "posture": [0, 30, 60]}],
}


@pytest.fixture(scope="module")
def arm3_run(tmp_path_factory):
    return run_yaml_study(tmp_path_factory.mktemp("arm3"), ARM3_STUDY, "arm3_words")


def _panel_titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes if hasattr(ax, "get_zlabel")]


def _free_fall(q: np.ndarray) -> np.ndarray:
    """The tip acceleration [m/s^2] of the arm at rest with no joint torque, by pinocchio's forward dynamics."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(ARM3))
    data = model.createData()
    qdd = pin.aba(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
    frame = model.getFrameId("tool")
    J = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    return J @ qdd


def test_a_3d_acceleration_figure_says_its_ball_is_about_free_fall(arm3_run):
    """The panels of a DME polytope3d figure under gravity: the ball is centred on free fall (pinocchio's), and the
    title says "radius about free fall", as the report's tables say "about free fall"."""
    q = np.radians([0.0, 30.0, 60.0])
    drift = _free_fall(q)
    assert np.linalg.norm(drift) > 1.0  # under gravity the tip falls
    for d in arm3_run.designs:
        P = capability_polytope(arm3_run.study.arm, d.actuation, q, measure="DME")
        np.testing.assert_allclose(P.operating_point, drift, rtol=1e-6, atol=1e-9)
    titles = _panel_titles(study_figure(arm3_run, "accel3d"))
    assert len(titles) == len(arm3_run.designs)
    for t in titles:
        assert "(radius about free fall)" in t and "inradius" not in t, t
    for t in _panel_titles(study_figure(arm3_run, "force3d")):  # the force set's ball is about zero force
        assert "(radius about zero tip force)" in t and "inradius" not in t and "free fall" not in t, t


# -- B: the volume of a 3-D set is in the cube of its unit ---------------------------------------------------------

@pytest.mark.parametrize("measure, volume_unit", [("MFE", "N$^{3}$"), ("DME", "(m/s$^{2}$)$^{3}$"),
                                                  ("velocity", "(m/s)$^{3}$")])
def test_the_volume_of_a_3d_set_is_in_the_cube_of_its_unit(measure, volume_unit):
    """"volume 5.9e+06 m/s²³" read as m/s to the 23rd: the cube of m/s^2 is (m/s^2)^3, of m/s (m/s)^3, of N N^3."""
    from manipulability.arms.pinocchio_arm import PinocchioArm

    arm = PinocchioArm.from_urdf(ARM3, "tool")
    act = Actuation(np.eye(3), [8.0, 16.0, 12.0], speed_limits=[2.0, 2.0, 2.0], names=["a", "b", "c"])
    fig = fig_polytopes_3d(arm, [Case("direct", act)], np.radians([0.0, 30.0, 60.0]), measure=measure)
    (title,) = _panel_titles(fig)
    radius_unit = re.search(r"\) [0-9.e+-]+ (.+)\n", title)[1]
    assert f"volume {float(re.search(r'volume ([0-9.e+-]+)', title)[1]):.3g} {volume_unit} " in title, title
    assert volume_unit in (f"{radius_unit}$^{{3}}$", f"({radius_unit})$^{{3}}$")  # the radius's unit, cubed
    assert "$³" not in title and "}³" not in title


# -- C: the torques figure says "one feasible split of many" only where there are many -----------------------------

TRAJ = {
    "arm": {"type": "planar", "lengths": [0.45, 0.45], "masses": [8.0, 4.0], "gravity": 9.81},
    "actuators": [
        {"name": "hip", "joints": {"joint1": 1}, "limit": 50},
        {"name": "knee", "joints": {"joint2": 1}, "limit": 30},
        {"name": "hamstring", "joints": {"joint1": -1, "joint2": -1}, "limit": {"lower": 0, "upper": 40}},
    ],
    "designs": [{"name": "motors", "actuators": ["hip", "knee"], "baseline": True},
                {"name": "with_ham"}],
    "postures": [{"type": "list", "angles": [[-90, -30]]}],
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "size", "kind": "sizing", "candidates": ["motors", "with_ham"],
                  "requirements": {"trajectories": [{"name": "kick", "waypoints": [[-100, -90], [-40, -5]],
                                                     "durations": [0.3], "samples": 30, "payload_mass": 2.0}]}}],
    "figures": [{"kind": "torques", "name": "kick_torques"}],
}
#: The alignments of the two candidates as the study file gives them (rows: joints).
ALIGNMENTS = {"motors": np.eye(2), "with_ham": np.array([[1.0, 0.0, -1.0], [0.0, 1.0, -1.0]])}


def _legend_text(fig) -> str:
    return "\n".join(t.get_text() for lg in fig.legends for t in lg.get_texts())


@pytest.mark.parametrize("candidates", [["motors", "with_ham"], ["motors"]])
def test_the_torques_figure_says_one_split_of_many_only_for_a_candidate_with_a_null_space(tmp_path, candidates):
    study = json.loads(json.dumps(TRAJ))
    study["optimize"][0]["candidates"] = candidates
    run = run_yaml_study(tmp_path, study, "kick_" + "_".join(candidates))
    o = next(o for o in run.outcomes if o.name == "size")
    legend = _legend_text(study_figure(run, "kick_torques"))
    many = []
    for c in candidates:
        limits = np.asarray(o.sizing.results[c].limits, dtype=float)
        built = ALIGNMENTS[c][:, limits > 1e-6 * limits.sum()]
        if np.linalg.matrix_rank(built) < built.shape[1]:  # other forces give the same joint torques
            many.append(c)
    assert many == (["with_ham"] if "with_ham" in candidates else [])
    assert ("one feasible split of many" in legend) == bool(many), legend
    if many and len(many) < len(candidates):
        assert "with_ham:" in legend and "motors:" not in legend, legend


# -- D: a removed actuator is "removed" in the split figure, and at its bound in the Pareto table -----------------

def test_the_split_figure_prints_removed_where_the_report_says_removed():
    """The last point of the exo front: hamstring [0, 2.4e-05] N m of 120 N m, which the report calls removed; its
    bar printed "2.4e-05"."""
    from optimize.study.figures import _split_row
    from optimize.study.plots import fig_split
    from optimize.study.report import _point_split_text

    lower, upper = [-99.9288831669, -20.0711048331, 0.0], [99.9288831669, 20.0711048331, 2.39999992298e-05]
    act = Actuation(np.array([[1.0, 0.0, -1.0], [0.0, 1.0, -1.0]]), (lower, upper),
                    names=["hip", "knee", "hamstring"], allow_zero=True)
    doc = {"names": list(act.names), "lower": lower, "upper": upper, "half_range": act.half_range.tolist()}
    said = _point_split_text(doc, list(act.half_range / act.half_range.sum()))
    assert "hamstring removed" in said  # the report's words
    fig = fig_split([_split_row("point 7", act, "", None)], title="split")
    FigureCanvasAgg(fig)
    labels = [t.get_text() for t in fig.axes[0].texts]
    assert len(labels) == 3
    assert labels[2].splitlines()[-1] == "removed", labels
    assert not any("e-0" in t for t in labels), labels
    assert labels[0].splitlines()[-1] == "99.9"  # the kept actuators print their limit to build


FRONT = """
name: front_words
seed: 4
arm: {type: planar, lengths: [0.45, 0.45], masses: [8.0, 4.0], gravity: 9.81}
actuators:
  - {name: hip, joints: {joint1: 1}, limit: {value: 60, bounds: [10, 110]}}
  - {name: knee, joints: {joint2: 1}, limit: {value: 30, bounds: [5, 110]}}
  - {name: hamstring, joints: {joint1: -1, joint2: -1}, limit: {lower: 0, upper: 60, bounds: [0, 100]}}
designs:
  - {name: conventional, actuators: [hip, knee], limits: {hip: 80, knee: 40}, baseline: true}
  - {name: with_hamstring}
postures:
  type: grid
  axes:
    joint1: {start: -120, stop: -60, num: 3}
    joint2: {start: -100, stop: -10, num: 4}
evaluate: {measures: [MFE, DME], representations: [polytope]}
optimize:
  - name: front
    kind: pareto
    start: with_hamstring
    budget: 120
    points: 4
    objectives:
      - {measure: MFE, index: w_m, representation: polytope, aggregate: min}
      - {measure: DME, index: w_m, representation: polytope, aggregate: mean}
"""


def test_the_pareto_table_shows_an_actuator_at_its_lower_bound_0(tmp_path):
    proc, out = _run_cli(tmp_path, FRONT, "front_words")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    p = next(p for p in doc["problems"] if p["name"] == "front")
    at_zero = {k: [b["actuator"] for b in point.get("at_bounds") or []
                   if b["variable"] == "limit" and b["side"] == "lower" and b["bound"] == 0]
               for k, point in enumerate(p["result"]["points"])}
    assert any(at_zero.values()), "the front should remove the hamstring somewhere"
    rows = [r for r in _section((out / "report.md").read_text(), "Optimal designs").splitlines()
            if re.match(r"\| \d+ \|", r)]
    assert len(rows) == len(p["front"])
    for k, row in enumerate(rows):
        bound = row.split(" | ")[5]
        for name in at_zero.get(k, []):
            assert f"{name} limit at its lower bound 0" in bound, row
        if not at_zero.get(k):
            assert bound == "-", row


# -- E: an uncertified mean gets a plain sentence -------------------------------------------------------------------

MEAN = """
name: mean_words
arm: {type: planar, lengths: [0.4, 0.3], masses: [2.0, 1.2], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 2.6667, bounds: [0, 8]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 2.6667, bounds: [0, 8]}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {value: 2.6667, bounds: [0, 8]}}
designs:
  - {name: mono, actuators: [shoulder, elbow], baseline: true}
  - {name: three}
postures: {type: list, angles: [[0, 30], [90, 60]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: mean
    start: three
    budget: 8
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: mean}
"""


@pytest.fixture(scope="module")
def stopped_search(tmp_path_factory):
    """The mean of w_m over two postures one of which designs give up, its subset search stopped after one node (as
    a longer search stops at its node limit): best found, not certified, with a bound left open."""
    import optimize.unheld as unheld

    tmp = tmp_path_factory.mktemp("mean")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(unheld, "MAX_NODES", 1)
        proc, out = _run_cli(tmp, MEAN, "mean_words")
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_search_stopped_with_a_bound_open_is_said_in_plain_words(stopped_search):
    doc = json.loads((stopped_search / "results.json").read_text())
    res = doc["problems"][0]["result"]
    note = res["certificate"]["note"]
    assert res["certificate"]["kind"] == "local" and not res["certificate"]["starts"]
    bound = float(re.search(r"bound ([0-9.e+-]+) open", note)[1])
    best = best_clamped_mean_wm(PlanarArm([0.4, 0.3], [2.0, 1.2], gravity=9.81), np.radians([[0, 30], [90, 60]]), 8.0)
    assert res["value"] <= best * (1 + 1e-6) and best <= bound * (1 + 1e-9)  # what the plain sentence claims
    rec = _section((stopped_search / "report.md").read_text(), "Recommendation")
    line = next(line for line in rec.splitlines() if line.startswith("- **Not certified**"))
    # the open bound is data now (the certificate's duality_gap, bound less value): the sentence gives the percentage
    gap = res["certificate"]["duality_gap"]
    assert gap == pytest.approx(bound - res["value"], abs=1e-5 * bound)  # the note prints the bound to 6 digits
    assert f"no design of the space is more than {100 * gap / res['value']:.3g} % better than this one" in line, line


def test_where_the_certificate_gives_the_gap_as_data_the_sentence_gives_the_percentage():
    """The percentage the tester asked for, (bound - value) / value, once the bound is data (``duality_gap``, the
    bound minus the value, as the certified search gives it)."""
    from optimize.study.recommend import uncertified_text

    c = {"kind": "local", "note": "search stopped with a bound open", "starts": None, "duality_gap": 99.3201 - 88.1668}
    text = uncertified_text(c, 88.1668)
    assert f"no design of the space is more than {100 * (99.3201 - 88.1668) / 88.1668:.3g} % better" in text  # 12.7 %
    assert uncertified_text({"kind": "global", "duality_gap": 1e-9}, 1.0) == ""
    assert uncertified_text({"kind": "local", "starts": 8, "starts_at_best": 3, "note": "x"}, 1.0) == ""


# -- F: no "consider a design without them" above the fair reference that is that design ---------------------------

WORST = """
name: worst_words
seed: 1
arm: {type: planar, lengths: [0.45, 0.45], masses: [8.0, 4.0], gravity: 9.81}
actuators:
  - {name: hip, joints: {joint1: 1}, limit: {value: 60, bounds: [0, 120]}}
  - {name: knee, joints: {joint2: 1}, limit: {value: 30, bounds: [0, 120]}}
  - {name: hamstring, joints: {joint1: -1, joint2: -1}, limit: {lower: 0, upper: 60, bounds: [0, 120]}}
designs:
  - {name: conventional, actuators: [hip, knee], limits: {hip: 80, knee: 40}, baseline: true}
  - {name: with_hamstring}
postures:
  type: grid
  axes:
    joint1: {start: -130, stop: -50, num: 5}
    joint2: {start: -120, stop: -10, num: 6}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: worst
    start: with_hamstring
    budget: 120
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: min}
"""


def test_a_nearly_vanished_actuator_points_to_the_fair_reference_that_leaves_it_out(tmp_path):
    proc, out = _run_cli(tmp_path, WORST, "worst_words")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    p = doc["problems"][0]
    d = next(d for d in doc["designs"] if d["name"] == p["optimum"][0])
    r = {a["name"]: a["half_range"] for a in d["actuators"]}
    faint = {n for n, v in r.items() if 0 < v < 0.02 * sum(r.values())}  # below 2 % of the total output
    assert faint == {"hamstring"}
    assert set(p["reference"]["actuators"]) == set(r) - faint  # the fair reference is the design without it
    rec = _section((out / "report.md").read_text(), "Recommendation")
    line = next(line for line in rec.splitlines() if line.startswith("- Nearly vanished"))
    assert "consider a design without" not in line, line
    assert "the fair reference, below, is the design without it: compare there" in line, line
    assert rec.index("- Nearly vanished") < rec.index("- Fair reference")


# -- G: the batch summary's shares and certificates are the report's ------------------------------------------------

CABLE = """
name: cable_words
arm: {type: planar, lengths: [0.45, 0.45], masses: [8.0, 4.0], gravity: 9.81}
actuators:
  - {name: hip, joints: {joint1: 1}, limit: {value: 60, bounds: [0, 400]}}
  - {name: knee, joints: {joint2: 1}, limit: {value: 30, bounds: [0, 400]}}
  - {name: hamstring, unit: N, joints: {joint1: -0.07, joint2: -0.03}, limit: {lower: 0, upper: 800, bounds: [0, 2000]}}
designs:
  - {name: motors_only, actuators: [hip, knee], limits: {hip: 80, knee: 40}, baseline: true}
  - {name: with_cable}
postures:
  type: grid
  axes:
    joint1: {start: -110, stop: -70, num: 3}
    joint2: {start: -60, stop: -10, num: 3}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: topo
    kind: topologies
    topologies: [motors_only, with_cable]
    budget: 120
    budget_weights: {hamstring: 0.05}
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: min}
"""
WEIGHTS = {"hip": 1.0, "knee": 1.0, "hamstring": 0.05}


def _summary(folders: dict[str, Path], tmp_path: Path):
    """summary.csv rows and summary.md of a batch folder holding the studies' output folders (as a batch writes
    them: ``OUT/<study>/``)."""
    from optimize.study.batch import BatchEntry, BatchReport, render_summary

    batch = tmp_path / "batch"
    batch.mkdir()
    entries = []
    for name, folder in folders.items():
        (batch / name).symlink_to(folder, target_is_directory=True)
        doc = json.loads((folder / "results.json").read_text())
        entries.append(BatchEntry(name, f"{name}.yaml", "done", doc["study"]["content_hash"]))
    csv_text, md = render_summary(BatchReport(batch, tuple(entries)))
    return list(csv.DictReader(io.StringIO(csv_text))), md, csv_text.splitlines()[0]


@pytest.fixture(scope="module")
def cable_run(tmp_path_factory):
    proc, out = _run_cli(tmp_path_factory.mktemp("cable"), CABLE, "cable_words")
    assert proc.returncode == 0, proc.stderr
    return out


def test_the_batch_summary_gives_shares_of_the_weighted_budget(cable_run, tmp_path):
    doc = json.loads((cable_run / "results.json").read_text())
    d = next(d for d in doc["designs"] if d["name"] == "optimum_topo_with_cable")
    spent = {a["name"]: WEIGHTS[a["name"]] * a["half_range"] for a in d["actuators"]}
    rows, _, _ = _summary({"cable_words": cable_run}, tmp_path)
    row = next(r for r in rows if r["problem"] == "topo [with_cable]")
    parts = dict(part.split(" ", 1) for part in row["optimal_split"].split("; "))
    assert set(parts) == set(spent)
    for name, text in parts.items():
        assert text.endswith("% of the budget"), row["optimal_split"]
        assert float(text.split("%")[0]) == pytest.approx(100 * spent[name] / sum(spent.values()), abs=0.051)
    assert f"{100 * spent['hamstring'] / sum(spent.values()):.1f} % of the budget" in (
        cable_run / "report.md").read_text()  # the report's share, the same


def test_the_batch_summary_has_a_certificate_column(cable_run, stopped_search, tmp_path):
    rows, md, header = _summary({"cable_words": cable_run, "mean_words": stopped_search}, tmp_path)
    assert header.split(",")[:12] == ["study", "status", "problem", "objective", "optimal_split", "value", "unit",
                                      "vs_conventional", "file", "content_hash", "error", "certificate"]
    topo = json.loads((cable_run / "results.json").read_text())["problems"][0]
    kinds = {c: r["certificate"]["kind"] for c, r in zip(topo["candidates"], topo["result"]["results"])}
    for r in rows:
        if r["study"] == "cable_words":
            assert r["certificate"] == kinds[r["problem"].removeprefix("topo [").rstrip("]")] == "global"
    (mean,) = [r for r in rows if r["study"] == "mean_words"]
    assert mean["certificate"] == "not certified"  # the report: "best found, not certified"
    assert "best found, not certified" in (stopped_search / "report.md").read_text()
    assert "| optimal split (share of total output) | value | × fair reference | × equal split | certificate |" in md
    assert re.search(r"\| mean \| .* \| not certified \|$", md, re.M), md


def test_a_binding_vertex_coordinate_at_rounding_level_prints_as_zero():
    """A ball's vertex on the y axis, r (cos(pi/2), 1), read "vertex #4 (3.75e-15, 61.2) N" in a report."""
    from optimize.study.recommend import binding_text

    r = 61.2
    b = {"requirement": "push", "kind": "peak", "sample": 2, "q_deg": [-130, -50], "vertex": 4,
         "output": [r * np.cos(np.pi / 2), r * np.sin(np.pi / 2)], "unit": "N", "actuators": ["knee"]}
    assert "vertex #4 (0, 61.2) N" in binding_text(b) and "e-15" not in binding_text(b)
    b["output"] = [1e-3, 61.2]  # a small coordinate that is not rounding stays
    assert "(0.001, 61.2) N" in binding_text(b)
