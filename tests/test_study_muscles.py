"""Study files with musculoskeletal actuators: lines between attachment points, via-point paths, moment-arm table
columns (and osim muscles, through a table made by OpenSim): schema, validation naming the key, the resolved
posture-dependent alignment against independent references, and a reduced copy of configs/arm7_muscles.yaml run
end to end (figures written, the split reported)."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from cli_support import CONFIGS

from optimize.study.batch import BatchEntry, BatchReport, summary_rows
from optimize.study.errors import StudyError
from optimize.study.figures import build_figure
from optimize.study.loader import load_study, validate_study
from optimize.study.report import render
from optimize.study.runner import run_study

# A two-link planar arm (lengths 0.3, 0.25 m) with four pull-only muscles: two lines and two via-point paths.
PLANAR: dict[str, Any] = {
    "name": "planar_muscles",
    "arm": {"type": "planar", "lengths": [0.3, 0.25], "masses": [2.0, 1.5]},
    "actuators": [
        {"name": "flexor", "line": {"origin": {"body": 0, "point": [-0.04, 0.05]},
                                    "insertion": {"body": 1, "point": [0.1, 0.012]}},
         "limit": {"lower": 0, "upper": 800}},
        {"name": "extensor", "line": {"origin": {"body": 0, "point": [0.04, -0.05]},
                                      "insertion": {"body": 1, "point": [0.1, -0.012]}},
         "limit": {"lower": 0, "upper": 800}},
        {"name": "biceps", "via_points": [{"body": 0, "point": [0.02, 0.03]}, {"body": 1, "point": [0.25, 0.025]},
                                          {"body": 2, "point": [0.04, 0.01]}],
         "limit": {"lower": 0, "upper": 600}},
        {"name": "triceps", "via_points": [{"body": 0, "point": [-0.02, -0.03]},
                                           {"body": 1, "point": [0.27, -0.025]},
                                           {"body": 2, "point": [-0.03, -0.004]}],
         "limit": {"lower": 0, "upper": 700}},
    ],
    "postures": {"type": "list", "angles": [[10, 40], [45, 90], [80, 120]]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
}


def _study(tmp_path: Path, doc: dict, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def _with(doc: dict, **changes) -> dict:
    out = yaml.safe_load(yaml.safe_dump(doc))
    out.update(changes)
    return out


def _planar_point(lengths, q, body: int, p) -> np.ndarray:
    """A point (x, y) of link ``body`` (0 = base) at posture ``q`` [rad], by the planar forward kinematics."""
    x, phi = np.zeros(2), 0.0
    for j in range(body):
        if j > 0:
            x = x + lengths[j - 1] * np.array([np.cos(phi), np.sin(phi)])
        phi += q[j]
    c, s = np.cos(phi), np.sin(phi)
    return x + np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]])


def _planar_length(lengths, q, path) -> float:
    pts = [_planar_point(lengths, q, b, p) for b, p in path]
    return float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])))


def _paths(doc: dict) -> list[list[tuple[int, list[float]]]]:
    out = []
    for a in doc["actuators"]:
        pts = [a["line"]["origin"], a["line"]["insertion"]] if "line" in a else a["via_points"]
        out.append([(p["body"], p["point"]) for p in pts])
    return out


def test_planar_lines_and_via_points_are_minus_dl_dq(tmp_path):
    """The resolved A(q) at every study posture equals -dl/dq of the path lengths, computed here by planar forward
    kinematics and central differences (step 1e-6 rad), to 1e-7 m; limits are the pull-only boxes in N."""
    rs = load_study(_study(tmp_path, PLANAR))
    act = rs.base.actuation
    assert act.posture_dependent
    A = np.asarray(act.alignments(rs.q))
    lengths, h = [0.3, 0.25], 1e-6
    for k, q in enumerate(rs.q):
        for i, path in enumerate(_paths(PLANAR)):
            for j in range(2):
                dq = np.zeros(2)
                dq[j] = h
                fd = -(_planar_length(lengths, q + dq, path) - _planar_length(lengths, q - dq, path)) / (2 * h)
                np.testing.assert_allclose(A[k, j, i], fd, atol=1e-7)
    np.testing.assert_array_equal(act.lower, 0.0)
    np.testing.assert_array_equal(act.upper, [800, 800, 600, 700])
    # muscle forces and joint torques have no common total: the muscles' own limits are the baseline
    assert [d.name for d in rs.designs] == ["base"] and rs.baseline.name == "base"


def test_table_column_reproduces_the_table(tmp_path):
    """A table actuator's A(q) at the study's postures is the table's entry (written here in the documented CSV
    format), and a constant (joints) actuator beside it keeps its coefficients."""
    q_deg = np.array([[10.0, 40.0], [45.0, 90.0]])
    q = np.deg2rad(q_deg)
    A = np.array([[[0.03, -0.02], [0.01, 0.0]], [[0.025, -0.03], [0.015, -0.01]]])  # (N, n, m) [m]
    lines = ["q1,q2,A1:bi,A2:bi,A1:tri,A2:tri"]
    lines += [",".join(repr(float(v)) for v in [*q[k], A[k, 0, 0], A[k, 1, 0], A[k, 0, 1], A[k, 1, 1]])
              for k in range(2)]
    (tmp_path / "arms.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    doc = _with(PLANAR, actuators=[
        {"name": "biceps", "table": {"file": "arms.csv", "column": "bi"}, "limit": {"lower": 0, "upper": 500}},
        {"name": "tri", "table": {"file": "arms.csv"}, "limit": {"lower": 0, "upper": 500}},
        {"name": "motor", "joints": {"joint1": 1, "joint2": 0.5}, "limit": 20}],
        postures={"type": "list", "angles": q_deg.tolist()})
    rs = load_study(_study(tmp_path, doc))
    got = np.asarray(rs.base.actuation.alignments(rs.q))
    np.testing.assert_allclose(got[:, :, :2], A, rtol=0, atol=1e-15)
    np.testing.assert_allclose(got[:, :, 2], [[1.0, 0.5], [1.0, 0.5]], rtol=0, atol=0)


@pytest.mark.parametrize("actuator, key, pattern", [
    ({"name": "a", "line": {"origin": {"body": 3, "point": [0, 0]}, "insertion": {"body": 1, "point": [0.1, 0]}},
      "limit": 10}, "actuators[0].line.origin.body", r"unknown body 3; .* 0 \(the base\) \.\. 2"),
    ({"name": "a", "line": {"origin": {"body": 0, "point": [0, 0, 0]}, "insertion": {"body": 1, "point": [0.1, 0]}},
      "limit": 10}, "actuators[0].line.origin.point", r"expected 2 coordinates \(x, y\)"),
    ({"name": "a", "via_points": [{"body": 0, "point": [0, 0]}], "limit": 10}, "actuators[0].via_points",
     r"at least 2 points"),
    ({"name": "a", "table": {"file": "nowhere.csv"}, "limit": 10}, "actuators[0].table.file",
     r"no such moment-arm table file"),
    ({"name": "a", "line": {"origin": {"body": 0, "point": [0, 0]}, "insertion": {"body": 1, "point": [0.1, 0]}}},
     "actuators[0].limit", r"missing required key"),
    ({"name": "a", "joints": {"joint1": 1}, "line": {"origin": {"body": 0, "point": [0, 0]},
                                                     "insertion": {"body": 1, "point": [0.1, 0]}}, "limit": 1},
     "actuators[0].line", r"exactly one of joints, line, via_points, table, osim"),
])
def test_bad_actuators_are_refused_naming_the_key(tmp_path, actuator, key, pattern):
    doc = _with(PLANAR, actuators=[actuator] + PLANAR["actuators"][1:])
    with pytest.raises(StudyError) as info:
        load_study(_study(tmp_path, doc))
    problems = dict(info.value.problems)
    assert key in problems, problems
    assert re.search(pattern, problems[key]), problems[key]


def test_table_with_other_joints_is_refused(tmp_path):
    (tmp_path / "three.csv").write_text("q1,q2,q3,A1:x,A2:x,A3:x\n0,0,0,0.01,0.01,0.01\n", encoding="utf-8")
    doc = _with(PLANAR, actuators=[{"name": "x", "table": {"file": "three.csv"}, "limit": 10}]
                + PLANAR["actuators"][1:])
    with pytest.raises(StudyError, match=r"actuators\[0\]\.table\.file: table three\.csv has postures of 3 joints but "
                                         r"the arm has 2 \(joint1, joint2\)"):
        load_study(_study(tmp_path, doc))


def test_unknown_urdf_frame_lists_the_frames(tmp_path):
    shutil.copytree(CONFIGS / "urdf", tmp_path / "urdf")
    doc = {"name": "u", "arm": {"type": "urdf", "path": "urdf/arm7.urdf", "tip_frame": "palm"},
           "actuators": [{"name": "m", "line": {"origin": {"body": "scapula", "point": [0, 0, 0]},
                                                "insertion": {"body": "upper_arm", "point": [0.1, 0, 0]}},
                          "limit": {"lower": 0, "upper": 100}}],
           "postures": {"type": "list", "angles": [[0, 30, 0, 60, 0, 0, 0]]}, "evaluate": {"measures": ["MFE"]}}
    with pytest.raises(StudyError, match=r"actuators\[0\]\.line\.origin\.body: unknown frame 'scapula'; the frames "
                                         r"of this URDF arm are torso, .*upper_arm"):
        load_study(_study(tmp_path, doc))


def test_design_cannot_override_a_path_alignment(tmp_path):
    doc = _with(PLANAR, designs=[{"name": "d", "alignment": {"flexor": {"joint1": 0.03}}}])
    with pytest.raises(StudyError, match=r"designs\[0\]\.alignment: design d has actuators whose moment arms change "
                                         r"with posture"):
        load_study(_study(tmp_path, doc))


def test_schema_accepts_the_new_keys():
    study = validate_study(PLANAR)
    assert [a.source for a in study.actuators] == ["line", "line", "via_points", "via_points"]
    assert not any(a.constant for a in study.actuators)


def _reduced_arm7(tmp_path: Path) -> Path:
    """configs/arm7_muscles.yaml with four postures and one of its two 3-D figures, beside a copy of its URDF."""
    shutil.copytree(CONFIGS / "urdf", tmp_path / "urdf")
    doc = yaml.safe_load((CONFIGS / "arm7_muscles.yaml").read_text(encoding="utf-8"))
    doc["postures"]["count"] = 4
    doc["figures"] = [f for f in doc["figures"] if f["name"] != "force_polytope"]  # one 3-D figure is enough here
    return _study(tmp_path, doc, "arm7_muscles.yaml")


def test_arm7_muscle_study_runs_and_reports_the_split(tmp_path):
    """The 7-joint, 27-muscle study (reduced) runs through the runner (what ``actdesign run --reduced`` does), draws
    every figure (non-empty PNGs), and its report states the optimal split of the muscles in N."""
    outputs = render(run_study(load_study(_reduced_arm7(tmp_path), reduced=True)))
    for stem in ("force_polytope_worst", "optimal_split", "force_indices"):
        png = outputs.files[f"figures/{stem}.png"]
        assert len(png) > 2000 and png[:8] == b"\x89PNG\r\n\x1a\n", stem
    report = outputs.files["report.md"].decode("utf-8")
    assert "total output [N]" in report and "limits [N]" in report
    block = report.split("Limits of `optimum_best_split`", 1)
    assert len(block) == 2, report[:3000]
    for name in ("anterior_deltoid", "biceps", "extensor_carpi_ulnaris"):
        assert name in block[1][:4000]


# OpenSim runs in a child process of manipulability.osim (its CasADi cannot share this one): installed is enough
needs_opensim = pytest.mark.skipif(importlib.util.find_spec("opensim") is None,
                                   reason="needs the osim extra (pip install actdesign[osim])")


@needs_opensim
def test_osim_study_takes_moment_arms_and_default_limits_from_the_model():
    """configs/osim_planar_arm.yaml: A(q) at the study's postures is OpenSim's computeMomentArm (through
    manipulability.osim), and a muscle without a limit gets [0, max_isometric_force] as written in the .osim XML
    (read here with ElementTree)."""
    import xml.etree.ElementTree as ET

    from manipulability.osim import OsimModel

    rs = load_study(CONFIGS / "osim_planar_arm.yaml", reduced=True)
    act = rs.base.actuation
    model_file = CONFIGS / "models" / "planar_arm_6_muscles.osim"
    forces = {m.get("name"): float(m.findtext("max_isometric_force") or "nan")
              for m in ET.parse(model_file).getroot().iter("Thelen2003Muscle")}
    for name, lo, hi in zip(act.names, act.lower, act.upper):
        assert lo == 0.0
        if name in ("brachialis", "triceps_lateral", "biceps", "triceps_long"):  # no limit in the study file
            assert hi == forces[name]
    model = OsimModel(model_file)
    ref = model.muscle_moment_arms(rs.q)
    cols = [list(model.muscles).index(n) for n in act.names]
    np.testing.assert_allclose(np.asarray(act.alignments(rs.q)), ref[:, :, cols], rtol=0, atol=1e-12)


@needs_opensim
def test_osim_coordinates_must_be_the_arms_joints(tmp_path):
    shutil.copytree(CONFIGS / "models", tmp_path / "models", ignore=shutil.ignore_patterns("*.py"))
    doc = _with(PLANAR, actuators=[{"name": "biceps_osim", "osim": {"file": "models/planar_arm_6_muscles.osim",
                                                                     "muscle": "biceps"}}]
                + PLANAR["actuators"][1:])
    with pytest.raises(StudyError, match=r"actuators\[0\]\.osim\.file: model planar_arm_6_muscles\.osim has "
                                         r"coordinates shoulder, elbow but the arm's joints are joint1, joint2"):
        load_study(_study(tmp_path, doc))


def test_missing_osim_file_names_the_key(tmp_path):
    doc = _with(PLANAR, actuators=[{"name": "m", "osim": {"file": "nowhere.osim"}}] + PLANAR["actuators"][1:])
    with pytest.raises(StudyError, match=r"actuators\[0\]\.osim\.file: no such OpenSim model file"):
        load_study(_study(tmp_path, doc))


def test_one_table_column_is_one_actuator(tmp_path):
    (tmp_path / "arms.csv").write_text("q1,q2,A1:bi,A2:bi\n0.1,0.2,0.03,0.02\n", encoding="utf-8")
    doc = _with(PLANAR, actuators=[{"name": "a", "table": {"file": "arms.csv", "column": "bi"}, "limit": 5},
                                   {"name": "b", "table": {"file": "arms.csv", "column": "bi"}, "limit": 5}])
    with pytest.raises(StudyError, match=r"actuators\[1\]\.table\.column: column 'bi' of arms\.csv is already "
                                         r"actuator a"):
        load_study(_study(tmp_path, doc))


def test_a_front_over_pull_only_muscles_tables_their_boxes_in_newtons(tmp_path):
    """A Pareto front over six pull-only muscles of a planar arm under gravity with free limits: the report's table
    and the front figure's give each point's limits in N as boxes [0, upper] (the upper limit of results.json, not
    the half-range), and 'removed' (0 in the figure) for a muscle whose half-range is a numerical zero (at most 1e-6
    of the total, as the designs table does; the bi-articular biceps here)."""
    def line(a, b):
        return {"origin": {"body": a[0], "point": a[1]}, "insertion": {"body": b[0], "point": b[1]}}

    paths = {"ant_deltoid": {"line": line((0, [0.03, 0.06]), (1, [0.10, 0.02]))},
             "post_deltoid": {"line": line((0, [-0.03, -0.06]), (1, [0.10, -0.02]))},
             "brachialis": {"line": line((1, [0.16, 0.02]), (2, [0.04, 0.015]))},
             "triceps_lat": {"line": line((1, [0.20, -0.02]), (2, [-0.03, -0.01]))},
             "biceps": {"via_points": [{"body": 0, "point": [0.02, 0.05]}, {"body": 1, "point": [0.30, 0.03]},
                                       {"body": 2, "point": [0.05, 0.02]}]},
             "triceps_long": {"via_points": [{"body": 0, "point": [-0.02, -0.05]}, {"body": 1, "point": [0.30, -0.03]},
                                             {"body": 2, "point": [-0.03, -0.015]}]}}
    doc = {"name": "muscle_front", "arm": {"type": "planar", "lengths": [0.32, 0.28], "masses": [2.1, 1.6],
                                           "gravity": 9.81},
           "actuators": [{"name": n, **path, "limit": {"lower": 0, "upper": 500, "bounds": [0, 1500]}}
                         for n, path in paths.items()],
           "postures": {"type": "sweep", "fixed": {"joint1": 20},
                        "sweep": {"joint": "joint2", "start": 10, "stop": 150, "num": 8}},
           "evaluate": {"measures": ["MFE", "DME"], "representations": ["polytope"]},
           "optimize": [{"name": "front", "kind": "pareto", "budget": 1500, "points": 3,
                         "objectives": [{"measure": "MFE", "index": "w_m", "representation": "polytope"},
                                        {"measure": "DME", "index": "w_m", "representation": "polytope"}]}],
           "figures": [{"kind": "pareto", "name": "front", "problem": "front"}]}
    run = run_study(load_study(_study(tmp_path, doc)))
    cells = next(a for a in build_figure(run, run.study.study.figures[0]).axes if a.tables).tables[0].get_celld()
    out = render(run, figures=False)
    table = out.files["report.md"].decode().split("### front (pareto)")[1]
    assert "| limits [N] (share of total) |" in table
    rows = [row for row in table.splitlines() if re.match(r"^\| \d+ \|", row)]
    designs = json.loads(out.files["results.json"])["problems"][0]["front_designs"]
    assert rows and len(rows) == len(designs)
    removed = 0
    for i, (row, act) in enumerate(zip(rows, designs)):
        total = sum(act["half_range"])
        for j, (name, upper, r) in enumerate(zip(act["names"], act["upper"], act["half_range"])):
            cell = cells[i + 1, j].get_text().get_text()  # the figure's table of the front's designs
            if r <= 1e-6 * total:
                assert f"{name} removed" in row and cell == "0", (row, cell)
                removed += 1
            else:
                assert f"{name} [0, {upper:.4g}] ({100 * r / total:.1f} %)" in row, row
                assert cell == f"[0, {upper:.4g}]", cell
    assert removed  # the case is one where the optimiser removes a muscle


def test_topologies_of_muscles_are_built_as_the_optimiser_left_them_and_not_compared_with_a_torque_arm(tmp_path):
    """A topologies problem over pull-only muscles under gravity: each topology's optimum is built as the optimiser
    left it (a muscle it sized to a numerical zero is removed, as for an optimize problem), and its table has no
    "× equal split" column (muscle forces [N] and a joint-torque arm have no common total)."""
    doc = _with(PLANAR, arm={**PLANAR["arm"], "gravity": 9.81},
                actuators=[{**a, "limit": {**a["limit"], "bounds": [0, 2000]}} for a in PLANAR["actuators"]],
                designs=[{"name": "mono", "actuators": ["extensor", "biceps", "triceps"], "baseline": True},
                         {"name": "all"}],
                optimize=[{"name": "volume", "kind": "topologies", "topologies": ["mono", "all"], "budget": 1000,
                           "objective": {"measure": "MFE", "index": "w_v", "representation": "polytope"},
                           "solver": {"starts": 2}}])
    run = run_study(load_study(_study(tmp_path, doc)))
    out = render(run, figures=False)
    table = out.files["report.md"].decode().split("### volume (topologies)")[1].split("\n### ")[0]
    assert "| rank | topology | optimal split | value | certificate |" in table and "× equal split" not in table
    designs = {d["name"]: d for d in json.loads(out.files["results.json"])["designs"]}
    for name in ("optimum_volume_mono", "optimum_volume_all"):
        for a in designs[name]["actuators"]:
            # as built: a limit is zero or a real share of the total, never an optimiser's numerical zero
            assert a["upper"] == 0 or a["share"] > 1e-6, (name, a)


#: A three-joint finger with four tendons over pulleys of fixed radii: joints coefficients are moment arms [m] and
#: each tendon's limit a tension [N] (unit: N).
FINGER: dict[str, Any] = {
    "name": "finger",
    "arm": {"type": "planar", "lengths": [0.045, 0.025, 0.02], "masses": [0.02, 0.012, 0.008], "gravity": 9.81},
    "actuators": [
        {"name": "fdp", "unit": "N", "joints": {"joint1": 0.010, "joint2": 0.008, "joint3": 0.006},
         "limit": {"lower": 0, "upper": 40, "bounds": [0, 60]}},
        {"name": "fds", "unit": "N", "joints": {"joint1": 0.010, "joint2": 0.008},
         "limit": {"lower": 0, "upper": 40, "bounds": [0, 60]}},
        {"name": "ext", "unit": "N", "joints": {"joint1": -0.008, "joint2": -0.006, "joint3": -0.004},
         "limit": {"lower": 0, "upper": 40, "bounds": [0, 60]}},
        {"name": "intr", "unit": "N", "joints": {"joint1": 0.004, "joint2": -0.002, "joint3": -0.002},
         "limit": {"lower": 0, "upper": 40, "bounds": [0, 60]}},
    ],
    "postures": {"type": "list", "angles": [[30, 50, 30], [10, 30, 20]]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "strongest", "budget": 80,
                  "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope", "aggregate": "min"}}],
}


def test_tendons_over_pulleys_are_forces_in_newtons_with_no_automatic_torque_arm(tmp_path):
    """Tendons written with joints and unit: N: limits in N in the report and results, no automatic conventional
    arm of joint torques (a tendon's 40 N at 0.01 m is 0.4 N m: a torque arm of the same total would be 100x
    stronger), so the optimum is compared with the start design only; a design named base is the baseline, listed
    once; the optimum's value is the library's exact w_m of its actuation (an independent evaluation)."""
    from manipulability.polytopes import capability_polytope

    doc = _with(FINGER, designs=[{"name": "base", "description": "four tendons of 40 N"},
                                 {"name": "no_fds", "actuators": ["fdp", "ext", "intr"]}])
    rs = load_study(_study(tmp_path, doc))
    assert [d.name for d in rs.designs] == ["base", "no_fds"] and rs.designs[0].baseline
    out = render(run_study(rs), figures=False)
    doc_out = json.loads(out.files["results.json"])
    report = out.files["report.md"].decode()
    assert doc_out["limit_unit"] == "N" and all(d["limit_unit"] == "N" for d in doc_out["designs"])
    assert "conventional" not in [d["name"] for d in doc_out["designs"]]
    assert "| design | c_comp | total output [N] | limits [N] (share of total) |" in report
    assert "× equal split" not in report.split("### strongest (optimize)")[1]
    optimum = next(d for d in doc_out["designs"] if d["name"] == "optimum_strongest")
    from manipulability.actuation import Actuation

    act = Actuation(np.array(optimum["alignment"]), ([a["lower"] for a in optimum["actuators"]],
                                                      [a["upper"] for a in optimum["actuators"]]), allow_zero=True)
    worst = min(capability_polytope(rs.arm, act, q, measure="MFE").inradius for q in rs.q)
    problem = next(p for p in doc_out["problems"] if p["name"] == "strongest")
    assert problem["result"]["value"] == pytest.approx(worst, rel=1e-6)


def test_a_path_actuator_given_unit_n_m_is_refused_naming_the_key(tmp_path):
    doc = _with(PLANAR, actuators=[{**PLANAR["actuators"][0], "unit": "N m"}] + PLANAR["actuators"][1:])
    with pytest.raises(StudyError, match=r"actuators\[0\]\.unit: an actuator along a path \(line\) gives a force "
                                         r"in N, got unit N m"):
        load_study(_study(tmp_path, doc))


def test_motors_with_a_cable_weighted_budget_defaults_to_the_starts_own_weighted_total(tmp_path):
    """Two motors [N m] and a cable [N] over pulleys: with budget_weights and no budget, the budget is the start
    design's weighted total (2 x 20 N m + 0.04 x 200 N = 48), not its unweighted 240 that no design within the bounds
    reaches; each limit is written in its own unit."""
    doc = {
        "name": "mixed",
        "arm": {"type": "planar", "lengths": [0.4, 0.3], "masses": [2.0, 1.2], "gravity": 9.81},
        "actuators": [
            {"name": "sh", "joints": {"joint1": 1}, "limit": {"value": 20, "bounds": [2, 40]}},
            {"name": "el", "joints": {"joint2": 1}, "limit": {"value": 20, "bounds": [2, 40]}},
            {"name": "cable", "unit": "N", "joints": {"joint1": 0.04, "joint2": 0.03},
             "limit": {"lower": 0, "upper": 400, "bounds": [0, 600]}},
        ],
        "postures": {"type": "list", "angles": [[30, 60], [60, 90]]},
        "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
        "optimize": [{"name": "strongest", "budget_weights": {"cable": 0.04},
                      "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope",
                                    "aggregate": "min"}}],
    }
    rs = load_study(_study(tmp_path, doc))
    space = rs.problems[0].space
    assert space.budget == pytest.approx(20 + 20 + 0.04 * 400 / 2, rel=1e-12)
    out = render(run_study(rs), figures=False)
    report = out.files["report.md"].decode()
    line = next(x for x in report.splitlines() if x.startswith("- Limits of `optimum_strongest`"))
    assert re.search(r"sh ±[\d.]+ N m \(", line) and re.search(r"cable \[0, [\d.]+\] N \(", line), line
    row = next(x for x in report.splitlines() if x.startswith("| base (baseline) |"))
    assert "sh ±20 N m (" in row and "cable [0, 400] N (" in row, row
    doc_out = json.loads(out.files["results.json"])
    assert {a["name"]: a["unit"] for d in doc_out["designs"] for a in d["actuators"]} == \
        {"sh": "N m", "el": "N m", "cable": "N"}  # every design's, in a study that mixes them
    assert not [n for n in doc_out["notes"] if "budget adds forces" in n]  # weighted: no note
    # the batch summary gives no ratio to an equal-split torque arm beside forces (it printed 0.007 for muscles)
    (tmp_path / "out" / "mixed").mkdir(parents=True)
    (tmp_path / "out" / "mixed" / "results.json").write_bytes(out.files["results.json"])
    rows = summary_rows(BatchReport(tmp_path / "out", (BatchEntry("mixed", "m.yaml", "done", "0" * 16),)))
    assert [r["problem"] for r in rows] == ["strongest"] and rows[0]["vs_conventional"] == ""
    # the same budget without weights adds newtons to newton-metres: the report says so
    doc["optimize"][0] = {**doc["optimize"][0], "budget": 48}
    del doc["optimize"][0]["budget_weights"]
    unweighted = json.loads(render(run_study(load_study(_study(tmp_path, doc, "unweighted.yaml"))),
                                   figures=False).files["results.json"])
    assert [n for n in unweighted["notes"] if n.startswith("problem strongest: its budget adds forces [N] and "
                                                           "torques [N m]")]


def test_sizing_motors_with_a_cable_gives_totals_and_shares_per_unit(tmp_path):
    """Two motors [N m] and a cable [N] sized for a force box: the cable's hundreds of newtons are not added to the
    motors' newton-metres. The total is given per unit, no share mixes them (the old report called every motor
    "nearly not needed", at 1-2 % of a total the cable filled), and no total-output ratio is taken across them."""
    doc = {
        "name": "mixed_sizing",
        "arm": {"type": "planar", "lengths": [0.4, 0.3], "masses": [2.0, 1.2], "gravity": 9.81},
        "actuators": [
            {"name": "sh", "joints": {"joint1": 1}, "limit": {"value": 20, "bounds": [0, 200]}},
            {"name": "el", "joints": {"joint2": 1}, "limit": {"value": 20, "bounds": [0, 200]}},
            {"name": "cable", "unit": "N", "joints": {"joint1": 0.02, "joint2": 0.015},
             "limit": {"lower": 0, "upper": 400, "bounds": [0, 5000]}},
        ],
        "designs": [{"name": "motors", "actuators": ["sh", "el"]}, {"name": "with_cable"}],
        "postures": {"type": "list", "angles": [[30, 60], [60, 90]]},
        "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
        "optimize": [{"name": "size", "kind": "sizing", "candidates": ["motors", "with_cable"],
                      "cost": {"sh": 1, "el": 1, "cable": 0.001},
                      "requirements": {"task_sets": [{"name": "push", "measure": "MFE", "box": [40, 40]}]}}],
    }
    out = render(run_study(load_study(_study(tmp_path, doc))), figures=False)
    res = json.loads(out.files["results.json"])["problems"][0]["result"]
    cands = {c["name"]: c for c in res["candidates"]}
    # the batch summary: a row per candidate, cheapest first, its cost with its unit, its shares of the cost
    (tmp_path / "out" / "mixed_sizing").mkdir(parents=True)
    (tmp_path / "out" / "mixed_sizing" / "results.json").write_bytes(out.files["results.json"])
    rows = summary_rows(BatchReport(tmp_path / "out", (BatchEntry("mixed_sizing", "m.yaml", "done", "0" * 16),)))
    assert [(r["problem"], r["objective"]) for r in rows] == [
        (f"size [{n}]", "cost (cheapest)" if k == 0 else "cost") for k, n in enumerate(res["ranking"])]
    assert [float(r["value"]) for r in rows] == pytest.approx([cands[n]["cost"] for n in res["ranking"]], rel=1e-5)
    assert rows[0]["unit"] == res["cost_unit"]
    # each actuator's share of the cost, as the report gives it (per-unit shares had read "cable 100.0% of N")
    first = cands[res["ranking"][0]]
    assert rows[0]["optimal_split"] == "; ".join(f"{a} {100 * first['contributions'][a]:.1f}% of the cost"
                                                 for a in ("sh", "el", "cable") if a in first["contributions"])
    assert sum(first["contributions"].values()) == pytest.approx(1.0, abs=1e-9)
    rec = out.files["report.md"].decode().split("## Recommendation", 1)[1].split("\n## ", 1)[0]
    best = cands[res["ranking"][0]]
    assert best["name"] == "with_cable" and best["limits"]["cable"] > 10 * max(best["limits"]["sh"],
                                                                              best["limits"]["el"])
    torques = best["limits"]["sh"] + best["limits"]["el"]
    cable = re.escape(_fmt(best["limits"]["cable"]))
    assert re.search(rf"total output {re.escape(_fmt(torques))} N m \+ {cable} N", rec), rec
    assert "total-output ratio" not in rec
    nearly = [x for x in rec.splitlines() if x.startswith("- Nearly not needed")]
    for x in nearly:  # a share, if any, is of its own unit's total
        for name, share in re.findall(r"(\w+) \(([\d.]+) % of the total in N m\)", x):
            assert float(share) == pytest.approx(100 * best["limits"][name] / torques, abs=0.06)
        assert "of the total output" not in x


def _fmt(x: float) -> str:
    from optimize.study.recommend import _num
    return _num(x)


def test_moment_arms_that_change_sign_over_the_postures_get_a_note(tmp_path):
    """arm7's anterior deltoid pitches the shoulder up at some postures and down at others; a biomechanics reader
    must be told which muscle changes role. The note lists every actuator-joint pair whose range in results.json
    (moment_arm_range) spans both signs beyond rounding, and only those."""
    rs = load_study(CONFIGS / "arm7_muscles.yaml", reduced=True)
    doc = json.loads(render(run_study(rs), figures=False).files["results.json"])
    base = next(d for d in doc["designs"] if d["name"] == rs.base.name or d["kind"] == "reference")
    ranges = [(a["name"], j, lo, hi) for a in base["actuators"] for j, (lo, hi) in a["moment_arm_range"].items()]
    tol = 1e-3 * max(max(abs(lo), abs(hi)) for _, _, lo, hi in ranges)
    both = [(n, j) for n, j, lo, hi in ranges if lo < -tol and hi > tol]
    note = next(n for n in doc["notes"] if "change sign over the postures" in n)
    assert note.startswith(f"{len(both)} moment arm(s) change sign") and len(both) > 5
    for n, j in both[:5]:
        assert f"{n} about {j} (" in note
