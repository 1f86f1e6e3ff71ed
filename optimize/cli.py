"""The ``actdesign`` command: run, check and batch-run design studies.

::

    actdesign run STUDY.yaml [--out DIR] [--reduced]
    actdesign check STUDY.yaml [STUDY.yaml ...]
    actdesign batch PATHS... [--out DIR] [--jobs N] [--scheduler ADDRESS] [--reduced] [--force]
    actdesign --version

Exit codes: 0 success, 1 a study failed while running, 2 bad input (nothing is written), 130 Ctrl-C and 143 SIGTERM
(all work stops within seconds; finished studies are kept, unfinished ones are not written). Errors are one line on
stderr; ``--debug`` adds the traceback. ``ACTDESIGN_REDUCED=1`` in the environment is the same as ``--reduced``
(few postures and starts: for smoke tests).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
import traceback
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from manipulability.errors import DesignError
from optimize.interrupt import Terminated
from optimize.study.batch import load_batch, run_batch, run_meta
from optimize.study.errors import StudyError
from optimize.study.loader import load_study
from optimize.study.output import check_out_dir, write_study_dir
from optimize.study.report import render
from optimize.study.runner import run_study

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
    p = _Parser(prog="actdesign", description="Design robot-arm actuation with multi-articular actuators: run "
                                              "studies described in YAML files.", parents=[common])
    p.add_argument("--version", action="version", version=_version(), help="print the version and exit")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    r = sub.add_parser("run", parents=[common], help="run one study and write its report",
                       description="Run one study: DIR/report.md, results.json, indices.csv, figures/.")
    r.add_argument("study", metavar="STUDY.yaml")
    r.add_argument("--out", metavar="DIR", help="output folder (default results/<study name>)")
    r.add_argument("--reduced", action="store_true", help="few postures and starts (quick check)")
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    c = sub.add_parser("check", parents=[common], help="validate study files without running them")
    c.add_argument("studies", nargs="+", metavar="STUDY.yaml")
    b = sub.add_parser("batch", parents=[common], help="run many studies (local processes or Dask)",
                       description="Run every study named (folders expand to their *.yaml files); each into "
                                   "DIR/<study>/, with DIR/summary.csv and DIR/summary.md. Studies whose results are "
                                   "current (same content hash) are skipped.")
    b.add_argument("paths", nargs="+", metavar="PATH")
    b.add_argument("--out", metavar="DIR", default="results/batch", help="output folder (default results/batch)")
    b.add_argument("--jobs", metavar="N", type=int, default=None, help="local worker processes (default: CPUs)")
    b.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://host:8786")
    b.add_argument("--reduced", action="store_true", help="few postures and starts (quick check)")
    b.add_argument("--force", action="store_true", help="rerun studies whose results are current")
    return p


def _reduced(args) -> bool:
    return bool(getattr(args, "reduced", False)) or os.environ.get("ACTDESIGN_REDUCED", "") not in ("", "0")


def _cmd_check(args) -> int:
    for path in args.studies:
        rs = load_study(path)
        print(f"{path}: ok ({rs.name}: {len(rs.designs)} designs, {rs.q.shape[0]} postures, "
              f"{len(rs.problems)} problems, {len(rs.study.figures)} figures)")
    return EXIT_OK


def _cmd_run(args) -> int:
    rs = load_study(args.study, reduced=_reduced(args))
    shown = Path(args.out) if args.out else Path("results") / rs.name
    out = check_out_dir(shown, kind="study")
    t0 = time.perf_counter()
    run = run_study(rs)
    outputs = render(run, figures=not args.no_figures)
    outputs.run["wall_time_s"] = time.perf_counter() - t0
    write_study_dir(out, outputs.files, run_meta(rs, outputs.run))
    n_fig = sum(1 for f in outputs.files if f.startswith("figures/") and f.endswith(".png"))
    print(f"wrote {shown / 'report.md'} (with results.json, indices.csv and {n_fig} figures) in "
          f"{outputs.run['wall_time_s']:.1f} s")
    return EXIT_OK


def _progress_printer(total_hint: int):
    if sys.stdout.isatty():
        prog = Progress(TextColumn("[bold]studies"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                        TextColumn("{task.description}"), transient=False)
        task = prog.add_task("", total=total_hint)
        prog.start()

        def update(entry, done, total):
            prog.update(task, completed=done, total=total, description=f"{entry.name}: {entry.status}")
            if entry.status == "failed":
                prog.console.print(f"[red]failed[/red] {entry.name}: {entry.error}")

        return update, prog.stop

    def plain(entry, done, total):
        extra = f": {entry.error}" if entry.error else (f" ({entry.seconds:.1f} s)" if entry.status == "done" else "")
        print(f"[{done}/{total}] {entry.status} {entry.name}{extra}", flush=True)

    return plain, lambda: None


def _cmd_batch(args) -> int:
    reduced = _reduced(args)
    studies = load_batch(args.paths, reduced=reduced)
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    update, stop = _progress_printer(len(studies))
    try:
        report = run_batch(args.paths, args.out, jobs=jobs, scheduler=args.scheduler, reduced=reduced,
                           force=args.force, progress=update, studies=studies)
    finally:
        stop()
    n_fail = len(report.failed)
    print(f"wrote {Path(args.out) / 'summary.md'} and summary.csv: {len(report.entries)} studies, {n_fail} failed")
    for e in report.failed:
        print(f"actdesign: study {e.name} failed: {e.error}", file=sys.stderr)
    return EXIT_FAILED if n_fail else EXIT_OK


def _terminate(signum, frame):
    raise Terminated()


def main(argv=None) -> int:
    """Entry point of the ``actdesign`` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    logging.basicConfig(level=logging.DEBUG if debug else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    logging.captureWarnings(True)
    if not debug:
        logging.getLogger("py.warnings").setLevel(logging.ERROR)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        args = _parser().parse_args(argv)
    except _UsageError as e:
        print(f"actdesign: error: {e} (see actdesign --help)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SystemExit as e:  # --help, --version
        return int(e.code or 0)
    commands = {"run": _cmd_run, "check": _cmd_check, "batch": _cmd_batch}
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)  # SIGTERM cleans up like Ctrl-C (workers stopped, staging removed)
    try:
        return commands[args.command](args)
    except StudyError as e:
        _report(e, debug)
        return EXIT_BAD_INPUT
    except Terminated:
        print("actdesign: terminated (SIGTERM): finished studies are kept, unfinished ones were not written",
              file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("actdesign: interrupted (Ctrl-C): finished studies are kept, unfinished ones were not written",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except DesignError as e:
        _report(e, debug, prefix="study failed: ")
        return EXIT_FAILED
    except Exception as e:  # noqa: BLE001 - a run failed in an unforeseen way: one line, exit 1
        _report(e, debug, prefix=f"study failed ({type(e).__name__}): ")
        return EXIT_FAILED


def _report(e: BaseException, debug: bool, prefix: str = "") -> None:
    if debug:
        traceback.print_exception(e, file=sys.stderr)
    text = " ".join(str(e).split()) or type(e).__name__
    print(f"actdesign: {prefix}{text}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
