"""The study file documented: docs/STUDY_FILE.md is what the generator writes (and covers every key of every model),
``actdesign schema`` is a valid JSON Schema that accepts every config and refuses what the loader refuses,
``actdesign init NAME`` writes a starting study that runs (through a real process) and never replaces a file, and
``actdesign --version`` names the installed version."""

from __future__ import annotations

import json
import os
import subprocess
from importlib.metadata import version

import numpy as np
import pytest
import yaml
from cli_support import ACTDESIGN, CONFIGS, ROOT, cli_env

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from manipulability.polytopes import capability_polytope
from optimize.cli import main
from optimize.study import schema as S
from optimize.study.docs import SECTIONS, markdown
from optimize.study.errors import StudyError
from optimize.study.loader import validate_study
from optimize.study.starter import starter_study

STUDY_FILE = ROOT / "docs" / "STUDY_FILE.md"


# ------------------------------------------------------------------------------------------------------------------
# docs/STUDY_FILE.md
# ------------------------------------------------------------------------------------------------------------------
def test_study_file_page_is_current():
    """Regenerate the page and compare: a change to the schema without `make docs` fails here."""
    assert STUDY_FILE.read_text("utf-8") == markdown(), \
        "docs/STUDY_FILE.md is stale: run `make docs` (python -m optimize.study.docs > docs/STUDY_FILE.md)"


def _section_rows(text: str, anchor: str) -> list[str]:
    part = text.split(f'<a id="{anchor}"></a>', 1)[1].split("<a id=", 1)[0]
    return [ln for ln in part.splitlines() if ln.startswith("| `")]


def test_every_key_of_every_model_has_a_row_with_its_default():
    """Walk the models (not the JSON Schema the page is made from): each field has a row in its model's section, in
    field order, whose default column says required or shows the default."""
    text = markdown()
    for sec in SECTIONS:
        rows = _section_rows(text, sec.anchor)
        assert [r.split("`")[1] for r in rows] == list(sec.model.model_fields), sec.heading
        for row, (name, field) in zip(rows, sec.model.model_fields.items()):
            cells = [c.strip() for c in row.strip("|").split(" | ")]
            assert cells[2] == "*required*" if field.is_required() else cells[2] != "*required*", (sec.heading, name)
            assert cells[3], f"{sec.heading}: {name} has no description"


def test_page_states_choices_ranges_and_the_example_runs_as_written():
    text = markdown()
    rows = {r.split("`")[1]: r for r in _section_rows(text, "objective")}
    for choice in ("`MFE`", "`DME`", "`IME`", "`velocity`"):
        assert choice in rows["measure"]
    assert "`mean`" in rows["aggregate"] and "`min`" in rows["aggregate"]
    lengths = _section_rows(text, "arm-planar")[1]
    r = S.RANGES["length"]
    assert f"number from {r.lo:g} to {r.hi:g} m" in lengths and "1 to 32" in lengths
    for quantity in S.RANGES.values():
        assert f"| {quantity.what} | {quantity.lo:g} | {quantity.hi:g} |" in text
    example = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    assert example == starter_study("my_study")
    validate_study(yaml.safe_load(example))


def test_sections_cover_every_model_of_the_schema():
    defs = set(S.json_schema()["$defs"]) - {"NumberExpression"}
    assert defs == {sec.model.__name__ for sec in SECTIONS} - {"Study"}


# ------------------------------------------------------------------------------------------------------------------
# actdesign schema
# ------------------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def validator():
    # imported here, by the one worker that runs these tests: importing jsonschema takes up to 7 s where its format
    # extras are installed (rfc3987-syntax builds its grammars on import), and collection imports every test module
    import jsonschema

    js = S.json_schema()
    jsonschema.Draft202012Validator.check_schema(js)  # a valid JSON Schema by its meta-schema
    return jsonschema.Draft202012Validator(js)


def test_schema_command_prints_the_schema(capsys):
    assert main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == S.json_schema()
    assert printed["$schema"] == "https://json-schema.org/draft/2020-12/schema"


def test_schema_accepts_every_config_and_the_starter(validator):
    paths = sorted(CONFIGS.glob("*.yaml")) + sorted(CONFIGS.glob("robots/*.yaml"))
    assert len(paths) >= 9
    for path in paths + [None]:
        data = yaml.safe_load(path.read_text() if path else starter_study("s"))
        errors = [f"{list(e.absolute_path)}: {e.message}" for e in validator.iter_errors(data)]
        assert not errors, (path, errors[:3])


def _starter() -> dict:
    return yaml.safe_load(starter_study("s"))


MUTATIONS = [  # (mutation, the path jsonschema names, the key the loader names)
    (lambda d: d.update(colour="red"), [], "colour"),
    (lambda d: d["arm"].update(lengths=[0.4, -0.3]), ["arm", "lengths", 1], "arm.lengths[1]"),
    (lambda d: d["arm"].update(lengths=[0.4, 2e3]), ["arm", "lengths", 1], "arm.lengths[1]"),
    (lambda d: d["arm"].update(gravity="lots"), ["arm", "gravity"], "arm.gravity"),
    (lambda d: d["actuators"][0].update(limit=0), ["actuators", 0, "limit"], "actuators[0].limit"),
    (lambda d: d["actuators"][1]["limit"].update(bounds=[1]), ["actuators", 1, "limit", "bounds"],
     "actuators[1].limit.bounds"),
    (lambda d: d["evaluate"].update(measures=["MFE", "XYZ"]), ["evaluate", "measures", 1], "evaluate.measures"),
    (lambda d: d["evaluate"].update(measures=["MFE", "MFE"]), ["evaluate", "measures"], "evaluate.measures"),
    (lambda d: d["optimize"][0]["objective"].update(aggregate="median"), ["optimize", 0, "objective", "aggregate"],
     "optimize[0].objective.aggregate"),
    (lambda d: d["optimize"][0].update(solver={"starts": 0}), ["optimize", 0, "solver", "starts"],
     "optimize[0].solver.starts"),
    (lambda d: d["postures"]["sweep"].pop("num"), ["postures", "sweep"], "postures[0].sweep.num"),
    (lambda d: d.update(seed=-1), ["seed"], "seed"),
    (lambda d: d["figures"][0].update(kind="movie"), ["figures", 0, "kind"], "figures[0].kind"),
]


def _paths(error):
    """The paths of an error and of the errors under it (a oneOf or anyOf reports its branches' errors there)."""
    yield list(error.absolute_path)
    for sub in error.context or ():
        yield from _paths(sub)


@pytest.mark.parametrize("mutate, path, key", MUTATIONS, ids=[m[2] for m in MUTATIONS])
def test_schema_refuses_what_the_loader_refuses(validator, mutate, path, key):
    """Each mistake is marked by the JSON Schema (at or below the path an editor would underline) and refused by
    the loader naming the same key."""
    data = _starter()
    mutate(data)
    errors = list(validator.iter_errors(data))
    assert errors, key
    paths = [p for e in errors for p in _paths(e)]
    assert any(p[: len(path)] == path for p in paths), paths
    with pytest.raises(StudyError) as info:
        validate_study(data)
    assert key in [k for k, _ in info.value.problems], info.value.problems


@pytest.mark.parametrize("text, ok", [("2/3", True), ("sqrt(2)", True), ("-sqrt(3)/2", True), ("1e-3", True),
                                      (" 0.5 ", True), ("two", False), ("2/", False), ("sqrt(-2)", False)])
def test_numbers_as_text_agree_with_the_loader(validator, text, ok):
    data = _starter()
    data["designs"][0]["limits"]["elbow"] = text if not text.startswith("-") else "sqrt(3)/2"
    data["actuators"][2]["joints"]["joint2"] = text
    schema_ok = not list(validator.iter_errors(data))
    try:
        validate_study(data)
        loader_ok = True
    except StudyError:
        loader_ok = False
    assert schema_ok == loader_ok == ok


# ------------------------------------------------------------------------------------------------------------------
# actdesign init
# ------------------------------------------------------------------------------------------------------------------
def test_init_writes_a_valid_commented_study(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["init", "arm_study"]) == 0
    assert "wrote arm_study.yaml" in capsys.readouterr().out
    text = (tmp_path / "arm_study.yaml").read_text()
    assert text.startswith("# Question:") and text.count("\n#") >= 10
    study = validate_study(yaml.safe_load(text))
    assert study.name == "arm_study" and study.arm.gravity > 0
    assert any(len(a.joints) == 2 for a in study.actuators)  # a bi-articular actuator
    assert study.optimize and all(a.limit.bounds for a in study.actuators) and study.figures
    assert main(["init", "second.yaml"]) == 0 and (tmp_path / "second.yaml").is_file()  # the suffix is optional


def test_init_never_replaces_a_file_nor_writes_through_a_link(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.yaml").write_text("my own notes\n")
    assert main(["init", "mine"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mine.yaml exists" in err
    assert (tmp_path / "mine.yaml").read_text() == "my own notes\n"
    target = tmp_path / "elsewhere.txt"
    os.symlink(target, tmp_path / "link.yaml")  # a dangling link at the name
    assert main(["init", "link"]) == 2
    assert not target.exists() and os.path.islink(tmp_path / "link.yaml")


@pytest.mark.parametrize("name", ["my study", "../up", "1st", "", "-x", "a" * 65, "x\n", "sub/dir"])
def test_init_refuses_a_bad_name(name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["init", "--", name]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected a study name" in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow  # two real processes and a study: about 30 s
def test_init_then_run_from_the_command_line(tmp_path):
    """`actdesign init x && actdesign run x.yaml` in a fresh folder, through real processes; the optimum it reports
    is recomputed from its limits with the library (exact force sets of the same arm)."""
    init = subprocess.run(ACTDESIGN + ["init", "x"], capture_output=True, text=True, env=cli_env(), cwd=tmp_path,
                          timeout=120)
    assert init.returncode == 0, init.stderr
    run = subprocess.run(ACTDESIGN + ["run", "x.yaml"], capture_output=True, text=True, env=cli_env(),
                         cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr
    out = tmp_path / "results" / "x"
    assert "results/x/report.md" in run.stdout and run.stderr == ""
    assert (out / "report.md").is_file() and len(list((out / "figures").glob("*.png"))) == 3
    doc = json.loads((out / "results.json").read_text())
    problem = doc["problems"][0]
    optimum = next(d for d in doc["designs"] if d["name"] == problem["optimum"][0])
    limits = np.array([a["upper"] for a in optimum["actuators"]])
    assert limits.sum() == pytest.approx(40.0, rel=1e-9)  # the budget
    assert 0 <= limits[2] <= 25 + 1e-9  # limit_bounds of the bi-articular actuator
    arm = PlanarArm([0.4, 0.3], [2.0, 1.2], gravity=9.81)
    q = np.deg2rad(np.column_stack([np.full(33, 30.0), np.linspace(10, 170, 33)]))
    act = Actuation(np.array(optimum["alignment"]), limits)
    ref = capability_polytope(arm, act, q, measure="MFE").indices().w_m.mean()
    assert problem["result"]["value"] == pytest.approx(ref, rel=1e-6)
    conventional = Actuation(np.eye(2), np.array([25.0, 15.0]))
    assert ref > capability_polytope(arm, conventional, q, measure="MFE").indices().w_m.mean()


# ------------------------------------------------------------------------------------------------------------------
# actdesign --version
# ------------------------------------------------------------------------------------------------------------------
def test_version_names_the_installed_distribution(capsys):
    """In this process; test_cli runs the console script's ``--version``."""
    assert main(["--version"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out.strip() == f"actdesign {version('actdesign')}"


def test_help_lists_every_command(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for command in ("init", "run", "check", "batch", "schema"):
        assert command in text


def test_starter_refuses_a_bad_name():
    with pytest.raises(ValueError, match="expected a study name"):
        starter_study("no spaces")
