"""Ctrl-C and SIGTERM that reach Python while a C++ solver runs.

CasADi turns a ``KeyboardInterrupt`` raised inside IPOPT into a failed solve (it logs ``KeyboardInterruptException``)
and returns, so a multi-start loop would go on to its next start. Inside :func:`watching`, the handlers of SIGINT
(and of SIGTERM, when the ``actdesign`` command installed one) also record the exception they raise; :func:`check`,
called after each solver run, raises it again.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

__all__ = ["Terminated", "watching", "check"]

_pending: list[BaseException] = []


class Terminated(KeyboardInterrupt):
    """SIGTERM (or SIGHUP), raised like Ctrl-C so that the same clean-up runs (the ``actdesign`` command exits with 143,
    or 129 for a hang-up); ``args[0]`` is the signal."""


def _recording(previous):
    def handler(signum, frame):
        try:
            previous(signum, frame)
        except BaseException as e:
            _pending.append(e)
            raise
    return handler


@contextlib.contextmanager
def watching() -> Iterator[None]:
    """Record the interrupts raised by the signal handlers while the block runs (main thread only; elsewhere a
    no-op, since only the main thread receives signals)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {}
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        previous = signal.getsignal(sig)
        if callable(previous):
            saved[sig] = previous
            signal.signal(sig, _recording(previous))
    _pending.clear()
    try:
        yield
    finally:
        for sig, previous in saved.items():
            signal.signal(sig, previous)
        _pending.clear()


def check() -> None:
    """Raise the interrupt that a solver swallowed since the last check, if any."""
    if _pending:
        e = _pending[-1]
        _pending.clear()
        raise e
