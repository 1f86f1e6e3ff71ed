"""The recommendation's verdict in edge cases a tester met (studies written from the docs, run for real):

1. a nearly vanished actuator that is the only one of its joint is not advised away (a tool roll motor whose small
   limit is the roll body's gravity torque);
2. an objective that every design of the space scores 0 (a split robust to one failed tendon that no split has; two
   topologies both at 0) does not end in "build": a ratio 0 / 0 ranks nothing;
3. where the actuators cannot give the gravity torque with any limits (pull-only tendons routed so that the torque
   is outside the cone of their moment arms), the report does not say to raise the budget but to check the routing;
   with the record of :func:`manipulability.holding.unholdable_postures` it says so per posture.

The facts the texts are checked against come from outside the report: the arm's gravity torques, a separating
direction found by a search over the sphere (Farkas: ``y @ A[:, k] >= 0`` for every pull-only tendon and
``y @ G < 0`` puts G outside their cone, whatever the limits), NNLS, and a run with a much larger budget.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import nnls

from manipulability.actuation import Actuation
from manipulability.holding import cone_residuals, unheld_postures, unholdable_postures
from optimize.study.loader import load_study
from optimize.study.recommend import NEARLY_VANISHED_SHARE, recommendation
from optimize.study.report import render
from optimize.study.runner import run_study

DATA = Path(__file__).parent / "data"


def _run(tmp_path: Path, study: dict, name: str):
    """(run, results document, its Recommendation section) of a study written as YAML in ``tmp_path``."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, **study}, sort_keys=False))
    run = run_study(load_study(path))
    out = render(run, figures=False)
    doc = json.loads(out.files["results.json"])
    report = out.files["report.md"].decode()
    m = re.search(r"^## Recommendation\n(.*?)(?=^## |\Z)", report, re.S | re.M)
    assert m, "no Recommendation"
    return run, doc, m.group(1)


def _sphere(n: int = 200_000) -> np.ndarray:
    """``n`` directions spread evenly over the unit sphere in R^3 (a Fibonacci lattice), (n, 3)."""
    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5 ** 0.5) * i
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def _separated(A: np.ndarray, G: np.ndarray) -> bool:
    """Whether some direction y has ``y @ A[:, k] >= 0`` for every column (pull-only actuators) and ``y @ G_p < 0``
    at every posture: then no u >= 0, however large, gives A u = G_p (Farkas), at any of the postures."""
    Y = _sphere()
    return bool(np.any(np.all(Y @ A >= 0, axis=1) & np.all(Y @ G.T < 0, axis=1)))


# ----------------------------------------------------------------------------------------------------------------
# 1. the only actuator of a joint stays
# ----------------------------------------------------------------------------------------------------------------
ROLL = {
    "seed": 5,
    "arm": {"type": "urdf", "path": "arm4_roll.urdf", "tip_frame": "tool", "task": "position"},
    "actuators": [
        {"name": "yaw_motor", "joints": {"base_yaw": 1}, "limit": {"value": 8, "bounds": [0, 20]}},
        {"name": "shoulder_motor", "joints": {"shoulder": 1}, "limit": {"value": 14, "bounds": [0, 25]}},
        {"name": "elbow_motor", "joints": {"elbow": 1}, "limit": {"value": 8, "bounds": [0, 20]}},
        {"name": "roll_motor", "joints": {"tool_roll": 1}, "limit": {"value": 2, "bounds": [0, 5]}},
    ],
    "designs": [{"name": "conventional", "baseline": True}],
    "postures": {"type": "random", "count": 8,
                 "ranges": {"base_yaw": [-60, 60], "shoulder": [0, 80], "elbow": [30, 120], "tool_roll": [-90, 90]}},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "split", "start": "conventional", "budget": 32,
                  "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope"}}],
}


def test_a_nearly_vanished_actuator_that_alone_drives_a_joint_is_not_advised_away(tmp_path):
    """The tool roll does not move the tool point, so the force objective gives its motor only what holding the
    off-axis roll body needs: a limit below 2 % of the budget. It is the roll's only actuator, so leaving it out
    cannot work: the report must say it stays (and why it is small), not "consider a design without them"."""
    shutil.copy(DATA / "arm4_roll.urdf", tmp_path / "arm4_roll.urdf")
    run, doc, rec = _run(tmp_path, ROLL, "roll")
    opt = next(d for d in doc["designs"] if d["name"] == "optimum_split")
    roll = next(a for a in opt["actuators"] if a["name"] == "roll_motor")
    # the edge case: nearly vanished, yet the only actuator with a moment arm on tool_roll, which gravity loads
    assert 0 < roll["share"] < NEARLY_VANISHED_SHARE
    assert [a["name"] for a in opt["actuators"] if a["joints"].get("tool_roll", 0) != 0] == ["roll_motor"]
    rs = run.study
    G_roll = rs.arm.posture_data(rs.q).gravity[:, list(rs.arm.joint_names).index("tool_roll")]
    assert np.max(np.abs(G_roll)) > 0
    # holding the roll body needs |u_roll| >= |G_roll| at every sampled posture: the small limit is that, no less
    assert roll["upper"] >= np.max(np.abs(G_roll)) * (1 - 1e-6)

    assert "consider a design without" not in rec
    assert not any(line.startswith("- Nearly vanished") and "roll_motor" in line for line in rec.splitlines())
    line = next(line for line in rec.splitlines() if "roll_motor is the only actuator of joint tool_roll" in line)
    assert "so it stays" in line and "postures not sampled may need more" in line
    assert "holding the arm against gravity" in line
    assert f"±{roll['upper']:.4g} N m" in line


# ----------------------------------------------------------------------------------------------------------------
# 2. every design scores 0: no "build"
# ----------------------------------------------------------------------------------------------------------------
FINGER_ARM = {"type": "planar", "lengths": [0.045, 0.025, 0.020], "masses": [0.012, 0.006, 0.004], "gravity": 9.81,
              "joint_limits": {"joint1": [-90, 20], "joint2": [-110, 0], "joint3": [-80, 0]}}
FINGER_POSTURES = {"type": "list", "angles": [[-10, -20, -10], [-20, -40, -25], [-30, -50, -30], [-40, -60, -40],
                                              [-20, -70, -45], [-50, -30, -20]]}


def _tendon(name: str, joints: dict, upper: float) -> dict:
    return {"name": name, "unit": "N", "joints": joints, "limit": {"lower": 0, "upper": upper, "bounds": [0, 60]}}


def _finger(te_arm: float, fdp3: float, extensor3: float) -> list[dict]:
    return [_tendon("FDP", {"joint1": -0.010, "joint2": -0.007, "joint3": fdp3}, 60),
            _tendon("FDS", {"joint1": -0.009, "joint2": -0.006}, 50),
            _tendon("EDC", {"joint1": 0.008, "joint2": 0.003, "joint3": extensor3}, 25),
            _tendon("INT", {"joint1": -0.006, "joint2": 0.003, "joint3": extensor3}, 30),
            _tendon("TE", {"joint3": te_arm}, 15)]


FAILURES = {
    "seed": 1, "arm": FINGER_ARM, "actuators": _finger(0.003, -0.006, 0.0015),
    "designs": [{"name": "five_tendons", "baseline": True}], "postures": FINGER_POSTURES,
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "robust_split", "start": "five_tendons", "budget": 90,
                  "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope", "aggregate": "mean",
                                "failures": True}}],
}


def test_a_failure_objective_no_split_survives_does_not_say_build(tmp_path):
    """Five pull-only tendons, the worst single failure's mean exact force: with EDC snapped, the gravity torque is
    outside the cone of the other four at every posture (a separating direction), so every split scores 0 and the
    objective chooses nothing: the headline must not say "build" but that no split keeps a non-zero value after
    every single failure."""
    run, doc, rec = _run(tmp_path, FAILURES, "failures")
    rs = run.study
    G = rs.arm.posture_data(rs.q).gravity
    base = next(d for d in run.designs if d.name == "five_tendons").actuation
    names = list(base.names)
    others = [k for k, n in enumerate(names) if n != "EDC"]
    assert _separated(base.alignment[:, others], G)  # so no split holds the arm once EDC fails: w_m is 0 there
    assert doc["problems"][0]["result"]["value"] == pytest.approx(0, abs=1e-9)

    assert "build `optimum_robust_split`" not in rec
    assert not re.search(r"\bbuild `", rec)
    head = rec.strip().splitlines()[0]
    assert "after every single actuator failure" in head and "does not choose a design" in head
    assert "gets a value above 0" in head


def test_topologies_that_all_score_0_are_not_ranked(tmp_path):
    """Two topologies of badly routed tendons: neither can hold the finger with any limits (a separating direction
    for each), so both score 0; a ratio 0 / 0 ranks nothing, so no "build topology"."""
    study = {"seed": 1, "arm": FINGER_ARM, "actuators": _finger(0.003, -0.004, 0.002),
             "designs": [{"name": "five_tendons", "baseline": True},
                         {"name": "four_tendons", "actuators": ["FDP", "FDS", "EDC", "INT"],
                          "limits": {"FDP": {"lower": 0, "upper": 66}, "FDS": {"lower": 0, "upper": 52},
                                     "EDC": {"lower": 0, "upper": 30}, "INT": {"lower": 0, "upper": 32}}}],
             "postures": FINGER_POSTURES, "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
             "optimize": [{"name": "te_or_not", "kind": "topologies", "budget": 90,
                           "topologies": ["five_tendons", "four_tendons"],
                           "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope",
                                         "aggregate": "mean"}}]}
    run, doc, rec = _run(tmp_path, study, "topologies")
    G = run.study.arm.posture_data(run.study.q).gravity
    for name in ("five_tendons", "four_tendons"):
        assert _separated(next(d for d in run.designs if d.name == name).actuation.alignment, G), name
    assert set(doc["problems"][0]["result"]["values"].values()) == {0.0}

    assert "build topology" not in rec
    head = rec.strip().splitlines()[0]
    assert "no topology gets a value above 0" in head and "does not choose among them" in head
    assert "Raise the budget" not in rec and "routing" in rec


# ----------------------------------------------------------------------------------------------------------------
# 3. no limits can hold: check the routing, not the budget
# ----------------------------------------------------------------------------------------------------------------
BAD_ROUTING = {
    "seed": 1, "arm": FINGER_ARM, "actuators": _finger(0.003, -0.004, 0.002),
    "designs": [{"name": "five_tendons", "baseline": True}], "postures": FINGER_POSTURES,
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "best_split", "start": "five_tendons", "budget": 90,
                  "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope", "aggregate": "mean"}}],
}


def test_tendons_that_cannot_give_the_gravity_torque_are_not_told_to_raise_the_budget(tmp_path):
    """The tendons' moment arms do not reach the gravity torque at any posture (a separating direction), so no
    budget can hold the finger: the report must point at the routing, not say "Raise the budget". results.json
    records those postures (``cannot_hold_any_limits``); without that record the report judges from the moment
    arms alone, and still points at the routing first."""
    run, doc, rec = _run(tmp_path, BAD_ROUTING, "bad_routing")
    G = run.study.arm.posture_data(run.study.q).gravity
    act = next(d for d in run.designs if d.name == "optimum_best_split").actuation
    assert all(_separated(act.alignment, G[p:p + 1]) for p in range(len(G)))
    opt = next(d for d in doc["designs"] if d["name"] == "optimum_best_split")
    assert opt["cannot_hold"] == list(range(len(G))) == opt["cannot_hold_any_limits"]

    head = rec.strip().splitlines()[0]
    assert "no design of this problem holds the arm at every posture" in head
    assert "Raise the budget" not in head and "raise the budget" not in head
    assert f"No limits of these actuators can hold the arm at {len(G)} of those postures" in head
    assert "not a design to build" in head
    for d in doc["designs"]:
        d.pop("cannot_hold_any_limits", None)
    again = "\n".join(recommendation(doc))
    assert "Check the moment arms (the routing) before raising the budget" in again
    assert "Raise the budget" not in again


def test_with_the_record_of_unholdable_postures_the_report_says_no_limits_can_hold_them(tmp_path):
    """What the runner should record (``cannot_hold_any_limits``, from :func:`unholdable_postures`): with it the
    report says plainly, per posture, that no limits can hold the arm and to check the routing."""
    run, doc, _ = _run(tmp_path, BAD_ROUTING, "bad_routing")
    data = run.study.arm.posture_data(run.study.q)
    for d in doc["designs"]:
        if d.get("cannot_hold"):
            act = next(x for x in run.designs if x.name == d["name"]).actuation
            d["cannot_hold_any_limits"] = [int(i) for i in unholdable_postures(data, act)]
    rec = "\n".join(recommendation(doc))
    n = len(data.gravity)
    assert f"No limits of these actuators can hold the arm at {n} of those postures" in rec
    assert "no budget or bounds can" in rec and "check the moment arms (the routing)" in rec
    assert "Raise the budget" not in rec and "raise the budget" not in rec


def test_where_larger_limits_hold_the_arm_the_budget_advice_stays_and_is_true(tmp_path):
    """Two-sided motors on a 2-link arm with too small a budget cannot hold it anywhere (worst case 0): their moment
    arms reach every joint torque, so the advice to raise the budget stays, and a run with 50 times the budget
    holds every posture (the advice is true)."""
    study = {"seed": 2,
             "arm": {"type": "planar", "lengths": [0.4, 0.3], "masses": [2.0, 1.0], "gravity": 9.81},
             "actuators": [{"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": 0.3}},
                           {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": 0.3}}],
             "designs": [{"name": "motors", "baseline": True}],
             "postures": {"type": "list", "angles": [[0, 10], [20, 30], [-30, 40]]},
             "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
             "optimize": [{"name": "split", "start": "motors", "budget": 0.6,
                           "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope",
                                         "aggregate": "min"}}]}
    _, doc, rec = _run(tmp_path, study, "weak")
    opt = next(d for d in doc["designs"] if d["name"] == "optimum_split")
    assert opt.get("cannot_hold")
    head = rec.strip().splitlines()[0]
    assert "Raise the budget or the bounds" in head and "routing" not in head
    study["optimize"][0]["budget"] = 30.0
    study["actuators"] = [{**a, "limit": {"value": 15}} for a in study["actuators"]]
    _, doc, _ = _run(tmp_path, study, "strong")
    assert not next(d for d in doc["designs"] if d["name"] == "optimum_split").get("cannot_hold")


def test_unholdable_postures_against_independent_facts(tmp_path):
    """:func:`unholdable_postures` against NNLS and a separating direction: the finger's well-routed tendons give
    its gravity torque with some limits (NNLS reaches it exactly) even where their limits are too small to hold it;
    the badly routed ones give it with none (separated); two-sided motors always can."""
    path = tmp_path / "finger.yaml"
    path.write_text(yaml.safe_dump({"name": "finger", "seed": 1, "arm": FINGER_ARM,
                                    "actuators": _finger(0.003, -0.006, 0.0015),
                                    "designs": [{"name": "five_tendons", "baseline": True}],
                                    "postures": FINGER_POSTURES,
                                    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]}}))
    study = load_study(path)
    data = study.arm.posture_data(study.q)
    G = np.asarray(data.gravity)
    good = study.designs[0].actuation
    weak = good.with_limits((np.zeros(len(good.upper)), good.upper / 1e4))
    for g in G:  # u >= 0 with A u = G exists: NNLS finds it
        assert nnls(good.alignment, g)[1] <= 1e-9 * np.max(np.abs(g))
    assert unheld_postures(data, weak).size == len(G)  # too weak to hold ...
    assert unholdable_postures(data, weak).size == 0  # ... but some limits can
    bad_A = np.array([[-0.010, -0.009, 0.008, -0.006, 0.0], [-0.007, -0.006, 0.003, 0.003, 0.0],
                      [-0.004, 0.0, 0.002, 0.002, 0.003]])
    assert _separated(bad_A, G)
    bad = Actuation(bad_A, (np.zeros(5), np.full(5, 60.0)))
    assert list(unholdable_postures(data, bad)) == list(range(len(G)))
    motors = Actuation(np.eye(3), np.full(3, 1e-6))  # two-sided, far too weak: still some limits hold
    assert unholdable_postures(data, motors).size == 0
    # the residual is the torque missing at each posture: G itself for an actuator that cannot give any of it
    np.testing.assert_allclose(cone_residuals(G, np.zeros((3, 1)), [0.0], [1.0]), np.abs(G).sum(axis=1),
                               rtol=1e-9)



# ----------------------------------------------------------------------------------------------------------------
# 4. a bound of a one-sided box is on its half-range: say so beside the box
# ----------------------------------------------------------------------------------------------------------------
def test_a_pareto_points_bound_on_a_pull_only_muscle_is_said_as_a_half_range(tmp_path):
    """limit.bounds [50, 1000] bound a muscle's half-range: a pull-only brachialis held at 50 N is the box
    [0, 100] N. The Pareto text must not say "at its lower bound 50 N" beside a box of 100 N, but "(50 N
    half-range; upper limit 100 N)", with the upper limit of the point's design in results.json."""
    muscles = [("delt_ant", {"joint1": 0.05}, 800, 50), ("delt_post", {"joint1": -0.05}, 800, 50),
               ("brachialis", {"joint2": 0.03}, 1000, 50), ("triceps_lat", {"joint2": -0.025}, 1000, 50),
               ("biceps", {"joint1": 0.03, "joint2": 0.035}, 600, 0),
               ("triceps_long", {"joint1": -0.03, "joint2": -0.025}, 600, 0)]
    study = {"seed": 2, "arm": {"type": "planar", "lengths": [0.30, 0.35], "masses": [2.0, 1.6], "gravity": 9.81},
             "actuators": [{"name": n, "unit": "N", "joints": j,
                            "limit": {"lower": 0, "upper": u, "bounds": [lo, 1000]}} for n, j, u, lo in muscles],
             "designs": [{"name": "human", "baseline": True}],
             "postures": {"type": "grid", "axes": {"joint1": {"start": -60, "stop": 30, "num": 2},
                                                   "joint2": {"start": 30, "stop": 120, "num": 2}}},
             "evaluate": {"measures": ["MFE"], "representations": ["polytope"], "payload_mass": 2.0},
             "optimize": [{"name": "front", "kind": "pareto", "start": "human", "budget": 2400, "points": 3,
                           "objectives": [{"measure": "MFE", "index": "w_m", "representation": "polytope"},
                                          {"measure": "IME", "index": "w_m", "representation": "polytope",
                                           "payload_mass": 2.0}]}]}
    _, doc, rec = _run(tmp_path, study, "front")
    p = doc["problems"][0]
    held = [(k, b) for k, point in enumerate(p["result"]["points"]) for b in point.get("at_bounds") or []
            if b["variable"] == "limit" and b["side"] == "lower" and b["bound"] > 0]
    assert held, "the front should hold a mono-articular muscle at its lower bound 50 N"
    k, b = held[0]
    act = p["front_designs"][k]
    j = act["names"].index(b["actuator"])
    assert b["bound"] == 50 and act["lower"][j] == 0
    assert act["upper"][j] == pytest.approx(2 * 50)  # the box the bound gives: [0, 2 x half-range]
    assert f"{b['actuator']} limit at its lower bound (50 N half-range; upper limit 100 N)" in rec
    assert "at its lower bound 50 N" not in rec
    # the report's table of the front's points says it the same way
    out = render(run_study(load_study(tmp_path / "front.yaml")), figures=False).files["report.md"].decode()
    table = [line for line in out.splitlines() if line.startswith("| ") and "half-range" in line]
    assert any(f"{b['actuator']} limit at its lower bound (50 N half-range; upper limit 100 N)" in line
               for line in table)
    assert not any("at its lower bound 50 N" in line for line in out.splitlines() if line.startswith("| "))


def test_a_sized_actuator_that_alone_drives_a_joint_is_not_called_nearly_not_needed(tmp_path):
    """The same arm sized for a tool force: the roll motor needs only what holding the roll body takes, below 2 % of
    the total, and a candidate without it would be refused (no actuator on tool_roll): the report says it is needed,
    not "size the candidate without it"."""
    shutil.copy(DATA / "arm4_roll.urdf", tmp_path / "arm4_roll.urdf")
    study = {**ROLL, "optimize": [{"name": "size", "kind": "sizing", "candidates": ["conventional"],
                                   "requirements": {"task_sets": [{"name": "push", "measure": "MFE",
                                                                   "box": [5, 5, 5]}]}}]}
    _, doc, rec = _run(tmp_path, study, "roll_sizing")
    cand = doc["problems"][0]["result"]["candidates"][0]
    total = sum(cand["limits"].values())
    assert 0 < cand["limits"]["roll_motor"] < NEARLY_VANISHED_SHARE * total  # the edge case
    assert not any(line.startswith("- Nearly not needed") and "roll_motor" in line for line in rec.splitlines())
    assert "roll_motor is the only actuator of joint tool_roll" in rec


def test_a_sizing_that_saves_little_over_a_candidate_with_fewer_actuators_says_so(tmp_path):
    """A leg sized with and without a gastrocnemius cable: the cable saves 0.6 % of the cost, and the report said
    only "build with_gastroc", as if the extra actuator were worth it. The saving is now said with the simpler
    candidate, computed here from results.json's costs."""
    study = {
        "arm": {"type": "planar", "lengths": [0.42, 0.40, 0.15], "masses": [6.0, 3.0, 1.0], "gravity": 9.81},
        "actuators": [{"name": "hip", "joints": {"joint1": 1}, "limit": {"value": 80, "bounds": [0, 400]}},
                      {"name": "knee", "joints": {"joint2": 1}, "limit": {"value": 60, "bounds": [0, 400]}},
                      {"name": "ankle", "joints": {"joint3": 1}, "limit": {"value": 40, "bounds": [0, 400]}},
                      {"name": "gastroc", "unit": "N", "joints": {"joint2": -0.04, "joint3": -0.05},
                       "limit": {"lower": 0, "upper": 1500, "bounds": [0, 2000]}}],
        "designs": [{"name": "mono", "actuators": ["hip", "knee", "ankle"], "baseline": True},
                    {"name": "with_gastroc"}],
        "postures": {"type": "list", "angles": [[-100, 40, -80], [-110, 60, -70], [-90, 20, -90]]},
        "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
        "optimize": [{"name": "pushoff", "kind": "sizing", "candidates": ["mono", "with_gastroc"],
                      "cost": {"hip": 1, "knee": 1, "ankle": 1, "gastroc": 0.02},
                      "requirements": {"task_sets": [{"name": "push", "measure": "MFE", "box": [60, 150]}]}}]}
    _, doc, rec = _run(tmp_path, study, "leg")
    res = doc["problems"][0]["result"]
    cost = {c["name"]: c["cost"] for c in res["candidates"]}
    assert res["ranking"][0] == "with_gastroc" and 1 < cost["mono"] / cost["with_gastroc"] < 1.05
    head = rec.strip().splitlines()[0]
    assert "build `with_gastroc`" in head and "a small saving" in head
    assert f"{100 * (1 - cost['with_gastroc'] / cost['mono']):.3g} % less than `mono`" in head


def test_a_budget_that_adds_newtons_to_newton_metres_is_said_beside_the_recommendation(tmp_path):
    """A designer's leg with a cable [N] beside motors [N m] in one budget: the only caveat was a note at the end of
    the report. It is now said with the optimum's limits, unless budget_weights make the total mean something."""
    study = {"arm": {"type": "planar", "lengths": [0.4, 0.3], "masses": [2.0, 1.0], "gravity": 9.81},
             "actuators": [{"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": 20, "bounds": [0, 60]}},
                           {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": 10, "bounds": [0, 60]}},
                           {"name": "cable", "unit": "N", "joints": {"joint1": 0.03, "joint2": 0.03},
                            "limit": {"lower": 0, "upper": 200, "bounds": [0, 300]}}],
             "postures": {"type": "list", "angles": [[0, 40], [30, 90]]},
             "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
             "optimize": [{"name": "split", "budget": 130,
                           "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope"}}]}
    _, _, rec = _run(tmp_path, study, "mixed")
    assert "Its budget adds forces [N] and torques [N m] one to one" in rec
    weighted = {**study, "optimize": [{**study["optimize"][0], "budget": 40, "budget_weights": {"cable": 0.03}}]}
    _, _, rec_w = _run(tmp_path, weighted, "mixed_w")
    assert "one to one" not in rec_w
