"""The one exception type vinkit raises for bad input, and helpers that build its messages."""

from __future__ import annotations

from pathlib import Path


class VinkitError(Exception):
    """Bad input or an unsolvable request, with a message that says where and what was expected.

    ``source`` names the file (or argument) and ``line`` the 1-based line number when known; both
    are already part of ``str(error)``. The CLI prints the message and exits with status 2.
    """

    def __init__(self, message: str, source: str | Path | None = None, line: int | None = None):
        self.source = None if source is None else str(source)
        self.line = line
        where = ""
        if self.source is not None:
            where = self.source if line is None else f"{self.source}:{line}"
            where += ": "
        super().__init__(where + message)


class DegenerateProblemError(VinkitError):
    """The data cannot determine the requested quantities (e.g. constant-velocity motion)."""
