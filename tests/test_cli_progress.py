"""Progress on a terminal and failed design problems.

* ``run`` draws the stages a run reports (:mod:`optimize.progress`: designs evaluated, problems, Pareto points,
  starts) as bars when stdout is a terminal, and prints nothing of it with ``--quiet`` or into a file or pipe; shown
  with a fake sequence of reports, in process with a terminal-like stdout, and through a real process on a
  pseudo-terminal.
* A run some of whose design problems failed is written, prints one line per failed problem and exits 1; in a batch
  such a study is written and marked partial (summary.csv, summary.md with its error text, escaped), the batch exits
  1, and a rerun that skips it keeps it partial.
"""

from __future__ import annotations

import concurrent.futures
import csv
import io
import json
import os
import pty
import re
import select
import subprocess
import time
from pathlib import Path

import pytest
from cli_support import ACTDESIGN, QUICK_STUDY, cli_env
from rich.console import Console
from rich.progress import Progress

from optimize import progress
from optimize.cli import StageDisplay, main
from optimize.study import batch

PROBLEM_STUDY = QUICK_STUDY.replace("limit: 10}}", "limit: {{value: 10, bounds: [1, 20]}}}}").replace(
    "limit: 5}}", "limit: {{value: 5, bounds: [0, 20]}}}}") + """\
optimize:
  - {{name: split, budget: 25, objective: {{measure: MFE, index: w_m, representation: polytope}}}}
"""
_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b\][^\x07]*\x07|\r")


def _plain(text: str) -> str:
    return _ANSI.sub("", text)


class _Terminal(io.StringIO):
    """A stdout that says it is a terminal."""

    def isatty(self) -> bool:
        return True


# ------------------------------------------------------------------------------------------------------------------
# the display, fed a sequence of reports
# ------------------------------------------------------------------------------------------------------------------
def test_stage_display_nests_the_stages_and_prints_how_problems_ended():
    screen = io.StringIO()
    bars = Progress(console=Console(file=screen, force_terminal=True, width=120), auto_refresh=False)
    display = StageDisplay(bars)

    def shown() -> dict:
        return {_plain(t.description).split(" ")[0]: (t.completed, t.total) for t in bars.tasks}

    with progress.listening(display):
        for k in range(4):
            progress.report("evaluate", k, 3, f"design{k}")
        progress.report("problem", 0, 2, "front")
        progress.report("pareto point", 0, 7, "bound 0.5")
        progress.report("start", 0, 4)
        progress.report("start", 3, 4)
        assert shown() == {"designs": (3, 3), "problems": (0, 2), "Pareto": (0, 7), "starts": (3, 4)}
        progress.report("pareto point", 1, 7, "bound 0.6", "solved")  # the starts belonged to the point before
        assert shown() == {"designs": (3, 3), "problems": (0, 2), "Pareto": (1, 7)}
        progress.report("problem", 1, 2, "front", "solved: 7 of 7 points")
        progress.report("problem", 1, 2, "[red]odd")  # a name is shown as written, never as markup
        progress.report("start", 2, 16)
        assert shown() == {"designs": (3, 3), "problems": (1, 2), "starts": (2, 16)}
        progress.report("problem", 2, 2, "[red]odd", "failed")
    progress.report("problem", 2, 2, "after")  # nobody listens any more: nothing happens
    assert shown()["problems"] == (2, 2) and "starts" not in shown()
    descriptions = [t.description for t in bars.tasks]
    assert any("\\[red]odd" in d for d in descriptions), descriptions
    lines = _plain(screen.getvalue()).splitlines()
    assert "problem front: solved: 7 of 7 points" in lines and "problem [red]odd: failed" in lines


# ------------------------------------------------------------------------------------------------------------------
# run, in process: terminal, --quiet, a file
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("stdout, quiet, shows", [(_Terminal, False, True), (_Terminal, True, False),
                                                  (io.StringIO, False, False)], ids=["terminal", "quiet", "file"])
def test_run_shows_progress_only_on_a_terminal(stdout, quiet, shows, tmp_path, monkeypatch):
    study = tmp_path / "p.yaml"
    study.write_text(PROBLEM_STUDY.format(name="p"))
    out = stdout()
    monkeypatch.setattr("sys.stdout", out)
    args = ["run", str(study), "--out", str(tmp_path / "out"), "--no-figures"] + (["--quiet"] if quiet else [])
    assert main(args) == 0
    text = _plain(out.getvalue())
    assert text.rstrip().splitlines()[-1].startswith("wrote ")
    assert ("problem split: solved" in text) == shows, text
    if not shows:
        assert text.count("\n") == 1, text  # the closing line alone


# ------------------------------------------------------------------------------------------------------------------
# run, through a real process on a pseudo-terminal
# ------------------------------------------------------------------------------------------------------------------
def _run_on_a_terminal(argv: list[str], cwd) -> tuple[int, str, str]:
    master, slave = pty.openpty()
    env = {**cli_env(), "TERM": "xterm-256color", "COLUMNS": "120", "LINES": "40"}
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=slave, stderr=subprocess.PIPE, env=env, cwd=cwd)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + 300
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if not ready:
                if proc.poll() is not None:
                    break
                continue
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
    code = proc.wait(timeout=60)
    return code, b"".join(chunks).decode("utf-8", "replace"), proc.stderr.read().decode() if proc.stderr else ""


@pytest.mark.slow
def test_real_run_on_a_pseudo_terminal_shows_progress_and_quiet_does_not(tmp_path):
    study = tmp_path / "p.yaml"
    study.write_text(PROBLEM_STUDY.format(name="p"))
    code, screen, err = _run_on_a_terminal(ACTDESIGN + ["run", str(study), "--out", str(tmp_path / "a")], tmp_path)
    assert code == 0 and "Traceback" not in err, err
    text = _plain(screen)
    assert "problem split: solved" in text and "wrote " in text
    assert "\x1b[" in screen  # drawn as a terminal display
    code, screen, err = _run_on_a_terminal(ACTDESIGN + ["run", str(study), "--out", str(tmp_path / "b"), "--quiet"],
                                           tmp_path)
    assert code == 0, err
    assert _plain(screen).strip().startswith("wrote ") and "problem split" not in screen


# ------------------------------------------------------------------------------------------------------------------
# failed design problems: run
# ------------------------------------------------------------------------------------------------------------------
FAILURE = {"problem": "split", "error": "IPOPT failed from all 4 starts:\n['Infeasible_Problem_Detected']",
           "hint": "try solver.starts: 16"}


def _with_failures(render, failures):
    def patched(run, **kw):
        outputs = render(run, **kw)
        outputs.run["failed_problems"] = [dict(f) for f in failures]
        return outputs

    return patched


def test_run_with_a_failed_problem_writes_its_results_prints_one_line_and_exits_1(tmp_path, monkeypatch, capsys):
    import optimize.cli as cli

    monkeypatch.setattr(cli, "render", _with_failures(cli.render, [FAILURE, {"problem": "other", "error": "boom"}]))
    study = tmp_path / "p.yaml"
    study.write_text(PROBLEM_STUDY.format(name="p"))
    out = tmp_path / "out"
    assert main(["run", str(study), "--out", str(out), "--no-figures"]) == 1
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [
        "actdesign: problem split failed: IPOPT failed from all 4 starts: ['Infeasible_Problem_Detected'] "
        "(hint: try solver.starts: 16)",
        "actdesign: problem other failed: boom"]
    assert captured.out.startswith("wrote ") and "problems failed" in captured.out
    assert (out / "report.md").is_file() and (out / "results.json").is_file()
    assert json.loads((out / "run.json").read_text())["failed_problems"][0]["problem"] == "split"


# ------------------------------------------------------------------------------------------------------------------
# failed design problems: batch
# ------------------------------------------------------------------------------------------------------------------
class _InProcessRunner:
    """The batch's local runner, in this process (so that the test's patch of the worker reaches it)."""

    failures: dict = {}

    def __init__(self, jobs: int):
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)

    def submit(self, payload):
        def work():
            outputs = batch.execute(payload, figures=False)
            if payload["name"] in self.failures:
                outputs.run["failed_problems"] = self.failures[payload["name"]]
            return outputs

        return self.pool.submit(work)

    def as_completed(self, futures):
        return concurrent.futures.as_completed(futures)

    def close(self):
        self.pool.shutdown(wait=True)

    abort = close


LONG = "x" * 900


def test_batch_marks_a_study_with_failed_problems_partial(tmp_path, monkeypatch, capsys):
    src = tmp_path / "cfg"
    src.mkdir()
    for name in ("aa", "bb"):
        (src / f"{name}.yaml").write_text(PROBLEM_STUDY.format(name=name))
    failure = {"problem": "split", "error": "a | b *bold* [link](x) <b>\nnext line " + LONG, "hint": "more starts"}
    monkeypatch.setattr(_InProcessRunner, "failures", {"bb": [failure]})
    monkeypatch.setattr(batch, "_LocalRunner", _InProcessRunner)
    out = tmp_path / "out"
    assert main(["batch", str(src), "--out", str(out), "--jobs", "1"]) == 1
    captured = capsys.readouterr()
    assert "[2/2] partial bb: problem split failed: a | b" in captured.out or \
        "[1/2] partial bb: problem split failed: a | b" in captured.out
    assert "2 studies, 0 failed, 1 partial" in captured.out
    assert captured.err.startswith("actdesign: study bb partial: problem split failed: a | b *bold* [link](x) <b> "
                                   "next line xxx")
    assert (out / "bb" / "report.md").is_file() and (out / "aa" / "report.md").is_file()
    rows = {r["study"]: r for r in csv.DictReader((out / "summary.csv").open())}
    assert rows["aa"]["status"] == "done" and rows["aa"]["error"] == ""
    assert rows["bb"]["status"] == "partial" and rows["bb"]["error"].startswith("problem split failed: a | b")
    md = (out / "summary.md").read_text()
    assert "1 partial (written, some design problems failed), 0 failed" in md
    assert "| [bb](bb/report.md) | partial |" in md
    error_line = next(ln for ln in md.splitlines() if ln.startswith("- `bb`"))
    assert error_line.startswith("- `bb` (bb.yaml), partial: problem split failed: a \\| b \\*bold\\* \\[link\\](x) "
                                 "\\<b\\> next line xxx")
    assert error_line.endswith("... (the whole text is in summary.csv)") and len(error_line) < 650  # capped
    assert LONG in rows["bb"]["error"]  # the whole text is there
    assert "\n" not in error_line and md.count("next line") == 1
    # a rerun skips both (results current) and keeps bb partial: the batch still exits 1
    monkeypatch.setattr(_InProcessRunner, "failures", {})
    assert main(["batch", str(src), "--out", str(out), "--jobs", "1"]) == 1
    rows = {r["study"]: r for r in csv.DictReader((out / "summary.csv").open())}
    assert rows["aa"]["status"] == "skipped" and rows["bb"]["status"] == "partial"
    assert "problem split failed" in rows["bb"]["error"]


def test_batch_report_ok_counts_partial_studies_as_not_ok():
    done = batch.BatchEntry("a", "a.yaml", "done", "h")
    partial = batch.BatchEntry("b", "b.yaml", "partial", "h", error="problem p failed: x")
    assert batch.BatchReport(Path("."), (done,)).ok
    report = batch.BatchReport(Path("."), (done, partial))
    assert not report.ok and report.partial == (partial,) and report.failed == ()


@pytest.mark.parametrize("text, shown", [
    ("plain", "plain"),
    ("a|b", "a\\|b"),
    ("*x* snake_case `z`", "\\*x\\* snake_case \\`z\\`"),
    ("[t](http://e) <script>", "\\[t\\](http://e) \\<script\\>"),
    ("two\nlines\r\n\tand tabs", "two lines and tabs"),
    ("esc \x1b[31m red", "esc \\\\x1b\\[31m red"),  # printable escapes ESC, markdown the backslash
])
def test_md_text_escapes_markup_and_keeps_one_line(text, shown):
    assert batch.md_text(text) == shown
    assert batch.md_text("y" * 50, 10) == "yyyyyyy..."
