"""Reading the project's numeric CSV files (trajectories, moment-arm tables): a header line, then one row of numbers
per line, ``#`` comments and blank lines skipped, every error one line naming the file and the line (internal)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

from .errors import ArgumentTypeError, ShapeError, ValueDomainError

__all__ = ["checked_path", "read_text", "read_rows"]


def checked_path(path, what: str) -> Path:
    """``path`` as a Path to an existing regular file, or a one-line error naming ``what`` it is."""
    if not isinstance(path, (str, os.PathLike)):
        raise ArgumentTypeError(f"path must be a file path (str or Path), got {type(path).__name__}")
    p = Path(path)
    if not p.is_file():
        raise ValueDomainError(f"{what} {p} does not exist or is not a regular file")
    return p


def read_text(p: Path, what: str, max_bytes: int) -> str:
    """The file's text: at most ``max_bytes`` bytes of UTF-8 (a byte-order mark allowed)."""
    with p.open("rb") as f:
        raw = f.read(max_bytes + 1)
    if len(raw) > max_bytes:
        raise ValueDomainError(f"{what} {p} is larger than the limit of {max_bytes} bytes")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueDomainError(f"{what} {p} is not UTF-8 text (byte {e.start})") from None


def read_rows(p: Path, text: str, *, what: str, expected: str, row_word: str,
              cell: Callable[[int, str, str], float], on_header: Callable[[int, list[str]], None] | None = None,
              max_rows: int | None = None) -> tuple[list[str], int, list[list[float]], list[int]]:
    """The header, its line number, the rows of numbers and each row's line number.

    Parameters
    ----------
    p, text : the file and its text.
    what : what the file is, for messages ("trajectory file").
    expected : the header the file should have, for the message when it has none.
    row_word : what a row is, plural ("samples", "postures").
    cell : ``cell(lineno, column, text) -> float``, the caller's parsing of one cell (its errors name the unit).
    on_header : ``on_header(lineno, cells)``, the caller's check of the header.
    max_rows : refuse more rows than this.
    """
    header: list[str] | None = None
    header_line = 0
    rows: list[list[float]] = []
    lines: list[int] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = [c.strip() for c in stripped.split(",")]
        if header is None:
            header, header_line = cells, lineno
            if on_header is not None:
                on_header(lineno, cells)
            continue
        if len(cells) != len(header):
            raise ShapeError(f"{p}, line {lineno}: expected {len(header)} cells (one per header column, line "
                             f"{header_line}), got {len(cells)}")
        if max_rows is not None and len(rows) >= max_rows:
            raise ValueDomainError(f"{p}, line {lineno}: more than the limit of {max_rows} {row_word}")
        rows.append([cell(lineno, header[c], text_) for c, text_ in enumerate(cells)])
        lines.append(lineno)
    if header is None:
        raise ShapeError(f"{what} {p} has no header line ({expected})")
    if not rows:
        raise ShapeError(f"{what} {p} has a header (line {header_line}) but no {row_word}")
    return header, header_line, rows, lines
