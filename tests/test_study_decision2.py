"""What a study's report tells a designer, two faults a designer met (scratch studies of designer 12):

1. A sizing problem whose limits all sit on their lower bounds, the requirement met with margin everywhere: the
   report listed 20 "binding requirements" (every dual was the interior-point solver's residue, and the old rule
   kept any dual above a millionth of the largest). Now nothing binds there: results.json's binding list is empty
   and the report says the bounds set every limit. The facts are checked independently: the limits equal the
   bounds of the study file, and an LP of our own (scipy) finds every required vertex inside the exact force set
   with margin at every posture. A requirement held by its fixed part alone (a hold of the arm's own weight, no
   demand, price 0) still binds where its constraint is tight.
2. A ``topologies`` problem whose best topology beats the one with fewer actuators by a few per cent only: the
   report said "build topology `full`" without the "Small gain" caveat that an ``optimize`` problem gets against
   its fair reference. Now one rule for both (gain at least ``NO_GAIN`` and below ``SMALL_GAIN``), in the headline
   and as a bullet; the values are checked with the exact force polytope and a grid search of the conventional
   split.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import linprog

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from manipulability.polytopes import capability_polytope
from optimize.cli import main
from optimize.sizing import TrajectoryRequirement, size_actuators
from optimize.study.recommend import NO_GAIN, SMALL_GAIN


def _run(tmp_path: Path, text: str, name: str) -> tuple[dict, str]:
    """``actdesign run`` of the study ``text`` (the command's ``main`` in this process): results.json and the
    report's Recommendation section."""
    study = tmp_path / f"{name}.yaml"
    study.write_text(text)
    out = tmp_path / f"out-{name}"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 0
    report = (out / "report.md").read_text()
    return json.loads((out / "results.json").read_text()), report.split("## Recommendation", 1)[1].split("\n## ")[0]


# ----------------------------------------------------------------------------------------------------------------
# 1. nothing binds where every limit sits on its lower bound with margin
# ----------------------------------------------------------------------------------------------------------------
SLACK = """\
name: slack_sizing
arm: {type: planar, lengths: [0.5, 0.4], masses: [2.0, 1.0], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 40, bounds: [40, 80]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 30, bounds: [30, 80]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 20, bounds: [20, 80]}}
designs:
  - {name: today, baseline: true}
postures:
  type: grid
  axes:
    joint1: {start: 0, stop: 60, num: 3}
    joint2: {start: 30, stop: 120, num: 3}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: push
    kind: sizing
    candidates: [today]
    requirements:
      task_sets:
        - {name: push_any, measure: MFE, ball: {radius: 5, directions: 16}}
"""


def _margin(J: np.ndarray, G: np.ndarray, A: np.ndarray, L: np.ndarray, v: np.ndarray) -> float:
    """The largest t with :math:`A u = G + J^T (t v)`, :math:`|u| \\le L` (scipy's HiGHS): how far the tip force
    ``v`` can be scaled within the exact force set."""
    m = A.shape[1]
    res = linprog(np.r_[-1.0, np.zeros(m)], A_eq=np.hstack([-(J.T @ v)[:, None], A]), b_eq=G,
                  bounds=[(None, None)] + [(-x, x) for x in L], method="highs")
    assert res.status == 0, res.message
    return float(res.x[0])


def test_limits_on_their_bounds_with_margin_bind_no_requirement(tmp_path):
    doc, rec = _run(tmp_path, SLACK, "slack")
    spec = yaml.safe_load(SLACK)
    bounds = {a["name"]: a["limit"]["bounds"][0] for a in spec["actuators"]}
    res = next(p for p in doc["problems"] if p["name"] == "push")["result"]
    cand = res["candidates"][0]
    # fact 1: every limit is its lower bound (symmetric boxes: the half-range bound is the peak limit)
    for name, low in bounds.items():
        assert cand["limits"][name] == pytest.approx(low, rel=1e-6)
    # fact 2: at those limits, every required vertex lies inside the exact force set with margin at every posture
    req = res["requirements"][0]
    vertices = np.asarray(req["vertices"])
    assert np.max(np.linalg.norm(vertices, axis=1)) >= 5.0
    arm = PlanarArm([0.5, 0.4], [2.0, 1.0], gravity=9.81)
    q = np.deg2rad(np.asarray(req["q_deg"]))
    data = arm.posture_data(q)
    A = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    L = np.array([bounds["shoulder"], bounds["elbow"], bounds["biarticular"]])
    worst = min(_margin(data.J[i], data.gravity[i], A, L, v) for i in range(q.shape[0]) for v in vertices)
    assert worst > 1.2  # 20 % and more to spare in every posture and direction: no constraint is tight
    # so no requirement binds: none listed in results.json, and the report says what sets the limits
    assert cand["binding"] == [] and cand["binding_count"] == 0
    assert "Binding requirements" not in rec
    assert ("No requirement binds `today`: the limit bounds set every limit; the requirements hold with margin"
            in rec)


@pytest.mark.parametrize("rms_ratio", [None, 0.8])
def test_a_hold_without_demand_still_binds_where_its_weight_sets_the_limits(rms_ratio):
    """A trajectory at rest (no payload, no motion: zero demand, so its price d cost / d scale is 0) is held by the
    arm's own weight alone: the conventional arm's limits are the largest gravity torques, and the constraint at
    that sample binds (its slack is 0), whatever the price says."""
    arm = PlanarArm([0.5, 0.4], [2.0, 1.5], gravity=9.81)
    q = np.deg2rad([[20.0, 30.0], [0.0, 10.0], [50.0, -40.0], [80.0, 20.0]])
    rest = np.zeros_like(q)
    G = arm.gravity_torque(q)  # (T, 2)
    res = size_actuators(arm, Actuation(np.eye(2), np.ones(2)), [TrajectoryRequirement(q, rest, rest,
                                                                                       rms_ratio=rms_ratio)])
    assert abs(res.prices["trajectory 1"].per_scale) <= 1e-9 * res.cost
    if rms_ratio is None:
        np.testing.assert_allclose(res.limits, np.max(np.abs(G), axis=0), rtol=1e-7)
        worst = {int(np.argmax(np.abs(G[:, j]))) for j in range(2)}
        assert {b.sample for b in res.binding} == worst
        assert all(b.kind == "peak" for b in res.binding)
    else:
        rms = np.sqrt(np.mean(G ** 2, axis=0))  # equal weights of 4 samples at rest (no times)
        need = np.maximum(np.max(np.abs(G), axis=0), rms / rms_ratio)
        np.testing.assert_allclose(res.limits, need, rtol=1e-6)
        assert res.binding  # the peak or the RMS rating, whichever sets each limit
    assert {a for b in res.binding for a in b.actuators} == {"a1", "a2"}


# ----------------------------------------------------------------------------------------------------------------
# 2. a topology a few per cent better than one with fewer actuators is a small gain
# ----------------------------------------------------------------------------------------------------------------
LEG = """\
name: leg_topologies
arm: {type: planar, lengths: [0.42, 0.40, 0.18], masses: [6.0, 3.0, 0.9], gravity: 9.81}
actuators:
  - {name: hip, joints: {joint1: 1}, limit: {value: 60, bounds: [0, 120]}}
  - {name: knee, joints: {joint2: 1}, limit: {value: 45, bounds: [0, 120]}}
  - {name: ankle, joints: {joint3: 1}, limit: {value: 25, bounds: [0, 120]}}
  - {name: rect_fem, joints: {joint1: 1, joint2: -1}, limit: {lower: 0, upper: 20, bounds: [0, 60]}}
designs:
  - {name: conventional, actuators: [hip, knee, ankle], limits: {hip: 65, knee: 50, ankle: 25}, baseline: true}
  - {name: full}
postures:
  type: grid
  fixed: {joint3: 80}
  axes:
    joint1: {start: -120, stop: -60, num: 3}
    joint2: {start: -70, stop: -10, num: 3}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: split
    start: full
    budget: 140
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: mean}
  - name: topo
    kind: topologies
    budget: 140
    topologies: [conventional, full]
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: mean}
"""


def _mean_wm(arm: PlanarArm, q: np.ndarray, A: np.ndarray, lower, upper) -> float:
    """The mean over ``q`` of the exact force set's inradius w_m, by the polytope (-inf where it cannot hold)."""
    try:
        P = capability_polytope(arm, Actuation(A, (np.asarray(lower, float), np.asarray(upper, float))), q,
                                measure="MFE")
    except ValueError:  # this split cannot hold the arm somewhere
        return -np.inf
    return float(np.mean(P.indices().w_m))


def _topology_values(doc: dict, arm: PlanarArm, problem: str) -> dict[str, float]:
    """Each topology's optimum as built (results.json's design), evaluated here by the exact polytope."""
    q = np.deg2rad(doc["postures"]["q_deg"])
    joints = doc["arm"]["joints"]
    out = {}
    for d in doc["designs"]:
        if d["name"].startswith(f"optimum_{problem}_"):
            acts = d["actuators"]
            A = np.array([[a["joints"].get(j, 0.0) for a in acts] for j in joints])
            out[d["name"][len(f"optimum_{problem}_"):]] = _mean_wm(arm, q, A, [a["lower"] for a in acts],
                                                                  [a["upper"] for a in acts])
    return out


def _best_conventional_on_a_grid(arm: PlanarArm, q: np.ndarray, total: float, high: float, step: float) -> float:
    """The best mean w_m of one symmetric motor per joint over a grid of splits of ``total`` (each at most
    ``high``)."""
    n = arm.n_joints
    best = -np.inf
    for head in itertools.product(np.arange(step, high + 1e-9, step), repeat=n - 1):
        last = total - sum(head)
        if step - 1e-9 <= last <= high:
            s = np.array([*head, last])
            best = max(best, _mean_wm(arm, q, np.eye(n), -s, s))
    return best


def test_a_topology_a_few_percent_better_than_a_simpler_one_is_a_small_gain(tmp_path):
    doc, rec = _run(tmp_path, LEG, "leg")
    arm = PlanarArm([0.42, 0.40, 0.18], [6.0, 3.0, 0.9], gravity=9.81)
    values = _topology_values(doc, arm, "topo")
    conv, full = values["conventional"], values["full"]
    # the conventional split is the best of its own: no split of a 5 N m grid over the budget does better
    assert conv >= _best_conventional_on_a_grid(arm, np.deg2rad(doc["postures"]["q_deg"]), 140.0, 120.0, 5.0) \
        * (1 - 1e-9)
    ratio = full / conv
    assert 1 + NO_GAIN <= ratio < 1 + SMALL_GAIN  # the case: the cable adds a few per cent
    topo = rec.split("(problem `topo`, topologies)")[1].split("\n**M")[0]
    pct = f"{100 * (ratio - 1):.1f} %"
    assert topo.startswith(f": build topology `full`, a small gain: {pct} over topology `conventional`, which has "
                           "fewer actuators")
    assert (f"**Small gain**: the extra actuator `rect_fem` adds only {pct} over topology `conventional`" in topo
            and f"building `conventional`, with fewer actuators, costs only that {pct}" in topo)
    # the optimize problem of the same arm: the same rule, the same headline words, against its fair reference
    split = rec.split("(problem `split`)")[1].split("\n**M")[0]
    assert split.startswith(f": build `optimum_split`, a small gain: {pct} over the fair reference")
    assert "**Small gain**" in split


TWO_LINK = """\
name: two_link_topologies
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5], gravity: 0.0}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 1}
  - {name: elbow, joints: {joint2: 1}, limit: 1}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: 1}
designs:
  - {name: conventional, actuators: [shoulder, elbow], baseline: true}
  - {name: case1}
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 20, stop: 160, num: 8}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: topo
    kind: topologies
    budget: 3
    topologies: [conventional, case1]
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: mean}
"""


def test_a_topology_well_ahead_of_a_simpler_one_keeps_a_plain_verdict(tmp_path):
    """The paper's arm with its bi-articular actuator gains far more than 5 % over one motor per joint: no caveat."""
    doc, rec = _run(tmp_path, TWO_LINK, "two_link")
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    values = _topology_values(doc, arm, "topo")
    q = np.deg2rad(doc["postures"]["q_deg"])
    assert values["conventional"] >= _best_conventional_on_a_grid(arm, q, 3.0, 3.0, 0.05) * (1 - 1e-9)
    assert values["case1"] / values["conventional"] >= 1 + SMALL_GAIN
    topo = rec.split("(problem `topo`, topologies)")[1]
    assert topo.startswith(": build topology `case1`.\n") and "Small gain" not in topo
