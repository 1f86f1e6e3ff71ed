"""Many studies at once: in local worker processes, or on a Dask cluster; crash-safe and resumable.

:func:`run_batch`

1. validates every study first (a bad file stops the batch before anything is written, exit code 2);
2. refuses an output folder it may not write (a user's folder, a link, :func:`optimize.study.output.check_out_dir`),
   then skips studies whose ``OUT/<study>/`` holds a complete result of the same content hash (every file its marker
   lists is there; a rerun after a crash or an edit redoes only what changed), unless ``force``;
3. runs the rest in a :class:`concurrent.futures.ProcessPoolExecutor` (``jobs`` workers) or, given a scheduler
   address, as tasks of a ``dask.distributed.Client``; workers return the rendered files as bytes and this process
   writes them, each study through a temporary folder renamed into place (:mod:`optimize.study.output`);
4. a study that fails is recorded (one line) and the others go on; a study some of whose design problems failed
   (the runner records each in ``run["failed_problems"]`` and still renders the others) is written and marked
   ``partial``;
5. writes ``OUT/summary.csv`` and ``OUT/summary.md``: the optimal split of every study side by side, and the error of
   every failed or partial study.

The command exits 1 when any study failed or is partial (:attr:`BatchReport.ok`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import logging
import math
import multiprocessing
import multiprocessing.forkserver as forkserver
import platform
import signal
import sys
import time
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Callable, Iterator

from .. import progress
from ._forkserver_guard import die_with_parent
from .errors import StudyError, printable
from .loader import load_study
from .output import (
    BATCH_FILES,
    PARTIAL_DIR,
    Staging,
    check_out_dir,
    check_study_dirs,
    current_hash,
    kept_summaries,
    mark_folder,
    write_study_dir,
    write_summaries,
)
from .recommend import certificate_word, index_unit, share_basis, sizing_limits_text, unit_shares
from .resolve import ResolvedStudy, study_payload
from .runner import execute

__all__ = ["BatchEntry", "BatchReport", "collect_paths", "load_batch", "run_batch", "run_meta", "summary_rows",
           "render_summary", "failed_problems_text", "md_text", "MAX_SUMMARY_ERROR_CHARS"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BatchEntry:
    """What happened to one study of a batch: ``status`` is ``done``, ``partial`` (written, but some of its design
    problems failed: ``error`` says which and why), ``skipped`` (results current), ``failed`` (nothing written) or,
    in the summary of a batch that was stopped, ``stopped`` (not finished)."""

    name: str
    source: str
    status: str
    content_hash: str
    error: str | None = None
    seconds: float = 0.0


@dataclass(frozen=True)
class BatchReport:
    """All entries of a batch, in input order, and the output folder."""

    out: Path
    entries: tuple[BatchEntry, ...]

    @property
    def failed(self) -> tuple[BatchEntry, ...]:
        """The entries of the studies that failed."""
        return tuple(e for e in self.entries if e.status == "failed")

    @property
    def partial(self) -> tuple[BatchEntry, ...]:
        """The entries of the studies written with some design problems failed (a skipped study whose current
        result is partial counts too)."""
        return tuple(e for e in self.entries if e.status == "partial")

    @property
    def ok(self) -> bool:
        """Whether every study was run or skipped complete (none failed, none partial)."""
        return not self.failed and not self.partial


def collect_paths(paths) -> list[Path]:
    """Study files named by ``paths``: files as given, folders expanded to their ``*.yaml``/``*.yml`` (sorted)."""
    out: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix in (".yaml", ".yml") and q.is_file())
            if not found:
                raise StudyError("", f"folder {p} holds no study files (*.yaml)")
            out += found
        elif p.exists():
            out.append(p)
        else:
            raise StudyError("", "no such file or folder", str(p))
    seen: set[Path] = set()
    unique = []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            unique.append(p)
    return unique


def load_batch(paths, *, reduced: bool = False) -> list[ResolvedStudy]:
    """Load and validate every study; study names must be unique (they name the output folders).

    Every bad file is reported, not only the first: one :class:`StudyError` holding each file's problems.
    """
    studies, errors = [], []
    for p in collect_paths(paths):
        try:
            studies.append(load_study(p, reduced=reduced))
        except StudyError as e:
            errors.append(e)
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise StudyError.of([(f"{e.source}: {key}" if key else str(e.source), message)
                             for e in errors for key, message in e.problems])
    names: dict[str, str | None] = {}
    for rs in studies:
        if rs.name in names:
            raise StudyError("name", f"studies {names[rs.name]} and {rs.source} are both named {rs.name!r}; names "
                                     "must be unique in a batch", rs.source)
        names[rs.name] = rs.source
    return studies


#: Longest error text one study's entry keeps (summary.csv holds it whole up to this; summary.md cuts it shorter).
MAX_ERROR_CHARS = 8000


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= MAX_ERROR_CHARS else text[:MAX_ERROR_CHARS - 3] + "..."


def failed_problems_text(run: dict) -> str | None:
    """The failed design problems of a run (``run["failed_problems"]``) as one line, or ``None`` when none failed."""
    entries = [e for e in (run.get("failed_problems") or []) if isinstance(e, dict)]
    if not entries:
        return None
    parts = []
    for e in entries:
        hint = " ".join(str(e.get("hint") or "").split())
        parts.append(f"problem {e.get('problem', '?')} failed: {' '.join(str(e.get('error') or '').split())}"
                     + (f" (hint: {hint})" if hint else ""))
    return _one_line(RuntimeError("; ".join(parts)))


def _previous_failures(folder: Path) -> str | None:
    """The failed problems recorded in a current result's ``run.json`` (a skipped study stays partial)."""
    try:
        run = json.loads((folder / "run.json").read_text("utf-8"))
    except (OSError, ValueError):
        return None
    return failed_problems_text(run) if isinstance(run, dict) else None


def _worker_init() -> None:
    """In each worker: Ctrl-C and a hang-up (SIGHUP, which a closing terminal sends to the whole job) are the
    parent's to handle (it stops the workers), and a worker dies with its parent (the forkserver, which dies with the
    batch process: :mod:`optimize.study._forkserver_guard`), so no study computes on after the batch is gone, even
    after a SIGKILL."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    die_with_parent()


@contextlib.contextmanager
def _hangup_held() -> Iterator[None]:
    """SIGHUP blocked in this thread for the block (delivered right after): the processes started in it inherit the
    block and keep it."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGHUP})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class _LocalRunner:
    def __init__(self, jobs: int):
        # forkserver: workers fork from a clean single-threaded server process (never from this one, which may run
        # threads such as the progress bar's), with the heavy imports done once in the server.
        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        # the helper processes (the forkserver, the resource tracker) start with SIGHUP blocked, which they keep: a
        # hang-up of the whole job (a closing terminal) is this process's to handle, as Ctrl-C is (it stops them)
        with _hangup_held():
            if ctx.get_start_method() == "forkserver":
                ctx.set_forkserver_preload(["optimize.study._forkserver_guard", "optimize.study.runner",
                                            "optimize.study.report", "optimize.api", "manipulability.figures",
                                            "matplotlib.backends.backend_agg"])
                forkserver.ensure_running()
            self.pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init)

    def submit(self, payload):
        return self.pool.submit(execute, payload)

    def as_completed(self, futures):
        return as_completed(futures)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)

    def abort(self):
        """Stop now: kill the workers (their studies are not written) and drop what is queued."""
        for proc in list((getattr(self.pool, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                proc.kill()
        self.pool.shutdown(wait=False, cancel_futures=True)


#: How often [s] at most a study on a Dask worker asks whether its batch was stopped (at its progress steps).
STOP_POLL_S = 0.5


class Stopped(Exception):
    """A study on a Dask worker ended because its batch was stopped (Ctrl-C, SIGTERM): ``client.cancel`` cannot
    stop a task that is running, so the task stops itself at its next progress step."""


def execute_until_stopped(payload: dict, stop: str):
    """:func:`~optimize.study.runner.execute` on a Dask worker, ending with :class:`Stopped` at the first progress
    step (:mod:`optimize.progress`: a design evaluated, a problem, a Pareto point, a start) after the batch set its
    Dask ``Event`` named ``stop``; at most every :data:`STOP_POLL_S` seconds it asks the scheduler."""
    from distributed import Event

    event = Event(stop)
    asked = [-float("inf")]

    def check(_step) -> None:
        now = time.monotonic()
        if now - asked[0] >= STOP_POLL_S:
            asked[0] = now
            if event.is_set():
                raise Stopped(f"batch stopped ({stop})")

    with progress.listening(check):
        check(None)
        return execute(payload)


class _DaskRunner:
    def __init__(self, address):
        try:
            from dask.distributed import Client
        except ImportError:
            raise StudyError("--scheduler", "Dask is not installed; pip install \"actdesign[distributed]\"") from None
        try:
            self.client = address if hasattr(address, "submit") else Client(address, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise StudyError("--scheduler", f"cannot connect to the Dask scheduler {address}: {_one_line(e)}") from None
        self.own = not hasattr(address, "submit")
        self.futures: list = []
        self.stop = f"actdesign-stop-{uuid.uuid4().hex}"  # the Event abort sets: running studies end themselves

    def submit(self, payload):
        fut = self.client.submit(execute_until_stopped, payload, self.stop, pure=False,
                                 key=f"actdesign-{payload['name']}-{payload['content_hash'][:12]}")
        self.futures.append(fut)
        return fut

    def as_completed(self, futures):
        from dask.distributed import as_completed as dask_completed

        return dask_completed(futures)

    def close(self):
        if self.own:
            self.client.close()

    def abort(self):
        """Stop now: tell the running studies to end (:func:`execute_until_stopped`) and cancel every task of this
        batch on the cluster."""
        with contextlib.suppress(Exception):
            from distributed import Event

            Event(self.stop, client=self.client).set()
        with contextlib.suppress(Exception):
            self.client.cancel(self.futures)
        self.close()


def run_batch(paths, out, *, jobs: int | None = None, scheduler=None, reduced: bool = False, force: bool = False,
              progress: Callable[[BatchEntry, int, int], None] | None = None,
              studies: list[ResolvedStudy] | None = None) -> BatchReport:
    """Run many studies; see the module docstring.

    Parameters
    ----------
    paths : study files or folders of them.
    out : output folder (``out/<study>/...``, ``out/summary.csv``, ``out/summary.md``).
    jobs : local worker processes (default 1; ignored with a scheduler).
    scheduler : a Dask scheduler address (``tcp://host:8786``) or a ``dask.distributed.Client``.
    reduced : run each study in reduced size (see :func:`optimize.study.loader.load_study`).
    force : rerun studies whose results are current.
    progress : called as ``progress(entry, finished, total)`` after each study.
    studies : already loaded studies (skips loading ``paths``).

    Raises
    ------
    StudyError
        Bad input (a study file, the output folder, the scheduler): nothing has been written.
    """
    if studies is None:
        studies = load_batch(paths, reduced=reduced)
    _refuse_reserved_names(studies)
    jobs = 1 if jobs is None else int(jobs)
    if jobs < 1:
        raise StudyError("--jobs", f"expected a positive number of worker processes, got {jobs}")
    out = check_out_dir(Path(out), kind="batch")
    check_study_dirs(out, [rs.name for rs in studies])
    try:
        dask = _DaskRunner(scheduler) if scheduler is not None else None  # connect before writing anything
    except StudyError:
        with contextlib.suppress(OSError):
            out.rmdir()  # only if empty (created by the check)
        raise
    mark_folder(out, "batch", kept_summaries(out))  # their hashes kept: a batch stopped early still sees an edit
    entries: dict[str, BatchEntry] = {}
    todo = []
    total = len(studies)
    for rs in studies:
        if not force and current_hash(out / rs.name) == rs.content_hash:
            previous = _previous_failures(out / rs.name)
            entries[rs.name] = BatchEntry(rs.name, rs.source or "", "partial" if previous else "skipped",
                                          rs.content_hash, error=previous)
            if progress:
                progress(entries[rs.name], len(entries), total)
        else:
            todo.append(rs)
    if todo:
        runner: _DaskRunner | _LocalRunner = dask if dask is not None else _LocalRunner(min(jobs, len(todo)))
        try:
            with Staging(out / PARTIAL_DIR) as staging:
                for entry in _run_studies(runner, todo, out, staging):
                    entries[entry.name] = entry
                    if progress:
                        progress(entry, len(entries), total)
        except BaseException:  # Ctrl-C, SIGTERM or a bug here: stop all work now, keep what is finished
            runner.abort()
            _summarise_stopped(out, studies, entries)
            raise
        runner.close()
    elif dask is not None:
        dask.close()
    report = BatchReport(out, tuple(entries[rs.name] for rs in studies))
    _write_summary(report)
    return report


def _write_summary(report: BatchReport) -> None:
    """summary.csv and summary.md of ``report`` in its folder, with their sha256 in the marker, so that a user's
    later edit is never overwritten."""
    csv_text, md_text = render_summary(report)
    write_summaries(report.out, {"summary.csv": csv_text.encode(), "summary.md": md_text.encode()})


#: What a stopped batch's summary says of a study it did not finish.
STOPPED_TEXT = ("the batch stopped before this study finished: its folder, if it has one, holds an earlier result, "
                "not this file's")


def _summarise_stopped(out: Path, studies: list[ResolvedStudy], entries: dict[str, BatchEntry]) -> None:
    """The summaries of a batch that stopped: what finished, and each study it did not finish marked ``stopped``
    (so that no summary left from an earlier batch describes folders this one replaced). Best effort: a failure
    here (a summary the user edited, a full disk) leaves the summaries as they were and the stop goes on."""
    done = {**{rs.name: BatchEntry(rs.name, rs.source or "", "stopped", rs.content_hash, error=STOPPED_TEXT)
               for rs in studies}, **entries}
    with contextlib.suppress(Exception):
        _write_summary(BatchReport(out, tuple(done[rs.name] for rs in studies)))


def _refuse_reserved_names(studies: list[ResolvedStudy]) -> None:
    """A study's folder ``OUT/<name>`` may not take the name of one of the batch's own entries beside it."""
    for rs in studies:
        if rs.name in BATCH_FILES:
            raise StudyError("name", f"the study is named {rs.name!r}, the name of one of the batch's own files in "
                                     f"its output folder ({', '.join(sorted(BATCH_FILES))}); expected another name",
                             rs.source)


def _run_studies(runner: _DaskRunner | _LocalRunner, todo: list[ResolvedStudy], out: Path,
                 staging: Staging) -> Iterator[BatchEntry]:
    """Run the studies on the workers and write each one's files as it comes back; yields its entry (a study that
    fails is recorded, one line, and the others go on)."""
    started = time.perf_counter()
    futures = {runner.submit(study_payload(rs)): rs for rs in todo}
    for fut in runner.as_completed(list(futures)):
        rs = futures[fut]
        try:
            result = fut.result()
            write_study_dir(out / rs.name, result.files, run_meta(rs, result.run), staging=staging)
            failures = failed_problems_text(result.run)
            yield BatchEntry(rs.name, rs.source or "", "partial" if failures else "done", rs.content_hash,
                             error=failures, seconds=float(result.run.get("wall_time_s", 0.0)))
        except Exception as e:  # noqa: BLE001 - one failing study must not stop the others
            log.debug("study %s failed", rs.name, exc_info=True)
            yield BatchEntry(rs.name, rs.source or "", "failed", rs.content_hash,
                             error=f"{type(e).__name__}: {_one_line(e)}", seconds=time.perf_counter() - started)


def run_meta(rs: ResolvedStudy, run: dict) -> dict:
    """The content of ``run.json``: what varies from run to run (time, host, versions), kept out of results.json."""
    versions: dict[str, str | None] = {}
    for pkg in ("actdesign", "numpy", "scipy", "pin", "cvxpy", "casadi", "matplotlib", "pydantic"):
        try:
            versions[pkg] = version(pkg)
        except PackageNotFoundError:
            versions[pkg] = None
    return {"study": rs.name, "source": rs.source, "content_hash": rs.content_hash,
            "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "host": platform.node(),
            "python": sys.version.split()[0], "versions": versions, **run}


# ----------------------------------------------------------------------------------------------------------------
# summary
# ----------------------------------------------------------------------------------------------------------------
def summary_rows(report: BatchReport) -> list[dict]:
    """One row per (study, design problem) with the optimal split (per topology of a topologies problem, best first
    and marked, per candidate of a sizing problem, cheapest first); one row per study without problems or failed.

    ``vs_fair_reference`` is the optimum's value over its fair reference's (results.json's ``reference``: the
    baseline's actuators optimised for the same objective on the same budget and bounds, the ratio the report's
    recommendation gives), empty where the problem has none; ``vs_conventional`` is the ratio to the automatic
    equal-split conventional arm (not a design of the study). A sizing row's ``sized_limits`` gives each actuator's
    sized limit with its unit as the report does, and ``split_shown`` (summary.md's split) each limit with its share
    of the cost."""
    rows = []
    for e in report.entries:
        base = {"study": e.name, "status": e.status, "file": Path(e.source).name if e.source else "",
                "content_hash": e.content_hash[:16], "error": e.error or ""}
        doc = _results_of(report.out / e.name) if e.status not in ("failed", "stopped") else {}
        problems = doc["problems"] if doc else []
        if not problems:
            rows.append({**base, "problem": "", "objective": "", "optimal_split": "", "value": "", "unit": "",
                         "vs_conventional": "", "certificate": "", "vs_fair_reference": "", "sized_limits": ""})
            continue
        designs = {d["name"]: d for d in doc["designs"]}
        task_dim = int((doc.get("arm") or {}).get("task_dim", 2))
        torques = doc.get("limit_unit", "N m") == "N m"  # beside forces an equal-split torque arm means nothing
        for p in problems:
            if p["kind"] == "sizing":
                rows += [{**base, **r} for r in _sizing_rows(p, designs)]
                continue
            for k, name in _best_first(p):
                d = designs.get(name)
                split = _split(d) if d else ""
                if p["kind"] == "pareto":
                    split = f"Pareto front of {len(p.get('front', []))} splits (see the report)"
                res = p.get("result") or {}
                if p["kind"] == "topologies" and isinstance(res, dict):
                    res = (res.get("results") or [{}] * (k + 1))[k]
                measure, _, index = (p["objectives"][0].split() + ["", "", ""])[:3]
                candidate = name.replace('optimum_' + p['name'] + '_', '')
                best = p["kind"] == "topologies" and candidate == ((p.get("result") or {}).get("ranking") or [""])[0]
                rows.append({**base, "problem": p["name"] + (f" [{candidate}]" if p["kind"] == "topologies" else ""),
                             "objective": " vs ".join(p["objectives"]) + (" (best)" if best else ""),
                             "optimal_split": split,
                             "value": _num(res.get("value")) if isinstance(res, dict) else "",
                             "unit": index_unit(measure, index, task_dim) if p["kind"] != "pareto" else "",
                             "vs_conventional": _ratio(res) if isinstance(res, dict) and torques else "",
                             "vs_fair_reference": _fair_ratio(p, res) if p["kind"] == "optimize" else "",
                             "sized_limits": "",
                             "certificate": _front_certificate(p) if p["kind"] == "pareto" else
                             certificate_word(res.get("certificate")) if isinstance(res, dict) else ""})
    return rows


def _front_certificate(p: dict) -> str:
    """The certificates of a Pareto front's points in the report's words (:func:`~.recommend.certificate_word`):
    one word where every point has it, else each word with its count (``5 global, 2 local``)."""
    points = (p.get("result") or {}).get("points") if isinstance(p.get("result"), dict) else None
    words = [certificate_word(q.get("certificate")) for q in points or [] if isinstance(q, dict)]
    words = [w for w in words if w]
    kinds = list(dict.fromkeys(words))
    if len(kinds) <= 1:
        return kinds[0] if kinds else ""
    return ", ".join(f"{words.count(k)} {k}" for k in kinds)


def _best_first(p: dict) -> list[tuple[int, str]]:
    """(index, optimum design name) of a problem's optima; a topologies problem's in its ranking, best first."""
    optima = list(enumerate(p["optimum"] or [""]))
    ranking = (p.get("result") or {}).get("ranking") if p["kind"] == "topologies" else None
    if not ranking:
        return optima
    place = {f"optimum_{p['name']}_{n}": i for i, n in enumerate(ranking)}
    return sorted(optima, key=lambda o: place.get(o[1], len(place)))


def _split(d: dict) -> str:
    """``shoulder 46.7%; elbow 10.9%`` of a design: each actuator's share as the report gives it, of what
    :func:`~optimize.study.recommend.share_basis` says: of the weighted budget where the design has budget weights
    (``of the budget``, results.json's ``share``), of its own unit's total where it mixes forces [N] and torques
    [N m] (``of N``; a share of N plus N m would mix units), else of the total output."""
    basis = share_basis(d)
    if basis != "unit":
        of = " of the budget" if basis == "budget" else ""
        return "; ".join(f"{a['name']} {100 * a['share']:.1f}%{of}" for a in d["actuators"])
    units = {a["name"]: a.get("unit", d.get("limit_unit", "N m")) for a in d["actuators"]}
    shares = unit_shares(list(units), [a["half_range"] for a in d["actuators"]], units)  # as results.json's
    return "; ".join(f"{a['name']} {100 * f:.1f}% of {units[a['name']]}" for a, f in zip(d["actuators"], shares))


def _sizing_rows(p: dict, designs: dict) -> list[dict]:
    """A sizing problem's candidates, cheapest first (their split each actuator's share of the cost; summary.md's
    also each sized limit, :func:`_sized_limits`), then those that cannot meet the requirements."""
    res = p.get("result") if isinstance(p.get("result"), dict) else {}
    cands = {c["name"]: c for c in (res or {}).get("candidates", [])}
    ranking = (res or {}).get("ranking") or []
    rows = []
    for k, name in enumerate(ranking):
        c = cands[name]
        d = designs.get(c.get("design", f"sized_{p['name']}_{name}"))
        shares = c.get("contributions") or {}  # each actuator's share of the cost, as the report gives it
        order = [a["name"] for a in d["actuators"]] if d else []
        split = "; ".join(f"{a} {100 * shares[a]:.1f}% of the cost" for a in sorted(
            shares, key=lambda a: order.index(a) if a in order else len(order))) if shares else (_split(d) if d else "")
        limits = _sized_limits(c)
        shown = "; ".join(text + (f" ({100 * shares[a]:.1f}% of the cost)" if a in shares and "not needed" not in text
                                  else "") for a, text in limits) if limits else split
        rows.append({"problem": f"{p['name']} [{name}]", "objective": "cost" + (" (cheapest)" if k == 0 else ""),
                     "optimal_split": split, "value": _num(c.get("cost")),
                     "unit": (res or {}).get("cost_unit", ""),
                     "vs_conventional": "", "certificate": certificate_word(c.get("certificate")),
                     "vs_fair_reference": "", "sized_limits": "; ".join(text for _, text in limits),
                     "split_shown": shown})
    for name in cands:
        if name not in ranking:
            rows.append({"problem": f"{p['name']} [{name}]", "objective": "cost",
                         "optimal_split": "cannot meet the requirements", "value": "", "unit": "",
                         "vs_conventional": ""})
    if not rows:
        rows.append({"problem": p["name"], "objective": "cost", "optimal_split": "", "value": "", "unit": "",
                     "vs_conventional": ""})
    return rows


def _sized_limits(c: dict) -> list[tuple[str, str]]:
    """``[(actuator, "shoulder ±12.3 N m"), ...]`` of a sized candidate of results.json, in its actuator order: each
    sized limit with its unit (and its speed limit where sized) as the report gives it
    (:func:`~optimize.study.recommend.sizing_limits_text`); ``[]`` where the candidate records no limits."""
    names, limits = c.get("actuators"), c.get("limits")
    lower, upper = c.get("lower"), c.get("upper")
    if not (isinstance(names, list) and isinstance(limits, dict) and isinstance(lower, list)
            and isinstance(upper, list) and len(names) == len(lower) == len(upper) and set(names) <= set(limits)):
        return []
    return [(a, sizing_limits_text({**c, "actuators": [a], "lower": [lo], "upper": [hi]}))
            for a, lo, hi in zip(names, lower, upper)]


def _results_of(folder: Path) -> dict:
    """The results document of a study's output folder, or ``{}`` when it cannot be read."""
    try:
        return json.loads((folder / "results.json").read_text("utf-8"))
    except (OSError, ValueError):
        return {}


def _num(x) -> str:
    if isinstance(x, (int, float)):
        return f"{x:.6g}"
    return "" if x is None else str(x)


def _fair_ratio(p: dict, res) -> str:
    """An optimize problem's optimum value over its fair reference's (results.json's ``reference``, as the report's
    recommendation reads it), or ``""`` where the problem has no fair reference or either value is missing."""
    ref = p.get("reference")
    v = res.get("value") if isinstance(res, dict) else None
    r = ref.get("value") if isinstance(ref, dict) else None
    if not isinstance(v, (int, float)) or not isinstance(r, (int, float)) or not r or not math.isfinite(v) \
            or not math.isfinite(r):
        return ""
    return f"{v / r:.4g}"


def _ratio(res: dict) -> str:
    for key in ("improvement_over_conventional", "ratio_to_conventional", "vs_conventional"):
        if isinstance(res.get(key), (int, float)):
            return f"{res[key]:.4g}"
    v, c = res.get("value"), res.get("conventional_value")
    if isinstance(v, (int, float)) and isinstance(c, (int, float)) and c:
        return f"{v / c:.4g}"
    return ""


#: The columns of summary.csv; ``certificate`` (global, local or not certified, as the report words it), then
#: ``vs_fair_reference`` and ``sized_limits`` (:func:`summary_rows`) came last, after the columns of earlier versions.
_COLUMNS = ("study", "status", "problem", "objective", "optimal_split", "value", "unit", "vs_conventional", "file",
            "content_hash", "error", "certificate", "vs_fair_reference", "sized_limits")


def render_summary(report: BatchReport) -> tuple[str, str]:
    """``summary.csv`` and ``summary.md`` texts."""
    rows = summary_rows(report)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in _COLUMNS})
    n_done = sum(e.status == "done" for e in report.entries)
    n_skip = sum(e.status == "skipped" for e in report.entries)
    n_fail = len(report.failed)
    n_partial = len(report.partial)
    n_stopped = sum(e.status == "stopped" for e in report.entries)
    md = ["# Batch summary", "",
          f"{len(report.entries)} studies: {n_done} run, {n_skip} already current (skipped), {n_partial} partial "
          f"(written, some design problems failed), {n_fail} failed"
          + (f", {n_stopped} not finished (the batch was stopped)." if n_stopped else "."), "",
          "| study | status | problem | objective | optimal split (share of total output) | value | × fair reference | "
          "× equal split | certificate |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        has_report = r["status"] not in ("failed", "stopped") and (report.out / r["study"] / "report.md").is_file()
        link = f"[{md_text(r['study'])}]({r['study']}/report.md)" if has_report else md_text(r["study"])
        value = f"{r['value']} {r['unit']}" if r["value"] and r["unit"] else r["value"]
        fair = r.get("vs_fair_reference") or ("—" if r["problem"] else "")
        md.append(f"| {link} | {r['status']} | {md_text(r['problem'])} | {md_text(r['objective'])} | "
                  f"{md_text(r.get('split_shown') or r['optimal_split'])} | {value} | {fair} | {r['vs_conventional']} "
                  f"| {r.get('certificate', '')} |")
    md += ["", "Values are in the unit after them (a sizing candidate's value is its cost; its split gives each "
           "actuator's sized limit, as its report does, with its share of the cost). × fair reference: the optimum's "
           "value over its fair reference's, the baseline's actuators optimised for the same objective on the same "
           "budget and bounds: the gain the report's recommendation gives (— where the problem has none: a "
           "topologies problem compares its topologies in its rows, a sizing problem its candidates' costs). "
           "× equal split: against the equal-split conventional arm, one joint-torque actuator per joint with the "
           "same total output split equally between the joints (not a design of the study's own, so not the gain "
           "over anything the study built: read the fair reference first). Certificate: global (a certified global "
           "optimum), local (the best local optimum of several starts) or not certified (the best design found, not "
           "proven the best; the report says why)."]
    troubled = [e for e in report.entries if e.status in ("failed", "partial", "stopped")]
    if troubled:
        md += ["", "## Errors", "",
               "Each failed study (nothing written), each partial one (written without the design problems "
               "that failed) and each the stopped batch did not finish, with its error.", ""]
        md += [f"- `{md_text(e.name)}` ({md_text(Path(e.source).name)}), {e.status}: "
               f"{md_text(e.error or 'no error text', MAX_SUMMARY_ERROR_CHARS)}"
               + (" (the whole text is in summary.csv)" if len(" ".join((e.error or "").split()))
                  > MAX_SUMMARY_ERROR_CHARS else "")
               + (f"; its folder keeps an earlier result of it, not this run's ({md_text(e.name)}/report.md)"
                  if e.status == "failed" and (report.out / e.name / "report.md").is_file() else "")
               for e in troubled]
    return buf.getvalue(), "\n".join(md) + "\n"


#: Longest error text summary.md shows for one study (the full text is in the study's report and run.json).
MAX_SUMMARY_ERROR_CHARS = 500
_MD_SPECIAL = "\\`*[]<>|~"  # not _: inside a word (a name, a solver status) it is never emphasis


def md_text(text: str, cap: int | None = None) -> str:
    r"""``text`` as literal markdown on one line: whitespace runs (newlines too) collapsed, control characters escaped
    (:func:`~optimize.study.errors.printable`), cut to ``cap`` characters, and the characters markdown reads as
    markup inside a line (``\ ` * [ ] < > | ~``) escaped with a backslash, so that an error text cannot break a
    table, emphasise, or inject a link or HTML."""
    one = printable(" ".join(str(text).split()), cap)
    return "".join(f"\\{ch}" if ch in _MD_SPECIAL else ch for ch in one)
