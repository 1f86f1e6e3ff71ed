"""Only for the forkserver of a batch (:class:`optimize.study.batch._LocalRunner` puts it first in the forkserver's
preload list): the forkserver dies with the batch process, even when that is killed with SIGKILL, and each worker
dies with the forkserver (``PR_SET_PDEATHSIG`` in the worker initializer), so no study computes on for nobody.

Without it the forkserver outlives the batch: every worker holds the forkserver's "alive" pipe open, so the
forkserver never sees the batch go, and the workers compute on as orphans. Importing this module anywhere but in a
forkserver does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import traceback
from types import FrameType

__all__ = ["die_with_parent", "quiet_when_the_batch_stopped"]

_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Ask Linux to send this process SIGKILL when its parent ends (no-op elsewhere); exit now if it already has."""
    if not sys.platform.startswith("linux"):
        return
    parent = os.getppid()
    with contextlib.suppress(OSError, AttributeError):
        if ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL) == 0 and os.getppid() != parent:
            os._exit(1)  # the parent ended before the request took effect


def _importing_in_forkserver() -> bool:
    """Whether this import runs inside ``multiprocessing.forkserver.main`` (its preload step)."""
    server = sys.modules.get("multiprocessing.forkserver")
    frame: FrameType | None = sys._getframe()
    while server is not None and frame is not None:
        if frame.f_code is server.main.__code__:
            return True
        frame = frame.f_back
    return False


def quiet_when_the_batch_stopped(kind, value, tb) -> None:
    """The forkserver's ``sys.excepthook`` (its children inherit it): a worker that starts while the batch stops
    finds the pool's semaphores gone (FileNotFoundError unpickling them in ``multiprocessing.synchronize``) and would
    print that traceback after the batch's one-line message; it ends silently, as the work is gone too. Anything
    else is printed as usual."""
    if issubclass(kind, FileNotFoundError) and any(
            frame.f_code.co_name == "__setstate__" and frame.f_code.co_filename.endswith("synchronize.py")
            for frame, _ in traceback.walk_tb(tb)):
        return
    sys.__excepthook__(kind, value, tb)


if _importing_in_forkserver():
    die_with_parent()
    sys.excepthook = quiet_when_the_batch_stopped
