"""The ``actdesign`` command: write, check, run and batch-run design studies.

::

    actdesign init NAME                  # NAME.yaml: a commented starting study that runs as it is
    actdesign check STUDY.yaml [STUDY.yaml ...]
    actdesign run STUDY.yaml [--out DIR] [--reduced] [--no-figures] [--quiet]
    actdesign batch PATHS... [--out DIR] [--jobs N] [--scheduler ADDRESS] [--reduced] [--force] [--quiet]
    actdesign schema                     # the JSON Schema of a study file, for editors
    actdesign --version

Exit codes: 0 success, 1 a study (or one of its design problems) failed while running, 2 bad input (nothing is
written), 130 Ctrl-C, 143 SIGTERM and 129 SIGHUP (all work stops within seconds; finished studies are kept,
unfinished ones are not written). Errors go to stderr: one line each, and a study file with several problems gets a
one-line summary followed by one line per problem; ``--debug`` adds the traceback. ``run`` and ``batch`` show their
progress on a terminal (not when stdout is a file or a pipe, nor with ``--quiet``). ``ACTDESIGN_REDUCED=1`` in the
environment is the same as ``--reduced`` (few postures and starts: for smoke tests).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import signal
import sys
import threading
import time
import traceback
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Callable, Iterator, TextIO

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from manipulability.errors import DesignError
from optimize import progress
from optimize.interrupt import Terminated
from optimize.study.batch import load_batch, run_batch, run_meta
from optimize.study.errors import StudyError, printable
from optimize.study.loader import load_study
from optimize.study.output import check_out_dir, write_study_dir
from optimize.study.report import render
from optimize.study.runner import run_study, unsolvable_problems
from optimize.study.schema import NAME_PATTERN, json_schema
from optimize.study.starter import starter_study

__all__ = ["main", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_TERMINATED"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def _version() -> str:
    """``actdesign <version>`` of the installed distribution (``unknown`` when run from a source tree)."""
    try:
        return f"actdesign {version('actdesign')}"
    except PackageNotFoundError:
        return "actdesign unknown"


def _parser() -> _Parser:
    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks and debug logging")
    quiet = _Parser(add_help=False)
    quiet.add_argument("--quiet", action="store_true", help="show no progress (errors and the closing line remain)")
    p = _Parser(prog="actdesign", description="Design robot-arm actuation with multi-articular actuators: run "
                                              "studies described in YAML files.", parents=[common])
    p.add_argument("--version", action="version", version=_version(), help="print the version and exit")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    i = sub.add_parser("init", parents=[common], help="write NAME.yaml, a commented starting study",
                       description="Write NAME.yaml in the current folder: a small commented study (a two-link arm "
                                   "under gravity with a bi-articular actuator, a sweep, evaluation, one design "
                                   "problem, figures) that runs as it is. An existing file is never replaced.")
    i.add_argument("name", metavar="NAME", help="study name: letters, digits, _ . - (at most 64), starting with a "
                                                "letter or _")
    r = sub.add_parser("run", parents=[common, quiet], help="run one study and write its report",
                       description="Run one study: DIR/report.md, results.json, indices.csv, figures/.")
    r.add_argument("study", metavar="STUDY.yaml")
    r.add_argument("--out", metavar="DIR", help="output folder (default results/<study name>)")
    r.add_argument("--reduced", action="store_true", help="few postures and starts (quick check)")
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    c = sub.add_parser("check", parents=[common], help="validate study files without running them",
                       description="Validate each study file and report every problem of each.")
    c.add_argument("studies", nargs="+", metavar="STUDY.yaml")
    b = sub.add_parser("batch", parents=[common, quiet], help="run many studies (local processes or Dask)",
                       description="Run every study named (folders expand to their *.yaml files); each into "
                                   "DIR/<study>/, with DIR/summary.csv and DIR/summary.md. Studies whose results are "
                                   "current (same content hash) are skipped.")
    b.add_argument("paths", nargs="+", metavar="PATH")
    b.add_argument("--out", metavar="DIR", default="results/batch", help="output folder (default results/batch)")
    b.add_argument("--jobs", metavar="N", type=int, default=None, help="local worker processes (default: CPUs)")
    b.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://host:8786")
    b.add_argument("--reduced", action="store_true", help="few postures and starts (quick check)")
    b.add_argument("--force", action="store_true", help="rerun studies whose results are current")
    sub.add_parser("schema", parents=[common], help="print the JSON Schema of a study file",
                   description="Print the JSON Schema (draft 2020-12) of a study file on stdout, for editors: e.g. "
                               "actdesign schema > study.schema.json, then '# yaml-language-server: "
                               "$schema=study.schema.json' as a study's first line.")
    return p


def _reduced(args) -> bool:
    return bool(getattr(args, "reduced", False)) or os.environ.get("ACTDESIGN_REDUCED", "") not in ("", "0")


def _cmd_init(args) -> int:
    name = args.name.removesuffix(".yaml").removesuffix(".yml") if isinstance(args.name, str) else args.name
    if not NAME_PATTERN.match(name):
        hint = " (no spaces)" if " " in name else ""
        raise StudyError("NAME", f"expected a study name of at most 64 letters, digits, _ . - starting with a letter "
                                 f"or _{hint}, got {name!r}")
    path = Path(f"{name}.yaml")
    text = starter_study(name).encode("utf-8")
    try:  # O_EXCL: never replace a file (or follow a link planted at the name)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
    except FileExistsError:
        raise StudyError("", f"{path} exists; init never replaces a file (choose another name or remove it)") \
            from None
    except OSError as e:
        raise StudyError("", f"cannot write {path}: {e.strerror or e}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text)
    except OSError as e:
        with contextlib.suppress(OSError):
            path.unlink()
        raise StudyError("", f"cannot write {path}: {e.strerror or e}") from None
    print(f"wrote {printable(str(path))}: a starting study; run it with: actdesign run {printable(str(path))}")
    return EXIT_OK


def _cmd_schema(args) -> int:
    sys.stdout.write(json.dumps(json_schema(), indent=2) + "\n")
    return EXIT_OK


def _cmd_check(args) -> int:
    bad = 0
    for path in args.studies:
        try:
            rs = load_study(path)
        except StudyError as e:
            _print_error(e)
            bad += 1
            continue
        unsolvable = unsolvable_problems(rs)
        if unsolvable:
            print("\n".join(f"actdesign: {path}: {line}" for line in unsolvable), file=sys.stderr)
            bad += 1
            continue
        print(f"{printable(path)}: ok ({rs.name}: {len(rs.designs)} designs, {rs.q.shape[0]} postures, "
              f"{len(rs.problems)} problems, {len(rs.study.figures)} figures)")
    return EXIT_BAD_INPUT if bad else EXIT_OK


def _cmd_run(args) -> int:
    rs = load_study(args.study, reduced=_reduced(args))
    shown = Path(args.out) if args.out is not None else Path("results") / rs.name  # "" is the current folder
    out = check_out_dir(shown, kind="study")
    args.earlier = any(out.iterdir()) if out.is_dir() else False  # an earlier result to keep (check_out_dir: ours)
    t0 = time.perf_counter()
    with _run_progress(sys.stdout, quiet=args.quiet):
        run = run_study(rs)
        progress.report("report", 0, 1, "report.md, results.json" + ("" if args.no_figures else " and figures"))
        outputs = render(run, figures=not args.no_figures)
        progress.report("report", 1, 1)
    outputs.run["wall_time_s"] = time.perf_counter() - t0
    published: list = []
    try:
        write_study_dir(out, outputs.files, run_meta(rs, outputs.run), published=published)
    except (Terminated, KeyboardInterrupt) as e:  # after the swap, only the clean-up was stopped: say so
        if published:
            e.written = printable(str(shown))  # type: ignore[attr-defined]
        raise
    n_fig = sum(1 for f in outputs.files if f.startswith("figures/") and f.endswith(".png"))
    failed = failed_problems(outputs.run)
    print(f"wrote {printable(str(shown / 'report.md'))} (with results.json, indices.csv and {n_fig} figures) in "
          f"{outputs.run['wall_time_s']:.1f} s" + (f"; {len(failed)} of {len(rs.problems)} problems failed"
                                                    if failed else ""))
    for f in failed:
        print(f"actdesign: {problem_failure_text(f)}", file=sys.stderr)
    return EXIT_FAILED if failed else EXIT_OK


def failed_problems(run: dict) -> list[dict]:
    """The design problems of a run that failed (``run["failed_problems"]``: ``{problem, error, hint}`` each)."""
    entries = run.get("failed_problems") or []
    return [e for e in entries if isinstance(e, dict)]


def problem_failure_text(entry: dict) -> str:
    """``problem NAME failed: ERROR (hint: HINT)``, on one line, printable."""
    error = " ".join(str(entry.get("error") or "unknown error").split())
    hint = " ".join(str(entry.get("hint") or "").split())
    text = f"problem {entry.get('problem', '?')} failed: {error}" + (f" (hint: {hint})" if hint else "")
    return printable(text, 2000)


# ----------------------------------------------------------------------------------------------------------------
# progress on a terminal
# ----------------------------------------------------------------------------------------------------------------
#: How deep each stage a run reports sits (optimize.progress): a step of a stage ends every deeper stage's bar.
STAGE_DEPTH = {"evaluate": 0, "evaluate optima": 0, "problem": 0, "report": 0, "pareto point": 1, "start": 2}
_STAGE_WORDS = {"evaluate": "designs", "evaluate optima": "optima", "problem": "problems", "report": "writing",
                "pareto point": "Pareto points", "start": "starts"}


class StageDisplay:
    """Draws the steps of a run (:func:`optimize.progress.report`) as bars, one per stage, on a rich
    :class:`~rich.progress.Progress`: designs evaluated, problems, the points of a Pareto front and the starts of a
    multi-start, nested in that order; a step of an outer stage removes the bars of the inner ones (they belong to
    the step before), and a problem that ends prints one line saying how."""

    def __init__(self, bars: Progress):
        self.bars = bars
        self.tasks: dict[str, TaskID] = {}

    def __call__(self, step: progress.Step) -> None:
        depth = STAGE_DEPTH.get(step.stage, len(STAGE_DEPTH))
        for stage in [s for s in self.tasks if STAGE_DEPTH.get(s, len(STAGE_DEPTH)) > depth]:
            self.bars.remove_task(self.tasks.pop(stage))
        words = _STAGE_WORDS.get(step.stage, step.stage)
        label = escape(printable(step.label, 80))
        description = f"{escape(words)}" + (f" [dim]{label}[/dim]" if label else "")
        total = max(step.total, step.done, 1)
        if step.stage in self.tasks:
            self.bars.update(self.tasks[step.stage], completed=step.done, total=total, description=description)
        else:
            self.tasks[step.stage] = self.bars.add_task(description, completed=step.done, total=total)
        if step.stage == "problem" and step.done > 0 and step.detail:
            self.bars.console.print(f"problem {label}: {escape(printable(step.detail, 200))}")


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a real stream
        return False


@contextlib.contextmanager
def _run_progress(stream: TextIO, *, quiet: bool) -> Iterator[None]:
    """Show the progress of the block on ``stream`` when it is a terminal and not ``quiet``; else nothing."""
    if quiet or not _is_terminal(stream):
        yield
        return
    bars = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=Console(file=stream), transient=True)
    with bars, progress.listening(StageDisplay(bars)):
        yield


def _progress_printer(total_hint: int, *, quiet: bool = False, stream: TextIO | None = None
                      ) -> tuple[Callable, Callable[[], None]]:
    """What ``batch`` shows after each study: a bar on a terminal, a line per study otherwise, nothing when
    ``quiet``."""
    out = sys.stdout if stream is None else stream
    if quiet:
        return (lambda entry, done, total: None), (lambda: None)
    if _is_terminal(out):
        prog = Progress(TextColumn("[bold]studies"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                        TextColumn("{task.description}"), console=Console(file=out), transient=False)
        task = prog.add_task("", total=total_hint)
        prog.start()

        def update(entry, done, total):
            prog.update(task, completed=done, total=total, description=f"{escape(entry.name)}: {entry.status}")
            if entry.status in ("failed", "partial"):
                prog.console.print(f"[red]{entry.status}[/red] {escape(entry.name)}: {escape(entry.error or '')}")

        return update, prog.stop

    def plain(entry, done, total):
        extra = f": {entry.error}" if entry.error else (f" ({entry.seconds:.1f} s)" if entry.status == "done" else "")
        print(f"[{done}/{total}] {entry.status} {entry.name}{extra}", file=out, flush=True)

    return plain, lambda: None


def _cmd_batch(args) -> int:
    reduced = _reduced(args)
    studies = load_batch(args.paths, reduced=reduced)
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    update, stop = _progress_printer(len(studies), quiet=args.quiet)
    try:
        report = run_batch(args.paths, args.out, jobs=jobs, scheduler=args.scheduler, reduced=reduced,
                           force=args.force, progress=update, studies=studies)
    finally:
        stop()
    n_fail, n_partial = len(report.failed), len(report.partial)
    print(f"wrote {printable(str(Path(args.out) / 'summary.md'))} and summary.csv: {len(report.entries)} studies, "
          f"{n_fail} failed"
          + (f", {n_partial} partial (some design problems failed)" if n_partial else ""))
    for e in report.failed:
        print(f"actdesign: study {e.name} failed: {e.error}", file=sys.stderr)
    for e in report.partial:
        print(f"actdesign: study {e.name} partial: {e.error}", file=sys.stderr)
    return EXIT_FAILED if n_fail or n_partial else EXIT_OK


def _stopped_text(command: str, stop: BaseException | None = None, args=None) -> str:
    """What a stopped command leaves: a run writes its study whole or not at all (``stop.written``: the folder it was
    written to, where the signal came after that; ``args.earlier``: whether its folder held an earlier result, which
    is then kept); a batch keeps finished ones."""
    written = getattr(stop, "written", None)
    if written:
        return (f"the study was written to {written} before it stopped; only its clean-up was cut short (the next "
                "run beside it removes what is left)")
    if command == "batch":
        return "finished studies are kept, unfinished ones were not written"
    if command == "run":
        if getattr(stop, "earlier_removed", False):
            return ("the study was not written, and its earlier result was removed to make room for it (the disk had "
                    "room for one result, not both); free some space and run it again")
        kept = getattr(args, "earlier", True)  # not known yet (stopped before the folder was checked): as before
        return "the study was not written" + (" (an earlier result of it is kept)" if kept else "")
    return "nothing was written"


def _terminate(signum, frame):
    raise Terminated(signum)


def main(argv=None) -> int:
    """Entry point of the ``actdesign`` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    logging.basicConfig(level=logging.DEBUG if debug else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    logging.captureWarnings(True)
    if not debug:
        logging.getLogger("py.warnings").setLevel(logging.ERROR)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:  # a Ctrl-C here, before any work, ends in one line too
        try:
            args = _parser().parse_args(argv)
        except _UsageError as e:
            print(f"actdesign: error: {e} (see actdesign --help)", file=sys.stderr)
            return EXIT_BAD_INPUT
        except SystemExit as e:  # --help, --version
            return int(e.code or 0)
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, _terminate)  # SIGTERM cleans up like Ctrl-C (workers stopped, staging gone)
            if signal.getsignal(signal.SIGHUP) is not signal.SIG_IGN:  # a hang-up too, unless ignored (nohup)
                signal.signal(signal.SIGHUP, _terminate)
    except KeyboardInterrupt:
        print("actdesign: interrupted (Ctrl-C) while starting: nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    commands = {"init": _cmd_init, "run": _cmd_run, "check": _cmd_check, "batch": _cmd_batch,
                "schema": _cmd_schema}
    try:
        return commands[args.command](args)
    except StudyError as e:
        if debug:
            traceback.print_exception(e, file=sys.stderr)
        _print_error(e)
        return EXIT_BAD_INPUT
    except Terminated as e:
        signum = e.args[0] if e.args else signal.SIGTERM
        print(f"actdesign: terminated ({signal.Signals(signum).name}): {_stopped_text(args.command, e, args)}",
              file=sys.stderr)
        return 128 + int(signum)
    except KeyboardInterrupt as e:
        print(f"actdesign: interrupted (Ctrl-C): {_stopped_text(args.command, e, args)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (actdesign schema | head): what it read is all it wanted
        with contextlib.suppress(OSError, ValueError):  # no "Exception ignored" at exit (Python docs, SIGPIPE)
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except DesignError as e:
        _report(e, debug, prefix="study failed: ")
        return EXIT_FAILED
    except Exception as e:  # noqa: BLE001 - a run failed in an unforeseen way: one line, exit 1
        if isinstance(e, OSError):  # a full disk, a quota, a folder that went away: which file, what was kept
            where = f" ({printable(os.fsdecode(e.filename))})" if e.filename else ""
            _report(e, debug, prefix="study failed: ", text=f"{e.strerror or type(e).__name__}{where}; "
                                                            f"{_stopped_text(args.command, e, args)}")
        else:
            _report(e, debug, prefix=f"study failed ({type(e).__name__}): ")
        return EXIT_FAILED


def _print_error(e: StudyError) -> None:
    """A bad study file on stderr: one line, or a summary line and one line per problem."""
    lines = e.lines()
    print("\n".join([f"actdesign: {lines[0]}", *lines[1:]]), file=sys.stderr)


def _report(e: BaseException, debug: bool, prefix: str = "", text: str | None = None) -> None:
    if debug:
        traceback.print_exception(e, file=sys.stderr)
    text = text or " ".join(str(e).split()) or type(e).__name__
    print(f"actdesign: {prefix}{text}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
