"""The ``actdesign`` command's entry point, kept apart from the packages it runs.

Importing the command (numpy, pinocchio, cvxpy, CasADi, matplotlib) takes seconds; a Ctrl-C or SIGTERM in that time
printed a Python traceback and ended with the signal's raw status. Here the signals are caught first, so one during
start-up ends the command with one line and the exit code of that signal (130, 143, 129), as a signal does later
(:func:`optimize.cli.main`). Nothing has been written then. This is why :func:`main` imports :mod:`optimize.cli`
inside the function: the handlers must be in place before that import starts.
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["main"]

#: The signals caught during start-up (each unless the caller ignores it, as ``nohup`` does SIGHUP).
STARTUP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _starting(signum: int, _frame) -> None:
    what = "interrupted (Ctrl-C)" if signum == signal.SIGINT else f"terminated ({signal.Signals(signum).name})"
    os.write(2, f"actdesign: {what} while starting: nothing was written\n".encode())
    os._exit(128 + signum)  # nothing to clean up yet: no file is open and no worker started


def main() -> int:
    """Run ``actdesign`` (:func:`optimize.cli.main`) with the start-up signals handled."""
    previous = {s: signal.signal(s, _starting) for s in STARTUP_SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    from optimize.cli import main as run  # after the handlers (see the module docstring)

    # Ctrl-C is Python's again (the command turns KeyboardInterrupt into its one line from here on); SIGTERM and
    # SIGHUP keep the start-up handler until the command sets its own, before it does any work
    if signal.SIGINT in previous:
        handler = previous[signal.SIGINT]
        signal.signal(signal.SIGINT, signal.SIG_DFL if handler is None else handler)  # None: a handler set from C
    code = run()
    # the command has done its work and said so: a signal while the interpreter shuts down (a few tenths of a second
    # of workers, atexit hooks and extension modules) is ignored, so the exit code stays the command's. Ignored, not
    # handled: CPython resets the signals it handles to their default late in its shutdown, but leaves ignored ones.
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # closed or broken: nothing more can be said on it
            pass
    for s in STARTUP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    return code
