"""Whether the actuators hold the arm against gravity (``manipulability.holding``), and what a study says about it.

References: a feasibility LP per posture (scipy's HiGHS, ``A u = G(q)`` in the box, a formulation of its own), the
closed form of the conventional arm (held iff ``|G_i(q)| <= r_i`` at every joint), and the exact force set (its
inradius about zero force is 0 exactly where the arm is not held). A study under gravity with a design too weak to
hold itself names the postures in its notes and results.json, and a budget too small for any design is said so in
the recommendation instead of "build".
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest
from scipy.optimize import linprog

from manipulability import Actuation, PlanarArm, capability_polytope
from manipulability.holding import holding_residuals, unheld_postures
from optimize.cli import main

ARM = PlanarArm([0.4, 0.35, 0.15], [3.0, 2.0, 0.8], gravity=9.81)
A5 = np.array([[1, 0, 0, 1, 1], [0, 1, 0, 1, 1], [0, 0, 1, 0, 1.0]])


def _q(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 3))


def _unheld_by_lp(G: np.ndarray, A_q: np.ndarray, act: Actuation) -> list[int]:
    bad = []
    for p in range(G.shape[0]):
        res = linprog(np.zeros(act.n_actuators), A_eq=A_q[p], b_eq=G[p], bounds=list(zip(act.lower, act.upper)),
                      method="highs")
        assert res.status in (0, 2), res.message
        if res.status == 2:
            bad.append(p)
    return bad


@pytest.mark.parametrize("limits", [[10, 5, 2, 3, 1], ([-4, -3, -1, 0, 0], [12, 6, 2, 5, 2])])
def test_unheld_postures_match_a_feasibility_lp_per_posture(limits):
    act = Actuation(A5, limits)
    data = ARM.posture_data(_q(120, 1))
    bad = unheld_postures(data, act)
    assert 0 < bad.size < 120  # the case tests both answers
    assert bad.tolist() == _unheld_by_lp(data.gravity, np.broadcast_to(A5, (120, 3, 5)), act)


def test_the_conventional_arm_is_held_where_each_joint_torque_is_within_its_limit():
    r = np.array([10.0, 5.0, 2.0])
    data = ARM.posture_data(_q(200, 2))
    bad = unheld_postures(data, Actuation(np.eye(3), r))
    assert bad.tolist() == np.flatnonzero(np.any(np.abs(data.gravity) > r, axis=1)).tolist()
    # the missing torque is the L1 excess over the limits
    excess = np.sum(np.maximum(np.abs(data.gravity) - r, 0.0), axis=1)
    np.testing.assert_allclose(holding_residuals(data, Actuation(np.eye(3), r)), excess, atol=1e-9)


def test_the_exact_force_set_has_no_zero_force_point_exactly_where_the_arm_is_not_held():
    act = Actuation(A5, [10, 5, 2, 3, 1])
    q = _q(80, 3)
    bad = unheld_postures(ARM.posture_data(q), act)
    w_m = capability_polytope(ARM, act, q, measure="MFE").indices().w_m
    assert np.all(w_m[bad] == 0)
    assert np.all(w_m[np.setdiff1d(np.arange(80), bad)] > 0)


def test_a_posture_dependent_alignment_is_taken_at_each_posture():
    q = _q(60, 4)
    A_q = np.broadcast_to(A5, (60, 3, 5)) * (1 + 0.5 * np.cos(q[:, :1, None]))  # moment arms that vary
    act = Actuation(A_q, [10, 5, 2, 3, 1])
    data = ARM.posture_data(q)
    assert unheld_postures(data, act).tolist() == _unheld_by_lp(data.gravity, A_q, act)


def test_without_gravity_every_posture_is_held():
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    assert unheld_postures(arm.posture_data(_q(10, 5)[:, :2]), Actuation(np.eye(2), [1e-3, 1e-3])).size == 0


STUDY = """\
name: weak_arm
arm: {type: planar, lengths: [0.4, 0.35, 0.15], masses: [3.0, 2.0, 0.8], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 30, bounds: [1, 60]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 20, bounds: [1, 40]}}
  - {name: wrist, joints: {joint3: 1}, limit: {value: 6, bounds: [1, 20]}}
  - {name: bi_se, joints: {joint1: 1, joint2: 1}, limit: {value: 14, bounds: [0, 40]}}
designs:
  - {name: all}
  - {name: weak, actuators: [shoulder, elbow, wrist], limits: {shoulder: 10, elbow: 5, wrist: 2}}
postures: {type: grid, fixed: {joint3: 0}, axes: {joint1: {start: -60, stop: 60, num: 4},
                                                  joint2: {start: 20, stop: 140, num: 4}}}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - {name: small, start: all, budget: 20, objective: {measure: MFE, index: w_m, representation: polytope,
                                                      aggregate: min}}
"""


def test_a_study_names_the_designs_that_cannot_hold_the_arm_and_a_budget_no_design_can_hold_it_with(tmp_path):
    study = tmp_path / "weak.yaml"
    study.write_text(STUDY)
    out = tmp_path / "out"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["run", str(study), "--out", str(out), "--no-figures"]) == 0
    doc = json.loads((out / "results.json").read_text())
    designs = {d["name"]: d for d in doc["designs"]}
    q = np.radians(np.array(doc["postures"]["q_deg"]))
    data = ARM.posture_data(q)
    for name in ("all", "weak", "optimum_small"):
        d = designs[name]
        act = Actuation(np.array(d["alignment"]), ([a["lower"] for a in d["actuators"]],
                                                   [a["upper"] for a in d["actuators"]]), allow_zero=True)
        expected = _unheld_by_lp(data.gravity, np.broadcast_to(act.alignment, (len(q),) + act.alignment.shape), act)
        assert d.get("cannot_hold", []) == expected, name
    assert designs["weak"]["cannot_hold"] and "cannot_hold" not in designs["all"]
    assert any(n.startswith(f"weak cannot hold the arm against gravity at {len(designs['weak']['cannot_hold'])} of "
                            f"{len(q)} postures") for n in doc["notes"])
    # 20 N m cannot hold this arm everywhere: the certified worst case is 0, and the recommendation says so
    problem = doc["problems"][0]
    assert problem["result"]["value"] == 0 and designs["optimum_small"]["cannot_hold"]
    report = (out / "report.md").read_text()
    rec = report.split("## Recommendation", 1)[1].split("\n## ", 1)[0]
    assert "no design of this problem holds the arm at every posture" in rec
    assert "build `optimum_small`" not in rec
