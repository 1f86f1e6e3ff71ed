"""Under gravity the acceleration sets' w_m is measured about free fall: the report says so where it prints them.

A designer read a leg's DME w_m of 104.1 m/s^2 as what the leg can do from rest; from rest it averages 96.6 and its
worst posture 51.7. The docs said so, the report's tables, Pareto lines and value lines did not."""

from __future__ import annotations

import pytest
from cli_support import report_section as _section  # noqa: E402
from cli_support import run_cli as _run_cli  # noqa: E402

STUDY = """
name: leg
arm: {{type: planar, lengths: [0.42, 0.4], masses: [6.0, 3.0], gravity: {g}}}
actuators:
  - {{name: hip, joints: {{joint1: 1}}, limit: {{value: 150, bounds: [0, 300]}}}}
  - {{name: knee, joints: {{joint2: 1}}, limit: {{value: 150, bounds: [0, 300]}}}}
postures: {{type: list, angles: [[-60, 40], [-90, 70]]}}
evaluate: {{measures: [MFE, DME], representations: [polytope]}}
optimize:
  - name: accel
    budget: 300
    objective: {{measure: DME, index: w_m, representation: polytope, aggregate: mean}}
"""


@pytest.mark.parametrize("g", [9.81, 0])
def test_acceleration_indices_under_gravity_say_they_are_about_free_fall(tmp_path, g):
    proc, out = _run_cli(tmp_path, STUDY.format(g=g), f"leg{g}")
    assert proc.returncode == 0, proc.stderr
    report = (out / "report.md").read_text()
    asked, indices, rec = (_section(report, h) for h in ("What was asked", "Indices", "Recommendation"))
    if g:
        assert "the DME w_m and w_r are measured about free fall" in asked
        assert "**DME, polytope** (w_m and w_r about free fall)" in indices
        assert "**MFE, polytope**\n" in indices  # the force set is measured about zero force, not the drift
        assert "(DME polytope w_m about free fall, mean over 2 postures)" in rec
    else:
        assert "free fall" not in report


@pytest.mark.parametrize("g, said", [(9.81, "gravity 9.81 m/s² along -y (vertical plane)"),
                                     (-9.81, "gravity 9.81 m/s² along +y (vertical plane, pointing up: the file "
                                             "gives a negative gravity)"),
                                     (0, "gravity 0 (horizontal plane)")])
def test_the_report_says_which_way_gravity_points(tmp_path, g, said):
    """``gravity: -9.81`` (a sign slip for most users) read "gravity -9.81 m/s² (vertical plane)"."""
    proc, out = _run_cli(tmp_path, STUDY.format(g=g).replace("MFE, DME", "MFE").replace(
        "measure: DME", "measure: MFE"), "sign")
    assert proc.returncode == 0, proc.stderr
    assert said in _section((out / "report.md").read_text(), "What was asked")
