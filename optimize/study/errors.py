"""Errors of studies: a study file that is not valid (exit code 2; every message is one line that names the key at
fault and what was expected), and a study that fails while running (exit code 1)."""

from __future__ import annotations

from manipulability.errors import DesignError, ValueDomainError

__all__ = ["StudyError", "RunFailure"]


class StudyError(ValueDomainError):
    """A study file is not valid: unreadable, not YAML, or a key with a wrong value.

    ``key`` is the key path (``actuators[2].limit``), or ``""`` when the file as a whole is at fault; ``source`` is the
    file (or ``"<study>"``). ``str(error)`` is one line: ``source: key: message``.
    """

    def __init__(self, key: str, message: str, source: str | None = None):
        self.key = key
        self.message = " ".join(str(message).split())  # one line, always
        self.source = source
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
