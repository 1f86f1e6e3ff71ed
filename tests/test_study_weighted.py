"""Studies whose budget weights its actuators (a cable in N beside motors in N m), topologies that tie, and
objectives no design can change: what the recommendation tells a designer to build.

Values are recomputed here through the library API (``optimize_design`` on a DesignSpace with the same weights),
shares from the limits the results give, and the texts checked for the decision they state."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from manipulability import Actuation, PlanarArm
from manipulability.errors import ValueDomainError
from optimize import DesignSpace, Objective, optimize_design, pareto_front
from optimize.study.loader import load_study
from optimize.study.report import render
from optimize.study.runner import run_study

EXO = {
    "name": "exo", "seed": 1,
    "arm": {"type": "planar", "lengths": [0.30, 0.28], "masses": [2.5, 1.8], "gravity": 9.81},
    "actuators": [
        {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": 12, "bounds": [4, 25]}},
        {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": 8, "bounds": [3, 20]}},
        {"name": "cable", "joints": {"joint1": 0.04, "joint2": 0.04}, "unit": "N",
         "limit": {"value": 250, "bounds": [0, 500]}},
    ],
    "designs": [{"name": "conventional", "actuators": ["shoulder", "elbow"], "limits": {"shoulder": 18, "elbow": 12},
                 "baseline": True},
                {"name": "with_cable"}],
    "postures": {"type": "list", "angles": [[-20, 20], [0, 60], [40, 90], [80, 130]]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
}
OBJECTIVE = {"measure": "MFE", "index": "w_m", "representation": "polytope", "aggregate": "min"}
WEIGHTS = {"cable": 0.04}


def _run(tmp_path, study: dict):
    path = tmp_path / f"{study['name']}.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    run = run_study(load_study(path))
    out = render(run)
    return json.loads(out.files["results.json"]), out.files["report.md"].decode()


def _api_optimum(names, weights) -> float:
    arm = PlanarArm([0.30, 0.28], [2.5, 1.8], gravity=9.81)
    cols = {"shoulder": [1.0, 0.0], "elbow": [0.0, 1.0], "cable": [0.04, 0.04]}
    bounds = {"shoulder": (4, 25), "elbow": (3, 20), "cable": (0, 500)}
    start = {"shoulder": 12.0, "elbow": 8.0, "cable": 250.0}
    w = [weights.get(a, 1.0) for a in names]
    r = np.array([start[a] for a in names])
    act = Actuation(np.array([cols[a] for a in names]).T, r, names=names)
    space = DesignSpace(act, budget=30.0, budget_weights=w, limit_bounds={a: bounds[a] for a in names})
    q = np.deg2rad(np.array(EXO["postures"]["angles"], dtype=float))
    return optimize_design(arm, space, q, Objective(**OBJECTIVE), evaluate=False).value


def test_a_topologies_problem_takes_budget_weights_and_shares_are_of_the_weighted_budget(tmp_path):
    """A topologies problem with budget_weights was refused, while the report told the user to give them; the
    optimum's shares were of the unweighted sum (N and N m added), so a 10 % elbow read 1.1 % and 'nearly
    vanished'."""
    study = {**EXO, "optimize": [
        {"name": "worst", "start": "with_cable", "budget": 30, "budget_weights": WEIGHTS, "objective": OBJECTIVE},
        {"name": "which", "kind": "topologies", "budget": 30, "budget_weights": WEIGHTS,
         "topologies": ["conventional", "with_cable"], "objective": OBJECTIVE}]}
    doc, report = _run(tmp_path, study)
    which = next(p for p in doc["problems"] if p["name"] == "which")["result"]
    with_cable = _api_optimum(["shoulder", "elbow", "cable"], WEIGHTS)
    motors = _api_optimum(["shoulder", "elbow"], {})
    np.testing.assert_allclose(which["values"]["with_cable"], with_cable, rtol=1e-6)
    np.testing.assert_allclose(which["values"]["conventional"], motors, rtol=1e-6)
    assert with_cable > 1.2 * motors and which["ranking"][0] == "with_cable"
    designs = {d["name"]: d for d in doc["designs"]}
    for name in ("optimum_worst", "optimum_which_with_cable"):
        d = designs[name]
        spent = {a["name"]: WEIGHTS.get(a["name"], 1.0) * a["half_range"] for a in d["actuators"]}
        np.testing.assert_allclose(sum(spent.values()), 30.0, rtol=1e-7)
        for a in d["actuators"]:
            np.testing.assert_allclose(a["share"], spent[a["name"]] / 30.0, rtol=1e-9)
    shares = {a["name"]: a["share"] for a in designs["optimum_worst"]["actuators"]}
    assert min(shares.values()) > 0.02  # none is 'nearly vanished' once the cable's force is weighted
    assert "Nearly vanished" not in report
    assert f"elbow ±{designs['optimum_worst']['actuators'][1]['upper']:.4g} N m ({100 * shares['elbow']:.1f} % of " \
           "the budget)" in report
    # the fair reference is made with the same weights (the baseline's motors weigh 1): it equals the motors' optimum
    ref = next(p for p in doc["problems"] if p["name"] == "worst")["reference"]
    np.testing.assert_allclose(ref["value"], motors, rtol=1e-6)


def test_a_tie_between_topologies_builds_the_one_with_fewer_actuators(tmp_path):
    """Unweighted, the cable's 1 N counts as 1 N m of budget and the optimiser removes it: both topologies reach the
    same value, and the recommendation named the three-actuator topology (first in the ranking)."""
    study = {**EXO, "optimize": [{"name": "which", "kind": "topologies", "budget": 30,
                                  "topologies": ["with_cable", "conventional"], "objective": OBJECTIVE}]}
    doc, report = _run(tmp_path, study)
    values = next(p for p in doc["problems"] if p["name"] == "which")["result"]["values"]
    np.testing.assert_allclose(values["with_cable"], values["conventional"], rtol=1e-6)
    rec = report.split("## Recommendation", 1)[1].split("\n## ", 1)[0]
    assert "build topology `conventional`: it ties with `with_cable`" in rec


def test_an_objective_no_design_of_the_space_changes_is_refused():
    """The velocity set does not depend on the torque limits: with the alignment fixed every design scores the same,
    and IPOPT called its start the optimum ('build optimum_speed', a 'small gain' of -0.4 %)."""
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    act = Actuation(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]), np.ones(3), speed_limits=np.ones(3))
    space = DesignSpace(act, budget=3.0)
    q = np.deg2rad([[30.0, 60.0], [30.0, 90.0]])
    velocity = Objective("velocity", "w_m", "polytope", "min")
    with pytest.raises(ValueDomainError, match="does not depend on the torque limits"):
        optimize_design(arm, space, q, velocity)
    with pytest.raises(ValueDomainError, match="does not depend on the torque limits"):
        pareto_front(arm, space, q, Objective("MFE", "w_m", "polytope", "min"), velocity, n=3)


def test_a_velocity_problem_with_free_moment_arms_has_no_fair_reference_and_says_why(tmp_path):
    """With free moment arms the velocity set is an objective; the fair reference (the baseline's actuators, whose
    alignment is fixed) then has nothing to optimise, and the report said its optimisation 'failed', advising to
    free the alignment the user had freed."""
    act = {"limit": {"value": "2/3", "bounds": [0, 2]}, "speed_limit": 1}
    study = {"name": "vel", "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
             "actuators": [{"name": "shoulder", "joints": {"joint1": 1}, **act},
                           {"name": "elbow", "joints": {"joint2": 1}, **act},
                           {"name": "biarticular", "joints": {"joint1": 1, "joint2": 1}, **act}],
             "designs": [{"name": "conventional", "actuators": ["shoulder", "elbow"],
                          "limits": {"shoulder": 1, "elbow": 1}, "baseline": True}, {"name": "case1"}],
             "postures": {"type": "list", "angles": [[30, 60], [30, 90], [30, 120]]},
             "evaluate": {"measures": ["velocity"], "representations": ["polytope"]},
             "optimize": [{"name": "vel_free", "start": "case1",
                           "free_alignment": {"biarticular": {"joint1": [0.2, 2], "joint2": [0.2, 2]}},
                           "objective": {"measure": "velocity", "index": "w_m", "representation": "polytope",
                                         "aggregate": "min"}}]}
    doc, report = _run(tmp_path, study)
    ref = doc["problems"][0]["reference"]
    assert "value" not in ref and "does not depend on their limits" in ref["unavailable"]
    assert "failed" not in ref["unavailable"] and "free_alignment" not in report.split("## What was asked")[0]


def test_without_budget_weights_shares_and_totals_are_per_unit(tmp_path):
    """A cable in N beside motors in N m with no budget weights: a share of the sum of N and N m means nothing (the
    cable read 92 % of '265.8 N or N m'); each share is now of its own unit's total, and the designs table gives a
    total per unit."""
    doc, report = _run(tmp_path, {**EXO, "optimize": []})
    d = next(x for x in doc["designs"] if x["name"] == "with_cable")
    shares = {a["name"]: a["share"] for a in d["actuators"]}
    np.testing.assert_allclose([shares["shoulder"] + shares["elbow"], shares["cable"]], [1.0, 1.0], rtol=1e-12)
    np.testing.assert_allclose(shares["shoulder"], 12 / 20, rtol=1e-12)
    assert "| with_cable | 1 | 20 N m + 250 N |" in report
    assert d["total_outputs_by_unit"] == {"N m": 20.0, "N": 250.0}  # the limits of EXO, added per unit
    assert "total_outputs_by_unit" not in next(x for x in doc["designs"] if x["name"] == "conventional")


S5 = """
name: s5
arm: {type: planar, lengths: [0.30, 0.28], masses: [2.5, 1.8]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 12, bounds: [4, 25]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 8, bounds: [3, 20]}}
  - {name: tendon, joints: {joint1: 0.03, joint2: 0.03}, unit: N, limit: {lower: 0, upper: 400, bounds: [0, 600]}}
designs:
  - {name: conventional, actuators: [shoulder, elbow], limits: {shoulder: 15, elbow: 15}, baseline: true}
  - {name: start}
postures:
  type: grid
  axes: {joint1: {start: -20, stop: 100, num: 7}, joint2: {start: 20, stop: 130, num: 6}}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - {name: opt, start: start, budget: 220, objective: {measure: MFE, index: w_m, representation: polytope,
                                                      aggregate: min}}
  - name: size
    kind: sizing
    candidates: [conventional, start]
    requirements: {task_sets: [{name: tip_box, measure: MFE, box: [20, 20]}]}
"""


def test_free_ranges_read_as_limits_and_a_free_limit_is_not_called_held_by_its_bound(tmp_path):
    """The no-loss ranges were half-ranges printed beside boxes ('tendon [0, 350] N' then 'tendon from 175 to
    182.7 N'), and a limit on its bound but free at no loss was 'stopped by the design space: widening that bound
    may pay'. A sizing cost that adds N and N m gets a note."""
    doc, report = _run(tmp_path, yaml.safe_load(S5))
    p = next(x for x in doc["problems"] if x["name"] == "opt")
    d = next(x for x in doc["designs"] if x["name"] == "optimum_opt")
    rng = p["optimal_ranges"]
    tendon = next(a for a in d["actuators"] if a["name"] == "tendon")
    upper = [tendon["upper"] / tendon["half_range"] * v for v in rng["tendon"]]  # the box keeps its shape
    rec = report.split("## Recommendation", 1)[1].split("\n## ", 1)[0]
    assert f"tendon from [0, {upper[0]:.4g}] to [0, {upper[1]:.4g}] N" in rec
    assert tendon["lower"] == 0 and upper[0] - 1e-6 <= tendon["upper"] <= upper[1] + 1e-6
    free = [a for a, (lo, hi) in rng.items() if hi - lo > 1e-3 * max(x["half_range"] for x in d["actuators"])]
    held = p["result"]["at_bounds"]
    assert any(b["actuator"] in free for b in held)  # the case this test is about: a free limit on its bound
    on_bound = next((line for line in rec.splitlines() if "**On a bound**" in line), "")
    assert not any(f"{a} limit at its" in on_bound for a in free)
    notes = report.split("## Notes", 1)[1] if "## Notes" in report else ""
    assert "problem size: its cost adds forces [N] and torques [N m] one to one for start" in notes
    size = next(x for x in doc["problems"] if x["name"] == "size")["result"]
    for c in size["candidates"]:  # per unit where the candidate mixes them, from its own limits
        mixes = "tendon" in c["limits"]
        assert ("total_outputs_by_unit" in c) == mixes
        if mixes:
            np.testing.assert_allclose([c["total_outputs_by_unit"]["N m"], c["total_outputs_by_unit"]["N"]],
                                       [c["limits"]["shoulder"] + c["limits"]["elbow"], c["limits"]["tendon"]])


def test_an_extra_actuator_that_adds_nothing_is_no_gain(tmp_path):
    """On a budget of 40 the tendon adds nothing over the motors re-split (the fair reference): the report said
    '**Small gain**: the extra actuator `tendon` adds only 0.0 %'."""
    study = yaml.safe_load(S5)
    study["optimize"] = [{**study["optimize"][0], "budget": 40}]
    doc, report = _run(tmp_path, study)
    p = doc["problems"][0]
    fair = p["result"]["value"] / p["reference"]["value"]
    assert abs(fair - 1) < 1e-3  # the case this test is about
    rec = report.split("## Recommendation", 1)[1].split("\n## ", 1)[0]
    assert "**No gain**: with the extra actuator `tendon`" in rec and "Small gain" not in rec


def test_pareto_points_give_shares_per_unit_like_their_figure(tmp_path):
    """A Pareto front of motors and a tendon without budget weights: the points read 'shoulder 11.4 %, elbow 9.1 %,
    tendon 79.5 %' (of N and N m added) while the split figure showed the per-unit 56 / 44 / 100."""
    study = yaml.safe_load(S5)
    study["optimize"] = [{"name": "front", "kind": "pareto", "start": "start", "budget": 220, "points": 3,
                          "objectives": [{"measure": "MFE", "index": "w_m", "representation": "polytope",
                                          "aggregate": "min"},
                                         {"measure": "MFE", "index": "w_v", "representation": "ellipsoid"}]}]
    doc, report = _run(tmp_path, study)
    act = doc["problems"][0]["front_designs"][0]
    r = dict(zip(act["names"], act["half_range"]))
    motors = r["shoulder"] + r["elbow"]
    shares = f"shoulder {100 * r['shoulder'] / motors:.1f} %, elbow {100 * r['elbow'] / motors:.1f} %, tendon 100.0 %"
    assert shares in report


def test_pareto_points_of_a_weighted_budget_give_shares_of_that_budget(tmp_path):
    """With budget_weights the optimum's shares were of the weighted budget while its Pareto points' were per unit
    (a cable 62.7 % of the newtons beside motors 81 % of the newton metres); they are of the budget now, as the
    optimum's, and a limit on a bound says its unit."""
    study = {**EXO, "optimize": [{"name": "front", "kind": "pareto", "start": "with_cable", "budget": 30,
                                  "budget_weights": WEIGHTS, "points": 3,
                                  "objectives": [OBJECTIVE, {"measure": "MFE", "index": "w_v",
                                                             "representation": "ellipsoid"}]}]}
    doc, report = _run(tmp_path, study)
    act = doc["problems"][0]["front_designs"][0]
    spent = {n: WEIGHTS.get(n, 1.0) * r for n, r in zip(act["names"], act["half_range"])}
    np.testing.assert_allclose(sum(spent.values()), 30.0, rtol=1e-6)
    shares = ", ".join(f"{n} {100 * v / 30.0:.1f} %" for n, v in spent.items())
    assert f"limits {shares}" in report
