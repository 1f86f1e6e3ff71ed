"""A free moment arm is not charged to the budget: the recommendation says when the optimum's gain is gearing.

A designer's leg study let a bi-articular drive's coefficients move in [0.5, 1.5] on a budget of actuator outputs;
both went to 1.5 and the report said "1.69x the fair reference ... widening that bound may pay", a gain partly
bought by gearing nobody pays for (it costs speed, which that problem does not price)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_study_decision import _run_cli, _section

STUDY = """
name: {name}
arm: {{type: planar, lengths: [0.42, 0.4], masses: [6.0, 3.0], gravity: 0}}
actuators:
  - {{name: hip, joints: {{joint1: 1}}, limit: {{value: 100, bounds: [0, 300]}}}}
  - {{name: knee, joints: {{joint2: 1}}, limit: {{value: 100, bounds: [0, 300]}}}}
  - {{name: biart, joints: {{joint1: 1, joint2: 1}}, limit: {{value: 100, bounds: [0, 300]}}}}
designs:
  - {{name: conventional, actuators: [hip, knee], baseline: true}}
  - {{name: mono_bi}}
postures: {{type: list, angles: [[-60, 40], [-90, 70], [-120, 100]]}}
evaluate: {{measures: [MFE], representations: [ellipsoid]}}
optimize:
  - name: split_and_ratio
    start: mono_bi
    budget: 300
    free_alignment: {{biart: {{joint1: [0.5, 1.5], joint2: [0.5, 1.5]}}}}
{extra}    objective: {{measure: MFE, index: w_m, aggregate: mean}}
    solver: {{starts: 3}}
"""


def _column_norm_ratio(doc: dict, design: str, actuator: str, start: str) -> float:
    """||a_j|| of ``design`` over that of ``start``, from results.json's alignments (numpy, not the report code)."""
    def norm(name):
        d = next(x for x in doc["designs"] if x["name"] == name)
        j = [a["name"] for a in d["actuators"]].index(actuator)
        return float(np.linalg.norm(np.asarray(d["alignment"])[:, j]))
    return norm(design) / norm(start)


def test_a_gain_from_free_gearing_is_said_and_fixed_norms_take_it_away(tmp_path):
    proc, out = _run_cli(tmp_path, STUDY.format(name="geared", extra=""), "geared")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    ratio = _column_norm_ratio(doc, "optimum_split_and_ratio", "biart", "mono_bi")
    assert ratio > 1.01  # the optimum gears the drive up: the premise of the report line
    rec = _section((out / "report.md").read_text(), "Recommendation")
    assert "**Gearing the budget does not count**" in rec
    assert f"biart's moment arms are {ratio:.4g}× those of the start design `mono_bi`" in rec
    assert "fixed_column_norms: [biart]" in rec
    assert "part of it from the gearing above" in rec
    assert "widening that bound may pay" not in rec  # only coefficients are on a bound: widening adds gearing

    proc, out = _run_cli(tmp_path, STUDY.format(name="fixed", extra="    fixed_column_norms: [biart]\n"), "fixed")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    assert _column_norm_ratio(doc, "optimum_split_and_ratio", "biart", "mono_bi") == pytest.approx(1, abs=1e-6)
    rec = _section((out / "report.md").read_text(), "Recommendation")
    assert "Gearing" not in rec and "gearing" not in rec
