"""Writing a study's outputs so that no reader ever sees a partial result, and no user's file is ever lost.

Promises (docs/RELIABILITY.md lists the tests that check each):

* **Only our own folders are replaced.** Every folder the project writes carries a marker, ``.actdesign.json``, with
  its kind (``study`` or ``batch``) and, for a study, the list of its files. An output path must be new, empty, or a
  folder with our marker (or a results folder of an earlier version, recognised by its files); a study folder is
  replaced only when it holds nothing beyond the files its marker lists. Anything else is refused up front
  (:func:`check_out_dir`, :func:`check_study_dirs`), before any work is done.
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
import json
import os
import shutil
import signal
import stat
import time
import uuid
from pathlib import Path
from typing import Iterator

from manipulability._validate import short_repr

from .errors import StudyError

__all__ = ["PARTIAL_DIR", "MARKER", "Staging", "write_study_dir", "current_hash", "existing_hash",
           "write_file_atomic", "check_out_dir", "check_study_dirs", "mark_folder", "publish_lock"]

PARTIAL_DIR = ".partial"
MARKER = ".actdesign.json"
_STAGING_PREFIX = ".actdesign-"
_LOCK = ".lock"
#: the files of a study folder written before the marker existed (recognised as ours by these names alone)
_LEGACY_STUDY = frozenset({"results.json", "report.md", "indices.csv", "run.json", "figures"})
_LEGACY_BATCH = frozenset({"summary.csv", "summary.md", PARTIAL_DIR})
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
    """``study`` or ``batch`` for a results folder of an earlier version (no marker), recognised by its entries."""
    if "results.json" in names and names <= _LEGACY_STUDY and _legacy_hash(folder) is not None:
        return "study"
    if names and all(n in _LEGACY_BATCH or _kind(folder / n) == "study" for n in names):
        return "batch"
    return None


def _legacy_hash(folder: Path) -> str | None:
    try:
        doc = json.loads((folder / "results.json").read_bytes().decode("utf-8"))
        h = doc["study"]["content_hash"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return h if isinstance(h, str) else None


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


def _foreign_files(folder: Path) -> list[str]:
    """Files in a study folder of ours that its marker does not list (a user's additions)."""
    doc = _marker(folder)
    if doc is None:
        return sorted(n for n in os.listdir(folder) if n not in _LEGACY_STUDY)
    listed = set(doc.get("files", ())) | {MARKER}
    found = []
    for base, dirs, files in os.walk(folder):
        rel = Path(base).relative_to(folder)
        found += [(rel / f).as_posix() for f in files + [d for d in dirs if os.path.islink(os.path.join(base, d))]]
    return sorted(f for f in found if f not in listed)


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
            extra = _foreign_files(out)
            if extra:
                raise StudyError(key, f"{out} holds {short_repr(extra[0])}, which actdesign did not write; move it "
                                      "or choose another output folder (actdesign replaces only its own results)")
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
    _check_path(out, key)
    if kind == "study":
        cwd = Path(os.path.abspath(os.getcwd()))
        if out == cwd or out in cwd.parents:
            raise StudyError(key, f"{out} is the current folder or holds it; expected a folder for this study's "
                                  "results, e.g. results/NAME")
    if os.path.lexists(out):
        if os.path.islink(out) and kind == "study":
            raise StudyError(key, f"{out} is a symbolic link; expected a folder (actdesign does not replace links)")
        if not out.is_dir():
            raise StudyError(key, f"{out} exists and is not a folder; expected a folder for the outputs")
        _refuse_foreign(out, key, kind)
        if kind == "batch":
            _check_staging_root(out, key)
        _probe(out if kind == "batch" else out.parent, key)
        return out
    created = _make_dirs(out, key)
    if kind == "study":
        for d in reversed(created):  # created only as a probe: the study folder is renamed into place later
            with contextlib.suppress(OSError):
                d.rmdir()
    return out


def check_study_dirs(out: Path, names, key: str = "--out") -> None:
    """Refuse a batch whose ``out/<study>`` folders include one this project may not replace."""
    for name in names:
        dest = out / name
        if os.path.lexists(dest):
            if os.path.islink(dest) or not dest.is_dir():
                raise StudyError(key, f"{dest} is not a folder of actdesign's (a link or a file); move it or choose "
                                      "another output folder")
            _refuse_foreign(dest, key, "study")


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
    """Write ``folder``'s marker: the folder is actdesign's, of ``kind``, holding ``files``."""
    doc = {"written_by": "actdesign", "kind": kind, "files": sorted(files), "content_hash": content_hash}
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
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)
        if self._fd is not None:
            os.close(self._fd)
        if self.prefix == "":  # OUT/.partial: remove it when no other writer uses it
            with contextlib.suppress(OSError):
                self.parent.rmdir()

    @staticmethod
    def sweep(parent: Path, prefix: str = "") -> None:
        """Remove staging folders of writers that are gone (a free lock), and temporary ones older than an hour."""
        try:
            names = os.listdir(parent)
        except OSError:
            return
        for name in names:
            if not name.startswith(prefix) or (prefix and name.startswith(f"{prefix}probe-")):
                continue
            p = parent / name
            try:
                st = os.lstat(p)
            except OSError:
                continue
            if not stat.S_ISDIR(st.st_mode) or not os.path.lexists(p / _LOCK):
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
    """Hold SIGINT and SIGTERM for the few renames that swap a result into place (delivered right after), so an
    interrupt never falls between moving the old result aside and moving the new one in."""
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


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


def write_study_dir(dest: Path, files: dict, run_meta: dict | None = None, *,
                    staging: Staging | None = None) -> Path:
    """Write ``files`` ({relative path: bytes}) as the folder ``dest``, atomically (see the module docstring).

    ``results.json`` is written last, then the marker. ``run_meta`` goes to ``run.json`` (time, host, versions:
    everything that differs between runs of the same study). ``staging`` is the writer's staging folder; without
    one, a staging folder beside ``dest`` is used for this write only.
    """
    dest = Path(os.path.abspath(dest))
    if staging is None:
        with Staging(dest.parent, _STAGING_PREFIX) as own:
            return write_study_dir(dest, files, run_meta, staging=own)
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
        if os.path.lexists(dest):
            if os.path.islink(dest) or _kind(dest) not in ("study", "empty") or _foreign_files(dest):
                raise StudyError("--out", f"{dest} is no longer a folder actdesign may replace; its new result "
                                          "was not written")
            os.replace(dest, staging.folder(dest.name + ".old"))
        os.replace(tmp, dest)
        _fsync_dir(dest.parent)
    return dest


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
