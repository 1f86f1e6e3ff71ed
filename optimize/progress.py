"""Progress of long computations (a study's problems, a Pareto front's points, a multi-start's starts), for whoever
listens: the ``actdesign`` command draws it on a terminal; with no listener a report costs one lookup.

A computation calls :func:`report` at each step; a caller that wants to see the steps wraps the computation in
:func:`listening`. Steps nest (a start inside a Pareto point inside a problem): each has a ``stage`` name, and a
listener shows the stages it cares about. The listener lives in a context variable, so threads do not see each
other's progress.
"""

from __future__ import annotations

import contextlib
import contextvars
from dataclasses import dataclass
from typing import Callable, Iterator

__all__ = ["Step", "report", "listening"]


@dataclass(frozen=True)
class Step:
    """``done`` of ``total`` steps of ``stage`` finished (``done = 0`` when a stage begins); ``label`` says what is
    being done (a problem name, the bound of a Pareto point), ``detail`` how the last step ended."""

    stage: str
    done: int
    total: int
    label: str = ""
    detail: str = ""


_listener: contextvars.ContextVar[Callable[[Step], None] | None] = contextvars.ContextVar("actdesign_progress",
                                                                                         default=None)


def report(stage: str, done: int, total: int, label: str = "", detail: str = "") -> None:
    """Tell the listener, if any, that ``done`` of ``total`` steps of ``stage`` are finished."""
    listener = _listener.get()
    if listener is not None:
        listener(Step(stage, int(done), int(total), label, detail))


@contextlib.contextmanager
def listening(callback: Callable[[Step], None]) -> Iterator[None]:
    """Send every :func:`report` made while the block runs (in this thread or context) to ``callback``."""
    token = _listener.set(callback)
    try:
        yield
    finally:
        _listener.reset(token)
