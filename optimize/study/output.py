"""Writing a study's outputs so that no reader ever sees a partial result, and no user's file is ever lost.

Promises (docs/RELIABILITY.md lists the tests that check each):

* **Only our own folders are replaced.** Every folder the project writes carries a marker, ``.actdesign.json``, with
  its kind (``study`` or ``batch``) and, for a study, the list of its files and the sha256 of each. An output path
  must be new, empty, or a folder with our marker (or a results folder of an earlier version, recognised strictly
  by its files: :func:`_legacy_kind`); a study folder is replaced only when it holds nothing beyond the files its
  marker lists (no other file, folder or link), each unchanged since it was written. Anything else is refused up
  front (:func:`check_out_dir`, :func:`check_study_dirs`), before any work is done, and again at the moment of
  replacing.
* **Atomic results.** A study's files are written into a staging folder of this writer's own (:class:`Staging`):
  created fresh with ``mkdir`` (never an existing path, never through a link), locked with ``flock`` for the
  writer's lifetime, flushed to disk, checked complete, and renamed into place with :func:`os.replace`. An older
  result is first renamed aside into the staging folder and removed once the new folder is in place. A crash at any
  point leaves the old complete folder, the new complete folder or no folder, never a half-written one.
* **Staging.** A batch stages inside ``OUT/.partial/`` (which must be a real folder, not a link); ``actdesign run``
  stages beside the study folder (``.actdesign-<id>``), since a folder cannot be swapped atomically from inside. A
  staging folder whose lock is free belongs to a crashed run and is removed by the next writer into the same place.
* **Resumable.** :func:`current_hash` is the content hash of a complete result: the marker's, when every file it
  lists is present; a rerun skips a study only then.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import threading
import time
import uuid
from pathlib import Path
from typing import Iterator

from manipulability._validate import short_repr

from .errors import StudyError

__all__ = ["PARTIAL_DIR", "MARKER", "BATCH_FILES", "Staging", "write_study_dir", "current_hash", "existing_hash",
           "write_file_atomic", "check_out_dir", "check_study_dirs", "mark_folder", "publish_lock"]

PARTIAL_DIR = ".partial"
MARKER = ".actdesign.json"
_STAGING_PREFIX = ".actdesign-"
_LOCK = ".lock"
#: The contents of a staging folder's lock file: a folder whose lock does not hold it is never swept away.
_LOCK_TOKEN = b"actdesign staging folder\n"
#: the files of a study folder written before the marker existed (its figures are those its results.json lists)
_LEGACY_STUDY = frozenset({"results.json", "report.md", "indices.csv", "run.json", "figures"})
#: the entries beside the study folders of a batch folder written before the marker existed
_LEGACY_BATCH = frozenset({"summary.csv", "summary.md", PARTIAL_DIR})
#: a batch folder's own entries beside its study folders (so no study may take one of these names)
BATCH_FILES = frozenset({"summary.csv", "summary.md", PARTIAL_DIR, MARKER})
#: how each summary of a batch folder of an earlier version begins (its first line): recognised as ours by content
_LEGACY_SUMMARY = {"summary.md": lambda line: line == "# Batch summary",
                   "summary.csv": lambda line: line.startswith("study,status,")}
_NAME_MAX = 255
_PATH_MAX = 4096


# ----------------------------------------------------------------------------------------------------------------
# what is ours
# ----------------------------------------------------------------------------------------------------------------
def _marker(folder: Path) -> dict | None:
    """The marker document of ``folder``, or None when it has none (or it is not ours)."""
    p = folder / MARKER
    try:
        if not stat.S_ISREG(os.lstat(p).st_mode):
            return None
        doc = json.loads(p.read_bytes().decode("utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("written_by") == "actdesign" else None


def _legacy_kind(folder: Path, names: set[str]) -> str | None:
    """``study`` or ``batch`` for a results folder of an earlier version (no marker), recognised by its entries.

    A study folder holds ``results.json`` (with the study's content hash) and only the other files of a study. A
    batch folder holds at least one study folder recognised as ours, and beside them only its own summaries, each
    ours by its first line (``# Batch summary``; a CSV header ``study,status,...``), and its staging folder. Anything
    else is a user's folder.
    """
    if "results.json" in names and names <= _LEGACY_STUDY and _legacy_hash(folder) is not None:
        return "study"
    studies = names - _LEGACY_BATCH
    if not studies or not all(_kind(folder / n) == "study" for n in studies):
        return None
    if not all(_is_summary_of_ours(folder / n) for n in names & set(_LEGACY_SUMMARY)):
        return None
    if PARTIAL_DIR in names and not _is_real_dir(folder / PARTIAL_DIR):
        return None
    return "batch"


def _is_real_dir(path: Path) -> bool:
    try:
        return stat.S_ISDIR(os.lstat(path).st_mode)
    except OSError:
        return False


def _read_regular(path: Path, limit: int | None = None) -> bytes | None:
    """The bytes of a regular file (at most ``limit``), never through a link; None for anything else."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                return None
            return fh.read() if limit is None else fh.read(limit)
    except OSError:
        return None


def _is_summary_of_ours(path: Path) -> bool:
    """Whether ``path`` is a summary a batch of an earlier version wrote (judged by its first line)."""
    head = _read_regular(path, 4096)
    if head is None:
        return False
    try:
        line = head.decode("utf-8").split("\n", 1)[0].rstrip("\r")
    except UnicodeDecodeError:
        return False
    return _LEGACY_SUMMARY[path.name](line)


def _legacy_hash(folder: Path) -> str | None:
    data = _read_regular(folder / "results.json")
    try:
        doc = json.loads((data or b"").decode("utf-8"))
        h = doc["study"]["content_hash"]
    except (ValueError, KeyError, TypeError):
        return None
    return h if isinstance(h, str) else None


def _legacy_files(folder: Path) -> set[str]:
    """The files a study folder of an earlier version may hold: its four files and the figures its results.json
    lists (``"figures": ["figures/<stem>.png", ...]``)."""
    listed = {"results.json", "report.md", "indices.csv", "run.json"}
    data = _read_regular(folder / "results.json")
    try:
        figures = json.loads((data or b"").decode("utf-8")).get("figures") or []
    except (ValueError, AttributeError):
        figures = []
    for f in figures if isinstance(figures, list) else []:
        if isinstance(f, str) and f.startswith("figures/") and ".." not in Path(f).parts:
            listed.add(Path(f).as_posix())
    return listed


def _kind(folder: Path) -> str | None:
    """``empty``, ``study`` or ``batch`` for a folder this project may write into, else None (a user's folder)."""
    try:
        if not stat.S_ISDIR(os.lstat(folder).st_mode):
            return None
        names = set(os.listdir(folder))
    except OSError:
        return None
    if not names:
        return "empty"
    doc = _marker(folder)
    if doc is not None:
        return str(doc.get("kind"))
    return _legacy_kind(folder, names)


def _walk(folder: Path) -> list[tuple[str, int]]:
    """Every entry below ``folder``, sorted: (path relative to it, its ``lstat`` mode); links are not followed and
    an unreadable folder raises :class:`OSError` (nothing may hide in it)."""
    found = []
    todo = [""]
    while todo:
        rel = todo.pop()
        with os.scandir(folder / rel) as entries:
            for e in entries:
                path = f"{rel}/{e.name}" if rel else e.name
                mode = e.stat(follow_symlinks=False).st_mode
                found.append((path, mode))
                if stat.S_ISDIR(mode):
                    todo.append(path)
    return sorted(found)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _unreplaceable(folder: Path) -> list[tuple[str, str]]:
    """What replacing the study folder ``folder`` (of ours) would lose: ``(path, "foreign")`` for each entry
    actdesign did not write (a file, folder or link its marker does not list), ``(path, "changed")`` for each file
    of ours whose content differs from the sha256 its marker recorded (or that is no longer a file), in the order
    of a walk; ``[(".", "unreadable")]`` when the folder cannot be read whole; ``[]`` when replacing it loses
    nothing.

    A marker without hashes (an earlier version's) is trusted for content; a folder of an earlier version without a
    marker may hold its four files and the figures its results.json lists."""
    doc = _marker(folder)
    hashes: object = None
    if doc is None:
        listed = _legacy_files(folder)
    else:
        files = doc.get("files")
        listed = {f for f in files if isinstance(f, str)} if isinstance(files, list) else set()
        listed.add(MARKER)
        hashes = doc.get("sha256")
    parents = {p.as_posix() for f in listed for p in Path(f).parents if p != Path(".")}
    try:
        entries = _walk(folder)
    except OSError:
        return [(".", "unreadable")]
    found: list[tuple[str, str]] = []
    for rel, mode in entries:
        if stat.S_ISDIR(mode):
            if rel not in parents:
                found.append((rel, "foreign"))
        elif rel not in listed:
            found.append((rel, "foreign"))
        elif not stat.S_ISREG(mode):
            found.append((rel, "changed"))
        elif hashes is not None and rel != MARKER:
            data = _read_regular(folder / rel)
            recorded = hashes.get(rel) if isinstance(hashes, dict) else None
            if data is None or recorded != _sha256(data):
                found.append((rel, "changed"))
    # a folder of a user's is named only when it is empty; else the things in it (the photos, not their folder)
    return [f for f in found if not any(g[0].startswith(f[0] + "/") for g in found)]


#: The files a batch folder's marker records the sha256 of (written at the end of each batch).
SUMMARY_FILES = ("summary.csv", "summary.md")


def edited_summaries(folder: Path) -> list[str]:
    """The summaries of a batch folder of ours whose content differs from the sha256 its marker recorded (a user
    edited them; a batch would overwrite them), or that are no longer regular files. A marker without their hashes
    (an earlier version's, or a batch interrupted before its first summary) is trusted."""
    doc = _marker(folder)
    hashes = doc.get("sha256") if doc is not None else None
    if not isinstance(hashes, dict):
        return []
    out = []
    for name in SUMMARY_FILES:
        if name in hashes and os.path.lexists(folder / name):
            data = _read_regular(folder / name)
            if data is None or _sha256(data) != hashes[name]:
                out.append(name)
    return out


def write_summaries(folder: Path, summaries: dict[str, bytes]) -> None:
    """Write a batch folder's summaries and then its marker with their sha256, the signals held between (an
    interrupt there left new summaries beside old hashes, which the next batch took for a user's edit)."""
    with _signals_held():
        for name, data in summaries.items():
            write_file_atomic(folder / name, data)
        mark_folder(folder, "batch", summaries)


def kept_summaries(folder: Path) -> dict[str, bytes]:
    """The summaries of a batch folder as they are (checked unedited by :func:`check_out_dir`), so that re-marking
    the folder at the start of a batch keeps their hashes."""
    kept = {}
    for name in SUMMARY_FILES:
        data = _read_regular(folder / name)
        if data is not None:
            kept[name] = data
    return kept


#: Entries one message names at most (then "and N more").
MAX_NAMED_ENTRIES = 6


def _listed(names: list[str]) -> str:
    """``a, b and c``, or the first :data:`MAX_NAMED_ENTRIES` ``and N more``."""
    shown = names[:MAX_NAMED_ENTRIES]
    rest = len(names) - len(shown)
    if rest:
        return f"{', '.join(shown)} and {rest} more"
    return shown[0] if len(shown) == 1 else f"{', '.join(shown[:-1])} and {shown[-1]}"


def _unreplaceable_text(folder: Path, found: list[tuple[str, str]]) -> str:
    """What :func:`_unreplaceable` found, every entry named (edited files of ours, then the user's), in one line."""
    if found[0][1] == "unreadable":
        return f"{folder} cannot be read whole, so actdesign cannot tell that replacing it loses nothing"
    changed = [rel for rel, why in found if why == "changed"]
    foreign = [short_repr(rel) for rel, why in found if why == "foreign"]
    parts = []
    if changed:
        parts.append(f"{_listed([str(folder / rel) for rel in changed])} changed since actdesign wrote "
                     f"{'them' if len(changed) > 1 else 'it'}")
    if foreign:
        parts.append(f"{folder} holds {_listed(foreign)}, which actdesign did not write")
    them = "them" if len(found) > 1 else "it"
    return "; ".join(parts) + (f"; move {them} away to keep {them}, or choose another output folder (actdesign "
                               "replaces only its own unchanged results)")


def _check_path(out: Path, key: str) -> None:
    text = os.fspath(out)
    if "\x00" in text:
        raise StudyError(key, "the path holds a NUL character; expected a folder path")
    if len(os.fsencode(os.path.abspath(text))) > _PATH_MAX - 64:
        raise StudyError(key, f"the path is {len(text)} characters long; expected at most {_PATH_MAX - 64}")
    for part in out.parts:
        if len(os.fsencode(part)) > _NAME_MAX:
            raise StudyError(key, f"the name {short_repr(part)} is {len(os.fsencode(part))} bytes long; expected at "
                                  f"most {_NAME_MAX}")


def _refuse_foreign(out: Path, key: str, kind: str) -> None:
    found = _kind(out)
    if found in ("empty", kind):
        if kind == "study" and found == "study":
            lost = _unreplaceable(out)
            if lost:
                raise StudyError(key, _unreplaceable_text(out, lost))
        return
    if found in ("study", "batch"):
        raise StudyError(key, f"{out} holds the results of a {found}, not of a {kind}; choose another output folder")
    raise StudyError(key, f"{out} is a folder actdesign did not write (it is not empty and has no {MARKER}); "
                          "expected a new path, an empty folder, or an earlier result of actdesign")


def check_out_dir(out: Path, key: str = "--out", *, kind: str = "batch") -> Path:
    """Refuse an output path that this project may not write (before any work is done); returns it absolute.

    ``kind`` is ``study`` (``out`` becomes the study's folder, replaced as a whole) or ``batch`` (``out`` holds one
    folder per study and the summaries). The path must be new, an empty folder, or a folder of ours of that kind;
    its nearest existing ancestor must be a folder in which we can create it (probed by creating it now; a study
    folder is then removed again). Too long names, paths under ``/proc`` and read-only places are refused here.
    """
    out = Path(os.path.abspath(out))
    out = Path(os.path.realpath(out.parent)) / out.name  # a link the user made above it (results -> /scratch/...)
    _check_path(out, key)
    if kind == "study":
        cwd = Path(os.path.abspath(os.getcwd()))
        if out == cwd or out in cwd.parents:
            raise StudyError(key, f"{out} is the current folder or holds it; expected a folder for this study's "
                                  "results, e.g. results/NAME")
    if os.path.lexists(out):
        if os.path.islink(out):  # a link above it is followed (resolved above); the output folder itself is not
            raise StudyError(key, f"{out} is a symbolic link; expected a folder (actdesign does not write through "
                                  f"or replace links): give its target, {os.path.realpath(out)}")
        if not out.is_dir():
            raise StudyError(key, f"{out} exists and is not a folder; expected a folder for the outputs")
        _refuse_foreign(out, key, kind)
        if kind == "batch":
            _check_staging_root(out, key)
            edited = edited_summaries(out)
            if edited:
                them = "them" if len(edited) > 1 else "it"
                raise StudyError(key, f"{_listed([str(out / e) for e in edited])} "
                                      f"{'were' if len(edited) > 1 else 'was'} changed since actdesign wrote {them}, "
                                      f"and a batch would overwrite {them}; move {them} away (or give another --out) "
                                      f"to keep {them}")
        # a batch, or a user's empty folder, is written into; a study folder of ours is replaced from its parent
        _probe(out if kind == "batch" or _kind(out) == "empty" else out.parent, key)
        return out
    created = _make_dirs(out, key)
    if kind == "study":
        for d in reversed(created):  # created only as a probe: the study folder is renamed into place later
            with contextlib.suppress(OSError):
                d.rmdir()
    return out


def check_study_dirs(out: Path, names, key: str = "--out") -> None:
    """Refuse a batch whose ``out/<study>`` folders include one this project may not replace: every such folder is
    named at once, each in one line (a user who edited three files learnt of them one run at a time)."""
    problems = []
    for name in names:
        dest = out / name
        if os.path.lexists(dest):
            if os.path.islink(dest) or not dest.is_dir():
                problems.append((key, f"{dest} is not a folder of actdesign's (a link or a file); move it or choose "
                                      "another output folder"))
                continue
            try:
                _refuse_foreign(dest, key, "study")
            except StudyError as e:
                problems.append((key, e.message))
    if problems:
        raise StudyError.of(problems)


def _make_dirs(out: Path, key: str) -> list[Path]:
    """Create ``out`` and its missing parents; the folders created, outermost first."""
    missing = []
    p = out
    while not os.path.lexists(p):
        missing.append(p)
        p = p.parent
    if not p.is_dir():
        raise StudyError(key, f"{p} is not a folder; cannot create {out}")
    created = []
    try:
        for d in reversed(missing):
            os.mkdir(d)
            created.append(d)
    except OSError as e:
        for d in reversed(created):
            with contextlib.suppress(OSError):
                d.rmdir()
        raise StudyError(key, f"cannot create {out}: {e.strerror or e}") from None
    return created


def _probe(folder: Path, key: str) -> None:
    """Create and remove a folder in ``folder``: the surest test that we can write there (root ignores modes)."""
    probe = folder / f"{_STAGING_PREFIX}probe-{uuid.uuid4().hex[:12]}"
    try:
        os.mkdir(probe)
        os.rmdir(probe)
    except OSError as e:
        raise StudyError(key, f"cannot write in {folder}: {e.strerror or e}") from None


def _check_staging_root(out: Path, key: str) -> None:
    p = out / PARTIAL_DIR
    if os.path.lexists(p) and (os.path.islink(p) or not p.is_dir()):
        raise StudyError(key, f"{p} is not actdesign's staging folder (a link or a file); remove it and rerun")


def mark_folder(folder: Path, kind: str, files=(), content_hash: str | None = None) -> None:
    """Write ``folder``'s marker: the folder is actdesign's, of ``kind``, holding ``files`` (relative paths; given
    as ``{path: bytes}``, the sha256 of each is recorded too, so that a later change to one is seen)."""
    hashes = {rel: _sha256(data) for rel, data in sorted(files.items())} if isinstance(files, dict) else {}
    doc = {"written_by": "actdesign", "kind": kind, "files": sorted(files), "content_hash": content_hash,
           "sha256": hashes}
    write_file_atomic(folder / MARKER, (json.dumps(doc, indent=1) + "\n").encode())


# ----------------------------------------------------------------------------------------------------------------
# staging
# ----------------------------------------------------------------------------------------------------------------
class Staging:
    """A writer's own staging folder under ``parent`` (a context manager; removed on exit, whatever happens).

    The folder is created under a temporary name, locked (``flock`` on its ``.lock``) and then renamed to its final
    name, so a folder with a final name and a free lock always belongs to a writer that is gone: :meth:`sweep`
    removes those. ``parent`` is created if missing but never followed through a link.
    """

    def __init__(self, parent: Path, prefix: str = ""):
        self.parent, self.prefix = Path(parent), prefix
        self.path: Path | None = None
        self._fd: int | None = None

    def __enter__(self) -> "Staging":
        if self.prefix:
            os.makedirs(self.parent, exist_ok=True)
        elif not os.path.lexists(self.parent):
            os.mkdir(self.parent)
        if os.path.islink(self.parent) or not self.parent.is_dir():
            raise StudyError("--out", f"{self.parent} is not a folder actdesign can stage in (a link or a file)")
        self.sweep(self.parent, self.prefix)
        tag = uuid.uuid4().hex[:12]
        tmp = self.parent / f"{self.prefix}{tag}.new"
        os.mkdir(tmp)
        self._fd = os.open(tmp / _LOCK, os.O_CREAT | os.O_EXCL | os.O_WRONLY | os.O_NOFOLLOW, 0o600)
        os.write(self._fd, _LOCK_TOKEN)  # what the sweep recognises a staging folder of ours by
        fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        self.path = self.parent / f"{self.prefix}{tag}"
        os.rename(tmp, self.path)
        return self

    def folder(self, name: str) -> Path:
        """A fresh folder inside the staging folder."""
        assert self.path is not None
        p = self.path / f"{name[:64]}.{uuid.uuid4().hex[:8]}"
        os.mkdir(p)
        return p

    def __exit__(self, *exc) -> None:
        try:
            if self.path is not None:
                self._remove()
        finally:  # the lock is freed even when a signal cuts the removal short: the next sweep takes the rest
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None
        if self.prefix == "":  # OUT/.partial: remove it when no other writer uses it
            with contextlib.suppress(OSError):
                self.parent.rmdir()

    def _remove(self) -> None:
        """Remove the staging folder, its lock last: a signal during the removal (an old result moved aside can be
        large) leaves a folder the next writer's :meth:`sweep` recognises by its lock and removes; removing the lock
        first left one that no sweep would touch."""
        assert self.path is not None
        with contextlib.suppress(OSError):
            for name in os.listdir(self.path):
                if name != _LOCK:
                    shutil.rmtree(self.path / name, ignore_errors=True)
            os.unlink(self.path / _LOCK)
            os.rmdir(self.path)

    @staticmethod
    def sweep(parent: Path, prefix: str = "") -> None:
        """Remove staging folders of writers that are gone (a free lock), and temporary ones older than an hour."""
        try:
            names = os.listdir(parent)
        except OSError:
            return
        for name in names:
            if not re.fullmatch(re.escape(prefix) + r"[0-9a-f]{12}(\.new)?", name):  # the names __enter__ gives
                continue
            p = parent / name
            try:
                st = os.lstat(p)
            except OSError:
                continue
            if not stat.S_ISDIR(st.st_mode) or _read_regular(p / _LOCK, len(_LOCK_TOKEN)) != _LOCK_TOKEN \
                    or not _only_staged(p):
                continue
            if name.endswith(".new"):
                if time.time() - st.st_mtime > 3600:
                    shutil.rmtree(p, ignore_errors=True)
                continue
            with contextlib.suppress(OSError), _try_lock(p / _LOCK) as free:
                if free:
                    shutil.rmtree(p, ignore_errors=True)


@contextlib.contextmanager
def _try_lock(path: Path) -> Iterator[bool]:
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            if e.errno not in (errno.EAGAIN, errno.EACCES):
                raise
            yield False
            return
        yield True
    finally:
        os.close(fd)


@contextlib.contextmanager
def publish_lock(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` itself (no file is created) while results are renamed into it."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP for the few renames that swap a result into place (delivered right after),
    so an interrupt never falls between moving the old result aside and moving the new one in.

    Blocking them in this thread is not enough: the kernel hands a process-directed signal to any thread that does
    not block it (OpenBLAS starts two), and Python then runs the handler in the main thread, inside the swap. So in
    the main thread the handlers are also replaced by one that records the signal, and each recorded signal is
    raised again once the old handlers are back."""
    held = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    pending: list[int] = []
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in held:  # a handler installed from C (getsignal None) or an ignored signal keeps the mask alone
            if signal.getsignal(sig) not in (None, signal.SIG_IGN):
                previous[sig] = signal.signal(sig, lambda signum, _frame: pending.append(signum))
    old = signal.pthread_sigmask(signal.SIG_BLOCK, set(held))
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)  # one pending in this thread reaches the recorder now
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for signum in dict.fromkeys(pending):
            signal.raise_signal(signum)


# ----------------------------------------------------------------------------------------------------------------
# writing
# ----------------------------------------------------------------------------------------------------------------
def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _write_new(path: Path, data: bytes) -> None:
    """Write a new file (never an existing path, never through a link), flushed to disk."""
    if not path.parent.is_dir():
        os.makedirs(path.parent)
    fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY | os.O_NOFOLLOW, 0o644)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def write_file_atomic(path: Path, data: bytes) -> None:
    """Write one file through a new temporary name in the same folder and rename it into place (a link at ``path``
    is replaced, never written through)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name[:64]}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        _write_new(tmp, data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _only_staged(folder: Path) -> bool:
    """Whether a folder holds only what a staging folder does: its lock and the folders :meth:`Staging.folder` made
    (``NAME.<8 hex>``); a user's folder that happens to look like one is never removed."""
    try:
        with os.scandir(folder) as it:
            return all(e.name == _LOCK or (e.is_dir(follow_symlinks=False)
                                           and re.fullmatch(r".+\.[0-9a-f]{8}", e.name) is not None) for e in it)
    except OSError:
        return False


def write_study_dir(dest: Path, files: dict, run_meta: dict | None = None, *,
                    staging: Staging | None = None, published: list | None = None) -> Path:
    """Write ``files`` ({relative path: bytes}) as the folder ``dest``, atomically (see the module docstring).

    ``results.json`` is written last, then the marker. ``run_meta`` goes to ``run.json`` (time, host, versions:
    everything that differs between runs of the same study). ``staging`` is the writer's staging folder; without
    one, a staging folder beside ``dest`` is used for this write only. ``published`` (a list) gets ``dest`` the
    moment the new result is in place, before any signal held during the swap is delivered: a signal in the
    clean-up after it stopped only the clean-up.
    """
    dest = Path(os.path.abspath(dest))
    if staging is None:
        with Staging(dest.parent, _STAGING_PREFIX) as own:
            return write_study_dir(dest, files, run_meta, staging=own, published=published)
    receipt = published if published is not None else []
    files = dict(files)
    if run_meta is not None:
        files["run.json"] = (json.dumps(run_meta, indent=1, sort_keys=True, default=str) + "\n").encode()
    tmp = staging.folder(dest.name)
    for rel in sorted(files, key=lambda p: (p == "results.json", p)):
        rel_path = Path(rel)
        if rel_path.is_absolute() or ".." in rel_path.parts or rel == MARKER:
            raise ValueError(f"output path {rel!r} would leave the study folder")
        _write_new(tmp / rel_path, files[rel])
    content_hash = _hash_of(files.get("results.json"))
    mark_folder(tmp, "study", files, content_hash)
    for sub in {(tmp / Path(r)).parent for r in files}:
        _fsync_dir(sub)
    missing = [r for r in files if not (tmp / r).is_file() or (tmp / r).stat().st_size != len(files[r])]
    if missing:  # never publish an incomplete result
        raise OSError(f"staged study {dest.name} is incomplete: {missing[0]} is missing")
    with publish_lock(dest.parent), _signals_held():
        if os.path.lexists(dest) and not os.path.islink(dest) and _kind(dest) == "empty":
            _publish_into(tmp, dest)  # a user's empty folder keeps its inode, owner and mode
            receipt.append(dest)
            return dest
        if os.path.lexists(dest):
            ours = not os.path.islink(dest) and _kind(dest) == "study"
            lost = _unreplaceable(dest) if ours else None
            if not ours or lost:
                why = f" ({_unreplaceable_text(dest, lost)})" if lost else ""
                raise StudyError("--out", f"{dest} is no longer a folder actdesign may replace{why}; its new result "
                                          "was not written")
            if os.path.ismount(dest):  # a mount point cannot be renamed: its files of ours are replaced inside it
                _publish_into(tmp, dest, clear=True)
                receipt.append(dest)
                return dest
            st = os.lstat(dest)
            os.chmod(tmp, stat.S_IMODE(st.st_mode))  # the folder the user sees keeps its mode and, where the
            with contextlib.suppress(OSError):  # process may give them, its owner and group
                os.chown(tmp, st.st_uid, st.st_gid)
            os.replace(dest, staging.folder(dest.name + ".old"))
        os.replace(tmp, dest)
        receipt.append(dest)
        _fsync_dir(dest.parent)
    return dest


def _publish_into(tmp: Path, dest: Path, *, clear: bool = False) -> None:
    """Move the staged entries of ``tmp`` into the folder ``dest``, the marker last (a folder without it is never
    taken for a complete result), and remove ``tmp``: an empty folder the user made (its mode, owner, a mount point)
    is written into, not replaced; with ``clear``, the files of ours in ``dest`` (a mount point holding an earlier
    result) are removed first.

    The staged folder first becomes a hidden folder inside ``dest`` (renamed, or on another file system, a mount
    point, copied whole: a full disk fails there, removing that copy and touching nothing else; it once failed
    part-way, after the earlier result had been removed); its entries are then renamed into place, which needs no
    room."""
    inner = dest / f".{tmp.name[:64]}.incoming"
    try:
        os.replace(tmp, inner)  # one rename where both are on one file system
    except OSError as e:
        if e.errno != errno.EXDEV:
            raise
        try:
            _copy_in(tmp, inner)
        except OSError as full:
            shutil.rmtree(inner, ignore_errors=True)  # the copy is ours, made just now
            if not (clear and full.errno in (errno.ENOSPC, errno.EDQUOT) and _fits_alone(tmp, dest)):
                raise
            # room for the new result alone, not beside the earlier one: the earlier one gives way (said if the
            # copy then fails all the same)
            _clear_ours(dest)
            clear = False
            try:
                _copy_in(tmp, inner)
            except OSError as again:
                shutil.rmtree(inner, ignore_errors=True)
                again.earlier_removed = True  # type: ignore[attr-defined]
                raise
        except BaseException:
            shutil.rmtree(inner, ignore_errors=True)
            raise
    if clear:
        _clear_ours(dest, keep=inner.name)
    for name in sorted(os.listdir(inner), key=lambda n: (n == MARKER, n)):
        os.replace(inner / name, dest / name)
    _fsync_dir(dest)
    os.rmdir(inner)


def _fits_alone(staged: Path, dest: Path) -> bool:
    """Whether the staged result fits in ``dest``'s file system once the files of ours there are removed: its files
    and folders, each rounded up to whole blocks of that file system, within the free space plus the blocks those
    files of ours take."""
    try:
        st = os.statvfs(dest)
        block = st.f_frsize or 4096
        need = sum(-(-os.lstat(staged / rel).st_size // block) * block if stat.S_ISREG(mode) else block
                   for rel, mode in _walk(staged))
        have = sum(os.lstat(dest / rel).st_blocks * 512 for rel, _ in _walk(dest))
    except OSError:
        return False
    return need <= st.f_bavail * block + have


def _clear_ours(folder: Path, keep: str | None = None) -> None:
    """Remove the files of a study folder of ours (:func:`_unreplaceable` found nothing else in it), the marker
    first (a half-cleared folder is never taken for a complete result), then the folders they leave empty; the
    entry ``keep`` (the new result's copy, :func:`_publish_into`) and what it holds stay."""
    entries = [e for e in _walk(folder) if keep is None or (e[0] != keep and not e[0].startswith(keep + "/"))]
    for rel, mode in sorted(entries, key=lambda e: (e[0] != MARKER, -e[0].count("/"), e[0])):
        path = folder / rel
        if stat.S_ISDIR(mode):
            os.rmdir(path)
        else:
            os.unlink(path)


def _copy_in(src: Path, dst: Path) -> None:
    """Copy the staged ``src`` (a file or a folder of files) to the new path ``dst`` of another file system, each
    file through a temporary name renamed into place; ``src`` is removed only once all of it is copied (a copy
    that fails part-way leaves it whole, to be copied again)."""
    def copy(a: Path, b: Path) -> None:
        if a.is_dir():
            os.mkdir(b)
            for child in sorted(os.listdir(a)):
                copy(a / child, b / child)
            return
        write_file_atomic(b, a.read_bytes())

    copy(src, dst)
    if src.is_dir():
        shutil.rmtree(src)
    else:
        os.unlink(src)


def _hash_of(results: bytes | None) -> str | None:
    if results is None:
        return None
    try:
        h = json.loads(results.decode("utf-8"))["study"]["content_hash"]
    except (ValueError, KeyError, TypeError):
        return None
    return h if isinstance(h, str) else None


def current_hash(dest: Path) -> str | None:
    """The content hash of the complete result in ``dest``: its marker's, when every file the marker lists is
    there (a folder of an earlier version, without a marker, is never current: it is rerun)."""
    doc = _marker(Path(dest))
    if doc is None or doc.get("kind") != "study" or not isinstance(doc.get("content_hash"), str):
        return None
    if not all(os.path.isfile(Path(dest) / f) and not os.path.islink(Path(dest) / f) for f in doc.get("files", ())):
        return None
    return doc["content_hash"]


existing_hash = current_hash  # the name of earlier versions
