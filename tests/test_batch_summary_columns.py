"""The batch summary's ratio and sizing columns, read against each study's own results.json.

- A tester's batch summary gave 1.954 in its "× equal split" column for a study whose report gives 1.22× the fair
  reference (the baseline's actuators with their own best split): the equal-split arm is no design of the study, so a
  designer reading only the summary overstated the gain. The summary now leads with "× fair reference" (results.json's
  ``reference`` of the problem, "—" where a problem has none), the equal-split ratio beside it, and summary.csv keeps
  its columns with ``vs_fair_reference`` added at the end.
- Its sizing rows gave only each actuator's share of the cost, never the sized limits: a designer had to open every
  report to learn what to build. Their split in summary.md now gives each sized limit with its unit, as the report
  does, and summary.csv adds them as ``sized_limits`` at the end.

The expected numbers are computed here from each study's results.json (the value, the fair reference's value, the
candidates' limits, units and cost shares), not copied from an earlier run.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from optimize.study.batch import run_batch

#: A two-link arm with a biarticular actuator: an optimize problem (its fair reference is the baseline's two motors
#: with their own best split), and a topologies problem (no fair reference of its own).
SPLIT_STUDY = """\
name: split_study
arm: {type: planar, lengths: [0.5, 0.3], masses: [1.0, 0.5]}
actuators:
  - {name: m1, joints: {joint1: 1}, limit: {value: 6, bounds: [1, 20]}}
  - {name: m2, joints: {joint2: 1}, limit: {value: 3, bounds: [1, 20]}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {value: 3, bounds: [0, 20]}}
designs:
  - {name: motors, actuators: [m1, m2], limits: {m1: 8, m2: 4}, baseline: true}
  - {name: all}
postures: {type: list, angles: [[0, 40], [20, 90], [-10, 120]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - {name: best, start: all, budget: 12, objective: {measure: MFE, index: w_m, representation: polytope}}
  - {name: drives, kind: topologies, budget: 12, topologies: [motors, all],
     objective: {measure: MFE, index: w_m, representation: polytope, aggregate: min}}
"""

#: Two motors [N m] and a one-sided cable [N] sized for a force box: limits in two units, a one-sided one among them.
SIZING_STUDY = """\
name: sizing_study
arm: {type: planar, lengths: [0.4, 0.3], masses: [2.0, 1.2], gravity: 9.81}
actuators:
  - {name: sh, joints: {joint1: 1}, limit: {value: 20, bounds: [0, 200]}}
  - {name: el, joints: {joint2: 1}, limit: {value: 20, bounds: [0, 200]}}
  - {name: cable, unit: N, joints: {joint1: 0.02, joint2: 0.015}, limit: {lower: 0, upper: 400, bounds: [0, 5000]}}
designs:
  - {name: motors, actuators: [sh, el], baseline: true}
  - {name: with_cable}
postures: {type: list, angles: [[30, 60], [60, 90]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: size
    kind: sizing
    candidates: [motors, with_cable]
    cost: {sh: 1, el: 1, cable: 0.001}
    requirements: {task_sets: [{name: push, measure: MFE, box: [40, 40]}]}
"""

#: The columns summary.csv had before these two: scripts read them, so they stay, in this order, first.
OLD_COLUMNS = ["study", "status", "problem", "objective", "optimal_split", "value", "unit", "vs_conventional", "file",
               "content_hash", "error", "certificate"]


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """A real batch of the two studies: the output folder, summary.csv's rows and header, summary.md's table."""
    root = tmp_path_factory.mktemp("summary_columns")
    src = root / "studies"
    src.mkdir()
    (src / "split_study.yaml").write_text(SPLIT_STUDY)
    (src / "sizing_study.yaml").write_text(SIZING_STUDY)
    out = root / "out"
    report = run_batch([src], out, jobs=1)
    assert report.ok, report.entries
    with (out / "summary.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        header = list(reader.fieldnames or [])
    return out, rows, header, _md_table((out / "summary.md").read_text())


def _md_table(md: str) -> list[dict[str, str]]:
    """summary.md's table as one dict per row, keyed by the header's words (``|`` inside a cell is escaped)."""
    lines = [ln for ln in md.splitlines() if ln.startswith("| ")]

    def cells(line: str) -> list[str]:
        return [c.strip().replace("\\", "") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]

    head = cells(lines[0])
    return [dict(zip(head, cells(ln))) for ln in lines[1:]]


def _results(out: Path, study: str) -> dict:
    return json.loads((out / study / "results.json").read_text())


def _problem(doc: dict, name: str) -> dict:
    return next(p for p in doc["problems"] if p["name"] == name)


def _row(table: list[dict], study: str, problem: str) -> dict:
    (row,) = [r for r in table if study in r["study"] and r["problem"] == problem]
    return row


def test_the_summary_leads_with_the_ratio_to_the_fair_reference(batch):
    out, rows, header, table = batch
    p = _problem(_results(out, "split_study"), "best")
    value, fair = p["result"]["value"], p["reference"]["value"]
    equal = p["result"]["conventional_value"]  # the automatic equal-split arm's, no design of the study
    assert p["reference"]["design"] == "motors" and fair > 0
    assert abs(value / fair - value / equal) > 0.01, "the study must tell the two ratios apart"
    # summary.md: the fair reference's column first, then the equal split's
    head = list(table[0])
    assert head.index("× fair reference") == head.index("value") + 1
    assert head.index("× equal split") == head.index("× fair reference") + 1
    row = _row(table, "split_study", "best")
    assert float(row["× fair reference"]) == pytest.approx(value / fair, rel=6e-4)
    assert float(row["× equal split"]) == pytest.approx(value / equal, rel=6e-4)
    # summary.csv: the same ratio in a new column at the end, the old columns unchanged
    assert header[:len(OLD_COLUMNS)] == OLD_COLUMNS and "vs_fair_reference" in header[len(OLD_COLUMNS):]
    (csv_row,) = [r for r in rows if r["study"] == "split_study" and r["problem"] == "best"]
    assert float(csv_row["vs_fair_reference"]) == pytest.approx(value / fair, rel=6e-4)
    assert float(csv_row["vs_conventional"]) == pytest.approx(value / equal, rel=6e-4)


def test_a_problem_without_a_fair_reference_says_so(batch):
    out, rows, _, table = batch
    for study, problem in (("split_study", "drives"), ("sizing_study", "size")):
        p = _problem(_results(out, study), problem)
        assert "value" not in (p.get("reference") or {})  # results.json holds no fair reference for it
        shown = [r for r in table if study in r["study"] and r["problem"].startswith(f"{problem} [")]
        assert len(shown) == 2 and all(r["× fair reference"] == "—" for r in shown), shown
        assert all(r["vs_fair_reference"] == "" for r in rows if r["study"] == study
                   and r["problem"].startswith(f"{problem} ["))


_LIMIT = re.compile(r"^(?P<name>\S+) (?:±(?P<half>\S+)|\[(?P<lo>\S+), (?P<hi>\S+)\]) (?P<unit>N m|N)"
                    r"(?: \((?P<share>[\d.]+)% of the cost\))?$")


def _limits_of(text: str) -> dict[str, dict]:
    """``{actuator: {lower, upper, unit, share}}`` read back from a split text ``sh ±12.3 N m (41.0% of the cost);
    cable [0, 400] N (...)``."""
    found = {}
    for part in text.split("; "):
        m = _LIMIT.match(part)
        assert m, f"not a sized limit with its unit: {part!r} in {text!r}"
        lo, hi = (-float(m["half"]), float(m["half"])) if m["half"] else (float(m["lo"]), float(m["hi"]))
        found[m["name"]] = {"lower": lo, "upper": hi, "unit": m["unit"],
                            "share": float(m["share"]) if m["share"] else None}
    return found


def _close(shown: float, exact: float, scale: float) -> bool:
    """``shown`` is ``exact`` printed to 4 significant digits (or is a rounding-level 0 of a limit of ``scale``)."""
    return abs(shown - exact) <= 6e-4 * abs(exact) + 1e-9 * scale


def test_sizing_rows_give_each_actuators_sized_limit_with_its_unit(batch):
    out, rows, header, table = batch
    res = _problem(_results(out, "sizing_study"), "size")["result"]
    cands = {c["name"]: c for c in res["candidates"]}
    assert res["ranking"] and set(res["ranking"]) == set(cands)
    units_seen = set()
    for name in res["ranking"]:
        c = cands[name]
        row = _row(table, "sizing_study", f"size [{name}]")
        shown = _limits_of(row["optimal split (share of total output)"])
        assert list(shown) == c["actuators"]  # every actuator, in the candidate's order
        scale = max(abs(v) for v in c["upper"] + c["lower"])
        for j, a in enumerate(c["actuators"]):
            assert shown[a]["unit"] == c["units"][a]
            assert _close(shown[a]["lower"], c["lower"][j], scale), (a, shown[a], c["lower"][j])
            assert _close(shown[a]["upper"], c["upper"][j], scale), (a, shown[a], c["upper"][j])
            assert shown[a]["share"] == pytest.approx(100 * c["contributions"][a], abs=0.051)
            units_seen.add(shown[a]["unit"])
        # summary.csv: the limits in a new column at the end; the split column as before (scripts read it)
        (csv_row,) = [r for r in rows if r["problem"] == f"size [{name}]"]
        assert {a: (v["lower"], v["upper"], v["unit"]) for a, v in _limits_of(csv_row["sized_limits"]).items()} == \
            {a: (v["lower"], v["upper"], v["unit"]) for a, v in shown.items()}
        assert csv_row["optimal_split"] == "; ".join(f"{a} {100 * c['contributions'][a]:.1f}% of the cost"
                                                     for a in c["actuators"])
    assert units_seen == {"N m", "N"}  # the cable's limit in newtons, the motors' in newton-metres
    assert header[:len(OLD_COLUMNS)] == OLD_COLUMNS and "sized_limits" in header[len(OLD_COLUMNS):]
