"""Batches: the whole catalogue in two worker processes, the same bytes on a Dask cluster, reruns that skip what is
current, failures that do not stop the others, and a batch killed with SIGKILL that resumes without partial files."""

from __future__ import annotations

import csv
import json
import os
import queue
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

from optimize.study.batch import run_batch
from optimize.study.errors import StudyError

from cli_support import ACTDESIGN, CONFIGS, HEAVY_STUDY as HEAVY, cli_env as _env  # noqa: E402


def _copy_configs(dest: Path, names) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    for n in names:
        shutil.copy(CONFIGS / f"{n}.yaml", dest / f"{n}.yaml")
    shutil.copytree(CONFIGS / "urdf", dest / "urdf", dirs_exist_ok=True)
    return dest


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory):
    out = tmp_path_factory.mktemp("batch") / "out"
    t0 = time.perf_counter()
    proc = subprocess.run(ACTDESIGN + ["batch", str(CONFIGS), "--jobs", "2", "--reduced", "--out", str(out)],
                          capture_output=True, text=True, env=_env(), timeout=600)
    return out, proc, time.perf_counter() - t0


def test_catalogue_batch_writes_every_study_and_the_summary(catalogue):
    out, proc, seconds = catalogue
    assert proc.returncode == 0, proc.stdout + proc.stderr
    names = sorted(p.stem for p in CONFIGS.glob("*.yaml"))
    assert len(names) >= 6
    for n in names:
        doc = json.loads((out / n / "results.json").read_text())
        assert doc["study"]["name"] == n and doc["study"]["reduced"] is True
        assert (out / n / "report.md").is_file() and (out / n / "indices.csv").is_file()
    # plain progress lines (not a terminal): one per study
    assert sum(line.startswith("[") and "/" in line.split("]")[0] for line in proc.stdout.splitlines()) == len(names)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert {r["study"] for r in rows} == set(names)
    assert all(r["status"] == "done" for r in rows)
    split = [r for r in rows if r["study"] == "paper_case1_vs_case2" and r["problem"] == "split_mfe_wv"]
    assert len(split) == 1 and "biarticular" in split[0]["optimal_split"] and "%" in split[0]["optimal_split"]
    # the shares add up to 100 %
    shares = [float(part.rsplit(" ", 1)[1].rstrip("%")) for part in split[0]["optimal_split"].split("; ")]
    assert sum(shares) == pytest.approx(100.0, abs=0.2)
    # a topologies problem lists its candidates best first (the largest value), the best marked
    topo = [r for r in rows if r["study"] == "paper_pareto_topologies" and r["problem"].startswith("topology [")]
    assert len(topo) == 2 and float(topo[0]["value"]) > float(topo[1]["value"])
    assert topo[0]["objective"].endswith("(best)") and not topo[1]["objective"].endswith("(best)")
    md = (out / "summary.md").read_text()
    assert f"{len(names)} studies: {len(names)} run" in md
    for n in names:
        assert f"[{n}]({n}/report.md)" in md
    assert not (out / ".partial").exists()
    print(f"catalogue batch ({len(names)} studies, reduced, 2 jobs): {seconds:.1f} s")


def test_rerun_skips_current_results(catalogue):
    out, _, _ = catalogue
    before = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*/results.json")}
    proc = subprocess.run(ACTDESIGN + ["batch", str(CONFIGS), "--jobs", "2", "--reduced", "--out", str(out)],
                          capture_output=True, text=True, env=_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(" skipped ") == len(before)
    after = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*/results.json")}
    assert after == before


def test_dask_local_cluster_gives_the_same_bytes(catalogue, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    out, _, _ = catalogue
    names = ["optimal_split_ime", "urdf_coupled_arm", "pull_only_six_muscles"]
    src = _copy_configs(tmp_path / "cfg", names)
    dask_out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cl:
        report = run_batch([src], dask_out, scheduler=cl.scheduler_address, reduced=True)
    assert report.ok and sorted(e.status for e in report.entries) == ["done"] * 3
    for n in names:
        assert (dask_out / n / "results.json").read_bytes() == (out / n / "results.json").read_bytes(), n
        assert (dask_out / n / "indices.csv").read_bytes() == (out / n / "indices.csv").read_bytes(), n


def test_failing_study_does_not_stop_the_others(tmp_path):
    src = _copy_configs(tmp_path / "cfg", ["optimal_split_ime"])
    (src / "heavy.yaml").write_text(HEAVY)
    out = tmp_path / "out"
    proc = subprocess.run(ACTDESIGN + ["batch", str(src), "--jobs", "2", "--reduced", "--out", str(out)],
                          capture_output=True, text=True, env=_env(), timeout=300)
    assert proc.returncode == 1
    assert "study heavy partial: problem hold failed" in proc.stderr and "Traceback" not in proc.stderr
    assert (out / "optimal_split_ime" / "results.json").is_file()
    assert "**Problem `hold` failed**" in (out / "heavy" / "report.md").read_text()
    rows = {r["study"]: r for r in csv.DictReader((out / "summary.csv").open())}
    assert rows["optimal_split_ime"]["status"] == "done"
    assert rows["heavy"]["status"] == "partial" and "cannot hold the arm" in rows["heavy"]["error"]
    assert "## Errors" in (out / "summary.md").read_text()


def test_bad_study_in_a_batch_writes_nothing(tmp_path, capsys):
    from optimize.cli import main

    src = _copy_configs(tmp_path / "cfg", ["optimal_split_ime"])
    (src / "zz_bad.yaml").write_text("name: zz_bad\narm: {type: planar, lengths: [1], masses: [1]}\n")
    out = tmp_path / "out"
    assert main(["batch", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()  # every problem of the file: a summary, then one line each
    assert "zz_bad.yaml: 3 problems: actuators, postures, evaluate.payload_mass" in err[0]
    assert err[1:] == ["  - actuators: missing required key", "  - postures: missing required key",
                       "  - evaluate.payload_mass: the IME needs a payload mass [kg] (the measures evaluated, by "
                       "default MFE, DME and IME, include it: give evaluate.payload_mass or list evaluate.measures "
                       "without IME)"]
    assert not out.exists()


def test_duplicate_study_names_refused(tmp_path):
    src = _copy_configs(tmp_path / "cfg", ["optimal_split_ime"])
    shutil.copy(src / "optimal_split_ime.yaml", src / "copy.yaml")
    with pytest.raises(StudyError, match="both named 'optimal_split_ime'"):
        run_batch([src], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def _first_done_line(stream, timeout: float) -> str | None:
    """The first progress line ``[i/n] done <study> ...`` a batch prints (after it wrote that study's files), read in
    a thread; None if none comes within ``timeout`` seconds or the batch ends first."""
    lines: queue.Queue = queue.Queue()

    def read():
        for line in stream:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + timeout
    while (left := deadline - time.monotonic()) > 0:
        try:
            line = lines.get(timeout=left)
        except queue.Empty:
            return None
        if line is None:
            return None
        if line.startswith("[") and " done " in line:
            return line
    return None


def test_sigkill_mid_batch_then_rerun(tmp_path):
    names = ["optimal_split_ime", "pull_only_six_muscles", "urdf_coupled_arm"]
    src = _copy_configs(tmp_path / "cfg", names)
    out = tmp_path / "out"
    cmd = ACTDESIGN + ["batch", str(src), "--jobs", "1", "--reduced", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=_env(),
                            start_new_session=True)
    seen_partial = []
    finished: set[str] = set()
    try:
        # the batch says when a study is written; the other studies each take seconds of solving after that
        line = _first_done_line(proc.stdout, timeout=240)
        if line is not None:
            os.killpg(proc.pid, signal.SIGKILL)  # the batch, its forkserver and its worker: our own process group
            finished.add(line.split(" done ", 1)[1].split()[0])
        for p in out.glob("*/results.json"):
            try:
                json.loads(p.read_bytes())
            except ValueError:
                seen_partial.append(str(p))
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    assert finished, "no study finished before the deadline"
    assert not seen_partial, seen_partial
    done_first = sorted(p.parent.name for p in out.glob("*/results.json"))
    assert len(done_first) < len(names), "the batch finished before it could be killed"
    before = {}
    for n in done_first:
        json.loads((out / n / "results.json").read_text())  # complete
        st = (out / n / "results.json").stat()
        before[n] = (st.st_ino, st.st_mtime_ns, (out / n).stat().st_ino)
    rerun = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    for n in names:
        json.loads((out / n / "results.json").read_text())
    for n, stamp in before.items():
        st = (out / n / "results.json").stat()
        assert (st.st_ino, st.st_mtime_ns, (out / n).stat().st_ino) == stamp, f"{n} was rewritten"
        assert f"skipped {n}" in rerun.stdout
    assert rerun.stdout.count(" done ") == len(names) - len(before)
    assert not (out / ".partial").exists()


def test_a_stopped_dask_batch_ends_its_running_studies(monkeypatch):
    """client.cancel cannot stop a running task: after Ctrl-C a Dask batch's studies computed on to their end (a
    helper saw the workers busy 14 s on). abort() sets the batch's Event, and a running study ends at its next
    progress step. The study here is a stand-in that reports a step every 10 ms for up to a minute."""
    distributed = pytest.importorskip("dask.distributed")
    import threading

    from optimize import progress
    from optimize.study import batch

    started, steps = threading.Event(), []

    def endless(payload):
        started.set()
        for k in range(6000):
            steps.append(k)
            progress.report("start", k, 6000)
            time.sleep(0.01)
        return "finished"

    monkeypatch.setattr(batch, "execute", endless)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            runner = batch._DaskRunner(client)
            fut = runner.submit({"name": "endless", "content_hash": "ab" * 32})
            assert started.wait(60)
            distributed.Event(runner.stop, client=client).set()  # what abort() does first
            with pytest.raises(batch.Stopped):
                fut.result(timeout=60)
            assert len(steps) < 6000
            runner.abort()  # idempotent: cancels what is left


def test_a_worker_that_starts_while_the_batch_stops_ends_silently(capsys):
    """A Ctrl-C while a batch starts its workers: a forked worker found the pool's semaphores gone and printed a
    FileNotFoundError traceback after the batch's one-line message. The forkserver's excepthook ends such a worker
    silently; any other error is printed as before."""
    import sys
    from multiprocessing import synchronize

    from optimize.study._forkserver_guard import quiet_when_the_batch_stopped

    lock = synchronize.Lock.__new__(synchronize.Lock)
    try:
        lock.__setstate__((0, 1, 1, "/actdesign-test-no-such-semaphore"))
    except FileNotFoundError:
        quiet_when_the_batch_stopped(*sys.exc_info())
    assert capsys.readouterr().err == ""
    try:
        raise FileNotFoundError("another file")
    except FileNotFoundError:
        quiet_when_the_batch_stopped(*sys.exc_info())
    assert "FileNotFoundError: another file" in capsys.readouterr().err


def test_a_long_error_cut_in_summary_md_says_where_its_whole_text_is(tmp_path):
    """A batch's sizing error was cut at 500 characters in summary.md ("candidate four_tendo..."), with no word of
    where the rest is: summary.csv keeps the whole text, and summary.md says so where it cuts."""
    import csv
    import io

    from optimize.study.batch import MAX_SUMMARY_ERROR_CHARS, BatchEntry, BatchReport, render_summary

    long_error = "InfeasibleRequirement: " + " ".join(f"candidate c{i} needs more" for i in range(60))
    short_error = "ValueDomainError: a short one"
    assert len(long_error) > MAX_SUMMARY_ERROR_CHARS
    report = BatchReport(tmp_path, (BatchEntry("a", "a.yaml", "failed", "0" * 64, error=long_error),
                                    BatchEntry("b", "b.yaml", "failed", "0" * 64, error=short_error)))
    csv_text, md = render_summary(report)
    rows = {r["study"]: r for r in csv.DictReader(io.StringIO(csv_text))}
    assert rows["a"]["error"] == long_error
    line_a = next(x for x in md.splitlines() if x.startswith("- `a`"))
    line_b = next(x for x in md.splitlines() if x.startswith("- `b`"))
    assert line_a.endswith("... (the whole text is in summary.csv)")
    assert "summary.csv" not in line_b and line_b.endswith("a short one")


def test_a_failed_studys_error_is_kept_whole_for_summary_csv():
    """A regression pass: the entry's error was cut at 400 characters, so summary.csv had no more than summary.md
    and the note "the whole text is in summary.csv" was never true."""
    from optimize.study.batch import MAX_SUMMARY_ERROR_CHARS, _one_line

    text = "InfeasibleRequirement: " + " ".join(f"candidate c{i} needs EDC at {i}.5 N" for i in range(60))
    assert len(text) > 2 * MAX_SUMMARY_ERROR_CHARS
    assert _one_line(ValueError(text)) == text


def test_a_stopped_batch_leaves_no_summary_of_the_folders_it_replaced(tmp_path, monkeypatch):
    """A hostile tester's SIGTERM after a study's folder was replaced left the earlier batch's summary in place, its
    values those of the old result. A stopped batch now rewrites the summaries: what finished, and every study it
    did not finish marked stopped, with no value read from a folder that may hold an earlier result."""
    import optimize.study.batch as batch

    src = _copy_configs(tmp_path / "cfg", ["optimal_split_ime"])
    out = tmp_path / "out"
    run_batch([src], out, jobs=1, reduced=True)
    before = {r["problem"]: r for r in csv.DictReader((out / "summary.csv").open())}
    assert before and all(r["status"] == "done" and r["value"] for r in before.values())
    study = src / "optimal_split_ime.yaml"
    study.write_text(study.read_text().replace("\nseed: 0\n", "\nseed: 3\n", 1))  # a new content hash

    def stopped(*_args, **_kwargs):
        raise KeyboardInterrupt
        yield  # a generator, as the real one

    monkeypatch.setattr(batch, "_run_studies", stopped)
    with pytest.raises(KeyboardInterrupt):
        run_batch([src], out, jobs=1, reduced=True)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["stopped"] and rows[0]["value"] == ""
    assert "did not finish" in rows[0]["error"] or "stopped before" in rows[0]["error"]
    md = (out / "summary.md").read_text()
    assert "1 not finished (the batch was stopped)" in md and "(optimal_split_ime/report.md)" not in md


def test_a_sizing_rows_split_is_each_actuators_share_of_the_cost(tmp_path):
    """A regression tester's sizing row gave "hamstring 100.0% of N" beside the report's cost shares (58.4 / 33.8 /
    7.7 %): the summary gives the candidate's share of the cost, in the design's actuator order."""
    import json

    from optimize.study.batch import BatchEntry, BatchReport, summary_rows

    design = {"name": "sized_fit_leg", "limit_unit": "N m",
              "actuators": [{"name": n, "half_range": h, "share": 0.0, "unit": u}
                            for n, h, u in (("hip", 60.0, "N m"), ("knee", 35.0, "N m"), ("hamstring", 400.0, "N"))]}
    cand = {"name": "leg", "design": "sized_fit_leg", "cost": 102.7, "certificate": {"kind": "global"},
            "contributions": {"hamstring": 0.077, "hip": 0.584, "knee": 0.339}}  # sorted, as results.json is
    doc = {"designs": [design], "problems": [{"name": "fit", "kind": "sizing", "objectives": ["cost"],
                                              "result": {"candidates": [cand], "ranking": ["leg"],
                                                         "cost_unit": "cost units"}}]}
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "results.json").write_text(json.dumps(doc))
    rows = summary_rows(BatchReport(tmp_path, (BatchEntry("s", "s.yaml", "done", "0" * 64),)))
    assert rows[0]["optimal_split"] == "hip 58.4% of the cost; knee 33.9% of the cost; hamstring 7.7% of the cost"


def test_a_failed_study_whose_folder_keeps_an_earlier_result_says_so(tmp_path):
    """A hostile tester's batch: a study that ran, was changed and then failed (its disk full) kept its earlier
    result, and the summary said only "failed (nothing written)" beside a folder with a report of other content."""
    from cli_support import QUICK_STUDY

    from optimize.study.batch import BatchEntry, BatchReport, render_summary

    src = tmp_path / "studies"
    src.mkdir()
    (src / "quick.yaml").write_text(QUICK_STUDY.format(name="quick"))
    (src / "other.yaml").write_text(QUICK_STUDY.format(name="other"))
    out = tmp_path / "out"
    run_batch([src / "quick.yaml"], out, jobs=1)
    assert (out / "quick" / "report.md").is_file()
    failed = BatchReport(out, (BatchEntry("quick", str(src / "quick.yaml"), "failed", "h", "OSError: No space left"),
                               BatchEntry("other", str(src / "other.yaml"), "failed", "h", "OSError: No space left")))
    md = render_summary(failed)[1]
    lines = {name: next(x for x in md.splitlines() if x.startswith(f"- `{name}`")) for name in ("quick", "other")}
    assert "keeps an earlier result of it, not this run's" in lines["quick"]
    assert "earlier result" not in lines["other"]  # no folder of its own: nothing to say
