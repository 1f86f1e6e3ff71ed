"""A task-space trajectory with ``path: straight``: the tip moves on the straight line between waypoints with the
minimum-jerk profile (Flash and Hogan's reach), which a designer expected of tip waypoints and did not get (the path
was straight in the joint angles, so the tip's curved). The references are written out here: a two-link arm's
forward kinematics and Jacobian, its inverse kinematics by the law of cosines, and the quintic profile."""

from __future__ import annotations

import numpy as np
import pytest

from manipulability.arms.planar import PlanarArm
from optimize.sizing.trajectory import minimum_jerk
from optimize.study.errors import StudyError
from optimize.study.loader import validate_study
from optimize.study.resolve import resolve_study

L1, L2 = 0.3, 0.25
ARM = PlanarArm([L1, L2], [2.0, 1.5], gravity=9.81)
X = np.array([[0.45, 0.1], [0.2, 0.4], [0.1, 0.2]])


def _elbow_up(x: np.ndarray) -> np.ndarray:
    c2 = (x[0] ** 2 + x[1] ** 2 - L1**2 - L2**2) / (2 * L1 * L2)
    q2 = np.arccos(c2)
    return np.array([np.arctan2(x[1], x[0]) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2)), q2])


def _jacobian(q: np.ndarray) -> np.ndarray:
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def test_the_tip_moves_on_the_straight_lines_with_the_minimum_jerk_profile():
    D = np.array([0.8, 0.5])
    tr = minimum_jerk(X, D, samples=30, arm=ARM, task_space=True, path="straight", q0=np.radians([-20.0, 60.0]))
    t = np.asarray(tr.times)
    assert tr.q.shape == (61, 2) and t[-1] == pytest.approx(D.sum())
    for i, ti in enumerate(t):
        seg = 0 if ti <= D[0] + 1e-12 else 1
        tau = (ti - (0.0 if seg == 0 else D[0])) / D[seg]
        s, ds = 10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4
        x = X[seg] + (X[seg + 1] - X[seg]) * s
        xd = (X[seg + 1] - X[seg]) * ds / D[seg]
        np.testing.assert_allclose(tr.q[i], _elbow_up(x), atol=1e-6)  # on the line, on its elbow branch
        np.testing.assert_allclose(_jacobian(tr.q[i]) @ tr.qdot[i], xd, atol=1e-9)
    # the accelerations are the velocities' derivative (central differences of the written-out J^-1 x')
    h = 1e-6
    for i in (7, 20, 45):
        seg = 0 if t[i] <= D[0] else 1
        def qdot_at(ti):
            tau = (ti - (0.0 if seg == 0 else D[0])) / D[seg]
            x = X[seg] + (X[seg + 1] - X[seg]) * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
            xd = (X[seg + 1] - X[seg]) * (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / D[seg]
            return np.linalg.solve(_jacobian(_elbow_up(x)), xd)
        np.testing.assert_allclose(tr.qddot[i], (qdot_at(t[i] + h) - qdot_at(t[i] - h)) / (2 * h), rtol=1e-5,
                                   atol=1e-6)


def test_a_straight_line_through_a_singularity_is_refused_naming_the_time():
    """The line through the base of an arm of equal links passes the folded posture (q2 = 180 deg, J singular)."""
    arm = PlanarArm([0.3, 0.3], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"straight tip path .* t = ") as err:
        minimum_jerk(np.array([[0.3, 0.0], [-0.3, 0.0]]), [1.0], samples=40, arm=arm, task_space=True,
                     path="straight", q0=np.radians([30.0, 120.0]))
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="needs task_space=True"):
        minimum_jerk(np.radians([[0, 30], [40, 60]]), [1.0], path="straight")


STUDY = {
    "name": "reach",
    "arm": {"type": "planar", "lengths": [L1, L2], "masses": [2.0, 1.5], "gravity": 9.81},
    "actuators": [{"name": "shoulder", "joints": {"joint1": 1}, "limit": 20},
                  {"name": "elbow", "joints": {"joint2": 1}, "limit": 20}],
    "postures": {"type": "list", "angles": [[0, 60]]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
    "optimize": [{"name": "size", "kind": "sizing", "candidates": ["base"], "requirements": {"trajectories": [
        {"name": "reach", "space": "task", "path": "straight", "waypoints": X[:2].tolist(), "durations": [0.8],
         "samples": 20, "initial": [-20, 60]}]}}],
}


def test_a_study_sizes_the_straight_reach_and_a_joint_space_path_cannot_be_straight():
    rs = resolve_study(validate_study(STUDY))
    req = rs.problems[0].sizing.requirements[0].requirement
    np.testing.assert_allclose(req.q[10], _elbow_up(X[0] + (X[1] - X[0]) * 0.5), atol=1e-6)  # halfway at t = T/2
    bad = {**STUDY, "optimize": [{**STUDY["optimize"][0], "requirements": {"trajectories": [
        {"name": "reach", "space": "joint", "path": "straight", "waypoints": [[0, 60], [40, 80]],
         "durations": [0.8]}]}}]}
    with pytest.raises(StudyError) as err:
        validate_study(bad)
    assert err.value.key == "optimize[0].requirements.trajectories[0].path"


def test_a_coarse_sampling_follows_the_line_and_a_redundant_arms_accelerations_are_its_rates_derivative():
    """A reviewer's cases: 8 samples of a well-conditioned reach were refused ("a joint step of 0.849 rad ... near a
    singularity"), the IK jumping sample to sample; and on a 3-link arm q'' was the minimum-norm acceleration, 2 %
    off the derivative of q' = J^+ x' (its null-space part). The references: the law of cosines, and central
    differences of the trajectory's own q' (rates of an exact J^+ x', independent of how q'' is formed)."""
    coarse = minimum_jerk(X[:2], [0.8], samples=8, arm=ARM, task_space=True, path="straight",
                          q0=np.radians([-20.0, 60.0]))
    for q, t in zip(coarse.q, coarse.times):
        tau = t / 0.8
        np.testing.assert_allclose(q, _elbow_up(X[0] + (X[1] - X[0]) * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)),
                                   atol=1e-6)
    arm3 = PlanarArm([0.3, 0.25, 0.15], [2.0, 1.5, 0.5], gravity=9.81)
    tr = minimum_jerk(np.array([[0.5, 0.1], [0.25, 0.35]]), [1.0], samples=400, arm=arm3, task_space=True,
                      path="straight", q0=np.radians([-20.0, 50.0, 30.0]))
    t, qd, qdd = np.asarray(tr.times), np.asarray(tr.qdot), np.asarray(tr.qddot)
    central = (qd[2:] - qd[:-2]) / (t[2:] - t[:-2])[:, None]
    assert np.max(np.abs(central - qdd[1:-1])) < 1e-3 * np.max(np.abs(qdd))
