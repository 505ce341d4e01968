"""Ctrl-C, SIGTERM and SIGHUP stop a command the same clean way.

Each raises :class:`Interrupted` (a ``KeyboardInterrupt``, so every ``except
KeyboardInterrupt`` that writes a partial report handles all three) in the main
thread. The exit status is 128 plus the signal's number: 130 for SIGINT, 143 for
SIGTERM, 129 for SIGHUP.

- While a command sets up (imports, building the world) the signal is held and
  delivered by :func:`go_live`, where the run has started and can report it: so
  an early Ctrl-C still writes the report and the recording.
- Once one signal has been delivered, later ones are ignored: the report and the
  recording are being written and must not be cut short.
- A process forked from the command (a batch's pool worker) that gets one before it
  has set its own handlers just exits, quietly, with the same status.
"""

from __future__ import annotations

import contextlib
import os
import signal

STOP_SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None))
                     if s is not None)
SIGNAL_EXIT_BASE = 128
"""A process stopped by signal N exits with 128 + N, as the shell reports it."""


class Interrupted(KeyboardInterrupt):
    """A stop signal arrived; ``signum`` says which."""

    def __init__(self, signum: int = signal.SIGINT, *args):
        super().__init__(*args)
        self.signum = signum


def exit_status(stop: BaseException) -> int:
    """The exit status for a command stopped by ``stop``."""
    return SIGNAL_EXIT_BASE + getattr(stop, "signum", signal.SIGINT)


class _State:
    live = False
    pending: int | None = None
    delivered: int | None = None
    pid: int | None = None
    """The process that installed the handlers."""


def _handle(signum, frame) -> None:
    if os.getpid() != _State.pid:  # a child forked before it set its own handlers
        raise SystemExit(SIGNAL_EXIT_BASE + signum)
    if _State.delivered is not None:
        return  # already stopping: let the report be written
    if not _State.live:
        _State.pending = _State.pending or signum
        return
    _State.delivered = signum
    raise Interrupted(signum)


def install() -> None:
    """Handle the stop signals, held until :func:`go_live` (call in the main thread).

    A signal the process was started with ignored stays ignored (``nohup`` ignores
    SIGHUP; a shell's background job, SIGINT)."""
    _State.live, _State.pending, _State.delivered = False, None, None
    _State.pid = os.getpid()
    for signum in STOP_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, _handle)


def go_live() -> None:
    """Deliver signals from now on, raising one that arrived during the setup now."""
    if _State.live:
        return
    _State.live = True
    if _State.pending is not None and _State.delivered is None:
        _State.delivered = _State.pending
        raise Interrupted(_State.pending)


@contextlib.contextmanager
def held():
    """Hold stop signals inside the block (a recording being finished); one that
    arrived is delivered at its end."""
    was_live, _State.live = _State.live, False
    try:
        yield
    finally:
        _State.live = was_live
    if was_live:
        _State.live = False
        go_live()


def stopping() -> None:
    """Ignore signals from now on (the command is writing its results)."""
    if _State.delivered is None:
        _State.delivered = 0


def pending() -> int | None:
    """The signal that arrived during the setup and is not yet delivered, if any."""
    return _State.pending if _State.delivered is None else None
