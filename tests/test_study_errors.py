"""A study file with several mistakes reports every one of them: a one-line summary (how many, and their keys), then
one line per problem naming its key, in the order of the file; ``check`` and ``run`` exit 2 and write nothing. A
mistake that hides another (a wrong number in the entry a name refers to) does not hide it, and one mistake does not
cause a second."""

from __future__ import annotations

import copy
import pickle
import subprocess

import pytest
import yaml
from cli_support import ACTDESIGN, cli_env

from optimize.cli import main
from optimize.study.batch import load_batch
from optimize.study.errors import MAX_LISTED, StudyError
from optimize.study.loader import validate_study
from optimize.study.starter import starter_study


def _starter() -> dict:
    return yaml.safe_load(starter_study("s"))


def _problems(data) -> list[tuple[str, str]]:
    with pytest.raises(StudyError) as info:
        validate_study(data, "s.yaml")
    e = info.value
    assert "\n" not in str(e)  # the one-line form, for logs and batch summaries
    return list(e.problems)


def test_three_mistakes_of_three_kinds_are_all_reported():
    """A wrong number (a field check), an unknown design (a reference check) and a figure of a measure that is not
    evaluated (another reference check): before, only the first was reported."""
    data = _starter()
    data["actuators"][1]["limit"] = -1
    data["optimize"][0]["start"] = "nope"
    data["figures"][1]["measure"] = "IME"
    problems = _problems(data)
    assert [k for k, _ in problems] == ["actuators[1].limit", "optimize[0].start", "figures[1].measure"]
    assert problems[0][1] == "expected a positive number, got -1"
    assert problems[1][1].startswith("unknown design 'nope'; expected one of: conventional, with_biarticular")
    assert "measure IME is not evaluated" in problems[2][1]


def test_reference_checks_run_beside_field_errors_without_cascades():
    """An actuator whose limit is wrong still counts as an actuator for the designs that name it, and a design with
    a wrong value still counts as a design for the problem that starts from it: no second error follows from one."""
    data = _starter()
    data["actuators"][2]["limit"] = "lots"  # biarticular: invalid, but named
    data["designs"][1]["c_comp"] = -2  # with_biarticular: invalid, but named
    data["designs"][0]["limits"]["ghost"] = 1  # a real unknown actuator
    problems = _problems(data)
    assert [k for k, _ in problems] == ["actuators[2].limit", "designs[0].limits.ghost", "designs[1].c_comp"]


def test_every_kind_of_check_collects():
    """Whole-model checks of nested mappings (a problem's kind, a figure's needs, a planar arm's lists) and the top
    level's reference checks each report all they find; unknown keys are reported beside the other problems."""
    data = _starter()
    data["arm"]["masses"] = [2.0]  # one mass for two links
    data["arm"]["lengths"] = [1e-3, 2.0]  # and lengths too far apart
    data["optimize"][0]["kind"] = "pareto"  # needs objectives, takes no objective
    data["figures"][0] = {"kind": "capability", "unextended": True, "measure": "DME"}  # no posture, not MFE
    data["colour"] = "red"
    data["evaluate"]["colour"] = "blue"
    keys = [k for k, _ in _problems(data)]
    assert keys == ["arm.masses", "arm.lengths", "evaluate.colour", "optimize[0].objectives", "optimize[0].objective",
                    "figures[0].posture", "figures[0].unextended", "colour"]


@pytest.mark.parametrize("section, key", [("actuators", "actuators"), ("optimize", "optimize"),
                                          ("designs", "designs")])
def test_a_missing_or_broken_section_is_one_problem(section, key):
    """Without its actuators (or with a designs or optimize section that is not a list) a study reports that one
    problem, not every name that refers to an entry of the section."""
    data = _starter()
    if section == "actuators":
        data.pop("actuators")
    else:
        data[section] = "oops"
    problems = _problems(data)
    assert [k for k, _ in problems] == [key], problems


def test_duplicates_and_unknown_names_are_all_reported():
    data = _starter()
    data["actuators"].append(copy.deepcopy(data["actuators"][0]))  # shoulder twice
    data["designs"].append({"name": "conventional"})  # conventional twice
    data["optimize"][0]["limit_bounds"] = {"wrist": [0, 1]}
    data["optimize"][0]["ties"] = [["shoulder", "knee"]]
    data["figures"][0]["designs"] = ["conventional", "case9"]
    keys = [k for k, _ in _problems(data)]
    assert keys == ["actuators[3].name", "designs[2].name", "optimize[0].limit_bounds.wrist", "optimize[0].ties[0][1]",
                    "figures[0].designs[1]"]


def test_one_mistake_is_still_one_line():
    data = _starter()
    data["seed"] = -1
    with pytest.raises(StudyError) as info:
        validate_study(data, "s.yaml")
    assert info.value.problems == (("seed", "expected an integer from 0 to 4294967295, got -1"),)
    assert info.value.lines() == ["s.yaml: seed: expected an integer from 0 to 4294967295, got -1"]


def test_lines_summary_and_cap():
    e = StudyError.of([(f"designs[{i}].name", "bad") for i in range(MAX_LISTED + 7)] + [("designs[0].name", "bad")],
                      "f.yaml")
    assert len(e.problems) == MAX_LISTED + 7  # the duplicate is dropped
    lines = e.lines()
    assert lines[0] == (f"f.yaml: {MAX_LISTED + 7} problems: designs[0].name, designs[1].name, designs[2].name, "
                        "designs[3].name, designs[4].name, ...")
    assert lines[1] == "  - designs[0].name: bad" and lines[-1] == "  ... and 7 more"
    assert len(lines) == MAX_LISTED + 2
    copy_ = pickle.loads(pickle.dumps(e))  # across worker processes
    assert copy_.problems == e.problems and str(copy_) == str(e) and copy_.source == "f.yaml"
    assert e.with_source("g.yaml").problems == e.problems


def test_a_huge_list_of_bad_values_gives_a_bounded_report(capsys, tmp_path):
    data = _starter()
    data["postures"] = {"type": "list", "angles": [["x", "y"] for _ in range(1000)]}
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"actdesign: {path}: 2000 problems: postures[0].angles[0][0], ")
    assert len(err) == MAX_LISTED + 2 and err[-1] == f"  ... and {2000 - MAX_LISTED} more"


def test_check_reports_every_file_and_every_problem(tmp_path, capsys):
    good, bad, worse = tmp_path / "good.yaml", tmp_path / "bad.yaml", tmp_path / "worse.yaml"
    good.write_text(starter_study("good"))
    bad.write_text(starter_study("bad").replace("limit: {value: 10, bounds: [2, 30]}", "limit: -1"))
    worse.write_text(starter_study("worse").replace("start: with_biarticular", "start: nope").replace(
        "{kind: indices, name: force_indices, measure: MFE}", "{kind: indices, name: force_indices, measure: IME}"))
    assert main(["check", str(bad), str(good), str(worse)]) == 2
    captured = capsys.readouterr()
    assert captured.out == f"{good}: ok (good: 2 designs, 33 postures, 1 problems, 3 figures)\n"
    assert captured.err.splitlines() == [
        f"actdesign: {bad}: actuators[1].limit: expected a positive number, got -1",
        f"actdesign: {worse}: 2 problems: optimize[0].start, figures[1].measure",
        "  - optimize[0].start: unknown design 'nope'; expected one of: conventional, with_biarticular",
        "  - figures[1].measure: measure IME is not evaluated (evaluate.measures is MFE, DME)",
    ]


def test_batch_reports_the_problems_of_every_bad_file(tmp_path):
    (tmp_path / "a.yaml").write_text(starter_study("a").replace("seed: 0", "seed: -1"))
    (tmp_path / "b.yaml").write_text(starter_study("b").replace("measures: [MFE, DME]", "measures: [MFE, XYZ]"))
    (tmp_path / "c.yaml").write_text(starter_study("c"))
    with pytest.raises(StudyError) as info:
        load_batch([tmp_path])
    keys = [k for k, _ in info.value.problems]
    assert keys == [f"{tmp_path / 'a.yaml'}: seed", f"{tmp_path / 'b.yaml'}: evaluate.measures"]


@pytest.mark.slow  # a real process
def test_run_of_a_file_with_several_mistakes_exits_2_and_writes_nothing(tmp_path):
    """Through a real process: the summary line, one line per problem, no traceback, nothing written."""
    study = tmp_path / "bad.yaml"
    study.write_text(starter_study("bad").replace("gravity: 9.81", "gravity: heavy").replace(
        "index: w_m,", "index: w_max,"))
    proc = subprocess.run(ACTDESIGN + ["run", str(study), "--out", str(tmp_path / "out")], capture_output=True,
                          text=True, env=cli_env(), timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert lines[0] == f"actdesign: {study}: 2 problems: arm.gravity, optimize[0].objective.index"
    assert lines[1].startswith("  - arm.gravity: expected a number") and "'heavy'" in lines[1]
    assert lines[2].startswith("  - optimize[0].objective.index: expected one of w_v, w_m, w_r, support")
    assert len(lines) == 3 and not (tmp_path / "out").exists()
