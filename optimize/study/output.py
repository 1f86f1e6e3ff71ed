"""Writing a study's outputs so that no reader ever sees a partial result.

A study's files are written into a fresh temporary folder next to the destination (``.partial/`` inside the
output root), flushed to disk, and the folder is renamed into place with :func:`os.replace`. If the destination
already exists (an older result), it is first renamed aside, then removed once the new folder is in place; a crash
at any point leaves either the old complete folder, the new complete folder, or no folder, never a half-written one.
Leftovers of crashed runs live only in ``.partial/`` and are removed by the next run.

``results.json`` carries the study's content hash; :func:`existing_hash` reads it back so that a rerun skips
studies whose results are current.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path

from .errors import StudyError

__all__ = ["PARTIAL_DIR", "write_study_dir", "existing_hash", "write_file_atomic", "check_out_dir",
           "clean_partial"]

PARTIAL_DIR = ".partial"


def check_out_dir(out: Path, key: str = "--out") -> None:
    """Refuse an output path that exists and is not a folder (before anything is written)."""
    if out.exists() and not out.is_dir():
        raise StudyError(key, f"{out} exists and is not a folder; expected a folder for the outputs")
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise StudyError(key, f"{parent} is not a folder; cannot create {out}")
    if not os.access(parent, os.W_OK):
        raise StudyError(key, f"{parent} is not writable")


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def write_file_atomic(path: Path, data: bytes) -> None:
    """Write one file through a temporary name in the same folder and rename it into place."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    _write_bytes(tmp, data)
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def write_study_dir(dest: Path, files: dict, run_meta: dict | None = None, *, root: Path | None = None) -> Path:
    """Write ``files`` ({relative path: bytes}) as the folder ``dest``, atomically (see the module docstring).

    ``results.json`` is written last inside the temporary folder. ``run_meta`` goes to ``run.json`` (time, host,
    versions: everything that differs between runs of the same study).
    """
    dest = Path(dest)
    root = Path(root) if root is not None else dest.parent
    partial = root / PARTIAL_DIR
    partial.mkdir(parents=True, exist_ok=True)
    tmp = partial / f"{dest.name}.{uuid.uuid4().hex[:12]}"
    tmp.mkdir()
    try:
        names = sorted(files, key=lambda p: (p == "results.json", p))
        for rel in names:
            rel_path = Path(rel)
            if rel_path.is_absolute() or ".." in rel_path.parts:
                raise ValueError(f"output path {rel!r} would leave the study folder")
            _write_bytes(tmp / rel_path, files[rel])
        if run_meta is not None:
            _write_bytes(tmp / "run.json", (json.dumps(run_meta, indent=1, sort_keys=True, default=str) + "\n")
                         .encode())
        for sub in {p.parent for p in (tmp / Path(r) for r in files)}:
            _fsync_dir(sub)
        _fsync_dir(tmp)
        old = None
        if dest.exists():
            old = partial / f"{dest.name}.old.{uuid.uuid4().hex[:12]}"
            os.replace(dest, old)
        os.replace(tmp, dest)
        _fsync_dir(dest.parent)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    try:
        partial.rmdir()  # only if empty
    except OSError:
        pass
    return dest


def clean_partial(root: Path) -> None:
    """Remove leftovers of crashed runs in ``root/.partial``."""
    partial = Path(root) / PARTIAL_DIR
    if partial.is_dir():
        shutil.rmtree(partial, ignore_errors=True)


def existing_hash(dest: Path) -> str | None:
    """The content hash stored in ``dest/results.json``, or None if there is no complete result."""
    p = Path(dest) / "results.json"
    try:
        with open(p, "rb") as fh:
            doc = json.loads(fh.read().decode("utf-8"))
        return doc["study"]["content_hash"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
