"""Studies that end in a decision (issue "Studies that end in a decision"): the cases a user met, as tests.

1. A 3-link arm under gravity, six mono/bi/tri-articular actuators with bounds [0, 60], worst-case exact force:
   the study ends with a "Recommendation" naming the split, with the polytopes alone and with both representations
   (the optimum's ellipsoid cannot hold the arm: not available, with its reason); the fair reference (the
   conventional arm optimised on the same budget) is checked against a grid search.
2. ``kind: topologies`` honours the actuators' limit bounds and takes ``limit_bounds``: a topology's optimum equals
   the bounded ``optimize`` problem of the same design.
Also: a problem that fails is reported with its error and a hint while the others are written; an optimiser's
numerical zero is a removed actuator; the three-link config flags the ellipsoid / exact-set disagreement.
"""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_support import CONFIGS, GRAVITY_POLYTOPE_ONLY  # noqa: E402
from cli_support import report_section as _section  # noqa: E402
from cli_support import run_cli as _run_cli  # noqa: E402

from manipulability.actuation import Actuation
from manipulability.polytopes import capability_polytope
from optimize.evaluate import objective_value
from optimize.study.loader import load_study
from optimize.study.report import render
from optimize.study.runner import VANISHED_SHARE, as_built, failure_hint, run_study


def _recommends_the_split(tmp_path: Path, text: str, name: str, design: str, verdict: str, *,
                          process: bool = False) -> tuple[Path, dict, str]:
    """Run a study (through a real process with ``process``): exit 0, and its Recommendation gives ``verdict`` and
    every actuator of ``design`` that is kept with its limit in N m. Returns (out folder, results.json, the
    Recommendation)."""
    proc, out = _run_cli(tmp_path, text, name, process=process)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    rec = _section((out / "report.md").read_text(), "Recommendation")
    assert verdict in rec
    for a in next(d for d in doc["designs"] if d["name"] == design)["actuators"]:
        if a["half_range"] > 0:
            assert f"{a['name']} ±{a['upper']:.4g} N m" in rec, a["name"]
    return out, doc, rec


# ----------------------------------------------------------------------------------------------------------------
# case 1
# ----------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("representations", ["[polytope]", "[polytope, ellipsoid]"])
def test_gravity_arm_study_ends_with_a_recommendation_naming_the_split(tmp_path, representations):
    text = GRAVITY_POLYTOPE_ONLY.replace("representations: [polytope]", f"representations: {representations}")
    out, doc, rec = _recommends_the_split(tmp_path, text, "gravity", "optimum_worst_case_force",
                                          "build `optimum_worst_case_force`",
                                          process=representations == "[polytope]")
    value = doc["problems"][0]["result"]["value"]
    assert f"Value: {value:.4g} N (MFE polytope w_m, worst case over 48 postures)" in rec
    assert "Binding postures" in rec
    if "ellipsoid" in representations:
        entry = doc["indices"]["optimum_worst_case_force"]["MFE"]["ellipsoid"]
        assert "cannot hold the arm against gravity" in entry["unavailable"]
        assert "Not available: `optimum_worst_case_force`" in (out / "report.md").read_text()


def test_fair_reference_is_the_conventional_arm_optimised_on_the_same_budget(tmp_path):
    """The fair comparison of case 1: the automatic conventional arm's three actuators optimised for the worst-case
    exact force on the same budget 60. References: a grid over the budget simplex (step 6), which the optimiser must
    match or beat; and no move of 0.1 N m between two actuators improves it (the objective is concave)."""
    path = tmp_path / "gravity.yaml"
    path.write_text(GRAVITY_POLYTOPE_ONLY)
    rs = load_study(path)
    run = run_study(rs)
    ref = run.outcomes[0].reference
    assert ref["design"] == "conventional" and "value" in ref

    def worst(limits) -> float:
        try:
            return float(np.min(capability_polytope(rs.arm, Actuation(np.eye(3), np.asarray(limits)), rs.q,
                                                    measure="MFE").indices().w_m))
        except ValueError:  # this split cannot hold the arm somewhere
            return -np.inf

    step, total = 6.0, 60.0
    grid = max(worst([a, b, total - a - b]) for a, b in itertools.product(np.arange(step, total, step), repeat=2)
               if total - a - b >= step - 1e-9)
    assert ref["value"] >= grid * (1 - 1e-9)
    r = np.array(list(ref["actuators"].values()))
    assert r.sum() == pytest.approx(total, rel=1e-9)
    assert worst(r) == pytest.approx(ref["value"], rel=1e-7)
    for i, j in itertools.permutations(range(3), 2):
        moved = r.copy()
        moved[i], moved[j] = moved[i] + 0.1, moved[j] - 0.1
        if moved[j] > 0:
            assert worst(moved) <= ref["value"] * (1 + 1e-7), (i, j)
    value = run.outcomes[0].result.value
    report = render(run, figures=False).files["report.md"].decode()
    assert f"the optimum is **{value / ref['value']:.3g}×** of it" in _section(report, "Recommendation")


# ----------------------------------------------------------------------------------------------------------------
# case 2: topologies honour the bounds
# ----------------------------------------------------------------------------------------------------------------
TOPOLOGIES = """\
name: topologies_bounded
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 0.8, bounds: [0.2, 1.2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 0.8, bounds: [0.2, 1.2]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 0.4, bounds: [0.1, 0.5]}}
designs:
  - {name: conventional, actuators: [shoulder, elbow], limits: {shoulder: 1, elbow: 1}, baseline: true}
  - {name: case1, c_comp: sqrt(2)}
postures: {type: sweep, fixed: {joint1: 30}, sweep: {joint: joint2, start: 10, stop: 170, num: 9}}
evaluate: {measures: [MFE]}
optimize:
  - {name: bounded, start: case1, budget: 2, objective: {measure: MFE, index: w_m, c_comp: sqrt(2)}}
  - {name: topo, kind: topologies, budget: 2, topologies: [conventional, case1],
     objective: {measure: MFE, index: w_m, c_comp: sqrt(2)}}
  - {name: topo_tight, kind: topologies, budget: 2, topologies: [conventional, case1],
     limit_bounds: {biarticular: [0.1, 0.3]}, objective: {measure: MFE, index: w_m, c_comp: sqrt(2)}}
"""


def test_topologies_honour_the_actuators_bounds_and_take_limit_bounds(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(TOPOLOGIES)
    run = run_study(load_study(path))
    by = {o.name: o for o in run.outcomes}
    bounded = by["bounded"].result
    topo = by["topo"].result.by_name["case1"]
    np.testing.assert_allclose(topo.value, bounded.value, rtol=1e-7)
    np.testing.assert_allclose(topo.half_range, bounded.half_range, rtol=1e-6, atol=1e-8)
    assert topo.half_range[2] <= 0.5 * (1 + 1e-9)  # the biarticular actuator's own bound holds
    tight = by["topo_tight"].result.by_name["case1"]
    assert tight.half_range[2] <= 0.3 * (1 + 1e-9) and tight.value < topo.value
    rec = _section(render(run, figures=False).files["report.md"].decode(), "Recommendation")
    assert "build topology `case1`" in rec


def test_topologies_study_exits_0_with_a_recommendation_naming_the_split(tmp_path):
    _recommends_the_split(tmp_path, TOPOLOGIES, "topologies", "optimum_topo_case1", "build topology `case1`")


def test_topologies_budget_out_of_a_topologys_bounds_is_refused_at_check(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(TOPOLOGIES.replace("bounds: [0.2, 1.2]", "bounds: [0.2, 0.9]"))
    with pytest.raises(ValueError, match=r"optimize\[1\]\.topologies\[0\]: a total output of 2 cannot be met by "
                                         r"topology conventional"):
        load_study(path)


# ----------------------------------------------------------------------------------------------------------------
# failed problems, vanished actuators, disagreement
# ----------------------------------------------------------------------------------------------------------------
HEAVY_PROBLEMS = """\
name: heavy_problems
arm: {type: planar, lengths: [0.5, 0.4, 0.3], masses: [2.0, 1.5, 0.8], gravity: 9.81}
actuators:
  - {name: m1, joints: {joint1: 1}, limit: {value: 10, bounds: [0, 30]}}
  - {name: m2, joints: {joint2: 1}, limit: {value: 10, bounds: [0, 30]}}
  - {name: m3, joints: {joint3: 1}, limit: {value: 10, bounds: [0, 30]}}
postures: {type: list, angles: [[0, 30, 30], [20, 40, 10]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - {name: too_weak, budget: 0.3, objective: {measure: MFE, index: w_m, representation: polytope}}
  - {name: fine, budget: 30, objective: {measure: MFE, index: w_m, representation: polytope}}
"""


def test_a_failed_problem_is_reported_and_the_others_are_written(tmp_path):
    path = tmp_path / "h.yaml"
    path.write_text(HEAVY_PROBLEMS)
    run = run_study(load_study(path))
    weak, fine = run.outcomes
    assert weak.failed and "cannot hold the arm against gravity" in weak.error and "budget" in weak.hint
    assert not fine.failed and fine.result.value > 0
    out = render(run, figures=False)
    doc = json.loads(out.files["results.json"])
    assert doc["problems"][0]["error"] == weak.error and doc["problems"][0]["hint"] == weak.hint
    assert doc["problems"][1]["error"] is None
    assert doc["problems"][1]["result"]["value"] == pytest.approx(fine.result.value, rel=1e-11)
    assert out.run["failed_problems"] == [{"problem": "too_weak", "error": weak.error, "hint": weak.hint}]
    rec = _section(out.files["report.md"].decode(), "Recommendation")
    assert "**Problem `too_weak` failed**" in rec and "build `optimum_fine`" in rec


def test_failure_hints_name_the_key_to_change():
    assert "solver.starts" in failure_hint("IPOPT failed from all 4 starts: ['Maximum_Iterations_Exceeded']")
    assert "singular: skip" in failure_hint("2 singular posture(s) (Jacobian condition number > 1e+08)")
    assert "representation: polytope" in failure_hint("no back end solves this problem: fast: ...")
    assert "--debug" in failure_hint("something nobody foresaw")


def test_an_optimisers_numerical_zero_is_a_removed_actuator():
    act = Actuation(np.array([[1.0, 0, 1], [0, 1, 1]]), np.array([1.0, 3e-11, 0.7]))
    built = as_built(act)
    np.testing.assert_array_equal(built.half_range, [1.0, 0.0, 0.7])
    assert as_built(act.with_limits(np.array([1.0, 2 * VANISHED_SHARE * 1.7, 0.7]))).half_range[1] > 0


def test_three_link_config_flags_the_ellipsoid_exact_set_disagreement(tmp_path):
    rs = load_study(CONFIGS / "three_link_multiarticular.yaml", reduced=True)
    report = render(run_study(rs), figures=False).files["report.md"].decode()
    rec = _section(report, "Recommendation")
    assert "Ellipsoid and exact set disagree" in rec and "trust the exact set" in rec
    assert "build `optimum_split_dme_w_v_exact`" in rec


def test_every_config_has_a_recommendation(tmp_path):
    for path in sorted(CONFIGS.glob("*.yaml")):
        doc = yaml.safe_load(path.read_text())
        assert doc, path
        report = render(run_study(load_study(path, reduced=True)), figures=False).files["report.md"].decode()
        rec = _section(report, "Recommendation")
        assert "build" in rec or "choose along the front" in rec, path.name


# ----------------------------------------------------------------------------------------------------------------
# case 3: a Pareto front over free bi-articular moment arms
# ----------------------------------------------------------------------------------------------------------------
PARETO_MOMENT_ARMS = """\
name: pareto_moment_arms
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
designs:
  - {name: conventional, actuators: [shoulder, elbow], limits: {shoulder: 1, elbow: 1}, baseline: true}
  - {name: case1, c_comp: sqrt(2)}
postures: {type: sweep, fixed: {joint1: 30}, sweep: {joint: joint2, start: 5, stop: 175, num: 18}}
evaluate: {measures: [MFE, DME]}
optimize:
  - name: force_vs_acceleration
    kind: pareto
    start: case1
    budget: 2
    free_alignment: {biarticular: {joint1: [0.2, 1.4], joint2: [0.2, 1.4]}}
    objectives:
      - {measure: MFE, index: w_m, c_comp: sqrt(2)}
      - {measure: DME, index: w_m, c_comp: sqrt(2)}
    points: 7
    solver: {starts: 4}
figures:
  - {kind: pareto, name: front, problem: force_vs_acceleration}
"""


def test_pareto_front_over_free_moment_arms_reports_each_points_moment_arms(tmp_path):
    """Case 3 (``actdesign run`` in this process): at least 5 of 7 points (each point that did not solve named with
    a reason), every point's moment arms in report.md, the variables on a bound flagged; the points are re-evaluated
    with the library (their reported values are the objectives of their designs)."""
    proc, out = _run_cli(tmp_path, PARETO_MOMENT_ARMS, "pareto")
    assert proc.returncode in (0, 1), proc.stderr
    doc = json.loads((out / "results.json").read_text())
    p = doc["problems"][0]
    assert p["error"] is None
    front, designs = p["front"], p["front_designs"]
    failed = p["result"].get("failed") or []
    assert len(front) >= 5 and len(front) + len(failed) == 7
    assert all(f["reason"] and f["hint"] for f in failed)
    table = _section((out / "report.md").read_text(), "Optimal designs")
    rows = [line for line in table.splitlines() if re.match(r"^\| \d+ \|", line)]
    assert len(rows) == len(front)
    for row, act in zip(rows, designs):
        A = np.array(act["alignment"])
        assert f"biarticular: {A[0, 2]:.4g}·joint1 + {A[1, 2]:.4g}·joint2" in row
        on_bound = [np.isclose(A[i, 2], b, atol=1e-5) for i in (0, 1) for b in (0.2, 1.4)]
        assert ("coefficient at its" in row) == any(on_bound), row
    rs = load_study(tmp_path / "pareto.yaml")
    plan = rs.problems[0]
    data = rs.arm.posture_data(rs.q)
    for (a, b), act in zip(front, designs):
        design = Actuation(np.array(act["alignment"]), np.array(act["upper"]))
        assert objective_value(plan.objectives[0], rs.arm, data, design) == pytest.approx(a, rel=1e-6)
        assert objective_value(plan.objectives[1], rs.arm, data, design) == pytest.approx(b, rel=1e-6)


LEG = """\
name: leg
arm: {type: planar, lengths: [0.45, 0.42], masses: [6.0, 3.0], gravity: 9.81}
actuators:
  - {name: hip, joints: {joint1: 1}, limit: {value: 40, bounds: [0, 120]}}
  - {name: knee, joints: {joint2: 1}, limit: {value: 40, bounds: [0, 120]}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {value: 40, bounds: [0, 80]}}
designs:
  - {name: motors, actuators: [hip, knee], limits: {hip: 60, knee: 60}, baseline: true}
  - {name: all}
postures: {type: grid, axes: {joint1: {start: -80, stop: -30, num: 3}, joint2: {start: 20, stop: 100, num: 3}}}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - {name: strongest, start: all, budget: 120, objective: {measure: MFE, index: w_m, representation: polytope,
                                                           aggregate: min}}
"""


@pytest.mark.parametrize("bound", [0.2, 2, 80])
def test_a_gain_of_a_few_percent_over_the_fair_reference_is_called_small_with_its_digits(tmp_path, bound):
    """Where the extra actuator adds under 5 % over the baseline's actuators re-split on the same budget, the
    recommendation says so (a user was told "build" for 1.002×, printed as "1×"); a bi-articular actuator bounded
    at 0.2 and 2 N m adds 0.2 % and 2.4 %, one bounded at 80 N m 59 %."""
    text = LEG.replace("limit: {value: 40, bounds: [0, 80]}", f"limit: {{value: {bound / 2}, bounds: [0, {bound}]}}")
    proc, out = _run_cli(tmp_path, text, "leg")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    p = doc["problems"][0]
    fair = p["result"]["value"] / p["reference"]["value"]
    rec = _section((out / "report.md").read_text(), "Recommendation")
    kept = [a["name"] for a in next(d for d in doc["designs"] if d["name"] == "optimum_strongest")["actuators"]
            if a["half_range"] > VANISHED_SHARE * 120 and a["name"] not in ("hip", "knee")]
    assert kept == ["bi"] and (fair < 1.05) == (bound < 80)
    if bound < 80:
        assert "**Small gain**: the extra actuator `bi` adds only" in rec and f"{100 * (fair - 1):.1f} %" in rec
    else:
        assert "**Small gain**" not in rec
    shown = f"{fair:.4g}×" if abs(fair - 1) < 0.01 else f"{fair:.3g}×"
    assert f"the optimum is **{shown}** of it" in rec


def test_a_removed_actuator_has_no_moment_arms_in_the_text():
    """A Pareto point's actuation as the solver left it: the bi-articular limit at an optimiser's zero (1e-9 of the
    total) is removed, so its coefficients are not listed as if it were built."""
    from optimize.study.recommend import actuation_moment_arms

    act = {"names": ["sh", "el", "bi", "tri"], "half_range": [1.0, 0.8, 1e-9, 0.3],
           "alignment": [[1, 0, 1, 1], [0, 1, 1, 1], [0, 0, 0, 1]]}
    assert actuation_moment_arms(act, ["j1", "j2", "j3"]) == "tri: 1·j1 + 1·j2 + 1·j3"
    act["half_range"][2] = 0.2
    assert actuation_moment_arms(act, ["j1", "j2", "j3"]) == "bi: 1·j1 + 1·j2; tri: 1·j1 + 1·j2 + 1·j3"


def test_an_optimum_that_cannot_hold_the_arm_is_not_simply_recommended(tmp_path):
    """An upward-force objective (support) does not see that a 60 N m leg cannot hold itself: the headline must not
    be a bare "build", and it names the postures (checked against the holding LP's list in results.json)."""
    text = LEG.replace("budget: 120, objective: {measure: MFE, index: w_m, representation: polytope,\n"
                       "                                                           aggregate: min}}",
                       "budget: 60, objective: {measure: MFE, index: support, direction: [0, 1], "
                       "representation: polytope, aggregate: mean}}")
    proc, out = _run_cli(tmp_path, text, "weak_leg")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    best = next(d for d in doc["designs"] if d["name"] == "optimum_strongest")
    assert best["cannot_hold"] and doc["problems"][0]["result"]["value"] > 0
    rec = _section((out / "report.md").read_text(), "Recommendation")
    assert "build `optimum_strongest`." not in rec
    assert f"**it cannot hold the arm against gravity** at {len(best['cannot_hold'])} of" in rec
