"""Sizing studies (``kind: sizing``) through the real ``actdesign`` command: the paper's arm sized for a tip-force
box (conventional against case 1) and a three-link arm under gravity sized for a pick-and-place trajectory (mono-,
bi- and tri-articular candidates). The report's totals and ratio are recomputed here from results.json with
:func:`optimize.sizing.size_actuators` on the postures and vertices it records (not hard-coded); the figures are
written and not empty. Bad input of sizing problems is covered by the corpus (tests/bad_inputs/cases.yaml, sizing_*);
here, a few schema branches."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
import yaml
from cli_support import ACTDESIGN, CONFIGS, cli_env

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from optimize.cli import main
from optimize.sizing import TaskSetRequirement, TrajectoryRequirement, size_actuators
from optimize.sizing.trajectory import minimum_jerk
from optimize.study.errors import StudyError
from optimize.study.loader import validate_study


def _run(config: str, out, *, process: bool = False) -> tuple[dict, str]:
    """``actdesign run --reduced`` of a config: through a real process, or (``process=False``) the command's
    ``main`` in this process (the same code without the 5 s start-up of a child)."""
    argv = ["run", str(CONFIGS / config), "--out", str(out), "--reduced", "--quiet"]
    if process:
        proc = subprocess.run(ACTDESIGN + argv, env=cli_env(), capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
    else:
        assert main(argv) == 0
    doc = json.loads((out / "results.json").read_text())
    for stem in doc["study"]["definition"]["figures"]:
        png = out / "figures" / f"{stem['name']}.png"
        assert png.is_file() and png.stat().st_size > 5000, png
    return doc, (out / "report.md").read_text()


def _sizing(doc: dict) -> dict:
    return next(p for p in doc["problems"] if p["kind"] == "sizing")["result"]


def _recommendation(report: str) -> str:
    return report.split("## Recommendation", 1)[1].split("\n## ", 1)[0]


def test_paper_arm_sized_for_a_force_box_states_both_totals_and_their_ratio(tmp_path):
    doc, report = _run("paper_sizing_force_box.yaml", tmp_path / "paper", process=True)
    res = _sizing(doc)
    req = res["requirements"][0]
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    requirement = TaskSetRequirement("MFE", np.deg2rad(req["q_deg"]), np.array(req["vertices"]))
    assert sorted(map(tuple, req["vertices"])) == [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
    alignments = {"conventional": np.eye(2), "case1": np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])}
    totals = {}
    for name, A in alignments.items():
        own = size_actuators(arm, Actuation(A, np.ones(A.shape[1])), [requirement])
        totals[name] = float(np.sum(own.limits))
        assert own.certificate.kind == "global"
        np.testing.assert_allclose(res["total_outputs"][name], totals[name], rtol=1e-6)
    ratio = totals["conventional"] / totals["case1"]
    assert ratio > 1.2  # the bi-articular topology is cheaper for a force box over the sweep
    rec = _recommendation(report)
    assert "build `case1`" in rec
    assert f"total output {totals['case1']:.4g} N m" in rec
    assert f"total output {totals['conventional']:.4g} N m" in rec
    assert f"conventional / case1 = {ratio:.4g}" in rec
    assert "1 % more of `tip_force_box` costs" in rec and "Binding requirements" in rec


def test_three_link_arm_sized_for_pick_and_place_ranks_the_topologies(tmp_path):
    doc, report = _run("three_link_pick_and_place_sizing.yaml", tmp_path / "pick")
    res = _sizing(doc)
    spec = yaml.safe_load((CONFIGS / "three_link_pick_and_place_sizing.yaml").read_text())
    t = spec["optimize"][0]["requirements"]["trajectories"][0]
    arm = PlanarArm([0.5, 0.4, 0.3], [2.0, 1.5, 0.8], gravity=9.81)
    traj = minimum_jerk(np.array(t["waypoints"]), np.array(t["durations"]), samples=t["samples"], arm=arm,
                        task_space=True)
    requirement = TrajectoryRequirement.from_trajectory(traj, payload_mass=t["payload_mass"],
                                                        rms_ratio=t["rms_ratio"], speed=True)
    own = size_actuators(arm, Actuation(np.eye(3), np.ones(3)), [requirement], speed_cost=np.full(3, 0.1))
    np.testing.assert_allclose(res["costs"]["conventional"], own.cost, rtol=1e-6)
    assert res["ranking"][-1] == "conventional" and res["costs"][res["best"]] < own.cost
    rec = _recommendation(report)
    assert f"build `{res['best']}`" in rec
    assert f"`conventional` costs **{own.cost / res['costs'][res['best']]:.3g}×**" in rec
    assert "RMS" in rec and "t = " in rec and "rad/s" in rec


@pytest.mark.parametrize("change, key, words", [
    ({"kind": "sizing"}, "optimize[0].requirements", "needs requirements"),
    ({"kind": "sizing", "candidates": ["nope"], "requirements": {"task_sets": [{"measure": "MFE", "box": [1, 1],
                                                                                "ball": {"radius": 1}}]}},
     "optimize[0].requirements.task_sets[0].box", "exactly one of box, vertices or ball"),
    ({"kind": "sizing", "candidates": ["conventional"], "budget": 2,
      "requirements": {"trajectories": [{"waypoints": [[0, 0], [10, 10]], "durations": [1, 2]}]}},
     "optimize[0].requirements.trajectories[0].durations", "expected 1 durations"),
    ({"kind": "optimize", "objective": {"measure": "MFE", "index": "w_m"}, "cost": {"shoulder": 2}},
     "optimize[0].cost", "only used by problems of kind sizing"),
])
def test_sizing_schema_refuses_with_the_key(change, key, words):
    data = {"arm": {"type": "planar", "lengths": [1, 1], "masses": [1, 0.5]},
            "actuators": [{"name": "shoulder", "joints": {"joint1": 1}, "limit": 1},
                          {"name": "elbow", "joints": {"joint2": 1}, "limit": 1}],
            "designs": [{"name": "conventional"}], "postures": {"type": "list", "angles": [[30, 60]]},
            "evaluate": {"measures": ["MFE"]}, "optimize": [{"name": "p", **change}]}
    with pytest.raises(StudyError) as e:
        validate_study(data)
    assert any(k == key and words in m for k, m in e.value.problems), e.value.problems


def test_a_trajectory_figure_draws_the_named_trajectory_and_check_refuses_an_unknown_one(tmp_path, capsys):
    study = yaml.safe_load((CONFIGS / "three_link_pick_and_place_sizing.yaml").read_text())
    problem = study["optimize"][0]
    second = dict(problem["requirements"]["trajectories"][0], name="return_leg", durations=[0.8, 0.8])
    problem["requirements"]["trajectories"].append(second)
    study["figures"] = [{"kind": "torques", "name": "return_torques", "trajectory": "return_leg"}]

    def check(doc) -> tuple[int, str]:
        """``actdesign check`` in this process (the console script's own exit path is tested in test_cli)."""
        path = tmp_path / "study.yaml"
        path.write_text(yaml.safe_dump(doc))
        rc = main(["check", str(path)])
        return rc, capsys.readouterr().err

    assert check(study)[0] == 0
    study["figures"][0]["trajectory"] = "lunch_break"
    rc, err = check(study)
    assert rc == 2
    assert "figures[0].trajectory" in err and "return_leg" in err and "lunch_break" in err
    study["figures"][0] = {"kind": "binding", "trajectory": "return_leg"}
    rc, err = check(study)
    assert rc == 2 and "figures[0].trajectory" in err


MUSCLE_STUDY = """
name: muscle_sizing
arm: {type: planar, lengths: [0.3, 0.25], masses: [2.0, 1.5], gravity: 9.81}
actuators:
  - {name: flexor, line: {origin: {body: 0, point: [-0.05, 0.06]}, insertion: {body: 1, point: [0.12, 0.02]}},
     limit: {lower: 0, upper: 1000}}
  - {name: extensor, line: {origin: {body: 0, point: [0.04, -0.07]}, insertion: {body: 1, point: [0.12, -0.02]}},
     limit: {lower: 0, upper: 1000}}
  - {name: brachialis, line: {origin: {body: 1, point: [0.15, 0.03]}, insertion: {body: 2, point: [0.04, 0.015]}},
     limit: {lower: 0, upper: 1000}}
  - {name: triceps, line: {origin: {body: 1, point: [0.22, -0.03]}, insertion: {body: 2, point: [-0.03, -0.01]}},
     limit: {lower: 0, upper: 1000}}
  - {name: biceps, via_points: [{body: 0, point: [-0.04, 0.05]}, {body: 1, point: [0.28, 0.03]},
                                {body: 2, point: [0.05, 0.02]}], limit: {lower: 0, upper: 1000}}
designs:
  - {name: mono, actuators: [flexor, extensor, brachialis, triceps]}
  - {name: with_biceps}
postures: {type: grid, axes: {joint1: {start: 10, stop: 80, num: 3}, joint2: {start: 30, stop: 110, num: 3}}}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: size
    kind: sizing
    candidates: [mono, with_biceps]
    requirements:
      task_sets: [{name: push, measure: MFE, box: [10, 10], payload_mass: 1.0}]
      trajectories:
        - {name: carry, space: task, waypoints: [[0.45, 0.1], [0.2, 0.4]], durations: [0.8], samples: 12,
           payload_mass: 1.0, speed: true}
figures:
  - {kind: torques, name: forces}
  - {kind: torque_speed, name: torque_speed}
"""


def test_muscles_are_sized_in_newtons_against_the_api(tmp_path):
    from manipulability.moment_arms import ViaPointActuators
    from optimize.cli import load_study, run_study
    from optimize.study.report import render

    path = tmp_path / "muscles.yaml"
    path.write_text(MUSCLE_STUDY)
    run = run_study(load_study(path))
    out = render(run)
    res = next(o for o in run.outcomes if o.kind == "sizing").sizing
    # the same muscles through the API (their paths from the YAML), the push alone: the trajectory only adds
    doc = yaml.safe_load(MUSCLE_STUDY)
    paths = [[(a["line"]["origin"]["body"], a["line"]["origin"]["point"]),
              (a["line"]["insertion"]["body"], a["line"]["insertion"]["point"])] if "line" in a else
             [(p["body"], p["point"]) for p in a["via_points"]] for a in doc["actuators"]]
    arm = PlanarArm([0.3, 0.25], [2.0, 1.5], gravity=9.81)
    q = np.deg2rad(np.array(np.meshgrid([10, 45, 80], [30, 70, 110], indexing="ij")).reshape(2, -1).T)
    push = TaskSetRequirement("MFE", q, np.array([[10, 10], [10, -10], [-10, 10], [-10, -10.0]]), payload_mass=1.0)
    for name, k in (("mono", 4), ("with_biceps", 5)):
        start = ViaPointActuators(paths[:k]).actuation(arm, (np.zeros(k), np.ones(k)))
        alone = size_actuators(arm, start, [push])
        assert res.results[name].cost >= alone.cost * (1 - 1e-7)
        assert res.results[name].actuation.posture_dependent
    # muscle forces are in N and their speeds in m/s, not joint torques (N m) and rad/s
    report = out.files["report.md"].decode()
    rec = _recommendation(report)
    assert " N at ±" in rec and "m/s" in rec
    assert "N m at" not in rec and "rad/s" not in report
    assert all(out.files[f"figures/{f}.png"] for f in ("forces", "torque_speed"))
    # a designer read the tip waypoints as a straight reach: the report says the path is straight in joint angles
    prices = next(line for line in report.splitlines() if line.startswith("- Prices"))
    push, carry_price = (part for part in prices.split("; ") if "`push`" in part or "`carry`" in part)
    assert "per N of its largest required vertex" in push  # what each price scales: the trajectory's not its weight
    assert "per N m of its largest joint torque beyond the arm's own weight" in carry_price
    carry = next(line for line in report.splitlines() if line.startswith("- `carry`"))
    assert "2 tip waypoints" in carry and "minimum-jerk in joint angles" in carry and "curved" in carry


BOUNDED_STUDY = """
name: bounded_sizing
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 10}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 5, bounds: [4, 6]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {lower: -1, upper: 2, bounds: [1, 1.5]}}
postures: {type: list, angles: [[30, 40], [30, 90], [60, 120], [0, 150]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: size
    kind: sizing
    candidates: [base]
    requirements:
      task_sets: [{name: push, measure: MFE, box: [2, 3]}]
"""


def _bounded_reference(q_deg, vertices, lower_shape, upper_shape, bounds) -> tuple[float, np.ndarray]:
    """The cheapest peak limits L (sum) for which every (posture, vertex) torque J^T f + G(q) of the paper's arm
    under gravity is A u with ``lower_shape * L <= u <= upper_shape * L`` and ``bounds`` on L: one dense linprog
    over L and every sample's actuator forces, written from the definitions (no actdesign code)."""
    from scipy.optimize import linprog

    l1 = l2 = 1.0
    m1, m2, g = 1.0, 0.5, 9.81
    A = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    m = 3
    samples = []
    for t1, t2 in np.deg2rad(q_deg):
        J = np.array([[-l1 * np.sin(t1) - l2 * np.sin(t1 + t2), -l2 * np.sin(t1 + t2)],
                      [l1 * np.cos(t1) + l2 * np.cos(t1 + t2), l2 * np.cos(t1 + t2)]])
        # gravity torques of uniform thin rods (y up): what the actuators must add to hold the arm
        g2 = m2 * g * l2 / 2 * np.cos(t1 + t2)
        G = np.array([(m1 * l1 / 2 + m2 * l1) * g * np.cos(t1) + g2, g2])
        samples += [J.T @ f + G for f in vertices]
    S = len(samples)
    cols = m + S * m
    A_eq = np.zeros((2 * S, cols))
    b_eq = np.zeros(2 * S)
    A_ub = np.zeros((2 * S * m, cols))
    for s, tau in enumerate(samples):
        A_eq[2 * s:2 * s + 2, m + s * m:m + (s + 1) * m] = A
        b_eq[2 * s:2 * s + 2] = tau
        for i in range(m):
            row = 2 * (s * m + i)
            A_ub[row, m + s * m + i], A_ub[row, i] = 1.0, -upper_shape[i]      # u <= beta L
            A_ub[row + 1, m + s * m + i], A_ub[row + 1, i] = -1.0, lower_shape[i]  # -u <= -alpha L
    c = np.zeros(cols)
    c[:m] = 1.0
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(len(A_ub)), A_eq=A_eq, b_eq=b_eq,
                  bounds=list(bounds) + [(None, None)] * (S * m), method="highs")
    assert res.status == 0, res.message
    return float(res.fun), res.x[:m]


@pytest.mark.parametrize("where", ["actuator", "problem"])
def test_sizing_keeps_the_actuators_limit_bounds_scaled_to_the_peak(tmp_path, where):
    """actuators[].limit.bounds (of the half-range) bound a sizing problem's limits (they were ignored): the
    biarticular box [-1, 2] has peak 2 and half-range 1.5, so its half-range bounds [1, 1.5] are peaks [4/3, 2]; the
    optimum equals an independent LP with those bounds, and the report says which limits rest on a bound. The same
    bounds given as the problem's limit_bounds mean the same (they bounded the peak there)."""
    from optimize.cli import load_study, run_study
    from optimize.study.report import render

    study = yaml.safe_load(BOUNDED_STUDY)
    if where == "problem":
        study["optimize"][0]["limit_bounds"] = {"biarticular": study["actuators"][2]["limit"].pop("bounds")}
    path = tmp_path / "bounded.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    run = run_study(load_study(path))
    out = render(run)
    doc = json.loads(out.files["results.json"])
    cand = _sizing(doc)["candidates"][0]
    vertices = np.array([[2.0, 3.0], [2.0, -3.0], [-2.0, 3.0], [-2.0, -3.0]])
    q_deg = np.array([[30, 40], [30, 90], [60, 120], [0, 150]], dtype=float)
    shape_lo, shape_hi = np.array([-1.0, -1.0, -0.5]), np.array([1.0, 1.0, 1.0])
    bounds = [(0.0, None), (4.0, 6.0), (4 / 3, 2.0)]
    cost, L = _bounded_reference(q_deg, vertices, shape_lo, shape_hi, bounds)
    free_cost, _ = _bounded_reference(q_deg, vertices, shape_lo, shape_hi, [(0.0, None)] * 3)
    assert free_cost < cost * (1 - 1e-3)  # the bounds change the answer: this study tests them
    np.testing.assert_allclose(cand["cost"], cost, rtol=1e-7)
    limits = np.array([cand["limits"][a] for a in ("shoulder", "elbow", "biarticular")])
    assert np.all(limits >= [0, 4 - 1e-9, 4 / 3 - 1e-9]) and np.all(limits <= [np.inf, 6 + 1e-9, 2 + 1e-9])
    on_bound = {b["actuator"]: (b["side"], b["bound"]) for b in cand.get("at_bounds", [])}
    for a, v, (lo, hi) in zip(("shoulder", "elbow", "biarticular"), limits, bounds):
        at = "upper" if hi is not None and v >= hi * (1 - 1e-7) else ("lower" if lo > 0 and v <= lo * (1 + 1e-7)
                                                                       else None)
        assert (on_bound[a][0] if a in on_bound else None) == at, (a, v, lo, hi)
    assert on_bound  # at least one bound holds here, and the recommendation names it
    rec = _recommendation(out.files["report.md"].decode())
    a, (side, bound) = next(iter(on_bound.items()))
    assert f"{a} at its {side} bound {bound:.4g} N m" in rec


def test_a_nearly_unneeded_actuator_points_to_the_candidate_that_leaves_it_out(tmp_path):
    """The recommendation told the user to size a candidate without the nearly unneeded actuator and compare, when
    that candidate was already sized beside it; it now names it and the extra cost, recomputed here by the API."""
    from optimize.cli import load_study, run_study
    from optimize.study.report import render

    study = {"name": "elbow_share", "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
             "actuators": [{"name": "shoulder", "joints": {"joint1": 1}, "limit": 1},
                           {"name": "elbow", "joints": {"joint2": 1}, "limit": 1},
                           {"name": "biarticular", "joints": {"joint1": 1, "joint2": 1}, "limit": 1}],
             "designs": [{"name": "case1"}, {"name": "no_elbow", "actuators": ["shoulder", "biarticular"]}],
             "postures": {"type": "sweep", "fixed": {"joint1": 60},
                          "sweep": {"joint": "joint2", "start": 20, "stop": 160, "num": 8}},
             "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
             "optimize": [{"name": "size", "kind": "sizing", "candidates": ["case1", "no_elbow"],
                           "requirements": {"task_sets": [{"name": "push", "measure": "MFE", "box": [1, 0.5]}]}}]}
    path = tmp_path / "elbow_share.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    report = render(run_study(load_study(path))).files["report.md"].decode()
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    q = np.deg2rad(np.column_stack([np.full(8, 60.0), np.linspace(20, 160, 8)]))
    push = TaskSetRequirement("MFE", q, np.array([[1, 0.5], [1, -0.5], [-1, 0.5], [-1, -0.5]]))
    three = size_actuators(arm, Actuation(np.array([[1.0, 0, 1], [0, 1, 1]]), np.ones(3)), [push])
    two = size_actuators(arm, Actuation(np.array([[1.0, 1], [0, 1]]), np.ones(2)), [push])
    share = three.limits[1] / three.limits.sum()
    assert 1e-3 < share < 0.02 and two.cost > three.cost  # the case this test is about
    rec = _recommendation(report)
    assert f"Nearly not needed: elbow ({100 * share:.1f} % of the total output); `no_elbow`, which leaves it " \
           f"out, costs {100 * (two.cost / three.cost - 1):.2g} % more" in rec
    assert "size the candidate without it" not in rec
    assert "build `no_elbow` instead where elbow itself (drive, routing, mass) would cost more than that" in rec


def test_a_candidate_whose_bounds_cannot_meet_the_requirements_together_is_ranked_out_not_the_problem(tmp_path):
    """The shoulder's bounds (half-range 1 to 30 of the box [-40, 20]) leave the conventional arm no limits that
    meet the peak and the RMS rating of the pick-and-place at once: the convex program is infeasible, and that
    failed the whole problem ('Clarabel did not solve the sizing problem: PrimalInfeasible') though the two other
    candidates can. It is now that candidate's 'cannot meet', and the others are ranked."""
    from optimize.cli import load_study, run_study
    from optimize.study.report import render

    study = yaml.safe_load((CONFIGS / "three_link_pick_and_place_sizing.yaml").read_text())
    study["actuators"][0]["limit"] = {"lower": -40, "upper": 20, "bounds": [1, 30]}
    study["actuators"][5]["limit"] = {"value": 10, "bounds": [8, 20]}
    path = tmp_path / "bounded_pick.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    run = run_study(load_study(path))
    outcome = next(o for o in run.outcomes if o.kind == "sizing")
    assert not outcome.failed, outcome.error
    res = outcome.sizing
    assert "conventional" in res.infeasible and "infeasible" in res.infeasible["conventional"]
    assert res.ranking and set(res.ranking) <= {"mono_bi", "mono_bi_tri"}
    for name in res.ranking:  # the box [-40, 20] has peak 40 and half-range 30: bounds [1, 30] are peaks [4/3, 40]
        assert 4 / 3 * (1 - 1e-9) <= res.results[name].limits[0] <= 40 * (1 + 1e-9)
    rec = _recommendation(render(run).files["report.md"].decode())
    assert "`conventional` cannot meet the requirements" in rec


def test_a_requirement_that_does_not_bind_gets_no_price(tmp_path):
    """A box inside another at the same postures never binds: its dual is the solver's rounding of 0, and the
    report priced it ('1 % more of `payload` costs 4.458e-11')."""
    from optimize.cli import load_study, run_study
    from optimize.study.report import render

    study = yaml.safe_load((CONFIGS / "paper_sizing_force_box.yaml").read_text())
    sets = study["optimize"][0]["requirements"]["task_sets"]
    sets.append({"name": "inner_box", "measure": "MFE", "box": [0.5, 0.5]})
    study["figures"] = []
    path = tmp_path / "two_boxes.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    run = run_study(load_study(path))
    res = next(o for o in run.outcomes if o.kind == "sizing").sizing.results["case1"]
    price = res.prices.get("inner_box")
    assert price is None or abs(price.per_scale) < 1e-6 * res.cost  # the independent fact: it cannot bind
    rec = _recommendation(render(run).files["report.md"].decode())
    assert "1 % more of `tip_force_box` costs" in rec and "of `inner_box` costs" not in rec


@pytest.mark.parametrize("directions", [6, 16])
@pytest.mark.parametrize("fit", ["inner", "outer"])
def test_a_ball_requirement_says_what_it_guarantees_in_every_direction(tmp_path, directions, fit):
    """A ball is met as its inscribed polygon by default (the issue's regular inner approximation): the design gives
    r cos(pi / n) in every direction, 17.32 N of a 20 N ball of 6 directions, and the report says so (it said 'MFE
    set of 6 vertices'). ``fit: outer`` meets a polygon around the ball: at least 20 N in every direction. Both
    checked at every posture by the zonotope's support function, f = J^-T A tau, over 3,600 directions."""
    from optimize.cli import load_study, run_study
    from optimize.study.report import render

    study = yaml.safe_load((CONFIGS / "paper_sizing_force_box.yaml").read_text())
    ball = {"radius": 20, "directions": directions} | ({"fit": "outer"} if fit == "outer" else {})
    study["optimize"][0]["requirements"]["task_sets"] = [{"name": "ball20", "measure": "MFE", "ball": ball}]
    study["figures"] = []
    path = tmp_path / "ball.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    run = run_study(load_study(path))
    outcome = next(o for o in run.outcomes if o.kind == "sizing")
    guaranteed = 20.0 if fit == "outer" else 20 * np.cos(np.pi / directions)
    angles = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    for res in outcome.sizing.results.values():
        act, arm = res.actuation, res.problem.arm
        lo, hi = act.lower, act.upper
        worst = np.inf
        for q in res.problem.requirements[0].postures:
            G = np.linalg.solve(arm.jacobian(q).T, act.alignment)  # the force of a unit actuator torque
            proj = d @ G
            worst = min(worst, np.where(proj > 0, proj * hi, proj * lo).sum(axis=1).min())
        assert worst >= guaranteed * (1 - 1e-6)
        if fit == "inner":  # a cost-optimal design meets no more than it must: some direction falls short of 20 N
            assert worst < 20 * (1 - 1e-3)
    out = render(run)
    req = _sizing(json.loads(out.files["results.json"]))["requirements"][0]
    np.testing.assert_allclose([req["ball_radius"], req["guaranteed_radius"]], [20, guaranteed], rtol=1e-10)
    rec = _recommendation(out.files["report.md"].decode())
    if fit == "outer":
        corner = 20 / np.cos(np.pi / directions)
        np.testing.assert_allclose(req["corner_radius"], corner, rtol=1e-10)
        # no gravity: the cost is linear in the ball's radius, so one more N of it costs cost / 20 (it was priced per
        # N of the corners, 1 / cos(pi / n) too little)
        for c in _sizing(json.loads(out.files["results.json"]))["candidates"]:
            np.testing.assert_allclose(c["prices"]["ball20"]["per_unit"], c["cost"] / 20, rtol=1e-6)
        assert f"MFE ball of radius 20 N, met as a set of {directions} vertices around it, so at least 20 N in " \
               f"every direction (its corners ask up to {corner:.4g} N" in rec
    else:
        assert "corner_radius" not in req and "ball_fit" not in req
        assert f"MFE ball of radius 20 N as its inscribed set of {directions} vertices, which guarantees " \
               f"{guaranteed:.4g} N in every direction" in rec
