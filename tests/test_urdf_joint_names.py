"""A hostile tester's URDF joint names: a comma or a quote in one broke indices.csv (its header had a column more
than every row), and a newline passed the check and split the CSV header and the report's lines."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest

from optimize.cli import load_study, run_study
from optimize.study.errors import StudyError
from optimize.study.report import render

DATA = Path(__file__).parent / "data"
STUDY = """
name: named
arm: {type: urdf, path: arm.urdf, tip_frame: tip, task: planar, gravity: [0, 0, 0]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 10}
  - {name: elbow, joints: {NAME: 1}, limit: 10}
postures: {type: list, angles: [[10, 40], [20, 80]]}
evaluate: {measures: [MFE], representations: [ellipsoid]}
"""


def _study(tmp_path: Path, urdf_name: str, yaml_name: str) -> Path:
    text = (DATA / "planar2.urdf").read_text().replace('joint name="joint2"', f'joint name="{urdf_name}"')
    (tmp_path / "arm.urdf").write_text(text)
    path = tmp_path / "s.yaml"
    path.write_text(STUDY.replace("NAME", yaml_name))
    return path


def test_a_joint_name_with_a_comma_and_a_quote_is_quoted_in_indices_csv(tmp_path):
    path = _study(tmp_path, "sh,oul&quot;der", "'sh,oul\"der'")
    files = render(run_study(load_study(path)), figures=False).files
    rows = list(csv.reader(io.StringIO(files["indices.csv"].decode())))
    assert 'sh,oul"der_deg' in rows[0]
    assert {len(r) for r in rows} == {len(rows[0])}  # every row has the header's columns


def test_a_joint_name_with_a_newline_is_refused_in_one_line(tmp_path):
    path = _study(tmp_path, "sh&#10;oulder", '"sh\\noulder"')
    with pytest.raises(StudyError, match="holds a control character") as err:
        load_study(path)
    assert "\n" not in str(err.value)


def test_a_urdf_with_a_closed_loop_names_the_link_with_two_parents(tmp_path):
    """A hostile tester's loop (a joint made a link the child of a second joint): urdfdom's message said a body that
    the URDF has was missing."""
    text = (DATA / "planar2.urdf").read_text().replace(
        "</robot>", '<joint name="loop" type="revolute"><parent link="link2"/><child link="link1"/>'
                    '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    (tmp_path / "arm.urdf").write_text(text)
    path = tmp_path / "s.yaml"
    path.write_text(STUDY.replace("NAME", "joint2"))
    with pytest.raises(StudyError, match=r"link link1 is the child of 2 joints \(joint1, loop\)") as err:
        load_study(path)
    assert err.value.key == "arm.path" and "\n" not in str(err.value)
