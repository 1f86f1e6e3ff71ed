"""The output folder's promises (docs/RELIABILITY.md): a user's folder is never replaced, staging never follows a
link, concurrent writers do not undo each other, crash leftovers are removed, a skip needs every output present, and
paths that cannot be written are refused before any work. CLI cases run the real ``actdesign`` command."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cli_support import ACTDESIGN, QUICK_STUDY, cli_env  # noqa: E402

from optimize.study.errors import StudyError  # noqa: E402
from optimize.study.output import (  # noqa: E402
    MARKER,
    PARTIAL_DIR,
    Staging,
    _signals_held,
    check_out_dir,
    check_study_dirs,
    current_hash,
    mark_folder,
    write_study_dir,
)


def _study(folder: Path, name: str = "quick") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{name}.yaml"
    p.write_text(QUICK_STUDY.format(name=name))
    return p


def _cli(*args, cwd=None, timeout=180):
    return subprocess.run(ACTDESIGN + [str(a) for a in args], capture_output=True, text=True, env=cli_env(),
                          cwd=cwd, timeout=timeout)


def _tree(folder: Path) -> dict:
    """Every path under ``folder`` with its bytes (links as their target text)."""
    out = {}
    for base, dirs, files in os.walk(folder):
        for n in files + dirs:
            p = Path(base) / n
            rel = p.relative_to(folder).as_posix()
            out[rel] = os.readlink(p) if p.is_symlink() else (p.read_bytes() if p.is_file() else None)
    return out


def _crash_a_writer(parent: Path, prefix: str, name: str) -> None:
    """A writer process that stages half a result under ``parent`` and is killed with SIGKILL."""
    code = textwrap.dedent(f"""
        import time
        from optimize.study.output import Staging
        s = Staging({str(parent)!r}, {prefix!r}).__enter__()
        (s.folder({name!r}) / "results.json").write_text("half")
        print("ready", flush=True)
        time.sleep(600)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=cli_env())
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)


def _one_line_refusal(proc, *words):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


def test_run_refuses_a_users_folder_and_leaves_it_untouched(tmp_path):
    study = _study(tmp_path / "cfg")
    user = tmp_path / "mine"
    (user / "sub").mkdir(parents=True)
    (user / "notes.txt").write_text("my notes")
    (user / "sub" / "data.csv").write_text("1,2")
    before = _tree(user)
    proc = _cli("run", study, "--out", user)
    _one_line_refusal(proc, "--out", str(user), "did not write")
    assert _tree(user) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg", "mine"]  # nothing written beside


def test_run_replaces_only_its_own_result(tmp_path):
    study = _study(tmp_path / "cfg")
    out = tmp_path / "res"
    first = _cli("run", study, "--out", out)
    assert first.returncode == 0, first.stderr
    marker = json.loads((out / MARKER).read_text())
    assert marker["kind"] == "study" and "results.json" in marker["files"]
    assert current_hash(out) == json.loads((out / "results.json").read_text())["study"]["content_hash"]
    inode = out.stat().st_ino
    again = _cli("run", study, "--out", out)
    assert again.returncode == 0, again.stderr
    assert out.stat().st_ino != inode  # a new folder renamed into place
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg", "res"]  # no staging left beside
    (out / "my_notes.txt").write_text("added by the user")
    third = _cli("run", study, "--out", out)
    _one_line_refusal(third, "my_notes.txt", "did not write")
    assert (out / "my_notes.txt").read_text() == "added by the user"
    assert (out / "results.json").is_file()


def test_run_into_an_empty_folder_and_a_new_path(tmp_path):
    study = _study(tmp_path / "cfg")
    (tmp_path / "empty").mkdir()
    for out in (tmp_path / "empty", tmp_path / "a" / "b" / "new"):
        proc = _cli("run", study, "--out", out)
        assert proc.returncode == 0, proc.stderr
        assert (out / "report.md").is_file() and (out / MARKER).is_file()


def test_a_users_empty_folder_is_written_into_and_keeps_its_mode(tmp_path):
    """An empty folder the user made (a private, setgid one) was moved away and replaced by a new folder with the
    default mode: a private results folder became world-readable. It is now written into, the same inode; a rerun,
    which replaces the result folder as a whole, keeps its mode."""
    out = tmp_path / "private"
    out.mkdir()
    os.chmod(out, 0o2700)
    inode = os.lstat(out).st_ino
    files = {"report.md": b"# one\n", "results.json": b"{}\n"}
    write_study_dir(out, files)
    assert os.lstat(out).st_ino == inode and (os.lstat(out).st_mode & 0o7777) == 0o2700
    assert (out / "report.md").read_bytes() == b"# one\n" and (out / MARKER).is_file()
    assert sorted(os.listdir(tmp_path)) == ["private"]  # no staging left beside it
    write_study_dir(out, {**files, "report.md": b"# two\n"})
    assert (os.lstat(out).st_mode & 0o7777) == 0o2700 and (out / "report.md").read_bytes() == b"# two\n"
    assert sorted(os.listdir(tmp_path)) == ["private"]


def test_a_mount_point_as_out_is_written_into_and_rewritten_in_place(tmp_path, monkeypatch):
    """An empty mount point (a `docker -v host:/out` folder): the staged files were renamed across file systems
    (EXDEV, 'Invalid cross-device link') after the whole study had run, and a rerun tried to rename the mount point
    itself (EBUSY). Both are simulated here: renames into ``out`` cross a device, and ``out`` is a mount point."""
    import errno

    from optimize.study import output

    out = tmp_path / "mnt"
    out.mkdir()
    real_replace = os.replace

    def replace(src, dst):
        if Path(src) == out:
            raise OSError(errno.EBUSY, "simulated", str(src))
        if out in Path(dst).parents and out not in Path(src).parents:
            raise OSError(errno.EXDEV, "simulated", str(dst))
        return real_replace(src, dst)

    monkeypatch.setattr(output.os, "replace", replace)
    monkeypatch.setattr(output.os.path, "ismount", lambda p: Path(p) == out)
    files = {"report.md": b"# one\n", "results.json": b"{}\n", "figures/a.png": b"png"}
    for text in (b"# one\n", b"# two\n"):
        write_study_dir(out, {**files, "report.md": text})
        assert (out / "report.md").read_bytes() == text and (out / "figures" / "a.png").read_bytes() == b"png"
        assert (out / MARKER).is_file() and sorted(os.listdir(tmp_path)) == ["mnt"]
    (out / "mine.txt").write_text("a user's")
    with pytest.raises(StudyError, match="mine.txt"):
        write_study_dir(out, files)
    assert (out / "mine.txt").read_text() == "a user's" and (out / "report.md").read_bytes() == b"# two\n"


@pytest.mark.parametrize("bad", [".", "long", "proc", "file", "link"])
def test_unwritable_out_paths_are_refused_up_front(tmp_path, bad):
    study = _study(tmp_path / "cfg")
    work = tmp_path / "work"
    work.mkdir()
    (work / "keep.txt").write_text("x")
    target = {".": ".", "long": "r/" + "n" * 300, "proc": "/proc/actdesign-out", "file": "keep.txt",
              "link": "ln"}[bad]
    if bad == "link":
        (tmp_path / "real").mkdir()
        os.symlink(tmp_path / "real", work / "ln")
    before = _tree(work)
    proc = _cli("run", study, "--out", target, cwd=work)
    _one_line_refusal(proc, "--out")
    assert "Traceback" not in proc.stderr and "OSError" not in proc.stderr
    assert _tree(work) == before
    if bad == "link":
        assert not any((tmp_path / "real").iterdir())


def test_batch_refuses_a_users_folder_and_a_users_study_folder(tmp_path):
    cfg = tmp_path / "cfg"
    _study(cfg, "quick")
    user = tmp_path / "mine"
    user.mkdir()
    (user / "thesis.tex").write_text("chapter 1")
    proc = _cli("batch", cfg, "--out", user, "--jobs", "1")
    _one_line_refusal(proc, "did not write")
    assert sorted(p.name for p in user.iterdir()) == ["thesis.tex"]
    out = tmp_path / "out"
    ok = _cli("batch", cfg, "--out", out, "--jobs", "1")
    assert ok.returncode == 0, ok.stderr
    _study(cfg, "quick2")
    (out / "quick2").mkdir()
    (out / "quick2" / "mine.txt").write_text("not a result")
    proc = _cli("batch", cfg, "--out", out, "--jobs", "1", "--force")
    _one_line_refusal(proc, "quick2")
    assert (out / "quick2" / "mine.txt").read_text() == "not a result"


def test_batch_never_writes_through_a_planted_staging_link(tmp_path):
    cfg = tmp_path / "cfg"
    _study(cfg)
    out, outside = tmp_path / "out", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    (out / MARKER).write_text(json.dumps({"written_by": "actdesign", "kind": "batch", "files": []}))
    os.symlink(outside, out / PARTIAL_DIR)
    proc = _cli("batch", cfg, "--out", out, "--jobs", "1")
    _one_line_refusal(proc, PARTIAL_DIR, "link")
    assert list(outside.iterdir()) == []
    assert sorted(p.name for p in out.iterdir()) == sorted([PARTIAL_DIR, MARKER])


def test_a_live_writers_staging_survives_another_writer(tmp_path):
    root = tmp_path / "out"
    root.mkdir()
    with Staging(root / PARTIAL_DIR) as first:
        assert first.path is not None
        staged = first.folder("study")
        (staged / "results.json").write_text("{}")
        with Staging(root / PARTIAL_DIR) as second:  # its start-up sweeps the staging folder
            assert second.path != first.path
            assert (staged / "results.json").is_file()
        assert (staged / "results.json").is_file()
    assert not (root / PARTIAL_DIR).exists()


def test_concurrent_batches_into_one_folder_publish_complete_results(tmp_path):
    out = tmp_path / "out"
    cfgs = []
    for k in range(2):
        cfg = tmp_path / f"cfg{k}"
        for j in range(3):
            _study(cfg, f"s{k}_{j}")
        cfgs.append(cfg)
    procs = [subprocess.Popen(ACTDESIGN + ["batch", str(c), "--out", str(out), "--jobs", "1"], env=cli_env(),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for c in cfgs]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    for k in range(2):
        for j in range(3):
            folder = out / f"s{k}_{j}"
            assert current_hash(folder) is not None, folder
            for name in ("results.json", "report.md", "indices.csv", "run.json"):
                assert (folder / name).is_file(), (folder, name)
    assert not (out / PARTIAL_DIR).exists()


def test_rerun_after_sigkill_removes_the_crashed_writers_staging(tmp_path):
    cfg = tmp_path / "cfg"
    _study(cfg)
    out = tmp_path / "out"
    assert _cli("batch", cfg, "--out", out, "--jobs", "1").returncode == 0
    _crash_a_writer(out / PARTIAL_DIR, "", "quick")
    assert any((out / PARTIAL_DIR).iterdir())  # the crashed writer's leftovers
    rerun = _cli("batch", cfg, "--out", out, "--jobs", "1", "--force")
    assert rerun.returncode == 0, rerun.stderr
    assert not (out / PARTIAL_DIR).exists()


def test_a_skip_needs_every_output_and_the_summary_links_only_what_exists(tmp_path):
    cfg = tmp_path / "cfg"
    _study(cfg, "quick")
    _study(cfg, "quick2")
    out = tmp_path / "out"
    assert _cli("batch", cfg, "--out", out, "--jobs", "1").returncode == 0
    (out / "quick" / "report.md").unlink()
    rerun = _cli("batch", cfg, "--out", out, "--jobs", "1")
    assert rerun.returncode == 0, rerun.stderr
    assert "done quick " in rerun.stdout and "skipped quick2" in rerun.stdout
    assert (out / "quick" / "report.md").is_file()
    summary = (out / "summary.md").read_text()
    for link in ("quick/report.md", "quick2/report.md"):
        assert f"({link})" in summary and (out / link).is_file()


def test_write_study_dir_refuses_a_destination_that_became_foreign(tmp_path):
    dest = tmp_path / "res"
    doc = {"study": {"content_hash": "ab" * 32}}
    write_study_dir(dest, {"results.json": json.dumps(doc).encode(), "report.md": b"# r\n"})
    assert current_hash(dest) == "ab" * 32
    (dest / "figures").mkdir()
    (dest / "figures" / "mine.png").write_bytes(b"user")
    with pytest.raises(StudyError, match="no longer a folder actdesign may replace"):
        write_study_dir(dest, {"results.json": json.dumps(doc).encode()})
    assert (dest / "figures" / "mine.png").read_bytes() == b"user"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_check_out_dir_accepts_results_of_earlier_versions(tmp_path):
    old = tmp_path / "old"
    (old / "figures").mkdir(parents=True)
    # as every earlier version wrote it: results.json lists the figure paths (report.results_document)
    (old / "results.json").write_text(json.dumps({"study": {"content_hash": "cd" * 32}, "figures": ["figures/f.png"]}))
    (old / "report.md").write_text("# old")
    (old / "figures" / "f.png").write_bytes(b"png")
    assert check_out_dir(old, kind="study") == old
    assert current_hash(old) is None  # no marker: rerun, never skipped
    batch = tmp_path / "batch"
    batch.mkdir()
    os.rename(old, batch / "old")
    (batch / "summary.md").write_text("# Batch summary")
    assert check_out_dir(batch, kind="batch") == batch
    with pytest.raises(StudyError, match="results of a batch"):
        check_out_dir(batch, kind="study")


def test_a_run_after_sigkill_removes_the_staging_left_beside_the_study_folder(tmp_path):
    """``actdesign run`` stages beside its study folder; a crashed run's staging there is removed by the next write
    into the same folder, and nothing else beside it is touched."""
    (tmp_path / "mine.txt").write_text("a user's file")
    (tmp_path / ".actdesign-notes").mkdir()  # looks like ours by name, but has no lock: not ours, kept
    _crash_a_writer(tmp_path, ".actdesign-", "res")
    left = sorted(p.name for p in tmp_path.iterdir())
    assert len(left) == 3 and any(n.startswith(".actdesign-") and n != ".actdesign-notes" for n in left)
    doc = {"study": {"content_hash": "ef" * 32}}
    write_study_dir(tmp_path / "res", {"results.json": json.dumps(doc).encode()})
    assert sorted(p.name for p in tmp_path.iterdir()) == [".actdesign-notes", "mine.txt", "res"]
    assert current_hash(tmp_path / "res") == "ef" * 32


# ----------------------------------------------------------------------------------------------------------------
# results of earlier versions (no marker) are recognised strictly; a changed file of ours is never replaced
# ----------------------------------------------------------------------------------------------------------------
def _legacy_study(folder: Path, figures=()) -> Path:
    """A study folder as versions before the marker wrote it: results.json (content hash, the figure paths it
    lists), report.md, and the figures."""
    (folder / "figures").mkdir(parents=True)
    doc = {"study": {"content_hash": "cd" * 32}, "figures": [f"figures/{f}" for f in figures]}
    (folder / "results.json").write_text(json.dumps(doc))
    (folder / "report.md").write_text("# old")
    for f in figures:
        (folder / "figures" / f).write_bytes(b"png")
    return folder


@pytest.mark.parametrize("entries", [
    {"summary.md": "my own notes\n"},
    {"summary.csv": "a,b\n1,2\n"},
    {"summary.md": "my own notes\n", ".partial/": None},
    {"old/": "legacy", "summary.md": "# My summary\n"},
    {"old/": "legacy", "summary.csv": "name,value\nx,1\n"},
    {"old/": "legacy", "summary.md": "# Batch summary\n", "summary.csv": "name,status,x\n"},
])
def test_a_users_summaries_are_not_taken_for_an_earlier_batch(tmp_path, entries):
    """A folder without a marker is an earlier batch's only when it holds a study folder of ours and its summaries
    are ours by their first line; a user's summary.md or summary.csv is never overwritten."""
    folder = tmp_path / "myres"
    folder.mkdir()
    for name, content in entries.items():
        if content == "legacy":
            _legacy_study(folder / name.rstrip("/"), ["f.png"])
        elif name.endswith("/"):
            (folder / name.rstrip("/")).mkdir()
        else:
            (folder / name).write_text(content)
    before = _tree(folder)
    with pytest.raises(StudyError, match="did not write"):
        check_out_dir(folder, kind="batch")
    assert _tree(folder) == before


def test_batch_refuses_a_folder_holding_only_a_users_summary(tmp_path):
    cfg = tmp_path / "cfg"
    _study(cfg, "quick")
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "summary.md").write_text("# Meeting notes\n\nkeep these\n")
    proc = _cli("batch", cfg, "--out", notes, "--jobs", "1")
    _one_line_refusal(proc, "--out", str(notes), "did not write")
    assert sorted(p.name for p in notes.iterdir()) == ["summary.md"]
    assert (notes / "summary.md").read_text() == "# Meeting notes\n\nkeep these\n"


def test_an_earlier_batch_with_its_own_summaries_is_accepted(tmp_path):
    folder = tmp_path / "batch"
    _legacy_study(folder / "old", ["f.png", "f.svg"])
    (folder / "summary.md").write_text("# Batch summary\n\n1 studies: 1 run\n")
    (folder / "summary.csv").write_text("study,status,problem,objective\nold,done,,\n")
    (folder / PARTIAL_DIR).mkdir()
    assert check_out_dir(folder, kind="batch") == folder


def test_an_earlier_study_folder_keeps_a_figure_its_results_do_not_list(tmp_path):
    """Without a marker, a file under figures/ is ours only when results.json lists it."""
    old = _legacy_study(tmp_path / "leg", ["mfe.png"])
    (old / "figures" / "my_photo.png").write_bytes(b"a user's photo")
    with pytest.raises(StudyError, match="my_photo.png"):
        check_out_dir(old, kind="study")
    with pytest.raises(StudyError, match="no longer a folder actdesign may replace.*my_photo.png"):
        write_study_dir(old, {"results.json": json.dumps({"study": {"content_hash": "ef" * 32}}).encode()})
    assert (old / "figures" / "my_photo.png").read_bytes() == b"a user's photo"
    (old / "figures" / "my_photo.png").unlink()
    assert check_out_dir(old, kind="study") == old  # only what it lists: ours


def test_run_refuses_to_replace_a_legacy_folder_holding_a_users_figure(tmp_path):
    study = _study(tmp_path / "cfg")
    leg = tmp_path / "leg"
    assert _cli("run", study, "--out", leg).returncode == 0
    (leg / MARKER).unlink()  # as an earlier version left it
    (leg / "figures").mkdir(exist_ok=True)
    (leg / "figures" / "my_photo.png").write_bytes(b"\x89PNG a user's photo")
    proc = _cli("run", study, "--out", leg)
    _one_line_refusal(proc, "figures/my_photo.png", "did not write")
    assert (leg / "figures" / "my_photo.png").read_bytes() == b"\x89PNG a user's photo"


def test_the_marker_records_the_sha256_of_every_file(tmp_path):
    dest = tmp_path / "res"
    files = {"results.json": json.dumps({"study": {"content_hash": "ab" * 32}}).encode(), "report.md": b"# r\n",
             "figures/a.png": b"\x89PNG"}
    write_study_dir(dest, files)
    marker = json.loads((dest / MARKER).read_text())
    assert sorted(marker["files"]) == sorted(files)  # the keys of earlier versions stay
    assert marker["content_hash"] == "ab" * 32
    assert marker["sha256"] == {f: hashlib.sha256((dest / f).read_bytes()).hexdigest() for f in files}


def test_a_changed_file_of_ours_is_never_replaced(tmp_path):
    dest = tmp_path / "res"
    doc = json.dumps({"study": {"content_hash": "ab" * 32}}).encode()
    write_study_dir(dest, {"results.json": doc, "report.md": b"# r\n"})
    (dest / "report.md").write_text("# r\n\nmy annotations\n")
    with pytest.raises(StudyError, match="report.md changed since actdesign wrote it; move it away"):
        check_out_dir(dest, kind="study")
    with pytest.raises(StudyError, match="report.md changed since actdesign wrote it"):
        write_study_dir(dest, {"results.json": doc, "report.md": b"# new\n"})
    assert (dest / "report.md").read_text() == "# r\n\nmy annotations\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_run_refuses_to_replace_an_edited_report(tmp_path):
    study = _study(tmp_path / "cfg")
    out = tmp_path / "res"
    assert _cli("run", study, "--out", out).returncode == 0
    edited = (out / "report.md").read_text() + "\nMy conclusions.\n"
    (out / "report.md").write_text(edited)
    proc = _cli("run", study, "--out", out)
    _one_line_refusal(proc, "report.md", "changed since actdesign wrote it")
    assert (out / "report.md").read_text() == edited


def test_an_empty_folder_of_a_user_in_a_study_folder_is_not_removed(tmp_path):
    dest = tmp_path / "res"
    doc = json.dumps({"study": {"content_hash": "ab" * 32}}).encode()
    write_study_dir(dest, {"results.json": doc})
    (dest / "keep_me").mkdir()
    with pytest.raises(StudyError, match="keep_me"):
        check_out_dir(dest, kind="study")
    with pytest.raises(StudyError, match="keep_me"):
        write_study_dir(dest, {"results.json": doc})
    assert (dest / "keep_me").is_dir()


def test_a_marker_without_hashes_is_trusted_for_content(tmp_path):
    """A marker of an earlier version (no sha256) keeps that version's rule: its listed files are replaced."""
    dest = tmp_path / "res"
    doc = json.dumps({"study": {"content_hash": "ab" * 32}}).encode()
    write_study_dir(dest, {"results.json": doc, "report.md": b"# r\n"})
    marker = json.loads((dest / MARKER).read_text())
    del marker["sha256"]
    (dest / MARKER).write_text(json.dumps(marker))
    (dest / "report.md").write_text("# edited")
    write_study_dir(dest, {"results.json": doc, "report.md": b"# new\n"})
    assert (dest / "report.md").read_bytes() == b"# new\n"


@pytest.mark.parametrize("name", ["summary.md", "summary.csv"])
def test_batch_refuses_a_study_named_like_its_own_files(tmp_path, name):
    cfg = tmp_path / "cfg"
    _study(cfg, name)
    out = tmp_path / "out"
    proc = _cli("batch", cfg, "--out", out, "--jobs", "1")
    _one_line_refusal(proc, f"'{name}'", "name")
    assert not out.exists()


def test_the_swap_into_place_holds_a_hangup_too():
    with _signals_held():
        held = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    assert {signal.SIGINT, signal.SIGTERM, signal.SIGHUP} <= held
    assert signal.SIGHUP not in signal.pthread_sigmask(signal.SIG_BLOCK, [])


def test_a_batch_starts_its_helper_processes_with_hangups_held():
    """A closing terminal sends SIGHUP to the whole job: the batch's forkserver and resource tracker (and so the
    workers forked from the server) keep it blocked, so only the batch process acts on it and stops them in order."""
    code = textwrap.dedent("""
        import os
        from optimize.study.batch import _LocalRunner
        runner = _LocalRunner(1)
        me = str(os.getpid())
        for pid in os.listdir("/proc"):
            try:
                status = open(f"/proc/{pid}/status").read()
            except OSError:
                continue
            fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
            if pid.isdigit() and fields["PPid"].strip() == me:
                print(pid, fields["SigBlk"].strip())
        runner.close()
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=cli_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr
    helpers = [line.split() for line in proc.stdout.splitlines()]
    assert len(helpers) >= 2, proc.stdout  # the forkserver and the resource tracker
    for pid, blocked in helpers:
        assert int(blocked, 16) & (1 << (signal.SIGHUP - 1)), (pid, blocked)


def test_a_users_folder_named_like_a_staging_folder_is_never_removed(tmp_path):
    """The sweep of crashed writers' staging removed any ``.actdesign-*`` folder with a free ``.lock``, whatever it
    held: a user's folder of that name lost its files. Only a folder named as a writer names it and holding only
    what it stages is removed."""
    for name in (".actdesign-abc", ".actdesign-" + "0123456789ab"):
        (tmp_path / name).mkdir()
        (tmp_path / name / ".lock").write_text("p")
        (tmp_path / name / "important").write_text("keep")
    dated = tmp_path / ".actdesign-abcdefabcdef"  # named as a writer names it, holding a folder named as one stages
    (dated / "mywork.20261218").mkdir(parents=True)
    (dated / ".lock").write_text("")
    (dated / "mywork.20261218" / "thesis.tex").write_text("keep")
    _crash_a_writer(tmp_path, ".actdesign-", "res")  # a crashed writer's staging: removed
    write_study_dir(tmp_path / "res", {"results.json": json.dumps({"study": {"content_hash": "ab" * 32}}).encode()})
    assert sorted(p.name for p in tmp_path.iterdir()) == [".actdesign-0123456789ab", ".actdesign-abc",
                                                          ".actdesign-abcdefabcdef", "res"]
    for name in (".actdesign-abc", ".actdesign-0123456789ab"):
        assert (tmp_path / name / "important").read_text() == "keep"
    assert (dated / "mywork.20261218" / "thesis.tex").read_text() == "keep"


def test_run_through_a_users_link_above_out_writes_into_the_links_target(tmp_path):
    """``results -> /scratch/results``: run computed the whole study, then refused to stage in a link (exit 2,
    nothing written), while batch wrote through the same link. The link above ``--out`` is the user's: its target
    gets the study folder; the link itself is kept."""
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    work = tmp_path / "work"
    study = _study(work)
    os.symlink("../scratch", work / "results")
    proc = _cli("run", study, cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert (scratch / "quick" / "report.md").is_file() and os.path.islink(work / "results")
    assert "wrote results/quick/report.md" in proc.stdout


def test_a_batch_never_overwrites_a_summary_the_user_edited(tmp_path):
    """A user's notes added to summary.md were overwritten by the next batch (its marker recorded no hashes for the
    summaries). The marker now holds their sha256: an edited summary is refused before any work, and kept."""
    cfg = tmp_path / "cfg"
    _study(cfg, "quick")
    out = tmp_path / "b"
    assert _cli("batch", cfg, "--out", out, "--jobs", "1").returncode == 0
    doc = json.loads((out / MARKER).read_text())
    for name in ("summary.csv", "summary.md"):
        assert doc["sha256"][name] == hashlib.sha256((out / name).read_bytes()).hexdigest()
    assert _cli("batch", cfg, "--out", out, "--jobs", "1").returncode == 0  # unedited: rerun as before
    edited = (out / "summary.md").read_text() + "\nMY NOTES\n"
    (out / "summary.md").write_text(edited)
    proc = _cli("batch", cfg, "--out", out, "--jobs", "1")
    _one_line_refusal(proc, "summary.md was changed since actdesign wrote it")
    assert (out / "summary.md").read_text() == edited


def test_every_edited_file_of_a_batch_is_named_at_once(tmp_path):
    """A designer edited three files of a batch's results; each run named only the first, so finding them all took
    three runs. Every edited file, and every file of a user's, of every study folder is named in one refusal."""
    out = tmp_path / "b"
    out.mkdir()
    doc = json.dumps({"study": {"content_hash": "ab" * 32}}).encode()
    for name in ("one", "two"):
        write_study_dir(out / name, {"results.json": doc, "report.md": b"# r\n", "indices.csv": b"a\n"})
    (out / "one" / "report.md").write_text("# r\n\nmine\n")
    (out / "one" / "results.json").write_text("{}")
    (out / "two" / "indices.csv").write_text("b\n")
    (out / "two" / "photo.png").write_bytes(b"x")
    with pytest.raises(StudyError) as err:
        check_study_dirs(out, ["one", "two"])
    text = str(err.value)
    for rel in ("one/report.md", "one/results.json", "two/indices.csv"):
        assert f"{out / rel}" in text, rel
    assert "'photo.png', which actdesign did not write" in text
    assert all(len(m.splitlines()) == 1 for _, m in err.value.problems) and len(err.value.problems) == 2


def test_both_edited_summaries_are_named_at_once(tmp_path):
    out = tmp_path / "b"
    out.mkdir()
    summaries = {"summary.csv": b"study\n", "summary.md": b"# s\n"}
    for name, data in summaries.items():
        (out / name).write_bytes(data)
    mark_folder(out, "batch", summaries)
    (out / "summary.csv").write_text("study,mine\n")
    (out / "summary.md").write_text("# s\nmine\n")
    with pytest.raises(StudyError, match=rf"{out / 'summary.csv'} and {out / 'summary.md'} were changed since "
                                         "actdesign wrote them"):
        check_out_dir(out, kind="batch")


@pytest.mark.parametrize("kind", ["batch", "study"])
def test_a_link_as_out_is_refused_naming_its_target(tmp_path, kind):
    """A batch --out that is a link to an empty folder was refused as 'a folder actdesign did not write (it is not
    empty ...)', which it is not: a link as the output folder is refused as a link, naming its target, for a run and
    a batch alike (a link above it is followed)."""
    target = tmp_path / "real"
    target.mkdir()
    os.symlink(target, tmp_path / "outlink")
    with pytest.raises(StudyError, match=r"is a symbolic link; .* give its target, .*real") as err:
        check_out_dir(tmp_path / "outlink", kind=kind)
    assert "not empty" not in str(err.value) and list(target.iterdir()) == []


def test_a_signal_during_the_clean_up_after_the_swap_is_said_and_leaves_nothing_for_good(tmp_path, monkeypatch,
                                                                                        capsys):
    """A SIGTERM while the old result moved aside was being removed printed "the study was not written" beside the
    new result, and left the old one in a staging folder without its lock, which no later run removed. The lock is
    now removed last (the next writer's sweep takes the rest) and the message says the study was written."""
    import signal as _signal

    from optimize import cli
    from optimize.interrupt import Terminated
    from optimize.study import output

    study = _study(tmp_path / "cfg")
    out = tmp_path / "K"
    assert cli.main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 0
    study.write_text(study.read_text().replace("name: quick", "name: quick\ntitle: VERSION TWO"))
    real = output.shutil.rmtree
    cut = []

    def rmtree(path, *a, **k):
        if Path(path).name.startswith("K.old.") and not cut:
            cut.append(path)
            raise Terminated(_signal.SIGTERM)  # the signal lands here, after the swap
        return real(path, *a, **k)

    monkeypatch.setattr(output.shutil, "rmtree", rmtree)
    capsys.readouterr()
    assert cli.main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 128 + _signal.SIGTERM
    err = capsys.readouterr().err
    assert cut and f"the study was written to {out} before it stopped" in err and "not written" not in err
    assert "VERSION TWO" in (out / "report.md").read_text()
    left = [p for p in tmp_path.iterdir() if p.name.startswith(".actdesign-")]
    assert len(left) == 1 and (left[0] / ".lock").is_file()  # recognisable by the next sweep
    monkeypatch.setattr(output.shutil, "rmtree", real)
    assert cli.main(["run", str(study), "--out", str(tmp_path / "K2"), "--no-figures", "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["K", "K2", "cfg"]


def test_a_file_name_with_control_characters_is_printed_escaped_on_success_too(tmp_path, capsys):
    """Errors escaped a file name's control characters; the "ok" and "wrote" lines and report.md did not: a name
    with an ESC sequence recoloured the terminal, one with a newline split the line."""
    from optimize import cli

    name = "esc\x1b[31mred\nline"
    study = _study(tmp_path / "cfg", "quick")
    odd = study.with_name(f"{name}.yaml")
    study.rename(odd)
    assert cli.main(["check", str(odd)]) == 0
    assert cli.main(["run", str(odd), "--out", str(tmp_path / "res"), "--no-figures", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "esc\\x1b[31mred\\nline.yaml: ok" in out and len(out.splitlines()) == 2
    report = (tmp_path / "res" / "report.md").read_text()
    assert "\x1b" not in report and "esc\\x1b[31mred\\nline.yaml" in report


def test_a_signal_before_the_swap_of_a_rerun_says_the_study_was_not_written(tmp_path, monkeypatch, capsys):
    """A re-run of the same study writes the same results.json: a check by its hash said "written" for a stop
    while the new files were still being staged, beside the old result (a reviewer). The writer now says
    "written" only when the swap itself happened."""
    import signal as _signal

    from optimize import cli
    from optimize.interrupt import Terminated
    from optimize.study import output

    study = _study(tmp_path / "cfg")
    out = tmp_path / "K"
    assert cli.main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 0
    before = (out / "run.json").read_bytes()
    real = output._write_new
    calls = []

    def write_new(path, data):
        calls.append(path)
        if len(calls) == 2:
            raise Terminated(_signal.SIGTERM)  # while the second staged file is written
        return real(path, data)

    monkeypatch.setattr(output, "_write_new", write_new)
    capsys.readouterr()
    assert cli.main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 128 + _signal.SIGTERM
    err = capsys.readouterr().err
    assert "the study was not written (an earlier result of it is kept)" in err and "written to" not in err
    assert (out / "run.json").read_bytes() == before
