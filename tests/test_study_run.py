"""Running a study in process: its numbers equal the analysis library's, results.json is byte-deterministic, and
the report says what it should."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml
from cli_support import GRAVITY_POLYTOPE_ONLY  # noqa: E402

from manipulability.ellipsoids import ellipsoid_indices
from manipulability.paper import PAPER_C_COMP, case1, case2, conventional, paper_arm
from manipulability.polytopes import capability_polytope
from optimize.study.loader import load_study
from optimize.study.output import existing_hash, write_study_dir
from optimize.study.report import finite_document, render, render_report, results_document
from optimize.study.runner import run_study

STUDY = {
    "name": "small_paper",
    "title": "Small paper study",
    "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
    "actuators": [
        {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
        {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
        {"name": "biarticular", "joints": {"joint1": 1, "joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
    ],
    "designs": [
        {"name": "conventional", "actuators": ["shoulder", "elbow"], "limits": {"shoulder": 1, "elbow": 1},
         "baseline": True},
        {"name": "case1", "c_comp": "sqrt(2)"},
        {"name": "case2", "limits": {"shoulder": 0.5, "elbow": 0.5, "biarticular": 1}, "c_comp": "sqrt(2)"},
    ],
    "postures": {"type": "sweep", "fixed": {"joint1": 30}, "sweep": {"joint": "joint2", "start": 1, "stop": 179,
                                                                      "num": 23}},
    "evaluate": {"measures": ["MFE", "DME", "IME"], "representations": ["ellipsoid", "polytope"],
                 "payload_mass": 0.5},
    "figures": [{"kind": "indices", "name": "fig7", "measure": "MFE", "designs": ["conventional", "case1", "case2"]},
                {"kind": "capability", "name": "fig3", "measure": "MFE", "posture": [30, 60],
                 "designs": ["conventional", "case2"], "unextended": True}],
}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    path = d / "small_paper.yaml"
    path.write_text(yaml.safe_dump(STUDY, sort_keys=False))
    rs = load_study(path)
    run = run_study(rs)
    return rs, run, render(run)


def test_numbers_equal_the_python_api(rendered):
    rs, run, out = rendered
    doc = json.loads(out.files["results.json"])
    arm = paper_arm()
    np.testing.assert_allclose(np.deg2rad(np.array(doc["postures"]["q_deg"])), rs.q, rtol=1e-11)
    q = np.column_stack([np.full(23, np.deg2rad(30.0)), np.deg2rad(np.linspace(1, 179, 23))])  # the file's sweep
    designs = {"conventional": (conventional(), 1.0), "case1": (case1(), PAPER_C_COMP),
               "case2": (case2(), PAPER_C_COMP)}
    for name, (act, c) in designs.items():
        for measure in ("MFE", "DME", "IME"):
            mp = 0.5 if measure == "IME" else None
            ref = ellipsoid_indices(arm, act, q, measure=measure, c_comp=c, payload_mass=mp, check_fidelity=False)
            poly = capability_polytope(arm, act, q, measure=measure, payload_mass=mp).indices()
            got = doc["indices"][name][measure]
            for w in ("w_v", "w_m", "w_r"):
                # 12 significant digits in the file
                np.testing.assert_allclose(got["ellipsoid"][w]["values"], getattr(ref, w), rtol=1e-11, atol=0)
                np.testing.assert_allclose(got["polytope"][w]["values"], getattr(poly, w), rtol=1e-11, atol=1e-14)
                assert got["ellipsoid"][w]["mean"] == pytest.approx(float(np.mean(getattr(ref, w))), rel=1e-11)
    # ratio to the conventional arm = ratio of the means
    r = doc["indices"]["case1"]["MFE"]["ellipsoid"]["w_v"]
    base = doc["indices"]["conventional"]["MFE"]["ellipsoid"]["w_v"]
    assert r["ratio"] == pytest.approx(r["mean"] / base["mean"], rel=1e-11)
    # the paper: case 1 has about 1.5 times the conventional w_v of the MFE, case 2 about 1.2 times
    assert r["ratio"] == pytest.approx(1.5, abs=0.06)
    assert doc["indices"]["case2"]["MFE"]["ellipsoid"]["w_v"]["ratio"] == pytest.approx(1.2, abs=0.05)


def test_csv_holds_the_same_numbers(rendered):
    rs, run, out = rendered
    doc = json.loads(out.files["results.json"])
    lines = out.files["indices.csv"].decode().splitlines()
    head = lines[0].split(",")
    assert head == ["posture", "posture_set", "joint1_deg", "joint2_deg", "design", "measure", "representation",
                    "w_v", "w_m", "w_r"]
    n = rs.q.shape[0]
    assert len(lines) - 1 == n * 3 * 3 * 2  # postures x designs x measures x representations
    rows = [ln.split(",") for ln in lines[1:]]
    sample = [r for r in rows if r[4] == "case2" and r[5] == "DME" and r[6] == "polytope"]
    assert len(sample) == n
    np.testing.assert_allclose([float(r[8]) for r in sample],
                               doc["indices"]["case2"]["DME"]["polytope"]["w_m"]["values"], rtol=0, atol=0)


def test_results_json_is_deterministic(rendered, tmp_path):
    rs, run, out = rendered
    again = render(run_study(load_study(rs.source)))
    assert again.files["results.json"] == out.files["results.json"]
    assert again.files["indices.csv"] == out.files["indices.csv"]
    assert again.files["report.md"] == out.files["report.md"]
    text = out.files["results.json"].decode()
    assert text.endswith("\n") and "time" not in json.loads(text)["study"]
    for word in ("wall_time", "host", "finished_utc", str(tmp_path)):
        assert word not in text


def test_report_tables_and_figures(rendered):
    rs, run, out = rendered
    md = out.files["report.md"].decode()
    assert md.startswith("# Small paper study")
    assert "## What was asked" in md and "## Designs" in md and "## Indices" in md
    # limits as shares of the total output, alignment
    assert "| case2 | 1.414 | 2 | shoulder ±0.5 (25.0 %), elbow ±0.5 (25.0 %), biarticular ±1 (50.0 %)" in md
    assert "biarticular: 1·joint1 + 1·joint2" in md
    for stem in ("fig7", "fig3"):
        assert f"![{stem}](figures/{stem}.png)" in md
        assert out.files[f"figures/{stem}.png"].startswith(b"\x89PNG")
        assert out.files[f"figures/{stem}.svg"].lstrip().startswith(b"<?xml")
    doc = json.loads(out.files["results.json"])
    assert doc["schema"] == "actdesign.results/1"
    assert sorted(doc["figures"]) == sorted(p for p in out.files if p.startswith("figures/"))


def test_write_study_dir_is_atomic_and_replaces(rendered, tmp_path):
    rs, run, out = rendered
    dest = tmp_path / "res"
    write_study_dir(dest, out.files, out.run)
    assert existing_hash(dest) == rs.content_hash
    assert sorted(p.name for p in dest.iterdir()) == [".actdesign.json", "figures", "indices.csv", "report.md",
                                                      "results.json", "run.json"]
    files = dict(out.files)
    files["results.json"] = files["results.json"].replace(rs.content_hash.encode(), b"0" * 64)
    write_study_dir(dest, files)
    assert existing_hash(dest) == "0" * 64
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no staging left beside


#: A study that validates but cannot run: a redundant arm in a vertical plane whose actuators are far too weak to
#: hold it, so its static force set is empty (the analysis raises at run time).
HEAVY = {
    "name": "heavy",
    "arm": {"type": "planar", "lengths": [0.5, 0.4, 0.3], "masses": [2.0, 1.5, 0.8], "gravity": 9.81},
    "actuators": [{"name": f"m{i}", "joints": {f"joint{i}": 1}, "limit": 0.1} for i in (1, 2, 3)],
    "postures": {"type": "list", "angles": [[0, 30, 30]]},
    "evaluate": {"measures": ["MFE"]},
}


def test_an_evaluation_that_cannot_be_made_does_not_stop_the_study(tmp_path):
    """Every design of HEAVY is too weak to hold the arm: each evaluation is recorded as not available, with the
    reason, and the study is still written (results.json says why, the report shows n/a)."""
    path = tmp_path / "heavy.yaml"
    path.write_text(yaml.safe_dump(HEAVY))
    run = run_study(load_study(path))
    assert run.series and all(not s.available and "cannot hold the arm against gravity" in s.unavailable
                              for s in run.series)
    doc = results_document(run)
    for design, measures in doc["indices"].items():
        assert "cannot hold the arm" in measures["MFE"]["ellipsoid"]["unavailable"], design
    report = render_report(finite_document(doc))
    assert "| n/a | n/a |" in report and "Not available:" in report


# ----------------------------------------------------------------------------------------------------------------
# singular postures: evaluate.singular and optimize[].singular
# ----------------------------------------------------------------------------------------------------------------
SINGULAR = {
    "name": "singular",
    "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
    "actuators": STUDY["actuators"],
    "designs": STUDY["designs"][:2],
    "postures": {"type": "list", "angles": [[30, 0], [30, 45], [30, 90], [30, 180], [30, 135]]},
    "evaluate": {"measures": ["MFE", "DME"], "representations": ["ellipsoid", "polytope"]},
    "optimize": [
        {"name": "wm", "budget": 2, "objective": {"measure": "MFE", "index": "w_m", "c_comp": "sqrt(2)"}},
        {"name": "wv", "budget": 2, "objective": {"measure": "MFE", "index": "w_v", "c_comp": "sqrt(2)"},
         "solver": {"starts": 2}},
        {"name": "front", "kind": "pareto", "budget": 2, "points": 2,
         "objectives": [{"measure": "MFE", "index": "w_m"}, {"measure": "DME", "index": "w_m"}]},
        {"name": "tops", "kind": "topologies", "budget": 2, "topologies": ["conventional", "case1"],
         "objective": {"measure": "MFE", "index": "w_m"}},
    ],
}
KEPT = [1, 2, 4]


def _run_doc(tmp_path, study: dict, name: str) -> dict:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(dict(study, name=name)))
    return json.loads(render(run_study(load_study(path)), figures=False).files["results.json"])


def test_singular_skip_runs_over_the_other_postures_and_lists_the_skipped(tmp_path):
    """evaluate.singular: skip: the study runs (evaluation, an optimum by Clarabel and one by IPOPT, a pareto front
    and a topology ranking), results.json and report.md list the two skipped postures, and every number equals that
    of the same study written with only the regular postures (tolerance 1e-9 relative: the same computation)."""
    skip = copy.deepcopy(SINGULAR)
    skip["evaluate"]["singular"] = "skip"
    doc = _run_doc(tmp_path, skip, "skip")
    clean = copy.deepcopy(SINGULAR)
    clean["postures"]["angles"] = [SINGULAR["postures"]["angles"][i] for i in KEPT]
    ref = _run_doc(tmp_path, clean, "clean")
    assert doc["postures"]["skipped"] == [{"index": 0, "q_deg": [30.0, 0.0]}, {"index": 3, "q_deg": [30.0, 180.0]}]
    assert doc["postures"]["singular"] == "skip" and doc["postures"]["count"] == 3
    np.testing.assert_allclose(doc["postures"]["q_deg"], ref["postures"]["q_deg"], rtol=1e-12)
    assert ref["postures"]["skipped"] == []
    for name, per_measure in ref["indices"].items():
        for measure, per_rep in per_measure.items():
            for rep, per_index in per_rep.items():
                for w, stats in per_index.items():
                    np.testing.assert_allclose(doc["indices"][name][measure][rep][w]["values"], stats["values"],
                                               rtol=1e-9, atol=1e-12, err_msg=f"{name} {measure} {rep} {w}")
    designs = {d["name"]: d for d in doc["designs"]}
    for d in ref["designs"]:
        np.testing.assert_allclose([a["half_range"] for a in designs[d["name"]]["actuators"]],
                                   [a["half_range"] for a in d["actuators"]], rtol=1e-6, atol=1e-8,
                                   err_msg=d["name"])
    assert all(p["singular"] == "skip" and p["skipped_postures"] == [] for p in doc["problems"])
    assert not any("singular posture" in n for n in doc["notes"])
    report = render_report(doc)
    assert ("**Singular postures skipped** (`evaluate.singular: skip`): #0 (30, 0 deg), #3 (30, 180 deg)"
            in report)
    assert "Mean over the 3 postures" in report


def test_problem_singular_skip_drops_them_from_that_problem_only(tmp_path):
    """optimize[].singular: skip passes singular='skip' to optimize_design, pareto_front and compare_topologies:
    each problem lists the postures it dropped and its optimum is the API's over the regular postures alone; the
    evaluated designs keep all five postures (with a note naming the singular ones)."""
    from optimize import api
    from optimize.design_space import DesignSpace
    from optimize.objectives import Objective

    study = copy.deepcopy(SINGULAR)
    for p in study["optimize"]:
        p["singular"] = "skip"
    doc = _run_doc(tmp_path, study, "problem_skip")
    listed = [{"index": 0, "q_deg": [30.0, 0.0]}, {"index": 3, "q_deg": [30.0, 180.0]}]
    assert [p["skipped_postures"] for p in doc["problems"]] == [listed] * 4
    assert doc["postures"]["count"] == 5 and doc["postures"]["skipped"] == []
    assert any("2 singular posture(s)" in n and "#3 (30, 180 deg)" in n for n in doc["notes"])
    q = np.deg2rad(np.array(SINGULAR["postures"]["angles"], dtype=float))[KEPT]
    space = DesignSpace(case1().with_limits(np.full(3, 2 / 3)), budget=2.0, limit_bounds=(0, 2))
    ref = api.optimize_design(paper_arm(), space, q, Objective("MFE", "w_m", c_comp=PAPER_C_COMP))
    optimum = next(d for d in doc["designs"] if d["name"] == "optimum_wm")
    np.testing.assert_allclose([a["half_range"] for a in optimum["actuators"]], ref.half_range, rtol=1e-7,
                               atol=1e-9)
    assert doc["problems"][0]["result"]["value"] == pytest.approx(ref.value, rel=1e-9)
    report = render_report(doc)
    assert report.count("Singular postures skipped in this problem (`singular: skip`): #0 (30, 0 deg), "
                        "#3 (30, 180 deg).") == 4


def test_singular_error_names_the_keys_to_set(tmp_path):
    """Default (error): a problem over singular postures fails naming them in degrees and the two keys to set."""
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(dict(SINGULAR, optimize=SINGULAR["optimize"][1:2])))
    outcome = run_study(load_study(path)).outcomes[0]
    assert outcome.failed and outcome.hint
    msg = outcome.error
    assert "\n" not in msg and msg.startswith("2 singular posture(s)")
    assert "#0 (30, 0 deg); #3 (30, 180 deg)" in msg
    assert "set optimize[0].singular: skip (this problem) or evaluate.singular: skip (the whole study)" in msg
    assert "singular='skip'" not in msg


def test_capability_figure_of_a_design_with_a_c_comp_policy(tmp_path):
    # a c_comp policy is a word, not a number: the figure's legend failed formatting it as one
    study = copy.deepcopy(STUDY)
    study["name"] = "policy_figure"
    study["designs"] = [{"name": "conventional", "actuators": ["shoulder", "elbow"], "limits": {"shoulder": 1,
                                                                                             "elbow": 1},
                         "baseline": True}, {"name": "fitted", "c_comp": "inscribed"}]
    study["postures"] = {"type": "list", "angles": [[30, 60], [30, 90]]}
    study["evaluate"] = {"measures": ["MFE"]}
    study["figures"] = [{"kind": "capability", "name": "fig3", "measure": "MFE", "posture": [30, 90],
                         "designs": ["conventional", "fitted"]}]
    path = tmp_path / "policy_figure.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    out = render(run_study(load_study(path)))
    assert out.files["figures/fig3.png"][:8] == b"\x89PNG\r\n\x1a\n"
    assert out.files["figures/fig3.svg"].lstrip().startswith(b"<?xml")




def test_an_optimum_the_ellipsoid_model_cannot_hold_is_reported_by_its_exact_sets(tmp_path):
    """Issue "Studies that end in a decision", case 1: the optimiser's worst-case exact force under gravity
    succeeded, then the study failed in the paper-ellipsoid evaluation of the optimum (results.json's
    ``evaluation``), which it never asked for. Now that evaluation keeps the polytope with a note; the study's own
    numbers for the optimum equal the library's, and their worst case is the optimiser's value. The study asked for
    the polytope alone, so the missing ellipsoid gets no note (the next test asks for both and gets one)."""
    p = tmp_path / "s.yaml"
    p.write_text(GRAVITY_POLYTOPE_ONLY)
    rs = load_study(p)
    run = run_study(rs)
    outcome = run.outcomes[0]
    best = outcome.optimum[0]
    assert all(s.representation == "polytope" for s in run.series)
    series = next(s for s in run.series if s.design == best.name and s.measure == "MFE")
    ref = capability_polytope(rs.arm, best.actuation, rs.q, measure="MFE").indices()
    np.testing.assert_allclose(series.w_m, ref.w_m, rtol=1e-9)
    np.testing.assert_allclose(series.w_m.min(), outcome.result.value, rtol=1e-6)
    values = outcome.result.evaluation.values
    assert values and all(k[1] == "polytope" for k in values)
    np.testing.assert_allclose(values[("MFE", "polytope", "w_m", "min")], outcome.result.value, rtol=1e-6)
    # the study asked for the polytope only: that the optimum has no ellipsoid is not worth a note
    assert not any("no ellipsoid evaluation" in n for n in run.notes)


def test_an_optimum_a_representation_cannot_evaluate_is_reported_as_not_available(tmp_path):
    """The same study asking for the ellipsoid too: the optimum's ellipsoid cannot be made (the ball of eq. 18 cannot
    hold the arm where the actuators' box can), so it is recorded as not available with its reason, and the study
    goes on: the polytope numbers are still those of the library."""
    p = tmp_path / "s.yaml"
    p.write_text(GRAVITY_POLYTOPE_ONLY.replace("representations: [polytope]", "representations: [polytope, ellipsoid]"))
    rs = load_study(p)
    run = run_study(rs)
    best = run.outcomes[0].optimum[0]
    ellipsoid = run.get(best.name, "MFE", "ellipsoid")
    assert not ellipsoid.available and "cannot hold the arm against gravity" in ellipsoid.unavailable
    assert np.isnan(ellipsoid.w_m).all()
    polytope = run.get(best.name, "MFE", "polytope")
    ref = capability_polytope(rs.arm, best.actuation, rs.q, measure="MFE").indices()
    np.testing.assert_allclose(polytope.w_m, ref.w_m, rtol=1e-9)
    assert any("not available" in n and best.name in n for n in run.notes)
