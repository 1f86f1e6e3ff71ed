"""A hostile tester's faults of writing results: an interrupt during the swap of a result (Ctrl-C, SIGTERM) in a
process with more than one thread (OpenBLAS starts two) was run inside the swap, where blocking it in one thread
did not hold it, and lost the earlier result; and a result rewritten on a full mount point lost the earlier one
with the new one half-copied."""

from __future__ import annotations

import errno
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from optimize.study import output

OLD = {"report.md": b"OLD\n", "results.json": b"{}\n"}
NEW = {"report.md": b"NEW\n", "results.json": b"{}\n"}


def test_an_interrupt_during_the_swap_is_held_until_the_new_result_is_in_place(tmp_path):
    """The signal arrives between moving the old result aside and moving the new one in, while another thread
    runs: the new result is in place, nothing is left beside it, and the interrupt is raised after the swap."""
    script = textwrap.dedent(f"""
        import os, signal, threading, time
        from pathlib import Path
        from optimize.study import output
        threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
        dest = Path({str(tmp_path / 'res')!r})
        output.write_study_dir(dest, {OLD!r})
        real = os.replace
        def replace(a, b):
            real(a, b)
            if Path(a) == dest:  # the old result moved aside, the new one not yet in
                os.kill(os.getpid(), signal.SIGINT)
                sum(range(10**6))
        output.os.replace = replace
        try:
            output.write_study_dir(dest, {NEW!r})
            print("no interrupt")
        except KeyboardInterrupt:
            print("interrupted after:", (dest / "report.md").read_text().strip())
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "interrupted after: NEW", (out.stdout, out.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no staging or old copy left beside it


def test_a_full_mount_point_keeps_its_earlier_result(tmp_path, monkeypatch):
    """The result folder is a mount point (its files are replaced inside it, copied across file systems) and the
    disk fills during the copy: the earlier result stays whole and no part of the new one is left in it."""
    dest = tmp_path / "mnt"
    output.write_study_dir(dest, OLD)
    before = {p.relative_to(dest).as_posix(): p.read_bytes() for p in dest.rglob("*") if p.is_file()}
    calls = []
    real_write = output.write_file_atomic

    def write_until_full(path, data):
        calls.append(path)
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(path, data)

    real_replace = output.os.replace

    def replace(src, dst):  # renames into the mount point from outside it cross a device
        if dest in Path(dst).parents and dest not in Path(src).parents:
            raise OSError(errno.EXDEV, "simulated", str(dst))
        return real_replace(src, dst)

    monkeypatch.setattr(output.os, "replace", replace)
    monkeypatch.setattr(output.os.path, "ismount", lambda p: Path(p) == dest)
    monkeypatch.setattr(output, "write_file_atomic", write_until_full)
    monkeypatch.setattr(output, "_fits_alone", lambda staged, d: False)  # not even in place of the earlier one
    with pytest.raises(OSError, match="No space left"):
        output.write_study_dir(dest, NEW)
    after = {p.relative_to(dest).as_posix(): p.read_bytes() for p in dest.rglob("*") if p.is_file()}
    assert after == before and sorted(p.name for p in dest.iterdir()) == sorted(before)
    monkeypatch.undo()
    output.write_study_dir(dest, NEW)  # and the next run writes there
    assert (dest / "report.md").read_bytes() == b"NEW\n"


def test_a_failed_write_says_an_earlier_result_is_kept_only_where_there_was_one(tmp_path, monkeypatch, capsys):
    """A full disk on a new --out said "an earlier result of it is kept" where there was none."""
    import optimize.cli as cli

    from cli_support import QUICK_STUDY

    study = tmp_path / "s.yaml"
    study.write_text(QUICK_STUDY.format(name="quick"))
    out = tmp_path / "out"
    real = cli.write_study_dir

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cli, "write_study_dir", full)
    capsys.readouterr()
    assert cli.main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "not written" in err and "earlier result" not in err and not out.exists()
    monkeypatch.setattr(cli, "write_study_dir", real)
    assert cli.main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 0
    monkeypatch.setattr(cli, "write_study_dir", full)
    capsys.readouterr()
    assert cli.main(["run", str(study), "--out", str(out), "--no-figures", "--quiet"]) == 1
    assert "an earlier result of it is kept" in capsys.readouterr().err and (out / "report.md").is_file()


def test_a_mount_point_with_room_for_one_result_is_rewritten(tmp_path, monkeypatch):
    """The reviewer's tmpfs with room for one result, not two: the copy beside the earlier result fails, so the
    earlier one gives way and the new one is written (the old code's behaviour there); where the new one then does
    not fit either, the error says the earlier result was removed."""
    dest = tmp_path / "mnt"
    output.write_study_dir(dest, OLD)
    real_replace, real_write = output.os.replace, output.write_file_atomic
    full = {"left": 1}

    def replace(src, dst):
        if dest in Path(dst).parents and dest not in Path(src).parents:
            raise OSError(errno.EXDEV, "simulated", str(dst))
        return real_replace(src, dst)

    def write(path, data):  # the disk holds one result: a copy beside the earlier one fails
        if dest in Path(path).parents and (dest / "report.md").exists() and full["left"]:
            full["left"] -= 1
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(path, data)

    monkeypatch.setattr(output.os, "replace", replace)
    monkeypatch.setattr(output.os.path, "ismount", lambda p: Path(p) == dest)
    monkeypatch.setattr(output, "write_file_atomic", write)
    monkeypatch.setattr(output, "_fits_alone", lambda staged, d: True)
    output.write_study_dir(dest, NEW)
    assert (dest / "report.md").read_bytes() == b"NEW\n" and not [p for p in dest.iterdir() if "incoming" in p.name]

    def never(path, data):  # nothing fits in the mount point at all
        if dest in Path(path).parents:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write(path, data)

    monkeypatch.setattr(output, "write_file_atomic", never)
    with pytest.raises(OSError) as err:
        output.write_study_dir(dest, OLD)
    assert getattr(err.value, "earlier_removed", False) and not (dest / "report.md").exists()


def test_a_handler_installed_from_c_is_left_in_place(monkeypatch):
    """A reviewer's embedding program with a SIGHUP handler installed from C (Python's getsignal gives None): the
    swap replaced it by its recorder and then restored SIG_DFL. Such a handler is left alone (the mask holds it)."""
    import signal

    real = signal.getsignal
    before = real(signal.SIGHUP)
    monkeypatch.setattr(output.signal, "getsignal", lambda s: None if s == signal.SIGHUP else real(s))
    with output._signals_held():
        inside = real(signal.SIGHUP)
    assert inside is before and real(signal.SIGHUP) is before


def test_the_holding_refusal_of_a_space_without_a_budget_is_none():
    """A reviewer's free-alignment space without a budget: asking why no design holds the arm raised "the design
    space has no budget", which replaced the solver's own error."""
    import numpy as np

    from manipulability import Actuation, PlanarArm
    from optimize import DesignSpace, Objective
    from optimize.convex import holding_refusal

    arm = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.2, 0.5], gravity=9.81)
    A = np.array([[1.0, 0, 0, 1], [0, 1.0, 0, 1], [0, 0, 1.0, 0]])
    space = DesignSpace(Actuation(A, np.full(4, 2.0)), free_alignment={(0, 3): (0.5, 1.5)})
    terms = (Objective("MFE", "w_m", representation="polytope", aggregate="mean"),)
    assert holding_refusal(space, terms, arm.posture_data(np.radians([[0.0, 30, 20]]))) is None
