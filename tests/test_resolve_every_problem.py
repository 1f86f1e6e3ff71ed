"""``actdesign check`` promises every problem of a study file. Its second round (the file against the arm) stopped at
the first: a file with an unknown joint in an actuator and a posture of the wrong length had to be checked twice to
see the two. The checks of the actuators, designs, postures and
figures do not build on each other: each problem is named, with its key, at once."""

from __future__ import annotations

import pytest

from optimize.study.errors import StudyError
from optimize.study.loader import validate_study
from optimize.study.resolve import resolve_study

STUDY = {
    "name": "three_faults",
    "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5], "joint_limits": {"joint1": [-90, 90], "joint2": [0, 150]}},
    "actuators": [{"name": "shoulder", "joints": {"joint1": 1}, "limit": 1},
                  {"name": "elbow", "joints": {"joint3": 1}, "limit": 1},
                  {"name": "bi", "joints": {"joint1": 1, "joint2": 1}, "limit": 1}],
    "postures": {"type": "list", "angles": [[30, 60, 10]]},
    "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
}


def test_the_arm_round_names_every_independent_problem_at_once():
    with pytest.raises(StudyError) as err:
        resolve_study(validate_study(STUDY))
    keys = [k for k, _ in err.value.problems]
    assert keys == ["actuators[1].joints.joint3", "postures[0].angles[0]"], err.value.problems
    assert "joint3" in err.value.problems[0][1] and "expected 2 joint angles" in err.value.problems[1][1]
    assert "\n" not in str(err.value)


def test_a_check_that_builds_on_a_failed_one_waits():
    """With the postures right, only the actuator is named: the alignment built from the actuators is not checked
    (it would fail for the same reason), and nothing is named twice."""
    fixed = {**STUDY, "postures": {"type": "list", "angles": [[30, 60]]}}
    with pytest.raises(StudyError) as err:
        resolve_study(validate_study(fixed))
    assert [k for k, _ in err.value.problems] == ["actuators[1].joints.joint3"]


def test_a_sweep_from_an_angle_to_itself_of_many_angles_is_refused():
    """A hostile tester's sweep from 90 to 90 deg, num 33: 33 equal postures, each counted 33 times in every mean."""
    study = {**STUDY, "actuators": STUDY["actuators"][:1] + [{"name": "elbow", "joints": {"joint2": 1}, "limit": 1}]
             + STUDY["actuators"][2:],
             "postures": {"type": "sweep", "fixed": {"joint1": 30}, "sweep": {"joint": "joint2", "start": 90,
                                                                              "stop": 90, "num": 33}}}
    with pytest.raises(StudyError) as err:
        validate_study(study)
    assert err.value.key == "postures[0].sweep.num" and "one angle 33 times" in err.value.message
    one = {**study, "postures": {**study["postures"], "sweep": {**study["postures"]["sweep"], "num": 1}}}
    assert resolve_study(validate_study(one)).q.shape[0] == 1
