"""The one exception type every reader raises for bad input, and the warning of a repaired one."""

from __future__ import annotations

import os


class MocapFormatError(ValueError):
    """A motion, annotation or model file is malformed.

    ``path`` and ``line`` (1-based, or None when no line applies) locate the problem; ``str()`` gives
    ``<file>:<line>: <what>``, the form the CLI prints.
    """

    def __init__(self, path: str | os.PathLike, line: int | None, what: str):
        self.path = os.fspath(path)
        self.line = line
        self.what = what
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(f"{where}: {what}")


class RepairWarning(UserWarning):
    """A motion file bent its format and was read anyway; the message says where and how."""
