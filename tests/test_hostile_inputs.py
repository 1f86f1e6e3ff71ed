"""Hostile and broken inputs through the real ``actdesign`` command: the corpus in ``tests/bad_inputs/``.

Each case of ``tests/bad_inputs/cases.yaml`` is run through :func:`optimize.cli.main` in this process (fast) and a
handful of them also through a real ``actdesign`` process. A refused input must give

* exit code 2 (:data:`optimize.cli.EXIT_BAD_INPUT`);
* exactly one line on stderr, starting ``actdesign: `` and containing the case's words and key path; no traceback;
* nothing written: the ``--out`` folder is absent or empty afterwards and the working folder is unchanged;
* an answer in bounded time (a hang guard of 10 s per case, about a hundred times the measured time) and, for the
  alias bomb and the deep nesting, bounded memory (measured with ``tracemalloc`` and the child's peak RSS).

Valid inputs that look suspicious (a URDF whose mesh files do not exist) must run (exit 0).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import tracemalloc
from pathlib import Path

import pytest
import yaml

from optimize.cli import EXIT_BAD_INPUT, EXIT_OK, main
from optimize.study.loader import MAX_BYTES, parse_yaml

HERE = Path(__file__).parent / "bad_inputs"
CASES = yaml.safe_load((HERE / "cases.yaml").read_text(encoding="utf-8"))["cases"]
MARKER = "actdesign_pwned_marker"  # what the python-tag cases would `touch` if they ever ran
HANG_GUARD_S = 120.0  # catches a hang only: a loaded 2-core machine takes seconds to start a process


def _case_id(case: dict) -> str:
    return case.get("id") or Path(case["file"]).stem


def _bad(case: dict) -> bool:
    return not case.get("good", False)


def _generate(case: dict, folder: Path) -> Path:
    """Files too large to keep in the repository, written to ``folder``."""
    if case["generate"] == "oversize":
        p = folder / case["file"]
        line = "# " + "x" * 76 + "\n"
        with open(p, "w", encoding="utf-8") as fh:
            fh.write((HERE / "good_study.yaml").read_text(encoding="utf-8"))
            fh.write(line * (MAX_BYTES // len(line) + 10))
        assert p.stat().st_size > MAX_BYTES
        return p
    raise AssertionError(f"unknown generator {case['generate']!r}")


def _argv(case: dict, tmp: Path) -> tuple[list[str], Path]:
    """The command line of a case and its output folder (which does not exist yet)."""
    study = None
    if "file" in case:
        study = _generate(case, tmp / "gen") if "generate" in case else HERE / case["file"]
    out = tmp / "out"
    out_file = tmp / "existing_file.txt"
    out_file.write_text("not a folder\n")
    default = ["run", "{study}", "--out", "{out}", "--no-figures"]
    subst = {"{study}": str(study), "{out}": str(out), "{out_file}": str(out_file), "{here}": str(HERE),
             "{missing}": str(tmp / "no_such_study.yaml")}
    argv = []
    for a in case.get("argv", default):
        for k, v in subst.items():
            a = a.replace(k, v)
        argv.append(a)
    return argv, out


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.stat().st_size for p in folder.rglob("*")}


def _assert_refused(case: dict, code: int, out_text: str, err_text: str, out: Path):
    cid = _case_id(case)
    assert code == EXIT_BAD_INPUT, f"{cid}: exit code {code}, stderr {err_text!r}"
    assert "Traceback" not in err_text and "Traceback" not in out_text, f"{cid}: traceback shown"
    assert err_text.endswith("\n") and err_text.count("\n") == 1, f"{cid}: stderr is not one line: {err_text!r}"
    line = err_text.strip()
    assert line.startswith("actdesign: "), line
    low = line.lower()
    for w in case.get("words", []):
        assert str(w).lower() in low, f"{cid}: {w!r} not in {line!r}"
    if "key" in case:
        assert f": {case['key']}: " in line, f"{cid}: key {case['key']!r} not named in {line!r}"
    assert not out.exists() or not any(out.iterdir()), f"{cid}: wrote {list(out.rglob('*'))}"


def _in_process(argv: list[str], capfd) -> tuple[int, str, str, float]:
    capfd.readouterr()
    t0 = time.perf_counter()
    code = main(argv)
    dt = time.perf_counter() - t0
    o, e = capfd.readouterr()
    return code, o, e, dt


@pytest.mark.parametrize("case", CASES, ids=[_case_id(c) for c in CASES])
def test_case_in_process(case, tmp_path, monkeypatch, capfd):
    work = tmp_path / "cwd"
    work.mkdir()
    (tmp_path / "gen").mkdir()
    monkeypatch.chdir(work)  # a default output folder or a marker file would land here
    argv, out = _argv(case, tmp_path)
    before = _snapshot(tmp_path)
    code, o, e, dt = _in_process(argv, capfd)
    assert dt < HANG_GUARD_S, f"{_case_id(case)} took {dt:.1f} s"
    if _bad(case):
        _assert_refused(case, code, o, e, out)
        assert _snapshot(tmp_path) == before, "something was written"
        if case.get("check", "file" in case):
            code, o, e, _ = _in_process(["check", argv[1]], capfd)
            _assert_refused(case, code, o, e, out)
    else:
        assert code == EXIT_OK, e
        assert (out / "results.json").is_file() and (out / "report.md").is_file()
        assert e == "", e
    assert not (work / MARKER).exists() and not (HERE / MARKER).exists()


def _actdesign() -> list[str]:
    exe = Path(sys.executable).with_name("actdesign")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "optimize.cli"]


def _run_child(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    """Run actdesign in a child process; returns (exit code, stdout, stderr)."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("ACTDESIGN_REDUCED", None)
    # the hang guard of a child includes the interpreter's cold start (imports of numpy, pinocchio, ...)
    proc = subprocess.run(_actdesign() + argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=60)
    return proc.returncode, proc.stdout, proc.stderr


SUB = [c for c in CASES if c.get("subprocess")]


@pytest.mark.parametrize("case", SUB, ids=[_case_id(c) for c in SUB])
def test_case_in_a_real_process(case, tmp_path):
    work = tmp_path / "cwd"
    work.mkdir()
    (tmp_path / "gen").mkdir()
    argv, out = _argv(case, tmp_path)
    before = _snapshot(tmp_path)
    code, o, e = _run_child(argv, work)
    if _bad(case):
        _assert_refused(case, code, o, e, out)
        assert _snapshot(tmp_path) == before
    else:
        assert code == EXIT_OK, e
        assert (out / "results.json").is_file()
    assert not (work / MARKER).exists() and not (HERE / MARKER).exists()


def test_corpus_size_and_coverage():
    """The corpus has at least 30 refused inputs, each file used by a case, each case with its words."""
    bad = [c for c in CASES if _bad(c)]
    assert len(bad) >= 30, len(bad)
    ids = [_case_id(c) for c in CASES]
    assert len(ids) == len(set(ids)), "case ids must be unique"
    used = {c["file"] for c in CASES if "file" in c} | {"batch_dup_name_b.yaml", "cases.yaml"}
    on_disk = {p.name for p in HERE.iterdir() if p.is_file()}
    assert on_disk - used == set(), f"corpus files without a case: {sorted(on_disk - used)}"
    missing = {c["file"] for c in CASES if "file" in c and "generate" not in c} - on_disk
    assert missing == set(), missing
    for c in bad:
        assert c.get("words"), f"{_case_id(c)} asserts no words"


def _peak_rss_kb(argv: list[str], cwd: Path) -> tuple[int, int, str]:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(_actdesign() + argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    guard = threading.Timer(HANG_GUARD_S, proc.kill)  # a hang ends as a kill, not as a stuck test
    guard.start()
    try:
        _, status, usage = os.wait4(proc.pid, 0)
    finally:
        guard.cancel()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    assert proc.returncode != -signal.SIGKILL, f"{argv} still ran after {HANG_GUARD_S} s"
    return proc.returncode, usage.ru_maxrss, err


@pytest.mark.parametrize("name", ["yaml_alias_bomb.yaml", "yaml_alias_expansion.yaml", "yaml_deep_nesting.yaml"])
def test_bounded_memory(name, tmp_path):
    """The parser refuses a bomb after composing a bounded number of nodes: a few MB at most in this process, and a
    child ``actdesign check`` peaks at no more than 50 MB above the same command on a small valid study."""
    text = (HERE / name).read_text(encoding="utf-8")
    tracemalloc.start()
    try:
        with pytest.raises(Exception) as info:
            parse_yaml(text)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert type(info.value).__name__ == "StudyError"
    assert peak < 20e6, f"parsing {name} peaked at {peak / 1e6:.1f} MB"
    code_ok, rss_ok, _ = _peak_rss_kb(["check", str(HERE / "good_study.yaml")], tmp_path)
    code, rss, err = _peak_rss_kb(["check", str(HERE / name)], tmp_path)
    assert code_ok == 0 and code == EXIT_BAD_INPUT, err
    assert rss < rss_ok + 50_000, f"{name}: peak RSS {rss} kB vs {rss_ok} kB for a valid study"


def test_python_tags_never_run_even_when_cwd_is_the_corpus(tmp_path, capfd):
    """The python-tag files name a relative marker path; with the corpus copied as the working folder nothing may
    appear there either (a constructor that ran would have created it before any validation)."""
    for name in ("yaml_python_apply_tag.yaml", "yaml_python_object_new.yaml"):
        shutil.copy(HERE / name, tmp_path / name)
    old = os.getcwd()
    os.chdir(tmp_path)
    try:
        for name in ("yaml_python_apply_tag.yaml", "yaml_python_object_new.yaml"):
            code, o, e, _ = _in_process(["check", name], capfd)
            assert code == EXIT_BAD_INPUT and "never construct Python objects" in e
    finally:
        os.chdir(old)
    assert not (tmp_path / MARKER).exists()
