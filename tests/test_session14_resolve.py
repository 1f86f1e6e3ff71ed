"""Session 14 faults of study resolution:

1. a task-space trajectory's inverse kinematics ignored the planar arm's ``joint_limits`` (a study whose tip
   waypoints the arm reaches within its limits was refused) and any initial guess (the knee-flexed study of a leg was
   sized on the knee bent backwards); it now solves within the limits, from the trajectory's ``initial`` or the
   study's task_points ``initial``, and refuses a waypoint no posture within the limits reaches, naming it;
2. the default budget of a ``kind: topologies`` problem was the first topology's total, so swapping the order of
   ``topologies`` changed the answer; differing totals are now refused, asking for a budget;
3. a number given in a design's ``limits`` to a pull-only actuator silently made it push-pull.

The references are independent: the two-link arm's inverse kinematics by the law of cosines, its forward
kinematics written out, the totals summed by hand.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from manipulability.arms.planar import PlanarArm
from manipulability.ik import solve_ik
from optimize.sizing.trajectory import minimum_jerk
from optimize.study.errors import StudyError
from optimize.study.loader import validate_study
from optimize.study.resolve import resolve_study

L1, L2 = 0.45, 0.45
TIP = [[0.0, -0.88], [0.3, -0.75], [0.35, -0.5]]  # tip waypoints [m] below the hip, both knee branches reach them
SAMPLES = 10

LEG = {
    "name": "leg",
    "arm": {"type": "planar", "lengths": [L1, L2], "masses": [8.0, 4.0], "gravity": 9.81},
    "actuators": [{"name": "hip", "joints": {"joint1": 1}, "limit": 50},
                  {"name": "knee", "joints": {"joint2": 1}, "limit": 30}],
    "designs": [{"name": "conventional", "baseline": True}],
    "postures": {"type": "task_points", "points": [[0.1, -0.85], [0.3, -0.7]], "initial": [-90, -30]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "s", "kind": "sizing", "candidates": ["conventional"], "requirements": {"trajectories": [
        {"name": "step", "space": "task", "waypoints": TIP, "durations": [0.4, 0.4], "samples": SAMPLES}]}}],
}


def _law_of_cosines(x: float, y: float, elbow: float) -> np.ndarray:
    """The two-link arm's joint angles [deg] that put its tip at (x, y), with the elbow angle's sign ``elbow``."""
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    q2 = elbow * np.arccos(c2)
    q1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.rad2deg([q1, q2])


def _tip(q_deg: np.ndarray) -> np.ndarray:
    q1, q12 = np.deg2rad(q_deg[0]), np.deg2rad(q_deg[0] + q_deg[1])
    return np.array([L1 * np.cos(q1) + L2 * np.cos(q12), L1 * np.sin(q1) + L2 * np.sin(q12)])


def _trajectory(data: dict):
    rs = resolve_study(validate_study(data))
    return rs.problems[0].sizing.requirements[0]


def _waypoint_angles(plan) -> np.ndarray:
    """The joint angles [deg] of the trajectory at its waypoints (every SAMPLES-th sample)."""
    return np.rad2deg(np.asarray(plan.requirement.q)[::SAMPLES])


def _refusal(data: dict) -> tuple[str, str]:
    with pytest.raises(StudyError) as info:
        resolve_study(validate_study(data))
    assert "\n" not in str(info.value)
    assert len(info.value.problems) == 1, info.value.problems
    return info.value.problems[0]


# -- 1. task-space trajectories: initial guess and joint limits ----------------------------------------------------
def test_a_task_space_path_starts_from_the_task_points_initial_guess_on_its_knee_branch():
    """The study's task_points postures bend the knee (initial [-90, -30]); the trajectory's waypoints were solved on
    the other branch (knee at +24 deg) and sized there. They now follow the study's guess."""
    plan = _trajectory(LEG)
    expected = np.array([_law_of_cosines(x, y, -1.0) for x, y in TIP])
    np.testing.assert_allclose(_waypoint_angles(plan), expected, atol=1e-6)
    np.testing.assert_allclose(np.rad2deg(plan.joint_waypoints), expected, atol=1e-6)
    assert plan.ik_initial_from == "postures"


@pytest.mark.parametrize("initial, elbow", [([-100, 30], 1.0), ([-60, -60], -1.0)])
def test_the_trajectorys_own_initial_guess_picks_the_branch(initial, elbow):
    data = copy.deepcopy(LEG)
    data["optimize"][0]["requirements"]["trajectories"][0]["initial"] = initial
    plan = _trajectory(data)
    expected = np.array([_law_of_cosines(x, y, elbow) for x, y in TIP])
    np.testing.assert_allclose(_waypoint_angles(plan), expected, atol=1e-6)
    assert plan.ik_initial_from == "initial"


def test_a_task_space_path_is_solved_within_the_planar_joint_limits():
    """With the knee limited to [-150, -1] deg (and no guess anywhere) the study was refused: the IK started at
    0.1 rad, unaware of the limits, and found the knee at +24.2 deg."""
    data = copy.deepcopy(LEG)
    data["arm"]["joint_limits"] = {"joint1": [-170, 0], "joint2": [-150, -1]}
    data["postures"] = {"type": "list", "angles": [[-90, -30]]}
    plan = _trajectory(data)
    got = _waypoint_angles(plan)
    np.testing.assert_allclose(got, [_law_of_cosines(x, y, -1.0) for x, y in TIP], atol=1e-6)
    np.testing.assert_allclose([_tip(q) for q in got], TIP, atol=1e-8)
    assert np.all(got[:, 1] <= -1.0) and np.all(got[:, 0] <= 0.0)


def test_a_waypoint_no_posture_within_the_limits_reaches_is_refused_naming_it():
    """The hip may only swing forward and up ([0, 90] deg): both knee branches put the hip near -80 / -100 deg at
    the first waypoint, below the hip."""
    data = copy.deepcopy(LEG)
    data["arm"]["joint_limits"] = {"joint1": [0, 90], "joint2": [-150, 150]}
    data["postures"] = {"type": "list", "angles": [[30, 30]]}
    data["optimize"][0]["requirements"]["trajectories"][0]["waypoints"] = [[0.0, -0.88], [0.5, 0.3]]
    data["optimize"][0]["requirements"]["trajectories"][0]["durations"] = [0.4]
    key, message = _refusal(data)
    assert key == "optimize[0].requirements.trajectories[0].waypoints[0]"
    assert "within the joint limits" in message and "joint1 [0, 90] deg" in message
    for elbow in (1.0, -1.0):  # where the two branches would put the joints
        q1, q2 = _law_of_cosines(0.0, -0.88, elbow)
        assert f"{q1:.4g}, {q2:.4g}" in message, message


def test_an_initial_guess_outside_the_limits_or_of_the_wrong_length_is_refused():
    data = copy.deepcopy(LEG)
    data["arm"]["joint_limits"] = {"joint2": [-150, -1]}
    data["postures"] = {"type": "list", "angles": [[-90, -30]]}
    t = data["optimize"][0]["requirements"]["trajectories"][0]
    t["initial"] = [-90, 30]
    key, message = _refusal(data)
    assert key == "optimize[0].requirements.trajectories[0].initial"
    assert "joint2" in message and "30 deg" in message and "[-150, -1]" in message
    t["initial"] = [-90, -30, 0]
    key, message = _refusal(data)
    assert key == "optimize[0].requirements.trajectories[0].initial" and "expected 2 joint angles" in message


def test_initial_belongs_to_a_task_space_path():
    data = copy.deepcopy(LEG)
    t = data["optimize"][0]["requirements"]["trajectories"][0]
    t.update(space="joint", waypoints=[[-90, -30], [-60, -60]], durations=[0.4], initial=[-90, -30])
    with pytest.raises(StudyError) as info:
        validate_study(data)
    [(key, message)] = info.value.problems
    assert key == "optimize[0].requirements.trajectories[0].initial" and "space: task" in message, message


def test_without_limits_or_guess_the_path_is_the_one_from_a_tenth_of_a_radian():
    """A study without joint limits and without a task_points guess keeps its path: damped least squares from
    0.1 rad on every joint, each next waypoint from the last solution."""
    data = copy.deepcopy(LEG)
    data["postures"] = {"type": "list", "angles": [[-90, -30]]}
    plan = _trajectory(data)
    arm = PlanarArm([L1, L2], [8.0, 4.0])
    q, expected = np.full(2, 0.1), []
    for x in TIP:
        res = solve_ik(arm, np.array(x), q, tolerance=1e-9, max_iterations=500)
        assert res.converged
        expected.append(res.q)
        q = res.q
    np.testing.assert_array_equal(np.asarray(plan.requirement.q)[::SAMPLES], np.array(expected))
    assert plan.ik_initial_from == "default"


def test_minimum_jerk_solves_tip_waypoints_within_given_limits():
    arm = PlanarArm([L1, L2], [8.0, 4.0])
    lo, hi = np.deg2rad([-170.0, -150.0]), np.deg2rad([0.0, -1.0])
    traj = minimum_jerk(np.array(TIP), [0.4, 0.4], samples=SAMPLES, arm=arm, task_space=True, limits=(lo, hi))
    q = np.asarray(traj.q)
    assert np.all(q >= lo) and np.all(q <= hi)
    np.testing.assert_allclose(np.rad2deg(q[::SAMPLES]), [_law_of_cosines(x, y, -1.0) for x, y in TIP], atol=1e-6)


# -- 2. the default budget of a topologies problem ------------------------------------------------------------------
CABLE = {
    "name": "cable",
    "arm": {"type": "planar", "lengths": [L1, L2], "masses": [8.0, 4.0], "gravity": 9.81},
    "actuators": [
        {"name": "hip", "joints": {"joint1": 1}, "limit": {"value": 60, "bounds": [0, 400]}},
        {"name": "knee", "joints": {"joint2": 1}, "limit": {"value": 30, "bounds": [0, 400]}},
        {"name": "hamstring", "unit": "N", "joints": {"joint1": -0.07, "joint2": -0.03},
         "limit": {"lower": 0, "upper": 800, "bounds": [0, 2000]}}],
    "designs": [{"name": "motors_only", "actuators": ["hip", "knee"], "limits": {"hip": 80, "knee": 40},
                 "baseline": True},
                {"name": "with_cable"}],
    "postures": {"type": "list", "angles": [[-90, -30], [-100, -20]]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "topo", "kind": "topologies", "topologies": ["motors_only", "with_cable"],
                  "budget_weights": {"hamstring": 0.05},
                  "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope", "aggregate": "min"}}],
}


@pytest.mark.parametrize("order", [["motors_only", "with_cable"], ["with_cable", "motors_only"]])
def test_topologies_of_different_totals_without_a_budget_are_refused_in_either_order(order):
    """motors_only: 80 + 40 = 120 N m; with_cable: 60 + 30 + 0.05 x 400 (the half-range of [0, 800] N) = 110.
    The budget was whichever came first."""
    data = copy.deepcopy(CABLE)
    data["optimize"][0]["topologies"] = order
    key, message = _refusal(data)
    assert key == "optimize[0].budget"
    assert "motors_only 120" in message and "with_cable 110" in message and "budget" in message


def test_topologies_of_one_total_share_it_whatever_their_order():
    data = copy.deepcopy(CABLE)
    data["designs"][0]["limits"] = {"hip": 70, "knee": 40}  # 110, as with_cable's
    budgets = []
    for order in (["motors_only", "with_cable"], ["with_cable", "motors_only"]):
        data["optimize"][0]["topologies"] = order
        rs = resolve_study(validate_study(data))
        budgets.append({s.start.names: s.budget for s in rs.problems[0].topology_spaces})
    assert budgets[0] == budgets[1]
    assert all(b == pytest.approx(110.0, rel=1e-12) for b in budgets[0].values())


# -- 3. a number for a pull-only actuator in a design ---------------------------------------------------------------
PULL = {
    "name": "pull",
    "arm": {"type": "planar", "lengths": [L1, L2], "masses": [8.0, 4.0], "gravity": 9.81},
    "actuators": [
        {"name": "hip", "joints": {"joint1": 1}, "limit": 60},
        {"name": "knee", "joints": {"joint2": 1}, "limit": 30},
        {"name": "ham", "unit": "N", "joints": {"joint1": -0.07, "joint2": -0.03},
         "limit": {"lower": 0, "upper": 800}}],
    "designs": [{"name": "motors", "actuators": ["hip", "knee"], "baseline": True},
                {"name": "strong_cable", "limits": {"ham": 1500}}],
    "postures": {"type": "list", "angles": [[-90, -30]]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
}


@pytest.mark.parametrize("own, given, wanted", [({"lower": 0, "upper": 800}, 1500, "{lower: 0, upper: 1500}"),
                                                ({"lower": -800, "upper": 0}, 1500, "{lower: -1500, upper: 0}"),
                                                ({"lower": 0, "upper": 800}, {"value": 900}, "{lower: 0, upper: 900}")])
def test_a_number_for_a_one_sided_actuator_in_a_design_is_refused(own, given, wanted):
    data = copy.deepcopy(PULL)
    data["actuators"][2]["limit"] = own
    data["designs"][1]["limits"] = {"ham": given}
    key, message = _refusal(data)
    assert key == "designs[1].limits.ham"
    assert f"lower {own['lower']}, upper {own['upper']} N" in message and wanted in message


def test_a_box_for_a_pull_only_actuator_and_a_number_for_a_two_sided_one_are_kept():
    data = copy.deepcopy(PULL)
    data["designs"][1]["limits"] = {"ham": {"lower": 0, "upper": 1500}}
    rs = resolve_study(validate_study(data))
    act = next(d for d in rs.designs if d.name == "strong_cable").actuation
    j = list(act.names).index("ham")
    assert (act.lower[j], act.upper[j]) == (0.0, 1500.0)
    data["actuators"][2]["limit"] = {"lower": -200, "upper": 800}  # two-sided: a number stays symmetric
    data["designs"][1]["limits"] = {"ham": 1500}
    rs = resolve_study(validate_study(data))
    act = next(d for d in rs.designs if d.name == "strong_cable").actuation
    assert (act.lower[j], act.upper[j]) == (-1500.0, 1500.0)
