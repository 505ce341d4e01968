"""An mms program as a child process, speaking the protocol on its stdin and stdout.

:func:`run_program` starts the program (a command line, as mms's "Run Command"),
reads its commands line by line, answers them through an
:class:`~mousesim.mms.session.MmsSession`, and passes its stderr through to ours
(and to the recording's log, as mms shows it in its log panel). It ends when the
program exits, at the simulated time limit, when the program has sent nothing
for ``watchdog_s`` of wall-clock time (a hang), or when it floods commands; the
program is stopped then, and the report says which. A program that cannot start
raises :class:`ProgramError`.
"""

from __future__ import annotations

import contextlib
import queue
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from .. import signals
from .session import MmsSession, StopSession

WATCHDOG_S = 60.0
"""Default wall-clock seconds a program may go without sending a command: real
programs pause to think and to print."""
MAX_LINE = 4096
"""A longer line from a program is garbage: ignored, as an invalid command."""
MAX_COMMANDS = 5_000_000
"""A program that sends more commands than this without ending is stopped."""
MAX_UNREAD = 10_000
"""Responses the program may leave unread (a pipe holds a few thousand) before it is
stopped as one that does not read them."""
STOP_WAIT_S = 2.0
"""How long a program is given to exit once told to stop, before it is killed."""


class ProgramError(Exception):
    """The program could not be started."""


def run_program(session: MmsSession, argv: Sequence[str], *, cwd: str | Path | None = None,
                watchdog_s: float = WATCHDOG_S, echo_stderr: bool = True,
                max_commands: int = MAX_COMMANDS) -> dict:
    """Run ``argv`` against ``session`` to its end; the run report. The program runs in
    a session of its own, so that a Ctrl-C stops the run (and then the program),
    not the program alone."""
    if not argv:
        raise ProgramError("no program to run")
    try:
        process = subprocess.Popen(
            list(argv), cwd=cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, bufsize=1, errors="replace",
            start_new_session=True)
    except OSError as error:
        raise ProgramError(f"{argv[0]}: cannot start: {error.strerror or error}") from None
    lines: queue.Queue[str | None] = queue.Queue()
    threading.Thread(target=_read_lines, args=(process.stdout, lines), daemon=True).start()
    responses = _Responses(process.stdin)
    stderr = threading.Thread(target=_pass_stderr, args=(process.stderr, session, echo_stderr),
                              daemon=True)
    stderr.start()
    ended = "the program exited"
    stop: KeyboardInterrupt | None = None
    try:
        signals.go_live()  # a stop signal held during the setup ends the run here
        ended = _converse(session, responses, lines, watchdog_s, max_commands)
    except KeyboardInterrupt as interrupt:
        ended, stop = "interrupted", interrupt
    finally:
        exit_code = _stop(process)
        stderr.join(timeout=STOP_WAIT_S)
    report = session.report(ended=ended, program=argv, exit_code=exit_code)
    session.finish(report)
    if stop is not None:
        stop.args = (report,)  # the same stop, so its signal is kept
        raise stop
    return report


def _converse(session: MmsSession, responses: _Responses, lines: queue.Queue,
              watchdog_s: float, max_commands: int) -> str:
    """Answer the program's commands until the run ends; how it ended."""
    while True:
        try:
            line = lines.get(timeout=watchdog_s)
        except queue.Empty:
            return f"the program sent nothing for {watchdog_s:g} s and was stopped"
        if line is None:
            return "the program exited"
        if session.commands >= max_commands:
            return f"the program sent more than {max_commands} commands and was stopped"
        try:
            response = session.execute(line if len(line) <= MAX_LINE else "")
        except StopSession as stop:
            return str(stop)
        if response is not None and not responses.send(response):
            return ("the program exited" if responses.closed else
                    "the program does not read its responses and was stopped")


class _Responses:
    """Responses to the program's stdin, written by a thread of their own: a program
    that never reads them must not stall the run once the pipe is full."""

    def __init__(self, stdin):
        self.stdin = stdin
        self.closed = False
        self._queue: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._write, daemon=True).start()

    def send(self, response: str) -> bool:
        """Queue a response; False once the program is gone or far behind in reading."""
        if self.closed or self._queue.qsize() > MAX_UNREAD:
            return False
        self._queue.put(response + "\n")
        return True

    def _write(self) -> None:
        try:
            while True:
                self.stdin.write(self._queue.get())
                self.stdin.flush()
        except (BrokenPipeError, ValueError, OSError):
            self.closed = True


def _read_lines(stream, lines: queue.Queue) -> None:
    """The program's stdout, a line at a time (a line too long comes in pieces)."""
    try:
        for line in iter(lambda: stream.readline(MAX_LINE + 1), ""):
            lines.put(line.rstrip("\r\n"))
    except (OSError, ValueError):
        pass
    lines.put(None)


def _pass_stderr(stream, session: MmsSession, echo: bool) -> None:
    """The program's stderr to ours and to the recording's log, a line at a time."""
    try:
        for line in iter(lambda: stream.readline(MAX_LINE + 1), ""):
            if echo:
                sys.stderr.write(line)
                sys.stderr.flush()
            session.program_log(line.rstrip("\r\n"))
    except (OSError, ValueError):
        pass


def _stop(process: subprocess.Popen) -> int | None:
    """End the program if it still runs; its exit code."""
    if process.poll() is None:
        # an end of input tells a polite program to finish; closing waits while the
        # pipe is full (a program that does not read), so it is left to a thread
        threading.Thread(target=_close, args=(process.stdin,), daemon=True).start()
        try:
            return process.wait(timeout=STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            process.terminate()
        try:
            return process.wait(timeout=STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            process.kill()
    return process.wait()


def _close(stream) -> None:
    with contextlib.suppress(OSError, ValueError):
        stream.close()
