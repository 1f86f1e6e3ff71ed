"""Errors of studies: a study file that is not valid (exit code 2; each of its problems is one line that names the
key at fault and what was expected, and every problem of the file is reported, not only the first), and a study that
fails while running (exit code 1)."""

from __future__ import annotations

import unicodedata
from typing import Iterable, Sequence

from manipulability.errors import DesignError, ValueDomainError

__all__ = ["StudyError", "RunFailure", "printable", "MAX_KEY_CHARS", "MAX_MESSAGE_CHARS", "MAX_ONE_LINE_CHARS",
           "MAX_LISTED"]

#: Longest key path an error line shows (a longer one, e.g. an unknown 300 kB key, is cut with "...").
MAX_KEY_CHARS = 120
#: Longest message an error line shows after its key.
MAX_MESSAGE_CHARS = 1000
#: Longest one-line text of an error with several problems (``str(error)``; :meth:`StudyError.lines` lists each).
MAX_ONE_LINE_CHARS = 4000
#: Most problems :meth:`StudyError.lines` lists one by one (then says how many more).
MAX_LISTED = 50
_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def printable(text: str, cap: int | None = None) -> str:
    r"""``text`` safe to print on a terminal: control and format characters (``\x1b`` of an escape sequence, a
    newline, U+202E) written as Python escapes (``\x1b``, ``\n``, ``\u202e``), and cut to ``cap`` characters with
    ``...``."""
    out = []
    for ch in str(text):
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn") and ch != " ":
            out.append(_ESCAPES.get(ch) or (f"\\x{ord(ch):02x}" if ord(ch) < 0x100 else
                                            f"\\u{ord(ch):04x}" if ord(ch) < 0x10000 else f"\\U{ord(ch):08x}"))
        else:
            out.append(ch)
    shown = "".join(out)
    return shown if cap is None or len(shown) <= cap else shown[: cap - 3] + "..."


class StudyError(ValueDomainError):
    """A study file is not valid: unreadable, not YAML, or keys with wrong values.

    ``key`` is the key path (``actuators[2].limit``) of the first problem, or ``""`` when the file as a whole is at
    fault, and ``message`` what is wrong there; ``more`` holds the further problems of the same file as ``(key,
    message)`` pairs (a file with three mistakes gives all three), and :attr:`problems` all of them. ``source`` is
    the file (or ``None``). ``str(error)`` is one line: ``source: key: message``, or ``source: N problems: key:
    message; key: message; ...`` for several, with control characters escaped (:func:`printable`), each key cut to
    :data:`MAX_KEY_CHARS` and each message to :data:`MAX_MESSAGE_CHARS` characters. :meth:`lines` is the form for a
    person: a one-line summary, then one line per problem.
    """

    def __init__(self, key: str, message: str, source: str | None = None, *,
                 more: Iterable[tuple[str, str]] = ()):
        # one line, always: whitespace runs collapse, control characters are escaped, echoed input is capped
        self.key, self.message = _clean(key, message)
        self.more = tuple(_clean(k, m) for k, m in more)
        self.source = None if source is None else printable(source, MAX_MESSAGE_CHARS)
        super().__init__(self._text())

    @classmethod
    def of(cls, problems: Sequence[tuple[str, str]], source: str | None = None) -> "StudyError":
        """One error holding every ``(key, message)`` of ``problems`` (at least one), duplicates dropped."""
        unique = list(dict.fromkeys((str(k), str(m)) for k, m in problems))
        if not unique:
            raise ValueError("StudyError.of needs at least one problem")
        return cls(*unique[0], source, more=unique[1:])

    @property
    def problems(self) -> tuple[tuple[str, str], ...]:
        """Every problem of the file, ``(key, message)``, the first being ``(key, message)``."""
        return ((self.key, self.message),) + self.more

    def _head(self) -> str:
        return f"{self.source}: " if self.source else ""

    def _text(self) -> str:
        if not self.more:
            return f"{self._head()}{_problem_text(self.key, self.message)}"
        listed = "; ".join(_problem_text(k, m) for k, m in self.problems)
        return f"{self._head()}{len(self.problems)} problems: {printable(listed, MAX_ONE_LINE_CHARS)}"

    def lines(self) -> list[str]:
        """The error for a person: one line for one problem; for several, a summary line (how many, and their
        keys) followed by one indented line per problem (at most :data:`MAX_LISTED`, then how many more)."""
        if not self.more:
            return [self._text()]
        keys = [k or "(the file)" for k, _ in self.problems]
        shown = ", ".join(keys[:5]) + (", ..." if len(keys) > 5 else "")
        out = [f"{self._head()}{len(self.problems)} problems: {shown}"]
        out += [f"  - {_problem_text(k, m)}" for k, m in self.problems[:MAX_LISTED]]
        if len(self.problems) > MAX_LISTED:
            out.append(f"  ... and {len(self.problems) - MAX_LISTED} more")
        return out

    def with_source(self, source: str) -> "StudyError":
        """The same error attributed to a file."""
        return StudyError(self.key, self.message, source, more=self.more)

    def __reduce__(self):  # picklable across worker processes
        return (_rebuild, (self.key, self.message, self.source, self.more))


def _rebuild(key: str, message: str, source: str | None, more: tuple) -> StudyError:
    return StudyError(key, message, source, more=more)


def _clean(key: str, message: str) -> tuple[str, str]:
    return printable(key, MAX_KEY_CHARS), printable(" ".join(str(message).split()), MAX_MESSAGE_CHARS)


def _problem_text(key: str, message: str) -> str:
    return f"{key}: {message}" if key else message


class RunFailure(DesignError, RuntimeError):
    """A study failed while running (a solver failed, a design could not be evaluated): exit code 1."""
