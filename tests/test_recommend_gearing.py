"""A free moment arm is not charged to the budget: the recommendation says when the optimum's gain is gearing.

A designer's leg study let a bi-articular drive's coefficients move in [0.5, 1.5] on a budget of actuator outputs;
both went to 1.5 and the report said "1.69x the fair reference ... widening that bound may pay", a gain partly
bought by gearing nobody pays for (it costs speed, which that problem does not price)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_support import report_section as _section  # noqa: E402
from cli_support import run_cli as _run_cli  # noqa: E402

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


PINNED = """
name: pinned
arm: {type: planar, lengths: [0.4, 0.3], masses: [2.0, 1.2], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {lower: 1, upper: 10}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 10, bounds: [2, 30]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 15, bounds: [0, 30]}}
postures: {type: list, angles: [[30, 40], [30, 90], [30, 140]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - {name: split, budget: 29.5, objective: {measure: MFE, index: w_m, representation: polytope, aggregate: min}}
"""


def test_a_limit_without_bounds_is_said_to_be_held_fixed_not_on_a_bound(tmp_path):
    """An actuator with no bounds is pinned by the design space; the report said "shoulder limit at its lower bound
    4.5 N m ... widening that bound may pay", a bound the file never gave."""
    proc, out = _run_cli(tmp_path, PINNED, "pinned")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    held = [b for b in doc["problems"][0]["result"]["at_bounds"] if b["actuator"] == "shoulder"]
    assert [b["side"] for b in held] == ["fixed"] and held[0]["bound"] == pytest.approx(4.5)  # (10 - 1) / 2
    rec = _section((out / "report.md").read_text(), "Recommendation")
    assert "shoulder limit fixed at 4.5 N m (half-range; no bounds of its own)" in rec
    assert "at its lower bound 4.5" not in rec


FINGER = """
name: finger_sizing
arm: {type: planar, lengths: [0.045, 0.028, 0.022], masses: [0.025, 0.012, 0.008], gravity: 9.81}
actuators:
  - {name: FDP, joints: {joint1: 0.010, joint2: 0.008, joint3: 0.006}, unit: N, limit: {lower: 0, upper: 200}}
  - {name: FDS, joints: {joint1: 0.010, joint2: 0.008}, unit: N, limit: {lower: 0, upper: 200}}
  - {name: EDC, joints: {joint1: -0.009, joint2: -0.006, joint3: -0.004}, unit: N, limit: {lower: 0, upper: 200}}
  - {name: intrinsic, joints: {joint1: 0.007, joint2: -0.005, joint3: -0.004}, unit: N, limit: {lower: 0, upper: 200}}
  - {name: ORL, joints: {joint1: -0.004, joint2: 0.004, joint3: -0.003}, unit: N, limit: {lower: 0, upper: 200}}
designs:
  - {name: five_tendons, baseline: true}
  - {name: four_tendons, actuators: [FDP, EDC, intrinsic, ORL]}
postures: {type: list, angles: [[20, 30, 20], [40, 50, 30], [10, 20, 10], [60, 70, 40]]}
evaluate: {measures: [MFE], representations: [ellipsoid, polytope]}
optimize:
  - name: fingertip
    kind: sizing
    candidates: [five_tendons, four_tendons]
    requirements:
      task_sets:
        - {name: box10, measure: MFE, box: [10, 10]}
        - {name: ball8, measure: MFE, ball: {radius: 8, directions: 24, fit: outer}}
"""


def test_a_sizing_study_compares_ellipsoid_and_exact_set_only_among_its_sized_candidates(tmp_path):
    """A sizing ignores the reference designs' limits: "Ellipsoid and exact set disagree" listed sized designs
    against the unsized references (a designer's finger), which bears on nothing the designer decides."""
    proc, out = _run_cli(tmp_path, FINGER, "finger")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    references = [d["name"] for d in doc["designs"] if d["kind"] == "reference"]
    sized = [d["name"] for d in doc["designs"] if d["kind"] == "optimum"]
    report = (out / "report.md").read_text()
    assert "**Ellipsoid and exact set disagree.**" in report  # the sized candidates' w_r ranks differ (the premise)
    listed = report.split("**Ellipsoid and exact set disagree.**", 1)[1].split("## ", 1)[0]
    assert not any(f"`{r}`" in listed for r in references) and all(f"`{n}`" in listed for n in sized)


def test_a_fair_reference_of_the_automatic_conventional_arm_does_not_claim_the_bounds(tmp_path):
    """The automatic conventional arm's actuators (mono_joint1, ...) are made for the comparison and have no bounds:
    the report said "on the same budget and bounds" beside a limit above every bound of the study (a 12-link arm)."""
    study = STUDY.format(name="auto", extra="").replace("designs:\n  - {name: conventional, actuators: [hip, knee], "
                                                        "baseline: true}\n  - {name: mono_bi}\n", "")
    study = study.replace("    start: mono_bi\n", "")
    proc, out = _run_cli(tmp_path, study, "auto")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    base = next(d for d in doc["designs"] if d["baseline"])
    assert base["auto"]  # the premise: the baseline is the automatic conventional arm
    rec = _section((out / "report.md").read_text(), "Recommendation")
    assert "on the same budget (made for the comparison, they have no bounds of their own)" in rec
