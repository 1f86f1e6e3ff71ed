"""Faults of the study loader found by a tester: each bad input is refused by the loader (``actdesign check``) with one
line naming the key, and a batch rerun sees every file a study reads."""

from __future__ import annotations

import hashlib
import json
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from optimize.study.errors import StudyError
from optimize.study.loader import load_study
from optimize.study.resolve import RESULTS_SCHEMA, resolve_payload, study_payload

CONFIGS = Path(__file__).resolve().parent.parent / "configs"

PLANAR = "arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5], gravity: 9.81}\n"
THREE = """actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 10, bounds: [0, 30]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 10, bounds: [0, 30]}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {value: 10, bounds: [0, 30]}}
"""
TABLE_STUDY = """name: tab
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5], gravity: 0}
actuators:
  - {name: bi, table: {file: arms.csv}, limit: {lower: 0, upper: 500}}
  - {name: tri, table: {file: arms.csv}, limit: {lower: 0, upper: 500}}
  - {name: motor, joints: {joint1: 1, joint2: 0.5}, limit: 20}
postures: {type: list, angles: [[10, 40], [45, 90]]}
evaluate: {measures: [MFE], representations: [polytope]}
"""
TRAJECTORY_STUDY = """name: traj
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 1}
  - {name: elbow, joints: {joint2: 1}, limit: 1}
designs:
  - {name: conventional, actuators: [shoulder, elbow], baseline: true}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: size
    kind: sizing
    candidates: [conventional]
    requirements:
      trajectories:
        - {name: move, file: move.csv}
"""
MOVE_CSV = "t,q1,q2,qdot1,qdot2,qddot1,qddot2\n0,0.5,1,0,0,50,50\n0.1,0.5,1.1,0,0,50,50\n"
URDF_STUDY = """name: u
arm: {type: urdf, path: %s, tip_frame: tip, task: planar, gravity: [0, -9.81, 0]}
actuators:
  - {name: m1, joints: {joint1: 1}, limit: 1}
  - {name: m2, joints: {joint2: 1}, limit: 1}
postures: {type: list, angles: [[30, 60]]}
evaluate: {measures: [MFE, DME]}
"""


def _table_csv(a_bi=(0.03, 0.01, 0.025, 0.015), a_tri=(-0.02, 0.0, -0.03, -0.01)) -> str:
    """A moment-arm table at the postures (10, 40) and (45, 90) deg: bi's and tri's moment arms about both joints."""
    q = np.deg2rad([[10, 40], [45, 90]]).tolist()
    rows = [",".join(repr(float(v)) for v in (*q[p], a_bi[2 * p], a_bi[2 * p + 1], a_tri[2 * p], a_tri[2 * p + 1]))
            for p in range(2)]
    return "q1,q2,A1:bi,A2:bi,A1:tri,A2:tri\n" + "\n".join(rows) + "\n"


def _urdf(mass1: str = "1.0", inertia1: str = 'ixx="1e-12"', limits1: tuple[str, str] = ("-3.2", "3.2")) -> str:
    """A 2-link planar arm of unit links; link1's mass and first inertia component and joint1's limits as given."""
    return f"""<?xml version="1.0"?>
<robot name="planar_arm">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.5 0 0"/><mass value="{mass1}"/>
      <inertia {inertia1} ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.0833"/></inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0.0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="{limits1[0]}" upper="{limits1[1]}" effort="100" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.5 0 0"/><mass value="0.5"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="0.0417" iyz="0" izz="0.0417"/></inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="1.0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/><child link="tip"/><origin xyz="1.0 0 0"/>
  </joint>
</robot>
"""


def _write(tmp_path: Path, text: str, **files: str) -> Path:
    for name, content in files.items():
        (tmp_path / name).write_text(content)
    p = tmp_path / "study.yaml"
    p.write_text(text)
    return p


def _refused(path: Path, key: str, *words: str) -> str:
    with pytest.raises(StudyError) as info:
        load_study(path)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert info.value.key == key, msg
    for w in words:
        assert w in msg, msg
    return msg


# -- A3: the content hash covers every file the study reads ------------------------------------------------------------
def test_hash_follows_a_moment_arm_table(tmp_path):
    p = _write(tmp_path, TABLE_STUDY, **{"arms.csv": _table_csv()})
    before = load_study(p).content_hash
    assert load_study(p).content_hash == before  # same bytes, same hash
    (tmp_path / "arms.csv").write_text(_table_csv(a_bi=(0.03, 0.01, 0.02, 0.015)))
    changed = load_study(p).content_hash
    assert changed != before
    (tmp_path / "arms.csv").write_text(_table_csv())
    assert load_study(p).content_hash == before


def test_hash_follows_a_trajectory_file(tmp_path):
    p = _write(tmp_path, TRAJECTORY_STUDY, **{"move.csv": MOVE_CSV})
    before = load_study(p).content_hash
    (tmp_path / "move.csv").write_text(MOVE_CSV.replace("0.1,0.5,1.1", "0.1,0.5,1.2"))
    assert load_study(p).content_hash != before


def test_hash_of_a_study_without_files_is_unchanged():
    """A study that reads no file hashes as the documented document did before files were hashed: results schema,
    package version, name, reduced flag, the validated study and the (absent) URDF digest."""
    rs = load_study(CONFIGS / "paper_case1_vs_case2.yaml")
    doc = {"results_schema": RESULTS_SCHEMA, "actdesign": version("actdesign"), "name": rs.name, "reduced": False,
           "study": rs.study.model_dump(mode="json"), "urdf_sha256": None}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
    assert rs.content_hash == hashlib.sha256(text.encode()).hexdigest()


# -- B1: a worker rebuilds a study with a trajectory file -------------------------------------------------------------
def test_payload_round_trip_of_a_trajectory_file(tmp_path):
    p = _write(tmp_path, TRAJECTORY_STUDY, **{"move.csv": MOVE_CSV})
    rs = load_study(p)
    again = resolve_payload(study_payload(rs))
    assert again.content_hash == rs.content_hash
    req = again.problems[0].sizing.requirements[0]
    np.testing.assert_allclose(req.times, [0.0, 0.1], atol=0)


def test_payload_still_refuses_space_with_a_file(tmp_path):
    p = _write(tmp_path, TRAJECTORY_STUDY.replace("file: move.csv}", "file: move.csv, space: joint}"),
               **{"move.csv": MOVE_CSV})
    with pytest.raises(StudyError, match="space belongs to a waypoint path"):
        load_study(p)


# -- A4, B5: URDF inertials ----------------------------------------------------------------------------------------
def test_urdf_inertial_that_does_not_parse(tmp_path):
    p = _write(tmp_path, URDF_STUDY % "n.urdf", **{"n.urdf": _urdf(mass1="heavy")})
    _refused(p, "arm.path", "n.urdf", "heavy", "link1")


@pytest.mark.parametrize("mass, shown", [("-1", "-1 kg"), ("1e300", "1e+300 kg"), ("1e-300", "1e-300 kg")])
def test_urdf_mass_outside_the_range(tmp_path, mass, shown):
    p = _write(tmp_path, URDF_STUDY % "m.urdf", **{"m.urdf": _urdf(mass1=mass)})
    _refused(p, "arm.path", "m.urdf", "link link1", shown, "1e-06 to 1e+06 kg")


@pytest.mark.parametrize("inertia, shown", [('ixx="-1"', "ixx = -1"), ('ixx="1e300"', "ixx = 1e+300")])
def test_urdf_inertia_outside_the_range(tmp_path, inertia, shown):
    p = _write(tmp_path, URDF_STUDY % "m.urdf", **{"m.urdf": _urdf(inertia1=inertia)})
    _refused(p, "arm.path", "link link1", shown)


def test_urdf_massless_link_still_loads(tmp_path):
    p = _write(tmp_path, URDF_STUDY % "z.urdf", **{"z.urdf": _urdf(mass1="0")})
    rs = load_study(p)
    assert rs.arm.n_joints == 2


def test_urdf_crossed_joint_limits_name_the_joint(tmp_path):
    p = _write(tmp_path, URDF_STUDY % "b.urdf", **{"b.urdf": _urdf(limits1=("3", "-3"))})
    msg = _refused(p, "arm.path", "joint joint1", "crossed limits", "lower 3 rad > upper -3 rad")
    assert "30 deg" not in msg


# -- B4: file names the OS refuses ---------------------------------------------------------------------------------
LONG = "a" * 300


def test_urdf_file_name_too_long(tmp_path):
    _refused(_write(tmp_path, URDF_STUDY % f"{LONG}.urdf"), "arm.path", "cannot read URDF file",
             f"{len(LONG) + len('.urdf')} characters")


def test_urdf_file_name_with_nul(tmp_path):
    _refused(_write(tmp_path, URDF_STUDY % '"a\\0.urdf"'), "arm.path", "NUL character")


def test_table_file_name_too_long(tmp_path):
    _refused(_write(tmp_path, TABLE_STUDY.replace("arms.csv", f"{LONG}.csv")), "actuators[0].table.file",
             "cannot read moment-arm table file")


def test_trajectory_file_name_too_long(tmp_path):
    _refused(_write(tmp_path, TRAJECTORY_STUDY.replace("move.csv", f"{LONG}.csv")),
             "optimize[0].requirements.trajectories[0].file", "cannot read trajectory file")


# -- B6: what run refused, check refuses ---------------------------------------------------------------------------
def test_objective_direction_of_the_wrong_length(tmp_path):
    text = ("name: base\n" + PLANAR + THREE + "postures: {type: list, angles: [[30, 60], [30, 90]]}\n"
            "evaluate: {measures: [MFE, DME]}\noptimize:\n  - {name: p, objective: {measure: MFE, index: support, "
            "representation: polytope, direction: [1, 0, 0]}}\n")
    _refused(_write(tmp_path, text), "optimize[0].objective.direction", "expected 2 components", "got 3")


def test_same_topology_twice(tmp_path):
    text = ("name: base\n" + PLANAR + THREE + "postures: {type: list, angles: [[30, 60], [30, 90]]}\n"
            "evaluate: {measures: [MFE, DME]}\ndesigns:\n  - {name: d1}\noptimize:\n  - {name: t, kind: topologies, "
            "topologies: [d1, d1], objective: {measure: MFE, index: w_m}}\n")
    _refused(_write(tmp_path, text), "optimize[0].topologies[1]", "d1", "topologies[0]")


def test_table_of_zero_moment_arms(tmp_path):
    p = _write(tmp_path, TABLE_STUDY, **{"arms.csv": _table_csv(a_bi=(0.0, 0.0, 0.0, 0.0))})
    _refused(p, "actuators[0].table.file", "column bi", "zero")


def test_table_of_huge_moment_arms(tmp_path):
    p = _write(tmp_path, TABLE_STUDY, **{"arms.csv": _table_csv(a_tri=(-0.02, 0.0, -1e300, -0.01))})
    _refused(p, "actuators[1].table.file", "column tri", "1e+300", "joint1")


def test_one_link_planar_arm(tmp_path):
    """A 1-link planar arm has a 2-row task and one joint: its Jacobian has rank 1 < 2 at every posture."""
    from manipulability.arms.planar import PlanarArm

    J = PlanarArm([1.0], [1.0]).posture_data(np.deg2rad([[30.0], [60.0]])).J
    assert all(np.linalg.matrix_rank(j) == 1 for j in J)
    text = ("name: one_link\narm: {type: planar, lengths: [1.0], masses: [1.0]}\nactuators:\n"
            "  - {name: m, joints: {joint1: 1}, limit: {value: 1, bounds: [0, 2]}}\n"
            "postures: {type: list, angles: [[30], [60]]}\nevaluate: {measures: [MFE]}\n")
    _refused(_write(tmp_path, text), "arm.lengths", "at least 2 links")


@pytest.mark.parametrize("problem", ["", "optimize:\n  - {name: best, budget: 30, objective: {measure: MFE, index: "
                                         "w_m, representation: polytope, aggregate: mean}}\n"])
def test_posture_angle_beyond_the_representable_range(tmp_path, problem):
    text = ("name: base\n" + PLANAR + THREE + "postures: {type: list, angles: [[30, 60], [1e8, 90]]}\n"
            "evaluate: {measures: [MFE]}\n" + problem)
    _refused(_write(tmp_path, text), "postures[0].angles[1][0]", "1e+08 deg", "joint1")


@pytest.mark.parametrize("posture, singular", [([30, 0], True), ([30, 180], True), ([30, 60], False)])
def test_a_capability_figure_at_a_singular_posture_is_refused_at_load(tmp_path, posture, singular):
    """A figure at theta2 = 0 failed the whole run after every design problem ('the MFE set is unbounded'); the
    2-link arm's Jacobian has det = l1 l2 sin(theta2), zero there."""
    text = f"""\
name: fig
arm: {{type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}}
actuators:
  - {{name: shoulder, joints: {{joint1: 1}}, limit: 1}}
  - {{name: elbow, joints: {{joint2: 1}}, limit: 1}}
postures: {{type: list, angles: [[30, 60]]}}
evaluate: {{measures: [MFE]}}
figures:
  - {{kind: capability, measure: MFE, posture: {posture}}}
"""
    path = _write(tmp_path, text)
    if singular:
        with pytest.raises(StudyError, match=r"figures\[0\]\.posture: the posture .* deg is singular"):
            load_study(path)
    else:
        assert load_study(path).study.figures[0].posture == posture


def test_a_muscle_path_on_one_body_is_refused_naming_its_key(tmp_path):
    """Both points on body 1: the path's length never changes, its moment arm is 0 about every joint, and it was
    counted as a quarter of the total output."""
    text = """\
name: idle_muscle
arm: {type: planar, lengths: [0.3, 0.25], masses: [2.0, 1.5], gravity: 9.81}
actuators:
  - {name: m1, line: {origin: {body: 0, point: [-0.04, 0.05]}, insertion: {body: 1, point: [0.1, 0.012]}},
     limit: {lower: 0, upper: 800}}
  - {name: m2, line: {origin: {body: 0, point: [0.04, -0.05]}, insertion: {body: 1, point: [0.1, -0.012]}},
     limit: {lower: 0, upper: 800}}
  - {name: m3, line: {origin: {body: 1, point: [0.2, 0.015]}, insertion: {body: 2, point: [0.03, 0.008]}},
     limit: {lower: 0, upper: 600}}
  - {name: m4, line: {origin: {body: 1, point: [0.1, -0.015]}, insertion: {body: 2, point: [-0.02, -0.01]}},
     limit: {lower: 0, upper: 600}}
  - {name: idle, line: {origin: {body: 1, point: [0.0, 0.05]}, insertion: {body: 1, point: [0.1, 0.012]}},
     limit: {lower: 0, upper: 600}}
postures: {type: list, angles: [[30, 60], [10, 90]]}
evaluate: {measures: [MFE], representations: [polytope]}
"""
    with pytest.raises(StudyError, match=r"actuators\[4\].*path of idle has a zero moment arm about every joint"):
        load_study(_write(tmp_path, text))
