"""Inputs that validate but cannot be computed (issue 11), through a real ``actdesign`` process.

* extreme but finite numbers are refused when the study is loaded (exit 2, one line naming the key and the
  representable range of ``optimize.study.schema.RANGES``), and numbers at the ends of those ranges compute finite
  results that follow the physics (force scales as 1 / length);
* results.json never holds a NaN or Infinity token: an undefined value is ``null``, listed under ``undefined`` with
  a note;
* a grid whose posture count overflows 64 bits, a random set of 10^30 postures, an IK posture set that would run for
  hours, a 5,000-link URDF and a 9 MB URDF are refused before the work (or the allocation) is done;
* YAML merge keys work, and their misuse is one line;
* names with a trailing newline are refused, control characters are escaped and echoed input is capped.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
import yaml
from cli_support import ACTDESIGN, cli_env

from optimize.study.loader import parse_yaml, validate_study
from optimize.study.resolve import MAX_URDF_JOINTS, check_urdf_size
from optimize.study.schema import MAX_CAPACITY_SPREAD, RANGES
from optimize.study.serialize import NonFiniteError, dumps, null_non_finite

HANG_GUARD_S = 300  # a hang guard only: a loaded 2-core machine takes seconds to start a process

BASE = """\
name: extremes
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5], gravity: 0.0}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 0.5, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 0.5, bounds: [0, 2]}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {value: 1, bounds: [0, 2]}}
designs:
  - {name: conventional, actuators: [shoulder, elbow], limits: {shoulder: 1, elbow: 1}, baseline: true}
  - {name: case2, limits: {shoulder: 0.5, elbow: 0.5, bi: 1}, c_comp: sqrt(2)}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE, DME, IME], payload_mass: 0.5}
optimize:
  - {name: split, start: case2, budget: 2, objective: {measure: MFE, index: w_m, c_comp: sqrt(2)}}
"""


def _study(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _edit(path: list, value) -> str:
    data = yaml.safe_load(BASE)
    cur = data
    for p in path[:-1]:
        cur = cur[p]
    cur[path[-1]] = value
    return yaml.safe_dump(data)


def _actdesign(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(ACTDESIGN + args, capture_output=True, text=True, env=cli_env(), cwd=cwd,
                          timeout=HANG_GUARD_S)


def _refused(proc: subprocess.CompletedProcess, key: str | None, *words: str) -> str:
    """The one stderr line of a refused study, checked: exit 2, one line, no traceback, the key and the words."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    assert proc.stderr.endswith("\n") and proc.stderr.count("\n") == 1, proc.stderr[:500]
    line = proc.stderr.strip()
    assert line.startswith("actdesign: ")
    if key is not None:
        assert f": {key}: " in line, line
    for w in words:
        assert w.lower() in line.lower(), (w, line)
    return line


def _strict_json(text: str) -> dict:
    """results.json parsed refusing NaN and Infinity tokens (Python's json accepts them by default)."""
    def refuse(token):
        raise AssertionError(f"results.json holds the token {token}")
    return json.loads(text, parse_constant=refuse)


# ---- 1. extreme numbers ----------------------------------------------------------------------------------------
EXTREMES = [
    (["arm", "lengths", 0], 1e-300, "arm.lengths[0]", ["link length", "1e-06 to 1000 m"]),
    (["arm", "lengths", 1], 1e300, "arm.lengths[1]", ["magnitude at most"]),
    (["arm", "masses", 1], 1e-300, "arm.masses[1]", ["mass", "1e-06 to 1e+06 kg"]),
    (["arm", "gravity"], 1e6, "arm.gravity", ["gravitational", "1000 m/s^2"]),
    (["designs", 1, "limits", "bi"], 5e-324, "designs[1].limits.bi", ["actuator limit", "1e-06 to 1e+06"]),
    (["designs", 1, "limits", "bi"], 1e-300, "designs[1].limits.bi", ["actuator limit"]),
    (["actuators", 2, "joints", "joint2"], 1e-300, "actuators[2].joints.joint2", ["coefficient", "1e-06 to 1000"]),
    (["actuators", 2, "joints", "joint2"], 1e300, "actuators[2].joints.joint2", ["magnitude at most"]),
    (["optimize", 0, "budget"], 1e-300, "optimize[0].budget", ["budget", "1e-06 to 1e+08"]),
    (["evaluate", "payload_mass"], 1e-300, "evaluate.payload_mass", ["mass", "1e-06 to 1e+06 kg"]),
    (["designs", 1, "c_comp"], 1e-300, "designs[1].c_comp", ["c_comp", "0.001 to 1000"]),
    (["actuators", 0, "limit", "bounds"], [0, 1e11], "actuators[0].limit.bounds", ["limit bound", "0 to 1e+06"]),
    (["arm", "lengths"], [1e-6, 1.0], "arm.lengths", ["within a factor of 1000"]),
    (["arm", "masses"], [1e-6, 1e6], "arm.masses", ["within a factor of 10000"]),
    # in range one by one, but the bi-articular actuator's capacity is 1e8 times below the others'
    (["designs", 1, "limits"], {"shoulder": 100, "elbow": 100, "bi": 1e-6}, "designs[1]",
     ["capacity", f"at most {MAX_CAPACITY_SPREAD:g}"]),
]


@pytest.mark.parametrize("path,value,key,words", EXTREMES, ids=[e[2] + "=" + str(e[1]) for e in EXTREMES])
def test_extreme_numbers_are_refused_at_load(tmp_path, path, value, key, words):
    study = _study(tmp_path, _edit(path, value))
    _refused(_actdesign(["check", str(study)], tmp_path), key, *words)


def test_the_ranges_lie_inside_the_librarys():
    """A study in range never meets the library's own (wider) refusals."""
    from manipulability.vocabulary import C_COMP_RANGE, PAYLOAD_RANGE
    from optimize.design_space import BUDGET_RANGE
    for name, lib in (("mass", PAYLOAD_RANGE), ("c_comp", C_COMP_RANGE), ("budget", BUDGET_RANGE)):
        assert lib[0] <= RANGES[name].lo and RANGES[name].hi <= lib[1], name


def _run(tmp_path: Path, text: str, name: str) -> dict:
    out = tmp_path / f"out_{name}"
    proc = _actdesign(["run", str(_study(tmp_path, text, f"{name}.yaml")), "--out", str(out), "--no-figures"],
                      tmp_path)
    assert proc.returncode == 0, proc.stderr
    return _strict_json((out / "results.json").read_text())


def test_numbers_at_the_ends_of_the_ranges_compute_finite_results(tmp_path):
    """Links of 1 um (the lower end) against links of 1 m: every index is finite and the MFE force indices scale
    as 1 / length (f = J^-T tau, J proportional to the lengths), w_v as 1 / length^2 (an area)."""
    data = yaml.safe_load(BASE)
    data["evaluate"] = {"measures": ["MFE"], "representations": ["ellipsoid", "polytope"]}
    data["optimize"] = []
    unit = _run(tmp_path, yaml.safe_dump(data), "metre")
    data["arm"].update(lengths=[1e-6, 1e-6], masses=[1e-6, 1e-6])
    micro = _run(tmp_path, yaml.safe_dump(data), "micro")
    assert micro["undefined"] == [] and unit["undefined"] == []
    for design in ("conventional", "case2"):
        for rep in ("ellipsoid", "polytope"):
            a, b = unit["indices"][design]["MFE"][rep], micro["indices"][design]["MFE"][rep]
            for w, power in (("w_m", 1), ("w_v", 2)):
                for x, y in zip(a[w]["values"], b[w]["values"]):
                    assert math.isfinite(y)
                    assert y == pytest.approx(x * 1e6**power, rel=1e-6), (design, rep, w)


def test_an_undefined_ratio_is_null_with_a_note(tmp_path):
    """Under gravity 1000 m/s^2 (the upper end) the baseline's exact force set has no inradius at any posture: the
    ratio to its mean is 0/0, written as null, listed under undefined and said in a note and in report.md."""
    data = yaml.safe_load(BASE)
    data["arm"]["gravity"] = 1000.0
    data["evaluate"] = {"measures": ["MFE"], "representations": ["polytope"]}
    data["optimize"] = []
    out = tmp_path / "out"
    proc = _actdesign(["run", str(_study(tmp_path, yaml.safe_dump(data))), "--out", str(out), "--no-figures"],
                      tmp_path)
    assert proc.returncode == 0, proc.stderr
    text = (out / "results.json").read_text()
    doc = _strict_json(text)
    base = doc["indices"]["conventional"]["MFE"]["polytope"]["w_m"]
    assert base["mean"] == 0.0 and base["ratio"] is None
    assert "indices.conventional.MFE.polytope.w_m.ratio" in doc["undefined"]
    assert all(p.endswith(".ratio") for p in doc["undefined"])
    note = [n for n in doc["notes"] if "written as null" in n]
    assert note and f"{len(doc['undefined'])} value(s)" in note[0]
    assert "written as null" in (out / "report.md").read_text()


def test_dumps_refuses_nan_and_null_non_finite_says_where():
    with pytest.raises(NonFiniteError, match=r"a\.b\[1\]"):
        dumps({"a": {"b": [1.0, float("nan")]}})
    with pytest.raises(NonFiniteError, match="inf"):
        dumps([float("inf")])
    clean, paths = null_non_finite({"a": {"b": [1.0, float("nan")]}, "c": -math.inf, "d": 2.0})
    assert clean == {"a": {"b": [1.0, None]}, "c": None, "d": 2.0}
    assert paths == ["a.b[1]", "c"]
    assert "NaN" not in dumps(clean) and json.loads(dumps(clean)) == clean


# ---- 2. posture counts ---------------------------------------------------------------------------------------------
def test_a_grid_whose_count_overflows_is_refused_before_allocating(tmp_path):
    n = 16
    actuators = "\n".join(f"  - {{name: m{i}, joints: {{joint{i}: 1}}, limit: 1}}" for i in range(1, n + 1))
    axes = "\n".join(f"    joint{i}: {{start: 0, stop: 90, num: 16}}" for i in range(1, n + 1))
    text = (f"arm: {{type: planar, lengths: {[1] * n}, masses: {[1] * n}}}\nactuators:\n{actuators}\n"
            f"postures:\n  type: grid\n  axes:\n{axes}\nevaluate: {{measures: [MFE]}}\n")
    line = _refused(_actdesign(["check", str(_study(tmp_path, text))], tmp_path), "postures[0].axes",
                    "limit of 20000")
    assert f"{16**16} postures" in line  # the exact count, not a wrapped 64-bit one


def test_a_random_count_of_10_to_the_30_is_refused_briefly(tmp_path):
    study = _study(tmp_path, _edit(["postures"], {"type": "random", "count": 10**30,
                                                  "ranges": {"joint1": [0, 90], "joint2": [1, 179]}}))
    line = _refused(_actdesign(["check", str(study)], tmp_path), "postures[0].count", "from 1 to 20000")
    assert len(line) < 300


# ---- 3. inverse kinematics stays bounded ---------------------------------------------------------------------------
def test_check_of_a_slow_ik_posture_set_ends_with_the_budget(tmp_path):
    """2,000 reachable points that alternate across the workspace, with the heaviest damping: each converges, in
    about 6,000 iterations, so all of them would take hours; check stops at the study's IK budget with one line."""
    data = yaml.safe_load(BASE)
    points = [[1.5, 0.0] if k % 2 else [0.0, 1.5] for k in range(2000)]  # fresh lists: no YAML aliases
    data["postures"] = {"type": "task_points", "points": points, "initial": [10, 20], "tolerance": 1e-9,
                        "max_iterations": 10000, "damping": 10}
    data["optimize"] = []
    line = _refused(_actdesign(["check", str(_study(tmp_path, yaml.safe_dump(data)))], tmp_path), None,
                    "budget of 50000 iterations")
    assert "postures[0].points[" in line


@pytest.mark.parametrize("point", [[2.0, 0.0], [0.0, 0.0], [0.0, -2.0]])
def test_a_task_point_on_the_workspace_boundary_is_refused(tmp_path, point):
    """The paper's arm reaches (2, 0) only stretched and (0, 0) only folded: IK met them to within its tolerance at
    theta2 = 0.114 and 180.00002 deg, and the indices there (MFE w_v 501 and 2.6e6) were the tolerance's."""
    from optimize.study.errors import StudyError
    from optimize.study.loader import load_study

    data = yaml.safe_load(BASE)
    data["postures"] = {"type": "task_points", "points": [[1.0, 1.0], point]}
    data["optimize"] = []
    with pytest.raises(StudyError, match="the point is on the boundary of the workspace") as err:
        load_study(_study(tmp_path, yaml.safe_dump(data)))
    assert err.value.key == "postures[0].points[1]"


def test_a_task_point_inside_the_workspace_met_first_at_a_folded_posture_is_solved_again(tmp_path):
    """A 3-link arm started folded (0, 180, 0 deg) meets (-0.2, 0) at a collinear posture; the point is deep inside
    the reach (1.2 m) and was refused as 'on the boundary'. IK is tried again from other starts."""
    from optimize.study.loader import load_study

    data = yaml.safe_load(BASE)
    data["arm"] = {"type": "planar", "lengths": [0.5, 0.4, 0.3], "masses": [1.0, 0.8, 0.5]}
    data["actuators"] = [{"name": f"m{j}", "joints": {f"joint{j}": 1}, "limit": 1} for j in (1, 2, 3)]
    data["designs"] = []
    data["postures"] = {"type": "task_points", "points": [[-0.2, 0.0]], "initial": [0, 180, 0]}
    data["optimize"] = []
    data["figures"] = []
    rs = load_study(_study(tmp_path, yaml.safe_dump(data)))
    q = rs.q[0]
    tip = [sum(l * math.cos(sum(q[:i + 1])) for i, l in enumerate((0.5, 0.4, 0.3))),
           sum(l * math.sin(sum(q[:i + 1])) for i, l in enumerate((0.5, 0.4, 0.3)))]
    assert math.dist(tip, [-0.2, 0.0]) < 1e-5
    assert rs.arm.posture_data(rs.q).condition[0] < 1e3  # a regular posture


def test_a_task_point_just_inside_the_workspace_is_kept_at_its_exact_posture(tmp_path):
    """0.5 % inside the reach: the posture is the one of the law of cosines, theta2 = 2 acos(r / 2)."""
    from optimize.study.loader import load_study

    data = yaml.safe_load(BASE)
    data["postures"] = {"type": "task_points", "points": [[1.99, 0.0]], "initial": [-5, 10]}
    data["optimize"] = []
    rs = load_study(_study(tmp_path, yaml.safe_dump(data)))
    assert math.isclose(abs(rs.q[0, 1]), 2 * math.acos(1.99 / 2), rel_tol=1e-5)


# ---- 4. URDF size ---------------------------------------------------------------------------------------------------
def _chain(n: int) -> str:
    parts = ['<?xml version="1.0"?>', '<robot name="chain">', '<link name="link0"/>']
    for i in range(1, n + 1):
        parts.append(f'<link name="link{i}"><inertial><mass value="0.1"/><origin xyz="0.05 0 0"/><inertia '
                     f'ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>')
        parts.append(f'<joint name="joint{i}" type="revolute"><parent link="link{i - 1}"/><child link="link{i}"/>'
                     '<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" '
                     'velocity="1"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


URDF_STUDY = """\
arm: {{type: urdf, path: {path}, tip_frame: link2, task: planar, gravity: [0, 0, 0]}}
actuators:
  - {{name: m1, joints: {{joint1: 1}}, limit: 1}}
  - {{name: m2, joints: {{joint2: 1}}, limit: 1}}
postures: {{type: list, angles: [[30, 60]]}}
evaluate: {{measures: [MFE]}}
"""


def test_a_5000_link_urdf_is_refused_before_pinocchio(tmp_path):
    (tmp_path / "chain.urdf").write_text(_chain(5000))
    study = _study(tmp_path, URDF_STUDY.format(path="chain.urdf"))
    _refused(_actdesign(["check", str(study)], tmp_path), "arm.path", "chain.urdf", "5000 joints",
             f"limit of {MAX_URDF_JOINTS}")


def test_a_urdf_at_the_cap_is_counted_and_a_small_one_loads(tmp_path):
    assert check_urdf_size(_chain(MAX_URDF_JOINTS), "URDF chain.urdf") == MAX_URDF_JOINTS
    (tmp_path / "chain.urdf").write_text(_chain(2))
    proc = _actdesign(["check", str(_study(tmp_path, URDF_STUDY.format(path="chain.urdf")))], tmp_path)
    assert proc.returncode == 0, proc.stderr


def test_a_urdf_over_the_size_cap_is_refused(tmp_path):
    with open(tmp_path / "big.urdf", "w") as fh:
        fh.write(_chain(2).replace("</robot>", ""))
        fh.write(("<!-- " + "x" * 1000 + " -->\n") * 9000)
        fh.write("</robot>\n")
    _refused(_actdesign(["check", str(_study(tmp_path, URDF_STUDY.format(path="big.urdf")))], tmp_path),
             "arm.path", "big.urdf", "more than the limit of 8388608 bytes")


# ---- 5. YAML merge keys ---------------------------------------------------------------------------------------------
MERGED = """\
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: &lim {value: 0.5, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {<<: *lim, value: 0.7}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {<<: [*lim]}}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE]}
"""
EXPANDED = """\
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 0.5, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 0.7, bounds: [0, 2]}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {value: 0.5, bounds: [0, 2]}}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE]}
"""


def test_merge_keys_mean_what_yaml_says(tmp_path):
    assert validate_study(parse_yaml(MERGED)) == validate_study(parse_yaml(EXPANDED))
    proc = _actdesign(["check", str(_study(tmp_path, MERGED))], tmp_path)
    assert proc.returncode == 0, proc.stderr


def test_a_merge_of_a_scalar_is_one_line(tmp_path):
    text = MERGED.replace("limit: {<<: [*lim]}", "limit: {<<: 3}")
    _refused(_actdesign(["check", str(_study(tmp_path, text))], tmp_path), None, "line 5", "merge key",
             "got scalar")


def test_a_duplicate_key_beside_a_merge_is_still_refused(tmp_path):
    text = MERGED.replace("{<<: *lim, value: 0.7}", "{<<: *lim, value: 0.7, value: 0.8}")
    _refused(_actdesign(["check", str(_study(tmp_path, text))], tmp_path), "actuators[1].limit.value",
             "duplicate key")


# ---- 6. names, control characters, echoed input ---------------------------------------------------------------------
def test_actuator_names_that_differ_by_a_newline_are_refused(tmp_path):
    """The renamed actuator is refused, naming it with its newline escaped; the designs that named it ``elbow`` are
    further problems of the same file (every problem of a file is reported), each on its own line."""
    text = BASE.replace("{name: elbow,", '{name: "shoulder\\n",')
    proc = _actdesign(["check", str(_study(tmp_path, text))], tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert lines[0].startswith("actdesign: ") and "problems: actuators[1].name" in lines[0]
    first = lines[1]
    assert first.startswith("  - actuators[1].name: ") and "'shoulder\\n'" in first and "trailing" in first
    assert all("unknown actuator 'elbow'" in line for line in lines[2:])


def test_a_study_name_with_a_trailing_newline_is_refused(tmp_path):
    text = BASE.replace("name: extremes", 'name: "extremes\\n"')
    _refused(_actdesign(["check", str(_study(tmp_path, text))], tmp_path), "name", "'extremes\\n'")


def test_escape_sequences_in_a_key_are_escaped(tmp_path):
    text = '"\\e]0;pwned\\a\\e[2J": 1\n' + BASE
    proc = _actdesign(["check", str(_study(tmp_path, text))], tmp_path)
    line = _refused(proc, "\\x1b]0;pwned\\x07\\x1b[2J", "unknown key")
    assert "\x1b" not in proc.stderr and "\x07" not in proc.stderr
    assert all(ch.isprintable() for ch in line)


def test_an_unknown_300_kb_key_gives_a_short_line(tmp_path):
    text = "? " + "k" * 300_000 + "\n: 1\n" + BASE  # an explicit key: YAML's implicit keys stop at 1024
    line = _refused(_actdesign(["check", str(_study(tmp_path, text))], tmp_path), None, "unknown key", "...")
    assert len(line) < 2000


@pytest.mark.parametrize("old, new, expected", [
    ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', "joint joint1 has axis xyz 0 0 0; expected a non-zero axis"),
    ('<origin xyz="0.1 0 0"/>', '<origin xyz="1e300 0 0"/>', "joint joint1 has origin xyz 1e300 0 0; expected an "
                                                             "offset of at most 1000 m"),
    ('<origin xyz="0.05 0 0"/>', '<origin xyz="0 -5e4 0"/>', "link link1 has origin xyz 0 -5e4 0"),
])
def test_a_urdf_joint_about_no_axis_or_placed_beyond_range_is_refused(tmp_path, old, new, expected):
    # pinocchio keeps a zero axis as a joint whose Jacobian column is zero (it moves nothing), and a 1e300 m offset
    # as it is: both used to reach the analysis, which refused every posture as flat without naming the cause
    (tmp_path / "chain.urdf").write_text(_chain(2).replace(old, new, 1))
    _refused(_actdesign(["check", str(_study(tmp_path, URDF_STUDY.format(path="chain.urdf")))], tmp_path),
             "arm.path", "chain.urdf", expected)


def test_a_xacro_file_is_refused_with_how_to_expand_it(tmp_path):
    """A hostile tester's xacro read "Unable to parse component [${L}] to a double", no word of xacro."""
    xacro = _chain(2).replace('<origin xyz="0.1 0 0"/>', '<origin xyz="${L} 0 0"/>', 1).replace(
        '<robot name="chain">', '<robot name="chain" xmlns:xacro="http://www.ros.org/wiki/xacro">'
                                '<xacro:property name="L" value="0.1"/>')
    (tmp_path / "chain.urdf").write_text(xacro)
    _refused(_actdesign(["check", str(_study(tmp_path, URDF_STUDY.format(path="chain.urdf")))], tmp_path),
             "arm.path", "chain.urdf is a xacro file", "expand it first (xacro model.urdf.xacro > model.urdf)")


def test_a_tip_frame_no_joint_moves_is_refused(tmp_path):
    """A hostile tester's tip_frame on the base ran with every index 0 or n/a, exit 0."""
    (tmp_path / "chain.urdf").write_text(_chain(2))
    study = URDF_STUDY.format(path="chain.urdf").replace("tip_frame: link2", "tip_frame: link0")
    _refused(_actdesign(["check", str(_study(tmp_path, study))], tmp_path), "arm.tip_frame",
             "frame 'link0'", "is not moved by any joint")


def test_a_fixed_joint_with_a_zero_axis_and_a_dollar_in_a_comment_are_accepted(tmp_path):
    """A reviewer's false refusals: URDF exporters write <axis xyz="0 0 0"/> on fixed joints (which move nothing
    anyway), and "${" in a comment is no xacro."""
    urdf = _chain(2).replace("</robot>", '<link name="tool"/><joint name="tool_joint" type="fixed"><parent '
                                         'link="link2"/><child link="tool"/><origin xyz="0.1 0 0"/>'
                                         '<axis xyz="0 0 0"/></joint>\n<!-- cost ${price} -->\n</robot>')
    (tmp_path / "chain.urdf").write_text(urdf)
    proc = _actdesign(["check", str(_study(tmp_path, URDF_STUDY.format(path="chain.urdf")))], tmp_path)
    assert proc.returncode == 0, proc.stderr
