"""Typed errors of the data layer.

Every message names the file, the line (where there is one) and the problem,
so that a user can open the file at the right place without a debugger.
"""

from __future__ import annotations

from pathlib import Path


class DataError(Exception):
    """Base class: a problem with an input file or a dataset description."""

    def __init__(self, path: str | Path | None, problem: str, line: int | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        self.problem = problem
        super().__init__(self._render())

    def _render(self) -> str:
        where = self.path or "<input>"
        if self.line is not None:
            where = f"{where}:{self.line}"
        return f"{where}: {self.problem}"


class FormatError(DataError):
    """A line or record that does not follow its format (malformed, truncated,
    wrong beam count, invalid value, time going backwards, ...)."""


class MissingFileError(DataError):
    """A file a dataset needs is not in the data root."""


class ChecksumError(DataError):
    """A file's sha256 differs from the one its dataset.yaml records."""


class ConfigError(DataError):
    """A dataset.yaml or configuration value that is missing or invalid; the
    problem text names the key."""
