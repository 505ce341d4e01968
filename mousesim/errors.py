"""Errors that the command line reports as one line with exit status 2."""

from __future__ import annotations

import os


class InputError(ValueError):
    """Bad input from the user (a file, a config value, an option), with where it is.

    ``where`` is ``"line L, column C"``, ``"line L"`` or ``"byte B"`` (1-based)
    when the fault has a place in the file.
    """

    def __init__(self, path: str | os.PathLike | None, where: str | None, message: str):
        self.path = None if path is None else str(path)
        self.where = where
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = [p for p in (self.path, self.where) if p]
        return ": ".join([*parts, self.message])
