"""Study validation and resolution: one-line errors naming the key, degrees converted once, postures, designs."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from manipulability.paper import case1, case2, conventional
from optimize.study.errors import StudyError
from optimize.study.loader import load_study, validate_study
from optimize.study.resolve import REDUCED_STARTS, resolve_study

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
URDF = CONFIGS / "urdf" / "arm3.urdf"

BASE = {
    "name": "t",
    "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
    "actuators": [
        {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
        {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
        {"name": "bi", "joints": {"joint1": 1, "joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
    ],
    "designs": [
        {"name": "conventional", "actuators": ["shoulder", "elbow"], "limits": {"shoulder": 1, "elbow": 1},
         "baseline": True},
        {"name": "case2", "limits": {"shoulder": 0.5, "elbow": 0.5, "bi": 1}, "c_comp": "sqrt(2)"},
    ],
    "postures": {"type": "sweep", "fixed": {"joint1": 30}, "sweep": {"joint": "joint2", "start": 1, "stop": 179,
                                                                      "num": 9}},
    "evaluate": {"measures": ["MFE", "DME", "IME"], "payload_mass": 0.5},
}

URDF_BASE = {
    "name": "u",
    "arm": {"type": "urdf", "path": str(URDF), "tip_frame": "tool", "task": "position", "gravity": [0, 0, -9.81]},
    "actuators": [
        {"name": "yaw", "joints": {"base_yaw": 1}, "limit": 10},
        {"name": "sh", "joints": {"shoulder": 1}, "limit": 10},
        {"name": "el", "joints": {"elbow": 1}, "limit": 10},
    ],
    "postures": {"type": "list", "angles": [[0, 30, 60]]},
    "evaluate": {"measures": ["MFE"]},
}


def _resolve(data, **kw):
    return resolve_study(validate_study(data), **kw)


def _error(mutate, base=BASE) -> StudyError:
    data = copy.deepcopy(base)
    mutate(data)
    with pytest.raises(StudyError) as info:
        _resolve(data)
    msg = str(info.value)
    assert "\n" not in msg and msg.strip() == msg
    return info.value


def test_paper_designs_match_the_python_api():
    rs = _resolve(BASE)
    conv, c2 = rs.design("conventional"), rs.design("case2")
    np.testing.assert_array_equal(conv.actuation.alignment, conventional().alignment)
    np.testing.assert_array_equal(conv.actuation.upper, conventional().upper)
    np.testing.assert_array_equal(c2.actuation.alignment, case2().alignment)
    np.testing.assert_allclose(c2.actuation.upper, case2().upper, rtol=0, atol=0)
    assert c2.c_comp == pytest.approx(np.sqrt(2), rel=1e-15)
    np.testing.assert_allclose(rs.base.actuation.upper, case1().upper, rtol=1e-15)  # "2/3" parsed exactly
    assert rs.baseline.name == "conventional" and rs.designs[0].baseline


def test_degrees_converted_once():
    rs = _resolve(BASE)
    np.testing.assert_allclose(rs.q[:, 0], np.deg2rad(30.0), rtol=1e-15)
    np.testing.assert_allclose(rs.q[:, 1], np.deg2rad(np.linspace(1, 179, 9)), rtol=1e-15)
    assert rs.study.postures[0].fixed["joint1"] == 30.0  # the validated study keeps the file's degrees


def test_auto_conventional_has_equal_total_output():
    data = copy.deepcopy(BASE)
    data.pop("designs")
    rs = _resolve(data)
    conv = rs.baseline
    assert conv.auto and conv.name == "conventional"
    np.testing.assert_array_equal(conv.actuation.alignment, np.eye(2))
    np.testing.assert_allclose(conv.actuation.upper, [1.0, 1.0], rtol=1e-15)
    assert [d.name for d in rs.designs] == ["conventional", "base"]


def test_content_hash_ignores_spelling_but_not_values():
    a = _resolve(BASE).content_hash
    data = copy.deepcopy(BASE)
    data["actuators"][0]["limit"]["value"] = 2 / 3  # same number spelt differently
    assert _resolve(data).content_hash == a
    data["actuators"][0]["limit"]["value"] = 0.7
    assert _resolve(data).content_hash != a
    assert _resolve(BASE, reduced=True).content_hash != a


@pytest.mark.parametrize("mutate, key, match", [
    (lambda d: d.update(bogus=1), "bogus", "unknown key; expected one of: version, name"),
    (lambda d: d["actuators"][1].update(limt=1), "actuators[1].limt", "unknown key"),
    (lambda d: d["actuators"][2].update(limit=-1), "actuators[2].limit", "expected a positive number, got -1"),
    (lambda d: d["actuators"][2].update(limit=0), "actuators[2].limit", "expected a positive number, got 0"),
    (lambda d: d["actuators"][2].update(limit="lots"), "actuators[2].limit", "expected a number"),
    (lambda d: d["actuators"][2].update(limit=True), "actuators[2].limit", "got true"),
    (lambda d: d["actuators"][2].update(limit=float("nan")), "actuators[2].limit", "finite"),
    (lambda d: d["actuators"][2].update(limit=float("inf")), "actuators[2].limit", "finite"),
    (lambda d: d["actuators"][2].update(limit=10 ** 400), "actuators[2].limit", "finite"),
    (lambda d: d["actuators"][2].update(limit={"lower": 2, "upper": 1}), "actuators[2].limit.lower",
     "lower < upper, got lower 2 >= upper 1"),
    (lambda d: d["actuators"][2].update(limit={"lower": 0}), "actuators[2].limit.upper", "needs both"),
    (lambda d: d["actuators"][2].update(limit={"value": 1, "bounds": [3, 1]}), "actuators[2].limit.bounds",
     "crossed"),
    (lambda d: d["actuators"][2].update(limit={"value": 5, "bounds": [0, 2]}), "actuators[2].limit.bounds",
     "outside its bounds"),
    (lambda d: d["actuators"][0]["joints"].update(joint1=0), "actuators[0].joints.joint1", "non-zero"),
    (lambda d: d["actuators"][0].update(joints={"knee": 1}), "actuators[0].joints.knee",
     "unknown joint 'knee'; joints of the arm are joint1, joint2"),
    (lambda d: d["actuators"][0].update(name="../x"), "actuators[0].name", "expected a name"),
    (lambda d: d["actuators"][1].update(name="shoulder"), "actuators[1].name", "used twice"),
    (lambda d: d["arm"].update(lengths="one"), "arm.lengths", "expected a list"),
    (lambda d: d["arm"].update(lengths=[1, -1]), "arm.lengths[1]", "positive"),
    (lambda d: d["arm"].update(masses=[1]), "arm.masses", "expected 2 masses"),
    (lambda d: d["arm"].update(type="snake"), "arm.type", "expected planar or urdf"),
    (lambda d: d.pop("arm"), "arm", "missing required key"),
    (lambda d: d.update(actuators=[]), "actuators", "at least 1"),
    (lambda d: d.update(seed=-1), "seed", "integer"),
    (lambda d: d.update(seed=1.5), "seed", "integer"),
    (lambda d: d["designs"][1].update(alignment=[[1, 0, 1]]), "designs[1].alignment",
     "expected 2 rows (one per joint: joint1, joint2), got 1"),
    (lambda d: d["designs"][1].update(alignment=[[1, 0], [0, 1]]), "designs[1].alignment",
     "expected 3 columns"),
    (lambda d: d["designs"][1].update(alignment=[[1, 0, 1], [0, 1]]), "designs[1].alignment", "equal length"),
    (lambda d: d["designs"][1].update(alignment={"bi": {"joint3": 1}}), "designs[1].alignment.bi.joint3",
     "unknown joint"),
    (lambda d: d["designs"][0].update(actuators=["shoulder"], limits={"shoulder": 1}), "designs[0]",
     "no actuator spans joint joint2; add an actuator on it"),
    (lambda d: d["designs"][0].update(actuators=["hip"]), "designs[0].actuators[0]", "unknown actuator 'hip'"),
    (lambda d: d["designs"][0].update(limits={"bi": 1}), "designs[0].limits.bi", "not one of this design"),
    (lambda d: d["designs"][1].update(c_comp=-1), "designs[1].c_comp", "positive number"),
    (lambda d: d["designs"][1].update(baseline=True), "designs[1].baseline", "only one"),
    (lambda d: d["designs"][1].update(baseline="yes"), "designs[1].baseline", "true or false"),
    (lambda d: d["postures"].update(type="spiral"), "postures[0].type", "expected one of sweep"),
    (lambda d: d["postures"]["sweep"].update(num=0), "postures[0].sweep.num", "from 1 to"),
    (lambda d: d["postures"]["sweep"].update(joint="joint7"), "postures[0].joint7", "unknown joint"),
    (lambda d: d["postures"].update(fixed={}), "postures[0].fixed", "no angle for joint joint1"),
    (lambda d: d.update(postures={"type": "list", "angles": [[30, 60, 90]]}), "postures[0].angles[0]",
     "expected 2 joint angles"),
    (lambda d: d.update(postures={"type": "random", "count": 3}), "postures[0].ranges.joint1",
     "no limits for joint joint1"),
    (lambda d: d.update(postures={"type": "grid", "axes": {"joint1": {"start": 0, "stop": 1, "num": 200},
                                                            "joint2": {"start": 0, "stop": 1, "num": 200}}}),
     "postures[0].axes", "more than the limit"),
    (lambda d: d["evaluate"].pop("payload_mass"), "evaluate.payload_mass", "IME needs a payload mass"),
    (lambda d: d["evaluate"].update(measures=["MFE", "MFE"]), "evaluate.measures", "twice"),
    (lambda d: d["evaluate"].update(measures=["XYZ"]), "evaluate.measures", "expected one of MFE"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_q"}}]),
     "optimize[0].objective.index", "expected one of w_v"),
    (lambda d: d.update(optimize=[{"name": "p", "budget": 10, "objective": {"measure": "MFE", "index": "w_v"}}]),
     "optimize[0].budget", "cannot be met"),
    (lambda d: d.update(optimize=[{"name": "p", "start": "nope", "objective": {"measure": "MFE",
                                                                                "index": "w_v"}}]),
     "optimize[0].start", "unknown design 'nope'"),
    (lambda d: d.update(optimize=[{"name": "p", "start": "base", "objective": {"measure": "MFE", "index": "w_v"}}]),
     "optimize[0].start", "a study with designs has no base (the actuators as given exist as base only in a study "
                          "without designs); add {name: base} to designs, or name one of: conventional"),
    (lambda d: d.update(optimize=[{"name": "p", "kind": "pareto", "objective": {"measure": "MFE",
                                                                                 "index": "w_v"}}]),
     "optimize[0].objectives", "two objectives"),
    (lambda d: d.update(optimize=[{"name": "p", "kind": "pareto", "objectives": [{"measure": "MFE", "index": "w_m"},
                                                                                  {"measure": "MFE", "index": "w_m"}]}]),
     "optimize[0].objectives", "the two objectives are the same"),
    (lambda d: d.update(optimize=[{"name": "p", "kind": "pareto",
                                   "objectives": [{"measure": "MFE", "index": "w_r", "c_comp": 1.0},
                                                  {"measure": "MFE", "index": "w_r", "c_comp": 1.5}]}]),
     "optimize[0].objectives", "the two objectives are the same but for c_comp, which does not change the order"),
    # keys a figure or the evaluation would ignore
    (lambda d: d.update(evaluate={"measures": ["MFE"], "payload_mass": 2.0}),
     "evaluate.payload_mass", "nothing in the study uses the IME"),
    (lambda d: d.update(figures=[{"kind": "capability", "measure": "MFE", "posture": [30, 90],
                                  "postures": [[0, 10]]}]),
     "figures[0].postures", "postures is used by postures figures, not by a capability figure"),
    (lambda d: d.update(figures=[{"kind": "indices", "measure": "MFE", "posture": [30, 90]}]),
     "figures[0].posture", "posture is used by capability and polytope3d figures, not by an indices figure"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"}}],
                        figures=[{"kind": "split", "measure": "MFE", "designs": ["case1"]}]),
     "figures[0].designs", "designs is used by capability, polytope3d, postures and indices figures"),
    # keys a problem or objective of this kind would ignore
    (lambda d: d.update(optimize=[{"name": "p", "points": 5, "objective": {"measure": "MFE", "index": "w_v"}}]),
     "optimize[0].points", "only used by problems of kind pareto"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_m", "c_comp": 2,
                                                              "representation": "polytope"}}]),
     "optimize[0].objective.c_comp", "the polytope representation does not use it"),
    (lambda d: d["evaluate"].update(singular="ignore"), "evaluate.singular",
     "expected one of error, skip, got 'ignore'"),
    (lambda d: d["evaluate"].update(singular=True), "evaluate.singular", "expected one of error, skip, got true"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"},
                                   "singular": "raise"}]),
     "optimize[0].singular", "expected one of error, skip, got 'raise'"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"},
                                   "solver": {"maxiter": 5}}]),
     "optimize[0].solver.maxiter", "unknown key; expected one of: name, starts, seed, max_iter, tol"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"},
                                   "solver": {"name": "ipopt"}}]),
     "optimize[0].solver.name", "expected one of auto, convex, cvxpy, nlp, got 'ipopt'"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"},
                                   "solver": {"max_iter": 0}}]),
     "optimize[0].solver.max_iter", "expected an integer from 1 to 100000, got 0"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"},
                                   "solver": {"max_iter": 2.5}}]),
     "optimize[0].solver.max_iter", "expected an integer"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"},
                                   "solver": {"tol": 0}}]),
     "optimize[0].solver.tol", "expected a number from 1e-14 to 0.01, got 0"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v"},
                                   "solver": {"starts": 0}}]),
     "optimize[0].solver.starts", "expected an integer from 1 to 1000, got 0"),
    (lambda d: d.update(postures={"type": "list", "angles": [[30, 0], [30, 180]]}, evaluate={"measures": ["MFE"],
                                                                                              "singular": "skip"}),
     "evaluate.singular", "every posture is singular"),
    (lambda d: d.update(optimize=[{"name": "p", "objective": {"measure": "MFE", "index": "w_v",
                                                              "weights": [1, 2, 3]}}]),
     "optimize[0].objective.weights", "expected 9 weights (one per posture), got 3"),
    (lambda d: d.update(figures=[{"kind": "capability", "measure": "MFE"}]), "figures[0].posture", "needs a posture"),
    (lambda d: d.update(figures=[{"kind": "capability", "measure": "MFE", "posture": [30, 60, 1]}]),
     "figures[0].posture", "expected 2 joint angles"),
    (lambda d: d.update(figures=[{"kind": "indices", "measure": "MFE", "designs": ["zz"]}]),
     "figures[0].designs[0]", "unknown design"),
])
def test_bad_values_name_the_key(mutate, key, match):
    e = _error(mutate)
    assert e.key == key, str(e)
    assert match in e.message, str(e)


@pytest.mark.parametrize("mutate, key, match", [
    (lambda d: d["arm"].update(tip_frame="hand"), "arm.tip_frame", "frame 'hand' is not in the URDF"),
    (lambda d: d["arm"].update(path="missing.urdf"), "arm.path", "URDF file not found"),
    (lambda d: d["arm"].update(robot="panda"), "arm.path", "exactly one of path"),
    (lambda d: d["arm"].update(gravity=[0, 0]), "arm.gravity", "at least 3"),
    (lambda d: d["arm"].update(task="wrench"), "arm.task", "expected one of planar, position, full"),
    (lambda d: d["actuators"][0].update(joints={"wrist": 1}), "actuators[0].joints.wrist", "unknown joint 'wrist'"),
    (lambda d: d["postures"].update(angles=[[0, 30, 200]]), "postures[0].angles[0][2]",
     "outside the limits of joint elbow"),
])
def test_urdf_errors(mutate, key, match):
    e = _error(mutate, URDF_BASE)
    assert e.key == key, str(e)
    assert match in e.message, str(e)


GRIPPER = Path(__file__).parent / "data" / "arm3_gripper.urdf"


def _gripper_study(locked):
    data = copy.deepcopy(URDF_BASE)
    data["arm"].update(path=str(GRIPPER), locked_joints=locked)
    return data


@pytest.mark.parametrize("locked", [{"finger_left_joint": 0.03, "finger_right_joint": 0.01},
                                    {"finger_left_joint": 0.03, "finger_right_joint": 0.01, "base_yaw": 30}],
                         ids=["fingers", "fingers-and-yaw"])
def test_locked_joints_are_held_and_removed(locked):
    """The reduced arm's Jacobian, mass matrix and gravity torques are the full model's rows and columns of the free
    joints, at the full configuration with the locked values (the fingers' mass rides on the arm)."""
    import pinocchio as pin

    data = _gripper_study(locked)
    if "base_yaw" in locked:
        data["actuators"] = data["actuators"][1:]
        data["postures"] = {"type": "list", "angles": [[30, 60], [-10, 100]]}
    rs = _resolve(data)
    free = [j for j in ("base_yaw", "shoulder", "elbow") if j not in locked]
    assert rs.arm.joint_names == tuple(free)
    full = pin.buildModelFromUrdf(str(GRIPPER))
    full.gravity = pin.Motion(np.array([0, 0, -9.81]), np.zeros(3))
    fd = full.createData()
    names = list(full.names)[1:]
    cols = [names.index(j) for j in free]
    pd = rs.arm.posture_data(rs.q)
    for p, q in enumerate(rs.q):
        arm_q = [np.deg2rad(locked["base_yaw"]), *q] if "base_yaw" in locked else list(q)
        qf = np.array(arm_q + [locked["finger_left_joint"], locked["finger_right_joint"]])
        J = pin.computeFrameJacobian(full, fd, qf, full.getFrameId("tool"), pin.LOCAL_WORLD_ALIGNED)[:3]
        M = pin.crba(full, fd, qf)
        G = pin.computeGeneralizedGravity(full, fd, qf)
        np.testing.assert_allclose(pd.J[p], J[:, cols], atol=1e-12)
        np.testing.assert_allclose(pd.M[p], M[np.ix_(cols, cols)], atol=1e-12)
        np.testing.assert_allclose(pd.gravity[p], G[cols], atol=1e-12)


@pytest.mark.parametrize("locked, key, match", [
    ({"thumb": 0.0}, "arm.locked_joints.thumb", "unknown joint 'thumb'"),
    ({"finger_left_joint": 0.1, "finger_right_joint": 0.0}, "arm.locked_joints.finger_left_joint",
     "value 0.1 m is outside the joint's limits [0, 0.04] m"),
    ({"finger_left_joint": 0.0, "finger_right_joint": 0.0, "elbow": 200}, "arm.locked_joints.elbow",
     "value 200 deg is outside the joint's limits [0, 150] deg"),
    ({"finger_left_joint": 0.0, "finger_right_joint": 0.0, "base_yaw": 0, "shoulder": 0, "elbow": 10},
     "arm.locked_joints", "arm3_gripper.urdf no movable joints"),
    # a finger left free is prismatic: its posture values would be read as degrees (a hostile tester's 0.5 m became
    # 0.0087 m), so it must be locked, in metres, before any actuator is asked for
    ({"finger_left_joint": 0.0}, "arm.path", "joint finger_right_joint is prismatic; a study's postures, joint ranges "
                                             "and waypoints are angles in degrees, so a prismatic joint must be "
                                             "locked at a length (arm.locked_joints: {finger_right_joint: <metres>})"),
    (None, "arm.path", "joint finger_left_joint is prismatic"),
])
def test_locked_joint_errors(locked, key, match):
    data = _gripper_study(locked)
    if locked is None:
        data["arm"].pop("locked_joints")
    e = _error(lambda d: None, data)
    assert e.key == key, str(e)
    assert match in e.message, str(e)


def test_panda_study_with_locked_fingers():
    """configs/robots/panda_tendon.yaml, where example-robot-data is installed (the robots extra; not in CI): the
    Panda without its fingers has 7 joints, and its tip Jacobian is the full model's at the locked finger values."""
    erd = pytest.importorskip("example_robot_data")
    import pinocchio as pin

    rs = load_study(CONFIGS / "robots" / "panda_tendon.yaml")
    assert rs.arm.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    full = erd.load("panda").model
    fd = full.createData()
    q = np.concatenate([rs.q[0], [0.02, 0.02]])
    J = pin.computeFrameJacobian(full, fd, q, full.getFrameId("panda_hand_tcp"), pin.LOCAL_WORLD_ALIGNED)[:3, :7]
    np.testing.assert_allclose(rs.arm.posture_data(rs.q[:1]).J[0], J, atol=1e-12)


def test_example_robot_data_missing_is_clear():
    pytest.importorskip  # noqa: B018 - documented: the package is optional
    try:
        import example_robot_data  # noqa: F401
        pytest.skip("example-robot-data is installed here")
    except ImportError:
        pass
    data = copy.deepcopy(URDF_BASE)
    data["arm"].pop("path")
    data["arm"]["robot"] = "panda"
    data["arm"]["tip_frame"] = "panda_hand"
    e = _error(lambda d: None, data)
    assert e.key == "arm.robot" and "example-robot-data" in e.message and "not installed" in e.message


def test_a_design_with_an_actuator_that_drives_no_joint_is_refused_saying_so():
    """A zero column read "capacity ... 0 is inf times smaller than shoulder's"."""
    data = copy.deepcopy(BASE)
    data["designs"][0]["alignment"] = [[1, 0], [1, 0]]  # conventional: shoulder, elbow; the elbow drives nothing
    e = _error(lambda d: None, data)
    assert e.key == "designs[0]" and "actuator elbow drives no joint in this design" in e.message


def test_a_figure_posture_beyond_the_range_of_angles_is_named_with_its_key_in_degrees():
    """It read "q must be joint angles within +-1e+06 rad ..., got 1.74533e+10": no key, and in radians."""
    data = copy.deepcopy(BASE)
    data["figures"] = [{"kind": "capability", "name": "f", "measure": "MFE", "posture": [1e12, 60]}]
    e = _error(lambda d: None, data)
    assert e.key == "figures[0].posture[0]" and "joint1 at 1e+12 deg is beyond the representable range" in e.message


def test_urdf_that_does_not_parse(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'></robot>")
    data = copy.deepcopy(URDF_BASE)
    data["arm"]["path"] = str(bad)
    e = _error(lambda d: None, data)
    assert e.key == "arm.path" and f"URDF {bad} does not parse" in e.message


def test_urdf_error_names_the_path_as_written(tmp_path):
    """Two models of one file name in two folders: the message names the one the study file names."""
    (tmp_path / "models" / "v2").mkdir(parents=True)
    (tmp_path / "models" / "v2" / "arm.urdf").write_text("<robot name='x'><link name='a'/>")
    data = copy.deepcopy(URDF_BASE)
    data["arm"]["path"] = "models/v2/arm.urdf"
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(data))
    with pytest.raises(StudyError) as info:
        load_study(study)
    assert info.value.key == "arm.path" and "URDF models/v2/arm.urdf does not parse" in info.value.message


@pytest.mark.parametrize("locked", [False, True])
def test_a_mimic_joint_is_refused_unless_it_is_locked(tmp_path, locked):
    """pinocchio's URDF reader drops <mimic>: the elbow that follows the shoulder moved on its own, silently."""
    text = URDF.read_text()
    joint = text.index('<joint name="elbow"')
    end = text.index("</joint>", joint)
    p = tmp_path / "mimic.urdf"
    p.write_text(text[:end] + '<mimic joint="shoulder" multiplier="1"/>' + text[end:])
    data = copy.deepcopy(URDF_BASE)
    data["arm"]["path"] = str(p)
    if locked:  # held still, the coupling does not matter
        data["arm"]["locked_joints"] = {"elbow": 30}
        data["actuators"] = data["actuators"][:2]
        data["postures"] = {"type": "list", "angles": [[0, 30]]}
        assert _resolve(data).arm.n_joints == 2
        return
    e = _error(lambda d: None, data)
    assert e.key == "arm.path" and "joint elbow mimics joint shoulder (<mimic>)" in e.message
    assert "arm.locked_joints" in e.message


def test_urdf_with_missing_meshes_loads(tmp_path):
    text = URDF.read_text().replace('<link name="tool"/>',
                                    '<link name="tool"><visual><geometry><mesh filename="package://nowhere/x.stl"/>'
                                    '</geometry></visual></link>')
    p = tmp_path / "mesh.urdf"
    p.write_text(text)
    data = copy.deepcopy(URDF_BASE)
    data["arm"]["path"] = str(p)
    rs = _resolve(data)
    assert rs.arm.n_joints == 3


def test_random_postures_seeded_within_ranges():
    data = copy.deepcopy(BASE)
    data["postures"] = {"type": "random", "count": 50, "ranges": {"joint1": [-10, 10], "joint2": [20, 160]}}
    a, b = _resolve(data), _resolve(data)
    np.testing.assert_array_equal(a.q, b.q)
    deg = np.rad2deg(a.q)
    assert deg[:, 0].min() >= -10 and deg[:, 0].max() <= 10
    assert deg[:, 1].min() >= 20 and deg[:, 1].max() <= 160
    data["seed"] = 1
    assert not np.array_equal(_resolve(data).q, a.q)


def test_random_postures_default_to_urdf_limits():
    data = copy.deepcopy(URDF_BASE)
    data["postures"] = {"type": "random", "count": 200}
    rs = _resolve(data)
    lo, hi = rs.arm.joint_limits
    assert np.all(rs.q >= lo) and np.all(rs.q <= hi)


def test_grid_and_list_postures():
    data = copy.deepcopy(BASE)
    data["postures"] = [{"type": "grid", "axes": {"joint1": {"start": 0, "stop": 90, "num": 3},
                                                  "joint2": {"start": 10, "stop": 170, "num": 4}}},
                        {"type": "list", "angles": [[30, 60], [30, 90]]}]
    rs = _resolve(data)
    assert rs.q.shape == (14, 2)
    np.testing.assert_allclose(np.rad2deg(rs.q[-2:]), [[30, 60], [30, 90]], rtol=1e-13)
    assert sorted(set(np.round(np.rad2deg(rs.q[:12, 0]), 9))) == [0, 45, 90]


def test_task_points_by_inverse_kinematics():
    data = copy.deepcopy(URDF_BASE)
    points = [[0.35, 0.1, 0.45], [0.45, 0.1, 0.35], [0.55, 0.1, 0.25]]
    data["postures"] = {"type": "task_points", "points": points, "initial": [10, 30, 60], "tolerance": 1e-8}
    rs = _resolve(data)
    tip = rs.arm.forward_kinematics(rs.q)
    np.testing.assert_allclose(tip, points, atol=1e-8)
    lo, hi = rs.arm.joint_limits
    assert np.all(rs.q >= lo) and np.all(rs.q <= hi)


def test_task_points_planar_arm():
    data = copy.deepcopy(BASE)
    data["postures"] = {"type": "task_points", "points": [[1.2, 0.8], [1.0, 1.0]], "initial": [10, 60]}
    rs = _resolve(data)
    from manipulability.paper import paper_arm

    np.testing.assert_allclose(paper_arm().forward_kinematics(rs.q), [[1.2, 0.8], [1.0, 1.0]], atol=1e-6)


def test_unreachable_task_point():
    data = copy.deepcopy(BASE)
    data["postures"] = {"type": "task_points", "points": [[3.0, 0.0]]}
    e = _error(lambda d: None, data)
    assert e.key == "postures[0].points[0]" and "did not reach" in e.message


def test_every_unreachable_task_point_is_named_at_once():
    """Only the first unreachable point was named; the paper arm (l1 = l2 = 1 m) reaches radii from 0 to 2 m, so
    points at 2.5, 3.2 and 5 m from the shoulder cannot be met and the others can."""
    data = copy.deepcopy(BASE)
    points = [[1.2, 0.8], [2.5, 0.0], [1.0, 1.0], [0.0, 3.2], [-4.0, 3.0]]
    data["postures"] = {"type": "task_points", "points": points}
    e = _error(lambda d: None, data)
    far = [i for i, pt in enumerate(points) if np.hypot(*pt) > 2.0]
    assert [k for k, _ in e.problems] == [f"postures[0].points[{i}]" for i in far]
    assert all("did not reach" in m for _, m in e.problems)


def test_reduced_mode_shrinks_postures_and_starts():
    data = copy.deepcopy(BASE)
    data["postures"]["sweep"]["num"] = 179
    data["optimize"] = [{"name": "p", "budget": 2, "objective": {"measure": "MFE", "index": "w_v"},
                         "solver": {"starts": 16}}]
    full, small = _resolve(data), _resolve(data, reduced=True)
    assert full.q.shape[0] == 179 and small.q.shape[0] == 5
    np.testing.assert_array_equal(small.q[[0, -1]], full.q[[0, -1]])
    assert full.problems[0].starts == 16 and small.problems[0].starts == REDUCED_STARTS < 16


def test_every_config_loads():
    paths = sorted(CONFIGS.glob("*.yaml"))
    assert len(paths) >= 6
    for p in paths:
        rs = load_study(p)
        text = p.read_text()
        assert text.startswith("#") and "Question" in text.split("\n\n")[0], f"{p.name} lacks its question"
        assert rs.q.shape[0] >= 1 and rs.baseline is not None


def test_singular_skip_drops_postures_before_anything_runs():
    """evaluate.singular: skip drops theta2 = 0 and 180 deg (and only those) from the postures, keeps the posture
    sets (an all-singular set stays, empty), remembers where the dropped ones were, restricts the per-posture
    weights to the kept postures, and passes skip on to every problem; a problem can override it."""
    data = copy.deepcopy(BASE)
    data["postures"] = [{"type": "sweep", "fixed": {"joint1": 30}, "sweep": {"joint": "joint2", "start": 0,
                                                                              "stop": 180, "num": 5}},
                        {"type": "list", "angles": [[10, 180]]},
                        {"type": "list", "angles": [[20, 90], [40, 1e-12]]}]
    weights = [1, 2, 3, 4, 5, 6, 7, 8]
    data["optimize"] = [{"name": "p", "objective": {"measure": "MFE", "index": "w_v", "weights": weights}},
                        {"name": "e", "objective": {"measure": "MFE", "index": "w_v"}, "singular": "error"}]
    keep = _resolve(data)
    data["evaluate"]["singular"] = "skip"
    rs = _resolve(data)
    dropped = [0, 4, 5, 7]  # (30, 0), (30, 180), (10, 180), (40, 1e-12) deg
    kept = [1, 2, 3, 6]
    assert keep.q.shape == (8, 2) and keep.skipped_index.size == 0
    np.testing.assert_array_equal(rs.skipped_index, dropped)
    np.testing.assert_array_equal(rs.skipped_q, keep.q[dropped])
    np.testing.assert_array_equal(rs.q, keep.q[kept])
    assert [p.q.shape[0] for p in rs.posture_sets] == [3, 0, 1]
    np.testing.assert_array_equal(rs.problems[0].objectives[0].weights, np.array(weights, dtype=float)[kept])
    assert [p.singular for p in rs.problems] == ["skip", "error"]
    assert [p.api_singular for p in rs.problems] == ["skip", "raise"]
    assert [p.singular for p in keep.problems] == ["error", "error"]
    assert rs.content_hash != keep.content_hash


def test_check_names_the_problems_of_every_design_problem_at_once(tmp_path):
    """Problems found when the design problems are planned (a budget the bounds cannot meet, overlapping ties, a
    topology listed twice) came one per run of check: four mistakes took four runs."""
    o = {"measure": "MFE", "index": "w_m"}
    data = copy.deepcopy(BASE)
    data["optimize"] = [
        {"name": "a", "budget": 1000, "objective": o},
        {"name": "b", "ties": [["shoulder", "elbow"], ["elbow", "bi"]], "objective": o},
        {"name": "c", "kind": "topologies", "topologies": ["conventional", "conventional"], "objective": o},
    ]
    path = tmp_path / "three_mistakes.yaml"  # named, not written: the errors come from planning the problems
    with pytest.raises(StudyError) as err:
        resolve_study(validate_study(data), source=path)
    keys = [k for k, _ in err.value.problems]
    assert keys == ["optimize[0].budget", "optimize[1]", "optimize[2].topologies[1]"], err.value.problems


def test_a_wrong_value_does_not_hide_a_key_of_the_wrong_kind():
    """A problem with an invalid objective value and keys its kind would ignore, and a figure with an invalid measure
    and a key its kind would ignore: every problem in one round of check. The kind checks ran only once every value
    was valid, so such a file took two or three rounds."""
    data = copy.deepcopy(BASE)
    data["optimize"] = [{"name": "p1", "budget": 3, "points": 5, "topologies": ["case1"],
                         "objective": {"measure": "MFE", "index": "w_m", "representation": "polytope",
                                       "c_comp": 2}},
                        {"name": "s", "kind": "sizing", "candidates": ["case1"], "budget": -1,
                         "requirements": {"task_sets": [{"measure": "MFE", "box": [1, 1]}]}}]
    data["figures"] = [{"kind": "indices", "measure": "XYZ", "posture": [30, 90]}]
    with pytest.raises(StudyError) as err:
        validate_study(data)
    keys = {k for k, _ in err.value.problems}
    assert {"optimize[0].objective.c_comp", "optimize[0].points", "optimize[0].topologies", "optimize[1].budget",
            "figures[0].measure", "figures[0].posture"} <= keys, err.value.problems
    messages = dict(err.value.problems)
    assert "only used by problems of kind pareto" in messages["optimize[0].points"]
    assert "posture is used by capability and polytope3d figures" in messages["figures[0].posture"]


def test_an_invalid_value_is_not_compared_by_the_kind_checks():
    """`measure: mfe` with `unextended: true` on a capability figure: the kind check read the invalid 'mfe' and said
    unextended ellipses need the MFE, an error that goes away once the measure is fixed. One problem only."""
    data = copy.deepcopy(BASE)
    data["figures"] = [{"kind": "capability", "measure": "mfe", "posture": [30, 60], "unextended": True}]
    with pytest.raises(StudyError) as err:
        validate_study(data)
    assert [k for k, _ in err.value.problems] == ["figures[0].measure"], err.value.problems


def test_unreachable_points_of_every_posture_set_are_named_at_once():
    """The first posture set that failed stopped the others: unreachable points of a second set came a round of
    check later. The paper arm reaches radii up to 2 m."""
    data = copy.deepcopy(BASE)
    data["postures"] = [{"type": "task_points", "points": [[1.2, 0.8], [2.5, 0.0]]},
                        {"type": "list", "angles": [[30, 60]]},
                        {"type": "task_points", "points": [[0.0, 3.2], [1.0, 1.0]]}]
    e = _error(lambda d: None, data)
    assert [k for k, _ in e.problems] == ["postures[0].points[1]", "postures[2].points[0]"]
