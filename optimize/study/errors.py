"""Errors of studies: a study file that is not valid (exit code 2; every message is one line that names the key at
fault and what was expected), and a study that fails while running (exit code 1)."""

from __future__ import annotations

import unicodedata

from manipulability.errors import DesignError, ValueDomainError

__all__ = ["StudyError", "RunFailure", "printable", "MAX_KEY_CHARS", "MAX_MESSAGE_CHARS"]

#: Longest key path an error line shows (a longer one, e.g. an unknown 300 kB key, is cut with "...").
MAX_KEY_CHARS = 120
#: Longest message an error line shows after its key.
MAX_MESSAGE_CHARS = 1000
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
    """A study file is not valid: unreadable, not YAML, or a key with a wrong value.

    ``key`` is the key path (``actuators[2].limit``), or ``""`` when the file as a whole is at fault; ``source`` is the
    file (or ``"<study>"``). ``str(error)`` is one line: ``source: key: message``, with control characters escaped
    (:func:`printable`), the key cut to :data:`MAX_KEY_CHARS` and the message to :data:`MAX_MESSAGE_CHARS`
    characters.
    """

    def __init__(self, key: str, message: str, source: str | None = None):
        # one line, always: whitespace runs collapse, control characters are escaped, echoed input is capped
        self.key = printable(key, MAX_KEY_CHARS)
        self.message = printable(" ".join(str(message).split()), MAX_MESSAGE_CHARS)
        self.source = None if source is None else printable(source, MAX_MESSAGE_CHARS)
        super().__init__(self._text())

    def _text(self) -> str:
        head = f"{self.source}: " if self.source else ""
        return f"{head}{self.key}: {self.message}" if self.key else f"{head}{self.message}"

    def with_source(self, source: str) -> "StudyError":
        """The same error attributed to a file."""
        return StudyError(self.key, self.message, source)

    def __reduce__(self):  # picklable across worker processes
        return (StudyError, (self.key, self.message, self.source))


class RunFailure(DesignError, RuntimeError):
    """A study failed while running (a solver failed, a design could not be evaluated): exit code 1."""
