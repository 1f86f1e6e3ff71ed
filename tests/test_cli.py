"""The ``actdesign`` command: run writes the four outputs whose numbers the Python API reproduces, check validates
the catalogue, and bad input exits 2 with one line naming the key and writes nothing."""

from __future__ import annotations

import json
import subprocess
from importlib.metadata import version

import numpy as np
import pytest

from manipulability.actuation import Actuation
from manipulability.ellipsoids import ellipsoid_indices
from manipulability.paper import PAPER_C_COMP, case1, case2, conventional, paper_arm, paper_sweep
from optimize.cli import main

from cli_support import ACTDESIGN, CONFIGS, HEAVY_STUDY, cli_env as _env  # noqa: E402

GOOD = """\
name: ok
arm: {type: planar, lengths: [1, 1], masses: [1, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: 1}
  - {name: elbow, joints: {joint2: 1}, limit: 1}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: 1}
designs:
  - {name: case, alignment: [[1, 0, 1], [0, 1, 1]]}
postures: {type: list, angles: [[30, 60]]}
evaluate: {measures: [MFE]}
"""


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "paper"
    proc = subprocess.run(ACTDESIGN + ["run", str(CONFIGS / "paper_case1_vs_case2.yaml"), "--out", str(out)],
                          capture_output=True, text=True, env=_env(), cwd=tmp_path_factory.getbasetemp(),
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_run_writes_the_four_outputs(paper_run):
    out, proc = paper_run
    assert "report.md" in proc.stdout
    for name in ("report.md", "results.json", "indices.csv", "run.json"):
        assert (out / name).is_file()
    stems = ["fig3_mfe_force_region", "fig4_dme_acceleration_region", "fig5_ime_payload_force_region",
             "fig6_shapes_along_arm", "fig7_mfe_indices", "fig8_dme_indices", "fig9_ime_indices", "optimal_split"]
    for stem in stems:
        assert (out / "figures" / f"{stem}.png").stat().st_size > 1000
        assert (out / "figures" / f"{stem}.svg").stat().st_size > 1000
    report = (out / "report.md").read_text()
    for stem in stems:
        assert f"(figures/{stem}.png)" in report
    assert "## Optimal designs" in report and "certificate" in report
    run = json.loads((out / "run.json").read_text())
    assert "wall_time_s" in run and "host" in run
    assert not list(out.parent.glob(".partial*")) and not list(out.parent.glob(".actdesign-*"))


def test_results_recomputed_with_the_python_api(paper_run):
    out, _ = paper_run
    doc = json.loads((out / "results.json").read_text())
    assert doc["schema"] == "actdesign.results/1"
    assert doc["postures"]["count"] == 179
    q = paper_sweep(179)  # theta1 = 30 deg, theta2 from 1 to 179 deg: the study's sweep
    np.testing.assert_allclose(np.deg2rad(doc["postures"]["q_deg"]), q, rtol=1e-11)
    arm = paper_arm()
    rng = np.random.default_rng(0)
    sample = rng.choice(179, size=12, replace=False)
    refs = {"conventional": (conventional(), 1.0), "case1": (case1(), PAPER_C_COMP), "case2": (case2(), PAPER_C_COMP)}
    for name, (act, c) in refs.items():
        for measure in ("MFE", "DME", "IME"):
            mp = 0.5 if measure == "IME" else None
            ref = ellipsoid_indices(arm, act, q[sample], measure=measure, c_comp=c, payload_mass=mp,
                                    check_fidelity=False)
            for w in ("w_v", "w_m", "w_r"):
                got = np.array(doc["indices"][name][measure]["ellipsoid"][w]["values"])[sample]
                np.testing.assert_allclose(got, getattr(ref, w), rtol=1e-10)
    # the optimum: rebuild its actuation from the file and recompute its indices and the objective value
    problem = next(p for p in doc["problems"] if p["name"] == "split_mfe_wv")
    d = next(x for x in doc["designs"] if x["name"] == problem["optimum"][0])
    act = Actuation(np.array(d["alignment"]), np.array([a["upper"] for a in d["actuators"]]))
    assert d["total_output"] == pytest.approx(2.0, rel=1e-9)
    ref = ellipsoid_indices(arm, act, q, measure="MFE", c_comp=d["c_comp"], check_fidelity=False)
    np.testing.assert_allclose(doc["indices"][d["name"]]["MFE"]["ellipsoid"]["w_v"]["values"], ref.w_v, rtol=1e-10)
    assert problem["result"]["value"] == pytest.approx(float(np.mean(ref.w_v)), rel=1e-9)
    # never worse than its start (case 1) or the conventional arm
    assert problem["result"]["value"] >= problem["result"]["start_value"] * (1 - 1e-9)
    assert problem["result"]["improvement_over_conventional"] > 1.0
    # the CSV row for one posture of case 2
    rows = [r.split(",") for r in (out / "indices.csv").read_text().splitlines()[1:]]
    row = next(r for r in rows if r[0] == str(sample[0]) and r[4] == "case2" and r[5] == "DME")
    ref = ellipsoid_indices(arm, case2(), q[sample[0]], measure="DME", c_comp=PAPER_C_COMP, check_fidelity=False)
    np.testing.assert_allclose([float(v) for v in row[7:10]], [ref.w_v, ref.w_m, ref.w_r], rtol=1e-10)


def test_check_every_config(capsys):
    paths = sorted(str(p) for p in CONFIGS.glob("*.yaml"))
    assert len(paths) >= 6
    rc = main(["check", *paths])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert captured.out.count(": ok (") == len(paths)


UNSOLVABLE = """\
name: unsolvable
arm: {type: planar, lengths: [0.4, 0.35, 0.15], masses: [3.0, 2.0, 0.8], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 30, bounds: [1, 60]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 20, bounds: [1, 40]}}
  - {name: wrist, joints: {joint3: 1}, limit: {value: 6, bounds: [1, 20]}}
postures: {type: list, angles: [[0, 40, 20], [30, 60, 10]]}
evaluate: {measures: [MFE]}
optimize:
  - {name: fine, objective: {measure: MFE, index: w_m, representation: polytope}}
  - {name: no_solver, objective: {measure: MFE, index: w_m, representation: ellipsoid}}
"""


def test_check_names_a_problem_no_solver_can_take(tmp_path, capsys):
    """The paper ellipsoid of a redundant arm under gravity is neither convex in the limits nor an IPOPT form:
    ``check`` says so for that problem, before a run would fail on it, and exits 2."""
    study = tmp_path / "unsolvable.yaml"
    study.write_text(UNSOLVABLE)
    rc = main(["check", str(study)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith(f"actdesign: {study}: optimize[1] (no_solver): no back end solves "
                                               "this problem: "), err
    assert not (tmp_path / "results").exists()


# ------------------------------------------------------------------------------------------------------------------
# bad input: exit code 2, one line naming the key, nothing written
# ------------------------------------------------------------------------------------------------------------------
BAD = {
    "unknown_key": (GOOD + "colour: red\n", "colour: unknown key"),
    "wrong_type": (GOOD.replace("lengths: [1, 1]", "lengths: one"), "arm.lengths: expected a list"),
    "negative_limit": (GOOD.replace("joints: {joint2: 1}, limit: 1", "joints: {joint2: 1}, limit: -1"),
                       "actuators[1].limit: expected a positive number, got -1"),
    "crossed_limits": (GOOD.replace("joints: {joint2: 1}, limit: 1",
                                    "joints: {joint2: 1}, limit: {lower: 2, upper: 1}"),
                       "actuators[1].limit.lower: expected lower < upper"),
    "alignment_shape": (GOOD.replace("alignment: [[1, 0, 1], [0, 1, 1]]", "alignment: [[1, 0, 1]]"),
                        "designs[0].alignment: expected 2 rows"),
    "alignment_columns": (GOOD.replace("alignment: [[1, 0, 1], [0, 1, 1]]", "alignment: [[1, 0], [0, 1]]"),
                          "designs[0].alignment: expected 3 columns"),
    "unknown_joint": (GOOD.replace("joints: {joint2: 1}", "joints: {knee: 1}"),
                      "actuators[1].joints.knee: unknown joint 'knee'"),
    "unknown_frame": ("""\
arm: {type: urdf, path: %s, tip_frame: hand, task: position}
actuators: [{name: a, joints: {base_yaw: 1}, limit: 1}]
postures: {type: list, angles: [[0, 30, 60]]}
evaluate: {measures: [MFE]}
""" % (CONFIGS / "urdf" / "arm3.urdf"), "arm.tip_frame: frame 'hand' is not in the URDF"),
    "empty": ("", "the file is empty"),
    "not_yaml": ("arm: [1, 2\nactuators: {\n", "not valid YAML"),
    "python_tag": ("name: !!python/object/apply:os.system ['echo hi']\n" + GOOD.split("\n", 1)[1],
                   "name: line 1: YAML tag !!python/object/apply:os.system is refused"),
    "top_level_list": ("- 1\n- 2\n", "top level, got a list"),
    "duplicate_key": (GOOD + "seed: 1\nseed: 2\n", "seed: duplicate key"),
    "nan_limit": (GOOD.replace("joints: {joint2: 1}, limit: 1", "joints: {joint2: 1}, limit: .nan"),
                  "actuators[1].limit: expected a finite number"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_study_exits_2_with_one_line(case, tmp_path, capsys):
    text, expected = BAD[case]
    study = tmp_path / "bad.yaml"
    study.write_text(text)
    out = tmp_path / "out"
    rc = main(["run", str(study), "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("actdesign: ") and str(study) in lines[0]
    assert expected in lines[0], lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]
    # check says the same
    assert main(["check", str(study)]) == 2
    assert expected in capsys.readouterr().err


def test_console_script_exit_code_and_no_traceback(tmp_path):
    study = tmp_path / "bad.yaml"
    study.write_text(BAD["negative_limit"][0])
    proc = subprocess.run(ACTDESIGN + ["run", str(study), "--out", str(tmp_path / "o")], capture_output=True,
                          text=True, env=_env(), timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert "actuators[1].limit" in proc.stderr
    debug = subprocess.run(ACTDESIGN + ["--debug", "run", str(study)], capture_output=True, text=True, env=_env(),
                           timeout=120)
    assert debug.returncode == 2 and "Traceback" in debug.stderr


def test_version_prints_the_installed_version():
    proc = subprocess.run(ACTDESIGN + ["--version"], capture_output=True, text=True, env=_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"actdesign {version('actdesign')}\n"
    assert proc.stderr == ""


def test_out_pointing_at_a_file(tmp_path, capsys):
    study = tmp_path / "ok.yaml"
    study.write_text(GOOD)
    target = tmp_path / "afile"
    target.write_text("keep me")
    assert main(["run", str(study), "--out", str(target)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not a folder" in err and err.count("\n") == 1
    assert target.read_text() == "keep me"


def test_usage_errors_exit_2_in_one_line(capsys):
    assert main(["frobnicate"]) == 2
    assert main(["run"]) == 2
    assert main(["batch", "configs", "--jobs", "many"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(e.startswith("actdesign: error:") for e in err)


def test_a_failed_problem_exits_1_and_the_study_is_still_written(tmp_path, capsys):
    study = tmp_path / "heavy.yaml"
    study.write_text(HEAVY_STUDY)
    out = tmp_path / "out"
    assert main(["run", str(study), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("actdesign: problem hold failed") and "cannot hold the arm" in err[0]
    report = (out / "report.md").read_text()
    assert "**Problem `hold` failed**" in report and "What to try" in report
    doc = json.loads((out / "results.json").read_text())
    assert "cannot hold the arm" in doc["problems"][0]["error"]


def test_run_small_study_in_process(tmp_path, capsys):
    study = tmp_path / "ok.yaml"
    study.write_text(GOOD)
    out = tmp_path / "res"
    assert main(["run", str(study), "--out", str(out), "--no-figures"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert [d["name"] for d in doc["designs"]] == ["conventional", "case"]
    # rerun replaces the folder completely
    assert main(["run", str(study), "--out", str(out), "--no-figures"]) == 0
    assert json.loads((out / "results.json").read_text()) == doc


# ------------------------------------------------------------------------------------------------------------------
# singular postures and solver options through the command
# ------------------------------------------------------------------------------------------------------------------
SINGULAR_SWEEP = """\
name: sweep_with_ends
arm: {type: planar, lengths: [1, 1], masses: [1, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 0.5, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 0.5, bounds: [0, 2]}}
  - {name: bi, joints: {joint1: 1, joint2: 1}, limit: {value: 1, bounds: [0, 2]}}
postures: {type: sweep, fixed: {joint1: 30}, sweep: {joint: joint2, start: 0, stop: 180, num: 7}}
evaluate: {measures: [MFE]%s}
optimize:
  - {name: split, budget: 2, objective: {measure: MFE, index: w_m}%s}
"""


def test_sweep_over_singular_postures_fails_naming_the_key_and_runs_with_skip(tmp_path, capsys):
    """theta2 from 0 to 180 deg: by default the problem fails (exit 1, the evaluation is still written), one line
    naming the two singular postures and the keys to set; with evaluate.singular: skip exit 0, and report.md and
    results.json name the skipped postures."""
    study = tmp_path / "s.yaml"
    study.write_text(SINGULAR_SWEEP % ("", ""))
    assert main(["run", str(study), "--out", str(tmp_path / "fail"), "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("actdesign: problem split failed: 2 singular posture(s)")
    assert "#0 (30, 0 deg); #6 (30, 180 deg)" in err and "(hint: " in err
    assert "set optimize[0].singular: skip" in err and "evaluate.singular: skip" in err
    run = json.loads((tmp_path / "fail" / "run.json").read_text())
    assert [f["problem"] for f in run["failed_problems"]] == ["split"]
    study.write_text(SINGULAR_SWEEP % (", singular: skip", ""))
    out = tmp_path / "ok"
    assert main(["run", str(study), "--out", str(out), "--no-figures"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert [s["q_deg"] for s in doc["postures"]["skipped"]] == [[30.0, 0.0], [30.0, 180.0]]
    assert doc["postures"]["count"] == 5 and np.isfinite(doc["problems"][0]["result"]["value"])
    assert "#0 (30, 0 deg), #6 (30, 180 deg)" in (out / "report.md").read_text()


def test_check_names_the_singular_postures_a_problem_would_fail_on(tmp_path, capsys):
    """check said ok for the sweep over theta2 = 0 and 180 deg, and the run then failed the problem on them; check
    now says so in the run's words, and passes with singular: skip."""
    study = tmp_path / "s.yaml"
    study.write_text(SINGULAR_SWEEP % ("", ""))
    assert main(["check", str(study)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "optimize[0] (split): 2 singular posture(s)" in err
    assert "#0 (30, 0 deg); #6 (30, 180 deg)" in err and "set optimize[0].singular: skip" in err
    study.write_text(SINGULAR_SWEEP % (", singular: skip", ""))
    assert main(["check", str(study)]) == 0


@pytest.mark.parametrize("index, status", [("w_v", "Maximum_Iterations_Exceeded"), ("w_m", "MaxIterations")],
                         ids=["ipopt", "clarabel"])
def test_tiny_max_iter_fails_with_the_solver_status(index, status, tmp_path, capsys):
    """solver.max_iter: 1 reaches the back end: exit 1, one line with the problem, the solver's status and a hint;
    the study's evaluation is written without the problem's optimum."""
    study = tmp_path / "s.yaml"
    study.write_text(SINGULAR_SWEEP.replace("start: 0, stop: 180", "start: 10, stop: 170").replace(
        "index: w_m}%s", f"index: {index}}}, solver: {{starts: 2, max_iter: 1}}") % "")
    assert main(["run", str(study), "--out", str(tmp_path / "o"), "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("actdesign: problem split failed: ") and status in err and "(hint: " in err
    assert (tmp_path / "o" / "report.md").is_file()


def test_solver_option_errors_exit_2_naming_the_key(tmp_path, capsys):
    """Bad solver options and singular policies: exit 2, one line with the key path and the valid choices."""
    cases = [
        (SINGULAR_SWEEP % (", singular: ignore", ""), "evaluate.singular: expected one of error, skip, got 'ignore'"),
        (SINGULAR_SWEEP % ("", ", singular: 0"), "optimize[0].singular: expected one of error, skip, got 0"),
        (SINGULAR_SWEEP % ("", ", solver: {iterations: 5}"),
         "optimize[0].solver.iterations: unknown key; expected one of: name, starts, seed, max_iter, tol"),
        (SINGULAR_SWEEP % ("", ", solver: {tol: 1}"), "optimize[0].solver.tol: expected a number from 1e-14 to 0.01"),
    ]
    study = tmp_path / "bad.yaml"
    for text, expected in cases:
        study.write_text(text)
        assert main(["check", str(study)]) == 2, expected
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and expected in err, err


def test_check_refuses_a_sizing_problem_of_velocity_task_sets_alone(tmp_path, capsys):
    """Velocity task sets size speeds, no force limits: the sized design would have none. The run failed at the end
    with 'all limits are zero'; check now names the problem."""
    study = tmp_path / "v.yaml"
    study.write_text("""\
name: v
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 10, bounds: [0, 30]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 10, bounds: [0, 30]}}
postures: {type: list, angles: [[30, 60], [30, 90]]}
evaluate: {measures: [MFE]}
optimize:
  - {name: s, kind: sizing, candidates: [base], requirements: {task_sets: [{measure: velocity, box: [1, 1]}]}}
""")
    assert main(["check", str(study)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"actdesign: {study}: optimize[0] (s): velocity task sets alone size "
                                               "no force limits"), err


def test_debug_logs_the_traceback_of_a_failed_problem_and_an_empty_out_is_the_current_folder(tmp_path, caplog,
                                                                                             capsys, monkeypatch):
    """The hint of a failed problem says to run with --debug for the traceback: the traceback is logged at debug
    level (which --debug shows). ``--out ""`` is the current folder (refused for a run), not the default."""
    import logging

    study = tmp_path / "heavy.yaml"
    study.write_text(HEAVY_STUDY)
    with caplog.at_level(logging.DEBUG, logger="optimize.study.runner"):
        assert main(["run", str(study), "--out", str(tmp_path / "out"), "--no-figures", "--debug"]) == 1
    failed = [r for r in caplog.records if r.getMessage() == "problem hold failed"]
    assert failed and failed[0].exc_info is not None
    capsys.readouterr()
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(study), "--out", ""]) == 2
    assert "current folder" in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


def test_a_ctrl_c_while_the_command_reads_its_arguments_ends_in_one_line(monkeypatch, capsys):
    """Between the entry point's start-up handlers and the command's own, a Ctrl-C (in argparse, reading the
    version's metadata) ended in a traceback and the raw status: it is one line and 130."""
    import optimize.cli as cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_parser", interrupted)
    assert cli.main(["check", "x.yaml"]) == 130
    assert capsys.readouterr().err == "actdesign: interrupted (Ctrl-C) while starting: nothing was written\n"


def _file_size_cap(limit: int):
    def cap():
        import resource
        import signal

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write beyond the cap then fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return cap


def test_a_write_that_fails_says_so_and_keeps_the_earlier_result(tmp_path, monkeypatch):
    """A hostile tester's full disk (a file-size cap here): "study failed (OSError): [Errno 27] File too large", no
    word of what was kept. Now one line names the failure and says the earlier result is kept, which it is."""
    study = tmp_path / "s.yaml"
    monkeypatch.chdir(tmp_path)
    assert main(["init", "s"]) == 0
    out = tmp_path / "out"
    first = subprocess.run(ACTDESIGN + ["run", str(study), "--out", str(out), "--no-figures"], capture_output=True,
                           text=True, env=_env(), timeout=300)
    assert first.returncode == 0, first.stderr
    before = (out / "results.json").read_bytes()
    study.write_text(study.read_text().replace("seed: 0", "seed: 1", 1))
    proc = subprocess.run(ACTDESIGN + ["run", str(study), "--out", str(out), "--no-figures"], capture_output=True,
                          text=True, env=_env(), timeout=300, preexec_fn=_file_size_cap(4096))
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("actdesign: study failed: File too large") and "Traceback" not in proc.stderr
    assert "an earlier result of it is kept" in proc.stderr
    assert (out / "results.json").read_bytes() == before
