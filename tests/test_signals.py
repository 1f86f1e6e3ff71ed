"""Ctrl-C (SIGINT) and SIGTERM stop all work of the real ``actdesign`` command within seconds, in ``run`` (during an
IPOPT multi-start, which swallows the interrupt) and in ``batch`` (whose workers must not compute on): finished
studies stay intact, unfinished ones are absent, and the exit is non-zero with one line."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cli_support import ACTDESIGN, QUICK_STUDY, cli_env  # noqa: E402

from optimize.study.output import PARTIAL_DIR, current_hash  # noqa: E402

#: a multi-start IPOPT problem that runs for minutes (free moment arms, hundreds of starts)
LONG = """\
name: long_ipopt
arm: {type: planar, lengths: [1.0, 1.0], masses: [1.0, 0.5]}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 2/3, bounds: [0, 2]}}
designs:
  - {name: all}
postures: {type: sweep, fixed: {joint1: 30}, sweep: {joint: joint2, start: 5, stop: 175, num: 60}}
evaluate: {measures: [MFE]}
optimize:
  - name: ratio_and_split
    start: all
    budget: 2
    free_alignment: {biarticular: {joint1: [0.2, 1.4], joint2: [0.2, 1.4]}}
    fixed_column_norms: [biarticular]
    objective: {measure: MFE, index: w_m, aggregate: min}
    solver: {starts: 1000}
"""


#: bound on how long the stop may take; the promise is "a few seconds", the margin is for a loaded machine
STOP_GUARD_S = 30.0


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(entry))
    found, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in found:
                found.add(c)
                todo.append(c)
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for p in pids:
        try:
            with open(f"/proc/{p}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] != "Z":
                    alive.add(p)
        except OSError:
            pass
    return alive


def _wait_for_line(stream, needle: str, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([stream], [], [], 1.0)
        if ready:
            line = stream.readline()
            if not line:
                return False
            if needle in line:
                return True
    return False


def _wait_for_ipopt(pid: int, timeout: float) -> bool:
    """Whether the process (or one below it) loaded CasADi's IPOPT plug-in within ``timeout`` (it is loaded when
    the NLP is built, right before the first solve; IPOPT's own banner sits in a pipe buffer until exit)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for p in {pid} | _descendants(pid):
            try:
                with open(f"/proc/{p}/maps") as fh:
                    if "ipopt" in fh.read():
                        return True
            except OSError:
                pass
        time.sleep(0.5)
    return False


def _stop_and_check(proc, sig, expected_code: int):
    """Send ``sig`` to the command alone (not its group), then check that it and every process it started end."""
    below = _descendants(proc.pid)
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=STOP_GUARD_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"actdesign was still running {STOP_GUARD_S} s after the signal")
    stopped = time.monotonic() - t0
    deadline = time.monotonic() + 10
    while _alive(below) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = _alive(below)
    if left:
        os.killpg(proc.pid, signal.SIGKILL)
    assert not left, f"processes still running after the command ended: {sorted(left)}"
    assert proc.returncode == expected_code, (proc.returncode, err)
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("actdesign: "), err
    return stopped, lines[0]


def _default_sigint() -> None:
    """In the child before it runs: SIGINT back to its default action. A process started in the background of a
    non-interactive shell (``make test-slow &``, nohup) has SIGINT ignored, and a child inherits that; Python then
    keeps it ignored, as it should, and a Ctrl-C test would wait for a signal that can never act."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)  # nohup ignores it the same way


def _start(args, cwd):
    return subprocess.Popen(ACTDESIGN + [str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=cli_env(), cwd=cwd, start_new_session=True, preexec_fn=_default_sigint)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_run_stops_during_an_ipopt_multistart(tmp_path, sig, code):
    study = tmp_path / "long.yaml"
    study.write_text(LONG)
    proc = _start(["run", study, "--out", tmp_path / "res"], tmp_path)
    try:
        assert _wait_for_ipopt(proc.pid, 240), "IPOPT never started"
        time.sleep(3.0)  # well inside the multi-start
        _, line = _stop_and_check(proc, sig, code)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert ("interrupted" if sig == signal.SIGINT else "terminated") in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml"]  # nothing written, no staging left


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_batch_stops_its_workers_and_keeps_finished_studies(tmp_path, sig, code):
    cfg = tmp_path / "cfg"
    cfg.mkdir()
    (cfg / "a_quick.yaml").write_text(QUICK_STUDY.format(name="quick"))
    (cfg / "b_long.yaml").write_text(LONG)
    (cfg / "c_long.yaml").write_text(LONG.replace("name: long_ipopt", "name: long_ipopt2"))
    out = tmp_path / "out"
    proc = _start(["batch", cfg, "--out", out, "--jobs", "2"], tmp_path)
    try:
        assert proc.stdout is not None
        assert _wait_for_line(proc.stdout, "done quick", 240), "the quick study never finished"
        time.sleep(2.0)  # the long studies are computing in the workers
        assert len(_descendants(proc.pid)) >= 2
        _stop_and_check(proc, sig, code)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert current_hash(out / "quick") is not None
    json.loads((out / "quick" / "results.json").read_text())
    assert not (out / "long_ipopt").exists() and not (out / "long_ipopt2").exists()
    assert not (out / PARTIAL_DIR).exists()


def test_workers_die_when_the_batch_process_is_killed(tmp_path):
    """SIGKILL to the batch process alone (no clean-up can run): its forkserver and workers die with it
    (PR_SET_PDEATHSIG along the chain), instead of computing on as orphans."""
    cfg = tmp_path / "cfg"
    cfg.mkdir()
    (cfg / "b_long.yaml").write_text(LONG)
    (cfg / "c_long.yaml").write_text(LONG.replace("name: long_ipopt", "name: long_ipopt2"))
    proc = _start(["batch", cfg, "--out", tmp_path / "out", "--jobs", "2"], tmp_path)
    try:
        assert _wait_for_ipopt(proc.pid, 240), "IPOPT never started in a worker"
        below = _descendants(proc.pid)
        assert len(below) >= 3  # the forkserver and two workers (and the resource tracker)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while _alive(below) and time.monotonic() < deadline:
            time.sleep(0.2)
        left = _alive(below)
        for p in left:
            os.kill(p, signal.SIGKILL)
        assert not left, f"processes left computing after the batch was killed: {sorted(left)}"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_while_the_command_starts_ends_it_in_one_line(sig, code):
    """A Ctrl-C in the seconds the command takes to import printed a Python traceback and ended with the raw signal
    status. The entry point catches the signals before it imports the command: the signal is sent by the import of
    optimize.cli itself (a finder placed before the real one), so the moment is certain."""
    script = f"""
import importlib.abc, os, signal, sys, time
class Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == "optimize.cli":
            os.kill(os.getpid(), {int(sig)})
            time.sleep(5)
        return None
sys.meta_path.insert(0, Finder())
import actdesign_cli
sys.exit(actdesign_cli.main())
"""
    proc = subprocess.run([sys.executable, "-c", script, "--version"], capture_output=True, text=True, env=cli_env(),
                          timeout=60)
    assert proc.returncode == code, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"actdesign: {'interrupted (Ctrl-C)' if sig == signal.SIGINT else f'terminated ({sig.name})'} while "
        "starting: nothing was written"]
    assert proc.stdout == ""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_after_the_command_finished_keeps_its_exit_code(sig):
    """A hostile tester's SIGTERM that landed after `run` had written its result and said so, while the interpreter
    shut down, ended it with 143 and no word. The signal is sent here right after the command returns: it is ignored
    (a handler would not do: CPython resets handled signals to their default late in its shutdown, where a
    regression tester's signals still killed the process, but keeps ignored ones)."""
    script = f"""
import os, signal, sys, time
import actdesign_cli
code = actdesign_cli.main()
os.kill(os.getpid(), {int(sig)})
time.sleep(0.3)
sys.exit(code)
"""
    proc = subprocess.run([sys.executable, "-c", script, "--version"], capture_output=True, text=True, env=cli_env(),
                          timeout=60)
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    assert proc.stdout.startswith("actdesign ") and proc.stderr == ""
