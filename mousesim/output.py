"""Writing the files a user names: whole or not at all, with the mode they expect.

- A new file gets the mode the user's umask gives (``0666 & ~umask``); an
  existing one keeps its mode.
- A symbolic link is written through: its target gets the new content, the link
  stays.
- A regular file is replaced in one rename from a temporary file beside it, so
  a failure or a kill leaves the old content (or no file), never half of one.
- A target that is not a regular file (``/dev/null``, ``/dev/stdout``, a FIFO) is
  written to directly: it cannot be replaced, and a rename would destroy it.

:func:`check` refuses, before any work, every output that could not be written:
an empty name, a folder, a missing or read-only folder, a file that is also one
of the inputs, two outputs on one file.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from .errors import InputError

NEW_FILE_MODE = 0o666
"""Mode of a new file before the umask, as ``open()`` creates one."""


def umask() -> int:
    """The process's umask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _target(path: str | os.PathLike) -> Path:
    """The file a write to ``path`` lands in: symbolic links followed."""
    return Path(os.path.realpath(path))


def _is_stream(target: Path) -> bool:
    """True for an existing target that is not a regular file (a device, a FIFO)."""
    try:
        mode = target.stat().st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return _target(a) == _target(b)


def check(outputs: dict[str, str | os.PathLike | None],
          inputs: tuple[str | os.PathLike | None, ...] = ()) -> None:
    """Raise :class:`InputError` for the first output that cannot be written.

    ``outputs`` maps each option's name (for the message) to its path or None.
    """
    named = [(option, path) for option, path in outputs.items() if path is not None]
    for index, (option, path) in enumerate(named):
        if str(path) == "":
            raise InputError(None, None, f"{option}: an empty file name")
        target = _target(path)
        if target.is_dir():
            raise InputError(path, None, "cannot write here: it is a folder")
        for source in inputs:
            if source is not None and Path(source).exists() and _same_file(Path(source), target):
                raise InputError(path, None, f"{option} would overwrite an input of this run")
        for other_option, other in named[:index]:
            if _same_file(Path(other), target):
                raise InputError(path, None, f"{option} and {other_option} name the same file")
        if _is_stream(target):
            if not os.access(target, os.W_OK):
                raise InputError(path, None, "cannot write here: not writable")
            continue
        folder = target.parent
        if not folder.is_dir():
            raise InputError(path, None, f"cannot write here: no folder {folder}")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise InputError(path, None, f"cannot write here: {folder} is not writable")
        if target.exists() and not os.access(target, os.W_OK):
            raise InputError(path, None, "cannot write here: the file is read-only")


class Staged:
    """A file written under a temporary name beside its target, then put in place.

    ``temp`` is where to write; :meth:`commit` renames it onto the target with the
    mode the target should have; :meth:`discard` removes it. A target that is a
    stream is written directly (``temp`` is the target and both are no-ops).
    """

    def __init__(self, path: str | os.PathLike):
        self.path = path
        self.target = _target(path)
        self.stream = _is_stream(self.target)
        if self.stream:
            self.temp = self.target
            return
        try:
            fd, temp = tempfile.mkstemp(dir=self.target.parent,
                                        prefix=f".{self.target.name}.", suffix=".tmp")
        except OSError as error:
            raise InputError(path, None, f"cannot write here: {error.strerror}") from None
        os.close(fd)
        self.temp = Path(temp)

    def commit(self) -> None:
        if self.stream:
            return
        try:
            mode = stat.S_IMODE(self.target.stat().st_mode)
        except FileNotFoundError:
            mode = NEW_FILE_MODE & ~umask()
        try:
            os.chmod(self.temp, mode)
            os.replace(self.temp, self.target)
        except OSError as error:
            self.discard()
            raise InputError(self.path, None, f"cannot write here: {error.strerror}") from None

    def discard(self) -> None:
        if not self.stream:
            self.temp.unlink(missing_ok=True)


def write(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to the file ``path`` names, whole or not at all."""
    staged = Staged(path)
    try:
        with open(staged.temp, "wb") as f:
            f.write(data)
    except OSError as error:
        staged.discard()
        raise InputError(path, None, f"cannot write here: {error.strerror}") from None
    except BaseException:
        staged.discard()
        raise
    staged.commit()
